"""A campaign flies the code that computed its keys and reads its rows, whatever folder it starts in."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

DATA = Path(__file__).parent / "data" / "campaign"


def test_a_bt_interp_folder_in_the_working_directory_does_not_fly_the_runs(tmp_path):
    # Python's forkserver starts with the working directory first on its path (3.11 ignores the
    # parent's): its preloads imported a bt_interp/ found there, and every run flew that code
    work = tmp_path / "work"
    (work / "bt_interp").mkdir(parents=True)
    (work / "bt_interp" / "__init__.py").write_text("SHADOW = True  # not the real package\n")
    btrun = Path(sys.executable).with_name("btrun")
    out = tmp_path / "out"
    r = subprocess.run([str(btrun), "campaign", str(DATA / "mini_mission.xml"), "--plan", str(DATA / "mini_plan.yaml"),
                        "-o", str(out), "-j", "2", "--plugin", str(DATA / "mini_auv.py"), "--no-default-plugins",
                        "--include-root", str(DATA)],
                       cwd=work, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "5 runs, 5 passed every property, 0 failed" in r.stdout, r.stdout
    with open(out / "runs.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 5 and all(row["passed"] == "True" for row in rows)
