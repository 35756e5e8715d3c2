"""Vehicle backends: the interface plugins use (`base`) and the built-in simulator (`sim`).

``--backend NAME`` names a `BackendFactory` registered in the entry-point group
``bt_interp.backends`` (`backend_names`, `backend_factory`): this package registers ``sim`` (what
``--sim`` flies), ``mavlink`` and ``null``, and an installed package registers its own the same
way.  `open_backend(options)` makes the run's backend; the runner knows no backend by name.

``--backend MODULE:FACTORY`` (`resolve_factory`) still takes a factory called as
``FACTORY(scenario: dict, seed: int)`` that returns a `Backend`.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any, Callable, Mapping

from ..core.errors import BTError, LoadError
from .base import (Backend, BackendFactory, Clock, Message, MESSAGE_KINDS, NullBackend, NullVehicle, Vehicle,
                   null_backend)

#: the entry-point group backends register in (``name = "package.module:FACTORY"``)
BACKEND_GROUP = "bt_interp.backends"
#: what this package registers in the group (pyproject.toml); also used by an install made before
#: the group existed (an editable install not reinstalled), so `--sim` flies there too
SHIPPED_BACKENDS = {
    "sim": "bt_interp.backends.sim.simulator:BACKEND",
    "mavlink": "bt_interp.backends.mavlink.vehicle:BACKEND",
    "null": "bt_interp.backends:NULL_BACKEND",
}

BUILTIN_FACTORIES = {
    "sim": "bt_interp.backends.sim:create",
    "null": "bt_interp.backends.base:null_backend",
}


def resolve_factory(spec: str) -> Callable[[Mapping[str, Any], int], Any]:
    """The factory named by `spec`: ``"sim"``, ``"null"``, ``"package.module:factory"`` or
    ``"path/to/file.py:factory"``.  Raises LoadError with a hint when it cannot be found."""
    spec = BUILTIN_FACTORIES.get(spec, spec)
    module_name, sep, attr = spec.partition(":")
    if not sep or not module_name or not attr:
        raise LoadError(f"backend '{spec}' is not of the form MODULE:FACTORY",
                        hint="e.g. --backend my_robot.bt_backend:create (or --sim for the simulator)",
                        code="bad-backend")
    try:
        if module_name.endswith(".py") or "/" in module_name:
            path = Path(module_name)
            if not path.is_file():
                raise LoadError(f"backend module file '{module_name}' not found", code="bad-backend")
            from ..core.pyfile import import_file, module_name as file_module_name
            module = import_file(path, file_module_name(path, "_bt_backend_"))
        else:
            module = importlib.import_module(module_name)
    except LoadError:
        raise
    except ImportError as exc:
        raise LoadError(f"cannot import backend module '{module_name}': {exc}",
                        hint="is it installed, or on PYTHONPATH?", code="bad-backend") from exc
    except (Exception, SystemExit) as exc:  # the backend's own code failed while importing
        from ..core.interrupts import is_stop, safe_str
        from ..core.pyfile import failure_location
        if is_stop(exc):
            raise
        raise LoadError(f"backend module '{module_name}' failed while importing: {type(exc).__name__}: "
                        f"{safe_str(exc)}", failure_location(exc),
                        hint="the error is in the backend's code, at the line shown", code="bad-backend") from None
    factory = getattr(module, attr, None)
    if factory is None or not callable(factory):
        names = [n for n in dir(module) if not n.startswith("_") and callable(getattr(module, n))]
        from ..core.errors import did_you_mean
        raise LoadError(f"backend module '{module_name}' has no callable '{attr}'",
                        hint=did_you_mean(attr, names) or "the factory takes (scenario: dict, seed: int)",
                        code="bad-backend")
    made: Callable[[Mapping[str, Any], int], Any] = factory
    return made


def create_backend(spec: str, scenario: Mapping[str, Any] | None = None, seed: int = 0) -> Any:
    """Resolve `spec` and call the factory with the scenario dict and seed."""
    return resolve_factory(spec)(dict(scenario or {}), seed)


def _registered() -> dict[str, Any]:
    """name -> entry point of every registered backend (the installed group's, first of a name wins)."""
    from ..core.entrypoints import EntryPoint, entry_points
    found: dict[str, Any] = {}
    for ep in entry_points(BACKEND_GROUP):
        found.setdefault(ep.name, ep)
    for name, value in SHIPPED_BACKENDS.items():
        found.setdefault(name, EntryPoint(name, value, BACKEND_GROUP))
    return found


def backend_names() -> list[str]:
    """The names ``--backend`` takes (entry points of `BACKEND_GROUP`), sorted."""
    return sorted(_registered())


def backend_factory(name: str) -> BackendFactory:
    """The registered backend `name`: a usage error with a did-you-mean for an unknown one, a
    LoadError naming the entry point for one that does not load."""
    found = _registered()
    ep = found.get(name)
    if ep is None:
        from ..core.errors import did_you_mean
        names = sorted(found)
        raise LoadError(f"unknown backend '{name}' (registered: {', '.join(names)})",
                        hint=(did_you_mean(name, names) or "a registered name") + ", or MODULE:FACTORY for a "
                        "factory of your own", code="usage")
    try:
        obj = ep.load()
    except Exception as exc:  # noqa: BLE001 - a broken third-party backend is that backend's error
        from ..core.interrupts import safe_str
        raise LoadError(f"backend '{name}' ({ep.value}) does not load: {type(exc).__name__}: {safe_str(exc)}",
                        hint=f"the entry point of group {BACKEND_GROUP} names a module:attribute that is not "
                             "there, or its module failed while importing", code="bad-backend") from None
    if isinstance(obj, BackendFactory):
        return obj
    if callable(obj):
        return BackendFactory(create=obj)
    raise LoadError(f"backend '{name}' ({ep.value}) is not a factory: {type(obj).__name__}",
                    hint="point the entry point at a BackendFactory or a function taking the run's options",
                    code="bad-backend")


def backend_of(options: Any) -> str | None:
    """The backend a run's options choose: ``"sim"`` for ``--sim``, else ``--backend``'s value."""
    return "sim" if options.sim else options.backend


def check_backend_options(backend: str | None, given: Mapping[str, str]) -> None:
    """A usage error when an option only some backend reads (`given`: RunOptions field -> the flag
    the user gave) goes with a backend that does not read it (`BackendFactory.options`)."""
    if not given:
        return
    chosen = backend_factory(backend) if backend and ":" not in backend else None
    stray = [f for f in given if chosen is None or f not in chosen.options]
    if not stray:
        return
    takers = []
    for name in backend_names():
        try:
            factory = backend_factory(name)
        except LoadError:
            continue
        if stray[0] in factory.options:
            takers.append((name, factory))
    if takers:
        factory = takers[0][1]
        flags = " and ".join("--" + f.replace("_", "-") for f in factory.options)
        message = (f"{flags} go{'es' if len(factory.options) == 1 else ''} with --backend "
                   + " or ".join(name for name, _ in takers))
    else:
        message = f"{given[stray[0]]} is read by no registered backend"
    raise LoadError(message, code="usage")


def scenario_for(options: Any, default: str | None = None) -> Any:
    """The run's scenario: `options.scenario_data` (a campaign's variation), the file or shipped
    name `options.scenario` (`default` when none is given), or None."""
    if options.scenario_data is not None:
        return options.scenario_data
    name = options.scenario or default
    if not name:
        return None
    from .sim.scenario import load_scenario
    return load_scenario(name, include_roots=options.include_roots)


def scenario_dict(scenario: Any) -> dict[str, Any]:
    """`scenario` (a `Scenario`, a dict or None) as a plain dict."""
    from .sim.scenario import Scenario
    if isinstance(scenario, Scenario):
        return scenario.as_dict()
    return dict(scenario or {})


def _legacy(spec: str) -> BackendFactory:
    """``--backend MODULE:FACTORY``: FACTORY(scenario dict, seed), shaped like the simulator."""
    made = resolve_factory(spec)

    def create(options: Any) -> Any:
        if options.mission:   # read (a bad file is an error) though such a factory takes no mission
            from .mission_file import load_mission
            load_mission(options.mission)
        return made(scenario_dict(scenario_for(options)), options.seed or 0)
    return BackendFactory(create=create)


def open_backend(options: Any) -> Any:
    """The backend the run's options choose (`backend_of`), made by its factory; None for none."""
    name = backend_of(options)
    if not name:
        return None
    factory = _legacy(name) if ":" in name else backend_factory(name)
    try:
        return factory.create(options)
    except BTError:
        raise
    except Exception as exc:  # the backend's own code failed: its error, located, not a traceback
        from ..core.interrupts import safe_str
        from ..core.pyfile import failure_location
        raise LoadError(f"backend '{name}' failed while starting: {type(exc).__name__}: {safe_str(exc)}",
                        failure_location(exc), hint="the error is in the backend's code, at the line shown",
                        code="bad-backend") from None


def _null_from_options(options: Any) -> NullBackend:
    return null_backend(scenario_dict(scenario_for(options)), options.seed or 0)


#: ``--backend null``: a healthy vehicle that never moves (`NullBackend`)
NULL_BACKEND = BackendFactory(create=_null_from_options, description="a vehicle that never moves")


__all__ = ["Vehicle", "Clock", "Backend", "BackendFactory", "Message", "MESSAGE_KINDS", "NullVehicle", "NullBackend",
           "null_backend", "resolve_factory", "create_backend", "BUILTIN_FACTORIES", "BACKEND_GROUP", "backend_names",
           "backend_factory", "backend_of", "check_backend_options", "open_backend", "scenario_for", "scenario_dict",
           "NULL_BACKEND"]
