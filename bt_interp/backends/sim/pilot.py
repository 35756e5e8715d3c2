"""A scripted pilot: the paper's mission as a plain state machine over `Vehicle`.

Not the behaviour tree: a reference controller for the simulator's tests and
benchmark (and a worked example of the interface).  It only reads and commands
a `Vehicle`, so it flies any backend.  Call `tick()` at the tree's rate.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

from ..base import Vehicle


class ScriptedPilot:
    """Transit away from the ship, wait for *go*, calibrate, payload on, dive, wait for
    *continue*, survey (accepting waypoint updates), surface, payload off.  Aborts (latched)
    on a leak, a stuck propeller or fin, lost buoyancy control, over depth or under altitude:
    drop the weight and surface."""

    def __init__(self, vehicle: Vehicle, mission: Mapping[str, Any] | None = None):
        self.v = vehicle
        self.m = dict(mission if mission is not None else vehicle.mission)
        self.phase = "away"
        self.aborted = False
        self.abort_reason: str | None = None
        self.waypoints = list(self.m.get("waypoints", []))
        self.index = 0
        self.visited: list[tuple[float, float]] = []
        self.log: list[str] = []
        sx, sy = self.m.get("ship", (0.0, 0.0))
        bearing = math.atan2(vehicle.y - sy, vehicle.x - sx)
        r = float(self.m.get("stand_off", 50.0)) + 10.0
        self.away_point = (sx + r * math.cos(bearing), sy + r * math.sin(bearing))

    @property
    def done(self) -> bool:
        return self.phase in ("finalised", "aborted_at_surface")

    def _set(self, phase: str) -> None:
        if phase != self.phase:
            self.log.append(phase)
            self.phase = phase

    def _unsafe(self) -> str | None:
        v, m = self.v, self.m
        if v.leak:
            return "leak"
        if not v.prop_ok:
            return "propeller stuck"
        if not v.actuator_ok:
            return "actuator stuck"
        if not v.can_ascend:
            return "cannot ascend"
        if not v.can_descend:
            return "cannot descend"
        if v.depth > float(m.get("max_depth", 20.0)):
            return "over depth"
        alt = v.altitude
        if alt is not None and not v.at_surface and alt < float(m.get("min_altitude", 1.0)):
            return "under altitude"
        if v.battery < float(m.get("min_battery", 0.0)):
            return "low battery"
        return None

    def tick(self) -> None:
        v, m = self.v, self.m
        if not self.aborted:
            why = self._unsafe()
            if why is not None:
                self.aborted, self.abort_reason = True, why
                self._set("abort")
        if self.aborted:
            v.drop_weight()
            if v.at_surface:
                v.hold()
                self._set("aborted_at_surface")
            else:
                v.surface()
            return
        tol = float(m.get("waypoint_tolerance", 1.5))
        by_altitude = "target_altitude" in m
        target = float(m["target_altitude"] if by_altitude else m.get("target_depth", 10.0))
        vertical = {"altitude": target} if by_altitude else {"depth": target}
        ph = self.phase
        if ph == "away":
            if v.distance_to(*self.away_point) <= tol:
                v.hold()
                self._set("wait_go")
            else:
                v.go_to(*self.away_point, depth=0.0)
        elif ph == "wait_go":
            if v.pop_message("go"):
                self._set("calibrate")
            else:
                v.hold()
        elif ph == "calibrate":
            if v.compass_calibrated:
                self._set("payload")
            else:
                v.calibrate_compass()
        elif ph == "payload":
            v.set_payload(True)
            self._set("dive")
        elif ph == "dive":
            now = v.altitude if by_altitude else v.depth
            if now is not None and abs(now - target) <= float(m.get("depth_tolerance", 0.5)):
                v.hold()
                self._set("wait_continue")
            elif by_altitude:
                v.go_to_altitude(target)
            else:
                v.go_to_depth(target)
        elif ph == "wait_continue":
            if v.pop_message("continue"):
                self._set("survey")
            else:
                v.hold()
        elif ph == "survey":
            update = v.pop_message("waypoints") or v.pop_proposal()
            if update is not None and update.waypoints:
                self.waypoints, self.index = list(update.waypoints), 0
            if v.pop_message("surface"):
                self.index = len(self.waypoints)
            if self.index >= len(self.waypoints):
                self._set("surface")
                return
            wx, wy = self.waypoints[self.index]
            if v.distance_to(wx, wy) <= tol:
                self.visited.append((wx, wy))
                self.index += 1
            else:
                v.go_to(wx, wy, **vertical)
        elif ph == "surface":
            if v.at_surface:
                v.hold()
                self._set("payload_off")
            else:
                v.surface()
        elif ph == "payload_off":
            v.set_payload(False)
            self._set("finalised")
        elif ph == "finalised":
            v.hold()


def fly(sim, rate: float = 10.0, time_limit: float | None = None) -> ScriptedPilot:
    """Fly `sim` (a `Simulator`) with a `ScriptedPilot` ticked at `rate` until done or timeout."""
    pilot = ScriptedPilot(sim.vehicle)
    limit = time_limit if time_limit is not None else (sim.time_limit or 7200.0)
    period = 1.0 / rate
    while not pilot.done and sim.time < limit - 1e-9:
        pilot.tick()
        sim.clock.sleep(period)
    return pilot
