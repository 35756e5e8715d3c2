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

    pre = [(a, compiled[a]) for a in PRE_ORDER if a in compiled]
    while_code = compiled.get("_while")
    on_success = compiled.get("_onSuccess")
    on_failure = compiled.get("_onFailure")
    post = compiled.get("_post")
    on_halted = compiled.get("_onHalted")
    cls_tick = type(node).tick
    bb = node.blackboard

    def tick():
        try:
            st = node.status
            result = None
            if st is IDLE or st is SKIPPED:
                for attr, code in pre:
                    if code.run_bool(bb):
                        if attr != "_while":
                            result = _PRE_RESULT[attr]
                            break
                    elif attr == "_while":
                        result = SKIPPED
                        break
            elif st is RUNNING and while_code is not None:
                if not while_code.run_bool(bb):
                    node.halt_node()
                    result = SKIPPED
        except ScriptError as exc:
            result = node._fail(exc)
        if result is None:
            s = cls_tick(node)
        else:
            s = result
            if s is not SKIPPED:
                node.status = s
            if s is not node._last:
                node._note(s)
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

    if pre or on_success is not None or on_failure is not None or post is not None:
        node.tick = tick
        node._wrapped = True
    if on_halted is not None:
        def run_on_halted(n, code=on_halted):
            try:
                code.run(bb)
            except ScriptError as exc:
                n._fail(exc)
        node._on_halted = run_on_halted


__all__ = ["attach", "PRE_ORDER"]
