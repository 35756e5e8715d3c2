"""Scripted pre- and post-conditions on any node (`_skipIf`, `_while`, `_onSuccess`, ...).

BT.CPP 4.8 `TreeNode::executeTick` / `checkPreConditions` / `checkPostConditions`:

* pre-conditions, checked in the order `_failureIf`, `_successIf`, `_skipIf`, `_while`,
  only when the node is IDLE: the first of `_failureIf`/`_successIf`/`_skipIf` that is true
  returns FAILURE/SUCCESS/SKIPPED without ticking the node; a false `_while` returns SKIPPED;
* while the node is RUNNING only `_while` is re-checked: false halts the node and returns SKIPPED;
* after a tick that completed the node: `_onSuccess` or `_onFailure`, then `_post`;
* `_onHalted` runs when the node is halted.

Scripts are compiled once, at build time; a node without conditions keeps its plain
`tick` (no cost).  A node with conditions gets an instance-level `tick` that wraps the
class's one.
"""

from __future__ import annotations

from .errors import BuildError, Diagnostic, ScriptError
from .model import NodeSpec
from .status import FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS

PRE_ORDER = ("_failureIf", "_successIf", "_skipIf", "_while")
_PRE_RESULT = {"_failureIf": FAILURE, "_successIf": SUCCESS, "_skipIf": SKIPPED}


def compile_attr(spec: NodeSpec, attr: str):
    from .script import compile_script
    return compile_script(spec.conditions[attr], spec.attr_loc(attr))


def attach(node, spec: NodeSpec) -> None:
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
    post = (compiled.get("_onSuccess"), compiled.get("_onFailure"), compiled.get("_post"))
    node._conds = (pre, while_check, post)
    if pre or any(c is not None for c in post):
        node.tick = wrap(node, node.tick)
        node._wrapped = True
    on_halted = compiled.get("_onHalted")
    if on_halted is not None:
        def run_on_halted(n, code=on_halted):
            try:
                code.run(bb)
            except ScriptError as exc:
                n._fail(exc)
        node._on_halted = run_on_halted


def _check(code, bb):
    """A zero-argument condition check. A script without assignments only depends on the
    blackboard, so its value is kept until the tree's blackboards are written again."""
    run_bool = code.run_bool
    if not code.pure:
        return lambda: run_bool(bb)
    version = bb.version
    seen = [-1, False]

    def check():
        v = version[0]
        if v != seen[0]:
            seen[1] = run_bool(bb)
            seen[0] = v
        return seen[1]
    check.state = seen  # the generated fast path reads and fills the same cache
    check.run_bool = run_bool
    return check


def wrap(node, inner):
    """The node's tick with its pre/post conditions around `inner` (the class's tick, or the
    generated one: `bt_interp.fastpath` re-wraps a node it specialises)."""
    pre, while_check, (on_success, on_failure, post) = node._conds
    bb = node.blackboard

    decided = node._decided

    if while_check is None and on_success is None and on_failure is None and post is None:
        # the common case: only _failureIf / _successIf / _skipIf, checked while IDLE
        def tick():
            if node.status is IDLE:
                try:
                    for result, _, check in pre:
                        if check():
                            return decided(result)
                except ScriptError as exc:
                    return decided(node._fail(exc))
            return inner()
        return tick

    def tick():
        try:
            st = node.status
            result = None
            if st is IDLE or st is SKIPPED:
                for res, is_while, check in pre:
                    if check():
                        if not is_while:
                            result = res
                            break
                    elif is_while:
                        result = SKIPPED
                        break
            elif st is RUNNING and while_check is not None:
                if not while_check():
                    node.halt_node()
                    result = SKIPPED
        except ScriptError as exc:
            result = node._fail(exc)
        s = inner() if result is None else decided(result)
        if s is SUCCESS or s is FAILURE:
            try:
                if s is SUCCESS:
                    if on_success is not None:
                        on_success.run(bb)
                elif on_failure is not None:
                    on_failure.run(bb)
                if post is not None:
                    post.run(bb)
            except ScriptError as exc:
                node._fail(exc)
        return s
    return tick


__all__ = ["attach", "wrap", "PRE_ORDER"]
