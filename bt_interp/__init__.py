"""bt_interp: a behaviour-tree interpreter for mission-critical autonomy, BehaviorTree.CPP v4 compatible.

The public API::

    from bt_interp import Registry, Status, load, loads
    reg = Registry()                       # every BT.CPP built-in node
    @reg.condition("BatteryOk")
    def battery_ok(vehicle, min_level: float = 0.2) -> bool:
        return vehicle.battery >= min_level
    tree = load("mission.xml", registry=reg, backend=vehicle)
    status = tree.tick()
"""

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


if _sys.argv and _sys.argv[0].replace("\\", "/").rsplit("/", 1)[-1] in ("btrun", "btrun.exe", "btrun-script.py") \
        and _signal.getsignal(_signal.SIGINT) is _signal.default_int_handler:
    # imported by the btrun command, first thing: a Ctrl-C during the imports below exits with
    # "interrupted" and 130 instead of an import-time traceback (only builtin modules so far)
    _signal.signal(_signal.SIGINT, _startup_sigint)

from .api import build, load, loads
from .blackboard import Blackboard
from .clock import Clock, ManualClock, WallClock
from .errors import (BTError, BuildError, Diagnostic, LoadError, NodeExecutionError, RegistrationError,
                     ScriptError)
from .model import Document, NodeSpec, SourceLoc, TreeSpec
from .ports import InOut, Output, OutputPort
from .registry import Registry, action, condition
from .status import Status
from .trace import JsonlTrace, StatusChange
from .tree import Tree
from .validation import validate

__version__ = "0.1.0"

__all__ = [
    "Status", "Registry", "action", "condition", "load", "loads", "build", "validate", "Tree", "Blackboard",
    "Output", "InOut", "OutputPort", "Clock", "ManualClock", "WallClock", "StatusChange", "JsonlTrace",
    "BTError", "LoadError", "BuildError", "NodeExecutionError", "RegistrationError", "ScriptError",
    "Diagnostic", "Document", "NodeSpec", "TreeSpec", "SourceLoc", "__version__",
]
