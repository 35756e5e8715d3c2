"""Runtime leaves that run plugin callables.

* `FunctionCondition`: a plain function, called every tick; returns bool or Status.
* `FunctionAction`: a plain function used as a synchronous action (SUCCESS/FAILURE).
* `GeneratorAction`: a generator function, BT.CPP's StatefulActionNode: entering it is
  `onStart`, each resume `onRunning`, each `yield` means RUNNING, its `return` value is
  the result and `generator.close()` is `onHalted` (so `finally` blocks run on halt).

`call` is a zero-argument callable prepared at build time (`bt_interp.build`) that
passes the plugin its ports and context, so the tick path does no argument work.
Whatever the plugin raises (any `BaseException`: `SystemExit`, its own `KeyboardInterrupt`,
an exception whose `__str__` raises) goes to the tree's error policy (`Node._fail`), which
lets only bt_interp's own stops through (`bt_interp.core.interrupts`).  A result is a bool or a
Status and nothing else: `1`, `0`, `1.0` or `"SUCCESS"` are plugin errors.  A result is told by
identity alone (`r is True`, `r is SUCCESS`): the plugin's object is never hashed, compared or asked
its truth, so an object whose `__hash__`, `__eq__` or `__bool__` raises is a bad result like any other,
and its message shows it through `shown()`, which cannot raise.

The fast path (`bt_interp.engine.fastpath`) inlines a function leaf's tick in its parent's generated code:
the call, the containment of what it raises and the two identity tests; everything else (a bad
result, a plugin error) goes through these classes' own `_bad_result` / `_result` / `_fail`.
"""

from __future__ import annotations

from typing import Any, Callable, Generator

from ..core.errors import BadResult  # its home is bt_interp.core.errors; imported here as before
from ..core.interrupts import is_stop
from ..core.status import Status
from .base import FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS, LeafNode, Node

#: the longest text of a plugin's result shown in a message
SHOWN_MAX = 200


def shown(value: Any) -> str:
    """`repr(value)` for a message about a plugin's result: at most `SHOWN_MAX` characters, and
    never an exception (a `__repr__` that raises or returns no string, an int too long to print)."""
    try:
        text = repr(value)
    except BaseException as exc:  # noqa: BLE001 - the plugin's object, not our error
        if is_stop(exc):
            raise
        return f"<a {type(value).__name__} that cannot be shown: its repr raised {type(exc).__name__}>"
    if type(text) is not str:
        return f"<a {type(value).__name__} that cannot be shown>"
    return text if len(text) <= SHOWN_MAX else text[:SHOWN_MAX] + f"... ({len(text)} characters)"


def _bad(node: Any, value: Any, what: str) -> BadResult:
    return BadResult(f"node '{node.path}' returned {shown(value)}; {what}", node.loc,
                     hint="return True/False or Status.SUCCESS/Status.FAILURE"
                     + (", or make it a generator that yields while running" if "RUNNING" in what else ""))


class FunctionCondition(LeafNode):
    KIND = "Condition"
    WHAT = "a condition must return a bool or Status.SUCCESS/FAILURE"

    STATE = (("call", None),)
    call: Callable[[], Any]

    def _tick(self) -> Status:
        try:
            r = self.call()
        except BaseException as exc:  # noqa: BLE001 - a plugin's failure must not crash the tree
            return self._fail(exc)
        if r is True:
            return SUCCESS
        if r is False:
            return FAILURE
        if r is SUCCESS or r is FAILURE:
            return r
        return self._bad_result(r)

    def _bad_result(self, r: Any) -> Status:
        """Anything but True, False, SUCCESS or FAILURE: a plugin error at this node."""
        return self._fail(_bad(self, r, self.WHAT))


class FunctionAction(FunctionCondition):
    KIND = "Action"
    WHAT = "an action must return a bool or Status.SUCCESS/FAILURE"

    def _bad_result(self, r: Any) -> Status:
        if r is RUNNING:
            return self._fail(_bad(self, r, "a plain function action cannot return RUNNING"))
        return self._fail(_bad(self, r, self.WHAT))


class GeneratorAction(LeafNode):
    KIND = "Action"

    STATE = (("call", None), ("gen", None))
    call: Callable[[], Any]
    gen: Generator[Any, Any, Any] | None

    def _tick(self) -> Status:
        st = self.status
        if st is IDLE or st is RUNNING:
            try:
                if st is IDLE:
                    g = self.gen = self.call()  # onStart
                else:
                    g = self.gen                # onRunning
                next(g)
                s = RUNNING
            except StopIteration as stop:
                self.gen = None
                s = self._result(stop.value)
            except BaseException as exc:  # noqa: BLE001
                self.gen = None
                s = self._fail(exc)
        else:
            # completed and not reset by the parent: BT.CPP returns the same status again
            s = st
        return s

    def _result(self, value: Any) -> Status:
        """The generator's `return` value as a status (told by identity, see the module docstring)."""
        if value is True or value is SUCCESS:
            return SUCCESS
        if value is False or value is FAILURE:
            return FAILURE
        if value is SKIPPED:
            skipped: Status = SKIPPED
            return skipped
        if value is None:
            return self._fail(_bad(self, value, "a generator action must `return` its result"))
        return self._fail(_bad(self, value, "an action must return a bool or Status"))

    def _halt(self) -> None:
        g = self.gen
        self.gen = None
        self.set_status(IDLE)  # before the generator's cleanup runs, as a halt is reported
        if g is not None:
            try:
                g.close()
            except BaseException as exc:  # noqa: BLE001 - cleanup failed: report, keep halting
                self._fail(exc)


def contain(node: Node) -> Node:
    """A node of a user's own class (`Registry.register_class`) is plugin code too: what its `_tick`
    or `_halt` raises is a plugin error at that node (FAILURE, reported once), as for a function
    (`Node._tick_error`, `Node.halt_node`)."""
    node._contained = True
    return node


LEAF_CLASSES = {"condition": FunctionCondition, "action": FunctionAction, "generator": GeneratorAction}

__all__ = ["shown", "contain", "FunctionCondition", "FunctionAction", "GeneratorAction", "BadResult", "LEAF_CLASSES", "Status"]
