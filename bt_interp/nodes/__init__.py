"""The runtime node classes: BT.CPP v4 built-ins and the leaves that run plugin callables."""

from .actions import ACTIONS
from .base import ControlNode, DecoratorNode, LeafNode, LogicError, Node, TreeContext
from .controls import CONTROLS
from .decorators import DECORATORS
from .scripting import SCRIPTING

BUILTIN_CLASSES = CONTROLS + DECORATORS + ACTIONS + SCRIPTING

__all__ = ["Node", "LeafNode", "ControlNode", "DecoratorNode", "TreeContext", "LogicError", "BUILTIN_CLASSES"]
