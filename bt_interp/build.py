"""Model + registry -> runtime tree.

`build_tree` first judges the `Document` with the one rule set (`bt_interp.rules`, the rules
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
from typing import Any, Callable, NamedTuple

from .blackboard import Blackboard
from .errors import BTError, BuildError, Diagnostic
from .model import Document, NodeSpec, child_labels
from .rules import autoremap
from .nodes.base import Node, TreeContext, _Pointer, make_factory, resolve_port_value
from .nodes.decorators import SubTree
from .nodes.leaves import FunctionAction, FunctionCondition, GeneratorAction
from .ports import REQUIRED, OutputPort, is_blackboard_pointer, strip_pointer
from .registry import NodeType, Registry

_BUILTIN, _PLUGIN, _SUBTREE, _CUSTOM = 0, 1, 2, 3


def _join(up: Node | None, seg: str) -> str:
    """The path of a node whose parent is `up` (None: `seg` is the whole path)."""
    return seg if up is None else f"{up.path}/{seg}"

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


@functools.lru_cache(maxsize=None)
def _caller(const: tuple[str, ...], dynamic: tuple[str, ...]) -> Callable[..., Callable[[], Any]]:
    """A maker of `call()` for a plugin function whose ports are `const` (values fixed at build time)
    and `dynamic` (blackboard-backed, read at every call by `_Pointer.bind`): `fn(a=c0, b=r0())`, the signature
    written out once per port layout, so a call builds no argument dict."""
    cs = [f"c{i}" for i in range(len(const))]
    rs = [f"r{i}" for i in range(len(dynamic))]
    kws = [f"{n}={c}" for n, c in zip(const, cs)] + [f"{n}={r}()" for n, r in zip(dynamic, rs)]
    src = (f"def make(fn, node, {', '.join(cs + rs)}):\n"
           f"    def call():\n"
           f"        return fn({', '.join(kws)})\n"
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
        self._types = registry._types
        self.node = self._make_node_fn()

    # ------------------------------------------------------------------------------------
    def build(self, tree_id: str, bb: Blackboard) -> Node:
        tree = self.doc.trees[tree_id]
        assert tree.root is not None  # rules.empty_tree
        return self.node(tree.root, bb, None, tree_id)

    def _make_node_fn(self) -> Callable[[NodeSpec, Blackboard, Node | None, str], Node]:
        """The builder's hot loop, one call per node: a closure with everything bound to locals,
        everything per node type precomputed in its plan (`_plan`); the rare cases go to the
        methods below."""
        plans = self._plans
        types = self._types
        ctx = self.ctx
        nodes = self.nodes
        add = nodes.append
        get_plan = plans.get

        def node(spec: NodeSpec, bb: Blackboard, up: Node | None, seg: str) -> Node:
            """Build `spec` under `up` (None for the root) as the path segment `seg`: a node's
            `path` is made from its parent and segment when read (`nodes.base._TreePath`)."""
            sid = spec.id
            plan = get_plan(sid)
            if plan is None:
                plan = self._plan(types[sid])  # the rules accepted the ID
            kind, make, nt, defaults, fn, prepare = plan
            n: Node
            if fn is not None and not spec.ports:  # a plugin function without parameters: the most common
                n = make(spec.name or sid, None, ctx, bb, spec, None, sid)
                n._up = up
                n._seg = seg
                n.call = fn  # type: ignore[attr-defined]
            elif kind == _BUILTIN or kind == _CUSTOM:
                values = self._ports_for(spec, nt) if spec.ports else (dict(defaults) if defaults else None)
                # a class with its own __init__ is given its path, as it always was
                n = make(spec.name or sid, _join(up, seg) if kind == _CUSTOM else None, ctx, bb, spec, values, sid)
                n._up = up
                n._seg = seg
                if prepare:
                    try:
                        n.prepare(spec)  # type: ignore[attr-defined]
                    except BTError as exc:
                        self.diags.extend(exc.diagnostics)
            elif kind == _SUBTREE:
                st = self.subtree(spec, bb, up, seg)
                if spec.conditions:
                    self.attach_conditions(st, spec)
                return st
            else:
                n = self.plugin(spec, nt, make, bb, up, seg)
            add(n)
            n.uid = len(nodes)
            if spec.conditions:
                self.attach_conditions(n, spec)
            children = spec.children
            if children:
                if len(children) == 1:  # child_labels' rule for one child, without the call
                    c = children[0]
                    n.children = [node(c, bb, n, c.name or (c.ref if c.id == 'SubTree' and c.ref else c.id))]
                else:
                    n.children = [node(c, bb, n, label) for c, label in zip(children, child_labels(children))]
            return n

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
                from .nodes.leaves import contain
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
        return plan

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
        accepted every one)."""
        values: dict[str, Any] = dict(self._port_plan(nt))
        ports = nt.ports
        for pname, raw in spec.ports.items():
            values[pname] = resolve_port_value(raw, ports[pname], pname)
        return values

    def plugin(self, spec: NodeSpec, nt: NodeType, make: Factory, bb: Blackboard, up: Node | None,
               seg: str) -> Node:
        values = self._ports_for(spec, nt)
        node: Any = make(spec.name or spec.id, None, self.ctx, bb, spec, None, spec.id)  # a Function* leaf
        node._up = up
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
            node.call = functools.partial(fn, **const) if const else fn
        elif all(n.isidentifier() and not keyword.iskeyword(n) for n in [*const, *(n for n, _ in dynamic)]):
            node.call = _caller(tuple(const), tuple(name for name, _ in dynamic))(
                fn, node, *const.values(), *(ptr.bind(node) for _, ptr in dynamic))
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

    def subtree(self, spec: NodeSpec, bb: Blackboard, up: Node | None, seg: str) -> Node:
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
        node.children = [self.node(root_spec, child_bb, node, root_spec.name or root_spec.id)]
        result: Node = node
        return result

    def attach_conditions(self, node: Node, spec: NodeSpec) -> None:
        from .conditions import attach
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
    from .expansion import ensure_recursion_limit
    ensure_recursion_limit()  # building, ticking and halting recurse once or more per level
    bb = blackboard if blackboard is not None else Blackboard(name=tid)
    b = _Builder(doc, registry, ctx)
    root = b.build(tid, bb)
    if b.diags:
        raise BuildError(b.diags)
    return root, b.nodes, bb, tid


__all__ = ["build_tree", "BuildPlan"]
