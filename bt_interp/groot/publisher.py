"""`Publisher(tree, port)`: a running tree served to Groot2 as BT.CPP's `Groot2Publisher` serves it.

A ZMQ REP server on PORT answers Groot2's requests (a thread of its own); a PUB socket on PORT+1
announces breakpoints reached. The STATUS buffer is made when Groot2 asks for it, from each node's
stored status, and for an IDLE node the status it had before its last reset (`Node._prev`, BT.CPP's
10 + previous status), which the engine keeps while the publisher observes the tree
(`bt_interp.engine.watch.add_snapshot`): watching costs no call per status change. While Groot2 records
transitions, or the tree has an UnsetBlackboard whose removal the blackboard dumps must show, the
publisher is a listener of every change instead (`bt_interp.engine.watch.add`), as BT.CPP's is; and from
its start until every node that was not IDLE (or had been reset while watched) has changed once,
so that those show 0, as in BT.CPP's buffer, until they change. Hooks wrap the node's `tick` on the
instance while they exist; a BREAKPOINT blocks the ticking thread before (or after) the node
until Groot2 unlocks it with the status to use, a REPLACE hook substitutes its status without
stopping. When no request has arrived for `max_heartbeat_delay` seconds (Groot2 is gone) every
hook is disabled and a paused tree goes on; hooks are enabled again when requests come back.

Differences from BT.CPP, on purpose: the server binds 127.0.0.1 unless `address` says otherwise
(a breakpoint stops a vehicle: exposing that on every interface must be asked for); watching is
read-only unless `control=True` (`btrun --groot-control`): any local process can reach the port, and
a hook decides a node's result, so without it a hook or breakpoint request gets an error reply
(`CONTROL_REFUSED`); every result a hook decides is reported to the tree (`Tree.hook_decided`: the
trace, the narrative and the summary mark it). A request is bounded (`MAX_REQUEST_BYTES` per part,
`MAX_REQUEST_PARTS` parts, larger ones are dropped by ZMQ or here) and a bad one of any kind gets an
error reply and the server goes on (BT.CPP 4.8 ends the server thread on a malformed JSON payload).
"""

from __future__ import annotations

import collections
import enum
import json
import struct
import threading
import time
from typing import Any

from ..core.status import FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS, Status
from ..engine import watch
from . import protocol as P
from .treeinfo import _model_of, tree_info, write_tree_xml

__all__ = ["Publisher", "GrootError", "BadRequest", "require_extra", "CONTROL_REFUSED", "MAX_REQUEST_BYTES",
           "MAX_REQUEST_PARTS", "REQUEST_TOO_LARGE"]

#: the largest message part a client may send (ZMQ's MAXMSGSIZE: a larger one drops the connection);
#: Groot2's requests are a header, a hook's JSON or a list of subtree names: a few hundred bytes
MAX_REQUEST_BYTES = 1 << 20
#: Groot2's requests have at most 2 parts: the parts after the first few are read and dropped
MAX_REQUEST_PARTS = 4
#: status changes kept for GET_TRANSITIONS while recording (older ones are dropped)
MAX_TRANSITIONS = 1000
#: wall s without a request after which Groot2 is taken for gone: hooks disabled, a paused tree goes on
HEARTBEAT_DELAY = 5.0
#: the most digits of an integer in a request's JSON
MAX_INT_DIGITS = 20
#: ms a reply (or a breakpoint's announcement) may wait for a slow client before it is dropped
SEND_TIMEOUT_MS = 1000
#: the error reply to a hook or breakpoint request while the tree is watched read-only
CONTROL_REFUSED = (b"hooks and breakpoints are refused: this tree is watched read-only "
                   b"(run btrun with --groot-control to let Groot2 decide results)")
#: the error reply to a request of more than MAX_REQUEST_PARTS parts or a part over MAX_REQUEST_BYTES
#: (handed to `handle` by another transport: the server's socket never lets one through)
REQUEST_TOO_LARGE = b"the request is too large"
#: the requests that change how the tree ticks
_CONTROL_KINDS = (P.HOOK_INSERT, P.BREAKPOINT_UNLOCK)


class _NodeHooks:
    """One node's injected pre/post tick callbacks (`Node._hooks`, run by `Node.execute_tick`)."""

    __slots__ = ("pub", "uid")

    def __init__(self, pub: "Publisher", uid: int) -> None:
        self.pub = pub
        self.uid = uid

    def before(self, node: Any) -> Status | None:
        """A substituted result (the node's own tick is skipped), or None."""
        h = self.pub._pre.get(self.uid)
        if h is not None:
            st = node.status
            if st is IDLE or st is RUNNING:
                mode = h.mode
                o = self.pub._run_hook(h, node)
                if o is SUCCESS or o is FAILURE:
                    _decided(node, o, "pre", mode, None)
                    return o
        return None

    def after(self, node: Any, s: Status) -> Status | None:
        """The result that replaces `s`, or None."""
        h = self.pub._post.get(self.uid)
        if h is not None:
            mode = h.mode
            o = self.pub._run_hook(h, node)
            if o is SUCCESS or o is FAILURE:
                _decided(node, o, "post", mode, s)
                return o
        return None


def _decided(node: Any, status: Status, position: str, mode: int, own: Status | None) -> None:
    """Tell the node's tree that a Groot2 hook decided its result (`Tree.hook_decided`)."""
    tree = node.ctx.tree
    if tree is not None:
        tree.hook_decided(node, status, f"Groot2 {'breakpoint' if mode == 0 else 'REPLACE hook'} ({position})", own)


class GrootError(RuntimeError):
    """The Groot2 publisher cannot start (missing extra, port in use)."""


def require_extra():
    """(zmq, msgpack), or a GrootError naming the extra to install."""
    try:
        import msgpack
        import zmq
    except ImportError as exc:
        raise GrootError(f"Groot2 support needs pyzmq and msgpack ({exc.name} is not installed); "
                         f"install them with: pip install 'bt_interp[groot]'") from None
    return zmq, msgpack


class _Hook:
    __slots__ = ("uid", "position", "mode", "enabled", "once", "desired", "ready")

    def __init__(self, uid: int, position: int):
        self.uid = uid
        self.position = position       # 0 PRE, 1 POST
        self.mode = 0                  # 0 BREAKPOINT, 1 REPLACE
        self.enabled = True
        self.once = False
        self.desired = SKIPPED
        self.ready = False

    def update(self, js: dict) -> None:
        """BT.CPP's `from_json`: every field is required (a `BadRequest` names the one that is not right)."""
        enabled, uid, once = _bool_field(js, "enabled"), _int_field(js, "uid", 65535), _bool_field(js, "once")
        mode, position = _int_field(js, "mode", 1), _int_field(js, "position", 1)
        desired = _str_field(js, "desired_status")
        if desired not in _STATUS_NAMES:
            raise BadRequest("Cannot convert this to NodeStatus: desired_status is none of "
                             + ", ".join(_STATUS_NAMES))
        self.enabled, self.uid, self.once = enabled, uid, once
        self.mode, self.position, self.desired = mode, position, Status(desired)


_STATUS_NAMES = tuple(s.value for s in Status)


class BadRequest(ValueError):
    """A Groot2 request that cannot be answered: its message (ours, never the request's bytes) is the
    error reply."""


def _field(js: Any, name: str) -> Any:
    if not isinstance(js, dict):
        raise BadRequest("the payload is not a JSON object")
    if name not in js:
        raise BadRequest(f"the field '{name}' is missing")
    return js[name]


def _int_field(js: Any, name: str, top: int) -> int:
    """An integer from 0 to `top` (JSON numbers only: BT.CPP's `get<int>` refuses strings and booleans)."""
    v = _field(js, name)
    if isinstance(v, float) and v.is_integer():
        v = int(v)
    if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= top:
        raise BadRequest(f"the field '{name}' is not an integer from 0 to {top}")
    return v


def _bool_field(js: Any, name: str) -> bool:
    v = _field(js, name)
    if not isinstance(v, bool):
        raise BadRequest(f"the field '{name}' is not true or false")
    return v


def _str_field(js: Any, name: str) -> str:
    v = _field(js, name)
    if not isinstance(v, str):
        raise BadRequest(f"the field '{name}' is not a string")
    return v


def _int_literal(text: str) -> int:
    if len(text.lstrip("-")) > MAX_INT_DIGITS:
        raise BadRequest(f"the payload holds an integer of more than {MAX_INT_DIGITS} digits")
    return int(text)


def _no_constant(name: str) -> Any:
    raise BadRequest(f"the payload holds {name}, which is not JSON")


def _payload_text(data: bytes) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise BadRequest("the payload is not UTF-8 text") from None


def _payload_json(data: bytes) -> Any:
    """The JSON of a payload part, or a `BadRequest`: bounded integers, no NaN/Infinity, no nesting
    beyond what Python's parser can take."""
    text = _payload_text(data)
    try:
        return json.loads(text, parse_int=_int_literal, parse_constant=_no_constant)
    except json.JSONDecodeError as exc:
        raise BadRequest(f"the payload is not JSON: {exc.msg} at character {exc.pos}") from None
    except RecursionError:
        raise BadRequest("the payload's JSON is nested too deeply") from None


def _json_value(v: Any) -> Any:
    """A blackboard value as BT.CPP's JSON export gives it (other types: their text)."""
    if v is None or isinstance(v, (bool, int, float, str)):
        if isinstance(v, int) and not isinstance(v, bool) and not -2 ** 63 <= v < 2 ** 64:
            return str(v)
        return v
    if isinstance(v, (list, tuple)) and all(isinstance(x, (bool, int, float, str)) for x in v):
        return list(v)
    if isinstance(v, enum.Enum):
        return v.name
    return str(v)


def _as_declared(v: Any, cpp: str | None) -> Any:
    """A value as BT.CPP stores it in an entry a typed port declared: a string written to it is
    converted to the port's type; queues and statuses have no JSON form (null)."""
    if cpp is None:
        return v
    if cpp.startswith(("std::shared_ptr", "BT::NodeStatus")):
        return None
    if not isinstance(v, str):
        return v
    try:
        if cpp in ("int", "unsigned int", "long", "unsigned long", "int64_t", "uint64_t"):
            return int(v)
        if cpp in ("double", "float"):
            return float(v)
        if cpp == "bool":
            return {"true": 1, "false": 0, "1": 1, "0": 0}.get(v.strip().lower(), v)
        if cpp.startswith("std::vector<"):
            conv = float if "double" in cpp else int if "int" in cpp else str
            return [conv(x) for x in v.split(";")] if v else []
    except ValueError:
        return v
    return v


class Publisher:
    """Serve `tree` to Groot2 on `port` (REP) and `port + 1` (PUB). Close it (or use `with`)."""

    def __init__(self, tree, port: int = 1667, *, address: str = "127.0.0.1", registry=None,
                 max_heartbeat_delay: float = HEARTBEAT_DELAY, control: bool = False):
        zmq, self._msgpack = require_extra()
        self.tree = tree
        #: hooks and breakpoints allowed (`btrun --groot-control`); else watching is read-only
        self.control = bool(control)
        self.port = int(port)
        self.address = address
        self.max_heartbeat_delay = float(max_heartbeat_delay)
        self.info = tree_info(tree)
        self.xml = write_tree_xml(tree, registry, self.info)
        self.uuid = P.random_uuid()
        nodes = self.info.ordered_nodes()
        self._status = bytearray(3 * len(nodes))
        self._offset: dict[int, int] = {}
        for i, n in enumerate(nodes):
            struct.pack_into("<HB", self._status, 3 * i, n.uid, 0)
            self._offset[n.uid] = 3 * i + 2
        #: (offset of its status byte, node) in the buffer's order
        self._slots = [(3 * i + 2, n) for i, n in enumerate(nodes)]
        #: the nodes shown as 0 until they change (`_start_watching`)
        self._unchanged: set[int] = set()
        self._removed: set[tuple[int, str]] = set()
        self._unsets: dict[int, tuple[Any, str]] = {}
        self._declared = self._declared_keys()
        self._lock = threading.Condition()
        self._pre: dict[int, _Hook] = {}
        self._post: dict[int, _Hook] = {}
        self._wrapped: dict[int, Any] = {}   # uid -> the node's `_guarded` before its hooks were installed
        self._recording = False
        self._rec_t0 = 0.0
        self._transitions: collections.deque = collections.deque(maxlen=MAX_TRANSITIONS)
        self._last_heartbeat = time.monotonic()
        self._has_heartbeat = True
        self._closing = False
        self._in_hook = 0
        #: the hook a paused tree waits on (None when not paused)
        self.paused_at: int | None = None

        self._ctx = zmq.Context()
        self._server = self._ctx.socket(zmq.REP)
        self._pub = self._ctx.socket(zmq.PUB)
        for s in (self._server, self._pub):
            s.setsockopt(zmq.LINGER, 0)
            s.setsockopt(zmq.SNDTIMEO, SEND_TIMEOUT_MS)
        # a client sending a larger message part is disconnected by ZMQ before it is stored
        self._server.setsockopt(zmq.MAXMSGSIZE, MAX_REQUEST_BYTES)
        try:
            self._server.bind(f"tcp://{address}:{self.port}")
            self._pub.bind(f"tcp://{address}:{self.port + 1}")
        except zmq.ZMQError as exc:
            self._server.close()
            self._pub.close()
            self._ctx.term()
            raise GrootError(f"cannot serve Groot2 on {address} ports {self.port} and {self.port + 1}: "
                             f"{exc.strerror}") from None
        self._zmq = zmq
        self._thread = threading.Thread(target=self._serve, name=f"groot2-{self.port}", daemon=True)
        self._thread.start()
        self._now = tree.clock.now
        self._code = dict(P.STATUS_CODE)
        #: an IDLE node's byte by its `_prev`: 10 + the status it was reset from, 0 if never reset
        self._idle_code: dict[Status | None, int] = {k: 10 + v for k, v in P.STATUS_CODE.items()}
        self._idle_code[None] = self._idle_code[IDLE] = 0
        self._listener = self._make_listener()
        #: how the publisher observes the tree: "listener" (a call per change) or "snapshot"
        self.mode = ""
        self._mode_lock = threading.RLock()
        self._start_watching()

    # -- status changes ----------------------------------------------------------------------
    def _start_watching(self) -> None:
        """Observe the tree. BT.CPP's buffer shows every node IDLE (0) until it changes: a node that is
        not IDLE now, or whose `_prev` an earlier watch set, is shown 0 until its first change, which
        the listener sees; once all have changed (at once on a tree not yet ticked) a snapshot is exact."""
        with self._mode_lock:
            self._unchanged = {n.uid for _, n in self._slots if n.status is not IDLE or n._prev is not None}
            self._update_mode()

    def _update_mode(self) -> None:
        """A snapshot observer when the buffer is all Groot2 needs, else a listener of every change."""
        with self._mode_lock:
            want = ("listener" if (self._recording or self._unsets or self._unchanged or self._wrapped)
                    else "snapshot")
            if want == self.mode or self._closing:
                return
            if want == "listener":
                watch.add(self.tree, self._listener, raw=True)
                watch.remove_snapshot(self.tree, self)
            else:
                watch.add_snapshot(self.tree, self)
                watch.remove(self.tree, self._listener)
            self.mode = want

    def _make_listener(self) -> Any:
        """`_on_change` with what it reads bound once (it runs for every status change of the tree
        while the publisher is a listener)."""
        unsets = self._unsets
        on_change = self._on_change

        def listener(node: Any, old: Status, new: Status) -> None:
            if self._recording or self._unchanged or (new is SUCCESS and node.uid in unsets):
                on_change(node, old, new)
        return listener

    def _on_change(self, node: Any, old: Status, new: Status) -> None:
        uid = node.uid
        if self._recording:
            usec = int(round((self._now() - self._rec_t0) * 1e6))
            self._transitions.append((max(usec, 0), uid, new))
        if new is SUCCESS and uid in self._unsets:
            bb, key = self._unsets[uid]
            self._removed.add((id(bb), key))
        unchanged = self._unchanged
        if unchanged and uid in unchanged:
            unchanged.discard(uid)
            if not unchanged:
                self._update_mode()

    #: how long a recording request waits for the tick under way to end (`start_recording`)
    RECORDING_WAIT = 0.5

    def start_recording(self, wait: bool = False) -> float:
        """Record every transition from now on (Groot2's recording button); the start, wall-clock
        seconds. The publisher becomes a listener of every change: a tick under way still runs the
        compiled code made for the snapshot, which calls nothing, so with `wait` (the server thread,
        while the tree ticks in another) the recording starts when the ticks for the listener are
        installed, before the next tick, and the reply waits for that (at most `RECORDING_WAIT`
        seconds: a tree that is not ticking has no transitions to lose)."""
        tree = self.tree
        started = [time.time()]
        done = threading.Event()

        def at_boundary() -> None:
            with self._lock:
                self._rec_t0 = tree.clock.now()
                self._transitions.clear()
            started[0] = time.time()
            done.set()

        with self._lock:
            self._rec_t0 = tree.clock.now()
            self._transitions.clear()
            self._recording = True
        was = self.mode
        self._update_mode()
        if wait and was == "snapshot" and tree.ctx.tick_count and tree._specialise_pending:
            watch.after_install(tree, at_boundary)
            if not done.wait(self.RECORDING_WAIT):
                watch.cancel_after_install(tree, at_boundary)
        return started[0]

    def status_buffer(self) -> bytes:
        """The STATUS reply's buffer, BT.CPP's: per node its uid and status byte, 10 + previous status
        for a node reset to IDLE, 0 for one that has not changed since the publisher started. Made
        from the stored statuses when asked; read while the tree ticks, it is a state between two
        stores, as BT.CPP's own buffer read mid-tick is."""
        buf = self._status
        code, idle_code, unchanged = self._code, self._idle_code, self._unchanged
        for off, node in self._slots:
            st = node.status
            buf[off] = code[st] if st is not IDLE else idle_code[node._prev]
        if unchanged:
            offset = self._offset
            for uid in list(unchanged):
                buf[offset[uid]] = 0
        return bytes(buf)

    # -- lifecycle ----------------------------------------------------------------------------
    def close(self) -> None:
        """Stop serving; wake a paused tree; leave the tree as it was (no hooks, no listener)."""
        if self._closing:
            return
        self._closing = True
        self._thread.join()
        self.remove_all_hooks()
        with self._lock:  # a hook running in the ticking thread leaves before its socket closes
            end = time.monotonic() + 5.0
            while self._in_hook and time.monotonic() < end:
                self._lock.wait(0.05)
        with self._mode_lock:
            watch.remove(self.tree, self._listener)
            watch.remove_snapshot(self.tree, self)
        self._server.close()
        self._pub.close()
        self._ctx.term()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- the server thread ---------------------------------------------------------------------
    def _serve(self) -> None:
        zmq = self._zmq
        poller = zmq.Poller()
        poller.register(self._server, zmq.POLLIN)
        while not self._closing:
            try:
                if not poller.poll(20):
                    self._check_heartbeat()
                    continue
                self._serve_one(zmq)
            except Exception:  # noqa: BLE001 - whatever one request did, the server goes on
                poller = self._renew_server(poller)

    def _serve_one(self, zmq: Any) -> None:
        """Answer one request: keep at most one part more than `MAX_REQUEST_PARTS` (the rest is read and
        dropped; `handle` refuses such a request), reply (an error reply for a bad request of any kind)."""
        sock = self._server
        try:
            parts = [sock.recv(zmq.NOBLOCK)]
            while sock.getsockopt(zmq.RCVMORE):
                part = sock.recv(zmq.NOBLOCK)
                if len(parts) <= MAX_REQUEST_PARTS:
                    parts.append(part)
        except zmq.Again:
            return
        self._last_heartbeat = time.monotonic()
        self._check_heartbeat()
        sock.send_multipart(self.handle(parts))

    def _renew_server(self, poller: Any) -> Any:
        """A REP socket left in a bad state (a reply that could not be sent): a new one on the same port."""
        zmq = self._zmq
        try:
            poller.unregister(self._server)
        except (KeyError, zmq.ZMQError):
            pass
        self._server.close()
        time.sleep(0.05)
        for _ in range(50):
            try:
                sock = self._ctx.socket(zmq.REP)
                sock.setsockopt(zmq.LINGER, 0)
                sock.setsockopt(zmq.SNDTIMEO, SEND_TIMEOUT_MS)
                sock.setsockopt(zmq.MAXMSGSIZE, MAX_REQUEST_BYTES)
                sock.bind(f"tcp://{self.address}:{self.port}")
                break
            except zmq.ZMQError:
                sock.close()
                time.sleep(0.1)
        else:
            raise GrootError(f"the Groot2 server on port {self.port} could not be restarted")
        self._server = sock
        poller = zmq.Poller()
        poller.register(sock, zmq.POLLIN)
        return poller

    def _check_heartbeat(self) -> None:
        has = time.monotonic() - self._last_heartbeat < self.max_heartbeat_delay
        if has != self._has_heartbeat:
            self._has_heartbeat = has
            self.enable_all_hooks(has)

    def handle(self, parts: list[bytes]) -> list[bytes]:
        """The reply to one request (public for tests and other transports); never raises: a request of
        any shape or size gets its reply or an error reply `[b"error", message]`, and the message is
        bt_interp's own text (a request's bytes are never echoed)."""
        try:
            if len(parts) > MAX_REQUEST_PARTS or any(len(p) > MAX_REQUEST_BYTES for p in parts):
                return [b"error", REQUEST_TOO_LARGE]
            return self._handle(parts)
        except BadRequest as exc:
            return [b"error", str(exc).encode("ascii", "replace")]
        except PermissionError:
            return [b"error", CONTROL_REFUSED]
        except Exception as exc:  # noqa: BLE001 - a bug of ours must not end the server either
            return [b"error", f"internal error answering the request: {type(exc).__name__}".encode()]

    def _handle(self, parts: list[bytes]) -> list[bytes]:
        if not parts or len(parts[0]) != P.HEADER_SIZE:
            return [b"error", b"wrong request header"]
        _proto, kind, rid = P.parse_request_header(parts[0])
        head = P.reply_header(kind, rid, self.uuid)

        def payload() -> bytes | None:
            return parts[1] if len(parts) == 2 else None

        if kind == P.FULLTREE:
            return [head, self.xml.encode()]
        if kind == P.STATUS:
            return [head, self.status_buffer()]
        if kind in _CONTROL_KINDS and not self.control:
            return [b"error", CONTROL_REFUSED]
        if kind in (P.BLACKBOARD, P.HOOK_INSERT, P.BREAKPOINT_UNLOCK, P.HOOK_REMOVE, P.TOGGLE_RECORDING):
            data = payload()
            if data is None:
                return [b"error", b"must be 2 parts message"]
            if kind == P.BLACKBOARD:
                return [head, self.blackboards_dump(_payload_text(data))]
            if kind == P.TOGGLE_RECORDING:
                cmd = _payload_text(data)
                if cmd == "start":
                    started = self.start_recording(wait=threading.current_thread() is self._thread)
                    return [head, str(int(started * 1e6)).encode()]
                if cmd == "stop":
                    self._recording = False
                    self._update_mode()
                return [head]
            js = _payload_json(data)
            if kind == P.HOOK_INSERT:
                items = js if isinstance(js, list) else [js]
                for item in items:          # all checked before any is inserted
                    _Hook(0, 0).update(item)
                for item in items:
                    self.insert_hook(item)
                return [head]
            uid, position = _int_field(js, "uid", 65535), _int_field(js, "position", 1)
            if kind == P.BREAKPOINT_UNLOCK:
                desired = {"SUCCESS": SUCCESS, "FAILURE": FAILURE}.get(_str_field(js, "desired_status"), SKIPPED)
                ok = self.unlock_breakpoint(position, uid, desired, _bool_field(js, "remove_when_done"))
            else:
                ok = self.remove_hook(position, uid)
            return [head] if ok else [b"error", b"Node ID not found"]
        if kind == P.REMOVE_ALL_HOOKS:
            self.remove_all_hooks()
            return [head]
        if kind == P.DISABLE_ALL_HOOKS:
            self.enable_all_hooks(False)
            return [head]
        if kind == P.HOOKS_DUMP:
            with self._lock:
                hooks = [P.hook_json(h) for table in (self._pre, self._post) for h in table.values()]
            return [head, P.dumps(hooks).encode()]
        if kind == P.GET_TRANSITIONS:
            with self._lock:
                items = list(self._transitions)
                self._transitions.clear()
            return [head, b"".join(P.pack_transition(t, uid, s) for t, uid, s in items)]
        return [b"error", b"Request not recognized"]

    # -- blackboards ------------------------------------------------------------------------------
    def _declared_keys(self) -> list[tuple[Any, str, str | None]]:
        """(blackboard, key) of every port remapped to an entry: BT.CPP creates those entries (empty)
        when it builds the tree, so they appear in its dumps (as null) before anything writes them."""
        from ..nodes.ports import is_blackboard_pointer, strip_pointer
        out = []
        for n in self.tree.nodes:
            spec = n._spec
            if spec is None or n.KIND == "SubTree":
                continue
            if n.node_id == "UnsetBlackboard" and not is_blackboard_pointer(spec.ports.get("key", "{}")):
                self._unsets[n.uid] = (n.blackboard, spec.ports["key"])  # removes the entry, declared or not
            model = _model_of(n.node_id, self.tree.registry)
            types = {p[1]: p[2] for p in model[1]} if model else {}
            for port, raw in spec.ports.items():
                if is_blackboard_pointer(raw):
                    key = strip_pointer(raw)
                    out.append((n.blackboard, port if key == "=" else key, types.get(port)))
        return out

    def blackboards_dump(self, names: str) -> bytes:
        """MessagePack of {subtree: {entry: value}} for the `;`-separated subtree names."""
        wanted = {}
        by_key = {s.key: s for s in self.info.subtrees}
        declared: dict[int, set] = {}
        typed: dict[tuple[int, str], str] = {}
        for bb, key, cpp in self._declared:
            owner, k = bb._owner(key)
            if cpp:
                typed.setdefault((id(owner), k), cpp)
            if (id(owner), k) not in self._removed:
                declared.setdefault(id(owner), set()).add(k)
        for name in dict.fromkeys(names.split(";")):   # each subtree once, however often it is named
            sub = by_key.get(name)
            if sub is None:
                continue
            bb = sub.blackboard
            entries = {k: _json_value(_as_declared(v, typed.get((id(bb), k)))) for k, v in list(bb._data.items())}
            for k in declared.get(id(bb), ()):
                entries.setdefault(k, None)
            wanted[name] = entries or None
        return self._msgpack.packb(wanted or None, use_bin_type=True)

    # -- hooks ------------------------------------------------------------------------------------
    def _table(self, position: int) -> dict[int, _Hook]:
        return self._pre if position == 0 else self._post

    def insert_hook(self, js: dict) -> bool:
        """Insert a hook (BT.CPP's HOOK_INSERT); an existing one at the same place is updated (a
        BREAKPOINT turned into REPLACE lets a paused tree go on). Refused (PermissionError) unless
        the publisher was made with `control=True`."""
        if not self.control:
            raise PermissionError(CONTROL_REFUSED.decode())
        if not isinstance(js, dict):
            raise BadRequest("a hook must be a JSON object")
        uid, position = _int_field(js, "uid", 65535), _int_field(js, "position", 1)
        with self._lock:
            hook = self._table(position).get(uid)
            if hook is not None:
                was_interactive = hook.mode == 0
                hook.update(js)
                if was_interactive and hook.mode == 1:
                    hook.ready = True
                    self._lock.notify_all()
                return True
            node = self.info.by_uid.get(uid)
            if node is None:
                return False
            hook = _Hook(uid, position)
            hook.update(js)
            self._table(hook.position)[uid] = hook
            self._install(node)
        return True

    def unlock_breakpoint(self, position: int, uid: int, desired: Status, remove: bool) -> bool:
        with self._lock:
            hook = self._table(position).get(uid)
            if hook is None or uid not in self.info.by_uid:
                return False
            hook.desired = desired
            hook.once |= remove
            if hook.mode == 0:
                hook.ready = True
                self._lock.notify_all()
        return True

    def remove_hook(self, position: int, uid: int) -> bool:
        with self._lock:
            hook = self._table(position).pop(uid, None)
            if hook is None:
                return False
            hook.enabled = False
            self._uninstall_if_unused(uid)
            self._lock.notify_all()
        return True

    def remove_all_hooks(self) -> None:
        with self._lock:
            for table in (self._pre, self._post):
                for uid in list(table):
                    self.remove_hook(table[uid].position, uid)

    def enable_all_hooks(self, enable: bool) -> None:
        with self._lock:
            for table in (self._pre, self._post):
                for hook in table.values():
                    hook.enabled = enable
            self._lock.notify_all()

    def _install(self, node) -> None:
        """Give the node BT.CPP's pre/post tick callbacks (called with the lock held); its
        `execute_tick` runs them in BT.CPP's order: scripted pre-conditions, pre-hook, tick,
        post-conditions, post-hook."""
        uid = node.uid
        if uid in self._wrapped:
            return
        self._wrapped[uid] = node.__dict__.get("_guarded")
        node._hooks = _NodeHooks(self, uid)
        node._guarded = True
        self.tree.respecialise()  # its parent's generated code calls it, and so runs its hooks
        self._update_mode()  # a listener while hooks exist: a recording started at a breakpoint misses nothing

    def _uninstall_if_unused(self, uid: int) -> None:
        if uid in self._pre or uid in self._post or uid not in self._wrapped:
            return
        node = self.info.by_uid[uid]
        previous = self._wrapped.pop(uid)
        d = node.__dict__
        d.pop("_hooks", None)
        if previous is None:
            d.pop("_guarded", None)
        else:
            d["_guarded"] = previous
        self.tree.respecialise()
        self._update_mode()

    def _run_hook(self, hook: _Hook, node) -> Status:
        """The body of an injected callback (the ticking thread): announce, wait if a breakpoint."""
        with self._lock:
            if not hook.enabled or self._closing:
                return SKIPPED
            self._in_hook += 1
        try:
            return self._hook_body(hook)
        finally:
            with self._lock:
                self._in_hook -= 1
                self._lock.notify_all()

    def _hook_body(self, hook: _Hook) -> Status:
        try:
            self._pub.send_multipart([P.request_header(P.BREAKPOINT_REACHED, int.from_bytes(P.random_uuid()[:4],
                                                                                              "little")),
                                      str(hook.uid).encode()])
        except self._zmq.ZMQError:
            return SKIPPED
        with self._lock:
            if hook.mode == 0:
                self.paused_at = hook.uid
                try:
                    while not (hook.ready or not hook.enabled or self._closing):
                        self._lock.wait(0.1)
                finally:
                    self.paused_at = None
                hook.ready = False
            if not hook.enabled or self._closing:
                return SKIPPED
            desired = hook.desired
            if hook.once:
                hook.enabled = False
                table = self._table(hook.position)
                if table.get(hook.uid) is hook:
                    del table[hook.uid]
                    self._uninstall_if_unused(hook.uid)
        return desired
