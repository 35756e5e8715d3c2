"""Tick speed: the same trees in bt_interp, py_trees and BT.CPP, in one run.

    python benchmarks/tick_bench.py [--rounds N] [--quick] [--json out.json]

Shapes (see common.py): "wide" (a Sequence of 1,000 Fallbacks), "deep" (200
nested Sequences over a RUNNING leaf), "auv" (the mission shape: a
ReactiveSequence of 5 Fallbacks of conditions and one action, the last
action RUNNING). Each implementation's node-ticks per tree tick are counted
before it is timed; a count that disagrees with the shape's definition is
reported as an error instead of a rate.

Leaves come in two variants: "callbacks" (plain Python functions: a Registry
in bt_interp, Behaviour.update() in py_trees, register_simple_* callbacks in
BT.CPP, which then measures pybind11 calls as much as BT.CPP) and "builtins"
(AlwaysFailure / AlwaysSuccess / a never-ending Sleep; C++ nodes in BT.CPP).
bt_interp is timed with status-change tracing off and on (a listener that
appends every event to a list, emptied between rounds outside the timing).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Callable

sys.path.insert(0, str(Path(__file__).resolve().parent))

import common  # noqa: E402
from common import (CALLBACK_IDS, CONDITION, FAILURE, RUNNING,  # noqa: E402
                    SUCCESS, Control, Leaf, Node, Row, Shape)

TARGET_VS_PY_TREES = 30.0  # bt_interp >= 30x py_trees on every shape ...
TARGET_VS_BTCPP = 1.0  # ... and >= BT.CPP on "wide" and "auv", with tracing on
BTCPP_TARGET_SHAPES = ("wide", "auv")
TARGET_VS_ANCHORS = 1.0  # ... and >= the plain object-oriented Python floor on "auv" (issue 17)
ANCHORS_TARGET_SHAPES = ("auv",)
ANCHORS_VARIANT = "OO Python floor, Python functions"


# --- py_trees ---------------------------------------------------------------

def py_trees_available() -> bool:
    try:
        import py_trees  # noqa: F401
    except ImportError:
        return False
    return True


def build_py_trees(shape: Shape, counter: list[int] | None = None):
    """The shape as py_trees behaviours; returns the root.

    Sequences are memoryless (the shape's Sequences never hold a RUNNING
    child except in "deep", where each has a single child, so memory makes
    no difference); Selectors keep memory so that, like BT.CPP's Fallback,
    they resume at a RUNNING child instead of re-checking earlier ones.
    The leaves are Behaviours whose update() calls a plain function.
    """
    import py_trees
    from py_trees.common import Status as S

    status = {SUCCESS: S.SUCCESS, FAILURE: S.FAILURE, RUNNING: S.RUNNING}

    class FunctionLeaf(py_trees.behaviour.Behaviour):
        def __init__(self, name: str, fn: Callable[[], S]):
            super().__init__(name)
            self.fn = fn

        def update(self) -> S:
            return self.fn()

    def leaf_fn(result: str) -> Callable[[], S]:
        s = status[result]
        if counter is None:
            return lambda: s

        def counted() -> S:
            counter[0] += 1
            return s
        return counted

    serial = iter(range(1 << 30))

    def build(node: Node):
        i = next(serial)
        if isinstance(node, Leaf):
            return FunctionLeaf(f"{CALLBACK_IDS[(node.role, node.result)]}_{i}",
                                leaf_fn(node.result))
        children = [build(c) for c in node.children]
        if node.kind == "Fallback":
            return py_trees.composites.Selector(f"Fallback_{i}", memory=True,
                                                children=children)
        if node.kind in ("Sequence", "ReactiveSequence"):
            return py_trees.composites.Sequence(f"{node.kind}_{i}", memory=False,
                                                children=children)
        raise ValueError(node.kind)

    return build(shape.root)


def py_trees_tick_counts(shape: Shape, ticks: int = 3) -> list[int]:
    """Node-ticks of each of `ticks` tree ticks: py_trees' tick() yields every
    node it enters exactly once (a node yields itself when its tick ends)."""
    root = build_py_trees(shape)
    return [sum(1 for _ in root.tick()) for _ in range(ticks)]


# --- BT.CPP (behaviortreepy) ------------------------------------------------

def btcpp_available() -> bool:
    try:
        import behaviortreepy  # noqa: F401
    except ImportError:
        return False
    return True


def btcpp_factory(counter: list[int] | None = None):
    """A BehaviorTreeFactory with the Python-callback leaves registered."""
    import behaviortreepy as bt

    factory = bt.BehaviorTreeFactory()
    status = {SUCCESS: bt.NodeStatus.SUCCESS, FAILURE: bt.NodeStatus.FAILURE,
              RUNNING: bt.NodeStatus.RUNNING}

    def fn(result: str):
        s = status[result]
        if counter is None:
            return lambda node: s

        def counted(node):
            counter[0] += 1
            return s
        return counted

    for (role, result), name in CALLBACK_IDS.items():
        if role == CONDITION:
            factory.register_simple_condition(name, fn(result))
        elif result == RUNNING:  # a SyncActionNode may not return RUNNING
            factory.register_simple_stateful_action(name, fn(result), fn(result))
        else:
            factory.register_simple_action(name, fn(result))
    return factory


def build_btcpp(shape: Shape, leaves: str = "builtins", counter: list[int] | None = None):
    """Returns (factory, tree); keep the factory alive as long as the tree."""
    factory = btcpp_factory(counter)
    return factory, factory.create_tree_from_text(common.to_xml(shape, leaves))


def counts_per_tick(tick, counter: list[int], ticks: int = 3) -> list[int]:
    """`counter[0]` after each of `ticks` calls of `tick()`, reset before each."""
    out = []
    for _ in range(ticks):
        counter[0] = 0
        tick()
        out.append(counter[0])
    return out


def btcpp_leaf_tick_counts(shape: Shape, ticks: int = 3) -> list[int]:
    """Leaf ticks per tree tick (the callbacks count themselves)."""
    counter = [0]
    _factory, tree = build_btcpp(shape, "callbacks", counter)
    return counts_per_tick(tree.tick_exactly_once, counter, ticks)


def leaf_functions(counter: list[int] | None = None):
    """(plain, running): the Python-callback leaves every Python peer gets. `plain(result)` is a
    function returning that result's bool; `running` a generator that yields forever. With a
    `counter`, every call and every resume adds one to counter[0]."""
    def plain(result: str):
        value = result == SUCCESS
        if counter is None:
            return lambda: value

        def counted() -> bool:
            counter[0] += 1
            return value
        return counted

    def running():
        if counter is None:
            while True:
                yield
        while True:
            counter[0] += 1
            yield
    return plain, running


# --- anchors: the plain object-oriented Python floor -----------------------

def build_anchors(shape: Shape, counter: list[int] | None = None):
    """The shape as `anchors` objects (benchmarks/anchors.py) with the same leaf functions
    bt_interp's registry gets: `lambda: False`, `lambda: True`, a generator that yields forever."""
    import anchors

    plain, running = leaf_functions(counter)

    serial = iter(range(1 << 30))

    def build(node: Node):
        i = next(serial)
        if isinstance(node, Leaf):
            name = f"{CALLBACK_IDS[(node.role, node.result)]}_{i}"
            if node.role == CONDITION:
                return anchors.Condition(name, plain(node.result))
            if node.result == RUNNING:
                return anchors.GeneratorAction(name, running)
            return anchors.Action(name, plain(node.result))
        return anchors.CONTROLS[node.kind](f"{node.kind}_{i}", [build(c) for c in node.children])

    return anchors.Tree(build(shape.root))


def anchors_tick_counts(shape: Shape, ticks: int = 3) -> list[int]:
    """Node-ticks of each tree tick: every node class's `tick` counts while it runs."""
    import anchors
    tree = build_anchors(shape)
    with anchors.counting_ticks() as counter:
        return counts_per_tick(tree.tick, counter, ticks)


def anchors_leaf_tick_counts(shape: Shape, ticks: int = 3) -> list[int]:
    counter = [0]
    tree = build_anchors(shape, counter)
    return counts_per_tick(tree.tick, counter, ticks)


# --- bt_interp --------------------------------------------------------------

def bt_interp_available() -> bool:
    try:
        import bt_interp
    except ImportError:
        return False
    return all(hasattr(bt_interp, n) for n in ("Registry", "loads", "ManualClock"))


def bt_interp_registry(counter: list[int] | None = None):
    """A Registry with the Python-callback leaves: plain functions, one generator."""
    from bt_interp import Registry

    reg = Registry()

    plain, running = leaf_functions(counter)

    for (role, result), name in CALLBACK_IDS.items():
        if role == CONDITION:
            reg.condition(name)(plain(result))
        elif result == RUNNING:
            # the first tick runs the generator up to its first yield
            reg.action(name)(running)
        else:
            reg.action(name)(plain(result))
    return reg


def bt_interp_can_parse() -> bool:
    try:
        from bt_interp import formats
    except ImportError:
        return False
    return hasattr(formats, "parse")


def bt_interp_document(shape: Shape, leaves: str = "callbacks"):
    """The shape as bt_interp's inert model, for when `bt_interp.formats` cannot parse yet
    (the same nodes `loads` would produce from `common.to_xml`)."""
    from bt_interp.core.model import Document, NodeSpec, SourceLoc, TreeSpec

    loc = SourceLoc(None)

    def spec(node: Node) -> NodeSpec:
        if isinstance(node, Control):
            return NodeSpec(node.kind, loc, children=[spec(c) for c in node.children])
        if leaves == "callbacks":
            return NodeSpec(CALLBACK_IDS[(node.role, node.result)], loc)
        if node.result == RUNNING:
            return NodeSpec("Sleep", loc, ports={"msec": str(common.SLEEP_FOREVER_MSEC)})
        return NodeSpec(common.BUILTIN_IDS[node.result], loc)

    return Document(trees={"Main": TreeSpec("Main", spec(shape.root), loc)}, main_tree="Main",
                    format_version="4")


def build_bt_interp(shape: Shape, leaves: str = "callbacks", trace=None,
                    counter: list[int] | None = None):
    """The shape loaded from the same XML BT.CPP reads. `trace`, when given, is a
    list that every status-change event is appended to, or any listener callable
    (e.g. a `bt_interp.JsonlTrace`)."""
    import bt_interp

    reg = bt_interp_registry(counter)
    if bt_interp_can_parse():
        tree = bt_interp.loads(common.to_xml(shape, leaves), registry=reg,
                               clock=bt_interp.ManualClock())
    else:
        tree = bt_interp.build(bt_interp_document(shape, leaves), reg,
                               clock=bt_interp.ManualClock())
    if trace is not None:
        tree.add_listener(trace.append if isinstance(trace, list) else trace)
    return tree


def bt_interp_leaf_tick_counts(shape: Shape, ticks: int = 3) -> list[int]:
    counter = [0]
    tree = build_bt_interp(shape, "callbacks", counter=counter)
    return counts_per_tick(tree.tick, counter, ticks)


def count_node_ticks(nodes) -> list[int]:
    """Shadow each node's tick entry with a counting wrapper; returns the counter ([n]).
    Parents tick children through `execute_tick` (issue 16), before that through `tick`."""
    counter = [0]

    def counting(inner):
        def tick():
            counter[0] += 1
            return inner()
        return tick

    for node in nodes:
        name = "execute_tick" if hasattr(node, "execute_tick") else "tick"
        setattr(node, name, counting(getattr(node, name)))
    return counter


def bt_interp_tick_counts(shape: Shape, leaves: str = "callbacks", ticks: int = 3) -> list[int]:
    """Node-ticks of each tree tick, counted exactly: every runtime node's `tick` is
    shadowed by a counting wrapper (parents call `child.execute_tick()` through the instance).
    The generated fast path inlines leaves, so the count is taken on a tree built without it
    (the differential tests show both paths tick the same nodes)."""
    from bt_interp.engine import fastpath
    with fastpath.disabled():
        tree = build_bt_interp(shape, leaves)
    counter = count_node_ticks(tree.root.iter_nodes())
    return counts_per_tick(tree.tick, counter, ticks)


def leaf_ticks(shape: Shape, first: bool = False) -> int:
    """Leaf ticks per tree tick the shape defines: node-ticks minus control ticks
    (every control of these shapes is entered on every tick)."""
    controls = sum(1 for n in common.walk(shape.root) if isinstance(n, Control))
    total = shape.first_tick_node_ticks if first else shape.node_ticks
    return total - controls


# --- the run ----------------------------------------------------------------

def check_count(row: Row, measured: list[int], expected: list[int], what: str) -> bool:
    row.extra[f"measured_{what}"] = measured
    if measured != expected:
        row.error = f"{what} per tick {measured}, shape defines {expected}"
        return False
    return True


def make_sink(kind: str):
    """The status-change listener for "trace on": a list, or JSON Lines to /dev/null."""
    if kind == "list":
        return []
    import os
    from bt_interp import JsonlTrace
    return JsonlTrace(open(os.devnull, "w", encoding="utf-8"))


def run_shape(shape: Shape, rounds: int, round_s: float, log, sink_kind: str = "list",
              stat: str = "median") -> list[Row]:
    """Check every implementation's tick counts, then time them all, interleaved."""
    rows: list[Row] = []
    cases: list[tuple[Row, common.Case]] = []
    keep_alive: list[object] = []  # BT.CPP factories must outlive their trees
    expected_nodes = [shape.first_tick_node_ticks] + [shape.node_ticks] * 2
    expected_leaves = [leaf_ticks(shape, True)] + [leaf_ticks(shape)] * 2

    def add(row: Row, case: common.Case | None) -> None:
        rows.append(row)
        if case is not None and row.error is None:
            cases.append((row, case))
        log(row)

    if py_trees_available():
        row = Row(shape.name, "py_trees", "update() leaves", shape.node_ticks)
        case = None
        if check_count(row, py_trees_tick_counts(shape), expected_nodes, "node_ticks"):
            case = common.Case(build_py_trees(shape).tick_once)
        add(row, case)

    if btcpp_available():
        # leaves counted through the callbacks; controls by construction
        measured = btcpp_leaf_tick_counts(shape)
        for leaves, variant in (("builtins", "built-in leaves"),
                                ("callbacks", "Python-callback leaves")):
            row = Row(shape.name, "BT.CPP", variant, shape.node_ticks)
            case = None
            if check_count(row, measured, expected_leaves, "leaf_ticks"):
                factory, tree = build_btcpp(shape, leaves)
                keep_alive += [factory, tree]
                case = common.Case(tree.tick_exactly_once)
            add(row, case)

    row = Row(shape.name, "anchors", ANCHORS_VARIANT, shape.node_ticks)
    case = None
    if (check_count(row, anchors_tick_counts(shape), expected_nodes, "node_ticks")
            and check_count(row, anchors_leaf_tick_counts(shape), expected_leaves, "leaf_ticks")):
        case = common.Case(build_anchors(shape).tick)
    add(row, case)

    if bt_interp_available():
        for leaves in ("callbacks", "builtins"):
            counted = False
            for traced in (False, True):
                variant = (f"{'Python functions' if leaves == 'callbacks' else 'built-in leaves'}, "
                           f"trace {'on' if traced else 'off'}")
                row = Row(shape.name, "bt_interp", variant, shape.node_ticks)
                case = None
                if not bt_interp_can_parse():
                    row.extra["built_from"] = "in-memory Document (formats.parse missing)"
                try:
                    if not traced:  # once per leaf variant: every node counted
                        counted = (check_count(row, bt_interp_tick_counts(shape, leaves),
                                               expected_nodes, "node_ticks")
                                   and check_count(row, bt_interp_leaf_tick_counts(shape),
                                                   expected_leaves, "leaf_ticks"))
                    elif not counted:
                        row.error = "not timed: the trace-off row failed (see it)"
                    if row.error is None:
                        trace = make_sink(sink_kind) if traced else None
                        tree = build_bt_interp(shape, leaves, trace)
                        if trace is not None:
                            row.extra.update(trace_sink=sink_kind, sink=(trace, tree))
                        case = common.Case(tree.tick,
                                           trace.clear if isinstance(trace, list) else None)
                except Exception as e:  # the runtime is young: report, don't crash the run
                    row.error = f"{type(e).__name__}: {e}"
                add(row, case)

    timings = common.time_interleaved([c for _, c in cases], rounds, round_s)
    for (row, _), timing in zip(cases, timings):
        row.timing = timing
        timing.stat = stat
        sink = row.extra.pop("sink", None)
        if sink is not None:
            trace, tree = sink
            if isinstance(trace, list):  # the list holds the last round's events
                row.extra["events_per_tick"] = len(trace) / timing.ticks_per_round
            else:  # JSONL counts every event of every tick
                row.extra["events_per_tick"] = trace.count / tree.tick_count
                trace.close()
    return rows


def ratio(a: float | None, b: float | None) -> str:
    return f"{a / b:.2f}x" if a and b else "-"


def report(rows: list[Row]) -> str:
    by = {(r.shape, r.impl, r.variant): r for r in rows}
    out = []
    headers = ["shape", "implementation", "node-ticks/tick", "us/tick", "M node-ticks/s",
               "vs py_trees", "vs BT.CPP built-in", "vs anchors", "trace events/tick"]
    table = []
    for r in rows:
        pt = by.get((r.shape, "py_trees", "update() leaves"))
        bc = by.get((r.shape, "BT.CPP", "built-in leaves"))
        an = by.get((r.shape, "anchors", ANCHORS_VARIANT))
        if r.timing is None:
            table.append([r.shape, r.label, str(r.node_ticks), "-", f"ERROR: {r.error}", "", "",
                          "", ""])
            continue
        table.append([r.shape, r.label, str(r.node_ticks),
                      f"{r.timing.seconds_per_tick * 1e6:.1f}", f"{r.mnt_per_s:.3f}",
                      ratio(r.mnt_per_s, pt and pt.mnt_per_s) if r.impl != "py_trees" else "",
                      ratio(r.mnt_per_s, bc and bc.mnt_per_s) if r.impl in ("bt_interp", "anchors")
                      else "",
                      ratio(r.mnt_per_s, an and an.mnt_per_s) if r.impl == "bt_interp" else "",
                      f"{r.extra['events_per_tick']:.1f}" if "events_per_tick" in r.extra else ""])
    out.append(common.fmt_table(headers, table))

    # targets: bt_interp with plain Python functions and tracing on
    out.append("")
    out.append(f"Targets (bt_interp, Python functions, trace on): >= {TARGET_VS_PY_TREES:g}x "
               f"py_trees on every shape; >= {TARGET_VS_BTCPP:g}x BT.CPP (built-in leaves) "
               f"on {' and '.join(BTCPP_TARGET_SHAPES)}; >= {TARGET_VS_ANCHORS:g}x the "
               f"object-oriented floor (anchors) on {' and '.join(ANCHORS_TARGET_SHAPES)}")
    for shape in dict.fromkeys(r.shape for r in rows):
        bi = by.get((shape, "bt_interp", "Python functions, trace on"))
        pt = by.get((shape, "py_trees", "update() leaves"))
        bc = by.get((shape, "BT.CPP", "built-in leaves"))
        an = by.get((shape, "anchors", ANCHORS_VARIANT))
        bi_rate = bi.mnt_per_s if bi else None
        parts = []
        for name, other, target, applies in (
                ("py_trees", pt, TARGET_VS_PY_TREES, True),
                ("BT.CPP", bc, TARGET_VS_BTCPP, shape in BTCPP_TARGET_SHAPES),
                ("anchors", an, TARGET_VS_ANCHORS, shape in ANCHORS_TARGET_SHAPES)):
            if not applies:
                continue
            o = other.mnt_per_s if other else None
            if bi_rate and o:
                got = bi_rate / o
                parts.append(f"{got:.2f}x {name} (target {target:g}x: "
                             f"{'met' if got >= target else 'NOT met'})")
            else:
                parts.append(f"vs {name}: not measured")
        out.append(f"  {shape:5s} " + "; ".join(parts))
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=7, help="timed rounds per case (median)")
    ap.add_argument("--quick", action="store_true", help="short rounds, 3 of them")
    ap.add_argument("--round-seconds", type=float, default=None,
                    help="length of one timed round (default 0.15, 0.04 with --quick)")
    ap.add_argument("--stat", choices=["median", "min"], default="median",
                    help="which round each rate is computed from (default: the median)")
    ap.add_argument("--shape", action="append", choices=["wide", "deep", "auv"],
                    help="only these shapes (repeatable)")
    ap.add_argument("--trace-sink", choices=["list", "jsonl"], default="list",
                    help="bt_interp's 'trace on' listener: append to a list (default) or "
                         "bt_interp.JsonlTrace to /dev/null")
    ap.add_argument("--json", metavar="OUT", help="also write the results as JSON")
    args = ap.parse_args(argv)
    rounds = 3 if args.quick and args.rounds == 7 else args.rounds
    round_s = args.round_seconds or (0.04 if args.quick else 0.15)

    info = common.machine()
    print(f"# tick_bench {info['date']}  {info['cpu']}  {info['cores']} cores  "
          f"Python {info['python']}")
    print(f"# {args.stat} of {rounds} rounds of ~{round_s:g} s each, after warm-up, implementations "
          f"interleaved; bt_interp 'trace on' = listener ({args.trace_sink})")
    missing = [n for n, ok in (("bt_interp", bt_interp_available()),
                               ("py_trees", py_trees_available()),
                               ("behaviortreepy (BT.CPP)", btcpp_available())) if not ok]
    if missing:
        print(f"# not available, skipped: {', '.join(missing)}")
    rows: list[Row] = []
    selected = [s for s in common.shapes()
                if not args.shape or s.name in args.shape]
    for shape in selected:
        print(f"# {shape.name}: {shape.description}; {shape.node_count()} nodes, "
              f"{shape.node_ticks} node-ticks per tick "
              f"({shape.first_tick_node_ticks} on the first)", flush=True)
        rows += run_shape(shape, rounds, round_s, sink_kind=args.trace_sink, stat=args.stat, log=
                          lambda r: print(f"#   built and counted: {r.label}"
                                          + (f" ERROR {r.error}" if r.error else ""),
                                          file=sys.stderr, flush=True))
    print()
    print(report(rows))
    if args.json:
        common.dump_json(args.json, {"machine": info, "rounds": rounds,
                                     "round_seconds": round_s, "trace_sink": args.trace_sink,
                                     "stat": args.stat,
                                     "results": [r.as_dict() for r in rows]})
    return 1 if any(r.error for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
