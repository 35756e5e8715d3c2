"""The one place `btrun verify` touches the tick engine's internals (keep it small: the engine may change).

What the explorer needs from a built `Tree`:

* the nodes, each with its children, kind, ID, name and registry entry;
* a snapshot of the state a node carries between ticks (its stored status, the status it last
  reported, the per-instance `STATE` a class declares: memory indices, counters, timers' flags),
  and a way to put a snapshot back;
* a snapshot of the tree's blackboards (every entry, every write counter), and putting it back;
* a way to stand in for a node's tick (`execute_tick`) and for a leaf's rule (`_tick`/`_halt`) with
  the explorer's own function, for one instance;
* the real tick of a node (its class's `execute_tick`), and a tree tick without the fast path
  (the generated ticks inline children's ticks, which the explorer must see one by one).
"""

from __future__ import annotations

from collections import deque
from typing import Any, Callable, Iterable

from ..engine.blackboard import Blackboard
from ..nodes.base import Node
from ..core.status import FAILURE, IDLE, SUCCESS, Status
from ..engine.tree import Tree

Snapshot = tuple[Any, ...]


def freeze(v: Any) -> Any:
    """A hashable, comparable stand-in for a state value (lists and sets of plain values)."""
    if v is None or isinstance(v, (bool, int, float, str, Status)):
        return v
    if isinstance(v, (list, tuple)):
        return ("__seq__", tuple(freeze(x) for x in v))
    if isinstance(v, (set, frozenset)):
        return ("__set__", tuple(sorted((freeze(x) for x in v), key=repr)))
    if isinstance(v, dict):
        return ("__map__", tuple(sorted(((str(k), freeze(x)) for k, x in v.items()))))
    if isinstance(v, deque):
        return ("__deque__", tuple(freeze(x) for x in v))
    try:
        hash(v)
    except TypeError:
        raise TypeError(f"cannot snapshot a {type(v).__name__} value for exploration") from None
    return v


def thaw(v: Any) -> Any:
    if isinstance(v, tuple) and v and v[0] == "__seq__":
        return [thaw(x) for x in v[1]]
    if isinstance(v, tuple) and v and v[0] == "__set__":
        return {thaw(x) for x in v[1]}
    if isinstance(v, tuple) and v and v[0] == "__map__":
        return {k: thaw(x) for k, x in v[1]}
    if isinstance(v, tuple) and v and v[0] == "__deque__":
        return deque(thaw(x) for x in v[1])
    return v


class NodeState:
    """Snapshot and restore of one node's between-ticks state.

    The status a node last *reported* (`_last`) is left out: it only decides when a change is
    reported to listeners (none are attached while exploring), never what a tick does."""

    __slots__ = ("node", "attrs")

    def __init__(self, node: Node, skip: Iterable[str] = (), extra: Iterable[str] = ()) -> None:
        self.node = node
        skip = set(skip)
        self.attrs = tuple(a for a, _ in type(node).STATE if a not in skip) + tuple(extra)

    def get(self) -> Snapshot:
        n = self.node
        d = n.__dict__
        return (n.status,) + tuple(freeze(d.get(a)) for a in self.attrs)

    def put(self, snap: Snapshot) -> None:
        n = self.node
        n.status = snap[0]
        for a, v in zip(self.attrs, snap[1:]):
            setattr(n, a, thaw(v))


_PLAIN = (bool, int, float, str, Status)


def make_snapshot(states: "list[NodeState]") -> tuple[Callable[[], Snapshot], Callable[[Snapshot], None]]:
    """A generated (get, put) pair for a group of nodes: one flat tuple, read and written attribute
    by attribute (snapshots are taken millions of times)."""
    env: dict[str, Any] = {"F": freeze, "T": thaw}
    gets: list[str] = []
    puts: list[str] = []
    k = 0
    for i, st in enumerate(states):
        env[f"n{i}"] = st.node
        for a in ("status",) + st.attrs:
            if not a.isidentifier():
                raise ValueError(f"state attribute {a!r}")
            v = st.node.__dict__.get(a, getattr(st.node, a, None))
            plain = a == "status" or isinstance(v, _PLAIN)
            gets.append(f"n{i}.{a}" if plain else f"F(n{i}.{a})")
            puts.append(f"    n{i}.{a} = v[{k}]" if plain else f"    n{i}.{a} = T(v[{k}])")
            k += 1
    src = "def get():\n    return (" + "".join(g + ", " for g in gets) + ")\n"
    src += "def put(v):\n" + ("\n".join(puts) if puts else "    pass") + "\n"
    exec(src, env)  # noqa: S102 - generated from the nodes' own STATE declarations
    return env["get"], env["put"]


def disable_fastpath(tree: Tree) -> None:
    """The explorer ticks nodes one by one: never install the generated ticks."""
    tree._specialise_pending = False


def real_tick(node: Node) -> Status:
    """The node's own `execute_tick` (its class's), bypassing a stand-in on the instance."""
    return type(node).execute_tick(node)


def stand_in_tick(node: Node, fn: Callable[[], Status]) -> None:
    node.execute_tick = fn  # type: ignore[method-assign]


def stand_in_leaf(node: Node, tick: Callable[[], Status], halt: Callable[[], None]) -> None:
    """Replace a leaf's rule (its `_tick` and `_halt`); `execute_tick` stays the engine's."""
    node._tick = tick  # type: ignore[method-assign]
    node._halt = halt  # type: ignore[method-assign]
    node._contained = False


def blackboards(tree: Tree) -> list[Blackboard]:
    seen: dict[int, Blackboard] = {}
    for n in tree.nodes:
        bb = n.blackboard
        while bb is not None and id(bb) not in seen:
            seen[id(bb)] = bb
            bb = bb.parent
    bb = tree.blackboard
    seen.setdefault(id(bb), bb)
    return list(seen.values())


class BlackboardState:
    """Snapshot and restore of every blackboard of a tree (entries and write counters)."""

    def __init__(self, tree: Tree, *, counters: bool = False) -> None:
        #: the write counters (`_seq`) are state only for a tree whose nodes read them
        #: (WasEntryUpdated, SkipUnlessUpdated, WaitValueUpdate); they grow without bound otherwise
        self.counters = counters
        self.bbs = blackboards(tree)
        self.root = tree.blackboard.root
        self.root_index = next(i for i, bb in enumerate(self.bbs) if bb is self.root)
        self.version = self.root.version
        self._ver = -1
        self._snap: Snapshot = ()

    def get(self) -> Snapshot:
        if self.version[0] == self._ver:
            return self._snap
        snap = tuple((tuple(sorted((k, freeze(v)) for k, v in bb._data.items())),
                      tuple(sorted(bb._seq.items())) if self.counters else ()) for bb in self.bbs)
        self._snap, self._ver = snap, self.version[0]
        return snap

    def put(self, snap: Snapshot) -> None:
        if self.version[0] == self._ver and (snap is self._snap or snap == self._snap):
            return
        self._put(snap)
        self._snap, self._ver = snap, self.version[0]

    def _put(self, snap: Snapshot) -> None:
        changed = False
        for bb, (data, seq) in zip(self.bbs, snap):
            d = bb._data
            if len(d) != len(data) or any(k not in d for k, _ in data):
                changed = True
            d.clear()
            d.update((k, thaw(v)) for k, v in data)
            if self.counters:
                bb._seq.clear()
                bb._seq.update(seq)
        if self.bbs:
            first = self.bbs[0]
            first.version[0] += 1
            if changed:
                first.shape[0] += 1

    def entries(self) -> dict[str, Any]:
        """The root blackboard's entries (what blackboard predicates and the latch read)."""
        return dict(self.root._data)


def root_blackboard(tree: Tree) -> Blackboard:
    return tree.blackboard.root


def finish_tick(tree: Tree, status: Status) -> None:
    """What `Tree.tick` does after the root's tick (a completed root is reset to IDLE)."""
    if status is SUCCESS or status is FAILURE:
        tree.root.status = IDLE
    tree.status = status


def begin_tick(tree: Tree) -> None:
    tree.ctx.tick_count += 1


def set_clock(tree: Tree, clock: Any) -> None:
    tree.ctx.clock = clock


__all__ = ["NodeState", "BlackboardState", "freeze", "thaw", "disable_fastpath", "real_tick", "stand_in_tick",
           "stand_in_leaf", "blackboards", "root_blackboard", "finish_tick", "begin_tick", "set_clock"]
