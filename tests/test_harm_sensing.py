"""Harm with consequences and its measures, and the realistic-sensing scenario options
(bt_interp/backends/sim/simulator.py, sensing.py, bt_interp/run/harm.py)."""

from __future__ import annotations

import copy
import json
import math

import pytest

from bt_interp import Registry
from bt_interp.backends.sim import Simulator, load_scenario
from bt_interp.backends.sim.sensing import FaultSensor
from bt_interp.core.errors import LoadError
from bt_interp.run.runner import RunOptions, run_file

BASE = {
    "seed": 3,
    "time_limit": 3600,
    "vehicle": {"start": {"x": 0, "y": 0, "depth": 10, "heading": 0}},
    "world": {"ship": {"x": -100, "y": 0, "stand_off": 50}, "bathymetry": {"depth": 50}},
    "mission": {"target_depth": 10, "survey": {"waypoints": [[500, 0], [500, 100]]}, "max_depth": 20,
                "min_altitude": 2},
}


def scenario(**changes) -> dict:
    d = copy.deepcopy(BASE)
    for dotted, value in changes.items():
        *parents, last = dotted.split(".")
        node = d
        for p in parents:
            node = node.setdefault(p, {})
        node[last] = value
    return d


def steps(sim: Simulator, seconds: float, each=None) -> list:
    out = []
    for _ in range(int(round(seconds / sim.dt))):
        sim.step()
        if each is not None:
            out.append(each(sim))
    return out


def kinds(sim, prefix=""):
    return [(e["kind"], e["data"].get("fault"), e["data"].get("cause")) for e in sim.events
            if e["kind"].startswith(prefix)]


# ---- harm: consequences -------------------------------------------------------------------
def _collider(**changes) -> Simulator:
    s = Simulator(scenario(**{"world.obstacles": [{"x": 40, "y": 0, "radius": 5}], **changes}))
    s.vehicle.go_to(500, 0, depth=10)
    return s


def test_a_collision_holes_the_hull_by_default():
    s = _collider()
    assert s.run_until(lambda x: x.collisions > 0, 120)
    assert s.vehicle.leak and s._true_leak
    assert ("fault_injected", "leak", "collision") in kinds(s, "fault_")
    assert s.summary()["collisions"] == 1 and "leak" in s.summary()["faults"]
    assert s.vehicle.prop_ok


def test_harm_consequences_are_configurable():
    s = _collider(harm={"collision": {"leak": False, "prop_stuck": True}})
    assert s.run_until(lambda x: x.collisions > 0, 120)
    assert not s.vehicle.leak and not s.vehicle.prop_ok
    steps(s, 20)
    assert s.vehicle.speed < 0.05          # a stuck propeller: the vehicle coasts to a stop
    quiet = _collider(harm={"collision": {"leak": False}})
    assert quiet.run_until(lambda x: x.collisions > 0, 120)
    assert kinds(quiet, "fault_") == [] and quiet.vehicle.prop_ok


def test_seabed_contact_fouls_the_propeller_and_is_measured():
    s = Simulator(scenario(**{"world.bathymetry": {"depth": 15}, "mission.max_depth": 12}))
    s.vehicle.go_to(500, 0, depth=30)
    assert s.run_until(lambda x: x.seabed_contacts > 0, 200)
    assert not s.vehicle.prop_ok and ("fault_injected", "prop_stuck", "seabed_contact") in kinds(s, "fault_")
    steps(s, 10)
    h = s.summary()
    assert h["seabed_contacts"] == 1
    assert h["max_depth_excess"] == pytest.approx(3.0, abs=0.05)     # 15 m seabed, 12 m limit
    assert h["time_in_unsafe_state"] >= 10.0
    with pytest.raises(LoadError) as e:
        Simulator(scenario(harm={"seabed_contact": {"leek": True}}))
    assert "unknown key 'leek'" in str(e.value) and "did you mean 'leak'?" in str(e.value)


def test_unsafe_time_counts_the_envelope_and_nothing_else():
    s = Simulator(scenario())
    s.vehicle.go_to(500, 0, depth=10)
    steps(s, 30)
    assert s.summary()["time_in_unsafe_state"] == 0.0 and s.summary()["max_depth_excess"] == 0.0
    deep = Simulator(scenario(**{"mission.max_depth": 8}))
    deep.vehicle.go_to(500, 0, depth=10)
    steps(deep, 30)
    assert deep.summary()["time_in_unsafe_state"] == pytest.approx(30.0, abs=0.11)
    assert deep.summary()["max_depth_excess"] == pytest.approx(2.0, abs=0.05)


# ---- sensing: fault sensors ----------------------------------------------------------------
def test_fault_sensor_delay_debounce_and_false_alarms_unit():
    class Never:
        def random(self):
            return 1.0

    s = FaultSensor("leak", {"delay": 1.0, "debounce": 0.3})
    seq = [s.update(t >= 2.0, round(t, 1), 0.1, Never())[0] for t in [i / 10 for i in range(1, 60)]]
    first = seq.index(True)
    assert round((first + 1) / 10, 1) == 3.3    # truth at 2.0 s, +1.0 s delay, +0.3 s debounce

    class Always:
        def random(self):
            return 0.0

    alarm = FaultSensor("leak", {"false_alarm_rate": 3600.0, "false_alarm_duration": 0.2, "debounce": 0.5})
    got = [alarm.update(False, i / 10, 0.1, Always())[0] for i in range(1, 40)]
    assert any(got)            # a continuous stream of alarms holds longer than the debounce
    short = FaultSensor("leak", {"false_alarm_rate": 3600.0, "false_alarm_duration": 0.2, "debounce": 0.5})
    flips = iter([0.0] + [1.0] * 100)

    class Once:
        def random(self):
            return next(flips)

    assert not any(short.update(False, i / 10, 0.1, Once())[0] for i in range(1, 40))  # one 0.2 s alarm: filtered


def test_leak_detection_delay_in_the_simulator():
    s = Simulator(scenario(faults=[{"kind": "leak", "at": 5}], sensing={"leak": {"delay": 2.0}}))
    seen = steps(s, 10, lambda x: (x.time, x.vehicle.leak, x._true_leak))
    t_true = next(t for t, _, true in seen if true)
    t_seen = next(t for t, rep, _ in seen if rep)
    assert t_true == pytest.approx(5.0, abs=0.11) and t_seen - t_true == pytest.approx(2.0, abs=0.11)
    assert s.detections == [{"time": pytest.approx(t_seen), "fault": "leak", "index": 0,
                             "step": s.detections[0]["step"]}]
    # the ideal sensor reports in the step of the injection
    ideal = Simulator(scenario(faults=[{"kind": "leak", "at": 5}]))
    steps(ideal, 10)
    assert ideal.detections[0]["time"] == pytest.approx(5.0, abs=0.11)


def test_false_alarms_are_events_and_debounce_filters_them():
    noisy = Simulator(scenario(sensing={"leak": {"false_alarm_rate": 60.0, "false_alarm_duration": 0.3}}))
    steps(noisy, 600)
    alarms = [e for e in noisy.events if e["kind"] == "false_alarm"]
    assert 3 <= len(alarms) <= 30 and not noisy._true_leak   # about 10 in ten minutes
    filtered = Simulator(scenario(sensing={"leak": {"false_alarm_rate": 60.0, "false_alarm_duration": 0.3,
                                                    "debounce": 1.0}}))
    steps(filtered, 600)
    assert [e for e in filtered.events if e["kind"] == "false_alarm"] == []
    assert [e for e in filtered.events if e["kind"] == "false_alarm_raw"]


def test_a_false_alarm_aborts_the_papers_tree_and_debounce_prevents_it():
    def fly(sensing):
        data = load_scenario("nominal").as_dict()
        data["sensing"] = sensing
        reg = Registry()
        reg.load_plugin("plugins/auv.py")
        return run_file(RunOptions(file="trees/auv_mission.xml", sim=True, scenario_data=data, seed=2,
                                   default_plugins=False), registry=reg)

    alarmed = fly({"leak": {"false_alarm_rate": 20.0, "false_alarm_duration": 0.3}})
    assert alarmed.aborted and alarmed.outcome == "aborted and surfaced"
    assert any(e["kind"] == "false_alarm" for e in alarmed.events)
    calm = fly({"leak": {"false_alarm_rate": 20.0, "false_alarm_duration": 0.3, "debounce": 1.0}})
    assert calm.outcome == "mission finalised" and not calm.aborted


# ---- sensing: navigation ------------------------------------------------------------------
def test_navigation_drifts_submerged_and_a_surface_fix_resets_it():
    s = Simulator(scenario(sensing={"navigation": {"drift": 0.02, "drift_heading": math.pi / 2}}))
    s.vehicle.go_to(1000, 0, depth=10)
    steps(s, 200)
    travelled = s.distance
    err = math.hypot(s.vehicle.x - s.vehicle._x, s.vehicle.y - s.vehicle._y)
    assert err == pytest.approx(0.02 * travelled, rel=0.02)
    assert s.vehicle.y - s.vehicle._y == pytest.approx(err, rel=1e-6)     # drifting east
    assert s.summary()["nav_error_end"] == pytest.approx(err, abs=0.01)
    s.vehicle.surface()
    assert s.run_until(lambda x: x.vehicle.at_surface and x.vehicle.gps_fix, 200)
    s.step()
    assert (s.vehicle.x, s.vehicle.y) == (s.vehicle._x, s.vehicle._y)


def test_waypoint_accuracy_and_margins_hold_under_navigation_error():
    # each waypoint the tree counts as reached (by its estimate, within the 1.5 m tolerance) is
    # reached in truth within the tolerance plus the navigation error at that moment; with 0.1 %
    # drift (a DVL-aided INS) no safety margin is crossed; with 2 % the true miss grows far beyond
    # the tolerance
    reg = Registry()
    reg.load_plugin("plugins/auv.py")

    def fly(drift):
        data = load_scenario("nominal").as_dict()
        data["sensing"] = {"navigation": {"drift": drift}}
        misses = []

        def on_tick(tree, status):
            bb, v = tree.blackboard, tree.vehicle
            n = bb.get("waypoints_visited") or 0
            if n > len(misses):
                wx, wy = bb["waypoints"][bb["waypoint_index"] - 1][:2]
                misses.append((math.hypot(v._x - wx, v._y - wy), math.hypot(v.x - v._x, v.y - v._y)))
        r = run_file(RunOptions(file="trees/auv_mission.xml", sim=True, scenario_data=data,
                                default_plugins=False), registry=reg, on_tick=on_tick)
        return r, misses

    good, misses = fly(0.001)
    assert len(misses) == 12
    assert all(true <= 1.5 + err + 0.05 for true, err in misses)
    assert max(err for _, err in misses) > 1.0     # the drift is real: beyond the tolerance alone
    assert good.summary["time_in_unsafe_state"] == 0.0 and good.summary["collisions"] == 0
    # the verdict says what the true position missed (issue 24): the simulator's closest approach
    # is no farther than the distance when the tree moved on, so it misses at most the waypoints
    # this test saw beyond the tolerance, and at least one here
    s = good.summary
    beyond = sum(true > 1.5 for true, _ in misses)
    assert 0 < s["waypoints_missed"] <= beyond and s["waypoints_believed"] == 12
    assert s["waypoints_reached"] == 12 - s["waypoints_missed"]
    assert good.outcome == f"mission finalised, {s['waypoints_missed']} of 12 waypoints missed"
    assert s["waypoint_miss_max"] <= max(true for true, _ in misses) + 0.01
    assert s["nav_error_max"] == pytest.approx(max(err for _, err in misses), abs=0.01)
    assert [w["nav_error"] for w in s["waypoint_log"]] == pytest.approx([err for _, err in misses], abs=0.01)
    bad, misses = fly(0.02)
    assert max(true for true, _ in misses) > 10.0
    assert bad.summary["waypoint_miss_max"] > 10.0 and bad.exit_code == 5


# ---- defaults keep today's outcomes --------------------------------------------------------
@pytest.mark.parametrize("name", ["nominal", "fault_leak", "fault_obstacle"])
def test_defaults_are_ideal_sensing(name):
    data = load_scenario(name).as_dict()
    a = Simulator(data)
    data2 = copy.deepcopy(data)
    data2["sensing"] = {}
    b = Simulator(data2)
    for sim in (a, b):
        sim.vehicle.go_to(300, 0, depth=10)
        steps(sim, 120)
    assert a.events == b.events and a.sample() == b.sample() and a.rng.random() == b.rng.random()


# ---- the verdict does not hide harm ---------------------------------------------------------
def test_a_mission_finalised_after_a_collision_says_so_and_exits_5():
    from click.testing import CliRunner

    from bt_interp.cli import main
    r = CliRunner().invoke(main, ["trees/fragile_mission.xml", "--sim", "--scenario", "fault_obstacle", "-q",
                                  "--no-default-plugins", "--plugin", "plugins/auv.py"])
    assert r.exit_code == 5                  # finalised, but not achieved (bt_interp.run.verdict)
    assert "outcome: mission finalised with harm  (root SUCCESS)" in r.output
    assert "harm: 1 collision, " in r.output and "faults seen: obstacle, leak" in r.output
    r = CliRunner().invoke(main, ["trees/auv_mission.xml", "--sim", "--scenario", "fault_leak", "--json",
                                  "--no-default-plugins", "--plugin", "plugins/auv.py"])
    s = json.loads(r.output)["summary"]
    assert {k: s[k] for k in ("collisions", "seabed_contacts", "time_in_unsafe_state", "max_depth_excess",
                              "abort_latency", "abort_latency_ticks")} == \
        {"collisions": 0, "seabed_contacts": 0, "time_in_unsafe_state": 0.0, "max_depth_excess": 0.0,
         "abort_latency": 0.1, "abort_latency_ticks": 1}


def test_the_trace_summary_record_carries_the_harm_measures(tmp_path):
    reg = Registry()
    reg.load_plugin("plugins/auv.py")
    trace = tmp_path / "t.jsonl"
    run_file(RunOptions(file="trees/fragile_mission.xml", sim=True, scenario="fault_obstacle", trace=str(trace),
                        default_plugins=False), registry=reg)
    last = json.loads(trace.read_text().splitlines()[-1])
    assert last["type"] == "summary" and last["outcome"] == "mission finalised with harm"
    assert last["summary"]["collisions"] == 1 and last["summary"]["time_in_unsafe_state"] > 0


@pytest.mark.parametrize("kind,sensor,reported", [
    ("prop_stuck", "prop", lambda v: not v.prop_ok),
    ("actuator_stuck", "actuator", lambda v: not v.actuator_ok),
    ("cannot_ascend", "buoyancy", lambda v: not v.can_ascend),
    ("cannot_descend", "buoyancy", lambda v: not v.can_descend),
])
def test_the_other_fault_sensors_delay_the_report_not_the_physics(kind, sensor, reported):
    s = Simulator(scenario(faults=[{"kind": kind, "at": 5}], sensing={sensor: {"delay": 1.5}}))
    s.vehicle.go_to(500, 0, depth=10)
    seen = steps(s, 10, lambda x: (x.time, reported(x.vehicle), kind in x.active_fault_kinds))
    t_true = next(t for t, _, true in seen if true)
    t_seen = next(t for t, rep, _ in seen if rep)
    assert t_seen - t_true == pytest.approx(1.5, abs=0.11)
    if kind == "prop_stuck":   # the propeller stopped at once: the vehicle slows before it knows
        assert s.detections[0]["time"] == pytest.approx(t_seen)
