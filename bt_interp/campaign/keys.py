"""Content keys: what decides a campaign row, hashed, so resume reuses a row only when it is that run.

A row of ``runs.csv`` is the outcome of one run; the run is decided by

* the tree: the tree file and every file it includes (their bytes),
* the plugins: the source of every plugin module loaded (``--plugin`` and installed entry
  points), the whole package for a module that lives in one (helpers it imports),
* the run: the scenario as resolved (the base with the run's variation applied), its plan
  entry (parameters, the plan's rate, limits, properties and fault lists) and its seed,
* bt_interp's version and the hash of its own source (an edited checkout is another version).

`CampaignKeys` holds the tree and plugins hashes for a campaign; `row_key` combines them with
one run's part into the row's ``content_key``.  Resume (`bt_interp.campaign.run`) keeps a row
only when its stored ``content_key`` equals the one computed now, and otherwise flies it
again; the per-part hashes kept beside it name what changed.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable

from .._version import __version__

#: columns the keys add to every row (after the existing ones; nothing is renamed)
KEY_COLUMNS = ("content_key", "tree_hash", "plugins_hash", "bt_interp_version")


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def tree_files(path: str) -> list[str]:
    """The tree file and every file it includes, transitively (absolute paths, in include order)."""
    from ..core.errors import LoadError
    from ..formats import _include_target, parse, read_file

    out: list[str] = []
    seen: set[str] = set()

    def walk(p: str, depth: int) -> None:
        real = os.path.realpath(p)
        if real in seen or depth > 64:
            return
        seen.add(real)
        out.append(real)
        try:
            doc = parse(read_file(p), path=p)
        except LoadError:
            return          # the load itself reports it; the bytes are hashed all the same
        for inc in doc.includes:
            if inc.path and inc.ros_pkg is None:
                target = _include_target(inc, p)
                if os.path.isfile(target):
                    walk(target, depth + 1)

    walk(path, 0)
    return out


def hash_files(files: Iterable[str], root: str | None = None) -> str:
    """One hash over the files' names (relative to `root` when given) and bytes."""
    h = hashlib.sha256()
    for f in files:
        name = os.path.relpath(f, root) if root else f
        h.update(name.encode() + b"\0")
        try:
            h.update(_sha(Path(f).read_bytes()).encode())
        except OSError as exc:
            h.update(f"unreadable: {exc.strerror}".encode())
        h.update(b"\n")
    return h.hexdigest()


def tree_hash(path: str) -> str:
    files = tree_files(path)
    return hash_files(files, os.path.dirname(files[0]) if files else None)


def _module_files(module: Any) -> list[str]:
    """The source files of a plugin module: its whole top-level package when it is in one."""
    top = (getattr(module, "__package__", None) or "").split(".")[0]
    pkg = sys.modules.get(top) if top else None
    dirs = [d for d in getattr(pkg, "__path__", [])] if pkg is not None else []
    if dirs:
        files: list[str] = []
        for d in dirs:
            files += sorted(str(p) for p in Path(d).rglob("*.py") if "__pycache__" not in p.parts)
        return files
    f = getattr(module, "__file__", None)
    return [f] if f else []


def plugin_modules(plugins: Iterable[str], default_plugins: bool) -> list[tuple[str, Any]]:
    """(name, module) of every plugin a campaign loads, installed entry points first."""
    from ..engine.registry import _import_plugin

    mods: list[tuple[str, Any]] = []
    if default_plugins:
        from importlib.metadata import entry_points
        for ep in entry_points(group="bt_interp.plugins"):
            try:
                mods.append((f"entry point {ep.name}", importlib.import_module(ep.module)))
            except BaseException as exc:  # noqa: BLE001 - a broken one is skipped by the registry too
                if isinstance(exc, KeyboardInterrupt):
                    raise
                mods.append((f"entry point {ep.name}", None))
    for p in plugins:
        mod = _import_plugin(p) if (p.endswith(".py") or "/" in p) else importlib.import_module(p)
        mods.append((p, mod))
    return mods


def plugins_hash(plugins: Iterable[str], default_plugins: bool) -> str:
    h = hashlib.sha256()
    for name, mod in plugin_modules(plugins, default_plugins):
        # names and paths relative to the plugin's own folder: moving a checkout keeps its results
        h.update((os.path.basename(name) if name.endswith(".py") else name).encode() + b"\0")
        files = _module_files(mod) if mod is not None else []
        root = os.path.commonpath([os.path.dirname(f) for f in files]) if files else None
        h.update(hash_files(files, root).encode() + b"\n")
    return h.hexdigest()


_OWN: str | None = None


def bt_interp_version() -> str:
    """The version, with a hash of bt_interp's own source: ``0.1.0+src.1a2b3c4d5e6f``."""
    global _OWN
    if _OWN is None:
        pkg = Path(__file__).resolve().parent.parent
        files = sorted(str(p) for p in pkg.rglob("*.py") if "__pycache__" not in p.parts)
        _OWN = f"{__version__}+src.{hash_files(files, str(pkg))[:12]}"
    return _OWN


@dataclass(frozen=True)
class CampaignKeys:
    """The campaign-wide parts of every row's key."""

    tree: str
    plugins: str
    version: str = __version__

    @classmethod
    def compute(cls, tree: str, plugins: Iterable[str], default_plugins: bool) -> "CampaignKeys":
        return cls(tree_hash(tree), plugins_hash(tuple(plugins), default_plugins), bt_interp_version())

    def row_key(self, run_part: dict[str, Any]) -> str:
        """The row's content key: these hashes and the run's own part (see `run_part`)."""
        blob = json.dumps([self.tree, self.plugins, self.version, run_part], sort_keys=True, default=str)
        return _sha(blob.encode())[:32]

    def columns(self, run_part: dict[str, Any]) -> dict[str, str]:
        return {"content_key": self.row_key(run_part), "tree_hash": self.tree[:16],
                "plugins_hash": self.plugins[:16], "bt_interp_version": self.version}


def run_part(task: dict[str, Any]) -> dict[str, Any]:
    """Everything of one run's task that decides its row (not where it runs nor the tree path)."""
    run = task["run"]
    return {"scenario": run["scenario"], "params": run["params"], "seed": run["seed"],
            "tree_id": task.get("tree_id"), "default_plugins": task.get("default_plugins", True),
            "rate": task.get("rate"), "wall_time": task.get("wall_time"),
            "properties": task.get("properties"), "abort_faults": task.get("abort_faults"),
            "weight_drop_faults": task.get("weight_drop_faults"), "sample_every": task.get("sample_every")}


def what_changed(stored: dict[str, Any], keys: CampaignKeys) -> str:
    """Why a stored row's key differs from the one computed now, in words."""
    parts = []
    if str(stored.get("tree_hash") or "") != keys.tree[:16]:
        parts.append(f"the tree or a file it includes (tree hash {stored.get('tree_hash') or 'none'} -> "
                     f"{keys.tree[:16]})")
    if str(stored.get("plugins_hash") or "") != keys.plugins[:16]:
        parts.append(f"the plugins' source (plugins hash {stored.get('plugins_hash') or 'none'} -> "
                     f"{keys.plugins[:16]})")
    if str(stored.get("bt_interp_version") or "") != keys.version:
        parts.append(f"bt_interp's version ({stored.get('bt_interp_version') or 'none'} -> {keys.version})")
    if not parts:
        parts.append("the run's scenario, plan entry or seed")
    return " and ".join(parts)


__all__ = ["bt_interp_version", "CampaignKeys", "KEY_COLUMNS", "tree_files", "tree_hash", "plugins_hash", "run_part", "what_changed"]
