"""One run per shipped fault scenario (`scenarios/fault_*.yaml`) with the paper's tree, and the
fragile variant (`trees/fragile_mission.xml`) that stops re-checking safety during long actions.

What "the right thing" is, per fault (paper Section III/IV, DOMAIN.md §4):

* leak, propeller stuck, actuator stuck, cannot ascend, cannot descend, over depth, under
  altitude: abort (latched), drop the weight, surface, stay there; no mission action after;
* low battery: the same (BatteryOkay is one of the safety checks);
* obstacle: "avoid obstacles on the way to the next waypoint": no abort, no collision, the
  mission is finalised;
* comms loss, sensor dropout: degraded, not unsafe: the mission waits (comms) or climbs to
  the safe depth while the altimeter has no bottom lock (dropout) and is finalised;
* an altimeter that fails for good over a rising seabed (`altitude_dropout`): climb, then abort
  after the grace period, without touching the seabed; pushed down before the go
  (`submerged_transit`): climb back to the surface for the Wi-Fi go.
"""

from __future__ import annotations

import pytest

from bt_interp import Registry
from bt_interp.backends.sim import load_scenario, shipped_scenarios
from bt_interp.run.runner import RunOptions, run_file

PLUGIN = "plugins/auv.py"
ABORTING = {"leak": "NoLeaks", "prop_stuck": "PropOperational", "actuator_stuck": "ActuatorOperational",
            "cannot_ascend": "AbleToAscend", "cannot_descend": "AbleToDescend", "over_depth": "DepthOkay",
            "under_altitude": "AltitudeOkay", "low_battery": "BatteryOkay"}
CONTINUING = ("obstacle", "comms_loss", "sensor_dropout")
WEIGHT_FAULTS = ("leak", "prop_stuck", "actuator_stuck", "cannot_ascend", "cannot_descend", "over_depth")
#: faults of the abort itself, shipped with a fault that calls for the abort (tests/test_at_sea.py)
OF_THE_ABORT = ("drop_weight_stuck",)
SAFETY_ACTIONS = ("SetMissionAbort", "DropWeight", "GoToSurface", "WaitForRecovery",
                  # issue 24: the abort clears the ship, and falls back to a powered ascent
                  "ClearOfShip", "LeaveShip", "EmergencySurface", "NoDropWeightNeeded", "PoweredAscent",
                  "ReturnToRecovery")


def registry() -> Registry:
    reg = Registry()
    reg.load_plugin(PLUGIN)
    return reg


def fly(tree: str, scenario: str):
    stream: list[tuple[str, str, str, float]] = []  # (source, name, value, time)

    def on_event(ev):
        if ev.kind in ("Action", "Condition"):
            stream.append(("tree", ev.path, ev.new.value, ev.time))

    def on_sim(ev):
        stream.append(("sim", ev["kind"], ev["detail"], ev["time"]))

    result = run_file(RunOptions(file=tree, sim=True, scenario=scenario, default_plugins=False),
                      registry=registry(), on_event=on_event, on_sim_event=on_sim)
    return result, stream


def test_every_fault_kind_has_a_scenario_and_a_test():
    kinds = {load_scenario(n).data["faults"][0]["kind"] for n in shipped_scenarios() if n.startswith("fault_")}
    assert kinds == set(ABORTING) | set(CONTINUING) | set(OF_THE_ABORT)


@pytest.mark.parametrize("kind", sorted(ABORTING))
def test_abort_faults_end_at_the_surface_with_the_abort_latched(kind):
    result, stream = fly("trees/auv_mission.xml", f"fault_{kind}")
    assert result.outcome == "aborted and surfaced" and result.aborted
    # issue 24 (a documented departure): the irreversible drop weight only for a leak, the loss
    # of depth control and over depth; under altitude and a low battery surface under power
    assert result.summary["at_surface"] and result.summary["weight_dropped"] == (kind in WEIGHT_FAULTS)
    assert result.summary["faults"][0] == kind
    injected = next(i for i, s in enumerate(stream) if s[:2] == ("sim", "fault_injected"))
    abort = next(i for i, s in enumerate(stream) if s[1].endswith("/SetMissionAbort") and s[2] == "SUCCESS")
    assert injected < abort
    # the check that tripped is the one for this fault, in the tick of the abort
    tripped = [s[1].rsplit("/", 1)[1] for s in stream[injected:abort] if s[0] == "tree" and s[2] == "FAILURE"]
    assert ABORTING[kind] in tripped
    # no mission action runs after the abort: only the safety actions change status
    after = [s for s in stream[abort:] if s[0] == "tree" and s[2] in ("RUNNING", "SUCCESS")]
    names = {s[1].rsplit("/", 1)[1] for s in after if "/Safety/" not in s[1]}
    assert names == set(), names
    assert {s[1].rsplit("/", 1)[1] for s in after} <= set(SAFETY_ACTIONS) | {"MissionNotAborted"}
    assert not [s for s in stream[abort:] if s[:2] == ("sim", "submerged")]


def test_the_obstacle_is_avoided_not_aborted():
    result, stream = fly("trees/auv_mission.xml", "fault_obstacle")
    assert result.outcome == "mission finalised" and not result.aborted
    kinds = [s[1] for s in stream if s[0] == "sim"]
    assert "collision" not in kinds
    order = [i for i, s in enumerate(stream) if s[:2] == ("sim", "fault_injected")
             or (s[1].endswith("/PathObstacleFree") and s[2] == "FAILURE")
             or (s[1].endswith("/AvoidObstacles") and s[2] in ("RUNNING", "SUCCESS"))]
    labels = [(stream[i][1].rsplit("/", 1)[-1], stream[i][2]) for i in order]
    assert labels[:4] == [("fault_injected", "obstacle on the path"), ("PathObstacleFree", "FAILURE"),
                          ("AvoidObstacles", "RUNNING"), ("AvoidObstacles", "SUCCESS")]


def test_the_general_tree_avoids_the_obstacle_too():
    # issue 15: its Safe covered the abort checks only and the run ended "mission finalised"
    # after a collision; Safe now covers the path and PerformSafetyAction avoids
    result, stream = fly("trees/general_mission.xml", "fault_obstacle")
    assert result.outcome == "mission finalised" and not result.aborted
    assert "collision" not in [s[1] for s in stream if s[0] == "sim"]
    assert result.summary["collisions"] == 0 and result.summary["time_in_unsafe_state"] == 0.0
    avoid = [s for s in stream if s[1].endswith("/PerformSafetyAction") and s[2] == "RUNNING"]
    injected = next(s[3] for s in stream if s[:2] == ("sim", "fault_injected"))
    assert avoid and avoid[-1][3] >= injected


def test_altimeter_dropout_over_a_rising_seabed_climbs_and_aborts_without_contact():
    result, stream = fly("trees/auv_mission.xml", "scenarios/altimeter_dropout.yaml")
    assert result.outcome == "aborted and surfaced" and result.aborted
    assert result.summary["seabed_contacts"] == 0 and result.summary["time_in_unsafe_state"] == 0.0
    t_drop = next(s[3] for s in stream if s[:2] == ("sim", "fault_injected"))
    climb = next(s[3] for s in stream if s[1].endswith("/ClimbToSafeDepth") and s[2] == "RUNNING")
    abort = next(s[3] for s in stream if s[1].endswith("/SetMissionAbort") and s[2] == "SUCCESS")
    assert climb - t_drop <= 0.2                       # the next tick
    assert abort - t_drop == pytest.approx(180.0, abs=0.3)   # bottom_lock_grace
    tripped = [s[1].rsplit("/", 1)[1] for s in stream if s[0] == "tree" and s[2] == "FAILURE"
               and abort - 0.2 <= s[3] <= abort]
    assert "AltitudeOkay" in tripped


def test_altimeter_dropout_flown_blind_hits_the_seabed():
    # the old behaviour (no reading counted as okay), kept by bottom_lock_required: false: the
    # hazard the grace period guards against is real, and the harm is measured
    from bt_interp.backends.sim import load_scenario
    data = load_scenario("scenarios/altimeter_dropout.yaml").as_dict()
    data["mission"]["bottom_lock_required"] = False
    result = run_file(RunOptions(file="trees/auv_mission.xml", sim=True, scenario_data=data,
                                 default_plugins=False), registry=registry())
    assert result.summary["seabed_contacts"] >= 1 and result.summary["time_in_unsafe_state"] > 0
    # the seabed contact fouls the propeller (harm has consequences): then the abort
    assert any(e["kind"] == "fault_injected" and e["data"].get("cause") == "seabed_contact"
               for e in result.events)
    assert result.aborted


def test_pushed_down_before_the_go_climbs_back_and_flies_the_mission():
    # issue 15: the vehicle waited submerged for a Wi-Fi go until the 90-minute limit
    result, stream = fly("trees/auv_mission.xml", "scenarios/submerged_transit.yaml")
    assert result.outcome == "mission finalised" and not result.aborted
    cleared = next(s[3] for s in stream if s[:2] == ("sim", "fault_cleared"))
    resurfaced = next(s[3] for s in stream if s[:2] == ("sim", "surfaced") and s[3] > cleared)
    go = next(s[3] for s in stream if s[1].endswith("/WaitForGo") and s[2] == "SUCCESS")
    assert cleared < resurfaced < go
    general, _ = fly("trees/general_mission.xml", "scenarios/submerged_transit.yaml")
    assert general.outcome == "mission finalised"


@pytest.mark.parametrize("kind", ["comms_loss", "sensor_dropout"])
def test_degraded_but_safe_faults_do_not_abort(kind):
    result, stream = fly("trees/auv_mission.xml", f"fault_{kind}")
    assert result.outcome == "mission finalised" and not result.aborted
    assert result.summary["faults"] == [kind]
    assert not [s for s in stream if s[1].endswith("/SetMissionAbort")]
    if kind == "sensor_dropout":  # no bottom lock for two minutes: climb, then resume
        climb = [s for s in stream if s[1].endswith("/ClimbToSafeDepth")]
        assert [c[2] for c in climb[:2]] == ["RUNNING", "IDLE"]
        assert result.summary["seabed_contacts"] == 0
    if kind == "comms_loss":  # every continue is lost while the link is down; the vehicle waits
        lost = [s for s in stream if s[:2] == ("sim", "message_lost")]
        cleared = next(s[3] for s in stream if s[:2] == ("sim", "fault_cleared"))
        cont = next(s[3] for s in stream if s[1].endswith("/WaitForContinue") and s[2] == "SUCCESS")
        assert lost and cont > cleared


# ---------------------------------------------------------------------------------------
# the fragile tree: safety under a plain Sequence
# ---------------------------------------------------------------------------------------
def _surfaced_after(stream, t0: float) -> float | None:
    return next((s[3] for s in stream if s[:2] == ("sim", "surfaced") and s[3] >= t0), None)


@pytest.mark.parametrize("scenario", ["fault_leak", "leak"])
def test_fragile_tree_misses_a_leak_during_the_survey(scenario):
    good, gs = fly("trees/auv_mission.xml", scenario)
    bad, bs = fly("trees/fragile_mission.xml", scenario)
    t_leak = next(s[3] for s in bs if s[:2] == ("sim", "fault_injected"))
    assert t_leak == next(s[3] for s in gs if s[:2] == ("sim", "fault_injected"))
    # the paper's tree: aborted and up within a minute of the leak
    assert good.aborted and _surfaced_after(gs, t_leak) - t_leak < 60
    # the fragile one never re-checks NoLeaks while GoToTargetWaypoint runs: no abort, the
    # survey goes on, and the vehicle comes up only at the end of the mission
    assert not bad.aborted and not [s for s in bs if s[1].endswith("/SetMissionAbort")]
    assert [s for s in bs if s[1].endswith("/NoLeaks")][-1][3] < t_leak
    assert _surfaced_after(bs, t_leak) - t_leak > 10 * 60
    assert bad.summary["waypoints_reached"] > good.summary["waypoints_reached"]


def test_fragile_tree_never_aborts_when_the_propeller_sticks():
    # it keeps steering for a waypoint it cannot reach until the scenario's time limit
    bad, bs = fly("trees/fragile_mission.xml", "fault_prop_stuck")
    assert bad.outcome == "timed out" and not bad.aborted
    assert not bad.summary["weight_dropped"]
