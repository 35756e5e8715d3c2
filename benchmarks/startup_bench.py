"""Start-up: what a user waits for, a whole `btrun` process, against the imports any such tool pays.

    python benchmarks/startup_bench.py [--runs N] [--tree FILE] [--no-compile] [--json out.json]

Timed, whole processes started in turn (A B V A B V ...), each ratio taken against the B of its
own round so that a machine whose speed drifts during the run still gives a fair ratio:
  A  btrun trees/auv_mission.xml --sim --ticks 1 --quiet   start, plugins, scenario, load, one tick,
                                                         the summary, the interpreter's exit
  B  python -c "import lxml.etree, yaml, click"           the peer: the libraries btrun is built on
  V  btrun validate trees/auv_mission.xml                 the CI / pre-commit path: one file checked
Wall seconds (the clock around each child, from its start to its reaping: what a user waits for)
and CPU seconds (user + system, the kernel's accounting of each child).  The target is judged on
the median of the pairs' wall ratios, A within 2x of B (issue 26: "measured from outside"); the
CPU ratio is printed beside it (on a loaded machine it moves less).

Before timing, the bytecode of the package and of the checkout's plugins/ is written
(`compileall`, as `pip install` of a wheel does; the wheel carries plugins/auv.py inside
bt_interp/plugins/): with an editable install under PYTHONDONTWRITEBYTECODE every run would
otherwise compile them from source (plugins/auv.py alone: ~25 ms), a cost no installed user
pays.  --no-compile skips it.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PEER_CODE = "import lxml.etree, yaml, click"
PEER = [sys.executable, "-c", PEER_CODE]


def btrun_command(tree: str) -> list[str]:
    exe = Path(sys.executable).with_name("btrun")
    btrun = str(exe) if exe.exists() else shutil.which("btrun")
    if btrun is None:
        raise SystemExit("btrun is not installed in this environment (pip install -e .)")
    return [btrun, tree, "--sim", "--ticks", "1", "--quiet"]


def validate_command(tree: str) -> list[str]:
    return [btrun_command(tree)[0], "validate", tree]


def run_once(cmd: list[str]) -> tuple[float, float, int, bytes]:
    """(cpu seconds, wall seconds, exit code, output) of one whole process."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                            cwd=ROOT)
    out = proc.stdout.read() if proc.stdout else b""
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.stdout:
        proc.stdout.close()
    return usage.ru_utime + usage.ru_stime, wall, proc.returncode, out


def measure(a: list[str], b: list[str], runs: int, warmup: int = 1,
            others: dict[str, list[str]] | None = None) -> dict:
    """A against B, and each of `others` (name: command, exit 0 expected) against the same B:
    the keys of A's figures are btrun_*, ratio_*; an other's are <name>_cpu_s, ratio_<name>_cpu..."""
    others = others or {}
    for _ in range(warmup):
        run_once(a), run_once(b)
        for cmd in others.values():
            run_once(cmd)
    rows = []
    extra: dict[str, list[tuple[float, float]]] = {name: [] for name in others}
    for _ in range(runs):
        ra, rb = run_once(a), run_once(b)
        if ra[2] not in (0, 1) or b"outcome:" not in ra[3]:
            raise SystemExit(f"btrun failed (exit {ra[2]}):\n{ra[3].decode(errors='replace')}")
        if rb[2] != 0:
            raise SystemExit(f"the peer failed (exit {rb[2]}):\n{rb[3].decode(errors='replace')}")
        rows.append((ra[0], ra[1], rb[0], rb[1]))
        for name, cmd in others.items():
            ro = run_once(cmd)
            if ro[2] != 0:
                raise SystemExit(f"{' '.join(cmd)} failed (exit {ro[2]}):\n{ro[3].decode(errors='replace')}")
            extra[name].append((ro[0] / rb[0], ro[1] / rb[1], ro[0], ro[1]))
    med = statistics.median
    res = {"runs": runs,
           "btrun_cpu_s": med(r[0] for r in rows), "btrun_wall_s": med(r[1] for r in rows),
           "peer_cpu_s": med(r[2] for r in rows), "peer_wall_s": med(r[3] for r in rows),
           "ratio_cpu": med(r[0] / r[2] for r in rows), "ratio_wall": med(r[1] / r[3] for r in rows),
           "ratio_cpu_min": min(r[0] / r[2] for r in rows), "ratio_cpu_max": max(r[0] / r[2] for r in rows),
           "ratio_wall_min": min(r[1] / r[3] for r in rows), "ratio_wall_max": max(r[1] / r[3] for r in rows)}
    for name, got in extra.items():
        res.update({f"{name}_cpu_s": med(g[2] for g in got), f"{name}_wall_s": med(g[3] for g in got),
                    f"ratio_{name}_cpu": med(g[0] for g in got), f"ratio_{name}_wall": med(g[1] for g in got),
                    f"ratio_{name}_cpu_min": min(g[0] for g in got),
                    f"ratio_{name}_cpu_max": max(g[0] for g in got),
                    f"ratio_{name}_wall_min": min(g[1] for g in got),
                    f"ratio_{name}_wall_max": max(g[1] for g in got)})
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=15)
    ap.add_argument("--tree", default="trees/auv_mission.xml")
    ap.add_argument("--no-compile", action="store_true", help="do not write the package's bytecode first")
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)
    if not args.no_compile:
        folders = [str(ROOT / f) for f in ("bt_interp", "plugins") if (ROOT / f).is_dir()]
        subprocess.run([sys.executable, "-m", "compileall", "-q", *folders], check=True,
                       stdout=subprocess.DEVNULL)
    a = btrun_command(args.tree)
    v = validate_command(args.tree)
    res = measure(a, PEER, args.runs, others={"validate": v})
    print(f"start-up, {args.runs} rounds, medians (whole processes, measured from outside)")
    rows = (("A", " ".join(["btrun"] + a[1:]), "btrun"), ("B", f'python -c "{PEER_CODE}"', "peer"),
            ("V", " ".join(["btrun"] + v[1:]), "validate"))
    for tag, shown, key in rows:
        print(f"  {tag}  {shown:52s} wall {res[key + '_wall_s'] * 1000:7.1f} ms   "
              f"cpu {res[key + '_cpu_s'] * 1000:7.1f} ms")
    print(f"  A/B wall {res['ratio_wall']:.2f}x (rounds {res['ratio_wall_min']:.2f}-{res['ratio_wall_max']:.2f}), "
          f"cpu {res['ratio_cpu']:.2f}x (rounds {res['ratio_cpu_min']:.2f}-{res['ratio_cpu_max']:.2f})   "
          f"target wall <= 2.0x: {'met' if res['ratio_wall'] <= 2.0 else 'NOT met'}")
    print(f"  V/B wall {res['ratio_validate_wall']:.2f}x (rounds {res['ratio_validate_wall_min']:.2f}-"
          f"{res['ratio_validate_wall_max']:.2f}), cpu {res['ratio_validate_cpu']:.2f}x")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
