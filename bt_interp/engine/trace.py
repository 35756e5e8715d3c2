"""Status-change events and their sinks.

A `StatusChange` is emitted when a node returns a status different from the one
it returned last time, or is halted while RUNNING (new = IDLE).  Listeners are
plain callables (`tree.add_listener(fn)`); `JsonlTrace` writes one JSON object
per line and flushes on close, so a trace survives a crash or Ctrl-C.
"""

from __future__ import annotations

import json
import math
from typing import IO, Any, Callable, NamedTuple

from ..core.errors import EXIT_INCOMPLETE, Diagnostic, LoadError
from ..core.model import SourceLoc
from ..core.status import Status


class StatusChange(NamedTuple):
    tick: int
    time: float
    path: str
    node_id: str
    name: str
    old: Status
    new: Status
    uid: int = 0
    kind: str = ""

    def as_dict(self) -> dict[str, Any]:
        return {"type": "status", "tick": self.tick, "time": round(self.time, 6), "path": self.path,
                "node_id": self.node_id, "name": self.name, "uid": self.uid, "kind": self.kind,
                "old": self.old.value, "new": self.new.value}


# -- a log that cannot be written any more (disk full, a file-size limit, an I/O error) ---------------
#: exit code of `btrun run` when the flight reached an outcome that would exit 0 but a file it was asked
#: to write (--trace, --log) could not be written to the end
EXIT_WRITE_FAILED = EXIT_INCOMPLETE   # 6: the record is incomplete (bt_interp.core.errors)
_WRITE_ERRORS: list[str] = []
#: told each failure as it happens (`btrun run` prints it on stderr at once)
_ON_WRITE_ERROR: list[Callable[[str], None]] = []


def write_failed(option: str, path: str, exc: BaseException) -> str:
    """Record that the file `option` names cannot be written any more (the sink stops writing, the tree
    flies on) and tell the listener; returns the message (`--log x.db3: could not write x.db3: ...`)."""
    if isinstance(exc, OSError):
        reason = exc.strerror or type(exc).__name__
    else:   # sqlite3.Error: its own message ("database or disk is full", "disk I/O error")
        from ..core.interrupts import safe_str
        reason = safe_str(exc) or type(exc).__name__
    reason = "".join(ch if ch.isprintable() else " " for ch in reason)[:200]
    msg = (f"{option} {path}: could not write {path}: {reason}; nothing more is written to it "
           "(the tree flies on)")
    _WRITE_ERRORS.append(msg)
    for fn in list(_ON_WRITE_ERROR):
        fn(msg)
    return msg


def write_errors() -> list[str]:
    """The write failures of this process so far (`write_failed`), oldest first."""
    return list(_WRITE_ERRORS)


def on_write_error(fn: Callable[[str], None] | None) -> None:
    """Tell `fn` each write failure from now on (None: nobody), and forget the ones recorded before
    (`btrun run` calls it before each flight: one run's failures are not the next one's)."""
    _ON_WRITE_ERROR.clear()
    _WRITE_ERRORS.clear()
    if fn is not None:
        _ON_WRITE_ERROR.append(fn)


def _drop(_text: str) -> int:
    """The write of a sink that failed: nothing."""
    return 0


class JsonlTrace:
    """Writes status changes (and any extra records) as JSON Lines.  A write that fails (disk full)
    stops the trace, never the tree: `write_failed` says so and later records are dropped."""

    def __init__(self, path_or_file: str | IO[str], option: str = "--trace"):
        if isinstance(path_or_file, str):
            from ..core.safewrite import open_stream
            self._fh: IO[str] = open_stream(path_or_file, "w", encoding="utf-8")  # never through a link
            self._own = True
            self.path = path_or_file
        else:
            self._fh = path_or_file
            self._own = False
            self.path = getattr(path_or_file, "name", "the trace")
        self.option = option
        #: why the trace stopped (None: every record was written)
        self.failed: str | None = None
        self._write = self._fh.write
        self.count = 0
        # `json.dumps(obj, separators=..., default=...)` builds this encoder on every call; one
        # made here writes the same text (a mission writes a sample record every simulated second)
        self._status = json.JSONEncoder(separators=(",", ":")).encode
        self._record = json.JSONEncoder(separators=(",", ":"), default=_default).encode

    def __call__(self, event: StatusChange) -> None:
        try:
            self._write(self._status(event.as_dict()) + "\n")
        except (OSError, ValueError) as exc:
            self._fail(exc)
            return
        self.count += 1

    def record(self, obj: dict[str, Any]) -> None:
        try:
            self._write(self._record(obj) + "\n")
        except (OSError, ValueError) as exc:
            self._fail(exc)

    def _fail(self, exc: BaseException) -> None:
        if self.failed is not None:
            return
        if isinstance(exc, ValueError) and not self._fh.closed:
            raise exc           # not a write failure: a record that cannot be encoded is a bug
        self._write = _drop
        self.failed = write_failed(self.option, self.path, exc if isinstance(exc, OSError) else OSError(
            0, "the file was closed"))
        if self._own:
            try:
                self._fh.close()
            except OSError:
                pass            # what is buffered cannot be written either

    def flush(self) -> None:
        if self.failed is None:
            try:
                self._fh.flush()
            except (OSError, ValueError) as exc:
                self._fail(exc)

    def close(self) -> None:
        if self._fh.closed:
            return
        self.flush()
        if self._own and not self._fh.closed:
            try:
                self._fh.close()
            except OSError as exc:
                self._fail(exc)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _default(o):
    if isinstance(o, Status):
        return o.value
    if isinstance(o, (set, tuple)):
        return list(o)
    return str(o)


#: the largest trace read back, the longest line in it, and the deepest nesting of a record
MAX_TRACE_BYTES = 256 << 20
MAX_TRACE_LINE = 1 << 20
MAX_RECORD_DEPTH = 16

_NUM = (int, float)
_OPT_NUM = (int, float, type(None))
_OPT_STR = (str, type(None))
_OPT_INT = (int, type(None))
#: the fields each record type must or may have, with their JSON types (what replay, draw
#: --trace and the plots read); records of other types are kept and ignored by them
_SHAPES: dict[str, dict[str, tuple[bool, tuple[type, ...]]]] = {
    "status": {"tick": (True, (int,)), "time": (True, _NUM), "path": (True, (str,)),
               "node_id": (True, (str,)), "old": (True, (str,)), "new": (True, (str,)),
               "name": (False, _OPT_STR), "uid": (False, _OPT_INT), "kind": (False, _OPT_STR)},
    "sim": {"kind": (True, (str,)), "time": (False, _NUM), "tick": (False, _OPT_INT),
            "detail": (False, _OPT_STR), "data": (False, (dict, type(None)))},
    "sample": {"t": (True, _NUM), "x": (True, _NUM), "y": (True, _NUM), "depth": (True, _NUM),
               "altitude": (False, _OPT_NUM), "seabed": (False, _OPT_NUM), "faults": (False, (list,))},
    "run": {"file": (False, _OPT_STR), "tree": (False, _OPT_STR), "scenario": (False, _OPT_STR),
            "seed": (False, _OPT_INT), "rate": (False, _OPT_NUM), "world": (False, (dict, type(None)))},
    "summary": {"status": (False, _OPT_STR), "outcome": (False, _OPT_STR), "ticks": (False, _OPT_INT),
                "sim_time": (False, _OPT_NUM), "summary": (False, (dict, type(None))),
                "plugin_errors": (False, (list, type(None)))},
}
#: the run summary's figures that a replay formats as numbers (each may be null: not measured)
_SUMMARY_NUMBERS = ("battery", "waypoints_believed", "waypoints_passed", "waypoints_missed", "waypoint_miss_max",
                    "nav_error_max", "nav_error_end", "track_error_max", "waypoint_tolerance", "collisions",
                    "seabed_contacts", "time_in_unsafe_state", "max_depth_excess", "abort_latency",
                    "abort_latency_ticks")
_STATUSES = frozenset(s.value for s in Status)
_JSON_NAMES = {dict: "an object", list: "a list", str: "a string", int: "an integer", float: "a number",
               bool: "true or false", type(None): "null"}


class TraceError(LoadError, ValueError):
    """A trace file that cannot be read back: located at its line (`file:line`); nothing of
    the line is quoted (the file may not be a trace at all)."""


def _bad(path: str, line: int, msg: str, col: int = 1) -> TraceError:
    return TraceError([Diagnostic(msg, SourceLoc(path, line, col),
                                  hint="a trace is what `btrun --trace FILE` writes: one JSON object a line",
                                  code="trace")])


def _type_name(v: Any) -> str:
    return _JSON_NAMES.get(type(v), type(v).__name__)


#: the largest integer a record may hold anywhere (a tick, a uid, a seed: 64 bits)
MAX_RECORD_INT = 1 << 64


def _shape_problem(obj: Any) -> str:
    """'' when `obj` nests at most MAX_RECORD_DEPTH levels and every integer in it is within
    MAX_RECORD_INT; else what is wrong."""
    stack = [(obj, 1)]
    while stack:
        o, d = stack.pop()
        if d > MAX_RECORD_DEPTH:
            return f"record is nested more than {MAX_RECORD_DEPTH} levels deep"
        if isinstance(o, dict):
            stack.extend((v, d + 1) for v in o.values())
        elif isinstance(o, list):
            stack.extend((v, d + 1) for v in o)
        elif isinstance(o, int) and not isinstance(o, bool) and not -MAX_RECORD_INT <= o <= MAX_RECORD_INT:
            return "record holds an integer larger than 2^64"
    return ""


def check_record(rec: Any, path: str, line: int) -> dict[str, Any]:
    """`rec` if it has the shape of a trace record, else a TraceError at `path:line`."""
    if not isinstance(rec, dict):
        raise _bad(path, line, f"a trace line must be a JSON object, not {_type_name(rec)}")
    problem = _shape_problem(rec)
    if problem:
        raise _bad(path, line, problem)
    kind = rec.get("type")
    if not isinstance(kind, str):
        raise _bad(path, line, "record has no \"type\" string")
    shape = _SHAPES.get(kind)
    if shape is None:
        return rec
    for field, (required, types) in shape.items():
        if field not in rec:
            if required:
                raise _bad(path, line, f"'{kind}' record is missing \"{field}\"")
            continue
        v = rec[field]
        if isinstance(v, bool) and bool not in types or not isinstance(v, types):
            want = " or ".join(dict.fromkeys(_JSON_NAMES.get(t, t.__name__) for t in types))
            raise _bad(path, line, f"'{kind}' record: \"{field}\" must be {want}, not {_type_name(v)}")
        if isinstance(v, float) and not math.isfinite(v):
            raise _bad(path, line, f"'{kind}' record: \"{field}\" must be a finite number")
    if kind == "status":
        for field in ("old", "new"):
            if rec[field] not in _STATUSES:
                raise _bad(path, line, f"'status' record: \"{field}\" must be one of "
                           + ", ".join(sorted(_STATUSES)))
    if kind == "sample" and not all(isinstance(f, str) for f in rec.get("faults", ())):
        raise _bad(path, line, "'sample' record: \"faults\" must be a list of strings")
    if kind == "summary" and isinstance(rec.get("summary"), dict):
        summ = rec["summary"]
        for field in ("distance", "waypoints_reached"):
            if field in summ and (isinstance(summ[field], bool) or not isinstance(summ[field], _NUM)):
                raise _bad(path, line, f"'summary' record: \"summary.{field}\" must be a number")
        # what the summary prints as numbers (`render.narrative.summary_lines`): a number, or null
        for field in _SUMMARY_NUMBERS:
            v = summ.get(field)
            if v is not None and (isinstance(v, bool) or not isinstance(v, _NUM)):
                raise _bad(path, line, f"'summary' record: \"summary.{field}\" must be a number or null")
        faults = summ.get("faults")
        if faults is not None and not (isinstance(faults, list) and all(isinstance(f, str) for f in faults)):
            raise _bad(path, line, "'summary' record: \"summary.faults\" must be a list of strings")
    return rec


def read_jsonl(path: str) -> list[dict[str, Any]]:
    """Read a trace back (`btrun replay`, `draw --trace`, plots).  A regular file of at most
    MAX_TRACE_BYTES; each line at most MAX_TRACE_LINE bytes, a JSON object with the shape of
    its record type (`check_record`).  Raises TraceError (a LoadError and a ValueError)
    located at the bad line."""
    from ..core.confine import read_regular
    data = read_regular(path, SourceLoc(path), "trace", MAX_TRACE_BYTES)
    out = []
    start = 0
    n = len(data)
    i = 0
    while start < n:
        i += 1
        end = data.find(b"\n", start)
        if end < 0:
            end = n
        if end - start > MAX_TRACE_LINE:
            raise _bad(path, i, f"line is longer than {MAX_TRACE_LINE:,} bytes")
        raw = data[start:end]
        start = end + 1
        if not raw.strip():
            continue
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise _bad(path, i, f"not UTF-8 text (byte 0x{raw[exc.start]:02x})", exc.start + 1) from None
        try:
            rec = json.loads(text)
        except json.JSONDecodeError as exc:
            raise _bad(path, i, f"not a JSON line: {exc.msg}", exc.colno) from None
        except RecursionError:
            raise _bad(path, i, f"record is nested more than {MAX_RECORD_DEPTH} levels deep") from None
        except ValueError:       # an integer of more than 4,300 digits (Python's int limit)
            raise _bad(path, i, "record holds an integer larger than 2^64") from None
        out.append(check_record(rec, path, i))
    return out


__all__ = ["StatusChange", "JsonlTrace", "read_jsonl", "check_record", "TraceError", "MAX_TRACE_BYTES", "MAX_TRACE_LINE",
           "write_failed", "write_errors", "on_write_error", "EXIT_WRITE_FAILED"]
