"""The package ships py.typed, so its types are a promise: mypy passes on bt_interp/ (settings in
pyproject.toml, [tool.mypy]), and `mypy --strict` passes on the public modules users import."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PUBLIC = ["bt_interp/__init__.py", "bt_interp/api.py", "bt_interp/core/errors.py", "bt_interp/core/resources.py",
          "bt_interp/run/config.py", "bt_interp/formats/discover.py", "bt_interp/loading/sarif.py", "bt_interp/formats/rebase.py"]
#: the modules issue 16 (part C) typed: `--strict` too (pyproject.toml's strict override lists them)
STRICT = ["bt_interp/run/project.py", "bt_interp/loading/bbkeys.py", "bt_interp/engine/clock.py", "bt_interp/core/gcpause.py", "bt_interp/core/_startup.py", "bt_interp/_version.py", "bt_interp/_moved.py",
          "bt_interp/core/pyfile.py", "bt_interp/formats/data.py", "bt_interp/formats/yaml.py", "bt_interp/formats/schema.py",
          "bt_interp/formats/yamlloc.py", "bt_interp/engine/registry.py", "bt_interp/run/runner.py", "bt_interp/core/interrupts.py",
          "bt_interp/backends/__init__.py", "bt_interp/backends/base.py", "bt_interp/backends/sim/__init__.py",
          "bt_interp/backends/sim/events.py", "bt_interp/backends/sim/scenario.py",
          "bt_interp/backends/sim/simulator.py", "bt_interp/backends/sim/survey.py",
          "bt_interp/backends/sim/vehicle.py", "bt_interp/backends/sim/world.py", "bt_interp/campaign/keys.py",
          "bt_interp/campaign/run.py", "bt_interp/cli.py", "bt_interp/campaign/execute.py",
          "bt_interp/campaign/report.py", "bt_interp/run/harm.py", "bt_interp/formats/xml.py",
          "bt_interp/backends/sim/truth.py", "bt_interp/run/verdict.py", "bt_interp/core/mission.py", "bt_interp/run/observer.py"]

@pytest.fixture(scope="session")
def cache(tmp_path_factory) -> str:
    """One mypy cache for the session (fresh, outside the checkout): later runs reuse the analysis."""
    return str(tmp_path_factory.mktemp("mypy-cache"))


def mypy(cache: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mypy", f"--cache-dir={cache}", "--no-error-summary", *args],
                          cwd=REPO, capture_output=True, text=True, timeout=600)


def test_py_typed_is_shipped():
    assert (REPO / "bt_interp" / "py.typed").is_file()


def test_mypy_passes_on_the_package(cache):
    r = mypy(cache)  # files and options from [tool.mypy]
    assert r.returncode == 0, r.stdout + r.stderr


def test_mypy_strict_passes_on_the_public_modules(cache):
    r = mypy(cache, "--strict", "--follow-imports=silent", *PUBLIC)
    assert r.returncode == 0, r.stdout + r.stderr


def test_mypy_strict_passes_on_the_typed_modules(cache):
    r = mypy(cache, "--strict", "--follow-imports=silent", *STRICT)
    assert r.returncode == 0, r.stdout + r.stderr


def test_the_strict_list_is_the_pyprojects():
    """The modules checked strictly here are the ones pyproject.toml makes plain `mypy` strict on."""
    import re
    text = (REPO / "pyproject.toml").read_text(encoding="utf-8")
    block = text[text.index("# the public modules"):]
    listed = set(re.findall(r'"(bt_interp[\w.]*)"', block[:block.index("disallow_untyped_defs")]))
    names = {p.removesuffix(".py").removesuffix("/__init__").replace("/", ".") for p in PUBLIC + STRICT}
    assert names <= listed


def test_mypy_checks_every_function_body_of_the_package(cache):
    """`mypy --check-untyped-defs bt_interp`: the bodies of untyped functions are checked too."""
    r = mypy(cache, "--check-untyped-defs")
    assert r.returncode == 0, r.stdout + r.stderr


def test_mypy_would_catch_a_wrong_type(tmp_path, cache):
    """The check can fail: a call against the public API with a wrong type is reported."""
    bad = tmp_path / "use_api.py"
    bad.write_text("import bt_interp\n\ntree: int = bt_interp.loads('<root/>')\n", encoding="utf-8")
    r = mypy(cache, "--strict", "--follow-imports=silent", str(bad))
    assert r.returncode == 1
    assert 'Incompatible types in assignment (expression has type "Tree", variable has type "int")' in r.stdout
