"""The campaign report's worst runs: chosen from the rows, flown again on the campaign's own
(warm) workers, checked against their rows, drawn from the trace of that flight.

The re-flight is what makes the pictures true: a run flown again must be the run in the
table.  These tests fly the small mission of `test_campaign` with a plugin that notes each
flight (its process) in a file, so they can see where the worst runs flew and make a flight
come back different on purpose.
"""

from __future__ import annotations

import re
from pathlib import Path

from bt_interp.campaign import load_plan, run_campaign
from bt_interp.run.runner import RunOptions, run_file
from bt_interp.engine.trace import read_jsonl

DATA = Path(__file__).parent / "data" / "campaign"
PLUGIN = str(DATA / "mini_auv.py")
TREE = str(DATA / "mini_mission.xml")
FRAGILE = str(DATA / "mini_fragile.xml")
PLAN = str(DATA / "mini_plan.yaml")

#: notes every flight (its pid) in `log`; from flight number `limit` + 1 on, the condition fails
FLIGHTS = """\
import os

def register(reg):
    @reg.condition("TestFlights")
    def flights(clock, log: str, limit: int):
        if clock.now() == 0.0:
            with open(log, "a") as fh:          # one line per flight, appended
                fh.write(f"{os.getpid()}\\n")
        with open(log) as fh:
            return sum(1 for _ in fh) <= limit
"""


def noted_tree(tmp_path, limit):
    """The fragile mini mission with TestFlights first in its root Sequence."""
    (tmp_path / "flights.py").write_text(FLIGHTS)
    log = tmp_path / "flights.log"
    tree = tmp_path / "noted.xml"
    tree.write_text(Path(FRAGILE).read_text().replace(
        '<Sequence name="root">', f'<Sequence name="root">\n<TestFlights log="{log}" limit="{limit}"/>', 1))
    return str(tree), (PLUGIN, str(tmp_path / "flights.py")), log


def campaign(tree, out, plugins, **kw):
    return run_campaign(tree, PLAN, out=str(out), plugins=plugins, default_plugins=False, report=True, **kw)


def worst_sections(md):
    """[(run id, heading, picture or the no-picture line)] of the report's worst runs, in order."""
    md = re.sub(r"\\([!-/:-@\[-`{-~])", r"\1", md)     # the report escapes text as Markdown text
    part = md.split("## Worst runs", 1)[1].split("\n## ", 1)[0]
    out = []
    for block in part.split("### ")[1:]:
        head = block.splitlines()[0]
        pic = re.search(r"!\[run (r\d+)\]\((worst/r\d+\.png)\)", block)
        why = re.search(r"\(No picture: (.*)\.\)", block)
        out.append((head.split(":")[0], head, pic.group(2) if pic else f"no picture: {why.group(1)}"))
    return out


def expected_worst(rows, n):
    """The report's order, written out: failed first, then crashed, most failed properties, longest to surface;
    ties in run order."""
    def fails(r):
        return sum(1 for k, v in r.items() if k.startswith("prop.") and v == "fail")
    order = sorted(rows, key=lambda r: (r["passed"], r["status"] == "ok", -fails(r), -(r["time_to_surface"] or 0.0),
                                        r["run_id"]))
    return [r["run_id"] for r in order[:n]]


def records_of(path):
    """A trace's records, without the one field that differs between two flights: wall time."""
    recs = read_jsonl(str(path))
    for r in recs:
        r.pop("wall_time", None)
    return recs


def test_worst_runs_fly_again_on_the_campaigns_warm_worker_and_draw_that_flight(tmp_path):
    tree, plugins, log = noted_tree(tmp_path, limit=1000)
    res = campaign(tree, tmp_path / "out", plugins, worst=3, jobs=1)
    assert (res.total, res.failed) == (5, 4)
    pids = log.read_text().split()
    # five campaign flights and three re-flights, all in the one worker: no pool started for the report
    assert len(pids) == 8 and len(set(pids)) == 1
    md = res.report_path.read_text()
    sections = worst_sections(md)
    assert [s[0] for s in sections] == expected_worst(res.rows, 3)
    plan = load_plan(PLAN)
    specs = {r.run_id: r for r in plan.expand()}
    for rid, head, pic in sections:
        row = next(r for r in res.rows if r["run_id"] == rid)
        assert head == f"{rid}: {row['outcome']} ({'passed' if row['passed'] else 'FAILED'})"
        assert pic == f"worst/{rid}.png"
        assert (tmp_path / "out" / pic).read_bytes()[:4] == b"\x89PNG"
        # the picture's data is that run: its trace is the trace of the run flown on its own
        log.write_text("")
        spec = specs[rid]
        alone = tmp_path / f"{rid}.jsonl"
        ran = run_file(RunOptions(file=tree, plugins=plugins, default_plugins=False, sim=True,
                                  scenario_data=spec.scenario, seed=spec.seed, rate=plan.rate,
                                  trace=str(alone), signals=False, overrun_factor=0.0))
        assert (ran.outcome, ran.ticks) == (row["outcome"], row["ticks"])
        kept = records_of(tmp_path / "out" / "worst" / f"{rid}.jsonl")
        assert kept == records_of(alone) and len(kept) > 50
    page = (tmp_path / "out" / "report.html").read_text()
    assert page.count('<img src="data:image/png;base64,') == 5      # pass/fail, time to surface, 3 worst runs


def test_a_re_flight_that_differs_from_its_row_gets_no_picture(tmp_path):
    # the five campaign flights pass TestFlights; every flight after them fails it at the first tick
    tree, plugins, log = noted_tree(tmp_path, limit=5)
    res = campaign(tree, tmp_path / "out", plugins, worst=2, jobs=2)
    assert (res.total, res.failed) == (5, 4)
    assert len(log.read_text().split()) == 7
    sections = worst_sections(res.report_path.read_text())
    assert [s[0] for s in sections] == expected_worst(res.rows, 2)
    for rid, _, pic in sections:
        row = next(r for r in res.rows if r["run_id"] == rid)
        assert pic.startswith(f"no picture: flown again, the run differed from its row: outcome {row['outcome']} -> "), pic
        # neither a picture nor a replay file that would pass for this run's
        assert not (tmp_path / "out" / "worst" / f"{rid}.png").exists()
        assert not (tmp_path / "out" / "worst" / f"{rid}.jsonl").exists()


#: a plugin that cannot be imported once `broken` exists (a re-flight then crashes before its trace opens)
BREAKS = """\
from pathlib import Path

if Path(__file__).with_name("broken").exists():
    raise RuntimeError("plugin broken since the campaign")

def register(reg):
    pass
"""


def test_a_re_flight_that_crashes_before_its_trace_never_draws_an_earlier_reports_trace(tmp_path):
    (tmp_path / "breaks.py").write_text(BREAKS)
    plugins = (PLUGIN, str(tmp_path / "breaks.py"))
    out = tmp_path / "out"
    first = run_campaign(FRAGILE, PLAN, out=str(out), plugins=plugins, default_plugins=False, report=False)
    rid = expected_worst(first.rows, 1)[0]
    stale = out / "worst" / f"{rid}.jsonl"          # as an earlier report of this folder left it
    stale.parent.mkdir()
    spec = next(r for r in load_plan(PLAN).expand() if r.run_id == rid)
    run_file(RunOptions(file=FRAGILE, plugins=(PLUGIN,), default_plugins=False, sim=True, scenario_data=spec.scenario,
                        seed=spec.seed, trace=str(stale), signals=False, overrun_factor=0.0))
    assert stale.stat().st_size > 0
    (tmp_path / "broken").write_text("")
    # every row is resumed (this process has the plugin already); the report's fresh worker cannot import it
    again = campaign(FRAGILE, out, plugins, worst=1)
    assert (again.resumed, again.flown) == (5, 0)
    [(got, _, pic)] = worst_sections(again.report_path.read_text())
    assert got == rid
    assert pic.startswith("no picture: not re-flown: RuntimeError: plugin broken since the campaign"), pic
    assert not stale.exists() and not stale.with_suffix(".png").exists()


def test_the_pictures_are_written_in_one_pass_with_the_bytes_savefig_writes(tmp_path, monkeypatch):
    # save_png draws once where savefig draws twice (a layout pass, then the picture): same file
    import matplotlib.figure

    from bt_interp.campaign import report
    from bt_interp.render import plot

    tree, plugins, _ = noted_tree(tmp_path, limit=1000)
    res = campaign(tree, tmp_path / "out", plugins, worst=1)
    rows = res.rows
    [(rid, _, pic)] = worst_sections(res.report_path.read_text())
    records = read_jsonl(str(tmp_path / "out" / "worst" / f"{rid}.jsonl"))
    made = {"passfail": lambda out: report.passfail_figure(rows, out),
            "time_to_surface": lambda out: report.tts_figure(rows, out, 60.0),
            "run": lambda out: plot.plot_records(records, str(out))}
    ours = {k: (f(tmp_path / f"{k}.png"), (tmp_path / f"{k}.png").read_bytes())[1] for k, f in made.items()}
    # the same figures through Figure.savefig, as the report wrote them before
    saves = []
    monkeypatch.setattr(plot, "save_png", lambda fig, out, *, dpi=None, metadata=None: (
        saves.append(out), matplotlib.figure.Figure.savefig(fig, out, dpi=dpi or "figure", metadata=metadata)))
    for k, f in made.items():
        f(tmp_path / f"{k}-savefig.png")
        assert (tmp_path / f"{k}-savefig.png").read_bytes() == ours[k], k
    assert len(saves) == 3 and ours["run"][:4] == b"\x89PNG" and len(ours["run"]) > 20_000
    # a matplotlibrc's savefig settings are savefig's to apply: the one pass steps aside
    monkeypatch.undo()
    import matplotlib as mpl
    with mpl.rc_context({"savefig.facecolor": "#ffee00", "savefig.dpi": 72}):
        made["passfail"](tmp_path / "yellow.png")
        fig = report._figure(4, 3)
        fig.add_subplot().plot([0, 1], [1, 0])
        fig.savefig(tmp_path / "yellow-savefig.png")
        report.save_png(fig, tmp_path / "yellow-ours.png")
    assert (tmp_path / "yellow-ours.png").read_bytes() == (tmp_path / "yellow-savefig.png").read_bytes()
    assert (tmp_path / "yellow.png").read_bytes() != ours["passfail"]


def test_pictures_drawn_side_by_side_are_the_bytes_drawn_here(tmp_path, monkeypatch):
    """With two cores or more the worst runs are drawn at once, each in a child of the coordinator
    (`report._Drawers`): the same files as drawing them one after another in this process."""
    import os

    from bt_interp.campaign import report
    from bt_interp.render.plot import plot_trace_file
    if not report._Drawers.usable(2):
        import pytest
        pytest.skip("pictures are drawn side by side on Linux only")
    pids = tmp_path / "drew.pids"
    draw = report._draw

    def noting(trace, png):
        with open(pids, "a") as fh:
            fh.write(f"{os.getpid()}\n")
        return draw(trace, png)
    monkeypatch.setattr(report, "_draw", noting)
    monkeypatch.setattr(report.os, "cpu_count", lambda: 2)
    tree, plugins, _ = noted_tree(tmp_path, limit=1000)
    res = campaign(tree, tmp_path / "out", plugins, worst=3, jobs=2)
    sections = worst_sections(res.report_path.read_text())
    assert [s[2] for s in sections] == [f"worst/{rid}.png" for rid in expected_worst(res.rows, 3)]
    drew = pids.read_text().split()
    assert len(drew) == 3 and len(set(drew)) == 3 and str(os.getpid()) not in drew
    for rid, _, pic in sections:
        here = tmp_path / f"{rid}-here.png"
        plot_trace_file(str(tmp_path / "out" / "worst" / f"{rid}.jsonl"), str(here))
        assert (tmp_path / "out" / pic).read_bytes() == here.read_bytes(), rid


def test_a_picture_that_fails_or_dies_in_its_child_says_so(tmp_path, monkeypatch):
    import os

    from bt_interp.campaign import report
    from bt_interp.render import plot
    if not report._Drawers.usable(2):
        import pytest
        pytest.skip("pictures are drawn side by side on Linux only")
    trace = tmp_path / "t.jsonl"
    trace.write_text("")
    drawers = report._Drawers(2)

    def fails(trace, out):
        open(out, "wb").write(b"half")          # a partial file must not stay behind
        raise ValueError("no")
    monkeypatch.setattr(plot, "plot_trace_file", fails)
    drawers.start("r1", trace, tmp_path / "r1.png")
    monkeypatch.setattr(plot, "plot_trace_file", lambda trace, out: os._exit(3))
    drawers.start("r2", trace, tmp_path / "r2.png")
    assert drawers.finish() == {"r1": (None, "no picture: ValueError"),
                                "r2": (None, "no picture: the drawing process died (exit code 3)")}
    assert not (tmp_path / "r1.png").exists()


def test_an_interrupted_report_leaves_no_drawing_child(tmp_path, monkeypatch):
    import os

    from bt_interp.campaign import report
    if not report._Drawers.usable(2):
        import pytest
        pytest.skip("pictures are drawn side by side on Linux only")
    r, w = os.pipe()
    monkeypatch.setattr(report, "_draw", lambda trace, png: (os.read(r, 1), (None, ""))[1])  # blocks
    drawers = report._Drawers(2)
    drawers.start("r1", tmp_path / "t.jsonl", tmp_path / "r1.png")
    [(pid, *_)] = drawers.running
    drawers.abandon()
    os.close(r)
    os.close(w)
    assert drawers.running == []
    try:
        os.kill(pid, 0)
        alive = True
    except ProcessLookupError:
        alive = False
    assert not alive                            # killed and reaped


# -- units: each column's from the one table (issue 28 item 8) -----------------------------------
def test_every_measure_column_has_its_unit_or_is_a_count():
    from bt_interp.campaign.results import FIXED_TAIL, HARM_COLS, TRUTH_COLS, UNITS
    counts = {"collisions", "seabed_contacts", "surfaced_under_ship", "waypoints_reached", "waypoints_believed",
              "waypoints_missed"}
    assert set(FIXED_TAIL) | set(HARM_COLS) | set(TRUTH_COLS) <= set(UNITS) | counts
    assert not counts & set(UNITS)
    assert (UNITS["max_depth_excess"], UNITS["abort_latency_ticks"], UNITS["time_in_unsafe_state"],
            UNITS["nav_error_max"]) == ("m", "ticks", "s", "m")


def report_md(tree, out):
    from click.testing import CliRunner
    from bt_interp.cli import main
    r = CliRunner().invoke(main, ["campaign", tree, "--plan", PLAN, "-o", str(out), "--plugin", PLUGIN,
                                  "--no-default-plugins"])
    assert r.exit_code in (0, 1), r.output
    return re.sub(r"\\([!-/:-@\[-`{-~])", r"\1", (out / "report.md").read_text())


def test_the_report_writes_each_value_with_its_columns_unit(tmp_path):
    md = report_md(TREE, tmp_path / "good")           # its leak runs abort: abort latencies
    worst = md.split("## Worst runs", 1)[1].split("\n## ", 1)[0]
    lines = [line for line in worst.splitlines() if line.startswith("fault=")]
    assert lines, worst
    for line in lines:
        cells = dict(kv.split("=", 1) for kv in line.split(";")[0].split(", "))
        assert re.fullmatch(r"\d+", cells["collisions"]) and re.fullmatch(r"\d+", cells["seabed_contacts"]), line
        assert re.fullmatch(r"[\d.e+-]+ m", cells["max_depth_excess"]), line
        assert re.fullmatch(r"[\d.e+-]+ s", cells["time_in_unsafe_state"]), line
        if "abort_latency_ticks" in cells:
            assert re.fullmatch(r"1 tick|\d+ ticks", cells["abort_latency_ticks"]), line
            assert re.fullmatch(r"[\d.e+-]+ s", cells["abort_latency"]), line
        assert re.fullmatch(r"[\d.e+-]+ s|[a-z_]+", cells["inject"]), line
    assert "abort_latency_ticks=" in worst, worst
    md = report_md(FRAGILE, tmp_path / "bad")
    failing = md.split("## Failing runs", 1)[1]
    head = next(line for line in failing.splitlines() if line.startswith("| run |"))
    row = next(line for line in failing.splitlines() if line.startswith("| r0"))
    cells = dict(zip([c.strip() for c in head.strip("|").split("|")], [c.strip() for c in row.strip("|").split("|")]))
    assert re.fullmatch(r"\d+", cells["collisions"]) and cells["max_depth_excess"].endswith(" m"), cells
    assert cells["time_in_unsafe_state"].endswith(" s"), cells
