"""`btrun validate --format sarif` against the OASIS SARIF 2.1.0 schema (stored: no network in tests)."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
from click.testing import CliRunner

from bt_interp.cli import main

SCHEMA = json.loads((Path(__file__).parent / "data" / "sarif" / "sarif-schema-2.1.0.json").read_text(encoding="utf-8"))

BROKEN = """\
<root BTCPP_format="4" main_tree_to_execute="M">
  <BehaviorTree ID="M">
    <Sequence>
      <NoLeeks/>
      <Delay delay_msec="abc"><AlwaysSuccess/></Delay>
    </Sequence>
  </BehaviorTree>
</root>
"""


def sarif(args):
    r = CliRunner().invoke(main, ["validate", "--no-config", "--format", "sarif", *args])
    log = json.loads(r.stdout)
    jsonschema.Draft4Validator(SCHEMA).validate(log)
    return r.exit_code, log


def test_problems_are_valid_sarif_with_locations_and_rules(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "trees").mkdir()
    (tmp_path / "trees" / "bad.xml").write_text(BROKEN, encoding="utf-8")
    code, log = sarif(["trees"])
    assert code == 1
    (run,) = log["runs"]
    assert log["version"] == "2.1.0" and run["tool"]["driver"]["name"] == "btrun"
    results = run["results"]
    assert len(results) == 2
    first = results[0]
    assert first["level"] == "error" and first["message"]["text"].startswith("unknown node 'NoLeeks'")
    assert "(hint: did you mean 'NoLeaks'?" in first["message"]["text"]
    loc = first["locations"][0]["physicalLocation"]
    assert loc == {"artifactLocation": {"uri": "trees/bad.xml", "uriBaseId": "%SRCROOT%"},
                   "region": {"startLine": 4, "startColumn": 7}}
    rules = run["tool"]["driver"]["rules"]
    assert [r["id"] for r in rules] == list(dict.fromkeys(res["ruleId"] for res in results))
    assert all(rules[res["ruleIndex"]]["id"] == res["ruleId"] for res in results)
    assert results[1]["locations"][0]["physicalLocation"]["region"]["startLine"] == 5


def test_a_clean_run_is_valid_sarif_with_no_results():
    code, log = sarif([str(Path(__file__).parent.parent / "trees")])
    assert code == 0 and log["runs"][0]["results"] == []


def test_the_stored_schema_rejects_what_sarif_forbids():
    """The check can fail: a log without a version, or with a bad level, is refused."""
    v = jsonschema.Draft4Validator(SCHEMA)
    assert not v.is_valid({"runs": []})
    assert not v.is_valid({"version": "2.1.0", "runs": [{"tool": {"driver": {"name": "b"}},
                                                          "results": [{"level": "fatal", "message": {"text": "x"}}]}]})
