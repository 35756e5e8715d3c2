"""Realistic sensing, as scenario options (``sensing:``): fault sensors and navigation error.

By default every sensor is ideal (a fault is reported in the step it happens) and navigation
is the true position, which keeps the shipped scenarios' outcomes.  A scenario may ask for:

* ``sensing: {leak: {delay, debounce, false_alarm_rate, false_alarm_duration}}`` (also
  ``prop``, ``actuator``, ``buoyancy``): the raw reading follows the physical state ``delay``
  s late; spurious raw alarms come at ``false_alarm_rate`` per hour and last
  ``false_alarm_duration`` s; the sensor reports a new value only once the raw reading has
  held it for ``debounce`` s (a debounce longer than an alarm filters it out).
* ``sensing: {navigation: {drift, drift_heading, fix_at_surface}}``: submerged, the position
  estimate (`Vehicle.x`, `.y`) drifts by ``drift`` metres per metre travelled, in the
  direction ``drift_heading``; a GPS fix at the surface resets it.

Random draws (false alarms, the drift direction when not given) come from the simulator's
own `random.Random`, and only when the option is set, so a scenario without ``sensing:``
draws exactly the numbers it drew before.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any, Mapping

EPS = 1e-9

#: sensor name -> the health flags it reports (SimVehicle attribute, True meaning "fault")
CHANNELS = ("leak", "prop", "actuator", "buoyancy")


class FaultSensor:
    """One binary fault sensor: detection delay, debounce and false alarms."""

    def __init__(self, name: str, spec: Mapping[str, Any]):
        self.name = name
        self.delay = float(spec.get("delay", 0.0))
        self.debounce = float(spec.get("debounce", 0.0))
        self.rate = float(spec.get("false_alarm_rate", 0.0)) / 3600.0   # per second
        self.duration = float(spec.get("false_alarm_duration", 1.0))
        self.reported = False
        self._history: deque = deque()
        self._since: float | None = None
        self._alarm_until = -math.inf

    def update(self, truth: bool, t: float, h: float, rng) -> tuple[bool, bool]:
        """The reported value after a step of `h` s ending at `t`; and whether a false alarm began."""
        alarm = False
        if self.rate > 0.0 and rng.random() < self.rate * h:
            alarm = t >= self._alarm_until
            self._alarm_until = t + self.duration
        raw_now = truth or t < self._alarm_until - EPS
        if self.delay > 0.0:
            hist = self._history
            hist.append((t, raw_now))
            cutoff = t - self.delay + EPS
            while len(hist) > 1 and hist[1][0] <= cutoff:
                hist.popleft()
            raw = hist[0][1] if hist[0][0] <= cutoff else False
        else:
            raw = raw_now
        if raw != self.reported:
            if self._since is None:
                self._since = t
            if t - self._since >= self.debounce - EPS:
                self.reported, self._since = raw, None
        else:
            self._since = None
        return self.reported, alarm


class Navigation:
    """Dead-reckoning error: grows with the distance travelled submerged, reset by a surface fix."""

    def __init__(self, spec: Mapping[str, Any], rng):
        self.drift = float(spec.get("drift", 0.0))
        heading = spec.get("drift_heading")
        self.heading = float(heading) if heading is not None else rng.uniform(-math.pi, math.pi)
        self.fix_at_surface = bool(spec.get("fix_at_surface", True))
        self.ex = 0.0
        self.ey = 0.0

    @property
    def error(self) -> float:
        return math.hypot(self.ex, self.ey)

    def update(self, moved: float, submerged: bool, gps: bool) -> None:
        if submerged:
            self.ex += self.drift * moved * math.cos(self.heading)
            self.ey += self.drift * moved * math.sin(self.heading)
        elif gps and self.fix_at_surface:
            self.ex = self.ey = 0.0


def sensors_from(spec: Mapping[str, Any] | None) -> dict[str, FaultSensor]:
    spec = spec or {}
    return {name: FaultSensor(name, spec[name]) for name in CHANNELS if name in spec}


__all__ = ["FaultSensor", "Navigation", "sensors_from", "CHANNELS"]
