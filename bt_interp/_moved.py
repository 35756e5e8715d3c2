"""The old names of the modules that moved into bt_interp's layer packages (issue 26).

The modules that sat directly in `bt_interp/` live in packages by layer now (`core`, `formats`,
`nodes`, `engine`, `backends`, `loading`, `run`; `tests/test_layout.py` holds the layers' rules).
Their old names stay, for plugins and scripts written against them: `import bt_interp.runner`,
`from bt_interp.mission import MissionHook` and `bt_interp.trace.read_jsonl` give the very module
objects of `bt_interp.run.runner`, `bt_interp.core.mission` and `bt_interp.engine.trace`.

Nothing is imported for it.  At start-up a moved module that is already imported is entered under
its old name too (a dict lookup each); any other is imported the first time its old name is
asked for, by a finder placed LAST on `sys.meta_path` (Python's own finders answer every other
import first, so no other import pays for it) and by `bt_interp.__getattr__`.  No warning: the
old names are kept, not deprecated.
"""

from __future__ import annotations

import importlib
import sys
from importlib.machinery import ModuleSpec
from types import ModuleType
from typing import Mapping, Sequence

_PREFIX = __name__.rpartition(".")[0] + "."

#: old name (under bt_interp) -> the module's name now
MOVED: dict[str, str] = {
    "_startup": "bt_interp.core._startup",
    "bbkeys": "bt_interp.loading.bbkeys",
    "blackboard": "bt_interp.engine.blackboard",
    "build": "bt_interp.loading.build",
    "clock": "bt_interp.engine.clock",
    "conditions": "bt_interp.engine.conditions",
    "config": "bt_interp.run.config",
    "confine": "bt_interp.core.confine",
    "discover": "bt_interp.formats.discover",
    "entrypoints": "bt_interp.core.entrypoints",
    "errors": "bt_interp.core.errors",
    "expansion": "bt_interp.formats.expansion",
    "fastpath": "bt_interp.engine.fastpath",
    "gcpause": "bt_interp.core.gcpause",
    "harm": "bt_interp.run.harm",
    "interrupts": "bt_interp.core.interrupts",
    "lint": "bt_interp.loading.lint",
    "lint_context": "bt_interp.loading.lint_context",
    "mission": "bt_interp.core.mission",
    "mission_file": "bt_interp.backends.mission_file",
    "model": "bt_interp.core.model",
    "observer": "bt_interp.run.observer",
    "overrun": "bt_interp.run.overrun",
    "pacing": "bt_interp.run.pacing",
    "ports": "bt_interp.nodes.ports",
    "project": "bt_interp.run.project",
    "pyfile": "bt_interp.core.pyfile",
    "registry": "bt_interp.engine.registry",
    "resources": "bt_interp.core.resources",
    "rules": "bt_interp.loading.rules",
    "runner": "bt_interp.run.runner",
    "safewrite": "bt_interp.core.safewrite",
    "sarif": "bt_interp.loading.sarif",
    "schema": "bt_interp.formats.schema",
    "status": "bt_interp.core.status",
    "stdio": "bt_interp.run.stdio",
    "strtod": "bt_interp.core.strtod",
    "trace": "bt_interp.engine.trace",
    "tree": "bt_interp.engine.tree",
    "validate_report": "bt_interp.loading.validate_report",
    "validation": "bt_interp.loading.validation",
    "verdict": "bt_interp.run.verdict",
    "watch": "bt_interp.engine.watch",
    "yamlloc": "bt_interp.formats.yamlloc",
}


class _Loader:
    """Gives the module under its new name; importlib's own attributes of it stay its own."""

    def __init__(self, target: str) -> None:
        self.target = target
        self.spec: ModuleSpec | None = None

    def create_module(self, spec: ModuleSpec) -> ModuleType:
        module = importlib.import_module(self.target)
        self.spec = module.__spec__
        return module

    def exec_module(self, module: ModuleType) -> None:
        module.__spec__ = self.spec  # importlib set the old name's spec on it: give it back its own


class _Finder:
    """Finds `bt_interp.<old name>`; asked only after every other finder found nothing."""

    @staticmethod
    def find_spec(fullname: str, path: Sequence[str] | None = None,
                  target: ModuleType | None = None) -> ModuleSpec | None:
        new = MOVED.get(fullname[len(_PREFIX):]) if fullname.startswith(_PREFIX) else None
        return None if new is None else ModuleSpec(fullname, _Loader(new))  # type: ignore[arg-type]


def install(namespace: Mapping[str, object]) -> None:
    """Enter the imported moved modules under their old names; add the finder for the others.  An
    old name that is also one of the package's own names (`namespace`: `bt_interp.build`, the
    function) is entered at once, so that importing it never replaces that attribute."""
    for old, new in MOVED.items():
        module = sys.modules.get(new)
        if module is None and old in namespace:
            module = importlib.import_module(new)
        if module is not None:
            sys.modules.setdefault(_PREFIX + old, module)
    if not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.append(_Finder())


def moved(name: str) -> ModuleType | None:
    """`bt_interp.<name>` for an old module name (imported under it), else None."""
    return importlib.import_module(_PREFIX + name) if name in MOVED else None
