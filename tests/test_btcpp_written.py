"""What BT.CPP writes itself loads: `writeTreeToXML(tree, add_metadata=true, add_builtin_models=true)`
(Groot2's FULLTREE answer, the tree inside a FileLogger2 .btlog) and Groot2's saved projects
(.btproj) validate clean and run; a file without BTCPP_format loads as BT.CPP loads it, with the
same warning in `validate` and in `load` (issue 26 item 6).

The samples in tests/data/btcpp_written/ were written by BehaviorTree.CPP (behaviortreepy 0.1.4):
`*_fulltree.xml` is the FULLTREE answer of a Groot2Publisher on `*_source.xml`, `instances.btlog`
the FileLogger of the same tree.  With behaviortreepy installed, `test_btcpp_writes_the_samples`
writes them again and checks they are still what BT.CPP writes.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

import bt_interp
from bt_interp.cli import main
from bt_interp.core.errors import LoadError
from bt_interp.formats import xml as bxml
from bt_interp.groot.btlog import read_btlog
from bt_interp.engine.registry import Registry
from bt_interp.core.status import Status

DATA = Path(__file__).parent / "data" / "btcpp_written"


def _registry() -> Registry:
    reg = Registry()
    reg.register_action("Fire", lambda: True)  # the one custom action of instances_source.xml
    return reg


def _problems(source, **kw) -> list[tuple]:
    return [(d.severity, d.message, d.loc.line if d.loc else None, d.loc.col if d.loc else None)
            for d in bt_interp.validate(source, **kw)]


# -- writeTreeToXML with metadata and built-in models ------------------------------------------------
@pytest.mark.parametrize("name", ["subtree_fulltree.xml", "instances_fulltree.xml"])
def test_fulltree_validates_clean(name):
    path = DATA / name
    assert _problems(path, registry=_registry()) == []
    assert _problems(path, registry=_registry(), runnable=True) == []


@pytest.mark.parametrize("name, nodes", [("subtree_fulltree.xml", 11), ("instances_fulltree.xml", 23)])
def test_fulltree_runs_the_tree_btcpp_ran(name, nodes):
    tree = bt_interp.load(str(DATA / name), _registry())
    # the root tree is the one BT.CPP marks _fullpath="" (the file names no main tree), and every
    # SubTree instance is built, as BT.CPP numbered them (_uid 1..N)
    assert tree.tree_id == "Main"
    assert len(tree.nodes) == nodes
    text = (DATA / name).read_text()
    assert f'_uid="{nodes}"' in text and f'_uid="{nodes + 1}"' not in text
    assert tree.tick() is Status.SUCCESS
    assert getattr(tree, "load_warnings") == []


def test_the_tree_inside_a_btcpp_btlog_validates_and_runs():
    log = read_btlog(str(DATA / "instances.btlog"))
    assert log.xml.startswith('<root BTCPP_format="4">')
    assert _problems(log.xml, registry=_registry(), runnable=True) == []
    tree = bt_interp.loads(log.xml, _registry())
    assert (tree.tree_id, len(tree.nodes), tree.tick()) == ("Main", 23, Status.SUCCESS)


def test_btrun_validates_and_runs_a_fulltree():
    runner = CliRunner()
    res = runner.invoke(main, ["validate", str(DATA / "subtree_fulltree.xml")])
    assert res.exit_code == 0, res.output
    assert "1 clean, 0 error(s), 0 warning(s)" in res.output
    res = runner.invoke(main, ["run", str(DATA / "subtree_fulltree.xml"), "--ticks", "3", "--quiet"])
    assert res.exit_code == 0, res.output
    assert "outcome: tree returned SUCCESS" in res.output


# -- what is still refused: the class is BT.CPP's own output, not anything with an underscore -------
def test_autoremap_is_a_port_of_subtree_models_only():
    text = ('<root BTCPP_format="4"><BehaviorTree ID="M"><A/></BehaviorTree><TreeNodesModel>\n'
            '<Action ID="A"><input_port name="_autoremap"/></Action>\n'
            '<SubTree ID="S"><input_port name="_autoremap" type="bool" default="false"/>'
            '<input_port name="_x"/></SubTree>\n'
            '<SubTree ID="SubTree"><input_port name="_autoremap" type="bool" default="false"/></SubTree>\n'
            '</TreeNodesModel></root>\n')
    assert [(sev, msg, line) for sev, msg, line, _ in _problems(text)] == [
        ("error", "'ports' of node model 'A': '_autoremap' is not a valid name", 2),
        ("error", "'ports' of node model 'S': '_x' is not a valid name", 3),
    ]


def _instances(second_root: str, meta: str = ' _fullpath="Leg::2"', meta2: str = ' _fullpath="other"') -> str:
    return ('<root BTCPP_format="4">\n'
            '<BehaviorTree ID="Main" _fullpath=""><Sequence _uid="1">'
            '<SubTree ID="Leg" _fullpath="Leg::2" _uid="2"/><SubTree ID="Leg" _fullpath="other" _uid="4"/>'
            '</Sequence></BehaviorTree>\n'
            f'<BehaviorTree ID="Leg"{meta}><AlwaysSuccess name="ok" _uid="3"/></BehaviorTree>\n'
            f'<BehaviorTree ID="Leg"{meta2}>{second_root}</BehaviorTree>\n'
            '</root>\n')


def test_instance_copies_must_be_alike():
    same = _instances('<AlwaysSuccess name="ok" _uid="5"/>')
    assert _problems(same, runnable=True) == []
    tree = bt_interp.loads(same)
    assert (tree.tree_id, len(tree.nodes), tree.tick()) == ("Main", 5, Status.SUCCESS)
    for other in ('<AlwaysFailure name="ok" _uid="5"/>', '<AlwaysSuccess name="renamed" _uid="5"/>',
                  '<AlwaysSuccess name="ok" _uid="5" _skipIf="true"/>'):
        diags = bt_interp.validate(_instances(other))
        assert [(d.message, d.loc.line, d.code) for d in diags] == [
            ("duplicate BehaviorTree ID 'Leg' (first defined at line 3)", 4, "duplicate-tree")]
        assert "this one differs from the first" in diags[0].hint
    # without BT.CPP's _fullpath on both, a repeated ID is the plain error it always was
    for meta, meta2 in (("", ' _fullpath="other"'), (' _fullpath="Leg::2"', "")):
        diags = bt_interp.validate(_instances('<AlwaysSuccess name="ok" _uid="5"/>', meta, meta2))
        assert [(d.message, d.hint) for d in diags] == [
            ("duplicate BehaviorTree ID 'Leg' (first defined at line 3)",
             "tree IDs must be unique in a file and its includes")]


def test_the_fullpath_root_is_the_main_tree_only_in_a_file_btcpp_wrote():
    two = ('<root BTCPP_format="4"><BehaviorTree ID="A"{a}><AlwaysSuccess/></BehaviorTree>'
           '<BehaviorTree ID="B"{b}><AlwaysFailure/></BehaviorTree></root>')
    assert bt_interp.loads(two.format(a=' _fullpath="x"', b=' _fullpath=""')).tree_id == "B"
    for a, b in ((' _fullpath=""', ""), (' _fullpath=""', ' _fullpath=""'), ("", "")):
        msgs = [d.message for d in bt_interp.validate(two.format(a=a, b=b), runnable=True)]
        assert msgs == ["the file has several trees and does not say which one to run"]


# -- Groot2's saved project ---------------------------------------------------------------------------
def test_groot2_project_validates_and_runs():
    project = DATA / "project" / "project.btproj"
    assert _problems(project, registry=_registry(), runnable=True, tree_id="Main") == []
    tree = bt_interp.load(str(project), _registry(), tree_id="Main")
    assert tree.tick() is Status.SUCCESS


# -- no BTCPP_format: BT.CPP loads it with a warning ------------------------------------------------
NO_FORMAT = '<root main_tree_to_execute="M">\n  <BehaviorTree ID="M"><AlwaysSuccess/></BehaviorTree>\n</root>\n'
WARNING = (1, 1, "warning", "<root> has no BTCPP_format: this may be a BT.CPP v3 file")


def test_no_format_is_the_same_warning_in_validate_and_load(tmp_path):
    path = tmp_path / "old.xml"
    path.write_text(NO_FORMAT)
    assert [(d.loc.line, d.loc.col, d.severity, d.message) for d in bt_interp.validate(path)] == [WARNING]
    tree = bt_interp.load(str(path))
    assert [(d.loc.line, d.loc.col, d.severity, d.message) for d in getattr(tree, "load_warnings")] == [WARNING]
    assert tree.tick() is Status.SUCCESS
    res = CliRunner().invoke(main, ["run", str(path), "--ticks", "1", "--quiet"])
    assert res.exit_code == 0, res.output
    assert f"{path}:1:1: warning: <root> has no BTCPP_format: this may be a BT.CPP v3 file" in res.output
    assert "outcome: tree returned SUCCESS" in res.output


def test_a_load_error_beside_the_warning_is_headed_by_the_error(tmp_path):
    path = tmp_path / "old.xml"
    path.write_text(NO_FORMAT.replace("<AlwaysSuccess/>", "<Nope/>"))
    with pytest.raises(LoadError) as info:
        bt_interp.load(str(path))
    err = info.value
    assert (err.message, err.loc.line, err.loc.col) == ("unknown node 'Nope'", 2, 24)
    assert [d.severity for d in err.diagnostics] == ["warning", "error"]
    assert str(err).splitlines()[0] == (f"{path}:1:1: warning: <root> has no BTCPP_format: this may be a "
                                        "BT.CPP v3 file (hint: add BTCPP_format=\"4\" once the file is v4 "
                                        "(`btrun convert --from-v3` does both))")


# -- the samples are what BT.CPP writes -------------------------------------------------------------
def test_btcpp_writes_the_samples(tmp_path):
    bt = pytest.importorskip("behaviortreepy")
    sys.path.insert(0, str(Path(__file__).parent))
    from grootclient import Client, free_port_pair, normalise_tree_xml

    for stem in ("subtree", "instances"):
        factory = bt.BehaviorTreeFactory()
        if stem == "instances":  # (a registered node is among the written models, used or not)
            factory.register_simple_action("Fire", lambda node: bt.NodeStatus.SUCCESS)
        tree = factory.create_tree_from_text((DATA / f"{stem}_source.xml").read_text())
        port = free_port_pair()
        publisher = bt.Groot2Publisher(tree, port)
        with Client(port) as client:
            written = client.fulltree()
        log_path = tmp_path / f"{stem}.btlog"
        logger = bt.FileLogger(tree, str(log_path))
        assert tree.tick_once() == bt.NodeStatus.SUCCESS
        logger.flush()
        del logger, publisher
        assert normalise_tree_xml(written) == normalise_tree_xml((DATA / f"{stem}_fulltree.xml").read_text())
        assert read_btlog(str(log_path)).xml == written
        assert _problems(written, registry=_registry(), runnable=True) == []
        ours = bt_interp.loads(written, _registry())
        assert ours.tick() is Status.SUCCESS
