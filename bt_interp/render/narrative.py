"""What a user reads while a tree runs: a numbered narrative of leaf status changes with
(simulated) time, simulator events (faults, operator messages), and a final summary.

In the spirit of the paper's example executions: each line says which condition or action
changed, so "NoLeak: SUCCESS -> FAILURE" followed by "SetMissionAbort: SUCCESS" and
"DropWeight: RUNNING" reads as the story of the run.
"""

from __future__ import annotations

import math

from typing import Any, Callable

from ..core.errors import safe_line
from ..run.observer import RunObserver
from ..core.status import Status

_LEAF_KINDS = ("Action", "Condition")
_FALLBACKS = ("Fallback", "ReactiveFallback", "AsyncFallback")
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


class Narrative(RunObserver):
    """The numbered story of a run, as a `RunObserver` (`on_status`, `on_sim_event`, `on_tick`)."""

    def __init__(self, echo: Callable[[str], None], *, quiet: bool = False, live: bool = False,
                 verbose: bool = False):
        self.echo = echo
        self.quiet = quiet
        self.verbose = verbose
        self.live = live
        self.n = 0
        self.progress: Callable[..., None] | None = None
        self._next_progress = 0.0
        #: what the progress counts up to (the --time-limit), when known
        self.progress_total: float | None = None
        self._tick = -1
        self._changes: list = []

    @property
    def tells_status(self) -> bool:
        """Whether `on_status` tells anything (--quiet and --live: no): a run need not listen to
        the tree's status changes for it, so the tree can run its unobserved code."""
        return not (self.quiet or self.live)

    def on_status(self, ev) -> None:
        if self.quiet or self.live:
            return
        if ev.kind not in _LEAF_KINDS:
            self._inner(ev)
            return
        self._tick_events(ev)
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

    def _tick_events(self, ev) -> None:
        """Remember this tick's status changes: an inner node's outcome is explained by its children's."""
        if ev.tick != self._tick:
            self._tick = ev.tick
            self._changes = []
        self._changes.append(ev)

    def _inner(self, ev) -> None:
        """Decorator and control outcomes that decide a run: a Timeout that fired, a retry that ran
        out of attempts, a Fallback whose last child failed."""
        self._tick_events(ev)
        if ev.new is not Status.FAILURE:
            return
        below = [c for c in self._changes[:-1] if c.path.startswith(ev.path + "/")]
        direct = [c for c in below if "/" not in c.path[len(ev.path) + 1:]] or below
        failed = [c for c in direct if c.new is Status.FAILURE]
        who = ev.name or ev.node_id
        if ev.node_id == "Timeout":
            if failed:
                return  # the child failed by itself: already narrated
            halted = [c for c in direct if c.new is Status.IDLE]
            text = f"{who}: Timeout fired" + (f", {halted[-1].name} halted" if halted else "")
        elif ev.node_id == "RetryUntilSuccessful":
            text = f"{who}: retries exhausted" + (f", {failed[-1].name} failed" if failed else "")
        elif ev.node_id in _FALLBACKS:
            text = f"{who}: every child failed" + (f", the last one {failed[-1].name}" if failed else "")
        else:
            return
        self._line(ev.time, text)

    def on_hook(self, rec: dict) -> None:
        """A result a hook decided instead of the node (`Tree.hook_decided`): always said."""
        if self.quiet or self.live:
            return
        instead = f" instead of {rec['instead_of']}" if rec.get("instead_of") else ""
        self._line(rec.get("time"), f"{rec.get('name') or rec.get('node_id')}: {rec.get('status')}{instead} "
                                    f"DECIDED BY A {str(rec.get('by', 'hook')).upper()}, not by the node")

    def on_sim_event(self, ev: dict) -> None:
        if self.quiet or self.live:
            return
        self._line(ev.get("time"), f"[{ev.get('kind')}] {ev.get('detail', '')}")

    def _line(self, t, text: str) -> None:
        self.n += 1
        self.echo(safe_line(f"{self.n:4d}. {_fmt_time(t)}  {text}"))

    def on_tick(self, tree, status) -> None:
        """Per tick: feeds the progress display (--quiet); the --live screen is `render.live`."""
        if self.progress is not None:
            self._progress(tree, status)

    def _progress(self, tree, status) -> None:
        import time as _time
        now = _time.monotonic()
        if now < self._next_progress or self.progress is None:
            return
        self._next_progress = now + 0.2
        phase = mission_phase(tree)
        now = tree.clock.now()
        self.progress(f"t={_fmt_time(now).strip()}  tick {tree.tick_count}  phase: {phase}", now,
                      self.progress_total)

    def summary(self, result) -> None:
        for line in summary_lines(_as_summary(result)):
            self.echo(line)


def _as_summary(result) -> dict[str, Any]:
    return {"status": result.status.value, "outcome": result.outcome, "ticks": result.ticks,
            "sim_time": result.sim_time, "wall_time": result.wall_time, "summary": result.summary,
            "plugin_errors": result.plugin_errors, "mission": getattr(result, "mission", True),
            "hook_decisions": getattr(result, "hook_decision_count", 0),
            "groot_control": getattr(result, "groot_control", False),
            "first_hook": (getattr(result, "hook_decisions", None) or [None])[0]}


def summary_lines(d: dict[str, Any]) -> list[str]:
    """The end-of-run summary, from a run's result or a trace's summary record (so `btrun replay`
    prints what the run printed). Waypoints are spoken of only for a tree with the mission's phases."""
    outcome, status = d.get("outcome"), d.get("status")
    head = f"outcome: {outcome}"
    if not str(outcome).startswith("tree returned"):
        head += f"  (root {status})"
    hooked = d.get("hook_decisions") or 0
    if hooked:
        head += "  (DECIDED BY A HOOK, not by the tree alone)"
    lines = ["", head]
    wall = d.get("wall_time")
    if d.get("sim_time") is not None:
        text = f"simulated time: {_fmt_time(d['sim_time']).strip()}   ticks: {d.get('ticks')}"
        if wall is not None:
            speed = d["sim_time"] / wall if wall > 0 else float("inf")
            text += f"   wall time: {wall:.2f}s ({speed:,.0f}x real time)"
        lines.append(text)
    elif d.get("ticks") is None:        # a log of BT.CPP's (.btlog) holds status changes, not ticks
        n = d.get("transitions")
        lines.append((f"status changes: {n:,}" if isinstance(n, int) else "ticks: not recorded")
                     + (f" over {d['span']:.3f}s" if isinstance(d.get("span"), float) else "")
                     + "  (the log records no ticks)")
    else:
        lines.append(f"ticks: {d.get('ticks')}" + (f"   wall time: {wall:.2f}s" if wall is not None else ""))
    s = d.get("summary") or {}
    if s:
        parts = [f"distance: {s.get('distance', 0):.0f} m"]
        survey = _survey_text(s) if d.get("mission", True) else None
        if survey is not None:
            parts.append(survey)
        battery = s.get("battery")
        # unknown is said as unknown ("battery: nan%" read like a value); a summary without one: 0%, as before
        if isinstance(battery, (int, float)) and not isinstance(battery, bool) and math.isfinite(battery):
            parts.append(f"battery: {100 * battery:.0f}%")
        else:
            parts.append("battery: 0%" if "battery" not in s else "battery: unknown")
        lines.append("   ".join(parts))
        if d.get("mission", True):
            lines += _truth_lines(s)
        faults = s.get("faults") or []
        lines.append("faults seen: " + (", ".join(faults) if faults else "none"))
        harm = _harm_text(s)
        if harm:
            lines.append("harm: " + harm)
        if s.get("unmonitored"):
            lines.append("unmonitored (the backend has no reading for them; they passed unchecked): "
                         + ", ".join(str(c) for c in s["unmonitored"]))
    for e in d.get("plugin_errors") or []:
        lines.append(f"{e.get('label', 'plugin error')}: {e['node']}: {e['message']} ({e['count']}x)")
    if hooked:
        first = d.get("first_hook")
        text = f"hook decisions: {hooked} result(s) decided by a hook instead of the node"
        if isinstance(first, dict):
            text += f" (first: {first.get('path')} {first.get('status')} at tick {first.get('tick')}, {first.get('by')})"
        text += ("; allowed by --groot-control" if d.get("groot_control") else
                 "; not asked for (no --groot-control): exit 1")
        lines.append(text)
    return lines


def _survey_text(s: dict) -> str | None:
    """The waypoints reached at the true position, and what the tree believed (a backend that
    cannot measure the true position gives only the belief, and says so)."""
    reached, believed = s.get("waypoints_reached"), s.get("waypoints_believed")
    if reached is None and believed is None:
        return None
    if reached is None:
        return f"waypoints believed: {believed} (not measured at the true position)"
    return f"waypoints reached: {reached}" + (f" (believed: {believed})" if believed is not None else "")


def _truth_lines(s: dict) -> list[str]:
    """What the simulator measured at the true position, when there is something to say: the
    waypoints missed, the navigation error (at the waypoints, and at the end before any surface
    fix), the distance from the planned track."""
    from ..run.verdict import missed_waypoints    # the verdict's own count: the line and the outcome agree
    lines = []
    tol = s.get("waypoint_tolerance")
    missed, of = missed_waypoints(s) or (0, 0)
    if missed:
        text = f"waypoints missed: {missed} of {of}"
        if s.get("waypoint_miss_max") is not None:
            text += f", by up to {s['waypoint_miss_max']:.1f} m"
        if tol is not None:
            text += f" (tolerance {tol:g} m)"
        lines.append(text)
    nav_max, nav_end = s.get("nav_error_max"), s.get("nav_error_end")
    if nav_max or nav_end:
        bits = []
        if nav_max is not None:
            bits.append(f"up to {nav_max:.1f} m at a waypoint")
        if nav_end is not None:
            bits.append(f"{nav_end:.1f} m at the end (before any surface fix)")
        lines.append("navigation error: " + ", ".join(bits))
    track = s.get("track_error_max")
    if track is not None and (missed or nav_max or nav_end):  # (a turn's overshoot alone: --json has it)
        lines.append(f"off the planned track: up to {track:.1f} m")
    return lines


def _harm_text(s: dict) -> str:
    """The harm measures worth a line: only what happened (a clean run prints nothing)."""
    parts = []
    for key, one, many in (("collisions", "collision", "collisions"),
                           ("seabed_contacts", "seabed contact", "seabed contacts"),
                           ("surfaced_under_ship", "surfacing under the ship", "surfacings under the ship")):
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


def replay(records: list[dict[str, Any]], echo: Callable[[str], None], *, quiet: bool = False,
           verbose: bool = False) -> None:
    """Print a recorded trace as the run printed it (`verbose`: as `btrun run -v` did, halts too)."""
    from ..engine.trace import StatusChange

    nar = Narrative(echo, quiet=quiet, verbose=verbose)
    head = next((r for r in records if r.get("type") == "run"), None)
    if head:
        what = f"tree {head.get('tree')}"
        if head.get("sim"):
            what += f", scenario {head.get('scenario') or 'nominal'}, seed {head.get('seed')}"
        echo(safe_line(f"replay of {head.get('file')} ({what})"))
    for r in records:
        t = r.get("type")
        if t == "status":
            ev = StatusChange(r["tick"], r["time"], r["path"], r["node_id"], r.get("name", ""),
                              Status(r["old"]), Status(r["new"]), r.get("uid", 0), r.get("kind", ""))
            nar.on_status(ev)
        elif t == "sim":
            nar.on_sim_event(r)
        elif t == "hook":
            nar.on_hook(r)
    summ = next((r for r in records if r.get("type") == "summary"), None)
    if summ:
        for line in summary_lines(summ):
            echo(safe_line(line))
    else:
        echo("(the trace has no summary: the run did not finish)")


__all__ = ["Narrative", "replay", "summary_lines", "mission_phase"]
