"""Clocks: the only source of time for the tree.

Time-based nodes (Sleep, Delay, Timeout) and the run loop read the tree's
clock and never call `time.sleep` themselves, so the same tree runs in wall
time (`WallClock`), in a simulator's time (any object with `now()` and
`sleep(dt)`, e.g. the AUV simulator's clock) or in a test (`ManualClock`).
"""

from __future__ import annotations

import time
from typing import Protocol, runtime_checkable


@runtime_checkable
class Clock(Protocol):
    """What a tree reads time from: the tree's clock, and the `clock` a backend hands to
    `Tree.run` (`bt_interp.backends.base.Backend`), whose `sleep` advances the backend's world."""

    def now(self) -> float:
        """Seconds, monotonic."""

    def sleep(self, dt: float) -> None:
        """Let `dt` seconds pass (a simulated clock advances its world instead of sleeping)."""


class WallClock:
    """Real time, for live runs."""

    def __init__(self, factor: float = 1.0):
        self._t0 = time.monotonic()
        self.factor = factor  # >1 runs time faster than real time

    def now(self) -> float:
        return (time.monotonic() - self._t0) * self.factor

    def sleep(self, dt: float) -> None:
        if dt > 0:
            time.sleep(dt / self.factor)


class ManualClock:
    """A clock that only moves when told to: for tests and deterministic runs."""

    def __init__(self, start: float = 0.0):
        self._t = float(start)

    def now(self) -> float:
        return self._t

    def advance(self, dt: float) -> None:
        if dt < 0:
            raise ValueError("a clock cannot go backwards")
        self._t += dt

    def sleep(self, dt: float) -> None:
        self.advance(max(0.0, dt))


__all__ = ["Clock", "WallClock", "ManualClock"]
