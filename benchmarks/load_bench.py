"""Load speed: a 10,000-node BT.CPP v4 file, parsed, validated and built.

    python benchmarks/load_bench.py [--nodes N] [--rounds N] [--quick] [--json out.json]

The file is generated (seeded, so every run loads the same file): a main tree
that is a Sequence of SubTree legs, each leg a random but realistic mix of
controls (Sequence, Fallback, ReactiveSequence, ReactiveFallback,
SequenceWithMemory, Parallel, IfThenElse), decorators (Inverter,
ForceSuccess, ForceFailure, RetryUntilSuccessful, Repeat,
KeepRunningUntilFailure, a few Timeouts) and leaves (mission-specific
conditions and actions declared in a TreeNodesModel, AlwaysSuccess,
SetBlackboard). The custom leaves carry no ports: behaviortreepy registers
Python-callback nodes without a port list, and BT.CPP rejects undeclared
attributes, so ports are exercised through the built-ins. Timeouts are kept
rare because each BT.CPP Timeout instance starts its own timer thread.

Timed, median of rounds, each in the same run:
  bt_interp  loads(text)                      parse + schema check + build (the target)
             formats.parse_with_shapes        the reader, as loads runs it (it also collects
                                              one node per shape for the schema check)
             schema.validate_document(doc, shapes)  the schema check as loads runs it
             schema.validate_document(doc)    the same check over the whole document (what
                                              `btrun validate` reports problems from)
             build                            runtime nodes from the parsed Document
  BT.CPP     BehaviorTreeFactory.create_tree_from_text(text)
  py_trees   building the same tree programmatically (no file involved)
Targets: bt_interp.loads within 2x of BT.CPP (issue 3), within 1.2x (issue 17).
"""

from __future__ import annotations

import argparse
import gc
import random
import statistics
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable
from xml.sax.saxutils import quoteattr

sys.path.insert(0, str(Path(__file__).resolve().parent))

import common  # noqa: E402

TARGET_VS_BTCPP = 2.0  # issue 3
TARGET_ISSUE17 = 1.2  # issue 17: the 10k-node file (and a 10k SubTree chain: scale_bench.py)

CONDITIONS = ["IsBatteryOk", "IsLeakDetected", "IsDepthReached", "IsAltitudeSafe",
              "IsGpsFixed", "IsAtWaypoint", "IsPayloadReady", "IsCommsUp", "IsSurfaced",
              "IsMissionComplete", "IsObstacleAhead", "IsHeadingOk"]
ACTIONS = ["GoToDepth", "GoToWaypoint", "Surface", "HoldPosition", "StartSonar",
           "StopSonar", "SendStatus", "DropWeight", "Loiter", "FollowLine",
           "CalibrateCompass", "LogSample"]

CONTROLS = [("Sequence", 30), ("Fallback", 25), ("ReactiveSequence", 10),
            ("ReactiveFallback", 6), ("SequenceWithMemory", 6), ("Parallel", 3),
            ("IfThenElse", 3)]
DECORATORS = [("Inverter", 30), ("ForceSuccess", 20), ("ForceFailure", 5),
              ("RetryUntilSuccessful", 20), ("Repeat", 10), ("KeepRunningUntilFailure", 5),
              ("Timeout", 2)]


@dataclass
class Spec:
    """One node of the generated file (inert)."""
    tag: str
    attrs: dict[str, str] = field(default_factory=dict)
    children: list["Spec"] = field(default_factory=list)


@dataclass
class Generated:
    trees: dict[str, Spec]  # BehaviorTree ID -> root (the first is the main tree)
    nodes: int  # node instances once every SubTree is expanded

    def to_xml(self) -> str:
        out = ['<?xml version="1.0"?>',
               f'<root BTCPP_format="4" main_tree_to_execute="{next(iter(self.trees))}">']

        def emit(s: Spec, depth: int) -> None:
            pad = "  " * depth
            attrs = "".join(f" {k}={quoteattr(v)}" for k, v in s.attrs.items())
            if not s.children:
                out.append(f"{pad}<{s.tag}{attrs}/>")
                return
            out.append(f"{pad}<{s.tag}{attrs}>")
            for c in s.children:
                emit(c, depth + 1)
            out.append(f"{pad}</{s.tag}>")

        for tree_id, root in self.trees.items():
            out.append(f'  <BehaviorTree ID="{tree_id}">')
            emit(root, 2)
            out.append("  </BehaviorTree>")
        out.append("  <TreeNodesModel>")
        out += [f'    <Condition ID="{c}"/>' for c in CONDITIONS]
        out += [f'    <Action ID="{a}"/>' for a in ACTIONS]
        out.append("  </TreeNodesModel>")
        out.append("</root>")
        return "\n".join(out) + "\n"


def generate(nodes: int = 10_000, legs: int = 10, seed: int = 7) -> Generated:
    """A main tree (Sequence of `legs` SubTrees) plus one BehaviorTree per leg,
    `nodes` node instances in all (the main Sequence and the SubTree nodes count)."""
    rng = random.Random(seed)
    serial = iter(range(1 << 30))

    def pick(table):
        return rng.choices([t for t, _ in table], [w for _, w in table])[0]

    def leaf() -> Spec:
        r = rng.random()
        n = next(serial)
        if r < 0.45:
            return Spec(rng.choice(CONDITIONS), {"name": f"c{n}"})
        if r < 0.88:
            return Spec(rng.choice(ACTIONS), {"name": f"a{n}"})
        if r < 0.95:
            return Spec("SetBlackboard", {"output_key": f"k{n % 50}", "value": str(n)})
        return Spec("AlwaysSuccess")

    def decorator(kind: str, child: Spec) -> Spec:
        attrs = {"RetryUntilSuccessful": {"num_attempts": "3"},
                 "Repeat": {"num_cycles": "2"},
                 "Timeout": {"msec": "5000"}}.get(kind, {})
        return Spec(kind, dict(attrs), [child])

    def tree(budget: int, depth: int) -> Spec:
        """A subtree of exactly `budget` nodes."""
        if budget == 1:
            return leaf()
        if budget == 2 or (depth > 1 and rng.random() < 0.12):
            return decorator(pick(DECORATORS), tree(budget - 1, depth + 1))
        kind = pick(CONTROLS)
        rest = budget - 1
        if kind == "IfThenElse":
            if rest < 2:
                kind = "Sequence"
            else:
                k = 3 if rest >= 3 else 2
        if kind != "IfThenElse":
            k = min(rest, rng.randint(2, 6) if depth < 9 else rest)
        # split `rest` nodes among k children, each at least one
        cuts = sorted(rng.sample(range(1, rest), k - 1)) if k > 1 else []
        sizes = [b - a for a, b in zip([0, *cuts], [*cuts, rest])]
        attrs = {}
        if kind == "Parallel":
            attrs = {"success_count": "-1", "failure_count": "1"}
        return Spec(kind, attrs, [tree(s, depth + 1) for s in sizes])

    body = nodes - 1 - legs  # minus the main Sequence and its SubTree nodes
    if body < legs * 2:
        raise ValueError(f"{nodes} nodes are too few for {legs} legs")
    sizes = [body // legs + (1 if i < body % legs else 0) for i in range(legs)]
    trees = {"Mission": Spec("Sequence", {"name": "mission"},
                             [Spec("SubTree", {"ID": f"Leg{i}"}) for i in range(legs)])}
    for i, size in enumerate(sizes):
        trees[f"Leg{i}"] = tree(size, 1)
    return Generated(trees, nodes)


def count_instances(gen: Generated) -> int:
    """Node instances with SubTrees expanded (checks the generator's arithmetic)."""
    def count(s: Spec) -> int:
        own = 1 + sum(count(c) for c in s.children)
        if s.tag == "SubTree":
            own += count(gen.trees[s.attrs["ID"]])
        return own
    return count(next(iter(gen.trees.values())))


# --- the implementations ----------------------------------------------------

def btcpp_factory():
    import behaviortreepy as bt

    factory = bt.BehaviorTreeFactory()
    ok = bt.NodeStatus.SUCCESS
    for c in CONDITIONS:
        factory.register_simple_condition(c, lambda node: ok)
    for a in ACTIONS:
        factory.register_simple_action(a, lambda node: ok)
    return factory


def bt_interp_registry():
    from bt_interp import Registry

    reg = Registry()
    for c in CONDITIONS:
        reg.condition(c)(lambda: True)
    for a in ACTIONS:
        reg.action(a)(lambda: True)
    return reg


def build_py_trees(gen: Generated):
    """The same tree, built from the inert Spec with py_trees constructors."""
    import py_trees
    from py_trees import composites as C, decorators as D
    from py_trees.common import OneShotPolicy, ParallelPolicy, Status

    class Leaf(py_trees.behaviour.Behaviour):
        def update(self) -> Status:
            return Status.SUCCESS

    leaf_ids = set(CONDITIONS) | set(ACTIONS)
    serial = iter(range(1 << 30))

    def build(s: Spec):
        name = s.attrs.get("name") or f"{s.tag}_{next(serial)}"
        if s.tag == "SubTree":  # py_trees has no subtrees: inline the leg
            return C.Sequence(name, memory=True, children=[build(gen.trees[s.attrs["ID"]])])
        if s.tag in leaf_ids:
            return Leaf(name)
        if s.tag == "AlwaysSuccess":
            return py_trees.behaviours.Success(name)
        if s.tag == "SetBlackboard":
            return py_trees.behaviours.SetBlackboardVariable(
                name, s.attrs["output_key"], s.attrs["value"], overwrite=True)
        kids = [build(c) for c in s.children]
        t = s.tag
        if t in ("Sequence", "SequenceWithMemory", "ReactiveSequence"):
            return C.Sequence(name, memory=t != "ReactiveSequence", children=kids)
        if t in ("Fallback", "ReactiveFallback"):
            return C.Selector(name, memory=t == "Fallback", children=kids)
        if t == "Parallel":
            return C.Parallel(name, policy=ParallelPolicy.SuccessOnAll(), children=kids)
        if t == "IfThenElse":  # no direct equivalent; same node count
            return C.Selector(name, memory=True, children=kids)
        (child,) = kids
        if t == "Inverter":
            return D.Inverter(name, child)
        if t == "ForceSuccess":
            return D.FailureIsSuccess(name, child)
        if t == "ForceFailure":
            return D.SuccessIsFailure(name, child)
        if t == "RetryUntilSuccessful":
            return D.Retry(name, child, int(s.attrs["num_attempts"]))
        if t == "Repeat":
            return D.Repeat(name, child, int(s.attrs["num_cycles"]))
        if t == "KeepRunningUntilFailure":
            return D.SuccessIsRunning(name, child)
        if t == "Timeout":
            return D.Timeout(name, child, int(s.attrs["msec"]) / 1000)
        if t == "RunOnce":
            return D.OneShot(name, child, OneShotPolicy.ON_COMPLETION)
        raise ValueError(t)

    return build(next(iter(gen.trees.values())))


def to_document(gen: Generated):
    """The generated file as bt_interp's inert model, built directly (what
    `formats.parse` returns for `gen.to_xml()`, minus source locations)."""
    from bt_interp.core.model import Document, NodeModel, NodeSpec, SourceLoc, TreeSpec

    loc = SourceLoc(None)

    def spec(s: Spec) -> NodeSpec:
        ports = {k: v for k, v in s.attrs.items() if k not in ("name", "ID")}
        return NodeSpec(s.tag, loc, name=s.attrs.get("name"), ports=ports,
                        children=[spec(c) for c in s.children],
                        ref=s.attrs.get("ID") if s.tag == "SubTree" else None)

    models = {c: NodeModel(c, "Condition") for c in CONDITIONS}
    models.update({a: NodeModel(a, "Action") for a in ACTIONS})
    trees = {tid: TreeSpec(tid, spec(root), loc) for tid, root in gen.trees.items()}
    return Document(trees=trees, main_tree=next(iter(gen.trees)), models=models,
                    format_version="4")


def py_trees_count(root) -> int:
    return sum(1 for _ in root.iterate())


# --- timing -----------------------------------------------------------------

def time_stages(stages: dict[str, Callable[[], object]], rounds: int) -> dict[str, dict]:
    """Warm each stage up once, then time them round-robin (A B C A B C ...), so that
    load from elsewhere on the machine hits every stage alike; milliseconds. The
    garbage collector stays on while a stage runs (its cost is part of loading)."""
    results: dict[str, dict] = {}
    live = {}
    for key, fn in stages.items():
        try:
            fn()  # warm-up (imports, caches) and a check that it works at all
            live[key] = fn
            results[key] = {"rounds_ms": []}
        except Exception as e:  # report and carry on with the other implementations
            results[key] = {"error": f"{type(e).__name__}: {e}"}
    for _ in range(rounds):
        for key, fn in live.items():
            # bt_interp's runtime trees hold reference cycles (parent <-> child), so the
            # previous stage's trees are garbage only the cyclic collector frees; collect
            # them here, untimed, or they are charged to whichever stage runs next
            gc.collect()
            t0 = time.perf_counter()
            result = fn()
            results[key]["rounds_ms"].append((time.perf_counter() - t0) * 1e3)
            del result
    for key in live:
        results[key]["ms"] = statistics.median(results[key]["rounds_ms"])
    return results


def optional_stage(module: str, name: str):
    """bt_interp's separate stages, if the runtime exposes them."""
    try:
        mod = __import__(module, fromlist=[name])
        return getattr(mod, name)
    except (ImportError, AttributeError):
        return None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--nodes", type=int, default=10_000)
    ap.add_argument("--legs", type=int, default=10, help="SubTrees in the main tree")
    ap.add_argument("--rounds", type=int, default=11)
    ap.add_argument("--quick", action="store_true", help="3 rounds")
    ap.add_argument("--write", metavar="FILE", help="also save the generated XML")
    ap.add_argument("--json", metavar="OUT", help="also write the results as JSON")
    args = ap.parse_args(argv)
    rounds = 3 if args.quick and args.rounds == 11 else args.rounds

    gen = generate(args.nodes, args.legs)
    assert count_instances(gen) == args.nodes, count_instances(gen)
    text = gen.to_xml()
    if args.write:
        Path(args.write).write_text(text)
    info = common.machine()
    print(f"# load_bench {info['date']}  {info['cpu']}  {info['cores']} cores  "
          f"Python {info['python']}")
    print(f"# {args.nodes} nodes ({args.legs} SubTree legs), {len(text) / 1024:.0f} KiB of XML, "
          f"median of {rounds} rounds")

    results: dict[str, dict] = {}  # failures found while setting up
    stages: dict[str, Callable[[], object]] = {}
    notes: dict[str, str] = {}

    def record(key: str, fn: Callable[[], object], note: str = "") -> None:
        stages[key] = fn
        notes[key] = note

    try:
        import behaviortreepy  # noqa: F401
        factory = btcpp_factory()
        record("BT.CPP create_tree_from_text", lambda: factory.create_tree_from_text(text))
    except ImportError:
        results["BT.CPP create_tree_from_text"] = {"error": "behaviortreepy not installed"}

    try:
        import bt_interp
        reg = bt_interp_registry()
        parse = optional_stage("bt_interp.formats", "parse")
        validate = optional_stage("bt_interp.formats.schema", "validate_document")
        record("bt_interp loads (parse+validate+build)",
               lambda: bt_interp.loads(text, registry=reg, clock=bt_interp.ManualClock()),
               "" if validate else "no schema check yet: bt_interp.formats.schema is missing")
        doc = shapes = None
        parse_with_shapes = optional_stage("bt_interp.formats", "parse_with_shapes")
        if parse_with_shapes is not None:
            record("bt_interp formats.parse_with_shapes", lambda: parse_with_shapes(text), "as loads reads")
            try:
                doc, shapes = parse_with_shapes(text)
            except Exception as e:
                results["bt_interp formats.parse_with_shapes"] = {"error": f"{type(e).__name__}: {e}"}
        elif parse is not None:
            record("bt_interp formats.parse", lambda: parse(text))
            try:
                doc = parse(text)
            except Exception as e:
                results["bt_interp formats.parse"] = {"error": f"{type(e).__name__}: {e}"}
        if validate is not None and doc is not None:
            if shapes is not None:
                record("bt_interp schema.validate_document(doc, shapes)", lambda: validate(doc, shapes),
                       f"as loads checks: {len(shapes)} shapes")
            record("bt_interp schema.validate_document(doc)", lambda: validate(doc),
                   "whole document (btrun validate)")
        if doc is None:
            doc, how = to_document(gen), "from an in-memory Document (no parser yet)"
        else:
            how = "from the parsed Document"
        record("bt_interp build (no schema check)",
               lambda: bt_interp.build(doc, reg, clock=bt_interp.ManualClock(), validate=False),
               how)
    except ImportError as e:
        results["bt_interp loads (parse+validate+build)"] = {"error": f"not importable: {e}"}

    try:
        import py_trees  # noqa: F401
        n = py_trees_count(build_py_trees(gen))
        # py_trees inlines each SubTree as a Sequence, so it has the same count
        note = f"{n} behaviours"
        record("py_trees build (programmatic)", lambda: build_py_trees(gen), note)
    except ImportError:
        results["py_trees build (programmatic)"] = {"error": "py_trees not installed"}

    for key, r in time_stages(stages, rounds).items():
        results[key] = {**r, "note": notes[key]} if "error" not in r else r
    order = ["BT.CPP", "bt_interp loads", "bt_interp formats", "bt_interp schema",
             "bt_interp build", "py_trees"]
    results = dict(sorted(results.items(),
                          key=lambda kv: next(i for i, p in enumerate(order + [""])
                                              if kv[0].startswith(p))))
    ref = results.get("BT.CPP create_tree_from_text", {}).get("ms")
    rows = []
    for key, r in results.items():
        if "error" in r:
            rows.append([key, "-", "", f"ERROR: {r['error']}"])
        else:
            rows.append([key, f"{r['ms']:.1f}", f"{r['ms'] / ref:.2f}x" if ref else "-",
                         r.get("note", "")])
    print()
    print(common.fmt_table(["stage", "ms (median)", "vs BT.CPP", "note"], rows, left=(0, 3)))
    bi = results.get("bt_interp loads (parse+validate+build)", {}).get("ms")
    print()
    if bi and ref:
        got = bi / ref
        for target, which in ((TARGET_VS_BTCPP, "issue 3"), (TARGET_ISSUE17, "issue 17")):
            print(f"Target ({which}): bt_interp loads within {target:g}x of BT.CPP: {got:.2f}x "
                  f"({'met' if got <= target else 'NOT met'})")
    else:
        print(f"Target: bt_interp loads within {TARGET_ISSUE17:g}x of BT.CPP: not measured")
    if args.json:
        common.dump_json(args.json, {"machine": info, "nodes": args.nodes, "legs": args.legs,
                                     "xml_bytes": len(text), "rounds": rounds,
                                     "results": results})
    return 0 if all("error" not in r for r in results.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
