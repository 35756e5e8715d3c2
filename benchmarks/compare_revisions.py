"""Two checkouts of bt_interp, the same benchmarks, interleaved: the before/after table.

    python benchmarks/compare_revisions.py BEFORE AFTER [--rounds N] [--only tick,load,mission,startup]
                                           [--startup-runs N] [--json out.json]

BEFORE and AFTER are checkouts (git worktrees), each with its own virtual environment in
`.venv` (an install of that checkout: `python -m venv .venv && .venv/bin/pip install -e
'.[test]'`); `--python-before/--python-after` name other interpreters.  Each benchmark is the
checkout's own script run by the checkout's own interpreter, so each side measures its own code:

  tick     benchmarks/tick_bench.py --quick --rounds 7 --json: per shape, bt_interp "Python functions, trace on"
           in M node-ticks/s and its ratio to BT.CPP's built-in leaves in the same run
  load     benchmarks/load_bench.py --quick --rounds 7 --json: `bt_interp.loads` of the 10,000-node file in
           ms and its ratio to BT.CPP's create_tree_from_text in the same run
  mission  benchmarks/mission_bench.py --repeat 1: the nominal mission's simulated seconds per CPU
           second of the process, tracing on and off, and each against the scripted pilot of the
           same run (the pilot flies each checkout's own simulator)
  startup  measured here, from outside, as a user waits: the whole process
           `btrun trees/auv_mission.xml --sim --ticks 1 --quiet` (`--startup-ticks N`: N ticks; a
           revision that specialised its tree on the second tick, as 617c462 did, does the same work
           as today's only from 2) against the whole process
           `python -c "import lxml.etree, yaml, click"` of the same interpreter, in pairs; cpu is
           user + system of the finished child (the kernel's accounting), wall the clock around it

Counted figures (`--no-counts` leaves them out), once per side, not timed: the Python bytecodes
executed (`sys.settrace` opcode events), the same on a loaded machine as on a quiet one, so they
say whether the work changed when the timings are too noisy to:
  tick     tick_bench's shapes with Python-function and built-in leaves: bytecodes a tick
  load     one `bt_interp.loads` of load_bench's 10,000-node file (after a first, warm-up load)
  mission  mission_bench.py --ops: bytecodes a tick of the tree's tick, the simulator's step and
           the run loop over the nominal mission (the tree and simulator of each checkout)
A bytecode is not a unit of time (work in C counts as the one bytecode that called it: the
schema check in jsonschema-rs, the XML reader's expat), so these explain a timed change, they do
not replace it.

Rounds alternate the order (before, after; then after, before; ...) so that drift on a shared
machine hits both alike; each figure is the median over rounds (startup: over every pair of every
round), and the table says after/before for each, "worse" where after is worse by more than 5%.
Before timing, each checkout's bytecode is written (`compileall` of bt_interp/ and plugins/, as
installing a wheel does), so neither side compiles its sources during a timed start.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

BENCHES = ("tick", "load", "mission", "startup")
TOLERANCE = 0.05
def startup_tree(ticks: int) -> list[str]:
    return ["trees/auv_mission.xml", "--sim", "--ticks", str(ticks), "--quiet"]
PEER_CODE = "import lxml.etree, yaml, click"


class Side:
    def __init__(self, name: str, root: str, python: str | None):
        self.name = name
        self.root = Path(root).resolve()
        self.python = python or str(self.root / ".venv" / "bin" / "python")
        if not Path(self.python).exists():
            raise SystemExit(f"{name}: no interpreter {self.python} (give --python-{name})")
        self.btrun = str(Path(self.python).with_name("btrun"))
        if not Path(self.btrun).exists():
            raise SystemExit(f"{name}: no btrun beside {self.python}")

    def script(self, name: str, *args: str) -> list[str]:
        return [self.python, str(self.root / "benchmarks" / name), *args]


def _run(cmd: list[str], cwd: Path) -> str:
    proc = subprocess.run(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                          stdin=subprocess.DEVNULL)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed (exit {proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    return proc.stdout


def _json_of(side: Side, script: str, *args: str) -> Any:
    fd, out = tempfile.mkstemp(suffix=".json")
    os.close(fd)
    try:
        _run(side.script(script, *args, "--json", out), side.root)
        return json.loads(Path(out).read_text())
    finally:
        os.unlink(out)


def tick_figures(side: Side) -> dict[str, float]:
    data = _json_of(side, "tick_bench.py", "--quick", "--rounds", "7")
    by = {(r["shape"], r["impl"], r["variant"]): r for r in data["results"]}
    out = {}
    for shape in dict.fromkeys(r["shape"] for r in data["results"]):
        bi = by.get((shape, "bt_interp", "Python functions, trace on"), {}).get("m_node_ticks_per_s")
        bc = by.get((shape, "BT.CPP", "built-in leaves"), {}).get("m_node_ticks_per_s")
        if bi:
            out[f"tick {shape}: bt_interp functions, trace on (M node-ticks/s)"] = bi
        if bi and bc:
            out[f"tick {shape}: bt_interp / BT.CPP built-in (same run)"] = bi / bc
    return out


def load_figures(side: Side) -> dict[str, float]:
    res = _json_of(side, "load_bench.py", "--quick", "--rounds", "7")["results"]
    loads = res.get("bt_interp loads (parse+validate+build)", {}).get("ms")
    ref = res.get("BT.CPP create_tree_from_text", {}).get("ms")
    out = {}
    if loads:
        out["load: bt_interp.loads, 10,000 nodes (ms)"] = loads
    if loads and ref:
        out["load: bt_interp.loads / BT.CPP (same run)"] = loads / ref
    return out


# "tree, trace on   2,345   0.31x   3,456   0.32x": x real time, vs pilot, cpu x real, cpu vs pilot
_MISSION_ROW = re.compile(r"^(tree, trace on|tree, trace off)\s+([\d,]+)\s+([\d.]+)x\s+([\d,]+)\s+([\d.]+)x")


def mission_figures(side: Side) -> dict[str, float]:
    text = _run(side.script("mission_bench.py", "--repeat", "1"), side.root)
    out = {}
    for line in text.splitlines():
        m = _MISSION_ROW.match(line)
        if m:
            out[f"mission: {m.group(1)} (x real time per CPU second)"] = float(m.group(4).replace(",", ""))
            out[f"mission: {m.group(1)} / scripted pilot, CPU (same run)"] = float(m.group(5))
    if not out:
        raise SystemExit(f"mission_bench printed no rows I can read:\n{text}")
    return out


_OPCODES = """
def count(run):
    n = [0]
    def tracer(frame, event, arg):
        frame.f_trace_opcodes = True
        if event == "opcode":
            n[0] += 1
        return tracer
    sys.settrace(tracer)
    try:
        run()
    finally:
        sys.settrace(None)
    return n[0]
"""

_TICK_COUNTS = """import sys, json
sys.path.insert(0, sys.argv[1])
import common, tick_bench
""" + _OPCODES + """
out = {}
for shape in common.shapes():
    for leaves in ("callbacks", "builtins"):
        tree = tick_bench.build_bt_interp(shape, leaves, trace=[])
        for _ in range(3):
            tree.tick()
        def run():
            for _ in range(20):
                tree.tick()
        out[f"tick {shape.name}, {leaves}: bytecodes a tick (counted)"] = count(run) / 20
print(json.dumps(out))
"""

_LOAD_COUNTS = """import sys, json, gc
sys.path.insert(0, sys.argv[1])
import load_bench, bt_interp
""" + _OPCODES + """
text = load_bench.generate().to_xml()
reg = load_bench.bt_interp_registry()
load = lambda: bt_interp.loads(text, registry=reg, clock=bt_interp.ManualClock())
load()
gc.collect()
print(json.dumps({"load: bytecodes of one bt_interp.loads, 10,000 nodes (counted)": count(load)}))
"""

_OPS_ROW = re.compile(r"^(tree, trace off|scripted pilot \(no tree\))\s+(\d+)\s+(\d+)\s+(\d+)\s+(\d+)\s+\d+")


def counted_figures(side: Side, only: list[str]) -> dict[str, float]:
    out: dict[str, float] = {}
    bench = str(side.root / "benchmarks")
    if "tick" in only:
        out.update(json.loads(_run([side.python, "-c", _TICK_COUNTS, bench], side.root)))
    if "load" in only:
        out.update(json.loads(_run([side.python, "-c", _LOAD_COUNTS, bench], side.root)))
    if "mission" in only:
        text = _run(side.script("mission_bench.py", "--ops"), side.root)
        for line in text.splitlines():
            m = _OPS_ROW.match(line)
            if m and m.group(1) == "tree, trace off":
                for part, value in zip(("tree's tick", "simulator step", "run loop", "total"), m.groups()[1:]):
                    out[f"mission: bytecodes a tick, {part} (counted)"] = float(value)
            elif m:
                out["mission: bytecodes a tick, the pilot's simulator step (counted)"] = float(m.group(3))
    return out


def _process(cmd: list[str], cwd: Path) -> tuple[float, float, int]:
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=cwd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    return usage.ru_utime + usage.ru_stime, wall, proc.returncode


def startup_pairs(side: Side, runs: int, ticks: int = 1) -> list[tuple[float, float, float, float]]:
    """(btrun cpu, btrun wall, peer cpu, peer wall) of `runs` pairs, after one unmeasured pair."""
    a = [side.btrun, *startup_tree(ticks)]
    b = [side.python, "-c", PEER_CODE]
    out = []
    for i in range(runs + 1):
        ca, wa, ra = _process(a, side.root)
        cb, wb, rb = _process(b, side.root)
        if ra not in (0, 1) or rb != 0:
            raise SystemExit(f"{side.name}: start-up commands exited {ra} and {rb} (cwd {side.root})")
        if i:
            out.append((ca, wa, cb, wb))
    return out


def compile_bytecode(side: Side) -> None:
    for folder in ("bt_interp", "plugins"):
        if (side.root / folder).is_dir():
            subprocess.run([side.python, "-m", "compileall", "-q", str(side.root / folder)], check=True,
                           stdout=subprocess.DEVNULL)


def lower_is_better(figure: str) -> bool:
    if figure.endswith("(counted)"):
        return True
    if figure.startswith("tick "):
        return False
    if figure.startswith("load"):
        return True
    if figure.startswith("start-up"):
        return True
    return False


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("before")
    ap.add_argument("after")
    ap.add_argument("--python-before")
    ap.add_argument("--python-after")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--only", default=",".join(BENCHES), help="comma-separated: " + ",".join(BENCHES))
    ap.add_argument("--startup-runs", type=int, default=10, help="start-up pairs per side per round")
    ap.add_argument("--startup-ticks", type=int, default=1,
                    help="the start-up run's --ticks (2: a revision that specialises its tree on the second "
                         "tick, as 617c462 did, does that work too)")
    ap.add_argument("--no-counts", action="store_true", help="leave out the counted (bytecode) figures")
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)
    only = [b.strip() for b in args.only.split(",") if b.strip()]
    unknown = [b for b in only if b not in BENCHES]
    if unknown:
        ap.error(f"unknown benchmark(s): {', '.join(unknown)}")
    sides = [Side("before", args.before, args.python_before), Side("after", args.after, args.python_after)]
    for s in sides:
        compile_bytecode(s)
    figures: dict[str, dict[str, list[float]]] = {s.name: {} for s in sides}
    startup: dict[str, list[tuple[float, float, float, float]]] = {s.name: [] for s in sides}
    runners: dict[str, Callable[[Side], dict[str, float]]] = {
        "tick": tick_figures, "load": load_figures, "mission": mission_figures}
    for rnd in range(args.rounds):
        order = sides if rnd % 2 == 0 else sides[::-1]
        for bench in only:
            for side in order:
                print(f"# round {rnd + 1}/{args.rounds}: {bench}, {side.name}", file=sys.stderr, flush=True)
                if bench == "startup":
                    startup[side.name] += startup_pairs(side, args.startup_runs, args.startup_ticks)
                    continue
                for k, v in runners[bench](side).items():
                    figures[side.name].setdefault(k, []).append(v)
    if not args.no_counts:
        for side in sides:
            print(f"# counting: {side.name}", file=sys.stderr, flush=True)
            for k, v in counted_figures(side, only).items():
                figures[side.name].setdefault(k, []).append(v)
    med = statistics.median
    for s in sides:
        pairs = startup[s.name]
        if pairs:
            f = figures[s.name]
            f[f"start-up: btrun --ticks {args.startup_ticks} cpu (ms)"] = [p[0] * 1000 for p in pairs]
            f[f"start-up: btrun --ticks {args.startup_ticks} wall (ms)"] = [p[1] * 1000 for p in pairs]
            f["start-up: peer cpu (ms)"] = [p[2] * 1000 for p in pairs]
            f["start-up: btrun / peer, cpu (pairs)"] = [p[0] / p[2] for p in pairs]
            f["start-up: btrun / peer, wall (pairs)"] = [p[1] / p[3] for p in pairs]
    rows = []
    worse = []
    for key in figures["before"]:
        if key not in figures["after"]:
            continue
        b, a = figures["before"][key], figures["after"][key]
        mb, ma = med(b), med(a)
        change = ma / mb if mb else float("nan")
        low = lower_is_better(key)
        bad = change > 1 + TOLERANCE if low else change < 1 - TOLERANCE
        if bad:
            worse.append(key)
        spread = (f"{min(b):.3g}-{max(b):.3g}", f"{min(a):.3g}-{max(a):.3g}")
        rows.append((key, mb, ma, change, "lower" if low else "higher", "WORSE" if bad else "ok", spread))
    width = max((len(r[0]) for r in rows), default=10)
    print(f"{'figure':{width}}  {'before':>10}  {'after':>10}  {'after/before':>12}  better  verdict  "
          f"spread before | after")
    for key, mb, ma, change, better, verdict, spread in rows:
        print(f"{key:{width}}  {mb:10.4g}  {ma:10.4g}  {change:11.3f}x  {better:6}  {verdict:7}  "
              f"{spread[0]} | {spread[1]}")
    print(f"# {args.rounds} rounds, medians; start-up: {args.startup_runs} pairs a round; "
          f"'WORSE' = more than {TOLERANCE:.0%} worse than before")
    if args.json:
        Path(args.json).write_text(json.dumps({"figures": figures, "worse": worse}, indent=2))
    return 1 if worse else 0


if __name__ == "__main__":
    sys.exit(main())
