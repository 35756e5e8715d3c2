"""v3 detection and conversion: every construct located, with its v4 replacement; convert only what is exact."""

from __future__ import annotations

import os

import pytest

from bt_interp import formats
from bt_interp.formats import v3
from bt_interp.formats import xml as bxml

CORPUS = "/work/shared/corpus/btcpp"

V3 = """<root main_tree_to_execute="T">
  <BehaviorTree ID="T">
    <Parallel success_threshold="2" failure_threshold="1">
      <SequenceStar name="s">
        <RetryUntilSuccesful num_attempts="3">
          <BlackboardCheckInt value_A="{n}" value_B="3" return_on_mismatch="FAILURE">
            <SubTreePlus ID="U" __autoremap="true" goal="{g}"/>
          </BlackboardCheckInt>
        </RetryUntilSuccesful>
      </SequenceStar>
      <SubTree ID="U" goal="target" __shared_blackboard="false"/>
      <SubTree ID="U" goal="target" __shared_blackboard="true"/>
      <BlackboardCheckString value_A="" value_B="" return_on_mismatch="">
        <AlwaysSuccess/>
      </BlackboardCheckString>
      <ManualSelector><AlwaysSuccess/></ManualSelector>
    </Parallel>
  </BehaviorTree>
  <BehaviorTree ID="U">
    <AlwaysSuccess/>
  </BehaviorTree>
</root>
"""


def test_detect_names_each_construct_its_location_and_replacement():
    diags = v3.detect(bxml.parse(V3, path="old.xml"))
    got = [(d.loc.line, d.loc.col, d.severity, d.message) for d in diags]
    assert got == [
        (1, 1, "warning", "<root> has no BTCPP_format: this may be a BT.CPP v3 file"),
        (3, 34, "error", "Parallel port 'success_threshold' is v3"),
        (3, 56, "error", "Parallel port 'failure_threshold' is v3"),
        (4, 7, "warning", "SequenceStar is the v3 name of SequenceWithMemory"),
        (5, 9, "error", "RetryUntilSuccesful is the v3 spelling of RetryUntilSuccessful"),
        (6, 11, "error", "BlackboardCheckInt is v3 (removed in v4)"),
        (7, 13, "error", "SubTreePlus is v3: in v4 SubTree itself remaps {key} ports and passes literals"),
        (11, 58, "warning", "__shared_blackboard is v3"),
        (11, 29, "warning", "SubTree remap without braces: in v3 goal=\"target\" connected port 'goal' to the entry "
                            "'target'; in v4 it passes the text \"target\""),
        (12, 58, "error", "__shared_blackboard=\"true\" is v3 and has no exact v4 equivalent"),
        (13, 7, "error", "BlackboardCheckString is v3 (removed in v4)"),
        (16, 7, "error", "ManualSelector is a v3 node"),
    ]
    assert all(d.code == "v3" for d in diags)
    by_line = {d.loc.line: d for d in diags}
    assert diags[1].hint == "v4 calls it success_count" and diags[2].hint == "v4 calls it failure_count"
    assert by_line[5].hint == "use RetryUntilSuccessful; `btrun convert --from-v3` rewrites the file"
    assert by_line[6].hint.startswith('v4 has no BlackboardCheck: use <ReactiveSequence><ScriptCondition code="n == 3"/>')
    assert by_line[7].hint == "use SubTree (and _autoremap instead of __autoremap); `btrun convert --from-v3` rewrites the file"
    assert by_line[11].hint in ('write goal="{target}" to keep the v3 meaning',
                                "v4 subtrees are isolated by default: remove it")


def test_v4_files_are_clean_and_their_literals_are_not_remaps():
    doc = bxml.parse('<root BTCPP_format="4"><BehaviorTree ID="T"><SubTree ID="U" goal="target"/>'
                     '</BehaviorTree><BehaviorTree ID="U"><AlwaysSuccess/></BehaviorTree></root>')
    assert v3.detect(doc) == []


def test_other_format_version_is_an_error():
    (d,) = v3.detect(bxml.parse('<root BTCPP_format="3"><BehaviorTree ID="T"><A/></BehaviorTree></root>'))
    assert (d.severity, d.message) == ("error", 'BTCPP_format="3": this is not a BT.CPP v4 file')


def test_convert_rewrites_what_is_exact_and_reports_the_rest():
    out, diags = v3.convert(V3, path="old.xml")
    doc = bxml.parse(out)
    assert doc.format_version == "4" and doc.main_tree == "T"
    par = doc.trees["T"].root
    assert par.ports == {"success_count": "2", "failure_count": "1"}
    seq, sub_false, sub_true, check_s, manual = par.children
    assert (seq.id, seq.name) == ("SequenceWithMemory", "s")
    retry = seq.children[0]
    assert retry.id == "RetryUntilSuccessful"
    check = retry.children[0]
    assert check.id == "ReactiveSequence"
    cond, sub = check.children
    assert (cond.id, cond.ports) == ("ScriptCondition", {"code": "n == 3"})
    assert (sub.id, sub.ref, sub.ports, sub.meta) == ("SubTree", "U", {"goal": "{g}"}, {"_autoremap": "true"})
    assert (sub_false.ports, sub_false.meta) == ({"goal": "{target}"}, {})
    # a shared-blackboard SubTree ignored its remaps in v3: left alone and reported
    assert (sub_true.ports, sub_true.meta) == ({"goal": "target"}, {"__shared_blackboard": "true"})
    assert check_s.id == "BlackboardCheckString" and manual.id == "ManualSelector"
    left = [(d.loc.line, d.message) for d in diags if d.severity == "error"]
    assert left == [
        (12, "__shared_blackboard=\"true\" is v3 and has no exact v4 equivalent"),
        (13, "BlackboardCheckString is v3 (removed in v4); not converted: the values or return_on_mismatch "
             "cannot be translated exactly"),
        (16, "ManualSelector is a v3 node"),
    ]
    done = [d.message for d in diags if d.severity == "warning"]
    assert 'converted BlackboardCheckInt to ReactiveSequence with ScriptCondition "n == 3"' in done
    assert "converted SequenceStar to SequenceWithMemory" in done
    assert 'set BTCPP_format="4" (was missing)' in done
    # the result has only the reported leftovers
    assert [d.message for d in v3.detect(doc) if d.severity == "error"] == [
        "__shared_blackboard=\"true\" is v3 and has no exact v4 equivalent",
        "BlackboardCheckString is v3 (removed in v4)",
        "ManualSelector is a v3 node",
    ]


@pytest.mark.parametrize("value_b,mismatch,script,control", [
    ("'x'", "FAILURE", None, None),
    ("hello", "FAILURE", "s == 'hello'", "ReactiveSequence"),
    ("hello", "SUCCESS", "s != 'hello'", "ReactiveFallback"),
    ("hello", "RUNNING", None, None),
])
def test_blackboard_check_string_conversion(value_b, mismatch, script, control):
    text = (f'<root><BehaviorTree ID="T"><BlackboardCheckString value_A="{{s}}" value_B="{value_b}" '
            f'return_on_mismatch="{mismatch}"><AlwaysSuccess/></BlackboardCheckString></BehaviorTree></root>')
    out, diags = v3.convert(text)
    root = bxml.parse(out).trees["T"].root
    if script is None:
        assert root.id == "BlackboardCheckString"
        assert any(d.severity == "error" for d in diags)
    else:
        assert root.id == control and root.children[0].ports == {"code": script}
        assert [c.id for c in root.children] == ["ScriptCondition", "AlwaysSuccess"]


def test_convert_a_v4_file_changes_nothing():
    text = '<root BTCPP_format="4"><BehaviorTree ID="T"><Sequence><A x="1"/></Sequence></BehaviorTree></root>'
    out, diags = v3.convert(text)
    assert diags == []
    assert formats.canonical(bxml.parse(out)) == formats.canonical(bxml.parse(text))


@pytest.mark.skipif(not os.path.isdir(CORPUS), reason="corpus not available")
def test_corpus_v3_files_convert_to_v4():
    name = "BehaviorTree__Groot__test_data__subtree_with_remapping.xml"
    with open(os.path.join(CORPUS, name), encoding="utf-8") as fh:
        out, diags = v3.convert(fh.read(), path=name)
    doc = bxml.parse(out)
    subs = [n for n in doc.trees["BehaviorTree"].root.children if n.id == "SubTree"]
    assert [s.ports for s in subs] == [{"message": "{myMsg}"}, {"message": "{myMsg}"}]
    assert v3.detect(doc) == []
    assert [d.loc.line for d in diags] == [1, 6, 8]
