"""The folder of bt_interp's on-disk caches, and the digest they are keyed with.

`code_cache_dir()`: the compiled code of large generated tick functions (`nodes.composite`) and,
in its `valid/`, the digests of data a schema found valid (`formats.schema.KnownValid`).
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


__all__ = ["code_cache_dir", "digest"]
