"""btrun's quiet Ctrl-C while its modules are still importing (`bt_interp/__init__` installs it
first thing; `bt_interp.interrupts.end_startup` hands SIGINT back once the CLI runs).  Builtin
modules only, so that it is in place before anything slow is imported."""

import signal as _signal
import sys as _sys


def _startup_sigint(signum: int, frame: object) -> None:  # pragma: no cover - runs in a process about to end
    """btrun's SIGINT handler while its modules import (see bt_interp.interrupts.end_startup)."""
    import os
    try:
        _sys.stderr.write("interrupted\n")
        _sys.stderr.flush()
    finally:
        os._exit(128 + signum)


def install() -> None:
    """Under the btrun command (and only while SIGINT is still Python's default), a Ctrl-C ends
    the process with "interrupted" and 130 until the CLI takes over."""
    if _sys.argv and _sys.argv[0].replace("\\", "/").rsplit("/", 1)[-1] in ("btrun", "btrun.exe", "btrun-script.py") \
            and _signal.getsignal(_signal.SIGINT) is _signal.default_int_handler:
        # imported by the btrun command, first thing: a Ctrl-C during the imports below exits with
        # "interrupted" and 130 instead of an import-time traceback (only builtin modules so far)
        _signal.signal(_signal.SIGINT, _startup_sigint)
