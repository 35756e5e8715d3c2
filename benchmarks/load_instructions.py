"""Load cost in CPU instructions: bt_interp.loads vs BT.CPP on the 10,000-node file, under valgrind.

    python benchmarks/load_instructions.py [--nodes N] [--stages]

Wall-clock times on a shared VM move by 30% from one run to the next; instruction counts
do not (valgrind's callgrind counts every instruction executed, and PYTHONHASHSEED is fixed
so dict layouts repeat).  Each implementation runs in its own process: once with one load
and once with three, and the difference, halved, is the cost of one load, without start-up,
imports and the file generation.  Instructions are not time (C++ runs more of them per
cycle than the interpreter does), so the ratio printed here is a lower bound of the time
ratio `load_bench.py` measures; use it to see what a change does, not as the target.

Needs valgrind on PATH; takes a minute or two.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent

CHILD = r'''
import gc, os, sys
sys.path.insert(0, {here!r})
import load_bench as lb
what, n, path = sys.argv[1], int(sys.argv[2]), sys.argv[3]
text = open(path).read()
if what == "btcpp":
    factory = lb.btcpp_factory()
    run = lambda: factory.create_tree_from_text(text)
else:
    import bt_interp
    from bt_interp import formats
    reg = lb.bt_interp_registry()
    if what == "loads":
        run = lambda: bt_interp.loads(text, registry=reg, clock=bt_interp.ManualClock())
    elif what == "parse":
        run = lambda: formats.parse_with_shapes(text)
    else:  # build
        doc = formats.parse(text)
        run = lambda: bt_interp.build(doc, reg, clock=bt_interp.ManualClock(), validate=False)
gc.disable()
keep = [run() for _ in range(n)]  # kept: freeing them is not part of loading
os._exit(0)
'''


def instructions(child: str, what: str, n: int, xml: str) -> int:
    env = dict(os.environ, PYTHONHASHSEED="0")
    out = subprocess.run(["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null",
                          sys.executable, child, what, str(n), xml],
                         capture_output=True, text=True, env=env, check=False)
    m = re.search(r"Collected : (\d+)", out.stderr)
    if not m:
        raise RuntimeError(f"valgrind gave no count for {what}:\n{out.stderr[-2000:]}")
    return int(m.group(1))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--nodes", type=int, default=10_000)
    ap.add_argument("--stages", action="store_true", help="also count bt_interp's reader and builder alone")
    args = ap.parse_args(argv)
    if shutil.which("valgrind") is None:
        print("valgrind is not installed: nothing measured", file=sys.stderr)
        return 2
    sys.path.insert(0, str(HERE))
    import load_bench as lb
    with tempfile.TemporaryDirectory() as tmp:
        xml = os.path.join(tmp, "tree.xml")
        Path(xml).write_text(lb.generate(args.nodes).to_xml())
        child = os.path.join(tmp, "child.py")
        Path(child).write_text(CHILD.format(here=str(HERE)))
        kinds = ["btcpp", "loads"] + (["parse", "build"] if args.stages else [])
        per = {}
        for what in kinds:
            per[what] = (instructions(child, what, 3, xml) - instructions(child, what, 1, xml)) / 2
    ref = per["btcpp"]
    print(f"# load_instructions: {args.nodes} nodes, instructions per load (valgrind callgrind)")
    names = {"btcpp": "BT.CPP create_tree_from_text", "loads": "bt_interp loads (parse+validate+build)",
             "parse": "bt_interp formats.parse_with_shapes", "build": "bt_interp build (no schema check)"}
    for what, count in per.items():
        print(f"{names[what]:40s} {count / 1e6:8.1f} M  {count / ref:5.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
