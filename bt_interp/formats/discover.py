"""Which files are trees: `btrun validate DIR` and the pre-commit hook decide by content.

A repository holds many XML and YAML files that are not behaviour trees (`.pre-commit-config.yaml`,
CI workflows, campaign plans, scenarios, launch files).  Feeding them to the tree checks reports
them as broken trees, so each candidate is opened and classified:

- XML (`.xml`, `.btproj`, `.groot`, `.bt`: `formats.XML_EXTENSIONS`): a tree when its root element is `<root>`.  A file that does not parse is
  a tree when its text has a `<root` or `<BehaviorTree` tag, so a half-edited tree is still
  reported (with its parse error), not silently skipped.
- YAML (`.yaml`, `.yml`): a tree when it is a mapping with one of the tree format's top-level keys
  that only a tree has (`btcpp_format`, `main_tree`, `trees`).  A file that does not parse is a
  tree when one of those keys starts a line.

Only the files found by walking a folder are classified so.  A file named on the command line is
always judged as a tree (a file that is not one is an error, located, never "skipped"), unless
`skip_non_trees=True` (`btrun validate --skip-non-trees`, what the pre-commit hook passes: it
offers every XML/YAML file of a commit) asks for the same classification as in a folder.

Walking a folder does not descend into hidden folders (`.git`, `.github`, `.venv`...), virtual
environments, `__pycache__` or `node_modules`; `--exclude GLOB` (matched against the path as given
and against each trailing part of it) skips the rest.  A folder is a virtual environment only when
it looks like one: a `pyvenv.cfg` with a `home =` line, or a `conda-meta/` folder, AND a Python
interpreter in its `bin/` or `Scripts/` (or, for conda on Windows, at its top).  A marker file alone
(an empty `trees/pyvenv.cfg`) hides nothing.  Every folder not walked is listed in
`Discovery.skipped` (with a trailing `/`), and `btrun validate` names them in its summary.
"""

from __future__ import annotations

import fnmatch
import os
import re
import stat
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Iterator

from ..core import confine

from . import TREE_EXTENSIONS as TREE_SUFFIXES  # noqa: E402 - the one suffix table
from . import XML_EXTENSIONS as XML_SUFFIXES  # noqa: E402
from . import YAML_EXTENSIONS as YAML_SUFFIXES  # noqa: E402,F401

#: top-level keys only a YAML tree file has (docs/yaml-format.md)
YAML_TREE_KEYS = ("btcpp_format", "main_tree", "trees")

_SKIP_DIRS = ("__pycache__", "node_modules")
_XML_ROOT = re.compile(rb"<\s*(?:[A-Za-z_][\w.-]*:)?([A-Za-z_][\w.-]*)")
_XML_TREE_TEXT = re.compile(rb"<\s*(root|BehaviorTree)\b")
_YAML_TREE_TEXT = re.compile(r"^(" + "|".join(YAML_TREE_KEYS) + r")\s*:", re.MULTILINE)


@dataclass
class Discovery:
    """The outcome of looking through the given paths."""

    trees: list[str] = field(default_factory=list)
    #: (path, why it is not checked)
    skipped: list[tuple[str, str]] = field(default_factory=list)


def tree_kind(path: str | Path) -> str | None:
    """Why `path` is not a tree (a short reason), or None when it is one."""
    from .limits import MAX_FILE_BYTES

    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in TREE_SUFFIXES:
        return f"not a tree file type ({suffix or 'no extension'})"
    try:
        st = p.stat()
        if not stat.S_ISREG(st.st_mode):
            return None  # a FIFO or device is never opened here: the reader refuses it, located
        size = st.st_size
        with open(p, "rb") as fh:
            data = fh.read(_HEAD if size > MAX_FILE_BYTES else size + 1)
    except OSError as exc:
        return None if p.exists() else f"cannot read it: {exc.strerror or exc}"
    if size > MAX_FILE_BYTES:
        # too large to be read as a tree: decided by its start; a tree is reported as too large
        looks = _XML_TREE_TEXT.search(data) if suffix in XML_SUFFIXES else \
            _YAML_TREE_TEXT.search(data.decode("utf-8", errors="replace"))
        return None if looks else f"{size / 1e6:.0f} MB, and its start is not a tree's"
    if suffix in XML_SUFFIXES:
        return _xml_reason(data)
    return _yaml_reason(data)


#: how much of an over-large file is looked at
_HEAD = 64 * 1024


def _xml_reason(data: bytes) -> str | None:
    from . import _XML_TREE
    if _XML_TREE.match(data):
        # the first element (after the declaration, comments and DOCTYPE) is <root>: a tree
        # whether or not the rest is well formed (the reader then says where it breaks), so there
        # is no need to parse it here (importing lxml alone costs a short `btrun validate` ~10 ms)
        return None
    from lxml import etree

    try:
        parser = etree.XMLParser(resolve_entities=False, no_network=True, huge_tree=False, recover=False)
        root = etree.fromstring(data, parser)
    except etree.XMLSyntaxError:
        return None if _XML_TREE_TEXT.search(data) else "XML that is neither well formed nor a tree"
    except ValueError:  # e.g. an encoding declaration lxml refuses on bytes: let the reader say so
        return None
    tag = etree.QName(root).localname if isinstance(root.tag, str) else ""
    return None if tag == "root" else f"XML whose root is <{tag}>, not <root>"


def _top_level_keys(text: str) -> list[str] | None:
    """The top-level mapping keys of each YAML document, read from the event stream (nothing is
    constructed, nothing recurses: deep nesting or tags cannot hurt); None when it is not a mapping."""
    import yaml

    keys: list[str] = []
    depth = 0
    mapping_doc = False
    in_map = expect_key = False
    # libyaml's parser where PyYAML has it: the pure-Python scanner takes seconds (quadratic) on a
    # 10 KB line of nested flow collections, and folders are full of files nobody vetted
    for ev in yaml.parse(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader)):
        if isinstance(ev, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
            if depth == 0:
                in_map = isinstance(ev, yaml.MappingStartEvent)  # this document's top level
                mapping_doc = mapping_doc or in_map
                expect_key = in_map
            elif depth == 1 and in_map:
                expect_key = True  # this collection was a value; the next depth-1 scalar is a key
            depth += 1
        elif isinstance(ev, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
            depth -= 1
        elif isinstance(ev, (yaml.ScalarEvent, yaml.AliasEvent)) and depth == 1 and in_map:
            if expect_key and isinstance(ev, yaml.ScalarEvent):
                keys.append(ev.value)
                if ev.value in YAML_TREE_KEYS:
                    return keys
            expect_key = not expect_key
    return keys if mapping_doc else None


def _yaml_reason(data: bytes) -> str | None:
    import yaml

    text = data.decode("utf-8", errors="replace")
    try:
        keys = _top_level_keys(text)
    except yaml.YAMLError:
        return None if _YAML_TREE_TEXT.search(text) else "YAML that does not parse and has no tree keys"
    if keys is None:
        return "YAML that is not a mapping"
    if any(k in YAML_TREE_KEYS for k in keys):
        return None
    return "YAML without the tree keys (" + "/".join(YAML_TREE_KEYS) + "); top-level keys: " + \
        ", ".join(sorted(keys)[:4])


def _excluded(path: Path, excludes: Iterable[str]) -> bool:
    text = path.as_posix()
    parts = path.parts
    tails = ["/".join(parts[i:]) for i in range(len(parts))]
    for pattern in excludes:
        pat = pattern.rstrip("/")
        if fnmatch.fnmatch(text, pat) or any(fnmatch.fnmatch(t, pat) for t in tails):
            return True
    return False


def skip_dir(d: Path) -> str | None:
    """Why a folder is not walked into, or None."""
    name = d.name
    if name.startswith(".") and name not in (".", ".."):
        return "hidden folder"
    if name in _SKIP_DIRS:
        return f"{name} folder"
    if looks_like_venv(d):
        return "virtual environment"
    return None


#: how much of a pyvenv.cfg is read to find its `home =` line
_CFG_HEAD = 64 * 1024
_HOME_LINE = re.compile(r"(?m)^[ \t]*home[ \t]*=")


def _has_python(d: Path) -> bool:
    candidates = (d / "bin" / "python", d / "bin" / "python3", d / "Scripts" / "python.exe",
                  d / "python.exe")
    return any(os.path.lexists(c) and not os.path.isdir(c) for c in candidates)


def looks_like_venv(d: Path) -> bool:
    """Is folder `d` a virtual environment: a `pyvenv.cfg` with a `home =` line (what `venv` and
    `virtualenv` write) or a `conda-meta/` folder, and a Python interpreter where it puts one?"""
    marker = False
    cfg = d / "pyvenv.cfg"
    try:
        if cfg.is_file():
            with open(cfg, "rb") as fh:
                marker = _HOME_LINE.search(fh.read(_CFG_HEAD).decode("utf-8", "replace")) is not None
    except OSError:
        marker = False
    if not marker:
        marker = (d / "conda-meta").is_dir()
    return marker and _has_python(d)


def _walk(root: Path, excludes: tuple[str, ...], skipped: list[tuple[str, str]]) -> Iterator[Path]:
    for dirpath, dirnames, filenames in os.walk(root):
        here = Path(dirpath)
        keep = []
        for d in sorted(dirnames):
            sub = here / d
            why = skip_dir(sub) or ("excluded" if _excluded(sub, excludes) else None)
            if why:
                skipped.append((str(sub) + "/", why))
            else:
                keep.append(d)
        dirnames[:] = keep
        for f in sorted(filenames):
            yield here / f


def discover(paths: Iterable[str | Path], excludes: Iterable[str] = (), *,
             skip_non_trees: bool = False) -> Discovery:
    """Classify every file under `paths`: folders are walked and their files classified by
    content; a file named in `paths` is a tree to judge (unless excluded), or, with
    `skip_non_trees`, classified by content as well."""
    excl = tuple(excludes)
    out = Discovery()
    seen: set[str] = set()
    for given in paths:
        path = Path(given)
        files: Iterable[Path] = _walk(path, excl, out.skipped) if path.is_dir() else (path,)
        walked = path.is_dir()
        for f in files:
            if walked and f.suffix.lower() not in TREE_SUFFIXES:
                continue  # a folder's other files are not candidates at all; listing them is noise
            if str(f) in seen:
                continue  # named twice (a folder and a file in it)
            seen.add(str(f))
            if _excluded(f, excl):
                out.skipped.append((str(f), "excluded"))
                continue
            if walked and not confine.inside(os.path.realpath(f), (os.path.realpath(path),)):
                out.trees.append(str(f))  # a symlink out of the folder: not read here, refused by the reader
                continue
            why = tree_kind(f) if walked or skip_non_trees else None
            if why is None:
                out.trees.append(str(f))
            else:
                out.skipped.append((str(f), why))
    return out


__all__ = ["Discovery", "discover", "tree_kind", "skip_dir", "looks_like_venv", "TREE_SUFFIXES", "YAML_TREE_KEYS"]
