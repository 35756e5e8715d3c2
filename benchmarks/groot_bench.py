"""Tick overhead of a connected Groot2 publisher (and of a .btlog logger) on the auv shape.

Four (six) cases on the same tree (`common.auv()`, Python-callback leaves on both sides), timed
interleaved in one run: bt_interp without and with `bt_interp.groot.Publisher`, BT.CPP 4.8.2
(behaviortreepy) without and with its own `Groot2Publisher`, and both with their FileLogger2.
"Connected" means a client is attached and polls STATUS every 50 ms from a thread of this
process, as Groot2 does while monitoring (both sides get the same client). Printed: each case's
node-ticks/s, the publisher's cost as a ratio to no publisher, and bt_interp with its publisher
against BT.CPP with its publisher.

A connected publisher answers STATUS from the stored statuses (`bt_interp/groot/publisher.py`): the
tree's compiled form keeps every store and, at each reset to IDLE, the status before it (`Node._prev`,
what the buffer shows as 10 + previous), inline, with no call per change (`bt_interp/engine/watch.py`,
snapshot observers); that is the overhead of the "connected" case. While Groot2 records transitions
(the "recording" case, with `--recording`) or a .btlog logger is attached, every stored-status change, resets to IDLE
included, is a call of the listener, as BT.CPP's status-change signal calls its publisher.
"""

from __future__ import annotations

import argparse
import gc
import os
import struct
import sys
import tempfile
import threading
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import common  # noqa: E402
import tick_bench  # noqa: E402


def free_port_pair() -> int:
    import socket
    while True:
        a, b = socket.socket(), socket.socket()
        try:
            a.bind(("127.0.0.1", 0))
            port = a.getsockname()[1]
            b.bind(("127.0.0.1", port + 1))
            return port
        except OSError:
            continue
        finally:
            a.close()
            b.close()


class Poller:
    """A Groot2-like client: STATUS every `period` seconds until stopped."""

    def __init__(self, port: int, period: float = 0.05, record: bool = False):
        import zmq
        self.ctx = zmq.Context()
        self.sock = self.ctx.socket(zmq.REQ)
        self.sock.setsockopt(zmq.LINGER, 0)
        self.sock.setsockopt(zmq.RCVTIMEO, 5000)
        self.sock.connect(f"tcp://127.0.0.1:{port}")
        self.sock.send_multipart([struct.pack("<BcI", 2, b"T", 1)])
        self.sock.recv_multipart()  # connected: the tree was received
        if record:  # Groot2's recording button: every transition is kept from now on
            self.sock.send_multipart([struct.pack("<BcI", 2, b"r", 3), b"start"])
            self.sock.recv_multipart()
        self.period = period
        self.polls = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(self.period):
            self.sock.send_multipart([struct.pack("<BcI", 2, b"S", 2)])
            self.sock.recv_multipart()
            self.polls += 1

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        self.sock.close()
        self.ctx.term()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=None, help="timed rounds (default 7, 3 with --quick)")
    ap.add_argument("--round-seconds", type=float, default=None,
                    help="length of one round (default 0.3, 0.1 with --quick)")
    ap.add_argument("--quick", action="store_true", help="short rounds, 3 of them (while iterating)")
    ap.add_argument("--recording", action="store_true",
                    help="also a publisher whose client records transitions (a listener of every change)")
    args = ap.parse_args(argv)
    if args.rounds is None:
        args.rounds = 3 if args.quick else 7
    if args.round_seconds is None:
        args.round_seconds = 0.1 if args.quick else 0.3
    from bt_interp.groot import FileLogger2, Publisher

    shape = common.auv()
    info = common.machine()
    print(f"# groot_bench {info['date']}  {info['cpu']}  {info['cores']} cores  Python {info['python']}")
    print(f"# auv: {shape.description}; {shape.node_count()} nodes, {shape.node_ticks} node-ticks per tick; "
          f"median of {args.rounds} rounds of ~{args.round_seconds:g} s, cases interleaved")
    tmpdir = tempfile.TemporaryDirectory(prefix="groot_bench-")
    tmp = tmpdir.name
    closers: list = []
    cases: dict[str, common.Case] = {}

    plain = tick_bench.build_bt_interp(shape, "callbacks")
    cases["bt_interp"] = common.Case(plain.tick)
    with_pub = tick_bench.build_bt_interp(shape, "callbacks")
    port = free_port_pair()
    pub = Publisher(with_pub, port)
    poller = Poller(port)
    closers += [poller.close, pub.close]
    cases["bt_interp + Publisher (connected)"] = common.Case(with_pub.tick)
    if args.recording:
        with_rec = tick_bench.build_bt_interp(shape, "callbacks")
        rport = free_port_pair()
        rpub = Publisher(with_rec, rport)
        rpoller = Poller(rport, record=True)
        closers += [rpoller.close, rpub.close]
        cases["bt_interp + Publisher (connected, recording)"] = common.Case(with_rec.tick)
    with_log = tick_bench.build_bt_interp(shape, "callbacks")
    log = FileLogger2(with_log, os.path.join(tmp, "ours.btlog"))
    closers.append(log.close)
    cases["bt_interp + FileLogger2"] = common.Case(with_log.tick)

    keep: list = []
    if tick_bench.btcpp_available():
        import behaviortreepy as bt
        f1, t1 = tick_bench.build_btcpp(shape, "callbacks")
        cases["BT.CPP"] = common.Case(t1.tick_exactly_once)
        f2, t2 = tick_bench.build_btcpp(shape, "callbacks")
        cport = free_port_pair()
        cpub = bt.Groot2Publisher(t2, cport)
        cpoller = Poller(cport)
        closers.append(cpoller.close)
        cases["BT.CPP + Groot2Publisher (connected)"] = common.Case(t2.tick_exactly_once)
        f3, t3 = tick_bench.build_btcpp(shape, "callbacks")
        clog = bt.FileLogger(t3, os.path.join(tmp, "cpp.btlog"))
        cases["BT.CPP + FileLogger2"] = common.Case(t3.tick_exactly_once)
        keep += [f1, f2, f3, t1, t2, t3, cpub, clog]
    else:
        print("# behaviortreepy not available: BT.CPP not measured")

    try:
        timings = dict(zip(cases, common.time_interleaved(list(cases.values()), args.rounds, args.round_seconds)))
    finally:
        for close in closers:
            close()
    rate = {k: shape.node_ticks / t.seconds_per_tick for k, t in timings.items()}
    print()
    print(common.fmt_table(["case", "M node-ticks/s", "us per tick"],
                           [[k, f"{rate[k] / 1e6:.2f}", f"{timings[k].seconds_per_tick * 1e6:.1f}"] for k in cases],
                           left=(0,)))
    print()

    def r(a: str, b: str) -> str:
        return f"{rate[a] / rate[b]:.2f}x" if a in rate and b in rate else "not measured"

    print(f"bt_interp with a connected publisher: {r('bt_interp + Publisher (connected)', 'bt_interp')} "
          f"the speed without")
    if args.recording:
        print(f"bt_interp with a connected publisher recording transitions: "
              f"{r('bt_interp + Publisher (connected, recording)', 'bt_interp')} the speed without")
    print(f"BT.CPP with a connected publisher:    {r('BT.CPP + Groot2Publisher (connected)', 'BT.CPP')} "
          f"the speed without")
    print(f"bt_interp vs BT.CPP, both publishing: "
          f"{r('bt_interp + Publisher (connected)', 'BT.CPP + Groot2Publisher (connected)')}")
    print(f"bt_interp vs BT.CPP, both logging a .btlog: {r('bt_interp + FileLogger2', 'BT.CPP + FileLogger2')}")
    del keep
    gc.collect()
    tmpdir.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
