"""`btrun FILE` options beyond the defaults: --backend, --live, --json, --time-limit, --ticks, progress."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

from click.testing import CliRunner

from bt_interp import Registry, load
from bt_interp.backends.sim import Simulator, load_scenario
from bt_interp.cli import main
from bt_interp.render.narrative import mission_phase

ROOT = Path(__file__).resolve().parents[1]
AUV = str(ROOT / "trees" / "auv_mission.xml")


def test_backend_factory_from_a_file(tmp_path):
    # a team's own backend: here it wraps the simulator, but only through the factory interface
    f = tmp_path / "my_backend.py"
    f.write_text(textwrap.dedent("""
        from bt_interp.backends.sim import Simulator
        CALLS = []
        def create(scenario, seed):
            CALLS.append((sorted(scenario)[:3], seed))
            return Simulator(scenario, seed=seed)
    """))
    r = CliRunner().invoke(main, [AUV, "--backend", f"{f}:create", "--scenario", "nominal", "--seed", "3",
                                  "-q", "--json"])
    assert r.exit_code == 0, r.output
    data = json.loads(r.output[r.output.index("{"):])
    assert data["outcome"] == "mission finalised"
    assert data["sim_time"] > 600


def test_backend_errors_are_clear(tmp_path):
    r = CliRunner().invoke(main, [AUV, "--backend", "no_such_module_abc:create"])
    assert r.exit_code == 2
    assert "cannot import backend module 'no_such_module_abc'" in r.output
    r = CliRunner().invoke(main, [AUV, "--backend", "nocolon"])
    assert r.exit_code == 2 and "MODULE:FACTORY" in r.output


def test_time_limit_and_tick_limit():
    r = CliRunner().invoke(main, [AUV, "--sim", "--time-limit", "120", "-q", "--json"])
    assert r.exit_code == 1
    data = json.loads(r.output[r.output.index("{"):])
    assert data["outcome"] == "timed out" and abs(data["sim_time"] - 120) < 0.2
    r = CliRunner().invoke(main, [AUV, "--sim", "--ticks", "25", "-q", "--json"])
    data = json.loads(r.output[r.output.index("{"):])
    assert data["outcome"] == "tick limit" and data["ticks"] == 25


def test_live_view_shows_the_tree_with_statuses(tmp_path):
    f = tmp_path / "t.xml"
    f.write_text('<root BTCPP_format="4"><BehaviorTree ID="M"><Sequence><Sleep msec="150"/><AlwaysSuccess/>'
                 '</Sequence></BehaviorTree></root>')
    # not a terminal (CliRunner's output is a buffer): the plain narrative, no screen frames;
    # the terminal UI itself is tested under a pseudo-terminal in tests/test_live.py
    r = CliRunner().invoke(main, [str(f), "--no-default-plugins", "--live", "--rate", "20"])
    assert r.exit_code == 0, r.output
    assert r.stderr.splitlines()[0] == "note: --live needs a terminal; narrating instead"
    assert "\x1b[" not in r.stdout
    assert [line.split(None, 2)[2] for line in r.stdout.splitlines()[:3]] == [
        "Sleep running", "Sleep done", "AlwaysSuccess done"]


def test_mission_phase_follows_the_running_module():
    reg = Registry()
    reg.load_entry_points(strict=True)
    sim = Simulator(load_scenario("nominal"), seed=1)
    tree = load(AUV, registry=reg, backend=sim.vehicle, clock=sim.clock, blackboard=sim.mission)
    phases = []
    for _ in range(30000):
        s = tree.tick()
        phase = mission_phase(tree)
        if not phases or phases[-1] != phase:
            phases.append(phase)
        if s.value != "RUNNING":
            break
        sim.clock.sleep(0.1)
    assert phases[0] == "Preparation" and "Execution" in phases and "Finalisation" in phases
    assert phases.index("Execution") < phases.index("Finalisation")
