"""Tick-time problems are node failures (or exit 3 with --strict), never load errors (issue 16).

Every way a tree that loaded can go wrong while it ticks, through `btrun`: the node that found
the problem fails, its message names the node with its `file:line:col`, the safety branch (the
Fallback's second child) runs and the run exits with the tree's own result; with `--strict` the
first one stops the run with exit 3 and the trace says so.  Built-ins and plugin leaves alike.
"""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from bt_interp import ManualClock, Registry, Status, loads
from bt_interp.cli import main
from bt_interp.core.errors import (EXIT_LOAD, EXIT_PLUGIN, TICK_TIME_ERRORS, BadResult, BTError, LoadError,
                                   LogicError, NodeExecutionError, PortReadError, ScriptError, TickError)

PLUGIN = '''
from bt_interp import Output, Status
from bt_interp.nodes import LeafNode

class Idler(LeafNode):
    ID = "Idler"
    def tick(self):
        return Status.IDLE

def register(reg):
    reg.register_class(Idler)

    @reg.condition("NeedsDepth")
    def needs_depth(depth: float):
        return depth > 1

    @reg.action("Nothing")
    def nothing():
        return None

    @reg.action("PutList")
    def put_list(out: Output[int]):
        out.set([1, 2])
        return True
'''

UNSET = "reads blackboard entry 'm', which is not set"

#: name -> (the problem subtree, the culprit's line:col, the start of its message, the summary label)
CASES = {
    "Sleep port unset": ('<Sleep msec="{m}"/>', "4:7",
                         f"input port 'msec' of node 'T/Sleep' {UNSET}", "port error"),
    "Sleep port not a number": ('<Sequence>\n<SetBlackboard output_key="m" value="soon"/>\n<Sleep msec="{m}"/>\n'
                                '</Sequence>', "6:1", "input port 'msec' of node 'T/Sequence/Sleep': blackboard "
                                "entry 'm' = 'soon'", "port error"),
    "Timeout port unset": ('<Timeout msec="{m}"><AlwaysSuccess/></Timeout>', "4:7",
                           f"input port 'msec' of node 'T/Timeout' {UNSET}", "port error"),
    "Delay port unset": ('<Delay delay_msec="{m}"><AlwaysSuccess/></Delay>', "4:7",
                         "input port 'delay_msec' of node 'T/Delay' reads blackboard entry 'm', which is not set",
                         "port error"),
    "Repeat port unset": ('<Repeat num_cycles="{m}"><AlwaysSuccess/></Repeat>', "4:7",
                          f"input port 'num_cycles' of node 'T/Repeat' {UNSET}", "port error"),
    "Retry port unset": ('<RetryUntilSuccessful num_attempts="{m}"><AlwaysFailure/></RetryUntilSuccessful>', "4:7",
                         f"input port 'num_attempts' of node 'T/RetryUntilSuccessful' {UNSET}", "port error"),
    "Parallel threshold from the blackboard": (
        '<Sequence>\n<SetBlackboard output_key="m" value="5"/>\n'
        '<Parallel success_count="{m}"><AlwaysSuccess/><AlwaysSuccess/></Parallel>\n</Sequence>', "6:1",
        "node 'T/Sequence/Parallel': Parallel has 2 children, fewer than success_count 5",
        "logic error"),
    "UnsetBlackboard port unset": ('<UnsetBlackboard key="{m}"/>', "4:7",
                                   f"input port 'key' of node 'T/UnsetBlackboard' {UNSET}", "port error"),
    "Script fails while it runs": ('<Script code="y := x + 1"/>', "4:21",
                                   "node 'T/Script': error in script [y := x + 1]: Variable not found: x",
                                   "script error"),
    "ScriptCondition fails while it runs": ('<ScriptCondition code="x > 1"/>', "4:30",
                                            "node 'T/ScriptCondition': error in script [x > 1]: Variable not "
                                            "found: x", "script error"),
    "Precondition fails while it runs": ('<Precondition if="x > 1" else="FAILURE"><AlwaysSuccess/></Precondition>',
                                         "4:25", "node 'T/Precondition': error in script [x > 1]: Variable not "
                                         "found: x", "script error"),
    "a pre-condition of a built-in": ('<AlwaysSuccess name="a" _failureIf="x > 1"/>', "4:43",
                                      "node 'T/a': error in script [x > 1]: Variable not found: x", "script error"),
    "LoopInt queue unset": ('<LoopInt queue="{q}" value="{v}"><AlwaysSuccess/></LoopInt>', "4:7",
                            "port 'queue' of node 'T/LoopInt' reads blackboard entry 'q', which is not set",
                            "port error"),
    "Precondition else IDLE": ('<Precondition if="false" else="IDLE"><AlwaysSuccess/></Precondition>', "4:7",
                               "node 'T/Precondition': port 'else' is IDLE, which a node may not "
                               "return", "logic error"),
    "WhileDoElse condition skipped": ('<WhileDoElse><AlwaysSuccess _skipIf="true"/><AlwaysSuccess/></WhileDoElse>',
                                      "4:7", "node 'T/WhileDoElse': WhileDoElse: the condition "
                                      "child was skipped", "logic error"),
    "IfThenElse condition skipped": ('<IfThenElse><AlwaysSuccess _skipIf="true"/><AlwaysSuccess/></IfThenElse>',
                                     "4:7", "node 'T/IfThenElse': IfThenElse: the condition child "
                                     "returned an unexpected status", "logic error"),
    "a node class returns IDLE": ('<Sequence><Idler/></Sequence>', "4:7",
                                  "node 'T/Sequence': a child must not return IDLE", "logic error"),
    "a plugin leaf's port unset": ('<NeedsDepth depth="{m}"/>', "4:7",
                                   "input port 'depth' of node 'T/NeedsDepth' reads blackboard entry 'm', which is "
                                   "not set", "port error"),
    "a plugin's bad result": ('<Nothing/>', "4:7", "node 'T/Nothing' returned None; an action must return a bool or "
                              "Status.SUCCESS/FAILURE", "plugin error"),
}


def _tree(tmp_path, problem: str):
    body = problem if "\n" in problem else "      " + problem  # a multi-line one: its lines at column 1
    f = tmp_path / "t.xml"
    f.write_text('<root BTCPP_format="4" main_tree_to_execute="T">\n  <BehaviorTree ID="T">\n    <Fallback>\n'
                 f'{body}\n      <AlwaysSuccess name="safety"/>\n    </Fallback>\n  </BehaviorTree>\n</root>\n',
                 encoding="utf-8")
    plugin = tmp_path / "p.py"
    plugin.write_text(PLUGIN, encoding="utf-8")
    return f, plugin


def _run(tmp_path, problem, *extra):
    f, plugin = _tree(tmp_path, problem)
    trace = tmp_path / "t.jsonl"
    r = CliRunner().invoke(main, [str(f), "--plugin", str(plugin), "--no-default-plugins", "--ticks", "3",
                                  "--trace", str(trace), *extra])
    recs = [json.loads(line) for line in trace.read_text().splitlines()] if trace.exists() else []
    return r, f, recs


@pytest.mark.parametrize("case", list(CASES))
def test_a_tick_time_problem_fails_the_node_and_the_safety_branch_runs(tmp_path, case):
    problem, where, message, label = CASES[case]
    r, f, recs = _run(tmp_path, problem, "--quiet")
    out = r.output
    assert "Traceback" not in out and "internal error" not in out, out
    assert r.exit_code == 0, out                      # the safety branch made the root succeed
    assert out.count(f"{f}:{where}: error: {message}") == 1, out
    assert "the node returned FAILURE; run with --strict" in out
    assert "outcome: tree returned SUCCESS" in out
    assert f"{label}: " in out                        # the summary's line for that node
    safety = [e for e in recs if e["type"] == "status" and e["path"] == "T/safety"]
    assert [e["new"] for e in safety] == ["SUCCESS"]
    assert recs[-1]["type"] == "summary" and recs[-1]["plugin_errors"][0]["label"] == label


@pytest.mark.parametrize("case", list(CASES))
def test_a_tick_time_problem_in_strict_mode_exits_3_never_2(tmp_path, case):
    problem, where, message, label = CASES[case]
    r, f, recs = _run(tmp_path, problem, "--strict")
    assert r.exit_code == EXIT_PLUGIN, r.output
    assert "Traceback" not in r.output and "load error" not in r.output
    assert f"{f}:{where}: error: {message}" in r.output
    assert "hint: --strict stops the run at the first plugin error" in r.output
    assert recs[-1]["type"] == "summary" and recs[-1]["outcome"] == f"{label} (strict)"
    assert not [e for e in recs if e["type"] == "status" and e["path"] == "T/safety"]


def test_a_built_in_and_a_plugin_leaf_fail_alike_on_the_same_unset_port(tmp_path):
    """The same missing entry in a built-in's port and in a plugin's port: same exit code, same
    message shape, same label (the issue's seen case: they used to differ)."""
    outs = []
    for problem in ('<Sleep msec="{m}"/>', '<NeedsDepth depth="{m}"/>'):
        r, f, recs = _run(tmp_path, problem, "--quiet")
        node = recs[-1]["plugin_errors"][0]
        outs.append((r.exit_code, node["label"], node["count"], node["where"]))
    assert outs[0] == outs[1] == (0, "port error", 1, f"{tmp_path / 't.xml'}:4:7")


def _holding() -> Registry:
    """A registry with `Hold`, a generator action that runs until halted and notes its cleanup."""
    reg = Registry()

    @reg.action("Hold")
    def hold(blackboard):
        try:
            while True:
                yield
        finally:
            blackboard["cleaned"] = True
    return reg


def test_the_failing_node_halts_what_it_was_running():
    """A node that fails on a tick-time problem first halts its running children: nothing stays
    RUNNING under a failed node (a generator's cleanup runs)."""
    reg = _holding()
    tree = loads('<root BTCPP_format="4" main_tree_to_execute="T"><BehaviorTree ID="T"><Fallback>'
                 '<RetryUntilSuccessful num_attempts="{n}"><Hold/></RetryUntilSuccessful>'
                 '<AlwaysSuccess name="safety"/></Fallback></BehaviorTree></root>', registry=reg,
                 clock=ManualClock(), blackboard={"n": 3})
    seen = []
    tree.add_error_listener(seen.append)
    assert tree.tick() is Status.RUNNING
    del tree.blackboard["n"]
    assert tree.tick() is Status.SUCCESS
    retry = tree.find("T/RetryUntilSuccessful")
    assert tree.blackboard["cleaned"] is True and tree.find("T/RetryUntilSuccessful/Hold").status is Status.IDLE
    assert retry.status is Status.IDLE          # the Fallback reset it after the safety branch
    assert len(seen) == 1 and isinstance(seen[0].original, PortReadError)


def test_the_error_family():
    """Build-time errors exit 2; tick-time ones are a TickError (or a script failing while it
    runs) and exit 3 when they stop a run; the old import paths still work."""
    from bt_interp.nodes.base import LogicError as old_logic, PortReadError as old_port
    from bt_interp.nodes.leaves import BadResult as old_bad
    assert (old_logic, old_port, old_bad) == (LogicError, PortReadError, BadResult)
    for cls in (LogicError, PortReadError, BadResult):
        assert issubclass(cls, TickError) and issubclass(cls, BTError) and not issubclass(cls, LoadError)
        assert cls("x").exit_code == EXIT_PLUGIN
    assert LoadError("x").exit_code == EXIT_LOAD and ScriptError("x").exit_code == EXIT_LOAD
    assert TICK_TIME_ERRORS == (TickError, ScriptError)
    assert NodeExecutionError("T/a", PortReadError("p")).label == "port error"
    assert NodeExecutionError("T/a", LogicError("l")).label == "logic error"
    assert NodeExecutionError("T/a", ScriptError("s")).label == "script error"
    assert NodeExecutionError("T/a", BadResult("b")).label == "plugin error"
    assert NodeExecutionError("T/a", RuntimeError("r")).label == "plugin error"


def test_a_plugin_value_of_the_wrong_type_in_a_built_in_port_is_a_port_error(tmp_path):
    """A plugin writes a list where a built-in reads a number: a located port error, not a crash."""
    problem = '<Sequence>\n<PutList out="{m}"/>\n<Sleep msec="{m}"/>\n</Sequence>'
    r, f, recs = _run(tmp_path, problem, "--quiet")
    assert "internal error" not in r.output and "Traceback" not in r.output, r.output
    assert r.exit_code == 0, r.output
    assert f"{f}:6:1: error: input port 'msec' of node 'T/Sequence/Sleep': blackboard entry 'm' = [1, 2]" in r.output


def test_a_running_action_whose_while_check_fails_is_halted():
    """`_while` re-checked on a RUNNING generator action fails to evaluate: the action is halted
    (its `finally` runs) before it fails, not abandoned with its generator open."""
    reg = _holding()
    tree = loads('<root BTCPP_format="4" main_tree_to_execute="T"><BehaviorTree ID="T"><Fallback>'
                 '<Hold _while="x > 1"/><AlwaysSuccess name="safety"/></Fallback></BehaviorTree></root>',
                 registry=reg, clock=ManualClock(), blackboard={"x": 3})
    assert tree.tick() is Status.RUNNING and "cleaned" not in tree.blackboard
    del tree.blackboard["x"]
    assert tree.tick() is Status.SUCCESS
    assert tree.blackboard["cleaned"] is True and tree.find("T/Hold").status is Status.IDLE
    (rec,) = tree.plugin_errors.values()
    assert rec.error.label == "script error" and "Variable not found: x" in rec.error.message
