"""A JSON Schema validity check compiled to Python closures: `compile_schema(schema)(data) -> bool`.

Why: a short `btrun` run checks a 2 KB scenario and a small tree, and importing jsonschema-rs
for that (its module pulls in `email.utils`, `socket`, `decimal`: about 10 ms) and compiling
its validators costs more than the whole check.  This module has no imports beyond the
standard library's `re` and answers "valid" for such data in well under a millisecond.

It answers only the question the callers' fast paths ask, is the data valid, and it must
never say valid when `jsonschema` (the complete validator, which reports the errors) would
not: every keyword it accepts is checked with `jsonschema`'s own semantics (its type checker,
its equality that keeps `True` apart from `1`, `re.search` for patterns, `$ref` siblings
ignored up to draft 7).  Where it cannot be sure it does not guess:

* a schema with a keyword it does not implement (or a draft before 6, a remote `$ref`)
  compiles to None, and the caller uses its other validator;
* data that is not plain JSON (a YAML date, bytes, a non-string key, a Decimal: `plain_json`)
  or a case whose answer depends on jsonschema's internals (`uniqueItems` with equal items)
  makes the check answer False, "not known valid": the caller then asks the complete
  validator, which is also what it does for invalid data.

So a False costs time, never a verdict; a True is jsonschema's True.
"""

from __future__ import annotations

import re
from typing import Any, Callable, Mapping

Check = Callable[[Any], bool]

#: keywords that say nothing about validity
_ANNOTATIONS = frozenset({"$schema", "$id", "$comment", "title", "description", "default", "examples",
                          "x-hint", "readOnly", "writeOnly", "deprecated", "definitions", "$defs"})
_JSON_SCALARS = (str, int, float, bool, type(None))


class Unsupported(Exception):
    """The schema uses something this module does not implement (compile_schema returns None)."""


class _Unknown(Exception):
    """The data is outside what the check answers exactly (the check returns False)."""


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _equal(a: Any, b: Any) -> bool:
    """jsonschema's equality: as ==, except that a bool equals only a bool, also inside lists/dicts."""
    if a is b:
        return True
    if isinstance(a, str) or isinstance(b, str):
        return bool(a == b)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b))
    if isinstance(a, dict) and isinstance(b, dict):
        return len(a) == len(b) and all(k in b and _equal(v, b[k]) for k, v in a.items())
    if isinstance(a, (list, dict)) or isinstance(b, (list, dict)):
        return False
    if isinstance(a, bool) or isinstance(b, bool):
        return isinstance(a, bool) and isinstance(b, bool) and a == b
    return bool(a == b)


def json_size(data: Any, limit: int | None = None) -> int:
    """How many values `data` holds when it is plain JSON data (dicts with string keys, lists,
    strings, numbers, booleans, None); -1 when it is not (a YAML date, bytes, a tuple, a Decimal).
    With `limit`, counting stops past it (the answer is then limit + 1)."""
    stack = [data]
    pop, push = stack.pop, stack.extend
    n = 0
    while stack:
        x = pop()
        n += 1
        if isinstance(x, dict):
            for k in x:
                if not isinstance(k, str):
                    return -1
            push(x.values())
        elif isinstance(x, list):
            push(x)
        elif not isinstance(x, _JSON_SCALARS):
            return -1
        if limit is not None and n > limit:
            return n
    return n


def plain_json(data: Any) -> bool:
    """Whether `data` is plain JSON data (see `json_size`)."""
    return json_size(data) >= 0


def _draft(schema: Mapping[str, Any]) -> int:
    uri = str(schema.get("$schema") or "")
    for mark, n in (("draft-06", 6), ("draft-07", 7), ("2019-09", 2019), ("2020-12", 2020)):
        if mark in uri:
            return n
    raise Unsupported(f"$schema {uri!r}")


class _Compiler:
    def __init__(self, root: Mapping[str, Any]):
        self.root = root
        self.draft = _draft(root)
        self.refs: dict[str, Check] = {}

    # -- references ----------------------------------------------------------------------------
    def ref(self, ref: str) -> Check:
        if ref in self.refs:
            return self.refs[ref]
        if ref != "#" and not ref.startswith("#/"):
            raise Unsupported(f"$ref {ref!r}")
        target: Any = self.root
        for part in ref[2:].split("/") if ref != "#" else ():
            part = part.replace("~1", "/").replace("~0", "~")
            if not isinstance(target, dict) or part not in target:
                raise Unsupported(f"$ref {ref!r} does not resolve")
            target = target[part]
        cell: list[Check] = []
        self.refs[ref] = lambda x: cell[0](x)   # recursion (a node's children are nodes)
        check = self.schema(target)
        cell.append(check)
        self.refs[ref] = check
        return check

    # -- one (sub)schema -----------------------------------------------------------------------
    def schema(self, s: Any) -> Check:
        if s is True:
            return lambda x: True
        if s is False:
            return lambda x: False
        if not isinstance(s, dict):
            raise Unsupported(f"schema {s!r}")
        if s is not self.root and "$id" in s:
            raise Unsupported("$id below the root")
        if "$ref" in s and self.draft <= 7:
            return self.ref(s["$ref"])          # jsonschema ignores $ref's siblings up to draft 7
        checks: list[Check] = []
        keywords = self._KEYWORDS
        for key, value in s.items():
            make = keywords.get(key)
            if make is None:
                if key in _ANNOTATIONS or key in ("then", "else"):   # ("then"/"else": read by "if")
                    continue
                raise Unsupported(f"keyword {key!r}")
            c = make(self, value, s)
            if c is not None:
                checks.append(c)
        if not checks:
            return lambda x: True
        if len(checks) == 1:
            return checks[0]
        return lambda x: all(c(x) for c in checks)

    # -- keywords ------------------------------------------------------------------------------
    def k_ref(self, ref: Any, s: Any) -> Check:
        return self.ref(ref)

    def k_type(self, types: Any, s: Any) -> Check:
        names = [types] if isinstance(types, str) else list(types)
        draft = self.draft

        def one(name: str) -> Check:
            if name == "object":
                return lambda x: isinstance(x, dict)
            if name == "array":
                return lambda x: isinstance(x, list)
            if name == "string":
                return lambda x: isinstance(x, str)
            if name == "boolean":
                return lambda x: isinstance(x, bool)
            if name == "null":
                return lambda x: x is None
            if name == "number":
                return _is_number
            if name == "integer":
                if draft >= 6:
                    return lambda x: (isinstance(x, int) and not isinstance(x, bool)) or \
                        (isinstance(x, float) and x.is_integer())
                return lambda x: isinstance(x, int) and not isinstance(x, bool)
            raise Unsupported(f"type {name!r}")

        tests = [one(n) for n in names]
        if len(tests) == 1:
            t = tests[0]

            return t
        return lambda x: any(t(x) for t in tests)

    def k_enum(self, values: Any, s: Any) -> Check:
        vals = list(values)
        if all(isinstance(v, str) for v in vals):
            strings = frozenset(vals)
            return lambda x: isinstance(x, str) and x in strings
        return lambda x: any(_equal(v, x) for v in vals)

    def k_const(self, value: Any, s: Any) -> Check:
        return lambda x: _equal(x, value)

    # numbers
    def _bound(self, limit: Any, ok: Callable[[Any, Any], bool]) -> Check:
        if not _is_number(limit):
            raise Unsupported("a non-numeric bound")

        return lambda x: not _is_number(x) or ok(x, limit)

    def k_minimum(self, v: Any, s: Any) -> Check:
        return self._bound(v, lambda x, m: not x < m)

    def k_maximum(self, v: Any, s: Any) -> Check:
        return self._bound(v, lambda x, m: not x > m)

    def k_exclusiveMinimum(self, v: Any, s: Any) -> Check:
        return self._bound(v, lambda x, m: not x <= m)

    def k_exclusiveMaximum(self, v: Any, s: Any) -> Check:
        return self._bound(v, lambda x, m: not x >= m)

    # strings
    def k_pattern(self, p: Any, s: Any) -> Check:
        search = re.compile(p).search
        return lambda x: not isinstance(x, str) or search(x) is not None

    def k_minLength(self, n: Any, s: Any) -> Check:
        return lambda x: not isinstance(x, str) or len(x) >= n

    def k_maxLength(self, n: Any, s: Any) -> Check:
        return lambda x: not isinstance(x, str) or len(x) <= n

    # arrays
    def k_items(self, items: Any, s: Any) -> Check:
        if isinstance(items, list) or "prefixItems" in s or "additionalItems" in s:
            raise Unsupported("tuple items")
        each = self.schema(items)

        def check(x: Any) -> bool:
            return not isinstance(x, list) or all(each(i) for i in x)
        return check

    def k_minItems(self, n: Any, s: Any) -> Check:
        return lambda x: not isinstance(x, list) or len(x) >= n

    def k_maxItems(self, n: Any, s: Any) -> Check:
        return lambda x: not isinstance(x, list) or len(x) <= n

    def k_uniqueItems(self, on: Any, s: Any) -> Check | None:
        if not on:
            return None

        def check(x: Any) -> bool:
            if isinstance(x, list):
                for i, a in enumerate(x):
                    for b in x[i + 1:]:
                        if _equal(a, b):
                            raise _Unknown   # not unique: let the complete validator say so
            return True
        return check

    # objects
    def k_required(self, names: Any, s: Any) -> Check:
        req = tuple(names)
        return lambda x: not isinstance(x, dict) or all(n in x for n in req)

    def k_minProperties(self, n: Any, s: Any) -> Check:
        return lambda x: not isinstance(x, dict) or len(x) >= n

    def k_maxProperties(self, n: Any, s: Any) -> Check:
        return lambda x: not isinstance(x, dict) or len(x) <= n

    def k_properties(self, props: Any, s: Any) -> Check:
        checks = {k: self.schema(v) for k, v in props.items()}

        def check(x: Any) -> bool:
            if not isinstance(x, dict):
                return True
            for k, c in checks.items():
                if k in x and not c(x[k]):
                    return False
            return True
        return check

    def k_patternProperties(self, props: Any, s: Any) -> Check:
        checks = [(re.compile(p).search, self.schema(v)) for p, v in props.items()]

        def check(x: Any) -> bool:
            if not isinstance(x, dict):
                return True
            for k, v in x.items():
                for search, c in checks:
                    if search(k) and not c(v):
                        return False
            return True
        return check

    def k_additionalProperties(self, extra: Any, s: Any) -> Check:
        known = frozenset(s.get("properties", ()))
        patterns = "|".join(s.get("patternProperties", {}))
        search = re.compile(patterns).search if patterns else None
        each = self.schema(extra)

        def check(x: Any) -> bool:
            if not isinstance(x, dict):
                return True
            for k, v in x.items():
                if k in known or (search is not None and search(k)):
                    continue
                if not each(v):
                    return False
            return True
        return check

    def k_propertyNames(self, names: Any, s: Any) -> Check:
        each = self.schema(names)

        def check(x: Any) -> bool:
            if not isinstance(x, dict):
                return True
            for k in x:
                if not each(k):
                    return False
            return True
        return check

    # combinations
    def k_allOf(self, subs: Any, s: Any) -> Check:
        checks = [self.schema(x) for x in subs]
        return lambda x: all(c(x) for c in checks)

    def k_anyOf(self, subs: Any, s: Any) -> Check:
        checks = [self.schema(x) for x in subs]
        return lambda x: any(c(x) for c in checks)

    def k_oneOf(self, subs: Any, s: Any) -> Check:
        checks = [self.schema(x) for x in subs]

        def check(x: Any) -> bool:
            n = 0
            for c in checks:
                if c(x):
                    n += 1
                    if n > 1:
                        return False
            return n == 1
        return check

    def k_if(self, cond: Any, s: Any) -> Check | None:
        test = self.schema(cond)
        then = self.schema(s["then"]) if "then" in s else None
        other = self.schema(s["else"]) if "else" in s else None
        if then is None and other is None:
            return None

        def check(x: Any) -> bool:
            if test(x):
                return then is None or then(x)
            return other is None or other(x)
        return check

    _KEYWORDS: dict[str, Callable[..., Check | None]] = {
        "$ref": k_ref, "type": k_type, "enum": k_enum, "const": k_const,
        "minimum": k_minimum, "maximum": k_maximum, "exclusiveMinimum": k_exclusiveMinimum,
        "exclusiveMaximum": k_exclusiveMaximum, "pattern": k_pattern, "minLength": k_minLength,
        "maxLength": k_maxLength, "items": k_items, "minItems": k_minItems, "maxItems": k_maxItems,
        "uniqueItems": k_uniqueItems, "required": k_required, "minProperties": k_minProperties,
        "maxProperties": k_maxProperties, "properties": k_properties, "patternProperties": k_patternProperties,
        "additionalProperties": k_additionalProperties, "propertyNames": k_propertyNames, "allOf": k_allOf,
        "anyOf": k_anyOf, "oneOf": k_oneOf, "if": k_if,
    }


#: compilers by schema (the schema is kept with its compiler, so its id stays its own)
_COMPILERS: dict[int, tuple[Mapping[str, Any], "_Compiler"]] = {}


def compile_schema(schema: Mapping[str, Any], ref: str | None = None) -> "_Compiled | None":
    """`is_valid(data)` for `schema` (or for the definition at `ref`, e.g. "#/definitions/node"),
    True only when jsonschema says the data is valid; None when the schema uses something this
    module does not implement."""
    try:
        kept = _COMPILERS.get(id(schema))
        if kept is not None and kept[0] is schema:
            comp = kept[1]               # one schema's definitions are compiled once (the tree's
        else:                            # top level and its "node" share them)
            comp = _Compiler(schema)
            _COMPILERS[id(schema)] = (schema, comp)
        inner = comp.ref(ref) if ref is not None else comp.schema(schema)
    except (Unsupported, re.error, TypeError, ValueError):
        _COMPILERS.pop(id(schema), None)   # (a half-compiled reference must not be reused)
        return None

    return _Compiled(inner)


class _Compiled:
    """`compile_schema`'s answer: called with data, True only when jsonschema says it is valid."""

    __slots__ = ("inner",)

    def __init__(self, inner: Check) -> None:
        self.inner = inner

    def __call__(self, data: Any) -> bool:
        try:
            return plain_json(data) and self.checked(data)
        except RecursionError:
            return False

    def checked(self, data: Any) -> bool:
        """The check of data already known to be plain JSON (RecursionError: too deep for it)."""
        try:
            return bool(self.inner(data))
        except (_Unknown, TypeError):
            return False


#: how many values (`json_size`) a process checks in pure Python before it switches to the compiled
#: validators, counted over every check: at a microsecond or two a value, a few milliseconds, about
#: half of what importing jsonschema-rs and compiling a schema costs, so a short run never imports
#: it and a long one (a large file loaded again and again, a campaign worker) pays little more.
#: Counted in values, not timed, so which validator answers does not depend on the machine's load.
BUDGET = 5000
#: the largest data checked in pure Python; larger goes to the compiled validator at once
MAX_VALUES = 2500
_spent = [0]


class BudgetedCheck:
    """`is_valid(data)`: this module's check while the process has checked fewer than `BUDGET`
    values this way (all such checks together) and the data holds at most `MAX_VALUES`, then
    `make_fast()`'s validator (jsonschema-rs, imported only then) for every later call.  Both
    answer True only for data jsonschema calls valid, so which one answered never changes a
    verdict, only its cost."""

    __slots__ = ("_py", "_make_fast", "_fast", "_switched")

    def __init__(self, py: "_Compiled", make_fast: Callable[[], Check | None]):
        self._py, self._make_fast = py, make_fast
        self._fast: Check | None = None
        self._switched = False

    @property
    def compiled(self) -> Check | None:
        """The compiled validator once the budget is spent (None before, or without one)."""
        return self._fast

    def switch(self) -> None:
        """Use the compiled validator from now on (when there is one)."""
        if not self._switched:
            self._switched = True
            self._fast = self._make_fast()

    def __call__(self, data: Any) -> bool:
        fast = self._fast
        if fast is not None:
            return fast(data)
        if not self._switched:
            if _spent[0] <= BUDGET:
                n = json_size(data, MAX_VALUES)
                if n < 0:
                    return False                  # not plain JSON: the complete validator judges
                if n <= MAX_VALUES:
                    _spent[0] += n
                    try:
                        return self._py.checked(data)
                    except RecursionError:        # nested deeper than Python's stack: not for us
                        pass
            self.switch()                         # the budget is spent, or this data is large
            if self._fast is not None:
                return self._fast(data)
        return self._py(data)


def budgeted(schema: Mapping[str, Any], ref: str | None, make_fast: Callable[[], Check | None]) -> Check | None:
    """A `BudgetedCheck` for `schema` (or its definition `ref`); `make_fast()` itself when this
    module cannot compile the schema (None when neither can)."""
    py = compile_schema(schema, ref)
    if py is None:
        return make_fast()
    return BudgetedCheck(py, make_fast)


__all__ = ["compile_schema", "plain_json", "json_size", "budgeted", "BudgetedCheck", "BUDGET", "MAX_VALUES", "Unsupported"]
