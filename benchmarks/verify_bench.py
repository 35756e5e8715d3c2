"""`btrun verify`'s explorer: per-node tick summaries against the plain explorer (every leaf-outcome path of
every tick), measured in the same run, and the shipped missions' full proofs (states, seconds).

    python benchmarks/verify_bench.py            # the ratio on the general tree and Checklist-N shapes
    python benchmarks/verify_bench.py --missions # + the six default properties on the shipped missions

The plain explorer is the peer: the same states and transitions, found without summaries (on the
paper's AUV tree it runs about half a million paths per tick, too many to wait for; the Checklist
shapes, a Sequence of Fallback(condition, action) as in BehaVerify's benchmarks, show how it grows).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bt_interp import Registry, loads  # noqa: E402
from bt_interp.run.runner import make_registry  # noqa: E402
from bt_interp.verify import verify  # noqa: E402
from bt_interp.verify.explore import Explorer  # noqa: E402
from bt_interp.verify.model import Model  # noqa: E402


def checklist(n: int) -> tuple[str, Registry]:
    items = "".join(f"<ReactiveFallback><C{i}/><A{i}/></ReactiveFallback>" for i in range(n))
    xml = f'<root BTCPP_format="4"><BehaviorTree ID="M"><ReactiveSequence>{items}</ReactiveSequence></BehaviorTree></root>'
    reg = Registry()
    for i in range(n):
        reg.register_condition(f"C{i}", lambda: True)

        def act():
            yield
            return True
        reg.register_action(f"A{i}", act)
    return xml, reg


def phases(n: int, k: int) -> tuple[str, Registry]:
    """The mission shape: a ReactiveSequence of n phases, each Fallback(done, ReactiveSequence of k
    Fallback(condition, action)) (the paper's PPA modules)."""
    names: list[tuple[str, str]] = []
    body = ""
    for p in range(n):
        steps = "".join(f"<ReactiveFallback><C{p}_{i}/><A{p}_{i}/></ReactiveFallback>" for i in range(k))
        body += f"<ReactiveFallback><D{p}/><ReactiveSequence>{steps}</ReactiveSequence></ReactiveFallback>"
        names += [(f"C{p}_{i}", f"A{p}_{i}") for i in range(k)] + [(f"D{p}", "")]
    xml = f'<root BTCPP_format="4"><BehaviorTree ID="M"><ReactiveSequence>{body}</ReactiveSequence></BehaviorTree></root>'
    reg = Registry()
    for c, a in names:
        reg.register_condition(c, lambda: True)
        if a:
            def act():
                yield
                return True
            reg.register_action(a, act)
    return xml, reg


def explore(xml: str, reg: Registry, compositional: bool) -> tuple[int, int, float]:
    t0 = time.perf_counter()
    g = Explorer(Model(loads(xml, registry=reg), reg), compositional=compositional).explore()
    return len(g.states), g.transitions, time.perf_counter() - t0


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--missions", action="store_true")
    ap.add_argument("--sizes", default="2,4,6")
    a = ap.parse_args(argv)
    auv = make_registry((str(ROOT / "plugins" / "auv.py"),), default_plugins=False)
    explore(*checklist(2), True)  # warm up (imports, generated snapshot code)
    cases = [(f"checklist-{n}", *checklist(n)) for n in map(int, a.sizes.split(","))]
    cases += [(f"phases-{n}x{k}", *phases(n, k)) for n, k in ((2, 3), (3, 3), (3, 4))]
    cases.append(("general_mission", (ROOT / "trees" / "general_mission.xml").read_text(encoding="utf-8"), auv))
    print(f"{'tree':<18} {'states':>7} {'trans.':>8} {'summaries s':>12} {'plain s':>9} {'ratio':>7}")
    for name, xml, reg in cases:
        s1, t1, c = explore(xml, reg, True)
        s2, t2, p = explore(xml, reg, False)
        assert (s1, t1) == (s2, t2), (name, s1, t1, s2, t2)
        print(f"{name:<18} {s1:>7} {t1:>8} {c:>12.3f} {p:>9.3f} {p / c:>6.1f}x")
    if a.missions:
        for tree in ("auv_mission.xml", "general_mission.xml", "fragile_mission.xml"):
            res = verify(ROOT / "trees" / tree, registry=auv)
            print(f"{tree}: exit {res.exit_code}, {res.states} states, {res.transitions} transitions, "
                  f"{res.paths} tick paths, {res.seconds:.2f} s")


if __name__ == "__main__":
    main()
