"""What `btrun` needs from this package: attach a publisher / logger to a run, export a trace,
read a .btlog for replay. Kept here so the CLI module only wires options."""

from __future__ import annotations

import os
from typing import Callable

from ..core.errors import BTError

LOG_SUFFIXES = (".btlog", ".db3", ".btdb")
DEFAULT_PORT = 1667

__all__ = ["Attachments", "check_log_path", "export_trace", "is_btlog", "LOG_SUFFIXES", "DEFAULT_PORT"]


class UsageProblem(BTError):
    """A bad --groot / --log / export request (exit code 2)."""

    exit_code = 2


def _problem(msg: str, hint: str | None = None) -> UsageProblem:
    return UsageProblem(msg, None, hint, "groot")


#: the most nodes a .btlog or the Groot2 protocol can name (a node's UID is a uint16)
MAX_UID = 0xFFFF
#: the latest time a log can hold: a .btlog's transition time is 48 bits of µs (about 8.9 years)
MAX_LOG_USEC = (1 << 48) - 1


def check_log_path(path: str, option: str = "--log") -> None:
    """Before anything flies: the log's format is known, and the file can be written as that log
    (its folder is there; an existing .db3 is BT.CPP's log, not someone else's database)."""
    if not path.lower().endswith(LOG_SUFFIXES):
        raise _problem(f"{option} {path}: unknown log format",
                       hint="use a .btlog file (BT.CPP's FileLogger2, Groot2 replays it) or .db3 / .btdb "
                            "(BT.CPP's SQLite logger)")
    if path.lower().endswith(".btlog"):
        folder = os.path.dirname(os.path.abspath(path))
        if os.path.isdir(path) and not os.path.islink(path):
            raise _problem(f"{option} {path}: cannot write it: it is a folder")
        if not os.path.isdir(folder):
            raise _problem(f"{option} {path}: cannot write it: its folder does not exist")
        return
    from .sqlite import LogFileError, check_log_file
    try:
        check_log_file(path)
    except LogFileError as exc:
        raise _problem(f"{option} {exc}", hint=exc.hint) from None


def check_uids(tree, what: str, who: str) -> None:
    """Refuse, before the first tick, a tree whose UIDs a 16-bit field cannot hold."""
    top = max((n.uid for n in tree.nodes), default=0)
    if top > MAX_UID:
        raise _problem(f"{what}: this tree has {len(tree.nodes):,} nodes; {who} numbers nodes with "
                       f"16 bits (at most {MAX_UID:,})",
                       hint="log to a .db3 file instead (BT.CPP's SQLite logger has no such limit), or split "
                            "the tree")


class Attachments:
    """What `btrun run`'s observer calls in `RunObserver.on_tree` (`attach(tree)`): starts the
    Groot2 publisher and/or a log on the built tree, before the first tick."""

    def __init__(self, *, groot: int | None, address: str, log: str | None, registry,
                 echo: Callable[[str], None], control: bool = False):
        self.groot, self.address, self.log, self.registry, self.echo = groot, address, log, registry, echo
        #: Groot2 may insert hooks and breakpoints (--groot-control); else it only watches
        self.control = control
        #: told every result a hook decides (the narrative)
        self.on_decision: Callable[[dict], None] | None = None
        self.items: list = []
        if groot is not None:
            from .publisher import GrootError, require_extra
            try:
                require_extra()
            except GrootError as exc:
                raise _problem(str(exc)) from None
        if log is not None:
            check_log_path(log)

    def __call__(self, tree) -> None:
        # checked before anything is opened or served: nothing dies mid-tick or at start
        if self.log is not None and self.log.lower().endswith(".btlog"):
            check_uids(tree, f"--log {self.log}", "a .btlog")
        if self.groot is not None:
            check_uids(tree, f"--groot {self.groot}", "Groot2's protocol")
        if self.log is not None:
            if self.log.lower().endswith(".btlog"):
                from .btlog import FileLogger2
                self.items.append(FileLogger2(tree, self.log, registry=self.registry))
            else:
                from .sqlite import LogFileError, SqliteLogger
                try:
                    self.items.append(SqliteLogger(tree, self.log, registry=self.registry))
                except LogFileError as exc:
                    raise _problem(f"--log {exc}", hint=exc.hint) from None
        if self.groot is not None:
            from .publisher import GrootError, Publisher
            try:
                pub = Publisher(tree, self.groot, address=self.address, registry=self.registry,
                                control=self.control)
            except GrootError as exc:
                raise _problem(str(exc), hint="pick another port: --groot PORT (it uses PORT and PORT+1)") from None
            self.items.append(pub)
            n = len(tree.nodes)
            note = (f"; Groot2's free edition monitors at most 20 nodes, this tree has {n}"
                    if n > 20 else "")
            if self.on_decision is not None:
                tree.add_decision_listener(self.on_decision)
            mode = ("hooks and breakpoints allowed (--groot-control)" if self.control else
                    "watch-only: hooks and breakpoints need --groot-control")
            self.echo(f"Groot2: serving '{tree.tree_id}' on tcp://{self.address}:{self.groot} "
                      f"(and {self.groot + 1}), {mode}{note}")

    def close(self) -> None:
        for item in reversed(self.items):
            item.close()
        self.items = []


def is_btlog(path: str) -> bool:
    from .btlog import MAGIC
    import stat
    try:  # only a regular file is opened (a FIFO or a device would block or never end)
        if not stat.S_ISREG(os.stat(path).st_mode):
            return False
        with open(path, "rb") as fh:
            return fh.read(len(MAGIC)) == MAGIC
    except OSError:
        return False


def export_trace(trace: str, out: str, registry, tree_file: str | None = None) -> tuple[int, str]:
    """Write a JSONL trace as a .btlog or SQLite file. Returns (transitions written, tree file).

    The tree is rebuilt from the file the trace names (or `tree_file`) for its XML and UIDs; the
    trace's own UIDs and paths must match it. A trace records what nodes *returned*, so the
    export has no resets of completed nodes to IDLE (a live `--log` has them)."""
    from ..api import load
    from ..core.status import Status
    from ..engine.trace import read_jsonl
    from .treeinfo import tree_info, write_tree_xml

    check_log_path(out, "-o")
    records = read_jsonl(trace)         # a TraceError (exit 2) located at the bad line
    head = next((r for r in records if r.get("type") == "run"), None)
    src = tree_file or (head or {}).get("file")
    if not src or not isinstance(src, str):
        raise _problem(f"{trace}: the trace does not say which tree it was recorded from",
                       hint="pass the tree file: --tree-file TREE.xml")
    if not tree_file:
        # a path read from the trace is untrusted: it must stay inside the current folder or the
        # trace's own (as includes stay inside their roots); --tree-file names any tree the user means
        from ..core.confine import resolve
        resolve(src, (os.path.realpath(os.getcwd()), os.path.realpath(os.path.dirname(os.path.abspath(trace)))),
                None, "the tree file named by the trace", shown=repr(src))
    if not os.path.exists(src):
        raise _problem(f"{trace}: the tree file '{src}' it was recorded from does not exist",
                       hint="run from the directory of the run, or pass --tree-file TREE.xml")
    tree = load(src, registry, tree_id=(head or {}).get("tree"))
    info = tree_info(tree)
    changes = []
    for r in records:
        if r.get("type") != "status":
            continue
        uid = r.get("uid")
        node = info.by_uid.get(uid) if isinstance(uid, int) else None
        if node is None or node.path != r.get("path"):
            raise _problem(f"{trace}: the trace does not match {src}: node {r.get('path')!r} (uid {uid}) is "
                           f"{node.path if node is not None else 'not in the tree'!r} there",
                           hint="export with the tree file the trace was recorded from: --tree-file")
        t = float(r["time"])               # (read_jsonl: a finite number)
        if t * 1e6 > MAX_LOG_USEC:
            raise _problem(f"{trace}: the trace's status change at time {t:g} s is later than a BT.CPP log can "
                           f"hold ({MAX_LOG_USEC / 1e6:,.0f} s, 2^48 µs)",
                           hint="a trace written by `btrun --trace` starts at 0 s; this one was edited")
        changes.append((max(int(round(t * 1e6)), 0), uid, Status(r["old"]), Status(r["new"])))
    end = max((c[0] for c in changes), default=0)
    start = int(os.path.getmtime(trace) * 1e6) - end
    xml = write_tree_xml(tree, registry, info)
    if out.lower().endswith(".btlog"):
        check_uids(tree, f"-o {out}", "a .btlog")
        from .btlog import write_btlog
        n = write_btlog(out, xml, start, ((t, uid, new) for t, uid, _old, new in changes))
    else:
        from .sqlite import write_sqlite
        from .sqlite import LogFileError
        nodes = [(n.uid, info.fullpath[n.uid]) for n in info.ordered_nodes()]
        try:
            n = write_sqlite(out, xml, nodes, start, changes)
        except LogFileError as exc:
            raise _problem(f"-o {exc}", hint=exc.hint) from None
    return n, src
