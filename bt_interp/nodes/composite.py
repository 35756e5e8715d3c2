"""The rules of the Sequence and Fallback families, written once, compiled to Python.

Sequence, Fallback, their Async variants and SequenceWithMemory resume at the running child
("memory"); ReactiveSequence and ReactiveFallback start from the first child on every tick
("reactive"). Each class only declares its rule (`CompositeRule`: the roles of SUCCESS and
FAILURE, async, whether a stop keeps the position); `composite_source` turns a rule into the
body of a tick function, in one of two forms:

* the *loop* form (`kinds=None`): over `node.children`, any number of them (the fast path's form
  for a node with more children than are unrolled, `bound=True`, each child ticked by its kind);
* the *unrolled* form, for one node's exact children (`kinds`, one letter per child, see
  `bt_interp.engine.fastpath`): straight-line code with the children's ticks inlined by `leaf`; for one
  child that may run, `_one_child` (every rule then ends as its child ends: no loop, so chains of
  single-child nodes nest without a block per level). The fast path generates it, with
  `execute_tick`'s bookkeeping appended, inside the node's parent's function or as the node's own.

Both forms come from the same lines below, so the two cannot drift apart. The classes' own
`_tick` (`nodes.controls`) is the hand-written reference, in BT.CPP's shape; the always-on property
test (tests/test_fastpath_equivalence.py) ticks it against the generated forms on random trees.
"""

from __future__ import annotations

import linecache
import re
from typing import Any, Callable, NamedTuple

from ..core.status import FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS, Status

#: the names the generated code uses
ENV: dict[str, Any] = {"IDLE": IDLE, "RUNNING": RUNNING, "SUCCESS": SUCCESS, "FAILURE": FAILURE,
                       "SKIPPED": SKIPPED}

#: kinds of children that answer at once (never RUNNING): plugin functions, constants,
#: and guarded functions (which may also be SKIPPED)
INSTANT = "LSFPG"
GUARDED = "PG"

#: `leaf(i, kind, indent, store) -> lines` ticks child i and leaves its status in `cs`
Leaf = Callable[[int, str, str, bool], list[str]]
#: `child(index, indent) -> lines` (the bound loop form): ticks the child at `index` (the name of the
#: loop's index variable) into `cs`, with `c` the child itself
Child = Callable[[str, str], list[str]]


class CompositeRule(NamedTuple):
    """What distinguishes one composite from another."""

    reactive: bool
    #: the child status that goes on to the next child, the one that ends the node, the result
    #: after the last child
    go_on: Status
    stop: Status
    done: Status
    #: RUNNING after a child that was IDLE gave `go_on` (the tree yields between children)
    asynch: bool = False
    #: on `stop`, halt the children from the stopped one on and resume there (SequenceWithMemory)
    keep_position: bool = False


def _reset_one(c: str, kind: str | None, ind: str) -> list[str]:
    if kind is None or kind not in INSTANT:
        return [f"{ind}if {c}.status is RUNNING:", f"{ind}    {c}.halt_node()", f"{ind}{c}.status = IDLE"]
    return [f"{ind}{c}.status = IDLE"]  # an instant child never runs


def _reset(kinds: tuple[str, ...] | None, ind: str, skip: int | None = None) -> list[str]:
    if kinds is None:
        if skip is None:
            return [f"{ind}node.reset_children()"]
        return [f"{ind}for j, o in enumerate(children):", f"{ind}    if j != i:",
                *_reset_one("o", None, ind + "        ")]
    out: list[str] = []
    for j, k in enumerate(kinds):
        if j != skip:
            out += _reset_one(f"c{j}", k, ind)
    return out


def _idle_child(ind: str) -> list[str]:
    # BT.CPP throws; the node's error policy makes it the node's FAILURE (or stops a strict run)
    return [f"{ind}s = node._tick_error(node._idle_child())", f"{ind}break"]


def _tick_child(c: str, i: int, kind: str | None, ind: str, store: bool, leaf: Leaf | None) -> list[str]:
    """Tick a child into `cs`: through its `execute_tick` (loop form), or as `leaf` compiles it."""
    if kind is None or leaf is None:
        return [f"{ind}cs = {c}.execute_tick()"]
    return leaf(i, kind, ind, store)


def composite_source(rule: CompositeRule, kinds: tuple[str, ...] | None, leaf: Leaf | None = None,
                     bound: bool = False, child: Child | None = None, observed: bool = False) -> list[str]:
    """The body (indented 4) of a function that leaves the node's status in `s` (in `cs` for the
    one-child form, `one_child`). `bound` (loop
    form only): `children` and their bound `ticks` are the function's free variables; `child`
    (with `bound`): how each child is ticked, instead of `ticks[i]()`. `observed`: every status is
    stored as it changes (no store is left out because nothing could see it: a status sink sees
    every one; see `observed_stores`)."""
    if kinds is not None and leaf is not None and one_child(rule, kinds, observed):
        return _one_child(kinds[0], leaf)
    return (_reactive if rule.reactive else _memory)(rule, kinds, leaf, bound, child, observed)


def one_child(rule: CompositeRule, kinds: tuple[str, ...], observed: bool = False) -> bool:
    """Whether the unrolled form over `kinds` is `_one_child`'s, which leaves the status in `cs`
    (not `s`): one child, not synchronous."""
    return len(kinds) == 1 and not synchronous(rule, kinds, observed)


def synchronous(rule: CompositeRule, kinds: tuple[str, ...], observed: bool = False) -> bool:
    """Whether the unrolled form over `kinds` is the synchronous one: children that all answer at
    once (never RUNNING), in a node that keeps no position and yields nowhere, need neither memory
    nor resets (every child is IDLE again when the node returns), and, unless the tree is watched,
    not even their statuses stored."""
    if observed or not all(k in INSTANT for k in kinds):
        return False
    return rule.reactive or not (rule.asynch or rule.keep_position)


def _one_child(kind: str, leaf: Leaf) -> list[str]:
    """A node with one child, whatever its rule: with one child `go_on` ends it as `done` and `stop`
    as `stop` (Sequence: SUCCESS and FAILURE; Fallback: FAILURE and SUCCESS), there is no position to
    keep and nothing to yield after, so the node ends as its child ends, the child reset once it
    completed or was skipped; its status is left in `cs`. Straight-line code, no loop: a chain of
    single-child nodes nests its children's code without a block per level (Python allows 20 nested
    blocks in a function)."""
    return ["    node.status = RUNNING",
            *leaf(0, kind, "    ", True),
            "    if cs is not RUNNING:",
            "        if cs is SUCCESS or cs is FAILURE or cs is SKIPPED:",
            *_reset_one("c0", kind, "            "),
            "        else:",
            "            cs = node._tick_error(node._idle_child())"]


_STORE = re.compile(r"^(\s*)(\w+)\.status = (\w+)$")
#: the first line of a reset that halts a running child (`_reset_one`)
_HALT = re.compile(r"^(\s*)if (\w+)\.status is RUNNING:$")


def observed_stores(lines: list[str], snapshot: bool = False) -> list[str]:
    """Generated lines with each status store (`x.status = v`, a line of its own) done as
    `Node.set_status` does it for a watched tree: a reset to IDLE keeps the status it ends in
    `x._prev`, and each change is told to the tree's status sink (the function has `sink`, the tree's
    `TreeContext.sink`, among its free variables). `snapshot`: the tree's sink is
    `nodes.base.SNAPSHOT_SINK`, which is never called: only `_prev` is kept, inline.

    (A status stored from a variable is never IDLE: a node's tick that gives IDLE is an error, its
    FAILURE, before anything stores it.)"""
    out: list[str] = []
    i, n = 0, len(lines)
    while i < n:
        line = lines[i]
        i += 1
        h = _HALT.match(line) if snapshot else None
        if h is not None and lines[i:i + 2] == [f"{h[1]}    {h[2]}.halt_node()", f"{h[1]}{h[2]}.status = IDLE"]:
            # the reset of a child that may be running (`_reset_one`), with one read of its status
            ind, x = h[1], h[2]
            out += [f"{ind}_o = {x}.status", f"{ind}if _o is not IDLE:", f"{ind}    if _o is RUNNING:",
                    f"{ind}        {x}.halt_node()", f"{ind}        _o = {x}.status",
                    f"{ind}        if _o is not IDLE:", f"{ind}            {x}._prev = _o",
                    f"{ind}            {x}.status = IDLE", f"{ind}    else:", f"{ind}        {x}._prev = _o",
                    f"{ind}        {x}.status = IDLE"]
            i += 2
            continue
        m = _STORE.match(line)
        if m is None:
            assert ".status = " not in line, line  # every store is a line of its own
            out.append(line)
            continue
        ind, target, value = m.groups()
        if value == "IDLE":  # (`_prev` before the store: a snapshot read between them sees a consistent pair)
            out += [f"{ind}_o = {target}.status", f"{ind}if _o is not IDLE:",
                    f"{ind}    {target}._prev = _o", f"{ind}    {target}.status = IDLE",
                    *([] if snapshot else [f"{ind}    sink({target}, _o, IDLE)"])]
        elif snapshot:
            out.append(line)
        else:
            out += [f"{ind}_o = {target}.status", f"{ind}{target}.status = {value}",
                    f"{ind}if _o is not {value}:", f"{ind}    sink({target}, _o, {value})"]
    return out


def _bound_child(child: Child | None, index: str, ind: str, tick: str) -> list[str]:
    if child is None:
        return [f"{ind}cs = {tick}()"]
    return child(index, ind)


def _memory(rule: CompositeRule, kinds: tuple[str, ...] | None, leaf: Leaf | None, bound: bool,
            child: Child | None = None, observed: bool = False) -> list[str]:
    """Resume at the running child; `go_on` moves on; `stop` resets all (or, keeping the position,
    the children from there) and is returned; SKIPPED moves on; after the last child reset all
    and return `done` (SKIPPED if every child was skipped)."""
    go_on, stop, done = rule.go_on.name, rule.stop.name, rule.done.name
    loop = kinds is None
    n = "n" if kinds is None else str(len(kinds))
    # unrolled, children that all answer at once need no memory (`synchronous`); a single child
    # has a form of its own (`_one_child`)
    sync = not loop and synchronous(rule, kinds or (), observed)
    can_skip = loop or any(k in GUARDED for k in kinds or ())
    if loop:
        L = ([] if bound else ["    children = node.children"]) + ["    n = len(children)"]
    else:
        L = []
    if sync:
        L += (["    node.status = RUNNING", "    skipped = 0"] if can_skip else []) + ["    while True:"]
    else:
        L += ["    st = node.status",
              "    if st is IDLE or st is SKIPPED:",
              "        node.skipped = 0",
              "    node.status = RUNNING",
              "    idx = node.idx",
              "    while idx < n:" if loop else "    while True:"]
    skip_count = "skipped += 1" if sync else "node.skipped += 1"
    for i, k in enumerate(kinds if kinds is not None else (None,)):
        if loop:
            ind = "        "
            c, here, last = "c", "idx", None
            if not bound or rule.asynch or child is not None:
                L.append(f"{ind}c = children[idx]")
        elif sync:
            ind, c, here, last = "        ", f"c{i}", str(i), i == len(kinds or ()) - 1
        else:
            ind, c, here, last = "            ", f"c{i}", str(i), i == len(kinds or ()) - 1
            L.append(f"        if idx <= {i}:")
        ticks_running = k is None or k not in INSTANT
        if rule.asynch and not last and ticks_running:
            L.append(f"{ind}prev = {c}.status")
        L += _bound_child(child, "idx", ind, "ticks[idx]") if bound else _tick_child(c, i, k, ind, not sync, leaf)
        L.append(f"{ind}if cs is {go_on}:")
        if loop:
            L.append(f"{ind}    idx += 1")
        if rule.asynch and not last:
            # a child that was IDLE (an instant child always was) completed: yield
            cond = ("prev is IDLE and idx < n" if loop else "prev is IDLE") if ticks_running else None
            extra = "    " if cond else ""
            if cond:
                L.append(f"{ind}    if {cond}:")
            L += [f"{ind}    {extra}node.idx = {'idx' if loop else i + 1}",
                  f"{ind}    {extra}s = RUNNING",
                  f"{ind}    {extra}break"]
        elif not loop:
            L.append(f"{ind}    pass")
        L.append(f"{ind}elif cs is {stop}:")
        if rule.keep_position:
            L += [f"{ind}    node.idx = {here}"]
            L += ([f"{ind}    node.halt_children(idx)"] if loop else
                  [line for j, kj in enumerate(kinds or ()) if j >= i for line in _reset_one(f"c{j}", kj, ind + "    ")])
        elif not sync:
            L += _reset(kinds, ind + "    ")
            L.append(f"{ind}    node.idx = 0")
        L += [f"{ind}    s = {stop}", f"{ind}    break"]
        if ticks_running:
            L.append(f"{ind}elif cs is RUNNING:")
            L.append(f"{ind}    node.idx = {here}")
            L += [f"{ind}    s = RUNNING", f"{ind}    break", f"{ind}elif cs is SKIPPED:"]
            if loop:
                L.append(f"{ind}    idx += 1")
            L += [f"{ind}    {skip_count}", f"{ind}else:", *_idle_child(ind + "    ")]
        elif k is not None and k in GUARDED:
            L += [f"{ind}elif cs is SKIPPED:", f"{ind}    {skip_count}"]
    if loop:
        L.append("    else:")
    if not sync:
        L += [f"        all_skipped = node.skipped == {n}"]
    if not sync:
        L += _reset(kinds, "        ")
    if sync:
        L += [f"        s = SKIPPED if skipped == {n} else {done}" if can_skip else f"        s = {done}"]
    else:
        L += ["        node.idx = 0",
              "        node.skipped = 0",
              f"        s = SKIPPED if all_skipped else {done}"]
    return L + ([] if loop else ["        break"])


def _reactive(rule: CompositeRule, kinds: tuple[str, ...] | None, leaf: Leaf | None, bound: bool,
              child: Child | None = None, observed: bool = False) -> list[str]:
    """Every child from the first on every tick: `go_on` goes on; RUNNING halts every other child
    and is returned; `stop` resets all and is returned; SKIPPED resets that child and goes on;
    after the last child reset all and return `done` (SKIPPED if every child was skipped)."""
    go_on, stop, done = rule.go_on.name, rule.stop.name, rule.done.name
    loop = kinds is None
    # unrolled, children that all answer at once need no resets: nothing can see their statuses
    sync = not loop and synchronous(rule, kinds or (), observed)
    can_skip = loop or any(k in GUARDED for k in kinds or ())
    ind = "        "
    if bound and child is not None:
        L = ["    node.status = RUNNING", "    all_skipped = True", "    for i, c in enumerate(children):"]
    elif bound:
        L = ["    node.status = RUNNING", "    all_skipped = True", "    for i, t in enumerate(ticks):"]
    elif loop:
        L = ["    node.status = RUNNING", "    all_skipped = True", "    children = node.children",
             "    for i, c in enumerate(children):"]
    elif sync:
        L = (["    node.status = RUNNING", "    all_skipped = True"] if can_skip else []) + ["    while True:"]
    else:
        L = ["    node.status = RUNNING", "    all_skipped = True", "    while True:"]
    for i, k in enumerate(kinds if kinds is not None else (None,)):
        c = "c" if loop else f"c{i}"
        L += _bound_child(child, "i", ind, "t") if bound else _tick_child(c, i, k, ind, not sync, leaf)
        if sync:
            L += [f"{ind}if cs is {stop}:", f"{ind}    s = {stop}", f"{ind}    break"]
            if can_skip:
                L += [f"{ind}if cs is not SKIPPED:", f"{ind}    all_skipped = False"]
            continue
        L += [f"{ind}if cs is {go_on}:", f"{ind}    all_skipped = False", f"{ind}elif cs is {stop}:"]
        L += _reset(kinds, ind + "    ")
        L += [f"{ind}    s = {stop}", f"{ind}    break"]
        if k is None or k not in INSTANT:
            L.append(f"{ind}elif cs is RUNNING:")
            L += _reset(kinds, ind + "    ", skip=i)
            L += [f"{ind}    s = RUNNING", f"{ind}    break", f"{ind}elif cs is SKIPPED:",
                  *([f"{ind}    c = children[i]"] if bound and child is None else []),
                  *_reset_one(c, None, ind + "    "), f"{ind}else:", *_idle_child(ind + "    ")]
        elif k is not None and k in GUARDED:
            L += [f"{ind}elif cs is SKIPPED:", f"{ind}    {c}.status = IDLE"]
    if loop:
        L.append("    else:")
    if sync:
        L += [f"{ind}s = SKIPPED if all_skipped else {done}" if can_skip else f"{ind}s = {done}", f"{ind}break"]
    else:
        L += _reset(kinds, ind)
        L += [f"{ind}s = SKIPPED if all_skipped else {done}"] + ([] if loop else [f"{ind}break"])
    return L


#: the file names of every generated source registered with `linecache` (`compiled`), in order
SOURCES: dict[str, str] = {}


def compiled(code: str, name: str, env: dict[str, Any]) -> dict[str, Any]:
    """Run generated `code` (the definitions it makes, returned) as the file `<name>`, registered with
    `linecache` so that a traceback through it shows its lines, and `SOURCES` lists it (`btrun show
    --compiled`). `name` says what the code is, and is unique per code (a later code of the same name
    gets a number)."""
    filename = f"<{name}>"
    n = 1
    while SOURCES.get(filename, code) != code:
        n += 1
        filename = f"<{name} #{n}>"
    SOURCES[filename] = code
    # (no modification time: linecache.checkcache keeps the entry, as it keeps its own for <stdin>)
    linecache.cache[filename] = (len(code), None, code.splitlines(True), filename)
    ns: dict[str, Any] = {}
    exec(_code_object(code, filename), env, ns)  # noqa: S102 - generated from a rule of ours
    return ns


# -- the on-disk cache of compiled code ------------------------------------------------------------
# Compiling a whole tree's generated function (the AUV mission: about 3,000 lines) costs more than
# making its source, and a tree is specialised before its first tick: a run of one tick would pay it
# every time. So a large code object is kept in the user's cache folder, under a key made of its
# source, its file name and the Python that compiled it. A file is used only if it is ours (its
# header; this user's file, writable by nobody else), for this key (the key is in it) and whole (a
# digest of its content); anything else -- a corrupt, truncated, foreign or old file, a folder we
# cannot write -- is ignored and the code is compiled. Files are written whole, then renamed (a
# reader never sees half a file). A large generated source is kept the same way (`.src`:
# `keep_source`, `cached_source`), under the key of what it is made from
# (`engine.fastpath._source_key`): generating the AUV mission's takes 10-15 ms of each start.

#: sources smaller than this compile in a few milliseconds at most: not worth a file
CODE_CACHE_MIN = 32768
#: the folder keeps the files written last, at most this many (random trees in a test run, say,
#: would otherwise fill it: each new shape is a new file)
CODE_CACHE_MAX_FILES = 64
#: a cache file larger than this is not read
CODE_CACHE_MAX_BYTES = 16 << 20
_MAGIC = b"bt_interp compiled 1\n"

from ..core.cachedir import code_cache_dir, digest as _digest, read_own, write_whole  # noqa: E402


def _code_object(code: str, filename: str) -> Any:
    """`compile(code, filename, "exec")`, through the on-disk cache for a large code."""
    folder = code_cache_dir() if len(code) >= CODE_CACHE_MIN else None
    if folder is None:
        return compile(code, filename, "exec")
    import marshal
    import sys
    from importlib.util import MAGIC_NUMBER
    key = _digest(b"\0".join([MAGIC_NUMBER, sys.version.encode(), filename.encode("utf-8", "surrogatepass"),
                              code.encode("utf-8", "surrogatepass")]))
    body = _cache_read(folder, key, ".bin")
    if body is not None:
        try:
            obj = marshal.loads(body)
        except Exception:  # noqa: BLE001 - a damaged file is ignored
            obj = None
        if type(obj) is type(_code_object.__code__) and obj.co_filename == filename:
            return obj
    obj = compile(code, filename, "exec")
    _cache_write(folder, key, ".bin", marshal.dumps(obj))
    return obj


def cached_source(key: bytes) -> str | None:
    """The generated source kept under `key` (`keep_source`), or None: the fast path's code for a
    tree shape, so that a run of a tree met before does not generate it again (`fastpath._make`
    makes the key of everything the source is made from)."""
    folder = code_cache_dir()
    body = _cache_read(folder, key, ".src") if folder is not None else None
    if body is None:
        return None
    try:
        return body.decode("utf-8", "surrogatepass")
    except UnicodeDecodeError:
        return None


def keep_source(key: bytes, code: str) -> None:
    """Keep a large generated source under `key` for `cached_source` (a small one is made again)."""
    folder = code_cache_dir() if len(code) >= CODE_CACHE_MIN else None
    if folder is not None:
        _cache_write(folder, key, ".src", code.encode("utf-8", "surrogatepass"))


def _cache_read(folder: str, key: bytes, suffix: str) -> bytes | None:
    """The body of the cache file of `key`: a file of ours (`cachedir.read_own`) with our header
    and this key, and whole (its digest); None for anything else."""
    import os
    data = read_own(os.path.join(folder, key.hex() + suffix), CODE_CACHE_MAX_BYTES)
    head = _MAGIC + key
    if data is None or not data.startswith(head):
        return None
    body = data[len(head) + 32:]
    return body if data[len(head):len(head) + 32] == _digest(body) else None


def _cache_write(folder: str, key: bytes, suffix: str, body: bytes) -> None:
    """Write the cache file of `key` whole (`cachedir.write_whole`), then keep the newest files."""
    import os
    if write_whole(os.path.join(folder, key.hex() + suffix), _MAGIC + key + _digest(body) + body):
        try:
            _prune(folder, suffix)
        except OSError:
            pass


def _prune(folder: str, suffix: str = ".bin") -> None:
    """Keep the `CODE_CACHE_MAX_FILES` files of a kind (`suffix`) written last (only ours: hex names)."""
    import os
    with os.scandir(folder) as entries:
        files = [(e.stat().st_mtime, e.path) for e in entries
                 if e.name.endswith(suffix) and len(e.name) == 64 + len(suffix) and e.is_file(follow_symlinks=False)]
    if len(files) <= CODE_CACHE_MAX_FILES:
        return
    files.sort()
    for _, path in files[:len(files) - CODE_CACHE_MAX_FILES]:
        try:
            os.unlink(path)
        except OSError:
            pass


__all__ = ["CompositeRule", "composite_source", "one_child", "compiled", "cached_source", "keep_source", "SOURCES", "observed_stores", "INSTANT",
           "GUARDED"]
