"""Differential tests for the scripting layer: bt_interp against BehaviorTree.CPP 4.8.2.

Random trees (`treegen.generate_scripted`) mix scripted pre-conditions (`_failureIf`,
`_successIf`, `_skipIf`, `_while`), post-conditions (`_onSuccess`, `_onFailure`, `_post`,
`_onHalted`), Script / ScriptCondition / Precondition, the Loop* decorators (static
queues and a queue a Script writes to the blackboard), SkipUnlessUpdated /
WaitValueUpdate / WasEntryUpdated and SetBlackboard with every control node of
test_diff_btcpp. Both engines are ticked a dozen times and halted; the root status and
the ordered leaf event log of every tick, where a tick raised, and the final root
blackboard values of the keys the scripts write (read before the halt, rendered as
BT.CPP's ``get_string`` does) must agree. Reproduce a failing seed with
``python tests/treegen.py --scripted SEED``.

Every disagreement is a bug in bt_interp unless it is a BT.CPP 4.8.2 bug; those are
tested separately at the end, each saying what each side does and why. Not compared:
writes into entries that a typed port created when BT.CPP built the tree (a
``{key}`` in ``else``, ``entry``... ): BT.CPP types such entries and refuses or mangles
later writes of strings (see the SetBlackboard tests below), bt_interp's blackboard
is untyped.
"""

from __future__ import annotations

import os
import re

import pytest

pytest.importorskip("behaviortreepy")

from btcpp_oracle import Run, Script, run_bt_interp, run_btcpp  # noqa: E402
from treegen import FINAL_KEYS, generate_scripted  # noqa: E402

# BT_DIFF_SEEDS=5000 pytest tests/test_diff_scripted.py runs a longer campaign by hand.
RANDOM_SEEDS = range(int(os.environ.get("BT_DIFF_SEEDS", "400")))
TICKS = 12
S, F = "SUCCESS", "FAILURE"


def xml_of(body: str, *subtrees: tuple[str, str]) -> str:
    extra = "".join(f'<BehaviorTree ID="{tid}">{sub}</BehaviorTree>' for tid, sub in subtrees)
    return ('<root BTCPP_format="4" main_tree_to_execute="Main">'
            f'<BehaviorTree ID="Main">{body}</BehaviorTree>{extra}</root>')


def sc(conditions: dict | None = None, actions: dict | None = None,
       readers: dict | None = None) -> Script:
    return Script({k: tuple(v) for k, v in (conditions or {}).items()},
                  {k: tuple(v) for k, v in (actions or {}).items()},
                  dict(readers or {}))


def report(title: str, xml: str, script: Script, expected: Run, actual: Run) -> str:
    return (f"{title}\n{xml}\nscript:\n{script.describe()}\n"
            f"BT.CPP 4.8.2:\n{expected.format()}\nbt_interp:\n{actual.format()}")


def assert_same(title: str, xml: str, script: Script, keys=FINAL_KEYS, ticks: int = TICKS) -> Run:
    expected = run_btcpp(xml, script, ticks, list(keys))
    actual = run_bt_interp(xml, script, ticks, list(keys))
    if expected.comparable() != actual.comparable():
        pytest.fail(report(title, xml, script, expected, actual), pytrace=False)
    return expected


@pytest.mark.parametrize("seed", RANDOM_SEEDS)
def test_random_scripted_tree(seed: int) -> None:
    case = generate_scripted(seed)
    assert_same(f"seed {seed} (python tests/treegen.py --scripted {seed})", case.xml, case.script)


def test_generator_covers_the_scripting_layer() -> None:
    tags: set[str] = set()
    attrs: set[str] = set()
    for seed in RANDOM_SEEDS:
        xml = generate_scripted(seed).xml
        tags.update(re.findall(r"<(\w+)", xml))
        attrs.update(re.findall(r" (_\w+)=", xml))
    assert {"Script", "ScriptCondition", "Precondition", "LoopInt", "LoopDouble", "LoopString",
            "LoopBool", "SkipUnlessUpdated", "WaitValueUpdate", "WasEntryUpdated", "SetBlackboard",
            "SubTree", "ReactiveSequence", "ReactiveFallback", "Parallel", "WhileDoElse"} <= tags
    assert {"_failureIf", "_successIf", "_skipIf", "_while", "_onSuccess", "_onFailure", "_post",
            "_onHalted", "_autoremap"} <= attrs


def test_random_trees_mostly_run() -> None:
    # a campaign where most trees fail at once would compare little
    early = sum(run_btcpp(c.xml, c.script, 1).comparable() == ("fails before any leaf runs",)
                for c in map(generate_scripted, range(100)))
    assert early < 25, early


# ----------------------------------------------------------------------------------
# Hand-written cases: one rule each (keys are read from the root blackboard at the end)
# ----------------------------------------------------------------------------------

FOCUSED: dict[str, tuple[str, Script]] = {
    # --- UnsetBlackboard: the key is looked up as written, `@x` included (BT.CPP 4.8 erases only a
    # local entry of that exact name, so `@x` is left set: a no-op, here as there) ----------------
    "unset-blackboard-of-an-at-key-leaves-it-set": (
        xml_of('<Sequence><Script code="@x := 5; y := 3; @z := 1"/><UnsetBlackboard key="@x"/>'
               '<UnsetBlackboard key="y"/><UnsetBlackboard key="z"/><UnsetBlackboard key="nothing"/></Sequence>',),
        sc()),
    "unset-blackboard-in-a-subtree-of-an-at-key": (
        xml_of('<Sequence><Script code="@x := 5"/><SubTree ID="Sub"/></Sequence>',
               ("Sub", '<Sequence><Script code="s := 1"/><UnsetBlackboard key="@x"/><UnsetBlackboard key="x"/>'
                       '</Sequence>')),
        sc()),
    # --- pre-conditions: only when IDLE, in BT.CPP's order ---------------------------
    "failureIf-before-successIf-before-skipIf": (
        xml_of('<Sequence><Script code="n := 0"/><Fallback>'
               '<C0 _failureIf="n == 0" _successIf="n == 0" _skipIf="n == 0"/>'
               '<Script code="n += 1"/></Fallback>'
               '<C1 _successIf="n == 1" _skipIf="n == 1"/><K0/></Sequence>'),
        sc({"C0": [S], "C1": [F]}, readers={"K0": "n"})),
    "skipIf-not-rechecked-while-running": (
        xml_of('<Sequence><Script code="n := 0"/><ReactiveSequence><Script code="n += 1"/>'
               '<A0 _skipIf="n &gt; 1"/></ReactiveSequence></Sequence>'),
        sc(actions={"A0": [(3, S)]})),
    "while-false-halts-running-node-runs-onHalted-returns-skipped": (
        xml_of('<Sequence><Script code="n := 0; h := 0"/><ReactiveSequence><Script code="n += 1"/>'
               '<Sequence _while="n &lt; 3" _onHalted="h := n"><A0/><A1/></Sequence>'
               '</ReactiveSequence></Sequence>'),
        sc(actions={"A0": [(1, S)], "A1": [(5, S)]})),
    "while-false-when-idle-skips-without-ticking": (
        xml_of('<Sequence><Script code="f := false"/><A0 _while="f"/><C0/></Sequence>'),
        sc({"C0": [S]}, {"A0": [(0, S)]})),
    "precondition-result-runs-post-conditions": (
        xml_of('<Sequence><Script code="n := 0; m := 0; p := 0"/>'
               '<ForceSuccess><C0 _failureIf="true" _onFailure="m += 1" _onSuccess="m := 99" _post="p += 1"/>'
               '</ForceSuccess><C1 _successIf="true" _onSuccess="n += 1" _post="p += 10"/>'
               '<C2 _skipIf="true" _post="p := 1000"/></Sequence>'),
        sc({"C0": [S], "C1": [F], "C2": [F]})),
    "post-conditions-order-onSuccess-then-post": (
        xml_of('<Sequence><Script code="s := \'\'"/><AlwaysSuccess _post="s := s .. \'p\'" '
               '_onSuccess="s := s .. \'s\'"/><ForceSuccess><AlwaysFailure _post="s := s .. \'P\'" '
               '_onFailure="s := s .. \'F\'"/></ForceSuccess></Sequence>'),
        sc()),
    "no-post-conditions-while-running": (
        xml_of('<Sequence><Script code="n := 0"/><A0 _post="n += 1" _onSuccess="n += 10"/></Sequence>'),
        sc(actions={"A0": [(2, S)]})),
    "onHalted-on-reactive-halt": (
        xml_of('<Sequence><Script code="h := 0"/><ReactiveFallback><C0/>'
               '<A0 _onHalted="h += 1"/></ReactiveFallback></Sequence>'),
        sc({"C0": [F, F, S, F, S]}, {"A0": [(5, S)]})),
    "preconditions-on-subtree-use-the-parent-scope": (
        xml_of('<Sequence><Script code="n := 1; m := 0"/><SubTree ID="Sub" _skipIf="n == 2" '
               '_onSuccess="n += 1"/><K0/></Sequence>',
               ("Sub", '<Script code="n := 5; @m += 1"/>')),
        sc(readers={"K0": "n"})),
    "skipped-node-stays-idle-and-is-checked-again": (
        xml_of('<Sequence><Script code="n := 0"/><ReactiveSequence>'
               '<A0 _skipIf="n == 1" _onSuccess="n += 1"/><Script code="n := 1"/>'
               '</ReactiveSequence></Sequence>'),
        sc(actions={"A0": [(1, S), (1, F)]})),
    "script-runtime-error-raises": (
        xml_of('<Sequence><C0/><Script code="nope += 1"/></Sequence>'), sc({"C0": [S]})),
    "precondition-runtime-error-raises": (
        xml_of('<Sequence><C0/><C1 _skipIf="nope"/></Sequence>'), sc({"C0": [S], "C1": [S]})),
    # --- Script, ScriptCondition, Precondition -------------------------------------------
    "empty-script-is-a-no-op": (
        xml_of('<Sequence><Script code=""/><C0/></Sequence>'), sc({"C0": [S]})),
    "script-condition-values": (
        xml_of('<Sequence><Script code="n := 2; s := \'a\'"/><ScriptCondition code="n &gt; 1"/>'
               '<Fallback><ScriptCondition code="s == \'b\'"/><C0/></Fallback>'
               '<ScriptCondition code="n := n + 1; n == 3"/></Sequence>'),
        sc({"C0": [S, F]})),
    "script-condition-string-value-raises": (
        xml_of('<Sequence><C0/><ScriptCondition code="\'a\'"/></Sequence>'), sc({"C0": [S]})),
    "precondition-checked-once-per-activation": (
        xml_of('<Sequence><Script code="n := 1"/><Precondition if="n == 1">'
               '<Sequence><A0/><Script code="n := 2"/><A1/></Sequence></Precondition></Sequence>'),
        sc(actions={"A0": [(1, S)], "A1": [(1, S)]})),
    "precondition-else-statuses": (
        xml_of('<Sequence><Script code="f := false"/>'
               '<Precondition if="f" else="SKIPPED"><C0/></Precondition>'
               '<Precondition if="f" else="SUCCESS"><C0/></Precondition>'
               '<Precondition if="!f" else="FAILURE"><C1/></Precondition>'
               '<Precondition if="f" else="RUNNING"><C0/></Precondition></Sequence>'),
        sc({"C0": [F], "C1": [S]})),
    "precondition-else-idle-raises": (
        xml_of('<Sequence><C0/><Precondition if="false" else="IDLE"><C0/></Precondition></Sequence>'),
        sc({"C0": [S]})),
    "precondition-else-unknown-is-rejected": (
        xml_of('<Precondition if="false" else="NOPE"><C0/></Precondition>'), sc({"C0": [S]})),
    # --- Loop* ------------------------------------------------------------------------
    "loop-int-static-queue": (
        xml_of('<Sequence><Script code="n := 0"/><LoopInt queue="1;2;3" value="{vi}">'
               '<Script code="n += vi"/></LoopInt><K0/></Sequence>'),
        sc(readers={"K0": "vi"})),
    "loop-child-failure-ends-the-loop": (
        xml_of('<LoopString queue="a;b;c" value="{vs}"><Sequence><K0/><C0/></Sequence></LoopString>'),
        sc({"C0": [S, F, S]}, readers={"K0": "vs"})),
    "loop-running-child-keeps-the-value": (
        xml_of('<LoopDouble queue="1.5;2;-0.25" value="{vd}"><Sequence><K0/><A0/></Sequence></LoopDouble>'),
        sc(actions={"A0": [(1, S), (0, S)]}, readers={"K0": "vd"})),
    "loop-bool-values": (
        xml_of('<LoopBool queue="true;false;1;0" value="{vb}"><K0/></LoopBool>'),
        sc(readers={"K0": "vb"})),
    "loop-empty-queue-if-empty": (
        xml_of('<Sequence><LoopInt queue="" value="{vi}" if_empty="SKIPPED"><C0/></LoopInt><C1/>'
               '<LoopInt queue="" value="{vi}" if_empty="FAILURE"><C0/></LoopInt></Sequence>'),
        sc({"C0": [S], "C1": [S]})),
    "loop-queue-written-by-a-script": (
        xml_of('<Sequence><Script code="q := \'3;1\'; n := 0"/><LoopInt queue="{q}" value="{vi}">'
               '<Script code="n += vi"/></LoopInt><K0/></Sequence>'),
        sc(readers={"K0": "vi"})),
    "loop-queue-entry-missing-raises": (
        xml_of('<Sequence><C0/><LoopInt queue="{q}" value="{vi}"><C0/></LoopInt></Sequence>'),
        sc({"C0": [S]})),
    "loop-bad-static-queue-is-rejected": (
        xml_of('<LoopInt queue="1;a" value="{vi}"><C0/></LoopInt>'), sc({"C0": [S]})),
    # --- *Updated ---------------------------------------------------------------------
    "skip-unless-updated": (
        xml_of('<Sequence><Script code="n := 0"/><IfThenElse><C0/><Script code="n += 1"/>'
               '<AlwaysSuccess/></IfThenElse><SkipUnlessUpdated entry="n"><C1/></SkipUnlessUpdated>'
               '</Sequence>'),
        sc({"C0": [S, F, F, S], "C1": [S, F]})),
    "skip-unless-updated-missing-entry-skips": (
        xml_of('<Sequence><SkipUnlessUpdated entry="{nope}"><C0/></SkipUnlessUpdated><C1/></Sequence>'),
        sc({"C0": [S], "C1": [S]})),
    "wait-value-update": (
        xml_of('<Sequence><Script code="n := 0"/><ReactiveSequence><IfThenElse><C0/>'
               '<Script code="n += 1"/><AlwaysSuccess/></IfThenElse>'
               '<WaitValueUpdate entry="{n}"><C1/></WaitValueUpdate></ReactiveSequence></Sequence>'),
        sc({"C0": [F, F, S, F], "C1": [S]})),
    "wait-value-update-keeps-ticking-a-running-child": (
        xml_of('<Sequence><Script code="n := 0"/><WaitValueUpdate entry="n"><A0/></WaitValueUpdate>'
               '</Sequence>'),
        sc(actions={"A0": [(2, S)]})),
    "was-entry-updated": (
        xml_of('<Sequence><Script code="n := 0"/><Fallback><C0/><Script code="n := 1"/></Fallback>'
               '<ForceSuccess><WasEntryUpdated entry="n"/></ForceSuccess>'
               '<WasEntryUpdated entry="{n}"/></Sequence>'),
        sc({"C0": [F, S, S]})),
    "was-entry-updated-subtree-remapped": (
        xml_of('<Sequence><Script code="n := 0"/><SubTree ID="Sub" k="{n}"/>'
               '<Script code="n += 1"/></Sequence>',
               ("Sub", '<Fallback><WasEntryUpdated entry="k"/><C0/></Fallback>')),
        sc({"C0": [S]})),
}

FOCUSED_KEYS = ("n", "m", "p", "h", "s", "f", "vi", "vd", "vs", "vb")


@pytest.mark.parametrize("name", sorted(FOCUSED))
def test_focused(name: str) -> None:
    xml, script = FOCUSED[name]
    assert_same(name, xml, script, FOCUSED_KEYS)


def test_focused_cases_are_not_vacuous() -> None:
    # the cases about errors must really fail in BT.CPP, the others must really run
    for name, (xml, script) in FOCUSED.items():
        run = run_btcpp(xml, script, 4, list(FOCUSED_KEYS))
        failing = run.rejected is not None or run.error is not None
        assert failing == name.endswith(("-raises", "-rejected")), (name, run.format())


# ----------------------------------------------------------------------------------
# Fixed bt_interp bugs found by this harness (kept as exact expectations)
# ----------------------------------------------------------------------------------

def _fails_at_tick_time(body: str, message: str) -> None:
    """A tick-time error is the node's FAILURE (reported once), or stops a strict run (exit 3)."""
    from bt_interp import Status, loads
    from bt_interp.core.errors import NodeExecutionError

    text = xml_of(body)
    tree = loads(text)
    assert tree.tick() is Status.FAILURE
    (rec,) = tree.plugin_errors.values()
    assert message in rec.error.message
    with pytest.raises(NodeExecutionError) as err:
        loads(text, strict=True).tick()
    assert message in str(err.value) and err.value.exit_code == 3


def test_precondition_else_idle_is_an_error_not_a_status() -> None:
    _fails_at_tick_time('<Precondition if="false" else="IDLE"><AlwaysSuccess/></Precondition>',
                        "port 'else' is IDLE, which a node may not return")


def test_precondition_else_unknown_status_is_a_located_build_error() -> None:
    from bt_interp import loads
    from bt_interp.core.errors import LoadError

    with pytest.raises(LoadError) as err:
        loads(xml_of('<Precondition if="false" else="NOPE"><AlwaysSuccess/></Precondition>'))
    text = str(err.value)
    assert "else" in text and "NOPE" in text and ":1:" in text


def test_loop_queue_entry_missing_is_an_error() -> None:
    _fails_at_tick_time('<LoopInt queue="{q}" value="{v}"><AlwaysSuccess/></LoopInt>',
                        "reads blackboard entry 'q', which is not set")


def test_empty_script_succeeds() -> None:
    from bt_interp import Status, loads

    assert loads(xml_of('<Script code=""/>')).tick() is Status.SUCCESS


# ----------------------------------------------------------------------------------
# BT.CPP 4.8.2 bugs: bt_interp does what the documentation says; each test shows both
# ----------------------------------------------------------------------------------

def test_halt_tree_runs_every_onHalted_bug_in_btcpp() -> None:
    # Tree::haltTree() halts the root, then calls haltNode() on *every* node "just in
    # case, this should be no-op" (4.8.2 and 4.10): every `_onHalted` runs, the root's
    # twice, although nothing was running. bt_interp runs `_onHalted` only for nodes
    # that are halted while RUNNING (the documented meaning).
    xml = xml_of('<Sequence _onHalted="h := h + 1"><Script code="h := 0; g := 0"/>'
                 '<AlwaysSuccess _onHalted="g := g + 1"/></Sequence>')
    import behaviortreepy as bt

    factory = bt.BehaviorTreeFactory()
    tree = factory.create_tree_from_text(xml)
    tree.tick_exactly_once()
    tree.halt_tree()
    bb = tree.root_blackboard()
    assert (bb.get_string("h"), bb.get_string("g")) == ("2", "1")      # the bug

    from bt_interp import loads

    ours = loads(xml)
    ours.tick()
    ours.halt()
    assert (ours.blackboard["h"], ours.blackboard["g"]) == (0, 0)


def test_halted_skip_unless_updated_does_not_halt_its_child_bug_in_4_8_2() -> None:
    # 4.8.2's EntryUpdatedDecorator::halt() forgets DecoratorNode::halt(): the RUNNING
    # child is never halted and resumes (onRunning) when the entry changes again. 4.10
    # fixed it; bt_interp halts the child (A0:halt on tick 1, a fresh start on tick 2).
    xml = xml_of('<Sequence><Script code="n := 1"/><ReactiveFallback><C0/>'
                 '<SkipUnlessUpdated entry="n"><A0/></SkipUnlessUpdated></ReactiveFallback></Sequence>')
    script = sc({"C0": [F, S, F]}, {"A0": [(3, S)]})
    btcpp = run_btcpp(xml, script, 3)
    assert [e for _, e in btcpp.ticks] == [
        [("C0", "tick"), ("A0", "start")], [("C0", "tick")], [("C0", "tick"), ("A0", "run")]]
    ours = run_bt_interp(xml, script, 3)
    assert [e for _, e in ours.ticks] == [
        [("C0", "tick"), ("A0", "start")], [("C0", "tick"), ("A0", "halt")],
        [("C0", "tick"), ("A0", "start")]], report("SkipUnlessUpdated halt", xml, script, btcpp, ours)


def test_entry_port_breaks_set_blackboard_bug_in_btcpp() -> None:
    # `entry="{x}"` (an InputPort<BT::Any>) creates x as a BT::Any entry when the tree is
    # built; SetBlackboard then tries convertFromString<BT::Any> and throws. bt_interp
    # writes the string, and SkipUnlessUpdated sees the update.
    xml = xml_of('<Sequence><SetBlackboard output_key="x" value="3"/>'
                 '<SkipUnlessUpdated entry="{x}"><C0/></SkipUnlessUpdated></Sequence>')
    script = sc({"C0": [S]})
    btcpp = run_btcpp(xml, script, 2)
    assert btcpp.ticks == [] and btcpp.error is not None and btcpp.error[0] == 0    # the bug
    ours = run_bt_interp(xml, script, 2)
    assert ours.ticks == [("SUCCESS", [("C0", "tick")]), ("SUCCESS", [("C0", "tick")])], report(
        "entry port + SetBlackboard", xml, script, btcpp, ours)


def test_set_blackboard_over_a_script_entry_bug_in_btcpp() -> None:
    # `n := 1` makes n an int64 entry; SetBlackboard value="3" then leaves it *empty*
    # (it reads as "not initialized": a later `n += 1` throws). bt_interp stores "3".
    xml = xml_of('<Sequence><Script code="n := 1"/><SetBlackboard output_key="n" value="3"/>'
                 '<K0/></Sequence>')
    script = sc(readers={"K0": "n"})
    btcpp = run_btcpp(xml, script, 1, ["n"])
    assert btcpp.ticks == [("FAILURE", [("K0", None)])] and btcpp.final == {"n": None}   # the bug
    ours = run_bt_interp(xml, script, 1, ["n"])
    assert ours.ticks == [("SUCCESS", [("K0", "3")])] and ours.final == {"n": "3"}
