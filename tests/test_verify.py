"""`btrun verify` and `bt_interp.verify`: verdicts, exit codes, counterexamples, traces, spec files, formats."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from click.testing import CliRunner

import bt_interp
from bt_interp.cli import main
from bt_interp.run.runner import make_registry
from bt_interp.engine.trace import read_jsonl

ROOT = Path(__file__).resolve().parent.parent
TREES = ROOT / "trees"
PLUGIN = ("--plugin", str(ROOT / "plugins" / "auv.py"), "--no-default-plugins")


def btrun(*args: str) -> tuple[int, str]:
    r = CliRunner().invoke(main, list(args), catch_exceptions=False)
    return r.exit_code, r.output


@pytest.fixture(scope="module")
def registry():
    return make_registry((str(ROOT / "plugins" / "auv.py"),), default_plugins=False)


@pytest.mark.parametrize("tree", ["auv_mission.xml", "general_mission.xml"])
def test_shipped_missions_prove_every_default_property(tree: str) -> None:
    code, out = btrun("verify", str(TREES / tree), *PLUGIN)
    assert code == 0, out
    assert "6 properties hold over every run" in out
    for name in bt_interp.verify.DEFAULT_PROPERTIES:
        assert any(line.split()[:2] == [name, "holds"] for line in out.splitlines()), name
    assert "explored: " in out and " state(s)" in out and " s" in out
    assert "abstracted:" in out and "free SUCCESS/FAILURE" in out


def test_auv_mission_classification(registry) -> None:
    res = bt_interp.verify(TREES / "auv_mission.xml", registry=registry)
    c = res.classification
    assert "NoLeaks" in c["safety checks"] and "MissionNotAborted" in c["safety checks"]
    assert c["abort latch"] == ["SetMissionAbort"]
    assert c["abort goal"] == ["EmergencySurface", "GoToSurface", "PoweredAscent"]   # issue 24's ways up
    assert "AbortMission" in c["safety responses"] and "ClimbToSafeDepth" in c["safety responses"]
    assert "KeepDistance" in c["mission actions"] and "DropWeight" not in c["mission actions"]
    assert res.complete and res.states > 1


def test_general_mission_abort_is_a_may_latch(registry) -> None:
    """The general tree's abort is inside PerformSafetyAction: its contract says it may latch, then runs on."""
    res = bt_interp.verify(TREES / "general_mission.xml", registry=registry)
    assert res.exit_code == 0
    assert {r.name: r.note for r in res.results} == {n: "" for n in bt_interp.verify.DEFAULT_PROPERTIES}
    assert res.classification["abort latch"] == ["PerformSafetyAction"]


def test_vacuous_abort_properties_are_said(tmp_path: Path, registry) -> None:
    tree = tmp_path / "t.xml"
    tree.write_text("""<root BTCPP_format="4" main_tree_to_execute="M"><BehaviorTree ID="M">
      <ReactiveSequence><ReactiveFallback><NoLeaks/><DropWeight/></ReactiveFallback><KeepDistance/>
      </ReactiveSequence></BehaviorTree></root>""", encoding="utf-8")
    res = bt_interp.verify(tree, registry=registry)
    notes = {r.name: r.note for r in res.results}
    assert res.exit_code == 0 and notes["reactive-safety"] == ""
    assert notes["abort-latched"].startswith("vacuous: no action of the tree latches an abort")


def test_fragile_mission_shortest_counterexample_and_trace(tmp_path: Path) -> None:
    cex = tmp_path / "cex.jsonl"
    code, out = btrun("verify", str(TREES / "fragile_mission.xml"), *PLUGIN, "--trace", str(cex))
    assert code == 1, out
    lines = out.splitlines()
    rs = next(line for line in lines if line.strip().startswith("reactive-safety"))
    assert "VIOLATED at tick 2" in rs and "not ticked" in rs
    i = lines.index(rs)
    assert lines[i + 1].strip() == "shortest counterexample (2 ticks):"
    assert lines[i + 2].strip().startswith("tick 1: root RUNNING: MissionNotAborted SUCCESS")
    assert lines[i + 3].strip().startswith("tick 2: root ") and lines[i + 3].endswith("<- reactive-safety")
    recs = read_jsonl(str(cex))
    assert recs[0]["type"] == "run" and recs[0]["property"] == "reactive-safety"
    assert recs[-1]["type"] == "summary" and recs[-1]["outcome"] == "counterexample to reactive-safety"
    assert {r["tick"] for r in recs if r["type"] == "status"} == {1, 2}
    code, out = btrun("replay", str(cex))
    assert code == 0, out
    assert "replay of" in out and "MissionNotAborted? yes" in out
    assert "outcome: counterexample to reactive-safety" in out
    svg = tmp_path / "cex.svg"
    code, out = btrun("draw", str(TREES / "fragile_mission.xml"), "-o", str(svg), "--trace", str(cex), *PLUGIN[:2])
    assert code == 0, out
    assert svg.read_text(encoding="utf-8").startswith("<")


def test_one_property_and_json(registry) -> None:
    code, out = btrun("verify", str(TREES / "fragile_mission.xml"), *PLUGIN, "--property", "abort-latched",
                      "--format", "json")
    assert code == 0, out
    d = json.loads(out)
    assert [p["name"] for p in d["properties"]] == ["abort-latched"] and d["verdict"] == "holds"
    code, out = btrun("verify", str(TREES / "fragile_mission.xml"), *PLUGIN, "--property", "reactive-safety",
                      "--format", "json")
    assert code == 1
    d = json.loads(out)
    p = d["properties"][0]
    assert p["holds"] is False and p["tick"] == 2 and len(p["counterexample"]) == 2


def test_github_and_sarif(tmp_path: Path) -> None:
    code, out = btrun("verify", str(TREES / "fragile_mission.xml"), *PLUGIN, "--format", "github")
    assert code == 1
    assert any(line.startswith("::error file=") and "verify reactive-safety: violated at tick 2" in line
               for line in out.splitlines())
    code, out = btrun("verify", str(TREES / "fragile_mission.xml"), *PLUGIN, "--format", "sarif")
    assert code == 1
    log = json.loads(out)
    ids = {r["ruleId"] for r in log["runs"][0]["results"]}
    assert "verify-reactive-safety" in ids and "verify-checks-every-tick" in ids


def test_unknown_property_is_a_usage_error() -> None:
    r = CliRunner().invoke(main, ["verify", str(TREES / "auv_mission.xml"), *PLUGIN, "--property",
                                  "reactive-safty"])
    assert r.exit_code == 2
    assert "unknown property 'reactive-safty'" in r.output and "reactive-safety" in r.output


def test_unloadable_tree_is_exit_2(tmp_path: Path) -> None:
    bad = tmp_path / "bad.xml"
    bad.write_text('<root BTCPP_format="4"><BehaviorTree ID="M"><NoSuchNode/></BehaviorTree></root>', encoding="utf-8")
    r = CliRunner().invoke(main, ["verify", str(bad), *PLUGIN])
    assert r.exit_code == 2
    assert f"{bad}:1:" in r.output and "NoSuchNode" in r.output


SPEC = """\
verify: 1
assume:
  - NoLeaks stays false once false
properties:
  - name: leak-aborts
    within: 1
    after: returned(NoLeaks, FAILURE)
    then: ticked(SetMissionAbort) or bb.mission_aborted
  - name: no-survey-after-abort
    never: bb.mission_aborted and ticked(GoToTargetWaypoint)
  - name: payload-stays-on
    never: ticked(ShutdownPayload)
"""


def test_spec_properties(tmp_path: Path) -> None:
    spec = tmp_path / "mission.verify.yaml"
    spec.write_text(SPEC, encoding="utf-8")
    code, out = btrun("verify", str(TREES / "auv_mission.xml"), *PLUGIN, "--spec", str(spec))
    assert code == 1, out
    lines = {line.split()[0]: line for line in out.splitlines() if line.startswith("  ") and len(line.split()) > 1}
    assert lines["leak-aborts"].split()[1] == "holds"
    assert lines["no-survey-after-abort"].split()[1] == "holds"
    assert "VIOLATED" in lines["payload-stays-on"]
    assert "assumed: NoLeaks stays false once false" in out
    code, out = btrun("verify", str(TREES / "auv_mission.xml"), *PLUGIN, "--spec", str(spec),
                      "--property", "leak-aborts")
    assert code == 0, out


def test_spec_eventually(tmp_path: Path) -> None:
    spec = tmp_path / "s.yaml"
    spec.write_text("properties:\n  - name: checked\n    eventually: ticked(MissionNotAborted)\n"
                    "  - name: finalises\n    eventually: ticked(MissionFinalised)\n", encoding="utf-8")
    code, out = btrun("verify", str(TREES / "auv_mission.xml"), *PLUGIN, "--spec", str(spec))
    assert code == 1, out
    assert any(line.split() == ["checked", "holds"] for line in out.splitlines())
    # the shortest run without it: the first tick fails (a mission action returns FAILURE)
    assert "finalises  VIOLATED at tick 1: the run ends (root FAILURE) and the expression never held" in out


def test_a_fair_cycle_is_a_counterexample(tmp_path: Path, registry) -> None:
    """abort-completes over an infinite run: WaitForRecovery (never finishes) before GoToSurface."""
    import shutil
    shutil.copytree(TREES, tmp_path / "trees")
    f = tmp_path / "trees" / "auv" / "safety.xml"
    text = f.read_text(encoding="utf-8")
    ascend = re.search(r'\n          <Fallback name="Ascend">.*?\n          </Fallback>', text, re.S)
    assert ascend, "the abort's Ascend fallback (issue 24) not found"
    text = text.replace(ascend.group(0), "").replace("          <WaitForRecovery/>\n",
                                                      "          <WaitForRecovery/>" + ascend.group(0) + "\n")
    f.write_text(text, encoding="utf-8")
    res = bt_interp.verify(tmp_path / "trees" / "auv_mission.xml", ["abort-completes"], registry=registry)
    cx = res.counterexamples["abort-completes"]
    assert cx.loop_from is not None and cx.loop_from <= len(cx.ticks)
    assert "go on forever without reaching the surfacing action" in cx.message
    assert any(("WaitForRecovery", "RUNNING") in t.leaves for t in cx.ticks[cx.loop_from - 1:])


@pytest.mark.parametrize("text,where,what", [
    ("properties:\n  - name: x\n    alwys: ticked(NoLeaks)\n", ":3:", "unknown key 'alwys'"),
    ("properties:\n  - name: x\n    always: ticked(NoLeak)\n", ":2:", "no node named 'NoLeak'"),
    ("properties:\n  - name: x\n    always: ticked(NoLeaks) and\n", ":3:", "expected more"),
    ("assume:\n  - NoLeaks is wet\nproperties: []\n", ":2:", "assumption not understood"),
])
def test_spec_errors_are_located(tmp_path: Path, text: str, where: str, what: str) -> None:
    spec = tmp_path / "s.yaml"
    spec.write_text(text, encoding="utf-8")
    r = CliRunner().invoke(main, ["verify", str(TREES / "auv_mission.xml"), *PLUGIN, "--spec", str(spec)])
    assert r.exit_code == 2, r.output
    assert f"{spec}{where}" in r.output and what in r.output
    assert "Traceback" not in r.output


def test_timers_may_fire_or_not(tmp_path: Path) -> None:
    """A Timeout around a never-finishing action: the timer is the only way out, and it is explored."""
    tree = tmp_path / "t.xml"
    tree.write_text("""<root BTCPP_format="4" main_tree_to_execute="M"><BehaviorTree ID="M">
      <ReactiveFallback>
        <Timeout msec="5000"><WaitForRecovery/></Timeout>
        <KeepDistance/>
      </ReactiveFallback></BehaviorTree></root>""", encoding="utf-8")
    code, out = btrun("verify", str(tree), *PLUGIN, "--property", "reachable")
    assert code == 0, out
    assert "timers (Timeout): may fire or not at each tick" in out
    tree.write_text(tree.read_text(encoding="utf-8").replace('<Timeout msec="5000">', "<Inverter>")
                    .replace("</Timeout>", "</Inverter>"), encoding="utf-8")
    code, out = btrun("verify", str(tree), *PLUGIN, "--property", "reachable")
    assert code == 1 and "never ticked in any run: KeepDistance" in out


def test_api_is_exported(registry) -> None:
    import bt_interp.verify.model  # noqa: F401 - importing a submodule keeps bt_interp.verify callable
    res = bt_interp.verify(TREES / "general_mission.xml", ["reactive-safety"], registry=registry)
    assert isinstance(res, bt_interp.verify.VerifyResult) and res.exit_code == 0
    assert [r.name for r in res.results] == ["reactive-safety"]
    assert "verify" in bt_interp.__all__


def test_pre_commit_hook_runs_verify_on_its_args() -> None:
    """The `btrun-verify` hook as pre-commit runs it: its entry plus the config's `args:`, no file names."""
    import shlex
    import subprocess
    import sys

    import yaml
    hooks = {h["id"]: h for h in yaml.safe_load((ROOT / ".pre-commit-hooks.yaml").read_text(encoding="utf-8"))}
    hook = hooks["btrun-verify"]
    btrun_exe = str(Path(sys.executable).parent / "btrun")
    entry = shlex.split(hook["entry"])
    for tree, code in (("trees/auv_mission.xml", 0), ("trees/fragile_mission.xml", 1)):
        r = subprocess.run([btrun_exe, *entry[1:], tree], cwd=ROOT, capture_output=True, text=True, timeout=300)
        assert r.returncode == code, r.stdout + r.stderr


def test_github_action_verify_input(tmp_path: Path) -> None:
    import shutil

    from test_ci_recipes import run_action
    shutil.copytree(TREES, tmp_path / "trees")
    (r,) = run_action(tmp_path, {"verify": "trees/fragile_mission.xml"}, command="btrun verify")
    assert r.returncode == 1, r.stderr
    assert r.stdout.startswith("::error file=trees/fragile_mission.xml,line=1,col=1::verify reactive-safety: "
                               "violated at tick 2"), r.stdout
    (r,) = run_action(tmp_path, {"verify": "trees/auv_mission.xml"}, command="btrun verify")
    assert r.returncode == 0 and "every property holds" in r.stdout, r.stdout + r.stderr
    (r,) = run_action(tmp_path, {}, command="btrun verify")
    assert (r.returncode, r.stdout) == (0, "")


def test_hostile_spec_expressions(tmp_path: Path) -> None:
    spec = tmp_path / "s.yaml"
    deep = "(" * 300 + "ticked(NoLeaks)" + ")" * 300
    spec.write_text(f"properties:\n  - name: x\n    always: '{deep}'\n", encoding="utf-8")
    r = CliRunner().invoke(main, ["verify", str(TREES / "auv_mission.xml"), *PLUGIN, "--spec", str(spec)])
    assert r.exit_code == 2 and "nested more than 40 parentheses" in r.output, r.output
    nots = "not " * 400 + "ticked(NoLeaks)"
    spec.write_text(f"properties:\n  - name: x\n    never: '{nots[:990]}'\n", encoding="utf-8")
    r = CliRunner().invoke(main, ["verify", str(TREES / "auv_mission.xml"), *PLUGIN, "--spec", str(spec)])
    assert r.exit_code in (0, 1, 2) and "Traceback" not in r.output and "internal error" not in r.output, r.output


def test_trace_takes_one_tree(tmp_path: Path) -> None:
    r = CliRunner().invoke(main, ["verify", str(TREES / "auv_mission.xml"), str(TREES / "fragile_mission.xml"),
                                  *PLUGIN, "--trace", str(tmp_path / "c.jsonl")])
    assert r.exit_code == 2 and "--trace writes one counterexample" in r.output


def test_help_examples_run_as_written(tmp_path: Path) -> None:
    import shutil
    import subprocess
    import sys
    r = CliRunner().invoke(main, ["verify", "--help"])
    lines = r.output.split("Examples:")[1].split("Options:")[0].strip().splitlines()
    assert len(lines) == 3
    for name in ("trees", "docs", "plugins"):
        shutil.copytree(ROOT / name, tmp_path / name)
    env = {"PATH": str(Path(sys.executable).parent) + ":/usr/bin:/bin", "HOME": str(tmp_path)}
    codes = []
    for line in lines:
        p = subprocess.run(["bash", "-c", line.strip()], cwd=tmp_path, capture_output=True, text=True, env=env,
                           timeout=300)
        assert "Traceback" not in p.stdout + p.stderr and "internal error" not in p.stdout + p.stderr
        codes.append(p.returncode)
    assert codes == [0, 0, 0]  # the second line ends with the replay, which exits 0
    assert (tmp_path / "cex.jsonl").is_file()


def test_spec_sees_a_node_that_is_an_only_child(tmp_path: Path) -> None:
    """ticked()/returned() of an inner node under a decorator (not summarised on its own) are seen."""
    tree = tmp_path / "t.xml"
    tree.write_text("""<root BTCPP_format="4" main_tree_to_execute="M"><BehaviorTree ID="M">
      <ReactiveSequence><NoLeaks/><Inverter><ReactiveFallback name="Inner"><PayloadOn/><TurnOnPayload/>
      </ReactiveFallback></Inverter></ReactiveSequence></BehaviorTree></root>""", encoding="utf-8")
    spec = tmp_path / "s.yaml"
    spec.write_text("properties:\n  - name: inner-never\n    never: returned(Inner, SUCCESS)\n", encoding="utf-8")
    code, out = btrun("verify", str(tree), *PLUGIN, "--spec", str(spec))
    assert code == 1 and "inner-never  VIOLATED at tick 1" in out, out


def test_spec_running_atom(tmp_path: Path) -> None:
    spec = tmp_path / "s.yaml"
    spec.write_text("properties:\n  - name: halted-on-abort\n    never: running(KeepDistance) and bb.mission_aborted\n"
                    "  - name: never-keeps-distance\n    never: running(KeepDistance)\n", encoding="utf-8")
    code, out = btrun("verify", str(TREES / "auv_mission.xml"), *PLUGIN, "--spec", str(spec))
    assert code == 1, out
    assert any(line.split()[:2] == ["halted-on-abort", "holds"] for line in out.splitlines()), out
    assert "never-keeps-distance  VIOLATED at tick 1: the expression holds in this tick" in out


def test_a_state_limit_reached_is_not_decided_with_its_own_exit_code() -> None:
    """Stopped at --max-states, nothing is claimed: exit 6 (never 0, and not 4, a run's safe abort)."""
    tree = str(TREES / "auv_mission.xml")
    code, out = btrun("verify", tree, *PLUGIN, "--max-states", "5")
    assert code == bt_interp.core.errors.EXIT_INCOMPLETE == 6, out
    assert out.splitlines()[0].endswith("not decided: the exploration was incomplete (nothing is proved)")
    assert "  reactive-safety         UNKNOWN  (exploration incomplete)" in out.splitlines()
    assert "INCOMPLETE (state limit reached)" in out and " holds over every run" not in out
    code, out = btrun("verify", tree, *PLUGIN, "--max-states", "5", "--format", "json")
    d = json.loads(out)
    assert (code, d["verdict"], d["exit_code"]) == (6, "incomplete", 6)
    assert [p["holds"] for p in d["properties"] if p["name"] != "reachable"] == [None] * 5
    code, out = btrun("verify", tree, *PLUGIN, "--max-states", "5", "--format", "github")
    assert code == 6 and "::warning file=" in out and "verify reactive-safety: not decided (exploration incomplete)" in out
    # a counterexample found before the limit is still a counterexample: exit 1
    code, out = btrun("verify", str(TREES / "fragile_mission.xml"), *PLUGIN, "--max-states", "5")
    assert code == 1 and "reactive-safety         VIOLATED at tick 2" in out
