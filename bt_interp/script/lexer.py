"""Tokens of the BT.CPP 4.8 script language.

The lexer never raises: a malformed literal or a stray character becomes an
``ERROR`` token that carries its own message, so the parser reports the
*first* problem in reading order, as BT.CPP's lexy grammar does (a bad number
late in a script must not hide a syntax error before it).

Lexical rules follow BT.CPP 4.8.2 (``scripting/any_types.hpp``), quirks included:

* ``true``/``false`` are matched as a *prefix*, with no word boundary: in 4.8
  ``true_flag`` lexes as ``true`` followed by ``_flag`` (a syntax error there).
* integers are decimal or ``0x``; reals need digits on both sides of the point
  (``1.`` and ``.5`` are errors) or an exponent (``1e3``); a number directly
  followed by ``.``, a letter or ``_`` is "invalid suffix on integer literal"
  (so ``1..2`` is an error: write ``1 .. 2``).
* strings are single- or double-quoted, ASCII only, without escapes; they may
  span lines.
* identifiers start with a letter, ``_`` or ``@`` (``@key`` is the root
  blackboard) and continue with letters, digits and ``_`` (Unicode XID).
"""

from __future__ import annotations

from dataclasses import dataclass

INT64_MAX = (1 << 63) - 1

# token kinds
INT = "int"
REAL = "real"
STRING = "string"
BOOL = "bool"
NAME = "name"
OP = "op"
ERROR = "error"
EOF = "eof"

_OPS2 = (":=", "==", "!=", "<=", ">=", "+=", "-=", "*=", "/=", "&&", "||", "..")
_OPS1 = frozenset("+-*/&|^~!<>=?:();")

_WHITESPACE = frozenset(" \t\n\r\f\v")
_SUFFIX = frozenset("._abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ")
_DIGITS = frozenset("0123456789")
#: the digits of BT.CPP's grammar: ASCII only (fullwidth or Arabic-Indic digits are no digits)
ASCII_DIGITS = ("0", "1", "2", "3", "4", "5", "6", "7", "8", "9")
_HEX = frozenset("0123456789abcdefABCDEF")


@dataclass(frozen=True, slots=True)
class Token:
    kind: str
    text: str
    pos: int  # 0-based offset of the token's first character
    value: object = None  # the literal's value; for ERROR the message
    err_pos: int = -1  # for ERROR: where the problem is (defaults to pos)

    @property
    def end(self) -> int:
        return self.pos + len(self.text)


def _is_ident_start(c: str) -> bool:
    if c < "\x80":
        return c.isalpha() or c == "_" or c == "@"
    return c.isidentifier()


def _is_ident_continue(c: str) -> bool:
    if c < "\x80":
        return c.isalnum() or c == "_"
    return ("a" + c).isidentifier()


def _scan_digits(src: str, i: int, digits: frozenset[str]) -> int:
    n = len(src)
    while i < n and src[i] in digits:
        i += 1
    return i


def _scan_real(src: str, start: int) -> int:
    """End of a real literal starting at `start` (digits already known), or -1."""
    n = len(src)
    i = _scan_digits(src, start, _DIGITS)
    if i < n and src[i] == ".":
        j = _scan_digits(src, i + 1, _DIGITS)
        if j == i + 1:
            return -1  # "1." : fraction needs digits
        i = j
        if i < n and src[i] in "eE":
            k = i + 1
            if k < n and src[k] in "+-":
                k += 1
            j = _scan_digits(src, k, _DIGITS)
            if j == k:
                return -1  # "1.5e" : the exponent branch was taken and failed
            i = j
    elif i < n and src[i] in "eE":
        k = i + 1
        if k < n and src[k] in "+-":
            k += 1
        j = _scan_digits(src, k, _DIGITS)
        if j == k:
            return -1
        i = j
    else:
        return -1
    if i < n and src[i] in _SUFFIX:
        return -1  # "invalid suffix on double literal"; BT.CPP then retries as an integer
    return i


def _number(src: str, start: int, sign_start: int) -> Token:
    """A number at `start` (a digit). `sign_start` < start when a '+' sign precedes it."""
    n = len(src)
    text_start = sign_start
    end = _scan_real(src, start)
    if end >= 0:
        text = src[text_start:end]
        try:
            value = float(text)
        except ValueError:  # pragma: no cover - the scanner only accepts valid reals
            value = float("nan")
        if value in (float("inf"), float("-inf")):
            return Token(ERROR, text, text_start, "real literal out of range", start)
        return Token(REAL, text, text_start, value)
    if src.startswith(("0x", "0X"), start):
        i = _scan_digits(src, start + 2, _HEX)
        if i == start + 2:
            return Token(ERROR, src[text_start:i], text_start, "expected hexadecimal digit", i)
        value = int(src[start + 2:i], 16)
        digits_at = start + 2
    else:
        i = _scan_digits(src, start, _DIGITS)
        digits = src[start:i].lstrip("0")
        # more than 19 digits always overflows int64; never hand Python's int() more (it refuses
        # over 4,300 digits with a ValueError)
        value = int(digits or "0") if len(digits) <= 19 else INT64_MAX + 1
        digits_at = start
    if value > INT64_MAX:
        return Token(ERROR, src[text_start:i], text_start, "integer overflow", digits_at)
    if i < n and src[i] in _SUFFIX:
        j = i
        while j < n and (src[j] in _SUFFIX or src[j] in _DIGITS):
            j += 1
        return Token(ERROR, src[text_start:j], text_start, "invalid suffix on integer literal", i)
    return Token(INT, src[text_start:i], text_start, value)


def tokenize(src: str) -> list[Token]:
    """Split a script into tokens; always ends with an EOF token."""
    toks: list[Token] = []
    append = toks.append
    n = len(src)
    i = 0
    while i < n:
        c = src[i]
        if c in _WHITESPACE:
            i += 1
            continue
        if c == "\\" and i + 1 < n and src[i + 1] in "\r\n":  # escaped newline
            i += 2
            continue
        if c in _DIGITS:
            tok = _number(src, i, i)
            append(tok)
            i = tok.end
            continue
        if c == "+" and i + 1 < n and src[i + 1] in _DIGITS:
            # may be the sign of a literal ("+5") or a binary plus ("1 +5"): the
            # parser decides from context; keep both readings available.
            append(Token(OP, "+", i))
            i += 1
            continue
        if c == "'" or c == '"':
            j = i + 1
            bad = -1
            while j < n and src[j] != c:
                if bad < 0 and src[j] >= "\x80":
                    bad = j
                j += 1
            if j >= n:
                append(Token(ERROR, src[i:], i, "missing closing quote (unterminated string)", i + 1))
                i = n
                continue
            if bad >= 0:
                append(Token(ERROR, src[i:j + 1], i, "non-ASCII character in string literal", bad))
            else:
                append(Token(STRING, src[i:j + 1], i, src[i + 1:j]))
            i = j + 1
            continue
        if _is_ident_start(c):
            # BT.CPP 4.8 tries the boolean literals before names, as a prefix match
            if src.startswith("true", i):
                append(Token(BOOL, "true", i, True))
                i += 4
                continue
            if src.startswith("false", i):
                append(Token(BOOL, "false", i, False))
                i += 5
                continue
            j = i + 1
            while j < n and _is_ident_continue(src[j]):
                j += 1
            append(Token(NAME, src[i:j], i, src[i:j]))
            i = j
            continue
        two = src[i:i + 2]
        if two in _OPS2:
            append(Token(OP, two, i))
            i += 2
            continue
        if c in _OPS1:
            append(Token(OP, c, i))
            i += 1
            continue
        append(Token(ERROR, c, i, f"unexpected character {c!r}", i))
        i += 1
    append(Token(EOF, "", n))
    return toks


def signed_number(src: str, plus: Token) -> Token:
    """Re-read '+<digits>' as one signed literal (BT.CPP's integer/real rules accept a sign)."""
    return _number(src, plus.pos + 1, plus.pos)
