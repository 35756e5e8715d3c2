"""Mission plots: phases from status records, event markers, the figure's panels, PNG/SVG files."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from lxml import etree

from bt_interp.render.plot import (PHASES, Phase, abort_time, build_figure, event_markers, phase_segments,
                                   plot_records, plot_result, plot_trace_file)
from bt_interp.run.runner import RunOptions, RunResult, make_registry, run_file
from bt_interp.core.status import Status
from bt_interp.engine.trace import JsonlTrace, read_jsonl

ROOT = Path(__file__).resolve().parent.parent
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def status(t, path, new, old="IDLE", kind="SubTree", node_id=None):
    name = path.rsplit("/", 1)[-1]
    return {"type": "status", "tick": int(t * 10), "time": t, "path": path, "node_id": node_id or name,
            "name": name, "kind": kind, "old": old, "new": new}


def sim(t, kind, detail="", **data):
    return {"type": "sim", "time": t, "kind": kind, "detail": detail, "data": data}


def synthetic_records() -> list[dict]:
    """A 100 s run: Preparation 0-20, Execution 20-60 (leak at 50), Safety 60-100 (abort, weight drop)."""
    recs = [{"type": "run", "file": "trees/m.xml", "tree": "M", "sim": True, "scenario": "leak", "seed": 1,
             "world": {"ship": [0.0, 0.0], "stand_off": 50.0, "obstacles": [[120.0, 30.0, 8.0]],
                       "anomaly": [150.0, -20.0, 15.0], "waypoints": [[100.0, 0.0], [200.0, 0.0], [200.0, 40.0]]}}]
    recs += [status(0.0, "M/Safety/Safety", "SUCCESS", kind="Control"),
             status(0.0, "M/Safety/Safety/MissionNotAborted", "SUCCESS", kind="Condition"),
             status(0.0, "M/Safety", "SUCCESS"),
             status(0.0, "M/Preparation", "RUNNING"),
             sim(5.0, "message_delivered", "'go' received (wifi)", message="go #1"),
             sim(8.0, "message_lost", "'continue' lost", message="continue #2"),
             sim(10.0, "payload_on", "payload on"),
             status(20.0, "M/Preparation", "SUCCESS", "RUNNING"),
             status(20.0, "M/Execution", "RUNNING"),
             sim(30.0, "waypoint_reached", "survey waypoint 1 reached", index=1, x=100.0, y=0.0),
             sim(40.0, "fault_injected", "obstacle on the path", fault="obstacle", x=160.0, y=5.0, radius=5.0),
             sim(50.0, "fault_injected", "leak", fault="leak", index=0),
             status(60.0, "M/Safety/Safety/MissionNotAborted", "FAILURE", "SUCCESS", kind="Condition"),
             status(60.0, "M/Safety/Safety/Abort/SetMissionAbort", "SUCCESS", kind="Action"),
             status(60.0, "M/Safety", "RUNNING", "SUCCESS"),
             status(60.0, "M/Execution/Survey", "IDLE", "RUNNING", kind="Action"),
             status(60.0, "M/Execution", "IDLE", "RUNNING"),
             sim(60.5, "weight_dropped", "drop weight released"),
             sim(80.0, "fault_cleared", "leak cleared", fault="leak", index=0)]
    for k in range(11):
        t = 10.0 * k
        recs.append({"type": "sample", "tick": k * 100, "t": t, "x": 20.0 * k, "y": 2.0 * k,
                     "depth": min(10.0, t / 2) if t <= 60 else max(0.0, 10.0 - (t - 60) / 3),
                     "altitude": 30.0 - min(10.0, t / 2), "seabed": 40.0 + 0.1 * k})
    recs.sort(key=lambda r: r.get("time", r.get("t", -1.0)))
    recs.append({"type": "summary", "status": "RUNNING", "outcome": "aborted and surfaced", "ticks": 1000,
                 "sim_time": 100.0, "summary": {"distance": 203.0, "waypoints_reached": 1, "faults": ["leak"]},
                 "plugin_errors": []})
    return recs


# ---------------------------------------------------------------------------------------------
# phases and markers
# ---------------------------------------------------------------------------------------------

def test_phases_follow_the_running_phase_nodes_and_safety_overrides():
    segs = phase_segments(synthetic_records())
    assert [(s.phase, s.start, s.end) for s in segs] == [
        ("Preparation", 0.0, 20.0), ("Execution", 20.0, 60.0), ("Safety", 60.0, 100.0)]
    colors = {p.name: p.color for p in PHASES}
    assert all(s.color == colors[s.phase] for s in segs)


def test_an_overriding_phase_wins_while_both_run_and_the_deepest_wins_otherwise():
    recs = [status(0.0, "R/Execution", "RUNNING"), status(0.0, "R/Execution/Survey/Transect", "RUNNING",
                                                            kind="Action"),
            status(5.0, "R/Safety", "RUNNING"), status(8.0, "R/Safety", "SUCCESS", "RUNNING"),
            status(9.0, "R/Execution/Survey/Transect", "SUCCESS", "RUNNING", kind="Action"),
            status(9.0, "R/Execution", "SUCCESS", "RUNNING"),
            {"type": "summary", "sim_time": 12.0}]
    custom = (Phase("Safety", ("safety",), "red", override=True), Phase("Execution", ("execution",), "green"),
              Phase("Transect", ("transect",), "blue"))
    assert [(s.phase, s.start, s.end) for s in phase_segments(recs, custom)] == [
        ("Transect", 0.0, 5.0), ("Safety", 5.0, 8.0), ("Transect", 8.0, 9.0)]


def test_trees_without_phase_names_get_their_subtrees_or_top_level_branches_as_phases():
    subtrees = [status(0.0, "R", "RUNNING", kind="Control"), status(0.0, "R/Alpha", "RUNNING"),
                status(4.0, "R/Alpha", "SUCCESS", "RUNNING"), status(4.0, "R/Beta", "RUNNING"),
                status(7.0, "R/Beta", "FAILURE", "RUNNING"), {"type": "summary", "sim_time": 7.0}]
    segs = phase_segments(subtrees)
    assert [(s.phase, s.start, s.end) for s in segs] == [("Alpha", 0.0, 4.0), ("Beta", 4.0, 7.0)]
    assert segs[0].color != segs[1].color
    branches = [status(0.0, "R", "RUNNING", kind="Control"), status(0.0, "R/Leaf", "SUCCESS", kind="Action"),
                status(0.0, "R/Go", "RUNNING", kind="Control"), status(3.0, "R/Go", "SUCCESS", "RUNNING",
                                                                       kind="Control")]
    assert [(s.phase, s.start, s.end) for s in phase_segments(branches)] == [("Go", 0.0, 3.0)]
    assert phase_segments([{"type": "sample", "t": 0.0}]) == []


def test_event_markers_and_the_abort_come_from_actions_not_conditions_or_composites():
    recs = synthetic_records()
    assert abort_time(recs) == 60.0
    marks = [(m.time, m.lane, m.label, m.kind) for m in event_markers(recs)]
    assert marks == [(5.0, "operator", "go", "message"), (8.0, "operator", "'continue' lost", "lost"),
                     (10.0, "vehicle", "payload on", "milestone"), (30.0, "vehicle", "1", "waypoint"),
                     (40.0, "fault", "obstacle on the path", "fault"), (50.0, "fault", "leak", "fault"),
                     (60.0, "fault", "abort", "abort"), (60.5, "fault", "weight dropped", "weight"),
                     (80.0, "fault", "leak cleared", "cleared")]
    no_abort = [status(0.0, "R/SafeOrAbort", "SUCCESS", kind="Control"),
                status(0.0, "R/SafeOrAbort/MissionNotAborted", "SUCCESS", kind="Condition")]
    assert abort_time(no_abort) is None


# ---------------------------------------------------------------------------------------------
# the figure
# ---------------------------------------------------------------------------------------------

def panels(fig):
    return {ax.get_title(loc="left"): ax for ax in fig.axes if ax.get_title(loc="left")}


def legend_texts(ax) -> list[str]:
    leg = ax.get_legend()
    return [t.get_text() for t in leg.get_texts()] if leg else []


def test_figure_has_the_four_panels_with_titles_legends_and_labels():
    fig = build_figure(synthetic_records())
    p = panels(fig)
    assert set(p) == {"Plan view", "Depth", "Mission phase", "Events"}
    assert fig.get_suptitle() == "m.xml — scenario leak — aborted and surfaced after 1m40s"
    plan = p["Plan view"]
    assert (plan.get_xlabel(), plan.get_ylabel()) == ("east (m)", "north (m)")
    assert plan.get_aspect() == 1.0
    assert legend_texts(plan) == ["waypoints (planned)", "obstacle", "obstacle (injected)", "anomaly",
                                  "stand-off 50 m", "ship", "track: Preparation", "track: Execution",
                                  "track: Safety", "start", "end", "fault", "abort", "weight drop"]
    numbers = [t.get_text() for t in plan.texts]
    assert numbers[:3] == ["1", "2", "3"] and "leak" in numbers
    # east is the horizontal axis: the last sample (x=200 north, y=20 east) is the end marker
    end = next(c for c in plan.collections if c.get_label() == "end")
    assert tuple(end.get_offsets()[0]) == (20.0, 200.0)
    depth = p["Depth"]
    assert depth.yaxis_inverted()
    assert legend_texts(depth) == ["seabed", "depth", "altitude"]
    assert "203 m travelled" in depth.get_title(loc="right") and "1/3 waypoints" in depth.get_title(loc="right")
    phase = p["Mission phase"]
    assert [t.get_text() for t in phase.texts] == ["Preparation", "Execution", "Safety"]
    events = p["Events"]
    assert [t.get_text() for t in events.get_yticklabels()] == ["operator", "vehicle", "faults"]
    labels = [t.get_text() for t in events.texts]
    assert labels == ["go", "payload on", "1", "obstacle on the path", "leak", "abort", "weight dropped",
                      "leak cleared"]  # lost messages get a marker but no label
    assert set(legend_texts(events)) == {"operator message", "message lost", "vehicle step", "waypoint reached",
                                         "fault", "abort", "weight drop", "fault cleared"}


def test_a_trace_without_world_or_samples_still_plots_and_says_what_is_missing():
    recs = [r for r in synthetic_records() if r["type"] in ("status", "summary")]
    fig = build_figure(recs)
    p = panels(fig)
    assert any("no vehicle samples" in t.get_text() for t in p["Depth"].texts)
    assert any("no world or track" in t.get_text() for t in p["Plan view"].texts)
    assert [t.get_text() for t in p["Mission phase"].texts] == ["Preparation", "Execution", "Safety"]
    fig2 = build_figure([])
    assert any("no phases found" in t.get_text() for t in panels(fig2)["Mission phase"].texts)


# ---------------------------------------------------------------------------------------------
# files
# ---------------------------------------------------------------------------------------------

def test_png_and_svg_files_are_written_by_extension(tmp_path):
    recs = synthetic_records()
    png, svg = tmp_path / "run.png", tmp_path / "run.SVG"
    plot_records(recs, str(png))
    plot_records(recs, str(svg))
    assert png.read_bytes()[:8] == PNG_MAGIC and png.stat().st_size > 20_000
    root = etree.parse(str(svg)).getroot()
    assert root.tag == "{http://www.w3.org/2000/svg}svg"


@pytest.mark.parametrize("name", ["run.pdf", "run", "run.png.txt"])
def test_other_extensions_are_a_clear_error_and_write_nothing(tmp_path, name):
    out = tmp_path / name
    with pytest.raises(ValueError, match=r"is not a plot format \(use \.png or \.svg\)"):
        plot_records(synthetic_records(), str(out))
    with pytest.raises(ValueError, match="is not a plot format"):
        plot_trace_file(str(tmp_path / "missing.jsonl"), str(out))  # checked before the trace is read
    assert not out.exists()


def test_plot_trace_file_reads_a_jsonl_trace(tmp_path):
    trace = tmp_path / "t.jsonl"
    with JsonlTrace(str(trace)) as tr:
        for r in synthetic_records():
            tr.record(r)
    out = tmp_path / "t.png"
    plot_trace_file(str(trace), str(out))
    assert out.read_bytes()[:8] == PNG_MAGIC


def test_plot_result_plots_events_and_summary_of_a_run_without_trace(tmp_path):
    events = [{k: v for k, v in r.items() if k != "type"} for r in synthetic_records() if r["type"] == "sim"]
    events.insert(0, {"time": 0.0, "kind": "command", "detail": "go_to(100, 0)",
                      "data": {"command": "go_to", "args": [100.0, 0.0], "kwargs": {}}})
    res = RunResult(status=Status.RUNNING, outcome="aborted and surfaced", ticks=1000, sim_time=100.0,
                    wall_time=0.1, summary={"distance": 203.0}, events=events, aborted=True)
    from bt_interp.render.plot import result_records
    fig = build_figure(result_records(res))
    p = panels(fig)
    assert legend_texts(p["Plan view"]) == ["obstacle (injected)", "commanded goals (no samples)"]
    assert "weight dropped" in [t.get_text() for t in p["Events"].texts]
    assert "aborted and surfaced after 1m40s" in fig.get_suptitle()
    out = tmp_path / "r.svg"
    plot_result(res, str(out))
    assert etree.parse(str(out)).getroot().tag.endswith("svg")


# ---------------------------------------------------------------------------------------------
# real runs
# ---------------------------------------------------------------------------------------------

MINI_TREE = """<root BTCPP_format="4" main_tree_to_execute="Mission">
  <BehaviorTree ID="Mission">
    <Sequence>
      <SubTree ID="Preparation"/>
      <SubTree ID="Execution"/>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Preparation"><Dive depth="5"/></BehaviorTree>
  <BehaviorTree ID="Execution"><Cruise x="80" y="20"/></BehaviorTree>
</root>
"""


def test_a_real_short_simulated_run_plots_its_track_and_phases(tmp_path):
    reg = make_registry(default_plugins=False)

    @reg.action("Dive")
    def dive(vehicle, depth: float):
        vehicle.go_to(40.0, 0.0, depth=depth)
        while abs(vehicle.depth - depth) > 0.5:
            yield
        return True

    @reg.action("Cruise")
    def cruise(vehicle, x: float, y: float):
        vehicle.go_to(x, y, depth=5.0)
        while vehicle.distance_to(x, y) > 2.0:
            yield
        return True

    tree = tmp_path / "mini.xml"
    tree.write_text(MINI_TREE)
    trace = tmp_path / "mini.jsonl"
    result = run_file(RunOptions(file=str(tree), sim=True, scenario="nominal", trace=str(trace),
                                 default_plugins=False, time_limit=600), registry=reg)
    assert result.outcome == "tree returned SUCCESS"  # no finalisation phase: not a "finalised mission"
    recs = read_jsonl(str(trace))
    assert [s.phase for s in phase_segments(recs)] == ["Preparation", "Execution"]
    fig = build_figure(recs)
    plan = panels(fig)["Plan view"]
    assert "track: Execution" in legend_texts(plan) and "ship" in legend_texts(plan)
    out = tmp_path / "mini.png"
    plot_trace_file(str(trace), str(out))
    assert out.read_bytes()[:8] == PNG_MAGIC


@pytest.mark.skipif(not (ROOT / "trees" / "auv_mission.xml").exists() or not (ROOT / "plugins" / "auv.py").exists(),
                    reason="the AUV mission tree and plugins are not in this checkout")
def test_the_leak_mission_shows_the_abort_on_the_track(tmp_path):
    trace = tmp_path / "leak.jsonl"
    reg = make_registry(default_plugins=False, plugins=(str(ROOT / "plugins" / "auv.py"),))
    result = run_file(RunOptions(file=str(ROOT / "trees" / "auv_mission.xml"), sim=True, scenario="leak",
                                 trace=str(trace), default_plugins=False), registry=reg)
    recs = read_jsonl(str(trace))
    phases = [s.phase for s in phase_segments(recs)]
    assert phases[-1] == "Safety" and "Execution" in phases
    kinds = [m.kind for m in event_markers(recs)]
    assert kinds.index("fault") < kinds.index("abort") < kinds.index("weight")
    fig = build_figure(recs)
    assert {"fault", "abort", "weight drop"} <= set(legend_texts(panels(fig)["Plan view"]))
    assert result.aborted
    out = tmp_path / "leak.svg"
    plot_records(recs, str(out))
    assert os.path.getsize(out) > 10_000


@pytest.mark.skipif(not (ROOT / "trees" / "auv_mission.xml").exists() or not (ROOT / "plugins" / "auv.py").exists(),
                    reason="the AUV mission tree and plugins are not in this checkout")
def test_the_nominal_mission_plots_the_replan_and_every_waypoint(tmp_path):
    trace = tmp_path / "nominal.jsonl"
    reg = make_registry(default_plugins=False, plugins=(str(ROOT / "plugins" / "auv.py"),))
    result = run_file(RunOptions(file=str(ROOT / "trees" / "auv_mission.xml"), sim=True, scenario="nominal",
                                 trace=str(trace), default_plugins=False), registry=reg)
    assert result.outcome == "mission finalised" and result.summary["waypoints_reached"] == 13
    recs = read_jsonl(str(trace))
    fig = build_figure(recs)
    p = panels(fig)
    # the header counts what was flown: 5 waypoints of the first plan, then the operator's 8
    assert "13/13 waypoints" in p["Depth"].get_title(loc="right")
    plan = p["Plan view"]
    legend = legend_texts(plan)
    assert "waypoints (planned)" in legend and "waypoints (replanned at 16m52s)" in legend
    assert "waypoints dropped by a replan" in legend
    numbers = [t.get_text() for t in plan.texts if t.get_text().isdigit()]
    assert numbers == [str(i) for i in range(1, 14)]  # each number once, in flying order
    # every waypoint reached has its marker on the events lane, not only the first five
    wp = [m.label for m in event_markers(recs) if m.kind == "waypoint"]
    assert wp == [str(i) for i in range(1, 14)]
    out = tmp_path / "nominal.png"
    plot_records(recs, str(out))
    assert out.read_bytes()[:8] == PNG_MAGIC
