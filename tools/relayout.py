#!/usr/bin/env python3
"""Group bt_interp's top-level modules into packages by layer (issue 26 item 5).

Run it once, from the repository's root, on a clean work tree (stdlib only)::

    python tools/relayout.py            # moves, rewrites, stages; prints what it did
    python tools/relayout.py --dry-run  # prints the plan, changes nothing
    python tools/relayout.py --place NAME=PACKAGE ...   # a module this table does not know yet

It `git mv`s each module of `PLACE` into its package (the file keeps its name), writes the new
packages' `__init__.py` (a docstring: a package's face), and rewrites every reference to a moved
module in the repository's tracked text files: relative and absolute imports (split where one
statement imports modules that now live in different packages), dotted names
(`bt_interp.runner.RunOptions`, entry points, mypy's module lists, `mock.patch` strings) and
file paths (`bt_interp/runner.py`, `"bt_interp" / "runner.py"`).  CHANGELOG.md is history and is
left as it was.  A moved file that finds its place from `__file__` (`Path(__file__).resolve().parent`)
gets one `.parent` more.  It then writes `bt_interp/_moved.py` (every old name -> the module now:
`import bt_interp.runner` keeps working and gives the same module object), hooks it into
`bt_interp/__init__.py`, writes `tests/test_layout.py` (the layers' rules, and the old names) and
the README's layout listing, and stages everything.  Nothing is committed.

It refuses, changing nothing, when the work tree is not clean, when a top-level module is in
neither `PLACE` nor `STAY` (a module added since this table was written: give it a place with
`--place`), or when a destination exists.  Run again after it succeeded, it says so and does
nothing (`bt_interp/_moved.py` is the mark).
"""

from __future__ import annotations

import argparse
import ast
import re
import subprocess
import sys
import textwrap
from pathlib import Path

PKG = "bt_interp"

#: the new packages, bottom layer first, with what each holds (their __init__'s docstring)
PACKAGES = {
    "core": "What every layer shares: the error family, the parsed model, node statuses, the mission hooks "
            "(a domain's word on how a run ends), how a run is interrupted, importing a plugin file, and the "
            "one safe way to read and write files.",
    "engine": "Ticking a built tree: the tree and its run loop, the compiled fast path, status changes "
              "(watch, trace), the blackboard, clocks, scripted conditions, and the registry of what "
              "plugins declare.  It reads no file.",
    "loading": "A file's model judged against the registry and built into a runnable tree: the semantic "
               "rules, `bt_interp.validate`, unwritten blackboard keys, the safety lints, the build, and "
               "what `btrun validate` reports (text, SARIF).",
    "run": "Flying a tree file end to end (`run_file`): the observer, the verdict and exit code, harm "
           "measures, pacing, the overrun watch, btrun's own output, and the project's settings.",
}

#: old top-level module -> the package it moves into (existing packages: formats, nodes, backends)
PLACE = {
    # core: the vocabulary and the outside world, imported by every layer
    "errors": "core", "model": "core", "status": "core", "interrupts": "core", "_startup": "core",
    "pyfile": "core", "confine": "core", "safewrite": "core", "resources": "core", "entrypoints": "core",
    "gcpause": "core", "mission": "core", "strtod": "core",
    # formats: reading files (tree files, their JSON Schema and limits; YAML data with locations)
    "schema": "formats", "yamlloc": "formats", "expansion": "formats", "discover": "formats",
    # nodes: what a node is made of
    "ports": "nodes",
    # engine
    "tree": "engine", "fastpath": "engine", "watch": "engine", "trace": "engine", "blackboard": "engine",
    "clock": "engine", "conditions": "engine", "registry": "engine",
    # backends: the mission file is what the backends fly (it reads the simulator's survey)
    "mission_file": "backends",
    # loading
    "rules": "loading", "validation": "loading", "bbkeys": "loading", "build": "loading", "lint": "loading",
    "lint_context": "loading", "validate_report": "loading", "sarif": "loading",
    # run
    "runner": "run", "observer": "run", "verdict": "run", "harm": "run", "pacing": "run", "overrun": "run",
    "stdio": "run", "config": "run", "project": "run",
}

#: the top-level modules that stay: the package's faces, the library's front door, the command line,
#: and the version (pyproject.toml reads `bt_interp._version.__version__`)
STAY = {"__init__", "__main__", "_version", "api", "cli", "cliopts", "_moved"}

#: bottom first.  An import from one unit to another is allowed only downwards; two units of one
#: layer import nothing of each other.  A unit is a module or package (and everything under it).
LAYERS = [
    ["bt_interp._version", "bt_interp._moved", "bt_interp.plugins"],
    ["bt_interp.core"],
    ["bt_interp.script"],
    ["bt_interp.formats"],
    ["bt_interp.nodes"],
    ["bt_interp.engine"],
    ["bt_interp.backends"],
    ["bt_interp.loading"],
    ["bt_interp.api"],
    ["bt_interp.run", "bt_interp.groot"],
    ["bt_interp.render"],
    ["bt_interp.campaign", "bt_interp.verify"],
    ["bt_interp.cliopts"],
    ["bt_interp.cli"],
    ["bt_interp.__main__", "bt_interp"],
]

#: the tracked files left as they are: history, and this script
UNTOUCHED = {"CHANGELOG.md", "tools/relayout.py"}
TEXT_SUFFIXES = {".py", ".md", ".toml", ".txt", ".cfg", ".ini", ".yaml", ".yml", ".json", ".in", ".rst", ""}


def git(*args: str, check: bool = True) -> str:
    r = subprocess.run(["git", *args], capture_output=True, text=True)
    if check and r.returncode != 0:
        sys.exit(f"relayout: git {' '.join(args)} failed: {r.stderr.strip()}")
    return r.stdout


def refuse(msg: str) -> None:
    sys.exit(f"relayout: refused, nothing changed: {msg}")


# -- the plan -------------------------------------------------------------------------------------
class Plan:
    def __init__(self, root: Path, place: dict[str, str]):
        self.root = root
        self.pkg = root / PKG
        self.place = place
        #: old dotted name -> new dotted name, of every module that moves
        self.moves: dict[str, str] = {}
        #: old path -> new path (relative to root) of the files git mv moves
        self.files: dict[str, str] = {}
        #: old files that are only stand-ins for a module already moved (deleted)
        self.standins: list[str] = []
        self.gone: list[str] = []
        self.new_packages: list[str] = []
        for name, dest in sorted(place.items()):
            old = self.pkg / f"{name}.py"
            new = self.pkg / dest / f"{name}.py"
            if new.exists():
                if old.exists() and "sys.modules[__name__]" not in old.read_text(encoding="utf-8"):
                    refuse(f"both {rel(old, root)} and {rel(new, root)} exist")
                if old.exists():
                    self.standins.append(rel(old, root))
                self.moves[f"{PKG}.{name}"] = f"{PKG}.{dest}.{name}"
                continue
            if not old.exists():
                self.gone.append(name)
                continue
            self.moves[f"{PKG}.{name}"] = f"{PKG}.{dest}.{name}"
            self.files[rel(old, root)] = rel(new, root)
        for dest in sorted(set(place.values())):
            if not (self.pkg / dest / "__init__.py").is_file():  # a folder left with only caches is no package
                if dest not in PACKAGES:
                    refuse(f"no package bt_interp/{dest}/ and no description of it in PACKAGES")
                self.new_packages.append(dest)
        #: every module's dotted name before the move
        self.old_modules = set()
        for p in self.pkg.rglob("*.py"):
            parts = list(p.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            self.old_modules.add(".".join(parts))
        self.old_modules.update(self.moves)  # the stand-ins' names

    def new_name(self, dotted: str) -> str:
        return self.moves.get(dotted, dotted)

    def file_module(self, path: str) -> tuple[str, str, bool]:
        """A file's (old dotted module, new package, is a package __init__) for one under bt_interp/."""
        parts = list(Path(path).with_suffix("").parts)
        is_init = parts[-1] == "__init__"
        if is_init:
            parts.pop()
        old = ".".join(parts)
        new = self.new_name(old)
        return old, (new if is_init else new.rpartition(".")[0]), is_init


def rel(p: Path, root: Path) -> str:
    return p.relative_to(root).as_posix()


# -- rewriting imports (AST) -------------------------------------------------------------------------
def relative(from_pkg: str, target: str) -> str:
    """`target` (a package or module) as a relative import base from package `from_pkg`."""
    a, b = from_pkg.split("."), target.split(".")
    common = 0
    while common < min(len(a), len(b)) and a[common] == b[common]:
        common += 1
    return "." * (len(a) - common + 1) + ".".join(b[common:])


def rewrite_imports(plan: Plan, path: str, text: str, notes: list[str]) -> str:
    try:
        tree = ast.parse(text)
    except SyntaxError:
        return text
    inside = path.startswith(f"{PKG}/")
    old_mod, new_pkg, is_init = plan.file_module(path) if inside else ("", "", False)
    old_pkg = old_mod if is_init else old_mod.rpartition(".")[0]
    lines = text.splitlines(keepends=True)
    offsets = [0]
    for line in lines:
        offsets.append(offsets[-1] + len(line))
    edits: list[tuple[int, int, str]] = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.ImportFrom):
            continue
        if node.level:
            if not inside:
                continue
            base = old_pkg.split(".")
            base = base[:len(base) - (node.level - 1)]
            target = ".".join(base + ([node.module] if node.module else []))
        else:
            target = node.module or ""
        if target != PKG and not target.startswith(PKG + "."):
            continue
        groups: dict[str, list[ast.alias]] = {}
        for a in node.names:
            full = f"{target}.{a.name}"
            parent = plan.new_name(full).rpartition(".")[0] if full in plan.old_modules else plan.new_name(target)
            groups.setdefault(parent, []).append(a)
        moved_file = inside and plan.new_name(old_mod) != old_mod and not is_init
        if list(groups) == [target] and not (node.level and moved_file):
            continue  # nothing this import names moved, nor the file that makes it
        start = offsets[node.lineno - 1] + node.col_offset
        end = offsets[node.end_lineno - 1] + node.end_col_offset  # type: ignore[operator]
        segment = text[start:end]

        def base_text(parent: str) -> str:
            return relative(new_pkg, parent) if node.level else parent

        if len(groups) == 1:
            (parent,) = groups
            m = re.match(r"from\s+([.\w]+(?:\s*\.\s*\w+)*|\.+)\s+import\b", segment)
            if not m:
                notes.append(f"{path}:{node.lineno}: could not read the import, left as it was")
                continue
            new_base = base_text(parent)
            edits.append((start + m.start(1), start + m.end(1), new_base))
            paren = text.find("(", start, offsets[node.lineno])
            if paren >= 0 and node.end_lineno and node.end_lineno > node.lineno:
                # continuation lines aligned under the parenthesis stay aligned
                old_col = paren - offsets[node.lineno - 1] + 1
                new_col = old_col + len(new_base) - (m.end(1) - m.start(1))
                for i in range(node.lineno, node.end_lineno):
                    line = lines[i]
                    if len(line) - len(line.lstrip(" ")) == old_col:
                        edits.append((offsets[i], offsets[i] + old_col, " " * new_col))
            continue
        if "#" in segment:
            notes.append(f"{path}:{node.lineno}: an import split in two lost the comment inside it")
        line_start = offsets[node.lineno - 1]
        indent = text[line_start:start]
        sep = "\n" + indent if not indent.strip() else "; "
        out = []
        for parent, names in groups.items():
            shown = ", ".join(a.name + (f" as {a.asname}" if a.asname else "") for a in names)
            out.append(f"from {base_text(parent)} import {shown}")
        edits.append((start, end, sep.join(out)))
    for s, e, new in sorted(edits, reverse=True):
        text = text[:s] + new + text[e:]
    return text


# -- rewriting names and paths (text) ----------------------------------------------------------------
def text_rewriters(plan: Plan, collide: set[str]) -> list[tuple[re.Pattern[str], str]]:
    out = []
    for old, new in sorted(plan.moves.items(), key=lambda kv: -len(kv[0])):
        name = old.rpartition(".")[2]
        dest = new.split(".")[1]
        if name in collide:
            # `bt_interp.build` is also the public function `build`: only a module's uses move
            out.append((re.compile(rf"(?<![\w.])((?:from|import)\s+){re.escape(old)}(?![\w])"), rf"\g<1>{new}"))
            out.append((re.compile(rf"(?<![\w.]){re.escape(old)}(?=\.\w)"), new))
            out.append((re.compile(rf"""(["']){re.escape(old)}\1"""), rf"\g<1>{new}\g<1>"))  # a module's name as data
        else:
            out.append((re.compile(rf"(?<![\w.]){re.escape(old)}(?![\w])"), new))
        out.append((re.compile(rf"(?<![\w.]){PKG}/{re.escape(name)}\.py\b"), f"{PKG}/{dest}/{name}.py"))
        out.append((re.compile(rf"""(["']){PKG}\1(\s*/\s*)(["']){re.escape(name)}\.py\3"""),
                    rf"\g<1>{PKG}\g<1>\g<2>\g<3>{dest}\g<3>\g<2>\g<3>{name}.py\g<3>"))
    return out


def deeper(text: str, path: str, notes: list[str]) -> str:
    """A file moved one folder down: what it finds from `__file__` or `__package__` is one level up."""
    text, n = re.subn(r"Path\(__file__\)\.resolve\(\)\.parent(?!s)", "Path(__file__).resolve().parent.parent", text)
    text, k = re.subn(r"Path\(__file__\)\.resolve\(\)\.parents\[(\d+)\]",
                      lambda m: f"Path(__file__).resolve().parents[{int(m.group(1)) + 1}]", text)
    text, j = re.subn(r"""f(["'])\{__package__\}\.(\w+)\1""", rf'"{PKG}.\2"', text)
    if n + k + j:
        notes.append(f"{path}: {n + k} place(s) found from __file__, {j} from __package__: one level up")
    rest = len(re.findall(r"__file__|__package__", text)) - len(re.findall(r"Path\(__file__\)\.resolve\(\)", text))
    if rest > 0:
        notes.append(f"{path}: CHECK BY HAND: __file__/__package__ used in a way this script does not rewrite")
    return text


def public_names(init: Path) -> set[str]:
    """The names `bt_interp/__init__.py` binds: an old module name among them is not aliased through
    the package's attribute (its `__getattr__` never sees it)."""
    names: set[str] = set()
    for node in ast.parse(init.read_text(encoding="utf-8")).body:
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            names.update((a.asname or a.name).split(".")[0] for a in node.names)
        elif isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.Assign):
            names.update(t.id for t in node.targets if isinstance(t, ast.Name))
    return names


# -- what is written --------------------------------------------------------------------------------
MOVED_TEMPLATE = '''"""The old names of the modules that moved into bt_interp's layer packages (issue 26).

The modules that sat directly in `bt_interp/` live in packages by layer now (`core`, `formats`,
`nodes`, `engine`, `backends`, `loading`, `run`; `tests/test_layout.py` holds the layers' rules).
Their old names stay, for plugins and scripts written against them: `import bt_interp.runner`,
`from bt_interp.mission import MissionHook` and `bt_interp.trace.read_jsonl` give the very module
objects of `bt_interp.run.runner`, `bt_interp.core.mission` and `bt_interp.engine.trace`.

Nothing is imported for it.  At start-up a moved module that is already imported is entered under
its old name too (a dict lookup each); any other is imported the first time its old name is
asked for, by a finder placed LAST on `sys.meta_path` (Python's own finders answer every other
import first, so no other import pays for it) and by `bt_interp.__getattr__`.  No warning: the
old names are kept, not deprecated.
"""

from __future__ import annotations

import importlib
import sys
from importlib.machinery import ModuleSpec
from types import ModuleType
from typing import Mapping, Sequence

_PREFIX = __name__.rpartition(".")[0] + "."

#: old name (under bt_interp) -> the module's name now
MOVED: dict[str, str] = {
%(table)s
}


class _Loader:
    """Gives the module under its new name; importlib's own attributes of it stay its own."""

    def __init__(self, target: str) -> None:
        self.target = target
        self.spec: ModuleSpec | None = None

    def create_module(self, spec: ModuleSpec) -> ModuleType:
        module = importlib.import_module(self.target)
        self.spec = module.__spec__
        return module

    def exec_module(self, module: ModuleType) -> None:
        module.__spec__ = self.spec  # importlib set the old name's spec on it: give it back its own


class _Finder:
    """Finds `bt_interp.<old name>`; asked only after every other finder found nothing."""

    @staticmethod
    def find_spec(fullname: str, path: Sequence[str] | None = None,
                  target: ModuleType | None = None) -> ModuleSpec | None:
        new = MOVED.get(fullname[len(_PREFIX):]) if fullname.startswith(_PREFIX) else None
        return None if new is None else ModuleSpec(fullname, _Loader(new))  # type: ignore[arg-type]


def install(namespace: Mapping[str, object]) -> None:
    """Enter the imported moved modules under their old names; add the finder for the others.  An
    old name that is also one of the package's own names (`namespace`: `bt_interp.build`, the
    function) is entered at once, so that importing it never replaces that attribute."""
    for old, new in MOVED.items():
        module = sys.modules.get(new)
        if module is None and old in namespace:
            module = importlib.import_module(new)
        if module is not None:
            sys.modules.setdefault(_PREFIX + old, module)
    if not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.append(_Finder())


def moved(name: str) -> ModuleType | None:
    """`bt_interp.<name>` for an old module name (imported under it), else None."""
    return importlib.import_module(_PREFIX + name) if name in MOVED else None
'''

CHANGELOG_ENTRY = """\
- bt_interp's modules are grouped by layer (issue 26): `core/`, `formats/`, `nodes/`, `engine/`,
  `backends/`, `loading/` and `run/` under `api.py` and `cli.py` (README's "Layout";
  `tests/test_layout.py` holds the rules: no import runs up). The old module names
  (`bt_interp.runner`, `bt_interp.mission`, `bt_interp.ports`, ...) still import, as the same
  modules (`bt_interp/_moved.py`).
"""

INIT_HOOK = '''

# the old names of the modules that moved into layer packages (bt_interp/_moved.py)
from ._moved import install as _install_moved, moved as _moved_module  # noqa: E402

_install_moved(globals())
'''

GETATTR_HOOK = '''    moved = _moved_module(name)  # an old module name (bt_interp/_moved.py)
    if moved is not None:
        return moved
'''


def hook_init(text: str) -> str:
    tree = ast.parse(text)
    lines = text.splitlines(keepends=True)
    getattr_def = next((n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "__getattr__"), None)
    if getattr_def is None:
        text += ('\n\ndef __getattr__(name: str) -> object:\n    """An old module name (bt_interp/_moved.py)."""\n'
                 + GETATTR_HOOK + '    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")\n')
    else:
        body = getattr_def.body
        first = body[1] if (isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
                            and len(body) > 1) else body[0]
        at = first.lineno - 1
        lines[at:at] = [GETATTR_HOOK]
        text = "".join(lines)
    return text.rstrip("\n") + "\n" + INIT_HOOK


README_START, README_END = re.compile(r"^bt_interp/ "), re.compile(r"^plugins/ ")


def readme_listing(plan: Plan) -> str:
    """The README's listing of bt_interp/ as the moves leave it, top layer first, each package
    with its modules."""
    pkg = plan.pkg
    arriving: dict[str, list[str]] = {}
    for new in plan.moves.values():
        arriving.setdefault(new.split(".")[1], []).append(new.rpartition(".")[2])
    what = {
        "cli": "`btrun`, the command line; cliopts.py, its option types",
        "campaign": "robustness campaigns (every fault at every moment)",
        "verify": "`btrun verify` (safety properties over every possible run)",
        "render": "outlines, narratives, plots, diagrams, the --live view",
        "run": "a tree file flown end to end (`run_file`)", "groot": "Groot2's protocol and logs",
        "api": "`load`, `loads`, `build`: file or text -> runnable Tree",
        "loading": "a file's model judged against the registry, and built",
        "backends": "the Vehicle protocol (base), the simulator, MAVLink",
        "engine": "ticking a built tree", "nodes": "BT.CPP's built-in nodes, plugin leaves",
        "formats": "files read: XML, YAML, v3, their data form and JSON Schema",
        "script": "BT.CPP's scripting language", "core": "what every layer shares",
    }
    out = ["bt_interp/      in layers, top first: each imports only the ones below it (tests/test_layout.py);",
           "                the old module names still import (bt_interp/_moved.py)"]
    for layer in reversed(LAYERS[1:-1]):
        for unit in layer:
            name = unit.rpartition(".")[2]
            d = pkg / name
            if name == "cliopts":
                continue  # named with cli
            if d.is_dir() or name in arriving:
                label = f"{name}/"
                here = [p.stem for p in d.glob("*.py") if p.stem != "__init__"] if d.is_dir() else []
                subs = [f"{p.name}/" for p in d.iterdir() if (p / "__init__.py").is_file()] if d.is_dir() else []
                inside = sorted(set(here + subs + arriving.get(name, [])))
                text = f"{what.get(name, '')}: {', '.join(inside)}"
            else:
                label, text = f"{name}.py", what.get(name, "")
            wrapped = textwrap.wrap(text, 100 - 18) or [""]
            out.append(f"  {label:<16}{wrapped[0]}")
            out.extend(f"{'':18}{w}" for w in wrapped[1:])
    out.append(f"  {'_version.py':<16}the version; __main__.py: `python -m bt_interp`; plugins/: the AUV plugin")
    return "\n".join(out) + "\n"


def readme_text(text: str, plan: Plan, notes: list[str]) -> str | None:
    lines = text.splitlines(keepends=True)
    start = next((i for i, ln in enumerate(lines) if README_START.match(ln)), None)
    end = next((i for i, ln in enumerate(lines) if start is not None and i > start and README_END.match(ln)), None)
    if start is None or end is None:
        notes.append("README.md: no layout listing found (a line 'bt_interp/ ...' then 'plugins/ ...'): not written")
        return None
    lines[start:end] = [readme_listing(plan)]
    return "".join(lines)


# -- main -------------------------------------------------------------------------------------------
def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dry-run", action="store_true", help="print the plan; change nothing")
    ap.add_argument("--place", action="append", default=[], metavar="NAME=PACKAGE",
                    help="the package of a top-level module the table does not know (repeatable)")
    args = ap.parse_args(argv)
    root = Path(git("rev-parse", "--show-toplevel").strip())
    pkg = root / PKG
    if (pkg / "_moved.py").exists():
        print("relayout: already applied (bt_interp/_moved.py exists): nothing to do")
        return 0
    place = dict(PLACE)
    for item in args.place:
        name, sep, dest = item.partition("=")
        if not sep or not name.isidentifier() or not dest.isidentifier():
            refuse(f"--place {item!r}: write NAME=PACKAGE, e.g. --place sink=engine")
        place[name] = dest
    top = sorted(p.stem for p in pkg.glob("*.py"))
    unknown = [m for m in top if m not in place and m not in STAY]
    if unknown:
        refuse("top-level module(s) this table does not place: " + ", ".join(f"bt_interp/{m}.py" for m in unknown)
               + "; give each a package with --place NAME=PACKAGE (one of: core, formats, nodes, engine, backends, "
               "loading, run) or add it to PLACE in tools/relayout.py")
    if not args.dry_run and git("status", "--porcelain", "--untracked-files=no").strip():
        refuse("the work tree has uncommitted changes: commit or stash them first")
    plan = Plan(root, place)
    print(f"relayout: {len(plan.files)} module(s) move, {len(plan.standins)} stand-in(s) go, "
          f"{len(plan.new_packages)} new package(s): {', '.join(plan.new_packages)}")
    for old, new in sorted(plan.files.items(), key=lambda kv: (kv[1], kv[0])):
        print(f"  git mv {old} {new}")
    for s in plan.standins:
        print(f"  git rm {s}  (a stand-in: the module lives at {plan.new_name(PKG + '.' + Path(s).stem)})")
    for g in plan.gone:
        print(f"  (bt_interp/{g}.py is gone: nothing to move)")
    if args.dry_run:
        return 0
    collide = public_names(pkg / "__init__.py") & {n.rpartition(".")[2] for n in plan.moves}
    notes: list[str] = []
    # everything is computed first, each file read where it is now; only then is anything written
    tracked = [p for p in git("ls-files").splitlines() if p not in UNTOUCHED]
    rewriters = text_rewriters(plan, collide)
    contents: dict[str, str] = {}  # path after the moves -> its new text
    changed = []
    for path in tracked:
        f = root / path
        if f.is_symlink() or not f.is_file() or (f.suffix not in TEXT_SUFFIXES) or path in plan.standins:
            continue
        try:
            text = f.read_text(encoding="utf-8")
        except (UnicodeDecodeError, OSError):
            continue
        new = rewrite_imports(plan, path, text, notes) if f.suffix == ".py" else text
        for rx, repl in rewriters:
            new = rx.sub(repl, new)
        if path in plan.files:
            new = deeper(new, path, notes)
        if new != text:
            contents[plan.files.get(path, path)] = new
            changed.append(path)
    for path, anchor, added in (("pyproject.toml", '"bt_interp.__main__",', ' "bt_interp._moved",'),
                                ("tests/test_typing.py", '"bt_interp/_version.py",', ' "bt_interp/_moved.py",')):
        text = contents.get(path) or ((root / path).read_text(encoding="utf-8") if (root / path).is_file() else "")
        if anchor in text and added not in text:  # _moved.py is checked as strictly as the public modules
            contents[path] = text.replace(anchor, anchor + added, 1)
        else:
            notes.append(f"{path}: no {anchor.strip()} to add {added.strip()} beside: mypy --strict does not name it")
    changelog = root / "CHANGELOG.md"
    if changelog.is_file():
        text = changelog.read_text(encoding="utf-8")
        m = re.search(r"^## Unreleased\n", text, re.M)
        if m:
            end = re.compile(r"^## ", re.M).search(text, m.end())
            section = text[m.end():end.start() if end else len(text)]
            changed_at = re.search(r"^### Changed\n", section, re.M)
            if changed_at:
                at = m.end() + changed_at.end()
                contents["CHANGELOG.md"] = text[:at] + CHANGELOG_ENTRY + text[at:]
            else:
                contents["CHANGELOG.md"] = text[:m.end()] + "\n### Changed\n" + CHANGELOG_ENTRY + text[m.end():]
        else:
            notes.append("CHANGELOG.md: no '## Unreleased' heading: no entry written")
    init = f"{PKG}/__init__.py"
    contents[init] = hook_init(contents.get(init) or (root / init).read_text(encoding="utf-8"))
    readme = None
    if (root / "README.md").is_file():
        readme = readme_text(contents.get("README.md") or (root / "README.md").read_text(encoding="utf-8"), plan, notes)
    if readme is not None:
        contents["README.md"] = readme
    table = "\n".join(f'    "{old.rpartition(".")[2]}": "{new}",' for old, new in sorted(plan.moves.items()))
    contents[f"{PKG}/_moved.py"] = MOVED_TEMPLATE % {"table": table}
    contents["tests/test_layout.py"] = layout_test(plan)
    for dest in plan.new_packages:
        body = "\n".join(textwrap.wrap(PACKAGES[dest], 100))
        contents[f"{PKG}/{dest}/__init__.py"] = f'"""{body}\n"""\n'
    try:
        for dest in plan.new_packages:
            (pkg / dest).mkdir(exist_ok=True)
        for old, new in sorted(plan.files.items()):
            git("mv", old, new)
        for s in plan.standins:
            git("rm", "-q", "-f", s)
        for path, text in contents.items():
            (root / path).write_text(text, encoding="utf-8")
        git("add", "-A", PKG, "tests", "README.md")
        git("add", "-u")
    except BaseException:
        print("relayout: FAILED while writing; put the work tree back with "
              "`git reset -q --hard && git clean -fdq bt_interp tests`", file=sys.stderr)
        raise
    report_layers(root, notes)
    print(f"relayout: rewrote {len(changed)} file(s):")
    for path in changed:
        print(f"  {plan.files.get(path, path)}")
    print(f"relayout: wrote {PKG}/_moved.py ({len(plan.moves)} old names), hooked it into {PKG}/__init__.py, "
          "wrote tests/test_layout.py and README.md's layout listing")
    for n in notes:
        print(f"  note: {n}")
    print("relayout: done, staged, not committed; check with `pytest tests/test_layout.py tests/test_import_cycles.py "
          "tests/test_typing.py tests/test_docs.py -q`, then commit")
    return 0


def unit_of(module: str) -> str | None:
    best = None
    for layer in LAYERS:
        for unit in layer:
            if (module == unit or (unit != PKG and module.startswith(unit + "."))) and \
                    (best is None or len(unit) > len(best)):
                best = unit
    return best


def report_layers(root: Path, notes: list[str]) -> None:
    """The layers' rules over the moved tree, as tests/test_layout.py checks them (with the import
    graph of tests/test_import_cycles.py), so that a module the table placed badly shows now."""
    import importlib.util
    path = root / "tests" / "test_import_cycles.py"
    spec = importlib.util.spec_from_file_location("_relayout_cycles", path)
    if spec is None or spec.loader is None or not path.is_file():
        notes.append("tests/test_import_cycles.py missing: the layers were not checked")
        return
    cycles = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(cycles)
    graph = cycles._graph()
    rank = {unit: i for i, layer in enumerate(LAYERS) for unit in layer}
    homeless = sorted(m for m in graph if unit_of(m) is None)
    bad = sorted(f"{a} -> {b}" for a, ts in graph.items() for b in ts
                 if unit_of(a) and unit_of(b) and unit_of(a) != unit_of(b) and rank[unit_of(b)] >= rank[unit_of(a)])
    for m in homeless:
        notes.append(f"LAYERS: {m} is in no layer (add its package to LAYERS in tests/test_layout.py)")
    for arrow in bad:
        notes.append(f"LAYERS: {arrow} runs up or across (tests/test_layout.py fails until it is mended)")
    print(f"relayout: layers checked: {len(graph)} modules, {len(homeless)} in no layer, "
          f"{len(bad)} import(s) running up or across")


def layout_test(plan: Plan) -> str:
    moved = ",\n".join(f'    "{old}": "{new}"' for old, new in sorted(plan.moves.items()))
    layers = ",\n".join(f"    {layer!r}" for layer in LAYERS)
    top = sorted(n for n in STAY if (plan.pkg / f"{n}.py").exists() or n == "_moved")
    return LAYOUT_TEST.replace("@MOVED@", moved).replace("@LAYERS@", layers).replace("@TOP@", repr(top))


LAYOUT_TEST = '''"""bt_interp's layout (issue 26 item 5): packages by layer, no import running back up, old names kept.

Written by tools/relayout.py.  Every import counts, as in test_import_cycles.py (inside functions and
under TYPE_CHECKING too): a lower layer never imports a higher one, and two units of one layer import
nothing of each other.  The modules that moved keep their old names, as the same objects.
"""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

from test_import_cycles import PKG, _graph

#: bottom first; a unit is a module or package, with everything under it
LAYERS = [
@LAYERS@
]

#: the old names -> the modules now (bt_interp/_moved.py holds the same table)
MOVED = {
@MOVED@
}


def _unit(module: str) -> str | None:
    best = None
    for layer in LAYERS:
        for unit in layer:
            if (module == unit or (unit != "bt_interp" and module.startswith(unit + "."))) and \\
                    (best is None or len(unit) > len(best)):
                best = unit
    return best


def _rank(unit: str) -> int:
    return next(i for i, layer in enumerate(LAYERS) if unit in layer)


def _violations(graph: dict[str, set[str]]) -> list[str]:
    out = []
    for a, targets in sorted(graph.items()):
        ua = _unit(a)
        for b in sorted(targets):
            ub = _unit(b)
            if ua is None or ub is None or ua == ub:
                continue
            if _rank(ub) >= _rank(ua):
                out.append(f"{a} -> {b}")
    return out


def test_every_module_has_a_layer():
    assert sorted(m for m in _graph() if _unit(m) is None) == []


def test_no_import_runs_up_or_across():
    assert _violations(_graph()) == []


def test_the_check_sees_an_upward_import():
    """It can fail: the two arrows issue 26 named (formats -> schema, formats -> expansion) were
    upward once; an engine module importing the run loop would be one."""
    graph = _graph()
    graph["bt_interp.engine.tree"].add("bt_interp.run.runner")
    graph["bt_interp.formats.xml"].add("bt_interp.loading.rules")
    graph["bt_interp.run.runner"].add("bt_interp.groot.publisher")  # across one layer
    assert _violations(graph) == ["bt_interp.engine.tree -> bt_interp.run.runner",
                                  "bt_interp.formats.xml -> bt_interp.loading.rules",
                                  "bt_interp.run.runner -> bt_interp.groot.publisher"]


def test_the_engine_reads_no_file():
    """The engine (and the nodes) know no file format: they import nothing of formats/ or loading/."""
    graph = _graph()
    bad = sorted(f"{a} -> {b}" for a, ts in graph.items() for b in ts
                 if a.startswith(("bt_interp.engine", "bt_interp.nodes"))
                 and b.startswith(("bt_interp.formats", "bt_interp.loading")))
    assert bad == []


def test_few_modules_at_the_top():
    top = sorted(p.stem for p in PKG.glob("*.py"))
    assert top == @TOP@


@pytest.mark.parametrize("old", sorted(MOVED))
def test_an_old_name_is_the_same_module(old):
    new = importlib.import_module(MOVED[old])
    assert importlib.import_module(old) is new
    assert sys.modules[old] is new and new.__name__ == MOVED[old] and new.__spec__.name == MOVED[old]


def test_old_names_in_a_fresh_process():
    """What a plugin written against the old names does, in a process of its own: every form of
    import gives the same objects, `bt_interp.build` stays the function, and a module no one
    imported yet is not imported at start-up."""
    code = """
import sys
import bt_interp
from bt_interp.mission import MissionHook, MissionState
from bt_interp.core.mission import MissionHook as M2
assert MissionHook is M2
import bt_interp.runner
from bt_interp.run import runner
assert bt_interp.runner is runner and bt_interp.runner.RunOptions is runner.RunOptions
from bt_interp import ports, schema
from bt_interp.nodes import ports as p2
from bt_interp.formats import schema as s2
assert ports is p2 and schema is s2
assert bt_interp.trace.read_jsonl is bt_interp.engine.trace.read_jsonl
from bt_interp.build import build_tree
from bt_interp.loading.build import build_tree as b2
assert build_tree is b2 and callable(bt_interp.build) and bt_interp.build is bt_interp.api.build
from bt_interp.backends.base import capabilities_of
import importlib
assert importlib.import_module("bt_interp.lint") is importlib.import_module("bt_interp.loading.lint")
try:
    import bt_interp.no_such_module
except ModuleNotFoundError as exc:
    assert exc.name == "bt_interp.no_such_module", exc.name
else:
    raise AssertionError("imported a module that does not exist")
print("ok")
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=PKG.parent)
    assert (r.returncode, r.stdout.strip(), r.stderr) == (0, "ok", "")


def test_a_plugin_file_written_against_the_old_names_runs(tmp_path):
    """A third-party plugin file that imports the old names loads and ticks, and what it imported
    is what bt_interp uses (the plugin checks that its MissionHook is the one bt_interp has)."""
    import textwrap

    import bt_interp

    f = tmp_path / "old_style.py"
    f.write_text(textwrap.dedent("""
        from bt_interp.errors import LoadError
        from bt_interp.mission import MissionHook, MissionState
        from bt_interp.ports import PortInfo
        from bt_interp.status import SUCCESS, FAILURE
        import bt_interp.core.mission, bt_interp.nodes.ports

        SAME = MissionHook is bt_interp.core.mission.MissionHook and PortInfo is bt_interp.nodes.ports.PortInfo

        def register(registry):
            @registry.action("Even")
            def even(n: int):
                return SUCCESS if n % 2 == 0 else FAILURE

            @registry.condition("Same")
            def same() -> bool:
                return SAME
    """))
    reg = bt_interp.Registry()
    assert reg.load_plugin(str(f)) == ["Even", "Same"]
    xml = ('<root BTCPP_format="4"><BehaviorTree ID="T">'
           '<Sequence><Same/><Even n="{n}"/></Sequence></BehaviorTree></root>')
    assert bt_interp.loads(xml.format(n=4), registry=reg).tick() is bt_interp.Status.SUCCESS
    assert bt_interp.loads(xml.format(n=3), registry=reg).tick() is bt_interp.Status.FAILURE


def test_old_names_import_nothing_at_start_up():
    """The old names cost no import: a module bt_interp's own start-up does not import (the SARIF
    writer, the linting in context) is not imported for its old name until it is asked for."""
    code = ("import sys, bt_interp; names = ('bt_interp.sarif', 'bt_interp.loading.sarif', "
            "'bt_interp.lint_context', 'bt_interp.loading.lint_context'); "
            "print([m for m in names if m in sys.modules]); import bt_interp.sarif; "
            "print([m for m in names if m in sys.modules])")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=PKG.parent)
    shown = r.stdout.splitlines()[:2]
    assert (r.returncode, shown) == (0, ["[]", "['bt_interp.sarif', 'bt_interp.loading.sarif']"]), r.stderr
'''


if __name__ == "__main__":
    sys.exit(main())
