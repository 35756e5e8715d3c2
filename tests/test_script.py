"""bt_interp.script: the BT.CPP 4.8 scripting language.

Expected values below are BT.CPP 4.8.2's (``tests/test_script_diff.py`` checks
the same kinds of cases against BT.CPP itself, plus random ones).
"""

from __future__ import annotations

import math

import pytest

from bt_interp.core.errors import ScriptError
from bt_interp.core.model import SourceLoc
from bt_interp.script import (BTCPP_4_10_DIFFERENCES, CompiledScript, DictEnv, ScriptEnv,
                              ScriptRuntimeError, ScriptSyntaxError, compile_script, to_bool,
                              to_string)

NAN = float("nan")


def run(src: str, data: dict | None = None, enums: dict | None = None):
    return compile_script(src).run(DictEnv({} if data is None else data, enums))


def same(a, b) -> bool:
    """Equal value *and* type (1 is not 1.0 here: BT.CPP's int64 vs double)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, float) and math.isnan(a):
        return math.isnan(b)
    return a == b


# --- literals --------------------------------------------------------------------

@pytest.mark.parametrize("src, value", [
    ("42", 42), ("0", 0), ("007", 7), ("+5", 5), ("0x1F", 31), ("0X1f", 31),
    ("9223372036854775807", 9223372036854775807),
    ("1.5", 1.5), ("+1.5", 1.5), ("1e3", 1000.0), ("1E-2", 0.01), ("2.5e+1", 25.0), ("0e5", 0.0),
    ("'text'", "text"), ('"double"', "double"), ("''", ""), ("'a\nb'", "a\nb"),
    ("true", True), ("false", False),
    ("-5", -5.0),  # a unary minus on 5: arithmetic is double
])
def test_literals(src, value):
    assert same(run(src), value)


@pytest.mark.parametrize("src, reason, col", [
    ("1.", "invalid suffix on integer literal", 2),
    (".5", "unexpected character '.'", 1),
    ("1..2", "invalid suffix on integer literal", 2),
    ("12abc", "invalid suffix on integer literal", 3),
    ("1e", "invalid suffix on integer literal", 2),
    ("1.5.2", "invalid suffix on integer literal", 2),
    ("0x", "expected hexadecimal digit", 3),
    ("0x1g", "invalid suffix on integer literal", 4),
    ("99999999999999999999", "integer overflow", 1),
    ("-9223372036854775808", "integer overflow", 2),  # '-' is an operator, the literal overflows
    ("+ 1", "expected digit", 2),
    ("'abc", "missing closing quote (unterminated string)", 2),
    ("'é'", "non-ASCII character in string literal", 2),
    ("true_flag := 1", "expected ';'", 5),  # 4.8 reads 'true' then '_flag'
    ("1e400", "real literal out of range", 1),
])
def test_bad_literals(src, reason, col):
    with pytest.raises(ScriptSyntaxError) as ei:
        compile_script(src)
    assert (ei.value.reason, ei.value.script_col) == (reason, col)


# --- operators ---------------------------------------------------------------------

VARS = {"i": 2, "z": 0, "o": 1, "d": 2.5, "n": -1.5, "s": "abc", "t": "10", "b": True, "f": False}


@pytest.mark.parametrize("src, value", [
    # arithmetic: always double
    ("1 + 1", 2.0), ("i + o", 3.0), ("i * d", 5.0), ("7 / 2", 3.5), ("i - 5", -3.0),
    ("b + 1", 2.0), ("1 / 0", math.inf), ("-1 / 0", -math.inf), ("0 / 0", NAN),
    ("'a' + 'b'", "ab"), ("-i", -2.0), ("- - 3", 3.0), ("3 -- 2", 5.0), ("1 +- 2", -1.0),
    ("2 * -3", -6.0), ("1 + +2", 3.0),
    # bitwise: integers (or integral doubles), result double
    ("6 & 3", 2.0), ("6 | 3", 7.0), ("6 ^ 3", 5.0), ("~5", -6.0), ("~1.5", -2.0),
    ("2.0 & 3", 2.0), ("~~1", 1.0), ("!~1", 0.0), ("~!1", -1.0),
    # string concatenation formats numbers like C's %f
    ("'a' .. 'b'", "ab"), ("'a' .. 1", "a1"), ("'a' .. 1.5", "a1.500000"), ("1 .. 'a'", "1a"),
    ("s .. b", "abc1"), ("'q' .. (0/0)", "q-nan"), ("'a' .. 1 .. 2", "a12"),
    ("1 .. 2", None),  # two numbers: BT.CPP returns an empty value
    # logic: 1.0 / 0.0, both sides evaluated
    ("1 && 1", 1.0), ("1 && 0", 0.0), ("0 || 1", 1.0), ("0 || 0", 0.0), ("2.0 && 1", 1.0),
    ("0.5 && 1", 1.0), ("b && !f", 1.0), ("!i", 0.0), ("!0", 1.0), ("!d", 0.0), ("!!1", 1.0),
    # comparisons
    ("1 < 2", 1.0), ("2 < 1", 0.0), ("1 <= 1", 1.0), ("2 >= 3", 0.0), ("1 != 1", 0.0),
    ("1 == 1.00000001", 1.0), ("1 == 1.001", 0.0), ("i == 2.0", 1.0), ("b == 1", 1.0),
    ("'a' < 'b'", 1.0), ("s == 'abc'", 1.0), ("s != 'abd'", 1.0), ("'abd' > 'abc'", 1.0),
    ("t < 9", 0.0), ("t == 10", 1.0), ("' 5' == 5", 1.0), ("'0x1A' == 26", 1.0),
    ("'12abc' == 12", 1.0), ("'true' == 1", 1.0), ("'false' == 0", 1.0), ("'inf' > 1", 1.0),
    ("(0/0) < 1", 1.0), ("(0/0) > 1", 1.0), ("(0/0) == (0/0)", 0.0), ("(1/0) == (1/0)", 0.0),
    # ternary
    ("o ? 'yes' : 'no'", "yes"), ("z ? 'yes' : 'no'", "no"), ("t ? 1 : 2", 1), ("d ? i : z", 2),
    ("1 ? 2 ? 3 : 4 : 5", 3), ("(1 ? 0 : 1) ? 4 : 5", 5), ("1 < 2 ? 'a' : 'b'", "a"),
])
def test_operators(src, value):
    assert same(run(src, dict(VARS)), value)


@pytest.mark.parametrize("src, value", [
    # 4.8.2 makes + - * / right-associative
    ("1 - 2 - 3", 2.0), ("8 / 4 * 2", 1.0), ("16 / 4 / 2 / 2", 4.0), ("1 - 2 + 3", -4.0),
    ("1 + 2 - 3 * 4 / 5", 0.5999999999999996),
    ("2 * 3 - 1", 5.0), ("1 - 2 * 3 - 4", -1.0), ("(1 - 2) - 3", -4.0),
    # bitwise and string operators are left-associative; & binds tighter than | and ^
    ("1 | 2 ^ 3", 0.0), ("1 ^ 3 | 1", 3.0), ("2 | 1 & 0", 2.0),
    # || and && are one level, left to right
    ("1 || 0 && 0", 0.0), ("0 && 0 || 1", 1.0),
    # comparisons are chains; arithmetic binds tighter
    ("1 < 2 < 3", 1.0), ("3 > 2 > 1", 1.0), ("1 < 2 == 1", 0.0), ("1 == 1 == 1", 1.0),
    ("3 - 1 == 2", 1.0), ("1 - 2 - 3 < 5 - 1 - 1", 1.0),
    # the ternary's else part is a logical expression, its middle any expression
    ("0 ? 2 : 3 + 1", 4.0), ("1 ? y := 2 : 3", 2), ("1 || 1 ? 5 : 6", 5), ("(1 ? 2 : 3) + 1", 3.0),
])
def test_precedence_and_associativity(src, value):
    assert same(run(src), value)


def test_chain_stops_at_the_first_false_link():
    # 'nope' does not exist, but is never evaluated
    assert run("1 > 2 < nope") == 0.0
    with pytest.raises(ScriptRuntimeError, match="Variable not found: nope"):
        run("1 < 2 < nope")


def test_logic_does_not_short_circuit():
    # BT.CPP evaluates both operands of && and ||
    with pytest.raises(ScriptRuntimeError, match="Variable not found: nope"):
        run("0 && nope")
    env = DictEnv({"a": 0})
    compile_script("1 || (a := 1)").run(env)
    assert env.data["a"] == 1


@pytest.mark.parametrize("src, col", [
    ("1 + 2 | 3", 7), ("!1 + 1", 4), ("-1 | 2", 4), ("'a' .. 1 + 2", 10), ("1 + 2 .. 'a'", 7),
    ("'a' .. -1", 8), ("!a == -b", 7), ("!z || -1.0", 7), ("!o ? 2 : -3", 10), ("1 + (2) | 3", 9),
])
def test_operator_groups_cannot_mix(src, col):
    with pytest.raises(ScriptSyntaxError) as ei:
        compile_script(src)
    assert ei.value.reason == "operator cannot be mixed with previous operators"
    assert ei.value.script_col == col
    assert "parentheses" in ei.value.hint


@pytest.mark.parametrize("src", ["(1 + 2) | 3", "-1 ? !0 : 1", "1 ? (2 | 1) : -3", "!a && (-b < 0)"])
def test_parentheses_and_the_ternary_middle_reset_the_group(src):
    compile_script(src)


# --- assignment -------------------------------------------------------------------

@pytest.mark.parametrize("src, key, value", [
    ("x := 1", "x", 1), ("x := 1.5", "x", 1.5), ("x := 1 + 1", "x", 2.0), ("x := true", "x", True),
    ("x := 'a'", "x", "a"), ("x := -5", "x", -5.0), ("x := 1 < 2", "x", 1.0),
    ("@x := 5", "x", 5), ("(x) := 3", "x", 3),
    # an existing entry keeps its type
    ("i := 5", "i", 5), ("i = 2.0", "i", 2), ("i += 1", "i", 3), ("i += 2.0", "i", 4),
    ("i = i + 1", "i", 3), ("d = 2", "d", 2.0), ("d *= 2", "d", 5.0), ("d /= 0", "d", math.inf),
    ("s = 'z'", "s", "z"), ("s += 'x'", "s", "abcx"), ("b = 0", "b", False), ("b = 5", "b", 5),
    # a numeric string assigned to a (untyped) numeric entry: strtod, and it becomes a double
    ("i = '7'", "i", 7.0), ("i = '7.5'", "i", 7.5), ("i = 'true'", "i", 1.0),
    ("x := 3 ; x := x .. 'a' .. x", "x", 3.0),
    ("x := (x := 4) + 1", "x", 5),
])
def test_assignment(src, key, value):
    data = dict(VARS)
    result = run(src, data)
    assert same(data[key], value)
    assert same(result, value)


@pytest.mark.parametrize("src, reason", [
    ("nope = 1", "The blackboard entry [nope] doesn't exist, yet.\n"
                 "If you want to create a new one, use the operator [:=] instead of [=]"),
    ("nope += 1", "The blackboard entry [nope] doesn't exist, yet.\n"
                  "If you want to create a new one, use the operator [:=] instead of [=]"),
    ("i = 1.5", "Error assigning a value to entry [i] with type [int]. \n"
                "The right operand has type [float] and can't be converted to [int]"),
    ("s = 1", "Error assigning a value to entry [s] with type [str]. \n"
              "The right operand has type [int] and can't be converted to [str]"),
    ("i = 'abc'", "Any failed string to number conversion"),
    ("i += 1.5", "Invalid floating point to integer conversion"),
    ("i /= 0", "Invalid floating point to integer conversion"),
    ("s += 1", "This Assignment operator can't be used with a non-numeric type"),
    ("i += 'a'", "Any::copyInto fails"),
    ("s -= 'b'", "Operator not supported for strings"),
    ("1 = 2", "Assignment left operand not a blackboard entry"),
    ("x := 1 .. 2", "The right operand of the operator [:=] is not initialized"),
])
def test_assignment_errors(src, reason):
    data = dict(VARS)
    with pytest.raises(ScriptRuntimeError) as ei:
        run(src, data)
    assert ei.value.reason == reason
    assert data == VARS  # nothing was written


def test_typed_entries_convert_strings_with_their_type():
    env = DictEnv({"i": 2, "f": True, "d": 1.0}, types={"i": int, "f": bool, "d": float})
    compile_script("i = '7.5'; f = 'False'; d = ' 2.5'").run(env)
    assert env.data == {"i": 7, "f": False, "d": 2.5}
    with pytest.raises(ScriptRuntimeError, match=r"Can't convert string \[x\] to integer"):
        compile_script("i = 'x'").run(env)


@pytest.mark.parametrize("src, reason, col", [
    ("a := b := 1", "operator cannot be chained", 8),
    ("1 ? 2 : 3 ? 4 : 5", "operator cannot be chained", 11),
    ("x := 1;", "unexpected trailing separator", 7),
    ("x := 1;;x := 2", "expected operand", 8),
    (";x := 1", "expected operand", 1),
    ("x := 1 x := 2", "expected ';'", 8),
    ("x := 1\ny := 2", "expected ';'", 1),
    ("x := 1 +* 2", "expected operand", 9),
    ("x := (1 + 2", "expected ')'", 12),
    ("x := 1 ? 2", "expected ':'", 11),
    ("x := $", "unexpected character '$'", 6),
    ("x := 1 # 2", "expected ';'", 8),
    ("x := a.b", "expected ';'", 7),
    ("", "empty script", 1),
    ("  ", "empty script", 1),
])
def test_syntax_errors(src, reason, col):
    with pytest.raises(ScriptSyntaxError) as ei:
        compile_script(src)
    assert (ei.value.reason, ei.value.script_col) == (reason, col)
    assert isinstance(ei.value, ScriptError)


@pytest.mark.parametrize("src", [
    "x := 1 ;\n y := 2", "x := (1 +\n2)", "x := 1 +\n 2", "\nx := 1", "x := 1\n", "x := 1\t+ 2",
    "x := 1 + \\\n 2", "x:=-1", "x := 1; x=-1", "y := 1; y =! 0", "x := 1 ?2:3",
])
def test_whitespace_and_tight_operators(src):
    compile_script(src)


# --- run-time errors ---------------------------------------------------------------

@pytest.mark.parametrize("src, reason", [
    ("nope", "Variable not found: nope"),
    ("s + 1", "Operation not permitted"),
    ("s - s", "Operation not permitted"),
    ("-s", "Invalid operator for std::string"),
    ("1.5 & 1", "Binary operators are not allowed if one of the operands is not an integer"),
    ("~1e19", "Number out of range for bitwise operation"),
    ("2 && 1", "Logic operators are not allowed if one of the operands is not castable to bool"),
    ("-1 || 1", "Logic operators are not allowed if one of the operands is not castable to bool"),
    ("s || 1", "Operation not permitted"),
    ("s == 1", "Any failed string to number conversion"),
    ("s ? 1 : 2", "Any failed string to number conversion"),
    ("1 .. 2 .. 'a'", "The left operand of the operator [..] is not initialized"),
    ("9223372036854775807 + 0",
     "Loss of precision when converting a large integer number to floating point:9223372036854775807"),
])
def test_runtime_errors(src, reason):
    with pytest.raises(ScriptRuntimeError) as ei:
        run(src, dict(VARS))
    assert ei.value.reason == reason
    assert ei.value.message == f"error in script [{src}]: {reason}"


def test_unknown_key_suggests_a_close_one():
    with pytest.raises(ScriptRuntimeError) as ei:
        run("batery > 20", {"battery": 50.0})
    assert ei.value.key == "batery"
    assert ei.value.hint == "did you mean 'battery'?"


def test_runtime_error_carries_the_attribute_location():
    loc = SourceLoc("dive.xml", 7, 12)
    code = compile_script("depth > limit", loc)
    with pytest.raises(ScriptRuntimeError) as ei:
        code.run(DictEnv({"depth": 3.0}))
    assert ei.value.loc == loc
    assert str(ei.value).startswith("dive.xml:7:12: error in script [depth > limit]: "
                                    "Variable not found: limit")


# --- conditions (cast<bool>) ---------------------------------------------------------

@pytest.mark.parametrize("src, truth", [
    ("1", True), ("0", False), ("true", True), ("false", False), ("1.0", True), ("0.5", True),
    ("0.0", False), ("0/0", True), ("i > 1", True), ("o && !f", True), ("b", True), ("f", False),
])
def test_run_bool(src, truth):
    assert compile_script(src).run_bool(DictEnv(dict(VARS))) is truth


@pytest.mark.parametrize("src, reason", [
    ("2", "Implicit casting to bool is not allowed"),
    ("-1", "Value is negative and can't be converted to unsigned"),
    ("-0.5", "Value is negative and can't be converted to unsigned"),
    ("'true'", "no known safe conversion between [std::string] and [bool]"),
    ("1 .. 2", "Any::cast failed because it is empty"),
])
def test_run_bool_errors(src, reason):
    with pytest.raises(ScriptRuntimeError) as ei:
        compile_script(src).run_bool(DictEnv({}))
    assert ei.value.reason == reason


# --- enums, root keys, the environment -------------------------------------------------

def test_enums_win_over_keys_and_are_doubles():
    enums = {"RED": 1, "GREEN": 2}
    assert same(run("RED", {"RED": "the key"}, enums), 1.0)
    assert run("color == GREEN", {"color": 2}, enums) == 1.0
    assert run("c := RED; c", {}, enums) == 1.0
    # a string compared with a number is looked up in the enums too
    assert run("mode == 2", {"mode": "GREEN"}, enums) == 1.0


def test_root_keys():
    root: dict = {"x": 1}
    env = DictEnv({"x": 10}, root=root)
    assert compile_script("@x + x").run(env) == 11.0
    compile_script("@y := 5").run(env)
    assert root["y"] == 5 and "y" not in env.data


def test_empty_entries_are_not_initialized():
    with pytest.raises(ScriptRuntimeError, match=r"left operand of the operator \[\+\] is not initialized"):
        run("x + 1", {"x": None})
    with pytest.raises(ScriptRuntimeError, match="left operand of the operator"):
        run("x += 1", {"x": None})
    assert run("x = 3", {"x": None}) == 3


def test_dict_env_is_a_script_env():
    assert isinstance(DictEnv(), ScriptEnv)


# --- the compiled object and its errors -------------------------------------------------

def test_compiled_script():
    code = compile_script("count := count + 1; count > limit")
    assert isinstance(code, CompiledScript)
    assert code.names == {"count", "limit"}
    env = DictEnv({"count": 0, "limit": 2})
    assert [code.run_bool(env) for _ in range(4)] == [False, False, True, True]
    assert env.data["count"] == 4


def test_syntax_error_without_a_file_shows_the_script():
    with pytest.raises(ScriptSyntaxError) as ei:
        compile_script("battery > 20 &&& !leak")
    assert ei.value.format().splitlines() == [
        "<string>:1:16: error: invalid script: expected operand (at column 16 of the script)",
        "    battery > 20 &&& !leak",
        "                   ^",
    ]


XML = """<root BTCPP_format="4">
  <BehaviorTree ID="Dive">
    <Script code="depth := 5; ok := depth &lt; 2 +* 3"/>
    <Sequence _skipIf="battery &gt; 20 &amp;&amp; !leak )"/>
  </BehaviorTree>
</root>
"""


@pytest.mark.parametrize("line, col, script, want_col", [
    (3, 19, "depth := 5; ok := depth < 2 +* 3", 51),  # loc at the value: the caret under '*'
    (3, 13, "depth := 5; ok := depth < 2 +* 3", 51),  # loc at the attribute name
    (3, 5, "depth := 5; ok := depth < 2 +* 3", 51),   # loc at the element
    (4, 24, "battery > 20 && !leak )", 57),           # entities before the bad character
])
def test_syntax_error_points_into_the_xml_file(line, col, script, want_col):
    with pytest.raises(ScriptSyntaxError) as ei:
        compile_script(script, SourceLoc("dive.xml", line, col, text=XML))
    err = ei.value
    assert (err.loc.file, err.loc.line, err.loc.col) == ("dive.xml", line, want_col)
    text = err.format().splitlines()
    assert text[0].startswith(f"dive.xml:{line}:{want_col}: error: invalid script: ")
    assert text[1].strip() == XML.splitlines()[line - 1].strip()
    assert text[2].index("^") - 4 == want_col - 1  # the caret under the bad character
    assert XML.splitlines()[line - 1][want_col - 1] in "*)"


def test_syntax_error_falls_back_to_the_script_in_the_hint():
    # the file does not contain the script (e.g. generated): the hint shows it, with a caret
    with pytest.raises(ScriptSyntaxError) as ei:
        compile_script("a := 1 +* 2", SourceLoc("gen.xml", 1, 1, text="<root/>\n"))
    err = ei.value
    assert (err.loc.line, err.loc.col) == (1, 1)
    lines = err.format().splitlines()
    assert lines[-2] == "  hint: script: a := 1 +* 2"
    assert lines[-1].index("^") == lines[-2].index("*")


# --- helpers ---------------------------------------------------------------------------

@pytest.mark.parametrize("value, text", [
    (1, "1"), (True, "1"), (1.5, "1.500000"), (-0.0, "-0.000000"), (1e20, "100000000000000000000.000000"),
    (math.inf, "inf"), (-math.inf, "-inf"), ("s", "s"),
])
def test_to_string(value, text):
    assert to_string(value) == text


def test_to_bool_matches_run_bool():
    assert to_bool(1) is True and to_bool(0.0) is False


def test_the_4_10_differences_are_documented():
    assert "left-associative" in BTCPP_4_10_DIFFERENCES
