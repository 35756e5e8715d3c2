"""A tree nothing observes runs code that reports no change; the first listener switches it back.

`bt_interp.engine.fastpath._unnoted`: with no listener and no sink (`TreeContext.emit` is None) the
generated code keeps no reported status (`Node._last`) and calls no `_note`. `Tree._install_emit`
sets each node's reported status from its stored one when the first listener comes, and the next
tick runs the code that reports changes.
"""

from __future__ import annotations

from bt_interp import ManualClock, Registry, Status, loads
from bt_interp.engine import fastpath

XML = """<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <ReactiveSequence name="root">
      <Fallback name="safe">
        <Check name="ok"/>
        <Check name="spare"/>
      </Fallback>
      <Sequence name="work">
        <Check name="ready"/>
        <Step name="step"/>
      </Sequence>
    </ReactiveSequence>
  </BehaviorTree>
</root>"""


def make_tree(results: dict):
    reg = Registry()

    @reg.condition("Check")
    def check(node) -> bool:
        return results.get(node.name, True)

    @reg.action("Step")
    def step(node):
        for _ in range(2):
            yield Status.RUNNING
        return Status.SUCCESS

    return loads(XML, registry=reg, clock=ManualClock())


def names(tree) -> list[str]:
    return [name for name, _src, _paths in fastpath.compiled_sources(tree.nodes)]


def test_an_unobserved_tree_runs_code_without_reports_and_ticks_as_a_listened_one():
    quiet, heard = make_tree({}), make_tree({})
    heard.add_listener(lambda e: None)
    got = [(quiet.tick(), heard.tick()) for _ in range(7)]
    assert [a for a, _ in got] == [b for _, b in got] == [Status.RUNNING] * 2 + [Status.SUCCESS] + \
        [Status.RUNNING] * 2 + [Status.SUCCESS, Status.RUNNING]
    assert [n.status for n in quiet.nodes] == [n.status for n in heard.nodes]
    assert names(quiet) and all(name.endswith(", unobserved>") for name in names(quiet)), names(quiet)
    assert not any("_note" in src for _n, src, _p in fastpath.compiled_sources(quiet.nodes))
    assert names(heard) and not any("unobserved" in name for name in names(heard)), names(heard)


def test_a_listener_added_between_ticks_hears_every_change_from_the_stored_statuses():
    results: dict = {}
    late, early = make_tree(results), make_tree(results)
    from_start: list = []
    early.add_listener(lambda e: from_start.append((e.tick, e.path, e.old, e.new)))
    for _ in range(4):
        late.tick(), early.tick()
    heard: list = []
    late.add_listener(lambda e: heard.append((e.tick, e.path, e.old, e.new)))
    results["ok"] = False          # the reactive Fallback's first child fails from now on
    from_start.clear()
    for _ in range(3):
        assert late.tick() is early.tick()
    assert not any("unobserved" in name for name in names(late)), names(late)
    # the late listener hears every change the early one heard, in order. They differ where a node's
    # reported status (kept by the early tree all along) was not its stored one when the late listener
    # came: a node reset to IDLE after it returned. Such a node is heard from IDLE, once, on its first
    # change after (which the early tree may not report at all: the same result again)
    key = lambda ev: (ev[0], ev[1], ev[3])   # noqa: E731 - (tick, path, new)
    early_keys = [key(ev) for ev in from_start]
    assert [key(ev) for ev in heard if key(ev) in set(early_keys)] == early_keys
    other = [ev for ev in heard if ev not in from_start]
    first = {}
    for i, ev in enumerate(heard):
        first.setdefault(ev[1], i)
    assert other and all(ev[2] is Status.IDLE and heard.index(ev) == first[ev[1]] for ev in other), other
    assert len(heard) > len(other)


def test_the_last_listener_removed_turns_the_reports_off_again():
    tree = make_tree({})
    fn = lambda e: None   # noqa: E731
    tree.add_listener(fn)
    tree.tick()
    assert not any("unobserved" in name for name in names(tree))
    tree.remove_listener(fn)
    tree.tick()
    assert all(name.endswith(", unobserved>") for name in names(tree)), names(tree)
    heard: list = []
    tree.add_listener(lambda e: heard.append((e.path, e.old, e.new)))
    tree.tick()     # tick 3: the action ends; what changed is heard from the stored statuses
    assert heard and all(old is not new for _p, old, new in heard)
    assert ("Main/work/step", Status.RUNNING, Status.SUCCESS) in heard


def test_btrun_quiet_runs_the_unobserved_code_and_flies_the_same_mission(monkeypatch):
    # --quiet tells no status change, so the run does not listen for them (cli._FlyObserver); the
    # narrative of a run without --quiet does, and both fly the same mission to the same summary
    from click.testing import CliRunner
    from bt_interp.cli import main
    from bt_interp.engine import tree as tree_module
    listened: list = []
    tick = tree_module.Tree.tick

    def recording_tick(self):
        if self.ctx.tick_count == 1:
            listened.append(self.ctx.emit is not None)
        return tick(self)

    monkeypatch.setattr(tree_module.Tree, "tick", recording_tick)
    runs = {}
    for flag in ("--quiet", "--verbose"):
        res = CliRunner().invoke(main, ["trees/auv_mission.xml", "--sim", "--scenario", "leak", flag])
        assert res.exit_code == 4, res.output
        lines = res.output.splitlines()
        start = max(i for i, line in enumerate(lines) if line.startswith("outcome:"))
        runs[flag] = [line.split("wall time:")[0] for line in lines[start:]]
    assert listened == [False, True]
    assert runs["--quiet"] == runs["--verbose"] and runs["--quiet"][0].startswith("outcome: aborted and surfaced")
