"""Golden runs of the paper's two example executions (Section V) in the simulator.

The runs go through `bt_interp.run.runner.run_file`, as `btrun` does, and collect one ordered
stream of tree status changes and simulator events.  The assertions follow the paper's
numbered lists: each step must appear in the stream in that order (other events may come
between them); nothing is asserted on line counts or timings.
"""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from bt_interp import Registry, Status
from bt_interp.backends.sim import load_scenario, survey_waypoints
from bt_interp.cli import main
from bt_interp.run.runner import RunOptions, run_file

PLUGIN = "plugins/auv.py"
SAFETY_CHECKS = ("MissionNotAborted", "AbleToAscend", "AbleToDescend", "ActuatorOperational",
                 "PropOperational", "NoLeaks", "DepthOkay", "AltitudeOkay", "BatteryOkay")
YES, NO, RUN, DONE, HALT = "SUCCESS", "FAILURE", "RUNNING", "SUCCESS", "IDLE"


def registry() -> Registry:
    reg = Registry()
    reg.load_plugin(PLUGIN)
    return reg


class Run:
    """A finished run and its event stream: ("Module.NodeID", status) and ("sim:kind", detail)."""

    def __init__(self, file: str, scenario: str):
        self.stream: list[tuple[str, str]] = []
        self.raw: list = []

        def on_event(ev):
            parts = ev.path.split("/")
            module = parts[1] if len(parts) > 1 else ""
            label = f"{module}.{ev.node_id}" if ev.kind in ("Action", "Condition") else ev.path
            self.stream.append((label, ev.new.value))
            self.raw.append(("status", ev))

        def on_sim(ev):
            self.stream.append(("sim:" + ev["kind"], ev["detail"]))
            self.raw.append(("sim", ev))

        self.result = run_file(RunOptions(file=file, sim=True, scenario=scenario, default_plugins=False),
                               registry=registry(), on_event=on_event, on_sim_event=on_sim)

    def find(self, steps, start: int = 0) -> list[int]:
        """Indices of `steps` found in order from `start` (a step: (label, value) or (label, None)
        for any value; a label ending in '*' matches a prefix; values match by substring)."""
        found, i = [], start
        for step in steps:
            label, value = step
            while i < len(self.stream):
                lab, val = self.stream[i]
                ok_label = lab.startswith(label[:-1]) if label.endswith("*") else lab == label
                if ok_label and (value is None or value == val or (lab.startswith("sim:") and value in val)):
                    break
                i += 1
            else:
                context = "\n".join(f"  {a} {b}" for a, b in self.stream[max(0, start):start + 60])
                raise AssertionError(f"step {step} not found in order after {found[-1:] or start}; "
                                     f"stream from there:\n{context}")
            found.append(i)
            i += 1
        return found

    def go_to_targets(self, start: int = 0, end: int | None = None) -> list[tuple[float, float]]:
        """(x, y) of the vehicle's go_to commands between two stream indices, in order."""
        return [tuple(ev["data"]["args"][:2]) for kind, ev in self.raw[start:end]
                if kind == "sim" and ev["kind"] == "command" and ev["data"].get("command") == "go_to"]


@pytest.fixture(scope="module")
def nominal() -> Run:
    return Run("trees/auv_mission.xml", "nominal")


@pytest.fixture(scope="module")
def leak() -> Run:
    return Run("trees/auv_mission.xml", "leak")


# ---------------------------------------------------------------------------------------
# the first example: the nominal mission, 24 steps
# ---------------------------------------------------------------------------------------
def test_nominal_mission_is_finalised(nominal):
    assert nominal.result.outcome == "mission finalised"
    assert nominal.result.status is Status.SUCCESS and not nominal.result.aborted


def test_step_1_safety_checked_first_and_never_fails(nominal):
    first = nominal.stream[:len(SAFETY_CHECKS)]
    assert first == [(f"Safety.{c}", YES) for c in SAFETY_CHECKS]
    for c in SAFETY_CHECKS + ("PathObstacleFree",):
        assert (f"Safety.{c}", NO) not in nominal.stream, c
    assert not any(lab.startswith("Safety.") and lab.split(".")[1] in
                   ("SetMissionAbort", "DropWeight", "GoToSurface") for lab, _ in nominal.stream)


def test_steps_2_to_10_system_preparation(nominal):
    nominal.find([
        ("Preparation.AwayFromShip", NO), ("Preparation.KeepDistance", RUN),          # 2
        ("Preparation.AwayFromShip", YES), ("Preparation.GoCommandReceived", NO),    # 3
        ("Preparation.WaitForGo", RUN),
        ("sim:message_delivered", "'go'"), ("Preparation.WaitForGo", DONE),          # 4
        ("Preparation.CompassCalibrated", NO), ("Preparation.CalibrateCompass", RUN),  # 5
        ("Preparation.CompassCalibrated", YES), ("Preparation.PayloadOn", NO),       # 6
        ("Preparation.TurnOnPayload", DONE), ("Preparation.AtTargetDepth", NO),      # 7
        ("Preparation.AdjustDepth", RUN),                                            # 8
        ("Preparation.AtTargetDepth", YES), ("Preparation.ContinueCommandReceived", NO),  # 9
        ("Preparation.WaitForContinue", RUN),
        ("sim:message_delivered", "'continue'"), ("Preparation.WaitForContinue", DONE),  # 10
    ])


def test_no_survey_before_continue_and_no_dive_before_go(nominal):
    (cont,) = nominal.find([("Preparation.WaitForContinue", DONE)])
    (go,) = nominal.find([("Preparation.WaitForGo", DONE)])
    labels = [lab for lab, _ in nominal.stream]
    assert "Execution.GoToTargetWaypoint" not in labels[:cont]
    assert "Preparation.AdjustDepth" not in labels[:go]
    assert ("sim:submerged", "submerged") not in nominal.stream[:go]


def test_steps_11_to_17_synchronised_then_waypoints(nominal):
    nominal.find([
        ("Preparation.WaitForContinue", DONE),
        ("Synchronisation.MissionSynchronised", YES),     # 11-13: no surface command, no updates
        ("Execution.MissionComplete", NO),                # 14
        ("Execution.AtTargetWaypoint", NO), ("Execution.GoToTargetWaypoint", RUN),      # 15
        ("Execution.AtTargetWaypoint", YES), ("Execution.UpdateTargetWaypoint", RUN),   # 16
        ("Execution.AtTargetWaypoint", NO), ("Execution.GoToTargetWaypoint", RUN),      # 17
    ])


def test_steps_18_19_waypoint_update_and_the_new_waypoints_followed(nominal):
    idx = nominal.find([
        ("sim:message_delivered", "'waypoints'"),
        ("Synchronisation.MissionSynchronised", NO),
        ("Synchronisation.NoGoToSurfaceCommand", YES),
        ("Synchronisation.NoCommandedWaypoints", NO),
        ("Synchronisation.UpdateCommandedWaypoints", DONE),    # 18
        ("Synchronisation.NoAutonomyWaypoints", YES),
        ("Synchronisation.MissionSynchronised", YES),
        ("Execution.MissionComplete", YES),                    # 20
    ])
    update, complete = idx[4], idx[-1]
    (cont,) = nominal.find([("Preparation.WaitForContinue", DONE)])
    scenario = load_scenario("nominal").data
    old = [tuple(map(float, w)) for w in survey_waypoints(scenario["mission"]["survey"])]
    new = survey_waypoints(scenario["messages"][2]["survey"])
    before = nominal.go_to_targets(cont, update)
    after = nominal.go_to_targets(update, complete)
    # before the update: the first waypoints of the original survey, in order
    survey_before = list(dict.fromkeys(before))
    assert survey_before == old[:len(survey_before)] and 2 <= len(survey_before) < len(old)
    # 19: after it, exactly the new waypoints, in order
    assert list(dict.fromkeys(after)) == [tuple(map(float, w)) for w in new]
    reached_after = [s for s in nominal.stream[update:complete] if s == ("Execution.AtTargetWaypoint", YES)]
    assert len(reached_after) == len(new)


def test_steps_20_to_24_finalisation(nominal):
    idx = nominal.find([
        ("Execution.MissionComplete", YES),                                          # 20
        ("Finalisation.MissionFinalised", NO), ("Finalisation.AtSurface", NO),
        ("Finalisation.GoToSurface", RUN),                                           # 21
        ("sim:surfaced", None),
        ("Finalisation.AtSurface", YES), ("Finalisation.PayloadOff", NO),            # 22
        ("sim:payload_off", None), ("Finalisation.ShutdownPayload", DONE),           # 23
        ("AUVMission/Finalisation", YES), ("AUVMission", YES),                       # 24
    ])
    assert idx[-1] == len(nominal.stream) - 1  # the root's success is the last thing that happens


# ---------------------------------------------------------------------------------------
# the second example: a leak during the survey
# ---------------------------------------------------------------------------------------
def test_leak_aborts_drops_weight_surfaces_and_stays(leak):
    assert leak.result.outcome == "aborted and surfaced" and leak.result.aborted
    idx = leak.find([
        ("Execution.AtTargetWaypoint", NO), ("Execution.GoToTargetWaypoint", RUN),   # 15
        ("sim:fault_injected", "leak"),
        ("Safety.NoLeaks", NO),                                                      # 16
        ("Safety.SetMissionAbort", DONE),
        ("sim:weight_dropped", None), ("Safety.DropWeight", DONE),
        ("Safety.GoToSurface", RUN),
        ("Execution.GoToTargetWaypoint", HALT),
        ("Safety.MissionNotAborted", NO),                                            # latched
        ("sim:fault_cleared", "leak"),                                               # 17
        ("sim:surfaced", None), ("Safety.GoToSurface", DONE),
        ("Safety.WaitForRecovery", RUN),                                             # 18
    ])
    abort = idx[3]
    # the leak had stopped before the vehicle reached the surface, and the abort stayed set
    assert ("Safety.MissionNotAborted", YES) not in leak.stream[abort:]
    # no mission action runs after the abort; the vehicle never goes down again
    after = leak.stream[abort:]
    mission = [lab for lab, val in after if not lab.startswith(("Safety.", "sim:", "AUVMission"))
               and val in (RUN, DONE)]
    assert mission == []
    assert ("sim:submerged", "submerged") not in after


def test_leak_the_abort_is_latched_on_the_root_blackboard():
    reg = registry()
    from bt_interp import load
    from bt_interp.backends.sim import Simulator

    sim = Simulator("leak")
    tree = load("trees/auv_mission.xml", reg, backend=sim.vehicle, clock=sim.clock, blackboard=sim.mission)
    while not sim.vehicle.leak:
        assert tree.tick() is Status.RUNNING
        sim.clock.sleep(0.1)
    tree.tick()
    assert tree.blackboard["mission_aborted"] is True
    while sim.vehicle.leak or not sim.vehicle.at_surface:
        tree.tick()
        sim.clock.sleep(0.1)
    for _ in range(600):  # a minute at the surface, leak gone: still aborted, still up
        assert tree.tick() is Status.RUNNING
        sim.clock.sleep(0.1)
    assert tree.blackboard["mission_aborted"] is True and sim.vehicle.at_surface
    assert sim.vehicle.weight_dropped
    tree.halt()


# ---------------------------------------------------------------------------------------
# the general tree (Fig. "gbt") flies the same mission
# ---------------------------------------------------------------------------------------
def test_general_tree_nominal_and_leak():
    nominal = Run("trees/general_mission.xml", "nominal")
    assert nominal.result.outcome == "mission finalised"
    nominal.find([("Safety.Safe", YES), ("Preparation.ContinueCommandIssued", NO),
                  ("Preparation.DoSystemPreparations", RUN), ("sim:message_delivered", "'go'"),
                  ("sim:compass_calibrated", None), ("sim:payload_on", None),
                  ("sim:message_delivered", "'continue'"), ("Preparation.DoSystemPreparations", DONE),
                  ("Synchronisation.MissionSynchronised", YES), ("Execution.ExecuteMission", RUN),
                  ("sim:message_delivered", "'waypoints'"), ("Synchronisation.UpdateMission", DONE),
                  ("Execution.ExecuteMission", DONE), ("Finalisation.FinaliseMission", RUN),
                  ("sim:surfaced", None), ("sim:payload_off", None), ("Finalisation.FinaliseMission", DONE)])
    leak = Run("trees/general_mission.xml", "leak")
    assert leak.result.outcome == "aborted and surfaced"
    (abort,) = leak.find([("Safety.PerformSafetyAction", RUN)])
    leak.find([("sim:fault_injected", "leak"), ("Safety.Safe", NO), ("sim:weight_dropped", None),
               ("Safety.PerformSafetyAction", RUN), ("sim:fault_cleared", "leak"), ("sim:surfaced", None)])
    assert not [lab for lab, val in leak.stream[abort:] if not lab.startswith(("Safety.", "sim:", "GeneralMission"))
                and val in (RUN, DONE)]


def test_yaml_twins_run_the_same_mission():
    xml = Run("trees/auv_mission.xml", "operator_surface")
    yml = Run("trees/auv_mission.yaml", "operator_surface")
    assert xml.stream == yml.stream and xml.result.outcome == yml.result.outcome == "mission finalised"


# ---------------------------------------------------------------------------------------
# the command line
# ---------------------------------------------------------------------------------------
def test_cli_nominal_exits_0():
    res = CliRunner().invoke(main, ["trees/auv_mission.xml", "--sim", "--no-default-plugins", "--plugin", PLUGIN])
    assert res.exit_code == 0, res.output
    assert "outcome: mission finalised" in res.output
    assert "WaitForGo done" in res.output and "ShutdownPayload done" in res.output


def test_cli_leak_exits_4_a_safe_abort():
    res = CliRunner().invoke(main, ["trees/auv_mission.xml", "--sim", "--scenario", "leak",
                                    "--no-default-plugins", "--plugin", PLUGIN])
    assert res.exit_code == 4, res.output      # aborted and surfaced: not the 1 of a tree FAILURE
    assert "outcome: aborted and surfaced" in res.output
    out = res.output
    assert out.index("NoLeaks? no") < out.index("SetMissionAbort done") < out.index("DropWeight done") \
        < out.index("[fault_cleared] leak cleared") < out.index("WaitForRecovery running")
