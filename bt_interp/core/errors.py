"""The error family.

Library code raises; only the CLI prints and picks exit codes.  Every error
that a user can cause carries where it happened (`SourceLoc`), a hint, and
the exit code the CLI should use, so one place (`bt_interp.cli`) turns any of
them into a compiler-style message::

    trees/dive.xml:14:9: error: unknown node 'GoToDeph'
        <GoToDeph depth="5"/>
         ^
      hint: did you mean 'GoToDepth'? (`btrun nodes` lists them)

Two families, by *when* a problem is found:

* build time (`LoadError`, `BuildError`, `RegistrationError`, a script that does not
  parse): the tree cannot be loaded; `btrun` exits 2 and nothing flies;
* tick time (`TickError`: `LogicError`, `PortReadError`, `BadResult`; a script that fails
  while it runs; anything a plugin raises, wrapped once in `NodeExecutionError`): the node
  where it happened returns FAILURE (reported once, the safety branch takes over) or, in
  strict mode, the run stops with exit 3.  A tick-time problem is never a load error.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any, Iterable, Sequence

from .model import SourceLoc

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_LOAD = 2
EXIT_PLUGIN = 3
#: a run whose mission was aborted safely: the vehicle reached the surface and stayed (`bt_interp.run.verdict`)
EXIT_ABORTED = 4
#: a run whose tree finalised the mission while the measures say otherwise: harm, waypoints missed
EXIT_NOT_ACHIEVED = 5
#: incomplete: what was asked for was not wholly done. `btrun verify` stopped at `--max-states` (never
#: "holds"), or a run that would exit 0 could not write its --trace/--log to the end
#: (`trace.EXIT_WRITE_FAILED`); distinct from every outcome code, so a script can tell it from a safe abort
EXIT_INCOMPLETE = 6
#: a bug of bt_interp itself (BSD's EX_SOFTWARE); nothing a user's file or plugin does gives it
EXIT_INTERNAL = 70


# C0 and C1 controls, DEL, line/paragraph separators and the bidirectional overrides
# (which reorder what a terminal shows): text from a file never reaches a terminal raw
_CONTROLS = re.compile("[\x00-\x1f\x7f-\x9f\u2028\u2029\u202a-\u202e\u2066-\u2069]")
_NAMED = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}


def _escape_char(m: "re.Match[str]") -> str:
    c = m.group()
    if c in _NAMED:
        return _NAMED[c]
    return f"\\x{ord(c):02x}" if ord(c) < 0x100 else f"\\u{ord(c):04x}"


def printable(text: str) -> str:
    """`text` with every control character shown escaped (`\\x1b`, `\\n`, `\\u202e`): safe to
    print on one line of a terminal or a CI log."""
    return _CONTROLS.sub(_escape_char, text) if _CONTROLS.search(text) else text


def safe_line(text: str) -> str:
    """`printable(text)`, and a line that would start with `::` (a GitHub workflow command, even
    after leading blanks) has its first colon escaped, so a log line can never be a command."""
    text = printable(text)
    stripped = text.lstrip()
    if stripped.startswith("::"):
        i = len(text) - len(stripped)
        text = text[:i] + "\\x3a" + text[i + 1:]
    return text


def safe_lines(text: str) -> str:
    """`safe_line` applied to each line of `text` (its own line breaks kept)."""
    return "\n".join(safe_line(line) for line in text.split("\n"))


#: did-you-mean compares a word with at most this many choices (those closest in length), and
#: only words up to MAX_HINT_WORD characters: its cost per hint is bounded whatever the input
MAX_HINT_CHOICES = 200
MAX_HINT_WORD = 100


def did_you_mean(word: str, choices: Iterable[str], n: int = 3) -> str | None:
    """A 'did you mean ...?' hint, or None when nothing is close."""
    choices = list(dict.fromkeys(choices))  # a name known twice (registry and palette) is one suggestion
    if len(word) > MAX_HINT_WORD:
        return None
    # a ratio of 0.6 needs lengths within a factor of 4 of each other
    lo, hi = len(word) / 4, len(word) * 4 + 1
    near = [c for c in choices if lo <= len(c) <= hi and len(c) <= 4 * MAX_HINT_WORD]
    if len(near) > MAX_HINT_CHOICES:
        near.sort(key=lambda c: abs(len(c) - len(word)))
        near = near[:MAX_HINT_CHOICES]
    import difflib  # (here, not at the top: a run with nothing to hint at does not import it)
    close = difflib.get_close_matches(word, near, n=n, cutoff=0.6)
    if not close:
        lowered = {c.lower(): c for c in choices}
        if word.lower() in lowered:
            close = [lowered[word.lower()]]
    if not close:
        return None
    return "did you mean " + " or ".join(repr(c) for c in close) + "?"


class HintBudget:
    """`did_you_mean` for one pass over one document, for its first `limit` questions only: a
    file with 20,000 unknown nodes gets 20,000 errors, and hints on the first hundred of them
    (each hint compares the word with up to MAX_HINT_CHOICES names)."""

    def __init__(self, limit: int = 100):
        self.left = limit

    def __call__(self, word: str, choices: Iterable[str], n: int = 3) -> str | None:
        if self.left <= 0:
            return None
        self.left -= 1
        return did_you_mean(word, choices, n)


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
        out = [safe_line(f"{where}{self.severity}: {self.message}")]
        line_text = None
        if self.loc is not None and self.loc.line:
            if source_lines is None:
                source_lines = self.loc.source_lines()
            if source_lines and 0 < self.loc.line <= len(source_lines):
                line_text = source_lines[self.loc.line - 1].rstrip("\r\n")
        if line_text is not None and self.loc is not None:
            col = self.loc.col or 1
            if len(line_text) > 200:  # a window around the column (cut before expanding: linear time)
                start = max(0, col - 80)
                line_text = line_text[start:start + 160]
                col -= start
            shown = line_text.expandtabs(4)
            caret_col = len(line_text[:col - 1].expandtabs(4)) + 1
            prefix = shown[:max(0, caret_col - 1)]
            caret_col = len(printable(prefix)) + 1  # escapes widen what precedes the caret
            out.append(safe_line("    " + shown))
            out.append("    " + " " * max(0, caret_col - 1) + "^")
        if self.hint:
            out.append(safe_lines(f"  hint: {self.hint}"))  # a hint may hold its own lines (a script and a caret)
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
        # the headline (message, loc) is the first error: a warning shown beside them (v3) is not the failure
        first = next((d for d in self._diags if d.severity == "error"), None) or (
            self._diags[0] if self._diags else Diagnostic("unknown load error"))
        super().__init__(first.message, first.loc, first.hint, first.code)

    @property
    def diagnostics(self) -> list[Diagnostic]:
        return self._diags

    def __str__(self) -> str:
        parts = []
        for d in self._diags:
            where = d.loc.format() + ": " if d.loc else ""
            hint = f" (hint: {d.hint})" if d.hint else ""
            parts.append(f"{where}{'warning: ' if d.severity == 'warning' else ''}{d.message}{hint}")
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
            if msg.startswith(f"[{node_path}]: "):  # BT.CPP's own "[path]: ..." form (LogicError)
                msg = msg[len(node_path) + 4:]
            if f"'{node_path}'" not in msg:
                msg = f"node '{node_path}': {msg}"
            loc = original.loc or loc
            hint = "; ".join(h for h in (original.hint, then) if h) or None
        else:
            from .interrupts import safe_str
            msg = f"node '{node_path}' raised {type(original).__name__}: {safe_str(original)}"
            from .pyfile import plugin_frame
            frame = plugin_frame(original)
            if frame is not None:  # where in the plugin: its file, line, function and source line
                file, line, func, text = frame
                msg += f", at {shown_path(file)}:{line} in {func}()" + (f": {text}" if text else "")
            hint = then
        #: what raised, for the user: "script error" when the node's script (a built-in) failed,
        #: "port error" / "logic error" for the tree's own tick-time problems, else "plugin error"
        self.label = ("script error" if isinstance(original, ScriptError) else
                      "port error" if isinstance(original, PortReadError) else
                      "logic error" if isinstance(original, LogicError) else "plugin error")
        super().__init__(msg, loc, hint=hint, code=self.label.replace(" ", "-"))
        self.node_path = node_path
        self.original = original


def shown_path(file: str) -> str:
    """A file as the user knows it: relative to the current folder when inside it."""
    import os
    try:
        rel = os.path.relpath(file)
    except ValueError:
        return file
    return rel if not rel.startswith("..") else file


class ScriptError(BTError):
    """A script failed to parse (build time) or to evaluate (run time)."""

    exit_code = EXIT_LOAD


class TickError(BTError):
    """A problem found while the tree was ticking, not while it was loaded: the node returns
    FAILURE (the tree's error policy, `Node._fail`) or, in strict mode, the run stops (exit 3)."""

    exit_code = EXIT_PLUGIN


class LogicError(TickError):
    """The tree is used in a way BT.CPP forbids, found while ticking (a child returned IDLE, a
    Parallel with fewer children than its thresholds...)."""


class PortReadError(TickError):
    """An input port could not be read at tick time (missing entry, unconvertible value)."""


class BadResult(TickError):
    """A plugin returned something that is not a result (only bool and Status are)."""

    result_contract = True


#: what a node may raise while it is ticked that is a problem of the tree or its data, not a
#: bug of bt_interp: each one is a failure of that node (or exit 3 in strict mode).  A ScriptError
#: raised while ticking is one (the script parsed at build time; it failed while it ran)
TICK_TIME_ERRORS: tuple[type[BTError], ...] = (TickError, ScriptError)


__all__ = [
    "EXIT_OK", "EXIT_FAILURE", "EXIT_LOAD", "EXIT_PLUGIN", "EXIT_INTERNAL",
    "Diagnostic", "BTError", "LoadError", "BuildError", "RegistrationError",
    "NodeExecutionError", "ScriptError", "TickError", "LogicError", "PortReadError", "BadResult",
    "TICK_TIME_ERRORS", "did_you_mean", "shown_path", "printable", "safe_line", "safe_lines", "HintBudget",
]
