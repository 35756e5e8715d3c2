"""Robustness campaigns: plans, properties, execution (local and Dask), resume, replay, report.

Most tests fly `tests/data/campaign/mini_mission.xml` (three legs, ~2.5 simulated minutes)
with the small plugin beside it, so a run takes a few hundredths of a second.
"""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import pytest

from bt_interp.campaign import load_plan, loads_plan, run_campaign
from bt_interp.campaign.plan import derive_seed
from bt_interp.core.errors import LoadError
from bt_interp.run.runner import RunOptions, run_file

DATA = Path(__file__).parent / "data" / "campaign"
REPO = Path(__file__).resolve().parent.parent
PLUGIN = str(DATA / "mini_auv.py")
TREE = str(DATA / "mini_mission.xml")
FRAGILE = str(DATA / "mini_fragile.xml")
PLAN = str(DATA / "mini_plan.yaml")

MINI_PLAN = """\
name: t
base: {base}
seed: 5
limits: {{sim_time: 300, wall_time: {wall}}}
phases:
  first_leg: {{when: {{depth_gt: 4}}, delay: 5}}
  second_leg: {{when: {{waypoint_reached: 1}}, delay: 10}}
faults:
  kinds: {kinds}
  inject: [first_leg, second_leg]
properties:
  - finalises_without_fault
  - surfaces_after_abort: {{within: 60}}
  - abort_latched
  - weight_dropped
  - no_action_after_abort
  - no_plugin_error
"""


def write_plan(tmp_path, kinds="[none, leak, prop_stuck]", wall=30, name="plan.yaml", extra=""):
    p = tmp_path / name
    shutil.copy(DATA / "mini.yaml", tmp_path / "mini.yaml")  # the base must be inside the plan's folder
    p.write_text(MINI_PLAN.format(base="mini.yaml", kinds=kinds, wall=wall) + extra)
    return str(p)


def campaign(tree, plan, out, **kw):
    kw.setdefault("plugins", (PLUGIN,))
    kw.setdefault("default_plugins", False)
    kw.setdefault("report", False)
    return run_campaign(tree, plan, out=str(out), **kw)


def comparable(rows):
    return [{k: v for k, v in r.items() if k not in ("wall_time", "row_digest")} for r in rows]


# ---------------------------------------------------------------------------------------
# plans
# ---------------------------------------------------------------------------------------

def test_plan_expands_fault_grid_once_for_no_fault(tmp_path):
    plan = load_plan(write_plan(tmp_path))
    runs = plan.expand()
    assert [(r.params["fault"], r.params["inject"]) for r in runs] == [
        ("none", None), ("leak", "first_leg"), ("leak", "second_leg"),
        ("prop_stuck", "first_leg"), ("prop_stuck", "second_leg")]
    leak = runs[1].scenario["faults"][-1]
    assert leak == {"kind": "leak", "when": {"depth_gt": 4}, "delay": 5}
    assert runs[0].scenario["faults"] == []
    assert all(r.scenario["time_limit"] == 300 and r.scenario["seed"] == r.seed for r in runs)
    assert len({r.key for r in runs}) == len(runs)


def test_seeds_derive_from_parameters_not_order(tmp_path):
    a = {(r.params["fault"], r.params["inject"]): r.seed for r in load_plan(write_plan(tmp_path)).expand()}
    b = {(r.params["fault"], r.params["inject"]): r.seed
         for r in load_plan(write_plan(tmp_path, kinds="[prop_stuck, leak, none]", name="b.yaml")).expand()}
    assert a == b
    assert a[("leak", "first_leg")] == derive_seed("run", 5, {"fault": "leak", "inject": "first_leg"})


def test_samples_and_grid_are_seeded_and_set_scenario_values(tmp_path):
    extra = """grid:
  world.current.north: [0.0, 0.1]
samples:
  count: 3
  seed: 11
  vary:
    comms.acoustic.loss: {uniform: [0.0, 0.5]}
    vehicle.altitude_noise: {choice: [0.01, 0.1]}
"""
    runs = load_plan(write_plan(tmp_path, kinds="[leak]", extra=extra)).expand()
    assert len(runs) == 1 * 2 * 2 * 3
    again = load_plan(write_plan(tmp_path, kinds="[leak]", extra=extra, name="again.yaml")).expand()
    assert [r.params for r in runs] == [r.params for r in again]
    r = runs[4]
    assert r.scenario["world"]["current"]["north"] == r.params["world.current.north"]
    assert r.scenario["comms"]["acoustic"]["loss"] == r.params["comms.acoustic.loss"]
    assert 0.0 <= r.params["comms.acoustic.loss"] <= 0.5
    # the same sample index draws the same values in every grid cell (common random numbers)
    assert runs[0].params["comms.acoustic.loss"] == runs[3].params["comms.acoustic.loss"]


def test_plan_schema_error_has_location_and_hint(tmp_path):
    p = write_plan(tmp_path, extra="propertys: [abort_latched]\n")
    with pytest.raises(LoadError) as ei:
        load_plan(p)
    d = ei.value.diagnostics[0]
    assert d.message == "unknown key 'propertys' in <top level>"
    assert (d.loc.file, d.loc.line, d.loc.col) == (p, 18, 1)
    assert "did you mean 'properties'" in d.hint
    assert "propertys" in d.format()


def test_unknown_phase_and_bad_kind_are_located(tmp_path):
    text = MINI_PLAN.format(base=DATA / "mini.yaml", kinds="[leek]", wall=30).replace(
        "inject: [first_leg, second_leg]", "inject: [first_leg, secnd_leg]")
    with pytest.raises(LoadError) as ei:
        loads_plan(text)
    d = ei.value.diagnostics[0]
    assert d.message.startswith("faults.kinds[0]: 'leek' is not one of none, leak,")
    assert (d.loc.line, d.loc.col) == (9, 11)
    assert d.hint == "did you mean 'leak'?"
    with pytest.raises(LoadError) as ei:
        loads_plan(text.replace("[leek]", "[leak]"))
    d = ei.value.diagnostics[0]
    assert d.message == "unknown phase 'secnd_leg'" and (d.loc.line, d.loc.col) == (10, 23)
    assert d.hint.startswith("did you mean 'second_leg'")


def test_variation_that_breaks_the_scenario_is_blamed_on_the_plan_line(tmp_path):
    p = write_plan(tmp_path, kinds="[leak]", extra="grid:\n  comms.acoustic.loss: [0.1, 7]\n")
    with pytest.raises(LoadError) as ei:
        load_plan(p).expand()
    d = ei.value.diagnostics[0]
    assert "comms.acoustic.loss" in d.message and "7" in d.message
    assert d.loc.line == 19


def test_unknown_property_and_argument(tmp_path):
    p = write_plan(tmp_path, extra="  - surfaces_after_abrt\n")
    with pytest.raises(LoadError) as ei:
        campaign(TREE, p, tmp_path / "out")
    assert ei.value.diagnostics[0].message == "unknown property 'surfaces_after_abrt'"
    assert ei.value.diagnostics[0].hint.startswith("did you mean 'surfaces_after_abort'")
    assert ei.value.diagnostics[0].loc.line == 18
    p = write_plan(tmp_path, name="b.yaml").replace("within", "witin")
    Path(p).write_text(Path(p).read_text().replace("within", "witin"))
    with pytest.raises(LoadError) as ei:
        campaign(TREE, p, tmp_path / "out2")
    assert ei.value.diagnostics[0].message == "property 'surfaces_after_abort' takes no argument 'witin'"
    assert ei.value.diagnostics[0].hint == "did you mean 'within'?"


# ---------------------------------------------------------------------------------------
# running, properties, the fragile tree
# ---------------------------------------------------------------------------------------

def test_reactive_tree_passes_and_fragile_tree_fails_surfacing(tmp_path):
    seen = []
    good = campaign(TREE, PLAN, tmp_path / "good", jobs=2, progress=lambda *a: seen.append(a))
    assert good.total == 5 and good.passed == 5 and good.failed == 0
    assert [s[0] for s in seen] == [0, 1, 2, 3, 4, 5] and all(s[1] == 5 for s in seen)
    assert seen[-1][2] == 0 and seen[-1][3] == 0.0
    leak = next(r for r in good.rows if r["fault"] == "leak" and r["inject"] == "second_leg")
    assert leak["outcome"] == "aborted and surfaced"
    assert leak["prop.no_action_after_abort"] == "pass" and leak["prop.weight_dropped"] == "pass"
    assert leak["fault_time"] <= leak["abort_time"] <= leak["fault_time"] + 0.2
    assert 0 < leak["time_to_surface"] < 60
    nominal = good.rows[0]
    assert nominal["outcome"] == "mission finalised" and nominal["prop.finalises_without_fault"] == "pass"
    assert nominal["prop.surfaces_after_abort"] == "n/a" and nominal["prop.stays_near_ship"] == "pass"

    bad = campaign(FRAGILE, PLAN, tmp_path / "bad", jobs=2)
    assert bad.rows[0]["passed"]                       # no fault: the fragile tree flies fine
    assert [r["run_id"] for r in bad.failures] == ["r00001", "r00002", "r00003", "r00004"]
    for r in bad.failures:
        assert r["prop.surfaces_after_abort"] == "fail"
        assert "the abort was never set" in r["reason"]
        assert set(bad.failure_files) == {"r00001", "r00002", "r00003", "r00004"}


def test_failing_run_replays_exactly_from_its_scenario_file(tmp_path):
    res = campaign(FRAGILE, PLAN, tmp_path / "out")
    row = next(r for r in res.failures if r["run_id"] == "r00002")
    path = res.failure_files["r00002"]
    text = path.read_text()
    assert f"# seed: {row['seed']}" in text and "# replay: btrun" in text and f"seed: {row['seed']}" in text
    replay = run_file(RunOptions(file=FRAGILE, plugins=(PLUGIN,), default_plugins=False, sim=True,
                                 scenario=str(path)))
    assert replay.outcome == row["outcome"]
    assert round(replay.sim_time, 3) == row["sim_time"] and replay.ticks == row["ticks"]
    faults = [e for e in replay.events if e["kind"] == "fault_injected"]
    assert faults[0]["time"] == row["fault_time"]


def test_btrun_replays_failure_file(tmp_path):
    from click.testing import CliRunner
    from bt_interp.cli import main
    res = campaign(FRAGILE, PLAN, tmp_path / "out")
    row = res.failures[0]
    out = CliRunner().invoke(main, [FRAGILE, "--sim", "--scenario", str(res.failure_files[row["run_id"]]),
                                    "--plugin", PLUGIN, "--no-default-plugins", "--json"])
    assert f'"outcome": "{row["outcome"]}"' in out.output.replace("'", '"')


def test_custom_property_from_plugin_fails_with_its_reason(tmp_path):
    extra = "  - stays_near_ship\n"
    p = write_plan(tmp_path, kinds="[none]", extra=extra)
    res = campaign(TREE, p, tmp_path / "out")
    assert res.rows[0]["prop.stays_near_ship"] == "pass"
    far = tmp_path / "far.yaml"
    far.write_text((DATA / "mini.yaml").read_text().replace("waypoints: [[60, 0], [60, 60], [0, 60]]",
                                                            "waypoints: [[520, 0]]"))
    Path(p).write_text(Path(p).read_text().replace("base: mini.yaml", "base: far.yaml").replace(
        "sim_time: 300", "sim_time: 500"))
    res = campaign(TREE, p, tmp_path / "out2")
    row = res.rows[0]
    assert row["prop.stays_near_ship"] == "fail" and "samples further than 500 m" in row["reason"]


# ---------------------------------------------------------------------------------------
# crashes, hangs, lost workers
# ---------------------------------------------------------------------------------------

def hazard_tree(tmp_path, mode):
    t = tmp_path / f"hazard_{mode}.xml"
    t.write_text(Path(TREE).read_text().replace('<ReactiveSequence name="root">',
                                                 f'<ReactiveSequence name="root">\n<MiniHazard mode="{mode}"/>'))
    return str(t)


@pytest.mark.parametrize("mode,status,reason", [
    ("exit", "worker lost", "the worker process died (exit code 3)"),
    ("hang", "timeout", "exceeded the wall-clock limit of 2 s"),
])
def test_dead_or_hung_run_is_that_runs_failure(tmp_path, mode, status, reason):
    p = write_plan(tmp_path, kinds="[none, leak]", wall=2)
    res = campaign(hazard_tree(tmp_path, mode), p, tmp_path / "out", jobs=2)
    by = {(r["fault"], r["inject"]): r for r in res.rows}
    assert by[("none", None)]["passed"] and by[("none", None)]["status"] == "ok"
    for inj in ("first_leg", "second_leg"):
        r = by[("leak", inj)]
        assert (r["status"], r["reason"], r["passed"]) == (status, reason, False)
    assert res.total == 3 and len(res.rows) == 3


def test_plugin_exception_fails_no_plugin_error(tmp_path):
    p = write_plan(tmp_path, kinds="[leak]")
    res = campaign(hazard_tree(tmp_path, "raise"), p, tmp_path / "out")
    r = res.rows[0]
    assert r["status"] == "ok" and r["prop.no_plugin_error"] == "fail"
    assert "MiniHazard" in r["reason"] and "boom" in r["reason"]


# ---------------------------------------------------------------------------------------
# resume, outputs
# ---------------------------------------------------------------------------------------

def test_interrupted_campaign_resumes_without_redoing_or_losing_runs(tmp_path):
    full = campaign(FRAGILE, PLAN, tmp_path / "full")
    out = tmp_path / "part"
    shutil.copytree(tmp_path / "full", out)
    csv_path = out / "runs.csv"
    lines = csv_path.read_text().splitlines(keepends=True)
    # two finished rows, then a row cut short mid-write
    csv_path.write_text("".join(lines[:3]) + lines[3][:25])
    res = campaign(FRAGILE, PLAN, out)
    assert (res.resumed, res.flown, res.total) == (2, 3, 5)
    assert comparable(res.rows) == comparable(full.rows)
    with open(csv_path) as fh:
        ids = [r["run_id"] for r in csv.DictReader(fh)]
    assert sorted(ids) == ["r00000", "r00001", "r00002", "r00003", "r00004"]
    again = campaign(FRAGILE, PLAN, out)
    assert (again.resumed, again.flown) == (5, 0)
    assert set(again.failure_files) == set(full.failure_files)


def test_results_of_another_plan_are_not_mixed(tmp_path):
    campaign(TREE, PLAN, tmp_path / "out")
    other = write_plan(tmp_path, extra="  - no_collision\n")
    with pytest.raises(LoadError) as ei:
        campaign(TREE, other, tmp_path / "out")
    assert "holds results of a different plan" in ei.value.message and "-o" in ei.value.hint


def test_report_has_tables_and_pictures(tmp_path):
    res = campaign(FRAGILE, PLAN, tmp_path / "out", report=True, worst=2)
    md = res.report_path.read_text()
    assert "| surfaces\\_after\\_abort | 0 | 4 | 1 |" in md   # plan text, escaped as Markdown text
    assert "![Pass/fail over fault type x injection](passfail.png)" in md
    assert "## Worst runs" in md and "failures/r00001.yaml" in md
    for png in ("passfail.png", "time_to_surface.png"):
        assert (tmp_path / "out" / png).read_bytes()[:4] == b"\x89PNG"
    worst = sorted(p.name for p in (tmp_path / "out" / "worst").glob("*.png"))
    assert len(worst) == 2 and all(f"worst/{w}" in md for w in worst)
    page = (tmp_path / "out" / "report.html").read_text()
    # rendered from the Markdown (no raw ** or | left), every picture embedded in the one file
    assert page.count("<img") == 4 and page.count('<img src="data:image/png;base64,') == 4
    assert "**" not in page and "<strong>" in page and "<td>surfaces_after_abort</td>" in page
    assert "<code>mini_fragile.xml</code>" in page
    header = (tmp_path / "out" / "runs.csv").read_text().splitlines()[0].split(",")
    assert header[:8] == ["run_id", "key", "seed", "status", "outcome", "passed", "fault", "inject"]
    assert "time_to_surface" in header and "wall_time" in header and "prop.abort_latched" in header


# ---------------------------------------------------------------------------------------
# Dask
# ---------------------------------------------------------------------------------------

def test_dask_local_cluster_gives_the_same_rows_as_local(tmp_path):
    pytest.importorskip("dask.distributed")
    local = campaign(FRAGILE, PLAN, tmp_path / "local", jobs=2)
    dask = campaign(FRAGILE, PLAN, tmp_path / "dask", dask="local:2")
    assert comparable(dask.rows) == comparable(local.rows)
    assert (tmp_path / "dask" / "failures" / "r00001.yaml").read_text() == \
        (tmp_path / "local" / "failures" / "r00001.yaml").read_text().replace(str(tmp_path / "local"),
                                                                              str(tmp_path / "dask"))


# ---------------------------------------------------------------------------------------
# the paper's claim, measured on the shipped trees
# ---------------------------------------------------------------------------------------

EVIDENCE = """\
name: evidence
base: nominal
seed: 1
limits: {sim_time: 2700, wall_time: 60}
faults:
  kinds: [leak, prop_stuck]
  inject: [mid_leg]
properties:
  - surfaces_after_abort: {within: 180}
  - abort_latched
  - no_action_after_abort
"""


def test_paper_tree_passes_where_the_fragile_tree_fails(tmp_path):
    trees = REPO / "trees"
    if not (trees / "auv_mission.xml").is_file() or not (trees / "fragile_mission.xml").is_file():
        pytest.skip("the shipped AUV trees are not there")
    plan = tmp_path / "evidence.yaml"
    plan.write_text(EVIDENCE)
    paper = run_campaign(str(trees / "auv_mission.xml"), str(plan), jobs=2, out=str(tmp_path / "paper"),
                         report=False)
    fragile = run_campaign(str(trees / "fragile_mission.xml"), str(plan), jobs=2, out=str(tmp_path / "fragile"),
                           report=False)
    assert paper.total == 2 and paper.failed == 0, [r["reason"] for r in paper.failures]
    assert fragile.failed == 2
    assert all(r["prop.surfaces_after_abort"] == "fail" for r in fragile.rows)


LOW_BATTERY_PLAN = """\
name: low-battery
base: nominal
seed: 3
limits: {sim_time: 1200, wall_time: 60}
phases:
  survey_start: {when: {message_delivered: continue}, delay: 5}
faults:
  kinds: [low_battery]
  inject: [survey_start]
  params:
    low_battery: {level: 0.1}
properties: [surfaces_after_abort, weight_dropped, abort_latched]
"""


def test_low_battery_that_aborts_is_judged_on_surfacing_and_weight(tmp_path):
    """A battery under the mission's minimum calls for the abort: surfacing and the weight drop
    are checked (they were 'n/a' although the run aborted)."""
    if not (REPO / "trees" / "auv_mission.xml").exists():
        pytest.skip("the AUV mission is not in this checkout")
    plan = tmp_path / "low.yaml"
    plan.write_text(LOW_BATTERY_PLAN)
    res = campaign(str(REPO / "trees" / "auv_mission.xml"), str(plan), tmp_path / "out", plugins=(),
                   default_plugins=True)
    (row,) = res.rows
    assert row["outcome"] == "aborted and surfaced"
    # issue 24: a low battery needs no drop weight (a powered ascent): weight_dropped does not apply
    assert (row["prop.surfaces_after_abort"], row["prop.weight_dropped"], row["prop.abort_latched"]) == (
        "pass", "n/a", "pass")
    assert row["outcome"] == "aborted and surfaced"
