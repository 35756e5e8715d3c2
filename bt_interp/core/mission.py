"""Mission hooks: a domain's rules for what a run's end means, outside the engine.

The run loop (`bt_interp.run.runner`) ticks a tree and knows behaviour trees only: a tree returns
SUCCESS, FAILURE or keeps RUNNING.  What a domain calls "the mission finalised", "aborted" or
"aborted, and now safe", and when a run that is still RUNNING may end, are the domain's rules.  A
plugin declares them as a *mission hook* (`Registry.register_mission_hook`); the runner asks the
hook after every tick and knows no domain word.

A hook is made per run by its factory, ``factory(context) -> MissionHook | None`` (a
`MissionHook` subclass is such a factory); None means "this tree is not one of my missions".  The
runner takes the hook of the last plugin declaring one that accepts the tree, else the backend's
(`Backend.mission_hook`: the built-in simulator flies AUV missions), else `PlainMission`: the
tree's own result ("tree returned SUCCESS").

Per tick (the tree's status given) the hook says the mission's `MissionState`; while the tree
runs, `may_end(state, now)` says whether the run may end now (the AUV's rule: aborted and at the
surface for `RunOptions.surface_hold` seconds).  When the tree returns SUCCESS, the state then is
the verdict: `outcome(state)` are its words, and the exit code is the state's (`EXIT_CODES`).  A
tree that returns FAILURE is always "tree returned FAILURE".  `docs/backends.md` ("Mission hooks")
has a complete example.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Optional

from .errors import EXIT_ABORTED, EXIT_FAILURE, EXIT_NOT_ACHIEVED, EXIT_OK, EXIT_PLUGIN, BTError
from .status import FAILURE, SUCCESS, Status

SUCCESS_WORDS = "tree returned SUCCESS"
FAILURE_WORDS = "tree returned FAILURE"


class MissionState(enum.Enum):
    """The state of the mission a tree flies, as its domain's hook sees it."""

    #: nothing decided: the tree runs, or its own result is the verdict
    RUNNING = "running"
    #: the tree's SUCCESS completed the mission
    FINALISED = "finalised"
    #: the mission was given up, and the vehicle is not (yet) safe
    ABORTED = "aborted"
    #: the mission was given up and the vehicle is safe (an AUV: at the surface)
    ABORTED_SAFE = "aborted-safe"


#: the exit code of a run whose verdict is the state (`RunResult.exit_code`; README "Exit codes");
#: a finalised mission whose words a measure changed ("..., 2 of 12 waypoints missed") exits 5
EXIT_CODES: Mapping[MissionState, int] = {MissionState.FINALISED: EXIT_OK, MissionState.ABORTED: EXIT_FAILURE,
                                          MissionState.ABORTED_SAFE: EXIT_ABORTED}
ABORTED_STATES = frozenset({MissionState.ABORTED, MissionState.ABORTED_SAFE})


@dataclass(frozen=True)
class MissionContext:
    """What a mission hook's factory is given, once per run, after the tree is built."""

    #: the built tree (`tree.blackboard`, `tree.iter_nodes()`, `tree.clock`)
    tree: Any
    #: the backend's vehicle, or None when the run has no backend (a vehicle that does nothing)
    vehicle: Any
    #: the run's options (`bt_interp.run.runner.RunOptions`; the AUV hook reads `surface_hold`)
    options: Any


class MissionHook:
    """A domain's mission rules.  Subclass it and override what your domain decides; every
    method has a neutral default, so the base class alone is `PlainMission`."""

    #: the outcome words of each decided state (the run's `outcome`, the summary's "outcome:" line)
    words: Mapping[MissionState, str] = {MissionState.FINALISED: "mission finalised",
                                         MissionState.ABORTED: "aborted",
                                         MissionState.ABORTED_SAFE: "aborted and safe"}
    #: the tree is one of the domain's missions (`RunResult.mission`: the summary speaks of it)
    is_mission: bool = False

    def __init__(self, context: MissionContext) -> None:
        self.context = context

    def state(self, status: Status) -> MissionState:
        """The mission's state after a tick whose root status is `status` (called every tick:
        keep it cheap).  When the tree has returned SUCCESS this is the verdict."""
        return MissionState.RUNNING

    def aborted(self) -> bool:
        """The mission has been aborted (`RunResult.aborted`, the harm measures' abort time);
        called every tick with a backend.  By default: the state is an aborted one."""
        return self.state(Status.RUNNING) in ABORTED_STATES

    def may_end(self, state: MissionState, now: float) -> bool:
        """While the tree is still RUNNING: may the run end now, with `state` as its verdict?
        Called every tick whose state is not RUNNING; `now` is the run's clock."""
        return False

    def outcome(self, state: MissionState) -> str:
        """The words of a run whose verdict is `state` (not RUNNING)."""
        return self.words[state]

    def summarise(self, summary: dict[str, Any]) -> None:
        """Add the domain's entries to the run's summary (the backend's `summary()`, possibly empty)."""


class PlainMission(MissionHook):
    """No domain: the run's verdict is the tree's own result."""


#: what `Registry.register_mission_hook` takes: a `MissionHook` subclass, or any callable like one
MissionHookFactory = Callable[[MissionContext], Optional[MissionHook]]


class MissionHookError(BTError):
    """A mission hook raised: the run stops (exit 3), the error located in the hook's code."""

    exit_code = EXIT_PLUGIN


def _failed(name: str, what: str, exc: Exception) -> MissionHookError:
    from .interrupts import safe_str
    from .pyfile import failure_location
    return MissionHookError(f"mission hook '{name}' failed in {what}: {type(exc).__name__}: {safe_str(exc)}",
                            failure_location(exc), hint="the error is in the hook's code, at the line shown",
                            code="mission-hook")


class GuardedHook(MissionHook):
    """`hook` with every call's exception turned into a `MissionHookError` naming it (what the
    runner uses: a hook's bug is the plugin's error, exit 3, never a traceback)."""

    def __init__(self, hook: MissionHook, name: str) -> None:
        super().__init__(hook.context)
        self.hook, self.name = hook, name
        self.words, self.is_mission = hook.words, bool(hook.is_mission)

    def state(self, status: Status) -> MissionState:
        try:
            return self.hook.state(status)
        except Exception as exc:
            raise _failed(self.name, "state()", exc) from None

    def may_end(self, state: MissionState, now: float) -> bool:
        try:
            return bool(self.hook.may_end(state, now))
        except Exception as exc:
            raise _failed(self.name, "may_end()", exc) from None

    def aborted(self) -> bool:
        try:
            return bool(self.hook.aborted())
        except Exception as exc:
            raise _failed(self.name, "aborted()", exc) from None

    def outcome(self, state: MissionState) -> str:
        try:
            return str(self.hook.outcome(state))
        except Exception as exc:
            raise _failed(self.name, "outcome()", exc) from None

    def summarise(self, summary: dict[str, Any]) -> None:
        try:
            self.hook.summarise(summary)
        except Exception as exc:
            raise _failed(self.name, "summarise()", exc) from None


def choose_hook(declared: Mapping[str, MissionHookFactory], backend_hook: MissionHookFactory | None,
                context: MissionContext) -> MissionHook:
    """The run's hook (guarded): the last declared one accepting the tree, else the backend's,
    else plain."""
    candidates = [(name, f) for name, f in reversed(list(declared.items()))]
    if backend_hook is not None:
        candidates.append(("(the backend's)", backend_hook))
    for name, factory in candidates:
        try:
            hook = factory(context)
        except Exception as exc:
            raise _failed(name, "its factory", exc) from None
        if hook is not None:
            if not isinstance(hook, MissionHook):
                raise MissionHookError(f"mission hook '{name}' made a {type(hook).__name__}, not a MissionHook",
                                       hint="subclass bt_interp.core.mission.MissionHook", code="mission-hook")
            return GuardedHook(hook, name)
    return PlainMission(context)


def tree_outcome(status: Status) -> str:
    """The words of a run that ended with the tree's own result."""
    if status is SUCCESS:
        return SUCCESS_WORDS
    if status is FAILURE:
        return FAILURE_WORDS
    return status.value.lower()


__all__ = ["MissionState", "MissionContext", "MissionHook", "PlainMission", "MissionHookFactory", "MissionHookError",
           "GuardedHook", "EXIT_CODES",
           "ABORTED_STATES", "SUCCESS_WORDS", "FAILURE_WORDS", "choose_hook", "tree_outcome"]
