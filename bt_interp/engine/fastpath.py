"""The fast path: `execute_tick` compiled for the hot control nodes (generated Python, same semantics).

The paper's trees are mostly Sequences and Fallbacks (reactive or not) over conditions and actions.
In the plain object design each child costs a method call plus attribute traffic on both sides.
Here, before a tree's first tick (`Tree.tick` calls `Tree.specialise`), each Sequence / Fallback /
ReactiveSequence / ReactiveFallback (and the Async variants, SequenceWithMemory) that is not
generated inside its parent's function gets a function equal to its `execute_tick` over its
subtree. There is one generator, and it is recursive:

* every child has a *kind* (`_kind`, `_kinds_of`), and each kind has one emitter, code that ticks
  the child and leaves its status in `cs` (`_leaf`): a plugin function "L" (behind pure
  pre-conditions "P"/"G"), `AlwaysSuccess`/`AlwaysFailure` "S"/"F" and a generator action "Y" are
  done in place (the plugin called directly, the leaf's `execute_tick` bookkeeping inline); a
  SubTree "T" and a simple decorator (Inverter, ForceSuccess, ForceFailure) "M" have their own
  rule and bookkeeping generated around their child's code (`_wrapper`); any other node "N" is
  called through its bound `execute_tick`;
* a control is a kind too: "C<n>", its class's rule (`nodes.composite.CompositeRule`, compiled by
  `nodes.composite.composite_source`, the same rule the class's hand-written `_tick` follows)
  unrolled over its children's kinds, their code generated inside it; or, with more children than
  are unrolled (`MAX_CHILDREN`, `MAX_INSTANT_CHILDREN`), "W<n>", the loop form of the same rule,
  each child ticked by its kind's code read from tuples (`_loop_child`, `_wide_args`). A control
  with one child that may run is straight-line code (`nodes.composite._one_child`), so a chain of
  single-child controls, SubTrees and decorators nests without a block per level;
* a control's code, and a wrapper's, nested in its parent's has its names prefixed `q<i>_` (`_nested`,
  `_nested_body`: the same lines whatever the depth); `_make` turns the code of the kind of the node
  that gets a function into that function: the one way a function is made;
* the size bound: a control is generated inside its parent while its own code stays within
  `MAX_NESTED_NODES` nodes and `MAX_NESTED_DEPTH` levels of loops; past it the control gets its own
  function (a function is cut at a control, never at a wrapper). In a tree of more than
  `MAX_NESTING_TREE` nodes only single-child controls are nested (their other shapes are too varied
  to be worth a function each), and at most `MAX_NEW_SHAPES` new shapes are compiled per tree.

A watched tree's code tells every status it stores to the tree's status sink (`_OBSERVED`,
`nodes.composite.observed_stores`); a tree nothing observes (no listener, no sink) runs code without
the reports of a change (`_unnoted`), and its first listener switches it back
(`Tree._install_emit`). Nothing here restates a rule: tests/test_fastpath_equivalence.py
ticks random trees with the fast path on and off, tests/test_fastpath_onegen.py the shapes the
generator folds together, and the differential tests against BT.CPP run through it. Sources are
cached per shape, registered with `linecache` under a name that says what they tick (`btrun show
--compiled TREE` prints them). A tree specialises itself before its first tick, so every tick of a
tree runs the same code; a large generated function's compiled code is kept on disk
(`nodes.composite.compiled`, in `~/.cache/bt_interp/compiled`, `BT_INTERP_CODE_CACHE=off` to not),
so a short run does not pay for compiling it again. Set `BT_INTERP_NO_FASTPATH=1` to disable the
fast path (for comparison).
"""

from __future__ import annotations

import builtins
import keyword
import os
import re
from collections import Counter
from typing import Any, Callable

from ..nodes.actions import AlwaysFailure, AlwaysSuccess
from ..core.cachedir import code_cache_dir, digest as _digest
from ..nodes.composite import (ENV, INSTANT, SOURCES, cached_source, composite_source, compiled, keep_source,
                               observed_stores, one_child)
from ..nodes.controls import (AsyncFallback, AsyncSequence, Fallback, ReactiveFallback, ReactiveSequence,
                              Sequence, SequenceWithMemory)
from ..nodes.leaves import FunctionAction, FunctionCondition, GeneratorAction
from ..nodes.base import SNAPSHOT_SINK, Node
from ..nodes.decorators import ForceFailure, ForceSuccess, Inverter, SubTree
from ..core.status import SKIPPED, Status

MAX_CHILDREN = 8
#: children that all answer at once (plugin functions, constants) compile to code linear in their
#: number, so such a node is unrolled up to this many (the AUV's safety checks are nine)
MAX_INSTANT_CHILDREN = 16
ENABLED = not os.environ.get("BT_INTERP_NO_FASTPATH")

#: the generated factories by shape: for unwatched trees with listeners, for watched ones, for those
#: watched by snapshot observers only and for trees nothing observes (`_OBSERVED`)
_CACHES: tuple[dict[tuple[Any, ...], Any], ...] = ({}, {}, {}, {})
_CACHE = _CACHES[0]
#: the tree being generated for (`specialise(nodes, sink)`): 0 unwatched; 1 watched, every status
#: store is kept and told to the tree's status sink (`nodes.composite.observed_stores`), the factories
#: take `sink`; 2 watched by snapshot observers only (`SNAPSHOT_SINK`): every store is kept, each reset
#: keeps the node's previous status in `_prev`, nothing is called; 3 observed by nothing (no
#: listener, no sink, `TreeContext.emit` None): no change is reported, so the code keeps no
#: reported status (`_last`, `Node._note`), see `_unnoted`
_OBSERVED = [0]
_WATCHED, _SNAPSHOT, _SILENT = 1, 2, 3


def _cache() -> dict[tuple[Any, ...], Any]:
    return _CACHES[_OBSERVED[0]]


def _finish(code_lines: list[str]) -> tuple[list[str], list[str]]:
    """(the `make` parameters to add, the lines) for the current mode: a watched tree's code tells
    its stores to `sink`."""
    if _OBSERVED[0] == _WATCHED:
        return ["sink"], observed_stores(code_lines)
    if _OBSERVED[0] == _SNAPSHOT:
        return [], observed_stores(code_lines, snapshot=True)
    if _OBSERVED[0] == _SILENT:
        return [], _unnoted(code_lines)
    return [], code_lines


#: a report of a change (`Node.execute_tick`'s "if s is not self._last: self._note(s)"), as generated
_NOTE_IF = re.compile(r"^(\s*)if (?:(\w+) is not (\w+)\._last|(\w+)\._last is not (\w+)):$")


def _unnoted(lines: list[str]) -> list[str]:
    """Generated lines without their reports of a change, for a tree nothing observes: each
    `if s is not x._last:` and its `x._note(s)` go (a block left empty gets `pass`). The reported
    status, `_last`, is then not kept while nothing listens; `Tree._install_emit` sets it from the
    stored status before the first listener hears anything."""
    out: list[str] = []
    i, n = 0, len(lines)
    while i < n:
        line = lines[i]
        m = _NOTE_IF.match(line) if "._last" in line else None
        if m is not None and i + 1 < n:
            ind, value, node = m[1], m[2] or m[5], m[3] or m[4]
            if lines[i + 1] == f"{ind}    {node}._note({value})" and (i + 2 >= n or _indent(lines[i + 2]) <= len(ind)):
                i += 2
                head = out[-1] if out else ""
                if head.endswith(":") and (i >= n or _indent(lines[i]) <= _indent(head)):
                    out.append(" " * (_indent(head) + 4) + "pass")   # the block held only the report
                continue
        out.append(line)
        i += 1
    return out


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip(" "))
from ..core.errors import ScriptError  # noqa: E402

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


def _wrapper(i: int, k: str, ind: str, c: str = "") -> list[str]:
    """Child i is a SubTree ("T") or a mapped decorator ("M") over the node x{i}, ticked with t{i}:
    its `execute_tick` in place (`Node.execute_tick` over `SubTree._tick` / `_Mapped._tick`, then
    `DecoratorNode.execute_tick`'s reset of a completed child), its status left in `cs`.  Whatever
    x{i} lets escape passes through, as it does through the parent's own generated code. `c`: the
    wrapper's name, if not c{i}."""
    c, x = c or f"c{i}", f"x{i}"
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
#: a control is generated inside its parent while its own code stays this small: this many nodes
#: (its subtree's, as far as generated with it), and this many levels of loops (one child adds none)
MAX_NESTED_NODES = 40
MAX_NESTED_DEPTH = 5
#: (a chain of single-child nodes is cut into a function every MAX_NESTED_NODES nodes)
MAX_CHAIN = MAX_NESTED_NODES
#: in larger trees only single-child controls are generated inside their parent (chains: their other
#: shapes are too varied to nest them)
MAX_NESTING_TREE = 400


def _nested_kind(cls: type[Node], kinds: tuple[str, ...]) -> str:
    key = (cls, kinds)
    k = _NESTED_IDS.get(key)
    if k is None:
        k = f"C{len(_NESTED_IDS)}"
        sizes = [_size(kj) for kj in kinds]
        # (one child that may run: straight-line code, `nodes.composite._one_child`, no block of its own)
        block = 0 if len(kinds) == 1 and kinds[0] not in INSTANT else 1
        _SIZE[k] = (1 + sum(n for n, _ in sizes), block + max(d for _, d in sizes))
        _NESTED[k] = key
        _NESTED_IDS[key] = k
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
    if len(k) > 1:  # a SubTree or decorator over a nested control (or over such a wrapper)
        n, d = _size(k[1:])
        return n + 1, d
    return 1, 0


#: the leaves whose code is generated in their parent's (the others are called: "N")
_INLINED = ("L", "P", "G", "S", "F", "Y")
_C0 = re.compile(r"\bc0\b")


def _nestable(k: str) -> bool:
    """Whether kind `k` is generated inside its parent's function with names of its own (`_nested`):
    a control ("C<n>", "W<n>"), or a SubTree or simple decorator over one ("T"/"M" + such a kind)."""
    return k[0] == "C" or k[0] == "W" or len(k) > 1


#: the names never prefixed: the generated code's globals and Python's
_KEEP = frozenset(_ENV) | frozenset(dir(builtins)) | frozenset(keyword.kwlist)
_NAME = re.compile(r"(?<![.\w])[A-Za-z_]\w*")


def _nested(i: int, k: str, ind: str, name: str) -> list[str]:
    """The code of the nested kind `k` (child i of the function being generated, `name` in it),
    its `execute_tick` bookkeeping included, its status left in `cs`: every name of its own is
    prefixed `q{i}_` so it cannot touch the parent's, except the variable its status ends in, which
    is the parent's `cs` (the parent reads it only once the child's code is over).

    Names are returned marked `@@` (names of the function being generated): the body of an
    enclosing nested control marks only its own lines, and `_make` removes the marks."""
    pre = "@@" + f"q{i}_"
    mine = "@@" + name
    own = pre + "node"
    lines, result = _nested_body(k)
    # its status is left in the parent's `cs` itself (no copy a level): no line of its own names it
    status = pre + result
    theirs = re.compile(re.escape(status) + r"\b")
    out = []
    for line in lines:
        line = ind + line.replace("@@", pre).replace(own, mine)
        out.append(theirs.sub("@@cs", line) if status in line else line)
    return out


_BODIES: dict[tuple[str, int], tuple[list[str], str]] = {}


def _nested_body(k: str) -> tuple[list[str], str]:
    """The lines of `_nested` for kind `k`, unindented, every name marked `@@` (made once per kind),
    and the variable they leave the status in (`s` for a control of more than one child, else `cs`)."""
    made = _BODIES.get((k, _OBSERVED[0]))
    if made is not None:
        return made
    result = "cs"
    if k[0] == "T" or k[0] == "M":  # a wrapper (under a wrapper): its code as its parent's child 0
        body = _wrapper(0, k, "    ", "node")
    elif k in _INLINED:  # a leaf under a wrapper
        body = [_C0.sub("node", line) for line in _leaf(0, k, "    ")]
    else:
        observed = _OBSERVED[0] == _WATCHED
        if k[0] == "W":
            cls, present = _WIDE[k]
            body = composite_source(cls.RULE, None, None, bound=True, child=_loop_child(present))  # type: ignore[attr-defined]
            result = "s"
        else:
            cls, kinds = _NESTED[k]
            body = composite_source(cls.RULE, kinds, _leaf, observed=observed)  # type: ignore[attr-defined]
            result = "cs" if one_child(cls.RULE, kinds, observed) else "s"  # type: ignore[attr-defined]
        body += [f"    if {result} is not SKIPPED:", f"        node.status = {result}",
                 f"    if {result} is not node._last:", f"        node._note({result})"]
    lines = []
    for line in body:
        assert line.startswith("    ") and "return" not in line, line
        # a line of a control nested in this one is marked already
        lines.append(line[4:] if "@@" in line else _mark(line[4:]))
    _BODIES[(k, _OBSERVED[0])] = lines, result
    return lines, result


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
    if k[0] == "T" or k[0] == "M" or k in _INLINED:  # (the wrapper or leaf itself is the body's `node`)
        return _child_params(0, k)[1:]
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
    if k[0] == "T" or k[0] == "M" or k in _INLINED:
        return _child_args(node, k)[1:]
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
                f"{ind}else:",  # completed and not reset by the parent: the same status again
                f"{ind}    cs = ys",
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
    its parent's function), its names as they are, returning its status.

    A large source is kept on disk under the key of what it is made from (`_source_key`), so that
    a run of a tree met before reads it instead of generating it (the AUV mission's: 10-15 ms of
    every start); the same source, so the same code."""
    key = _source_key(k, guarded)
    code = cached_source(key) if key is not None else None
    if code is None:
        lines, result = _nested_body(k)
        body = ["    " + line.replace("@@", "") for line in lines] + [f"    return {result}"]
        if guarded:
            body = _GUARD_PRELUDE + body
        params = ["node"] + (["ngs", "ngrb", "ngres", "nver", "nbb"] if guarded else []) + _own_params(k)
        extra, lines = _finish(body)
        src = [f"def make({', '.join(params + extra)}):", "  def tick():"]
        src += ["  " + line for line in lines]
        src += ["  return tick"]
        code = "\n".join(src) + "\n"
        if key is not None:
            keep_source(key, code)
    ns = compiled(code, f"bt_interp.engine.fastpath {what}{_mode_name()}", dict(_ENV))
    made: Callable[..., Any] = ns["make"]
    made.__source__ = code  # type: ignore[attr-defined]
    return made


#: the digest of what generates the sources (the files of this package and of `bt_interp.nodes`,
#: whose rules and leaves it reads, and the Python that runs them), worked out once: [] not yet,
#: [None] unreadable (no source is kept then)
_GENERATOR: list[bytes | None] = []


def _generator_digest() -> bytes | None:
    if not _GENERATOR:
        import sys
        from .. import nodes
        parts = [sys.version.encode()]
        try:
            for folder in (os.path.dirname(__file__), os.path.dirname(nodes.__file__ or "")):
                for name in sorted(e.name for e in os.scandir(folder) if e.name.endswith(".py")):
                    with open(os.path.join(folder, name), "rb") as fh:
                        parts += [name.encode(), fh.read()]
            _GENERATOR.append(_digest(b"\0".join(parts)))
        except (OSError, TypeError):   # (no files: a frozen or zipped install)
            _GENERATOR.append(None)
    return _GENERATOR[0]


def _source_key(k: str, guarded: bool) -> bytes | None:
    """The key of the source `_make` makes for kind `k`: the generator (`_generator_digest`), the
    shape `k` stands for written out in full (`_canonical`: the kind numbers are this process's
    own), whether it is guarded and who observes the tree (`_OBSERVED`); None without the cache."""
    if code_cache_dir() is None:
        return None
    gen = _generator_digest()
    if gen is None:
        return None
    return _digest(b"\0".join([gen, _canonical(k).encode("utf-8", "surrogatepass"), b"g" if guarded else b"-",
                               str(_OBSERVED[0]).encode()]))


def _canonical(k: str) -> str:
    """Kind `k` written out: each control's class (and its rule) over its children's kinds."""
    first = k[0]
    if first == "C":
        cls, kinds = _NESTED[k]
        return f"{cls.__module__}.{cls.__qualname__}={cls.RULE!r}({','.join(map(_canonical, kinds))})"  # type: ignore[attr-defined]
    if first == "W":
        cls, present = _WIDE[k]
        return f"{cls.__module__}.{cls.__qualname__}={cls.RULE!r}[{','.join(present)}]"  # type: ignore[attr-defined]
    if len(k) > 1:  # a SubTree or decorator over a nested kind
        return f"{first}<{_canonical(k[1:])}>"
    return k


def _mode_name() -> str:
    return ("", ", watched", ", snapshot", ", unobserved")[_OBSERVED[0]]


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


#: at most this many new shapes are compiled per tree; rarer shapes use the loop variants
MAX_NEW_SHAPES = 48


#: the extra argument of every `make` while generating for a watched tree: the tree's status sink
_SINK: list[Any] = []


def specialise(nodes: list[Any], sink: Callable[..., None] | None = None, observed: bool = True) -> int:
    """Install generated ticks on every eligible control node (children first). Returns how many.

    `sink`: the tree's status sink (`TreeContext.sink`) while it is watched: the generated code then
    stores every status and tells each change to it, as `Node.set_status` does (for `SNAPSHOT_SINK`,
    which is never called, it keeps each reset node's previous status inline, in `_prev`).
    `observed=False` (no sink, and no listener: `TreeContext.emit` is None): the code reports no
    change and keeps no reported status (`_unnoted`). Then the tree's `watch.after_install`
    callbacks run."""
    try:
        if not ENABLED:
            return 0
        _OBSERVED[0] = ((0 if observed else _SILENT) if sink is None else _SNAPSHOT if sink is SNAPSHOT_SINK
                        else _WATCHED)
        _SINK[:] = [sink] if _OBSERVED[0] == _WATCHED else []
        try:
            return _specialise(nodes)
        finally:
            _OBSERVED[0] = 0
            _SINK[:] = []
    finally:
        tree = nodes[0].ctx.tree if nodes else None
        if getattr(tree, "_watch", None) is not None:   # (an unwatched run never imports bt_interp.engine.watch)
            from . import watch
            watch.installed(tree)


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
    nesting = len(nodes) <= MAX_NESTING_TREE
    kind = _kinds_of(nesting)
    # every control to compile, in preorder: (node, its children's kinds (None: the loop form),
    # its single pure guard)
    todo: list[tuple[Any, tuple[str, ...] | None, Any]] = []
    for node in nodes:
        cls = type(node)
        if cls not in _SHAPES or node._fast or node._hooks is not None:
            continue
        children = node.children
        if not children:
            continue
        guard = _single_guard(node)
        kinds: tuple[str, ...] | None = None
        if len(children) <= MAX_INSTANT_CHILDREN:
            kinds = tuple(map(kind if nesting or len(children) == 1 else _kind, children))
            if not _unrolled(kinds):
                kinds = None
        todo.append((node, kinds, guard))
    # the functions to make: the most common new shapes only are compiled, so a large, varied tree
    # costs little (counted over the functions a first plan makes)
    cache = _cache()
    freq = Counter((type(node), kinds, guard is not None) for node, kinds, guard in _plan(todo, None)[0]
                   if kinds is not None)
    new = sorted((k for k in freq if k not in cache), key=lambda k: -freq[k])
    plan, inside = _plan(todo, set(cache) | set(new[:MAX_NEW_SHAPES]))
    for node in inside.values():
        node._fast = True  # ticked by generated code: its parent's
    count = 0
    for node, kinds, guard in reversed(plan):  # children first: a parent binds their ticks
        cls = type(node)
        if kinds is None:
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


def _kinds_of(nesting: bool) -> Callable[[Node], str]:
    """`_kind`, with the controls that are generated inside their parent as kinds of their own:
    unguarded, small enough (`MAX_NESTED_NODES`, `MAX_NESTED_DEPTH`), unrolled ("C<n>",
    `_nested_kind`) or wide ("W<n>", `_wide_kind`), also under a SubTree or a simple decorator. In a
    large tree (not `nesting`), only the controls with one child (chains of single-child nodes)."""
    memo: dict[int, str] = {}

    def kind(c: Node) -> str:
        k = memo.get(id(c))
        if k is not None:
            return k
        k = _kind(c)
        children = c.children
        if k == "N" and type(c) in _SHAPES and not c._guarded and children and (nesting or len(children) == 1):
            inner = tuple(map(kind, children)) if len(children) <= MAX_INSTANT_CHILDREN else ()
            nk = _nested_kind(type(c), inner) if inner and _unrolled(inner) else _wide_kind(type(c), _wide_args(c)[0])
            n, d = _SIZE[nk]
            if n <= MAX_NESTED_NODES and d <= MAX_NESTED_DEPTH:
                k = nk
        elif k == "T" or k == "M":
            xk = kind(children[0])
            if xk != "N":  # its child's code in its own (a function is cut at a control, never at a
                k += xk    # wrapper: its class's code would run, a frame or two of its own)
        memo[id(c)] = k
        return k

    return kind


Plan = list[tuple[Any, "tuple[str, ...] | None", Any]]


def _plan(todo: Plan, allowed: set[tuple[Any, ...]] | None) -> tuple[Plan, dict[int, Node]]:
    """Top-down, the controls that get a function of their own (a control generated inside its
    parent's function gets none), and those generated inside their parent's (by id). A function
    whose shape is not `allowed` is made without nested children if that shape is compiled already,
    else in the loop form."""
    cache = _cache()
    inside: dict[int, Node] = {}
    plan: Plan = []
    for node, kinds, guard in todo:
        if id(node) in inside:
            continue
        if allowed is not None and kinds is not None and (type(node), kinds, guard is not None) not in allowed:
            flat = tuple(_kind(c) for c in node.children)
            kinds = flat if (type(node), flat, guard is not None) in cache and _unrolled(flat) else None
        if kinds is not None:
            _mark_nested(node.children, kinds, inside)
        plan.append((node, kinds, guard))
    return plan, inside


def _mark_nested(children: Any, kinds: tuple[str, ...], inside: dict[int, Node]) -> None:
    """Collect the controls whose code is generated in their parent's: they get no function of their
    own, and are `_fast` (ticked by generated code) all the same."""
    for c, k in zip(children, kinds):
        while (k[0] == "T" or k[0] == "M") and len(k) > 1:
            c, k = c.children[0], k[1:]
        if k[0] == "C" or k[0] == "W":
            inside[id(c)] = c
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
    for kind in (_kinds_of(True), _kinds_of(False), _kind):  # with the controls generated inside it, else without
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
