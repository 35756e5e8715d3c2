"""The exact text of messages users met in the first minutes (issue 18): each is asserted whole."""

from __future__ import annotations

import textwrap

import pytest
from click.testing import CliRunner

from bt_interp.cli import main
from bt_interp.core.errors import did_you_mean


@pytest.fixture
def runner():
    return CliRunner()


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text).lstrip(), encoding="utf-8")
    return p


def run(runner, tmp_path, *args):
    res = runner.invoke(main, [str(a) for a in args], catch_exceptions=False)
    out = "".join(line for line in res.output.splitlines(keepends=True)
                  if not line.startswith("backend: none:"))  # the note of a run without a vehicle
    return res.exit_code, out.replace(str(tmp_path) + "/", "")


def test_did_you_mean_names_each_candidate_once():
    assert did_you_mean("NoLeakz", ["NoLeaks", "NoLeaks", "NoLeak"]) == "did you mean 'NoLeak' or 'NoLeaks'?"


def test_unknown_node_known_to_registry_and_palette_is_suggested_once(runner, tmp_path):
    f = write(tmp_path, "dym.xml", """
        <root BTCPP_format="4" main_tree_to_execute="T">
          <BehaviorTree ID="T">
            <NoLeakz/>
          </BehaviorTree>
          <TreeNodesModel><Condition ID="NoLeaks"/></TreeNodesModel>
        </root>
        """)
    code, out = run(runner, tmp_path, "validate", f)
    assert code == 1
    assert out.splitlines()[:4] == [
        "dym.xml:3:5: error: unknown node 'NoLeakz'",
        "        <NoLeakz/>",
        "        ^",
        "  hint: did you mean 'NoLeaks'? (declare it in <TreeNodesModel> (or a --models palette) "
        "or load its plugin with --plugin)"]


def test_unclosed_element_is_named_with_its_line(runner, tmp_path):
    f = write(tmp_path, "unclosed.xml", """
        <root BTCPP_format="4" main_tree_to_execute="T">
          <BehaviorTree ID="T">
            <Sequence>
              <Fallback>
                <AlwaysSuccess/>
            </Sequence>
          </BehaviorTree>
        </root>
        """)
    code, out = run(runner, tmp_path, "validate", f)
    assert code == 1
    assert out == (
        "unclosed.xml:6:7: error: malformed XML: mismatched tag: <Fallback> (line 4) is still open at </Sequence>\n"
        "        </Sequence>\n"
        "          ^\n"
        "  hint: close <Fallback> with </Fallback> first, or fix the name of the closing tag\n"
        "1 file(s) checked: 0 clean, 1 error(s), 0 warning(s)\n")


def test_misspelt_closing_tag_names_the_open_element(runner, tmp_path):
    f = write(tmp_path, "mis.xml", """
        <root BTCPP_format="4">
          <BehaviorTree ID="T">
            <Sequence>
              <AlwaysSuccess/>
            </Sequense>
          </BehaviorTree>
        </root>
        """)
    code, out = run(runner, tmp_path, "validate", f)
    assert out.splitlines()[0] == ("mis.xml:5:7: error: malformed XML: mismatched tag: <Sequence> (line 3) "
                                   "is still open at </Sequense>")


def test_truncated_file_points_at_the_open_element(runner, tmp_path):
    f = tmp_path / "trunc.xml"
    f.write_text('<root BTCPP_format="4">\n  <BehaviorTree ID="T">\n    <Sequence>\n      <AlwaysSuccess/>\n')
    code, out = run(runner, tmp_path, f)  # loading for a run says the same as validate
    assert code == 2
    assert out == (
        "trunc.xml:3:5: error: malformed XML: the file ends while <Sequence> (line 3) is still open\n"
        "        <Sequence>\n"
        "        ^\n"
        "  hint: the file looks truncated: it still needs </Sequence></BehaviorTree></root>\n")


def test_file_cut_inside_a_tag_says_it_may_be_truncated(runner, tmp_path):
    f = tmp_path / "cut.xml"
    f.write_text('<root BTCPP_format="4">\n  <BehaviorTree ID="T">\n    <Sequ')
    code, out = run(runner, tmp_path, "validate", f)
    assert out.splitlines()[:4] == [
        "cut.xml:3:5: error: malformed XML: unclosed token",
        "        <Sequ",
        "        ^",
        "  hint: a tag, comment or CDATA section is not finished (is the file truncated?)"]


V3_FILE = """
    <root main_tree_to_execute="T">
      <BehaviorTree ID="T">
        <Parallel success_threshold="1">
          <SubTreePlus ID="S" __autoremap="true"/>
          <ManualSelector><AlwaysSuccess/></ManualSelector>
        </Parallel>
      </BehaviorTree>
      <BehaviorTree ID="S"><AlwaysSuccess/></BehaviorTree>
    </root>
    """


def test_v3_file_gets_the_v3_explanations_not_the_v4_checks_noise(runner, tmp_path):
    f = write(tmp_path, "v3.xml", V3_FILE)
    code, out = run(runner, tmp_path, "validate", f)
    assert code == 1
    firsts = [line for line in out.splitlines() if ": error: " in line or ": warning: " in line]
    assert firsts == [
        "v3.xml:1:1: warning: <root> has no BTCPP_format: this may be a BT.CPP v3 file",
        "v3.xml:3:34: error: Parallel port 'success_threshold' is v3",
        "v3.xml:4:7: error: SubTreePlus is v3: in v4 SubTree itself remaps {key} ports and passes literals",
        "v3.xml:5:7: error: ManualSelector is a v3 node",
    ]
    # running it reports the same, not the schema's "'SubTreePlus' is not allowed in child 1"
    code, out = run(runner, tmp_path, f)
    assert code == 2
    assert "not allowed" not in out
    assert out.splitlines()[-1] == "3 errors"


def test_running_a_v3_file_explains_its_v3_nodes_not_unknown_v4_ones(runner, tmp_path):
    f = write(tmp_path, "v3e.xml", """
        <root main_tree_to_execute="T">
          <BehaviorTree ID="T">
            <ManualSelector><AlwaysSuccess/></ManualSelector>
          </BehaviorTree>
        </root>
        """)
    code, out = run(runner, tmp_path, f)
    assert code == 2
    assert out.splitlines()[4:] == ["v3e.xml:3:5: error: ManualSelector is a v3 node",
                                    "        <ManualSelector><AlwaysSuccess/></ManualSelector>",
                                    "        ^",
                                    "  hint: there is no v4 node: choose the branch with a Switch or a script"]
    assert "unknown node" not in out


PLUGIN = """
def register(registry):
    @registry.action("Nothing")
    def nothing():
        return None
"""


def test_plugin_bad_result_says_its_location_and_hint_once(runner, tmp_path):
    p = write(tmp_path, "errs.py", PLUGIN)
    f = write(tmp_path, "errs.xml", """
        <root BTCPP_format="4" main_tree_to_execute="T">
          <BehaviorTree ID="T">
            <Fallback>
              <Nothing name="nada"/>
              <AlwaysFailure/>
            </Fallback>
          </BehaviorTree>
        </root>
        """)
    code, out = run(runner, tmp_path, f, "--plugin", p, "--quiet")
    assert code == 1
    assert out.splitlines()[:4] == [
        "errs.xml:4:7: error: node 'T/nada' returned None; an action must return a bool or "
        "Status.SUCCESS/FAILURE",
        "          <Nothing name=\"nada\"/>",
        "          ^",
        "  hint: return True/False or Status.SUCCESS/Status.FAILURE; the node returned FAILURE; "
        "run with --strict to stop on plugin errors"]
    code, out = run(runner, tmp_path, f, "--plugin", p, "--strict")
    assert code == 3
    assert out.splitlines()[-3:] == [
        "          <Nothing name=\"nada\"/>", "          ^",
        "  hint: --strict stops the run at the first plugin error; without it the node returns FAILURE "
        "(the fallback takes over) and the run goes on"]


def test_script_of_a_node_is_a_script_error_not_a_plugin_error(runner, tmp_path):
    p = write(tmp_path, "errs.py", PLUGIN)
    f = write(tmp_path, "s.xml", """
        <root BTCPP_format="4" main_tree_to_execute="T">
          <BehaviorTree ID="T">
            <Fallback>
              <Nothing _skipIf="nope == 1"/>
              <AlwaysFailure/>
            </Fallback>
          </BehaviorTree>
        </root>
        """)
    code, out = run(runner, tmp_path, f, "--plugin", p, "--quiet")
    assert code == 1
    lines = out.splitlines()
    assert lines[:3] == [
        "s.xml:4:25: error: node 'T/Nothing': error in script [nope == 1]: Variable not found: nope",
        "          <Nothing _skipIf=\"nope == 1\"/>",
        "                            ^"]
    assert lines[-1] == "script error: T/Nothing: node 'T/Nothing': error in script [nope == 1]: " \
                        "Variable not found: nope (1x)"


def test_nodes_no_builtins_with_a_plugin_writes_only_that_plugins_nodes(runner, tmp_path):
    p = write(tmp_path, "my.py", PLUGIN)
    out = tmp_path / "palette.xml"
    code, text = run(runner, tmp_path, "nodes", "--groot", "--plugin", p, "--no-builtins", "-o", out)
    assert code == 0
    assert text == "wrote 1 node(s) to palette.xml\n"
    assert out.read_text() == ('<?xml version="1.0" encoding="UTF-8"?>\n<root BTCPP_format="4">\n'
                               '  <TreeNodesModel>\n    <Action ID="Nothing"/>\n  </TreeNodesModel>\n</root>\n')
    # without --plugin, --no-builtins still lists the installed plugins (the AUV nodes)
    code, text = run(runner, tmp_path, "nodes", "--no-builtins")
    assert "NoLeaks" in text and "Sequence" not in text
