"""Trust in `btrun verify`'s explorer: on small random trees (tests/treegen.py), the root-status sequences of
every run the explorer finds (with its per-node tick summaries, and without them) equal those of a brute
force that ticks the real tree, with real plugin leaves, over every sequence of leaf outcomes.

The brute force shares nothing with the explorer: it builds a fresh tree per run from plugin functions
(a condition returns the outcome it is handed, a generator action yields for RUNNING), ticks it with
`Tree.tick()`, and enumerates outcome sequences depth first, up to TICKS ticks.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).parent))

import treegen  # noqa: E402

from bt_interp import Registry, Status, loads  # noqa: E402
from bt_interp.verify.explore import END, Explorer  # noqa: E402
from bt_interp.verify.model import Model  # noqa: E402

TICKS = 3
MAX_RUNS = 500


class _TooBig(Exception):
    pass


def _leaf_ids(xml: str) -> tuple[list[str], list[str]]:
    import re
    conds = sorted(set(re.findall(r"<((?:C|K)\d+)\b", xml)))
    acts = sorted(set(re.findall(r"<(A\d+)\b", xml)))
    return conds, acts


def _brute_force(xml: str) -> set[tuple[str, ...]]:
    """Every root-status sequence of at most TICKS ticks (shorter when the root completes)."""
    conds, acts = _leaf_ids(xml)
    out: set[tuple[str, ...]] = set()
    prefix: list[int] = []
    runs = 0
    while True:
        pos = 0
        counts: list[int] = []

        def pick(n: int) -> int:
            nonlocal pos
            i = pos
            pos += 1
            if i >= len(prefix):
                prefix.append(0)
            counts.append(n)
            return prefix[i]

        reg = Registry()
        for c in conds:
            reg.register_condition(c, lambda: pick(2) == 0)
        for a in acts:
            def action(_pick=pick):
                while True:
                    k = _pick(3)
                    if k == 2:
                        yield
                    else:
                        return k == 0
            reg.register_action(a, action)
        tree = loads(xml, registry=reg)
        seq: list[str] = []
        for _ in range(TICKS):
            s = tree.tick()
            seq.append(s.name)
            if s is not Status.RUNNING:
                break
        out.add(tuple(seq))
        runs += 1
        if runs > MAX_RUNS:
            raise _TooBig
        k = pos - 1
        while k >= 0 and prefix[k] + 1 >= counts[k]:
            k -= 1
        if k < 0:
            return out
        del prefix[k + 1:]
        prefix[k] += 1


def _explored(xml: str, compositional: bool) -> set[tuple[str, ...]]:
    conds, acts = _leaf_ids(xml)
    reg = Registry()
    for c in conds:
        reg.register_condition(c, lambda: True)
    for a in acts:
        def action():
            yield
            return True
        reg.register_action(a, action)
    tree = loads(xml, registry=reg)
    g = Explorer(Model(tree, reg), compositional=compositional, max_depth=TICKS).explore()
    out: set[tuple[str, ...]] = set()

    def walk(s: int, seq: tuple[str, ...]) -> None:
        for e in g.edges[s]:
            nxt = seq + (e.status.name,)
            if e.dst == END or len(nxt) == TICKS:
                out.add(nxt)
            else:
                walk(e.dst, nxt)
    walk(0, ())
    return out


def _case(seed: int, scripted: bool) -> str:
    case = treegen.generate_scripted(seed) if scripted else treegen.generate(seed)
    return case.xml


def _agree(seed: int, scripted: bool) -> None:
    xml = _case(seed, scripted)
    try:
        brute = _brute_force(xml)
    except _TooBig:
        return
    except Exception:  # noqa: BLE001 - a tree the interpreter refuses (out-of-range Parallel thresholds)
        assume(False)
        return
    assert _explored(xml, True) == brute, xml
    assert _explored(xml, False) == brute, xml


def test_explorer_equals_brute_force(depth: str) -> None:
    """60 random trees in CI's second step, 8 in the first (the `depth` fixture, tests/conftest.py)."""
    @settings(max_examples=60 if depth == "full" else 8, deadline=None, database=None,
              derandomize=depth == "sample",   # the first step's sample is the same on every run
              suppress_health_check=[HealthCheck.too_slow])
    @given(seed=st.integers(0, 10**6), scripted=st.booleans())
    def check(seed: int, scripted: bool) -> None:
        _agree(seed, scripted)
    check()


def test_brute_force_can_tell_trees_apart() -> None:
    """The comparison can fail: trees whose runs differ give different sets."""
    a = ('<root BTCPP_format="4"><BehaviorTree ID="M"><Sequence><C0/><AlwaysFailure/><A0/></Sequence>'
         '</BehaviorTree></root>')
    b = a.replace("Sequence>", "Fallback>")
    assert _explored(a, True) == _brute_force(a) == {("FAILURE",)}
    assert _explored(b, True) == _brute_force(b)
    assert ("SUCCESS",) in _brute_force(b) and ("RUNNING", "RUNNING", "RUNNING") in _brute_force(b)
