"""Tick speed of the mission shape by the form its leaves are written in, against BT.CPP, in one run.

    python benchmarks/leaf_forms_bench.py [--rounds N] [--round-seconds S] [--json out.json]

Issue 26 asked why three numbers for "bt_interp against BT.CPP" disagree: tick_bench.py's
2.3-2.8x, about 1.4x for plugin functions returning True/False, and 1.04x for plugin functions that
`return bt_interp.Status.SUCCESS`.  They tick the same 37-node tree (common.auv(): a
ReactiveSequence of 5 Fallbacks of 4/5/6/5/6 conditions and an action, the last action RUNNING; 27
node-ticks a tick, 21 of them leaves) but with different leaves, so they measure different things.
This benchmark ticks that one tree with every kind of leaf, interleaved in one process, and prints
each row against BT.CPP's built-in leaves (C++ AlwaysFailure / AlwaysSuccess / a never-ending
Sleep, `tick_exactly_once`) measured in the same run: "x BT.CPP" is BT.CPP's time per tick over the
row's (above 1: faster than BT.CPP).

Rows (bt_interp: `bt_interp.loads` of the same XML BT.CPP reads, functions registered with
`Registry.condition/action`, the RUNNING action a generator that yields forever in every row):
  BT.CPP built-in leaves            the peer: C++ leaves, no Python inside a tick
  BT.CPP Python-callback leaves     register_simple_condition/action: each leaf a pybind11 call
  bt_interp built-in leaves         AlwaysFailure/AlwaysSuccess/Sleep: no plugin function is called
  lambda: True / False              tick_bench.py's "Python functions": closures over a bool
  def f(): return True / False      module-level functions, the plain form users write
  def f(): return SUCCESS           `from bt_interp.core.status import SUCCESS, FAILURE`: a module global
  def f(): return Status.SUCCESS    `from bt_interp import Status`: a global and an Enum member
  def f(): return bt_interp.Status.SUCCESS   the issue's form: a module attribute, then the member
The leaf calls of every bt_interp row are counted (`sys.setprofile`) before it is timed: 21 a tick
after the first, or the row reports an error; every tree's tick must return RUNNING.

The last lines split the plain form's tick: the 21 leaf calls alone (the same functions called in
a flat loop: what any Python engine pays for calling them) and the rest, the engine's own work.
"""

from __future__ import annotations

import argparse
import json
import sys
import timeit
from pathlib import Path
from typing import Any, Callable

sys.path.insert(0, str(Path(__file__).resolve().parent))

import common  # noqa: E402
from common import CALLBACK_IDS, CONDITION, RUNNING, SUCCESS  # noqa: E402

import bt_interp  # noqa: E402
from bt_interp import Registry, Status  # noqa: E402
from bt_interp.core.status import FAILURE as _FAILURE, SUCCESS as _SUCCESS  # noqa: E402

LEAF_TICKS = 21  # (4+5+6+5) conditions + the RUNNING action, every tick after the first


# --- the leaf forms: module-level functions, as a plugin file defines them ---------------------

def true_plain() -> bool:
    return True


def false_plain() -> bool:
    return False


def success_const() -> Status:
    return _SUCCESS


def failure_const() -> Status:
    return _FAILURE


def success_member() -> Status:
    return Status.SUCCESS


def failure_member() -> Status:
    return Status.FAILURE


def success_qualified() -> Status:
    return bt_interp.Status.SUCCESS


def failure_qualified() -> Status:
    return bt_interp.Status.FAILURE


def running() -> Any:
    while True:
        yield


_T, _F = True, False
FORMS: dict[str, tuple[Callable[[], Any], Callable[[], Any]]] = {
    "lambda: True / False (tick_bench)": (lambda: _T, lambda: _F),
    "def f(): return True / False": (true_plain, false_plain),
    "def f(): return SUCCESS (module constant)": (success_const, failure_const),
    "def f(): return Status.SUCCESS": (success_member, failure_member),
    "def f(): return bt_interp.Status.SUCCESS": (success_qualified, failure_qualified),
}
PLAIN = "def f(): return True / False"


def registry_for(form: str) -> Registry:
    yes, no = FORMS[form]
    reg = Registry()
    for (role, result), name in CALLBACK_IDS.items():
        fn = running if result == RUNNING else (yes if result == SUCCESS else no)
        (reg.condition if role == CONDITION else reg.action)(name)(fn)
    return reg


def load(shape: common.Shape, reg: Registry, leaves: str = "callbacks") -> bt_interp.Tree:
    return bt_interp.loads(common.to_xml(shape, leaves), registry=reg, clock=bt_interp.ManualClock())


def leaf_calls_per_tick(tree: bt_interp.Tree, codes: set[Any], ticks: int = 3) -> list[int]:
    """Calls (and generator resumes) of the leaf functions' code in each of `ticks` ticks."""
    counts = []
    seen = [0]

    def prof(frame: Any, event: str, arg: Any) -> None:
        if event == "call" and frame.f_code in codes:
            seen[0] += 1
    for _ in range(ticks):
        seen[0] = 0
        sys.setprofile(prof)
        try:
            tree.tick()
        finally:
            sys.setprofile(None)
        counts.append(seen[0])
    return counts


def build_cases(shape: common.Shape) -> list[tuple[str, Callable[[], Any], str | None]]:
    """(label, tick, error) of every row, the peer first."""
    import tick_bench
    cases: list[tuple[str, Callable[[], Any], str | None]] = []
    keep: list[Any] = []
    if tick_bench.btcpp_available():
        f1, builtin = tick_bench.build_btcpp(shape, "builtins")
        f2, callbacks = tick_bench.build_btcpp(shape, "callbacks")
        keep += [f1, f2, builtin, callbacks]
        cases.append(("BT.CPP built-in leaves", builtin.tick_exactly_once, None))
        cases.append(("BT.CPP Python-callback leaves", callbacks.tick_exactly_once, None))
    builtins_tree = load(shape, tick_bench.bt_interp_registry(), "builtins")
    cases.append(("bt_interp built-in leaves", builtins_tree.tick, None))
    for form, (yes, no) in FORMS.items():
        tree = load(shape, registry_for(form))
        counts = leaf_calls_per_tick(tree, {yes.__code__, no.__code__, running.__code__})
        error = None
        if counts[1:] != [LEAF_TICKS] * (len(counts) - 1):
            error = f"leaf calls per tick {counts}, expected {LEAF_TICKS} after the first"
        cases.append((f"bt_interp {form}", tree.tick, error))
    for label, tick, error in cases:
        for _ in range(3):
            got = tick()
        if error is None and str(got).rsplit(".", 1)[-1] != "RUNNING":
            raise SystemExit(f"{label}: the tree returned {got}, not RUNNING")
    build_cases.keep = keep  # type: ignore[attr-defined]  # the factories outlive the trees
    return cases


def leaf_call_floor(rounds: int) -> float:
    """Seconds for the plain form's 21 leaf calls of one tick, in a flat loop (20 conditions
    failing, then one succeeding each in fallbacks 1-4, and the generator resumed once)."""
    yes, no = FORMS[PLAIN]
    calls = []
    for n in common.AUV_CONDITIONS[:-1]:
        calls += [no] * (n - 1) + [yes]
    gen = running()
    nxt = gen.__next__
    nxt()
    code = "; ".join(f"c{i}()" for i in range(len(calls))) + "; r()"
    env = {f"c{i}": f for i, f in enumerate(calls)}
    env["r"] = nxt
    timer = timeit.Timer(code, globals=env)
    number = 20_000
    return min(timer.repeat(repeat=max(rounds, 3), number=number)) / number


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--round-seconds", type=float, default=0.1)
    ap.add_argument("--json", metavar="OUT")
    args = ap.parse_args(argv)
    shape = common.auv()
    cases = build_cases(shape)
    timed = [c for c in cases if c[2] is None]
    timings = common.time_interleaved([common.Case(t) for _, t, _ in timed], args.rounds, args.round_seconds)
    per_tick = {label: t.seconds_per_tick for (label, _, _), t in zip(timed, timings)}
    peer = per_tick.get("BT.CPP built-in leaves")
    info = common.machine()
    print(f"# leaf_forms_bench {info['date']}  {info['cpu']}  {info['cores']} cores  Python {info['python']}")
    print(f"# {shape.description}; {shape.node_count()} nodes, {shape.node_ticks} node-ticks a tick "
          f"({LEAF_TICKS} leaves); median of {args.rounds} interleaved rounds of ~{args.round_seconds:g} s")
    rows = []
    for label, _, error in cases:
        if error is not None:
            rows.append([label, "-", "-", f"ERROR: {error}"])
            continue
        s = per_tick[label]
        rows.append([label, f"{s * 1e6:.2f}", f"{peer / s:.2f}x" if peer else "-", ""])
    print(common.fmt_table(["leaves", "us/tick", "x BT.CPP built-in", "note"], rows, left=(0, 3)))
    plain = per_tick.get(f"bt_interp {PLAIN}")
    floor = leaf_call_floor(args.rounds)
    if plain:
        print(f"\nthe plain form's tick: {plain * 1e6:.2f} us = the {LEAF_TICKS} leaf calls alone "
              f"{floor * 1e6:.2f} us (a flat loop) + the engine {max(plain - floor, 0.0) * 1e6:.2f} us")
        if peer:
            print(f"2x BT.CPP built-in would be {peer / 2 * 1e6:.2f} us/tick: the engine's part would have to be "
                  f"{max(peer / 2 - floor, 0.0) * 1e6:.2f} us")
    member = min(timeit.repeat("Status.SUCCESS", globals={"Status": Status}, number=200_000, repeat=5)) / 200_000
    const = min(timeit.repeat("SUCCESS", globals={"SUCCESS": _SUCCESS}, number=200_000, repeat=5)) / 200_000
    print(f"reading Status.SUCCESS: {member * 1e9:.0f} ns (a global constant: {const * 1e9:.0f} ns)")
    if args.json:
        common.dump_json(args.json, {"machine": info, "rounds": args.rounds, "us_per_tick":
                                     {k: v * 1e6 for k, v in per_tick.items()},
                                     "leaf_call_floor_us": floor * 1e6,
                                     "errors": {lab: e for lab, _, e in cases if e}})
    return 1 if any(e for _, _, e in cases) else 0


if __name__ == "__main__":
    sys.exit(main())
