"""Soak: long use in one process leaks nothing, and an interrupted campaign loses nothing.

Three parts, all measured in this one invocation:

* **missions**: N consecutive nominal missions of the paper's tree (trees/auv_mission.xml on
  scenarios/nominal, each with its own seed) through the public API (`bt_interp.run.runner.run_file`
  with one registry), resident memory (RSS) and open file descriptors after the first mission
  and after the last: no growth beyond noise;
* **long mission**: one survey of 24 simulated hours (a lawnmower over a 2 km box that never
  completes, a battery that lasts, ended by the time limit), RSS and fds at its start and end;
* **campaign**: a campaign of R runs (the small test mission, Monte-Carlo currents) flown once
  uninterrupted, then again interrupted three times (SIGINT, SIGTERM, SIGKILL of the
  coordinator, each after more rows are on disk) and resumed: the rows must be exactly the
  uninterrupted run's (every column but wall time).

    .venv/bin/python benchmarks/soak_bench.py [--missions 1000] [--hours 24] [--campaign-runs 500] [--json]

These are benchmarks, not tests (the default takes ten to twenty minutes on 2 busy cores; the
CI tests fly a handful of runs, see tests/test_campaign_resume.py).  Memory is RSS from
/proc (Linux).
"""

from __future__ import annotations

import argparse
import copy
import csv
import gc
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from bt_interp.backends.sim import load_scenario  # noqa: E402
from bt_interp.run.runner import RunObserver, RunOptions, make_registry, run_file  # noqa: E402

TREE = str(REPO / "trees" / "auv_mission.xml")
MINI = REPO / "tests" / "data" / "campaign"


def rss_mb() -> float:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def fds() -> int:
    return len(os.listdir("/proc/self/fd"))


def missions(n: int) -> dict:
    reg = make_registry()
    samples = []
    outcomes: dict[str, int] = {}
    t0 = time.perf_counter()
    for i in range(n):
        res = run_file(RunOptions(file=TREE, sim=True, seed=1000 + i), registry=reg)
        if res.signal:                      # run_file returns on a signal: the benchmark stops with it
            raise SystemExit(res.exit_code)
        outcomes[res.outcome] = outcomes.get(res.outcome, 0) + 1
        if i == 0 or (i + 1) % max(1, n // 10) == 0 or i == n - 1:
            gc.collect()
            samples.append((i + 1, round(rss_mb(), 1), fds()))
    wall = time.perf_counter() - t0
    first, last = samples[0], samples[-1]
    warm = samples[1] if len(samples) > 2 else first      # after a tenth of the missions: caches, arenas
    return {"missions": n, "outcomes": outcomes, "wall_s": round(wall, 1), "samples": samples,
            "rss_first_mb": first[1], "rss_warm_mb": warm[1], "warm_after": warm[0], "rss_last_mb": last[1],
            "rss_growth_after_warmup_mb": round(last[1] - warm[1], 1), "fds_first": first[2], "fds_last": last[2]}


def long_mission(hours: float) -> dict:
    sc = load_scenario("nominal")
    data = copy.deepcopy(sc.as_dict() if hasattr(sc, "as_dict") else dict(sc))
    data["time_limit"] = hours * 3600.0
    data["vehicle"]["battery"]["capacity_wh"] = 1e6            # a battery that outlasts the day
    data["mission"]["survey"] = {"lawnmower": {"origin": [100, -1000], "length": 2000, "width": 2000,
                                               "spacing": 10, "heading": 0}}
    data["world"]["bathymetry"] = {"depth": 60}
    data["messages"] = [m for m in data["messages"] if m["kind"] != "waypoints"]
    samples = []
    state = {"next": 0.0}

    def on_tick(tree, status):
        now = tree.clock.now()
        if now >= state["next"]:
            samples.append((round(now / 3600.0, 2), round(rss_mb(), 1), fds()))
            state["next"] = now + 3600.0

    gc.collect()
    start = (round(rss_mb(), 1), fds())
    t0 = time.perf_counter()
    class Hourly(RunObserver):
        def on_tick(self, tree, status):
            on_tick(tree, status)

    res = run_file(RunOptions(file=TREE, sim=True, scenario_data=data, seed=7), observer=Hourly())
    if res.signal:
        raise SystemExit(res.exit_code)
    wall = time.perf_counter() - t0
    gc.collect()
    end = (round(rss_mb(), 1), fds())
    return {"sim_hours": round(res.sim_time / 3600.0, 2), "outcome": res.outcome, "ticks": res.ticks,
            "wall_s": round(wall, 1), "speed_x_realtime": round(res.sim_time / wall), "rss_start_mb": start[0],
            "rss_end_mb": end[0], "rss_growth_mb": round(end[0] - start[0], 1), "fds_start": start[1],
            "fds_end": end[1], "hourly": samples}


PLAN = f"""\
name: soak
base: {MINI / 'mini.yaml'}
seed: 11
limits: {{sim_time: 400, wall_time: 60}}
samples:
  count: {{n}}
  vary:
    world.current.north: {{uniform: [-0.1, 0.1]}}
    world.current.east: {{uniform: [-0.1, 0.1]}}
properties: [finalises_without_fault, no_plugin_error, stays_near_ship]
"""


def _rows(out: Path) -> list[dict]:
    with open(out / "runs.csv", newline="") as fh:
        rows = [{k: v for k, v in r.items() if k != "wall_time"} for r in csv.DictReader(fh)]
    return sorted(rows, key=lambda r: r["run_id"])


def _count(out: Path) -> int:
    try:
        return max(0, (out / "runs.csv").read_text().count("\n") - 1)
    except OSError:
        return 0


def _default_signals() -> None:
    """In the child: SIGINT as in a terminal (a background job inherits it ignored, and btrun keeps
    an inherited ignore)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def campaign(n: int, jobs: int) -> dict:
    tmp = Path(tempfile.mkdtemp(prefix="soak-"))
    plan = tmp / "plan.yaml"
    plan.write_text(PLAN.replace("{n}", str(n)))
    cmd = [sys.executable, "-m", "bt_interp.cli", "campaign", str(MINI / "mini_mission.xml"), "--plan", str(plan),
           "--plugin", str(MINI / "mini_auv.py"), "--no-default-plugins", "-j", str(jobs)]
    t0 = time.perf_counter()
    ref = subprocess.run(cmd + ["-o", str(tmp / "ref")], capture_output=True, text=True)
    ref_wall = time.perf_counter() - t0
    if ref.returncode not in (0, 1):
        raise SystemExit(f"the reference campaign failed (exit {ref.returncode}):\n{ref.stderr}")
    out = tmp / "interrupted"
    stages = []
    for sig, share in ((signal.SIGINT, 0.2), (signal.SIGTERM, 0.5), (signal.SIGKILL, 0.8)):
        before = _count(out)
        p = subprocess.Popen(cmd + ["-o", str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                             preexec_fn=_default_signals)
        while p.poll() is None and _count(out) < int(share * n):
            time.sleep(0.02)
        p.send_signal(sig)
        err = p.communicate()[1]
        stages.append({"signal": signal.Signals(sig).name, "rows_before": before, "rows_after": _count(out),
                       "exit": p.returncode, "traceback": "Traceback" in err or "BrokenPipe" in err})
    final = subprocess.run(cmd + ["-o", str(out)], capture_output=True, text=True)
    same = _rows(out) == _rows(tmp / "ref")
    final_rows = _count(out)
    import shutil
    shutil.rmtree(tmp, ignore_errors=True)
    return {"runs": n, "jobs": jobs, "reference_exit": ref.returncode, "reference_wall_s": round(ref_wall, 1),
            "stages": stages, "final_exit": final.returncode, "final_rows": final_rows,
            "rows_equal_uninterrupted": same}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--missions", type=int, default=1000)
    ap.add_argument("--hours", type=float, default=24.0)
    ap.add_argument("--campaign-runs", type=int, default=500)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    out: dict = {}
    if a.missions:
        out["missions"] = missions(a.missions)
    if a.hours:
        out["long_mission"] = long_mission(a.hours)
    if a.campaign_runs:
        out["campaign"] = campaign(a.campaign_runs, a.jobs)
    if a.json:
        print(json.dumps(out, indent=2))
        return 0
    if "missions" in out:
        m = out["missions"]
        print(f"{m['missions']} nominal missions in one process ({m['wall_s']} s): outcomes {m['outcomes']}")
        print(f"  RSS after the first {m['rss_first_mb']} MB, after {m['warm_after']} (warm) {m['rss_warm_mb']} MB, "
              f"after the last {m['rss_last_mb']} MB (growth after warm-up {m['rss_growth_after_warmup_mb']:+} MB); "
              f"fds {m['fds_first']} -> {m['fds_last']}")
        print("  (missions, RSS MB, fds): " + ", ".join(str(s) for s in m["samples"]))
    if "long_mission" in out:
        lm = out["long_mission"]
        print(f"one {lm['sim_hours']} h simulated survey: {lm['outcome']}, {lm['ticks']:,} ticks in {lm['wall_s']} s "
              f"({lm['speed_x_realtime']:,}x real time)")
        print(f"  RSS {lm['rss_start_mb']} -> {lm['rss_end_mb']} MB (growth {lm['rss_growth_mb']:+} MB); "
              f"fds {lm['fds_start']} -> {lm['fds_end']}")
    if "campaign" in out:
        c = out["campaign"]
        print(f"campaign of {c['runs']} runs, -j {c['jobs']}: uninterrupted in {c['reference_wall_s']} s "
              f"(exit {c['reference_exit']})")
        for s in c["stages"]:
            print(f"  {s['signal']:<8} after {s['rows_after'] - s['rows_before']} more rows: exit {s['exit']}, "
                  f"{s['rows_after']} rows on disk, traceback printed: {s['traceback']}")
        print(f"  resumed: exit {c['final_exit']}, {c['final_rows']} rows; identical to the uninterrupted run: "
              f"{c['rows_equal_uninterrupted']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
