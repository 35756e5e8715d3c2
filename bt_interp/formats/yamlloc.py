"""Locating YAML data: every value node of a composed YAML document by its JSON path, so a
schema error about `faults[2].at` is reported at that file line and column.

Used by the scenario and campaign-plan loaders (the tree reader has its own event-based
parser, `formats/yaml.py`).
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any, Iterator

import yaml

from ..core.errors import Diagnostic, LoadError
from ..core.model import SourceLoc


class _NoAliasLoader(yaml.SafeLoader):
    """SafeLoader that refuses aliases: a few lines of `*a` references would otherwise expand
    into billions of paths for the schema check and the locator (an 'alias bomb')."""

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()  # type: ignore[no-untyped-call]
            raise yaml.MarkedYAMLError(problem=f"alias '*{event.anchor}' is not allowed here",
                                       problem_mark=event.start_mark)
        return super().compose_node(parent, index)


_CLoader = getattr(yaml, "CSafeLoader", None)  # None when PyYAML was built without libyaml


# the text of a scenario, plan or settings file: in `confine` (no YAML needed), kept importable here
from ..core.confine import MAX_CONFIG_BYTES, read_text  # noqa: E402,F401


def recognise(text: str, path: Path | str | None, keys: "tuple[str, ...]", what: str) -> None:
    """Refuse a file that does not look like a `what` (no top-level line `key:` for any of
    `keys`) with one message that shows nothing of it; let a file that does be quoted in
    messages.  So a secret a plan names as its `base:` is never printed."""
    import re

    from ..core.model import allow_excerpts
    if path is None:
        return
    pattern = re.compile(r"(?m)^(?:" + "|".join(map(re.escape, keys)) + r")[ \t]*:")
    if pattern.search(text) is None:
        raise LoadError([Diagnostic(f"{path} is not a {what} file (it has none of the top-level keys "
                                    + ", ".join(f"{k}:" for k in keys) + ")", SourceLoc(str(path), 1, 1),
                                    hint="its content is not shown", code="not-a-" + what.replace(" ", "-"))])
    allow_excerpts(str(path))


def _single(loader_cls: Any, text: str) -> tuple[Any, Any]:
    """(root node, data) of the one YAML document in `text`, read by `loader_cls`."""
    loader = loader_cls(text)
    try:
        root = loader.get_single_node()
        return root, (loader.construct_document(root) if root is not None else None)
    finally:
        loader.dispose()


def compose(text: str, path: Path | None) -> tuple[Any, dict[tuple[Any, ...], Any]]:
    """One YAML document: (data, nodes by JSON path). Syntax errors and aliases are LoadErrors
    located in the file (or in `text` when there is no file)."""
    src = text if path is None else None
    if "*" not in text and _CLoader is not None:
        # no alias can be written without '*': libyaml composes the same nodes (same marks), several
        # times faster; any YAML error is re-read below so that its message is the pure-Python one
        try:
            root, data = _single(_CLoader, text)
            return data, _indexed(root, path, src)
        except (yaml.YAMLError, ValueError):
            pass
    try:
        root, data = _single(_NoAliasLoader, text)
    except ValueError as exc:   # int() of a scalar over Python's 4,300-digit limit: located, not exit 70
        raise LoadError([huge_int_diagnostic(text, path, src, exc)]) from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        alias = "alias" in str(exc.problem or "")
        hint = ("write the value out: anchors and aliases are not supported" if alias
                else "check the indentation and the ':' after each key")
        if exc.context == "while scanning a quoted scalar" and exc.context_mark is not None:
            # the scanner stops at the end of the file: the quote that opened the value is the place
            raise LoadError([Diagnostic("invalid YAML: this quoted value has no closing quote",
                                        mark_loc(exc.context_mark, path, src),
                                        hint="close the quote where the value ends", code="yaml-syntax")]) from None
        raise LoadError([Diagnostic(f"invalid YAML: {exc.problem or exc.context}", mark_loc(mark, path, src),
                                    hint=hint, code="yaml-syntax")]) from None
    except yaml.YAMLError as exc:
        raise LoadError(f"invalid YAML: {exc}", SourceLoc(str(path) if path else None, text=src),
                        code="yaml-syntax") from None
    return data, _indexed(root, path, src)


#: Python refuses to convert integers of more digits than this from text (`sys.get_int_max_str_digits`)
INT_DIGITS_LIMIT = 4300
_LONG_DIGITS = re.compile(r"[0-9_]{%d,}" % (INT_DIGITS_LIMIT + 1))


def huge_int_diagnostic(text: str, path: Path | str | None, src: str | None, exc: Exception) -> Diagnostic:
    """The error for an integer over Python's int-str limit in a YAML or TOML file (what `int()`
    raises ValueError for), at the first run of that many digits."""
    m = _LONG_DIGITS.search(text)
    if m is None:   # some other ValueError of a constructor: still a located error of the file
        return Diagnostic(f"invalid value: {str(exc)[:200]}", SourceLoc(str(path) if path else None, 1, 1, src),
                          code="yaml-syntax")
    line = text.count("\n", 0, m.start()) + 1
    col = m.start() - (text.rfind("\n", 0, m.start()) + 1) + 1
    digits = len(m.group().replace("_", ""))
    return Diagnostic(f"a number of {digits:,} digits: integers are limited to {INT_DIGITS_LIMIT:,} digits",
                      SourceLoc(str(path) if path else None, line, col, src),
                      hint="no setting needs a number this long: write the value you mean", code="number-too-long")


def _indexed(root: Any, path: Path | None, src: str | None) -> dict[tuple[Any, ...], Any]:
    """`index_nodes(root)`, refusing a mapping that has a key twice (YAML would keep the last
    value and drop the first without a word): the same rule and message as tree files."""
    if root is None:
        return {}
    diags = []
    stack = [root]
    while stack:
        node = stack.pop()
        if isinstance(node, yaml.MappingNode):
            first: dict[str, Any] = {}
            for knode, vnode in node.value:
                key = knode.value if isinstance(knode, yaml.ScalarNode) else None
                if key is not None and key in first:
                    diags.append(Diagnostic(f"duplicate key '{key}' (first at line {first[key]})",
                                            mark_loc(knode.start_mark, path, src),
                                            hint="each key may appear once in a mapping", code="yaml-duplicate"))
                elif key is not None:
                    first[key] = knode.start_mark.line + 1
                stack.append(vnode)
        elif isinstance(node, yaml.SequenceNode):
            stack.extend(node.value)
    if diags:
        diags.sort(key=lambda d: (d.loc.line, d.loc.col) if d.loc is not None else (0, 0))
        raise LoadError(diags)
    return index_nodes(root)


def nonfinite_diagnostics(data: object, locate: "Locator", code: str) -> list[Diagnostic]:
    """A located error for every `.nan` / `.inf` in `data` (JSON Schema's minimum and maximum
    let NaN through: every comparison with it is false)."""
    import math
    out = []
    stack: list[tuple[object, tuple[Any, ...]]] = [(data, ())]
    while stack:
        v, jp = stack.pop()
        if isinstance(v, float) and not math.isfinite(v):
            out.append(Diagnostic(f"{path_text(jp)} must be a finite number, not {v!r}", locate(jp),
                                  hint="write a number (.nan and .inf are not allowed)", code=code))
        elif isinstance(v, dict):
            stack.extend((x, jp + (k,)) for k, x in v.items())
        elif isinstance(v, list):
            stack.extend((x, jp + (i,)) for i, x in enumerate(v))
    out.sort(key=lambda d: (d.loc.line, d.loc.col) if d.loc is not None else (0, 0))
    return out


def mark_loc(mark: Any, path: Path | str | None, text: str | None = None) -> SourceLoc:
    """The SourceLoc of a PyYAML mark (0-based) in `path`."""
    if mark is None:
        return SourceLoc(str(path) if path else None, text=text)
    return SourceLoc(str(path) if path else None, mark.line + 1, mark.column + 1, text=text)


def index_nodes(node: Any, prefix: tuple[Any, ...] = (), out: dict[tuple[Any, ...], Any] | None = None) -> dict[tuple[Any, ...], Any]:
    """Record every value node under its JSON path; keys under (*path, ('key', name))."""
    if out is None:
        out = {}
    out[prefix] = node
    if isinstance(node, yaml.MappingNode):
        for knode, vnode in node.value:
            key = knode.value
            out[prefix + (("key", key),)] = knode
            index_nodes(vnode, prefix + (key,), out)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            index_nodes(item, prefix + (i,), out)
    return out


class Locator:
    """`locate(json_path, key=None) -> SourceLoc`: the closest located node of a JSON path."""

    def __init__(self, nodes: dict[tuple[Any, ...], Any], path: Path | str | None, text: str | None = None) -> None:
        self.nodes, self.path, self.text = nodes, path, text

    def __call__(self, json_path: tuple[Any, ...], key: str | None = None) -> SourceLoc:
        if key is not None and (tuple(json_path) + (("key", key),)) in self.nodes:
            node = self.nodes[tuple(json_path) + (("key", key),)]
            return mark_loc(node.start_mark, self.path, self.text)
        jp = tuple(json_path)
        while jp and jp not in self.nodes:
            jp = jp[:-1]
        node = self.nodes.get(jp)
        if isinstance(node, (yaml.MappingNode, yaml.SequenceNode)) and jp and isinstance(jp[-1], str):
            # a block mapping starts on the line after its key: point at the key instead
            node = self.nodes.get(jp[:-1] + (("key", jp[-1]),), node)
        if node is None:
            return SourceLoc(str(self.path) if self.path else None, text=self.text)
        return mark_loc(node.start_mark, self.path, self.text)


def path_text(path: tuple[Any, ...]) -> str:
    """A JSON path for people: `faults[2].at`."""
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "<top level>"


class _SchemaValidator:
    """`iter_errors(data)` of a schema file: jsonschema-rs (`schema.compiled_check`) answers the
    common case, valid data, in microseconds; the complete `jsonschema` validator is built (and
    the schema itself checked) only when the data is not known valid, to collect every error
    with its path."""

    def __init__(self, schema: dict[str, Any]):
        self.schema = schema
        self._full = None
        self._fast = None
        if not os.environ.get("BT_INTERP_NO_FAST_SCHEMA"):
            from .schema import compiled_check
            self._fast = compiled_check(schema)

    def full(self) -> Any:
        if self._full is None:
            import jsonschema
            cls = jsonschema.validators.validator_for(self.schema)
            cls.check_schema(self.schema)
            self._full = cls(self.schema)
        return self._full

    def _fast_valid(self, data: Any) -> bool:
        """True when the compiled validator says valid; False when it says invalid or cannot take the
        data (YAML dates, binary, non-string keys, huge integers: the complete validator judges those)."""
        if self._fast is None:
            return False
        try:
            return bool(self._fast(data))
        except (ValueError, TypeError, OverflowError):
            return False

    def is_valid(self, data: Any) -> bool:
        return self._fast_valid(data) or bool(self.full().is_valid(data))

    def iter_errors(self, data: Any) -> Iterator[Any]:
        if self._fast_valid(data):
            return iter(())
        errors: Iterator[Any] = self.full().iter_errors(data)
        return errors


def schema_validator(schema_path: Path) -> _SchemaValidator:
    """A validator for the schema file with jsonschema's `iter_errors` (callers cache it)."""
    import json

    return _SchemaValidator(json.loads(Path(schema_path).read_text(encoding="utf-8")))


__all__ = ["huge_int_diagnostic", "INT_DIGITS_LIMIT", "MAX_CONFIG_BYTES", "recognise", "nonfinite_diagnostics", "mark_loc", "index_nodes", "Locator", "path_text", "schema_validator", "compose", "read_text"]
