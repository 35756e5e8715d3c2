"""Importing a Python file by its path, one way for everything that does: a plugin file
(`Registry.load_plugin("my_nodes.py")`) and a backend module (`--backend my_robot.py:create`).

The module is registered in `sys.modules` under a name made from the file's whole path (two
files called `nodes.py` in different folders are two modules), reused when imported again,
and removed again when running the file raised: no half-imported module stays behind.
"""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path
from types import ModuleType

from .model import SourceLoc


class NotSourceFile(ImportError):
    """The file is no Python source that can be imported (`spec_from_file_location` refused it)."""


def module_name(path: str | Path, prefix: str) -> str:
    """The `sys.modules` name of the file at `path`: `prefix` and its resolved path."""
    return prefix + re.sub(r"\W", "_", str(Path(path).resolve().with_suffix("")))


def import_file(path: str | Path, name: str) -> ModuleType:
    """Import the file at `path` as the module `name` (the same module when already imported).

    Whatever running the file raises propagates unchanged; ImportError when the file cannot be
    imported at all (`NotSourceFile`)."""
    module = sys.modules.get(name)
    if module is not None:
        return module
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise NotSourceFile(f"cannot import {path} (not a Python source file?)")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        sys.modules.pop(name, None)
        raise
    return module


def failure_location(exc: BaseException) -> SourceLoc | None:
    """Where in the user's file an import failed: a SyntaxError's position, else the deepest
    traceback frame outside bt_interp (None when every frame is ours or Python's)."""
    if isinstance(exc, SyntaxError) and exc.filename:
        return SourceLoc(exc.filename, exc.lineno or 0, exc.offset or 1)
    import traceback
    ours = str(Path(__file__).resolve().parent.parent)
    frames = [f for f in traceback.extract_tb(exc.__traceback__) if not f.filename.startswith(("<", ours))]
    if frames:
        return SourceLoc(frames[-1].filename, frames[-1].lineno or 0, 1)
    return None


def _is_ours(filename: str) -> bool:
    """A file of bt_interp itself (its installed AUV plugin, `bt_interp/plugins/`, is a plugin)."""
    ours = Path(__file__).resolve().parent.parent
    try:
        rel = Path(filename).resolve().relative_to(ours)
    except (ValueError, OSError):
        return False
    return not (rel.parts and rel.parts[0] == "plugins")


def _is_python_own(filename: str) -> bool:
    import sysconfig
    roots = {sysconfig.get_paths()[k] for k in ("stdlib", "platstdlib")}
    return filename.startswith(tuple(r + "/" for r in roots if r))


def plugin_frame(exc: BaseException) -> "tuple[str, int, str, str] | None":
    """The last frame of a plugin's code in the traceback of what it raised: (file, line, function,
    source line), skipping bt_interp's own frames and Python's library (so an AttributeError raised
    inside a library call is placed at the plugin's line that made the call). None when no frame is
    the plugin's (a C function called by bt_interp directly)."""
    import traceback
    frames = [f for f in traceback.extract_tb(exc.__traceback__)
              if not f.filename.startswith("<") and not _is_ours(f.filename)]
    own = [f for f in frames if not _is_python_own(f.filename) and "site-packages" not in Path(f.filename).parts]
    candidates = own or [f for f in frames if not _is_python_own(f.filename)]
    if not candidates:
        return None
    pick = candidates[-1]
    return pick.filename, pick.lineno or 0, pick.name, (pick.line or "").strip()


__all__ = ["import_file", "module_name", "failure_location", "plugin_frame", "NotSourceFile"]
