"""The vehicle interface: everything a plugin may read from or ask of a vehicle.

Plugins (the paper's conditions and actions) talk to a `Vehicle` and to nothing
else, so a team can fly the same trees on its own vehicle or middleware (ROS 2,
MOOS-IvP, LSTS IMC) by writing one adapter class; the built-in simulator
(`bt_interp.backends.sim`) is one such adapter.

Conventions (shared by every backend):

* Frame: a local tangent plane.  ``x`` is metres **north** of the origin,
  ``y`` metres **east**; ``depth`` is metres **below the surface** (positive
  down, 0 at the surface).  ``heading`` is radians clockwise from north
  (0 = north, pi/2 = east), wrapped to [-pi, pi).
* ``battery`` is a **fraction** in [0, 1] (1 = full), never a percentage.
* A missing or stale reading is ``None`` (an altimeter without bottom lock, a
  failed sensor), never a last-known value: the plugins treat it as unsafe for
  the checks that need it (AltitudeOkay fails after a grace period).
* State members are read-only properties; reading them never changes the
  vehicle.  A backend updates them between ticks (the simulator: once per
  simulation step).
* Commands are set-points, not blocking calls: each returns at once and the
  vehicle works towards the latest one.  Repeating the same command every tick
  is cheap and harmless (the simulator logs only changes).  A new motion
  command replaces the previous one.
* Operator messages and autonomy proposals are queues: a message stays queued
  until a plugin pops it, so a condition can peek (`has_message`) and the
  action that handles it can consume it (`pop_message`).

A backend is selected by the CLI with ``--sim`` (the simulator), ``--backend NAME`` (a
`BackendFactory` registered in the entry-point group ``bt_interp.backends``: ``sim``,
``mavlink``, ``null`` and any installed package's) or ``--backend MODULE:FACTORY``: see `Backend`
for what a backend is, `BACKEND_FEATURES` for what it may declare beyond that, and
``docs/backends.md`` for a walk-through.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Protocol, runtime_checkable

from ..engine.clock import Clock  # the one Clock protocol; a backend's `clock` is one (its sleep advances its world)

Waypoint = tuple[float, float]

#: the message kinds the shipped plugins understand (a backend may deliver others)
MESSAGE_KINDS = ("go", "continue", "surface", "waypoints", "abort")

#: the readings a backend may supply (`Vehicle.capabilities`), by name:
#: ``position`` (x, y), ``depth``, ``altitude``, ``heading``, ``speed``, ``battery``, ``gps``,
#: ``leak``, ``prop`` (prop_ok), ``actuator`` (actuator_ok), ``buoyancy`` (can_ascend, can_descend),
#: ``sonar`` (obstacle_ahead, obstacle_distance)
CAPABILITIES = frozenset({"position", "depth", "altitude", "heading", "speed", "battery", "gps", "leak", "prop",
                          "actuator", "buoyancy", "sonar"})


#: what a backend may offer beyond the required members, declared in `Backend.features` (the
#: runner reads the declaration; it probes nothing):
#: ``events``: ``add_listener(fn)`` calls ``fn(event)`` for every event from then on;
#: ``summary``: ``summary() -> dict``, the run's summary numbers;
#: ``close``: ``close()``, called once the run is over (a live link stops its thread);
#: ``start``: ``start()``, called once the tree is loaded and checked, before the first tick (a live
#: link connects only then);
#: ``expiry``: ``expired``, True once the backend's time limit is reached (the run ends "timed out");
#: ``mission``: ``mission``, the mission parameters that seed the tree's blackboard;
#: ``mission_hook``: ``mission_hook(context)``, the mission rules its missions follow when the
#: plugins declare none (`bt_interp.core.mission`);
#: ``scenario``: ``scenario.name`` and ``seed``, the scenario flown and the seed used (the trace's
#: run record)
BACKEND_FEATURES = frozenset({"events", "summary", "close", "start", "expiry", "mission", "mission_hook",
                              "scenario"})


@dataclass(frozen=True)
class Message:
    """One operator message (or one autonomy proposal) as the vehicle received it.

    kind:          ``"go"`` (start: dive), ``"continue"`` (start the survey),
                   ``"surface"`` (go to the surface), ``"waypoints"`` (replace the
                   survey's remaining waypoints with `waypoints`), ``"abort"``.
    time_sent:     when the operator (or the on-board detector) issued it, seconds
                   on the backend's clock.
    time_received: when it reached the vehicle (``time_sent`` + latency).
    channel:       ``"wifi"`` (surface link), ``"acoustic"`` (submerged modem) or
                   ``"autonomy"`` (an on-board proposal).
    waypoints:     for ``"waypoints"``: the new survey, a tuple of (x, y) in metres.
    data:          anything else the sender attached (e.g. ``{"depth": 8.0}``,
                   ``{"reason": "anomaly"}``).
    """

    kind: str
    time_sent: float = 0.0
    time_received: float = 0.0
    channel: str = "acoustic"
    waypoints: tuple[Waypoint, ...] = ()
    data: Mapping[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "time_sent": self.time_sent, "time_received": self.time_received,
                "channel": self.channel, "waypoints": [list(w) for w in self.waypoints],
                "data": dict(self.data)}


@runtime_checkable
class Vehicle(Protocol):
    """What plugins read from and command to a vehicle.  Units: SI, frame: see the module docstring.

    Every state member is a property that changes only when the backend
    advances (simulator: each step); every command returns immediately.
    """

    # ---- what the backend can sense --------------------------------------------------
    #: the readings this backend has a source for (names from `CAPABILITIES`).  A reading it
    #: has no source for is not a reading: a safety check that needs it is *unmonitored* (it
    #: passes, and the run says so), and `btrun validate --safety --backend NAME` warns about it.
    #: A reading it has a source for may still be missing now (None: dropout, stale, lost link).
    #: `capabilities_of` gives the documented default for a backend written before this member.
    capabilities: frozenset[str]

    # ---- navigation -------------------------------------------------------------
    @property
    def x(self) -> float:
        """Metres north of the origin (navigation estimate)."""
        ...

    @property
    def y(self) -> float:
        """Metres east of the origin (navigation estimate)."""
        ...

    @property
    def depth(self) -> float:
        """Metres below the surface, positive down; 0.0 at the surface."""
        ...

    @property
    def altitude(self) -> float | None:
        """Metres above the seabed from the altimeter/DVL; None when the sensor has no
        bottom lock (dropout, out of range)."""
        ...

    @property
    def heading(self) -> float:
        """Radians clockwise from north, in [-pi, pi)."""
        ...

    @property
    def speed(self) -> float:
        """Forward speed through the water, m/s (>= 0)."""
        ...

    @property
    def at_surface(self) -> bool:
        """True when the vehicle is at the surface (depth below the backend's surface threshold)."""
        ...

    @property
    def gps_fix(self) -> bool:
        """True while a GPS fix is available (only ever at the surface)."""
        ...

    # ---- health ---------------------------------------------------------------
    @property
    def battery(self) -> float:
        """State of charge as a fraction in [0, 1]."""
        ...

    @property
    def leak(self) -> bool:
        """True while a leak sensor reports water inside the hull."""
        ...

    @property
    def prop_ok(self) -> bool:
        """False while the propeller is stuck (commanded speed has no effect)."""
        ...

    @property
    def actuator_ok(self) -> bool:
        """False while a fin/rudder actuator is stuck (no steering, no fin depth control)."""
        ...

    @property
    def can_ascend(self) -> bool:
        """False while the buoyancy/fin system cannot make the vehicle rise."""
        ...

    @property
    def can_descend(self) -> bool:
        """False while the buoyancy/fin system cannot make the vehicle dive."""
        ...

    @property
    def weight_dropped(self) -> bool:
        """True once the drop weight has been released (irreversible)."""
        ...

    @property
    def payload_on(self) -> bool:
        """True while the science payload is powered."""
        ...

    @property
    def compass_calibrated(self) -> bool:
        """True once an in-water compass calibration has completed."""
        ...

    @property
    def compass_calibrating(self) -> bool:
        """True while a calibration started by `calibrate_compass` is in progress."""
        ...

    # ---- perception -----------------------------------------------------------
    @property
    def obstacle_ahead(self) -> bool:
        """True when the forward sonar sees an obstacle on the current heading within its look-ahead."""
        ...

    @property
    def obstacle_distance(self) -> float | None:
        """Metres to the nearest obstacle ahead, None when `obstacle_ahead` is False."""
        ...

    # ---- mission configuration ------------------------------------------------
    @property
    def mission(self) -> Mapping[str, Any]:
        """Mission parameters known to the backend (from the scenario or vehicle config), to seed
        a tree's blackboard.  Keys (any may be missing): ``target_depth`` or ``target_altitude``
        (m), ``waypoints`` (list of (x, y)), ``waypoint_tolerance`` (m), ``depth_tolerance`` (m),
        ``max_depth`` (m), ``min_altitude`` (m), ``speed`` (m/s), ``ship`` ((x, y)),
        ``stand_off`` (m), ``min_battery`` (fraction)."""
        ...

    # ---- operator messages and autonomy proposals -------------------------------
    def messages(self) -> tuple[Message, ...]:
        """Operator messages received and not yet popped, oldest first."""
        ...

    def has_message(self, kind: str) -> bool:
        """True when a message of `kind` is queued."""
        ...

    def pop_message(self, kind: str | None = None) -> Message | None:
        """Remove and return the oldest queued message (of `kind`, if given); None if there is none."""
        ...

    def proposals(self) -> tuple[Message, ...]:
        """Survey proposals from the on-board autonomy (channel ``"autonomy"``, kind
        ``"waypoints"``) not yet popped, oldest first."""
        ...

    def pop_proposal(self) -> Message | None:
        """Remove and return the oldest proposal, or None."""
        ...

    # ---- commands (set-points; each returns immediately) ---------------------
    def go_to(self, x: float, y: float, depth: float | None = None, altitude: float | None = None,
              speed: float | None = None) -> None:
        """Steer towards (x, y) at `speed` (None: cruise speed) and hold `depth`, or `altitude`
        above the seabed (give at most one; neither keeps the current vertical set-point).
        The vehicle does not stop at the point: the caller checks `distance_to` and gives
        the next command."""
        ...

    def go_to_depth(self, depth: float) -> None:
        """Change depth to `depth` (m).  Keeps an active `go_to` track; otherwise loiters in a
        tight circle around the current position (an AUV needs way on to dive)."""
        ...

    def go_to_altitude(self, altitude: float) -> None:
        """Like `go_to_depth`, but hold `altitude` m above the seabed (terrain following)."""
        ...

    def surface(self) -> None:
        """Go to the surface (depth 0) using fins and buoyancy; the horizontal track stops."""
        ...

    def hold(self) -> None:
        """Keep station as well as possible: stop at the surface; loiter at the current depth when
        submerged.  Plugins call this when a motion action ends or is halted."""
        ...

    def stop(self) -> None:
        """Propulsion off: the vehicle coasts to a stop and, being positively buoyant, floats up."""
        ...

    def drop_weight(self) -> None:
        """Release the drop weight (irreversible): the vehicle becomes strongly buoyant."""
        ...

    def set_payload(self, on: bool) -> None:
        """Power the payload on or off."""
        ...

    def calibrate_compass(self) -> None:
        """Start an in-water compass calibration; `compass_calibrated` becomes True when it ends
        (it takes time).  Calling it again while calibrating does nothing."""
        ...

    # ---- link, arming, modes, acknowledgements ----------------------------------
    @property
    def link_ok(self) -> bool:
        """True while the backend hears the vehicle.  False once it has gone quiet: the state
        members are then missing (None) until it is heard again.  Always True in-process."""
        ...

    @property
    def armed(self) -> bool | None:
        """True while the motors are armed; None when unknown (link lost)."""
        ...

    @property
    def mode(self) -> str | None:
        """The autopilot's mode name (ArduSub's "GUIDED", "SURFACE"...), or None when the backend
        has no autopilot modes or does not know the mode."""
        ...

    def arm(self, on: bool = True) -> None:
        """Arm (or disarm) the motors."""
        ...

    def set_mode(self, mode: str) -> None:
        """Ask for the autopilot mode `mode` (a name, as `mode` reports it)."""
        ...

    def command_failure(self, command: str) -> str | None:
        """Why the last `command` failed: refused by the vehicle, or not acknowledged in time.
        `command` is the command method's name (``"drop_weight"``, ``"set_payload"``,
        ``"calibrate_compass"``, ``"arm"``, ``"set_mode"``, ``"surface"``...).  None while it is
        pending, once it succeeded, or when it was never given; calling the command again
        starts a new attempt.  An action whose command failed returns FAILURE."""
        ...

    # ---- helpers --------------------------------------------------------------
    def distance_to(self, x: float, y: float) -> float:
        """Horizontal distance in metres from the vehicle to (x, y)."""
        ...


@runtime_checkable
class Backend(Protocol):
    """What a backend factory returns (``--backend MODULE:FACTORY``; ``FACTORY(scenario: dict,
    seed: int) -> Backend``).  The built-in `Simulator` has this shape.

    vehicle:    the `Vehicle` the plugins receive.
    clock:      a `Clock`; ``clock.sleep(dt)`` advances the backend by dt seconds (a simulator
                steps; a real vehicle's adapter sleeps wall time and spins its middleware).
    time:       seconds since the start on that clock.
    time_limit: seconds after which the run should stop, or None.
    events:     a list of dicts ``{"time", "kind", "detail", "data"}`` appended as things happen
                (faults, messages, weight drop...); may stay empty.
    world:      an object for plotting with ``ship`` ((x, y) or None), ``stand_off``,
                ``obstacles`` (list of (x, y, radius)), ``waypoints`` (list of (x, y)),
                ``seabed(x, y) -> float | None`` (depth of the seabed), ``anomaly``
                ((x, y, radius) or None); attributes may be None when unknown.
    step(dt):   advance by dt seconds (same as ``clock.sleep(dt)``).
    sample():   a JSON-serialisable dict of the vehicle state now (at least ``t``, ``x``, ``y``,
                ``depth``), for traces and plots.
    """

    vehicle: Vehicle
    clock: Clock
    events: list[Any]
    #: the optional members it has (names from `BACKEND_FEATURES`); `features_of` gives the
    #: default for a backend written before this member
    features: frozenset[str]

    @property
    def time(self) -> float:
        ...

    @property
    def time_limit(self) -> float | None:
        ...

    @property
    def world(self) -> Any:
        ...

    def step(self, dt: float) -> None:
        ...

    def sample(self) -> dict[str, Any]:
        ...


def capabilities_of(vehicle: Any) -> frozenset[str]:
    """`vehicle.capabilities`; for a backend written before that member existed, every reading
    (`CAPABILITIES`): the protocol asked each backend for all of them."""
    caps = getattr(vehicle, "capabilities", None)
    if caps is None:
        return CAPABILITIES
    return caps if type(caps) is frozenset else frozenset(caps)   # (asked by every check, every tick)


def features_of(backend: Any) -> frozenset[str]:
    """`backend.features` (no backend: none).  A backend written before that member existed gets
    the features its members show, looked up here once a run: the one place that probes."""
    if backend is None:
        return frozenset()
    declared = getattr(backend, "features", None)
    if declared is not None:
        return frozenset(declared)
    members = {"events": "add_listener", "summary": "summary", "close": "close", "start": "start",
               "expiry": "expired", "mission": "mission", "mission_hook": "mission_hook", "scenario": "scenario"}
    return frozenset(f for f, member in members.items() if hasattr(backend, member))


@dataclass(frozen=True)
class BackendFactory:
    """A backend as ``--backend NAME`` finds it: what the entry point of group
    ``bt_interp.backends`` names (a plain function taking the run's options is made one).

    create:       ``create(options) -> Backend``, called with the run's options
                  (`bt_interp.run.runner.RunOptions`: scenario, scenario_data, seed, mission,
                  include_roots, and the options below); it validates what it reads (a `LoadError`
                  for a bad value, before anything flies)
    options:      the run options only this backend reads (RunOptions field names, e.g.
                  ``("connect", "vehicle_config")``): given with another backend, they are a usage
                  error naming this one (``--connect and --vehicle-config go with --backend mavlink``)
    capabilities: the readings its vehicles declare (`Vehicle.capabilities`), known without
                  connecting: ``btrun validate --safety --backend NAME`` reads them
    description:  one line for ``btrun run --help``
    """

    create: Callable[[Any], Any]
    options: tuple[str, ...] = ()
    capabilities: frozenset[str] = CAPABILITIES
    description: str = ""


def wrap_angle(a: float) -> float:
    """`a` wrapped to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def heading_to(x0: float, y0: float, x1: float, y1: float) -> float:
    """Heading (rad clockwise from north) from (x0, y0) to (x1, y1)."""
    return math.atan2(y1 - y0, x1 - x0)


# ---------------------------------------------------------------------------------
# The do-nothing backend
# ---------------------------------------------------------------------------------

class NullVehicle:
    """A vehicle that never moves: healthy, at the surface at the origin, no messages.

    For trees that need no vehicle (tests, generic BTs).  Commands are accepted and
    ignored, except the ones with an obvious instant effect on a flag
    (`set_payload`, `drop_weight`, `calibrate_compass`), so preparation leaves can
    complete.  `send` queues a message, which makes it handy in unit tests of plugins.
    """

    def __init__(self, mission: Mapping[str, Any] | None = None):
        self._mission = dict(mission or {})
        self._messages: list[Message] = []
        self._proposals: list[Message] = []
        self._payload = False
        self._weight = False
        self._compass = False

    x = property(lambda self: 0.0)
    y = property(lambda self: 0.0)
    depth = property(lambda self: 0.0)
    altitude = property(lambda self: None)
    heading = property(lambda self: 0.0)
    speed = property(lambda self: 0.0)
    at_surface = property(lambda self: True)
    gps_fix = property(lambda self: False)
    battery = property(lambda self: 1.0)
    leak = property(lambda self: False)
    prop_ok = property(lambda self: True)
    actuator_ok = property(lambda self: True)
    can_ascend = property(lambda self: True)
    can_descend = property(lambda self: True)
    weight_dropped = property(lambda self: self._weight)
    payload_on = property(lambda self: self._payload)
    compass_calibrated = property(lambda self: self._compass)
    compass_calibrating = property(lambda self: False)
    obstacle_ahead = property(lambda self: False)
    obstacle_distance = property(lambda self: None)
    mission = property(lambda self: self._mission)
    link_ok = property(lambda self: True)
    armed = property(lambda self: True)
    #: it answers every member (with fixed values): nothing is unmonitored
    capabilities = CAPABILITIES
    mode = property(lambda self: None)

    def arm(self, on: bool = True) -> None:
        pass

    def set_mode(self, mode: str) -> None:
        pass

    def command_failure(self, command: str) -> str | None:
        return None

    def send(self, message: Message) -> None:
        """Queue `message` as if it had been received (autonomy proposals go to `proposals`)."""
        (self._proposals if message.channel == "autonomy" else self._messages).append(message)

    def messages(self) -> tuple[Message, ...]:
        return tuple(self._messages)

    def has_message(self, kind: str) -> bool:
        return any(m.kind == kind for m in self._messages)

    def pop_message(self, kind: str | None = None) -> Message | None:
        return _pop(self._messages, kind)

    def proposals(self) -> tuple[Message, ...]:
        return tuple(self._proposals)

    def pop_proposal(self) -> Message | None:
        return _pop(self._proposals, None)

    def go_to(self, x: float, y: float, depth: float | None = None, altitude: float | None = None,
              speed: float | None = None) -> None:
        pass

    def go_to_depth(self, depth: float) -> None:
        pass

    def go_to_altitude(self, altitude: float) -> None:
        pass

    def surface(self) -> None:
        pass

    def hold(self) -> None:
        pass

    def stop(self) -> None:
        pass

    def drop_weight(self) -> None:
        self._weight = True

    def set_payload(self, on: bool) -> None:
        self._payload = bool(on)

    def calibrate_compass(self) -> None:
        self._compass = True

    def distance_to(self, x: float, y: float) -> float:
        return math.hypot(x, y)


def _pop(queue: list[Message], kind: str | None) -> Message | None:
    for i, m in enumerate(queue):
        if kind is None or m.kind == kind:
            return queue.pop(i)
    return None


class CountingClock:
    """A clock whose `sleep` only adds to its time, and runs an optional callback per sleep."""

    def __init__(self, on_sleep: Callable[[float], None] | None = None):
        self._t = 0.0
        self._on_sleep = on_sleep

    def now(self) -> float:
        return self._t

    def sleep(self, dt: float) -> None:
        if dt > 0:
            self._t += dt
            if self._on_sleep is not None:
                self._on_sleep(dt)


@dataclass
class NullWorld:
    ship: Waypoint | None = None
    stand_off: float | None = None
    obstacles: list[Any] = field(default_factory=list)
    waypoints: list[Any] = field(default_factory=list)
    anomaly: tuple[Any, ...] | None = None

    def seabed(self, x: float, y: float) -> float | None:
        return None


class NullBackend:
    """A `Backend` around a `NullVehicle`: time passes, nothing else happens."""

    features: frozenset[str] = frozenset()

    def __init__(self, mission: Mapping[str, Any] | None = None, time_limit: float | None = None):
        self.vehicle = NullVehicle(mission)
        self.clock = CountingClock()
        self.events: list[dict[str, Any]] = []
        self.world = NullWorld()
        self.time_limit = time_limit

    @property
    def time(self) -> float:
        return self.clock.now()

    def step(self, dt: float) -> None:
        self.clock.sleep(dt)

    def sample(self) -> dict[str, Any]:
        v = self.vehicle
        return {"t": self.time, "x": v.x, "y": v.y, "depth": v.depth}


def null_backend(scenario: Mapping[str, Any] | None = None, seed: int = 0) -> NullBackend:
    """Factory for ``--backend bt_interp.backends.base:null_backend``."""
    scenario = scenario or {}
    return NullBackend(mission=scenario.get("mission"), time_limit=scenario.get("time_limit"))


__all__ = ["Waypoint", "MESSAGE_KINDS", "CAPABILITIES", "capabilities_of", "BACKEND_FEATURES", "features_of",
           "BackendFactory", "Message", "Vehicle", "Clock", "Backend", "NullVehicle",
           "NullBackend", "NullWorld", "CountingClock", "null_backend", "wrap_angle", "heading_to"]
