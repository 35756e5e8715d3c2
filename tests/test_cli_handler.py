"""One top-level handler turns whatever any `btrun` command raises into a message and an exit
code (`cli._handled`, run by the group for every subcommand): no command carries its own."""

from __future__ import annotations

import errno

import click
import pytest
from click.testing import CliRunner

from bt_interp import cli
from bt_interp.cli import main
from bt_interp.core.errors import LoadError, PortReadError
from bt_interp.core.model import SourceLoc


@pytest.fixture
def raising(monkeypatch):
    """A throwaway subcommand `btrun boom` that raises what the test gives it."""
    box: dict = {}

    @click.command("boom")
    def boom():
        raise box["exc"]

    monkeypatch.setitem(main.commands, "boom", boom)

    def run(exc, env=None):
        box["exc"] = exc
        return CliRunner().invoke(main, ["boom"], env=env or {"BTRUN_DEBUG": ""})
    return run


@pytest.mark.parametrize("exc,code,text", [
    (LoadError("no such tree", SourceLoc("t.xml", 3, 5), hint="check the ID"), 2,
     "t.xml:3:5: error: no such tree\n  hint: check the ID\n"),
    (PortReadError("input port 'msec' of node 'T/Sleep' ...", SourceLoc("t.xml", 4, 7)), 3,
     "t.xml:4:7: error: input port 'msec' of node 'T/Sleep' ...\n"),
    (KeyboardInterrupt(), 130, "interrupted\n"),
    (BrokenPipeError(), 141, "\n"),
    (FileNotFoundError(errno.ENOENT, "No such file or directory", "gone.xml"), 2,
     "error: gone.xml: No such file or directory\n"),
    (ValueError("oops"), 70, "internal error: ValueError: oops\n"
     "  hint: this is a bug in bt_interp; rerun with BTRUN_DEBUG=1 for the traceback\n"),
])
def test_one_handler_for_any_command(raising, exc, code, text):
    r = raising(exc)
    assert (r.exit_code, r.output) == (code, text)


def test_usage_errors_stay_clicks(raising):
    r = raising(click.UsageError("give a file"))
    assert r.exit_code == 2 and "Error: give a file" in r.output and "internal error" not in r.output


def test_btrun_debug_lets_the_traceback_through(raising):
    r = raising(ValueError("oops"), env={"BTRUN_DEBUG": "1"})
    assert isinstance(r.exception, ValueError) and "internal error" not in r.output


@pytest.mark.parametrize("args,target", [
    (["nodes"], "bt_interp.run.runner.make_registry"),
    (["validate", "trees/auv_mission.xml"], "bt_interp.run.runner.make_registry"),
    (["trees/auv_mission.xml", "--ticks", "1"], "bt_interp.run.runner.make_registry"),
    (["draw", "trees/auv_mission.xml", "-o", "{tmp}/x.svg"], "bt_interp.render.draw.draw_file"),
    (["campaign", "trees/auv_mission.xml", "--plan", "campaigns/faults.yaml", "-o", "{tmp}/out"],
     "bt_interp.campaign.run_campaign"),
    (["show", "trees/auv_mission.xml"], "bt_interp.render.outline.outline"),
])
def test_a_bug_inside_a_real_command_is_exit_70_not_a_traceback(monkeypatch, tmp_path, args, target):
    """Each command (none has a wrapper of its own) reaches the same handler."""
    def broken(*a, **kw):
        raise RuntimeError("exploded")
    monkeypatch.setattr(target, broken)
    r = CliRunner().invoke(main, [a.format(tmp=tmp_path) for a in args], env={"BTRUN_DEBUG": ""})
    assert r.exit_code == 70, r.output
    assert "internal error: RuntimeError: exploded" in r.output and "Traceback" not in r.output
    assert list(tmp_path.iterdir()) == []


def test_no_command_has_a_handler_of_its_own():
    assert not hasattr(cli, "_guard")
    for name, cmd in main.commands.items():
        assert not hasattr(cmd.callback, "__wrapped__"), name
