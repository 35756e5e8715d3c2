"""Byte transports for MAVLink connection strings.

``tcp:HOST:PORT`` (connect), ``tcpin:HOST:PORT`` (listen, one peer at a time) are plain
sockets here, so a closed peer is a state, not a message printed by a library;
``udpin:HOST:PORT``, ``udpout:HOST:PORT`` and serial devices (``/dev/ttyUSB0``,
``/dev/ttyACM0:115200``, ``COM3``) go through pymavlink's `mavutil`.
"""

from __future__ import annotations

import errno
import select
import socket
import time

from ...core.errors import LoadError

PREFIXES = ("tcp:", "tcpin:", "udpin:", "udpout:", "udp:")
HINT = "use tcp:HOST:PORT, tcpin:HOST:PORT, udpin:HOST:PORT, udpout:HOST:PORT or a serial device[:BAUD]"


def _host_port(spec: str, rest: str) -> tuple[str, int]:
    host, sep, port = rest.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise LoadError(f"bad connection string '{spec}': expected HOST:PORT after the prefix",
                        hint=HINT, code="bad-connection")
    return host, int(port)


class TcpClient:
    """``tcp:HOST:PORT``.  When the peer closes, it reconnects (one try a second)."""

    RECONNECT_EVERY = 1.0  # wall s

    def __init__(self, spec: str, timeout: float = 5.0):
        self.spec = spec
        self.addr = _host_port(spec, spec[len("tcp:"):])
        try:
            self.sock: socket.socket | None = self._connect(timeout)
        except OSError as exc:
            raise LoadError(f"cannot connect to {spec}: {exc.strerror or exc}",
                            hint="is the vehicle (or `btrun serve-sim`) listening there?",
                            code="no-connection") from None
        self.closed_by_peer = False
        self.reconnects = 0
        self._last_try = 0.0

    def _connect(self, timeout: float) -> socket.socket:
        sock = socket.create_connection(self.addr, timeout=timeout)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        sock.setblocking(False)
        return sock

    def fileno(self) -> int | None:
        return None if self.sock is None else self.sock.fileno()

    def recv(self) -> bytes:
        if self.sock is None:
            now = time.monotonic()
            if not self.closed_by_peer or now - self._last_try < self.RECONNECT_EVERY:
                return b""
            self._last_try = now
            try:
                self.sock = self._connect(0.5)
            except OSError:
                return b""
            self.reconnects += 1
        data = _recv(self.sock)
        if data is None:
            self.closed_by_peer = True
            self._last_try = time.monotonic()
            self._drop()
            return b""
        return data

    def write(self, buf: bytes) -> None:
        if self.sock is not None and not _send_all(self.sock, buf):
            self.closed_by_peer = True
            self._drop()

    def close(self) -> None:
        self.closed_by_peer = False   # closed by us: stay closed
        self._drop()

    def _drop(self) -> None:
        if self.sock is not None:
            self.sock.close()
            self.sock = None


class TcpServer:
    """``tcpin:HOST:PORT``: listens; one peer at a time (a new one is accepted when it leaves).
    A peer that has sent nothing for `IDLE_PEER` wall seconds while another one is waiting to
    connect is dropped for it, so one idle client cannot keep a ground station out."""

    IDLE_PEER = 3.0  # wall s

    def __init__(self, spec: str):
        self.spec = spec
        addr = _host_port(spec, spec[len("tcpin:"):])
        self.listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self.listener.bind(addr)
        except OSError as exc:
            self.listener.close()
            raise LoadError(f"cannot listen on {spec}: {exc.strerror or exc}",
                            hint="is another program using that port?", code="no-connection") from None
        self.listener.listen(8)
        self.listener.setblocking(False)
        self.peer: socket.socket | None = None
        self.peers_seen = 0
        self.peers_dropped = 0
        self._peer_rx = 0.0   # wall time the peer last sent something (or connected)

    def fileno(self) -> int:
        return (self.peer or self.listener).fileno()

    def recv(self) -> bytes:
        now = time.monotonic()
        if self.peer is not None and now - self._peer_rx > self.IDLE_PEER and self._waiting():
            self.peer.close()   # silent, and someone else wants the link
            self.peer = None
            self.peers_dropped += 1
        if self.peer is None:
            try:
                self.peer, _ = self.listener.accept()
            except (BlockingIOError, InterruptedError, OSError):
                return b""
            self.peer.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self.peer.setblocking(False)
            self.peers_seen += 1
            self._peer_rx = now
        data = _recv(self.peer)
        if data is None:
            self.peer.close()
            self.peer = None
            return b""
        if data:
            self._peer_rx = now
        return data

    def _waiting(self) -> bool:
        """A client is waiting in the listen queue."""
        try:
            ready, _, _ = select.select([self.listener], [], [], 0)
        except (OSError, ValueError):
            return False
        return bool(ready)

    def write(self, buf: bytes) -> None:
        if self.peer is not None and not _send_all(self.peer, buf):
            self.peer.close()
            self.peer = None

    def close(self) -> None:
        if self.peer is not None:
            self.peer.close()
            self.peer = None
        self.listener.close()


class MavutilTransport:
    """UDP and serial links through pymavlink's `mavutil`."""

    def __init__(self, spec: str, source_system: int, source_component: int):
        from .protocol import mavlink
        mavutil = mavlink()
        self.spec = spec
        kwargs = {"source_system": source_system, "source_component": source_component}
        device = spec
        if spec.startswith(("udpin:", "udpout:", "udp:")):
            _host_port(spec, spec.split(":", 1)[1])
        else:
            path, sep, baud = spec.rpartition(":")
            if sep and baud.isdigit() and path:
                device, kwargs["baud"] = path, int(baud)
        try:
            self.conn = mavutil.mavlink_connection(device, **kwargs)
        except ImportError as exc:
            raise LoadError(f"cannot open {spec}: {exc}", hint="serial links need pyserial: "
                            "pip install 'bt_interp[mavlink]'", code="missing-dependency") from None
        except Exception as exc:  # noqa: BLE001 - pyserial's SerialException is not an OSError
            raise LoadError(f"cannot open {spec}: {exc}", hint=HINT, code="no-connection") from None

    def fileno(self) -> int | None:
        fd = getattr(self.conn, "fd", None)
        return fd if isinstance(fd, int) and fd >= 0 else None

    def recv(self) -> bytes:
        """Everything waiting (UDP gives one datagram per read: take up to 256 at once)."""
        out = bytearray()
        for _ in range(256):
            try:
                data = self.conn.recv(65536)
            except OSError:
                break
            if not data:
                break
            out += data.encode("latin-1") if isinstance(data, str) else data
        return bytes(out)

    def write(self, buf: bytes) -> None:
        try:
            self.conn.write(buf)
        except OSError:
            pass

    def close(self) -> None:
        self.conn.close()


def _recv(sock: socket.socket) -> bytes | None:
    """What a non-blocking socket has: b"" when nothing has come yet, None when the peer has gone."""
    try:
        data = sock.recv(65536)
    except (BlockingIOError, InterruptedError):
        return b""
    except OSError:
        return None
    return data or None


def _send_all(sock: socket.socket, buf: bytes, timeout: float = 2.0) -> bool:
    """Send every byte (waiting for the peer to read); False when the peer is gone or stuck."""
    view = memoryview(buf)
    deadline = time.monotonic() + timeout
    while view:
        try:
            n = sock.send(view)
            view = view[n:]
        except (BlockingIOError, InterruptedError):
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            select.select([], [sock], [], min(left, 0.1))
        except OSError as exc:
            if exc.errno in (errno.EAGAIN, errno.EWOULDBLOCK):
                continue
            return False
    return True


def open_transport(spec: str, *, source_system: int = 255, source_component: int = 190):
    """The transport for a connection string; a LoadError with the accepted forms otherwise."""
    spec = spec.strip()
    if spec.startswith("tcp:"):
        return TcpClient(spec)
    if spec.startswith("tcpin:"):
        return TcpServer(spec)
    if spec.startswith(("udpin:", "udpout:", "udp:")) or spec.startswith(("/dev/", "COM")):
        return MavutilTransport(spec, source_system, source_component)
    raise LoadError(f"bad connection string '{spec}'", hint=HINT, code="bad-connection")


def wait_readable(transport, timeout: float) -> None:
    fd = transport.fileno()
    if fd is None:
        time.sleep(min(timeout, 0.005))
        return
    try:
        select.select([fd], [], [], timeout)
    except (OSError, ValueError):
        time.sleep(min(timeout, 0.005))


__all__ = ["open_transport", "TcpClient", "TcpServer", "MavutilTransport", "wait_readable", "PREFIXES"]
