"""Installed entry points of one group, read straight from the `*.dist-info` / `*.egg-info`
folders on `sys.path`.

`importlib.metadata` gives the same answer but costs 25-60 ms of imports (email, zipfile, csv,
...) on every `btrun` start; this reader costs a directory listing per `sys.path` entry and one
small file per installed distribution.  It follows importlib.metadata's rules: `sys.path` in
order, `.dist-info` before `.egg-info` in each folder, the first distribution of a (normalised)
name wins.  Where those rules are not enough to be exact -- a zip file on `sys.path`, or an
import hook that lists distributions of its own -- it asks importlib.metadata.
"""

from __future__ import annotations

import os
import re
import sys
from typing import Any, Iterable

_NORMALIZE = re.compile(r"[-_.]+")
_VALUE = re.compile(r"(?P<module>[\w.]+)\s*(:\s*(?P<attr>[\w.]+)\s*)?((?P<extras>\[.*\])\s*)?$")


class EntryPoint:
    """One entry point: `name`, `value` ("module:attr"), `group`; `load()` imports it."""

    __slots__ = ("name", "value", "group")

    def __init__(self, name: str, value: str, group: str):
        self.name, self.value, self.group = name, value, group

    def load(self) -> Any:
        import importlib
        match = _VALUE.match(self.value)
        if match is None:
            raise ValueError(f"entry point {self.name!r}: cannot read {self.value!r} as 'module:attr'")
        obj = importlib.import_module(match.group("module"))
        for attr in filter(None, (match.group("attr") or "").split(".")):
            obj = getattr(obj, attr)
        return obj

    def __repr__(self) -> str:
        return f"EntryPoint(name={self.name!r}, value={self.value!r}, group={self.group!r})"


def _only_path_finders() -> bool:
    from importlib.machinery import PathFinder
    return all(f is PathFinder or not hasattr(f, "find_distributions") for f in sys.meta_path)


def _parse(text: str, group: str) -> list[EntryPoint]:
    out: list[EntryPoint] = []
    section = None
    for raw in text.splitlines():
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if line.startswith("[") and line.endswith("]"):
            section = line[1:-1].strip()
            continue
        if section == group and "=" in line:
            name, value = line.split("=", 1)
            out.append(EntryPoint(name.strip(), value.strip(), group))
    return out


def _distributions(folder: str) -> Iterable[tuple[str, str]]:
    """(normalised name, metadata folder) of the distributions in one sys.path folder, in
    importlib.metadata's order (dist-info first, then egg-info, each in listing order)."""
    try:
        names = os.listdir(folder)
    except OSError:
        return []
    infos, eggs = [], []
    for n in names:
        low = n.lower()
        if low.endswith(".dist-info"):
            infos.append(n)
        elif low.endswith(".egg-info"):
            eggs.append(n)
    out = []
    for n in infos + eggs:
        stem = os.path.splitext(n)[0]
        out.append((_NORMALIZE.sub("-", stem.partition("-")[0]).lower().replace("-", "_"), os.path.join(folder, n)))
    return out


def entry_points(group: str) -> list[EntryPoint]:
    """The entry points of `group` of every installed distribution (first of a name wins)."""
    entries = [p or "." for p in sys.path]
    if not _only_path_finders() or any(os.path.isfile(p) for p in entries):
        import importlib.metadata as md
        return [EntryPoint(ep.name, ep.value, group) for ep in md.entry_points(group=group)]
    seen: set[str] = set()
    out: list[EntryPoint] = []
    for folder in entries:
        for name, meta in _distributions(folder):
            if name in seen:
                continue
            seen.add(name)
            try:
                with open(os.path.join(meta, "entry_points.txt"), encoding="utf-8") as fh:
                    text = fh.read()
            except OSError:  # no entry points (or an .egg-info file, not a folder)
                continue
            out += _parse(text, group)
    return out


__all__ = ["EntryPoint", "entry_points"]
