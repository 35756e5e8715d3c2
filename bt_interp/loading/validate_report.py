"""What one `btrun validate` run found, reported once per problem, with what it did not look at.

- A file named on the command line is always judged (`bt_interp.formats.discover`): one whose suffix is
  not a tree file type is an error here (`not_a_tree_file`), never "skipped".
- A problem in a file that several checked files reach (an included `finalisation.xml` of two
  missions) is one problem (`dedupe`): it is reported once, at its place, under the file it is in
  when that file is checked (else under the first checked file that reaches it), and says which
  other checked files reach it (`Problem.reached_from`).  The counts count problems, not copies.
- The summary (`summary_line`) names what was not looked at: files skipped as not trees (with
  `--skip-non-trees` or in folders) and every folder not walked, and why.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

from ..core.errors import Diagnostic, printable
from ..formats import TREE_EXTENSIONS
from ..core.model import SourceLoc

#: at most this many skipped folders are named in a summary line (`--verbose` lists them all)
MAX_FOLDERS_NAMED = 8


def not_a_tree_file(path: str) -> Diagnostic:
    """The error for a file named on the command line whose suffix no tree file has."""
    suffix = Path(path).suffix.lower() or "no extension"
    return Diagnostic(f"not a tree file: {suffix} is none of the tree file types ({', '.join(TREE_EXTENSIONS)})",
                      SourceLoc(path, 1, 1),
                      "name tree files only, or pass --skip-non-trees to skip the files that are not trees",
                      code="not-a-tree")


def is_tree_suffix(path: str) -> bool:
    return Path(path).suffix.lower() in TREE_EXTENSIONS


@dataclass
class Problem:
    """One problem, once: the diagnostic, the checked file it is reported under, and every
    checked file whose check found it (itself included when it was checked)."""

    diagnostic: Diagnostic
    owner: str
    reached_from: list[str] = field(default_factory=list)

    def others(self) -> list[str]:
        """The checked files other than the one the problem is in that reach it."""
        here = _real(self.diagnostic.loc.file) if self.diagnostic.loc and self.diagnostic.loc.file else None
        return [f for f in self.reached_from if _real(f) != here]

    def shown(self) -> Diagnostic:
        """The diagnostic as printed: with the including files that reach it, when it is in
        another file than theirs."""
        others = self.others()
        d = self.diagnostic
        if not others or (d.loc is None or not d.loc.file):
            return d
        if len(others) == 1 and _real(others[0]) == _real(self.owner) and len(self.reached_from) == 1:
            return d   # one file reaching its own include's problem: its location says it all
        via = ", ".join(others)
        return Diagnostic(f"{d.message} (reached from {via})", d.loc, d.hint, severity=d.severity, code=d.code)

    def as_dict(self) -> dict[str, Any]:
        out = self.diagnostic.as_dict()
        out["reached_from"] = list(self.reached_from)
        return out


def _real(path: str) -> str:
    return os.path.realpath(path)


def _key(d: Diagnostic) -> tuple[Any, ...]:
    loc = d.loc
    where = (_real(loc.file) if loc.file else None, loc.line, loc.col) if loc is not None else None
    return (where, d.severity, d.code, d.message, d.hint)


def dedupe(results: Mapping[str, Sequence[Diagnostic]]) -> dict[str, list[Problem]]:
    """Each distinct problem of `results` (checked file -> its diagnostics) once, under its owner:
    the checked file it is located in, else the first checked file that found it."""
    checked = {_real(f): f for f in results}
    problems: dict[tuple[Any, ...], Problem] = {}
    for f, diags in results.items():
        for d in diags:
            k = _key(d)
            p = problems.get(k)
            if p is None:
                where = d.loc.file if d.loc is not None and d.loc.file else None
                owner = checked.get(_real(where), f) if where else f
                p = problems[k] = Problem(d, owner)
            if f not in p.reached_from:
                p.reached_from.append(f)
    out: dict[str, list[Problem]] = {f: [] for f in results}
    for p in problems.values():
        out[p.owner].append(p)
    return out


def skipped_folders(skipped: Sequence[tuple[str, str]]) -> list[tuple[str, str]]:
    return [(f, why) for f, why in skipped if f.endswith("/")]


def skipped_files(skipped: Sequence[tuple[str, str]]) -> list[tuple[str, str]]:
    return [(f, why) for f, why in skipped if not f.endswith("/")]


def summary_line(n_files: int, clean: int, n_err: int, n_warn: int, skipped: Sequence[tuple[str, str]],
                 verbose: bool) -> str:
    """`N file(s) checked: C clean, E error(s), W warning(s); S skipped; not walked: venv/ (virtual
    environment), ...`: every folder not walked is named (the first MAX_FOLDERS_NAMED; -v: all)."""
    text = f"{n_files} file(s) checked: {clean} clean, {n_err} error(s), {n_warn} warning(s)"
    n_skip = len(skipped_files(skipped))
    if n_skip:
        text += f"; {n_skip} skipped{'' if verbose else ' (--verbose lists them)'}"
    folders = skipped_folders(skipped)
    if folders:
        shown = folders if verbose else folders[:MAX_FOLDERS_NAMED]
        text += "; not walked: " + ", ".join(f"{f} ({why})" for f, why in shown)
        if len(shown) < len(folders):
            text += f" and {len(folders) - len(shown)} more (--verbose lists them)"
    return printable(text)


def nothing_checked(skipped: Sequence[tuple[str, str]]) -> str:
    """The error of a run that looked at no tree file."""
    files = skipped_files(skipped)
    why = f" ({len(files)} file(s) skipped as not trees)" if files else ""
    return (f"error: nothing was checked: no tree files ({', '.join(TREE_EXTENSIONS)}) found in the given "
            f"paths{why}\n  hint: name tree files or folders holding them; --allow-empty accepts a run "
            "that checks nothing")


__all__ = ["Problem", "dedupe", "not_a_tree_file", "is_tree_suffix", "summary_line", "nothing_checked",
           "skipped_folders", "skipped_files", "MAX_FOLDERS_NAMED"]
