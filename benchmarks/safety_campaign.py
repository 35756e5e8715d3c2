"""The whole of campaigns/faults.yaml (56 runs) with the paper's AUV tree, the general tree and
the fragile variant: the first two must pass every row, the fragile one must fail, each failure
naming its property.  Not a speed benchmark: the check CI runs on a smaller plan
(tests/test_campaign_safety.py), in full.

    .venv/bin/python benchmarks/safety_campaign.py [-j 2]      # ~20 s per tree on 2 free cores

Exit status 1 if the paper's or the general tree fails a row, or the fragile one passes all.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from bt_interp.campaign import run_campaign  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-j", "--jobs", type=int, default=2)
    args = ap.parse_args(argv)
    plan = str(REPO / "campaigns" / "faults.yaml")
    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        for name, must_pass in (("auv_mission.xml", True), ("general_mission.xml", True),
                                ("fragile_mission.xml", False)):
            t0 = time.perf_counter()
            res = run_campaign(str(REPO / "trees" / name), plan, jobs=args.jobs, out=f"{tmp}/{name}", report=False)
            wall = time.perf_counter() - t0
            failing = Counter(p[5:] for r in res.rows for p, v in r.items() if p.startswith("prop.") and v == "fail")
            print(f"{name:<22} {res.total} runs, {res.total - res.failed} passed, {res.failed} failed "
                  f"({wall:.1f} s)" + (": " + ", ".join(f"{k} {n}" for k, n in failing.most_common()) if failing
                                        else ""))
            if must_pass and res.failed:
                ok = False
            if not must_pass and not res.failed:
                ok = False
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
