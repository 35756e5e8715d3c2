"""Every change of a node's stored status: BT.CPP's status-change notifications, resets included.

The ordinary listeners (`tree.add_listener(fn)`) see what a node *returns* (see `bt_interp.engine.trace`);
BT.CPP's loggers and Groot2 see every change of the status a node *stores*, including the resets of
completed nodes back to IDLE (`resetStatus()`), which tell Groot2 that a node is no longer active.
`tree.add_listener(fn, resets=True)` asks for that stream: `fn` gets a `StatusChange` for every
change of `node.status` (old != new), in the order BT.CPP's `setStatus`/`resetStatus` make them.

How: through the tree's one status sink, `TreeContext.sink` (BT.CPP's status-change signal). Every
stored status is written by `Node.set_status`, which tells a change to the sink, and the compiled
form of a watched tree (`bt_interp.engine.fastpath`, generated for it when watching starts or stops) tells
each of its stores to the same sink (`nodes.composite.observed_stores`): the nodes keep their
classes, nothing is put on an instance, and the fast path stays on. While nobody watches the sink
is None and the compiled form is the unwatched one, which leaves out the stores nothing could see.

Snapshot observers (`add_snapshot(tree, owner)`) need no call per change: they read each node's
stored status when asked, and for an IDLE node `node._prev`, the status it had before its last
reset (BT.CPP's Groot2 buffer shows 10 + that status). While a tree has snapshot observers and no
listener its sink is `nodes.base.SNAPSHOT_SINK`, which nothing calls: the compiled form keeps every
store and writes `_prev` inline at each reset. Any sink keeps `_prev` (listeners' trees too), so an
observer may move between the two kinds (the Groot2 publisher becomes a listener while Groot2
records transitions) without losing what it shows.
"""

from __future__ import annotations

from typing import Any, Callable

from ..nodes.base import SNAPSHOT_SINK
from ..core.status import Status
from .trace import StatusChange

__all__ = ["add", "remove", "watching", "add_snapshot", "remove_snapshot", "SNAPSHOT_SINK", "after_install",
           "cancel_after_install", "installed"]


class _Watch:
    """The per-tree state: the raw listeners, `fn(node, old, new)`, called from the ticking thread."""

    __slots__ = ("tree", "listeners", "snapshots", "on_install")

    def __init__(self, tree: Any) -> None:
        self.tree = tree
        self.listeners: list[Callable[..., None]] = []
        #: the snapshot observers (`add_snapshot`), by identity
        self.snapshots: list[Any] = []
        #: called once, in the ticking thread, when the compiled ticks for the sink are next installed
        #: (`after_install`)
        self.on_install: list[Callable[[], None]] = []

    def refresh(self) -> None:
        """Make the tree's status sink call the listeners (`SNAPSHOT_SINK` for snapshot observers
        only); a tree whose sink changes gets its compiled ticks again, for the new sink, before its
        next tick."""
        fns = tuple(self.listeners)
        sink: Callable[..., None] | None = (fns[0] if len(fns) == 1 else _fan_out(fns) if fns
                                            else SNAPSHOT_SINK if self.snapshots else None)
        tree = self.tree
        if tree.ctx.sink is sink:
            return
        tree.ctx.sink = sink
        tree.respecialise()


def _fan_out(fns: tuple[Callable[..., None], ...]) -> Callable[..., None]:
    def sink(node: Any, old: Status, new: Status) -> None:
        for fn in fns:
            fn(node, old, new)
    return sink


def event_adapter(tree: Any, fn: Callable[[StatusChange], None]) -> Callable[..., None]:
    """A raw listener that hands `fn` a `StatusChange` (what `tree.add_listener(fn, resets=True)` adds)."""
    ctx = tree.ctx
    now = ctx.clock.now

    def raw(node: Any, old: Status, new: Status) -> None:
        fn(StatusChange(ctx.tick_count, now(), node.path, node.node_id, node.name, old, new, node.uid, node.KIND))

    setattr(raw, "wraps", fn)  # noqa: B010 - remove() finds the adapter of `fn` by it
    return raw


def watching(tree: Any) -> bool:
    """Whether something watches the tree's stored statuses (a listener or a snapshot observer)."""
    w = getattr(tree, "_watch", None)
    return bool(w is not None and (w.listeners or w.snapshots))


def _state(tree: Any) -> _Watch:
    w: _Watch | None = getattr(tree, "_watch", None)
    if w is None:
        w = tree._watch = _Watch(tree)
    return w


def add(tree: Any, fn: Callable[..., None], *, raw: bool = False) -> None:
    """Watch every stored-status change: `fn(StatusChange)`, or with `raw=True` `fn(node, old, new)`
    (cheaper: bt_interp.groot's publisher and loggers use it)."""
    w = _state(tree)
    w.listeners.append(fn if raw else event_adapter(tree, fn))
    w.refresh()


def add_snapshot(tree: Any, owner: Any) -> None:
    """`owner` reads the tree's stored statuses when it needs them (`node.status`, and `node._prev`
    for an IDLE node): nothing is called per change, every reset keeps `_prev` from now on. A node
    reset before (or never reset) while nothing watched has `_prev` None, or what an earlier watch
    left: an observer that must show only what happened since it came compares with its own start."""
    w = _state(tree)
    if not any(o is owner for o in w.snapshots):
        w.snapshots.append(owner)
    w.refresh()


def after_install(tree: Any, fn: Callable[[], None]) -> None:
    """Call `fn()` once, from the ticking thread, when the tree's compiled ticks are next installed
    (`bt_interp.engine.fastpath.specialise`, between two ticks): from then on the ticks run the code made for
    the sink as it is now. (An observer that must see every change from a moment on waits for it: a
    tick under way when the sink changed runs the code made for the sink before.)"""
    _state(tree).on_install.append(fn)


def cancel_after_install(tree: Any, fn: Callable[[], None]) -> None:
    w = getattr(tree, "_watch", None)
    if w is not None and fn in w.on_install:
        w.on_install.remove(fn)


def installed(tree: Any) -> None:
    """The tree's compiled ticks were installed: run the `after_install` callbacks (the ticking thread)."""
    w = getattr(tree, "_watch", None)
    if w is not None and w.on_install:
        fns, w.on_install = w.on_install, []
        for fn in fns:
            fn()


def remove_snapshot(tree: Any, owner: Any) -> bool:
    """Remove a snapshot observer; False when it was not one."""
    w = getattr(tree, "_watch", None)
    if w is None:
        return False
    for i, o in enumerate(w.snapshots):
        if o is owner:
            del w.snapshots[i]
            w.refresh()
            return True
    return False


def remove(tree: Any, fn: Any) -> bool:
    """Remove `fn` (raw or not); False when it was not a watching listener."""
    w = getattr(tree, "_watch", None)
    if w is None:
        return False
    for i, x in enumerate(w.listeners):
        if x == fn or getattr(x, "wraps", None) == fn:
            del w.listeners[i]
            break
    else:
        return False
    w.refresh()
    return True
