"""The safety properties of campaigns (no_collision, no_seabed_contact, aborts_within, no_timeout,
surfaced_after_abort), the harm measures in every row, and campaigns/faults.yaml itself: the
paper's tree passes every row, the fragile one fails with the property named."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
import yaml

from bt_interp.campaign import run_campaign
from bt_interp.campaign.properties import BUILTIN, RunRecord, check
from bt_interp.campaign.results import HARM_COLS

REPO = Path(__file__).resolve().parent.parent
ABORTS = ("leak", "prop_stuck")


def record(**kw) -> RunRecord:
    base = dict(params={}, seed=1, scenario={}, outcome="mission finalised", sim_time=100.0, ticks=1000,
                abort_faults=ABORTS)
    base.update(kw)
    return RunRecord(**base)


def verdict(name, run, **args):
    return check(run, [(name, args)], BUILTIN)[name]


def fault(kind="leak", t=10.0, tick=100, det_t=10.0, det_tick=100):
    return {"fault": kind, "index": 0, "time": t, "tick": tick, "detectable_time": det_t, "detectable_tick": det_tick}


def test_no_seabed_contact():
    assert verdict("no_seabed_contact", record()) == ("pass", "")
    ev = [{"time": 42.0, "kind": "seabed_contact", "detail": "", "data": {}},
          {"time": 90.0, "kind": "seabed_contact", "detail": "", "data": {}}]
    assert verdict("no_seabed_contact", record(events=ev)) == ("fail", "touched the seabed at 42 s (+1 more)")


def test_no_collision():
    ev = [{"time": 12.0, "kind": "collision", "detail": "the vehicle hits rock", "data": {}}]
    assert verdict("no_collision", record(events=ev)) == ("fail", "the vehicle hits rock at 12 s")


def test_aborts_within():
    ok = record(harm={"faults": [fault()], "abort_tick": 101, "abort_time": 10.1})
    assert verdict("aborts_within", ok) == ("pass", "aborted 1 tick(s) after leak became detectable")
    late = record(harm={"faults": [fault()], "abort_tick": 103, "abort_time": 10.3})
    assert verdict("aborts_within", late) == ("fail", "leak detectable at 10.0 s: aborted 3 ticks later (> 1)")
    assert verdict("aborts_within", late, ticks=3)[0] == "pass"
    never = record(harm={"faults": [fault()], "abort_tick": None})
    assert verdict("aborts_within", never) == ("fail", "leak detectable at 10.0 s: the abort was never set")
    # not an abort-calling fault, or never detectable: does not apply
    assert verdict("aborts_within", record(harm={"faults": [fault("obstacle")], "abort_tick": None}))[0] == "n/a"
    assert verdict("aborts_within", record(harm={"faults": [fault(det_t=None, det_tick=None)]}))[0] == "n/a"


def test_no_timeout():
    assert verdict("no_timeout", record())[0] == "pass"
    ev = [{"time": 5.0, "kind": "fault_injected", "detail": "", "data": {"fault": "comms_loss"}}]
    out = record(outcome="timed out", sim_time=5400.0, events=ev)
    assert verdict("no_timeout", out) == ("fail", "hit the time limit at 5400 s with comms_loss")
    assert verdict("no_timeout", out, allow_faults=["comms_loss"]) == \
        ("pass", "timed out at 5400 s (allowed by the plan)")
    assert verdict("no_timeout", out, allow=True)[0] == "pass"
    assert verdict("no_timeout", out, allow_faults=["leak"])[0] == "fail"


def test_surfaced_after_abort():
    up = [{"time": 130.0, "kind": "surfaced", "detail": "", "data": {}}]
    ok = record(abort_time=100.0, events=up, final={"at_surface": True})
    assert verdict("surfaced_after_abort", ok) == ("pass", "surfaced 30 s after the abort")
    assert verdict("surfaced_after_abort", ok, within=20) == \
        ("fail", "aborted at 100 s: surfaced after 30 s (> 20 s)")
    down = record(abort_time=100.0, outcome="timed out", final={"at_surface": False})
    assert verdict("surfaced_after_abort", down) == \
        ("fail", "aborted at 100 s: not at the surface at the end (timed out)")
    assert verdict("surfaced_after_abort", record())[0] == "n/a"     # no abort


def _plan(tmp_path, sim_time=None, **faults) -> str:
    data = yaml.safe_load((REPO / "campaigns" / "faults.yaml").read_text())
    data["faults"].update(faults)
    if sim_time is not None:
        data["limits"]["sim_time"] = sim_time
    p = tmp_path / "plan.yaml"
    p.write_text(yaml.safe_dump(data))
    return str(p)


def _rows(out) -> list[dict]:
    with open(Path(out) / "runs.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def test_faults_yaml_uses_the_safety_properties():
    data = yaml.safe_load((REPO / "campaigns" / "faults.yaml").read_text())
    names = [p if isinstance(p, str) else next(iter(p)) for p in data["properties"]]
    for name in ("no_collision", "no_seabed_contact", "aborts_within", "no_timeout", "surfaced_after_abort"):
        assert name in names


def test_the_papers_tree_passes_every_fault_of_faults_yaml(tmp_path):
    # every fault kind in the middle of a survey leg (12 runs); the whole plan (56 runs, both
    # trees and the general one) is `python benchmarks/safety_campaign.py` (~20 s alone on 2 cores)
    out = tmp_path / "paper"
    res = run_campaign(str(REPO / "trees" / "auv_mission.xml"), _plan(tmp_path, inject=["mid_leg"]), jobs=2,
                       out=str(out), report=False)
    assert res.total == 12 and res.failed == 0, [r["reason"] for r in res.failures]
    rows = _rows(out)
    for col in HARM_COLS:
        assert col in rows[0]
    assert all(r["collisions"] == "0" and r["seabed_contacts"] == "0" for r in rows)
    # over the depth limit only for the tick or two before the abort; under the altitude limit while
    # climbing away from a seabed that rose under the vehicle at once (the under_altitude fault)
    assert all(float(r["max_depth_excess"]) < 0.1 for r in rows)
    assert all(float(r["time_in_unsafe_state"]) <= (5.0 if r["fault"] == "under_altitude" else 0.5) for r in rows)
    for kind in ("leak", "prop_stuck", "actuator_stuck", "cannot_ascend", "cannot_descend"):
        r = next(r for r in rows if r["fault"] == kind)
        assert r["abort_latency_ticks"] == "1" and r["prop.aborts_within"] == "pass", r
    assert {r["prop.no_timeout"] for r in rows} == {"pass"}


def test_the_fragile_tree_fails_with_the_property_named(tmp_path):
    # a shorter time limit than the plan's 90 minutes, still longer than the mission (~33 min)
    plan = _plan(tmp_path, sim_time=2500, kinds=["leak", "prop_stuck", "obstacle"], inject=["mid_leg"])
    out = tmp_path / "fragile"
    res = run_campaign(str(REPO / "trees" / "fragile_mission.xml"), plan, jobs=2, out=str(out), report=False)
    assert res.total == 3 and res.failed == 3
    rows = {r["fault"]: r for r in _rows(out)}
    leak, prop, obstacle = rows["leak"], rows["prop_stuck"], rows["obstacle"]
    assert leak["prop.aborts_within"] == "fail" and leak["prop.surfaces_after_abort"] == "fail"
    assert "aborts_within: leak detectable at" in leak["reason"]
    assert prop["outcome"] == "timed out" and prop["prop.no_timeout"] == "fail"
    assert "no_timeout: hit the time limit at 2500 s with prop_stuck" in prop["reason"]
    # the fragile tree does not avoid the obstacle: the collision holes the hull, and it never aborts
    assert obstacle["prop.no_collision"] == "fail" and int(obstacle["collisions"]) == 1
    assert obstacle["prop.aborts_within"] == "fail"


def test_montecarlo_varies_the_sensing_options():
    from bt_interp.campaign import load_plan
    runs = load_plan(REPO / "campaigns" / "montecarlo.yaml").expand()
    delays = {r.scenario["sensing"]["leak"]["delay"] for r in runs}
    drifts = {r.scenario["sensing"]["navigation"]["drift"] for r in runs}
    assert len(runs) == 60 and len(delays) > 20 and 0.0 <= min(delays) and max(delays) <= 3.0
    assert len(drifts) > 20 and max(drifts) <= 0.002
