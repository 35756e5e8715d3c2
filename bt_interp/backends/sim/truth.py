"""What the survey achieved at the TRUE position: the simulator's measure of waypoints and track.

The tree steers by where the vehicle believes it is (`SimVehicle.x`, `.y`: the true position plus
the navigation error, `sensing.Navigation`); the verdict must say where it really went.
`TruthMeter` follows the survey plan the vehicle was given (the scenario's waypoints, replaced by
an operator's replan or the on-board autonomy's proposal) one waypoint at a time:

* a waypoint is **reached** when the true position comes within the mission's
  ``waypoint_tolerance`` of it (event ``waypoint_reached``);
* it is **passed** when the believed position comes within the tolerance: that is when the tree
  moves on to the next one.  The vehicle's way may still carry it within the tolerance after
  that; once its true distance grows again, a waypoint passed but not reached is **missed**
  (event ``waypoint_missed``, with the closest true approach and the navigation error);
* while the vehicle steers for the current waypoint (``go_to`` it), its true distance from the
  planned leg (the segment from the previous waypoint of the same plan) is the track error.

With ideal navigation (no ``sensing.navigation``) passing and reaching are the same step, and the
count is the one the simulator always gave.  A tree that moves on by a wider tolerance than the
mission's leaves the meter waiting at that waypoint; the verdict then counts every waypoint the
tree believed it visited and the meter did not see reached as missed (`bt_interp.run.verdict`).  `summary()` is merged into `Simulator.summary()`:

``waypoints_reached``   waypoints reached at the true position
``waypoints_passed``    waypoints passed (the believed position within tolerance); the runner
                        adds the tree's own count, ``waypoints_believed``
``waypoints_missed``    passed but not reached (one still being judged at the end counts)
``waypoint_miss_max``   m, the largest closest true approach over the waypoints passed (None: none)
``nav_error_max``       m, the largest navigation error at a waypoint passed (None: none)
``nav_error_end``       m, the navigation error at the end, before any surface fix reset it
``track_error_max``     m, the largest true distance from the planned leg being flown (None: none)
``waypoint_tolerance``  m, the tolerance these are judged against
``waypoint_log``        per waypoint passed: ``n`` (its place in the order flown), ``x``, ``y``,
                        ``miss`` (closest true approach, m), ``nav_error`` (m), ``reached``
"""

from __future__ import annotations

import math
from typing import Any, Callable, Sequence

Point = tuple[float, float]
#: the sink for the meter's events: `Simulator._event(kind, detail, **data)`
EventSink = Callable[..., None]


class TruthMeter:
    """Measures the survey at the true position (see the module docstring)."""

    def __init__(self, waypoints: Sequence[Sequence[float]], tolerance: float, event: EventSink) -> None:
        self.tolerance = float(tolerance)
        self._tol2 = self.tolerance * self.tolerance
        self._event = event
        self.route: tuple[Point, ...] = ()
        self.index = 0
        self.reached = 0
        self.passed = 0
        self.missed = 0
        self.track_error_max: float | None = None
        self.log: list[dict[str, Any]] = []
        self._best2 = math.inf
        self._hit = False
        #: a waypoint passed but not yet reached: [its log entry, x, y, closest d², last d²]
        self._pending: list[Any] | None = None
        self._nav_last = 0.0      # the last nonzero navigation error seen (a surface fix zeroes it)
        self._set_route(waypoints)

    def _set_route(self, waypoints: Sequence[Sequence[float]]) -> None:
        self.route = tuple((float(p[0]), float(p[1])) for p in waypoints)
        self.index = 0
        self._best2 = math.inf
        self._hit = False

    def replan(self, waypoints: Sequence[Sequence[float]]) -> None:
        """A new plan replaces what is left of the current one (the counts go on)."""
        self._set_route(waypoints)

    def step(self, x: float, y: float, ex: float, ey: float, goal: Point | None) -> None:
        """One simulator step: the true position (`x`, `y`), the navigation error (`ex`, `ey`: the
        believed position is the true one plus it) and the point the vehicle steers for (None:
        not steering for a point)."""
        if ex or ey:
            self._nav_last = math.hypot(ex, ey)
        if self._pending is not None:
            self._follow(x, y)
        route = self.route
        i = self.index
        if i >= len(route):
            return
        tx, ty = route[i]
        dx, dy = x - tx, y - ty
        d2 = dx * dx + dy * dy
        if d2 < self._best2:
            self._best2 = d2
        tol2 = self._tol2
        n = self.passed + 1
        if not self._hit and d2 <= tol2:
            self._hit = True
            self.reached += 1
            self._event("waypoint_reached", f"survey waypoint {n} reached", index=n, x=tx, y=ty)
        if ex or ey:
            bx, by = dx + ex, dy + ey
            passed = bx * bx + by * by <= tol2
        else:
            passed = d2 <= tol2
        if i > 0 and goal is not None and goal[0] == tx and goal[1] == ty:
            off = _segment_distance(x, y, route[i - 1], route[i])
            if self.track_error_max is None or off > self.track_error_max:
                self.track_error_max = off
        if passed:
            miss = math.sqrt(self._best2)
            nav = math.hypot(ex, ey)
            self.log.append({"n": n, "x": tx, "y": ty, "miss": round(miss, 2), "nav_error": round(nav, 2),
                             "reached": self._hit})
            self.passed = n
            if not self._hit:
                if self._pending is not None:       # (two passes in one step: judge the first now)
                    self._judge()
                self._pending = [self.log[-1], tx, ty, self._best2, d2]
            self.index = i + 1
            self._best2 = math.inf
            self._hit = False

    def _follow(self, x: float, y: float) -> None:
        """The waypoint passed but not reached: reached after all, or missed once the true distance
        grows again."""
        p = self._pending
        assert p is not None
        entry, tx, ty, best2, last2 = p
        d2 = (x - tx) ** 2 + (y - ty) ** 2
        if d2 < best2:
            p[3] = best2 = d2
            entry["miss"] = round(math.sqrt(d2), 2)
        if d2 <= self._tol2:
            entry["reached"] = True
            self.reached += 1
            self._pending = None
            self._event("waypoint_reached", f"survey waypoint {entry['n']} reached", index=entry["n"], x=tx, y=ty)
        elif d2 > last2:
            self._judge()
        else:
            p[4] = d2

    def _judge(self) -> None:
        p = self._pending
        assert p is not None
        self._pending = None
        entry = p[0]
        self.missed += 1
        self._event("waypoint_missed",
                    f"survey waypoint {entry['n']} missed: the vehicle believed it was there, it passed "
                    f"{entry['miss']:.1f} m from it (tolerance {self.tolerance:g} m, navigation error "
                    f"{entry['nav_error']:.1f} m)", index=entry["n"], x=p[1], y=p[2], miss=entry["miss"],
                    nav_error=entry["nav_error"])

    def summary(self) -> dict[str, Any]:
        log = self.log
        return {"waypoints_reached": self.reached, "waypoints_passed": self.passed,
                # a waypoint passed and not (yet) reached when the run ends counts as missed
                "waypoints_missed": self.missed + (self._pending is not None),
                "waypoint_miss_max": max((w["miss"] for w in log), default=None),
                "nav_error_max": max((w["nav_error"] for w in log), default=None),
                "nav_error_end": round(self._nav_last, 2),
                "track_error_max": None if self.track_error_max is None else round(self.track_error_max, 2),
                "waypoint_tolerance": self.tolerance,
                "waypoint_log": [dict(w) for w in log]}


def _segment_distance(x: float, y: float, a: Point, b: Point) -> float:
    """Distance from (x, y) to the segment from `a` to `b`."""
    ax, ay = a
    vx, vy = b[0] - ax, b[1] - ay
    wx, wy = x - ax, y - ay
    L2 = vx * vx + vy * vy
    t = (wx * vx + wy * vy) / L2 if L2 > 0.0 else 0.0
    t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
    return math.hypot(wx - t * vx, wy - t * vy)


__all__ = ["TruthMeter"]
