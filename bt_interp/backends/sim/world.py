"""The simulated world: seabed, ship, currents, obstacles and the anomaly.

Everything here is a pure function of the scenario and of positions; the only
state is the list of obstacles and shoals that faults add and remove.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

from .survey import Waypoint, lawnmower, survey_waypoints


#: the ship's footprint radius and hull draft when the scenario does not give them, m
SHIP_RADIUS = 25.0
SHIP_DRAFT = 3.0


class AnalyticBathymetry:
    """Seabed depth = depth + slope·(x, y) - hills + ripple, clamped to >= 0.1 m.

    hills: Gaussian bumps ``height`` m high with ``radius`` the 1/e distance.
    ripple: sand waves ``amplitude`` m, ``wavelength`` m, crests across ``heading``.
    """

    def __init__(self, spec: Mapping[str, Any]):
        self.base = float(spec["depth"])
        slope = spec.get("slope", {})
        self.sn, self.se = float(slope.get("north", 0.0)), float(slope.get("east", 0.0))
        self.hills = [(float(h["x"]), float(h["y"]), 1.0 / float(h["radius"]) ** 2, float(h["height"]))
                      for h in spec.get("hills", [])]
        r = spec.get("ripple")
        if r:
            k = 2.0 * math.pi / float(r["wavelength"])
            hd = float(r.get("heading", 0.0))
            self.ripple: tuple[float, float, float] | None = (float(r["amplitude"]), k * math.cos(hd),
                                                               k * math.sin(hd))
        else:
            self.ripple = None

    def __call__(self, x: float, y: float) -> float:
        d = self.base + self.sn * x + self.se * y
        for hx, hy, inv_r2, height in self.hills:
            d -= height * math.exp(-((x - hx) ** 2 + (y - hy) ** 2) * inv_r2)
        if self.ripple is not None:
            a, kx, ky = self.ripple
            d += a * math.sin(kx * x + ky * y)
        return d if d > 0.1 else 0.1


_GRID_HEADERS = ("ncols", "nrows", "xllcorner", "yllcorner", "xllcenter", "yllcenter", "cellsize",
                 "nodata_value")


class GridBathymetry:
    """A regular grid with bilinear interpolation (clamped at the edges).

    `values[i][j]` is the seabed depth (m, positive down) at x = x0 + i·cell
    (north), y = y0 + j·cell (east).  Files are ESRI ASCII grids (``.asc``): the
    header ``ncols nrows xllcorner yllcorner cellsize [NODATA_value]`` then
    `nrows` rows from north to south; columns run east.  As in the format,
    ``xll*`` is the easting and ``yll*`` the northing of the lower-left corner
    (``xllcenter``/``yllcenter`` are also read).
    """

    def __init__(self, x0: float, y0: float, cell: float, values: list[list[float]]):
        if len(values) < 2 or len(values[0]) < 2:
            raise ValueError("a grid needs at least 2 x 2 values")
        self.x0, self.y0, self.cell = float(x0), float(y0), float(cell)
        self.values = values
        self.ni, self.nj = len(values), len(values[0])

    #: the largest grid file read, and the most cells a grid may have
    MAX_BYTES = 16 << 20
    MAX_CELLS = 4_000_000

    @classmethod
    def load(cls, path: str | Path, positive: str = "down") -> "GridBathymetry":
        """Read an ESRI ASCII grid (a regular file of at most MAX_BYTES).  ValueError says what
        is wrong and on which line, never what the line holds (the file may not be a grid)."""
        from ...core.confine import read_regular
        from ...core.errors import LoadError
        try:
            data = read_regular(str(path), None, "bathymetry grid", cls.MAX_BYTES)
        except LoadError as exc:
            raise ValueError(exc.message) from None
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError:
            raise ValueError("not UTF-8 text") from None
        header: dict[str, float] = {}
        rows: list[list[float]] = []
        for lineno, line in enumerate(text.splitlines(), 1):
            parts = line.split()
            if not parts or parts[0].startswith("#"):
                continue
            if parts[0][0].isalpha():
                name = parts[0].lower()
                if len(parts) != 2 or name not in _GRID_HEADERS:
                    raise ValueError(f"line {lineno}: header lines are 'name value' with name one of "
                                     + ", ".join(_GRID_HEADERS))
                try:
                    header[name] = float(parts[1])
                except ValueError:
                    raise ValueError(f"line {lineno}: the {name} value is not a number") from None
                if not math.isfinite(header[name]):
                    raise ValueError(f"line {lineno}: the {name} value is not a finite number")
                continue
            if "ncols" not in header or "nrows" not in header:
                raise ValueError(f"line {lineno}: the header (ncols, nrows, cellsize) must come first")
            try:
                row = [float(v) for v in parts]
            except ValueError:
                raise ValueError(f"line {lineno}: values must be numbers") from None
            if not all(math.isfinite(v) for v in row):
                raise ValueError(f"line {lineno}: values must be finite numbers")
            rows.append(row)
            if len(rows) > header["nrows"]:
                break
        for key in ("ncols", "nrows", "cellsize"):
            if key not in header:
                raise ValueError(f"missing header '{key}'")
        if not (2 <= header["ncols"] <= cls.MAX_CELLS and 2 <= header["nrows"] <= cls.MAX_CELLS
                and header["ncols"] * header["nrows"] <= cls.MAX_CELLS and header["ncols"].is_integer()
                and header["nrows"].is_integer()):
            raise ValueError(f"ncols and nrows must be whole numbers >= 2 with at most {cls.MAX_CELLS:,} cells")
        if not header["cellsize"] > 0:
            raise ValueError("cellsize must be > 0")
        for key in ("ncols", "nrows", "cellsize"):
            if key not in header:
                raise ValueError(f"missing header '{key}'")
        ncols, nrows, cell = int(header["ncols"]), int(header["nrows"]), header["cellsize"]
        if len(rows) != nrows or any(len(r) != ncols for r in rows):
            raise ValueError(f"expected {nrows} rows of {ncols} values, found {len(rows)} rows")
        if "xllcenter" in header:
            east0, north0 = header["xllcenter"], header.get("yllcenter", 0.0)
        else:
            east0 = header.get("xllcorner", 0.0) + cell / 2
            north0 = header.get("yllcorner", 0.0) + cell / 2
        nodata = header.get("nodata_value")
        sign = 1.0 if positive == "down" else -1.0
        # file rows are north→south; our index i runs north-ward from the south edge
        values = []
        for r in reversed(rows):
            values.append([sign * v if v != nodata else math.nan for v in r])
        if any(math.isnan(v) for r in values for v in r):
            raise ValueError("NODATA cells are not supported in a simulator grid")
        return cls(north0, east0, cell, values)

    def __call__(self, x: float, y: float) -> float:
        fi = (x - self.x0) / self.cell
        fj = (y - self.y0) / self.cell
        imax, jmax = self.ni - 1, self.nj - 1
        fi = 0.0 if fi < 0.0 else (imax if fi > imax else fi)
        fj = 0.0 if fj < 0.0 else (jmax if fj > jmax else fj)
        i, j = int(fi), int(fj)
        if i >= imax:
            i = imax - 1
        if j >= jmax:
            j = jmax - 1
        ti, tj = fi - i, fj - j
        v = self.values
        a = v[i][j] + (v[i][j + 1] - v[i][j]) * tj
        b = v[i + 1][j] + (v[i + 1][j + 1] - v[i + 1][j]) * tj
        return a + (b - a) * ti


def make_bathymetry(spec: Mapping[str, Any]) -> Callable[[float, float], float]:
    if "grid" in spec:
        return GridBathymetry.load(spec["grid"], spec.get("positive", "down"))
    return AnalyticBathymetry(spec)


@dataclass
class Obstacle:
    x: float
    y: float
    radius: float
    name: str = ""
    injected: bool = False

    def as_tuple(self) -> tuple[float, float, float]:
        return (self.x, self.y, self.radius)


@dataclass
class Shoal:
    """A Gaussian rise of the seabed added by an under-altitude fault."""

    x: float
    y: float
    radius: float
    height: float


@dataclass
class Anomaly:
    x: float
    y: float
    radius: float
    threshold: float = 0.5
    noise: float = 0.02
    survey: list[Waypoint] = field(default_factory=list)

    def reading(self, x: float, y: float) -> float:
        """Noise-free sensor reading in [0, 1]: 1 at the centre, e^-1 at `radius`."""
        return math.exp(-((x - self.x) ** 2 + (y - self.y) ** 2) / (self.radius * self.radius))


class World:
    """Ship, seabed, current, obstacles, anomaly and the primary survey plan."""

    def __init__(self, scenario_data: Mapping[str, Any], waypoints: list[Waypoint]):
        w = scenario_data["world"]
        ship = w["ship"]
        self.ship: Waypoint = (float(ship["x"]), float(ship["y"]))
        self.stand_off = float(ship.get("stand_off", 50.0))
        #: the ship's footprint (m) and the hull's draft (m): surfacing inside the footprint, or meeting
        #: the hull submerged, is harm
        self.ship_radius = float(ship.get("radius", SHIP_RADIUS))
        self.ship_draft = float(ship.get("draft", SHIP_DRAFT))
        self._seabed = make_bathymetry(w["bathymetry"])
        cur = w.get("current", {})
        self.current: tuple[float, float] = (float(cur.get("north", 0.0)), float(cur.get("east", 0.0)))
        self.obstacle_list: list[Obstacle] = [
            Obstacle(float(o["x"]), float(o["y"]), float(o["radius"]), o.get("name", f"obstacle {i + 1}"))
            for i, o in enumerate(w.get("obstacles", []))]
        self.shoals: list[Shoal] = []
        self.waypoints: list[Waypoint] = list(waypoints)
        a = w.get("anomaly")
        if a:
            if "survey" in a:
                alt = survey_waypoints(a["survey"])
            else:  # a small lawnmower centred on the anomaly
                r = float(a["radius"])
                alt = lawnmower((float(a["x"]) - 1.5 * r, float(a["y"]) - 1.5 * r), 3 * r, 3 * r, r)
            self.anomaly_spec: Anomaly | None = Anomaly(
                float(a["x"]), float(a["y"]), float(a["radius"]), float(a.get("threshold", 0.5)),
                float(a.get("noise", 0.02)), alt)
        else:
            self.anomaly_spec = None

    # ---- plotting-friendly views -------------------------------------------------
    @property
    def obstacles(self) -> list[tuple[float, float, float]]:
        """(x, y, radius) of every obstacle present now (scenario and injected)."""
        return [o.as_tuple() for o in self.obstacle_list]

    @property
    def anomaly(self) -> tuple[float, float, float] | None:
        a = self.anomaly_spec
        return (a.x, a.y, a.radius) if a else None

    def seabed(self, x: float, y: float) -> float:
        """Seabed depth (m, positive down) at (x, y), including injected shoals."""
        d = self._seabed(x, y)
        for s in self.shoals:
            d -= s.height * math.exp(-((x - s.x) ** 2 + (y - s.y) ** 2) / (s.radius * s.radius))
        return d if d > 0.1 else 0.1

    def ship_distance(self, x: float, y: float) -> float:
        return math.hypot(x - self.ship[0], y - self.ship[1])

    def obstacle_ahead(self, x: float, y: float, heading: float, look_ahead: float,
                       half_width: float) -> float | None:
        """Distance along `heading` to the first obstacle whose circle (grown by `half_width`)
        the ray from (x, y) meets within `look_ahead`; None when the way is clear."""
        if not self.obstacle_list:
            return None
        ux, uy = math.cos(heading), math.sin(heading)
        best = None
        for o in self.obstacle_list:
            dx, dy = o.x - x, o.y - y
            along = dx * ux + dy * uy
            r = o.radius + half_width
            across2 = dx * dx + dy * dy - along * along
            if across2 > r * r:
                continue
            half_chord = math.sqrt(r * r - across2)
            enter = along - half_chord
            if along + half_chord < 0.0:
                continue                      # behind the vehicle
            dist = enter if enter > 0.0 else 0.0
            if dist <= look_ahead and (best is None or dist < best):
                best = dist
        return best

    def inside_obstacle(self, x: float, y: float) -> Obstacle | None:
        for o in self.obstacle_list:
            if (o.x - x) ** 2 + (o.y - y) ** 2 < o.radius * o.radius:
                return o
        return None

    def as_dict(self) -> dict[str, Any]:
        return {"ship": list(self.ship), "stand_off": self.stand_off, "ship_radius": self.ship_radius,
                "current": list(self.current),
                "obstacles": [list(o) for o in self.obstacles],
                "waypoints": [list(w) for w in self.waypoints],
                "anomaly": list(self.anomaly) if self.anomaly else None}
