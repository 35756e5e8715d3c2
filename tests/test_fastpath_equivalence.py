"""The fast path is `execute_tick`, compiled: on and off give the same run, tick by tick.

Always on (no BT.CPP needed): random trees from both generators of `tests/treegen.py` (plain and
scripted: guarded leaves and controls, post-conditions, script nodes), also in a wide variant
(roots with more children than `fastpath.MAX_CHILDREN`, single-child chains). Each tree is ticked
with the fast path on and off; after every tick each node's stored status, the leaf calls, the
trace events and the plugin errors must be the same, and so after the final halt.
"""

from __future__ import annotations

from typing import Any, Callable

import pytest

import bt_interp
from bt_interp import ManualClock, fastpath

import treegen
from btcpp_oracle import Leaves, make_bt_interp_registry


class _Wide:
    """Mixin for a generator: a wide root (up to 30 children) and, often, single-child chains."""

    def children(self, depth, low=1, high=4):
        variadic = (low, high) == (1, 4)  # a control that takes any number of children
        if depth == 0 and variadic:
            return super().children(depth, fastpath.MAX_CHILDREN + 1, 30)
        if variadic and self.rng.random() < 0.3:
            return super().children(depth, 1, 1)
        return super().children(depth, low, high)


class _WidePlain(_Wide, treegen._Generator):
    pass


class _WideScripted(_Wide, treegen._ScriptedGenerator):
    pass


def _case(gen_cls: type, seed: int) -> treegen.Case:
    gen = gen_cls(seed)
    text = gen.build()
    return treegen.Case(seed, text, treegen.Script(dict(gen.conditions), dict(gen.actions), dict(gen.readers)))


GENERATORS: dict[str, Callable[[int], treegen.Case]] = {
    "plain": treegen.generate,
    "scripted": treegen.generate_scripted,
    "wide": lambda seed: _case(_WidePlain, seed),
    "wide-scripted": lambda seed: _case(_WideScripted, seed),
}
TICKS = 10


def _run(case: treegen.Case, fast: bool) -> list[Any]:
    leaves = Leaves(case.script)
    reg = make_bt_interp_registry(leaves)
    if fast:
        tree = bt_interp.loads(case.xml, registry=reg, clock=ManualClock())
    else:
        with fastpath.disabled():
            tree = bt_interp.loads(case.xml, registry=reg, clock=ManualClock())
    events: list[tuple] = []
    tree.add_listener(lambda e: events.append((e.path, e.old.name, e.new.name)))
    rows: list[Any] = []

    def row(label: str) -> None:
        rows.append((label, list(leaves.log), list(events), [(n.path, n.status.name) for n in tree.nodes],
                     sorted((p, r.count) for p, r in tree.plugin_errors.items())))
        leaves.log.clear()
        events.clear()

    for i in range(TICKS):
        try:
            label = tree.tick().name
        except Exception as exc:  # noqa: BLE001 - the same escape on both paths is the expectation
            row(f"tick {i}: {type(exc).__name__}: {exc}")
            return rows
        row(label)
    tree.halt()
    row("halt")
    rows.append(("fast nodes", sum(1 for n in tree.nodes if n._fast) > 0 if fast else None))
    return rows


SEEDS = range(120)


@pytest.mark.parametrize("kind", sorted(GENERATORS))
def test_fast_path_on_and_off_tick_the_same_on_random_trees(kind):
    make = GENERATORS[kind]
    specialised = 0
    for seed in SEEDS:
        case = make(seed)
        fast, slow = _run(case, True), _run(case, False)
        if fast[-1] == ("fast nodes", True):
            specialised += 1
        assert fast[:-1] == slow[:-1], f"{kind} {case.describe()}\nfast: {fast}\nslow: {slow}"
    # the comparison means something only if the fast path was really used
    assert specialised > len(SEEDS) // 2, specialised


def test_the_random_trees_cover_the_shapes_the_fast_path_treats_specially():
    kinds: set[str] = set()
    wide = chains = guarded_controls = 0
    for make in GENERATORS.values():
        for seed in SEEDS:
            tree = bt_interp.loads(make(seed).xml, registry=make_bt_interp_registry(Leaves(make(seed).script)),
                                   clock=ManualClock())
            for n in tree.nodes:
                if type(n) in fastpath._SHAPES:
                    kinds.update(fastpath._kind(c) for c in n.children)
                    wide += len(n.children) > fastpath.MAX_CHILDREN
                    guarded_controls += n._guarded
            chains += len(fastpath._chains(tree.nodes))
    assert kinds == {"L", "N", "P", "G", "S", "F", "Y"}
    assert wide > 50 and chains > 20 and guarded_controls > 100, (wide, chains, guarded_controls)
