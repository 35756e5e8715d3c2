"""Flying the runs: one run (`fly`), a local pool of worker processes, and Dask distributed.

`fly(task)` is the whole of a run on a worker: build (or reuse) the registry, run the tree
against the simulator through `runner.run_file`, watch the abort latch and the status
changes, check the properties, and return one row.  It never raises: a run that crashes or
exceeds its wall-clock limit comes back as a row saying so.

Local execution uses worker processes of our own rather than `ProcessPoolExecutor`, because
a campaign must survive a worker that dies (segfault, ``os._exit``, OOM kill) or hangs inside
a tick: the pool knows which run each worker holds, so that run -- and only that run -- is
recorded as lost or hung, the worker is replaced and the campaign goes on.
With Dask, a task whose worker dies is retried by the scheduler and, if it keeps killing
workers, reported as `KilledWorker`: that becomes the run's failure.  Dask is imported only
when asked for.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
import traceback
from multiprocessing.connection import wait as mp_wait
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterator

#: parent-side grace beyond the per-run wall limit before a silent worker counts as hung
HANG_GRACE = 10.0
#: the AUV trees' abort latch (plugins/auv.py `ABORTED`), which a campaign's abort measures watch
ABORT_KEY = "mission_aborted"


from ..core.interrupts import RunStop

if TYPE_CHECKING:
    from .plan import Plan, RunSpec


class WallLimit(RunStop):
    """Raised inside a run that exceeds its wall-clock limit (a stop, so no plugin handler swallows it)."""


_REGISTRIES: dict[Any, Any] = {}
_PROPERTIES: dict[Any, Any] = {}


def _registry(plugins: tuple[str, ...], default_plugins: bool) -> Any:
    key = (plugins, default_plugins)
    reg = _REGISTRIES.get(key)
    if reg is None:
        from ..engine.registry import Registry
        from ..engine.registry import _import_plugin  # same module objects as the registry would load
        import importlib
        reg = Registry()
        if default_plugins:
            reg.load_entry_points(replaced_by=plugins)  # a plugin given replaces the installed one of its name
        for p in plugins:
            mod = _import_plugin(p) if (p.endswith(".py") or "/" in p) else importlib.import_module(p)
            if callable(getattr(mod, "register", None)) or any(
                    hasattr(a, "__bt_node__") for a in vars(mod).values()):
                reg.load_plugin(mod)       # a properties-only plugin registers no leaves
        _REGISTRIES[key] = reg
    return reg


def _properties(plugins: tuple[str, ...]) -> Any:
    props = _PROPERTIES.get(plugins)
    if props is None:
        from .properties import find_properties
        props = _PROPERTIES[plugins] = find_properties(plugins)
    return props


_BUILTIN_IDS: frozenset[Any] | None = None


def _builtin_ids() -> frozenset[Any]:
    global _BUILTIN_IDS
    if _BUILTIN_IDS is None:
        from ..engine.registry import Registry
        _BUILTIN_IDS = frozenset(nt.id for nt in Registry())
    return _BUILTIN_IDS


_HEAP_FROZEN = False


def _freeze_heap() -> None:
    """Once per worker process, after the first run's imports: move everything alive into the
    GC's permanent generation. A run allocates many short-lived objects; without this every
    full collection rescans the worker's whole heap (large in a Dask worker: its scheduler
    client, event loop and imports), which cost 15-30% of a run."""
    global _HEAP_FROZEN
    if not _HEAP_FROZEN:
        import gc
        gc.collect()
        gc.freeze()
        _HEAP_FROZEN = True


def fly(task: dict[str, Any]) -> dict[str, Any]:
    """Fly one run; return its row (never raises)."""
    _freeze_heap()
    t0 = time.perf_counter()
    run = task["run"]
    row: dict[str, Any] = {"run_id": f"r{run['index']:05d}", "key": run["key"], "index": run["index"],
                           "seed": run["seed"], "params": run["params"]}
    alarm = False
    try:
        if task.get("wall_time") and threading.current_thread() is threading.main_thread() \
                and hasattr(signal, "setitimer"):
            # a hang inside one tick (a plugin busy-looping) never reaches the per-tick check below
            def on_alarm(signum: int, frame: object) -> None:
                raise WallLimit()
            signal.signal(signal.SIGALRM, on_alarm)
            signal.setitimer(signal.ITIMER_REAL, float(task["wall_time"]) + 1.0)
            alarm = True
        row.update(_fly(task, t0))
    except WallLimit:
        row.update(status="timeout", outcome="wall time limit",
                   reason=f"exceeded the wall-clock limit of {task['wall_time']:g} s", verdicts={})
    except BaseException as exc:  # noqa: BLE001 - a crashing run (sys.exit at a plugin's import too) is that run's failure
        from ..core.interrupts import safe_str
        tb = traceback.extract_tb(exc.__traceback__)
        where = f" ({os.path.basename(tb[-1].filename)}:{tb[-1].lineno})" if tb else ""
        row.update(status="crash", outcome="crash", reason=f"{type(exc).__name__}: {safe_str(exc)}{where}",
                   verdicts={})
    finally:
        if alarm:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, signal.SIG_DFL)
    row["wall_time"] = round(time.perf_counter() - t0, 4)
    row.setdefault("sim_time", None)
    row.setdefault("time_to_surface", None)
    row.setdefault("ticks", None)
    row.setdefault("track", [])
    row["passed"] = row["status"] == "ok" and all(v[0] != "fail" for v in row["verdicts"].values())
    return row


def _fly(task: dict[str, Any], t0: float) -> dict[str, Any]:
    from ..run.runner import RunObserver, RunOptions, run_file
    from .properties import RunRecord, check
    from .results import HARM_COLS, TRUTH_COLS

    run = task["run"]
    plugins = tuple(task.get("plugins", ()))
    registry = _registry(plugins, task.get("default_plugins", True))
    available = _properties(plugins)
    deadline = t0 + float(task["wall_time"]) if task.get("wall_time") else math.inf
    every = float(task.get("sample_every", 5.0))

    changes: list[Any] = []
    state: dict[str, Any] = {"tree": None, "abort_index": None, "abort_time": None, "cleared": None,
                             "next_sample": 0.0, "over": None, "under": None, "low": None}
    mission = run["scenario"].get("mission", {})
    max_depth = float(mission.get("max_depth", 20.0))
    min_altitude = float(mission.get("min_altitude", 1.0))
    min_battery = float(mission.get("min_battery", 0.15))
    samples: list[dict[str, Any]] = []

    def on_event(ev: Any) -> None:
        changes.append(ev)
        tree = state["tree"]
        if state["abort_index"] is None and tree is not None and tree.blackboard.get(ABORT_KEY, False):
            state["abort_index"] = len(changes) - 1
            state["abort_time"] = ev.time

    def on_tick(tree: Any, status: Any) -> None:
        if state["tree"] is None:
            state["tree"] = tree
        now = tree.clock.now()
        aborted = bool(tree.blackboard.get(ABORT_KEY, False))
        if aborted:
            if state["abort_index"] is None:
                state["abort_index"] = len(changes)
                state["abort_time"] = now
        elif state["abort_time"] is not None and state["cleared"] is None:
            state["cleared"] = now
        v = tree.vehicle
        if state["over"] is None and v.depth > max_depth:
            state["over"] = now
        if state["low"] is None and v.battery < min_battery:
            state["low"] = now
        if state["under"] is None and not v.at_surface:
            alt = v.altitude
            if alt is not None and alt < min_altitude:
                state["under"] = now
        if now >= state["next_sample"]:
            x, y = _where(v)
            samples.append({"t": round(now, 2), "x": round(x, 2), "y": round(y, 2),
                            "depth": round(v.depth, 2), "at_surface": bool(v.at_surface)})
            state["next_sample"] = now + every
        if time.perf_counter() > deadline:
            raise WallLimit()

    opts = RunOptions(file=task["tree"], tree_id=task.get("tree_id"), plugins=plugins, sim=True,
                      include_roots=tuple(task.get("include_roots", ())),
                      scenario_data=run["scenario"], seed=run["seed"], rate=float(task.get("rate", 10.0)),
                      trace=task.get("trace"), signals=False, overrun_factor=0.0)
    class Measures(RunObserver):          # the abort and limit measures, as the run flies
        def on_status(self, change: Any) -> None:
            on_event(change)

        def on_tick(self, tree: Any, status: Any) -> None:
            on_tick(tree, status)

    result = run_file(opts, observer=Measures(), registry=registry)
    tree = state["tree"]
    v = tree.vehicle if tree is not None else None
    final = {}
    if v is not None:
        x, y = _where(v)
        final = {"x": x, "y": y, "depth": v.depth, "at_surface": bool(v.at_surface),
                 "weight_dropped": bool(v.weight_dropped), "aborted": result.aborted}
        samples.append({"t": round(tree.clock.now(), 2), "x": round(x, 2), "y": round(y, 2),
                        "depth": round(v.depth, 2), "at_surface": bool(v.at_surface)})
    rec = RunRecord(params=run["params"], seed=run["seed"], scenario=run["scenario"], outcome=result.outcome,
                    sim_time=result.sim_time, ticks=result.ticks, events=result.events, status_changes=changes,
                    abort_index=state["abort_index"], abort_time=state["abort_time"],
                    abort_cleared_at=state["cleared"], samples=samples, final=final,
                    limits_crossed={"over_depth": state["over"], "under_altitude": state["under"],
                                    "low_battery": state["low"]},
                    plugin_errors=result.plugin_errors, summary=result.summary, harm=result.harm,
                    abort_faults=tuple(task.get("abort_faults", ())),
                    weight_drop_faults=tuple(task.get("weight_drop_faults", ())), builtin_ids=_builtin_ids())
    verdicts = check(rec, [tuple(p) for p in task["properties"]], available)
    failed = [f"{n}: {r}" for n, (v_, r) in verdicts.items() if v_ == "fail"]
    f = rec.first_fault()
    return {"status": "ok", "outcome": result.outcome, "reason": "; ".join(failed),
            "sim_time": round(result.sim_time, 3) if result.sim_time is not None else None,
            "ticks": result.ticks, "time_to_surface": rec.time_to_surface(),
            "fault_time": f[0] if f else None, "abort_time": rec.abort_time,
            "verdicts": verdicts, "track": samples if task.get("keep_track", True) else [],
            **{k: result.summary.get(k) for k in HARM_COLS + TRUTH_COLS}}


def _where(v: Any) -> tuple[float, float]:
    """The vehicle's true position for the run's record (the simulator's `true_position`), not the
    estimate it steers by; a backend without ground truth gives its own position."""
    true = getattr(v, "true_position", None)
    return (float(true[0]), float(true[1])) if true is not None else (float(v.x), float(v.y))


def task_for(r: RunSpec, tree: str, plugins: tuple[str, ...], default_plugins: bool, tree_id: str | None,
             plan: Plan) -> dict[str, Any]:
    """What a worker needs to fly run `r` (`fly(task)`): plain data, picklable."""
    return {"tree": tree, "tree_id": tree_id, "plugins": plugins, "default_plugins": default_plugins,
            "rate": plan.rate, "wall_time": plan.wall_time, "properties": [list(p) for p in plan.properties],
            "abort_faults": list(plan.abort_faults), "weight_drop_faults": list(plan.weight_drop_faults),
            "keep_track": False,
            "run": {"index": r.index, "params": r.params, "seed": r.seed, "scenario": r.scenario, "key": r.key}}


def _answers(row: Any, task: dict[str, Any]) -> bool:
    """True when `row` is a row for the run of `task` (its key and index)."""
    return (isinstance(row, dict) and row.get("key") == task["run"]["key"]
            and row.get("index") == task["run"]["index"])


def lost_row(task: dict[str, Any], status: str, reason: str, wall: float | None = None) -> dict[str, Any]:
    run = task["run"]
    return {"run_id": f"r{run['index']:05d}", "key": run["key"], "index": run["index"], "seed": run["seed"],
            "params": run["params"], "status": status, "outcome": status, "reason": reason, "verdicts": {},
            "sim_time": None, "ticks": None, "time_to_surface": None, "wall_time": wall, "track": [],
            "passed": False}


# ------------------------------------------------------------------------------------------
# local worker processes
# ------------------------------------------------------------------------------------------

def _die_with_parent() -> None:
    """Linux: the kernel kills this worker when its parent (the forkserver, which exits with the
    coordinator) dies, so a coordinator killed with SIGKILL leaves no worker flying on."""
    try:
        import ctypes
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)       # PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        pass


def _worker_main(conn: Any) -> None:
    # the coordinator decides when to stop: Ctrl-C in a terminal (SIGINT to the whole process
    # group), SIGTERM or SIGHUP to the group reach it, and it ends its workers itself
    for s in ("SIGINT", "SIGTERM", "SIGHUP"):
        if hasattr(signal, s):
            signal.signal(getattr(signal, s), signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        _die_with_parent()
    me = os.getpid()
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        row = fly(task)
        if os.getpid() != me:
            # a plugin forked this worker and its child came back here: only the worker itself
            # answers (the child's row would be recorded twice, and it would take the next task)
            os._exit(0)
        try:
            conn.send(row)
        except (BrokenPipeError, ConnectionError, OSError):
            return                          # the coordinator is gone: nobody wants the row


def _shadowed() -> bool:
    """True when the working directory holds a `bt_interp` other than this one.  The forkserver
    starts with the working directory first on its path (Python 3.11 ignores the parent's), so
    preloading would import that one, and every run would fly other code than the coordinator's
    (whose source the resume keys hash)."""
    from importlib.machinery import PathFinder
    try:
        spec = PathFinder.find_spec("bt_interp", [os.getcwd()])
    except (OSError, ValueError):  # no working directory any more: nothing there to import
        return False
    if spec is None:
        return False
    ours = Path(__file__).resolve().parents[1]
    places = spec.submodule_search_locations or []
    return all(Path(p).resolve() != ours for p in places)


def _context() -> Any:
    if sys.platform.startswith("linux"):
        ctx = mp.get_context("forkserver")
        # without the preload, a worker imports bt_interp after it has taken the coordinator's path
        ctx.set_forkserver_preload([] if _shadowed() else ["bt_interp.campaign.execute", "bt_interp.run.runner",
                                                          "bt_interp.backends.sim"])
        return ctx
    return mp.get_context("spawn")


def prestart() -> None:
    """Start the forkserver now, so that its imports run while the coordinator reads the plan,
    loads the tree and hashes the inputs, instead of after (Linux; elsewhere workers spawn)."""
    if sys.platform.startswith("linux"):
        _context()
        from multiprocessing import forkserver
        forkserver.ensure_running()


class _Worker:
    def __init__(self, ctx: Any) -> None:
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_worker_main, args=(child,), daemon=True)
        self.proc.start()
        child.close()
        self.task: Any = None  # the task dict while busy, None when idle
        self.started = 0.0

    def give(self, task: dict[str, Any]) -> None:
        self.task, self.started = task, time.perf_counter()
        self.conn.send(task)

    def kill(self) -> None:
        try:
            self.proc.kill()
        except Exception:  # noqa: BLE001
            pass
        self.proc.join(timeout=5)
        self.conn.close()


class LocalPool:
    """`jobs` worker processes that fly tasks; reusable across `run` calls (a benchmark warms it once)."""

    def __init__(self, jobs: int):
        self.ctx = _context()
        self.workers = [_Worker(self.ctx) for _ in range(max(1, jobs))]

    def __enter__(self) -> "LocalPool":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def run(self, tasks: list[dict[str, Any]], at_once: int | None = None) -> Iterator[dict[str, Any]]:
        """Yield one row per task as runs finish, on at most `at_once` workers at a time (all by
        default).  The first tasks go to the workers now, not at the first row asked for, so the
        caller can do other work while they fly (the report does)."""
        pending = list(reversed(tasks))
        for w in self.workers[:at_once]:
            if pending and w.task is None:
                w.give(pending.pop())
        return self._rows(pending)

    def _rows(self, pending: list[dict[str, Any]]) -> Iterator[dict[str, Any]]:
        ctx, workers = self.ctx, self.workers
        while any(w.task is not None for w in workers):
            busy = [w for w in workers if w.task is not None]
            limit = min(float(w.task.get("wall_time") or 3600) * 1.5 + HANG_GRACE for w in busy)
            oldest = min(w.started for w in busy)
            timeout = max(0.05, oldest + limit - time.perf_counter())
            ready = mp_wait([w.conn for w in busy] + [w.proc.sentinel for w in busy], timeout=timeout)
            now = time.perf_counter()
            for i, w in enumerate(workers):
                if w.task is None:
                    continue
                row = None
                if w.conn in ready:
                    try:
                        row = w.conn.recv()
                    except (EOFError, OSError):
                        row = None
                    if row is not None and not _answers(row, w.task):
                        # not the run it was given (something else writes to its pipe): the
                        # worker cannot be trusted; the run counts as lost, the worker is replaced
                        row = lost_row(w.task, "worker lost", "the worker answered for another run than the one "
                                       "it was given (did a plugin fork it?)", round(now - w.started, 3))
                        w.kill()
                        workers[i] = w = _Worker(ctx)
                if row is None and (w.conn in ready or w.proc.sentinel in ready):
                    w.proc.join(timeout=5)
                    code = w.proc.exitcode
                    why = f"signal {-code}" if code is not None and code < 0 else f"exit code {code}"
                    row = lost_row(w.task, "worker lost", f"the worker process died ({why})",
                                   round(now - w.started, 3))
                    w.kill()
                    workers[i] = w = _Worker(ctx)
                elif row is None:
                    wall = float(w.task.get("wall_time") or 3600)
                    if now - w.started > wall * 1.5 + HANG_GRACE:
                        row = lost_row(w.task, "timeout", f"hung: no answer within {wall:g} s (worker killed)",
                                       round(now - w.started, 3))
                        w.kill()
                        workers[i] = w = _Worker(ctx)
                if row is not None:
                    w.task = None
                    if pending:
                        w.give(pending.pop())
                    yield row

    def close(self) -> None:
        for w in self.workers:
            if w.task is not None:      # interrupted mid-run: nothing to wait for
                w.kill()
                continue
            try:
                w.conn.send(None)
            except (OSError, BrokenPipeError):
                pass
        for w in self.workers:
            w.proc.join(timeout=2)
            if w.proc.is_alive():
                w.kill()


def run_local(tasks: list[dict[str, Any]], jobs: int) -> Iterator[dict[str, Any]]:
    """Yield one row per task as runs finish, on `jobs` worker processes (jobs=1 still isolates)."""
    if not tasks:
        return
    with LocalPool(min(jobs, len(tasks))) as pool:
        yield from pool.run(tasks)


# ------------------------------------------------------------------------------------------
# Dask distributed
# ------------------------------------------------------------------------------------------

def dask_client(address: str) -> tuple[Any, Any]:
    """`tcp://host:8786` connects to a scheduler; `local:N` starts a LocalCluster of N processes (1 thread each).
    Returns (client, cluster_or_None)."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as exc:
        from ..core.errors import LoadError
        raise LoadError(f"--dask needs dask.distributed ({exc})",
                        hint="pip install 'dask[distributed]'", code="missing-dependency") from None
    if address.startswith("local:"):
        try:
            n = int(address.split(":", 1)[1])
        except ValueError:
            from ..core.errors import LoadError
            raise LoadError(f"--dask local:N needs a number of workers, got '{address}'",
                            hint="e.g. --dask local:4", code="usage") from None
        import logging

        import dask
        # runs are pure-Python CPU work: Dask's sampling profiler (every 10 ms) and GIL monitor
        # (every 1 ms) would compete with them for the GIL on every worker
        dask.config.set({"distributed.worker.profile.enabled": False,
                         "distributed.admin.system-monitor.gil.enabled": False,
                         "distributed.admin.tick.interval": "500ms",
                         "distributed.admin.system-monitor.interval": "2s",
                         "distributed.worker.memory.monitor-interval": "2s",
                         "distributed.scheduler.work-stealing": False})
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,  # type: ignore[no-untyped-call]
                               dashboard_address=None, silence_logs=logging.ERROR)
        return Client(cluster), cluster  # type: ignore[no-untyped-call]
    return Client(address), None  # type: ignore[no-untyped-call]


def run_dask(tasks: list[dict[str, Any]], client: Any) -> Iterator[dict[str, Any]]:
    """Yield one row per task as runs finish on the Dask cluster behind `client`."""
    if not tasks:
        return
    from dask.distributed import as_completed
    futures = {}
    for t in tasks:
        fut = client.submit(fly, t, key=f"btrun-{t['run']['key']}-{os.getpid()}-{time.monotonic_ns()}",
                            pure=False)
        futures[fut] = t
    started = time.perf_counter()
    for fut in as_completed(list(futures)):  # type: ignore[no-untyped-call]
        t = futures.pop(fut)
        try:
            row = fut.result()
            yield row if _answers(row, t) else lost_row(
                t, "worker lost", "the worker answered for another run than the one it was given",
                round(time.perf_counter() - started, 3))
        except Exception as exc:  # noqa: BLE001 - KilledWorker, CancelledError, a lost connection
            name = type(exc).__name__
            status = "worker lost" if name in ("KilledWorker", "CommClosedError", "CancelledError") else "crash"
            yield lost_row(t, status, f"{name}: {exc}", round(time.perf_counter() - started, 3))
        finally:
            fut.release()


__all__ = ["fly", "LocalPool", "prestart", "run_local", "run_dask", "dask_client", "WallLimit", "lost_row", "task_for"]
