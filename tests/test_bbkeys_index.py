"""`unwritten_keys` judged from the XML reader's node index gives exactly what the walk gives.

The index lets a shape of nodes that can neither read nor write a key (no ports, no conditions,
no port default naming a key) be passed over at once; this pins that nothing else changes: the
same diagnostics in the same order, the hints given to the first keys in file order, a plugin's
strings counted as written even when its nodes are passed over, and a read through a port's
default found on a node with no attributes at all.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from bt_interp import Registry, formats
from bt_interp.loading import bbkeys
from bt_interp.loading.validation import judge
from bt_interp.plugins import auv

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT.parent / "shared" / "corpus" / "btcpp"
SHIPPED = sorted((ROOT / "trees").glob("*.xml"))
CORPUS_FILES = sorted(p for p in CORPUS.glob("*") if p.suffix in (".xml", ".btproj")) if CORPUS.is_dir() else []


def _auv_registry() -> Registry:
    reg = Registry()
    auv.register(reg)
    return reg


def _both(text: str, reg: Registry, path: str | None = None) -> list[str]:
    """The diagnostics with the index and with the walk (asserted equal), formatted."""
    doc, shapes = formats.parse_with_shapes(text, path=path, format="xml")
    assert shapes.node_index is not None and bbkeys._describes(shapes.node_index, doc)
    indexed = bbkeys.unwritten_keys(doc, reg, index=shapes.node_index)
    walked = bbkeys.unwritten_keys(doc, reg)
    assert [d.format() for d in indexed] == [d.format() for d in walked]
    assert indexed == walked
    return [d.format() for d in indexed]


@pytest.mark.parametrize("path", SHIPPED + CORPUS_FILES, ids=lambda p: p.name)
def test_the_shipped_trees_and_the_corpus_judge_the_same_with_the_index(path):
    try:
        _both(path.read_text(encoding="utf-8"), _auv_registry(), str(path))
    except formats.LoadError:
        pass  # a file the reader refuses never reaches the judge


def _many_misspelt(n: int) -> str:
    legs = "\n".join(f'      <Sequence name="leg{i}"><AlwaysSuccess/><DepthOkay max_depth="{{max_dept{i % 7}}}"/>'
                     f'<Inverter><AlwaysFailure/></Inverter></Sequence>' for i in range(n))
    return f"""<root BTCPP_format="4" main_tree_to_execute="M">
  <BehaviorTree ID="M">
    <Sequence>
{legs}
      <SubTree ID="Other"/>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Other">
    <Sequence><BatteryOkay min_battery="{{min_batery}}"/><AlwaysSuccess/></Sequence>
  </BehaviorTree>
</root>
"""


def test_many_reads_of_a_few_misspelt_keys_are_each_reported():
    """The did-you-mean is asked once a key: 150 reads of 7 misspelt keys are 150 errors, in file
    order, both ways."""
    out = _both(_many_misspelt(150), _auv_registry(), "many.xml")
    assert len(out) == 151 and not any("warning" in d for d in out)
    assert out[0].startswith("many.xml:4:67: error: ") and "max_dept0" in out[0]
    assert all("reads the blackboard entry 'max_dept" in d for d in out[:-1]) and "'min_batery'" in out[-1]
    few = _both(_many_misspelt(3), _auv_registry(), "few.xml")
    assert len(few) == 4 and "'min_batery'" in few[-1] and few[-1].startswith("few.xml:11:")


def _many_keys(n: int) -> str:
    legs = "\n".join(f'      <DepthOkay name="d{i}" max_depth="{{max_dept{i}}}"/>' for i in range(n))
    return f"""<root BTCPP_format="4" main_tree_to_execute="M">
  <BehaviorTree ID="M">
    <Sequence>
{legs}
    </Sequence>
  </BehaviorTree>
</root>
"""


def test_keys_past_the_hint_budget_are_a_warning_never_silently_clean():
    """The first 100 keys in the file get their did-you-mean (here each is close to max_depth: an
    error); the rest are not judged, and a warning names them, so the file is not clean."""
    out = _both(_many_keys(130), _auv_registry(), "k.xml")
    errors = [d for d in out if ": error: " in d]
    warnings = [d for d in out if ": warning: " in d]
    assert len(errors) == 100 and "'max_dept0'" in errors[0] and "'max_dept99'" in errors[-1]
    assert len(warnings) == 1
    assert warnings[0].startswith("k.xml:104:") and ("30 more blackboard entries that no node, script or mission "
                                                     "parameter writes were not checked for a misspelling (100 were): "
                                                     "'max_dept100', 'max_dept101'") in warnings[0]
    assert "and 25 more" in warnings[0]
    assert not [d for d in _both(_many_keys(100), _auv_registry(), "k.xml") if ": warning: " in d]


def test_a_plugin_that_names_a_key_writes_it_even_when_its_nodes_are_passed_over():
    reg = _auv_registry()

    @reg.action("ArmLimit")
    def arm_limit(blackboard):  # no ports: its shape is passed over, its strings still count
        blackboard["depth_limit"] = 12.0
        return True

    text = """<root BTCPP_format="4" main_tree_to_execute="M">
  <BehaviorTree ID="M">
    <Sequence><ArmLimit/><DepthOkay max_depth="{depth_limit}"/></Sequence>
  </BehaviorTree>
</root>
"""
    assert _both(text, reg) == []
    assert len(_both(text.replace("{depth_limit}", "{depth_limt}"), reg)) == 1


def test_a_read_through_a_ports_default_is_found_on_a_node_with_no_attributes():
    reg = Registry()

    @reg.condition("Deep")
    def deep(blackboard, limit: float = "{depth_limt}"):
        return True

    text = """<root BTCPP_format="4" main_tree_to_execute="M">
  <BehaviorTree ID="M">
    <Sequence><Script code="depth_limit := 3"/><Deep/><Deep/></Sequence>
  </BehaviorTree>
</root>
"""
    out = _both(text, reg, "d.xml")
    assert len(out) == 2
    assert out[0].startswith("d.xml:3:48: error: port 'limit' of node 'Deep' reads the blackboard entry 'depth_limt', "
                             "which no node, script or mission parameter writes (the port's default, '{depth_limt}')")


def test_load_judges_with_the_index(monkeypatch):
    """`judge` hands the reader's index on (so `load` pays for the busy shapes only)."""
    given = []
    real = bbkeys.unwritten_keys

    def spy(*args, **kwargs):
        given.append(kwargs.get("index"))
        return real(*args, **kwargs)

    monkeypatch.setattr(bbkeys, "unwritten_keys", spy)
    doc, shapes = formats.parse_with_shapes(_many_misspelt(3), format="xml")
    diags, _ = judge(doc, _auv_registry(), shapes=shapes, runnable=False)
    assert given and given[0] is shapes.node_index
    assert [d.code for d in diags] == ["unwritten-key"] * 4


def test_a_misspelt_key_past_a_hundred_program_set_ones_is_not_a_clean_file(tmp_path):
    """100 entries the program sets (no near neighbour: no error) used the whole hint budget, and a
    misspelt `{maxdepth}` after them was not judged: `validate` said "1 clean". It now warns, naming it."""
    from click.testing import CliRunner
    from bt_interp.cli import main
    legs = "".join(f'<DepthOkay name="d{i}" max_depth="{{prog_set_{i}_zz}}"/>' for i in range(100))
    tree = tmp_path / "k.xml"
    tree.write_text(f'<root BTCPP_format="4" main_tree_to_execute="M"><BehaviorTree ID="M"><Sequence>{legs}'
                    f'<DepthOkay max_depth="{{maxdepth}}"/></Sequence></BehaviorTree></root>', encoding="utf-8")
    r = CliRunner().invoke(main, ["validate", str(tree)])
    assert "1 more blackboard entry that no node, script or mission parameter writes was not checked for a " \
           "misspelling (100 were): 'maxdepth'" in r.output, r.output
    assert r.output.rstrip().endswith("1 file(s) checked: 0 clean, 0 error(s), 1 warning(s)"), r.output
