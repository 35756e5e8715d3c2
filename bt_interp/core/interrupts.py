"""How a run is stopped from outside the tree, and how that differs from a plugin raising.

A plugin may raise anything, `BaseException` subclasses included (`SystemExit` from a
`sys.exit()`, a `KeyboardInterrupt` it raises itself, a class of its own): at the node all
of them are plugin errors (FAILURE, reported once; exit 3 in strict mode).  Only bt_interp
itself stops a run, by raising one of

* `Interrupted`: a signal (SIGINT, SIGTERM, SIGHUP) arrived while `handle_signals` was in
  force; it is a `KeyboardInterrupt`, so code that handles Ctrl-C handles it too;
* `RunStop` subclasses: bt_interp's own stops (a campaign run's wall-time limit).

A bare `KeyboardInterrupt` is the user's Ctrl-C only while Python's default SIGINT handler
is installed (the bare API, `tree.tick()` in a user's program); under `handle_signals` (btrun,
`runner.run_file`) or in a campaign worker (which ignores SIGINT) it can only come from a
plugin's own `raise`, and is that plugin's error.
"""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager
from typing import Iterator


class RunStop(BaseException):
    """Raised by bt_interp to end a run; passes through every plugin-error handler."""


class Interrupted(KeyboardInterrupt):
    """A signal asked the run to stop. `signum`: which one."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum

    @property
    def name(self) -> str:
        return signal.Signals(self.signum).name


#: the signals that end a run the way Ctrl-C does (those the platform has)
STOP_SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n))


def is_stop(exc: BaseException) -> bool:
    """True when `exc` stops the run rather than being a plugin's error."""
    if isinstance(exc, (RunStop, Interrupted)):
        return True
    return type(exc) is KeyboardInterrupt and signal.getsignal(signal.SIGINT) is signal.default_int_handler


def safe_str(exc: BaseException) -> str:
    """`str(exc)`, or a placeholder when the exception's own `__str__` raises or returns a non-string."""
    try:
        text = str(exc)
    except BaseException as inner:  # noqa: BLE001 - a plugin's broken __str__ must not become ours
        if is_stop(inner):
            raise
        return f"<unprintable {type(exc).__name__}: its __str__ raised {type(inner).__name__}>"
    return text if isinstance(text, str) else f"<unprintable {type(exc).__name__}>"


class SignalState:
    """What `handle_signals` saw: the first signal (None: none yet) and how many arrived."""

    def __init__(self) -> None:
        self.first: int | None = None
        self.count = 0
        self.armed = True

    @property
    def name(self) -> str | None:
        return signal.Signals(self.first).name if self.first is not None else None


@contextmanager
def handle_signals(signals: tuple[int, ...] = STOP_SIGNALS) -> Iterator[SignalState]:
    """While in force, the first of `signals` raises `Interrupted(signum)` where the program is
    (a tick, a plugin, a trace write), so the run halts its tree and writes its summary; later
    ones are counted but raise nothing, so the cleanup that follows is not cut short.  A signal
    the process was started ignoring (``nohup`` ignores SIGHUP) stays ignored.  Set
    `state.armed = False` once the run is over to stop raising.  Outside the main thread
    (where Python cannot install handlers) it does nothing."""
    state = SignalState()
    if threading.current_thread() is not threading.main_thread():
        yield state
        return

    def on_signal(signum: int, frame: object) -> None:
        state.count += 1
        if state.first is None:
            state.first = signum
            if state.armed:
                raise Interrupted(signum)

    previous = {}
    for s in signals:
        if signal.getsignal(s) is signal.SIG_IGN:
            continue                 # ignored by whoever started us (nohup, a background job): keep it so
        try:
            previous[s] = signal.signal(s, on_signal)
        except (ValueError, OSError):  # pragma: no cover - a signal this platform will not let us catch
            pass
    try:
        yield state
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def end_startup() -> None:
    """btrun's CLI is running: give SIGINT back to Python's handler (a KeyboardInterrupt that the
    CLI reports), replacing the quiet exit `bt_interp/__init__` installed for its imports."""
    from ._startup import _startup_sigint
    if signal.getsignal(signal.SIGINT) is _startup_sigint:
        signal.signal(signal.SIGINT, signal.default_int_handler)


__all__ = ["end_startup", "RunStop", "Interrupted", "is_stop", "safe_str", "handle_signals", "SignalState", "STOP_SIGNALS"]
