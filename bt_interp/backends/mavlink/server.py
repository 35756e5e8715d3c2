"""``btrun serve-sim``: the built-in simulator served as an ArduSub-flavoured MAVLink vehicle.

The simulator runs at up to `speedup` x real time (slower when the machine cannot keep
up) and speaks MAVLink 2 as system 1, component 1 (MAV_TYPE_SUBMARINE, ArduPilot
autopilot), so `btrun --backend mavlink`, MAVProxy or QGroundControl can fly it:

* telemetry streamed in vehicle time: HEARTBEAT, SYS_STATUS, GPS_RAW_INT (1 Hz), ATTITUDE,
  GLOBAL_POSITION_INT, LOCAL_POSITION_NED, DISTANCE_SENSOR (10 Hz), VFR_HUD (5 Hz);
  MAV_CMD_SET_MESSAGE_INTERVAL changes a stream's interval;
* commands (each answered with a COMMAND_ACK): DO_SET_MODE (and legacy SET_MODE),
  COMPONENT_ARM_DISARM, DO_SET_RELAY, DO_SET_SERVO, DO_START_MAG_CAL, SET_MESSAGE_INTERVAL;
  others are UNSUPPORTED;
* modes: MANUAL / STABILIZE / ACRO (thrusters idle: the vehicle floats up), ALT_HOLD (hold
  the depth at entry, or the SET_POSITION_TARGET_GLOBAL_INT z target), GUIDED (fly to
  SET_POSITION_TARGET_LOCAL_NED / _GLOBAL_INT targets), POSHOLD (hold), SURFACE, SURFTRAK
  (hold the altitude at entry); AUTO and CIRCLE are refused (no mission upload here).
  Disarmed, the thrusters are idle whatever the mode.  The simulated vehicle is a torpedo
  AUV: it needs way on to change depth, so "holding" at depth is a slow loiter;
* a leak: STATUSTEXT "Leak Detected" (CRITICAL) at once and every 20 s while wet, and the
  SYS_STATUS water-sensor bit unhealthy;
* the GCS failsafe: once a GCS (system SYSID_MYGCS) has been heard and while armed, no
  HEARTBEAT from it for FS_GCS_TIMEOUT vehicle seconds (and at least `FAILSAFE_WALL_FLOOR`
  wall seconds, so a GCS starved of CPU for an instant does not trip it at high speedups)
  sends "MYGCS: 255, heartbeat lost" and does what FS_GCS_ENABLE says (ArduSub's values:
  0 nothing, 1 warn, 2 disarm, 3 ALT_HOLD, 4 SURFACE; 4 by default here);
* parameters SYSID_THISMAV, SYSID_MYGCS, FS_GCS_ENABLE, FS_GCS_TIMEOUT, FS_LEAK_ENABLE (1 warn,
  2 SURFACE on a leak) through PARAM_REQUEST_LIST / _READ / PARAM_SET; an empty mission
  (MISSION_COUNT 0) and AUTOPILOT_VERSION for the ground stations that ask;
* the scenario's operator messages (go, continue, waypoints...) as ``BT {...}`` STATUSTEXTs.

The simulated world stands still at time 0 until a ground station arms the vehicle, changes
its mode or works a relay, servo or the compass calibration (asking for streams, parameters
or versions does not start it), so a mission starts when its ground station starts it.
"""

from __future__ import annotations

import math
import time
from typing import Any, Callable

from .config import VehicleConfig
from .protocol import (CMD_COMPONENT_ARM_DISARM, CMD_DO_SET_MODE, CMD_DO_SET_RELAY, CMD_DO_SET_SERVO,
                       CMD_DO_START_MAG_CAL, CMD_SET_MESSAGE_INTERVAL, EARTH_RADIUS, LEAK_TEXT,
                       MAG_CAL_SUCCESS, MAV_AUTOPILOT_ARDUPILOTMEGA, MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                       MAV_MODE_FLAG_SAFETY_ARMED, MAV_SENSOR_ROTATION_PITCH_270, MAV_SEVERITY_CRITICAL,
                       MAV_SEVERITY_INFO, MAV_SEVERITY_WARNING, MAV_STATE_ACTIVE, MAV_STATE_STANDBY,
                       MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS, MAV_SYS_STATUS_SENSOR_WATER, MAV_TYPE_GCS,
                       MAV_TYPE_SUBMARINE, MODE_NAMES, MODES, RESULT_ACCEPTED, RESULT_DENIED,
                       RESULT_UNSUPPORTED, chunks, dialect, encode_operator)
from .transport import open_transport, wait_readable

FAILSAFE_WALL_FLOOR = 0.5   # s
DEFAULT_ORIGIN = (47.0, 8.0)  # lat, lon of the local frame's origin when the config gives none
#: message -> interval in vehicle seconds
STREAMS = {"HEARTBEAT": 1.0, "SYS_STATUS": 1.0, "GPS_RAW_INT": 1.0, "ATTITUDE": 0.1,
           "GLOBAL_POSITION_INT": 0.1, "LOCAL_POSITION_NED": 0.1, "DISTANCE_SENSOR": 0.1, "VFR_HUD": 0.2,
           "SCALED_PRESSURE2": 0.2}
GROUND_PRESSURE = 1013.25   # hPa at the surface (BARO2_GND_PRESS, in Pa, says it)
HPA_PER_METRE = 1000.0 * 9.80665 / 100.0   # fresh water (BARO_SPEC_GRAV 1)
RESULT_FAILED = 4
SURFACE_TOP = 0.05   # m: SURFACE has reached the top (ArduSub then switches to ALT_HOLD)
SURFACE_DWELL = 1.0  # vehicle s in SURFACE before that: a HEARTBEAT shows it (as ArduSub SITL's do)
SENSORS = MAV_SYS_STATUS_SENSOR_WATER | MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
REFUSED_MODES = ("AUTO", "CIRCLE", "MOTOR_DETECT")
#: FS_GCS_ENABLE values (ArduSub/defines.h) -> what the failsafe does
GCS_FAILSAFE_ACTIONS = {0: "OFF", 1: "WARN", 2: "DISARM", 3: "ALT_HOLD", 4: "SURFACE"}
PARAM_LIMITS = {"SYSID_MYGCS": (1, 255), "FS_GCS_ENABLE": (0, 4), "FS_GCS_TIMEOUT": (0.1, 120.0),
                "FS_LEAK_ENABLE": (0, 2)}
#: the commands that start the world (asking for streams, parameters or versions does not)
START_COMMANDS = (CMD_DO_SET_MODE, CMD_COMPONENT_ARM_DISARM, CMD_DO_SET_RELAY, CMD_DO_SET_SERVO, CMD_DO_START_MAG_CAL)
CMD_REQUEST_MESSAGE = 512
CMD_REQUEST_AUTOPILOT_CAPABILITIES = 520


class SimServer:
    """One simulator behind one MAVLink connection (``tcpin:``, ``udpin:``, ``udpout:``, serial)."""

    def __init__(self, scenario, connect: str, *, speedup: float = 1.0, seed: int | None = None,
                 config: VehicleConfig | None = None, gcs_sysid: int = 255, gcs_timeout: float = 5.0,
                 gcs_failsafe: str = "SURFACE", link_loss: tuple[float, float] | None = None,
                 log: Callable[[str], None] = print, wall: Callable[[], float] = time.monotonic,
                 transport=None):
        from ..sim import Simulator
        from .config import from_dict
        self.sim = Simulator(scenario, seed=seed)
        self.cfg = config or from_dict({})
        self.speedup = float(speedup)
        if gcs_failsafe not in GCS_FAILSAFE_ACTIONS.values():
            raise ValueError(f"gcs_failsafe must be one of {sorted(GCS_FAILSAFE_ACTIONS.values())}")
        fs_enable = {v: k for k, v in GCS_FAILSAFE_ACTIONS.items()}[gcs_failsafe]
        #: ArduSub parameters a ground station can read and set (PARAM_REQUEST_LIST / PARAM_SET)
        self.params: dict[str, float] = {"SYSID_THISMAV": 1.0, "SYSID_MYGCS": float(gcs_sysid),
                                         "FS_GCS_ENABLE": float(fs_enable), "FS_GCS_TIMEOUT": float(gcs_timeout),
                                         "FS_LEAK_ENABLE": 1.0,
                                         "BARO2_GND_PRESS": GROUND_PRESSURE * 100.0, "BARO_SPEC_GRAV": 1.0}
        # outputs as ArduSub has them: a relay the vehicle config names is configured (RELAYn_FUNCTION
        # 1 and a pin), the others are not (DO_SET_RELAY FAILS on them); SERVO1-8 drive the thrusters
        # (functions 33-40) and refuse DO_SET_SERVO, the others are free
        relays = {a.relay for a in (self.cfg.drop_weight, self.cfg.payload) if a is not None and a.relay is not None}
        for n in range(6):
            self.params[f"RELAY{n + 1}_FUNCTION"] = 1.0 if n in relays else 0.0
            self.params[f"RELAY{n + 1}_PIN"] = float(13 + n) if n in relays else -1.0
        for n in range(1, 17):
            self.params[f"SERVO{n}_FUNCTION"] = float(32 + n) if n <= 8 else 0.0
        self.params["SERVO9_FUNCTION"] = 59.0    # as ArduPilot's sub.parm: RCIN9 pass-through (usable)
        self.params["SERVO10_FUNCTION"] = 7.0    # the camera mount's tilt: "Channel 10 is already in use"
        self.link_loss = link_loss
        self.log = log
        self.wall = wall
        self.origin = self.cfg.origin or DEFAULT_ORIGIN
        self.transport = transport or open_transport(connect, source_system=1, source_component=1)
        self.spec = connect
        self.d = dialect()
        self.mav = self.d.MAVLink(self.transport, srcSystem=1, srcComponent=1)
        self.mav.robust_parsing = True
        self.mode = MODES["MANUAL"]
        self.mode_since = 0.0
        self.armed = False
        self.intervals = dict(STREAMS)
        self.next_send = {name: 0.0 for name in STREAMS}
        self.started = False
        self.gcs_seen_vt: float | None = None
        self.gcs_seen_wall: float | None = None
        self.failsafe = False
        self.last_gcs_warn = -math.inf
        self.last_leak_text = -math.inf
        self.althold_depth = 0.0
        self.text_id = 0
        self.stats = {"sent": 0, "received": 0, "bad": 0, "commands": 0}
        self._was_calibrated = self.sim.vehicle.compass_calibrated
        self._stop = False
        self._new_peer = False
        self.sim.add_listener(lambda ev: self.log(f"{ev['time']:9.1f}  [{ev['kind']}] {ev['detail']}"))
        self._apply_mode()

    # ---- parameters -------------------------------------------------------------------------------
    @property
    def gcs_sysid(self) -> int:
        return int(self.params["SYSID_MYGCS"])

    @property
    def gcs_timeout(self) -> float:
        return self.params["FS_GCS_TIMEOUT"]

    @property
    def gcs_failsafe(self) -> str:
        return GCS_FAILSAFE_ACTIONS[int(self.params["FS_GCS_ENABLE"])]

    def send_param(self, name: str) -> None:
        names = list(self.params)
        self.send(self.d.MAVLink_param_value_message(name.encode(), self.params[name], param_type(name),
                                                     len(names), names.index(name)))

    # ---- time ---------------------------------------------------------------------------------
    @property
    def boot_ms(self) -> int:
        return int(round(self.sim.time * 1000)) & 0xFFFFFFFF

    def link_down(self) -> bool:
        if self.link_loss is None:
            return False
        start, duration = self.link_loss
        return start <= self.sim.time < start + duration

    def stop(self) -> None:
        self._stop = True

    def serve(self, until: float | None = None) -> None:
        """Serve until `stop()` (or, for tests, until vehicle time `until`)."""
        dt = self.sim.dt
        wall0 = None
        last_idle_hb = -math.inf
        try:
            while not self._stop and (until is None or self.sim.time < until):
                self.poll()
                if not self.started:   # the world stands still at t=0: say so once a wall second
                    w = self.wall()
                    if w - last_idle_hb >= 1.0 or self._new_peer:
                        self._new_peer = False
                        for name in STREAMS:
                            self.send_named(name)
                        last_idle_hb = w
                    wait_readable(self.transport, 0.02)
                    continue
                w = self.wall()
                if wall0 is None:
                    wall0 = w - self.sim.time / self.speedup
                target = (w - wall0) * self.speedup
                if target - self.sim.time > 20 * dt:   # cannot keep up: run slower, not in bursts
                    wall0 = w - self.sim.time / self.speedup
                    target = self.sim.time + dt
                n = 0
                while self.sim.time + dt / 2 <= target and n < 20:
                    self.step()
                    n += 1
                    self.poll()
                if n == 0:
                    wait_readable(self.transport, max(0.0, min(0.02, (self.sim.time + dt - target) / self.speedup)))
        finally:
            self.transport.close()

    # ---- one step -------------------------------------------------------------------------------
    def step(self) -> None:
        sim, v = self.sim, self.sim.vehicle
        sim.step()
        t = sim.time
        self.check_failsafe()
        self.surfaced()
        if v.compass_calibrated and not self._was_calibrated:
            self.send(self.d.MAVLink_mag_cal_report_message(0, 1, MAG_CAL_SUCCESS, 1, 0.5, 0, 0, 0, 1, 1, 1,
                                                            0, 0, 0, 1.0, 0, 0, 1.0))
        self._was_calibrated = v.compass_calibrated
        if v._leak and t - self.last_leak_text >= 20.0:
            if self.last_leak_text == -math.inf and self.params["FS_LEAK_ENABLE"] == 2 and self.armed \
                    and self.mode != MODES["SURFACE"]:
                self.mode, self.mode_since = MODES["SURFACE"], t   # FS_LEAK_SURFACE
                self.log(f"{t:9.1f}  [failsafe] leak: mode SURFACE")
                self._apply_mode()
            self.last_leak_text = t
            self.text(LEAK_TEXT, MAV_SEVERITY_CRITICAL)
        elif not v._leak:
            self.last_leak_text = -math.inf
        for queue in (v._messages, v._proposals):
            while queue:
                msg = queue.pop(0)
                self.text(encode_operator(msg, msg.time_sent), MAV_SEVERITY_INFO)
        for name, interval in self.intervals.items():
            if interval > 0 and t >= self.next_send[name] - 1e-9:
                self.next_send[name] = t + interval
                self.send_named(name)

    def surfaced(self) -> None:
        """ArduSub's SURFACE mode ends itself at the top: ALT_HOLD at the surface (as measured on SITL)."""
        if self.mode == MODES["SURFACE"] and self.armed and self.sim.vehicle._depth <= SURFACE_TOP \
                and self.sim.time - self.mode_since >= SURFACE_DWELL:
            self.mode = MODES["ALT_HOLD"]
            self.althold_depth = 0.0
            self.mode_since = self.sim.time
            self.log(f"{self.sim.time:9.1f}  [mode] ALT_HOLD (surfaced)")
            self._apply_mode()
            self.send_named("HEARTBEAT")

    def check_failsafe(self) -> None:
        if self.gcs_seen_vt is None or self.gcs_seen_wall is None or self.gcs_failsafe == "OFF":
            return
        quiet = self.sim.time - self.gcs_seen_vt
        if quiet < self.gcs_timeout or self.wall() - self.gcs_seen_wall < FAILSAFE_WALL_FLOOR:
            if self.failsafe and quiet < self.gcs_timeout:
                self.failsafe = False
                self.log(f"{self.sim.time:9.1f}  [failsafe] GCS heartbeat back: failsafe cleared")
            return
        if self.sim.time - self.last_gcs_warn > 30.0:
            self.last_gcs_warn = self.sim.time
            self.text(f"MYGCS: {self.gcs_sysid}, heartbeat lost", MAV_SEVERITY_WARNING)
        if self.failsafe or not self.armed or self.gcs_failsafe == "WARN":
            return
        self.failsafe = True
        if self.gcs_failsafe == "DISARM":
            self.armed = False
            what = "disarmed"
        else:
            self.mode, self.mode_since = MODES[self.gcs_failsafe], self.sim.time
            what = f"mode {self.gcs_failsafe}"
        self.log(f"{self.sim.time:9.1f}  [failsafe] GCS heartbeat lost for {quiet:.1f} s: {what}")
        self._apply_mode()

    # ---- sending --------------------------------------------------------------------------------
    def send(self, msg) -> None:
        if self.link_down():
            return
        self.mav.send(msg)
        self.stats["sent"] += 1

    def text(self, text: str, severity: int) -> None:
        parts = chunks(text)
        if len(parts) == 1:
            self.send(self.d.MAVLink_statustext_message(severity, parts[0].encode(), 0, 0))
            return
        self.text_id = self.text_id % 65535 + 1
        for seq, part in enumerate(parts):
            self.send(self.d.MAVLink_statustext_message(severity, part.encode(), self.text_id, seq))

    def send_named(self, name: str) -> None:
        sim, v, d = self.sim, self.sim.vehicle, self.d
        ms = self.boot_ms
        if name == "HEARTBEAT":
            base = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
            state = MAV_STATE_ACTIVE if self.armed else MAV_STATE_STANDBY
            self.send(d.MAVLink_heartbeat_message(MAV_TYPE_SUBMARINE, MAV_AUTOPILOT_ARDUPILOTMEGA, base,
                                                  self.mode, state, 3))
        elif name == "SYS_STATUS":
            # every bit healthy but what is not (as ArduPilot reports sensors it does not have),
            # so ground stations do not read a missing fence as a breached one
            health = 0x7FFFFFFF & ~(MAV_SYS_STATUS_SENSOR_WATER if v._leak else 0) \
                & ~(0 if v._prop_ok and v._actuator_ok else MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS)
            self.send(d.MAVLink_sys_status_message(SENSORS, SENSORS, health, 0, 16000, -1,
                                                   max(0, min(100, int(round(v._battery * 100)))),
                                                   0, 0, 0, 0, 0, 0, 0, 0, 0))
        elif name == "GPS_RAW_INT":
            lat, lon = self.latlon()
            self.send(d.MAVLink_gps_raw_int_message(int(sim.time * 1e6), 3 if v.gps_fix else 1, lat, lon,
                                                    int(-v._depth * 1000), 100 if v.gps_fix else 65535,
                                                    65535, 65535, 65535, 10 if v.gps_fix else 0))
        elif name == "ATTITUDE":
            self.send(d.MAVLink_attitude_message(ms, 0.0, 0.0, v._heading, 0.0, 0.0, 0.0))
        elif name == "GLOBAL_POSITION_INT":
            lat, lon = self.latlon()
            vn, ve = v._speed * math.cos(v._heading), v._speed * math.sin(v._heading)
            hdg = int(round(math.degrees(v._heading) * 100)) % 36000
            self.send(d.MAVLink_global_position_int_message(ms, lat, lon, int(-v._depth * 1000),
                                                            int(-v._depth * 1000), int(vn * 100), int(ve * 100),
                                                            0, hdg))
        elif name == "LOCAL_POSITION_NED":
            vn, ve = v._speed * math.cos(v._heading), v._speed * math.sin(v._heading)
            self.send(d.MAVLink_local_position_ned_message(ms, v._x, v._y, v._depth, vn, ve, 0.0))
        elif name == "DISTANCE_SENSOR":
            top = int(min(65000, sim.params.altitude_range * 100))
            alt = v._altitude
            cur = top if alt is None else int(max(0, min(top - 1, round(alt * 100))))
            self.send(d.MAVLink_distance_sensor_message(ms, 20, top, cur, 1, 0, MAV_SENSOR_ROTATION_PITCH_270,
                                                        255))
        elif name == "SCALED_PRESSURE2":
            self.send(d.MAVLink_scaled_pressure2_message(ms, GROUND_PRESSURE + v._depth * HPA_PER_METRE, 0.0, 1500))
        elif name == "VFR_HUD":
            self.send(d.MAVLink_vfr_hud_message(v._speed, v._speed, int(math.degrees(v._heading)) % 360, 0,
                                                -v._depth, 0.0))

    def latlon(self) -> tuple[int, int]:
        lat0, lon0 = self.origin
        v = self.sim.vehicle
        lat = lat0 + math.degrees(v._x / EARTH_RADIUS)
        lon = lon0 + math.degrees(v._y / (EARTH_RADIUS * math.cos(math.radians(lat0))))
        return int(round(lat * 1e7)), int(round(lon * 1e7))

    # ---- receiving -------------------------------------------------------------------------------
    def poll(self) -> None:
        peers = getattr(self.transport, "peers_seen", 0)
        data = self.transport.recv()
        if getattr(self.transport, "peers_seen", 0) != peers:
            self._new_peer = True   # a new ground station: tell it at once who and where we are
            for name in STREAMS:
                self.send_named(name)
        if not data:
            return
        if self.link_down():
            return   # the link is cut: what the GCS sends is lost
        try:
            msgs = self.mav.parse_buffer(data) or []
        except Exception:   # noqa: BLE001 - garbage pymavlink cannot resync on
            self.stats["bad"] += 1
            return
        for m in msgs:
            self.handle(m)

    def handle(self, m) -> None:
        t = m.get_type()
        if t == "BAD_DATA" or t.startswith("UNKNOWN"):
            self.stats["bad"] += 1
            return
        self.stats["received"] += 1
        if t == "HEARTBEAT":
            if m.type == MAV_TYPE_GCS and m.get_srcSystem() == self.gcs_sysid:
                if self.gcs_seen_vt is None:
                    self.log(f"{self.sim.time:9.1f}  [gcs] ground station {m.get_srcSystem()} heard")
                self.gcs_seen_vt, self.gcs_seen_wall = self.sim.time, self.wall()
            return
        target = getattr(m, "target_system", None)
        if target not in (None, 0, 1):
            return
        if t == "PARAM_REQUEST_LIST":
            for each in self.params:
                self.send_param(each)
            return
        if t == "PARAM_REQUEST_READ":
            names = list(self.params)
            pid = _param_id(m.param_id)
            if pid in self.params:
                self.send_param(pid)
            elif 0 <= m.param_index < len(names):
                self.send_param(names[m.param_index])
            return
        if t == "PARAM_SET":
            name = _param_id(m.param_id)
            lo, hi = PARAM_LIMITS.get(name, (None, None))
            if lo is not None and lo <= m.param_value <= hi:
                value = float(m.param_value) if name == "FS_GCS_TIMEOUT" else float(int(m.param_value))
                if value != self.params[name]:
                    self.params[name] = value
                    self.log(f"{self.sim.time:9.1f}  [param] {name} = {value:g}")
            if name in self.params:
                self.send_param(name)   # ArduPilot answers a PARAM_SET with the value it now has
            return
        if t == "MISSION_REQUEST_LIST":
            self.send(self.d.MAVLink_mission_count_message(m.get_srcSystem(), m.get_srcComponent(), 0,
                                                           getattr(m, "mission_type", 0)))
            return
        if t == "COMMAND_INT":   # as ArduPilot: the same command, x/y/z in param5-7, its own ACK
            cl = self.d.MAVLink_command_long_message(m.target_system, m.target_component, m.command, 0, m.param1,
                                                     m.param2, m.param3, m.param4, float(m.x), float(m.y), m.z)
            cl._header = m._header   # who sent it: the ACK goes back to them
            m, t = cl, "COMMAND_LONG"
        if t == "COMMAND_LONG" and not all(math.isfinite(p) for p in (m.param1, m.param2, m.param3, m.param4,
                                                                       m.param5, m.param6, m.param7)):
            self.stats["commands"] += 1   # invalid parameters: refused (DENIED), never acted on
            self.send(self.d.MAVLink_command_ack_message(m.command, RESULT_DENIED, 0, 0, m.get_srcSystem(),
                                                         m.get_srcComponent()))
            return
        if not self.started and (t == "SET_MODE" or (t == "COMMAND_LONG" and m.command in START_COMMANDS)):
            self.started = True
            self.log(f"{self.sim.time:9.1f}  [gcs] first command from system {m.get_srcSystem()}: "
                     "the simulation starts")
        if t == "COMMAND_LONG":
            self.stats["commands"] += 1
            result = self.command(m)
            self.send(self.d.MAVLink_command_ack_message(m.command, result, 0, 0, m.get_srcSystem(),
                                                         m.get_srcComponent()))
        elif t == "SET_MODE":
            if m.base_mode & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                self.set_mode(int(m.custom_mode))
        elif t.startswith("SET_POSITION_TARGET") and not all(
                math.isfinite(getattr(m, f, 0.0)) for f in ("x", "y", "z", "alt")):
            return   # a non-finite target is no target
        elif t == "SET_POSITION_TARGET_LOCAL_NED":
            if self.mode == MODES["GUIDED"] and m.coordinate_frame == 1 and not m.type_mask & 7:
                self.guided(float(m.x), float(m.y), max(0.0, float(m.z)))
        elif t == "SET_POSITION_TARGET_GLOBAL_INT":
            if self.mode == MODES["ALT_HOLD"] and not m.type_mask & 4:
                self.althold_depth = max(0.0, -float(m.alt))
                self._apply_mode()
            elif self.mode == MODES["GUIDED"] and not m.type_mask & 7:
                lat0, lon0 = self.origin
                x = math.radians(m.lat_int / 1e7 - lat0) * EARTH_RADIUS
                y = math.radians(m.lon_int / 1e7 - lon0) * EARTH_RADIUS * math.cos(math.radians(lat0))
                self.guided(x, y, max(0.0, -float(m.alt)))

    def command(self, m) -> int:
        c, v = m.command, self.sim.vehicle
        if c == CMD_DO_SET_MODE:
            if not int(m.param1) & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                return RESULT_DENIED
            return self.set_mode(int(m.param2))
        if c == CMD_COMPONENT_ARM_DISARM:
            on = m.param1 >= 0.5
            if on != self.armed:
                self.armed = on
                self.log(f"{self.sim.time:9.1f}  [armed] " + ("armed" if on else "disarmed"))
                self._apply_mode()
            return RESULT_ACCEPTED
        if c == CMD_DO_SET_RELAY:
            inst, on = int(m.param1), m.param2 >= 0.5
            if not 0 <= inst < 6 or self.params[f"RELAY{inst + 1}_FUNCTION"] != 1.0:
                return RESULT_FAILED   # as ArduSub: an unconfigured relay
            pay, drop = self.cfg.payload, self.cfg.drop_weight
            if pay is not None and pay.relay == inst:
                v.set_payload(on)
            if drop is not None and drop.relay == inst and on:
                v.drop_weight()
            return RESULT_ACCEPTED
        if c == CMD_DO_SET_SERVO:
            inst, pwm = int(m.param1), m.param2
            fn = self.params.get(f"SERVO{inst}_FUNCTION") if 1 <= inst <= 16 else None
            if fn is None or not (fn == 0.0 or 51.0 <= fn <= 66.0):
                return RESULT_FAILED   # as ArduSub: "ServoRelayEvent: Channel N is already in use"
            pay, drop = self.cfg.payload, self.cfg.drop_weight
            if pay is not None and pay.servo == inst:
                v.set_payload(pwm >= (pay.pwm + pay.off_pwm) / 2)
            if drop is not None and drop.servo == inst and pwm >= (drop.pwm + drop.off_pwm) / 2:
                v.drop_weight()
            return RESULT_ACCEPTED
        if c == CMD_DO_START_MAG_CAL:
            v.calibrate_compass()
            return RESULT_ACCEPTED
        if c == CMD_REQUEST_AUTOPILOT_CAPABILITIES or (c == CMD_REQUEST_MESSAGE and
                                                        int(m.param1) == self.d.MAVLINK_MSG_ID_AUTOPILOT_VERSION):
            caps = (self.d.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | self.d.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                    | self.d.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                    | self.d.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT)
            self.send(self.d.MAVLink_autopilot_version_message(caps, 0, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8,
                                                               0, 0, 0, [0] * 18))
            return RESULT_ACCEPTED
        if c == CMD_REQUEST_MESSAGE:
            names = {getattr(self.d, "MAVLINK_MSG_ID_" + n): n for n in STREAMS}
            name = names.get(int(m.param1))
            if name is None:
                return RESULT_UNSUPPORTED
            self.send_named(name)
            return RESULT_ACCEPTED
        if c == CMD_SET_MESSAGE_INTERVAL:
            names = {getattr(self.d, "MAVLINK_MSG_ID_" + n): n for n in STREAMS}
            name = names.get(int(m.param1))
            if name is None:
                return RESULT_UNSUPPORTED
            self.intervals[name] = m.param2 / 1e6 if m.param2 > 0 else (STREAMS[name] if m.param2 == 0 else 0)
            return RESULT_ACCEPTED
        return RESULT_UNSUPPORTED

    def set_mode(self, number: int) -> int:
        name = MODE_NAMES.get(number)
        if name is None or name in REFUSED_MODES:
            return RESULT_FAILED   # as ArduSub: "No such mode", "AUTO requires position"
        if name == "SURFTRAK" and self.sim.vehicle._altitude is None:
            return RESULT_FAILED   # needs a rangefinder reading, as ArduSub's does
        if number != self.mode:
            self.mode = number
            self.mode_since = self.sim.time
            self.althold_depth = self.sim.vehicle._depth
            self.log(f"{self.sim.time:9.1f}  [mode] {name}")
            self._apply_mode()
        return RESULT_ACCEPTED

    def guided(self, x: float, y: float, depth: float) -> None:
        if self.armed:
            self.sim.vehicle.go_to(x, y, depth=depth)

    def _apply_mode(self) -> None:
        v = self.sim.vehicle
        name = MODE_NAMES.get(self.mode, "MANUAL")
        if not self.armed or name in ("MANUAL", "STABILIZE", "ACRO"):
            v.stop()
        elif name == "ALT_HOLD":
            v.go_to_depth(self.althold_depth)
        elif name == "SURFACE":
            v.surface()
        elif name in ("POSHOLD", "GUIDED"):
            v.hold()
        elif name == "SURFTRAK":
            v.go_to_altitude(v._altitude if v._altitude is not None else 0.0)


def param_type(name: str) -> int:
    """The MAV_PARAM_TYPE ArduSub gives parameter `name` (as measured on SITL 4.7): INT8 (2) for
    enables and functions of relays, INT16 (4) for ids, pins and servo functions, REAL32 (9) else."""
    if name in ("FS_GCS_ENABLE", "FS_LEAK_ENABLE", "SYSID_THISMAV") or (name.startswith("RELAY")
                                                                         and name.endswith("_FUNCTION")):
        return 2
    if name == "SYSID_MYGCS" or name.endswith("_PIN") or (name.startswith("SERVO") and name.endswith("_FUNCTION")):
        return 4
    return 9


def _param_id(field) -> str:
    if isinstance(field, (bytes, bytearray)):
        field = bytes(field).decode("ascii", errors="replace")
    return str(field).split("\x00", 1)[0]


def serve_sim(scenario, connect: str, **kwargs: Any) -> None:
    """Run a `SimServer` until interrupted."""
    SimServer(scenario, connect, **kwargs).serve()


__all__ = ["SimServer", "serve_sim", "STREAMS", "FAILSAFE_WALL_FLOOR"]
