"""Limits and the common first step of every reader: bytes -> checked text.

A tree file is small, UTF-8 and hand-written or saved by Groot2.  Anything
else (a 50 MB file, binary garbage, UTF-16, a file nested 100,000 levels deep)
is refused early with a located message instead of being parsed, so a hostile
or broken file costs milliseconds and no memory.
"""

from __future__ import annotations

import codecs

from ..core.errors import Diagnostic, LoadError
from ..core.model import SourceLoc

#: the largest tree file read (a 10,000-node file is about 0.5 MB; parsing a file near the limit still takes only seconds)
MAX_FILE_BYTES = 8 * 1024 * 1024
#: the deepest tree accepted, in node levels (the root node is level 1), the same for XML, YAML
#: and SubTree chains (expanded; see `bt_interp.formats.expansion`); libxml2's own default is 256
MAX_DEPTH = 256
#: the deepest raw YAML nesting (a named node with children is three levels: the node's mapping,
#: its fields, the children list): a safety net before the node depth is checked
MAX_YAML_NESTING = 3 * MAX_DEPTH + 8
#: the longest include chain
MAX_INCLUDE_DEPTH = 32
#: the most nodes one tree file may hold (XML elements below <BehaviorTree>; YAML: values, three
#: per node), so a file near the size limit is refused in a second instead of parsed for minutes
MAX_FILE_NODES = 100_000
MAX_YAML_VALUES = 3 * MAX_FILE_NODES


#: Python frames one tree level may take while building, ticking or halting (a decorator's
#: tick, its child's execute_tick, a generator's send...), measured with margin
FRAMES_PER_LEVEL = 8


def ensure_recursion_limit() -> None:
    """Raise Python's recursion limit (never lower it) so that a tree as deep as the format
    allows (`MAX_DEPTH` levels, SubTrees expanded) builds, ticks and halts.  Here, beside the
    limit it serves: the readers and writers need it first, and the build after them
    (`bt_interp.formats.expansion` hands it on)."""
    import sys
    need = MAX_DEPTH * FRAMES_PER_LEVEL + 1000  # + what the caller's own stack may use
    if sys.getrecursionlimit() < need:
        sys.setrecursionlimit(need)


def count_error(loc: SourceLoc, what: str, limit: int) -> Diagnostic:
    return Diagnostic(f"the file has more than {limit:,} {what}", loc,
                      hint="tree files are small; split it into several files (<include>)", code="size-limit")

_BOMS = (
    (codecs.BOM_UTF32_LE, "UTF-32"), (codecs.BOM_UTF32_BE, "UTF-32"),
    (codecs.BOM_UTF16_LE, "UTF-16"), (codecs.BOM_UTF16_BE, "UTF-16"),
)


def size_error(size: int, path: str | None) -> LoadError:
    return LoadError([Diagnostic(
        f"file is too large ({size / 1e6:.1f} MB; the limit for tree files is {MAX_FILE_BYTES // (1024 * 1024)} MiB)",
        SourceLoc(path), hint="tree files are small; is this the right file?", code="size-limit")])


def depth_error(loc: SourceLoc, what: str = "nodes", limit: int = MAX_DEPTH) -> Diagnostic:
    return Diagnostic(f"{what} are nested more than {limit} levels deep", loc,
                      hint="split the tree into SubTrees", code="depth-limit")


def tree_depth_diagnostics(doc) -> list[Diagnostic]:
    """A depth error for each tree of `doc` deeper than MAX_DEPTH node levels, at its first node
    past the limit (counted without recursion)."""
    out = []
    for tree in doc.trees.values():
        if tree.root is None:
            continue
        stack = [(tree.root, 1)]
        while stack:
            node, d = stack.pop()
            if d > MAX_DEPTH:
                out.append(depth_error(node.loc))
                break
            stack.extend((c, d + 1) for c in node.children)
    return out


def _loc_of_offset(data: bytes, offset: int, path: str | None) -> SourceLoc:
    line = data.count(b"\n", 0, offset) + 1
    start = data.rfind(b"\n", 0, offset) + 1
    col = len(data[start:offset].decode("utf-8", errors="replace")) + 1
    text = None if path else data.decode("utf-8", errors="replace")
    return SourceLoc(path, line, col, text)


def decode_source(data: str | bytes, path: str | None, kind: str = "tree") -> str:
    """Check size and encoding; return the text (without a BOM). Raises LoadError, located."""
    if isinstance(data, str):
        if len(data) > MAX_FILE_BYTES:
            raise size_error(len(data), path)
        text = data[1:] if data.startswith("\ufeff") else data
        nul = text.find("\x00")
        if nul >= 0:
            raw = text.encode("utf-8", "replace")
            raise _binary_error(raw, len(text[:nul].encode("utf-8", "replace")), path)
        return text
    if len(data) > MAX_FILE_BYTES:
        raise size_error(len(data), path)
    for bom, name in _BOMS:
        if data.startswith(bom):
            raise LoadError([Diagnostic(
                f"file is encoded as {name}; {kind} files must be UTF-8", SourceLoc(path, 1, 1),
                hint="re-save the file as UTF-8 (Groot2 and BT.CPP read UTF-8 only)", code="encoding")])
    if data.startswith(codecs.BOM_UTF8):
        data = data[3:]
    # UTF-16 without a BOM: every other byte of ASCII text is NUL
    head = data[:64]
    if len(head) >= 4 and head.count(0) * 3 >= len(head):
        raise LoadError([Diagnostic(
            f"file looks like UTF-16 (NUL bytes between characters); {kind} files must be UTF-8",
            SourceLoc(path, 1, 1),
            hint="re-save the file as UTF-8", code="encoding")])
    nul = data.find(b"\x00")
    if nul >= 0:
        raise _binary_error(data, nul, path)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        loc = _loc_of_offset(data, exc.start, path)
        bad = data[exc.start:exc.start + 1]
        raise LoadError([Diagnostic(
            f"invalid UTF-8 byte 0x{bad.hex()} ({kind} files must be UTF-8)", loc,
            hint="the file is probably Latin-1 or Windows-1252: re-save it as UTF-8", code="encoding")]) from None


def _binary_error(data: bytes, offset: int, path: str | None) -> LoadError:
    loc = _loc_of_offset(data, offset, path)
    return LoadError([Diagnostic("file contains a NUL byte: this is a binary file, not a tree file", loc,
                                 hint="tree files are UTF-8 text (XML or YAML)", code="binary")])


__all__ = ["MAX_FILE_BYTES", "MAX_DEPTH", "MAX_INCLUDE_DEPTH", "MAX_FILE_NODES", "MAX_YAML_VALUES", "count_error", "MAX_YAML_NESTING", "tree_depth_diagnostics", "decode_source", "size_error", "depth_error",
           "FRAMES_PER_LEVEL", "ensure_recursion_limit"]
