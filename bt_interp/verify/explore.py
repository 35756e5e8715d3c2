"""Exhaustive exploration: every run of the model, breadth first, with per-node tick summaries.

A *tick summary* of a node N from (the state of N's subtree, the blackboard) is the set of what one
tick of N can do: (status, N's subtree state after, the blackboard after, the events, the choices
made).  It is computed once, by running N's real tick once per path of choices, where each child
of N is itself ticked by choosing one of *its* summaries (installing that outcome's state); then it
is reused wherever N is ticked from the same state (a SubTree, a phase of the mission: the
modularity of Biggar & Zamani, done by running the interpreter's code, not by re-encoding it).
Summaries keep one representative per distinct (status, state after, events): paths that differ
only in choices the properties cannot see collapse, which is what makes the exploration small.

The global transition is a summary of the root (a whole tick); runs end when the root returns
SUCCESS or FAILURE (as `btrun` ends them).  States are hashed snapshots; BFS gives each state its
shortest run, so the first counterexample found is a shortest one.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable

from ..nodes.base import Node
from ..core.status import FAILURE, RUNNING, SUCCESS, Status
from . import adapter
from .model import Frame, Model, add_events

END = -1


@dataclass
class Outcome:
    status: Status
    state: tuple[Any, ...]
    bb: tuple[Any, ...]
    label: tuple[Any, ...]
    trace: tuple[Any, ...]


@dataclass
class Edge:
    src: int
    dst: int          # END when the root completed
    status: Status
    label: tuple[Any, ...]
    trace: tuple[Any, ...]
    post: tuple[Any, Any] | None = None   # (node snapshot, blackboard snapshot) after the tick


@dataclass
class Graph:
    model: Model
    states: list[tuple[Any, Any]]          # (node snapshot, blackboard snapshot)
    edges: list[list[Edge]]                # per state
    parent: list[tuple[int, int] | None]   # BFS tree: (state, edge index)
    depth: list[int]
    complete: bool
    seconds: float
    paths: int = 0
    summaries: int = 0
    cache_hits: int = 0
    transitions: int = 0
    notes: list[str] = field(default_factory=list)

    def run_to(self, s: int) -> list[Edge]:
        out: list[Edge] = []
        while True:
            p = self.parent[s]
            if p is None:
                break
            src, k = p
            out.append(self.edges[src][k])
            s = src
        out.reverse()
        return out


class Explorer:
    def __init__(self, model: Model, *, max_states: int = 200_000, compositional: bool = True,
                 deadline: float | None = None, max_depth: int | None = None) -> None:
        self.m = model
        self.max_depth = max_depth
        self.max_states = max_states
        self.compositional = compositional
        self.deadline = deadline
        self.cache: dict[tuple[Any, ...], list[Outcome]] = {}
        self.paths = 0
        self.hits = 0
        root = model.tree.root
        self.root = root
        if compositional:
            for n in model.nodes:
                up = model.parent.get(id(n))
                only_child = up is not None and len(up.children) == 1
                if n is not root and n.children and not only_child:
                    adapter.stand_in_tick(n, self._interceptor(n))
                elif n is not root and n.children and (n.name in model.watched or n.node_id in model.watched
                                                       or id(n) in model.region_of_root):
                    adapter.stand_in_tick(n, self._observer(n))  # its parent's summary sees its events
        else:
            for n in model.nodes:
                if n is not root and n.children and (id(n) in model.region_of_root or n.name in model.watched
                                                     or n.node_id in model.watched):
                    adapter.stand_in_tick(n, self._observer(n))

    # -- node events (response regions, watched nodes) -----------------------------------------
    def _node_events(self, n: Node, s: Status) -> list[Any]:
        ev: list[Any] = []
        m = self.m
        if n.name in m.watched or n.node_id in m.watched:
            ev.append(("t", n.uid, s))
        for r in m.region_of_root.get(id(n), ()):
            ev.append(("r", r, s))
        return ev

    def _observer(self, n: Node) -> Callable[[], Status]:
        def tick() -> Status:
            s = adapter.real_tick(n)
            ev = self._node_events(n, s)
            if ev:
                self.m.emit(ev)
            return s
        return tick

    def _interceptor(self, n: Node) -> Callable[[], Status]:
        m = self.m
        idxs = m.subtree[id(n)]
        me = m.index[id(n)]
        snap, put = m.snappers(idxs)
        bbs = m.bb
        ev_static = bool(m.region_of_root.get(id(n))) or n.name in m.watched or n.node_id in m.watched

        def tick() -> Status:
            if m.replay is not None:
                s = adapter.real_tick(n)
                if ev_static:
                    m.emit(self._node_events(n, s))
                return s
            pre = snap()
            bb = bbs.get()
            key = (me, pre, bb)
            summ = self.cache.get(key)
            if summ is None:
                summ = self.cache[key] = self._summarise(n, idxs, pre, bb)
            else:
                self.hits += 1
            c = m.choices
            o = summ[c.choose(len(summ))]
            put(o.state)
            bbs.put(o.bb)
            f = c.stack[-1]
            add_events(f.label, o.label)
            f.trace.extend(o.trace)
            if ev_static:
                add_events(f.label, self._node_events(n, o.status))
            return o.status
        return tick

    def _summarise(self, n: Node, idxs: tuple[int, ...], pre: tuple[Any, ...], bb: tuple[Any, ...]) -> list[Outcome]:
        m = self.m
        seen: dict[tuple[Any, ...], Outcome] = {}

        def run() -> Status:
            m.put(idxs, pre)
            m.bb.put(bb)
            return adapter.real_tick(n)

        for s, f in self._paths(run):
            o = Outcome(s, m.snap(idxs), m.bb.get(), tuple(f.label), tuple(f.trace))
            k = (s, o.state, o.bb, o.label)
            if k not in seen:
                seen[k] = o
        return list(seen.values())

    def _paths(self, run: Callable[[], Status]) -> Any:
        """Every path of choices through `run`, depth first (yields its status and frame)."""
        c = self.m.choices
        prefix: list[int] = []
        while True:
            f = Frame(prefix)
            c.stack.append(f)
            try:
                s = run()
            finally:
                c.stack.pop()
            self.paths += 1
            yield s, f
            counts = f.counts
            k = f.pos - 1
            while k >= 0 and f.prefix[k] + 1 >= counts[k]:
                k -= 1
            if k < 0:
                return
            prefix = f.prefix[:k] + [f.prefix[k] + 1]

    # -- the global search ------------------------------------------------------------------------
    def tick_outcomes(self, state: tuple[Any, Any]) -> list[Outcome]:
        m = self.m
        idxs = m.all_idxs()
        tree = m.tree
        snap, bb = state
        seen: dict[tuple[Any, ...], Outcome] = {}

        def run() -> Status:
            m.put(idxs, snap)
            m.bb.put(bb)
            adapter.begin_tick(tree)
            s = adapter.real_tick(self.root)
            adapter.finish_tick(tree, s)
            return s

        for s, f in self._paths(run):
            o = Outcome(s, m.snap(idxs), m.bb.get(), tuple(f.label), tuple(f.trace))
            k = (s, o.state, o.bb, o.label)
            if k not in seen:
                seen[k] = o
        return list(seen.values())

    def explore(self) -> Graph:
        t0 = time.perf_counter()
        m = self.m
        init = (m.snap(m.all_idxs()), m.bb.get())
        ids: dict[tuple[Any, Any], int] = {init: 0}
        states = [init]
        edges: list[list[Edge]] = []
        parent: list[tuple[int, int] | None] = [None]
        depth = [0]
        complete = True
        transitions = 0
        i = 0
        while i < len(states):
            if self.deadline is not None and time.perf_counter() > self.deadline:
                complete = False
                break
            out: list[Edge] = []
            if self.max_depth is not None and depth[i] >= self.max_depth:
                complete = False
                edges.append(out)
                i += 1
                continue
            for o in self.tick_outcomes(states[i]):
                if o.status is RUNNING:
                    nxt = (o.state, o.bb)
                    j = ids.get(nxt)
                    if j is None:
                        if len(states) >= self.max_states:
                            complete = False
                            j = END
                        else:
                            j = ids[nxt] = len(states)
                            states.append(nxt)
                            parent.append((i, len(out)))
                            depth.append(depth[i] + 1)
                else:
                    j = END
                out.append(Edge(i, j, o.status, o.label, o.trace, (o.state, o.bb)))
                transitions += 1
            edges.append(out)
            i += 1
        while len(edges) < len(states):
            edges.append([])
        g = Graph(m, states, edges, parent, depth, complete and len(edges) == len(states),
                  time.perf_counter() - t0, paths=self.paths, summaries=len(self.cache), cache_hits=self.hits,
                  transitions=transitions)
        return g


__all__ = ["Explorer", "Graph", "Edge", "Outcome", "END", "SUCCESS", "FAILURE"]
