"""Tree files: BT.CPP v4 XML and YAML, both read into (and written from) one model.

    doc = formats.load_file("trees/mission.xml")       # includes resolved, all problems in one LoadError
    doc = formats.parse(text, path=None, format="yaml")  # one file, includes recorded but not read
    text = formats.dumps(doc, "yaml")

`load_file` reads exactly the file it is given and the files its `<include>`
elements name (relative to the including file), nothing else.  Every reader
first checks size and encoding (`limits`), so hostile input ends in a located
LoadError quickly; the YAML reader checks a file against its JSON Schema (`schema`) as
written.  The readers import nothing above them: no rule, registry or engine.
"""

from __future__ import annotations

import dataclasses
import os
import re
from typing import Sequence

from ..core import confine
from ..core.errors import Diagnostic, LoadError
from ..core.model import Document, IncludeSpec, SourceLoc, allow_excerpts
from . import limits
from . import xml as xml_format

#: the one table of tree file suffixes: what `btrun FILE` reads as XML or YAML, what `btrun validate
#: DIR` looks at (`bt_interp.formats.discover`), what `btrun replay` refuses as a tree instead of a trace
XML_EXTENSIONS = (".xml", ".btproj", ".groot", ".bt")
YAML_EXTENSIONS = (".yaml", ".yml")
TREE_EXTENSIONS = XML_EXTENSIONS + YAML_EXTENSIONS


def detect_format(data: str | bytes, path: str | None = None) -> str:
    """'xml' or 'yaml': by the file extension, else by the first non-blank character."""
    if path:
        ext = os.path.splitext(path)[1].lower()
        if ext in XML_EXTENSIONS:
            return "xml"
        if ext in YAML_EXTENSIONS:
            return "yaml"
    head = data[:4096]
    if isinstance(head, bytes):
        head = head.decode("utf-8", errors="replace")
    head = head.lstrip("\ufeff \t\r\n")
    return "xml" if head.startswith("<") else "yaml"


_XML_TREE = re.compile(rb"""\s*(?:\xef\xbb\xbf)?\s*(?:<\?[^>]*\?>\s*|<!--(?:[^-]|-(?!->))*-->\s*|<!DOCTYPE[^>\[]*(?:\[[^\]]*\])?\s*>\s*)*<root[\s/>]""")
_YAML_TREE = re.compile(rb"(?m)^(?:trees|main_tree|btcpp_format|includes|models|meta)[ \t]*:")


def recognised(data: str | bytes, fmt: str) -> bool:
    """Does `data` look like a tree file of format `fmt` (XML whose document element is
    `<root>`, YAML with a top-level `trees:`-family key)?  Only such files are ever quoted in
    messages: any other file (a secret a tree tried to include) is named, never shown."""
    raw = data.encode("utf-8", "replace") if isinstance(data, str) else data
    if fmt == "xml":
        return _XML_TREE.match(raw) is not None
    return _YAML_TREE.search(raw) is not None


def _note(data: str | bytes, path: str | None, fmt: str) -> None:
    if path and recognised(data, fmt):
        allow_excerpts(path)


def _deep_enough() -> None:
    # the readers and writers recurse once or more per node level, up to limits.MAX_DEPTH
    limits.ensure_recursion_limit()


def parse(data: str | bytes, *, path: str | None = None, format: str | None = None) -> Document:
    """Parse one tree file's content (XML or YAML) into a Document. Includes are not resolved."""
    fmt = format or detect_format(data, path)
    if fmt not in ("xml", "yaml"):
        raise ValueError(f"unknown tree format {fmt!r} (expected 'xml' or 'yaml')")
    _note(data, path, fmt)
    _deep_enough()
    if fmt == "xml":
        return xml_format.parse(data, path=path)
    from . import yaml as yaml_format
    return yaml_format.parse(data, path=path)


def parse_with_shapes(data: str | bytes, *, path: str | None = None,
                      format: str | None = None) -> tuple[Document, list | None]:
    """`parse`, plus the node shapes for a quick schema check when the reader collects them
    (XML: `formats.xml.parse_with_shapes`), else None."""
    fmt = format or detect_format(data, path)
    if fmt == "xml":
        _note(data, path, fmt)
        _deep_enough()
        return xml_format.parse_with_shapes(data, path=path)
    return parse(data, path=path, format=fmt), None


def dumps(doc: Document, format: str) -> str:
    """The document as XML or YAML text."""
    _deep_enough()
    if format == "xml":
        return xml_format.dumps(doc)
    if format == "yaml":
        from . import yaml as yaml_format
        return yaml_format.dumps(doc)
    raise ValueError(f"unknown tree format {format!r} (expected 'xml' or 'yaml')")


_NOT_MODEL = frozenset(("loc", "attr_locs", "comments", "path", "source_format"))


def canonical(obj):
    """A location-free plain form of a model object (Document, TreeSpec, NodeSpec...), for comparing models.

    Two files that say the same thing (an XML file and its YAML conversion) have equal canonical forms.
    """
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: canonical(getattr(obj, f.name)) for f in dataclasses.fields(obj) if f.name not in _NOT_MODEL}
    if isinstance(obj, dict):
        return {k: canonical(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [canonical(v) for v in obj]
    return obj


def read_file(path: str, loc: SourceLoc | None = None, what: str = "tree file") -> bytes:
    """Read a file, refusing non-regular and oversized files before reading them. Raises LoadError."""
    return confine.read_regular(path, loc, what, limits.MAX_FILE_BYTES,
                                too_large=lambda size: limits.size_error(size, path))


def _include_target(inc: IncludeSpec, including: str) -> str:
    if os.path.isabs(inc.path):
        return os.path.normpath(inc.path)
    return os.path.normpath(os.path.join(os.path.dirname(including), inc.path))


def load_file(path: str, *, resolve_includes: bool = True,
              include_roots: Sequence[str | os.PathLike[str]] = ()) -> Document:
    """Read and parse a tree file; with `resolve_includes`, merge in the trees and models of its includes.

    Only files inside the include roots are read: the folder of `path`, and `include_roots`
    (see `bt_interp.core.confine`); `path` itself must resolve inside them too (a symlink out of
    the folder is refused).  Raises LoadError carrying every problem found in the file and
    the files it includes.
    """
    return _load_file(path, resolve_includes, False, include_roots)[0]


def load_file_with_shapes(path: str, *, include_roots: Sequence[str | os.PathLike[str]] = ()
                          ) -> tuple[Document, list | None]:
    """`load_file` (includes resolved), plus the node shapes of all its files for a quick schema
    check when every file's reader collects them (see `parse_with_shapes`), else None."""
    return _load_file(path, True, True, include_roots)


def _load_file(path: str, resolve_includes: bool, want_shapes: bool,
               include_roots: Sequence[str | os.PathLike[str]]) -> tuple[Document, list | None]:
    path = os.fspath(path)
    roots = confine.roots_for(path, include_roots)
    real = confine.resolve(path, roots, None, "tree file")
    raw = read_file(path)
    if want_shapes:
        doc, shapes = parse_with_shapes(raw, path=path)
    else:
        doc, shapes = parse(raw, path=path), None
    if resolve_includes and doc.includes:
        diags: list[Diagnostic] = []
        loaded = {real}
        shapes = _resolve(doc, doc, path, [real], [path], loaded, diags, shapes, roots)
        if diags:
            raise LoadError(diags)
    return doc, shapes


def _resolve(top: Document, doc: Document, doc_path: str, chain_real: list[str], chain_shown: list[str],
             loaded: set[str], diags: list[Diagnostic], shapes: list | None, roots: Sequence[str]
             ) -> list | None:
    """Merge the includes of `doc` into `top`.  `shapes`, when given, is extended with the
    included files' node shapes; returned, or None once an included file has none."""
    for inc in doc.includes:
        if not inc.path:
            continue  # already reported by the parser
        if inc.ros_pkg is not None:
            diags.append(Diagnostic(
                f"<include ros_pkg=\"{inc.ros_pkg}\"> is not supported (ROS package paths cannot be resolved here)",
                inc.loc, hint="use a path relative to this file", code="include-unsupported"))
            continue
        target = _include_target(inc, doc_path)
        try:
            real = confine.resolve(target, roots, inc.loc, "included file", shown=inc.path)
        except LoadError as exc:
            diags.extend(exc.diagnostics)
            continue
        if real in chain_real:
            cycle = " -> ".join(chain_shown + [target])
            diags.append(Diagnostic(f"include cycle: {cycle}", inc.loc,
                                    hint="a file must not include itself, directly or through other files",
                                    code="include-cycle"))
            continue
        if real in loaded:
            continue  # included twice (diamond): its trees are already merged
        if len(chain_real) >= limits.MAX_INCLUDE_DEPTH:
            diags.append(Diagnostic(f"includes are nested more than {limits.MAX_INCLUDE_DEPTH} levels deep",
                                    inc.loc, code="include-depth"))
            continue
        if not os.path.exists(real):
            shown = inc.path if target == inc.path else f"{inc.path} (looked for {target})"
            hint = ("absolute include paths only work on the machine they were written on; "
                    "use a path relative to this file") if os.path.isabs(inc.path) else \
                "include paths are relative to the including file"
            diags.append(Diagnostic(f"included file not found: {shown}", inc.loc, hint=hint,
                                    code="include-not-found"))
            continue
        loaded.add(real)
        try:
            raw = read_file(target, inc.loc, "included file")
            fmt = detect_format(raw, target)
            if not recognised(raw, fmt):
                kind = "an XML tree file (no <root> element)" if fmt == "xml" else \
                    "a YAML tree file (no top-level trees: key)"
                diags.append(Diagnostic(f"included file {inc.path} is not {kind}", inc.loc,
                                        hint="an include names another tree file; its content is not shown",
                                        code="not-a-tree-file"))
                continue
            if shapes is None:
                sub = parse(raw, path=target, format=fmt)
            else:
                sub, sub_shapes = parse_with_shapes(raw, path=target, format=fmt)
                if sub_shapes is None:
                    shapes = None
                else:
                    shapes.extend(sub_shapes)
        except LoadError as exc:
            diags.extend(exc.diagnostics)
            continue
        for tid, tree in sub.trees.items():
            if tid in top.trees:
                first = top.trees[tid].loc
                diags.append(Diagnostic(
                    f"tree '{tid}' from {target} is already defined at {first.format()}", tree.loc,
                    hint="tree IDs must be unique across a file and its includes", code="duplicate-tree"))
            else:
                top.trees[tid] = tree
        for mid, model in sub.models.items():
            top.models.setdefault(mid, model)
        if sub.includes:
            shapes = _resolve(top, sub, target, chain_real + [real], chain_shown + [target], loaded, diags,
                              shapes, roots)
    return shapes


__all__ = ["parse", "parse_with_shapes", "load_file", "load_file_with_shapes", "dumps", "canonical", "detect_format",
           "read_file", "recognised", "XML_EXTENSIONS", "YAML_EXTENSIONS", "TREE_EXTENSIONS"]
