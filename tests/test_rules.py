"""`bt_interp.loading.rules` / `bt_interp.validate`: each disagreement the judge
(tests/test_validate_load_agree.py) found between `btrun validate` and `load` before the rules
were one set, pinned with its message, plus the public API's forms."""

from __future__ import annotations

from pathlib import Path

import pytest

import bt_interp
from bt_interp import BuildError, LoadError, Registry, Status


def xml(main: str, *more: str, head: str = 'BTCPP_format="4" main_tree_to_execute="Main"') -> str:
    return f'<root {head}><BehaviorTree ID="Main">{main}</BehaviorTree>{"".join(more)}</root>'


SUB = '<BehaviorTree ID="S"><AlwaysSuccess/></BehaviorTree>'


def errors(text: str, **kw) -> list[str]:
    return [d.message for d in bt_interp.validate(text, **kw) if d.severity == "error"]


def refused(text: str) -> list[str]:
    with pytest.raises(LoadError) as ei:
        bt_interp.loads(text)
    return [d.message for d in ei.value.diagnostics if d.severity == "error"]


def both(text: str) -> list[str]:
    """The errors, asserting validate --runnable and load give the same."""
    got = errors(text, runnable=True)
    assert got == (refused(text) if got else []), got
    if not got:
        bt_interp.loads(text)
    return got


@pytest.mark.parametrize("value", ["true", "True", "TRUE", "1", "false", "False", "FALSE", "0"])
def test_autoremap_takes_btcpps_bool_spellings(value):
    # seen: _autoremap="TRUE" passed run but failed validate
    assert both(xml(f'<SubTree ID="S" _autoremap="{value}"/>', SUB)) == []


def test_autoremap_true_remaps_and_false_does_not():
    sub = '<BehaviorTree ID="S"><Script code="x := 7"/></BehaviorTree>'
    for value, seen in (("TRUE", 7), ("0", None)):
        tree = bt_interp.loads(xml(f'<SubTree ID="S" _autoremap="{value}"/>', sub))
        assert tree.tick() is Status.SUCCESS
        assert tree.blackboard.get("x") == seen


@pytest.mark.parametrize("value", ["yes", " true", "", "tru"])
def test_any_other_autoremap_value_is_an_error_in_both(value):
    assert both(xml(f'<SubTree ID="S" _autoremap="{value}"/>', SUB)) == [
        f"_autoremap must be true or false, not {value!r}"]


def test_a_tree_the_main_tree_does_not_use_is_judged_too():
    # BT.CPP verifies every tree of the file; load used to build only the main one
    assert both(xml("<AlwaysSuccess/>", '<BehaviorTree ID="U"><Sequence/></BehaviorTree>')) == [
        "'Sequence' needs at least 1 child, it has 0"]


def test_main_tree_messages():
    assert both(xml("<AlwaysSuccess/>", head='BTCPP_format="4" main_tree_to_execute="Nope"')) == [
        "main tree 'Nope' is not defined"]
    assert errors(xml("<AlwaysSuccess/>"), tree_id="Other") == ["no tree 'Other' in the file"]
    with pytest.raises(BuildError, match="no tree 'Other' in the file"):
        bt_interp.loads(xml("<AlwaysSuccess/>"), tree_id="Other")


def test_several_trees_without_a_main_one_is_a_library_unless_runnable():
    text = xml("<AlwaysSuccess/>", SUB, head='BTCPP_format="4"')
    assert errors(text) == []
    assert both(text) == ["the file has several trees and does not say which one to run"]
    assert errors(text, tree_id="S", runnable=True) == []


def test_a_node_only_declared_in_a_model_is_enough_to_validate_not_to_run():
    text = xml('<Drive speed="2"/>', '<TreeNodesModel><Action ID="Drive"><input_port name="speed" type="double"/>'
                                     '</Action></TreeNodesModel>')
    assert errors(text) == []
    assert both(text) == ["node 'Drive' is declared in the TreeNodesModel but no plugin implements it"]
    bad = text.replace('speed="2"', 'speed="fast"')
    assert errors(bad) == ["port 'speed' of node 'Drive': 'fast' is not a number (declared double)"]


def test_recursion_reads_the_same_in_both():
    assert both(xml('<SubTree ID="A"/>', '<BehaviorTree ID="A"><SubTree ID="Main"/></BehaviorTree>')) == [
        "SubTree recursion: Main -> A -> Main"]


def test_a_subtree_with_children_is_refused_by_load_too():
    assert "a SubTree node cannot have children" in both(xml('<SubTree ID="S"><AlwaysSuccess/></SubTree>', SUB))


def test_an_empty_script_is_fine_only_where_btcpp_never_parses_it():
    assert both(xml('<Script code=""/>')) == []
    assert both(xml('<ScriptCondition code=""/>')) == ["invalid script: empty script (at column 1 of the script)"]
    assert both(xml('<Script code="x := "/>')) == ["invalid script: expected operand (at column 6 of the script)"]


def test_the_same_port_error_reads_the_same():
    assert both(xml('<Timeout msec="soon"><AlwaysSuccess/></Timeout>')) == [
        "port 'msec' of node 'Timeout': 'soon' is not an integer (expected int)"]
    assert both(xml('<Timeout><AlwaysSuccess/></Timeout>')) == [
        "node 'Timeout' (Timeout) is missing the required port 'msec'"]


def test_unknown_node_named_like_a_tree():
    assert both(xml("<S/>", SUB)) == ["unknown node 'S'; a tree of that name exists"]


def test_a_v3_warning_does_not_hide_a_v4_error_at_the_same_node():
    text = xml("<SequenceStar/>")
    ds = bt_interp.validate(text)
    assert [(d.severity, d.message) for d in ds] == [
        ("warning", "SequenceStar is the v3 name of SequenceWithMemory"),
        ("error", "'SequenceStar' needs at least 1 child, it has 0")]
    assert both(text) == ["'SequenceStar' needs at least 1 child, it has 0"]


def test_a_v3_error_stands_for_the_v4_problems_at_its_place():
    assert both(xml('<RetryUntilSuccesful num_attempts="2"><AlwaysSuccess/></RetryUntilSuccesful>')) == [
        "RetryUntilSuccesful is the v3 spelling of RetryUntilSuccessful"]


def test_reactive_sequence_class_rule():
    text = xml("<ReactiveSequence><AsyncSequence><AlwaysSuccess/></AsyncSequence>"
               "<AsyncSequence><AlwaysSuccess/></AsyncSequence></ReactiveSequence>")
    assert both(text) == ["a ReactiveSequence cannot have more than one AsyncSequence child (as in BT.CPP)"]


def test_set_blackboard_prepare_hook_keeps_the_value_as_written():
    tree = bt_interp.loads(xml('<Sequence><SetBlackboard value="3.50" output_key="v"/>'
                               '<SetBlackboard value="{v}" output_key="w"/></Sequence>'))
    assert tree.tick() is Status.SUCCESS
    assert tree.blackboard.get("w") == "3.50"


# -- the public API -----------------------------------------------------------------------------------
def test_validate_takes_a_path_a_pathlike_or_text(tmp_path):
    f = tmp_path / "t.xml"
    f.write_text(xml("<Nope/>"))
    for source in (str(f), f, f.read_text(), f.read_bytes()):
        ds = bt_interp.validate(source)
        assert [d.message for d in ds] == ["unknown node 'Nope'"]
        assert ds[0].loc.line == 1 and ds[0].loc.col == 76
    assert bt_interp.validate(str(f))[0].loc.file == str(f)
    assert bt_interp.validate(f.read_text(), path="named.xml")[0].loc.file == "named.xml"


def test_validate_reports_what_cannot_be_read_instead_of_raising(tmp_path):
    ds = bt_interp.validate(tmp_path / "missing.xml")
    assert ds and ds[0].severity == "error" and "missing.xml" in ds[0].format()
    (tmp_path / "bad.xml").write_text("<root><BehaviorTree ID='T'>")
    ds = bt_interp.validate(tmp_path / "bad.xml")
    assert len(ds) == 1 and ds[0].message.startswith("malformed XML")


def test_validate_registry_plugins_models_and_warnings(tmp_path):
    text = xml('<Sequence><Drive/><SubTree ID="S" extra="1"/></Sequence>',
               SUB, '<TreeNodesModel><SubTree ID="S"/></TreeNodesModel>')
    assert errors(text) == ["unknown node 'Drive'"]
    reg = Registry()
    reg.action("Drive")(lambda: True)
    assert errors(text, registry=reg, runnable=True) == []
    plugin = tmp_path / "drive_plugin.py"
    plugin.write_text("from bt_interp import action\n@action('Drive')\ndef drive():\n    return True\n")
    assert errors(text, plugins=[str(plugin)]) == []
    from bt_interp.core.model import NodeModel
    assert errors(text, models={"Drive": NodeModel("Drive", "Action")}) == []
    assert [d.severity for d in bt_interp.validate(text, registry=reg)] == []  # no warning: model has no ports
    warned = text.replace('<SubTree ID="S"/>', '<SubTree ID="S"><input_port name="goal" default="{g}"/></SubTree>')
    ds = bt_interp.validate(warned, registry=reg)
    assert [(d.severity, d.message) for d in ds] == [("warning", "SubTree 'S' has no port 'extra' in its model")]
    assert bt_interp.validate(warned, registry=reg, warnings=False) == []


def test_a_file_name_with_a_line_break_is_a_path(tmp_path):
    f = tmp_path / "a\nb.xml"
    f.write_text(xml("<Nope/>"))
    assert [d.message for d in bt_interp.validate(str(f))] == ["unknown node 'Nope'"]


def test_validate_is_exported():
    assert "validate" in bt_interp.__all__
    assert Path(bt_interp.validate.__code__.co_filename).name == "validation.py"
