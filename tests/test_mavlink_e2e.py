"""End to end over MAVLink: `btrun serve-sim` and `btrun --backend mavlink` as two processes
on a loopback port chosen free at test time.

The simulated vehicle runs at a high --speedup so a mission takes seconds; every process is
killed in fixture teardown.  Missions are compared with `--sim` by their sequence of mission
actions (the actions started, in order, with the legs between survey waypoints counted as
one step: how many legs fly before the operator's plan update lands depends on acoustic
timing, not on the backend), never tick for tick.
"""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time

import pytest

pytest.importorskip("pymavlink")

from bt_interp.run.runner import RunOptions, run_file  # noqa: E402

BTRUN = [sys.executable, "-m", "bt_interp.cli"]
TREE = "trees/auv_mission.xml"
SPEEDUP = "300"
#: UDP has no back-pressure (a TCP server's sends block when btrun falls behind, so it waits for
#: btrun): at 300x the vehicle's streams are tens of thousands of datagrams a wall second, more than
#: btrun reads on a loaded 2-core machine, and its readings then go stale for real (ActuatorOperational
#: "no": a true abort, not the leak's).  UDP flies at a speed-up a loaded machine keeps up with.
UDP_SPEEDUP = "40"
LEGS = ("GoToTargetWaypoint", "UpdateTargetWaypoint")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    def __init__(self, tmp_path, scenario: str, *extra: str, udp: bool = False):
        self.port = free_udp_port() if udp else free_port()
        self.connect = f"{'udpout' if udp else 'tcp'}:127.0.0.1:{self.port}"
        self.log = tmp_path / f"serve-{scenario}-{self.port}.log"
        self._out = open(self.log, "w")
        listen = f"{'udpin' if udp else 'tcpin'}:127.0.0.1:{self.port}"
        self.proc = subprocess.Popen(BTRUN + ["serve-sim", "--mavlink", listen,
                                              "--scenario", scenario, "--speedup", UDP_SPEEDUP if udp else SPEEDUP, *extra],
                                     stdout=self._out, stderr=subprocess.PIPE, text=True)
        line = self.proc.stderr.readline()     # "serving ... waiting for a ground station"
        assert line.startswith("serving scenario"), line + self.proc.stderr.read()

    @property
    def text(self) -> str:
        self._out.flush()
        return self.log.read_text()

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.proc.stderr.close()
        self._out.close()


@pytest.fixture
def serve(tmp_path):
    servers = []

    def start(scenario: str, *extra: str, udp: bool = False) -> Server:
        s = Server(tmp_path, scenario, *extra, udp=udp)
        servers.append(s)
        return s
    yield start
    for s in servers:
        s.stop()


def fly(tmp_path, server: Server, scenario: str, *extra: str):
    trace = tmp_path / f"mav-{scenario}.jsonl"
    proc = subprocess.run(BTRUN + [TREE, "--backend", "mavlink", "--connect", server.connect,
                                   "--scenario", scenario, "--trace", str(trace), "--json", *extra],
                          capture_output=True, text=True, timeout=180)
    assert proc.stdout, proc.stderr
    return proc, json.loads(proc.stdout), records(trace)


def records(path) -> list[dict]:
    return [json.loads(line) for line in open(path, encoding="utf-8")]


def mission_actions(recs: list[dict]) -> list[str]:
    out: list[str] = []
    for r in recs:
        if r.get("type") == "status" and r.get("kind") == "Action" and r["old"] == "IDLE" \
                and r["new"] in ("RUNNING", "SUCCESS"):
            step = "waypoint legs" if r["node_id"] in LEGS else r["node_id"]
            if not out or out[-1] != step:
                out.append(step)
    return out


#: the nominal mission's actions, in order (legs between survey waypoints as one step)
NOMINAL = ["KeepDistance", "WaitForGo", "CalibrateCompass", "TurnOnPayload", "AdjustDepth",
           "WaitForContinue", "waypoint legs", "UpdateCommandedWaypoints", "waypoint legs",
           "GoToSurface", "ShutdownPayload"]


def with_sim(tmp_path, scenario: str) -> list[dict]:
    trace = tmp_path / f"sim-{scenario}.jsonl"
    run_file(RunOptions(file=TREE, sim=True, scenario=scenario, trace=str(trace)))
    return records(trace)


def test_nominal_mission_finalises_over_mavlink_as_in_the_simulator(tmp_path, serve):
    server = serve("nominal")
    proc, summary, recs = fly(tmp_path, server, "nominal")
    assert proc.returncode == 0, proc.stderr
    assert summary["outcome"] == "mission finalised" and summary["status"] == "SUCCESS"
    assert summary["plugin_errors"] == [] and summary["summary"]["link_losses"] == 0
    expected = NOMINAL
    assert mission_actions(with_sim(tmp_path, "nominal")) == expected
    assert mission_actions(recs) == expected
    log = server.text
    assert "[compass_calibrated]" in log and "[payload_off] payload off" in log
    assert log.index("[mode] GUIDED") < log.index("[mode] SURFACE")


@pytest.mark.parametrize("udp", [False, True], ids=["tcp", "udp"])
def test_leak_aborts_drops_the_weight_and_surfaces_over_mavlink(tmp_path, serve, udp):
    server = serve("leak", udp=udp)
    proc, summary, recs = fly(tmp_path, server, "leak")
    assert proc.returncode == 4                 # a safe abort (bt_interp.run.verdict)
    assert summary["outcome"] == "aborted and surfaced"
    assert summary["summary"]["weight_dropped"] and summary["summary"]["at_surface"]
    assert summary["summary"]["faults"] == ["leak"], (summary, server.text[-4000:])
    actions, in_sim = mission_actions(recs), mission_actions(with_sim(tmp_path, "leak"))
    # issue 24: the abort ends with ReturnToRecovery (done at once after a leak) before the wait
    abort = ["SetMissionAbort", "DropWeight", "GoToSurface", "ReturnToRecovery", "WaitForRecovery"]
    assert in_sim[-5:] == abort
    # over MAVLink at 300x on a loaded machine the tree can fall behind the vehicle's clock far
    # enough for the weight's ascent to pass its ascent_limit: the abort then surfaces under power
    # (issue 24's fallback, EmergencySurface). Either way up ends it at the surface (asserted above)
    start = len(actions) - 1 - actions[::-1].index("SetMissionAbort")
    ups = actions[start + 2:-2]
    assert actions[start:start + 2] == abort[:2] and actions[-2:] == abort[-2:], actions
    assert ups and set(ups) <= {"GoToSurface", "EmergencySurface"}, actions
    # before it, the nominal mission's actions in order, as far as the simulator got when the leak
    # came; over MAVLink at 300x a loaded machine's tree may tick one action later or sooner than
    # the simulator's (the leak is at a vehicle time, the ticks are paced by the link)
    before, sim_before = actions[:start], in_sim[:-5]
    assert before == NOMINAL[:len(before)] and sim_before == NOMINAL[:len(sim_before)], (before, sim_before)
    assert abs(len(before) - len(sim_before)) <= 1, (before, sim_before)
    events = [r["kind"] for r in recs if r.get("type") == "sim"]
    assert events.index("leak") < events.index("weight_dropped")
    log = server.text
    assert log.index("[weight_dropped] drop weight released") < log.rindex("[surfaced] at the surface")


def test_lost_link_fires_the_vehicle_failsafe_and_the_tree_safety_branch(tmp_path, serve):
    config = tmp_path / "vehicle.yaml"
    config.write_text("link_timeout: 1.0\ncommand_timeout: 1.0\ncommand_retries: 8\n")
    server = serve("nominal", "--link-loss", "300:900")
    proc, summary, recs = fly(tmp_path, server, "nominal", "--vehicle-config", str(config))
    assert summary["outcome"] == "aborted and surfaced", proc.stdout
    assert summary["summary"]["link_losses"] == 1 and summary["summary"]["weight_dropped"]
    log = server.text
    assert "[failsafe] GCS heartbeat lost" in log and "mode SURFACE" in log
    stream = [(r.get("kind"), r.get("name"), r.get("new")) for r in recs if r.get("type") in ("sim", "status")]
    assert ("SafetyChecks", "FAILURE") not in [(n, s) for _, n, s in stream[:stream.index(("link_lost", None, None))]]
    after = stream[stream.index(("link_lost", None, None)):]
    names = [(n, s) for _, n, s in after]
    # the release is commanded while the link is down; it lands after the link is back, past
    # DropWeight's drop_weight_limit, so the abort surfaces by force (issue 24's fallback): either
    # way up ends the abort at the surface
    up = [i for i, x in enumerate(names) if x in (("GoToSurface", "SUCCESS"), ("EmergencySurface", "SUCCESS"))]
    assert up and names.index(("SafetyChecks", "FAILURE")) < names.index(("SetMissionAbort", "SUCCESS")) < up[0]
    kinds = [k for k, _, _ in after]
    assert kinds.index("link_restored") < kinds.index("weight_dropped")


def test_a_plain_pymavlink_ground_station_sees_an_ardusub_vehicle(serve):
    from pymavlink import mavutil
    server = serve("nominal")
    conn = mavutil.mavlink_connection(f"tcp:127.0.0.1:{server.port}", source_system=255, source_component=190)
    try:
        hb = conn.wait_heartbeat(timeout=10)
        assert hb is not None and hb.type == mavutil.mavlink.MAV_TYPE_SUBMARINE
        assert conn.flightmode == "MANUAL" and not conn.motors_armed()
        conn.arducopter_arm()
        conn.set_mode("ALT_HOLD")
        acks, end = {}, time.monotonic() + 10
        while len(acks) < 2 and time.monotonic() < end:
            m = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=1)
            if m is not None:
                acks[m.command] = m.result
        assert acks == {400: 0, 176: 0}
        end = time.monotonic() + 10
        while time.monotonic() < end:
            hb = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=1)
            if hb is not None and hb.custom_mode == 2:
                break
        assert conn.flightmode == "ALT_HOLD" and conn.motors_armed()
    finally:
        conn.close()


def test_connection_refused_is_a_clear_load_error(tmp_path):
    port = free_port()
    proc = subprocess.run(BTRUN + [TREE, "--backend", "mavlink", "--connect", f"tcp:127.0.0.1:{port}"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert f"error: cannot connect to tcp:127.0.0.1:{port}: Connection refused" in proc.stderr
    assert "hint: is the vehicle (or `btrun serve-sim`) listening there?" in proc.stderr
    assert "Traceback" not in proc.stderr


# ---- usage errors ----------------------------------------------------------------------------------
@pytest.mark.parametrize("args, message", [
    ([TREE, "--sim", "--connect", "tcp:127.0.0.1:5760"],
     "--connect and --vehicle-config go with --backend mavlink"),
    ([TREE, "--backend", "mavlink", "--connect", "bogus:1"], "error: bad connection string 'bogus:1'"),
    ([TREE, "--backend", "mavlink", "--connect", "tcp:localhost"],
     "error: bad connection string 'tcp:localhost': expected HOST:PORT after the prefix"),
    ([TREE, "--backend", "mavlink", "--vehicle-config", "no/such.yaml"],
     "error: vehicle config 'no/such.yaml' not found"),
    ([TREE, "--backend", "mavlink", "--connect", "/dev/ttyNOPE0:57600"], "error: cannot open /dev/ttyNOPE0:57600"),
    (["serve-sim", "--mavlink", "tcpin:127.0.0.1:0", "--link-loss", "soon"], "expected START:DURATION"),
    (["serve-sim", "--mavlink", "udpin:nowhere", "--scenario", "nominal"],
     "error: bad connection string 'udpin:nowhere'"),
    (["serve-sim", "--mavlink", "tcpin:127.0.0.1:1", "--scenario", "no_such_scenario"],
     "error: unknown scenario 'no_such_scenario'"),
])
def test_usage_errors_are_clear_with_exit_code_2(args, message):
    from click.testing import CliRunner

    from bt_interp.cli import main
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert "Traceback" not in result.output


def test_without_mission_parameters_the_run_refuses_to_start_before_commanding_anything(serve):
    server = serve("nominal")
    proc = subprocess.run(BTRUN + [TREE, "--backend", "mavlink", "--connect", server.connect, "--ticks", "3"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert ("error: trees/auv_mission.xml: the tree reads mission parameter(s) that nothing provides: "
            "depth_tolerance, max_depth, min_altitude, min_battery, ship, stand_off, target_depth, "
            "waypoint_tolerance, waypoints") in proc.stderr
    assert "give --mission FILE" in proc.stderr and "Traceback" not in proc.stderr
    time.sleep(0.5)
    assert "[gcs]" not in server.text and "[armed]" not in server.text   # never heard from, never armed

def test_the_vehicle_configs_parameters_are_set_and_read_back_before_flight(tmp_path, serve):
    config = tmp_path / "vehicle.yaml"
    config.write_text("params: {FS_LEAK_ENABLE: 2, FS_GCS_TIMEOUT: 3.5}\n")
    server = serve("nominal")
    proc, summary, recs = fly(tmp_path, server, "nominal", "--vehicle-config", str(config), "--ticks", "5")
    assert proc.returncode == 1 and summary["outcome"] == "tick limit", proc.stderr
    time.sleep(0.5)
    assert "[param] FS_LEAK_ENABLE = 2" in server.text and "[param] FS_GCS_TIMEOUT = 3.5" in server.text


def test_a_parameter_the_vehicle_does_not_take_stops_the_run_before_anything_is_commanded(tmp_path, serve):
    config = tmp_path / "vehicle.yaml"
    config.write_text("params: {FS_GCS_ENABLE: 9}\n")          # out of ArduSub's range: it keeps 4
    server = serve("nominal")
    proc = subprocess.run(BTRUN + [TREE, "--backend", "mavlink", "--connect", server.connect, "--scenario",
                                   "nominal", "--vehicle-config", str(config)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert ("error: the vehicle's parameters are not as the vehicle config says: FS_GCS_ENABLE: set to 9, "
            "reads back 4") in proc.stderr
    time.sleep(0.5)
    assert "[armed]" not in server.text and "first command" not in server.text


def test_a_vehicle_config_naming_an_output_the_vehicle_cannot_work_stops_before_flight(tmp_path, serve):
    config = tmp_path / "vehicle.yaml"
    config.write_text("drop_weight: {servo: 3, pwm: 1900}\n")   # a thruster's output on the served vehicle
    server = serve("nominal")
    proc = subprocess.run(BTRUN + [TREE, "--backend", "mavlink", "--connect", server.connect, "--scenario",
                                   "nominal", "--vehicle-config", str(config)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "drop_weight: servo 3 is in use (SERVO3_FUNCTION 35); ArduSub refuses DO_SET_SERVO on it" in proc.stderr


def test_a_vehicle_that_never_sends_the_depth_source_is_not_flown(tmp_path, serve):
    config = tmp_path / "vehicle.yaml"
    config.write_text("depth: scaled_pressure3\nground_pressure: 1013.25\nready_timeout: 2\n")
    server = serve("nominal")
    proc = subprocess.run(BTRUN + [TREE, "--backend", "mavlink", "--connect", server.connect, "--scenario",
                                   "nominal", "--vehicle-config", str(config)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert (f"error: the vehicle on {server.connect} is not ready after 2 s: not heard depth (SCALED_PRESSURE3)"
            in proc.stderr)
    time.sleep(0.5)
    assert "[armed]" not in server.text and "first command" not in server.text


def test_without_the_ground_pressure_the_depth_sensor_is_not_read(tmp_path, serve):
    config = tmp_path / "vehicle.yaml"
    config.write_text("depth: scaled_pressure3\n")             # serve-sim has no BARO3_GND_PRESS
    server = serve("nominal")
    proc = subprocess.run(BTRUN + [TREE, "--backend", "mavlink", "--connect", server.connect, "--scenario",
                                   "nominal", "--vehicle-config", str(config)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "cannot read the ground pressure of the depth sensor (BARO3_GND_PRESS: no answer)" in proc.stderr
    assert "give ground_pressure: HPA in --vehicle-config" in proc.stderr
