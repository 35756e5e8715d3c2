"""Simulated seconds per wall second for the paper's nominal mission (issue 5's target:
at least 2,000x real time at a 10 Hz tick, tracing on), measured in one run with and without
the JSON Lines trace, and the simulator alone with its scripted pilot as the peer.

    python benchmarks/mission_bench.py [--repeat N] [--scenario NAME]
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

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bt_interp.backends.sim import Simulator, load_scenario  # noqa: E402
from bt_interp.backends.sim.pilot import fly  # noqa: E402
from bt_interp.runner import RunOptions, make_registry, run_file  # noqa: E402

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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--scenario", default="nominal")
    args = ap.parse_args(argv)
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
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
