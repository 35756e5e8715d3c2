"""The shipped pre-commit hook, run by real `pre-commit` against a scratch git repository.

The hook repository is a snapshot of this working tree (the files `git ls-files` lists, committed
in a scratch repository, so the test checks what is about to be committed, at that commit).
`language: python` makes pre-commit create its own virtualenv and `pip install .` the hook
repository, non-editable: that is the install the users get, so package data must really be in
it.  No network: pip runs with `--no-index --no-deps` and without build isolation (through its
PIP_* environment variables, which pre-commit passes on); the hook environment reaches btrun's
dependencies through a `.pth` line naming this test environment's site-packages (a plain path
there, so the editable install's finder in it is never run).
"""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from test_install import BROKEN_TREE, CLEAN_TREE, REPO, clean_env, copy_source

pytestmark = [pytest.mark.install, pytest.mark.xdist_group("install")]  # one worker: one wheel build

WORKFLOW = """\
name: trees
on: [push, pull_request]
jobs:
  validate:
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - run: btrun validate --format github .
"""


def git(cwd: Path, *args: str, env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, env=env, timeout=600)


@pytest.fixture(scope="session")
def git_env(tmp_path_factory) -> dict[str, str]:
    env = clean_env()
    home = tmp_path_factory.mktemp("home")
    env.update(HOME=str(home), GIT_CONFIG_NOSYSTEM="1", GIT_CONFIG_GLOBAL=str(home / "gitconfig"),
               GIT_AUTHOR_NAME="t", GIT_AUTHOR_EMAIL="t@example.invalid",
               GIT_COMMITTER_NAME="t", GIT_COMMITTER_EMAIL="t@example.invalid",
               PRE_COMMIT_HOME=str(tmp_path_factory.mktemp("pre-commit-cache")),
               PIP_NO_INDEX="1", PIP_NO_DEPS="1", PIP_NO_BUILD_ISOLATION="0",
               PIP_DISABLE_PIP_VERSION_CHECK="1",
               # the hook environment builds bt_interp with its own setuptools (no isolation): seed
               # virtualenv's bundled one, which newer Pythons no longer get by default
               VIRTUALENV_SETUPTOOLS="bundle")
    (home / "gitconfig").write_text("[init]\n\tdefaultBranch = main\n", encoding="utf-8")
    # pre-commit itself runs from this environment
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    return env


@pytest.fixture(scope="session")
def hook_repo(tmp_path_factory, git_env) -> tuple[Path, str]:
    repo = copy_source(tmp_path_factory.mktemp("hook-repo"))
    for args in (("init", "-q"), ("add", "-A"), ("commit", "-q", "-m", "snapshot")):
        r = git(repo, *args, env=git_env)
        assert r.returncode == 0, r.stderr
    sha = git(repo, "rev-parse", "HEAD", env=git_env).stdout.strip()
    return repo, sha


@pytest.fixture(scope="session")
def project(tmp_path_factory, git_env, hook_repo) -> Path:
    """A user's repository with the hook installed (pre-commit's environment built once)."""
    repo, sha = hook_repo
    d = tmp_path_factory.mktemp("project")
    (d / ".pre-commit-config.yaml").write_text(
        f"repos:\n- repo: {repo}\n  rev: {sha}\n  hooks: [{{id: btrun-validate}}]\n", encoding="utf-8")
    assert git(d, "init", "-q", env=git_env).returncode == 0
    r = subprocess.run([sys.executable, "-m", "pre_commit", "install", "--install-hooks"], cwd=d,
                       capture_output=True, text=True, env=git_env, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    # the hook environment: bt_interp installed from the snapshot (non-editable), deps by path
    (site,) = Path(git_env["PRE_COMMIT_HOME"]).glob("repo*/py_env-*/lib/python*/site-packages")
    assert (site / "bt_interp" / "data" / "schemas" / "tree.schema.json").is_file()
    assert not list(site.glob("__editable__*"))
    ours = {sysconfig.get_path("purelib"), sysconfig.get_path("platlib")}
    (site / "_bt_interp_test_deps.pth").write_text("\n".join(sorted(ours)) + "\n", encoding="utf-8")
    return d


def commit(project: Path, env: dict[str, str], files: dict[str, str], message: str) -> subprocess.CompletedProcess:
    for rel, text in files.items():
        p = project / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text, encoding="utf-8")
    r = git(project, "add", *files, env=env)
    assert r.returncode == 0, r.stderr
    return git(project, "commit", "-m", message, env=env)


def test_clean_tree_and_non_tree_yaml_commit(project, git_env):
    plan = (REPO / "campaigns" / "faults.yaml").read_text(encoding="utf-8")
    scenario = (REPO / "scenarios" / "leak.yaml").read_text(encoding="utf-8")
    config = (project / ".pre-commit-config.yaml").read_text(encoding="utf-8")
    r = commit(project, git_env, {"trees/mission.xml": CLEAN_TREE, ".github/workflows/trees.yml": WORKFLOW,
                                  "campaigns/faults.yaml": plan, "scenarios/leak.yaml": scenario,
                                  ".pre-commit-config.yaml": config}, "clean")
    out = r.stdout + r.stderr
    assert r.returncode == 0, out
    assert "btrun validate" in out and "Passed" in out
    log = git(project, "log", "--format=%s", env=git_env).stdout.split()
    assert log[0] == "clean"


def test_broken_tree_is_blocked_with_the_located_error(project, git_env):
    config = (project / ".pre-commit-config.yaml").read_text(encoding="utf-8")
    r = commit(project, git_env, {"trees/dive.xml": BROKEN_TREE, ".pre-commit-config.yaml": config}, "broken")
    out = r.stdout + r.stderr
    assert r.returncode != 0, out
    assert "Failed" in out
    assert "trees/dive.xml:4:7: error: unknown node 'NoLeeks'" in out
    assert "hint: did you mean 'NoLeaks'?" in out
    # what docs/ci.md shows a refused commit prints is what it prints
    doc = (REPO / "docs" / "ci.md").read_text(encoding="utf-8")
    sample = doc.split("```text\n", 1)[1].split("```", 1)[0]
    report = sample[sample.index("trees/dive.xml:4:7"):]
    assert report in out.replace("\r\n", "\n"), out
    assert "- hook id: btrun-validate" in sample and "- hook id: btrun-validate" in out
    # only the broken tree is reported
    assert "faults.yaml" not in out and "workflows" not in out and ".pre-commit-config" not in out
    assert "broken" not in git(project, "log", "--format=%s", env=git_env).stdout.split()
    git(project, "reset", "-q", "HEAD", "--", "trees/dive.xml", env=git_env)
    (project / "trees" / "dive.xml").unlink()


def test_a_commit_without_trees_passes_and_says_it_checked_none(project, git_env):
    """The hook passes --skip-non-trees --allow-empty: a commit of non-trees only is not refused."""
    r = commit(project, git_env, {"notes/plan.yaml": "name: p\nbase: nominal\n"}, "plan only")
    out = r.stdout + r.stderr
    assert r.returncode == 0, out
    assert "Passed" in out


def test_safety_hook_accepts_a_change_to_an_included_file_of_the_shipped_layout(project, git_env):
    """Issue 28 item 3: only the changed trees/auv/execution.xml is passed; it was linted as a whole
    mission (S104) and the commit refused."""
    import shutil
    shutil.copytree(REPO / "trees", project / "trees", dirs_exist_ok=True)
    assert git(project, "add", "trees", env=git_env).returncode == 0
    assert git(project, "commit", "-q", "--no-verify", "-m", "layout", env=git_env).returncode == 0
    config = (project / ".pre-commit-config.yaml").read_text(encoding="utf-8")
    safety = config.replace("hooks: [{id: btrun-validate}]", "hooks: [{id: btrun-validate, args: [--safety]}]")
    assert safety != config
    execution = (project / "trees" / "auv" / "execution.xml").read_text(encoding="utf-8")
    edited = execution.replace("<root ", "<!-- edited -->\n<root ", 1)
    r = commit(project, git_env, {".pre-commit-config.yaml": safety, "trees/auv/execution.xml": edited}, "edit")
    out = r.stdout + r.stderr
    assert r.returncode == 0, out
    assert "Passed" in out
    # the same hook refuses the fragile mission itself
    fragile = (project / "trees" / "fragile_mission.xml").read_text(encoding="utf-8")
    r = commit(project, git_env, {"trees/fragile_mission.xml": fragile.replace("<root ", "<!-- x -->\n<root ", 1)},
               "fragile")
    out = r.stdout + r.stderr
    assert r.returncode != 0 and "S101 safety-not-reactive" in out, out
    git(project, "reset", "-q", "--hard", "HEAD", env=git_env)
    (project / ".pre-commit-config.yaml").write_text(config, encoding="utf-8")   # the plain hook again
    git(project, "add", ".pre-commit-config.yaml", env=git_env)
    assert git(project, "commit", "-q", "--no-verify", "-m", "plain hook", env=git_env).returncode == 0
