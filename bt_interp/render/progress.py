"""Progress of long things (campaigns, `--quiet` runs): a `rich` bar redrawn in place on a terminal,
plain lines at most every `every` seconds otherwise, so a log file gets readable lines and never
`\\r` frames."""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO


def _is_terminal(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


class ProgressReport:
    """`update(text, done, total)` as often as you like; `close()` at the end.

    On a terminal (and with `rich` installed) a bar (or, without a total, a spinner) shows `text`;
    elsewhere a line `"{label}: {text}"` is written when `every` seconds have passed since the
    last one, and when `done` reaches `total`."""

    def __init__(self, label: str, stream: TextIO | None = None, *, every: float = 10.0,
                 terminal: bool | None = None):
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.every = every
        self.lines = 0
        self._next = time.monotonic() + every
        self._last_text = ""
        self._bar: Any = None
        self._task: Any = None
        if terminal is None:
            terminal = _is_terminal(self.stream)
        if terminal:
            try:
                from rich.console import Console
                from rich.progress import BarColumn, Progress, SpinnerColumn, TextColumn, TimeElapsedColumn
            except ImportError:
                terminal = False
            else:
                console = Console(file=self.stream)
                self._bar = Progress(SpinnerColumn(), TextColumn("[bold]{task.description}"), BarColumn(),
                                     TextColumn("{task.fields[text]}"), TimeElapsedColumn(), console=console,
                                     transient=False, refresh_per_second=8)
                self._task = self._bar.add_task(label, total=None, text="")
                self._bar.start()
        self.terminal = terminal

    def update(self, text: str, done: float | None = None, total: float | None = None) -> None:
        self._last_text = text
        if self._bar is not None:
            self._bar.update(self._task, completed=done or 0, total=total, text=text)
            return
        now = time.monotonic()
        finished = total is not None and done is not None and done >= total
        if now >= self._next or finished:
            self._next = now + self.every
            self._write(text)

    def _write(self, text: str) -> None:
        self.stream.write(f"{self.label}: {text}\n")
        self.stream.flush()
        self.lines += 1

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()
            self._bar = None


__all__ = ["ProgressReport"]
