"""The MAVLink backend's protocol, checked with pymavlink's own message definitions.

A `Link` is driven without its thread: the test plays the vehicle, packing messages with
pymavlink (system 1) and feeding the bytes to `Link.feed`, the path the link thread takes
for every read; what the backend sends is captured by an in-memory transport and decoded
with a fresh pymavlink parser that refuses bad CRCs.  The wall clock is a manual one, so
retries and timeouts are exact.
"""

from __future__ import annotations

import math

import pytest

pytest.importorskip("pymavlink")

from bt_interp import Registry, Status  # noqa: E402
from bt_interp.api import loads  # noqa: E402
from bt_interp.backends.mavlink import Link, MavlinkVehicle, from_dict  # noqa: E402
from bt_interp.backends.mavlink.protocol import (MODES, chunks, decode_operator, dialect,  # noqa: E402
                                                 encode_operator)
from bt_interp.backends.base import Message  # noqa: E402
from bt_interp.engine.clock import ManualClock  # noqa: E402
from bt_interp.core.errors import LoadError  # noqa: E402

D = dialect()
GROUND = 1013.25                   # hPa: the fake vehicle's ground pressure
HPA_PER_M = 1000.0 * 9.80665 / 100.0


class Capture:
    """An in-memory transport: what the backend writes, decoded strictly by pymavlink."""

    def __init__(self):
        self.buf = bytearray()
        self.parser = D.MAVLink(None)
        self.parser.robust_parsing = False

    def write(self, data: bytes) -> None:
        assert data[0] == 0xFD, "every frame we send is MAVLink 2"
        self.buf += data

    def recv(self) -> bytes:
        return b""

    def fileno(self):
        return None

    def close(self) -> None:
        pass

    def take(self) -> list:
        msgs = self.parser.parse_buffer(bytes(self.buf)) or []
        self.buf.clear()
        return msgs


class Wall:
    def __init__(self):
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


class FakeVehicle:
    """Packs messages as ArduSub (system 1, component 1) would."""

    def __init__(self, system: int = 1):
        self.mav = D.MAVLink(None, srcSystem=system, srcComponent=1)
        self.ms = 0

    def pack(self, msg) -> bytes:
        return msg.pack(self.mav)

    def heartbeat(self, mode: str = "MANUAL", armed: bool = False) -> bytes:
        return self.pack(D.MAVLink_heartbeat_message(12, 3, 1 | (128 if armed else 0), MODES[mode], 4, 3))

    def telemetry(self, ms: int, *, depth: float = 5.0, x: float = 10.0, y: float = -3.0, yaw: float = 0.5,
                  battery: int = 80, altitude_cm: int = 1200) -> bytes:
        self.ms = ms
        return b"".join([
            self.pack(D.MAVLink_attitude_message(ms, 0, 0, yaw, 0, 0, 0)),
            self.pack(D.MAVLink_global_position_int_message(ms, 470000000, 80000000, int(-depth * 1000),
                                                            int(-depth * 1000), 0, 0, 0, 0)),
            self.pack(D.MAVLink_local_position_ned_message(ms, x, y, depth, 1.0, 0, 0)),
            self.pack(D.MAVLink_vfr_hud_message(1.2, 1.2, 28, 0, -depth, 0)),
            self.pack(D.MAVLink_scaled_pressure2_message(ms, GROUND + depth * HPA_PER_M, 0.0, 1500)),
            self.pack(D.MAVLink_distance_sensor_message(ms, 20, 5000, altitude_cm, 1, 0, 25, 255)),
            self.pack(D.MAVLink_sys_status_message(0x20008000, 0x20008000, 0x20008000, 0, 16000, -1, battery,
                                                   0, 0, 0, 0, 0, 0, 0, 0, 0)),
        ])

    def ack(self, command: int, result: int = 0) -> bytes:
        return self.pack(D.MAVLink_command_ack_message(command, result, 0, 0, 255, 190))

    def text(self, text: str, severity: int = 6, id_: int = 0, seq: int = 0) -> bytes:
        return self.pack(D.MAVLink_statustext_message(severity, text.encode(), id_, seq))


def make(config: dict | None = None, mission: dict | None = None):
    wall = Wall()
    cap = Capture()
    link = Link("tcp:127.0.0.1:1", from_dict({"ground_pressure": GROUND, **(config or {})}), wall=wall, transport=cap)
    vehicle = MavlinkVehicle(link, mission)
    fake = FakeVehicle()
    link.feed(fake.heartbeat())
    link.feed(fake.telemetry(1000))
    cap.take()
    return link, vehicle, fake, cap, wall


def commands(msgs, command=None):
    return [m for m in msgs if m.get_type() == "COMMAND_LONG" and (command is None or m.command == command)]


# ---- what we send -----------------------------------------------------------------------------
def test_every_message_we_send_decodes_with_pymavlink_and_says_what_ardusub_expects():
    link, v, fake, cap, wall = make({"drop_weight": {"servo": 9, "pwm": 1900}, "payload": {"relay": 0}})
    v.go_to(50.0, -20.0, depth=8.0)                 # arms, GUIDED, then the target once GUIDED
    msgs = cap.take()
    arm, mode = commands(msgs, 400), commands(msgs, 176)
    assert arm[0].param1 == 1 and (arm[0].target_system, arm[0].target_component) == (1, 1)
    assert (mode[0].param1, mode[0].param2) == (1, MODES["GUIDED"])
    assert not [m for m in msgs if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED"]  # not in GUIDED yet
    link.feed(fake.ack(176))
    (target,) = [m for m in cap.take() if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED"]
    assert (target.x, target.y, target.z, target.coordinate_frame) == (50.0, -20.0, 8.0, 1)
    assert target.type_mask & 7 == 0 and target.type_mask & (8 | 16 | 32 | 64 | 128 | 256) == 504

    v.surface()
    assert commands(cap.take(), 176)[0].param2 == MODES["SURFACE"]
    link.feed(fake.ack(176))
    v.go_to_depth(12.0)                              # no track: ALT_HOLD and a z-only target
    assert commands(cap.take(), 176)[0].param2 == MODES["ALT_HOLD"]
    link.feed(fake.ack(176))
    (z,) = [m for m in cap.take() if m.get_type() == "SET_POSITION_TARGET_GLOBAL_INT"]
    assert z.alt == -12.0 and z.type_mask & 7 == 3 and z.coordinate_frame == 6
    for call, mode_name in ((v.hold, "POSHOLD"), (v.stop, "MANUAL")):
        call()
        assert commands(cap.take(), 176)[0].param2 == MODES[mode_name]
        link.feed(fake.ack(176))
    v.drop_weight()
    (servo,) = commands(cap.take(), 183)
    assert (servo.param1, servo.param2) == (9, 1900)
    v.set_payload(True)
    (relay,) = commands(cap.take(), 181)
    assert (relay.param1, relay.param2) == (0, 1)
    v.calibrate_compass()
    (cal,) = commands(cap.take(), 42424)
    assert cal.param3 == 1                            # autosave
    wall.t += 1.0
    link.feed(b"")
    beats = [m for m in cap.take() if m.get_type() == "HEARTBEAT"]
    assert beats and beats[0].type == 6 and beats[0].get_srcSystem() == 255 and beats[0].get_srcComponent() == 190


def test_a_repeated_command_is_not_resent_while_pending_or_accepted():
    link, v, fake, cap, wall = make()
    for _ in range(5):
        v.drop_weight()
    assert len(commands(cap.take(), 181)) == 1
    link.feed(fake.ack(181))
    assert v.weight_dropped
    v.drop_weight()
    assert commands(cap.take()) == []


# ---- acknowledgements, retries, timeouts ---------------------------------------------------------
def test_accepted_command_completes_and_denied_one_fails_with_the_result_name():
    link, v, fake, cap, wall = make()
    v.set_payload(True)
    assert not v.payload_on and v.command_failure("set_payload") is None   # pending
    link.feed(fake.ack(181, 0))
    assert v.payload_on and v.command_failure("set_payload") is None
    v.drop_weight()
    link.feed(fake.ack(181, 2))
    assert not v.weight_dropped
    assert v.command_failure("drop_weight") == "refused by the vehicle (DENIED)"


def test_unacknowledged_command_is_retried_then_fails_as_a_timeout():
    link, v, fake, cap, wall = make({"command_timeout": 1.0, "command_retries": 2})
    v.drop_weight()
    sent = commands(cap.take(), 181)
    for _ in range(2):
        wall.t += 0.5
        link.feed(b"")
        assert commands(cap.take(), 181) == []          # not yet
        wall.t += 0.6
        link.feed(fake.heartbeat())                      # the vehicle is there, the ACK is not
        sent += commands(cap.take(), 181)
    assert [m.confirmation for m in sent] == [0, 1, 2]
    assert v.command_failure("drop_weight") is None
    wall.t += 1.1
    link.feed(fake.heartbeat())
    assert v.command_failure("drop_weight") == "no COMMAND_ACK after 3 attempt(s) (1 s each)"
    assert link.stats.retries == 2 and link.stats.failed_commands == ["drop_weight: relay 1 on"]
    v.drop_weight()                                      # a new attempt after a failure
    assert len(commands(cap.take(), 181)) == 1 and v.command_failure("drop_weight") is None


def test_a_timed_out_command_makes_its_action_return_failure():
    link, v, fake, cap, wall = make({"command_timeout": 1.0, "command_retries": 0})
    reg = Registry()
    reg.load_plugin("plugins/auv.py")
    tree = loads('<root BTCPP_format="4"><BehaviorTree ID="T"><DropWeight/></BehaviorTree></root>',
                 registry=reg, backend=v, clock=ManualClock())
    assert tree.tick() is Status.RUNNING
    wall.t += 1.5
    link.feed(fake.heartbeat())
    assert tree.tick() is Status.FAILURE
    assert not v.weight_dropped


# ---- telemetry: ages, staleness, link loss ----------------------------------------------------------
def test_telemetry_maps_to_the_vehicle_frame():
    link, v, fake, cap, wall = make()
    assert (v.x, v.y, v.depth, v.altitude, v.battery) == pytest.approx((10.0, -3.0, 5.0, 12.0, 0.8), abs=1e-4)
    assert v.heading == pytest.approx(0.5) and v.speed == pytest.approx(1.2)
    assert v.mode == "MANUAL" and v.armed is False and v.link_ok
    assert v.distance_to(13.0, 1.0) == pytest.approx(5.0)


def test_origin_in_the_config_takes_position_from_global_position_int():
    link, v, fake, cap, wall = make({"origin": {"lat": 46.9999, "lon": 8.0}})
    assert v.x == pytest.approx(math.radians(0.0001) * 6378137.0)
    assert v.y == pytest.approx(0.0, abs=1e-6)


def test_stale_value_is_missing_not_silently_old():
    link, v, fake, cap, wall = make({"stale_after": 2.0})
    wall.t += 0.1
    link.feed(fake.pack(D.MAVLink_attitude_message(2500, 0, 0, 0.1, 0, 0, 0)))   # 1.5 s later: fresh
    assert v.depth == pytest.approx(5.0, abs=1e-4)
    link.feed(fake.pack(D.MAVLink_attitude_message(3100, 0, 0, 0.1, 0, 0, 0)))   # 2.1 s: depth is stale
    assert v.depth is None and v.x is None and v.battery is None and v.altitude is None
    assert not v.at_surface and v.distance_to(0.0, 0.0) == math.inf
    assert v.heading == pytest.approx(0.1)                                      # fresh
    reg = Registry()
    reg.load_plugin("plugins/auv.py")
    tree = loads('<root BTCPP_format="4"><BehaviorTree ID="T"><DepthOkay max_depth="20"/></BehaviorTree></root>',
                 registry=reg, backend=v, clock=ManualClock())
    assert tree.tick() is Status.FAILURE


def test_out_of_range_altimeter_reads_none():
    link, v, fake, cap, wall = make()
    link.feed(fake.pack(D.MAVLink_distance_sensor_message(1100, 20, 5000, 5000, 1, 0, 25, 255)))
    assert v.altitude is None
    link.feed(fake.pack(D.MAVLink_distance_sensor_message(1200, 20, 5000, 800, 1, 0, 0, 255)))  # forward
    assert v.altitude is None


def test_lost_link_is_reported_and_the_clock_keeps_running_at_the_vehicle_rate():
    link, v, fake, cap, wall = make({"link_timeout": 3.0})
    for i in range(1, 5):              # the vehicle runs 10x real time
        wall.t += 0.3
        link.feed(fake.telemetry(1000 + 3000 * i))
    assert link.rate == pytest.approx(10.0)
    t0 = link.now()
    wall.t += 0.9
    link.feed(b"")
    assert v.link_ok and link.now() == t0             # quiet, but not for long: time waits
    wall.t += 2.0
    link.feed(b"")                                    # no time stamp for 2.9 s: extrapolated, values age
    assert v.link_ok and link.now() == pytest.approx(t0 + 29.0) and v.depth is None
    wall.t += 0.2
    link.feed(b"")
    assert not v.link_ok
    assert v.depth is None and v.prop_ok is None and v.can_ascend is None and v.armed is None
    assert [e[1] for e in link.events].count("link_lost") == 1
    assert link.now() == pytest.approx(t0 + 31.0)    # 3.1 wall s at 10x
    link.feed(fake.telemetry(14000))                  # back, its clock behind ours: ours does not go back
    assert v.link_ok and v.depth == pytest.approx(5.0, abs=1e-4) and link.now() == pytest.approx(t0 + 31.0)
    link.feed(fake.telemetry(50000))
    assert link.now() == pytest.approx(49.0)
    assert [e[1] for e in link.events][-1] == "link_restored"


def test_the_clock_follows_time_boot_ms_and_survives_a_reboot():
    link, v, fake, cap, wall = make()
    assert link.now() == 0.0
    link.feed(fake.telemetry(4000))
    assert link.now() == 3.0
    link.feed(fake.telemetry(500))                    # rebooted: time_boot_ms starts again
    assert link.now() == 3.0
    link.feed(fake.telemetry(1500))
    assert link.now() == 4.0
    assert "vehicle_rebooted" in [e[1] for e in link.events]


# ---- what we ignore -----------------------------------------------------------------------------------
def test_malformed_bytes_are_counted_and_ignored():
    link, v, fake, cap, wall = make()
    link.feed(b"\x00\x01garbage-not-mavlink\x55" * 3)
    frame = bytearray(fake.pack(D.MAVLink_global_position_int_message(1100, 0, 0, -40000, -40000, 0, 0, 0, 0)))
    frame[-1] ^= 0xFF                                  # bad CRC: a 40 m depth that must not be believed
    link.feed(bytes(frame))
    assert link.stats.bad >= 1 and v.depth == pytest.approx(5.0, abs=1e-4)
    link.feed(fake.telemetry(2000, depth=6.0))
    assert v.depth == pytest.approx(6.0, abs=1e-4)


def test_messages_from_another_system_are_ignored():
    link, v, fake, cap, wall = make()
    other = FakeVehicle(system=2)
    link.feed(other.text("Leak Detected", 2) + other.telemetry(9000, depth=30.0) + other.ack(181))
    assert not v.leak and v.depth == pytest.approx(5.0, abs=1e-4) and link.now() == 0.0
    assert link.stats.foreign == 9                          # 7 telemetry messages, a text, an ACK


def test_leak_statustext_is_latched():
    link, v, fake, cap, wall = make()
    link.feed(fake.text("Leak Detected", severity=2))
    link.feed(fake.telemetry(30000))
    assert v.leak
    cfg_link, cfg_v, cfg_fake, *_ = make({"leak": "sys_status"})
    cfg_link.feed(cfg_fake.text("Leak Detected", severity=2))
    assert not cfg_v.leak                             # the mapping file says: not from STATUSTEXT
    cfg_link.feed(cfg_fake.pack(D.MAVLink_sys_status_message(0x20000000, 0x20000000, 0, 0, 0, -1, 50,
                                                             0, 0, 0, 0, 0, 0, 0, 0, 0)))
    assert cfg_v.leak


def test_operator_messages_travel_as_chunked_statustext():
    msg = Message("waypoints", channel="acoustic", waypoints=tuple((100.0 + i, -20.0 * i) for i in range(8)),
                  data={"reason": "operator"})
    text = encode_operator(msg, 12.5)
    parts = chunks(text)
    assert len(parts) > 1 and all(len(p) == 50 for p in parts[:-1]) and len(parts[-1]) < 50
    link, v, fake, cap, wall = make()
    link.feed(b"".join(fake.text(p, 6, 7, seq) for seq, p in enumerate(parts)))
    (got,) = v.messages()
    assert got.kind == "waypoints" and got.waypoints == msg.waypoints and got.time_sent == 12.5
    assert got.data == {"reason": "operator"} and v.pop_message("waypoints") == got and not v.messages()
    link.feed(fake.text(parts[1], 6, 8, 1))           # a chunk without its start: dropped
    link.feed(fake.text("BT {not json", 6))
    assert v.messages() == () and decode_operator("BT {not json") is None


# ---- the mapping file -------------------------------------------------------------------------------
def test_vehicle_config_errors_are_located_with_a_hint(tmp_path):
    from bt_interp.backends.mavlink import load_vehicle_config
    path = tmp_path / "rov.yaml"
    path.write_text("target_system: 1\ndrop_wieght: {relay: 2}\npayload: {relay: 300}\nleak: smoke\n")
    with pytest.raises(LoadError) as err:
        load_vehicle_config(path)
    text = err.value.format()
    assert f"{path}:2:1: error: unknown key 'drop_wieght' in the vehicle config" in text
    assert "did you mean 'drop_weight'?" in text
    assert f"{path}:3:" in text and "payload.relay must be an integer 0-255, not 300" in text
    assert f"{path}:4:7: error: leak must be one of statustext, sys_status, any, not 'smoke'" in text
    cfg = load_vehicle_config(_write(tmp_path, "drop_weight: {servo: 10, pwm: 1800}\nlink_timeout: 0.5\n"))
    assert (cfg.drop_weight.servo, cfg.drop_weight.pwm, cfg.link_timeout) == (10, 1800, 0.5)


def _write(tmp_path, text):
    p = tmp_path / "ok.yaml"
    p.write_text(text)
    return p


def test_tcp_link_reconnects_when_the_vehicle_side_closes():
    import socket
    import time

    from bt_interp.backends.mavlink.transport import TcpClient
    with socket.socket() as srv:
        srv.bind(("127.0.0.1", 0))
        srv.listen(2)
        client = TcpClient(f"tcp:127.0.0.1:{srv.getsockname()[1]}")
        client.RECONNECT_EVERY = 0.01
        first, _ = srv.accept()
        first.close()
        srv.settimeout(5.0)
        deadline = time.monotonic() + 5.0
        while client.reconnects == 0 and time.monotonic() < deadline:
            client.recv()
        second, _ = srv.accept()
        second.sendall(b"\xfd")
        data = b""
        while not data and time.monotonic() < deadline:
            data = client.recv()
        assert client.reconnects == 1 and data == b"\xfd"
        second.close()
        client.close()
        assert client.recv() == b"" and client.sock is None   # closed by us: stays closed


def test_the_simulator_and_null_vehicle_implement_the_grown_protocol():
    from bt_interp.backends.base import NullVehicle, Vehicle
    from bt_interp.backends.sim import Simulator, load_scenario
    sim = Simulator(load_scenario("nominal"))
    v = sim.vehicle
    assert isinstance(v, Vehicle) and isinstance(NullVehicle(), Vehicle)
    assert (v.link_ok, v.armed, v.mode, v.command_failure("drop_weight")) == (True, True, None, None)
    v.go_to(100.0, 0.0, depth=5.0)
    v.set_mode("SURFACE")
    assert v.mode == "SURFACE" and v.v_mode == "surface"
    v.set_mode("GUIDED")
    assert v.command_failure("set_mode") == "the simulator has no mode 'GUIDED'" and v.mode == "SURFACE"
    v.arm(False)
    assert not v.armed and v.h_mode == "stop"
    n = NullVehicle()
    n.arm(False)
    n.set_mode("X")
    assert (n.link_ok, n.mode, n.command_failure("set_mode")) == (True, None, None)


def test_serial_link_over_a_pseudo_terminal():
    import os
    import select
    import time

    pytest.importorskip("serial")
    master, slave = os.openpty()
    path = os.ttyname(slave)
    link = Link(f"{path}:115200", from_dict({"ground_pressure": GROUND}))           # pymavlink's serial transport (pyserial)
    try:
        link.start()
        fake = FakeVehicle()
        os.write(master, fake.heartbeat("POSHOLD", armed=True) + fake.telemetry(2000, depth=3.5))
        assert link.wait_heartbeat(5.0) and link.wait_reading("depth", 5.0)
        assert (link.mode, link.armed, link.fresh("depth")) == (MODES["POSHOLD"], True, pytest.approx(3.5, abs=1e-4))
        parser, got, deadline = D.MAVLink(None), [], time.monotonic() + 5.0
        while not any(m.get_type() == "HEARTBEAT" for m in got) and time.monotonic() < deadline:
            if select.select([master], [], [], 0.1)[0]:
                got += parser.parse_buffer(os.read(master, 4096)) or []
        (beat,) = [m for m in got if m.get_type() == "HEARTBEAT"][:1]
        assert beat.get_srcSystem() == 255 and beat.type == 6
    finally:
        link.close()
        os.close(master)
        os.close(slave)


def test_the_backend_asks_for_its_telemetry_streams():
    from bt_interp.backends.mavlink import MavlinkBackend
    link, v, fake, cap, wall = make()
    backend = MavlinkBackend("tcp:127.0.0.1:1", link.cfg, {}, link=link, start=False)
    backend.request_streams()
    asked = {m.param1: m.param2 for m in commands(cap.take(), 511)}
    assert asked == {D.MAVLINK_MSG_ID_ATTITUDE: 1e5, D.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 1e5,
                     D.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 1e5, D.MAVLINK_MSG_ID_DISTANCE_SENSOR: 1e5,
                     D.MAVLINK_MSG_ID_VFR_HUD: 2e5, D.MAVLINK_MSG_ID_SYS_STATUS: 1e6, D.MAVLINK_MSG_ID_GPS_RAW_INT: 1e6,
                     D.MAVLINK_MSG_ID_SCALED_PRESSURE2: 2e5}
    assert "command" not in [e[1] for e in link.events]      # asked quietly


def test_timeout_and_delay_follow_vehicle_time_not_wall_time():
    from bt_interp.backends.mavlink import MavlinkBackend
    link, v, fake, cap, wall = make()
    backend = MavlinkBackend("tcp:127.0.0.1:1", link.cfg, {}, link=link, start=False)
    reg = Registry()
    xml = ('<root BTCPP_format="4"><BehaviorTree ID="T"><Sequence>'
           '<Delay delay_msec="1000"><AlwaysSuccess/></Delay>'
           '<Timeout msec="2000"><Sleep msec="60000"/></Timeout>'
           '</Sequence></BehaviorTree></root>')
    tree = loads(xml, registry=reg, backend=v, clock=backend.clock)
    statuses = []
    for ms in (1000, 1900, 2100, 3000, 4000, 4200):    # vehicle time stamps; the wall clock never moves
        link.feed(fake.telemetry(ms))
        statuses.append((link.now(), tree.tick().value))
    # the Delay ends at 1.1 s (1 s after it started); the Timeout, started then, fails at 3.2 s
    assert [t for t, _ in statuses] == pytest.approx([0.0, 0.9, 1.1, 2.0, 3.0, 3.2])
    assert [s for _, s in statuses] == ["RUNNING"] * 5 + ["FAILURE"]


def test_a_refused_mode_change_makes_the_motion_action_fail():
    link, v, fake, cap, wall = make()
    reg = Registry()
    reg.load_plugin("plugins/auv.py")
    tree = loads('<root BTCPP_format="4"><BehaviorTree ID="T"><GoToSurface/></BehaviorTree></root>',
                 registry=reg, backend=v, clock=ManualClock())
    assert tree.tick() is Status.RUNNING                      # at 5 m: SURFACE asked for
    (mode,) = commands(cap.take(), 176)
    assert mode.param2 == MODES["SURFACE"]
    link.feed(fake.ack(176, 4))                               # MAV_RESULT_FAILED
    assert v.command_failure("surface") == "refused by the vehicle (FAILED)"
    assert tree.tick() is Status.FAILURE
    # not asked again within command_timeout; the failed action lets go of the motion: POSHOLD
    assert [m.param2 for m in commands(cap.take(), 176)] == [MODES["POSHOLD"]]


def test_mavlink_1_frames_from_the_vehicle_are_understood():
    from pymavlink.dialects.v10 import ardupilotmega as v1
    link, v, fake, cap, wall = make()
    frame = v1.MAVLink_heartbeat_message(12, 3, 1 | 128, MODES["ALT_HOLD"], 4, 3).pack(
        v1.MAVLink(None, srcSystem=1, srcComponent=1))
    assert frame[0] == 0xFE
    link.feed(frame)
    assert (v.mode, v.armed) == ("ALT_HOLD", True)


def test_with_an_origin_positions_go_out_as_lat_lon_from_that_origin():
    link, v, fake, cap, wall = make({"origin": {"lat": 47.0, "lon": 8.0}})
    link.feed(fake.heartbeat("GUIDED", armed=True))
    v.go_to(111.0, -76.0, depth=4.0)
    (target,) = [m for m in cap.take() if m.get_type().startswith("SET_POSITION_TARGET")]
    assert target.get_type() == "SET_POSITION_TARGET_GLOBAL_INT" and target.coordinate_frame == 6
    assert target.lat_int == round((47.0 + math.degrees(111.0 / 6378137.0)) * 1e7)
    assert target.lon_int == round((8.0 - math.degrees(76.0 / (6378137.0 * math.cos(math.radians(47.0))))) * 1e7)
    assert target.alt == -4.0 and target.type_mask & 7 == 0
    # and serve-sim, reading the same mapping file, puts the vehicle's goal back at (111, -76)
    from bt_interp.backends.mavlink import SimServer
    from bt_interp.backends.sim import load_scenario
    server = SimServer(load_scenario("nominal"), "tcpin:127.0.0.1:0", config=link.cfg, transport=Capture(),
                       log=lambda _: None)
    server.armed, server.mode = True, MODES["GUIDED"]
    server.handle(target)
    assert server.sim.vehicle.goal == (pytest.approx(111.0, abs=0.01), pytest.approx(-76.0, abs=0.01))
    assert server.sim.vehicle.v_target == 4.0


# ---- issue 29 item 0 / issue 25: a reading that is not a number is no reading -----------------------
def test_depth_comes_from_the_pressure_sensor_not_from_an_altitude_that_depends_on_home():
    # ArduPilot's default home is 584 m above sea level: relative_alt read +583.8 m at the surface
    link, v, fake, cap, wall = make()
    link.feed(fake.pack(D.MAVLink_global_position_int_message(1100, 0, 0, 584000, 583800, 0, 0, 0, 0))
              + fake.pack(D.MAVLink_vfr_hud_message(0, 0, 0, 0, 583.8, 0))
              + fake.pack(D.MAVLink_scaled_pressure2_message(2000, GROUND + 7.5 * HPA_PER_M, 0, 1500)))
    assert v.depth == pytest.approx(7.5, abs=1e-3) and not v.at_surface
    link.feed(fake.pack(D.MAVLink_scaled_pressure2_message(3000, GROUND - 3.0, 0, 1500)))   # above the water
    assert v.depth == 0.0 and v.at_surface
    link.specific_gravity = 1.025                                                            # sea water
    link.feed(fake.pack(D.MAVLink_scaled_pressure2_message(4000, GROUND + 1.025 * 10 * HPA_PER_M, 0, 1500)))
    assert v.depth == pytest.approx(10.0, abs=1e-3)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf"), -5.0, 2e6])
def test_a_non_finite_or_impossible_pressure_is_no_depth_and_not_the_surface(bad):
    link, v, fake, cap, wall = make()
    link.feed(fake.pack(D.MAVLink_vfr_hud_message(float("nan"), float("nan"), 0, 0, float("nan"), 0))
              + fake.pack(D.MAVLink_scaled_pressure2_message(1100, bad, 0, 1500)))
    assert v.depth is None and v.at_surface is False and v.speed is None


def test_non_finite_telemetry_fields_are_missing_readings():
    link, v, fake, cap, wall = make({"origin": {"lat": 47.0, "lon": 8.0}})
    nan, inf = float("nan"), float("inf")
    link.feed(fake.pack(D.MAVLink_attitude_message(1100, 0, 0, nan, 0, 0, 0))
              + fake.pack(D.MAVLink_global_position_int_message(1100, 0, 0, 0, 0, 0, 0, 0, 0))   # 0, 0: no fix
              + fake.pack(D.MAVLink_rangefinder_message(inf, 0))
              + fake.pack(D.MAVLink_sys_status_message(0, 0, 0, 0, 16000, -1, 120, 0, 0, 0, 0, 0, 0, 0, 0, 0)))
    assert (v.heading, v.x, v.y, v.battery) == (None, None, None, None)
    assert v.distance_to(0.0, 0.0) == math.inf
    link2, v2, fake2, _, _ = make()
    link2.feed(fake2.pack(D.MAVLink_local_position_ned_message(1100, nan, 3.0, 1.0, 0, 0, 0)))
    assert (v2.x, v2.y) == (None, None)


def test_the_vehicle_clock_is_checked_for_jumps():
    link, v, fake, cap, wall = make()
    wall.t += 1.0
    link.feed(fake.telemetry(2000))
    t = link.now()
    wall.t += 0.1
    link.feed(fake.telemetry(2000 + 10 ** 9))            # 10^9 ms (11.6 days) in 0.1 s of wall time
    assert link.now() - t < 5.0                           # not elapsed time: no Timeout fires on it
    assert [e[2] for e in link.events if e[1] == "clock_jump"] == [
        "the vehicle's clock jumped 1e+06 s ahead: taken as a jump, not as elapsed time"]
    wall.t += 0.1
    link.feed(fake.telemetry(2100 + 10 ** 9))             # and it goes on from there at the vehicle's rate
    assert link.now() - t == pytest.approx(0.1 + 0.1, abs=0.05)


def test_a_command_that_stays_in_progress_past_its_budget_fails():
    link, v, fake, cap, wall = make({"command_budget": 10.0, "drop_weight": {"servo": 12, "pwm": 1900}})
    v.drop_weight()
    for _ in range(12):                                   # IN_PROGRESS every second, forever
        wall.t += 1.0
        link.feed(fake.ack(183, 5))
    assert not v.weight_dropped
    assert v.command_failure("drop_weight") == "still IN_PROGRESS after 10 s (command_budget)"
    assert link.stats.failed_commands == ["drop_weight: servo 12 pwm 1900"]


def test_a_statustext_flood_becomes_a_bounded_number_of_events():
    link, v, fake, cap, wall = make()
    link.events.clear()
    burst = b"".join(fake.text(f"PreArm: noise {i}", 4) for i in range(20000))
    link.feed(burst)
    texts = [e for e in link.events if e[1] == "statustext"]
    assert len(texts) == 8                                # one window's worth
    for ms in range(2000, 62000, 1000):                   # a minute of the same text every vehicle second
        link.feed(fake.telemetry(ms) + fake.text("EKF3 IMU0 MAG0 in-flight yaw alignment complete"))
    shown = [e[2] for e in link.events if e[1] == "statustext"][8:]
    # the window is full until vehicle second 10: 19,992 of the burst and 9 repeats not shown, then said
    assert shown[0] == "EKF3 IMU0 MAG0 in-flight yaw alignment complete (20001 more STATUSTEXT(s) not shown)"
    assert len(shown) == 2 and shown[1].startswith("EKF3 IMU0 MAG0 in-flight yaw alignment complete (")


def test_operator_messages_come_from_any_ground_station_but_only_the_vehicle_reports_a_leak():
    link, v, fake, cap, wall = make()
    console = FakeVehicle(system=254)                     # `btrun send`, routed by the autopilot
    link.feed(console.text('BT {"k":"go","c":"wifi"}') + console.text("Leak Detected", 2))
    assert [m.kind for m in v.messages()] == ["go"] and not v.leak
    assert [e[2] for e in link.events if e[1] == "operator"] == ["operator message 'go' from system 254"]
    link.feed(fake.text("Leak Detected", 2))
    assert v.leak


def test_a_vehicle_failsafe_fails_the_actuator_check_and_is_an_event():
    link, v, fake, cap, wall = make()
    assert v.actuator_ok is True
    link.feed(fake.pack(D.MAVLink_heartbeat_message(12, 3, 129, MODES["SURFACE"], 5, 3)))   # MAV_STATE_CRITICAL
    assert v.actuator_ok is False and v.prop_ok is False
    assert "failsafe" in [e[1] for e in link.events]
    link.feed(fake.heartbeat("ALT_HOLD", armed=True))
    assert v.actuator_ok is True and "failsafe_cleared" in [e[1] for e in link.events]


def test_a_vehicle_without_a_drop_weight_fails_the_drop_cleanly_and_sends_nothing():
    from bt_interp.run.runner import make_registry
    link, v, fake, cap, wall = make({"drop_weight": "none"})
    tree = loads('<root BTCPP_format="4"><BehaviorTree ID="T"><DropWeight/></BehaviorTree></root>',
                 registry=make_registry(), backend=v, clock=ManualClock())
    statuses = [tree.tick().value for _ in range(2)]
    assert statuses == ["RUNNING", "FAILURE"] and not v.weight_dropped
    assert v.command_failure("drop_weight") == "the vehicle has no drop weight (vehicle config drop_weight: none)"
    assert commands(cap.take()) == []


def test_surface_is_not_asked_again_when_ardusub_hands_over_to_alt_hold_at_the_top():
    link, v, fake, cap, wall = make()
    link.feed(fake.heartbeat("MANUAL", armed=True))
    v.surface()
    (mode,) = commands(cap.take(), 176)
    link.feed(fake.ack(176))
    link.feed(fake.heartbeat("SURFACE", armed=True))
    link.feed(fake.heartbeat("ALT_HOLD", armed=True) + fake.telemetry(2000, depth=0.2))   # ArduSub at the top
    v.surface()
    assert commands(cap.take(), 176) == []                 # no SURFACE / ALT_HOLD flapping


def test_guided_motion_holds_and_changes_depth_without_changing_mode():
    link, v, fake, cap, wall = make({"motion": "guided"})
    link.feed(fake.heartbeat("GUIDED", armed=True))
    v.hold()
    v.go_to_depth(4.0)
    msgs = cap.take()
    assert commands(msgs, 176) == []                       # GUIDED already: no mode change at all
    targets = [(m.x, m.y, m.z) for m in msgs if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED"]
    assert targets[0] == pytest.approx((10.0, -3.0, 5.0), abs=1e-3)     # hold: where it is
    assert targets[-1] == pytest.approx((10.0, -3.0, 4.0), abs=1e-3)    # then 4 m down, same place


def test_pressure_noise_does_not_take_a_floating_vehicle_in_and_out_of_at_surface():
    # SITL's pressure is noisy by about 0.15 m; the vehicle floats 0.25 m deep, at_surface below 0.5 m
    link, v, fake, cap, wall = make()
    noise = [0.25, 0.42, 0.1, 0.55, 0.28, 0.18, 0.6, 0.3, 0.22, 0.51, 0.27]
    surface = []
    for i, d in enumerate(noise):
        link.feed(fake.pack(D.MAVLink_scaled_pressure2_message(5000 + 200 * i, GROUND + d * HPA_PER_M, 0, 1500)))
        surface.append(v.at_surface)
    assert all(surface[2:]), surface           # once the median has three readings: at the surface throughout
    link.feed(fake.pack(D.MAVLink_scaled_pressure2_message(8000, GROUND + 4.0 * HPA_PER_M, 0, 1500)))
    link.feed(fake.pack(D.MAVLink_scaled_pressure2_message(8200, GROUND + 4.0 * HPA_PER_M, 0, 1500)))
    assert v.depth == pytest.approx(4.0, abs=1e-3)          # a real dive shows within two readings


def test_a_flood_of_operator_messages_is_bounded():
    link, v, fake, cap, wall = make()
    console = FakeVehicle(system=254)
    for _ in range(3):
        link.feed(b"".join(console.text('BT {"k":"waypoints","w":[[1,2]]}') for _ in range(800)))
        v.messages()
    assert len(v.messages()) == 1000


def test_a_chunked_statustext_that_never_ends_is_dropped_not_gathered_for_ever():
    link, v, fake, cap, wall = make()
    console = FakeVehicle(system=254)
    link.feed(b"".join(console.text("x" * 50, 6, 7, seq) for seq in range(256)))   # chunk_seq is a byte
    assert link.statustext._parts == {} and v.messages() == ()
    text = 'BT {"k":"go","c":"wifi","d":{"note":"' + "y" * 60 + '"}}'
    from bt_interp.backends.mavlink.protocol import chunks
    link.feed(b"".join(console.text(part, 6, 8, seq) for seq, part in enumerate(chunks(text))))
    assert [m.kind for m in v.messages()] == ["go"]           # and the next one is heard whole


def test_the_first_tick_waits_for_status_depth_and_position():
    wall, cap = Wall(), Capture()
    link = Link("tcp:127.0.0.1:1", from_dict({"ground_pressure": GROUND}), wall=wall, transport=cap)
    fake = FakeVehicle()
    assert link.ready_missing() == ["HEARTBEAT", "SYS_STATUS", "depth (SCALED_PRESSURE2)",
                                    "position estimate (LOCAL_POSITION_NED)"]
    link.feed(fake.heartbeat() + fake.pack(D.MAVLink_sys_status_message(0, 0, 0, 0, 16000, -1, 90, 0, 0, 0, 0, 0,
                                                                          0, 0, 0, 0)))
    link.feed(fake.pack(D.MAVLink_scaled_pressure2_message(1000, GROUND + 2 * HPA_PER_M, 0, 1500)))
    assert link.ready_missing() == ["position estimate (LOCAL_POSITION_NED)"]   # SITL before its EKF has GPS
    link.feed(fake.pack(D.MAVLink_local_position_ned_message(1000, float("nan"), 0, 2, 0, 0, 0)))
    assert link.ready_missing() == ["position estimate (LOCAL_POSITION_NED)"]   # a NaN position is none
    link.feed(fake.pack(D.MAVLink_local_position_ned_message(1100, 1.0, 2.0, 2, 0, 0, 0)))
    assert link.ready_missing() == []
