"""C's `strtod` as BT.CPP's `std::stod` uses it: the number at the start of a string.

A module of its own, below the script language and the ports: converting a float port (every
AUV mission has some) must not import the whole script language."""

from __future__ import annotations

import math
import re

#: the smallest normal double (C's DBL_MIN): a non-zero result below it is out of range for stod
DBL_MIN = 2.2250738585072014e-308

STRTOD = re.compile(
    r"[ \t\n\v\f\r]*([+-]?)(?:"
    r"(inf(?:inity)?)|"
    r"(nan(?:\([0-9a-z_]*\))?)|"
    r"(0x(?:[0-9a-f]+\.?[0-9a-f]*|\.[0-9a-f]+)(?:p[+-]?[0-9]+)?)|"
    r"((?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:e[+-]?[0-9]+)?))",
    re.IGNORECASE)


class StodError(ValueError):
    """Nothing converts (`out_of_range` False), or the number is out of a double's range."""

    def __init__(self, out_of_range: bool):
        super().__init__("the number is out of range" if out_of_range else "no number")
        self.out_of_range = out_of_range


def stod(s: str) -> float:
    """std::stod: C strtod on the longest valid prefix; StodError when nothing converts or the
    value is out of range."""
    m = STRTOD.match(s)
    if m is None:
        raise StodError(False)
    sign, inf, nan, hexa, dec = m.groups()
    if inf:
        v = math.inf
    elif nan:
        v = math.nan
    elif hexa:
        body = hexa[2:]
        if "p" not in body.lower():
            body += "p0"
        v = float.fromhex("0x" + body)
        mant = hexa
    else:
        v = float(dec)
        mant = dec.lower().split("e")[0]
    if not (inf or nan):
        tiny = v != 0.0 and abs(v) < DBL_MIN
        zero_from_nonzero = v == 0.0 and any(c not in "0.x" for c in mant.lower())
        if math.isinf(v) or tiny or zero_from_nonzero:
            raise StodError(True)
    return -v if sign == "-" else v


__all__ = ["stod", "StodError", "STRTOD", "DBL_MIN"]
