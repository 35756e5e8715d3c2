"""The results table: one row per run, appended as runs finish, so a campaign can resume.

``runs.csv`` is the durable log: each row is written, flushed and fsync'ed when its run
finishes, so an interrupted campaign (Ctrl-C, a killed machine) loses no finished run, and
the next start skips every run whose key is already there.  A half-written last line (the
machine died mid-write) is cut off on resume.  When pyarrow is importable, ``runs.parquet``
is written from the whole table at the end.

Failing runs are also saved as scenario files (``failures/r00042.yaml``) holding the seed,
so ``btrun TREE --sim --scenario failures/r00042.yaml`` flies exactly that run again.
"""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path
from typing import Any, Iterable

import yaml

from ..errors import LoadError

FIXED_HEAD = ("run_id", "key", "seed", "status", "outcome", "passed")
FIXED_TAIL = ("time_to_surface", "fault_time", "abort_time", "sim_time", "ticks", "wall_time")
#: the harm measures of every run (the simulator's summary and the runner's abort latency)
HARM_COLS = ("collisions", "seabed_contacts", "time_in_unsafe_state", "max_depth_excess", "abort_latency",
             "abort_latency_ticks")
#: the survey measured at the true position (`bt_interp.backends.sim.truth`), and the tree's own count
TRUTH_COLS = ("waypoints_reached", "waypoints_believed", "waypoints_missed", "waypoint_miss_max", "nav_error_max",
              "nav_error_end", "track_error_max")


#: columns read back as text: a hex key of digits only must not become a number (and lose zeros)
_TEXT_COLS = frozenset({"run_id", "key", "content_key", "tree_hash", "plugins_hash", "bt_interp_version"})


def columns(param_names: Iterable[str], prop_names: Iterable[str]) -> list[str]:
    from .keys import KEY_COLUMNS
    return [*FIXED_HEAD, *param_names, *FIXED_TAIL, *HARM_COLS, *TRUTH_COLS, *(f"prop.{p}" for p in prop_names),
            "reason", *KEY_COLUMNS]


def flatten(row: dict, cols: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for c in cols:
        if c.startswith("prop."):
            v = row.get("verdicts", {}).get(c[5:])
            out[c] = v[0] if v else ""
        elif c in row:
            out[c] = row[c]
        else:
            out[c] = row.get("params", {}).get(c)
    return out


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(round(v, 6))
    if isinstance(v, (list, dict)):
        return json.dumps(v, separators=(",", ":"))
    return str(v)


def parse_cell(v: str) -> Any:
    if v == "":
        return None
    if v in ("True", "False"):
        return v == "True"
    for conv in (int, float):
        try:
            return conv(v)
        except ValueError:
            pass
    if v[:1] in "[{":
        try:
            return json.loads(v)
        except ValueError:
            pass
    return v


def read_back(flat: dict[str, Any], cols: Iterable[str]) -> dict[str, Any]:
    """A flattened row as `runs.csv` gives it back: each cell written and parsed again."""
    return {c: (_cell(flat[c]) if c in _TEXT_COLS else parse_cell(_cell(flat[c]))) for c in cols}


class ResultsTable:
    """`runs.csv` in `out_dir`: `done_keys()` on resume, `append(row)` as runs finish."""

    def __init__(self, out_dir: str | Path, cols: list[str]):
        self.dir = Path(out_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.path = self.dir / "runs.csv"
        self.cols = cols
        self.rows: list[dict[str, Any]] = []   # flattened, parsed back: resumed rows and new ones
        self._fh: Any = None  # the open runs.csv

    def resume(self) -> dict[str, dict[str, Any]]:
        """Read the rows already there: {run key: row}, the last row of a key winning (a run flown
        again after its inputs changed is appended after its stale row).  Nothing is kept in
        `rows` yet: the caller decides which rows still hold (`keep`).  Raises LoadError if the
        file has other columns (another plan, or a bt_interp without content keys wrote it)."""
        if not self.path.exists() or self.path.stat().st_size == 0:
            return {}
        raw = self.path.read_bytes()
        if not raw.endswith(b"\n"):               # a row cut short by a crash: drop it
            cut = raw.rfind(b"\n") + 1
            with open(self.path, "r+b") as fh:
                fh.truncate(cut)
            raw = raw[:cut]
        reader = csv.reader(io.StringIO(raw.decode("utf-8", errors="replace")))
        header = next(reader, None)
        if header is None:
            return {}
        if header != self.cols:
            from .keys import KEY_COLUMNS
            if "content_key" not in header:
                msg = (f"'{self.path}' holds results without content keys (written by an older bt_interp): "
                       "they cannot be checked against this tree, its plugins and plan")
            else:
                msg = f"'{self.path}' holds results of a different plan (its columns differ)"
            raise LoadError(msg, hint="start over with --fresh, or use another output directory (-o)",
                            code="results-mismatch")
        found: dict[str, dict[str, Any]] = {}
        for rec in reader:
            if len(rec) != len(self.cols):
                continue
            row = {c: (v if c in _TEXT_COLS else parse_cell(v)) for c, v in zip(self.cols, rec)}
            found[row["key"]] = row
        return found

    def keep(self, rows: Iterable[dict[str, Any]]) -> None:
        """Rewrite the file with exactly `rows` (atomically: a crash leaves the old file or the new)."""
        self.rows = list(rows)
        tmp = self.path.with_name(self.path.name + ".tmp")
        with open(tmp, "w", encoding="utf-8", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(self.cols)
            for r in self.rows:
                w.writerow([_cell(r.get(c)) for c in self.cols])
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, self.path)

    def open(self) -> None:
        new = not self.path.exists() or self.path.stat().st_size == 0
        self._fh = open(self.path, "a", encoding="utf-8", newline="")
        self._writer = csv.writer(self._fh)
        if new:
            self._writer.writerow(self.cols)
            self._sync()

    def append(self, row: dict) -> dict[str, Any]:
        flat = flatten(row, self.cols)
        self._writer.writerow([_cell(flat[c]) for c in self.cols])
        self._sync()
        parsed = read_back(flat, self.cols)
        self.rows.append(parsed)
        return parsed

    def _sync(self) -> None:
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        if self._fh is not None and not self._fh.closed:
            self._fh.close()

    def write_parquet(self) -> Path | None:
        """`runs.parquet` beside the CSV if pyarrow is importable; None otherwise."""
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            return None
        data = {c: [_parquet_value(r.get(c)) for r in self.sorted_rows()] for c in self.cols}
        out = self.dir / "runs.parquet"
        pq.write_table(pa.table(data), out)
        return out

    def sorted_rows(self) -> list[dict[str, Any]]:
        return sorted(self.rows, key=lambda r: str(r["run_id"]))


def _parquet_value(v: Any) -> Any:
    return json.dumps(v) if isinstance(v, (list, dict)) else (None if v is None else str(v) if not isinstance(
        v, (int, float, bool)) else v)


def clear_results(out_dir: Path) -> None:
    """Remove what a campaign wrote in `out_dir` (``--fresh``): the table, the failing scenarios
    and the worst runs' traces and pictures; nothing else in the folder is touched."""
    import re
    out_dir = Path(out_dir)
    for name in ("runs.csv", "runs.csv.tmp", "runs.parquet"):
        (out_dir / name).unlink(missing_ok=True)
    run_file = re.compile(r"^r\d{5,}\.(yaml|yaml\.tmp|jsonl|png)$")
    for sub in ("failures", "worst"):
        d = out_dir / sub
        if d.is_dir():
            for f in d.iterdir():
                if f.is_file() and run_file.match(f.name):
                    f.unlink()


def save_failure(out_dir: Path, spec, row: dict, tree: str, plugins: tuple[str, ...], rate: float,
                 tree_id: str | None) -> Path:
    """Write the failing run's scenario (with its seed) so that `btrun` replays it exactly."""
    fdir = Path(out_dir) / "failures"
    fdir.mkdir(parents=True, exist_ok=True)
    path = fdir / f"{spec.run_id}.yaml"
    cmd = ["btrun", tree, "--sim", "--scenario", str(path)]
    for p in plugins:
        cmd += ["--plugin", p]
    if rate != 10.0:
        cmd += ["--rate", f"{rate:g}"]
    if tree_id:
        cmd += ["--tree", tree_id]
    lines = [f"# Campaign run {spec.run_id} ({row.get('status')}: {row.get('outcome')})",
             f"# parameters: {json.dumps(spec.params, default=str)}",
             f"# seed: {spec.seed}"]
    for part in (row.get("reason") or "").split("; "):
        if part:
            lines.append(f"# failed: {part}")
    lines.append("# replay: " + " ".join(cmd))
    text = "\n".join(lines) + "\n" + yaml.safe_dump(spec.scenario, sort_keys=False, default_flow_style=None,
                                                    width=110)
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
    return path


__all__ = ["ResultsTable", "columns", "flatten", "read_back", "parse_cell", "save_failure", "clear_results"]
