"""btrun through click's CliRunner: exit codes and message text."""

from __future__ import annotations

import json
from pathlib import Path
import textwrap

import pytest
from click.testing import CliRunner
from lxml import etree

from bt_interp.cli import main


@pytest.fixture
def runner():
    return CliRunner()


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text).lstrip(), encoding="utf-8")
    return str(p)


OK_TREE = """
<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence>
      <Script code="n := 1"/>
      <ScriptCondition code="n == 1"/>
    </Sequence>
  </BehaviorTree>
</root>
"""

PLUGIN = """
def register(registry):
    @registry.condition("Crash")
    def crash():
        raise RuntimeError("driver gone")

    @registry.action("Recover")
    def recover():
        return True
"""


def test_run_success_is_exit_0_and_prints_a_narrative(runner, tmp_path):
    f = write(tmp_path, "ok.xml", OK_TREE)
    r = runner.invoke(main, [f, "--no-default-plugins"])
    assert r.exit_code == 0, r.output
    assert "ScriptCondition? yes" in r.output
    assert "outcome: tree returned SUCCESS" in r.output


def test_run_is_the_default_command_and_run_works_too(runner, tmp_path):
    f = write(tmp_path, "ok.xml", OK_TREE)
    assert runner.invoke(main, ["run", f, "--no-default-plugins", "-q"]).exit_code == 0


def test_run_failure_is_exit_1(runner, tmp_path):
    f = write(tmp_path, "fail.xml", '<root BTCPP_format="4"><BehaviorTree ID="M"><AlwaysFailure/></BehaviorTree></root>')
    r = runner.invoke(main, [f, "--no-default-plugins"])
    assert r.exit_code == 1
    assert "outcome: tree returned FAILURE" in r.output


def test_malformed_file_is_a_located_error_with_exit_2(runner, tmp_path):
    f = write(tmp_path, "bad.xml", """
        <root BTCPP_format="4">
          <BehaviorTree ID="M">
            <Sequence>
          </BehaviorTree>
        </root>
    """)
    r = runner.invoke(main, [f, "--no-default-plugins"])
    assert r.exit_code == 2
    assert f"{f}:4:" in r.output and "error:" in r.output
    assert "Traceback" not in r.output


def test_unknown_node_has_a_hint(runner, tmp_path):
    f = write(tmp_path, "typo.xml", """
        <root BTCPP_format="4">
          <BehaviorTree ID="M">
            <Sequense><AlwaysSuccess/></Sequense>
          </BehaviorTree>
        </root>
    """)
    r = runner.invoke(main, [f, "--no-default-plugins"])
    assert r.exit_code == 2
    assert f"{f}:3:" in r.output and "unknown node 'Sequense'" in r.output
    assert "did you mean 'Sequence'" in r.output
    assert "^" in r.output


def test_plugin_crash_falls_back_and_strict_exits_3(runner, tmp_path):
    f = write(tmp_path, "t.xml", """
        <root BTCPP_format="4">
          <BehaviorTree ID="M">
            <ReactiveFallback><Crash/><Recover/></ReactiveFallback>
          </BehaviorTree>
        </root>
    """)
    p = write(tmp_path, "nodes.py", PLUGIN)
    r = runner.invoke(main, [f, "--no-default-plugins", "--plugin", p])
    assert r.exit_code == 0, r.output
    assert "driver gone" in r.output and f"{f}:3:" in r.output
    r = runner.invoke(main, [f, "--no-default-plugins", "--plugin", p, "--strict"])
    assert r.exit_code == 3
    assert "driver gone" in r.output and "Traceback" not in r.output


def test_missing_file_is_a_usage_error(runner, tmp_path):
    r = runner.invoke(main, [str(tmp_path / "nope.xml")])
    assert r.exit_code == 2
    assert "does not exist" in r.output


def test_trace_and_replay(runner, tmp_path):
    f = write(tmp_path, "ok.xml", OK_TREE)
    trace = str(tmp_path / "run.jsonl")
    r = runner.invoke(main, [f, "--no-default-plugins", "-q", "--trace", trace])
    assert r.exit_code == 0
    lines = [json.loads(line) for line in open(trace)]
    assert lines[0]["type"] == "run" and lines[-1]["type"] == "summary"
    assert any(x["type"] == "status" and x["name"] == "ScriptCondition" and x["new"] == "SUCCESS" for x in lines)
    r = runner.invoke(main, ["replay", trace])
    assert r.exit_code == 0
    assert "ScriptCondition? yes" in r.output and "outcome: tree returned SUCCESS" in r.output


def test_validate_clean_and_problems(runner, tmp_path):
    good = write(tmp_path, "good.xml", OK_TREE)
    bad = write(tmp_path, "bad.xml", """
        <root BTCPP_format="4">
          <BehaviorTree ID="M">
            <Sequence>
              <Repeat num_cycles="many"><AlwaysSuccess/></Repeat>
              <SubTree ID="Missing"/>
              <Inverter/>
            </Sequence>
          </BehaviorTree>
        </root>
    """)
    r = runner.invoke(main, ["validate", good, "--no-default-plugins"])
    assert r.exit_code == 0, r.output
    assert "1 clean" in r.output
    r = runner.invoke(main, ["validate", bad, "--no-default-plugins"])
    assert r.exit_code == 1
    assert f"{bad}:4:" in r.output and "num_cycles" in r.output
    assert f"{bad}:5:" in r.output and "unknown tree 'Missing'" in r.output
    assert f"{bad}:6:" in r.output and "Inverter" in r.output


def test_validate_json_and_github(runner, tmp_path):
    bad = write(tmp_path, "bad.xml", '<root BTCPP_format="4"><BehaviorTree ID="M"><Nope/></BehaviorTree></root>')
    r = runner.invoke(main, ["validate", "--format", "json", bad, "--no-default-plugins"])
    assert r.exit_code == 1
    data = json.loads(r.output)
    assert data["errors"] >= 1
    assert data["files"][bad][0]["line"] == 1 and "unknown node 'Nope'" in data["files"][bad][0]["message"]
    r = runner.invoke(main, ["validate", "--format", "github", bad, "--no-default-plugins"])
    assert r.output.startswith(f"::error file={bad},line=1,col=")


def test_validate_directory_and_usage_error(runner, tmp_path):
    write(tmp_path, "a.xml", OK_TREE)
    write(tmp_path, "b.xml", OK_TREE)
    r = runner.invoke(main, ["validate", str(tmp_path), "--no-default-plugins"])
    assert r.exit_code == 0 and "2 file(s) checked" in r.output
    empty = tmp_path / "empty"
    empty.mkdir()
    r = runner.invoke(main, ["validate", str(empty)])
    assert r.exit_code == 2


def test_nodes_and_groot_palette(runner, tmp_path):
    p = write(tmp_path, "nodes.py", PLUGIN)
    r = runner.invoke(main, ["nodes", "--no-default-plugins", "--plugin", p])
    assert r.exit_code == 0
    assert "Crash" in r.output and "ReactiveSequence" in r.output
    out = tmp_path / "palette.xml"
    r = runner.invoke(main, ["nodes", "--no-default-plugins", "--plugin", p, "--groot", "--no-builtins",
                             "-o", str(out)])
    assert r.exit_code == 0
    root = etree.parse(str(out)).getroot()
    ids = {el.get("ID"): el.tag for el in root.find("TreeNodesModel")}
    assert ids == {"Crash": "Condition", "Recover": "Action"}


def test_show_outline(runner, tmp_path):
    f = write(tmp_path, "ok.xml", OK_TREE)
    r = runner.invoke(main, ["show", f])
    assert r.exit_code == 0
    assert "BehaviorTree Main" in r.output
    assert "└── → Sequence" in r.output and "ScriptCondition  (code=n == 1)" in r.output


def test_convert_round_trip(runner, tmp_path):
    f = write(tmp_path, "ok.xml", OK_TREE)
    y = str(tmp_path / "ok.yaml")
    x = str(tmp_path / "back.xml")
    assert runner.invoke(main, ["convert", f, "-o", y]).exit_code == 0
    assert runner.invoke(main, ["convert", y, "-o", x]).exit_code == 0
    r = runner.invoke(main, [x, "--no-default-plugins", "-q"])
    assert r.exit_code == 0, r.output


@pytest.mark.parametrize("cmd", ["run", "validate", "nodes", "show", "convert", "replay", "draw", "campaign"])
def test_every_command_has_help_with_an_example(runner, cmd):
    r = runner.invoke(main, [cmd, "--help"])
    assert r.exit_code == 0
    assert "Example" in r.output and "btrun" in r.output


def test_campaign_command(runner, tmp_path):
    data = Path(__file__).resolve().parent / "data" / "campaign"
    out = tmp_path / "results"
    r = runner.invoke(main, ["campaign", str(data / "mini_mission.xml"), "--plan", str(data / "mini_plan.yaml"),
                             "--plugin", str(data / "mini_auv.py"), "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert "5 runs, 5 passed every property, 0 failed" in r.output
    assert (out / "runs.csv").read_text().count("\n") == 6  # header + one row per run
    # progress into a log: plain lines, never "\r" frames (a bar only on a terminal: test_progress.py)
    assert "\r" not in r.stderr and r.stderr.splitlines()[-1] == "campaign: 5/5 runs, 0 failing"
    # a rerun resumes: nothing is flown again
    r = runner.invoke(main, ["campaign", str(data / "mini_mission.xml"), "--plan", str(data / "mini_plan.yaml"),
                             "--plugin", str(data / "mini_auv.py"), "-o", str(out)])
    assert r.exit_code == 0 and "5 runs" in r.output
    assert (out / "runs.csv").read_text().count("\n") == 6
