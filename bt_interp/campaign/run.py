"""`run_campaign`: plan -> runs -> workers -> results table, failing scenarios, report."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

from ..core.errors import LoadError
from .execute import task_for
from .plan import Plan, load_plan

Progress = Callable[[int, int, int, "float | None"], None]


@dataclass
class CampaignResult:
    """What a campaign produced.  `rows` are every run's row (resumed ones included), by run id."""

    plan: Plan
    rows: list[dict[str, Any]]
    results_path: Path
    parquet_path: Path | None = None
    report_path: Path | None = None
    failure_files: dict[str, Path] = field(default_factory=dict)
    total: int = 0
    flown: int = 0          # runs flown by this call
    resumed: int = 0        # runs found finished in the results file (their content key matches)
    wall_time: float = 0.0
    #: the content hashes this campaign's rows are keyed by (see `bt_interp.campaign.keys`)
    keys: Any = None
    #: rows found in the results file whose content key differs, flown again: {what changed: count}
    stale: dict[str, int] = field(default_factory=dict)
    #: rows found in the results file that are not as btrun wrote them, flown again: {why: count}
    untrusted: dict[str, int] = field(default_factory=dict)
    #: answers from workers that were not for the run they were given, discarded: {why: count}
    discarded: dict[str, int] = field(default_factory=dict)

    @property
    def failures(self) -> list[dict[str, Any]]:
        return [r for r in self.rows if not r["passed"]]

    @property
    def passed(self) -> int:
        return sum(1 for r in self.rows if r["passed"])

    @property
    def failed(self) -> int:
        return len(self.rows) - self.passed

    @property
    def ok(self) -> bool:
        return self.failed == 0 and len(self.rows) == self.total


def run_campaign(tree: str, plan: str, *, jobs: int = 1, dask: str | None = None, out: str = "results",
                 plugins: tuple[str, ...] = (), progress: Progress | None = None,
                 report: bool = True, default_plugins: bool = True, tree_id: str | None = None,
                 worst: int = 3, fresh: bool = False,
                 include_roots: Sequence[str | os.PathLike[str]] = ()) -> CampaignResult:
    """Fly every run of `plan` (a YAML path) with `tree`, check the properties, write the results.

    jobs: local worker processes; dask: ``tcp://host:port`` or ``local:N`` (wins over jobs).
    out: the output directory (``runs.csv``, ``runs.parquet``, ``failures/``, ``report.md``).
    progress(done, total, failures, eta_s) is called after every finished run (and once at start).
    Resume: a row already in ``runs.csv`` is kept only when its content key (the tree and its
    includes, the plugins' source, the resolved scenario, the plan entry, the seed, bt_interp's
    version: `bt_interp.campaign.keys`) equals this run's; every other run is flown again and
    `CampaignResult.stale` says what changed.  fresh: discard the folder's results first.
    Raises LoadError for a bad plan, tree or plugin; a failing run never raises.
    """
    from . import properties as props_mod
    from .execute import LocalPool, _properties, _registry, dask_client, prestart, run_dask
    from .keys import CampaignKeys, run_part, what_changed
    from .results import ResultsTable, clear_results, columns, save_failure

    t0 = time.perf_counter()
    tree_path = str(Path(tree).resolve())
    if not Path(tree).is_file():
        raise LoadError(f"tree file '{tree}' not found", code="file-not-found")
    if not dask:
        prestart()                         # the workers' imports run while this process sets up
    plugins = tuple(str(Path(p).resolve()) if (p.endswith(".py") and Path(p).is_file()) else p for p in plugins)
    the_plan = load_plan(plan, include_roots=include_roots)
    available = _properties(plugins)
    props_mod.resolve(the_plan, available)
    # a tree that does not load would fail every run alike: that is the campaign's error, not a run's
    from ..api import load
    tree_roots = tuple(str(Path(r).resolve()) for r in include_roots)
    load(tree, _registry(plugins, default_plugins), tree_id=tree_id, include_roots=tree_roots)
    runs = the_plan.expand()

    param_names: list[str] = []
    for r in runs:
        for k in r.params:
            if k not in param_names:
                param_names.append(k)
    cols = columns(param_names, [n for n, _ in the_plan.properties])
    keys = CampaignKeys.compute(tree_path, plugins, default_plugins)
    tasks_by_key = {r.key: task_for(r, tree_path, plugins, default_plugins, tree_id, the_plan) for r in runs}
    expected = {k: keys.columns(run_part(t)) for k, t in tasks_by_key.items()}
    if fresh:
        clear_results(Path(out))
    table = ResultsTable(out, cols)
    found = table.resume()
    kept: list[dict[str, Any]] = []
    stale: dict[str, int] = {}
    for k, row in found.items():
        if k not in expected:
            continue                       # a run this plan no longer has
        if row.get("content_key") == expected[k]["content_key"]:
            kept.append(row)
        else:
            why = what_changed(row, keys)
            stale[why] = stale.get(why, 0) + 1
    untrusted: dict[str, int] = {}
    for k, why in table.untrusted.items():
        if k in expected:
            untrusted[why] = untrusted.get(why, 0) + 1
    if found or table.untrusted:
        table.keep(kept)                   # the file now holds only rows that are still true
    done_keys = {r["key"] for r in kept}
    todo = [r for r in runs if r.key not in done_keys]
    by_key = {r.key: r for r in runs}
    result = CampaignResult(plan=the_plan, rows=table.rows, results_path=table.path, total=len(runs),
                            resumed=len(runs) - len(todo), keys=keys, stale=stale, untrusted=untrusted)
    # rows resumed from an earlier, interrupted call keep their failure files
    for row in table.rows:
        f = Path(out) / "failures" / f"{row['run_id']}.yaml"
        if not row["passed"] and f.is_file():
            result.failure_files[str(row["run_id"])] = f

    tasks = [dict(tasks_by_key[r.key], include_roots=tree_roots) for r in todo]
    failures = sum(1 for r in table.rows if not r["passed"])
    done = result.resumed
    if progress is not None:
        progress(done, len(runs), failures, None)
    table.open()
    client = cluster = stream = pool = None
    try:
        if dask:
            client, cluster = dask_client(dask)
            stream = run_dask(tasks, client)
        elif tasks:
            # kept open after the runs: the report flies its worst runs again on these warm workers
            pool = LocalPool(min(jobs, len(tasks)))
            stream = pool.run(tasks)
        if report and not dask and jobs < (os.cpu_count() or 1):
            # a core is free while the workers fly: the report's imports are done on it meanwhile
            from .report import import_in_background
            import_in_background()
        started = time.perf_counter()
        waiting = {r.key for r in todo}
        for row in stream or ():
            # one row per run given out, and only for it: a second answer for a run (a plugin that
            # forked its worker) or one for a run nobody asked for is not recorded
            key = row.get("key") if isinstance(row, dict) else None
            if key not in waiting:
                why = "a second answer for a run already recorded" if key in by_key else "an answer for no run given out"
                result.discarded[why] = result.discarded.get(why, 0) + 1
                continue
            waiting.discard(key)
            spec = by_key[key]
            row.update(expected[row["key"]])
            flat = table.append(row)
            result.flown += 1
            done += 1
            if not flat["passed"]:
                failures += 1
                result.failure_files[spec.run_id] = save_failure(Path(out), spec, row, tree, plugins,
                                                                 the_plan.rate, tree_id)
            else:                            # a stale failure file of this run's earlier inputs
                (Path(out) / "failures" / f"{spec.run_id}.yaml").unlink(missing_ok=True)
            if progress is not None:
                rate = result.flown / max(time.perf_counter() - started, 1e-9)
                progress(done, len(runs), failures, (len(runs) - done) / rate if rate > 0 else None)
    except BaseException:
        # interrupted (a signal, an error): end the workers now, keep every finished row
        if pool is not None:
            pool.close()
        raise
    finally:
        if stream is not None and hasattr(stream, "close"):
            stream.close()
        table.close()
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    try:
        result.rows = table.sorted_rows()
        result.parquet_path = table.write_parquet()
        if not report:
            # an earlier campaign's report in this folder would now describe other results
            for name in ("report.md", "report.html"):
                earlier = Path(out) / name
                if earlier.is_symlink() or earlier.is_file():
                    earlier.unlink()
        else:
            from .report import write_report
            result.report_path = write_report(result, tree=tree_path, plugins=plugins, runs=runs, out=Path(out),
                                              worst=worst, tree_id=tree_id, default_plugins=default_plugins,
                                              jobs=1 if dask else jobs, pool=pool, include_roots=tree_roots)
    finally:
        if pool is not None:
            pool.close()
    result.wall_time = time.perf_counter() - t0
    return result


#: the old name (benchmarks/campaign_bench.py imports it)
_task = task_for


__all__ = ["run_campaign", "CampaignResult"]
