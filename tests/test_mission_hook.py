"""Issue 26 item 4: the engine knows no AUV.  A domain's mission rules are a hook its plugin
declares (`bt_interp.core.mission`); the runner asks it every tick, and without one a run's outcome is
the tree's own result.  The AUV's rules (abort latch, finalisation, the surface hold) are
`plugins/auv.py`'s `AuvMission`."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from bt_interp import Registry, Status
from bt_interp.cli import main
from bt_interp.core.mission import MissionHook, MissionState, PlainMission
from bt_interp.run.runner import RunOptions, make_registry, run_file

REPO = Path(__file__).resolve().parents[1]
RUNNER = REPO / "bt_interp" / "run" / "runner.py"


def write(tmp_path, body: str, name: str = "t.xml") -> str:
    f = tmp_path / name
    f.write_text(f'<root BTCPP_format="4"><BehaviorTree ID="T">{body}</BehaviorTree></root>')
    return str(f)


class Docking(MissionHook):
    """A test domain: `cancel` aborts, `docked` is safe, SUCCESS is "docked and done"."""

    words = {MissionState.FINALISED: "docked and done", MissionState.ABORTED: "cancelled",
             MissionState.ABORTED_SAFE: "cancelled, docked"}
    seen: list = []

    def state(self, status):
        bb = self.context.tree.blackboard
        Docking.seen.append(status)
        if bb.get("cancel", False):
            return MissionState.ABORTED_SAFE if bb.get("docked", False) else MissionState.ABORTED
        return MissionState.FINALISED if status is Status.SUCCESS else MissionState.RUNNING

    def may_end(self, state, now):
        return state is MissionState.ABORTED_SAFE


def docking_registry(*, accept: bool = True) -> Registry:
    reg = make_registry(default_plugins=False)

    @reg.action("Dock")
    def dock(blackboard):
        blackboard["docked"] = True
        return True

    @reg.action("Forever")
    def forever():
        while True:
            yield
    reg.register_mission_hook("docking", Docking if accept else (lambda ctx: None))
    return reg


def fly(tree: str, reg: Registry, **kw):
    return run_file(RunOptions(file=tree, default_plugins=False, rate=1000, signals=False, **kw), registry=reg)


def test_the_runner_names_no_auv_rule():
    text = RUNNER.read_text()
    for word in ("mission_aborted", "MissionFinalised", "Finalisation", "aborted and surfaced",
                 "mission finalised", "at_surface", "waypoints_visited", "unmonitored"):
        assert word not in text, word


def test_a_declared_hook_decides_the_outcome_and_the_exit_code(tmp_path):
    reg = docking_registry()
    Docking.seen = []
    r = fly(write(tmp_path, '<Sequence><SetBlackboard output_key="cancel" value="true"/><Dock/><Forever/>'
                            '</Sequence>'), reg)
    # the run ended while the tree still ran (the hook's may_end), after the first tick
    assert (r.status, r.outcome, r.exit_code, r.aborted) == (Status.RUNNING, "cancelled, docked", 4, True)
    assert r.mission_state is MissionState.ABORTED_SAFE and r.ticks == 1 and Docking.seen[0] is Status.RUNNING
    r = fly(write(tmp_path, '<AlwaysSuccess/>'), reg)
    assert (r.outcome, r.exit_code, r.mission_state) == ("docked and done", 0, MissionState.FINALISED)
    # aborted, never safe: SUCCESS is the verdict "cancelled", exit 1
    r = fly(write(tmp_path, '<SetBlackboard output_key="cancel" value="true"/>'), reg)
    assert (r.outcome, r.exit_code, r.aborted) == ("cancelled", 1, True)


def test_failure_is_always_the_trees_own(tmp_path):
    reg = docking_registry()
    r = fly(write(tmp_path, '<Sequence><SetBlackboard output_key="cancel" value="true"/><Dock/>'
                            '<AlwaysFailure/></Sequence>'), reg)
    # Dock set `docked` and the tree failed in the same tick: the hook was asked after the tick
    assert (r.status, r.outcome, r.exit_code) == (Status.FAILURE, "tree returned FAILURE", 1)
    assert r.mission_state is None and r.aborted


def test_without_a_hook_the_outcome_is_the_trees(tmp_path):
    reg = make_registry(default_plugins=False)
    for body, outcome, code in (("<AlwaysSuccess/>", "tree returned SUCCESS", 0),
                                ("<AlwaysFailure/>", "tree returned FAILURE", 1),
                                ('<SetBlackboard output_key="mission_aborted" value="true"/>',
                                 "tree returned SUCCESS", 0)):   # the AUV's latch is no word of the engine
        r = fly(write(tmp_path, body), reg)
        assert (r.outcome, r.exit_code, r.mission_state, r.aborted) == (outcome, code, None, False), body
    r = fly(write(tmp_path, '<KeepRunningUntilFailure><AlwaysSuccess/></KeepRunningUntilFailure>'), reg, ticks=3)
    assert (r.outcome, r.exit_code, r.ticks) == ("tick limit", 1, 3)


def test_a_hook_that_declines_the_tree_leaves_it_plain(tmp_path):
    r = fly(write(tmp_path, "<AlwaysSuccess/>"), docking_registry(accept=False))
    assert (r.outcome, r.exit_code) == ("tree returned SUCCESS", 0)


def test_the_last_declared_hook_wins_over_the_installed_auv_one(tmp_path):
    reg = make_registry()                      # the installed `auv` plugin declares AuvMission
    assert list(reg.mission_hooks) == ["auv"]
    reg.register_mission_hook("docking", Docking)
    r = run_file(RunOptions(file=write(tmp_path, "<AlwaysSuccess/>"), sim=True, signals=False), registry=reg)
    assert r.outcome == "docked and done"
    assert list(reg.mission_hooks) == ["auv", "docking"]


def test_the_auv_rules_come_from_the_plugin_and_the_simulator(tmp_path):
    import plugins.auv as auv
    reg = Registry()
    auv.register(reg)
    assert reg.mission_hooks == {"auv": auv.AuvMission}
    auv.register(reg)                            # loaded twice (entry point, then by path): one hook
    assert list(reg.mission_hooks) == ["auv"]
    # no plugin at all: the simulator's missions are AUV missions (the surface hold ends the run)
    tree = write(tmp_path, '<Sequence><SetBlackboard output_key="mission_aborted" value="true"/>'
                           '<KeepRunningUntilFailure><AlwaysSuccess/></KeepRunningUntilFailure></Sequence>')
    r = run_file(RunOptions(file=tree, sim=True, default_plugins=False, signals=False, surface_hold=5.0),
                 registry=make_registry(default_plugins=False))
    assert (r.outcome, r.exit_code, r.status) == ("aborted and surfaced", 4, Status.RUNNING)
    assert r.sim_time == pytest.approx(5.0, abs=0.15)        # held at the surface for surface_hold s
    # no backend: aborted, never "surfaced" (nothing to be at the surface), never "finalised"
    r = run_file(RunOptions(file=write(tmp_path, '<SetBlackboard output_key="mission_aborted" value="true"/>'),
                            signals=False), registry=make_registry())
    assert (r.outcome, r.exit_code) == ("aborted", 1)


def test_a_plugin_that_fails_midway_leaves_no_hook(tmp_path):
    f = tmp_path / "half.py"
    f.write_text("from bt_interp.core.mission import PlainMission\n"
                 "def register(reg):\n    reg.register_mission_hook('half', PlainMission)\n    raise ValueError('boom')\n")
    reg = Registry()
    with pytest.raises(Exception):
        reg.load_plugin(str(f))
    assert reg.mission_hooks == {}
    assert PlainMission  # the base class alone is the plain rule
    with pytest.raises(Exception, match="give a name and a factory"):
        reg.register_mission_hook("x", "not callable")  # type: ignore[arg-type]


def test_the_cli_gives_the_hooks_exit_code(tmp_path):
    plugin = tmp_path / "docking.py"
    plugin.write_text("from bt_interp.core.mission import MissionHook, MissionState\n"
                      "class Safe(MissionHook):\n"
                      "    words = {MissionState.ABORTED_SAFE: 'stood down'}\n"
                      "    def state(self, status):\n"
                      "        return MissionState.ABORTED_SAFE\n"
                      "def register(reg):\n    reg.register_mission_hook('safe', Safe)\n")
    r = CliRunner().invoke(main, [write(tmp_path, "<AlwaysSuccess/>"), "--plugin", str(plugin), "-q",
                                  "--no-default-plugins"])
    assert r.exit_code == 4 and "outcome: stood down  (root SUCCESS)" in r.output, r.output


@pytest.mark.parametrize("body, where", [
    ("    def state(self, status):\n        return 1 / 0\n", "state()"),
    ("    def __init__(self, context):\n        raise KeyError('nope')\n", "its factory"),
    ("    def summarise(self, summary):\n        summary['x'] = summary['missing']\n", "summarise()"),
])
def test_a_hook_that_raises_is_the_plugins_error_not_a_traceback(tmp_path, body, where):
    plugin = tmp_path / "bad_hook.py"
    plugin.write_text("from bt_interp.core.mission import MissionHook\n"
                      "class Bad(MissionHook):\n" + body +
                      "def register(reg):\n    reg.register_mission_hook('bad', Bad)\n")
    r = CliRunner().invoke(main, [write(tmp_path, "<AlwaysSuccess/>"), "--plugin", str(plugin), "-q",
                                  "--no-default-plugins", "--trace", str(tmp_path / "t.jsonl")])
    assert r.exit_code == 3, r.output
    assert f"mission hook 'bad' failed in {where}" in r.output and "Traceback" not in r.output
    assert f"{plugin}:" in r.output                      # located in the hook's code
