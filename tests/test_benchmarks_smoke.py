"""The benchmarks measure what they say: tree shapes, node-tick counts, generated files.

Tiny sizes, one build each; correctness of the benchmark code, never speed.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest
from lxml import etree

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import common  # noqa: E402
import load_bench  # noqa: E402
import tick_bench  # noqa: E402

needs_py_trees = pytest.mark.skipif(not tick_bench.py_trees_available(),
                                    reason="py_trees not installed")
needs_btcpp = pytest.mark.skipif(not tick_bench.btcpp_available(),
                                 reason="behaviortreepy not installed")
needs_bt_interp = pytest.mark.skipif(not tick_bench.bt_interp_available(),
                                     reason="bt_interp runtime not importable yet")

# (shape, node-ticks per tree tick for the first three ticks, leaf ticks for the same)
SMALL = [
    (common.wide(10), [31, 31, 31], [20, 20, 20]),  # 1 + 10 fallbacks + 20 leaves
    (common.deep(5), [6, 6, 6], [1, 1, 1]),  # 5 sequences + the running leaf
    # fallback 1: fail, succeed (action untouched); fallback 2: 3 fail, action RUNNING,
    # then resumed at its action: 1 + 2 + (2 + 3) + 1, then 1 + 2 + 2 + 1
    (common.auv((2, 3)), [9, 6, 6], [6, 3, 3]),
    (common.auv(), [33, 27, 27], [27, 21, 21]),
]
FINAL_STATUS = {"wide": "SUCCESS", "deep": "RUNNING", "auv": "RUNNING"}


def test_default_shapes_are_the_documented_ones():
    wide, deep, auv = common.shapes()
    assert (wide.node_count(), wide.node_ticks) == (3001, 3001)
    assert (deep.node_count(), deep.node_ticks) == (201, 201)
    assert (auv.node_count(), auv.first_tick_node_ticks, auv.node_ticks) == (37, 33, 27)
    assert auv.root.kind == "ReactiveSequence"
    assert [len(fb.children) for fb in auv.root.children] == [5, 6, 7, 6, 7]


@pytest.mark.parametrize("shape,nodes,leaves", SMALL, ids=lambda v: getattr(v, "name", ""))
def test_shape_definitions_match_the_counts(shape, nodes, leaves):
    assert [shape.first_tick_node_ticks, shape.node_ticks, shape.node_ticks] == nodes
    assert [tick_bench.leaf_ticks(shape, True), tick_bench.leaf_ticks(shape)] == leaves[:2]


@pytest.mark.parametrize("leaves", common.LEAF_VARIANTS)
def test_xml_has_one_element_per_node(leaves):
    shape = common.auv((2, 3))
    root = etree.fromstring(common.to_xml(shape, leaves).encode())
    body = root.find("BehaviorTree")
    assert root.get("BTCPP_format") == "4" and body.get("ID") == "Main"
    assert sum(1 for _ in body.iter()) - 1 == shape.node_count()
    tags = [e.tag for e in body.iter()][1:]
    if leaves == "builtins":
        assert tags.count("AlwaysFailure") == 4 and tags.count("Sleep") == 1
    else:
        model = {e.get("ID"): e.tag for e in root.find("TreeNodesModel")}
        assert model["CondFailure"] == "Condition" and model["ActRunning"] == "Action"
        assert tags.count("CondFailure") == 4 and tags.count("ActRunning") == 1


@needs_py_trees
@pytest.mark.parametrize("shape,nodes,leaves", SMALL, ids=lambda v: getattr(v, "name", ""))
def test_py_trees_ticks_every_node_the_shape_defines(shape, nodes, leaves):
    assert tick_bench.py_trees_tick_counts(shape) == nodes
    counter = [0]
    root = tick_bench.build_py_trees(shape, counter)
    seen = []
    for _ in range(3):
        counter[0] = 0
        root.tick_once()
        seen.append(counter[0])
    assert seen == leaves
    assert root.status.name == FINAL_STATUS[shape.name]


@needs_btcpp
@pytest.mark.parametrize("shape,nodes,leaves", SMALL, ids=lambda v: getattr(v, "name", ""))
def test_btcpp_ticks_every_leaf_the_shape_defines(shape, nodes, leaves):
    assert tick_bench.btcpp_leaf_tick_counts(shape) == leaves


@needs_btcpp
@pytest.mark.parametrize("leaves", common.LEAF_VARIANTS)
@pytest.mark.parametrize("shape", [common.wide(10), common.deep(5), common.auv((2, 3))],
                         ids=lambda s: s.name)
def test_btcpp_trees_reach_the_shape_status(shape, leaves):
    _factory, tree = tick_bench.build_btcpp(shape, leaves)
    statuses = [tree.tick_exactly_once().name for _ in range(3)]
    assert statuses == [FINAL_STATUS[shape.name]] * 3


@needs_bt_interp
@pytest.mark.parametrize("shape,nodes,leaves", SMALL, ids=lambda v: getattr(v, "name", ""))
def test_bt_interp_ticks_every_node_the_shape_defines(shape, nodes, leaves):
    assert tick_bench.bt_interp_tick_counts(shape, "callbacks") == nodes
    assert tick_bench.bt_interp_tick_counts(shape, "builtins") == nodes
    assert tick_bench.bt_interp_leaf_tick_counts(shape) == leaves


@needs_bt_interp
@pytest.mark.parametrize("leaves", common.LEAF_VARIANTS)
@pytest.mark.parametrize("shape", [common.wide(10), common.deep(5), common.auv((2, 3))],
                         ids=lambda s: s.name)
def test_bt_interp_trees_reach_the_shape_status(shape, leaves):
    trace: list = []
    tree = tick_bench.build_bt_interp(shape, leaves, trace)
    statuses = [tree.tick().name for _ in range(3)]
    assert statuses == [FINAL_STATUS[shape.name]] * 3
    assert trace, "the listener saw no status change"


def test_load_generator_produces_exactly_the_requested_nodes():
    gen = load_bench.generate(200, legs=3)
    assert load_bench.count_instances(gen) == 200
    root = etree.fromstring(gen.to_xml().encode())
    trees = root.findall("BehaviorTree")
    assert [t.get("ID") for t in trees] == ["Mission", "Leg0", "Leg1", "Leg2"]
    # elements in tree bodies (SubTree references counted once each) == instances
    assert sum(sum(1 for _ in t.iter()) - 1 for t in trees) == 200
    declared = {e.get("ID") for e in root.find("TreeNodesModel")}
    used = {e.tag for t in trees for e in t.iter()}
    assert used & set(load_bench.CONDITIONS + load_bench.ACTIONS) <= declared
    with pytest.raises(ValueError, match="too few"):
        load_bench.generate(20, legs=10)


def test_load_generator_is_deterministic():
    assert load_bench.generate(300).to_xml() == load_bench.generate(300).to_xml()


@needs_py_trees
def test_py_trees_builds_the_generated_tree_node_for_node():
    gen = load_bench.generate(300, legs=4)
    assert load_bench.py_trees_count(load_bench.build_py_trees(gen)) == 300


@needs_btcpp
def test_btcpp_loads_the_generated_file():
    gen = load_bench.generate(300, legs=4)
    tree = load_bench.btcpp_factory().create_tree_from_text(gen.to_xml())
    assert tree.root_node().name() == "mission"


@needs_bt_interp
@pytest.mark.skipif(not tick_bench.bt_interp_can_parse(),
                    reason="bt_interp.formats cannot parse XML yet")
def test_bt_interp_loads_the_generated_file():
    import bt_interp

    gen = load_bench.generate(300, legs=4)
    tree = bt_interp.loads(gen.to_xml(), registry=load_bench.bt_interp_registry(),
                           clock=bt_interp.ManualClock())
    assert tree.tick() is not None


@needs_bt_interp
def test_bt_interp_builds_the_generated_model_node_for_node():
    import bt_interp

    gen = load_bench.generate(300, legs=4)
    tree = bt_interp.build(load_bench.to_document(gen), load_bench.bt_interp_registry(),
                           clock=bt_interp.ManualClock(), validate=False)
    assert len(list(tree.root.iter_nodes())) == 300
    assert tree.root.name == "mission"


@needs_btcpp
@needs_bt_interp
def test_load_instructions_child_loads_each_implementation(tmp_path):
    """The valgrind benchmark's child process (run here without valgrind): every kind loads."""
    import subprocess
    import load_instructions
    xml = tmp_path / "tree.xml"
    xml.write_text(load_bench.generate(200, legs=3).to_xml())
    child = tmp_path / "child.py"
    child.write_text(load_instructions.CHILD.format(here=str(Path(load_instructions.__file__).parent)))
    for what in ("btcpp", "loads", "parse", "build"):
        done = subprocess.run([sys.executable, str(child), what, "2", str(xml)], capture_output=True, text=True)
        assert done.returncode == 0, (what, done.stderr[-2000:])


def test_startup_bench_times_a_real_btrun_run_and_its_peer():
    import startup_bench
    res = startup_bench.measure(startup_bench.btrun_command("trees/auv_mission.xml"), startup_bench.PEER, runs=1,
                                warmup=0)
    assert res["runs"] == 1 and res["btrun_cpu_s"] > 0 and res["peer_cpu_s"] > 0
    assert res["ratio_cpu"] == res["btrun_cpu_s"] / res["peer_cpu_s"]


def test_startup_bench_times_btrun_validate_against_the_same_peer_runs():
    import startup_bench
    res = startup_bench.measure(startup_bench.btrun_command("trees/auv_mission.xml"), startup_bench.PEER, runs=1,
                                warmup=0, others={"validate": startup_bench.validate_command("trees/auv_mission.xml")})
    assert res["validate_cpu_s"] > 0
    assert res["ratio_validate_cpu"] == res["validate_cpu_s"] / res["peer_cpu_s"]


def test_groot_bench_runs_and_prints_its_ratios(capsys):
    pytest.importorskip("zmq")
    pytest.importorskip("msgpack")
    import groot_bench

    assert groot_bench.main(["--rounds", "1", "--round-seconds", "0.01"]) == 0
    out = capsys.readouterr().out
    assert "bt_interp + Publisher (connected)" in out
    assert "bt_interp with a connected publisher:" in out and "x the speed without" in out
    if tick_bench.btcpp_available():
        assert "BT.CPP + Groot2Publisher (connected)" in out and "not measured" not in out


# --- scale_bench: its shapes have the stated size and depth, every node entered per tick ---------

@pytest.mark.parametrize("make,n", [("wide", 100), ("wide", 1000), ("chain", 100), ("chain", 1000),
                                    ("chain", 10_000), ("legs", 1000)])
def test_scale_shapes_have_the_stated_node_count(make, n):
    import scale_bench

    case = scale_bench.MAKERS[make](n)
    assert (case.shape, case.nodes) == (make, n)
    root = etree.fromstring(case.text.encode())
    trees = root.findall("BehaviorTree")
    # every tree is used once, so elements in tree bodies (SubTree nodes included) == instances
    assert sum(sum(1 for _ in t.iter()) - 1 for t in trees) == n
    if make == "chain":
        levels = scale_bench.chain_levels(n)
        assert [t.get("ID") for t in trees] == [f"L{i}" for i in range(levels)]
        assert [len(t.findall(".//SubTree")) for t in trees] == [1] * (levels - 1) + [0]
        assert [t.find("Sequence")[-1].get("ID") for t in trees[:-1]] == [f"L{i}" for i in range(1, levels)]


def test_scale_shapes_refuse_sizes_they_cannot_make():
    import scale_bench

    with pytest.raises(ValueError, match="do not split"):
        scale_bench.chain(1001)
    with pytest.raises(ValueError, match="at least 2"):
        scale_bench.wide(1)


@needs_bt_interp
@pytest.mark.parametrize("make,n", [("wide", 100), ("chain", 100), ("chain", 1000)])
def test_scale_shapes_bt_interp_enters_every_node_each_tick(make, n):
    import bt_interp
    from bt_interp.formats import expansion
    from bt_interp.engine import fastpath
    import scale_bench

    case = scale_bench.MAKERS[make](n)
    with fastpath.disabled():
        tree = bt_interp.loads(case.text, clock=bt_interp.ManualClock())
    nodes = list(tree.root.iter_nodes())
    assert len(nodes) == n
    assert expansion.expand_sizes(tree.document)[tree.tree_id].depth == case.depth
    counter = tick_bench.count_node_ticks(nodes)
    for _ in range(2):
        counter[0] = 0
        assert tree.tick().name == "SUCCESS"
        assert counter[0] == n
    fast = bt_interp.loads(case.text, clock=bt_interp.ManualClock())
    assert [fast.tick().name for _ in range(2)] == ["SUCCESS", "SUCCESS"]


@needs_btcpp
@pytest.mark.parametrize("make,n", [("wide", 100), ("chain", 1000)])
def test_scale_shapes_btcpp_loads_and_succeeds(make, n):
    import behaviortreepy as bt
    import scale_bench

    tree = bt.BehaviorTreeFactory().create_tree_from_text(scale_bench.MAKERS[make](n).text)
    assert [tree.tick_exactly_once().name for _ in range(2)] == ["SUCCESS", "SUCCESS"]


@needs_btcpp
@needs_bt_interp
def test_scale_bench_children_report_memory_and_times(tmp_path):
    """The real child processes on a small case: both implementations load, memory and times come back."""
    import scale_bench

    ns = type("A", (), {"mem_limit_gb": 4.0, "timeout": 120.0, "rounds": 1, "round_seconds": 0.01})()
    res = scale_bench.measure(scale_bench.chain(100), ns, str(tmp_path), lambda s: None)
    assert list(tmp_path.iterdir()) == []
    for impl in scale_bench.IMPLS:
        r = res["impl"][impl]
        assert "error" not in r, r
        assert r["load_ms"] > 0 and r["tick_ns_per_node"] > 0 and r["peak_mib"] >= 0
    table = scale_bench.report([res])
    assert "chain" in table and "FAILED" not in table
    assert any("not measured (case not run)" in g for g in scale_bench.goals([res]))


@needs_btcpp
@needs_bt_interp
def test_scale_bench_reports_a_child_that_runs_out_of_memory(tmp_path):
    import scale_bench

    # a 100k-node load needs more than 80 MB of address space (imports included) in either one
    # (100 MB until a short load stopped importing jsonschema-rs, issue 17: bt_interp then fit)
    ns = type("A", (), {"mem_limit_gb": 0.08, "timeout": 120.0, "rounds": 1, "round_seconds": 0.01})()
    res = scale_bench.measure(scale_bench.wide(100_000), ns, str(tmp_path), lambda s: None)
    # CPython mostly says MemoryError when an allocation fails under RLIMIT_AS; a C path that returns
    # NULL without setting one (seen now and then in both implementations' children) says SystemError
    out_of_memory = ("exit 1: MemoryError", "exit 1: SystemError: error return without exception set")
    for impl in scale_bench.IMPLS:
        assert res["impl"][impl]["error"].startswith(out_of_memory), res
    table = scale_bench.report([res])
    bt_cpp = res["impl"]["BT.CPP"]["error"]
    assert table.count("FAILED") == 2 and f"wide 100,000 BT.CPP: {bt_cpp}" in table


def test_scale_bench_reports_a_case_that_blew_up():
    import scale_bench

    res = {"shape": "chain", "nodes": 100_000, "depth": 200, "impl": {
        "bt_interp": {"load_ms": 10.0, "peak_mib": 5.0, "held_mib": 5.0},
        "BT.CPP": {"error": "killed by signal 9"}}}
    table = scale_bench.report([res])
    assert "FAILED" in table and "- chain 100,000 BT.CPP: killed by signal 9" in table
    assert "Goal: load time of the 100k-node SubTree chain under 1.5x of BT.CPP: not measured " \
           "(BT.CPP failed: killed by signal 9)" in scale_bench.goals([res])


# --- campaign_bench: the idle-core check and the CPU a campaign's workers use ---------------------

WORKER_SCRIPT = """\
import multiprocessing as mp, sys, time

def burn(_):
    t0 = time.process_time()
    while time.process_time() - t0 < 0.6:
        pass
    return time.process_time()

if __name__ == "__main__":
    ctx = mp.get_context("forkserver")  # as LocalPool: the worker is not this process's child
    p = ctx.Process(target=burn, args=(0,))
    q = ctx.Process(target=burn, args=(0,))
    p.start(); q.start(); p.join(); q.join()
    open(sys.argv[1], "w").write(str(p.exitcode + q.exitcode))
"""


@pytest.mark.skipif(not Path("/proc/stat").exists(), reason="needs Linux /proc")
def test_campaign_bench_counts_the_cpu_of_forkserver_workers(tmp_path):
    import campaign_bench

    script = tmp_path / "w.py"
    script.write_text(WORKER_SCRIPT)
    res = campaign_bench.run_cli([sys.executable, str(script), str(tmp_path / "done")])
    assert res["returncode"] == 0 and (tmp_path / "done").read_text() == "0"
    # two workers burnt 0.6 s of CPU each; each process's last 0.2 s may be missed
    assert res["cpu_s"] >= 2 * 0.6 - 2 * 0.25, res
    assert 0 <= res["others_cores"] <= (os.cpu_count() or 1) and 0 < res["busy_cores"] <= (os.cpu_count() or 1)


def test_campaign_bench_reports_a_speedup_only_on_two_idle_cores():
    import campaign_bench as cb

    assert cb.speedup_verdict(1.95, [0.05, 0.1]) is None
    why = cb.speedup_verdict(0.4, [0.05, 1.3])
    assert why.startswith("only 0.40 cores were idle before the runs (needed 1.8); "
                          "other processes used 1.30 cores during a timed run (allowed 0.2); load average ")
    assert cb.speedup_verdict(1.9, [0.5]).startswith("other processes used 0.50 cores")
    idle = cb.idle_cores(0.05)
    assert 0 <= idle <= (os.cpu_count() or 1)


@needs_btcpp
@needs_bt_interp
def test_scale_bench_stages_time_each_part_of_loads():
    import scale_bench

    got = dict(scale_bench.stages("chain", 100, 1))
    assert list(got)[:2] == ["BT.CPP create_tree_from_text", "bt_interp loads"]
    assert "  reader (formats.parse_with_shapes)" in got and any(k.startswith("  build_tree") for k in got)
    assert all(v > 0 for v in got.values())


@needs_bt_interp
def test_scale_child_times_loads_in_cpu_time_when_asked(tmp_path, monkeypatch):
    import time

    import scale_bench

    case = scale_bench.wide(100)
    path = tmp_path / "wide.xml"
    path.write_text(case.text)
    calls = []
    real = time.process_time
    monkeypatch.setattr(time, "process_time", lambda: calls.append(1) or real())
    out = scale_bench.child_time(["bt_interp"], "wide", str(path), case.nodes, 2, 0.01, cpu=True)
    assert len(out["bt_interp"]["load_rounds_ms"]) == 2
    assert len(calls) == 4  # the two timed loads, start and end, on the CPU clock
    calls.clear()
    scale_bench.child_time(["bt_interp"], "wide", str(path), case.nodes, 2, 0.01)
    assert calls == []


def test_leaf_forms_bench_counts_every_form_and_prints_each_against_btcpp(capsys):
    import leaf_forms_bench as lf
    shape = common.auv()
    # every bt_interp form calls its 21 leaves a tick (the counter sees the functions' own code)
    for form, (yes, no) in lf.FORMS.items():
        tree = lf.load(shape, lf.registry_for(form))
        counts = lf.leaf_calls_per_tick(tree, {yes.__code__, no.__code__, lf.running.__code__}, ticks=3)
        assert counts[1:] == [lf.LEAF_TICKS, lf.LEAF_TICKS], (form, counts)
        assert str(tree.tick()) == "RUNNING"
    # a form whose leaves are not all called is an error row, not a rate
    tree = lf.load(shape, lf.registry_for(lf.PLAIN))
    assert lf.leaf_calls_per_tick(tree, {lf.true_plain.__code__}, ticks=2)[1] == 4
    assert lf.main(["--rounds", "1", "--round-seconds", "0.005"]) == 0
    out = capsys.readouterr().out
    assert "bt_interp def f(): return bt_interp.Status.SUCCESS" in out and "the engine" in out
    if tick_bench.btcpp_available():
        assert "BT.CPP built-in leaves" in out and "1.00x" in out
