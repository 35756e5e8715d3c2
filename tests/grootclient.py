"""A plain pyzmq Groot2 client for the tests (what Groot2 sends), and a free loopback port pair."""

from __future__ import annotations

import json
import socket
import struct
import time
import xml.etree.ElementTree as ET

import zmq


def free_port_pair() -> int:
    """A loopback port P with P and P+1 both free now (the publisher binds both)."""
    for _ in range(200):
        a = socket.socket()
        a.bind(("127.0.0.1", 0))
        port = a.getsockname()[1]
        b = socket.socket()
        try:
            if port < 65535:
                b.bind(("127.0.0.1", port + 1))
                return port
        except OSError:
            pass
        finally:
            a.close()
            b.close()
    raise RuntimeError("no free port pair")


class Client:
    """REQ to PORT (and SUB to PORT+1 when asked); every receive is bounded by `timeout` seconds."""

    def __init__(self, port: int, *, sub: bool = False, timeout: float = 10.0):
        self.ctx = zmq.Context()
        self.req = self.ctx.socket(zmq.REQ)
        self.req.setsockopt(zmq.LINGER, 0)
        self.req.setsockopt(zmq.RCVTIMEO, int(timeout * 1000))
        self.req.connect(f"tcp://127.0.0.1:{port}")
        self.sub = None
        if sub:
            self.sub = self.ctx.socket(zmq.SUB)
            self.sub.setsockopt(zmq.LINGER, 0)
            self.sub.setsockopt(zmq.SUBSCRIBE, b"")
            monitor = self.sub.get_monitor_socket(zmq.EVENT_HANDSHAKE_SUCCEEDED)
            self.sub.connect(f"tcp://127.0.0.1:{port + 1}")
            # a PUB drops what it sends before the subscription arrived: wait for the handshake
            # (the subscription follows it at once), bounded by `timeout`
            try:
                if not monitor.poll(int(timeout * 1000)):
                    raise AssertionError(f"no connection to the publisher on port {port + 1}")
                monitor.recv_multipart()
            finally:
                self.sub.disable_monitor()
                monitor.close()
        self.next_id = 1

    def raw(self, parts: list[bytes]) -> list[bytes]:
        self.req.send_multipart(parts)
        return self.req.recv_multipart()

    def request(self, kind: str, *payload: bytes | str) -> list[bytes]:
        rid = self.next_id
        self.next_id += 1
        parts = [struct.pack("<BcI", 2, kind.encode(), rid)]
        parts += [p.encode() if isinstance(p, str) else p for p in payload]
        reply = self.raw(parts)
        if reply[0] != b"error":
            assert reply[0][:6] == parts[0][:6], (reply[0], parts[0])
            assert len(reply[0]) == 22
        return reply

    def fulltree(self) -> str:
        return self.request("T")[1].decode()

    def status(self) -> bytes:
        return self.request("S")[1]

    def close(self) -> None:
        self.req.close()
        if self.sub is not None:
            self.sub.close()
        self.ctx.term()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def wait_for(predicate, timeout: float = 20.0, step: float = 0.01):
    """Poll `predicate` until it returns something true (returned), or fail after `timeout` s."""
    end = time.monotonic() + timeout
    while True:
        v = predicate()
        if v:
            return v
        if time.monotonic() > end:
            raise AssertionError(f"timed out after {timeout}s waiting for {predicate}")
        time.sleep(step)


def status_map(buf: bytes) -> dict[int, int]:
    return {buf[i] | (buf[i + 1] << 8): buf[i + 2] for i in range(0, len(buf), 3)}


def hook_json(uid: int, *, mode: int = 0, position: int = 0, once: bool = False, enabled: bool = True,
              desired: str = "SKIPPED") -> str:
    return json.dumps({"enabled": enabled, "uid": uid, "mode": mode, "once": once, "desired_status": desired,
                       "position": position})


def normalise_tree_xml(text: str) -> tuple:
    """FULLTREE XML without the orders BT.CPP takes from hash maps: attribute order everywhere,
    port order inside a node model (the UUID is not in the XML)."""
    root = ET.fromstring(text)

    def n(e) -> tuple:  # tree elements: children in order
        return (e.tag, tuple(sorted(e.attrib.items())), (e.text or "").strip(), tuple(n(c) for c in e))

    def top(e) -> tuple:
        out = []
        for c in e:
            if c.tag == "TreeNodesModel":
                out.append((c.tag, tuple(sorted(tuple_model(m) for m in c))))
            else:
                out.append(n(c))
        return (e.tag, tuple(sorted(e.attrib.items())), tuple(out))

    def tuple_model(m) -> tuple:
        return (m.tag, tuple(sorted(m.attrib.items())),
                tuple(sorted((p.tag, tuple(sorted(p.attrib.items())), (p.text or "").strip()) for p in m)))

    return top(root)
