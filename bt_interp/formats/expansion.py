"""How big and how deep a tree is once its SubTrees are expanded, computed without expanding it.

A 4 KB file of 40 trees, each using the next one twice, expands to 2^40 nodes: building,
running, `show --expand` or `draw` of it would take all memory.  And a chain of 500
SubTrees is 500 levels deep even though no file nests more than a few elements.  So every
tree's expanded size and depth are computed here, once per tree (memoised over the
SubTree graph, iteratively: no recursion however deep the chain), and a tree past
`MAX_EXPANDED_NODES` nodes or `limits.MAX_DEPTH` levels is refused by `validate`, `load`,
`show` and `draw` alike, with the numbers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

from ..core.errors import Diagnostic, LoadError
from .limits import MAX_DEPTH, ensure_recursion_limit  # noqa: F401 - a name of this module too
from ..core.model import Document, NodeSpec

#: the most nodes a tree may have with its SubTrees expanded (a 10,000-node mission is large)
MAX_EXPANDED_NODES = 1_000_000


@dataclass(frozen=True)
class Expanded:
    """A tree's size (nodes, SubTree nodes included) and depth (levels) with SubTrees expanded."""

    nodes: int
    depth: int


@dataclass
class TreeShape:
    """One tree as written: its nodes (SubTree nodes count one each), its depth, and its SubTree
    nodes that name a tree of the document, with the level each stands at (the root is level 1)."""

    nodes: int
    depth: int
    subtrees: list[tuple[str, int]]


def tree_shape(root: NodeSpec | None, trees: Mapping[str, object]) -> TreeShape:
    """`TreeShape` of one tree, level by level (no recursion however deep)."""
    if root is None:
        return TreeShape(0, 0, [])
    nodes = 0
    depth = 0
    subtrees: list[tuple[str, int]] = []
    level = [root]
    while level:
        depth += 1
        nodes += len(level)
        nxt: list[NodeSpec] = []
        for n in level:
            if n.id == "SubTree" and n.ref is not None and n.ref in trees:
                subtrees.append((n.ref, depth))
            elif n.children:
                nxt += n.children
        level = nxt
    return TreeShape(nodes, depth, subtrees)


def _shapes(doc: Document, shapes: dict[str, TreeShape] | None) -> dict[str, TreeShape]:
    if shapes is not None:
        return shapes
    return {tid: tree_shape(t.root, doc.trees) for tid, t in doc.trees.items()}


def expand_sizes(doc: Document, shapes: dict[str, TreeShape] | None = None) -> dict[str, Expanded]:
    """Every tree's expanded size and depth (trees in a SubTree cycle: as if the cycle were cut).

    `shapes`: each tree's `TreeShape` when the caller already walked the trees (`bt_interp.loading.rules`)."""
    shapes = _shapes(doc, shapes)
    done: dict[str, Expanded] = {}
    state: dict[str, int] = {}
    for start in doc.trees:
        if start in state:
            continue
        # iterative post-order over the SubTree graph
        stack: list[tuple[str, int]] = [(start, 0)]
        state[start] = 1
        while stack:
            tid, i = stack[-1]
            nxt = shapes[tid].subtrees
            if i < len(nxt):
                stack[-1] = (tid, i + 1)
                r = nxt[i][0]
                if r not in state:
                    state[r] = 1
                    stack.append((r, 0))
                continue
            stack.pop()
            state[tid] = 2
            done[tid] = _measure(shapes[tid], done)
    return done


def _measure(shape: TreeShape, done: dict[str, Expanded]) -> Expanded:
    """Size and depth of one tree, its SubTrees' already in `done` (a SubTree in a cycle counts as one node)."""
    nodes, depth = shape.nodes, shape.depth
    for ref, d in shape.subtrees:
        sub = done.get(ref)
        if sub is not None:
            nodes += sub.nodes
            if d + sub.depth > depth:
                depth = d + sub.depth
    return Expanded(nodes, depth)


def expansion_diagnostics(doc: Document, tree_id: str | None = None,
                          shapes: dict[str, TreeShape] | None = None) -> list[Diagnostic]:
    """A located error for each tree (only `tree_id` when given) past the expanded size or depth."""
    shapes = _shapes(doc, shapes)
    sizes = expand_sizes(doc, shapes)
    ids = [tree_id] if tree_id in doc.trees else list(doc.trees)
    # report a tree only when no tree that uses it is itself too large (one error, at the top)
    users: dict[str, list[str]] = {}
    for tid in ids:
        for r, _ in shapes[tid].subtrees:
            users.setdefault(r, []).append(tid)
    diags = []
    for tid in ids:
        e = sizes.get(tid)
        if e is None:
            continue
        too_big = e.nodes > MAX_EXPANDED_NODES
        too_deep = e.depth > MAX_DEPTH
        if not (too_big or too_deep):
            continue
        if tree_id is None and any(_over(sizes.get(u)) for u in users.get(tid, ())):
            continue
        loc = doc.trees[tid].loc
        if too_big:
            diags.append(Diagnostic(
                f"tree '{tid}' has {e.nodes:,} nodes with its SubTrees expanded (the limit is "
                f"{MAX_EXPANDED_NODES:,})", loc,
                hint="a SubTree used several times is copied each time; use it fewer times",
                code="expansion-limit"))
        if too_deep:
            diags.append(Diagnostic(
                f"tree '{tid}' is {e.depth:,} levels deep with its SubTrees expanded (the limit is "
                f"{MAX_DEPTH})", loc, hint="make the chain of SubTrees shorter", code="depth-limit"))
    return diags


def _over(e: Expanded | None) -> bool:
    return e is not None and (e.nodes > MAX_EXPANDED_NODES or e.depth > MAX_DEPTH)


def check_expansion(doc: Document, tree_id: str | None = None) -> None:
    """Raise LoadError when `tree_id` (default: every tree) is too large or too deep expanded."""
    diags = expansion_diagnostics(doc, tree_id)
    if diags:
        raise LoadError(diags)


__all__ = ["MAX_EXPANDED_NODES", "Expanded", "TreeShape", "tree_shape", "expand_sizes", "expansion_diagnostics",
           "check_expansion", "ensure_recursion_limit"]
