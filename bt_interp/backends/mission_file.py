"""Mission files (``btrun TREE --mission FILE``): a real mission's parameters, outside any scenario.

A mission file is YAML with the keys of a scenario's ``mission:`` section (``target_depth``,
``survey``, ``max_depth``, ...) plus the launch and recovery point ``ship`` (and ``home``, the
latitude/longitude of the vehicle's home, when a point is given as ``{lat, lon}``).  Points are
``[north, east]`` metres from home, or ``{lat: .., lon: ..}``.  It is validated against
``schemas/mission.schema.json``; every problem is a located error (``file:line:col``).

With ``--sim`` the file replaces the scenario's mission (and its ship); with a real backend it is
the only source of mission parameters.

    from bt_interp.backends.mission_file import load_mission
    m = load_mission("mission.yaml")
    m.parameters()      # the blackboard's mission keys: waypoints, target_depth, ship, ...
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

from ..core.errors import Diagnostic, LoadError, did_you_mean
from ..core.resources import data_file
from ..formats.yamlloc import Locator, compose, nonfinite_diagnostics, path_text, read_text, schema_validator

EARTH_RADIUS = 6378137.0  # m (WGS-84 equatorial, as ArduPilot's Location uses)

#: the mission parameters a tree may read from the blackboard, and who provides them
MISSION_KEYS = ("waypoints", "waypoint_tolerance", "depth_tolerance", "max_depth", "min_altitude", "min_battery",
                "ship", "stand_off", "target_depth", "target_altitude", "speed", "bottom_lock_required",
                "bottom_lock_grace", "safe_depth")


@dataclass
class MissionFile:
    """A loaded mission file: `mission` is a scenario's mission section (points in metres),
    `ship` the launch/recovery point (x, y) and `stand_off` its distance."""

    mission: dict[str, Any]
    ship: tuple[float, float]
    stand_off: float
    path: str | None = None
    home: tuple[float, float] | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def waypoints(self) -> list[tuple[float, float]]:
        from .sim.survey import survey_waypoints
        return survey_waypoints(self.mission["survey"])

    def parameters(self) -> dict[str, Any]:
        """The blackboard's mission parameters, with a scenario's defaults for what the file omits
        (the one table: `backends.sim.scenario.mission_parameters`)."""
        from .sim.scenario import mission_parameters
        return mission_parameters(self.mission, self.waypoints(), self.ship, self.stand_off)

    def apply_to_scenario(self, scenario: dict[str, Any]) -> dict[str, Any]:
        """A copy of scenario data (``Scenario.as_dict()``) flying this mission: its mission
        section replaced, its ship moved here."""
        data = copy.deepcopy(scenario)
        data["mission"] = copy.deepcopy(self.mission)
        world = data.setdefault("world", {})
        world["ship"] = {"x": self.ship[0], "y": self.ship[1], "stand_off": self.stand_off}
        return data


@lru_cache(maxsize=1)
def _validator() -> Any:
    return schema_validator(data_file("schemas", "mission.schema.json"))


def _describe(value: Any) -> str:
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    return "nothing (null)" if value is None else repr(value)


def _schema_diagnostics(data: Any, locate: Locator) -> list[Diagnostic]:
    diags = nonfinite_diagnostics(data, locate, "mission")
    if diags:
        return diags
    names = {"number": "a number", "integer": "an integer", "string": "a string", "boolean": "true or false",
             "object": "a mapping", "array": "a list"}
    errors = sorted(_validator().iter_errors(data), key=lambda e: (list(map(str, e.absolute_path)), e.validator))
    seen: set[tuple[Any, ...]] = set()
    for err in errors:
        jp = tuple(err.absolute_path)
        where = path_text(jp) if jp else "the mission file"
        v = err.validator
        hint = None
        if v == "additionalProperties":
            allowed = sorted(err.schema.get("properties", {}))
            for extra in [k for k in err.instance if k not in err.schema.get("properties", {})]:
                if (jp, extra) in seen:
                    continue
                seen.add((jp, extra))
                diags.append(Diagnostic(f"unknown key '{extra}' in {where}", locate(jp, str(extra)),
                                        did_you_mean(str(extra), allowed) or "allowed here: " + ", ".join(allowed),
                                        code="mission"))
            continue
        if jp in seen:   # one error per place: the first says enough
            continue
        seen.add(jp)
        if v == "required":
            missing = [r for r in err.validator_value if r not in err.instance]
            msg = f"{where} is missing required key " + ", ".join(f"'{m}'" for m in missing)
            hint = f"add '{missing[0]}:'"
        elif v == "type":
            expected = err.validator_value if isinstance(err.validator_value, list) else [err.validator_value]
            msg = f"{where} must be " + " or ".join(names.get(t, str(t)) for t in expected) + \
                f", not {_describe(err.instance)}"
        elif v in ("minimum", "exclusiveMinimum", "maximum", "exclusiveMaximum"):
            op = {"minimum": ">=", "exclusiveMinimum": ">", "maximum": "<=", "exclusiveMaximum": "<"}[v]
            msg = f"{where} must be {op} {err.validator_value}, not {err.instance!r}"
        elif v == "anyOf" and jp == ("ship",):
            msg = "ship needs x and y (metres north/east of home) or lat and lon"
            hint = "e.g. ship: {x: 0, y: 0, stand_off: 20}"
        elif v == "anyOf" and "point" in str(err.schema.get("description", "")):
            msg = f"{where} must be a point: [north, east] metres from home, or {{lat: .., lon: ..}}"
            hint = "e.g. [40, -20] or {lat: -35.3632, lon: 149.1652}"
        elif v in ("minProperties", "maxProperties") and jp == ("survey",):
            msg = "survey needs exactly one of waypoints: or lawnmower:"
        else:
            msg = f"{where}: {err.message}"
        diags.append(Diagnostic(msg, locate(jp), hint, code="mission"))
    return diags


def _to_xy(point: Any, home: tuple[float, float] | None) -> tuple[float, float] | None:
    """[north, east] as it is, {lat, lon} in metres north/east of `home` (None without one)."""
    if isinstance(point, list):
        return float(point[0]), float(point[1])
    if home is None:
        return None
    lat0, lon0 = home
    north = math.radians(float(point["lat"]) - lat0) * EARTH_RADIUS
    east = math.radians(float(point["lon"]) - lon0) * EARTH_RADIUS * math.cos(math.radians(lat0))
    return round(north, 3), round(east, 3)


def loads_mission(text: str, path: str | Path | None = None) -> MissionFile:
    """Parse and validate mission YAML `text` (`path` names it in messages)."""
    p = Path(path) if path is not None else None
    data, nodes = compose(text, p)
    locate = Locator(nodes, p, text if p is None else None)
    if not isinstance(data, dict):
        raise LoadError([Diagnostic("a mission file must be a mapping (target_depth:, survey:, ship:, ...)",
                                    locate(()), "see docs/mavlink.md, 'The mission file'", code="mission")])
    diags = _schema_diagnostics(data, locate)
    if diags:
        raise LoadError(diags)
    home = (float(data["home"]["lat"]), float(data["home"]["lon"])) if "home" in data else None
    mission = {k: copy.deepcopy(v) for k, v in data.items() if k not in ("ship", "home", "name", "description")}
    no_home: list[tuple[Any, ...]] = []

    def xy(point: Any, jp: tuple[Any, ...]) -> list[float]:
        out = _to_xy(point, home)
        if out is None:
            no_home.append(jp)
            return [0.0, 0.0]
        return [out[0], out[1]]

    survey = mission["survey"]
    if "waypoints" in survey:
        survey["waypoints"] = [xy(w, ("survey", "waypoints", i)) for i, w in enumerate(survey["waypoints"])]
    else:
        survey["lawnmower"]["origin"] = xy(survey["lawnmower"]["origin"], ("survey", "lawnmower", "origin"))
    ship = data["ship"]
    ship_xy = xy([ship["x"], ship["y"]] if "x" in ship else {"lat": ship["lat"], "lon": ship["lon"]}, ("ship",))
    if no_home:
        raise LoadError([Diagnostic(f"{path_text(jp)} is a latitude/longitude but the mission file has no home",
                                    locate(jp), "add home: {lat: .., lon: ..} (the vehicle's home, its EKF origin)",
                                    code="mission") for jp in no_home])
    from .sim.survey import survey_waypoints
    if len(survey_waypoints(survey)) > 10_000:
        raise LoadError([Diagnostic("the survey has more than 10,000 waypoints", locate(("survey",)),
                                    "use a wider spacing", code="mission")])
    return MissionFile(mission=mission, ship=(ship_xy[0], ship_xy[1]), stand_off=float(ship.get("stand_off", 50.0)),
                       path=str(p) if p is not None else None, home=home,
                       extra={k: data[k] for k in ("name", "description") if k in data})


def load_mission(path: str | Path) -> MissionFile:
    """Load and validate the mission file at `path`.  Raises LoadError (located)."""
    p = Path(path)
    if not p.is_file():
        raise LoadError(f"mission file '{path}' not found", hint="give the path of a YAML mission file "
                        "(see docs/mavlink.md, 'The mission file')", code="file-not-found")
    return loads_mission(read_text(p, "mission file"), p)


#: mission parameters the shipped AUV nodes read in their code, not through a port
#: (plugins/auv.py: `_vertical` for the depth, `_plan` / `_target` / `_complete` for the survey)
CODE_READS: dict[str, tuple[str, ...]] = {
    "AdjustDepth": ("target_depth",), "AtTargetDepth": ("target_depth",),
    "MissionComplete": ("waypoints",), "AtTargetWaypoint": ("waypoints",), "GoToTargetWaypoint": ("waypoints",),
    "UpdateTargetWaypoint": ("waypoints",), "MissionFinalised": ("waypoints",), "ExecuteMission": ("waypoints",),
}
#: a key another one stands in for (a mission at constant altitude has no target depth)
ALTERNATIVES = {"target_depth": "target_altitude"}


def missing_parameters(tree: Any) -> list[str]:
    """The mission parameters `tree` reads from its blackboard (a port ``{key}`` naming one of
    `MISSION_KEYS`, or a shipped node's own read, `CODE_READS`) that are not on the blackboard
    before the first tick, sorted."""
    from ..nodes.base import _MISSING, _Pointer
    missing: set[str] = set()
    for node in tree.iter_nodes():
        for key in CODE_READS.get(getattr(node, "node_id", ""), ()):
            if all(node.blackboard.get(k, _MISSING) is _MISSING and node.blackboard.get("@" + k, _MISSING) is _MISSING
                   for k in (key, ALTERNATIVES.get(key, key))):
                missing.add(key)
        ports = getattr(node, "_ports", None) or {}
        for value in ports.values():
            if value.__class__ is _Pointer and value.key.lstrip("@") in MISSION_KEYS:
                if node.blackboard.get(value.key, _MISSING) is _MISSING:
                    missing.add(value.key.lstrip("@"))
    return sorted(missing)


def refuse_missing_parameters(tree: Any, file: str, sim: bool) -> None:
    """A LoadError (exit 2) naming the mission parameters `tree` reads that nothing provides:
    raised before the first tick, so nothing is armed or commanded."""
    missing = missing_parameters(tree)
    if missing:
        raise LoadError(f"{file}: the tree reads mission parameter(s) that nothing provides: " + ", ".join(missing),
                        hint="give --mission FILE (see docs/mavlink.md, 'The mission file')"
                             + ("" if sim else ", or --scenario NAME for a served simulator"),
                        code="missing-mission")


__all__ = ["refuse_missing_parameters", "MissionFile", "load_mission", "loads_mission", "missing_parameters", "MISSION_KEYS"]
