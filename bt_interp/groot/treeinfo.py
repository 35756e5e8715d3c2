"""A built tree as BT.CPP sees it: its subtree instances, node UIDs and full paths, and the XML
that BT.CPP's `WriteTreeToXML(tree, add_metadata=true, add_builtin_models=true)` writes for it.

UIDs are bt_interp's `node.uid`: BT.CPP's pre-order creation order with SubTrees expanded in
place, starting at 1. Subtree instances come in the order BT.CPP creates them (the main tree,
then each SubTree as the pre-order walk meets it); a SubTree node belongs to its parent's
instance. Full paths follow BT.CPP 4.8: `prefix + name`, plus `::UID` when the node has no name
of its own (its name is its ID); a subtree instance is named by the SubTree's `name`, else
`TreeID::UID`, below its parent instance's path.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from .models import BUILTIN_MODELS

_PRE = ("_failureIf", "_successIf", "_skipIf", "_while")
_POST = ("_onHalted", "_onFailure", "_onSuccess", "_post")


@dataclass
class Subtree:
    """One subtree instance: BT.CPP's `Tree::Subtree`."""

    instance_name: str          # "" for the main tree
    tree_id: str
    blackboard: Any
    nodes: list = field(default_factory=list)

    @property
    def key(self) -> str:
        """The name a BLACKBOARD request uses for it (BT.CPP: instance name, else tree ID)."""
        return self.instance_name or self.tree_id


@dataclass
class TreeInfo:
    subtrees: list[Subtree]
    fullpath: dict[int, str]     # uid -> BT.CPP fullPath()
    by_uid: dict[int, Any]       # uid -> runtime node

    def ordered_nodes(self) -> list:
        """Nodes in the status-buffer order: subtree by subtree, creation order in each."""
        return [n for s in self.subtrees for n in s.nodes]


def _spec_name(node) -> str | None:
    spec = node._spec
    return spec.name if spec is not None else (node.name if node.name != node.node_id else None)


def tree_info(tree) -> TreeInfo:
    root = tree.root
    main = Subtree("", tree.tree_id, tree.blackboard)
    subtrees = [main]
    fullpath: dict[int, str] = {}
    by_uid: dict[int, Any] = {}

    def walk(node, sub: Subtree, prefix: str) -> None:
        sub.nodes.append(node)
        by_uid[node.uid] = node
        name = _spec_name(node)
        if node.KIND == "SubTree":
            ref = getattr(node, "subtree_id", "") or node.node_id
            inst = name if name else ref
            fullpath[node.uid] = prefix + inst + (f"::{node.uid}" if inst == ref else "")
            path = (sub.instance_name + "/" if sub.instance_name else "") + (name if name else f"{ref}::{node.uid}")
            child_bb = node.children[0].blackboard if node.children else node.blackboard
            new = Subtree(path, ref, child_bb)
            subtrees.append(new)
            for c in node.children:
                walk(c, new, path + "/")
            return
        inst = name if name else node.node_id
        fullpath[node.uid] = prefix + inst + (f"::{node.uid}" if inst == node.node_id else "")
        for c in node.children:
            walk(c, sub, prefix)

    walk(root, main, "")
    return TreeInfo(subtrees, fullpath, by_uid)


# -- XML, printed as tinyxml2's XMLPrinter prints it --------------------------------------------
def _attr(s: str) -> str:
    return (s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;")
            .replace("'", "&apos;"))


def _text(s: str) -> str:
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def _model_of(node_id: str, registry) -> tuple[str, tuple] | None:
    """(kind, ports) of one node ID: BT.CPP's table for its built-ins, else our registry's."""
    if node_id in BUILTIN_MODELS:
        return BUILTIN_MODELS[node_id]
    nt = registry.get(node_id) if registry is not None else None
    if nt is None:
        return None
    return nt.kind, tuple(_port_model(p) for p in nt.ports.values())


def _port_model(p) -> tuple:
    from ..nodes.ports import type_name
    tp = "BT::AnyTypeAllowed" if p.type is None else type_name(p.type)
    return (p.direction, p.name, tp, p.default_string or None, p.description or "")


def node_attributes(node, registry) -> list[tuple[str, str]]:
    """The attributes BT.CPP writes for a node after name/ID and `_uid`: its port remappings (with
    the defaults it filled in), then its pre- and post-conditions."""
    spec = node._spec
    ports = dict(spec.ports) if spec is not None else {}
    out = list(ports.items())
    if node.KIND != "SubTree":
        model = _model_of(node.node_id, registry)
        for direction, name, _tp, default, _desc in (model[1] if model else ()):
            if not default or name in ports:
                continue
            if direction != "output" or (len(default) >= 3 and default[0] == "{" and default[-1] == "}"):
                out.append((name, default))
    conds = spec.conditions if spec is not None else {}
    for a in _PRE + _POST:
        if a in conds:
            out.append((a, conds[a]))
    return out


def write_tree_xml(tree, registry=None, info: TreeInfo | None = None) -> str:
    """BT.CPP's `WriteTreeToXML(tree, true, true)` for a bt_interp tree (Groot2's FULLTREE, the
    header of a `.btlog`, the SQLite logger's Definitions)."""
    info = info or tree_info(tree)
    if registry is None:
        registry = getattr(tree, "registry", None)
    out = ['<root BTCPP_format="4">']

    def element(node, depth: int) -> None:
        ind = "    " * depth
        if node.KIND == "SubTree":
            ref = getattr(node, "subtree_id", "") or node.node_id
            head = f'<SubTree ID="{_attr(ref)}" _fullpath="{_attr(info.fullpath[node.uid])}"'
        else:
            head = f'<{node.node_id} name="{_attr(node.name)}"'
        head += f' _uid="{node.uid}"'
        for k, v in node_attributes(node, registry):
            head += f' {k}="{_attr(v)}"'
        kids = [] if node.KIND == "SubTree" else node.children
        if not kids:
            out.append(f"{ind}{head}/>")
            return
        out.append(f"{ind}{head}>")
        for c in kids:
            element(c, depth + 1)
        out.append(f"{ind}</{node.node_id}>")

    for sub in info.subtrees:
        out.append(f'    <BehaviorTree ID="{_attr(sub.tree_id)}" _fullpath="{_attr(sub.instance_name)}">')
        if sub.nodes:
            element(sub.nodes[0], 2)  # the instance's root: the first node it created
        out.append("    </BehaviorTree>")
    out.append("    <TreeNodesModel>")
    used = {n.node_id for n in tree.nodes}
    ids = set(BUILTIN_MODELS)
    if registry is not None:
        ids.update(nt.id for nt in registry if not nt.builtin)
        ids.update(i for i in used if registry.get(i) is not None)
    for node_id in sorted(ids):
        model = _model_of(node_id, registry)
        if model is None:
            continue
        kind, ports = model
        if not ports:
            out.append(f'        <{kind} ID="{_attr(node_id)}"/>')
            continue
        out.append(f'        <{kind} ID="{_attr(node_id)}">')
        for direction, name, tp, default, desc in ports:
            tag = direction + "_port"
            a = f'<{tag} name="{_attr(name)}"'
            if tp:
                a += f' type="{_attr(tp)}"'
            if default:
                a += f' default="{_attr(default)}"'
            out.append(f"            {a}>{_text(desc)}</{tag}>" if desc else f"            {a}/>")
        out.append(f"        </{kind}>")
    out.append("    </TreeNodesModel>")
    out.append("</root>")
    return "\n".join(out) + "\n"


__all__ = ["Subtree", "TreeInfo", "tree_info", "write_tree_xml", "node_attributes"]
