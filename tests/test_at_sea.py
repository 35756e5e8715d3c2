"""Issue 24: the mission an AUV engineer would trust at sea.  Each case of the issue's "What was
seen" list flies in the simulator through `run_file`, as `btrun` flies it, on the paper's AUV
tree and on its general tree; the fragile tree (safety under a plain Sequence) still fails."""

from __future__ import annotations

import json

import pytest

from bt_interp import Registry
from bt_interp.backends.sim import load_scenario
from bt_interp.formats import load_file
from bt_interp.runner import RunOptions, run_file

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
