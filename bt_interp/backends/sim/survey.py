"""A survey's waypoints: explicit, or a lawnmower's rows.  Pure geometry, used by the scenario
(its mission), the world (an anomaly's re-survey) and the events (a replan)."""

from __future__ import annotations

import math
from typing import Any, Mapping

Waypoint = tuple[float, float]


def survey_waypoints(survey: Mapping[str, Any]) -> list[Waypoint]:
    """Expand a survey (explicit ``waypoints`` or a ``lawnmower``) to a list of (x, y)."""
    if "waypoints" in survey:
        return [(float(p[0]), float(p[1])) for p in survey["waypoints"]]
    lm = survey["lawnmower"]
    return lawnmower(tuple(lm["origin"]), float(lm["length"]), float(lm["width"]),
                     float(lm["spacing"]), float(lm.get("heading", 0.0)))


def lawnmower(origin: tuple[float, float], length: float, width: float, spacing: float,
              heading: float = 0.0) -> list[Waypoint]:
    """Boustrophedon rows of `length` m along `heading`, stepping `spacing` m to the right,
    covering `width` m; starts at `origin`.  Two waypoints per row."""
    rows = int(math.floor(width / spacing + 1e-9)) + 1
    ux, uy = math.cos(heading), math.sin(heading)          # along the rows
    rx, ry = math.cos(heading + math.pi / 2), math.sin(heading + math.pi / 2)  # to the right
    ox, oy = float(origin[0]), float(origin[1])
    out: list[Waypoint] = []
    for i in range(rows):
        off = i * spacing
        a = (ox + rx * off, oy + ry * off)
        b = (a[0] + ux * length, a[1] + uy * length)
        out.extend([a, b] if i % 2 == 0 else [b, a])
    return [(round(x, 6), round(y, 6)) for x, y in out]


__all__ = ["Waypoint", "survey_waypoints", "lawnmower"]
