"""A run's verdict: its outcome words checked against what was measured, and its exit code.

The tree says what it believes ("mission finalised"); the simulator measures what happened at
the true position (`bt_interp.backends.sim.truth`, `bt_interp.run.harm`).  A finalised mission
whose survey missed waypoints at the true position is not called "mission finalised":

    mission finalised, 11 of 12 waypoints missed

(N: the waypoints the tree believed it visited and the vehicle did not come within the mission's
``waypoint_tolerance`` of; M: the waypoints the tree believed it visited.)

Exit codes of a run (`RunResult.exit_code`, ``btrun TREE``; README "Exit codes"):

====  ============================================================================
0     the mission finalised (or a tree without the mission's phases returned SUCCESS)
1     the tree returned FAILURE, the run timed out, hit ``--ticks``, or aborted without
      reaching the surface
4     a safe abort: the mission was aborted and the vehicle reached the surface and
      stayed there ("aborted and surfaced")
5     the tree finalised the mission, but what was measured says it did not achieve it:
      harm on the way ("mission finalised with harm") or waypoints missed at the true
      position ("mission finalised, N of M waypoints missed"), or both
6     (``btrun TREE`` only) the run would exit 0 but a ``--trace``/``--log`` file could not
      be written to its end (`bt_interp.engine.trace.EXIT_WRITE_FAILED`; ``RunResult.exit_code``
      keeps the outcome's code)
128+N ended by signal N
====  ============================================================================

(2, 3 and 70 are load/usage errors, a plugin error under ``--strict`` and bugs of bt_interp:
`bt_interp.core.errors`.)
"""

from __future__ import annotations

import signal as _signal
from typing import TYPE_CHECKING, Any, Mapping

from ..core.errors import EXIT_ABORTED, EXIT_FAILURE, EXIT_NOT_ACHIEVED, EXIT_OK

if TYPE_CHECKING:
    from ..core.mission import MissionState

FINALISED = "mission finalised"
SAFE_ABORT = "aborted and surfaced"
#: outcomes of a tree that did what it set out to do
SUCCESS_OUTCOMES = (FINALISED, "tree returned SUCCESS")


def missed_waypoints(summary: Mapping[str, Any]) -> tuple[int, int] | None:
    """(N missed, M believed) from a run's summary; None when the simulator measured no waypoints
    (another backend, or no waypoint believed visited)."""
    if not isinstance(summary.get("waypoints_reached"), int) or not isinstance(summary.get("waypoints_missed"), int):
        return None
    passed = summary.get("waypoints_passed")
    believed = summary.get("waypoints_believed", passed)
    reached, missed = summary["waypoints_reached"], summary["waypoints_missed"]
    m = max(x for x in (believed, passed, 0) if isinstance(x, int))
    # the tree's own count may run ahead of the simulator's (a tree that moves on by another
    # tolerance): every waypoint it believes it visited and that was not reached is missed
    n = min(m, max(missed, m - reached))
    return (n, m) if m else None


def judge(outcome: str, summary: Mapping[str, Any]) -> str:
    """`outcome`, with the waypoints missed at the true position when the mission finalised."""
    if not outcome.startswith(FINALISED):
        return outcome
    counts = missed_waypoints(summary)
    if counts is None or counts[0] == 0:
        return outcome
    return f"{outcome}, {counts[0]} of {counts[1]} waypoints missed"


def exit_code(outcome: str, signal: str | None = None) -> int:
    """The exit code of a run that ended with `outcome` (see the module docstring)."""
    if signal is not None:
        return 128 + int(_signal.Signals[signal])
    if outcome in SUCCESS_OUTCOMES:
        return EXIT_OK
    if outcome == SAFE_ABORT:
        return EXIT_ABORTED
    if outcome.startswith(FINALISED):
        return EXIT_NOT_ACHIEVED
    return EXIT_FAILURE


def run_exit_code(outcome: str, signal: str | None = None, state: MissionState | None = None,
                  words: str | None = None) -> int:
    """The exit code of a run (`RunResult.exit_code`): the mission hook's verdict `state` when it
    decided one (`bt_interp.core.mission.EXIT_CODES`; a finalised mission whose `words` a measure
    changed, e.g. "..., 1 of 12 waypoints missed", exits 5), else `exit_code(outcome)`."""
    if signal is not None or state is None:
        return exit_code(outcome, signal)
    from ..core.mission import EXIT_CODES, MissionState
    if state is MissionState.FINALISED and outcome != words:
        return EXIT_NOT_ACHIEVED
    return EXIT_CODES.get(state, EXIT_FAILURE)


__all__ = ["judge", "exit_code", "run_exit_code", "missed_waypoints", "FINALISED", "SAFE_ABORT", "SUCCESS_OUTCOMES"]
