"""schemas/tree.schema.json and bt_interp.formats.schema: one schema for both formats, errors at file lines."""

from __future__ import annotations

import json
import os

import jsonschema
import pytest

from bt_interp.formats import schema
from bt_interp.formats import xml as bxml
from bt_interp.formats.yaml import to_data
from bt_interp.core.model import Document, NodeSpec, SourceLoc, TreeSpec


def test_schema_path_and_file_is_a_valid_draft7_schema():
    p = schema.schema_path("tree")
    assert p.endswith(os.path.join("schemas", "tree.schema.json"))
    assert schema.schema_path("tree.schema.json") == p
    with open(p) as fh:
        s = json.load(fh)
    jsonschema.Draft7Validator.check_schema(s)
    with pytest.raises(FileNotFoundError):
        schema.schema_path("nope")


def test_valid_xml_document_has_no_schema_errors():
    doc = bxml.parse('<root BTCPP_format="4"><BehaviorTree ID="T"><Sequence name="s">'
                     '<GoTo target="{wp}" _skipIf="x"/><SubTree ID="U" a="{b}"/></Sequence></BehaviorTree>'
                     '<BehaviorTree ID="U"><Action ID="A"/></BehaviorTree></root>')
    assert schema.validate_document(doc) == []


def _doc_with(node: NodeSpec) -> Document:
    return Document(trees={"T": TreeSpec("T", node, SourceLoc("t.xml", 1, 1))}, path="t.xml")


def test_errors_are_located_at_the_node_or_attribute():
    bad_child = NodeSpec("Bad Id", SourceLoc("t.xml", 4, 7))
    good = NodeSpec("GoTo", SourceLoc("t.xml", 3, 7), ports={"x": "1"},
                    attr_locs={"x": SourceLoc("t.xml", 3, 16)})
    bad_port = NodeSpec("GoTo", SourceLoc("t.xml", 5, 7), ports={"9lives": "1"},
                        attr_locs={"9lives": SourceLoc("t.xml", 5, 20)})
    root = NodeSpec("Sequence", SourceLoc("t.xml", 2, 5), children=[good, bad_child, bad_port])
    diags = schema.validate_document(_doc_with(root))
    assert [(d.loc.line, d.loc.col, d.message) for d in diags] == [
        (4, 7, "child 2 of node 'Sequence': 'Bad Id' is not a valid name"),
        (5, 20, "unexpected key '9lives' in node 'GoTo' in tree 'T'"),
    ]
    assert diags[0].hint == "a node ID starts with a letter and has no spaces (e.g. GoToDepth)"
    assert diags[1].hint == "port names start with a letter; metadata attributes start with '_'"
    assert all(d.code == "schema" and d.severity == "error" for d in diags)


def test_explicit_form_needs_a_valid_node_id():
    node = NodeSpec("has space", SourceLoc("t.xml", 2, 5), kind_hint="Action")
    (d,) = schema.validate_document(_doc_with(node))
    assert d.message == "the ID of node 'Action': 'has space' is not a valid name"
    assert (d.loc.line, d.loc.col) == (2, 5)


def test_large_invalid_document_reports_only_the_bad_node():
    kids = [NodeSpec("AlwaysSuccess", SourceLoc("t.xml", i + 3, 5)) for i in range(3000)]
    kids[1234] = NodeSpec("Bad!", SourceLoc("t.xml", 1237, 5))
    root = NodeSpec("Sequence", SourceLoc("t.xml", 2, 3), children=kids)
    diags = schema.validate_document(_doc_with(root))
    assert [(d.loc.line, d.message) for d in diags] == [(1237, "child 1235 of node 'Sequence': 'Bad!' is not a valid name")]


def test_data_form_of_a_document():
    doc = bxml.parse('<root BTCPP_format="4" main_tree_to_execute="T"><include path="x.xml"/>'
                     '<BehaviorTree ID="T" _description="d"><Sequence><A/><B x="1"/><Action ID="C" name="c"/>'
                     '<SubTree ID="U"/><Fallback name="f"><A/></Fallback></Sequence></BehaviorTree>'
                     '<TreeNodesModel><Action ID="B"><input_port name="x" type="int"/><output_port name="y"/>'
                     '</Action></TreeNodesModel></root>')
    assert to_data(doc) == {
        "btcpp_format": "4", "main_tree": "T", "includes": ["x.xml"],
        "trees": {"T": {"_description": "d", "Sequence": [
            "A", {"B": {"x": "1"}}, {"Action": {"ID": "C", "name": "c"}}, {"SubTree": {"ID": "U"}},
            {"Fallback": {"name": "f", "children": ["A"]}}]}},
        "models": {"B": {"kind": "Action", "ports": {"x": {"type": "int"}, "y": "output"}}},
    }
    assert schema.is_valid(to_data(doc))


@pytest.mark.parametrize("data,message", [
    ({"trees": {"T": {"GoTo": {"t": {"wp": None}}}}}, "port 't' of node 'GoTo' must be text or empty, not a mapping"),
    ({"trez": {}}, "unexpected key 'trez' in the file"),
    ({"models": {"X": {"kind": "Acton"}}}, "'kind' of node model 'X' is 'Acton', expected one of: "
                                            "Action, Condition, Control, Decorator, SubTree"),
    ({"trees": {"T": {"Seq": [{"A": None, "name": "x"}]}}},
     "a node mapping has exactly one key, the node ID; found 2: A, name"),
    ({"trees": {"T": {"SubTree": {"name": "x"}}}}, "node 'SubTree' in tree 'T' needs 'ID'"),
])
def test_messages_for_common_mistakes(data, message):
    diags = schema.check_data(data, lambda path, on_key: SourceLoc("f.yaml", 1, 1))
    assert message in [d.message for d in diags]


def test_hints_for_common_mistakes():
    diags = schema.check_data({"trees": {"T": {"GoTo": {"t": {"wp": None}}}}}, lambda p, k: None)
    assert diags[0].hint == 'in YAML {wp} is a mapping: quote blackboard references, "{wp}"'
    diags = schema.check_data({"trez": {}}, lambda p, k: None)
    assert diags[0].hint == "did you mean 'trees'?"
    diags = schema.check_data({"models": {"X": {"kind": "Acton"}}}, lambda p, k: None)
    assert diags[0].hint == "did you mean 'Action'?"


def test_slow_path_without_the_compiled_validator(monkeypatch):
    monkeypatch.setenv("BT_INTERP_NO_FAST_SCHEMA", "1")
    schema._fast.cache_clear()
    try:
        assert schema.is_valid({"trees": {"T": {"A": None}}})
        assert not schema.is_valid({"trees": {"T": {"A B": None}}})
    finally:
        monkeypatch.delenv("BT_INTERP_NO_FAST_SCHEMA")
        schema._fast.cache_clear()


# -- the XSD for XML editors ----------------------------------------------------------------------
def _xsd():
    from lxml import etree
    return etree, etree.XMLSchema(etree.parse(schema.schema_path("btcpp4.xsd")))


def test_xsd_accepts_the_v4_corpus_and_checks_the_skeleton():
    import glob
    etree, xsd = _xsd()
    files = glob.glob("/work/shared/corpus/btcpp/*.xml") + glob.glob(
        os.path.join(os.path.dirname(__file__), "data", "formats", "**", "*.xml"), recursive=True)
    checked = 0
    for f in files:
        try:
            doc = etree.parse(f)
        except etree.XMLSyntaxError:
            continue
        if "broken" in f:
            continue
        assert xsd.validate(doc), (f, xsd.error_log.last_error)
        checked += 1
    assert checked > 10
    two_roots = etree.fromstring('<root BTCPP_format="4"><BehaviorTree ID="T"><A/><B/></BehaviorTree></root>')
    assert not xsd.validate(two_roots)
    no_path = etree.fromstring('<root BTCPP_format="4"><include/></root>')
    assert not xsd.validate(no_path)


# -- shapes: what `loads` and `load` check (`formats.parse_with_shapes`) ---------------------------
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CORPUS = "/work/shared/corpus/btcpp"


def _xml_files() -> list[str]:
    import glob
    files = glob.glob(os.path.join(REPO, "trees", "**", "*.xml"), recursive=True)
    files += glob.glob(os.path.join(CORPUS, "*.xml"))
    return sorted(files)


def _shape(node: NodeSpec) -> tuple:
    """A node's shape from the model (independently of the reader's own key)."""
    attrs = set(node.ports) | set(node.conditions) | set(node.meta) | ({"name"} if node.name is not None else set())
    if node.kind_hint or node.ref is not None:
        attrs.add("ID")
    ident = node.id if node.kind_hint else node.ref
    return (node.kind_hint or node.id, ident, frozenset(attrs), bool(node.children))


def test_the_shipped_schema_lets_shapes_decide():
    assert schema.shapes_decide()


@pytest.mark.parametrize("path", _xml_files(), ids=os.path.basename)
def test_shapes_stand_for_every_node(path):
    from bt_interp.core.errors import LoadError
    raw = open(path, "rb").read()
    try:
        doc, shapes = bxml.parse_with_shapes(raw, path=path)
    except LoadError:
        with pytest.raises(LoadError):
            bxml.parse(raw, path=path)
        return
    nodes = [n for t in doc.trees.values() if t.root for n in t.root.walk()]
    assert {_shape(n) for n in shapes} == {_shape(n) for n in nodes}
    assert len(shapes) <= len(nodes)
    assert all(any(n is m for m in nodes) for n in shapes)
    assert schema.validate_document(doc, shapes) == schema.validate_document(doc)


def _random_xml(rng, faults: int) -> str:
    """A random v4 file with `faults` things in it that only the schema rejects."""
    ids = ["Sequence", "Fallback", "Inverter", "GoTo", "Check", "My.Node", "ns:Leaf", "a-b"]
    bad_ids = ["_Hidden", "Tâche", "Ünknown"]
    ports = ["target", "depth", "x1", "_meta", "_skipIf", "name", "_uid", "a.b"]
    bad_ports = ["children", "é", "_", "ID"]
    spots = set(rng.sample(range(1, 15), faults))
    serial = iter(range(1, 1000))

    def node(depth: int) -> str:
        i = next(serial)
        bad = i in spots
        how = rng.choice(["id", "port", "explicit", "subtree"]) if bad else None
        attrs = {p: str(rng.randint(0, 9)) for p in rng.sample(ports, rng.randint(0, 3))}
        if how == "port":
            attrs[rng.choice(bad_ports)] = "1"
        form = rng.random()
        if how == "subtree" or (not bad and form < 0.1):
            if how == "subtree":
                ref, kids = rng.choice([(" Leg", False), ("Leg", True), ("", False)])
                ref = ref or "Leg "
            else:
                ref, kids = "Leg", False
            body = "<Inverter><Check/></Inverter>" if kids else ""
            a = "".join(f' {k}="{v}"' for k, v in attrs.items() if not k.startswith("_") and k not in bad_ports)
            return f'<SubTree ID="{ref}"{a}>{body}</SubTree>' if body else f'<SubTree ID="{ref}"{a}/>'
        if how == "explicit" or (not bad and form < 0.2):
            tag, nid = rng.choice(["Action", "Condition", "Control"]), ("has space" if how == "explicit" else "GoTo")
            attrs = {"ID": nid, **attrs}
        else:
            tag = rng.choice(bad_ids) if how == "id" else rng.choice(ids)
        a = "".join(f' {k}="{v}"' for k, v in attrs.items())
        if depth < 4 and rng.random() < 0.5:
            kids = "".join(node(depth + 1) for _ in range(rng.randint(1, 3)))
            return f"<{tag}{a}>{kids}</{tag}>"
        return f"<{tag}{a}/>"

    main = node(0)
    return (f'<root BTCPP_format="4" main_tree_to_execute="M"><BehaviorTree ID="M">{main}</BehaviorTree>'
            '<BehaviorTree ID="Leg"><Sequence><Check/><GoTo target="1"/></Sequence></BehaviorTree></root>')


@pytest.mark.parametrize("seed", range(300))
def test_shapes_decide_exactly_as_the_whole_document(seed):
    import random
    from bt_interp.core.errors import LoadError
    rng = random.Random(seed)
    text = _random_xml(rng, faults=[0, 0, 1, 2, 3][seed % 5])
    try:
        doc, shapes = bxml.parse_with_shapes(text)
    except LoadError:  # e.g. a fault the reader itself reports
        return
    full = schema.validate_document(doc)
    assert schema.validate_document(doc, shapes) == full
    assert bool(full) == (not schema.is_valid(to_data(doc)))


@pytest.mark.parametrize("change", [
    ("portValue", {"type": "string", "pattern": "^[^;]*$"}),  # a constraint on port values
    ("script", {"type": "string", "minLength": 1}),
    ("body", "minItems"),  # a body that is a list of children needs some
    ("children", {"type": "array", "items": {"$ref": "#/definitions/node"}, "maxItems": 3}),
])
def test_a_schema_that_looks_at_values_turns_the_shortcut_off(monkeypatch, change):
    import copy
    original = schema.load_schema("tree")
    changed = copy.deepcopy(original)
    what, new = change
    defs = changed["definitions"]
    if what == "children":
        defs["body"]["properties"]["children"] = new
    elif new == "minItems":
        defs["body"]["minItems"] = 1
    else:
        defs[what] = new
    monkeypatch.setattr(schema, "load_schema", lambda name="tree": changed if name == "tree" else original)
    for cached in (schema.shapes_decide, schema._fast, schema._full):
        cached.cache_clear()
    try:
        assert not schema.shapes_decide()
        # and a document whose nodes share a shape is still judged node by node
        doc, shapes = bxml.parse_with_shapes('<root BTCPP_format="4"><BehaviorTree ID="T"><Sequence>'
                                             '<GoTo target="1"/><GoTo target="a;b"/></Sequence>'
                                             '</BehaviorTree></root>')
        assert [n.id for n in shapes] == ["GoTo", "Sequence"]  # the two GoTos share one
        assert bool(schema.validate_document(doc, shapes)) == (what == "portValue")
    finally:
        monkeypatch.undo()
        for cached in (schema.shapes_decide, schema._fast, schema._full):
            cached.cache_clear()


def test_load_file_with_shapes_gathers_the_included_files(tmp_path):
    from bt_interp import formats
    (tmp_path / "sub").mkdir()
    legs = tmp_path / "sub" / "legs.xml"
    legs.write_text(
        '<root BTCPP_format="4"><include path="../more.yaml"/><BehaviorTree ID="Leg"><Sequence name="leg">'
        '<GoTo target="{wp}"/><Inverter><Check _skipIf="x"/></Inverter></Sequence></BehaviorTree>'
        '<TreeNodesModel><Action ID="GoTo"><input_port name="target"/></Action></TreeNodesModel></root>')
    (tmp_path / "more.yaml").write_text("btcpp_format: 4\ntrees:\n  More:\n    AlwaysSuccess:\n")
    main = tmp_path / "main.xml"
    main.write_text('<root BTCPP_format="4" main_tree_to_execute="M"><include path="sub/legs.xml"/>'
                    '<BehaviorTree ID="M"><Sequence><SubTree ID="Leg"/><SubTree ID="More"/></Sequence>'
                    '</BehaviorTree></root>')
    doc, shapes = formats.load_file_with_shapes(str(main))
    assert shapes is None  # the YAML reader collects none: the whole document is checked
    assert set(doc.trees) == {"M", "Leg", "More"}
    legs.write_text(legs.read_text().replace('<include path="../more.yaml"/>', ""))
    main.write_text(main.read_text().replace('<SubTree ID="More"/>', ""))
    doc, shapes = formats.load_file_with_shapes(str(main))
    assert sorted(n.id for n in shapes) == ["Check", "GoTo", "Inverter", "Sequence", "Sequence", "SubTree"]
    legs.write_text(legs.read_text().replace("<Check ", '<Action ID="bad id" '))
    import bt_interp
    from bt_interp.core.errors import LoadError
    with pytest.raises(LoadError) as err:
        bt_interp.load(str(main))
    # the schema's problem, and (as validate reports them) the rules' at the same node
    d, *rules = err.value.diagnostics
    assert d.loc.file == str(legs) and "'bad id' is not a valid name" in d.message
    assert sorted(r.message for r in rules) == [
        "node 'GoTo' is declared in the TreeNodesModel but no plugin implements it", "unknown node 'bad id'"]


def test_loads_reports_schema_errors_located_in_the_file():
    import bt_interp
    from bt_interp.core.errors import LoadError
    text = ('<root BTCPP_format="4">\n<BehaviorTree ID="T">\n<Sequence>\n  <Action ID="GoTo"/>\n'
            '  <Action ID="has space"/>\n</Sequence>\n</BehaviorTree>\n</root>\n')
    with pytest.raises(LoadError) as err:
        bt_interp.loads(text)
    # the schema's problem first, then the rules' (as btrun validate reports them)
    d, *rules = err.value.diagnostics
    assert [(r.loc.line, r.message) for r in rules] == [
        (4, "unknown node 'GoTo'"), (5, "unknown node 'has space'")]
    assert (d.loc.line, d.loc.col, d.code) == (5, 3, "schema")
    assert d.message == "the ID of node 'Action': 'has space' is not a valid name"
