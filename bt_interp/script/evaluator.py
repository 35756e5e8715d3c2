"""Turn a parsed script into Python closures, with BT.CPP 4.8.2's value rules.

Each AST node becomes one closure ``f(env) -> value``, built once; evaluating a
script is then plain function calls, with no tree walking or type dispatch on
node kinds at run time.

Values are what a BT.CPP ``Any`` holds, mapped to Python:

=====================  ===================================================
BT.CPP                 Python
=====================  ===================================================
int64 (and bool)       ``int`` (``bool`` is an int; a literal ``true`` is ``True``)
double                 ``float``
std::string            ``str``
empty Any              ``None`` (an entry that exists but holds no value)
=====================  ===================================================

The rules (``scripting/operators.hpp``, ``utils/safe_any.hpp``), which surprise:

* arithmetic always computes in double: ``1 + 1`` is ``2.0``; ``-5`` is ``-5.0``;
  ``x / 0`` is ``inf``/``nan``, never an error;
* comparisons, ``&&``, ``||`` and ``!`` return ``1.0`` / ``0.0``;
  ``==`` / ``!=`` on numbers allow a difference of ``FLT_EPSILON``;
* a string is never converted in arithmetic (``'1' + 1`` is an error) but is in
  comparisons with a number (``'10' < 9`` compares 10.0 < 9; ``'true'`` is 1),
  with C's ``strtod`` (``' 5'``, ``'12abc'`` and ``'0x5'`` are 5, 12 and 5);
* ``..`` formats numbers like C's ``%f`` (``'a' .. 1.5`` is ``'a1.500000'``)
  and two numbers joined with ``..`` give an *empty* value;
* ``&& || `` and conditions accept a number only if BT.CPP can cast it to bool:
  an int must be 0 or 1, a double must not be negative (``-1.0 && 1`` fails);
* ``&& ||`` evaluate both sides (no short circuit); a chained comparison stops
  at the first false link;
* ``x := v`` on an existing entry keeps the entry's type (``count := count + 1``
  stays an int; assigning 1.5 to it is an error); a numeric string assigned to
  a numeric entry is converted with strtod (and the entry becomes a double).
"""

from __future__ import annotations

import math
import operator
import re
from typing import Any, Callable

from ..core import strtod as _strtod
from .parser import Assign, Binary, Compare, Literal, Name, Ternary, Unary

FLT_EPSILON = 1.1920928955078125e-07
INT64_MAX = (1 << 63) - 1
INT64_MIN = -(1 << 63)
_MAX_EXACT = (1 << 53) - 1
_TWO63 = float(1 << 63)
_NEG_NAN = -float("nan")  # what x86 produces for 0/0 (printed "-nan" by C)

Value = Any  # int | float | str | bool | None
Fn = Callable[[Any], Any]


class EvalError(Exception):
    """A run-time error inside a script; `bt_interp.script` adds the script and location."""

    def __init__(self, reason: str, hint: str | None = None):
        super().__init__(reason)
        self.reason = reason
        self.hint = hint


class UnknownKey(EvalError):
    def __init__(self, key: str):
        super().__init__(f"Variable not found: {key}")
        self.key = key


# --- conversions (BT::Any::cast<T>) ------------------------------------------

def type_name(v: Value) -> str:
    if v is None:
        return "empty"
    return type(v).__name__


def to_double(v: Value) -> float:
    """cast<double> of a number: an int beyond 2**53 cannot be converted exactly."""
    if type(v) is float:
        return v
    if -_MAX_EXACT <= v <= _MAX_EXACT:
        return float(v)
    raise EvalError("Loss of precision when converting a large integer number to "
                    f"floating point:{int(v)}")


_STRTOD = _strtod.STRTOD


def stod(s: str) -> float:
    """std::stod: C strtod on the longest valid prefix, an error when nothing converts
    or the value is out of range (`bt_interp.core.strtod`)."""
    try:
        return _strtod.stod(s)
    except _strtod.StodError as exc:
        raise EvalError("Any failed string to number conversion",
                        "the number is out of range" if exc.out_of_range else None) from None


def string_to_double(s: str, env: Any) -> float:
    """BT.CPP's StringToDouble: 'true'/'false', then the enums, then strtod."""
    if s == "true":
        return 1.0
    if s == "false":
        return 0.0
    enums = env.enums
    if enums and s in enums:
        return float(enums[s])
    return stod(s)


_FROM_CHARS_INT = re.compile(r"-?[0-9]+")


def convert_from_string(kind: type, text: str) -> Value:
    """BT.CPP's convertFromString<T> for a typed entry (the port or C++ type of the
    entry decides, as in ``Blackboard::entryInfo(key)->converter()``)."""
    if kind is bool:
        if text in ("1", "true", "TRUE", "True"):
            return True
        if text in ("0", "false", "FALSE", "False"):
            return False
        raise EvalError("convertFromString(): invalid bool conversion")
    if kind is int:
        m = _FROM_CHARS_INT.match(text)  # std::from_chars: a prefix, no '+', no blanks
        if m is None or not INT64_MIN <= int(m.group()) <= INT64_MAX:
            raise EvalError(f"Can't convert string [{text}] to integer")
        return int(m.group())
    if kind is float:
        return stod(text)
    return text


def to_string(v: Value) -> str:
    """cast<std::string>: ints as digits, doubles as C's %f (std::to_string)."""
    t = type(v)
    if t is str:
        return v
    if t is float:
        if v != v:
            return "-nan" if math.copysign(1.0, v) < 0 else "nan"
        return "%f" % v
    return str(int(v))


def to_bool(v: Value) -> bool:
    """cast<bool>, used where BT.CPP expects a condition (ScriptCondition, _skipIf...)."""
    t = type(v)
    if t is bool:
        return v
    if t is float:
        if v < 0:
            raise EvalError("Value is negative and can't be converted to unsigned",
                            "BT.CPP cannot cast a negative number to bool")
        return v != 0.0
    if t is int:
        if v < 0:
            raise EvalError("Value is negative and can't be converted to unsigned",
                            "BT.CPP cannot cast a negative number to bool")
        if v > 1:
            raise EvalError("Implicit casting to bool is not allowed",
                            "an integer is a condition only if it is 0 or 1: compare it, e.g. 'n > 0'")
        return v == 1
    if v is None:
        raise EvalError("Any::cast failed because it is empty")
    raise EvalError("no known safe conversion between [std::string] and [bool]",
                    "a string is not a condition: compare it, e.g. \"mode == 'dive'\"")


def to_int64(v: Value) -> int:
    """cast<int64_t> of a number: a double must be integral and in range."""
    if type(v) is not float:
        return int(v)
    if v > _TWO63 or v < -_TWO63 or v != v or v != math.floor(v) or math.isinf(v):
        raise EvalError("Invalid floating point to integer conversion")
    if v == _TWO63:  # passes BT.CPP's range check, then wraps (x86)
        return INT64_MIN
    return int(v)


def _is_num(v: Value) -> bool:
    t = type(v)
    return t is float or t is int or t is bool


def _ieee_div(a: float, b: float) -> float:
    try:
        return a / b
    except ZeroDivisionError:
        if a != a:
            return a
        if a == 0.0:
            return _NEG_NAN
        negative = (a < 0) != (math.copysign(1.0, b) < 0)
        return -math.inf if negative else math.inf


_ARITH = {"+": operator.add, "-": operator.sub, "*": operator.mul, "/": _ieee_div}


def _not_init(side: str, op: str) -> EvalError:
    return EvalError(f"The {side} operand of the operator [{op}] is not initialized")


# --- compilation ---------------------------------------------------------------

def compile_node(node: Any) -> Fn:
    t = type(node)
    if t is Literal:
        return _c_literal(node)
    if t is Name:
        return _c_name(node)
    if t is Unary:
        return _c_unary(node)
    if t is Binary:
        if node.op in _ARITH:
            return _c_arith(node)
        if node.op == "..":
            return _c_concat(node)
        if node.op in ("&", "|", "^"):
            return _c_bitwise(node)
        return _c_logic(node)
    if t is Compare:
        return _c_compare(node)
    if t is Ternary:
        return _c_ternary(node)
    if t is Assign:
        return _c_assign(node)
    raise TypeError(f"not a script node: {node!r}")  # pragma: no cover


def _c_literal(node: Literal) -> Fn:
    value = node.value

    def literal(env: Any) -> Value:
        return value
    return literal


def _c_name(node: Name) -> Fn:
    key = node.name

    def name(env: Any) -> Value:
        enums = env.enums
        if enums and key in enums:
            return float(enums[key])
        try:
            return env.get_value(key)
        except KeyError:
            raise UnknownKey(key) from None
    return name


def _c_unary(node: Unary) -> Fn:
    operand = compile_node(node.operand)
    op = node.op

    def check(v: Value) -> float:
        if _is_num(v):
            return to_double(v)
        if type(v) is str:
            raise EvalError("Invalid operator for std::string",
                            f"'{op}' needs a number")
        raise EvalError("ExprUnaryArithmetic: undefined", "the operand is empty")

    if op == "-":
        def negate(env: Any) -> Value:
            v = operand(env)
            if type(v) is float:
                return -v
            return -check(v)
        return negate
    if op == "!":
        def logical_not(env: Any) -> Value:
            v = operand(env)
            if type(v) is not float:
                v = check(v)
            return 0.0 if v else 1.0
        return logical_not

    def complement(env: Any) -> Value:
        rv = check(operand(env))
        if rv > _TWO63 or rv < -_TWO63:
            raise EvalError("Number out of range for bitwise operation")
        iv = INT64_MIN if (rv != rv or rv == _TWO63) else int(rv)
        return float(~iv)
    return complement


#: the longest string a script may make (a script doubling a string in a loop would otherwise
#: take all memory); past it the script fails with a run-time error at its node
MAX_STRING_CHARS = 1 << 20


def _capped(s: str) -> str:
    if len(s) > MAX_STRING_CHARS:
        raise EvalError(f"string too long ({len(s):,} characters; a script's strings are limited to "
                        f"{MAX_STRING_CHARS:,})", "keep large data out of the blackboard's strings")
    return s


def _binary_operands(node: Binary) -> tuple[Fn, Fn]:
    return compile_node(node.lhs), compile_node(node.rhs)


def _c_arith(node: Binary) -> Fn:
    lhs, rhs = _binary_operands(node)
    op = node.op
    fn = _ARITH[op]

    def slow(a: Value, b: Value) -> Value:
        if a is None:
            raise _not_init("left", op)
        if b is None:
            raise _not_init("right", op)
        if _is_num(a) and _is_num(b):
            return fn(to_double(a), to_double(b))
        if op == "+" and type(a) is str and type(b) is str:
            return _capped(a + b) if len(a) + len(b) > MAX_STRING_CHARS else a + b
        raise EvalError("Operation not permitted",
                        f"'{op}' needs two numbers ({type_name(a)} {op} {type_name(b)}); "
                        "join strings with '..'" if op == "+" else
                        f"'{op}' needs two numbers ({type_name(a)} {op} {type_name(b)})")

    def arith(env: Any) -> Value:
        a = lhs(env)
        b = rhs(env)
        if type(a) is float and type(b) is float:
            return fn(a, b)
        return slow(a, b)
    return arith


def _c_concat(node: Binary) -> Fn:
    lhs, rhs = _binary_operands(node)

    def concat(env: Any) -> Value:
        a = lhs(env)
        b = rhs(env)
        if a is None:
            raise _not_init("left", "..")
        if b is None:
            raise _not_init("right", "..")
        sa = type(a) is str
        sb = type(b) is str
        if sa or sb:
            out = to_string(a) + to_string(b)
            return _capped(out) if len(out) > MAX_STRING_CHARS else out
        # two numbers: BT.CPP 4.8 falls through its switch and returns an empty value
        to_double(a), to_double(b)
        return None
    return concat


def _c_bitwise(node: Binary) -> Fn:
    lhs, rhs = _binary_operands(node)
    op = node.op
    fn = {"&": operator.and_, "|": operator.or_, "^": operator.xor}[op]

    def bitwise(env: Any) -> Value:
        a = lhs(env)
        b = rhs(env)
        if a is None:
            raise _not_init("left", op)
        if b is None:
            raise _not_init("right", op)
        if not (_is_num(a) and _is_num(b)):
            raise EvalError("Operation not permitted", f"'{op}' needs two integers")
        to_double(a), to_double(b)
        try:
            li = to_int64(a)
            ri = to_int64(b)
        except EvalError:
            raise EvalError("Binary operators are not allowed if one of the operands is "
                            "not an integer") from None
        return float(fn(li, ri))
    return bitwise


def _logic_bool(v: Value) -> bool:
    try:
        return to_bool(v)
    except EvalError:
        raise EvalError("Logic operators are not allowed if one of the operands is not "
                        "castable to bool",
                        "an int must be 0 or 1 and a double not negative; compare it instead, "
                        "e.g. 'n > 0'") from None


def _c_logic(node: Binary) -> Fn:
    lhs, rhs = _binary_operands(node)
    op = node.op
    is_and = op == "&&"

    def slow(a: Value, b: Value) -> float:
        if a is None:
            raise _not_init("left", op)
        if b is None:
            raise _not_init("right", op)
        if not (_is_num(a) and _is_num(b)):
            raise EvalError("Operation not permitted", f"'{op}' needs two conditions")
        to_double(a), to_double(b)
        la = _logic_bool(a)
        lb = _logic_bool(b)
        if is_and:
            return 1.0 if (la and lb) else 0.0
        return 1.0 if (la or lb) else 0.0

    if is_and:
        def logic_and(env: Any) -> Value:
            a = lhs(env)
            b = rhs(env)  # BT.CPP evaluates both sides
            if type(a) is float and type(b) is float and a >= 0.0 and b >= 0.0:
                return 1.0 if (a and b) else 0.0
            return slow(a, b)
        return logic_and

    def logic_or(env: Any) -> Value:
        a = lhs(env)
        b = rhs(env)
        if type(a) is float and type(b) is float and a >= 0.0 and b >= 0.0:
            return 1.0 if (a or b) else 0.0
        return slow(a, b)
    return logic_or


# BT.CPP tests the *opposite* relation and fails on it ("<" fails if lv >= rv), so
# with a NaN operand every ordering comparison holds: nan < 1, nan > 1 and nan != 1
# are all true there, and so here.
_FAILS_IF = {"<": operator.ge, ">": operator.le, "<=": operator.gt, ">=": operator.lt}


def _num_compare(op: str, lv: float, rv: float) -> bool:
    if op == "==":
        return abs(lv - rv) <= FLT_EPSILON
    if op == "!=":
        return not abs(lv - rv) <= FLT_EPSILON
    return not _FAILS_IF[op](lv, rv)


def _str_compare(op: str, lv: str, rv: str) -> bool:
    if op == "==":
        return lv == rv
    if op == "!=":
        return lv != rv
    return not _FAILS_IF[op](lv, rv)


def _compare(op: str, a: Value, b: Value, env: Any) -> bool:
    if a is None:
        raise _not_init("left", op)
    if b is None:
        raise _not_init("right", op)
    sa = type(a) is str
    sb = type(b) is str
    if not sa and not sb:
        return _num_compare(op, to_double(a), to_double(b))
    if sa and sb:
        return _str_compare(op, a, b)
    if sa:
        return _num_compare(op, string_to_double(a, env), to_double(b))
    return _num_compare(op, to_double(a), string_to_double(b, env))


def _c_compare(node: Compare) -> Fn:
    fns = [compile_node(o) for o in node.operands]
    ops = list(node.ops)
    if len(ops) == 1:
        op = ops[0]
        lhs, rhs = fns
        fails = _FAILS_IF.get(op)
        if fails is not None:
            def compare_one(env: Any) -> Value:
                a = lhs(env)
                b = rhs(env)
                ta = type(a)
                tb = type(b)
                if (ta is float or ta is int) and (tb is float or tb is int) \
                        and -_MAX_EXACT <= a <= _MAX_EXACT and -_MAX_EXACT <= b <= _MAX_EXACT:
                    return 0.0 if fails(a, b) else 1.0
                return 1.0 if _compare(op, a, b, env) else 0.0
            return compare_one

        def compare_eq(env: Any) -> Value:
            return 1.0 if _compare(op, lhs(env), rhs(env), env) else 0.0
        return compare_eq

    first = fns[0]
    rest = list(zip(ops, fns[1:]))

    def compare_chain(env: Any) -> Value:
        a = first(env)
        for op, fn in rest:
            b = fn(env)  # later operands are evaluated only while the chain holds
            if not _compare(op, a, b, env):
                return 0.0
            a = b
        return 1.0
    return compare_chain


def _c_ternary(node: Ternary) -> Fn:
    cond = compile_node(node.cond)
    then = compile_node(node.then)
    other = compile_node(node.other)

    def truth(v: Value) -> bool:
        # BT.CPP: (isType<SimpleString> && non-empty) || cast<double> != 0. Strings are
        # stored as std::string, so the first test never holds: a string goes through strtod.
        if v is None:
            raise EvalError("Any::cast failed because it is empty")
        if type(v) is str:
            return stod(v) != 0.0
        return to_double(v) != 0.0

    def ternary(env: Any) -> Value:
        v = cond(env)
        if (v if type(v) is float else truth(v)):
            return then(env)
        return other(env)
    return ternary


# --- assignment ----------------------------------------------------------------

def _store_into(value: Value, dst: Value) -> Value:
    """Any::copyInto: convert `value` to the type of the existing `dst` (both not None)."""
    tv = type(value)
    td = type(dst)
    if td is str:
        if tv is str:
            return value
        raise EvalError("Any::copyInto fails")
    if tv is str:
        raise EvalError("Any::copyInto fails")
    if td is float:
        return to_double(value)
    # int64 destination (bool entries are int64 in BT.CPP too)
    iv = to_int64(value)
    if td is bool and (iv == 0 or iv == 1):
        return bool(iv)
    return iv


def _c_assign(node: Assign) -> Fn:
    op = node.op
    value_fn = compile_node(node.value)
    if type(node.target) is not Name:
        def not_a_name(env: Any) -> Value:
            raise EvalError("Assignment left operand not a blackboard entry",
                            "only a blackboard key can be assigned to")
        return not_a_name
    key = node.target.name
    missing_msg = (f"The blackboard entry [{key}] doesn't exist, yet.\n"
                   "If you want to create a new one, use the operator [:=] instead of [=]")

    if op == ":=" or op == "=":
        create = op == ":="

        def assign(env: Any) -> Value:
            exists = env.has_value(key)
            if not exists and not create:
                raise EvalError(missing_msg, f"use '{key} := ...' to create it")
            value = value_fn(env)
            if value is None:
                raise _not_init("right", op)
            try:  # read after evaluating: the right side may itself have created the entry
                dst = env.get_value(key)
            except KeyError:
                dst = None
            if dst is None:
                new = value
            elif type(value) is str and type(dst) is not str:
                conv = getattr(env, "string_converter", None)
                convert = conv(key) if conv is not None else None
                if convert is not None:  # a typed entry: its own string conversion
                    new = convert(value)
                else:  # an untyped entry holding a number becomes a double
                    new = string_to_double(value, env)
            else:
                try:
                    new = _store_into(value, dst)
                except EvalError:
                    raise EvalError(
                        f"Error assigning a value to entry [{key}] with type "
                        f"[{type_name(dst)}]. \nThe right operand has type "
                        f"[{type_name(value)}] and can't be converted to [{type_name(dst)}]",
                        f"the entry '{key}' keeps its type once it has a value") from None
            env.set_value(key, new)
            return new
        return assign

    fn = _ARITH[op[0]]

    def compound(env: Any) -> Value:
        if not env.has_value(key):
            raise EvalError(missing_msg, f"create it first with '{key} := ...'")
        value = value_fn(env)
        if value is None:
            raise _not_init("right", op)
        dst = env.get_value(key)
        if dst is None:
            raise _not_init("left", op)
        if type(value) is str:
            if op != "+=":
                raise EvalError("Operator not supported for strings")
            new = to_string(dst) + value
            if len(new) > MAX_STRING_CHARS:
                _capped(new)
            if type(dst) is not str:
                raise EvalError("Any::copyInto fails",
                                f"cannot append a string to the numeric entry '{key}'")
        else:
            if type(dst) is str:
                raise EvalError("This Assignment operator can't be used with a non-numeric type")
            new = _store_into(fn(to_double(dst), to_double(value)), dst)
        env.set_value(key, new)
        return new
    return compound
