"""Built-in action nodes (BT.CPP 4.8): AlwaysSuccess, AlwaysFailure, Sleep, SetBlackboard, UnsetBlackboard."""

from __future__ import annotations

from typing import Any

from .ports import PortInfo, convert, ConversionError, is_blackboard_pointer, strip_pointer
from .base import EPS, FAILURE, IDLE, RUNNING, SUCCESS, LeafNode, LogicError, Status, _Pointer


class _Constant(LeafNode):
    """Returns RESULT."""

    RESULT = SUCCESS

    def _tick(self) -> Status:
        return self.RESULT


class AlwaysSuccess(_Constant):
    """Returns SUCCESS."""

    ID = "AlwaysSuccess"
    RESULT = SUCCESS
    DESCRIPTION = "returns SUCCESS"


class AlwaysFailure(_Constant):
    """Returns FAILURE."""

    ID = "AlwaysFailure"
    RESULT = FAILURE
    DESCRIPTION = "returns FAILURE"


class Sleep(LeafNode):
    """RUNNING for `msec` milliseconds of the tree's clock, then SUCCESS (0: SUCCESS at once)."""

    ID = "Sleep"
    DESCRIPTION = "RUNNING for msec milliseconds, then SUCCESS"
    PORTS = {"msec": PortInfo("msec", "input", int, description="milliseconds to wait")}

    STATE = (("until", 0.0),)
    until: float

    def _tick(self) -> Status:
        st = self.status
        if st is IDLE:
            msec = self._ports["msec"]
            if msec.__class__ is _Pointer:
                msec = msec.read(self)
            if msec <= 0:
                s = SUCCESS
            else:
                self.until = self.ctx.clock.now() + msec / 1000.0
                s = RUNNING
        elif st is RUNNING:
            s = SUCCESS if self.ctx.clock.now() >= self.until - EPS else RUNNING
        else:
            s = st
        return s


class SetBlackboard(LeafNode):
    """Writes `value` (a literal, or `{key}` to copy an entry) into the entry named by `output_key`."""

    ID = "SetBlackboard"
    DESCRIPTION = "write value into the blackboard entry output_key"
    PORTS = {
        "value": PortInfo("value", "input", None, description="value to be written into the output_key"),
        "output_key": PortInfo("output_key", "inout", str, description=
                               "name of the blackboard entry where the value should be written"),
    }

    STATE = (("raw_value", ""),)
    raw_value: str

    def prepare(self, spec: Any) -> None:
        """Build hook: `value` is kept as written (a constant, or {key} read when the node ticks)."""
        self.raw_value = spec.ports.get("value", "")

    def _tick(self) -> Status:
        key = self._ports.get("output_key")
        if key is None:
            raise LogicError(f"[{self.path}]: SetBlackboard needs output_key", self.loc)
        if key.__class__ is _Pointer:
            # output_key="{k}": BT.CPP reads the port, so the entry k holds the name of the key to write
            key = str(key.read(self))
        bb = self.blackboard
        raw = self.raw_value
        if is_blackboard_pointer(raw):
            src = strip_pointer(raw)
            if src not in bb:
                # BT.CPP creates the entry when the tree is built, empty: copying it fails
                return FAILURE
            value = bb[src]
        else:
            value = raw
            old = bb.get(key, None)
            if old is not None and not isinstance(old, str):
                # BT.CPP parses the string into the type the entry already has
                try:
                    value = convert(raw, bool if isinstance(old, bool) else type(old))
                except ConversionError as exc:
                    raise LogicError(f"[{self.path}]: can't convert '{raw}' to the type of '{key}': {exc}",
                                     self.loc) from None
        bb[key] = value
        return SUCCESS


class UnsetBlackboard(LeafNode):
    """Removes the entry `key` from the blackboard (SUCCESS even if it did not exist)."""

    ID = "UnsetBlackboard"
    DESCRIPTION = "remove the blackboard entry key"
    PORTS = {"key": PortInfo("key", "input", str, description="key of the entry to remove")}

    def _tick(self) -> Status:
        key = self._ports.get("key")
        if key.__class__ is _Pointer:
            key = key.read(self)
        self.blackboard.unset(key)
        return SUCCESS


ACTIONS = [AlwaysSuccess, AlwaysFailure, Sleep, SetBlackboard, UnsetBlackboard]
