"""`serve-sim`'s vehicle side, in process: the simulator behind a `SimServer` whose transport
is a queue, driven message by message (pymavlink packs what the ground station sends and
strictly decodes what the vehicle answers) and step by step, on a manual wall clock."""

from __future__ import annotations

import pytest

pytest.importorskip("pymavlink")

from bt_interp.backends.mavlink import SimServer, from_dict  # noqa: E402
from bt_interp.backends.mavlink.protocol import MODES, dialect  # noqa: E402
from bt_interp.backends.sim import load_scenario  # noqa: E402

D = dialect()


class Pipe:
    def __init__(self):
        self.inbox: list[bytes] = []
        self.parser = D.MAVLink(None)
        self.parser.robust_parsing = False
        self.out = bytearray()

    def recv(self) -> bytes:
        return self.inbox.pop(0) if self.inbox else b""

    def write(self, data: bytes) -> None:
        assert data[0] == 0xFD
        self.out += data

    def fileno(self):
        return None

    def close(self):
        pass

    def take(self, kind: str | None = None) -> list:
        msgs = self.parser.parse_buffer(bytes(self.out)) or []
        self.out.clear()
        return [m for m in msgs if kind is None or m.get_type() == kind]


class Wall:
    t = 0.0

    def __call__(self):
        return self.t


def make(scenario="nominal", **kwargs):
    pipe, wall, logs = Pipe(), Wall(), []
    server = SimServer(scenario if isinstance(scenario, dict) else load_scenario(scenario), "tcpin:127.0.0.1:0",
                       transport=pipe, wall=wall, log=logs.append, **kwargs)
    gcs = D.MAVLink(None, srcSystem=255, srcComponent=190)
    return server, pipe, wall, logs, gcs


def send(server, pipe, gcs, msg):
    pipe.inbox.append(msg.pack(gcs))
    server.poll()


def command(server, pipe, gcs, cmd, *params):
    params = tuple(params) + (0.0,) * (7 - len(params))
    send(server, pipe, gcs, D.MAVLink_command_long_message(1, 1, cmd, 0, *params))
    (ack,) = pipe.take("COMMAND_ACK")
    assert ack.command == cmd and (ack.target_system, ack.target_component) == (255, 190)
    return ack.result


def heartbeat_of(pipe):
    beats = pipe.take("HEARTBEAT")
    return beats[-1]


def steps(server, n):
    for _ in range(n):
        server.step()


def test_it_looks_like_ardusub_and_stands_still_until_the_first_command():
    server, pipe, wall, logs, gcs = make()
    server.send_named("HEARTBEAT")
    hb = heartbeat_of(pipe)
    assert (hb.type, hb.autopilot, hb.custom_mode, hb.base_mode & 128) == (12, 3, MODES["MANUAL"], 0)
    assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
    send(server, pipe, gcs, D.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))
    assert not server.started
    assert command(server, pipe, gcs, 400, 1) == 0
    assert server.started and server.armed


def test_mode_changes_follow_ardusub_numbers_and_refuse_what_is_not_simulated():
    server, pipe, wall, logs, gcs = make()
    assert command(server, pipe, gcs, 176, 1, MODES["AUTO"]) == 4          # FAILED, as ArduSub says it
    assert command(server, pipe, gcs, 176, 1, 99) == 4
    assert command(server, pipe, gcs, 176, 0, MODES["SURFACE"]) == 2        # not a custom mode
    assert command(server, pipe, gcs, 176, 1, MODES["SURFACE"]) == 0
    assert server.sim.vehicle.h_mode == "stop"                               # disarmed: thrusters idle
    command(server, pipe, gcs, 400, 1)
    assert server.sim.vehicle.v_mode == "surface"
    send(server, pipe, gcs, D.MAVLink_set_mode_message(1, 1, MODES["POSHOLD"]))   # legacy SET_MODE
    server.send_named("HEARTBEAT")
    hb = heartbeat_of(pipe)
    assert hb.custom_mode == MODES["POSHOLD"] and hb.base_mode & 128
    assert command(server, pipe, gcs, 22) == 3                               # NAV_TAKEOFF: UNSUPPORTED


def test_position_targets_are_taken_only_in_their_modes():
    server, pipe, wall, logs, gcs = make()
    command(server, pipe, gcs, 400, 1)
    target = D.MAVLink_set_position_target_local_ned_message(0, 1, 1, 1, 0b110111111000, 80, 30, 6,
                                                              0, 0, 0, 0, 0, 0, 0, 0)
    send(server, pipe, gcs, target)
    assert server.sim.vehicle.h_mode != "goto"                               # MANUAL: ignored
    command(server, pipe, gcs, 176, 1, MODES["GUIDED"])
    send(server, pipe, gcs, target)
    v = server.sim.vehicle
    assert (v.h_mode, v.goal, v.v_target) == ("goto", (80.0, 30.0), 6.0)
    command(server, pipe, gcs, 176, 1, MODES["ALT_HOLD"])
    send(server, pipe, gcs, D.MAVLink_set_position_target_global_int_message(0, 1, 1, 6, 0b110111111011, 0, 0,
                                                                             -7.0, 0, 0, 0, 0, 0, 0, 0, 0))
    assert (v.v_mode, v.v_target) == ("depth", 7.0)


def test_relays_and_servos_follow_the_mapping_file():
    server, pipe, wall, logs, gcs = make(config=from_dict({"drop_weight": {"servo": 9, "pwm": 1900},
                                                           "payload": {"relay": 3}}))
    v = server.sim.vehicle
    assert command(server, pipe, gcs, 181, 0, 1) == 4 and not v.payload_on   # an unconfigured relay: FAILED
    assert command(server, pipe, gcs, 183, 3, 1900) == 4                     # a thruster's output: FAILED
    assert command(server, pipe, gcs, 183, 10, 1900) == 4                    # the camera mount: FAILED
    assert command(server, pipe, gcs, 183, 11, 1900) == 0 and not v.weight_dropped   # a free output
    command(server, pipe, gcs, 181, 3, 1)
    assert v.payload_on
    command(server, pipe, gcs, 183, 9, 1100)
    assert not v.weight_dropped
    command(server, pipe, gcs, 183, 9, 1900)
    assert v.weight_dropped


def test_compass_calibration_ends_with_a_mag_cal_report():
    server, pipe, wall, logs, gcs = make()
    assert command(server, pipe, gcs, 42424, 0, 0, 1) == 0
    steps(server, int(server.sim.params.calibration_time / server.sim.dt) + 2)
    (report,) = pipe.take("MAG_CAL_REPORT")
    assert report.cal_status == 4


def test_telemetry_is_in_the_vehicle_frame_and_vehicle_time():
    server, pipe, wall, logs, gcs = make()
    steps(server, 10)
    msgs = pipe.take()
    kinds = {m.get_type() for m in msgs}
    assert {"HEARTBEAT", "SYS_STATUS", "GPS_RAW_INT", "ATTITUDE", "GLOBAL_POSITION_INT", "LOCAL_POSITION_NED",
            "DISTANCE_SENSOR", "VFR_HUD"} <= kinds
    pos = [m for m in msgs if m.get_type() == "LOCAL_POSITION_NED"][-1]
    v = server.sim.vehicle
    assert (pos.time_boot_ms, pos.x, pos.y) == (1000, pytest.approx(v.x), pytest.approx(v.y))
    dist = [m for m in msgs if m.get_type() == "DISTANCE_SENSOR"][-1]
    assert dist.orientation == 25 and dist.current_distance == round(v.altitude * 100)
    assert [m for m in msgs if m.get_type() == "GPS_RAW_INT"][-1].fix_type == 3      # at the surface
    assert command(server, pipe, gcs, 511, D.MAVLINK_MSG_ID_ATTITUDE, 1e6) == 0       # 1 Hz now
    steps(server, 20)
    assert len(pipe.take("ATTITUDE")) == 2


def test_a_leak_is_reported_at_once_and_every_20_s_while_wet():
    data = load_scenario("nominal").as_dict()
    data["messages"] = []
    data["faults"] = [{"kind": "leak", "at": 1.0, "clears_at": 45.0}]
    server, pipe, wall, logs, gcs = make(data)
    steps(server, 600)
    msgs = pipe.take()
    texts = [(m.severity, m.text) for m in msgs if m.get_type() == "STATUSTEXT"]
    assert texts == [(2, "Leak Detected")] * 3                                          # at 1, 21, 41 s
    water = [bool(m.onboard_control_sensors_health & 0x20000000) for m in msgs if m.get_type() == "SYS_STATUS"]
    assert water[0] and not any(water[1:45]) and all(water[45:])                         # wet from 1 s to 45 s


def test_the_gcs_failsafe_surfaces_an_armed_vehicle_once_the_gcs_goes_quiet():
    server, pipe, wall, logs, gcs = make(gcs_timeout=5.0)
    send(server, pipe, gcs, D.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))
    command(server, pipe, gcs, 400, 1)
    command(server, pipe, gcs, 176, 1, MODES["POSHOLD"])
    steps(server, 60)                     # 6 vehicle s, but no wall time has passed: not yet
    assert not server.failsafe
    wall.t += 0.6
    server.step()
    assert server.failsafe and server.mode == MODES["SURFACE"]
    assert server.sim.vehicle.v_mode == "surface"
    assert any("[failsafe] GCS heartbeat lost" in line and "mode SURFACE" in line for line in logs)
    assert [(m.severity, m.text) for m in pipe.take("STATUSTEXT")] == [(4, "MYGCS: 255, heartbeat lost")]
    send(server, pipe, gcs, D.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))
    server.step()
    assert not server.failsafe and server.mode == MODES["SURFACE"]   # cleared; the mode stays


def test_no_failsafe_action_while_disarmed_or_before_a_gcs_was_heard():
    server, pipe, wall, logs, gcs = make()
    command(server, pipe, gcs, 176, 1, MODES["POSHOLD"])   # never armed, no GCS heartbeat
    steps(server, 100)
    wall.t += 1.0
    server.step()
    assert not server.failsafe and server.mode == MODES["POSHOLD"]
    send(server, pipe, gcs, D.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))
    steps(server, 60)
    wall.t += 1.0
    server.step()
    assert not server.failsafe and server.mode == MODES["POSHOLD"]   # heard, lost, but disarmed
    assert [m.text for m in pipe.take("STATUSTEXT")] == ["MYGCS: 255, heartbeat lost"]


def test_operator_messages_are_relayed_as_statustext():
    from bt_interp.backends.mavlink.protocol import StatustextAssembler, decode_operator
    server, pipe, wall, logs, gcs = make("replan")
    server.sim.vehicle._messages.clear()
    from bt_interp.backends.base import Message
    server.sim.vehicle._messages.append(Message("waypoints", 3.0, 4.0, "acoustic",
                                                tuple((float(i), -float(i)) for i in range(10))))
    server.step()
    asm, whole = StatustextAssembler(), []
    for m in pipe.take("STATUSTEXT"):
        t = asm.add((1, 1), m.text, m.id, m.chunk_seq)
        if t is not None:
            whole.append(t)
    (text,) = whole
    op = decode_operator(text)
    assert op["kind"] == "waypoints" and op["waypoints"][9] == (9.0, -9.0) and op["time_sent"] == 3.0
    assert server.sim.vehicle._messages == []


def test_parameters_can_be_listed_read_and_set_and_change_the_failsafe():
    server, pipe, wall, logs, gcs = make()
    send(server, pipe, gcs, D.MAVLink_param_request_list_message(1, 1))
    values = {m.param_id: (m.param_value, m.param_index, m.param_count) for m in pipe.take("PARAM_VALUE")}
    n = len(server.params)
    assert {k: values[k] for k in list(values)[:5]} == {
        "SYSID_THISMAV": (1.0, 0, n), "SYSID_MYGCS": (255.0, 1, n), "FS_GCS_ENABLE": (4.0, 2, n),
        "FS_GCS_TIMEOUT": (5.0, 3, n), "FS_LEAK_ENABLE": (1.0, 4, n)}
    assert len(values) == n and values["BARO2_GND_PRESS"][0] == 101325.0    # what the backend reads at connection
    assert (values["RELAY1_FUNCTION"][0], values["RELAY2_FUNCTION"][0], values["RELAY3_FUNCTION"][0]) == (1, 1, 0)
    send(server, pipe, gcs, D.MAVLink_param_set_message(1, 1, b"FS_GCS_ENABLE", 2.0, 9))
    (echo,) = pipe.take("PARAM_VALUE")
    assert (echo.param_id, echo.param_value) == ("FS_GCS_ENABLE", 2.0) and server.gcs_failsafe == "DISARM"
    send(server, pipe, gcs, D.MAVLink_param_set_message(1, 1, b"FS_GCS_ENABLE", 9.0, 9))   # out of range
    assert pipe.take("PARAM_VALUE")[0].param_value == 2.0
    send(server, pipe, gcs, D.MAVLink_param_request_read_message(1, 1, b"", 3))
    assert pipe.take("PARAM_VALUE")[0].param_id == "FS_GCS_TIMEOUT"
    send(server, pipe, gcs, D.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))
    command(server, pipe, gcs, 400, 1)
    steps(server, 60)
    wall.t += 1.0
    server.step()
    assert server.failsafe and not server.armed                       # FS_GCS_ENABLE 2: disarm


def test_leak_failsafe_surface_when_fs_leak_enable_is_2():
    data = load_scenario("nominal").as_dict()
    data["messages"] = []
    data["faults"] = [{"kind": "leak", "at": 1.0}]
    server, pipe, wall, logs, gcs = make(data)
    send(server, pipe, gcs, D.MAVLink_param_set_message(1, 1, b"FS_LEAK_ENABLE", 2.0, 9))
    command(server, pipe, gcs, 400, 1)
    command(server, pipe, gcs, 176, 1, MODES["POSHOLD"])
    steps(server, 20)
    assert server.mode == MODES["SURFACE"] and any("[failsafe] leak: mode SURFACE" in line for line in logs)


def test_ground_station_housekeeping_requests_are_answered():
    server, pipe, wall, logs, gcs = make()
    send(server, pipe, gcs, D.MAVLink_mission_request_list_message(1, 1, 0))
    (count,) = pipe.take("MISSION_COUNT")
    assert (count.count, count.target_system, count.target_component) == (0, 255, 190)
    send(server, pipe, gcs, D.MAVLink_command_long_message(1, 1, 520, 0, 1, 0, 0, 0, 0, 0, 0))
    msgs = pipe.take()
    (version,) = [m for m in msgs if m.get_type() == "AUTOPILOT_VERSION"]
    assert version.capabilities & 8192                                  # MAVLINK2
    assert [m.result for m in msgs if m.get_type() == "COMMAND_ACK"] == [0]
    assert command(server, pipe, gcs, 512, D.MAVLINK_MSG_ID_ATTITUDE) == 0
    assert command(server, pipe, gcs, 512, 9999) == 3


def test_commands_for_another_system_and_malformed_bytes_are_ignored():
    server, pipe, wall, logs, gcs = make()
    send(server, pipe, gcs, D.MAVLink_command_long_message(2, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
    assert pipe.take("COMMAND_ACK") == [] and not server.armed and not server.started
    frame = bytearray(D.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(gcs))
    frame[-2] ^= 0x5A                                     # bad CRC
    pipe.inbox.append(b"\x00noise\x01" + bytes(frame))
    server.poll()
    assert pipe.take("COMMAND_ACK") == [] and not server.armed and server.stats["bad"] >= 1
    assert command(server, pipe, gcs, 400, 1) == 0 and server.armed   # and the link still works


def test_asking_for_streams_or_parameters_does_not_start_the_world():
    server, pipe, wall, logs, gcs = make()
    command(server, pipe, gcs, 511, D.MAVLINK_MSG_ID_ATTITUDE, 1e5)
    send(server, pipe, gcs, D.MAVLink_param_request_list_message(1, 1))
    assert not server.started
    command(server, pipe, gcs, 176, 1, MODES["POSHOLD"])
    assert server.started


# ---- issue 25: bad commands are refused, never fatal; an idle peer cannot hold the link --------
@pytest.mark.parametrize("params", [
    (1, float("nan")),                       # DO_SET_MODE, mode NaN (ArduSub SITL dies of it: SIGFPE)
    (float("inf"), 2),
    (1, 2, 0, 0, float("-inf")),
    (float("nan"),) * 7,
])
def test_a_command_with_non_finite_parameters_is_denied_and_the_vehicle_lives_on(params):
    server, pipe, wall, logs, gcs = make()
    for cmd in (176, 400, 181, 183, 511, 512, 42424):
        assert command(server, pipe, gcs, cmd, *params) == 2                  # DENIED: invalid parameters
    assert not server.armed and server.mode == MODES["MANUAL"] and not server.started
    assert command(server, pipe, gcs, 176, 1, MODES["ALT_HOLD"]) == 0       # still answering
    assert server.mode == MODES["ALT_HOLD"]


def test_a_non_finite_position_target_is_no_target():
    server, pipe, wall, logs, gcs = make()
    command(server, pipe, gcs, 400, 1)
    command(server, pipe, gcs, 176, 1, MODES["GUIDED"])
    v = server.sim.vehicle
    before = (v.h_mode, v.goal)
    for x, z in ((float("nan"), 5.0), (10.0, float("inf"))):
        send(server, pipe, gcs, D.MAVLink_set_position_target_local_ned_message(0, 1, 1, 1, 0b110111111000, x, 3,
                                                                                 z, 0, 0, 0, 0, 0, 0, 0, 0))
    send(server, pipe, gcs, D.MAVLink_set_position_target_global_int_message(0, 1, 1, 6, 0b110111111000, 0, 0,
                                                                             float("nan"), 0, 0, 0, 0, 0, 0, 0, 0))
    assert (v.h_mode, v.goal) == before
    server.step()                                                             # and the world goes on
    assert server.sim.time > 0


def test_an_idle_tcp_peer_is_dropped_for_a_waiting_ground_station():
    import socket
    import time

    from bt_interp.backends.mavlink.transport import TcpServer
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = TcpServer(f"tcpin:127.0.0.1:{port}")
    server.IDLE_PEER = 0.3
    idle = socket.create_connection(("127.0.0.1", port))
    try:
        assert server.recv() == b"" and server.peers_seen == 1              # the idle one has the link
        gcs = socket.create_connection(("127.0.0.1", port))
        hb = D.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(D.MAVLink(None, srcSystem=255, srcComponent=190))
        gcs.sendall(hb)
        deadline = time.monotonic() + 10
        got = b""
        while not got and time.monotonic() < deadline:                      # bounded: 10 s at most
            got = server.recv()
            time.sleep(0.05)
        assert got == hb and server.peers_seen == 2 and server.peers_dropped == 1
        idle.settimeout(5)
        assert idle.recv(10) == b""                                          # closed on the idle one
        server.write(b"\xfd")                                                # and the GCS hears us
        gcs.settimeout(5)
        assert gcs.recv(1) == b"\xfd"
        gcs.close()
    finally:
        idle.close()
        server.close()


def test_a_busy_peer_is_not_dropped_while_it_talks():
    import socket
    import time

    from bt_interp.backends.mavlink.transport import TcpServer
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = TcpServer(f"tcpin:127.0.0.1:{port}")
    server.IDLE_PEER = 0.3
    first = socket.create_connection(("127.0.0.1", port))
    second = None
    try:
        server.recv()
        second = socket.create_connection(("127.0.0.1", port))
        for _ in range(12):                       # the first peer keeps talking for about 1 s
            first.sendall(b"x")
            time.sleep(0.08)
            server.recv()
        assert server.peers_seen == 1 and server.peers_dropped == 0
    finally:
        first.close()
        if second is not None:
            second.close()
        server.close()
