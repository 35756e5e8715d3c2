"""The model `btrun verify` explores: the real tree, with its plugin leaves answering by choice.

Every node of the tree is built by the interpreter (`bt_interp.load`); only the leaves whose code
talks to the world are replaced, per instance, by *oracle* leaves:

* a plugin condition answers SUCCESS or FAILURE, freely; one with a latch contract (`latch="@key"`,
  `Registry.contract`) reads the latch back: FAILURE once that entry is true, SUCCESS before;
* a plugin action answers any status of its `outcomes` contract, else SUCCESS, FAILURE or RUNNING
  (a synchronous function never RUNNING); one with a latch contract sets its entry True when ticked;
* the tree's clock answers "the timer fired" or "not yet" each time a node reads it (Timeout, Delay,
  Sleep), so every timer may fire or not at each tick.

Controls, decorators, scripts, pre/post-conditions, SubTree remapping and halts are the
interpreter's own code.  What a node is to the default properties is read from the registry's
metadata (`safety=True`, the latch and goal contracts) and the tree's shape: a safety check's
*response* is what its nearest Fallback runs after the branch holding it; the response holding a
latch action is the *abort branch*; every other plugin action is a *mission action*.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

from ..nodes.base import Node
from ..engine.registry import Registry
from ..core.status import FAILURE, IDLE, RUNNING, SUCCESS, Status
from ..engine.tree import Tree
from . import adapter

FALLBACKS = ("Fallback", "ReactiveFallback", "AsyncFallback")
_STATUS = {"SUCCESS": SUCCESS, "FAILURE": FAILURE, "RUNNING": RUNNING}


class Choices:
    """The explorer's choice points: a stack of frames, one per path being enumerated.

    A frame replays a prefix of choice indices and extends it with 0s, counting the options at
    each point; `label` collects the path's events, `trace` the values chosen (for replay)."""

    def __init__(self) -> None:
        self.stack: list[Frame] = []

    def choose(self, n: int) -> int:
        f = self.stack[-1]
        i = f.pos
        f.pos = i + 1
        if i < len(f.prefix):
            c = f.prefix[i]
        else:
            f.prefix.append(0)
            c = 0
        f.counts.append(n)
        return c


class Frame:
    __slots__ = ("prefix", "pos", "counts", "label", "trace")

    def __init__(self, prefix: list[int]) -> None:
        self.prefix = prefix
        self.pos = 0
        self.counts: list[int] = []
        self.label: list[Any] = []
        self.trace: list[Any] = []


def add_events(label: list[Any], events: Any) -> None:
    """Append events, merging a run of mission-action events into one (the properties see only
    whether a mission action ran at a point, in the explorer's projected labels)."""
    for e in events:
        if e[0] == "M" and e[1] is None and label and label[-1] == e:
            continue
        label.append(e)


class ChoiceClock:
    """A clock whose every reading is a choice: long ago or far ahead (a timer may fire or not)."""

    LATE = 1.0e12

    def __init__(self, model: "Model") -> None:
        self.model = model

    def now(self) -> float:
        m = self.model
        r = m.replay
        if r is not None:
            v = r.take(("clock",))
            return self.LATE if v else 0.0
        c = m.choices
        late = c.choose(2) == 1
        f = c.stack[-1]
        f.trace.append(("clock", late))
        m.abstracted.add("timers")
        return self.LATE if late else 0.0

    def sleep(self, seconds: float) -> None:  # pragma: no cover - the explorer never sleeps
        pass


class Replay:
    """Values chosen on a path, given back in order (a counterexample re-run on a fresh tree)."""

    def __init__(self, values: list[Any]) -> None:
        self.values = list(values)
        self.i = 0

    def take(self, what: tuple[Any, ...]) -> Any:
        """The next recorded choice, which must be one of `what` (its last item for a clock, the whole
        record for a leaf)."""
        if self.i >= len(self.values):
            raise ReplayMismatch(f"the re-run asked for {what} after the {self.i} recorded choices")
        v = self.values[self.i]
        self.i += 1
        if v[:len(what)] != what:
            raise ReplayMismatch(f"the re-run asked for {what}, the explorer had chosen {v}")
        return v if v[0] == "leaf" else v[-1]


class ReplayMismatch(Exception):
    """The real tree, re-run with the explorer's choices, did not take the explorer's path (a bug)."""


@dataclass
class LeafInfo:
    node: Node
    uid: int
    name: str
    node_id: str
    kind: str                      # "Condition" | "Action"
    options: tuple[Status, ...]
    safety: bool = False
    latch: str = ""
    goal: bool = False
    mission: bool = False
    in_abort: bool = False
    regions: tuple[int, ...] = ()  # the response regions this leaf is the root of
    watched: bool = False          # a user property names it
    stuck_false: bool = False      # assume: stays false once false
    latch_mode: str = ""           # "may": latches on some ticks only (an action), free until latched (a condition)
    latched: tuple[Status, ...] = ()  # what a "may" latch action returns once latched


@dataclass
class Region:
    """A safety check's response: the children of its Fallback after the branch holding it."""

    index: int
    fallback: Node
    roots: list[Node]
    checks: list[int] = field(default_factory=list)  # uids of the checks it responds to
    abort: bool = False


class Model:
    """A built tree prepared for exploration (oracle leaves, choice clock, interceptable nodes)."""

    def __init__(self, tree: Tree, registry: Registry, *, watched: set[str] | None = None,
                 stuck_false: set[str] | None = None) -> None:
        self.tree = tree
        self.registry = registry
        self.choices = Choices()
        self.replay: Replay | None = None
        self.project = True
        self.abstracted: set[str] = set()
        self.ticked: set[int] = set()
        self.watched = watched or set()
        adapter.disable_fastpath(tree)
        adapter.set_clock(tree, ChoiceClock(self))
        self.nodes = list(tree.nodes)
        self.index = {id(n): i for i, n in enumerate(self.nodes)}
        self.parent: dict[int, Node] = {}
        for n in self.nodes:
            for c in n.children:
                self.parent[id(c)] = n
        self.leaves: dict[int, LeafInfo] = {}
        self.other_leaves: list[Node] = []   # built-in leaves that run their own code
        for n in self.nodes:
            if n.children:
                continue
            nt = registry.get(n.node_id)
            if nt is None or nt.builtin or nt.kind not in ("Action", "Condition"):
                self.other_leaves.append(n)
                continue
            self.leaves[n.uid] = self._oracle(n, nt, stuck_false or set())
        self.safety = [li for li in self.leaves.values() if li.safety]
        self.regions: list[Region] = []
        self._find_regions()
        region_leaves: set[int] = set()
        for r in self.regions:
            for root in r.roots:
                for x in root.iter_nodes():
                    region_leaves.add(id(x))
                    li = self.leaves.get(x.uid) if not x.children else None
                    if li is not None and r.abort:
                        li.in_abort = True
        for li in self.leaves.values():
            li.mission = (li.kind == "Action" and not li.latch and not li.goal and id(li.node) not in region_leaves)
        self.latch_keys = sorted({li.latch for li in self.leaves.values() if li.kind == "Action" and li.latch})
        self.region_of_root: dict[int, list[int]] = {}
        for r in self.regions:
            for root in r.roots:
                self.region_of_root.setdefault(id(root), []).append(r.index)
        for li in self.leaves.values():
            li.regions = tuple(self.region_of_root.get(id(li.node), ()))
        self.bb = adapter.BlackboardState(tree, counters=any(
            n.node_id in ("WasEntryUpdated", "SkipUnlessUpdated", "WaitValueUpdate") for n in self.nodes))
        self.states: list[adapter.NodeState] = []
        for n in self.nodes:
            li = self.leaves.get(n.uid) if not n.children else None
            if li is not None:
                self.states.append(adapter.NodeState(n, skip=("call", "gen"),
                                                     extra=("_stuck",) if li.stuck_false else ()))
            else:
                self.states.append(adapter.NodeState(n))
        # each node's subtree, as indices into self.nodes/self.states, and its generated snapshot
        self.subtree: dict[int, tuple[int, ...]] = {}
        self._snappers: dict[tuple[int, ...], tuple[Any, Any]] = {}
        for n in self.nodes:
            idxs = tuple(self.index[id(x)] for x in n.iter_nodes())
            self.subtree[id(n)] = idxs
            self._snappers[idxs] = adapter.make_snapshot([self.states[i] for i in idxs])

    # -- classification -------------------------------------------------------------
    def _find_regions(self) -> None:
        by_key: dict[tuple[int, int], Region] = {}
        for li in self.safety:
            child: Node = li.node
            up = self.parent.get(id(child))
            while up is not None:
                if up.node_id in FALLBACKS or type(up).__name__ in FALLBACKS:
                    kids = list(up.children)
                    i = next(k for k, c in enumerate(kids) if c is child)
                    if i < len(kids) - 1:
                        key = (id(up), i)
                        r = by_key.get(key)
                        if r is None:
                            r = by_key[key] = Region(len(self.regions), up, kids[i + 1:])
                            self.regions.append(r)
                        r.checks.append(li.uid)
                        break
                child, up = up, self.parent.get(id(up))
        for r in self.regions:
            for root in r.roots:
                for x in root.iter_nodes():
                    found = self.leaves.get(x.uid) if not x.children else None
                    if found is not None and found.kind == "Action" and found.latch:
                        r.abort = True

    def response_of(self, uid: int) -> list[int]:
        return [r.index for r in self.regions if uid in r.checks]

    # -- oracle leaves ----------------------------------------------------------------------
    def _oracle(self, n: Node, nt: Any, stuck: set[str]) -> LeafInfo:
        if nt.kind == "Condition":
            options: tuple[Status, ...] = (SUCCESS, FAILURE)
        elif nt.outcomes:
            options = tuple(_STATUS[o] for o in nt.outcomes)
        elif nt.fn is not None and not nt.is_generator:
            options = (SUCCESS, FAILURE)
        else:
            options = (SUCCESS, FAILURE, RUNNING)
        li = LeafInfo(n, n.uid, n.name, n.node_id, nt.kind, options, safety=bool(nt.safety),
                      latch=nt.latch, goal=bool(nt.abort_goal), watched=n.name in self.watched or
                      n.node_id in self.watched, stuck_false=n.name in stuck or n.node_id in stuck,
                      latch_mode=nt.latch_mode if nt.latch else "",
                      latched=tuple(_STATUS[o] for o in nt.latched_outcomes) or options)
        if li.stuck_false:
            n._stuck = False  # type: ignore[attr-defined]
        adapter.stand_in_leaf(n, self._leaf_tick(li), _no_halt)
        return li

    def _leaf_tick(self, li: LeafInfo) -> Callable[[], Status]:
        model = self
        node = li.node
        options = li.options
        latch_read = li.kind == "Condition" and li.latch
        latch_set = li.kind == "Action" and li.latch
        bb = node.blackboard
        uid = li.uid

        may = li.latch_mode == "may"
        latched_opts = li.latched

        def tick() -> Status:
            opts = options
            latch_now = bool(latch_set and not may)
            is_latched = bool(li.latch) and bb.get(li.latch, False) is True
            if latch_read:
                if is_latched:
                    opts = (FAILURE,)
                elif not may:
                    opts = (SUCCESS,)
            elif li.stuck_false and node._stuck:  # type: ignore[attr-defined]
                opts = (FAILURE,)
            elif latch_set and may and is_latched:
                opts = latched_opts
            choices: list[tuple[Status, bool]] = [(o, latch_now) for o in opts]
            if latch_set and may and not is_latched:
                choices += [(o, True) for o in latched_opts]
            r = model.replay
            if r is not None:
                v = r.take(("leaf", uid))
                s: Status = v[2]
                latch_now = bool(v[3])
            else:
                c = model.choices
                s, latch_now = choices[c.choose(len(choices))] if len(choices) > 1 else choices[0]
                c.stack[-1].trace.append(("leaf", uid, s, latch_now))
            if li.stuck_false and s is FAILURE:
                node._stuck = True  # type: ignore[attr-defined]
            if latch_now:
                bb[li.latch] = True
            model.ticked.add(uid)
            model.leaf_events(li, s, latch_now)
            return s
        return tick

    def emit(self, events: list[Any]) -> None:
        r = self.replay
        if r is not None:
            self.replay_label.extend(events)
        else:
            add_events(self.choices.stack[-1].label, events)

    replay_label: list[Any] = []

    def leaf_events(self, li: LeafInfo, s: Status, latched: bool = False) -> None:
        ev: list[Any] = []
        if li.safety:
            ev.append(("c", li.uid, s is SUCCESS))
        if li.mission:
            ev.append(("M", None if (self.project and self.replay is None) else li.uid))
        if li.kind == "Action" and li.latch and latched:
            ev.append(("L", li.uid))
        if li.goal:
            ev.append(("G", li.uid))
        if li.in_abort and s is FAILURE:
            ev.append(("X", li.uid))
        if li.watched:
            ev.append(("t", li.uid, s))
        for r in li.regions:
            ev.append(("r", r, s))
        if ev:
            self.emit(ev)

    # -- snapshots --------------------------------------------------------------------------
    def snap(self, idxs: tuple[int, ...]) -> tuple[Any, ...]:
        snap: tuple[Any, ...] = self._snappers[idxs][0]()
        return snap

    def put(self, idxs: tuple[int, ...], snap: tuple[Any, ...]) -> None:
        self._snappers[idxs][1](snap)

    def snappers(self, idxs: tuple[int, ...]) -> tuple[Any, Any]:
        return self._snappers[idxs]

    def leaf_status(self, snap: tuple[Any, ...]) -> dict[int, Status]:
        """The stored status of each oracle leaf in a whole-tree snapshot."""
        out: dict[int, Status] = {}
        k = 0
        for i in self.all_idxs():
            st = self.states[i]
            n = st.node
            if not n.children and n.uid in self.leaves:
                out[n.uid] = snap[k]
            k += 1 + len(st.attrs)
        return out

    def all_idxs(self) -> tuple[int, ...]:
        return self.subtree[id(self.tree.root)]

    def running_leaves(self, snap: tuple[Any, ...]) -> list[LeafInfo]:
        return [self.leaves[u] for u, s in self.leaf_status(snap).items() if s is RUNNING]

    def describe(self, li: LeafInfo) -> str:
        return li.name if li.name == li.node_id else f"{li.name} ({li.node_id})"


def _no_halt() -> None:
    """An oracle leaf has nothing to clean up (the engine sets it IDLE)."""


__all__ = ["Model", "LeafInfo", "Region", "Choices", "Frame", "Replay", "ReplayMismatch", "ChoiceClock", "IDLE"]
