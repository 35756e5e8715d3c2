"""Reactivity and abort latency of the paper's tree (trees/auv_mission.xml).

Reactivity: in every module, while an action runs, the safety checks and the conditions of
the module's earlier postcondition-precondition-action pairs are ticked again on every tick
(the paper's memoryless Sequence/Fallback). The leaves are scripted: every condition answers
from a table and counts its calls, every action runs for ever and records its ticks, so a
control that resumes at its running child (a plain Sequence) shows as a condition missing
from the later ticks. A mutated copy of the tree proves the check can fail.

Abort latency: the abort is set at most one tick after a fault shows in the vehicle's readings,
for every abort-calling fault, with ideal and with delayed sensing.
"""

from __future__ import annotations

import shutil
from collections import Counter

import pytest

from bt_interp import Registry, Status, load
from bt_interp.backends.base import NullVehicle
from bt_interp.backends.sim import load_scenario
from bt_interp.engine.clock import ManualClock
from bt_interp.run.runner import RunOptions, run_file

SAFETY = ("MissionNotAborted", "AbleToAscend", "AbleToDescend", "ActuatorOperational", "PropOperational", "NoLeaks",
          "DepthOkay", "AltitudeOkay", "BatteryOkay", "BottomLockOkay", "PathObstacleFree")


def scripted(values: dict):
    """A registry with the AUV node IDs and ports, whose leaves are scripted."""
    real = Registry()
    real.load_plugin("plugins/auv.py")
    calls: Counter = Counter()
    running: list[tuple[int, str]] = []
    state = {"tick": 0}
    reg = Registry()
    for nt in real:
        if nt.builtin:
            continue
        params = ", ".join(f"{p}=None" for p in nt.ports)
        ns = {"calls": calls, "values": values, "running": running, "state": state, "name": nt.id}
        if nt.kind == "Condition":
            exec(f"def f({params}):\n    calls[name] += 1\n    return values.get(name, True)\n", ns)
            reg.register_condition(nt.id, ns["f"])
        else:
            sep = ", " if params else ""
            exec(f"def f(node{sep}{params}):\n    while True:\n        running.append((state['tick'], node.path))\n"
                 f"        yield\n", ns)
            reg.register_action(nt.id, ns["f"])
    return reg, calls, running, state


def fly_ticks(path: str, values: dict, n: int = 8):
    reg, calls, running, state = scripted(values)
    tree = load(path, reg, backend=NullVehicle(), clock=ManualClock())
    per_tick = []
    for i in range(n):
        state["tick"] = i
        before = Counter(calls)
        assert tree.tick() is Status.RUNNING
        per_tick.append({k for k in calls if calls[k] > before[k]})
    return per_tick, running


# (case, condition values, the action that runs (path ends with), conditions re-checked every tick)
CASES = [
    ("safety: abort", {"NoLeaks": False}, "/AbortMission/SetMissionAbort",
     ("MissionNotAborted", "AbleToAscend", "AbleToDescend", "ActuatorOperational", "PropOperational", "NoLeaks")),
    ("safety: bottom lock", {"BottomLockOkay": False}, "/BottomLock/ClimbToSafeDepth",
     SAFETY[:-1]),
    ("safety: obstacle", {"PathObstacleFree": False}, "/ObstacleSafety/AvoidObstacles", SAFETY),
    ("preparation: keep distance", {"ContinueCommandReceived": False, "AwayFromShip": False}, "/KeepAway/KeepDistance",
     SAFETY + ("ContinueCommandReceived", "AwayFromShip")),
    ("preparation: depth", {"ContinueCommandReceived": False, "AtTargetDepth": False}, "/Depth/AdjustDepth",
     SAFETY + ("ContinueCommandReceived", "AwayFromShip", "GoCommandReceived", "CompassCalibrated", "PayloadOn",
               "AtTargetDepth")),
    ("preparation: continue", {"ContinueCommandReceived": False}, "/Continue/WaitForContinue",
     SAFETY + ("AwayFromShip", "GoCommandReceived", "CompassCalibrated", "PayloadOn", "AtTargetDepth",
               "ContinueCommandReceived")),
    ("synchronisation: surface", {"MissionSynchronised": False, "NoGoToSurfaceCommand": False},
     "/SurfaceCommand/GoToSurface", SAFETY + ("ContinueCommandReceived", "MissionSynchronised", "NoGoToSurfaceCommand")),
    ("synchronisation: autonomy", {"MissionSynchronised": False, "NoAutonomyWaypoints": False},
     "/AutonomyWaypoints/UpdateAutonomyWaypoints",
     SAFETY + ("MissionSynchronised", "NoGoToSurfaceCommand", "NoCommandedWaypoints", "NoAutonomyWaypoints")),
    ("execution: waypoint", {"MissionComplete": False, "AtTargetWaypoint": False}, "/ReachWaypoint/GoToTargetWaypoint",
     SAFETY + ("ContinueCommandReceived", "MissionSynchronised", "MissionComplete", "AtTargetWaypoint")),
    ("execution: next", {"MissionComplete": False}, "/FollowWaypoints/UpdateTargetWaypoint",
     SAFETY + ("MissionComplete", "AtTargetWaypoint")),
    ("finalisation: surface", {"MissionFinalised": False, "AtSurface": False}, "/Surface/GoToSurface",
     SAFETY + ("MissionComplete", "MissionFinalised", "AtSurface")),
    ("finalisation: payload", {"MissionFinalised": False, "PayloadOff": False}, "/SwitchOffPayload/ShutdownPayload",
     SAFETY + ("MissionFinalised", "AtSurface", "PayloadOff")),
]


def reactivity_problems(path: str, values: dict, action: str, rechecked: tuple) -> list[str]:
    per_tick, running = fly_ticks(path, values)
    problems = []
    ran = {t for t, p in running if p.endswith(action)}
    if ran != set(range(len(per_tick))):
        problems.append(f"{action} did not run on every tick: {sorted(ran)} ({sorted({p for _, p in running})})")
    for t, ticked in enumerate(per_tick):
        missing = [c for c in rechecked if c not in ticked]
        if missing:
            problems.append(f"tick {t}: not re-checked: {', '.join(missing)}")
    return problems


@pytest.mark.parametrize("case,values,action,rechecked", CASES, ids=[c[0] for c in CASES])
@pytest.mark.parametrize("path", ["trees/auv_mission.xml", "trees/auv_mission.yaml"])
def test_every_module_rechecks_safety_and_its_earlier_conditions_every_tick(path, case, values, action, rechecked):
    assert reactivity_problems(path, values, action, rechecked) == []


@pytest.mark.parametrize("module,control,case", [
    ("preparation", "Prepare", "preparation: continue"),
    ("synchronisation", "Synchronise", "synchronisation: autonomy"),
    ("execution", "FollowWaypoints", "execution: next"),
    ("finalisation", "Finalise", "finalisation: payload"),
    ("safety", "Safety", "safety: obstacle"),
])
def test_a_plain_sequence_in_a_module_fails_the_reactivity_check(tmp_path, module, control, case):
    shutil.copytree("trees", tmp_path / "trees")
    f = tmp_path / "trees" / "auv" / f"{module}.xml"
    text = f.read_text()
    assert f'<ReactiveSequence name="{control}">' in text
    head, tail = text.split(f'<ReactiveSequence name="{control}">', 1)
    body, rest = tail.rsplit("</ReactiveSequence>", 1) if control == "Safety" else _close_first(tail)
    f.write_text(head + f'<Sequence name="{control}">' + body + "</Sequence>" + rest)
    _, values, action, rechecked = next(c for c in CASES if c[0] == case)
    problems = reactivity_problems(str(tmp_path / "trees" / "auv_mission.xml"), values, action, rechecked)
    assert problems and all("not re-checked" in p for p in problems)
    assert problems[0].startswith("tick 1: ")        # tick 0 ticks everything, later ticks resume


def _close_first(tail: str) -> tuple[str, str]:
    """Split at the </ReactiveSequence> that closes the first opened one in `tail`."""
    depth, i = 1, 0
    while True:
        o = tail.find("<ReactiveSequence", i)
        c = tail.find("</ReactiveSequence>", i)
        if o != -1 and o < c:
            depth, i = depth + 1, o + 1
            continue
        depth -= 1
        if depth == 0:
            return tail[:c], tail[c + len("</ReactiveSequence>"):]
        i = c + 1


# ---- abort latency ---------------------------------------------------------------------------
ABORTING = ("leak", "prop_stuck", "actuator_stuck", "cannot_ascend", "cannot_descend", "over_depth",
            "under_altitude", "low_battery")


def _fly(tree: str, data):
    reg = Registry()
    reg.load_plugin("plugins/auv.py")
    return run_file(RunOptions(file=tree, sim=True, scenario_data=data, default_plugins=False), registry=reg)


@pytest.mark.parametrize("kind", ABORTING)
@pytest.mark.parametrize("tree", ["trees/auv_mission.xml", "trees/general_mission.xml"])
def test_the_abort_comes_one_tick_after_the_fault_shows(tree, kind):
    r = _fly(tree, load_scenario(f"fault_{kind}").as_dict())
    f = r.harm["faults"][0]
    assert f["fault"] == kind and f["detectable_tick"] is not None
    assert r.harm["abort_tick"] - f["detectable_tick"] == 1
    assert r.summary["abort_latency_ticks"] == r.harm["abort_tick"] - f["tick"]
    assert r.summary["abort_latency"] == pytest.approx(r.harm["abort_time"] - f["time"], abs=1e-6)
    if kind not in ("over_depth", "under_altitude", "low_battery"):   # shows at once with ideal sensors
        assert r.summary["abort_latency_ticks"] == 1 and r.summary["abort_latency"] == pytest.approx(0.1)


def test_with_a_delayed_leak_sensor_the_abort_still_follows_detection_by_one_tick():
    data = load_scenario("fault_leak").as_dict()
    data["sensing"] = {"leak": {"delay": 2.0, "debounce": 0.5}}
    r = _fly("trees/auv_mission.xml", data)
    f = r.harm["faults"][0]
    assert r.harm["abort_tick"] - f["detectable_tick"] == 1
    assert r.summary["abort_latency"] == pytest.approx(2.6, abs=0.11)   # delay + debounce + one tick
    assert r.summary["abort_latency_ticks"] == 26


def test_the_fragile_tree_has_no_abort_latency_bound():
    r = _fly("trees/fragile_mission.xml", load_scenario("fault_leak").as_dict())
    assert r.harm["faults"][0]["detectable_tick"] is not None and r.harm["abort_tick"] is None
    assert r.summary["abort_latency"] is None and r.outcome == "mission finalised"
