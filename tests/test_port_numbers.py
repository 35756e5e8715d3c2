"""Port values and script numbers convert exactly as BT.CPP 4.8 converts them (issue 25).

`num_cycles="１０"` (fullwidth digits), Arabic-Indic digits, `" 10 "`, `"+5"` validated clean and
ran; BT.CPP refuses each.  Each value here is judged by bt_interp (`btrun validate`, `btrun run`)
and, where behaviortreepy is installed, by BehaviorTree.CPP itself: the verdicts must agree.
"""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from bt_interp.cli import main
from bt_interp.nodes.ports import ConversionError, convert

INTS = ["10", "１０", "١٠", "٣", "۳", " 10 ", " 10", "10 ", "\t5", "5\n", "+5", "-5", "0x10", "010", "10abc", "1e1",
        "10.0", "", "-", "- 5", "2147483647", "2147483648", "-2147483648", "-2147483649", "9" * 5000, "0b1"]
BOOLS = ["true", "True", "TRUE", "1", "0", "false", "False", "FALSE", " true", "true ", "yes", "tRue", "１", "2", ""]


def tree(decorator: str) -> str:
    return f'<root BTCPP_format="4" main_tree_to_execute="M"><BehaviorTree ID="M">{decorator}</BehaviorTree></root>\n'


def int_tree(v: str) -> str:
    return tree(f'<RetryUntilSuccessful num_attempts="{v}"><AlwaysSuccess/></RetryUntilSuccessful>')


def bool_tree(v: str) -> str:
    return tree(f'<RunOnce then_skip="{v}"><AlwaysSuccess/></RunOnce>')


def btcpp_accepts(xml: str) -> bool:
    bt = pytest.importorskip("behaviortreepy")
    try:
        bt.BehaviorTreeFactory().create_tree_from_text(xml)
    except Exception:  # noqa: BLE001 - any refusal
        return False
    return True


def ours_accept(tmp_path, xml: str) -> tuple[bool, str]:
    f = tmp_path / "t.xml"
    f.write_text(xml, encoding="utf-8")
    r = CliRunner().invoke(main, ["validate", "--no-config", "--no-default-plugins", str(f)])
    assert r.exit_code in (0, 1), r.output
    return r.exit_code == 0, r.output


@pytest.mark.parametrize("value", INTS, ids=[repr(v[:12]) for v in INTS])
def test_int_ports_agree_with_btcpp(tmp_path, value):
    xml = int_tree(value.replace("\n", "&#10;").replace("\t", "&#9;"))
    ok, out = ours_accept(tmp_path, xml)
    assert ok == btcpp_accepts(xml), out


@pytest.mark.parametrize("value", BOOLS, ids=[repr(v) for v in BOOLS])
def test_bool_ports_agree_with_btcpp(tmp_path, value):
    xml = bool_tree(value)
    ok, out = ours_accept(tmp_path, xml)
    assert ok == btcpp_accepts(xml), out


@pytest.mark.parametrize("value,message", [
    ("１０", "port 'num_cycles' of node 'Repeat': '１０' is not an integer (BT.CPP reads ASCII digits 0-9 only) "
            "(expected int)"),
    ("١٠", "port 'num_cycles' of node 'Repeat': '١٠' is not an integer (BT.CPP reads ASCII digits 0-9 only) "
          "(expected int)"),
    (" 10 ", "port 'num_cycles' of node 'Repeat': ' 10 ' is not an integer (BT.CPP allows no blank before it) "
             "(expected int)"),
    ("+5", "port 'num_cycles' of node 'Repeat': '+5' is not an integer (BT.CPP allows no '+' sign) (expected int)"),
    ("9999999999", "port 'num_cycles' of node 'Repeat': '9999999999' is out of the range of an int "
                   "(-2147483648 to 2147483647) (expected int)"),
    ("9" * 5000, "port 'num_cycles' of node 'Repeat': '" + "9" * 37 + "...' is out of the range of an int "
                 "(-2147483648 to 2147483647) (expected int)"),
])
def test_refused_numbers_are_located_errors_for_validate_and_run(tmp_path, value, message):
    f = tmp_path / "t.xml"
    f.write_text(tree(f'<Repeat num_cycles="{value}"><AlwaysSuccess/></Repeat>'), encoding="utf-8")
    r = CliRunner().invoke(main, ["validate", "--no-config", str(f)])
    assert r.exit_code == 1
    assert r.stdout.startswith(f"{f}:1:90: error: {message}\n"), r.stdout
    r = CliRunner().invoke(main, ["run", "--no-default-plugins", str(f)])
    assert r.exit_code == 2 and message in r.stderr, r.output


def test_what_btcpp_reads_as_a_prefix_runs_as_there_and_is_a_warning(tmp_path):
    """BT.CPP's from_chars reads '10abc' as 10 and '0x10' as 0: so does bt_interp, and validate warns."""
    assert convert("10abc", int) == 10 and convert("0x10", int) == 0 and convert("10 ", int) == 10
    f = tmp_path / "t.xml"
    f.write_text(tree('<Repeat num_cycles="0x10"><AlwaysSuccess/></Repeat>'), encoding="utf-8")
    r = CliRunner().invoke(main, ["validate", "--no-config", str(f)])
    assert r.exit_code == 0
    assert f"{f}:1:90: warning: port 'num_cycles' of node 'Repeat': BT.CPP reads '0x10' as 0 and ignores the rest " \
           "('x10')" in r.stdout
    assert CliRunner().invoke(main, ["validate", "--no-config", "-W", str(f)]).exit_code == 1
    f.write_text(tree('<Repeat num_cycles="10 "><AlwaysSuccess/></Repeat>'), encoding="utf-8")
    r = CliRunner().invoke(main, ["validate", "--no-config", str(f)])
    assert r.stdout.endswith("1 clean, 0 error(s), 0 warning(s)\n")


@pytest.mark.parametrize("value,expected", [("1.5", 1.5), (" 1.5", 1.5), ("+5", 5.0), ("2.5abc", 2.5), ("0x1p4", 16.0),
                                            ("1e3", 1000.0)])
def test_doubles_are_strtod(value, expected):
    assert convert(value, float) == expected


@pytest.mark.parametrize("value", ["１.５", "٣", "", "abc", "1e999", "9" * 5000])
def test_doubles_strtod_refuses(value):
    with pytest.raises(ConversionError):
        convert(value, float)


def test_vector_parts_convert_each_as_btcpp(tmp_path):
    assert convert("1;2;3", list[int]) == [1, 2, 3]
    with pytest.raises(ConversionError):
        convert("1; 2", list[int])          # from_chars on " 2"
    assert convert("1; 2.5", list[float]) == [1.0, 2.5]   # strtod skips the blank


@pytest.mark.parametrize("code,error", [
    ("x := １０", "unexpected character '１'"),
    ("x := ١٠", "unexpected character '١'"),
    ("x := +１", "expected digit"),
    ("x := 1" + "0" * 5000, "integer overflow"),
    ("x := +" + "9" * 5000, "integer overflow"),
    ("x := 9223372036854775808", "integer overflow"),
])
def test_script_numbers_are_ascii_and_bounded(tmp_path, code, error):
    f = tmp_path / "t.xml"
    f.write_text(tree(f'<Script code="{code}"/>'), encoding="utf-8")
    r = CliRunner().invoke(main, ["validate", "--no-config", str(f)])
    assert r.exit_code == 1, r.output
    assert f"{f}:1:" in r.stdout and error in r.stdout and "internal error" not in r.output
    r = CliRunner().invoke(main, ["run", "--no-default-plugins", str(f)])
    assert r.exit_code == 2 and error in r.stderr


def test_script_numbers_that_are_fine():
    from bt_interp.script import DictEnv, compile_script
    assert compile_script("x := " + "0" * 5000 + "7").run(DictEnv({})) == 7
    assert compile_script("x := 9223372036854775807").run(DictEnv({})) == 9223372036854775807
    assert compile_script("x := +5").run(DictEnv({})) == 5


@pytest.mark.parametrize("version", ["3", "5", '"3"', "4.1", "v4"])
def test_yaml_btcpp_format_other_than_4_is_an_error_as_in_xml(tmp_path, version):
    f = tmp_path / "t.yaml"
    f.write_text(f"btcpp_format: {version}\nmain_tree: M\ntrees:\n  M:\n    AlwaysSuccess: {{}}\n", encoding="utf-8")
    r = CliRunner().invoke(main, ["validate", "--no-config", str(f)])
    shown = version.strip('"')
    assert r.exit_code == 1
    assert r.stdout.startswith(f"{f}:1:15: error: "), r.stdout
    if shown in ("3", "5"):
        assert r.stdout.startswith(f"{f}:1:15: error: btcpp_format: {shown}: this is not a BT.CPP v4 file"), r.stdout
    # the source and what `convert` writes from it get the same verdict (it said clean, then the XML failed)
    if shown in ("3", "5"):
        r = CliRunner().invoke(main, ["convert", str(f), "-o", str(tmp_path / "t.xml")])
        assert r.exit_code == 0, r.output
        r = CliRunner().invoke(main, ["validate", "--no-config", str(tmp_path / "t.xml")])
        assert r.exit_code == 1 and f'BTCPP_format="{shown}": this is not a BT.CPP v4 file' in r.stdout
    x = tmp_path / "x.xml"
    x.write_text(f'<root BTCPP_format="{shown}" main_tree_to_execute="M"><BehaviorTree ID="M"><AlwaysSuccess/>'
                 "</BehaviorTree></root>\n", encoding="utf-8")
    assert CliRunner().invoke(main, ["validate", "--no-config", str(x)]).exit_code == 1


def test_yaml_btcpp_format_4_in_either_spelling_is_fine(tmp_path):
    for version in ("4", '"4"'):
        f = tmp_path / "t.yaml"
        f.write_text(f"btcpp_format: {version}\nmain_tree: M\ntrees:\n  M:\n    AlwaysSuccess: {{}}\n", encoding="utf-8")
        assert CliRunner().invoke(main, ["validate", "--no-config", str(f)]).exit_code == 0


# ---- integers over Python's 4,300-digit int-str limit: located errors, never exit 70 ----------
HUGE = "9" * 5000


@pytest.mark.parametrize("name,text,where", [
    ("btrun.toml", f"exclude = []\nwarnings_as_errors = {HUGE}\n", "btrun.toml:2:22"),
    ("pyproject.toml", f"[tool.btrun]\nexclude = [{HUGE}]\n", "pyproject.toml:2:12"),
    ("pyproject.toml", f"[tool.btrun]\nexclude = [-{HUGE}_1]\n", "pyproject.toml:2:13"),
])
def test_a_huge_integer_in_the_settings_is_a_located_error(tmp_path, monkeypatch, name, text, where):
    monkeypatch.chdir(tmp_path)
    (tmp_path / name).write_text(text, encoding="utf-8")
    (tmp_path / "t.xml").write_text(tree("<AlwaysSuccess/>"), encoding="utf-8")
    r = CliRunner().invoke(main, ["validate", "t.xml"])
    assert r.exit_code == 2, r.output
    assert f"{tmp_path}/{where}: error: a number of 5,00" in r.stderr and "internal error" not in r.output


def _with_huge_seed(src, dst, key="seed"):
    lines = src.read_text(encoding="utf-8").splitlines()
    (i,) = [n for n, line in enumerate(lines) if line.startswith(f"{key}:")][:1]
    lines[i] = f"{key}: {HUGE}"
    dst.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return i + 1


def test_a_huge_integer_in_a_scenario_or_a_plan_is_a_located_error(tmp_path, monkeypatch):
    from pathlib import Path
    repo = Path(__file__).resolve().parent.parent
    monkeypatch.chdir(tmp_path)
    line = _with_huge_seed(repo / "scenarios" / "nominal.yaml", tmp_path / "big.yaml")
    r = CliRunner().invoke(main, ["run", "--no-default-plugins", "--plugin", str(repo / "plugins" / "auv.py"),
                                  str(repo / "trees" / "auv_mission.xml"), "--sim", "--scenario", "big.yaml"])
    assert r.exit_code == 2, r.output
    assert r.stderr.startswith(f"big.yaml:{line}:7: error: a number of 5,000 digits: integers are limited to "
                               "4,300 digits\n"), r.stderr
    line = _with_huge_seed(repo / "campaigns" / "faults.yaml", tmp_path / "plan.yaml")
    r = CliRunner().invoke(main, ["campaign", "--no-default-plugins", "--plugin", str(repo / "plugins" / "auv.py"),
                                  str(repo / "trees" / "auv_mission.xml"), "--plan", "plan.yaml", "-o", "out"])
    assert r.exit_code == 2, r.output
    assert f"plan.yaml:{line}:7: error: a number of 5,000 digits" in r.stderr, r.stderr


def test_a_huge_integer_in_a_yaml_tree_is_a_port_error(tmp_path):
    f = tmp_path / "t.yaml"
    f.write_text(f"btcpp_format: 4\nmain_tree: M\ntrees:\n  M:\n    Repeat:\n      num_cycles: {HUGE}\n"
                 "      children: [AlwaysSuccess: {}]\n", encoding="utf-8")
    r = CliRunner().invoke(main, ["validate", "--no-config", str(f)])
    assert r.exit_code == 1 and f"{f}:6:19: error: port 'num_cycles' of node 'Repeat': '999" in r.stdout
