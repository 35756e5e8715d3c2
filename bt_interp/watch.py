"""Every change of a node's stored status: BT.CPP's status-change notifications, resets included.

The ordinary listeners (`tree.add_listener(fn)`) see what a node *returns* (see `bt_interp.trace`);
BT.CPP's loggers and Groot2 see every change of the status a node *stores*, including the resets of
completed nodes back to IDLE (`resetStatus()`), which tell Groot2 that a node is no longer active.
`tree.add_listener(fn, resets=True)` asks for that stream: `fn` gets a `StatusChange` for every
change of `node.status` (old != new), in the order BT.CPP's `setStatus`/`resetStatus` make them.

How, at no cost when nobody asks: while at least one such listener is attached, each node of the
tree is switched to a subclass of its own class, made for this tree, whose `status` is a
descriptor with only a `__set__`: a read is still the plain instance attribute, a write stores
the value and reports a change; every write of `status` anywhere (node logic, resets, halts)
goes through it. When the last one is removed the nodes get their classes back, so
the tick path is exactly what it was.

The fast path (`bt_interp.fastpath`) is *bypassed* while watching: its generated ticks skip
storing a leaf's status when the parent resets it before anyone can see it (a watcher would miss
those changes), and they inline children, which hooks (breakpoints, `bt_interp.groot`) must see
tick; so the generated ticks are removed when watching starts and the tree is specialised again
on its next tick after watching stops. The semantics are the same either
way (the differential tests run both).
"""

from __future__ import annotations

from typing import Any, Callable

from .status import IDLE, Status
from .trace import StatusChange

__all__ = ["add", "remove", "watching"]


class _Watch:
    """The per-tree state: listeners and the watched subclasses (one per node class)."""

    __slots__ = ("tree", "listeners", "classes", "call")

    def __init__(self, tree: Any) -> None:
        self.tree = tree
        #: raw listeners, `fn(node, old, new)`, called from the ticking thread
        self.listeners: list[Callable[..., None]] = []
        self.classes: dict[type, type] = {}
        self.call: Callable[..., None] = _nothing

    def _refresh(self) -> None:
        fns = tuple(self.listeners)
        if len(fns) == 1:
            self.call = fns[0]
        else:
            def fan_out(node: Any, old: Status, new: Status) -> None:
                for fn in fns:
                    fn(node, old, new)
            self.call = fan_out

    def _watched(self, base: type) -> type:
        sub = self.classes.get(base)
        if sub is None:
            sub = type(base.__name__, (base,), {"status": _StatusSetter(self), "_watch_base": base,
                                                "__module__": base.__module__, "__qualname__": base.__qualname__})
            self.classes[base] = sub
        return sub

    def start(self) -> None:
        tree = self.tree
        _unspecialise(tree.nodes)
        tree._specialise_pending = False
        for node in tree.nodes:
            node.__dict__.setdefault("status", IDLE)
            node.__class__ = self._watched(type(node))

    def stop(self) -> None:
        from . import fastpath
        tree = self.tree
        for node in tree.nodes:
            base = type(node).__dict__.get("_watch_base")
            if base is not None:
                node.__class__ = base
        tree._specialise_pending = fastpath.ENABLED


def _nothing(node: Any, old: Status, new: Status) -> None:
    pass


class _StatusSetter:
    """`status` of a watched node: a descriptor with `__set__` and no `__get__`, so a read is the
    plain instance attribute (no cost) and only a write comes here."""

    __slots__ = ("w",)

    def __init__(self, w: _Watch) -> None:
        self.w = w

    def __set__(self, node: Any, new: Status) -> None:
        d = node.__dict__
        old = d["status"]
        d["status"] = new
        if new is not old:
            self.w.call(node, old, new)


def event_adapter(tree: Any, fn: Callable[[StatusChange], None]) -> Callable[..., None]:
    """A raw listener that hands `fn` a `StatusChange` (what `tree.add_listener(fn, resets=True)` adds)."""
    ctx = tree.ctx
    now = ctx.clock.now

    def raw(node: Any, old: Status, new: Status) -> None:
        fn(StatusChange(ctx.tick_count, now(), node.path, node.node_id, node.name, old, new, node.uid, node.KIND))

    setattr(raw, "wraps", fn)  # noqa: B010 - remove() finds the adapter of `fn` by it
    return raw


def _unspecialise(nodes: Any) -> None:
    """Take the generated fast-path ticks off (scripted conditions live in `execute_tick`)."""
    for node in nodes:
        if not node._fast:
            continue
        d = node.__dict__
        d.pop("execute_tick", None)
        d.pop("_tick", None)
        d["_fast"] = False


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
    w._refresh()
    if len(w.listeners) == 1:
        w.start()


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
    w._refresh()
    if not w.listeners:
        w.stop()
    return True
