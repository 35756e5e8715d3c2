"""Decorator nodes, with BehaviorTree.CPP 4.8 semantics (`src/decorators/*.cpp`).

Every decorator ends its tick as BT.CPP's `DecoratorNode::executeTick` does: a
child that completed (SUCCESS/FAILURE) is set back to IDLE (`DecoratorNode.execute_tick`).  The status
mappings of the simple decorators are one table (`_MAPPED`), not one class each.
"""

from __future__ import annotations

from .ports import PortInfo
from .base import EPS, FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS, DecoratorNode, LogicError, Status, _Pointer


class _Mapped(DecoratorNode):
    """A decorator that maps the child's completed status through a table."""

    MAP: dict[Status, Status] = {}

    def _tick(self) -> Status:
        self.set_status(RUNNING)
        c = self.children[0]
        cs = c.execute_tick()
        s: Status = self.MAP.get(cs, cs)
        if cs is SUCCESS or cs is FAILURE:
            if c.status is RUNNING:
                c.halt_node()
            c.set_status(IDLE)
        elif cs is IDLE:
            raise self._idle_child()
        return s


def _mapped(name: str, mapping: dict[Status, Status], doc: str) -> type:
    return type(name, (_Mapped,), {"ID": name, "MAP": mapping, "__doc__": doc, "DESCRIPTION": doc})


Inverter = _mapped("Inverter", {SUCCESS: FAILURE, FAILURE: SUCCESS},
                   "SUCCESS becomes FAILURE and FAILURE becomes SUCCESS; RUNNING and SKIPPED pass")
ForceSuccess = _mapped("ForceSuccess", {FAILURE: SUCCESS}, "a completed child is reported as SUCCESS")
ForceFailure = _mapped("ForceFailure", {SUCCESS: FAILURE}, "a completed child is reported as FAILURE")


class KeepRunningUntilFailure(DecoratorNode):
    """The child's SUCCESS becomes RUNNING (the child is ticked again); FAILURE ends it."""

    ID = "KeepRunningUntilFailure"
    DESCRIPTION = "re-tick the child while it succeeds; FAILURE when it fails"

    def _tick(self) -> Status:
        self.set_status(RUNNING)
        c = self.children[0]
        cs = c.execute_tick()
        if cs is FAILURE:
            self.reset_child()
            s = FAILURE
        elif cs is SUCCESS:
            self.reset_child()
            s = RUNNING
        elif cs is RUNNING:
            s = RUNNING
        else:  # SKIPPED/IDLE: BT.CPP returns its own (RUNNING) status
            s = self.status
        return s


class _Looping(DecoratorNode):
    """Repeat and RetryUntilSuccessful: one loop, with SUCCESS and FAILURE swapped.

    The child is ticked again after AGAIN, at most N times (-1: forever); the other result
    ends the loop and is returned; after N times, EXHAUSTED. After AGAIN on a child's first
    tick, RUNNING is returned so the tree yields (BT.CPP 4.8). RUNNING and SKIPPED pass.
    """

    PORT = ""
    AGAIN = SUCCESS
    EXHAUSTED = SUCCESS
    REREAD = False  # BT.CPP's Retry reads num_attempts again after each failure

    STATE = (("count", 0),)
    count: int

    def _limit(self) -> int:
        n = self._ports[self.PORT]
        limit: int = n.read(self) if n.__class__ is _Pointer else n
        return limit

    def _tick(self) -> Status:
        n = self._limit()
        again = self.AGAIN
        loop = self.count < n or n == -1
        self.set_status(RUNNING)
        c = self.children[0]
        s = None
        while loop:
            prev = c.status
            cs = c.execute_tick()
            if cs is again:
                self.count += 1
                if self.REREAD:
                    n = self._limit()
                loop = self.count < n or n == -1
                self.reset_child()
                if prev is IDLE and loop:
                    s = RUNNING
                    break
            elif cs is SUCCESS or cs is FAILURE:
                self.count = 0
                self.reset_child()
                s = cs
                break
            elif cs is RUNNING:
                s = RUNNING
                break
            elif cs is SKIPPED:
                self.reset_child()
                s = SKIPPED
                break
            else:
                raise self._idle_child()
        if s is None:
            self.count = 0
            s = self.EXHAUSTED
        return s

    def _halt(self) -> None:
        self.count = 0
        DecoratorNode._halt(self)


class Repeat(_Looping):
    """Ticks the child until it has succeeded `num_cycles` times (-1: forever).

    A child FAILURE ends it with FAILURE. After a success on a child's first tick,
    RUNNING is returned so the tree yields (BT.CPP 4.8).
    """

    ID = "Repeat"
    PORT = "num_cycles"
    AGAIN = SUCCESS
    EXHAUSTED = SUCCESS
    DESCRIPTION = "repeat a successful child num_cycles times (-1 = forever)"
    PORTS = {"num_cycles": PortInfo("num_cycles", "input", int, description=
                                    "repeat a successful child up to N times; -1 = infinite")}


class RetryUntilSuccessful(_Looping):
    """Ticks the child until it succeeds, at most `num_attempts` times (-1: forever).

    SUCCESS on the child's success; FAILURE after the last failed attempt. After a
    failure on a child's first tick, RUNNING is returned so the tree yields (BT.CPP 4.8).
    """

    ID = "RetryUntilSuccessful"
    PORT = "num_attempts"
    AGAIN = FAILURE
    EXHAUSTED = FAILURE
    REREAD = True
    DESCRIPTION = "retry a failing child up to num_attempts times (-1 = forever)"
    PORTS = {"num_attempts": PortInfo("num_attempts", "input", int, description=
                                      "execute a failing child up to N times; -1 = infinite")}


class RunOnce(DecoratorNode):
    """Ticks the child until it completes once; afterwards SKIPPED (`then_skip`, default)
    or the status it returned."""

    ID = "RunOnce"
    DESCRIPTION = "tick the child until it completes once; then skip (or repeat its result)"
    PORTS = {"then_skip": PortInfo("then_skip", "input", bool, True,
                                   "if true, skip after the first execution, otherwise return the "
                                   "status returned once by the child")}

    STATE = (("done", False), ("result", IDLE))
    done: bool
    result: Status

    def _tick(self) -> Status:
        if self.done:
            skip = self._ports["then_skip"]
            if skip.__class__ is _Pointer:
                skip = skip.read(self, True)
            s = SKIPPED if skip else self.result
            return s
        self.set_status(RUNNING)
        s = self.children[0].execute_tick()
        if s is SUCCESS or s is FAILURE:
            self.done = True
            self.result = s
            self.reset_child()
        return s


class Timeout(DecoratorNode):
    """Halts the child and returns FAILURE when it is still RUNNING `msec` after it started.

    Time comes from the tree's clock; the deadline is checked at each tick.
    `msec` 0 means no timeout (as in BT.CPP).
    """

    ID = "Timeout"
    DESCRIPTION = "FAILURE (and halt the child) if it runs longer than msec"
    PORTS = {"msec": PortInfo("msec", "input", int, description=
                              "after a certain amount of time, halt() the child if it is still running")}

    STATE = (("started", False), ("deadline", 0.0))
    started: bool
    deadline: float | None

    def _tick(self) -> Status:
        clock = self.ctx.clock
        if not self.started:
            msec = self._ports["msec"]
            if msec.__class__ is _Pointer:
                msec = msec.read(self)
            self.started = True
            self.set_status(RUNNING)
            self.deadline = clock.now() + msec / 1000.0 if msec > 0 else None
        c = self.children[0]
        if self.deadline is not None and c.status is RUNNING and clock.now() >= self.deadline - EPS:
            self.reset_child()
            self.started = False
            return FAILURE
        cs = c.execute_tick()
        if cs is SUCCESS or cs is FAILURE:
            self.started = False
            self.reset_child()
        return cs

    def _halt(self) -> None:
        self.started = False
        DecoratorNode._halt(self)


class Delay(DecoratorNode):
    """Returns RUNNING for `delay_msec`, then ticks the child (time from the tree's clock)."""

    ID = "Delay"
    DESCRIPTION = "wait delay_msec, then tick the child"
    PORTS = {"delay_msec": PortInfo("delay_msec", "input", int, description=
                                    "tick the child after a few milliseconds")}

    STATE = (("started", False), ("until", 0.0))
    started: bool
    until: float

    def _tick(self) -> Status:
        clock = self.ctx.clock
        if not self.started:
            msec = self._ports["delay_msec"]
            if msec.__class__ is _Pointer:
                msec = msec.read(self)
            self.started = True
            self.set_status(RUNNING)
            self.until = clock.now() + msec / 1000.0
        if clock.now() >= self.until - EPS:
            cs = self.children[0].execute_tick()
            if cs is SUCCESS or cs is FAILURE:
                self.started = False
                self.reset_child()
            return cs
        return RUNNING

    def _halt(self) -> None:
        self.started = False
        DecoratorNode._halt(self)


class SubTree(DecoratorNode):
    """An instance of another `<BehaviorTree>`, with its own blackboard (ports remapped)."""

    ID = "SubTree"
    KIND = "SubTree"
    DESCRIPTION = "an instance of another tree, with its own (remapped) blackboard"

    STATE = (("subtree_id", ""),)
    subtree_id: str

    def _tick(self) -> Status:
        if self.status is IDLE:
            self.set_status(RUNNING)
        c = self.children[0]
        cs = c.execute_tick()
        if cs is SUCCESS or cs is FAILURE:
            self.reset_child()
        elif cs is IDLE:
            raise self._idle_child()
        return cs


DECORATORS = [Inverter, ForceSuccess, ForceFailure, KeepRunningUntilFailure, Repeat, RetryUntilSuccessful,
              RunOnce, Timeout, Delay, SubTree]

__all__ = [c.__name__ for c in DECORATORS] + ["DECORATORS", "LogicError"]
