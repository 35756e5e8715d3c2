"""The registry: node IDs -> built-in node classes and plugin callables.

Registering is explicit (as in pluggy): a fresh `Registry()` holds the
built-ins only, and importing a plugin module changes no global state.  A
plugin module either

* defines `register(registry)` and registers its callables there, or
* marks module-level functions with `bt_interp.action("ID")` /
  `bt_interp.condition("ID")` (which only *mark*), and `registry.load_plugin(module)`
  registers every marked function.

Installed packages can expose plugin modules through the entry-point group
`bt_interp.plugins` (`registry.load_entry_points()`).

A plugin's ports are its signature: see `bt_interp.nodes.ports`.  Reserved parameter
names receive context instead of ports: `vehicle` (the backend), `blackboard`
(the node's Blackboard), `clock` (the tree's clock) and `node` (the runtime node:
`.name`, `.path`, `.id`, `.input(port)`, `.output(port, value)`).
"""

from __future__ import annotations

import importlib
import inspect
import re
import sys
import typing
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any, Callable, Iterator, Sequence, TypeVar

from ..core.errors import RegistrationError, did_you_mean
from ..nodes.ports import REQUIRED, InOut, Output, PortInfo, type_name

if TYPE_CHECKING:  # pragma: no cover
    from ..core.mission import MissionHookFactory
    from ..core.model import SourceLoc
    from ..nodes.base import Node

#: a decorated plugin function keeps its own type
F = TypeVar("F", bound=Callable[..., Any])

RESERVED_PARAMS = ("vehicle", "blackboard", "clock", "node")
_NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
MARK_ATTR = "__bt_node__"


@dataclass
class NodeType:
    """What the registry knows about one node ID."""

    id: str
    kind: str  # "Action" | "Condition" | "Control" | "Decorator" | "SubTree"
    ports: dict[str, PortInfo] = field(default_factory=dict)
    min_children: int = 0
    max_children: int | None = 0
    description: str = ""
    builtin: bool = False
    cls: "type[Node] | None" = None  # the runtime class (built-ins, custom node classes)
    fn: Callable[..., Any] | None = None  # the plugin callable
    is_generator: bool = False
    context_params: tuple[str, ...] = ()
    param_order: tuple[str, ...] = ()
    source: str = ""
    #: a safety check (a condition whose failure must stop the mission): `btrun validate --safety`
    safety: bool = False
    #: `btrun verify` contracts (bt_interp.verify): the blackboard entry an abort latch lives in (an
    #: action that sets it True when ticked; a condition that returns FAILURE once it is True, else SUCCESS), the
    #: action an abort must reach (surfacing), and the statuses an action can return ("RUNNING" alone:
    #: it never finishes); empty: what its kind allows
    latch: str = ""
    abort_goal: bool = False
    outcomes: tuple[str, ...] = ()
    #: "" (an action sets the latch whenever ticked; a condition is exactly "not latched") or "may" (an
    #: action may latch when ticked, then returns only `latched_outcomes`; a condition fails once latched)
    latch_mode: str = ""
    latched_outcomes: tuple[str, ...] = ()

    @property
    def children_text(self) -> str:
        lo, hi = self.min_children, self.max_children
        if hi is None:
            return f"at least {lo} child" + ("ren" if lo != 1 else "")
        if lo == hi:
            return f"exactly {lo} child" + ("ren" if lo != 1 else "")
        return f"{lo} to {hi} children"


def _same_callable(a: Callable[..., Any] | None, b: Callable[..., Any]) -> bool:
    """The same plugin function loaded twice (by entry point and by path): same file, same name."""
    if a is None:
        return False
    if a is b:
        return True
    try:
        ca, cb = getattr(a, "__code__", None), getattr(b, "__code__", None)
        return (ca is not None and cb is not None and inspect.getsourcefile(a) == inspect.getsourcefile(b)
                and a.__qualname__ == b.__qualname__ and ca.co_firstlineno == cb.co_firstlineno)
    except TypeError:
        return False


def _source_of(fn: Callable[..., Any]) -> str:
    mod = getattr(fn, "__module__", "?")
    return f"{mod}:{getattr(fn, '__qualname__', getattr(fn, '__name__', '?'))}"


def _ports_from_signature(node_id: str, fn: Callable[..., Any], kind: str) -> tuple[dict[str, PortInfo], tuple[Any, ...], tuple[Any, ...]]:
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError) as exc:
        raise RegistrationError(f"cannot read the signature of {fn!r} for node '{node_id}': {exc}")
    try:
        hints = typing.get_type_hints(fn)
    except Exception:  # noqa: BLE001 - an unresolvable forward reference: resolve each one alone
        hints = {}
        for k, p in sig.parameters.items():
            a = p.annotation
            if a is inspect.Parameter.empty:
                continue
            if isinstance(a, str):
                try:
                    a = eval(a, dict(getattr(fn, "__globals__", {})), {})  # as typing.get_type_hints does
                except Exception:  # noqa: BLE001 - stays a string: refused as unresolvable below
                    pass
            hints[k] = a
    ports: dict[str, PortInfo] = {}
    context: list[str] = []
    order: list[str] = []
    for name, p in sig.parameters.items():
        if p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
            raise RegistrationError(
                f"node '{node_id}': {_source_of(fn)}{sig} takes *{name}; ports must be named parameters",
                hint="declare each port as its own parameter, e.g. def go_to(vehicle, depth: float)")
        order.append(name)
        if name in RESERVED_PARAMS:
            context.append(name)
            continue
        ann = hints.get(name)
        direction = "input"
        tp = ann
        origin = typing.get_origin(ann)
        if origin is Output or origin is InOut:
            direction = "output" if origin is Output else "inout"
            args = typing.get_args(ann)
            tp = args[0] if args else None
        elif ann is Output or ann is InOut:
            direction = "output" if ann is Output else "inout"
            tp = None
        if direction != "output":
            _check_port_type(node_id, fn, name, tp)
        doc = ""
        ports[name] = PortInfo(name=name, direction=direction, type=tp,
                               default=p.default if p.default is not inspect.Parameter.empty else REQUIRED,
                               description=doc)
    return ports, tuple(context), tuple(order)


#: annotations that look like types but that no port value converts to
_NOT_PORT_TYPES = (dict, set, frozenset, bytes, bytearray, complex, object, type)


def _port_type_problem(tp: Any) -> str | None:
    """Why `tp` cannot be an input port's type (None: it can)."""
    import enum
    if tp is None or tp is Any or tp in (str, int, float, bool):
        return None
    origin = typing.get_origin(tp)
    if origin in (list, tuple):
        args = [a for a in typing.get_args(tp) if a is not Ellipsis]
        if len(args) > 1 and origin is list:
            return "a list takes one element type"
        for a in args:
            why = _port_type_problem(a)
            if why is not None:
                return why
            if typing.get_origin(a) in (list, tuple):
                return "a port holds a flat ';'-separated list, not a list of lists"
        return None
    if tp in (list, tuple):
        return None
    if origin is not None:
        return f"'{str(tp).replace('typing.', '')}' is not a type a port value converts to"
    if isinstance(tp, str):
        return (f"its annotation '{tp}' names nothing the plugin's module defines (a class defined inside "
                "a function cannot be seen from the annotation)")
    if isinstance(tp, type):
        if issubclass(tp, enum.Enum):
            return None
        if tp in _NOT_PORT_TYPES or getattr(tp, "__module__", None) == "builtins":
            return f"'{tp.__name__}' is not a type a port value converts to"
        return None                    # a class of the plugin's own, constructed from the string
    return f"{tp!r} is not a type"


def _check_port_type(node_id: str, fn: Callable[..., Any], name: str, tp: Any) -> None:
    why = _port_type_problem(tp)
    if why is not None:
        raise RegistrationError(
            f"node '{node_id}' ({_source_of(fn)}): port '{name}': {why}",
            _fn_loc(fn), hint="annotate with int, float, bool, str, list[T], an Enum, a class built from the "
                              "port's string, Output[T]/InOut[T], or nothing (any value)", code="port-type")


def _fn_loc(fn: Callable[..., Any]) -> "SourceLoc | None":
    from ..core.model import SourceLoc
    code = getattr(fn, "__code__", None)
    return SourceLoc(code.co_filename, code.co_firstlineno, 1) if code is not None else None


class Registry:
    """Node IDs -> node types. `Registry()` already holds every BT.CPP built-in."""

    def __init__(self, *, builtins: bool = True):
        self._types: dict[str, NodeType] = {}
        self.plugins_loaded: list[str] = []
        self.entry_point_errors: list[tuple[str, str]] = []
        #: installed plugins left out because a plugin of the same name was given
        #: (`load_entry_points(replaced_by=...)`): (entry-point name, its module, the plugin given)
        self.replaced_defaults: list[tuple[str, str, str]] = []
        #: the mission hooks plugins declared (`register_mission_hook`), in declaration order
        self._mission_hooks: dict[str, MissionHookFactory] = {}
        if builtins:
            from ..nodes import BUILTIN_CLASSES
            for cls in BUILTIN_CLASSES:
                self.register_class(cls, builtin=True)
            # BT.CPP 4.x keeps the v3 name as an alias, so v3-era files still run
            from ..nodes.controls import SequenceWithMemory
            alias = self.register_class(SequenceWithMemory, builtin=True, name="SequenceStar")
            alias.description = "deprecated v3 name of SequenceWithMemory (BT.CPP keeps it as an alias)"

    # -- registration ------------------------------------------------------------
    def action(self, name: str, *, description: str = "", replace: bool = False) -> Callable[[F], F]:
        """Decorator factory: register the function as the action `name`."""
        def deco(fn: F) -> F:
            self.register_action(name, fn, description=description, replace=replace)
            return fn
        return deco

    def condition(self, name: str, *, description: str = "", replace: bool = False,
                  safety: bool = False) -> Callable[[F], F]:
        """Decorator factory: register the function as the condition `name` (`safety=True`: a
        safety check, which `btrun validate --safety` expects to be re-checked every tick)."""
        def deco(fn: F) -> F:
            self.register_condition(name, fn, description=description, replace=replace, safety=safety)
            return fn
        return deco

    def register_action(self, name: str, fn: Callable[..., Any], *, description: str = "", replace: bool = False) -> NodeType:
        return self._register_callable(name, fn, "Action", description, replace)

    def register_condition(self, name: str, fn: Callable[..., Any], *, description: str = "",
                           replace: bool = False, safety: bool = False) -> NodeType:
        if inspect.isgeneratorfunction(fn):
            raise RegistrationError(
                f"condition '{name}' ({_source_of(fn)}) is a generator function; a condition answers at once",
                hint="return True/False from a plain function, or register it with registry.action()")
        nt = self._register_callable(name, fn, "Condition", description, replace)
        nt.safety = bool(safety)
        return nt

    def contract(self, name: str, *, latch: str = "", abort_goal: bool = False,
                 outcomes: tuple[str, ...] = (), latch_mode: str = "",
                 latched_outcomes: tuple[str, ...] = ()) -> NodeType:
        """Declare what `btrun verify` may assume of the registered leaf `name` (docs/verify.md):
        `latch="@key"` (an action: ticking it latches the abort in that entry; a condition: reads it back,
        FAILURE once it is latched, SUCCESS before), `abort_goal=True` (the action an abort must reach: surfacing), `outcomes` (the
        statuses an action can return, e.g. ("RUNNING",) for one that never finishes); `latch_mode="may"`:
        the action latches the abort only on some ticks (then returns `latched_outcomes` from then on),
        the condition fails once it is latched and is free before."""
        nt = self._types.get(name)
        if nt is None or nt.kind not in ("Action", "Condition"):
            raise RegistrationError(f"contract for '{name}': no such action or condition is registered")
        if latch_mode not in ("", "may"):
            raise RegistrationError(f"contract for '{name}': latch_mode {latch_mode!r} is not '' or 'may'")
        if (latch_mode or latched_outcomes) and not latch:
            raise RegistrationError(f"contract for '{name}': latch_mode and latched_outcomes need a latch")
        bad = [o for o in tuple(outcomes) + tuple(latched_outcomes) if o not in ("SUCCESS", "FAILURE", "RUNNING")]
        if bad or (outcomes and nt.kind == "Condition"):
            raise RegistrationError(f"contract for '{name}': outcomes {tuple(outcomes)!r} are not statuses "
                                    f"a{'' if nt.kind == 'Action' else ' condition'} can return",
                                    hint="outcomes of an action: a subset of SUCCESS, FAILURE, RUNNING")
        if "RUNNING" in tuple(outcomes) + tuple(latched_outcomes) and not nt.is_generator and nt.fn is not None:
            raise RegistrationError(f"contract for '{name}': a plain function action cannot return RUNNING")
        nt.latch, nt.abort_goal, nt.outcomes = latch, bool(abort_goal), tuple(outcomes)
        nt.latch_mode, nt.latched_outcomes = latch_mode, tuple(latched_outcomes)
        return nt

    def register_mission_hook(self, name: str, factory: MissionHookFactory) -> None:
        """Declare the domain's mission rules (`bt_interp.core.mission`): `factory(context)` makes the
        run's `MissionHook`, or returns None for a tree that is not one of the domain's missions.
        A run uses the last declared hook that accepts its tree.  Declaring `name` again replaces
        it (a plugin loaded twice, as an entry point and by path)."""
        if not isinstance(name, str) or not name or not callable(factory):
            raise RegistrationError(f"mission hook {name!r}: give a name and a factory (a MissionHook subclass)")
        self._mission_hooks.pop(name, None)
        self._mission_hooks[name] = factory

    @property
    def mission_hooks(self) -> dict[str, MissionHookFactory]:
        """The declared mission hooks by name, in declaration order (a copy)."""
        return dict(self._mission_hooks)

    def _check_name(self, name: str, replace: bool, fn: Callable[..., Any] | None = None) -> None:
        if not isinstance(name, str) or not _NAME_RE.match(name):
            raise RegistrationError(f"invalid node ID {name!r}: use letters, digits and '_' "
                                    f"(starting with a letter), as BT.CPP does")
        existing = self._types.get(name)
        if existing is not None and not replace and not (fn is not None and _same_callable(existing.fn, fn)):
            what = "a built-in node" if existing.builtin else f"already registered by {existing.source}"
            hint = "pick another ID" if existing.builtin else (
                "pick another ID; a plugin file or module named like an installed plugin (auv.py for "
                "'auv') replaces it, and --no-default-plugins leaves the installed plugins out "
                "(in Python: replace=True)")
            raise RegistrationError(f"node ID '{name}' is {what}", _fn_loc(fn) if fn is not None else None,
                                    hint=hint, code="duplicate-id")

    def _register_callable(self, name: str, fn: Callable[..., Any], kind: str, description: str, replace: bool) -> NodeType:
        if not callable(fn):
            raise RegistrationError(f"node '{name}': {fn!r} is not callable")
        self._check_name(name, replace, fn)
        ports, context, order = _ports_from_signature(name, fn, kind)
        doc = description or (inspect.getdoc(fn) or "").split("\n\n")[0].replace("\n", " ")
        nt = NodeType(id=name, kind=kind, ports=ports, min_children=0, max_children=0, description=doc,
                      fn=fn, is_generator=inspect.isgeneratorfunction(fn), context_params=context,
                      param_order=order, source=_source_of(fn))
        self._types[name] = nt
        return nt

    def register_class(self, cls: type[Node], *, builtin: bool = False, name: str | None = None,
                       replace: bool = False) -> NodeType:
        """Register a runtime node class (a subclass of `bt_interp.nodes.Node`)."""
        node_id = name or cls.ID
        if not builtin:
            self._check_name(node_id, replace)
        lo, hi = cls.CHILDREN
        nt = NodeType(id=node_id, kind=cls.KIND, ports=dict(cls.PORTS), min_children=lo, max_children=hi,
                      description=cls.DESCRIPTION or (inspect.getdoc(cls) or "").split("\n")[0],
                      builtin=builtin, cls=cls, source=f"{cls.__module__}:{cls.__qualname__}")
        self._types[node_id] = nt
        return nt

    # -- plugins -----------------------------------------------------------------
    def load_plugin(self, module_or_path: str | Any) -> list[str]:
        """Import a plugin (module name, path to a .py file, or a module object) and register it.

        Returns the node IDs it registered.
        """
        before = set(self._types)
        saved, loaded, modules = dict(self._types), list(self.plugins_loaded), set(sys.modules)
        hooks = dict(self._mission_hooks)
        try:
            return self._load_plugin(module_or_path, before)
        except BaseException:
            # all or nothing: a register() that raised midway leaves no half of the plugin behind,
            # and the plugin file imported for it is forgotten (a fixed file loads afresh)
            self._types, self.plugins_loaded, self._mission_hooks = saved, loaded, hooks
            for name in set(sys.modules) - modules:
                if name.startswith("bt_interp_plugin_"):
                    sys.modules.pop(name, None)
            raise

    def _load_plugin(self, module_or_path: str | Any, before: set[Any]) -> list[str]:
        from ..core.interrupts import is_stop
        module: Any = module_or_path
        if isinstance(module_or_path, str):
            try:
                module = _import_plugin(module_or_path)
            except RegistrationError:
                raise
            except BaseException as exc:  # the plugin's own code failed: say where, not "internal error"
                if is_stop(exc):
                    raise
                raise _plugin_failure(module_or_path, "importing", exc) from exc
        register = getattr(module, "register", None)
        if callable(register):
            try:
                register(self)
            except RegistrationError:
                raise
            except BaseException as exc:
                if is_stop(exc):
                    raise
                name = module_or_path if isinstance(module_or_path, str) else getattr(module, "__name__", "?")
                raise _plugin_failure(name, "register()", exc) from exc
        else:
            found = False
            for attr in vars(module).values():
                mark = getattr(attr, MARK_ATTR, None)
                if mark is None or getattr(attr, "__module__", None) != module.__name__:
                    continue
                found = True
                kind, node_id, description = mark[:3]
                if kind == "Condition":
                    self.register_condition(node_id, attr, description=description,
                                            safety=bool(mark[3]) if len(mark) > 3 else False)
                else:
                    self.register_action(node_id, attr, description=description)
            if not found:
                shown = module_or_path if isinstance(module_or_path, str) else getattr(module, "__name__", "?")
                raise RegistrationError(
                    f"plugin '{shown}' registers nothing (no register(registry) function, no marked function)",
                    hint="define register(registry), or mark functions with @bt_interp.action('ID') / "
                         "@bt_interp.condition('ID')")
        self.plugins_loaded.append(getattr(module, "__name__", str(module_or_path)))
        return sorted(set(self._types) - before)

    def load_entry_points(self, group: str = "bt_interp.plugins", *, strict: bool = False,
                          replaced_by: Sequence[str] = ()) -> list[str]:
        """Load every installed plugin of the entry-point group. A plugin that fails to import is
        recorded in `entry_point_errors` (name, message) and skipped, unless `strict`.

        `replaced_by`: the plugins the user names (command line, settings); an installed plugin of
        the same name as one of them (`plugin_name`: `plugins/auv.py` and the entry point `auv`, or
        its module `bt_interp.plugins.auv`) is not loaded, so the user's copy replaces it; each one
        left out is recorded in `replaced_defaults`."""
        from ..core.entrypoints import entry_points
        added: list[str] = []
        from ..core.interrupts import is_stop, safe_str
        for ep, spec in replaced_defaults(replaced_by, group):
            if spec is not None:
                self.replaced_defaults.append((ep.name, ep.value.split(":")[0], spec))
                continue
            try:
                added += self.load_plugin(ep.load())
            except BaseException as exc:  # noqa: BLE001 - one broken plugin must not disable the others
                if strict or is_stop(exc):
                    raise
                self.entry_point_errors.append((ep.name, f"{type(exc).__name__}: {safe_str(exc)}"))
        return added

    # -- lookup ------------------------------------------------------------------
    def get(self, node_id: str) -> NodeType | None:
        return self._types.get(node_id)

    def __getitem__(self, node_id: str) -> NodeType:
        nt = self._types.get(node_id)
        if nt is None:
            raise KeyError(node_id)
        return nt

    def __contains__(self, node_id: str) -> bool:
        return node_id in self._types

    def __iter__(self) -> Iterator[NodeType]:
        return iter(self._types.values())

    def __len__(self) -> int:
        return len(self._types)

    def ids(self) -> list[str]:
        return list(self._types)

    def suggest(self, node_id: str) -> str | None:
        return did_you_mean(node_id, self._types)

    def copy(self) -> "Registry":
        r = Registry(builtins=False)
        r._types = dict(self._types)
        r.plugins_loaded = list(self.plugins_loaded)
        r._mission_hooks = dict(self._mission_hooks)
        return r


def plugin_name(spec: str) -> str:
    """The name a plugin goes by: a file's stem (`plugins/auv.py` -> `auv`), a module's last part
    (`bt_interp.plugins.auv` -> `auv`)."""
    if spec.endswith(".py") or "/" in spec or "\\" in spec:
        return Path(spec).stem
    return spec.rsplit(".", 1)[-1].split(":")[0]


def replaced_defaults(plugins: Sequence[str], group: str = "bt_interp.plugins") -> list[tuple[Any, str | None]]:
    """Each installed plugin of `group`, with the plugin of `plugins` that replaces it (one of the
    same `plugin_name` as the entry point's name or its module's), or None."""
    from ..core.entrypoints import entry_points
    names = {plugin_name(p): p for p in plugins}
    out: list[tuple[Any, str | None]] = []
    for ep in entry_points(group=group):
        module = ep.value.split(":")[0].strip()
        spec = names.get(ep.name)
        if spec is None:
            spec = names.get(plugin_name(module))
        if spec == module:
            spec = None                    # the installed module itself, named again: nothing replaced
        out.append((ep, spec))
    return out


def _plugin_failure(name: str, stage: str, exc: BaseException) -> RegistrationError:
    """A plugin raised while loading: located at the plugin's own line (a SyntaxError's position,
    else the deepest traceback frame in the plugin's file)."""
    from ..core.interrupts import safe_str
    from ..core.pyfile import failure_location
    return RegistrationError(f"plugin '{name}' failed while {stage}: {type(exc).__name__}: {safe_str(exc)}",
                             failure_location(exc), hint="the error is in the plugin's code, at the line shown",
                             code="plugin-load")


def _file_hint(path: Path) -> str:
    """A did-you-mean over the .py files of the folder the missing plugin file was looked for in."""
    folder = path.parent
    try:
        names = sorted(p.name for p in folder.glob("*.py") if p.is_file())[:1000] if folder.is_dir() else []
    except OSError:
        names = []
    close = did_you_mean(path.name, names)
    where = f"'{folder}'" if str(folder) not in ("", ".") else "the current folder"
    if close:
        return f"{close} (in {where})"
    if not folder.is_dir():
        return f"there is no folder {where}; give the path of a .py file or a module name"
    return f"{where} has no such .py file" + (f" (it has: {', '.join(names[:10])})" if names else "")


def _import_plugin(spec: str) -> ModuleType:
    path = Path(spec)
    if spec.endswith(".py") or path.is_file():
        if not path.is_file():
            raise RegistrationError(f"plugin file not found: {spec}", hint=_file_hint(path), code="file-not-found")
        from ..core.pyfile import NotSourceFile, import_file, module_name
        try:
            return import_file(path, module_name(path, "bt_interp_plugin_"))
        except NotSourceFile:
            raise RegistrationError(f"cannot import plugin file {spec} (not a Python source file?)") from None
    try:
        return importlib.import_module(spec)
    except ModuleNotFoundError as exc:
        if exc.name and spec.startswith(exc.name):
            raise RegistrationError(f"plugin module '{spec}' not found",
                                    hint="give a module name on sys.path or a path to a .py file") from None
        raise


def _mark(kind: str, node_id: str, description: str = "", safety: bool = False) -> Callable[[F], F]:
    def deco(fn: F) -> F:
        setattr(fn, MARK_ATTR, (kind, node_id, description, safety) if safety else (kind, node_id, description))
        return fn
    return deco


def action(node_id: str, *, description: str = "") -> Callable[[F], F]:
    """Mark a module-level function as the action `node_id` (registered by `Registry.load_plugin`)."""
    return _mark("Action", node_id, description)


def condition(node_id: str, *, description: str = "", safety: bool = False) -> Callable[[F], F]:
    """Mark a module-level function as the condition `node_id` (registered by `Registry.load_plugin`);
    `safety=True` declares it a safety check (see `btrun validate --safety`)."""
    return _mark("Condition", node_id, description, safety)


__all__ = ["Registry", "NodeType", "RESERVED_PARAMS", "action", "condition", "type_name", "plugin_name",
           "replaced_defaults"]
