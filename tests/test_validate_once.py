"""One mistake, one report (issue 28 item 2), and included files linted in their missions (item 3),
through `btrun validate`, in a folder made as `btrun examples` makes it."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from click.testing import CliRunner

from bt_interp.cli import main
from bt_interp.core.resources import copy_examples


@pytest.fixture
def ex(tmp_path, monkeypatch) -> Path:
    copy_examples(tmp_path / "ex")
    monkeypatch.chdir(tmp_path / "ex")
    return tmp_path / "ex"


def typos(ex: Path) -> None:
    f = ex / "trees" / "auv" / "finalisation.xml"
    text = f.read_text(encoding="utf-8")
    assert "<AtSurface/>" in text and "<GoToSurface/>" in text
    f.write_text(text.replace("<AtSurface/>", "<AtSurfac/>", 1).replace("<GoToSurface/>", "<GoToSurfce/>", 1),
                 encoding="utf-8")


def validate(*args: str):
    return CliRunner().invoke(main, ["validate", *args])


REACHED = " (reached from trees/auv_mission.xml, trees/fragile_mission.xml)"


def test_two_typos_in_an_included_file_are_two_errors(ex):
    typos(ex)
    r = validate("trees/")
    assert r.exit_code == 1
    heads = [line for line in r.stdout.splitlines() if not line.startswith(" ")]
    assert heads == [f"trees/auv/finalisation.xml:9:11: error: unknown node 'AtSurfac'{REACHED}",
                     f"trees/auv/finalisation.xml:10:11: error: unknown node 'GoToSurfce'{REACHED}",
                     "16 file(s) checked: 13 clean, 2 error(s), 0 warning(s)"]
    r = validate("--format", "github", "trees/")
    lines = r.stdout.splitlines()
    assert [line.split("::")[1] for line in lines] == ["error file=trees/auv/finalisation.xml,line=9,col=11",
                                                       "error file=trees/auv/finalisation.xml,line=10,col=11",
                                                       "notice title=btrun validate"]
    assert REACHED.strip() in lines[0]
    log = json.loads(validate("--format", "sarif", "trees/").stdout)
    results = log["runs"][0]["results"]
    assert [(x["locations"][0]["physicalLocation"]["artifactLocation"]["uri"],
             x["locations"][0]["physicalLocation"]["region"]["startLine"]) for x in results] == [
        ("trees/auv/finalisation.xml", 9), ("trees/auv/finalisation.xml", 10)]
    out = json.loads(validate("--format", "json", "trees/").stdout)
    assert out["errors"] == 2
    (a, b) = out["files"]["trees/auv/finalisation.xml"]
    assert sorted(a["reached_from"]) == ["trees/auv/finalisation.xml", "trees/auv_mission.xml",
                                         "trees/fragile_mission.xml"]
    assert out["files"]["trees/auv_mission.xml"] == [] and out["files"]["trees/fragile_mission.xml"] == []


def test_missions_named_without_the_included_file(ex):
    typos(ex)
    r = validate("trees/auv_mission.xml", "trees/fragile_mission.xml")
    heads = [line for line in r.stdout.splitlines() if not line.startswith(" ")]
    assert heads == [f"trees/auv/finalisation.xml:9:11: error: unknown node 'AtSurfac'{REACHED}",
                     f"trees/auv/finalisation.xml:10:11: error: unknown node 'GoToSurfce'{REACHED}",
                     "2 file(s) checked: 0 clean, 2 error(s), 0 warning(s)"]
    out = json.loads(validate("--format", "json", "trees/auv_mission.xml", "trees/fragile_mission.xml").stdout)
    assert [d["reached_from"] for d in out["files"]["trees/auv_mission.xml"]] == [
        ["trees/auv_mission.xml", "trees/fragile_mission.xml"]] * 2
    # one mission alone: its location says where, nothing to add
    r = validate("trees/auv_mission.xml")
    assert r.stdout.startswith("trees/auv/finalisation.xml:9:11: error: unknown node 'AtSurfac'\n")
    assert r.stdout.endswith("1 file(s) checked: 0 clean, 2 error(s), 0 warning(s)\n")


def test_distinct_problems_on_one_line_stay_distinct(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "lib.xml").write_text('<root BTCPP_format="4"><BehaviorTree ID="L"><Sequence><Nope/><Nada/>'
                                      "</Sequence></BehaviorTree></root>\n", encoding="utf-8")
    for m in ("a", "b"):
        (tmp_path / f"{m}.xml").write_text(f'<root BTCPP_format="4" main_tree_to_execute="{m.upper()}">'
                                           f'<include path="lib.xml"/><BehaviorTree ID="{m.upper()}">'
                                           '<SubTree ID="L"/></BehaviorTree></root>\n', encoding="utf-8")
    r = validate("--no-config", ".")
    heads = [line for line in r.stdout.splitlines() if not line.startswith(" ")]
    assert heads == ["lib.xml:1:55: error: unknown node 'Nope' (reached from a.xml, b.xml)",
                     "lib.xml:1:62: error: unknown node 'Nada' (reached from a.xml, b.xml)",
                     "3 file(s) checked: 0 clean, 2 error(s), 0 warning(s)"]


# ---- --safety: a file others include is linted in their missions (issue 28 item 3) ------------
HOOK = ["--skip-non-trees", "--allow-empty"]   # what .pre-commit-hooks.yaml passes


def test_the_hook_with_safety_accepts_a_change_to_an_included_file_of_the_clean_layout(ex):
    """pre-commit passes only the changed files: trees/auv/execution.xml alone was linted as a
    whole mission (S104) and the commit refused."""
    for f in ("trees/auv/execution.xml", "trees/auv/execution.yaml", "trees/auv/safety.xml",
              "trees/auv/finalisation.xml", "trees/auv/preparation.yaml"):
        r = validate(*HOOK, "--safety", f)
        assert r.exit_code == 0, (f, r.output)
        assert r.stdout == "1 file(s) checked: 1 clean, 0 error(s), 0 warning(s)\n"
    r = validate(*HOOK, "--safety", "trees/auv/execution.xml")
    assert r.stderr == ("note: plugin plugins/auv.py replaces the installed plugin 'auv' (bt_interp.plugins.auv)\n"
                        "note: 2 safety finding(s) in trees/auv/execution.xml come from mission "
                        "trees/fragile_mission.xml, which is not checked here; they are placed there "
                        "(btrun validate --safety trees/fragile_mission.xml)\n")


def test_validate_safety_trees_places_the_fragile_findings_at_the_fragile_tree(ex):
    out = json.loads(validate("--safety", "--format", "json", "trees/").stdout)
    placed = {f for f, ds in out["files"].items() if ds}
    assert placed == {"trees/fragile_mission.xml", "trees/fragile_mission.yaml"}
    s104 = [d for d in out["files"]["trees/fragile_mission.xml"] if d["code"] == "S104"]
    assert {(d["file"], d["line"]) for d in s104} == {("trees/fragile_mission.xml", n) for n in (15, 16, 17, 18)}
    assert s104[0]["message"] == ("long-running action KeepDistance has no Timeout ancestor and no safety check "
                                  "re-checked while it runs [S104 unguarded-long-action] (at "
                                  "trees/auv/preparation.xml:12:11, through SubTree 'Preparation')")
    assert out["errors"] == 24
    r = validate("--safety", "trees/")
    assert r.exit_code == 1 and "trees/auv/" not in "".join(
        line.split(":")[0] for line in r.stdout.splitlines() if ": error: " in line)


def test_a_problem_of_the_included_file_itself_is_reported_there(ex):
    """A finding every including mission shows belongs to the library: the hook refuses it."""
    f = ex / "trees" / "auv" / "execution.xml"
    text = f.read_text(encoding="utf-8")
    # the survey leg under a plain Sequence after a safety check: S101 in every mission
    f.write_text(text.replace("</BehaviorTree>", "</BehaviorTree>\n  <BehaviorTree ID=\"Leg\"><Sequence><NoLeaks/>"
                              "<GoToTargetWaypoint/></Sequence></BehaviorTree>", 1)
                 .replace('<ReactiveFallback name="Execution">', '<ReactiveFallback name="Execution">'
                          '<SubTree ID="Leg"/>', 1), encoding="utf-8")
    assert '<SubTree ID="Leg"/>' in f.read_text(encoding="utf-8")
    r = validate(*HOOK, "--safety", "trees/auv/execution.xml")
    assert r.exit_code == 1, r.output
    errors = [line for line in r.stdout.splitlines() if ": error: " in line]
    assert errors and all(line.startswith("trees/auv/execution.xml:") for line in errors), errors
    assert any("S101 safety-not-reactive" in line for line in errors)
    # with every file checked it is still one finding, at the library, reached from both missions
    r = validate("--safety", "trees/auv_mission.xml", "trees/fragile_mission.xml", "trees/auv/execution.xml")
    s101 = [line for line in r.stdout.splitlines() if "S101" in line and line.startswith("trees/auv/execution.xml")]
    assert len(s101) == 1 and s101[0].endswith(
        "(reached from trees/auv_mission.xml, trees/fragile_mission.xml)"), r.stdout


def test_a_library_with_a_single_mission_is_judged_in_it(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "lib").mkdir()
    lib = ('<root BTCPP_format="4"><BehaviorTree ID="Leg"><Sleep msec="10"/></BehaviorTree></root>\n')
    (tmp_path / "lib" / "leg.xml").write_text(lib, encoding="utf-8")
    mission = ('<root BTCPP_format="4" main_tree_to_execute="M"><include path="lib/leg.xml"/>'
               '<BehaviorTree ID="M"><Sequence><SubTree ID="Leg"/></Sequence></BehaviorTree></root>\n')
    (tmp_path / "m.xml").write_text(mission, encoding="utf-8")
    r = validate("--no-config", "--safety", "lib/leg.xml")
    assert r.exit_code == 1
    assert r.stdout.startswith("lib/leg.xml:1:47: error: long-running action Sleep has no Timeout ancestor"), r.stdout
    # guarded by its mission: clean, although alone it would be a mission with an unguarded Sleep
    (tmp_path / "m.xml").write_text(mission.replace("<Sequence>", '<Timeout msec="100">').replace(
        "</Sequence>", "</Timeout>"), encoding="utf-8")
    r = validate("--no-config", "--safety", "lib/leg.xml")
    assert (r.exit_code, r.stdout) == (0, "1 file(s) checked: 1 clean, 0 error(s), 0 warning(s)\n"), r.output
    # a mission found through an include root, outside the library's folder chain
    (tmp_path / "missions").mkdir()
    (tmp_path / "m.xml").rename(tmp_path / "missions" / "m.xml")
    (tmp_path / "missions" / "m.xml").write_text(mission.replace("lib/leg.xml", "../lib/leg.xml"), encoding="utf-8")
    r = validate("--no-config", "--safety", "--include-root", ".", "lib/leg.xml")
    assert r.exit_code == 1 and r.stdout.startswith("lib/leg.xml:1:47: error: long-running action Sleep"), r.output


_opened: list[str] = []
_watching = [False]


def _audit(event, args):
    if _watching[0] and event == "open" and isinstance(args[0], (str, bytes)):
        _opened.append(str(args[0]))


import sys  # noqa: E402
sys.addaudithook(_audit)


def test_looking_for_includers_opens_no_file_through_a_link(tmp_path, monkeypatch):
    """A tree-named link beside the library (`trees/evil.xml -> ../secret.xml`) is not followed."""
    proj = tmp_path / "proj"
    (proj / "trees" / "lib").mkdir(parents=True)
    secret = tmp_path / "secret.xml"
    secret.write_text('<root BTCPP_format="4"><BehaviorTree ID="S"><Canary/></BehaviorTree></root>\n')
    (proj / "trees" / "evil.xml").symlink_to(secret)
    (proj / "trees" / "lib" / "leg.xml").write_text(
        '<root BTCPP_format="4"><BehaviorTree ID="Leg"><Sleep msec="10"/></BehaviorTree></root>\n')
    monkeypatch.chdir(proj)
    _opened.clear()
    _watching[0] = True
    try:
        r = validate("--no-config", "--safety", "trees/lib/leg.xml")
    finally:
        _watching[0] = False
    assert r.exit_code == 1 and r.stdout.startswith("trees/lib/leg.xml:1:47: error: long-running action Sleep")
    assert not any(os.path.realpath(p) == str(secret.resolve()) for p in _opened), _opened
