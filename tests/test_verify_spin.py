"""An independent check of `btrun verify`'s monitors: the explored graph, exported as Promela with the raw
facts of each tick, checked by SPIN (Debian's `spin`) against LTL, agrees with our verdicts.

Only the graph is shared: SPIN decides `no-mission-after-abort` and `abort-latched`'s latch part from per-tick
facts (a latch happened, a mission action was ticked, one after the latch in the same tick, the latch entry
after the tick) with its own LTL machinery; we decide them with `bt_interp.verify.props`.
Skipped where SPIN or a C compiler is not installed (`apt-get install spin`).
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from bt_interp import load
from bt_interp.run.runner import make_registry
from bt_interp.verify.explore import END, Explorer, Graph
from bt_interp.verify.model import Model
from bt_interp.verify.props import _latched, check

pytestmark = pytest.mark.skipif(shutil.which("spin") is None or shutil.which("gcc") is None,
                                reason="spin or gcc not installed")

ROOT = Path(__file__).resolve().parent.parent


def promela(g: Graph) -> str:
    m = g.model
    lines = ["bool lat; bool prev; bool mis; bool after; bool set;", "int s = 0;", "active proctype T() {", "  do"]
    sink = len(g.states)
    for i, edges in enumerate(g.edges):
        if not edges:
            continue
        opts: list[str] = []
        for e in edges:
            kinds = [t[0] for t in e.label]
            lat = "L" in kinds
            mis = "M" in kinds
            after = lat and "M" in kinds[kinds.index("L"):]
            post = _latched(m, e.post[1]) if e.post is not None else False
            dst = sink if e.dst == END else e.dst
            opt = (f"    :: atomic {{ prev = lat; lat = {int(lat)}; mis = {int(mis)}; after = {int(after)}; "
                   f"set = {int(post)}; s = {dst} }}")
            if opt not in opts:  # the same facts and successor: one transition for SPIN
                opts.append(opt)
        lines.append(f"  :: s == {i} ->\n    if\n" + "\n".join(opts) + "\n    fi")
    lines.append(f"  :: s == {sink} -> atomic {{ prev = lat; lat = 0; mis = 0; after = 0 }}")
    lines += ["  od", "}",
              # prev: the latch happened in the tick before (SPIN's inline LTL has no X)
              "ltl nomission { [] !after && [] (prev -> [] (!mis || s == %d)) }" % sink,
              "ltl staysset { [] (lat -> [] (set || s == %d)) }" % sink]
    return "\n".join(lines) + "\n"


def spin_holds(src: str, prop: str, tmp: Path) -> bool:
    (tmp / "m.pml").write_text(src, encoding="utf-8")
    r = subprocess.run(["spin", "-a", "m.pml"], cwd=tmp, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    r = subprocess.run(["gcc", "-O0", "-DNOREDUCE", "-o", "pan", "pan.c"], cwd=tmp, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    r = subprocess.run(["./pan", "-a", "-N", prop], cwd=tmp, capture_output=True, text=True, timeout=300)
    m = re.search(r"errors: (\d+)", r.stdout)
    assert m, r.stdout
    return m.group(1) == "0"


def _graph(path: Path) -> Graph:
    reg = make_registry((str(ROOT / "plugins" / "auv.py"),), default_plugins=False)
    return Explorer(Model(load(str(path), registry=reg), reg)).explore()


def _abort_ends(tmp: Path) -> Path:
    shutil.copytree(ROOT / "trees", tmp / "trees")
    f = tmp / "trees" / "auv" / "safety.xml"
    f.write_text(f.read_text(encoding="utf-8").replace("          <WaitForRecovery/>\n", ""), encoding="utf-8")
    return tmp / "trees" / "auv_mission.xml"


def _latch_cleared(tmp: Path) -> Path:
    shutil.copytree(ROOT / "trees", tmp / "trees")
    f = tmp / "trees" / "auv" / "safety.xml"
    f.write_text(f.read_text(encoding="utf-8").replace(
        "<SetMissionAbort/>", '<SetMissionAbort/><SetBlackboard output_key="@mission_aborted" value="false"/>'),
        encoding="utf-8")
    return tmp / "trees" / "auv_mission.xml"


@pytest.mark.parametrize("which", ["auv", "general", "fragile", "abort-ends", "latch-cleared"])
def test_spin_agrees(which: str, tmp_path: Path) -> None:
    path = {"auv": lambda: ROOT / "trees" / "auv_mission.xml",
            "general": lambda: ROOT / "trees" / "general_mission.xml",
            "fragile": lambda: ROOT / "trees" / "fragile_mission.xml",
            "abort-ends": lambda: _abort_ends(tmp_path),
            "latch-cleared": lambda: _latch_cleared(tmp_path)}[which]()
    g = _graph(path)
    ours = {r.name: r.holds for r in check(g, ["no-mission-after-abort", "abort-latched"])}
    src = promela(g)
    work = tmp_path / "spin"
    work.mkdir()
    assert spin_holds(src, "nomission", work) is ours["no-mission-after-abort"], which
    # abort-latched is stronger (the abort branch ticked every later tick): SPIN checks its latch part
    staysset = spin_holds(src, "staysset", work)
    if ours["abort-latched"]:
        assert staysset, which
    if which == "latch-cleared":
        assert not staysset and ours["abort-latched"] is False
    if which == "abort-ends":
        assert ours["no-mission-after-abort"] is False
