"""anchors: a plain object-oriented Python behaviour tree, the floor bt_interp's ticking is held to.

Each node is a small object with a `status` and two methods, `tick()` and `halt()`, and a
parent ticks its children by calling `child.tick()`: the way a careful Python programmer writes
a behaviour tree without an interpreter around it. No code generation, no inlining, no caching
of bound methods across ticks: nothing bt_interp could not do too. Issue 17 asks that bt_interp
ticks the mission shape at least as fast as this.

The semantics are BehaviorTree.CPP 4's, the same bt_interp has (and that its differential tests
check against BT.CPP); `tests/test_anchors.py` ticks this next to bt_interp on the benchmark
shapes and on small trees whose leaves change their answers, node by node:

- `Sequence` / `Fallback` resume at the child that was RUNNING; when they complete (the child
  that decides, or the last one) they reset their children to IDLE (a RUNNING one is halted);
- `ReactiveSequence` / `ReactiveFallback` tick from the first child every time; a RUNNING child
  halts every other child; completing resets all children;
- `halt()` of a control halts its RUNNING children and resets the rest, and its position; a
  generator action's halt closes its generator (its cleanup runs);
- leaves call plain functions: `Condition` / `Action` (True -> SUCCESS, False -> FAILURE, an
  exception or any other value -> FAILURE), `GeneratorAction` (a generator function: each tick
  runs it to its next `yield`, RUNNING; its `return True/False` ends it; a completed one not yet
  reset returns the same status again).

Statuses are an Enum compared by identity, as bt_interp's are.
"""

from __future__ import annotations

from enum import Enum
from typing import Any, Callable, Generator, Iterator, Sequence


class Status(Enum):
    IDLE = "IDLE"
    RUNNING = "RUNNING"
    SUCCESS = "SUCCESS"
    FAILURE = "FAILURE"


IDLE, RUNNING, SUCCESS, FAILURE = Status.IDLE, Status.RUNNING, Status.SUCCESS, Status.FAILURE


class Node:
    __slots__ = ("name", "status")

    def __init__(self, name: str) -> None:
        self.name = name
        self.status = IDLE

    def tick(self) -> Status:  # pragma: no cover - every node class has its own
        raise NotImplementedError

    def halt(self) -> None:
        self.status = IDLE

    def iter_nodes(self) -> Iterator["Node"]:
        yield self


# --- leaves -------------------------------------------------------------------------------------

def _result(value: Any) -> Status:
    if value is True:
        return SUCCESS
    return FAILURE  # False, or a value a leaf must not return


class Condition(Node):
    """A function returning True or False."""

    __slots__ = ("fn",)

    def __init__(self, name: str, fn: Callable[[], bool]) -> None:
        super().__init__(name)
        self.fn = fn

    def tick(self) -> Status:
        try:
            r = self.fn()
        except Exception:  # a failing leaf is the node's FAILURE, not the tree's crash
            r = False
        s = SUCCESS if r is True else _result(r)
        self.status = s
        return s


class Action(Condition):
    """A function action that completes at once (True or False)."""

    __slots__ = ()


class GeneratorAction(Node):
    """A generator function: RUNNING at each `yield`, its `return` value ends it."""

    __slots__ = ("fn", "gen")

    def __init__(self, name: str, fn: Callable[[], Generator[Any, Any, Any]]) -> None:
        super().__init__(name)
        self.fn = fn
        self.gen: Generator[Any, Any, Any] | None = None

    def tick(self) -> Status:
        st = self.status
        if st is not IDLE and st is not RUNNING:
            return st  # completed and not reset by the parent: the same answer again
        try:
            gen = self.gen
            if gen is None:
                gen = self.gen = self.fn()
            next(gen)
            s = RUNNING
        except StopIteration as stop:
            self.gen = None
            s = _result(stop.value)
        except Exception:
            self.gen = None
            s = FAILURE
        self.status = s
        return s

    def halt(self) -> None:
        gen = self.gen
        self.gen = None
        self.status = IDLE
        if gen is not None:
            gen.close()


# --- controls -----------------------------------------------------------------------------------

class Control(Node):
    __slots__ = ("children",)

    def __init__(self, name: str, children: Sequence[Node]) -> None:
        super().__init__(name)
        self.children = list(children)

    def reset_children(self) -> None:
        for child in self.children:
            s = child.status
            if s is RUNNING:
                child.halt()
            elif s is not IDLE:
                child.status = IDLE

    def halt(self) -> None:
        self.reset_children()
        self.status = IDLE

    def iter_nodes(self) -> Iterator[Node]:
        yield self
        for child in self.children:
            yield from child.iter_nodes()


class _WithMemory(Control):
    """Sequence and Fallback: resume at the RUNNING child; `go_on` moves to the next child, the
    other completed status ends the node; after the last child the node returns `go_on`."""

    __slots__ = ("index",)
    go_on: Status

    def __init__(self, name: str, children: Sequence[Node]) -> None:
        super().__init__(name, children)
        self.index = 0

    def tick(self) -> Status:
        children = self.children
        go_on = self.go_on
        i = self.index
        n = len(children)
        while i < n:
            s = children[i].tick()
            if s is go_on:
                i += 1
            elif s is RUNNING:
                self.index = i
                self.status = RUNNING
                return RUNNING
            else:
                break
        else:
            s = go_on
        self.reset_children()
        self.index = 0
        self.status = s
        return s

    def halt(self) -> None:
        self.reset_children()
        self.index = 0
        self.status = IDLE


class Sequence(_WithMemory):
    __slots__ = ()
    go_on = SUCCESS


class Fallback(_WithMemory):
    __slots__ = ()
    go_on = FAILURE


class _Reactive(Control):
    """ReactiveSequence and ReactiveFallback: from the first child on every tick; a RUNNING child
    halts all the others."""

    __slots__ = ()
    go_on: Status

    def tick(self) -> Status:
        children = self.children
        go_on = self.go_on
        for i, child in enumerate(children):
            s = child.tick()
            if s is go_on:
                continue
            if s is RUNNING:
                for j, other in enumerate(children):
                    if j != i:
                        o = other.status
                        if o is RUNNING:
                            other.halt()
                        elif o is not IDLE:
                            other.status = IDLE
                self.status = RUNNING
                return RUNNING
            break
        else:
            s = go_on
        self.reset_children()
        self.status = s
        return s


class ReactiveSequence(_Reactive):
    __slots__ = ()
    go_on = SUCCESS


class ReactiveFallback(_Reactive):
    __slots__ = ()
    go_on = FAILURE


CONTROLS: dict[str, type[Control]] = {"Sequence": Sequence, "Fallback": Fallback,
                                      "ReactiveSequence": ReactiveSequence,
                                      "ReactiveFallback": ReactiveFallback}
#: the classes that define `tick` (the others inherit one of these)
_TICKING: tuple[type[Node], ...] = (Condition, GeneratorAction, _WithMemory, _Reactive)


class Tree:
    """The root and a tick that, like BT.CPP's `tickOnce` (and bt_interp's `Tree.tick`), leaves a
    completed root IDLE for the next tick."""

    __slots__ = ("root",)

    def __init__(self, root: Node) -> None:
        self.root = root

    def tick(self) -> Status:
        root = self.root
        s = root.tick()
        if s is SUCCESS or s is FAILURE:
            root.status = IDLE
        return s

    def halt(self) -> None:
        self.root.halt()


class counting_ticks:
    """Count every node whose `tick` is entered while the block runs (each node class's `tick`
    wrapped for the duration, as bt_interp's benchmark shadows each node's)::

        with counting_ticks() as counter:
            tree.tick()
        counter[0]
    """

    def __init__(self) -> None:
        self.counter = [0]
        self._saved: list[tuple[type, Callable[..., Status]]] = []

    def __enter__(self) -> list[int]:
        counter = self.counter
        for cls in _TICKING:
            inner = cls.__dict__["tick"]
            self._saved.append((cls, inner))

            def tick(node: Node, inner: Callable[[Node], Status] = inner) -> Status:
                counter[0] += 1
                return inner(node)
            cls.tick = tick  # type: ignore[method-assign]
        return counter

    def __exit__(self, *exc: object) -> None:
        for cls, inner in self._saved:
            cls.tick = inner  # type: ignore[method-assign]
        self._saved.clear()


__all__ = ["Status", "Node", "Condition", "Action", "GeneratorAction", "Control", "Sequence",
           "Fallback", "ReactiveSequence", "ReactiveFallback", "CONTROLS", "Tree", "counting_ticks"]
