"""The project a command runs in: its own scenarios and campaign plans, found by name.

`btrun TREE --scenario NAME` and `btrun campaign TREE --plan NAME` look a bare name up in the
project first, then among the shipped files:

1. each folder of the `scenarios` (or `campaigns`) key of the settings (`[tool.btrun]` in
   `pyproject.toml`, or `btrun.toml`; paths relative to that file);
2. a `scenarios/` (or `campaigns/`) folder next to the tree file, or next to one of the tree's
   parent folders, up to the project's root: the first folder that holds `.git`, `btrun.toml` or
   `pyproject.toml`, and at most `MAX_LEVELS` folders up (so `trees/auv/dive.xml` in a folder made
   by `btrun examples` finds that folder's `scenarios/`);
3. the shipped ones (`bt_interp.core.resources.data_dir`).

A name that is found nowhere is an error naming the folders searched, with a did-you-mean over
every name they hold.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from ..core.errors import LoadError, did_you_mean

#: how many folders above the tree's own a project's scenarios/ or campaigns/ may be
MAX_LEVELS = 4

_ROOT_MARKERS = (".git", "btrun.toml", "pyproject.toml")
_WHAT = {"scenarios": "scenario", "campaigns": "campaign plan"}


def is_name(ref: str) -> bool:
    """A bare name (`leak`, `mysurvey`), not a path (`scenarios/leak.yaml`, `x.yaml`)."""
    return bool(ref) and "/" not in ref and "\\" not in ref and Path(ref).suffix not in (".yaml", ".yml") \
        and ref not in (".", "..")


def search_dirs(kind: str, near: str | Path | None, configured: Sequence[str] = ()) -> list[Path]:
    """The project's folders of `kind` ("scenarios" or "campaigns"), in lookup order (shipped not
    included): the configured ones, then `kind/` next to `near` (a file) and its parents up to the
    project root."""
    out: list[Path] = [Path(d) for d in configured if Path(d).is_dir()]
    if near is not None:
        here = Path(near).resolve().parent
        for level, d in enumerate((here, *here.parents)):
            if level > MAX_LEVELS:
                break
            cand = d / kind
            if cand.is_dir():
                out.append(cand)
            if any((d / m).exists() for m in _ROOT_MARKERS):
                break
    seen: set[Path] = set()
    unique = []
    for d in out:
        r = d.resolve()
        if r not in seen:
            seen.add(r)
            unique.append(d)
    return unique


def _names(d: Path) -> list[str]:
    try:
        return sorted(p.stem for p in d.glob("*.yaml") if p.is_file())
    except OSError:
        return []


def resolve(kind: str, ref: str, near: str | Path | None, configured: Sequence[str] = ()) -> str:
    """`ref` as the command should load it: a path when a project folder has `ref.yaml` (or .yml),
    `ref` unchanged when it is a path or a shipped name.  Raises LoadError for a bare name found
    nowhere (the hint names the near matches and where they were looked for)."""
    if not is_name(ref) or Path(ref).is_file():
        return ref
    dirs = search_dirs(kind, near, configured)
    for d in dirs:
        for suffix in (".yaml", ".yml"):
            cand = d / f"{ref}{suffix}"
            if cand.is_file():
                from ..core.errors import shown_path
                return shown_path(str(cand))
    from ..core.resources import data_dir
    shipped = data_dir(kind)
    if (shipped / f"{ref}.yaml").is_file():
        return ref
    from ..core.errors import shown_path
    own = list(dict.fromkeys(n for d in dirs for n in _names(d)))
    ship = [n for n in _names(shipped) if n not in own]
    hint = did_you_mean(ref, own + ship)
    if dirs:
        listing = f"{', '.join(shown_path(str(d)) + '/' for d in dirs)} has {', '.join(own) or 'none'}; " \
            f"shipped{' besides' if own else ''}: {', '.join(ship) or 'none'}"
    else:
        listing = f"no {kind}/ folder next to the tree or in the settings; shipped: {', '.join(ship)}"
    raise LoadError(f"unknown {_WHAT[kind]} '{ref}'", hint=f"{hint} ({listing})" if hint else listing,
                    code="unknown-scenario" if kind == "scenarios" else "file-not-found")


def project_options(tree: str, plugins: Sequence[str], no_default_plugins: bool, scenario: str | None, *,
                    use_config: bool = True, plan: str | None = None) -> tuple[tuple[str, ...], bool, str | None]:
    """`btrun run` / `campaign`'s plugins, `--no-default-plugins` and scenario (or, with `plan`,
    plan) once the project's settings are applied: the flags win over `plugins` and
    `default_plugins`, and a bare scenario or plan name is looked up in the project first."""
    from .config import load_settings
    settings = load_settings(None, use_config=use_config)
    settings.override("plugins", tuple(plugins))
    settings.override("default_plugins", False if no_default_plugins else None)
    ref = plan if plan is not None else scenario
    if ref is not None:
        kind = "campaigns" if plan is not None else "scenarios"
        ref = resolve(kind, ref, tree, settings.campaigns if plan is not None else settings.scenarios)
    return tuple(settings.plugins), not settings.default_plugins, ref


__all__ = ["MAX_LEVELS", "is_name", "search_dirs", "resolve", "project_options"]
