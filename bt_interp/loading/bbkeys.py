"""Blackboard keys that a node reads and nothing writes: a misspelt `{key}` found before flying.

`max_depth="{maxdepth}"` on a condition would fail that node on every tick (the safety branch
aborting the mission on the first one); `unwritten_keys` finds it while the tree is judged
(`bt_interp.validate`, `btrun validate`, and `load`, which runs the same judge).

What is knowable without running, and so what counts as *written*:

* an output or in/out port pointing at the key (`{key}`, `{=}`), of a registered node or one
  declared in a TreeNodesModel;
* a script assigning it (`key := ...`, `key += ...`: Script, ScriptCondition, Precondition and every
  `_skipIf`/`_post`/... attribute);
* SetBlackboard's `output_key`; a SubTree's port (the entry the parent passes in, and the parent's
  entry it names);
* a mission parameter the simulator seeds the blackboard with (`MISSION_KEYS`), and the entries
  given to `load(..., blackboard=...)`;
* any string a plugin that takes the `blackboard` or `node` parameter names in its code (a plugin
  writing `blackboard["@mission_aborted"] = True` may write any entry it names).

Keys are compared without their `@` (the root scope): all the file's trees are one namespace,
since remapping and `_autoremap` may join them.  A read is reported only when the key is written
by none of the above *and* a written key is close to it (did-you-mean): a key with no near
neighbour may be an entry your own program or backend sets, which the judge cannot see, so it is
left to the run (a port error at the node).  The report is an error (code `unwritten-key`) at the
port's attribute.  The did-you-mean is asked once a key, for the first 100 keys in the file
(`HintBudget`); the reads of any further unwritten keys are not judged, and one warning says so and
names them, so a file past that bound is never reported as clean of misspellings.
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING, Any, Collection, Iterable, Iterator, Mapping

from ..core.errors import Diagnostic, HintBudget

if TYPE_CHECKING:  # pragma: no cover
    from ..core.model import Document, NodeModel, NodeSpec
    from ..engine.registry import Registry
    from ..formats.xml import NodeIndex

#: the entries the built-in simulator's scenarios seed a tree's blackboard with
#: (`Scenario.mission_parameters`; tests/test_newcomer.py checks this list against it)
MISSION_KEYS = frozenset({
    "waypoints", "waypoint_tolerance", "depth_tolerance", "max_depth", "min_altitude", "min_battery", "ship",
    "stand_off", "target_altitude", "target_depth", "speed", "bottom_lock_required", "bottom_lock_grace",
    "safe_depth", "ship_radius"})

_POINTER = re.compile(r"^\{([^{}]*)\}$")
_SCRIPT_PORTS = {"Script": ("code",), "ScriptCondition": ("code",), "Precondition": ("if",)}


def _key(value: str, port: str) -> str | None:
    m = _POINTER.match(value.strip()) if value and "{" in value else None
    if m is None:
        return None
    key = m.group(1).strip()
    if key == "=":
        key = port
    return key.lstrip("@") or None


def _walk(doc: Document) -> Iterator[NodeSpec]:
    for tree in doc.trees.values():
        if tree.root is not None:
            stack = [tree.root]
            while stack:
                spec = stack.pop()
                yield spec
                stack.extend(spec.children)


def _script_writes(source: str, out: set[str]) -> None:
    try:
        from ..script.parser import Assign, Name, parse
        statements = parse(source)
    except Exception:  # noqa: BLE001 - a script that does not parse has its own error
        return
    todo: list[object] = list(statements)
    while todo:
        node = todo.pop()
        if isinstance(node, Assign) and isinstance(node.target, Name):
            out.add(node.target.name.lstrip("@"))
        for attr in ("operand", "lhs", "rhs", "cond", "then", "other", "target", "value"):
            child = getattr(node, attr, None)
            if hasattr(child, "pos"):
                todo.append(child)
        todo.extend(getattr(node, "operands", ()) or ())


def _strings(obj: Any, out: set[str], seen: set[int]) -> None:
    """Every string constant of a function's code (nested functions included)."""
    code = getattr(obj, "__code__", None)
    if code is None or id(code) in seen:
        return
    seen.add(id(code))
    todo = [code]
    while todo:
        c = todo.pop()
        for const in c.co_consts:
            if isinstance(const, str) and len(const) <= 200:
                out.add(const.lstrip("@"))
            elif hasattr(const, "co_consts"):
                todo.append(const)


def _plugin_strings(fn: Any, out: set[str], seen: set[int]) -> None:
    _strings(fn, out, seen)
    import sys
    module = sys.modules.get(getattr(fn, "__module__", "") or "")
    if module is not None and id(module) not in seen:
        seen.add(id(module))
        for value in vars(module).values():
            if isinstance(value, str) and len(value) <= 200:
                out.add(value.lstrip("@"))


_UNSEEN = object()


def _ports_of(node_id: str, registry: Registry, models: Mapping[str, NodeModel], written: set[str],
              seen: set[int]) -> tuple[dict[str, str], dict[str, str]] | None:
    """(port -> direction, port -> default string) of a node ID, from its registration or its model
    (None: neither); a plugin that takes the blackboard adds the strings it names to `written`."""
    nt = registry.get(node_id)
    directions: dict[str, str] = {}
    defaults: dict[str, str] = {}
    if nt is not None:
        for name, info in nt.ports.items():
            directions[name] = info.direction
            if isinstance(info.default, str):
                defaults[name] = info.default
        if nt.fn is not None and ("blackboard" in nt.context_params or "node" in nt.context_params):
            _plugin_strings(nt.fn, written, seen)
        return directions, defaults
    model = models.get(node_id)
    if model is None:
        return None
    for pm in model.ports:
        directions[pm.name] = pm.direction
        if pm.default:
            defaults[pm.name] = pm.default
    return directions, defaults


def _plan(node_id: str, registry: Registry, models: Mapping[str, NodeModel], written: set[str],
          seen: set[int]) -> tuple[dict[str, str], tuple[tuple[str, str], ...]] | None:
    """(port -> direction, (port, key) of each input port whose default names a key) of a node ID,
    or None for an unknown one (`_ports_of`)."""
    ports = _ports_of(node_id, registry, models, written, seen)
    if ports is None:
        return None
    directions, defaults = ports
    reads = []
    for name, value in defaults.items():
        if directions.get(name) == "input":
            key = _key(value, name)
            if key is not None:
                reads.append((name, key))
    return directions, tuple(reads)


def _describes(index: NodeIndex, doc: Document) -> bool:
    """Whether the reader's index is of this document's trees (not of one they were merged into)."""
    return len(index.trees) == len(doc.trees) and {id(t[0]) for t in index.trees} == {id(t) for t in doc.trees.values()}


def _place(item: tuple[Any, ...]) -> tuple[str, int, int, str]:
    loc = item[0]
    return (loc.file or "", loc.line or 0, loc.col or 0, item[1]) if loc is not None else ("", 0, 0, item[1])


def unwritten_keys(doc: Document, registry: Registry, *, models: Mapping[str, NodeModel] | None = None,
                   known: Collection[str] = (), index: NodeIndex | None = None) -> list[Diagnostic]:
    """The reads of the document's `{key}` ports that nothing writes and that are close to a key
    something does write (see the module docstring); `known`: more entries that are set (the
    blackboard `load` is given); `index`: the XML reader's `NodeIndex` of the document as read,
    whose groups of nodes of one shape let a shape that can neither read nor write (no ports, no
    conditions, no port defaults: most of a tree) be passed over at once.  The reads are judged in
    file order, so the result is the same with or without the index."""
    all_models = {**(models or {}), **doc.models}
    written: set[str] = set(MISSION_KEYS) | {k.lstrip("@") for k in known}
    reads: list[tuple[str, str, NodeSpec]] = []       # (key, port, node)
    seen: set[int] = set()
    # node ID -> (port -> direction, the input ports' defaults that name a key) or None (unknown
    # node): worked out once an ID
    plans: dict[str, Any] = {}

    def plan_of(sid: str) -> Any:
        plan = plans.get(sid, _UNSEEN)
        if plan is _UNSEEN:
            plan = plans[sid] = _plan(sid, registry, all_models, written, seen)
        return plan

    def busy(members: list[NodeSpec]) -> bool:
        rep = members[0]  # every node of a shape has its ID and its attribute names
        if rep.ports or rep.conditions or rep.id == "SubTree":
            return True
        plan = plan_of(rep.id)                 # (a plugin's strings count as written)
        return plan is not None and bool(plan[1])

    specs: Iterable[NodeSpec]
    if index is not None and _describes(index, doc):
        specs = [m for members in index.groups if busy(members) for m in members]
    else:
        specs = _walk(doc)
    for spec in specs:
        sid = spec.id
        ports = spec.ports
        if spec.conditions:
            for script in spec.conditions.values():
                _script_writes(script, written)
        if sid in _SCRIPT_PORTS:
            for port in _SCRIPT_PORTS[sid]:
                if port in ports:
                    _script_writes(ports[port], written)
        if sid == "SubTree":
            for name, value in ports.items():
                written.add(name.lstrip("@"))
                key = _key(value, name)
                if key is not None:
                    written.add(key)
            continue
        if sid == "SetBlackboard" and "output_key" in ports:
            value = ports["output_key"]
            written.add((_key(value, "output_key") or value.strip()).lstrip("@"))
        plan = plan_of(sid)
        if plan is None:
            continue                           # an unknown node: its own error
        directions, default_reads = plan
        for name, value in ports.items():
            key = _key(value, name)
            if key is None:
                continue
            direction = directions.get(name)
            if direction in ("output", "inout"):
                written.add(key)
            if direction == "input":
                reads.append((key, name, spec))
        for name, key in default_reads:
            if name not in ports:
                reads.append((key, name, spec))
    out: list[Diagnostic] = []
    hint_for = HintBudget()
    choices = sorted(written)
    unwritten = [(spec.attr_locs.get(port, spec.loc) if port in spec.ports else spec.loc, port, key, spec)
                 for key, port, spec in reads if key not in written]
    unwritten.sort(key=_place)  # the first in the file get the hints (HintBudget), with or without the index
    asked: dict[str, str | None] = {}   # key -> its hint: one question a key, however many nodes read it
    unjudged: list[tuple[Any, str]] = []
    for loc, port, key, spec in unwritten:
        if key in asked:
            hint = asked[key]
        elif hint_for.left > 0:
            hint = asked[key] = hint_for(key, choices)
        else:
            unjudged.append((loc, key))   # past the budget: not known to be fine, so said below
            continue
        if hint is None:
            continue
        given = port in spec.ports
        out.append(Diagnostic(
            f"port '{port}' of node '{spec.display_name}' reads the blackboard entry '{key}', which no node, "
            f"script or mission parameter writes" + ("" if given else f" (the port's default, '{{{key}}}')"),
            spec.attr_locs.get(port, spec.loc) if given else spec.loc,
            hint=f"{hint} (a misspelt entry fails the node on every tick)", code="unwritten-key"))
    if unjudged:
        keys = sorted({key for _, key in unjudged})
        shown = ", ".join(f"'{k}'" for k in keys[:5]) + (f" and {len(keys) - 5:,} more" if len(keys) > 5 else "")
        out.append(Diagnostic(
            f"{len(keys):,} more blackboard {'entry' if len(keys) == 1 else 'entries'} that no node, script or "
            f"mission parameter writes {'was' if len(keys) == 1 else 'were'} not checked for a misspelling "
            f"({len(asked):,} were): {shown}", unjudged[0][0],
            hint="entries your program or backend sets are fine; a misspelt one fails its node on every tick",
            severity="warning", code="unwritten-key"))
    return out


__all__ = ["MISSION_KEYS", "unwritten_keys"]
