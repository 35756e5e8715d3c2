"""Tick tables for every built-in node, written from BehaviorTree.CPP 4.8.2's sources.

Each case is a small tree over scripted leaves (see btcpp_oracle), a program of
ticks and halts, and the expected row per step: the root status (or ``halt`` /
``raises`` / ``rejected``) followed by the ordered leaf events.

Leaf script notation: ``C0=SSF`` (a condition returning SUCCESS, SUCCESS,
FAILURE, then cycling), ``A0=2S,0F`` (a stateful action whose first activation
returns RUNNING twice then SUCCESS and whose second returns FAILURE at once),
``K0=x`` (a reader of blackboard key ``x``). Row notation: ``@1.5`` moves the
manual clock to t=1.5 s before the step; ``halt`` halts the tree; events are
``ID:start|run|halt|tick`` and ``K0:<value>|None``.

These run without behaviortreepy. Where it is installed, `test_table_agrees_with_btcpp`
replays every table that involves no timer (Sleep, Delay, Timeout run on wall-clock
threads in BT.CPP) and no TryCatch (4.10 only) on BT.CPP 4.8.2 itself, so the tables
are checked against the reference, not just against our reading of it.
"""

from __future__ import annotations

import pytest

from btcpp_oracle import Row, Script, Step, steps_bt_interp, steps_btcpp

STATUS_WORDS = {"IDLE", "RUNNING", "SUCCESS", "FAILURE", "SKIPPED", "halt", "raises", "rejected"}


def parse_script(text: str) -> Script:
    conditions, actions, readers = {}, {}, {}
    for token in text.split():
        node_id, spec = token.split("=", 1)
        if node_id[0] == "C":
            conditions[node_id] = tuple({"S": "SUCCESS", "F": "FAILURE"}[c] for c in spec)
        elif node_id[0] == "A":
            actions[node_id] = tuple(
                (int(part[:-1]), {"S": "SUCCESS", "F": "FAILURE"}[part[-1]])
                for part in spec.split(","))
        elif node_id[0] == "K":
            readers[node_id] = spec
        else:
            raise ValueError(token)
    return Script(conditions, actions, readers)


def parse_rows(text: str) -> tuple[list[Step], list[Row]]:
    steps: list[Step] = []
    rows: list[Row] = []
    for line in text.strip().splitlines():
        words = line.split()
        when = None
        if words[0].startswith("@"):
            when = float(words.pop(0)[1:])
        label = words.pop(0)
        assert label in STATUS_WORDS, line
        events = []
        for word in words:
            node_id, what = word.split(":", 1)
            events.append((node_id, None if what == "None" else what))
        steps.append(("halt" if label == "halt" else "tick", when))
        rows.append((label, events))
    return steps, rows


def xml_of(body: str, subtrees: dict[str, str] | None = None) -> str:
    extra = "".join(f'<BehaviorTree ID="{k}">{v}</BehaviorTree>' for k, v in (subtrees or {}).items())
    return ('<root BTCPP_format="4" main_tree_to_execute="Main">'
            f'<BehaviorTree ID="Main">{body}</BehaviorTree>{extra}</root>')


class Case:
    def __init__(self, name: str, body: str, script: str, table: str,
                 subtrees: dict[str, str] | None = None, oracle: bool = True) -> None:
        self.name = name
        self.xml = xml_of(body, subtrees)
        self.script = parse_script(script)
        self.steps, self.rows = parse_rows(table)
        self.oracle = oracle   # replayable on BT.CPP 4.8.2


CASES = [
    # ---------------------------------------------------------------- Sequence
    Case("Sequence/all-success", "<Sequence><C0/><C1/></Sequence>", "C0=S C1=S", """
        SUCCESS C0:tick C1:tick
        SUCCESS C0:tick C1:tick
    """),
    Case("Sequence/failure-resets-to-first-child", "<Sequence><C0/><A0/><C1/></Sequence>",
         "C0=S A0=1S C1=FS", """
        RUNNING C0:tick A0:start
        FAILURE A0:run C1:tick
        RUNNING C0:tick A0:start
        SUCCESS A0:run C1:tick
    """),
    Case("Sequence/does-not-retick-earlier-children", "<Sequence><C0/><A0/></Sequence>",
         "C0=S A0=2S", """
        RUNNING C0:tick A0:start
        RUNNING A0:run
        SUCCESS A0:run
    """),
    Case("Sequence/halt-then-restart", "<Sequence><C0/><A0/></Sequence>", "C0=S A0=5S", """
        RUNNING C0:tick A0:start
        halt A0:halt
        RUNNING C0:tick A0:start
    """),
    Case("Sequence/skipped-children", "<Sequence><RunOnce><C0/></RunOnce><C1/></Sequence>",
         "C0=S C1=S", """
        SUCCESS C0:tick C1:tick
        SUCCESS C1:tick
    """),
    Case("Sequence/all-skipped-is-skipped", "<Sequence><RunOnce><C0/></RunOnce></Sequence>",
         "C0=S", """
        SUCCESS C0:tick
        SKIPPED
        SKIPPED
    """),
    # ---------------------------------------------------------------- SequenceWithMemory
    Case("SequenceWithMemory/yields-after-instant-success-and-remembers-failure",
         "<SequenceWithMemory><C0/><A0/><C1/></SequenceWithMemory>", "C0=S A0=1S C1=FS", """
        RUNNING C0:tick
        RUNNING A0:start
        FAILURE A0:run C1:tick
        SUCCESS C1:tick
        RUNNING C0:tick
    """),
    Case("SequenceWithMemory/halt-keeps-the-index",
         # 4.8.2's halt() does not reset current_child_idx_ (docs/btcpp-differences.md)
         "<SequenceWithMemory><C0/><A0/></SequenceWithMemory>", "C0=S A0=5S", """
        RUNNING C0:tick
        RUNNING A0:start
        halt A0:halt
        RUNNING A0:start
    """),
    # ---------------------------------------------------------------- Fallback
    Case("Fallback/first-success-wins", "<Fallback><C0/><A0/><C1/></Fallback>",
         "C0=F A0=1F,0S C1=S", """
        RUNNING C0:tick A0:start
        SUCCESS A0:run C1:tick
        SUCCESS C0:tick A0:start
    """),
    Case("Fallback/all-fail", "<Fallback><C0/><C1/></Fallback>", "C0=F C1=F", """
        FAILURE C0:tick C1:tick
    """),
    Case("Fallback/all-skipped-is-skipped", "<Fallback><RunOnce><C0/></RunOnce></Fallback>",
         "C0=F", """
        FAILURE C0:tick
        SKIPPED
    """),
    # ---------------------------------------------------------------- Reactive
    Case("ReactiveSequence/condition-failure-halts-action",
         "<ReactiveSequence><C0/><A0/></ReactiveSequence>", "C0=SSFS A0=3S", """
        RUNNING C0:tick A0:start
        RUNNING C0:tick A0:run
        FAILURE C0:tick A0:halt
        RUNNING C0:tick A0:start
    """),
    Case("ReactiveSequence/two-children-running-alternately-no-exception",
         # 4.8.2 only throws here if ReactiveSequence::EnableException(true) was called
         "<ReactiveSequence><A0/><A1/></ReactiveSequence>", "A0=0S,1S A1=2S", """
        RUNNING A0:start A1:start
        RUNNING A0:start A1:halt
        RUNNING A0:run A1:start
    """),
    Case("ReactiveSequence/skipped-children",
         "<ReactiveSequence><RunOnce><C0/></RunOnce><RunOnce><C1/></RunOnce></ReactiveSequence>",
         "C0=S C1=S", """
        SUCCESS C0:tick C1:tick
        SKIPPED
    """),
    Case("ReactiveFallback/condition-success-halts-action",
         "<ReactiveFallback><C0/><A0/></ReactiveFallback>", "C0=FFSF A0=3S", """
        RUNNING C0:tick A0:start
        RUNNING C0:tick A0:run
        SUCCESS C0:tick A0:halt
        RUNNING C0:tick A0:start
    """),
    Case("ReactiveFallback/all-fail", "<ReactiveFallback><C0/><A0/></ReactiveFallback>",
         "C0=F A0=0F", """
        FAILURE C0:tick A0:start
    """),
    # ---------------------------------------------------------------- Async
    Case("AsyncSequence/yields-after-each-instant-success",
         "<AsyncSequence><C0/><C1/><C2/></AsyncSequence>", "C0=S C1=S C2=S", """
        RUNNING C0:tick
        RUNNING C1:tick
        SUCCESS C2:tick
    """),
    Case("AsyncSequence/no-yield-after-a-running-child-succeeds",
         "<AsyncSequence><A0/><C0/></AsyncSequence>", "A0=1S C0=S", """
        RUNNING A0:start
        SUCCESS A0:run C0:tick
    """),
    Case("AsyncFallback/yields-after-each-instant-failure",
         "<AsyncFallback><C0/><C1/></AsyncFallback>", "C0=F C1=F", """
        RUNNING C0:tick
        FAILURE C1:tick
    """),
    # ---------------------------------------------------------------- Parallel
    Case("Parallel/all-must-succeed", '<Parallel success_count="-1" failure_count="1"><A0/><A1/></Parallel>',
         "A0=1S A1=2S", """
        RUNNING A0:start A1:start
        RUNNING A0:run A1:run
        SUCCESS A1:run
    """),
    Case("Parallel/first-failure-halts-the-rest",
         '<Parallel success_count="-1" failure_count="1"><A0/><A1/></Parallel>', "A0=1F A1=3S", """
        RUNNING A0:start A1:start
        FAILURE A0:run A1:halt
    """),
    Case("Parallel/thresholds-checked-after-each-child",
         '<Parallel success_count="1" failure_count="1"><C0/><A0/></Parallel>', "C0=S A0=1S", """
        SUCCESS C0:tick
    """),
    Case("Parallel/success-impossible-means-failure",
         '<Parallel success_count="2" failure_count="3"><C0/><C1/><A0/></Parallel>',
         "C0=F C1=F A0=1S", """
        FAILURE C0:tick C1:tick
    """),
    Case("Parallel/negative-success-count", '<Parallel success_count="-2" failure_count="3"><A0/><C0/><A1/></Parallel>',
         "A0=2S C0=F A1=1S", """
        RUNNING A0:start C0:tick A1:start
        RUNNING A0:run A1:run
        SUCCESS A0:run
    """),
    Case("Parallel/threshold-above-child-count-raises",
         '<Parallel success_count="3" failure_count="1"><A0/><A1/></Parallel>', "A0=1S A1=1S", """
        raises
    """),
    Case("Parallel/skipped-counts-for-negative-success",
         '<Parallel success_count="-1" failure_count="1"><RunOnce><C0/></RunOnce><A0/></Parallel>',
         "C0=S A0=1S", """
        RUNNING C0:tick A0:start
        SUCCESS A0:run
        RUNNING A0:start
        SUCCESS A0:run
    """),
    Case("ParallelAll/max-failures-reached", '<ParallelAll max_failures="1"><A0/><C0/></ParallelAll>',
         "A0=1S C0=F", """
        RUNNING A0:start C0:tick
        FAILURE A0:run
    """),
    Case("ParallelAll/below-max-failures-succeeds", '<ParallelAll max_failures="2"><A0/><C0/></ParallelAll>',
         "A0=1S C0=F", """
        RUNNING A0:start C0:tick
        SUCCESS A0:run
    """),
    Case("ParallelAll/halt", '<ParallelAll max_failures="1"><A0/><A1/></ParallelAll>', "A0=3S A1=3S", """
        RUNNING A0:start A1:start
        halt A0:halt A1:halt
        RUNNING A0:start A1:start
    """),
    # ---------------------------------------------------------------- IfThenElse / WhileDoElse
    Case("IfThenElse/condition-not-reticked-while-branch-runs",
         "<IfThenElse><C0/><A0/><A1/></IfThenElse>", "C0=SF A0=1S A1=0F", """
        RUNNING C0:tick A0:start
        SUCCESS A0:run
        FAILURE C0:tick A1:start
    """),
    Case("IfThenElse/two-children-failure", "<IfThenElse><C0/><A0/></IfThenElse>", "C0=F A0=0S", """
        FAILURE C0:tick
    """),
    Case("IfThenElse/wrong-child-count", "<IfThenElse><C0/></IfThenElse>", "C0=S", """
        raises
    """),
    Case("WhileDoElse/condition-reticked-and-branches-swapped",
         "<WhileDoElse><C0/><A0/><A1/></WhileDoElse>", "C0=SSFS A0=3S A1=1S", """
        RUNNING C0:tick A0:start
        RUNNING C0:tick A0:run
        RUNNING C0:tick A0:halt A1:start
        RUNNING C0:tick A1:halt A0:start
    """),
    Case("WhileDoElse/two-children-failure-halts", "<WhileDoElse><C0/><A0/></WhileDoElse>",
         "C0=SF A0=3S", """
        RUNNING C0:tick A0:start
        FAILURE C0:tick A0:halt
    """),
    Case("WhileDoElse/completed-action-as-condition-is-not-restarted",
         "<WhileDoElse><A0/><A1/></WhileDoElse>", "A0=0S,0F A1=2S", """
        RUNNING A0:start A1:start
        RUNNING A1:run
        SUCCESS A1:run
        FAILURE A0:start
    """),
    # ---------------------------------------------------------------- Switch
    Case("Switch2/matches-case", '<Sequence><SetBlackboard value="2" output_key="v"/>'
         '<Switch2 variable="{v}" case_1="1" case_2="2"><C0/><C1/><C2/></Switch2></Sequence>',
         "C0=S C1=F C2=S", """
        FAILURE C1:tick
    """),
    Case("Switch3/numeric-equality", '<Sequence><SetBlackboard value="1.0" output_key="v"/>'
         '<Switch3 variable="{v}" case_1="a" case_2="1" case_3="2"><C0/><C1/><C2/><C3/></Switch3>'
         "</Sequence>", "C0=S C1=S C2=S C3=F", """
        SUCCESS C1:tick
    """),
    Case("Switch4/missing-variable-default", '<Switch4 variable="{nope}" case_1="1" case_2="2" '
         'case_3="3" case_4="4"><C0/><C1/><C2/><C3/><C4/></Switch4>', "C0=S C1=S C2=S C3=S C4=F", """
        FAILURE C4:tick
    """),
    Case("Switch5/literal-variable", '<Switch5 variable="c" case_1="a" case_2="b" case_3="c" '
         'case_4="d" case_5="e"><C0/><C1/><C2/><C3/><C4/><C5/></Switch5>',
         "C0=F C1=F C2=S C3=F C4=F C5=F", """
        SUCCESS C2:tick
    """),
    Case("Switch6/no-match-default", '<Sequence><SetBlackboard value="z" output_key="v"/>'
         '<Switch6 variable="{v}" case_1="1" case_2="2" case_3="3" case_4="4" case_5="5" case_6="6">'
         "<C0/><C1/><C2/><C3/><C4/><C5/><C6/></Switch6></Sequence>",
         "C0=F C1=F C2=F C3=F C4=F C5=F C6=S", """
        SUCCESS C6:tick
    """),
    Case("Switch2/halts-previous-branch",
         '<ReactiveSequence><IfThenElse><C0/><SetBlackboard value="1" output_key="v"/>'
         '<SetBlackboard value="2" output_key="v"/></IfThenElse>'
         '<Switch2 variable="{v}" case_1="1" case_2="2"><A0/><A1/><A2/></Switch2></ReactiveSequence>',
         "C0=SSF A0=3S A1=3S A2=0S", """
        RUNNING C0:tick A0:start
        RUNNING C0:tick A0:run
        RUNNING C0:tick A0:halt A1:start
    """),
    Case("Switch2/wrong-child-count", '<Switch2 variable="1" case_1="1" case_2="2"><C0/><C0/></Switch2>',
         "C0=S", """
        raises
    """),
    # ---------------------------------------------------------------- simple decorators
    Case("Inverter/inverts-and-passes-running", "<Inverter><A0/></Inverter>", "A0=1S,0F", """
        RUNNING A0:start
        FAILURE A0:run
        SUCCESS A0:start
    """),
    Case("Inverter/passes-skipped", "<Inverter><RunOnce><C0/></RunOnce></Inverter>", "C0=S", """
        FAILURE C0:tick
        SKIPPED
    """),
    Case("ForceSuccess/any-completion-is-success", "<ForceSuccess><A0/></ForceSuccess>", "A0=1F,0S", """
        RUNNING A0:start
        SUCCESS A0:run
        SUCCESS A0:start
    """),
    Case("ForceFailure/any-completion-is-failure", "<ForceFailure><A0/></ForceFailure>", "A0=1S,0F", """
        RUNNING A0:start
        FAILURE A0:run
        FAILURE A0:start
    """),
    Case("KeepRunningUntilFailure/success-becomes-running",
         "<KeepRunningUntilFailure><C0/></KeepRunningUntilFailure>", "C0=SSF", """
        RUNNING C0:tick
        RUNNING C0:tick
        FAILURE C0:tick
        RUNNING C0:tick
    """),
    Case("KeepRunningUntilFailure/halts-running-child",
         "<KeepRunningUntilFailure><A0/></KeepRunningUntilFailure>", "A0=3S", """
        RUNNING A0:start
        halt A0:halt
    """),
    # ---------------------------------------------------------------- Repeat / Retry
    Case("Repeat/instant-child-yields-between-cycles", '<Repeat num_cycles="2"><C0/></Repeat>', "C0=S", """
        RUNNING C0:tick
        SUCCESS C0:tick
        RUNNING C0:tick
    """),
    Case("Repeat/running-child-restarts-in-same-tick", '<Repeat num_cycles="2"><A0/></Repeat>', "A0=1S", """
        RUNNING A0:start
        RUNNING A0:run A0:start
        SUCCESS A0:run
    """),
    Case("Repeat/failure-resets-count", '<Repeat num_cycles="2"><C0/></Repeat>', "C0=SFSS", """
        RUNNING C0:tick
        FAILURE C0:tick
        RUNNING C0:tick
        SUCCESS C0:tick
    """),
    Case("Repeat/halt-resets-count", '<Repeat num_cycles="2"><A0/></Repeat>', "A0=1S,3S", """
        RUNNING A0:start
        RUNNING A0:run A0:start
        halt A0:halt
        RUNNING A0:start
        RUNNING A0:run A0:start
    """),
    Case("Repeat/zero-cycles", '<Repeat num_cycles="0"><C0/></Repeat>', "C0=F", """
        SUCCESS
    """),
    Case("Repeat/forever", '<Repeat num_cycles="-1"><C0/></Repeat>', "C0=S", """
        RUNNING C0:tick
        RUNNING C0:tick
        RUNNING C0:tick
    """),
    Case("Repeat/passes-skipped", '<Repeat num_cycles="3"><RunOnce><C0/></RunOnce></Repeat>', "C0=S", """
        RUNNING C0:tick
        SKIPPED
    """),
    Case("RetryUntilSuccessful/attempts-exhausted",
         '<RetryUntilSuccessful num_attempts="2"><C0/></RetryUntilSuccessful>', "C0=FFS", """
        RUNNING C0:tick
        FAILURE C0:tick
        SUCCESS C0:tick
    """),
    Case("RetryUntilSuccessful/running-child-retried-in-same-tick",
         '<RetryUntilSuccessful num_attempts="3"><A0/></RetryUntilSuccessful>', "A0=1F,1S", """
        RUNNING A0:start
        RUNNING A0:run A0:start
        SUCCESS A0:run
    """),
    Case("RetryUntilSuccessful/forever",
         '<RetryUntilSuccessful num_attempts="-1"><C0/></RetryUntilSuccessful>', "C0=FFFS", """
        RUNNING C0:tick
        RUNNING C0:tick
        RUNNING C0:tick
        SUCCESS C0:tick
    """),
    # ---------------------------------------------------------------- RunOnce
    Case("RunOnce/then-skip", "<RunOnce><A0/></RunOnce>", "A0=1F", """
        RUNNING A0:start
        FAILURE A0:run
        SKIPPED
        SKIPPED
    """),
    Case("RunOnce/then-skip-false-repeats-result", '<RunOnce then_skip="false"><A0/></RunOnce>',
         "A0=1F", """
        RUNNING A0:start
        FAILURE A0:run
        FAILURE
    """),
    Case("RunOnce/halted-before-completion-runs-again", "<RunOnce><A0/></RunOnce>", "A0=2S", """
        RUNNING A0:start
        halt A0:halt
        RUNNING A0:start
        RUNNING A0:run
        SUCCESS A0:run
        SKIPPED
    """),
    Case("RunOnce/halt-after-completion-still-skips", "<RunOnce><C0/></RunOnce>", "C0=S", """
        SUCCESS C0:tick
        halt
        SKIPPED
    """),
    # ---------------------------------------------------------------- SubTree
    Case("SubTree/explicit-remapping",
         '<Sequence><SetBlackboard value="1" output_key="x"/><SubTree ID="Sub" a="{x}"/><K1/></Sequence>',
         "K0=a K1=x", """
        SUCCESS K0:1 K1:5
    """, subtrees={"Sub": '<Sequence><K0/><SetBlackboard value="5" output_key="a"/></Sequence>'}),
    Case("SubTree/isolated-by-default",
         '<Sequence><SetBlackboard value="1" output_key="x"/><SubTree ID="Sub"/></Sequence>',
         "K0=x", """
        FAILURE K0:None
    """, subtrees={"Sub": "<K0/>"}),
    Case("SubTree/autoremap",
         '<Sequence><SetBlackboard value="1" output_key="x"/><SubTree ID="Sub" _autoremap="true"/>'
         "</Sequence>", "K0=x", """
        SUCCESS K0:1
    """, subtrees={"Sub": "<K0/>"}),
    Case("SubTree/literal-port-and-root-key",
         '<Sequence><SetBlackboard value="r" output_key="x"/><SubTree ID="Sub" a="lit"/></Sequence>',
         "K0=a K1=@x", """
        SUCCESS K0:lit K1:r
    """, subtrees={"Sub": "<Sequence><K0/><K1/></Sequence>"}),
    Case("SubTree/same-name-remap",
         '<Sequence><SetBlackboard value="4" output_key="a"/><SubTree ID="Sub" a="{=}"/></Sequence>',
         "K0=a", """
        SUCCESS K0:4
    """, subtrees={"Sub": "<K0/>"}),
    Case("SubTree/running-and-halt", '<SubTree ID="Sub"/>', "A0=3S", """
        RUNNING A0:start
        halt A0:halt
        RUNNING A0:start
    """, subtrees={"Sub": "<Sequence><A0/></Sequence>"}),
    # ---------------------------------------------------------------- leaves
    Case("AlwaysSuccess", "<AlwaysSuccess/>", "", "SUCCESS"),
    Case("AlwaysFailure", "<AlwaysFailure/>", "", "FAILURE"),
    Case("SetBlackboard/literal", '<Sequence><SetBlackboard value="3" output_key="x"/><K0/></Sequence>',
         "K0=x", """
        SUCCESS K0:3
    """),
    Case("SetBlackboard/copy",
         # BT.CPP 4.8.2 (and 4.10) cannot do this one: the {x} in `value` gives entry x
         # the type BT::Any at build time, and writing the string "3" into it then
         # fails (docs/btcpp-differences.md). bt_interp copies as documented.
         '<Sequence><SetBlackboard value="3" output_key="x"/><SetBlackboard value="{x}" output_key="y"/>'
         "<K0/></Sequence>", "K0=y", """
        SUCCESS K0:3
    """, oracle=False),
    Case("SetBlackboard/copy-from-missing-key-fails",
         '<Sequence><C0/><SetBlackboard value="{nope}" output_key="y"/></Sequence>', "C0=S", """
        FAILURE C0:tick
    """),
    Case("UnsetBlackboard/removes-key",
         '<Sequence><SetBlackboard value="3" output_key="x"/><UnsetBlackboard key="x"/><K0/></Sequence>',
         "K0=x", """
        FAILURE K0:None
    """),
    Case("UnsetBlackboard/missing-key-is-success", '<Sequence><UnsetBlackboard key="x"/><K0/></Sequence>',
         "K0=x", """
        FAILURE K0:None
    """),
    # ---------------------------------------------------------------- time-based (ManualClock)
    Case("Sleep/runs-until-deadline", '<Sequence><Sleep msec="1000"/><C0/></Sequence>', "C0=S", """
        @0.0 RUNNING
        @0.5 RUNNING
        @1.2 SUCCESS C0:tick
        @1.3 RUNNING
    """, oracle=False),
    Case("Sleep/zero-is-instant", '<Sequence><Sleep msec="0"/><C0/></Sequence>', "C0=S", """
        @0.0 SUCCESS C0:tick
    """, oracle=False),
    Case("Sleep/halt-restarts-the-wait", '<ReactiveSequence><C0/><Sleep msec="1000"/></ReactiveSequence>',
         "C0=SFSSSS", """
        @0.0 RUNNING C0:tick
        @0.5 FAILURE C0:tick
        @0.6 RUNNING C0:tick
        @1.2 RUNNING C0:tick
        @1.7 SUCCESS C0:tick
    """, oracle=False),
    Case("Sleep/deadline-reached-exactly", '<Sleep msec="500"/>', "", """
        @0.0 RUNNING
        @0.5 SUCCESS
    """, oracle=False),
    Case("Delay/child-ticked-after-delay", '<Delay delay_msec="500"><A0/></Delay>', "A0=1S", """
        @0.0 RUNNING
        @0.3 RUNNING
        @0.6 RUNNING A0:start
        @0.7 SUCCESS A0:run
        @0.8 RUNNING
        @1.4 RUNNING A0:start
    """, oracle=False),
    Case("Delay/halt-restarts-the-delay", '<Delay delay_msec="500"><A0/></Delay>', "A0=3S", """
        @0.0 RUNNING
        @0.6 RUNNING A0:start
        @0.7 halt A0:halt
        @0.8 RUNNING
        @1.2 RUNNING
        @1.4 RUNNING A0:start
    """, oracle=False),
    Case("Timeout/child-finishes-in-time", '<Timeout msec="1000"><A0/></Timeout>', "A0=1S", """
        @0.0 RUNNING A0:start
        @0.5 SUCCESS A0:run
    """, oracle=False),
    Case("Timeout/expiry-halts-child-and-fails", '<Timeout msec="1000"><A0/></Timeout>', "A0=5S", """
        @0.0 RUNNING A0:start
        @0.5 RUNNING A0:run
        @1.2 FAILURE A0:halt
        @1.3 RUNNING A0:start
    """, oracle=False),
    Case("Timeout/restarts-after-completion", '<Timeout msec="1000"><A0/></Timeout>', "A0=1S,5S", """
        @0.0 RUNNING A0:start
        @0.9 SUCCESS A0:run
        @1.0 RUNNING A0:start
        @1.5 RUNNING A0:run
        @2.1 FAILURE A0:halt
    """, oracle=False),
    Case("Timeout/zero-never-expires", '<Timeout msec="0"><A0/></Timeout>', "A0=2S", """
        @0.0 RUNNING A0:start
        @5.0 RUNNING A0:run
        @9.0 SUCCESS A0:run
    """, oracle=False),
    # ---------------------------------------------------------------- TryCatch (4.10)
    Case("TryCatch/catch-runs-after-failure-then-fails",
         "<TryCatch><C0/><A0/><A1/></TryCatch>", "C0=S A0=1F,1S A1=1S", """
        RUNNING C0:tick A0:start
        RUNNING A0:run A1:start
        FAILURE A1:run
        RUNNING C0:tick A0:start
        SUCCESS A0:run
    """, oracle=False),
    Case("TryCatch/instant-failure-enters-catch-in-same-tick",
         "<TryCatch><C0/><C1/></TryCatch>", "C0=F C1=S", """
        FAILURE C0:tick C1:tick
    """, oracle=False),
    Case("TryCatch/catch-on-halt", '<TryCatch catch_on_halt="true"><A0/><C0/></TryCatch>',
         "A0=3S C0=S", """
        RUNNING A0:start
        halt A0:halt C0:tick
    """, oracle=False),
    Case("TryCatch/no-catch-on-halt-by-default", "<TryCatch><A0/><C0/></TryCatch>", "A0=3S C0=S", """
        RUNNING A0:start
        halt A0:halt
    """, oracle=False),
    Case("TryCatch/needs-two-children", "<TryCatch><C0/></TryCatch>", "C0=S", """
        rejected
    """, oracle=False),
]


def _fmt(rows: list[Row]) -> str:
    return "\n".join(f"  {label:8s} " + " ".join(f"{i}:{e}" for i, e in events) for label, events in rows)


def _normalise(rows: list[Row]) -> list[Row]:
    # A tree refused at build time and one raising at the first tick before any
    # leaf ran are the same outcome (BT.CPP checks some child counts only when
    # ticking; bt_interp may check them earlier, with a location).
    if rows and rows[0] in (("rejected", []), ("raises", [])):
        return [("rejected", [])]
    return rows


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_table(case: Case) -> None:
    actual = steps_bt_interp(case.xml, case.script, case.steps)
    assert _normalise(actual) == _normalise(case.rows), (
        f"{case.xml}\nexpected:\n{_fmt(case.rows)}\nbt_interp:\n{_fmt(actual)}")


ORACLE_CASES = [c for c in CASES if c.oracle]


@pytest.mark.parametrize("case", ORACLE_CASES, ids=[c.name for c in ORACLE_CASES])
def test_table_agrees_with_btcpp(case: Case) -> None:
    pytest.importorskip("behaviortreepy")
    actual = steps_btcpp(case.xml, case.script, case.steps)
    assert _normalise(actual) == _normalise(case.rows), (
        f"{case.xml}\nexpected:\n{_fmt(case.rows)}\nBT.CPP 4.8.2:\n{_fmt(actual)}")


def test_every_builtin_has_a_table() -> None:
    builtins = {"Sequence", "SequenceWithMemory", "ReactiveSequence", "Fallback", "ReactiveFallback",
                "AsyncSequence", "AsyncFallback", "Parallel", "ParallelAll", "IfThenElse",
                "WhileDoElse", "Switch2", "Switch3", "Switch4", "Switch5", "Switch6", "TryCatch",
                "Inverter", "ForceSuccess", "ForceFailure", "Repeat", "RetryUntilSuccessful",
                "KeepRunningUntilFailure", "Timeout", "Delay", "RunOnce", "SubTree",
                "AlwaysSuccess", "AlwaysFailure", "Sleep", "SetBlackboard", "UnsetBlackboard"}
    covered = {c.name.split("/")[0] for c in CASES}
    assert builtins <= covered, builtins - covered
