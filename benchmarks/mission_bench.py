"""Simulated seconds per wall second for the paper's nominal mission (issue 5's target:
at least 2,000x real time at a 10 Hz tick, tracing on), measured in one run with and without
the JSON Lines trace, and the simulator alone with its scripted pilot as the peer.

    python benchmarks/mission_bench.py [--repeat N] [--scenario NAME] [--split] [--ops [--ticks N]]

``--split`` also says where a mission's time goes, in process (`time.perf_counter` around the
calls; what the timers add to each call is measured and printed): load (scenario, tree,
plugins), the tree's ticks (`Tree.tick`), the simulator's steps (`Simulator.step`) and the rest
of the run loop (`runner._loop`'s own per-tick work, trace samples, simulator events, the
summary); for the pilot, its ticks and the same simulator steps.  Its last row flies the pilot
with an unrelated mission tree ticked between its ticks: the simulator's step then costs what
it costs in the tree's run, because a tree's tick leaves the CPU caches cold for the step.

``--ops`` counts the Python bytecodes each part executes a tick (`sys.settrace` opcode events):
the same numbers on a loaded machine as on a quiet one, so an A/B on a shared machine can be read
without noise.  It is a proxy: work done in C (dict lookups, `json`, `math`) counts as the one
bytecode that called it, and cache effects (the step's cold caches) do not show at all.
"""

from __future__ import annotations

import argparse
import gc
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bt_interp.backends.sim import Simulator, load_scenario  # noqa: E402
from bt_interp.backends.sim.pilot import fly  # noqa: E402
from bt_interp.run.runner import RunObserver, RunOptions, make_registry, run_file  # noqa: E402


class _Loaded(RunObserver):
    """Marks when the tree is built (before the first tick)."""

    def __init__(self, marks):
        self.marks = marks

    def on_tree(self, tree):
        self.marks.setdefault("loaded", time.perf_counter())

TREE = str(ROOT / "trees" / "auv_mission.xml")


def tree_run(scenario: str, trace: bool) -> tuple[float, float, str]:
    reg = make_registry()
    path = None
    if trace:
        fd, path = tempfile.mkstemp(suffix=".jsonl")
        os.close(fd)
    # as `btrun` does before a run: the startup heap is frozen, so the GC does not rescan it
    gc.collect()
    gc.freeze()
    try:
        c0, t0 = time.process_time(), time.perf_counter()
        res = run_file(RunOptions(file=TREE, sim=True, scenario=scenario, trace=path, rate=10.0), registry=reg)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    finally:
        gc.unfreeze()
        if path:
            os.unlink(path)
    return res.sim_time, wall, cpu, res.outcome


def pilot_run(scenario: str) -> tuple[float, float, float]:
    sim = Simulator(load_scenario(scenario), seed=1)
    c0, t0 = time.process_time(), time.perf_counter()
    fly(sim, rate=10.0)
    return sim.time, time.perf_counter() - t0, time.process_time() - c0


class _Timed:
    """Adds the wall time of every call of `cls.name` to `self.seconds` while installed."""

    def __init__(self, cls, name: str):
        self.cls, self.name, self.seconds, self.calls = cls, name, 0.0, 0
        self.orig = cls.__dict__[name]

    def __enter__(self) -> "_Timed":
        orig, pc, acc = self.orig, time.perf_counter, [0.0, 0]
        self._acc = acc

        def timed(*args):  # the methods timed take positional arguments only
            t = pc()
            r = orig(*args)
            acc[0] += pc() - t
            acc[1] += 1
            return r
        setattr(self.cls, self.name, timed)
        return self

    def __exit__(self, *exc) -> None:
        setattr(self.cls, self.name, self.orig)
        self.seconds, self.calls = self._acc[0], self._acc[1]


def timer_overhead() -> float:
    """Seconds a `_Timed` wrapper adds to one call (it lands in the 'loop' column)."""
    class Probe:
        def call(self) -> None:
            return None
    probe = Probe()
    n = 100_000
    bare = min(_calls(probe.call, n) for _ in range(3))
    with _Timed(Probe, "call"):
        timed = min(_calls(probe.call, n) for _ in range(3))
    return max(0.0, (timed - bare) / n)


def _calls(fn, n: int) -> float:
    t = time.perf_counter()
    for _ in range(n):
        fn()
    return time.perf_counter() - t


def split_tree_run(scenario: str, trace: bool) -> dict[str, float]:
    """One tree mission's wall time split into load, tree ticks, simulator steps and the rest."""
    from bt_interp.engine.tree import Tree
    reg = make_registry()
    path = None
    if trace:
        fd, path = tempfile.mkstemp(suffix=".jsonl")
        os.close(fd)
    marks: dict[str, float] = {}
    gc.collect()
    gc.freeze()
    try:
        with _Timed(Tree, "tick") as tick, _Timed(Simulator, "step") as step:
            t0 = time.perf_counter()
            res = run_file(RunOptions(file=TREE, sim=True, scenario=scenario, trace=path, rate=10.0), registry=reg,
                           observer=_Loaded(marks))
            total = time.perf_counter() - t0
    finally:
        gc.unfreeze()
        if path:
            os.unlink(path)
    load = marks["loaded"] - t0
    return {"total": total, "load": load, "tick": tick.seconds, "step": step.seconds,
            "loop": total - load - tick.seconds - step.seconds, "ticks": res.ticks, "steps": step.calls}


def split_pilot_run(scenario: str, tree_between: bool = False) -> dict[str, float]:
    """The pilot's mission split as the tree's.  `tree_between`: after each pilot tick, also tick
    the mission tree of another, never-stepped simulator (its ticks are left out of every column):
    the pilot's simulator then steps as slowly as the tree run's, because a tree's tick leaves
    the CPU caches cold for the step that follows, whatever the tree commanded."""
    from bt_interp.api import load as load_tree
    from bt_interp.backends.sim.pilot import ScriptedPilot
    from bt_interp.engine.tree import Tree
    t0 = time.perf_counter()
    sim = Simulator(load_scenario(scenario), seed=1)
    load = time.perf_counter() - t0
    other = None
    if tree_between:
        idle = Simulator(load_scenario(scenario), seed=1)
        for _ in range(3000):  # in mid-mission, so that its tree ticks what a mission ticks
            idle.step()
        other = load_tree(TREE, make_registry(), backend=idle.vehicle, clock=idle.clock,
                          blackboard=dict(idle.mission))
    period = 1.0 / 10.0
    with (_Timed(ScriptedPilot, "tick") as tick, _Timed(Simulator, "step") as step,
          _Timed(Tree, "tick") as extra):
        t1 = time.perf_counter()
        pilot = ScriptedPilot(sim.vehicle)
        limit = sim.time_limit or 7200.0
        while not pilot.done and sim.time < limit - 1e-9:  # as `pilot.fly`
            pilot.tick()
            if other is not None:
                other.tick()
            sim.clock.sleep(period)
        flown = time.perf_counter() - t1
    flown -= extra.seconds
    return {"total": load + flown, "load": load, "tick": tick.seconds, "step": step.seconds,
            "loop": flown - tick.seconds - step.seconds, "ticks": tick.calls, "steps": step.calls}


class _Counted:
    """While installed, the bytecodes run inside `cls.name` count for `part` (see `count_ops`)."""

    def __init__(self, cls, name: str, part: str, current: list[str], calls: dict[str, int]):
        self.cls, self.name, self.orig = cls, name, cls.__dict__[name]
        self.part, self.current, self.calls = part, current, calls

    def __enter__(self) -> "_Counted":
        orig, part, current, calls = self.orig, self.part, self.current, self.calls

        def counted(*args):
            calls[part] += 1
            outer, current[0] = current[0], part
            try:
                return orig(*args)
            finally:
                current[0] = outer
        setattr(self.cls, self.name, counted)
        return self

    def __exit__(self, *exc) -> None:
        setattr(self.cls, self.name, self.orig)


def _count(fn, current: list[str]) -> dict[str, int]:
    """Run `fn()` with every bytecode it executes counted for the part named in `current[0]`."""
    ops: dict[str, int] = {"load": 0, "tick": 0, "step": 0, "loop": 0}

    def tracer(frame, event, _arg):
        if event == "call":
            frame.f_trace_opcodes = True
            frame.f_trace_lines = False
        elif event == "opcode":
            ops[current[0]] += 1
        return tracer
    outer = sys.gettrace()  # a coverage tool's tracer, say: put back after
    sys.settrace(tracer)
    try:
        fn()
    finally:
        sys.settrace(outer)
    return ops


def ops_tree_run(scenario: str, ticks: int | None = None) -> dict[str, int]:
    """Bytecodes of one tree mission (trace off; at most `ticks` ticks), by part: load (scenario,
    tree, plugins), tick (`Tree.tick`), step (`Simulator.step`), loop (the rest of the run)."""
    from bt_interp.engine.tree import Tree
    reg = make_registry()
    current, calls = ["load"], {"tick": 0, "step": 0}
    out: dict[str, Any] = {}

    def run() -> None:
        out["res"] = run_file(RunOptions(file=TREE, sim=True, scenario=scenario, rate=10.0, ticks=ticks),
                              registry=reg, on_tree=lambda _tree: current.__setitem__(0, "loop"))
    with _Counted(Tree, "tick", "tick", current, calls), _Counted(Simulator, "step", "step", current, calls):
        ops = _count(run, current)
    return {**ops, "ticks": calls["tick"], "steps": calls["step"], "outcome": out["res"].outcome}


def ops_pilot_run(scenario: str, ticks: int | None = None) -> dict[str, int]:
    """The scripted pilot's mission counted as `ops_tree_run` counts the tree's."""
    from bt_interp.backends.sim.pilot import ScriptedPilot
    current, calls = ["load"], {"tick": 0, "step": 0}

    def run() -> None:
        sim = Simulator(load_scenario(scenario), seed=1)
        current[0] = "loop"
        pilot = ScriptedPilot(sim.vehicle)
        limit = sim.time_limit or 7200.0
        n = 0
        while not pilot.done and sim.time < limit - 1e-9 and (ticks is None or n < ticks):  # as `pilot.fly`
            pilot.tick()
            n += 1
            sim.clock.sleep(0.1)
    with _Counted(ScriptedPilot, "tick", "tick", current, calls), _Counted(Simulator, "step", "step", current, calls):
        ops = _count(run, current)
    return {**ops, "ticks": calls["tick"], "steps": calls["step"]}


def print_ops(scenario: str, ticks: int | None) -> None:
    tree, pilot = ops_tree_run(scenario, ticks), ops_pilot_run(scenario, ticks)
    print("# bytecodes executed a tick (sys.settrace opcode events; deterministic: load on the machine does not")
    print("# change them); C work counts as the bytecode that called it; the counting wrappers add a few a call")
    print(f"{'run':28} {'tick':>8} {'step':>8} {'loop':>8} {'total':>8} {'ticks':>7}   (load: whole run)")
    for name, r in (("tree, trace off", tree), ("scripted pilot (no tree)", pilot)):
        n = r["ticks"] or 1
        per = {k: r[k] / n for k in ("tick", "step", "loop")}
        print(f"{name:28} {per['tick']:8.0f} {per['step']:8.0f} {per['loop']:8.0f} {sum(per.values()):8.0f} "
              f"{r['ticks']:7d}   ({r['load']:,})")
    t = (tree["tick"] + tree["step"] + tree["loop"]) / (tree["ticks"] or 1)
    p = (pilot["tick"] + pilot["step"] + pilot["loop"]) / (pilot["ticks"] or 1)
    print(f"bytecodes a tick, pilot / tree: {p / t:.2f}x (the rate ratio if every bytecode cost the same)")


def print_split(scenario: str, repeat: int) -> None:
    rows: dict[str, list[dict[str, float]]] = {"tree, trace on": [], "tree, trace off": [],
                                               "scripted pilot (no tree)": [], "pilot, a tree ticked between": []}
    for _ in range(repeat):  # interleaved, as the rates above
        rows["tree, trace on"].append(split_tree_run(scenario, True))
        rows["tree, trace off"].append(split_tree_run(scenario, False))
        rows["scripted pilot (no tree)"].append(split_pilot_run(scenario))
        rows["pilot, a tree ticked between"].append(split_pilot_run(scenario, tree_between=True))
    print(f"# split of one mission (wall seconds, median of {repeat}; perf_counter around the calls, in process)")
    print("# load: scenario + tree + plugins; tick: Tree.tick (pilot: ScriptedPilot.tick); step: Simulator.step;")
    print("# loop: the rest of the run loop (runner._loop's per-tick work, trace samples and events, the summary)")
    print("# last row: the pilot again, with another simulator's mission tree ticked after each pilot tick (left")
    print("# out of every column): its us/step against the pilot's alone is what a tree's tick costs the step")
    over = timer_overhead()
    print(f"# the timers add {over * 1e6:.2f} us to each timed call: about {2 * over * 1e6:.1f} us a tick of 'loop'")
    cols = ("total", "load", "tick", "step", "loop")
    print(f"{'run':28} " + " ".join(f"{c:>8}" for c in cols) + f" {'us/tick':>8} {'us/step':>8} {'ticks':>7}")
    for name, runs in rows.items():
        med = {c: statistics.median(r[c] for r in runs) for c in (*cols, "ticks", "steps")}
        per_tick = med["tick"] / med["ticks"] * 1e6 if med["ticks"] else 0.0
        per_step = med["step"] / med["steps"] * 1e6 if med["steps"] else 0.0
        print(f"{name:28} " + " ".join(f"{med[c]:8.3f}" for c in cols)
              + f" {per_tick:8.1f} {per_step:8.1f} {int(med['ticks']):7d}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--scenario", default="nominal")
    ap.add_argument("--split", action="store_true",
                    help="also split a mission's time into load, tree ticks, simulator steps and the run loop")
    ap.add_argument("--ops", action="store_true",
                    help="only count the bytecodes each part executes a tick (deterministic; no timing)")
    ap.add_argument("--ticks", type=int, default=None, help="with --ops: at most this many ticks a run")
    args = ap.parse_args(argv)
    if args.ops:
        print_ops(args.scenario, args.ticks)
        return 0
    rows: dict[str, list] = {"tree, trace on": [], "tree, trace off": [], "scripted pilot (no tree)": []}
    outcome = None
    for _ in range(args.repeat):  # interleaved, so load on the machine hits all alike
        st, wall, cpu, outcome = tree_run(args.scenario, True)
        rows["tree, trace on"].append((st / wall, st / cpu))
        st, wall, cpu, _ = tree_run(args.scenario, False)
        rows["tree, trace off"].append((st / wall, st / cpu))
        st, wall, cpu = pilot_run(args.scenario)
        rows["scripted pilot (no tree)"].append((st / wall, st / cpu))
    print(f"# mission_bench: scenario {args.scenario}, 10 Hz tick, median of {args.repeat}; outcome: {outcome}")
    print("# 'cpu' columns: simulated seconds per CPU second of this process (a loaded machine's waits left out)")
    print(f"{'run':28} {'x real time':>12} {'vs pilot':>9} {'cpu x real':>11} {'cpu vs pilot':>13}")
    peer = statistics.median(r[0] for r in rows["scripted pilot (no tree)"])
    peer_cpu = statistics.median(r[1] for r in rows["scripted pilot (no tree)"])
    for name, vals in rows.items():
        m, mc = statistics.median(r[0] for r in vals), statistics.median(r[1] for r in vals)
        print(f"{name:28} {m:12,.0f} {m / peer:8.2f}x {mc:11,.0f} {mc / peer_cpu:12.2f}x")
    on = statistics.median(r[0] for r in rows["tree, trace on"])
    print(f"target: >= 2,000x real time with tracing on: {on:,.0f}x ({'met' if on >= 2000 else 'NOT met'})")
    if args.split:
        print_split(args.scenario, args.repeat)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
