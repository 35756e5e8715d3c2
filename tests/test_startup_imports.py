"""What the shipped AUV run imports (issue 26: start-up within 2x of its libraries' imports).

`btrun trees/auv_mission.xml --sim --ticks 1 --quiet` is run as a user runs it, under `python -X
importtime` (Python's own record of every module a process imports); the modules a one-tick flight
does not need must not be among them.  No timings here: benchmarks/startup_bench.py has those."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BTRUN = Path(sys.executable).with_name("btrun")

#: modules (and their submodules) a one-tick simulated flight of the shipped tree has no use for
NOT_NEEDED = (
    "bt_interp.backends.mavlink", "pymavlink", "serial",        # --backend mavlink
    "bt_interp.verify",                                          # btrun verify
    "bt_interp.campaign", "dask", "distributed",                 # btrun campaign
    "bt_interp.render.plot", "matplotlib", "numpy",              # --plot
    "bt_interp.render.live", "rich",                             # --live
    "bt_interp.render.draw", "bt_interp.render.outline",         # btrun draw / show
    "bt_interp.groot", "zmq", "msgpack",                         # --groot
    "bt_interp.loading.lint", "bt_interp.loading.lint_context", "bt_interp.loading.sarif", "bt_interp.loading.validate_report",
    "bt_interp.formats.discover",                                        # btrun validate
    "bt_interp.engine.watch",                                           # breakpoints, watching
    "bt_interp.formats.yaml", "bt_interp.formats.rebase",        # YAML trees, btrun convert
    "bt_interp.backends.sim.pilot",                              # the benchmarks' scripted pilot
    "bt_interp.script",           # a tree without scripts (its float ports convert with bt_interp.core.strtod)
    "jsonschema",                 # the complete validator: only to describe invalid data's errors
    "importlib.metadata",         # entry points are read by bt_interp.core.entrypoints
    "importlib.resources", "zipfile", "tempfile", "shutil", "subprocess", "difflib",
    "asyncio", "logging", "argparse", "unittest", "sqlite3", "csv", "pickle",
)


def imported_modules(stderr: str) -> set[str]:
    """The module names of `-X importtime`'s lines ("import time: self | cumulative | name")."""
    out = set()
    for line in stderr.splitlines():
        if line.startswith("import time:") and "|" in line:
            name = line.rsplit("|", 1)[1].strip()
            if name and name != "package":
                out.add(name)
    return out


def _not_needed(modules: set[str]) -> list[str]:
    return sorted(m for m in modules for bad in NOT_NEEDED if m == bad or m.startswith(bad + "."))


def _run(cwd: Path, tree: Path) -> tuple[subprocess.CompletedProcess[str], set[str]]:
    if not BTRUN.exists():
        pytest.skip("btrun is not installed beside this interpreter")
    r = subprocess.run([sys.executable, "-X", "importtime", str(BTRUN), str(tree), "--sim", "--ticks", "1",
                        "--quiet"], capture_output=True, text=True, cwd=cwd, timeout=120, stdin=subprocess.DEVNULL)
    return r, imported_modules(r.stderr)


def test_the_shipped_one_tick_run_imports_nothing_it_does_not_need() -> None:
    r, modules = _run(ROOT, ROOT / "trees" / "auv_mission.xml")
    assert r.returncode == 1, r.stderr[-3000:]              # the tick limit: the tree is still RUNNING
    assert "outcome: tick limit" in r.stdout, r.stdout
    # the run did import what it flies with (so the module list is read right)
    for needed in ("bt_interp.cli", "bt_interp.backends.sim.simulator", "bt_interp.run.runner", "bt_interp.formats.xml",
                   "yaml"):
        assert needed in modules, needed
    assert _not_needed(modules) == []


def test_a_run_outside_any_project_reads_no_settings_file_and_imports_no_toml_reader(tmp_path: Path) -> None:
    # the settings are looked for from the current folder up (bt_interp.run.config); none here
    work = tmp_path / "w"
    work.mkdir()
    (work / ".git").mkdir()                                  # the walk stops at a repository root
    shutil.copytree(ROOT / "trees", work / "trees")         # the mission and the files it includes
    r, modules = _run(work, work / "trees" / "auv_mission.xml")
    assert r.returncode == 1, r.stderr[-3000:]
    assert "outcome: tick limit" in r.stdout, r.stdout
    assert "tomllib" not in modules and "tomli" not in modules
    assert _not_needed(modules) == []


def test_the_settings_file_is_still_read_where_there_is_one(tmp_path: Path) -> None:
    # the TOML reader is imported when it is needed: a broken btrun.toml is still an error
    work = tmp_path / "w"
    work.mkdir()
    (work / ".git").mkdir()
    shutil.copytree(ROOT / "trees", work / "trees")
    (work / "btrun.toml").write_text("plugins = [\n")
    r = subprocess.run([str(BTRUN), "trees/auv_mission.xml", "--sim", "--ticks", "1", "--quiet"], capture_output=True, text=True,
                       cwd=work, timeout=120, stdin=subprocess.DEVNULL)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert "btrun.toml is not valid TOML" in r.stderr, r.stderr
