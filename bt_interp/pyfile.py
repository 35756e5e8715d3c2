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
    ours = str(Path(__file__).resolve().parent)
    frames = [f for f in traceback.extract_tb(exc.__traceback__) if not f.filename.startswith(("<", ours))]
    if frames:
        return SourceLoc(frames[-1].filename, frames[-1].lineno or 0, 1)
    return None


__all__ = ["import_file", "module_name", "failure_location", "NotSourceFile"]
