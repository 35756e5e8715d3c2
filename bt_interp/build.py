"""Model + registry -> runtime tree.

`build_tree` walks the inert `Document` once, resolves every node ID in the
registry, converts constant port strings to their declared types, prepares each
plugin leaf's zero-argument `call`, creates one child blackboard per SubTree
instance (remapping, `_autoremap`, literal ports) and collects *every* problem
before raising a single `BuildError`.
"""

from __future__ import annotations

import functools
import keyword
from typing import Any

from .blackboard import Blackboard
from .errors import BTError, BuildError, Diagnostic, HintBudget, did_you_mean
from .model import Document, NodeSpec, SourceLoc
from .nodes.base import Node, TreeContext, _Pointer, make_factory, resolve_port_value
from .nodes.decorators import SubTree
from .nodes.leaves import FunctionAction, FunctionCondition, GeneratorAction
from .ports import REQUIRED, ConversionError, OutputPort, is_blackboard_pointer, strip_pointer, type_name
from .registry import NodeType, Registry

_TRUE = ("true", "True", "TRUE", "1")
_BUILTIN, _PLUGIN, _SUBTREE, _CUSTOM = 0, 1, 2, 3


def _join(up: Node | None, seg: str) -> str:
    """The path of a node whose parent is `up` (None: `seg` is the whole path)."""
    return seg if up is None else f"{up.path}/{seg}"


@functools.lru_cache(maxsize=None)
def _caller(const: tuple[str, ...], dynamic: tuple[str, ...]):
    """A maker of `call()` for a plugin function whose ports are `const` (values fixed at build time)
    and `dynamic` (blackboard-backed, read at every call): `fn(a=c0, b=r0(node))`, the signature
    written out once per port layout, so a call builds no argument dict."""
    cs = [f"c{i}" for i in range(len(const))]
    rs = [f"r{i}" for i in range(len(dynamic))]
    kws = [f"{n}={c}" for n, c in zip(const, cs)] + [f"{n}={r}(node)" for n, r in zip(dynamic, rs)]
    src = (f"def make(fn, node, {', '.join(cs + rs)}):\n"
           f"    def call():\n"
           f"        return fn({', '.join(kws)})\n"
           f"    return call\n")
    env: dict[str, Any] = {}
    exec(src, env)  # noqa: S102 - generated from parameter names of the plugin's own signature
    return env["make"]


class _Builder:
    def __init__(self, doc: Document, registry: Registry, ctx: TreeContext):
        self.doc = doc
        self.registry = registry
        self.ctx = ctx
        self.diags: list[Diagnostic] = []
        self.did_you_mean = HintBudget()  # hints for the first errors only: bounded time
        self.nodes: list[Node] = []
        self._plans: dict[str, tuple] = {}
        self._port_plans: dict[str, tuple] = {}
        self._types = registry._types
        self.node = self._make_node_fn()

    def error(self, msg: str, loc: SourceLoc | None, hint: str | None = None, code: str = "build") -> None:
        self.diags.append(Diagnostic(msg, loc, hint, code=code))

    # ------------------------------------------------------------------------------------
    def build(self, tree_id: str, bb: Blackboard) -> Node | None:
        tree = self.doc.trees[tree_id]
        if tree.root is None:
            self.error(f"tree '{tree_id}' has no root node", tree.loc)
            return None
        return self.node(tree.root, bb, None, tree_id, (tree_id,))

    def _make_node_fn(self):
        """The builder's hot loop, one call per node: a closure with everything bound to locals,
        everything per node type precomputed in its plan (`_plan`); the rare and the wrong cases
        go to the methods below."""
        plans = self._plans
        types = self._types
        ctx = self.ctx
        nodes = self.nodes
        add = nodes.append
        get_plan = plans.get

        def node(spec: NodeSpec, bb: Blackboard, up: Node | None, seg: str,
                 stack: tuple[str, ...]) -> Node | None:
            """Build `spec` under `up` (None for the root) as the path segment `seg`: a node's
            `path` is made from its parent and segment when read (`nodes.base._TreePath`)."""
            sid = spec.id
            plan = get_plan(sid)
            if plan is None:
                nt = types.get(sid)
                if nt is None:
                    self._unknown(spec)
                    # still walk the children so their problems are reported too
                    path = _join(up, seg)
                    for c in spec.children:
                        node(c, bb, None, f"{path}/{c.name or c.id}", stack)
                    return None
                plan = self._plan(nt)
            kind, make, nt, defaults, required, fn, prepare, lo, hi = plan
            if fn is not None and not spec.ports:  # a plugin function without parameters: the most common
                n = make(spec.name or sid, None, ctx, bb, spec, None, sid)
                n._up = up
                n._seg = seg
                n.call = fn
            elif kind == _BUILTIN or kind == _CUSTOM:
                values = self._ports_for(spec, nt) if spec.ports or required else \
                    (dict(defaults) if defaults else None)
                # a class with its own __init__ is given its path, as it always was
                n = make(spec.name or sid, _join(up, seg) if kind == _CUSTOM else None, ctx, bb, spec, values, sid)
                n._up = up
                n._seg = seg
                if prepare:
                    if sid == "SetBlackboard":
                        n.raw_value = spec.ports.get("value", "")
                    else:
                        try:
                            n.prepare(spec)
                        except BTError as exc:
                            self.diags.extend(exc.diagnostics)
            elif kind == _SUBTREE:
                n = self.subtree(spec, nt, bb, up, seg, stack)
                if n is not None and spec.conditions:
                    self.attach_conditions(n, spec)
                return n
            else:
                n = self.plugin(spec, nt, make, bb, up, seg)
            add(n)
            n.uid = len(nodes)
            if spec.conditions:
                self.attach_conditions(n, spec)
            children = spec.children
            if children or lo:
                count = len(children)
                if count < lo or (hi is not None and count > hi) or sid == "ReactiveSequence":
                    self._check_children(spec, nt)
                if count == 1:  # child_labels' rule for one child, without the call
                    c = children[0]
                    k = node(c, bb, n, c.name or (c.ref if c.id == 'SubTree' and c.ref else c.id), stack)
                    n.children = [k] if k is not None else []
                else:
                    kids = []
                    if count:
                        for c, label in zip(children, child_labels(children)):
                            k = node(c, bb, n, label, stack)
                            if k is not None:
                                kids.append(k)
                    n.children = kids
            return n

        return node

    def _plan(self, nt: NodeType) -> tuple:
        """Per node type, once: how to make its nodes, its port defaults and required ports."""
        defaults, required = self._port_plan(nt)
        fn = prepare = None
        if nt.id == "SubTree":
            kind, make = _SUBTREE, None
        elif nt.cls is not None:
            kind, make = _BUILTIN, make_factory(nt.cls)
            if nt.cls.__init__ is not Node.__init__:  # type: ignore[misc]
                kind = _CUSTOM
            if not nt.builtin:                  # a user's class: its errors are plugin errors at the node
                from .nodes.leaves import contain
                make = (lambda made: lambda *a: contain(made(*a)))(make)
            prepare = nt.id == "SetBlackboard" or getattr(nt.cls, "prepare", None) is not None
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
        plan = self._plans[nt.id] = (kind, make, nt, defaults, required, fn, prepare,
                                     nt.min_children, nt.max_children)
        return plan

    def _check_children(self, spec: NodeSpec, nt: NodeType) -> None:
        n = len(spec.children)
        lo, hi = nt.min_children, nt.max_children
        if n < lo or (hi is not None and n > hi):
            what = {"Action": "an action", "Condition": "a condition"}.get(nt.kind, f"{nt.id}")
            if hi == 0:
                msg = f"{what} '{spec.id}' cannot have children (it has {n})"
            else:
                msg = f"'{spec.id}' needs {nt.children_text}, it has {n}"
            self.error(msg, spec.loc, code="children")
        if spec.id == "ReactiveSequence" and sum(c.id == "AsyncSequence" for c in spec.children) > 1:
            self.error("a ReactiveSequence cannot have more than one AsyncSequence child (as in BT.CPP)",
                       spec.loc, code="children")

    def _unknown(self, spec: NodeSpec) -> None:
        model = self.doc.models.get(spec.id)
        if model is not None:
            self.error(f"node '{spec.id}' is declared in the TreeNodesModel but no plugin implements it",
                       spec.loc, hint="load the plugin that registers it with --plugin MODULE_OR_PATH",
                       code="unimplemented-node")
            return
        from .check import V3_RENAMES
        if spec.id in V3_RENAMES:
            self.error(f"'{spec.id}' is a BehaviorTree.CPP v3 node", spec.loc,
                       hint=f"in v4 use {V3_RENAMES[spec.id]} (`btrun convert --from-v3` rewrites the file)",
                       code="v3")
            return
        close = self.did_you_mean(spec.id, self.registry.ids())
        hint = f"{close} (`btrun nodes` lists the known nodes)" if close else \
            "load the plugin that registers it with --plugin (`btrun nodes` lists the known nodes)"
        self.error(f"unknown node '{spec.id}'", spec.loc, hint=hint, code="unknown-node")

    # ------------------------------------------------------------------------------------
    def _port_plan(self, nt: NodeType):
        """Per node type, once: the default values (constants or pointers) and the required ports."""
        plan = self._port_plans.get(nt.id)
        if plan is None:
            defaults: dict[str, Any] = {}
            required = []
            for pname, info in nt.ports.items():
                if info.default is REQUIRED:
                    if info.direction == "input":
                        required.append(pname)
                    continue
                d = info.default
                defaults[pname] = resolve_port_value(d, info, pname) \
                    if isinstance(d, str) and is_blackboard_pointer(d) else d
            plan = self._port_plans[nt.id] = (defaults, tuple(required))
        return plan

    def _ports_for(self, spec: NodeSpec, nt: NodeType) -> dict[str, Any]:
        defaults, required = self._port_plan(nt)
        ports = spec.ports
        if not ports:
            if required:
                self._missing(spec, required)
            return dict(defaults)
        values: dict[str, Any] = dict(defaults)
        for pname, raw in ports.items():
            info = nt.ports.get(pname)
            if info is None:
                hint = self.did_you_mean(pname, nt.ports)
                known = ", ".join(nt.ports) or "none"
                self.error(f"node '{spec.id}' has no port '{pname}'", spec.attr_loc(pname),
                           hint=hint or f"its ports: {known}", code="unknown-port")
                continue
            try:
                values[pname] = resolve_port_value(raw, info, pname)
            except ConversionError as exc:
                values.pop(pname, None)
                self.error(f"port '{pname}' of node '{spec.display_name}': {exc} "
                           f"(expected {type_name(info.type)})", spec.attr_loc(pname),
                           hint=f"write a {type_name(info.type)} value, or {{key}} to read the blackboard",
                           code="port-type")
        missing = [p for p in required if p not in ports]
        if missing:
            self._missing(spec, missing)
        return values

    def _missing(self, spec: NodeSpec, names) -> None:
        for pname in names:
            self.error(f"node '{spec.display_name}' ({spec.id}) is missing the required port '{pname}'",
                       spec.loc, hint=f'add {pname}="..." to the node', code="missing-port")

    def plugin(self, spec: NodeSpec, nt: NodeType, make, bb: Blackboard, up: Node | None, seg: str) -> Node:
        values = self._ports_for(spec, nt)
        node = make(spec.name or spec.id, None, self.ctx, bb, spec, None, spec.id)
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
                if raw is not None:
                    if is_blackboard_pointer(raw):
                        key = strip_pointer(raw)
                        key = pname if key == "=" else key
                    else:
                        self.error(f"output port '{pname}' of node '{spec.display_name}' must name a blackboard "
                                   f"entry, not the literal {raw!r}", spec.attr_loc(pname),
                                   hint=f'write {pname}="{{{raw}}}"', code="port-type")
                elif isinstance(info.default, str) and is_blackboard_pointer(info.default):
                    key = strip_pointer(info.default)
                const[pname] = OutputPort(pname, bb, key, info.type)
                values[pname] = _Pointer(key, pname, info.type) if key else None
                continue
            if pname not in values:
                continue  # missing required port: already reported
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
                fn, node, *const.values(), *(ptr.read for _, ptr in dynamic))
        else:  # a port name Python cannot write as a keyword (the function takes **kwargs)
            def call(fn=fn, const=const, dynamic=dynamic, node=node):
                kw = dict(const)
                for name, ptr in dynamic:
                    kw[name] = ptr.read(node)
                return fn(**kw)
            node.call = call
        return node

    def subtree(self, spec: NodeSpec, nt: NodeType, bb: Blackboard, up: Node | None, seg: str,
                stack) -> Node | None:
        ref = spec.ref
        if not ref:
            self.error("SubTree without an ID", spec.loc, hint='add ID="TreeName"', code="subtree")
            return None
        tree = self.doc.trees.get(ref)
        if tree is None:
            hint = self.did_you_mean(ref, self.doc.trees)
            self.error(f"SubTree refers to unknown tree '{ref}'", spec.attr_loc("ID"),
                       hint=hint or f"trees in this file: {', '.join(self.doc.trees) or 'none'}", code="subtree")
            return None
        if ref in stack:
            chain = " -> ".join(stack + (ref,))
            self.error(f"SubTree '{ref}' includes itself ({chain})", spec.loc,
                       hint="a tree cannot contain itself, directly or through other subtrees", code="recursion")
            return None
        autoremap = spec.meta.get("_autoremap", "false").strip() in _TRUE
        path = _join(up, seg)
        child_bb = Blackboard(parent=bb, autoremap=autoremap, name=path)
        remap = dict(spec.ports)
        model = self.doc.models.get(ref)
        if model is not None and not autoremap:
            for p in model.ports:
                if p.name in remap:
                    continue
                if p.default is None or p.default == "":
                    self.error(f"SubTree '{ref}' declares the required port '{p.name}' but this instance "
                               f"does not remap it", spec.loc, hint=f'add {p.name}="{{key}}"', code="missing-port")
                else:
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
        if root_spec is None:
            self.error(f"tree '{ref}' has no root node", tree.loc)
            return node
        child = self.node(root_spec, child_bb, node, root_spec.name or root_spec.id, stack + (ref,))
        node.children = [child] if child is not None else []
        return node

    def attach_conditions(self, node: Node, spec: NodeSpec) -> None:
        from .conditions import attach
        try:
            attach(node, spec)
        except BuildError as exc:
            self.diags.extend(exc.diagnostics)


def child_labels(children: list[NodeSpec]) -> list[str]:
    """Each child's path segment: its name, else its ID (a SubTree's tree ID); repeats get #1, #2..."""
    labels = [c.name or (c.ref if c.id == "SubTree" and c.ref else c.id) for c in children]
    if len(labels) < 2 or len(set(labels)) == len(labels):
        return labels
    return _unique_labels(labels)


def _unique_labels(labels: list[str]) -> list[str]:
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


def build_tree(doc: Document, registry: Registry, *, tree_id: str | None = None, ctx: TreeContext,
               blackboard: Blackboard | None = None):
    """Build the runtime node graph for `tree_id` (default: the document's main tree).

    Returns (root, nodes, blackboard, tree_id). Raises BuildError with every problem found.
    """
    tid = tree_id or doc.main_tree_id()
    if tid is None:
        ids = ", ".join(doc.trees) or "none"
        raise BuildError([Diagnostic("the file has several trees and does not say which one to run", doc.loc,
                                     hint=f"use --tree ID (trees: {ids}) or set main_tree_to_execute",
                                     code="main-tree")])
    if tid not in doc.trees:
        hint = did_you_mean(tid, doc.trees)
        raise BuildError([Diagnostic(f"no tree '{tid}' in the file", doc.loc,
                                     hint=hint or f"trees: {', '.join(doc.trees) or 'none'}", code="main-tree")])
    from .expansion import check_expansion, ensure_recursion_limit
    check_expansion(doc, tid)  # before building it: a 4 KB file can expand to 2^40 nodes
    ensure_recursion_limit()  # building, ticking and halting recurse once or more per level
    bb = blackboard if blackboard is not None else Blackboard(name=tid)
    b = _Builder(doc, registry, ctx)
    root = b.build(tid, bb)
    if b.diags:
        raise BuildError(b.diags)
    return root, b.nodes, bb, tid


__all__ = ["build_tree"]
