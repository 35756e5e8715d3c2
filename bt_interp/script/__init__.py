"""The BT.CPP 4.x scripting language (as BT.CPP 4.8.2 implements it).

Used by ``Script``, ``ScriptCondition``, ``Precondition`` and the ``_skipIf``
family of attributes.  A script is compiled once, when the tree is built, into
Python closures; running it is then cheap enough for every tick::

    from bt_interp.script import compile_script, DictEnv
    code = compile_script("battery > 20 && !leak")   # ScriptSyntaxError if malformed
    code.run_bool(DictEnv({"battery": 55.0, "leak": False}))   # -> True

``code.run(env)`` returns the last statement's value; ``code.run_bool(env)``
casts it to bool the way BT.CPP does where a condition is expected.  Both raise
`ScriptRuntimeError` (an `errors.ScriptError`) for run-time problems: unknown
key, type mismatch...  The environment is anything implementing `ScriptEnv`.

Where BT.CPP's behaviour is surprising it is kept, because trees written for
BT.CPP must mean the same thing here: see `parser` (grammar, precedence, the
right-associative ``-`` and ``/``) and `evaluator` (values and conversions).
Differences between 4.8.2 and 4.10 are listed in ``BTCPP_4_10_DIFFERENCES``.
"""

from __future__ import annotations

from typing import Any, Callable, Iterable, Mapping, Protocol, runtime_checkable

from ..core.errors import ScriptError, did_you_mean
from ..core.model import SourceLoc
from .evaluator import EvalError, UnknownKey, compile_node, convert_from_string, to_bool, to_string
from .parser import Name, ParseError, parse

BTCPP_4_10_DIFFERENCES = """\
BT.CPP 4.10 replaced the lexy grammar of 4.8 by a tokenizer and a Pratt parser
(src/script_tokenizer.cpp, src/script_parser.cpp); the evaluation rules
(operators.hpp) did not change.  What parses or evaluates differently in 4.10:
- '+ - * /' are left-associative (4.8: right: 1 - 2 - 3 == 2);
- '&&' binds tighter than '||' (4.8: one level, left to right);
- arithmetic, bitwise and string operators mix freely (4.8: syntax error);
- 'a ? b : c ? d : e' and 'a = b = c' chain to the right (4.8: syntax error);
- true/false are double 1.0/0.0 (4.8: int64 1/0) and need a word boundary
  (4.8 reads 'true_flag' as 'true' followed by garbage);
- '1..2' is 1 .. 2 (4.8: invalid suffix); empty statements and a trailing ';'
  are accepted; double-quoted strings are not (4.8: accepted); '+5' is an
  error (4.8: a signed literal, int64 5).
This package implements 4.8.2, the version behaviortreepy wraps.
"""


@runtime_checkable
class ScriptEnv(Protocol):
    """What a script needs from a blackboard.

    Keys are script names as written, so they may start with ``@`` (the root
    blackboard): the environment resolves that.  Values are int, float, str or
    bool (BT.CPP's int64, double, std::string; bool is an int64 in BT.CPP too),
    or None for an entry that exists but holds no value yet.
    """

    #: registered scripting enums (``RED -> 1``); they win over blackboard keys
    enums: Mapping[str, int]

    def get_value(self, key: str) -> Any:
        """The entry's value; raise KeyError if there is no such entry."""

    def set_value(self, key: str, value: Any) -> None:
        """Create the entry or overwrite its value."""

    def has_value(self, key: str) -> bool:
        """Whether the entry exists (even if it holds no value)."""

    # Optional: ``string_converter(key) -> Callable[[str], value] | None`` for typed
    # entries (see `DictEnv`); without it every entry is untyped, as entries that
    # scripts create are in BT.CPP.


class DictEnv:
    """A `ScriptEnv` over a plain dict (tests, tools, the differential harness).

    ``@key`` reads and writes `root` (a dict; by default the same dict).
    `types` marks *typed* entries (``{"depth": float}``), like BT.CPP entries
    created by a typed port or ``Blackboard::set<T>``: a string assigned to one is
    converted with BT.CPP's ``convertFromString<T>`` rather than strtod.
    """

    __slots__ = ("data", "root", "enums", "types")

    def __init__(self, data: dict[str, Any] | None = None,
                 enums: Mapping[str, int] | None = None,
                 root: dict[str, Any] | None = None,
                 types: Mapping[str, type] | None = None):
        self.data = {} if data is None else data
        self.root = self.data if root is None else root
        self.enums = {} if enums is None else enums
        self.types = {} if types is None else types

    def string_converter(self, key: str) -> Callable[[str], Any] | None:
        """Optional `ScriptEnv` hook: how a string assigned to `key` is converted
        (None: an untyped entry)."""
        kind = self.types.get(key)
        if kind is None or kind is str:
            return None
        return lambda text: convert_from_string(kind, text)

    def _where(self, key: str) -> tuple[dict[str, Any], str]:
        if key[:1] == "@":
            return self.root, key[1:]
        return self.data, key

    def get_value(self, key: str) -> Any:
        if key[:1] == "@":
            return self.root[key[1:]]
        return self.data[key]

    def set_value(self, key: str, value: Any) -> None:
        d, k = self._where(key)
        d[k] = value

    def has_value(self, key: str) -> bool:
        d, k = self._where(key)
        return k in d

    def keys(self) -> list[str]:
        out = list(self.data)
        if self.root is not self.data:
            out += ["@" + k for k in self.root]
        return out

    def __repr__(self) -> str:
        return f"DictEnv({self.data!r})"


# --- errors ------------------------------------------------------------------

def _line_col(text: str, offset: int) -> tuple[int, int]:
    line = text.count("\n", 0, offset) + 1
    start = text.rfind("\n", 0, offset) + 1
    return line, offset - start + 1


_ENTITIES = {"lt": "<", "gt": ">", "amp": "&", "apos": "'", "quot": '"'}


def _decode_attribute(raw: str, start: int, quote: str) -> tuple[str, list[int]] | None:
    """Decode an XML attribute value starting at raw[start]; also the raw index of
    every decoded character (XML normalises tabs and newlines to spaces)."""
    out: list[str] = []
    where: list[int] = []
    i = start
    n = len(raw)
    while i < n:
        c = raw[i]
        if c == quote:
            where.append(i)
            return "".join(out), where
        if c == "&":
            j = raw.find(";", i, i + 12)
            if j < 0:
                return None
            name = raw[i + 1:j]
            if name.startswith("#x"):
                ch = chr(int(name[2:], 16))
            elif name.startswith("#"):
                ch = chr(int(name[1:]))
            elif name in _ENTITIES:
                ch = _ENTITIES[name]
            else:
                return None
            out.append(ch)
            where.append(i)
            i = j + 1
            continue
        if c == "\r" and i + 1 < n and raw[i + 1] == "\n":
            i += 1
            c = "\n"
        out.append(" " if c in "\t\n\r" else c)
        where.append(i)
        i += 1
    return None


def _locate_in_file(loc: SourceLoc, script: str, offset: int) -> SourceLoc | None:
    """The file position of script[offset], if the script can be found at `loc`.

    Looks for an attribute value (XML, entity-aware) or a verbatim copy (YAML)
    of the script, starting at `loc`; None when it cannot be found.
    """
    if not loc.line:
        return None
    try:
        lines = loc.source_lines()
    except Exception:  # pragma: no cover - unreadable source: fall back to the hint
        return None
    if not lines or loc.line > len(lines):
        return None
    first = loc.line - 1
    chunk_lines = lines[first:first + 100]
    raw = "\n".join(chunk_lines)
    base = max(0, (loc.col or 1) - 1)
    hit: int | None = None
    i = max(0, base - 1)  # `loc` may be the attribute, its value, or the element
    while hit is None:
        qa = raw.find('"', i)
        qb = raw.find("'", i)
        cands = [q for q in (qa, qb) if q >= 0]
        if not cands:
            break
        q = min(cands)
        if raw[:q].rstrip().endswith("="):
            dec = _decode_attribute(raw, q + 1, raw[q])
            if dec is not None and dec[0] == script:
                hit = dec[1][offset]
        i = q + 1
    if hit is None:
        at = raw.find(script, base) if script else -1
        if at < 0:
            return None
        hit = at + offset
    line, col = _line_col(raw, hit)
    return SourceLoc(loc.file, first + line, col, text=loc.text)


class ScriptSyntaxError(ScriptError):
    """The script does not parse (a build-time error). `col` is 1-based in the script."""

    def __init__(self, reason: str, script: str, offset: int, loc: SourceLoc | None = None,
                 hint: str | None = None):
        self.reason = reason
        self.script = script
        self.offset = offset
        self.script_line, self.script_col = _line_col(script, offset)
        where = f"line {self.script_line}, column {self.script_col}" if "\n" in script \
            else f"column {self.script_col}"
        message = f"invalid script: {reason} (at {where} of the script)"
        if loc is None:
            diag_loc: SourceLoc | None = SourceLoc(None, self.script_line, self.script_col, text=script)
        else:
            diag_loc = _locate_in_file(loc, script, offset)
            if diag_loc is None:  # show the script itself, with the caret, in the hint
                diag_loc = loc
                text = script.splitlines()[self.script_line - 1] if script else ""
                lead = "script: "
                caret = " " * (len("  hint: ") + len(lead) + self.script_col - 1) + "^"
                hint = f"{lead}{text}\n{caret}" + (f"\n  hint: {hint}" if hint else "")
        super().__init__(message, diag_loc, hint, code="script-syntax")


class ScriptRuntimeError(ScriptError):
    """Evaluating the script failed (unknown key, type mismatch...)."""

    def __init__(self, reason: str, script: str, loc: SourceLoc | None = None,
                 hint: str | None = None, key: str | None = None):
        self.reason = reason
        self.script = script
        self.key = key
        super().__init__(f"error in script [{script}]: {reason}", loc, hint,
                         code="script-runtime")


# --- compiled scripts ---------------------------------------------------------

def _names(node: object, out: set[str]) -> None:
    if type(node) is Name:
        out.add(node.name)
    for attr in ("operand", "lhs", "rhs", "cond", "then", "other", "target", "value"):
        child = getattr(node, attr, None)
        if hasattr(child, "pos"):
            _names(child, out)
    for child in getattr(node, "operands", ()) or ():
        _names(child, out)


def _assigns(node: object) -> bool:
    if type(node).__name__ == "Assign":
        return True
    for attr in ("operand", "lhs", "rhs", "cond", "then", "other", "target", "value"):
        child = getattr(node, attr, None)
        if hasattr(child, "pos") and _assigns(child):
            return True
    return any(_assigns(c) for c in (getattr(node, "operands", ()) or ()))


class CompiledScript:
    """A parsed script, ready to run against any `ScriptEnv`."""

    __slots__ = ("source", "loc", "names", "pure", "_first", "_last")

    def __init__(self, source: str, statements: list[object], loc: SourceLoc | None):
        self.source = source
        self.loc = loc
        fns = [compile_node(s) for s in statements]
        self._first: tuple[Callable[[Any], Any], ...] = tuple(fns[:-1])
        self._last = fns[-1]
        found: set[str] = set()
        for s in statements:
            _names(s, found)
        #: every name the script mentions (blackboard keys or enums)
        self.names: frozenset[str] = frozenset(found)
        #: no assignment anywhere: the value depends on the blackboard only (it can be cached
        #: until the blackboard is written)
        self.pure: bool = not any(_assigns(s) for s in statements)

    def run(self, env: ScriptEnv) -> Any:
        """Evaluate every statement; the last one's value (None: BT.CPP's empty value)."""
        try:
            for fn in self._first:
                fn(env)
            return self._last(env)
        except EvalError as err:
            raise self._error(err, env) from None

    def run_bool(self, env: ScriptEnv) -> bool:
        """Evaluate, then cast to bool as BT.CPP's ``Any::cast<bool>`` does: an int
        must be 0 or 1, a double must not be negative, a string is an error."""
        try:
            for fn in self._first:
                fn(env)
            return to_bool(self._last(env))
        except EvalError as err:
            raise self._error(err, env) from None

    def _error(self, err: EvalError, env: Any) -> ScriptRuntimeError:
        hint = err.hint
        key = None
        if isinstance(err, UnknownKey):
            key = err.key
            keys = getattr(env, "keys", None)
            known: Iterable[str] = ()
            if callable(keys):
                try:
                    known = list(keys())
                except Exception:  # pragma: no cover - a foreign env's keys() failing
                    known = ()
            hint = did_you_mean(key, known) or \
                f"no blackboard entry '{key}': create it with '{key} := ...' or an output port"
        return ScriptRuntimeError(err.reason, self.source, self.loc, hint, key)

    def __repr__(self) -> str:
        return f"CompiledScript({self.source!r})"


def compile_script(source: str, loc: SourceLoc | None = None) -> CompiledScript:
    """Parse `source` once. Raises `ScriptSyntaxError` (an `errors.ScriptError`) with
    the position of the bad character, mapped into the file of `loc` when possible."""
    try:
        statements = parse(source)
    except ParseError as err:
        raise ScriptSyntaxError(err.reason, source, err.pos, loc, err.hint) from None
    return CompiledScript(source, statements, loc)


__all__ = [
    "compile_script", "CompiledScript", "ScriptEnv", "DictEnv",
    "ScriptSyntaxError", "ScriptRuntimeError", "ScriptError",
    "to_bool", "to_string", "BTCPP_4_10_DIFFERENCES",
]
