"""End to end on ArduSub SITL: ArduPilot's own submarine autopilot and physics, not our simulator.

The SITL build is looked for in $ARDUSUB_SITL, then ../shared/ardusub/ next to the repository
(and /work/shared/ardusub/); the tests are skipped, with the reason, where it is absent.  Each
test starts its own SITL (`run-sitl.sh PORT 5`) on free ports, in its own process group and
scratch folder, and kills it at teardown; every wait is bounded.

What flows (docs/mavlink.md): `btrun` on SERIAL0 (PORT) is the ground station (system 255);
`btrun send` on SERIAL1 (PORT+2) is the operator's console (system 254), whose STATUSTEXTs
ArduSub routes to SERIAL0; an observer on SERIAL2 (PORT+3) records GLOBAL_POSITION_INT, the
vehicle's own position, independently of `btrun`.
"""

from __future__ import annotations

import json
import math
import os
import random
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("pymavlink")

pytestmark = pytest.mark.sitl

REPO = Path(__file__).resolve().parent.parent
BTRUN = [sys.executable, "-m", "bt_interp.cli"]
TREE = "trees/auv_mission.xml"
HOME = (-35.363262, 149.165237)      # run-sitl.sh's home (ArduPilot's test site, at sea level)
EARTH_RADIUS = 6378137.0
LAST_WAYPOINT = (20.0, 25.0)
MISSION = """\
# a short mission for ArduSub SITL: 8 m from the ship, 3 m deep, two waypoints
name: sitl-short
ship: {x: 0, y: 0, stand_off: 8}
target_depth: 3
max_depth: 10
min_altitude: 2
min_battery: 0.10
waypoint_tolerance: 1.5
depth_tolerance: 0.5
bottom_lock_required: false   # SITL's seabed is 50 m down, its rangefinder reaches 30 m
survey:
  waypoints: [[20, 10], [20, 25]]
"""


def _sitl_dir() -> Path | None:
    for cand in (os.environ.get("ARDUSUB_SITL"), REPO.parent / "shared" / "ardusub",
                 REPO.parent.parent / "shared" / "ardusub", Path("/work/shared/ardusub")):
        if cand and (Path(cand) / "run-sitl.sh").is_file() and (Path(cand) / "ardusub").is_file():
            return Path(cand)
    return None


SITL_DIR = _sitl_dir()
if SITL_DIR is None:
    pytest.skip("ArduSub SITL not found (set ARDUSUB_SITL or put it in ../shared/ardusub/)",
                allow_module_level=True)


def _free(port: int, kind: int) -> bool:
    with socket.socket(socket.AF_INET, kind) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def free_base_port() -> int:
    """A PORT whose PORT, PORT+2, PORT+3 (TCP) and PORT+30 (UDP, RC input) are free."""
    rng = random.Random(os.getpid() ^ time.monotonic_ns())
    for _ in range(200):
        p = rng.randrange(20000, 60000)
        if all(_free(p + k, socket.SOCK_STREAM) for k in (0, 2, 3)) and _free(p + 30, socket.SOCK_DGRAM):
            return p
    raise RuntimeError("no free ports for SITL")


class Sitl:
    """One ArduSub SITL at 5x real time, in its own process group (killed as a whole)."""

    def __init__(self, tmp_path: Path):
        self.port = free_base_port()
        self.log = open(tmp_path / "sitl.log", "w")
        env = dict(os.environ, TMPDIR=str(tmp_path))
        self.proc = subprocess.Popen([str(SITL_DIR / "run-sitl.sh"), str(self.port), "5"], stdout=self.log,
                                     stderr=subprocess.STDOUT, env=env, start_new_session=True)
        deadline = time.monotonic() + 20
        while not all(not _free(self.port + k, socket.SOCK_STREAM) for k in (0, 2)):
            if time.monotonic() > deadline or self.proc.poll() is not None:
                self.stop()
                raise RuntimeError(f"SITL did not start: {(tmp_path / 'sitl.log').read_text()[-2000:]}")
            time.sleep(0.1)
        self.main = f"tcp:127.0.0.1:{self.port}"
        self.second = f"tcp:127.0.0.1:{self.port + 2}"
        self.third = f"tcp:127.0.0.1:{self.port + 3}"

    def stop(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        self.log.close()


class Link:
    """A plain pymavlink client on one SITL port (an observer, a ground station, a leak detector)."""

    def __init__(self, connect: str, system: int, heartbeat: bool = True):
        os.environ.setdefault("MAVLINK20", "1")
        from pymavlink import mavutil
        self.conn = mavutil.mavlink_connection(connect, source_system=system, source_component=190)
        self.heartbeat = heartbeat
        self.positions: list[tuple[float, float, float]] = []   # (north, east, time_boot s)
        self.texts: list[str] = []
        self.modes: list[int] = []
        self._stop = threading.Event()
        self._asked = False
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        last = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if self.heartbeat and now - last >= 0.5:
                self.conn.mav.heartbeat_send(6, 8, 0, 0, 4)
                last = now
            try:
                m = self.conn.recv_match(blocking=True, timeout=0.1)
            except Exception:  # noqa: BLE001 - the SITL went away at teardown
                return
            if m is None or m.get_srcSystem() != 1:
                continue
            t = m.get_type()
            if t == "HEARTBEAT" and not self._asked:
                self._asked = True   # GLOBAL_POSITION_INT at 5 Hz on this link
                self.conn.mav.command_long_send(1, 1, 511, 0, 33, 200000, 0, 0, 0, 0, 0)
            if t == "GLOBAL_POSITION_INT":
                north = math.radians(m.lat / 1e7 - HOME[0]) * EARTH_RADIUS
                east = math.radians(m.lon / 1e7 - HOME[1]) * EARTH_RADIUS * math.cos(math.radians(HOME[0]))
                self.positions.append((north, east, m.time_boot_ms / 1000.0))
            elif t == "STATUSTEXT":
                self.texts.append(m.text)
            elif t == "HEARTBEAT" and (not self.modes or self.modes[-1] != m.custom_mode):
                self.modes.append(m.custom_mode)

    def close(self) -> None:
        self._stop.set()
        self.thread.join(timeout=3)
        self.conn.close()


@pytest.fixture
def sitl(tmp_path):
    s = Sitl(tmp_path)
    yield s
    s.stop()


def records(path: Path) -> list[dict]:
    if not path.exists():
        return []
    out = []
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            out.append(json.loads(line))
        except ValueError:
            pass   # the line being written
    return out


def wait_for(pred, what: str, timeout: float, proc: subprocess.Popen | None = None) -> None:
    deadline = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"btrun ended before {what}: {proc.stdout.read() if proc.stdout else ''}")
        time.sleep(0.2)


def start_btrun(tmp_path: Path, sitl: Sitl, *extra: str) -> tuple[subprocess.Popen, Path]:
    mission = tmp_path / "mission.yaml"
    mission.write_text(MISSION)
    trace = tmp_path / "run.jsonl"
    proc = subprocess.Popen(BTRUN + [TREE, "--backend", "mavlink", "--connect", sitl.main, "--vehicle-config",
                                     "ardusub-sitl", "--mission", str(mission), "--trace", str(trace), "--json",
                                     *extra],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return proc, trace


def send(sitl: Sitl, kind: str) -> None:
    out = subprocess.run(BTRUN + ["send", kind, "--connect", sitl.second], cwd=REPO, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr
    assert out.stdout.startswith(f"sent '{kind}' to system 1 on {sitl.second}"), out.stdout


def finish(proc: subprocess.Popen, timeout: float = 300) -> dict:
    try:
        stdout, stderr = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        stdout, stderr = proc.communicate()
        raise AssertionError(f"btrun did not finish: {stderr[-3000:]}")
    assert stdout, stderr
    return {"summary": json.loads(stdout), "stderr": stderr, "code": proc.returncode}


def ticked(trace: Path) -> bool:
    return any(r.get("type") == "status" for r in records(trace))


def submerged(trace: Path, depth: float = 1.0) -> bool:
    return any(r.get("type") == "sample" and (r.get("depth") or 0) > depth for r in records(trace))


def test_the_papers_tree_finalises_at_the_true_position_with_operator_go_and_continue(tmp_path, sitl):
    proc, trace = start_btrun(tmp_path, sitl)
    observer = None
    try:
        wait_for(lambda: ticked(trace), "the first tick", 120, proc)
        observer = Link(sitl.third, 253, heartbeat=False)
        send(sitl, "go")
        wait_for(lambda: submerged(trace, 2.0), "the dive", 120, proc)
        send(sitl, "continue")
        result = finish(proc)
    finally:
        if proc.poll() is None:
            proc.kill()
        if observer is not None:
            observer.close()
    s, recs = result["summary"], records(trace)
    assert (s["outcome"], result["code"]) == ("mission finalised", 0), result["stderr"][-3000:]
    sim = [r for r in recs if r.get("type") == "sim"]
    kinds = [r["kind"] for r in sim]
    assert "operator" in kinds and kinds.count("leak") == 0, kinds
    assert "command_failed" not in kinds, [r["detail"] for r in sim if r["kind"] == "command_failed"]
    assert [r["detail"] for r in sim if r["kind"] == "operator"] == [
        "operator message 'go' from system 254", "operator message 'continue' from system 254"]
    # the vehicle's own position (GLOBAL_POSITION_INT, heard on another link) is where the mission ended:
    # at the last waypoint, within the waypoint tolerance and the surfacing drift
    north, east, _ = observer.positions[-1]
    assert math.hypot(north - LAST_WAYPOINT[0], east - LAST_WAYPOINT[1]) < 4.0, (north, east)
    last = [r for r in recs if r.get("type") == "sample"][-1]
    assert math.hypot(last["x"] - north, last["y"] - east) < 1.0     # btrun's position is the vehicle's
    # samples are once a second, and one more on the last tick: the trace ends at the surface, where the
    # tree's own AtSurface ended the run (it once ended up to a second earlier, 1.7 m down in the ascent)
    assert last["at_surface"] and last["tick"] == s["ticks"], json.dumps([r for r in recs if r.get("type") == "sample"][-2:])
    # the truth is GLOBAL_POSITION_INT above; the summary keeps the tree's own count
    assert s["summary"].get("waypoints_believed") == 2, s["summary"]
    # the tree keeps up with the vehicle at --speedup 5: at least 70% of the 10 Hz ticks of vehicle time
    assert s["ticks"] >= 0.7 * 10 * s["sim_time"], (s["ticks"], s["sim_time"])
    # one mode for the whole mission, as the vehicle's HEARTBEATs say on the observer's link: GUIDED
    # (waypoints, depth and holds alike), then SURFACE at the end, which ArduSub itself hands over to
    # ALT_HOLD at the top; no mode flapping
    modes = [m for m in observer.modes if m != 19]   # MANUAL: before the first command
    assert modes in ([4, 9, 2], [4, 9]), modes


def test_a_leak_reported_by_ardusub_aborts_and_surfaces(tmp_path, sitl):
    proc, trace = start_btrun(tmp_path, sitl)
    detector = None
    try:
        wait_for(lambda: ticked(trace), "the first tick", 120, proc)
        send(sitl, "go")
        wait_for(lambda: submerged(trace, 1.5), "the dive", 120, proc)
        # a leak detector on another subsystem, as ArduSub takes one: SYS_STATUS, water sensor unhealthy
        detector = Link(sitl.second, 42, heartbeat=False)
        detector.conn.mav.sys_status_send(0x20000000, 0x20000000, 0, 0, 0, -1, -1, 0, 0, 0, 0, 0, 0)
        result = finish(proc)
    finally:
        if proc.poll() is None:
            proc.kill()
        if detector is not None:
            detector.close()
    s, recs = result["summary"], records(trace)
    assert (s["outcome"], result["code"]) == ("aborted and surfaced", 4), result["stderr"][-3000:]
    sim = [r for r in recs if r.get("type") == "sim"]
    leak = [r for r in sim if r["kind"] == "leak"]
    assert leak and leak[0]["detail"] == "leak reported by the vehicle (STATUSTEXT 'Leak Detected'); latched"
    assert s["summary"]["faults"][:1] == ["leak"] and s["summary"]["at_surface"]
    assert s["summary"]["weight_dropped"]      # SERVO12, the stand-in drop weight, acknowledged
    statuses = [(r["name"], r["new"]) for r in recs if r.get("type") == "status"]
    assert ("NoLeaks", "FAILURE") in statuses and ("SetMissionAbort", "SUCCESS") in statuses


def test_a_lost_ground_station_heartbeat_trips_ardusubs_failsafe_and_the_tree_aborts(tmp_path, sitl):
    # btrun is an onboard computer here (system 254); the ground station ArduSub watches (255) is
    # another client, on SERIAL2, that goes quiet once the vehicle is under way
    shipped = (REPO / "bt_interp" / "backends" / "mavlink" / "vehicles" / "ardusub-sitl.yaml").read_text()
    config = tmp_path / "onboard.yaml"
    config.write_text(shipped.replace("system_id: 255", "system_id: 254"))
    gcs = Link(sitl.third, 255, heartbeat=True)     # (a SITL serial port takes one client at a time)
    proc = None
    try:
        proc, trace = start_btrun(tmp_path, sitl, "--vehicle-config", str(config))
        wait_for(lambda: ticked(trace), "the first tick", 120, proc)
        send(sitl, "go")
        wait_for(lambda: submerged(trace, 1.5), "the dive", 120, proc)
        gcs.heartbeat = False                      # the ground station goes quiet
        result = finish(proc)
    finally:
        if proc is not None and proc.poll() is None:
            proc.kill()
        gcs.close()
    s, recs = result["summary"], records(trace)
    assert (s["outcome"], result["code"]) == ("aborted and surfaced", 4), result["stderr"][-3000:]
    sim = [r for r in recs if r.get("type") == "sim"]
    texts = [r["detail"] for r in sim if r["kind"] == "statustext"]
    assert any(t.startswith("MYGCS: 255, heartbeat lost") for t in texts), texts
    assert "failsafe" in [r["kind"] for r in sim]
    statuses = [(r["name"], r["new"]) for r in recs if r.get("type") == "status"]
    assert ("ActuatorOperational", "FAILURE") in statuses and ("SetMissionAbort", "SUCCESS") in statuses


# ---- serve-sim against ArduSub: the same requests, the same answers ------------------------------
#: what the backend reads: both vehicles must stream it
NEEDED = {"HEARTBEAT", "SYS_STATUS", "ATTITUDE", "GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "VFR_HUD",
          "SCALED_PRESSURE2", "DISTANCE_SENSOR", "GPS_RAW_INT"}


def ground_station_session(connect: str) -> dict:
    """One ground station's requests (streams, versions, parameters, modes, relays, servos, arming,
    position targets, COMMAND_INT), and what the vehicle answered: ACK results, the modes its
    HEARTBEAT showed, the message types it streamed."""
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil
    m = mavutil.mavlink_connection(connect, source_system=255, source_component=190)
    seen: set[str] = set()
    modes: list[int] = []
    params: dict[str, float] = {}
    last_hb = [0.0]

    def pump(dur: float, want=None):
        end = time.monotonic() + dur
        while time.monotonic() < end:
            if time.monotonic() - last_hb[0] > 0.3:
                m.mav.heartbeat_send(6, 8, 0, 0, 4)
                last_hb[0] = time.monotonic()
            msg = m.recv_match(blocking=True, timeout=0.05)
            if msg is None or msg.get_srcSystem() != 1:
                continue
            t = msg.get_type()
            seen.add(t)
            if t == "HEARTBEAT" and (not modes or modes[-1] != msg.custom_mode):
                modes.append(msg.custom_mode)
            if t == "PARAM_VALUE":
                params[msg.param_id] = (msg.param_value if msg.param_id.endswith("_FUNCTION") else None,
                                        msg.param_type)
            if want is not None and want(msg):
                return msg
        return None

    def cmd(c: int, *p: float, as_int: bool = False):
        p = tuple(p) + (0.0,) * (7 - len(p))
        if as_int:
            m.mav.command_int_send(1, 1, 0, c, 0, 0, p[0], p[1], p[2], p[3], int(p[4]), int(p[5]), p[6])
        else:
            m.mav.command_long_send(1, 1, c, 0, *p)
        ack = pump(5, lambda x: x.get_type() == "COMMAND_ACK" and x.command == c)
        return None if ack is None else ack.result

    try:
        assert pump(20, lambda x: x.get_type() == "HEARTBEAT"), f"no HEARTBEAT on {connect}"
        out: dict = {}
        out["interval LOCAL_POSITION_NED"] = cmd(511, 32, 200000)
        out["interval SCALED_PRESSURE2"] = cmd(511, 137, 200000)
        out["request AUTOPILOT_VERSION"] = cmd(512, 148)
        for name in ("FS_GCS_ENABLE", "FS_LEAK_ENABLE", "BARO2_GND_PRESS", "RELAY1_FUNCTION", "SERVO12_FUNCTION"):
            m.mav.param_request_read_send(1, 1, name.encode(), -1)
            pump(3, lambda x, n=name: x.get_type() == "PARAM_VALUE" and x.param_id == n)
        out["params answered"] = sorted(params.items())     # names, types, the outputs' functions
        out["mode 99"] = cmd(176, 1, 99)
        out["mode AUTO"] = cmd(176, 1, 3)
        out["relay 0 on"] = cmd(181, 0, 1)
        out["relay 3 on"] = cmd(181, 3, 1)
        out["servo 10"] = cmd(183, 10, 1900)
        out["servo 12"] = cmd(183, 12, 1900)
        # ArduSub's arming checks pass once its EKF is up: wait for the position estimate, as btrun does
        assert pump(120, lambda x: x.get_type() == "LOCAL_POSITION_NED"), "no position estimate"
        out["arm"] = cmd(400, 1)
        out["mode ALT_HOLD"] = cmd(176, 1, 2)
        pump(1.0)                      # a HEARTBEAT or more in each mode
        out["mode GUIDED"] = cmd(176, 1, 4)
        m.mav.set_position_target_local_ned_send(0, 1, 1, 1, 0b110111111000, 3, 2, 1, 0, 0, 0, 0, 0, 0, 0, 0)
        pump(2)
        out["mode SURFACE"] = cmd(176, 1, 9)
        pump(2)
        out["disarm"] = cmd(400, 0)
        out["COMMAND_INT mode MANUAL"] = cmd(176, 1, 19, as_int=True)
        pump(3)
        out["modes"] = modes
        out["streamed"] = seen
        return out
    finally:
        m.close()


def test_serve_sim_answers_a_ground_station_as_ardusub_sitl_does(tmp_path, sitl):
    from bt_interp.backends.mavlink.protocol import MODES as M
    real = ground_station_session(sitl.main)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    served = subprocess.Popen(BTRUN + ["serve-sim", "--mavlink", f"tcpin:127.0.0.1:{port}", "--speedup", "5",
                                       "--vehicle-config", "ardusub-sitl", "--quiet"],
                              cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        assert served.stderr.readline().startswith("serving scenario")
        ours = ground_station_session(f"tcp:127.0.0.1:{port}")
    finally:
        served.terminate()
        served.wait(timeout=10)
        served.stderr.close()
    streamed_real, streamed_ours = real.pop("streamed"), ours.pop("streamed")
    modes_real, modes_ours = real.pop("modes"), ours.pop("modes")
    assert ours == real                                      # every ACK result, every parameter answered
    assert real["mode 99"] == real["mode AUTO"] == real["relay 3 on"] == real["servo 10"] == 4    # FAILED
    assert real["servo 12"] == real["relay 0 on"] == real["COMMAND_INT mode MANUAL"] == 0
    # the same mode transitions: MANUAL, ALT_HOLD, GUIDED, SURFACE, ALT_HOLD (SURFACE ends itself at the
    # top), MANUAL (by COMMAND_INT)
    assert modes_ours == modes_real == [M["MANUAL"], M["ALT_HOLD"], M["GUIDED"], M["SURFACE"], M["ALT_HOLD"],
                                        M["MANUAL"]], (modes_real, modes_ours)
    # what the backend reads comes from both; serve-sim sends nothing ArduSub does not
    assert NEEDED <= streamed_real and NEEDED <= streamed_ours
    assert streamed_ours - streamed_real <= {"COMMAND_ACK", "PARAM_VALUE", "AUTOPILOT_VERSION"}, \
        streamed_ours - streamed_real
