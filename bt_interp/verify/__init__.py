"""`btrun verify` / `bt_interp.verify(...)`: prove a tree's safety properties over every possible run.

The interpreter itself is the model (`bt_interp.verify.model`): the real tree, built by
`bt_interp.load`, with its plugin leaves answering by choice.  `explore` runs every choice
breadth first (with per-node tick summaries), `props` checks the default properties and `spec`
the user's; a violated property comes with its shortest run, re-executed on a fresh real tree
(`cex`), which `--trace` writes as a trace `btrun replay` prints.  See docs/verify.md.
"""

from __future__ import annotations

import os
import sys
import time
import types
from dataclasses import dataclass, field
from typing import Any, Sequence

from ..core.errors import Diagnostic, LoadError
from ..core.model import SourceLoc
from ..engine.registry import Registry
from ..core.status import Status
from .cex import TickRecord, rerun
from .explore import Explorer, Graph
from .model import Model
from .props import DEFAULT_PROPERTIES, DESCRIPTIONS, MONITORS, PropResult, check

EXIT_HOLDS, EXIT_VIOLATED, EXIT_USAGE, EXIT_INCOMPLETE = 0, 1, 2, 6   # bt_interp.core.errors

#: the most states explored before the verdict is "incomplete" (never "holds")
MAX_STATES = 200_000


@dataclass
class Counterexample:
    prop: str
    message: str
    ticks: list[TickRecord]
    tick: int
    loop_from: int | None = None


@dataclass
class VerifyResult:
    """What `verify` found: one result per property, the exploration's size, what was abstracted."""

    file: str
    tree_id: str
    results: list[PropResult]
    states: int
    transitions: int
    paths: int
    summaries: int
    seconds: float
    complete: bool
    abstracted: list[str]
    classification: dict[str, list[str]]
    counterexamples: dict[str, Counterexample] = field(default_factory=dict)

    @property
    def holds(self) -> bool:
        return all(r.holds is True for r in self.results)

    @property
    def exit_code(self) -> int:
        if any(r.holds is False for r in self.results):
            return EXIT_VIOLATED
        if any(r.holds is None for r in self.results):
            return EXIT_INCOMPLETE
        return EXIT_HOLDS

    def as_dict(self) -> dict[str, Any]:
        props = []
        for r in self.results:
            d: dict[str, Any] = {"name": r.name, "holds": r.holds, "description": DESCRIPTIONS.get(r.name, "")}
            if r.note:
                d["note"] = r.note
            if r.violation is not None:
                d["message"] = r.violation.message
                d["tick"] = r.violation.tick
                cx = self.counterexamples.get(r.name)
                if cx is not None:
                    d["message"] = cx.message
                    d["counterexample"] = [{"tick": t.tick, "root": t.status.name,
                                            "leaves": [[a, b] for a, b in t.leaves],
                                            "timers_fired": t.timers} for t in cx.ticks]
                    if cx.loop_from is not None:
                        d["loop_from"] = cx.loop_from
                if r.violation.nodes:
                    d["nodes"] = [li.node.path for li in r.violation.nodes]
            props.append(d)
        return {"file": self.file, "tree": self.tree_id, "verdict": _verdict(self.exit_code),
                "exit_code": self.exit_code, "properties": props,
                "states": self.states, "transitions": self.transitions, "paths": self.paths,
                "summaries": self.summaries, "seconds": round(self.seconds, 3), "complete": self.complete,
                "abstracted": self.abstracted, "classification": self.classification}


def _verdict(code: int) -> str:
    return {EXIT_HOLDS: "holds", EXIT_VIOLATED: "violated", EXIT_INCOMPLETE: "incomplete"}.get(code, "error")


def _usage(msg: str, hint: str | None = None, loc: SourceLoc | None = None) -> LoadError:
    return LoadError([Diagnostic(msg, loc, hint, code="verify")])


def verify(path: str | os.PathLike[str], properties: Sequence[str] | None = None, spec: str | None = None, *,
           registry: Registry | None = None, plugins: Sequence[str] = (), default_plugins: bool = True,
           tree_id: str | None = None, trace: str | None = None, max_states: int = MAX_STATES,
           include_roots: Sequence[str | os.PathLike[str]] = (), compositional: bool = True) -> VerifyResult:
    """Explore every run of the tree in `path` and check `properties` (default: the six default
    properties, or only the spec's when `spec` is given and no property is named).

    `spec`: a YAML file of user properties and assumptions (docs/verify.md). `trace`: where to write
    the first counterexample as a JSONL trace. Raises `LoadError` (exit 2) for a tree, spec or
    property name that cannot be used."""
    from ..api import load
    from . import spec as specmod

    path = str(path)
    if registry is None:
        from ..run.runner import make_registry
        registry = make_registry(tuple(plugins), default_plugins)
    user = specmod.load_spec(spec) if spec else None
    if properties:
        names = list(dict.fromkeys(properties))
    elif user is not None:
        names = []
    else:
        names = list(DEFAULT_PROPERTIES)
    user_names = [p.name for p in user.properties] if user else []
    for n in names:
        if n not in DEFAULT_PROPERTIES and n not in user_names:
            from ..core.errors import did_you_mean
            close = did_you_mean(n, list(DEFAULT_PROPERTIES) + user_names)
            known = ("the default properties: " + ", ".join(DEFAULT_PROPERTIES)
                     + ("; the spec's: " + ", ".join(user_names) if user_names else ""))
            raise _usage(f"unknown property '{n}'", hint=f"{close}; {known}" if close else known)
    if user is not None:
        for p in user.properties:
            if p.name not in names and (not properties or p.name in properties):
                names.append(p.name)

    def build(clock: Any = None) -> Any:
        return load(path, registry=registry, tree_id=tree_id, include_roots=include_roots, clock=clock)

    tree = build()
    watched = user.watched() if user else set()
    stuck = user.stuck_false() if user else set()
    if user is not None:
        user.resolve(tree, registry, spec or "")

    def make_model(t: Any) -> Model:
        return Model(t, registry, watched=watched, stuck_false=stuck)

    model = make_model(tree)
    t0 = time.perf_counter()
    graph = Explorer(model, max_states=max_states, compositional=compositional).explore()
    results: list[PropResult] = check(graph, [n for n in names if n in DEFAULT_PROPERTIES])
    if user is not None:
        results.extend(specmod.check_user(graph, user, [n for n in names if n in user_names]))
    order = {n: i for i, n in enumerate(names)}
    results.sort(key=lambda r: order.get(r.name, 99))
    seconds = time.perf_counter() - t0
    res = VerifyResult(path, tree.tree_id, results, len(graph.states), graph.transitions, graph.paths,
                       graph.summaries, seconds, graph.complete, _abstracted(model, user),
                       _classification(model))
    first = True
    for r in results:
        v = r.violation
        if v is None or not v.run:
            continue
        header = {"records": [{"type": "run", "file": path, "tree": tree.tree_id, "verify": True,
                               "property": r.name}]} if (trace and first) else None
        footer = {"type": "summary", "status": v.run[-1].status.name, "outcome": f"counterexample to {r.name}",
                  "ticks": len(v.run), "verify": {"property": r.name, "message": v.message, "tick": v.tick}}
        ticks = rerun(build, make_model, v.run, trace if (trace and first) else None, header, footer)
        message = _full_message(graph, model, r.name, ticks, v) or v.message
        if trace and first:
            first = False
        res.counterexamples[r.name] = Counterexample(r.name, message, ticks, v.tick, v.loop_from)
    return res


def _full_message(graph: Graph, model: Model, name: str, ticks: list[TickRecord], v: Any) -> str | None:
    """The violation said again over the re-run's full events (mission actions by name)."""
    mon_cls = MONITORS.get(name)
    if mon_cls is None or v.loop_from is not None:
        return None
    from .explore import Edge
    mon = mon_cls(model)
    state = mon.init()
    for rec, e in zip(ticks, v.run):
        full = Edge(e.src, e.dst, e.status, rec.label, e.trace)
        state, why = mon.step(state, full, graph)
        if why is not None:
            return why
    return None


def _abstracted(model: Model, user: Any) -> list[str]:
    conds = [li for li in model.leaves.values() if li.kind == "Condition"]
    acts = [li for li in model.leaves.values() if li.kind == "Action"]
    out = [f"{len(conds)} plugin condition(s): free SUCCESS/FAILURE each tick"
           + (" (one reading a latch back: FAILURE once it is set)" if any(li.latch for li in conds) else ""),
           f"{len(acts)} plugin action(s): any status their contract allows each tick (synchronous: never RUNNING)",
           "plugin code and the vehicle are not run; blackboard entries they write are not modelled"
           + (" (except the abort latch " + ", ".join(model.latch_keys) + ")" if model.latch_keys else "")]
    timers = sorted({n.node_id for n in model.nodes if n.node_id in ("Timeout", "Delay", "Sleep")})
    if timers:
        out.append(f"timers ({', '.join(timers)}): may fire or not at each tick")
    if user is not None and user.assumptions:
        out.append("assumed: " + "; ".join(a.text for a in user.assumptions))
    return out


def _classification(model: Model) -> dict[str, list[str]]:
    def names(pred: Any) -> list[str]:
        return sorted({model.describe(li) for li in model.leaves.values() if pred(li)})
    return {"safety checks": names(lambda li: li.safety),
            "abort latch": names(lambda li: li.kind == "Action" and bool(li.latch)),
            "abort goal": names(lambda li: li.goal),
            "safety responses": sorted({r.roots[0].name if len(r.roots) == 1 else r.fallback.name
                                        for r in model.regions}),
            "mission actions": names(lambda li: li.mission)}


class _CallableModule(types.ModuleType):
    """`bt_interp.verify(...)` calls `bt_interp.verify.verify(...)`: the public name is both."""

    def __call__(self, *args: Any, **kwargs: Any) -> VerifyResult:
        return verify(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule

__all__ = ["verify", "VerifyResult", "Counterexample", "DEFAULT_PROPERTIES", "DESCRIPTIONS", "EXIT_HOLDS",
           "EXIT_VIOLATED", "EXIT_USAGE", "EXIT_INCOMPLETE", "Status"]
