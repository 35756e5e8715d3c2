"""`btrun --live`: the terminal UI, seen as a user sees it.

btrun runs under a pseudo-terminal of a given size and its output is fed to `pyte`, a terminal
emulator, so every frame is read back as the characters on the screen. This needs no tmux and
no display: it runs the same on a developer's machine and on a fresh CI machine.
"""

from __future__ import annotations

import re
import subprocess

import pytest

pytest.importorskip("pyte")
pytest.importorskip("pty")
pytest.importorskip("rich")

from ptyterm import BTRUN, ROOT, Terminal  # noqa: E402 - after the skips: POSIX, pyte

from bt_interp.render.live import fit_lines, tree_lines  # noqa: E402

MISSION = str(ROOT / "trees" / "auv_mission.xml")


@pytest.fixture
def terminal():
    made = []

    def start(cols, rows, *args):
        t = Terminal(cols, rows, *args)
        made.append(t)
        return t

    yield start
    for t in made:
        t.close()


def tree_pane(screen: list[str]) -> list[str]:
    """The lines inside the tree panel (the top-left box)."""
    assert " tree " in screen[1], screen[1]
    out = []
    for line in screen[2:]:
        if line.startswith("╰"):
            break
        out.append(line.split("│")[1])
    return out


HEADER = re.compile(r"^tick (\d+)  t=(\S+)  (RUNNING|SUCCESS|FAILURE|IDLE)  (\S+)  ")


def tick_of(screen: list[str]) -> int:
    m = HEADER.match(screen[0])
    return int(m.group(1)) if m else -1


@pytest.mark.parametrize("cols,rows", [(120, 40), (80, 24)])
def test_every_frame_shows_header_running_path_and_safety_and_the_leak_abort(terminal, cols, rows):
    term = terminal(cols, rows, MISSION, "--sim", "--scenario", "leak", "--live")
    code = term.finish()
    assert code == 4  # aborted and surfaced: a safe abort, not a finalised mission
    frames = term.frames
    # redrawn in place at a bounded rate: a handful of frames for 6,347 ticks, not one per tick
    assert 5 <= len(frames) < 400
    for screen in frames:
        assert len(screen) == rows and all(len(line) == cols for line in screen)
        m = HEADER.match(screen[0])
        assert m, screen[0]
        body = "\n".join(screen[1:])
        assert "▸ Safety" in body
        phase = m.group(4)
        if m.group(3) == "RUNNING":
            # the running path: the running top-level branch is expanded and its running leaf shown
            assert f"⋯ ▸ {phase}" in body, (phase, body)
            pane = tree_pane(screen)
            assert pane[0].strip() == "⋯ → AUVMission"
            running = [line for line in pane if "⋯" in line]
            assert len(running) >= 3, body  # root, branch and at least one node below it
            assert any(line.strip().startswith("✔ ▸ Safety") or line.strip().startswith("⋯ ▸ Safety")
                       for line in pane)
        assert screen[-1].startswith("space pause  s step")
    # the abort is drawn as it happens: the Safety branch expanded, the abort sequence running,
    # the leak on the vehicle pane
    abort = [s for s in frames if " ABORT" in s[0]]
    assert abort, "no frame shows the abort"
    first = "\n".join(abort[0])
    assert "⋯ ▸ Safety" in first and "⋯ → AbortMission" in first
    assert re.search(r"leak\s+YES", first)
    assert re.search(r"weight\s+dropped", first)
    t_abort = HEADER.match(abort[0][0]).group(2)
    assert t_abort.startswith("9m51")  # the leak of scenarios/leak.yaml starts at 9m51s
    # after the screen: the last frame stays, then the summary
    assert "outcome: aborted and surfaced" in term.text()


def test_keys_pause_step_speed_and_quit(terminal):
    term = terminal(100, 30, MISSION, "--sim", "--live", "--realtime", "2")
    assert term.read_until(lambda t: HEADER.match(t.now()[0]))
    term.send(" ")
    assert term.read_until(lambda t: "  PAUSED" in t.now()[0])
    tick = tick_of(term.now())
    term.send("s")
    assert term.read_until(lambda t: tick_of(t.now()) == tick + 1)
    assert "PAUSED" in term.now()[0]  # a step leaves the run paused
    term.send("+")
    assert term.read_until(lambda t: "  4x (" in t.now()[0])
    assert tick_of(term.now()) == tick + 1
    term.send("q")
    code = term.finish()
    assert "outcome: interrupted" in term.text()
    assert code == 1


def test_not_a_terminal_falls_back_to_the_narrative():
    out = subprocess.run(BTRUN + [MISSION, "--sim", "--scenario", "leak", "--live"], cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 4                  # the leak: aborted and surfaced, a safe abort
    assert out.stderr.splitlines()[0] == "note: --live needs a terminal; narrating instead"
    assert "\x1b[" not in out.stdout
    assert re.search(r"^\s+\d+\.\s+9m51.3s  NoLeaks\? no$", out.stdout, re.M)


# -- the folding, without a terminal ------------------------------------------------------------
def _mission_at(t_end: float, scenario: str = "leak"):
    import bt_interp
    from bt_interp.backends.sim import Simulator, load_scenario
    from bt_interp.run.runner import make_registry
    sim = Simulator(load_scenario(scenario))
    tree = bt_interp.load(MISSION, make_registry(), backend=sim.vehicle, clock=sim.clock, blackboard=sim.mission)
    tree.add_listener(lambda change: None)     # as the live view listens (`btrun --live`: on_status)
    while sim.clock.now() < t_end:
        tree.tick()
        sim.clock.sleep(0.1)
    return tree


def test_fold_keeps_running_path_and_top_branches_when_short_of_rows():
    tree = _mission_at(592.0)  # the abort sequence is running
    lines = tree_lines(tree.root)
    labels = [ln.label for ln in lines]
    assert labels[:3] == ["→ AUVMission", "▸ Safety", "? SafeOrAbort"]
    assert "→ AbortMission" in labels and "GoToSurface" in labels
    folded = {ln.label: ln.hidden for ln in lines if ln.hidden}
    assert folded["▸ Preparation"] == 20 and folded["→ SafetyChecks"] == 11   # issue 24: 11 checks
    small = fit_lines(lines, 9)
    assert len(small) == 9
    kept = [ln.label for ln in small]
    # the running path (issue 24's abort: the Ascend fallback, the weight's ascent) first, then the
    # top branches as rows allow
    assert kept == ["→ AUVMission", "▸ Safety", "? SafeOrAbort", "→ AbortMission", "? Ascend", "→ WeightAscent",
                    "GoToSurface", "▸ Preparation", "▸ Synchronisation"]
    # what was dropped is counted on its parent
    by = {ln.label: ln.hidden for ln in small}
    # Safety hides ObstacleSafety and BottomLock (issue 15), 3 nodes each
    assert (by["▸ Safety"], by["? SafeOrAbort"], by["→ AbortMission"], by["? Ascend"]) == (6, 12, 6, 4)


def test_pacer_pauses_until_a_step_or_a_resume():
    from bt_interp.run.pacing import Pacer
    calls = []
    p = Pacer(None)

    def poll():  # the "keys": the second poll asks for one step, the fourth resumes
        calls.append(p.paused)
        if len(calls) == 2:
            p.step()
        if len(calls) == 4:
            p.pause(False)

    p.poll = poll
    p.pause(True)
    p.wait(0.1)  # returns on the step, still paused
    assert calls == [True, True] and p.paused
    p.wait(0.2)  # returns once resumed
    assert calls == [True, True, True, True, False] and not p.paused


def test_expand_all_and_scroll_keys_move_through_the_whole_tree():
    import io

    from rich.console import Console

    from bt_interp.render.live import LiveView
    tree = _mission_at(60.0, "nominal")  # preparation running
    console = Console(file=io.StringIO(), width=100, height=24, force_terminal=False, color_system=None)
    view = LiveView(console, keys=_NoKeys())
    view.tree, view.status = tree, tree.root.status

    def pane():
        console.file = io.StringIO()
        console.print(view.render())
        screen = console.file.getvalue().splitlines()
        return [line.split("│")[1].strip() for line in screen[2:] if line.startswith("│")]

    folded = pane()
    assert folded[:5] == ["⋯ → AUVMission", "✔ ▸ Safety +34", "⋯ ▸ Preparation", "✘ ContinueCommandReceived?",
                          "⋯ → Prepare"]
    assert folded[13:16] == ["· ▸ Synchronisation +11", "· ▸ Execution +6", "· ▸ Finalisation +8"]
    view.key("e")  # the whole tree (85 lines: BottomLock, issue 15; issue 24's checks and abort), in a 20-line pane
    full = pane()
    assert len(full) == 20 and len(tree_lines(tree.root, expand_all=True)) == 85
    assert full[:4] == ["⋯ → AUVMission", "✔ ▸ Safety", "✔ ? SafeOrAbort", "✔ → SafetyChecks"]
    assert not any("+" in line for line in full)  # nothing folded
    for _ in range(5):
        view.key("down")
    assert pane()[0] == full[5] == "✔ AbleToAscend?"
    view.key("pgdn")
    assert pane()[0] == "· → AbortMission"  # line 17 of the whole tree (after issue 24's 11 checks)
    for _ in range(10):
        view.key("pgdn")
    assert pane()[-1] == "· ShutdownPayload"  # the end of the tree: scrolling stops there
    view.key("home")
    assert pane() == full
    view.key("e")
    assert pane() == folded


class _NoKeys:
    def read(self):
        return []

    def close(self):
        pass


def test_a_run_without_a_vehicle_shows_none_not_made_up_values(terminal, tmp_path):
    f = tmp_path / "t.xml"
    f.write_text('<root BTCPP_format="4"><BehaviorTree ID="M"><Sequence><Sleep msec="200"/><AlwaysFailure/>'
                 '</Sequence></BehaviorTree></root>')
    term = terminal(80, 24, str(f), "--no-default-plugins", "--live")
    assert term.finish() == 1
    last = term.frames[-1]
    assert HEADER.match(last[0]).group(3) == "FAILURE"
    assert any("│ vehicle  none " in line for line in last)
    assert not any("battery" in line for line in last)
    assert [line.split("│")[1].strip() for line in last[2:5]] == ["✘ → Sequence", "✔ Sleep", "✘ AlwaysFailure"]


def test_a_tree_nothing_listens_to_is_drawn_with_its_stored_statuses():
    # unobserved code keeps no reported status (bt_interp.engine.fastpath): the view then shows what
    # each node holds, never a status left from before the listener went
    from bt_interp.render.outline import live_outline, reported_status
    tree = _mission_at(592.0)
    heard = {n.path: reported_status(n) for n in tree.nodes}
    quiet = bt_interp_load_unlistened(592.0)
    assert {n.path: reported_status(n) for n in quiet.nodes} == {n.path: n.status.value for n in quiet.nodes}
    assert "RUNNING" in heard.values() and "SUCCESS" in heard.values()
    assert [line.rsplit("[", 1)[1] for line in live_outline(quiet).splitlines()] == \
        [f"{n.status.value}]" for n in _preorder(quiet.root)]


def bt_interp_load_unlistened(t_end: float, scenario: str = "leak"):
    import bt_interp
    from bt_interp.backends.sim import Simulator, load_scenario
    from bt_interp.run.runner import make_registry
    sim = Simulator(load_scenario(scenario))
    tree = bt_interp.load(MISSION, make_registry(), backend=sim.vehicle, clock=sim.clock, blackboard=sim.mission)
    while sim.clock.now() < t_end:
        tree.tick()
        sim.clock.sleep(0.1)
    assert tree.ctx.emit is None and tree.ctx.sink is None
    return tree


def _preorder(node):
    yield node
    for c in node.children:
        yield from _preorder(c)
