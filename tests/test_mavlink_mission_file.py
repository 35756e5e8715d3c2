"""Mission files (`--mission FILE`), shipped vehicle configs (`--vehicle-config NAME`) and
`btrun send`, through the CLI and the public API."""

from __future__ import annotations

import json
import socket
import threading
import time

import pytest
from click.testing import CliRunner

from bt_interp.cli import main
from bt_interp.core.errors import LoadError
from bt_interp.backends.mission_file import load_mission, loads_mission
from bt_interp.run.runner import RunOptions, run_file

TREE = "trees/auv_mission.xml"
GOOD = """\
name: harbour
ship: {x: 0, y: 0, stand_off: 30}
target_depth: 4
max_depth: 12
survey:
  waypoints: [[60, 10], [60, 40]]
"""


def write(tmp_path, text: str, name: str = "mission.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_a_mission_file_gives_the_blackboard_its_parameters_with_a_scenarios_defaults(tmp_path):
    m = load_mission(write(tmp_path, GOOD))
    p = m.parameters()
    assert p["waypoints"] == [(60.0, 10.0), (60.0, 40.0)] and p["ship"] == (0.0, 0.0) and p["stand_off"] == 30.0
    assert (p["target_depth"], p["max_depth"], p["min_battery"], p["waypoint_tolerance"]) == (4.0, 12.0, 0.15, 1.5)


def test_latitude_and_longitude_are_metres_north_and_east_of_home(tmp_path):
    m = loads_mission("home: {lat: -35.363262, lon: 149.165237}\n"
                      "ship: {lat: -35.363262, lon: 149.165237}\n"
                      "survey:\n  waypoints:\n    - {lat: -35.362813, lon: 149.165237}\n"
                      "    - [10, 5]\n")
    (north, east), second = m.parameters()["waypoints"]
    assert north == pytest.approx(50.0, abs=0.1) and east == pytest.approx(0.0, abs=0.01)
    assert second == (10.0, 5.0) and m.ship == (0.0, 0.0)


@pytest.mark.parametrize("text, line, col, message", [
    (GOOD.replace("target_depth", "target_dept"), 3, 1, "unknown key 'target_dept' in the mission file"),
    (GOOD.replace("ship: {x: 0, y: 0, stand_off: 30}\n", ""), 1, 1, "the mission file is missing required key 'ship'"),
    (GOOD.replace("[60, 10]", "[60]"), 6, 15, "survey.waypoints[0] must be a point"),
    (GOOD.replace("max_depth: 12", "max_depth: -3"), 4, 12, "max_depth must be > 0, not -3"),
    (GOOD.replace("max_depth: 12", "max_depth: .nan"), 4, 12, "max_depth"),
    (GOOD.replace("ship: {x: 0, y: 0, stand_off: 30}", "ship: {stand_off: 30}"), 2, 1,
     "ship needs x and y (metres north/east of home) or lat and lon"),
    (GOOD.replace("[60, 10]", "{lat: 47.1, lon: 8.2}"), 6, 15,
     "survey.waypoints[0] is a latitude/longitude but the mission file has no home"),
])
def test_a_bad_mission_file_is_a_located_error_through_the_cli(tmp_path, text, line, col, message):
    path = write(tmp_path, text)
    result = CliRunner().invoke(main, [TREE, "--sim", "--mission", str(path)])
    assert result.exit_code == 2, result.output
    assert f"{path}:{line}:{col}: error: " in result.output and message in result.output, result.output
    assert "Traceback" not in result.output


def test_with_sim_the_mission_file_replaces_the_scenarios_mission(tmp_path):
    # the nominal scenario's operator says go beyond 50 m from the ship and continue below 9 m
    path = write(tmp_path, GOOD.replace("stand_off: 30", "stand_off: 55").replace("target_depth: 4", "target_depth: 11"))
    trace = tmp_path / "t.jsonl"
    result = run_file(RunOptions(file=TREE, sim=True, scenario="nominal", mission=str(path), trace=str(trace)))
    run = json.loads(trace.read_text().splitlines()[0])
    assert run["world"]["waypoints"] == [[60.0, 10.0], [60.0, 40.0]] and run["world"]["stand_off"] == 55.0
    assert result.outcome == "mission finalised" and result.summary["waypoints_reached"] >= 2


def test_a_mission_file_without_a_vehicle_is_a_usage_error(tmp_path):
    result = CliRunner().invoke(main, [TREE, "--mission", str(write(tmp_path, GOOD))])
    assert result.exit_code == 2 and "--mission goes with --sim or --backend" in result.output, result.output


def test_a_missing_mission_file_is_a_clear_error(tmp_path):
    result = CliRunner().invoke(main, [TREE, "--sim", "--mission", str(tmp_path / "nope.yaml")])
    assert result.exit_code == 2 and "mission file" in result.output and "not found" in result.output


# ---- vehicle configs ------------------------------------------------------------------------------
def test_the_shipped_vehicle_configs_load_by_name():
    from bt_interp.backends.mavlink import load_vehicle_config
    sitl = load_vehicle_config("ardusub-sitl")
    assert (sitl.depth, sitl.motion, sitl.payload.relay, sitl.drop_weight.servo) == ("scaled_pressure2", "guided", 0, 12)
    assert sitl.params == {"FS_GCS_ENABLE": 4.0, "FS_LEAK_ENABLE": 2.0}
    rov = load_vehicle_config("bluerov2-blueos")
    assert rov.drop_weight is None and rov.ground_pressure is None and rov.battery == "battery_status"


def test_an_unknown_vehicle_config_name_says_what_there_is(tmp_path):
    result = CliRunner().invoke(main, [TREE, "--backend", "mavlink", "--vehicle-config", "ardusub-stil"])
    assert result.exit_code == 2, result.output
    assert "unknown vehicle config 'ardusub-stil'" in result.output and "ardusub-sitl" in result.output


@pytest.mark.parametrize("text, message", [
    ("depth: global_position_int\n", "depth must be one of scaled_pressure, scaled_pressure2, scaled_pressure3"),
    ("params: {fs_leak: 2}\n", "bad parameter name 'fs_leak'"),
    ("params: {FS_LEAK_ENABLE: .nan}\n", "params.FS_LEAK_ENABLE must be a finite number"),
    ("drop_weight: nothing\n", "drop_weight must be {relay: N}, {servo: N, pwm: PWM} or none"),
    ("ground_pressure: 5\n", "ground_pressure must be auto or hPa (300-1200), not 5"),
])
def test_bad_vehicle_configs_are_located_errors(tmp_path, text, message):
    from bt_interp.backends.mavlink import load_vehicle_config
    path = write(tmp_path, text, "v.yaml")
    with pytest.raises(LoadError) as err:
        load_vehicle_config(path)
    out = err.value.format() if hasattr(err.value, "format") else str(err.value)
    assert message in out and f"{path}:1:" in out, out


# ---- btrun send ---------------------------------------------------------------------------------
class FakeAutopilot:
    """A TCP server that speaks as system 1 and keeps every STATUSTEXT it is sent."""

    def __init__(self):
        from bt_interp.backends.mavlink.protocol import dialect
        self.d = dialect()
        self.listener = socket.socket()
        self.listener.bind(("127.0.0.1", 0))
        self.listener.listen(1)
        self.port = self.listener.getsockname()[1]
        self.texts: list[tuple[int, str, int, int]] = []
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self) -> None:
        self.listener.settimeout(10)
        try:
            conn, _ = self.listener.accept()
        except OSError:
            return
        mav = self.d.MAVLink(None, srcSystem=1, srcComponent=1)
        parser = self.d.MAVLink(None)
        conn.settimeout(0.1)
        end = time.monotonic() + 10
        while time.monotonic() < end:
            try:
                conn.sendall(self.d.MAVLink_heartbeat_message(12, 3, 81, 19, 3, 3).pack(mav))
                data = conn.recv(4096)
            except socket.timeout:
                continue
            except OSError:   # the client has gone (a reset is how it may go)
                break
            if not data:
                break
            for m in parser.parse_buffer(data) or []:
                if m.get_type() == "STATUSTEXT":
                    self.texts.append((m.get_srcSystem(), m.text, m.id, m.chunk_seq))
        conn.close()


def test_btrun_send_speaks_as_an_operator_console_and_chunks_long_messages():
    from bt_interp.backends.mavlink.protocol import StatustextAssembler, decode_operator
    ap = FakeAutopilot()
    wps = [[40.5, -20], [60, -20], [60, 10], [40, 10]]
    result = CliRunner().invoke(main, ["send", "waypoints", "--connect", f"tcp:127.0.0.1:{ap.port}",
                                       "--data", json.dumps({"waypoints": wps, "channel": "acoustic"})])
    assert result.exit_code == 0, result.output
    assert result.output.startswith(f"sent 'waypoints' to system 1 on tcp:127.0.0.1:{ap.port} (2 STATUSTEXTs "
                                    "from system 254)")
    ap.thread.join(timeout=15)
    assert {s for s, *_ in ap.texts} == {254} and len(ap.texts) == 2
    asm = StatustextAssembler()
    whole = [asm.add((254, 190), text, id_, seq) for _, text, id_, seq in ap.texts][-1]
    op = decode_operator(whole)
    assert op["kind"] == "waypoints" and op["channel"] == "acoustic"
    assert op["waypoints"] == ((40.5, -20.0), (60.0, -20.0), (60.0, 10.0), (40.0, 10.0))


@pytest.mark.parametrize("args, message", [
    (["send", "launch", "--connect", "tcp:127.0.0.1:1"], "'launch' is not one of 'go', 'continue', 'surface', 'abort', 'waypoints'"),
    (["send", "go", "--connect", "tcp:127.0.0.1:1", "--data", "{bad"], "--data is not JSON"),
    (["send", "go", "--connect", "tcp:127.0.0.1:1", "--data", "[1]"], "--data must be a JSON object"),
    (["send", "waypoints", "--connect", "tcp:127.0.0.1:1"], "'waypoints' needs --data"),
    (["send", "waypoints", "--connect", "tcp:127.0.0.1:1", "--data", '{"waypoints": [[1, NaN]]}'],
     "--data is not JSON"),
    (["send", "go", "--connect", "tcp:127.0.0.1:1", "--data", '{"chanel": "wifi"}'], "unknown key(s) in --data"),
    (["send", "go", "--connect", "bogus"], "bad connection string 'bogus'"),
])
def test_btrun_send_refuses_bad_input_with_exit_2(args, message):
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 2, result.output
    assert message in result.output and "Traceback" not in result.output


def test_the_mission_file_in_docs_mavlink_md_is_valid(tmp_path):
    from pathlib import Path
    doc = (Path(__file__).resolve().parent.parent / "docs" / "mavlink.md").read_text(encoding="utf-8")
    marker = "<!-- mission.yaml: tests/test_mavlink_mission_file.py loads this block -->\n```text\n"
    block = doc[doc.index(marker) + len(marker):].split("```", 1)[0]
    m = loads_mission(block)
    assert m.parameters()["waypoints"] == [(20.0, 10.0), (20.0, 25.0)] and m.stand_off == 8.0
    assert m.parameters()["bottom_lock_required"] is False


def test_a_mission_file_and_a_scenario_seed_the_same_parameters_with_the_same_defaults(tmp_path):
    """One table for both (`backends.sim.scenario.mission_parameters`): a mission file that names no
    bottom-lock rule gets the scenario's `auto` (issue 24: deep water must not abort a healthy
    mission) and the ship's footprint radius, as a scenario does."""
    from bt_interp.backends.sim import load_scenario
    params = load_mission(write(tmp_path, GOOD)).parameters()
    seeded = load_scenario("nominal").mission_parameters()
    assert params["bottom_lock_required"] == seeded["bottom_lock_required"] == "auto"
    assert params["ship_radius"] == seeded["ship_radius"] == 25.0
    assert set(params) == set(seeded)
    assert loads_mission(GOOD + "bottom_lock_required: auto\n").parameters()["bottom_lock_required"] == "auto"
