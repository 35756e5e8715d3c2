"""benchmarks/anchors.py, the object-oriented floor tick_bench compares bt_interp with, has
bt_interp's semantics: the same trees, ticked side by side, give the same root status, the same
status of every node after every tick, and the same leaf calls and generator cleanups in the
same order. Its node-tick counter counts what the benchmark shapes define."""

from __future__ import annotations

import random
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import anchors  # noqa: E402
import common  # noqa: E402
import tick_bench  # noqa: E402

import bt_interp  # noqa: E402
from bt_interp.engine import fastpath  # noqa: E402

KINDS = ("Sequence", "Fallback", "ReactiveSequence", "ReactiveFallback")


def random_tree(rng: random.Random, depth: int = 0):
    """('control', kind, children) or ('leaf', role, script): a condition or action answers from
    its script in turn; a generator action runs `steps` ticks, then returns `result`."""
    if depth >= 3 or (depth and rng.random() < 0.35):
        role = rng.choice(("condition", "action", "generator"))
        if role == "generator":
            return ("leaf", role, (rng.randint(0, 2), rng.random() < 0.6))
        return ("leaf", role, tuple(rng.random() < 0.5 for _ in range(rng.randint(1, 3))))
    # ReactiveSequence/ReactiveFallback may hold at most one child that can be RUNNING at a time
    # without BT.CPP's multiple-running exception in play; bt_interp follows BT.CPP there too
    return ("control", rng.choice(KINDS), tuple(random_tree(rng, depth + 1)
                                                for _ in range(rng.randint(1, 4))))


def leaves_of(spec, out=None):
    out = [] if out is None else out
    if spec[0] == "leaf":
        out.append(spec)
    else:
        for c in spec[2]:
            leaves_of(c, out)
    return out


def leaf_functions(spec, log):
    """One function per leaf, in file order, logging ("call"|"start"|"step"|"close", i)."""
    fns = []
    for i, (_, role, script) in enumerate(leaves_of(spec)):
        if role == "generator":
            steps, result = script

            def gen(i=i, steps=steps, result=result):
                log.append(("start", i))
                try:
                    for _ in range(steps):
                        yield
                        log.append(("step", i))
                except GeneratorExit:
                    log.append(("close", i))
                    raise
                return result
            fns.append((role, gen))
        else:
            calls = [0]

            def fn(i=i, script=script, calls=calls):
                log.append(("call", i))
                r = script[calls[0] % len(script)]
                calls[0] += 1
                return r
            fns.append((role, fn))
    return fns


def to_xml(spec) -> str:
    serial = iter(range(1 << 20))

    def emit(s):
        if s[0] == "leaf":
            return f"<L{next(serial)}/>"
        return f"<{s[1]}>" + "".join(emit(c) for c in s[2]) + f"</{s[1]}>"
    return (f'<root BTCPP_format="4" main_tree_to_execute="Main"><BehaviorTree ID="Main">{emit(spec)}'
            "</BehaviorTree></root>")


def bt_interp_tree(spec, log):
    reg = bt_interp.Registry()
    for i, (role, fn) in enumerate(leaf_functions(spec, log)):
        (reg.condition if role == "condition" else reg.action)(f"L{i}")(fn)
    return bt_interp.loads(to_xml(spec), registry=reg, clock=bt_interp.ManualClock())


def anchors_tree(spec, log):
    fns = iter(leaf_functions(spec, log))

    def build(s, i=iter(range(1 << 20))):
        n = next(i)
        if s[0] == "leaf":
            role, fn = next(fns)
            cls = {"condition": anchors.Condition, "action": anchors.Action,
                   "generator": anchors.GeneratorAction}[role]
            return cls(f"n{n}", fn)
        return anchors.CONTROLS[s[1]](f"n{n}", [build(c) for c in s[2]])
    return anchors.Tree(build(spec))


def statuses(nodes):
    return [n.status.name for n in nodes]


TREES = [random_tree(random.Random(seed)) for seed in range(150)]


@pytest.mark.parametrize("fast", [False, True], ids=["fastpath-off", "fastpath-on"])
def test_anchors_ticks_as_bt_interp_does(fast):
    compared = 0
    for spec in TREES:
        a_log: list = []
        b_log: list = []
        if fast:
            b = bt_interp_tree(spec, b_log)
        else:
            with fastpath.disabled():
                b = bt_interp_tree(spec, b_log)
        a = anchors_tree(spec, a_log)
        a_nodes = list(a.root.iter_nodes())
        assert len(a_nodes) == len(b.nodes)
        for t in range(8):
            assert a.tick().name == b.tick().name, (spec, t)
            assert a_log == b_log, (spec, t)
            if not fast:  # the fast path need not store an instant child's status
                assert statuses(a_nodes) == statuses(b.nodes), (spec, t)
        a.halt()
        b.halt()
        assert a_log == b_log, spec
        assert statuses(a_nodes) == ["IDLE"] * len(a_nodes)
        compared += 1
    assert compared == len(TREES)
    # the trees exercise halting: some generator was closed by a halt or a reset
    assert any(e[0] == "close" for spec in TREES[:40] for e in _closes(spec))


def _closes(spec):
    log: list = []
    a = anchors_tree(spec, log)
    for _ in range(8):
        a.tick()
    a.halt()
    return log


@pytest.mark.parametrize("shape", [common.wide(10), common.deep(5), common.auv((2, 3)), common.auv()],
                         ids=lambda s: f"{s.name}-{s.node_count()}")
def test_anchors_counts_the_node_ticks_the_shape_defines(shape):
    expected = [shape.first_tick_node_ticks, shape.node_ticks, shape.node_ticks]
    assert tick_bench.anchors_tick_counts(shape) == expected
    assert tick_bench.anchors_leaf_tick_counts(shape) == [tick_bench.leaf_ticks(shape, True),
                                                          tick_bench.leaf_ticks(shape),
                                                          tick_bench.leaf_ticks(shape)]
    # the counter is removed afterwards: ticking again counts nothing
    tree = tick_bench.build_anchors(shape)
    with anchors.counting_ticks() as counter:
        pass
    tree.tick()
    assert counter == [0]


def test_anchors_generator_action_is_halted_with_its_cleanup():
    log: list = []
    spec = ("control", "ReactiveSequence", (("leaf", "condition", (True, True, False)),
                                            ("leaf", "generator", (5, True))))
    a = anchors_tree(spec, log)
    assert [a.tick().name for _ in range(3)] == ["RUNNING", "RUNNING", "FAILURE"]
    assert log == [("call", 0), ("start", 1), ("call", 0), ("step", 1), ("call", 0), ("close", 1)]
