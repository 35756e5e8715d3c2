"""Inert, parsed trees: the one model behind both file formats.

XML and YAML both parse into a `Document`; every stage after parsing (schema
and semantic checks, building, rendering, conversion) reads only this model.
Nothing here ticks or knows about the registry.  Every node carries the
`SourceLoc` it came from, so any later stage can report `file:line:col`.

Conventions (shared by the XML and YAML readers and writers):

* `NodeSpec.id` is the node type ID as BT.CPP spells it (`Sequence`, `GoTo`,
  `SubTree`).  The explicit XML form `<Action ID="GoTo"/>` is normalised to
  `id="GoTo"` with `kind_hint="Action"`.
* `NodeSpec.ports` holds every attribute that is a port value or a SubTree
  remapping, as the raw string from the file (`"{target}"`, `"5.0"`).
* `NodeSpec.ref` is the referenced tree ID of a `SubTree` (its `ID` attribute).
* `NodeSpec.conditions` holds the scripted pre/post-condition attributes
  (`_skipIf`, `_failureIf`, `_successIf`, `_while`, `_onSuccess`,
  `_onFailure`, `_onHalted`, `_post`).
* `NodeSpec.meta` holds every other underscore attribute (`_uid`,
  `_fullpath`, `_description`, `_autoremap`, Groot2 UI attributes): kept for
  round trips, never an error.

Nodes read from XML carry their location as a byte offset into their file's
source (`_off`, `_src`): `NodeSpec.loc` and `NodeSpec.attr_locs` are made from
it the first time they are read (most never are), and are then ordinary
attributes.  Nodes made any other way have them from the start.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from typing import Iterator

CONDITION_ATTRS = ("_skipIf", "_failureIf", "_successIf", "_while",
                   "_onSuccess", "_onFailure", "_onHalted", "_post")


@dataclass(eq=True, unsafe_hash=True, slots=True)
class SourceLoc:
    """Where something came from: file (None for text input), 1-based line and column.

    Treat it as immutable (it is hashable).  It is not `frozen` only because a frozen
    dataclass cannot be made fast: the XML reader makes one per element, and slots make
    that (and every object holding locations) cheaper.
    """

    file: str | None
    line: int = 0
    col: int = 0
    #: the source text, for inputs that have no file (so errors can still show the line)
    text: str | None = field(default=None, compare=False, repr=False)

    def format(self) -> str:
        name = self.file or "<string>"
        if self.line:
            return f"{name}:{self.line}:{self.col or 1}"
        return name

    def source_lines(self) -> list[str] | None:
        if self.text is not None:
            return _split_text(self.text)
        if self.file and self.file in _EXCERPTS_ALLOWED:
            return _read_lines(self.file)
        return None


#: files whose lines may be quoted under an error: the readers add each file they recognised
#: as one of the kind they expected (a tree, scenario or plan file); any other file (a secret a
#: tree tried to include, a binary) is never quoted (see `bt_interp.core.confine`)
_EXCERPTS_ALLOWED: set[str] = set()


def allow_excerpts(path: str | None) -> None:
    """Let errors located in `path` quote its lines (the reader recognised the file's format)."""
    if path:
        _EXCERPTS_ALLOWED.add(path)


@lru_cache(maxsize=8)
def _split_text(text: str) -> list[str]:
    # every diagnostic of a text input asks for its lines: split once (a str caches its hash)
    return text.splitlines()


@lru_cache(maxsize=64)
def _read_lines(path: str) -> list[str] | None:
    import os
    import stat
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError:
        return None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            return None
        with os.fdopen(fd, "rb") as fh:
            fd = -1
            data = fh.read(8 * 1024 * 1024)
        return data.decode("utf-8", errors="replace").splitlines()
    except OSError:
        return None
    finally:
        if fd >= 0:
            os.close(fd)


@dataclass
class NodeSpec:
    """One node instance in a parsed tree."""

    id: str
    loc: SourceLoc
    name: str | None = None
    ports: dict[str, str] = field(default_factory=dict)
    children: list["NodeSpec"] = field(default_factory=list)
    ref: str | None = None
    conditions: dict[str, str] = field(default_factory=dict)
    meta: dict[str, str] = field(default_factory=dict)
    kind_hint: str | None = None  # "Action", "Condition", "Control", "Decorator" from the explicit XML form
    #: where each attribute's value starts (for port errors); may be missing for some attributes
    attr_locs: dict[str, SourceLoc] = field(default_factory=dict, compare=False, repr=False)
    #: comments that stood right before this node in the file (kept for round trips); a list when
    #: there are any (the default is an empty tuple, shared: assign a list, do not append to it)
    comments: "list[str] | tuple[str, ...]" = field(default=(), compare=False, repr=False)

    @property
    def display_name(self) -> str:
        return self.name or self.id

    def walk(self) -> Iterator["NodeSpec"]:
        yield self
        for c in self.children:
            yield from c.walk()

    def attr_loc(self, attr: str) -> SourceLoc:
        return self.attr_locs.get(attr, self.loc)


class _LazyLoc:
    """`NodeSpec.loc` of a node whose reader left it to be computed: the XML reader gives each
    node only `_src` (its file's source) and `_off` (the byte offset of its start tag), and the
    SourceLoc is made the first time anyone reads it."""

    def __get__(self, node: "NodeSpec | None", owner: type | None = None):
        if node is None:
            return self
        d = node.__dict__
        try:
            src, off = d["_src"], d["_off"]
        except KeyError:
            raise AttributeError("loc") from None
        loc = d["loc"] = src.loc_at_byte(off)
        return loc


class _LazyAttrLocs:
    """`NodeSpec.attr_locs` of a node whose reader left it to be computed: the XML reader gives
    each node only `_src` (its file's source, with an `attribute_locations(loc)` method), and
    the mapping is made from the source text the first time anyone reads it."""

    def __get__(self, node: "NodeSpec | None", owner: type | None = None):
        if node is None:
            return self
        d = node.__dict__
        src = d.get("_src")
        locs = src.attribute_locations(node.loc) if src is not None else {}
        d["attr_locs"] = locs
        return locs


# instances that set their own (the dataclass __init__ does) keep theirs
NodeSpec.loc = _LazyLoc()  # type: ignore[assignment]
NodeSpec.attr_locs = _LazyAttrLocs()  # type: ignore[assignment]


@dataclass
class PortModel:
    """A port as declared in a `<TreeNodesModel>` (or a SubTree's model)."""

    name: str
    direction: str = "input"  # "input" | "output" | "inout"
    type: str | None = None
    default: str | None = None
    description: str | None = None


@dataclass
class NodeModel:
    """A node type declared in a `<TreeNodesModel>`: its kind and ports."""

    id: str
    kind: str  # "Action" | "Condition" | "Control" | "Decorator" | "SubTree"
    ports: list[PortModel] = field(default_factory=list)
    description: str | None = None
    loc: SourceLoc | None = None
    meta: dict[str, str] = field(default_factory=dict)


@dataclass
class TreeSpec:
    """One `<BehaviorTree ID="...">`: exactly one root node."""

    id: str
    root: NodeSpec | None
    loc: SourceLoc
    meta: dict[str, str] = field(default_factory=dict)
    comments: list[str] = field(default_factory=list, compare=False, repr=False)


@dataclass
class IncludeSpec:
    path: str
    loc: SourceLoc
    ros_pkg: str | None = None


@dataclass
class Document:
    """A whole tree file (after includes are resolved, `trees` holds the included ones too)."""

    trees: dict[str, TreeSpec] = field(default_factory=dict)
    main_tree: str | None = None
    models: dict[str, NodeModel] = field(default_factory=dict)
    includes: list[IncludeSpec] = field(default_factory=list)
    path: str | None = None
    format_version: str | None = None  # "4", "3", or None when the file does not say
    source_format: str = "xml"  # "xml" | "yaml"
    loc: SourceLoc | None = None
    meta: dict[str, str] = field(default_factory=dict)
    #: the comments at the top of the file, before its first element or key (kept by `convert`)
    comments: list[str] = field(default_factory=list, compare=False, repr=False)

    def main_tree_id(self) -> str | None:
        """BT.CPP's rule: `main_tree_to_execute`, else the only tree, else None; and, for a file
        BT.CPP wrote itself (writeTreeToXML with metadata: Groot2's FULLTREE, a .btlog), which
        names no main tree but marks every tree with its instance path `_fullpath`, the tree whose
        path is empty: the root of the tree BT.CPP was running."""
        if self.main_tree:
            return self.main_tree
        if len(self.trees) == 1:
            return next(iter(self.trees))
        roots = [t.id for t in self.trees.values() if t.meta.get("_fullpath") == ""]
        if len(roots) == 1 and all("_fullpath" in t.meta for t in self.trees.values()):
            return roots[0]
        return None


def child_labels(children: "list[NodeSpec]") -> list[str]:
    """Each child's path segment: its name, else its ID (a SubTree's tree ID); repeats get #1, #2...
    (the runtime tree's node paths, trace paths and drawn paths all name children this way)."""
    labels = [c.name or (c.ref if c.id == "SubTree" and c.ref else c.id) for c in children]
    if len(labels) < 2 or len(set(labels)) == len(labels):
        return labels
    return unique_labels(labels)


def unique_labels(labels: list[str]) -> list[str]:
    """`labels` with each repeated one numbered: a, b, a -> a#1, b, a#2."""
    counts: dict[str, int] = {}
    for lab in labels:
        counts[lab] = counts.get(lab, 0) + 1
    seen: dict[str, int] = {}
    out = []
    for lab in labels:
        if counts[lab] > 1:
            seen[lab] = seen.get(lab, 0) + 1
            out.append(f"{lab}#{seen[lab]}")
        else:
            out.append(lab)
    return out


__all__ = ["allow_excerpts", "SourceLoc", "NodeSpec", "PortModel", "NodeModel", "TreeSpec", "IncludeSpec", "Document",
           "CONDITION_ATTRS", "child_labels", "unique_labels"]
