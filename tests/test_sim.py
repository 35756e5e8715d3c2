"""The simulator: kinematics, world, comms, faults, determinism, clock and backend shape."""

from __future__ import annotations

import copy
import math
import textwrap

import pytest

from bt_interp.backends import Backend, NullBackend, NullVehicle, Vehicle, create_backend, resolve_factory
from bt_interp.backends.base import Message, wrap_angle
from bt_interp.backends.sim import GridBathymetry, Simulator, create, load_scenario
from bt_interp.backends.sim.pilot import ScriptedPilot, fly
from bt_interp.core.errors import LoadError

BASE = {
    "seed": 3,
    "time_limit": 3600,
    "vehicle": {"start": {"x": 0, "y": 0, "depth": 0, "heading": 0}},
    "world": {"ship": {"x": -100, "y": 0, "stand_off": 50}, "bathymetry": {"depth": 50}},
    "mission": {"target_depth": 10, "survey": {"waypoints": [[500, 0], [500, 100]]}, "max_depth": 20},
}


def scenario(**changes) -> dict:
    """BASE with dotted-path overrides: scenario(**{"vehicle.start.depth": 10})."""
    d = copy.deepcopy(BASE)
    for dotted, value in changes.items():
        *parents, last = dotted.split(".")
        node = d
        for p in parents:
            node = node.setdefault(p, {})
        node[last] = value
    return d


def sim_at_depth(depth=10.0, **changes) -> Simulator:
    return Simulator(scenario(**{"vehicle.start.depth": depth, **changes}))


def run(sim: Simulator, seconds: float, each=None) -> list:
    """Step `seconds` one step at a time; collect each(sim) after every step."""
    out = []
    for _ in range(int(round(seconds / sim.dt))):
        sim.step()
        if each is not None:
            out.append(each(sim))
    return out


# ---------------------------------------------------------------------------------
# the interface
# ---------------------------------------------------------------------------------

def test_simulator_and_null_backend_have_the_documented_shape():
    sim = Simulator(scenario())
    assert isinstance(sim.vehicle, Vehicle)
    assert isinstance(NullVehicle(), Vehicle)
    assert isinstance(sim, Backend)
    assert isinstance(NullBackend(), Backend)
    assert sim.world.seabed(0, 0) == pytest.approx(50.0)
    assert set(sim.sample()) >= {"t", "x", "y", "depth", "altitude", "heading", "speed", "battery"}


def test_resolve_factory_builtin_and_errors(tmp_path):
    assert resolve_factory("sim") is create
    backend = create_backend("sim", scenario(), 1)
    assert isinstance(backend, Simulator) and backend.seed == 1
    with pytest.raises(LoadError) as e:
        resolve_factory("no_colon_here")
    assert "MODULE:FACTORY" in str(e.value)
    with pytest.raises(LoadError) as e:
        resolve_factory("bt_interp.backends.sim:craete")
    assert "did you mean 'create'" in e.value.hint
    plugin = tmp_path / "mybackend.py"
    plugin.write_text(textwrap.dedent("""
        from bt_interp.backends.base import NullBackend
        def make(scenario, seed):
            return NullBackend(mission={"seed_seen": seed})
    """))
    b = create_backend(f"{plugin}:make", {}, 7)
    assert b.vehicle.mission == {"seed_seen": 7}
    b.clock.sleep(2.5)
    assert b.time == 2.5


def test_null_vehicle_queues_and_flags():
    v = NullVehicle()
    v.send(Message("go"))
    v.send(Message("waypoints", channel="autonomy", waypoints=((1.0, 2.0),)))
    assert v.has_message("go") and not v.has_message("continue")
    assert v.pop_message("continue") is None
    assert v.pop_message().kind == "go" and v.messages() == ()
    assert v.pop_proposal().waypoints == ((1.0, 2.0),)
    v.set_payload(True)
    v.calibrate_compass()
    assert v.payload_on and v.compass_calibrated and v.at_surface and v.altitude is None


# ---------------------------------------------------------------------------------
# kinematics
# ---------------------------------------------------------------------------------

def test_speed_and_heading_are_rate_limited():
    sim = Simulator(scenario())
    p = sim.params
    sim.vehicle.go_to(-200, -50)           # behind: a long turn while accelerating
    prev = (sim.vehicle.speed, sim.vehicle.heading)
    for s, h in run(sim, 60, lambda s: (s.vehicle.speed, s.vehicle.heading)):
        assert s - prev[0] <= p.accel * sim.dt + 1e-9
        assert abs(wrap_angle(h - prev[1])) <= p.turn_rate * sim.dt + 1e-9
        prev = (s, h)
    assert sim.vehicle.speed > 0.4          # it did accelerate
    assert abs(wrap_angle(sim.vehicle.heading)) > 2.0   # and did turn round


def test_cruise_reaches_commanded_speed_and_waypoint():
    sim = Simulator(scenario())
    v = sim.vehicle
    v.go_to(300, 0, depth=0)
    run(sim, 20)
    assert v.speed == pytest.approx(v.cruise_speed)
    assert sim.run_until(lambda s: s.vehicle.distance_to(300, 0) < 1.5, 400)


def test_vertical_rate_limited_and_scaled_with_speed():
    sim = Simulator(scenario())
    p, v = sim.params, sim.vehicle
    v.go_to(1000, 0, depth=15)
    prev = v.depth
    for d, u in run(sim, 40, lambda s: (s.vehicle.depth, s.vehicle.speed)):
        fin_limit = p.vertical_rate * min(1.0, u / p.full_vertical_speed)
        assert d - prev <= max(0.0, fin_limit - p.buoyancy_rate) * sim.dt + 1e-6
        prev = d
    assert v.depth > 8


def test_no_dive_without_speed():
    sim = Simulator(scenario(faults=[{"kind": "prop_stuck", "at": 0}]))
    sim.vehicle.go_to_depth(10)
    depths = run(sim, 60, lambda s: s.vehicle.depth)
    assert max(depths) == 0.0 and sim.vehicle.speed == 0.0


def test_stopped_vehicle_floats_up_and_rises_faster_after_weight_drop():
    sim = sim_at_depth(10.0)
    p, v = sim.params, sim.vehicle
    v.stop()
    run(sim, 20)
    assert v.depth == pytest.approx(10.0 - p.buoyancy_rate * 20, abs=1e-6)
    v.drop_weight()
    run(sim, 10)
    assert v.depth == pytest.approx(9.0 - (p.buoyancy_rate + p.weight_drop_rate) * 10, abs=1e-6)
    assert v.weight_dropped
    assert [e["kind"] for e in sim.events].count("weight_dropped") == 1
    run(sim, 30)
    assert v.depth == 0.0 and v.at_surface


def test_current_adds_to_position():
    sim = Simulator(scenario(**{"world.current": {"north": 0.1, "east": -0.2}}))
    run(sim, 100)
    assert (sim.vehicle.x, sim.vehicle.y) == (pytest.approx(10.0), pytest.approx(-20.0))


def test_battery_drains_with_hotel_load_and_speed_cubed():
    idle = Simulator(scenario())
    run(idle, 3600)
    p = idle.params
    assert 1.0 - idle.vehicle.battery == pytest.approx(p.hotel_w / p.capacity_wh, rel=1e-6)
    moving = Simulator(scenario())
    moving.vehicle.go_to(1e6, 0, speed=2.0)
    run(moving, 3600)
    used = 1.0 - moving.vehicle.battery
    expected = (p.hotel_w + p.drag_w * 8.0) / p.capacity_wh
    assert used == pytest.approx(expected, rel=0.01)   # minus the few seconds of acceleration


def test_go_to_depth_loiters_and_hold_keeps_depth():
    sim = Simulator(scenario())
    v = sim.vehicle
    v.go_to_depth(10)
    assert sim.run_until(lambda s: abs(s.vehicle.depth - 10) < 0.2, 120)
    v.hold()
    run(sim, 120)
    assert v.depth == pytest.approx(10, abs=0.3)
    assert v.distance_to(0, 0) < 25      # it circled, did not leave


def test_altitude_mode_follows_the_seabed():
    s = scenario(**{"world.bathymetry": {"depth": 30, "slope": {"north": 0.02}},
                    "vehicle.altitude_noise": 0.0})
    sim = Simulator(s)
    sim.vehicle.go_to(600, 0, altitude=5)
    run(sim, 300)
    assert sim.vehicle.altitude == pytest.approx(5.0, abs=0.3)
    assert sim.vehicle.depth > 30          # deeper than at the start: the seabed slopes down


def test_surface_and_gps():
    sim = sim_at_depth(8.0)
    v = sim.vehicle
    assert not v.gps_fix and not v.at_surface
    v.surface()
    assert sim.run_until(lambda s: s.vehicle.at_surface, 120)
    assert v.gps_fix
    assert any(e["kind"] == "surfaced" for e in sim.events)
    run(sim, 10)
    assert v.speed == 0.0 and v.at_surface          # surface() stops once there


def test_calibration_takes_time():
    sim = Simulator(scenario(**{"vehicle.calibration_time": 30}))
    v = sim.vehicle
    v.calibrate_compass()
    assert v.compass_calibrating and not v.compass_calibrated
    run(sim, 29.9)
    assert not v.compass_calibrated
    run(sim, 0.1)
    assert v.compass_calibrated and not v.compass_calibrating


def test_commands_are_logged_once_per_change():
    sim = Simulator(scenario())
    for _ in range(5):
        sim.vehicle.go_to(100, 0, depth=5)
        sim.step()
    sim.vehicle.go_to(100, 0, altitude=4)
    cmds = [e["detail"] for e in sim.events if e["kind"] == "command"]
    assert cmds == ["go_to(100, 0, depth=5)", "go_to(100, 0, altitude=4)"]


def test_a_repeated_go_to_is_logged_again_after_another_command_and_keeps_its_set_points():
    sim = Simulator(scenario())
    v = sim.vehicle
    v.go_to(100, 0, depth=5)
    v.go_to(100.0, 0.0, depth=5.0)       # equal arguments, other types: the same command
    v.hold()
    v.go_to(100, 0, depth=5)             # the same arguments as before the hold: a new command
    sim.step()
    v.go_to(100, 0, depth=5)
    cmds = [e["detail"] for e in sim.events if e["kind"] == "command"]
    assert cmds == ["go_to(100, 0, depth=5)", "hold()", "go_to(100, 0, depth=5)"]
    assert (v.h_mode, v.goal, v.v_mode, v.v_target) == ("goto", (100.0, 0.0), "depth", 5.0)
    with pytest.raises(ValueError, match="give depth or altitude, not both"):
        v.go_to(100, 0, depth=5, altitude=4)


# ---------------------------------------------------------------------------------
# world
# ---------------------------------------------------------------------------------

def test_grid_bilinear_interpolation_and_clamping():
    g = GridBathymetry(0.0, 0.0, 10.0, [[10.0, 20.0], [30.0, 40.0]])   # values[i=north][j=east]
    assert g(0, 0) == 10 and g(0, 10) == 20 and g(10, 0) == 30 and g(10, 10) == 40
    assert g(5, 5) == pytest.approx(25.0)
    assert g(2.5, 0) == pytest.approx(15.0)
    assert g(0, 7.5) == pytest.approx(17.5)
    assert g(-50, -50) == 10 and g(99, 99) == 40          # clamped at the edges


def test_grid_file_orientation(tmp_path):
    f = tmp_path / "g.asc"
    f.write_text("ncols 3\nnrows 2\nxllcenter 100\nyllcenter 0\ncellsize 10\n"
                 "1 2 3\n4 5 6\n")            # first row is the northern one
    g = GridBathymetry.load(f)
    assert g(0, 100) == 4 and g(0, 120) == 6 and g(10, 100) == 1 and g(10, 120) == 3
    assert g(5, 110) == pytest.approx(3.5)
    assert GridBathymetry.load(f, positive="up")(0, 100) == -4


def test_shipped_grid_scenario_uses_the_file():
    sim = Simulator("replan")
    g = GridBathymetry.load(sim.scenario.data["world"]["bathymetry"]["grid"])
    assert sim.world.seabed(450, 50) == pytest.approx(g(450, 50))
    assert sim.world.seabed(450, 50) < sim.world.seabed(0, 0) + 10   # the bank


def test_obstacle_ahead_and_distance():
    s = scenario(**{"world.obstacles": [{"x": 50, "y": 1, "radius": 5}], "vehicle.look_ahead": 60})
    sim = Simulator(s)
    v = sim.vehicle
    assert v.obstacle_ahead
    assert v.obstacle_distance == pytest.approx(50 - math.sqrt(7 ** 2 - 1), abs=1e-6)   # radius + sonar width
    s2 = scenario(**{"world.obstacles": [{"x": 50, "y": 20, "radius": 5}], "vehicle.look_ahead": 60})
    assert not Simulator(s2).vehicle.obstacle_ahead
    s3 = scenario(**{"world.obstacles": [{"x": -50, "y": 0, "radius": 5}], "vehicle.look_ahead": 60})
    assert not Simulator(s3).vehicle.obstacle_ahead   # behind


def test_anomaly_detection_proposes_a_survey():
    s = scenario(**{"world.anomaly": {"x": 100, "y": 0, "radius": 20, "noise": 0.0}})
    sim = Simulator(s)
    v = sim.vehicle
    v.set_payload(True)
    v.go_to(300, 0, depth=5)
    assert sim.run_until(lambda s: bool(s.vehicle.proposals()), 200)
    prop = v.pop_proposal()
    assert prop.channel == "autonomy" and prop.kind == "waypoints" and len(prop.waypoints) >= 4
    assert v.distance_to(100, 0) < 20 * math.sqrt(math.log(2)) + 1      # reading crossed 0.5
    run(sim, 100)
    assert v.proposals() == ()                                          # proposes once


def test_no_detection_with_payload_off():
    s = scenario(**{"world.anomaly": {"x": 100, "y": 0, "radius": 20}})
    sim = Simulator(s)
    sim.vehicle.go_to(300, 0, depth=5)
    run(sim, 250)
    assert sim.vehicle.proposals() == ()


# ---------------------------------------------------------------------------------
# comms
# ---------------------------------------------------------------------------------

def _msgs(sim, kind):
    return [e for e in sim.events if e["kind"] == kind]


def test_no_acoustic_at_the_surface():
    sim = Simulator(scenario(messages=[{"kind": "continue", "at": 5}]))
    run(sim, 30)
    lost = _msgs(sim, "message_lost")
    assert len(lost) == 1 and lost[0]["data"]["reason"] == "no acoustic link at the surface"
    assert sim.vehicle.messages() == ()


def test_no_wifi_submerged():
    sim = sim_at_depth(10.0, messages=[{"kind": "go", "at": 5}])
    sim.vehicle.hold()
    run(sim, 30)
    assert _msgs(sim, "message_lost")[0]["data"]["reason"] == "no Wi-Fi while submerged"
    assert not sim.vehicle.has_message("go")


def test_wifi_at_surface_and_acoustic_submerged_with_latency():
    sim = Simulator(scenario(messages=[{"kind": "go", "at": 1}],
                             comms={"wifi": {"latency": 0.5}}))
    run(sim, 5)
    m = sim.vehicle.pop_message("go")
    assert m.channel == "wifi" and m.time_received - m.time_sent == pytest.approx(0.5, abs=0.11)
    sim = sim_at_depth(10.0, messages=[{"kind": "continue", "at": 1}],
                       comms={"acoustic": {"latency": 2.0, "jitter": 1.0}})
    sim.vehicle.hold()
    run(sim, 10)
    m = sim.vehicle.pop_message("continue")
    travel = math.hypot(100, 10) / 1500
    assert 2.0 + travel - 0.1 <= m.time_received - m.time_sent <= 3.0 + travel + 0.1


def test_acoustic_out_of_range():
    sim = sim_at_depth(10.0, messages=[{"kind": "surface", "at": 1}], comms={"acoustic": {"range": 50}})
    run(sim, 10)
    assert _msgs(sim, "message_lost")[0]["data"]["reason"] == "out of acoustic range"


def test_state_triggered_message_with_delay_and_retry():
    msgs = [{"kind": "continue", "when": {"depth_gt": 5}, "delay": 3, "retry": 20}]
    sim = Simulator(scenario(messages=msgs, comms={"acoustic": {"loss": 0.6}}, seed=11))
    sim.vehicle.go_to_depth(10)
    assert sim.run_until(lambda s: s.vehicle.has_message("continue"), 600)
    sent = _msgs(sim, "message_sent")
    first_deep = next(e for e in sim.events if e["kind"] == "submerged")
    assert sent[0]["time"] > first_deep["time"] + 3
    assert len(sent) == len(_msgs(sim, "message_lost")) + 1
    if len(sent) > 1:
        assert sent[1]["time"] - sent[0]["time"] == pytest.approx(20, abs=0.11)
    run(sim, 100)
    assert len(_msgs(sim, "message_sent")) == len(sent)      # no resend after delivery


def test_a_message_that_is_never_delivered_is_sent_max_sends_times():
    msgs = [{"kind": "continue", "at": 1, "retry": 5, "max_sends": 3},
            {"kind": "waypoints", "at": 2, "waypoints": [[1, 1]]}]
    sim = sim_at_depth(10.0, messages=msgs, comms={"acoustic": {"loss": 1.0}})
    sim.vehicle.hold()
    run(sim, 60)
    sent = [(e["data"]["message"], e["data"]["send"], e["time"]) for e in _msgs(sim, "message_sent")]
    assert sent == [("continue #1", 1, 1.0), ("waypoints #2", 1, 2.0), ("continue #1", 2, 6.0),
                    ("continue #1", 3, 11.0)]
    assert len(_msgs(sim, "message_lost")) == 4 and not sim.vehicle.messages()


def _loss_pattern(seed: int) -> list[bool]:
    msgs = [{"kind": "waypoints", "at": 1 + 5 * i, "waypoints": [[i, i]]} for i in range(30)]
    sim = sim_at_depth(10.0, messages=msgs, comms={"acoustic": {"loss": 0.5}}, seed=seed)
    sim.vehicle.hold()
    run(sim, 160)
    lost = {e["data"]["message"] for e in _msgs(sim, "message_lost")}
    return [f"waypoints #{i + 1}" in lost for i in range(30)]


def test_loss_is_deterministic_for_a_seed():
    a, b = _loss_pattern(5), _loss_pattern(5)
    assert a == b
    assert 3 < sum(a) < 27
    assert any(_loss_pattern(s) != a for s in (6, 7, 8))


def test_waypoint_message_carries_waypoints():
    survey = {"lawnmower": {"origin": [0, 0], "length": 100, "width": 20, "spacing": 10}}
    sim = sim_at_depth(10.0, messages=[{"kind": "waypoints", "at": 1, "survey": survey}])
    sim.vehicle.hold()
    run(sim, 10)
    m = sim.vehicle.pop_message("waypoints")
    assert m.waypoints == ((0, 0), (100, 0), (100, 10), (0, 10), (0, 20), (100, 20))


# ---------------------------------------------------------------------------------
# faults
# ---------------------------------------------------------------------------------

def _fault_sim(fault: dict, depth=10.0, **changes) -> Simulator:
    sim = sim_at_depth(depth, faults=[fault], **changes)
    sim.vehicle.go_to(1000, 0, depth=depth)
    return sim


def _kinds(sim):
    return [(e["kind"], e["data"].get("fault")) for e in sim.events if e["kind"].startswith("fault_")]


def test_leak_injected_at_time_and_stops_at_lower_pressure():
    sim = _fault_sim({"kind": "leak", "at": 20, "clears_when": {"depth_lt": 5}})
    run(sim, 19.9)
    assert not sim.vehicle.leak
    run(sim, 0.2)
    assert sim.vehicle.leak
    sim.vehicle.drop_weight()
    sim.vehicle.surface()
    assert sim.run_until(lambda s: not s.vehicle.leak, 120)
    assert sim.vehicle.depth < 5
    assert _kinds(sim) == [("fault_injected", "leak"), ("fault_cleared", "leak")]


def test_prop_stuck_stops_the_vehicle():
    sim = _fault_sim({"kind": "prop_stuck", "at": 30})
    run(sim, 30)
    assert sim.vehicle.speed > 1.0
    run(sim, 10)
    assert not sim.vehicle.prop_ok and sim.vehicle.speed == 0.0
    d = sim.vehicle.depth
    run(sim, 10)
    assert sim.vehicle.depth < d            # no way: buoyancy takes it up


def test_actuator_stuck_turns_at_the_stuck_rate():
    sim = _fault_sim({"kind": "actuator_stuck", "at": 20, "turn_rate": 0.02, "clears_after": 50})
    run(sim, 21)
    assert not sim.vehicle.actuator_ok
    h0 = sim.vehicle.heading
    run(sim, 10)
    assert wrap_angle(sim.vehicle.heading - h0) == pytest.approx(0.2, abs=1e-6)
    run(sim, 40)
    assert sim.vehicle.actuator_ok


def test_cannot_ascend_sinks_until_the_weight_drops():
    sim = _fault_sim({"kind": "cannot_ascend", "at": 5, "sink_rate": 0.1})
    run(sim, 6)
    assert not sim.vehicle.can_ascend
    sim.vehicle.surface()
    d = sim.vehicle.depth
    run(sim, 20)
    assert sim.vehicle.depth > d
    sim.vehicle.drop_weight()
    assert sim.run_until(lambda s: s.vehicle.at_surface, 200)


def test_cannot_descend_rises():
    sim = _fault_sim({"kind": "cannot_descend", "at": 5}, depth=8.0)
    run(sim, 6)
    sim.vehicle.go_to(1000, 0, depth=15)
    d = sim.vehicle.depth
    run(sim, 20)
    assert not sim.vehicle.can_descend and sim.vehicle.depth < d


def test_over_depth_pushes_below_max_depth_then_clears():
    sim = _fault_sim({"kind": "over_depth", "when": {"time_gt": 20}, "clears_after": 60})
    assert sim.run_until(lambda s: s.vehicle.depth > 20, 120)
    assert sim.active_fault_kinds == {"over_depth"}
    assert sim.run_until(lambda s: not s.active_fault_kinds, 120)
    assert sim.run_until(lambda s: abs(s.vehicle.depth - 10) < 0.5, 200)   # back under control


def test_under_altitude_shoal_appears_and_goes():
    sim = _fault_sim({"kind": "under_altitude", "at": 10, "altitude": 0.5, "radius": 30, "clears_at": 15},
                     **{"vehicle.altitude_noise": 0.0})
    run(sim, 10.1)
    assert sim.vehicle.altitude == pytest.approx(0.5, abs=0.2)
    run(sim, 5)
    assert sim.vehicle.altitude == pytest.approx(40, abs=0.5)


def test_obstacle_appears_on_the_path():
    sim = _fault_sim({"kind": "obstacle", "at": 10, "distance": 15, "radius": 5, "clears_after": 5})
    run(sim, 9.9)
    assert not sim.vehicle.obstacle_ahead
    run(sim, 0.2)
    assert sim.vehicle.obstacle_ahead
    assert 10 < sim.vehicle.obstacle_distance <= 15
    run(sim, 5)
    assert not sim.vehicle.obstacle_ahead and sim.world.obstacles == []


def test_low_battery_level_and_drain():
    sim = _fault_sim({"kind": "low_battery", "at": 1, "level": 0.1})
    run(sim, 2)
    assert sim.vehicle.battery <= 0.1
    sim = _fault_sim({"kind": "low_battery", "at": 0, "drain": 0.01, "clears_after": 50})
    run(sim, 100)
    assert sim.vehicle.battery == pytest.approx(0.5, abs=0.01)
    assert sim.vehicle.speed > 0
    run(sim, 10)
    assert sim.vehicle.battery > 0.48    # the extra drain stopped


def test_battery_empty_stops_propulsion():
    sim = _fault_sim({"kind": "low_battery", "at": 0, "drain": 0.1})
    run(sim, 20)
    assert sim.vehicle.battery == 0.0 and sim.vehicle.speed == 0.0
    assert [e["kind"] for e in sim.events].count("battery_empty") == 1


@pytest.mark.parametrize("sensor,check", [
    ("altitude", lambda v: v.altitude is None),
    ("gps", lambda v: not v.gps_fix),
    ("sonar", lambda v: v.obstacle_ahead is None and v.obstacle_distance is None),   # blind: not "clear"
])
def test_sensor_dropout(sensor, check):
    s = {"world.obstacles": [{"x": 15, "y": 0, "radius": 3}]}
    sim = Simulator(scenario(faults=[{"kind": "sensor_dropout", "at": 5, "sensor": sensor, "clears_at": 10}], **s))
    v = sim.vehicle
    assert not check(v)
    run(sim, 5.1)
    assert check(v)
    run(sim, 5)
    assert not check(v)


def test_comms_loss_blocks_acoustic_messages():
    sim = sim_at_depth(10.0, faults=[{"kind": "comms_loss", "at": 0, "clears_at": 20}],
                       messages=[{"kind": "continue", "at": 5, "retry": 10}])
    sim.vehicle.hold()
    run(sim, 40)
    lost = _msgs(sim, "message_lost")
    assert [e["data"]["reason"] for e in lost] == ["acoustic link down (fault)"] * 2
    assert sim.vehicle.has_message("continue")


def test_fault_triggered_by_waypoint_reached():
    sim = Simulator("leak")
    pilot = ScriptedPilot(sim.vehicle)
    while not sim.vehicle.leak and sim.time < 1000:
        pilot.tick()
        sim.clock.sleep(0.1)
    injected = next(e for e in sim.events if e["kind"] == "fault_injected")
    reached2 = [e for e in sim.events if e["kind"] == "waypoint_reached" and e["data"]["index"] == 2][0]
    assert injected["time"] == pytest.approx(reached2["time"] + 30, abs=0.11)    # delay: 30


# ---------------------------------------------------------------------------------
# determinism and the clock
# ---------------------------------------------------------------------------------

def _trace(seed: int):
    sim = Simulator("nominal", seed=seed)
    pilot = ScriptedPilot(sim.vehicle)
    samples = []
    for i in range(6000):
        pilot.tick()
        sim.clock.sleep(0.1)
        if i % 100 == 0:
            samples.append(sim.sample())
    return samples, sim.events


def test_same_seed_same_run_different_seed_different_noise():
    a, ea = _trace(1)
    b, eb = _trace(1)
    assert a == b and ea == eb
    c, _ = _trace(2)
    assert [s["altitude"] for s in a] != [s["altitude"] for s in c]
    assert [s["x"] for s in a[:5]] == [s["x"] for s in c[:5]]     # noise, not a different world


def test_clock_steps_the_world_and_carries_fractions():
    sim = Simulator(scenario())
    assert sim.clock.now() == 0.0
    sim.clock.sleep(0.1)
    assert sim.steps == 1 and sim.clock.now() == pytest.approx(0.1)
    sim.clock.sleep(0.05)
    assert sim.steps == 1
    sim.clock.sleep(0.05)
    assert sim.steps == 2
    for _ in range(30):
        sim.clock.sleep(1 / 3)
    assert sim.steps == 102 and sim.time == pytest.approx(10.2)


def test_listener_sees_every_event():
    sim = Simulator(scenario(faults=[{"kind": "leak", "at": 1}]))
    seen = []
    sim.add_listener(seen.append)
    run(sim, 2)
    assert seen == sim.events and seen[0]["kind"] == "fault_injected"


# ---------------------------------------------------------------------------------
# whole missions with the scripted pilot
# ---------------------------------------------------------------------------------

def test_nominal_mission_takes_half_an_hour_or_so():
    sim = Simulator("nominal")
    pilot = fly(sim)
    assert pilot.phase == "finalised" and pilot.log[-1] == "finalised"
    assert 30 * 60 <= sim.time <= 60 * 60
    kinds = [e["kind"] for e in sim.events]
    order = ["message_delivered", "calibration_started", "compass_calibrated", "payload_on",
             "submerged", "waypoint_reached", "surfaced", "payload_off"]
    idx = [kinds.index(k) for k in order]
    assert idx == sorted(idx)
    assert sim.vehicle.at_surface and not sim.vehicle.payload_on


@pytest.mark.parametrize("name", ["leak", "fault_prop_stuck", "fault_actuator_stuck", "fault_cannot_ascend",
                                  "fault_cannot_descend", "fault_over_depth", "fault_under_altitude",
                                  "fault_low_battery", "fault_leak"])
def test_abort_scenarios_end_at_the_surface(name):
    sim = Simulator(name)
    pilot = fly(sim)
    assert pilot.phase == "aborted_at_surface" and sim.vehicle.weight_dropped
    assert sim.vehicle.at_surface
    assert sim.faults_seen and sim.faults_seen[0] == load_scenario(name).data["faults"][0]["kind"]
