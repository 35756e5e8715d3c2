"""The semantic rules of a tree file, each written once.

`btrun validate`, `bt_interp.validate`, `load` and the builder all judge a parsed `Document`
with `check_document` below: the builder builds only what these rules accepted, so a tree
that validates loads, and a tree that `load` refuses is refused by validate with the same
message at the same place.

Each rule is a function returning `Diagnostic`s (an empty tuple when the rule holds):

==========================  ===============================================================
rule                        what it checks
==========================  ===============================================================
`main_tree`                 the tree to run exists (and, to run, one is chosen)
`unknown_node`              the node ID is registered, a tree or declared in a TreeNodesModel
`unimplemented_node`        (to run only) a TreeNodesModel declaration has an implementation
`child_count`               the number of children the node type takes
`registered_ports`          unknown ports, literal output ports, constants of the wrong type,
                            missing required ports (registered node types)
`model_ports`               unknown ports and typed constants of a node declared in a model
`subtree`                   a SubTree's ID, tree, `_autoremap` value, remaps of its model
`node_class_rules`          what the node's class adds (`check_spec`: scripts that must
                            parse, ReactiveSequence's one AsyncSequence child)
`conditions`                pre- and post-condition scripts parse
`empty_tree`                a tree has a root node
`recursion`                 no tree contains itself through SubTrees
`expansion`                 no tree is too large or too deep with its SubTrees expanded
==========================  ===============================================================

BT.CPP v3 constructs are not known here: `formats.v3.explain` puts its v3 diagnostic in place of
what these rules report at the same location (`bt_interp.loading.validation` does it for every caller).

`runnable=True` judges as `load` does: every node must have an implementation (a model
declaration is not enough) and the file must say which tree to run.  Without it, a node
declared in a TreeNodesModel (or a `--models` palette) is enough, since its implementation may
be C++, and a file of several trees without a main one is a library.
"""

from __future__ import annotations

import functools
from operator import attrgetter
from typing import TYPE_CHECKING, Any, Callable, Iterable, Mapping, Sequence

from ..core.errors import Diagnostic, HintBudget, ScriptError, printable
from ..core.model import Document, NodeModel, NodeSpec, TreeSpec
from ..nodes.ports import ConversionError, convert, ignored_tail, is_blackboard_pointer
from ..engine.registry import NodeType, Registry

if TYPE_CHECKING:  # pragma: no cover
    from ..formats.expansion import TreeShape
    from ..formats.xml import NodeIndex

#: `_autoremap` values, as BT.CPP's `convertFromString<bool>` reads them (anything else is an error)
TRUE_WORDS = ("true", "True", "TRUE", "1")
FALSE_WORDS = ("false", "False", "FALSE", "0")

#: a TreeNodesModel's C++ type names whose constants can be checked here
MODEL_TYPES: dict[str, type] = {
    "int": int, "unsigned": int, "unsigned int": int, "long": int, "unsigned long": int, "int64_t": int,
    "uint64_t": int, "int32_t": int, "uint32_t": int, "size_t": int, "short": int, "uint16_t": int,
    "int16_t": int, "uint8_t": int, "int8_t": int, "double": float, "float": float, "bool": bool,
}

#: children a node declared in a TreeNodesModel takes, by its kind
MODEL_CHILDREN: dict[str, tuple[int, int | None]] = {
    "Action": (0, 0), "Condition": (0, 0), "Decorator": (1, 1), "SubTree": (0, 0), "Control": (1, None)}

_NONE: tuple[Diagnostic, ...] = ()

Diags = Sequence[Diagnostic]


class Context:
    """What the rules of one pass over one document share: the document, the registry, the
    models a palette adds, the hint budget and the script compiler."""

    def __init__(self, doc: Document, registry: Registry, *, runnable: bool = False,
                 models: Mapping[str, NodeModel] | None = None) -> None:
        self.doc = doc
        self.registry = registry
        self.runnable = runnable
        self.models: Mapping[str, NodeModel] = doc.models if not models else {**models, **doc.models}
        self.hint = HintBudget()  # hints for the first problems only: bounded time
        # the script language is optional; it is imported when a script is first compiled (a tree
        # without scripts does not pay its import at start-up)
        self.compile_script: Callable[..., Any] | None = _compile_script if _has_scripts() else None


@functools.lru_cache(maxsize=1)
def _has_scripts() -> bool:
    import importlib.util
    return importlib.util.find_spec("bt_interp.script") is not None


def _compile_script(*args: Any, **kw: Any) -> Any:
    from ..script import compile_script
    return compile_script(*args, **kw)


# -- the document ----------------------------------------------------------------------------------
def main_tree(cx: Context, tree_id: str | None) -> Diags:
    """The tree asked for (`tree_id`, else `main_tree_to_execute`) exists; to run, one is chosen."""
    doc = cx.doc
    if tree_id is not None and tree_id not in doc.trees:
        hint = cx.hint(tree_id, doc.trees)
        return [Diagnostic(f"no tree '{tree_id}' in the file", doc.loc,
                           hint=hint or f"trees: {', '.join(doc.trees) or 'none'}", code="main-tree")]
    if tree_id is None and doc.main_tree and doc.main_tree not in doc.trees:
        hint = cx.hint(doc.main_tree, doc.trees)
        return [Diagnostic(f"main tree '{doc.main_tree}' is not defined", doc.loc,
                           hint=hint or f"trees: {', '.join(doc.trees) or 'none'}", code="main-tree")]
    if cx.runnable and tree_id is None and doc.main_tree_id() is None:
        return [Diagnostic("the file has several trees and does not say which one to run", doc.loc,
                           hint=f"use --tree ID (trees: {', '.join(doc.trees) or 'none'}) or set "
                                f"main_tree_to_execute", code="no-main-tree")]
    return _NONE


def empty_tree(cx: Context, tree: TreeSpec) -> Diags:
    if tree.root is None:
        return [Diagnostic(f"tree '{tree.id}' has no root node", tree.loc, code="empty-tree")]
    return _NONE


def recursion(cx: Context, refs: Mapping[str, Sequence[NodeSpec]] | None = None) -> Diags:
    """Every cycle of SubTree references, once, at the SubTree node that closes it.

    `refs`: each tree's SubTree nodes that name a tree of the document, when the caller already
    walked the trees."""
    doc = cx.doc
    if refs is None:
        refs = {tid: [s for s in _nodes(t) if s.id == "SubTree" and s.ref in doc.trees] for tid, t in doc.trees.items()}
    state: dict[str, int] = {}
    reported: set[str] = set()
    diags: list[Diagnostic] = []
    for start in doc.trees:
        if state.get(start) is not None:
            continue
        # depth-first with an explicit stack: a chain of 10,000 SubTrees must not exhaust Python's stack
        chain = [start]
        state[start] = 1
        todo = [(start, 0)]
        while todo:
            tid, i = todo[-1]
            out = refs.get(tid, ())
            if i == len(out):
                todo.pop()
                chain.pop()
                state[tid] = 2
                continue
            todo[-1] = (tid, i + 1)
            s = out[i]
            nxt = s.ref
            assert nxt is not None
            if state.get(nxt) == 1:
                cyc = chain[chain.index(nxt):] + [nxt] if nxt in chain else [tid, nxt]
                key = "->".join(sorted(set(cyc)))
                if key not in reported:
                    reported.add(key)
                    diags.append(Diagnostic(f"SubTree recursion: {' -> '.join(cyc)}", s.loc,
                                            hint="a tree cannot contain itself, directly or through other subtrees",
                                            code="recursion"))
            elif state.get(nxt) is None:
                state[nxt] = 1
                chain.append(nxt)
                todo.append((nxt, 0))
    return diags


def _nodes(tree: TreeSpec) -> list[NodeSpec]:
    """The nodes of `tree` in file order (iteratively)."""
    out: list[NodeSpec] = []
    stack = [tree.root] if tree.root is not None else []
    while stack:
        n = stack.pop()
        out.append(n)
        if n.children:
            stack.extend(reversed(n.children))
    return out


def expansion(cx: Context, shapes: Mapping[str, TreeShape] | None = None) -> Diags:
    """No tree past the expanded size or depth (`bt_interp.formats.expansion`)."""
    from ..formats.expansion import expansion_diagnostics
    return expansion_diagnostics(cx.doc, shapes=dict(shapes) if shapes is not None else None)


# -- one node --------------------------------------------------------------------------------------
def unknown_node(cx: Context, spec: NodeSpec) -> Diags:
    """A node ID that nothing defines."""
    doc = cx.doc
    if spec.id in doc.trees:
        return [Diagnostic(f"unknown node '{spec.id}'; a tree of that name exists", spec.loc,
                           hint=f'in BT.CPP v4 a subtree is written <SubTree ID="{spec.id}"/>', code="unknown-node")]
    close = cx.hint(spec.id, [*cx.registry.ids(), *cx.models])
    where = "declare it in <TreeNodesModel> (or a --models palette) or load its plugin with --plugin"
    return [Diagnostic(f"unknown node '{spec.id}'", spec.loc, hint=f"{close} ({where})" if close else where,
                       code="unknown-node")]


def unimplemented_node(cx: Context, spec: NodeSpec) -> Diags:
    """To run: a node only declared in a TreeNodesModel has nothing to run."""
    if not cx.runnable:
        return _NONE
    return [Diagnostic(f"node '{spec.id}' is declared in the TreeNodesModel but no plugin implements it", spec.loc,
                       hint="load the plugin that registers it with --plugin MODULE_OR_PATH",
                       code="unimplemented-node")]


def child_count(cx: Context, spec: NodeSpec, lo: int, hi: int | None, kind: str) -> Diags:
    n = len(spec.children)
    if n >= lo and (hi is None or n <= hi):
        return _NONE
    if hi == 0:
        what = {"Action": "an action", "Condition": "a condition", "SubTree": "a SubTree"}.get(kind, "the node")
        return [Diagnostic(f"{what} '{spec.id}' cannot have children (it has {n})", spec.loc, code="children")]
    if hi is None:
        need = f"at least {lo}"
    elif lo == hi:
        need = f"exactly {lo}"
    else:
        need = f"{lo} to {hi}"
    return [Diagnostic(f"'{spec.id}' needs {need} child{'ren' if (hi or lo) != 1 else ''}, it has {n}", spec.loc,
                       code="children")]


def registered_ports(cx: Context, spec: NodeSpec, nt: NodeType) -> Diags:
    """The ports of a registered node type: known, outputs to entries, constants of the port's type,
    required ones given."""
    diags: list[Diagnostic] = []
    ports = nt.ports
    for pname, raw in spec.ports.items():
        info = ports.get(pname)
        if info is None:
            hint = cx.hint(pname, ports)
            diags.append(Diagnostic(f"node '{spec.id}' has no port '{pname}'", spec.attr_loc(pname),
                                    hint=hint or f"its ports: {', '.join(ports) or 'none'}", code="unknown-port"))
            continue
        if is_blackboard_pointer(raw):
            continue
        if info.direction == "output":
            diags.append(Diagnostic(f"output port '{pname}' of node '{spec.display_name}' must name a blackboard "
                                    f"entry, not the literal {raw!r}", spec.attr_loc(pname),
                                    hint=f'write {pname}="{{{raw}}}"', code="port-type"))
            continue
        if info.type is not None:
            try:
                value = convert(raw, info.type)
            except ConversionError as exc:
                tn = info.type_name
                diags.append(Diagnostic(f"port '{pname}' of node '{spec.display_name}': {exc} (expected {tn})",
                                        spec.attr_loc(pname),
                                        hint=f"write a {tn} value, or {{key}} to read the blackboard",
                                        code="port-type"))
            else:
                diags.extend(_ignored_tail(spec, pname, raw, info.type, value))
    for pname, info in ports.items():
        if info.required and pname not in spec.ports:
            diags.append(Diagnostic(f"node '{spec.display_name}' ({spec.id}) is missing the required port '{pname}'",
                                    spec.loc, hint=f'add {pname}="..." to the node', code="missing-port"))
    return diags


def model_ports(cx: Context, spec: NodeSpec, model: NodeModel) -> Diags:
    """The ports of a node declared in a TreeNodesModel: declared, typed constants of their type."""
    diags: list[Diagnostic] = []
    declared = {p.name: p for p in model.ports}
    for pname, raw in spec.ports.items():
        p = declared.get(pname)
        if p is None:
            hint = cx.hint(pname, declared)
            diags.append(Diagnostic(f"node '{spec.id}' has no port '{pname}' in its TreeNodesModel",
                                    spec.attr_loc(pname),
                                    hint=hint or f"declared ports: {', '.join(declared) or 'none'}", code="unknown-port"))
            continue
        tp = MODEL_TYPES.get((p.type or "").strip())
        if tp is not None and p.direction == "input" and not is_blackboard_pointer(raw):
            try:
                value = convert(raw, tp)
            except ConversionError as exc:
                diags.append(Diagnostic(f"port '{pname}' of node '{spec.display_name}': {exc} (declared {p.type})",
                                        spec.attr_loc(pname), hint="write a value of the declared type, or {key}",
                                        code="port-type"))
            else:
                diags.extend(_ignored_tail(spec, pname, raw, tp, value))
    return diags


def _ignored_tail(spec: NodeSpec, pname: str, raw: str, tp: object, value: object) -> Diags:
    """A number whose end BT.CPP ignores (`'10abc'` is 10, `'0x10'` is 0): it converts, as in
    BT.CPP, but it is a warning, never silently clean."""
    if tp is not int and tp is not float:  # (only a number has a tail BT.CPP ignores)
        return ()
    tail = ignored_tail(raw, tp)
    if tail is None or not tail.strip():
        return []
    return [Diagnostic(f"port '{pname}' of node '{spec.display_name}': BT.CPP reads '{printable(raw[:40])}' as "
                       f"{value!r} and ignores the rest ('{printable(tail[:40])}')", spec.attr_loc(pname),
                       hint=f'write {pname}="{value!r}" if that is what you mean', severity="warning",
                       code="port-type")]


def autoremap(spec: NodeSpec) -> bool:
    """A SubTree's `_autoremap` (BT.CPP's bool spellings; `subtree` reports any other value)."""
    return spec.meta.get("_autoremap", "false") in TRUE_WORDS


def subtree(cx: Context, spec: NodeSpec) -> Diags:
    """A SubTree node: no children, an ID naming a tree, a valid `_autoremap`, the remaps its model asks."""
    doc = cx.doc
    diags: list[Diagnostic] = []
    if spec.children:
        diags.append(Diagnostic("a SubTree node cannot have children", spec.loc, code="children"))
    raw_auto = spec.meta.get("_autoremap")
    if raw_auto is not None and raw_auto not in TRUE_WORDS and raw_auto not in FALSE_WORDS:
        diags.append(Diagnostic(f"_autoremap must be true or false, not {raw_auto!r}", spec.attr_loc("_autoremap"),
                                hint='write _autoremap="true" or _autoremap="false" (as BT.CPP reads a bool)',
                                code="subtree"))
    ref = spec.ref
    if not ref:
        diags.append(Diagnostic("SubTree without an ID", spec.loc, hint='add ID="TreeName"', code="subtree"))
        return diags
    if ref not in doc.trees:
        hint = cx.hint(ref, doc.trees)
        diags.append(Diagnostic(f"SubTree refers to unknown tree '{ref}'", spec.attr_loc("ID"),
                                hint=hint or f"trees: {', '.join(doc.trees) or 'none'}", code="subtree"))
        return diags
    model = cx.models.get(ref)
    if model is not None and not autoremap(spec):
        declared = {p.name for p in model.ports}
        for p in model.ports:
            if p.name not in spec.ports and not p.default:
                diags.append(Diagnostic(f"SubTree '{ref}' declares the required port '{p.name}' but this instance "
                                        f"does not remap it", spec.loc, hint=f'add {p.name}="{{key}}"',
                                        code="missing-port"))
        for pname in spec.ports:
            if declared and pname not in declared:
                hint = cx.hint(pname, declared)
                diags.append(Diagnostic(f"SubTree '{ref}' has no port '{pname}' in its model", spec.attr_loc(pname),
                                        hint=hint or f"declared ports: {', '.join(sorted(declared))}",
                                        severity="warning", code="unknown-port"))
    return diags


def node_class_rules(cx: Context, spec: NodeSpec, nt: NodeType) -> Diags:
    """What the node's class adds: its `check_spec(spec, compile_script)` classmethod, when it has one."""
    hook = getattr(nt.cls, "check_spec", None) if nt.cls is not None else None
    if hook is None:
        return _NONE
    out: Diags = hook(spec, cx.compile_script)
    return out


def conditions(cx: Context, spec: NodeSpec) -> Diags:
    """Pre- and post-condition scripts (`_skipIf`, `_while`, `_onSuccess`...) parse."""
    if not spec.conditions:
        return _NONE
    if cx.compile_script is None:
        return [Diagnostic(f"node '{spec.display_name}' uses {', '.join(spec.conditions)}, which needs the script "
                           f"language", spec.loc, code="script")]
    diags: list[Diagnostic] = []
    for attr, code in spec.conditions.items():
        try:
            cx.compile_script(code, spec.attr_loc(attr))
        except ScriptError as exc:
            diags.extend(exc.diagnostics)
    return diags


# -- the pass -------------------------------------------------------------------------------------
def check_node(cx: Context, spec: NodeSpec) -> list[Diagnostic]:
    """Every rule about one node (not its children)."""
    diags: list[Diagnostic] = []
    if spec.id == "SubTree":
        diags += subtree(cx, spec)
    else:
        nt = cx.registry.get(spec.id)
        if nt is not None:
            diags += child_count(cx, spec, nt.min_children, nt.max_children, nt.kind)
            diags += registered_ports(cx, spec, nt)
            diags += node_class_rules(cx, spec, nt)
        else:
            model = cx.models.get(spec.id)
            if model is not None:
                lo, hi = MODEL_CHILDREN.get(model.kind, (0, None))
                diags += unimplemented_node(cx, spec)
                diags += child_count(cx, spec, lo, hi, model.kind)
                diags += model_ports(cx, spec, model)
            else:
                diags += unknown_node(cx, spec)
    if spec.conditions:
        diags += conditions(cx, spec)
    return diags


def check_document(doc: Document, registry: Registry, *, tree_id: str | None = None, runnable: bool = False,
                   models: Mapping[str, NodeModel] | None = None,
                   v3_nodes: list[NodeSpec] | None = None, index: NodeIndex | None = None) -> list[Diagnostic]:
    """Every semantic problem in the document, all its trees (not only the main one), in file order.

    `tree_id`: the tree to run (default `main_tree_to_execute`); `runnable`: judge as `load` does;
    `models`: node declarations from elsewhere (a Groot palette), besides the file's TreeNodesModel;
    `v3_nodes`: a list to which the walk adds the nodes `formats.v3` looks at (so that v3's
    explanation needs no walk of its own); `index`: the XML reader's `NodeIndex` of the document as
    read (`formats.xml.parse_with_shapes`), which spares the walk: the same diagnostics, in the same
    order (`_check_indexed`)."""
    from ..formats.expansion import TreeShape
    from ..formats.v3 import LOOKED_AT
    v3_add = v3_nodes.append if v3_nodes is not None else None
    cx = Context(doc, registry, runnable=runnable, models=models)
    diags: list[Diagnostic] = list(main_tree(cx, tree_id))
    simple = _simple_types(registry)
    simple_get = simple.get
    # the registered types whose nodes, given no ports and no conditions, only the child count
    # concerns (no required port, no class rule, nothing for formats.v3): (fewest, most children)
    trivial = {sid: (lim[0], lim[1]) for sid, lim in simple.items()
               if not lim[2] and lim[4] is None and sid not in LOOKED_AT}
    trivial_get = trivial.get
    accepted_ports: set[tuple[Any, ...]] = set()
    trees = doc.trees
    shapes: dict[str, TreeShape] = {}
    refs: dict[str, list[NodeSpec]] = {}
    if index is not None:
        seen = len(v3_nodes) if v3_nodes is not None else 0
        if _check_indexed(cx, index, trivial, simple_get, accepted_ports, v3_add, diags, shapes, refs):
            diags += recursion(cx, refs)
            diags += expansion(cx, shapes)
            return diags
        if v3_nodes is not None:
            del v3_nodes[seen:]
        return check_document(doc, registry, tree_id=tree_id, runnable=runnable, models=models, v3_nodes=v3_nodes)
    for tid, tree in trees.items():
        root = tree.root
        if root is None:
            diags += empty_tree(cx, tree)
            shapes[tid] = TreeShape(0, 0, [])
            continue
        # level by level (no recursion however deep), measuring the tree for `expansion` and
        # collecting its SubTree references for `recursion` on the way
        found: list[Diagnostic] = []
        subtrees: list[tuple[str, int]] = []
        specs: list[NodeSpec] = []
        count = depth = 0
        level = [root]
        while level:
            depth += 1
            count += len(level)
            nxt: list[NodeSpec] = []
            for spec in level:
                sid = spec.id
                lim2 = trivial_get(sid)
                if lim2 is not None and not spec.ports and not spec.conditions:
                    # most nodes: nothing to check beyond the child count (what the general case
                    # below finds for them, in fewer steps)
                    children = spec.children
                    if lim2[0] <= len(children) <= lim2[1]:
                        if children:
                            nxt += children
                        continue
                if v3_add is not None and sid in LOOKED_AT:
                    v3_add(spec)
                if sid == "SubTree":
                    ref = spec.ref
                    if ref is not None and ref in trees:
                        subtrees.append((ref, depth))
                        specs.append(spec)
                    found += check_node(cx, spec)
                    continue  # a SubTree node has no children (`subtree` says so when it has)
                children = spec.children
                if children:
                    nxt += children
                _judge(cx, spec, found, simple_get, accepted_ports)
            level = nxt
        shapes[tid] = TreeShape(count, depth, subtrees)
        refs[tid] = specs
        if len(found) > 1:
            found.sort(key=_file_order)  # level order -> file order
        diags += found
    diags += recursion(cx, refs)
    diags += expansion(cx, shapes)
    return diags


def _judge(cx: Context, spec: NodeSpec, found: list[Diagnostic], simple_get: Callable[[str], Any],
           accepted_ports: set[tuple[Any, ...]]) -> None:
    """`check_node` of a node other than a SubTree, added to `found`; the common cases with no call or
    one: a registered node type, a node without conditions, its child count right, and either no ports
    given (and none required: only a class rule can still say something) or, for a type without class
    rules, the same ports and values as a node of its type already accepted (or only its ports checked)."""
    sid = spec.id
    lim = simple_get(sid)
    if lim is not None and not spec.conditions and lim[0] <= len(spec.children) <= lim[1]:
        ports = spec.ports
        if not ports:
            if not lim[2]:
                hook = lim[4]
                if hook is not None:  # what check_node adds here: the class's rule alone
                    found += hook(spec, cx.compile_script)
                return
        elif lim[4] is None:
            key = (sid, *ports.items())
            if key in accepted_ports:
                return
            # what check_node adds here: the child count holds and there are no class rules or
            # conditions, so only the ports can be wrong
            more = registered_ports(cx, spec, lim[3])
            if more:
                found += more
            else:  # registered_ports depends only on the type and the ports given
                accepted_ports.add(key)
            return
    found += check_node(cx, spec)


def _check_indexed(cx: Context, index: NodeIndex, trivial: Mapping[str, tuple[int, float]],
                   simple_get: Callable[[str], Any], accepted_ports: set[tuple[Any, ...]],
                   v3_add: Callable[[NodeSpec], None] | None, diags: list[Diagnostic],
                   shapes: dict[str, TreeShape], refs: dict[str, list[NodeSpec]]) -> bool:
    """`check_document`'s pass over the trees, from the reader's index instead of a walk: only the
    nodes that a rule can concern are looked at (a whole shape of nodes of a registered type, with no
    ports or conditions and the right children, is passed over at once), tree by tree, each tree's in
    file order.  The result is the walk's: what it adds is its diagnostics, v3 nodes, shapes and refs.
    False (nothing usable added) when the walk's order could show: the hint budget ran out (hints go
    to the first problems in the walk's order) or two nodes reported at one place; or when the index
    does not match the document (a SubTree node with children, which the walk does not enter)."""
    from bisect import bisect_right

    from ..formats.expansion import TreeShape
    from ..formats.v3 import LOOKED_AT
    trees = cx.doc.trees
    read = index.trees
    if len(read) != len(trees) or {id(t[0]) for t in read} != {id(t) for t in trees.values()}:
        return False
    inf = float("inf")
    todo: list[NodeSpec] = []
    for members in index.groups:
        rep = members[0]  # every node of a shape has its ID, its attribute names and children or none
        lim = trivial.get(rep.id)
        if lim is not None and not rep.ports and not rep.conditions:
            lo, hi = lim
            if rep.children:
                if lo > 1 or hi != inf:
                    todo += [m for m in members if not lo <= len(m.children) <= hi]
            elif lo > 0:
                todo += members
            continue
        todo += members
    todo.sort(key=_BYTE_OFFSET)
    if len(read) == 1:
        per_tree = [todo]
    else:
        starts = [t[1] for t in read]
        per_tree = [[] for _ in read]
        for spec in todo:
            per_tree[bisect_right(starts, spec._off) - 1].append(spec)  # type: ignore[attr-defined]
    position = {id(t[0]): i for i, t in enumerate(read)}
    for tid, tree in trees.items():
        i = position[id(tree)]
        _, _, count, depth, subtree_nodes = read[i]
        if any(s.children for s, _ in subtree_nodes):
            return False
        found: list[Diagnostic] = []
        by: list[int] = []  # which node of the tree reported each of `found`
        for n, spec in enumerate(per_tree[i]):
            before = len(found)
            sid = spec.id
            if v3_add is not None and sid in LOOKED_AT:
                v3_add(spec)
            if sid == "SubTree":
                found += check_node(cx, spec)
            else:
                _judge(cx, spec, found, simple_get, accepted_ports)
            if len(found) != before:
                by += [n] * (len(found) - before)
        # the walk's SubTree references: in level order
        ordered = sorted(subtree_nodes, key=lambda sl: (sl[1], sl[0]._off))  # type: ignore[attr-defined]
        listed = [(s, level) for s, level in ordered if s.ref is not None and s.ref in trees]
        shapes[tid] = TreeShape(count, depth, [(s.ref, level) for s, level in listed])  # type: ignore[misc]
        refs[tid] = [s for s, _ in listed]
        if len(found) > 1:
            order = sorted(range(len(found)), key=lambda k: _file_order(found[k]))
            for a, b in zip(order, order[1:]):
                if by[a] != by[b] and _file_order(found[a]) == _file_order(found[b]):
                    return False  # the walk's order (levels) would decide which comes first
            found = [found[k] for k in order]
        diags += found
    return cx.hint.left > 0


#: a node's byte offset in its file (the XML reader's `_off`), for sorting into file order
_BYTE_OFFSET = attrgetter("_off")


def _file_order(d: Diagnostic) -> tuple[int, int]:
    loc = d.loc
    return (loc.line or 0, loc.col or 0) if loc is not None else (0, 0)


def _simple_types(registry: Registry) -> dict[str, tuple[int, float, bool, NodeType, Any]]:
    """The registered node types (not SubTree) whose nodes only the child count, the port rules
    and their class's own rule concern: (fewest children, most children or infinity, whether a
    port is required, the type, its class's `check_spec` or None), a few microseconds per type."""
    out: dict[str, tuple[int, float, bool, NodeType, Any]] = {}
    for nid, nt in registry._types.items():
        if nid == "SubTree":
            continue
        hook = getattr(nt.cls, "check_spec", None) if nt.cls is not None else None
        hi = float("inf") if nt.max_children is None else nt.max_children
        out[nid] = (nt.min_children, hi, any(p.required for p in nt.ports.values()), nt, hook)
    return out


def accepted(diags: Iterable[Diagnostic]) -> bool:
    """No error among `diags` (warnings allowed)."""
    return not any(d.severity == "error" for d in diags)


__all__ = ["check_document", "check_node", "Context", "autoremap", "accepted", "main_tree", "unknown_node",
           "unimplemented_node", "child_count", "registered_ports", "model_ports", "subtree", "node_class_rules",
           "conditions", "empty_tree", "recursion", "expansion", "TRUE_WORDS", "FALSE_WORDS",
           "MODEL_TYPES", "MODEL_CHILDREN"]
