"""Install for real: build the wheel, install it into a fresh venv, run btrun from outside the checkout.

Marked `install` (they run in CI with the rest; `pytest -m "not install"` skips them locally).
The wheel is built once per session from a copy of the working tree's files (tracked and
untracked-but-not-ignored, as `git ls-files` lists them), so nothing is written into the
checkout.  No network: the wheel is built without build isolation and installed with
`--no-deps`; the venv reaches its dependencies (lxml, click ...) through a `.pth` line naming the
test environment's site-packages, which is not a site folder there, so the editable install's
finder in it is never run and `bt_interp` comes from the wheel only (asserted below).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import textwrap
from pathlib import Path

import pytest

from bt_interp._version import __version__

pytestmark = [pytest.mark.install, pytest.mark.xdist_group("install")]  # one worker: one wheel build

REPO = Path(__file__).resolve().parent.parent

CLEAN_TREE = """\
<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence>
      <Script code="n := 1"/>
      <ScriptCondition code="n == 1"/>
    </Sequence>
  </BehaviorTree>
</root>
"""

BROKEN_TREE = """\
<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence>
      <NoLeeks/>
    </Sequence>
  </BehaviorTree>
</root>
"""


def source_files() -> list[str]:
    out = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=REPO, check=True,
                         capture_output=True).stdout.decode()
    return [f for f in out.split("\0") if f and (REPO / f).is_file()]


def copy_source(dest: Path) -> Path:
    for rel in source_files():
        target = dest / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(REPO / rel, target)
    return dest


def clean_env(venv: Path | None = None) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME")}
    if venv is not None:
        env["PATH"] = str(venv / "bin") + os.pathsep + env.get("PATH", "")
        env["VIRTUAL_ENV"] = str(venv)
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    env.pop("BTRUN_DEBUG", None)
    return env


@pytest.fixture(scope="session")
def wheel(tmp_path_factory) -> Path:
    src = copy_source(tmp_path_factory.mktemp("src"))
    out = tmp_path_factory.mktemp("dist")
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-build-isolation", "--no-deps", "-q",
                        str(src), "-w", str(out)], capture_output=True, text=True, env=clean_env())
    assert r.returncode == 0, r.stderr
    (whl,) = out.glob("bt_interp-*.whl")
    return whl


def make_venv(path: Path) -> Path:
    """A fresh venv whose dependencies come from this test environment's site-packages (a plain path)."""
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(path)], check=True)
    site = Path(subprocess.run([str(path / "bin" / "python"), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                               check=True, capture_output=True, text=True).stdout.strip())
    ours = {sysconfig.get_path("purelib"), sysconfig.get_path("platlib")}
    (site / "_bt_interp_test_deps.pth").write_text("\n".join(sorted(ours)) + "\n", encoding="utf-8")
    return path


def pip_install(venv: Path, wheel: Path) -> None:
    r = subprocess.run([sys.executable, "-m", "pip", "--python", str(venv / "bin" / "python"), "install",
                        "--no-deps", "--no-index", "-q", str(wheel)], capture_output=True, text=True, env=clean_env())
    assert r.returncode == 0, r.stderr


@pytest.fixture(scope="session")
def venv(tmp_path_factory, wheel) -> Path:
    v = make_venv(tmp_path_factory.mktemp("venv") / "v")
    pip_install(v, wheel)
    return v


@pytest.fixture(scope="session")
def user_dir(tmp_path_factory) -> Path:
    """A folder outside the repository, with a clean and a broken tree of the user's own."""
    d = tmp_path_factory.mktemp("user")
    assert REPO not in d.parents
    (d / "mission.xml").write_text(CLEAN_TREE, encoding="utf-8")
    (d / "broken.xml").write_text(BROKEN_TREE, encoding="utf-8")
    return d


def btrun(venv: Path, cwd: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(venv / "bin" / "btrun"), *args], cwd=cwd, capture_output=True, text=True,
                          env=clean_env(venv), timeout=300)


def py(venv: Path, cwd: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(venv / "bin" / "python"), *args], cwd=cwd, capture_output=True, text=True,
                          env=clean_env(venv), timeout=300)


# ---- the wheel ---------------------------------------------------------------------------
def test_the_wheel_carries_the_data_and_no_top_level_plugins_package(wheel):
    import zipfile
    names = set(zipfile.ZipFile(wheel).namelist())
    for rel in ("schemas/tree.schema.json", "schemas/scenario.schema.json", "schemas/campaign.schema.json",
                "schemas/btcpp4.xsd", "scenarios/nominal.yaml", "scenarios/bathy_small.asc",
                "trees/auv_mission.xml", "trees/auv/safety.xml", "trees/auv_mission.yaml",
                "campaigns/faults.yaml", "campaigns/montecarlo.yaml"):
        assert f"bt_interp/data/{rel}" in names, rel
    assert "bt_interp/plugins/auv.py" in names and "bt_interp/py.typed" in names
    assert not any(n.startswith(("plugins/", "tests/", "schemas/", "trees/")) for n in names)
    # every file of the shipped folders is in it, so the repository keeps the one copy
    for kind in ("schemas", "scenarios", "trees", "campaigns"):
        for f in (REPO / kind).rglob("*"):
            if f.is_file() and "__pycache__" not in f.parts:
                assert f"bt_interp/data/{kind}/{f.relative_to(REPO / kind).as_posix()}" in names
    entry_points = zipfile.ZipFile(wheel).read(f"bt_interp-{__version__}.dist-info/entry_points.txt").decode()
    assert "auv = bt_interp.plugins.auv" in entry_points


# ---- btrun from the installed wheel, outside the checkout ---------------------------------
def test_bt_interp_comes_from_the_wheel_and_reads_package_data(venv, user_dir):
    r = py(venv, user_dir, "-c", "import bt_interp, bt_interp.plugins.auv as auv; from bt_interp import resources;"
                                 "print(bt_interp.__file__); print(auv.__file__);"
                                 "print(*(resources.source(k) for k in resources.KINDS))")
    assert r.returncode == 0, r.stderr
    pkg, plugin, sources = r.stdout.splitlines()
    assert Path(pkg).is_relative_to(venv) and Path(plugin).is_relative_to(venv)
    assert sources.split() == ["package"] * 5


def test_version(venv, user_dir):
    r = btrun(venv, user_dir, "--version")
    assert (r.returncode, r.stdout.strip()) == (0, f"btrun, version {__version__}")


def test_python_dash_m(venv, user_dir):
    r = py(venv, user_dir, "-m", "bt_interp", "--version")
    assert (r.returncode, r.stdout.strip()) == (0, f"btrun, version {__version__}")
    r = py(venv, user_dir, "-m", "bt_interp", "validate", "mission.xml")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "1 file(s) checked: 1 clean, 0 error(s), 0 warning(s)"


def test_validate_clean_and_broken(venv, user_dir):
    r = btrun(venv, user_dir, "validate", "mission.xml")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "no schema" not in r.stderr and r.stderr == ""
    r = btrun(venv, user_dir, "validate", "broken.xml")
    assert r.returncode == 1
    assert r.stdout.startswith("broken.xml:4:7: error: unknown node 'NoLeeks'\n")
    assert "hint: did you mean 'NoLeaks'?" in r.stdout  # the installed AUV plugin is loaded (entry point)


def test_shipped_tree_flies_in_the_simulator(venv, user_dir):
    r = py(venv, user_dir, "-c", "from bt_interp.core.resources import data_dir; print(data_dir('trees'))")
    trees = Path(r.stdout.strip())
    assert trees.is_relative_to(venv)
    r = btrun(venv, user_dir, str(trees / "auv_mission.xml"), "--sim", "--quiet")
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stdout.lstrip().startswith("outcome: mission finalised")
    r = btrun(venv, user_dir, str(trees / "auv_mission.xml"), "--sim", "--quiet", "--scenario", "leak")
    assert r.returncode == 4 and "faults seen: leak" in r.stdout, r.stdout + r.stderr   # a safe abort


def test_examples_then_fly_them_and_read_a_shipped_plan(venv, user_dir):
    r = btrun(venv, user_dir, "examples", "ex")
    assert r.returncode == 0, r.stderr
    n_files = sum(1 for k in ("trees", "scenarios", "campaigns") for f in (REPO / k).rglob("*") if f.is_file()) + 2
    assert r.stdout.startswith(f"wrote {n_files} file(s) to ex/ (campaigns/, plugins/, scenarios/, trees/, btrun.toml: "
                               "the copied plugins/auv.py replaces the installed one there)")
    ex = user_dir / "ex"
    assert (ex / "trees" / "auv" / "safety.xml").is_file() and (ex / "plugins" / "auv.py").is_file()
    r = btrun(venv, ex, "trees/auv_mission.xml", "--sim", "--quiet", "--scenario", "scenarios/replan.yaml")
    assert r.returncode == 0 and r.stdout.lstrip().startswith("outcome: mission finalised"), r.stdout + r.stderr
    # the copy of the plugin is the one flown (btrun.toml names it), said once (issue 28 item 1)
    assert r.stderr.count("note: plugin plugins/auv.py replaces the installed plugin 'auv' (bt_interp.plugins.auv)") == 1
    r = btrun(venv, ex, "validate", ".")
    assert r.returncode == 0, r.stdout + r.stderr
    n_trees = sum(1 for f in (REPO / "trees").rglob("*") if f.suffix in (".xml", ".yaml"))
    n_other = sum(1 for k in ("scenarios", "campaigns") for f in (REPO / k).rglob("*.yaml"))
    assert r.stdout == (f"{n_trees} file(s) checked: {n_trees} clean, 0 error(s), 0 warning(s); "
                        f"{n_other} skipped (--verbose lists them)\n")
    r = btrun(venv, user_dir, "examples", "ex")  # never overwrites silently
    assert r.returncode == 2 and "already exists" in r.stderr
    r = py(venv, user_dir, "-c", "from bt_interp.campaign.plan import load_plan; p = load_plan('faults');"
                                 "print(p.name, len(p.expand()))")
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["faults", "56"]


def test_the_sdist_carries_what_the_wheel_needs(tmp_path, wheel):
    """A wheel built from the sdist (as PyPI users get it) has the same files as one built from the tree."""
    import tarfile
    import zipfile
    src = copy_source(tmp_path / "src")
    out = tmp_path / "sdist"
    r = subprocess.run([sys.executable, "-c", f"from setuptools import build_meta as b; print(b.build_sdist({str(out)!r}))"],
                       cwd=src, capture_output=True, text=True, env=clean_env())
    assert r.returncode == 0, r.stderr
    sdist = out / r.stdout.strip().splitlines()[-1]
    with tarfile.open(sdist) as tf:
        if hasattr(tarfile, "data_filter"):
            tf.extractall(tmp_path / "unpacked", filter="data")
        else:  # pragma: no cover - Python before 3.10.12 / 3.11.4; our own sdist
            tf.extractall(tmp_path / "unpacked")
    (unpacked,) = (tmp_path / "unpacked").iterdir()
    assert (unpacked / "_build_hooks.py").is_file() and (unpacked / "schemas" / "tree.schema.json").is_file()
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-build-isolation", "--no-deps", "-q",
                        str(unpacked), "-w", str(tmp_path / "from-sdist")], capture_output=True, text=True,
                       env=clean_env())
    assert r.returncode == 0, r.stderr
    (again,) = (tmp_path / "from-sdist").glob("*.whl")
    assert sorted(zipfile.ZipFile(again).namelist()) == sorted(zipfile.ZipFile(wheel).namelist())


CHECK_REQUIREMENTS = """
import importlib.metadata as md, sys
from packaging.requirements import Requirement
dist = md.distribution("bt_interp")
print(dist.locate_file(""))
for line in dist.requires or []:
    req = Requirement(line)
    if req.marker is not None and not req.marker.evaluate({"extra": ""}):
        continue                      # an extra's, or another Python's
    have = md.version(req.name)
    print(req.name, have, "ok" if req.specifier.contains(have, prereleases=True) else "UNSATISFIED")
"""


def test_the_wheel_declares_its_runtime_dependencies(venv, user_dir):
    """What the installed wheel requires (its METADATA) is what btrun runs with, every version satisfied."""
    r = py(venv, user_dir, "-c", CHECK_REQUIREMENTS)
    assert r.returncode == 0, r.stderr
    where, *reqs = r.stdout.splitlines()
    assert Path(where).is_relative_to(venv)
    names = {line.split()[0].lower() for line in reqs}
    assert {"lxml", "pyyaml", "click", "jsonschema", "jsonschema-rs", "matplotlib"} <= names
    assert all(line.endswith(" ok") for line in reqs), reqs
