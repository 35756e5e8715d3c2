"""Hostile input for the scenario and campaign-plan loaders (shared by bt_interp.yamlloc)."""

from __future__ import annotations

import pytest

from bt_interp.backends.sim import load_scenario, loads_scenario
from bt_interp.campaign.plan import load_plan, loads_plan
from bt_interp.errors import LoadError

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
