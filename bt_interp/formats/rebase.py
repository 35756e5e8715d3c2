"""Rebase a document's `<include path>`s when it is written to another folder.

Include paths are relative to the including file, so `btrun convert trees/auv_mission.xml -o
auv_mission.yaml` must rewrite `auv/safety.xml` as `trees/auv/safety.xml` for the new file's
includes to resolve.  Absolute paths and ROS-package includes are kept as written.

A rebased path must still load: an included file is read only inside the include roots (the new
file's folder, and `--include-root` folders: `bt_interp.core.confine`), so `plan_includes` refuses a
rebase that leaves them (`../my_missions/trees/auv/safety.xml` from another folder), naming
`--with-includes`: the included files (and theirs) are then copied beside the new file, under
the paths the source names them by, and the includes stay as written.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Sequence

from ..core.errors import Diagnostic, LoadError
from ..core.model import Document


def rebase_includes(doc: Document, source: str, dest: str) -> Document:
    """`doc` (read from `source`) with its relative include paths made relative to `dest`'s folder."""
    src_dir = os.path.dirname(os.path.abspath(source))
    dst_dir = os.path.dirname(os.path.abspath(dest))
    if src_dir == dst_dir or not doc.includes:
        return doc
    out = []
    for inc in doc.includes:
        if inc.path and inc.ros_pkg is None and not os.path.isabs(inc.path):
            target = os.path.normpath(os.path.join(src_dir, inc.path))
            inc = dataclasses.replace(inc, path=os.path.relpath(target, dst_dir).replace(os.sep, "/"))
        out.append(inc)
    return dataclasses.replace(doc, includes=out)


def _inside(path: str, roots: Sequence[str]) -> bool:
    real = os.path.realpath(path)
    for r in roots:
        root = os.path.realpath(r)
        if real == root or real.startswith(root.rstrip(os.sep) + os.sep):
            return True
    return False


def _relative_includes(doc: Document) -> list[str]:
    return [inc.path for inc in doc.includes if inc.path and inc.ros_pkg is None and not os.path.isabs(inc.path)]


def included_files(source: str, include_roots: Sequence[str] = ()) -> list[tuple[str, str]]:
    """Every file `source` includes, its includes' included files too: (path as the source's
    folder names it, real path), in include order, each once."""
    from . import load_file
    base = os.path.dirname(os.path.abspath(source))
    out: list[tuple[str, str]] = []
    seen: set[str] = set()
    todo = [os.path.abspath(source)]
    while todo:
        f = todo.pop(0)
        doc = load_file(f, resolve_includes=False, include_roots=(base, *include_roots))
        for rel in _relative_includes(doc):
            target = os.path.normpath(os.path.join(os.path.dirname(f), rel))
            if target in seen:
                continue
            seen.add(target)
            out.append((os.path.relpath(target, base).replace(os.sep, "/"), target))
            todo.append(target)
    return out


def plan_includes(doc: Document, source: str, dest: str, *, with_includes: bool = False,
                  include_roots: Sequence[str] = ()) -> tuple[Document, list[tuple[str, str]], str]:
    """What `btrun convert SOURCE -o DEST` writes for the includes: (the document to write, the
    files to copy beside DEST as (real source path, destination path), a note saying which).

    Without `with_includes`, the includes are rebased and every rebased file must lie inside
    DEST's include roots (its folder and `include_roots`), else a LoadError names
    `--with-includes`.  With it, the included files are copied under DEST's folder by the
    relative paths the source names them by; a path that climbs out (`../x.xml`) is refused."""
    dst_dir = os.path.dirname(os.path.abspath(dest))
    src_dir = os.path.dirname(os.path.abspath(source))
    if not _relative_includes(doc):
        return doc, [], ""
    if with_includes:
        copies: list[tuple[str, str]] = []
        for rel, real in included_files(source, include_roots):
            if rel.startswith("../") or rel == "..":
                raise LoadError([Diagnostic(f"--with-includes: '{rel}' is outside the folder of {source}, so it "
                                            "has no place beside the converted file", doc.loc,
                                            hint="convert without --with-includes (the includes are rebased), "
                                                 "or move the included file under the source's folder",
                                            code="convert")])
            copies.append((real, os.path.join(dst_dir, rel)))
        if src_dir == dst_dir:
            return doc, [], ""
        return doc, copies, f"with its {len(copies)} included file(s) beside it ({', '.join(r for r, _ in included_files(source, include_roots))})"
    rebased = rebase_includes(doc, source, dest)
    if src_dir == dst_dir:
        return rebased, [], ""
    roots = (dst_dir, *include_roots)
    changed = []
    for before, after in zip(doc.includes, rebased.includes):
        if after.path == before.path or after.ros_pkg is not None or os.path.isabs(after.path):
            continue
        target = os.path.join(dst_dir, after.path)
        if not _inside(target, roots):
            raise LoadError([Diagnostic(
                f"the include '{before.path}' would become '{after.path}' in {dest}, outside the folders that file "
                f"may include from ({', '.join(str(Path(r)) for r in roots)}): it would not load", before.loc,
                hint="pass --with-includes to write the included files beside it, or write it inside a folder "
                     "that holds them (or give that folder with --include-root)", code="convert")])
        changed.append(f"{before.path} -> {after.path}")
    return rebased, [], ("includes rebased: " + ", ".join(changed)) if changed else ""


__all__ = ["rebase_includes", "plan_includes", "included_files"]
