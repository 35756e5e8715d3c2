"""Spotting a synchronous plugin call that holds the whole tree.

A tick is synchronous: while one plugin function runs, no other node is ticked, the safety
branch and `Timeout` decorators included (a `Timeout msec=500` over a function that blocks
for 60 s fires after the 60 s, when the function returns).  Long work belongs in a generator
action that yields while it waits (`docs/backends.md`).

`OverrunWatch` wraps `tree.tick`: it times each tick (two clock reads) and, when one takes
longer than `factor` tick periods, says which node was running.  To know that, a watchdog
thread, waking every half threshold, looks at the ticking thread's stack once a tick has
run past the threshold and finds the leaf being called there.  Each node is reported once.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import Any, Callable


def _leaf_codes() -> set:
    from .nodes.leaves import FunctionCondition, GeneratorAction
    return {FunctionCondition.tick.__code__, GeneratorAction.tick.__code__, GeneratorAction.halt.__code__}


def _code_of(call: Any):
    fn = getattr(call, "func", call)          # functools.partial(fn, **ports)
    return getattr(fn, "__code__", None)


def running_leaf(frame) -> Any:
    """The leaf node whose plugin function is running in `frame`'s stack (innermost), or None."""
    codes = _leaf_codes()
    callee = None
    while frame is not None:
        code = frame.f_code
        if code in codes:
            return frame.f_locals.get("self")
        if code.co_filename.startswith("<bt_interp.fastpath") and callee is not None:
            loc = frame.f_locals
            found = [loc[f"c{i[1:]}"] for i in loc if i[:1] == "f" and i[1:].isdigit()
                     and f"c{i[1:]}" in loc and _code_of(loc[i]) is callee.f_code]
            if len(found) > 1:      # the same plugin twice among siblings: tell them apart by their ports
                args = callee.f_locals
                same = [n for n in found if all(args.get(k) is v for k, v in
                                                getattr(getattr(n, "call", None), "keywords", {}).items())]
                found = same or found
            if found:
                return found[0]
        callee = frame
        frame = frame.f_back
    return None


class OverrunWatch:
    """`tick()` = `tree.tick()`, noting ticks that took over `factor` periods (wall time)."""

    def __init__(self, tree, period: float, factor: float, on_overrun: Callable[[dict], None] | None = None):
        self.tree = tree
        self.period = period
        self.threshold = period * factor if factor and factor > 0 else 0.0
        self.on_overrun = on_overrun
        self.overruns: list[dict[str, Any]] = []
        self._reported: set[str] = set()
        self._t0: float | None = None
        self._seq = 0
        self._suspect: tuple[int, Any] | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._ident = threading.get_ident()

    def tick(self):
        if not self.threshold:
            return self.tree.tick()
        if self._thread is None:
            self._start()
        self._seq += 1
        t0 = self._t0 = time.perf_counter()
        try:
            return self.tree.tick()
        finally:
            self._t0 = None
            dt = time.perf_counter() - t0
            if dt > self.threshold:
                self._note(dt)

    def _start(self) -> None:
        self._ident = threading.get_ident()
        self._thread = threading.Thread(target=self._watch, name="bt_interp-overrun-watch", daemon=True)
        self._thread.start()

    def _watch(self) -> None:
        while not self._stop.wait(self.threshold / 2):
            t0, seq = self._t0, self._seq
            if t0 is None or time.perf_counter() - t0 <= self.threshold:
                continue
            if self._suspect is not None and self._suspect[0] == seq:
                continue
            frame = sys._current_frames().get(self._ident)
            try:
                node = running_leaf(frame)
            except Exception:  # noqa: BLE001 - a racing stack: try again at the next wake
                continue
            finally:
                del frame
            if node is not None:
                self._suspect = (seq, node)

    def _note(self, dt: float) -> None:
        suspect = self._suspect
        node = suspect[1] if suspect is not None and suspect[0] == self._seq else None
        key = node.path if node is not None else ""
        if key in self._reported:
            return
        self._reported.add(key)
        loc = getattr(node, "loc", None) if node is not None else None
        rec = {"node": node.path if node is not None else None, "id": getattr(node, "node_id", None),
               "where": loc.format() if loc is not None else None, "seconds": round(dt, 3),
               "period": self.period, "tick": self.tree.tick_count, "time": self.tree.clock.now()}
        self.overruns.append(rec)
        if self.on_overrun is not None:
            self.on_overrun(rec)

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)


def describe(rec: dict) -> str:
    """The warning for one overrun, compiler-style when the node's location is known."""
    where = f"{rec['where']}: " if rec.get("where") else ""
    who = f"node '{rec['node']}'" if rec.get("node") else "a tick"
    return (f"{where}warning: {who} held the tree for {rec['seconds']:.3g} s in one synchronous call, "
            f"{rec['seconds'] / rec['period']:,.0f}x the tick period ({rec['period']:g} s)\n"
            f"  hint: while a plugin function runs no other node is ticked (the safety branch and Timeout "
            f"included); make it a generator action that yields while it waits (docs/backends.md)")


__all__ = ["OverrunWatch", "running_leaf", "describe"]
