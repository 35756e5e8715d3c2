"""docs/guarantees.md's table of network peers states each bound with the constant that holds it
(`**1048576** bytes (`groot.publisher.MAX_REQUEST_BYTES`)`): every bold number there must be the
constant's value, and every constant must exist, so the page cannot drift from the code."""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import pytest

DOC = Path(__file__).resolve().parent.parent / "docs" / "guarantees.md"
SECTION = "## Network peers: bounds and behaviour"
TOKEN = re.compile(r"\*\*([0-9][0-9.e]*)\*\*|\((`[\w.]+`(?:, `[\w.]+`)*)\)")


def section() -> str:
    text = DOC.read_text(encoding="utf-8")
    start = text.index(SECTION)
    end = text.find("\n## ", start + 1)
    return text[start:end if end >= 0 else None]


def resolve(dotted: str):
    """`groot.publisher.MAX_REQUEST_BYTES` -> bt_interp.groot.publisher.MAX_REQUEST_BYTES (classes too)."""
    parts = dotted.split(".")
    for cut in range(len(parts) - 1, 0, -1):
        try:
            obj = importlib.import_module("bt_interp." + ".".join(parts[:cut]))
        except ImportError:
            continue
        for name in parts[cut:]:
            obj = getattr(obj, name)
        return obj
    raise AssertionError(f"{dotted}: no such module in bt_interp")


def bounds() -> list[tuple[str, str]]:
    """(number as written, constant) pairs, in the order of the page; a bold number must be
    followed by its constant(s) before the next number is named."""
    pairs: list[tuple[str, str]] = []
    pending: list[str] = []
    for m in TOKEN.finditer(section()):
        if m.group(1):
            pending.append(m.group(1))
            continue
        names = re.findall(r"`([\w.]+)`", m.group(2))
        if not pending:
            continue                      # a constant named without a number (a message, a table)
        if len(pending) == len(names):
            pairs += list(zip(pending, names))
        elif len(pending) == 1:           # one number held by several constants
            pairs += [(pending[0], n) for n in names]
        else:
            raise AssertionError(f"numbers {pending} and constants {names} do not pair up")
        pending = []
    assert not pending, f"bold numbers without their constant: {pending}"
    return pairs


def test_the_table_names_a_constant_for_every_bound():
    pairs = bounds()
    assert len(pairs) >= 25, pairs
    peers = section()
    for peer in ("Groot2 client", "`btrun serve-sim`", "`btrun --backend mavlink`", "`btrun send`"):
        assert peer in peers


@pytest.mark.parametrize("written,constant", bounds())
def test_each_bound_is_the_codes_constant(written, constant):
    pytest.importorskip("pymavlink") if "mavlink" in constant else None
    value = resolve(constant)
    assert isinstance(value, (int, float)) and not isinstance(value, bool), (constant, value)
    assert float(written) == float(value), f"docs/guarantees.md says {written} for {constant}, the code {value}"
