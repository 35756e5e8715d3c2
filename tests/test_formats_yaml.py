"""The YAML tree format: reading, located errors, writing, and XML <-> YAML round trips (property-tested)."""

from __future__ import annotations

import string
import textwrap

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bt_interp import formats
from bt_interp.core.errors import LoadError
from bt_interp.formats import xml as bxml
from bt_interp.formats import yaml as byaml
from bt_interp.core.model import CONDITION_ATTRS, Document, IncludeSpec, NodeModel, NodeSpec, PortModel, SourceLoc, TreeSpec


def parse(text: str, path: str | None = None) -> Document:
    return byaml.parse(textwrap.dedent(text).lstrip("\n"), path=path)


def errors_of(text: str) -> list:
    with pytest.raises(LoadError) as info:
        parse(text, path="m.yaml")
    return info.value.diagnostics


MISSION = """
btcpp_format: 4
main_tree: Mission
includes:
  - common.yaml
trees:
  # the paper's mission
  Mission:
    _description: dive and survey
    ReactiveSequence:
      name: root
      children:
        - IsSafe
        - Action: {ID: GoToDepth, depth: 5.0, tolerance: 0.5}
        # then the survey
        - SubTree: {ID: Survey, target: "{wp}", _autoremap: true}
        - Script:
            code: "done := true"
            _skipIf: "battery < 20"
  Survey:
    Sequence:
      - GoTo: {target: "{wp}"}
      - AlwaysSuccess
models:
  GoToDepth:
    kind: Action
    description: Dive or climb to a depth.
    ports:
      depth: {type: double, description: "target depth [m]"}
      tolerance: {type: double, default: 0.5}
      reached: output
"""


def test_yaml_maps_to_the_same_model_as_xml():
    doc = parse(MISSION, path="m.yaml")
    assert (doc.format_version, doc.main_tree, doc.source_format) == ("4", "Mission", "yaml")
    assert [i.path for i in doc.includes] == ["common.yaml"]
    mission = doc.trees["Mission"]
    assert mission.meta == {"_description": "dive and survey"}
    assert mission.comments == [" the paper's mission"]
    root = mission.root
    assert (root.id, root.name) == ("ReactiveSequence", "root")
    safe, dive, sub, script = root.children
    assert (safe.id, safe.ports) == ("IsSafe", {})
    assert (dive.id, dive.kind_hint, dive.ports) == ("GoToDepth", "Action", {"depth": "5.0", "tolerance": "0.5"})
    assert (sub.id, sub.ref, sub.ports, sub.meta) == ("SubTree", "Survey", {"target": "{wp}"}, {"_autoremap": "true"})
    assert sub.comments == [" then the survey"]
    assert script.ports == {"code": "done := true"} and script.conditions == {"_skipIf": "battery < 20"}
    assert [c.id for c in doc.trees["Survey"].root.children] == ["GoTo", "AlwaysSuccess"]
    model = doc.models["GoToDepth"]
    assert [(p.name, p.direction, p.type, p.default, p.description) for p in model.ports] == [
        ("depth", "input", "double", None, "target depth [m]"),
        ("tolerance", "input", "double", "0.5", None),
        ("reached", "output", None, None, None),
    ]


def test_yaml_locations_point_at_keys_and_values():
    doc = parse(MISSION, path="m.yaml")
    root = doc.trees["Mission"].root
    assert root.loc == SourceLoc("m.yaml", 9, 5)
    dive = root.children[1]
    assert dive.loc == SourceLoc("m.yaml", 13, 11)
    assert dive.attr_loc("depth") == SourceLoc("m.yaml", 13, 42)
    assert root.children[0].loc == SourceLoc("m.yaml", 12, 11)
    assert doc.trees["Survey"].loc == SourceLoc("m.yaml", 19, 3)


def test_yaml_and_xml_versions_are_the_same_model():
    doc = parse(MISSION)
    xml_text = bxml.dumps(doc)
    assert '<Action ID="GoToDepth" depth="5.0" tolerance="0.5"/>' in xml_text
    assert formats.canonical(bxml.parse(xml_text)) == formats.canonical(doc)
    assert formats.canonical(byaml.parse(byaml.dumps(doc))) == formats.canonical(doc)


def test_errors_are_all_reported_at_their_lines():
    diags = errors_of("""
        trees:
          T:
            Sequence:
              - GoTo: {target: {wp}}
              - Bad Name
              - Fallback:
                  name: f
                  chidren: [A]
          U:
            A: null
            B: null
        """)
    got = [(d.loc.line, d.loc.col, d.message) for d in diags]
    assert got == [
        (4, 24, "port 'target' of node 'GoTo' must be text or empty, not a mapping"),
        (5, 9, "child 2 of node 'Sequence': 'Bad Name' is not a valid name"),
        (8, 20, "port 'chidren' of node 'Fallback' must be text or empty, not a list"),
    ]
    assert diags[0].hint == 'in YAML {wp} is a mapping: quote blackboard references, "{wp}"'
    assert diags[2].hint == "did you mean 'children'?"


def test_two_roots_in_a_tree():
    diags = errors_of("""
        trees:
          U:
            A: null
            B: null
        """)
    assert [(d.loc.line, d.loc.col, d.code) for d in diags] == [(4, 5, "tree-roots")]
    assert diags[0].message == "tree 'U' has more than one root node: A, B"


def test_misindented_attributes_get_a_hint():
    (d,) = errors_of("""
        trees:
          T:
            Sequence:
              - GoTo:
                target: "{wp}"
        """)
    assert d.message == "a node mapping has exactly one key, the node ID; found 2: GoTo, target"
    assert (d.loc.line, d.loc.col) == (4, 9)
    assert "indent" in d.hint


def test_malformed_yaml_is_located():
    (d,) = errors_of("""
        trees:
          T:
            Sequence:
              - GoTo: {target: "{wp}"
              - A
        """)
    assert d.code == "yaml-syntax" and d.loc.line == 5
    assert d.message.startswith("malformed YAML: ")


def test_duplicate_keys_are_errors():
    (d,) = errors_of("""
        trees:
          T:
            GoTo: {a: "1", a: "2"}
        """)
    assert (d.code, d.loc.line, d.loc.col) == ("yaml-duplicate", 3, 20)
    assert d.message == "duplicate key 'a' (first at line 3)"


def test_top_level_must_be_a_mapping():
    (d,) = errors_of("- a\n- b\n")
    assert d.message == "a YAML tree file is a mapping (with `trees:`), not a list"


def test_text_input_shows_the_line():
    with pytest.raises(LoadError) as info:
        byaml.parse("trees:\n  T:\n    Seq uence: null\n")
    out = info.value.format()
    assert out.startswith("<string>:3:5: error: ")
    assert "    Seq uence: null" in out


def test_dumps_is_readable():
    out = byaml.dumps(parse(MISSION))
    assert "    ReactiveSequence:\n      name: root\n      children:\n        - IsSafe\n" in out
    assert '        - SubTree: {ID: Survey, target: "{wp}", _autoremap: "true"}\n' in out
    assert "  # the paper's mission\n  Mission:\n" in out
    assert "      reached: output\n" in out


# -- round trips (property-based) ---------------------------------------------------------------
NAME = st.text(string.ascii_letters + string.digits + "_", min_size=1, max_size=8).filter(lambda s: s[0].isalpha())
NODE_ID = NAME.filter(lambda s: s not in ("Action", "Condition", "Control", "Decorator", "SubTree"))
TEXT = st.text(st.characters(blacklist_categories=("Cs", "Cc"), blacklist_characters="\ufeff") | st.sampled_from("\n\t"),
               max_size=12)
TREE_ID = st.text(string.ascii_letters + string.digits + " _-", min_size=1, max_size=10).map(str.strip).filter(bool)
LOC = SourceLoc(None, 1, 1)


def _attrs(draw) -> dict[str, str]:
    names = draw(st.lists(NAME.filter(lambda s: s not in ("name", "ID", "children")), max_size=3, unique=True))
    return {n: draw(TEXT) for n in names}


@st.composite
def nodes(draw, depth=0) -> NodeSpec:
    kind = draw(st.sampled_from(["plain", "plain", "explicit", "subtree"]) if depth < 4 else st.sampled_from(["plain", "subtree"]))
    node = NodeSpec(id=draw(NODE_ID), loc=LOC, ports=_attrs(draw))
    if draw(st.booleans()):
        node.name = draw(TEXT)
    if draw(st.integers(0, 3)) == 0:
        node.conditions = {c: draw(TEXT) for c in draw(st.lists(st.sampled_from(CONDITION_ATTRS), max_size=2, unique=True))}
    if draw(st.integers(0, 3)) == 0:
        node.meta = {"_uid": draw(TEXT)}
    if kind == "subtree":
        node.id, node.ref = "SubTree", draw(TREE_ID)
        return node
    if kind == "explicit":
        node.kind_hint = draw(st.sampled_from(["Action", "Condition", "Control", "Decorator"]))
    if depth < 4:
        node.children = draw(st.lists(nodes(depth + 1), max_size=3))
    return node


@st.composite
def documents(draw) -> Document:
    doc = Document()
    for tid in draw(st.lists(TREE_ID, min_size=1, max_size=3, unique=True)):
        tree = TreeSpec(tid, draw(nodes()), LOC)
        if draw(st.booleans()):
            tree.meta = {"_description": draw(TEXT)}
        doc.trees[tid] = tree
    if draw(st.booleans()):
        doc.main_tree = draw(st.sampled_from(list(doc.trees)))
    doc.format_version = draw(st.sampled_from([None, "4", "3"]))
    if draw(st.booleans()):
        doc.includes = [IncludeSpec(draw(st.sampled_from(["a.xml", "sub/b.yaml", "x y.xml"])), LOC)]
    for mid in draw(st.lists(NAME, max_size=2, unique=True)):
        ports = [PortModel(n, draw(st.sampled_from(["input", "output", "inout"])),
                           draw(st.none() | st.sampled_from(["double", "std::string", "int"])),
                           draw(st.none() | TEXT),
                           draw(st.none() | TEXT.map(str.strip).filter(bool)))
                 for n in draw(st.lists(NAME, max_size=3, unique=True))]
        doc.models[mid] = NodeModel(mid, draw(st.sampled_from(["Action", "Condition", "SubTree"])), ports,
                                    draw(st.none() | TEXT.map(str.strip).filter(bool)), LOC)
    return doc


def test_xml_yaml_xml_round_trip_keeps_the_model(depth):
    """`depth`: 40 documents in the first step, 150 in the second."""
    @settings(max_examples=40 if depth == "sample" else 150, deadline=None,
              suppress_health_check=[HealthCheck.too_slow])
    @given(documents())
    def round_trip(doc):
        xml1 = bxml.dumps(doc)
        from_xml = bxml.parse(xml1)
        from_xml.format_version = doc.format_version  # the writer always says which format it wrote
        assert formats.canonical(from_xml) == formats.canonical(doc)
        from_yaml = byaml.parse(byaml.dumps(from_xml))
        assert formats.canonical(from_yaml) == formats.canonical(from_xml)
        assert bxml.dumps(from_yaml) == xml1

    round_trip()


def test_generated_documents_are_schema_valid(depth):
    """`depth`: 20 documents in the first step, 60 in the second."""
    from bt_interp.formats import schema

    @settings(max_examples=20 if depth == "sample" else 60, deadline=None)
    @given(documents())
    def valid(doc):
        assert schema.is_valid(byaml.to_data(doc))

    valid()
