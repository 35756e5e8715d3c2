"""`SimVehicle`: the simulator's implementation of the `Vehicle` interface.

It holds the vehicle's state (which `Simulator.step` integrates) and turns the
plugins' commands into set-points.  Reading a property never changes anything:
sensor noise is drawn once per step by the simulator, so a tree that reads
``altitude`` ten times a tick sees one value and leaves the random stream alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Mapping, Protocol

from ..base import CAPABILITIES, Message, _pop
from .sensing import Navigation
from .world import World

# horizontal modes
GOTO, LOITER, STOP = "goto", "loiter", "stop"
# vertical modes
DEPTH, ALTITUDE, SURFACE = "depth", "altitude", "surface"


@dataclass
class VehicleParams:
    """Vehicle constants (the scenario's ``vehicle:`` block overrides any of them)."""

    cruise_speed: float = 1.5        # m/s
    max_speed: float = 2.5           # m/s
    loiter_speed: float = 1.0        # m/s
    turn_speed: float = 0.5          # m/s, speed for sharp turns
    accel: float = 0.5               # m/s²
    turn_rate: float = 0.1           # rad/s
    vertical_rate: float = 0.5       # m/s at full way
    full_vertical_speed: float = 1.0  # m/s
    buoyancy_rate: float = 0.05      # m/s up, stopped
    weight_drop_rate: float = 0.4    # m/s more, after the drop
    surface_threshold: float = 0.5   # m
    calibration_time: float = 60.0   # s
    altitude_noise: float = 0.05     # m (1 sigma)
    altitude_range: float = 100.0    # m, altimeter bottom lock
    look_ahead: float = 20.0         # m, forward sonar
    sonar_width: float = 2.0         # m, half width of the corridor the sonar watches
    capacity_wh: float = 1000.0
    hotel_w: float = 20.0
    payload_w: float = 15.0
    drag_w: float = 30.0             # W at 1 m/s (×speed³)

    @classmethod
    def from_spec(cls, spec: Mapping[str, Any]) -> "VehicleParams":
        names = {f.name for f in fields(cls)}
        kwargs = {k: float(v) for k, v in spec.items() if k in names}
        for k, v in spec.get("battery", {}).items():
            if k in names:
                kwargs[k] = float(v)
        return cls(**kwargs)


class SimulatorView(Protocol):
    """What the vehicle reads of its simulator (`Simulator` is one): the vehicle is a part of
    it, and names only this face of it, not the class."""

    params: VehicleParams
    world: World
    nav: Navigation | None
    _steps: int

    @property
    def time(self) -> float: ...

    def _event(self, kind: str, detail: str, **data: Any) -> None: ...


class SimVehicle:
    """The simulated AUV (see `bt_interp.backends.base.Vehicle` for each member's meaning)."""

    def __init__(self, sim: SimulatorView, params: Mapping[str, Any], mission: Mapping[str, Any]):
        self._sim = sim
        start = params.get("start", {})
        self._x = float(start.get("x", 0.0))
        self._y = float(start.get("y", 0.0))
        self._depth = float(start.get("depth", 0.0))
        self._heading = float(start.get("heading", 0.0))
        self._speed = float(start.get("speed", 0.0))
        self._altitude: float | None = None
        self._battery = float(params.get("battery", {}).get("initial", 1.0))
        self._leak = False
        self._prop_ok = True
        self._actuator_ok = True
        self._can_ascend = True
        self._can_descend = True
        self._weight_dropped = False
        self._payload_on = bool(params.get("payload_on", False))
        self._compass_calibrated = bool(params.get("compass_calibrated", False))
        self._calibration_left: float | None = None
        self._gps_ok = True
        self._sonar_ok = True
        #: the sensors a `sensor_dropout` fault has silenced now (their readings are None)
        self._blind: frozenset[str] = frozenset()
        #: a `drop_weight_stuck` fault: "refused" (the release command fails, and says so) or
        #: "stuck" (accepted, and the weight stays on); None: the release works
        self._weight_release: str | None = None
        self._stuck_said = False
        self._surface_threshold = float(params.get("surface_threshold", 0.5))
        self._messages: list[Message] = []
        self._proposals: list[Message] = []
        self._mission = dict(mission)
        self._obstacle_cache: tuple[int, float | None] = (-1, None)
        self.anomaly_reading: float | None = None  # the payload's last anomaly reading (sim only)
        # set-points
        self.cruise_speed = float(params.get("cruise_speed", mission.get("speed", 1.5)))
        self.max_speed = float(params.get("max_speed", 2.5))
        self.loiter_speed = float(params.get("loiter_speed", 1.0))
        self.h_mode = STOP
        self.goal: tuple[float, float] = (self._x, self._y)
        self.speed_cmd = 0.0
        self.v_mode = DEPTH
        self.v_target = self._depth
        self._last_command: tuple[Any, ...] | None = None
        #: go_to's arguments as given last, and the command `_log` held after them: a go_to
        #: repeated with equal arguments while that is still the last command logs nothing
        #: new, so it skips building the command (a tree repeats its go_to every tick)
        self._go_to_args: tuple[Any, ...] | None = None
        self._go_to_command: tuple[Any, ...] | None = None
        self._armed = True
        self._mode: str | None = None
        self._failures: dict[str, str] = {}

    # ---- state ---------------------------------------------------------------------
    @property
    def x(self) -> float:
        nav = self._sim.nav
        return self._x if nav is None else self._x + nav.ex

    @property
    def y(self) -> float:
        nav = self._sim.nav
        return self._y if nav is None else self._y + nav.ey

    #: every reading the simulator models (each can drop out: a `sensor_dropout` fault)
    capabilities = CAPABILITIES

    @property
    def true_position(self) -> tuple[float, float]:
        """Where the vehicle really is (x, y), navigation error aside: the simulator's ground truth,
        for measures and campaign records (a plugin steers by `x`, `y`, as on a real vehicle)."""
        return self._x, self._y

    @property
    def depth(self) -> float | None:
        return None if "depth" in self._blind else self._depth

    @property
    def altitude(self) -> float | None:
        return self._altitude

    @property
    def heading(self) -> float | None:
        return None if "heading" in self._blind else self._heading

    @property
    def speed(self) -> float:
        return self._speed

    @property
    def at_surface(self) -> bool:
        return self._depth <= self._surface_threshold

    @property
    def gps_fix(self) -> bool:
        return self._gps_ok and self._depth <= self._surface_threshold

    @property
    def battery(self) -> float | None:
        return None if "battery" in self._blind else self._battery

    @property
    def leak(self) -> bool | None:
        return None if "leak" in self._blind else self._leak

    @property
    def prop_ok(self) -> bool | None:
        return None if "prop" in self._blind else self._prop_ok

    @property
    def actuator_ok(self) -> bool | None:
        return None if "actuator" in self._blind else self._actuator_ok

    @property
    def can_ascend(self) -> bool | None:
        return None if "buoyancy" in self._blind else self._can_ascend

    @property
    def can_descend(self) -> bool | None:
        return None if "buoyancy" in self._blind else self._can_descend

    @property
    def weight_dropped(self) -> bool:
        return self._weight_dropped

    @property
    def payload_on(self) -> bool:
        return self._payload_on

    @property
    def compass_calibrated(self) -> bool:
        return self._compass_calibrated

    @property
    def compass_calibrating(self) -> bool:
        return self._calibration_left is not None

    @property
    def obstacle_distance(self) -> float | None:
        if not self._sonar_ok:
            return None
        step = self._sim._steps
        if self._obstacle_cache[0] != step:
            p = self._sim.params
            d = self._sim.world.obstacle_ahead(self._x, self._y, self._heading, p.look_ahead, p.sonar_width)
            self._obstacle_cache = (step, d)
        return self._obstacle_cache[1]

    @property
    def obstacle_ahead(self) -> bool | None:
        if not self._sonar_ok:
            return None  # a blind sonar does not say the way is clear
        if not self._sim.world.obstacle_list:
            return False  # what `obstacle_distance` answers then (None), without casting the ray
        return self.obstacle_distance is not None

    @property
    def mission(self) -> Mapping[str, Any]:
        return self._mission

    # ---- queues --------------------------------------------------------------------
    def messages(self) -> tuple[Message, ...]:
        return tuple(self._messages)

    def has_message(self, kind: str) -> bool:
        for m in self._messages:
            if m.kind == kind:
                return True
        return False

    def pop_message(self, kind: str | None = None) -> Message | None:
        return _pop(self._messages, kind)

    def proposals(self) -> tuple[Message, ...]:
        return tuple(self._proposals)

    def pop_proposal(self) -> Message | None:
        return _pop(self._proposals, None)

    # ---- commands ------------------------------------------------------------------
    def _log(self, name: str, *args: Any, **kwargs: Any) -> None:
        """Record a command as an event when it differs from the previous one."""
        kwargs = {k: v for k, v in kwargs.items() if v is not None}
        command = (name, args, tuple(sorted(kwargs.items())))
        if command != self._last_command:
            self._last_command = command
            parts = [_fmt(a) for a in args] + [f"{k}={_fmt(v)}" for k, v in kwargs.items()]
            self._sim._event("command", f"{name}({', '.join(parts)})", command=name,
                             args=list(args), kwargs=kwargs)

    def go_to(self, x: float, y: float, depth: float | None = None, altitude: float | None = None,
              speed: float | None = None) -> None:
        if depth is not None and altitude is not None:
            raise ValueError("go_to: give depth or altitude, not both")
        given = (x, y, depth, altitude, speed)
        if given != self._go_to_args or self._last_command is not self._go_to_command:
            self._log("go_to", float(x), float(y), depth=depth, altitude=altitude, speed=speed)
            self._go_to_args, self._go_to_command = given, self._last_command
        self.h_mode = GOTO
        self.goal = (float(x), float(y))
        s = self.cruise_speed if speed is None else float(speed)
        self.speed_cmd = max(0.0, min(s, self.max_speed))
        if depth is not None:
            self.v_mode, self.v_target = DEPTH, max(0.0, float(depth))
        elif altitude is not None:
            self.v_mode, self.v_target = ALTITUDE, max(0.0, float(altitude))
        elif self.v_mode == SURFACE:
            self.v_mode, self.v_target = DEPTH, 0.0

    def go_to_depth(self, depth: float) -> None:
        self._log("go_to_depth", float(depth))
        self.v_mode, self.v_target = DEPTH, max(0.0, float(depth))
        if self.h_mode != GOTO:
            self._loiter()

    def go_to_altitude(self, altitude: float) -> None:
        """Like `go_to_depth`, holding `altitude` m above the seabed (sim extra)."""
        self._log("go_to_altitude", float(altitude))
        self.v_mode, self.v_target = ALTITUDE, max(0.0, float(altitude))
        if self.h_mode != GOTO:
            self._loiter()

    def surface(self) -> None:
        self._log("surface")
        self.v_mode, self.v_target = SURFACE, 0.0
        if self.at_surface:
            self.h_mode, self.speed_cmd = STOP, 0.0
        else:
            self._loiter()

    def hold(self) -> None:
        if self._last_command == ("hold", (), ()):
            return  # already holding: keep the depth captured when the hold began
        self._log("hold")
        if self.at_surface:
            self.h_mode, self.speed_cmd = STOP, 0.0
            if self.v_mode != SURFACE:
                self.v_mode, self.v_target = DEPTH, 0.0
        else:
            if self.v_mode != SURFACE:
                self.v_mode, self.v_target = DEPTH, self._depth
            self._loiter()

    def stop(self) -> None:
        self._log("stop")
        self.h_mode, self.speed_cmd = STOP, 0.0

    def _loiter(self) -> None:
        self.h_mode = LOITER
        self.goal = (self._x, self._y)
        self.speed_cmd = min(self.loiter_speed, self.max_speed)

    def drop_weight(self) -> None:
        if self._weight_dropped:
            return
        how = self._weight_release
        if how is None:
            self._failures.pop("drop_weight", None)
            self._weight_dropped = True
            self._sim._event("weight_dropped", "drop weight released")
        elif how == "refused":
            if "drop_weight" not in self._failures:
                self._sim._event("weight_release_failed", "drop weight release refused")
            self._failures["drop_weight"] = "the drop weight release was refused"
        elif not self._stuck_said:   # stuck: accepted, and nothing happens
            self._stuck_said = True
            self._sim._event("weight_release_failed", "drop weight release accepted but stuck")

    def set_payload(self, on: bool) -> None:
        on = bool(on)
        if on != self._payload_on:
            self._payload_on = on
            self._sim._event("payload_on" if on else "payload_off", "payload " + ("on" if on else "off"))

    def calibrate_compass(self) -> None:
        if self._calibration_left is None:
            self._calibration_left = self._sim.params.calibration_time
            self._compass_calibrated = False
            self._sim._event("calibration_started", "compass calibration started")

    # ---- link, arming, modes, acknowledgements: an in-process vehicle hears every command ----
    link_ok = property(lambda self: True)
    armed = property(lambda self: self._armed)
    #: the modes `set_mode` understands (ArduSub's names), as the vehicle command they mean
    MODES = {"SURFACE": "surface", "POSHOLD": "hold", "MANUAL": "stop"}

    @property
    def mode(self) -> str | None:
        return self._mode

    def arm(self, on: bool = True) -> None:
        """The simulator does not model arming: disarming stops the propeller (`stop`)."""
        self._armed = bool(on)
        if not on:
            self.stop()

    def set_mode(self, mode: str) -> None:
        command = self.MODES.get(mode)
        if command is None:
            self._failures["set_mode"] = f"the simulator has no mode '{mode}'"
            return
        self._failures.pop("set_mode", None)
        self._mode = mode
        getattr(self, command)()

    def command_failure(self, command: str) -> str | None:
        return self._failures.get(command)

    def distance_to(self, x: float, y: float) -> float:
        nav = self._sim.nav  # as `self.x`, `self.y` (where the vehicle believes it is), read once
        if nav is None:
            return math.hypot(x - self._x, y - self._y)
        return math.hypot(x - (self._x + nav.ex), y - (self._y + nav.ey))

    def __repr__(self) -> str:
        return (f"<SimVehicle t={self._sim.time:.1f} x={self._x:.1f} y={self._y:.1f} "
                f"depth={self._depth:.1f} speed={self._speed:.2f}>")


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)
