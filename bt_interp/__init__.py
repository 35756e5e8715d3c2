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

from ._startup import _startup_sigint, install as _install_startup_sigint
from ._version import __version__

_install_startup_sigint()  # first thing: a Ctrl-C while the modules below import exits 130, quietly

from .api import build, load, loads
from .blackboard import Blackboard
from .clock import Clock, ManualClock, WallClock
from .errors import (BadResult, BTError, BuildError, Diagnostic, LoadError, LogicError, NodeExecutionError,
                     PortReadError, RegistrationError, ScriptError, TickError)
from .model import Document, NodeSpec, SourceLoc, TreeSpec
from .ports import InOut, Output, OutputPort
from .registry import Registry, action, condition
from .status import Status
from .trace import JsonlTrace, StatusChange
from .tree import Tree
from .validation import validate

__all__ = [
    "Status", "Registry", "action", "condition", "load", "loads", "build", "validate", "Tree", "Blackboard",
    "Output", "InOut", "OutputPort", "Clock", "ManualClock", "WallClock", "StatusChange", "JsonlTrace",
    "BTError", "LoadError", "BuildError", "NodeExecutionError", "RegistrationError", "ScriptError",
    "TickError", "LogicError", "PortReadError", "BadResult",
    "Diagnostic", "Document", "NodeSpec", "TreeSpec", "SourceLoc", "__version__", "verify",
]


def __getattr__(name: str) -> object:
    """`bt_interp.verify(...)` (`btrun verify`, docs/verify.md), imported when first used: the
    subpackage `bt_interp.verify` is itself callable as its `verify` function."""
    if name == "verify":
        import importlib
        return importlib.import_module(".verify", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
