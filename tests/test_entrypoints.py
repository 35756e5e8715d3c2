"""bt_interp.core.entrypoints: installed plugins found without importlib.metadata, with its answers."""

from __future__ import annotations

import importlib.metadata as md
import sys

import pytest

from bt_interp import Registry
from bt_interp.core.entrypoints import entry_points


@pytest.mark.parametrize("group", ["bt_interp.plugins", "console_scripts", "pytest11"])
def test_the_same_entry_points_as_importlib_metadata_in_the_same_order(group):
    ours = [(e.name, e.value, e.group) for e in entry_points(group)]
    assert ours == [(e.name, e.value, e.group) for e in md.entry_points(group=group)]
    if group == "bt_interp.plugins":
        assert ("auv", "bt_interp.plugins.auv", group) in ours


def _dist(folder, dist, module, body, value=None):
    info = folder / f"{dist}-1.0.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(
        f"# a comment\n[console_scripts]\nx = y:z\n\n[bt_interp.plugins]\n{dist} = {value or module}\n")
    (folder / f"{module}.py").write_text(body)


@pytest.fixture
def clean_modules():
    before = set(sys.modules)
    yield
    for name in set(sys.modules) - before:
        if name.startswith("ep_test_"):
            del sys.modules[name]


def test_a_plugin_installed_on_sys_path_is_loaded_and_a_shadowed_copy_is_not(tmp_path, monkeypatch, clean_modules):
    first, second = tmp_path / "a", tmp_path / "b"
    _dist(first, "ep_test_plug", "ep_test_mod",
          "import bt_interp\n\n@bt_interp.action('EpTestAction')\ndef act():\n    return True\n")
    # the same distribution again, later on sys.path (an older install): importlib.metadata ignores it
    _dist(second, "ep_test.plug", "ep_test_old", "raise RuntimeError('the shadowed copy was imported')\n")
    monkeypatch.syspath_prepend(str(second))
    monkeypatch.syspath_prepend(str(first))
    found = [(e.name, e.value) for e in entry_points("bt_interp.plugins")]
    assert found == [(e.name, e.value) for e in md.entry_points(group="bt_interp.plugins")]
    assert ("ep_test_plug", "ep_test_mod") in found and ("ep_test.plug", "ep_test_old") not in found
    reg = Registry()
    added = reg.load_entry_points()
    assert "EpTestAction" in added and reg.entry_point_errors == []
    assert reg["EpTestAction"].kind == "Action"


def test_module_attr_values_are_loaded_and_broken_ones_are_recorded(tmp_path, monkeypatch, clean_modules):
    _dist(tmp_path, "ep_test_attr", "ep_test_attr_mod",
          "import types\nimport bt_interp\n\n@bt_interp.condition('EpTestCond')\ndef cond():\n    return True\n\n"
          "ns = types.SimpleNamespace(plugin=types.ModuleType('ep_test_inner'))\n"
          "ns.plugin.register = lambda reg: reg.register_condition('EpTestInner', cond)\n",
          value="ep_test_attr_mod:ns.plugin")
    _dist(tmp_path, "ep_test_missing", "ep_test_unused", "", value="ep_test_no_such_module")
    monkeypatch.syspath_prepend(str(tmp_path))
    reg = Registry()
    assert "EpTestInner" in reg.load_entry_points()
    assert [name for name, _ in reg.entry_point_errors] == ["ep_test_missing"]
    assert "No module named 'ep_test_no_such_module'" in reg.entry_point_errors[0][1]
