"""Scheduled things: state conditions, operator messages (comms) and faults.

A scenario's ``when:`` mapping becomes a predicate over the simulator; each
message and fault is a small state machine stepped by the simulator once per
step, drawing randomness only from the simulator's own `random.Random`.
"""

from __future__ import annotations

import math
import random
from typing import Any, Callable, Mapping, Protocol

from ..base import Message
from .survey import survey_waypoints
from .vehicle import SimVehicle
from .world import Obstacle, Shoal, World


class SimulatorView(Protocol):
    """What the scheduled things read and change of the simulator (`Simulator` is one): they
    name this face of it, not the class that steps them."""

    rng: random.Random
    world: World
    vehicle: SimVehicle
    links: dict[str, "Link"]
    delivered_kinds: set[str]
    active_fault_kinds: set[str]
    waypoints_reached: int
    _in_flight: list[tuple[float, "OperatorMessage", float]]

    @property
    def time(self) -> float: ...

    def _event(self, kind: str, detail: str, **data: Any) -> None: ...

    def replan(self, waypoints: Any) -> None: ...

    def link_down(self, name: str) -> bool: ...


Predicate = Callable[["SimulatorView"], bool]
EPS = 1e-9
SOUND_SPEED = 1500.0  # m/s, for acoustic travel time


def _true_altitude(sim: SimulatorView) -> float:
    v = sim.vehicle
    return sim.world.seabed(v._x, v._y) - v._depth


_GETTERS: dict[str, Callable[["SimulatorView"], Any]] = {
    "time": lambda s: s.time,
    "depth": lambda s: s.vehicle._depth,
    "altitude": _true_altitude,
    "speed": lambda s: s.vehicle._speed,
    "battery": lambda s: s.vehicle._battery,
    "ship_distance": lambda s: s.world.ship_distance(s.vehicle._x, s.vehicle._y),
}
_FLAGS: dict[str, Callable[["SimulatorView"], bool]] = {
    "at_surface": lambda s: s.vehicle.at_surface,
    "payload_on": lambda s: s.vehicle._payload_on,
    "compass_calibrated": lambda s: s.vehicle._compass_calibrated,
    "weight_dropped": lambda s: s.vehicle._weight_dropped,
}


def compile_condition(cond: Mapping[str, Any] | None, at: float | None = None) -> Predicate:
    """A predicate that holds when every key of `cond` holds (and time >= `at`, if given)."""
    tests: list[Predicate] = []
    if at is not None:
        t0 = float(at)
        tests.append(lambda s: s.time >= t0 - EPS)
    for key, value in (cond or {}).items():
        if key.endswith("_gt") or key.endswith("_lt"):
            getter = _GETTERS[key[:-3]]
            v = float(value)
            if key.endswith("_gt"):
                tests.append(lambda s, g=getter, v=v: g(s) > v)  # type: ignore[misc]
            else:
                tests.append(lambda s, g=getter, v=v: g(s) < v)  # type: ignore[misc]
        elif key in _FLAGS:
            flag, want = _FLAGS[key], bool(value)
            tests.append(lambda s, f=flag, w=want: f(s) == w)  # type: ignore[misc]
        elif key == "waypoint_reached":
            n = int(value)
            tests.append(lambda s, n=n: s.waypoints_reached >= n)  # type: ignore[misc]
        elif key == "message_delivered":
            tests.append(lambda s, k=str(value): k in s.delivered_kinds)  # type: ignore[misc]
        elif key == "fault_active":
            tests.append(lambda s, k=str(value): k in s.active_fault_kinds)  # type: ignore[misc]
        else:  # the schema rejects these; keep library callers honest too
            raise ValueError(f"unknown condition '{key}'")
    if not tests:
        return lambda s: True
    if len(tests) == 1:
        return tests[0]
    return lambda s: all(t(s) for t in tests)


class Trigger:
    """`at`/`when` plus `delay`: fires once, `delay` s after the condition first holds."""

    def __init__(self, spec: Mapping[str, Any]):
        self.pred = compile_condition(spec.get("when"), spec.get("at"))
        self.delay = float(spec.get("delay", 0.0))
        self.due: float | None = None
        self.fired = False

    def poll(self, sim: SimulatorView) -> bool:
        if self.fired:
            return False
        if self.due is None:
            if not self.pred(sim):
                return False
            self.due = sim.time + self.delay
        if sim.time >= self.due - EPS:
            self.fired = True
            return True
        return False


# ------------------------------------------------------------------------------------
# comms
# ------------------------------------------------------------------------------------

class Link:
    def __init__(self, name: str, spec: Mapping[str, Any], defaults: Mapping[str, float]):
        self.name = name
        self.range = float(spec.get("range", defaults["range"]))
        self.latency = float(spec.get("latency", defaults["latency"]))
        self.jitter = float(spec.get("jitter", defaults["jitter"]))
        self.loss = float(spec.get("loss", defaults["loss"]))

    def available(self, sim: SimulatorView) -> str | None:
        """None when the link works now, else why not."""
        v = sim.vehicle
        if sim.link_down(self.name):
            return f"{self.name} link down (fault)"
        if self.name == "wifi":
            if not v.at_surface:
                return "no Wi-Fi while submerged"
            if sim.world.ship_distance(v._x, v._y) > self.range:
                return "out of Wi-Fi range"
        else:
            if v.at_surface:
                return "no acoustic link at the surface"
            if self.slant_range(sim) > self.range:
                return "out of acoustic range"
        return None

    def slant_range(self, sim: SimulatorView) -> float:
        v = sim.vehicle
        return math.hypot(sim.world.ship_distance(v._x, v._y), v._depth)


LINK_DEFAULTS = {
    "wifi": {"range": 1000.0, "latency": 0.5, "jitter": 0.0, "loss": 0.0},
    "acoustic": {"range": 2000.0, "latency": 2.0, "jitter": 1.0, "loss": 0.0},
}


class OperatorMessage:
    """One scripted operator message: sent when its trigger fires, resent every `retry` s
    until one copy is delivered (at most `max_sends` times)."""

    def __init__(self, index: int, spec: Mapping[str, Any]):
        self.index = index
        self.kind = spec["kind"]
        self.channel = spec.get("channel", "wifi" if self.kind == "go" else "acoustic")
        self.trigger = Trigger(spec)
        self.retry = spec.get("retry")
        self.max_sends = int(spec.get("max_sends", 1000 if self.retry else 1))
        if "waypoints" in spec:
            self.waypoints = tuple((float(p[0]), float(p[1])) for p in spec["waypoints"])
        elif "survey" in spec:
            self.waypoints = tuple(survey_waypoints(spec["survey"]))
        else:
            self.waypoints = ()
        self.data = dict(spec.get("data", {}))
        self.sends = 0
        self.next_send: float | None = None
        self.delivered = False
        self.label = f"{self.kind} #{index + 1}"

    def poll(self, sim: SimulatorView) -> bool:
        """Send when due; True once the message is done with (delivered, or sent `max_sends`
        times): polling it again would never send it (the simulator stops polling it)."""
        if self.delivered or self.sends >= self.max_sends:
            return True
        if self.next_send is None:
            if self.trigger.poll(sim):
                self.send(sim)
        elif sim.time >= self.next_send - EPS:
            self.send(sim)
        return False

    def send(self, sim: SimulatorView) -> None:
        self.sends += 1
        self.next_send = sim.time + float(self.retry) if self.retry else math.inf
        link = sim.links[self.channel]
        # draw both numbers every send so the stream does not depend on the link state
        lost_draw, jitter_draw = sim.rng.random(), sim.rng.random()
        data = {"message": self.label, "channel": self.channel, "send": self.sends}
        sim._event("message_sent", f"operator sends '{self.kind}' ({self.channel})", **data)
        why = link.available(sim)
        if why is None and lost_draw < link.loss:
            why = "lost in transit"
        if why is not None:
            sim._event("message_lost", f"'{self.kind}' lost: {why}", reason=why, **data)
            return
        delay = link.latency + jitter_draw * link.jitter
        if self.channel == "acoustic":
            delay += link.slant_range(sim) / SOUND_SPEED
        sim._in_flight.append((sim.time + delay, self, sim.time))

    def arrive(self, sim: SimulatorView, sent_at: float) -> None:
        if self.delivered:
            return  # a resent copy of a message that already arrived
        link = sim.links[self.channel]
        data = {"message": self.label, "channel": self.channel}
        why = link.available(sim)
        if why is not None:
            sim._event("message_lost", f"'{self.kind}' lost on arrival: {why}", reason=why, **data)
            return
        self.delivered = True
        msg = Message(kind=self.kind, time_sent=sent_at, time_received=sim.time, channel=self.channel,
                      waypoints=self.waypoints, data=self.data)
        sim.vehicle._messages.append(msg)
        sim.delivered_kinds.add(self.kind)
        if self.waypoints:  # the new plan goes into the trace, so a plot can draw it
            data["waypoints"] = [list(p) for p in self.waypoints]
            sim.replan(self.waypoints)
        sim._event("message_delivered", f"'{self.kind}' received ({self.channel})",
                   latency=round(sim.time - sent_at, 3), **data)


# ------------------------------------------------------------------------------------
# faults
# ------------------------------------------------------------------------------------

FAULT_TEXT = {
    "leak": "leak", "prop_stuck": "propeller stuck", "actuator_stuck": "fin actuator stuck",
    "cannot_ascend": "cannot ascend", "cannot_descend": "cannot descend",
    "over_depth": "pushed over depth", "under_altitude": "seabed rises (under altitude)",
    "obstacle": "obstacle on the path", "low_battery": "low battery",
    "sensor_dropout": "sensor dropout", "comms_loss": "comms loss", "drop_weight_stuck": "drop weight stuck",
}


class Fault:
    """One scripted fault: injected when its trigger fires, cleared by `clears_at`,
    `clears_after` or `clears_when` (whichever comes first), if any."""

    def __init__(self, index: int, spec: Mapping[str, Any]):
        self.index = index
        self.kind: str = spec["kind"]
        self.spec = dict(spec)
        self.trigger = Trigger(spec)
        self.clear_pred = compile_condition(spec["clears_when"]) if "clears_when" in spec else None
        self.clears_at = spec.get("clears_at")
        self.clears_after = spec.get("clears_after")
        self.active = False
        self.done = False
        self.injected_at: float | None = None
        #: the fault has shown in the vehicle's readings (set by the simulator)
        self.detectable = False
        self.obstacle: Obstacle | None = None
        self.shoal: Shoal | None = None

    @property
    def label(self) -> str:
        extra = ""
        if self.kind == "sensor_dropout":
            extra = f" ({self.spec.get('sensor', 'altitude')})"
        elif self.kind == "comms_loss":
            extra = f" ({self.spec.get('channel', 'acoustic')})"
        elif self.kind == "drop_weight_stuck":
            extra = f" ({self.spec.get('mode', 'refused')})"
        return FAULT_TEXT[self.kind] + extra

    def poll(self, sim: SimulatorView) -> bool:
        """Step the state machine; True when the fault set changed."""
        if self.done:
            return False
        if not self.active:
            if self.trigger.poll(sim):
                self.inject(sim)
                return True
            return False
        t = sim.time
        if ((self.clears_at is not None and t >= float(self.clears_at) - EPS)
                or (self.clears_after is not None and self.injected_at is not None
                    and t >= self.injected_at + float(self.clears_after) - EPS)
                or (self.clear_pred is not None and self.clear_pred(sim))):
            self.clear(sim)
            return True
        return False

    def inject(self, sim: SimulatorView) -> None:
        self.active = True
        self.injected_at = sim.time
        v, w, s = sim.vehicle, sim.world, self.spec
        data: dict[str, Any] = {"fault": self.kind, "index": self.index}
        if self.kind == "obstacle":
            dist, r = float(s.get("distance", 15.0)), float(s.get("radius", 5.0))
            ox = v._x + math.cos(v._heading) * (dist + r)
            oy = v._y + math.sin(v._heading) * (dist + r)
            self.obstacle = Obstacle(ox, oy, r, name=f"injected obstacle {self.index + 1}", injected=True)
            w.obstacle_list.append(self.obstacle)
            data.update(x=round(ox, 2), y=round(oy, 2), radius=r)
        elif self.kind == "under_altitude":
            want = float(s.get("altitude", 0.5))
            current = w.seabed(v._x, v._y) - v._depth
            height = max(0.0, current - want)
            self.shoal = Shoal(v._x, v._y, float(s.get("radius", 30.0)), height)
            w.shoals.append(self.shoal)
            data.update(x=round(v._x, 2), y=round(v._y, 2), height=round(height, 2))
        elif self.kind == "low_battery":
            level = s.get("level", None if "drain" in s else 0.1)
            if level is not None:
                v._battery = min(v._battery, float(level))
            data.update(battery=round(v._battery, 4))
        sim._event("fault_injected", self.label, **data)

    def clear(self, sim: SimulatorView) -> None:
        self.active = False
        self.done = True
        if self.obstacle is not None and self.obstacle in sim.world.obstacle_list:
            sim.world.obstacle_list.remove(self.obstacle)
        if self.shoal is not None and self.shoal in sim.world.shoals:
            sim.world.shoals.remove(self.shoal)
        sim._event("fault_cleared", self.label + " cleared", fault=self.kind, index=self.index)
