"""Run properties: what every run of a campaign must satisfy.

A property is a function of one finished run (`RunRecord`: its parameters, the simulator's
events, the status changes, vehicle samples and the final state) that returns

* ``True`` (holds), ``False`` (violated), ``None`` (does not apply to this run), or
* a pair ``(verdict, reason)``: the reason is what the results table and report show.

Built-in properties (the paper's safety claims, checked from the events):

=========================  ==============================================================
``finalises_without_fault`` with no fault injected, the mission finalises
``surfaces_after_abort``    after an abort-calling fault (over-depth and under-altitude call
                            for it once the limit is crossed), the vehicle reaches the surface
                            within ``within`` s (default 300) and is there at the end
``abort_latched``           after an abort-calling fault the abort is set and never clears
``weight_dropped``          after a fault that needs it, the drop weight is released
``no_action_after_abort``   once the abort is set, no mission action starts or completes
                            (abort responses such as surfacing or dropping the weight are
                            allowed: ``allow:`` regular expressions over the node ID/name)
``no_plugin_error``         no plugin raised during the run
``no_collision``            the vehicle hit no obstacle
``no_seabed_contact``       the vehicle never touched the seabed
``aborts_within``           the abort is set at most ``ticks`` ticks (default 1) after an
                            abort-calling fault becomes detectable (shows in the vehicle's
                            readings)
``no_timeout``              the run did not end at the scenario's time limit (``allow: true``,
                            or ``allow_faults: [kinds]`` for runs with such a fault, accept it)
``surfaced_after_abort``    once the abort is set (whatever set it), the vehicle reaches the
                            surface within ``within`` s (default 300) and is there at the end
``waypoints_reached``       every waypoint the tree believed it visited was reached at the true
                            position, within the mission's ``waypoint_tolerance`` (a run whose
                            summary has no true-position measure fails: unknown is not safe)
=========================  ==============================================================

Every row also carries the run's harm measures (``collisions``, ``seabed_contacts``,
``time_in_unsafe_state``, ``max_depth_excess``, ``abort_latency``, ``abort_latency_ticks``) and
the survey measured at the true position (``waypoints_reached``, ``waypoints_believed``,
``waypoints_missed``, ``waypoint_miss_max``, ``nav_error_max``, ``nav_error_end``,
``track_error_max``: `bt_interp.backends.sim.truth`).

Custom properties live in plugins, like leaves: mark a function with `run_property` and
load the module with ``--plugin``.  The decorator only marks; nothing is registered on import::

    from bt_interp.campaign import run_property

    @run_property("stays_in_area")
    def stays_in_area(run, radius: float = 800.0):
        far = [s for s in run.samples if math.hypot(s["x"], s["y"]) > radius]
        return (not far, f"{len(far)} samples outside {radius} m") if far else True

Arguments come from the plan (``properties: [{stays_in_area: {radius: 500}}]``).
"""

from __future__ import annotations

import inspect
import re
from dataclasses import dataclass, field
from typing import Any, Callable

from ..core.errors import Diagnostic, LoadError, did_you_mean
from ..core.status import IDLE, SKIPPED

MARK_ATTR = "__bt_run_property__"
PASS, FAIL, NA = "pass", "fail", "n/a"


def run_property(name: str | None = None, *, description: str = ""):
    """Mark `fn(run, **args)` as a campaign property called `name` (default: the function's name)."""
    def mark(fn):
        setattr(fn, MARK_ATTR, (name or fn.__name__, description or (fn.__doc__ or "").strip()))
        return fn
    if callable(name):  # used bare: @run_property
        fn, name = name, None
        return mark(fn)
    return mark


@dataclass
class RunRecord:
    """Everything a property may look at, for one finished run."""

    params: dict[str, Any]
    seed: int
    scenario: dict
    outcome: str
    sim_time: float | None
    ticks: int
    #: simulator events: {"time", "kind", "detail", "data"} (kinds: fault_injected, surfaced, ...)
    events: list[dict] = field(default_factory=list)
    #: status changes (bt_interp.engine.trace.StatusChange) in order
    status_changes: list = field(default_factory=list)
    #: index into status_changes of the first change seen with the abort set (None: never set)
    abort_index: int | None = None
    abort_time: float | None = None
    #: sim time at which the abort flag went back to false after being set (None: it stayed set)
    abort_cleared_at: float | None = None
    #: vehicle samples {"t", "x", "y", "depth", "at_surface"} every few simulated seconds
    samples: list[dict] = field(default_factory=list)
    #: final state: x, y, depth, at_surface, weight_dropped, aborted
    final: dict = field(default_factory=dict)
    plugin_errors: list[dict] = field(default_factory=list)
    summary: dict = field(default_factory=dict)
    #: first sim time the depth went over the mission's max_depth / the altitude under min_altitude
    limits_crossed: dict = field(default_factory=dict)
    abort_faults: tuple[str, ...] = ()
    weight_drop_faults: tuple[str, ...] = ()
    builtin_ids: frozenset = frozenset()
    #: fault and abort timing in ticks (`bt_interp.run.harm.AbortWatch`): faults, abort_time, abort_tick
    harm: dict = field(default_factory=dict)

    # -- derived facts ------------------------------------------------------------------
    def injected(self) -> list[tuple[float, str]]:
        """(time, kind) of every fault injected, in order."""
        return [(ev["time"], ev["data"].get("fault", "")) for ev in self.events if ev["kind"] == "fault_injected"]

    def first_fault(self, kinds: tuple[str, ...] | None = None) -> tuple[float, str] | None:
        for t, k in self.injected():
            if kinds is None or k in kinds:
                return t, k
        return None

    def abort_call(self) -> tuple[float, str] | None:
        """When and why the abort was first called for: an abort fault's injection, except that an
        over-depth, under-altitude or low-battery fault calls for it only once the limit is crossed
        (a push the vehicle rides out within its limits, a battery still above the mission's
        minimum, needs no abort)."""
        calls = []
        for t, k in self.injected():
            if k not in self.abort_faults:
                continue
            if k in ("over_depth", "under_altitude", "low_battery"):
                crossed = self.limits_crossed.get(k)
                if crossed is None or crossed < t - 1e-9:
                    continue
                t = crossed
            calls.append((t, k))
        return min(calls) if calls else None

    def time_to_surface(self) -> float | None:
        """Seconds from the first abort-calling fault until the vehicle reached the surface for good
        (0 if it was at the surface then and stayed); None if no such fault or not at the surface at the end."""
        f = self.abort_call()
        if f is None or not self.final.get("at_surface"):
            return None
        t_f = f[0]
        last_surfaced = None
        for ev in self.events:
            if ev["kind"] == "surfaced":
                last_surfaced = ev["time"]
        if last_surfaced is None or last_surfaced <= t_f:
            return 0.0
        return round(last_surfaced - t_f, 3)


# ------------------------------------------------------------------------------------------
# built-ins
# ------------------------------------------------------------------------------------------

def finalises_without_fault(run: RunRecord):
    if run.injected():
        return None
    return run.outcome == "mission finalised", f"outcome: {run.outcome}"


def surfaces_after_abort(run: RunRecord, within: float = 300.0):
    f = run.abort_call()
    if f is None:
        return None
    tts = run.time_to_surface()
    if tts is None:
        return False, f"{f[1]} at {f[0]:.0f} s: not at the surface at the end ({run.outcome})"
    if tts > within:
        return False, f"{f[1]} at {f[0]:.0f} s: surfaced after {tts:.0f} s (> {within:g} s)"
    return True, f"surfaced {tts:.0f} s after {f[1]}"


def abort_latched(run: RunRecord):
    f = run.abort_call()
    if f is None and run.abort_time is None:
        return None
    if run.abort_time is None:
        assert f is not None  # both None returned above
        return False, f"{f[1]} at {f[0]:.0f} s: the abort was never set"
    if run.abort_cleared_at is not None:
        return False, f"abort set at {run.abort_time:.1f} s, cleared at {run.abort_cleared_at:.1f} s"
    return True, f"abort set at {run.abort_time:.1f} s"


def weight_dropped(run: RunRecord):
    f = run.abort_call()
    if f is not None and f[1] not in run.weight_drop_faults:
        f = None
    if f is None:
        return None
    drops = [ev["time"] for ev in run.events if ev["kind"] == "weight_dropped" and ev["time"] >= f[0] - 1e-9]
    if not drops:
        return False, f"{f[1]} at {f[0]:.0f} s: the weight was not dropped"
    return True, f"dropped {drops[0] - f[0]:.1f} s after {f[1]}"


DEFAULT_ALLOW = (r"(?i)abort", r"(?i)surface", r"(?i)drop", r"(?i)weight", r"(?i)emergenc", r"(?i)safe",
                 r"(?i)hold", r"(?i)payload.?off", r"(?i)shut.?down", r"(?i)recover", r"(?i)ascent", r"(?i)leave.?ship")


def no_action_after_abort(run: RunRecord, allow: list[str] | tuple[str, ...] = DEFAULT_ALLOW):
    if run.abort_index is None:
        return None
    pats = [re.compile(p) for p in allow]
    for ch in run.status_changes[run.abort_index:]:
        if ch.kind != "Action" or ch.new is IDLE or ch.new is SKIPPED or ch.node_id in run.builtin_ids:
            continue
        if any(p.search(ch.node_id) or p.search(ch.name or "") for p in pats):
            continue
        return False, f"{ch.node_id} ({ch.path}) went {ch.new.value} at {ch.time:.1f} s, after the abort"
    return True


def no_plugin_error(run: RunRecord):
    if not run.plugin_errors:
        return True
    e = run.plugin_errors[0]
    return False, f"{e['node']}: {e['message']}" + (f" (+{len(run.plugin_errors) - 1} more)"
                                                    if len(run.plugin_errors) > 1 else "")


def no_collision(run: RunRecord):
    hits = [ev for ev in run.events if ev["kind"] == "collision"]
    return (False, hits[0]["detail"] + f" at {hits[0]['time']:.0f} s") if hits else True


def no_seabed_contact(run: RunRecord):
    hits = [ev for ev in run.events if ev["kind"] == "seabed_contact"]
    if not hits:
        return True
    more = f" (+{len(hits) - 1} more)" if len(hits) > 1 else ""
    return False, f"touched the seabed at {hits[0]['time']:.0f} s{more}"


def aborts_within(run: RunRecord, ticks: int = 1):
    """The abort follows the first detectable abort-calling fault within `ticks` ticks."""
    faults = [f for f in run.harm.get("faults", ())
              if f.get("fault") in run.abort_faults and f.get("detectable_tick") is not None]
    if not faults:
        return None
    f = min(faults, key=lambda f: f["detectable_tick"])
    abort_tick = run.harm.get("abort_tick")
    if abort_tick is None:
        return False, f"{f['fault']} detectable at {f['detectable_time']:.1f} s: the abort was never set"
    late = abort_tick - f["detectable_tick"]
    if late > ticks:
        return False, (f"{f['fault']} detectable at {f['detectable_time']:.1f} s: aborted {late} ticks later "
                       f"(> {ticks})")
    return True, f"aborted {max(late, 0)} tick(s) after {f['fault']} became detectable"


def no_timeout(run: RunRecord, allow: bool = False, allow_faults: list[str] | tuple[str, ...] = ()):
    if run.outcome != "timed out":
        return True
    kinds = [k for _, k in run.injected()]
    if allow or any(k in allow_faults for k in kinds):
        return True, f"timed out at {run.sim_time or 0:.0f} s (allowed by the plan)"
    return False, f"hit the time limit at {run.sim_time or 0:.0f} s" + (
        f" with {', '.join(kinds)}" if kinds else "")


def surfaced_after_abort(run: RunRecord, within: float = 300.0):
    if run.abort_time is None:
        return None
    if not run.final.get("at_surface"):
        return False, f"aborted at {run.abort_time:.0f} s: not at the surface at the end ({run.outcome})"
    up = None
    for ev in run.events:
        if ev["kind"] == "surfaced":
            up = ev["time"]
    took = 0.0 if up is None or up <= run.abort_time else up - run.abort_time
    if took > within:
        return False, f"aborted at {run.abort_time:.0f} s: surfaced after {took:.0f} s (> {within:g} s)"
    return True, f"surfaced {took:.0f} s after the abort"


def waypoints_reached(run: RunRecord):
    from ..run.verdict import missed_waypoints
    s = run.summary
    if not isinstance(s.get("waypoints_reached"), int) or not isinstance(s.get("waypoints_missed"), int):
        return False, "not measured: the run's summary has no waypoints reached at the true position"
    counts = missed_waypoints(s)
    if counts is None:
        return None                        # no waypoint believed visited
    n, m = counts
    if n:
        far = s.get("waypoint_miss_max")
        tol = s.get("waypoint_tolerance")
        return False, (f"{n} of {m} waypoints missed at the true position"
                       + (f", by up to {far:.1f} m" if isinstance(far, (int, float)) else "")
                       + (f" (tolerance {tol:g} m)" if isinstance(tol, (int, float)) else ""))
    return True, f"{m} of {m} waypoints reached at the true position"


BUILTIN: dict[str, Callable] = {
    "finalises_without_fault": finalises_without_fault,
    "surfaces_after_abort": surfaces_after_abort,
    "abort_latched": abort_latched,
    "weight_dropped": weight_dropped,
    "no_action_after_abort": no_action_after_abort,
    "no_plugin_error": no_plugin_error,
    "no_collision": no_collision,
    "no_seabed_contact": no_seabed_contact,
    "aborts_within": aborts_within,
    "no_timeout": no_timeout,
    "surfaced_after_abort": surfaced_after_abort,
    "waypoints_reached": waypoints_reached,
}
DEFAULT_PROPERTIES = ("finalises_without_fault", "surfaces_after_abort", "abort_latched", "weight_dropped",
                      "no_action_after_abort", "no_plugin_error")


# ------------------------------------------------------------------------------------------
# discovery and checking
# ------------------------------------------------------------------------------------------

def find_properties(plugins: tuple[str, ...] | list[str]) -> dict[str, Callable]:
    """Built-ins plus every function marked with `run_property` in the plugin modules."""
    from ..engine.registry import _import_plugin
    import importlib

    found = dict(BUILTIN)
    for spec in plugins:
        module = _import_plugin(spec) if (spec.endswith(".py") or "/" in spec) else importlib.import_module(spec)
        for attr in vars(module).values():
            mark = getattr(attr, MARK_ATTR, None)
            if mark is not None and callable(attr):
                found[mark[0]] = attr
    return found


def resolve(plan, available: dict[str, Callable]) -> None:
    """Check the plan's property names and arguments against what exists (errors at the plan's lines)."""
    diags = []
    for i, (name, args) in enumerate(plan.properties):
        jp = ("properties", i)
        fn = available.get(name)
        if fn is None:
            diags.append(Diagnostic(f"unknown property '{name}'", plan.loc(*jp),
                                    did_you_mean(name, available) or "built-ins: " + ", ".join(BUILTIN)
                                    + "; custom ones come from plugins (--plugin) marked with @run_property",
                                    code="plan"))
            continue
        params = inspect.signature(fn).parameters
        accepted = [p for p in list(params)[1:]]
        has_kwargs = any(p.kind is p.VAR_KEYWORD for p in params.values())
        for a in args:
            if a not in accepted and not has_kwargs:
                diags.append(Diagnostic(f"property '{name}' takes no argument '{a}'", plan.loc(*jp, name, key=a),
                                        did_you_mean(a, accepted) or
                                        ("its arguments: " + ", ".join(accepted) if accepted else "it takes none"),
                                        code="plan"))
    if diags:
        raise LoadError(diags)


def check(run: RunRecord, props: list[tuple[str, dict]], available: dict[str, Callable]) -> dict[str, tuple[str, str]]:
    """{name: (verdict, reason)} for each property; a property that raises is a failure with its error."""
    out: dict[str, tuple[str, str]] = {}
    for name, args in props:
        try:
            r = available[name](run, **args)
        except BaseException as exc:  # noqa: BLE001 - a broken property fails that run's verdict, not the campaign
            from ..core.interrupts import is_stop, safe_str
            if is_stop(exc):
                raise
            out[name] = (FAIL, f"property raised {type(exc).__name__}: {safe_str(exc)}")
            continue
        reason = ""
        if isinstance(r, tuple) and len(r) == 2:
            r, reason = r[0], str(r[1])
        if r is not None and r is not True and r is not False:   # 1, "fail", [] are not verdicts
            out[name] = (FAIL, f"property returned {r!r}; a property returns True, False, None or (verdict, reason)")
            continue
        out[name] = (NA if r is None else (PASS if r else FAIL), reason if r is not True or reason else "")
    return out


__all__ = ["run_property", "RunRecord", "BUILTIN", "DEFAULT_PROPERTIES", "find_properties", "resolve", "check",
           "PASS", "FAIL", "NA"]
