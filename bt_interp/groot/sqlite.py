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

from ..status import IDLE, RUNNING
from .. import watch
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

__all__ = ["SqliteLogger", "SCHEMA", "write_sqlite"]


def _open(path: str, append: bool) -> sqlite3.Connection:
    p = str(path)
    if not (p.endswith(".db3") or p.endswith(".btdb")):
        raise ValueError("SqliteLogger: the file extension must be [.db3] or [.btdb]")
    con = sqlite3.connect(p, check_same_thread=False)
    for stmt in SCHEMA:
        con.execute(stmt)
    if not append:
        con.execute("DELETE from Transitions;")
        con.execute("DELETE from Definitions;")
        con.execute("DELETE from Nodes;")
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
        watch.add(tree, self._on_change, raw=True)

    def _on_change(self, node, old, new) -> None:
        self._rows.add(self._epoch + int(round((self._now() - self._t0) * 1e6)), node.uid, old, new)
        if len(self._rows.rows) >= 4096:
            self.flush()

    def flush(self) -> None:
        rows, self._rows.rows = self._rows.rows, []
        if self._con is None:
            return
        if rows:
            self._con.executemany("INSERT INTO Transitions VALUES (?, ?, ?, ?, ?, ?)", rows)
        self._con.commit()

    def close(self) -> None:
        if self._con is None:
            return
        watch.remove(self.tree, self._on_change)
        self.flush()
        assert self._con is not None
        self._con.execute("PRAGMA optimize;")
        self._con.close()
        self._con = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def write_sqlite(path: str, xml: str, nodes, start_usec: int, changes) -> int:
    """A whole session from (usec since start, uid, old, new) changes (`btrun export`)."""
    con = _open(path, False)
    rows = _Rows(_session(con, xml, nodes))
    for usec, uid, old, new in changes:
        rows.add(start_usec + usec, uid, old, new)
    con.executemany("INSERT INTO Transitions VALUES (?, ?, ?, ?, ?, ?)", rows.rows)
    con.commit()
    con.close()
    return len(rows.rows)
