"""Script evaluation speed: evaluations per second for a few typical scripts.

    .venv/bin/python benchmarks/script_bench.py [--seconds 0.5]

Scripts run on every tick of a node with a precondition (`_skipIf`, `_while`...),
so this is the cost a scripted tree pays per node and tick.  Measured against the
plain `DictEnv` and, when the runtime is importable, against `bt_interp`'s
`Blackboard` (what trees really use).
"""

from __future__ import annotations

import argparse
import time

from bt_interp.script import DictEnv, compile_script

SCRIPTS = [
    ("condition", "battery > 20 && !leak", True),
    ("counter", "count := count + 1", False),
    ("ternary", "mode := depth > 10 ? 'deep' : 'shallow'", False),
    ("chain", "0 <= heading < 360", True),
    ("strings", "msg := 'depth ' .. depth", False),
    ("two statements", "count += 1; done := count >= 100", False),
]


def environments():
    data = {"battery": 55.0, "leak": False, "count": 0, "depth": 12.5, "heading": 90.0,
            "mode": "", "msg": "", "done": False}
    yield "DictEnv", lambda: DictEnv(dict(data))
    try:
        from bt_interp.engine.blackboard import Blackboard
    except ImportError:  # pragma: no cover - the runtime is optional here
        return

    def blackboard():
        bb = Blackboard()
        for k, v in data.items():
            bb[k] = v
        return bb
    yield "Blackboard", blackboard


def rate(fn, env, seconds: float) -> float:
    n = 0
    batch = 1000
    start = time.perf_counter()
    while True:
        for _ in range(batch):
            fn(env)
        n += batch
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            return n / elapsed


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=0.5, help="time per measurement")
    args = ap.parse_args()
    t0 = time.perf_counter()
    compiled = [(name, compile_script(src), as_bool) for name, src, as_bool in SCRIPTS]
    compile_us = (time.perf_counter() - t0) / len(SCRIPTS) * 1e6
    print(f"compile: {compile_us:.0f} us per script (once, at build time)")
    for env_name, make_env in environments():
        print(f"\n{env_name}:")
        for (name, src, as_bool), (_, code, _) in zip(SCRIPTS, compiled):
            fn = code.run_bool if as_bool else code.run
            r = rate(fn, make_env(), args.seconds)
            print(f"  {name:15s} {r / 1e6:6.2f} M evals/s  {1e6 / r:5.2f} us/eval   {src}")


if __name__ == "__main__":
    main()
