"""Counterexamples: a violating run re-executed on a fresh, real tree with the explorer's choices.

The run is ticked with `Tree.tick()` (every node's real code, no summaries), each oracle leaf
answering what the explorer chose; a status listener records the trace `btrun replay` prints and
`btrun draw --trace` colours.  A re-run that does not take the explorer's path is a bug of ours
(`ReplayMismatch`), never a silent disagreement.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

from ..engine.clock import ManualClock
from ..core.status import Status
from ..engine.trace import JsonlTrace, StatusChange
from ..engine.tree import Tree
from .explore import Edge, Explorer
from .model import Model, Replay, ReplayMismatch

TICK_SECONDS = 0.1


@dataclass
class TickRecord:
    tick: int
    status: Status
    leaves: list[tuple[str, str]]          # (leaf label, what it returned) in tick order
    timers: list[bool]                     # each clock reading: the timer fired?
    label: tuple[Any, ...]
    events: list[StatusChange] = field(default_factory=list)


def rerun(build: Callable[[Any], Tree], make_model: Callable[[Tree], Model], run: list[Edge],
          trace_path: str | None = None, header: dict[str, Any] | None = None,
          footer: dict[str, Any] | None = None) -> list[TickRecord]:
    clock = ManualClock()
    tree = build(clock)
    events: list[StatusChange] = []
    tree.add_listener(events.append)   # a listener reads the clock it was added with (the tick's time)
    sink = JsonlTrace(trace_path) if trace_path else None
    try:
        if sink is not None:
            tree.add_listener(sink)
            if header:
                for rec in header.get("records", ()):
                    sink.record(rec)
        model = make_model(tree)
        Explorer(model, compositional=False)
        model.project = False
        values = [v for e in run for v in e.trace]
        model.replay = Replay(values)
        out: list[TickRecord] = []
        for k, e in enumerate(run):
            start = model.replay.i
            model.replay_label = []
            n0 = len(events)
            s = tree.tick()
            used = values[start:model.replay.i]
            if s is not e.status:
                raise ReplayMismatch(f"tick {k + 1}: the re-run's root returned {s.name}, the explorer's {e.status.name}")
            leaves = [(model.describe(model.leaves[v[1]]), v[2].name + (" (latches)" if v[3] else ""))
                      for v in used if v[0] == "leaf"]
            timers = [bool(v[1]) for v in used if v[0] == "clock"]
            out.append(TickRecord(k + 1, s, leaves, timers, tuple(model.replay_label), events[n0:]))
            clock.advance(TICK_SECONDS)
        if model.replay.i != len(values):
            raise ReplayMismatch(f"the re-run used {model.replay.i} of the {len(values)} recorded choices")
        if sink is not None and footer:
            sink.record(footer)
        return out
    finally:
        if sink is not None:
            sink.close()


__all__ = ["rerun", "TickRecord", "ReplayMismatch"]
