"""Control nodes, with BehaviorTree.CPP 4.8 semantics (`src/controls/*.cpp`).

Each class states its rules; the code follows BT.CPP's, including its quirks:

* a control sets itself RUNNING before ticking children, and a SKIPPED result
  is returned without being stored (so a node whose children were all skipped
  keeps the RUNNING it set);
* "reset" a child = halt it if RUNNING, then set it IDLE;
* the asynchronous variants (and SequenceWithMemory, Repeat and Retry, as in
  BT.CPP 4.8) return RUNNING after a child that was IDLE succeeded, so the
  tree yields between children (`tickExactlyOnce` semantics).
"""

from __future__ import annotations

from typing import Any

from .ports import PortInfo
from .base import FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS, ControlNode, LogicError, Status, _Pointer
from .composite import CompositeRule


class _Composite(ControlNode):
    """Sequence, Fallback and their variants: one rule each, declared by the class attributes
    below. The class's `_tick` is the reference, written out as BT.CPP's `sequence_node.cpp` and
    `reactive_sequence.cpp` are (one switch over the child's status); the fast path
    (`bt_interp.engine.fastpath`) compiles the same rule (`RULE`, `nodes.composite`), unrolled for a node's
    exact children, and tests/test_fastpath_equivalence.py ticks both on random trees."""

    REACTIVE = False
    GO_ON = SUCCESS
    STOP = FAILURE
    DONE = SUCCESS
    ASYNC = False
    KEEP_POSITION = False
    RULE: CompositeRule

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        cls.RULE = CompositeRule(cls.REACTIVE, cls.GO_ON, cls.STOP, cls.DONE, cls.ASYNC, cls.KEEP_POSITION)


class _MemoryComposite(_Composite):
    """Sequence and Fallback: one algorithm, with the roles of SUCCESS and FAILURE swapped.

    Children are ticked left to right from the remembered one; GO_ON moves to the next child,
    STOP resets all children and is returned, RUNNING is returned (the next tick resumes at
    that child), SKIPPED moves on; after the last child: reset all, DONE (SKIPPED if all were
    skipped). The Async variants return RUNNING after a child that was IDLE gave GO_ON.
    """

    STATE = (("idx", 0), ("skipped", 0))
    idx: int
    skipped: int

    def _tick(self) -> Status:
        go_on, stop = self.GO_ON, self.STOP
        children = self.children
        n = len(children)
        st = self.status
        if st is IDLE or st is SKIPPED:       # a new activation: nothing skipped yet
            self.skipped = 0
        self.set_status(RUNNING)
        idx = self.idx
        while idx < n:
            child = children[idx]
            prev = child.status
            cs = child.execute_tick()
            if cs is go_on:
                idx += 1
                if self.ASYNC and prev is IDLE and idx < n:   # yield between children
                    self.idx = idx
                    return RUNNING
            elif cs is stop:
                if self.KEEP_POSITION:          # SequenceWithMemory: resume at the failed child
                    self.idx = idx
                    self.halt_children(idx)
                else:
                    self.reset_children()
                    self.idx = 0
                return stop
            elif cs is RUNNING:
                self.idx = idx
                return RUNNING
            elif cs is SKIPPED:
                idx += 1
                self.skipped += 1
            else:                               # IDLE: BT.CPP throws a LogicError
                return self._tick_error(self._idle_child())
        all_skipped = self.skipped == n
        self.reset_children()
        self.idx = 0
        self.skipped = 0
        return SKIPPED if all_skipped else self.DONE

    def _halt(self) -> None:
        self.idx = 0
        self.skipped = 0
        ControlNode._halt(self)


class Sequence(_MemoryComposite):
    """Ticks children left to right, remembering the running one.

    - a child RUNNING: return RUNNING (the next tick resumes at that child);
    - a child FAILURE: reset all children, return FAILURE;
    - all SUCCESS (or SKIPPED): reset all, return SUCCESS (SKIPPED if all skipped).
    Earlier children are not re-checked while a later one runs: use ReactiveSequence for that.
    """

    ID = "Sequence"
    DESCRIPTION = "Tick children in order; FAILURE on the first failure; resumes the running child"


class AsyncSequence(Sequence):
    """Sequence that returns RUNNING after each child that succeeds on its first tick."""

    ID = "AsyncSequence"
    ASYNC = True
    DESCRIPTION = "Sequence that yields (returns RUNNING) between children"


class SequenceWithMemory(_MemoryComposite):
    """Like Sequence, but a FAILURE does not restart from the first child.

    - a child FAILURE: halt the children from the failed one on, return FAILURE; the
      next tick starts again at the failed child;
    - as in BT.CPP 4.8, returns RUNNING after a child that was IDLE succeeded;
    - a halt keeps the position (BT.CPP 4.8 only resets the children).
    """

    ID = "SequenceWithMemory"
    ASYNC = True
    KEEP_POSITION = True
    DESCRIPTION = "Sequence that retries from the failed child instead of the first"

    def _halt(self) -> None:
        ControlNode._halt(self)


class Fallback(_MemoryComposite):
    """Ticks children left to right until one does not fail.

    - a child RUNNING: return RUNNING (resume there next tick);
    - a child SUCCESS: reset all, return SUCCESS;
    - all FAILURE (or SKIPPED): reset all, return FAILURE (SKIPPED if all skipped).
    """

    ID = "Fallback"
    GO_ON = FAILURE
    STOP = SUCCESS
    DONE = FAILURE
    DESCRIPTION = "Tick children in order until one succeeds; resumes the running child"


class AsyncFallback(Fallback):
    """Fallback that returns RUNNING after each child that fails on its first tick."""

    ID = "AsyncFallback"
    ASYNC = True
    DESCRIPTION = "Fallback that yields (returns RUNNING) between children"


class _Reactive(_Composite):
    """ReactiveSequence and ReactiveFallback: every child from the first on every tick.

    GO_ON goes on to the next child; RUNNING halts every other child and is returned; STOP
    resets all and is returned; SKIPPED resets that child and goes on; after the last child:
    reset all, DONE (SKIPPED if all were skipped).
    """

    REACTIVE = True

    def _tick(self) -> Status:
        go_on, stop = self.GO_ON, self.STOP
        self.set_status(RUNNING)
        all_skipped = True
        children = self.children
        for i, child in enumerate(children):
            cs = child.execute_tick()
            if cs is go_on:
                all_skipped = False
            elif cs is stop:
                self.reset_children()
                return stop
            elif cs is RUNNING:                 # halt every other child
                for j, other in enumerate(children):
                    if j != i:
                        if other.status is RUNNING:
                            other.halt_node()
                        other.set_status(IDLE)
                return RUNNING
            elif cs is SKIPPED:
                if child.status is RUNNING:
                    child.halt_node()
                child.set_status(IDLE)
            else:                               # IDLE: BT.CPP throws a LogicError
                return self._tick_error(self._idle_child())
        self.reset_children()
        return SKIPPED if all_skipped else self.DONE


class ReactiveSequence(_Reactive):
    """Ticks every child from the first on every tick (the paper's memoryless Sequence).

    - a child RUNNING: halt every other child, return RUNNING;
    - a child FAILURE: reset all, return FAILURE;
    - a child SKIPPED: reset it and go on;
    - all SUCCESS: reset all, return SUCCESS (SKIPPED if all skipped).
    Conditions before a running action are re-checked at the tick rate; when one fails,
    the running action is halted.
    """

    ID = "ReactiveSequence"
    DESCRIPTION = "Re-tick all children every tick; a failure halts the running child"

    @classmethod
    def check_spec(cls, spec: Any, compile_script: Any = None) -> list[Any]:
        """The build rule this class adds (`bt_interp.loading.rules.node_class_rules`): one AsyncSequence child at most."""
        if sum(c.id == "AsyncSequence" for c in spec.children) > 1:
            from ..core.errors import Diagnostic
            return [Diagnostic("a ReactiveSequence cannot have more than one AsyncSequence child (as in BT.CPP)",
                               spec.loc, code="children")]
        return []


class ReactiveFallback(_Reactive):
    """Ticks every child from the first on every tick (the paper's memoryless Fallback).

    - a child RUNNING: halt every other child, return RUNNING;
    - a child SUCCESS: reset all, return SUCCESS;
    - a child SKIPPED: reset it and go on;
    - all FAILURE: reset all, return FAILURE (SKIPPED if all skipped).
    """

    ID = "ReactiveFallback"
    GO_ON = FAILURE
    STOP = SUCCESS
    DONE = FAILURE
    DESCRIPTION = "Re-tick all children every tick until one succeeds"


def _threshold(value: int, n: int) -> int:
    return max(n + value + 1, 0) if value < 0 else value


class Parallel(ControlNode):
    """Ticks all children that have not completed yet, every tick.

    - SUCCESS when `success_count` children succeeded (negative: n + value + 1; -1 = all);
    - FAILURE when `failure_count` children failed, or success became impossible;
    - on either, the running children are halted and all reset. Otherwise RUNNING.
    The paper's Parallel with threshold M of N is `success_count="M" failure_count="N-M+1"`.
    """

    ID = "Parallel"
    DESCRIPTION = "Tick all children; succeed or fail by thresholds"
    PORTS = {
        "success_count": PortInfo("success_count", "input", int, -1,
                                  "number of children that must succeed (negative: n + value + 1)"),
        "failure_count": PortInfo("failure_count", "input", int, 1,
                                  "number of children that must fail (negative: n + value + 1)"),
    }

    STATE = (("completed", set), ("success", 0), ("failure", 0))
    completed: set[int]
    success: int
    failure: int

    def _tick(self) -> Status:
        ps = self._ports
        succ_raw = ps["success_count"]
        fail_raw = ps["failure_count"]
        if succ_raw.__class__ is _Pointer:
            succ_raw = succ_raw.read(self)
        if fail_raw.__class__ is _Pointer:
            fail_raw = fail_raw.read(self)
        children = self.children
        n = len(children)
        need_success = _threshold(succ_raw, n)
        need_failure = _threshold(fail_raw, n)
        if n < need_success:
            raise LogicError(f"[{self.path}]: Parallel has {n} children, fewer than success_count "
                             f"{need_success}: it can never succeed", self.loc)
        if n < need_failure:
            raise LogicError(f"[{self.path}]: Parallel has {n} children, fewer than failure_count "
                             f"{need_failure}: it can never fail", self.loc)
        self.set_status(RUNNING)
        skipped = 0
        completed = self.completed
        s = None
        for i in range(n):
            if i not in completed:
                cs = children[i].execute_tick()
                if cs is SKIPPED:
                    skipped += 1
                elif cs is SUCCESS:
                    completed.add(i)
                    self.success += 1
                elif cs is FAILURE:
                    completed.add(i)
                    self.failure += 1
                elif cs is not RUNNING:
                    raise self._idle_child()
            if self.success >= need_success or (succ_raw < 0 and self.success + skipped >= need_success):
                self._clear()
                self.reset_children()
                s = SUCCESS
                break
            if (n - self.failure) < need_success or self.failure == need_failure:
                self._clear()
                self.reset_children()
                s = FAILURE
                break
        if s is None:
            s = SKIPPED if skipped == n else RUNNING
        return s

    def _clear(self) -> None:
        self.completed.clear()
        self.success = 0
        self.failure = 0

    def _halt(self) -> None:
        self._clear()
        ControlNode._halt(self)


class ParallelAll(ControlNode):
    """Ticks all children until every one has completed.

    Then FAILURE if at least `max_failures` failed (negative: n + value + 1), else SUCCESS.
    """

    ID = "ParallelAll"
    DESCRIPTION = "Tick all children until all complete; FAILURE if max_failures failed"
    PORTS = {
        "max_failures": PortInfo("max_failures", "input", int, 1,
                                 "FAILURE if at least this many children failed (negative: n + value + 1)"),
    }

    STATE = (("completed", set), ("failure", 0))
    completed: set[int]
    failure: int

    def _tick(self) -> Status:
        raw = self._ports["max_failures"]
        if raw.__class__ is _Pointer:
            raw = raw.read(self)
        children = self.children
        n = len(children)
        threshold = _threshold(raw, n)
        if n < threshold:
            raise LogicError(f"[{self.path}]: ParallelAll has {n} children, fewer than max_failures "
                             f"{threshold}: it can never fail", self.loc)
        self.set_status(RUNNING)
        skipped = 0
        completed = self.completed
        for i in range(n):
            if i in completed:
                continue
            cs = children[i].execute_tick()
            if cs is SUCCESS:
                completed.add(i)
            elif cs is FAILURE:
                completed.add(i)
                self.failure += 1
            elif cs is SKIPPED:
                skipped += 1
            elif cs is not RUNNING:
                raise self._idle_child()
        if skipped == n:
            s = SKIPPED
        elif skipped + len(completed) >= n:
            self.halt_children()
            completed.clear()
            s = FAILURE if self.failure >= threshold else SUCCESS
            self.failure = 0
        else:
            s = RUNNING
        return s

    def _halt(self) -> None:
        self.completed.clear()
        self.failure = 0
        ControlNode._halt(self)


class IfThenElse(ControlNode):
    """2 or 3 children: if the first succeeds tick the second, else the third (or FAILURE).

    The condition is not re-evaluated while the chosen branch is RUNNING.
    """

    ID = "IfThenElse"
    CHILDREN = (2, 3)
    DESCRIPTION = "if child 1 succeeds tick child 2, else child 3 (or FAILURE)"

    STATE = (("branch", 0),)
    branch: int

    def _tick(self) -> Status:
        children = self.children
        n = len(children)
        self.set_status(RUNNING)
        s = None
        if self.branch == 0:
            cs = children[0].execute_tick()
            if cs is RUNNING:
                s = RUNNING
            elif cs is SUCCESS:
                self.branch = 1
            elif cs is FAILURE:
                if n == 3:
                    self.branch = 2
                else:
                    s = FAILURE
            # SKIPPED: falls through to the error below, as in BT.CPP
        if s is None:
            if self.branch > 0:
                bs = children[self.branch].execute_tick()
                if bs is RUNNING:
                    s = RUNNING
                else:
                    self.reset_children()
                    self.branch = 0
                    s = bs
            else:
                raise LogicError(f"[{self.path}]: IfThenElse: the condition child returned "
                                 f"an unexpected status", self.loc)
        return s

    def _halt(self) -> None:
        self.branch = 0
        ControlNode._halt(self)


class WhileDoElse(ControlNode):
    """2 or 3 children: the condition is re-evaluated every tick (reactive IfThenElse).

    When the condition changes, the branch that was running is halted.
    """

    ID = "WhileDoElse"
    CHILDREN = (2, 3)
    DESCRIPTION = "reactive if/then/else: re-checks child 1 every tick"

    def _tick(self) -> Status:
        children = self.children
        n = len(children)
        self.set_status(RUNNING)
        cs = children[0].execute_tick()
        if cs is RUNNING:
            s = RUNNING
        else:
            s = IDLE
            if cs is SUCCESS:
                if n == 3:
                    self.halt_child(2)
                s = children[1].execute_tick()
            elif cs is FAILURE:
                if n == 3:
                    self.halt_child(1)
                    s = children[2].execute_tick()
                else:
                    s = FAILURE
            if s is not RUNNING:
                self.reset_children()
        if s is IDLE:
            # the condition was SKIPPED: BT.CPP ends up setting IDLE, which it forbids
            raise LogicError(f"[{self.path}]: WhileDoElse: the condition child was skipped", self.loc)
        return s


def _to_int(s: str, enums: dict[str, int] | None) -> int | None:
    if enums and s in enums:
        return enums[s]
    t = s
    try:
        # std::from_chars accepts a leading '-' but no '+' or whitespace
        if not t or t[0] in "+ \t" or t[-1] in " \t":
            return None
        return int(t, 10)
    except ValueError:
        return None


def _to_real(s: str) -> float | None:
    t = s
    if not t or t[0] in "+ \t" or t.lower() in ("inf", "-inf", "nan", "infinity", "-infinity"):
        if t.lower() not in ("inf", "-inf", "nan", "infinity", "-infinity"):
            return None
    try:
        return float(t)
    except ValueError:
        return None


def switch_equal(v1: str, v2: str, enums: dict[str, int] | None = None) -> bool:
    """BT.CPP's `CheckStringEquality`: equal as strings, else as ints (enums too), else as reals."""
    if v1 == v2:
        return True
    i1, i2 = _to_int(v1, enums), _to_int(v2, enums)
    if i1 is not None and i2 is not None and i1 == i2:
        return True
    r1, r2 = _to_real(v1), _to_real(v2)
    if r1 is not None and r2 is not None and abs(r1 - r2) <= 1e-12 * max(1.0, abs(r1), abs(r2)):
        return True
    return False


class _Switch(ControlNode):
    """N cases + a default child: ticks the child whose `case_K` equals `variable`.

    A running child is halted when the match changes.
    """

    CASES = 0

    STATE = (("running", -1),)
    running: int

    def _read(self, name: str) -> str | None:
        v = self._ports.get(name)
        if v is None:
            return None
        if v.__class__ is _Pointer:
            value = self.blackboard.get(v.key, _UNSET)
            if value is _UNSET:
                return None
            return _as_string(value)
        constant: str = v  # converted to str at build time
        return constant

    def _tick(self) -> Status:
        n_cases = self.CASES
        children = self.children
        if len(children) != n_cases + 1:
            raise LogicError(f"[{self.path}]: Switch{n_cases} needs {n_cases + 1} children "
                             f"(one per case and a default)", self.loc)
        match = n_cases
        variable = self._read("variable")
        if variable is not None:
            enums = self.blackboard.enums
            for i in range(n_cases):
                value = self._read(f"case_{i + 1}")
                if value is not None and switch_equal(variable, value, enums):
                    match = i
                    break
        if self.running != -1 and self.running != match:
            self.halt_child(self.running)
        s = children[match].execute_tick()
        if s is SKIPPED:
            self.running = -1
        elif s is RUNNING:
            self.running = match
        else:
            self.reset_children()
            self.running = -1
        # BT.CPP's Switch does not set itself RUNNING before ticking the child
        return s

    def _halt(self) -> None:
        self.running = -1
        ControlNode._halt(self)


_UNSET = object()


def _as_string(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and value.is_integer():
        return repr(value)
    return str(value)


def _switch_class(n: int) -> type:
    ports = {"variable": PortInfo("variable", "input", str, None, "the value to match")}
    for i in range(1, n + 1):
        ports[f"case_{i}"] = PortInfo(f"case_{i}", "input", str, None, f"value of case {i}")
    return type(f"Switch{n}", (_Switch,), {
        "ID": f"Switch{n}", "CASES": n, "CHILDREN": (n + 1, n + 1), "PORTS": ports,
        "DESCRIPTION": f"tick the child whose case_K equals variable ({n} cases + default)",
        "__doc__": _Switch.__doc__,
    })


Switch2, Switch3, Switch4, Switch5, Switch6 = (_switch_class(n) for n in range(2, 7))


class TryCatch(ControlNode):
    """(BT.CPP 4.10) Children 1..n-1 are the try block (a sequence), the last is the catch.

    - the try block succeeds: SUCCESS;
    - a try child fails: reset, tick the catch child until it completes, then FAILURE;
    - `catch_on_halt`: when halted during the try block, the catch child runs once.
    """

    ID = "TryCatch"
    CHILDREN = (2, None)
    DESCRIPTION = "try children in sequence; on failure run the last child, then FAILURE"
    PORTS = {"catch_on_halt": PortInfo("catch_on_halt", "input", bool, False,
                                       "if true, run the catch child when halted during the try block")}

    STATE = (("idx", 0), ("skipped", 0), ("in_catch", False))
    idx: int
    skipped: int
    in_catch: bool

    def _tick(self) -> Status:
        children = self.children
        st = self.status
        if st is IDLE or st is SKIPPED:
            self.skipped = 0
            self.in_catch = False
        self.set_status(RUNNING)
        n_try = len(children) - 1
        if self.in_catch:
            cs = children[-1].execute_tick()
            if cs is RUNNING:
                return RUNNING
            self.reset_children()
            self.idx = 0
            self.in_catch = False
            return FAILURE
        while self.idx < n_try:
            cs = children[self.idx].execute_tick()
            if cs is RUNNING:
                return RUNNING
            if cs is FAILURE:
                self.reset_children()
                self.idx = 0
                self.in_catch = True
                return self._tick()
            if cs is SUCCESS:
                self.idx += 1
            elif cs is SKIPPED:
                self.idx += 1
                self.skipped += 1
            else:
                raise self._idle_child()
        all_skipped = self.skipped == n_try
        self.reset_children()
        self.idx = 0
        self.skipped = 0
        return SKIPPED if all_skipped else SUCCESS

    def _halt(self) -> None:
        catch_on_halt = self.input("catch_on_halt", False)
        children = self.children
        if catch_on_halt and not self.in_catch and self.status is not IDLE and len(children) >= 2:
            for i in range(len(children) - 1):
                self.halt_child(i)
            if children[-1].execute_tick() is RUNNING:
                self.halt_child(len(children) - 1)
        self.idx = 0
        self.skipped = 0
        self.in_catch = False
        ControlNode._halt(self)


CONTROLS = [Sequence, AsyncSequence, SequenceWithMemory, Fallback, AsyncFallback, ReactiveSequence,
            ReactiveFallback, Parallel, ParallelAll, IfThenElse, WhileDoElse, Switch2, Switch3, Switch4,
            Switch5, Switch6, TryCatch]
