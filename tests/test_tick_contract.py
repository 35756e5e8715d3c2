"""The one tick contract: `Node.execute_tick()` does every node's bookkeeping (BT.CPP's executeTick).

Node classes implement `_tick()` (and optionally `_halt()`); pre/post-conditions, stored
statuses, trace events and tick-time errors are handled in one place, for built-ins and
for a plugin's own class alike.
"""

from __future__ import annotations

import json
import textwrap

import pytest
from click.testing import CliRunner

import bt_interp
from bt_interp import ManualClock, Registry, Status
from bt_interp.engine import fastpath
from bt_interp.cli import main
from bt_interp.core.errors import NodeExecutionError
from bt_interp.nodes import BUILTIN_CLASSES, Node
from bt_interp.nodes.leaves import LEAF_CLASSES

S, F, R, I, K = Status.SUCCESS, Status.FAILURE, Status.RUNNING, Status.IDLE, Status.SKIPPED


def xml(body: str) -> str:
    return f'<root BTCPP_format="4"><BehaviorTree ID="M">{body}</BehaviorTree></root>'


# -- the contract itself --------------------------------------------------------------------

def test_no_built_in_class_does_its_own_bookkeeping():
    # every built-in (derived from the registry's list) implements _tick, and only Node (and
    # DecoratorNode, BT.CPP's DecoratorNode::executeTick) define the tick entry points
    for cls in BUILTIN_CLASSES + list(LEAF_CLASSES.values()):
        assert "_tick" in {k for c in cls.__mro__[:-2] for k in vars(c)}, cls
        for c in cls.__mro__:
            if c.__name__ not in ("Node", "DecoratorNode"):
                assert "tick" not in vars(c) and "execute_tick" not in vars(c), (cls, c)
    reg = Registry()
    assert {t.cls for t in reg._types.values() if t.cls is not None} <= set(BUILTIN_CLASSES)


@pytest.mark.parametrize("fast", [True, False], ids=["fast", "interpreted"])
def test_skipped_is_returned_never_stored_and_events_come_from_execute_tick(fast):
    reg = Registry()
    reg.register_condition("C", lambda: True)
    text = xml('<Sequence><Script code="n := 0"/><C _skipIf="n == 0"/><C/></Sequence>')
    events = []
    with fastpath.disabled() if not fast else _nothing():
        tree = bt_interp.loads(text, registry=reg, clock=ManualClock())
    tree.add_listener(lambda e: events.append((e.path, e.old, e.new)))
    for _ in range(3):
        assert tree.tick() is S
    skipped = tree.find("M/C#1")
    assert skipped.status is I and skipped._last is K
    # each node reports a change of what it returns, once
    assert events == [("M/Script", I, S), ("M/C#1", I, K), ("M/C#2", I, S), ("M", I, S)]


class _nothing:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


# -- tick-time errors: the node's FAILURE, or exit 3 in strict mode ----------------------------

TICK_ERRORS = {
    # a built-in that reads a port at tick time
    "port": ('<Sleep msec="{m}"/>', "M/Sequence/Sleep", (4, 5),
             "input port 'msec' of node 'M/Sequence/Sleep' reads blackboard entry 'm', which is not set"),
    # a BT.CPP logic error found while ticking (the condition child was skipped)
    "logic": ('<WhileDoElse><AlwaysSuccess _skipIf="true"/><AlwaysSuccess/></WhileDoElse>',
              "M/Sequence/WhileDoElse", (4, 5), "WhileDoElse: the condition child was skipped"),
    # a script that fails when it runs
    "script": ('<Script code="x := nowhere + 1"/>', "M/Sequence/Script", (4, 19),
               "Variable not found: nowhere"),
    # a status port that is IDLE
    "status": ('<Precondition if="false" else="IDLE"><AlwaysSuccess/></Precondition>',
               "M/Sequence/Precondition", (4, 5), "port 'else' is IDLE, which a node may not return"),
}


def _error_tree(node: str) -> str:
    return ('<root BTCPP_format="4"><BehaviorTree ID="M">\n<Fallback>\n  <Sequence>\n'
            f'    {node}\n  </Sequence>\n  <Script code="safety := true"/>\n</Fallback>\n'
            '</BehaviorTree></root>')


@pytest.mark.parametrize("fast", [True, False], ids=["fast", "interpreted"])
@pytest.mark.parametrize("case", sorted(TICK_ERRORS))
def test_a_tick_time_error_is_the_nodes_failure_and_the_safety_branch_runs(case, fast):
    node, path, (line, col), message = TICK_ERRORS[case]
    with fastpath.disabled() if not fast else _nothing():
        tree = bt_interp.loads(_error_tree(node), clock=ManualClock())
    for _ in range(3):
        assert tree.tick() is S
        assert tree.blackboard["safety"] is True
    assert list(tree.plugin_errors) == [path]
    rec = tree.plugin_errors[path]
    assert rec.count == 3 and message in rec.error.message
    assert (rec.error.loc.line, rec.error.loc.col) == (line, col)
    strict = bt_interp.loads(_error_tree(node), clock=ManualClock(), strict=True)
    with pytest.raises(NodeExecutionError) as err:
        strict.tick()
    assert err.value.exit_code == 3 and message in str(err.value)
    assert "safety" not in strict.blackboard


@pytest.mark.parametrize("case", sorted(TICK_ERRORS))
def test_btrun_a_tick_time_error_is_exit_3_in_strict_mode_never_a_load_error(case, tmp_path):
    node, _path, (line, col), message = TICK_ERRORS[case]
    f = tmp_path / "t.xml"
    f.write_text(_error_tree(node))
    r = CliRunner().invoke(main, [str(f), "--no-default-plugins", "--strict", "--ticks", "2"])
    assert r.exit_code == 3, r.output
    assert f"t.xml:{line}:{col}:" in r.output and message in r.output
    assert "load error" not in r.output


def test_a_child_returning_idle_fails_its_parent_on_both_paths():
    class Idle(bt_interp.nodes.LeafNode):
        ID = "Idle"

        def _tick(self):
            return I

    for fast in (True, False):
        reg = Registry()
        reg.register_class(Idle)
        text = xml('<Fallback><Sequence><AlwaysSuccess/><Idle/></Sequence><AlwaysSuccess/></Fallback>')
        with fastpath.disabled() if not fast else _nothing():
            tree = bt_interp.loads(text, registry=reg, clock=ManualClock())
        assert [tree.tick() for _ in range(3)] == [S, S, S]
        assert tree.find("M/Sequence")._fast is fast
        rec = tree.plugin_errors["M/Sequence"]
        assert rec.count == 3 and "a child must not return IDLE" in rec.error.message


# -- a plugin's own class (the subclass contract) ----------------------------------------------

PLUGIN = '''
from bt_interp import Status
from bt_interp.nodes import LeafNode
from bt_interp.nodes.ports import PortInfo


class Pump(LeafNode):
    """RUNNING for `n` ticks, then SUCCESS; counts its halts on the blackboard."""

    ID = "Pump"
    PORTS = {"n": PortInfo("n", "input", int, 2, "ticks to run")}
    STATE = (("count", 0),)

    def _tick(self):
        self.count += 1
        if self.count > self.input("n"):
            self.count = 0
            return Status.SUCCESS
        return Status.RUNNING

    def _halt(self):
        self.count = 0
        self.blackboard["halts"] = self.blackboard.get("halts", 0) + 1


def register(registry):
    registry.register_class(Pump)
'''

CLASS_TREE = '''<root BTCPP_format="4" main_tree_to_execute="M">
<BehaviorTree ID="M">
  <Sequence>
    <Script code="go := true; done := 0"/>
    <Pump name="skipped" _skipIf="go"/>
    <Pump name="decided" _successIf="go" _post="done := done + 1"/>
    <Pump name="worker" n="2" _while="go" _post="done := done + 10"/>
  </Sequence>
</BehaviorTree>
</root>
'''


@pytest.fixture
def plugin_files(tmp_path):
    plugin = tmp_path / "pump_nodes.py"
    plugin.write_text(textwrap.dedent(PLUGIN))
    tree = tmp_path / "pump.xml"
    tree.write_text(CLASS_TREE)
    return plugin, tree


@pytest.mark.parametrize("fast", [True, False], ids=["fast", "interpreted"])
def test_a_plugins_own_class_gets_statuses_events_and_conditions_for_free(plugin_files, fast):
    plugin, tree_file = plugin_files
    reg = Registry()
    assert reg.load_plugin(str(plugin)) == ["Pump"]
    with fastpath.disabled() if not fast else _nothing():
        tree = bt_interp.load(str(tree_file), registry=reg, clock=ManualClock())
    events = []
    tree.add_listener(lambda e: events.append((e.tick, e.path.split("/")[-1], e.old.name, e.new.name)))
    worker = tree.find("worker")
    # tick 1: the Script runs, `skipped` is skipped, `decided` succeeds by _successIf, worker starts
    assert tree.tick() is R and worker.status is R and worker.count == 1
    assert tree.find("skipped").status is I and tree.find("decided").status is S
    assert tree.blackboard["done"] == 1  # _post ran after _successIf decided the result
    assert tree.tick() is R and worker.count == 2
    assert tree.tick() is S and tree.blackboard["done"] == 11  # worker completed: its _post ran
    assert worker.status is I  # reset by its parent once completed
    # a parent reports what it returned after its children
    assert events == [(1, "Script", "IDLE", "SUCCESS"), (1, "skipped", "IDLE", "SKIPPED"),
                      (1, "decided", "IDLE", "SUCCESS"), (1, "worker", "IDLE", "RUNNING"),
                      (1, "M", "IDLE", "RUNNING"), (3, "worker", "RUNNING", "SUCCESS"),
                      (3, "M", "RUNNING", "SUCCESS")]
    # _while turning false while RUNNING halts the node (its _halt runs) and skips it
    events.clear()
    assert tree.tick() is R
    tree.blackboard["go"] = False
    assert tree.tick() is S
    assert tree.blackboard["halts"] == 1 and worker.status is I and worker.count == 0
    assert (5, "worker", "RUNNING", "IDLE") in events and (5, "worker", "IDLE", "SKIPPED") in events
    # halting the tree halts the running node through _halt
    tree.blackboard["go"] = True
    tree.tick()
    assert worker.status is R
    tree.halt()
    assert tree.blackboard["halts"] == 2 and worker.status is I


def test_btrun_runs_a_plugins_own_class_with_its_trace(plugin_files, tmp_path):
    plugin, tree_file = plugin_files
    trace = tmp_path / "trace.jsonl"
    r = CliRunner().invoke(main, [str(tree_file), "--plugin", str(plugin), "--no-default-plugins", "--ticks", "5",
                                  "--trace", str(trace)])
    assert r.exit_code == 0, r.output
    rows = [json.loads(line) for line in trace.read_text().splitlines()]
    changes = [(row["path"].split("/")[-1], row["old"], row["new"]) for row in rows if "path" in row]
    assert ("worker", "IDLE", "RUNNING") in changes and ("worker", "RUNNING", "SUCCESS") in changes
    assert ("skipped", "IDLE", "SKIPPED") in changes and ("decided", "IDLE", "SUCCESS") in changes


def test_a_class_written_for_the_old_contract_is_adapted_not_left_idle():
    class Old(bt_interp.nodes.LeafNode):
        ID = "Old"

        def tick(self):  # the old contract: tick() returns a status and stores nothing
            return S

    assert Old._tick is not Node._tick and Old.tick is Node.tick
    reg = Registry()
    reg.register_class(Old)
    tree = bt_interp.loads(xml('<Sequence><Old _post="x := 1"/><Old/></Sequence>'), registry=reg,
                           clock=ManualClock())
    events = []
    tree.add_listener(lambda e: events.append((e.path, e.new)))
    assert tree.tick() is S and tree.blackboard["x"] == 1
    assert events == [("M/Old#1", S), ("M/Old#2", S), ("M", S)]


def test_a_plugins_own_class_that_raises_in_tick_or_halt_is_a_plugin_error():
    class Breaks(bt_interp.nodes.LeafNode):
        ID = "Breaks"

        def _tick(self):
            if self.blackboard.get("boom"):
                raise RuntimeError("tick trouble")
            return R

        def _halt(self):
            raise ValueError("halt trouble")

    reg = Registry()
    reg.register_class(Breaks)
    tree = bt_interp.loads(xml('<Fallback><Breaks/><AlwaysSuccess/></Fallback>'), registry=reg,
                           clock=ManualClock())
    assert tree.tick() is R
    tree.halt()  # the halt error is reported, the node still ends IDLE
    node = tree.find("Breaks")
    assert node.status is I
    assert "halt trouble" in tree.plugin_errors["M/Breaks"].error.message
    tree.blackboard["boom"] = True
    assert tree.tick() is S
    assert tree.plugin_errors["M/Breaks"].count == 2


# -- the core is typed ---------------------------------------------------------------------------

CORE = ["bt_interp/nodes", "bt_interp/engine/fastpath.py", "bt_interp/engine/conditions.py", "bt_interp/engine/watch.py"]


def test_mypy_strict_passes_on_the_tick_core(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    repo = Path(__file__).resolve().parent.parent
    r = subprocess.run([sys.executable, "-m", "mypy", "--strict", "--follow-imports=silent",
                        f"--cache-dir={tmp_path / 'cache'}", "--no-error-summary", *CORE],
                       cwd=repo, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr


@pytest.mark.parametrize("fast", [True, False], ids=["fast", "interpreted"])
def test_a_generator_action_that_returns_skipped_keeps_its_status_on_both_paths(fast):
    reg = Registry()

    def skipper():
        yield
        return K

    reg.register_action("Skipper", skipper)
    reg.register_condition("C", lambda: True)
    with fastpath.disabled() if not fast else _nothing():
        tree = bt_interp.loads(xml('<Sequence><C/><Skipper/><C/></Sequence>'), registry=reg, clock=ManualClock())
    events = []
    tree.add_listener(lambda e: events.append((e.tick, e.path, e.new)))
    assert [tree.tick() for _ in range(3)] == [R, S, R]
    assert tree.root._fast is fast  # the fast path inlines the generator action ("Y")
    assert (2, "M/Skipper", K) in events
    # SKIPPED is returned and reported, never stored: the stored statuses (bt_interp.engine.watch) say so
    stored = []
    tree.add_listener(lambda e: stored.append((e.path, e.new)), resets=True)
    assert [tree.tick() for _ in range(2)] == [S, R]
    assert ("M/Skipper", K) not in stored and ("M/Skipper", I) in stored
