"""The fast path: `execute_tick` compiled for the hot control nodes (generated Python, same semantics).

The paper's trees are mostly Sequences and Fallbacks (reactive or not) over conditions
and actions.  In the plain object design each child costs a method call plus attribute
traffic on both sides.  Here, after a tree is built, each Sequence / Fallback /
ReactiveSequence / ReactiveFallback (and the Async variants, SequenceWithMemory) gets a
function equal to its `execute_tick` over its subtree, compiled from (the node's class, its
children's kinds, its conditions):

* the class's rule (`nodes.composite.CompositeRule`) is compiled by `nodes.composite`, the same
  source that makes the class's own `_tick`: unrolled for the node's exact children when it has
  at most `MAX_CHILDREN`, otherwise the loop form; the bookkeeping of `execute_tick` is appended;
* plugin-function leaves (`FunctionCondition`, `FunctionAction`, also behind pure pre-conditions)
  and `AlwaysSuccess` / `AlwaysFailure` are inlined: the plugin is called directly and the
  leaf's `execute_tick` is done in place (`_leaf`);
* a SubTree child ("T") and a child that is one of the simple decorators Inverter, ForceSuccess,
  ForceFailure ("M") are done in place too: their grandchild is ticked through its (generated)
  `execute_tick` and the SubTree's or decorator's own rule and bookkeeping (`SubTree._tick`,
  `_Mapped._tick`, `DecoratorNode.execute_tick`) are generated around it (`_wrapper`), so a
  SubTree boundary costs no call of its own;
* in a tree of up to `MAX_NESTING_TREE` nodes, a control child (unguarded, not in a chain) is
  generated inside its parent's function ("C<n>", `_nested`: its names prefixed `q<i>_`), also
  under a SubTree or a simple decorator ("TC<n>", "MC<n>"), while the function stays within
  `MAX_NESTED_NODES` nodes and `MAX_NESTED_DEPTH` levels: one function for a small subtree;
* other children are called through their bound `execute_tick`;
* a node with more children than are unrolled gets the loop form, which ticks each child by its
  kind's code all the same (`_loop_tick`: plugin functions, constants, generator actions, SubTrees
  and simple decorators in place, `LOOP_KINDS`), so a wide node costs no call per child either;
* a chain of single-child controls, SubTrees and simple decorators becomes one function
  (`_chain_factory`), whatever the size of the tree.

Nothing here restates a rule: tests/test_fastpath_equivalence.py ticks random trees with the fast
path on and off, and the differential tests against BT.CPP run through it. Sources are cached
per shape. A `Tree` specialises itself before its first tick, so every tick of a tree runs the
same code; a large generated function's compiled code is kept on disk (`nodes.composite.compiled`,
in `~/.cache/bt_interp/compiled`, `BT_INTERP_CODE_CACHE=off` to not), so a short run does not pay
for compiling it again. Set `BT_INTERP_NO_FASTPATH=1` to disable the fast path (for comparison).
"""

from __future__ import annotations

import builtins
import keyword
import os
import re
from collections import Counter
from typing import Any, Callable, cast

from .nodes.actions import AlwaysFailure, AlwaysSuccess
from .nodes.composite import ENV, INSTANT, SOURCES, composite_source, compiled, observed_stores
from .nodes.controls import (AsyncFallback, AsyncSequence, Fallback, ReactiveFallback, ReactiveSequence,
                             Sequence, SequenceWithMemory)
from .nodes.leaves import FunctionAction, FunctionCondition, GeneratorAction
from .nodes.base import SNAPSHOT_SINK, Node
from .nodes.decorators import ForceFailure, ForceSuccess, Inverter, SubTree
from .status import SKIPPED, Status

MAX_CHILDREN = 8
#: children that all answer at once (plugin functions, constants) compile to code linear in their
#: number, so such a node is unrolled up to this many (the AUV's safety checks are nine)
MAX_INSTANT_CHILDREN = 16
ENABLED = not os.environ.get("BT_INTERP_NO_FASTPATH")

#: the generated factories by shape: for unwatched trees, for watched ones and for those watched by
#: snapshot observers only (`_OBSERVED`)
_CACHES: tuple[dict[tuple[Any, ...], Any], ...] = ({}, {}, {})
_CACHE = _CACHES[0]
#: the tree being generated for (`specialise(nodes, sink)`): 0 unwatched; 1 watched, every status
#: store is kept and told to the tree's status sink (`nodes.composite.observed_stores`), the factories
#: take `sink`; 2 watched by snapshot observers only (`SNAPSHOT_SINK`): every store is kept, each reset
#: keeps the node's previous status in `_prev`, nothing is called
_OBSERVED = [0]
_WATCHED, _SNAPSHOT = 1, 2


def _cache() -> dict[tuple[Any, ...], Any]:
    return _CACHES[_OBSERVED[0]]


def _finish(code_lines: list[str]) -> tuple[list[str], list[str]]:
    """(the `make` parameters to add, the lines) for the current mode: a watched tree's code tells
    its stores to `sink`."""
    if _OBSERVED[0] == _WATCHED:
        return ["sink"], observed_stores(code_lines)
    if _OBSERVED[0] == _SNAPSHOT:
        return [], observed_stores(code_lines, snapshot=True)
    return [], code_lines
from .errors import ScriptError  # noqa: E402

_ENV = {**ENV, "ScriptError": ScriptError}


def _kind(child: Node) -> str:
    t = type(child)
    if child._hooks is not None:
        return "N"
    if child._guarded:
        # scripted conditions run in this child's execute_tick (never touch __dict__: it slows
        # attributes); a function leaf guarded only by pure pre-conditions is inlined with them ("P")
        guards = _pure_guards(child) if (t is FunctionCondition or t is FunctionAction) else None
        if guards is not None:
            return "P" if len(guards) == 1 else "G"
        return "N"
    if t is FunctionCondition or t is FunctionAction:
        return "L"
    if t is AlwaysSuccess:
        return "S"
    if t is AlwaysFailure:
        return "F"
    if t is GeneratorAction and _own(child, "execute_tick") and _own(child, "_tick"):
        return "Y"
    if (t is SubTree or t in _MAPPED) and _own(child, "execute_tick"):
        return "T" if t is SubTree else "M"
    return "N"


def _own(node: Node, name: str) -> bool:
    """Whether the node's method `name` is its class's (not replaced on the instance). Asked without
    reading `node.__dict__`, which would give the node a dict of its own (see `nodes.base._prime_keys`)."""
    m = getattr(node, name)
    return getattr(m, "__self__", None) is node and getattr(m, "__func__", None) is getattr(type(node), name)


#: the simple decorators done in place ("M"): a completed child's status goes through `MAP`
_MAPPED = (Inverter, ForceSuccess, ForceFailure)


#: what the kind letters stand for, in the names of the generated sources
_KIND_NAMES = {"L": "function", "N": "call", "Y": "generator", "P": "guarded function", "G": "guarded function",
               "S": "AlwaysSuccess", "F": "AlwaysFailure", "T": "SubTree", "M": "decorator"}


def _shape_name(kinds: tuple[str, ...]) -> str:
    """The children's kinds in words: "function, call, Sequence(function, function)"."""
    out: list[str] = []
    for k in kinds:
        if k[0] == "C":
            cls, inner = _NESTED[k]
            out.append(f"{cls.__name__}({_shape_name(inner)})")
        elif k[0] == "W":
            cls, inner = _WIDE[k]
            out.append(f"{cls.__name__} loop({_shape_name(inner)})")
        elif len(k) > 1:
            out.append(f"{_KIND_NAMES[k[0]]}({_shape_name((k[1:],))})")
        else:
            out.append(_KIND_NAMES.get(k, k))
    runs: list[list[Any]] = []
    for name in out:  # "3 x function" for a run of the same kind
        if runs and runs[-1][0] == name:
            runs[-1][1] += 1
        else:
            runs.append([name, 1])
    text = ", ".join(name if n == 1 else f"{n} x {name}" for name, n in runs)
    return text if len(text) <= 120 else text[:117] + "..."  # a long name is still unique (`compiled`)


def _unrolled(kinds: tuple[str, ...]) -> bool:
    """Whether a node over children of `kinds` gets the unrolled form (else the loop form)."""
    n = len(kinds)
    return 1 <= n <= MAX_CHILDREN or (n <= MAX_INSTANT_CHILDREN and all(k in INSTANT for k in kinds))


def _wrapper(i: int, k: str, ind: str) -> list[str]:
    """Child i is a SubTree ("T") or a mapped decorator ("M") over the node x{i}, ticked with t{i}:
    its `execute_tick` in place (`Node.execute_tick` over `SubTree._tick` / `_Mapped._tick`, then
    `DecoratorNode.execute_tick`'s reset of a completed child), its status left in `cs`.  Whatever
    x{i} lets escape passes through, as it does through the parent's own generated code."""
    c, x = f"c{i}", f"x{i}"
    # the grandchild: called, or (k = "T" or "M" + its nested kind) its body generated here
    tick = [f"{ind}cs = t{i}()"] if len(k) == 1 else _nested(i, k[1:], ind, x)
    if len(k) > 1:  # the grandchild's lines are marked (`_nested`): so must the wrapper's be
        return [line if "@@" in line else _mark(line) for line in _wrapper_lines(i, k, ind, c, x, tick)]
    return _wrapper_lines(i, k, ind, c, x, tick)


def _wrapper_lines(i: int, k: str, ind: str, c: str, x: str, tick: list[str]) -> list[str]:
    if k[0] == "T":
        head = [f"{ind}if {c}.status is IDLE:",
                f"{ind}    {c}.status = RUNNING",
                *tick,
                f"{ind}if cs is SUCCESS or cs is FAILURE:"]
        result = "cs"
    else:
        head = [f"{ind}{c}.status = RUNNING",
                *tick,
                f"{ind}xs = cs",
                f"{ind}cs = m{i}.get(xs, xs)",
                f"{ind}if xs is SUCCESS or xs is FAILURE:"]
        result = "xs"
    # completed: the decorator's reset of its child (`reset_child`), then execute_tick's store and
    # report; otherwise execute_tick's bookkeeping, then `DecoratorNode.execute_tick`'s reset of a
    # child left completed
    return head + [f"{ind}    if {x}.status is RUNNING:",
                   f"{ind}        {x}.halt_node()",
                   f"{ind}    {x}.status = IDLE",
                   f"{ind}    {c}.status = cs",
                   f"{ind}    if cs is not {c}._last:",
                   f"{ind}        {c}._note(cs)",
                   f"{ind}else:",
                   f"{ind}    if {result} is IDLE:",
                   f"{ind}        cs = {c}._tick_error({c}._idle_child())",
                   f"{ind}    if cs is not SKIPPED:",
                   f"{ind}        {c}.status = cs",
                   f"{ind}    if cs is not {c}._last:",
                   f"{ind}        {c}._note(cs)",
                   f"{ind}    xs = {x}.status",
                   f"{ind}    if xs is SUCCESS or xs is FAILURE:",
                   f"{ind}        {x}.status = IDLE"]


#: nested kinds: "C<n>" -> (class, children's kinds): a control whose body is generated inside its
#: parent's function ("one generated function for a small subtree"), with its names prefixed
_NESTED: dict[str, tuple[type[Node], tuple[str, ...]]] = {}
_NESTED_IDS: dict[tuple[Any, ...], str] = {}
#: how many nodes a kind stands for, and how deeply its generated code nests
_SIZE: dict[str, tuple[int, int]] = {}
#: a control is generated inside its parent while the parent's function stays this small
MAX_NESTED_NODES = 40
MAX_NESTED_DEPTH = 5
#: larger trees get one function per control (their shapes are too varied to nest them)
MAX_NESTING_TREE = 400


def _nested_kind(cls: type[Node], kinds: tuple[str, ...]) -> str:
    key = (cls, kinds)
    k = _NESTED_IDS.get(key)
    if k is None:
        k = _NESTED_IDS[key] = f"C{len(_NESTED_IDS)}"
        _NESTED[k] = key
        sizes = [_size(kj) for kj in kinds]
        _SIZE[k] = (1 + sum(n for n, _ in sizes), 1 + max(d for _, d in sizes))
    return k


#: wide kinds: "W<n>" -> (class, the kinds of its children present, most common first): a control
#: with too many children to unroll, generated as the loop form (`_loop_child`): each child ticked
#: by its kind's code, its call, grandchild and map read from tuples (`_wide_args`)
_WIDE: dict[str, tuple[type[Node], tuple[str, ...]]] = {}
_WIDE_IDS: dict[tuple[Any, ...], str] = {}


def _wide_kind(cls: type[Node], present: tuple[str, ...]) -> str:
    key = (cls, present)
    k = _WIDE_IDS.get(key)
    if k is None:
        k = _WIDE_IDS[key] = f"W{len(_WIDE_IDS)}"
        _WIDE[k] = key
        _SIZE[k] = (1 + len(present), 1)
    return k


def _size(k: str) -> tuple[int, int]:
    """(nodes, nesting depth) of a child of kind `k` in its parent's function."""
    if k[0] == "C" or k[0] == "W":
        return _SIZE[k]
    if len(k) > 1:  # a SubTree or decorator over a nested control
        n, d = _SIZE[k[1:]]
        return n + 1, d
    return 1, 0


_KEEP = frozenset(_ENV) | frozenset(dir(builtins)) | frozenset(keyword.kwlist)
_NAME = re.compile(r"(?<![.\w])[A-Za-z_]\w*")


def _nested(i: int, k: str, ind: str, name: str) -> list[str]:
    """The body of the nested control `k` (child i of the function being generated, `name` in it),
    its `execute_tick` bookkeeping included, its status left in `cs`: every name of its own is
    prefixed `q{i}_` so it cannot touch the parent's.

    Names are returned marked `@@` (names of the function being generated): the body of an
    enclosing nested control marks only its own lines, and `_factory` removes the marks."""
    pre = "@@" + f"q{i}_"
    mine = "@@" + name
    own = pre + "node"
    return ([ind + line.replace("@@", pre).replace(own, mine) for line in _nested_body(k)]
            + [f"{ind}@@cs = {pre}s"])


_BODIES: dict[tuple[str, int], list[str]] = {}


def _nested_body(k: str) -> list[str]:
    """The lines of `_nested` for kind `k`, unindented, every name marked `@@` (made once per kind)."""
    lines = _BODIES.get((k, _OBSERVED[0]))
    if lines is not None:
        return lines
    if k[0] == "W":
        cls, present = _WIDE[k]
        body = composite_source(cls.RULE, None, None, bound=True, child=_loop_child(present))  # type: ignore[attr-defined]
    else:
        cls, kinds = _NESTED[k]
        body = composite_source(cls.RULE, kinds, _leaf, observed=_OBSERVED[0] == _WATCHED)  # type: ignore[attr-defined]
    body += ["    if s is not SKIPPED:", "        node.status = s", "    if s is not node._last:",
             "        node._note(s)"]
    lines = []
    for line in body:
        assert line.startswith("    ") and "return" not in line, line
        # a line of a control nested in this one is marked already
        lines.append(line[4:] if "@@" in line else _mark(line[4:]))
    _BODIES[(k, _OBSERVED[0])] = lines
    return lines


def _mark_name(m: re.Match[str]) -> str:
    name = m.group(0)
    return name if name in _KEEP else "@@" + name


#: marked lines by line (the same lines recur in every control of a kind)
_MARKED: dict[str, str] = {}


def _mark(line: str) -> str:
    marked = _MARKED.get(line)
    if marked is None:
        marked = _MARKED[line] = _NAME.sub(_mark_name, line)
    return marked


def _child_params(i: int, k: str) -> list[str]:
    """The parameters of the generated `make` for child i of kind `k` (`_child_args` gives their values)."""
    c = f"c{i}"
    if k == "L":
        return [c, f"f{i}"]
    if k == "N":
        return [c, f"t{i}"]
    if k == "Y":
        return [c, f"f{i}"]
    if k == "P":
        return [c, f"f{i}", f"gs{i}", f"grb{i}", f"gres{i}", f"ver{i}", f"bb{i}"]
    if k == "G":
        return [c, f"f{i}", f"g{i}", f"ver{i}", f"bb{i}"]
    if k[0] == "C" or k[0] == "W":
        return [c, *_nested_params(i, k)]
    if k[0] == "T" or k[0] == "M":
        grand = [f"t{i}"] if len(k) == 1 else _nested_params(i, k[1:])
        return [c, f"x{i}", *grand, *([f"m{i}"] if k[0] == "M" else [])]
    return [c]  # "S", "F": constants


def _nested_params(i: int, k: str) -> list[str]:
    return [f"q{i}_{p}" for p in _own_params(k)]


def _own_params(k: str) -> list[str]:
    """The parameters of a control of kind `k` ("C<n>", "W<n>"), for its body's own names."""
    if k[0] == "W":
        return ["children", "ticks", "codes", "grand", "maps"]
    _, kinds = _NESTED[k]
    return [p for j, kj in enumerate(kinds) for p in _child_params(j, kj)]


def _child_args(c: Any, k: str) -> list[Any]:
    if k == "L":
        return [c, c.call]
    if k == "N":
        return [c, c.execute_tick]
    if k == "Y":
        return [c, c.call]
    if k == "P":
        ((res, state, rb),) = _pure_guards(c) or ()
        return [c, c.call, state, rb, res, c.blackboard.version, c.blackboard]
    if k == "G":
        return [c, c.call, _pure_guards(c), c.blackboard.version, c.blackboard]
    if k[0] == "C" or k[0] == "W":
        return [c, *_nested_args(c, k)]
    if k[0] == "T" or k[0] == "M":
        x = c.children[0]
        grand = [x.execute_tick] if len(k) == 1 else _nested_args(x, k[1:])
        return [c, x, *grand, *([c.MAP] if k[0] == "M" else [])]
    return [c]


def _nested_args(node: Node, k: str) -> list[Any]:
    if k[0] == "W":
        return _wide_args(node, _WIDE[k][1])[1]
    _, kinds = _NESTED[k]
    return [a for c, kc in zip(node.children, kinds) for a in _child_args(c, kc)]


def _pure_guards(node: Node) -> tuple[tuple[Status, list[Any], Callable[[Any], bool]], ...] | None:
    """((result, state, run_bool), ...) for a node whose only conditions are pure
    _failureIf/_successIf/_skipIf scripts (checked while IDLE), else None."""
    conds = node._conds
    if conds is None:
        return None
    if (conds.while_check is not None or conds.on_success is not None or conds.on_failure is not None
            or conds.post is not None or not conds.pre):
        return None
    guards = []
    for result, is_while, check in conds.pre:
        state = getattr(check, "state", None)
        if is_while or state is None:
            return None
        guards.append((result, state, check.run_bool))
    return tuple(guards)


def _guarded_leaf(i: int, ind: str, store: bool, single: bool = False) -> list[str]:
    """A function leaf behind pure pre-conditions: each guard's value is kept until the
    blackboard version moves (`conditions._check`), so a cached guard costs a comparison.
    `single`: one guard, unrolled (its state list gs, script rb, result res)."""
    c = f"c{i}"
    if single:
        head = [f"{ind}cs = None",
                f"{ind}if {c}.status is IDLE:",
                f"{ind}    st = gs{i}",
                f"{ind}    if st[0] != ver{i}[0]:",
                f"{ind}        try:",
                f"{ind}            st[1] = grb{i}(bb{i})",
                f"{ind}            st[0] = ver{i}[0]",
                f"{ind}        except ScriptError as e:",
                f"{ind}            cs = {c}._fail(e)",
                f"{ind}    if st[1] and cs is None:",
                f"{ind}        cs = gres{i}"]
    else:
        head = [f"{ind}cs = None",
                f"{ind}if {c}.status is IDLE:",
                f"{ind}    v = ver{i}[0]",
                f"{ind}    try:",
                f"{ind}        for res, st, rb in g{i}:",
                f"{ind}            if st[0] != v:",
                f"{ind}                st[1] = rb(bb{i})",
                f"{ind}                st[0] = v",
                f"{ind}            if st[1]:",
                f"{ind}                cs = res",
                f"{ind}                break",
                f"{ind}    except ScriptError as e:",
                f"{ind}        cs = {c}._fail(e)"]
    # not decided by a guard: the leaf's tick; decided: execute_tick's bookkeeping of the result
    return head + [f"{ind}if cs is None:",
                   *["    " + line for line in _leaf(i, "L", ind, store)],
                   f"{ind}else:",
                   *([f"{ind}    if cs is not SKIPPED:", f"{ind}        {c}.status = cs"] if store else
                     [f"{ind}    if cs is not SKIPPED:", *_snapshot_keep(c, "cs", ind + "        ")]
                     if _OBSERVED[0] == _SNAPSHOT else []),
                   f"{ind}    if cs is not {c}._last:",
                   f"{ind}        {c}._note(cs)"]


def _snapshot_keep(c: str, value: str, ind: str) -> list[str]:
    """In a node whose children all answer at once (their statuses are not stored, `_leaf`), what a
    child's store then reset leave, for a tree watched by snapshot observers only: `_prev` is the
    child's result (its status stays IDLE). A snapshot read between the child's tick and its parent's
    return so shows the child already reset (10 + its result) where BT.CPP's buffer would still show
    its result: the state the same tick reaches a few stores later."""
    return [f"{ind}{c}._prev = {value}"] if _OBSERVED[0] == _SNAPSHOT else []


def _leaf(i: int, k: str, ind: str, store: bool = True) -> list[str]:
    """Code that ticks child i and leaves its status in `cs`.

    `store=False` skips writing the leaf's status: in a node whose children all answer at
    once, every child is reset to IDLE before the node returns, so nothing can see it. For a tree
    watched by snapshot observers only, such a leaf's status then reset is written as what they
    leave: the leaf stays IDLE, `_prev` is its result (`_snapshot_keep`).
    """
    c = f"c{i}"
    keep = [f"{ind}{c}.status = cs"] if store else _snapshot_keep(c, "cs", ind)
    if k == "L":
        return [f"{ind}try:",
                f"{ind}    r = f{i}()",
                f"{ind}except BaseException as e:",
                f"{ind}    cs = {c}._fail(e)",
                f"{ind}else:",
                f"{ind}    if r is True:",
                f"{ind}        cs = SUCCESS",
                f"{ind}    elif r is False:",
                f"{ind}        cs = FAILURE",
                f"{ind}    elif r is SUCCESS or r is FAILURE:",
                f"{ind}        cs = r",
                f"{ind}    else:",
                f"{ind}        cs = {c}._bad_result(r)",
                *keep,
                f"{ind}if cs is not {c}._last:",
                f"{ind}    {c}._note(cs)"]
    if k == "P":
        return _guarded_leaf(i, ind, store, single=True)
    if k == "G":
        return _guarded_leaf(i, ind, store)
    if k in "SF":
        st = "SUCCESS" if k == "S" else "FAILURE"
        return [f"{ind}cs = {st}",
                *([f"{ind}{c}.status = {st}"] if store else _snapshot_keep(c, st, ind)),
                f"{ind}if {c}._last is not {st}:",
                f"{ind}    {c}._note({st})"]
    if k[0] == "T" or k[0] == "M":
        return _wrapper(i, k, ind)
    if k[0] == "C" or k[0] == "W":
        return _nested(i, k, ind, f"c{i}")
    if k == "Y":
        # a generator action: its `_tick` (entering the generator is onStart, each resume
        # onRunning; what the plugin raises is contained), then its execute_tick's bookkeeping
        return [f"{ind}ys = {c}.status",
                f"{ind}if ys is IDLE or ys is RUNNING:",
                f"{ind}    try:",
                f"{ind}        if ys is IDLE:",
                f"{ind}            g = {c}.gen = f{i}()",
                f"{ind}        else:",
                f"{ind}            g = {c}.gen",
                f"{ind}        next(g)",
                f"{ind}        cs = RUNNING",
                f"{ind}    except StopIteration as stop:",
                f"{ind}        {c}.gen = None",
                f"{ind}        cs = {c}._result(stop.value)",
                f"{ind}    except BaseException as e:",
                f"{ind}        {c}.gen = None",
                f"{ind}        cs = {c}._fail(e)",
                f"{ind}else:",
                f"{ind}    cs = ys  # completed and not reset by the parent: the same status again",
                f"{ind}if cs is not SKIPPED:",
                f"{ind}    {c}.status = cs",
                f"{ind}if cs is not {c}._last:",
                f"{ind}    {c}._note(cs)"]
    return [f"{ind}cs = t{i}()"]


#: the classes whose rule (`nodes.composite.CompositeRule`) the fast path compiles
_SHAPES = {cls: cls.RULE for cls in (Sequence, AsyncSequence, SequenceWithMemory, Fallback, AsyncFallback,
                                     ReactiveSequence, ReactiveFallback)}


_GUARD_PRELUDE = [
    "    if node.status is IDLE:",
    "        st = ngs",
    "        s = None",
    "        if st[0] != nver[0]:",
    "            try:",
    "                st[1] = ngrb(nbb)",
    "                st[0] = nver[0]",
    "            except ScriptError as e:",
    "                s = node._fail(e)",
    "        if st[1] and s is None:",
    "            s = ngres",
    "        if s is not None:",
    "            if s is not SKIPPED:",
    "                node.status = s",
    "            if s is not node._last:",
    "                node._note(s)",
    "            return s",
]


def _factory(cls: type[Node], kinds: tuple[str, ...], guarded: bool = False) -> Callable[..., Any]:
    """`make(node, ...) -> execute_tick` for the class's rule over children of `kinds` (unrolled; a
    wide node gets `_loop_factory`'s); `guarded`: the node itself has one pure pre-condition, checked
    first (see _GUARD_PRELUDE)."""
    key = (cls, kinds, guarded)
    fac: Callable[..., Any] | None = _cache().get(key)
    if fac is None:
        fac = _cache()[key] = _make(_nested_kind(cls, kinds), guarded,
                                    f"{cls.__name__} over {_shape_name(kinds)}{' guarded' if guarded else ''}")
    return fac


def _make(k: str, guarded: bool, what: str) -> Callable[..., Any]:
    """The one way a function is made: `make(node, <the parameters of kind k>) -> tick`, whose body is
    the code of a control of kind `k` (`_nested_body`: the same code that ticks such a control inside
    its parent's function), its names as they are, returning its status."""
    body = ["    " + line.replace("@@", "") for line in _nested_body(k)] + ["    return s"]
    if guarded:
        body = _GUARD_PRELUDE + body
    params = ["node"] + (["ngs", "ngrb", "ngres", "nver", "nbb"] if guarded else []) + _own_params(k)
    extra, lines = _finish(body)
    src = [f"def make({', '.join(params + extra)}):", "  def tick():"]
    src += ["  " + line for line in lines]
    src += ["  return tick"]
    code = "\n".join(src) + "\n"
    ns = compiled(code, f"bt_interp.fastpath {what}{_mode_name()}", dict(_ENV))
    made: Callable[..., Any] = ns["make"]
    made.__source__ = code  # type: ignore[attr-defined]
    return made


def _mode_name() -> str:
    return ("", ", watched", ", snapshot")[_OBSERVED[0]]


#: the kinds a loop-form node (too many children to unroll) ticks in its own code, each child by its
#: kind's code (`_loop_child`): a plugin function, a constant, a generator action, a SubTree or simple
#: decorator in place ("T", "M", their grandchild called); any other child is called ("N")
LOOP_KINDS = "LSFYTMN"


def _loop_kind(c: Node) -> str:
    k = _kind(c)
    return k if k in LOOP_KINDS else "N"


_RENAME = re.compile(r"\b([cftxm])0\b")
_LOOP_NAMES = {"c": "c", "f": "t", "t": "t", "x": "x", "m": "m"}


def _loop_child(present: tuple[str, ...]) -> Callable[[str, str], list[str]]:
    """`composite_source`'s `child` for a loop-form node whose children are of the kinds `present`
    (most common first): dispatch on the child's kind code (`codes[i]`, its index in `present`) to
    that kind's code from `_leaf`, with `ticks[i]` the child's call (its `execute_tick`, its plugin
    function, or its grandchild's `execute_tick`), `grand[i]` a grandchild, `maps[i]` a decorator's map."""
    def child(index: str, ind: str) -> list[str]:
        out: list[str] = []
        for code, k in enumerate(present):
            inner = ind if len(present) == 1 else ind + "    "
            if len(present) > 1:
                out.append(f"{ind}{'if' if code == 0 else 'elif'} k == {code}:" if code < len(present) - 1
                           else f"{ind}else:")
            if k == "N":
                out.append(f"{inner}cs = ticks[{index}]()")
                continue
            if k in "LYTM":
                out.append(f"{inner}t = ticks[{index}]")
            if k in "TM":
                out.append(f"{inner}x = grand[{index}]")
            if k == "M":
                out.append(f"{inner}m = maps[{index}]")
            out += [_RENAME.sub(lambda g: _LOOP_NAMES[g.group(1)], line) for line in _leaf(0, k, inner)]
        if len(present) > 1:
            out.insert(0, f"{ind}k = codes[{index}]")
        return out
    return child


def _loop_factory(cls: type[Node], present: tuple[str, ...]) -> Callable[..., Any]:
    """`make(node, children, ticks, codes, grand, maps) -> execute_tick`: the class's rule in the loop
    form, each child ticked in place by its kind (`_loop_child`)."""
    key = ("loop", cls, present)
    fac: Callable[..., Any] | None = _cache().get(key)
    if fac is None:
        fac = _cache()[key] = _make(_wide_kind(cls, present), False,
                                    f"{cls.__name__} loop over {_shape_name(present)}")
    return fac


def _loop_tick(node: Node) -> Callable[[], Status]:
    """The generated loop-form tick of `node` over its children (`_loop_factory`)."""
    present, args = _wide_args(node)
    tick: Callable[[], Status] = _loop_factory(type(node), present)(node, *args, *_SINK)
    return tick


def _wide_args(node: Node, present: tuple[str, ...] | None = None) -> tuple[tuple[str, ...], list[Any]]:
    """(the kinds of its children present, most common first; the values of a wide node's parameters
    `children, ticks, codes, grand, maps`: `_own_params`). `present`: as computed before."""
    children: tuple[Any, ...] = tuple(node.children)
    kinds: list[str] = []
    add = kinds.append
    constant = _CONSTANT_KINDS
    others: list[int] = []  # the children that are not constants
    for i, c in enumerate(children):
        k = constant.get(type(c))  # the most common children of a wide node, checked inline
        if k is None or c._guarded or c._hooks is not None:
            k = _loop_kind(c)
        add(k)
        if k != "S" and k != "F":
            others.append(i)
    if present is None:
        counts = Counter(kinds)
        present = tuple(sorted(counts, key=lambda k: (-counts[k], LOOP_KINDS.index(k))))
    index = {k: i for i, k in enumerate(present)}
    # what the kinds present read (`_loop_child`): a call per child, a grandchild and a map per child
    ticks: list[Any] = []
    grand: list[Any] = []
    maps: list[Any] = []
    if others:
        ticks = [None] * len(children)
        if "T" in present or "M" in present:
            grand = [None] * len(children)
            maps = [None] * len(children)
        for i in others:
            c, k = children[i], kinds[i]
            if k == "N":
                ticks[i] = c.execute_tick
            elif k == "L" or k == "Y":
                ticks[i] = c.call
            else:  # "T", "M"
                ticks[i] = c.children[0].execute_tick
                grand[i] = c.children[0]
                if k == "M":
                    maps[i] = c.MAP
    return present, [children, tuple(ticks), tuple(map(index.__getitem__, kinds)), tuple(grand), tuple(maps)]


_CONSTANT_KINDS: dict[type, str] = {AlwaysSuccess: "S", AlwaysFailure: "F", FunctionCondition: "L",
                                    FunctionAction: "L"}


MAX_CHAIN = 40
#: at most this many new shapes are compiled per tree; rarer shapes use the loop variants
MAX_NEW_SHAPES = 48


def _chain_factory(roles: str, kind: str) -> Callable[..., Any]:
    """A chain of single-child nodes over one child of `kind`, in one function: `roles` has a letter
    per node, "C" a control, "T" a SubTree, "M" a simple decorator (the head is always a control).

    With one child, Sequence, Fallback and their reactive and async variants all behave the
    same: set RUNNING, tick the child, reset it once it completed or was skipped, return its
    status (SKIPPED not stored). A SubTree or a simple decorator is its `_wrapper` code split around
    its child's tick. So a chain `n0 -> n1 -> ... -> x` unrolls into straight-line code: every
    level's bookkeeping on the way down, the child, every level's on the way up, no call per level.
    """
    key = ("chain", roles, kind)
    fac: Callable[..., Any] | None = _cache().get(key)
    if fac is not None:
        return fac
    ind = "    "
    length = len(roles)
    down: list[str] = []
    up: list[list[str]] = []
    for j, role in enumerate(roles):
        child = "x" if j == length - 1 else f"n{j + 1}"
        if role == "C":
            down.append(f"{ind}n{j}.status = RUNNING")
            lines = [f"{ind}if cs is not RUNNING:",
                     f"{ind}    if cs is SUCCESS or cs is FAILURE or cs is SKIPPED:"]
            if kind in "NY" or j < length - 1:
                lines += [f"{ind}        if {child}.status is RUNNING:",
                          f"{ind}            {child}.halt_node()"]
            lines += [f"{ind}        {child}.status = IDLE",
                      f"{ind}    else:",
                      f"{ind}        cs = n{j}._tick_error(n{j}._idle_child())",
                      f"{ind}if cs is not SKIPPED:",
                      f"{ind}    n{j}.status = cs",
                      f"{ind}if cs is not n{j}._last:",
                      f"{ind}    n{j}._note(cs)"]
            up.append(lines)
        else:
            lines = _wrapper_lines(j, role, ind, f"n{j}", child, ["@@tick"])
            cut = lines.index("@@tick")
            down += lines[:cut]
            up.append(lines[cut + 1:])
    L = down
    L += [line.replace("c0", "x").replace("f0", "fx").replace("t0", "tx") for line in _leaf(0, kind, ind)]
    for lines in reversed(up):
        L += lines
    L.append(f"{ind}return cs")
    params = ([f"n{j}" for j in range(length)] + ["x"] + (["fx"] if kind in "LY" else ["tx"] if kind == "N" else [])
              + [f"m{j}" for j, role in enumerate(roles) if role == "M"])
    extra, L = _finish(L)
    src = [f"def make({', '.join(params + extra)}):", "  def tick():"] + ["  " + line for line in L] + ["  return tick"]
    code = "\n".join(src) + "\n"
    ns = compiled(code, f"bt_interp.fastpath chain of {length} ({roles}) over {_shape_name((kind,))}{_mode_name()}",
                  dict(_ENV))
    made: Callable[..., Any] = ns["make"]
    made.__source__ = code  # type: ignore[attr-defined]
    _cache()[key] = made
    return made


def _chainable(node: Node) -> bool:
    return (type(node) in _SHAPES and not node._guarded and node._hooks is None
            and len(node.children) == 1)


def _role(node: Node) -> str | None:
    """A node's role in a chain (`_chain_factory`), or None if it cannot be in one."""
    if _chainable(node):
        return "C"
    k = _kind(node)
    return k if k == "T" or k == "M" else None


def _chains(nodes: list[Node]) -> dict[int, list[Node]]:
    """Top-down: the chains of single-child nodes, each headed by a control (head id -> the chain's nodes)."""
    chains: dict[int, list[Node]] = {}
    inner: set[int] = set()
    shapes = _SHAPES
    for node in nodes:  # preorder: a head comes before its chain
        if type(node) not in shapes or id(node) in inner or not _chainable(node):  # (most nodes: the first test)
            continue
        chain = [node]
        while len(chain) < MAX_CHAIN and _role(chain[-1].children[0]) is not None:
            chain.append(chain[-1].children[0])
        if len(chain) >= 2:
            chains[id(node)] = chain
            inner.update(id(n) for n in chain[1:])
    return chains


#: in `specialise`'s plan, the head of a chain (`_chain_factory`)
_CHAIN = object()


#: the extra argument of every `make` while generating for a watched tree: the tree's status sink
_SINK: list[Any] = []


def specialise(nodes: list[Any], sink: Callable[..., None] | None = None) -> int:
    """Install generated ticks on every eligible control node (children first). Returns how many.

    `sink`: the tree's status sink (`TreeContext.sink`) while it is watched: the generated code then
    stores every status and tells each change to it, as `Node.set_status` does (for `SNAPSHOT_SINK`,
    which is never called, it keeps each reset node's previous status inline, in `_prev`). Then the
    tree's `watch.after_install` callbacks run."""
    try:
        if not ENABLED:
            return 0
        _OBSERVED[0] = 0 if sink is None else _SNAPSHOT if sink is SNAPSHOT_SINK else _WATCHED
        _SINK[:] = [sink] if _OBSERVED[0] == _WATCHED else []
        try:
            return _specialise(nodes)
        finally:
            _OBSERVED[0] = 0
            _SINK[:] = []
    finally:
        if nodes:
            from . import watch
            watch.installed(nodes[0].ctx.tree)


def unspecialise(nodes: Any) -> None:
    """Take the generated ticks off (the classes' own code runs again); `specialise` puts them back."""
    for node in nodes:
        if not node._fast:
            continue
        d = node.__dict__
        d.pop("execute_tick", None)
        d.pop("_tick", None)
        d["_fast"] = False


def _specialise(nodes: list[Any]) -> int:
    chains = _chains(nodes)
    members = {id(n) for chain in chains.values() for n in chain[1:]}
    nesting = len(nodes) <= MAX_NESTING_TREE
    kind = _kinds_of(nodes, chains, members) if nesting else _kind
    # every control to compile, in preorder: (node, its children's kinds (None: the loop form),
    # its single pure guard, or _CHAIN); the most common new shapes only are compiled, so a large,
    # varied tree costs little
    todo: list[tuple[Any, tuple[str, ...] | None, Any]] = []
    freq: dict[tuple[Any, ...], int] = {}
    for node in nodes:
        cls = type(node)
        if cls not in _SHAPES or node._fast or node._hooks is not None or id(node) in members:
            continue
        children = node.children
        if id(node) in chains:
            todo.append((node, None, _CHAIN))
            continue
        if not children:
            continue
        guard = _single_guard(node)
        kinds: tuple[str, ...] | None = None
        if len(children) <= MAX_INSTANT_CHILDREN:
            kinds = tuple(kind(c) for c in children)
            if _unrolled(kinds):
                key = (cls, kinds, guard is not None)
                freq[key] = freq.get(key, 0) + 1
            else:
                kinds = None
        todo.append((node, kinds, guard))
    cache = _cache()
    new = sorted((k for k in freq if k not in cache), key=lambda k: -freq[k])
    allowed = set(cache) | set(new[:MAX_NEW_SHAPES])
    # top-down: a control generated inside its parent's function gets no function of its own
    inside: set[int] = set()
    plan: list[tuple[Any, tuple[str, ...] | None, Any]] = []
    for node, kinds, guard in todo:
        if guard is _CHAIN:
            plan.append((node, kinds, guard))
            continue
        if nesting and id(node) in inside:
            continue
        if kinds is not None and (type(node), kinds, guard is not None) not in allowed:
            kinds = None
            if nesting:  # the shape without nested children, if it is compiled already
                flat = tuple(_kind(c) for c in node.children)
                if _unrolled(flat) and (type(node), flat, guard is not None) in cache:
                    kinds = flat
        if nesting and kinds is not None:
            _mark_nested(node.children, kinds, inside)
        plan.append((node, kinds, guard))
    count = 0
    for node, kinds, guard in reversed(plan):  # children first: a parent binds their ticks
        cls = type(node)
        if guard is _CHAIN:
            chain = chains[id(node)]
            x: Any = chain[-1].children[0]
            k = _kind(x)
            if k not in "LNYSF":
                k = "N"  # a guarded leaf, a SubTree, a decorator: the chain ends in its execute_tick
            extra = [x.call] if k in ("L", "Y") else [x.execute_tick] if k == "N" else []
            roles = "".join(_role(n) or "C" for n in chain)
            extra += [cast(Any, n).MAP for n, role in zip(chain, roles) if role == "M"]
            node.execute_tick = _chain_factory(roles, k)(*chain, x, *extra, *_SINK)
            node._fast = True
        elif kinds is None:
            # the loop form, each child ticked by its kind's code
            _install(node, _loop_tick(node))
        else:
            args: list[Any] = [node]
            if guard is not None:
                res, state, rb = guard
                args += [state, rb, res, node.blackboard.version, node.blackboard]
            for c, k in zip(node.children, kinds):
                args += _child_args(c, k)
            fast = _factory(cls, kinds, guard is not None)(*args, *_SINK)
            if guard is not None:
                node.execute_tick = fast  # its only condition is in the generated code
                node._fast = True
            else:
                _install(node, fast)
        count += 1
    return count


def _kinds_of(nodes: list[Any], chains: dict[int, list[Node]], members: set[int]) -> Callable[[Node], str]:
    """`_kind`, with the controls that can be generated inside their parent as nested kinds
    (`_nested_kind`): unguarded, not part of a chain, unrolled, and small enough."""
    memo: dict[int, str] = {}

    def kind(c: Node) -> str:
        k = memo.get(id(c))
        if k is not None:
            return k
        k = _kind(c)
        if k == "N" and type(c) in _SHAPES and not c._guarded and id(c) not in chains and id(c) not in members:
            inner = tuple(kind(g) for g in c.children)
            nk = (_nested_kind(type(c), inner) if _unrolled(inner) else
                  _wide_kind(type(c), _wide_args(c)[0]) if inner else "N")
            if nk != "N":
                n, d = _SIZE[nk]
                if n <= MAX_NESTED_NODES and d <= MAX_NESTED_DEPTH:
                    k = nk
        elif k == "T" or k == "M":
            xk = kind(c.children[0])
            if xk[0] == "C" or xk[0] == "W":
                n, d = _SIZE[xk]
                if n < MAX_NESTED_NODES:
                    k += xk
        memo[id(c)] = k
        return k

    return kind


def _mark_nested(children: Any, kinds: tuple[str, ...], inside: set[int]) -> None:
    """Mark the controls whose code is generated in their parent's: they get no function of their
    own, and are `_fast` (ticked by generated code) all the same."""
    for c, k in zip(children, kinds):
        if (k[0] == "T" or k[0] == "M") and len(k) > 1:
            c, k = c.children[0], k[1:]
        if k[0] == "C" or k[0] == "W":
            inside.add(id(c))
            c._fast = True
            if k[0] == "C":  # (the children of a wide control are ticked in its loop, or called)
                _mark_nested(c.children, _NESTED[k][1], inside)


def _single_guard(node: Node) -> tuple[Status, list[Any], Callable[[Any], bool]] | None:
    guards = _pure_guards(node)
    return guards[0] if guards is not None and len(guards) == 1 else None


def _install(node: Any, fast: Callable[[], Status]) -> None:
    """A node with scripted conditions keeps them: the generated code is its `_tick`, which
    `execute_tick` runs between them (the generated epilogue then finds nothing to do)."""
    if node._guarded:
        node._tick = fast
    else:
        node.execute_tick = fast
    node._fast = True


def source_for(node: Node) -> str | None:
    """The generated source behind a node's tick (for debugging), or None."""
    cls = type(node)
    if cls not in _SHAPES:
        return None
    guard = _single_guard(node) is not None
    nested = _kinds_of([], _chains(list(node.iter_nodes())), set())
    for kind in (nested, _kind):  # with the controls generated inside it, else without
        for cache in _CACHES:
            fac = cache.get((cls, tuple(kind(c) for c in node.children), guard))
            if fac is not None:
                return getattr(fac, "__source__", None)
    return None


def _generated(fn: Any) -> str | None:
    """The registered file name of a generated function (or a method made of one), else None."""
    code = getattr(getattr(fn, "__func__", fn), "__code__", None)
    name = code.co_filename if code is not None else ""
    return name if name in SOURCES else None


def compiled_sources(nodes: list[Any]) -> list[tuple[str, str, list[str]]]:
    """What a (built, specialised) tree's nodes run that was generated: (file name, source, the paths
    of the nodes it ticks), in the order first met in preorder. A control generated inside its
    parent's function is listed with the parent's; a class's compiled `_tick` with every node of it
    that runs it."""
    found: dict[str, list[str]] = {}
    for n in nodes:
        if n._fast and _generated(getattr(n, "execute_tick", None)) is None and \
                _generated(getattr(type(n), "_tick", None)) == _generated(getattr(n, "_tick", None)):
            continue  # ticked by its parent's generated code: nothing of its own runs
        for attr in ("execute_tick", "_tick"):
            name = _generated(getattr(n, attr, None))
            if name is not None:
                found.setdefault(name, []).append(n.path)
                break
    return [(name, SOURCES[name], paths) for name, paths in found.items()]


def compiled_listing(nodes: list[Any]) -> str:
    """`btrun show --compiled`: every generated source a tree runs, each under a header naming it
    (as tracebacks name it) and the nodes it ticks."""
    out = [] if ENABLED else ["# the fast path is off (BT_INTERP_NO_FASTPATH): only the classes' own code runs", ""]
    for name, code, paths in compiled_sources(nodes):
        shown = ", ".join(paths[:5]) + (f" and {len(paths) - 5} more" if len(paths) > 5 else "")
        out.append(f"# {name}: ticks {shown}")
        out.append(code.rstrip("\n"))
        out.append("")
    return "\n".join(out) + ("\n" if out else "")


__all__ = ["specialise", "unspecialise", "source_for", "compiled_sources", "compiled_listing", "MAX_CHILDREN", "MAX_INSTANT_CHILDREN", "ENABLED"]


class disabled:
    """`with fastpath.disabled():` builds trees without generated ticks (e.g. to instrument
    every node's `tick`, which the generated code bypasses for inlined children)."""

    def __enter__(self) -> "disabled":
        global ENABLED
        self._prev, ENABLED = ENABLED, False
        return self

    def __exit__(self, *exc: object) -> None:
        global ENABLED
        ENABLED = self._prev
