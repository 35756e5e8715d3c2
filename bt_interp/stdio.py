"""btrun's own output while a tree flies: out of a plugin's reach.

A plugin runs in btrun's process and shares its stdout and stderr.  One that closes them
(`sys.stdout.close()`, `os.close(1)`) used to end the flight at the next line of narrative
(exit 70).  While `btrun run` flies:

* btrun writes its narrative, summary and messages to duplicates of file descriptors 1 and 2
  of its own (`streams`): a plugin's `os.close(1)` closes the plugin's stdout only;
* `sys.stdout` and `sys.stderr` are guards: `close()` on them raises `StreamClosed` in the
  plugin, so it is a plugin error at that node (FAILURE, reported with the node's location),
  and the run goes on; everything else (write, print, fileno, isatty) is the stream's own.
"""

from __future__ import annotations

import os
import sys
from typing import IO, Any

__all__ = ["StreamClosed", "streams", "Guard"]


class StreamClosed(RuntimeError):
    """A plugin tried to close btrun's stdout or stderr."""


class Guard:
    """`sys.stdout` / `sys.stderr` as a plugin sees it: the stream, except that it cannot be closed."""

    def __init__(self, inner: Any, name: str) -> None:
        object.__setattr__(self, "_inner", inner)
        object.__setattr__(self, "_name", name)

    def close(self) -> None:
        raise StreamClosed(f"sys.{self._name}.close(): btrun's narrative and summary go to {self._name}; "
                           "it stays open (a plugin may write to it, not close it)")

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
    return _STREAMS["out"], _STREAMS["err"]


def current() -> tuple[Any, Any] | None:
    """The streams `streams()` made, or None before it is called (other commands)."""
    return (_STREAMS["out"], _STREAMS["err"]) if _STREAMS else None


def release() -> list[str]:
    """After the flight: the real `sys.stdout` / `sys.stderr` back, and a descriptor 1 or 2 that
    a plugin closed opened again on what it was (so Python's last flush at exit cannot fail and
    change the exit code); btrun's duplicates closed.  Returns the descriptors found closed
    ("file descriptor 1 (stdout)"): `os.close` is not attributable to a node."""
    closed: list[str] = []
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
