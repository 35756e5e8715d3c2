"""Scenario files: every shipped one loads; schema and semantic errors point at file:line:col."""

from __future__ import annotations

import textwrap

import pytest

from bt_interp.backends.sim import (FAULT_KINDS, Simulator, lawnmower, load_scenario, loads_scenario,
                                    scenario_from_dict, shipped_scenarios)
from bt_interp.core.errors import LoadError

GOOD = """\
name: tiny
seed: 2
world:
  ship: {x: 0, y: 0, stand_off: 40}
  bathymetry:
    depth: 30
mission:
  target_depth: 8
  survey:
    waypoints: [[100, 0], [100, 50]]
faults:
  - kind: leak
    at: 100
"""


def write(tmp_path, text: str, name="s.yaml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def load_error(tmp_path, text: str) -> LoadError:
    with pytest.raises(LoadError) as e:
        load_scenario(write(tmp_path, text))
    return e.value


def line_col(text: str, needle: str) -> tuple[int, int]:
    for i, line in enumerate(textwrap.dedent(text).splitlines(), 1):
        if needle in line:
            return i, line.index(needle) + 1
    raise AssertionError(needle)


# ---------------------------------------------------------------------------------
# shipped scenarios
# ---------------------------------------------------------------------------------

def test_the_required_scenarios_are_shipped():
    names = set(shipped_scenarios())
    assert {"nominal", "leak", "replan"} <= names
    fault_files = {n[len("fault_"):] for n in names if n.startswith("fault_")}
    assert fault_files == set(FAULT_KINDS)   # one per fault kind


@pytest.mark.parametrize("name", shipped_scenarios())
def test_every_shipped_scenario_loads_and_builds(name):
    sc = load_scenario(name)
    assert sc.name == name
    sim = Simulator(sc)
    params = sim.vehicle.mission
    assert params["waypoints"] and params["max_depth"] > 0
    assert ("target_depth" in params) != ("target_altitude" in params)
    sim.step(10.0)
    assert sim.time == pytest.approx(10.0)
    if name.startswith("fault_"):
        # the named fault first; a fault of the abort itself comes with a fault that calls for one
        kinds = [f["kind"] for f in sc.data["faults"]]
        assert kinds[0] == name[len("fault_"):]
        assert kinds[1:] == ([] if kinds[0] != "drop_weight_stuck" else ["leak"])


def test_leak_scenario_is_the_papers_second_example():
    leak = load_scenario("leak").data["faults"]
    assert leak == [{"kind": "leak", "when": {"waypoint_reached": 2}, "delay": 30,
                     "clears_when": {"depth_lt": 5}}]


def test_nominal_has_go_continue_and_a_waypoint_update():
    sc = load_scenario("nominal")
    kinds = [m["kind"] for m in sc.data["messages"]]
    assert kinds == ["go", "continue", "waypoints"]
    assert sc.data.get("faults", []) == []


def test_lookup_by_path_and_unknown_name(tmp_path):
    p = write(tmp_path, GOOD)
    assert load_scenario(str(p)).name == "tiny"
    with pytest.raises(LoadError) as e:
        load_scenario("nominl")
    assert "unknown scenario 'nominl'" in str(e.value) and "did you mean 'nominal'" in e.value.hint
    with pytest.raises(LoadError) as e:
        load_scenario("missing/file.yaml")
    assert e.value.code == "file-not-found"


def test_lawnmower_pattern():
    assert lawnmower((0, 0), 100, 40, 20) == [(0, 0), (100, 0), (100, 20), (0, 20), (0, 40), (100, 40)]
    east = lawnmower((0, 0), 10, 10, 10, heading=1.5707963267948966)   # rows run east, step south
    assert [(round(x, 3), round(y, 3)) for x, y in east] == [(0, 0), (0, 10), (-10, 10), (-10, 0)]


def test_grid_path_is_relative_to_the_scenario(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "g.asc").write_text("ncols 2\nnrows 2\nxllcenter 0\nyllcenter 0\ncellsize 10\n"
                                            "5 6\n7 8\n")
    text = GOOD.replace("    depth: 30\n", "    grid: g.asc\n")
    sc = load_scenario(write(tmp_path / "sub", text))
    assert Simulator(sc).world.seabed(0, 0) == 7


# ---------------------------------------------------------------------------------
# errors, located
# ---------------------------------------------------------------------------------

def test_unknown_key_is_located_with_a_hint(tmp_path):
    text = GOOD.replace("target_depth: 8", "targt_depth: 8")
    err = load_error(tmp_path, text)
    d = err.diagnostics[0]
    assert d.message == "unknown key 'targt_depth' in mission"
    assert (d.loc.line, d.loc.col) == line_col(text, "targt_depth")
    assert d.hint.startswith("did you mean 'target_depth'")
    out = d.format()
    assert out.startswith(f"{d.loc.file}:{d.loc.line}:{d.loc.col}: error: unknown key")
    assert "    targt_depth: 8" in out and "\n      ^" in out


def test_wrong_type_is_located(tmp_path):
    text = GOOD.replace("stand_off: 40", "stand_off: far")
    d = load_error(tmp_path, text).diagnostics[0]
    assert d.message == "world.ship.stand_off must be a number, not 'far'"
    assert (d.loc.line, d.loc.col) == line_col(text, "far")


def test_unknown_fault_kind_suggests_the_right_one(tmp_path):
    text = GOOD.replace("kind: leak", "kind: leek")
    d = load_error(tmp_path, text).diagnostics[0]
    assert d.message.startswith("faults[0].kind: 'leek' is not one of leak, prop_stuck")
    assert d.hint == "did you mean 'leak'?"
    assert (d.loc.line, d.loc.col) == line_col(text, "leek")


def test_missing_required_key(tmp_path):
    text = GOOD.replace("  survey:\n    waypoints: [[100, 0], [100, 50]]\n", "")
    d = load_error(tmp_path, text).diagnostics[0]
    assert d.message == "mission is missing required key 'survey'"
    assert (d.loc.line, d.loc.col) == line_col(text, "mission:")


def test_out_of_range_value(tmp_path):
    text = GOOD.replace("at: 100", "at: -5")
    d = load_error(tmp_path, text).diagnostics[0]
    assert d.message == "faults[0].at must be >= 0, not -5"
    assert (d.loc.line, d.loc.col) == line_col(text, "-5")


def test_bad_point_in_a_condition(tmp_path):
    text = GOOD.replace("[100, 50]", "[100, 50, 3]")
    d = load_error(tmp_path, text).diagnostics[0]
    assert d.message.startswith("mission.survey.waypoints[1]:")
    assert d.loc.line == line_col(text, "[100, 50, 3]")[0]


def test_several_errors_reported_together(tmp_path):
    text = GOOD.replace("seed: 2", "seed: two").replace("kind: leak", "kind: leek")
    err = load_error(tmp_path, text)
    assert [d.loc.line for d in err.diagnostics] == [line_col(text, "two")[0], line_col(text, "leek")[0]]


def test_yaml_syntax_error_is_located(tmp_path):
    text = GOOD.replace("  target_depth: 8", "  target_depth: [8")
    d = load_error(tmp_path, text).diagnostics[0]
    assert d.code == "yaml-syntax" and d.message.startswith("invalid YAML")
    assert d.loc.file.endswith("s.yaml") and d.loc.line >= line_col(text, "[8")[0]


@pytest.mark.parametrize("change,message,needle", [
    (("target_depth: 8", "target_depth: 8\n  target_altitude: 4"),
     "give either target_depth or target_altitude, not both", "target_altitude"),
    (("    depth: 30", "    grid: nowhere.asc"), "bathymetry grid file 'nowhere.asc' not found", "nowhere.asc"),
    (("    at: 100", "    at: 100\n    turn_rate: 0.1"), "'turn_rate' is not a parameter of a leak fault",
     "turn_rate"),
    (("    at: 100", "    at: 100\n    when: {depth_gt: 3}"), "give either 'at' or 'when', not both", "when:"),
    (("    at: 100", "    when: {fault_active: leek}"), "unknown fault kind 'leek'", "leek"),
    (("    waypoints: [[100, 0], [100, 50]]",
      "    waypoints: [[100, 0]]\n    lawnmower: {origin: [0, 0], length: 10, width: 10, spacing: 5}"),
     "a survey needs exactly one of 'lawnmower' or 'waypoints'", "survey:"),
])
def test_semantic_errors_are_located(tmp_path, change, message, needle):
    text = GOOD.replace(*change)
    d = load_error(tmp_path, text).diagnostics[0]
    assert d.message == message
    assert d.loc.line == line_col(text, needle)[0]


def test_messages_rules(tmp_path):
    text = GOOD + "messages:\n  - kind: continue\n    at: 5\n    waypoints: [[1, 2]]\n"
    d = load_error(tmp_path, text).diagnostics[0]
    assert d.message == "only a 'waypoints' message carries waypoints (this one is 'continue')"
    text = GOOD + "messages:\n  - kind: waypoints\n    at: 5\n"
    d = load_error(tmp_path, text).diagnostics[0]
    assert d.message == "a waypoints message needs exactly one of 'waypoints' or 'survey'"
    assert d.loc.line == len(GOOD.splitlines()) + 2


def test_loads_scenario_from_text_shows_the_line():
    with pytest.raises(LoadError) as e:
        loads_scenario(GOOD.replace("seed: 2", "sead: 2"))
    out = e.value.format()
    assert out.splitlines()[0] == "<string>:2:1: error: unknown key 'sead' in <top level>"
    assert "    sead: 2" in out and "did you mean 'seed'?" in out


def test_scenario_from_dict_names_the_json_path():
    import yaml
    data = yaml.safe_load(GOOD)
    data["mission"]["waypoint_tolerance"] = "tight"
    with pytest.raises(LoadError) as e:
        scenario_from_dict(data)
    assert e.value.diagnostics[0].message == "mission.waypoint_tolerance must be a number, not 'tight'"
    data["mission"]["waypoint_tolerance"] = 2
    assert scenario_from_dict(data).mission_parameters()["waypoint_tolerance"] == 2.0
