"""mission_bench --split measures what it says: the parts of one mission, counted call by call.

Correctness of the benchmark code on a short scenario (a fault aborts the mission in about 3,000
ticks), never speed.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import mission_bench  # noqa: E402

from bt_interp.backends.sim import Simulator  # noqa: E402
from bt_interp.backends.sim.pilot import ScriptedPilot  # noqa: E402
from bt_interp.run.runner import RunOptions, make_registry, run_file  # noqa: E402
from bt_interp.engine.tree import Tree  # noqa: E402

SHORT = "fault_under_altitude"


def test_split_counts_every_tick_and_step_of_the_run_and_puts_the_methods_back():
    originals = (Tree.tick, Simulator.step, ScriptedPilot.tick)
    split = mission_bench.split_tree_run(SHORT, trace=False)
    res = run_file(RunOptions(file=mission_bench.TREE, sim=True, scenario=SHORT, rate=10.0),
                   registry=make_registry())
    assert split["ticks"] == res.ticks > 1000
    assert split["steps"] == res.ticks - 1          # the world steps between ticks, not after the last
    assert all(split[k] > 0 for k in ("load", "tick", "step", "loop"))
    assert split["load"] + split["tick"] + split["step"] + split["loop"] == pytest.approx(split["total"])
    assert (Tree.tick, Simulator.step, ScriptedPilot.tick) == originals


def test_a_tree_ticked_between_the_pilots_ticks_is_left_out_of_the_pilots_counts():
    alone = mission_bench.split_pilot_run(SHORT)
    between = mission_bench.split_pilot_run(SHORT, tree_between=True)
    assert alone["ticks"] == between["ticks"] > 1000 and alone["steps"] == between["steps"] == alone["ticks"]
    assert between["loop"] > 0 and between["tick"] > 0


def test_split_prints_one_row_per_run(capsys):
    mission_bench.print_split(SHORT, 1)
    out = capsys.readouterr().out.splitlines()
    assert [line for line in out if not line.startswith("#")][0].split()[:2] == ["run", "total"]
    names = [line[:28].strip() for line in out if not line.startswith("#")][1:]
    assert names == ["tree, trace on", "tree, trace off", "scripted pilot (no tree)", "pilot, a tree ticked between"]


def test_ops_counts_are_deterministic_cover_every_tick_and_put_the_methods_back():
    originals = (Tree.tick, Simulator.step, ScriptedPilot.tick)
    tracer = sys.gettrace()
    a = mission_bench.ops_tree_run(SHORT, ticks=40)
    b = mission_bench.ops_tree_run(SHORT, ticks=40)
    assert a == b                                   # the same bytecodes, whatever the machine's load
    assert a["ticks"] == 40 and a["steps"] == 39 and a["outcome"] == "tick limit"
    assert all(a[k] > 0 for k in ("load", "tick", "step", "loop"))
    pilot = mission_bench.ops_pilot_run(SHORT, ticks=40)
    assert pilot["ticks"] == pilot["steps"] == 40 and pilot["tick"] > 0 and pilot["step"] > 0
    assert (Tree.tick, Simulator.step, ScriptedPilot.tick) == originals
    assert sys.gettrace() is tracer


def test_ops_prints_one_row_per_run_and_the_ratio(capsys):
    mission_bench.main(["--ops", "--ticks", "20", "--scenario", SHORT])
    out = [line for line in capsys.readouterr().out.splitlines() if not line.startswith("#")]
    assert out[0].split()[:5] == ["run", "tick", "step", "loop", "total"]
    assert [line[:28].strip() for line in out[1:3]] == ["tree, trace off", "scripted pilot (no tree)"]
    assert [int(line.split()[-2]) for line in out[1:3]] == [20, 20]
    assert out[3].startswith("bytecodes a tick, pilot / tree: ") and out[3].split()[6].endswith("x")
