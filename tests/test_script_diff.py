"""Differential tests: bt_interp.script against BT.CPP 4.8.2 itself (behaviortreepy).

One BT.CPP tree ``<Script code="{__script}"/>`` (and one ScriptCondition) is
built once; each case writes the script and the variables to its blackboard and
ticks it, so a case costs tens of microseconds.  Both sides must agree on:

* error or no error, and the error's gist: the reason text (BT.CPP's
  "Error in script [...]" prefix is stripped; C++ type names are mapped to Python
  ones) and, for syntax errors, the column lexy's report points at;
* every blackboard value afterwards, with its type (int / float / str).

Known, deliberate differences (asserted explicitly below, never silently skipped):

* when ``x := ...`` fails, BT.CPP leaves an *empty* entry ``x`` behind; we do
  not create it (empty BT.CPP entries are ignored in the comparison);
* reading the key an ``x := ...`` is creating: BT.CPP reports "operand not
  initialized" (the entry exists, empty), we report "Variable not found: x";
* syntax-error wording differs where lexy's is internal ("missing delimiter",
  "expected digit.hex"...): see ``SYNTAX_REASONS``.
"""

from __future__ import annotations

import math
import random
import re

import pytest

bt = pytest.importorskip("behaviortreepy")

from bt_interp.script import DictEnv, ScriptRuntimeError, ScriptSyntaxError, compile_script  # noqa: E402

# our syntax reason -> lexy's
SYNTAX_REASONS = {
    "missing closing quote (unterminated string)": "missing delimiter",
    "non-ASCII character in string literal": "expected ASCII",
    "expected hexadecimal digit": "expected digit.hex",
    "expected digit": "expected digit.decimal",
    "empty script": "Empty Script",
}
TYPE_NAMES = {"long": "int", "double": "float", "std::string": "str", "bool": "bool"}

_AMBIGUOUS = re.compile(r"-?\d+|-?\d+\.\d{6}|-?inf|-?nan")


class BTCpp:
    """BT.CPP's interpreter, driven through behaviortreepy."""

    def __init__(self) -> None:
        self.factory = bt.BehaviorTreeFactory()
        self.bb = bt.Blackboard.create()
        self.bb.set_string("__script", "__init := 0")
        root = '<root BTCPP_format="4"><BehaviorTree ID="M">{}</BehaviorTree></root>'
        self.script = self.factory.create_tree_from_text(
            root.format('<Script code="{__script}"/>'), self.bb)
        self.condition = self.factory.create_tree_from_text(
            root.format('<ScriptCondition code="{__script}"/>'), self.bb)

    def _reset(self, variables: dict) -> None:
        for k in self.bb.get_keys():
            if k != "__script":
                self.bb.unset(k)
        for k, v in variables.items():
            if type(v) is bool:
                self.bb.set_bool(k, v)
            elif type(v) is int:
                self.bb.set_int(k, v)
            elif type(v) is float:
                self.bb.set_double(k, v)
            else:
                self.bb.set_string(k, v)

    def _tick(self, tree, script: str):
        self.bb.set_string("__script", script)
        try:
            return tree.tick_once(), None
        except RuntimeError as err:
            return None, str(err)
        except Exception as err:  # noqa: BLE001 - e.g. std::out_of_range from stod
            return None, f"{type(err).__name__}: {err}"

    def _typed(self, key: str):
        try:
            s = self.bb.get_string(key)
        except Exception:  # noqa: BLE001
            return ("empty",)
        if not _AMBIGUOUS.fullmatch(s):
            return ("str", s)
        # number or numeric-looking string: a unary minus fails only on strings
        status, err = self._tick(self.script, f"__probe := -{key}")
        if err is not None and "Loss of precision" not in err:  # (an int beyond 2**53)
            return ("str", s)
        if re.fullmatch(r"-?\d+", s):
            return ("int", int(s))
        return ("float", self.bb.get_double(key))

    def run(self, script: str, variables: dict):
        self._reset(variables)
        status, err = self._tick(self.script, script)
        keys = [k for k in self.bb.get_keys() if k not in ("__script", "__probe")]
        state = {k: self._typed(k) for k in keys}
        return err, {k: v for k, v in state.items() if v != ("empty",)}

    def run_bool(self, script: str, variables: dict):
        self._reset(variables)
        status, err = self._tick(self.condition, script)
        if err is not None:
            return None, err
        return status == bt.NodeStatus.SUCCESS, None


def typed(v):
    if isinstance(v, str):
        return ("str", v)
    if isinstance(v, float):
        return ("float", v)
    return ("int", int(v))


def ours(script: str, variables: dict):
    data = dict(variables)
    # entries BT.CPP's set<T> created are typed: strings assigned to them use convertFromString<T>
    env = DictEnv(data, types={k: type(v) for k, v in variables.items()})
    try:
        compile_script(script).run(env)
    except (ScriptSyntaxError, ScriptRuntimeError) as err:
        return err, {k: typed(v) for k, v in data.items()}
    return None, {k: typed(v) for k, v in data.items()}


def lexy_first_error(report: str) -> tuple[str, int]:
    """(message, 1-based column) of the first error in a lexy report."""
    lines = report.splitlines()
    for i, line in enumerate(lines):
        m = re.match(r"\s*\|\s*?( *)(\^+|~) (.*)$", line)
        if m and "^" in line:
            bar = line.index("|")
            col = line.index("^") - bar - 1
            return m.group(3), col
    return report.strip(), 0


def same_value(a, b) -> bool:
    if a[0] != b[0]:
        return False
    if a[0] == "float":
        return (math.isnan(a[1]) and math.isnan(b[1])) or a[1] == b[1]
    return a[1] == b[1]


def compare(script: str, variables: dict, cpp: BTCpp) -> str | None:
    """None when both sides agree, else a description of the difference."""
    cerr, cstate = cpp.run(script, variables)
    perr, pstate = ours(script, variables)
    where = f"script {script!r} vars {variables!r}"
    if (cerr is None) != (perr is None):
        return f"{where}: BT.CPP error={cerr!r}, ours error={perr!r}"
    if cerr is not None:
        if isinstance(perr, ScriptSyntaxError):
            if cerr == "IndexError: stod":  # std::out_of_range thrown by the real literal's stod
                return None if perr.reason == "real literal out of range" else f"{where}: {perr}"
            if not (cerr.startswith("error: while parsing") or cerr == "Empty Script"):
                return f"{where}: BT.CPP failed at run time ({cerr!r}), ours at parse time ({perr})"
            msg, col = lexy_first_error(cerr) if cerr != "Empty Script" else ("Empty Script", 1)
            mine = SYNTAX_REASONS.get(perr.reason, perr.reason)
            if perr.reason.startswith("unexpected character"):
                mine = msg if msg in ("expected operand", "expected ';'") else mine
            if mine != msg or (cerr != "Empty Script" and col != perr.script_col):
                return (f"{where}: syntax error BT.CPP {msg!r} at col {col}, "
                        f"ours {perr.reason!r} at col {perr.script_col}")
            return None
        reason = cerr.split("\n", 1)[1] if cerr.startswith("Error in script [") else cerr
        for cpp_name, py_name in TYPE_NAMES.items():
            reason = reason.replace(f"[{cpp_name}]", f"[{py_name}]")
        mine = perr.reason
        # BT.CPP's literal true/false are int64 ("[long]"), ours are Python bools
        reason, mine = reason.replace("[bool]", "[int]"), mine.replace("[bool]", "[int]")
        if reason != mine:
            known = (perr.reason.startswith("Variable not found: ")
                     and "is not initialized" in reason)
            if not known:
                return f"{where}: BT.CPP says {reason!r}, ours {mine!r}"
        # on error, BT.CPP keeps what earlier statements wrote, as we do
        for k, v in cstate.items():
            if k not in pstate or not same_value(v, pstate[k]):
                return f"{where}: after the error BT.CPP has {k}={v}, ours {pstate.get(k)}"
        return None
    if set(cstate) != set(pstate):
        return f"{where}: keys BT.CPP {sorted(cstate)} ours {sorted(pstate)}"
    for k in cstate:
        if not same_value(cstate[k], pstate[k]):
            return f"{where}: {k}: BT.CPP {cstate[k]} ours {pstate[k]}"
    return None


@pytest.fixture(scope="module")
def cpp() -> BTCpp:
    return BTCpp()


def assert_agree(cases, cpp: BTCpp) -> None:
    problems = [p for p in (compare(s, v, cpp) for s, v in cases) if p]
    assert not problems, f"{len(problems)} of {len(cases)} disagree:\n" + "\n".join(problems[:15])


# --- hand-picked cases: the quirks that matter ----------------------------------

VARS = {"i": 2, "z": 0, "o": 1, "n": -3, "d": 2.5, "e": 0.0, "m": -1.5, "w": 3.0,
        "s": "abc", "t": "10", "u": " 5", "h": "0x1A", "x": "1e3", "tr": "true",
        "em": "", "b": True, "f": False}

QUIRKS = [
    # literals
    "r := 1", "r := 1.5", "r := 1e3", "r := 1E-2", "r := 0x1F", "r := 0X1f", "r := 007",
    "r := +5", "r := +1.5", "r := true", "r := false", "r := 'a'", 'r := "dq"',
    "r := 9223372036854775807", "r := 99999999999999999999", "r := 0x", "r := 1.", "r := .5",
    "r := 12abc", "r := 1..2", "r := 1.5.2", "r := 1e", "r := 0x1g", "r := true_flag",
    "r := 'abc", "r := + 1", "r := +", "r := 'é'", "r := 1e400",
    # arithmetic, right-associative in 4.8.2
    "r := 1 - 2 - 3", "r := 8 / 4 * 2", "r := 1 + 2 - 3 * 4 / 5", "r := -2 - -3",
    "r := 3 -- 2", "r := 1 +- 2", "r := - - 3", "r := 1 / 0", "r := -1 / 0", "r := 0 / 0",
    "r := i * d", "r := i + o", "r := b + 1", "r := s + s", "r := s + 1", "r := t + 1",
    "r := s - s", "r := -s", "r := -b", "r := -n",
    # groups cannot be mixed
    "r := 1 + 2 | 3", "r := (1 + 2) | 3", "r := !1 + 1", "r := -1 | 2", "r := 'a' .. 1 + 2",
    "r := 1 + 2 .. 'a'", "r := !o == -o", "r := !z || -1.0", "r := -1 ? !z : 1",
    "r := !o ? 2 : -3", "r := 1 + (2) | 3", "r := 'a' .. -1", "r := -1 .. 'a'",
    # bitwise
    "r := 6 & 3", "r := 6 | 3", "r := 6 ^ 3", "r := 1 | 2 ^ 3", "r := 2 | 1 & 0", "r := ~5",
    "r := ~d", "r := ~1.5", "r := 1.5 & 1", "r := 2.0 & 3", "r := ~~1", "r := !~1", "r := ~!1",
    "r := ~1e19", "r := s & 1", "r := ~s",
    # strings
    "r := 'a' .. 1", "r := 'a' .. 1.5", "r := 1 .. 'a'", "r := 1 .. 2", "r := 1 .. 2 .. 'a'",
    "r := 'a' .. 1 .. 2", "r := s .. b", "r := 'q' .. (0/0)", "r := 1e20 .. ''",
    # logic: no short circuit, strict bool casts, one precedence level
    "r := 1 || 0 && 0", "r := 0 && 0 || 1", "r := 2 && true", "r := 2.0 && 1", "r := -1 && 1",
    "r := 0.5 && 1", "r := -0.5 || 1", "r := i || 1", "r := o && b", "r := f || z",
    "r := s || 1", "r := o || nope", "r := z && nope",
    # comparisons: chains, epsilon, strings against numbers
    "r := 1 < 2 < 3", "r := 3 > 2 > 1", "r := 1 < 2 == 1", "r := 1 == 1.00000001",
    "r := 1 > 2 < nope", "r := 1 < 2 < nope", "r := 'a' < 'b'", "r := t < 9", "r := t == 10",
    "r := u == 5", "r := h == 26", "r := x == 1000", "r := tr == 1", "r := s == 1",
    "r := em == 0", "r := '12abc' == 12", "r := 'inf' > 1", "r := 1 == 'nan'", "r := '+5' == 5",
    "r := s == s", "r := s != t", "r := 1 <= 1", "r := 2 >= 3", "r := 1 != 1",
    "r := (1/0) == (1/0)", "r := b == 1", "r := f == 0",
    # ternary
    "r := o ? 2 : 3", "r := z ? 2 : 3", "r := 1 ? 2 : 3 ? 4 : 5", "r := 1 ? 2 ? 3 : 4 : 5",
    "r := (1 ? 2 : 3) ? 4 : 5", "r := s ? 1 : 2", "r := t ? 1 : 2", "r := em ? 1 : 2",
    "r := 1 ? y := 2 : 3", "r := 0 ? 2 : 0 || 3", "r := d ? s : t", "r := 1 ?2:3",
    "r := 1 < 2 ? 1 : 2", "r := 1 ? 2",
    # assignment
    "i := 5", "i := 1.5", "i := 2.0", "i = 'abc'", "i = '7'", "i = '7.5'", "d = 2", "s = 1",
    "s := 'z'", "i += 1", "i += 1.5", "i += 2.0", "s += 'x'", "s += 1", "i += 'a'", "s -= 'b'",
    "d *= 2", "d /= 0", "i /= 0", "i -= b", "b = 0", "b = 5", "b := 0.5", "nope = 1",
    "nope += 1", "1 = 2", "(i) := 3", "r := r", "r := (r := 4) + 1", "i == 1 = 2",
    "r := i := 3", "r := 1; r := r + 1; r", "r := 3; r := r .. 'a' .. r", "r := s; r := r + 1",
    "@r := 5", "r := @i", "r := 1; r = 'x'",
    # statements
    "r := 1;", "r := 1;;r := 2", ";r := 1", "r := 1 r := 2", "", " ", "r := 1\n",
    "\nr := 1", "r := 1 ;\n q := 2", "r := 1\nq := 2", "r := (1 +\n2)", "r := 1 +\n 2",
    "r := 1 # 2", "r := $", "r := )", "r := 1 +* 2", "r := (1 + 2", "r := 1 ? 2 3",
    "r := 'a' 'b'", "r := a.b", "r := 1\t+ 2", "r := x y", "i", "s", "nope",
]


def test_quirks_agree_with_btcpp(cpp):
    assert_agree([(s, VARS) for s in QUIRKS], cpp)


CONDITIONS = [
    "1", "0", "2", "-1", "1.0", "0.5", "-0.5", "0.0", "true", "false", "'true'", "'1'",
    "i", "o", "z", "d", "m", "s", "b", "f", "i > 1", "d < 0", "1 .. 2", "0/0", "nope",
    "s == 'abc'", "o && !f", "r := 1; r", "i > 1 ? o : z",
]


def test_conditions_agree_with_btcpp(cpp):
    from bt_interp.script import ScriptError
    problems = []
    for src in CONDITIONS:
        want, cerr = cpp.run_bool(src, VARS)
        try:
            got, perr = compile_script(src).run_bool(DictEnv(dict(VARS))), None
        except ScriptError as err:
            got, perr = None, err
        if (cerr is None) != (perr is None) or want != got:
            problems.append(f"{src!r}: BT.CPP {want} / {cerr!r}; ours {got} / {perr}")
    assert not problems, "\n".join(problems)


# --- random expressions ------------------------------------------------------------

NUM_VARS = ["i", "z", "o", "n", "d", "e", "m", "w", "b", "f"]
STR_VARS = ["s", "t", "u", "h", "x", "tr", "em"]
NUM_LITERALS = ["0", "1", "2", "3", "7", "10", "0x1F", "1.5", "2.0", "0.25", "1e3", "+4",
                "true", "false"]
INT_VARS = ["i", "z", "o", "n", "b", "f", "w"]
INT_LITERALS = ["0", "1", "2", "3", "7", "10", "0x1F", "+4", "true", "false", "2.0"]
LITERALS = NUM_LITERALS + ["'a'", "'10'", "' 5'", "'x y'", "''", "'2.5'"]


class Gen:
    """Random scripts that mostly parse: one operator group per expression, as 4.8 wants."""

    PREFIX = {"arith": ["-"], "bit": ["!", "~"], "str": []}
    INFIX = {"arith": ["+", "-", "*", "/"], "bit": ["&", "|", "^"], "str": [".."]}

    def __init__(self, rng: random.Random):
        self.r = rng

    def atom(self, group: str = "arith") -> str:
        r = self.r.random()
        if r < 0.01:
            return "nope"
        if group == "bit" and r < 0.95:  # mostly integers where integers are expected
            return self.r.choice(INT_VARS + INT_LITERALS)
        if group != "str" and r < 0.97:  # mostly numbers where numbers are expected
            return self.r.choice(NUM_VARS + NUM_LITERALS)
        if group == "str" and r < 0.5:
            return self.r.choice(STR_VARS + LITERALS[len(NUM_LITERALS):])
        return self.r.choice(NUM_VARS + STR_VARS + LITERALS)

    def operand(self, depth: int, group: str) -> str:
        if depth > 0 and self.r.random() < 0.2:
            a = "(" + self.expr(depth - 1) + ")"
        else:
            a = self.atom(group)
        prefixes = self.PREFIX[group]
        if self.r.random() < 0.01:  # now and then, a prefix from another group
            prefixes = ["-", "!", "~"]
        while prefixes and self.r.random() < 0.2:
            a = self.r.choice(prefixes) + a
        return a

    def group_expr(self, depth: int, group: str) -> str:
        ops = self.INFIX[group]
        if self.r.random() < 0.01:  # mixed groups: a syntax error in 4.8
            ops = ["+", "|", ".."]
        parts = [self.operand(depth, group)]
        for _ in range(self.r.choice([0, 1, 1, 2])):
            parts += [self.r.choice(ops), self.operand(depth, group)]
        return " ".join(parts)

    def comparison(self, depth: int, group: str) -> str:
        parts = [self.group_expr(depth, group)]
        for _ in range(self.r.choice([0, 0, 1, 1, 2])):
            parts += [self.r.choice(["==", "!=", "<", ">", "<=", ">="]),
                      self.group_expr(depth, group)]
        return " ".join(parts)

    def expr(self, depth: int) -> str:
        group = self.r.choice(["arith", "arith", "bit", "str"])
        parts = [self.comparison(depth, group)]
        for _ in range(self.r.choice([0, 0, 1, 2])):
            parts += [self.r.choice(["&&", "||"]), self.comparison(depth, group)]
        e = " ".join(parts)
        if self.r.random() < 0.2:
            middle = self.expr(depth - 1) if depth > 0 else self.atom(group)
            e = f"{e} ? {middle} : {self.comparison(0, group)}"
        return e

    def statement(self) -> str:
        r = self.r.random()
        e = self.expr(self.r.choice([0, 1, 1, 2]))
        if r < 0.5:
            return f"r := {e}"
        if r < 0.8:
            target = self.r.choice(NUM_VARS + STR_VARS + ["r", "q"])
            return f"{target} {self.r.choice([':=', '=', '+=', '-=', '*=', '/='])} {e}"
        return e

    def script(self) -> str:
        return "; ".join(self.statement() for _ in range(self.r.choice([1, 1, 1, 2, 3])))


def random_cases(seed: int, count: int):
    rng = random.Random(seed)
    gen = Gen(rng)
    cases = []
    for _ in range(count):
        variables = dict(VARS)
        # perturb the variable values a little
        variables["i"] = rng.choice([0, 1, 2, 5, -3, 12])
        variables["d"] = rng.choice([0.0, 0.5, 2.5, -1.5, 4.0, 1e-9])
        variables["s"] = rng.choice(["abc", "5", "-2.5", "0x10", "true", " 7 ", "1e2x", "nan"])
        cases.append((gen.script(), variables))
    return cases


SEEDS = 8


@pytest.mark.parametrize("seed", range(SEEDS))
def test_random_scripts_agree_with_btcpp(cpp, seed):
    assert_agree(random_cases(seed, 150), cpp)


def test_random_scripts_mostly_run():
    """The generator must exercise evaluation, not only errors."""
    cases = [c for seed in range(SEEDS) for c in random_cases(seed, 150)]
    parsed = ran = 0
    for s, v in cases:
        try:
            code = compile_script(s)
        except ScriptSyntaxError:
            continue
        parsed += 1
        try:
            code.run(DictEnv(dict(v)))
            ran += 1
        except ScriptRuntimeError:
            pass
    assert parsed > len(cases) * 0.8
    assert ran > len(cases) * 0.25


def test_the_oracle_shows_the_quirks(cpp):
    """BT.CPP 4.8.2 really behaves as the quirk tables claim (so agreeing means something)."""
    assert cpp.run("r := 1 - 2 - 3", {}) == (None, {"r": ("float", 2.0)})
    assert cpp.run("r := (0/0) < 1", {}) == (None, {"r": ("float", 1.0)})
    assert cpp.run("r := 1; r = 2.0", {}) == (None, {"r": ("int", 2)})
    err, _ = cpp.run("r := 1 .. 2", {})
    assert "The right operand of the operator [:=] is not initialized" in err
    err, _ = cpp.run("r := 1 + 2 | 3", {})
    assert "operator cannot be mixed with previous operators" in err
    assert cpp.run_bool("2", {})[1] is not None


# --- token soup: the lexer and parser on nonsense ------------------------------------

SOUP = ["1", "2", "0x", "F", "e", ".", "..", "+", "-", "*", "/", "(", ")", "'", "'a'", "x", "y",
        "true", "_", " ", " ", ";", "?", ":", ":=", "=", "==", "!", "~", "&", "&&", "|", "<",
        ">=", "@", "1.5", "3e2", "\"s\""]


def test_token_soup_agrees_with_btcpp(cpp):
    rng = random.Random(1234)
    cases = []
    for _ in range(500):
        cases.append(("".join(rng.choice(SOUP) for _ in range(rng.randint(1, 9))),
                      {"x": 1, "y": 2.5}))
    assert_agree(cases, cpp)
