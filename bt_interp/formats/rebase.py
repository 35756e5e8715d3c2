"""Rebase a document's `<include path>`s when it is written to another folder.

Include paths are relative to the including file, so `btrun convert trees/auv_mission.xml -o
auv_mission.yaml` must rewrite `auv/safety.xml` as `trees/auv/safety.xml` for the new file's
includes to resolve.  Absolute paths and ROS-package includes are kept as written.
"""

from __future__ import annotations

import dataclasses
import os

from ..model import Document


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


__all__ = ["rebase_includes"]
