"""The data form of a model: plain dicts, lists and strings, shaped as the YAML format writes
a tree (docs/yaml-format.md).  It is what `formats.yaml` dumps and what `bt_interp.formats.schema` checks
(schemas/tree.schema.json), for a file of either format, so both import it from here.
"""

from __future__ import annotations

import gc
from typing import Any

from ..core.model import Document, NodeModel, NodeSpec
from .xml import own_models, own_trees


def node_to_data(node: NodeSpec, shallow: bool = False) -> Any:
    """One node in the data form: "ID", {ID: [children]} or {ID: {attributes}}.

    `shallow`: the node's children become an empty list (the form stays that of a node with
    children), for checking one node on its own (`schema.validate_document` with shapes).
    """
    kind_hint = node.kind_hint
    if kind_hint:
        key = kind_hint
        body: dict[str, Any] = {"ID": node.id}
    else:
        key = node.id
        ref = node.ref
        if ref is None and node.name is None and not node.ports and not node.conditions and not node.meta:
            # the common case: no attributes at all
            children = node.children
            return {key: [] if shallow else [node_to_data(c) for c in children]} if children else key
        body = {"ID": ref} if ref is not None else {}
    if node.name is not None:
        body["name"] = node.name
    if node.ports:
        body.update(node.ports)
    if node.conditions:
        body.update(node.conditions)
    if node.meta:
        body.update(node.meta)
    children = node.children
    if children:
        kids = [] if shallow else [node_to_data(c) for c in children]
        if not body:
            return {key: kids}
        body["children"] = kids
    if not body:
        return key
    return {key: body}


def model_to_data(model: NodeModel) -> dict[str, Any]:
    out: dict[str, Any] = {"kind": model.kind}
    if model.description is not None:
        out["description"] = model.description
    if model.ports:
        ports: dict[str, Any] = {}
        for p in model.ports:
            if p.type is None and p.default is None and p.description is None:
                ports[p.name] = p.direction
            else:
                spec: dict[str, Any] = {}
                if p.direction != "input":
                    spec["direction"] = p.direction
                if p.type is not None:
                    spec["type"] = p.type
                if p.default is not None:
                    spec["default"] = p.default
                if p.description is not None:
                    spec["description"] = p.description
                ports[p.name] = spec
        out["ports"] = ports
    if model.meta:
        out["meta"] = dict(model.meta)
    return out


def to_data(doc: Document, own_only: bool = False, *, shallow: bool = False) -> dict[str, Any]:
    """The document as plain data (dicts, lists, strings): the YAML structure, the schema's form.

    With `own_only`, trees and models merged in from includes are left out (for writing the file).
    With `shallow`, each tree's root has its children emptied (see `node_to_data`).
    """
    gc_was_enabled = gc.isenabled()
    gc.disable()  # thousands of small containers that all survive: skip the GC passes
    try:
        return _to_data(doc, own_only, shallow)
    finally:
        if gc_was_enabled:
            gc.enable()


def _to_data(doc: Document, own_only: bool, shallow: bool) -> dict[str, Any]:
    out: dict[str, Any] = {}
    if doc.format_version is not None:
        out["btcpp_format"] = doc.format_version
    if doc.main_tree is not None:
        out["main_tree"] = doc.main_tree
    if doc.includes:
        out["includes"] = [inc.path if inc.ros_pkg is None else {"path": inc.path, "ros_pkg": inc.ros_pkg}
                           for inc in doc.includes]
    if doc.meta:
        out["meta"] = dict(doc.meta)
    trees = own_trees(doc) if own_only else list(doc.trees.values())
    tdata: dict[str, Any] = {}
    for tree in trees:
        t: dict[str, Any] = dict(tree.meta)
        if tree.root is not None:
            root = node_to_data(tree.root, shallow)
            if isinstance(root, str):
                t[root] = None
            else:
                t.update(root)
        tdata[tree.id] = t
    out["trees"] = tdata
    models = own_models(doc) if own_only else list(doc.models.values())
    if models:
        out["models"] = {m.id: model_to_data(m) for m in models}
    return out


__all__ = ["to_data", "node_to_data", "model_to_data"]
