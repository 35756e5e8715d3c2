"""Ports: declarations, string conversion (BT.CPP's `convertFromString`) and output handles.

A plugin's ports are its signature.  `def go_to(vehicle, depth: float, speed: float = 1.2)`
declares the input ports `depth` (required, float) and `speed` (optional, default 1.2).
`Output[T]` declares an output port; the parameter then receives an `OutputPort` whose
`set(value)` writes the blackboard entry the XML connects it to (`found="{found}"`).
"""

from __future__ import annotations

import enum
import inspect
import re
import typing
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from ..core.strtod import STRTOD, StodError, stod

T = TypeVar("T")

REQUIRED = inspect.Parameter.empty


class _OutputMarker(Generic[T]):
    pass


class Output(Generic[T]):
    """Annotation marking an output port: `def detect(found: Output[bool])`."""


class InOut(Generic[T]):
    """Annotation marking a bidirectional port: the parameter receives an `OutputPort` with `get()` too."""


@dataclass
class PortInfo:
    name: str
    direction: str = "input"  # "input" | "output" | "inout"
    type: Any = None  # a Python type, typing alias (list[float]) or None (any)
    default: Any = REQUIRED  # REQUIRED means the port must be given
    description: str = ""

    @property
    def required(self) -> bool:
        return self.default is REQUIRED and self.direction == "input"

    @property
    def type_name(self) -> str:
        return type_name(self.type)

    @property
    def default_string(self) -> str | None:
        if self.default is REQUIRED or self.default is None:
            return None
        return to_string(self.default)


def type_name(tp: Any) -> str:
    if tp is None:
        return "any"
    if tp is float:
        return "double"
    if tp is int:
        return "int"
    if tp is bool:
        return "bool"
    if tp is str:
        return "std::string"
    origin = typing.get_origin(tp)
    if origin in (list, tuple):
        args = typing.get_args(tp)
        inner = type_name(args[0]) if args else "std::string"
        return f"std::vector<{inner}>"
    return getattr(tp, "__name__", str(tp))


_TRUE = {"true", "True", "TRUE", "1"}
_FALSE = {"false", "False", "FALSE", "0"}


class ConversionError(ValueError):
    pass


#: BT.CPP's `int` (what an `int` port is in a palette: `type_name(int) == "int"`)
INT_MIN, INT_MAX = -2**31, 2**31 - 1
_INT_PREFIX = re.compile(r"-?[0-9]+")


def int_prefix(s: str) -> tuple[int, str] | None:
    """`std::from_chars` for an integer, as BT.CPP 4.8's `convertFromString<int>` calls it: an
    optional '-' and ASCII digits at the very start (no blank, no '+', no fullwidth or
    Arabic-Indic digit), the rest of the text ignored; (value, the ignored rest) or None."""
    m = _INT_PREFIX.match(s)
    if m is None:
        return None
    digits = m.group().lstrip("-").lstrip("0")
    if len(digits) > 19:   # beyond int64 (and Python's 4,300-digit int() limit): out of range
        return (INT_MAX + 1) * (-1 if s.startswith("-") else 1) * 2**40, s[m.end():]
    return int(m.group()), s[m.end():]


def ignored_tail(value: str, tp: Any) -> str | None:
    """The text after the number that BT.CPP's conversion of `value` to `tp` silently ignores
    (`'10abc'` read as 10, `'0x10'` as 0), or None: for `validate`'s warning."""
    if not isinstance(value, str):
        return None
    if tp is int:
        got = int_prefix(value)
        return got[1] if got is not None and got[1] else None
    if tp is float:
        m = STRTOD.match(value)
        return value[m.end():] if m is not None and m.end() < len(value) else None
    return None


def convert(value: Any, tp: Any) -> Any:
    """Convert a port value (usually a string from the file) to the declared type.

    Follows BT.CPP 4.8's `convertFromString` exactly (checked against behaviortreepy in
    tests/test_port_numbers.py): an int is `std::from_chars` (`int_prefix`: ASCII digits at the
    start, an optional '-', no blank or '+', what follows ignored) within C++ `int`'s range; a
    double is `std::stod` (C `strtod`: leading blanks, a sign, hex, inf/nan; what follows
    ignored); a bool is exactly one of 1/true/True/TRUE, 0/false/False/FALSE; vectors are
    `;`-separated, each part converted so.  Non-string values pass through (ints widen to
    float where a float is wanted).
    """
    if tp is None or tp is Any:
        return value
    if not isinstance(value, str):
        if tp is float and isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
        if tp is str:
            return to_string(value)
        return value
    s = value
    if tp is str:
        return s
    if tp is float:
        try:
            return stod(s)
        except StodError as exc:
            why = " (out of range)" if exc.out_of_range else ""
            raise ConversionError(f"'{_shown(s)}' is not a number{why}") from None
    if tp is int:
        got = int_prefix(s)
        if got is None:
            raise ConversionError(f"'{_shown(s)}' is not an integer" + _why_not_int(s))
        if not INT_MIN <= got[0] <= INT_MAX:
            raise ConversionError(f"'{_shown(s)}' is out of the range of an int ({INT_MIN} to {INT_MAX})")
        return got[0]
    if tp is bool:
        if s in _TRUE:
            return True
        if s in _FALSE:
            return False
        raise ConversionError(f"'{_shown(s)}' is not a bool (use true or false" +
                              ("; no blanks around it)" if s.strip() in _TRUE | _FALSE else ")"))
    origin = typing.get_origin(tp)
    if origin in (list, tuple):
        args = typing.get_args(tp)
        inner = args[0] if args else str
        parts = [p for p in s.split(";")] if s.strip() else []
        out = [convert(p, inner) for p in parts]
        return tuple(out) if origin is tuple else out
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        try:
            return tp[s.strip()]
        except KeyError:
            names = ", ".join(m.name for m in tp)
            raise ConversionError(f"'{s}' is not one of {names}") from None
    if callable(tp):
        try:
            return tp(s)
        except Exception as exc:  # a user type's own parser
            raise ConversionError(f"'{s}' cannot be converted to {type_name(tp)}: {exc}") from None
    return s


def _shown(s: str) -> str:
    return s if len(s) <= 40 else s[:37] + "..."


def _why_not_int(s: str) -> str:
    t = s.lstrip()
    if t != s and int_prefix(t) is not None:
        return " (BT.CPP allows no blank before it)"
    if t.startswith("+"):
        return " (BT.CPP allows no '+' sign)"
    if t[:1].isdigit() or t[1:2].isdigit():
        return " (BT.CPP reads ASCII digits 0-9 only)"
    return ""


def to_string(value: Any) -> str:
    """The inverse of `convert` for writing values back to files."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return ";".join(to_string(v) for v in value)
    if isinstance(value, enum.Enum):
        return value.name
    return str(value)


def is_blackboard_pointer(s: str) -> bool:
    return len(s) >= 3 and s[0] == "{" and s[-1] == "}"


def strip_pointer(s: str) -> str:
    return s[1:-1].strip()


class OutputPort:
    """What an `Output[T]` parameter receives: `set(value)` writes the connected blackboard entry."""

    __slots__ = ("name", "_bb", "_key", "type")

    def __init__(self, name: str, blackboard: Any, key: str | None, tp: Any = None):
        self.name = name
        self._bb = blackboard
        self._key = key
        self.type = tp

    @property
    def connected(self) -> bool:
        return self._key is not None

    @property
    def key(self) -> str | None:
        return self._key

    def set(self, value: Any) -> None:
        if self._key is not None:
            self._bb[self._key] = value

    def get(self, default: Any = None) -> Any:
        if self._key is None:
            return default
        return self._bb.get(self._key, default)

    def __repr__(self) -> str:
        return f"OutputPort({self.name!r} -> {self._key!r})"


__all__ = ["Output", "InOut", "PortInfo", "REQUIRED", "convert", "to_string", "type_name",
           "ConversionError", "OutputPort", "is_blackboard_pointer", "strip_pointer"]
