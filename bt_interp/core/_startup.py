"""btrun's start-up: a quiet Ctrl-C while its modules are still importing (`bt_interp/__init__`
installs it first thing; `bt_interp.core.interrupts.end_startup` hands SIGINT back once the CLI runs),
and no cyclic garbage collection until the command is ready to work (`resume_gc`).  Builtin
modules only, so that it is in place before anything slow is imported."""

import gc as _gc
import signal as _signal
import sys as _sys

#: the cyclic GC was paused by `install` (and not yet resumed)
_gc_paused = [False]


def _startup_sigint(signum: int, frame: object) -> None:  # pragma: no cover - runs in a process about to end
    """btrun's SIGINT handler while its modules import (see bt_interp.core.interrupts.end_startup)."""
    import os
    try:
        _sys.stderr.write("interrupted\n")
        _sys.stderr.flush()
    finally:
        os._exit(128 + signum)


def install() -> None:
    """Under the btrun command (and only while SIGINT is still Python's default), a Ctrl-C ends
    the process with "interrupted" and 130 until the CLI takes over.  Under the btrun command the
    cyclic GC is also paused until `resume_gc`: the imports and the set-up of a run make many
    objects that all live to the end and few cycles, and rescanning them cost about 5% of a
    short run."""
    if _sys.argv and _sys.argv[0].replace("\\", "/").rsplit("/", 1)[-1] in ("btrun", "btrun.exe", "btrun-script.py"):
        if _signal.getsignal(_signal.SIGINT) is _signal.default_int_handler:
            # imported by the btrun command, first thing: a Ctrl-C during the imports below exits with
            # "interrupted" and 130 instead of an import-time traceback (only builtin modules so far)
            _signal.signal(_signal.SIGINT, _startup_sigint)
        if _gc.isenabled() and not _gc_paused[0]:
            _gc.disable()
            _gc_paused[0] = True


def resume_gc(freeze: bool = False) -> None:
    """Turn the cyclic GC back on if `install` paused it; `freeze`: first move everything alive
    now to the permanent generation (`gc.freeze`), for a process that keeps it to the end: the
    btrun command only. Called in a process of the user's own (the CLI run in-process, as tests
    and scripts do), nothing is frozen: what was garbage then would never be collected."""
    if _gc_paused[0]:
        _gc_paused[0] = False
        if freeze:
            _gc.freeze()
        _gc.enable()
