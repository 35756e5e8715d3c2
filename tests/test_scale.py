"""Issue 17, scale: a node's path is made from its parent and segment when read, so a tree's memory
is O(nodes), not O(nodes x depth), and every path is the string it always was."""

from __future__ import annotations

import gc
import sys
import tracemalloc
from pathlib import Path

import pytest

import bt_interp
from bt_interp import ManualClock, Registry
from bt_interp.nodes.base import LeafNode
from bt_interp.core.status import Status

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import scale_bench  # noqa: E402

TEXT = """<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence name="top">
      <AlwaysSuccess/>
      <AlwaysSuccess/>
      <SubTree ID="Sub"/>
      <Inverter><AlwaysFailure name="f"/></Inverter>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Sub">
    <Fallback>
      <AlwaysFailure/>
      <SubTree ID="Leaf" name="deep"/>
    </Fallback>
  </BehaviorTree>
  <BehaviorTree ID="Leaf"><Probe/></BehaviorTree>
</root>
"""
PATHS = ["Main", "Main/AlwaysSuccess#1", "Main/AlwaysSuccess#2", "Main/Sub",
         "Main/Sub/Fallback", "Main/Sub/Fallback/AlwaysFailure", "Main/Sub/Fallback/deep",
         "Main/Sub/Fallback/deep/Probe", "Main/Inverter", "Main/Inverter/f"]


def registry(seen=None, fail=False):
    reg = Registry()

    @reg.condition("Probe")
    def probe() -> bool:
        if fail:
            raise RuntimeError("probe broke")
        return False

    return reg


def test_every_node_path_is_the_full_string_parent_by_parent():
    tree = bt_interp.loads(TEXT, registry=registry(), clock=ManualClock())
    nodes = list(tree.root.iter_nodes())
    assert [n.path for n in nodes] == PATHS
    assert [n.path for n in tree.nodes] == [n.path for n in nodes]  # the builder's list: same nodes
    # no node but a SubTree (whose path names its blackboard) holds its path until it is read;
    # a leaf never keeps it
    fresh = bt_interp.loads(TEXT, registry=registry(), clock=ManualClock())
    assert [vars(n)["path"] for n in fresh.root.iter_nodes() if "path" in vars(n)] == ["Main/Sub",
                                                                                    "Main/Sub/Fallback/deep"]
    [n.path for n in fresh.root.iter_nodes()]
    assert [n.path for n in fresh.root.iter_nodes() if "path" in vars(n)] == \
        [p for p, n in zip(PATHS, nodes) if n.children]
    assert tree.find("Main/Sub/Fallback/deep/Probe") is nodes[7]
    assert repr(nodes[7]) == "<FunctionCondition Main/Sub/Fallback/deep/Probe IDLE>"


def test_paths_reach_traces_errors_and_subtree_blackboards_unchanged():
    tree = bt_interp.loads(TEXT, registry=registry(fail=True), clock=ManualClock())
    events = []
    tree.add_listener(events.append)
    assert tree.tick() is Status.FAILURE
    assert [(e.path, e.new.name) for e in events] == [
        ("Main/AlwaysSuccess#1", "SUCCESS"), ("Main/AlwaysSuccess#2", "SUCCESS"),
        ("Main/Sub/Fallback/AlwaysFailure", "FAILURE"), ("Main/Sub/Fallback/deep/Probe", "FAILURE"),
        ("Main/Sub/Fallback/deep", "FAILURE"), ("Main/Sub/Fallback", "FAILURE"),
        ("Main/Sub", "FAILURE"), ("Main", "FAILURE")]
    assert list(tree.plugin_errors) == ["Main/Sub/Fallback/deep/Probe"]
    sub = tree.find("Main/Sub")
    assert sub.children[0].blackboard.name == "Main/Sub"
    assert sub.children[0].children[1].children[0].blackboard.name == "Main/Sub/Fallback/deep"


def test_a_node_class_with_its_own_init_is_given_its_path_in_init():
    seen = []

    class Own(LeafNode):
        ID = "Own"

        def __init__(self, *a, **kw):
            super().__init__(*a, **kw)
            seen.append(self.path)

        def tick(self):
            return Status.SUCCESS

    reg = Registry()
    reg.register_class(Own)
    tree = bt_interp.loads('<root BTCPP_format="4"><BehaviorTree ID="M"><Sequence><Own/><Own name="b"/>'
                           '</Sequence></BehaviorTree></root>', registry=reg, clock=ManualClock())
    assert seen == ["M/Own", "M/b"]
    assert [n.path for n in tree.root.iter_nodes()] == ["M", "M/Own", "M/b"]


def test_unknown_nodes_children_are_still_reported():
    with pytest.raises(bt_interp.core.errors.BuildError) as err:
        bt_interp.loads('<root BTCPP_format="4"><BehaviorTree ID="M"><Sequence><Nope><Nada/></Nope>'
                        '</Sequence></BehaviorTree></root>', clock=ManualClock(), validate=False)
    assert [d.message for d in err.value.diagnostics] == ["unknown node 'Nope'", "unknown node 'Nada'"]


def _held_bytes(text: str) -> int:
    gc.collect()
    tracemalloc.start()
    try:
        tree = bt_interp.loads(text, clock=ManualClock())
        gc.collect()
        held = tracemalloc.get_traced_memory()[0]
    finally:
        tracemalloc.stop()
    del tree
    return held


def test_memory_per_node_does_not_grow_with_the_chain_depth():
    """10,000 nodes as a chain of 10 SubTrees (21 levels deep) and of 100 (201 levels): with a path
    string per node the deep one held about 1.9x the shallow one's memory; now they are alike."""
    bt_interp.loads(scale_bench.chain(100).text, clock=ManualClock())  # imports, caches
    shallow = _held_bytes(scale_bench.chain(10_000, levels=10).text)
    deep = _held_bytes(scale_bench.chain(10_000, levels=100).text)
    assert deep < 1.1 * shallow, (shallow, deep)
