"""Settings from [tool.btrun] / btrun.toml (bt_interp.run.config): found, located errors, flags override."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import pytest
from click.testing import CliRunner

from bt_interp.cli import main
from bt_interp.run.config import load_settings

PLUGIN = textwrap.dedent("""
    def register(registry):
        @registry.condition("BatteryOk")
        def battery_ok(min_level: float = 0.2) -> bool:
            return True
""")
TREE = textwrap.dedent("""\
    <root BTCPP_format="4" main_tree_to_execute="M">
      <BehaviorTree ID="M">
        <BatteryOk/>
      </BehaviorTree>
    </root>
""")
PALETTE = '<root BTCPP_format="4"><TreeNodesModel><Condition ID="BatteryOk"/></TreeNodesModel></root>\n'


def project(tmp_path: Path, table: str, *, name: str = "pyproject.toml") -> Path:
    (tmp_path / ".git").mkdir()
    (tmp_path / name).write_text(table, encoding="utf-8")
    (tmp_path / "nodes").mkdir()
    (tmp_path / "nodes" / "my_nodes.py").write_text(PLUGIN, encoding="utf-8")
    (tmp_path / "trees").mkdir()
    (tmp_path / "trees" / "m.xml").write_text(TREE, encoding="utf-8")
    (tmp_path / "generated").mkdir()
    (tmp_path / "generated" / "bad.xml").write_text(TREE.replace("BatteryOk", "Nope"), encoding="utf-8")
    return tmp_path


def test_pyproject_table_is_found_from_a_subfolder_and_paths_are_relative_to_it(tmp_path, monkeypatch):
    root = project(tmp_path, '[project]\nname = "x"\n\n[tool.btrun]\nplugins = ["nodes/my_nodes.py"]\n'
                             'exclude = ["generated"]\nwarnings-as-errors = true\ninclude_roots = ["trees"]\n')
    monkeypatch.chdir(root / "trees")
    s = load_settings()
    assert s.file == str(root / "pyproject.toml")
    assert s.plugins == [str(root / "nodes" / "my_nodes.py")] and s.include_roots == [str(root / "trees")]
    assert s.exclude == ["generated"] and s.warnings_as_errors is True and s.default_plugins is True
    assert s.origin["plugins"] == str(root / "pyproject.toml") and "models" not in s.origin
    r = CliRunner().invoke(main, ["validate", "m.xml"])  # applied: an include root (bt_interp.core.confine)
    assert r.exit_code == 0
    assert "include_roots" not in r.stderr


def test_validate_uses_the_settings_and_flags_override(tmp_path, monkeypatch):
    root = project(tmp_path, '[tool.btrun]\nplugins = ["nodes/my_nodes.py"]\nexclude = ["generated"]\n')
    monkeypatch.chdir(root)
    r = CliRunner().invoke(main, ["validate", "."])
    assert (r.exit_code, r.stdout) == (0, "1 file(s) checked: 1 clean, 0 error(s), 0 warning(s); "
                                          "not walked: .git/ (hidden folder), generated/ (excluded)\n")
    r = CliRunner().invoke(main, ["validate", "--exclude", "nothing", "."])  # a flag replaces the list
    assert r.exit_code == 1 and "generated/bad.xml:3:5: error: unknown node 'Nope'" in r.stdout
    r = CliRunner().invoke(main, ["validate", "--no-config", "trees"])
    assert r.exit_code == 1 and "trees/m.xml:3:5: error: unknown node 'BatteryOk'" in r.stdout


def test_btrun_toml_wins_and_models_key(tmp_path, monkeypatch):
    root = project(tmp_path, 'models = ["palette.xml"]\nexclude = ["generated"]\n', name="btrun.toml")
    (root / "pyproject.toml").write_text('[tool.btrun]\nplugins = ["nowhere.py"]\n', encoding="utf-8")
    (root / "palette.xml").write_text(PALETTE, encoding="utf-8")
    monkeypatch.chdir(root)
    r = CliRunner().invoke(main, ["validate", "trees"])
    assert (r.exit_code, r.stdout) == (0, "1 file(s) checked: 1 clean, 0 error(s), 0 warning(s)\n")


def test_safety_lints_are_configured_in_the_settings(tmp_path, monkeypatch):
    # `safety` and `lint_disable` do what --safety and --lint-disable do (issue 15's config entry)
    repo = Path(__file__).resolve().parent.parent
    root = tmp_path / "proj"
    (root / "trees").mkdir(parents=True)
    (root / "trees" / "fragile.xml").write_text((repo / "trees" / "fragile_mission.xml").read_text(), encoding="utf-8")
    for name in ("auv",):
        import shutil
        shutil.copytree(repo / "trees" / name, root / "trees" / name)
    (root / "btrun.toml").write_text('safety = true\n', encoding="utf-8")
    monkeypatch.chdir(root)
    r = CliRunner().invoke(main, ["validate", "trees/fragile.xml"])
    assert r.exit_code == 1 and "S101" in r.stdout and "S104" in r.stdout, r.stdout
    (root / "btrun.toml").write_text('safety = true\nlint_disable = ["S101", "S104"]\n', encoding="utf-8")
    r = CliRunner().invoke(main, ["validate", "trees/fragile.xml"])
    assert "S101" not in r.stdout and "S104" not in r.stdout, r.stdout
    r = CliRunner().invoke(main, ["validate", "trees/fragile.xml", "--lint-disable", "S101"])
    assert "S101" not in r.stdout and "S104" in r.stdout, r.stdout   # the flag replaces the list


def test_show_config_says_where_each_value_came_from(tmp_path, monkeypatch):
    root = project(tmp_path, '[tool.btrun]\nexclude = ["generated"]\nwarnings_as_errors = true\n')
    monkeypatch.chdir(root)
    r = CliRunner().invoke(main, ["validate", "--show-config", "--no-warnings-as-errors"])
    assert r.exit_code == 0
    assert r.stdout.splitlines() == [
        f"# settings from {root / 'pyproject.toml'}",
        'plugins = []                                    # default',
        'models = []                                     # default',
        'include_roots = []                              # default',
        f'exclude = ["generated"]                         # {root / "pyproject.toml"}',
        'warnings_as_errors = false                      # command line',
        'default_plugins = true                          # default',
        'safety = false                                  # default',
        'lint_disable = []                               # default',
        'scenarios = []                                  # default',
        'campaigns = []                                  # default']
    r = CliRunner().invoke(main, ["validate", "--show-config", "--format", "json", "--no-default-plugins"])
    data = json.loads(r.stdout)
    assert data["default_plugins"] is False and data["origin"]["default_plugins"] == "command line"


@pytest.mark.parametrize("table,message", [
    ('[tool.btrun]\nplugin = ["x.py"]\n', "pyproject.toml:2:1: error: unknown key 'plugin' in [tool.btrun]"),
    ('[tool.btrun]\n\nexclude = 3\n', "pyproject.toml:3:1: error: 'exclude' must be a list of strings"),
    ('[tool.btrun]\nwarnings_as_errors = "yes"\n', "pyproject.toml:2:1: error: 'warnings_as_errors' must be true or false"),
    ('[tool.btrun]\nexclude = [\n', "pyproject.toml:2:12: error: pyproject.toml is not valid TOML"),
])
def test_bad_settings_are_located_errors_exit_2(tmp_path, monkeypatch, table, message):
    root = project(tmp_path, table)
    monkeypatch.chdir(root)
    r = CliRunner().invoke(main, ["validate", "trees"])
    assert r.exit_code == 2
    assert r.stderr.startswith(str(root / message.split(":")[0]) + message[len("pyproject.toml"):]), r.stderr
    if "unknown key" in message:
        assert "hint: did you mean 'plugins'?" in r.stderr


def test_search_stops_at_the_repository_root(tmp_path, monkeypatch):
    (tmp_path / "pyproject.toml").write_text('[tool.btrun]\nexclude = ["x"]\n', encoding="utf-8")
    inner = tmp_path / "repo"
    (inner / ".git").mkdir(parents=True)
    monkeypatch.chdir(inner)
    assert load_settings().file is None


def test_a_settings_file_is_read_as_bounded_outside_input(tmp_path, monkeypatch):
    # the settings come with the checked repository: a huge or binary one is a located error
    root = project(tmp_path, "[tool.btrun]\n# " + "x" * (1 << 20) + "\n", name="btrun.toml")
    monkeypatch.chdir(root)
    r = CliRunner().invoke(main, ["validate", "trees"])
    assert r.exit_code == 2 and str(root / "btrun.toml") in r.stderr and "Traceback" not in r.output, r.output
    (root / "btrun.toml").write_bytes(b"plugins = []\n\x00\x01")
    r = CliRunner().invoke(main, ["validate", "trees"])
    assert r.exit_code == 2 and "settings file contains a NUL byte" in r.stderr, r.stderr
