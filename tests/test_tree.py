"""The Tree API, plugin leaves, ports, blackboard scoping, plugin failures, tracing, halting."""

from __future__ import annotations

import pytest

import bt_interp
from bt_interp import ManualClock, Output, Registry, Status
from bt_interp.core.errors import BuildError, NodeExecutionError

S, F, R, I = Status.SUCCESS, Status.FAILURE, Status.RUNNING, Status.IDLE


def xml(body: str, *more: str) -> str:
    trees = "".join(more)
    return f'<root BTCPP_format="4" main_tree_to_execute="Main"><BehaviorTree ID="Main">{body}</BehaviorTree>{trees}</root>'


def test_generator_action_lifecycle_and_halt_cleanup():
    reg = Registry()
    log = []

    @reg.action("Work")
    def work(steps: int):
        log.append("start")
        try:
            for _ in range(steps):
                yield
                log.append("run")
            return True
        finally:
            log.append("cleanup")

    tree = bt_interp.loads(xml('<Work steps="2"/>'), registry=reg)
    assert [tree.tick() for _ in range(3)] == [R, R, S]
    assert log == ["start", "run", "run", "cleanup"]
    log.clear()
    assert tree.tick() is R
    tree.halt()
    assert log == ["start", "cleanup"]
    assert all(n.status is I for n in tree.nodes)


def test_reactive_sequence_halts_running_action_when_condition_fails():
    reg = Registry()
    safe = [True]
    log = []

    @reg.condition("Safe")
    def is_safe():
        return safe[0]

    @reg.action("Survey")
    def survey():
        log.append("start")
        try:
            while True:
                yield
        finally:
            log.append("halted")

    tree = bt_interp.loads(xml("<ReactiveSequence><Safe/><Survey/></ReactiveSequence>"), registry=reg)
    assert tree.tick() is R and tree.tick() is R
    safe[0] = False
    assert tree.tick() is F
    assert log == ["start", "halted"]


def test_ports_literals_blackboard_and_outputs():
    reg = Registry()
    seen = []

    @reg.action("Use")
    def use(depth: float, names: list[str], flag: bool = False):
        seen.append((depth, names, flag))
        return True

    @reg.action("Produce")
    def produce(out: Output[int]):
        out.set(7)
        return True

    tree = bt_interp.loads(xml('<Sequence><Produce out="{n}"/><Use depth="{n}" names="a;b"/>'
                               '<Use depth="2.5" names="" flag="true"/></Sequence>'), registry=reg)
    assert tree.tick() is S
    assert seen == [(7, ["a", "b"], False), (2.5, [], True)]
    assert tree.blackboard["n"] == 7


def test_blackboard_string_is_converted_by_the_port_type():
    reg = Registry()
    got = []

    @reg.condition("Deep")
    def deep(depth: float):
        got.append(depth)
        return depth > 10

    tree = bt_interp.loads(xml('<Sequence><SetBlackboard output_key="d" value="12.5"/><Deep depth="{d}"/></Sequence>'),
                           registry=reg)
    assert tree.tick() is S and got == [12.5]


def test_bad_port_value_is_a_located_build_error():
    reg = Registry()

    @reg.condition("Deep")
    def deep(depth: float):
        return True

    with pytest.raises(BuildError) as ei:
        bt_interp.loads(xml('\n<Deep depth="five"/>'), registry=reg)
    d = ei.value.diagnostics[0]
    assert "port 'depth'" in d.message and "'five' is not a number" in d.message
    assert d.loc.line == 2


def test_unknown_node_and_port_get_did_you_mean():
    reg = Registry()

    @reg.action("GoToDepth")
    def go_to_depth(depth: float):
        return True

    with pytest.raises(BuildError) as ei:
        bt_interp.loads(xml('<Sequence><GoToDeph depth="1"/><GoToDepth dept="1"/></Sequence>'), registry=reg)
    msgs = [(d.message, d.hint) for d in ei.value.diagnostics]
    assert ("unknown node 'GoToDeph'" in msgs[0][0]) and "GoToDepth" in msgs[0][1]
    assert any("has no port 'dept'" in m and "depth" in (h or "") for m, h in msgs)
    assert any("missing the required port 'depth'" in m for m, _ in msgs)


def test_plugin_exception_is_failure_reported_once_and_fallback_takes_over():
    reg = Registry()
    errors = []

    @reg.condition("Broken")
    def broken():
        raise RuntimeError("sensor driver crashed")

    @reg.action("SafetyAction")
    def safety():
        return True

    tree = bt_interp.loads(xml("<ReactiveFallback><Broken/><SafetyAction/></ReactiveFallback>"), registry=reg)
    tree.add_error_listener(errors.append)
    assert [tree.tick() for _ in range(3)] == [S, S, S]
    assert len(errors) == 1
    err = errors[0]
    assert isinstance(err, NodeExecutionError)
    assert "Main/Broken" in err.message and "sensor driver crashed" in err.message
    assert err.loc.line == 1
    assert tree.plugin_errors["Main/Broken"].count == 3


def test_strict_mode_makes_plugin_exceptions_fatal():
    reg = Registry()

    @reg.condition("Broken")
    def broken():
        raise ValueError("boom")

    tree = bt_interp.loads(xml("<Broken/>"), registry=reg, strict=True)
    with pytest.raises(NodeExecutionError, match="boom") as ei:
        tree.tick()
    assert ei.value.exit_code == 3


@pytest.mark.parametrize("ret", [None, "yes", 3, [1]])
def test_bad_return_values_are_plugin_errors(ret):
    reg = Registry()
    reg.register_condition("Odd", lambda: ret)
    tree = bt_interp.loads(xml("<Odd/>"), registry=reg)
    errs = []
    tree.add_error_listener(errs.append)
    assert tree.tick() is F
    assert "returned" in errs[0].message and "bool" in errs[0].message


def test_plain_action_returning_running_is_refused():
    reg = Registry()
    reg.register_action("Poll", lambda: Status.RUNNING)
    tree = bt_interp.loads(xml("<Poll/>"), registry=reg)
    errs = []
    tree.add_error_listener(errs.append)
    assert tree.tick() is F
    assert "cannot return RUNNING" in errs[0].message


def test_context_parameters():
    reg = Registry()
    got = {}

    @reg.action("Ctx")
    def ctx(vehicle, blackboard, clock, node):
        got.update(vehicle=vehicle, now=clock.now(), path=node.path, name=node.name)
        blackboard["seen"] = True
        return True

    clock = ManualClock(12.5)
    tree = bt_interp.loads(xml('<Ctx name="probe"/>'), registry=reg, backend="the-vehicle", clock=clock)
    assert tree.tick() is S
    assert got == {"vehicle": "the-vehicle", "now": 12.5, "path": "Main", "name": "probe"}
    assert tree.blackboard["seen"] is True


def test_subtree_remapping_autoremap_and_root_key():
    reg = Registry()
    seen = []

    @reg.condition("Read")
    def read(blackboard, key: str):
        seen.append(blackboard.get(key))
        return True

    text = xml('<Sequence><SetBlackboard output_key="outer" value="A"/>'
               '<SetBlackboard output_key="shared" value="B"/>'
               '<SubTree ID="Remapped" inner="{outer}" literal="L"/>'
               '<SubTree ID="Auto" _autoremap="true"/></Sequence>',
               '<BehaviorTree ID="Remapped"><Sequence><Read key="inner"/><Read key="literal"/><Read key="@shared"/>'
               '<Read key="shared"/></Sequence></BehaviorTree>',
               '<BehaviorTree ID="Auto"><Sequence><Read key="shared"/>'
               '<SetBlackboard output_key="made_inside" value="1"/></Sequence></BehaviorTree>')
    tree = bt_interp.loads(text, registry=reg)
    assert tree.tick() is S
    assert seen == ["A", "L", "B", None, "B"]
    assert tree.blackboard["made_inside"] == "1"


def test_subtree_recursion_is_a_build_error():
    text = xml('<SubTree ID="A"/>', '<BehaviorTree ID="A"><SubTree ID="Main"/></BehaviorTree>')
    with pytest.raises(BuildError, match=r"SubTree recursion: Main -> A -> Main"):
        bt_interp.loads(text)


def test_status_change_events():
    reg = Registry()
    flag = [False]
    reg.register_condition("Flag", lambda: flag[0])
    tree = bt_interp.loads(xml("<Inverter><Flag/></Inverter>"), registry=reg, clock=ManualClock())
    events = []
    tree.add_listener(events.append)
    tree.tick()
    tree.tick()  # nothing changes: no events
    flag[0] = True
    tree.tick()
    changes = [(e.tick, e.path, e.old, e.new) for e in events]
    assert changes == [(1, "Main/Flag", I, F), (1, "Main", I, S), (3, "Main/Flag", F, S), (3, "Main", S, F)]


def test_time_nodes_use_the_tree_clock():
    clock = ManualClock()
    tree = bt_interp.loads(xml('<Sequence><Sleep msec="500"/><AlwaysSuccess/></Sequence>'), clock=clock)
    assert tree.tick() is R
    clock.advance(0.4)
    assert tree.tick() is R
    clock.advance(0.1)
    assert tree.tick() is S


def test_run_loop_ticks_at_the_rate_of_its_clock():
    clock = ManualClock()
    tree = bt_interp.loads(xml('<Sleep msec="1000"/>'), clock=clock)
    assert tree.run(rate=10) is S
    assert tree.tick_count == 11 and abs(clock.now() - 1.0) < 1e-9


def test_run_loop_halts_on_keyboard_interrupt():
    reg = Registry()
    log = []

    @reg.action("Forever")
    def forever():
        try:
            while True:
                yield
        finally:
            log.append("cleanup")

    class InterruptingClock(ManualClock):
        def sleep(self, dt):
            super().sleep(dt)
            if self.now() > 0.25:
                raise KeyboardInterrupt

    tree = bt_interp.loads(xml("<Forever/>"), registry=reg, clock=InterruptingClock())
    with pytest.raises(KeyboardInterrupt):
        tree.run(rate=10)
    assert log == ["cleanup"]
    assert tree.root.status is I


def test_scripted_preconditions_and_postconditions():
    reg = Registry()
    reg.register_action("Act", lambda: True)
    text = xml('<Sequence><Script code="n := 0"/>'
               '<Act _skipIf="n > 0" _onSuccess="n += 1"/><Act _skipIf="n > 0" _onSuccess="n += 10"/>'
               '<Act _failureIf="n == 1" _post="done := true"/></Sequence>')
    tree = bt_interp.loads(text, registry=reg)
    assert tree.tick() is F
    # as BT.CPP's executeTick: post-conditions run after a pre-condition decided the result too
    assert tree.blackboard["n"] == 1 and tree.blackboard["done"] is True


def test_script_syntax_error_is_located_in_the_file():
    with pytest.raises(bt_interp.LoadError) as ei:
        bt_interp.loads(xml('\n  <Script code="x := := 1"/>'))
    d = ei.value.diagnostics[0]
    assert d.loc.line == 2 and d.loc.col > 10


def test_v3_node_ids_name_their_v4_replacement_at_build():
    # SequenceStar stays an alias of SequenceWithMemory, as in BT.CPP 4.x
    assert bt_interp.loads(xml("<SequenceStar><AlwaysSuccess/></SequenceStar>")).tick() is S
    with pytest.raises(BuildError) as ei:
        bt_interp.loads(xml("<RetryUntilSuccesful num_attempts='2'><AlwaysSuccess/></RetryUntilSuccesful>"))
    d = ei.value.diagnostics[0]
    assert d.message == "RetryUntilSuccesful is the v3 spelling of RetryUntilSuccessful"
    assert "RetryUntilSuccessful" in d.hint and "--from-v3" in d.hint and d.code == "v3"


def test_scripts_work_in_yaml_trees():
    from bt_interp import formats
    text = xml('<Sequence><Script code="n := 2"/><AlwaysSuccess _skipIf="n > 1" _onSuccess="hit := true"/>'
               '<ScriptCondition code="n == 2" _post="seen := n * 10"/></Sequence>')
    yaml_text = formats.dumps(formats.parse(text), "yaml")
    assert "n := 2" in yaml_text and "_skipIf" in yaml_text
    t_xml = bt_interp.loads(text)
    t_yaml = bt_interp.loads(yaml_text, format="yaml")
    assert t_xml.tick() is t_yaml.tick() is S
    assert t_yaml.blackboard.snapshot() == t_xml.blackboard.snapshot() == {"n": 2, "seen": 20.0}


# -- how trees are made: node factories and the GC ---------------------------------------------
def test_node_factories_give_each_node_fresh_state_and_keep_custom_init_classes_working():
    from bt_interp.nodes.base import LeafNode, make_factory
    from bt_interp.nodes.controls import Parallel

    class Counter(LeafNode):  # a user's node class with its own __init__
        ID = "Counter"

        def __init__(self, *a, **kw):
            super().__init__(*a, **kw)
            self.ticks = 0

        def tick(self):
            self.ticks += 1
            self.status = S if self.ticks >= 2 else R
            return self.status

    reg = Registry()
    reg.register_class(Counter)
    text = xml('<Parallel success_count="2" failure_count="1"><Counter/><Counter/></Parallel>')
    tree = bt_interp.loads(text, registry=reg, clock=ManualClock())
    par = tree.root
    assert isinstance(par, Parallel) and [type(c) for c in par.children] == [Counter, Counter]
    assert [tree.tick(), tree.tick()] == [R, S]
    assert [c.ticks for c in par.children] == [2, 2]
    # a factory-made node equals an __init__-made one, and mutable state is not shared
    make = make_factory(Parallel)
    a, b = make("p", "Main/p", None, None, None, None, "Parallel"), Parallel("p", "Main/p", None, None)
    drop = ("loc", "_spec")  # a factory-made node looks its loc up in its NodeSpec, when asked
    assert {k: v for k, v in vars(a).items() if k not in drop} == {k: v for k, v in vars(b).items() if k not in drop}
    assert a.loc is None and b.loc is None and a.completed is not b.completed
    # built nodes know where they came from
    first = text.index("<Counter/>")
    assert [(c.loc.line, c.loc.col) for c in par.children] == [(1, first + 1), (1, first + 11)]
    assert par.loc.col == text.index("<Parallel") + 1
    a.completed.add(1)
    assert make("q", "q", None, None, None, None, "Parallel").completed == set()
    with pytest.raises(TypeError, match="no state 'bogus'"):
        Parallel("p", "p", None, None, bogus=1)


def test_loading_moves_the_new_tree_to_the_oldest_gc_generation_without_unfreezing_others():
    import gc

    text = xml("<Sequence>" + "<AlwaysSuccess/>" * 300 + "</Sequence>")
    gc.unfreeze()  # in-process CLI tests leave btrun's frozen heap behind
    gc.collect()
    tree = bt_interp.loads(text, clock=ManualClock())
    assert gc.isenabled()
    young = {id(o) for o in gc.get_objects(generation=0)} | {id(o) for o in gc.get_objects(generation=1)}
    assert not any(id(n) in young for n in tree.nodes)  # no collection will rescan them soon
    assert gc.get_freeze_count() == 0
    # a process that keeps objects frozen (btrun does) keeps them frozen
    keep = [object(), [1]]
    gc.freeze()
    try:
        frozen = gc.get_freeze_count()
        tree2 = bt_interp.loads(text, clock=ManualClock())
        assert gc.get_freeze_count() == frozen and tree2.tick() is S
    finally:
        gc.unfreeze()
    del keep, tree, tree2
    gc.collect()


def test_trees_loaded_and_dropped_over_and_over_are_collected(monkeypatch):
    """The objects `no_gc` moves to the oldest generation count towards a full collection
    (`bt_interp.core.gcpause`): CPython's own count leaves them out, and a process that only loaded
    trees (a script, a test worker) kept every dropped tree's objects alive (480,000 objects after
    300 loads of the AUV mission; the collection that finally came took 19 s in a test worker)."""
    import gc

    from bt_interp.core import gcpause

    MIN_FULL = 20_000                                        # (the rule is the same at any floor)
    monkeypatch.setattr(gcpause, "MIN_FULL", MIN_FULL)
    LOADS = 100
    text = xml("<Sequence>" + "<AlwaysSuccess/>" * 300 + "</Sequence>")
    gc.unfreeze()  # in-process CLI tests leave btrun's frozen heap behind
    gc.collect()
    before = len(gc.get_objects())
    for _ in range(LOADS):
        tree = bt_interp.loads(text, clock=ManualClock())
        assert tree.tick() is S
        del tree
    grown = len(gc.get_objects()) - before
    one = bt_interp.loads(text, clock=ManualClock())
    per_tree = len(gc.get_objects()) - before - grown
    del one
    assert per_tree > 500                                    # a tree is many objects...
    assert LOADS * per_tree > MIN_FULL + 50 * per_tree         # (so the bound below can fail)
    assert grown < MIN_FULL + 50 * per_tree, (grown, per_tree)   # ...and the dropped ones are not kept
