"""The fast path's one generator on the shapes it folds together.

`bt_interp.engine.fastpath` makes every function the same way (`_make`, over the code of one control's
kind, its children's code generated inside it by their kinds): a wide control (too many children
to unroll: the loop form) and a chain of single-child controls, SubTrees and decorators are kinds
of that generator, so they are generated inside their parent's function too. These trees put them
where the older separate forms never went: wide controls under a parent, chains under a wide
control and in the middle of a small tree. Each runs against BT.CPP and with the fast path off.
"""

from __future__ import annotations

import pytest

from bt_interp.engine import fastpath

from btcpp_oracle import run_bt_interp
import treegen

btcpp = pytest.importorskip("behaviortreepy")
from btcpp_oracle import run_btcpp  # noqa: E402


class _NestedWideGenerator(treegen._Generator):
    """Random trees whose controls below the root are often wide (9 to 20 children) or single-child."""

    def children(self, depth, low=1, high=4):
        variadic = (low, high) == (1, 4)
        if variadic and depth >= 1 and self.rng.random() < 0.25:
            return super().children(max(depth, self.max_depth - 1), 9, 20)  # wide, mostly leaves
        if variadic and self.rng.random() < 0.3:
            return super().children(depth, 1, 1)
        return super().children(depth, low, high)


def nested_wide_case(seed: int) -> treegen.Case:
    return treegen.case_of(_NestedWideGenerator, seed)


@pytest.mark.parametrize("seed", range(120))
def test_nested_wide_and_chained_controls_match_btcpp_and_the_slow_path(seed):
    case = nested_wide_case(seed)
    expected = run_btcpp(case.xml, case.script)
    actual = run_bt_interp(case.xml, case.script)
    with fastpath.disabled():
        slow = run_bt_interp(case.xml, case.script)
    assert actual.comparable() == slow.comparable(), f"seed {seed}\n{case.xml}\n{case.script.describe()}"
    assert actual.comparable() == expected.comparable(), (
        f"seed {seed}\n{case.xml}\n{case.script.describe()}\nBT.CPP:\n{expected.format()}\n"
        f"bt_interp:\n{actual.format()}")


def test_the_generator_puts_wide_controls_inside_their_parent():
    """At least some of the trees above have a wide control generated inside its parent's function
    (else the test above would not test what it says)."""
    import bt_interp
    from bt_interp import ManualClock
    from btcpp_oracle import Leaves, make_bt_interp_registry

    found = 0
    for seed in range(120):
        case = nested_wide_case(seed)
        tree = bt_interp.loads(case.xml, registry=make_bt_interp_registry(Leaves(case.script)),
                               clock=ManualClock())
        tree.specialise()
        for n in tree.nodes:
            if len(n.children) > fastpath.MAX_INSTANT_CHILDREN and n._fast and n is not tree.root:
                # generated, and not with a function of its own: in its parent's
                own = fastpath._generated(n.__dict__.get("execute_tick")) or fastpath._generated(n.__dict__.get("_tick"))
                found += own is None
    assert found >= 5, found
