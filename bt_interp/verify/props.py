"""Properties checked over the explored graph: the six defaults, and the monitor machinery they share.

A property is a monitor run along every run of the graph (a product breadth-first search, so the
first violation found is on a shortest run): `step(m, edge) -> (m', why | None)`.  A liveness part
(abort-completes) looks for a *fair* cycle the run can stay in forever: one where no action that can
finish stays RUNNING all along (an action whose contract says it never finishes may).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

from ..core.status import FAILURE, RUNNING, SUCCESS, Status
from .explore import END, Edge, Graph
from .model import LeafInfo, Model

DEFAULT_PROPERTIES = ("reactive-safety", "abort-latched", "no-mission-after-abort", "abort-completes",
                      "checks-every-tick", "reachable")

DESCRIPTIONS = {
    "reactive-safety": "in any tick where a safety check is false (ticked or not), no mission action is ticked "
                       "after it in that tick (unless its response succeeded), and a response to a false check "
                       "(the abort branch) is ticked in that tick",
    "abort-latched": "once latched, the abort is never undone: the latch entry stays true and the abort branch "
                     "is ticked in every later tick",
    "no-mission-after-abort": "after the abort, no mission action is ever ticked again",
    "abort-completes": "from the abort, every run reaches the surfacing action (abort_goal), unless a leaf of "
                       "the abort branch itself fails; a RUNNING action that can finish eventually does",
    "checks-every-tick": "in every tick where a mission action is ticked, every safety check was ticked first",
    "reachable": "every action can be ticked in some run",
}


@dataclass
class Violation:
    prop: str
    message: str
    run: list[Edge]                  # the ticks of the counterexample (a shortest run)
    tick: int                        # the tick (1-based) where it is broken
    loop_from: int | None = None     # a lasso: the run repeats from this tick on
    nodes: list[LeafInfo] = field(default_factory=list)


@dataclass
class PropResult:
    name: str
    holds: bool | None               # None: not decided (the exploration was incomplete)
    violation: Violation | None = None
    note: str = ""


class Monitor:
    name = ""
    #: what a fair cycle of pending nodes means
    loop_message = "the run can go on forever without what it waits for"

    def __init__(self, model: Model) -> None:
        self.m = model

    def init(self) -> Any:
        return None

    def step(self, mon: Any, edge: Edge, graph: Graph) -> tuple[Any, str | None]:
        raise NotImplementedError

    def pending(self, mon: Any) -> bool:
        """The monitor waits for something that must eventually happen (liveness)."""
        return False


def _latched(model: Model, bb_snap: Any) -> bool:
    """A latch entry is true in this blackboard snapshot."""
    keys = model.latch_keys
    if not keys:
        return False
    data = dict(bb_snap[model.bb.root_index][0])
    return any(data.get(k[1:] if k.startswith("@") else k) is True for k in keys)


def _pos(label: tuple[Any, ...]) -> dict[int, tuple[int, bool]]:
    pos: dict[int, tuple[int, bool]] = {}
    for i, e in enumerate(label):
        if e[0] == "c" and e[1] not in pos:
            pos[e[1]] = (i, e[2])
    return pos


def _names(model: Model, uids: Any) -> str:
    return ", ".join(dict.fromkeys(model.describe(model.leaves[u]) for u in uids if u in model.leaves))


class ReactiveSafety(Monitor):
    name = "reactive-safety"

    def step(self, mon: Any, edge: Edge, graph: Graph) -> tuple[Any, str | None]:
        return None, self.why(edge.label, _latched(self.m, graph.states[edge.src][1]))

    def why(self, label: tuple[Any, ...], latched: bool) -> str | None:
        m = self.m
        pos = _pos(label)
        handled = {e[1] for e in label if e[0] == "r" and e[2] is SUCCESS}
        ticked = {e[1] for e in label if e[0] == "r"}
        missions = [(i, e[1]) for i, e in enumerate(label) if e[0] == "M"]
        for li in m.safety:
            if li.uid in pos:
                p, ok = pos[li.uid]
                if ok:
                    continue
                how = "returns FAILURE"
            else:
                if li.latch and not li.latch_mode and not latched:
                    continue  # it reads the latch, which is not set: it would be true
                p, how = -1, "is false (not ticked)"
            if any(r in handled for r in m.response_of(li.uid)):
                continue
            later = [u for i, u in missions if i > p]
            if later:
                act = f" ({_names(m, [u for u in later if u is not None])})" if any(later) else ""
                return f"{m.describe(li)} {how} and a mission action{act} is ticked after it in the same tick"
        false_ticked = [u for u, (_, ok) in pos.items() if not ok]
        if false_ticked:
            if not any(r in ticked for u in false_ticked for r in m.response_of(u)):
                return (f"{_names(m, false_ticked)} returns FAILURE and no response to it (abort branch) is "
                        "ticked in that tick")
        else:
            unseen = [li for li in m.safety if li.uid not in pos and not (li.latch and not li.latch_mode and not latched)]
            bad = [li for li in unseen if not any(r in ticked for r in m.response_of(li.uid))]
            if bad:
                one = len(bad) == 1
                return (f"safety check{'' if one else 's'} {_names(m, [li.uid for li in bad])} "
                        f"{'is' if one else 'are'} not ticked in this tick, so may be false, and no response to "
                        f"{'it' if one else 'them'} (abort branch) is ticked")
        return None


class ChecksEveryTick(Monitor):
    name = "checks-every-tick"

    def step(self, mon: Any, edge: Edge, graph: Graph) -> tuple[Any, str | None]:
        return None, self.why(edge.label)

    def why(self, label: tuple[Any, ...]) -> str | None:
        m = self.m
        first = next((i for i, e in enumerate(label) if e[0] == "M"), None)
        if first is None:
            return None
        seen = {m.leaves[e[1]].node_id for e in label[:first] if e[0] == "c"}
        missing = [li for li in m.safety if li.node_id not in seen]
        if missing:
            act = label[first][1]
            what = f"mission action {m.describe(m.leaves[act])}" if act is not None else "a mission action"
            return (f"{what} is ticked before safety check {_names(m, [li.uid for li in missing])} "
                    "was ticked in that tick")
        return None


class AbortLatched(Monitor):
    name = "abort-latched"

    def init(self) -> Any:
        return False

    def step(self, mon: Any, edge: Edge, graph: Graph) -> tuple[Any, str | None]:
        m = self.m
        label = edge.label
        latched_now = any(e[0] == "L" for e in label)
        if mon:
            if not any(e[0] == "r" and m.regions[e[1]].abort for e in label):
                return True, "the abort was latched, and in this tick the abort branch is not ticked (undone)"
        if mon or latched_now:
            post = graph.states[edge.dst][1] if edge.dst != END else None
            if post is not None and not _latched(m, post):
                return True, f"the abort latch ({', '.join(m.latch_keys)}) is cleared in this tick"
        return mon or latched_now, None


class NoMissionAfterAbort(Monitor):
    name = "no-mission-after-abort"

    def init(self) -> Any:
        return False

    def step(self, mon: Any, edge: Edge, graph: Graph) -> tuple[Any, str | None]:
        m = self.m
        aborted = mon
        for e in edge.label:
            if e[0] == "L":
                aborted = True
            elif e[0] == "M" and aborted:
                what = f"mission action {m.describe(m.leaves[e[1]])}" if e[1] is not None else "a mission action"
                return True, f"{what} is ticked after the abort"
        return aborted, None


class AbortCompletes(Monitor):
    """mon: None (no abort yet), "wait" (aborted, the goal not reached), "done" (reached, or exempt)."""

    name = "abort-completes"
    loop_message = "after the abort the run can go on forever without reaching the surfacing action"

    def init(self) -> Any:
        return None

    def pending(self, mon: Any) -> bool:
        return bool(mon == "wait")

    def step(self, mon: Any, edge: Edge, graph: Graph) -> tuple[Any, str | None]:
        for e in edge.label:
            if e[0] == "L" and mon is None:
                mon = "wait"
            elif mon == "wait" and (e[0] == "G" or e[0] == "X"):
                mon = "done"
        if mon == "wait" and edge.dst == END:
            goals = [li for li in self.m.leaves.values() if li.goal]
            what = ("the surfacing action " + _names(self.m, [li.uid for li in goals])) if goals else \
                "a surfacing action (no action of the tree is declared abort_goal)"
            return mon, f"the run ends (the root returns {edge.status.name}) after the abort, before {what} is ticked"
        return mon, None


MONITORS: dict[str, Callable[[Model], Monitor]] = {
    "reactive-safety": ReactiveSafety, "abort-latched": AbortLatched, "no-mission-after-abort": NoMissionAfterAbort,
    "abort-completes": AbortCompletes, "checks-every-tick": ChecksEveryTick,
}


def check_monitor(graph: Graph, mon: Monitor) -> Violation | None:
    """Product BFS of the graph and the monitor; the first violation is on a shortest run."""
    m0 = mon.init()
    start = (0, m0)
    parent: dict[tuple[int, Any], tuple[tuple[int, Any], Edge] | None] = {start: None}
    queue = [start]
    qi = 0

    def run_to(node: tuple[int, Any]) -> list[Edge]:
        out: list[Edge] = []
        p = parent[node]
        while p is not None:
            prev, e = p
            out.append(e)
            p = parent[prev]
        out.reverse()
        return out

    while qi < len(queue):
        node = queue[qi]
        qi += 1
        s, mv = node
        for e in graph.edges[s]:
            nm, why = mon.step(mv, e, graph)
            if why is not None:
                run = run_to(node) + [e]
                return Violation(mon.name, why, run, len(run))
            if e.dst == END:
                continue
            nxt = (e.dst, nm)
            if nxt not in parent:
                parent[nxt] = (node, e)
                queue.append(nxt)
    if any(mon.pending(mv) for _, mv in parent):
        return _fair_cycle(graph, mon, parent, run_to)
    return None


def _fair_cycle(graph: Graph, mon: Monitor, parent: dict[Any, Any], run_to: Callable[[Any], list[Edge]]) -> Violation | None:
    """A cycle of pending product nodes a fair run can stay in forever (Tarjan's SCCs)."""
    model = graph.model
    nodes = [n for n in parent if mon.pending(n[1])]
    succ: dict[Any, list[tuple[Any, Edge]]] = {}
    pend = set(nodes)
    for n in nodes:
        out = []
        for e in graph.edges[n[0]]:
            if e.dst == END:
                continue
            nm, why = mon.step(n[1], e, graph)
            t = (e.dst, nm)
            if why is None and t in pend:
                out.append((t, e))
        succ[n] = out
    index: dict[Any, int] = {}
    low: dict[Any, int] = {}
    on: set[Any] = set()
    stack: list[Any] = []
    sccs: list[list[Any]] = []
    counter = 0
    for root in sorted(nodes, key=lambda n: graph.depth[n[0]]):
        if root in index:
            continue
        work = [(root, 0)]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on.add(root)
        while work:
            v, i = work[-1]
            if i < len(succ[v]):
                work[-1] = (v, i + 1)
                w = succ[v][i][0]
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, 0))
                elif w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    u = work[-1][0]
                    low[u] = min(low[u], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    sccs.append(comp)
    best: Violation | None = None
    for comp in sccs:
        cs = set(comp)
        if len(comp) == 1 and not any(t == comp[0] for t, _ in succ[comp[0]]):
            continue
        keep: set[int] | None = None
        for n in comp:
            running = {li.uid for li in model.running_leaves(graph.states[n[0]][0])
                       if any(o is not RUNNING for o in li.options)}
            keep = running if keep is None else keep & running
        if keep:
            continue  # every run staying here keeps an action RUNNING that could finish: not fair
        entry = min(comp, key=lambda n: len(run_to(n)))
        prefix = run_to(entry)
        cycle = _cycle(entry, cs, succ)
        run = prefix + cycle
        v = Violation(mon.name, f"{mon.loop_message} "
                      f"(ticks {len(prefix) + 1}-{len(run)} repeat)", run, len(run), loop_from=len(prefix) + 1)
        if best is None or len(run) < len(best.run):
            best = v
    return best


def _cycle(entry: Any, comp: set[Any], succ: dict[Any, list[tuple[Any, Edge]]]) -> list[Edge]:
    """A shortest cycle from `entry` back to itself inside the component."""
    par: dict[Any, tuple[Any, Edge] | None] = {}
    queue = [entry]
    qi = 0
    while qi < len(queue):
        v = queue[qi]
        qi += 1
        for w, e in succ[v]:
            if w not in comp:
                continue
            if w == entry:
                out = [e]
                while v != entry:
                    pv, pe = par[v]  # type: ignore[misc]
                    out.append(pe)
                    v = pv
                out.reverse()
                return out
            if w not in par:
                par[w] = (v, e)
                queue.append(w)
    return []


def check_reachable(graph: Graph) -> PropResult:
    m = graph.model
    dead = [li for li in m.leaves.values() if li.kind == "Action" and li.uid not in m.ticked]
    if not dead:
        return PropResult("reachable", True)
    v = Violation("reachable", "never ticked in any run: " + ", ".join(
        f"{m.describe(li)} ({li.node.path})" for li in dead), [], 0, nodes=dead)
    return PropResult("reachable", False, v)


def check(graph: Graph, names: list[str]) -> list[PropResult]:
    out: list[PropResult] = []
    m = graph.model
    for name in names:
        if name == "reachable":
            r = check_reachable(graph)
            if not graph.complete and r.holds is False:
                r = PropResult(name, None, note="exploration incomplete: some actions not yet reached")
            out.append(r)
            continue
        mon = MONITORS[name](m)
        v = check_monitor(graph, mon)
        if v is not None:
            out.append(PropResult(name, False, v))
        elif not graph.complete:
            out.append(PropResult(name, None, note="exploration incomplete"))
        else:
            note = ""
            if name in ("abort-latched", "no-mission-after-abort", "abort-completes") and not m.latch_keys:
                note = "vacuous: no action of the tree latches an abort (no `latch` contract)"
            elif name in ("reactive-safety", "checks-every-tick") and not m.safety:
                note = "vacuous: the tree has no safety check (safety=True)"
            out.append(PropResult(name, True, note=note))
    return out


__all__ = ["DEFAULT_PROPERTIES", "DESCRIPTIONS", "PropResult", "Violation", "check", "MONITORS", "SUCCESS",
           "FAILURE", "Status"]
