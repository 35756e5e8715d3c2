"""Unit tests of the AUV plugins (plugins/auv.py): registration, ports, and single leaves or
small trees ticked against the simulator or the do-nothing vehicle."""

from __future__ import annotations

import glob
import math
import sys

import pytest

from bt_interp import ManualClock, Registry, Status, loads
from bt_interp.backends.base import Message, NullVehicle
from bt_interp.backends.sim import Simulator, load_scenario
from bt_interp.formats import load_file

PLUGIN = "plugins/auv.py"
MISSION = {"waypoints": [(100.0, 0.0), (200.0, 0.0)], "waypoint_tolerance": 1.5, "depth_tolerance": 0.5,
           "max_depth": 20.0, "min_altitude": 2.0, "min_battery": 0.15, "ship": (0.0, 0.0),
           "stand_off": 50.0, "target_depth": 10.0}


@pytest.fixture
def reg() -> Registry:
    r = Registry()
    r.load_plugin(PLUGIN)
    return r


def tree(reg, body: str, vehicle=None, clock=None, **bb):
    xml = f'<root BTCPP_format="4"><BehaviorTree ID="T">{body}</BehaviorTree></root>'
    return loads(xml, registry=reg, backend=vehicle if vehicle is not None else NullVehicle(),
                 clock=clock or ManualClock(), blackboard={**MISSION, **bb}, strict=True)


def sim(**changes):
    data = load_scenario("nominal").as_dict()
    data["messages"], data["faults"] = [], []
    for path, value in changes.items():
        d = data
        *head, last = path.split(".")
        for k in head:
            d = d.setdefault(k, {})
        d[last] = value
    return Simulator(data)


# ---- registration ------------------------------------------------------------------------
def test_register_is_explicit_and_covers_the_paper_leaves(reg):
    import plugins.auv as auv
    assert "NoLeaks" not in Registry()  # importing the module registered nothing
    paper = ["MissionNotAborted", "AbleToDescend", "ActuatorOperational", "PropOperational", "NoLeaks",
             "DepthOkay", "SetMissionAbort", "DropWeight", "GoToSurface", "PathObstacleFree", "AvoidObstacles",
             "ContinueCommandReceived", "AwayFromShip", "KeepDistance", "GoCommandReceived", "WaitForGo",
             "CompassCalibrated", "CalibrateCompass", "PayloadOn", "TurnOnPayload", "AtTargetDepth",
             "AdjustDepth", "WaitForContinue", "MissionSynchronised", "NoGoToSurfaceCommand",
             "NoCommandedWaypoints", "UpdateCommandedWaypoints", "NoAutonomyWaypoints", "UpdateAutonomyWaypoints",
             "MissionComplete", "AtTargetWaypoint", "GoToTargetWaypoint", "UpdateTargetWaypoint",
             "MissionFinalised", "AtSurface", "PayloadOff", "ShutdownPayload"]
    for node_id in paper + list(auv.GENERAL_NODES):
        assert node_id in reg, node_id
    assert reg["NoLeaks"].kind == "Condition" and reg["GoToTargetWaypoint"].is_generator


def test_loading_by_module_and_by_path_is_harmless(reg):
    sys.path.insert(0, ".")
    try:
        added = reg.load_plugin("plugins.auv")  # the entry point's module, after the path
    finally:
        sys.path.remove(".")
    assert added == []


def test_mission_parameters_are_ports_pointing_at_the_blackboard(reg):
    assert reg["DepthOkay"].ports["max_depth"].default == "{max_depth}"
    assert reg["AltitudeOkay"].ports["min_altitude"].default == "{min_altitude}"
    assert reg["AwayFromShip"].ports["stand_off"].default == "{stand_off}"
    assert reg["GoToTargetWaypoint"].ports["tolerance"].default == "{waypoint_tolerance}"
    assert reg["DepthOkay"].ports["max_depth"].type is float


@pytest.mark.parametrize("path", sorted(glob.glob("trees/**/*.xml", recursive=True)))
def test_tree_files_declare_the_plugins_ports_in_their_tree_nodes_model(reg, path):
    doc = load_file(path, resolve_includes=False)
    used = {s.id for t in doc.trees.values() if t.root for s in t.root.walk()}
    for node_id in used:
        nt = reg.get(node_id)
        if nt is None or nt.builtin:
            continue
        model = doc.models.get(node_id)
        assert model is not None, f"{path}: {node_id} is not in <TreeNodesModel>"
        assert model.kind == nt.kind
        declared = {p.name: p.default for p in model.ports}
        assert declared == {n: p.default_string for n, p in nt.ports.items()}, node_id


# ---- safety --------------------------------------------------------------------------------
def test_depth_altitude_battery_limits_read_the_blackboard(reg):
    s = sim(**{"vehicle.start.depth": 12.0})
    t = tree(reg, "<Sequence><DepthOkay/><AltitudeOkay/><BatteryOkay/></Sequence>", s.vehicle, max_depth=11.0)
    assert t.tick() is Status.FAILURE
    t = tree(reg, "<Sequence><DepthOkay/><AltitudeOkay/><BatteryOkay/></Sequence>", s.vehicle, max_depth=13.0)
    assert t.tick() is Status.SUCCESS
    t = tree(reg, '<AltitudeOkay min_altitude="40"/>', s.vehicle)
    assert t.tick() is Status.FAILURE  # ~28 m of water under it
    t = tree(reg, "<BatteryOkay/>", s.vehicle, min_battery=0.99)
    assert t.tick() is Status.FAILURE


def test_a_missing_altitude_is_unsafe_after_the_grace_period(reg):
    # issue 15: no reading used to count as okay, so a blind vehicle flew into a rising seabed
    s = sim(**{"vehicle.start.depth": 12.0, "faults": [{"kind": "sensor_dropout", "at": 0, "sensor": "altitude"}]})
    s.step(0.2)
    assert s.vehicle.altitude is None
    # (required: this dive has never had the lock, which `auto`, the default, takes for deep water)
    t = tree(reg, '<ReactiveSequence><AltitudeOkay min_altitude="2"/><BottomLockOkay/></ReactiveSequence>',
             s.vehicle, s.clock, bottom_lock_grace=30.0, bottom_lock_required=True)
    assert t.tick() is Status.FAILURE          # BottomLockOkay: the lock is lost...
    assert t.blackboard["bottom_lock_lost_at"] == pytest.approx(0.2)
    only = tree(reg, '<AltitudeOkay min_altitude="2"/>', s.vehicle, s.clock, bottom_lock_grace=30.0,
                bottom_lock_required=True)
    only.blackboard["@bottom_lock_lost_at"] = 0.2
    s.step(30.0)
    assert only.tick() is Status.SUCCESS       # ...AltitudeOkay holds through the grace period...
    s.step(0.2)
    assert only.tick() is Status.FAILURE       # ...and fails after it


class NoReadings(NullVehicle):
    """A vehicle whose sensors give nothing (the `Vehicle` convention: a missing reading is None)."""
    at_surface = property(lambda self: False)
    depth = property(lambda self: None)
    battery = property(lambda self: None)
    leak = property(lambda self: None)
    prop_ok = property(lambda self: None)
    actuator_ok = property(lambda self: None)
    can_ascend = property(lambda self: None)
    can_descend = property(lambda self: None)
    obstacle_ahead = property(lambda self: None)


@pytest.mark.parametrize("check", ["NoLeaks", "DepthOkay", "BatteryOkay", "PropOperational", "ActuatorOperational",
                                   "AbleToAscend", "AbleToDescend", "PathObstacleFree"])
def test_a_missing_reading_fails_the_check_that_needs_it(reg, check):
    assert tree(reg, f"<{check}/>", NoReadings()).tick() is Status.FAILURE
    assert tree(reg, f"<{check}/>", NullVehicle()).tick() is Status.SUCCESS


def test_the_lock_returning_resets_the_grace_and_the_surface_is_safe(reg):
    s = sim(**{"vehicle.start.depth": 12.0,
               "faults": [{"kind": "sensor_dropout", "at": 0, "sensor": "altitude", "clears_at": 10}]})
    t = tree(reg, "<BottomLockOkay/>", s.vehicle, s.clock, bottom_lock_required=True)
    s.step(0.2)
    assert t.tick() is Status.FAILURE and t.blackboard["bottom_lock_lost_at"] is not None
    s.step(10.0)
    assert s.vehicle.altitude is not None
    assert t.tick() is Status.SUCCESS and t.blackboard["bottom_lock_lost_at"] is None
    # at the surface there is nothing to hit: no lock needed, AltitudeOkay true
    up = sim(**{"faults": [{"kind": "sensor_dropout", "at": 0, "sensor": "altitude"}]})
    up.step(0.2)
    assert up.vehicle.at_surface and up.vehicle.altitude is None
    assert tree(reg, "<Sequence><BottomLockOkay/><AltitudeOkay/></Sequence>", up.vehicle, up.clock).tick() \
        is Status.SUCCESS


def test_bottom_lock_auto_requires_a_lock_the_dive_has_had(reg):
    # issue 24: at constant depth, never having had the lock is deep water, not a failure
    s = sim(**{"vehicle.start.depth": 12.0,
               "faults": [{"kind": "sensor_dropout", "at": 5, "sensor": "altitude"}]})
    t = tree(reg, "<BottomLockOkay/>", s.vehicle, s.clock, bottom_lock_required="auto")
    assert t.tick() is Status.SUCCESS and t.blackboard["bottom_lock_seen"] is True
    s.step(5.2)
    assert s.vehicle.altitude is None and t.tick() is Status.FAILURE      # lost a lock it had
    never = sim(**{"vehicle.start.depth": 12.0, "faults": [{"kind": "sensor_dropout", "at": 0, "sensor": "altitude"}]})
    never.step(0.2)
    assert tree(reg, "<BottomLockOkay/>", never.vehicle, never.clock).tick() is Status.SUCCESS   # default: auto
    alt = tree(reg, "<BottomLockOkay/>", never.vehicle, never.clock, target_altitude=8.0)
    assert alt.tick() is Status.FAILURE        # terrain following needs the reading from the start


def test_bottom_lock_not_required_keeps_the_blind_hold(reg):
    s = sim(**{"vehicle.start.depth": 12.0, "faults": [{"kind": "sensor_dropout", "at": 0, "sensor": "altitude"}]})
    s.step(0.2)
    t = tree(reg, "<Sequence><BottomLockOkay/><AltitudeOkay/></Sequence>", s.vehicle, s.clock,
             bottom_lock_required=False)
    assert t.tick() is Status.SUCCESS
    s.step(1000.0)
    assert t.tick() is Status.SUCCESS


def test_climb_to_safe_depth_stops_the_track_and_climbs_then_releases(reg):
    s = sim(**{"vehicle.start.depth": 14.0, "vehicle.start.speed": 1.5,
               "faults": [{"kind": "sensor_dropout", "at": 0, "sensor": "altitude"}]})
    s.vehicle.go_to(1000.0, 0.0, depth=14.0)
    t = tree(reg, '<ReactiveFallback><BottomLockOkay/><ClimbToSafeDepth/></ReactiveFallback>', s.vehicle,
             s.clock, safe_depth=5.0, bottom_lock_required=True)
    for _ in range(600):
        s.step(0.1)
        assert t.tick() is Status.RUNNING
    assert s.vehicle.depth == pytest.approx(5.0, abs=0.5)
    assert s.vehicle.h_mode == "loiter" and t.blackboard["motion_owner"].endswith("ClimbToSafeDepth")
    t.halt()
    assert t.blackboard["motion_owner"] is None and s.vehicle.v_target == pytest.approx(s.vehicle.depth)
    # a vehicle already shallower than the safe depth holds its depth
    shallow = sim(**{"vehicle.start.depth": 3.0, "faults": [{"kind": "sensor_dropout", "at": 0,
                                                               "sensor": "altitude"}]})
    t = tree(reg, '<ClimbToSafeDepth/>', shallow.vehicle, shallow.clock, safe_depth=5.0)
    assert t.tick() is Status.RUNNING and shallow.vehicle.v_target == pytest.approx(3.0)


def test_wait_for_go_climbs_to_the_surface_to_receive_it(reg):
    s = sim(**{"vehicle.start.depth": 12.0})
    t = tree(reg, "<WaitForGo/>", s.vehicle, s.clock)
    assert t.tick() is Status.RUNNING and s.vehicle.v_mode == "surface"
    assert s.run_until(lambda x: x.vehicle.at_surface, 300)
    assert t.tick() is Status.RUNNING and s.vehicle._last_command == ("hold", (), ())  # waits at the surface
    s.vehicle._messages.append(Message(kind="go", channel="wifi"))
    assert t.tick() is Status.SUCCESS and t.blackboard["go_received"] is True


ABORT = """<ReactiveFallback>
  <ReactiveSequence><MissionNotAborted/><NoLeaks/></ReactiveSequence>
  <Sequence><SetMissionAbort/><DropWeight/><GoToSurface/><WaitForRecovery/></Sequence>
</ReactiveFallback>"""


def test_the_abort_latches_and_the_vehicle_stays_up_after_the_fault_clears(reg):
    s = sim(**{"vehicle.start.depth": 10.0,
               "faults": [{"kind": "leak", "at": 1, "clears_when": {"depth_lt": 5}}]})
    t = tree(reg, ABORT, s.vehicle, s.clock)
    assert t.tick() is Status.SUCCESS and "mission_aborted" not in t.blackboard
    s.step(1.5)
    assert t.tick() is Status.RUNNING
    assert t.blackboard["mission_aborted"] is True and s.vehicle.weight_dropped
    assert t.blackboard["abort_time"] == pytest.approx(1.5)
    for _ in range(2000):
        s.step(0.1)
        t.tick()
    assert not s.vehicle.leak and s.vehicle.at_surface
    assert t.tick() is Status.RUNNING and t.blackboard["mission_aborted"] is True
    assert t.find("WaitForRecovery").status is Status.RUNNING


def test_a_halted_motion_action_holds_only_if_it_still_owns_the_motion(reg):
    s = sim(**{"vehicle.start.depth": 10.0})
    t = tree(reg, "<GoToSurface/>", s.vehicle, s.clock)
    assert t.tick() is Status.RUNNING and s.vehicle.v_mode == "surface"
    t.halt()  # nobody took over: hold
    assert s.vehicle._last_command[0] == "hold"
    # a new action commanded first (as a reactive parent does): the halted one leaves it alone
    t2 = tree(reg, "<ReactiveFallback><AtSurface/><GoToSurface/></ReactiveFallback>", s.vehicle, s.clock)
    assert t2.tick() is Status.RUNNING
    t2.blackboard["motion_owner"] = "someone/else"
    s.vehicle.go_to_depth(12.0)
    t2.halt()
    assert s.vehicle._last_command[0] == "go_to_depth"


def test_avoid_obstacles_side_steps_towards_the_target_and_clears_the_detour(reg):
    s = sim(**{"vehicle.start.depth": 10.0, "vehicle.start.speed": 1.5,
               "world.obstacles": [{"x": 25, "y": 5, "radius": 3}]})
    v = s.vehicle
    assert v.obstacle_ahead
    t = tree(reg, '<ReactiveFallback><PathObstacleFree/><AvoidObstacles clearance="15"/></ReactiveFallback>',
             v, s.clock, waypoints=[(200.0, -50.0)])
    assert t.tick() is Status.RUNNING
    dx, dy = t.blackboard["detour"]
    assert dx == pytest.approx(v.x) and dy == pytest.approx(v.y - 15.0)  # left of north: target is west
    for _ in range(600):
        s.step(0.1)
        if t.tick() is Status.SUCCESS:
            break
    assert t.blackboard["detour"] is None and "collision" not in [e["kind"] for e in s.events]


# ---- preparation, synchronisation, execution -------------------------------------------------
def test_wait_for_go_takes_the_message_and_latches(reg):
    v = NullVehicle()
    t = tree(reg, "<ReactiveFallback><GoCommandReceived/><WaitForGo/></ReactiveFallback>", v)
    assert t.tick() is Status.RUNNING
    v.send(Message("go", channel="wifi"))
    assert t.tick() is Status.SUCCESS
    assert t.blackboard["go_received"] is True and not v.has_message("go")
    assert t.tick() is Status.SUCCESS  # GoCommandReceived now


def test_at_target_depth_uses_the_altitude_when_the_mission_has_one(reg):
    s = sim(**{"vehicle.start.depth": 10.0})
    seabed = s.world.seabed(s.vehicle.x, s.vehicle.y)
    assert tree(reg, "<AtTargetDepth/>", s.vehicle).tick() is Status.SUCCESS
    t = tree(reg, "<AtTargetDepth/>", s.vehicle, target_altitude=seabed - 10.0 + 3.0)
    assert t.tick() is Status.FAILURE
    t = tree(reg, '<AtTargetDepth tolerance="0.3"/>', s.vehicle, target_altitude=seabed - 10.0)
    assert t.tick() is Status.SUCCESS


def test_missing_vertical_target_is_an_error_with_a_message(reg):
    xml = '<root BTCPP_format="4"><BehaviorTree ID="T"><AtTargetDepth/></BehaviorTree></root>'
    mission = {k: v for k, v in MISSION.items() if k != "target_depth"}
    t = loads(xml, registry=reg, backend=NullVehicle(), clock=ManualClock(), blackboard=mission)
    assert t.tick() is Status.FAILURE
    (rec,) = t.plugin_errors.values()
    assert "target_depth" in rec.error.message and "target_altitude" in rec.error.message


def test_synchronisation_applies_operator_then_autonomy_waypoints(reg):
    v = NullVehicle()
    body = """<ReactiveFallback><MissionSynchronised/><ReactiveSequence>
      <ReactiveFallback><NoCommandedWaypoints/><UpdateCommandedWaypoints/></ReactiveFallback>
      <ReactiveFallback><NoAutonomyWaypoints/><UpdateAutonomyWaypoints/></ReactiveFallback>
    </ReactiveSequence></ReactiveFallback>"""
    t = tree(reg, body, v, waypoint_index=1)
    assert t.tick() is Status.SUCCESS and "waypoint_updates" not in t.blackboard
    v.send(Message("waypoints", waypoints=((1.0, 2.0), (3.0, 4.0))))
    v.send(Message("waypoints", channel="autonomy", waypoints=((5.0, 6.0),)))
    assert t.tick() is Status.SUCCESS
    assert t.blackboard["waypoints"] == [(5.0, 6.0)] and t.blackboard["waypoint_index"] == 0
    assert t.blackboard["waypoint_updates"] == 2 and not v.messages() and not v.proposals()


def test_execution_visits_the_waypoints_in_order_and_completes(reg):
    s = sim(**{"vehicle.start.depth": 10.0, "vehicle.start.speed": 1.5})
    wps = [(60.0, 0.0), (60.0, 40.0)]
    body = """<ReactiveFallback><MissionComplete/><ReactiveSequence>
      <ReactiveFallback><AtTargetWaypoint/><GoToTargetWaypoint/></ReactiveFallback>
      <UpdateTargetWaypoint/></ReactiveSequence></ReactiveFallback>"""
    t = tree(reg, body, s.vehicle, s.clock, waypoints=wps)
    reached = []
    for _ in range(3000):
        st = t.tick()
        if st is Status.SUCCESS:
            break
        if t.blackboard.get("waypoint_index", 0) > len(reached):
            reached.append((round(s.vehicle.x), round(s.vehicle.y)))
        s.step(0.1)
    assert st is Status.SUCCESS and t.blackboard["waypoints_visited"] == 2
    for (x, y), (wx, wy) in zip(reached, wps):
        assert math.hypot(x - wx, y - wy) <= 2.5
    assert s.vehicle.depth == pytest.approx(10.0, abs=0.6)


def test_surface_command_is_served_and_completes_the_mission(reg):
    v = NullVehicle()
    v.send(Message("surface"))
    t = tree(reg, "<Sequence><GoToSurface/><MissionComplete/></Sequence>", v)
    assert t.tick() is Status.SUCCESS  # NullVehicle is at the surface
    assert t.blackboard["surface_commanded"] is True and not v.has_message("surface")


def test_general_preparation_runs_each_step_only_when_needed(reg):
    v = NullVehicle()
    t = tree(reg, '<DoSystemPreparations margin="10"/>', v, stand_off=0.0, target_depth=0.0)
    assert t.tick() is Status.RUNNING  # waiting for go
    v.send(Message("go", channel="wifi"))
    for _ in range(5):  # go taken; compass, payload (a tick each); then it waits for continue
        assert t.tick() is Status.RUNNING
    assert v.compass_calibrated and v.payload_on and t.blackboard["go_received"]
    v.send(Message("continue"))
    assert t.tick() is Status.SUCCESS and t.blackboard["continue_received"]


# ---- cheap per tick, same answers (issue 17) -------------------------------------------------
def test_the_plan_answers_follow_a_blackboard_write_within_the_same_tick(reg):
    # MissionComplete is answered before and after a write in one tick: the kept answer must not
    # outlive the write (the plugin keeps it only while Blackboard.version stands still)
    body = """<Sequence><Inverter><MissionComplete/></Inverter>
      <SetBlackboard output_key="waypoint_index" value="2"/><MissionComplete/></Sequence>"""
    t = tree(reg, body)
    assert t.tick() is Status.SUCCESS
    scripted = body.replace('<SetBlackboard output_key="waypoint_index" value="2"/>',
                            '<Script code="waypoint_index := 2"/>')
    assert tree(reg, scripted).tick() is Status.SUCCESS  # a script's write counts as well
    t2 = tree(reg, '<Sequence><AtTargetWaypoint tolerance="0.5"/></Sequence>', waypoints=[(0.0, 0.0)])
    assert t2.tick() is Status.SUCCESS  # NullVehicle sits at (0, 0)
    t2.blackboard["waypoints"] = [(30.0, 0.0)]
    assert t2.tick() is Status.FAILURE  # the new plan's target, read after the write


def test_two_trees_in_one_process_each_see_their_own_plan(reg):
    done = tree(reg, "<MissionComplete/>", waypoint_index=2)
    going = tree(reg, "<MissionComplete/>", waypoint_index=0)
    assert [done.tick(), going.tick(), done.tick(), going.tick()] == [
        Status.SUCCESS, Status.FAILURE, Status.SUCCESS, Status.FAILURE]


def test_plugin_functions_called_with_a_plain_mapping_read_it_every_call():
    import plugins.auv as auv
    assert auv.mission_complete({"@waypoints": [(1.0, 2.0)], "@waypoint_index": 1}) is True
    assert auv.mission_complete({"@waypoints": [(1.0, 2.0)], "@waypoint_index": 0}) is False
    assert auv._target({"@waypoints": [(1.0, 2.0)], "@waypoint_index": 0}) == (1.0, 2.0)
    assert auv._target({"@waypoints": [(3.0, 4.0)], "@waypoint_index": 0}) == (3.0, 4.0)


def test_motion_owner_is_written_when_it_changes_not_on_every_command(reg):
    s = sim(**{"vehicle.start.depth": 10.0, "vehicle.start.speed": 1.5})
    t = tree(reg, "<ReactiveFallback><AtTargetWaypoint/><GoToTargetWaypoint/></ReactiveFallback>",
             s.vehicle, s.clock)
    bb = t.blackboard
    assert t.tick() is Status.RUNNING
    owner = bb["motion_owner"]
    assert owner.endswith("GoToTargetWaypoint") and bb.sequence_id("motion_owner") == 1
    version = bb.version[0]
    for _ in range(5):
        s.step(0.1)
        assert t.tick() is Status.RUNNING
    # the same node commanded five more times: no write, so nothing else is invalidated either
    assert bb.sequence_id("motion_owner") == 1 and bb.version[0] == version
    assert [e["detail"] for e in s.events if e["kind"] == "command"] == ["go_to(100, 0, depth=10)"]
    bb["motion_owner"] = "someone/else"  # another node took over: the next command takes it back
    s.step(0.1)
    assert t.tick() is Status.RUNNING and bb["motion_owner"] == owner
    assert bb.sequence_id("motion_owner") == 3
