"""Specialised tick functions for the hot control nodes (generated Python, same semantics).

The paper's trees are mostly Sequences and Fallbacks (reactive or not) over conditions
and actions.  In the plain object design each child costs a method call plus attribute
traffic on both sides.  Here, after a tree is built, each Sequence / Fallback /
ReactiveSequence / ReactiveFallback (and the Async variants) with at most `MAX_CHILDREN`
children gets a tick function generated for its exact shape:

* plugin-function leaves (`FunctionCondition`, `FunctionAction` without scripted
  conditions) and `AlwaysSuccess` / `AlwaysFailure` are inlined: the plugin is called
  directly and the leaf's status bookkeeping is done in place;
* other children are called through their bound `tick`;
* the loop over children is unrolled, so a memory node resumes with one comparison per
  child, and "reset / halt the other children" is straight-line code.

The generated code is the class's `tick` (in `nodes/controls.py`) with those
substitutions, nothing more; the differential tests against BT.CPP run through it.
Sources are cached per shape. Nodes with more than `MAX_CHILDREN` children use a loop over
pre-bound ticks instead of unrolled code. A `Tree` specialises itself before its second tick,
so loading stays fast and a tree ticked once pays nothing.
Set `BT_INTERP_NO_FASTPATH=1` to disable it (for comparison).
"""

from __future__ import annotations

import os

from .nodes.actions import AlwaysFailure, AlwaysSuccess
from .nodes.controls import (AsyncFallback, AsyncSequence, Fallback, ReactiveFallback, ReactiveSequence,
                             Sequence)
from .nodes.leaves import _RESULT, FunctionAction, FunctionCondition
from .status import FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS

MAX_CHILDREN = 8
ENABLED = not os.environ.get("BT_INTERP_NO_FASTPATH")

_CACHE: dict[tuple, object] = {}
from .errors import ScriptError  # noqa: E402

_ENV = {"RES": _RESULT, "ScriptError": ScriptError, "IDLE": IDLE, "RUNNING": RUNNING, "SUCCESS": SUCCESS,
        "FAILURE": FAILURE, "SKIPPED": SKIPPED}


def _kind(child) -> str:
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
    return "N"


def _pure_guards(node):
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
        head = None
    if head is not None:
        return head + [f"{ind}if cs is None:",
                       *["    " + line for line in _leaf(i, "L", ind, store)],
                       f"{ind}else:",
                       *([f"{ind}    if cs is not SKIPPED:", f"{ind}        {c}.status = cs"] if store else []),
                       f"{ind}    if cs is not {c}._last:",
                       f"{ind}        {c}._note(cs)"]
    return [f"{ind}cs = None",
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
            f"{ind}        cs = {c}._fail(e)",
            f"{ind}if cs is None:",
            *["    " + line for line in _leaf(i, "L", ind, store)],
            f"{ind}else:",
            *([f"{ind}    if cs is not SKIPPED:", f"{ind}        {c}.status = cs"] if store else []),
            f"{ind}    if cs is not {c}._last:",
            f"{ind}        {c}._note(cs)"]


def _leaf(i: int, k: str, ind: str, store: bool = True) -> list[str]:
    """Code that ticks child i and leaves its status in `cs`.

    `store=False` skips writing the leaf's status: in a node whose children all answer at
    once, every child is reset to IDLE before the node returns, so nothing can see it.
    """
    c = f"c{i}"
    keep = [f"{ind}{c}.status = cs"] if store else []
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
                f"{ind}    else:",
                f"{ind}        try:",
                f"{ind}            cs = RES[r]",
                f"{ind}        except Exception:",
                f"{ind}            cs = {c}._bad_result(r)",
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
                *([f"{ind}{c}.status = {st}"] if store else []),
                f"{ind}if {c}._last is not {st}:",
                f"{ind}    {c}._note({st})"]
    return [f"{ind}cs = t{i}()"]


def _reset_one(i: int, k: str, ind: str) -> list[str]:
    if k == "N":
        return [f"{ind}if c{i}.status is RUNNING:", f"{ind}    c{i}.halt_node()", f"{ind}c{i}.status = IDLE"]
    return [f"{ind}c{i}.status = IDLE"]


def _reset_all(kinds, ind: str, skip: int | None = None) -> list[str]:
    out = []
    for j, k in enumerate(kinds):
        if j != skip:
            out += _reset_one(j, k, ind)
    return out


def _epilogue() -> list[str]:
    return ["    if s is not SKIPPED:",
            "        node.status = s",
            "    if s is not node._last:",
            "        node._note(s)",
            "    return s"]


def _memory_source(kinds: tuple[str, ...], fallback: bool, asynch: bool) -> list[str]:
    """Sequence / Fallback (and Async*): resume at the running child.

    Two shapes need no memory at all, so they skip it: children that all answer at once
    (plugin functions, AlwaysSuccess/Failure: never RUNNING, never SKIPPED), and a single
    child (it is always the one to resume, and a skip completes the node in the same tick).
    """
    n = len(kinds)
    go_on, stop = ("FAILURE", "SUCCESS") if fallback else ("SUCCESS", "FAILURE")
    done = "FAILURE" if fallback else "SUCCESS"
    # children that never run (functions, constants, guarded functions that may be SKIPPED):
    # the node never returns RUNNING, so it needs no memory and every child is IDLE again
    # when it returns
    sync = not asynch and all(k in "LSFPG" for k in kinds)
    can_skip = any(k in "PG" for k in kinds)
    single = n == 1 and not sync
    if sync:
        # (a node whose children were all skipped returns SKIPPED and, as in BT.CPP, stays RUNNING)
        L = (["    node.status = RUNNING", "    skipped = 0"] if can_skip else []) + ["    while True:"]
    elif single:
        L = ["    node.status = RUNNING", "    while True:"]
    else:
        L = ["    st = node.status",
             "    if st is IDLE or st is SKIPPED:",
             "        node.skipped = 0",
             "    node.status = RUNNING",
             "    idx = node.idx",
             "    while True:"]
    for i, k in enumerate(kinds):
        if sync or single:
            ind = "        "
        else:
            ind = "            "
            L.append(f"        if idx <= {i}:")
        if asynch and i < n - 1 and k == "N":
            L.append(f"{ind}prev = c{i}.status")
        L += _leaf(i, k, ind, store=not sync)
        L.append(f"{ind}if cs is {go_on}:")
        if asynch and i < n - 1:
            if k == "N":
                L.append(f"{ind}    if prev is IDLE:")
                extra = "    "
            else:
                extra = ""  # a function leaf was IDLE before this tick: the async node yields
            L += [f"{ind}    {extra}node.idx = {i + 1}",
                  f"{ind}    {extra}s = RUNNING",
                  f"{ind}    {extra}break"]
        else:
            L.append(f"{ind}    pass")
        L.append(f"{ind}elif cs is {stop}:")
        if not sync:
            L += _reset_all(kinds, ind + "    ")
        if not sync and not single:
            L.append(f"{ind}    node.idx = 0")
        L += [f"{ind}    s = {stop}", f"{ind}    break"]
        if k == "N":
            L += [f"{ind}elif cs is RUNNING:"]
            if not single:
                L.append(f"{ind}    node.idx = {i}")
            L += [f"{ind}    s = RUNNING",
                  f"{ind}    break",
                  f"{ind}elif cs is SKIPPED:"]
            if single:
                L.append(f"{ind}    pass")
            else:
                L.append(f"{ind}    node.skipped += 1")
            L += [f"{ind}else:",
                  f"{ind}    s = node._tick_error(node._idle_child())",
                  f"{ind}    break"]
        elif k in ("P", "G"):
            L += [f"{ind}elif cs is SKIPPED:",
                  f"{ind}    {'skipped += 1' if sync else 'pass' if single else 'node.skipped += 1'}"]
    if single:
        L += ["        all_skipped = cs is SKIPPED"]
    elif not sync:
        L += [f"        all_skipped = node.skipped == {n}"]
    if not sync:
        L += _reset_all(kinds, "        ")
    if sync:
        L += [f"        s = SKIPPED if skipped == {n} else {done}" if can_skip else f"        s = {done}",
              "        break"]
    elif single:
        L += [f"        s = SKIPPED if all_skipped else {done}", "        break"]
    else:
        L += ["        node.idx = 0",
              "        node.skipped = 0",
              f"        s = SKIPPED if all_skipped else {done}",
              "        break"]
    return L + _epilogue()


def _reactive_source(kinds: tuple[str, ...], fallback: bool) -> list[str]:
    """ReactiveSequence / ReactiveFallback: every child from the first on every tick."""
    go_on, stop = ("FAILURE", "SUCCESS") if fallback else ("SUCCESS", "FAILURE")
    done = "FAILURE" if fallback else "SUCCESS"
    sync = all(k in "LSFPG" for k in kinds)  # then every child is IDLE again when the node returns
    can_skip = any(k in "PG" for k in kinds)
    L = ((["    node.status = RUNNING", "    all_skipped = True"] if can_skip else []) + ["    while True:"] if sync else
         ["    node.status = RUNNING", "    all_skipped = True", "    while True:"])
    ind = "        "
    for i, k in enumerate(kinds):
        L += _leaf(i, k, ind, store=not sync)
        if sync:
            L += [f"{ind}if cs is {stop}:", f"{ind}    s = {stop}", f"{ind}    break"]
            if can_skip:
                L += [f"{ind}if cs is not SKIPPED:", f"{ind}    all_skipped = False"]
            continue
        L += [f"{ind}if cs is {go_on}:", f"{ind}    all_skipped = False"]
        L.append(f"{ind}elif cs is {stop}:")
        L += _reset_all(kinds, ind + "    ")
        L += [f"{ind}    s = {stop}", f"{ind}    break"]
        if k == "N":
            L.append(f"{ind}elif cs is RUNNING:")
            L += _reset_all(kinds, ind + "    ", skip=i)
            L += [f"{ind}    s = RUNNING", f"{ind}    break",
                  f"{ind}elif cs is SKIPPED:",
                  f"{ind}    if c{i}.status is RUNNING:",
                  f"{ind}        c{i}.halt_node()",
                  f"{ind}    c{i}.status = IDLE",
                  f"{ind}else:",
                  f"{ind}    s = node._tick_error(node._idle_child())",
                  f"{ind}    break"]
        elif k in ("P", "G"):
            L += [f"{ind}elif cs is SKIPPED:", f"{ind}    c{i}.status = IDLE"]
    if sync:
        L += [f"{ind}s = SKIPPED if all_skipped else {done}" if can_skip else f"{ind}s = {done}", f"{ind}break"]
    else:
        L += _reset_all(kinds, ind)
        L += [f"{ind}s = SKIPPED if all_skipped else {done}", f"{ind}break"]
    return L + _epilogue()


_SHAPES = {
    Sequence: ("memory", False, False), AsyncSequence: ("memory", False, True),
    Fallback: ("memory", True, False), AsyncFallback: ("memory", True, True),
    ReactiveSequence: ("reactive", False, False), ReactiveFallback: ("reactive", True, False),
}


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


def _factory(cls, kinds: tuple[str, ...], guarded: bool = False):
    """`guarded`: the node itself has one pure pre-condition, checked first (see _GUARD_PRELUDE)."""
    key = (cls, kinds, guarded)
    fac = _CACHE.get(key)
    if fac is not None:
        return fac
    shape, fallback, asynch = _SHAPES[cls]
    body = _memory_source(kinds, fallback, asynch) if shape == "memory" else _reactive_source(kinds, fallback)
    if guarded:
        body = _GUARD_PRELUDE + body
    params = ["node"] + (["ngs", "ngrb", "ngres", "nver", "nbb"] if guarded else [])
    for i, k in enumerate(kinds):
        params.append(f"c{i}")
        if k == "L":
            params.append(f"f{i}")
        elif k == "N":
            params.append(f"t{i}")
        elif k == "P":
            params += [f"f{i}", f"gs{i}", f"grb{i}", f"gres{i}", f"ver{i}", f"bb{i}"]
        elif k == "G":
            params += [f"f{i}", f"g{i}", f"ver{i}", f"bb{i}"]
    src = [f"def make({', '.join(params)}):", "  def tick():"]
    src += ["  " + line for line in body]
    src += ["  return tick"]
    code = "\n".join(src) + "\n"
    ns: dict = {}
    exec(compile(code, f"<bt_interp.fastpath {cls.__name__}{kinds}>", "exec"), dict(_ENV), ns)
    fac = ns["make"]
    fac.__source__ = code
    _CACHE[key] = fac
    return fac


MAX_CHAIN = 40
#: at most this many new shapes are compiled per tree; rarer shapes use the loop variants
MAX_NEW_SHAPES = 48


def _loop_reactive(node, fallback: bool):
    """ReactiveSequence / ReactiveFallback over pre-bound child ticks (no code generation)."""
    children = tuple(node.children)
    ticks = tuple(c.execute_tick for c in children)
    go_on, stop = (FAILURE, SUCCESS) if fallback else (SUCCESS, FAILURE)
    done = FAILURE if fallback else SUCCESS

    def reset(skip=-1):
        for j, c in enumerate(children):
            if j != skip:
                if c.status is RUNNING:
                    c.halt_node()
                c.status = IDLE

    def tick():
        node.status = RUNNING
        all_skipped = True
        for i, t in enumerate(ticks):
            cs = t()
            if cs is go_on:
                all_skipped = False
            elif cs is stop:
                reset()
                s = stop
                break
            elif cs is RUNNING:
                reset(i)
                s = RUNNING
                break
            elif cs is SKIPPED:
                c = children[i]
                if c.status is RUNNING:
                    c.halt_node()
                c.status = IDLE
            else:
                s = node._tick_error(node._idle_child())
                break
        else:
            reset()
            s = SKIPPED if all_skipped else done
        if s is not SKIPPED:
            node.status = s
        if s is not node._last:
            node._note(s)
        return s

    return tick


def _wide_memory(node, fallback: bool, asynch: bool):
    """Sequence / Fallback with more children than are worth unrolling: the class's loop over
    pre-bound child ticks (no attribute lookup or bound-method creation per child)."""
    children = tuple(node.children)
    ticks = tuple(c.execute_tick for c in children)
    n = len(children)
    go_on, stop = (FAILURE, SUCCESS) if fallback else (SUCCESS, FAILURE)
    done = FAILURE if fallback else SUCCESS

    def reset():
        for c in children:
            if c.status is RUNNING:
                c.halt_node()
            c.status = IDLE

    def tick():
        st = node.status
        if st is IDLE or st is SKIPPED:
            node.skipped = 0
        node.status = RUNNING
        idx = node.idx
        while idx < n:
            prev = children[idx].status if asynch else None
            cs = ticks[idx]()
            if cs is go_on:
                idx += 1
                if asynch and prev is IDLE and idx < n:
                    node.idx = idx
                    s = RUNNING
                    break
            elif cs is stop:
                reset()
                node.idx = 0
                s = stop
                break
            elif cs is RUNNING:
                node.idx = idx
                s = RUNNING
                break
            elif cs is SKIPPED:
                idx += 1
                node.skipped += 1
            else:
                s = node._tick_error(node._idle_child())
                break
        else:
            all_skipped = node.skipped == n
            reset()
            node.idx = 0
            node.skipped = 0
            s = SKIPPED if all_skipped else done
        if s is not SKIPPED:
            node.status = s
        if s is not node._last:
            node._note(s)
        return s

    return tick


def _chain_factory(length: int, kind: str):
    """A chain of `length` single-child controls over one child of `kind`, in one function.

    With one child, Sequence, Fallback and their reactive and async variants all behave the
    same: set RUNNING, tick the child, reset it once it completed or was skipped, return its
    status (SKIPPED not stored). So a chain `n0 -> n1 -> ... -> x` unrolls into straight-line
    code: every level's bookkeeping, no call per level.
    """
    key = ("chain", length, kind)
    fac = _CACHE.get(key)
    if fac is not None:
        return fac
    ind = "    "
    L = [f"{ind}n{j}.status = RUNNING" for j in range(length)]
    L += [line.replace("c0", "x").replace("f0", "fx").replace("t0", "tx") for line in _leaf(0, kind, ind)]
    for j in range(length - 1, -1, -1):
        child = "x" if j == length - 1 else f"n{j + 1}"
        L += [f"{ind}if cs is not RUNNING:",
              f"{ind}    if cs is SUCCESS or cs is FAILURE or cs is SKIPPED:"]
        if kind == "N" or j < length - 1:
            L += [f"{ind}        if {child}.status is RUNNING:",
                  f"{ind}            {child}.halt_node()"]
        L += [f"{ind}        {child}.status = IDLE",
              f"{ind}    else:",
              f"{ind}        cs = n{j}._tick_error(n{j}._idle_child())",
              f"{ind}if cs is not SKIPPED:",
              f"{ind}    n{j}.status = cs",
              f"{ind}if cs is not n{j}._last:",
              f"{ind}    n{j}._note(cs)"]
    L.append(f"{ind}return cs")
    params = [f"n{j}" for j in range(length)] + ["x"] + (["fx"] if kind == "L" else ["tx"] if kind == "N" else [])
    src = [f"def make({', '.join(params)}):", "  def tick():"] + ["  " + line for line in L] + ["  return tick"]
    code = "\n".join(src) + "\n"
    ns: dict = {}
    exec(compile(code, f"<bt_interp.fastpath chain{length}{kind}>", "exec"), dict(_ENV), ns)
    fac = ns["make"]
    fac.__source__ = code
    _CACHE[key] = fac
    return fac


def _chainable(node) -> bool:
    return (type(node) in _SHAPES and not node._guarded and node._hooks is None
            and len(node.children) == 1)


def _chains(nodes) -> dict[int, list]:
    """Top-down: the chains of single-child controls (head id -> the chain's nodes)."""
    chains: dict[int, list] = {}
    inner: set[int] = set()
    for node in nodes:  # preorder: a head comes before its chain
        if id(node) in inner or not _chainable(node):
            continue
        chain = [node]
        while len(chain) < MAX_CHAIN and _chainable(chain[-1].children[0]):
            chain.append(chain[-1].children[0])
        if len(chain) >= 2:
            chains[id(node)] = chain
            inner.update(id(n) for n in chain[1:])
    return chains


def specialise(nodes) -> int:
    """Install generated ticks on every eligible control node (children first). Returns how many."""
    if not ENABLED:
        return 0
    chains = _chains(nodes)
    members = {id(n) for chain in chains.values() for n in chain[1:]}
    # compile the most common new shapes only, so a large, varied tree costs little
    freq: dict[tuple, int] = {}
    for node in nodes:
        cls = type(node)
        if cls in _SHAPES and 1 <= len(node.children) <= MAX_CHILDREN:
            key = (cls, tuple(_kind(c) for c in node.children), _single_guard(node) is not None)
            freq[key] = freq.get(key, 0) + 1
    new = sorted((k for k in freq if k not in _CACHE), key=lambda k: -freq[k])
    allowed = set(_CACHE) | set(new[:MAX_NEW_SHAPES])
    count = 0
    for node in reversed(nodes):
        cls = type(node)
        if cls not in _SHAPES or node._fast or id(node) in members or node._hooks is not None:
            continue
        chain = chains.get(id(node))
        if chain is not None:
            x = chain[-1].children[0]
            k = _kind(x)
            extra = [x.call] if k == "L" else [x.execute_tick] if k == "N" else []
            node.execute_tick = _chain_factory(len(chain), k)(*chain, x, *extra)
            node._fast = True
            count += 1
            continue
        children = node.children
        if not children:
            continue
        kinds = tuple(_kind(c) for c in children)
        guard = _single_guard(node)
        if len(children) > MAX_CHILDREN or (cls, kinds, guard is not None) not in allowed:
            shape, fallback, asynch = _SHAPES[cls]
            fast = (_wide_memory(node, fallback, asynch) if shape == "memory"
                    else _loop_reactive(node, fallback))
            _install(node, fast)
            count += 1
            continue
        args = [node]
        if guard is not None:
            res, state, rb = guard
            args += [state, rb, res, node.blackboard.version, node.blackboard]
        for c, k in zip(children, kinds):
            args.append(c)
            if k == "L":
                args.append(c.call)
            elif k == "N":
                args.append(c.execute_tick)
            elif k == "P":
                ((res, state, rb),) = _pure_guards(c)
                args += [c.call, state, rb, res, c.blackboard.version, c.blackboard]
            elif k == "G":
                args += [c.call, _pure_guards(c), c.blackboard.version, c.blackboard]
        fast = _factory(cls, kinds, guard is not None)(*args)
        if guard is not None:
            node.execute_tick = fast  # its only condition is in the generated code
            node._fast = True
        else:
            _install(node, fast)
        count += 1
    return count


def _single_guard(node):
    guards = _pure_guards(node)
    return guards[0] if guards is not None and len(guards) == 1 else None


def _install(node, fast) -> None:
    """A node with scripted conditions keeps them: the generated code is its `_tick`, which
    `execute_tick` runs between them (the generated epilogue then finds nothing to do)."""
    if node._guarded:
        node._tick = fast
    else:
        node.execute_tick = fast
    node._fast = True


def source_for(node) -> str | None:
    """The generated source behind a node's tick (for debugging), or None."""
    cls = type(node)
    if cls not in _SHAPES:
        return None
    kinds = tuple(_kind(c) for c in node.children)
    fac = _CACHE.get((cls, kinds, _single_guard(node) is not None))
    return getattr(fac, "__source__", None)


__all__ = ["specialise", "source_for", "MAX_CHILDREN", "ENABLED"]


class disabled:
    """`with fastpath.disabled():` builds trees without generated ticks (e.g. to instrument
    every node's `tick`, which the generated code bypasses for inlined children)."""

    def __enter__(self):
        global ENABLED
        self._prev, ENABLED = ENABLED, False
        return self

    def __exit__(self, *exc):
        global ENABLED
        ENABLED = self._prev
