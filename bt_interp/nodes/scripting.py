"""Nodes built on the script language and on blackboard updates (BT.CPP 4.8):
Script, ScriptCondition, Precondition, LoopInt/LoopDouble/LoopString/LoopBool,
SkipUnlessUpdated, WaitValueUpdate, WasEntryUpdated.

Scripts are compiled when the tree is built (`Node.prepare`), so a syntax error is a
build error located at the attribute.
"""

from __future__ import annotations

from collections import deque
from typing import TYPE_CHECKING, Any

from .ports import PortInfo, convert
from ..core.status import Status
from .base import (FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS, DecoratorNode, LeafNode, LogicError, Node,
                   PortReadError, _Pointer)

if TYPE_CHECKING:  # pragma: no cover
    from ..core.model import NodeSpec
    from ..script import CompiledScript

def _returned_status(node: Node, port: str) -> Status:
    """The status port `port` (`else`, `if_empty`): converted when the tree was built (the
    port type is Status: an unknown name is a build error) or read from the blackboard.
    IDLE converts, as in BT.CPP, but a node may not return it: BT.CPP throws then too."""
    value: Any = node._ports.get(port)
    if value.__class__ is _Pointer:
        value = value.read(node)
    if value is IDLE:
        raise LogicError(f"[{node.path}]: port '{port}' is IDLE, which a node may not return "
                         "(SUCCESS, FAILURE, SKIPPED or RUNNING)", node.loc)
    status: Status = value  # the port type is Status: converted at build time
    return status


class _Scripted:
    """Mixin: compile the `code`-like port once, at build time."""

    SCRIPT_PORT = "code"
    script: CompiledScript | None

    @classmethod
    def check_spec(cls, spec: NodeSpec, compile_script: Any) -> list[Any]:
        """The build rule this class adds (`bt_interp.loading.rules.node_class_rules`): its script parses."""
        if cls.SCRIPT_PORT not in spec.ports:
            return []  # a missing required port, reported as one
        from ..core.errors import Diagnostic, ScriptError
        if compile_script is None:
            return [Diagnostic(f"node '{spec.display_name}' runs a script, which needs the script language",
                               spec.loc, code="script")]
        try:
            compile_script(spec.ports[cls.SCRIPT_PORT], spec.attr_loc(cls.SCRIPT_PORT))
        except ScriptError as exc:
            return list(exc.diagnostics)
        return []

    def prepare(self, spec: NodeSpec) -> None:
        from ..script import compile_script
        raw = spec.ports.get(self.SCRIPT_PORT, "")
        self.script = compile_script(raw, spec.attr_loc(self.SCRIPT_PORT))


class Script(_Scripted, LeafNode):
    """Runs a script (assignments to the blackboard) and returns SUCCESS."""

    ID = "Script"
    DESCRIPTION = "run a script; SUCCESS"
    PORTS = {"code": PortInfo("code", "input", str, description="piece of code that can be parsed")}

    @classmethod
    def check_spec(cls, spec: NodeSpec, compile_script: Any) -> list[Any]:
        if spec.ports.get(cls.SCRIPT_PORT, "") == "":
            return []  # as `prepare`: an empty script is never parsed
        return super().check_spec(spec, compile_script)

    def prepare(self, spec: NodeSpec) -> None:
        # BT.CPP 4.8 never parses an empty `code` (it equals the "already loaded" script,
        # which starts empty): the node just succeeds. Any other script must parse.
        if spec.ports.get(self.SCRIPT_PORT, "") == "":
            self.script = None
        else:
            super().prepare(spec)

    def _tick(self) -> Status:
        if self.script is not None:
            self.script.run(self.blackboard)
        return SUCCESS


class ScriptCondition(_Scripted, LeafNode):
    """SUCCESS if the script's value is true, else FAILURE."""

    ID = "ScriptCondition"
    KIND = "Condition"
    DESCRIPTION = "SUCCESS if the script evaluates to true"
    PORTS = {"code": PortInfo("code", "input", str, description="piece of code that must return true or false")}
    script: CompiledScript  # compiled by `prepare`, never empty

    def _tick(self) -> Status:
        s = SUCCESS if self.script.run_bool(self.blackboard) else FAILURE
        return s


class Precondition(_Scripted, DecoratorNode):
    """Ticks the child if the script `if` is true (checked again only once the child completed);
    otherwise returns `else` (default FAILURE)."""

    ID = "Precondition"
    SCRIPT_PORT = "if"
    DESCRIPTION = "tick the child if the script is true, else return the status 'else'"
    PORTS = {"if": PortInfo("if", "input", str, description="the condition script"),
             "else": PortInfo("else", "input", Status, FAILURE, description="return status if condition is false")}
    script: CompiledScript  # compiled by `prepare`, never empty

    STATE = (("running", False),)
    running: bool

    def _tick(self) -> Status:
        else_status = _returned_status(self, "else")
        if not self.running:
            self.running = self.script.run_bool(self.blackboard)
        if not self.running:
            return else_status
        cs = self.children[0].execute_tick()
        if cs is SUCCESS or cs is FAILURE:
            self.reset_child()
            self.running = False
        return cs


class _Loop(DecoratorNode):
    """Pops a value from `queue` into `value` and ticks the child, until the queue is empty.

    `queue` is a literal (`"1;2;3"`) or a blackboard entry holding a deque/list (popped in
    place, so it is shared) or a string. A child FAILURE ends the loop with FAILURE; an
    empty queue returns `if_empty` (default SUCCESS).
    """

    ITEM = str

    STATE = (("child_running", False), ("current", None))
    child_running: bool
    current: Any

    def _static(self) -> Any:
        q = self._ports.get("queue")
        if q is None or q.__class__ is _Pointer:
            return None
        return q

    def _tick(self) -> Status:
        popped = False
        if self.status is IDLE:
            self.child_running = False
            self.current = None
            static = self._static()
            if static is not None:
                self.current = deque(static)
        if not self.child_running:
            q = self._ports.get("queue")
            if q.__class__ is _Pointer:
                value = self.blackboard.get(q.key)
                if value is None:  # BT.CPP: the port created the entry, empty: Any::cast throws
                    raise PortReadError(f"port 'queue' of node '{self.path}' reads blackboard entry "
                                        f"'{q.key}', which is not set", self.loc,
                                        hint=f"write the queue first, e.g. a Script {q.key} := '1;2;3'")
                if isinstance(value, str):
                    if self.current is None:
                        self.current = deque(convert(value, list[self.ITEM]))  # type: ignore[name-defined]
                else:
                    self.current = value  # deque or list: popped in place, shared with the blackboard
            cur = self.current
            if cur:
                v = cur.popleft() if isinstance(cur, deque) else cur.pop(0)
                if self.ITEM is not str or not isinstance(v, str):
                    v = convert(v, self.ITEM) if isinstance(v, str) else v
                popped = True
                out = self._ports.get("value")
                if out.__class__ is _Pointer:
                    self.blackboard[out.key] = v
        if not popped and not self.child_running:
            return _returned_status(self, "if_empty")
        if self.status is IDLE:
            self.set_status(RUNNING)
        cs = self.children[0].execute_tick()
        self.child_running = cs is RUNNING
        if cs is SUCCESS or cs is FAILURE:
            self.reset_child()
        s = FAILURE if cs is FAILURE else RUNNING
        return s

    def _halt(self) -> None:
        self.child_running = False
        DecoratorNode._halt(self)


def _loop_class(name: str, item: type) -> type:
    return type(name, (_Loop,), {
        "ID": name, "ITEM": item, "__doc__": _Loop.__doc__,
        "DESCRIPTION": f"loop over a queue of {item.__name__} values",
        "PORTS": {
            "queue": PortInfo("queue", "inout", list[item], description="the values, ';'-separated or an entry"),  # type: ignore[valid-type]
            "if_empty": PortInfo("if_empty", "input", Status, SUCCESS,
                                 description="status to return if queue is empty: SUCCESS, FAILURE, SKIPPED"),
            "value": PortInfo("value", "output", item, description="the current value"),
        },
    })


LoopInt = _loop_class("LoopInt", int)
LoopDouble = _loop_class("LoopDouble", float)
LoopString = _loop_class("LoopString", str)
LoopBool = _loop_class("LoopBool", bool)


def _entry_key(node: Node) -> str:
    v = node._ports.get("entry")
    if v is None:
        raise LogicError(f"missing port 'entry' in {node.path}", node.loc)
    return v.key if v.__class__ is _Pointer else str(v)


class _EntryUpdated(DecoratorNode):
    """Ticks the child only if the blackboard entry `entry` was written since the last check;
    otherwise returns IF_NOT_UPDATED. A RUNNING child keeps being ticked."""

    IF_NOT_UPDATED = SKIPPED
    PORTS = {"entry": PortInfo("entry", "input", str, description="the blackboard entry to watch")}

    STATE = (("seen", 0), ("executing", False))
    seen: int
    executing: bool

    def _tick(self) -> Status:
        c = self.children[0]
        if self.executing:
            s = c.execute_tick()
            self.executing = s is RUNNING
            return s
        seq = self.blackboard.sequence_id(_entry_key(self))
        if seq is None:
            return self.IF_NOT_UPDATED
        prev, self.seen = self.seen, seq
        if prev == seq:
            return self.IF_NOT_UPDATED
        s = c.execute_tick()
        self.executing = s is RUNNING
        return s

    def _halt(self) -> None:
        self.executing = False
        DecoratorNode._halt(self)


class SkipUnlessUpdated(_EntryUpdated):
    __doc__ = _EntryUpdated.__doc__
    ID = "SkipUnlessUpdated"
    IF_NOT_UPDATED = SKIPPED
    DESCRIPTION = "tick the child only if the entry was updated; else SKIPPED"


class WaitValueUpdate(_EntryUpdated):
    __doc__ = _EntryUpdated.__doc__
    ID = "WaitValueUpdate"
    IF_NOT_UPDATED = RUNNING
    DESCRIPTION = "RUNNING until the entry is updated, then tick the child"


class WasEntryUpdated(LeafNode):
    """SUCCESS if the blackboard entry `entry` was written since this node last looked, else FAILURE."""

    ID = "WasEntryUpdated"
    KIND = "Condition"
    DESCRIPTION = "SUCCESS if the entry was updated since the last tick"
    PORTS = {"entry": PortInfo("entry", "input", str, description="the blackboard entry to watch")}

    STATE = (("seen", 0),)
    seen: int

    def _tick(self) -> Status:
        seq = self.blackboard.sequence_id(_entry_key(self))
        if seq is None:
            s = FAILURE
        else:
            prev, self.seen = self.seen, seq
            s = SUCCESS if prev != seq else FAILURE
        return s


SCRIPTING = [Script, ScriptCondition, Precondition, LoopInt, LoopDouble, LoopString, LoopBool,
             SkipUnlessUpdated, WaitValueUpdate, WasEntryUpdated]
