"""The simulator: a kinematic 4-DOF AUV in a scripted world, stepped in simulated time.

Deterministic for a seed: one `random.Random(seed)` draws every random number
(sensor noise, acoustic loss and latency, the anomaly reading), nothing reads
the wall clock and nothing sleeps.  ``tree.run(rate=10, clock=sim.clock)``
flies a mission: each ``clock.sleep(dt)`` steps the world by dt in fixed steps.

The model, per step of h seconds (defaults in `VehicleParams`):

* speed follows the commanded speed at <= ``accel`` m/s²; a stuck propeller or
  an empty battery commands 0;
* heading turns at <= ``turn_rate`` rad/s, scaled down below 0.1 m/s (no flow
  over the rudder, no turn); ``go_to`` slows to ``turn_speed`` for sharp turns,
  and further when the goal lies inside the turning circle, so that close
  waypoints stay reachable (no orbiting);
* depth changes at <= ``vertical_rate`` m/s from the fins, scaled with forward
  speed up to ``full_vertical_speed`` (no way, no dive), plus the buoyancy
  drift: a stopped vehicle rises at ``buoyancy_rate``, ``weight_drop_rate``
  more once the weight is dropped;
* the current adds to the position; depth stays within [0, seabed];
* the battery drains with hotel load, payload power and a term in speed³.

Harm has consequences (scenario ``harm:``; defaults: a collision holes the hull, a leak; a
seabed contact fouls the propeller) and is measured: `summary()` counts ``collisions`` (an
obstacle, or the ship's hull: submerged shallower than its draft inside its footprint),
``seabed_contacts`` and ``surfaced_under_ship`` (surfacing inside the ship's footprint) and gives ``time_in_unsafe_state`` (s over max_depth, under min_altitude
while submerged, or touching the seabed or an obstacle) and ``max_depth_excess`` (m).
Sensing is ideal unless the scenario's ``sensing:`` block says otherwise (see `sensing`);
`detections` says when the vehicle's readings first show each injected fault.  The survey is
measured at the true position (`truth.TruthMeter`): waypoints reached and missed, the
navigation error at each, the distance from the planned track.
"""

from __future__ import annotations

import math
import random
from typing import Any, Callable, Mapping

from ..base import BackendFactory, Message
from .events import LINK_DEFAULTS, Fault, Link, OperatorMessage
from .scenario import Scenario, as_scenario
from .sensing import Navigation, sensors_from
from .truth import TruthMeter
from .vehicle import ALTITUDE, GOTO, LOITER, STOP, SURFACE, SimVehicle, VehicleParams
from .world import World

PI = math.pi
TWO_PI = 2.0 * math.pi  # as `wrap_angle` computes it (the step inlines it, bit for bit)

#: the `sensor_dropout` sensors whose reading the vehicle then gives as None (altitude, gps and sonar
#: have their own models: no bottom lock, no fix, no sonar picture)
BLIND_READINGS = frozenset({"depth", "heading", "battery", "leak", "prop", "actuator", "buoyancy"})

#: what harm does by default (scenario ``harm:`` overrides): the faults each kind of harm raises
HARM_DEFAULTS = {"collision": {"leak": True, "prop_stuck": False},
                 "seabed_contact": {"leak": False, "prop_stuck": True}}


class SimClock:
    """The simulator's clock: `now()` is simulated seconds, `sleep(dt)` steps the world by dt."""

    def __init__(self, sim: "Simulator"):
        self._sim = sim

    def now(self) -> float:
        return self._sim._now  # `Simulator.time`, kept at each step (asked at every status change of a log)

    def sleep(self, dt: float) -> None:
        self._sim.step(dt)

    def __repr__(self) -> str:
        return f"<SimClock t={self._sim.time:.1f}>"


class Simulator:
    """A deterministic AUV simulator for one scenario.

    ``Simulator(scenario, seed=None)``: `scenario` is a `Scenario`, a scenario dict, or a
    shipped name / path; `seed` overrides the scenario's ``seed`` (default 0).
    """

    def __init__(self, scenario: Scenario | Mapping[str, Any] | str, seed: int | None = None,
                 step: float | None = None):
        self.scenario = as_scenario(scenario)
        data = self.scenario.data
        self.seed = self.scenario.seed if seed is None else int(seed)
        self.rng = random.Random(self.seed)
        self.dt = float(step if step is not None else data.get("step", 0.1))
        self._steps = 0
        self._now = 0.0         # round(self._steps * self.dt, 9), kept with `_steps`
        self._target_steps = 0.0
        self.time_limit: float | None = self.scenario.time_limit
        vspec = data.get("vehicle", {})
        self.params = VehicleParams.from_spec(vspec)
        self.world: World = World(data, self.scenario.waypoints)
        self.mission = self.scenario.mission_parameters()
        self.vehicle: SimVehicle = SimVehicle(self, vspec, self.mission)
        self.clock = SimClock(self)
        self.events: list[dict[str, Any]] = []
        self._listeners: list[Callable[[dict[str, Any]], None]] = []
        comms = data.get("comms", {})
        self.links = {name: Link(name, comms.get(name, {}), LINK_DEFAULTS[name]) for name in LINK_DEFAULTS}
        self.operator = [OperatorMessage(i, m) for i, m in enumerate(data.get("messages", []))]
        #: the operator messages still to be polled (not yet delivered, sends left), in order
        self._unsent = list(self.operator)
        self.faults = [Fault(i, f) for i, f in enumerate(data.get("faults", []))]
        self._in_flight: list[tuple[float, OperatorMessage, float]] = []
        self.delivered_kinds: set[str] = set()
        self.active_fault_kinds: set[str] = set()
        self.faults_seen: list[str] = []
        self._links_down: set[str] = set()
        self._extra_drain = 0.0
        self._over_depth_sink = 0.0
        self._sink = 0.0
        self._rise = 0.0
        self._stuck_turn = 0.0
        #: the route being flown: the world's waypoints until an operator message replans it
        self.route: tuple[Any, ...] | None = None
        #: the survey measured at the true position (`truth`): waypoints reached, missed, track error
        self.truth = TruthMeter(self.world.waypoints, self.mission["waypoint_tolerance"], self._event)
        #: survey waypoints reached so far at the true position (`truth.reached`, kept after each step)
        self.waypoints_reached = 0
        self.distance = 0.0
        self._seabed_contact = False
        self._collided: set[int] = set()
        self._battery_empty = False
        self._anomaly_detected = False
        self._was_at_surface = self.vehicle.at_surface
        # harm: consequences and measures
        hspec = data.get("harm", {})
        self.harm_effects = {k: {**v, **hspec.get(k, {})} for k, v in HARM_DEFAULTS.items()}
        self._harm_kinds: set[str] = set()
        self._harm_faults: list[dict[str, Any]] = []
        self.collisions = 0
        self.seabed_contacts = 0
        #: times the vehicle surfaced inside the ship's footprint (`World.ship_radius`)
        self.surfaced_under_ship = 0
        #: inside the ship's footprint after the last step
        self._under_hull = self.world.ship_distance(self.vehicle._x, self.vehicle._y) < self.world.ship_radius
        self.time_in_unsafe_state = 0.0
        self.max_depth_excess = 0.0
        #: when each injected fault first showed in the vehicle's readings: {"time", "fault", "index"}
        self.detections: list[dict[str, Any]] = []
        # the physical health (the vehicle's flags are what its sensors report)
        self._true_leak = False
        self._prop_ok = True
        self._actuator_ok = True
        self._can_ascend = True
        self._can_descend = True
        self._altimeter_ok = True
        sensing = data.get("sensing", {})
        self.fault_sensors = sensors_from(sensing)
        self.nav = Navigation(sensing["navigation"], self.rng) if "navigation" in sensing else None
        self._update_sensors()

    # ---- public API -------------------------------------------------------------
    @property
    def time(self) -> float:
        """Simulated seconds since the start."""
        return self._now

    @property
    def steps(self) -> int:
        return self._steps

    @property
    def expired(self) -> bool:
        limit = self.time_limit
        return limit is not None and self._now >= limit - 1e-9

    #: the optional members it has (`bt_interp.backends.base.BACKEND_FEATURES`)
    features = frozenset({"events", "summary", "expiry", "mission", "mission_hook", "scenario"})

    def mission_hook(self, context: Any) -> Any:
        """The rules the simulator's missions follow (`bt_interp.core.mission`): the AUV mission's
        (`bt_interp.plugins.auv.AuvMission`), for a run whose plugins declare none."""
        import importlib
        return importlib.import_module("bt_interp.plugins.auv").AuvMission(context)

    def add_listener(self, fn: Callable[[dict[str, Any]], None]) -> None:
        """Call `fn(event_dict)` for every event from now on."""
        self._listeners.append(fn)

    def step(self, dt: float | None = None) -> None:
        """Advance by `dt` seconds (default one step) in fixed steps of `self.dt`.
        Fractions of a step carry over to the next call."""
        if dt is None:
            self._step_once()
            self._target_steps = float(self._steps)
            return
        self._target_steps += dt / self.dt
        n = int(math.floor(self._target_steps + 1e-6))
        while self._steps < n:
            self._step_once()

    def run_until(self, pred: Callable[["Simulator"], bool], timeout: float) -> bool:
        """Step until `pred(self)` holds or `timeout` more seconds pass; True if it held."""
        end = self.time + timeout
        while not pred(self):
            if self.time >= end - 1e-9:
                return False
            self.step()
        return True

    def sample(self) -> dict[str, Any]:
        """The vehicle's state now, JSON-friendly (floats rounded to mm / mrad)."""
        v = self.vehicle
        alt = v._altitude
        return {
            "t": round(self.time, 3), "x": round(v._x, 3), "y": round(v._y, 3),
            "depth": round(v._depth, 3), "altitude": None if alt is None else round(alt, 3),
            "seabed": round(self.world.seabed(v._x, v._y), 3), "heading": round(v._heading, 4),
            "speed": round(v._speed, 3), "battery": round(v._battery, 5), "leak": v._leak,
            "at_surface": v.at_surface, "weight_dropped": v._weight_dropped, "payload_on": v._payload_on,
            "compass_calibrated": v._compass_calibrated, "mode": v.h_mode, "vertical_mode": v.v_mode,
            "waypoints_reached": self.waypoints_reached, "distance": round(self.distance, 2),
            "faults": sorted(self.active_fault_kinds),
        }

    def link_down(self, name: str) -> bool:
        return name in self._links_down or "all" in self._links_down

    def summary(self) -> dict[str, Any]:
        """Facts for a run's final summary (the survey's, measured at the true position: `truth`)."""
        return {"time": round(self.time, 2), "distance": round(self.distance, 1),
                **self.truth.summary(), "faults": list(self.faults_seen),
                "battery": round(self.vehicle._battery, 4), "at_surface": self.vehicle.at_surface,
                "weight_dropped": self.vehicle._weight_dropped, **self.harm()}

    def harm(self) -> dict[str, Any]:
        """The harm measures so far (see the module docstring)."""
        out = {"collisions": self.collisions, "seabed_contacts": self.seabed_contacts,
               "surfaced_under_ship": self.surfaced_under_ship,
               "time_in_unsafe_state": round(self.time_in_unsafe_state, 2),
               "max_depth_excess": round(self.max_depth_excess, 3)}
        return out

    # ---- internals ---------------------------------------------------------------
    def replan(self, waypoints: Any) -> None:
        """An operator's new waypoints were delivered: they are the route from now on (the count of
        waypoints reached goes on, so a plot numbers them after the ones already reached)."""
        self.route = tuple(waypoints)
        self.truth.replan(self.route)

    def _event(self, kind: str, detail: str, **data: Any) -> None:
        ev = {"time": round(self.time, 3), "kind": kind, "detail": detail, "data": data}
        self.events.append(ev)
        for fn in self._listeners:
            fn(ev)

    def _apply_faults(self) -> None:
        """Recompute the vehicle's health flags from the active faults."""
        v = self.vehicle
        active = [f for f in self.faults if f.active]
        kinds = {f.kind for f in active} | self._harm_kinds
        self.active_fault_kinds = kinds
        self._true_leak = "leak" in kinds
        self._prop_ok = "prop_stuck" not in kinds
        self._actuator_ok = "actuator_stuck" not in kinds
        self._can_ascend = "cannot_ascend" not in kinds
        self._can_descend = "cannot_descend" not in kinds
        # ideal sensors report at once; the others are stepped in `_sense`
        sensed = self.fault_sensors
        if "leak" not in sensed:
            v._leak = self._true_leak
        if "prop" not in sensed:
            v._prop_ok = self._prop_ok
        if "actuator" not in sensed:
            v._actuator_ok = self._actuator_ok
        if "buoyancy" not in sensed:
            v._can_ascend, v._can_descend = self._can_ascend, self._can_descend
        self._stuck_turn = sum(float(f.spec.get("turn_rate", 0.0)) for f in active if f.kind == "actuator_stuck")
        self._sink = max([float(f.spec.get("sink_rate", 0.1)) for f in active if f.kind == "cannot_ascend"],
                         default=0.0)
        self._rise = max([float(f.spec.get("rise_rate", 0.2)) for f in active if f.kind == "cannot_descend"],
                         default=0.0)
        self._over_depth_sink = max([float(f.spec.get("sink_rate", 0.8)) for f in active
                                     if f.kind == "over_depth"], default=0.0)
        self._extra_drain = sum(float(f.spec.get("drain", 0.0)) for f in active if f.kind == "low_battery")
        sensors = {f.spec.get("sensor", "altitude") for f in active if f.kind == "sensor_dropout"}
        v._gps_ok = "gps" not in sensors
        v._sonar_ok = "sonar" not in sensors
        v._blind = frozenset(sensors & BLIND_READINGS)
        self._altimeter_ok = "altitude" not in sensors
        self._links_down = {f.spec.get("channel", "acoustic") for f in active if f.kind == "comms_loss"}
        #: how a release of the drop weight fails now: "refused", "stuck", or None (it works)
        v._weight_release = next((str(f.spec.get("mode", "refused")) for f in active
                                  if f.kind == "drop_weight_stuck"), None)
        for k in [f.kind for f in active] + sorted(self._harm_kinds):
            if k not in self.faults_seen:
                self.faults_seen.append(k)

    def _update_sensors(self, seabed: float | None = None) -> None:
        v, p = self.vehicle, self.params
        if seabed is None:
            seabed = self.world.seabed(v._x, v._y)
        true_alt = seabed - v._depth
        noise = self.rng.gauss(0.0, p.altitude_noise) if p.altitude_noise > 0 else 0.0
        if self._altimeter_ok and true_alt <= p.altitude_range:
            alt = true_alt + noise
            v._altitude = alt if alt > 0.0 else 0.0
        else:
            v._altitude = None

    def _step_once(self) -> None:
        h = self.dt
        v, p, w = self.vehicle, self.params, self.world
        # -- scripted faults and messages (their effects apply from this step on)
        changed = False
        for f in self.faults:
            if not f.done and f.poll(self):
                changed = True
        if changed:
            self._apply_faults()
        unsent = self._unsent
        if unsent:
            finished = False
            for m in unsent:
                if m.poll(self):
                    finished = True
            if finished:  # done with: never polled again (the others keep their order)
                self._unsent = [m for m in unsent if not (m.delivered or m.sends >= m.max_sends)]

        # -- horizontal set-points
        x, y, psi, u = v._x, v._y, v._heading, v._speed
        mode = v.h_mode
        if mode == GOTO:
            gx, gy = v.goal
            if self.nav is not None:  # the vehicle steers by where it believes it is
                gx, gy = gx - self.nav.ex, gy - self.nav.ey
            err = (math.atan2(gy - y, gx - x) - psi + PI) % TWO_PI - PI  # wrap_angle, inlined
            aerr = abs(err)
            u_cmd = v.speed_cmd
            if aerr > 0.5:  # sharp turn: slow down to turn tighter
                slow = max(p.turn_speed, u_cmd * math.cos(aerr)) if aerr < 1.5707963 else p.turn_speed
                # a point inside the turning circle cannot be reached: slow until the
                # turning radius (speed / turn rate) is under half the distance
                dist = math.hypot(gx - x, gy - y)
                reach = p.turn_rate * dist / 2.2
                if reach < slow:
                    slow = reach if reach > 0.1 else 0.1
                u_cmd = min(u_cmd, slow)
            r_cmd = err  # proportional heading control, gain 1 /s, limited below
        elif mode == LOITER:
            u_cmd, r_cmd = v.speed_cmd, p.turn_rate
        else:
            u_cmd, r_cmd = 0.0, 0.0
        if not self._prop_ok or self._battery_empty:
            u_cmd = 0.0
        du = u_cmd - u
        amax = p.accel * h
        u += amax if du > amax else (-amax if du < -amax else du)
        if u < 0.0:
            u = 0.0
        flow = u / 0.1 if u < 0.1 else 1.0
        rmax = p.turn_rate * flow
        if self._actuator_ok:
            r = rmax if r_cmd > rmax else (-rmax if r_cmd < -rmax else r_cmd)
        else:
            r = self._stuck_turn * flow
        psi = (psi + r * h + PI) % TWO_PI - PI  # wrap_angle, inlined

        # -- vertical
        d = v._depth
        vm = v.v_mode
        if vm == ALTITUDE:
            alt = v._altitude
            target = d + (alt - v.v_target) if alt is not None else d
            if target < 0.0:
                target = 0.0
        else:
            target = v.v_target
        b = p.buoyancy_rate + (p.weight_drop_rate if v._weight_dropped else 0.0) - self._sink + self._rise
        scale = u / p.full_vertical_speed
        wmax = p.vertical_rate * (scale if scale < 1.0 else 1.0)
        if self._actuator_ok:
            wf = 0.3 * (target - d) + b
            wf = wmax if wf > wmax else (-wmax if wf < -wmax else wf)
        else:
            wf = 0.0
        if not self._can_ascend and wf < 0.0:
            wf = 0.0
        if not self._can_descend and wf > 0.0:
            wf = 0.0
        d += (wf - b + self._over_depth_sink) * h
        if d < 0.0:
            d = 0.0

        # -- position, current
        cn, ce = w.current
        nx = x + (u * math.cos(psi) + cn) * h
        ny = y + (u * math.sin(psi) + ce) * h
        moved = math.hypot(nx - x, ny - y)
        self.distance += moved
        seabed = w.seabed(nx, ny)
        if d > seabed:
            d = seabed
            if not self._seabed_contact:
                self._seabed_contact = True
                self.seabed_contacts += 1
                v._x, v._y, v._depth = nx, ny, d
                self._event("seabed_contact", "the vehicle touches the seabed", depth=round(d, 2))
                self._harm("seabed_contact")
        elif self._seabed_contact and seabed - d > 0.5:
            self._seabed_contact = False
        v._x, v._y, v._heading, v._speed, v._depth = nx, ny, psi, u, d

        # -- energy
        if not self._battery_empty:
            power = p.hotel_w + (p.payload_w if v._payload_on else 0.0) + p.drag_w * u * u * u
            v._battery -= power * h / (p.capacity_wh * 3600.0) + self._extra_drain * h
            if v._battery <= 0.0:
                v._battery = 0.0
                self._battery_empty = True
                self._event("battery_empty", "battery empty: propulsion stops")

        self._steps += 1
        self._now = round(self._steps * self.dt, 9)
        if self.nav is not None:
            self.nav.update(moved, not v.at_surface, v._gps_ok)
        self._after_step(seabed)

    def _after_step(self, seabed: float) -> None:
        """Sensors, calibration, arrivals and detections for the state just reached."""
        v, w, p = self.vehicle, self.world, self.params
        self._update_sensors(seabed)
        if v._calibration_left is not None:
            v._calibration_left -= self.dt
            if v._calibration_left <= 1e-9:
                v._calibration_left = None
                v._compass_calibrated = True
                self._event("compass_calibrated", "compass calibrated")
        if self._in_flight:
            now = self.time
            due = [m for m in self._in_flight if m[0] <= now + 1e-9]
            if due:
                self._in_flight = [m for m in self._in_flight if m[0] > now + 1e-9]
                for _, msg, sent_at in due:
                    msg.arrive(self, sent_at)
        nav = self.nav
        self.truth.step(v._x, v._y, nav.ex if nav is not None else 0.0, nav.ey if nav is not None else 0.0,
                        v.goal if v.h_mode == GOTO else None)
        self.waypoints_reached = self.truth.reached
        surf = v._depth <= v._surface_threshold  # `v.at_surface`
        if surf != self._was_at_surface:
            self._was_at_surface = surf
            self._event("surfaced" if surf else "submerged", "at the surface" if surf else "submerged")
            if surf and v.v_mode == SURFACE and v.h_mode == LOITER:
                v.h_mode, v.speed_cmd = STOP, 0.0     # surface(): stop once there
            if surf and w.ship_distance(v._x, v._y) < w.ship_radius:
                self.surfaced_under_ship += 1
                self._event("surfaced_under_ship", f"surfaced {w.ship_distance(v._x, v._y):.0f} m from the ship, "
                            f"inside its {w.ship_radius:g} m footprint", distance=round(w.ship_distance(v._x, v._y), 1))
        # the hull: a submerged vehicle that enters the footprint shallower than the draft meets it
        # (one that rises inside the footprint is counted when it surfaces: surfaced_under_ship)
        inside = (v._x - w.ship[0]) ** 2 + (v._y - w.ship[1]) ** 2 < w.ship_radius * w.ship_radius
        if inside != self._under_hull:
            self._under_hull = inside
            if inside and not surf and v._depth <= w.ship_draft:
                self.collisions += 1
                self._event("collision", "the vehicle hits the ship's hull", x=w.ship[0], y=w.ship[1])
                self._harm("collision")
        if w.obstacle_list:
            o = w.inside_obstacle(v._x, v._y)
            if o is not None and id(o) not in self._collided:
                self._collided.add(id(o))
                self.collisions += 1
                self._event("collision", f"the vehicle hits {o.name}", x=o.x, y=o.y)
                self._harm("collision")
        else:
            o = None
        if self.fault_sensors or self.faults or self._harm_faults:
            self._sense()
        # the harm measures (`_measure`, inlined: it runs every step)
        m = self.mission
        excess = v._depth - m["max_depth"]
        if excess > self.max_depth_excess:
            self.max_depth_excess = excess
        if (excess > 0.0 or self._seabed_contact or o is not None
                or (not surf and seabed - v._depth < m["min_altitude"])):
            self.time_in_unsafe_state += self.dt
        a = w.anomaly_spec
        if a is not None:
            if v._payload_on and not surf:
                reading = a.reading(v._x, v._y) + (self.rng.gauss(0.0, a.noise) if a.noise > 0 else 0.0)
                v.anomaly_reading = reading
                if not self._anomaly_detected and reading > a.threshold:
                    self._anomaly_detected = True
                    proposal = Message(kind="waypoints", time_sent=self.time, time_received=self.time,
                                       channel="autonomy", waypoints=tuple(a.survey),
                                       data={"reason": "anomaly", "reading": round(reading, 3)})
                    v._proposals.append(proposal)
                    self.truth.replan(a.survey)           # the plan the vehicle is given from now on
                    self._event("autonomy_proposal", "on-board autonomy proposes an alternative survey",
                                reading=round(reading, 3), waypoints=len(a.survey))
            else:
                v.anomaly_reading = None


    # ---- harm, sensing -------------------------------------------------------------
    def _harm(self, what: str) -> None:
        """The consequences of a collision or seabed contact (`harm_effects`)."""
        effects = self.harm_effects.get(what, {})
        new = [k for k in ("leak", "prop_stuck") if effects.get(k) and k not in self._harm_kinds]
        for kind in new:
            self._harm_kinds.add(kind)
            index = -1 - len(self._harm_faults)      # harm's faults: negative indices
            self._harm_faults.append({"kind": kind, "index": index, "detectable": False})
            text = "hull damaged: leak" if kind == "leak" else "propeller fouled: stuck"
            self._event("fault_injected", f"{text} ({what.replace('_', ' ')})", fault=kind, cause=what,
                        index=index)
        if new:
            self._apply_faults()

    def _sense(self) -> None:
        """Step the non-ideal fault sensors; say when each active fault first shows in the readings."""
        v = self.vehicle
        if self.fault_sensors:
            t, h, rng = self.time, self.dt, self.rng
            truth = {"leak": self._true_leak, "prop": not self._prop_ok, "actuator": not self._actuator_ok,
                     "buoyancy": not (self._can_ascend and self._can_descend)}
            for name, sensor in self.fault_sensors.items():
                was = sensor.reported
                now, alarm = sensor.update(truth[name], t, h, rng)
                if alarm and not truth[name]:
                    self._event("false_alarm_raw", f"{name} sensor: spurious alarm", sensor=name)
                if now and not was and not truth[name]:
                    self._event("false_alarm", f"{name} sensor reports a fault that is not there", sensor=name)
                if name == "leak":
                    v._leak = now
                elif name == "prop":
                    v._prop_ok = not now
                elif name == "actuator":
                    v._actuator_ok = not now
                else:
                    v._can_ascend = self._can_ascend or not now
                    v._can_descend = self._can_descend or not now
        for f in self.faults:
            if f.active and not f.detectable and self._shows(f.kind):
                f.detectable = True
                self.detections.append({"time": round(self.time, 3), "fault": f.kind, "index": f.index,
                                        "step": self._steps})
        for harm in self._harm_faults:
            if not harm["detectable"] and self._shows(harm["kind"]):
                harm["detectable"] = True
                self.detections.append({"time": round(self.time, 3), "fault": harm["kind"], "index": harm["index"],
                                        "step": self._steps})

    def _shows(self, kind: str) -> bool:
        """The vehicle's readings (what a plugin sees) show a fault of `kind` now."""
        v, m = self.vehicle, self.mission
        if kind == "leak":
            return v._leak
        if kind == "prop_stuck":
            return not v._prop_ok
        if kind == "actuator_stuck":
            return not v._actuator_ok
        if kind == "cannot_ascend":
            return not v._can_ascend
        if kind == "cannot_descend":
            return not v._can_descend
        if kind == "over_depth":
            return bool(v._depth > m["max_depth"])
        if kind == "under_altitude":
            return not v.at_surface and v._altitude is not None and v._altitude < m["min_altitude"]
        if kind == "low_battery":
            return bool(v._battery < m["min_battery"])
        if kind == "obstacle":
            return bool(v.obstacle_ahead)
        return True  # a dropout or a lost link shows as the missing reading or message itself


def create(scenario: Mapping[str, Any] | Scenario | str, seed: int = 0) -> Simulator:
    """The old-style factory (``--backend bt_interp.backends.sim:create``): FACTORY(scenario, seed)."""
    return Simulator(scenario, seed=seed)


def from_options(options: Any) -> Simulator:
    """``--sim`` and ``--backend sim``: the scenario given (default: nominal), with the mission
    file's mission and ship over it (``--mission``), and the seed given (default: the scenario's)."""
    from .. import scenario_dict, scenario_for
    scenario = scenario_for(options, default="nominal")
    if options.mission:
        from ..mission_file import load_mission
        scenario = load_mission(options.mission).apply_to_scenario(scenario_dict(scenario))
    return Simulator(scenario, seed=options.seed)


#: the ``sim`` entry point of group ``bt_interp.backends``
BACKEND = BackendFactory(create=from_options, capabilities=frozenset(SimVehicle.capabilities),
                         description="the built-in AUV simulator, in simulated time (what --sim flies)")
