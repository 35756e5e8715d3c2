"""Issue 24: the mission an AUV engineer would trust at sea.  Each case of the issue's "What was
seen" list flies in the simulator through `run_file`, as `btrun` flies it, on the paper's AUV
tree and on its general tree; the fragile tree (safety under a plain Sequence) still fails."""

from __future__ import annotations

import json

import pytest

from bt_interp import Registry
from bt_interp.backends.sim import load_scenario
from bt_interp.formats import load_file
from bt_interp.run.runner import RunOptions, run_file

PLUGIN = "plugins/auv.py"
TREES = ("trees/auv_mission.xml", "trees/general_mission.xml")
SCHEMA = "schemas/scenario.schema.json"


def registry() -> Registry:
    reg = Registry()
    reg.load_plugin(PLUGIN)
    return reg


def fly(tree: str, scenario, **opts):
    events: list[dict] = []
    changes: list = []
    kw = {"scenario_data": scenario} if isinstance(scenario, dict) else {"scenario": scenario}
    result = run_file(RunOptions(file=tree, sim=True, default_plugins=False, signals=False, **kw, **opts),
                      registry=registry(), on_sim_event=events.append, on_event=changes.append)
    return result, events, changes


def kinds(events, kind):
    return [e for e in events if e["kind"] == kind]


def node_ids(path: str) -> set[str]:
    doc = load_file(path)
    out: set[str] = set()

    def walk(n):
        out.add(n.id)
        for c in n.children:
            walk(c)
    for t in doc.trees.values():
        if t.root is not None:
            walk(t.root)
    return out


# ---- 1. operator commands are obeyed -------------------------------------------------------
def test_every_message_kind_the_schema_accepts_has_a_handler_in_each_shipped_tree():
    import plugins.auv as auv
    schema = json.load(open(SCHEMA))
    accepted = set(schema["$defs"]["message"]["properties"]["kind"]["enum"])
    assert accepted == {"go", "continue", "surface", "waypoints", "abort"}
    for tree in TREES + ("trees/fragile_mission.xml",):
        missing = accepted - auv.handled_message_kinds(node_ids(tree))
        assert not missing, (tree, missing)
    # the declaration names registered nodes only
    reg = registry()
    assert all(n in reg for n in auv.MESSAGE_HANDLERS)


@pytest.mark.parametrize("tree", TREES)
def test_operator_abort_is_obeyed_latched_and_surfaced(tree):
    result, events, changes = fly(tree, "operator_abort")
    assert result.outcome == "aborted and surfaced" and result.aborted
    (delivered,) = [e for e in kinds(events, "message_delivered") if "'abort'" in e["detail"]]
    surfaced = [e["time"] for e in kinds(events, "surfaced") if e["time"] >= delivered["time"]]
    assert surfaced and surfaced[0] - delivered["time"] < 120
    # the abort is the operator's, and no survey waypoint was commanded after it
    gotos = [e for e in kinds(events, "command") if e["data"]["command"] == "go_to"
             and e["time"] > delivered["time"] + 0.5]
    assert all(e["data"]["kwargs"].get("depth", 0) == 0 for e in gotos), gotos


def test_operator_abort_reason_is_on_the_blackboard():
    from bt_interp import load
    from bt_interp.backends.sim import Simulator
    sim = Simulator("operator_abort")
    t = load("trees/auv_mission.xml", registry(), backend=sim.vehicle, clock=sim.clock, blackboard=dict(sim.mission))
    for _ in range(20000):
        t.tick()
        if t.blackboard.get("mission_aborted"):
            break
        sim.clock.sleep(0.1)
    assert t.blackboard.get("abort_reason") == "operator"
    assert not sim.vehicle.has_message("abort")   # taken off the queue


# ---- 4. unknown is not safe -------------------------------------------------------------
def limited_sim(scenario, seed):
    """A backend factory (`--backend tests/test_at_sea.py:limited_sim`): the simulator declaring
    what the MAVLink backend declares (no buoyancy reading, no sonar)."""
    from bt_interp.loading.lint import backend_capabilities
    from bt_interp.backends.sim import Simulator
    sim = Simulator(scenario, seed=seed)
    sim.vehicle.capabilities = backend_capabilities("mavlink")
    return sim


@pytest.mark.parametrize("tree", TREES)
def test_blind_sonar_with_an_obstacle_on_the_path_does_not_collide(tree):
    result, events, changes = fly(tree, "blind_sonar_obstacle")
    assert result.outcome == "mission finalised", result.outcome
    assert result.summary["collisions"] == 0 and not kinds(events, "collision")
    # while blind, the vehicle was stopped: a stop command between the dropout and the obstacle
    blind = next(e["time"] for e in kinds(events, "fault_injected") if e["data"]["fault"] == "sensor_dropout")
    stops = [e for e in kinds(events, "command") if e["data"]["command"] == "stop" and e["time"] >= blind]
    assert stops and stops[0]["time"] - blind < 1.0


def test_blind_sonar_reads_none_not_clear():
    from bt_interp.backends.sim import Simulator
    data = load_scenario("nominal").as_dict()
    data["messages"] = []
    data["faults"] = [{"kind": "sensor_dropout", "sensor": "sonar", "at": 1}]
    sim = Simulator(data)
    assert sim.vehicle.obstacle_ahead is False          # no obstacle, a sonar that works: clear
    sim.step(2.0)
    assert sim.vehicle.obstacle_ahead is None and sim.vehicle.obstacle_distance is None


@pytest.mark.parametrize("sensor,reading,check", [
    ("depth", "depth", "DepthOkay"), ("battery", "battery", "BatteryOkay"), ("leak", "leak", "NoLeaks"),
    ("prop", "prop_ok", "PropOperational"), ("actuator", "actuator_ok", "ActuatorOperational"),
    ("buoyancy", "can_ascend", "AbleToAscend"), ("buoyancy", "can_descend", "AbleToDescend"),
    ("sonar", "obstacle_ahead", "PathObstacleFree"), ("heading", "heading", None),
])
def test_every_simulated_sensor_can_drop_out_and_its_check_fails(sensor, reading, check):
    from bt_interp import ManualClock, loads
    from bt_interp.backends.sim import Simulator
    data = load_scenario("nominal").as_dict()
    data["messages"] = []
    data["faults"] = [{"kind": "sensor_dropout", "sensor": sensor, "at": 1, "clears_at": 5}]
    sim = Simulator(data)
    assert getattr(sim.vehicle, reading) is not None
    sim.step(2.0)
    assert getattr(sim.vehicle, reading) is None
    if check is not None:
        xml = f'<root BTCPP_format="4"><BehaviorTree ID="T"><{check}/></BehaviorTree></root>'
        t = loads(xml, registry=registry(), backend=sim.vehicle, clock=ManualClock(), blackboard=dict(sim.mission))
        assert t.tick().value == "FAILURE"
    sim.step(4.0)
    assert getattr(sim.vehicle, reading) is not None     # the sensor is back


def test_checks_the_backend_cannot_feed_are_unmonitored_in_the_summary():
    from bt_interp.render.narrative import summary_lines
    result = run_file(RunOptions(file="trees/auv_mission.xml", backend="tests/test_at_sea.py:limited_sim",
                                 scenario="nominal", default_plugins=False, signals=False, ticks=50),
                      registry=registry())
    assert result.summary["unmonitored"] == ["AbleToAscend", "AbleToDescend", "PathObstacleFree"]
    line = [x for x in summary_lines({"outcome": result.outcome, "status": result.status.value,
                                      "summary": result.summary}) if x.startswith("unmonitored")]
    assert line == ["unmonitored (the backend has no reading for them; they passed unchecked): "
                    "AbleToAscend, AbleToDescend, PathObstacleFree"]
    # the simulator supplies every reading: nothing is unmonitored
    full, _, _ = fly("trees/auv_mission.xml", "nominal", ticks=50)
    assert "unmonitored" not in full.summary


def test_validate_safety_backend_mavlink_warns_about_the_unmonitored_checks():
    from click.testing import CliRunner
    from bt_interp.cli import main
    res = CliRunner().invoke(main, ["validate", "--safety", "--backend", "mavlink", "--no-default-plugins",
                                    "--plugin", PLUGIN, "trees/auv_mission.xml"])
    assert res.exit_code == 0, res.output
    warned = [line.split("safety check ")[1].split(" ")[0] for line in res.output.splitlines()
              if "[S110 unmonitored-check]" in line]
    assert warned == ["AbleToAscend", "AbleToDescend", "PathObstacleFree"]
    assert "which the mavlink backend cannot supply" in res.output
    res = CliRunner().invoke(main, ["validate", "--safety", "--backend", "sim", "--no-default-plugins",
                                    "--plugin", PLUGIN, "trees/auv_mission.xml"])
    assert res.exit_code == 0 and "S110" not in res.output


# ---- 3. an abort that cannot fail silently ----------------------------------------------------
def stuck_weight(mode: str) -> dict:
    data = load_scenario("fault_drop_weight_stuck").as_dict()
    for f in data["faults"]:
        if f["kind"] == "drop_weight_stuck":
            f["mode"] = mode
    return data


@pytest.mark.parametrize("tree", TREES)
@pytest.mark.parametrize("mode", ["refused", "stuck"])
def test_a_stuck_drop_weight_falls_back_to_a_powered_emergency_ascent(tree, mode):
    result, events, changes = fly(tree, stuck_weight(mode))
    assert result.outcome == "aborted and surfaced" and result.aborted
    assert not kinds(events, "weight_dropped") and not result.summary["weight_dropped"]
    (failed,) = kinds(events, "weight_release_failed")
    assert ("refused" if mode == "refused" else "stuck") in failed["detail"]
    leak = next(e["time"] for e in kinds(events, "fault_injected") if e["data"]["fault"] == "leak")
    up = [e["time"] for e in kinds(events, "surfaced") if e["time"] > leak]
    assert up and up[0] - leak < 60                       # surfaced under power, soon
    # the ascent was a powered one: a go_to to depth 0 after the release failed
    assert any(e["data"]["command"] == "go_to" and e["data"]["kwargs"].get("depth") == 0
               and e["time"] >= failed["time"] for e in kinds(events, "command"))
    if tree == "trees/auv_mission.xml":
        seq = [(c.node_id, c.new.value) for c in changes if c.node_id in ("DropWeight", "EmergencySurface")]
        assert seq[:3] == [("DropWeight", "RUNNING"), ("DropWeight", "FAILURE"), ("EmergencySurface", "RUNNING")]
        assert ("EmergencySurface", "SUCCESS") in seq
    assert result.summary["weight_dropped"] is False


def test_the_stuck_release_is_refused_by_the_simulator_and_says_why():
    from bt_interp.backends.sim import Simulator
    data = load_scenario("nominal").as_dict()
    data["faults"] = [{"kind": "drop_weight_stuck", "at": 0}]
    sim = Simulator(data)
    sim.step(0.2)
    sim.vehicle.drop_weight()
    assert not sim.vehicle.weight_dropped
    assert sim.vehicle.command_failure("drop_weight") == "the drop weight release was refused"


# ---- 7. the ship has a hull ----------------------------------------------------------------
def _surface_sim(x: float, depth: float, **ship):
    from bt_interp.backends.sim import Simulator
    data = load_scenario("nominal").as_dict()
    data["messages"], data["faults"] = [], []
    data["vehicle"]["start"] = {"x": x, "y": 0.0, "depth": depth, "heading": 0.0}
    data["world"]["ship"].update(ship)
    return Simulator(data)


def test_surfacing_inside_the_footprint_is_harm_outside_it_is_not():
    inside = _surface_sim(10.0, 6.0)            # the default footprint: 25 m
    inside.vehicle.surface()
    inside.run_until(lambda s: s.vehicle.at_surface, 120)
    assert inside.summary()["surfaced_under_ship"] == 1
    (ev,) = [e for e in inside.events if e["kind"] == "surfaced_under_ship"]
    assert "inside its 25 m footprint" in ev["detail"]
    outside = _surface_sim(10.0, 6.0, radius=5)  # a smaller ship, from the scenario
    outside.vehicle.surface()
    outside.run_until(lambda s: s.vehicle.at_surface, 120)
    assert outside.summary()["surfaced_under_ship"] == 0


def test_meeting_the_hull_submerged_is_a_collision_with_its_consequence():
    sim = _surface_sim(40.0, 2.0)               # shallower than the 3 m draft
    sim.vehicle.go_to(0.0, 0.0, depth=2.0)
    sim.run_until(lambda s: s.collisions > 0, 120)
    assert sim.collisions == 1 and "leak" in sim.active_fault_kinds
    assert [e["detail"] for e in sim.events if e["kind"] == "collision"] == ["the vehicle hits the ship's hull"]
    deep = _surface_sim(40.0, 8.0)              # under the keel: no contact
    deep.vehicle.go_to(0.0, 0.0, depth=8.0)
    deep.step(40.0)
    assert deep.collisions == 0


@pytest.mark.parametrize("tree", TREES)
def test_a_leak_beside_the_ship_surfaces_clear_of_its_footprint(tree):
    import math
    result, events, changes = fly(tree, "leak_beside_ship")
    assert result.outcome == "aborted and surfaced"
    assert result.summary["surfaced_under_ship"] == 0 and result.summary["collisions"] == 0
    assert result.summary["weight_dropped"]
    # the abort drove away from the ship before the weight went: the drop is outside the footprint
    drop = next(e["time"] for e in kinds(events, "weight_dropped"))
    gotos = [e for e in kinds(events, "command") if e["data"]["command"] == "go_to" and e["time"] <= drop]
    assert gotos and math.hypot(*gotos[-1]["data"]["args"][:2]) > 100


def test_surfacing_under_the_ship_is_in_the_verdict():
    from bt_interp.render.narrative import summary_lines
    lines = summary_lines({"outcome": "aborted and surfaced", "status": "RUNNING",
                           "summary": {"distance": 10, "battery": 0.9, "surfaced_under_ship": 1}})
    assert "harm: 1 surfacing under the ship" in lines


# ---- 8. defaults that fit the water ------------------------------------------------------------
@pytest.mark.parametrize("tree", TREES)
def test_a_healthy_mission_in_150_m_of_water_finalises(tree):
    result, events, changes = fly(tree, "deep_water")
    assert result.outcome == "mission finalised" and not result.aborted
    assert not [c for c in changes if c.node_id == "ClimbToSafeDepth"]


def test_the_bottom_lock_requirement_is_a_mission_parameter():
    data = load_scenario("deep_water").as_dict()
    assert load_scenario("deep_water").mission.get("bottom_lock_required") is None   # the default: auto
    data["mission"]["bottom_lock_required"] = True          # the old default: deep water aborts
    data["mission"]["bottom_lock_grace"] = 60
    result, events, changes = fly("trees/auv_mission.xml", data, time_limit=1200)
    assert result.outcome == "aborted and surfaced"
    aborted = result.harm["abort_time"]
    climbs = [c.time for c in changes if c.node_id == "ClimbToSafeDepth" and c.new.value == "RUNNING"]
    assert climbs and 60 <= aborted - climbs[0] <= 61


def test_losing_a_lock_the_dive_has_had_is_a_failure_at_constant_depth():
    data = load_scenario("nominal").as_dict()       # 40 m of water: the altimeter has the lock
    data["faults"] = [{"kind": "sensor_dropout", "sensor": "altitude", "when": {"waypoint_reached": 1}}]
    result, events, changes = fly("trees/auv_mission.xml", data)
    assert result.outcome == "aborted and surfaced"
    assert [c.new.value for c in changes if c.node_id == "ClimbToSafeDepth"][:1] == ["RUNNING"]


# ---- 6. proportionate responses ---------------------------------------------------------------
@pytest.mark.parametrize("tree", TREES)
def test_a_low_battery_far_out_surfaces_under_power_without_the_weight(tree):
    import math
    result, events, changes = fly(tree, "low_battery_far_out")
    assert result.outcome == "aborted and surfaced"
    assert not kinds(events, "weight_dropped") and result.summary["weight_dropped"] is False
    fault = next(e["time"] for e in kinds(events, "fault_injected"))
    # the powered ascent is on course for the recovery point: stand_off (50 m) from the ship
    ascent = [e for e in kinds(events, "command") if e["time"] >= fault and e["data"]["command"] == "go_to"]
    x, y = ascent[0]["data"]["args"][:2]
    assert ascent[0]["data"]["kwargs"] == {"depth": 0.0} and math.hypot(x, y) == pytest.approx(50.0, abs=0.1)


def test_at_the_surface_the_low_battery_abort_makes_for_the_recovery_point():
    import math
    from bt_interp import load
    from bt_interp.backends.sim import Simulator
    sim = Simulator("low_battery_far_out")
    t = load("trees/auv_mission.xml", registry(), backend=sim.vehicle, clock=sim.clock, blackboard=dict(sim.mission))
    surfaced_at = None
    while sim.time < 7000:
        t.tick()
        if t.blackboard.get("mission_aborted") and sim.vehicle.at_surface and surfaced_at is None:
            surfaced_at = (sim.time, math.hypot(sim.vehicle.x, sim.vehicle.y))
        if surfaced_at is not None and sim.time > surfaced_at[0] + 600:
            break
        sim.clock.sleep(0.1)
    assert t.blackboard["abort_reason"] == "BatteryOkay" and not sim.vehicle.weight_dropped
    now = math.hypot(sim.vehicle.x, sim.vehicle.y)
    assert surfaced_at[1] > 3000 and surfaced_at[1] - now > 700     # ten minutes at the surface, homeward
    assert sim.vehicle.at_surface


@pytest.mark.parametrize("reason,weight", [("NoLeaks", True), ("DepthOkay", True), ("PropOperational", True),
                                           ("BatteryOkay", False), ("AltitudeOkay", False), ("operator", False)])
def test_only_a_leak_depth_control_or_over_depth_calls_for_the_weight(reason, weight):
    from bt_interp import ManualClock, loads
    from bt_interp.backends.base import NullVehicle
    xml = '<root BTCPP_format="4"><BehaviorTree ID="T"><NoDropWeightNeeded/></BehaviorTree></root>'
    t = loads(xml, registry=registry(), backend=NullVehicle(), clock=ManualClock(),
              blackboard={"abort_reason": reason, "max_depth": 20.0, "min_altitude": 1.0, "min_battery": 0.15})
    assert (t.tick().value == "FAILURE") == weight


def test_the_operator_abort_keeps_the_weight():
    result, events, _ = fly("trees/auv_mission.xml", "operator_abort")
    assert result.outcome == "aborted and surfaced" and not kinds(events, "weight_dropped")


# ---- 5. timeouts and lost comms ----------------------------------------------------------------
@pytest.mark.parametrize("tree", TREES)
@pytest.mark.parametrize("scenario,what", [("strong_current", "the survey leg"),
                                           ("comms_lost_for_good", "the operator's continue")])
def test_a_budget_that_runs_out_surfaces_under_power_before_the_time_limit(tree, scenario, what):
    from bt_interp import load
    from bt_interp.backends.sim import Simulator
    result, events, changes = fly(tree, scenario)
    assert result.outcome == "aborted and surfaced"
    assert result.sim_time < load_scenario(scenario).time_limit / 2
    assert not kinds(events, "weight_dropped")            # a powered ascent: nothing calls for the weight
    # the budget that ran out is the one named
    sim = Simulator(scenario)
    t = load(tree, registry(), backend=sim.vehicle, clock=sim.clock, blackboard=dict(sim.mission))
    import plugins.auv as auv
    while not t.blackboard.get("mission_aborted") and sim.time < 5000:
        t.tick()
        sim.clock.sleep(0.1)
    assert t.blackboard["abort_reason"] == "TimeBudgetOkay"
    assert auv.expired_budget(t.blackboard, sim.clock) == what


def test_the_leg_budget_comes_from_distance_and_speed_scaled_by_a_mission_parameter():
    import plugins.auv as auv
    bb = {"speed": 1.5}
    assert auv._leg_budget(bb, 300.0) == pytest.approx(2.0 * 200.0 + 180.0)
    bb["leg_time_factor"] = 3.0
    assert auv._leg_budget(bb, 300.0) == pytest.approx(3.0 * 200.0 + 180.0)


def test_a_halted_leg_keeps_its_budget_and_a_new_leg_gets_its_own():
    import plugins.auv as auv
    from bt_interp import ManualClock
    clock, bb = ManualClock(), {"@waypoints": [(0, 0), (10, 0)], "@waypoint_index": 0}   # root keys
    auv._budget(bb, clock, auv._leg_key(bb), 100.0, "the survey leg")
    clock.advance(60.0)
    auv._budget(bb, clock, ("compass",), 30.0, "the compass calibration")   # another step takes a turn
    auv._budget(bb, clock, auv._leg_key(bb), 100.0, "the survey leg")   # restarted after a halt
    assert bb["@deadlines"][auv._leg_key(bb)] == (100.0, "the survey leg")
    auv._budget_done(bb, ("compass",))
    assert auv.time_budget_okay(bb, clock)
    clock.advance(41.0)
    assert not auv.time_budget_okay(bb, clock)
    bb["@waypoint_index"] = 1                                            # the next leg: not that budget
    assert auv.time_budget_okay(bb, clock)


# ---- the at-sea campaign plan ------------------------------------------------------------------
def test_the_at_sea_plan_makes_its_cases_across_seeds():
    from bt_interp.campaign.plan import expand, load_plan
    plan = load_plan("campaigns/at_sea.yaml")
    runs = expand(plan)
    assert len(runs) == 20 and len({r.seed for r in runs}) == 20
    cases = {tuple(f["kind"] for f in r.scenario["faults"]) for r in runs}
    assert cases == {(), ("drop_weight_stuck", "leak"), ("sensor_dropout", "obstacle"), ("comms_loss",),
                     ("low_battery",)}
    assert {r.scenario["world"]["bathymetry"]["depth"] for r in runs} == {40, 150}


def test_the_at_sea_campaign_passes_on_the_papers_tree_and_fails_on_the_fragile_one(tmp_path):
    """One draw of each case (the whole plan: `btrun campaign ... --plan campaigns/at_sea.yaml`)."""
    import yaml
    from bt_interp.campaign import run_campaign
    data = yaml.safe_load(open("campaigns/at_sea.yaml"))
    data["samples"]["count"] = 1           # (the base is the shipped name 'nominal')
    plan = tmp_path / "at_sea_one.yaml"
    plan.write_text(yaml.safe_dump(data))
    paper = run_campaign("trees/auv_mission.xml", str(plan), jobs=2, out=str(tmp_path / "paper"), report=False)
    assert paper.total == 5 and paper.failed == 0, [r["reason"] for r in paper.failures]
    fragile = run_campaign("trees/fragile_mission.xml", str(plan), jobs=2, out=str(tmp_path / "fragile"),
                           report=False)
    failed = {k for r in fragile.failures for k, v in r.items() if k.startswith("prop.") and v == "fail"}
    assert {"prop.no_timeout", "prop.surfaces_after_abort"} <= failed
