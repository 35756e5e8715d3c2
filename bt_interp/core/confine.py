"""Which files a file may make bt_interp read, and reading them safely.

`btrun validate` runs on pull requests from people the project does not trust, in CI jobs
that hold secrets and publish their logs.  So a file can only make bt_interp read files
inside an *include root*: by default the folder of the file named on the command line (for
`validate DIR`, that folder), widened by `--include-root DIR`.  The rule is the same for
every kind of reference (tree `<include>`s, `includes:` of YAML trees, scenario bathymetry
grids, campaign plan `base:` scenarios, `--models` palettes), and it is applied here once:

* `resolve(target, roots, loc, what)` follows symlinks and refuses (a LoadError located on
  the referring line, naming the path and the roots) anything that ends up outside every
  root; the target is never opened;
* `read_regular(path, ...)` opens without blocking, checks on the open descriptor that it is
  a regular file (no devices, FIFOs, directories, /proc files that say size 0), and reads
  at most the given number of bytes.

What a file contains is shown in messages (the offending line under an error) only when the
reader recognised it as a file of the expected kind (`model.allow_excerpts`): a secret
file referenced by a tree is never quoted, even inside the roots.
"""

from __future__ import annotations

import os
import stat
from typing import Callable, Iterable, Sequence

from .errors import Diagnostic, LoadError
from .model import SourceLoc

def roots_for(path: "str | os.PathLike[str] | None", include_roots: Iterable["str | os.PathLike[str]"] = ()
              ) -> tuple[str, ...]:
    """The include roots of a file named by the user: its folder, then `include_roots`
    (each resolved, symlinks followed, duplicates dropped)."""
    out: list[str] = []
    if path is not None:
        out.append(os.path.realpath(os.path.dirname(os.path.abspath(os.fspath(path)))))
    for r in include_roots:
        real = os.path.realpath(os.fspath(r))
        if real not in out:
            out.append(real)
    return tuple(out)


def inside(real: str, roots: Sequence[str]) -> bool:
    """Is the resolved path `real` one of `roots` or below one of them?"""
    for r in roots:
        if real == r or real.startswith(r if r.endswith(os.sep) else r + os.sep):
            return True
    return False


def describe_roots(roots: Sequence[str]) -> str:
    if len(roots) == 1:
        return f"the include root {roots[0]}"
    return "the include roots " + ", ".join(roots)


def resolve(target: str, roots: Sequence[str], loc: SourceLoc | None, what: str,
            shown: str | None = None) -> str:
    """`target` with symlinks followed, when it is inside one of `roots`; else a LoadError
    (code `outside-root`) located at `loc`.  Nothing is opened."""
    real = os.path.realpath(target)
    if not inside(real, roots):
        name = shown if shown is not None else target
        via = "" if os.path.normpath(os.path.abspath(target)) == real else f" (it resolves to {real})"
        raise LoadError([Diagnostic(
            f"{what} {name} is outside {describe_roots(roots)}{via}", loc or SourceLoc(target),
            hint="only files inside the include roots are read; widen them with --include-root DIR "
                 "if this file is trusted", code="outside-root")])
    return real


def read_regular(path: str, loc: SourceLoc | None, what: str, max_bytes: int,
                 too_large: "Callable[[int], LoadError] | None" = None) -> bytes:
    """The bytes of a regular file, at most `max_bytes` of them (more is a LoadError: `too_large(size)`
    when given).  Opened without blocking and without following a terminal device; anything
    but a regular file is refused from the open descriptor, before reading."""
    where = loc or SourceLoc(path)
    try:  # refuse what is plainly not a small regular file before opening it
        _check_stat(os.stat(path), path, where, what, max_bytes, too_large)
    except FileNotFoundError:
        raise LoadError([Diagnostic(f"{what} not found: {path}", where, code="not-found")]) from None
    except OSError as exc:
        raise LoadError([Diagnostic(f"cannot read {what} {path}: {exc.strerror}", where, code="io")]) from None
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
                     | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise LoadError([Diagnostic(f"{what} not found: {path}", where, code="not-found")]) from None
    except IsADirectoryError:
        raise LoadError([Diagnostic(f"{path} is a directory, not a {what}", where, code="io")]) from None
    except OSError as exc:
        raise LoadError([Diagnostic(f"cannot read {what} {path}: {exc.strerror}", where, code="io")]) from None
    try:
        _check_stat(os.fstat(fd), path, where, what, max_bytes, too_large)  # the file opened is the one checked
        chunks: list[bytes] = []
        total = 0
        while True:
            chunk = os.read(fd, min(1 << 20, max_bytes + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > max_bytes:
                raise too_large(total) if too_large else _too_large(path, where, what, total, max_bytes)
        return b"".join(chunks)
    except OSError as exc:
        raise LoadError([Diagnostic(f"cannot read {what} {path}: {exc.strerror}", where, code="io")]) from None
    finally:
        os.close(fd)


def _check_stat(st: os.stat_result, path: str, where: SourceLoc, what: str, max_bytes: int,
                too_large: "Callable[[int], LoadError] | None") -> None:
    if stat.S_ISDIR(st.st_mode):
        raise LoadError([Diagnostic(f"{path} is a directory, not a {what}", where, code="io")])
    if not stat.S_ISREG(st.st_mode):
        raise LoadError([Diagnostic(f"{path} is not a regular file", where,
                                    hint=f"a {what} must be a regular file (not a device, FIFO or socket)",
                                    code="io")])
    if st.st_size > max_bytes:
        raise too_large(st.st_size) if too_large else _too_large(path, where, what, st.st_size, max_bytes)


def _too_large(path: str, loc: SourceLoc, what: str, size: int, limit: int) -> LoadError:
    return LoadError([Diagnostic(f"{what} {path} is too large ({size / 1e6:.1f} MB; the limit is "
                                 f"{limit / (1 << 20):g} MiB)", loc, code="size-limit")])


def read_confined(target: str, roots: Sequence[str], loc: SourceLoc | None, what: str, max_bytes: int,
                  shown: str | None = None) -> bytes:
    """`resolve` then `read_regular`: the one way a referenced file is read."""
    real = resolve(target, roots, loc, what, shown)
    return read_regular(real, loc, what, max_bytes)


#: the largest scenario or campaign plan read (the shipped ones are about 2 KB)
MAX_CONFIG_BYTES = 1 << 20


def read_text(path: "str | os.PathLike[str]", what: str, max_bytes: int = MAX_CONFIG_BYTES) -> str:
    """A UTF-8 file's text, or a LoadError naming the file (unreadable, not a regular file,
    larger than `max_bytes`, or not UTF-8).  The file's content is never quoted here."""
    data = read_regular(str(path), SourceLoc(str(path)), what, max_bytes)
    if b"\x00" in data:
        line = data[:data.index(b"\x00")].count(b"\n") + 1
        raise LoadError([Diagnostic(f"{what} contains a NUL byte: this is a binary file, not a {what}",
                                    SourceLoc(str(path), line, 1), hint="save the file as UTF-8 text",
                                    code="binary")])
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise LoadError([Diagnostic(f"{what} is not UTF-8 text (byte 0x{data[exc.start]:02x})",
                                    SourceLoc(str(path), line, col), hint="save the file as UTF-8",
                                    code="encoding")]) from None


__all__ = ["MAX_CONFIG_BYTES", "read_text", "roots_for", "inside", "resolve", "read_regular", "read_confined", "describe_roots"]
