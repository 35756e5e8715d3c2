"""Tree: a built, runnable behaviour tree — tick, halt, the run loop, listeners, plugin errors."""

from __future__ import annotations

from typing import Any, Callable, Iterator

from .blackboard import Blackboard
from .clock import WallClock
from ..core.errors import NodeExecutionError
from ..core.gcpause import no_gc as _no_gc
from ..core.interrupts import is_stop
from ..nodes.base import Node, TreeContext
from ..core.status import FAILURE, IDLE, RUNNING, SUCCESS, Status
from .trace import StatusChange


#: the hook decisions a tree keeps as records (`Tree.hook_decisions`; all are counted)
MAX_HOOK_RECORDS = 1000


class PluginErrorRecord:
    """One node's plugin failures: the first error in full, and how often it happened."""

    __slots__ = ("error", "count", "first_tick", "last_tick")

    def __init__(self, error: NodeExecutionError, tick: int):
        self.error = error
        self.count = 1
        self.first_tick = tick
        self.last_tick = tick

    def __repr__(self) -> str:
        return f"PluginErrorRecord({self.error.node_path!r}, count={self.count})"


class Tree:
    """A runnable tree. Build one with `bt_interp.load`/`loads`."""

    def __init__(self, root: Node, nodes: list[Node], blackboard: Blackboard, ctx: TreeContext, *,
                 tree_id: str, document=None):
        self.root = root
        self.nodes = nodes
        self.blackboard = blackboard
        self.ctx = ctx
        self.tree_id = tree_id
        self.document = document
        self.status = IDLE
        self._listeners: list[Callable[[StatusChange], None]] = []
        self._error_listeners: list[Callable[[NodeExecutionError], None]] = []
        self.plugin_errors: dict[str, PluginErrorRecord] = {}
        #: listeners of every stored-status change, resets included (bt_interp.engine.watch)
        self._watch: Any = None
        #: results that a hook (a Groot2 REPLACE hook or unlocked breakpoint, `bt_interp.groot`) decided
        #: instead of the node: the first `MAX_HOOK_RECORDS` records (`hook_decided`), and how many in all
        self.hook_decisions: list[dict[str, Any]] = []
        self.hook_decision_count = 0
        self._decision_listeners: list[Callable[[dict[str, Any]], None]] = []
        #: the registry the tree was built with (api.load sets it; Groot2's node models come from it)
        self.registry: Any = None
        #: generated fast-path ticks are installed before the first tick (bt_interp.engine.fastpath), so
        #: every tick runs the same code, unless the tree was built with the fast path disabled
        from . import fastpath
        self._fast_enabled = fastpath.ENABLED
        self._specialise_pending = fastpath.ENABLED
        ctx.tree = self
        ctx.on_error = self._plugin_error

    # -- properties ---------------------------------------------------------------
    @property
    def clock(self):
        return self.ctx.clock

    @property
    def vehicle(self):
        return self.ctx.vehicle

    @property
    def strict(self) -> bool:
        return self.ctx.strict

    @property
    def tick_count(self) -> int:
        return self.ctx.tick_count

    # -- ticking ----------------------------------------------------------------------
    def tick(self) -> Status:
        """Exactly one tick of the root (BT.CPP `tickExactlyOnce`)."""
        ctx = self.ctx
        if self._specialise_pending:
            self.specialise()
        ctx.tick_count += 1
        root = self.root
        s = root.execute_tick()
        if s is SUCCESS or s is FAILURE:
            root.set_status(IDLE)
        self.status = s
        return s

    def specialise(self) -> int:
        """Install the generated fast-path ticks now (done automatically before the first tick), for
        the tree's status sink as it is (`TreeContext.sink`: a watched tree's code tells it every store)."""
        from .fastpath import specialise, unspecialise
        self._specialise_pending = False
        with _no_gc():
            unspecialise(self.nodes)
            n = specialise(self.nodes, self.ctx.sink, observed=self.ctx.emit is not None)
        return n

    def respecialise(self) -> None:
        """Derive the generated ticks again before the next tick: the status sink, a node's hooks
        (`bt_interp.groot`) or anything else they were specialised for changed. Safe from another
        thread: the ticking thread does it, between two ticks."""
        self._specialise_pending = self._fast_enabled

    def halt(self) -> None:
        """Halt the whole tree: running actions run their cleanup; every node ends IDLE."""
        root = self.root
        if root.status is RUNNING:
            root.halt_node()
        # defensive, as BT.CPP's haltTree: nothing may stay RUNNING
        for n in self.nodes:
            if n.status is RUNNING:
                n.halt_node()
        # and, as BT.CPP's haltTree (haltNode on every node), completed nodes are reset too:
        # each node's children, then the node (no `_onHalted`: nothing was running)
        for n in self.nodes:
            for c in n.children:
                c.set_status(IDLE)
            n.set_status(IDLE)
        root.set_status(IDLE)
        self.status = IDLE

    def run(self, rate: float = 10.0, max_ticks: int | None = None, *, clock=None,
            until: Callable[["Tree", Status], bool] | None = None,
            on_tick: Callable[["Tree", Status], Any] | None = None) -> Status:
        """Tick at `rate` Hz of the tree's clock until the root is no longer RUNNING.

        Stops early after `max_ticks` ticks or when `until(tree, status)` is true (the
        tree is then halted, so running actions clean up). Ctrl-C halts the tree before
        the KeyboardInterrupt propagates.
        """
        if rate <= 0:
            raise ValueError("rate must be positive")
        clock = clock or self.ctx.clock
        period = 1.0 / rate
        n = 0
        try:
            while True:
                s = self.tick()
                n += 1
                if on_tick is not None:
                    on_tick(self, s)
                if s is not RUNNING:
                    return s
                if (max_ticks is not None and n >= max_ticks) or (until is not None and until(self, s)):
                    self.halt()
                    return s
                clock.sleep(period)
        except KeyboardInterrupt:
            self.halt()
            raise

    # -- observers ----------------------------------------------------------------------
    def add_listener(self, fn: Callable[[StatusChange], None], *, resets: bool = False) -> None:
        """Call `fn(event)` for every status change (see `bt_interp.engine.trace`).

        `resets=True`: every change of a node's stored status instead, BT.CPP's notifications,
        resets of completed nodes to IDLE included (`bt_interp.engine.watch`; what Groot2 and BT.CPP's
        loggers see)."""
        if resets:
            from . import watch
            watch.add(self, fn)
            return
        self._listeners.append(fn)
        self._install_emit()

    def remove_listener(self, fn) -> None:
        if self._watch is not None:
            from . import watch
            if watch.remove(self, fn):
                return
        self._listeners.remove(fn)
        self._install_emit()

    def hook_decided(self, node: Node, status: Status, by: str, own: Status | None = None) -> None:
        """A hook decided `node`'s result (`status`) instead of the node (`own`: what the node had
        returned, for a hook after it): recorded (`hook_decisions`) and told to the decision
        listeners (the trace, the narrative), so a run's verdict never hides it."""
        self.hook_decision_count += 1
        rec: dict[str, Any] = {"type": "hook", "tick": self.ctx.tick_count, "time": round(self.ctx.clock.now(), 6),
                               "path": node.path, "node_id": node.node_id, "name": node.name, "uid": node.uid,
                               "status": status.value, "by": by}
        if own is not None:
            rec["instead_of"] = own.value
        if len(self.hook_decisions) < MAX_HOOK_RECORDS:
            self.hook_decisions.append(rec)
        for fn in self._decision_listeners:
            fn(rec)

    def add_decision_listener(self, fn: Callable[[dict[str, Any]], None]) -> None:
        """Call `fn(record)` for every result a hook decides (`hook_decided`)."""
        self._decision_listeners.append(fn)

    def add_error_listener(self, fn: Callable[[NodeExecutionError], None]) -> None:
        """Call `fn(error)` the first time each node's plugin raises."""
        self._error_listeners.append(fn)

    def _install_emit(self) -> None:
        listeners = tuple(self._listeners)
        ctx = self.ctx
        if not listeners:
            if ctx.emit is not None:
                ctx.emit = None
                self.respecialise()   # the code that reports no change (`fastpath._unnoted`)
            return
        if ctx.emit is None:
            # the first listener: code unobserved until now kept no reported status; each node's is
            # its stored status from here on, and the next tick runs code that reports changes
            for node in self.nodes:
                node._last = node.status
            self.respecialise()
        now = ctx.clock.now

        if len(listeners) == 1:
            only = listeners[0]

            def emit(node, old, new):
                only(StatusChange(ctx.tick_count, now(), node.path, node.node_id, node.name, old, new, node.uid, node.KIND))
        else:
            def emit(node, old, new):
                ev = StatusChange(ctx.tick_count, now(), node.path, node.node_id, node.name, old, new, node.uid, node.KIND)
                for fn in listeners:
                    fn(ev)
        ctx.emit = emit

    # -- plugin errors -----------------------------------------------------------------
    def _plugin_error(self, node: Node, exc: BaseException) -> Status:
        if is_stop(exc):               # a signal or bt_interp's own stop, not the plugin's error
            raise exc
        if isinstance(exc, NodeExecutionError):
            err = exc
        else:
            # a located error of ours (a non-result, a script, a port read) is said once, at its
            # own location, with its own hint (NodeExecutionError does that)
            err = NodeExecutionError(node.path, exc, node.loc, strict=self.ctx.strict)
        if self.ctx.strict:
            err.hint = ("--strict stops the run at the first plugin error; without it the node returns FAILURE "
                        "(the fallback takes over) and the run goes on")
            raise err from exc
        rec = self.plugin_errors.get(node.path)
        if rec is None:
            self.plugin_errors[node.path] = PluginErrorRecord(err, self.ctx.tick_count)
            for fn in self._error_listeners:
                fn(err)
        else:
            rec.count += 1
            rec.last_tick = self.ctx.tick_count
        # nothing keeps running in or under a node that failed: a running action is halted (its
        # cleanup runs), whichever way the failure came (its own tick, a `_while` check, a child)
        # (a plugin's own class is halted by its parent or the tree, through halt_node, which
        # contains what its halt raises: halting it here could fail again inside that halt)
        if node.status is RUNNING and not node._contained:
            node.halt()
        for c in node.children:
            if c.status is RUNNING:
                c.halt_node()
        return FAILURE

    # -- introspection -------------------------------------------------------------------
    def iter_nodes(self) -> Iterator[Node]:
        return iter(self.nodes)

    def find(self, path_or_name: str) -> Node:
        """The node with this path, or the only node with this name."""
        for n in self.nodes:
            if n.path == path_or_name:
                return n
        named = [n for n in self.nodes if n.name == path_or_name]
        if len(named) == 1:
            return named[0]
        if not named:
            raise KeyError(f"no node '{path_or_name}'")
        raise KeyError(f"several nodes are named '{path_or_name}': " + ", ".join(n.path for n in named))

    def __repr__(self) -> str:
        return f"<Tree {self.tree_id}: {len(self.nodes)} nodes, {self.status.name}>"


def make_context(clock=None, vehicle=None, strict: bool = False) -> TreeContext:
    return TreeContext(clock if clock is not None else WallClock(), vehicle, strict)


__all__ = ["Tree", "PluginErrorRecord", "make_context"]
