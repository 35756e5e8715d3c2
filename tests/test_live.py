"""`btrun --live`: the terminal UI, seen as a user sees it.

btrun runs under a pseudo-terminal of a given size and its output is fed to `pyte`, a terminal
emulator, so every frame is read back as the characters on the screen. This needs no tmux and
no display: it runs the same on a developer's machine and on a fresh CI machine.
"""

from __future__ import annotations

import os
import re
import select
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest

pyte = pytest.importorskip("pyte")
pty = pytest.importorskip("pty")
import fcntl  # noqa: E402 - after the skip: POSIX only
import termios  # noqa: E402

from bt_interp.render.live import fit_lines, tree_lines  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
MISSION = str(ROOT / "trees" / "auv_mission.xml")
BTRUN = [sys.executable, "-c", "from bt_interp.cli import main; main()"]
HOME = b"\x1b[H"


class Terminal:
    """btrun under a pty of COLS x ROWS; `frames` are the screens rich drew, one per redraw."""

    def __init__(self, cols: int, rows: int, *args: str):
        self.cols, self.rows = cols, rows
        master, slave = pty.openpty()
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", rows, cols, 0, 0))
        env = {k: v for k, v in os.environ.items() if k not in ("COLUMNS", "LINES")}
        env.update(TERM="xterm-256color")
        self.proc = subprocess.Popen(BTRUN + list(args), stdin=slave, stdout=slave, stderr=slave, env=env,
                                     close_fds=True, cwd=ROOT)
        os.close(slave)
        self.master = master
        self.screen = pyte.Screen(cols, rows)
        self.stream = pyte.ByteStream(self.screen)
        self.raw = b""
        self.frames: list[list[str]] = []
        self._pending = b""
        self._since = 0
        self._alt = False

    _MARK = re.compile(rb"\x1b\[H|\x1b\[\?1049[hl]")

    def _feed(self, data: bytes) -> None:
        # a frame starts at "cursor home" (rich redraws the whole alternate screen): the screen as it
        # is just before the next "home" (or before leaving the alternate screen) is one frame
        self.raw += data
        buf = self._pending + data
        pos = 0
        for m in self._MARK.finditer(buf):
            self.stream.feed(buf[pos:m.start()])
            self._since += m.start() - pos
            mark = m.group()
            if self._alt and mark != b"\x1b[?1049h" and self._since > 200:
                self.frames.append(list(self.screen.display))
            if mark == b"\x1b[H":
                self._since = 0
            else:
                self._alt = mark == b"\x1b[?1049h"
            self.stream.feed(mark)
            pos = m.end()
        keep = max(pos, len(buf) - 7)  # an escape sequence may be cut between two reads
        self.stream.feed(buf[pos:keep])
        self._since += keep - pos
        self._pending = buf[keep:]

    def now(self) -> list[str]:
        """The screen as it is now (the frame being drawn, once btrun waits)."""
        return list(self.screen.display)

    def read_until(self, pred, timeout: float = 60.0) -> bool:
        """Read output until pred(self) holds or btrun exits (timeout only guards a hang)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if pred(self):
                return True
            r, _, _ = select.select([self.master], [], [], 0.2)
            if r:
                try:
                    data = os.read(self.master, 65536)
                except OSError:
                    data = b""
                if not data:
                    return pred(self)
                self._feed(data)
            elif self.proc.poll() is not None:
                # drain what is left
                continue
        return pred(self)

    def send(self, keys: str) -> None:
        os.write(self.master, keys.encode())

    def finish(self) -> int:
        self.read_until(lambda t: False, timeout=60)
        self.proc.wait(timeout=30)
        self.stream.feed(self._pending)
        return self.proc.returncode

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        os.close(self.master)

    def text(self) -> str:
        return self.raw.decode("utf-8", "replace")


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
    assert code == 1  # aborted and surfaced: not a finalised mission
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
    assert out.returncode == 1
    assert out.stderr.splitlines()[0] == "note: --live needs a terminal; narrating instead"
    assert "\x1b[" not in out.stdout
    assert re.search(r"^\s+\d+\.\s+9m51.3s  NoLeaks\? no$", out.stdout, re.M)


# -- the folding, without a terminal ------------------------------------------------------------
def _mission_at(t_end: float, scenario: str = "leak"):
    import bt_interp
    from bt_interp.backends.sim import Simulator, load_scenario
    from bt_interp.runner import make_registry
    sim = Simulator(load_scenario(scenario))
    tree = bt_interp.load(MISSION, make_registry(), backend=sim.vehicle, clock=sim.clock, blackboard=sim.mission)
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
    assert folded["▸ Preparation"] == 20 and folded["→ SafetyChecks"] == 9
    small = fit_lines(lines, 9)
    assert len(small) == 9
    kept = [ln.label for ln in small]
    assert kept == ["→ AUVMission", "▸ Safety", "? SafeOrAbort", "→ AbortMission", "GoToSurface",
                    "▸ Preparation", "▸ Synchronisation", "▸ Execution", "▸ Finalisation"]
    # what was dropped is counted on its parent
    by = {ln.label: ln.hidden for ln in small}
    assert (by["▸ Safety"], by["? SafeOrAbort"], by["→ AbortMission"]) == (3, 10, 3)
