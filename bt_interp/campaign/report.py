"""The campaign report: ``report.md`` (and ``report.html``) with pictures.

* a property table (pass / fail / does not apply),
* ``passfail.png``: the share of runs that passed, fault kind x injection,
* ``time_to_surface.png``: how long the vehicle took to surface after an abort-calling
  fault, per fault kind, with the property's bound,
* the worst runs, flown again (runs are deterministic) with a trace and drawn by
  `bt_interp.render.plot`, each beside its replay file,
* the failing runs, each with its reason and scenario file.

matplotlib is imported here only, with its object API (no pyplot, no window).
"""

from __future__ import annotations

import html
from collections import defaultdict
from pathlib import Path
from typing import Any


def _figure(w: float, h: float):
    from matplotlib.figure import Figure
    return Figure(figsize=(w, h), dpi=100, layout="constrained")


def _label(v: Any) -> str:
    if v is None:
        return "-"
    return f"{v:g} s" if isinstance(v, (int, float)) and not isinstance(v, bool) else str(v)


def passfail_figure(rows: list[dict], out: Path) -> Path | None:
    faults = [r for r in rows if r.get("fault") is not None]
    if not faults:
        return None
    kinds = list(dict.fromkeys(r["fault"] for r in faults))
    injects = list(dict.fromkeys(r.get("inject") for r in faults if r.get("fault") != "none"))
    if not injects:
        injects = [None]
    cell: dict[tuple, list[bool]] = defaultdict(list)
    for r in faults:
        cell[(r["fault"], r.get("inject") if r["fault"] != "none" else injects[0])].append(bool(r["passed"]))
    import numpy as np
    grid = np.full((len(kinds), len(injects)), np.nan)
    fig = _figure(max(4.0, 1.2 * len(injects) + 2.5), max(2.5, 0.45 * len(kinds) + 1.2))
    ax = fig.add_subplot()
    for i, k in enumerate(kinds):
        for j, inj in enumerate(injects):
            vals = cell.get((k, inj))
            if vals:
                grid[i, j] = sum(vals) / len(vals)
                ax.text(j, i, f"{sum(vals)}/{len(vals)}", ha="center", va="center", fontsize=8)
    im = ax.imshow(grid, cmap="RdYlGn", vmin=0, vmax=1, aspect="auto")
    ax.set_xticks(range(len(injects)), [_label(i) for i in injects], rotation=30, ha="right")
    ax.set_yticks(range(len(kinds)), kinds)
    ax.set_xlabel("injection (time or phase)")
    ax.set_title("runs passing every property")
    fig.colorbar(im, ax=ax, label="share passed")
    fig.savefig(out)
    return out


def tts_figure(rows: list[dict], out: Path, bound: float | None) -> Path | None:
    by_kind: dict[str, list[float]] = defaultdict(list)
    for r in rows:
        if r.get("time_to_surface") is not None:
            by_kind[str(r.get("fault") or "sampled")].append(float(r["time_to_surface"]))
    if not by_kind:
        return None
    fig = _figure(max(4.0, 0.8 * len(by_kind) + 2.5), 3.2)
    ax = fig.add_subplot()
    names = list(by_kind)
    ax.boxplot([by_kind[n] for n in names], showfliers=True)
    ax.set_xticks(range(1, len(names) + 1), names, rotation=30, ha="right")
    if bound is not None:
        ax.axhline(bound, color="#d62728", ls="--", lw=1, label=f"bound {bound:g} s")
        ax.legend(loc="upper left", fontsize=8)
    ax.set_ylabel("time to surface after the fault (s)")
    ax.set_title("time to surface")
    fig.savefig(out)
    return out


def worst_rows(rows: list[dict], n: int) -> list[dict]:
    """Failed runs first (most properties failed), then the slowest to surface."""
    def score(r):
        fails = sum(1 for k, v in r.items() if k.startswith("prop.") and v == "fail")
        return (not r["passed"], r.get("status") != "ok", fails, r.get("time_to_surface") or 0.0)
    cand = [r for r in rows if r.get("status") in ("ok",) or not r["passed"]]
    return sorted(cand, key=score, reverse=True)[:n]


def _refly(spec, row: dict, tree: str, plugins, tree_id, default_plugins: bool, rate: float, out: Path) -> Path | None:
    """Fly a run again with a trace and draw it (runs are deterministic, so this is that run)."""
    from ..runner import RunOptions, run_file
    from .execute import _registry
    trace = out / f"{spec.run_id}.jsonl"
    try:
        run_file(RunOptions(file=tree, tree_id=tree_id, plugins=tuple(plugins), sim=True,
                            scenario_data=spec.scenario, seed=spec.seed, rate=rate, trace=str(trace)),
                 registry=_registry(tuple(plugins), default_plugins))
        from ..render.plot import plot_trace_file
        png = out / f"{spec.run_id}.png"
        plot_trace_file(str(trace), str(png))
        return png
    except Exception:  # noqa: BLE001 - a picture must not sink the report (the run's row says what failed)
        return None


def write_report(result, *, tree: str, plugins, runs, out: Path, worst: int = 3, tree_id=None,
                 default_plugins: bool = True) -> Path:
    plan = result.plan
    rows = result.rows
    out.mkdir(parents=True, exist_ok=True)
    bound = next((float(a.get("within", 300.0)) for n, a in plan.properties if n == "surfaces_after_abort"), None)
    pics: list[tuple[str, Path]] = []
    pf = passfail_figure(rows, out / "passfail.png")
    if pf:
        pics.append(("Pass/fail over fault type x injection", pf))
    tt = tts_figure(rows, out / "time_to_surface.png", bound)
    if tt:
        pics.append(("Time to surface after an abort-calling fault", tt))

    by_id = {r.run_id: r for r in runs}
    worst_dir = out / "worst"
    worst_dir.mkdir(exist_ok=True)
    worst_pics = []
    for r in worst_rows(rows, worst):
        spec = by_id.get(str(r["run_id"]))
        if spec is not None:
            png = _refly(spec, r, tree, plugins, tree_id, default_plugins, plan.rate, worst_dir)
            worst_pics.append((r, png))

    prop_names = [n for n, _ in plan.properties]
    counts = {n: {"pass": 0, "fail": 0, "n/a": 0} for n in prop_names}
    for r in rows:
        for n in prop_names:
            v = r.get(f"prop.{n}")
            if v in counts[n]:
                counts[n][v] += 1
    status: defaultdict[str, int] = defaultdict(int)
    for r in rows:
        status[str(r.get("status"))] += 1
    param_cols = [c for c in (rows[0] if rows else {}) if c not in _NOT_PARAMS and not c.startswith("prop.")]

    doc: list[tuple] = [
        ("h1", f"Campaign '{plan.name}'"),
        ("p", f"Tree `{Path(tree).name}`, base scenario `{plan.base_name}`, {result.total} runs: "
              f"**{result.passed} passed, {result.failed} failed** "
              f"({', '.join(f'{k}: {v}' for k, v in sorted(status.items()))})."),
        ("h2", "Properties"),
        ("table", ["property", "pass", "fail", "n/a"],
         [[n, counts[n]["pass"], counts[n]["fail"], counts[n]["n/a"]] for n in prop_names]),
    ]
    for title, p in pics:
        doc += [("h2", title), ("img", p.name, title)]
    if worst_pics:
        doc.append(("h2", "Worst runs"))
        for r, png in worst_pics:
            params = ", ".join(f"{c}={_label(r.get(c))}" for c in param_cols if r.get(c) is not None)
            doc.append(("h3", f"{r['run_id']}: {r['outcome']} ({'passed' if r['passed'] else 'FAILED'})"))
            doc.append(("p", f"{params}; seed {r['seed']}; time to surface {_label(r.get('time_to_surface'))}."
                        + (f" {r['reason']}" if r.get("reason") else "")))
            if png is not None:
                doc.append(("img", f"worst/{png.name}", f"run {r['run_id']}"))
    failures = [r for r in rows if not r["passed"]]
    if failures:
        doc.append(("h2", f"Failing runs ({len(failures)})"))
        doc.append(("p", "Each is saved as a scenario with its seed; `btrun TREE --sim --scenario FILE` replays it."))
        doc.append(("table", ["run", *param_cols, "outcome", "reason", "scenario"],
                    [[r["run_id"], *[_label(r.get(c)) for c in param_cols], r["outcome"], r.get("reason") or "",
                      f"failures/{r['run_id']}.yaml"] for r in failures[:200]]))
        if len(failures) > 200:
            doc.append(("p", f"... and {len(failures) - 200} more (see runs.csv)."))
    md = out / "report.md"
    md.write_text(_markdown(doc), encoding="utf-8")
    (out / "report.html").write_text(_html(doc, plan.name), encoding="utf-8")
    return md


_NOT_PARAMS = {"run_id", "key", "seed", "status", "outcome", "passed", "time_to_surface", "fault_time",
               "abort_time", "sim_time", "ticks", "wall_time", "reason"}


def _markdown(doc) -> str:
    lines: list[str] = []
    for item in doc:
        kind = item[0]
        if kind in ("h1", "h2", "h3"):
            lines += ["#" * int(kind[1]) + " " + item[1], ""]
        elif kind == "p":
            lines += [item[1], ""]
        elif kind == "img":
            lines += [f"![{item[2]}]({item[1]})", ""]
        elif kind == "table":
            head, body = item[1], item[2]
            lines.append("| " + " | ".join(map(str, head)) + " |")
            lines.append("|" + "---|" * len(head))
            for row in body:
                lines.append("| " + " | ".join(str(c).replace("|", "\\|") for c in row) + " |")
            lines.append("")
    return "\n".join(lines)


def _html(doc, title: str) -> str:
    e = html.escape
    parts = [f"<!doctype html><meta charset='utf-8'><title>{e(title)}</title>",
             "<style>body{font-family:sans-serif;max-width:70em;margin:auto}table{border-collapse:collapse}"
             "td,th{border:1px solid #ccc;padding:2px 6px;font-size:90%}img{max-width:100%}</style>"]
    for item in doc:
        kind = item[0]
        if kind in ("h1", "h2", "h3"):
            parts.append(f"<{kind}>{e(item[1])}</{kind}>")
        elif kind == "p":
            parts.append(f"<p>{e(item[1])}</p>")
        elif kind == "img":
            parts.append(f"<img src='{e(item[1])}' alt='{e(item[2])}'>")
        elif kind == "table":
            parts.append("<table><tr>" + "".join(f"<th>{e(str(h))}</th>" for h in item[1]) + "</tr>")
            for row in item[2]:
                parts.append("<tr>" + "".join(f"<td>{e(str(c))}</td>" for c in row) + "</tr>")
            parts.append("</table>")
    return "\n".join(parts) + "\n"


__all__ = ["write_report", "passfail_figure", "tts_figure", "worst_rows"]
