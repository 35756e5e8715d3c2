"""`Link`: one MAVLink 2 connection to one vehicle, kept by a background thread.

The link thread reads and decodes everything the vehicle sends, keeps the latest value of
each telemetry item with the vehicle time it was received at, resends commands that were
not acknowledged and notices when the vehicle goes quiet (link lost).  The GCS heartbeat
thread sends the HEARTBEAT every second of vehicle time, and at least every wall second,
so a vehicle simulated faster than real time still sees one a second.

Rules it keeps:

* Only messages from `target_system` count; messages from other systems, and bytes that do
  not decode (bad CRC, truncated frames), are counted and ignored.
* Vehicle time is the vehicle's ``time_boot_ms`` (ATTITUDE, GLOBAL_POSITION_INT,
  LOCAL_POSITION_NED, DISTANCE_SENSOR, SYSTEM_TIME), made monotonic across a reboot.  While
  the link is lost it is extrapolated at the last observed vehicle/wall rate, so timeouts in
  the tree keep running.
* A COMMAND_LONG is acknowledged by a COMMAND_ACK for its command id: ACCEPTED completes it,
  IN_PROGRESS extends its wait, anything else fails it with the result's name; with no ACK
  after `command_timeout` wall seconds it is resent (``confirmation`` counts up) up to
  `command_retries` times, then it fails as a timeout.  A command still IN_PROGRESS
  `command_budget` wall seconds after it was first sent has failed.
* Every field is checked: a non-finite or out-of-range value is a missing reading (None),
  never a number (VFR_HUD alt = NaN is no depth, not depth 0).
* Depth is the pressure sensor's (SCALED_PRESSURE2 by default, as ArduSub's own depth):
  (press_abs - ground pressure) / (rho g), the ground pressure and the specific gravity read
  from the vehicle's BARO<n>_GND_PRESS and BARO_SPEC_GRAV, never an altitude that depends on
  the home position; the median of the readings of the last `DEPTH_MEDIAN` vehicle seconds.
* The vehicle clock is checked for jumps: a time stamp far ahead of what the wall clock
  allows is a jump, absorbed (an event says so), not elapsed time.
* STATUSTEXTs become events at a bounded rate: a repeated text at most once per
  `STATUSTEXT_REPEAT` vehicle seconds, at most `STATUSTEXT_BURST` texts per
  `STATUSTEXT_WINDOW`; the others are counted and said in the next one.
"""

from __future__ import annotations

import collections
import math
import statistics
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable

from .config import DEPTH_SOURCES, VehicleConfig
from .protocol import (CMD_DO_SET_MODE, EARTH_RADIUS, LEAK_TEXT, MAG_CAL_SUCCESS, MAV_AUTOPILOT_INVALID,
                       MAV_MODE_FLAG_SAFETY_ARMED, MAX_OPERATOR_MESSAGES, MAV_SENSOR_ROTATION_PITCH_270,
                       MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS, MAV_SYS_STATUS_SENSOR_WATER, MAV_STATE_ACTIVE,
                       MAV_TYPE_GCS, MODE_NAMES, RESULT_ACCEPTED, RESULT_IN_PROGRESS, RESULT_NAMES,
                       MAV_STATE_CRITICAL, StatustextAssembler, decode_operator, dialect, finite, text_of)
from .transport import open_transport, wait_readable

STAMP_GRACE = 1.0   # wall s without a time stamp (link up) before vehicle time is extrapolated
CLOCK_JUMP = 600.0  # vehicle s a stamp may run ahead of what the wall clock allows before it is a jump
STATUSTEXT_REPEAT = 30.0   # vehicle s: the same text is shown at most once in this long
STATUSTEXT_WINDOW = 10.0   # vehicle s
STATUSTEXT_BURST = 8       # texts shown per window at most
GRAVITY = 9.80665
MAX_DEPTH_READING = 11000.0   # m: deeper than the deepest ocean is no reading
DEPTH_MEDIAN = 0.6   # vehicle s of pressure readings the depth is the median of
TIMED = ("ATTITUDE", "GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "DISTANCE_SENSOR", "SYSTEM_TIME",
         "SCALED_PRESSURE", "SCALED_PRESSURE2")


@dataclass
class Command:
    """One COMMAND_LONG and what became of it."""

    name: str                 # the Vehicle method (or "arm", "set_mode", ...) it serves
    command: int
    params: tuple
    state: str = "pending"    # pending | accepted | failed | superseded
    reason: str | None = None
    attempts: int = 0
    sent_wall: float = 0.0
    on_accept: Callable[[], None] | None = None
    label: str = ""
    first_wall: float | None = None   # when it was first sent (the IN_PROGRESS budget runs from here)


@dataclass
class Reading:
    value: Any
    vtime: float              # vehicle time it was received at


@dataclass
class Stats:
    received: int = 0
    bad: int = 0
    foreign: int = 0
    sent: int = 0
    link_losses: int = 0
    retries: int = 0
    failed_commands: list = field(default_factory=list)


class Link:
    """The connection, its thread and what it knows.  `wall` is the wall clock (injectable)."""

    def __init__(self, connect: str, config: VehicleConfig, *, wall: Callable[[], float] = time.monotonic,
                 transport=None):
        self.cfg = config
        self.wall = wall
        self.spec = connect
        self.transport = transport or open_transport(connect, source_system=config.system_id,
                                                     source_component=config.component_id)
        d = dialect()
        self.d = d
        self.mav = d.MAVLink(self.transport, srcSystem=config.system_id, srcComponent=config.component_id)
        self.mav.robust_parsing = True
        self.lock = threading.RLock()
        self.cond = threading.Condition(self.lock)
        self.stats = Stats()
        self.readings: dict[str, Reading] = {}
        self.commands: dict[str, Command] = {}
        self.events: list[tuple[float, str, str, dict]] = []   # handed to the backend's listeners
        self.messages: list[dict] = []                          # operator messages, decoded
        self.statustext = StatustextAssembler()
        self.leak = False
        self.distance = 0.0     # m travelled, from successive fresh positions
        self.mode: int | None = None
        self.armed: bool | None = None
        self.heartbeat_seen = False
        self.mag_cal_done = False
        self.link_ok = False
        self.system_status: int | None = None   # HEARTBEAT system_status (MAV_STATE_CRITICAL: a failsafe)
        self.params: dict[str, float] = {}      # PARAM_VALUEs heard
        self.ground_pressure: float | None = config.ground_pressure   # hPa
        self.specific_gravity = 1.0
        self._depths: collections.deque[tuple[float, float]] = collections.deque()
        self._st_last: dict[str, float] = {}
        self._st_window = -math.inf
        self._st_count = 0
        self.statustext_suppressed = 0
        self.last_rx_wall: float | None = None
        # vehicle clock
        self._boot0: float | None = None
        self._offset = 0.0
        self._vt = 0.0          # latest vehicle time observed (monotonic)
        self._floor = 0.0       # latest time handed out by now() (monotonic)
        self._rate = 1.0        # vehicle seconds per wall second
        self._rate_known = False
        self._last_stamp_wall: float | None = None
        self._anchor: tuple[float, float] | None = None
        self._last_hb_vt = -math.inf
        self._last_hb_wall = -math.inf
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._hb_thread: threading.Thread | None = None
        self.on_housekeeping: Callable[[], None] | None = None  # the vehicle's set-point refresh

    # ---- lifecycle -----------------------------------------------------------------------
    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="mavlink-link", daemon=True)
        self._thread.start()
        self._hb_thread = threading.Thread(target=self._beat, name="mavlink-gcs-heartbeat", daemon=True)
        self._hb_thread.start()

    def wait_heartbeat(self, timeout: float) -> bool:
        end = self.wall() + timeout
        with self.cond:
            while not self.heartbeat_seen:
                left = end - self.wall()
                if left <= 0 or self._stop.is_set():
                    return False
                self.cond.wait(min(left, 0.1))
        return True

    def wait_reading(self, key: str, timeout: float) -> bool:
        """Wait (at most `timeout` wall s) until `key` has a reading."""
        end = self.wall() + timeout
        with self.cond:
            while key not in self.readings:
                left = end - self.wall()
                if left <= 0 or self._stop.is_set():
                    return False
                self.cond.wait(min(left, 0.05))
        return True

    def ready_missing(self) -> list[str]:
        """What the vehicle has not yet sent that a first tick needs (empty: ready)."""
        with self.lock:
            need = {"HEARTBEAT": "heartbeat", "SYS_STATUS": "sys_status",
                    f"depth ({self.cfg.depth.upper()})": "depth",
                    "position estimate (" + ("GLOBAL_POSITION_INT" if self.cfg.origin else "LOCAL_POSITION_NED")
                    + ")": "x"}
            return [name for name, key in need.items() if self.fresh(key) is None]

    def wait_ready(self, timeout: float) -> list[str]:
        """Wait (at most `timeout` wall s) until `ready_missing` is empty; what is still missing."""
        end = self.wall() + timeout
        with self.cond:
            while True:
                missing = self.ready_missing()
                if not missing or self.wall() >= end or self._stop.is_set():
                    return missing
                self.cond.wait(0.05)

    def param(self, name: str, timeout: float, value: float | None = None) -> float | None:
        """Read parameter `name` (PARAM_REQUEST_READ), or set it first (PARAM_SET) when `value`
        is given; the value the vehicle reports, None when it does not answer in `timeout` wall s
        (each request is resent every second)."""
        d, c = self.d, self.cfg
        pid = name.encode("ascii")
        end = self.wall() + timeout
        with self.cond:
            self.params.pop(name, None)
            while True:
                if value is not None:
                    self.send(d.MAVLink_param_set_message(c.target_system, c.target_component, pid, float(value),
                                                          9))   # MAV_PARAM_TYPE_REAL32: ArduPilot converts
                else:
                    self.send(d.MAVLink_param_request_read_message(c.target_system, c.target_component, pid, -1))
                again = min(end, self.wall() + 1.0)
                while name not in self.params and self.wall() < again and not self._stop.is_set():
                    self.cond.wait(0.05)
                if name in self.params:
                    return self.params[name]
                if self.wall() >= end or self._stop.is_set():
                    return None

    def close(self) -> None:
        self._stop.set()
        for thread in (self._thread, self._hb_thread):
            if thread is not None and thread is not threading.current_thread():
                thread.join(timeout=2.0)
        self.transport.close()

    # ---- clock ---------------------------------------------------------------------------
    def now(self) -> float:
        """Vehicle seconds since the first time stamp seen; extrapolated at the last observed rate
        while the link is lost or no time stamp came for `STAMP_GRACE` wall seconds."""
        with self.lock:
            t = self._vt
            if self.heartbeat_seen and self._last_stamp_wall is not None:
                quiet = self.wall() - self._last_stamp_wall
                if not self.link_ok or quiet > STAMP_GRACE:
                    t = self._vt + quiet * self._rate
            if t > self._floor:
                self._floor = t
            return self._floor

    def wait_until(self, target: float) -> None:
        """Block until vehicle time reaches `target` (or the link is closed)."""
        with self.cond:
            while not self._stop.is_set():
                now = self.now()
                if now >= target - 1e-9:
                    return
                if self.link_ok or not self.heartbeat_seen:
                    self.cond.wait(0.05)
                else:
                    self.cond.wait(min(0.05, max(0.0005, (target - now) / max(self._rate, 1e-3))))

    @property
    def rate(self) -> float:
        return self._rate

    def _stamp(self, ms: int) -> None:
        t = ms / 1000.0
        if self._boot0 is None:
            self._boot0 = t
        v = t - self._boot0 + self._offset
        w = self.wall()
        if v < self._vt - 1.0:   # time went back: the vehicle rebooted
            self._offset += self._vt - v
            v = self._vt
            self._event("vehicle_rebooted", "the vehicle's boot time went back: it rebooted")
        elif self._last_stamp_wall is not None:
            allowed = (w - self._last_stamp_wall) * max(self._rate, 1.0)
            if v - self._vt > CLOCK_JUMP + 10.0 * allowed:   # far more than the wall clock allows
                jump = v - self._vt - allowed
                self._offset -= jump
                v = self._vt + allowed
                self._event("clock_jump", f"the vehicle's clock jumped {jump:.3g} s ahead: taken as a jump, "
                            "not as elapsed time")
        if v > self._vt:
            self._vt = v
        self._last_stamp_wall = w
        if self._anchor is None:
            self._anchor = (self._vt, w)
        elif w - self._anchor[1] >= 0.25:
            r = (self._vt - self._anchor[0]) / (w - self._anchor[1])
            if r > 0:
                self._rate = 0.5 * self._rate + 0.5 * r if self._rate_known else r
                self._rate_known = True
            self._anchor = (self._vt, w)

    # ---- readings ------------------------------------------------------------------------
    def fresh(self, key: str) -> Any:
        """The value of `key` when it is fresh (received within `stale_after` vehicle seconds and
        the link is up), else None: a stale value is missing, never silently old."""
        with self.lock:
            if not self.link_ok:
                return None
            r = self.readings.get(key)
            if r is None or self.now() - r.vtime > self.cfg.stale_after:
                return None
            return r.value

    def _put(self, key: str, value: Any) -> None:
        self.readings[key] = Reading(value, self.now())

    # ---- sending ---------------------------------------------------------------------------
    def send(self, msg) -> None:
        with self.lock:
            try:
                self.mav.send(msg)
            except OSError:
                return
            self.stats.sent += 1

    def command(self, name: str, command: int, params: tuple, *, on_accept=None, label: str = "",
                quiet: bool = False) -> Command:
        """Send COMMAND_LONG `command` for `name`, unless the same command with the same params
        is pending or was accepted (a repeated call is cheap).  A failed one is sent anew."""
        params = tuple(float(p) for p in params) + (0.0,) * (7 - len(params))
        with self.lock:
            old = self.commands.get(name)
            if old is not None and old.command == command and old.params == params and \
                    (old.state in ("pending", "accepted")
                     or (old.state == "failed" and self.wall() - old.sent_wall < self.cfg.command_timeout)):
                return old   # a failure stands for a command_timeout before the same command is tried again
            for other in self.commands.values():   # an ACK names only the command id
                if other.command == command and other.state == "pending" and other is not old:
                    other.state = "superseded"
            cmd = Command(name, command, params, on_accept=on_accept, label=label or name)
            self.commands[name] = cmd
            self._send_command(cmd)
            if not quiet:
                self._event("command", label or name, command=command, params=list(params))
            return cmd

    def forget(self, name: str) -> None:
        with self.lock:
            cmd = self.commands.pop(name, None)
            if cmd is not None and cmd.state == "pending":
                cmd.state = "superseded"

    def failure(self, name: str) -> str | None:
        with self.lock:
            cmd = self.commands.get(name)
            return cmd.reason if cmd is not None and cmd.state == "failed" else None

    def _send_command(self, cmd: Command) -> None:
        cmd.attempts += 1
        cmd.sent_wall = self.wall()
        if cmd.first_wall is None:
            cmd.first_wall = cmd.sent_wall
        self.send(self.d.MAVLink_command_long_message(
            self.cfg.target_system, self.cfg.target_component, cmd.command, min(cmd.attempts - 1, 255),
            *cmd.params))

    def _heartbeat(self) -> None:
        self.send(self.d.MAVLink_heartbeat_message(MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, 0, 0, MAV_STATE_ACTIVE, 3))
        self._last_hb_vt, self._last_hb_wall = self._vt, self.wall()

    # ---- the thread ------------------------------------------------------------------------
    def _run(self) -> None:
        while not self._stop.is_set():
            wait_readable(self.transport, 0.02)
            try:
                data = self.transport.recv()
            except OSError:
                data = b""
            self.feed(data)

    def feed(self, data: bytes) -> None:
        """Decode and take `data` (bytes from the vehicle), then do the housekeeping."""
        with self.cond:
            if data:
                try:
                    msgs = self.mav.parse_buffer(data) or []
                except Exception:   # noqa: BLE001 - pymavlink raises on garbage it cannot resync on
                    msgs = []
                    self.stats.bad += 1
                for m in msgs:
                    self.handle(m)
            self.housekeeping()
            self.cond.notify_all()

    def _beat(self) -> None:
        """The GCS heartbeat thread: one HEARTBEAT a vehicle second, and at least one a wall second."""
        while not self._stop.is_set():
            with self.lock:
                self.heartbeat_due()
                wait = min(1.0, 1.0 / max(self._rate, 1.0)) if self.link_ok else 1.0
            self._stop.wait(max(0.001, wait / 2))

    def heartbeat_due(self) -> None:
        """Send the GCS HEARTBEAT when a vehicle second or a wall second has passed since the last."""
        if self._vt - self._last_hb_vt >= 1.0 or self.wall() - self._last_hb_wall >= 1.0:
            self._heartbeat()

    def housekeeping(self) -> None:
        """Command retries, link timeout (and the heartbeat, when due): after each read."""
        w = self.wall()
        self.heartbeat_due()
        if self.link_ok and self.last_rx_wall is not None and w - self.last_rx_wall > self.cfg.link_timeout:
            self.link_ok = False
            self.stats.link_losses += 1
            self._event("link_lost", f"link to the vehicle lost: nothing heard for {self.cfg.link_timeout:g} s "
                        "(its state is unknown until it is heard again)")
        for cmd in list(self.commands.values()):
            if cmd.state == "pending" and cmd.first_wall is not None and w - cmd.first_wall > self.cfg.command_budget:
                self._fail(cmd, f"not completed in {self.cfg.command_budget:g} s (command_budget)")
                continue
            if cmd.state != "pending" or w - cmd.sent_wall < self.cfg.command_timeout:
                continue
            if cmd.attempts <= self.cfg.command_retries:
                self.stats.retries += 1
                self._send_command(cmd)
            else:
                self._fail(cmd, f"no COMMAND_ACK after {cmd.attempts} attempt(s) "
                                f"({self.cfg.command_timeout:g} s each)")
        if self.on_housekeeping is not None:
            self.on_housekeeping()

    def _fail(self, cmd: Command, reason: str) -> None:
        cmd.state, cmd.reason = "failed", reason
        self.stats.failed_commands.append(cmd.label)
        self._event("command_failed", f"{cmd.label}: {reason}", command=cmd.command)

    def _event(self, kind: str, detail: str, **data: Any) -> None:
        self.events.append((self.now(), kind, detail, data))

    # ---- decoding ----------------------------------------------------------------------------
    def handle(self, m) -> None:
        """Take one decoded message (the thread calls this with the lock held)."""
        t = m.get_type()
        if t == "BAD_DATA" or t.startswith("UNKNOWN"):
            self.stats.bad += 1
            return
        if m.get_srcSystem() != self.cfg.target_system:
            self.stats.foreign += 1
            if t == "STATUSTEXT":   # an operator message from a ground station, routed by the vehicle
                try:
                    self._on_statustext(m, vehicle=False)
                except (TypeError, ValueError, AttributeError):
                    self.stats.bad += 1
            return
        self.stats.received += 1
        self.last_rx_wall = self.wall()
        if not self.link_ok and self.heartbeat_seen:
            self.link_ok = True
            self._event("link_restored", "link to the vehicle restored")
            for cmd in self.commands.values():   # what was sent into the silence: again, now
                if cmd.state == "pending":
                    self.stats.retries += 1
                    cmd.attempts = min(cmd.attempts, self.cfg.command_retries)
                    self._send_command(cmd)
        if t in TIMED:
            ms = getattr(m, "time_boot_ms", None)
            if isinstance(ms, int):
                self._stamp(ms)
        handler = getattr(self, "_on_" + t.lower(), None)
        if handler is not None:
            try:
                handler(m)
            except (TypeError, ValueError, AttributeError):
                self.stats.bad += 1   # a field pymavlink decoded but that makes no sense

    def _on_heartbeat(self, m) -> None:
        if m.get_srcComponent() != self.cfg.target_component or m.type == MAV_TYPE_GCS:
            return
        armed = bool(m.base_mode & MAV_MODE_FLAG_SAFETY_ARMED)
        mode = int(m.custom_mode)
        status = int(m.system_status)
        if status != self.system_status:
            if status == MAV_STATE_CRITICAL:
                self._event("failsafe", "the vehicle reports a failsafe (HEARTBEAT system_status CRITICAL)")
            elif self.system_status == MAV_STATE_CRITICAL:
                self._event("failsafe_cleared", "the vehicle's failsafe cleared")
            self.system_status = status
        if not self.heartbeat_seen:
            self.heartbeat_seen = True
            self.link_ok = True
            self._event("connected", f"vehicle {self.cfg.target_system} heard on {self.spec} "
                        f"(mode {MODE_NAMES.get(mode, mode)}, {'armed' if armed else 'disarmed'})")
        elif armed != self.armed:
            self._event("armed" if armed else "disarmed", "vehicle " + ("armed" if armed else "disarmed"))
        if mode != self.mode and self.mode is not None:
            self._event("mode", f"mode {MODE_NAMES.get(mode, mode)}", mode=mode)
        self.armed, self.mode = armed, mode
        self._put("heartbeat", (mode, armed))

    def _on_command_ack(self, m) -> None:
        if m.target_system not in (0, self.cfg.system_id):
            return
        cmds = [c for c in self.commands.values() if c.command == m.command and c.state == "pending"]
        if not cmds:
            return
        cmd = cmds[-1]
        if m.result == RESULT_ACCEPTED:
            cmd.state = "accepted"
            if cmd.command == CMD_DO_SET_MODE:
                self.mode = int(cmd.params[1])
            if cmd.on_accept is not None:
                cmd.on_accept()
        elif m.result == RESULT_IN_PROGRESS:
            if cmd.first_wall is not None and self.wall() - cmd.first_wall > self.cfg.command_budget:
                self._fail(cmd, f"still IN_PROGRESS after {self.cfg.command_budget:g} s (command_budget)")
            else:
                cmd.sent_wall = self.wall()
        else:
            self._fail(cmd, f"refused by the vehicle ({RESULT_NAMES.get(m.result, m.result)})")

    def _on_attitude(self, m) -> None:
        yaw = finite(m.yaw, -10.0, 10.0)
        self._put("heading", None if yaw is None else (yaw + math.pi) % (2 * math.pi) - math.pi)

    def _on_global_position_int(self, m) -> None:
        if self.cfg.origin is not None:
            lat0, lon0 = self.cfg.origin
            lat, lon = finite(m.lat / 1e7, -90.0, 90.0), finite(m.lon / 1e7, -180.0, 180.0)
            if lat is None or lon is None or (m.lat == 0 and m.lon == 0):   # 0, 0: no position yet
                self._put("x", None)
                self._put("y", None)
                return
            self._position(math.radians(lat - lat0) * EARTH_RADIUS,
                           math.radians(lon - lon0) * EARTH_RADIUS * math.cos(math.radians(lat0)))

    def _on_local_position_ned(self, m) -> None:
        if self.cfg.origin is None:
            x, y = finite(m.x, -1e7, 1e7), finite(m.y, -1e7, 1e7)
            if x is None or y is None:
                self._put("x", None)
                self._put("y", None)
                return
            self._position(x, y)

    def _position(self, x: float, y: float) -> None:
        last = self.readings.get("x"), self.readings.get("y")
        if last[0] is not None and last[1] is not None and last[0].value is not None and last[1].value is not None \
                and self.now() - last[0].vtime <= self.cfg.stale_after:
            self.distance += math.hypot(x - last[0].value, y - last[1].value)
        self._put("x", x)
        self._put("y", y)

    def _on_vfr_hud(self, m) -> None:
        speed = finite(m.groundspeed, 0.0, 100.0)
        self._put("speed", speed)

    def _pressure(self, m, instance: int) -> None:
        if DEPTH_SOURCES[self.cfg.depth] != instance:
            return
        p, p0 = finite(m.press_abs, 1.0, 1e6), self.ground_pressure
        depth = None if p is None or p0 is None else (p - p0) * 100.0 / (1000.0 * self.specific_gravity * GRAVITY)
        if depth is None or depth > MAX_DEPTH_READING:
            self._depths.clear()   # a missing reading is missing: no median over it
            self._put("depth", None)
            return
        # the median of the last DEPTH_MEDIAN vehicle s: a sensor's noise (SITL's is +-0.15 m) does not
        # take a floating vehicle in and out of `at_surface`
        now = self.now()
        self._depths.append((now, max(0.0, depth)))
        while len(self._depths) > 64 or self._depths[0][0] < now - DEPTH_MEDIAN:
            self._depths.popleft()
        self._put("depth", statistics.median(d for _, d in self._depths))

    def _on_scaled_pressure(self, m) -> None:
        self._pressure(m, 1)

    def _on_scaled_pressure2(self, m) -> None:
        self._pressure(m, 2)

    def _on_scaled_pressure3(self, m) -> None:
        self._pressure(m, 3)

    def _on_distance_sensor(self, m) -> None:
        if m.orientation != MAV_SENSOR_ROTATION_PITCH_270 or self.cfg.altitude == "rangefinder":
            return
        in_range = 0 <= m.min_distance <= m.current_distance < m.max_distance
        self._put("altitude", m.current_distance / 100.0 if in_range else None)

    def _on_rangefinder(self, m) -> None:
        if self.cfg.altitude != "distance_sensor":
            d = finite(m.distance, 0.0, 1e4)
            self._put("altitude", d if d is not None and d > 0 else None)

    def _battery(self, remaining: int, source: str) -> None:
        if self.cfg.battery in (source, "any"):
            self._put("battery", remaining / 100.0 if 0 <= remaining <= 100 else None)

    def _on_sys_status(self, m) -> None:
        self._battery(m.battery_remaining, "sys_status")
        bad = m.onboard_control_sensors_enabled & ~m.onboard_control_sensors_health
        self._put("motors_ok", not (bad & MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS))
        self._put("sys_status", True)
        if self.cfg.leak in ("sys_status", "any") and bad & MAV_SYS_STATUS_SENSOR_WATER:
            self._latch_leak("SYS_STATUS water sensor unhealthy")

    def _on_battery_status(self, m) -> None:
        if m.id == 0:
            self._battery(m.battery_remaining, "battery_status")

    def _on_gps_raw_int(self, m) -> None:
        self._put("gps_fix", m.fix_type >= 3)

    def _on_param_value(self, m) -> None:
        name = text_of(m.param_id)
        value = finite(m.param_value)
        if value is None:
            return
        if len(self.params) < 4096 or name in self.params:
            self.params[name] = value

    def _on_mag_cal_report(self, m) -> None:
        if m.cal_status == MAG_CAL_SUCCESS:
            if not self.mag_cal_done:
                self._event("compass_calibrated", "compass calibrated (MAG_CAL_REPORT success)")
            self.mag_cal_done = True
            cmd = self.commands.get("calibrate_compass")
            if cmd is not None and cmd.state == "accepted":
                cmd.state = "done"
        else:
            cmd = self.commands.get("calibrate_compass")
            if cmd is not None and cmd.state in ("pending", "accepted"):
                self._fail(cmd, f"calibration failed (MAG_CAL_REPORT status {m.cal_status})")

    def _on_statustext(self, m, vehicle: bool = True) -> None:
        text = self.statustext.add((m.get_srcSystem(), m.get_srcComponent()), text_of(m.text),
                                   int(getattr(m, "id", 0) or 0), int(getattr(m, "chunk_seq", 0) or 0))
        if text is None:
            return
        op = decode_operator(text)
        if op is not None:
            if len(self.messages) < MAX_OPERATOR_MESSAGES:   # a flood of operator messages is bounded
                op["time_received"] = self._vt
                op["sender"] = m.get_srcSystem()
                self.messages.append(op)
                self._event("operator", f"operator message '{op['kind']}' from system {m.get_srcSystem()}")
            return
        if not vehicle:
            return   # only the vehicle's own texts are its reports (a ground station cannot fake a leak)
        if LEAK_TEXT in text and self.cfg.leak in ("statustext", "any"):
            self._latch_leak(f"STATUSTEXT '{text}'")
            return
        self._statustext_event(text, int(m.severity))

    def _statustext_event(self, text: str, severity: int) -> None:
        """A vehicle STATUSTEXT as an event, at a bounded rate (see the module docstring)."""
        vt = self._vt
        last = self._st_last.get(text)
        if last is not None and vt - last < STATUSTEXT_REPEAT:
            self.statustext_suppressed += 1
            return
        if vt - self._st_window >= STATUSTEXT_WINDOW:
            self._st_window, self._st_count = vt, 0
        if self._st_count >= STATUSTEXT_BURST:
            self.statustext_suppressed += 1
            return
        self._st_count += 1
        if len(self._st_last) >= 256:
            self._st_last.pop(next(iter(self._st_last)))
        self._st_last[text] = vt
        if self.statustext_suppressed:
            text += f" ({self.statustext_suppressed} more STATUSTEXT(s) not shown)"
            self.statustext_suppressed = 0
        self._event("statustext", text, severity=severity)

    def _latch_leak(self, why: str) -> None:
        if not self.leak:
            self.leak = True
            self._event("leak", f"leak reported by the vehicle ({why}); latched")


__all__ = ["Link", "Command", "Stats"]
