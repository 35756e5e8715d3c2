"""Tick-time problems of the built-in nodes are failures of the node that found them.

A plugin's errors have always gone through the tree's error policy (`Node._fail`: FAILURE,
reported once, or `NodeExecutionError` and exit 3 in strict mode).  The same problems found
by a built-in while it ticks (`bt_interp.errors.TICK_TIME_ERRORS`: a port reading a blackboard
entry that is not set, a script failing while it runs, a `LogicError` such as a Parallel
with fewer children than its threshold) go the same way here, so a `<Sleep msec="{m}"/>`
with `m` never set fails like a plugin leaf reading `{m}` does, and the safety branch runs.

`guard(nodes)` gives each built-in node that can raise such a problem an instance `tick` that
catches it at that node: the node is halted (its running children clean up), then its status
is what the policy returns (FAILURE, or the policy raises in strict mode).  A node of a user's
own class (`Registry.register_class`) is contained by the builder already (`nodes.leaves.contain`);
here it also gets the check BT.CPP's parents make, that a tick never returns IDLE, located at
that node instead of at its parent.

Nodes that cannot raise one at tick time are left alone (no cost): the fast path's composites
(their only tick-time error is an IDLE child, caught at the child), the constants, the plugin
leaves (contained by their own class) and the decorators without a `{key}` port.

This is the shape `Node.execute_tick()` (issue 16, the tick contract) takes over: there the
same catch sits once, in the base class, and this module goes away.
"""

from __future__ import annotations

from typing import Any, Callable

from .errors import TICK_TIME_ERRORS, LogicError
from .status import IDLE, Status

_SAFE: frozenset[type] | None = None
_OURS: frozenset[type] | None = None


def _classes() -> tuple[frozenset[type], frozenset[type]]:
    """(the built-ins that raise nothing at tick time unless a port reads the blackboard,
    every class of bt_interp's own)."""
    global _SAFE, _OURS
    if _SAFE is None or _OURS is None:
        from .nodes import BUILTIN_CLASSES
        from .nodes import actions, controls, decorators
        from .nodes.leaves import LEAF_CLASSES
        _SAFE = frozenset({
            controls.Sequence, controls.AsyncSequence, controls.SequenceWithMemory, controls.Fallback,
            controls.AsyncFallback, controls.ReactiveSequence, controls.ReactiveFallback,
            actions.AlwaysSuccess, actions.AlwaysFailure, actions.Sleep,
            decorators.Inverter, decorators.ForceSuccess, decorators.ForceFailure,
            decorators.KeepRunningUntilFailure, decorators.RunOnce, decorators.SubTree, decorators.Repeat,
            decorators.RetryUntilSuccessful, decorators.Timeout, decorators.Delay,
        } | set(LEAF_CLASSES.values()))
        _OURS = frozenset(BUILTIN_CLASSES) | frozenset(LEAF_CLASSES.values())
    return _SAFE, _OURS


def needs_guard(node: Any) -> str | None:
    """"errors" (a built-in that may raise a tick-time problem), "idle" (a user's node class:
    check it never returns IDLE) or None."""
    from .nodes.base import _Pointer
    safe, ours = _classes()
    cls = type(node)
    if cls not in ours:
        return "idle"
    if cls not in safe:
        return "errors"
    if any(v.__class__ is _Pointer for v in node._ports.values()):
        return "errors"
    return None


def _errors_guard(node: Any, inner: Callable[[], Status]) -> Callable[[], Status]:
    def tick() -> Status:
        try:
            return inner()
        except TICK_TIME_ERRORS as exc:
            return fail(node, exc)
    return tick


def _idle_guard(node: Any, inner: Callable[[], Status]) -> Callable[[], Status]:
    def tick() -> Status:
        s = inner()
        if s is IDLE:
            return fail(node, LogicError(f"node '{node.path}' returned IDLE, which a node's tick may not return",
                                         node.loc, hint="return SUCCESS, FAILURE or RUNNING (SKIPPED: not ticked)",
                                         code="logic-error"))
        return s
    return tick


def fail(node: Any, exc: BaseException) -> Status:
    """End `node`'s tick on a tick-time problem: halt what it runs, then the policy decides
    (FAILURE, reported once; in strict mode it raises `NodeExecutionError`)."""
    node.halt()
    s: Status = node._fail(exc)
    node.status = s
    if s is not node._last:
        node._note(s)
    return s


def guard(nodes: list[Any]) -> int:
    """Install the tick-time guards on the nodes that need one (`needs_guard`). Returns how many."""
    n = 0
    for node in nodes:
        what = needs_guard(node)
        if what is None:
            continue
        node.tick = (_errors_guard if what == "errors" else _idle_guard)(node, node.tick)
        n += 1
    return n


__all__ = ["guard", "needs_guard", "fail"]
