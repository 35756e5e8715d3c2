"""`btrun validate --safety`: each checked file linted in the missions that fly it.

The safety lints judge a mission as a whole (a check guards an action only from a reactive
ancestor, which may be in another file).  So:

- A checked file that declares ``main_tree_to_execute``, or that no other tree file includes, is
  a **mission**: it is linted with its includes.
- A checked file that other tree files include is a **library**: it is linted as part of each
  mission that includes it (directly or through other libraries), whether or not those missions
  were named.  The includers are looked for where an including file can be (an include must stay
  inside the including file's folder or an include root, `bt_interp.core.confine`): the tree files of
  the library's folder and of each folder above it up to the current folder (or the folder
  named), every tree file under an include root that holds the library, and the checked files.
  At most `MAX_CANDIDATES` files are read for this.

Where a finding is placed:

- a finding at a node of a library that every mission including it shows is the library's own:
  reported once, at its place (with the missions that reach it);
- a finding at a node of a library that only some missions show is caused by those missions
  (the fragile mission's plain Sequence leaves the Execution tree's actions unguarded; the paper's
  mission guards them): it is placed at the mission, at its SubTree node that leads to the
  library's node, and says where that node is.  When the mission itself is not being checked
  (pre-commit passes only the changed library), such findings are not errors of this run: a
  note says how many there are and how to see them.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from ..core.errors import Diagnostic, LoadError
from ..formats import TREE_EXTENSIONS
from ..core.model import Document, NodeSpec

#: at most this many tree files are opened to find the missions that include a checked file
MAX_CANDIDATES = 2000

Key = tuple[Any, ...]


def _real(p: str) -> str:
    return os.path.realpath(p)


def _key(d: Diagnostic) -> Key:
    loc = d.loc
    where = (_real(loc.file) if loc.file else None, loc.line, loc.col) if loc is not None else None
    return (d.code, where, d.message)


@dataclass
class _Candidate:
    shown: str
    main_tree: str | None
    includes: list[str] = field(default_factory=list)  # real paths


class MissionLinter:
    """Lints the checked files of one `validate --safety` run (see the module docstring)."""

    def __init__(self, registry: Any, *, models: Mapping[str, Any] | None, disabled: Iterable[str],
                 include_roots: Sequence[str], named_dirs: Sequence[str] = (), checked: Sequence[str] = (),
                 capabilities: frozenset[str] | None = None, backend: str = ""):
        self.registry = registry
        self.capabilities = capabilities     # `--backend NAME`: the readings it can supply (S110)
        self.backend = backend
        self.models = models
        self.disabled = tuple(disabled)
        self.roots = tuple(include_roots)
        self.named_dirs = [_real(d) for d in named_dirs]
        self.checked = {_real(f): f for f in checked}
        self._cands: dict[str, _Candidate | None] = {}
        self._lints: dict[str, list[Diagnostic] | None] = {}
        self._docs: dict[str, Document | None] = {}
        self._read = 0
        self._missions: dict[str, list[str]] = {}
        #: notes for the run: findings placed at missions that are not checked
        self.notes: list[str] = []
        self._noted: dict[str, int] = {}

    # ---- the include graph ----------------------------------------------------------------
    def candidate(self, real: str, shown: str | None = None) -> _Candidate | None:
        if real in self._cands:
            return self._cands[real]
        cand: _Candidate | None = None
        if self._read < MAX_CANDIDATES:
            self._read += 1
            from .. import formats
            from ..formats.discover import tree_kind
            path = shown or real
            try:
                if real in self.checked or tree_kind(path) is None:
                    doc = formats.load_file(path, resolve_includes=False, include_roots=self.roots)
                    cand = _Candidate(shown or self._shown(real), doc.main_tree)
                    for inc in doc.includes:
                        if inc.path and inc.ros_pkg is None:
                            cand.includes.append(_real(os.path.join(os.path.dirname(path), inc.path)))
            except (LoadError, OSError, ValueError):
                cand = None
        self._cands[real] = cand
        return cand

    def _shown(self, real: str) -> str:
        if real in self.checked:
            return self.checked[real]
        try:
            rel = os.path.relpath(real)
        except ValueError:
            return real
        return real if rel.startswith("..") else rel

    def _folders_for(self, real: str) -> list[str]:
        """Folders whose tree files may include `real` (not walked below: see the docstring)."""
        here = os.path.dirname(real)
        cwd = _real(os.getcwd())
        stops = [d for d in self.named_dirs if _inside(real, d)]
        stop = cwd if _inside(real, cwd) else (min(stops, key=len) if stops else here)
        out = []
        d = here
        while True:
            out.append(d)
            if d == stop or os.path.dirname(d) == d or not _inside(d, stop):
                break
            d = os.path.dirname(d)
        return out

    def _candidates_near(self, real: str) -> list[str]:
        found: list[str] = []
        for folder in self._folders_for(real):
            try:
                names = sorted(os.listdir(folder))
            except OSError:
                continue
            for n in names:
                f = os.path.join(folder, n)
                # a link is not followed here (it may point anywhere): the reader refuses it anyway
                if Path(n).suffix.lower() in TREE_EXTENSIONS and not os.path.islink(f):
                    found.append(f)
        for root in self.roots:
            r = _real(root)
            if _inside(real, r):
                from ..formats.discover import discover
                found += [f for f in discover([root]).trees[:MAX_CANDIDATES]
                          if not os.path.islink(f) and _inside(_real(f), r)]
        found += list(self.checked)
        return [_real(f) for f in found if os.path.isfile(f)]

    def missions_of(self, real: str) -> list[str]:
        """The missions (real paths) that include `real`, directly or through other files."""
        if real not in self._missions:
            self._missions[real] = self._find_missions(real)
        return self._missions[real]

    def _find_missions(self, real: str) -> list[str]:
        cands = [c for c in dict.fromkeys(self._candidates_near(real)) if c != real]
        rev: dict[str, list[str]] = {}
        for c in cands:
            cand = self.candidate(c)
            if cand is not None:
                for target in cand.includes:
                    rev.setdefault(target, []).append(c)
        # files above `real` include files near them too: follow each includer's own includers
        upstream: list[str] = []
        todo = [real]
        seen = {real}
        while todo:
            t = todo.pop()
            for c in rev.get(t, []):
                if c not in seen:
                    seen.add(c)
                    upstream.append(c)
                    todo.append(c)
                    for c2 in self._candidates_near(c):
                        if c2 not in seen and c2 not in cands:
                            cands.append(c2)
                            cand2 = self.candidate(c2)
                            if cand2 is not None:
                                for target in cand2.includes:
                                    rev.setdefault(target, []).append(c2)
        included: set[str] = set()
        for c in upstream:
            cu = self.candidate(c)
            if cu is not None:
                included.update(cu.includes)
        out = []
        for c in upstream:
            cand = self.candidate(c)
            if cand is not None and (cand.main_tree or c not in included):
                out.append(c)
        return sorted(out)

    # ---- linting ----------------------------------------------------------------------------
    def lint(self, real: str) -> list[Diagnostic] | None:
        """A mission's lint findings (None when it does not load)."""
        if real in self._lints:
            return self._lints[real]
        from .. import formats
        from .lint import lint_document, SEEDED_KEYS
        path = self.checked.get(real) or self._shown(real)
        try:
            doc = formats.load_file(path, include_roots=self.roots)
        except (LoadError, OSError):
            self._lints[real] = self._docs[real] = None
            return None
        for node_id, model in (self.models or {}).items():
            doc.models.setdefault(node_id, model)
        ds = lint_document(doc, self.registry, disabled=self.disabled, known_keys=SEEDED_KEYS,
                           capabilities=self.capabilities, backend=self.backend)
        self._docs[real] = doc
        self._lints[real] = ds
        return ds

    def _context_free(self, d: Diagnostic, lib: str) -> bool:
        """Does every mission that includes `lib` (and loads) show `d`?"""
        k = _key(d)
        for m in self.missions_of(lib):
            ds = self.lint(m)
            if ds is not None and k not in {_key(x) for x in ds}:
                return False
        return True

    def for_file(self, path: str) -> list[Diagnostic]:
        """The lint findings to report for checked file `path`."""
        real = _real(path)
        cand = self.candidate(real, path)
        if cand is None:
            return []
        missions = [] if cand.main_tree else self.missions_of(real)
        if not missions:
            return self._as_mission(real)
        out: list[Diagnostic] = []
        for m in missions:
            for d in self.lint(m) or ():
                if d.loc is None or not d.loc.file or _real(d.loc.file) != real:
                    continue
                if self._context_free(d, real):
                    out.append(d)
                elif m not in self.checked:
                    self._note(m, path)
        return out

    def _as_mission(self, real: str) -> list[Diagnostic]:
        out: list[Diagnostic] = []
        for d in self.lint(real) or ():
            where = _real(d.loc.file) if d.loc is not None and d.loc.file else real
            if where == real or self._context_free(d, where):
                out.append(d)
            else:
                out.append(self._placed_at_mission(d, real))
        out.sort(key=lambda d: (d.loc.file or "", d.loc.line, d.loc.col) if d.loc is not None else ("", 0, 0))
        return out

    def _placed_at_mission(self, d: Diagnostic, mission: str) -> Diagnostic:
        doc = self._docs.get(mission)
        call = _call_site(doc, mission, d) if doc is not None and d.loc is not None else None
        if call is None or d.loc is None:
            return d
        return Diagnostic(f"{d.message} (at {d.loc.format()}, through SubTree '{call.ref}')", call.loc, d.hint,
                          severity=d.severity, code=d.code)

    def _note(self, mission: str, lib: str) -> None:
        shown = self._shown(mission)
        key = f"{shown}\0{lib}"
        if key in self._noted:
            return
        placed = [d for d in self.lint(mission) or ()
                  if d.loc is not None and d.loc.file and not self._context_free(d, _real(d.loc.file))
                  and _real(d.loc.file) == _real(lib)]
        self._noted[key] = len(placed)
        self.notes.append(f"note: {len(placed)} safety finding(s) in {lib} come from mission {shown}, which is not "
                          f"checked here; they are placed there (btrun validate --safety {shown})")


def _inside(path: str, folder: str) -> bool:
    return path == folder or path.startswith(folder.rstrip(os.sep) + os.sep)


def _call_site(doc: Document, mission: str, d: Diagnostic) -> NodeSpec | None:
    """The SubTree node in `mission`'s own trees through which the node at `d.loc` is reached."""
    assert d.loc is not None
    target = (d.loc.line, d.loc.col, _real(d.loc.file or ""))
    holder = None
    for tid, t in doc.trees.items():
        if t.root is not None and any((n.loc.line, n.loc.col, _real(n.loc.file or "")) == target
                                      for n in t.root.walk()):
            holder = tid
            break
    if holder is None:
        return None
    refs: dict[str, list[str]] = {tid: [n.ref for n in t.root.walk() if n.id == "SubTree" and n.ref]
                                  for tid, t in doc.trees.items() if t.root is not None}

    def reaches(tid: str, seen: set[str]) -> bool:
        if tid == holder:
            return True
        seen.add(tid)
        return any(r not in seen and reaches(r, seen) for r in refs.get(tid, ()))

    for tid, t in doc.trees.items():
        if t.root is None or _real(t.loc.file or "") != mission:
            continue
        for n in t.root.walk():
            if n.id == "SubTree" and n.ref and reaches(n.ref, set()):
                return n
    return None


__all__ = ["MissionLinter", "MAX_CANDIDATES"]
