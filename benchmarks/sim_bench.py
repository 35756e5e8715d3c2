"""How fast the simulator steps: simulated seconds per wall second.

Flies a scenario (default: nominal) with the scripted pilot
(`bt_interp.backends.sim.pilot.ScriptedPilot`, ticked at the tree's rate) and
reports, for the best of several repeats:

* sim-steps per wall second for the world alone (pilot ticks excluded from the count,
  not from the time, since a tree ticks too);
* simulated seconds per wall second (the "real-time factor"), with and without
  sampling the vehicle state every tick (what `--trace` does).

The simulator must not dominate a mission run: the target is well over
20,000 steps per wall second (2,000x real time at the default 0.1 s step).

    .venv/bin/python benchmarks/sim_bench.py [--scenario NAME] [--rate 10] [--repeat 5] [--json]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time

from bt_interp.backends.sim import Simulator, load_scenario
from bt_interp.backends.sim.pilot import ScriptedPilot


def fly_once(scenario, rate: float, sample: bool) -> tuple[float, float, int, str]:
    sim = Simulator(scenario)
    pilot = ScriptedPilot(sim.vehicle)
    period = 1.0 / rate
    limit = sim.time_limit or 7200.0
    samples = []
    t0 = time.perf_counter()
    while not pilot.done and sim.time < limit:
        pilot.tick()
        sim.clock.sleep(period)
        if sample:
            samples.append(sim.sample())
    wall = time.perf_counter() - t0
    return wall, sim.time, sim.steps, pilot.phase


def world_only(scenario, seconds: float) -> tuple[float, int]:
    """Step a vehicle on a fixed track (no controller at all)."""
    sim = Simulator(scenario)
    v = sim.vehicle
    wps = sim.world.waypoints
    v.go_to(*wps[-1], depth=sim.mission.get("target_depth", 10.0))
    t0 = time.perf_counter()
    sim.step(seconds)
    return time.perf_counter() - t0, sim.steps


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="nominal")
    ap.add_argument("--rate", type=float, default=10.0, help="pilot tick rate, Hz (simulated)")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    args = ap.parse_args(argv)
    scenario = load_scenario(args.scenario)

    rows = {}
    best = min(world_only(scenario, 1800.0) for _ in range(args.repeat))
    rows["world only"] = {"wall_s": best[0], "sim_s": best[1] * scenario.data.get("step", 0.1),
                          "steps": best[1]}
    for label, sample in (("pilot", False), ("pilot + samples", True)):
        runs = [fly_once(scenario, args.rate, sample) for _ in range(args.repeat)]
        wall, sim_s, steps, phase = min(runs)
        rows[label] = {"wall_s": wall, "sim_s": sim_s, "steps": steps, "outcome": phase}
    for r in rows.values():
        r["steps_per_s"] = r["steps"] / r["wall_s"]
        r["realtime_x"] = r["sim_s"] / r["wall_s"]

    if args.json:
        print(json.dumps({"scenario": args.scenario, "rate_hz": args.rate, "python": platform.python_version(),
                          "results": rows}, indent=2))
        return 0
    print(f"simulator benchmark: scenario {args.scenario}, pilot at {args.rate:g} Hz, "
          f"best of {args.repeat}, Python {platform.python_version()}")
    print(f"{'':18s} {'sim s':>8s} {'wall s':>8s} {'steps/s':>10s} {'sim s / wall s':>15s}  outcome")
    for label, r in rows.items():
        print(f"{label:18s} {r['sim_s']:8.0f} {r['wall_s']:8.3f} {r['steps_per_s']:10.0f} "
              f"{r['realtime_x']:14.0f}x  {r.get('outcome', '')}")
    ok = rows["pilot + samples"]["steps_per_s"] > 20_000
    print("target (> 20,000 steps/s with the pilot and sampling): " + ("met" if ok else "NOT met"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
