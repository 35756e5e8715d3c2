"""Fuzz one reader for a wall-clock budget: `python tests/fuzz_long.py TARGET [SECONDS]`.

Runs `tests/test_fuzz.py -k TARGET` again and again under `FUZZ_LONG=1 FUZZ_MULT=4` (each round
400% of the CI profile's examples, fresh randomness, a failing input kept under
`tests/data/fuzz/<target>/`) until SECONDS (default 600) have passed, and prints the rounds, the
examples run and the failing rounds.  A failing round's output is kept in `fuzz-TARGET-N.log`.

    python tests/fuzz_long.py test_fuzz_groot_requests 600
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main(argv: list[str]) -> int:
    if not argv or len(argv) > 2:
        print(__doc__.strip().splitlines()[0], file=sys.stderr)
        return 2
    target, budget = argv[0], float(argv[1]) if len(argv) > 1 else 600.0
    env = dict(os.environ, FUZZ_LONG="1", FUZZ_MULT=os.environ.get("FUZZ_MULT", "4"))
    start = time.monotonic()
    rounds = examples = failing = 0
    while time.monotonic() - start < budget:
        r = subprocess.run([sys.executable, "-m", "pytest", "tests/test_fuzz.py", "-k", target, "-q",
                            "-p", "no:cacheprovider", "-o", "addopts=", "--hypothesis-show-statistics"],
                           cwd=ROOT, env=env, capture_output=True, text=True)
        rounds += 1
        examples += sum(int(n) for n in re.findall(r"(\d+) passing,", r.stdout))
        if r.returncode not in (0, 5):
            failing += 1
            Path(f"fuzz-{target}-{rounds}.log").write_text(r.stdout + r.stderr, encoding="utf-8")
        elif r.returncode == 5:
            print(f"no test matches {target!r}", file=sys.stderr)
            return 2
    print(f"{target}: {time.monotonic() - start:.0f} s, {rounds} rounds, {examples} examples, "
          f"{failing} failing rounds")
    return 1 if failing else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
