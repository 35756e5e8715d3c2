"""The results table: one row per run, appended as runs finish, so a campaign can resume.

``runs.csv`` is the durable log: each row is written, flushed and fsync'ed when its run
finishes, so an interrupted campaign (Ctrl-C, a killed machine) loses no finished run, and
the next start skips every run whose key is already there.  A half-written last line (the
machine died mid-write) is cut off on resume.  When pyarrow is importable, ``runs.parquet``
is written from the whole table at the end.

Every row carries ``row_digest``: a SHA-256 over its own cells as written.  On resume a row is
kept only when its cells still give that digest, every cell parses strictly (a boolean is
``True`` or ``False``, nothing else) and its verdict agrees with its status and properties;
any other row is flown again.  A spreadsheet that saved ``False`` as ``FALSE`` cannot turn a
failing run into a pass.

Failing runs are also saved as scenario files (``failures/r00042.yaml``) holding the seed,
so ``btrun TREE --sim --scenario failures/r00042.yaml`` flies exactly that run again.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
import re
from pathlib import Path
from typing import Any, Iterable

import yaml

from ..core.errors import LoadError

FIXED_HEAD = ("run_id", "key", "seed", "status", "outcome", "passed")
FIXED_TAIL = ("time_to_surface", "fault_time", "abort_time", "sim_time", "ticks", "wall_time")
#: the harm measures of every run (the simulator's summary and the runner's abort latency)
HARM_COLS = ("collisions", "seabed_contacts", "surfaced_under_ship", "time_in_unsafe_state", "max_depth_excess",
             "abort_latency", "abort_latency_ticks")
#: the survey measured at the true position (`bt_interp.backends.sim.truth`), and the tree's own count
TRUTH_COLS = ("waypoints_reached", "waypoints_believed", "waypoints_missed", "waypoint_miss_max", "nav_error_max",
              "nav_error_end", "track_error_max")


#: the one table of units: the unit of each column's numbers, as the report writes them
#: ("collisions=0", "max_depth_excess=2.3 m", "abort_latency_ticks=3 ticks"); a column that is
#: not here (a count, a plan's own parameter whose unit the plan does not say) is written bare
UNITS: dict[str, str] = {
    "time_to_surface": "s", "fault_time": "s", "abort_time": "s", "sim_time": "s", "wall_time": "s",
    "ticks": "ticks",
    "time_in_unsafe_state": "s", "max_depth_excess": "m", "abort_latency": "s", "abort_latency_ticks": "ticks",
    "inject": "s",          # a fault's injection: a time (a phase's name is text)
    # the survey at the true position (TRUTH_COLS; the waypoint counts are bare)
    "waypoint_miss_max": "m", "nav_error_max": "m", "nav_error_end": "m", "track_error_max": "m",
}


def with_unit(column: str, v: Any) -> str:
    """A cell's value as the report shows it: '-' for none, a number with its column's unit."""
    if v is None:
        return "-"
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        unit = UNITS.get(column)
        if unit == "ticks" and v == 1:
            unit = "tick"
        return f"{v:g} {unit}" if unit else f"{v:g}"
    return str(v)


#: columns read back as text: a hex key of digits only must not become a number (and lose zeros)
_TEXT_COLS = frozenset({"run_id", "key", "content_key", "tree_hash", "plugins_hash", "bt_interp_version",
                        "row_digest"})


#: the last column of every row: a digest of the row's other cells (`row_digest`)
DIGEST_COL = "row_digest"
#: the longest cell read back (the csv module's own field limit, said as an error, not a crash)
MAX_CELL = 128 * 1024
#: the deepest nesting of a list or object cell read back
MAX_CELL_DEPTH = 16
#: what a run's status can be (`execute.fly`, `execute.lost_row`)
STATUSES = frozenset({"ok", "timeout", "crash", "worker lost"})
VERDICTS = frozenset({"pass", "fail", "n/a"})


def columns(param_names: Iterable[str], prop_names: Iterable[str]) -> list[str]:
    from .keys import KEY_COLUMNS
    return [*FIXED_HEAD, *param_names, *FIXED_TAIL, *HARM_COLS, *TRUTH_COLS, *(f"prop.{p}" for p in prop_names),
            "reason", *KEY_COLUMNS, DIGEST_COL]


def row_digest(cells: Iterable[str]) -> str:
    """The digest of a row: SHA-256 over its cells as written (every column but the digest's own)."""
    return hashlib.sha256(json.dumps(list(cells), separators=(",", ":")).encode("utf-8")).hexdigest()[:32]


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


#: exactly what `_cell` writes for an int and for a float (`repr`): no spaces, signs, `_`, other digits
_INT = re.compile(r"-?(?:0|[1-9][0-9]{0,63})")
_FLOAT = re.compile(r"-?(?:[0-9]+\.[0-9]+(?:e[+-][0-9]{2,3})?|[0-9]e[+-][0-9]{2,3}|inf|nan)")


def _depth(text: str) -> int:
    """How deeply the brackets of a JSON text nest (strings skipped), without parsing it."""
    depth = top = 0
    in_str = esc = False
    for ch in text:
        if in_str:
            if esc:
                esc = False
            elif ch == "\\":
                esc = True
            elif ch == '"':
                in_str = False
        elif ch == '"':
            in_str = True
        elif ch in "[{":
            depth += 1
            top = max(top, depth)
        elif ch in "]}":
            depth -= 1
    return top


def parse_cell(v: str) -> Any:
    """A cell as `_cell` wrote it, parsed back strictly: '' is None, ``True``/``False`` the
    booleans (not ``TRUE``, ``true``, ``1``), an int or float only in the form `_cell` writes,
    a list or object only as JSON nested at most MAX_CELL_DEPTH deep; anything else is text."""
    if v == "":
        return None
    if v in ("True", "False"):
        return v == "True"
    if _INT.fullmatch(v):
        return int(v)
    if _FLOAT.fullmatch(v):
        f = float(v)
        return f if math.isfinite(f) or v.lstrip("-") in ("inf", "nan") else v
    if v[:1] in "[{" and len(v) <= MAX_CELL and _depth(v) <= MAX_CELL_DEPTH:
        try:
            return json.loads(v)
        except (ValueError, RecursionError):
            pass
    return v


def _num(v: Any) -> bool:
    return v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))


def check_row(row: dict[str, Any], cols: Iterable[str]) -> str:
    """'' when a row read back is well-formed; else what is wrong with it (the row is flown again).
    Its verdict must be a boolean that agrees with its status and its properties' verdicts."""
    passed = row.get("passed")
    if not isinstance(passed, bool):
        return "the row's 'passed' cell is not True or False"
    if row.get("status") not in STATUSES:
        return "the row's 'status' cell is not a run status"
    if not isinstance(row.get("run_id"), str) or not re.fullmatch(r"r[0-9]{5,}", row["run_id"]):
        return "the row's 'run_id' cell is not a run id"
    fails = False
    for c in cols:
        v = row.get(c)
        if c.startswith("prop."):
            if v is not None and v not in VERDICTS:
                return f"the row's '{c}' cell is not pass, fail or n/a"
            fails = fails or v == "fail"
        elif c in FIXED_TAIL or c in HARM_COLS:
            if not _num(v):
                return f"the row's '{c}' cell is not a number"
    if passed != (row["status"] == "ok" and not fails):
        return "the row's 'passed' cell disagrees with its status and properties"
    return ""


def read_back(flat: dict[str, Any], cols: Iterable[str]) -> dict[str, Any]:
    """A flattened row as `runs.csv` gives it back: each cell written and parsed again."""
    return {c: (_cell(flat[c]) if c in _TEXT_COLS else parse_cell(_cell(flat[c]))) for c in cols}


class ResultsTable:
    """`runs.csv` in `out_dir`: `done_keys()` on resume, `append(row)` as runs finish."""

    def __init__(self, out_dir: str | Path, cols: list[str]):
        from ..core.safewrite import make_dir
        self.dir = make_dir(out_dir)               # refused if it is a link
        self.path = self.dir / "runs.csv"
        self.cols = cols
        self.rows: list[dict[str, Any]] = []   # flattened, parsed back: resumed rows and new ones
        self._fh: Any = None  # the open runs.csv
        #: rows `resume` found but does not trust (flown again): {run key: why}
        self.untrusted: dict[str, str] = {}

    def resume(self) -> dict[str, dict[str, Any]]:
        """Read the rows already there: {run key: row}, the last row of a key winning (a run flown
        again after its inputs changed is appended after its stale row).  Nothing is kept in
        `rows` yet: the caller decides which rows still hold (`keep`).  Raises LoadError if the
        file has other columns (another plan, or a bt_interp without content keys wrote it)."""
        if not self.path.exists() or self.path.stat().st_size == 0:
            return {}
        raw = self.path.read_bytes()
        if not raw.endswith(b"\n"):               # a row cut short by a crash: drop it
            from ..core.safewrite import write_bytes
            raw = raw[:raw.rfind(b"\n") + 1]
            write_bytes(self.path, raw)
        reader = csv.reader(io.StringIO(raw.decode("utf-8", errors="replace")))
        try:
            header = next(reader, None)
        except csv.Error as exc:
            raise self._unreadable(reader.line_num, exc) from None
        if header is None:
            return {}
        if header != self.cols:
            from .keys import KEY_COLUMNS
            if "content_key" not in header:
                msg = (f"'{self.path}' holds results without content keys (written by an older bt_interp): "
                       "they cannot be checked against this tree, its plugins and plan")
            else:
                msg = f"'{self.path}' holds results of a different plan (its columns differ)"
            from ..core.model import SourceLoc
            raise LoadError(msg, SourceLoc(str(self.path), 1, 1),
                            hint="start over with --fresh, or use another output directory (-o)",
                            code="results-mismatch")
        found: dict[str, dict[str, Any]] = {}
        self.untrusted = {}
        while True:
            try:
                rec = next(reader, None)
            except csv.Error as exc:
                raise self._unreadable(reader.line_num, exc) from None
            if rec is None:
                break
            if len(rec) != len(self.cols):
                continue
            key = rec[self.cols.index("key")]
            why = ""
            if row_digest(rec[:-1]) != rec[-1]:
                why = "the row's cells do not match its digest (edited after btrun wrote it)"
                row: dict[str, Any] = {"key": key}
            else:
                row = {c: (v if c in _TEXT_COLS else parse_cell(v)) for c, v in zip(self.cols, rec)}
                why = check_row(row, self.cols)
            if why:
                # the last row of a key wins: a bad row hides an earlier good one of the same run
                found.pop(key, None)
                self.untrusted[key] = why
                continue
            self.untrusted.pop(key, None)
            found[key] = row
        return found

    def _unreadable(self, line: int, exc: csv.Error) -> LoadError:
        from ..core.errors import Diagnostic
        from ..core.model import SourceLoc
        what = str(exc)
        if "field larger than field limit" in what:
            what = f"a cell is longer than {MAX_CELL:,} characters"
        return LoadError([Diagnostic(f"'{self.path.name}' cannot be read back: {what}",
                                     SourceLoc(str(self.path), max(line, 1), 1),
                                     hint="btrun did not write this row; start over with --fresh, or use another "
                                          "output directory (-o)", code="results-mismatch")])

    def keep(self, rows: Iterable[dict[str, Any]]) -> None:
        """Rewrite the file with exactly `rows` (atomically: a crash leaves the old file or the new)."""
        from ..core.safewrite import atomic
        self.rows = list(rows)
        with atomic(self.path, "w", encoding="utf-8", newline="") as fh:   # a link there is replaced
            w = csv.writer(fh)
            w.writerow(self.cols)
            for r in self.rows:
                w.writerow(_signed([_cell(r.get(c)) for c in self.cols[:-1]]))

    def open(self) -> None:
        from ..core.safewrite import open_stream
        self._fh = open_stream(self.path, "a", encoding="utf-8", newline="")   # never through a link
        new = os.fstat(self._fh.fileno()).st_size == 0
        self._writer = csv.writer(self._fh)
        if new:
            self._writer.writerow(self.cols)
            self._sync()

    def append(self, row: dict) -> dict[str, Any]:
        flat = flatten(row, self.cols[:-1])
        cells = _signed([_cell(flat[c]) for c in self.cols[:-1]])
        self._writer.writerow(cells)
        self._sync()
        parsed = read_back(flat, self.cols[:-1])
        parsed[DIGEST_COL] = cells[-1]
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
        from ..core.safewrite import write_bytes
        data = {c: [_parquet_value(r.get(c)) for r in self.sorted_rows()] for c in self.cols}
        out = self.dir / "runs.parquet"
        buf = pa.BufferOutputStream()
        pq.write_table(pa.table(data), buf)
        write_bytes(out, buf.getvalue().to_pybytes())
        return out

    def sorted_rows(self) -> list[dict[str, Any]]:
        return sorted(self.rows, key=lambda r: str(r["run_id"]))


def _signed(cells: list[str]) -> list[str]:
    return [*cells, row_digest(cells)]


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
        if d.is_symlink():
            d.unlink()                     # a link is removed, what it points at is not looked at
        elif d.is_dir():
            for f in d.iterdir():
                if f.is_file() and run_file.match(f.name):
                    f.unlink()


def save_failure(out_dir: Path, spec, row: dict, tree: str, plugins: tuple[str, ...], rate: float,
                 tree_id: str | None) -> Path:
    """Write the failing run's scenario (with its seed) so that `btrun` replays it exactly."""
    from ..core.safewrite import write_text
    fdir = _subdir(Path(out_dir) / "failures")
    path = fdir / f"{spec.run_id}.yaml"
    cmd = ["btrun", tree, "--sim", "--scenario", str(path)]
    for p in plugins:
        cmd += ["--plugin", p]
    if rate != 10.0:
        cmd += ["--rate", f"{rate:g}"]
    if tree_id:
        cmd += ["--tree", tree_id]
    def one_line(v: Any) -> str:           # a comment stays one comment line (a reason may name a node)
        return re.sub(r"[\x00-\x1f\x7f-\x9f\u2028\u2029\x85]+", " ", str(v))
    lines = [f"# Campaign run {spec.run_id} ({one_line(row.get('status'))}: {one_line(row.get('outcome'))})",
             f"# parameters: {json.dumps(spec.params, default=str)}",
             f"# seed: {spec.seed}"]
    for part in (row.get("reason") or "").split("; "):
        if part:
            lines.append(f"# failed: {one_line(part)}")
    lines.append("# replay: " + " ".join(cmd))
    text = "\n".join(lines) + "\n" + yaml.safe_dump(spec.scenario, sort_keys=False, default_flow_style=None,
                                                    width=110)
    write_text(path, text)
    return path


def _subdir(d: Path) -> Path:
    """A folder the campaign makes in its own: a link there is replaced by a folder."""
    from ..core.safewrite import make_dir
    if d.is_symlink():
        d.unlink()
    return make_dir(d)


__all__ = ["ResultsTable", "columns", "flatten", "read_back", "parse_cell", "check_row", "row_digest", "save_failure",
           "clear_results", "DIGEST_COL"]
