"""The one way btrun writes a file: never through a link, whole or not at all.

Every file btrun writes (`-o`, `--trace`, `--log`, `--plot`, `nodes -o`, `convert -o`, `draw -o`,
`export -o`, a campaign's folder and everything in it, `btrun examples`) goes through here:

* `write_bytes` / `write_text` / `atomic`: the content goes to a temporary file in the same
  folder (created with ``O_EXCL``, the user's umask applies), is flushed and fsync'ed, and then
  ``os.replace``'d over the target.  A reader sees the old file or the new one, never half of
  it; a symbolic link (dangling or not) or a hard link at the target is *replaced* by the new
  file: what it pointed at is never opened or changed.
* `open_stream`: a file written as it goes (a trace, a `.btlog`, `runs.csv` appended row by
  row) is opened with ``O_NOFOLLOW``; a symbolic link at the target is removed first and a
  fresh file made with ``O_EXCL``, as is a regular file with other hard links.  A special file
  the user names (``/dev/null``, a terminal, a FIFO) is written as it is.
* `make_dir`: a folder btrun makes (a campaign's ``-o``, ``failures/``, ``worst/``).  A folder
  that is a symbolic link is refused (`UnsafeOutput`, exit 2): name the folder it points to.

A target that cannot be written (no such folder, no permission, a folder in the way) is an
`UnsafeOutput` naming the file and why, exit 2.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
from pathlib import Path
from typing import IO, Any, Iterator, Union

from .errors import BTError

PathLike = Union[str, "os.PathLike[str]"]

__all__ = ["UnsafeOutput", "write_bytes", "write_text", "atomic", "open_stream", "make_dir", "check_dir",
           "temp_beside", "replace"]


class UnsafeOutput(BTError):
    """A file or folder btrun cannot write safely (exit 2)."""

    exit_code = 2


def _problem(path: PathLike, why: str, hint: str | None = None) -> UnsafeOutput:
    return UnsafeOutput(f"cannot write '{os.fspath(path)}': {why}", None, hint, "output")


def _os_problem(path: PathLike, exc: OSError) -> UnsafeOutput:
    why = exc.strerror or str(exc)
    if exc.errno == errno.EISDIR:
        why = "it is a folder"
    return _problem(path, why)


def _mode() -> int:
    """0o666 less the umask: what `open(path, "w")` would give a new file."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def temp_beside(path: PathLike) -> str:
    """A new, empty temporary file in the target's folder (``O_EXCL``: never an existing file or a
    link); the caller writes it and `replace`s it over the target, or removes it."""
    import secrets
    p = os.fspath(path)
    folder, name = os.path.split(p)
    if os.path.isdir(p) and not os.path.islink(p):
        raise _problem(p, "it is a folder")
    for _ in range(16):
        tmp = os.path.join(folder, f".{name}.{secrets.token_hex(4)}.tmp")
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | getattr(os, "O_CLOEXEC", 0),
                         _mode())
        except FileExistsError:
            continue
        except OSError as exc:
            raise _os_problem(p, exc) from None
        os.close(fd)
        return tmp
    raise _problem(p, "no temporary file could be made beside it")  # pragma: no cover


def replace(tmp: str, path: PathLike) -> None:
    """Move the finished temporary `tmp` over `path` (a link there is replaced, not followed)."""
    p = os.fspath(path)
    try:
        if os.path.isdir(p) and not os.path.islink(p):
            raise _problem(p, "it is a folder")
        os.replace(tmp, p)
    except OSError as exc:
        _unlink(tmp)
        raise _os_problem(p, exc) from None
    except BaseException:
        _unlink(tmp)
        raise


def _unlink(p: str) -> None:
    with contextlib.suppress(OSError):
        os.unlink(p)


@contextlib.contextmanager
def atomic(path: PathLike, mode: str = "w", **kw: Any) -> Iterator[IO[Any]]:
    """``with atomic(path) as fh: fh.write(...)``: the file appears, whole, when the block ends
    without an exception; if it raises, the target is left as it was."""
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic: mode {mode!r} (use 'w' or 'wb')")
    tmp = temp_beside(path)
    try:
        with open(tmp, mode, **kw) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
    except BaseException:
        _unlink(tmp)
        raise
    replace(tmp, path)


def write_bytes(path: PathLike, data: bytes) -> None:
    with atomic(path, "wb") as fh:
        fh.write(data)


def write_text(path: PathLike, text: str, *, encoding: str = "utf-8", newline: str | None = None) -> None:
    with atomic(path, "w", encoding=encoding, newline=newline) as fh:
        fh.write(text)


def _open_fd(p: str, append: bool) -> int:
    flags = os.O_WRONLY | os.O_CREAT | os.O_NOFOLLOW | getattr(os, "O_CLOEXEC", 0)
    flags |= os.O_APPEND if append else 0
    for _ in range(8):
        try:
            st = os.lstat(p)
        except FileNotFoundError:
            st = None
        if st is not None and stat.S_ISLNK(st.st_mode):
            os.unlink(p)                # the link goes, not what it points at
            continue
        if st is not None and stat.S_ISDIR(st.st_mode):
            raise _problem(p, "it is a folder")
        if st is not None and stat.S_ISREG(st.st_mode) and st.st_nlink > 1:
            # another name for the same file (a hard link): writing would change that one too
            if not append:
                os.unlink(p)
                continue
            tmp = temp_beside(p)        # keep the rows, in a file of its own
            with open(p, "rb") as src, open(tmp, "wb") as dst:
                dst.write(src.read())
            replace(tmp, p)
            continue
        special = st is not None and not stat.S_ISREG(st.st_mode)
        try:
            fd = os.open(p, flags | (0 if append or special else os.O_TRUNC)
                         | (os.O_EXCL if st is None else 0), _mode())
        except FileExistsError:
            continue                    # made meanwhile: look again
        except OSError as exc:
            if exc.errno == errno.ELOOP:
                continue                # a link made meanwhile
            raise
        return fd
    raise _problem(p, "it keeps changing while btrun opens it")


def open_stream(path: PathLike, mode: str = "w", **kw: Any) -> IO[Any]:
    """Open `path` to write as it goes ('w', 'wb', 'a', 'ab'): never through a symbolic link
    (one there is removed first) nor into a file with other hard links."""
    if mode not in ("w", "wb", "a", "ab"):
        raise ValueError(f"open_stream: mode {mode!r}")
    p = os.fspath(path)
    try:
        fd = _open_fd(p, mode.startswith("a"))
    except UnsafeOutput:
        raise
    except OSError as exc:
        raise _os_problem(p, exc) from None
    return os.fdopen(fd, mode, **kw)


def check_dir(path: PathLike) -> None:
    """Refuse a folder that is a symbolic link (writing into it would write wherever it points)."""
    p = os.fspath(path)
    if os.path.islink(p):
        raise _problem(p, f"it is a symbolic link (to '{os.readlink(p)}'); btrun does not write through links",
                       hint="name the folder it points to, or another folder")


def make_dir(path: PathLike) -> Path:
    """Make the folder `path` (and its parents) if it is not there; refuse one that is a link or a file."""
    p = Path(path)
    check_dir(p)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise _problem(p, "a file of that name is in the way") from None
    except OSError as exc:
        raise _os_problem(p, exc) from None
    check_dir(p)
    return p
