"""Vehicle backends: the interface plugins use (`base`) and the built-in simulator (`sim`).

`resolve_factory("MODULE:FACTORY")` finds a backend factory for ``--backend``;
``"sim"`` names the built-in simulator.  A factory is called as
``FACTORY(scenario: dict, seed: int)`` and returns a `Backend`.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any, Callable, Mapping

from ..errors import LoadError
from .base import (Backend, Clock, Message, MESSAGE_KINDS, NullBackend, NullVehicle, Vehicle,
                   null_backend)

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
            from ..pyfile import import_file, module_name as file_module_name
            module = import_file(path, file_module_name(path, "_bt_backend_"))
        else:
            module = importlib.import_module(module_name)
    except LoadError:
        raise
    except ImportError as exc:
        raise LoadError(f"cannot import backend module '{module_name}': {exc}",
                        hint="is it installed, or on PYTHONPATH?", code="bad-backend") from exc
    except (Exception, SystemExit) as exc:  # the backend's own code failed while importing
        from ..interrupts import is_stop, safe_str
        from ..pyfile import failure_location
        if is_stop(exc):
            raise
        raise LoadError(f"backend module '{module_name}' failed while importing: {type(exc).__name__}: "
                        f"{safe_str(exc)}", failure_location(exc),
                        hint="the error is in the backend's code, at the line shown", code="bad-backend") from None
    factory = getattr(module, attr, None)
    if factory is None or not callable(factory):
        names = [n for n in dir(module) if not n.startswith("_") and callable(getattr(module, n))]
        from ..errors import did_you_mean
        raise LoadError(f"backend module '{module_name}' has no callable '{attr}'",
                        hint=did_you_mean(attr, names) or "the factory takes (scenario: dict, seed: int)",
                        code="bad-backend")
    return factory


def create_backend(spec: str, scenario: Mapping[str, Any] | None = None, seed: int = 0) -> Any:
    """Resolve `spec` and call the factory with the scenario dict and seed."""
    return resolve_factory(spec)(dict(scenario or {}), seed)


__all__ = ["Vehicle", "Clock", "Backend", "Message", "MESSAGE_KINDS", "NullVehicle", "NullBackend",
           "null_backend", "resolve_factory", "create_backend", "BUILTIN_FACTORIES"]
