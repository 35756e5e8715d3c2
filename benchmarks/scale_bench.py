"""Scale: load time, peak memory and tick time per node from 100 to 100,000 nodes, bt_interp beside BT.CPP.

    .venv/bin/python benchmarks/scale_bench.py                    # all shapes and sizes, ~2-3 min
    .venv/bin/python benchmarks/scale_bench.py --sizes 100 1000 --shape wide --rounds 5
    .venv/bin/python benchmarks/scale_bench.py --json out.json
    .venv/bin/python benchmarks/scale_bench.py --stages chain 10000 --rounds 25   # where loads spends it
    .venv/bin/python benchmarks/scale_bench.py --cpu ...          # loads timed in CPU time (shared machine)

Shapes (every file is BT.CPP v4 XML that both implementations load, built-in leaves only except
for `legs`):

- `wide`: one `Sequence` over n-1 `AlwaysSuccess` leaves (depth 2); every tick enters every node.
- `chain`: a chain of SubTrees, `levels` trees (10 below 1,000 nodes, else 100) of n/levels nodes
  each: tree i is a `Sequence` of `AlwaysSuccess` leaves whose last child is a `SubTree` of tree
  i+1 (the last tree has only leaves). 100 levels are 201 node levels deep with the SubTrees
  expanded (the loader's limit is 256). Every tick enters every node. 100 levels of 101 nodes
  make the issue's "chain of SubTrees with 10,100 nodes"; 100,000 is the most nodes a file may
  hold, so the 100k chain is 100 levels of 1,000.
- `legs` (10,000 nodes unless `--legs-sizes` says otherwise): `load_bench.generate`'s seeded
  file, a Sequence of 10 SubTree legs of a realistic node mix, 24 Python-callback leaves
  (registered on both sides, all returning SUCCESS). Load and memory only: a tick of it ends
  early (most nodes are never entered), so a time per node would mean nothing.

Per case (shape, size):
- memory: each implementation loads the file once in a fresh subprocess (`--child-mem`): the
  peak resident set after loading (`VmHWM`, reset to the current resident set just before the
  load through `/proc/self/clear_refs`; `ru_maxrss` where that is refused) minus the one before
  the load (the baseline: after the imports, the leaf registration and reading the file), and
  the resident set still held after
  loading (`/proc/self/statm`) minus the one before. A 100-node tree of the same shape is loaded
  (and dropped) before the baseline, so what the first load imports is not counted. Each child runs under an address-space
  limit (`--mem-limit-gb`, default 8) so a case that blows up fails alone, and is reported as
  such (the row says how it ended) instead of taking the machine's memory.
- time: one more subprocess (`--child-time`) times, interleaved round-robin (A B A B ...),
  bt_interp `loads(text)` (parse, schema check, build, generated fast path) and BT.CPP
  `create_tree_from_text(text)`, a `gc.collect()` (untimed) before each; median of `--rounds`
  (fewer at 100k); then (wide, chain) one tree tick of each (`tree.tick()`, `tree.tick_exactly_once()`),
  calibrated rounds interleaved, median round, in ns per node of the tree. An implementation
  whose memory child failed is not timed.

Ratios are bt_interp / BT.CPP, measured in the same run: below 1.0 bt_interp is faster or
smaller. The goals (issue 17) are printed as met / NOT met at the end: load within 1.2x of
BT.CPP at 10,000 nodes (the legs file and the chain), and the 100,000-node chain loaded in under
1.5x BT.CPP's time and under 10x its memory. Exit status 1 when a case failed.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import common  # noqa: E402
import load_bench  # noqa: E402

SIZES = (100, 1_000, 10_000, 100_000)
SHAPES = ("wide", "chain", "legs")
IMPLS = ("bt_interp", "BT.CPP")
#: goals (issue 17): load at 10k nodes; the 100k-node chain's load time and memory
LOAD_10K_GOAL = 1.2
CHAIN_100K_TIME_GOAL = 1.5
CHAIN_100K_MEMORY_GOAL = 10.0
LEAF = "AlwaysSuccess"
#: the shapes whose every node is entered on every tick, so tick time / nodes is a time per node-tick
TICKED = ("wide", "chain")

_HEAD = '<?xml version="1.0"?>\n<root BTCPP_format="4" main_tree_to_execute="{main}">\n'


@dataclass(frozen=True)
class Case:
    shape: str
    nodes: int  # node instances with SubTrees expanded (SubTree nodes included)
    depth: int  # node levels with SubTrees expanded (the root is level 1)
    text: str


def wide(n: int) -> Case:
    """A Sequence over n-1 AlwaysSuccess leaves."""
    if n < 2:
        raise ValueError("a wide tree needs at least 2 nodes")
    body = "\n".join(["    <Sequence>", *[f"      <{LEAF}/>"] * (n - 1), "    </Sequence>"])
    text = _HEAD.format(main="Main") + '  <BehaviorTree ID="Main">\n' + body + "\n  </BehaviorTree>\n</root>\n"
    return Case("wide", n, 2, text)


def chain_levels(n: int) -> int:
    return 10 if n < 1_000 else 100


def chain(n: int, levels: int | None = None) -> Case:
    """`levels` trees of n/levels nodes: tree i is a Sequence of leaves ending in a SubTree of
    tree i+1 (that SubTree node counts in tree i); the last tree is a Sequence of leaves."""
    levels = levels or chain_levels(n)
    per, rest = divmod(n, levels)
    if rest or per < 3:
        raise ValueError(f"{n} nodes do not split into {levels} levels of at least 3")
    out = [_HEAD.format(main="L0")]
    for i in range(levels):
        last = i == levels - 1
        out.append(f'  <BehaviorTree ID="L{i}">\n    <Sequence>\n')
        out.append(f"      <{LEAF}/>\n" * (per - 1 if last else per - 2))
        if not last:
            out.append(f'      <SubTree ID="L{i + 1}"/>\n')
        out.append("    </Sequence>\n  </BehaviorTree>\n")
    out.append("</root>\n")
    # levels: Sequence, leaf (1 + 2 per tree, the SubTree node above each tree but the first)
    return Case("chain", n, 2 * levels, "".join(out))


def legs(n: int) -> Case:
    gen = load_bench.generate(n, 10)
    return Case("legs", n, 0, gen.to_xml())  # depth: not needed (random), 0 = not stated


MAKERS = {"wide": wide, "chain": chain, "legs": legs}


# --- the implementations, inside the children ---------------------------------------------------

def _loader(impl: str, shape: str, text: str):
    """A zero-argument function that loads `text` once and returns the tree (imports done)."""
    if impl == "BT.CPP":
        if shape == "legs":
            factory = load_bench.btcpp_factory()
        else:
            import behaviortreepy as bt
            factory = bt.BehaviorTreeFactory()
        return lambda: factory.create_tree_from_text(text)
    import bt_interp
    reg = load_bench.bt_interp_registry() if shape == "legs" else bt_interp.Registry()
    clock = bt_interp.ManualClock()
    return lambda: bt_interp.loads(text, registry=reg, clock=clock)


def _ticker(impl: str, tree):
    return tree.tick_exactly_once if impl == "BT.CPP" else tree.tick


def _rss_kib() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * (os.sysconf("SC_PAGE_SIZE") // 1024)


def _reset_peak() -> bool:
    """Reset the kernel's peak resident set (VmHWM) to the current one (Linux >= 4.0). Without it the
    baseline peak is whatever the imports and the warm-up load reached, and a load that only reuses
    memory freed since then adds nothing to ru_maxrss: the peak then reads below the memory held."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def _peak_kib(reset: bool) -> int:
    if reset:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def _limit_memory(gb: float) -> None:
    if gb > 0:
        lim = int(gb * (1 << 30))
        resource.setrlimit(resource.RLIMIT_AS, (lim, lim))


def child_mem(impl: str, shape: str, path: str) -> dict:
    text = Path(path).read_text()
    load = _loader(impl, shape, text)
    warm = _loader(impl, shape, MAKERS[shape](100).text)()  # what the first load imports
    del warm
    gc.collect()
    reset = _reset_peak()
    base_peak = _peak_kib(reset)
    base_rss = _rss_kib()
    tree = load()
    peak = _peak_kib(reset)
    gc.collect()
    rss = _rss_kib()
    del tree
    return {"peak_mib": (peak - base_peak) / 1024, "held_mib": (rss - base_rss) / 1024}


def child_time(impls: list[str], shape: str, path: str, nodes: int, rounds: int,
               round_seconds: float, cpu: bool = False) -> dict:
    """Load times (ms, wall clock, or with `cpu` this process's CPU time) and tick times."""
    clock = time.process_time if cpu else time.perf_counter
    text = Path(path).read_text()
    loaders = {impl: _loader(impl, shape, text) for impl in impls}
    load_ms: dict[str, list[float]] = {impl: [] for impl in impls}
    for impl in impls:  # warm-up: imports, caches, first-load costs
        loaders[impl]()
    for _ in range(rounds):
        for impl in impls:
            gc.collect()
            t0 = clock()
            tree = loaders[impl]()
            load_ms[impl].append((clock() - t0) * 1e3)
            del tree
    out = {impl: {"load_ms": statistics.median(load_ms[impl]), "load_rounds_ms": load_ms[impl]}
           for impl in impls}
    if shape in TICKED:
        gc.collect()
        trees = {impl: loaders[impl]() for impl in impls}
        timings = common.time_interleaved([common.Case(_ticker(impl, trees[impl])) for impl in impls],
                                          rounds=max(5, rounds), round_seconds=round_seconds)
        for impl, timing in zip(impls, timings):
            out[impl].update(tick_ns_per_node=timing.seconds_per_tick * 1e9 / nodes,
                             ticks_per_round=timing.ticks_per_round)
    return out


def stages(shape: str, n: int, rounds: int, cpu: bool = False) -> list[tuple[str, float]]:
    """Where `loads` spends its time: its stages timed apart, interleaved with BT.CPP's load,
    the fastest of `rounds` each (ms; wall clock, or with `cpu` this process's CPU time), in
    this process."""
    clock = time.process_time if cpu else time.perf_counter
    import behaviortreepy  # noqa: F401
    import inspect

    from bt_interp import api, formats
    from bt_interp.formats import schema
    from bt_interp.loading.build import build_tree
    from bt_interp.formats.expansion import check_expansion
    try:  # issue 16: loads checks the tree by the rules `btrun validate` reports from, then builds
        from bt_interp.loading.validation import raise_for_errors
    except ImportError:
        raise_for_errors = None
    checked = {"checked": True} if "checked" in inspect.signature(build_tree).parameters else {}

    import bt_interp
    text = MAKERS[shape](n).text
    reg = load_bench.bt_interp_registry() if shape == "legs" else bt_interp.Registry()
    doc, shapes = formats.parse_with_shapes(text)

    def build():
        with api._no_gc():  # as loads builds
            return build_tree(doc, reg, ctx=api.make_context(bt_interp.ManualClock(), None, False), **checked)

    def rules():
        with api._no_gc():
            return raise_for_errors(doc, reg, shapes=shapes)

    fns = {"BT.CPP create_tree_from_text": _loader("BT.CPP", shape, text),
           "bt_interp loads": _loader("bt_interp", shape, text),
           "  reader (formats.parse_with_shapes)": lambda: formats.parse_with_shapes(text),
           "  schema check (by shapes)": lambda: schema.validate_document(doc, shapes),
           "  expansion check": lambda: check_expansion(doc, None),
           **({"  rules (validation.raise_for_errors: schema, expansion, rules)": rules}
              if raise_for_errors is not None else {}),
           "  build_tree" + (" (rules already checked)" if checked else " (expansion check included)"): build}
    times: dict[str, list[float]] = {k: [] for k in fns}
    for fn in fns.values():
        fn()
    for _ in range(rounds):
        for k, fn in fns.items():
            gc.collect()
            t0 = clock()
            r = fn()
            times[k].append((clock() - t0) * 1e3)
            del r
    return [(k, min(v)) for k, v in times.items()]


# --- the parent -----------------------------------------------------------------------------------

def _run_child(args: list[str], limit_gb: float, timeout: float) -> tuple[dict | None, str | None]:
    """Run this file as a child; (its JSON result, None) or (None, how it ended)."""
    cmd = [sys.executable, __file__, "--mem-limit-gb", str(limit_gb), *args]
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return None, f"did not finish in {timeout:g} s"
    if p.returncode == 0 and p.stdout.strip():
        return json.loads(p.stdout.strip().splitlines()[-1]), None
    if p.returncode < 0:
        how = f"killed by signal {-p.returncode}"
    else:
        how = f"exit {p.returncode}"
    tail = (p.stderr.strip().splitlines() or [""])[-1][:160]
    return None, f"{how}: {tail}" if tail else how


def available(impl: str) -> bool:
    try:
        __import__("behaviortreepy" if impl == "BT.CPP" else "bt_interp")
        return True
    except ImportError:
        return False


def measure(case: Case, args, workdir: str, log) -> dict:
    path = os.path.join(workdir, f"{case.shape}_{case.nodes}.xml")
    Path(path).write_text(case.text)
    res: dict = {"shape": case.shape, "nodes": case.nodes, "depth": case.depth,
                 "xml_kib": len(case.text) / 1024, "impl": {}}
    live = []
    for impl in IMPLS:
        if not available(impl):
            res["impl"][impl] = {"error": "not installed"}
            continue
        got, err = _run_child(["--child-mem", impl, case.shape, path], args.mem_limit_gb, args.timeout)
        res["impl"][impl] = got if got is not None else {"error": err}
        if got is not None:
            live.append(impl)
    if live:
        rounds = args.rounds if case.nodes < 100_000 else max(3, args.rounds // 2)
        got, err = _run_child([*(["--cpu"] if getattr(args, "cpu", False) else []), "--child-time", ",".join(live), case.shape,
                               path, str(case.nodes), str(rounds), str(args.round_seconds)],
                              args.mem_limit_gb, args.timeout)
        for impl in live:
            if got is None:
                res["impl"][impl]["error"] = f"timing: {err}"
            else:
                res["impl"][impl].update(got[impl])
    os.unlink(path)
    log(f"  {case.shape} {case.nodes:,}: " + "; ".join(
        f"{impl} " + (r["error"] if "error" in r else
                      f"{r['load_ms']:.1f} ms, {r['peak_mib']:.1f} MiB"
                      + (f", {r['tick_ns_per_node']:.0f} ns/node" if "tick_ns_per_node" in r else ""))
        for impl, r in res["impl"].items()))
    return res


def _ratio(a, b) -> str:
    return f"{a / b:.2f}x" if a is not None and b else "-"


def report(results: list[dict]) -> str:
    rows = []
    for r in results:
        bi, bc = r["impl"].get("bt_interp", {}), r["impl"].get("BT.CPP", {})

        def cell(d, key, fmt):
            if "error" in d:
                return "FAILED" if key == "load_ms" else ""
            return fmt.format(d[key]) if key in d else "-"

        rows.append([r["shape"], f"{r['nodes']:,}", str(r["depth"] or "-"),
                     cell(bi, "load_ms", "{:.1f}"), cell(bc, "load_ms", "{:.1f}"),
                     _ratio(bi.get("load_ms"), bc.get("load_ms")),
                     cell(bi, "peak_mib", "{:.1f}"), cell(bc, "peak_mib", "{:.1f}"),
                     _ratio(bi.get("peak_mib"), bc.get("peak_mib")),
                     cell(bi, "held_mib", "{:.1f}"), cell(bc, "held_mib", "{:.1f}"),
                     cell(bi, "tick_ns_per_node", "{:.0f}"), cell(bc, "tick_ns_per_node", "{:.0f}"),
                     _ratio(bi.get("tick_ns_per_node"), bc.get("tick_ns_per_node"))])
    table = common.fmt_table(
        ["shape", "nodes", "depth", "load ms", "BT.CPP", "ratio", "peak MiB", "BT.CPP", "ratio",
         "held MiB", "BT.CPP", "tick ns/node", "BT.CPP", "ratio"], rows, left=(0,))
    errors = [f"{r['shape']} {r['nodes']:,} {impl}: {d['error']}"
              for r in results for impl, d in r["impl"].items() if "error" in d]
    return table + ("\n\nFailed:\n" + "\n".join(f"- {e}" for e in errors) if errors else "")


def goals(results: list[dict]) -> list[str]:
    """The issue's goals, each 'met' / 'NOT met' / 'not measured', from this run's numbers."""
    by = {(r["shape"], r["nodes"]): r["impl"] for r in results}

    def ratio(shape, n, key):
        d = by.get((shape, n))
        if d is None:
            return None, "not measured (case not run)"
        a, b = d.get("bt_interp", {}), d.get("BT.CPP", {})
        for name, x in (("bt_interp", a), ("BT.CPP", b)):
            if "error" in x:
                return None, f"not measured ({name} failed: {x['error']})"
        return a[key] / b[key], None

    out = []
    for shape, n, key, goal, what in (
            ("legs", 10_000, "load_ms", LOAD_10K_GOAL, "load of the 10k-node file within"),
            ("chain", 10_000, "load_ms", LOAD_10K_GOAL, "load of the 10k-node SubTree chain within"),
            ("chain", 100_000, "load_ms", CHAIN_100K_TIME_GOAL, "load time of the 100k-node SubTree chain under"),
            ("chain", 100_000, "peak_mib", CHAIN_100K_MEMORY_GOAL, "peak memory of the 100k-node SubTree chain under")):
        got, why = ratio(shape, n, key)
        met = got is not None and (got <= goal if what.endswith("within") else got < goal)
        verdict = why if got is None else f"{got:.2f}x ({'met' if met else 'NOT met'})"
        out.append(f"Goal: {what} {goal:g}x of BT.CPP: {verdict}")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    ap.add_argument("--shape", choices=SHAPES, action="append", help="repeatable; default all")
    ap.add_argument("--legs-sizes", type=int, nargs="+", default=[10_000],
                    help="sizes for the legs file (default 10000)")
    ap.add_argument("--rounds", type=int, default=9, help="load rounds (halved at 100k nodes)")
    ap.add_argument("--round-seconds", type=float, default=0.1, help="tick round length")
    ap.add_argument("--mem-limit-gb", type=float, default=8.0,
                    help="address-space limit of each child (0: none)")
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds per child")
    ap.add_argument("--json", metavar="OUT")
    ap.add_argument("--cpu", action="store_true",
                    help="time loads in the process's CPU time (time.process_time), not wall time: on a "
                         "shared machine it leaves out the time spent waiting for a core")
    ap.add_argument("--stages", nargs=2, metavar=("SHAPE", "NODES"),
                    help="only: the stages of bt_interp's load of one case (fastest of --rounds)")
    ap.add_argument("--child-mem", nargs=3, metavar=("IMPL", "SHAPE", "FILE"), help=argparse.SUPPRESS)
    ap.add_argument("--child-time", nargs=6, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)

    if args.child_mem or args.child_time:
        _limit_memory(args.mem_limit_gb)
        if args.child_mem:
            out = child_mem(*args.child_mem)
        else:
            impls, shape, path, nodes, rounds, round_s = args.child_time
            out = child_time(impls.split(","), shape, path, int(nodes), int(rounds), float(round_s), args.cpu)
        print(json.dumps(out))
        return 0

    if args.stages:
        got = stages(args.stages[0], int(args.stages[1]), args.rounds, args.cpu)
        ref = got[0][1]
        print(f"# {args.stages[0]} {int(args.stages[1]):,} nodes, fastest of {args.rounds}"
              f"{' (CPU time)' if args.cpu else ''}; uptime: "
              f"{subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip()}")
        print(common.fmt_table(["stage", "ms", "vs BT.CPP"],
                               [[k, f"{v:.2f}", f"{v / ref:.2f}x"] for k, v in got], left=(0,)))
        return 0
    shapes = args.shape or list(SHAPES)
    info = common.machine()
    print(f"# scale_bench {info['date']}  {info['cpu']}  {info['cores']} cores  Python {info['python']}")
    print(f"# uptime: {subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip()}")
    print(f"# load: median of {args.rounds} rounds ({max(3, args.rounds // 2)} at 100k)"
          f"{', CPU time' if args.cpu else ''}; memory: one load in a fresh process each; ratios bt_interp / BT.CPP")
    results = []
    log = lambda s: print(s, file=sys.stderr, flush=True)  # noqa: E731
    with tempfile.TemporaryDirectory(prefix="scale_bench_") as workdir:
        for shape in shapes:
            for n in (args.legs_sizes if shape == "legs" else args.sizes):
                results.append(measure(MAKERS[shape](n), args, workdir, log))
    print()
    print(report(results))
    print()
    for line in goals(results):
        print(line)
    print(f"# uptime after: {subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip()}")
    if args.json:
        common.dump_json(args.json, {"machine": info, "results": results})
    return 0 if all("error" not in d for r in results for d in r["impl"].values()) else 1


if __name__ == "__main__":
    sys.exit(main())
