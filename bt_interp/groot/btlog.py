"""BT.CPP's FileLogger2 format (`.btlog`, what Groot2 replays), written and read.

The file: the 18 bytes `BTCPP4-FileLogger2`, a protocol byte (1), the length of the tree XML
(int32, little-endian), the XML (`write_tree_xml`: `_uid`, `_fullpath`, node models), the start
time (int64, µs since the epoch), then one 9-byte transition per stored-status change: µs since
the start (6 bytes), node UID (uint16), status (uint8, BT.CPP's NodeStatus number). Every change
is logged, resets to IDLE included, as BT.CPP's logger does.

Times: the start time is the wall clock when the logger started; each transition's offset is
the tree's clock, so under `--sim` the offsets are simulated time.
"""

from __future__ import annotations

import struct
import time
from dataclasses import dataclass
from typing import Any, Iterator, Optional

from ..core.status import IDLE, RUNNING, Status
from ..engine import watch
from .protocol import CODE_STATUS, STATUS_CODE, TRANSITION_SIZE, pack_time, pack_transition, pack_transition_tail
from .treeinfo import write_tree_xml

MAGIC = b"BTCPP4-FileLogger2"
_KINDS = {"Action", "Condition", "Control", "Decorator", "SubTree"}

__all__ = ["FileLogger2", "BtLog", "BtLogError", "read_btlog", "btlog_records", "write_btlog", "MAGIC",
           "MAX_LOG_XML", "MAX_LOG_NODES", "MAX_LOG_CHANGES"]


def _header(xml: str, start_usec: int) -> bytes:
    data = xml.encode("utf-8")
    return MAGIC + bytes([1]) + struct.pack("<i", len(data)) + data + struct.pack("<q", start_usec)


def _nothing(_data: Any) -> int:
    """The write of a log that failed."""
    return 0


class FileLogger2:
    """Log every status change of `tree` to `path` (.btlog) until `close()`.

    A change costs an append to a buffer: the 6-byte time is packed once per clock reading (a
    simulated tick makes some 60 changes at one time), and the buffer goes to the file every
    `BUFFER` bytes, at `flush()` and at `close()`.
    """

    #: bytes of transitions kept before they are written (7,281 changes)
    BUFFER = 65_529

    def __init__(self, tree, path: str, *, registry=None):
        if not str(path).endswith(".btlog"):
            raise ValueError("FileLogger2: the file extension must be [.btlog]")
        self.tree = tree
        self.path = str(path)
        from ..core.safewrite import open_stream
        self._fh = open_stream(path, "wb")        # never through a link
        self._now = tree.clock.now
        self._t0 = self._now()
        self._t = None                            # the clock reading `_stamp` packs
        self._stamp = b""
        self._buf = bytearray()
        self._written = 0                         # transitions handed to the file
        self._write: Any = self._fh.write
        self._code = dict(STATUS_CODE)
        #: why the log stopped (None: every change was written)
        self.failed: str | None = None
        try:
            self._write(_header(write_tree_xml(tree, registry), int(time.time() * 1e6)))
        except OSError as exc:
            self._fail(exc)
        watch.add(tree, self._on_change, raw=True)

    @property
    def count(self) -> int:
        """The status changes logged so far (written, or waiting in the buffer while the file takes them)."""
        return self._written + (len(self._buf) // TRANSITION_SIZE if self.failed is None else 0)

    def _on_change(self, node, old, new) -> None:
        t = self._now()
        if t != self._t:
            self._t = t
            usec = int((t - self._t0) * 1e6 + 0.5)
            self._stamp = pack_time(usec)
        buf = self._buf
        buf += self._stamp
        buf += pack_transition_tail(node.uid, self._code[new])
        if len(buf) >= self.BUFFER:
            self._drain()

    def _drain(self) -> None:
        buf, self._buf = self._buf, bytearray()
        if self.failed is not None:
            return
        try:
            self._write(buf)
        except OSError as exc:   # disk full: the log stops, never the tree
            self._fail(exc)
            return
        self._written += len(buf) // TRANSITION_SIZE

    def _fail(self, exc: OSError) -> None:
        from ..engine.trace import write_failed
        if self.failed is not None:
            return
        self.failed = write_failed("--log", self.path, exc)
        self._write = _nothing       # (the watch stays until close: no re-specialising mid-tick)
        try:
            self._fh.close()
        except OSError:
            pass                 # what is buffered cannot be written either

    def flush(self) -> None:
        if self.failed is None:
            self._drain()
            try:
                self._fh.flush()
            except OSError as exc:
                self._fail(exc)

    def close(self) -> None:
        watch.remove(self.tree, self._on_change)
        if self._fh.closed:
            return
        self._drain()
        try:
            self._fh.close()
        except OSError as exc:
            self._fail(exc)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def write_btlog(path: str, xml: str, start_usec: int, transitions) -> int:
    """Write a whole .btlog from (usec, uid, Status) transitions (`btrun export`)."""
    from ..core.safewrite import atomic
    n = 0
    with atomic(path, "wb") as fh:               # whole or not at all, never through a link
        fh.write(_header(xml, start_usec))
        for usec, uid, status in transitions:
            fh.write(pack_transition(usec, uid, status))
            n += 1
    return n


#: the largest tree XML a .btlog may carry (a tree of 65,535 nodes takes about 10 MB)
MAX_LOG_XML = 16 << 20
#: the most nodes a log's tree may expand to: a transition names its node with 16 bits
MAX_LOG_NODES = 0xFFFF
#: the most status changes read back from a .btlog (each is a record in memory, some 500
#: bytes: about 125 MB at most; the paper's 33-minute mission makes about 4,500)
MAX_LOG_CHANGES = 250_000
_UNPACK = struct.Struct("<IHHB")


class BtLogError(ValueError):
    """A .btlog that cannot be read back (the message names the file and what is wrong)."""


@dataclass
class BtLog:
    xml: str
    start_usec: int
    #: the transitions as stored: 9 bytes each (`iter_transitions`, `transitions`)
    body: bytes = b""
    #: bytes at the end that do not make a whole transition (a writer that was killed)
    trailing: int = 0

    def iter_transitions(self) -> Iterator[tuple[int, int, int]]:
        """(µs since start, uid, BT.CPP status number), one at a time (none held in memory)."""
        n = len(self.body) - len(self.body) % 9
        for lo, hi, uid, code in _UNPACK.iter_unpack(memoryview(self.body)[:n]):
            yield lo | (hi << 32), uid, code

    @property
    def transitions(self) -> list[tuple[int, int, int]]:
        return list(self.iter_transitions())


def read_btlog(path: str) -> BtLog:
    """Read a .btlog (ours or BT.CPP's). Raises ValueError saying what is wrong with the file."""
    from ..core.confine import read_regular
    from ..core.model import SourceLoc
    from ..engine.trace import MAX_TRACE_BYTES
    data = read_regular(path, SourceLoc(path), ".btlog", MAX_TRACE_BYTES)  # a regular file, bounded
    if not data.startswith(MAGIC):
        raise BtLogError(f"{path}: not a .btlog file (it does not start with {MAGIC.decode()})")
    pos = len(MAGIC)
    if len(data) < pos + 5:
        raise BtLogError(f"{path}: truncated .btlog header")
    if data[pos] != 1:
        raise BtLogError(f"{path}: unsupported .btlog protocol {data[pos]} (this reader knows 1)")
    (size,) = struct.unpack_from("<i", data, pos + 1)
    pos += 5
    if size > MAX_LOG_XML:
        raise BtLogError(f"{path}: the log's tree XML is {size:,} bytes, more than the {MAX_LOG_XML:,} read back")
    if size < 0 or len(data) < pos + size + 8:
        raise BtLogError(f"{path}: truncated .btlog (the tree XML says {size} bytes)")
    xml = data[pos:pos + size].decode("utf-8", errors="replace")
    pos += size
    (start,) = struct.unpack_from("<q", data, pos)
    body = data[pos + 8:]
    return BtLog(xml, start, body, len(body) % 9)


# -- a .btlog as trace records (btrun replay / --plot) --------------------------------------------
@dataclass
class _NodeInfo:
    node_id: str
    name: str
    kind: str
    path: str


def _node_table(xml: str) -> tuple[str, dict[int, _NodeInfo], int]:
    """(main tree ID, uid -> node) from the XML of a .btlog; paths as bt_interp writes them
    (`Main/Sequence/Child`, repeated labels numbered #1, #2...).

    The XML comes from a file: it is walked without recursion, a SubTree is expanded through
    the `<BehaviorTree _fullpath=...>` it names, and the whole is bounded: at most
    MAX_LOG_NODES nodes (a transition's UID is 16 bits; SubTrees that name the same tree
    several times at every level would otherwise expand exponentially), at most
    `limits.MAX_DEPTH` levels, and no SubTree that expands a tree it is already inside."""
    from ..formats.limits import MAX_DEPTH
    from ..core.model import unique_labels as _unique_labels

    from lxml import etree

    # a log may come from anywhere: no entities, no network, no huge trees
    parser = etree.XMLParser(resolve_entities=False, no_network=True, huge_tree=False, remove_comments=True,
                             remove_pis=True)
    try:
        root = etree.fromstring(xml.encode("utf-8"), parser)
    except etree.XMLSyntaxError as exc:
        raise BtLogError(f"the log's tree XML is not well-formed: {exc}") from None
    if not isinstance(root.tag, str):
        raise BtLogError("the log's tree XML has no <BehaviorTree>")
    kinds: dict[str, str] = {}
    model = root.find("TreeNodesModel")
    if model is not None:
        for m in model:
            if m.tag in _KINDS and m.get("ID"):
                kinds[m.get("ID")] = m.tag
    trees = [t for t in root.findall("BehaviorTree")]
    if not trees:
        raise BtLogError("the log's tree XML has no <BehaviorTree>")
    by_fullpath: dict[str, Any] = {}
    for t in trees:
        by_fullpath.setdefault(t.get("_fullpath", ""), t)
    main = trees[0]
    table: dict[int, _NodeInfo] = {}

    def label(e: Any) -> str:
        if e.tag == "SubTree":
            seg = e.get("_fullpath", "").rsplit("/", 1)[-1]
            ref = e.get("ID", "SubTree")
            return ref if seg == f"{ref}::{e.get('_uid')}" or not seg else seg
        return e.get("name") or e.tag

    def uid_of(e: Any) -> int:
        raw = e.get("_uid", "0")
        if not (raw.isascii() and raw.isdigit() and len(raw) <= 5):
            raise BtLogError(f"the log's tree XML: node <{e.tag}> has _uid={raw[:20]!r}, not a number "
                             f"from 0 to {MAX_LOG_NODES}")
        return int(raw)

    if _expanded_size(main, by_fullpath) > MAX_LOG_NODES:   # said before a single path is built
        raise BtLogError(f"the log's tree expands to more than {MAX_LOG_NODES:,} nodes (the most a .btlog "
                         "can number)")
    main_id = main.get("ID", "Main")
    root_uid = 0
    count = 0
    # (element, its path, its depth, the trees it is inside: (tree element, outer chain) or None)
    Chain = Optional[tuple[Any, Any]]
    todo: list[tuple[Any, str, int, Chain]] = []
    for top in reversed([k for k in main if isinstance(k.tag, str)]):
        todo.append((top, main_id, 1, (main, None)))       # the root's path is the tree's ID
    for top in main:
        if isinstance(top.tag, str):
            root_uid = root_uid or uid_of(top)
    while todo:
        e, path, depth, chain = todo.pop()
        count += 1
        if count > MAX_LOG_NODES:
            raise BtLogError(f"the log's tree expands to more than {MAX_LOG_NODES:,} nodes (the most a .btlog "
                             "can number)")
        if depth > MAX_DEPTH:
            raise BtLogError(f"the log's tree is more than {MAX_DEPTH} levels deep with its SubTrees expanded "
                             f"(the limit is {MAX_DEPTH})")
        uid = uid_of(e)
        if e.tag == "SubTree":
            table[uid] = _NodeInfo("SubTree", label(e), "SubTree", path)
            inner = by_fullpath.get(e.get("_fullpath", ""))
            link: Chain = chain
            while link is not None and inner is not None:
                if link[0] is inner:
                    raise BtLogError(f"the log's tree: SubTree {path!r} (uid {uid}) expands "
                                     f"'{inner.get('ID', '?')}', a tree it is inside of")
                link = link[1]
            kids = [k for k in inner if isinstance(k.tag, str)] if inner is not None else []
            chain = (inner, chain) if inner is not None else chain
        else:
            table[uid] = _NodeInfo(e.tag, e.get("name") or e.tag, kinds.get(e.tag, ""), path)
            kids = [k for k in e if isinstance(k.tag, str)]
        labels = [label(k) for k in kids]
        if len(labels) > 1 and len(set(labels)) != len(labels):
            labels = _unique_labels(labels)
        for k, lab in reversed(list(zip(kids, labels))):
            todo.append((k, f"{path}/{lab}", depth + 1, chain))
    return main_id, table, root_uid


def _expanded_size(main: Any, by_fullpath: dict[str, Any]) -> int:
    """How many nodes `_node_table` would walk (its SubTrees expanded), counted per tree once, not
    per expansion: a 4 KB log whose trees each name the next one twice expands to 2^n nodes, and
    building their paths before the bound is met took seconds. At most MAX_LOG_NODES + 1; 0 for a
    tree that expands a tree it is inside of (the walk itself says that, at the place it meets it)."""
    def inner(e: Any) -> Any:
        return by_fullpath.get(e.get("_fullpath", "")) if e.tag == "SubTree" else None

    own: dict[Any, tuple[int, list[Any]]] = {}

    def scan(tree: Any) -> tuple[int, list[Any]]:
        count, refs = 0, []
        todo = [k for k in tree if isinstance(k.tag, str)]
        while todo:
            e = todo.pop()
            count += 1
            t = inner(e)
            if t is not None:
                refs.append(t)
            elif e.tag != "SubTree":
                todo.extend(k for k in e if isinstance(k.tag, str))
        return count, refs

    sizes: dict[Any, int] = {}
    started: set[Any] = set()
    stack = [main]
    while stack:
        tree = stack[-1]
        if tree in sizes:
            stack.pop()
            continue
        if tree not in own:
            own[tree] = scan(tree)
        count, refs = own[tree]
        if tree not in started:
            started.add(tree)
            if any(r in started and r not in sizes for r in refs):
                return 0
            missing = [r for r in refs if r not in sizes]
            if missing:
                stack.extend(missing)
                continue
        sizes[tree] = min(MAX_LOG_NODES + 1, count + sum(sizes[r] for r in refs))
        stack.pop()
    return sizes[main]


def btlog_records(log: BtLog, file: str = "") -> list[dict]:
    """The log as trace records (`bt_interp.engine.trace` semantics: resets of completed nodes to IDLE are
    left out, a halt of a RUNNING node is RUNNING -> IDLE). A .btlog has no tick numbers (0)."""
    main_id, table, root_uid = _node_table(log.xml)
    records: list[dict] = [{"type": "run", "file": file, "tree": main_id, "sim": False, "source": "btlog",
                            "start_usec": log.start_usec}]
    last: dict[int, Status] = {}
    root_last: tuple[Status | None, Status | None] | None = None
    changes = 0
    for usec, uid, code in log.iter_transitions():
        if uid == root_uid:
            root_last = (CODE_STATUS.get(code), root_last[0] if root_last else IDLE)
        new = CODE_STATUS.get(code)
        info = table.get(uid)
        if new is None or info is None:
            continue
        old = last.get(uid, IDLE)
        if new is IDLE and old is not RUNNING:
            continue  # a reset, not a change of what the node returned
        if new is old:
            continue
        last[uid] = new
        changes += 1
        if changes > MAX_LOG_CHANGES:
            raise BtLogError(f"{file or 'the log'}: more than {MAX_LOG_CHANGES:,} status changes (the most "
                             "read back)")
        records.append({"type": "status", "tick": 0, "time": usec / 1e6, "path": info.path,
                        "node_id": info.node_id, "name": info.name, "uid": uid, "kind": info.kind,
                        "old": old.value, "new": new.value})
    if root_last is not None:
        # a log holds no outcome: say how it ends (the root's last status; back to IDLE after
        # SUCCESS/FAILURE is the end of a run, after RUNNING a halt)
        end, before = root_last
        status = (before if end is IDLE else end) or IDLE
        how = {"SUCCESS": "success", "FAILURE": "failure"}.get(status.value, "still running")
        if end is IDLE and before is RUNNING:
            how = "halted"
        status_recs = [r for r in records if r["type"] == "status"]
        span = float(status_recs[-1]["time"] - status_recs[0]["time"]) if status_recs else 0.0
        records.append({"type": "summary", "status": status.value, "outcome": f"the log ends: {how}",
                        "ticks": None, "sim_time": None, "summary": {}, "transitions": len(status_recs),
                        "span": span})
    return records
