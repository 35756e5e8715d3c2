"""Cost of scripted pre-conditions: the "auv" shape with a `_failureIf` on every node vs without.

    .venv/bin/python benchmarks/precondition_bench.py [--rounds 7] [--round-seconds 0.3]
        [--condition "battery < 5"]

Both trees are the same BT.CPP v4 XML (common.to_xml) over the Python-callback leaves;
the scripted one carries ``_failureIf="battery < 5"`` (by default) on every element,
with ``battery`` a blackboard entry that stays at 80, so the condition is false and the
trees behave identically: the same node-ticks per tick, which this benchmark checks by
counting the leaf calls before timing. The two are timed round-robin; the rates are
node-ticks per second of the median round. Target (issue 4): the scripted tree costs
less than 2x, i.e. its rate is more than half the plain tree's.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path
from xml.sax.saxutils import quoteattr

sys.path.insert(0, str(Path(__file__).resolve().parent))

import common  # noqa: E402
from tick_bench import bt_interp_registry, counts_per_tick  # noqa: E402

TARGET_RATIO = 0.5  # rate with preconditions / rate without


def with_precondition(xml: str, condition: str) -> str:
    """`xml` with `_failureIf=condition` on every node of the Main tree."""
    head, sep, rest = xml.partition('<BehaviorTree ID="Main">')
    body, sep2, tail = rest.partition("</BehaviorTree>")
    attr = f" _failureIf={quoteattr(condition)}"
    body = re.sub(r"<(\w+)(\s[^>]*?)?(/?)>", lambda m: f"<{m[1]}{m[2] or ''}{attr}{m[3]}>", body)
    return head + sep + body + sep2 + tail


def build(xml: str, counter: list[int] | None = None):
    import bt_interp

    tree = bt_interp.loads(xml, registry=bt_interp_registry(counter), clock=bt_interp.ManualClock())
    tree.blackboard["battery"] = 80.0
    return tree


def leaf_calls(xml: str, ticks: int = 3) -> list[int]:
    counter = [0]
    tree = build(xml, counter)
    return counts_per_tick(tree.tick, counter, ticks)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--round-seconds", type=float, default=0.3)
    ap.add_argument("--condition", default="battery < 5",
                    help="the _failureIf script on every node (must stay false)")
    args = ap.parse_args(argv)

    shape = common.auv()
    plain = common.to_xml(shape, "callbacks")
    scripted = with_precondition(plain, args.condition)
    n_nodes = shape.node_count()
    assert scripted.count("_failureIf=") == n_nodes, "every node must carry the precondition"
    calls_plain, calls_scripted = leaf_calls(plain), leaf_calls(scripted)
    if calls_plain != calls_scripted:
        print(f"error: the precondition changes the behaviour: leaf calls {calls_plain} vs "
              f"{calls_scripted}", file=sys.stderr)
        return 2

    trees = [build(plain), build(scripted)]
    timings = common.time_interleaved([common.Case(t.tick) for t in trees],
                                      args.rounds, args.round_seconds)
    rates = [shape.node_ticks / t.seconds_per_tick for t in timings]
    ratio = rates[1] / rates[0]
    rows = [["auv", label, f"{shape.node_ticks}", f"{t.seconds_per_tick * 1e6:.2f}", f"{r / 1e6:.3f}"]
            for label, t, r in zip(("no preconditions", f"_failureIf={args.condition!r} on all "
                                    f"{n_nodes} nodes"), timings, rates)]
    print(common.fmt_table(["shape", "variant", "node-ticks/tick", "us/tick", "M node-ticks/s"], rows))
    verdict = "met" if ratio > TARGET_RATIO else "MISSED"
    print(f"\nrate with / without: {ratio:.3f} (cost {1 / ratio:.2f}x); target > {TARGET_RATIO}: {verdict}")
    return 0 if ratio > TARGET_RATIO else 1


if __name__ == "__main__":
    sys.exit(main())
