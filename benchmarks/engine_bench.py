"""The tick engine on big and deep trees: code generation time, tick time per node, frame-stack cost.

    python benchmarks/engine_bench.py [--sizes 1000 10000 100000] [--shape chain|wide ...]

The trees are scale_bench.py's: "chain" (a chain of 100 SubTree levels, 200 node levels deep at 1k
nodes and more, each level a Sequence of leaves ending in the next level's SubTree) and "wide" (a
Sequence over n-1 AlwaysSuccess leaves). Each case runs in a fresh process, in CPU time
(`time.process_time`, so a shared machine's waiting is left out):

* codegen: `Tree.specialise()` (what the fast path costs before a tree's first tick), on the first
  tree of the shape in the process and again on a second one (its shapes' code cached);
* tick: ns per node a tick, the median of 7 rounds;
* the rounds' system time and minor page faults: CPython maps and unmaps a 16 KiB frame-stack chunk
  every time calls cross a chunk boundary, which a deep tree with a Python frame per level pays on
  every call made at that depth.

bt_interp only (scale_bench.py has BT.CPP beside it); run it with PYTHONPATH at another checkout for
a before/after pair.
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import scale_bench  # noqa: E402

SIZES = (1_000, 10_000, 100_000)
SHAPES = ("chain", "wide")


def child(shape: str, n: int, rounds: int) -> dict:
    import bt_interp

    text = scale_bench.MAKERS[shape](n).text
    reg = bt_interp.Registry()
    codegen = []
    tree = None
    for _ in range(2):
        tree = bt_interp.loads(text, registry=reg, clock=bt_interp.ManualClock())
        t0 = time.process_time()
        tree.specialise()  # (what the first tick would do)
        codegen.append((time.process_time() - t0) * 1e3)
        tree.tick()
    assert tree is not None
    tree.tick()
    reps = max(3, 200_000 // n)
    before = resource.getrusage(resource.RUSAGE_SELF)
    per_node = []
    for _ in range(rounds):
        t0 = time.process_time()
        for _ in range(reps):
            tree.tick()
        per_node.append((time.process_time() - t0) / reps / n * 1e9)
    after = resource.getrusage(resource.RUSAGE_SELF)
    ticks = reps * rounds
    return {"shape": shape, "nodes": n, "codegen_first_ms": codegen[0], "codegen_cached_ms": codegen[1],
            "tick_ns_per_node": statistics.median(per_node),
            "sys_us_per_tick": (after.ru_stime - before.ru_stime) / ticks * 1e6,
            "minflt_per_tick": (after.ru_minflt - before.ru_minflt) / ticks}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    ap.add_argument("--shape", choices=SHAPES, action="append", help="repeatable; default both")
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(child(args.child[0], int(args.child[1]), args.rounds)))
        return 0
    rows = []
    for shape in args.shape or SHAPES:
        for n in args.sizes:
            p = subprocess.run([sys.executable, __file__, "--child", shape, str(n), "--rounds", str(args.rounds)],
                               capture_output=True, text=True)
            if p.returncode:
                print(f"{shape} {n:,}: failed: {(p.stderr.strip().splitlines() or ['?'])[-1]}", file=sys.stderr)
                return 1
            r = json.loads(p.stdout)
            rows.append([shape, f"{n:,}", f"{r['codegen_first_ms']:.1f}", f"{r['codegen_cached_ms']:.1f}",
                         f"{r['tick_ns_per_node']:.0f}", f"{r['sys_us_per_tick']:.0f}", f"{r['minflt_per_tick']:.1f}"])
    import common
    print("# engine_bench: CPU time; codegen = Tree.specialise(), first tree of the shape / a second one")
    print(common.fmt_table(["shape", "nodes", "codegen ms", "cached", "tick ns/node", "sys us/tick",
                            "faults/tick"], rows, left=(0,)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
