"""The loader's shortcuts for common nodes make exactly what its general code makes.

- the XML reader's path for nodes with no attributes or only a `name` (`formats.xml`): the same
  NodeSpecs (fields, locations, comments, attribute order), the same shapes, the same errors;
- the builder's path for leaves without ports or conditions (`build._Builder._quick`): the same
  runtime nodes (class, attributes in the same order, uids, paths, plugin calls).

Each is compared with its general code forced (the shortcut switched off for every node).
"""

from __future__ import annotations

import pytest

from bt_interp import Registry, formats, loads
from bt_interp.loading.build import _Builder
from bt_interp.core.errors import LoadError
from bt_interp.formats import xml as xml_format

import treegen


class _EverythingSpecial(dict):
    """`_SPECIAL_TAGS` for which every tag is special: the reader's shortcut never applies."""

    def __contains__(self, tag: object) -> bool:
        return True


@pytest.fixture
def general_reader(monkeypatch):
    def use() -> None:
        monkeypatch.setattr(xml_format, "_SPECIAL_TAGS", _EverythingSpecial(xml_format._SPECIAL_TAGS))
    return use


TEXTS = [
    treegen.generate(seed).xml for seed in range(0, 40, 3)
] + [
    treegen.generate_scripted(seed).xml for seed in range(1, 40, 3)
] + [
    # comments before nodes, names, explicit and SubTree forms, metadata, several trees
    '<?xml version="1.0"?>\n<root BTCPP_format="4" main_tree_to_execute="A">\n'
    '  <!-- the main tree -->\n  <BehaviorTree ID="A">\n    <!-- first -->\n'
    '    <Sequence name="top">\n      <AlwaysSuccess/>\n      <!-- a leaf --><AlwaysFailure name="f"/>\n'
    '      <Action ID="AlwaysSuccess" name="explicit"/>\n      <SubTree ID="B" _autoremap="true"/>\n'
    '      <Inverter _uid="7"><AlwaysSuccess name="é"/></Inverter>\n'
    '    </Sequence>\n  </BehaviorTree>\n  <BehaviorTree ID="B"><Fallback><AlwaysFailure/>'
    '<AlwaysSuccess/></Fallback></BehaviorTree>\n</root>\n',
]


def _nodes(doc):
    for tree in doc.trees.values():
        if tree.root is not None:
            yield from tree.root.walk()


def _read(text):
    doc, shapes = formats.parse_with_shapes(text, format="xml")
    return doc, shapes


@pytest.mark.parametrize("text", TEXTS, ids=range(len(TEXTS)))
def test_reader_shortcut_makes_what_the_general_path_makes(text, general_reader):
    fast_doc, fast_shapes = _read(text)
    general_reader()
    doc, shapes = _read(text)
    assert fast_doc == doc
    pairs = list(zip(_nodes(fast_doc), _nodes(doc), strict=True))
    for a, b in pairs:
        assert list(vars(a)) == list(vars(b))  # the same attributes, set in the same order
        assert (a.loc, a.attr_locs, a.comments) == (b.loc, b.attr_locs, b.comments)
        assert a.name == b.name and a.ports == b.ports and a.conditions == b.conditions and a.meta == b.meta
    assert [(n.id, n.name, sorted(n.ports), bool(n.children)) for n in fast_shapes] == \
        [(n.id, n.name, sorted(n.ports), bool(n.children)) for n in shapes]
    fast_index, index = fast_shapes.node_index, shapes.node_index
    assert [[id(n) for n in g] for g in fast_index.groups] == [[pairs_index(pairs, n) for n in g] for g in index.groups]
    assert [(t[2], t[3], len(t[4])) for t in fast_index.trees] == [(t[2], t[3], len(t[4])) for t in index.trees]


def pairs_index(pairs, node):
    """The fast doc's node standing where `node` stands in the general doc."""
    for a, b in pairs:
        if b is node:
            return id(a)
    raise AssertionError("node not found")


@pytest.mark.parametrize("text", [
    '<root BTCPP_format="4"><BehaviorTree ID="A"><AlwaysSuccess/><AlwaysFailure name="x"/></BehaviorTree></root>',
    '<root BTCPP_format="4"><BehaviorTree ID="A"><Sequence><AlwaysSuccess ID="x"/></Sequence></BehaviorTree></root>',
    '<root BTCPP_format="4"><BehaviorTree ID="A"><Sequence>' + "<Sequence>" * 300 + "</Sequence>" * 300
    + "</Sequence></BehaviorTree></root>",
], ids=["two-roots", "compact-with-id", "too-deep"])
def test_reader_shortcut_reports_what_the_general_path_reports(text, general_reader):
    with pytest.raises(LoadError) as fast:
        _read(text)
    general_reader()
    with pytest.raises(LoadError) as general:
        _read(text)
    assert fast.value.diagnostics == general.value.diagnostics
    assert [d.format() for d in fast.value.diagnostics] == [d.format() for d in general.value.diagnostics]


def _registry(text):
    import re
    reg = Registry()
    for leaf in sorted(set(re.findall(r"<([ACK]\d+)\b", text))):
        reg.condition(leaf)(lambda: True)
    return reg


@pytest.mark.parametrize("text", TEXTS, ids=range(len(TEXTS)))
def test_builder_shortcut_makes_what_the_general_path_makes(text, monkeypatch):
    reg = _registry(text)
    fast = loads(text, registry=reg)
    real_plan = _Builder._plan

    def plan_without_shortcut(self, nt):
        plan = real_plan(self, nt)
        self._quick.clear()
        return plan

    monkeypatch.setattr(_Builder, "_plan", plan_without_shortcut)
    general = loads(text, registry=reg)
    assert len(fast.nodes) == len(general.nodes)
    for a, b in zip(fast.nodes, general.nodes):
        assert type(a) is type(b)
        assert list(vars(a)) == list(vars(b)), a.path
        assert (a.uid, a.name, a.node_id, a.path, a.status) == (b.uid, b.name, b.node_id, b.path, b.status)
        assert a._spec is not None and a._spec.loc == b._spec.loc
        if hasattr(b, "call"):
            assert (a.call is None) == (b.call is None)
        assert [c.uid for c in getattr(a, "children", ())] == [c.uid for c in getattr(b, "children", ())]
    assert fast.tick() == general.tick()
