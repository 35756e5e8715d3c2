"""Semantic checks of a parsed Document against a registry (what `btrun validate` reports).

Structure and schema problems are found by the readers and `bt_interp.schema`; this
module checks meaning: node IDs (registry, loaded plugins, the file's TreeNodesModel),
child counts, unknown and missing ports, constant port values against declared types,
SubTree references and remapping, recursion, the main tree, scripts.  Every problem is
a located `Diagnostic`; nothing is raised.
"""

from __future__ import annotations

from typing import Any, Callable, Iterable

from .errors import Diagnostic, ScriptError, did_you_mean
from .model import Document, NodeModel, NodeSpec, TreeSpec
from .ports import ConversionError, convert, is_blackboard_pointer
from .registry import NodeType, Registry

#: BT.CPP v3 node IDs and what replaces them in v4
V3_RENAMES = {
    "SequenceStar": "SequenceWithMemory",
    "SubTreePlus": "SubTree",
    "RetryUntilSuccesful": "RetryUntilSuccessful",
    "BlackboardCheckInt": "ScriptCondition (or a Precondition)",
    "BlackboardCheckDouble": "ScriptCondition (or a Precondition)",
    "BlackboardCheckString": "ScriptCondition (or a Precondition)",
    "BlackboardCheckBool": "ScriptCondition (or a Precondition)",
}

_MODEL_TYPES = {
    "int": int, "unsigned": int, "unsigned int": int, "long": int, "unsigned long": int, "int64_t": int,
    "uint64_t": int, "int32_t": int, "uint32_t": int, "size_t": int, "short": int, "uint16_t": int,
    "int16_t": int, "uint8_t": int, "int8_t": int, "double": float, "float": float, "bool": bool,
}

_KIND_CHILDREN = {"Action": (0, 0), "Condition": (0, 0), "Decorator": (1, 1), "SubTree": (0, 0),
                  "Control": (1, None)}


def check_document(doc: Document, registry: Registry, *, tree_id: str | None = None) -> list[Diagnostic]:
    """Every semantic problem in the document (all trees, not only the main one)."""
    return _Checker(doc, registry).run(tree_id)


class _Checker:
    def __init__(self, doc: Document, registry: Registry):
        self.doc = doc
        self.registry = registry
        self.diags: list[Diagnostic] = []
        try:
            from .script import compile_script
            self.compile_script: Callable[..., Any] | None = compile_script
        except ImportError:
            self.compile_script = None

    def err(self, msg, loc, hint=None, code="error", severity="error"):
        self.diags.append(Diagnostic(msg, loc, hint, severity=severity, code=code))

    def run(self, tree_id: str | None) -> list[Diagnostic]:
        doc = self.doc
        main = tree_id or doc.main_tree
        if main and main not in doc.trees:
            hint = did_you_mean(main, doc.trees)
            self.err(f"main tree '{main}' is not defined", doc.loc,
                     hint=hint or f"trees: {', '.join(doc.trees) or 'none'}", code="main-tree")
        for tree in doc.trees.values():
            if tree.root is not None:
                for spec in tree.root.walk():
                    self.node(spec, tree)
        self.recursion()
        return self.diags

    # -- one node ---------------------------------------------------------------------
    def node(self, spec: NodeSpec, tree: TreeSpec) -> None:
        nt = self.registry.get(spec.id)
        model = self.doc.models.get(spec.id)
        if spec.id == "SubTree":
            self.subtree(spec)
        elif nt is not None:
            self.children(spec, nt.min_children, nt.max_children, nt.kind)
            self.ports_registered(spec, nt)
            script_port = getattr(nt.cls, "SCRIPT_PORT", None) if nt.cls is not None else None
            if script_port and script_port in spec.ports and self.compile_script is not None:
                try:
                    self.compile_script(spec.ports[script_port], spec.attr_loc(script_port))
                except ScriptError as exc:
                    self.diags.extend(exc.diagnostics)
        elif model is not None:
            lo, hi = _KIND_CHILDREN.get(model.kind, (0, None))
            self.children(spec, lo, hi, model.kind)
            self.ports_model(spec, model)
        else:
            self.unknown(spec)
        self.scripts(spec)

    def unknown(self, spec: NodeSpec) -> None:
        if spec.id in V3_RENAMES:
            self.err(f"'{spec.id}' is a BehaviorTree.CPP v3 node", spec.loc,
                     hint=f"in v4 use {V3_RENAMES[spec.id]} (`btrun convert --from-v3` rewrites the file)",
                     code="v3")
            return
        if spec.id in self.doc.trees:
            self.err(f"unknown node '{spec.id}'; a tree of that name exists", spec.loc,
                     hint=f'in BT.CPP v4 a subtree is written <SubTree ID="{spec.id}"/>', code="unknown-node")
            return
        known = list(self.registry.ids()) + list(self.doc.models)
        close = did_you_mean(spec.id, known)
        where = "declare it in <TreeNodesModel> (or a --models palette) or load its plugin with --plugin"
        hint = f"{close} ({where})" if close else where
        self.err(f"unknown node '{spec.id}'", spec.loc, hint=hint, code="unknown-node")

    def children(self, spec: NodeSpec, lo: int, hi: int | None, kind: str) -> None:
        n = len(spec.children)
        if spec.id == "ReactiveSequence" and sum(c.id == "AsyncSequence" for c in spec.children) > 1:
            self.err("a ReactiveSequence cannot have more than one AsyncSequence child (as in BT.CPP)",
                     spec.loc, code="children")
        if n >= lo and (hi is None or n <= hi):
            return
        if hi == 0:
            what = {"Action": "an action", "Condition": "a condition"}.get(kind, f"'{spec.id}'")
            self.err(f"{what} '{spec.id}' cannot have children (it has {n})", spec.loc, code="children")
        else:
            if hi is None:
                need = f"at least {lo}"
            elif lo == hi:
                need = f"exactly {lo}"
            else:
                need = f"{lo} to {hi}"
            self.err(f"'{spec.id}' needs {need} child{'ren' if (hi or lo) != 1 else ''}, it has {n}",
                     spec.loc, code="children")

    def ports_registered(self, spec: NodeSpec, nt: NodeType) -> None:
        for pname, raw in spec.ports.items():
            info = nt.ports.get(pname)
            if info is None:
                hint = did_you_mean(pname, nt.ports)
                self.err(f"node '{spec.id}' has no port '{pname}'", spec.attr_loc(pname),
                         hint=hint or f"its ports: {', '.join(nt.ports) or 'none'}", code="unknown-port")
                continue
            if is_blackboard_pointer(raw):
                continue
            if info.direction == "output":
                self.err(f"output port '{pname}' of '{spec.id}' must name a blackboard entry, not {raw!r}",
                         spec.attr_loc(pname), hint=f'write {pname}="{{{raw}}}"', code="port-type")
                continue
            if info.type is not None:
                try:
                    convert(raw, info.type)
                except ConversionError as exc:
                    self.err(f"port '{pname}' of '{spec.id}': {exc} (expected {info.type_name})",
                             spec.attr_loc(pname), hint="write a value of the port's type, or {key}",
                             code="port-type")
        for pname, info in nt.ports.items():
            if info.required and pname not in spec.ports:
                self.err(f"node '{spec.display_name}' ({spec.id}) is missing the required port '{pname}'",
                         spec.loc, hint=f'add {pname}="..."', code="missing-port")

    def ports_model(self, spec: NodeSpec, model: NodeModel) -> None:
        declared = {p.name: p for p in model.ports}
        for pname, raw in spec.ports.items():
            p = declared.get(pname)
            if p is None:
                hint = did_you_mean(pname, declared)
                self.err(f"node '{spec.id}' has no port '{pname}' in its TreeNodesModel", spec.attr_loc(pname),
                         hint=hint or f"declared ports: {', '.join(declared) or 'none'}", code="unknown-port")
                continue
            tp = _MODEL_TYPES.get((p.type or "").strip())
            if tp is not None and not is_blackboard_pointer(raw) and p.direction == "input":
                try:
                    convert(raw, tp)
                except ConversionError as exc:
                    self.err(f"port '{pname}' of '{spec.id}': {exc} (declared {p.type})", spec.attr_loc(pname),
                             hint="write a value of the declared type, or {key}", code="port-type")

    def subtree(self, spec: NodeSpec) -> None:
        if spec.children:
            self.err("a SubTree node cannot have children", spec.loc, code="children")
        ref = spec.ref
        if not ref:
            self.err("SubTree without an ID", spec.loc, hint='add ID="TreeName"', code="subtree")
            return
        if ref not in self.doc.trees:
            hint = did_you_mean(ref, self.doc.trees)
            self.err(f"SubTree refers to unknown tree '{ref}'", spec.attr_loc("ID"),
                     hint=hint or f"trees: {', '.join(self.doc.trees) or 'none'}", code="subtree")
            return
        model = self.doc.models.get(ref)
        autoremap = spec.meta.get("_autoremap", "false").strip() in ("true", "True", "1")
        if model is not None and not autoremap:
            declared = {p.name for p in model.ports}
            for p in model.ports:
                if p.name not in spec.ports and not p.default:
                    self.err(f"SubTree '{ref}' declares the required port '{p.name}', not remapped here",
                             spec.loc, hint=f'add {p.name}="{{key}}"', code="missing-port")
            for pname in spec.ports:
                if declared and pname not in declared:
                    hint = did_you_mean(pname, declared)
                    self.err(f"SubTree '{ref}' has no port '{pname}' in its model", spec.attr_loc(pname),
                             hint=hint or f"declared ports: {', '.join(sorted(declared))}",
                             severity="warning", code="unknown-port")

    def scripts(self, spec: NodeSpec) -> None:
        if not spec.conditions:
            return
        if self.compile_script is None:
            return
        for attr, code in spec.conditions.items():
            try:
                self.compile_script(code, spec.attr_loc(attr))
            except ScriptError as exc:
                self.diags.extend(exc.diagnostics)

    # -- whole document ---------------------------------------------------------------
    def recursion(self) -> None:
        edges: dict[str, list[NodeSpec]] = {}
        for tid, tree in self.doc.trees.items():
            refs = []
            if tree.root is not None:
                refs = [s for s in tree.root.walk() if s.id == "SubTree" and s.ref in self.doc.trees]
            edges[tid] = refs
        state: dict[str, int] = {}
        reported: set[str] = set()

        def visit(tid: str, chain: list[str]) -> None:
            state[tid] = 1
            for s in edges.get(tid, ()):
                nxt = s.ref
                if nxt is None:
                    continue  # a SubTree without an ID, reported on its own
                if state.get(nxt) == 1:
                    cyc = chain[chain.index(nxt):] + [nxt] if nxt in chain else [tid, nxt]
                    key = "->".join(sorted(set(cyc)))
                    if key not in reported:
                        reported.add(key)
                        self.err(f"SubTree recursion: {' -> '.join(cyc)}", s.loc,
                                 hint="a tree cannot contain itself, directly or through other subtrees",
                                 code="recursion")
                elif state.get(nxt) is None:
                    visit(nxt, chain + [nxt])
            state[tid] = 2

        for tid in self.doc.trees:
            if state.get(tid) is None:
                visit(tid, [tid])


def known_ids(registry: Registry, docs: Iterable[Document] = ()) -> list[str]:
    ids = list(registry.ids())
    for d in docs:
        ids += list(d.models)
    return ids


__all__ = ["check_document", "V3_RENAMES"]
