"""Pacing a simulated run against the wall clock (`--realtime FACTOR`, the --live keys)."""

from __future__ import annotations

import time
from typing import Callable


class Pacer:
    """Holds a simulated run to FACTOR x real time against the wall clock (not a fixed sleep per
    tick, so the time spent ticking and drawing is not added on top), and pauses it.

    `factor=None` runs as fast as possible. `poll` is called while waiting (keys, redraws)."""

    def __init__(self, factor: float | None = None, poll: Callable[[], None] | None = None):
        self.factor = factor
        self.poll = poll
        self.paused = False
        self._steps = 0
        self._anchor: tuple[float, float] | None = None

    def set_factor(self, factor: float | None) -> None:
        self.factor = factor
        self._anchor = None

    def pause(self, paused: bool) -> None:
        self.paused = paused
        self._anchor = None

    def step(self) -> None:
        self._steps += 1

    def wait(self, sim_next: float) -> None:
        """Return when simulated time `sim_next` is due (at once when unpaced), or, while paused,
        when one step is asked for."""
        while True:
            if self.paused:
                if self._steps:
                    self._steps -= 1
                    self._anchor = None
                    return
                if self.poll is not None:
                    self.poll()
                time.sleep(0.02)
                continue
            if self.poll is not None:
                self.poll()
            if self.paused:
                continue
            if self.factor is None:
                return
            now = time.perf_counter()
            if self._anchor is None:
                self._anchor = (now, sim_next)
                return
            wall0, sim0 = self._anchor
            target = wall0 + (sim_next - sim0) / self.factor
            if now - target > 0.5:  # far behind (a slow machine): do not rush to catch up
                self._anchor = (now, sim_next)
                return
            left = target - now
            if left <= 0:
                return
            time.sleep(min(left, 0.05))


__all__ = ["Pacer"]
