"""The blackboard: per-tree storage, one child blackboard per SubTree instance.

Lookup follows BT.CPP v4 (`Blackboard::getEntry`): `@key` is the root
blackboard's entry; otherwise the local entry, else the SubTree remapping
(`port="{parent_key}"`), else, with `_autoremap`, the parent's entry of the same
name (keys starting with `_` are private and never auto-remapped).  Writes of a
key that does not exist yet go where a lookup would look: to the remapped or
auto-remapped parent entry, else locally.

Values are plain Python objects.  A value written from a file is a string;
typed ports convert it when they read it (as BT.CPP's `getInput<T>` does).
"""

from __future__ import annotations

import functools
from typing import Any, Callable, Iterator, Mapping

_MISSING = object()


class Blackboard:
    __slots__ = ("_data", "_seq", "parent", "root", "_remap", "autoremap", "name", "enums", "version", "shape",
                 "_resolved", "_rooted")

    def __init__(self, parent: "Blackboard | None" = None, *, remap: Mapping[str, str] | None = None,
                 autoremap: bool = False, name: str = "", enums: Mapping[str, int] | None = None):
        self._data: dict[str, Any] = {}
        self._seq: dict[str, int] = {}  # entry -> how many times it was written (BT.CPP sequence_id)
        self.parent = parent
        self.root: Blackboard = parent.root if parent is not None else self
        self._remap: dict[str, str] = dict(remap or {})
        self.autoremap = autoremap
        self.name = name
        self.enums: Mapping[str, int] = enums if enums is not None else (parent.enums if parent is not None else {})
        #: one counter for the whole tree's blackboards, bumped on every write: a script that
        #: only reads can reuse its value while it has not moved (`bt_interp.engine.conditions`)
        self.version: list[int] = parent.version if parent is not None else [0]
        #: one counter for the whole tree's blackboards, bumped when an entry is created or removed
        #: anywhere (or a remapping added): only then can a key resolve to another entry than before
        self.shape: list[int] = parent.shape if parent is not None else [0]
        #: key -> (shape when resolved, the owner's entries, the owner's key, the owner): a key that
        #: is not local resolves once (`_owner`), then every read is one lookup while the shape holds
        self._resolved: dict[str, tuple[int, dict[str, Any], str, Blackboard]] = {}
        #: `@key` -> (the root's entries, key): a root entry never moves, whatever the shape
        self._rooted: dict[str, tuple[dict[str, Any], str]] = {}

    # -- resolution -------------------------------------------------------
    def _owner(self, key: str) -> tuple["Blackboard", str]:
        """The blackboard and key that `key` refers to from here (for reads and writes)."""
        bb = self
        while True:
            if key[:1] == "@":
                bb, key = bb.root, key[1:]
                continue
            if key in bb._data or bb.parent is None:
                return bb, key
            remapped = bb._remap.get(key)
            if remapped is not None:
                bb, key = bb.parent, remapped
                continue
            if bb.autoremap and key[:1] != "_":
                bb = bb.parent  # type: ignore[assignment]  # not None: returned above when it is
                continue
            return bb, key

    def _target(self, key: str) -> tuple["Blackboard", str]:
        """`_owner` of a key that is not local, cached while the tree's shape holds."""
        hit = self._resolved.get(key)
        shape = self.shape[0]
        if hit is not None and hit[0] == shape:
            return hit[3], hit[2]
        bb, k = self._owner(key)
        self._resolved[key] = (shape, bb._data, k, bb)
        return bb, k

    def add_remapping(self, internal: str, external: str) -> None:
        self._remap[internal] = external
        self.shape[0] += 1

    # -- mapping API (what plugins use) ------------------------------------
    def get(self, key: str, default: Any = None) -> Any:
        data = self._data
        if key in data:
            return data[key]
        rooted = self._rooted.get(key)
        if rooted is not None:
            return rooted[0].get(rooted[1], default)
        hit = self._resolved.get(key)
        if hit is not None and hit[0] == self.shape[0]:
            return hit[1].get(hit[2], default)
        if key[:1] == "@":
            rooted = self._rooted[key] = (self.root._data, key.lstrip("@"))
            return rooted[0].get(rooted[1], default)
        bb, k = self._target(key)
        return bb._data.get(k, default)

    def reader(self, key: str, default: Any = None) -> Callable[[], Any]:
        """`get(key, default)` as a function of no arguments, for a plugin or a loop that reads the
        same key on every tick: the entry is resolved once, and again only when the tree's
        blackboards change shape (`shape`: an entry created or removed, a remapping added), so a
        read is one lookup.  A root entry (`@key`, or any key read from the root blackboard) never
        moves: its reader is the root's own lookup, with no Python frame in between.

        The reader follows every write, removal and change of shape, as `get` does; it does not
        read through a plain dict (call `get` on one)."""
        if key[:1] == "@" or self.parent is None:
            return functools.partial(self.root._data.get, key.lstrip("@"), default)
        shape, owner = self.shape, self._owner
        resolved = -1
        data: dict[str, Any] = {}
        k = key

        def read() -> Any:
            nonlocal resolved, data, k
            if resolved != shape[0]:
                o, k = owner(key)
                data, resolved = o._data, shape[0]
            return data.get(k, default)
        return read

    def __getitem__(self, key: str) -> Any:
        value = self.get(key, _MISSING)
        if value is _MISSING:
            raise KeyError(key)
        return value

    def __setitem__(self, key: str, value: Any) -> None:
        if key in self._data:
            bb, k = self, key
        else:
            bb, k = self._target(key)
            if k not in bb._data:
                self.shape[0] += 1
        bb._data[k] = value
        seq = bb._seq
        seq[k] = seq.get(k, 0) + 1
        self.version[0] += 1

    def sequence_id(self, key: str) -> int | None:
        """How many times the entry was written (None: no such entry); for the *Updated nodes."""
        bb, k = self._owner(key)
        if k not in bb._data:
            return None
        return bb._seq.get(k, 0)

    def __delitem__(self, key: str) -> None:
        bb, k = self._owner(key)
        del bb._data[k]
        self.shape[0] += 1
        self.version[0] += 1

    def unset(self, key: str) -> None:
        """BT.CPP's `Blackboard::unset`: removes this blackboard's own entry only (no `@`, no remapping)."""
        if self._data.pop(key, _MISSING) is not _MISSING:
            self.shape[0] += 1
            self.version[0] += 1

    def __contains__(self, key: str) -> bool:
        return self.get(key, _MISSING) is not _MISSING

    def set_local(self, key: str, value: Any) -> None:
        """Write this blackboard's own entry, never a remapped one (SubTree literal ports)."""
        if key not in self._data:
            self.shape[0] += 1
        self._data[key] = value
        self._seq[key] = self._seq.get(key, 0) + 1
        self.version[0] += 1

    def keys(self) -> list[str]:
        return list(self._data)

    def items(self) -> Iterator[tuple[str, Any]]:
        return iter(self._data.items())

    def snapshot(self) -> dict[str, Any]:
        return dict(self._data)

    # -- the script language's environment protocol -----------------------
    def get_value(self, key: str) -> Any:
        value = self.get(key, _MISSING)
        if value is _MISSING:
            raise KeyError(key)
        return value

    def set_value(self, key: str, value: Any) -> None:
        self[key] = value

    def has_value(self, key: str) -> bool:
        return key in self

    def __repr__(self) -> str:
        return f"Blackboard({self.name or 'root'}: {self._data!r})"


__all__ = ["Blackboard"]
