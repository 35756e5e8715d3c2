"""Mission plots: one picture of a run, from the records of a `--trace` file.

    plot_trace_file("leak.jsonl", "leak.png")     # btrun replay leak.jsonl --plot leak.png
    plot_records(records, "run.svg")              # records as `trace.read_jsonl` returns them
    fig = build_figure(records)                   # the matplotlib Figure, for tests and notebooks

The figure has four panels that share one story:

* **Plan view** (east right, north up, equal aspect): the planned waypoints
  (numbered), the ship and its stand-off circle, obstacles (and obstacles a fault
  injected), the anomaly region, the track coloured by mission phase, start and
  end, and markers where faults, the abort and the weight drop happened.
* **Depth** over time (positive down) with the seabed under it; altitude on the
  right-hand axis.
* **Mission phase** as coloured bands, derived from the status changes of the
  nodes whose names say which phase they are (`PHASES`, a table, not code), so a
  tree without a "Safety" subtree simply has no safety band.
* **Events**: operator messages, vehicle milestones and faults as labelled
  markers in three lanes.

matplotlib is imported inside the functions (and only its object API, never
pyplot), so `import bt_interp` stays fast and no window ever opens.
"""

from __future__ import annotations

import bisect
import io
import math
import os
import re
from dataclasses import dataclass
from typing import Any, Iterable

#: file extensions a plot can be written as
FORMATS = {".png": "png", ".svg": "svg"}


# ---------------------------------------------------------------------------------------
# mission phases
# ---------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Phase:
    """A mission phase: nodes whose (normalised) name or ID contains one of `keywords` belong to it."""

    name: str
    keywords: tuple[str, ...]
    color: str
    #: an overriding phase wins over any other running phase (safety interrupts the mission)
    override: bool = False


#: The paper's phases (Section III and the general mission-critical tree), in the
#: order they are drawn.  Names are matched lower-case with everything but letters
#: and digits removed, so "Finalisation", "finalize_mission" and "FINALISE" all match.
PHASES: tuple[Phase, ...] = (
    Phase("Safety", ("safety", "safe", "abort", "emergency", "avoid"), "#d62728", override=True),
    Phase("Preparation", ("prepar", "setup", "launch", "predive"), "#9467bd"),
    Phase("Synchronisation", ("synchron", "sync"), "#17becf"),
    Phase("Execution", ("execut", "survey", "transect", "lawnmower"), "#2ca02c"),
    Phase("Finalisation", ("final", "recover", "shutdown"), "#ff7f0e"),
)

#: colours for phases found by the fallback rule (one per SubTree)
_EXTRA_COLORS = ("#1f77b4", "#8c564b", "#e377c2", "#bcbd22", "#7f7f7f", "#aec7e8", "#98df8a", "#ffbb78")


def _norm(text: str | None) -> str:
    return re.sub(r"[^a-z0-9]", "", (text or "").lower())


def _phase_of(rec: dict, rules: Iterable[Phase]) -> Phase | None:
    if rec.get("kind") == "Condition":  # a condition never runs, and "IsSafe" is no phase
        return None
    names = (_norm(rec.get("name")), _norm(rec.get("node_id")))
    for ph in rules:
        if any(k in n for k in ph.keywords for n in names):
            return ph
    return None


@dataclass
class Segment:
    start: float
    end: float
    phase: str
    color: str


def phase_segments(records: list[dict], rules: Iterable[Phase] = PHASES) -> list[Segment]:
    """Time intervals of the mission phases, from the status records of a trace.

    A node belongs to a phase by its name (`rules`).  At any time the phase is the
    one of the running phase nodes: an overriding phase (Safety) first, else the
    deepest one.  When no node name matches any rule, each SubTree node is a phase
    of its own (named after it); when the tree has no SubTrees, each child of the
    root that has children of its own.  Times with no phase node running are gaps.
    """
    rules = tuple(rules)
    status = [r for r in records if r.get("type") == "status"]
    if not status:
        return []
    table: dict[str, Phase] = {}
    for r in status:
        ph = _phase_of(r, rules)
        if ph is not None:
            table[r["path"]] = ph
    if not table:
        table = _fallback_phases(status)
    if not table:
        return []
    end_time = _end_time(records)
    running: set[str] = set()
    changes: list[tuple[float, Phase | None]] = []

    def current() -> Phase | None:
        if not running:
            return None
        best = max(running, key=lambda p: (table[p].override, p.count("/")))
        return table[best]

    i = 0
    while i < len(status):
        t = float(status[i].get("time", 0.0))
        while i < len(status) and float(status[i].get("time", 0.0)) == t:  # one tick's changes together
            r = status[i]
            if r["path"] in table:
                if r.get("new") == "RUNNING":
                    running.add(r["path"])
                else:
                    running.discard(r["path"])
            i += 1
        ph = current()
        if not changes or changes[-1][1] is not ph:
            changes.append((t, ph))
    segs: list[Segment] = []
    for k, (t, ph) in enumerate(changes):
        t_end = changes[k + 1][0] if k + 1 < len(changes) else max(end_time, t)
        if ph is not None and t_end > t:
            if segs and segs[-1].phase == ph.name and math.isclose(segs[-1].end, t):
                segs[-1].end = t_end
            else:
                segs.append(Segment(t, t_end, ph.name, ph.color))
    return segs


def _fallback_phases(status: list[dict]) -> dict[str, Phase]:
    paths = {r["path"] for r in status}
    root_depth = min(p.count("/") for p in paths)
    subtrees = sorted({r["path"] for r in status if r.get("kind") == "SubTree" and r["path"].count("/") > root_depth},
                      key=lambda p: _first_index(status, p))
    if not subtrees:  # children of the root that are not leaves
        subtrees = sorted({r["path"] for r in status if r["path"].count("/") == root_depth + 1
                           and r.get("kind") in ("Control", "Decorator", "SubTree")},
                          key=lambda p: _first_index(status, p))
    names: dict[str, Phase] = {}
    out = {}
    for p in subtrees:
        name = next(r.get("name") or p.rsplit("/", 1)[-1] for r in status if r["path"] == p)
        if name not in names:
            names[name] = Phase(name, (), _EXTRA_COLORS[len(names) % len(_EXTRA_COLORS)])
        out[p] = names[name]
    return out


def _first_index(status: list[dict], path: str) -> int:
    return next(i for i, r in enumerate(status) if r["path"] == path)


def _end_time(records: list[dict]) -> float:
    for r in reversed(records):
        if r.get("type") == "summary" and r.get("sim_time") is not None:
            return float(r["sim_time"])
    times = [float(r["t"]) for r in records if r.get("type") == "sample"]
    times += [float(r["time"]) for r in records if r.get("type") in ("status", "sim") and "time" in r]
    return max(times, default=0.0)


# ---------------------------------------------------------------------------------------
# events
# ---------------------------------------------------------------------------------------

@dataclass
class Marker:
    time: float
    lane: str  # "operator" | "vehicle" | "fault"
    label: str
    kind: str  # what it is, for the marker style: message, lost, fault, cleared, abort, weight, ...


#: sim event kind -> (lane, marker kind); kinds not listed (commands, surfaced, ...) are not drawn
_SIM_EVENTS = {
    "message_delivered": ("operator", "message"),
    "message_lost": ("operator", "lost"),
    "autonomy_proposal": ("operator", "proposal"),
    "fault_injected": ("fault", "fault"),
    "fault_cleared": ("fault", "cleared"),
    "collision": ("fault", "collision"),
    "seabed_contact": ("fault", "collision"),
    "battery_empty": ("fault", "fault"),
    "weight_dropped": ("fault", "weight"),
    "calibration_started": ("vehicle", "milestone"),
    "compass_calibrated": ("vehicle", "milestone"),
    "payload_on": ("vehicle", "milestone"),
    "payload_off": ("vehicle", "milestone"),
    "waypoint_reached": ("vehicle", "waypoint"),
}

_STYLE = {  # marker kind -> (matplotlib marker, colour, size)
    "message": ("v", "#1f77b4", 8), "lost": ("x", "#9e9e9e", 5), "proposal": ("D", "#e377c2", 7),
    "fault": ("X", "#d62728", 10), "cleared": ("o", "#2ca02c", 7), "collision": ("X", "#000000", 9),
    "weight": ("v", "#6a1b9a", 10), "abort": ("*", "#b71c1c", 14), "milestone": ("s", "#555555", 6),
    "waypoint": ("|", "#2ca02c", 10),
}


def _short_label(ev: dict) -> str:
    kind, data = ev.get("kind"), ev.get("data") or {}
    if kind == "message_delivered":
        return str(data.get("message", ev.get("detail", ""))).split(" #")[0]
    if kind == "fault_injected":
        return str(ev.get("detail", data.get("fault", "fault")))
    if kind == "fault_cleared":
        return str(ev.get("detail", "cleared"))
    if kind == "waypoint_reached":
        return str(data.get("index", ""))
    if kind == "autonomy_proposal":
        return "alt. survey"
    return {"weight_dropped": "weight dropped", "compass_calibrated": "compass ok",
            "calibration_started": "calibrate", "payload_on": "payload on", "payload_off": "payload off",
            "seabed_contact": "seabed contact", "battery_empty": "battery empty"}.get(
        kind or "", str(ev.get("detail", kind or "")))


def event_markers(records: list[dict]) -> list[Marker]:
    """The events worth a marker: simulator events (`_SIM_EVENTS`) and the abort, i.e. the
    first time an action whose name says "abort" succeeds (SetMissionAbort)."""
    out = []
    abort_seen = False
    for r in records:  # in record order, so an abort and the weight drop it causes stay in order
        t = r.get("type")
        if t == "sim" and r.get("kind") in _SIM_EVENTS:
            lane, mk = _SIM_EVENTS[r["kind"]]
            out.append(Marker(float(r.get("time", 0.0)), lane, _short_label(r), mk))
        elif t == "status" and not abort_seen and _is_abort(r):
            abort_seen = True
            out.append(Marker(float(r.get("time", 0.0)), "fault", "abort", "abort"))
    out.sort(key=lambda m: m.time)  # stable: equal times keep the record order
    return out


def _is_abort(r: dict) -> bool:
    return (r.get("new") == "SUCCESS" and r.get("kind") == "Action"
            and "abort" in _norm(r.get("name")) + _norm(r.get("node_id")) and "not" not in _norm(r.get("name")))


def abort_time(records: list[dict]) -> float | None:
    """When an action whose name says "abort" first succeeded (SetMissionAbort); conditions
    (MissionNotAborted) and composites (SafeOrAbort) do not count."""
    for r in records:
        if r.get("type") == "status" and _is_abort(r):
            return float(r.get("time", 0.0))
    return None


# ---------------------------------------------------------------------------------------
# the figure
# ---------------------------------------------------------------------------------------

def _fmt_duration(t: float) -> str:
    if t >= 3600:
        return f"{int(t // 3600)}h{int(t % 3600 // 60):02d}m"
    if t >= 60:
        return f"{int(t // 60)}m{int(t % 60):02d}s"
    return f"{t:.1f}s"


class _Run:
    """The records of one trace, sorted into what the panels need."""

    def __init__(self, records: list[dict]):
        self.records = records
        self.run = next((r for r in records if r.get("type") == "run"), {})
        self.world: dict[str, Any] = self.run.get("world") or {}
        self.samples = [r for r in records if r.get("type") == "sample"]
        self.sim = [r for r in records if r.get("type") == "sim"]
        self.summary: dict[str, Any] = next((r for r in reversed(records) if r.get("type") == "summary"), {})
        self.end = _end_time(records)
        self.segments = phase_segments(records)
        self.markers = event_markers(records)
        self.t = [float(s["t"]) for s in self.samples]

    def position_at(self, t: float) -> tuple[float, float] | None:
        """(north, east) at time t, interpolated between samples."""
        if not self.samples:
            return None
        i = bisect.bisect_left(self.t, t)
        if i <= 0:
            s = self.samples[0]
            return float(s["x"]), float(s["y"])
        if i >= len(self.t):
            s = self.samples[-1]
            return float(s["x"]), float(s["y"])
        a, b = self.samples[i - 1], self.samples[i]
        span = self.t[i] - self.t[i - 1]
        f = (t - self.t[i - 1]) / span if span > 0 else 0.0
        return (float(a["x"]) + f * (float(b["x"]) - float(a["x"])),
                float(a["y"]) + f * (float(b["y"]) - float(a["y"])))

    def phase_at(self, t: float) -> Segment | None:
        for s in self.segments:
            if s.start <= t < s.end or (t == s.end == self.end):
                return s
        return None

    def title(self) -> str:
        name = os.path.basename(self.run.get("file") or "") or "run"
        parts = [name]
        if self.run.get("scenario"):
            parts.append(f"scenario {self.run['scenario']}")
        outcome = self.summary.get("outcome")
        if outcome:
            parts.append(f"{outcome} after {_fmt_duration(self.end)}")
        return " — ".join(parts)

    def plans(self) -> list[tuple[float, list, int]]:
        """The routes flown: (from time, waypoints, number of the first one): the world's, then each
        operator replan delivered (its waypoints are numbered after the ones reached before it)."""
        out = []
        wps = self.world.get("waypoints") or []
        if wps:
            out.append((0.0, list(wps), 1))
        reached = 0
        for r in self.sim:
            if r.get("kind") == "waypoint_reached":
                reached += 1
            elif r.get("kind") == "message_delivered" and (r.get("data") or {}).get("waypoints"):
                out.append((float(r.get("time", 0.0)), list(r["data"]["waypoints"]), reached + 1))
        return out

    def planned_count(self) -> int:
        """How many waypoints the flown routes hold: those reached before the last replan, and that plan."""
        plans = self.plans()
        if not plans:
            return 0
        _, wps, first = plans[-1]
        return first - 1 + len(wps)

    def subtitle(self) -> str:
        s = self.summary.get("summary") or {}
        bits = []
        if "distance" in s:
            bits.append(f"{s['distance']:.0f} m travelled")
        if "waypoints_reached" in s and self.summary.get("mission", True):
            n = self.planned_count()
            bits.append(f"{s['waypoints_reached']}" + (f"/{n}" if n else "") + " waypoints")
        if s.get("faults"):
            bits.append("faults: " + ", ".join(s["faults"]))
        if self.summary.get("ticks"):
            bits.append(f"{self.summary['ticks']} ticks")
        return "   ·   ".join(bits)


def build_figure(records: list[dict]):
    """The matplotlib Figure for a run's records (no pyplot, no window)."""
    from matplotlib.figure import Figure

    run = _Run(records)
    fig = Figure(figsize=(15, 8.5), layout="constrained")
    gs = fig.add_gridspec(3, 2, width_ratios=(1.0, 1.45), height_ratios=(3.0, 0.5, 1.8))
    ax_map = fig.add_subplot(gs[:, 0])
    ax_depth = fig.add_subplot(gs[0, 1])
    ax_phase = fig.add_subplot(gs[1, 1], sharex=ax_depth)
    ax_events = fig.add_subplot(gs[2, 1], sharex=ax_depth)
    _plan_view(ax_map, run)
    _depth_panel(ax_depth, run)
    _phase_panel(ax_phase, run)
    _events_panel(ax_events, run)
    ax_depth.set_xlim(0.0, max(run.end, 1.0))
    fig.suptitle(run.title(), fontsize=14, fontweight="bold")
    sub = run.subtitle()
    if sub:
        ax_depth.set_title(sub, fontsize=9, color="#555555", loc="right")
    return fig


def _plan_view(ax, run: _Run) -> None:
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle

    w = run.world
    ax.set_title("Plan view", loc="left", fontweight="bold")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    handles: list = []

    plans = run.plans()
    dropped_shown = False
    for k, (t0, wps, first) in enumerate(plans):
        # the first plan in grey; each operator replan in purple, numbered after the waypoints
        # already reached, so the numbers are the order in which they are flown; what a replan
        # dropped from the plan before it stays as a faint, unnumbered outline
        color, edge = ("#9e9e9e", "#616161") if k == 0 else ("#8e24aa", "#6a1b9a")
        kept = len(wps) if k + 1 == len(plans) else max(0, min(len(wps), plans[k + 1][2] - first))
        e = [p[1] for p in wps]
        n = [p[0] for p in wps]
        if kept < len(wps):
            ax.plot(e[max(0, kept - 1):], n[max(0, kept - 1):], linestyle=(0, (2, 3)), color="#d6d6d6",
                    linewidth=0.9, zorder=1)
            h = ax.scatter(e[kept:], n[kept:], s=18, facecolor="white", edgecolor="#c2c2c2", linewidth=0.9,
                           zorder=2, label="waypoints dropped by a replan")
            if not dropped_shown:
                dropped_shown = True
                handles.append(h)
        if kept:
            ax.plot(e[:kept], n[:kept], linestyle=(0, (4, 3)), color=color, linewidth=1.0, zorder=1)
            label = "waypoints (planned)" if k == 0 else f"waypoints (replanned at {_fmt_duration(t0)})"
            h = ax.scatter(e[:kept], n[:kept], s=28, facecolor="white", edgecolor=edge, linewidth=1.2, zorder=3,
                           label=label)
            handles.append(h)
        step = max(1, math.ceil(kept / 30))
        for i in range(0, kept, step):
            ax.annotate(str(first + i), (e[i], n[i]), textcoords="offset points", xytext=(4, 4), fontsize=8,
                        color=edge if k else "#424242", zorder=4)

    for k, (ox, oy, r) in enumerate(w.get("obstacles") or []):
        ax.add_patch(Circle((oy, ox), r, facecolor="#757575", edgecolor="#424242", alpha=0.7, zorder=2))
        if k == 0:
            handles.append(Line2D([], [], marker="o", linestyle="", color="#757575", markersize=9, label="obstacle"))
    injected = [r for r in run.sim if r.get("kind") == "fault_injected" and "radius" in (r.get("data") or {})]
    for k, r in enumerate(injected):
        d = r["data"]
        ax.add_patch(Circle((d["y"], d["x"]), d["radius"], facecolor="none", edgecolor="#d62728", hatch="///",
                            linewidth=1.2, zorder=2))
        if k == 0:
            handles.append(Line2D([], [], marker="o", linestyle="", markerfacecolor="none", color="#d62728",
                                  markersize=9, label="obstacle (injected)"))

    anomaly = w.get("anomaly")
    if anomaly:
        ax_, ay_, ar = anomaly
        ax.add_patch(Circle((ay_, ax_), ar, facecolor="#ffcc80", edgecolor="#ef6c00", alpha=0.45, zorder=1))
        handles.append(Line2D([], [], marker="o", linestyle="", markerfacecolor="#ffcc80",
                              markeredgecolor="#ef6c00", markersize=10, label="anomaly"))

    ship = w.get("ship")
    if ship:
        sx, sy = ship
        stand_off = w.get("stand_off", w.get("standoff"))
        if stand_off:
            ax.add_patch(Circle((sy, sx), float(stand_off), facecolor="none", edgecolor="#1565c0",
                                linestyle="--", linewidth=1.0, zorder=2))
            handles.append(Line2D([], [], color="#1565c0", linestyle="--", label=f"stand-off {float(stand_off):g} m"))
        h = ax.scatter([sy], [sx], marker="^", s=140, color="#0d47a1", edgecolor="white", zorder=6, label="ship")
        handles.append(h)

    if run.samples:
        pts = [(float(s["y"]), float(s["x"])) for s in run.samples]
        if run.segments and len(pts) > 1:
            segs: list[Any] = []
            colors: list[Any] = []  # one polyline per run of samples in the same phase
            for i in range(len(pts) - 1):
                seg = run.phase_at(run.t[i])
                color = seg.color if seg else "#263238"
                if colors and colors[-1] == color:
                    segs[-1].append(pts[i + 1])
                else:
                    segs.append([pts[i], pts[i + 1]])
                    colors.append(color)
            ax.add_collection(LineCollection(segs, colors=colors, linewidths=2.0, zorder=4, joinstyle="round",
                                             capstyle="round"))
            seen = []
            for s in run.segments:
                if s.phase not in seen:
                    seen.append(s.phase)
                    handles.append(Line2D([], [], color=s.color, linewidth=2.5, label=f"track: {s.phase}"))
        else:
            ax.plot([p[0] for p in pts], [p[1] for p in pts], color="#263238", linewidth=2.0, zorder=4)
            handles.append(Line2D([], [], color="#263238", linewidth=2.0, label="track"))
        handles.append(ax.scatter([pts[0][0]], [pts[0][1]], marker="o", s=90, color="#2e7d32", edgecolor="white",
                                  zorder=7, label="start"))
        handles.append(ax.scatter([pts[-1][0]], [pts[-1][1]], marker="s", s=80, color="#212121", edgecolor="white",
                                  zorder=7, label="end"))
        labelled: set[str] = set()
        for m in run.markers:
            if m.kind not in ("fault", "abort", "weight", "collision"):
                continue
            pos = run.position_at(m.time)
            if pos is None:
                continue
            marker, color, size = _STYLE[m.kind]
            legend = {"fault": "fault", "abort": "abort", "weight": "weight drop", "collision": "collision"}[m.kind]
            h = ax.scatter([pos[1]], [pos[0]], marker=marker, s=size * size * 1.6, color=color, edgecolor="white",
                           linewidth=0.8, zorder=8, label=legend if legend not in labelled else None)
            if legend not in labelled:
                labelled.add(legend)
                handles.append(h)
            if m.kind == "fault":
                ax.annotate(m.label, (pos[1], pos[0]), textcoords="offset points", xytext=(8, -10), fontsize=8,
                            color=color, fontweight="bold", zorder=9)
    elif _commanded_goals(run):
        goals = _commanded_goals(run)
        ax.plot([g[1] for g in goals], [g[0] for g in goals], marker=".", color="#263238", linewidth=1.0)
        handles.append(Line2D([], [], color="#263238", marker=".", label="commanded goals (no samples)"))
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.grid(True, color="#eeeeee", linewidth=0.8)
    ax.set_axisbelow(True)
    if handles:
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.07), fontsize=8, frameon=False,
                  ncols=3)
    else:
        ax.text(0.5, 0.5, "no world or track in this trace", transform=ax.transAxes, ha="center", color="#777777")


def _commanded_goals(run: _Run) -> list[tuple[float, float]]:
    out = []
    for r in run.sim:
        d = r.get("data") or {}
        if r.get("kind") == "command" and d.get("command") == "go_to" and len(d.get("args") or []) >= 2:
            out.append((float(d["args"][0]), float(d["args"][1])))
    return out


def _depth_panel(ax, run: _Run) -> None:
    ax.set_title("Depth", loc="left", fontweight="bold")
    ax.set_ylabel("depth (m)")
    if not run.samples:
        ax.text(0.5, 0.5, "no vehicle samples in this trace (run with --trace)", transform=ax.transAxes,
                ha="center", va="center", color="#777777")
        ax.set_ylim(1, 0)
        return
    t = run.t
    depth = [float(s["depth"]) for s in run.samples]
    seabed = [float(s["seabed"]) if s.get("seabed") is not None else math.nan for s in run.samples]
    floor = max([d for d in seabed if not math.isnan(d)] + depth) * 1.08 + 0.5
    ax.fill_between(t, seabed, floor, color="#a1887f", alpha=0.85, linewidth=0, label="seabed")
    ax.plot(t, seabed, color="#5d4037", linewidth=1.0)
    ax.axhline(0.0, color="#64b5f6", linewidth=1.0)
    ax.plot(t, depth, color="#0d47a1", linewidth=1.8, label="depth")
    for m in run.markers:
        if m.kind in ("fault", "abort"):
            ax.axvline(m.time, color=_STYLE[m.kind][1], linestyle=":", linewidth=1.0)
    ax.set_ylim(floor, -0.05 * floor)  # inverted: depth positive down
    ax.grid(True, color="#eeeeee", linewidth=0.8)
    ax.set_axisbelow(True)
    ax.tick_params(labelbottom=False)
    alt = [(ti, float(s["altitude"])) for ti, s in zip(t, run.samples) if s.get("altitude") is not None]
    lines, labels = ax.get_legend_handles_labels()
    if alt:
        ax2 = ax.twinx()
        ax2.plot([a[0] for a in alt], [a[1] for a in alt], color="#43a047", linewidth=0.9, alpha=0.8,
                 label="altitude")
        ax2.set_ylabel("altitude (m)", color="#2e7d32")
        ax2.tick_params(axis="y", colors="#2e7d32")
        ax2.set_ylim(0, max(a[1] for a in alt) * 1.15 + 0.5)
        l2, lab2 = ax2.get_legend_handles_labels()
        lines, labels = lines + l2, labels + lab2
    ax.legend(lines, labels, loc="lower left", fontsize=8, framealpha=0.9, ncols=3)


def _phase_panel(ax, run: _Run) -> None:
    ax.set_title("Mission phase", loc="left", fontweight="bold", fontsize=10)
    ax.set_yticks([])
    ax.set_ylim(0, 1)
    ax.tick_params(labelbottom=False)
    for sp in ("top", "right", "left"):
        ax.spines[sp].set_visible(False)
    if not run.segments:
        ax.text(0.5, 0.5, "no phases found (no status records, or no node names a phase)",
                transform=ax.transAxes, ha="center", va="center", color="#777777", fontsize=9)
        return
    span = max(run.end, 1.0)
    for s in run.segments:
        ax.broken_barh([(s.start, s.end - s.start)], (0.05, 0.9), facecolors=s.color, alpha=0.85,
                       edgecolor="white", linewidth=0.5, label=s.phase)
        frac = (s.end - s.start) / span
        label = next((text for text in (s.phase, s.phase[:4] + ".") if frac > 0.009 * len(text) + 0.01), None)
        if label:  # the label fits in the band (else the plan view's legend names the colour)
            ax.text((s.start + s.end) / 2, 0.5, label, ha="center", va="center", fontsize=9, color="white",
                    fontweight="bold", clip_on=True)


_LANES = ("operator", "vehicle", "fault")
_LANE_TITLES = {"operator": "operator", "vehicle": "vehicle", "fault": "faults"}


def _events_panel(ax, run: _Run) -> None:
    ax.set_title("Events", loc="left", fontweight="bold", fontsize=10)
    ax.set_xlabel("simulated time (s)")
    ax.set_yticks(range(len(_LANES)), [_LANE_TITLES[lane] for lane in _LANES])
    ax.set_ylim(-0.5, len(_LANES) - 0.05)
    ax.grid(True, axis="x", color="#eeeeee", linewidth=0.8)
    for y in range(len(_LANES)):
        ax.axhline(y, color="#e0e0e0", linewidth=0.8, zorder=0)
    span = max(run.end, 1.0)
    seen: set[str] = set()
    # labels that would overlap go up a level (greedy, per lane); widths estimated in data units
    per_char = span * 7.0 / 820.0  # ~7 px a character at 7.5 pt on an ~820 px wide panel
    level_end: dict[str, list[float]] = {lane: [] for lane in _LANES}
    many_wps = len([k for k in run.markers if k.kind == "waypoint"]) > 25
    for m in run.markers:
        y = _LANES.index(m.lane)
        marker, color, size = _STYLE[m.kind]
        name = {"message": "operator message", "lost": "message lost", "proposal": "autonomy proposal",
                "fault": "fault", "cleared": "fault cleared", "collision": "collision", "weight": "weight drop",
                "abort": "abort", "milestone": "vehicle step", "waypoint": "waypoint reached"}[m.kind]
        ax.plot([m.time], [y], marker=marker, color=color, markersize=size, linestyle="",
                label=name if name not in seen else None, zorder=3)
        seen.add(name)
        if m.kind == "lost" or (m.kind == "waypoint" and many_wps):
            continue
        ends = level_end[m.lane]
        level = next((i for i, e in enumerate(ends) if e < m.time), len(ends))
        if level >= 4:  # crowded: reuse the level that frees first
            level = min(range(len(ends)), key=lambda i: ends[i])
        end = m.time + (len(m.label) + 1.5) * per_char
        if level < len(ends):
            ends[level] = end
        else:
            ends.append(end)
        right = m.time + (len(m.label) + 1) * per_char > span  # would run off the right edge
        ax.annotate(m.label, (m.time, y), textcoords="offset points", xytext=(-3 if right else 3, 5 + 9 * level),
                    ha="right" if right else "left", fontsize=7.5,
                    color=color if m.kind not in ("milestone", "waypoint") else "#424242",
                    fontweight="bold" if m.kind in ("fault", "abort", "weight") else "normal", zorder=4)
    if not run.markers:
        ax.text(0.5, 0.5, "no events", transform=ax.transAxes, ha="center", va="center", color="#777777")
    else:
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.32), ncols=6, fontsize=7.5, frameon=False)


# ---------------------------------------------------------------------------------------
# writing
# ---------------------------------------------------------------------------------------

def _format_for(out: str) -> str:
    ext = os.path.splitext(out)[1].lower()
    fmt = FORMATS.get(ext)
    if fmt is None:
        got = f"'{ext}'" if ext else "no extension"
        raise ValueError(f"cannot write a plot to '{out}': {got} is not a plot format (use .png or .svg)")
    return fmt


#: matplotlib's own savefig settings under which `save_png` writes what savefig writes
_SAVEFIG_DEFAULTS = {"savefig.facecolor": "auto", "savefig.edgecolor": "auto", "savefig.transparent": False,
                     "savefig.bbox": None, "savefig.orientation": "portrait"}


def save_png(fig, out, *, dpi: float | None = None, metadata: dict | None = None) -> None:
    """Write `fig` as a PNG, the same bytes as ``fig.savefig(out, dpi=dpi, metadata=metadata)``,
    in one drawing pass: savefig with a layout engine draws the whole figure twice (once, not
    rendered, to lay it out); this draws it once, laid out on the way.  Under savefig settings
    of a matplotlibrc other than the defaults (a background, a tight box), it is savefig."""
    import matplotlib as mpl
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.image import imsave

    rc: Any = mpl.rcParams
    if dpi is None:
        dpi = fig.dpi if rc["savefig.dpi"] == "figure" else rc["savefig.dpi"]
    buf = io.BytesIO()
    if any(rc[k] != v for k, v in _SAVEFIG_DEFAULTS.items()):
        fig.savefig(buf, format="png", dpi=dpi, metadata=metadata)
        _write(out, buf)
        return
    old = fig.dpi
    fig.dpi = dpi
    try:
        canvas = FigureCanvasAgg(fig)
        canvas.draw()
        imsave(buf, canvas.buffer_rgba(), format="png", origin="upper", dpi=fig.dpi, metadata=metadata)
    finally:
        fig.dpi = old
    _write(out, buf)


def _write(out: Any, buf: io.BytesIO) -> None:
    """The picture to `out`: a path through `bt_interp.core.safewrite` (whole, never through a link), or a
    file object as it is."""
    if isinstance(out, (str, os.PathLike)):
        from ..core.safewrite import write_bytes
        write_bytes(out, buf.getvalue())
    else:
        out.write(buf.getvalue())


def plot_records(records: list[dict], out: str) -> None:
    """Write the picture of a run (records of a `--trace` file) to `out` (.png or .svg)."""
    fmt = _format_for(out)
    fig = build_figure(records)
    if fmt == "png":
        save_png(fig, out, dpi=110, metadata={"Software": "bt_interp"})
    else:
        buf = io.BytesIO()
        fig.savefig(buf, format=fmt, dpi=110)
        _write(out, buf)


def plot_trace_file(path: str, out: str) -> None:
    """`btrun replay TRACE --plot OUT` / `btrun run --trace TRACE --plot OUT`."""
    from ..engine.trace import read_jsonl

    _format_for(out)  # fail before reading a large trace
    plot_records(read_jsonl(path), out)


def result_records(result) -> list[dict]:
    """A RunResult as trace-shaped records: its simulator events and summary always; vehicle
    samples, the world and status changes when the result carries them (`samples`, `world`,
    `status_events` attributes), so a run without --trace plots what it can."""
    records: list[dict] = []
    world = getattr(result, "world", None)
    records.append({"type": "run", "file": getattr(result, "file", None), "world": world})
    for ev in getattr(result, "status_events", None) or ():
        records.append(ev if isinstance(ev, dict) else ev.as_dict())
    records += [{"type": "sim", **ev} for ev in result.events]
    records += [{"type": "sample", **s} for s in getattr(result, "samples", None) or ()]
    records.sort(key=lambda r: float(r.get("time", r.get("t", 0.0)) or 0.0))
    records.append({"type": "summary", "status": getattr(result.status, "value", str(result.status)),
                    "outcome": result.outcome, "ticks": result.ticks, "sim_time": result.sim_time,
                    "summary": result.summary, "plugin_errors": result.plugin_errors})
    return records


def plot_result(result, out: str) -> None:
    """The picture of a run without a trace file (`btrun run --plot` without --trace)."""
    plot_records(result_records(result), out)


__all__ = ["PHASES", "Phase", "Segment", "Marker", "phase_segments", "event_markers", "abort_time",
           "build_figure", "plot_records", "save_png", "plot_trace_file", "plot_result", "result_records"]
