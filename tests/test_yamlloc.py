"""Hostile input for the scenario and campaign-plan loaders (shared by bt_interp.formats.yamlloc)."""

from __future__ import annotations

import pytest

from bt_interp.backends.sim import load_scenario, loads_scenario
from bt_interp.campaign.plan import load_plan, loads_plan
from bt_interp.core.errors import LoadError

BOMB = "".join(f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * 9) if i else 'x'}]\n" for i in range(9))


@pytest.mark.parametrize("loads", [loads_scenario, loads_plan])
def test_alias_bombs_are_refused_at_the_first_alias(loads):
    with pytest.raises(LoadError) as ei:
        loads(BOMB)
    d = ei.value.diagnostics[0]
    assert "alias '*l0' is not allowed" in d.message and (d.loc.line, d.loc.col) == (2, 10)  # the first `*l0`
    assert "anchors and aliases" in d.hint


@pytest.mark.parametrize("load,what", [(load_scenario, "scenario"), (load_plan, "campaign plan")])
def test_files_that_are_not_utf8_get_a_located_error(tmp_path, load, what):
    f = tmp_path / "latin1.yaml"
    f.write_bytes(b"name: ok\ndescription: caf\xe9\n")
    with pytest.raises(LoadError) as ei:
        load(str(f))
    d = ei.value.diagnostics[0]
    assert d.message == f"{what} is not UTF-8 text (byte 0xe9)"
    assert (d.loc.file, d.loc.line, d.loc.col) == (str(f), 2, 17)


@pytest.mark.parametrize("loads", [loads_scenario, loads_plan])
def test_syntax_errors_are_located(loads):
    with pytest.raises(LoadError) as ei:
        loads("name: x\nworld: [unclosed\n")
    d = ei.value.diagnostics[0]
    assert d.message.startswith("invalid YAML") and d.loc.line >= 2


# --- the compiled validator (jsonschema-rs) answers "valid" only where jsonschema finds no error ---

def _variants():
    import datetime
    from pathlib import Path

    import yaml

    from bt_interp.backends.sim.scenario import SCHEMA_PATH as SCENARIO_SCHEMA
    from bt_interp.campaign.plan import SCHEMA_PATH as PLAN_SCHEMA
    root = Path(__file__).resolve().parent.parent
    for f in sorted((root / "scenarios").glob("*.yaml")):
        yield SCENARIO_SCHEMA, f.name, yaml.safe_load(f.read_text(encoding="utf-8"))
    for f in sorted((root / "campaigns").glob("*.yaml")):
        yield PLAN_SCHEMA, f.name, yaml.safe_load(f.read_text(encoding="utf-8"))
    nominal = yaml.safe_load((root / "scenarios" / "nominal.yaml").read_text(encoding="utf-8"))
    for label, key, value in [("date", "description", datetime.date(2020, 1, 1)), ("bytes", "name", b"x"),
                              ("huge seed", "seed", 10 ** 40), ("string seed", "seed", "x"),
                              ("int key", 1, 2), ("unknown key", "wrold", {}), ("nan step", "step", float("nan"))]:
        yield SCENARIO_SCHEMA, label, {**nominal, key: value}
    yield SCENARIO_SCHEMA, "no world", {k: v for k, v in nominal.items() if k != "world"}


@pytest.mark.parametrize("schema,label,data", list(_variants()), ids=lambda x: x if isinstance(x, str) else "")
def test_compiled_schema_check_agrees_with_jsonschema(schema, label, data):
    from bt_interp.formats.yamlloc import schema_validator
    v = schema_validator(schema)
    assert v._fast is not None  # jsonschema-rs is a dependency: the fast path is the one under test
    complete = list(v.full().iter_errors(data))
    assert (list(v.iter_errors(data)) == []) == (complete == [])
    assert v.is_valid(data) == (complete == [])
    if label.endswith(".yaml"):
        assert complete == []  # shipped files are valid


def test_libyaml_and_pure_python_composition_agree(monkeypatch):
    """compose() uses libyaml when the text can hold no alias: the same data, the same JSON paths,
    the same marks as the pure-Python loader, for every shipped scenario and plan."""
    from pathlib import Path

    import bt_interp.formats.yamlloc as yl
    if yl._CLoader is None:
        pytest.skip("PyYAML without libyaml")
    root = Path(__file__).resolve().parent.parent
    files = sorted((root / "scenarios").glob("*.yaml")) + sorted((root / "campaigns").glob("*.yaml"))
    assert len(files) > 10
    for f in files:
        text = f.read_text(encoding="utf-8")
        fast_data, fast_nodes = yl.compose(text, f)
        monkeypatch.setattr(yl, "_CLoader", None)
        slow_data, slow_nodes = yl.compose(text, f)
        monkeypatch.undo()
        assert fast_data == slow_data and list(fast_nodes) == list(slow_nodes), f
        marks = {k: (n.start_mark.line, n.start_mark.column, n.end_mark.line, n.end_mark.column)
                 for k, n in fast_nodes.items()}
        assert marks == {k: (n.start_mark.line, n.start_mark.column, n.end_mark.line, n.end_mark.column)
                         for k, n in slow_nodes.items()}, f


@pytest.mark.parametrize("loads", [loads_scenario, loads_plan])
def test_yaml_errors_read_by_libyaml_keep_the_pure_python_message(loads, monkeypatch):
    import bt_interp.formats.yamlloc as yl
    text = "name: x\nworld: {a: 1\nb: [\n"
    with pytest.raises(LoadError) as fast:
        loads(text)
    monkeypatch.setattr(yl, "_CLoader", None)
    with pytest.raises(LoadError) as slow:
        loads(text)
    assert [d.format() for d in fast.value.diagnostics] == [d.format() for d in slow.value.diagnostics]


@pytest.mark.parametrize("libyaml", [True, False])
@pytest.mark.parametrize("loads", [loads_scenario, loads_plan])
def test_a_key_written_twice_is_an_error_as_in_tree_files(loads, libyaml, monkeypatch):
    """YAML keeps the last of two equal keys and drops the first silently: a scenario's second
    `seed:` or a fault's second `at:` would win unseen.  Refused, located, as in tree files."""
    import bt_interp.formats.yamlloc as yl
    if not libyaml:
        monkeypatch.setattr(yl, "_CLoader", None)
    with pytest.raises(LoadError) as ei:
        loads("name: x\nseed: 1\nworld:\n  depth: 40\n  depth: 50\nseed: 2\n")
    assert [(d.message, d.loc.line, d.loc.col, d.hint) for d in ei.value.diagnostics] == [
        ("duplicate key 'depth' (first at line 4)", 5, 3, "each key may appear once in a mapping"),
        ("duplicate key 'seed' (first at line 2)", 6, 1, "each key may appear once in a mapping")]
