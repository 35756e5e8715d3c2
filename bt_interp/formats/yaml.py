"""The YAML tree format: the same model as BT.CPP XML, written for people.

    btcpp_format: 4
    main_tree: Dive
    trees:
      Dive:
        ReactiveSequence:
          - IsSafe
          - GoToDepth: {depth: 5, tolerance: 0.5}
          - SubTree: {ID: Survey, target: "{wp}"}

A node is its ID alone, or a one-key mapping `ID: body`; the body is empty,
the list of children, or the attributes (ports, `name`, `_skipIf`...,
`children`).  The explicit XML forms map one to one: `<Action ID="GoTo"/>` is
`Action: {ID: GoTo}` and `<SubTree ID="X"/>` is `SubTree: {ID: X}`.  The full
reference is docs/yaml-format.md; the structure is schemas/tree.schema.json.

Reading never constructs Python objects from the YAML: it walks libyaml's event
stream once, iteratively, keeping every scalar as the text written (so
`depth: 5.0` is the port value "5.0", exactly as in XML) and the line and
column of every key and value.  Anchors, aliases and tags are refused (no
alias bombs, no object construction), nesting is capped, and the schema is
checked on the data as written, so mistakes are reported at their line.
"""

from __future__ import annotations

import json
import re
from typing import Any, Sequence

import yaml as _pyyaml

from ..core.errors import Diagnostic, LoadError
from ..core.model import (CONDITION_ATTRS, Document, IncludeSpec, NodeModel, NodeSpec, PortModel, SourceLoc,
                          TreeSpec)
from .limits import (MAX_DEPTH, MAX_YAML_NESTING, MAX_YAML_VALUES, count_error, decode_source, depth_error,
                     tree_depth_diagnostics)
from .data import model_to_data, node_to_data, to_data  # noqa: F401 - model_to_data: still importable from here
from .xml import EXPLICIT_KINDS, own_trees

_Loader = getattr(_pyyaml, "CSafeLoader", None) or _pyyaml.SafeLoader
_CONDITIONS = frozenset(CONDITION_ATTRS)
_NULLS = frozenset(("", "~", "null", "Null", "NULL"))
_STR_TAGS = frozenset((None, "!", "tag:yaml.org,2002:str"))
_DIRECTIONS = ("input", "output", "inout")


# -- reading: events -> data + marks --------------------------------------------------------------
class _Marks:
    """Line/column of every key and value of the data read, by container identity."""

    def __init__(self) -> None:
        self.by_id: dict[int, Any] = {}  # id(dict) -> {key: (kline, kcol, vline, vcol)}; id(list) -> [(l, c)]
        self.keep: list[Any] = []  # keeps containers alive so their ids stay unique

    def add(self, container: Any, marks: Any) -> None:
        self.by_id[id(container)] = marks
        self.keep.append(container)

    def locate(self, root: Any, root_mark: tuple[int, int], path: Sequence[Any], on_key: bool) -> tuple[int, int]:
        cur = root
        line, col = root_mark
        for i, p in enumerate(path):
            marks = self.by_id.get(id(cur))
            if marks is None:
                break
            if isinstance(cur, dict):
                if p not in marks:
                    break
                kl, kc, vl, vc = marks[p]
                last = i == len(path) - 1
                line, col = (kl, kc) if (last and on_key) else (vl, vc)
                cur = cur[p]
            elif isinstance(cur, list):
                if not isinstance(p, int) or not 0 <= p < len(marks):
                    break
                line, col = marks[p]
                cur = cur[p]
            else:
                break
        return line, col

    def key_mark(self, container: dict[str, Any], key: str) -> tuple[int, int]:
        m = self.by_id[id(container)][key]
        return m[0], m[1]

    def value_mark(self, container: Any, key: Any) -> tuple[int, int]:
        m = self.by_id[id(container)][key]
        return (m[2], m[3]) if isinstance(container, dict) else m


class _Refused(Exception):
    def __init__(self, diag: Diagnostic):
        super().__init__(diag.message)
        self.diag = diag


def _events_to_data(text: str, path: str | None, diags: list[Diagnostic]) -> tuple[Any, _Marks, tuple[int, int]]:
    loc_text = None if path else text

    def loc(mark: Any) -> SourceLoc:
        return SourceLoc(path, mark.line + 1, mark.column + 1, loc_text)

    marks = _Marks()
    # each frame: [container, marks_of_container, pending_key, pending_key_mark]
    stack: list[list[Any]] = []
    root: Any = None
    root_mark = (1, 1)
    documents = 0
    E = _pyyaml.events
    ev: Any  # one of the event classes, told apart by `type(ev) is` (faster than isinstance)
    values = 0
    for ev in _pyyaml.parse(text, Loader=_Loader):
        cls = type(ev)
        if cls is E.ScalarEvent or cls is E.MappingStartEvent or cls is E.SequenceStartEvent:
            values += 1
            if values > MAX_YAML_VALUES:
                raise _Refused(count_error(loc(ev.start_mark), "YAML values (scalars, lists, mappings)",
                                           MAX_YAML_VALUES))
            if ev.anchor is not None:
                raise _Refused(Diagnostic(f"YAML anchors (&{ev.anchor}) are not allowed in tree files", loc(ev.start_mark),
                                          hint="write the node out again, or make it a SubTree and use it twice",
                                          code="yaml-alias"))
            if ev.tag not in _STR_TAGS and not (cls is not E.ScalarEvent and ev.tag in (
                    "tag:yaml.org,2002:map", "tag:yaml.org,2002:seq")):
                raise _Refused(Diagnostic(f"YAML tags ({ev.tag}) are not allowed in tree files", loc(ev.start_mark),
                                          hint="tree files hold plain text, lists and mappings", code="yaml-tag"))
            mark = (ev.start_mark.line + 1, ev.start_mark.column + 1)
            if cls is E.ScalarEvent:
                value: Any = None if (not ev.style and ev.value in _NULLS) else ev.value
            elif cls is E.MappingStartEvent:
                value = {}
                marks.add(value, {})
            else:
                value = []
                marks.add(value, [])
            if not stack:
                root = value
                root_mark = mark
            else:
                frame = stack[-1]
                container = frame[0]
                if type(container) is list:
                    container.append(value)
                    frame[1].append(mark)
                elif frame[2] is _NO_KEY:
                    # this is a key
                    if cls is not E.ScalarEvent:
                        raise _Refused(Diagnostic("mapping keys must be plain text", loc(ev.start_mark),
                                                  code="yaml-key"))
                    key = "" if value is None else value
                    frame[2] = key
                    frame[3] = mark
                else:
                    key = frame[2]
                    if key in container:
                        kl, kc = frame[3]
                        first = frame[1][key]
                        diags.append(Diagnostic(f"duplicate key '{key}' (first at line {first[0]})",
                                                SourceLoc(path, kl, kc, loc_text),
                                                hint="each key may appear once in a mapping", code="yaml-duplicate"))
                    else:
                        container[key] = value
                        frame[1][key] = (frame[3][0], frame[3][1], mark[0], mark[1])
                    frame[2] = _NO_KEY
            if cls is not E.ScalarEvent:
                if len(stack) >= MAX_YAML_NESTING:
                    raise _Refused(depth_error(loc(ev.start_mark), "mappings and lists", MAX_YAML_NESTING))
                stack.append([value, marks.by_id[id(value)], _NO_KEY, None])
        elif cls is E.MappingEndEvent or cls is E.SequenceEndEvent:
            stack.pop()
        elif cls is E.AliasEvent:
            raise _Refused(Diagnostic(f"YAML aliases (*{ev.anchor}) are not allowed in tree files", loc(ev.start_mark),
                                      hint="write the node out again, or make it a SubTree and use it twice",
                                      code="yaml-alias"))
        elif cls is E.DocumentStartEvent:
            documents += 1
            if documents > 1:
                raise _Refused(Diagnostic("a tree file holds one YAML document, found a second", loc(ev.start_mark),
                                          hint="remove the '---' line, or split the file", code="yaml-documents"))
    return root, marks, root_mark


_NO_KEY = object()


def _yaml_error_diag(exc: _pyyaml.YAMLError, path: str | None, text: str) -> Diagnostic:
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    loc_text = None if path else text
    if isinstance(exc, _pyyaml.reader.ReaderError):
        line = text.count("\n", 0, exc.position) + 1
        col = exc.position - (text.rfind("\n", 0, exc.position) + 1) + 1
        return Diagnostic(f"YAML cannot contain the character {exc.character!r}", SourceLoc(path, line, col, loc_text),
                          hint="tree files are printable UTF-8 text", code="yaml-syntax")
    problem = getattr(exc, "problem", None) or str(exc)
    if "maximum nesting depth" in problem and mark is not None:  # libyaml's own limit
        return depth_error(SourceLoc(path, mark.line + 1, mark.column + 1, loc_text), "mappings and lists", MAX_YAML_NESTING)
    context = getattr(exc, "context", None)
    msg = f"malformed YAML: {problem}" + (f" ({context})" if context else "")
    hint = None
    if "mapping values are not allowed" in problem:
        hint = "a value containing ': ' must be quoted; or check the indentation of the line above"
    elif "found character '\\t'" in problem or "\\t" in problem:
        hint = "indent YAML with spaces, not tabs"
    elif "could not find expected ':'" in problem:
        hint = "a key needs ': ' after it; text with '{', '[' or '#' must be quoted"
    context_mark = getattr(exc, "context_mark", None)
    if context == "while scanning a quoted scalar" and context_mark is not None:
        # the scanner stops where the file (or the document) ends: the quote that opened it is the place
        quote = text.splitlines()[context_mark.line][context_mark.column:context_mark.column + 1] \
            if context_mark.line < len(text.splitlines()) else '"'
        return Diagnostic("malformed YAML: this quoted value has no closing quote",
                          SourceLoc(path, context_mark.line + 1, context_mark.column + 1, loc_text),
                          f"close it with {quote or chr(34)} where the value ends", code="yaml-syntax")
    if mark is None:
        return Diagnostic(msg, SourceLoc(path, 1, 1, loc_text), hint, code="yaml-syntax")
    return Diagnostic(msg, SourceLoc(path, mark.line + 1, mark.column + 1, loc_text), hint, code="yaml-syntax")


# -- data -> model ----------------------------------------------------------------------------
class _Builder:
    def __init__(self, data: dict[str, Any], marks: _Marks, path: str | None, text: str):
        self.data = data
        self.marks = marks
        self.path = path
        self.loc_text = None if path else text
        self.lines = text.splitlines()
        self.diags: list[Diagnostic] = []

    def loc(self, lc: tuple[int, int]) -> SourceLoc:
        return SourceLoc(self.path, lc[0], lc[1], self.loc_text)

    def header_comments(self) -> list[str]:
        """The comment lines at the top of the file (before its first key), as one comment;
        the line `dumps` writes first is not the file's own."""
        lines: list[str] = []
        for raw in self.lines:
            s = raw.strip()
            if not s:
                if lines:
                    break
                continue
            if not s.startswith("#"):
                break
            lines.append(raw.lstrip()[1:])
        if lines and "#" + lines[0].rstrip() == YAML_HEADER:
            lines = lines[1:]
        return ["\n".join(lines)] if lines else []

    def comments_above(self, line: int) -> list[str]:
        out = []
        i = line - 2
        while i >= 0:
            s = self.lines[i].lstrip()
            if not s.startswith("#"):
                break
            out.append(s[1:])
            i -= 1
        out.reverse()
        return out

    def build(self) -> Document:
        data = self.data
        doc = Document(path=self.path, source_format="yaml", loc=SourceLoc(self.path, 1, 1, self.loc_text))
        doc.comments = self.header_comments()
        doc.format_version = data.get("btcpp_format")
        if doc.format_version is not None and str(doc.format_version).strip() != "4":
            # formats.v3 reports it, as it does BTCPP_format="3" in XML: at the value
            doc.loc = self.loc(self.marks.value_mark(data, "btcpp_format"))
        doc.main_tree = data.get("main_tree")
        doc.meta = dict(data.get("meta") or {})
        for i, inc in enumerate(data.get("includes") or []):
            loc = self.loc(self.marks.value_mark(data["includes"], i))
            if isinstance(inc, str):
                doc.includes.append(IncludeSpec(inc, loc))
            else:
                doc.includes.append(IncludeSpec(inc["path"], loc, inc.get("ros_pkg")))
        trees = data.get("trees") or {}
        for tid, tdata in trees.items():
            kl = self.marks.key_mark(trees, tid)
            tloc = self.loc(kl)
            meta = {k: v for k, v in tdata.items() if k.startswith("_")}
            roots = [k for k in tdata if not k.startswith("_")]
            tree = TreeSpec(id=tid, root=None, loc=tloc, meta=meta, comments=self.comments_above(kl[0]))
            if not roots:
                self.diags.append(Diagnostic(f"tree '{tid}' has no root node", tloc,
                                             hint="a tree is its root node: `MyTree: {Sequence: [...]}`",
                                             code="tree-roots"))
            elif len(roots) > 1:
                self.diags.append(Diagnostic(
                    f"tree '{tid}' has more than one root node: {', '.join(roots)}",
                    self.loc(self.marks.key_mark(tdata, roots[1])),
                    hint="a tree has exactly one root: put the nodes in a Sequence (or another control)",
                    code="tree-roots"))
            if roots:
                tree.root = self.node_from_pair(tdata, roots[0])
            doc.trees[tid] = tree
        models = data.get("models") or {}
        for mid, mdata in models.items():
            mloc = self.loc(self.marks.key_mark(models, mid))
            ports = []
            for pname, pspec in (mdata.get("ports") or {}).items():
                if isinstance(pspec, str):
                    ports.append(PortModel(pname, pspec))
                else:
                    ports.append(PortModel(pname, pspec.get("direction", "input"), pspec.get("type"),
                                           pspec.get("default"), pspec.get("description")))
            doc.models[mid] = NodeModel(mid, mdata["kind"], ports, mdata.get("description"), mloc,
                                        dict(mdata.get("meta") or {}))
        return doc

    def node_from_item(self, lst: list[Any], index: int) -> NodeSpec:
        item = lst[index]
        if isinstance(item, str):
            lc = self.marks.value_mark(lst, index)
            loc = self.loc(lc)
            return NodeSpec(id=item, loc=loc, comments=self.comments_above(lc[0]))
        key = next(iter(item))
        return self.node_from_pair(item, key)

    def node_from_pair(self, container: dict[str, Any], key: str) -> NodeSpec:
        kl = self.marks.key_mark(container, key)
        loc = self.loc(kl)
        body = container[key]
        node = NodeSpec(id=key, loc=loc, comments=self.comments_above(kl[0]))
        children_list = None
        if isinstance(body, list):
            children_list = body
        elif isinstance(body, dict):
            for k, v in body.items():
                node.attr_locs[k] = self.loc(self.marks.value_mark(body, k))
                if k == "children":
                    children_list = v
                elif k == "ID":
                    if key in EXPLICIT_KINDS:
                        node.kind_hint = key
                        node.id = v
                    else:
                        node.ref = v
                elif k == "name":
                    node.name = v
                elif k.startswith("_"):
                    v = "" if v is None else v
                    if k in _CONDITIONS:
                        node.conditions[k] = v
                    else:
                        node.meta[k] = v
                else:
                    node.ports[k] = "" if v is None else v
        if children_list:
            node.children = [self.node_from_item(children_list, i) for i in range(len(children_list))]
        return node


def parse(data: str | bytes, *, path: str | None = None) -> Document:
    """Parse a YAML tree file into a Document (includes recorded, not resolved). Raises LoadError."""
    from .schema import check_data

    text = decode_source(data, path)
    diags: list[Diagnostic] = []
    try:
        raw, marks, root_mark = _events_to_data(text, path, diags)
    except _Refused as exc:
        raise LoadError(diags + [exc.diag]) from None
    except _pyyaml.YAMLError as exc:
        raise LoadError(diags + [_yaml_error_diag(exc, path, text)]) from None
    except RecursionError:  # pragma: no cover - the depth limit comes first
        raise LoadError([depth_error(SourceLoc(path, 1, 1), "mappings and lists", MAX_YAML_NESTING)]) from None
    loc_text = None if path else text
    if raw is None:
        raise LoadError(diags + [Diagnostic("file is empty", SourceLoc(path, 1, 1, loc_text),
                                            hint="a YAML tree file has a `trees:` mapping", code="empty")])
    if not isinstance(raw, dict):
        raise LoadError(diags + [Diagnostic(f"a YAML tree file is a mapping (with `trees:`), not {_kind(raw)}",
                                            SourceLoc(path, root_mark[0], root_mark[1], loc_text),
                                            hint="see docs/yaml-format.md", code="schema")])

    def locate(p: Sequence[Any], on_key: bool) -> SourceLoc:
        line, col = marks.locate(raw, root_mark, p, on_key)
        return SourceLoc(path, line, col, loc_text)

    diags.extend(check_data(raw, locate))
    if diags:
        diags.sort(key=lambda d: (d.loc.line, d.loc.col) if d.loc else (0, 0))
        raise LoadError(diags)
    builder = _Builder(raw, marks, path, text)
    doc = builder.build()
    if builder.diags:
        raise LoadError(builder.diags)
    deep = tree_depth_diagnostics(doc)  # the node depth, as XML counts it
    if deep:
        raise LoadError(deep)
    return doc


def _kind(value: Any) -> str:
    return "a list" if isinstance(value, list) else "a single value"


# -- writing ----------------------------------------------------------------------------------
_PLAIN = re.compile(r"^[A-Za-z0-9_.()+/$][A-Za-z0-9_.()+/$ \-]*$")
_NOT_PLAIN = frozenset(("~", "null", "Null", "NULL", "true", "True", "TRUE", "false", "False", "FALSE",
                        "yes", "Yes", "YES", "no", "No", "NO", "on", "On", "ON", "off", "Off", "OFF"))


def _scalar(value: str | None) -> str:
    """A YAML scalar that reads back as exactly `value` (text as written)."""
    if value is None:
        return "null"
    if _PLAIN.fullmatch(value) and not value.endswith(" ") and value not in _NOT_PLAIN:
        # booleans/null words are quoted only for readers' sake; our reader keeps them as text anyway
        return value
    return json.dumps(value, ensure_ascii=False)


def _key(value: str) -> str:
    return _scalar(value)


def _flow_map(body: dict[str, Any]) -> str:
    return "{" + ", ".join(f"{_key(k)}: {_scalar(v)}" for k, v in body.items()) + "}"


def _comment_lines(comments: Sequence[str], indent: str, out: list[str]) -> None:
    for c in comments:
        for line in c.splitlines() or [""]:
            out.append(f"{indent}#{line}" if line.startswith(" ") else f"{indent}# {line}" if line else f"{indent}#")


def _write_node_value(node: NodeSpec, data: Any, indent: str, out: list[str], prefix: str) -> None:
    """Write `data` (the node's data form) as a list item (prefix "- ") or a mapping entry (prefix "")."""
    _comment_lines(node.comments, indent, out)
    if isinstance(data, str):
        out.append(f"{indent}{prefix}{_key(data)}" + (": null" if not prefix else ""))
        return
    (key, body), = data.items()
    head = f"{indent}{prefix}{_key(key)}:"
    inner = indent + ("    " if prefix else "  ")  # deeper than the key, which follows "- " in a list
    if body is None:
        out.append(head + " null")
        return
    if isinstance(body, list):
        out.append(head)
        for child, cdata in zip(node.children, body):
            _write_node_value(child, cdata, inner, out, "- ")
        return
    attrs = {k: v for k, v in body.items() if k != "children"}
    kids = body.get("children")
    if not kids:
        line = head + " " + _flow_map(attrs)
        if len(line) <= 100 and "\n" not in line:
            out.append(line)
            return
    out.append(head)
    for k, v in attrs.items():
        out.append(f"{inner}{_key(k)}: {_scalar(v)}")
    if kids:
        out.append(f"{inner}children:")
        for child, cdata in zip(node.children, kids):
            _write_node_value(child, cdata, inner + "  ", out, "- ")


def _write_plain(value: Any, indent: str, out: list[str]) -> None:
    """Generic block YAML for the non-tree parts (models, meta, includes)."""
    if isinstance(value, dict):
        for k, v in value.items():
            if isinstance(v, dict) and v:
                flow = f"{indent}{_key(k)}: {_flow_map(v)}" if all(not isinstance(x, (dict, list)) for x in v.values()) else None
                if flow is not None and len(flow) <= 100:
                    out.append(flow)
                else:
                    out.append(f"{indent}{_key(k)}:")
                    _write_plain(v, indent + "  ", out)
            elif isinstance(v, list) and v:
                out.append(f"{indent}{_key(k)}:")
                _write_plain(v, indent + "  ", out)
            elif isinstance(v, dict):
                out.append(f"{indent}{_key(k)}: {{}}")
            elif isinstance(v, list):
                out.append(f"{indent}{_key(k)}: []")
            else:
                out.append(f"{indent}{_key(k)}: {_scalar(v)}")
    elif isinstance(value, list):
        for v in value:
            if isinstance(v, dict):
                out.append(f"{indent}- {_flow_map(v)}")
            else:
                out.append(f"{indent}- {_scalar(v)}")


#: the first line `dumps` writes (not a comment of the file's own: not read back as one)
YAML_HEADER = "# Behaviour tree (bt_interp YAML form of BT.CPP v4; see docs/yaml-format.md)"


def dumps(doc: Document) -> str:
    """The document as YAML (trees and models of its own file; includes stay includes)."""
    data = to_data(doc, own_only=True)
    out = [YAML_HEADER]
    for c in doc.comments:
        _comment_lines([c], "", out)
    head = {k: data[k] for k in ("btcpp_format", "main_tree", "includes", "meta") if k in data}
    _write_plain(head, "", out)
    trees = own_trees(doc)
    if not trees:
        out.append("trees: {}")
    else:
        out.append("trees:")
    for tree in trees:
        _comment_lines(tree.comments, "  ", out)
        out.append(f"  {_key(tree.id)}:")
        for k, v in tree.meta.items():
            out.append(f"    {_key(k)}: {_scalar(v)}")
        if tree.root is not None:
            _write_node_value(tree.root, node_to_data(tree.root), "    ", out, "")
    if "models" in data:
        out.append("models:")
        _write_plain(data["models"], "  ", out)
    return "\n".join(out) + "\n"


__all__ = ["parse", "dumps", "to_data", "node_to_data", "model_to_data"]
