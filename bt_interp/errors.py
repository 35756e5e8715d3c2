"""The error family.

Library code raises; only the CLI prints and picks exit codes.  Every error
that a user can cause carries where it happened (`SourceLoc`), a hint, and
the exit code the CLI should use, so one place (`bt_interp.cli`) turns any of
them into a compiler-style message::

    trees/dive.xml:14:9: error: unknown node 'GoToDeph'
        <GoToDeph depth="5"/>
         ^
      hint: did you mean 'GoToDepth'? (`btrun nodes` lists them)

Two families, as in BehaviorTree.CPP: `LogicError`-like problems of the tree or
code (load/build time, exit code 2) and run-time problems (a plugin raised,
exit code 3 in strict mode).
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass
from typing import Any, Iterable, Sequence

from .model import SourceLoc

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_LOAD = 2
EXIT_PLUGIN = 3


def did_you_mean(word: str, choices: Iterable[str], n: int = 3) -> str | None:
    """A 'did you mean ...?' hint, or None when nothing is close."""
    choices = list(dict.fromkeys(choices))  # a name known twice (registry and palette) is one suggestion
    close = difflib.get_close_matches(word, choices, n=n, cutoff=0.6)
    if not close:
        lowered = {c.lower(): c for c in choices}
        if word.lower() in lowered:
            close = [lowered[word.lower()]]
    if not close:
        return None
    return "did you mean " + " or ".join(repr(c) for c in close) + "?"


@dataclass
class Diagnostic:
    """One problem found in a file: severity, message, location, hint."""

    message: str
    loc: SourceLoc | None = None
    hint: str | None = None
    severity: str = "error"  # "error" | "warning"
    code: str = "error"  # a short machine-readable category, e.g. "unknown-node"

    def format(self, source_lines: Sequence[str] | None = None) -> str:
        """Compiler-style text: `path:line:col: error: msg`, the line, a caret, a hint."""
        where = self.loc.format() + ": " if self.loc else ""
        out = [f"{where}{self.severity}: {self.message}"]
        line_text = None
        if self.loc is not None and self.loc.line:
            if source_lines is None:
                source_lines = self.loc.source_lines()
            if source_lines and 0 < self.loc.line <= len(source_lines):
                line_text = source_lines[self.loc.line - 1].rstrip("\r\n")
        if line_text is not None and self.loc is not None:
            shown = line_text.expandtabs(4)
            if len(shown) > 200:
                start = max(0, (self.loc.col or 1) - 80)
                shown = shown[start:start + 160]
                caret_col = (self.loc.col or 1) - start
            else:
                caret_col = self.loc.col or 1
            out.append("    " + shown)
            out.append("    " + " " * max(0, caret_col - 1) + "^")
        if self.hint:
            out.append(f"  hint: {self.hint}")
        return "\n".join(out)

    def as_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"severity": self.severity, "code": self.code, "message": self.message, "hint": self.hint}
        if self.loc is not None:
            d.update(file=self.loc.file, line=self.loc.line, col=self.loc.col)
        return d


class BTError(Exception):
    """Base of every error bt_interp raises on purpose."""

    exit_code = EXIT_LOAD

    def __init__(self, message: str, loc: SourceLoc | None = None, hint: str | None = None,
                 code: str = "error"):
        super().__init__(message)
        self.message = message
        self.loc = loc
        self.hint = hint
        self.code = code

    @property
    def diagnostics(self) -> list[Diagnostic]:
        return [Diagnostic(self.message, self.loc, self.hint, code=self.code)]

    def format(self) -> str:
        return "\n".join(d.format() for d in self.diagnostics)

    def __str__(self) -> str:  # keeps `str(err)` useful in logs and pytest output
        where = self.loc.format() + ": " if self.loc else ""
        hint = f" (hint: {self.hint})" if self.hint else ""
        return f"{where}{self.message}{hint}"


class LoadError(BTError):
    """A file could not be read, parsed, validated or built. Carries every problem found."""

    exit_code = EXIT_LOAD

    def __init__(self, diagnostics: list[Diagnostic] | str, loc: SourceLoc | None = None,
                 hint: str | None = None, code: str = "error"):
        if isinstance(diagnostics, str):
            diagnostics = [Diagnostic(diagnostics, loc, hint, code=code)]
        self._diags = list(diagnostics)
        first = self._diags[0] if self._diags else Diagnostic("unknown load error")
        super().__init__(first.message, first.loc, first.hint, first.code)

    @property
    def diagnostics(self) -> list[Diagnostic]:
        return self._diags

    def __str__(self) -> str:
        parts = []
        for d in self._diags:
            where = d.loc.format() + ": " if d.loc else ""
            hint = f" (hint: {d.hint})" if d.hint else ""
            parts.append(f"{where}{d.message}{hint}")
        return "\n".join(parts)


class BuildError(LoadError):
    """The model is well-formed but cannot become a runnable tree (unknown node, bad port value...)."""


class RegistrationError(BTError):
    """A plugin callable cannot be registered (bad name, bad signature). A programming error."""

    exit_code = EXIT_LOAD


class NodeExecutionError(BTError):
    """A plugin raised while a node was ticked or halted; wraps the original exception once."""

    exit_code = EXIT_PLUGIN

    def __init__(self, node_path: str, original: BaseException, loc: SourceLoc | None = None, *,
                 strict: bool = False):
        then = None if strict else "the node returned FAILURE; run with --strict to stop on plugin errors"
        if isinstance(original, BTError):
            # already a located message of ours (a bad result, a script, a port read): say it once,
            # at its own location, with its own hint
            msg = original.message
            if f"'{node_path}'" not in msg:
                msg = f"node '{node_path}': {msg}"
            loc = original.loc or loc
            hint = "; ".join(h for h in (original.hint, then) if h) or None
        else:
            from .interrupts import safe_str
            msg = f"node '{node_path}' raised {type(original).__name__}: {safe_str(original)}"
            hint = then
        #: what raised, for the user: "script error" when the node's script (a built-in) failed
        self.label = "script error" if isinstance(original, ScriptError) else "plugin error"
        super().__init__(msg, loc, hint=hint, code=self.label.replace(" ", "-"))
        self.node_path = node_path
        self.original = original


class ScriptError(BTError):
    """A script failed to parse (build time) or to evaluate (run time)."""

    exit_code = EXIT_LOAD


__all__ = [
    "EXIT_OK", "EXIT_FAILURE", "EXIT_LOAD", "EXIT_PLUGIN",
    "Diagnostic", "BTError", "LoadError", "BuildError", "RegistrationError",
    "NodeExecutionError", "ScriptError", "did_you_mean",
]
