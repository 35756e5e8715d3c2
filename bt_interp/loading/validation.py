"""`bt_interp.validate`: every problem of a tree file, the way `load` judges it.

One pipeline, used by `bt_interp.validate`, `btrun validate` and `load`/`loads`/`build`:

1. read (the file and its includes, or the text): a file that cannot be read or parsed ends here;
2. the JSON Schema (`bt_interp.formats.schema`): the document's shape;
3. the semantic rules (`bt_interp.loading.rules`), over every tree of the document;
4. BT.CPP v3 constructs (`formats.v3.explain`): a problem at a v3 construct is reported as that
   construct, with its v4 replacement.

`load` refuses a tree exactly when this reports an error with `runnable=True`; plain validation
differs only in that a node declared in a TreeNodesModel needs no implementation here and a file
of several trees needs no main tree (see `bt_interp.loading.rules`).
"""

from __future__ import annotations

import os
from typing import Any, Collection, Mapping, Sequence

from ..core.errors import BuildError, Diagnostic, LoadError
from ..core.model import Document, NodeModel, NodeSpec
from ..engine.registry import Registry

__all__ = ["validate", "judge", "raise_for_errors"]


def validate(source: str | bytes | os.PathLike[str], *, registry: Registry | None = None,
             plugins: Sequence[str] = (), models: Mapping[str, NodeModel] | None = None,
             include_roots: Sequence[str | os.PathLike[str]] = (), tree_id: str | None = None,
             format: str | None = None, path: str | None = None, runnable: bool = False,
             warnings: bool = True, resolve_includes: bool = True) -> list[Diagnostic]:
    """Every problem in a tree file or text, located, in file order; an empty list when it is clean.

    `source`: a path (`os.PathLike`, or a `str`), or the tree text itself (`bytes`, or a `str`
    that starts with `<`, or holds a line break and names no file); text is not read for includes, and `path` names it
    in the diagnostics.  `registry`: the node types (default: BT.CPP's built-ins); `plugins`:
    modules or files to load into it first.  `models`: more node declarations (NodeModel by ID,
    e.g. a Groot palette's).  `include_roots`: folders besides the file's own whose files it may
    include.  `tree_id`: the tree to check as the one to run (default `main_tree_to_execute`).
    `runnable=True`: judge as `load` does (every node implemented, a main tree chosen).
    `warnings=False`: errors only.  Nothing is raised for a bad tree: it is all in the list.
    """
    reg = registry if registry is not None else Registry()
    for p in plugins:
        reg.load_plugin(p)
    from .. import formats
    try:
        if isinstance(source, bytes) or (isinstance(source, str) and _is_text(source)):
            doc, shapes = formats.parse_with_shapes(source, path=path, format=format)
        elif resolve_includes:
            doc, shapes = formats.load_file_with_shapes(os.fspath(source), include_roots=include_roots)
        else:
            doc, shapes = formats.load_file(os.fspath(source), resolve_includes=False,
                                            include_roots=include_roots), None
    except LoadError as exc:
        diags = list(exc.diagnostics)
    else:
        diags, _ = judge(doc, reg, shapes=shapes, tree_id=tree_id, runnable=runnable, models=models)
    if not warnings:
        diags = [d for d in diags if d.severity == "error"]
    return diags


def _is_text(source: str) -> bool:
    if source.lstrip("\ufeff \t\r\n").startswith("<"):
        return True
    return "\n" in source and not os.path.lexists(source)  # a file name may hold a line break


def judge(doc: Document, registry: Registry, *, shapes: list[Any] | None = None, tree_id: str | None = None,
          runnable: bool = False, models: Mapping[str, NodeModel] | None = None, schema: bool = True,
          known_keys: Collection[str] = ()) -> tuple[list[Diagnostic], bool]:
    """Steps 2-4 on a parsed document: (every diagnostic, whether the schema found an error).

    `shapes`: the node shapes the reader collected (a quicker schema check, same result);
    `schema=False` skips the schema (`load(..., validate=False)`); `known_keys`: blackboard entries
    set before the first tick (`load`'s `blackboard`), besides the mission parameters (`bt_interp.loading.bbkeys`)."""
    diags: list[Diagnostic] = []
    schema_failed = False
    if schema:
        try:
            from ..formats.schema import validate_document
        except ImportError:  # the schema module is optional for the runtime
            pass
        else:
            diags = validate_document(doc, shapes)
            schema_failed = any(d.severity == "error" for d in diags)
    from .rules import check_document
    looked_at: list[NodeSpec] = []
    diags += check_document(doc, registry, tree_id=tree_id, runnable=runnable, models=models, v3_nodes=looked_at,
                            index=getattr(shapes, "node_index", None))  # the XML reader's (formats.xml.NodeIndex)
    if not any(d.severity == "error" for d in diags):
        from .bbkeys import unwritten_keys         # a misspelt {key}: issue 28 item 5
        diags += unwritten_keys(doc, registry, models=models, known=known_keys,
                                index=getattr(shapes, "node_index", None))
    from ..formats import v3
    return v3.explain(doc, diags, looked_at), schema_failed


def raise_for_errors(doc: Document, registry: Registry, *, shapes: list[Any] | None = None,
                     tree_id: str | None = None, schema: bool = True,
                     known_keys: Collection[str] = ()) -> list[Diagnostic]:
    """What `load` does before building: the pipeline with `runnable=True`; its errors (with the v3
    explanations of the file) raised as one LoadError (BuildError when the schema found none).

    Returns the warnings about how the file is read (code "v3": no BTCPP_format, which BT.CPP loads
    with a warning, v3 names), the ones `validate` reports too, for the loader to pass on."""
    diags, schema_failed = judge(doc, registry, shapes=shapes, tree_id=tree_id, runnable=True, schema=schema,
                                 known_keys=known_keys)
    errors = [d for d in diags if d.severity == "error"]
    if errors:
        shown = [d for d in diags if d.severity == "error" or d.code == "v3"]
        raise (LoadError if schema_failed else BuildError)(shown)
    return [d for d in diags if d.code == "v3"]
