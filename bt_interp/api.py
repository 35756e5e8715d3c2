"""`load` and `loads`: file or text -> validated model -> runnable `Tree`."""

from __future__ import annotations

import os
from typing import Any, Mapping, Sequence

from .engine.blackboard import Blackboard
from .loading.build import build_tree
from .core.gcpause import no_gc as _no_gc
from .core.model import Document
from .engine.registry import Registry
from .engine.tree import Tree, make_context


def loads(text: str | bytes, registry: Registry | None = None, format: str = "xml", *,
          tree_id: str | None = None, backend: Any = None, clock: Any = None, strict: bool = False,
          blackboard: Mapping[str, Any] | None = None, path: str | None = None, validate: bool = True) -> Tree:
    """Parse tree text (BT.CPP v4 XML, or YAML with format="yaml") and build it.

    `backend` is what plugins receive as `vehicle`; `clock` defaults to wall time;
    `blackboard` gives initial entries of the root blackboard; `strict=True` makes a
    plugin exception fatal (NodeExecutionError) instead of a FAILURE.
    """
    from . import formats

    with _no_gc():
        doc, shapes = formats.parse_with_shapes(text, path=path, format=format) if validate else \
            (formats.parse(text, path=path, format=format), None)
        return _build(doc, shapes, registry, tree_id=tree_id, backend=backend, clock=clock, strict=strict,
                      blackboard=blackboard, validate=validate)


def load(path: str, registry: Registry | None = None, *, tree_id: str | None = None, backend: Any = None,
         clock: Any = None, strict: bool = False, blackboard: Mapping[str, Any] | None = None,
         validate: bool = True, include_roots: Sequence[str | os.PathLike[str]] = ()) -> Tree:
    """Read a tree file (.xml or .yaml/.yml; `<include>`s resolved relative to it) and build it.

    Included files must be inside the file's folder or `include_roots` (`bt_interp.core.confine`)."""
    from . import formats

    with _no_gc():
        doc, shapes = formats.load_file_with_shapes(str(path), include_roots=include_roots) if validate else \
            (formats.load_file(str(path), include_roots=include_roots), None)
        return _build(doc, shapes, registry, tree_id=tree_id, backend=backend, clock=clock, strict=strict,
                      blackboard=blackboard, validate=validate)


def build(doc: Document, registry: Registry | None = None, *, tree_id: str | None = None, backend: Any = None,
          clock: Any = None, strict: bool = False, blackboard: Mapping[str, Any] | None = None,
          validate: bool = True) -> Tree:
    """Build a runnable Tree from a parsed Document."""
    return _build(doc, None, registry, tree_id=tree_id, backend=backend, clock=clock, strict=strict,
                  blackboard=blackboard, validate=validate)


def _build(doc: Document, shapes: list[Any] | None, registry: Registry | None, *, tree_id: str | None, backend: Any,
           clock: Any, strict: bool, blackboard: Mapping[str, Any] | None, validate: bool) -> Tree:
    """`build`, given the node shapes when the reader collected them (for the schema check)."""
    registry = registry if registry is not None else Registry()
    with _no_gc():
        # the rules btrun validate reports from, with runnable=True; validate=False skips the schema only
        from .loading.validation import raise_for_errors
        warnings = raise_for_errors(doc, registry, shapes=shapes, tree_id=tree_id, schema=validate,
                                    known_keys=tuple(blackboard or ()))
        ctx = make_context(clock, backend, strict)
        bb = Blackboard(name=tree_id or doc.main_tree_id() or "")
        if blackboard:
            for k, v in blackboard.items():
                bb[k] = v
        root, nodes, bb, tid = build_tree(doc, registry, tree_id=tree_id, ctx=ctx, blackboard=bb, checked=True)
        tree = Tree(root, nodes, bb, ctx, tree_id=tid, document=doc)
        tree.registry = registry  # what Groot2's node models are written from (bt_interp.groot)
        # what `validate` warns about how the file is read (no BTCPP_format, v3 names), as BT.CPP warns
        # when it loads a file without BTCPP_format: `btrun` prints them (set here: tree.py is the engine's)
        setattr(tree, "load_warnings", warnings)
        return tree


__all__ = ["load", "loads", "build"]
