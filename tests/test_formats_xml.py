"""BT.CPP v4 XML reader/writer: model mapping, locations, structural errors, includes."""

from __future__ import annotations

import os
import textwrap

import pytest

from bt_interp import formats
from bt_interp.core.errors import LoadError
from bt_interp.formats import xml as bxml
from bt_interp.core.model import NodeSpec, SourceLoc

DATA = os.path.join(os.path.dirname(__file__), "data", "formats")


def parse(text: str, path: str | None = None):
    return bxml.parse(textwrap.dedent(text).lstrip("\n"), path=path)


def errors_of(text: str) -> list:
    with pytest.raises(LoadError) as info:
        parse(text)
    return info.value.diagnostics


MISSION = """
<?xml version="1.0" encoding="UTF-8"?>
<root BTCPP_format="4" main_tree_to_execute="Mission" project_name="auv">
  <!-- the whole mission -->
  <BehaviorTree ID="Mission" _description="paper figure">
    <ReactiveSequence name="root">
      <Condition ID="IsSafe" _uid="7"/>
      <Action ID="GoTo" name="go" target="{wp}" speed="1.5"/>
      <!-- survey next -->
      <SubTree ID="Survey" depth="{depth}" _autoremap="true"/>
      <Script code="x := 1" _skipIf="done" _onSuccess="done = true"/>
    </ReactiveSequence>
  </BehaviorTree>
  <BehaviorTree ID="Survey">
    <GoToDepth depth="{depth}"/>
  </BehaviorTree>
  <TreeNodesModel>
    <Action ID="GoTo" editable="true">
      <input_port name="target" type="Pose"/>
      <input_port name="speed" type="double" default="1.0">cruise speed [m/s]</input_port>
      <output_port name="reached"/>
      <inout_port name="log"/>
      <description>Drive to a pose.</description>
      <MetadataFields>
        <Metadata subcategory="Motion"/>
      </MetadataFields>
    </Action>
    <Condition ID="IsSafe"/>
    <SubTree ID="Survey">
      <input_port name="depth" default="5"/>
    </SubTree>
  </TreeNodesModel>
</root>
"""


def test_mission_maps_to_the_model():
    doc = parse(MISSION, path="mission.xml")
    assert doc.format_version == "4"
    assert doc.main_tree == "Mission" and doc.main_tree_id() == "Mission"
    assert doc.meta == {"project_name": "auv"}
    assert list(doc.trees) == ["Mission", "Survey"]
    mission = doc.trees["Mission"]
    assert mission.meta == {"_description": "paper figure"}
    assert mission.comments == [" the whole mission "]
    root = mission.root
    assert (root.id, root.name, root.kind_hint) == ("ReactiveSequence", "root", None)
    safe, goto, sub, script = root.children
    assert (safe.id, safe.kind_hint, safe.meta, safe.ports) == ("IsSafe", "Condition", {"_uid": "7"}, {})
    assert (goto.id, goto.kind_hint, goto.name) == ("GoTo", "Action", "go")
    assert goto.ports == {"target": "{wp}", "speed": "1.5"}
    assert (sub.id, sub.ref, sub.ports, sub.meta) == ("SubTree", "Survey", {"depth": "{depth}"}, {"_autoremap": "true"})
    assert sub.comments == [" survey next "]
    assert script.ports == {"code": "x := 1"}
    assert script.conditions == {"_skipIf": "done", "_onSuccess": "done = true"}
    assert doc.trees["Survey"].root.ports == {"depth": "{depth}"}


def test_models_keep_ports_types_defaults_descriptions():
    doc = parse(MISSION)
    goto = doc.models["GoTo"]
    assert goto.kind == "Action" and goto.description == "Drive to a pose."
    assert goto.meta == {"editable": "true", "metadata.subcategory": "Motion"}
    assert [(p.name, p.direction, p.type, p.default, p.description) for p in goto.ports] == [
        ("target", "input", "Pose", None, None),
        ("speed", "input", "double", "1.0", "cruise speed [m/s]"),
        ("reached", "output", None, None, None),
        ("log", "inout", None, None, None),
    ]
    assert doc.models["IsSafe"].kind == "Condition" and doc.models["IsSafe"].ports == []
    survey = doc.models["Survey"]
    assert survey.kind == "SubTree" and survey.ports[0].default == "5"


def test_every_node_has_line_and_column():
    doc = parse(MISSION, path="mission.xml")
    root = doc.trees["Mission"].root
    assert root.loc == SourceLoc("mission.xml", 5, 5)
    goto = root.children[1]
    assert (goto.loc.line, goto.loc.col) == (7, 7)
    # attribute values: the first character inside the quotes
    assert goto.attr_loc("target") == SourceLoc("mission.xml", 7, 43)
    assert goto.attr_loc("speed").col == 56
    assert goto.attr_loc("nonexistent") == goto.loc
    assert doc.trees["Survey"].loc.line == 13


def test_columns_count_characters_not_bytes():
    doc = parse('<root BTCPP_format="4"><BehaviorTree ID="Ü"><Say text="ééé"/></BehaviorTree></root>')
    node = doc.trees["Ü"].root
    assert node.loc.col == 45
    assert node.attr_loc("text").col == 56


def test_multiline_start_tags_give_attribute_lines():
    doc = parse("""
        <root BTCPP_format="4">
          <BehaviorTree ID="T">
            <SubTree
              ID="Move"
              waypoint="Above"
            />
          </BehaviorTree>
        </root>
        """)
    node = doc.trees["T"].root
    assert (node.loc.line, node.loc.col, node.ref) == (3, 5, "Move")
    assert node.attr_loc("waypoint") == SourceLoc(None, 5, 17)


def test_text_input_keeps_the_text_for_messages():
    with pytest.raises(LoadError) as info:
        bxml.parse('<root BTCPP_format="4">\n  <BehaviorTree ID="T">\n  </BehaviorTree>\n</root>\n')
    out = info.value.format()
    assert out.splitlines()[0] == "<string>:2:3: error: BehaviorTree 'T' has no root node"
    assert '  <BehaviorTree ID="T">' in out and "\n      ^" in out


def test_nodes_equal_normally_constructed_ones():
    doc = parse('<root BTCPP_format="4"><BehaviorTree ID="T"><Foo a="1" name="n"/></BehaviorTree></root>')
    node = doc.trees["T"].root
    expected = NodeSpec(id="Foo", loc=SourceLoc(None, 1, 45), name="n", ports={"a": "1"})
    assert node == expected
    assert type(node.loc) is SourceLoc and hash(node.loc) == hash(expected.loc)


def test_unnamed_single_tree_gets_btcpp_name():
    doc = parse("<root><BehaviorTree><AlwaysSuccess/></BehaviorTree></root>")
    assert list(doc.trees) == ["BehaviorTree_0"] and doc.main_tree_id() == "BehaviorTree_0"
    assert doc.format_version is None


# -- structural errors: all of them, each located -----------------------------------------------
def test_all_structural_problems_are_reported_with_locations():
    diags = errors_of("""
        <root BTCPP_format="4">
          <BehaviorTree ID="A">
          </BehaviorTree>
          <BehaviorTree ID="B">
            <AlwaysSuccess/>
            <AlwaysFailure/>
          </BehaviorTree>
          <BehaviorTree ID="A">
            <Action name="x"/>
          </BehaviorTree>
          <BehaviorTre ID="C"/>
          <BehaviorTree ID="D">
            <SubTree/>
          </BehaviorTree>
        </root>
        """)
    got = [(d.loc.line, d.loc.col, d.code, d.message) for d in diags]
    assert got == [
        (2, 3, "tree-roots", "BehaviorTree 'A' has no root node"),
        (6, 5, "tree-roots", "BehaviorTree 'B' has more than one root node"),
        (8, 3, "duplicate-tree", "duplicate BehaviorTree ID 'A' (first defined at line 2)"),
        (9, 5, "missing-id", "<Action> needs an ID attribute (the node type)"),
        (11, 3, "unknown-element", "unknown element <BehaviorTre> at the top level"),
        (13, 5, "missing-id", "<SubTree> needs an ID attribute (the tree it runs)"),
    ]
    assert diags[4].hint == "did you mean 'BehaviorTree'?"


def test_missing_tree_id_with_several_trees():
    diags = errors_of("""
        <root BTCPP_format="4">
          <BehaviorTree><AlwaysSuccess/></BehaviorTree>
          <BehaviorTree ID="B"><AlwaysSuccess/></BehaviorTree>
        </root>
        """)
    assert [(d.loc.line, d.message) for d in diags] == [
        (2, "<BehaviorTree> needs an ID attribute when a file has several trees")]


def test_wrong_root_element_and_compact_form_with_id():
    diags = errors_of("""
        <tree>
          <BehaviorTree ID="T"><GoTo ID="x"/></BehaviorTree>
        </tree>
        """)
    assert [(d.loc.line, d.loc.col, d.message) for d in diags] == [
        (1, 1, "the top element must be <root>, found <tree>"),
        (2, 24, "attribute ID is not allowed in <GoTo>"),
    ]
    assert diags[1].hint == 'use either the compact form <GoTo/> or the explicit form <Action ID="GoTo"/>'


def test_malformed_xml_is_located():
    diags = errors_of("""
        <root BTCPP_format="4">
          <BehaviorTree ID="T">
            <Sequence>
              <AlwaysSuccess>
            </Sequence>
          </BehaviorTree>
        </root>
        """)
    assert len(diags) == 1
    d = diags[0]
    assert (d.loc.line, d.loc.col, d.code) == (5, 7, "xml-syntax")
    assert d.message == "malformed XML: mismatched tag: <AlwaysSuccess> (line 4) is still open at </Sequence>"


def test_unknown_tree_attribute():
    (d,) = errors_of('<root BTCPP_format="4"><BehaviorTree ID="T" main="1"><A/></BehaviorTree></root>')
    assert (d.code, d.message) == ("unknown-attribute", "unknown attribute 'main' on <BehaviorTree>")


def test_models_errors():
    diags = errors_of("""
        <root BTCPP_format="4">
          <TreeNodesModel>
            <Action><input_port name="a"/></Action>
            <Acton ID="X"/>
            <Action ID="Y"><input_port/><input_port name="p"/><input_port name="p"/></Action>
          </TreeNodesModel>
          <TreeNodesModel/>
        </root>
        """)
    assert [(d.loc.line, d.code) for d in diags] == [
        (3, "missing-id"), (4, "unknown-element"), (5, "missing-name"), (5, "duplicate-port"), (7, "structure")]
    assert diags[1].hint == "did you mean 'Action'?"


def test_empty_input():
    with pytest.raises(LoadError) as info:
        bxml.parse("   \n")
    assert info.value.diagnostics[0].code == "empty"


# -- includes -----------------------------------------------------------------------------------
def test_includes_are_resolved_relative_to_the_including_file():
    main = os.path.join(DATA, "includes", "main.xml")
    doc = formats.load_file(main)
    assert list(doc.trees) == ["Main", "Survey", "Surface"]
    assert doc.trees["Main"].loc.file == main
    survey = doc.trees["Survey"]
    assert survey.loc.file == os.path.join(DATA, "includes", "sub", "survey.xml")
    assert survey.root.loc.file == survey.loc.file and survey.root.loc.line == 4
    assert doc.trees["Surface"].loc.file == os.path.join(DATA, "includes", "sub", "surface.xml")
    assert doc.models["GoToDepth"].ports[0].description == "target depth [m]"
    assert doc.main_tree == "Main"
    assert [i.path for i in doc.includes] == ["sub/survey.xml"]


def test_load_without_includes():
    doc = formats.load_file(os.path.join(DATA, "includes", "main.xml"), resolve_includes=False)
    assert list(doc.trees) == ["Main"]


def test_include_cycle_names_the_chain():
    a = os.path.join(DATA, "includes", "cycle_a.xml")
    with pytest.raises(LoadError) as info:
        formats.load_file(a)
    (d,) = info.value.diagnostics
    b = os.path.join(DATA, "includes", "cycle_b.xml")
    assert d.code == "include-cycle"
    assert d.message == f"include cycle: {a} -> {b} -> {a}"
    assert (d.loc.file, d.loc.line, d.loc.col) == (b, 2, 3)


def test_missing_and_ros_pkg_includes_are_located_on_the_include_line():
    path = os.path.join(DATA, "includes", "missing.xml")
    with pytest.raises(LoadError) as info:
        formats.load_file(path)
    d1, d2 = info.value.diagnostics
    assert d1.code == "include-not-found" and (d1.loc.file, d1.loc.line, d1.loc.col) == (path, 2, 3)
    assert d1.message.startswith("included file not found: nowhere/gone.xml (looked for ")
    assert d2.code == "include-unsupported" and d2.loc.line == 3
    assert "ros_pkg" in d2.message
    assert '<include path="nowhere/gone.xml"/>' in d1.format()


def test_errors_inside_an_included_file_point_into_it():
    with pytest.raises(LoadError) as info:
        formats.load_file(os.path.join(DATA, "includes", "broken_child.xml"))
    (d,) = info.value.diagnostics
    assert d.loc.file == os.path.join(DATA, "includes", "sub", "broken.xml")
    assert (d.loc.line, d.code) == (5, "xml-syntax")


def test_duplicate_tree_across_includes():
    with pytest.raises(LoadError) as info:
        formats.load_file(os.path.join(DATA, "includes", "dup_tree.xml"))
    (d,) = info.value.diagnostics
    assert d.code == "duplicate-tree" and d.loc.file.endswith(os.path.join("sub", "surface.xml"))


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(LoadError) as info:
        formats.load_file(str(tmp_path / "nope.xml"))
    assert info.value.diagnostics[0].code == "not-found"
    with pytest.raises(LoadError) as info:
        formats.load_file(str(tmp_path))
    assert "is a directory" in info.value.diagnostics[0].message


def test_format_detection():
    assert formats.detect_format("<root/>") == "xml"
    assert formats.detect_format(b"\xef\xbb\xbf  <root/>") == "xml"
    assert formats.detect_format("trees: {}") == "yaml"
    assert formats.detect_format("<root/>", "a.yaml") == "yaml"
    assert formats.detect_format("trees: {}", "a.xml") == "xml"
    assert formats.detect_format("x", "a.btproj") == "xml"


# -- writing ------------------------------------------------------------------------------------
def test_dumps_writes_groot2_style_v4():
    doc = parse(MISSION)
    out = bxml.dumps(doc)
    assert out.startswith('<?xml version="1.0" encoding="UTF-8"?>\n'
                          '<root BTCPP_format="4" main_tree_to_execute="Mission" project_name="auv">\n')
    assert '      <Condition ID="IsSafe" _uid="7"/>\n' in out
    assert '      <SubTree ID="Survey" depth="{depth}" _autoremap="true"/>\n' in out
    assert '    <GoToDepth depth="{depth}"/>\n' in out
    assert '      <input_port name="speed" type="double" default="1.0">cruise speed [m/s]</input_port>' in out
    assert "<!-- survey next -->" in out
    assert "<TreeNodesModel>" in out


def test_dumps_then_parse_gives_the_same_model():
    doc = parse(MISSION)
    again = bxml.parse(bxml.dumps(doc))
    assert _strip(again) == _strip(doc)
    assert again.trees["Mission"].root.children[2].comments == [" survey next "]


def test_dumps_escapes_values():
    doc = parse('<root BTCPP_format="4"><BehaviorTree ID="T">'
                '<Script code="a &lt; b &amp;&amp; c == &quot;x&quot;&#10;next"/></BehaviorTree></root>')
    assert doc.trees["T"].root.ports["code"] == 'a < b && c == "x"\nnext'
    again = bxml.parse(bxml.dumps(doc))
    assert again.trees["T"].root.ports == doc.trees["T"].root.ports


def _strip(doc):
    return formats.canonical(doc)


# -- locations made on demand ------------------------------------------------------------------
def _all_locs(doc):
    return [(n.id, n.loc, dict(n.attr_locs)) for t in doc.trees.values() if t.root for n in t.root.walk()]


_LINE_ENDINGS = (b'<root BTCPP_format="4">\r\n<BehaviorTree ID="T">\r\n\t<Sequence  name="\xc3\xa9t\xc3\xa9">\r'
                 b'<A x="1"\r\n   y="2"/><B/>\n\r\n  <C z="\xe2\x82\xac"/>\r\r<D/></Sequence></BehaviorTree></root>')


@pytest.mark.parametrize("raw", [_LINE_ENDINGS, "corpus", "trees"], ids=["line-endings", "corpus", "trees"])
def test_locations_made_on_demand_equal_expat_s_own(raw, monkeypatch):
    """The reader keeps each node's byte offset and makes its SourceLoc when first asked; the
    result must be what expat reports while parsing (the reader's slow path reads that)."""
    import glob
    if raw == "corpus":
        files = sorted(glob.glob("/work/shared/corpus/btcpp/*.xml"))
        if not files:
            pytest.skip("corpus not available")
    elif raw == "trees":
        files = sorted(glob.glob(os.path.join(os.path.dirname(__file__), "..", "trees", "**", "*.xml"),
                             recursive=True))
    else:
        files = [None]
    checked = 0
    for f in files:
        data = raw if f is None else open(f, "rb").read()
        try:
            lazy = _all_locs(bxml.parse(data, path=f))
        except LoadError:
            continue
        with monkeypatch.context() as m:
            m.setattr(bxml, "_FAST", False)
            eager = _all_locs(bxml.parse(data, path=f))
        assert lazy == eager, f
        checked += 1
    assert checked
    if raw is _LINE_ENDINGS:
        locs = {nid: (loc.line, loc.col) for nid, loc, _ in lazy}
        assert locs == {"Sequence": (3, 2), "A": (4, 1), "B": (5, 11), "C": (7, 3), "D": (9, 1)}


def test_built_nodes_and_diagnostics_get_the_lazy_locations():
    import bt_interp
    text = '<root BTCPP_format="4">\n<BehaviorTree ID="T">\n  <Sequence>\n    <Inverter/>\n  </Sequence>\n</BehaviorTree>\n</root>\n'
    with pytest.raises(bt_interp.core.errors.BuildError) as err:
        bt_interp.loads(text)
    (d,) = err.value.diagnostics
    assert (d.loc.line, d.loc.col) == (4, 5) and "Inverter" in d.message
    tree = bt_interp.loads(text.replace("<Inverter/>", "<Inverter><AlwaysSuccess/></Inverter>"))
    assert [(n.node_id, n.loc.line, n.loc.col) for n in tree.nodes] == [
        ("Sequence", 3, 3), ("Inverter", 4, 5), ("AlwaysSuccess", 4, 15)]
    import pickle
    doc = pickle.loads(pickle.dumps(tree.document))
    assert doc == tree.document and doc.trees["T"].root.children[0].loc == SourceLoc(None, 4, 5)
