"""README truth: every command and code block in README.md and docs/*.md runs as written.

Blocks are taken from the Markdown files themselves, so an edit to the docs is tested as it
lands.  Where a block runs:

- `sh`: each command, in order, with bash, in a copy of the checkout (the commands name
  `trees/...`); the files a user would bring (`old.xml`, `nav2_tree_nodes.xml`,
  `behavior_trees/`) are made first.  Exit code 0 unless the docs say otherwise (the leak
  example: 1).  `SKIPPED` names the few that do not run here, each with the test that covers it.
- `python`: the block as a script, in the same copy.
- `yaml`: parsed; a tree is validated, a campaign plan and a scenario loaded, a pre-commit config
  checked against `.pre-commit-hooks.yaml`, and a CI job's steps run (the composite action's own
  steps for `uses: <owner>/bt_interp@...`) in a user's project made with `btrun examples`.
- `toml`: the settings block, as that project's `pyproject.toml` (`btrun validate` reads it).
- unlabelled and `text` blocks are output samples; the one of `btrun show` is compared with
  the real output.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml

from test_ci_recipes import run_action

from bt_interp._version import __version__
from test_install import REPO, copy_source

DOCS = ["README.md", *sorted(p.relative_to(REPO).as_posix() for p in (REPO / "docs").glob("*.md"))]
FENCE = re.compile(r"^```([\w-]*)[ \t]*\n(.*?)^```[ \t]*$", re.MULTILINE | re.DOTALL)

#: command -> why it is not run here (and what runs it)
SKIPPED = {
    "python3 -m venv .venv && . .venv/bin/activate && pip install -e '.[test]' && btrun trees/auv_mission.xml --sim":
        ".ci/run runs it (test_readme_opens_with_what_ci_runs)",
    ". .venv/bin/activate && pytest -n 3": ".ci/run runs it (test_readme_opens_with_what_ci_runs)",
    "btrun trees/auv_mission.xml --sim --groot": "serves the mission at real time on the fixed port 1667; "
        "tests/test_groot.py flies it with --groot on a free port and a client (the DropWeight breakpoint)",
    "btrun trees/auv_mission.xml --sim --scenario leak --live --realtime 20":
        "half a minute at 20x real time; tests/test_live.py flies --live on the leak under a pseudo-terminal",
}
SKIPPED_PREFIXES = {
    "python benchmarks/": "benchmarks take minutes; tests/test_benchmarks_smoke.py runs them small",
    "btrun campaign ": "a 56-run campaign takes minutes; tests/test_campaign.py flies plans end to end",
    "btrun serve-sim ": "serves until stopped; tests/test_mavlink_e2e.py runs it beside --backend mavlink on a free port",
    "btrun trees/auv_mission.xml --backend mavlink ": "needs a vehicle listening: tests/test_mavlink_e2e.py flies "
                                                      "it against serve-sim",
}
#: commands whose documented exit code is not 0
EXIT = {"btrun trees/auv_mission.xml --sim --scenario leak": 4,          # a safe abort
        "btrun trees/auv_mission.xml --sim --scenario leak --log leak.btlog": 4,
        "btrun trees/auv_mission.xml --sim --scenario nav_drift": 5,    # finalised, waypoints missed
        "btrun verify trees/fragile_mission.xml --trace cex.jsonl": 1}

V3_TREE = """\
<root main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <SequenceStar>
      <SetBlackboard output_key="x" value="1"/>
      <AlwaysSuccess/>
    </SequenceStar>
  </BehaviorTree>
</root>
"""
NAV2_PALETTE = """\
<root BTCPP_format="4">
  <TreeNodesModel>
    <Action ID="ComputePathToPose"><input_port name="goal"/><output_port name="path"/></Action>
    <Action ID="FollowPath"><input_port name="path"/></Action>
  </TreeNodesModel>
</root>
"""
NAV2_TREE = """\
<root BTCPP_format="4" main_tree_to_execute="Nav">
  <BehaviorTree ID="Nav">
    <Sequence>
      <ComputePathToPose goal="{goal}" path="{path}"/>
      <FollowPath path="{path}"/>
    </Sequence>
  </BehaviorTree>
</root>
"""
VENDOR_PALETTE = '<root BTCPP_format="4"><TreeNodesModel><Action ID="VendorDock"/></TreeNodesModel></root>\n'


def blocks(doc: str) -> list[tuple[str, int, str, str]]:
    """(file, line, language, text) of each fenced block."""
    text = (REPO / doc).read_text(encoding="utf-8")
    return [(doc, text.count("\n", 0, m.start()) + 1, m.group(1), m.group(2)) for m in FENCE.finditer(text)]


ALL = [b for d in DOCS for b in blocks(d)]


def ids(kind: str) -> list[tuple[str, int, str, str]]:
    return [b for b in ALL if b[2] == kind]


def names(kind: str) -> list[str]:
    return [f"{d}:{n}" for d, n, _, _ in ids(kind)]


def commands(text: str) -> list[str]:
    out = []
    for line in text.splitlines():
        line = re.sub(r"\s{2,}#.*$", "", line).strip()
        if line and not line.startswith("#"):
            out.append(line)
    return out


def shell_env() -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    env.pop("BTRUN_DEBUG", None)
    return env


def sh(cmd: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", "-c", cmd], cwd=cwd, env=shell_env(), capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="session")
def checkout(tmp_path_factory) -> Path:
    d = copy_source(tmp_path_factory.mktemp("checkout"))
    (d / "old.xml").write_text(V3_TREE, encoding="utf-8")
    (d / "nav2_tree_nodes.xml").write_text(NAV2_PALETTE, encoding="utf-8")
    (d / "behavior_trees").mkdir()
    (d / "behavior_trees" / "navigate.xml").write_text(NAV2_TREE, encoding="utf-8")
    return d


@pytest.fixture(scope="session")
def project(tmp_path_factory) -> Path:
    """A user's repository: the shipped examples, the README's plugin, docs/ci.md's settings."""
    d = tmp_path_factory.mktemp("project")
    r = sh("btrun examples .", d)
    assert r.returncode == 0, r.stderr
    (d / "btrun.toml").unlink()  # the user's settings are their pyproject.toml's (a btrun.toml would win)
    (plugin,) = [t for f, _, lang, t in ALL if f == "README.md" and lang == "python" and "def register" in t]
    (d / "my_nodes.py").write_text(plugin, encoding="utf-8")
    (d / "palettes").mkdir()
    (d / "palettes" / "vendor_nodes.xml").write_text(VENDOR_PALETTE, encoding="utf-8")
    (toml,) = [t for f, _, lang, t in ALL if f == "docs/ci.md" and lang == "toml"]
    (d / "pyproject.toml").write_text('[project]\nname = "my-missions"\nversion = "1"\n\n' + toml, encoding="utf-8")
    (d / ".git").mkdir()  # the settings search stops here
    return d


def test_the_docs_have_blocks_of_every_kind_this_test_runs():
    kinds = {b[2] for b in ALL}
    assert {"sh", "python", "yaml", "toml"} <= kinds
    assert len(ids("sh")) >= 5 and len(ids("python")) >= 5


def test_readme_opens_with_what_ci_runs():
    """The README's first two commands are what .ci/run does, so they stay true."""
    first, second = [t.strip() for _, _, lang, t in blocks("README.md")[:2]]
    ci = (REPO / ".ci" / "run").read_text(encoding="utf-8")
    install, run = first.split(" && btrun ")
    assert "python3 -m venv" in ci and "pip install -e '.[test]'" in install and "pip install -e '.[test]'" in ci
    assert f"btrun {run}" in ci
    assert second == ". .venv/bin/activate && pytest -n 3" and re.search(r"^pytest -n 3$", ci, re.MULTILINE)
    # the second step runs what the first leaves out (tests/conftest.py)
    assert re.search(r"""^pytest -n 2 --dist loadgroup -m "slow or install"$""", ci, re.MULTILINE)


@pytest.mark.parametrize("doc,line,lang,text", ids("sh"), ids=names("sh"))
def test_shell_block(checkout, project, doc, line, lang, text):
    where = project if doc == "docs/ci.md" else checkout
    for cmd in commands(text):
        if cmd in SKIPPED or any(cmd.startswith(p) for p in SKIPPED_PREFIXES):
            continue
        r = sh(cmd, where)
        out = r.stdout + r.stderr
        assert r.returncode == EXIT.get(cmd, 0), f"{doc}:{line}: `{cmd}` exited {r.returncode}\n{out}"
        assert "Traceback" not in out and "internal error" not in out, f"{doc}:{line}: `{cmd}`\n{out}"


def test_skips_name_real_commands():
    every = [c for _, _, lang, t in ids("sh") for c in commands(t)]
    for cmd in SKIPPED:
        assert cmd in every, cmd
    for prefix in SKIPPED_PREFIXES:
        assert any(c.startswith(prefix) for c in every), prefix
    for cmd in EXIT:
        assert cmd in every, cmd


@pytest.mark.parametrize("doc,line,lang,text", ids("python"), ids=names("python"))
def test_python_block(checkout, doc, line, lang, text, tmp_path):
    script = tmp_path / "block.py"
    # a plugin block is also registered into a fresh registry, as `btrun --plugin` would
    check = "\n\nfrom bt_interp import Registry as _R\nregister(_R())\n" if "def register(" in text else ""
    script.write_text(text + check, encoding="utf-8")
    r = subprocess.run([sys.executable, str(script)], cwd=checkout, env=shell_env(), capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, f"{doc}:{line}:\n{r.stdout}{r.stderr}"


def test_readme_plugin_block_registers_its_nodes(project):
    r = sh("btrun nodes --plugin my_nodes.py --no-builtins", project)
    assert r.returncode == 0, r.stderr
    for node in ("BatteryOk", "GoToDepth", "Detect"):
        assert node in r.stdout


def _steps(job: dict) -> list[dict]:
    return job.get("steps", [])


@pytest.mark.parametrize("doc,line,lang,text", ids("yaml"), ids=names("yaml"))
def test_yaml_block(checkout, project, doc, line, lang, text, tmp_path):
    data = yaml.safe_load(text)
    where = f"{doc}:{line}"
    if isinstance(data, dict) and "repos" in data:  # a .pre-commit-config.yaml
        hooks = {h["id"] for h in yaml.safe_load((REPO / ".pre-commit-hooks.yaml").read_text(encoding="utf-8"))}
        for repo in data["repos"]:
            assert repo["repo"] == "https://github.com/<owner>/bt_interp" and repo["rev"] == f"v{__version__}", where
            assert {h["id"] for h in repo["hooks"]} <= hooks, where
    elif isinstance(data, dict) and "jobs" in data:  # a GitHub workflow
        on = data.get("on", data.get(True))  # YAML 1.1 reads a bare `on` as true
        assert on, where
        # a workflow only for pull requests runs as one (the action then reads no settings of the PR's)
        event = "pull_request" if list(on) == ["pull_request"] else "push"
        for job in data["jobs"].values():
            assert job["runs-on"]
            for step in _steps(job):
                _run_github_step(step, project, where, event)
    elif isinstance(data, dict) and any(isinstance(v, dict) and "script" in v for v in data.values()):  # GitLab CI
        for job in data.values():
            for cmd in job["script"]:
                if cmd.startswith("pip install"):
                    continue  # needs the network; the install tests install the wheel
                r = sh(cmd, project)
                assert r.returncode == 0, f"{where}: `{cmd}`\n{r.stdout}{r.stderr}"
            for artifact in job.get("artifacts", {}).get("paths", []):
                assert (project / artifact).is_file(), f"{where}: artifact {artifact} not written"
    elif isinstance(data, dict) and ("trees" in data or "btcpp_format" in data):  # a tree
        f = tmp_path / "block.yaml"
        f.write_text(text, encoding="utf-8")
        r = sh(f"btrun validate --no-config {f}", checkout)
        assert r.returncode == 0, f"{where}:\n{r.stdout}{r.stderr}"
    elif isinstance(data, dict) and "models" in data:  # a models fragment: as a file's models
        f = tmp_path / "block.yaml"
        f.write_text("btcpp_format: 4\n" + text, encoding="utf-8")
        r = sh(f"btrun validate --no-config {f}", checkout)
        assert r.returncode == 0, f"{where}:\n{r.stdout}{r.stderr}"
    elif isinstance(data, dict) and "faults" in data and ("base" in data or "properties" in data):  # a plan
        from bt_interp.campaign.plan import loads_plan
        plan = loads_plan(text, path=checkout / "campaigns" / "from_docs.yaml")
        assert plan.expand(), where
    elif isinstance(data, dict) and ("target_system" in data or "drop_weight" in data):  # a MAVLink mapping file
        from bt_interp.backends.mavlink import load_vehicle_config
        f = tmp_path / "vehicle.yaml"
        f.write_text(text, encoding="utf-8")
        load_vehicle_config(f)
    elif isinstance(data, dict) and "properties" in data and ("verify" in data or "assume" in data):  # a verify spec
        from bt_interp.verify.spec import loads_spec
        f = tmp_path / "spec.yaml"
        f.write_text(text, encoding="utf-8")
        r = sh(f"btrun verify trees/auv_mission.xml --spec {f}", checkout)
        assert r.returncode == 0 and loads_spec(text).properties, f"{where}:\n{r.stdout}{r.stderr}"
    elif isinstance(data, dict) and ("vehicle" in data or "world" in data):  # a scenario
        from bt_interp.backends.sim import loads_scenario
        loads_scenario(text, path=checkout / "scenarios" / "from_docs.yaml")
    else:
        pytest.fail(f"{where}: a YAML block this test does not know how to run: {list(data)[:5]}")


def _run_github_step(step: dict, project: Path, where: str, event: str = "push") -> None:
    uses = step.get("uses", "")
    if uses.startswith("<owner>/bt_interp@"):
        for r in run_action(project, {k: str(v) for k, v in step.get("with", {}).items()}, event=event):
            assert r.returncode == 0, f"{where}: the action's step failed\n{r.stdout}{r.stderr}"
    elif uses.startswith("actions/checkout@") and "path" in step.get("with", {}):
        # a second checkout (the base branch) beside the pull request's: here, the same project
        import shutil
        base = project / step["with"]["path"]
        if not base.exists():
            shutil.copytree(project, base, ignore=shutil.ignore_patterns(step["with"]["path"]))
    elif uses.startswith("github/codeql-action/upload-sarif@"):
        log = json.loads((project / step["with"]["sarif_file"]).read_text(encoding="utf-8"))
        import jsonschema
        schema = json.loads((REPO / "tests" / "data" / "sarif" / "sarif-schema-2.1.0.json").read_text(encoding="utf-8"))
        jsonschema.Draft4Validator(schema).validate(log)
        assert step.get("if") == "always()", f"{where}: upload the log also when the check fails"
    elif uses:
        assert uses.split("@")[0] in ("actions/checkout", "actions/setup-python"), f"{where}: {uses}"
    elif step["run"].startswith("pip install"):
        assert f"bt_interp @ git+https://github.com/<owner>/bt_interp@v{__version__}" in step["run"], where
    else:
        r = sh(step["run"], project)
        assert r.returncode == 0, f"{where}: `{step['run']}`\n{r.stdout}{r.stderr}"


def test_toml_block_is_what_show_config_reports(project):
    r = sh("btrun validate --show-config --format json", project)
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["file"] == str(project / "pyproject.toml")
    assert s["plugins"] == [str(project / "my_nodes.py")] and s["models"] == [str(project / "palettes/vendor_nodes.xml")]
    assert s["exclude"] == ["build", "*.generated.xml"] and s["warnings_as_errors"] is True
    assert s["include_roots"] == []


def test_show_outline_block_is_the_real_output(checkout):
    text = (REPO / "docs" / "auv-mission.md").read_text(encoding="utf-8")
    m = re.search(r"`btrun show trees/auv_mission.xml --expand`:\n\n```\n(.*?)```", text, re.DOTALL)
    assert m
    r = sh("btrun show trees/auv_mission.xml --expand", checkout)
    assert r.returncode == 0
    assert r.stdout == m.group(1)
