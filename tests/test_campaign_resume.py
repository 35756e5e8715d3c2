"""Campaign resume keyed by content: a row is reused only when everything that decides it is the same.

Flies the mini mission of `tests/data/campaign` (5 runs of a few hundredths of a second each).
"""

from __future__ import annotations

import csv
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from bt_interp.campaign import run_campaign
from bt_interp.cli import main
from bt_interp.core.errors import LoadError

DATA = Path(__file__).parent / "data" / "campaign"
PLUGIN = str(DATA / "mini_auv.py")
TREE = str(DATA / "mini_mission.xml")
FRAGILE = str(DATA / "mini_fragile.xml")
PLAN = str(DATA / "mini_plan.yaml")


def campaign(tree, plan, out, **kw):
    kw.setdefault("plugins", (PLUGIN,))
    kw.setdefault("default_plugins", False)
    kw.setdefault("report", False)
    kw.setdefault("include_roots", (str(DATA),))   # plans in tmp_path name bases under tests/data
    return run_campaign(tree, plan, out=str(out), **kw)


def comparable(rows):
    return [{k: v for k, v in r.items() if k not in ("wall_time", "row_digest")} for r in rows]


def csv_rows(out):
    with open(Path(out) / "runs.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def test_other_tree_in_the_same_folder_is_flown_not_reused(tmp_path):
    out = tmp_path / "results"
    good = campaign(TREE, PLAN, out)
    assert good.failed == 0 and good.flown == 5
    bad = campaign(FRAGILE, PLAN, out)
    assert (bad.resumed, bad.flown, bad.failed) == (0, 5, 4)
    (why, n), = bad.stale.items()
    assert n == 5 and why.startswith("the tree or a file it includes (tree hash ")
    alone = campaign(FRAGILE, PLAN, tmp_path / "alone")
    assert comparable(bad.rows) == comparable(alone.rows)
    # the file holds the fragile tree's rows only, each stamped with its hashes
    rows = csv_rows(out)
    assert len(rows) == 5 and {r["tree_hash"] for r in rows} == {bad.keys.tree[:16]}
    assert sum(r["passed"] == "False" for r in rows) == 4
    # and back: the paper's tree again passes everything, and no failure file is left over
    again = campaign(TREE, PLAN, out)
    assert (again.flown, again.failed) == (5, 0)
    assert not list((out / "failures").glob("r*.yaml"))


def test_same_inputs_reuse_every_row(tmp_path):
    first = campaign(FRAGILE, PLAN, tmp_path / "out")
    again = campaign(FRAGILE, PLAN, tmp_path / "out")
    assert (again.resumed, again.flown, again.stale) == (5, 0, {})
    assert comparable(again.rows) == comparable(first.rows)
    assert set(again.failure_files) == set(first.failure_files)


def copy_mini(tmp_path):
    """The mini tree split over an include, the plugin and the scenario, all in tmp_path."""
    d = tmp_path / "src"
    d.mkdir()
    text = Path(TREE).read_text()
    start, end = text.index('      <Sequence name="Execution">'), text.index("      </Sequence>", text.index('name="Execution"')) + 17
    (d / "legs.xml").write_text('<root BTCPP_format="4">\n  <BehaviorTree ID="Legs">\n'
                                + text[start:end] + "\n  </BehaviorTree>\n</root>\n")
    main_text = text[:start] + '      <SubTree ID="Legs" _autoremap="true"/>' + text[end:]
    (d / "tree.xml").write_text(main_text.replace('<root BTCPP_format="4" main_tree_to_execute="Mission">',
                                                  '<root BTCPP_format="4" main_tree_to_execute="Mission">\n'
                                                  '  <include path="legs.xml"/>'))
    shutil.copy(PLUGIN, d / "plugin.py")
    shutil.copy(DATA / "mini.yaml", d / "mini.yaml")
    shutil.copy(PLAN, d / "plan.yaml")          # its base, mini.yaml, is beside it
    return d


@pytest.mark.parametrize("change,expect", [
    ("include", "the tree or a file it includes"),
    ("plugin", "the plugins' source (plugins hash "),
    ("scenario", "the run's scenario, plan entry or seed"),
    ("plan", "the run's scenario, plan entry or seed"),
])
def test_a_changed_input_flies_every_run_again_and_says_what_changed(tmp_path, change, expect):
    d = copy_mini(tmp_path)
    tree, plan, plugin, out = str(d / "tree.xml"), str(d / "plan.yaml"), str(d / "plugin.py"), tmp_path / "out"
    first = campaign(tree, plan, out, plugins=(plugin,))
    assert first.failed == 0 and first.flown == 5
    if change == "include":                      # the second leg's waypoint index: a different tree
        p = d / "legs.xml"
        p.write_text(p.read_text().replace('index="2"', 'index="1"'))
    elif change == "plugin":
        p = d / "plugin.py"
        p.write_text(p.read_text() + "\n# an edit that changes nothing it does\n")
    elif change == "scenario":
        p = d / "mini.yaml"
        p.write_text(p.read_text().replace("cruise_speed: 1.5", "cruise_speed: 1.4"))
    else:
        p = d / "plan.yaml"
        p.write_text(p.read_text().replace("within: 60", "within: 59"))
    second = campaign(tree, plan, out, plugins=(plugin,))
    assert second.resumed == 0 and second.flown == 5
    (why, n), = second.stale.items()
    assert n == 5 and why.startswith(expect), why


def test_fresh_flies_everything_and_clears_failure_files(tmp_path):
    out = tmp_path / "out"
    campaign(FRAGILE, PLAN, out)
    assert len(list((out / "failures").glob("r*.yaml"))) == 4
    (out / "failures" / "notes.txt").write_text("mine")
    res = campaign(TREE, PLAN, out, fresh=True)
    assert (res.resumed, res.flown, res.stale, res.failed) == (0, 5, {}, 0)
    assert [p.name for p in (out / "failures").iterdir()] == ["notes.txt"]


def test_results_without_content_keys_are_refused_with_a_hint(tmp_path):
    out = tmp_path / "out"
    campaign(TREE, PLAN, out)
    path = out / "runs.csv"
    lines = [line.split(",") for line in path.read_text().splitlines()]
    n = lines[0].index("content_key")
    path.write_text("".join(",".join(cells[:n]) + "\n" for cells in lines))   # as an older bt_interp wrote it
    with pytest.raises(LoadError) as ei:
        campaign(TREE, PLAN, out)
    assert "holds results without content keys" in ei.value.message and "--fresh" in ei.value.hint
    r = CliRunner().invoke(main, ["campaign", FRAGILE, "--plan", PLAN, "-o", str(out), "--plugin", PLUGIN,
                                  "--no-default-plugins"])
    assert r.exit_code == 2 and "holds results without content keys" in r.output and "--fresh" in r.output
    r = CliRunner().invoke(main, ["campaign", FRAGILE, "--plan", PLAN, "-o", str(out), "--plugin", PLUGIN,
                                  "--no-default-plugins", "--fresh"])
    assert r.exit_code == 1 and "5 runs, 1 passed every property, 4 failed" in r.output


def test_cli_names_what_changed_and_the_report_states_the_hashes(tmp_path):
    out = tmp_path / "out"
    args = ["--plan", PLAN, "-o", str(out), "--plugin", PLUGIN, "--no-default-plugins"]
    assert CliRunner().invoke(main, ["campaign", TREE, *args]).exit_code == 0
    r = CliRunner().invoke(main, ["campaign", FRAGILE, *args])
    assert r.exit_code == 1 and "5 runs, 1 passed every property, 4 failed" in r.output
    assert "note: 5 earlier run(s) in" in r.output and "flown again: the tree or a file it includes" in r.output
    md = (out / "report.md").read_text()
    res = run_campaign(FRAGILE, PLAN, out=str(out), plugins=(PLUGIN,), default_plugins=False, report=False)
    assert f"Tree hash `{res.keys.tree[:16]}`" in md and f"plugins hash `{res.keys.plugins[:16]}`" in md
    assert "0 of 5 rows reused" in md


def test_no_report_writes_the_rows_only_and_leaves_no_earlier_report_behind(tmp_path):
    out = tmp_path / "out"
    args = ["campaign", FRAGILE, "--plan", PLAN, "-o", str(out), "--plugin", PLUGIN, "--no-default-plugins"]
    r = CliRunner().invoke(main, args)
    assert r.exit_code == 1 and f"report: {out / 'report.md'}" in r.output
    assert (out / "report.md").is_file() and (out / "report.html").is_file()
    r = CliRunner().invoke(main, args + ["--no-report", "--fresh"])
    assert r.exit_code == 1 and "5 runs, 1 passed every property, 4 failed" in r.output
    assert "report:" not in r.output
    # the earlier report described other runs: it is gone, not left to be read as this one's
    assert not (out / "report.md").exists() and not (out / "report.html").exists()
    assert len(csv_rows(out)) == 5 and len(list((out / "failures").glob("r*.yaml"))) == 4


GATE = """\
import os, time
from pathlib import Path

def register(reg):
    @reg.condition("TestGate")
    def gate(clock, hold: str, counter: str):
        # the first tick of each run counts it; from the third run on, wait while `hold` exists
        if clock.now() == 0.0:
            with open(counter, "a") as fh:       # one byte per run, appended: no torn counts
                fh.write("x")
            n = Path(counter).stat().st_size
            parent = os.getppid()
            while n >= 3 and Path(hold).exists() and os.getppid() == parent:
                time.sleep(0.005)
        return True
"""


def test_sigkill_of_the_coordinator_then_resume_gives_the_rows_of_an_uninterrupted_run(tmp_path):
    (tmp_path / "gate.py").write_text(GATE)
    hold, counter = tmp_path / "hold", tmp_path / "count"
    tree = tmp_path / "gated.xml"
    tree.write_text(Path(FRAGILE).read_text().replace(
        '<Sequence name="root">',
        f'<Sequence name="root">\n<TestGate hold="{hold}" counter="{counter}"/>', 1))
    assert "TestGate" in tree.read_text()
    plugins = (PLUGIN, str(tmp_path / "gate.py"))
    full = campaign(str(tree), PLAN, tmp_path / "full", plugins=plugins)
    assert full.failed == 4
    counter.unlink()
    hold.write_text("")
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "bt_interp.cli", "campaign", str(tree), "--plan", PLAN, "-o",
                             str(out), "--plugin", PLUGIN, "--plugin", plugins[1], "--no-default-plugins", "-j", "1"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        # the third run waits on `hold`: kill the coordinator once it has counted that run
        while proc.poll() is None and not (counter.is_file() and counter.stat().st_size >= 3):
            pass
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    finally:
        hold.unlink()
        proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL
    done = csv_rows(out)
    assert [r["run_id"] for r in done] == ["r00000", "r00001"]
    res = campaign(str(tree), PLAN, out, plugins=plugins)
    assert (res.resumed, res.flown) == (2, 3)
    assert comparable(res.rows) == comparable(full.rows)
    assert sorted(r["run_id"] for r in csv_rows(out)) == [f"r0000{i}" for i in range(5)]


def hazard_tree(tmp_path, mode):
    t = tmp_path / f"hazard_{mode}.xml"
    t.write_text(Path(TREE).read_text().replace('<ReactiveSequence name="root">',
                                                 f'<ReactiveSequence name="root">\n<MiniHazard mode="{mode}"/>'))
    return str(t)


@pytest.mark.parametrize("mode,why", [
    ("exit", "(No picture: not re-flown: the worker process died (exit code 3).)"),
    ("hang", "(No picture: not re-flown: exceeded the wall-clock limit of 2 s.)"),
])
def test_the_reports_re_flight_is_isolated_and_time_limited(tmp_path, mode, why):
    plan = tmp_path / "plan.yaml"
    plan.write_text(Path(PLAN).read_text().replace("base: mini.yaml", f"base: {DATA / 'mini.yaml'}")
                    .replace("kinds: [none, leak, prop_stuck]", "kinds: [none, leak]")
                    .replace("wall_time: 30", "wall_time: 2").replace("inject: [first_leg, second_leg]",
                                                                      "inject: [first_leg]"))
    res = campaign(hazard_tree(tmp_path, mode), str(plan), tmp_path / "out", report=True, worst=1)
    assert res.failed == 1 and res.report_path is not None      # the coordinator lived to write it
    md = res.report_path.read_text()
    assert "## Worst runs" in md and why in md, md
    assert "| no\\_plugin\\_error |" in md          # text from the plan, escaped as Markdown text


from test_campaign import EVIDENCE  # noqa: E402 - the plan test_campaign measures the shipped trees with


def test_the_shipped_fragile_tree_fails_in_a_folder_the_paper_tree_filled(tmp_path):
    repo = Path(__file__).resolve().parent.parent
    plan = tmp_path / "evidence.yaml"
    plan.write_text(EVIDENCE)
    out = str(tmp_path / "results")
    r = CliRunner().invoke(main, ["campaign", str(repo / "trees" / "auv_mission.xml"), "--plan", str(plan), "-o", out,
                                  "-j", "2"])
    assert r.exit_code == 0 and "2 runs, 2 passed every property, 0 failed" in r.output, r.output
    r = CliRunner().invoke(main, ["campaign", str(repo / "trees" / "fragile_mission.xml"), "--plan", str(plan),
                                  "-o", out, "-j", "2"])
    assert r.exit_code == 1 and "2 runs, 0 passed every property, 2 failed" in r.output, r.output
    assert "flown again: the tree or a file it includes" in r.output


# -- rows are trusted only as btrun wrote them (issue 25) -----------------------------------------
def cli_campaign(tree, out, *extra, plugins=(PLUGIN,)):
    # no report: these tests are about runs.csv (the report's own tests write it)
    args = ["campaign", tree, "--plan", PLAN, "-o", str(out), "--no-default-plugins", "--no-report", *extra]
    for p in plugins:
        args += ["--plugin", p]
    return CliRunner().invoke(main, args)


def rewrite_rows(out, edit, sign=False):
    """Edit runs.csv as another program would: `edit(row)` changes a row (a dict of cells);
    sign=True also recomputes each edited row's digest (a tool that knows the format)."""
    from bt_interp.campaign.results import row_digest
    path = Path(out) / "runs.csv"
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    head, body = rows[0], rows[1:]
    for i, cells in enumerate(body):
        row = dict(zip(head, cells))
        if edit(row) is False:
            continue
        cells = [row[c] for c in head]
        if sign:
            cells[-1] = row_digest(cells[:-1])
        body[i] = cells
    with open(path, "w", newline="") as fh:
        csv.writer(fh).writerows([head, *body])


@pytest.fixture(scope="module")
def _fragile_flown(tmp_path_factory):
    out = tmp_path_factory.mktemp("fragile") / "out"
    r = cli_campaign(FRAGILE, out)
    assert r.exit_code == 1 and "5 runs, 1 passed every property, 4 failed" in r.output, r.output
    return out


@pytest.fixture
def flown(_fragile_flown, tmp_path):
    """The fragile tree's campaign folder (its 5 runs flown once for the module), copied for a test
    that edits it as another program would and flies the campaign again."""
    out = tmp_path / "out"
    shutil.copytree(_fragile_flown, out, symlinks=True)
    return out


def test_a_spreadsheet_that_saved_false_as_FALSE_cannot_turn_failures_into_passes(flown):
    out = flown
    rewrite_rows(out, lambda row: row.update(passed=row["passed"].upper()))
    assert sum(r["passed"] == "FALSE" for r in csv_rows(out)) == 4
    r = cli_campaign(FRAGILE, out)
    assert r.exit_code == 1 and "5 runs, 1 passed every property, 4 failed" in r.output, r.output
    assert ("note: 5 earlier run(s) in '%s' flown again: the row's cells do not match its digest "
            "(edited after btrun wrote it)" % out) in r.output
    assert sum(r["passed"] == "False" for r in csv_rows(out)) == 4
    # and the rows written again are trusted again
    r = cli_campaign(FRAGILE, out)
    assert r.exit_code == 1 and "note: 5 run(s) reused" in r.output and "flown again" not in r.output


@pytest.mark.parametrize("cell", ["FALSE", "false", "TRUE", "true", "1", "0", " False", "False ", "yes", ""])
def test_a_boolean_is_True_or_False_only_even_with_a_matching_digest(flown, cell):
    out = flown
    rewrite_rows(out, lambda row: row.update(passed=cell), sign=True)
    r = cli_campaign(FRAGILE, out)
    assert r.exit_code == 1 and "5 runs, 1 passed every property, 4 failed" in r.output, r.output
    assert "flown again: the row's 'passed' cell is not True or False" in r.output


@pytest.mark.parametrize("edit,why", [
    (lambda row: row.update(passed="True") if row["passed"] == "False" else False,
     "the row's 'passed' cell disagrees with its status and properties"),
    (lambda row: row.update(status="OK"), "the row's 'status' cell is not a run status"),
    (lambda row: row.update({"prop.abort_latched": "PASS"}), "the row's 'prop.abort_latched' cell is not pass"),
    (lambda row: row.update(sim_time="１０"), "the row's 'sim_time' cell is not a number"),
    (lambda row: row.update(ticks="1_000"), "the row's 'ticks' cell is not a number"),
])
def test_a_signed_row_that_contradicts_itself_is_flown_again(flown, edit, why):
    out = flown
    rewrite_rows(out, edit, sign=True)
    r = cli_campaign(FRAGILE, out)
    assert r.exit_code == 1 and "5 runs, 1 passed every property, 4 failed" in r.output, r.output
    assert f"flown again: {why}" in r.output


def test_a_cell_over_128_kib_is_a_located_error(flown):
    out = flown
    rewrite_rows(out, lambda row: row.update(reason="x" * (200 * 1024)) if row["run_id"] == "r00002" else False)
    r = cli_campaign(FRAGILE, out)
    assert r.exit_code == 2, r.output
    assert f"{out / 'runs.csv'}:4:1: error: 'runs.csv' cannot be read back: a cell is longer than 131,072 " \
           "characters" in r.output
    assert "--fresh" in r.output and "Traceback" not in r.output and "internal error" not in r.output
    assert cli_campaign(FRAGILE, out, "--fresh").exit_code == 1


@pytest.mark.parametrize("column", ["sim_time", "reason", "seed"])
@pytest.mark.parametrize("sign", [False, True])
def test_a_deeply_nested_cell_is_bounded(flown, column, sign):
    out = flown
    rewrite_rows(out, lambda row: row.update({column: "[" * 60000 + "]" * 60000}), sign=sign)
    r = cli_campaign(FRAGILE, out)
    assert r.exit_code == 1 and "5 runs, 1 passed every property, 4 failed" in r.output, r.output
    assert "internal error" not in r.output and "Traceback" not in r.output


FORK = """\
import os

def register(reg):
    @reg.condition("TestFork")
    def fork(clock) -> bool:
        # the first tick of every run forks the worker; parent and child fly on
        if clock.now() == 0.0:
            os.fork()
        return True
"""


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_a_plugin_that_forks_its_worker_records_each_run_once(tmp_path, jobs):
    (tmp_path / "fork.py").write_text(FORK)
    tree = tmp_path / "forking.xml"
    tree.write_text(Path(TREE).read_text().replace('<ReactiveSequence name="root">',
                                                   '<ReactiveSequence name="root">\n<TestFork/>', 1))
    assert "TestFork" in tree.read_text()
    out = tmp_path / "out"
    r = cli_campaign(str(tree), out, "-j", jobs, plugins=(PLUGIN, str(tmp_path / "fork.py")))
    # every run passes: a second answer from the forked child would be recorded, or cost the
    # next run its row (worker lost), and the count would be wrong
    assert r.exit_code == 0 and "5 runs, 5 passed every property, 0 failed" in r.output, r.output
    assert "discarded" not in r.output
    rows = csv_rows(out)
    assert sorted(r["run_id"] for r in rows) == [f"r0000{i}" for i in range(5)]
    assert {r["status"] for r in rows} == {"ok"}
