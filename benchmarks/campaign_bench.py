"""Campaign throughput: runs per minute on 1 and 2 local workers and on a local Dask cluster.

Flies N nominal missions of the paper's tree (trees/auv_mission.xml on scenarios/nominal,
each with its own seeded current) and reports, all measured in this one invocation:

* the nominal run's wall time flown in this process (no executor at all);
* runs per minute for the local worker pool with 1 and 2 processes, and the speed-up
  (target: >= 1.8x from 1 to 2 workers, on a machine with 2 free cores);
* runs per minute on a Dask LocalCluster with 1 and 2 worker processes (cluster start-up
  not counted: a cluster is started once per campaign; both executors are warmed with one run per worker), and Dask's per-run overhead against
  the local pool with the same number of workers, as a share of a nominal run
  (target: < 5%).

    .venv/bin/python benchmarks/campaign_bench.py [--runs 12] [--tree trees/auv_mission.xml] [--json]

The default takes about a minute and a half on 2 cores.  Other work on the machine shows
up directly in the numbers: compare ratios from one invocation, not across invocations.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from bt_interp.campaign.execute import LocalPool, dask_client, fly, run_dask  # noqa: E402
from bt_interp.campaign.plan import load_plan  # noqa: E402
from bt_interp.campaign.run import _task  # noqa: E402

PLAN = """\
name: bench
base: nominal
seed: 1
limits: {{sim_time: 5400, wall_time: 300}}
samples:
  count: {n}
  vary:
    world.current.north: {{uniform: [-0.05, 0.05]}}
properties: [finalises_without_fault, no_plugin_error]
"""


def timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=12, help="runs per configuration (default 12)")
    ap.add_argument("--tree", default=str(REPO / "trees" / "auv_mission.xml"))
    ap.add_argument("--no-dask", action="store_true")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)

    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "bench.yaml"
        p.write_text(PLAN.format(n=args.runs))
        plan = load_plan(p)
    tree = str(Path(args.tree).resolve())
    tasks = [_task(r, tree, (), True, None, plan) for r in plan.expand()]
    n = len(tasks)
    out: dict = {"runs": n, "tree": os.path.relpath(tree, REPO), "cpus": os.cpu_count()}

    fly(tasks[0])  # warm the registry and imports of this process
    inline_rows = []
    out["inline_s"] = timed(lambda: inline_rows.extend(fly(t) for t in tasks))
    assert all(r["status"] == "ok" and r["outcome"] == "mission finalised" for r in inline_rows), \
        [r["reason"] for r in inline_rows]
    nominal = out["inline_s"] / n
    out["nominal_run_s"] = nominal

    for j in (1, 2):
        with LocalPool(j) as pool:
            list(pool.run(tasks[:j]))                     # warm each worker's registry
            rows = []
            out[f"local{j}_s"] = timed(lambda: rows.extend(pool.run(tasks)))
            assert len(rows) == n and all(r["status"] == "ok" for r in rows)

    if not args.no_dask:
        for w in (1, 2):
            client, cluster = dask_client(f"local:{w}")
            try:
                client.run(lambda: __import__("bt_interp.campaign.execute"))
                list(run_dask(tasks[:w], client))          # warm each worker's registry
                rows: list = []
                out[f"dask{w}_s"] = timed(lambda: rows.extend(run_dask(tasks, client)))
                assert len(rows) == n and all(r["status"] == "ok" for r in rows)
            finally:
                client.close()
                cluster.close()

    per_min = {k[:-2]: 60.0 * n / v for k, v in out.items() if k.endswith("_s") and k != "nominal_run_s"}
    out["runs_per_min"] = per_min
    out["speedup_local_1_to_2"] = out["local1_s"] / out["local2_s"]
    if "dask1_s" in out:
        out["speedup_dask_1_to_2"] = out["dask1_s"] / out["dask2_s"]
        # extra wall time per run that Dask costs over the local pool, as a share of a nominal run
        out["dask_overhead_1"] = (out["dask1_s"] - out["local1_s"]) / n / nominal
        out["dask_overhead_2"] = (out["dask2_s"] - out["local2_s"]) * 2 / n / nominal
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"campaign benchmark: {n} nominal runs of {out['tree']} per configuration, {out['cpus']} CPUs")
    print(f"  nominal run, in process     {nominal:8.3f} s")
    for k, v in per_min.items():
        print(f"  {k:<28}{v:8.1f} runs/min   ({out[k + '_s']:.1f} s)")
    print(f"  speed-up local 1 -> 2       {out['speedup_local_1_to_2']:8.2f}x   (target >= 1.8x)")
    if "dask1_s" in out:
        print(f"  speed-up Dask 1 -> 2        {out['speedup_dask_1_to_2']:8.2f}x")
        print(f"  Dask overhead per run, 1 w  {100 * out['dask_overhead_1']:+8.1f} % of a nominal run (target < 5%)")
        print(f"  Dask overhead per run, 2 w  {100 * out['dask_overhead_2']:+8.1f} % of a nominal run (target < 5%)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
