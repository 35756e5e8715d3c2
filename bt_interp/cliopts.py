"""Option types of `btrun` that click does not have: a float range that refuses NaN and infinities,
and a backend name (`BackendName`: the registered backends, or MODULE:FACTORY).

click's `FloatRange` compares with `<`/`>`, which NaN always passes (`--rate nan` got through and
ended the run with exit 70); `float("inf")` passes an open upper bound, and `1e999` is inf.
"""

from __future__ import annotations

import math
from typing import Any

import click

__all__ = ["FiniteFloat", "BackendName"]


class FiniteFloat(click.FloatRange):
    """`click.FloatRange` that accepts finite numbers only (`nan`, `inf`, `1e999` are usage errors)."""

    name = "float"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        rv = click.FLOAT.convert(value, param, ctx)
        if not math.isfinite(rv):
            self.fail(f"{value!r} is not a finite number.", param, ctx)
        return super().convert(rv, param, ctx)


class BackendName(click.ParamType):
    """``--backend``: a backend registered in the entry-point group ``bt_interp.backends``
    (`bt_interp.backends.backend_names`, read when the help or an error is shown, not at start-up),
    or MODULE:FACTORY when `factories`.  An unknown name is a usage error with a did-you-mean."""

    name = "backend"

    def __init__(self, factories: bool = True) -> None:
        self.factories = factories

    def _names(self) -> list[str]:
        from .backends import backend_names
        return backend_names() + (["MODULE:FACTORY"] if self.factories else [])

    def get_metavar(self, param: click.Parameter, ctx: click.Context | None = None) -> str:
        return "[" + "|".join(self._names()) + "]"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        text = str(value)
        if self.factories and ":" in text:
            return text
        from .backends import backend_names
        names = backend_names()
        if text in names:
            return text
        from .core.errors import did_you_mean
        hint = did_you_mean(text, names)
        shown = text if len(text) <= 80 else text[:77] + "..."
        own = "; or MODULE:FACTORY for a factory of your own" if self.factories else ""
        self.fail(f"unknown backend {shown!r} (registered: {', '.join(names)}{own})"
                  + (f". {hint[0].upper()}{hint[1:]}" if hint else ""), param, ctx)

    def shell_complete(self, ctx: click.Context, param: click.Parameter, incomplete: str) -> list[Any]:
        from click.shell_completion import CompletionItem
        from .backends import backend_names
        return [CompletionItem(n) for n in backend_names() if n.startswith(incomplete)]
