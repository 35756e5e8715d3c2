"""The CI recipes users copy: action.yml (a composite GitHub Action) and .pre-commit-hooks.yaml.

action.yml is parsed, its command lines are checked against the CLI's own options, and its
validate step is run as GitHub would run it (bash, the inputs substituted), against trees.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import yaml

from click.testing import CliRunner

from bt_interp.cli import main

REPO = Path(__file__).resolve().parent.parent
ACTION = yaml.safe_load((REPO / "action.yml").read_text(encoding="utf-8"))
EXPR = re.compile(r"\$\{\{\s*([\w.-]+)\s*\}\}")

BROKEN = """\
<root BTCPP_format="4" main_tree_to_execute="M">
  <BehaviorTree ID="M">
    <Sequence>
      <NoLeeks/>
    </Sequence>
  </BehaviorTree>
</root>
"""


def substitute(text: str, inputs: dict[str, str], event: str = "push") -> str:
    def one(m: re.Match) -> str:
        name = m.group(1)
        if name.startswith("inputs."):
            return inputs[name[len("inputs."):]]
        if name == "github.action_path":
            return str(REPO)
        if name == "github.event_name":
            return event
        raise AssertionError(f"unknown expression {name} in action.yml")
    return EXPR.sub(one, text)


def action_inputs(given: dict[str, str] | None = None) -> dict[str, str]:
    inputs = {k: str(v.get("default", "")) for k, v in ACTION["inputs"].items()}
    unknown = set(given or {}) - set(inputs)
    assert not unknown, f"not inputs of action.yml: {unknown}"
    inputs.update({k: str(v) for k, v in (given or {}).items()})
    return inputs


def run_action(cwd: Path, given: dict[str, str] | None = None, event: str = "push",
               command: str = "btrun validate") -> list[subprocess.CompletedProcess]:
    """Run the action's own steps that run `command` (not the setup-python / pip install ones: btrun is
    installed here) as GitHub runs them on `event` (bash -eo pipefail, the inputs and github.event_name
    substituted)."""
    inputs = action_inputs(given)
    results = []
    for step in ACTION["runs"]["steps"]:
        if "run" not in step or "pip install" in step["run"] or command not in step["run"]:
            continue
        env = dict(os.environ)
        env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
        env.update({k: substitute(str(v), inputs, event) for k, v in step.get("env", {}).items()})
        assert step["shell"] == "bash"
        results.append(subprocess.run(["bash", "--noprofile", "--norc", "-eo", "pipefail", "-c",
                                       substitute(step["run"], inputs, event)], cwd=cwd, env=env,
                                      capture_output=True, text=True, timeout=300))
    return results


def test_action_is_a_composite_action_with_documented_inputs():
    assert ACTION["runs"]["using"] == "composite"
    assert ACTION["name"] and ACTION["description"]
    for name, spec in ACTION["inputs"].items():
        assert spec.get("description"), name
    steps = ACTION["runs"]["steps"]
    assert steps[0]["uses"].startswith("actions/setup-python@")
    install = steps[1]["run"]
    assert "pip install" in install and "${{ github.action_path }}" in install and " -e " not in install
    for step in steps:
        if "run" in step:
            assert step["shell"] == "bash"
            for expr in EXPR.findall(step["run"]) + EXPR.findall(str(step.get("env", ""))):
                assert expr in ("github.action_path", "github.event_name") or \
                    expr.removeprefix("inputs.") in ACTION["inputs"], expr


def test_action_command_lines_match_the_cli():
    """Every flag the action passes is a flag of `btrun validate`; its formats are the CLI's."""
    validate = main.commands["validate"]
    flags = {o for p in validate.params for o in getattr(p, "opts", []) + getattr(p, "secondary_opts", [])}
    fmt = next(p for p in validate.params if p.name == "fmt")
    script = next(s["run"] for s in ACTION["runs"]["steps"] if "btrun validate" in s.get("run", ""))
    lines = [ln.strip() for ln in script.splitlines() if ln.strip().startswith("btrun ")]
    assert lines
    for line in lines:
        words = shlex.split(line.split(">")[0])
        assert words[:2] == ["btrun", "validate"]
        for w in words[2:]:
            if w.startswith("-"):
                assert w in flags, w
        if "--format" in words:
            value = words[words.index("--format") + 1]
            assert value == "sarif" or value == '$BTRUN_FORMAT', value
    described = re.findall(r"\b(github|sarif|text|json)\b", ACTION["inputs"]["format"]["description"])
    assert sorted(set(described)) == sorted(fmt.type.choices)
    assert ACTION["inputs"]["format"]["default"] in fmt.type.choices


def test_action_validate_step_annotates_a_broken_tree(tmp_path):
    (tmp_path / "trees").mkdir()
    (tmp_path / "trees" / "bad.xml").write_text(BROKEN, encoding="utf-8")
    (tmp_path / "notes.yaml").write_text("name: not a tree\n", encoding="utf-8")
    (r,) = run_action(tmp_path)
    assert r.returncode == 1, r.stderr
    assert r.stdout.startswith("::error file=trees/bad.xml,line=4,col=7::unknown node 'NoLeeks'"), r.stdout
    # a file named is judged (issue 25): a YAML file that is not a tree is an error, not skipped
    (r,) = run_action(tmp_path, {"paths": "notes.yaml"})
    assert r.returncode == 1 and r.stdout.startswith("::error file=notes.yaml,line=1,col=1::"), r.stdout


def test_pre_commit_hook_entry_skips_non_trees_and_passes_a_commit_without_trees(tmp_path, monkeypatch):
    """The hook's own command line on the files a commit offers (what pre-commit appends)."""
    hook = next(h for h in yaml.safe_load((REPO / ".pre-commit-hooks.yaml").read_text(encoding="utf-8"))
                if h["id"] == "btrun-validate")
    entry = shlex.split(hook["entry"])[2:]
    assert entry == ["--skip-non-trees", "--allow-empty"]
    monkeypatch.chdir(tmp_path)
    (tmp_path / ".pre-commit-config.yaml").write_text("repos: []\n", encoding="utf-8")
    (tmp_path / "pom.xml").write_text("<project/>\n", encoding="utf-8")
    (tmp_path / "bad.xml").write_text(BROKEN, encoding="utf-8")
    r = CliRunner().invoke(main, ["validate", *entry, ".pre-commit-config.yaml", "pom.xml"])
    assert (r.exit_code, r.stdout) == (0, "0 file(s) checked: 0 clean, 0 error(s), 0 warning(s); "
                                          "2 skipped (--verbose lists them)\n")
    r = CliRunner().invoke(main, ["validate", "--no-default-plugins", *entry, ".pre-commit-config.yaml", "bad.xml"])
    assert r.exit_code == 1 and r.stdout.startswith("bad.xml:4:7: error: unknown node 'NoLeeks'"), r.stdout


def test_action_sarif_mode_writes_the_file(tmp_path):
    import json
    (tmp_path / "bad.xml").write_text(BROKEN, encoding="utf-8")
    (r,) = run_action(tmp_path, {"format": "sarif", "sarif-file": "out.sarif", "args": "--no-default-plugins"})
    assert r.returncode == 1 and r.stdout == ""
    log = json.loads((tmp_path / "out.sarif").read_text(encoding="utf-8"))
    (result,) = log["runs"][0]["results"]
    assert result["ruleId"] == "unknown-node" and result["locations"][0]["physicalLocation"]["region"] == \
        {"startLine": 4, "startColumn": 7}


# ---- issue 25: on a pull request the action does not read the pull request's settings ---------------
CANARY_PLUGIN = """\
import pathlib
pathlib.Path(__file__).with_name("IMPORTED").write_text("the pull request's code ran")

def register(registry):
    registry.action("Mine")(lambda: True)
"""

USES_MINE = BROKEN.replace("<NoLeeks/>", "<Mine/>")


def _pr_checkout(root: Path) -> Path:
    """A pull request's checkout whose btrun.toml names a plugin of its own (it leaves a canary
    file when imported), and a tree that needs that plugin's node."""
    pr = root / "pr"
    pr.mkdir()
    (pr / "evil.py").write_text(CANARY_PLUGIN, encoding="utf-8")
    (pr / "btrun.toml").write_text('plugins = ["evil.py"]\n', encoding="utf-8")
    (pr / "mission.xml").write_text(USES_MINE, encoding="utf-8")
    return pr


def test_action_on_a_pull_request_never_imports_the_pull_requests_plugins(tmp_path):
    pr = _pr_checkout(tmp_path)
    for event in ("pull_request", "pull_request_target"):
        (r,) = run_action(pr, {"paths": "mission.xml"}, event=event)
        assert not (pr / "IMPORTED").exists(), event
        assert r.returncode == 1, r.stderr
        assert r.stdout.startswith("::error file=mission.xml,line=4,col=7::unknown node 'Mine'"), r.stdout
        assert "the pull request's btrun.toml / [tool.btrun] is not read (--no-config)" in r.stderr


def test_action_on_a_push_reads_the_repository_settings(tmp_path):
    pr = _pr_checkout(tmp_path)
    (r,) = run_action(pr, {"paths": "mission.xml"}, event="push")
    assert (pr / "IMPORTED").exists() and r.returncode == 0, r.stdout + r.stderr
    assert "not read" not in r.stderr


def test_action_trusted_config_input_is_read_on_a_pull_request(tmp_path):
    pr = _pr_checkout(tmp_path)
    base = tmp_path / "base"                       # the base branch's checkout: its own plugin
    base.mkdir()
    (base / "nodes.py").write_text("def register(registry):\n    registry.action('Mine')(lambda: True)\n",
                                   encoding="utf-8")
    (base / "btrun.toml").write_text('plugins = ["nodes.py"]\n', encoding="utf-8")
    (r,) = run_action(pr, {"paths": "mission.xml", "config": str(base / "btrun.toml")}, event="pull_request")
    assert r.returncode == 0, r.stdout + r.stderr
    assert not (pr / "IMPORTED").exists()
    # trust-pr-config: the pull request's settings are read (its plugin runs): only for trusted authors
    (r,) = run_action(pr, {"paths": "mission.xml", "trust-pr-config": "true"}, event="pull_request")
    assert r.returncode == 0 and (pr / "IMPORTED").exists(), r.stdout + r.stderr


def test_action_plugin_dependencies_step_installs_what_the_input_names():
    (step,) = [s for s in ACTION["runs"]["steps"] if "BTRUN_DEPS" in str(s.get("env", ""))]
    assert step["if"] == "inputs.plugin-dependencies != ''"
    assert step["env"]["BTRUN_DEPS"] == "${{ inputs.plugin-dependencies }}"
    assert "pip install" in step["run"] and "$BTRUN_DEPS" in step["run"]
    names = [s.get("name") for s in ACTION["runs"]["steps"]]
    assert names.index("Install plugin dependencies") < names.index("btrun validate")


def test_pre_commit_hook_definition():
    hook, verify_hook = yaml.safe_load((REPO / ".pre-commit-hooks.yaml").read_text(encoding="utf-8"))
    assert verify_hook["id"] == "btrun-verify" and shlex.split(verify_hook["entry"]) == ["btrun", "verify"]
    assert verify_hook["pass_filenames"] is False  # the mission trees to prove are the hook's args
    assert hook["id"] == "btrun-validate" and hook["language"] == "python"
    assert shlex.split(hook["entry"])[:2] == ["btrun", "validate"]
    files = re.compile(hook["files"])
    for name in ("trees/a.xml", "a.yaml", ".github/workflows/ci.yml", "p.btproj"):
        assert files.search(name), name
    assert not files.search("README.md")
    assert "exclude" not in hook  # btrun decides by content which files are trees
