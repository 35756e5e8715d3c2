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

from .core._startup import _startup_sigint, install as _install_startup_sigint
from ._version import __version__

_install_startup_sigint()  # first thing: a Ctrl-C while the modules below import exits 130, quietly

from .api import build, load, loads
from .engine.blackboard import Blackboard
from .engine.clock import Clock, ManualClock, WallClock
from .core.errors import (BadResult, BTError, BuildError, Diagnostic, LoadError, LogicError, NodeExecutionError,
                          PortReadError, RegistrationError, ScriptError, TickError)
from .core.model import Document, NodeSpec, SourceLoc, TreeSpec
from .nodes.ports import InOut, Output, OutputPort
from .engine.registry import Registry, action, condition
from .core.status import Status
from .engine.trace import JsonlTrace, StatusChange
from .engine.tree import Tree
from .loading.validation import validate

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
    moved = _moved_module(name)  # an old module name (bt_interp/_moved.py)
    if moved is not None:
        return moved
    if name == "verify":
        import importlib
        return importlib.import_module(".verify", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# the old names of the modules that moved into layer packages (bt_interp/_moved.py)
from ._moved import install as _install_moved, moved as _moved_module  # noqa: E402

_install_moved(globals())
