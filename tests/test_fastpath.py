"""The generated fast path ticks exactly as the node classes do, and as BT.CPP does.

The differential tests (test_diff_btcpp.py) already run through the fast path; these add
the shapes it treats specially: wide nodes (more children than are unrolled), chains of
single-child controls, and a direct on/off comparison.
"""

from __future__ import annotations

import pytest

import bt_interp
from bt_interp import Registry
from bt_interp.engine import fastpath

from btcpp_oracle import run_bt_interp
import treegen

btcpp = pytest.importorskip("behaviortreepy")
from btcpp_oracle import run_btcpp  # noqa: E402


class _WideGenerator(treegen._Generator):
    """The random generator, with wide roots (up to 30 children) and single-child chains."""

    def children(self, depth, low=1, high=4):
        variadic = (low, high) == (1, 4)  # a control that takes any number of children
        if depth == 0 and variadic:
            return super().children(depth, 17, 30)
        if variadic and self.rng.random() < 0.3:
            return super().children(depth, 1, 1)
        return super().children(depth, low, high)


def wide_case(seed: int) -> treegen.Case:
    return treegen.case_of(_WideGenerator, seed)


@pytest.mark.parametrize("seed", range(150))
def test_wide_and_chained_trees_match_btcpp(seed):
    case = wide_case(seed)
    expected = run_btcpp(case.xml, case.script)
    actual = run_bt_interp(case.xml, case.script)
    assert actual.comparable() == expected.comparable(), (
        f"seed {seed}\n{case.xml}\n{case.script.describe()}\nBT.CPP:\n{expected.format()}\n"
        f"bt_interp:\n{actual.format()}")


@pytest.mark.parametrize("seed", range(0, 400, 7))
def test_fast_path_on_and_off_agree(seed):
    case = treegen.generate(seed)
    fast = run_bt_interp(case.xml, case.script)
    with fastpath.disabled():
        slow = run_bt_interp(case.xml, case.script)
    assert fast.comparable() == slow.comparable()


def test_the_fast_path_is_used_for_the_shapes_it_knows():
    reg = Registry()
    reg.register_condition("C", lambda: False)
    reg.register_action("A", lambda: True)
    wide = "".join("<Fallback><C/><A/></Fallback>" for _ in range(12))
    text = (f'<root BTCPP_format="4"><BehaviorTree ID="M"><ReactiveSequence><Sequence>{wide}</Sequence>'
            f'<Sequence><Sequence><Inverter><C/></Inverter></Sequence></Sequence></ReactiveSequence>'
            f'</BehaviorTree></root>')
    tree = bt_interp.loads(text, registry=reg)
    assert not any(n._fast for n in tree.nodes)  # loading stays cheap: specialised at the first tick
    assert tree.tick() is bt_interp.Status.SUCCESS
    assert tree.tick() is bt_interp.Status.SUCCESS
    fast = {n.path for n in tree.nodes if n._fast}
    assert "M" in fast and "M/Sequence#1" in fast and "M/Sequence#2" in fast
    assert "M/Sequence#1/Fallback#7" in fast
    assert "M/Sequence#2/Sequence" in fast  # inner member of a chain: generated in its head's function
    assert fastpath.source_for(tree.find("M/Sequence#1/Fallback#7")) is not None


@pytest.mark.parametrize("outer,inner", [("Sequence", "Sequence"), ("Sequence", "Fallback"),
                                         ("ReactiveSequence", "ReactiveFallback"),
                                         ("Fallback", "ReactiveSequence")])
def test_all_skipped_guarded_leaves_keep_the_node_running_as_btcpp_does(outer, inner):
    # a control whose children were all skipped returns SKIPPED but keeps the RUNNING it set:
    # its parent then halts it, which runs its _onHalted (BT.CPP quirk, kept by the fast path)
    from btcpp_oracle import Script
    xml = (f'<root BTCPP_format="4" main_tree_to_execute="Main"><BehaviorTree ID="Main">'
           f'<{outer}><Script code="h := 0"/><{inner} _onHalted="h := h + 1">'
           f'<C0 _skipIf="true"/><C1 _skipIf="true"/></{inner}><C2/></{outer}></BehaviorTree></root>')
    script = Script(conditions={"C0": ("SUCCESS",), "C1": ("FAILURE",), "C2": ("SUCCESS", "FAILURE")})
    expected = run_btcpp(xml, script, ticks=4, keys=["h"])
    actual = run_bt_interp(xml, script, ticks=4, keys=["h"])
    assert actual.comparable() == expected.comparable(), f"{expected.format()}\n{actual.format()}"
