"""Running a tree file end to end: backend, clock, plugins, trace, narrative, summary.

`btrun FILE` and the campaign runner both go through `run_file`, so a run gives the
same answer from the CLI, from Python and on a campaign worker.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

from ..core.errors import BTError
from ..core.mission import FAILURE_WORDS, SUCCESS_WORDS, MissionHook, MissionState
from .observer import RunObserver
from ..engine.registry import Registry
from ..core.status import RUNNING, SUCCESS, Status
from ..engine.trace import JsonlTrace, StatusChange


@dataclass
class RunOptions:
    file: str
    tree_id: str | None = None
    plugins: tuple[str, ...] = ()
    default_plugins: bool = True
    sim: bool = False
    scenario: str | None = None
    #: a scenario given as data (a campaign's variation); wins over `scenario`
    scenario_data: dict[str, Any] | None = None
    seed: int | None = None
    backend: str | None = None  # MODULE:FACTORY
    ticks: int | None = None
    rate: float = 10.0
    trace: str | None = None
    strict: bool = False
    realtime: float | None = None  # slow a simulation down to FACTOR x real time
    time_limit: float | None = None  # simulated seconds
    surface_hold: float = 30.0  # the AUV mission hook's: an aborted vehicle surfaced this long ends the run
    sample_every: float = 1.0  # vehicle state samples in the trace, simulated seconds
    #: SIGINT, SIGTERM and SIGHUP halt the tree and end the run (`bt_interp.core.interrupts`); a
    #: campaign worker, whose coordinator decides when to stop, turns this off
    signals: bool = True
    #: refuse (a usage error) to run a tree whose plugins take a `vehicle` without --sim/--backend
    need_backend: bool = False
    #: a synchronous plugin call longer than this many tick periods is reported (once per node)
    overrun_factor: float = 10.0
    #: holds the run to real time and pauses it (`bt_interp.run.pacing.Pacer`; --live passes its own)
    pacer: Any = None
    connect: str | None = None  # --connect: read by the backends that declare it (BackendFactory.options)
    vehicle_config: str | None = None  # --vehicle-config: the same
    mission: str | None = None  # --mission FILE: the mission parameters (bt_interp.backends.mission_file)
    #: folders besides the tree's (and the scenario's) own whose files they may refer to
    include_roots: tuple[str, ...] = ()
    #: hooks may decide results (btrun --groot-control): a hook-decided result keeps the tree's exit code
    groot_control: bool = False


@dataclass
class RunResult:
    status: Status
    outcome: str
    ticks: int
    sim_time: float | None
    wall_time: float
    summary: dict[str, Any] = field(default_factory=dict)
    plugin_errors: list[dict[str, Any]] = field(default_factory=list)
    events: list[dict[str, Any]] = field(default_factory=list)
    aborted: bool = False
    #: the tree is one of its mission hook's missions (`MissionHook.is_mission`; the AUV's: it has the
    #: mission's phases): the summary speaks of waypoints
    mission: bool = False
    #: the signal that ended the run ("SIGTERM"), or None
    signal: str | None = None
    #: synchronous plugin calls that overran the tick period: {"node", "where", "seconds", "period"}
    overruns: list[dict[str, Any]] = field(default_factory=list)
    #: abort and fault timing for the harm measures: faults [{"fault", "time", "tick",
    #: "detectable_time", "detectable_tick"}], abort_time, abort_tick (see `harm.AbortWatch`)
    harm: dict[str, Any] = field(default_factory=dict)
    #: results a hook decided instead of a node (`Tree.hook_decisions`), and how many there were
    hook_decisions: list[dict[str, Any]] = field(default_factory=list)
    hook_decision_count: int = 0
    #: hooks were allowed to decide results (`RunOptions.groot_control`)
    groot_control: bool = False
    #: the mission hook's verdict (`bt_interp.core.mission`), and its words before any measure changed
    #: them; None: the outcome is the tree's own result or the run's (tick limit, timed out ...)
    mission_state: MissionState | None = None
    mission_words: str | None = None

    @property
    def exit_code(self) -> int:
        if self.signal is None and self.hook_decision_count and not self.groot_control:
            return 1  # the verdict is not the tree's own, and nobody asked for that
        from .verdict import run_exit_code   # 0, 1, 4 a safe abort, 5 finalised but not achieved, 128 + N
        return run_exit_code(self.outcome, self.signal, self.mission_state, self.mission_words)


def make_registry(plugins: Sequence[str] = (), default_plugins: bool = True) -> Registry:
    reg = Registry()
    if default_plugins:
        reg.load_entry_points(replaced_by=plugins)  # a plugin given replaces the installed one of its name
    for p in plugins:
        reg.load_plugin(p)
    return reg


def run_file(opts: RunOptions, *, observer: RunObserver | None = None, registry: Registry | None = None,
             on_event: Callable[[StatusChange], None] | None = None,
             on_sim_event: Callable[[dict[str, Any]], None] | None = None,
             on_plugin_error: Callable[[BTError], None] | None = None,
             on_tick: Callable[[Any, Status], None] | None = None,
             on_overrun: Callable[[dict[str, Any]], None] | None = None,
             on_tree: Callable[[Any], None] | None = None) -> RunResult:
    """Load `opts.file` and fly it to the end, telling `observer` (a `RunObserver`) what happens.
    With `opts.signals` (the default), SIGINT, SIGTERM and SIGHUP end the run as Ctrl-C does: the
    tree is halted (actions clean up), the trace gets its summary record (``"signal": "SIGTERM"``)
    and `RunResult.exit_code` is 128 + the signal.

    The keyword callbacks (``on_event`` ... ``on_tree``) are deprecated: an observer's methods of
    the same names (``on_event`` is `RunObserver.on_status`) replace them."""
    from contextlib import nullcontext

    from ..core.interrupts import SignalState, handle_signals
    from .observer import CallbackObserver, hooks_of
    old: dict[str, Any] = {name: fn for name, fn in (("on_event", on_event), ("on_sim_event", on_sim_event),
                                     ("on_plugin_error", on_plugin_error), ("on_tick", on_tick),
                                     ("on_overrun", on_overrun), ("on_tree", on_tree)) if fn is not None}
    if old:
        if observer is not None:
            raise TypeError("run_file: give observer= or the old callbacks (" + ", ".join(old) + "), not both")
        import warnings
        warnings.warn(f"run_file({', '.join(k + '=...' for k in old)}) is deprecated: pass "
                      "observer=RunObserver() with those methods (on_event is on_status; bt_interp.run.observer)",
                      DeprecationWarning, stacklevel=2)
        observer = CallbackObserver(**old)
    hooks = hooks_of(observer)
    guard = handle_signals() if opts.signals else nullcontext(SignalState())
    with guard as sig:
        try:
            return _run_file(opts, sig, hooks, registry)
        finally:
            sig.armed = False


def _run_file(opts: RunOptions, sig: Any, hooks: Any, registry: Registry | None) -> RunResult:
    on_event, on_sim_event, on_plugin_error = hooks.on_status, hooks.on_sim_event, hooks.on_plugin_error
    on_tick, on_overrun, on_tree = hooks.on_tick, hooks.on_overrun, hooks.on_tree
    from ..api import load
    from ..engine.clock import WallClock
    from ..core.interrupts import Interrupted

    registry = registry or make_registry(opts.plugins, opts.default_plugins)
    blackboard: dict[str, Any] = {}
    from ..backends import open_backend
    from ..backends.base import features_of
    sim: Any = open_backend(opts)  # --sim, --backend NAME (entry points) or MODULE:FACTORY; None: no backend
    features = features_of(sim)  # what it declares beyond the protocol (backends.base.BACKEND_FEATURES)
    if sim is not None:
        vehicle, clock = sim.vehicle, sim.clock
        if "mission" in features:
            blackboard.update(sim.mission or {})
        if opts.time_limit is not None:
            sim.time_limit = opts.time_limit
    else:
        from ..backends.base import NullVehicle
        vehicle, clock = NullVehicle(), WallClock()
    try:
        tree = load(opts.file, registry, tree_id=opts.tree_id, backend=vehicle, clock=clock, strict=opts.strict,
                    blackboard=blackboard, include_roots=opts.include_roots)
        if sim is None and opts.need_backend:
            _refuse_without_backend(tree, registry, opts.file)
        if sim is not None:
            from ..backends.mission_file import refuse_missing_parameters
            refuse_missing_parameters(tree, opts.file, bool(opts.sim))
            if "start" in features:
                sim.start()   # a live link: connect only now, before the first tick
    except BaseException:
        if "close" in features:
            sim.close()
        raise

    from ..core.mission import MissionContext, choose_hook
    mission = choose_hook(registry.mission_hooks, sim.mission_hook if "mission_hook" in features else None,
                          MissionContext(tree=tree, vehicle=vehicle if sim is not None else None, options=opts))
    if on_tree is not None:  # before the first tick (btrun --groot / --log attach here)
        on_tree(tree)
    trace = JsonlTrace(opts.trace) if opts.trace else None
    events: list[dict[str, Any]] = []
    result = None
    watch = None
    abort_watch = None
    try:
        try:
            if trace is not None:
                trace.record({"type": "run", "file": opts.file, "tree": tree.tree_id, "sim": bool(sim),
                              # the effective scenario and seed, not only what was asked: a replay
                              # says what ran
                              "scenario": _scenario_name(sim, opts, features),
                              "seed": sim.seed if "scenario" in features else opts.seed,
                              "rate": opts.rate,
                              "world": _world_record(sim.world if sim is not None else None)})
                tree.add_listener(trace)
                tree.add_decision_listener(trace.record)
            if on_event is not None:
                tree.add_listener(on_event)
            if on_plugin_error is not None:
                tree.add_error_listener(on_plugin_error)
            from .harm import AbortWatch
            abort_watch = AbortWatch(tree, sim, aborted=mission.aborted)
            if "events" in features:
                def sim_event(ev: dict[str, Any]) -> None:
                    events.append(ev)
                    abort_watch.on_sim_event(ev)
                    if trace is not None:
                        trace.record({"type": "sim", "tick": tree.tick_count, **ev})
                    if on_sim_event is not None:
                        on_sim_event(ev)
                sim.add_listener(sim_event)
            from .overrun import OverrunWatch
            watch = OverrunWatch(tree, 1.0 / opts.rate, opts.overrun_factor, on_overrun)
            # the abort latency is a simulator measure: no per-tick watch without one
            result = _loop(tree, sim, opts, trace, abort_watch.chain(on_tick) if sim is not None else on_tick,
                           watch, mission, features, hooks)
            watch.close()                     # judges a call that was still running at the end
            result.overruns = list(watch.overruns)
        except (KeyboardInterrupt, Interrupted):
            # the signal came outside the tick loop (setting up, writing the trace): same ending
            if tree.status is RUNNING:
                tree.halt()
            result = _result(tree, sim, tree.status, "interrupted", tree.tick_count, 0.0, [], mission, features)
        except BaseException as exc:
            # a strict-mode plugin error, a campaign's wall limit: the trace still says how it ended
            if trace is not None:
                from ..core.interrupts import safe_str
                trace.record({"type": "summary", "status": tree.status.value, "outcome": _ended_by(exc),
                              "ticks": tree.tick_count, "error": f"{type(exc).__name__}: {safe_str(exc)}"})
            raise
        sig.armed = False                     # a signal from now on is noted, not raised: the record gets written
        if sig.first is not None:
            if result.ticks and result.outcome != "interrupted" and result.status is not RUNNING:
                result.signal = sig.name      # it came after the tree had finished: keep the outcome
            else:
                result.outcome, result.signal = "interrupted", sig.name
                result.mission_state = None
        result.events = events
        result.hook_decisions, result.hook_decision_count = list(tree.hook_decisions), tree.hook_decision_count
        result.groot_control = opts.groot_control
        if abort_watch is not None:
            abort_watch.finish(result)
        from .verdict import judge         # the waypoints missed at the true position
        result.outcome = judge(result.outcome, result.summary)
        if trace is not None:
            rec = {"type": "summary", "status": result.status.value, "outcome": result.outcome,
                   "ticks": result.ticks, "sim_time": result.sim_time, "summary": result.summary,
                   "plugin_errors": result.plugin_errors, "wall_time": result.wall_time,
                   "mission": result.mission}
            if result.signal is not None:
                rec["signal"] = result.signal
            if result.overruns:
                rec["overruns"] = result.overruns
            if result.hook_decision_count:
                rec["hook_decisions"] = result.hook_decision_count
                rec["groot_control"] = result.groot_control
            trace.record(rec)
        if hooks.on_end is not None:
            hooks.on_end(result)
        return result
    finally:
        if watch is not None:
            watch.close()
        if tree.status is RUNNING:
            tree.halt()
        if trace is not None:
            trace.close()
        if "close" in features:
            sim.close()  # a live link (MAVLink) stops its thread


def _scenario_name(sim: Any, opts: RunOptions, features: frozenset[str]) -> str | None:
    if sim is None:
        return None
    name = sim.scenario.name if "scenario" in features else None
    if name:
        return str(name)
    if opts.scenario_data is not None:
        return str(opts.scenario_data.get("name") or "(campaign variation)")
    return opts.scenario or ("nominal" if opts.sim else None)


def _ended_by(exc: BaseException) -> str:
    from ..core.errors import NodeExecutionError
    if isinstance(exc, NodeExecutionError):
        return f"{exc.label} (strict)"  # "plugin error (strict)", "port error (strict)", ...
    from ..core.interrupts import RunStop
    if isinstance(exc, RunStop):
        return "stopped"
    from ..core.mission import MissionHookError
    if isinstance(exc, MissionHookError):
        return "mission hook error"
    return "internal error"


def _refuse_without_backend(tree: Any, registry: Registry, file: str) -> None:
    """A usage error when the tree's plugin leaves take a `vehicle` and no backend was chosen."""
    from ..core.errors import LoadError
    needing: list[Any] = []
    for n in tree.nodes:
        nt = registry.get(n.node_id)
        if nt is not None and "vehicle" in nt.context_params and n.node_id not in [x.node_id for x in needing]:
            needing.append(n)
    if needing:
        names = ", ".join(f"'{n.node_id}'" for n in needing[:4]) + (" ..." if len(needing) > 4 else "")
        first = needing[0]
        raise LoadError(f"the tree's nodes {names} drive a vehicle, and no backend was chosen",
                        first.loc, hint="add --sim (the built-in simulator) or --backend MODULE:FACTORY; "
                        "without either there is no vehicle to drive", code="usage")


def _world_record(w: Any) -> Any:
    if w is None:
        return None
    if hasattr(w, "as_dict"):
        return _jsonable(w.as_dict())
    rec = {}
    for name in ("ship", "obstacles", "anomaly", "waypoints", "start", "stand_off"):
        if hasattr(w, name):
            rec[name] = _jsonable(getattr(w, name))
    return rec


def _jsonable(v: Any) -> Any:
    if isinstance(v, (str, int, float, bool)) or v is None:
        return v
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if hasattr(v, "__dict__"):
        return {k: _jsonable(x) for k, x in vars(v).items() if not k.startswith("_")}
    if hasattr(v, "_asdict"):
        return _jsonable(v._asdict())
    return str(v)


class _SleepPacer:
    def __init__(self, seconds: float):
        self.seconds = seconds

    def wait(self, _sim_next: float) -> None:
        time.sleep(self.seconds)


def _loop(tree: Any, sim: Any, opts: RunOptions, trace: JsonlTrace | None,
          on_tick: Callable[[Any, Status], None] | None, watch: Any, mission: MissionHook,
          features: frozenset[str], hooks: Any) -> RunResult:
    period = 1.0 / opts.rate
    clock = tree.clock
    pacer = opts.pacer
    if pacer is None and opts.realtime and sim is not None:
        from .pacing import Pacer
        pacer = Pacer(opts.realtime)
    elif pacer is None and opts.realtime:  # a wall-clock run: the old extra sleep per tick
        pacer = _SleepPacer(period / opts.realtime)
    wall0 = time.perf_counter()
    next_sample = 0.0
    sampled = 0  # the tick of the last sample
    outcome = None
    verdict = None
    s = RUNNING
    n = 0
    pending = watch.pending if watch is not None else None
    # what stays the same for the whole run, looked up once (the loop runs every tick)
    tick, sleep, blackboard, max_ticks = tree.tick, clock.sleep, tree.blackboard, opts.ticks
    on_sample, on_mission = hooks.on_sample, hooks.on_mission
    sampling = sim is not None and (trace is not None or on_sample is not None)
    expiry = "expiry" in features
    mission_state, may_end, undecided = mission.state, mission.may_end, MissionState.RUNNING
    told = undecided  # the state the observer was last told of
    try:
        while True:
            s = tick()
            n += 1
            if pending:
                watch.flush()
            state = mission_state(s)           # the mission hook's rules (the AUV's surface hold)
            if state is not told and on_mission is not None:
                told = state
                on_mission(state)
            if on_tick is not None:
                on_tick(tree, s)
            if sampling and clock.now() >= next_sample:
                _sample(sim, trace, on_sample, n)
                sampled = n
                next_sample = clock.now() + opts.sample_every
            if s is not RUNNING:
                break
            if max_ticks is not None and n >= max_ticks:
                outcome = "tick limit"
                break
            if state is not undecided and may_end(state, clock.now()):
                verdict = state
                break
            if expiry and sim.expired:
                outcome = "timed out"
                break
            if pacer is not None:
                pacer.wait(clock.now() + period)
            sleep(period)
    except KeyboardInterrupt:
        tree.halt()
        outcome = "interrupted"
    if sampling and n and sampled != n:
        # the vehicle's state on the last tick: a trace ends on what the vehicle did at the end, not up to
        # a sample period before it (the last second of an ascent, a run cut by its tick limit)
        _sample(sim, trace, on_sample, n)
    wall = time.perf_counter() - wall0
    return _result(tree, sim, s, outcome, n, wall, watch.overruns if watch is not None else [], mission, features,
                   verdict)


def _sample(sim: Any, trace: Any, on_sample: Any, n: int) -> None:
    sample = sim.sample()
    if trace is not None:
        trace.record({"type": "sample", "tick": n, **sample})
    if on_sample is not None:
        on_sample(sample)


def _result(tree: Any, sim: Any, s: Status, outcome: str | None, n: int, wall: float, overruns: list[Any],
            mission: MissionHook, features: frozenset[str], verdict: MissionState | None = None) -> RunResult:
    from ..core.mission import tree_outcome
    clock = tree.clock
    aborted = mission.aborted()
    if outcome is None and verdict is None:
        state = mission.state(s) if s is SUCCESS else MissionState.RUNNING  # FAILURE: always the tree's
        if state is MissionState.RUNNING:
            outcome = tree_outcome(s)
        else:
            verdict = state
    words = mission.outcome(verdict) if verdict is not None else None
    if words is not None:
        outcome = words
    if s is RUNNING:
        tree.halt()
    summary = sim.summary() if "summary" in features else {}
    mission.summarise(summary)
    errors = [{"node": path, "message": rec.error.message, "count": rec.count,
               "label": rec.error.label,   # a NodeExecutionError's: "plugin error", "port error" ...
               "where": rec.error.loc.format() if rec.error.loc else None}
              for path, rec in tree.plugin_errors.items()]
    assert outcome is not None
    return RunResult(status=s, outcome=outcome, ticks=n, sim_time=clock.now() if sim is not None else None,
                     wall_time=wall, summary=summary, plugin_errors=errors, aborted=aborted,
                     mission=mission.is_mission, overruns=list(overruns), mission_state=verdict, mission_words=words)


__all__ = ["RunOptions", "RunResult", "RunObserver", "run_file", "make_registry", "SUCCESS_WORDS", "FAILURE_WORDS"]
