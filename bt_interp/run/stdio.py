"""btrun's own output while a tree flies: out of a plugin's reach.

A plugin runs in btrun's process and shares its stdout and stderr.  One that closes them
(`sys.stdout.close()`, `os.close(1)`) used to end the flight at the next line of narrative
(exit 70).  While `btrun run` flies:

* btrun writes its narrative, summary and messages to duplicates of file descriptors 1 and 2
  of its own (`streams`): a plugin's `os.close(1)` closes the plugin's stdout only;
* `sys.stdout`, `sys.stderr` and `sys.stdin` are guards: `close()` on them raises `StreamClosed`
  in the plugin, so it is a plugin error at that node (FAILURE, reported with the node's
  location), and the run goes on; everything else (write, print, fileno, isatty) is the stream's own;
* `os.close` and `os.closerange` refuse descriptors 0, 1 and 2 the same way (`StreamClosed`, at the
  node), so a plugin's `os.close(1)` closes nothing; a close the guard cannot see (C code, `ctypes`)
  is found when the flight ends (`release`: a warning, and the descriptor opened again), and btrun's
  output still reaches the user through its duplicates.

In a process forked by a plugin the guards step aside (the child's stdio is its own business).
"""

from __future__ import annotations

import os
import sys
from typing import IO, Any

__all__ = ["StreamClosed", "streams", "Guard"]


class StreamClosed(RuntimeError):
    """A plugin tried to close btrun's stdout or stderr."""


#: what each standard descriptor is to btrun, for the messages
_ROLE = {0: "stdin is btrun's input", 1: "btrun's narrative and summary go to stdout",
         2: "btrun's messages go to stderr"}


def _refusal(what: str, fd: int) -> StreamClosed:
    how = "read from" if fd == 0 else "write to"
    return StreamClosed(f"{what}: {_ROLE[fd]} (file descriptor {fd}); it stays open "
                        f"(a plugin may {how} it, not close it)")


class Guard:
    """`sys.stdout` / `sys.stderr` / `sys.stdin` as a plugin sees it: the stream, except that it
    cannot be closed."""

    def __init__(self, inner: Any, name: str) -> None:
        object.__setattr__(self, "_inner", inner)
        object.__setattr__(self, "_name", name)
        object.__setattr__(self, "_pid", os.getpid())

    def close(self) -> None:
        if os.getpid() != self._pid:          # a child a plugin forked: its streams are its own
            self._inner.close()
            return
        fd = {"stdin": 0, "stdout": 1, "stderr": 2}[self._name]
        raise _refusal(f"sys.{self._name}.close()", fd)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)

    def __setattr__(self, name: str, value: Any) -> None:
        setattr(self._inner, name, value)

    def __iter__(self) -> Any:
        return iter(self._inner)

    def __enter__(self) -> "Guard":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


_STREAMS: dict[str, IO[str]] = {}
#: the os functions replaced while a tree flies, to put back
_OS: dict[str, Any] = {}


def _guard_os() -> None:
    """`os.close` / `os.closerange` that refuse the standard descriptors open now (in this process)."""
    real_close, real_range = os.close, os.closerange
    pid = os.getpid()
    guarded = set()
    for fd in (0, 1, 2):
        try:
            os.fstat(fd)
            guarded.add(fd)
        except OSError:
            pass

    def close(fd: int) -> None:
        if fd in guarded and os.getpid() == pid:
            raise _refusal(f"os.close({fd})", fd)
        real_close(fd)

    def closerange(fd_low: int, fd_high: int) -> None:
        hit = sorted(fd for fd in guarded if fd_low <= fd < fd_high)
        if hit and os.getpid() == pid:
            raise _refusal(f"os.closerange({fd_low}, {fd_high})", hit[0])
        real_range(fd_low, fd_high)

    close.__doc__, closerange.__doc__ = real_close.__doc__, real_range.__doc__
    _OS.update(close=real_close, closerange=real_range)
    os.close, os.closerange = close, closerange


def _private(stream: Any) -> Any:
    """A duplicate of `stream`'s file descriptor, as a text stream of the same encoding; `stream`
    itself when it has none (a test runner's buffer)."""
    try:
        fd = stream.fileno()
        new = os.dup(fd)
    except (AttributeError, OSError, ValueError):
        return stream
    try:
        os.set_inheritable(new, False)
        return open(new, "w", encoding=getattr(stream, "encoding", None) or "utf-8",
                    errors=getattr(stream, "errors", None) or "strict", closefd=True)
    except (OSError, ValueError, LookupError):
        os.close(new)
        return stream


def streams() -> tuple[Any, Any]:
    """(out, err): where btrun writes while a tree flies.  The first call makes them and guards
    `sys.stdout` / `sys.stderr`; later calls give the same two."""
    if not _STREAMS:
        out, err = sys.stdout, sys.stderr
        if isinstance(out, Guard) or isinstance(err, Guard):   # pragma: no cover - guarded already
            return out, err
        _STREAMS["out"], _STREAMS["err"] = _private(out), _private(err)
        sys.stdout = Guard(out, "stdout")
        sys.stderr = Guard(err, "stderr")
        if sys.stdin is not None and not isinstance(sys.stdin, Guard):
            sys.stdin = Guard(sys.stdin, "stdin")
        _guard_os()
    return _STREAMS["out"], _STREAMS["err"]


def current() -> tuple[Any, Any] | None:
    """The streams `streams()` made, or None before it is called (other commands)."""
    return (_STREAMS["out"], _STREAMS["err"]) if _STREAMS else None


def release() -> list[str]:
    """After the flight: the real `sys.stdout` / `sys.stderr` back, and a descriptor 1 or 2 that
    a plugin closed opened again on what it was (so Python's last flush at exit cannot fail and
    change the exit code); btrun's duplicates closed.  Returns the descriptors found closed
    ("file descriptor 1 (stdout)"): a close the guards did not see (C code) is not attributable
    to a node."""
    closed: list[str] = []
    if _OS:
        os.close, os.closerange = _OS.pop("close"), _OS.pop("closerange")
    if isinstance(sys.stdin, Guard):
        sys.stdin = sys.stdin._inner
    for name, fd in (("out", 1), ("err", 2)):
        guard = getattr(sys, "std" + name)
        if isinstance(guard, Guard):
            setattr(sys, "std" + name, guard._inner)
        own = _STREAMS.get(name)
        if own is None or own is getattr(sys, "std" + name):
            continue
        try:
            own.flush()
            os.fstat(fd)
        except (OSError, ValueError):
            closed.append(f"file descriptor {fd} (std{name})")
            try:
                os.dup2(own.fileno(), fd)      # the plugin closed it: the same target again
            except (OSError, ValueError):
                pass
        try:
            own.close()
        except (OSError, ValueError):
            pass
    _STREAMS.clear()
    return closed
