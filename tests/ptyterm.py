"""A program under a pseudo-terminal of a given size, its output read back through `pyte` (a terminal
emulator) as the characters a user would see: the tests of `--live` and of the progress bars."""

from __future__ import annotations

import fcntl
import os
import pty
import re
import select
import struct
import subprocess
import sys
import termios
import time
from pathlib import Path

import pyte

ROOT = Path(__file__).resolve().parents[1]
BTRUN = [sys.executable, "-c", "from bt_interp.cli import main; main()"]
HOME = b"\x1b[H"


class Terminal:
    """btrun under a pty of COLS x ROWS; `frames` are the screens rich drew, one per redraw."""

    def __init__(self, cols: int, rows: int, *args: str, keep_cells: bool = False):
        self.cols, self.rows = cols, rows
        master, slave = pty.openpty()
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", rows, cols, 0, 0))
        # the size comes from the pty alone; nothing in the environment turns rich's terminal off
        env = {k: v for k, v in os.environ.items()
               if k not in ("COLUMNS", "LINES", "NO_COLOR", "FORCE_COLOR", "TTY_COMPATIBLE", "TTY_INTERACTIVE")}
        env.update(TERM="xterm-256color")
        self.proc = subprocess.Popen(BTRUN + list(args), stdin=slave, stdout=slave, stderr=slave, env=env,
                                     close_fds=True, cwd=ROOT)
        os.close(slave)
        self.master = master
        self.screen = pyte.Screen(cols, rows)
        self.stream = pyte.ByteStream(self.screen)
        self.raw = b""
        self.frames: list[list[str]] = []
        self.keep_cells = keep_cells
        self.cells: list[dict] = []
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
                if self.keep_cells:  # characters with their colours (docs/make_screenshots.py)
                    self.cells.append({y: dict(line) for y, line in self.screen.buffer.items()})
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
