"""Where the files btrun ships live: schemas, scenarios, trees, campaign plans, the AUV plugin.

The repository keeps one readable copy of each at its top level (`schemas/`, `scenarios/`,
`trees/`, `campaigns/`, `plugins/`).  Building the wheel copies them into the package
(`bt_interp/data/<kind>/`, and `plugins/*.py` into `bt_interp/plugins/`; see `_build_hooks.py`),
so an installed btrun finds them with `importlib.resources` and never looks at a checkout.
An editable install has no `bt_interp/data`; there the checkout's folders are the data.
"""

from __future__ import annotations

import importlib
import os
from pathlib import Path

#: the kinds of shipped files, each a folder
KINDS = ("schemas", "scenarios", "trees", "campaigns", "plugins")

_CHECKOUT = Path(__file__).resolve().parent.parent.parent


def _package_dir(package: str) -> Path:
    """`importlib.resources.files(package)` as a Path.  For a package of plain files (a wheel or
    an editable install) that is the folder of its `__init__`, found without importing
    importlib.resources (it brings zipfile, tempfile and shutil: about 4 ms of every `btrun`
    start); a package in a zip file or behind another loader asks importlib.resources."""
    spec = importlib.import_module(package).__spec__
    if spec is not None and spec.submodule_search_locations and spec.origin and os.path.isfile(spec.origin) \
            and type(spec.loader).__name__ == "SourceFileLoader":
        return Path(spec.origin).parent
    from importlib.resources import files
    return Path(str(files(package)))


def _checkout_dir(kind: str) -> Path | None:
    """The checkout's top-level folder, when this module runs from a source tree (editable install)."""
    d = _CHECKOUT / kind
    return d if d.is_dir() and (_CHECKOUT / "pyproject.toml").is_file() else None


def data_dir(kind: str) -> Path:
    """The folder of one kind of shipped file: installed package data first, else the checkout's."""
    if kind not in KINDS:
        raise ValueError(f"unknown kind of shipped file {kind!r} (one of {', '.join(KINDS)})")
    if kind == "plugins":
        installed = _package_dir("bt_interp.plugins")
        if (installed / "auv.py").is_file():
            return installed
    else:
        installed = _package_dir("bt_interp") / "data" / kind
        if installed.is_dir():
            return installed
    found = _checkout_dir(kind)
    if found is None:
        raise FileNotFoundError(f"the shipped {kind} are missing: neither {installed} nor a checkout's "
                                f"{kind}/ exists (a broken install? reinstall bt_interp)")
    return found


def data_file(kind: str, name: str) -> Path:
    """One shipped file: `data_file("schemas", "tree.schema.json")`."""
    return data_dir(kind) / name


def source(kind: str) -> str:
    """Where `kind` is read from: "package" (an installed wheel) or "checkout" (editable install)."""
    d = data_dir(kind)
    return "checkout" if _checkout_dir(kind) == d else "package"


def _shipped(rel: Path) -> bool:
    """Not a cache, a hidden file or a package marker."""
    return not any(p == "__pycache__" or p.startswith(".") or p.endswith((".pyc", ".pyo")) for p in rel.parts) \
        and rel.name != "__init__.py"


#: the settings `btrun examples` writes: the copied plugin is the one used there
EXAMPLES_SETTINGS = """\
# btrun's settings for this folder, written by `btrun examples` (docs/ci.md, "Settings").
# The copy of the AUV plugin replaces the installed one (both are named 'auv'), so what you edit in
# plugins/auv.py is what `btrun run`, `btrun validate` and `btrun campaign` use from this folder.
# Scenarios and campaign plans are found by name in scenarios/ and campaigns/ here first.
plugins = ["plugins/auv.py"]
"""


def copy_examples(dest: str | Path, *, force: bool = False) -> list[Path]:
    """Copy the shipped trees, scenarios, campaign plans and the AUV plugin into `dest`.

    Layout: `dest/trees/`, `dest/scenarios/`, `dest/campaigns/`, `dest/plugins/auv.py` and a
    `dest/btrun.toml` that names that plugin (so it replaces the installed one); the trees'
    includes are relative, so they resolve there too.  Refuses to overwrite an existing
    file unless `force`.  Returns the files written, sorted."""
    dest = Path(dest)
    plan: list[tuple[Path, Path]] = []
    for kind in ("trees", "scenarios", "campaigns", "plugins"):
        root = data_dir(kind)
        for src in sorted(root.rglob("*")):
            rel = src.relative_to(root)
            if not src.is_file() or not _shipped(rel):
                continue
            plan.append((src, dest / kind / rel))
    settings = dest / "btrun.toml"
    existing = [d for _, d in plan if d.exists()] + ([settings] if settings.exists() else [])
    if existing and not force:
        raise FileExistsError(f"{existing[0]} already exists ({len(existing)} file(s) would be overwritten); "
                              f"pick an empty folder or pass --force")
    from .safewrite import make_dir, write_bytes
    for src, dst in plan:
        make_dir(dst.parent)
        write_bytes(dst, src.read_bytes())       # never through a link already there
    write_bytes(settings, EXAMPLES_SETTINGS.encode("utf-8"))
    return sorted([d for _, d in plan] + [settings])


__all__ = ["KINDS", "data_dir", "data_file", "source", "copy_examples"]
