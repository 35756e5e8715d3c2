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
    assert ("trees/auv/safety.xml:20:11: error: node 'AUVMission/Safety/Safety/SafeOrAbort/SafetyChecks/NoLeaks' "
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
    assert f"{ex / 'plugins' / 'mine.py'}:2:1: error: node ID 'NoLeaks' is already registered by " \
           "bt_interp.plugins.auv" in err, err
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
    listing = err.split("(scenarios/ has ", 1)[1].split(";", 1)[0].split(", ")
    assert "mysurvey" in listing and "nominal" in listing, listing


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
MISSPELT = ("trees/auv/safety.xml:21:33: error: port 'max_depth' of node 'DepthOkay' reads the blackboard entry "
            "'maxdepth', which no node, script or mission parameter writes")


def test_a_misspelt_key_fails_validate_and_is_refused_before_flying(ex):
    edit(ex / "trees" / "auv" / "safety.xml", "<DepthOkay/>", '<DepthOkay max_depth="{maxdepth}"/>')
    for args in (["validate", "trees/auv_mission.xml"], ["validate", "--runnable", "trees/auv_mission.xml"]):
        code, out, err = btrun(*args)
        assert code == 1
        assert out.startswith(MISSPELT + "\n"), out
        assert "  hint: did you mean 'max_depth' or 'depth' or 'safe_depth'? (a misspelt entry fails the " \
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
    from bt_interp.loading.bbkeys import MISSION_KEYS
    seeded = set()
    for name in shipped_scenarios():
        seeded |= set(load_scenario(name).mission_parameters())
    assert seeded <= MISSION_KEYS and MISSION_KEYS - seeded <= {"speed"} | {"target_altitude", "target_depth"}


# ---- 9: small ones ----------------------------------------------------------------------------------
def test_replay_of_a_btlog_says_what_it_holds_not_ticks_none(ex):
    code, out, err = btrun("trees/auv_mission.xml", "--sim", "-q", "--ticks", "50", "--log", "r.btlog")
    assert code == 1 and (ex / "r.btlog").is_file(), err
    code, out, err = btrun("replay", "r.btlog")
    assert code == 0, err
    assert "None" not in out
    last = out.rstrip().splitlines()[-1]
    assert re.fullmatch(r"status changes: [\d,]+ over \d+\.\d{3}s  \(the log records no ticks\)", last), last


def test_an_empty_plugin_is_named_as_given(ex):
    (ex / "empty.py").write_text("# nothing yet\n", encoding="utf-8")
    code, out, err = btrun("trees/auv_mission.xml", "--sim", "--plugin", "empty.py")
    assert code == 2
    assert err.endswith("error: plugin 'empty.py' registers nothing (no register(registry) function, no marked "
                        "function)\n  hint: define register(registry), or mark functions with "
                        "@bt_interp.action('ID') / @bt_interp.condition('ID')\n"), err
    assert "bt_interp_plugin_" not in err


@pytest.mark.parametrize("given,hint", [
    ("plugins/avu.py", "hint: did you mean 'auv.py'? (in 'plugins')"),
    ("plugins/zzz.py", "hint: 'plugins' has no such .py file (it has: auv.py)"),
    ("nowhere/auv.py", "hint: there is no folder 'nowhere'; give the path of a .py file or a module name"),
])
def test_plugin_file_not_found_has_a_did_you_mean(ex, given, hint):
    for cmd in (["trees/auv_mission.xml", "--sim"], ["validate", "trees/auv_mission.xml"], ["nodes"]):
        code, out, err = btrun(*cmd, "--plugin", given)
        assert code == 2, (cmd, err)
        assert err.endswith(f"error: plugin file not found: {given}\n  {hint}\n"), (cmd, err)


UNCLOSED = [
    ("q.xml", '<root BTCPP_format="4">\n  <BehaviorTree ID="M">\n    <Sequence name="a>\n      <AlwaysSuccess/>\n'
              '    </Sequence>\n  </BehaviorTree>\n</root>\n',
     'q.xml:3:20: error: malformed XML: the value of attribute \'name\' has no closing quote\n'
     '        <Sequence name="a>\n                       ^\n  hint: close it where the value ends: name="..."\n'),
    ("q2.xml", "<root BTCPP_format='4'>\n  <BehaviorTree ID='M'>\n    <AlwaysSuccess name='a/>\n"
              "  </BehaviorTree>\n</root>\n",
     "q2.xml:3:25: error: malformed XML: the value of attribute 'name' has no closing quote\n"
     "        <AlwaysSuccess name='a/>\n                            ^\n"),
    ("q.yaml", 'btcpp_format: 4\nmain_tree: M\ntrees:\n  M:\n    Sequence:\n      name: "abc\n      children:\n'
               '        - AlwaysSuccess\n',
     'q.yaml:6:13: error: malformed YAML: this quoted value has no closing quote\n          name: "abc\n'
     '                ^\n  hint: close it with " where the value ends\n'),
    ("q2.yaml", "btcpp_format: 4\nmain_tree: M\ntrees:\n  M:\n    Script: {code: 'x := 1}\n",
     "q2.yaml:5:20: error: malformed YAML: this quoted value has no closing quote\n"),
]


@pytest.mark.parametrize("name,text,expected", UNCLOSED)
def test_an_unclosed_quote_is_reported_where_it_opens(ex, name, text, expected):
    (ex / name).write_text(text, encoding="utf-8")
    code, out, err = btrun("validate", name)
    assert code == 1 and out.startswith(expected), out


def test_an_unclosed_quote_in_a_scenario_is_reported_where_it_opens(ex):
    (ex / "scenarios" / "bad.yaml").write_text('name: "x\nmission: {}\n', encoding="utf-8")
    code, out, err = btrun("trees/auv_mission.xml", "--scenario", "bad", "-q")
    assert code == 2
    assert err.endswith('scenarios/bad.yaml:1:7: error: invalid YAML: this quoted value has no closing quote\n'
                        '    name: "x\n          ^\n  hint: close the quote where the value ends\n'), err


COUNTDOWN = '''\
from bt_interp import Status
from bt_interp.nodes import LeafNode
from bt_interp.nodes.ports import PortInfo


class CountDown(LeafNode):
    ID = "CountDown"
    KIND = "Action"
    PORTS = {"n": PortInfo("n", "input", int, default=2)}
    STATE = (("left", None),)

    def _tick(self):
        if self.status is not Status.RUNNING:
            self.left = self.input("n")
        self.left -= 1
        return Status.RUNNING if self.left > 0 else Status.SUCCESS


def register(registry):
    registry.register_class(CountDown)
'''


def test_a_class_node_with_portinfo_as_the_readme_shows(ex):
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    assert "bt_interp.nodes.ports.PortInfo(name, direction," in " ".join(readme.split()) or \
        "`bt_interp.nodes.ports.PortInfo(name, direction," in readme
    assert "from bt_interp.nodes.ports import PortInfo" in readme
    (ex / "count.py").write_text(COUNTDOWN, encoding="utf-8")
    (ex / "c.xml").write_text('<root BTCPP_format="4"><BehaviorTree ID="M"><CountDown n="3"/></BehaviorTree></root>',
                              encoding="utf-8")
    code, out, err = btrun("c.xml", "--plugin", "count.py", "--no-default-plugins", "--json", "--rate", "1000")
    import json
    assert code == 0 and json.loads(out)["ticks"] == 3, out + err
    (ex / "c.xml").write_text('<root BTCPP_format="4"><BehaviorTree ID="M"><CountDown n="x"/></BehaviorTree></root>',
                              encoding="utf-8")
    code, out, err = btrun("validate", "c.xml", "--plugin", "count.py")
    assert code == 1 and "port 'n' of node 'CountDown': 'x' is not an integer" in out, out


# ---- 10: one vocabulary in --help -------------------------------------------------------------------
def _options(command: str) -> dict[str, str]:
    cmd = main.commands[command]
    return {o: p.help or "" for p in cmd.params for o in getattr(p, "opts", [])}


def test_every_command_that_loads_plugins_takes_no_default_plugins():
    for name, cmd in main.commands.items():
        opts = _options(name)
        if "--plugin" in opts:
            assert "--no-default-plugins" in opts, name
            assert opts["--no-default-plugins"] == "Do not load installed plugins (entry points).", name


def test_verbose_and_quiet_mean_say_more_and_say_less_everywhere():
    seen = set()
    for name in main.commands:
        opts = _options(name)
        for flag, word in (("-v", "Say more: "), ("-q", "Say less: ")):
            if flag in opts:
                seen.add((name, flag))
                assert opts[flag].startswith(word), (name, flag, opts[flag])
        if "--verbose" in opts:
            assert "-v" in opts, name
    assert {("run", "-v"), ("run", "-q"), ("validate", "-v"), ("replay", "-v"), ("replay", "-q")} <= seen


def test_draw_prints_to_stdout_as_show_does(ex):
    code, out, err = btrun("draw", "trees/general_mission.xml")
    assert code == 0 and out.startswith("flowchart TD\n  n1[\"→ GeneralMission"), out[:200]
    code, out, err = btrun("draw", "trees/general_mission.xml", "--format", "dot")
    assert code == 0 and out.startswith('digraph "GeneralMission" {'), out[:100]
    code, out, err = btrun("draw", "trees/general_mission.xml", "--format", "svg")
    assert code == 0 and out.startswith("<svg"), out[:100]
    code, out, err = btrun("draw", "trees/general_mission.xml", "-o", "g.md")
    assert code == 0 and out == "wrote g.md\n" and (ex / "g.md").read_text(encoding="utf-8").startswith("```mermaid")
    code, out, err = btrun("draw", "trees/auv_mission.xml", "--no-default-plugins")
    assert code == 0, err


def test_export_takes_no_default_plugins(ex):
    code, out, err = btrun("trees/general_mission.xml", "--sim", "-q", "--ticks", "5", "--trace", "t.jsonl")
    code, out, err = btrun("export", "t.jsonl", "-o", "t.btlog", "--no-default-plugins", "--plugin", "plugins/auv.py")
    assert code == 0 and out.startswith("wrote t.btlog: "), out + err


# ---- 13: documented claims ----------------------------------------------------------------------------
def test_faults_yaml_header_says_what_the_fragile_tree_fails(ex):
    import csv
    header = " ".join(line.lstrip("# ") for line in
                      (ex / "campaigns" / "faults.yaml").read_text(encoding="utf-8").splitlines() if line.startswith("#"))
    claim = re.search(r"fails (\w+) and (\w+) for faults injected during the long survey legs, and (\w+) when a "
                      r"stuck propeller .*; (\w+) is n/a in its runs", header)
    assert claim, header
    during_legs, stuck, na = claim.group(1, 2), claim.group(3), claim.group(4)
    plan = (ex / "campaigns" / "faults.yaml").read_text(encoding="utf-8")
    plan = re.sub(r"(?m)^  kinds: .*$", "  kinds: [leak, prop_stuck]", plan)
    plan = re.sub(r"(?m)^  inject: .*$", "  inject: [mid_leg]", plan).replace("sim_time: 5400", "sim_time: 2500")
    (ex / "campaigns" / "short.yaml").write_text(plan, encoding="utf-8")
    code, out, err = btrun("campaign", "trees/fragile_mission.xml", "--plan", "short", "-j", "2", "-o", "res")
    assert code == 1 and "2 runs, 0 passed every property, 2 failed" in out, out + err
    rows = {r["fault"]: r for r in csv.DictReader(open(ex / "res" / "runs.csv", newline="", encoding="utf-8"))}
    for prop in during_legs:
        assert rows["leak"][f"prop.{prop}"] == "fail", prop
    assert rows["prop_stuck"][f"prop.{stuck}"] == "fail"
    assert {r[f"prop.{na}"] for r in rows.values()} == {"n/a"}


def test_validate_help_lists_every_settings_key():
    from bt_interp.run.config import KEYS
    r = CliRunner().invoke(main, ["validate", "--help"])
    text = " ".join(r.output.split())
    listed = re.search(r"Settings come from btrun.toml or \[tool.btrun\] in pyproject.toml \(([^)]*)\)", text)
    assert listed, text
    assert sorted(k.strip() for k in listed.group(1).split(",")) == sorted(
        k for k in KEYS if k not in ("scenarios", "campaigns"))


def test_readme_says_which_errors_are_located(ex):
    """README: file errors and a plugin's are `file:line:col: error:`; command-line mistakes are usage errors."""
    readme = " ".join((REPO / "README.md").read_text(encoding="utf-8").split())
    assert "A plugin's errors are located too, at the plugin's own line" in readme
    (ex / "bad.py").write_text("import nope_zz_module\n", encoding="utf-8")
    code, out, err = btrun("trees/auv_mission.xml", "--plugin", "bad.py")
    assert code == 2 and err.startswith(f"{ex / 'bad.py'}:1:1: error: plugin 'bad.py' failed while importing: "
                                        "ModuleNotFoundError: No module named 'nope_zz_module'"), err
    code, out, err = btrun("trees/auv_mission.xml", "--bogus")
    assert code == 2 and "Usage: " in err and "Error: No such option '--bogus'" in err


# ---- 4: convert writes what loads where it is written, comments kept ---------------------------------
def test_convert_into_another_folder_refuses_what_would_not_load(ex, tmp_path):
    out = tmp_path / "elsewhere"
    out.mkdir()
    code, stdout, err = btrun("convert", "trees/auv_mission.xml", "-o", str(out / "m.yaml"))
    assert code == 2 and not (out / "m.yaml").exists()
    assert err.startswith("trees/auv_mission.xml:8:3: error: the include 'auv/safety.xml' would become "
                          "'../ex/trees/auv/safety.xml' in "), err
    assert "hint: pass --with-includes to write the included files beside it" in err


def test_convert_with_includes_writes_them_beside_it_and_it_loads(ex, tmp_path):
    out = tmp_path / "elsewhere"
    out.mkdir()
    code, stdout, err = btrun("convert", "trees/auv_mission.xml", "-o", str(out / "m.yaml"), "--with-includes")
    assert code == 0, err
    assert stdout == (f"wrote {out / 'm.yaml'} with its 5 included file(s) beside it (auv/safety.xml, "
                      "auv/preparation.xml, auv/synchronisation.xml, auv/execution.xml, auv/finalisation.xml)\n")
    assert (out / "auv" / "safety.xml").read_bytes() == (ex / "trees" / "auv" / "safety.xml").read_bytes()
    code, stdout, err = btrun("validate", "--runnable", str(out / "m.yaml"))
    assert code == 0 and "1 clean" in stdout, stdout
    code, stdout, err = btrun(str(out / "m.yaml"), "--sim", "--ticks", "3", "-q")
    assert code == 1 and "outcome: tick limit" in stdout, err


def test_convert_in_the_project_rebases_and_says_so(ex):
    code, stdout, err = btrun("convert", "trees/auv_mission.xml", "-o", "auv_mission.yaml")
    assert code == 0, err
    assert stdout.splitlines() == ["wrote auv_mission.yaml", "includes rebased: " + ", ".join(
        f"auv/{n}.xml -> trees/auv/{n}.xml" for n in ("safety", "preparation", "synchronisation", "execution",
                                                      "finalisation"))]
    code, stdout, err = btrun("validate", "--runnable", "auv_mission.yaml")
    assert code == 0, stdout


def test_comments_survive_the_round_trip(ex):
    header = (ex / "trees" / "auv_mission.xml").read_text(encoding="utf-8").split("<!--", 1)[1].split("-->", 1)[0]
    assert "The paper's AUV mission BT" in header
    assert btrun("convert", "trees/auv_mission.xml", "-o", "trees/m.yaml")[0] == 0
    yaml_text = (ex / "trees" / "m.yaml").read_text(encoding="utf-8")
    assert "# The paper's AUV mission BT (Sprague et al. 2018" in yaml_text
    assert btrun("convert", "trees/m.yaml", "-o", "trees/m.xml")[0] == 0
    back = (ex / "trees" / "m.xml").read_text(encoding="utf-8")
    assert back.split("<!--", 1)[1].split("-->", 1)[0] == header
    # comments on trees and nodes too, in order, XML -> YAML -> XML
    (ex / "c.xml").write_text("""<?xml version="1.0" encoding="UTF-8"?>
<!-- header: what this mission does -->
<root BTCPP_format="4" main_tree_to_execute="M">
  <!-- the main tree -->
  <BehaviorTree ID="M">
    <Sequence>
      <!-- first, the check -->
      <AlwaysSuccess/>
      <!-- then the action -->
      <AlwaysSuccess name="act"/>
    </Sequence>
  </BehaviorTree>
</root>
""", encoding="utf-8")
    assert btrun("convert", "c.xml", "-o", "c.yaml")[0] == 0
    assert btrun("convert", "c.yaml", "-o", "c2.xml")[0] == 0
    found = [c.strip() for c in re.findall(r"<!--(.*?)-->", (ex / "c2.xml").read_text(encoding="utf-8"), re.S)]
    assert found == ["header: what this mission does", "the main tree", "first, the check", "then the action"]
