"""What the builder makes without computing it for every node: the path segments of children
(made when a path is first read, for all siblings at once), and the port values of nodes whose
ports are written the same way (converted once per build). The results are what they were when
both were made for every node."""

from __future__ import annotations

import bt_interp
from bt_interp import ManualClock, Registry, Status
from bt_interp.core.model import child_labels
from bt_interp.nodes.base import LeafNode

TEXT = """<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence>
      <AlwaysSuccess/>
      <SubTree ID="Leg"/>
      <Own/>
      <AlwaysSuccess name="named"/>
      <SubTree ID="Leg"/>
      <Own/>
      <AlwaysSuccess/>
      <SubTree ID="Other"/>
      <Fallback><AlwaysFailure/><AlwaysFailure/><Own name="x"/></Fallback>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Leg"><Sequence><AlwaysSuccess/><AlwaysSuccess/></Sequence></BehaviorTree>
  <BehaviorTree ID="Other"><AlwaysSuccess/></BehaviorTree>
</root>"""

PATHS = [
    "Main", "Main/AlwaysSuccess#1",
    "Main/Leg#1", "Main/Leg#1/Sequence", "Main/Leg#1/Sequence/AlwaysSuccess#1",
    "Main/Leg#1/Sequence/AlwaysSuccess#2",
    "Main/Own#1", "Main/named",
    "Main/Leg#2", "Main/Leg#2/Sequence", "Main/Leg#2/Sequence/AlwaysSuccess#1",
    "Main/Leg#2/Sequence/AlwaysSuccess#2",
    "Main/Own#2", "Main/AlwaysSuccess#2",
    "Main/Other", "Main/Other/AlwaysSuccess",
    "Main/Fallback", "Main/Fallback/AlwaysFailure#1", "Main/Fallback/AlwaysFailure#2", "Main/Fallback/x",
]


def registry(seen=None):
    class Own(LeafNode):  # a class with its own __init__: given its path when made
        ID = "Own"

        def __init__(self, *a, **kw):
            super().__init__(*a, **kw)
            if seen is not None:
                seen.append(self.path)

        def _tick(self):
            return Status.SUCCESS

    reg = Registry()
    reg.register_class(Own)
    return reg


def test_paths_of_repeated_children_subtrees_and_own_classes():
    seen: list[str] = []
    tree = bt_interp.loads(TEXT, registry=registry(seen), clock=ManualClock())
    assert seen == ["Main/Own#1", "Main/Own#2", "Main/Fallback/x"]
    assert [n.path for n in tree.nodes] == PATHS
    # the SubTrees' blackboards are named by their paths
    legs = [n for n in tree.nodes if n.node_id == "SubTree"]
    assert [st.children[0].blackboard.name for st in legs] == ["Main/Leg#1", "Main/Leg#2", "Main/Other"]


def test_paths_read_in_any_order_are_the_same():
    tree = bt_interp.loads(TEXT, registry=registry(), clock=ManualClock())
    # the last ones first: every sibling's label is made when the first is asked for
    assert [n.path for n in reversed(tree.nodes)] == PATHS[::-1]
    assert tree.find("Main/Leg#2/Sequence/AlwaysSuccess#2") is tree.nodes[11]
    events = []
    tree.add_listener(events.append)
    assert tree.tick() is Status.SUCCESS
    assert [e.path for e in events][:3] == ["Main/AlwaysSuccess#1", "Main/Leg#1/Sequence/AlwaysSuccess#1",
                                            "Main/Leg#1/Sequence/AlwaysSuccess#2"]


def test_segments_follow_the_one_labelling_rule():
    tree = bt_interp.loads(TEXT, registry=registry(), clock=ManualClock())
    for node in tree.nodes:
        if len(node.children) > 1:
            spec_children = node._spec.children
            assert [c.path.rsplit("/", 1)[1] for c in node.children] == child_labels(spec_children)


PORTS = """<root BTCPP_format="4"><BehaviorTree ID="M"><Sequence>
  <Repeat num_cycles="3"><AlwaysSuccess/></Repeat>
  <Repeat num_cycles="3"><AlwaysSuccess/></Repeat>
  <Repeat num_cycles="{n}"><AlwaysSuccess/></Repeat>
  <Repeat num_cycles="{n}"><AlwaysSuccess/></Repeat>
  <Go target="1;2"/><Go target="1;2"/>
</Sequence></BehaviorTree></root>"""


def test_nodes_with_the_same_ports_get_equal_values_of_their_own():
    reg = Registry()
    got = []

    @reg.action("Go")
    def go(target: list[float]) -> bool:
        got.append((target, list(target)))
        target.append(0.0)  # a plugin that changes what it was given: not what another node gets
        return True

    tree = bt_interp.loads(PORTS, registry=reg, clock=ManualClock(), blackboard={"n": 1})
    reps = [n for n in tree.nodes if n.node_id == "Repeat"]
    assert [r._ports["num_cycles"] for r in reps[:2]] == [3, 3]
    assert reps[0]._ports is not reps[1]._ports
    assert reps[2]._ports["num_cycles"].key == "n" and reps[3]._ports["num_cycles"].key == "n"
    reps[0]._ports["num_cycles"] = 7  # a node's dict is its own
    assert reps[1]._ports["num_cycles"] == 3
    statuses = [tree.tick() for _ in range(20)]
    assert Status.SUCCESS in statuses
    (first, seen_first), (second, seen_second) = got[:2]  # one tick: each Go once
    assert seen_first == seen_second == [1.0, 2.0] and first is not second
