"""What one `btrun validate` run found, reported once per problem, with what it did not look at.

- A file named on the command line is always judged (`bt_interp.discover`): one whose suffix is
  not a tree file type is an error here (`not_a_tree_file`), never "skipped".
- The summary (`summary_line`) names what was not looked at: files skipped as not trees (with
  `--skip-non-trees` or in folders) and every folder not walked, and why.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from .errors import Diagnostic, printable
from .formats import TREE_EXTENSIONS
from .model import SourceLoc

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


__all__ = ["not_a_tree_file", "is_tree_suffix", "summary_line", "nothing_checked",
           "skipped_folders", "skipped_files", "MAX_FOLDERS_NAMED"]
