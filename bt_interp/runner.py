"""Running a tree file end to end: backend, clock, plugins, trace, narrative, summary.

`btrun FILE` and the campaign runner both go through `run_file`, so a run gives the
same answer from the CLI, from Python and on a campaign worker.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable

from .errors import BTError
from .registry import Registry
from .status import FAILURE, RUNNING, SUCCESS, Status
from .trace import JsonlTrace, StatusChange

#: blackboard key the AUV plugins latch when the mission is aborted
ABORT_KEY = "mission_aborted"


@dataclass
class RunOptions:
    file: str
    tree_id: str | None = None
    plugins: tuple[str, ...] = ()
    default_plugins: bool = True
    sim: bool = False
    scenario: str | None = None
    #: a scenario given as data (a campaign's variation); wins over `scenario`
    scenario_data: dict | None = None
    seed: int | None = None
    backend: str | None = None  # MODULE:FACTORY
    ticks: int | None = None
    rate: float = 10.0
    trace: str | None = None
    strict: bool = False
    realtime: float | None = None  # slow a simulation down to FACTOR x real time
    time_limit: float | None = None  # simulated seconds
    surface_hold: float = 30.0  # an aborted vehicle that stays surfaced this long ends the run
    sample_every: float = 1.0  # vehicle state samples in the trace, simulated seconds
    connect: str | None = None  # --backend mavlink: the connection string
    vehicle_config: str | None = None  # --backend mavlink: the vehicle mapping file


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

    @property
    def exit_code(self) -> int:
        return 0 if self.outcome in ("mission finalised", "success") else 1


def make_registry(plugins=(), default_plugins: bool = True) -> Registry:
    reg = Registry()
    if default_plugins:
        reg.load_entry_points()
    for p in plugins:
        reg.load_plugin(p)
    return reg


def run_file(opts: RunOptions, *, on_event: Callable[[StatusChange], None] | None = None,
             on_sim_event: Callable[[dict], None] | None = None,
             on_plugin_error: Callable[[BTError], None] | None = None,
             on_tick: Callable[[Any, Status], None] | None = None,
             registry: Registry | None = None,
             on_tree: Callable[[Any], None] | None = None) -> RunResult:
    from .api import load
    from .clock import WallClock

    registry = registry or make_registry(opts.plugins, opts.default_plugins)
    sim: Any = None  # the simulator, or any backend shaped like it (--backend)
    blackboard: dict[str, Any] = {}
    if opts.sim or opts.backend:
        from .backends.sim import Simulator, load_scenario
        scenario: Any
        if opts.scenario_data is not None:
            scenario = opts.scenario_data
        elif opts.scenario or opts.sim:
            scenario = load_scenario(opts.scenario or "nominal")
        else:
            scenario = None
        if opts.sim:
            sim = Simulator(scenario, seed=opts.seed)
        elif opts.backend == "mavlink":
            from .backends.mavlink import MavlinkBackend, load_vehicle_config
            data = scenario.as_dict() if hasattr(scenario, "as_dict") else dict(scenario or {})
            sim = MavlinkBackend(opts.connect or "tcp:127.0.0.1:5760", load_vehicle_config(opts.vehicle_config),
                                 data)
        else:
            # --backend MODULE:FACTORY: FACTORY(scenario_dict, seed), shaped like the simulator
            from .backends import create_backend
            data = scenario.as_dict() if hasattr(scenario, "as_dict") else dict(scenario or {})
            sim = create_backend(opts.backend or "", data, opts.seed or 0)  # set: not --sim
        vehicle, clock = sim.vehicle, sim.clock
        mission = getattr(sim, "mission", None) or {}
        blackboard.update(mission)
        if opts.time_limit is not None:
            sim.time_limit = opts.time_limit
    else:
        from .backends.base import NullVehicle
        vehicle, clock = NullVehicle(), WallClock()
    try:
        tree = load(opts.file, registry, tree_id=opts.tree_id, backend=vehicle, clock=clock, strict=opts.strict,
                    blackboard=blackboard)
    except BaseException:
        if hasattr(sim, "close"):
            sim.close()
        raise

    if on_tree is not None:  # before the first tick (btrun --groot / --log attach here)
        on_tree(tree)
    trace = JsonlTrace(opts.trace) if opts.trace else None
    events: list[dict] = []
    try:
        if trace is not None:
            trace.record({"type": "run", "file": opts.file, "tree": tree.tree_id, "sim": bool(sim),
                          "scenario": opts.scenario, "seed": opts.seed, "rate": opts.rate,
                          "world": _world_record(sim)})
            tree.add_listener(trace)
        if on_event is not None:
            tree.add_listener(on_event)
        if on_plugin_error is not None:
            tree.add_error_listener(on_plugin_error)
        if sim is not None and hasattr(sim, "add_listener"):
            def sim_event(ev):
                events.append(ev)
                if trace is not None:
                    trace.record({"type": "sim", "tick": tree.tick_count, **ev})
                if on_sim_event is not None:
                    on_sim_event(ev)
            sim.add_listener(sim_event)
        result = _loop(tree, sim, opts, trace, on_tick)
        result.events = events
        if trace is not None:
            trace.record({"type": "summary", "status": result.status.value, "outcome": result.outcome,
                          "ticks": result.ticks, "sim_time": result.sim_time, "summary": result.summary,
                          "plugin_errors": result.plugin_errors})
        return result
    finally:
        if tree.status is RUNNING:
            tree.halt()
        if trace is not None:
            trace.close()
        if hasattr(sim, "close"):
            sim.close()  # a live link (MAVLink) stops its thread


def _world_record(sim) -> dict | None:
    if sim is None or not hasattr(sim, "world"):
        return None
    w = sim.world
    if hasattr(w, "as_dict"):
        return _jsonable(w.as_dict())
    rec = {}
    for name in ("ship", "obstacles", "anomaly", "waypoints", "start", "stand_off"):
        if hasattr(w, name):
            rec[name] = _jsonable(getattr(w, name))
    return rec


def _jsonable(v):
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


def _loop(tree, sim, opts: RunOptions, trace, on_tick) -> RunResult:
    period = 1.0 / opts.rate
    clock = tree.clock
    wall0 = time.perf_counter()
    next_sample = 0.0
    surfaced_since = None
    outcome = None
    s = RUNNING
    n = 0
    try:
        while True:
            s = tree.tick()
            n += 1
            if on_tick is not None:
                on_tick(tree, s)
            if sim is not None and trace is not None and hasattr(sim, "sample") and clock.now() >= next_sample:
                trace.record({"type": "sample", "tick": n, **sim.sample()})
                next_sample = clock.now() + opts.sample_every
            if s is not RUNNING:
                break
            if opts.ticks is not None and n >= opts.ticks:
                outcome = "tick limit"
                break
            if sim is not None:
                aborted = bool(tree.blackboard.get(ABORT_KEY, False))
                if aborted and getattr(sim.vehicle, "at_surface", False):
                    surfaced_since = clock.now() if surfaced_since is None else surfaced_since
                    if clock.now() - surfaced_since >= opts.surface_hold:
                        outcome = "aborted and surfaced"
                        break
                else:
                    surfaced_since = None
                if getattr(sim, "expired", False):
                    outcome = "timed out"
                    break
            if opts.realtime:
                time.sleep(period / opts.realtime)
            clock.sleep(period)
    except KeyboardInterrupt:
        tree.halt()
        outcome = "interrupted"
    wall = time.perf_counter() - wall0
    aborted = bool(tree.blackboard.get(ABORT_KEY, False))
    if outcome is None:
        if s is SUCCESS:
            outcome = "mission finalised" if sim is not None and not aborted else "success"
            if aborted:
                outcome = "aborted and surfaced"
        elif s is FAILURE:
            outcome = "failure"
        else:
            outcome = s.value.lower()
    if outcome != "mission finalised" and s is RUNNING:
        tree.halt()
    summary = sim.summary() if sim is not None and hasattr(sim, "summary") else {}
    visited = tree.blackboard.get("waypoints_visited")
    if summary and isinstance(visited, int):
        summary["waypoints_reached"] = visited  # the plugins count updated waypoints too
    errors = [{"node": path, "message": rec.error.message, "count": rec.count,
               "where": rec.error.loc.format() if rec.error.loc else None}
              for path, rec in tree.plugin_errors.items()]
    return RunResult(status=s, outcome=outcome, ticks=n, sim_time=clock.now() if sim is not None else None,
                     wall_time=wall, summary=summary, plugin_errors=errors, aborted=aborted)


__all__ = ["RunOptions", "RunResult", "run_file", "make_registry", "ABORT_KEY"]
