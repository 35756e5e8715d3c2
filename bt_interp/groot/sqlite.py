"""BT.CPP's SQLite logger (`SqliteLogger`, `.db3` / `.btdb`), with its schema exactly.

Tables: `Definitions` (one row per session: date, tree XML), `Nodes` (session, full path, UID),
`Transitions` (timestamp in µs since the epoch, made strictly increasing as BT.CPP does; session;
UID; duration of a RUNNING phase when it ends, else 0; status number; extra data ''). Every
stored-status change is a row, resets to IDLE included. Under `--sim` a timestamp is the wall
clock when the logger started plus the simulated time since then.
"""

from __future__ import annotations

import sqlite3
import time

from ..core.errors import printable
from ..core.status import IDLE, RUNNING
from ..engine import watch
from .protocol import STATUS_CODE
from .treeinfo import tree_info, write_tree_xml

#: BT.CPP 4.8's statements, verbatim (the schema is the interface)
SCHEMA = (
    "CREATE TABLE IF NOT EXISTS Transitions ("
    "timestamp  INTEGER PRIMARY KEY NOT NULL, "
    "session_id INTEGER NOT NULL, "
    "node_uid   INTEGER NOT NULL, "
    "duration   INTEGER, "
    "state      INTEGER NOT NULL,"
    "extra_data VARCHAR );",
    "CREATE TABLE IF NOT EXISTS Nodes ("
    "session_id INTEGER NOT NULL, "
    "fullpath   VARCHAR, "
    "node_uid   INTEGER NOT NULL );",
    "CREATE TABLE IF NOT EXISTS Definitions ("
    "session_id INTEGER PRIMARY KEY AUTOINCREMENT, "
    "date       TEXT NOT NULL,"
    "xml_tree   TEXT NOT NULL);",
)

__all__ = ["SqliteLogger", "SCHEMA", "write_sqlite", "check_log_file", "LogFileError"]

#: BT.CPP's tables and their columns: an existing file must have these and no others to be written
_TABLES = {"Transitions": ["timestamp", "session_id", "node_uid", "duration", "state", "extra_data"],
           "Nodes": ["session_id", "fullpath", "node_uid"],
           "Definitions": ["session_id", "date", "xml_tree"]}
_SQLITE_MAGIC = b"SQLite format 3\x00"


class LogFileError(ValueError):
    """An SQLite log target btrun will not write (says which file and why; `hint`: what to do)."""

    def __init__(self, message: str, hint: str = "name a new file, or remove this one if it is yours to lose"):
        super().__init__(message)
        self.hint = hint


def check_log_file(path: str) -> None:
    """Before anything flies: `path` may be written as BT.CPP's SQLite log. It is missing (and its
    folder is there), empty, or an SQLite file holding BT.CPP's logger tables and nothing else.
    A file that is not SQLite, or holds other tables, is refused (LogFileError): it is someone
    else's data, not a log to overwrite."""
    import os
    import stat
    p = str(path)
    try:
        st = os.lstat(p)
    except FileNotFoundError:
        folder = os.path.dirname(os.path.abspath(p))
        if not os.path.isdir(folder):
            raise LogFileError(f"cannot create '{p}': its folder does not exist",
                               hint="make the folder first, or name a file in one that exists") from None
        if not os.access(folder, os.W_OK):
            raise LogFileError(f"cannot create '{p}': the folder is not writable",
                               hint="name a file in a folder you can write") from None
        return
    if stat.S_ISLNK(st.st_mode):
        return                              # replaced by a file of its own (`safewrite`), never followed
    if stat.S_ISDIR(st.st_mode):
        raise LogFileError(f"cannot write '{p}': it is a folder", hint="name a file")
    if not stat.S_ISREG(st.st_mode):
        raise LogFileError(f"cannot write '{p}': it is not a regular file", hint="name a regular file")
    if st.st_size == 0:
        return
    try:
        with open(p, "rb") as fh:
            head = fh.read(len(_SQLITE_MAGIC))
    except OSError as exc:
        raise LogFileError(f"cannot read '{p}': {exc.strerror}") from None
    if head != _SQLITE_MAGIC:
        raise LogFileError(f"'{p}' exists and is not an SQLite database: btrun does not overwrite it")
    try:
        con = sqlite3.connect(f"file:{_uri(p)}?mode=ro", uri=True)
        con.text_factory = lambda b: b.decode("utf-8", "replace")   # names in a file need not be UTF-8
        try:
            tables = {name for (name,) in con.execute(
                "SELECT name FROM sqlite_master WHERE type='table' AND name NOT LIKE 'sqlite_%'")}
            cols = {t: [r[1] for r in con.execute(f'PRAGMA table_info("{t}")')] for t in tables & set(_TABLES)}
        finally:
            con.close()
    except (sqlite3.Error, UnicodeDecodeError) as exc:    # (sqlite's own message may not be UTF-8)
        why = "its text is not UTF-8" if isinstance(exc, UnicodeDecodeError) else printable(str(exc))
        raise LogFileError(f"'{p}' is not a readable SQLite database ({why})") from None
    other = sorted(tables - set(_TABLES))
    wrong = sorted(t for t, c in cols.items() if c != _TABLES[t])
    if other or wrong:
        what = (f"other tables ({printable(', '.join(other[:5]))[:200]})" if other
                else f"table {wrong[0]} with other columns than BT.CPP's logger's")
        raise LogFileError(f"'{p}' is an SQLite database with {what}: it is not a BT.CPP log, btrun does not "
                           "overwrite it")


def _uri(p: str) -> str:
    from urllib.parse import quote
    return quote(p)


def _open(path: str, append: bool) -> sqlite3.Connection:
    p = str(path)
    if not (p.endswith(".db3") or p.endswith(".btdb")):
        raise ValueError("SqliteLogger: the file extension must be [.db3] or [.btdb]")
    check_log_file(p)
    from ..core.safewrite import open_stream, replace, temp_beside
    if append:
        open_stream(p, "ab").close()        # a link there is replaced by a file, never followed
    else:
        # every row would be deleted (BT.CPP's append=false): start from a new, empty file, so
        # that nothing of the old one (a page damaged past its table list) is written into
        replace(temp_beside(p), p)
    con = sqlite3.connect(p, check_same_thread=False)
    try:
        for stmt in SCHEMA:
            con.execute(stmt)
        if not append:
            con.execute("DELETE from Transitions;")
            con.execute("DELETE from Definitions;")
            con.execute("DELETE from Nodes;")
    except (sqlite3.Error, UnicodeDecodeError) as exc:    # damaged past its header and table list
        con.close()
        why = "its text is not UTF-8" if isinstance(exc, UnicodeDecodeError) else printable(str(exc))
        raise LogFileError(f"'{p}' is not a usable SQLite database ({why})") from None
    return con


def _session(con: sqlite3.Connection, xml: str, nodes) -> int:
    con.execute("INSERT into Definitions (date, xml_tree) VALUES (datetime('now','localtime'),?);", (xml,))
    (session,) = con.execute("SELECT MAX(session_id) FROM Definitions LIMIT 1;").fetchone()
    con.executemany("INSERT INTO Nodes VALUES (?, ?, ?)", [(session, path, uid) for uid, path in nodes])
    con.commit()
    return session


class _Rows:
    """BT.CPP's row rule: strictly increasing timestamps, durations of RUNNING phases."""

    def __init__(self, session: int):
        self.session = session
        self.mono = 0
        self.started: dict[int, int] = {}
        self.rows: list[tuple] = []

    def add(self, usec: int, uid: int, old, new) -> None:
        self.mono = max(self.mono + 1, usec)
        elapsed = 0
        if old is IDLE and new is RUNNING:
            self.started[uid] = self.mono
        if old is RUNNING and new is not RUNNING:
            elapsed = self.mono - self.started.get(uid, 0)
        self.rows.append((self.mono, self.session, uid, elapsed, STATUS_CODE[new], ""))


class SqliteLogger:
    """Log every status change of `tree` to an SQLite file with BT.CPP's schema until `close()`.
    `append=True` keeps earlier sessions (BT.CPP's `append`)."""

    def __init__(self, tree, path: str, *, append: bool = False, registry=None):
        self.tree = tree
        self.path = str(path)
        self._con: sqlite3.Connection | None = _open(path, append)
        info = tree_info(tree)
        self.session = _session(self._con, write_tree_xml(tree, registry, info),
                                [(n.uid, info.fullpath[n.uid]) for n in info.ordered_nodes()])
        self._rows = _Rows(self.session)
        self._epoch = int(time.time() * 1e6)
        self._now = tree.clock.now
        self._t0 = self._now()
        #: why the log stopped (None: every change was written)
        self.failed: str | None = None
        watch.add(tree, self._on_change, raw=True)

    def _on_change(self, node, old, new) -> None:
        self._rows.add(self._epoch + int(round((self._now() - self._t0) * 1e6)), node.uid, old, new)
        if len(self._rows.rows) >= 4096:
            self.flush()

    def flush(self) -> None:
        """Write the rows gathered so far.  A write that fails (disk full, an I/O error) stops the log,
        never the tree: `bt_interp.engine.trace.write_failed` says so and nothing more is logged."""
        rows, self._rows.rows = self._rows.rows, []
        if self._con is None:
            return
        try:
            if rows:
                self._con.executemany("INSERT INTO Transitions VALUES (?, ?, ?, ?, ?, ?)", rows)
            self._con.commit()
        except (sqlite3.Error, OSError) as exc:
            self._fail(exc)

    def _fail(self, exc: BaseException) -> None:
        from ..engine.trace import write_failed
        self.failed = write_failed("--log", self.path, exc)
        con, self._con = self._con, None  # (the watch stays until close: no re-specialising mid-tick)
        if con is not None:
            try:
                con.close()      # what was not committed is rolled back: the rows before it stay
            except sqlite3.Error:
                pass

    def close(self) -> None:
        watch.remove(self.tree, self._on_change)
        if self._con is None:
            return
        self.flush()
        if self._con is None:    # the last rows could not be written
            return
        try:
            self._con.execute("PRAGMA optimize;")
            self._con.close()
        except (sqlite3.Error, OSError) as exc:
            self._fail(exc)
        self._con = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def write_sqlite(path: str, xml: str, nodes, start_usec: int, changes) -> int:
    """A whole session from (usec since start, uid, old, new) changes (`btrun export`): made in a
    temporary file beside `path` and moved over it when complete (`bt_interp.core.safewrite`)."""
    from ..core.safewrite import replace, temp_beside
    if not (str(path).endswith(".db3") or str(path).endswith(".btdb")):
        raise ValueError("SqliteLogger: the file extension must be [.db3] or [.btdb]")
    check_log_file(str(path))
    tmp = temp_beside(path)
    try:
        con = sqlite3.connect(tmp)
        try:
            for stmt in SCHEMA:
                con.execute(stmt)
            rows = _Rows(_session(con, xml, nodes))
            for usec, uid, old, new in changes:
                rows.add(start_usec + usec, uid, old, new)
            con.executemany("INSERT INTO Transitions VALUES (?, ?, ?, ?, ?, ?)", rows.rows)
            con.commit()
        finally:
            con.close()
    except BaseException:
        import os
        for leftover in (tmp, tmp + "-journal"):
            try:
                os.unlink(leftover)
            except OSError:
                pass
        raise
    replace(tmp, path)
    return len(rows.rows)
