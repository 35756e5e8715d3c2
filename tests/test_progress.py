"""Progress of campaigns and --quiet runs: a bar on a terminal, plain lines (never `\\r`) in a log."""

from __future__ import annotations

import io
from pathlib import Path

import pytest

from bt_interp.render.progress import ProgressReport

DATA = Path(__file__).parent / "data" / "campaign"
ONE_RUN_PLAN = """\
name: one
base: mini.yaml
seed: 7
limits: {sim_time: 400, wall_time: 30}
faults: {kinds: [none]}
properties: [finalises_without_fault]
"""


def campaign_args(tmp_path):
    (tmp_path / "mini.yaml").write_text((DATA / "mini.yaml").read_text())
    plan = tmp_path / "one.yaml"
    plan.write_text(ONE_RUN_PLAN)
    return ["campaign", str(DATA / "mini_mission.xml"), "--plan", str(plan), "--plugin", str(DATA / "mini_auv.py"),
            "-o", str(tmp_path / "res")]


def test_plain_lines_at_most_every_period_and_at_the_end():
    out = io.StringIO()
    rep = ProgressReport("campaign", out, every=3600, terminal=False)
    for i in range(1, 6):
        rep.update(f"{i}/5 runs", i, 5)
    rep.close()
    assert out.getvalue() == "campaign: 5/5 runs\n"
    out = io.StringIO()
    rep = ProgressReport("run", out, every=0, terminal=False)
    rep.update("t=1.0s")
    rep.update("t=2.0s")
    assert out.getvalue() == "run: t=1.0s\nrun: t=2.0s\n"


def test_campaign_on_a_terminal_draws_a_bar(tmp_path):
    pytest.importorskip("pyte")
    pytest.importorskip("rich")
    from ptyterm import Terminal
    term = Terminal(100, 12, *campaign_args(tmp_path))
    try:
        assert term.finish() == 0
        screen = term.now()
    finally:
        term.close()
    bar = [line for line in screen if line.lstrip().startswith("campaign ━")]
    assert len(bar) == 1 and "1/1 runs, 0 failing" in bar[0]
    assert "1 runs, 1 passed every property, 0 failed" in "\n".join(screen)


def test_quiet_run_on_a_terminal_shows_its_progress(tmp_path):
    pytest.importorskip("pyte")
    pytest.importorskip("rich")
    from ptyterm import ROOT, Terminal
    term = Terminal(100, 12, str(ROOT / "trees" / "auv_mission.xml"), "--sim", "-q", "--time-limit", "60",
                    "--realtime", "100")
    try:
        term.finish()
        screen = term.now()
    finally:
        term.close()
    bar = [line for line in screen if line.lstrip().startswith(("⠋", "⠙", "⠹", "⠸", "⠼", "⠴", "⠦", "⠧", "⠇", "⠏"))]
    assert len(bar) == 1 and " run ━" in bar[0] and "phase: Preparation" in bar[0]
    assert "outcome: timed out  (root RUNNING)" in "\n".join(screen)
