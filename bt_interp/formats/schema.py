"""JSON Schema checks of tree files, reported at file:line:col.

One schema, `schemas/tree.schema.json`, describes the model behind both
formats in its YAML form (`bt_interp.formats.data.to_data`), so it lives with
the readers.  A YAML file is validated as written (so hand-written mistakes are
caught before the model is built); an XML file is validated in that same form after parsing.  Each error
is reported at the line and column of the offending node, attribute or key,
with the schema's `x-hint` for the part that failed; the JSON path is only
the fallback.

Speed: a compiled validator (`jsonschema-rs`, Rust, built from the same schema
file) checks the common case, a valid file, in a few milliseconds even for
10,000 nodes.  Only when it finds a problem does `jsonschema` run, over the
invalid nodes only (valid ones are pruned first), to collect *every* error
with its path.  Without jsonschema-rs, `jsonschema` does all of it, slower.
"""

from __future__ import annotations

import functools
import json
import os
from pathlib import Path
from typing import Any, Callable, Sequence

from ..core.errors import Diagnostic
from ..core.model import Document, NodeSpec, SourceLoc


PathT = Sequence[Any]
Locator = Callable[[PathT, bool], "SourceLoc | None"]


def schema_path(name: str = "tree") -> str:
    """The path of a schema file: `schema_path("tree")` -> .../schemas/tree.schema.json; "btcpp4.xsd" as named."""
    from ..core.resources import data_dir

    fname = name if name.endswith((".json", ".xsd")) else f"{name}.schema.json"
    d = data_dir("schemas")
    p = d / fname
    if p.is_file():
        return str(p)
    raise FileNotFoundError(f"no schema named {name!r} (looked in {d})")


@functools.lru_cache(maxsize=None)
def load_schema(name: str = "tree") -> dict[str, Any]:
    with open(schema_path(name), encoding="utf-8") as fh:
        schema: dict[str, Any] = json.load(fh)
    return schema


@functools.lru_cache(maxsize=None)
def _fast(name: str, definition: str | None = None) -> Callable[[Any], bool] | None:
    """jsonschema-rs's validity check for the schema or one of its definitions (`compiled_check`);
    None without jsonschema-rs (then `jsonschema` answers alone)."""
    if os.environ.get("BT_INTERP_NO_FAST_SCHEMA"):
        return None
    schema = load_schema(name)
    if definition is not None:
        schema = {"$schema": schema.get("$schema"), "$ref": f"#/definitions/{definition}",
                  "definitions": schema["definitions"]}
    return compiled_check(schema)


def compiled_check(schema: dict[str, Any]) -> Callable[[Any], bool] | None:
    """`check(data) -> bool`: jsonschema-rs (Rust) says `data` is valid.  False also when it cannot
    take the data (a YAML date, bytes, a non-string key, an integer beyond 64 bits): False only
    sends the data to `jsonschema`, the complete validator, which gives the verdict and the errors,
    so a True is the one answer this check gives alone.  None without jsonschema-rs.

    Data this user's runs found valid before is known valid without jsonschema-rs
    (`KnownValid`): a run of an unchanged file does not import it (10 ms and 11 MB of start-up)."""
    rust_module = _rust_module()
    if rust_module is None:
        return None
    known = KnownValid.for_schema(schema, rust_module)
    rust_is_valid: Callable[[Any], Any] | None = None

    def check(data: Any) -> bool:
        nonlocal rust_is_valid
        if not plain_json(data):
            return False
        key = known.key(data) if known is not None else None
        if key is not None and key in known.keys:   # type: ignore[union-attr]
            return True
        if rust_is_valid is None:
            import jsonschema_rs
            rust_is_valid = jsonschema_rs.validator_for(schema).is_valid
        try:
            ok = bool(rust_is_valid(data))
        except (ValueError, TypeError, OverflowError, RecursionError):
            return False
        if ok and key is not None:
            known.add(key)   # type: ignore[union-attr]
        return ok
    return check


@functools.lru_cache(maxsize=None)
def _rust_module() -> str | None:
    """jsonschema-rs's file, if it is installed (found, not imported)."""
    from importlib.util import find_spec
    try:
        spec = find_spec("jsonschema_rs")
    except (ImportError, ValueError):
        return None
    return spec.origin if spec is not None and spec.origin else None


class KnownValid:
    """The data one schema found valid, as digests kept on disk between runs: a file per schema in
    the code cache's folder (`core.cachedir.code_cache_dir()`, `valid/`; `BT_INTERP_CODE_CACHE=off`:
    none). A digest is of the data's JSON text; the file's name is a digest of the schema's text and
    of jsonschema-rs's file (another version judges again). Only a valid verdict is kept, and only
    jsonschema-rs gives one: a digest that is not known sends the data to it as before.

    A file is read only if it is this user's own, not writable by group or others, not a link, and
    whole (its header and length); the newest `MAX_KEYS` digests are kept, written at exit,
    atomically."""

    MAX_KEYS = 4096
    _MAGIC = b"bt_interp known-valid 1\n"
    _SIZE = 16
    _open: dict[str, "KnownValid"] = {}

    def __init__(self, path: str):
        self.path = path
        self.keys: set[bytes] = set()
        self._order: list[bytes] = []
        self._new = False
        from ..core.cachedir import read_own
        data = read_own(path, len(self._MAGIC) + self.MAX_KEYS * self._SIZE) or b""
        body = data[len(self._MAGIC):]
        if data.startswith(self._MAGIC) and len(body) % self._SIZE == 0:
            self._order = [body[i:i + self._SIZE] for i in range(0, len(body), self._SIZE)]
            self.keys = set(self._order)

    @classmethod
    def for_schema(cls, schema: dict[str, Any], rust_module: str) -> "KnownValid | None":
        from ..core.cachedir import code_cache_dir, digest as _digest
        folder = code_cache_dir()
        if folder is None:
            return None
        try:
            st = os.stat(rust_module)
            text = json.dumps(schema, sort_keys=True, ensure_ascii=False)
        except (OSError, TypeError, ValueError):
            return None
        name = _digest(b"\0".join([text.encode("utf-8", "surrogatepass"),
                                   f"{rust_module}:{st.st_size}:{st.st_mtime_ns}".encode("utf-8", "surrogatepass")]))
        path = os.path.join(folder, "valid", name.hex()[:32] + ".ok")
        made = cls._open.get(path)
        if made is None:
            made = cls._open[path] = cls(path)
        return made

    def key(self, data: Any) -> bytes | None:
        from ..core.cachedir import digest as _digest
        try:
            text = json.dumps(data, ensure_ascii=False, separators=(",", ":"))
        except (TypeError, ValueError, RecursionError):
            return None
        return _digest(text.encode("utf-8", "surrogatepass"))[:self._SIZE]

    def add(self, key: bytes) -> None:
        if key in self.keys:
            return
        self.keys.add(key)
        self._order.append(key)
        if not self._new:
            self._new = True
            import atexit
            atexit.register(self.save)

    def save(self) -> None:
        if not self._new:
            return
        self._new = False
        from ..core.cachedir import write_whole
        write_whole(self.path, self._MAGIC + b"".join(self._order[-self.MAX_KEYS:]))


_SCALARS = (str, int, float, bool, type(None))


def plain_json(data: Any) -> bool:
    """Whether `data` is made of what `jsonschema` and jsonschema-rs both read alike: dicts with
    text keys, lists, text, numbers, booleans and None.  jsonschema-rs reads a tuple as an array
    (jsonschema does not) and some other values its own way: such data is left to jsonschema."""
    stack = [data]
    pop, push = stack.pop, stack.extend
    while stack:
        x = pop()
        if isinstance(x, _SCALARS):
            continue
        if isinstance(x, dict):
            for k in x:
                if not isinstance(k, str):
                    return False
            push(x.values())
        elif isinstance(x, list):
            push(x)
        else:
            return False
    return True


@functools.lru_cache(maxsize=None)
def _full(name: str) -> Any:
    import jsonschema

    schema = load_schema(name)
    cls = jsonschema.validators.validator_for(schema)
    return cls(schema)


def is_valid(data: Any, name: str = "tree") -> bool:
    fast = _fast(name)
    if fast is not None:
        return fast(data)
    return bool(_full(name).is_valid(data))


def schema_errors(data: Any, name: str = "tree") -> list[Any]:
    """Every jsonschema ValidationError of `data`, in document order (empty when valid)."""
    if is_valid(data, name):
        return []
    if name == "tree":
        data = _prune(data)
    errors = list(_full(name).iter_errors(data))
    return _leaf_errors(errors)


_PLACEHOLDER = "AlwaysSuccess"


def _prune(data: Any) -> Any:
    """The same tree file with every *valid* node replaced by a one-word node, so that the slow, complete
    validator only walks the invalid parts of a 10,000-node file.  List positions are kept, so error
    paths are the same as in the original data."""
    node_ok = _fast("tree", "node")
    tree_ok = _fast("tree", "tree")
    if node_ok is None or tree_ok is None or not isinstance(data, dict) or not isinstance(data.get("trees"), dict):
        return data

    def children_pruned(node: Any) -> Any:
        if isinstance(node, dict) and len(node) == 1:
            (key, body), = node.items()
            if isinstance(body, list):
                return {key: [pruned(c) for c in body]}
            if isinstance(body, dict) and isinstance(body.get("children"), list):
                new_body = dict(body)
                new_body["children"] = [pruned(c) for c in body["children"]]
                return {key: new_body}
        return node

    def pruned(node: Any) -> Any:
        return _PLACEHOLDER if node_ok(node) else children_pruned(node)

    trees = {}
    for tid, tree in data["trees"].items():
        if tree_ok(tree):
            trees[tid] = {_PLACEHOLDER: None}
        elif isinstance(tree, dict):
            trees[tid] = {k: (v if k.startswith("_") else next(iter(children_pruned({k: v}).values())))
                          for k, v in tree.items()}
        else:
            trees[tid] = tree
    out = dict(data)
    out["trees"] = trees
    return out


def _leaf_errors(errors: list[Any]) -> list[Any]:
    """Replace if/then/else and anyOf wrappers by the errors inside them that say something useful."""
    out = []
    for e in errors:
        if e.validator in ("anyOf", "oneOf") and e.context:
            # keep the errors of the branch whose type matched, if any
            by_branch: dict[int, list[Any]] = {}
            for sub in e.context:
                by_branch.setdefault(sub.schema_path[0] if sub.schema_path else 0, []).append(sub)
            typed = [errs for errs in by_branch.values() if not any(s.validator == "type" for s in errs)]
            out.extend(_leaf_errors(typed[0] if typed else list(e.context)))
        else:
            out.append(e)
    # a propertyNames error whose subschema is an if/then/else gives several equivalent errors: keep one
    seen = set()
    unique = []
    for e in out:
        key = (tuple(e.absolute_path), e.validator, str(e.instance)[:200], e.message)
        if key not in seen:
            seen.add(key)
            unique.append(e)
    return unique


# -- messages -----------------------------------------------------------------------------------
def _type_name(value: Any) -> str:
    if value is None:
        return "empty"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, str):
        return "text"
    return type(value).__name__


_EXPECTED = {"string": "text", "object": "a mapping", "array": "a list", "null": "empty"}


def describe_path(data: Any, path: PathT) -> str:
    """A human name for the thing at `path` in the data form: "port 'depth' of node 'GoTo'"."""
    path = list(path)
    if not path:
        return "the file"
    head = path[0]
    if head == "trees" and len(path) >= 2:
        tree = path[1]
        if len(path) == 2:
            return f"tree '{tree}'"
        if isinstance(path[2], str) and path[2].startswith("_"):
            return f"'{path[2]}' of tree '{tree}'"
        node_name = path[2]
        i = 3
        while i < len(path):
            item = path[i]
            if isinstance(item, int) or item == "children":
                if item == "children":
                    i += 1
                    if i >= len(path):
                        return f"the children of node '{node_name}'"
                if i + 1 < len(path):
                    node_name = path[i + 1]
                    i += 2
                    continue
                return f"child {path[i] + 1} of node '{node_name}'"
            if item == "ID":
                return f"the ID of node '{node_name}'"
            if item == "name":
                return f"the name of node '{node_name}'"
            if isinstance(item, str) and item.startswith("_"):
                return f"'{item}' of node '{node_name}'"
            return f"port '{item}' of node '{node_name}'"
        return f"node '{node_name}' in tree '{tree}'"
    if head == "models" and len(path) >= 2:
        if len(path) >= 4 and path[2] == "ports":
            return f"port '{path[3]}' of node model '{path[1]}'"
        if len(path) >= 3:
            return f"'{path[2]}' of node model '{path[1]}'"
        return f"node model '{path[1]}'"
    if head == "includes" and len(path) >= 2 and isinstance(path[1], int):
        return f"include {path[1] + 1}"
    return "'" + "/".join(str(p) for p in path) + "'"


def _get(data: Any, path: PathT) -> Any:
    cur = data
    for p in path:
        try:
            cur = cur[p]
        except (KeyError, IndexError, TypeError):
            return None
    return cur


def _hint(error: Any) -> str | None:
    schema = error.schema if isinstance(error.schema, dict) else {}
    hint = schema.get("x-hint")
    if hint:
        return str(hint)
    parent = error.parent
    while parent is not None:
        if isinstance(parent.schema, dict) and parent.schema.get("x-hint"):
            return str(parent.schema["x-hint"])
        parent = parent.parent
    return None


def _message(error: Any, data: Any) -> tuple[str, str | None, list[Any], bool]:
    """(message, hint, path, on_key): where on_key means the error is about a mapping key."""
    path = list(error.absolute_path)
    what = describe_path(data, path)
    v = error.validator
    inst = error.instance
    hint = _hint(error)
    if v == "type":
        expected = error.validator_value
        expected = [expected] if isinstance(expected, str) else list(expected)
        names = " or ".join(_EXPECTED.get(t, t) for t in expected)
        msg = f"{what} must be {names}, not {_type_name(inst)}"
        if isinstance(inst, dict) and len(inst) == 1 and next(iter(inst.values())) is None and "string" in expected:
            key = next(iter(inst))
            hint = f'in YAML {{{key}}} is a mapping: quote blackboard references, "{{{key}}}"'
        elif isinstance(inst, list) and path and isinstance(path[-1], str) and "string" in expected:
            from ..core.errors import did_you_mean
            hint = did_you_mean(path[-1], ["children"]) or hint
        return msg, hint, path, False
    if v == "additionalProperties" and isinstance(inst, dict):
        allowed = set((error.schema.get("properties") or {}))
        import re
        pats = [re.compile(p) for p in (error.schema.get("patternProperties") or {})]
        extra = [k for k in inst if k not in allowed and not any(p.search(k) for p in pats)]
        key = extra[0] if extra else None
        msg = f"unexpected key '{key}' in {what}" if key is not None else error.message
        if path == [] and key is not None:
            from ..core.errors import did_you_mean
            hint = did_you_mean(str(key), ["btcpp_format", "main_tree", "includes", "trees", "models", "meta"]) or hint
        return msg, hint, path + ([key] if key is not None else []), key is not None
    if v == "required":
        missing = [r for r in error.validator_value if not isinstance(inst, dict) or r not in inst]
        return f"{what} needs '{missing[0] if missing else '?'}'", hint, path, False
    if v == "enum":
        choices = ", ".join(str(c) for c in error.validator_value)
        from ..core.errors import did_you_mean
        dym = did_you_mean(str(inst), [str(c) for c in error.validator_value])
        return f"{what} is {inst!r}, expected one of: {choices}", dym or hint, path, False
    if v == "pattern":
        return f"{what}: {inst!r} is not a valid name", hint, path, False
    if v == "minLength":
        return f"{what} must not be empty", hint, path, False
    if v == "maxProperties" and isinstance(inst, dict):
        keys = ", ".join(str(k) for k in inst)
        return (f"a node mapping has exactly one key, the node ID; found {len(inst)}: {keys}",
                "indent a node's attributes under its ID: `- GoTo:` then `    target: \"{wp}\"`", path, False)
    if v == "minProperties":
        return f"{what} is empty", hint, path, False
    if v is False or error.validator_value is False or (v is None and error.schema is False):
        key = path[-1] if path else None
        return f"'{key}' is not allowed in {describe_path(data, path[:-1])}", hint, path, True
    if v == "propertyNames" or (error.relative_schema_path and "propertyNames" in error.relative_schema_path):
        return f"{what}: key {inst!r} is not a valid name", hint, path + [inst], True
    return f"{what}: {error.message}", hint, path, False


def check_data(data: Any, locate: Locator, name: str = "tree") -> list[Diagnostic]:
    """Validate a data-form tree file; `locate(path, on_key)` maps a JSON path to a SourceLoc."""
    diags = []
    errors = schema_errors(data, name)
    # a mapping with several keys where one node was meant: its keys' own errors are noise
    split = [tuple(e.absolute_path) for e in errors if e.validator == "maxProperties"]
    if split:
        errors = [e for e in errors if not any(len(e.absolute_path) > len(p) and tuple(e.absolute_path)[:len(p)] == p
                                               for p in split)]
    for err in errors:
        if err.validator == "propertyNames" or "propertyNames" in err.relative_schema_path:
            # the error is about a key: jsonschema reports the key as the instance, at the mapping's path
            msg_path = list(err.absolute_path)
            what = describe_path(data, msg_path)
            msg = f"{what}: {err.instance!r} is not a valid name" if msg_path else f"{err.instance!r} is not a valid name"
            loc = locate(msg_path + [err.instance], True)
            diags.append(Diagnostic(msg, loc, _hint(err), code="schema"))
            continue
        msg, hint, path, on_key = _message(err, data)
        diags.append(Diagnostic(msg, locate(path, on_key), hint, code="schema"))
    diags.sort(key=lambda d: (d.loc.file or "", d.loc.line, d.loc.col) if d.loc else ("", 0, 0))
    return diags


# -- documents ----------------------------------------------------------------------------------
def locate_in_document(doc: Document, path: PathT, on_key: bool = False) -> SourceLoc | None:
    """The SourceLoc of the model element at a data-form path."""
    path = list(path)
    fallback = doc.loc or SourceLoc(doc.path, 1, 1)
    if len(path) >= 2 and path[0] == "trees":
        tree = doc.trees.get(path[1])
        if tree is None:
            return fallback
        if len(path) == 2 or tree.root is None or (isinstance(path[2], str) and path[2].startswith("_")):
            return tree.loc
        node = tree.root
        i = 3
        while i < len(path):
            item = path[i]
            if item == "children":
                if i == len(path) - 1:
                    return node.attr_loc("children")
                i += 1
                continue
            if isinstance(item, int):
                if not 0 <= item < len(node.children):
                    return node.loc
                node = node.children[item]
                i += 2  # skip the child's node-ID key
                continue
            if item in ("ID", "name"):
                return node.loc if item == "ID" else node.attr_loc("name")
            return node.attr_loc(str(item))
        return node.loc
    if len(path) >= 2 and path[0] == "models":
        model = doc.models.get(path[1])
        return (model.loc if model is not None and model.loc is not None else fallback)
    if len(path) >= 2 and path[0] == "includes" and isinstance(path[1], int) and path[1] < len(doc.includes):
        return doc.includes[path[1]].loc
    return fallback


def validate_document(doc: Document, shapes: Sequence[NodeSpec] | None = None) -> list[Diagnostic]:
    """Validate a parsed Document against schemas/tree.schema.json; each problem located in its file.

    `shapes`: one node of each shape among the document's nodes, as collected by
    `formats.parse_with_shapes` for a file read from XML.  When `shapes_decide()` holds, the
    document is valid exactly when its shallow form (each root's children emptied) and each
    shape's node (children emptied) are, which checks a 10,000-node file through a few hundred
    nodes.  Problems are always found and reported from the whole document.
    """
    from .data import node_to_data, to_data

    if shapes is not None and shapes_decide():
        node_ok, top_ok = _fast("tree", "node"), _fast("tree")
        if node_ok is not None and top_ok is not None and top_ok(to_data(doc, shallow=True)) and all(node_ok(node_to_data(n, True)) for n in shapes):
            return []
    data = to_data(doc)
    if is_valid(data):
        return []
    return check_data(data, lambda path, on_key: locate_in_document(doc, path, on_key))


# -- when shapes decide validity ------------------------------------------------------------------
_ANNOTATIONS = frozenset(("description", "x-hint", "title", "$comment"))
#: keywords about the type of an instance, its keys or (for a string node) the node ID itself
_KEYWORDS_ON_SHAPE = frozenset(("type", "required", "minProperties", "maxProperties", "propertyNames",
                                "pattern", "minLength", "maxLength", "enum", "const")) | _ANNOTATIONS
_NODE_REF = {"$ref": "#/definitions/node"}


@functools.lru_cache(maxsize=None)
def shapes_decide() -> bool:
    """Whether the tree schema sees no more of a node read from XML than its shape (tag, ID
    attribute, attribute names, whether it has children) and reaches children only as "node"
    items.  Then one node per shape stands for all of them (`validate_document`).

    Checked on the schema file itself, so a schema that starts constraining values (a pattern
    on port values, a minimum number of children...) turns the shortcut off by itself.
    """
    if _fast("tree") is None or _fast("tree", "node") is None:
        return False
    schema = load_schema("tree")
    defs = schema.get("definitions", {})

    def resolve(s: Any, depth: int = 0) -> Any:
        while isinstance(s, dict) and set(s) - _ANNOTATIONS == {"$ref"} and depth < 16:
            ref = s["$ref"]
            if not ref.startswith("#/definitions/") or ref[len("#/definitions/"):] not in defs:
                return None
            s = defs[ref[len("#/definitions/"):]]
            depth += 1
        return s

    def value_free(s: Any) -> bool:  # holds or fails for every text value alike
        s = resolve(s)
        return isinstance(s, bool) or (isinstance(s, dict) and set(s) <= {"type"} | _ANNOTATIONS)

    def children_ok(s: Any) -> bool:
        s = resolve(s) if s is not False else s
        if s is False:
            return True
        return isinstance(s, dict) and {k: v for k, v in s.items() if k not in _ANNOTATIONS} == \
            {"type": "array", "items": _NODE_REF}

    def body_ok(s: Any) -> bool:  # a schema for the value under a node ID: the node's body
        s = resolve(s)
        if isinstance(s, bool) or value_free(s):
            return True
        if not isinstance(s, dict):
            return False
        for kw, v in s.items():
            if kw == "items":
                ok = v == _NODE_REF
            elif kw == "properties":
                ok = all(name == "ID" or (children_ok(x) if name == "children" else value_free(x))
                         for name, x in v.items())
            elif kw == "patternProperties":
                ok = all(value_free(x) for x in v.values())
            elif kw == "additionalProperties":
                ok = value_free(v)
            else:
                ok = kw in _KEYWORDS_ON_SHAPE and kw not in ("pattern", "minLength", "maxLength", "enum", "const")
            if not ok:
                return False
        return True

    def item_ok(s: Any) -> bool:  # a schema for a node item ("ID" or {ID: body}) or a tree
        s = resolve(s)
        if isinstance(s, bool):
            return True
        if not isinstance(s, dict):
            return False
        for kw, v in s.items():
            if kw in ("if", "then", "else", "not"):
                ok = item_ok(v)
            elif kw in ("allOf", "anyOf", "oneOf"):
                ok = all(item_ok(x) for x in v)
            elif kw in ("properties", "patternProperties"):
                ok = all(body_ok(x) for x in v.values())
            elif kw == "additionalProperties":
                ok = body_ok(v)
            else:
                ok = kw in _KEYWORDS_ON_SHAPE
            if not ok:
                return False
        return True

    return "node" in defs and "tree" in defs and item_ok(defs["node"]) and item_ok(defs["tree"])


__all__ = ["schema_path", "load_schema", "compiled_check", "plain_json", "is_valid", "schema_errors", "check_data", "validate_document",
           "locate_in_document", "describe_path", "shapes_decide"]
