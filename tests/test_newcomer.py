"""Issue 28: a newcomer's first hour, each case through the CLI from a folder made by `btrun examples`.

Every test starts as a new mission engineer does: `btrun examples ex && cd ex`, then edits files
there and runs btrun.  The messages are pinned exactly.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from bt_interp.cli import main

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture
def ex(tmp_path, monkeypatch) -> Path:
    """`btrun examples ex && cd ex`."""
    monkeypatch.chdir(tmp_path)
    r = CliRunner().invoke(main, ["examples", "ex"])
    assert r.exit_code == 0, r.output
    monkeypatch.chdir(tmp_path / "ex")
    return tmp_path / "ex"


def btrun(*args: str) -> tuple[int, str, str]:
    r = CliRunner().invoke(main, list(args))
    return r.exit_code, r.stdout, r.stderr


def edit(path: Path, old: str, new: str) -> int:
    """Replace `old` (once) by `new` in the file; the line number of the edit."""
    text = path.read_text(encoding="utf-8")
    assert text.count(old) == 1, old
    path.write_text(text.replace(old, new), encoding="utf-8")
    return text[:text.index(old)].count("\n") + 1


REPLACED = "note: plugin plugins/auv.py replaces the installed plugin 'auv' (bt_interp.plugins.auv)"


# ---- 1: the copied plugin is the one used ----------------------------------------------------------
def test_examples_writes_settings_that_name_the_copied_plugin(ex):
    assert (ex / "btrun.toml").read_text(encoding="utf-8").splitlines()[-1] == 'plugins = ["plugins/auv.py"]'
    code, out, err = btrun("validate", "--show-config")
    assert code == 0
    assert re.search(r'^plugins = \[".*/ex/plugins/auv.py"\]\s*# .*/ex/btrun.toml$', out, re.M), out


@pytest.mark.parametrize("how", [["--plugin", "plugins/auv.py"], []], ids=["--plugin", "settings"])
def test_the_copied_plugin_replaces_the_installed_one_and_says_so_once(ex, how):
    code, out, err = btrun("trees/auv_mission.xml", "--sim", "--ticks", "3", "-q", *how)
    assert code == 1, err                       # a tick limit: the mission did not finish
    assert "outcome: tick limit  (root RUNNING)" in out
    assert "already registered" not in err
    assert err.count(REPLACED) == 1, err


def test_an_edit_to_the_copied_plugin_is_what_runs(ex):
    line = edit(ex / "plugins" / "auv.py", '    leak = vehicle.leak\n',
                '    raise RuntimeError("my edit runs")\n')
    code, out, err = btrun("trees/auv_mission.xml", "--sim", "--ticks", "3", "-q", "--strict")
    assert code == 3, err
    assert ("trees/auv/safety.xml:17:11: error: node 'AUVMission/Safety/Safety/SafeOrAbort/SafetyChecks/NoLeaks' "
            f"raised RuntimeError: my edit runs, at plugins/auv.py:{line} in no_leaks(): "
            "raise RuntimeError(\"my edit runs\")") in err, err
    # validate loads the copy too (its settings), and so does a campaign (checked in test_campaign_by_name)
    code, out, err = btrun("validate", "trees/auv_mission.xml")
    assert code == 0 and err.count(REPLACED.replace("plugins/auv.py", str(ex / "plugins" / "auv.py"))) <= 1


def test_no_config_uses_the_installed_plugin(ex):
    edit(ex / "plugins" / "auv.py", '    leak = vehicle.leak\n', '    raise RuntimeError("my edit runs")\n')
    code, out, err = btrun("trees/auv_mission.xml", "--sim", "--ticks", "3", "-q", "--strict", "--no-config")
    assert code == 1 and "note:" not in err and "my edit" not in err, err


def test_a_clash_with_an_installed_plugin_of_another_name_names_the_cli_ways_out(ex):
    (ex / "plugins" / "mine.py").write_text(
        "def register(registry):\n    registry.condition('NoLeaks')(lambda: True)\n", encoding="utf-8")
    code, out, err = btrun("trees/auv_mission.xml", "--sim", "--ticks", "1", "--no-config", "--plugin",
                           "plugins/mine.py")
    assert code == 2
    assert "node ID 'NoLeaks' is already registered by bt_interp.plugins.auv" in err
    assert ("hint: pick another ID; a plugin file or module named like an installed plugin (auv.py for 'auv') "
            "replaces it, and --no-default-plugins leaves the installed plugins out (in Python: replace=True)") in err


# ---- 7: a plugin's exception says where in the plugin -------------------------------------------
BROKEN_NODES = '''\
def register(registry):
    @registry.condition("Probe")
    def probe(vehicle):
        helper = vehicle
        return helper.no_such_reading > 1
'''

PROBE_TREE = """\
<root BTCPP_format="4" main_tree_to_execute="M">
  <BehaviorTree ID="M">
    <Fallback>
      <Probe/>
      <AlwaysSuccess/>
    </Fallback>
  </BehaviorTree>
</root>
"""


@pytest.mark.parametrize("strict", [True, False])
def test_a_plugin_exception_names_the_plugin_file_line_and_source(ex, strict):
    (ex / "probe.py").write_text(BROKEN_NODES, encoding="utf-8")
    (ex / "probe.xml").write_text(PROBE_TREE, encoding="utf-8")
    code, out, err = btrun("probe.xml", "--sim", "--plugin", "probe.py", "--ticks", "1",
                           *(["--strict"] if strict else []))
    assert code == (3 if strict else 0), err
    assert ("probe.xml:4:7: error: node 'M/Probe' raised AttributeError: 'SimVehicle' object has no attribute "
            "'no_such_reading', at probe.py:5 in probe(): return helper.no_such_reading > 1") in err, err
    assert "Traceback" not in err


def test_debug_prints_the_whole_traceback(ex):
    (ex / "probe.py").write_text(BROKEN_NODES, encoding="utf-8")
    (ex / "probe.xml").write_text(PROBE_TREE, encoding="utf-8")
    code, out, err = btrun("probe.xml", "--sim", "--plugin", "probe.py", "--ticks", "1", "--strict", "--debug")
    assert code == 3
    tb = err[err.index("Traceback (most recent call last):"):]
    assert 'probe.py", line 5, in probe' in tb and "return helper.no_such_reading > 1" in tb
    assert "AttributeError: 'SimVehicle' object has no attribute 'no_such_reading'" in tb
    # and only with --debug: the next command without it prints none
    code, out, err = btrun("probe.xml", "--sim", "--plugin", "probe.py", "--ticks", "1", "--strict")
    assert code == 3 and "Traceback" not in err


def test_an_exception_inside_a_library_call_is_placed_at_the_plugins_line(ex):
    (ex / "probe.py").write_text('import json\n\ndef register(registry):\n    @registry.condition("Probe")\n'
                                 '    def probe():\n        return json.loads("{not json")\n', encoding="utf-8")
    (ex / "probe.xml").write_text(PROBE_TREE, encoding="utf-8")
    code, out, err = btrun("probe.xml", "--plugin", "probe.py", "--ticks", "1", "--strict", "--no-default-plugins")
    assert code == 3
    assert "raised JSONDecodeError: " in err
    assert ', at probe.py:6 in probe(): return json.loads("{not json")' in err, err


# ---- 6: the project's own scenarios and plans, by name ---------------------------------------------
def test_a_project_scenario_is_found_by_name(ex):
    text = (ex / "scenarios" / "nominal.yaml").read_text(encoding="utf-8")
    (ex / "scenarios" / "mysurvey.yaml").write_text(text.replace("name: nominal", "name: mysurvey"), encoding="utf-8")
    code, out, err = btrun("trees/auv_mission.xml", "--scenario", "mysurvey", "--ticks", "3", "--json")
    assert code == 1, err
    import json
    assert json.loads(out)["outcome"] == "tick limit"
    # from inside trees/ too (the tree's folder's parents are searched up to the project root)
    import os
    os.chdir(ex / "trees")
    code, out, err = btrun("auv_mission.xml", "--scenario", "mysurvey", "--ticks", "3", "-q")
    assert code == 1, err


def test_a_project_scenario_shadows_the_shipped_one_of_its_name(ex):
    # the copy of 'leak' is edited: a leak at 1 s instead of the shipped time
    edit(ex / "scenarios" / "leak.yaml", "name: leak", "name: my_leak")
    code, out, err = btrun("trees/auv_mission.xml", "--scenario", "leak", "--ticks", "2", "--trace", "t.jsonl", "-q")
    import json
    first = json.loads((ex / "t.jsonl").read_text(encoding="utf-8").splitlines()[0])
    assert first["scenario"] == "my_leak", first     # the project's copy, not the shipped 'leak'


def test_an_unknown_scenario_has_a_did_you_mean_over_the_project_and_shipped_ones(ex):
    (ex / "scenarios" / "mysurvey.yaml").write_text((ex / "scenarios" / "nominal.yaml").read_text(encoding="utf-8"),
                                                    encoding="utf-8")
    code, out, err = btrun("trees/auv_mission.xml", "--scenario", "mysurvy", "--ticks", "1")
    assert code == 2
    assert err.startswith("error: unknown scenario 'mysurvy'\n  hint: did you mean 'mysurvey'? (scenarios/ has "), err
    assert "mysurvey, nominal" in err


def test_scenario_folders_from_the_settings(ex):
    (ex / "sims").mkdir()
    (ex / "sims" / "deep.yaml").write_text((ex / "scenarios" / "nominal.yaml").read_text(encoding="utf-8"),
                                           encoding="utf-8")
    code, out, err = btrun("trees/auv_mission.xml", "--scenario", "deep", "--ticks", "1", "-q")
    assert code == 2 and "unknown scenario 'deep'" in err
    (ex / "btrun.toml").write_text('plugins = ["plugins/auv.py"]\nscenarios = ["sims"]\n', encoding="utf-8")
    code, out, err = btrun("trees/auv_mission.xml", "--scenario", "deep", "--ticks", "1", "-q")
    assert code == 1, err


def test_a_tree_outside_any_project_lists_the_shipped_scenarios(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / ".git").mkdir()
    (tmp_path / "t.xml").write_text(PROBE_TREE.replace("<Probe/>", "<AlwaysFailure/>"), encoding="utf-8")
    code, out, err = btrun("t.xml", "--scenario", "lek", "--ticks", "1")
    assert code == 2
    assert err.startswith("error: unknown scenario 'lek'\n  hint: did you mean 'leak'? (no scenarios/ folder next "
                          "to the tree or in the settings; shipped: "), err


def test_campaign_by_name(ex):
    plan = (ex / "campaigns" / "faults.yaml").read_text(encoding="utf-8")
    assert "base: nominal" in plan
    (ex / "campaigns" / "quick.yaml").write_text(
        "base: nominal\nfaults: {kinds: [none]}\nproperties: [no_plugin_error]\nlimits: {sim_time: 20}\n", encoding="utf-8")
    code, out, err = btrun("campaign", "trees/auv_mission.xml", "--plan", "quick", "-o", "res")
    assert "1 runs" in out, out + err
    assert err.count("note: plugin") == 1
    code, out, err = btrun("campaign", "trees/auv_mission.xml", "--plan", "quik", "-o", "res")
    assert code == 2
    assert "error: unknown campaign plan 'quik'\n  hint: did you mean 'quick'? (campaigns/ has " in err, err


def test_the_copied_plugins_docstring_says_what_the_tests_above_show(ex):
    doc = (ex / "plugins" / "auv.py").read_text(encoding="utf-8").split('"""')[1]
    flat = " ".join(doc.split())
    assert "`btrun trees/auv_mission.xml --sim --plugin plugins/auv.py`" in flat
    assert '`plugins = ["plugins/auv.py"]`' in flat and (ex / "btrun.toml").read_text().rstrip().endswith(
        'plugins = ["plugins/auv.py"]')
    assert "\"note: plugin plugins/auv.py replaces the installed plugin 'auv'\"" in flat and REPLACED.startswith(
        "note: plugin plugins/auv.py replaces the installed plugin 'auv'")


# ---- 5: a misspelt blackboard key is found before flying ----------------------------------------------
MISSPELT = ("trees/auv/safety.xml:18:33: error: port 'max_depth' of node 'DepthOkay' reads the blackboard entry "
            "'maxdepth', which no node, script or mission parameter writes")


def test_a_misspelt_key_fails_validate_and_is_refused_before_flying(ex):
    edit(ex / "trees" / "auv" / "safety.xml", "<DepthOkay/>", '<DepthOkay max_depth="{maxdepth}"/>')
    for args in (["validate", "trees/auv_mission.xml"], ["validate", "--runnable", "trees/auv_mission.xml"]):
        code, out, err = btrun(*args)
        assert code == 1
        assert out.startswith(MISSPELT + "\n"), out
        assert "  hint: did you mean 'max_depth' or 'safe_depth' or 'target_depth'? (a misspelt entry fails the " \
               "node on every tick)" in out
    code, out, err = btrun("trees/auv_mission.xml", "--sim", "-q")
    assert code == 2 and MISSPELT in err and "outcome" not in out


def test_keys_written_by_a_script_an_output_port_or_a_subtree_are_not_reported(ex):
    (ex / "k.xml").write_text("""\
<root BTCPP_format="4" main_tree_to_execute="M">
  <BehaviorTree ID="M">
    <Sequence>
      <Script code="depth_limit := 12"/>
      <SetBlackboard output_key="limit_b" value="3"/>
      <DepthOkay max_depth="{depth_limit}"/>
      <DepthOkay max_depth="{limit_b}"/>
      <SubTree ID="Inner" lim="{depth_limit}"/>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Inner">
    <DepthOkay max_depth="{lim}"/>
  </BehaviorTree>
</root>
""", encoding="utf-8")
    code, out, err = btrun("validate", "k.xml")
    assert code == 0, out
    edit(ex / "k.xml", 'max_depth="{limit_b}"', 'max_depth="{limit_c}"')
    code, out, err = btrun("validate", "k.xml")
    assert code == 1 and "reads the blackboard entry 'limit_c'" in out and "did you mean 'limit_b' or 'lim'?" in out, out


def test_a_key_with_no_near_neighbour_is_left_to_the_run(ex):
    """Documented limit: a key nothing in the file writes and nothing known is close to may be
    set by the program or backend; validate cannot know, so it says nothing (the run reports it)."""
    (ex / "k.xml").write_text(PROBE_TREE.replace("<Probe/>", '<DepthOkay max_depth="{qqq_zz}"/>'), encoding="utf-8")
    code, out, err = btrun("validate", "k.xml")
    assert code == 0, out


def test_mission_keys_are_what_the_simulator_seeds():
    from bt_interp.backends.sim import load_scenario, shipped_scenarios
    from bt_interp.bbkeys import MISSION_KEYS
    seeded = set()
    for name in shipped_scenarios():
        seeded |= set(load_scenario(name).mission_parameters())
    assert seeded <= MISSION_KEYS and MISSION_KEYS - seeded <= {"speed"} | {"target_altitude", "target_depth"}
