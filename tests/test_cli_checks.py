"""`btrun` checks before it flies, says what it flies against, and cleans up after itself."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from click.testing import CliRunner

from bt_interp.cli import main

REPO = Path(__file__).resolve().parent.parent
AUV = str(REPO / "trees" / "auv_mission.xml")

PLAIN = '''<root BTCPP_format="4" main_tree_to_execute="T">
  <BehaviorTree ID="T">
    <Sequence>
      <Script code="x := 1"/>
      <{leaf}/>
    </Sequence>
  </BehaviorTree>
</root>
'''

PLUGIN = '''
import time

def register(reg):
    @reg.condition("Raises")
    def raises():
        raise RuntimeError("boom")

    @reg.action("Blocks")
    def blocks(seconds: float = 0.25):
        time.sleep(seconds)            # a synchronous call that holds the tree
        return True

    @reg.action("BlocksLate")
    def blocks_late(blackboard, key: str, seconds: float):
        n = blackboard.get(key, 0) + 1
        blackboard[key] = n
        if n >= 2:                     # from the second tick on: the generated fast path runs it
            time.sleep(seconds)
        return True
'''


@pytest.fixture
def runner():
    return CliRunner()


@pytest.fixture
def plugin(tmp_path):
    p = tmp_path / "nodes.py"
    p.write_text(PLUGIN)
    return str(p)


def tree(tmp_path, leaf="AlwaysSuccess"):
    t = tmp_path / "t.xml"
    t.write_text(PLAIN.format(leaf=leaf))
    return str(t)


def assert_complete_trace(path) -> list[dict]:
    recs = [json.loads(line) for line in Path(path).read_text(encoding="utf-8").splitlines()]
    assert recs and recs[0]["type"] == "run" and recs[-1]["type"] == "summary", recs[-1:]
    return recs


def test_a_bad_plot_extension_is_refused_before_flying(runner, tmp_path):
    trace = tmp_path / "t.jsonl"
    r = runner.invoke(main, [AUV, "--sim", "--plot", str(tmp_path / "out.jpg"), "--trace", str(trace)])
    assert r.exit_code == 2
    assert f"Invalid value for --plot: cannot write a plot to '{tmp_path / 'out.jpg'}': use .png or .svg" in r.output
    assert "outcome:" not in r.output and not trace.exists()       # nothing flew


@pytest.mark.parametrize("case,code", [("load error", 2), ("strict", 3), ("ok", 1)])
def test_plot_leaves_no_temporary_trace_whatever_the_exit(runner, tmp_path, plugin, monkeypatch, case, code):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    if case == "load error":
        t = tmp_path / "bad.xml"
        t.write_text("<root BTCPP_format='4'><BehaviorTree ID='T'><Nope/></BehaviorTree></root>")
        args = [str(t)]
    elif case == "strict":
        args = [tree(tmp_path, "Raises"), "--strict"]
    else:
        args = [tree(tmp_path, "Raises")]
    r = runner.invoke(main, args + ["--plugin", plugin, "--no-default-plugins", "--ticks", "2", "--sim",
                                    "--plot", str(tmp_path / "p.png")])
    assert r.exit_code == code, r.output
    assert list(tmp.iterdir()) == []
    assert (tmp_path / "p.png").exists() == (case == "ok")


def test_strict_hint_does_not_say_run_with_strict(runner, tmp_path, plugin):
    r = runner.invoke(main, [tree(tmp_path, "Raises"), "--plugin", plugin, "--no-default-plugins", "--strict"])
    assert r.exit_code == 3
    assert "error: node 'T/Raises' raised RuntimeError: boom" in r.output
    assert "run with --strict" not in r.output
    assert "hint: --strict stops the run at the first plugin error" in r.output


def test_quiet_on_a_terminal_shows_progress_and_does_not_crash(tmp_path):
    import pty
    import threading
    master, slave = pty.openpty()
    chunks: list[bytes] = []

    def drain() -> None:
        # read the terminal while btrun writes to it, as a terminal does: a pty nobody reads holds
        # a few KiB, and a slow (loaded) run's progress updates then block btrun's writes for good
        while True:
            try:
                chunk = os.read(master, 65536)
            except OSError:
                return
            if not chunk:
                return
            chunks.append(chunk)

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    try:
        p = subprocess.run([sys.executable, "-m", "bt_interp.cli", AUV, "--sim", "-q"], cwd=REPO, stdout=subprocess.PIPE,
                           stderr=slave, text=True, timeout=300)
        os.close(slave)
        slave = -1
        reader.join(timeout=30)
    finally:
        if slave != -1:
            os.close(slave)
        os.close(master)
    text = b"".join(chunks).decode(errors="replace")
    assert p.returncode == 0, text
    assert "internal error" not in text and "_next_progress" not in text
    assert "outcome: mission finalised" in p.stdout


def test_replay_of_a_tree_file_is_a_usage_error(runner):
    r = runner.invoke(main, ["replay", AUV])
    assert r.exit_code == 2
    assert "is a tree file, not a trace" in r.output and "--trace run.jsonl" in r.output


def test_replay_of_a_non_trace_is_a_usage_error(runner, tmp_path):
    f = tmp_path / "x.jsonl"
    f.write_text('{"a": 1}\n')
    r = runner.invoke(main, ["replay", str(f)])
    # the trace reader locates the first record that is not one (issue 10's per-line checks)
    assert r.exit_code == 2 and f"{f}:1:1: error: record has no \"type\" string" in r.output


def test_a_vehicle_tree_without_a_backend_is_refused_with_a_hint(runner, tmp_path):
    trace = tmp_path / "t.jsonl"
    r = runner.invoke(main, [AUV, "--trace", str(trace)])
    assert r.exit_code == 2
    assert "drive a vehicle, and no backend was chosen" in r.output
    assert "hint: add --sim (the built-in simulator) or --backend MODULE:FACTORY" in r.output
    assert "trees/auv/" in r.output and ": error: the tree's nodes '" in r.output   # located at the first one
    assert not trace.exists()


def test_without_a_backend_btrun_says_which_it_uses(runner, tmp_path):
    trace = tmp_path / "t.jsonl"
    r = runner.invoke(main, [tree(tmp_path), "--trace", str(trace)])
    assert r.exit_code == 0
    assert "backend: none: a vehicle that does nothing, in wall-clock time" in r.output
    assert_complete_trace(trace)


def test_a_blocking_synchronous_plugin_is_reported_once_with_node_and_time(runner, tmp_path, plugin):
    t = tmp_path / "blocks.xml"
    t.write_text('''<root BTCPP_format="4" main_tree_to_execute="T">
  <BehaviorTree ID="T">
    <Repeat num_cycles="2">
      <Timeout msec="10">
        <Blocks/>
      </Timeout>
    </Repeat>
  </BehaviorTree>
</root>
''')
    trace = tmp_path / "t.jsonl"
    r = runner.invoke(main, [str(t), "--plugin", plugin, "--no-default-plugins", "--rate", "100", "--trace",
                             str(trace), "--json"])
    assert r.exit_code == 0, r.output
    warn = f"{t}:5:9: warning: node 'T/Timeout/Blocks' held the tree for "
    assert r.output.count(warn) == 1, r.output                # twice blocked, reported once
    assert " in one synchronous call (tick 1, t=" in r.output and "x the tick period (0.01 s)" in r.output
    assert "make it a generator action that yields while it waits" in r.output
    recs = assert_complete_trace(trace)
    (over,) = recs[-1]["overruns"]
    assert (over["node"], over["id"], over["where"], over["period"]) == ("T/Timeout/Blocks", "Blocks", f"{t}:5:9", 0.01)
    assert over["seconds"] > 0.1                              # more than the 10-period threshold


def test_the_overrunning_node_is_found_in_the_fast_path_among_siblings_of_the_same_plugin(tmp_path, plugin):
    from bt_interp.run.runner import RunOptions, run_file
    t = tmp_path / "siblings.xml"
    t.write_text('''<root BTCPP_format="4" main_tree_to_execute="T">
  <BehaviorTree ID="T">
    <Repeat num_cycles="3">
      <Sequence>
        <BlocksLate name="quick" key="q" seconds="0.0"/>
        <BlocksLate name="slow" key="s" seconds="0.25"/>
      </Sequence>
    </Repeat>
  </BehaviorTree>
</root>
''')
    seen = []
    res = run_file(RunOptions(file=str(t), plugins=(plugin,), default_plugins=False, rate=100), on_overrun=seen.append)
    assert res.exit_code == 0 and res.ticks == 3             # ticks 2 and 3 run the generated fast path
    assert [(o["node"], o["where"]) for o in seen] == [("T/Sequence/slow", f"{t}:6:9")]
    assert seen[0]["tick"] == 2
    assert res.overruns == seen
