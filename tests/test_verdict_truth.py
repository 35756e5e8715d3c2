"""Truth in the verdict (issue 24, item 2) and a safe abort's own exit code (issue 28, item 11).

The tree moves on when the vehicle believes it is at a waypoint; the simulator measures the
survey at the true position (`bt_interp/backends/sim/truth.py`), and the outcome, the summary,
`--json`, the trace's summary (`btrun replay`) and campaign rows say what it measured.
`scenarios/nav_drift.yaml` is the issue's reproduction: the nominal survey on dead reckoning that
drifts 0.5 % of the distance travelled; the summary used to say "waypoints visited: 12" and
"nav_error: 0.0" (read after the surface fix), while the true count is 1 of 12.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner

from bt_interp.backends.sim import Simulator, load_scenario
from bt_interp.backends.sim.truth import TruthMeter
from bt_interp.campaign import run_campaign
from bt_interp.campaign.properties import BUILTIN, RunRecord, check
from bt_interp.cli import main
from bt_interp.render.narrative import summary_lines
from bt_interp.run.runner import RunOptions, run_file
from bt_interp.engine.trace import read_jsonl
from bt_interp.run.verdict import exit_code, judge, missed_waypoints

REPO = Path(__file__).resolve().parent.parent
AUV = "trees/auv_mission.xml"
GENERAL = "trees/general_mission.xml"
PLUGIN = ["--no-default-plugins", "--plugin", "plugins/auv.py"]

DRIFT_SUMMARY = [
    "outcome: mission finalised, 11 of 12 waypoints missed  (root SUCCESS)",
    "distance: 3470 m   waypoints reached: 1 (believed: 12)   battery: 86%",
    "waypoints missed: 11 of 12, by up to 12.9 m (tolerance 1.5 m)",
    "navigation error: up to 17.0 m at a waypoint, 17.1 m at the end (before any surface fix)",
    "off the planned track: up to 18.1 m",
    "faults seen: none",
]


def summary_block(output: str) -> list[str]:
    """The summary lines of a run's output, without the timing line (wall time varies)."""
    lines = output.splitlines()
    start = max(i for i, line in enumerate(lines) if line.startswith("outcome: "))
    return [line for line in lines[start:] if not line.startswith("simulated time:")]


# ---- the command line: text, --json, the trace and its replay --------------------------------
def test_drift_text_summary_says_what_the_true_position_reached_and_exits_5():
    r = CliRunner().invoke(main, [AUV, "--sim", "--scenario", "nav_drift", "-q", *PLUGIN])
    assert r.exit_code == 5, r.output
    assert summary_block(r.output) == DRIFT_SUMMARY
    assert "waypoints visited" not in r.output and "nav_error: 0.0" not in r.output


def test_drift_narrative_names_each_missed_waypoint():
    r = CliRunner().invoke(main, [AUV, "--sim", "--scenario", "nav_drift", *PLUGIN])
    missed = [line.split(".", 1)[1].strip() for line in r.output.splitlines() if "[waypoint_missed]" in line]
    assert len(missed) == 11
    assert missed[0] == ("9m21.9s  [waypoint_missed] survey waypoint 2 missed: the vehicle believed it was there, "
                         "it passed 2.7 m from it (tolerance 1.5 m, navigation error 3.3 m)")
    reached = [line for line in r.output.splitlines() if "[waypoint_reached]" in line]
    assert len(reached) == 1 and reached[0].endswith("[waypoint_reached] survey waypoint 1 reached")


@pytest.mark.parametrize("tree", [AUV, GENERAL])
def test_drift_json_reports_the_measures_and_the_belief(tree):
    r = CliRunner().invoke(main, [tree, "--sim", "--scenario", "nav_drift", "--json", *PLUGIN])
    assert r.exit_code == 5
    data = json.loads(r.stdout)
    assert data["outcome"] == "mission finalised, 11 of 12 waypoints missed" and data["status"] == "SUCCESS"
    s = data["summary"]
    assert (s["waypoints_reached"], s["waypoints_believed"], s["waypoints_passed"], s["waypoints_missed"]) == \
        (1, 12, 12, 11)
    assert s["waypoint_tolerance"] == 1.5
    log = s["waypoint_log"]
    assert [w["n"] for w in log] == list(range(1, 13))
    assert [w["reached"] for w in log] == [True] + [False] * 11
    assert all(w["miss"] <= 1.5 for w in log if w["reached"]) and all(w["miss"] > 1.5 for w in log[1:])
    assert s["waypoint_miss_max"] == max(w["miss"] for w in log) and s["waypoint_miss_max"] > 12.0
    assert s["nav_error_max"] == max(w["nav_error"] for w in log) and s["nav_error_max"] > 16.0
    # the error the vehicle carried up, not the 0.0 the surface GPS fix left
    assert s["nav_error_end"] > 16.0 and s["at_surface"]
    assert s["track_error_max"] > 10.0
    assert "nav_error" not in s


def test_replay_prints_the_runs_verdict_and_the_trace_summary_holds_the_measures(tmp_path):
    trace = tmp_path / "drift.jsonl"
    live = CliRunner().invoke(main, [AUV, "--sim", "--scenario", "nav_drift", "--trace", str(trace), *PLUGIN])
    assert live.exit_code == 5
    rep = CliRunner().invoke(main, ["replay", str(trace)])
    assert rep.exit_code == 0                  # the trace was read; the verdict is in what it prints
    assert rep.output.splitlines()[1:] == live.output.splitlines()
    assert summary_block(rep.output) == DRIFT_SUMMARY
    summ = read_jsonl(str(trace))[-1]
    assert summ["type"] == "summary" and summ["outcome"] == "mission finalised, 11 of 12 waypoints missed"
    assert (summ["summary"]["waypoints_reached"], summ["summary"]["waypoints_believed"]) == (1, 12)
    kinds = [r.get("kind") for r in read_jsonl(str(trace)) if r["type"] == "sim"]
    assert kinds.count("waypoint_missed") == 11 and kinds.count("waypoint_reached") == 1


def test_ideal_navigation_keeps_the_verdicts_and_both_figures_agree():
    r = CliRunner().invoke(main, [AUV, "--sim", "-q", "--json", *PLUGIN])
    assert r.exit_code == 0
    data = json.loads(r.stdout)
    s = data["summary"]
    assert data["outcome"] == "mission finalised"
    # 5 waypoints of the first plan, then the operator's 8
    assert (s["waypoints_reached"], s["waypoints_believed"], s["waypoints_missed"]) == (13, 13, 0)
    assert s["nav_error_max"] == 0.0 and s["nav_error_end"] == 0.0
    text = CliRunner().invoke(main, [AUV, "--sim", "-q", *PLUGIN]).output
    assert "distance: 2770 m   waypoints reached: 13 (believed: 13)   battery: 88%" in text
    assert "waypoints missed" not in text and "navigation error" not in text


def test_the_autonomys_proposal_is_the_plan_the_true_count_follows():
    # replan.yaml: an operator update, then the on-board autonomy's re-survey of an anomaly; the
    # tree believes 15 waypoints, and the simulator measures the same 15 at the true position
    r = run_file(RunOptions(file=AUV, sim=True, scenario="replan", signals=False))
    s = r.summary
    assert r.outcome == "mission finalised"
    assert (s["waypoints_reached"], s["waypoints_believed"], s["waypoints_missed"]) == (15, 15, 0)


def test_a_small_drift_misses_at_the_mission_tolerance_and_a_wider_tolerance_reaches():
    data = load_scenario("nav_drift").as_dict()
    data["sensing"]["navigation"]["drift"] = 0.001
    tight = run_file(RunOptions(file=AUV, sim=True, scenario_data=data, signals=False))
    n = tight.summary["waypoints_missed"]
    assert 0 < n < 12 and tight.outcome == f"mission finalised, {n} of 12 waypoints missed"
    assert tight.exit_code == 5
    data["mission"]["waypoint_tolerance"] = 6.0     # wider than the drift ever grows
    wide = run_file(RunOptions(file=AUV, sim=True, scenario_data=data, signals=False))
    assert wide.outcome == "mission finalised" and wide.exit_code == 0
    assert (wide.summary["waypoints_reached"], wide.summary["waypoints_believed"]) == (12, 12)


def test_an_aborted_run_counts_the_waypoints_it_flew():
    r = CliRunner().invoke(main, [AUV, "--sim", "--scenario", "leak", "--json", *PLUGIN])
    s = json.loads(r.stdout)["summary"]
    assert r.exit_code == 4
    assert (s["waypoints_reached"], s["waypoints_believed"], s["waypoints_missed"]) == (2, 2, 0)


# ---- the measure itself -----------------------------------------------------------------------
class Events(list):
    def __call__(self, kind, detail, **data):
        self.append((kind, detail, data))


def fly_line(meter, points, err=(0.0, 0.0), goal=None):
    for x, y in points:
        meter.step(x, y, err[0], err[1], goal)


def test_meter_ideal_navigation_reaches_when_it_passes():
    ev = Events()
    m = TruthMeter([(10.0, 0.0), (10.0, 10.0)], 1.5, ev)
    fly_line(m, [(float(x), 0.0) for x in range(0, 11)])
    assert (m.reached, m.passed, m.missed) == (1, 1, 0)
    assert ev == [("waypoint_reached", "survey waypoint 1 reached", {"index": 1, "x": 10.0, "y": 0.0})]
    assert m.log == [{"n": 1, "x": 10.0, "y": 0.0, "miss": 1.0, "nav_error": 0.0, "reached": True}]


def test_meter_a_belief_offset_misses_and_says_by_how_much():
    ev = Events()
    m = TruthMeter([(10.0, 0.0), (10.0, 20.0)], 1.5, ev)
    # the vehicle believes it is 3 m north of where it is: it passes the waypoint 3 m to its south
    fly_line(m, [(float(x), -3.0) for x in range(0, 11)], err=(0.0, 3.0))
    assert (m.reached, m.passed) == (0, 1)
    fly_line(m, [(10.0, -2.5), (10.0, -2.0)], err=(0.0, 3.0))   # the way carries it closer...
    assert m.missed == 0 and ev == []
    fly_line(m, [(10.0, -2.6)], err=(0.0, 3.0))                 # ...then away: judged
    assert m.missed == 1 and ev[-1][0] == "waypoint_missed"
    assert ev[-1][1] == ("survey waypoint 1 missed: the vehicle believed it was there, it passed 2.0 m from it "
                         "(tolerance 1.5 m, navigation error 3.0 m)")
    s = m.summary()
    assert (s["waypoints_reached"], s["waypoints_passed"], s["waypoints_missed"]) == (0, 1, 1)
    assert s["waypoint_miss_max"] == 2.0 and s["nav_error_max"] == 3.0


def test_meter_the_way_carried_on_after_the_belief_passed_still_reaches():
    ev = Events()
    m = TruthMeter([(10.0, 0.0)], 1.5, ev)
    # believed 1 m ahead of the truth: the tree moves on at true x = 7.6, the way carries it to 9
    fly_line(m, [(x / 10, 0.0) for x in range(0, 91)], err=(1.0, 0.0))
    assert (m.reached, m.passed, m.missed) == (1, 1, 0)
    assert [e[0] for e in ev] == ["waypoint_reached"] and m.log[0]["reached"] and m.log[0]["miss"] == 1.5


def test_meter_a_waypoint_still_pending_at_the_end_counts_as_missed():
    m = TruthMeter([(10.0, 0.0)], 1.5, Events())
    fly_line(m, [(x / 10, 0.0) for x in range(0, 76)], err=(2.5, 0.0))    # believed there at true x = 7.5
    assert m.passed == 1 and m.summary()["waypoints_missed"] == 1 and m.summary()["waypoints_reached"] == 0


def test_meter_track_error_is_the_distance_from_the_leg_being_flown():
    m = TruthMeter([(0.0, 0.0), (100.0, 0.0)], 1.5, Events())
    fly_line(m, [(0.0, 0.0)], goal=(0.0, 0.0))                 # the first waypoint: no leg yet
    assert m.summary()["track_error_max"] is None
    fly_line(m, [(50.0, 4.0), (70.0, -6.0)], goal=(100.0, 0.0))
    fly_line(m, [(80.0, 30.0)], goal=(80.0, 30.0))           # a detour: not steering for the leg's end
    assert m.summary()["track_error_max"] == 6.0


def test_meter_end_error_is_the_one_before_the_surface_fix_and_a_replan_starts_a_new_plan():
    m = TruthMeter([(10.0, 0.0), (20.0, 0.0)], 1.5, Events())
    m.step(0.0, 0.0, 3.0, 4.0, None)
    m.step(0.0, 0.0, 0.0, 0.0, None)          # the GPS fix
    assert m.summary()["nav_error_end"] == 5.0
    m.replan([(0.0, 5.0)])
    m.step(0.0, 5.0, 0.0, 0.0, None)
    assert m.summary()["waypoints_reached"] == 1 and m.log[-1]["x"] == 0.0 and m.log[-1]["y"] == 5.0


def test_the_simulator_counts_what_the_meter_measures():
    sim = Simulator(load_scenario("nav_drift"))
    assert sim.waypoints_reached == 0 and sim.summary()["waypoints_reached"] == 0
    assert sim.summary()["nav_error_end"] == 0.0


# ---- the verdict and the exit codes ---------------------------------------------------------
def test_verdict_words_and_exit_codes():
    s = {"waypoints_reached": 1, "waypoints_passed": 12, "waypoints_believed": 12, "waypoints_missed": 11}
    assert judge("mission finalised", s) == "mission finalised, 11 of 12 waypoints missed"
    assert judge("mission finalised with harm", s) == "mission finalised with harm, 11 of 12 waypoints missed"
    assert judge("aborted and surfaced", s) == "aborted and surfaced"      # the abort is judged as such
    ok = dict(s, waypoints_reached=12, waypoints_missed=0)
    assert judge("mission finalised", ok) == "mission finalised"
    # a tree that moves on by a wider tolerance than the mission's runs ahead of the simulator's
    # count: every waypoint it believes it visited and that was not reached is missed
    ahead = {"waypoints_reached": 0, "waypoints_passed": 0, "waypoints_believed": 12, "waypoints_missed": 0}
    assert missed_waypoints(ahead) == (12, 12)
    assert missed_waypoints({"waypoints_believed": 12}) is None          # no true position: not measured
    assert missed_waypoints({"waypoints_reached": 0, "waypoints_missed": 0, "waypoints_passed": 0}) is None
    assert [exit_code(o) for o in ("mission finalised", "tree returned SUCCESS", "tree returned FAILURE",
                                   "timed out", "tick limit", "aborted", "aborted and surfaced",
                                   "mission finalised with harm", "mission finalised, 11 of 12 waypoints missed",
                                   "interrupted")] == [0, 0, 1, 1, 1, 1, 4, 5, 5, 1]
    assert exit_code("aborted and surfaced", "SIGTERM") == 143


def test_an_abort_below_the_surface_is_not_a_safe_abort(tmp_path):
    # the same latch, two endings: at the surface (4) and held at depth (1)
    tree = tmp_path / "t.xml"
    tree.write_text('<root BTCPP_format="4"><BehaviorTree ID="T">'
                    '<SetBlackboard output_key="mission_aborted" value="true"/></BehaviorTree></root>')
    data = yaml.safe_load((REPO / "scenarios" / "nominal.yaml").read_text())
    up = tmp_path / "up.yaml"
    up.write_text(yaml.safe_dump(data))
    data["vehicle"]["start"]["depth"] = 10
    down = tmp_path / "down.yaml"
    down.write_text(yaml.safe_dump(data))
    r = CliRunner().invoke(main, [str(tree), "--sim", "--scenario", str(up), "-q", "--no-default-plugins"])
    assert r.exit_code == 4 and "outcome: aborted and surfaced  (root SUCCESS)" in r.output
    r = CliRunner().invoke(main, [str(tree), "--sim", "--scenario", str(down), "-q", "--no-default-plugins"])
    assert r.exit_code == 1 and "outcome: aborted  (root SUCCESS)" in r.output


def test_a_tree_failure_still_exits_1(tmp_path):
    tree = tmp_path / "t.xml"
    tree.write_text('<root BTCPP_format="4"><BehaviorTree ID="T"><AlwaysFailure/></BehaviorTree></root>')
    r = CliRunner().invoke(main, [str(tree), "--sim", "-q", "--no-default-plugins"])
    assert r.exit_code == 1 and "outcome: tree returned FAILURE" in r.output


def test_a_backend_without_the_true_position_says_the_belief_is_not_measured():
    lines = summary_lines({"outcome": "mission finalised", "status": "SUCCESS", "ticks": 10, "sim_time": 5.0,
                           "wall_time": None, "mission": True,
                           "summary": {"distance": 100.0, "battery": 0.5, "waypoints_believed": 4, "faults": []}})
    assert "distance: 100 m   waypoints believed: 4 (not measured at the true position)   battery: 50%" in lines


# ---- campaigns: the property and the row -------------------------------------------------------
def record(summary, outcome="mission finalised"):
    return RunRecord(params={}, seed=1, scenario={}, outcome=outcome, sim_time=100.0, ticks=1000, summary=summary)


def test_the_waypoints_reached_property():
    def verdict(summary):
        return check(record(summary), [("waypoints_reached", {})], BUILTIN)["waypoints_reached"]
    drift = {"waypoints_reached": 1, "waypoints_passed": 12, "waypoints_believed": 12, "waypoints_missed": 11,
             "waypoint_miss_max": 12.93, "waypoint_tolerance": 1.5}
    assert verdict(drift) == ("fail", "11 of 12 waypoints missed at the true position, by up to 12.9 m "
                                      "(tolerance 1.5 m)")
    assert verdict(dict(drift, waypoints_reached=12, waypoints_missed=0)) == \
        ("pass", "12 of 12 waypoints reached at the true position")
    assert verdict({"waypoints_reached": 0, "waypoints_passed": 0, "waypoints_missed": 0}) == ("n/a", "")
    # unknown is not safe: a summary without the measure fails
    assert verdict({"waypoints_believed": 12}) == \
        ("fail", "not measured: the run's summary has no waypoints reached at the true position")


def test_a_campaign_row_carries_the_measures_and_the_property_fails_the_drift(tmp_path):
    plan = {"name": "drift", "base": "nav_drift", "seed": 3,
            "limits": {"sim_time": 5400, "wall_time": 120},
            "grid": {"sensing.navigation.drift": [0.0, 0.005]},
            "properties": ["waypoints_reached", "finalises_without_fault", "flies_the_rows"]}
    p = tmp_path / "plan.yaml"
    p.write_text(yaml.safe_dump(plan))
    # a property of the user's own sees the true position too (the record's samples), not the
    # estimate the vehicle steers by (its believed track bows up to 8 m off a row after each turn:
    # it steers for the point, not the line; the true one drifts farther)
    (tmp_path / "props.py").write_text(
        "from bt_interp.campaign import run_property\n\n"
        "@run_property('flies_the_rows')\n"
        "def flies_the_rows(run):\n"
        "    rows = (-100, -60, -20, 20, 60, 100)\n"
        "    off = max(min(abs(s['y'] - r) for r in rows) for s in run.samples\n"
        "              if 150 < s['x'] < 550 and s['depth'] > 5)\n"
        "    return off < 12.0, f'{off:.0f} m off the rows'\n")
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["campaign", AUV, "--plan", str(p), "-o", str(out), "-j", "2", *PLUGIN,
                                  "--plugin", str(tmp_path / "props.py")])
    assert r.exit_code == 1, r.output
    assert "| waypoints\\_reached | 1 | 1 | 0 |" in (out / "report.md").read_text()   # Markdown-escaped (issue 25)
    with open(out / "runs.csv", newline="") as fh:
        rows = {float(row["sensing.navigation.drift"]): row for row in csv.DictReader(fh)}
    ideal, drift = rows[0.0], rows[0.005]
    assert ideal["prop.waypoints_reached"] == "pass" and ideal["outcome"] == "mission finalised"
    assert ideal["prop.flies_the_rows"] == "pass" and drift["prop.flies_the_rows"] == "fail"
    assert "flies_the_rows: 18 m off the rows" in drift["reason"]
    assert (ideal["waypoints_reached"], ideal["waypoints_believed"], ideal["waypoints_missed"]) == ("12", "12", "0")
    assert drift["prop.waypoints_reached"] == "fail" and drift["prop.finalises_without_fault"] == "fail"
    assert drift["outcome"] == "mission finalised, 11 of 12 waypoints missed"
    assert (drift["waypoints_reached"], drift["waypoints_believed"], drift["waypoints_missed"]) == ("1", "12", "11")
    assert "waypoints_reached: 11 of 12 waypoints missed at the true position, by up to 12.9 m (tolerance 1.5 m)" \
        in drift["reason"]
    for col in ("waypoint_miss_max", "nav_error_max", "nav_error_end", "track_error_max"):
        assert float(drift[col]) > 10.0, col
    assert float(ideal["nav_error_end"]) == 0.0 and math.isfinite(float(ideal["track_error_max"]))


@pytest.mark.parametrize("field,value", [("waypoint_miss_max", "far"), ("waypoints_missed", True),
                                         ("nav_error_end", [1]), ("battery", "full")])
def test_a_trace_whose_summary_figures_are_not_numbers_is_refused_where_it_says_so(tmp_path, field, value):
    trace = tmp_path / "t.jsonl"
    summary = {"distance": 10.0, "waypoints_reached": 1, "waypoints_missed": 1, "waypoint_miss_max": 3.0,
               "battery": 0.5, field: value}
    trace.write_text(json.dumps({"type": "run", "file": "x.xml", "tree": "T", "sim": True}) + "\n"
                     + json.dumps({"type": "summary", "status": "SUCCESS", "outcome": "mission finalised",
                                   "ticks": 1, "sim_time": 1.0, "mission": True, "summary": summary}) + "\n")
    r = CliRunner().invoke(main, ["replay", str(trace)])
    assert r.exit_code == 2 and "Traceback" not in r.output
    assert f"{trace}:2:1: error: 'summary' record: \"summary.{field}\" must be a number or null" in r.output


def test_a_tree_that_moves_on_by_a_wider_tolerance_than_the_missions_is_judged_at_the_missions(tmp_path):
    # the tree believes a waypoint visited at 6 m; the mission's tolerance is 1.5 m: the
    # simulator's meter waits at the first waypoint, and the verdict counts every waypoint the
    # tree believed and the meter never saw reached as missed (ideal navigation: no drift at all)
    import shutil
    shutil.copytree(REPO / "trees", tmp_path / "trees")
    wide = tmp_path / "trees" / "wide.xml"
    wide.write_text('<root BTCPP_format="4" main_tree_to_execute="Wide"><include path="auv_mission.xml"/>'
                    '<BehaviorTree ID="Wide"><Sequence>'
                    '<SetBlackboard output_key="waypoint_tolerance" value="6"/>'
                    '<SubTree ID="AUVMission" _autoremap="true"/></Sequence></BehaviorTree></root>')
    r = CliRunner().invoke(main, [str(wide), "--sim", "-q", *PLUGIN])
    assert r.exit_code == 5, r.output
    block = summary_block(r.output)
    assert block[0] == "outcome: mission finalised, 12 of 12 waypoints missed  (root SUCCESS)"
    assert block[1].endswith("waypoints reached: 0 (believed: 12)   battery: 86%")
    assert block[2] == "waypoints missed: 12 of 12 (tolerance 1.5 m)"


def test_docs_show_what_the_drift_run_prints():
    text = (REPO / "docs" / "auv-mission.md").read_text(encoding="utf-8")
    block = text.split("reckoning that drifts by 0.5 % of the distance travelled, ends\n\n```\n", 1)[1].split("```")[0]
    assert block.splitlines() == [line for line in DRIFT_SUMMARY if not line.startswith("faults seen")]
