"""Run one XML tree with scripted leaves in BehaviorTree.CPP and in bt_interp.

The differential tests need the same tree, driven by the same leaf behaviour, on
both sides, and one comparable record of what happened. This module provides:

- `Script`: what every scripted leaf does, keyed by node ID.
  * conditions ``C<n>``: a status sequence, one entry per call, cycling;
    each call logs ``("C<n>", "tick")``;
  * stateful actions ``A<n>``: a plan per activation, cycling; an activation
    ``(n, result)`` returns RUNNING ``n`` times and then ``result``; the leaf logs
    ``("A<n>", "start")`` (onStart / entering the generator), ``("A<n>", "run")``
    (onRunning / each resume) and ``("A<n>", "halt")`` (onHalted /
    ``generator.close()`` while suspended);
  * blackboard readers ``K<n>``: read one key from the node's own blackboard,
    log ``("K<n>", value-as-string or None)`` and return SUCCESS if the key has a
    value, FAILURE if not (so remapping bugs show up in the log and the status).
- `run_btcpp(xml, script, ticks)` and `run_bt_interp(xml, script, ticks)`: build
  the tree, tick it with tickExactlyOnce semantics, then halt it, and return a
  `Run`. Construction failures and exceptions raised during a tick are recorded,
  not raised, so both sides can be compared (the comparison is on *whether and
  when* each side raised, not on the wording). With ``keys=[...]`` the run also
  records the final value of those root-blackboard entries (after the last tick,
  before the halt: BT.CPP's haltTree runs the ``_onHalted`` script of every node,
  see test_diff_scripted), as BT.CPP's ``get_string`` renders them
  (`btcpp_string`); absent or empty entries are None.

- `steps_btcpp(xml, script, steps)` and `steps_bt_interp(xml, script, steps)`: the
  same for an explicit program of ``"tick"`` / ``"halt"`` steps (bt_interp: each
  step may first move a ManualClock to a given time), returning one
  ``(label, events)`` row per step where label is the status name, ``"halt"`` or
  ``"raises"``; a tree that cannot be built gives ``[("rejected", [])]``.

Neither engine is imported at module import time, so this file loads without
behaviortreepy.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

Event = tuple[str, Any]
STATUSES = ("IDLE", "RUNNING", "SUCCESS", "FAILURE", "SKIPPED")


@dataclass(frozen=True)
class Script:
    """Scripted behaviour of the leaves, by node ID (see the module docstring)."""

    conditions: dict[str, tuple[str, ...]] = field(default_factory=dict)
    actions: dict[str, tuple[tuple[int, str], ...]] = field(default_factory=dict)
    readers: dict[str, str] = field(default_factory=dict)

    def describe(self) -> str:
        lines = [f"  {k}: {' '.join(s[0] for s in v)}" for k, v in sorted(self.conditions.items())]
        lines += [
            f"  {k}: " + " ".join(f"{n}R->{r[0]}" for n, r in v) for k, v in sorted(self.actions.items())
        ]
        lines += [f"  {k}: reads {key!r}" for k, key in sorted(self.readers.items())]
        return "\n".join(lines)


@dataclass
class Run:
    """What happened: construction error, one (status, events) per tick, the halt."""

    rejected: str | None = None              # construction error message, if any
    ticks: list[tuple[str, list[Event]]] = field(default_factory=list)
    error: tuple[int, str] | None = None     # (tick index, message) of a tick that raised
    error_events: list[Event] = field(default_factory=list)   # logged before it raised
    halt_events: list[Event] = field(default_factory=list)
    final: dict[str, str | None] | None = None   # root blackboard at the end (keys=...)

    def comparable(self) -> tuple:
        """The parts both engines must agree on.

        Exception texts differ by design, so only *where* an error happened counts.
        Rejecting a tree at build time and raising on the first tick before any leaf
        ran are the same outcome: BT.CPP checks some child counts and thresholds
        only when ticking, and bt_interp may check them when building (earlier and
        with a source location), which is not a semantic difference.
        """
        if self.rejected is not None or (
                self.error is not None and self.error[0] == 0 and not self.error_events):
            return ("fails before any leaf runs",)
        out: tuple = (
            [(s, list(ev)) for s, ev in self.ticks],
            None if self.error is None else self.error[0],
            list(self.error_events),
            list(self.halt_events),
        )
        if self.final is not None:
            out += (dict(self.final),)
        return out

    def format(self) -> str:
        if self.rejected is not None:
            return f"  rejected at construction: {self.rejected}"
        out = []
        for i, (status, events) in enumerate(self.ticks):
            out.append(f"  tick {i:2d}: {status:8s} {' '.join(_fmt_event(e) for e in events)}")
        if self.error is not None:
            out.append(f"  tick {self.error[0]:2d}: {' '.join(_fmt_event(e) for e in self.error_events)}"
                       f" -> raised {self.error[1]}")
        out.append(f"  halt   : {' '.join(_fmt_event(e) for e in self.halt_events)}")
        if self.final is not None:
            out.append("  final  : " + " ".join(f"{k}={v!r}" for k, v in sorted(self.final.items())))
        return "\n".join(out)


def _fmt_event(event: Event) -> str:
    return f"{event[0]}:{event[1]}"


class Leaves:
    """Leaf state shared by both engines: call counters and the event log."""

    def __init__(self, script: Script) -> None:
        self.script = script
        self.log: list[Event] = []
        self.calls: dict[str, int] = {}

    def next_entry(self, node_id: str, table: tuple) -> Any:
        k = self.calls.get(node_id, 0)
        self.calls[node_id] = k + 1
        return table[k % len(table)]

    def condition(self, node_id: str) -> str:
        self.log.append((node_id, "tick"))
        return self.next_entry(node_id, self.script.conditions[node_id])

    def activation(self, node_id: str) -> tuple[int, str]:
        self.log.append((node_id, "start"))
        return self.next_entry(node_id, self.script.actions[node_id])


# ----------------------------------------------------------------------------------
# BehaviorTree.CPP (behaviortreepy)
# ----------------------------------------------------------------------------------

def _register_btcpp(factory: Any, leaves: Leaves) -> None:
    import behaviortreepy as bt

    status = {name: getattr(bt.NodeStatus, name) for name in STATUSES}
    # per node instance (uid): RUNNING returns left and the result after them
    pending: dict[tuple[str, int], tuple[int, str]] = {}

    for node_id in leaves.script.conditions:
        def tick_condition(node: Any, node_id: str = node_id) -> Any:
            return status[leaves.condition(node_id)]
        factory.register_simple_condition(node_id, tick_condition)

    for node_id in leaves.script.actions:
        def on_start(node: Any, node_id: str = node_id) -> Any:
            n, result = leaves.activation(node_id)
            if n == 0:
                return status[result]
            pending[(node_id, node.uid())] = (n - 1, result)
            return status["RUNNING"]

        def on_running(node: Any, node_id: str = node_id) -> Any:
            leaves.log.append((node_id, "run"))
            key = (node_id, node.uid())
            left, result = pending[key]
            if left == 0:
                return status[result]
            pending[key] = (left - 1, result)
            return status["RUNNING"]

        def on_halted(node: Any, node_id: str = node_id) -> None:
            leaves.log.append((node_id, "halt"))

        factory.register_simple_stateful_action(node_id, on_start, on_running, on_halted)

    for node_id, key in leaves.script.readers.items():
        def read(node: Any, node_id: str = node_id, key: str = key) -> Any:
            try:
                value: str | None = node.config().blackboard.get_string(key)
            except Exception:  # missing key (or not a string): "no value" for the test
                value = None
            leaves.log.append((node_id, value))
            return status["FAILURE" if value is None else "SUCCESS"]
        factory.register_simple_condition(node_id, read)


def _final_btcpp(tree: Any, keys: "list[str] | None") -> "dict[str, str | None] | None":
    if keys is None:
        return None
    bb = tree.root_blackboard()
    out: dict[str, str | None] = {}
    for key in keys:
        try:
            out[key] = bb.get_string(key)
        except Exception:  # noqa: BLE001 - missing or empty entry
            out[key] = None
    return out


def run_btcpp(xml: str, script: Script, ticks: int = 12, keys: "list[str] | None" = None) -> Run:
    """Build ``xml`` in BT.CPP with the scripted leaves, tick it, halt it."""
    import behaviortreepy as bt

    leaves = Leaves(script)
    factory = bt.BehaviorTreeFactory()
    _register_btcpp(factory, leaves)
    run = Run()
    try:
        tree = factory.create_tree_from_text(xml)
    except Exception as exc:  # noqa: BLE001 - any construction error is a rejection
        run.rejected = f"{type(exc).__name__}: {exc}"
        return run
    for i in range(ticks):
        leaves.log = []
        try:
            result = tree.tick_exactly_once()
        except Exception as exc:  # noqa: BLE001
            run.error = (i, f"{type(exc).__name__}: {exc}")
            run.error_events = list(leaves.log)
            run.final = _final_btcpp(tree, keys)
            return run
        run.ticks.append((result.name, list(leaves.log)))
    run.final = _final_btcpp(tree, keys)
    leaves.log = []
    tree.halt_tree()
    run.halt_events = list(leaves.log)
    return run


# ----------------------------------------------------------------------------------
# bt_interp
# ----------------------------------------------------------------------------------

def make_bt_interp_registry(leaves: Leaves) -> Any:
    """A fresh bt_interp Registry holding the scripted leaves of ``leaves.script``.

    Each leaf is built by a small factory so its signature is exactly what
    bt_interp should see: no parameters, or just the reserved ``blackboard``.
    """
    from bt_interp import Registry, Status

    def make_condition(node_id: str) -> Callable:
        def tick_condition() -> Any:
            return Status[leaves.condition(node_id)]
        return tick_condition

    def make_action(node_id: str) -> Callable:
        def action() -> Any:
            n, result = leaves.activation(node_id)
            try:
                for _ in range(n):
                    yield
                    leaves.log.append((node_id, "run"))
            except GeneratorExit:
                leaves.log.append((node_id, "halt"))
                raise
            return Status[result]
        return action

    def make_reader(node_id: str, key: str) -> Callable:
        def read(blackboard: Any) -> Any:
            raw = blackboard.get(key, None)
            value = None if raw is None else btcpp_string(raw)
            leaves.log.append((node_id, value))
            return Status.FAILURE if value is None else Status.SUCCESS
        return read

    reg = Registry()
    for node_id in leaves.script.conditions:
        reg.condition(node_id)(make_condition(node_id))
    for node_id in leaves.script.actions:
        reg.action(node_id)(make_action(node_id))
    for node_id, key in leaves.script.readers.items():
        reg.condition(node_id)(make_reader(node_id, key))
    return reg


def btcpp_string(value: Any) -> str | None:
    """``value`` as BT.CPP's ``Blackboard::get<std::string>`` renders it: bools as
    ``1``/``0``, doubles with ``std::to_string`` (``1.500000``), queues are not
    strings (None)."""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):
        return "%f" % value
    if isinstance(value, (list, tuple)) or type(value).__name__ == "deque":
        return None
    return str(value)


def _final_bt_interp(tree: Any, keys: "list[str] | None") -> "dict[str, str | None] | None":
    if keys is None:
        return None
    out: dict[str, str | None] = {}
    for key in keys:
        raw = tree.blackboard.get(key, None)
        out[key] = None if raw is None else btcpp_string(raw)
    return out


def run_bt_interp(xml: str, script: Script, ticks: int = 12, keys: "list[str] | None" = None) -> Run:
    """Build ``xml`` in bt_interp with the scripted leaves, tick it, halt it."""
    from bt_interp import ManualClock, loads
    from bt_interp.core.errors import BTError

    leaves = Leaves(script)
    reg = make_bt_interp_registry(leaves)
    run = Run()
    try:
        tree = loads(xml, registry=reg, clock=ManualClock(), strict=True)
    except BTError as exc:
        run.rejected = f"{type(exc).__name__}: {exc}"
        return run
    for i in range(ticks):
        leaves.log = []
        try:
            result = tree.tick()
        except BTError as exc:
            run.error = (i, f"{type(exc).__name__}: {exc}")
            run.error_events = list(leaves.log)
            run.final = _final_bt_interp(tree, keys)
            return run
        run.ticks.append((result.name, list(leaves.log)))
    run.final = _final_bt_interp(tree, keys)
    leaves.log = []
    tree.halt()
    run.halt_events = list(leaves.log)
    return run


# ----------------------------------------------------------------------------------
# Explicit step programs (tick tables)
# ----------------------------------------------------------------------------------

Step = tuple[str, "float | None"]      # ("tick" | "halt", clock time or None)
Row = tuple[str, list[Event]]


def steps_btcpp(xml: str, script: Script, steps: list[Step]) -> list[Row]:
    """Run a tick/halt program in BT.CPP (clock times are ignored: no timers here)."""
    import behaviortreepy as bt

    leaves = Leaves(script)
    factory = bt.BehaviorTreeFactory()
    _register_btcpp(factory, leaves)
    try:
        tree = factory.create_tree_from_text(xml)
    except Exception:  # noqa: BLE001
        return [("rejected", [])]
    rows: list[Row] = []
    for kind, _time in steps:
        leaves.log = []
        try:
            label = tree.tick_exactly_once().name if kind == "tick" else (tree.halt_tree() or "halt")
        except Exception:  # noqa: BLE001
            rows.append(("raises", list(leaves.log)))
            return rows
        rows.append((label, list(leaves.log)))
    return rows


def steps_bt_interp(xml: str, script: Script, steps: list[Step]) -> list[Row]:
    """Run a tick/halt program in bt_interp on a ManualClock starting at 0."""
    from bt_interp import ManualClock, loads
    from bt_interp.core.errors import BTError

    leaves = Leaves(script)
    reg = make_bt_interp_registry(leaves)
    clock = ManualClock()
    try:
        tree = loads(xml, registry=reg, clock=clock, strict=True)
    except BTError:
        return [("rejected", [])]
    rows: list[Row] = []
    for kind, when in steps:
        if when is not None:
            clock.advance(when - clock.now())
        leaves.log = []
        try:
            if kind == "tick":
                label = tree.tick().name
            else:
                tree.halt()
                label = "halt"
        except BTError:
            rows.append(("raises", list(leaves.log)))
            return rows
        rows.append((label, list(leaves.log)))
    return rows
