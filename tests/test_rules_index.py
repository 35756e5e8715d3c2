"""The rules judged from the XML reader's node index (`formats.xml.NodeIndex`) give exactly what
the walk gives: every diagnostic (message, location, hint, severity, code), in the same order,
and the same v3 nodes; and the index is really used for the documents it can judge.

Compared on the shipped trees, the shared corpus, random trees from `treegen` (with their leaves
registered and without: then every leaf is an unknown node), and those files made wrong in the
ways the rules report (ports, values, child counts, conditions, SubTrees, v3 constructs).
"""

from __future__ import annotations

import random
import re
from pathlib import Path

import pytest

from bt_interp import Registry, formats
from bt_interp.loading import rules
from bt_interp.formats import xml as xml_format
from bt_interp.loading.validation import judge

import treegen

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT.parent / "shared" / "corpus" / "btcpp"
SHIPPED = sorted((ROOT / "trees").glob("*.xml"))
CORPUS_FILES = sorted(p for p in CORPUS.glob("*") if p.suffix in (".xml", ".btproj")) if CORPUS.is_dir() else []


@pytest.fixture
def used(monkeypatch):
    """What each `_check_indexed` call answered (False: check_document fell back to the walk)."""
    answers: list[bool] = []
    real = rules._check_indexed

    def spy(*args, **kwargs):
        answers.append(real(*args, **kwargs))
        return answers[-1]

    monkeypatch.setattr(rules, "_check_indexed", spy)
    return answers


def _registry(text: str, register_leaves: bool) -> Registry:
    reg = Registry()
    if register_leaves:
        for leaf in sorted(set(re.findall(r"<([ACK]\d+)\b", text))):
            reg.condition(leaf)(lambda: True)
    return reg


def _compare(text: str, reg: Registry, path: str | None = None) -> bool | None:
    """Judge `text` with the index and without (`runnable` both ways); assert both agree; whether
    the index was used (None: the file does not parse)."""
    try:
        doc, shapes = formats.parse_with_shapes(text, path=path, format="xml")
    except Exception:  # a file the reader refuses never reaches the rules
        return None
    assert isinstance(shapes, xml_format.Shapes) and shapes.node_index is not None
    used = []
    for runnable in (False, True):
        real = rules._check_indexed
        answers: list[bool] = []

        def spy(*args, **kwargs):
            answers.append(real(*args, **kwargs))
            return answers[-1]

        rules._check_indexed = spy
        try:
            with_index, _ = judge(doc, reg, shapes=shapes, runnable=runnable)
        finally:
            rules._check_indexed = real
        walked, _ = judge(doc, reg, shapes=list(shapes), runnable=runnable)  # a plain list: no index
        assert with_index == walked, text
        assert [d.format() for d in with_index] == [d.format() for d in walked]
        looked_index: list = []
        looked_walk: list = []
        got = rules.check_document(doc, reg, runnable=runnable, v3_nodes=looked_index, index=shapes.node_index)
        assert got == rules.check_document(doc, reg, runnable=runnable, v3_nodes=looked_walk)
        assert sorted(map(id, looked_index)) == sorted(map(id, looked_walk))
        used += answers
    return all(used)


# -- mutations: the ways a tree goes wrong that the rules report -------------------------------
_MUTATIONS = (
    lambda t, r: re.sub(r"<(Sequence|Fallback)>", r'<\1 bogus_port="1">', t, count=1),
    lambda t, r: t.replace('num_cycles="', 'num_cycles="x', 1),
    lambda t, r: t.replace('num_attempts="', 'num_attempts="-', 1),
    lambda t, r: t.replace("<Inverter>", "<Inverter><AlwaysSuccess/>", 1),
    lambda t, r: re.sub(r"<(AlwaysSuccess|AlwaysFailure)/>", r"<\1><AlwaysSuccess/></\1>", t, count=1),
    lambda t, r: re.sub(r"<(Sequence|Fallback|ReactiveSequence)>", r'<\1 _skipIf="1 +">', t, count=2),
    lambda t, r: re.sub(r"<(Sequence|Fallback)>", r'<\1 _while="x == 1">', t, count=1),
    lambda t, r: re.sub(r"<SubTree ID=\"(\w+)\"", r'<SubTree ID="\1x"', t, count=1),
    lambda t, r: re.sub(r"<SubTree (ID=\"\w+\")\s*/>", r"<SubTree \1><AlwaysSuccess/></SubTree>", t, count=1),
    lambda t, r: re.sub(r"<SubTree ID=\"(\w+)\"", r'<SubTree ID="\1" _autoremap="maybe"', t, count=1),
    lambda t, r: re.sub(r"<(Sequence|Fallback)>", r"<SequenceStar>", t, count=1).replace(
        "</Sequence>", "</SequenceStar>", 1) if "<Sequence>" in t else t,
    lambda t, r: t.replace("<AlwaysSuccess/>", '<SetBlackboard value="1"/>', 1),
    lambda t, r: t.replace("<AlwaysSuccess/>", '<SetBlackboard output_key="k" value="1" extra="2"/>', 1),
    lambda t, r: t.replace("<AlwaysSuccess/>", "<ReactiveSequence><AsyncSequence><AlwaysSuccess/></AsyncSequence>"
                           "<AsyncSequence><AlwaysSuccess/></AsyncSequence></ReactiveSequence>", 1),
    lambda t, r: t.replace("<AlwaysSuccess/>", '<Script code="x := "/>', 1),
    lambda t, r: t.replace("<AlwaysFailure/>", "<AlwaysFailur/>", 1),
    lambda t, r: re.sub(r"<([ACK]\d+)/>", r'<\1 port="1"/>', t, count=r.randint(1, 3)),
    # more than the hint budget's 100 problems: the index's order would show, so the walk is used
    lambda t, r: t.replace("<AlwaysSuccess/>", "<AlwaysSuccess/>" + "<Unknwn/>" * 120, 1),
)


def _mutants(text: str, seed: int) -> list[str]:
    rng = random.Random(seed)
    out = []
    for mutate in _MUTATIONS:
        new = mutate(text, rng)
        if new != text:
            out.append(new)
    return out


@pytest.mark.parametrize("path", SHIPPED, ids=[p.name for p in SHIPPED])
def test_shipped_trees_agree_and_use_the_index(path):
    text = path.read_text()
    assert _compare(text, Registry(), str(path)) is not None
    for i, mutant in enumerate(_mutants(text, 1)):
        _compare(mutant, Registry(), str(path))


@pytest.mark.skipif(not CORPUS_FILES, reason="shared corpus not found")
def test_corpus_files_agree():
    used = []
    for path in CORPUS_FILES:
        text = path.read_text(errors="replace")
        got = _compare(text, Registry(), str(path))
        if got is not None:
            used.append(got)
    assert len(used) >= 40
    assert sum(used) >= len(used) // 2  # most files are judged from the index


@pytest.mark.parametrize("registered", [True, False], ids=["leaves-registered", "leaves-unknown"])
def test_random_trees_and_their_mutants_agree(registered, depth):
    used = []
    fallbacks = 0
    seeds = range(60) if depth == "full" else range(0, 60, 4)   # a quarter first (tests/conftest.py)
    for seed in seeds:
        case = treegen.generate(seed) if seed % 2 else treegen.generate_scripted(seed)
        for text in [case.xml, *_mutants(case.xml, seed)]:
            got = _compare(text, _registry(text, registered))
            if got is not None:
                used.append(got)
                fallbacks += not got
    assert len(used) > (300 if depth == "full" else 60)
    assert fallbacks < len(used) // 4  # the walk is the exception


def test_clean_trees_are_judged_from_the_index_alone(used):
    text = treegen.generate(3).xml
    doc, shapes = formats.parse_with_shapes(text, format="xml")
    assert judge(doc, _registry(text, True), shapes=shapes, runnable=True)[0] == []
    assert used == [True]


def test_a_subtree_with_children_falls_back_to_the_walk(used):
    text = ('<root BTCPP_format="4" main_tree_to_execute="A"><BehaviorTree ID="A"><Sequence>'
            '<SubTree ID="B"><Unknwn/></SubTree></Sequence></BehaviorTree>'
            '<BehaviorTree ID="B"><AlwaysSuccess/></BehaviorTree></root>')
    doc, shapes = formats.parse_with_shapes(text, format="xml")
    got = rules.check_document(doc, Registry(), runnable=True, index=shapes.node_index)
    assert used == [False]
    assert [d.message for d in got] == ["a SubTree node cannot have children"]  # the walk's: not Unknwn
    assert got == rules.check_document(doc, Registry(), runnable=True)


def test_when_the_hint_budget_runs_out_the_walk_decides_the_hints(used):
    # 150 unknown nodes: only the first 100 in the walk's (level) order get a hint
    deep = "<Sequence>" + "<AlwaysSucess/>" * 10 + "</Sequence>"
    text = ('<root BTCPP_format="4"><BehaviorTree ID="A"><Sequence>' + deep * 5 + "<AlwaysSucess/>" * 100
            + "</Sequence></BehaviorTree></root>")
    doc, shapes = formats.parse_with_shapes(text, format="xml")
    reg = Registry()
    got = rules.check_document(doc, reg, index=shapes.node_index)
    assert used == [False]
    walked = rules.check_document(doc, reg)
    assert got == walked
    hinted = [d.loc.col for d in got if d.hint and "did you mean" in d.hint]
    assert len(hinted) == 100 and len(got) == 150
    # level order: the 100 at level 2 come before the 50 at level 3, though they stand after them
    assert all(d.hint and "did you mean" in d.hint for d in got[50:])


def test_index_counts_and_depths_match_the_walk():
    case = treegen.generate(11)
    doc, shapes = formats.parse_with_shapes(case.xml, format="xml")
    from bt_interp.formats.expansion import tree_shape
    index = shapes.node_index
    assert [t[0] for t in index.trees] == list(doc.trees.values())
    for tree, off, count, depth, subtrees in index.trees:
        walked = tree_shape(tree.root, doc.trees)
        assert (count, depth) == (walked.nodes, walked.depth)
        assert off == tree.root._off
        assert sorted((s.ref, level) for s, level in subtrees) == sorted(walked.subtrees)
    assert sum(len(g) for g in index.groups) == sum(t[2] for t in index.trees)


def test_two_nodes_reporting_at_one_place_keep_the_walks_order(used):
    # a class rule that reports at another node's place: the walk (level order) puts the shallower
    # node's report first, though that node stands later in the file; the index hands this to the walk
    from bt_interp.core.errors import Diagnostic
    from bt_interp.nodes.controls import Sequence

    class Pointing(Sequence):
        ID = "Pointing"

        @classmethod
        def check_spec(cls, spec, compile_script=None):
            return [Diagnostic("pointing at the first deep node", TARGET[0].loc, code="children")]

    reg = Registry()
    reg.register_class(Pointing)
    text = ('<root BTCPP_format="4"><BehaviorTree ID="A"><Sequence><Sequence><Unknwn/></Sequence>'
            '<Pointing><AlwaysSuccess/></Pointing></Sequence></BehaviorTree></root>')
    doc, shapes = formats.parse_with_shapes(text, format="xml")
    TARGET = [doc.trees["A"].root.children[0].children[0]]
    got = rules.check_document(doc, reg, index=shapes.node_index)
    assert used == [False]
    assert [d.message for d in got] == ["pointing at the first deep node", "unknown node 'Unknwn'"]
    assert got == rules.check_document(doc, reg)
