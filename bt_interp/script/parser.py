"""Parse BT.CPP 4.8 scripts into a small AST (a hand-written precedence climber).

The grammar is the one BT.CPP 4.8.2 builds with lexy (``scripting/operators.hpp``),
including the behaviour its operator tables produce in practice, which was
checked against BT.CPP itself (``tests/test_script_diff.py``):

=========  ==========================================  ==========================
level      operators                                   associativity
=========  ==========================================  ==========================
1 lowest   ``:=  =  +=  -=  *=  /=``                   single (``a := b := c`` is an error)
2          ``c ? x : y`` (``x`` any expression)        single (``a ? b : c ? d : e`` is an error)
3          ``||  &&`` (one level!)                     left: ``a || b && c`` is ``(a || b) && c``
4          ``==  !=  <  >  <=  >=``                    chained: ``a < b < c`` is ``a < b && b < c``
5          one *group* per expression (see below)
=========  ==========================================  ==========================

The groups, which an expression cannot mix without parentheses ("operator
cannot be mixed with previous operators"; ``1 + 2 | 3`` and ``!a == -b`` are
syntax errors, the scope being the whole expression outside parentheses and
the middle of a ternary):

* arithmetic: ``+ -`` over ``* /`` over prefix ``-``.  **Right**-associative in
  BT.CPP 4.8.2: ``1 - 2 - 3`` is ``1 - (2 - 3)`` = 2 (fixed in 4.10);
* bitwise: ``| ^`` over ``&`` over prefix ``~ !`` (left-associative);
* string: ``..`` (left-associative).

Literals are Python values: int (int64), float (double), str, and ``true`` /
``false`` as bool (BT.CPP 4.8 stores them as int64 1/0; Python's bool *is* an int).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from . import lexer
from .lexer import BOOL, EOF, ERROR, INT, NAME, OP, REAL, STRING, Token


#: the longest script accepted (BT.CPP scripts are one-liners; the corpus' longest is ~300 characters)
MAX_SCRIPT_CHARS = 16_384
#: the deepest nesting of parentheses, operators and prefixes (the parser and the evaluator recurse)
MAX_SCRIPT_DEPTH = 100


class ParseError(Exception):
    """A syntax error at `pos` (0-based offset into the script)."""

    def __init__(self, reason: str, pos: int, hint: str | None = None):
        super().__init__(reason)
        self.reason = reason
        self.pos = pos
        self.hint = hint


# --- AST --------------------------------------------------------------------

@dataclass(slots=True)
class Literal:
    value: object
    pos: int


@dataclass(slots=True)
class Name:
    name: str
    pos: int


@dataclass(slots=True)
class Unary:
    op: str  # '-', '!', '~'
    operand: object
    pos: int


@dataclass(slots=True)
class Binary:
    op: str  # '+', '-', '*', '/', '..', '&', '|', '^', '&&', '||'
    lhs: object
    rhs: object
    pos: int


@dataclass(slots=True)
class Compare:
    ops: list[str]
    operands: list[object]
    pos: int


@dataclass(slots=True)
class Ternary:
    cond: object
    then: object
    other: object
    pos: int


@dataclass(slots=True)
class Assign:
    op: str  # ':=', '=', '+=', '-=', '*=', '/='
    target: object
    value: object
    pos: int


# --- operator tables --------------------------------------------------------

ASSIGN_OPS = frozenset((":=", "=", "+=", "-=", "*=", "/="))
LOGIC_OPS = frozenset(("||", "&&"))
COMPARE_OPS = frozenset(("==", "!=", "<", ">", "<=", ">="))
# op -> (precedence inside its group, group, right associative)
GROUP_OPS: dict[str, tuple[int, str, bool]] = {
    "+": (1, "arithmetic", True), "-": (1, "arithmetic", True),
    "*": (2, "arithmetic", True), "/": (2, "arithmetic", True),
    "|": (1, "bitwise", False), "^": (1, "bitwise", False),
    "&": (2, "bitwise", False),
    "..": (1, "string", False),
}
PREFIX_OPS = {"-": "arithmetic", "!": "bitwise", "~": "bitwise"}

_MIX_HINT = ("BT.CPP 4.8 does not mix arithmetic (+ - * /), bitwise (| ^ & ~ !) and "
             "string (..) operators in one expression: add parentheses")


class _Context:
    """The operator group an expression has committed to (None: not yet)."""

    __slots__ = ("group",)

    def __init__(self) -> None:
        self.group: str | None = None

    def use(self, group: str, tok: Token) -> None:
        if self.group is None:
            self.group = group
        elif self.group != group:
            raise ParseError("operator cannot be mixed with previous operators", tok.pos,
                             _MIX_HINT)


class Parser:
    def __init__(self, source: str):
        if len(source) > MAX_SCRIPT_CHARS:
            raise ParseError(f"script is too long ({len(source):,} characters; the limit is "
                             f"{MAX_SCRIPT_CHARS:,})", 0, "move the logic into a plugin action")
        self.src = source
        self.toks = lexer.tokenize(source)
        self.i = 0
        self.depth = 0

    def _deeper(self) -> None:
        self.depth += 1
        if self.depth > MAX_SCRIPT_DEPTH:
            raise ParseError(f"script is nested too deeply (more than {MAX_SCRIPT_DEPTH} levels of "
                             "parentheses, operators or prefixes)", self.tok.pos,
                             "split it into several statements or scripts")

    # token helpers
    @property
    def tok(self) -> Token:
        return self.toks[self.i]

    def _is_op(self, text: str) -> bool:
        t = self.toks[self.i]
        return t.kind == OP and t.text == text

    def _fail_here(self, what: str) -> ParseError:
        t = self.tok
        if t.kind == ERROR and what == "expected operand":
            return ParseError(str(t.value), t.err_pos if t.err_pos >= 0 else t.pos)
        return ParseError(what, t.pos)

    # grammar
    def parse_program(self) -> list[object]:
        if self.tok.kind == EOF:
            raise ParseError("empty script", 0)
        exprs = [self.parse_expression()]
        while self._is_op(";"):
            semi = self.tok
            self.i += 1
            if self.tok.kind == EOF:
                raise ParseError("unexpected trailing separator", semi.pos,
                                 "BT.CPP 4.8 rejects a ';' after the last statement")
            exprs.append(self.parse_expression())
        if self.tok.kind != EOF:
            raise self._fail_here("expected ';'")
        return exprs

    def parse_expression(self) -> object:
        self._deeper()
        try:
            return self._expression()
        finally:
            self.depth -= 1

    def _expression(self) -> object:
        ctx = _Context()
        lhs = self._conditional(ctx)
        t = self.tok
        if t.kind == OP and t.text in ASSIGN_OPS:
            self.i += 1
            rhs = self._conditional(ctx)
            t2 = self.tok
            if t2.kind == OP and t2.text in ASSIGN_OPS:
                raise ParseError("operator cannot be chained", t2.pos,
                                 "BT.CPP 4.8 does not chain assignments: use ';' between them")
            return Assign(t.text, lhs, rhs, t.pos)
        return lhs

    def _conditional(self, ctx: _Context) -> object:
        cond = self._logical(ctx)
        if not self._is_op("?"):
            return cond
        q = self.tok
        self.i += 1
        then = self.parse_expression()  # nested: any expression, its own operator group
        if not self._is_op(":"):
            raise self._fail_here("expected ':'")
        self.i += 1
        other = self._logical(ctx)
        if self._is_op("?"):
            raise ParseError("operator cannot be chained", self.tok.pos,
                             "BT.CPP 4.8 does not chain '?:': put the inner one in parentheses")
        return Ternary(cond, then, other, q.pos)

    def _logical(self, ctx: _Context) -> object:
        lhs = self._comparison(ctx)
        while True:
            t = self.tok
            if t.kind == OP and t.text in LOGIC_OPS:
                self.i += 1
                lhs = Binary(t.text, lhs, self._comparison(ctx), t.pos)
            else:
                return lhs

    def _comparison(self, ctx: _Context) -> object:
        first = self._group(ctx, 1)
        t = self.tok
        if not (t.kind == OP and t.text in COMPARE_OPS):
            return first
        ops: list[str] = []
        operands: list[Any] = [first]
        while t.kind == OP and t.text in COMPARE_OPS:
            self.i += 1
            ops.append(t.text)
            operands.append(self._group(ctx, 1))
            t = self.tok
        return Compare(ops, operands, operands[0].pos)

    def _group(self, ctx: _Context, min_prec: int) -> object:
        self._deeper()
        try:
            return self._group_at(ctx, min_prec)
        finally:
            self.depth -= 1

    def _group_at(self, ctx: _Context, min_prec: int) -> object:
        lhs = self._prefix(ctx)
        while True:
            t = self.tok
            if t.kind != OP:
                return lhs
            info = GROUP_OPS.get(t.text)
            if info is None or info[0] < min_prec:
                return lhs
            prec, group, right = info
            ctx.use(group, t)
            self.i += 1
            rhs = self._group(ctx, prec if right else prec + 1)
            lhs = Binary(t.text, lhs, rhs, t.pos)

    def _prefix(self, ctx: _Context) -> object:
        t = self.tok
        if t.kind == OP and t.text in PREFIX_OPS:
            ctx.use(PREFIX_OPS[t.text], t)
            self.i += 1
            self._deeper()
            try:
                return Unary(t.text, self._prefix(ctx), t.pos)
            finally:
                self.depth -= 1
        if t.kind == OP and t.text == "-=":  # in operand position: prefix '-', then '='
            ctx.use("arithmetic", t)
            raise ParseError("expected operand", t.pos + 1)
        return self._atom()

    def _atom(self) -> object:
        t = self.tok
        kind = t.kind
        if kind == OP:
            if t.text == "(":
                self.i += 1
                inner = self.parse_expression()
                if not self._is_op(")"):
                    raise self._fail_here("expected ')'")
                self.i += 1
                return inner
            if t.text == "+=":  # in operand position: the sign of a number, then '='
                raise ParseError("expected digit", t.pos + 1,
                                 "a '+' in front of an operand must be the sign of a number")
            if t.text == "+":  # the sign of a literal: '+5', '+1.5' (no space allowed)
                if self.src[t.pos + 1:t.pos + 2] in lexer.ASCII_DIGITS:  # not str.isdigit: '１' is no digit here
                    signed = lexer.signed_number(self.src, t)
                    self.i += 1
                    while self.tok.kind != EOF and self.tok.pos < signed.end:
                        self.i += 1
                    if signed.kind == ERROR:
                        raise ParseError(str(signed.value), signed.err_pos)
                    return Literal(signed.value, t.pos)
                raise ParseError("expected digit", t.pos + 1,
                                 "a '+' in front of an operand must be the sign of a number")
            raise ParseError("expected operand", t.pos)
        if kind == NAME:
            self.i += 1
            return Name(t.text, t.pos)
        if kind in (INT, REAL, STRING, BOOL):
            self.i += 1
            return Literal(t.value, t.pos)
        raise self._fail_here("expected operand")


def parse(source: str) -> list[object]:
    """Parse a script into its statements; raises ParseError (also for a script longer than
    MAX_SCRIPT_CHARS or whose syntax tree is deeper than MAX_SCRIPT_DEPTH)."""
    statements = Parser(source).parse_program()
    for s in statements:
        _check_depth(s)
    return statements


_CHILD_ATTRS = ("operand", "lhs", "rhs", "cond", "then", "other", "target", "value")


def _check_depth(root: object) -> None:
    """Left-associative chains (`a || b || c ...`) nest without the parser recursing; the
    evaluator would, so the tree's depth is checked here, without recursion."""
    stack = [(root, 1)]
    while stack:
        node, d = stack.pop()
        if d > MAX_SCRIPT_DEPTH:
            raise ParseError(f"script is nested too deeply (more than {MAX_SCRIPT_DEPTH} levels of "
                             "parentheses, operators or prefixes)", getattr(node, "pos", 0),
                             "split it into several statements or scripts")
        for attr in _CHILD_ATTRS:
            child = getattr(node, attr, None)
            if hasattr(child, "pos"):
                stack.append((child, d + 1))
        for child in getattr(node, "operands", ()) or ():
            stack.append((child, d + 1))
