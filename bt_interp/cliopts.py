"""Option types of `btrun` that click does not have: a float range that refuses NaN and infinities.

click's `FloatRange` compares with `<`/`>`, which NaN always passes (`--rate nan` got through and
ended the run with exit 70); `float("inf")` passes an open upper bound, and `1e999` is inf.
"""

from __future__ import annotations

import math
from typing import Any

import click

__all__ = ["FiniteFloat"]


class FiniteFloat(click.FloatRange):
    """`click.FloatRange` that accepts finite numbers only (`nan`, `inf`, `1e999` are usage errors)."""

    name = "float"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        rv = click.FLOAT.convert(value, param, ctx)
        if not math.isfinite(rv):
            self.fail(f"{value!r} is not a finite number.", param, ctx)
        return super().convert(rv, param, ctx)
