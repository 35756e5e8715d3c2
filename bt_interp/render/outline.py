"""`btrun show`: a tree as a unicode outline (node IDs, names, ports), optionally with statuses."""

from __future__ import annotations

from ..core.errors import printable
from ..core.model import Document, NodeSpec

SYMBOLS = {
    "Sequence": "→", "SequenceWithMemory": "→*", "ReactiveSequence": "→", "AsyncSequence": "→",
    "Fallback": "?", "ReactiveFallback": "?", "AsyncFallback": "?",
    "Parallel": "⇉", "ParallelAll": "⇉",
}
STATUS_MARK = {"SUCCESS": "✔", "FAILURE": "✘", "RUNNING": "⋯", "IDLE": " ", "SKIPPED": "-"}


def _label(spec: NodeSpec) -> str:
    sym = SYMBOLS.get(spec.id)
    head = f"{sym} {spec.id}" if sym else spec.id
    if spec.id == "SubTree":
        head = f"SubTree ▸ {spec.ref}"
    if spec.name and spec.name != spec.id:
        head += f' "{spec.name}"'
    attrs = [f"{k}={v}" for k, v in spec.ports.items()]
    attrs += [f"{k}={v}" for k, v in spec.conditions.items()]
    if spec.meta.get("_autoremap"):
        attrs.append(f"_autoremap={spec.meta['_autoremap']}")
    if attrs:
        head += "  (" + ", ".join(attrs) + ")"
    return printable(head)  # one line, whatever the names and values hold


def outline(doc: Document, tree_id: str | None = None, *, expand_subtrees: bool = False,
            statuses: dict[str, str] | None = None) -> str:
    """The outline of one tree (default: main tree; all trees if the file does not say)."""
    main = doc.main_tree_id()
    ids = [tree_id] if tree_id else ([main] if main else list(doc.trees))
    lines: list[str] = []
    for tid in ids:
        tree = doc.trees[tid]
        lines.append(f"BehaviorTree {tid}" + ("  [main]" if tid == doc.main_tree_id() and len(doc.trees) > 1 else ""))
        if tree.root is not None:
            _walk(doc, tree.root, "", True, lines, expand_subtrees, (tid,))
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def _walk(doc, spec, prefix, last, lines, expand, stack):
    branch = "└── " if last else "├── "
    lines.append(prefix + branch + _label(spec))
    child_prefix = prefix + ("    " if last else "│   ")
    kids = list(spec.children)
    if expand and spec.id == "SubTree" and spec.ref in doc.trees and spec.ref not in stack:
        sub = doc.trees[spec.ref].root
        if sub is not None:
            kids = [sub]
            stack = stack + (spec.ref,)
    for i, c in enumerate(kids):
        _walk(doc, c, child_prefix, i == len(kids) - 1, lines, expand, stack)


def reported_status(node) -> str:
    """What the node last reported (a completed node reset to IDLE shows its result), while the tree
    is observed; a tree nothing listens to keeps no reported status (`bt_interp.engine.fastpath`'s
    unobserved code): its stored status then."""
    ctx = getattr(node, "ctx", None)
    heard = ctx is not None and (ctx.emit is not None or ctx.sink is not None)
    st = (getattr(node, "_last", None) if heard else None) or node.status
    return str(st.value)


def live_outline(tree) -> str:
    """The runtime tree with each node's last status (for --live)."""
    lines: list[str] = []

    def walk(node, prefix, last):
        st = reported_status(node)
        sym = SYMBOLS.get(node.node_id, "")
        label = printable(f"{sym + ' ' if sym else ''}{node.name}")
        lines.append(f"{prefix}{'└── ' if last else '├── '}{STATUS_MARK.get(st, '?')} {label}  [{st}]")
        p = prefix + ("    " if last else "│   ")
        for i, c in enumerate(node.children):
            walk(c, p, i == len(node.children) - 1)

    walk(tree.root, "", True)
    return "\n".join(lines)


__all__ = ["outline", "live_outline", "reported_status", "SYMBOLS"]
