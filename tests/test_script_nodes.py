"""Tick tables for the scripting nodes and the pre/post-condition attributes.

Same notation as tests/test_nodes_tables.py (``C0=SF`` conditions, ``A0=2S`` stateful
actions, ``K0=key`` blackboard readers; one row per tick or ``halt``). The readers show
what the scripts wrote. Every table runs on bt_interp and, where behaviortreepy is
installed, on BT.CPP 4.8.2 too, so the tables are checked against the reference.
"""

from __future__ import annotations

import pytest

from btcpp_oracle import steps_bt_interp, steps_btcpp
from test_nodes_tables import Case, _fmt, _normalise

CASES = [
    # ---------------------------------------------------------------- Script
    Case("Script/assigns-and-succeeds",
         "<Sequence><Script code=\"n := 1; n += 2; s := 'a' .. 'b'\"/><K0/><K1/></Sequence>",
         "K0=n K1=s", """
        SUCCESS K0:3 K1:ab
        SUCCESS K0:3 K1:ab
    """),
    Case("Script/runs-every-tick", '<Sequence><Script code="n := 0"/><Repeat num_cycles="3">'
         '<Script code="n += 1"/></Repeat><K0/></Sequence>', "K0=n", """
        RUNNING
        RUNNING
        SUCCESS K0:3
    """),
    Case("Script/unknown-key-raises", '<Sequence><C0/><Script code="nope += 1"/></Sequence>', "C0=S", """
        raises C0:tick
    """),
    Case("Script/syntax-error-rejected", '<Script code="n := := 1"/>', "", """
        rejected
    """),
    # ---------------------------------------------------------------- ScriptCondition
    Case("ScriptCondition/true-false", '<Sequence><Script code="n := 1"/><Fallback>'
         '<ScriptCondition code="n &gt; 1"/><Script code="n += 1"/></Fallback><K0/></Sequence>', "K0=n", """
        SUCCESS K0:2
        SUCCESS K0:2
    """),
    Case("ScriptCondition/last-statement-decides",
         '<Sequence><ScriptCondition code="n := 5; n == 5"/><K0/></Sequence>', "K0=n", """
        SUCCESS K0:5
    """),
    # ---------------------------------------------------------------- Precondition
    Case("Precondition/true-ticks-child", '<Precondition if="true"><A0/></Precondition>', "A0=1S", """
        RUNNING A0:start
        SUCCESS A0:run
    """),
    Case("Precondition/false-returns-else",
         '<Sequence><Precondition if="false" else="SUCCESS"><C0/></Precondition><C1/></Sequence>',
         "C0=S C1=S", """
        SUCCESS C1:tick
    """),
    Case("Precondition/not-rechecked-while-child-runs",
         '<Sequence><Script code="n := 1"/><Precondition if="n == 1"><Sequence><Script code="n := 2"/>'
         '<A0/></Sequence></Precondition></Sequence>', "A0=1S", """
        RUNNING A0:start
        SUCCESS A0:run
        RUNNING A0:start
    """),
    Case("Precondition/checked-again-after-completion",
         '<Sequence><RunOnce><Script code="n := 1"/></RunOnce><Precondition if="n == 1">'
         '<Sequence><Script code="n := 2"/><A0/></Sequence></Precondition></Sequence>', "A0=1S", """
        RUNNING A0:start
        SUCCESS A0:run
        FAILURE
    """),
    Case("Precondition/halt-resets", '<Precondition if="true"><A0/></Precondition>', "A0=3S", """
        RUNNING A0:start
        halt A0:halt
        RUNNING A0:start
    """),
    # ---------------------------------------------------------------- LoopInt ... LoopBool
    Case("LoopInt/static-queue-one-per-tick",
         '<LoopInt queue="4;5" value="{v}"><K0/></LoopInt>', "K0=v", """
        RUNNING K0:4
        RUNNING K0:5
        SUCCESS
        RUNNING K0:4
    """),
    Case("LoopInt/running-child-keeps-value",
         '<LoopInt queue="1;2" value="{v}"><Sequence><K0/><A0/></Sequence></LoopInt>', "K0=v A0=1S", """
        RUNNING K0:1 A0:start
        RUNNING A0:run
        RUNNING K0:2 A0:start
        RUNNING A0:run
        SUCCESS
    """),
    Case("LoopInt/child-failure-fails",
         '<LoopInt queue="1;2;3" value="{v}"><Sequence><K0/><C0/></Sequence></LoopInt>', "K0=v C0=SF", """
        RUNNING K0:1 C0:tick
        FAILURE K0:2 C0:tick
        RUNNING K0:1 C0:tick
    """),
    Case("LoopInt/empty-if-empty", '<LoopInt queue="" value="{v}" if_empty="FAILURE"><C0/></LoopInt>',
         "C0=S", """
        FAILURE
    """),
    Case("LoopInt/queue-from-script",
         '<Sequence><Script code="q := \'7;8\'"/><LoopInt queue="{q}" value="{v}"><K0/></LoopInt></Sequence>',
         "K0=v", """
        RUNNING K0:7
        RUNNING K0:8
        SUCCESS
    """),
    Case("LoopInt/missing-queue-raises", '<LoopInt queue="{q}" value="{v}"><C0/></LoopInt>', "C0=S", """
        raises
    """),
    Case("LoopInt/halt-restarts-queue",
         '<LoopInt queue="1;2" value="{v}"><Sequence><K0/><A0/></Sequence></LoopInt>', "K0=v A0=3S", """
        RUNNING K0:1 A0:start
        halt A0:halt
        RUNNING K0:1 A0:start
    """),
    Case("LoopDouble/values", '<LoopDouble queue="0.5;2" value="{v}"><K0/></LoopDouble>', "K0=v", """
        RUNNING K0:0.500000
        RUNNING K0:2.000000
        SUCCESS
    """),
    Case("LoopString/values", '<LoopString queue="a;bc" value="{v}"><K0/></LoopString>', "K0=v", """
        RUNNING K0:a
        RUNNING K0:bc
        SUCCESS
    """),
    Case("LoopBool/values", '<LoopBool queue="true;0" value="{v}"><K0/></LoopBool>', "K0=v", """
        RUNNING K0:1
        RUNNING K0:0
        SUCCESS
    """),
    # ---------------------------------------------------------------- *Updated
    Case("SkipUnlessUpdated/first-write-then-unchanged",
         '<Sequence><Script code="n := 1"/><SkipUnlessUpdated entry="n"><C0/></SkipUnlessUpdated>'
         '</Sequence>', "C0=S", """
        SUCCESS C0:tick
        SUCCESS C0:tick
    """),
    Case("SkipUnlessUpdated/skipped-when-not-written",
         '<Sequence><RunOnce><Script code="n := 1"/></RunOnce><SkipUnlessUpdated entry="{n}">'
         '<C0/></SkipUnlessUpdated><C1/></Sequence>', "C0=S C1=S", """
        SUCCESS C0:tick C1:tick
        SUCCESS C1:tick
    """),
    Case("WaitValueUpdate/running-until-written",
         '<ReactiveSequence><Fallback><C0/><Script code="n := 1"/></Fallback>'
         '<WaitValueUpdate entry="n"><C1/></WaitValueUpdate></ReactiveSequence>', "C0=SSF C1=S", """
        RUNNING C0:tick
        RUNNING C0:tick
        SUCCESS C0:tick C1:tick
        RUNNING C0:tick
    """),
    Case("WasEntryUpdated/once-per-write",
         '<Sequence><Fallback><C0/><Script code="n := 1"/></Fallback><WasEntryUpdated entry="n"/>'
         '</Sequence>', "C0=FS", """
        SUCCESS C0:tick
        FAILURE C0:tick
        SUCCESS C0:tick
    """),
    Case("WasEntryUpdated/missing-entry-fails", '<WasEntryUpdated entry="nope"/>', "", """
        FAILURE
    """),
    # ---------------------------------------------------------------- pre/post-conditions
    Case("_skipIf/skips-and-stays-idle",
         '<Sequence><Script code="f := true"/><C0 _skipIf="f"/><C1/></Sequence>', "C0=S C1=F", """
        FAILURE C1:tick
    """),
    Case("_failureIf/_successIf-order",
         '<Sequence><Script code="n := 0"/><ForceSuccess><C0 _failureIf="n == 0" _successIf="true" '
         '_onFailure="n := 9"/></ForceSuccess><K0/></Sequence>', "C0=S K0=n", """
        SUCCESS K0:9
    """),
    # the halted node answers SKIPPED, so the ReactiveSequence goes on and succeeds
    Case("_while/halts-running-node",
         '<Sequence><Script code="n := 0"/><ReactiveSequence><Script code="n += 1"/>'
         '<A0 _while="n &lt; 3" _onHalted="h := n"/></ReactiveSequence><K0/></Sequence>',
         "A0=5S K0=h", """
        RUNNING A0:start
        RUNNING A0:run
        SUCCESS A0:halt K0:3
    """),
    Case("_onSuccess/_onFailure/_post",
         "<Sequence><Script code=\"s := ''\"/><ForceSuccess><C0 _onSuccess=\"s := s .. 'S'\" "
         "_onFailure=\"s := s .. 'F'\" _post=\"s := s .. 'p'\"/></ForceSuccess><K0/></Sequence>",
         "C0=SF K0=s", """
        SUCCESS C0:tick K0:Sp
        SUCCESS C0:tick K0:Fp
    """),
    Case("_post/not-while-running",
         '<Sequence><Script code="n := 0"/><A0 _post="n += 1"/><K0/></Sequence>', "A0=2S K0=n", """
        RUNNING A0:start
        RUNNING A0:run
        SUCCESS A0:run K0:1
    """),
    Case("_onHalted/when-halted-running",
         '<Sequence><Script code="h := 0"/><ReactiveFallback><C0/><A0 _onHalted="h := 1"/></ReactiveFallback>'
         '<K0/></Sequence>', "C0=FS A0=3S K0=h", """
        RUNNING C0:tick A0:start
        SUCCESS C0:tick A0:halt K0:1
    """),
]


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_table(case: Case) -> None:
    actual = steps_bt_interp(case.xml, case.script, case.steps)
    assert _normalise(actual) == _normalise(case.rows), (
        f"{case.xml}\nexpected:\n{_fmt(case.rows)}\nbt_interp:\n{_fmt(actual)}")


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_table_agrees_with_btcpp(case: Case) -> None:
    pytest.importorskip("behaviortreepy")
    actual = steps_btcpp(case.xml, case.script, case.steps)
    assert _normalise(actual) == _normalise(case.rows), (
        f"{case.xml}\nexpected:\n{_fmt(case.rows)}\nBT.CPP 4.8.2:\n{_fmt(actual)}")


def test_every_scripting_node_has_a_table() -> None:
    nodes = {"Script", "ScriptCondition", "Precondition", "LoopInt", "LoopDouble", "LoopString",
             "LoopBool", "SkipUnlessUpdated", "WaitValueUpdate", "WasEntryUpdated"}
    assert nodes <= {c.name.split("/")[0] for c in CASES}
    attrs = {"_skipIf", "_failureIf", "_successIf", "_while", "_onSuccess", "_onFailure", "_post",
             "_onHalted"}
    assert all(any(f" {a}=" in c.xml for c in CASES) for a in attrs)
