"""Deep trees tick without a Python frame per level (the fast path's chains and loop form).

A frame per level is what made deep SubTree chains slow (each frame costs a call, and CPython maps
and unmaps a frame-stack chunk whenever calls cross a chunk boundary), so the tests count the frames
between `Tree.tick` and a leaf at the bottom, with the fast path on and off. The statuses and events
of such trees are compared on and off by tests/test_fastpath_equivalence.py ("subtree-chain").
"""

from __future__ import annotations

import sys

import pytest

import bt_interp
from bt_interp import ManualClock
from bt_interp.engine import fastpath
from bt_interp.engine.tree import Tree


def _frames_below_tick() -> int:
    f = sys._getframe(1)
    n = 0
    while f is not None and f.f_code is not Tree.tick.__code__:
        n += 1
        f = f.f_back
    assert f is not None, "not called from Tree.tick"
    return n


def _run(xml: str, fast: bool) -> tuple[list[int], list[str]]:
    depths: list[int] = []
    reg = bt_interp.Registry()

    @reg.condition("Bottom")
    def bottom() -> bool:
        depths.append(_frames_below_tick())
        return True

    reg.condition("Other")(lambda: True)
    if fast:
        tree = bt_interp.loads(xml, registry=reg, clock=ManualClock())
    else:
        with fastpath.disabled():
            tree = bt_interp.loads(xml, registry=reg, clock=ManualClock())
    statuses = [tree.tick().name for _ in range(3)]
    return depths, statuses


def _single_child_chain(levels: int, wrap: str = "") -> str:
    out = ['<root BTCPP_format="4" main_tree_to_execute="L0">']
    for i in range(levels):
        inner = f'<SubTree ID="L{i + 1}"/>' if i < levels - 1 else "<Bottom/>"
        if wrap and i % 2:
            inner = f"<{wrap}>{inner}</{wrap}>"
        out.append(f'<BehaviorTree ID="L{i}"><Sequence>{inner}</Sequence></BehaviorTree>')
    out.append("</root>")
    return "\n".join(out)


@pytest.mark.parametrize("wrap", ["", "ForceSuccess"])
def test_a_chain_of_single_child_subtrees_ticks_in_one_frame_per_chain(wrap):
    levels = 100  # 200 nodes (300 with the decorators); chains of up to fastpath.MAX_CHAIN nodes
    xml = _single_child_chain(levels, wrap)
    (first, second, third), statuses = _run(xml, fast=True)
    slow, slow_statuses = _run(xml, fast=False)
    assert statuses == slow_statuses == ["SUCCESS"] * 3
    # off: every node is a frame or more (SubTree: execute_tick, _tick; Sequence: execute_tick, _tick)
    assert slow[1] >= 4 * levels
    # the fast path is installed before the first tick: every tick runs the same code
    assert first == second
    nodes = levels * (3 if wrap else 2) - (levels // 2 if wrap else 0)
    assert second == third <= nodes // fastpath.MAX_CHAIN + 3


def _wide_levels(levels: int, width: int) -> str:
    """scale_bench's chain: each level a Sequence of leaves ending in the next level's SubTree."""
    out = ['<root BTCPP_format="4" main_tree_to_execute="L0">']
    for i in range(levels):
        last = "<Bottom/>" if i == levels - 1 else f'<SubTree ID="L{i + 1}"/>'
        out.append(f'<BehaviorTree ID="L{i}"><Sequence>{"<Other/><AlwaysSuccess/>" * (width // 2)}{last}'
                   f"</Sequence></BehaviorTree>")
    out.append("</root>")
    return "\n".join(out)


def test_a_subtree_chain_of_wide_levels_ticks_in_one_frame_per_level():
    levels, width = 80, 2 * fastpath.MAX_INSTANT_CHILDREN  # too wide to unroll: the loop form
    xml = _wide_levels(levels, width)
    (_, second, third), statuses = _run(xml, fast=True)
    slow, slow_statuses = _run(xml, fast=False)
    assert statuses == slow_statuses == ["SUCCESS"] * 3
    assert slow[1] >= 4 * levels
    # one frame per level: the level's generated loop, the SubTree and its leaves ticked in it
    assert second == third <= levels + 2


def test_engine_bench_prints_codegen_tick_and_frame_stack_cost_per_case(capsys):
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import engine_bench

    assert engine_bench.main(["--sizes", "1000", "--rounds", "1"]) == 0
    out = capsys.readouterr().out
    rows = [line.split() for line in out.splitlines() if line.startswith(("chain ", "wide "))]
    assert [r[:2] for r in rows] == [["chain", "1,000"], ["wide", "1,000"]], out
    for r in rows:
        assert all(float(x) >= 0 for x in r[2:]) and float(r[4]) > 0, out  # codegen, ..., tick ns/node
