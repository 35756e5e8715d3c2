"""Watching a run: one `RunObserver` passed as ``run_file(opts, observer=...)``.

Subclass it and override the methods you need; each default does nothing, and a method left as
the default is not called at all (the run loop does not pay for it).  `btrun`'s narrative and
``--live`` screen are observers (`bt_interp.render`), and so are the campaign's measures.

    from bt_interp.run.runner import RunObserver, RunOptions, run_file

    class Faults(RunObserver):
        def __init__(self):
            self.seen = []

        def on_sim_event(self, event):
            if event["kind"] == "fault_injected":
                self.seen.append(event["time"])

    watch = Faults()
    run_file(RunOptions(file="trees/auv_mission.xml", sim=True, scenario="leak"), observer=watch)

The keyword callbacks `run_file` took before (``on_event=``, ``on_sim_event=``, ``on_tick=``,
``on_plugin_error=``, ``on_overrun=``, ``on_tree=``) still work in this release, with a
DeprecationWarning (`CallbackObserver` adapts them).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Callable

if TYPE_CHECKING:
    from ..core.errors import BTError
    from ..core.mission import MissionState
    from ..core.status import Status
    from ..engine.trace import StatusChange


class RunObserver:
    """What a run reports while it flies; override what you need (every default does nothing)."""

    def on_tree(self, tree: Any) -> None:
        """The tree is built and checked, before the first tick (``--groot`` and ``--log`` attach here)."""

    def on_tick(self, tree: Any, status: Status) -> None:
        """After every tick, with the root's status."""

    def on_status(self, change: StatusChange) -> None:
        """A node's status changed (`bt_interp.engine.trace.StatusChange`: path, old, new, time ...)."""

    def on_sim_event(self, event: dict[str, Any]) -> None:
        """The backend reported an event: ``{"time", "kind", "detail", "data"}`` (a fault, a
        message, the weight dropped ...); only from a backend declaring ``events``."""

    def on_sample(self, sample: dict[str, Any]) -> None:
        """The vehicle's state (the backend's `sample()`: at least ``t``, ``x``, ``y``, ``depth``),
        every `RunOptions.sample_every` seconds of the run's clock; only with a backend."""

    def on_mission(self, state: MissionState) -> None:
        """The mission hook's state changed (`bt_interp.core.mission.MissionState`: the mission was
        aborted, the aborted vehicle became safe ...)."""

    def on_plugin_error(self, error: BTError) -> None:
        """A plugin raised or returned a non-result (the node returned FAILURE; reported once a node)."""

    def on_overrun(self, record: dict[str, Any]) -> None:
        """A synchronous plugin call held the tree for more than `RunOptions.overrun_factor` tick
        periods: ``{"node", "where", "seconds", "period"}`` (`bt_interp.run.overrun`)."""

    def on_end(self, result: Any) -> None:
        """The run is over: its `bt_interp.run.runner.RunResult`, verdict and summary final."""


#: the methods of `RunObserver`, in the order the run first calls them
HOOKS = ("on_tree", "on_tick", "on_status", "on_sim_event", "on_sample", "on_mission", "on_plugin_error",
         "on_overrun", "on_end")


class ObserverHooks:
    """The methods an observer overrides, bound (None: left as the default, not called)."""

    __slots__ = HOOKS

    def __init__(self, on_tree: Callable[[Any], None] | None = None, on_tick: Callable[[Any, Any], None] | None = None,
                 on_status: Callable[[Any], None] | None = None,
                 on_sim_event: Callable[[dict[str, Any]], None] | None = None,
                 on_sample: Callable[[dict[str, Any]], None] | None = None,
                 on_mission: Callable[[Any], None] | None = None,
                 on_plugin_error: Callable[[Any], None] | None = None,
                 on_overrun: Callable[[dict[str, Any]], None] | None = None,
                 on_end: Callable[[Any], None] | None = None) -> None:
        self.on_tree, self.on_tick, self.on_status, self.on_sim_event = on_tree, on_tick, on_status, on_sim_event
        self.on_sample, self.on_mission, self.on_plugin_error = on_sample, on_mission, on_plugin_error
        self.on_overrun, self.on_end = on_overrun, on_end


def hooks_of(observer: RunObserver | None) -> ObserverHooks:
    """The bound methods `observer` overrides (its class's, or set on the instance; one set to None on
    the instance is not called)."""
    if observer is None:
        return ObserverHooks()
    if isinstance(observer, CallbackObserver):
        return observer.hooks()
    if not isinstance(observer, RunObserver):
        raise TypeError(f"observer must be a bt_interp.run.runner.RunObserver, not {type(observer).__name__}")
    found: dict[str, Any] = {}
    base = vars(RunObserver)
    for name in HOOKS:
        fn = getattr(observer, name)
        if fn is not None and getattr(fn, "__func__", None) is not base[name]:  # (None on the instance: not called)
            found[name] = fn
    return ObserverHooks(**found)


class CallbackObserver(RunObserver):
    """The old keyword callbacks of `run_file` as an observer (``on_event`` is `on_status`)."""

    def __init__(self, *, on_event: Callable[[Any], None] | None = None,
                 on_sim_event: Callable[[dict[str, Any]], None] | None = None,
                 on_plugin_error: Callable[[Any], None] | None = None,
                 on_tick: Callable[[Any, Any], None] | None = None,
                 on_overrun: Callable[[dict[str, Any]], None] | None = None,
                 on_tree: Callable[[Any], None] | None = None) -> None:
        self.callbacks: dict[str, Any] = {"on_status": on_event, "on_sim_event": on_sim_event, "on_plugin_error": on_plugin_error,
                          "on_tick": on_tick, "on_overrun": on_overrun, "on_tree": on_tree}

    def hooks(self) -> ObserverHooks:
        return ObserverHooks(**{k: v for k, v in self.callbacks.items() if v is not None})


__all__ = ["RunObserver", "ObserverHooks", "hooks_of", "CallbackObserver", "HOOKS"]
