"""The folder of bt_interp's on-disk caches, the digest they are keyed with, and the one way their
files are read and written.

`code_cache_dir()`: the compiled code and sources of large generated tick functions
(`nodes.composite`) and, in its `valid/`, the digests of data a schema found valid
(`formats.schema.KnownValid`). A cache file is read only if it is this user's own, writable by
nobody else and not a link (`read_own`): what it holds is trusted, code among it. It is written
whole, then renamed into place (`write_whole`), so a reader never sees half a file.
"""

from __future__ import annotations


def code_cache_dir() -> str | None:
    """The folder of the on-disk code cache: `$BT_INTERP_CODE_CACHE` if set (empty or "off": no
    cache), else `$XDG_CACHE_HOME/bt_interp/compiled`, else `~/.cache/bt_interp/compiled`."""
    import os
    env = os.environ.get("BT_INTERP_CODE_CACHE")
    if env is not None:
        return None if env in ("", "off", "0") else env
    base = os.environ.get("XDG_CACHE_HOME", "")
    if not os.path.isabs(base):  # (unset, or relative: invalid by the XDG spec, and ignored)
        base = os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "bt_interp", "compiled")


def digest(data: bytes) -> bytes:
    try:
        from _blake2 import blake2b  # (hashlib would load OpenSSL: several ms of start-up)
    except ImportError:  # pragma: no cover - CPython always has it
        from hashlib import blake2b
    return blake2b(data, digest_size=32).digest()


def read_own(path: str, limit: int) -> bytes | None:
    """The file's bytes if it is this user's, not writable by group or others, not a link and at
    most `limit` bytes; None otherwise (missing, foreign, too large, unreadable)."""
    import os
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    except OSError:
        return None
    try:
        st = os.fstat(fd)
        if hasattr(os, "getuid") and (st.st_uid != os.getuid() or st.st_mode & 0o022):
            return None     # another user's file in a shared folder would run as ours
        if st.st_size > limit:
            return None
        data = os.read(fd, limit + 1)
    except OSError:
        return None
    finally:
        os.close(fd)
    return data if len(data) <= limit else None


def write_whole(path: str, data: bytes) -> bool:
    """Write `data` to `path` through a temporary file of this user's (0o600) renamed into place,
    its folder made (0o700) if need be; False (nothing left behind) when that cannot be done."""
    import os
    tmp = f"{path}.{os.getpid()}.tmp"
    try:
        os.makedirs(os.path.dirname(path), mode=0o700, exist_ok=True)
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0), 0o600)
        try:
            out = memoryview(data)
            while out:
                out = out[os.write(fd, out):]
        finally:
            os.close(fd)
        os.replace(tmp, path)
        return True
    except OSError:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        return False


__all__ = ["code_cache_dir", "digest", "read_own", "write_whole"]
