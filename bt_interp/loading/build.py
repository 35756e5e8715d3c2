"""Model + registry -> runtime tree.

`build_tree` first judges the `Document` with the one rule set (`bt_interp.loading.rules`, the rules
`btrun validate` reports from) and raises a single `BuildError` with every problem; then it
walks the document once, resolving every node ID in the registry, converting constant port
strings to their declared types, preparing each plugin leaf's zero-argument `call` and creating
one child blackboard per SubTree instance (remapping, `_autoremap`, literal ports).  The builder
checks nothing itself: it builds what the rules accepted.  What a node class needs at build time
it declares on the class: `check_spec` (a rule, run by validate too) and `prepare` (a hook).
"""

from __future__ import annotations

import functools
import keyword
import types
from enum import Enum
from typing import Any, Callable, NamedTuple

from ..engine.blackboard import Blackboard
from ..core.errors import BTError, BuildError, Diagnostic
from ..core.model import Document, NodeSpec, child_labels
from .rules import autoremap
from ..nodes.base import Node, TreeContext, _Pointer, make_factory, resolve_port_value
from ..nodes.decorators import SubTree
from ..nodes.leaves import FunctionAction, FunctionCondition, GeneratorAction
from ..nodes.ports import REQUIRED, OutputPort, is_blackboard_pointer, strip_pointer
from ..engine.registry import NodeType, Registry

_BUILTIN, _PLUGIN, _SUBTREE, _CUSTOM = 0, 1, 2, 3

#: port values that nodes may share (`_Builder._ports_for`): nothing can change them in place; a `_Pointer`
#: holds only its key, port name and type
_IMMUTABLE = frozenset((int, float, str, bool, type(None), _Pointer))


def _join(up: Node | None, seg: str) -> str:
    """The path of a node whose parent is `up` (None: `seg` is the whole path)."""
    return seg if up is None else f"{up.path}/{seg}"


def _segment(up: Node | None, spec: NodeSpec) -> str:
    """The path segment of `spec`, one of several children of `up`'s NodeSpec, made now (a SubTree's
    path names its blackboard; a node class with its own `__init__` is given its path): its
    `child_labels` label, numbering only among the siblings that share its name (no label made for
    the others)."""
    assert up is not None and up._spec is not None  # only children are built without a segment
    siblings = up._spec.children
    base = spec.name or (spec.ref if spec.id == "SubTree" and spec.ref else spec.id)
    same = [c for c in siblings if (c.name or (c.ref if c.id == "SubTree" and c.ref else c.id)) == base]
    if len(same) < 2:
        return base
    return f"{base}#{next(i for i, c in enumerate(same, 1) if c is spec)}"

#: `make_factory`'s result: (name, path, ctx, blackboard, spec, ports, node_id) -> node
Factory = Callable[..., Node]


class BuildPlan(NamedTuple):
    """How the builder makes the nodes of one node type (computed once per type and build)."""

    kind: int  # _BUILTIN (a node class), _CUSTOM (one with its own __init__), _PLUGIN (a plugin function), _SUBTREE
    make: Factory  # SubTree's is unused: `subtree` makes those nodes
    nt: NodeType
    defaults: dict[str, Any]  # port defaults: constants, or pointers for "{key}" defaults
    fn: Callable[..., Any] | None  # a plugin function without parameters: the node calls it as is
    prepare: bool  # the class has a `prepare(spec)` build hook


def _positional(fn: Callable[..., Any], names: list[str]) -> int:
    """How many of `names` (the arguments a plugin call passes, in the signature's order) go by
    position: the leading ones that are `fn`'s own positional parameters, in the same order.  Only
    a plain Python function's own code is asked (not a signature that `functools.wraps` copied onto
    a wrapper), so a call by position binds exactly what the call by keyword bound; it is cheaper
    (a `functools.partial` with keywords builds a dict on every call)."""
    if type(fn) is not types.FunctionType or fn.__code__.co_posonlyargcount:
        return 0
    code = fn.__code__
    own = code.co_varnames[:code.co_argcount]
    n = 0
    while n < len(names) and n < len(own) and names[n] == own[n]:
        n += 1
    return n


@functools.lru_cache(maxsize=None)
def _caller(layout: tuple[tuple[str, bool], ...], npos: int = 0) -> Callable[..., Callable[[], Any]]:
    """A maker of `call()` for a plugin function whose arguments are `layout`, in the signature's
    order: (name, dynamic) where a dynamic one is blackboard-backed (read at every call by
    `_Pointer.bind`) and the others are values fixed at build time.  The first `npos` go by
    position (`_positional`), the rest by keyword: `fn(c0, r0(), b=c1)`, the call written out once
    per layout, so it builds no argument dict.  Its parameters: the constants, then the readers."""
    cs = [f"c{i}" for i, (_, dyn) in enumerate(layout) if not dyn]
    rs = [f"r{i}" for i, (_, dyn) in enumerate(layout) if dyn]
    args = [f"r{i}()" if dyn else f"c{i}" for i, (_, dyn) in enumerate(layout)]
    args = args[:npos] + [f"{name}={a}" for (name, _), a in zip(layout[npos:], args[npos:])]
    src = (f"def make(fn, node, {', '.join(cs + rs)}):\n"
           f"    def call():\n"
           f"        return fn({', '.join(args)})\n"
           f"    return call\n")
    env: dict[str, Any] = {}
    exec(src, env)  # noqa: S102 - generated from parameter names of the plugin's own signature
    made: Callable[..., Callable[[], Any]] = env["make"]
    return made


class _Builder:
    def __init__(self, doc: Document, registry: Registry, ctx: TreeContext) -> None:
        self.doc = doc
        self.registry = registry
        self.ctx = ctx
        self.diags: list[Diagnostic] = []
        self.nodes: list[Node] = []
        self._plans: dict[str, BuildPlan] = {}
        self._port_plans: dict[str, dict[str, Any]] = {}
        #: (node ID, *ports given) -> the port values of such a node (`_ports_for`)
        self._port_values: dict[tuple[Any, ...], dict[str, Any]] = {}
        #: id(parent node) -> {id(child NodeSpec): path segment}, for `segment`
        self._labels: dict[int, dict[int, str]] = {}
        self._types = registry._types
        #: node ID -> (factory, the plugin function or None) for the types whose nodes, given no ports,
        #: are the factory's node (and, for a plugin function without parameters, its `call`); `_plan` fills it
        self._quick: dict[str, tuple[Factory, Any]] = {}
        self.node = self._make_node_fn()

    # ------------------------------------------------------------------------------------
    def build(self, tree_id: str, bb: Blackboard) -> Node:
        tree = self.doc.trees[tree_id]
        assert tree.root is not None  # rules.empty_tree
        return self.node(tree.root, bb, None, tree_id)

    def _make_node_fn(self) -> Callable[[NodeSpec, Blackboard, Node | None, str], Node]:
        """The builder's hot loop, one pass per node: a closure with everything bound to locals,
        everything per node type precomputed in its plan (`_plan`); the rare cases go to the
        methods below.

        It builds with a stack of the nodes whose children are being built, not by recursion: a
        SubTree chain 200 levels deep would otherwise keep some 400 Python frames open, and calls
        that cross a boundary of CPython's frame stack map and unmap its next chunk every time (4 ms
        of system time and 700 page faults for a 10,000-node chain).  Nodes are made in the order
        the recursion made them (depth first, a parent before its children, children in order)."""
        plans = self._plans
        types = self._types
        ctx = self.ctx
        nodes = self.nodes
        add = nodes.append
        get_plan = plans.get
        quick_get = self._quick.get

        def node(spec: NodeSpec, bb: Blackboard, up: Node | None, seg: str | None) -> Node:
            """Build `spec` under `up` (None for the root) as the path segment `seg`, and everything
            below it: a node's `path` is made from its parent and segment when read
            (`nodes.base._TreePath`).  `seg` None: one of several children, whose label is made when
            first read (`nodes.base._ChildSegment`)."""
            top: list[Node] = []
            # one frame per node whose children are being built: (its children's specs, their
            # segments or None, their blackboard, the node, the list its children go into, the
            # SubTree spec whose conditions are attached after its body or None).  A node is given
            # its children once they are all built (a node's `path` is kept only once it has
            # children, `nodes.base._TreePath`)
            frames: list[tuple[Any, Any, Any, Any, list[Node], Any]] = [
                (iter((spec,)), iter((seg,)), bb, up, top, None)]
            push = frames.append
            while frames:
                specs, segs, bb, up, into, post = frames[-1]
                for spec in specs:
                    sid = spec.id
                    n: Node
                    quick = quick_get(sid)
                    if quick is not None and not spec.ports and not spec.conditions and not spec.children:
                        # most leaves: what the general case below makes of them, in fewer steps
                        n = quick[0](spec.name or sid, None, ctx, bb, spec, None, sid)
                        n._up = up
                        if segs is not None:  # (its segments are never None)
                            n._seg = next(segs)
                        fn = quick[1]
                        if fn is not None:
                            n.call = fn  # type: ignore[attr-defined]
                        add(n)
                        n.uid = len(nodes)
                        into.append(n)
                        continue
                    seg = next(segs) if segs is not None else None
                    plan = get_plan(sid)
                    if plan is None:
                        plan = self._plan(types[sid])  # the rules accepted the ID
                    kind, make, nt, defaults, fn, prepare = plan
                    if fn is not None and not spec.ports:  # a plugin function without parameters: the most common
                        n = make(spec.name or sid, None, ctx, bb, spec, None, sid)
                        n._up = up
                        if seg is not None:
                            n._seg = seg
                        n.call = fn  # type: ignore[attr-defined]
                    elif kind == _BUILTIN or kind == _CUSTOM:
                        values = self._ports_for(spec, nt) if spec.ports else (dict(defaults) if defaults else None)
                        # a class with its own __init__ is given its path, as it always was
                        if kind == _CUSTOM:
                            n = make(spec.name or sid, _join(up, self.segment(up, spec) if seg is None else seg),
                                     ctx, bb, spec, values, sid)
                        else:
                            n = make(spec.name or sid, None, ctx, bb, spec, values, sid)
                        n._up = up
                        if seg is not None:
                            n._seg = seg
                        if prepare:
                            try:
                                n.prepare(spec)  # type: ignore[attr-defined]
                            except BTError as exc:
                                self.diags.extend(exc.diagnostics)
                    elif kind == _SUBTREE:
                        st, child_bb, root_spec = self.subtree(spec, bb, up,
                                                               self.segment(up, spec) if seg is None else seg)
                        into.append(st)
                        push((iter((root_spec,)), iter((root_spec.name or root_spec.id,)), child_bb, st, [],
                              spec if spec.conditions else None))
                        break
                    else:
                        n = self.plugin(spec, nt, make, bb, up, seg)
                    add(n)
                    n.uid = len(nodes)
                    if spec.conditions:
                        self.attach_conditions(n, spec)
                    into.append(n)
                    children = spec.children
                    if children:
                        if len(children) == 1:  # child_labels' rule for one child, without the call
                            c = children[0]
                            labels: Any = iter((c.name or (c.ref if c.id == 'SubTree' and c.ref else c.id),))
                        elif kind == _CUSTOM:  # not made by `make_factory`: no `_spec` to name its children from
                            labels = iter(child_labels(children))
                        else:
                            labels = None
                        push((iter(children), labels, bb, n, [], None))
                        break
                else:  # every child of `up` built
                    frames.pop()
                    if into is not top:
                        up.children = into
                        if post is not None:  # a SubTree's conditions, after its body, as the recursion did
                            self.attach_conditions(up, post)
            return top[0]

        return node

    def _plan(self, nt: NodeType) -> BuildPlan:
        """Per node type, once: how to make its nodes and its port defaults."""
        defaults = self._port_plan(nt)
        fn = None
        prepare = False
        make: Factory
        if nt.id == "SubTree":
            kind, make = _SUBTREE, make_factory(SubTree)
        elif nt.cls is not None:
            kind, made = _BUILTIN, make_factory(nt.cls)
            if nt.cls.__init__ is not Node.__init__:  # a class-level check (NodeType.cls is a type[Node])
                kind = _CUSTOM
            if not nt.builtin:                  # a user's class: its errors are plugin errors at the node
                from ..nodes.leaves import contain
                wrap: Callable[[Node], Node] = contain

                def make(*a: Any, made: Factory = made, wrap: Callable[[Node], Node] = wrap) -> Node:
                    return wrap(made(*a))
            else:
                make = made
            prepare = getattr(nt.cls, "prepare", None) is not None
        else:
            kind = _PLUGIN
            cls: type[Node]
            if nt.kind == "Condition":
                cls = FunctionCondition
            elif nt.is_generator:
                cls = GeneratorAction
            else:
                cls = FunctionAction
            make = make_factory(cls)
            if not nt.param_order and not nt.ports:
                fn = nt.fn
        plan = self._plans[nt.id] = BuildPlan(kind, make, nt, defaults, fn, prepare)
        if fn is not None or (kind == _BUILTIN and not prepare and not defaults):
            self._quick[nt.id] = (make, fn)
        return plan

    def segment(self, up: Node | None, spec: NodeSpec) -> str:
        """The path segment of `spec`, one of several children of `up`, made now (`_segment`); from
        the second one asked for under one parent on, all of its children's labels at once."""
        key = id(up)
        labels = self._labels.get(key)
        if labels is None:
            self._labels[key] = {}
            return _segment(up, spec)
        if not labels:
            assert up is not None and up._spec is not None
            siblings = up._spec.children
            labels.update({id(c): label for c, label in zip(siblings, child_labels(siblings))})
        return labels[id(spec)]

    # ------------------------------------------------------------------------------------
    def _port_plan(self, nt: NodeType) -> dict[str, Any]:
        """Per node type, once: the default values (constants or pointers) of its ports."""
        defaults = self._port_plans.get(nt.id)
        if defaults is None:
            defaults = {}
            for pname, info in nt.ports.items():
                if info.default is REQUIRED:
                    continue
                d = info.default
                defaults[pname] = resolve_port_value(d, info, pname) \
                    if isinstance(d, str) and is_blackboard_pointer(d) else d
            self._port_plans[nt.id] = defaults
        return defaults

    def _ports_for(self, spec: NodeSpec, nt: NodeType) -> dict[str, Any]:
        """The node's port values: its defaults, then each port given, converted (`rules.registered_ports`
        accepted every one).  Nodes of one type with the same ports written the same way get the same
        values: converted once per build, each node given its own dict of them (when every value is
        immutable, so that sharing them cannot be seen)."""
        key = (nt.id, *spec.ports.items())
        made = self._port_values.get(key)
        if made is not None:
            return dict(made)
        values: dict[str, Any] = dict(self._port_plan(nt))
        ports = nt.ports
        for pname, raw in spec.ports.items():
            values[pname] = resolve_port_value(raw, ports[pname], pname)
        if all(v.__class__ in _IMMUTABLE or isinstance(v, Enum) for v in values.values()):
            self._port_values[key] = values
            return dict(values)
        return values

    def plugin(self, spec: NodeSpec, nt: NodeType, make: Factory, bb: Blackboard, up: Node | None,
               seg: str | None) -> Node:
        values = self._ports_for(spec, nt)
        node: Any = make(spec.name or spec.id, None, self.ctx, bb, spec, None, spec.id)  # a Function* leaf
        node._up = up
        if seg is not None:
            node._seg = seg
        const: dict[str, Any] = {}
        dynamic: list[tuple[str, _Pointer]] = []
        for pname in nt.param_order:
            if pname in nt.context_params:
                const[pname] = {"vehicle": self.ctx.vehicle, "blackboard": bb, "clock": self.ctx.clock,
                                "node": node}[pname]
                continue
            info = nt.ports[pname]
            if info.direction != "input":
                raw = spec.ports.get(pname)
                key = None
                if raw is not None and is_blackboard_pointer(raw):  # a literal: refused by the rules
                    key = strip_pointer(raw)
                    key = pname if key == "=" else key
                elif isinstance(info.default, str) and is_blackboard_pointer(info.default):
                    key = strip_pointer(info.default)
                const[pname] = OutputPort(pname, bb, key, info.type)
                values[pname] = _Pointer(key, pname, info.type) if key else None
                continue
            if pname not in values:
                continue  # an optional port without a default
            v = values[pname]
            if v.__class__ is _Pointer:
                dynamic.append((pname, v))
            else:
                const[pname] = v
        node._ports = values
        fn = nt.fn
        assert fn is not None  # a plugin node type always has its function
        if not dynamic:
            if not const:
                node.call = fn
            else:
                npos = _positional(fn, list(const))
                items = list(const.items())
                node.call = functools.partial(fn, *(v for _, v in items[:npos]), **dict(items[npos:]))
        elif all(n.isidentifier() and not keyword.iskeyword(n) for n in [*const, *(n for n, _ in dynamic)]):
            pointers = dict(dynamic)
            layout = tuple((pname, pname in pointers) for pname in nt.param_order
                           if pname in const or pname in pointers)
            node.call = _caller(layout, _positional(fn, [name for name, _ in layout]))(
                fn, node, *(const[name] for name, dyn in layout if not dyn),
                *(pointers[name].bind(node) for name, dyn in layout if dyn))
        else:  # a port name Python cannot write as a keyword (the function takes **kwargs)
            def call(fn: Callable[..., Any] = fn, const: dict[str, Any] = const,
                     dynamic: list[tuple[str, _Pointer]] = dynamic, node: Node = node) -> Any:
                kw = dict(const)
                for name, ptr in dynamic:
                    kw[name] = ptr.read(node)
                return fn(**kw)
            node.call = call
        made: Node = node
        return made

    def subtree(self, spec: NodeSpec, bb: Blackboard, up: Node | None, seg: str) -> tuple[Node, Blackboard, NodeSpec]:
        """The SubTree node of `spec`, its blackboard, and the root of the tree it runs (which the
        caller builds below it, into its `children`)."""
        ref = spec.ref
        assert ref is not None  # rules.subtree
        tree = self.doc.trees[ref]
        auto = autoremap(spec)
        path = _join(up, seg)
        child_bb = Blackboard(parent=bb, autoremap=auto, name=path)
        remap = dict(spec.ports)
        model = self.doc.models.get(ref)
        if model is not None and not auto:
            for p in model.ports:
                if p.name not in remap and p.default:  # a required one not remapped: refused by the rules
                    remap[p.name] = p.default
        for port, raw in remap.items():
            if raw == "{=}":
                raw = "{" + port + "}"
            if is_blackboard_pointer(raw):
                child_bb.add_remapping(port, strip_pointer(raw))
            else:
                child_bb.set_local(port, raw)
        node: Any = make_factory(SubTree)(spec.name or ref, None, self.ctx, bb, spec, None, "SubTree")
        node._up = up
        node._seg = seg
        node.path = path  # made already; kept as the prefix of the paths below (no walk up per SubTree)
        node.subtree_id = ref
        self.nodes.append(node)
        node.uid = len(self.nodes)
        root_spec = tree.root
        assert root_spec is not None  # rules.empty_tree
        return node, child_bb, root_spec

    def attach_conditions(self, node: Node, spec: NodeSpec) -> None:
        from ..engine.conditions import attach
        try:
            attach(node, spec)
        except BuildError as exc:
            self.diags.extend(exc.diagnostics)


def build_tree(doc: Document, registry: Registry, *, tree_id: str | None = None, ctx: TreeContext,
               blackboard: Blackboard | None = None, checked: bool = False
               ) -> tuple[Node, list[Node], Blackboard, str]:
    """Build the runtime node graph for `tree_id` (default: the document's main tree).

    The document is judged by `rules.check_document` first (`checked=True`: the caller did, and
    its errors were raised); a BuildError carries every problem found.
    Returns (root, nodes, blackboard, tree_id).
    """
    if not checked:
        from .rules import check_document
        errors = [d for d in check_document(doc, registry, tree_id=tree_id, runnable=True) if d.severity == "error"]
        if errors:
            raise BuildError(errors)
    tid = tree_id or doc.main_tree_id()
    assert tid is not None and tid in doc.trees  # rules.main_tree
    from ..formats.expansion import ensure_recursion_limit
    ensure_recursion_limit()  # building, ticking and halting recurse once or more per level
    bb = blackboard if blackboard is not None else Blackboard(name=tid)
    b = _Builder(doc, registry, ctx)
    root = b.build(tid, bb)
    if b.diags:
        raise BuildError(b.diags)
    return root, b.nodes, bb, tid


__all__ = ["build_tree", "BuildPlan"]
