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
lets only bt_interp's own stops through (`bt_interp.interrupts`).  A result is a bool or a
Status and nothing else: `1`, `0`, `1.0` or `"SUCCESS"` are plugin errors.
"""

from __future__ import annotations

from typing import Any, Callable, Generator

from ..errors import BadResult  # its home is bt_interp.errors; imported here as before
from ..status import Status
from .base import FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS, LeafNode, Node

# Status hashes by identity, so only the members themselves match (1 == True does not sneak in);
# bools are tested with `is` before the lookup
_RESULT = {SUCCESS: SUCCESS, FAILURE: FAILURE}
_RESULT_WITH_SKIP = {**_RESULT, SKIPPED: SKIPPED}


def _bad(node: Any, value: Any, what: str) -> BadResult:
    return BadResult(f"node '{node.path}' returned {value!r}; {what}", node.loc,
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
            s = self._fail(exc)
        else:
            if r is True:
                s = SUCCESS
            elif r is False:
                s = FAILURE
            else:
                try:
                    s = _RESULT[r]
                except (KeyError, TypeError):
                    s = self._bad_result(r)
        return s

    def _bad_result(self, r: Any) -> Status:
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
        if value is True:
            return SUCCESS
        if value is False:
            return FAILURE
        try:
            return _RESULT_WITH_SKIP[value]
        except (KeyError, TypeError):
            if value is None:
                return self._fail(_bad(self, value, "a generator action must `return` its result"))
            return self._fail(_bad(self, value, "an action must return a bool or Status"))

    def _halt(self) -> None:
        g = self.gen
        self.gen = None
        self.status = IDLE  # before the generator's cleanup runs, as a halt is reported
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

__all__ = ["contain", "FunctionCondition", "FunctionAction", "GeneratorAction", "BadResult", "LEAF_CLASSES", "Status"]
