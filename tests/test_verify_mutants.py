"""`btrun verify` on mutants of the shipped trees, made by code from the shipped files.

Each unsafe mutant (a different control, a wrapped or removed check, a reordered phase, a latch
cleared, a missing surfacing step, ...) must be found violated, with the right property named; each
equivalent rewrite (checks reordered, a double inversion, renamed nodes, the YAML twin) must hold.
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path
from typing import Callable

import pytest

from bt_interp.run.runner import make_registry
from bt_interp.verify import verify

ROOT = Path(__file__).resolve().parent.parent
TREES = ROOT / "trees"
CHECKS = ("<MissionNotAborted/>", "<AbleToAscend/>", "<AbleToDescend/>", "<ActuatorOperational/>",
          "<PropOperational/>", "<NoLeaks/>", "<DepthOkay/>", "<AltitudeOkay/>", "<BatteryOkay/>",
          "<NoAbortCommand/>", "<TimeBudgetOkay/>")
#: the abort's ways up (issue 24: proportionate, by the weight, by force), one Fallback
ASCEND = re.compile(r'\n          <Fallback name="Ascend">.*?\n          </Fallback>', re.S)


@pytest.fixture(scope="module")
def registry():
    return make_registry((str(ROOT / "plugins" / "auv.py"),), default_plugins=False)


def _edit(text: str, old: str, new: str, count: int = 1) -> str:
    assert text.count(old) >= 1, f"mutation target {old!r} not found"
    return text.replace(old, new, count)


def _mutant(tmp_path: Path, file: str, change: Callable[[str], str]) -> Path:
    """A copy of trees/ where `file` (relative to trees/) went through `change`."""
    dst = tmp_path / "trees"
    shutil.copytree(TREES, dst)
    p = dst / file
    before = p.read_text(encoding="utf-8")
    after = change(before)
    assert after != before
    p.write_text(after, encoding="utf-8")
    return dst


def _move_safety_after_preparation(t: str) -> str:
    t = _edit(t, '      <SubTree ID="Safety" _autoremap="true"/>\n', "")
    return _edit(t, '      <SubTree ID="Preparation" _autoremap="true"/>\n',
                 '      <SubTree ID="Preparation" _autoremap="true"/>\n      <SubTree ID="Safety" _autoremap="true"/>\n')


def _swap_surface_and_recovery(t: str) -> str:
    ascend = ASCEND.search(t)
    assert ascend, "mutation target <Fallback name=\"Ascend\"> not found"
    t = t.replace(ascend.group(0), "")
    return _edit(t, "          <WaitForRecovery/>\n", "          <WaitForRecovery/>" + ascend.group(0) + "\n")


def _no_surfacing(t: str) -> str:
    assert ASCEND.search(t), "mutation target <Fallback name=\"Ascend\"> not found"
    return ASCEND.sub("", t)


UNSAFE = {
    # kind: (file, mission, change, the property that must be named)
    "root-sequence (a different control)": (
        "auv_mission.xml", "auv_mission.xml",
        lambda t: _edit(_edit(t, '<ReactiveSequence name="AUVMission">', '<Sequence name="AUVMission">'),
                        "</ReactiveSequence>", "</Sequence>"), "reactive-safety"),
    "safety-module-sequence (a different control)": (
        "auv/safety.xml", "auv_mission.xml",
        lambda t: _edit(_edit(t, '<ReactiveSequence name="Safety">', '<Sequence name="Safety">'),
                        "    </ReactiveSequence>\n  </BehaviorTree>", "    </Sequence>\n  </BehaviorTree>"),
        "reactive-safety"),
    "bottom-lock-sequence (a different control)": (
        "auv/safety.xml", "auv_mission.xml",
        lambda t: _edit(_edit(t, '<ReactiveFallback name="BottomLock">', '<ReactiveSequence name="BottomLock">'),
                        "        <ClimbToSafeDepth/>\n      </ReactiveFallback>",
                        "        <ClimbToSafeDepth/>\n      </ReactiveSequence>"), "reactive-safety"),
    "inverted-check (a wrapped check)": (
        "auv/safety.xml", "auv_mission.xml",
        lambda t: _edit(t, "<NoLeaks/>", "<Inverter><NoLeaks/></Inverter>"), "reactive-safety"),
    "forced-check (a wrapped check)": (
        "auv/safety.xml", "auv_mission.xml",
        lambda t: _edit(t, "<DepthOkay/>", "<ForceSuccess><DepthOkay/></ForceSuccess>"), "reactive-safety"),
    "latch-check-removed (a removed check)": (
        "auv/safety.xml", "auv_mission.xml",
        lambda t: _edit(t, "          <MissionNotAborted/>\n", ""), "abort-latched"),
    "abort-branch-removed": (
        "auv/safety.xml", "auv_mission.xml",
        lambda t: re.sub(r'<Sequence name="AbortMission">.*?\n        </Sequence>', "<AlwaysFailure/>", t, flags=re.S),
        "reactive-safety"),
    "safety-after-preparation (a reordered phase)": (
        "auv_mission.xml", "auv_mission.xml", _move_safety_after_preparation, "checks-every-tick"),
    "latch-cleared": (
        "auv/safety.xml", "auv_mission.xml",
        lambda t: _edit(t, "<SetMissionAbort/>", '<SetMissionAbort/>\n          <SetBlackboard output_key="@mission_aborted" value="false"/>'),
        "abort-latched"),
    "no-surfacing (a missing surfacing step)": (
        "auv/safety.xml", "auv_mission.xml",
        _no_surfacing, "abort-completes"),
    "recovery-before-surfacing (a reordered abort)": (
        "auv/safety.xml", "auv_mission.xml", _swap_surface_and_recovery, "abort-completes"),
    "abort-ends (the abort branch finishes)": (
        "auv/safety.xml", "auv_mission.xml",
        lambda t: _edit(t, "          <WaitForRecovery/>\n", ""), "no-mission-after-abort"),
    "general-sequence (a different control)": (
        "general_mission.xml", "general_mission.xml",
        lambda t: _edit(_edit(t, '<ReactiveSequence name="GeneralMission">', '<Sequence name="GeneralMission">'),
                        "</ReactiveSequence>", "</Sequence>"), "reactive-safety"),
    "general-inverted-check (a wrapped check)": (
        "general_mission.xml", "general_mission.xml",
        lambda t: _edit(t, "<Safe/>", "<Inverter><Safe/></Inverter>"), "reactive-safety"),
    "general-safety-last (a reordered phase)": (
        "general_mission.xml", "general_mission.xml",
        lambda t: _edit(_edit(t, """      <ReactiveFallback name="Safety">
        <Safe/>
        <PerformSafetyAction clearance="15"/>
      </ReactiveFallback>
""", ""), "    </ReactiveSequence>", """      <ReactiveFallback name="Safety">
        <Safe/>
        <PerformSafetyAction clearance="15"/>
      </ReactiveFallback>
    </ReactiveSequence>"""), "checks-every-tick"),
    "general-unreachable-action (a dead branch)": (
        "general_mission.xml", "general_mission.xml",
        lambda t: _edit(t, "<MissionComplete/>", "<AlwaysSuccess/>"), "reachable"),
}


@pytest.mark.parametrize("kind", sorted(UNSAFE))
def test_unsafe_mutant_is_found(kind: str, tmp_path: Path, registry) -> None:
    file, mission, change, prop = UNSAFE[kind]
    trees = _mutant(tmp_path, file, change)
    res = verify(trees / mission, registry=registry)
    assert res.exit_code == 1, kind
    bad = {r.name for r in res.results if r.holds is False}
    assert prop in bad, (kind, bad)
    r = next(r for r in res.results if r.name == prop)
    if prop != "reachable":
        cx = res.counterexamples[prop]
        assert cx.ticks and cx.tick == len(cx.ticks)


def _reorder_checks(t: str) -> str:
    block = "".join(f"          {c}\n" for c in CHECKS)
    assert block in t
    return t.replace(block, "".join(f"          {c}\n" for c in reversed(CHECKS)))


EQUIVALENT = {
    "checks-reordered": ("auv/safety.xml", "auv_mission.xml", _reorder_checks),
    "double-inversion": ("auv/safety.xml", "auv_mission.xml",
                         lambda t: _edit(t, "<NoLeaks/>", "<Inverter><Inverter><NoLeaks/></Inverter></Inverter>")),
    "renamed-nodes": ("auv/safety.xml", "auv_mission.xml",
                      lambda t: _edit(_edit(t, "<NoLeaks/>", '<NoLeaks name="HullDry"/>'),
                                      '<Sequence name="AbortMission">', '<Sequence name="Abandon">')),
    "checks-under-plain-sequence": ("auv/safety.xml", "auv_mission.xml",
                                    lambda t: _edit(_edit(t, '<ReactiveSequence name="SafetyChecks">',
                                                          '<Sequence name="SafetyChecks">'),
                                                    "          <TimeBudgetOkay/>\n        </ReactiveSequence>",
                                                    "          <TimeBudgetOkay/>\n        </Sequence>")),
    "general-renamed": ("general_mission.xml", "general_mission.xml",
                        lambda t: _edit(t, '<ReactiveFallback name="Safety">', '<ReactiveFallback name="Guard">')),
}


@pytest.mark.parametrize("kind", sorted(EQUIVALENT))
def test_equivalent_rewrite_holds(kind: str, tmp_path: Path, registry) -> None:
    file, mission, change = EQUIVALENT[kind]
    trees = _mutant(tmp_path, file, change)
    res = verify(trees / mission, registry=registry)
    assert res.exit_code == 0, [(r.name, r.violation and r.violation.message) for r in res.results]


@pytest.mark.parametrize("name", ["auv_mission.yaml", "general_mission.yaml"])
def test_yaml_twin_holds(name: str, registry) -> None:
    res = verify(TREES / name, registry=registry)
    assert res.exit_code == 0
    xml = verify(TREES / name.replace(".yaml", ".xml"), registry=registry)
    assert (res.states, res.transitions) == (xml.states, xml.transitions)


def test_fragile_twin_is_violated(registry) -> None:
    res = verify(TREES / "fragile_mission.yaml", registry=registry)
    assert res.exit_code == 1
    assert "reactive-safety" in {r.name for r in res.results if r.holds is False}
