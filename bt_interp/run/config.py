"""Project settings for btrun: `[tool.btrun]` in `pyproject.toml`, or a `btrun.toml`.

So that CI and the pre-commit hook need no long command line::

    [tool.btrun]                       # in btrun.toml: the same keys at top level
    plugins = ["my_nodes.py"]          # --plugin
    models = ["palettes/nav2.xml"]     # --models
    include_roots = ["trees"]          # more include roots, as --include-root (bt_interp.core.confine)
    exclude = ["build/*"]              # --exclude
    warnings_as_errors = true          # --warnings-as-errors
    default_plugins = true             # false: --no-default-plugins
    safety = true                      # --safety: also run the safety lints
    lint_disable = ["S105"]            # --lint-disable: safety-lint rules not to report
    scenarios = ["sims"]               # more folders --scenario NAME looks in (bt_interp.run.project)
    campaigns = ["plans"]              # more folders --plan NAME looks in

`btrun run` and `btrun campaign` read `plugins`, `default_plugins`, `scenarios` and `campaigns`
(their own flags override them; `--no-config` ignores the file); `validate` reads all but the last two.

Found by walking up from the current folder to the first folder that has a `btrun.toml` or a
`pyproject.toml` with a `[tool.btrun]` table (a `btrun.toml` wins when a folder has both); the
walk stops at a repository root (`.git`).  Paths in the file are relative to its folder.  A flag
given on the command line overrides the key (a repeated flag replaces the whole list).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..core.errors import Diagnostic, LoadError, did_you_mean
from ..core.model import SourceLoc


def _tomllib() -> Any:
    """The TOML reader, imported when a settings file is read (a run with none does not pay it)."""
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover - Python 3.10
        import tomli as tomllib  # type: ignore[import-not-found, unused-ignore]
    return tomllib

#: key -> (type name, is a list of paths)
KEYS: dict[str, tuple[type, bool]] = {
    "plugins": (list, False),
    "models": (list, True),
    "include_roots": (list, True),
    "exclude": (list, False),
    "warnings_as_errors": (bool, False),
    "default_plugins": (bool, False),
    "safety": (bool, False),
    "lint_disable": (list, False),
    "scenarios": (list, True),
    "campaigns": (list, True),
}


@dataclass
class Settings:
    """The resolved settings of one command: each value and where it came from."""

    plugins: list[str] = field(default_factory=list)
    models: list[str] = field(default_factory=list)
    include_roots: list[str] = field(default_factory=list)
    exclude: list[str] = field(default_factory=list)
    warnings_as_errors: bool = False
    default_plugins: bool = True
    safety: bool = False
    lint_disable: list[str] = field(default_factory=list)
    scenarios: list[str] = field(default_factory=list)
    campaigns: list[str] = field(default_factory=list)
    #: the file the settings were read from, None when none was found
    file: str | None = None
    #: key -> "default", "<file>" or "command line"
    origin: dict[str, str] = field(default_factory=dict)

    def override(self, key: str, value: Any) -> None:
        """A command-line value; None or an empty tuple means "not given"."""
        if value is None or (isinstance(value, (tuple, list)) and not value):
            return
        setattr(self, key, list(value) if isinstance(value, (tuple, list)) else value)
        self.origin[key] = "command line"

    def as_dict(self) -> dict[str, Any]:
        return {"file": self.file, **{k: getattr(self, k) for k in KEYS},
                "origin": {k: self.origin.get(k, "default") for k in KEYS}}

    def format(self) -> str:
        import json
        lines = [f"# settings from {self.file}" if self.file else
                 "# no btrun.toml or [tool.btrun] found; defaults and command line"]
        for k in KEYS:
            v = getattr(self, k)
            shown = ("true" if v else "false") if isinstance(v, bool) else "[" + ", ".join(json.dumps(x) for x in v) + "]"
            lines.append(f"{k} = {shown}".ljust(48) + f"# {self.origin.get(k, 'default')}")
        return "\n".join(lines) + "\n"


def find_config(start: str | Path | None = None) -> tuple[Path, str] | None:
    """(file, table) of the nearest settings: ("btrun.toml", "") or ("pyproject.toml", "tool.btrun")."""
    here = Path(start or Path.cwd()).resolve()
    for d in (here, *here.parents):
        own = d / "btrun.toml"
        if own.is_file():
            return own, ""
        py = d / "pyproject.toml"
        if py.is_file() and _table(py, "tool.btrun") is not None:
            return py, "tool.btrun"
        if (d / ".git").exists():
            return None
    return None


def _table(path: Path, dotted: str) -> dict[str, Any] | None:
    data: Any = _read(path)
    for part in dotted.split(".") if dotted else ():
        data = data.get(part) if isinstance(data, dict) else None
        if data is None:
            return None
    return data if isinstance(data, dict) else None


def _text(path: Path) -> str:
    """The settings file's text: a regular UTF-8 file of at most 1 MiB (it comes with the
    repository being checked, so it is outside input like the trees)."""
    from ..core.confine import read_text
    return read_text(path, "settings file")


def _read(path: Path) -> dict[str, Any]:
    text = _text(path)
    tomllib = _tomllib()
    try:
        return dict(tomllib.loads(text))
    except ValueError as exc:
        if not isinstance(exc, tomllib.TOMLDecodeError):  # an int over Python's 4,300-digit limit
            from ..formats.yamlloc import huge_int_diagnostic
            raise LoadError([huge_int_diagnostic(text, path, None, exc)]) from None
        line, col = _toml_pos(str(exc), text)
        raise LoadError(f"{path.name} is not valid TOML: {exc}", SourceLoc(str(path), line, col),
                        code="config") from None


def _toml_pos(msg: str, text: str) -> tuple[int, int]:
    import re
    m = re.search(r"line (\d+), column (\d+)", msg)
    if m:
        return int(m.group(1)), int(m.group(2))
    lines = text.splitlines() or [""]
    return len(lines), len(lines[-1]) + 1  # "at end of document"


def _key_line(path: Path, key: str) -> int:
    for i, line in enumerate(_text(path).splitlines(), 1):
        if line.strip().startswith((key + " ", key + "=")):
            return i
    return 1


def load_settings(config: str | Path | None = None, *, use_config: bool = True,
                  start: str | Path | None = None) -> Settings:
    """The settings from `config` (a btrun.toml or pyproject.toml), else the nearest found one."""
    s = Settings()
    if not use_config:
        return s
    if config is not None:
        path = Path(config)
        if not path.is_file():
            raise LoadError(f"config file '{config}' not found", code="file-not-found")
        table = "tool.btrun" if path.name == "pyproject.toml" else ""
        found: tuple[Path, str] | None = (path, table)
    else:
        found = find_config(start)
    if found is None:
        return s
    path, table = found
    data = _table(path, table) or {}
    diags = []
    for key, value in data.items():
        norm = key.replace("-", "_")
        if norm not in KEYS:
            hint = did_you_mean(norm, KEYS) or "known keys: " + ", ".join(KEYS)
            diags.append(Diagnostic(f"unknown key '{key}' in {'[' + table + ']' if table else path.name}",
                                    SourceLoc(str(path), _key_line(path, key), 1), hint=hint, code="config"))
            continue
        kind, is_path = KEYS[norm]
        if kind is list and isinstance(value, str):
            value = [value]
        if kind is list and not (isinstance(value, list) and all(isinstance(x, str) for x in value)):
            diags.append(Diagnostic(f"'{key}' must be a list of strings", SourceLoc(str(path), _key_line(path, key), 1),
                                    code="config"))
            continue
        if kind is bool and not isinstance(value, bool):
            diags.append(Diagnostic(f"'{key}' must be true or false", SourceLoc(str(path), _key_line(path, key), 1),
                                    code="config"))
            continue
        if is_path:
            value = [str(path.parent / v) if not Path(v).is_absolute() else v for v in value]
        elif norm == "plugins":
            # a plugin is a module name or a path; a path is relative to the config file
            value = [str(path.parent / v) if v.endswith(".py") and not Path(v).is_absolute() else v for v in value]
        setattr(s, norm, value)
        s.origin[norm] = str(path)
    if diags:
        raise LoadError(diags)
    s.file = str(path)
    return s


__all__ = ["Settings", "load_settings", "find_config", "KEYS"]
