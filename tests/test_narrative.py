"""The narrative and the summary: what they say must be what happened (issue 18)."""

from __future__ import annotations

import json
import re
import textwrap

import pytest

from click.testing import CliRunner

from bt_interp.cli import main

AUV = "trees/auv_mission.xml"


def lines_of(output: str) -> list[str]:
    """Narrative lines without their number and time: '  3.     0.3s  Quick: ...' -> 'Quick: ...'."""
    return [m.group(1) for m in re.finditer(r"^\s*\d+\.\s+\S+  (.*)$", output, re.M)]


def test_timeout_retry_and_fallback_outcomes_are_narrated(tmp_path):
    f = tmp_path / "t.xml"
    f.write_text(textwrap.dedent("""
        <root BTCPP_format="4" main_tree_to_execute="T">
          <BehaviorTree ID="T">
            <Fallback name="Either">
              <Timeout msec="300" name="Quick"><Sleep msec="1000"/></Timeout>
              <RetryUntilSuccessful num_attempts="2"><AlwaysFailure/></RetryUntilSuccessful>
            </Fallback>
          </BehaviorTree>
        </root>"""))
    r = CliRunner().invoke(main, [str(f), "--sim", "--no-default-plugins"])
    assert r.exit_code == 1
    assert lines_of(r.output) == ["Sleep running", "Quick: Timeout fired, Sleep halted", "AlwaysFailure failed",
                                  "RetryUntilSuccessful: retries exhausted",
                                  "Either: every child failed, the last one RetryUntilSuccessful"]
    # a tree without the mission's phases: what the tree returned, no waypoints
    tail = r.output.splitlines()
    assert "outcome: tree returned FAILURE" in tail
    assert "distance: 0 m   battery: 95%" in tail
    assert not any("waypoints" in line or "finalised" in line for line in tail)


def test_a_timeout_whose_child_failed_is_not_said_to_have_fired(tmp_path):
    f = tmp_path / "t.xml"
    f.write_text('<root BTCPP_format="4"><BehaviorTree ID="T"><Timeout msec="300"><AlwaysFailure/></Timeout>'
                 '</BehaviorTree></root>')
    r = CliRunner().invoke(main, [str(f), "--sim", "--no-default-plugins"])
    assert lines_of(r.output) == ["AlwaysFailure failed"]


def test_non_mission_tree_that_succeeds_under_sim_is_not_a_finalised_mission(tmp_path):
    f = tmp_path / "t.xml"
    f.write_text('<root BTCPP_format="4"><BehaviorTree ID="T"><AlwaysSuccess/></BehaviorTree></root>')
    r = CliRunner().invoke(main, [str(f), "--sim", "--no-default-plugins", "--json"])
    assert r.exit_code == 0
    assert json.loads(r.stdout)["outcome"] == "tree returned SUCCESS"
    r = CliRunner().invoke(main, [str(f), "--sim", "--no-default-plugins"])
    assert r.output.splitlines()[2] == "outcome: tree returned SUCCESS"


def test_replay_shows_what_the_run_showed(tmp_path):
    trace = tmp_path / "leak.jsonl"
    live = CliRunner().invoke(main, [AUV, "--sim", "--scenario", "leak", "--trace", str(trace)])
    assert live.exit_code == 4                       # a safe abort: aborted and surfaced
    rep = CliRunner().invoke(main, ["replay", str(trace)])
    assert rep.exit_code == 0
    head, *rest = rep.output.splitlines()
    assert head == f"replay of {AUV} (tree AUVMission, scenario leak, seed 1)"
    assert rest == live.output.splitlines()
    assert "distance: 767 m   waypoints reached: 2 (believed: 2)   battery: 93%" in rest
    # the same for the default scenario and an explicit seed
    CliRunner().invoke(main, [AUV, "--sim", "--seed", "7", "--ticks", "5", "--trace", str(trace)])
    rep = CliRunner().invoke(main, ["replay", str(trace)])
    assert rep.output.splitlines()[0] == f"replay of {AUV} (tree AUVMission, scenario nominal, seed 7)"


@pytest.mark.parametrize("battery,said", [(0.953, "battery: 95%"), (float("nan"), "battery: unknown"),
                                          (None, "battery: unknown"), (float("inf"), "battery: unknown")])
def test_an_unknown_battery_is_said_unknown_not_nan_percent(battery, said):
    from bt_interp.render.narrative import summary_lines
    lines = summary_lines({"outcome": "aborted", "status": "FAILURE", "ticks": 3,
                           "summary": {"distance": 12.0, "battery": battery, "faults": []}, "mission": False})
    (line,) = [x for x in lines if x.startswith("distance:")]
    assert line == f"distance: 12 m   {said}", lines
    assert "nan" not in "\n".join(lines)
