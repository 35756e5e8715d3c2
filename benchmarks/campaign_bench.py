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

And, first, the shipped plan through the real CLI (issue 17):

* `btrun campaign TREE --plan campaigns/faults.yaml -j 1` and `-j 2` (56 runs each, a fresh
  results folder each time), timed as whole processes: runs per second for each;
* the same runs flown one after another in this process by the campaign's own run function
  (`campaign.execute.fly`: the mission, its trace and the property checks; no CLI, worker or
  results folder), and the CLI's per-run overhead at -j 1 against it, in wall and CPU time;
* the machine's idle-core check: idle cores from /proc/stat for a second before the timed
  runs, and during each run the CPU that other processes used (the machine's busy time minus
  the CPU of the btrun process and its workers, from `wait4`).  The -j 1 -> -j 2 speed-up is
  reported only when two cores were idle (>= 1.8 idle before, others <= 0.2 cores during both
  runs); otherwise the benchmark says it could not be measured, and why.  The same check
  gates the local-pool and Dask speed-ups below.

    .venv/bin/python benchmarks/campaign_bench.py [--runs 12] [--tree trees/auv_mission.xml] [--json]
    .venv/bin/python benchmarks/campaign_bench.py --shipped-only [--plan campaigns/faults.yaml]

The default takes about three minutes on 2 cores (`--shipped-only` about one and a half).
Other work on the machine shows up directly in the numbers: compare ratios from one
invocation, not across invocations.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import threading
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


#: the speed-up from 1 to 2 workers means something only when two cores are free for it
IDLE_NEEDED = 1.8
OTHERS_ALLOWED = 0.2


def cpu_jiffies() -> tuple[int, int]:
    """(busy, total) clock ticks of all CPUs since boot, from /proc/stat."""
    with open("/proc/stat") as f:
        fields = [int(v) for v in f.readline().split()[1:]]
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0)  # idle + iowait
    total = sum(fields[:8])  # guest time is already in user
    return total - idle, total


def idle_cores(seconds: float = 1.0) -> float:
    """How many cores were idle, on average, over the next `seconds`."""
    b0, t0 = cpu_jiffies()
    time.sleep(seconds)
    b1, t1 = cpu_jiffies()
    return (os.cpu_count() or 1) * (1 - (b1 - b0) / max(1, t1 - t0))


def _proc_cpu() -> dict[int, tuple[int, float]]:
    """Every process: pid -> (parent pid, CPU seconds it used so far itself: user + system)."""
    hz = os.sysconf("SC_CLK_TCK")
    out = {}
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open(f"/proc/{d}/stat") as f:
                rest = f.read().rsplit(")", 1)[1].split()
        except OSError:  # gone meanwhile
            continue
        # after the command: state ppid ... utime, stime (fields 14 and 15 of proc(5))
        out[int(d)] = (int(rest[1]), (int(rest[11]) + int(rest[12])) / hz)
    return out


def _tree_cpu(root: int, seen: dict[int, float]) -> None:
    """Record the CPU used so far by `root` and all its descendants (the most seen per pid)."""
    procs = _proc_cpu()
    kids: dict[int, list[int]] = {}
    for pid, (ppid, _) in procs.items():
        kids.setdefault(ppid, []).append(pid)
    stack = [root]
    while stack:
        pid = stack.pop()
        if pid in procs:
            seen[pid] = max(seen.get(pid, 0.0), procs[pid][1])
        stack.extend(kids.get(pid, ()))


def run_cli(cmd: list[str]) -> dict:
    """Run `cmd` as a child; its wall time, the CPU of it and its workers (each process's own time,
    sampled from /proc every 0.2 s: forkserver workers are not reaped by the child, so `wait4`
    does not count them; the last 0.2 s of each may be missed) and the CPU other processes used
    meanwhile, in cores (an over-estimate by that much, so the idle check errs on "busy")."""
    b0, j0 = cpu_jiffies()
    self0 = time.process_time()
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    seen: dict[int, float] = {}
    err: list[bytes] = []
    reader = threading.Thread(target=lambda: err.append(proc.stderr.read()), daemon=True)
    reader.start()
    while proc.poll() is None:
        _tree_cpu(proc.pid, seen)
        time.sleep(0.2)
    wall = time.perf_counter() - t0
    b1, j1 = cpu_jiffies()
    reader.join()
    proc.stderr.close()
    cores = os.cpu_count() or 1
    busy = cores * (b1 - b0) / max(1, j1 - j0)  # cores busy on average, everyone
    ours = sum(seen.values()) + (time.process_time() - self0)  # + this process's sampling
    return {"wall_s": wall, "cpu_s": ours, "returncode": proc.returncode, "busy_cores": busy,
            "others_cores": max(0.0, busy - ours / wall),
            "stderr": b"".join(err).decode(errors="replace")[-2000:]}


def speedup_verdict(idle_before: float, others: list[float]) -> str | None:
    """None when two cores were idle for the measurement; otherwise why the speed-up means nothing."""
    why = []
    if idle_before < IDLE_NEEDED:
        why.append(f"only {idle_before:.2f} cores were idle before the runs (needed {IDLE_NEEDED})")
    busy = [o for o in others if o > OTHERS_ALLOWED]
    if busy:
        why.append(f"other processes used {max(busy):.2f} cores during a timed run (allowed {OTHERS_ALLOWED})")
    if not why:
        return None
    return "; ".join(why) + f"; load average {os.getloadavg()[0]:.2f}"


def shipped(args, out: dict) -> None:
    """The shipped plan through `btrun campaign`, at -j 1 and -j 2, and flown bare in this process."""
    plan = load_plan(Path(args.plan))
    tree = str(Path(args.tree).resolve())
    tasks = [_task(r, tree, (), True, None, plan) for r in plan.expand()]
    n = len(tasks)
    btrun = str(Path(sys.executable).with_name("btrun"))
    sh: dict = {"plan": os.path.relpath(str(Path(args.plan).resolve()), REPO), "runs": n}
    fly(tasks[0])  # imports and the registry of this process, as a worker warms its own
    rows: list = []
    c0 = time.process_time()
    sh["bare_s"] = timed(lambda: rows.extend(fly(t) for t in tasks))
    sh["bare_cpu_s"] = time.process_time() - c0
    assert all(r["status"] == "ok" for r in rows), [r.get("reason") for r in rows if r["status"] != "ok"]
    sh["idle_cores_before"] = idle_cores()
    for j in (1, 2):
        with tempfile.TemporaryDirectory() as tmp:
            res = run_cli([btrun, "campaign", tree, "--plan", args.plan, "-j", str(j), "-o", tmp, "--fresh"])
            done = sum(1 for _ in open(Path(tmp) / "runs.csv")) - 1 if (Path(tmp) / "runs.csv").exists() else 0
        if res["returncode"] not in (0, 1) or done != n:
            raise SystemExit(f"btrun campaign -j {j} failed (exit {res['returncode']}, {done} of {n} rows):\n"
                             f"{res['stderr']}")
        res.pop("stderr")
        sh[f"j{j}"] = res
    sh["runs_per_s"] = {f"j{j}": n / sh[f"j{j}"]["wall_s"] for j in (1, 2)}
    sh["bare_runs_per_s"] = n / sh["bare_s"]
    bare_run = sh["bare_s"] / n
    sh["overhead_per_run_s"] = sh["j1"]["wall_s"] / n - bare_run
    sh["overhead_share"] = sh["overhead_per_run_s"] / bare_run
    # the same in CPU time (the CLI process, its workers), which other load moves less
    sh["overhead_cpu_per_run_s"] = (sh["j1"]["cpu_s"] - sh["bare_cpu_s"]) / n
    sh["overhead_cpu_share"] = sh["overhead_cpu_per_run_s"] / (sh["bare_cpu_s"] / n)
    why = speedup_verdict(sh["idle_cores_before"], [sh["j1"]["others_cores"], sh["j2"]["others_cores"]])
    sh["speedup_1_to_2"] = sh["j1"]["wall_s"] / sh["j2"]["wall_s"] if why is None else None
    sh["speedup_not_measured"] = why
    out["shipped"] = sh


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=12, help="runs per configuration (default 12)")
    ap.add_argument("--tree", default=str(REPO / "trees" / "auv_mission.xml"))
    ap.add_argument("--plan", default=str(REPO / "campaigns" / "faults.yaml"),
                    help="the shipped plan flown through `btrun campaign` (default campaigns/faults.yaml)")
    ap.add_argument("--shipped-only", action="store_true", help="only the shipped plan through the CLI")
    ap.add_argument("--no-dask", action="store_true")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    out: dict = {"cpus": os.cpu_count()}
    shipped(args, out)
    if args.shipped_only:
        return report(out, args.json)

    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "bench.yaml"
        p.write_text(PLAN.format(n=args.runs))
        plan = load_plan(p)
    tree = str(Path(args.tree).resolve())
    tasks = [_task(r, tree, (), True, None, plan) for r in plan.expand()]
    n = len(tasks)
    out.update({"runs": n, "tree": os.path.relpath(tree, REPO)})
    out["idle_cores_before"] = idle_cores()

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
    # the idle-core check before the timed section gates these speed-ups too
    out["speedup_not_measured"] = speedup_verdict(out["idle_cores_before"], [])
    out["speedup_local_1_to_2"] = out["local1_s"] / out["local2_s"]
    if "dask1_s" in out:
        out["speedup_dask_1_to_2"] = out["dask1_s"] / out["dask2_s"]
        # extra wall time per run that Dask costs over the local pool, as a share of a nominal run
        out["dask_overhead_1"] = (out["dask1_s"] - out["local1_s"]) / n / nominal
        out["dask_overhead_2"] = (out["dask2_s"] - out["local2_s"]) * 2 / n / nominal
    return report(out, args.json)


def report(out: dict, as_json: bool) -> int:
    if as_json:
        print(json.dumps(out, indent=2))
        return 0
    sh = out["shipped"]
    print(f"shipped plan {sh['plan']} through btrun campaign: {sh['runs']} runs, {out['cpus']} CPUs, "
          f"{sh['idle_cores_before']:.2f} cores idle before")
    print(f"  bare, in this process       {sh['bare_runs_per_s']:8.2f} runs/s   ({sh['bare_s']:.1f} s; "
          f"CPU {sh['bare_cpu_s']:.1f} s)")
    for j in (1, 2):
        r = sh[f"j{j}"]
        print(f"  btrun campaign -j {j}         {sh['runs_per_s'][f'j{j}']:8.2f} runs/s   ({r['wall_s']:.1f} s; "
              f"CPU {r['cpu_s']:.1f} s; other processes {r['others_cores']:.2f} cores)")
    print(f"  overhead per run at -j 1    {1e3 * sh['overhead_per_run_s']:+8.1f} ms       "
          f"({100 * sh['overhead_share']:+.1f} % of a bare run); in CPU "
          f"{1e3 * sh['overhead_cpu_per_run_s']:+.1f} ms ({100 * sh['overhead_cpu_share']:+.1f} %)")
    if sh["speedup_1_to_2"] is not None:
        print(f"  speed-up -j 1 -> -j 2       {sh['speedup_1_to_2']:8.2f}x   (two cores idle)")
    else:
        print(f"  speed-up -j 1 -> -j 2: could not be measured: {sh['speedup_not_measured']}")
    if "runs" not in out:
        return 0
    n, nominal = out["runs"], out["nominal_run_s"]
    print(f"campaign benchmark: {n} nominal runs of {out['tree']} per configuration, {out['cpus']} CPUs")
    print(f"  nominal run, in process     {nominal:8.3f} s")
    for k, v in out["runs_per_min"].items():
        print(f"  {k:<28}{v:8.1f} runs/min   ({out[k + '_s']:.1f} s)")
    gate = out["speedup_not_measured"]
    if gate is None:
        print(f"  speed-up local 1 -> 2       {out['speedup_local_1_to_2']:8.2f}x   (target >= 1.8x)")
        if "dask1_s" in out:
            print(f"  speed-up Dask 1 -> 2        {out['speedup_dask_1_to_2']:8.2f}x")
    else:
        print(f"  speed-ups 1 -> 2 workers: could not be measured: {gate}")
    if "dask1_s" in out:
        print(f"  Dask overhead per run, 1 w  {100 * out['dask_overhead_1']:+8.1f} % of a nominal run (target < 5%)")
        print(f"  Dask overhead per run, 2 w  {100 * out['dask_overhead_2']:+8.1f} % of a nominal run (target < 5%)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
