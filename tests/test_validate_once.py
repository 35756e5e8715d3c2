"""One mistake, one report (issue 28 item 2), and included files linted in their missions (item 3),
through `btrun validate`, in a folder made as `btrun examples` makes it."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from bt_interp.cli import main
from bt_interp.resources import copy_examples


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
