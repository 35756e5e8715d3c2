"""bt_interp's layout (issue 26 item 5): packages by layer, no import running back up, old names kept.

Written by the one-off script that moved the modules (tools/relayout.py, in the history at
db3bf7c).  Every import counts, as in test_import_cycles.py (inside functions and under
TYPE_CHECKING too): a lower layer never imports a higher one, and two units of one layer import
nothing of each other.  The modules that moved keep their old names, as the same objects.
"""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

from test_import_cycles import PKG, _graph

#: bottom first; a unit is a module or package, with everything under it
LAYERS = [
    ['bt_interp._version', 'bt_interp._moved', 'bt_interp.plugins'],
    ['bt_interp.core'],
    ['bt_interp.script'],
    ['bt_interp.formats'],
    ['bt_interp.nodes'],
    ['bt_interp.engine'],
    ['bt_interp.backends'],
    ['bt_interp.loading'],
    ['bt_interp.api'],
    ['bt_interp.run', 'bt_interp.groot'],
    ['bt_interp.render'],
    ['bt_interp.campaign', 'bt_interp.verify'],
    ['bt_interp.cliopts'],
    ['bt_interp.cli'],
    ['bt_interp.__main__', 'bt_interp']
]

#: the old names -> the modules now (bt_interp/_moved.py holds the same table)
MOVED = {
    "bt_interp._startup": "bt_interp.core._startup",
    "bt_interp.bbkeys": "bt_interp.loading.bbkeys",
    "bt_interp.blackboard": "bt_interp.engine.blackboard",
    "bt_interp.build": "bt_interp.loading.build",
    "bt_interp.clock": "bt_interp.engine.clock",
    "bt_interp.conditions": "bt_interp.engine.conditions",
    "bt_interp.config": "bt_interp.run.config",
    "bt_interp.confine": "bt_interp.core.confine",
    "bt_interp.discover": "bt_interp.formats.discover",
    "bt_interp.entrypoints": "bt_interp.core.entrypoints",
    "bt_interp.errors": "bt_interp.core.errors",
    "bt_interp.expansion": "bt_interp.formats.expansion",
    "bt_interp.fastpath": "bt_interp.engine.fastpath",
    "bt_interp.gcpause": "bt_interp.core.gcpause",
    "bt_interp.harm": "bt_interp.run.harm",
    "bt_interp.interrupts": "bt_interp.core.interrupts",
    "bt_interp.lint": "bt_interp.loading.lint",
    "bt_interp.lint_context": "bt_interp.loading.lint_context",
    "bt_interp.mission": "bt_interp.core.mission",
    "bt_interp.mission_file": "bt_interp.backends.mission_file",
    "bt_interp.model": "bt_interp.core.model",
    "bt_interp.observer": "bt_interp.run.observer",
    "bt_interp.overrun": "bt_interp.run.overrun",
    "bt_interp.pacing": "bt_interp.run.pacing",
    "bt_interp.ports": "bt_interp.nodes.ports",
    "bt_interp.project": "bt_interp.run.project",
    "bt_interp.pyfile": "bt_interp.core.pyfile",
    "bt_interp.registry": "bt_interp.engine.registry",
    "bt_interp.resources": "bt_interp.core.resources",
    "bt_interp.rules": "bt_interp.loading.rules",
    "bt_interp.runner": "bt_interp.run.runner",
    "bt_interp.safewrite": "bt_interp.core.safewrite",
    "bt_interp.sarif": "bt_interp.loading.sarif",
    "bt_interp.schema": "bt_interp.formats.schema",
    "bt_interp.status": "bt_interp.core.status",
    "bt_interp.stdio": "bt_interp.run.stdio",
    "bt_interp.strtod": "bt_interp.core.strtod",
    "bt_interp.trace": "bt_interp.engine.trace",
    "bt_interp.tree": "bt_interp.engine.tree",
    "bt_interp.validate_report": "bt_interp.loading.validate_report",
    "bt_interp.validation": "bt_interp.loading.validation",
    "bt_interp.verdict": "bt_interp.run.verdict",
    "bt_interp.watch": "bt_interp.engine.watch",
    "bt_interp.yamlloc": "bt_interp.formats.yamlloc"
}


def _unit(module: str) -> str | None:
    best = None
    for layer in LAYERS:
        for unit in layer:
            if (module == unit or (unit != "bt_interp" and module.startswith(unit + "."))) and \
                    (best is None or len(unit) > len(best)):
                best = unit
    return best


def _rank(unit: str) -> int:
    return next(i for i, layer in enumerate(LAYERS) if unit in layer)


def _violations(graph: dict[str, set[str]]) -> list[str]:
    out = []
    for a, targets in sorted(graph.items()):
        ua = _unit(a)
        for b in sorted(targets):
            ub = _unit(b)
            if ua is None or ub is None or ua == ub:
                continue
            if _rank(ub) >= _rank(ua):
                out.append(f"{a} -> {b}")
    return out


def test_every_module_has_a_layer():
    assert sorted(m for m in _graph() if _unit(m) is None) == []


def test_no_import_runs_up_or_across():
    assert _violations(_graph()) == []


def test_the_check_sees_an_upward_import():
    """It can fail: the two arrows issue 26 named (formats -> schema, formats -> expansion) were
    upward once; an engine module importing the run loop would be one."""
    graph = _graph()
    graph["bt_interp.engine.tree"].add("bt_interp.run.runner")
    graph["bt_interp.formats.xml"].add("bt_interp.loading.rules")
    graph["bt_interp.run.runner"].add("bt_interp.groot.publisher")  # across one layer
    assert _violations(graph) == ["bt_interp.engine.tree -> bt_interp.run.runner",
                                  "bt_interp.formats.xml -> bt_interp.loading.rules",
                                  "bt_interp.run.runner -> bt_interp.groot.publisher"]


def test_the_engine_reads_no_file():
    """The engine (and the nodes) know no file format: they import nothing of formats/ or loading/."""
    graph = _graph()
    bad = sorted(f"{a} -> {b}" for a, ts in graph.items() for b in ts
                 if a.startswith(("bt_interp.engine", "bt_interp.nodes"))
                 and b.startswith(("bt_interp.formats", "bt_interp.loading")))
    assert bad == []


def test_few_modules_at_the_top():
    top = sorted(p.stem for p in PKG.glob("*.py"))
    assert top == ['__init__', '__main__', '_moved', '_version', 'api', 'cli', 'cliopts']


@pytest.mark.parametrize("old", sorted(MOVED))
def test_an_old_name_is_the_same_module(old):
    new = importlib.import_module(MOVED[old])
    assert importlib.import_module(old) is new
    assert sys.modules[old] is new and new.__name__ == MOVED[old] and new.__spec__.name == MOVED[old]


def test_old_names_in_a_fresh_process():
    """What a plugin written against the old names does, in a process of its own: every form of
    import gives the same objects, `bt_interp.build` stays the function, and a module no one
    imported yet is not imported at start-up."""
    code = """
import sys
import bt_interp
from bt_interp.mission import MissionHook, MissionState
from bt_interp.core.mission import MissionHook as M2
assert MissionHook is M2
import bt_interp.runner
from bt_interp.run import runner
assert bt_interp.runner is runner and bt_interp.runner.RunOptions is runner.RunOptions
from bt_interp import ports, schema
from bt_interp.nodes import ports as p2
from bt_interp.formats import schema as s2
assert ports is p2 and schema is s2
assert bt_interp.trace.read_jsonl is bt_interp.engine.trace.read_jsonl
from bt_interp.build import build_tree
from bt_interp.loading.build import build_tree as b2
assert build_tree is b2 and callable(bt_interp.build) and bt_interp.build is bt_interp.api.build
from bt_interp.backends.base import capabilities_of
import importlib
assert importlib.import_module("bt_interp.lint") is importlib.import_module("bt_interp.loading.lint")
try:
    import bt_interp.no_such_module
except ModuleNotFoundError as exc:
    assert exc.name == "bt_interp.no_such_module", exc.name
else:
    raise AssertionError("imported a module that does not exist")
print("ok")
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=PKG.parent)
    assert (r.returncode, r.stdout.strip(), r.stderr) == (0, "ok", "")


def test_a_plugin_file_written_against_the_old_names_runs(tmp_path):
    """A third-party plugin file that imports the old names loads and ticks, and what it imported
    is what bt_interp uses (the plugin checks that its MissionHook is the one bt_interp has)."""
    import textwrap

    import bt_interp

    f = tmp_path / "old_style.py"
    f.write_text(textwrap.dedent("""
        from bt_interp.errors import LoadError
        from bt_interp.mission import MissionHook, MissionState
        from bt_interp.ports import PortInfo
        from bt_interp.status import SUCCESS, FAILURE
        import bt_interp.core.mission, bt_interp.nodes.ports

        SAME = MissionHook is bt_interp.core.mission.MissionHook and PortInfo is bt_interp.nodes.ports.PortInfo

        def register(registry):
            @registry.action("Even")
            def even(n: int):
                return SUCCESS if n % 2 == 0 else FAILURE

            @registry.condition("Same")
            def same() -> bool:
                return SAME
    """))
    reg = bt_interp.Registry()
    assert reg.load_plugin(str(f)) == ["Even", "Same"]
    xml = ('<root BTCPP_format="4"><BehaviorTree ID="T">'
           '<Sequence><Same/><Even n="{n}"/></Sequence></BehaviorTree></root>')
    assert bt_interp.loads(xml.format(n=4), registry=reg).tick() is bt_interp.Status.SUCCESS
    assert bt_interp.loads(xml.format(n=3), registry=reg).tick() is bt_interp.Status.FAILURE


def test_old_names_import_nothing_at_start_up():
    """The old names cost no import: a module bt_interp's own start-up does not import (the SARIF
    writer, the linting in context) is not imported for its old name until it is asked for."""
    code = ("import sys, bt_interp; names = ('bt_interp.sarif', 'bt_interp.loading.sarif', "
            "'bt_interp.lint_context', 'bt_interp.loading.lint_context'); "
            "print([m for m in names if m in sys.modules]); import bt_interp.sarif; "
            "print([m for m in names if m in sys.modules])")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=PKG.parent)
    shown = r.stdout.splitlines()[:2]
    assert (r.returncode, shown) == (0, ["[]", "['bt_interp.sarif', 'bt_interp.loading.sarif']"]), r.stderr
