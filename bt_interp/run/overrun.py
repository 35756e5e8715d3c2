"""Spotting a synchronous plugin call that holds the whole tree.

A tick is synchronous: while one plugin function runs, no other node is ticked, the safety
branch and `Timeout` decorators included (a `Timeout msec=500` over a function that blocks
for 60 s fires after the 60 s, when the function returns).  Long work belongs in a generator
action that yields while it waits (`docs/backends.md`).

`OverrunWatch` costs the tick loop nothing: a watchdog thread, waking every quarter of the
threshold (`factor` tick periods), looks at the ticking thread's stack, finds the leaf being
called there and notes in which tick; the same call seen across more than the threshold is
reported, once per node, with its location and how long it held the tree.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import Any, Callable


def _leaf_codes() -> set:
    from ..nodes.leaves import FunctionCondition, GeneratorAction
    return {FunctionCondition._tick.__code__, GeneratorAction._tick.__code__, GeneratorAction._halt.__code__}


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
        if code.co_filename.startswith("<bt_interp.engine.fastpath") and callee is not None:
            loc = frame.f_locals
            found = [loc[f"c{i[1:]}"] for i in loc if i[:1] == "f" and i[1:].isdigit()
                     and f"c{i[1:]}" in loc and _code_of(loc[i]) is callee.f_code]
            if len(found) > 1:      # the same plugin twice among siblings: tell them apart by their ports
                args = callee.f_locals
                same = [n for n in found if all(args.get(k) is v for k, v in _bound(n).items())]
                found = same or found
            if found:
                return found[0]
        callee = frame
        frame = frame.f_back
    return None


def _bound(node) -> dict:
    """The arguments a leaf's `call` (a `functools.partial` made by `bt_interp.build`) fixes, by name:
    its keywords, and its positional arguments named after the function's parameters."""
    call = getattr(node, "call", None)
    out = dict(getattr(call, "keywords", None) or {})
    args, code = getattr(call, "args", None), getattr(getattr(call, "func", None), "__code__", None)
    if args and code is not None:
        out.update(zip(code.co_varnames[:code.co_argcount], args))
    return out


class OverrunWatch:
    """Watches the thread that ticks `tree` for a synchronous call longer than `factor` periods.

    Costs the tick loop nothing but a list check (`pending`): a watchdog thread wakes every
    quarter threshold, notes which leaf is running and in which tick, and when one and the
    same call was seen across more than the threshold, queues a report; `flush()` (from the
    ticking thread, after a tick) hands it to `on_overrun`.  The time is measured to within a
    quarter threshold."""

    def __init__(self, tree, period: float, factor: float, on_overrun: Callable[[dict], None] | None = None):
        self.tree = tree
        self.period = period
        self.threshold = period * factor if factor and factor > 0 else 0.0
        self.step = self.threshold / 4
        self.on_overrun = on_overrun
        self.overruns: list[dict[str, Any]] = []
        self.pending: list[dict[str, Any]] = []
        self._reported: set[str] = set()
        self._suspect: list | None = None          # [tick, node, first seen, last seen]
        self._stop = threading.Event()
        self._ident = threading.get_ident()
        self._thread: threading.Thread | None = None
        if self.threshold:
            self._thread = threading.Thread(target=self._watch, name="bt_interp-overrun-watch", daemon=True)
            self._thread.start()

    def _watch(self) -> None:
        ctx = self.tree.ctx
        while not self._stop.wait(self.step):
            frame = sys._current_frames().get(self._ident)
            try:
                node = running_leaf(frame)
            except Exception:  # noqa: BLE001 - a stack changing under us: look again at the next wake
                continue
            finally:
                del frame
            now = time.perf_counter()
            tick = ctx.tick_count
            sus = self._suspect
            if sus is not None and node is sus[1] and tick == sus[0]:
                sus[3] = now
                continue
            if sus is not None:
                self._judge(sus, now)
            self._suspect = [tick, node, now, now] if node is not None else None

    def _judge(self, sus: list, now: float) -> None:
        tick, node, first, last = sus
        seconds = (last - first) + self.step         # between the first and last sighting, and a step
        if seconds <= self.threshold or node.path in self._reported:
            return
        self._reported.add(node.path)
        loc = getattr(node, "loc", None)
        self.pending.append({"node": node.path, "id": getattr(node, "node_id", None),
                             "where": loc.format() if loc is not None else None, "seconds": round(seconds, 2),
                             "period": self.period, "tick": tick})

    def flush(self) -> None:
        """Hand queued reports to `on_overrun` (call from the ticking thread)."""
        while self.pending:
            rec = self.pending.pop(0)
            rec["time"] = self.tree.clock.now()
            self.overruns.append(rec)
            if self.on_overrun is not None:
                self.on_overrun(rec)

    def close(self) -> None:
        if self._thread is not None:
            self._stop.set()
            self._thread.join(timeout=5)
            self._thread = None
            if self._suspect is not None:          # a call still running when the run ended
                self._judge(self._suspect, time.perf_counter())
                self._suspect = None
        self.flush()


def describe(rec: dict) -> str:
    """The warning for one overrun, compiler-style when the node's location is known."""
    where = f"{rec['where']}: " if rec.get("where") else ""
    who = f"node '{rec['node']}'" if rec.get("node") else "a tick"
    at = f" (tick {rec['tick']}, t={rec['time']:.1f} s)" if rec.get("time") is not None else ""
    return (f"{where}warning: {who} held the tree for about {rec['seconds']:.3g} s in one synchronous call{at}, "
            f"{rec['seconds'] / rec['period']:,.0f}x the tick period ({rec['period']:g} s)\n"
            f"  hint: while a plugin function runs no other node is ticked (the safety branch and Timeout "
            f"included); make it a generator action that yields while it waits (docs/backends.md)")


__all__ = ["OverrunWatch", "running_leaf", "describe"]
