"""What the benchmarks share: the tree shapes, their XML, timing and the table.

Each shape is described once, as a small inert tree of `Control` and `Leaf`
objects, and then rendered for every implementation: to BT.CPP v4 XML (read
by both bt_interp and BT.CPP, so the two tick the very same file) and to
py_trees objects. The node-ticks a shape costs per tree tick are stated by
the shape's builder from its definition (see the formulas in the builders);
the benchmarks *measure* the count on each implementation and refuse to
report a rate when the measurement disagrees.

A "node-tick" is one node whose tick is entered. Semantics follow BT.CPP:
`Sequence` and `Fallback` resume at a RUNNING child, `ReactiveSequence`
restarts from its first child on every tick.
"""

from __future__ import annotations

import gc
import json
import platform
import statistics
import time
from dataclasses import dataclass, field
from typing import Callable, Iterator, Sequence, Union

CONDITION, ACTION = "condition", "action"
SUCCESS, FAILURE, RUNNING = "SUCCESS", "FAILURE", "RUNNING"

# The Python-callback leaves: one registered name per (role, result).
CALLBACK_IDS = {
    (CONDITION, FAILURE): "CondFailure",
    (CONDITION, SUCCESS): "CondSuccess",
    (ACTION, SUCCESS): "ActSuccess",
    (ACTION, FAILURE): "ActFailure",
    (ACTION, RUNNING): "ActRunning",
}
# The same roles played by nodes every BT.CPP-compatible implementation ships.
# A Sleep that never ends (about 11 days; bt_interp ticks it on a ManualClock)
# is the built-in leaf that stays RUNNING.
SLEEP_FOREVER_MSEC = 1_000_000_000
BUILTIN_IDS = {SUCCESS: "AlwaysSuccess", FAILURE: "AlwaysFailure", RUNNING: "Sleep"}
LEAF_VARIANTS = ("callbacks", "builtins")


@dataclass(frozen=True)
class Leaf:
    role: str  # CONDITION or ACTION
    result: str  # what it returns on every tick: SUCCESS, FAILURE or RUNNING


@dataclass(frozen=True)
class Control:
    kind: str  # "Sequence", "Fallback" or "ReactiveSequence" (BT.CPP names)
    children: tuple[Union["Control", Leaf], ...]


Node = Union[Control, Leaf]


@dataclass(frozen=True)
class Shape:
    name: str
    root: Control
    node_ticks: int  # per tree tick once running (every tick after the first)
    first_tick_node_ticks: int
    description: str

    def node_count(self) -> int:
        return sum(1 for _ in walk(self.root))


def walk(node: Node) -> Iterator[Node]:
    stack = [node]
    while stack:
        n = stack.pop()
        yield n
        if isinstance(n, Control):
            stack.extend(reversed(n.children))


# --- the shapes -------------------------------------------------------------


def wide(n: int = 1000) -> Shape:
    """A memoryless Sequence of `n` Fallbacks, each [condition FAILURE, action SUCCESS].

    Every tick enters the root, each Fallback, its condition (fails) and its
    action (succeeds): 1 + 3n node-ticks; the tree succeeds on every tick.
    """
    fb = Control("Fallback", (Leaf(CONDITION, FAILURE), Leaf(ACTION, SUCCESS)))
    root = Control("Sequence", (fb,) * n)
    return Shape("wide", root, 1 + 3 * n, 1 + 3 * n,
                 f"Sequence of {n} Fallbacks [condition FAILURE, action SUCCESS]")


def deep(depth: int = 200) -> Shape:
    """`depth` nested Sequences over one RUNNING action: depth + 1 node-ticks per tick."""
    node: Node = Leaf(ACTION, RUNNING)
    for _ in range(depth):
        node = Control("Sequence", (node,))
    assert isinstance(node, Control)
    return Shape("deep", node, depth + 1, depth + 1,
                 f"{depth} nested Sequences over one RUNNING action")


AUV_CONDITIONS = (4, 5, 6, 5, 6)


def auv(conditions: Sequence[int] = AUV_CONDITIONS) -> Shape:
    """The mission shape: a ReactiveSequence of Fallbacks, each [conditions..., action].

    Fallbacks 1..k-1 are the already-satisfied mission stages and safety
    checks: their conditions fail in turn until the last one succeeds, so
    their action is never entered. In the last Fallback every condition
    fails and its action (the current mission leg) stays RUNNING.

    First tick: 1 + k + sum(conditions) + 1. Afterwards the ReactiveSequence
    re-enters every Fallback, and the first k-1 re-check all their conditions,
    but the last Fallback resumes at its RUNNING action (BT.CPP Fallback
    semantics), so: 1 + k + sum(conditions[:-1]) + 1.
    With the default (4, 5, 6, 5, 6): 37 nodes, 33 node-ticks on the first
    tick, 27 on every tick after.
    """
    fallbacks = []
    for i, c in enumerate(conditions):
        last = i == len(conditions) - 1
        conds = [Leaf(CONDITION, FAILURE)] * (c if last else c - 1)
        if not last:
            conds.append(Leaf(CONDITION, SUCCESS))
        action = Leaf(ACTION, RUNNING if last else SUCCESS)
        fallbacks.append(Control("Fallback", (*conds, action)))
    k = len(conditions)
    return Shape("auv", Control("ReactiveSequence", tuple(fallbacks)),
                 1 + k + sum(conditions[:-1]) + 1, 1 + k + sum(conditions) + 1,
                 f"ReactiveSequence of {k} Fallbacks [{'/'.join(map(str, conditions))} "
                 "conditions, action]; last action RUNNING")


def shapes() -> list[Shape]:
    return [wide(), deep(), auv()]


# --- rendering --------------------------------------------------------------


def leaf_xml(leaf: Leaf, leaves: str) -> str:
    if leaves == "callbacks":
        return f"<{CALLBACK_IDS[(leaf.role, leaf.result)]}/>"
    if leaves == "builtins":
        if leaf.result == RUNNING:
            return f'<Sleep msec="{SLEEP_FOREVER_MSEC}"/>'
        return f"<{BUILTIN_IDS[leaf.result]}/>"
    raise ValueError(f"unknown leaf variant {leaves!r}")


def to_xml(shape: Shape, leaves: str = "callbacks") -> str:
    """The shape as a BT.CPP v4 file; the callback leaves are declared in a TreeNodesModel."""
    out: list[str] = []

    def emit(node: Node, indent: int) -> None:
        pad = "  " * indent
        if isinstance(node, Leaf):
            out.append(pad + leaf_xml(node, leaves))
            return
        out.append(f"{pad}<{node.kind}>")
        for child in node.children:
            emit(child, indent + 1)
        out.append(f"{pad}</{node.kind}>")

    emit(shape.root, 2)
    model = ""
    if leaves == "callbacks":
        decl = [f'    <{role.capitalize()} ID="{name}"/>'
                for (role, _), name in CALLBACK_IDS.items()]
        model = "  <TreeNodesModel>\n" + "\n".join(decl) + "\n  </TreeNodesModel>\n"
    return ('<?xml version="1.0"?>\n<root BTCPP_format="4" main_tree_to_execute="Main">\n'
            '  <BehaviorTree ID="Main">\n' + "\n".join(out) + "\n  </BehaviorTree>\n"
            + model + "</root>\n")


# --- timing -----------------------------------------------------------------


@dataclass
class Timing:
    ticks_per_round: int
    round_seconds: list[float]
    stat: str = "median"  # or "min": the least disturbed round, on a busy machine

    @property
    def median(self) -> float:
        return statistics.median(self.round_seconds)

    @property
    def seconds_per_tick(self) -> float:
        t = min(self.round_seconds) if self.stat == "min" else self.median
        return t / self.ticks_per_round


def calibrate(tick: Callable[[], object], round_seconds: float,
              before_round: Callable[[], None] | None = None) -> int:
    """Warm up, then the number of ticks that fills about `round_seconds`."""
    perf = time.perf_counter
    for _ in range(3):  # warm-up (also leaves RUNNING leaves in their steady state)
        tick()
    n = 1
    while True:
        if before_round:
            before_round()
        t0 = perf()
        for _ in range(n):
            tick()
        elapsed = perf() - t0
        if elapsed >= round_seconds / 4 or n >= 1 << 24:
            break
        n *= 4 if elapsed < round_seconds / 40 else 2
    return max(1, int(n * round_seconds / max(elapsed, 1e-9)))


def time_round(tick: Callable[[], object], n: int,
               before_round: Callable[[], None] | None = None) -> float:
    if before_round:
        before_round()  # outside the timed region (e.g. empties a trace list)
    gc.collect()  # start every round from the same heap; the collector stays on
    perf = time.perf_counter
    t0 = perf()
    for _ in range(n):
        tick()
    return perf() - t0


@dataclass
class Case:
    tick: Callable[[], object]
    before_round: Callable[[], None] | None = None


def time_interleaved(cases: list[Case], rounds: int, round_seconds: float) -> list[Timing]:
    """Time several cases round-robin (A B C A B C ...), so that a burst of load from
    elsewhere on the machine hits every case alike; returns one Timing per case."""
    counts = [calibrate(c.tick, round_seconds, c.before_round) for c in cases]
    results: list[list[float]] = [[] for _ in cases]
    for _ in range(rounds):
        for i, c in enumerate(cases):
            results[i].append(time_round(c.tick, counts[i], c.before_round))
    return [Timing(n, r) for n, r in zip(counts, results)]


def time_ticks(tick: Callable[[], object], rounds: int, round_seconds: float,
               before_round: Callable[[], None] | None = None) -> Timing:
    return time_interleaved([Case(tick, before_round)], rounds, round_seconds)[0]


@dataclass
class Row:
    shape: str
    impl: str  # "bt_interp", "py_trees", "BT.CPP"
    variant: str  # e.g. "callbacks, trace on"
    node_ticks: int
    timing: Timing | None = None
    error: str | None = None
    extra: dict = field(default_factory=dict)

    @property
    def label(self) -> str:
        return f"{self.impl} ({self.variant})" if self.variant else self.impl

    @property
    def mnt_per_s(self) -> float | None:
        if self.timing is None:
            return None
        return self.node_ticks / self.timing.seconds_per_tick / 1e6

    def as_dict(self) -> dict:
        d = {"shape": self.shape, "impl": self.impl, "variant": self.variant,
             "node_ticks_per_tick": self.node_ticks, "error": self.error, **self.extra}
        if self.timing is not None:
            d.update(ticks_per_round=self.timing.ticks_per_round,
                     round_seconds=self.timing.round_seconds,
                     us_per_tick=self.timing.seconds_per_tick * 1e6,
                     us_per_tick_min=min(self.timing.round_seconds)
                     / self.timing.ticks_per_round * 1e6,
                     m_node_ticks_per_s=self.mnt_per_s)
        return d


def machine() -> dict:
    import os
    return {"date": time.strftime("%Y-%m-%d"), "python": platform.python_version(),
            "cpu": _cpu_name(), "cores": os.cpu_count(), "platform": platform.platform()}


def _cpu_name() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def dump_json(path: str, payload: dict) -> None:
    with open(path, "w") as f:
        json.dump(payload, f, indent=2)
        f.write("\n")


def fmt_table(headers: list[str], rows: list[list[str]], left: tuple[int, ...] = (0, 1)) -> str:
    """A plain-text table; columns in `left` are left-aligned, the others right-aligned."""
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h)
              for i, h in enumerate(headers)]
    line = lambda cells: "  ".join(c.ljust(w) if i in left else c.rjust(w)  # noqa: E731
                                   for i, (c, w) in enumerate(zip(cells, widths)))
    sep = "  ".join("-" * w for w in widths)
    return "\n".join([line(headers), sep, *(line(r) for r in rows)])
