"""The campaign report: ``report.md`` (and ``report.html``) with pictures.

* a property table (pass / fail / does not apply),
* ``passfail.png``: the share of runs that passed, fault kind x injection,
* ``time_to_surface.png``: how long the vehicle took to surface after an abort-calling
  fault, per fault kind, with the property's bound,
* the worst runs, flown again (runs are deterministic) with a trace on the campaign's warm
  workers, checked against their rows and drawn by `bt_interp.render.plot`, each beside its
  replay file,
* the failing runs, each with its reason and scenario file.

matplotlib is imported here only, with its object API (no pyplot, no window).
"""

from __future__ import annotations

import gc
import html
import importlib
import os
import re
import sys
import threading
from collections import defaultdict
from pathlib import Path
from typing import Any, Sequence


def save_png(fig: Any, out: Path) -> None:
    from ..render.plot import save_png as save
    save(fig, out)


def _figure(w: float, h: float) -> Any:
    from matplotlib.figure import Figure
    return Figure(figsize=(w, h), dpi=100, layout="constrained")


#: what can start Markdown inline syntax (emphasis, code, links and images, raw HTML and
#: autolinks, entities, table cells, strike-through) or escape it
_MD_PUNCT = re.compile(r"([\\`*_\[\]<>!|&~])")
_CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f\u2028\u2029]+")


def md_text(v: Any) -> str:
    """`v` as Markdown that renders as exactly its text: each character that can start inline
    syntax backslash-escaped (no image, link, emphasis, code, HTML or table syntax survives),
    line breaks and control characters made one space (no new block; the text is never at the
    start of a line).  Every text of a tree, a plan or a
    row that the report shows goes through here."""
    return _MD_PUNCT.sub(r"\\\1", _CONTROL.sub(" ", str(v)))


def md_code(v: Any) -> str:
    """`v` as a Markdown code span (a fence longer than any run of backticks in it)."""
    text = _CONTROL.sub(" ", str(v))
    runs = [len(r) for r in re.findall(r"`+", text)]
    fence = "`" * (max(runs, default=0) + 1)
    return f"{fence} {text} {fence}" if runs or text[:1] == " " or text[-1:] == " " else f"{fence}{text}{fence}"


def _label(v: Any, column: str) -> str:
    """`v` of `column` with its unit (`results.UNITS`, the one table)."""
    from .results import with_unit
    return with_unit(column, v)


def passfail_figure(rows: list[dict[str, Any]], out: Path) -> Path | None:
    faults = [r for r in rows if r.get("fault") is not None]
    if not faults:
        return None
    kinds = list(dict.fromkeys(r["fault"] for r in faults))
    injects = list(dict.fromkeys(r.get("inject") for r in faults if r.get("fault") != "none"))
    if not injects:
        injects = [None]
    cell: dict[tuple[Any, ...], list[bool]] = defaultdict(list)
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
    ax.set_xticks(range(len(injects)), [_label(i, "inject") for i in injects], rotation=30, ha="right")
    ax.set_yticks(range(len(kinds)), kinds)
    ax.set_xlabel("injection (time or phase)")
    ax.set_title("runs passing every property")
    fig.colorbar(im, ax=ax, label="share passed")
    save_png(fig, out)
    return out


def tts_figure(rows: list[dict[str, Any]], out: Path, bound: float | None) -> Path | None:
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
    save_png(fig, out)
    return out


def worst_rows(rows: list[dict[str, Any]], n: int) -> list[dict[str, Any]]:
    """Failed runs first (most properties failed), then the slowest to surface."""
    def score(r: dict[str, Any]) -> tuple[bool, bool, int, float]:
        fails = sum(1 for k, v in r.items() if k.startswith("prop.") and v == "fail")
        return (not r["passed"], r.get("status") != "ok", fails, r.get("time_to_surface") or 0.0)
    cand = [r for r in rows if r.get("status") in ("ok",) or not r["passed"]]
    return sorted(cand, key=score, reverse=True)[:n]


#: columns of a row that say when or under which keys it was flown, not what the run did
_NOT_COMPARED = frozenset({"wall_time", "content_key", "tree_hash", "plugins_hash", "bt_interp_version",
                           "row_digest"})


def _start_refly(tasks: list[tuple[Any, dict[str, Any]]], out: Path, jobs: int, pool: Any) -> tuple[Any, Any]:
    """Hand the runs to fly again (with a trace) to `pool`, the campaign's warm workers, or to a
    pool started for them; they fly while the caller draws the summary figures.
    Returns (the rows as they come, the pool started here or None)."""
    from .execute import LocalPool
    todo = []
    for spec, task in tasks:
        trace = out / f"{spec.run_id}.jsonl"
        trace.unlink(missing_ok=True)     # an earlier report's trace must not stand in for this flight
        todo.append(dict(task, trace=str(trace), keep_track=False))
    # the pictures are drawn here one after another, as the flights come back: leave this
    # process a core, so the flights keep ahead of the drawing without slowing it
    at_once = max(1, min(jobs, len(todo), (os.cpu_count() or 1) - 1))
    own = None
    if pool is None and todo:
        pool = own = LocalPool(at_once)
    return (pool.run(todo, at_once) if todo else iter(())), own


def _differs(flown: dict[str, Any], recorded: dict[str, Any]) -> str:
    """'' when the run flown again did what the recorded row says; else the first differences."""
    from .results import flatten, read_back
    cols = [c for c in recorded if c not in _NOT_COMPARED]
    again = read_back(flatten(flown, cols), cols)
    diff = [f"{c} {_label(recorded[c], c)} -> {_label(again[c], c)}" for c in cols if again[c] != recorded[c]]
    return ", ".join(diff[:3]) + (f" and {len(diff) - 3} more" if len(diff) > 3 else "")


def _draw(trace: Path, png: Path) -> tuple[Path | None, str]:
    """One run's picture from its trace: (the picture, "") or (None, why there is none)."""
    try:
        from ..render.plot import plot_trace_file
        plot_trace_file(str(trace), str(png))
        return png, ""
    except Exception as exc:  # noqa: BLE001 - a picture must not sink the report (the row says what failed)
        png.unlink(missing_ok=True)
        return None, f"no picture: {type(exc).__name__}"


class _Drawers:
    """The worst runs' pictures drawn side by side, each in a child forked from this process.

    A picture costs about half a second of matplotlib (layout and rendering), and the report
    draws three: one after another they were most of the report's time.  A forked child starts
    with matplotlib and the plotting code already imported (a campaign worker would first import
    them, which costs as much again as a picture), draws with the same code from the same trace,
    so the file has the same bytes, and tells its outcome through a pipe.  Used on Linux, when
    this process runs no other thread (a fork copies only the calling thread); elsewhere, and
    with one core, the pictures are drawn here as before."""

    def __init__(self, limit: int) -> None:
        self.limit = limit
        self.running: list[tuple[int, str, Path, int]] = []      # (pid, run id, picture, pipe read end)
        self.done: dict[str, tuple[Path | None, str]] = {}
        # imported here once, so that no child imports them for itself (a report without
        # summary figures has not imported them yet); a missing one is each picture's to say
        for name in ("matplotlib.figure", "matplotlib.backends.backend_agg", "bt_interp.render.plot"):
            try:
                importlib.import_module(name)
            except Exception:  # noqa: BLE001 - the child meets it and says it ("no picture: ...")
                pass

    @staticmethod
    def usable(limit: int) -> bool:
        return limit > 1 and sys.platform.startswith("linux") and hasattr(os, "fork") \
            and threading.active_count() == 1

    def start(self, rid: str, trace: Path, png: Path) -> None:
        while len(self.running) >= self.limit:
            self._reap()
        r, w = os.pipe()
        pid = os.fork()
        if pid == 0:                                              # the child: draw, say how it went, go
            try:
                # no cyclic GC in a child that lives for one picture: a collection would write to
                # every object it inherited, copying the parent's memory page by page
                gc.disable()
                os.close(r)
                _, why = _draw(trace, png)
                os.write(w, (why or "ok").encode("utf-8", "replace"))
            except BaseException:                                  # noqa: BLE001 - (an interrupt): nothing said
                pass
            finally:
                os._exit(0)
        os.close(w)
        self.running.append((pid, rid, png, r))

    def _reap(self) -> None:
        pid, rid, png, r = self.running.pop(0)
        try:
            _, status = os.waitpid(pid, 0)
            chunks = []
            while True:
                chunk = os.read(r, 4096)
                if not chunk:
                    break
                chunks.append(chunk)
        finally:
            os.close(r)
        said = b"".join(chunks).decode("utf-8", "replace")
        if said == "ok" and png.is_file():
            self.done[rid] = (png, "")
            return
        png.unlink(missing_ok=True)
        if said:
            self.done[rid] = (None, said)
        else:
            code = os.waitstatus_to_exitcode(status)
            how = f"signal {-code}" if code < 0 else f"exit code {code}"
            self.done[rid] = (None, f"no picture: the drawing process died ({how})")

    def finish(self) -> dict[str, tuple[Path | None, str]]:
        while self.running:
            self._reap()
        return self.done

    def abandon(self) -> None:
        """Interrupted: end the children still drawing (their pictures are not used)."""
        for pid, _, png, r in self.running:
            try:
                os.kill(pid, 9)
                os.waitpid(pid, 0)
            except OSError:
                pass
            os.close(r)
            png.unlink(missing_ok=True)
        self.running = []


def _pictures(stream: Any, recorded: dict[str, dict[str, Any]], out: Path,
              cores: int = 1) -> dict[str, tuple[Path | None, str]]:
    """Draw each run flown again from its trace (runs are deterministic, so this is that run; a
    flight that comes back different from its row gets no picture, and its trace is removed).

    Each flew like a campaign run: in a worker process, under the plan's wall-time limit, so a
    plugin that kills its process or hangs costs that picture, not the report.  Up to `cores`
    pictures are drawn at once (`_Drawers`), each as soon as its flight is back.
    Returns {run id: (picture or None, why there is none)}."""
    pics: dict[str, tuple[Path | None, str]] = {}
    drawers = _Drawers(cores) if _Drawers.usable(cores) else None
    try:
        for row in stream:
            rid = row["run_id"]
            trace = out / f"{rid}.jsonl"
            if row.get("status") in ("worker lost", "timeout") or not trace.is_file():
                pics[rid] = (None, f"not re-flown: {row.get('reason') or row.get('status')}")
                continue
            diff = _differs(row, recorded[rid]) if rid in recorded else ""
            if diff:
                trace.unlink(missing_ok=True)
                pics[rid] = (None, f"flown again, the run differed from its row: {diff}")
                continue
            if drawers is not None:
                drawers.start(rid, trace, out / f"{rid}.png")
            else:
                pics[rid] = _draw(trace, out / f"{rid}.png")
        if drawers is not None:
            pics.update(drawers.finish())
    except BaseException:
        if drawers is not None:
            drawers.abandon()
        raise
    return pics


_IMPORTING: list[threading.Thread] = []


def import_in_background() -> threading.Thread:
    """Import what the report draws with (matplotlib's Agg canvas, the run plots, markdown-it),
    in a thread, while the campaign's workers fly: the coordinator waits for them anyway.
    `write_report` waits for it first, so the two threads never import the same modules at once."""
    def work() -> None:
        for name in ("matplotlib.figure", "matplotlib.backends.backend_agg", "bt_interp.render.plot",
                     "markdown_it"):
            try:
                importlib.import_module(name)
            except Exception:  # noqa: BLE001 - the report itself meets (and says) what is missing
                pass
    t = threading.Thread(target=work, name="report-imports", daemon=True)
    t.start()
    _IMPORTING.append(t)
    return t


def write_report(result: Any, *, tree: str, plugins: Sequence[str], runs: Sequence[Any], out: Path, worst: int = 3,
                 tree_id: str | None = None,
                 default_plugins: bool = True, jobs: int = 1, pool: Any = None,
                 include_roots: Sequence[str] = ()) -> Path:
    """pool: the campaign's `LocalPool`, still open, to fly the worst runs again on warm workers
    (None: a pool of `jobs` workers is started for them)."""
    plan = result.plan
    rows = result.rows
    from ..core.safewrite import make_dir, write_text
    from .results import _subdir
    make_dir(out)                                  # refused if it is a link
    bound = next((float(a.get("within", 300.0)) for n, a in plan.properties if n == "surfaces_after_abort"), None)

    by_id = {r.run_id: r for r in runs}
    worst_dir = out / "worst"
    _subdir(worst_dir)                             # a link there is replaced by a folder
    from .execute import task_for
    chosen = [(r, by_id[str(r["run_id"])]) for r in worst_rows(rows, worst) if str(r["run_id"]) in by_id]
    # the worst runs fly again while the summary figures are drawn
    stream, own = _start_refly([(spec, dict(task_for(spec, tree, tuple(plugins), default_plugins, tree_id, plan),
                                            include_roots=tuple(include_roots)))
                                for _, spec in chosen], worst_dir, jobs, pool)
    try:
        while _IMPORTING:
            _IMPORTING.pop().join()
        pics: list[tuple[str, Path]] = []
        pf = passfail_figure(rows, out / "passfail.png")
        if pf:
            pics.append(("Pass/fail over fault type x injection", pf))
        tt = tts_figure(rows, out / "time_to_surface.png", bound)
        if tt:
            pics.append(("Time to surface after an abort-calling fault", tt))
        # as many pictures at once as the campaign had cores (at -j 1 this process and one
        # worker already ran side by side: two)
        cores = max(1, min(os.cpu_count() or 1, max(jobs, 2)))
        flown = _pictures(stream, {str(r["run_id"]): r for r, _ in chosen}, worst_dir, cores)
    finally:
        if own is not None:
            own.close()
    worst_pics = [(r, *flown.get(str(r["run_id"]), (None, "not re-flown"))) for r, _ in chosen]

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

    m = md_text
    doc: list[tuple[Any, ...]] = [
        ("h1", f"Campaign '{m(plan.name)}'"),
        ("p", f"Tree {md_code(Path(tree).name)}, base scenario {md_code(plan.base_name)}, {result.total} runs: "
              f"**{result.passed} passed, {result.failed} failed** "
              f"({', '.join(f'{m(k)}: {v}' for k, v in sorted(status.items()))})."),
        *([("p", f"Tree hash `{result.keys.tree[:16]}` (the tree file and every file it includes), plugins hash "
                 f"`{result.keys.plugins[:16]}` (their source), bt_interp {result.keys.version}; "
                 f"{result.resumed} of {result.total} rows reused from an earlier call with the same content key.")]
          if getattr(result, "keys", None) is not None else []),
        ("h2", "Properties"),
        ("table", ["property", "pass", "fail", "n/a"],
         [[n, counts[n]["pass"], counts[n]["fail"], counts[n]["n/a"]] for n in prop_names]),
    ]
    wrote: set[str] = set()                        # the pictures this report made: the only ones embedded
    for title, p in pics:
        doc += [("h2", title), ("img", p.name, title)]
        wrote.add(p.name)
    if worst_pics:
        doc.append(("h2", "Worst runs"))
        for r, png, why in worst_pics:
            params = ", ".join(f"{m(c)}={m(_label(r.get(c), c))}" for c in param_cols if r.get(c) is not None)
            doc.append(("h3", f"{m(r['run_id'])}: {m(r['outcome'])} ({'passed' if r['passed'] else 'FAILED'})"))
            doc.append(("p", f"{params}; seed {m(r['seed'])}; time to surface {m(_label(r.get('time_to_surface'), 'time_to_surface'))}."
                        + (f" {m(r['reason'])}" if r.get("reason") else "")))
            if png is not None:
                doc.append(("img", f"worst/{png.name}", f"run {m(r['run_id'])}"))
                wrote.add(f"worst/{png.name}")
            elif why:
                doc.append(("p", f"(No picture: {m(why)}.)"))
    failures = [r for r in rows if not r["passed"]]
    if failures:
        doc.append(("h2", f"Failing runs ({len(failures)})"))
        doc.append(("p", "Each is saved as a scenario with its seed; `btrun TREE --sim --scenario FILE` replays it."))
        doc.append(("table", ["run", *param_cols, "outcome", "reason", "scenario"],
                    [[r["run_id"], *[_label(r.get(c), c) for c in param_cols], r["outcome"], r.get("reason") or "",
                      f"failures/{r['run_id']}.yaml"] for r in failures[:200]]))
        if len(failures) > 200:
            doc.append(("p", f"... and {len(failures) - 200} more (see runs.csv)."))
    md = out / "report.md"
    text = _markdown(doc)
    write_text(md, text)                           # whole, never through a link
    page = markdown_to_html(text, f"Campaign '{plan.name}'", out, embed=wrote)
    if page is not None:
        write_text(out / "report.html", page)
    return md


_NOT_PARAMS = {"run_id", "key", "seed", "status", "outcome", "passed", "time_to_surface", "fault_time",
               "abort_time", "sim_time", "ticks", "wall_time", "reason", "content_key", "tree_hash", "plugins_hash",
               "bt_interp_version", "row_digest"}


def _markdown(doc: Sequence[Any]) -> str:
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
            # every cell is data (names and values from the plan, the tree and the rows): text only
            lines.append("| " + " | ".join(md_text(c) for c in head) + " |")
            lines.append("|" + "---|" * len(head))
            for row in body:
                lines.append("| " + " | ".join(md_text(c) for c in row) + " |")
            lines.append("")
    return "\n".join(lines)


def markdown_to_html(md: str, title: str, base: Path | None = None,
                     embed: "set[str] | frozenset[str]" = frozenset()) -> str | None:
    """The report's HTML: its Markdown rendered by markdown-it-py (CommonMark and tables, raw HTML
    shown as text), each picture named in `embed` (paths relative to `base`: the pictures the
    report wrote) embedded as a data URI so the one file can be mailed or attached to CI; no
    other file is ever read.  None when markdown-it-py is not installed (pip install 'bt_interp[campaign]')."""
    try:
        from markdown_it import MarkdownIt
    except ImportError:
        return None
    import base64
    import re

    body = MarkdownIt("commonmark", {"html": False}).enable("table").render(md)

    def inline(m: "re.Match[str]") -> str:
        src = html.unescape(m.group(1))
        if base is None or src not in embed:
            return m.group(0)
        path = base / src
        if path.is_symlink() or not path.is_file():
            return m.group(0)
        mime = {".png": "image/png", ".svg": "image/svg+xml"}.get(path.suffix.lower())
        if mime is None:
            return m.group(0)
        data = base64.b64encode(path.read_bytes()).decode("ascii")
        return f'src="data:{mime};base64,{data}"'

    body = re.sub(r'src="([^"]+)"', inline, body)
    e = html.escape
    return (f"<!doctype html>\n<html><head><meta charset='utf-8'><title>{e(title)}</title>\n"
            "<style>body{font-family:sans-serif;max-width:70em;margin:auto;padding:0 1em}"
            "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 6px;font-size:90%}"
            "img{max-width:100%}code{background:#f4f4f4;padding:0 3px}</style></head>\n<body>\n"
            + body + "</body></html>\n")


__all__ = ["write_report", "passfail_figure", "tts_figure", "worst_rows", "markdown_to_html"]
