"""Scripted pre- and post-conditions on any node (`_skipIf`, `_while`, `_onSuccess`, ...).

BT.CPP 4.8 `TreeNode::executeTick` / `checkPreConditions` / `checkPostConditions`:

* pre-conditions, checked in the order `_failureIf`, `_successIf`, `_skipIf`, `_while`,
  only when the node is IDLE: the first of `_failureIf`/`_successIf`/`_skipIf` that is true
  returns FAILURE/SUCCESS/SKIPPED without ticking the node; a false `_while` returns SKIPPED;
* while the node is RUNNING only `_while` is re-checked: false halts the node and returns SKIPPED;
* after a tick that completed the node: `_onSuccess` or `_onFailure`, then `_post`;
* `_onHalted` runs when the node is halted.

Scripts are compiled once, at build time, into a `Conditions` on the node (`node._conds`);
`Node.execute_tick` runs them (`before`, `after`) around the node's own `_tick()`.  A node
without conditions pays nothing (one flag, `node._guarded`, is false).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from ..core.errors import BuildError, Diagnostic, ScriptError
from ..core.model import NodeSpec
from ..core.status import FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS, Status

PRE_ORDER = ("_failureIf", "_successIf", "_skipIf", "_while")
_PRE_RESULT = {"_failureIf": FAILURE, "_successIf": SUCCESS, "_skipIf": SKIPPED}


def compile_attr(spec: NodeSpec, attr: str) -> Any:
    from ..script import compile_script
    return compile_script(spec.conditions[attr], spec.attr_loc(attr))


def attach(node: Any, spec: NodeSpec) -> None:
    diags: list[Diagnostic] = []
    compiled = {}
    try:
        import bt_interp.script  # noqa: F401
    except ImportError:
        raise BuildError([Diagnostic(f"node '{spec.display_name}' uses {', '.join(spec.conditions)}, which "
                                     f"needs the script language", spec.loc, code="script")]) from None
    for attr in spec.conditions:
        try:
            compiled[attr] = compile_attr(spec, attr)
        except ScriptError as exc:
            diags.extend(exc.diagnostics)
    if diags:
        raise BuildError(diags)

    bb = node.blackboard
    pre = tuple((_PRE_RESULT.get(a), a == "_while", _check(compiled[a], bb)) for a in PRE_ORDER if a in compiled)
    while_check = _check(compiled["_while"], bb) if "_while" in compiled else None
    conds = Conditions(bb, pre, while_check, compiled.get("_onSuccess"), compiled.get("_onFailure"),
                       compiled.get("_post"))
    node._conds = conds
    if pre or conds.on_success is not None or conds.on_failure is not None or conds.post is not None:
        node._guarded = True
    on_halted = compiled.get("_onHalted")
    if on_halted is not None:
        def run_on_halted(n: Any, code: Any = on_halted) -> None:
            try:
                code.run(bb)
            except ScriptError as exc:
                n._fail(exc)
        node._on_halted = run_on_halted


@dataclass(slots=True)
class Conditions:
    """A node's compiled pre/post conditions, run by `Node.execute_tick` (`before`, `after`)."""

    bb: Any
    #: (result, is_while, check) in BT.CPP's order (`PRE_ORDER`)
    pre: tuple[tuple[Status | None, bool, Callable[[], bool]], ...]
    while_check: Callable[[], bool] | None
    on_success: Any
    on_failure: Any
    post: Any

    def before(self, node: Any) -> Status | None:
        """BT.CPP's `checkPreConditions`: the status that replaces this tick, or None to tick."""
        try:
            st = node.status
            if st is IDLE or st is SKIPPED:
                for res, is_while, check in self.pre:
                    if check():
                        if not is_while:
                            return res
                    elif is_while:
                        return SKIPPED
            elif st is RUNNING:
                while_check = self.while_check
                if while_check is not None and not while_check():
                    node.halt_node()
                    return SKIPPED
        except ScriptError as exc:
            failed: Status = node._fail(exc)
            return failed
        return None

    def after(self, node: Any, s: Status) -> None:
        """BT.CPP's `checkPostConditions`, after a tick that completed the node."""
        bb = self.bb
        try:
            if s is SUCCESS:
                if self.on_success is not None:
                    self.on_success.run(bb)
            elif self.on_failure is not None:
                self.on_failure.run(bb)
            if self.post is not None:
                self.post.run(bb)
        except ScriptError as exc:
            node._fail(exc)


def _check(code: Any, bb: Any) -> Callable[[], bool]:
    """A zero-argument condition check. A script without assignments only depends on the
    blackboard, so its value is kept until the tree's blackboards are written again."""
    run_bool: Callable[[Any], bool] = code.run_bool
    if not code.pure:
        return lambda: run_bool(bb)
    version = bb.version
    seen: list[Any] = [-1, False]  # [blackboard version, value]

    def check() -> bool:
        v = version[0]
        if v != seen[0]:
            seen[1] = run_bool(bb)
            seen[0] = v
        value: bool = seen[1]
        return value
    check.state = seen  # type: ignore[attr-defined]  # the generated fast path fills the same cache
    check.run_bool = run_bool  # type: ignore[attr-defined]
    return check


__all__ = ["attach", "Conditions", "PRE_ORDER"]
