"""What `btrun --live` costs a run, measured in one process against the plain narrative.

1. Unpaced: the leak mission (6,347 ticks) with the narrative written to a null sink (what
   `btrun` does without --live) and with the live screen drawn into a 120x40 terminal that
   writes to /dev/null (rich renders every frame as it would for a real terminal). The ratio
   is the cost of the live view; frames and milliseconds per frame are printed.
2. Paced: `--realtime 50` for 120 simulated seconds, with and without the live screen: the
   real-time factor each reaches (the target is 50; the run used to reach 29x with --live).

    python benchmarks/live_bench.py [--repeat N] [--size 120x40]
"""

from __future__ import annotations

import argparse
import gc
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bt_interp.render.live import KeyReader, LiveView  # noqa: E402
from bt_interp.render.narrative import Narrative  # noqa: E402
from bt_interp.run.runner import RunObserver, RunOptions, make_registry, run_file  # noqa: E402

TREE = str(ROOT / "trees" / "auv_mission.xml")


class _NoKeys(KeyReader):
    def __init__(self):
        self.fd = None
        self._saved = None


def _console(cols: int, rows: int):
    from rich.console import Console
    return Console(file=open(os.devnull, "w"), force_terminal=True, width=cols, height=rows,
                   color_system="truecolor")


class _Told(RunObserver):
    """The narrative as `btrun` feeds it without --live: status changes and events, no ticks."""

    def __init__(self, nar):
        self.nar = nar

    def on_status(self, change):
        self.nar.on_status(change)

    def on_sim_event(self, event):
        self.nar.on_sim_event(event)


def one(reg, mode: str, size: tuple[int, int], realtime: float | None = None, time_limit: float | None = None):
    opts = RunOptions(file=TREE, sim=True, scenario="leak" if time_limit is None else "nominal",
                      realtime=realtime, time_limit=time_limit)
    gc.collect()
    gc.freeze()
    try:
        if mode == "live":
            view = LiveView(_console(*size), keys=_NoKeys(), realtime=realtime)
            opts.pacer = view.pacer
            t0 = time.perf_counter()
            res = run_file(opts, observer=view, registry=reg)   # the --live screen is a RunObserver
            view.close()
            wall = time.perf_counter() - t0
            return wall, res, (view.frames, view.draw_time)
        nar = Narrative(lambda line: None)
        t0 = time.perf_counter()
        res = run_file(opts, observer=_Told(nar), registry=reg)
        return time.perf_counter() - t0, res, (0, 0.0)
    finally:
        gc.unfreeze()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--size", default="120x40")
    ap.add_argument("--skip-paced", action="store_true")
    args = ap.parse_args()
    size = tuple(int(v) for v in args.size.split("x"))
    reg = make_registry()
    one(reg, "plain", size)  # warm-up: imports, the fast path's first compile
    plain, live, frames, drawing = [], [], [], []
    for _ in range(args.repeat):  # interleaved, so machine load hits both alike
        plain.append(one(reg, "plain", size)[0])
        w, res, (f, d) = one(reg, "live", size)
        live.append(w)
        frames.append(f)
        drawing.append(d)
    p, q = statistics.median(plain), statistics.median(live)
    n_frames, d = statistics.median(frames), statistics.median(drawing)
    print(f"leak mission, {res.ticks} ticks, {args.size} terminal, median of {args.repeat}:")
    print(f"  narrative (no --live): {p:.3f} s")
    print(f"  --live               : {q:.3f} s  ({n_frames:.0f} frames, {1000 * d / max(n_frames, 1):.1f} ms "
          f"a frame, {d:.3f} s drawing)")
    print(f"  cost of --live       : {q / p:.2f}x the plain run")
    if not args.skip_paced:
        print("--realtime 50 for 120 simulated seconds (target 50x):")
        for mode in ("plain", "live"):
            w, res, (f, d) = one(reg, mode, size, realtime=50.0, time_limit=120.0)
            print(f"  {mode:<6}: {res.sim_time / w:5.1f}x real time ({w:.2f} s wall"
                  + (f", {f} frames)" if f else ")"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
