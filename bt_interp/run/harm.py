"""How fast a run aborts after a fault: the abort-latency half of the harm measures.

The simulator measures physical harm (collisions, seabed contacts, time in an unsafe state,
depth beyond the limit: `Simulator.harm`).  What it cannot see is the tree's answer, so the
runner watches the abort latch tick by tick (`AbortWatch`) and adds to the run's summary:

``abort_latency``         seconds from the first fault injected to the abort (None: no fault, or
                          no abort)
``abort_latency_ticks``   the same in ticks: 1 means the abort was set in the first tick after
                          the fault (the simulator steps between ticks, so 1 is the least)

A run that finalised its mission after a collision or a seabed contact is not called
"mission finalised": its outcome is ``mission finalised with harm`` (exit status 5,
`bt_interp.run.verdict`), so the verdict never hides harm.

`RunResult.harm` keeps the detail a campaign property needs: each injected fault with its
tick and the tick it became detectable (showed in the vehicle's readings), and the abort's.
Ticks count completed `tree.tick()` calls: a fault injected while the world steps after tick
n has tick n; an abort set during tick n + 1 has tick n + 1.
"""

from __future__ import annotations

from typing import Any, Callable

ABORT_KEY = "mission_aborted"
#: the outcome of a finalised mission that hit something on the way
HARMED = "mission finalised with harm"


class AbortWatch:
    """Records fault injections, their detectability and the abort, with ticks and times."""

    def __init__(self, tree: Any, sim: Any, aborted: Callable[[], bool] | None = None) -> None:
        """`aborted`: the run's mission hook's `aborted` (`bt_interp.core.mission`); None: the AUV
        trees' latch, `mission_aborted` on the root blackboard."""
        self.tree = tree
        self.sim = sim
        self.faults: list[dict[str, Any]] = []
        self.abort_time: float | None = None
        self.abort_tick: int | None = None
        self._seen_detections = 0
        bb = tree.blackboard  # read every tick: a bound reader (one lookup), a mapping's own get else
        reader = getattr(bb, "reader", None)
        if aborted is not None:
            self._aborted = aborted
        else:
            self._aborted = reader(ABORT_KEY, False) if reader is not None else lambda: bb.get(ABORT_KEY, False)

    def on_sim_event(self, ev: dict[str, Any]) -> None:
        if ev.get("kind") == "fault_injected":
            data = ev.get("data", {})
            self.faults.append({"fault": data.get("fault"), "index": data.get("index"), "time": ev["time"],
                                "tick": self.tree.tick_count, "detectable_time": None, "detectable_tick": None})

    def chain(self, on_tick: Callable[[Any, Any], Any] | None) -> Callable[[Any, Any], None]:
        if on_tick is None:
            return self.on_tick  # the run loop's per-tick hook: no frame between

        def hook(tree: Any, status: Any) -> None:
            self.on_tick(tree)
            on_tick(tree, status)
        return hook

    def on_tick(self, tree: Any, _status: Any = None) -> None:
        det = getattr(self.sim, "detections", None)
        if det is not None and len(det) > self._seen_detections:
            for d in det[self._seen_detections:]:
                for f in self.faults:
                    if f["index"] == d["index"] and f["fault"] == d["fault"] and f["detectable_tick"] is None:
                        f["detectable_time"], f["detectable_tick"] = d["time"], tree.tick_count - 1
                        break
            self._seen_detections = len(det)
        if self.abort_tick is None and self._aborted():  # `self.tree`'s blackboard (the tree ticked)
            self.abort_tick = tree.tick_count
            self.abort_time = tree.clock.now()

    def latency(self) -> tuple[float | None, int | None]:
        """(seconds, ticks) from the first fault injected before the abort to the abort."""
        if self.abort_tick is None:
            return None, None
        before = [f for f in self.faults if f["tick"] < self.abort_tick]
        if not before:
            return None, None
        f = before[0]
        return round(self.abort_time - f["time"], 3), self.abort_tick - f["tick"]

    def finish(self, result: Any) -> None:
        seconds, ticks = self.latency()
        result.harm = {"faults": self.faults, "abort_time": self.abort_time, "abort_tick": self.abort_tick}
        if self.sim is not None and result.summary is not None and "collisions" in result.summary:
            result.summary["abort_latency"] = seconds
            result.summary["abort_latency_ticks"] = ticks
            hurt = (result.summary.get("collisions") or result.summary.get("seabed_contacts")
                    or result.summary.get("surfaced_under_ship"))
            if hurt and result.outcome == "mission finalised":
                result.outcome = HARMED


__all__ = ["AbortWatch", "ABORT_KEY", "HARMED"]
