"""What a user reads while a tree runs: a numbered narrative of leaf status changes with
(simulated) time, simulator events (faults, operator messages), and a final summary.

In the spirit of the paper's example executions: each line says which condition or action
changed, so "NoLeak: SUCCESS -> FAILURE" followed by "SetMissionAbort: SUCCESS" and
"DropWeight: RUNNING" reads as the story of the run.
"""

from __future__ import annotations

from typing import Any, Callable

from ..status import Status

_LEAF_KINDS = ("Action", "Condition")
_SIM_KINDS_SHOWN = None  # all


def _fmt_time(t: float | None) -> str:
    if t is None:
        return "      "
    if t >= 3600:
        h, rem = divmod(t, 3600)
        m, s = divmod(rem, 60)
        return f"{int(h)}h{int(m):02d}m{s:04.1f}s"
    if t >= 60:
        m, s = divmod(t, 60)
        return f"{int(m):3d}m{s:04.1f}s"
    return f"{t:7.1f}s"


class Narrative:
    def __init__(self, echo: Callable[[str], None], *, quiet: bool = False, live: bool = False,
                 verbose: bool = False):
        self.echo = echo
        self.quiet = quiet
        self.verbose = verbose
        self.live = live
        self.n = 0
        self._live_lines = 0
        #: called with a one-line progress text (`btrun --quiet` on a terminal sets it)
        self.progress: Callable[[str], None] | None = None
        self._next_progress = 0.0

    def on_status(self, ev) -> None:
        if self.quiet or self.live:
            return
        if ev.kind not in _LEAF_KINDS:
            return
        new = ev.new
        if new is Status.IDLE:
            # a reactive parent halts an action as soon as its condition holds: routine, so
            # halts are shown only with --verbose
            if ev.old is Status.RUNNING and self.verbose:
                self._line(ev.time, f"{ev.name}: halted")
            return
        if ev.old is Status.IDLE and new is Status.SUCCESS and ev.kind == "Condition":
            what = "yes"
        elif ev.kind == "Condition":
            what = {"SUCCESS": "yes", "FAILURE": "no"}.get(new.value, new.value)
        else:
            what = {"RUNNING": "running", "SUCCESS": "done", "FAILURE": "failed"}.get(new.value, new.value)
        label = f"{ev.name}?" if ev.kind == "Condition" else ev.name
        self._line(ev.time, f"{label} {what}")

    def on_sim_event(self, ev: dict) -> None:
        if self.quiet or self.live:
            return
        self._line(ev.get("time"), f"[{ev.get('kind')}] {ev.get('detail', '')}")

    def _line(self, t, text: str) -> None:
        self.n += 1
        self.echo(f"{self.n:4d}. {_fmt_time(t)}  {text}")

    def on_tick(self, tree, status) -> None:
        if not self.live:
            if self.progress is not None:
                self._progress(tree, status)
            return
        from .outline import live_outline
        text = live_outline(tree)
        header = f"tick {tree.tick_count}  t={_fmt_time(tree.clock.now()).strip()}  root: {status.value}"
        out = header + "\n" + text
        if self._live_lines:
            self.echo(f"\x1b[{self._live_lines}F\x1b[J", )
        self.echo(out)
        self._live_lines = out.count("\n") + 2

    def _progress(self, tree, status) -> None:
        import time as _time
        now = _time.monotonic()
        if now < self._next_progress or self.progress is None:
            return
        self._next_progress = now + 0.2
        phase = mission_phase(tree)
        self.progress(f"\r  t={_fmt_time(tree.clock.now()).strip():>10}  tick {tree.tick_count:>7}  "
                      f"phase: {phase:<24}")

    def summary(self, result) -> None:
        lines = ["", f"outcome: {result.outcome}  (root {result.status.value})"]
        if result.sim_time is not None:
            speed = result.sim_time / result.wall_time if result.wall_time > 0 else float("inf")
            lines.append(f"simulated time: {_fmt_time(result.sim_time).strip()}   ticks: {result.ticks}   "
                         f"wall time: {result.wall_time:.2f}s ({speed:,.0f}x real time)")
        else:
            lines.append(f"ticks: {result.ticks}   wall time: {result.wall_time:.2f}s")
        s = result.summary
        if s:
            lines.append(f"distance: {s.get('distance', 0):.0f} m   waypoints visited: {s.get('waypoints_reached', 0)}"
                         f"   battery: {100 * s.get('battery', 0):.0f}%")
            faults = s.get("faults") or []
            lines.append("faults seen: " + (", ".join(faults) if faults else "none"))
            harm = _harm_text(s)
            if harm:
                lines.append("harm: " + harm)
        for e in result.plugin_errors:
            lines.append(f"plugin error: {e['node']}: {e['message']} ({e['count']}x)")
        for line in lines:
            self.echo(line)


def _harm_text(s: dict) -> str:
    """The harm measures worth a line: only what happened (a clean run prints nothing)."""
    parts = []
    for key, one, many in (("collisions", "collision", "collisions"),
                           ("seabed_contacts", "seabed contact", "seabed contacts")):
        n = s.get(key) or 0
        if n:
            parts.append(f"{n} {one if n == 1 else many}")
    if s.get("time_in_unsafe_state"):
        parts.append(f"{s['time_in_unsafe_state']:g} s in an unsafe state")
    if s.get("max_depth_excess"):
        parts.append(f"{s['max_depth_excess']:.2f} m over the depth limit")
    if s.get("abort_latency") is not None:
        n = s.get("abort_latency_ticks")
        parts.append(f"abort {s['abort_latency']:g} s ({n} tick{'' if n == 1 else 's'}) after the fault")
    return ", ".join(parts)


def mission_phase(tree) -> str:
    """The running top-level module (the root's running child, through SubTrees), for progress lines."""
    node = tree.root
    for _ in range(3):
        running = [c for c in node.children if c.status.value == "RUNNING"]
        if not running:
            break
        node = running[0]
        if node.KIND == "SubTree" or node is not tree.root:
            return node.name
    return node.name if node is not tree.root else "-"


def replay(records: list[dict[str, Any]], echo: Callable[[str], None], *, quiet: bool = False) -> None:
    """Print a recorded trace as the run printed it."""
    from ..trace import StatusChange

    nar = Narrative(echo, quiet=quiet)
    head = next((r for r in records if r.get("type") == "run"), None)
    if head:
        echo(f"replay of {head.get('file')} (tree {head.get('tree')}, scenario {head.get('scenario') or '-'}, "
             f"seed {head.get('seed')})")
    for r in records:
        t = r.get("type")
        if t == "status":
            ev = StatusChange(r["tick"], r["time"], r["path"], r["node_id"], r.get("name", ""),
                              Status(r["old"]), Status(r["new"]), r.get("uid", 0), r.get("kind", ""))
            nar.on_status(ev)
        elif t == "sim":
            nar.on_sim_event(r)
    summ = next((r for r in records if r.get("type") == "summary"), None)
    if summ:
        echo("")
        echo(f"outcome: {summ.get('outcome')}  (root {summ.get('status')})")
        if summ.get("sim_time") is not None:
            echo(f"simulated time: {_fmt_time(summ['sim_time']).strip()}   ticks: {summ.get('ticks')}")
        s = summ.get("summary") or {}
        if s:
            echo(f"distance: {s.get('distance', 0):.0f} m   waypoints visited: {s.get('waypoints_reached', 0)}")
            echo("faults seen: " + (", ".join(s.get("faults") or []) or "none"))
    else:
        echo("(the trace has no summary: the run did not finish)")


__all__ = ["Narrative", "replay"]
