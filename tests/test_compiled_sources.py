"""The generated tick code is readable where it matters (issue 26): every source is registered with
`linecache` under a name that says what it is, so a traceback through it shows its lines, and
`btrun show --compiled TREE` prints what a tree runs."""

from __future__ import annotations

import linecache
import os
import traceback

from click.testing import CliRunner

import bt_interp
from bt_interp import ManualClock
from bt_interp.engine import fastpath
from bt_interp.cli import main
from bt_interp.nodes.composite import SOURCES

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

XML = """<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <ReactiveSequence>
      <IsOk/>
      <Fallback>
        <IsNot/>
        <Boom/>
      </Fallback>
    </ReactiveSequence>
  </BehaviorTree>
</root>
"""

PLUGIN = """
import bt_interp
from bt_interp.nodes import LeafNode

def register(registry):
    registry.register_condition("IsOk", lambda: True)
    registry.register_condition("IsNot", lambda: False)

    class Boom(LeafNode):
        ID = "Boom"
        KIND = "Action"
        def _tick(self):
            return bt_interp.Status.SUCCESS
    registry.register_class(Boom)
"""


class _Bug(bt_interp.nodes.LeafNode):
    """A node whose own `execute_tick` raises (an engine bug's stand-in): nothing contains it."""

    ID = "Bug"

    def execute_tick(self):
        raise ZeroDivisionError("engine bug")


def test_a_traceback_through_generated_code_shows_its_lines():
    reg = bt_interp.Registry()
    reg.register_condition("IsOk", lambda: True)
    reg.register_condition("IsNot", lambda: False)
    reg.register_class(_Bug)
    tree = bt_interp.loads(XML.replace("<Boom/>", "<Bug/>"), registry=reg, clock=ManualClock())
    try:
        tree.tick()
    except ZeroDivisionError:
        pass
    try:
        tree.tick()  # specialised: the Fallback's code is generated inside the ReactiveSequence's
        raise AssertionError("the bug did not escape")
    except ZeroDivisionError:
        text = traceback.format_exc()
    frame = [line for line in text.splitlines() if "bt_interp.engine.fastpath ReactiveSequence" in line]
    assert frame, text
    name = frame[0].split('"')[1]
    assert name in SOURCES and name in linecache.cache
    # the line shown under the frame is the generated line that called the child
    shown = text.splitlines()[text.splitlines().index(frame[0]) + 1].strip()
    assert shown == "q1_cs = q1_t1()", text


def test_show_compiled_prints_every_source_a_tree_runs(tmp_path):
    (tmp_path / "t.xml").write_text(XML)
    (tmp_path / "p.py").write_text(PLUGIN)
    res = CliRunner().invoke(main, ["show", str(tmp_path / "t.xml"), "--compiled", "--plugin", str(tmp_path / "p.py"),
                                    "--no-default-plugins"])
    assert res.exit_code == 0, res.output
    headers = [line for line in res.output.splitlines() if line.startswith("# <")]
    # (the code a run with nothing listening runs: no change reported, `fastpath._unnoted`)
    assert headers == ["# <bt_interp.engine.fastpath ReactiveSequence over function, Fallback(function, call), "
                       "unobserved>: ticks Main"]
    name = headers[0][2:headers[0].index(">:") + 1]
    body = res.output.split(headers[0] + "\n", 1)[1]
    assert body.rstrip("\n") == SOURCES[name].rstrip("\n")
    assert "def make(node, c0, f0, c1, q1_c0, q1_f0, q1_c1, q1_t1):" in body


def test_show_compiled_of_the_auv_mission_names_one_function_per_compiled_node():
    res = CliRunner().invoke(main, ["show", os.path.join(REPO, "trees/auv_mission.xml"), "--compiled"])
    assert res.exit_code == 0, res.output
    headers = [line for line in res.output.splitlines() if line.startswith("# <")]
    assert headers and all(h.split(">: ticks ")[0][3:] and h[2:h.index(">:") + 1] in SOURCES for h in headers)
    tree = bt_interp.load(os.path.join(REPO, "trees/auv_mission.xml"),
                          registry=__import__("bt_interp.run.runner", fromlist=["x"]).make_registry())
    tree.specialise()
    assert len(headers) == len(fastpath.compiled_sources(tree.nodes))


def test_show_compiled_without_the_fast_path_says_so(tmp_path, monkeypatch):
    (tmp_path / "t.xml").write_text(XML.replace("<Boom/>", "<AlwaysSuccess/>"))
    monkeypatch.setattr(fastpath, "ENABLED", False)
    res = CliRunner().invoke(main, ["show", str(tmp_path / "t.xml"), "--compiled", "--no-default-plugins",
                                    "--plugin", str(tmp_path / "p.py")])
    assert res.exit_code != 0  # no plugin file: a clear error, not a traceback
    (tmp_path / "p.py").write_text(PLUGIN)
    res = CliRunner().invoke(main, ["show", str(tmp_path / "t.xml"), "--compiled", "--no-default-plugins",
                                    "--plugin", str(tmp_path / "p.py")])
    assert res.exit_code == 0, res.output
    assert res.output.startswith("# the fast path is off (BT_INTERP_NO_FASTPATH)")
    assert "# <bt_interp.engine.fastpath" not in res.output
