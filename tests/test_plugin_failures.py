"""Plugin failures are contained at the node: whatever a plugin raises or returns, the node fails,
the fallback takes over, the error is reported once with the node and its file location, and
`--strict` turns it into exit code 3.  Registration refuses what would fail later."""

from __future__ import annotations

import enum
import json
import textwrap

import pytest
from click.testing import CliRunner

from bt_interp import ManualClock, Output, Registry, Status, loads
from bt_interp.cli import main
from bt_interp.core.errors import NodeExecutionError, RegistrationError, shown_path
from bt_interp.core.interrupts import handle_signals

PLUGIN = '''
import sys

class Fatal(BaseException):
    pass

class BadStr(Exception):
    def __str__(self):
        raise ValueError("no text for you")

def register(reg):
    @reg.condition("Hazard")
    def hazard(mode: str):
        if mode == "base":
            raise Fatal("deep trouble")
        if mode == "badstr":
            raise BadStr()
        if mode == "exit":
            sys.exit(5)
        if mode == "kbd":
            raise KeyboardInterrupt("not the user")
        if mode == "one":
            return 1
        if mode == "zero":
            return 0
        if mode == "float":
            return 1.0
        if mode == "text":
            return "SUCCESS"
        return True

    @reg.action("GenHazard")
    def gen_hazard(mode: str):
        yield
        if mode == "exit":
            sys.exit(7)
        if mode == "one":
            return 1
        raise Fatal("in a generator")
'''

TREE = '''<root BTCPP_format="4" main_tree_to_execute="T">
  <BehaviorTree ID="T">
    <Fallback name="guard">
      <{node} mode="{mode}"/>
      <Script code="fallback_ran := true"/>
    </Fallback>
  </BehaviorTree>
</root>
'''

def at(plugin_file: str, source: str, func: str = "hazard") -> str:
    """The plugin frame a raised exception's message ends with (issue 28 item 7): file, line,
    function and source line of the statement that raised."""
    line = PLUGIN.splitlines().index(" " * 12 + source) + 1
    return f", at {shown_path(plugin_file)}:{line} in {func}(): {source}"


#: what raised, by mode, for the plugin frame in the message
RAISED_AT = {"base": 'raise Fatal("deep trouble")', "badstr": "raise BadStr()", "exit": "sys.exit(5)",
             "kbd": 'raise KeyboardInterrupt("not the user")'}

MESSAGES = {
    "base": "raised Fatal: deep trouble",
    "badstr": "raised BadStr: <unprintable BadStr: its __str__ raised ValueError>",
    "exit": "raised SystemExit: 5",
    "kbd": "raised KeyboardInterrupt: not the user",
    "one": "returned 1; a condition must return a bool or Status.SUCCESS/FAILURE",
    "zero": "returned 0; a condition must return a bool or Status.SUCCESS/FAILURE",
    "float": "returned 1.0; a condition must return a bool or Status.SUCCESS/FAILURE",
    "text": "returned 'SUCCESS'; a condition must return a bool or Status.SUCCESS/FAILURE",
}


@pytest.fixture
def plugin(tmp_path):
    p = tmp_path / "hazards.py"
    p.write_text(PLUGIN)
    return str(p)


def write_tree(tmp_path, mode, node="Hazard"):
    t = tmp_path / f"tree_{node}_{mode}.xml"
    t.write_text(TREE.format(node=node, mode=mode))
    return str(t)


def assert_complete_trace(path) -> list[dict]:
    """The trace is complete JSON Lines: every line parses, the first is the run, the last the summary."""
    lines = open(path, encoding="utf-8").read().splitlines()
    recs = [json.loads(line) for line in lines]
    assert recs and recs[0]["type"] == "run" and recs[-1]["type"] == "summary", recs[-1:]
    return recs


@pytest.mark.parametrize("mode", list(MESSAGES))
def test_every_plugin_failure_is_a_failure_at_the_node_and_the_fallback_runs(plugin, mode):
    reg = Registry()
    reg.load_plugin(plugin)
    tree = loads(TREE.format(node="Hazard", mode=mode), registry=reg, clock=ManualClock())
    seen = []
    tree.add_error_listener(seen.append)
    with handle_signals():                  # as under btrun / run_file: Ctrl-C is bt_interp's to see
        for _ in range(3):                  # the first tick is generic, later ones the fast path
            assert tree.tick() is Status.SUCCESS
            assert tree.blackboard["fallback_ran"] is True
    assert len(seen) == 1                   # reported once
    err = seen[0]
    assert err.message == f"node 'T/Hazard' {MESSAGES[mode]}" + (at(plugin, RAISED_AT[mode]) if mode in RAISED_AT else "")
    assert (err.loc.line, err.loc.col) == (4, 7)
    assert tree.plugin_errors["T/Hazard"].count == 3


def test_bare_api_with_pythons_own_sigint_handler_lets_keyboard_interrupt_through(plugin):
    import signal
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    reg = Registry()
    reg.load_plugin(plugin)
    tree = loads(TREE.format(node="Hazard", mode="kbd"), registry=reg, clock=ManualClock())
    with pytest.raises(KeyboardInterrupt):  # it may be the user's Ctrl-C: a program's own loop decides
        tree.tick()


@pytest.mark.parametrize("mode,message", [("base", "raised Fatal: in a generator"),
                                          ("exit", "raised SystemExit: 7"),
                                          ("one", "returned 1")])
def test_generator_action_failures_are_contained(plugin, mode, message):
    reg = Registry()
    reg.load_plugin(plugin)
    tree = loads(TREE.format(node="GenHazard", mode=mode), registry=reg, clock=ManualClock())
    seen = []
    tree.add_error_listener(seen.append)
    assert tree.tick() is Status.RUNNING
    assert tree.tick() is Status.SUCCESS and tree.blackboard["fallback_ran"] is True
    assert len(seen) == 1 and message in seen[0].message


def test_strict_mode_raises_the_wrapped_error_with_a_strict_hint(plugin):
    reg = Registry()
    reg.load_plugin(plugin)
    tree = loads(TREE.format(node="Hazard", mode="exit"), registry=reg, clock=ManualClock(), strict=True)
    with pytest.raises(NodeExecutionError) as ei:
        tree.tick()
    assert ei.value.message == "node 'T/Hazard' raised SystemExit: 5" + at(plugin, "sys.exit(5)")
    assert "run with --strict" not in ei.value.hint and ei.value.hint.startswith("--strict stops the run")


@pytest.mark.parametrize("mode", ["base", "badstr", "exit", "kbd", "one"])
def test_cli_reports_each_plugin_error_once_with_location_and_the_run_goes_on(tmp_path, plugin, mode):
    tree = write_tree(tmp_path, mode)
    trace = tmp_path / "t.jsonl"
    r = CliRunner().invoke(main, [tree, "--plugin", plugin, "--no-default-plugins", "--ticks", "3",
                                  "--trace", str(trace), "--rate", "1000"])
    out = r.output
    assert "Traceback" not in out and "internal error" not in out
    assert out.count(f"{tree}:4:7: error: node 'T/Hazard' ") == 1, out
    assert MESSAGES[mode] in out
    assert ("hint: return True/False or Status.SUCCESS/Status.FAILURE" if mode == "one" else
            "hint: the node returned FAILURE; run with --strict to stop on plugin errors") in out
    assert "outcome: tree returned SUCCESS" in out and r.exit_code == 0      # the fallback made the root succeed
    recs = assert_complete_trace(trace)
    assert recs[-1]["outcome"] == "tree returned SUCCESS" and recs[-1]["plugin_errors"][0]["count"] == 1
    assert "signal" not in recs[-1]


@pytest.mark.parametrize("mode", ["base", "badstr", "exit", "kbd", "float"])
def test_cli_strict_exits_3_with_the_message_and_a_strict_hint(tmp_path, plugin, mode):
    tree = write_tree(tmp_path, mode)
    trace = tmp_path / "t.jsonl"
    r = CliRunner().invoke(main, [tree, "--plugin", plugin, "--no-default-plugins", "--strict", "--ticks", "3",
                                  "--trace", str(trace)])
    assert r.exit_code == 3, r.output
    assert f"{tree}:4:7: error: node 'T/Hazard' " in r.output and MESSAGES[mode] in r.output
    assert "run with --strict" not in r.output and "hint: --strict stops the run" in r.output
    recs = assert_complete_trace(trace)
    assert recs[-1]["outcome"] == "plugin error (strict)" and MESSAGES[mode].split(":")[0] in recs[-1]["error"]


def test_keyboard_interrupt_from_a_plugin_fails_no_plugin_error_in_a_campaign(tmp_path, plugin):
    from pathlib import Path

    from bt_interp.campaign import run_campaign
    data = Path(__file__).parent / "data" / "campaign"
    kbd = tmp_path / "kbd.py"
    kbd.write_text("def register(reg):\n    @reg.condition('UserlessInterrupt')\n"
                   "    def u(vehicle):\n        if vehicle.leak:\n            raise KeyboardInterrupt()\n"
                   "        return True\n")
    tree = tmp_path / "kbd.xml"
    tree.write_text((data / "mini_mission.xml").read_text().replace(
        '<ReactiveSequence name="root">', '<ReactiveSequence name="root">\n<UserlessInterrupt/>', 1))
    plan = tmp_path / "plan.yaml"
    plan.write_text((data / "mini_plan.yaml").read_text().replace("base: mini.yaml", f"base: {data / 'mini.yaml'}")
                    .replace("kinds: [none, leak, prop_stuck]", "kinds: [leak]"))
    res = run_campaign(str(tree), str(plan), out=str(tmp_path / "out"), plugins=(str(data / "mini_auv.py"),
                       str(kbd)), default_plugins=False, report=False, include_roots=(str(data),))
    assert res.total == 2 and res.failed == 2
    for row in res.rows:
        assert row["status"] == "ok" and row["outcome"] != "interrupted"
        assert row["prop.no_plugin_error"] == "fail" and "raised KeyboardInterrupt" in row["reason"]


def test_sys_exit_at_import_is_a_located_load_error(tmp_path):
    p = tmp_path / "exits.py"
    p.write_text("import sys\n\nsys.exit(5)\n")
    with pytest.raises(RegistrationError) as ei:
        Registry().load_plugin(str(p))
    assert ei.value.message == f"plugin '{p}' failed while importing: SystemExit: 5"
    assert (ei.value.loc.file, ei.value.loc.line) == (str(p), 3)
    r = CliRunner().invoke(main, ["validate", "trees/auv_mission.xml", "--plugin", str(p)])
    assert r.exit_code == 2 and "failed while importing: SystemExit: 5" in r.output and "Traceback" not in r.output


def test_load_plugin_is_all_or_nothing(tmp_path):
    p = tmp_path / "half.py"
    p.write_text(textwrap.dedent("""
        def register(reg):
            @reg.condition("FirstHalf")
            def first():
                return True
            raise RuntimeError("midway")
    """))
    reg = Registry()
    n = len(reg)
    with pytest.raises(RegistrationError, match="failed while register\\(\\): RuntimeError: midway"):
        reg.load_plugin(str(p))
    assert "FirstHalf" not in reg and len(reg) == n and reg.plugins_loaded == []
    p.write_text(p.read_text().replace('raise RuntimeError("midway")', 'reg.register_action("Bad-Id", first)'))
    with pytest.raises(RegistrationError, match="invalid node ID 'Bad-Id'"):
        Registry().load_plugin(str(p))


@pytest.mark.parametrize("name", ["a-b", "a.b", "ns:Node", "_private", "Ünïcode"])
def test_ids_are_letters_digits_and_underscores_as_the_message_says(name):
    with pytest.raises(RegistrationError) as ei:
        Registry().register_action(name, lambda: True)
    assert ei.value.message == (f"invalid node ID {name!r}: use letters, digits and '_' (starting with a letter), "
                                "as BT.CPP does")


def test_good_ids_still_register():
    reg = Registry()
    for name in ("A", "GoTo2", "go_to_depth", "X_1_y"):
        reg.register_action(name, lambda: True)
        assert name in reg


def dict_port(pose: dict):
    return True


def set_port(tags: set[str]):
    return True


def list_of_lists(path: list[list[float]]):
    return True


def optional_int(depth: "int | None" = None):
    return True


@pytest.mark.parametrize("fn,port,why", [
    (dict_port, "pose", "'dict' is not a type a port value converts to"),
    (set_port, "tags", "'set[str]' is not a type a port value converts to"),
    (list_of_lists, "path", "a port holds a flat ';'-separated list, not a list of lists"),
    (optional_int, "depth", "'int | None' is not a type a port value converts to"),
])
def test_port_annotations_are_checked_at_registration(fn, port, why):
    with pytest.raises(RegistrationError) as ei:
        Registry().register_action("Node", fn)
    assert ei.value.message.endswith(f"port '{port}': {why}"), ei.value.message
    assert ei.value.loc.file == __file__ and ei.value.loc.line == fn.__code__.co_firstlineno
    assert "annotate with int, float, bool, str, list[T], an Enum" in ei.value.hint


class Mode(enum.Enum):
    A = 1


class Pose:
    def __init__(self, text):
        self.text = text


def test_unresolvable_annotation_is_refused_not_taken_as_any():
    class Local:
        pass

    def uses_local(p: Local):
        return True

    with pytest.raises(RegistrationError) as ei:
        Registry().register_action("Node", uses_local)
    assert "port 'p': its annotation 'Local' names nothing the plugin's module defines" in ei.value.message


def test_supported_annotations_still_register():
    def ok(a: int, b: float, c: bool, d: str, e: list[float], f: Mode, g: Pose, h, out: Output[dict],
           t: tuple[int, ...] = (1,)):
        return True

    reg = Registry()
    reg.register_action("Ok", ok)
    assert set(reg["Ok"].ports) == {"a", "b", "c", "d", "e", "f", "g", "h", "out", "t"}


def test_a_property_that_raises_anything_or_returns_a_non_verdict_fails_the_run():
    from bt_interp.campaign.properties import RunRecord, check
    rec = RunRecord(params={}, seed=1, scenario={}, outcome="mission finalised", sim_time=1.0, ticks=1)

    class Odd(BaseException):
        def __str__(self):
            raise RuntimeError("unprintable")

    def exits(run):
        raise SystemExit(4)

    def odd(run):
        raise Odd()

    def one(run):
        return 1

    def text(run):
        return ("yes", "it looked fine")

    props = {"exits": exits, "odd": odd, "one": one, "text": text, "fine": lambda run: (True, "ok")}
    out = check(rec, [(n, {}) for n in props], props)
    assert out == {
        "exits": ("fail", "property raised SystemExit: 4"),
        "odd": ("fail", "property raised Odd: <unprintable Odd: its __str__ raised RuntimeError>"),
        "one": ("fail", "property returned 1; a property returns True, False, None or (verdict, reason)"),
        "text": ("fail", "property returned 'yes'; a property returns True, False, None or (verdict, reason)"),
        "fine": ("pass", "ok"),
    }


def test_a_users_node_class_that_raises_is_a_plugin_error_at_the_node():
    from bt_interp.nodes import Node

    class Flaky(Node):
        ID = "Flaky"
        KIND = "Action"
        CHILDREN = (0, 0)

        def tick(self):
            raise SystemExit("class-level trouble")

    reg = Registry()
    reg.register_class(Flaky)
    tree = loads(TREE.format(node="Flaky", mode="x").replace(' mode="x"', ""), registry=reg, clock=ManualClock())
    seen = []
    tree.add_error_listener(seen.append)
    with handle_signals():
        for _ in range(3):
            assert tree.tick() is Status.SUCCESS and tree.blackboard["fallback_ran"] is True
    line = open(__file__, encoding="utf-8").read().splitlines().index(' ' * 12 + 'raise SystemExit("class-level trouble")') + 1
    assert [e.message for e in seen] == ["node 'T/Flaky' raised SystemExit: class-level trouble, at "
                                         f"{shown_path(__file__)}:{line} in tick(): "
                                         'raise SystemExit("class-level trouble")']
    assert tree.plugin_errors["T/Flaky"].count == 3
    strict = loads(TREE.format(node="Flaky", mode="x").replace(' mode="x"', ""), registry=reg, clock=ManualClock(),
                   strict=True)
    with pytest.raises(NodeExecutionError, match="raised SystemExit: class-level trouble"):
        strict.tick()
