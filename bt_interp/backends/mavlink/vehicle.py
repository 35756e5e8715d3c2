"""`MavlinkVehicle`: the `Vehicle` protocol over a MAVLink link to an ArduSub vehicle.

State members read the link's telemetry cache: a value older than ``stale_after`` vehicle
seconds, or any value while the link is lost, is missing (None), never silently old.
Health flags with no ArduSub source (`can_ascend`, `can_descend`) are True while the link
is up and None while it is lost; `prop_ok` and `actuator_ok` follow SYS_STATUS's motor
outputs health bit.

Commands map onto ArduSub as follows (docs/mavlink.md):

    go_to(x, y, depth)      GUIDED + SET_POSITION_TARGET_LOCAL_NED (x north, y east, z down), or
                            _GLOBAL_INT (lat/lon from the mapping file's origin) when it has one
    go_to_depth(d)          ALT_HOLD + SET_POSITION_TARGET_GLOBAL_INT with z only (alt = -d);
                            during a go_to track: the track's z instead
    go_to_altitude(a)       as go_to_depth, to the depth that puts the vehicle a m above the seabed
    surface()               SURFACE mode          hold()   POSHOLD mode     stop()   MANUAL mode
    drop_weight()           DO_SET_RELAY / DO_SET_SERVO from the mapping file (acknowledged)
    set_payload(on)         DO_SET_RELAY from the mapping file (acknowledged)
    calibrate_compass()     DO_START_MAG_CAL; done on MAG_CAL_REPORT success
    arm(on)                 COMPONENT_ARM_DISARM     set_mode(name)   DO_SET_MODE (custom mode)

Mode changes and actuator commands are COMMAND_LONGs, acknowledged and retried by the link;
`command_failure(name)` says why the last one for a Vehicle method failed.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

from ..base import BackendFactory, Message, NullWorld, _pop
from .config import DEPTH_SOURCES, VehicleConfig
from .link import Link
from .protocol import (CMD_COMPONENT_ARM_DISARM, CMD_DO_SET_MODE, CMD_DO_SET_RELAY, CMD_DO_SET_SERVO,
                       CMD_DO_START_MAG_CAL, CMD_SET_MESSAGE_INTERVAL, EARTH_RADIUS, MASK_POSITION_ONLY, MASK_Z_ONLY,
                       MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, MAV_FRAME_LOCAL_NED, MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                       MAV_STATE_CRITICAL, MODE_NAMES, MODES)

SETPOINT_REFRESH = 1.0   # vehicle s: a set-point is resent this often (and whenever it changes)
#: m below `surface_depth`: a vehicle that ArduSub's SURFACE mode brought to the top (and handed over to
#: ALT_HOLD) bobs around the at-surface depth; it is sent SURFACE again only once it sinks this much deeper
SURFACE_REARM = 1.0
#: the telemetry asked for at connection, Hz
STREAM_RATES = {"ATTITUDE": 10.0, "GLOBAL_POSITION_INT": 10.0, "LOCAL_POSITION_NED": 10.0, "DISTANCE_SENSOR": 10.0,
                "VFR_HUD": 5.0, "SYS_STATUS": 1.0, "GPS_RAW_INT": 1.0, "SCALED_PRESSURE2": 5.0}
PARAM_TIMEOUT = 5.0   # wall s for the vehicle to answer a parameter read or set
MAX_WAITING = 1000    # operator messages (or proposals) waiting for the tree, at most


class MavlinkVehicle:
    """See the module docstring; `link` is a started `Link`."""

    #: what ArduSub telemetry gives (prop and actuator: SYS_STATUS's motor outputs health bit).
    #: No source for buoyancy (can_ascend/descend) or a forward sonar: those checks are unmonitored.
    capabilities = frozenset({"position", "depth", "altitude", "heading", "speed", "battery", "gps", "leak",
                              "prop", "actuator"})

    def __init__(self, link: Link, mission: Mapping[str, Any] | None = None):
        self.link = link
        self.cfg: VehicleConfig = link.cfg
        self._mission = dict(mission or {})
        self._messages: list[Message] = []
        self._proposals: list[Message] = []
        self._weight_dropped = False
        self._payload_on = False
        self._armed_once = False
        # the set-point being flown: (message kind, fields, mode it needs), sent by `_refresh`
        self._setpoint: tuple[str, tuple, int] | None = None
        self._sent: tuple | None = None
        self._sent_vt = -math.inf
        self._holding = False   # the set-point is a hold's (where the vehicle was when it was asked)
        link.on_housekeeping = self._refresh

    # ---- state ---------------------------------------------------------------------------
    x = property(lambda self: self.link.fresh("x"))
    y = property(lambda self: self.link.fresh("y"))
    depth = property(lambda self: self.link.fresh("depth"))
    heading = property(lambda self: self.link.fresh("heading"))
    speed = property(lambda self: self.link.fresh("speed"))
    battery = property(lambda self: self.link.fresh("battery"))

    @property
    def altitude(self) -> float | None:
        return self.link.fresh("altitude")

    @property
    def at_surface(self) -> bool:
        d = self.depth
        return d is not None and d <= self.cfg.surface_depth

    @property
    def gps_fix(self) -> bool:
        return bool(self.link.fresh("gps_fix"))

    @property
    def leak(self) -> bool:
        return self.link.leak

    def _motors(self) -> bool | None:
        if not self.link.link_ok:
            return None
        if self.link.system_status == MAV_STATE_CRITICAL and not self.link.leak:
            return False   # a vehicle failsafe (GCS, battery, EKF, pilot input) has the thrusters
            # (a leak's failsafe is the leak: NoLeaks says so, as it is)
        ok = self.link.fresh("motors_ok")
        return None if ok is None else bool(ok)

    prop_ok = property(_motors)
    actuator_ok = property(_motors)
    can_ascend = property(lambda self: True if self.link.link_ok else None)
    can_descend = property(lambda self: True if self.link.link_ok else None)
    weight_dropped = property(lambda self: self._weight_dropped)
    payload_on = property(lambda self: self._payload_on)

    @property
    def compass_calibrated(self) -> bool:
        return self.cfg.compass_calibration == "skip" or self.link.mag_cal_done

    @property
    def compass_calibrating(self) -> bool:
        cmd = self.link.commands.get("calibrate_compass")
        return cmd is not None and cmd.state in ("pending", "accepted") and not self.link.mag_cal_done

    obstacle_ahead = property(lambda self: False)
    obstacle_distance = property(lambda self: None)
    mission = property(lambda self: self._mission)

    # ---- link, arming, modes, acknowledgements (grown protocol members) ------------------
    @property
    def link_ok(self) -> bool:
        return self.link.link_ok

    @property
    def armed(self) -> bool | None:
        return self.link.armed if self.link.link_ok else None

    @property
    def mode(self) -> str | None:
        m = self.link.mode
        if m is None or not self.link.link_ok:
            return None
        return MODE_NAMES.get(m, str(m))

    def arm(self, on: bool = True) -> None:
        self.link.command("arm", CMD_COMPONENT_ARM_DISARM, (1.0 if on else 0.0,),
                          label="arm" if on else "disarm")

    def set_mode(self, mode: str, *, name: str = "set_mode") -> None:
        number = MODES[mode]
        self.link.command(name, CMD_DO_SET_MODE, (MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, number),
                          label=f"{name}: mode {mode}")

    def command_failure(self, command: str) -> str | None:
        if command == "go_to_altitude":
            command = "go_to_depth"   # it is flown as the depth that gives the altitude
        if command == "drop_weight" and self.cfg.drop_weight is None:
            return "the vehicle has no drop weight (vehicle config drop_weight: none)"
        if command == "set_payload" and self.cfg.payload is None:
            return "the vehicle has no payload output (vehicle config payload: none)"
        return self.link.failure(command)

    # ---- queues ----------------------------------------------------------------------------
    def _drain(self) -> None:
        with self.link.lock:
            fresh, self.link.messages = self.link.messages, []
        for op in fresh:
            t_recv = op["time_received"]
            msg = Message(kind=op["kind"], time_sent=float(op["time_sent"] if op["time_sent"] is not None else t_recv),
                          time_received=t_recv, channel=op["channel"], waypoints=op["waypoints"],
                          data=op["data"])
            queue = self._proposals if msg.channel == "autonomy" else self._messages
            if len(queue) < MAX_WAITING:   # a flood of operator messages is bounded: the rest are dropped
                queue.append(msg)

    def messages(self) -> tuple[Message, ...]:
        self._drain()
        return tuple(self._messages)

    def has_message(self, kind: str) -> bool:
        self._drain()
        return any(m.kind == kind for m in self._messages)

    def pop_message(self, kind: str | None = None) -> Message | None:
        self._drain()
        return _pop(self._messages, kind)

    def proposals(self) -> tuple[Message, ...]:
        self._drain()
        return tuple(self._proposals)

    def pop_proposal(self) -> Message | None:
        self._drain()
        return _pop(self._proposals, None)

    # ---- motion ----------------------------------------------------------------------------
    def _motion(self, name: str, mode: str) -> None:
        link = self.link
        if link.armed:
            self._armed_once = True
        arm = link.commands.get("arm")
        if (self.cfg.auto_arm and not self._armed_once and link.armed is False
                and (arm is None or arm.state == "failed")):
            self.arm(True)   # once: a vehicle disarmed later (failsafe, pilot) stays disarmed
        cmd = link.commands.get(name)
        depth = self.depth
        surfaced = (name == "surface" and cmd is not None and cmd.state == "accepted"
                    and link.mode == MODES["ALT_HOLD"] and depth is not None
                    and depth <= self.cfg.surface_depth + SURFACE_REARM)
        if link.mode != MODES[mode] and not surfaced:   # ArduSub's SURFACE hands over to ALT_HOLD at the top
            if cmd is not None and cmd.state == "accepted":
                link.forget(name)   # the mode changed since (failsafe, pilot): ask again
            self.set_mode(mode, name=name)
        for other in ("go_to", "go_to_depth", "go_to_altitude", "surface", "hold", "stop"):
            if other != name and not (self.cfg.motion == "guided" and mode == "GUIDED"
                                      and other in ("go_to", "go_to_depth", "go_to_altitude", "hold")):
                link.forget(other)

    def _fly(self, kind: str, fields: tuple, mode: str, holding: bool = False) -> None:
        with self.link.lock:
            self._holding = holding
            self._setpoint = (kind, fields, MODES[mode])
            self._refresh()

    def _refresh(self) -> None:
        """Send the set-point when it changed, once its mode is in effect, and every second."""
        sp = self._setpoint
        link = self.link
        if sp is None or link.mode != sp[2]:
            return
        vt = link.now()
        if sp == self._sent and vt - self._sent_vt < SETPOINT_REFRESH:
            return
        kind, f, _ = sp
        d, c = link.d, self.cfg
        if kind == "local" and c.origin is not None:
            # x/y are metres from the configured origin, not from the EKF origin: say where in lat/lon
            x, y, z = f
            lat0, lon0 = c.origin
            lat = lat0 + math.degrees(x / EARTH_RADIUS)
            lon = lon0 + math.degrees(y / (EARTH_RADIUS * math.cos(math.radians(lat0))))
            msg = d.MAVLink_set_position_target_global_int_message(
                int(vt * 1000) & 0xFFFFFFFF, c.target_system, c.target_component, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                MASK_POSITION_ONLY, int(round(lat * 1e7)), int(round(lon * 1e7)), -z, 0, 0, 0, 0, 0, 0, 0, 0)
        elif kind == "local":
            x, y, z = f
            msg = d.MAVLink_set_position_target_local_ned_message(
                int(vt * 1000) & 0xFFFFFFFF, c.target_system, c.target_component, MAV_FRAME_LOCAL_NED,
                MASK_POSITION_ONLY, x, y, z, 0, 0, 0, 0, 0, 0, 0, 0)
        else:
            (z,) = f
            msg = d.MAVLink_set_position_target_global_int_message(
                int(vt * 1000) & 0xFFFFFFFF, c.target_system, c.target_component, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                MASK_Z_ONLY, 0, 0, -z, 0, 0, 0, 0, 0, 0, 0, 0)
        link.send(msg)
        self._sent, self._sent_vt = sp, vt

    def _depth_for_altitude(self, altitude: float) -> float | None:
        d, a = self.depth, self.altitude
        if d is None or a is None:
            return None
        return max(0.0, d + a - altitude)

    def go_to(self, x: float, y: float, depth: float | None = None, altitude: float | None = None,
              speed: float | None = None) -> None:
        if depth is not None and altitude is not None:
            raise ValueError("go_to: give depth or altitude, not both")
        if depth is None and altitude is not None:
            depth = self._depth_for_altitude(float(altitude))
        if depth is None:
            sp = self._setpoint
            depth = sp[1][-1] if sp is not None and sp[0] in ("local", "z") else (self.depth or 0.0)
        self._motion("go_to", "GUIDED")
        self._fly("local", (float(x), float(y), max(0.0, float(depth))), "GUIDED")

    def _here(self) -> tuple[float, float] | None:
        sp = self._setpoint
        if sp is not None and sp[0] == "local":
            return sp[1][0], sp[1][1]
        x, y = self.x, self.y
        return None if x is None or y is None else (x, y)

    def go_to_depth(self, depth: float) -> None:
        if not math.isfinite(float(depth)):
            return
        sp = self._setpoint
        if sp is not None and sp[0] == "local":
            self._fly("local", (sp[1][0], sp[1][1], max(0.0, float(depth))), "GUIDED")
            return
        if self.cfg.motion == "guided":   # one mode for every motion: no GUIDED/ALT_HOLD flapping
            here = self._here()
            if here is None:
                return   # no position: keep what is being flown until it reads again
            self._motion("go_to_depth", "GUIDED")
            self._fly("local", (here[0], here[1], max(0.0, float(depth))), "GUIDED", holding=self._holding)
            return
        self._motion("go_to_depth", "ALT_HOLD")
        self._fly("z", (max(0.0, float(depth)),), "ALT_HOLD")

    def go_to_altitude(self, altitude: float) -> None:
        depth = self._depth_for_altitude(float(altitude))
        if depth is None:
            return   # no bottom lock: keep the current set-point until the altimeter reads again
        self.go_to_depth(depth)

    def _mode_only(self, name: str, mode: str) -> None:
        self._motion(name, mode)
        with self.link.lock:
            self._setpoint = None

    def surface(self) -> None:
        self._mode_only("surface", "SURFACE")

    def hold(self) -> None:
        if self.cfg.motion == "guided":
            if self._holding and self._setpoint is not None and self.link.mode == MODES["GUIDED"]:
                return   # holding already: GUIDED keeps the vehicle at that target
            x, y, d = self.x, self.y, self.depth
            if x is None or y is None or d is None:
                return   # no position: nothing to hold on to until it reads again
            if self.at_surface:
                d = 0.0   # holding at the surface is holding at the top, not just under it
            self._motion("hold", "GUIDED")
            self._fly("local", (x, y, d), "GUIDED", holding=True)
            return
        self._mode_only("hold", "POSHOLD")

    def stop(self) -> None:
        self._mode_only("stop", "MANUAL")

    # ---- actuators ---------------------------------------------------------------------------
    def _actuate(self, name: str, act, on: bool, on_accept) -> None:
        if act.relay is not None:
            self.link.command(name, CMD_DO_SET_RELAY, (act.relay, 1.0 if on else 0.0), on_accept=on_accept,
                              label=f"{name}: relay {act.relay} {'on' if on else 'off'}")
        else:
            self.link.command(name, CMD_DO_SET_SERVO, (act.servo, act.pwm if on else act.off_pwm),
                              on_accept=on_accept, label=f"{name}: servo {act.servo} pwm "
                                                         f"{act.pwm if on else act.off_pwm}")

    def drop_weight(self) -> None:
        if not self._weight_dropped and self.cfg.drop_weight is not None:
            self._actuate("drop_weight", self.cfg.drop_weight, True, self._dropped)

    def _dropped(self) -> None:
        self._weight_dropped = True
        self.link._event("weight_dropped", "drop weight released (acknowledged)")

    def set_payload(self, on: bool) -> None:
        on = bool(on)
        if on == self._payload_on and self.link.commands.get("set_payload") is not None:
            return

        def accepted(on=on):
            if self._payload_on != on:
                self._payload_on = on
                self.link._event("payload_on" if on else "payload_off",
                                 "payload " + ("on" if on else "off") + " (acknowledged)")
        if self.cfg.payload is not None:
            self._actuate("set_payload", self.cfg.payload, on, accepted)

    def calibrate_compass(self) -> None:
        if self.compass_calibrated or self.compass_calibrating:
            return
        # param1 mag mask 0 (all), param2 retry 0, param3 autosave 1, param4 delay 0, param5 autoreboot 0
        self.link.command("calibrate_compass", CMD_DO_START_MAG_CAL, (0, 0, 1, 0, 0),
                          label="calibrate_compass: DO_START_MAG_CAL")

    def distance_to(self, x: float, y: float) -> float:
        px, py = self.x, self.y
        if px is None or py is None:
            return math.inf   # position unknown: not there
        return math.hypot(x - px, y - py)

    def __repr__(self) -> str:
        return f"<MavlinkVehicle {self.link.spec} mode={self.mode} link_ok={self.link_ok}>"


class MavlinkClock:
    """Vehicle time: `now()` follows the vehicle's ``time_boot_ms``; `sleep(dt)` waits until the
    vehicle's clock reaches the next period (so a vehicle simulated faster runs the tree
    faster).  Periods keep to their schedule: a sleep that starts late, because a tick took
    long against a fast vehicle, waits less; one more than a period late drops the missed
    ticks instead of running them in a burst."""

    def __init__(self, backend: "MavlinkBackend"):
        self._b = backend
        self._due: float | None = None

    def now(self) -> float:
        return self._b.link.now()

    def sleep(self, dt: float) -> None:
        if dt > 0:
            now = self._b.link.now()
            due = (now if self._due is None else self._due) + dt
            if due < now - dt:
                due = now
            self._due = due
            self._b.link.wait_until(due)
        self._b.flush_events()


class MavlinkBackend:
    """A `Backend` around a `MavlinkVehicle` (what ``--backend mavlink`` builds)."""

    def __init__(self, connect: str, config: VehicleConfig, scenario: Mapping[str, Any] | None = None,
                 *, link: Link | None = None, start: bool = True, mission: Mapping[str, Any] | None = None):
        """`mission`: the mission parameters (a mission file's), the only source when given;
        else the scenario's, under the vehicle config's ``mission:``.  `start`: connect and
        wait for the vehicle now (else `start()` does, once the tree is checked)."""
        from ..sim.scenario import as_scenario
        scenario = dict(scenario or {})
        ship = None
        waypoints: list = []
        if mission is not None:
            mission = dict(mission)
            ship = mission.get("ship")
            waypoints = list(mission.get("waypoints") or [])
        else:
            mission = {}
            if scenario:
                sc = as_scenario(scenario)
                mission = dict(sc.mission_parameters())
                ship = mission.get("ship")
                waypoints = list(sc.waypoints)
            mission.update(config.mission)
        self.connect, self.config = connect, config
        self.link = link or Link(connect, config)
        self.vehicle = MavlinkVehicle(self.link, mission)
        self.mission = mission
        self.clock = MavlinkClock(self)
        self.events: list[dict] = []
        self._listeners: list = []
        self.time_limit = scenario.get("time_limit")
        self.world = NullWorld(ship=tuple(ship) if ship else None, stand_off=mission.get("stand_off"),
                               waypoints=waypoints)
        self.started = False
        if start:
            self.start()

    def start(self) -> None:
        """Start the link and wait for the vehicle (see `_prepare`); a LoadError when it is not there."""
        if self.started:
            return
        self.started = True
        connect, config = self.connect, self.config
        if True:
            self.link.start()
            if not self.link.wait_heartbeat(config.connect_timeout):
                self.close()
                from ...core.errors import LoadError
                raise LoadError(f"no HEARTBEAT from system {config.target_system} component "
                                f"{config.target_component} on {connect} within {config.connect_timeout:g} s",
                                hint="is the vehicle on and the connection string right? (check target_system "
                                     "in --vehicle-config)", code="no-connection")
            try:
                self._prepare(connect, config)
            except BaseException:
                self.close()
                raise
            self.flush_events()

    def _prepare(self, connect: str, config: VehicleConfig) -> None:
        """Before the first tick: the parameters set and verified, the ground pressure known, the
        streams asked for and heard (heartbeat, status, depth, position), what the vehicle cannot
        do said.  Anything wrong is a LoadError (exit 2) before anything is armed or commanded."""
        from ...core.errors import LoadError
        link = self.link
        wrong = []
        for name, value in config.params.items():
            got = link.param(name, PARAM_TIMEOUT, value)
            if got is None:
                wrong.append(f"{name}: no answer to PARAM_SET")
            elif not math.isclose(got, value, rel_tol=1e-6, abs_tol=1e-6):
                wrong.append(f"{name}: set to {value:g}, reads back {got:g}")
        if wrong:
            raise LoadError("the vehicle's parameters are not as the vehicle config says: " + "; ".join(wrong),
                            hint="check the names and values in --vehicle-config params: (ArduSub's full "
                                 "parameter list is in QGroundControl or MAVProxy's `param show`)",
                            code="vehicle-params")
        self._check_outputs(config)
        if config.ground_pressure is None:
            instance = DEPTH_SOURCES[config.depth]
            pname = f"BARO{instance}_GND_PRESS"
            got = link.param(pname, PARAM_TIMEOUT)
            if got is None or not 30000.0 <= got <= 120000.0:
                raise LoadError(f"cannot read the ground pressure of the depth sensor ({pname}: "
                                f"{'no answer' if got is None else got})", code="no-connection",
                                hint="give ground_pressure: HPA in --vehicle-config, or depth: the sensor the "
                                     "vehicle has")
            sg = link.param("BARO_SPEC_GRAV", PARAM_TIMEOUT)
            with link.lock:
                link.ground_pressure = got / 100.0
                if sg is not None and 0.5 <= sg <= 2.0:
                    link.specific_gravity = sg
        if config.request_streams:
            self.request_streams()
        missing = link.wait_ready(config.ready_timeout)
        if missing:
            raise LoadError(f"the vehicle on {connect} is not ready after {config.ready_timeout:g} s: not heard "
                            + ", ".join(missing), code="vehicle-not-ready",
                            hint="a vehicle without a position estimate (no GPS/DVL lock, EKF not ready) cannot "
                                 "fly a mission; raise ready_timeout in --vehicle-config to wait longer")
        with link.lock:
            if config.drop_weight is None:
                link._event("capability", "the vehicle has no drop weight (vehicle config drop_weight: none): "
                            "DropWeight fails, and the tree's fallback (a powered ascent) is what runs")
            if config.payload is None:
                link._event("capability", "the vehicle has no payload output (vehicle config payload: none)")

    def _check_outputs(self, config: VehicleConfig) -> None:
        """The relays and servos of the drop weight and the payload are ones ArduSub will work:
        a relay needs RELAY<n>_FUNCTION 1 (relay) and a pin, a servo an output no function uses
        (SERVO<n>_FUNCTION 0, or an RC pass-through); else ArduSub refuses the command in flight
        ("Channel 10 is already in use").  A vehicle without the parameter is not checked."""
        from ...core.errors import LoadError
        problems = []
        for what, act in (("drop_weight", config.drop_weight), ("payload", config.payload)):
            if act is None:
                continue
            if act.relay is not None:
                fn = self.link.param(f"RELAY{act.relay + 1}_FUNCTION", PARAM_TIMEOUT)
                pin = self.link.param(f"RELAY{act.relay + 1}_PIN", PARAM_TIMEOUT)
                if fn is not None and int(fn) != 1:
                    problems.append(f"{what}: relay {act.relay} is RELAY{act.relay + 1}, whose RELAY{act.relay + 1}"
                                    f"_FUNCTION is {fn:g}, not 1 (relay)")
                elif pin is not None and pin < 0:
                    problems.append(f"{what}: relay {act.relay} (RELAY{act.relay + 1}) has no pin "
                                    f"(RELAY{act.relay + 1}_PIN -1)")
            elif act.servo is not None:
                fn = self.link.param(f"SERVO{act.servo}_FUNCTION", PARAM_TIMEOUT)
                if fn is not None and not (int(fn) == 0 or 51 <= int(fn) <= 66):
                    problems.append(f"{what}: servo {act.servo} is in use (SERVO{act.servo}_FUNCTION {fn:g}); "
                                    "ArduSub refuses DO_SET_SERVO on it")
        if problems:
            raise LoadError("the vehicle cannot work the outputs the vehicle config names: " + "; ".join(problems),
                            hint="pick a free output (SERVO<n>_FUNCTION 0) or a configured relay, or say "
                                 "drop_weight: none / payload: none", code="vehicle-outputs")

    def request_streams(self) -> None:
        """Ask for the telemetry the vehicle members read (MAV_CMD_SET_MESSAGE_INTERVAL), as a
        ground station does; a vehicle that refuses one is reported, not fatal."""
        d = self.link.d
        for name, hz in STREAM_RATES.items():
            self.link.command(f"interval:{name}", CMD_SET_MESSAGE_INTERVAL,
                              (getattr(d, "MAVLINK_MSG_ID_" + name), 1e6 / hz),
                              label=f"stream {name} at {hz:g} Hz", quiet=True)

    @property
    def time(self) -> float:
        return self.link.now()

    @property
    def expired(self) -> bool:
        return self.time_limit is not None and self.time >= float(self.time_limit) - 1e-9

    #: the optional members it has (`bt_interp.backends.base.BACKEND_FEATURES`)
    features = frozenset({"events", "summary", "close", "start", "expiry", "mission", "mission_hook"})

    def mission_hook(self, context):
        """The rules an ArduSub mission follows (`bt_interp.core.mission`): the AUV mission's
        (`bt_interp.plugins.auv.AuvMission`), for a run whose plugins declare none."""
        import importlib
        return importlib.import_module("bt_interp.plugins.auv").AuvMission(context)

    def add_listener(self, fn) -> None:
        """Call `fn(event)` for every event, starting with those of the connection."""
        for ev in self.events:
            fn(ev)
        self._listeners.append(fn)

    def flush_events(self) -> None:
        with self.link.lock:
            pending, self.link.events = self.link.events, []
        for vt, kind, detail, data in pending:
            ev = {"time": round(vt, 3), "kind": kind, "detail": detail, "data": data}
            self.events.append(ev)
            for fn in self._listeners:
                fn(ev)

    def step(self, dt: float) -> None:
        self.clock.sleep(dt)

    def sample(self) -> dict:
        v = self.vehicle
        return {"t": round(self.time, 3), "x": v.x, "y": v.y, "depth": v.depth, "altitude": v.altitude,
                "heading": v.heading, "speed": v.speed, "battery": v.battery, "leak": v.leak,
                "at_surface": v.at_surface, "weight_dropped": v.weight_dropped, "payload_on": v.payload_on,
                "mode": v.mode, "armed": v.armed, "link_ok": v.link_ok}

    def summary(self) -> dict:
        s = self.link.stats
        battery = self.vehicle.battery
        return {"time": round(self.time, 2), "distance": round(self.link.distance, 1),
                "battery": battery if battery is not None else float("nan"),
                "faults": (["leak"] if self.link.leak else []) + (["link_loss"] if s.link_losses else []),
                "at_surface": self.vehicle.at_surface,
                "weight_dropped": self.vehicle.weight_dropped, "link": self.link.spec,
                "link_losses": s.link_losses, "messages_received": s.received, "messages_sent": s.sent,
                "bad_messages": s.bad, "foreign_messages": s.foreign, "command_retries": s.retries,
                "failed_commands": list(s.failed_commands)}

    def close(self) -> None:
        self.link.close()


def create_backend(scenario: Mapping[str, Any] | None, *, connect: str, config: VehicleConfig) -> MavlinkBackend:
    return MavlinkBackend(connect, config, scenario)


def from_options(options: Any) -> MavlinkBackend:
    """``--backend mavlink``: the link `options.connect` (default tcp:127.0.0.1:5760), the vehicle
    mapping `options.vehicle_config`, the mission from ``--mission`` (the only source when given)
    else the scenario's.  It connects in `start()`, once the tree is loaded and checked."""
    from .. import scenario_dict, scenario_for
    from .config import load_vehicle_config
    scenario = scenario_for(options)
    mission = None
    if options.mission:
        from ..mission_file import load_mission
        mission = load_mission(options.mission).parameters()
    return MavlinkBackend(options.connect or "tcp:127.0.0.1:5760", load_vehicle_config(options.vehicle_config),
                          scenario_dict(scenario), start=False, mission=mission)


#: the ``mavlink`` entry point of group ``bt_interp.backends``
BACKEND = BackendFactory(create=from_options, options=("connect", "vehicle_config"),
                         capabilities=frozenset(MavlinkVehicle.capabilities),
                         description="a MAVLink vehicle (ArduSub): --connect, --vehicle-config")


__all__ = ["MavlinkVehicle", "MavlinkClock", "MavlinkBackend", "create_backend", "from_options", "BACKEND"]
