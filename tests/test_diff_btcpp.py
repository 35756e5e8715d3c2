"""Differential tests: bt_interp against BehaviorTree.CPP 4.8.2 (behaviortreepy).

Both engines load the same XML, get the same scripted leaves (btcpp_oracle), are
ticked a dozen times with tickExactlyOnce semantics and then halted; root
statuses and the ordered leaf event log must agree tick by tick. A failure
prints the seed (or case name), the XML, the leaf script and both runs:
reproduce with ``python tests/treegen.py SEED``.

Every disagreement is a bug in bt_interp unless it is a documented BT.CPP 4.8.2
bug (docs/btcpp-differences.md); those few cases are tested separately below and
say which side does what.
"""

from __future__ import annotations

import os

import pytest

pytest.importorskip("behaviortreepy")

from btcpp_oracle import Run, Script, run_bt_interp, run_btcpp  # noqa: E402
from treegen import generate  # noqa: E402

# BT_DIFF_SEEDS=5000 pytest tests/test_diff_btcpp.py runs a longer campaign by hand.
RANDOM_SEEDS = range(int(os.environ.get("BT_DIFF_SEEDS", "400")))
TICKS = 12


def xml_of(body: str, *subtrees: tuple[str, str]) -> str:
    extra = "".join(f'<BehaviorTree ID="{tid}">{sub}</BehaviorTree>' for tid, sub in subtrees)
    return ('<root BTCPP_format="4" main_tree_to_execute="Main">'
            f'<BehaviorTree ID="Main">{body}</BehaviorTree>{extra}</root>')


def report(title: str, xml: str, script: Script, expected: Run, actual: Run) -> str:
    return (f"{title}\n{xml}\nscript:\n{script.describe()}\n"
            f"BT.CPP 4.8.2:\n{expected.format()}\nbt_interp:\n{actual.format()}")


def assert_same(title: str, xml: str, script: Script, ticks: int = TICKS) -> Run:
    expected = run_btcpp(xml, script, ticks)
    actual = run_bt_interp(xml, script, ticks)
    if expected.comparable() != actual.comparable():
        pytest.fail(report(title, xml, script, expected, actual), pytrace=False)
    return expected


@pytest.mark.parametrize("seed", RANDOM_SEEDS)
def test_random_tree(seed: int) -> None:
    case = generate(seed)
    assert_same(f"seed {seed} (python tests/treegen.py {seed})", case.xml, case.script)


# ----------------------------------------------------------------------------------
# Hand-written cases: each targets one rule that random trees hit only by luck.
# ----------------------------------------------------------------------------------

S, F = "SUCCESS", "FAILURE"


def sc(conditions: dict | None = None, actions: dict | None = None,
       readers: dict | None = None) -> Script:
    return Script({k: tuple(v) for k, v in (conditions or {}).items()},
                  {k: tuple(v) for k, v in (actions or {}).items()},
                  dict(readers or {}))


FOCUSED: dict[str, tuple[str, Script]] = {
    # --- halting: order of onHalted, nested reactive nodes ------------------------
    "reactive-fallback-halts-running-sequence": (
        xml_of("<ReactiveFallback><C0/><Sequence><A0/><A1/></Sequence><A2/></ReactiveFallback>"),
        sc({"C0": [F, F, F, S]}, {"A0": [(1, S)], "A1": [(5, S)], "A2": [(0, S)]})),
    "reactive-sequence-halts-parallel-children-in-order": (
        xml_of('<ReactiveSequence><C0/><Parallel success_count="-1" failure_count="1">'
               "<A0/><A1/><A2/></Parallel></ReactiveSequence>"),
        sc({"C0": [S, S, F]}, {"A0": [(4, S)], "A1": [(4, S)], "A2": [(4, S)]})),
    "nested-reactive-inner-halt-then-outer": (
        xml_of("<ReactiveSequence><C0/><ReactiveFallback><C1/><Sequence><A0/></Sequence>"
               "</ReactiveFallback><A1/></ReactiveSequence>"),
        sc({"C0": [S, S, S, S, F], "C1": [F, F, S, F, F, F]}, {"A0": [(2, S)], "A1": [(3, S)]})),
    "reactive-sequence-two-children-alternate-running": (
        xml_of("<ReactiveSequence><A0/><A1/></ReactiveSequence>"),
        sc(actions={"A0": [(0, S), (1, S)], "A1": [(2, S)]})),
    "tree-halt-nested-subtree-parallel": (
        xml_of('<Sequence><A0/><SubTree ID="Sub"/></Sequence>',
               ("Sub", '<Parallel success_count="2" failure_count="2"><A1/><Inverter><A2/>'
                       "</Inverter><RetryUntilSuccessful num_attempts=\"3\"><A3/>"
                       "</RetryUntilSuccessful></Parallel>")),
        sc(actions={"A0": [(1, S)], "A1": [(9, S)], "A2": [(9, S)], "A3": [(0, F), (9, S)]})),
    "while-do-else-switches-branch-and-halts": (
        xml_of("<WhileDoElse><C0/><A0/><A1/></WhileDoElse>"),
        sc({"C0": [S, S, F, F, S]}, {"A0": [(3, S)], "A1": [(3, S)]})),
    "switch-halts-previous-branch-when-variable-changes": (
        xml_of('<ReactiveSequence><IfThenElse><C0/><SetBlackboard value="1" output_key="v"/>'
               '<SetBlackboard value="2" output_key="v"/></IfThenElse>'
               '<Switch2 variable="{v}" case_1="1" case_2="2.0"><A0/><A1/><A2/></Switch2>'
               "</ReactiveSequence>"),
        sc({"C0": [S, S, F, F, S]}, {"A0": [(3, S)], "A1": [(3, F)], "A2": [(0, S)]})),
    # --- IDLE reset and re-ticking completed nodes --------------------------------
    "sequence-resets-children-after-success": (
        xml_of("<Sequence><A0/><C0/><A1/></Sequence>"),
        sc({"C0": [S, F]}, {"A0": [(1, S)], "A1": [(0, S), (1, F)]})),
    "while-do-else-reticks-completed-condition-action": (
        # BT.CPP does not call onStart again on a SUCCESS (not yet reset) stateful action
        xml_of("<WhileDoElse><A0/><A1/></WhileDoElse>"),
        sc(actions={"A0": [(0, S), (0, F)], "A1": [(2, S)]})),
    "sequence-with-memory-keeps-index-across-failure": (
        xml_of("<SequenceWithMemory><A0/><C0/><A1/></SequenceWithMemory>"),
        sc({"C0": [S, F, S]}, {"A0": [(1, S)], "A1": [(1, F), (1, S)]})),
    "async-sequence-yields-after-each-child": (
        xml_of("<AsyncSequence><C0/><A0/><C1/><AlwaysSuccess/></AsyncSequence>"),
        sc({"C0": [S], "C1": [S, F]}, {"A0": [(0, S), (1, S)]})),
    "async-fallback-yields-after-each-failure": (
        xml_of("<AsyncFallback><C0/><A0/><C1/></AsyncFallback>"),
        sc({"C0": [F], "C1": [F, S]}, {"A0": [(0, F), (1, F)]})),
    "sequence-with-memory-yields-after-instant-success": (
        xml_of("<SequenceWithMemory><C0/><C1/><C2/></SequenceWithMemory>"),
        sc({"C0": [S], "C1": [S], "C2": [F, S]})),
    # --- Parallel thresholds ------------------------------------------------------
    "parallel-success-2-of-3": (
        xml_of('<Parallel success_count="2" failure_count="2"><A0/><A1/><A2/></Parallel>'),
        sc(actions={"A0": [(1, S)], "A1": [(3, F)], "A2": [(2, S), (0, F)]})),
    "parallel-negative-thresholds": (
        xml_of('<Parallel success_count="-2" failure_count="-1"><A0/><C0/><A1/></Parallel>'),
        sc({"C0": [F, S]}, {"A0": [(2, S)], "A1": [(1, F), (0, S)]})),
    "parallel-zero-success-threshold": (
        xml_of('<Parallel success_count="0" failure_count="1"><A0/><A1/></Parallel>'),
        sc(actions={"A0": [(1, S)], "A1": [(1, S)]})),
    "parallel-zero-failure-threshold": (
        xml_of('<Parallel success_count="2" failure_count="0"><A0/><A1/></Parallel>'),
        sc(actions={"A0": [(1, S)], "A1": [(1, S)]})),
    "parallel-threshold-larger-than-children-raises": (
        xml_of('<Parallel success_count="3" failure_count="1"><A0/><A1/></Parallel>'),
        sc(actions={"A0": [(1, S)], "A1": [(1, S)]})),
    "parallel-deep-threshold-error-after-leaves": (
        xml_of('<Sequence><A0/><Parallel success_count="1" failure_count="3"><C0/><C1/>'
               "</Parallel></Sequence>"),
        sc({"C0": [S], "C1": [S]}, {"A0": [(1, S)]})),
    "parallel-skipped-children-count-toward-negative-success": (
        xml_of('<Parallel success_count="-1" failure_count="1"><RunOnce><C0/></RunOnce>'
               "<A0/></Parallel>"),
        sc({"C0": [S]}, {"A0": [(1, S), (2, S)]})),
    "parallel-all-max-failures": (
        xml_of('<ParallelAll max_failures="2"><A0/><A1/><C0/></ParallelAll>'),
        sc({"C0": [F, S]}, {"A0": [(1, F), (2, S)], "A1": [(2, S), (0, F)]})),
    "parallel-all-negative-max-failures": (
        xml_of('<ParallelAll max_failures="-1"><A0/><C0/></ParallelAll>'),
        sc({"C0": [F, S, F]}, {"A0": [(1, F), (2, S)]})),
    # --- Repeat / Retry counts ----------------------------------------------------
    "repeat-3-over-instant-condition": (
        xml_of('<Repeat num_cycles="3"><C0/></Repeat>'), sc({"C0": [S, S, S, S, F]})),
    "repeat-3-over-running-action": (
        xml_of('<Repeat num_cycles="3"><A0/></Repeat>'), sc(actions={"A0": [(1, S), (0, S), (2, F)]})),
    "repeat-forever": (
        xml_of('<Repeat num_cycles="-1"><A0/></Repeat>'), sc(actions={"A0": [(1, S), (0, S)]})),
    "repeat-zero": (xml_of('<Repeat num_cycles="0"><A0/></Repeat>'), sc(actions={"A0": [(1, S)]})),
    "retry-3": (
        xml_of('<RetryUntilSuccessful num_attempts="3"><A0/></RetryUntilSuccessful>'),
        sc(actions={"A0": [(0, F), (1, F), (0, F), (1, S)]})),
    "retry-forever-over-condition": (
        xml_of('<RetryUntilSuccessful num_attempts="-1"><C0/></RetryUntilSuccessful>'),
        sc({"C0": [F, F, F, S]})),
    "keep-running-until-failure": (
        xml_of("<KeepRunningUntilFailure><A0/></KeepRunningUntilFailure>"),
        sc(actions={"A0": [(0, S), (1, S), (0, F)]})),
    # --- RunOnce and SKIPPED propagation (without scripting) -----------------------
    "run-once-then-skip-makes-sequence-skipped": (
        xml_of("<Sequence><RunOnce><A0/></RunOnce></Sequence>"), sc(actions={"A0": [(1, F)]})),
    "run-once-then-skip-false-repeats-status": (
        xml_of('<Fallback><RunOnce then_skip="false"><A0/></RunOnce><C0/></Fallback>'),
        sc({"C0": [S, F]}, actions={"A0": [(1, F)]})),
    "skipped-child-in-reactive-and-fallback": (
        xml_of("<ReactiveFallback><RunOnce><C0/></RunOnce><Fallback><RunOnce><C1/></RunOnce>"
               "<A0/></Fallback></ReactiveFallback>"),
        sc({"C0": [F], "C1": [F]}, {"A0": [(1, F), (0, S)]})),
    "skipped-through-decorators-and-switch": (
        xml_of('<Sequence><Inverter><RunOnce><C0/></RunOnce></Inverter>'
               '<Switch2 variable="{v}" case_1="1" case_2="2"><C1/><C1/>'
               "<Repeat num_cycles=\"2\"><RunOnce><C2/></RunOnce></Repeat></Switch2></Sequence>"),
        sc({"C0": [F], "C1": [S], "C2": [S]})),
    # --- blackboard: SubTree scoping, remapping -------------------------------------
    "subtree-remapping-modes": (
        xml_of('<Sequence><SetBlackboard value="1" output_key="x"/>'
               '<SetBlackboard value="2" output_key="y"/>'
               '<SubTree ID="Sub"/><SubTree ID="Sub" a="{x}" b="{=}"/>'
               '<SubTree ID="Sub" a="lit" _autoremap="true"/><K0/><K1/><K2/></Sequence>',
               ("Sub", '<Sequence><ForceSuccess><K3/></ForceSuccess><ForceSuccess><K4/>'
                       '</ForceSuccess><ForceSuccess><K5/></ForceSuccess>'
                       '<SetBlackboard value="9" output_key="b"/>'
                       '<SetBlackboard value="8" output_key="@r"/></Sequence>')),
        sc(readers={"K0": "b", "K1": "r", "K2": "x", "K3": "a", "K4": "b", "K5": "@x"})),
    "unset-blackboard-through-remap": (
        xml_of('<Sequence><SetBlackboard value="7" output_key="x"/>'
               '<SubTree ID="Sub" inner="{x}"/><ForceSuccess><K0/></ForceSuccess></Sequence>',
               ("Sub", '<Sequence><K1/><UnsetBlackboard key="inner"/>'
                       "<ForceSuccess><K2/></ForceSuccess></Sequence>")),
        sc(readers={"K0": "x", "K1": "inner", "K2": "inner"})),
    "switch-numeric-case-matching": (
        xml_of('<Sequence><SetBlackboard value="1.0" output_key="v"/>'
               '<Switch3 variable="{v}" case_1="a" case_2="1" case_3="2"><C0/><C1/><C2/><C3/>'
               "</Switch3></Sequence>"),
        sc({"C0": [S], "C1": [S], "C2": [S], "C3": [S]})),
    "switch-missing-variable-takes-default": (
        xml_of('<Switch2 variable="{nope}" case_1="1" case_2="2"><C0/><C1/><C2/></Switch2>'),
        sc({"C0": [S], "C1": [S], "C2": [F]})),
    "unset-ignores-root-prefix-and-autoremap": (
        xml_of('<Sequence><SetBlackboard value="3" output_key="x"/><UnsetBlackboard key="@x"/>'
               '<SubTree ID="Sub" _autoremap="true"/><ForceSuccess><K0/></ForceSuccess>'
               '<UnsetBlackboard key="x"/><K0/></Sequence>',
               ("Sub", '<UnsetBlackboard key="x"/>')),
        sc(readers={"K0": "x"})),
    "set-blackboard-root-prefix-from-subtree": (
        xml_of('<Sequence><SubTree ID="Sub"/><K0/></Sequence>',
               ("Sub", '<Sequence><SetBlackboard value="3" output_key="@x"/><K1/>'
                       "<ForceSuccess><K2/></ForceSuccess></Sequence>")),
        sc(readers={"K0": "x", "K1": "@x", "K2": "x"})),
    "set-blackboard-copy-from-missing-key-fails": (
        xml_of('<Fallback><SetBlackboard value="{nope}" output_key="y"/><K0/></Fallback>'),
        sc(readers={"K0": "y"})),
    # --- SKIPPED where a condition is expected: BT.CPP raises --------------------------
    "if-then-else-skipped-condition-raises": (
        xml_of("<IfThenElse><RunOnce><C0/></RunOnce><A0/><A1/></IfThenElse>"),
        sc({"C0": [S]}, {"A0": [(0, S)], "A1": [(0, F)]})),
    "while-do-else-skipped-condition-raises": (
        xml_of("<WhileDoElse><RunOnce><C0/></RunOnce><A0/><A1/></WhileDoElse>"),
        sc({"C0": [S]}, {"A0": [(0, S)], "A1": [(0, F)]})),
    # --- trees BT.CPP refuses ---------------------------------------------------------
    "reject-decorator-without-child": (xml_of("<Inverter/>"), sc()),
    "reject-decorator-with-two-children": (
        xml_of("<Inverter><C0/><C0/></Inverter>"), sc({"C0": [S]})),
    "reject-control-without-children": (xml_of("<Sequence/>"), sc()),
    "reject-leaf-with-child": (xml_of("<AlwaysSuccess><C0/></AlwaysSuccess>"), sc({"C0": [S]})),
    "reject-reactive-sequence-two-async-sequences": (
        xml_of("<ReactiveSequence><AsyncSequence><C0/></AsyncSequence>"
               "<AsyncSequence><C0/></AsyncSequence></ReactiveSequence>"), sc({"C0": [S]})),
    "reject-if-then-else-one-child": (xml_of("<IfThenElse><C0/></IfThenElse>"), sc({"C0": [S]})),
    "reject-switch-wrong-child-count": (
        xml_of('<Switch2 variable="1" case_1="1" case_2="2"><C0/><C0/></Switch2>'),
        sc({"C0": [S]})),
    "reject-unknown-node": (xml_of("<Sequence><NoSuchNode/></Sequence>"), sc()),
}


@pytest.mark.parametrize("name", sorted(FOCUSED))
def test_focused(name: str) -> None:
    xml, script = FOCUSED[name]
    assert_same(name, xml, script)


def test_rejections_are_rejections_in_btcpp() -> None:
    # The reject-* cases must really be refused by BT.CPP (at build or first tick),
    # otherwise they would compare nothing.
    for name in sorted(n for n in FOCUSED if n.startswith("reject-")):
        xml, script = FOCUSED[name]
        assert run_btcpp(xml, script).comparable() == ("fails before any leaf runs",), name


def test_generator_covers_every_deterministic_builtin() -> None:
    import re

    seen: set[str] = set()
    for seed in RANDOM_SEEDS:
        seen.update(re.findall(r"<(\w+)", generate(seed).xml))
    wanted = {"Sequence", "SequenceWithMemory", "ReactiveSequence", "Fallback",
              "ReactiveFallback", "AsyncSequence", "AsyncFallback", "Parallel", "ParallelAll",
              "IfThenElse", "WhileDoElse", "Switch2", "Switch3", "Switch4", "Switch5", "Switch6",
              "Inverter", "ForceSuccess", "ForceFailure", "Repeat", "RetryUntilSuccessful",
              "KeepRunningUntilFailure", "RunOnce", "SubTree", "AlwaysSuccess", "AlwaysFailure",
              "SetBlackboard", "UnsetBlackboard"}
    assert wanted <= seen, wanted - seen


# ----------------------------------------------------------------------------------
# Known BT.CPP 4.8.2 bugs: bt_interp follows the fixed behaviour (4.10).
# ----------------------------------------------------------------------------------

def test_switch_integer_prefix_bug_in_4_8_2() -> None:
    # 4.8.2 compares Switch cases with std::from_chars and ignores unparsed
    # trailing characters, so variable "1.5" equals case "1". 4.10 requires the
    # whole string to parse; bt_interp does too and takes the default branch.
    xml = xml_of('<Sequence><SetBlackboard value="1.5" output_key="v"/>'
                 '<Switch2 variable="{v}" case_1="1" case_2="2"><C0/><C1/><C2/></Switch2>'
                 "</Sequence>")
    script = sc({"C0": [S], "C1": [S], "C2": [F]})
    btcpp = run_btcpp(xml, script, 1)
    assert btcpp.ticks == [("SUCCESS", [("C0", "tick")])]          # the 4.8.2 bug
    ours = run_bt_interp(xml, script, 1)
    assert ours.ticks == [("FAILURE", [("C2", "tick")])], report(
        "switch prefix", xml, script, btcpp, ours)


def test_set_blackboard_copy_bug_in_btcpp() -> None:
    # BT.CPP gives entry x the type BT::Any at build time (it appears in the untyped
    # `value` port of the copying SetBlackboard) and then cannot store the string
    # "3" in it: the reader sees nothing on tick 0 and tick 1 throws. bt_interp
    # copies the value, as SetBlackboard's documentation says.
    xml = xml_of('<Sequence><SetBlackboard value="3" output_key="x"/>'
                 '<SetBlackboard value="{x}" output_key="y"/><K0/></Sequence>')
    script = sc(readers={"K0": "y"})
    btcpp = run_btcpp(xml, script, 2)
    assert btcpp.ticks == [("FAILURE", [])] and btcpp.error is not None      # the bug
    ours = run_bt_interp(xml, script, 2)
    assert ours.ticks == [("SUCCESS", [("K0", "3")])] * 2, report(
        "SetBlackboard copy", xml, script, btcpp, ours)


def test_set_blackboard_over_literal_subtree_port_bug_in_btcpp() -> None:
    # A literal SubTree port creates an untyped entry; BT.CPP's first SetBlackboard
    # to it re-types the entry as BT::Any, after which the value cannot be read as
    # a string and the second write throws. bt_interp just overwrites the value.
    xml = xml_of('<SubTree ID="Sub" y="1.0"/>',
                 ("Sub", '<Sequence><SetBlackboard value="3" output_key="y"/><K0/></Sequence>'))
    script = sc(readers={"K0": "y"})
    btcpp = run_btcpp(xml, script, 2)
    assert btcpp.ticks == [("FAILURE", [("K0", None)])] and btcpp.error is not None  # the bug
    ours = run_bt_interp(xml, script, 2)
    assert ours.ticks == [("SUCCESS", [("K0", "3")])] * 2, report(
        "SetBlackboard over a literal SubTree port", xml, script, btcpp, ours)
