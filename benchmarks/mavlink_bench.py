"""The paper's nominal mission over MAVLink: simulated seconds per wall second and the
message rate at ``serve-sim --speedup`` 10, 50 and 100 (and any others asked for), against
``btrun --sim`` measured in the same run.

Each MAVLink row runs two processes on a free loopback port, `btrun serve-sim` and
`btrun TREE --backend mavlink`, for a fixed window of wall time (``--window`` seconds:
the client's ``--time-limit`` is speedup x window vehicle seconds), and reads the client's
``--json`` summary: vehicle time / wall time of the tick loop, messages received and sent.
The ``--sim`` row flies the whole nominal mission in one process.

    python benchmarks/mavlink_bench.py [--speedup 10 50 100] [--window 4] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import socket
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BTRUN = [sys.executable, "-m", "bt_interp.cli"]
TREE = str(ROOT / "trees" / "auv_mission.xml")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def run_sim() -> dict:
    out = subprocess.run(BTRUN + [TREE, "--sim", "--json"], capture_output=True, text=True, cwd=ROOT, check=False)
    res = json.loads(out.stdout)
    return {"backend": "--sim", "speedup": None, "sim_time": res["sim_time"], "wall": res["wall_time"],
            "ticks": res["ticks"], "received": None, "sent": None}


def run_mavlink(speedup: float, window: float) -> dict:
    port = free_port()
    server = subprocess.Popen(BTRUN + ["serve-sim", "--mavlink", f"tcpin:127.0.0.1:{port}", "--scenario", "nominal",
                                       "--speedup", str(speedup), "--quiet"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        server.stderr.readline()   # "serving ..."
        out = subprocess.run(BTRUN + [TREE, "--backend", "mavlink", "--connect", f"tcp:127.0.0.1:{port}",
                                      "--scenario", "nominal", "--time-limit", str(speedup * window), "--json"],
                             capture_output=True, text=True, cwd=ROOT, timeout=window * 10 + 60, check=False)
        res = json.loads(out.stdout)
    finally:
        server.terminate()
        server.wait(timeout=10)
        server.stderr.close()
    s = res["summary"]
    return {"backend": "mavlink", "speedup": speedup, "sim_time": res["sim_time"], "wall": res["wall_time"],
            "ticks": res["ticks"], "received": s["messages_received"], "sent": s["messages_sent"]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speedup", type=float, nargs="+", default=[10.0, 50.0, 100.0])
    ap.add_argument("--window", type=float, default=4.0, help="wall seconds per MAVLink row")
    ap.add_argument("--json", dest="json_out", help="write the rows as JSON")
    args = ap.parse_args(argv)
    rows = [run_sim()] + [run_mavlink(x, args.window) for x in args.speedup]
    sim_rate = rows[0]["sim_time"] / rows[0]["wall"]
    print(f"{'backend':10} {'speedup':>8} {'sim s':>8} {'wall s':>7} {'sim s/wall s':>13} "
          f"{'of speedup':>10} {'vs --sim':>9} {'ticks/s':>8} {'msgs in/s':>10} {'msgs out/s':>10}")
    for r in rows:
        rate = r["sim_time"] / r["wall"]
        of = f"{rate / r['speedup']:.0%}" if r["speedup"] else "-"
        rin = f"{r['received'] / r['wall']:,.0f}" if r["received"] is not None else "-"
        rout = f"{r['sent'] / r['wall']:,.0f}" if r["sent"] is not None else "-"
        sp = f"{r['speedup']:g}" if r["speedup"] else "-"
        print(f"{r['backend']:10} {sp:>8} {r['sim_time']:8.1f} {r['wall']:7.2f} {rate:13,.1f} {of:>10} "
              f"{rate / sim_rate:9.3f} {r['ticks'] / r['wall']:8,.0f} {rin:>10} {rout:>10}")
    if args.json_out:
        Path(args.json_out).write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
