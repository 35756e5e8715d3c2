"""Status-change events and their sinks.

A `StatusChange` is emitted when a node returns a status different from the one
it returned last time, or is halted while RUNNING (new = IDLE).  Listeners are
plain callables (`tree.add_listener(fn)`); `JsonlTrace` writes one JSON object
per line and flushes on close, so a trace survives a crash or Ctrl-C.
"""

from __future__ import annotations

import json
from typing import IO, Any, NamedTuple

from .status import Status


class StatusChange(NamedTuple):
    tick: int
    time: float
    path: str
    node_id: str
    name: str
    old: Status
    new: Status
    uid: int = 0
    kind: str = ""

    def as_dict(self) -> dict[str, Any]:
        return {"type": "status", "tick": self.tick, "time": round(self.time, 6), "path": self.path,
                "node_id": self.node_id, "name": self.name, "uid": self.uid, "kind": self.kind,
                "old": self.old.value, "new": self.new.value}


class JsonlTrace:
    """Writes status changes (and any extra records) as JSON Lines."""

    def __init__(self, path_or_file: str | IO[str]):
        if isinstance(path_or_file, str):
            self._fh: IO[str] = open(path_or_file, "w", encoding="utf-8")
            self._own = True
        else:
            self._fh = path_or_file
            self._own = False
        self._write = self._fh.write
        self.count = 0

    def __call__(self, event: StatusChange) -> None:
        self._write(json.dumps(event.as_dict(), separators=(",", ":")) + "\n")
        self.count += 1

    def record(self, obj: dict[str, Any]) -> None:
        self._write(json.dumps(obj, separators=(",", ":"), default=_default) + "\n")

    def flush(self) -> None:
        self._fh.flush()

    def close(self) -> None:
        if self._fh.closed:
            return
        self._fh.flush()
        if self._own:
            self._fh.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _default(o):
    if isinstance(o, Status):
        return o.value
    if isinstance(o, (set, tuple)):
        return list(o)
    return str(o)


def read_jsonl(path: str) -> list[dict[str, Any]]:
    """Read a trace back (`btrun replay`). Raises ValueError with the line number on bad lines."""
    out = []
    with open(path, encoding="utf-8") as fh:
        for i, line in enumerate(fh, 1):
            line = line.strip()
            if not line:
                continue
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError as exc:
                raise ValueError(f"{path}:{i}:{exc.colno}: not a JSON line: {exc.msg}") from None
    return out


__all__ = ["StatusChange", "JsonlTrace", "read_jsonl"]
