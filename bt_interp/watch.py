"""Every change of a node's stored status: BT.CPP's status-change notifications, resets included.

The ordinary listeners (`tree.add_listener(fn)`) see what a node *returns* (see `bt_interp.trace`);
BT.CPP's loggers and Groot2 see every change of the status a node *stores*, including the resets of
completed nodes back to IDLE (`resetStatus()`), which tell Groot2 that a node is no longer active.
`tree.add_listener(fn, resets=True)` asks for that stream: `fn` gets a `StatusChange` for every
change of `node.status` (old != new), in the order BT.CPP's `setStatus`/`resetStatus` make them.

How: through the tree's one status sink, `TreeContext.sink` (BT.CPP's status-change signal). Every
stored status is written by `Node.set_status`, which tells a change to the sink, and the compiled
form of a watched tree (`bt_interp.fastpath`, generated for it when watching starts or stops) tells
each of its stores to the same sink (`nodes.composite.observed_stores`): the nodes keep their
classes, nothing is put on an instance, and the fast path stays on. While nobody watches the sink
is None and the compiled form is the unwatched one, which leaves out the stores nothing could see.
"""

from __future__ import annotations

from typing import Any, Callable

from .status import Status
from .trace import StatusChange

__all__ = ["add", "remove", "watching"]


class _Watch:
    """The per-tree state: the raw listeners, `fn(node, old, new)`, called from the ticking thread."""

    __slots__ = ("tree", "listeners")

    def __init__(self, tree: Any) -> None:
        self.tree = tree
        self.listeners: list[Callable[..., None]] = []

    def refresh(self) -> None:
        """Make the tree's status sink call the listeners; a tree whose sink changes gets its compiled
        ticks again, for the new sink, before its next tick."""
        fns = tuple(self.listeners)
        sink: Callable[..., None] | None = None if not fns else fns[0] if len(fns) == 1 else _fan_out(fns)
        tree = self.tree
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
    w = getattr(tree, "_watch", None)
    return bool(w is not None and w.listeners)


def add(tree: Any, fn: Callable[..., None], *, raw: bool = False) -> None:
    """Watch every stored-status change: `fn(StatusChange)`, or with `raw=True` `fn(node, old, new)`
    (cheaper: bt_interp.groot's publisher and loggers use it)."""
    w = getattr(tree, "_watch", None)
    if w is None:
        w = tree._watch = _Watch(tree)
    w.listeners.append(fn if raw else event_adapter(tree, fn))
    w.refresh()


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
