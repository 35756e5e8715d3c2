"""Build hook: put the repository's top-level data folders into the wheel (one copy in the repo).

`schemas/`, `scenarios/`, `trees/` and `campaigns/` are copied to `bt_interp/data/<name>/`, and
`plugins/*.py` (but its `__init__.py`) to `bt_interp/plugins/`, in the build folder only.  An
editable install skips this: `bt_interp.core.resources` reads the checkout's folders then.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
DATA = ("schemas", "scenarios", "trees", "campaigns")


def _ignore(dirname, names):
    return {n for n in names if n == "__pycache__" or n.endswith((".pyc", ".pyo")) or n.startswith(".")}


class BuildPyWithData(build_py):
    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return
        pkg = Path(self.build_lib) / "bt_interp"
        for name in DATA:
            src = ROOT / name
            if not src.is_dir():
                raise FileNotFoundError(f"{src} is missing: the wheel must ship it")
            shutil.copytree(src, pkg / "data" / name, ignore=_ignore, dirs_exist_ok=True)
        for src in sorted((ROOT / "plugins").glob("*.py")):
            if src.name != "__init__.py":
                self.copy_file(str(src), str(pkg / "plugins" / src.name))
