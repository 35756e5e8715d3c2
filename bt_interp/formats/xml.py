"""BT.CPP v4 XML <-> the inert model.

Reading uses the C expat parser through stdlib ``pyexpat`` with one Python
callback per element: it reports line *and* column for every start tag (lxml
gives lines only, and touching each lxml element from Python costs more than
expat's callback), and it is safe by construction here: any DOCTYPE is refused
before a single entity can be declared (so no entity bombs, no XXE), external
entities are never fetched, and nesting is capped.  Everything structural
that is wrong with a file is collected, so one run reports all of it.

Writing produces what Groot2 saves: ``<root BTCPP_format="4"
main_tree_to_execute=...>``, one ``<BehaviorTree>`` per tree, the compact node
form (``<GoTo/>``) unless the model says the file used the explicit one, and a
``<TreeNodesModel>`` when the document declares node models.
"""

from __future__ import annotations

import dataclasses
import gc
import re
import xml.parsers.expat as expat
from typing import Any, Callable, Iterable, NoReturn

from ..core.errors import Diagnostic, LoadError, did_you_mean
from ..core.model import (CONDITION_ATTRS, Document, IncludeSpec, NodeModel, NodeSpec, PortModel, SourceLoc,
                          TreeSpec)
from .limits import MAX_DEPTH, MAX_FILE_NODES, count_error, decode_source, depth_error

EXPLICIT_KINDS = ("Action", "Condition", "Control", "Decorator")
MODEL_KINDS = EXPLICIT_KINDS + ("SubTree",)
SUBTREE_TAGS = ("SubTree", "SubTreePlus")  # SubTreePlus: v3 (formats.v3.SUBTREE_TAGS); v3.detect reports it
PORT_TAGS = {"input_port": "input", "output_port": "output", "inout_port": "inout",
             "bidirectional_port": "inout"}
TOP_LEVEL = ("BehaviorTree", "TreeNodesModel", "include")
METADATA_PREFIX = "metadata."
_CONDITIONS = frozenset(CONDITION_ATTRS)

# Frame kinds of the element stack
_ROOT, _TREE, _NODE, _MODELS, _MODEL, _PORT, _DESC, _METAFIELDS, _SKIP = range(9)
_BOTTOM = (-1, None)  # what is "above" the document element
_SPECIAL_TAGS = {**{k: 1 for k in EXPLICIT_KINDS}, **{k: 2 for k in SUBTREE_TAGS}}  # 1 explicit, 2 SubTree


class _Abort(Exception):
    """Stops expat at the first fatal problem (DOCTYPE, depth, bad encoding declaration)."""

    def __init__(self, diag: Diagnostic):
        super().__init__(diag.message)
        self.diag = diag


# -- fast construction -------------------------------------------------------------------------
# Building 10,000 NodeSpecs through the dataclass __init__ costs more than parsing the file; the
# instances are made with object.__new__ and attribute stores, which gives equal objects (fields
# with a plain default, such as `ref`, are left to the class attribute unless the element sets
# them).  This is used only while the dataclasses are as below: these fields, no __post_init__,
# SourceLoc not frozen.
_NODE_FIELDS = ("id", "loc", "name", "ports", "children", "ref", "conditions", "meta", "kind_hint",
                "attr_locs", "comments")
_NODE_CLASS_DEFAULTS = ("name", "ref", "kind_hint", "comments")
_LOC_FIELDS = ("file", "line", "col", "text")


def _plain(cls: type, names: tuple[str, ...]) -> bool:
    return (tuple(f.name for f in dataclasses.fields(cls)) == names and not hasattr(cls, "__post_init__")
            and not cls.__dataclass_params__.frozen)  # type: ignore[attr-defined]


_FAST = (_plain(NodeSpec, _NODE_FIELDS) and "__slots__" not in NodeSpec.__dict__
         and all(f in NodeSpec.__dict__ for f in _NODE_CLASS_DEFAULTS + ("attr_locs", "loc"))
         and _plain(SourceLoc, _LOC_FIELDS))
_new = object.__new__


class _Source:
    """The text of one file, shared by the lazily computed attribute locations of its nodes."""

    __slots__ = ("text", "file", "loc_text", "_line_starts", "data", "_byte_line_starts", "_ascii", "_last")

    def __init__(self, text: str, file: str | None):
        self.text = text
        self.file = file
        self.loc_text = None if file else text
        self._line_starts: list[int] | None = None
        self.data = b""  #: the UTF-8 bytes expat read (set by the reader)
        self._byte_line_starts: list[int] | None = None
        self._ascii: bool | None = None
        #: (line start, offset, column) of the last location made: columns on one long line are
        #: counted from there, not from the line's start again (linear, not quadratic, time)
        self._last = (-1, -1, 0)

    def loc_at_byte(self, offset: int) -> SourceLoc:
        """The SourceLoc of a byte offset in `data`, as expat counts it: lines end at LF, CR or
        CR LF, columns count characters from 1."""
        starts = self._byte_line_starts
        if starts is None:
            starts = self._byte_line_starts = [0] + [m.end() for m in _NEWLINES.finditer(self.data)]
        import bisect
        line = bisect.bisect_right(starts, offset)
        start = starts[line - 1]
        if self._ascii is None:
            self._ascii = self.data.isascii()
        if self._ascii:
            col = offset - start + 1
        else:
            last_start, last_off, last_col = self._last
            if last_start == start and last_off <= offset:
                col = last_col + _chars(self.data, last_off, offset)
            else:
                col = _chars(self.data, start, offset) + 1
            self._last = (start, offset, col)
        return SourceLoc(self.file, line, col, self.loc_text)

    def offset(self, line: int, col: int) -> int:
        if self._line_starts is None:
            starts = [0]
            starts.extend(m.end() for m in re.finditer("\n", self.text))
            self._line_starts = starts
        return self._line_starts[line - 1] + col - 1

    def attribute_locations(self, loc: SourceLoc) -> dict[str, SourceLoc]:
        return attribute_locations(self, loc)

    def __reduce__(self) -> tuple[Any, ...]:
        return (_source_from, (self.text, self.file))

    def loc_at(self, offset: int) -> SourceLoc:
        if self._line_starts is None:
            self.offset(1, 1)
        assert self._line_starts is not None  # offset() computed them
        import bisect
        line = bisect.bisect_right(self._line_starts, offset)
        return SourceLoc(self.file, line, offset - self._line_starts[line - 1] + 1, self.loc_text)


def _chars(data: bytes, start: int, end: int) -> int:
    """How many characters the UTF-8 bytes data[start:end] hold (both offsets are tag starts,
    so character boundaries)."""
    return len(data[start:end].decode("utf-8", errors="replace"))


def _source_from(text: str, file: str | None) -> _Source:
    src = _Source(text, file)
    src.data = text.encode("utf-8")
    return src


_NEWLINES = re.compile(rb"\r\n|\r|\n")
_ATTR_RE = re.compile(r"""\s*([^\s=/>]+)\s*=\s*(?:"([^"]*)"|'([^']*)')""")
_TAG_NAME_RE = re.compile(r"<[^\s/>]+")


def attribute_locations(source: _Source, loc: SourceLoc) -> dict[str, SourceLoc]:
    """Where each attribute value of the start tag at `loc` begins (the first character inside the quotes)."""
    text = source.text
    try:
        pos = source.offset(loc.line, loc.col)
    except IndexError:
        return {}
    m = _TAG_NAME_RE.match(text, pos)
    if not m:
        return {}
    pos = m.end()
    out: dict[str, SourceLoc] = {}
    while True:
        m = _ATTR_RE.match(text, pos)
        if not m:
            break
        value_start = m.start(2) if m.group(2) is not None else m.start(3)
        out[m.group(1)] = source.loc_at(value_start)
        pos = m.end()
    return out


# -- reading -----------------------------------------------------------------------------------
class NodeIndex:
    """What the reader learnt about a document's nodes while reading them, so that the rules
    (`rules.check_document`) need not walk its trees again: the nodes grouped by shape, and each
    tree's size, depth and SubTree nodes.  It describes the document as read: whoever changes
    the document must not pass it on (`parse_with_shapes` hands it out on its shapes list only)."""

    __slots__ = ("groups", "trees")

    def __init__(self) -> None:
        #: the nodes of each shape (`parse_with_shapes`; leaves and nodes with children apart), in
        #: the order their elements end; the first of each is the shape's node in `shapes`
        self.groups: list[list[NodeSpec]] = []
        #: per tree, in file order: (the tree, its root's byte offset, its nodes, its depth in
        #: levels, its SubTree nodes with the level each stands at, the root being level 1)
        self.trees: list[tuple[TreeSpec, int, int, int, list[tuple[NodeSpec, int]]]] = []


class Shapes(list):  # type: ignore[type-arg]
    """`parse_with_shapes`' list of shape nodes; `node_index` is the reader's `NodeIndex` of the document
    (None when the reader made none)."""

    node_index: "NodeIndex | None" = None


_XMLDECL_ENC = re.compile(r"""^\s*<\?xml[^>]*?encoding\s*=\s*["']([^"']*)["']""")


class _Reader:
    def __init__(self, text: str, path: str | None, want_shapes: bool = False):
        self.want_shapes = want_shapes
        #: with want_shapes: one node of each shape (see `parse_with_shapes`), and the node index
        self.shapes = Shapes()
        if want_shapes and _FAST:
            self.shapes.node_index = NodeIndex()
        self.text = text
        self.path = path
        self.src = _Source(text, path)
        self.diags: list[Diagnostic] = []
        self.doc = Document(path=path, source_format="xml")
        #: the open elements: (kind, object) and, for nodes, (NODE, node, shape key or None);
        #: at the bottom, what is "above" the document element
        self.stack: list[tuple[Any, ...]] = [_BOTTOM]
        #: comments since the last start or end tag (one list, emptied in place)
        self.pending_comments: list[str] = []
        self.chars: list[str] = []
        self.seen_models_block = False
        self.unnamed_trees: list[TreeSpec] = []
        self.tree_count = 0
        self.root_seen = False
        #: (copy, first) of each <BehaviorTree> that repeats an ID as BT.CPP writes SubTree instances
        self.instance_copies: list[tuple[TreeSpec, TreeSpec]] = []

    def loc(self, line: int, col: int) -> SourceLoc:
        return SourceLoc(self.path, line, col, self.src.loc_text)

    def second_root(self, tree: Any, node: NodeSpec) -> None:
        self.error(f"BehaviorTree '{tree.id}' has more than one root node", node.loc,
                   hint="a tree has exactly one root: wrap the nodes in a <Sequence> (or another control)",
                   code="tree-roots")

    def error(self, message: str, loc: SourceLoc, hint: str | None = None, code: str = "structure") -> None:
        self.diags.append(Diagnostic(message, loc, hint, code=code))

    # expat callbacks -----------------------------------------------------------------------
    def run(self) -> Document:
        m = _XMLDECL_ENC.match(self.text)
        if m and m.group(1).replace("-", "").replace("_", "").lower() not in ("utf8",):
            col = m.start(1) + 1 - (self.text.rfind("\n", 0, m.start(1)) + 1)
            line = self.text.count("\n", 0, m.start(1)) + 1
            raise LoadError([Diagnostic(
                f"the XML declaration says encoding=\"{m.group(1)}\"; tree files must be UTF-8",
                self.loc(line, col), hint='re-save the file as UTF-8 and write encoding="UTF-8"',
                code="encoding")])
        p = expat.ParserCreate("UTF-8")
        self.parser = p
        p.buffer_text = True
        p.StartElementHandler, p.EndElementHandler = self._make_handlers()
        p.CommentHandler = self._comment
        p.StartDoctypeDeclHandler = self._doctype
        p.EntityDeclHandler = self._entity_decl
        p.ExternalEntityRefHandler = self._external_entity
        gc_was_enabled = gc.isenabled()
        gc.disable()  # the parse allocates ~6 containers per node, all of which survive: skip the GC passes
        try:
            data = self.src.data = self.text.encode("utf-8")
            p.Parse(data, True)
        except _Abort as exc:
            self.diags.append(exc.diag)
            raise LoadError(self.diags) from None
        except expat.ExpatError as exc:
            self.diags.append(self._expat_diag(exc))
            raise LoadError(self.diags) from None
        except RecursionError:  # pragma: no cover - the depth limit comes first
            self.diags.append(depth_error(self.loc(p.CurrentLineNumber, p.CurrentColumnNumber + 1)))
            raise LoadError(self.diags) from None
        finally:
            if gc_was_enabled:
                gc.enable()
        self._finish()
        if self.diags:
            raise LoadError(self.diags)
        return self.doc

    def _expat_diag(self, exc: expat.ExpatError) -> Diagnostic:
        msg = expat.ErrorString(exc.code) if exc.code else str(exc)
        hint = None
        head = bytes(self.src.data[:64]).lstrip(b"\xef\xbb\xbf \t\r\n")
        if head and not head.startswith(b"<"):
            # not XML at all (a text file named .xml): say so, without quoting what it holds
            return Diagnostic("not XML: the file does not start with '<'", self.loc(1, 1),
                              'a tree file starts with <root BTCPP_format="4"> (or an <?xml ...?> declaration)',
                              code="xml-syntax")
        if exc.code == expat.errors.codes.get(expat.errors.XML_ERROR_UNDEFINED_ENTITY):
            hint = "only &lt; &gt; &amp; &quot; &apos; and &#...; character references are allowed"
        elif exc.code == expat.errors.codes.get(expat.errors.XML_ERROR_TAG_MISMATCH):
            opened = _open_elements(self.src.data)
            if opened:
                tag, line, col = opened[-1]
                closing = self._closing_tag_at(exc.lineno, exc.offset)
                msg = (f"mismatched tag: <{tag}> (line {line}) is still open at "
                       f"{'</' + closing + '>' if closing else 'this closing tag'}")
                hint = f"close <{tag}> with </{tag}> first, or fix the name of the closing tag"
            else:
                hint = "an element was closed that is not the innermost open one"
        elif exc.code == expat.errors.codes.get(expat.errors.XML_ERROR_NO_ELEMENTS):
            opened = _open_elements(self.src.data)
            if opened:
                tag, line, col = opened[-1]
                closers = "".join(f"</{t}>" for t, _, _ in reversed(opened))
                return Diagnostic(f"malformed XML: the file ends while <{tag}> (line {line}) is still open",
                                  self.loc(line, col),
                                  f"the file looks truncated: it still needs {closers}", code="xml-syntax")
            return Diagnostic("malformed XML: no element found", self.loc(1, 1),
                              'the file is empty: a tree file starts with <root BTCPP_format="4">',
                              code="xml-syntax")
        elif exc.code == expat.errors.codes.get(expat.errors.XML_ERROR_UNCLOSED_TOKEN):
            hint = "a tag, comment or CDATA section is not finished (is the file truncated?)"
        elif exc.code == expat.errors.codes.get(expat.errors.XML_ERROR_INVALID_TOKEN):
            unclosed = self._unclosed_quote(exc.lineno, exc.offset)
            if unclosed is not None:
                name, line, col = unclosed
                return Diagnostic(f"malformed XML: the value of attribute '{name}' has no closing quote",
                                  self.loc(line, col), f"close it where the value ends: {name}=\"...\"",
                                  code="xml-syntax")
            hint = "attributes need a space between them and quoted values; '<' and '&' in values must be escaped"
        return Diagnostic(f"malformed XML: {msg}", self.loc(exc.lineno, exc.offset + 1), hint, code="xml-syntax")

    def _unclosed_quote(self, line: int, offset: int) -> tuple[str, int, int] | None:
        """An attribute value whose quote is still open where expat stopped (its next '<' is the
        invalid token, often lines below): (attribute name, line, column of its opening quote)."""
        import re
        lines = self.text.splitlines(keepends=True)
        if not 0 < line <= len(lines):
            return None
        end = sum(len(x) for x in lines[:line - 1]) + offset
        start = self.text.rfind("<", 0, end)
        if start < 0 or end - start > 1_000_000:
            return None
        segment = self.text[start:end]
        pos, found = 0, None
        attr = re.compile(r"([A-Za-z_:][\w:.-]*)\s*=\s*([\"'])")
        while True:
            m = attr.search(segment, pos)
            if m is None:
                break
            close = segment.find(m.group(2), m.end())
            if close < 0:
                found = m
                break
            pos = close + 1
        if found is None:
            return None
        at = start + found.start(2)
        qline = self.text.count("\n", 0, at) + 1
        qcol = at - (self.text.rfind("\n", 0, at) + 1) + 1
        return found.group(1), qline, qcol

    def _closing_tag_at(self, line: int, offset: int) -> str | None:
        """The name in the `</name>` that expat stopped at (line from 1, offset from 0)."""
        lines = self.text.splitlines()
        if not 0 < line <= len(lines):
            return None
        m = re.compile(r"<?/\s*([^\s>]+)").match(lines[line - 1], max(0, offset - 1))
        return m.group(1) if m else None

    def _doctype(self, name: str, sysid: str | None, pubid: str | None, has_internal_subset: bool) -> NoReturn:
        p = self.parser
        line, col = p.CurrentLineNumber, p.CurrentColumnNumber + 1
        at = self.text.find("<!DOCTYPE")
        if at >= 0:  # point at the declaration itself, not where expat has read to
            line = self.text.count("\n", 0, at) + 1
            col = at - (self.text.rfind("\n", 0, at) + 1) + 1
        raise _Abort(Diagnostic(
            "DOCTYPE declarations are not allowed in tree files", self.loc(line, col),
            hint="remove the <!DOCTYPE ...> line: BT.CPP files never need one (and entities in it could "
                 "read files or expand without bound)", code="doctype"))

    def _entity_decl(self, *args: Any) -> NoReturn:  # pragma: no cover - unreachable: DOCTYPE is refused first
        p = self.parser
        raise _Abort(Diagnostic("entity declarations are not allowed", self.loc(p.CurrentLineNumber, 1),
                                code="doctype"))

    def _external_entity(self, *args: Any) -> NoReturn:  # pragma: no cover - unreachable: DOCTYPE is refused first
        p = self.parser
        raise _Abort(Diagnostic("external entities are not allowed", self.loc(p.CurrentLineNumber, 1),
                                code="doctype"))

    def _comment(self, text: str) -> None:
        self.pending_comments.append(text)

    def _make_handlers(self) -> tuple[Callable[[str, dict[str, str]], None], Callable[[str], None]]:
        # Closures with everything they need bound to locals: they run once per element.
        stack = self.stack
        push = stack.append
        pop = stack.pop
        p = self.parser
        path = self.path
        src = self.src
        loc_text = src.loc_text
        conditions_set = _CONDITIONS
        fast = _FAST
        new = _new
        NODE, TREE = _NODE, _TREE
        max_depth = MAX_DEPTH
        max_nodes = MAX_FILE_NODES
        error = self.error
        second_root = self.second_root
        # the schema check's shapes (`parse_with_shapes`): a node's shape is its tag, ID attribute,
        # attribute names and whether it has children; one node of each goes to `shapes`
        want_shapes = self.want_shapes
        #: shape key -> the nodes of that shape (`NodeIndex.groups`)
        seen_leaf: dict[Any, list[NodeSpec]] = {}
        seen_inner: dict[Any, list[NodeSpec]] = {}
        add_shape = self.shapes.append
        index = self.shapes.node_index
        add_group = index.groups.append if index is not None else None
        add_tree = index.trees.append if index is not None else None
        # the tree being read: its first node's number, its deepest stack, its SubTree nodes
        tree_first = 0
        tree_deepest = 0
        tree_subtrees: list[tuple[NodeSpec, int]] = []

        pending = self.pending_comments
        special = _SPECIAL_TAGS

        count = 0

        deepest = max_depth + 2  # below <root> and <BehaviorTree>: node levels

        def start(tag: str, attrs: dict[str, str]) -> None:
            nonlocal count, tree_deepest
            top = stack[-1]
            kind = top[0]
            if kind == NODE or kind == TREE:
                parent = top[1]
                d = len(stack)
                if d > tree_deepest:  # deeper than the tree so far: perhaps too deep
                    if d > deepest:
                        raise _Abort(depth_error(SourceLoc(path, p.CurrentLineNumber, p.CurrentColumnNumber + 1,
                                                           loc_text)))
                    tree_deepest = d
                count += 1
                if count > max_nodes:
                    raise _Abort(count_error(SourceLoc(path, p.CurrentLineNumber, p.CurrentColumnNumber + 1,
                                                       loc_text), "nodes", max_nodes))
                if fast and tag not in special and (not attrs or (len(attrs) == 1 and "name" in attrs)):
                    # the common nodes, `<Sequence>`, `<AlwaysSuccess/>`, `<GoTo name="..."/>`: what the
                    # general case below makes of them, in fewer steps
                    node: Any = new(NodeSpec)
                    node._off = p.CurrentByteIndex
                    node._src = src
                    node.id = tag
                    key: Any
                    if attrs:
                        node.name = attrs.pop("name")
                        key = (tag, "name") if want_shapes else None
                    else:
                        key = tag if want_shapes else None
                    node.ports = attrs
                    node.children = []
                    node.conditions = {}
                    node.meta = {}
                    if pending:
                        node.comments = pending[:]
                        pending.clear()
                    if kind == NODE:
                        parent.children.append(node)
                    elif parent.root is None:
                        parent.root = node
                    else:
                        second_root(parent, node)
                    push((NODE, node, key))
                    return
                if want_shapes:
                    if not attrs:
                        key = tag
                    elif len(attrs) == 1:
                        for key in attrs:  # the one attribute name (cheaper than unpacking)
                            key = (tag, key)
                    else:
                        key = (tag, *attrs)
                else:
                    key = None
                if fast:
                    # the node's SourceLoc and attribute locations are made from its byte offset when
                    # first asked for (model._LazyLoc, model._LazyAttrLocs): most never are
                    lazy: Any = new(NodeSpec)  # the two private slots model._LazyLoc reads
                    lazy._off = p.CurrentByteIndex
                    lazy._src = src
                    node = lazy
                else:
                    node = NodeSpec(tag, SourceLoc(path, p.CurrentLineNumber, p.CurrentColumnNumber + 1, loc_text))
                    node.attr_locs = src.attribute_locations(node.loc)
                sp = special.get(tag)
                if sp is None:
                    node.id = tag
                    if "ID" in attrs:
                        error(f"attribute ID is not allowed in <{tag}>", node.loc,
                              hint=f'use either the compact form <{tag}/> or the explicit form '
                                   f'<Action ID="{tag}"/>', code="unexpected-id")
                        attrs.pop("ID")
                elif sp == 1:  # <Action ID="GoTo"/>
                    nid = attrs.pop("ID", None)
                    node.kind_hint = tag
                    if not nid:
                        error(f"<{tag}> needs an ID attribute (the node type)", node.loc,
                              hint=f'write <{tag} ID="MyNode"/> or the compact form <MyNode/>', code="missing-id")
                        nid = tag
                    node.id = nid
                    if key is not None:
                        key = (key, nid)
                else:  # <SubTree ID="Leg"/>
                    node.id = tag
                    ref = node.ref = attrs.pop("ID", None)
                    if tag == "SubTree":
                        tree_subtrees.append((node, d - 2))  # below <root> and <BehaviorTree>
                    if not ref:
                        error(f"<{tag}> needs an ID attribute (the tree it runs)", node.loc,
                              hint='write <SubTree ID="TreeName"/>', code="missing-id")
                    if key is not None:
                        key = (key, ref)
                conditions: dict[str, str] = {}
                meta: dict[str, str] = {}
                if attrs:
                    name = attrs.pop("name", None)
                    if name is not None:
                        node.name = name
                    for k in attrs:
                        if k[0] == "_":
                            if k in conditions_set:
                                conditions[k] = attrs[k]
                            else:
                                meta[k] = attrs[k]
                    if conditions or meta:
                        for k in conditions:
                            del attrs[k]
                        for k in meta:
                            del attrs[k]
                node.ports = attrs
                node.children = []
                node.conditions = conditions
                node.meta = meta
                if pending:
                    node.comments = pending[:]
                    pending.clear()
                if kind == NODE:
                    parent.children.append(node)
                elif parent.root is None:
                    parent.root = node
                else:
                    second_root(parent, node)
                push((NODE, node, key))
                return
            self._start_other(tag, attrs, kind, top[1], p.CurrentLineNumber, p.CurrentColumnNumber + 1)

        def end(tag: str) -> None:
            nonlocal tree_first, tree_deepest, tree_subtrees
            top = pop()
            if pending:
                pending.clear()
            if top[0] == NODE:
                key = top[2]
                if key is not None:  # a shape (roots too: checking one twice does no harm)
                    node = top[1]
                    seen = seen_inner if node.children else seen_leaf
                    members = seen.get(key)
                    if members is None:
                        seen[key] = members = [node]
                        add_shape(node)
                        if add_group is not None:
                            add_group(members)
                    else:
                        members.append(node)
                return
            if top[0] == TREE:
                tree = top[1]
                if add_tree is not None and tree.root is not None:
                    add_tree((tree, tree.root._off, count - tree_first, tree_deepest - 2, tree_subtrees))
                tree_first, tree_deepest, tree_subtrees = count, 0, []  # for the next tree
            self._end_other(top[0], top[1])

        return start, end

    def _start_other(self, tag: str, attrs: dict[str, str], kind: int, parent: Any, line: int, col: int) -> None:
        loc = self.loc(line, col)
        comments = self.pending_comments[:]
        self.pending_comments.clear()
        push = self.stack.append
        if len(self.stack) > MAX_DEPTH:
            raise _Abort(depth_error(loc, "elements"))
        if kind == -1:
            self.root_seen = True
            self.doc.comments = comments  # the file's header comments (before <root>)
            if tag != "root":
                self.error(f"the top element must be <root>, found <{tag}>", loc,
                           hint='BT.CPP v4 files start with <root BTCPP_format="4">', code="structure")
            doc = self.doc
            doc.loc = loc
            for k, v in attrs.items():
                if k == "BTCPP_format":
                    doc.format_version = v
                elif k == "main_tree_to_execute":
                    doc.main_tree = v
                else:
                    doc.meta[k] = v
            push((_ROOT, None))
        elif kind == _ROOT:
            if tag == "BehaviorTree":
                self.tree_count += 1
                tid = attrs.pop("ID", None)
                for k in [k for k in attrs if not k.startswith("_")]:
                    self.error(f"unknown attribute '{k}' on <BehaviorTree>", loc,
                               hint="a tree has an ID; its metadata attributes start with '_' (e.g. _description)",
                               code="unknown-attribute")
                    del attrs[k]
                tree = TreeSpec(id=tid or "", root=None, loc=loc, meta=attrs, comments=comments)
                if not tid:
                    self.unnamed_trees.append(tree)
                elif tid in self.doc.trees and "_fullpath" in attrs and "_fullpath" in self.doc.trees[tid].meta:
                    # BT.CPP's writeTreeToXML (Groot2's FULLTREE, a .btlog) writes one <BehaviorTree> per
                    # SubTree *instance*, each with its `_fullpath`: the copies are checked in `_finish`
                    self.instance_copies.append((tree, self.doc.trees[tid]))
                elif tid in self.doc.trees:
                    first = self.doc.trees[tid].loc
                    self.error(f"duplicate BehaviorTree ID '{tid}' (first defined at line {first.line})", loc,
                               hint="tree IDs must be unique in a file and its includes", code="duplicate-tree")
                else:
                    self.doc.trees[tid] = tree
                push((_TREE, tree))
            elif tag == "include":
                path = attrs.get("path")
                if not path:
                    self.error("<include> needs a path attribute", loc, hint='write <include path="other.xml"/>',
                               code="include")
                self.doc.includes.append(IncludeSpec(path or "", loc, attrs.get("ros_pkg")))
                push((_SKIP, None))
            elif tag == "TreeNodesModel":
                if self.seen_models_block:
                    self.error("only one <TreeNodesModel> is allowed per file", loc,
                               hint="merge the node models into the first <TreeNodesModel>", code="structure")
                self.seen_models_block = True
                push((_MODELS, None))
            else:
                hint = did_you_mean(tag, TOP_LEVEL) or "inside <root> only <BehaviorTree>, <TreeNodesModel> and <include> are allowed"
                self.error(f"unknown element <{tag}> at the top level", loc, hint=hint, code="unknown-element")
                push((_SKIP, None))
        elif kind == _MODELS:
            if tag in MODEL_KINDS:
                mid = attrs.pop("ID", None)
                if not mid:
                    self.error(f"<{tag}> in <TreeNodesModel> needs an ID attribute", loc, code="missing-id")
                model = NodeModel(id=mid or "", kind=tag, loc=loc, description=attrs.pop("description", None),
                                  meta=attrs)
                if mid:
                    if mid in self.doc.models:
                        earlier = self.doc.models[mid].loc
                        self.error(f"node model '{mid}' is declared twice in <TreeNodesModel>"
                                   + (f" (first at line {earlier.line})" if earlier else ""), loc,
                                   code="duplicate-model")
                    else:
                        self.doc.models[mid] = model
                push((_MODEL, model))
            else:
                hint = did_you_mean(tag, MODEL_KINDS) or "node models are <Action>, <Condition>, <Control>, <Decorator> or <SubTree>"
                self.error(f"unknown element <{tag}> in <TreeNodesModel>", loc, hint=hint, code="unknown-element")
                push((_SKIP, None))
        elif kind == _MODEL:
            if tag in PORT_TAGS:
                pname = attrs.get("name")
                if not pname:
                    self.error(f"<{tag}> needs a name attribute", loc, code="missing-name")
                port = PortModel(name=pname or "", direction=PORT_TAGS[tag], type=attrs.get("type"),
                                 default=attrs.get("default"), description=attrs.get("description"))
                if pname and any(pm.name == pname for pm in parent.ports):
                    self.error(f"port '{pname}' of node model '{parent.id}' is declared twice", loc,
                               code="duplicate-port")
                else:
                    parent.ports.append(port)
                self._capture_text()
                push((_PORT, port))
            elif tag == "description":
                self._capture_text()
                push((_DESC, parent))
            elif tag == "MetadataFields":
                push((_METAFIELDS, parent))
            else:
                self.error(f"unknown element <{tag}> in node model '{parent.id}'", loc,
                           hint="a node model holds <input_port>, <output_port>, <inout_port>, <description> "
                                "and <MetadataFields>", code="unknown-element")
                push((_SKIP, None))
        elif kind == _METAFIELDS:
            if tag == "Metadata":
                for k, v in attrs.items():
                    parent.meta[METADATA_PREFIX + k] = v
            push((_SKIP, None))
        else:  # inside <include>, a port, a description or an unknown element: ignored
            push((_SKIP, None))

    def _capture_text(self) -> None:
        self.chars = []
        self.parser.CharacterDataHandler = self.chars.append

    def _end_other(self, kind: int, obj: Any) -> None:
        if kind == _PORT or kind == _DESC:
            self.parser.CharacterDataHandler = None
            text = "".join(self.chars).strip()
            self.chars = []
            if text:
                obj.description = text
        elif kind == _TREE:
            if obj.root is None:
                self.error(f"BehaviorTree '{obj.id or '?'}' has no root node", obj.loc,
                           hint="put one node (e.g. a <Sequence>) inside <BehaviorTree>", code="tree-roots")

    def _finish(self) -> None:
        if self.instance_copies:
            for copy, first in self.instance_copies:
                if not same_tree(copy, first):
                    self.error(f"duplicate BehaviorTree ID '{copy.id}' (first defined at line {first.loc.line})"
                               if first.loc else f"duplicate BehaviorTree ID '{copy.id}'", copy.loc,
                               hint="BT.CPP writes one <BehaviorTree> per SubTree instance (_fullpath), all "
                                    "alike; this one differs from the first: tree IDs must be unique",
                               code="duplicate-tree")
            # the reader's node index counted the copies' nodes: let the rules walk the trees kept
            self.shapes.node_index = None
        if self.unnamed_trees:
            if self.tree_count == 1:
                # BT.CPP's name for the one unnamed tree of a file
                tree = self.unnamed_trees[0]
                tree.id = "BehaviorTree_0"
                self.doc.trees[tree.id] = tree
            else:
                for tree in self.unnamed_trees:
                    self.error("<BehaviorTree> needs an ID attribute when a file has several trees", tree.loc,
                               hint='write <BehaviorTree ID="MyTree">', code="missing-id")
        doc = self.doc
        if doc.main_tree is not None and doc.main_tree == "":
            self.error("main_tree_to_execute is empty", doc.loc or self.loc(1, 1), code="main-tree")


#: attributes BT.CPP's writeTreeToXML adds to each element it writes (`add_metadata`): they differ
#: between the copies of one tree it writes per SubTree instance
INSTANCE_ATTRS = frozenset(("_uid", "_fullpath"))


def _same_node(a: NodeSpec, b: NodeSpec) -> bool:
    return (a.id == b.id and a.ref == b.ref and a.name == b.name and a.kind_hint == b.kind_hint
            and a.ports == b.ports and a.conditions == b.conditions
            and {k: v for k, v in a.meta.items() if k not in INSTANCE_ATTRS}
            == {k: v for k, v in b.meta.items() if k not in INSTANCE_ATTRS}
            and len(a.children) == len(b.children))


def same_tree(a: TreeSpec, b: TreeSpec) -> bool:
    """Whether two trees are the same but for BT.CPP's per-instance attributes (`INSTANCE_ATTRS`)."""
    if (a.root is None) != (b.root is None):
        return False
    if a.root is None or b.root is None:
        return True
    stack = [(a.root, b.root)]
    while stack:  # an explicit stack: a deep tree must not exhaust Python's
        x, y = stack.pop()
        if not _same_node(x, y):
            return False
        stack.extend(zip(x.children, y.children))
    return True


def parse(data: str | bytes, *, path: str | None = None) -> Document:
    """Parse BT.CPP XML text into a Document (includes are recorded, not resolved). Raises LoadError."""
    return _reader(data, path, False).run()


def parse_with_shapes(data: str | bytes, *, path: str | None = None) -> tuple[Document, Shapes]:
    """`parse`, plus one node of each *shape* among the document's nodes, for
    `schema.validate_document(doc, shapes)`.

    A shape is what the tree schema can see of a node read from XML: its tag, its ID attribute,
    its attribute names and whether it has children (every value is text).  When the schema
    says nothing about values beyond that (`schema.shapes_decide` checks), one node per shape
    stands for all nodes of that shape, so a 10,000-node file is checked through a few hundred.

    The list's `node_index` (`NodeIndex`) lets `rules.check_document` judge the document as read
    without walking it again.
    """
    reader = _reader(data, path, True)
    doc = reader.run()
    return doc, reader.shapes


def _reader(data: str | bytes, path: str | None, want_shapes: bool) -> "_Reader":
    text = decode_source(data, path)
    if not text or text.isspace():  # `not text.strip()` without copying the text
        raise LoadError([Diagnostic("file is empty", SourceLoc(path, 1, 1, None if path else text),
                                    hint='a tree file starts with <root BTCPP_format="4">', code="empty")])
    return _Reader(text, path, want_shapes)


# -- writing -----------------------------------------------------------------------------------
def _esc(value: str) -> str:
    return (value.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;")
            .replace("\n", "&#10;").replace("\r", "&#13;").replace("\t", "&#9;"))


def _esc_text(value: str) -> str:
    return value.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def _esc_comment(text: str) -> str:
    # "--" cannot appear inside an XML comment
    while "--" in text:
        text = text.replace("--", "- -")
    if text.endswith("-"):
        text += " "
    return text


def _attrs(pairs: Iterable[tuple[str, str]]) -> str:
    return "".join(f' {k}="{_esc(v)}"' for k, v in pairs)


def _write_node(node: NodeSpec, indent: str, out: list[str]) -> None:
    for c in node.comments:
        out.append(f"{indent}<!--{_esc_comment(c)}-->")
    pairs: list[tuple[str, str]] = []
    if node.kind_hint:
        tag = node.kind_hint
        pairs.append(("ID", node.id))
    else:
        tag = node.id
        if node.ref is not None:
            pairs.append(("ID", node.ref))
    if node.name is not None:
        pairs.append(("name", node.name))
    pairs.extend(node.ports.items())
    pairs.extend(node.conditions.items())
    pairs.extend(node.meta.items())
    head = f"{indent}<{tag}{_attrs(pairs)}"
    if not node.children:
        out.append(head + "/>")
        return
    out.append(head + ">")
    inner = indent + "  "
    for child in node.children:
        _write_node(child, inner, out)
    out.append(f"{indent}</{tag}>")


def _write_model(model: NodeModel, out: list[str]) -> None:
    meta = [(k, v) for k, v in model.meta.items() if not k.startswith(METADATA_PREFIX)]
    metadata = [(k[len(METADATA_PREFIX):], v) for k, v in model.meta.items() if k.startswith(METADATA_PREFIX)]
    head = f"    <{model.kind}{_attrs([('ID', model.id)] + meta)}"
    if not model.ports and not model.description and not metadata:
        out.append(head + "/>")
        return
    out.append(head + ">")
    for p in model.ports:
        tag = {"input": "input_port", "output": "output_port", "inout": "inout_port"}.get(p.direction, "input_port")
        pairs = [("name", p.name)]
        if p.type is not None:
            pairs.append(("type", p.type))
        if p.default is not None:
            pairs.append(("default", p.default))
        if p.description:
            out.append(f"      <{tag}{_attrs(pairs)}>{_esc_text(p.description)}</{tag}>")
        else:
            out.append(f"      <{tag}{_attrs(pairs)}/>")
    if model.description:
        out.append(f"      <description>{_esc_text(model.description)}</description>")
    if metadata:
        out.append("      <MetadataFields>")
        for k, v in metadata:
            out.append(f"        <Metadata{_attrs([(k, v)])}/>")
        out.append("      </MetadataFields>")
    out.append(f"    </{model.kind}>")


def own_trees(doc: Document) -> list[TreeSpec]:
    """The trees written in the document's own file (not the ones merged in from includes)."""
    if not doc.includes:
        return list(doc.trees.values())
    return [t for t in doc.trees.values() if t.loc is None or t.loc.file == doc.path]


def own_models(doc: Document) -> list[NodeModel]:
    if not doc.includes:
        return list(doc.models.values())
    return [m for m in doc.models.values() if m.loc is None or m.loc.file == doc.path]


def dumps(doc: Document) -> str:
    """The document as BT.CPP v4 XML, the way Groot2 writes it."""
    out = ['<?xml version="1.0" encoding="UTF-8"?>']
    for c in doc.comments:
        out.append(f"<!--{_esc_comment(c)}-->")
    root_attrs = [("BTCPP_format", doc.format_version or "4")]
    main = doc.main_tree if doc.main_tree is not None else None
    if main is not None:
        root_attrs.append(("main_tree_to_execute", main))
    root_attrs.extend(doc.meta.items())
    out.append(f"<root{_attrs(root_attrs)}>")
    for inc in doc.includes:
        pairs = [("path", inc.path)]
        if inc.ros_pkg is not None:
            pairs.append(("ros_pkg", inc.ros_pkg))
        out.append(f"  <include{_attrs(pairs)}/>")
    for tree in own_trees(doc):
        for c in tree.comments:
            out.append(f"  <!--{_esc_comment(c)}-->")
        out.append(f"  <BehaviorTree{_attrs([('ID', tree.id)] + list(tree.meta.items()))}>")
        if tree.root is not None:
            _write_node(tree.root, "    ", out)
        out.append("  </BehaviorTree>")
    models = own_models(doc)
    if models:
        out.append("")
        out.append("  <!-- Description of Node Models (used by Groot) -->")
        out.append("  <TreeNodesModel>")
        for m in models:
            _write_model(m, out)
        out.append("  </TreeNodesModel>")
    out.append("</root>")
    return "\n".join(out) + "\n"



def _open_elements(data: bytes) -> list[tuple[str, int, int]]:
    """The elements still open where a broken file stops parsing: (tag, line, column), outermost
    first. Only used to explain a syntax error, so it re-reads the file with a plain parser."""
    opened: list[tuple[str, int, int]] = []
    p = expat.ParserCreate("UTF-8")

    def start(tag: str, attrs: dict[str, str]) -> None:
        opened.append((tag, p.CurrentLineNumber, p.CurrentColumnNumber + 1))

    def end(tag: str) -> None:
        if opened:
            opened.pop()

    def doctype(*_: Any) -> NoReturn:  # no entity expansion on this second read: stop at a DOCTYPE
        raise ValueError

    p.StartElementHandler, p.EndElementHandler = start, end
    p.StartDoctypeDeclHandler = doctype
    try:
        p.Parse(data, True)
    except (expat.ExpatError, ValueError):
        pass
    return opened

__all__ = ["parse", "dumps", "attribute_locations", "own_trees", "own_models", "EXPLICIT_KINDS", "MODEL_KINDS"]
