"""Scenario files: YAML → validated `Scenario`, with errors at file:line:col.

A scenario holds everything a run of the simulator needs that is not the tree:
the world (ship, seabed, currents, obstacles, anomaly), the vehicle's
parameters, the mission parameters (target depth or altitude, survey pattern,
tolerances, limits), the operator's messages and the faults.  The format is
described by ``schemas/scenario.schema.json``; `load_scenario` checks a file
against it and reports each problem where it is, with the offending line and a
hint, the way tree files are reported.
"""

from __future__ import annotations

import copy
import os
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence



from ...core.errors import Diagnostic, LoadError, did_you_mean
from ...core.model import SourceLoc
from ...core import confine
from ...core.resources import data_dir
from ...formats.yamlloc import (Locator, compose, mark_loc, nonfinite_diagnostics, path_text, read_text, recognise,
                                schema_validator)
from .survey import Waypoint, lawnmower, survey_waypoints  # noqa: F401 - lawnmower: also imported from here

SCENARIO_DIR = data_dir("scenarios")
SCHEMA_PATH = data_dir("schemas") / "scenario.schema.json"

@dataclass
class Scenario:
    """A validated scenario.  `data` is the plain dict from the file (grid paths made absolute)."""

    data: dict[str, Any]
    name: str = "scenario"
    path: Path | None = None
    #: YAML nodes by JSON path (tuple of keys/indices), for locating later errors
    _nodes: dict[tuple[Any, ...], Any] = field(default_factory=dict, repr=False, compare=False)

    @property
    def seed(self) -> int:
        return int(self.data.get("seed", 0))

    @property
    def time_limit(self) -> float | None:
        t = self.data.get("time_limit")
        return float(t) if t is not None else None

    @property
    def mission(self) -> dict[str, Any]:
        mission: dict[str, Any] = self.data["mission"]
        return mission

    @property
    def waypoints(self) -> list[Waypoint]:
        """The primary survey as a list of (x, y)."""
        return survey_waypoints(self.mission["survey"])

    def mission_parameters(self) -> dict[str, Any]:
        """The mission parameters a tree's blackboard is seeded from (see `Vehicle.mission`)."""
        ship = self.data["world"]["ship"]
        return mission_parameters(self.mission, self.waypoints, (float(ship["x"]), float(ship["y"])),
                                  float(ship.get("stand_off", 50.0)), float(ship.get("radius", 25.0)))

    def loc(self, *path: Any) -> SourceLoc | None:
        """Where the value at `path` (keys and indices) is in the file, if known."""
        node = self._nodes.get(tuple(path))
        if node is None:
            return None
        return mark_loc(node.start_mark, self.path)

    def as_dict(self) -> dict[str, Any]:
        return copy.deepcopy(self.data)


# ------------------------------------------------------------------------------------
# loading
# ------------------------------------------------------------------------------------

def shipped_scenarios() -> list[str]:
    """Names of the shipped scenarios (``scenarios/`` in the repository, package data once installed)."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


def resolve_scenario_path(name_or_path: str | Path) -> Path:
    """A bare name (``nominal``) is looked up in ``scenarios/``; anything else is a path."""
    p = Path(name_or_path)
    if p.is_file():
        return p
    s = str(name_or_path)
    if "/" not in s and "\\" not in s and p.suffix not in (".yaml", ".yml"):
        candidate = SCENARIO_DIR / f"{s}.yaml"
        if candidate.is_file():
            return candidate
        hint = did_you_mean(s, shipped_scenarios()) or \
            "shipped scenarios: " + ", ".join(shipped_scenarios())
        raise LoadError(f"unknown scenario '{s}'", hint=hint, code="unknown-scenario")
    raise LoadError(f"scenario file '{s}' not found", hint="give a path or a shipped name "
                    "(" + ", ".join(shipped_scenarios()) + ")", code="file-not-found")


#: the most waypoints a survey may have (a lawnmower's rows included)
MAX_WAYPOINTS = 10_000

SCENARIO_KEYS = ("world", "mission", "vehicle", "faults", "messages", "comms", "time_limit", "step", "seed",
                 "name", "description")


def load_scenario(name_or_path: str | Path, *, include_roots: Sequence[str | os.PathLike[str]] = (),
                  loc: SourceLoc | None = None) -> Scenario:
    """Load and validate a scenario by shipped name or by path.  Raises LoadError.

    The file and its bathymetry grid must be inside the scenario's folder or `include_roots`
    (see `bt_interp.core.confine`); `loc` is where the scenario was named (a plan's `base:`)."""
    path = resolve_scenario_path(name_or_path)
    roots = confine.roots_for(path, include_roots)
    confine.resolve(str(path), roots, loc, "scenario")
    return loads_scenario(read_text(path, "scenario"), path=path, include_roots=roots)


def loads_scenario(text: str, path: str | Path | None = None, *,
                   include_roots: Sequence[str | os.PathLike[str]] | None = None) -> Scenario:
    """Parse and validate scenario YAML `text` (`path` is used for messages and relative files).

    A bathymetry grid must be inside the folder of `path` or `include_roots` (with neither,
    anywhere: the text came from Python, not from a file)."""
    path = Path(path) if path is not None else None
    fname = str(path) if path is not None else None
    recognise(text, path, SCENARIO_KEYS, "scenario")
    roots = None if path is None and include_roots is None else \
        confine.roots_for(path, include_roots or ())
    data, nodes = compose(text, path)
    src_text = text if path is None else None
    if not isinstance(data, dict):
        raise LoadError([Diagnostic("a scenario must be a mapping (world:, mission:, ...)",
                                    SourceLoc(fname, 1, 1, text=src_text), code="schema")])
    diags = _schema_diagnostics(data, nodes, path, src_text)
    if not diags:
        diags = _semantic_diagnostics(data, nodes, path, src_text, roots)
    if diags:
        raise LoadError(diags)
    data = _resolve_files(data, path)
    name = str(data.get("name") or (path.stem if path is not None else "scenario"))
    return Scenario(data=data, name=name, path=path, _nodes=nodes)


def scenario_from_dict(data: Mapping[str, Any], name: str | None = None, *,
                       include_roots: Sequence[str | os.PathLike[str]] | None = None) -> Scenario:
    """Validate a scenario given as a dict (no line numbers: errors name the JSON path).
    With `include_roots`, a bathymetry grid must be inside them (a campaign's variations)."""
    plain: dict[str, Any] = copy.deepcopy(dict(data))
    roots = None if include_roots is None else confine.roots_for(None, include_roots)
    diags = _schema_diagnostics(plain, {}, None, None) or _semantic_diagnostics(plain, {}, None, None, roots)
    if diags:
        raise LoadError(diags)
    plain = _resolve_files(plain, None)
    return Scenario(data=plain, name=name or str(plain.get("name", "scenario")))


def as_scenario(scenario: "Scenario | Mapping[str, Any] | str | Path") -> Scenario:
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, (str, Path)):
        return load_scenario(scenario)
    return scenario_from_dict(scenario)


# ------------------------------------------------------------------------------------
# locating and checking
# ------------------------------------------------------------------------------------



@lru_cache(maxsize=1)
def _validator() -> Any:
    return schema_validator(SCHEMA_PATH)


_TYPE_NAMES = {"number": "a number", "integer": "an integer", "string": "a string",
               "boolean": "true or false", "object": "a mapping", "array": "a list"}


def _describe(value: Any) -> str:
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    if value is None:
        return "nothing (null)"
    return repr(value)


def _schema_diagnostics(data: dict[str, Any], nodes: dict[tuple[Any, ...], Any], path: Path | None, text: str | None) -> list[Diagnostic]:
    locate = Locator(nodes, path, text)
    diags: list[Diagnostic] = nonfinite_diagnostics(data, locate, "schema")
    if diags:
        return diags
    errors = sorted(_validator().iter_errors(data), key=lambda e: (list(map(str, e.absolute_path)), e.validator))
    seen = set()
    for err in errors:
        jp = tuple(err.absolute_path)
        where = path_text(jp)
        v = err.validator
        loc = locate(jp)
        hint = None
        if v == "additionalProperties":
            allowed = sorted(err.schema.get("properties", {}))
            for extra in [k for k in err.instance if k not in err.schema.get("properties", {})]:
                key = (jp, extra)
                if key in seen:
                    continue
                seen.add(key)
                hint = did_you_mean(str(extra), allowed) or "allowed here: " + ", ".join(allowed)
                diags.append(Diagnostic(f"unknown key '{extra}' in {where}", locate(jp, str(extra)), hint,
                                        code="schema"))
            continue
        if v == "required":
            missing = [r for r in err.validator_value if r not in err.instance]
            msg = f"{where} is missing required key " + ", ".join(f"'{m}'" for m in missing)
            hint = f"add '{missing[0]}:'"
        elif v == "type":
            expected = err.validator_value
            expected = expected if isinstance(expected, list) else [expected]
            msg = (f"{where} must be " + " or ".join(_TYPE_NAMES.get(t) or str(t) for t in expected)
                   + f", not {_describe(err.instance)}")
        elif v == "enum":
            choices = [str(c) for c in err.validator_value]
            msg = f"{where}: {err.instance!r} is not one of " + ", ".join(choices)
            hint = did_you_mean(str(err.instance), choices)
        elif v in ("minimum", "exclusiveMinimum", "maximum", "exclusiveMaximum"):
            op = {"minimum": ">=", "exclusiveMinimum": ">", "maximum": "<=", "exclusiveMaximum": "<"}[v]
            msg = f"{where} must be {op} {err.validator_value}, not {err.instance!r}"
        elif v in ("minItems", "maxItems"):
            msg = f"{where}: {err.message}"
            if jp and "point" in str(err.schema.get("description", "")):
                hint = "a point is [x, y] (metres north, metres east)"
        elif v == "minProperties":
            msg = f"{where} must not be empty"
        else:
            msg = f"{where}: {err.message}"
        if (jp, msg) in seen:
            continue
        seen.add((jp, msg))
        diags.append(Diagnostic(msg, loc, hint, code="schema"))
    diags.sort(key=lambda d: (d.loc.line, d.loc.col) if d.loc is not None else (0, 0))  # file order
    return diags


def _semantic_diagnostics(data: dict[str, Any], nodes: dict[tuple[Any, ...], Any], path: Path | None, text: str | None,
                          roots: Sequence[str] | None = None) -> list[Diagnostic]:
    """Rules the schema does not express, with friendlier messages."""
    locate = Locator(nodes, path, text)
    diags: list[Diagnostic] = []

    def err(msg: str, jp: tuple[Any, ...], hint: str | None = None, key: str | None = None) -> None:
        diags.append(Diagnostic(msg, locate(jp, key), hint, code="scenario"))

    def check_survey(survey: Mapping[str, Any], jp: tuple[Any, ...]) -> None:
        if ("lawnmower" in survey) == ("waypoints" in survey):
            err("a survey needs exactly one of 'lawnmower' or 'waypoints'", jp,
                "e.g. lawnmower: {origin: [100, 0], length: 400, width: 200, spacing: 40}")
        elif "lawnmower" in survey:
            lm = survey["lawnmower"]
            n = 2 * (int(lm["width"] / lm["spacing"]) + 1)
            if n > MAX_WAYPOINTS:
                err(f"the lawnmower makes {n:,} waypoints (the limit is {MAX_WAYPOINTS:,})",
                    jp + ("lawnmower",), "a wider spacing or a narrower width", key="spacing")

    mission = data["mission"]
    if "target_depth" in mission and "target_altitude" in mission:
        err("give either target_depth or target_altitude, not both", ("mission",),
            "the survey flies at constant depth or at constant altitude", key="target_altitude")
    check_survey(mission["survey"], ("mission", "survey"))
    bathy = data["world"]["bathymetry"]
    if ("grid" in bathy) == ("depth" in bathy):
        err("bathymetry needs exactly one of 'depth' (analytic seabed) or 'grid' (a grid file)",
            ("world", "bathymetry"), "e.g. bathymetry: {depth: 40} or bathymetry: {grid: bathy.asc}")
    elif "grid" in bathy:
        base = path.parent if path is not None else Path.cwd()
        gp = (base / bathy["grid"]) if not Path(bathy["grid"]).is_absolute() else Path(bathy["grid"])
        where = ("world", "bathymetry", "grid")
        try:
            if roots is not None:
                confine.resolve(str(gp), roots, locate(where), "bathymetry grid", shown=repr(bathy["grid"]))
            outside = False
        except LoadError as exc:
            outside = True
            diags.extend(exc.diagnostics)
        if outside:
            pass
        elif not gp.is_file():
            err(f"bathymetry grid file '{bathy['grid']}' not found", where,
                f"the path is relative to the scenario's folder ({base})")
        else:
            from .world import GridBathymetry
            try:
                GridBathymetry.load(gp)
            except ValueError as exc:
                err(f"bad bathymetry grid '{bathy['grid']}': {exc}", where,
                    "an ESRI ASCII grid: ncols, nrows, xllcorner, yllcorner, cellsize, then rows (north first)")
        extra = [k for k in ("slope", "hills", "ripple") if k in bathy]
        if extra:
            err(f"'{extra[0]}' applies to an analytic seabed, not to a grid", ("world", "bathymetry"),
                key=extra[0])
    anomaly = data["world"].get("anomaly")
    if anomaly and "survey" in anomaly:
        check_survey(anomaly["survey"], ("world", "anomaly", "survey"))
    for i, msg in enumerate(data.get("messages", [])):
        jp = ("messages", i)
        if "at" in msg and "when" in msg:
            err("give either 'at' or 'when', not both", jp, "combine them: when: {time_gt: T, ...}", key="when")
        if msg["kind"] == "waypoints":
            if ("waypoints" in msg) == ("survey" in msg):
                err("a waypoints message needs exactly one of 'waypoints' or 'survey'", jp,
                    "e.g. waypoints: [[300, 100], [300, 200]]")
            elif "survey" in msg:
                check_survey(msg["survey"], jp + ("survey",))
        elif "waypoints" in msg or "survey" in msg:
            err(f"only a 'waypoints' message carries waypoints (this one is '{msg['kind']}')", jp,
                key="waypoints" if "waypoints" in msg else "survey")
        if msg.get("channel") == "acoustic" and msg["kind"] == "go":
            pass  # allowed: a scenario may test a go that cannot arrive
        _check_condition_kinds(msg.get("when"), jp + ("when",), err)
    for i, fault in enumerate(data.get("faults", [])):
        jp = ("faults", i)
        if "at" in fault and "when" in fault:
            err("give either 'at' or 'when', not both", jp, "combine them: when: {time_gt: T, ...}", key="when")
        allowed = _FAULT_PARAMS[fault["kind"]]
        for k in fault:
            if k not in _TRIGGER_KEYS and k != "kind" and k not in allowed:
                err(f"'{k}' is not a parameter of a {fault['kind']} fault", jp,
                    ("its parameters: " + ", ".join(sorted(allowed))) if allowed else
                    f"a {fault['kind']} fault takes no parameters", key=k)
        for ck in ("when", "clears_when"):
            _check_condition_kinds(fault.get(ck), jp + (ck,), err)
    return diags


_TRIGGER_KEYS = {"at", "when", "delay", "clears_at", "clears_after", "clears_when"}
_FAULT_PARAMS: dict[str, set[str]] = {
    "leak": set(), "prop_stuck": set(), "actuator_stuck": {"turn_rate"},
    "cannot_ascend": {"sink_rate"}, "cannot_descend": {"rise_rate"}, "over_depth": {"sink_rate"},
    "under_altitude": {"altitude", "radius"}, "obstacle": {"distance", "radius"},
    "low_battery": {"level", "drain"}, "sensor_dropout": {"sensor"}, "comms_loss": {"channel"},
    "drop_weight_stuck": {"mode"},
}
FAULT_KINDS = tuple(_FAULT_PARAMS)
_MESSAGE_KINDS = ("go", "continue", "surface", "waypoints", "abort")


def _check_condition_kinds(cond: Any, jp: tuple[Any, ...], err: Callable[..., None]) -> None:
    if not cond:
        return
    if "message_delivered" in cond and cond["message_delivered"] not in _MESSAGE_KINDS:
        err(f"unknown message kind '{cond['message_delivered']}'", jp + ("message_delivered",),
            did_you_mean(cond["message_delivered"], _MESSAGE_KINDS))
    if "fault_active" in cond and cond["fault_active"] not in FAULT_KINDS:
        err(f"unknown fault kind '{cond['fault_active']}'", jp + ("fault_active",),
            did_you_mean(cond["fault_active"], FAULT_KINDS))


def _resolve_files(data: dict[str, Any], path: Path | None) -> dict[str, Any]:
    bathy = data["world"]["bathymetry"]
    if "grid" in bathy and not Path(bathy["grid"]).is_absolute():
        base = path.parent if path is not None else Path.cwd()
        bathy["grid"] = str((base / bathy["grid"]).resolve())
    return data



def mission_parameters(m: Mapping[str, Any], waypoints: list[Waypoint], ship: tuple[float, float],
                       stand_off: float, ship_radius: float = 25.0) -> dict[str, Any]:
    """The blackboard's mission parameters from a mission section (a scenario's `mission:` or a
    mission file), with the documented defaults for what it omits: one table for both."""
    out: dict[str, Any] = {
        "waypoints": waypoints,
        "waypoint_tolerance": float(m.get("waypoint_tolerance", 1.5)),
        "depth_tolerance": float(m.get("depth_tolerance", 0.5)),
        "max_depth": float(m.get("max_depth", 20.0)),
        "min_altitude": float(m.get("min_altitude", 1.0)),
        "min_battery": float(m.get("min_battery", 0.15)),
        "ship": ship,
        "stand_off": stand_off,
        "ship_radius": ship_radius,
    }
    if "target_altitude" in m:
        out["target_altitude"] = float(m["target_altitude"])
    else:
        out["target_depth"] = float(m.get("target_depth", 10.0))
    if "speed" in m:
        out["speed"] = float(m["speed"])
    # sensor-health parameters (plugins/auv.py has the same defaults for other backends)
    lock = m.get("bottom_lock_required", "auto")
    out["bottom_lock_required"] = lock if lock == "auto" else bool(lock)
    out["bottom_lock_grace"] = float(m.get("bottom_lock_grace", 180.0))
    out["safe_depth"] = float(m.get("safe_depth", 5.0))
    return out

__all__ = ["Scenario", "load_scenario", "loads_scenario", "scenario_from_dict", "as_scenario",
           "shipped_scenarios", "resolve_scenario_path", "survey_waypoints", "lawnmower",
           "SCENARIO_DIR", "SCHEMA_PATH", "FAULT_KINDS"]
