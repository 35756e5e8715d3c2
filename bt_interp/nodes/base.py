"""Runtime nodes: the base classes every built-in and plugin leaf derives from.

A runtime node is built from an inert `NodeSpec` by `bt_interp.build`.  One method,
`Node.execute_tick()`, is BT.CPP's `TreeNode::executeTick()`: scripted pre-conditions,
the Groot2 pre-hook, the node's own `_tick()`, storing the status (except SKIPPED, which
BT.CPP communicates to the parent but never stores: the node keeps its previous status),
reporting a change, post-conditions, the Groot2 post-hook.  Node classes only say what
they decide (`_tick()`, `_halt()`); parents tick children with `child.execute_tick()`.

`status` is BT.CPP's status exactly, IDLE resets included, because the
built-ins' logic depends on it.  Tracing is separate: a node reports a status
change when the status it *returns* differs from the one it returned last
time, and when it is halted while RUNNING (RUNNING -> IDLE).  Resets of
completed nodes back to IDLE are bookkeeping and not reported; this keeps a
trace readable ("IsLeak: FAILURE -> SUCCESS") and costs one comparison per tick.

Every tick path here runs millions of times a second: keep it free of
allocation, attribute chains and calls that are not needed.
"""

from __future__ import annotations

from numbers import Real
from typing import Any, Callable, Iterator

from ..core.errors import TICK_TIME_ERRORS, LogicError, PortReadError  # their home is bt_interp.core.errors
from ..core.model import SourceLoc
from .ports import ConversionError, PortInfo, REQUIRED, convert, is_blackboard_pointer, strip_pointer
from ..core.status import FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS, Status

_MISSING = object()
_NUMBER_TYPES = (int, float, bool)
#: time comparisons tolerate float accumulation (ten 0.1 s ticks are one second)
EPS = 1e-9


def SNAPSHOT_SINK(node: "Node", old: Status, new: Status) -> None:
    """The status sink of a tree watched only by snapshot observers (`bt_interp.engine.watch.add_snapshot`:
    the Groot2 publisher answering STATUS requests from the stored statuses): nothing is called per
    change. Like every sink it makes the engine keep `Node._prev`, the status a node had before it was
    last reset to IDLE (what BT.CPP's Groot2 buffer shows as 10 + previous); the compiled form of a
    tree with this sink writes `_prev` inline at each reset (`nodes.composite.observed_stores`), and
    `Node.set_status` and the resets never call it."""


class TreeContext:
    """What every node of one tree shares: clock, vehicle, error policy, the trace hook."""

    __slots__ = ("clock", "vehicle", "strict", "emit", "sink", "on_error", "tree", "tick_count")

    def __init__(self, clock: Any, vehicle: Any = None, strict: bool = False) -> None:
        self.clock = clock
        self.vehicle = vehicle
        self.strict = strict
        self.emit: Callable[["Node", Status, Status], None] | None = None
        #: the tree's status sink, BT.CPP's status-change signal: `sink(node, old, new)` for every change
        #: of a node's stored status (resets to IDLE included), or None while nobody watches
        #: (`bt_interp.engine.watch`); `Node.set_status` and the compiled ticks call it (except `SNAPSHOT_SINK`,
        #: which they never call); while it is not None every reset to IDLE keeps `Node._prev`
        self.sink: Callable[["Node", Status, Status], None] | None = None
        self.on_error: Callable[["Node", BaseException], Status] | None = None
        self.tree: Any = None  # the Tree, once built
        self.tick_count = 0


class Node:
    """Base of all runtime nodes, built-in or a plugin's own class.

    The subclass contract (BT.CPP's `TreeNode`):

    * implement `_tick(self) -> Status`: decide this tick's status and return it, nothing
      else. Tick children with `child.execute_tick()`. Do not store `self.status` or
      report changes: `execute_tick()` does that, with the scripted pre/post-conditions
      (`_skipIf`, `_while`, `_successIf`, `_post`, ...), the Groot2 hooks and the trace
      events, for every node alike. `self.status` is the status stored by the previous
      tick (IDLE on the first one, or after a reset), which the rule may read;
    * optionally `_halt(self)`: stop what the node is doing (close files, cancel a goal);
      `halt()` calls it and sets the node IDLE, `halt_node()` adds `_onHalted`;
    * an exception raised in `_tick()` is that node's problem: a tick-time error of ours
      (`LogicError`, `PortReadError`, `ScriptError`, a bad result) and, for a plugin's
      class, any exception becomes the node's FAILURE (reported once per node), or stops
      the run with exit 3 under `--strict` (`ctx.on_error`);
    * per-instance state goes in `STATE` (see below), ports in `PORTS`, the child count
      in `CHILDREN`.

    A class written before this contract, which overrides `tick()` itself, is adapted
    when it is defined (`__init_subclass__`): its `tick` becomes its `_tick`, so it gets the
    same bookkeeping instead of silently staying IDLE.
    """

    #: BT.CPP registration ID
    ID = ""
    #: "Action" | "Condition" | "Control" | "Decorator" | "SubTree"
    KIND = "Action"
    #: declared ports (built-ins); plugin leaves get theirs from their signature
    PORTS: dict[str, PortInfo] = {}
    #: children allowed: (min, max); max None = unbounded
    CHILDREN: tuple[int, int | None] = (0, 0)
    DESCRIPTION = ""
    #: True when `execute_tick` must take its full path: the instance has scripted pre/post
    #: conditions (`_conds`) or Groot2 hooks (`_hooks`)
    _guarded = False
    #: True once `bt_interp.engine.fastpath` installed a generated `execute_tick` (or `_tick`) on the instance,
    #: or generates the node's tick inside its parent's function
    _fast = False
    #: the compiled pre/post conditions (`bt_interp.engine.conditions.Conditions`), when the node has any
    _conds: Any = None
    #: the Groot2 pre/post tick hooks (`bt_interp.groot.publisher`), while some are installed
    _hooks: Any = None
    #: True for a node of a plugin's own class: whatever its `_tick`/`_halt` raise is a plugin error
    _contained = False
    #: a compiled `_onHalted` script, when the node has one
    _on_halted = None
    #: defaults for what most nodes never set: the builder assigns them per instance
    uid = 0
    _ports: dict[str, Any] = {}
    children: "list[Node] | tuple[Node, ...]" = ()
    #: the NodeSpec a built node came from; its `loc` is looked up from it when first needed
    _spec = None
    #: a built node's parent and its own path segment: `path` is made from them when read
    _up: "Node | None" = None
    _seg = ""

    #: the status the node had before it was last reset to IDLE, kept while the tree is watched (any
    #: status sink, `TreeContext.sink`): a snapshot observer shows an IDLE node as 10 + this status, as
    #: BT.CPP's Groot2 buffer does; None for a node not reset while watched. (The class default is
    #: None, not IDLE: CPython does not specialise stores of an attribute whose class value is of a
    #: mutable class, an Enum's, so each store in the generated ticks would take the slow path.)
    _prev: Status | None = None

    #: the per-instance state a subclass adds, in order: (attribute, initial value); an initial
    #: value that is a type (`set`) is called for a fresh object per instance.  Declaring state
    #: here instead of in an `__init__` lets the builder make nodes with a generated function
    #: (`make_factory`), about 5x cheaper than the `__init__` chain.
    STATE: tuple[tuple[str, Any], ...] = ()

    #: set per instance by `__init__` or `make_factory`
    name: str
    path: str
    ctx: TreeContext
    blackboard: Any
    status: Status
    _last: Status
    node_id: str

    def __init__(self, name: str, path: str, ctx: TreeContext, blackboard: Any, loc: SourceLoc | None = None,
                 ports: dict[str, Any] | None = None, node_id: str | None = None, **state: Any) -> None:
        self.name = name
        self.path = path
        self.ctx = ctx
        self.blackboard = blackboard
        self.loc = loc
        self.status = IDLE
        self._last = IDLE
        self.node_id = node_id or self.ID
        if ports:
            #: port name -> constant value (already converted) or a `_Pointer` read per tick
            self._ports: dict[str, Any] = ports
        for attr, initial in self.STATE:
            if attr in state:
                setattr(self, attr, state.pop(attr))
            else:
                setattr(self, attr, initial() if initial.__class__ is type else initial)
        if state:
            raise TypeError(f"{type(self).__name__} has no state {', '.join(map(repr, state))}")

    # -- context for plugins ------------------------------------------------
    @property
    def id(self) -> str:
        return self.node_id

    @property
    def clock(self) -> Any:
        return self.ctx.clock

    @property
    def vehicle(self) -> Any:
        return self.ctx.vehicle

    def input(self, port: str, default: Any = _MISSING) -> Any:
        """The current value of an input port (reads the blackboard for `{key}` ports)."""
        v = self._ports.get(port, _MISSING)
        if v.__class__ is _Pointer:
            return v.read(self, default)
        if v is _MISSING:
            if default is not _MISSING:
                return default
            raise KeyError(f"node '{self.path}' has no port '{port}'")
        return v

    def output(self, port: str, value: Any) -> bool:
        """Write an output port; False when the port is not connected to a blackboard key."""
        v = self._ports.get(port, _MISSING)
        if v.__class__ is _Pointer:
            self.blackboard[v.key] = value
            return True
        return False

    # -- ticking ---------------------------------------------------------------
    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        own = cls.__dict__.get("tick")
        if own is not None and own is not Node.tick and "_tick" not in cls.__dict__:
            # a class written against the old contract (it overrides `tick()` and returns a
            # status): its tick is its rule body, so execute_tick() still does the bookkeeping
            cls._tick = own  # type: ignore[method-assign]
            cls.tick = Node.tick  # type: ignore[method-assign]

    def tick(self) -> Status:
        """Tick the node once: `execute_tick()` (kept as the short public name)."""
        return self.execute_tick()

    def execute_tick(self) -> Status:
        """BT.CPP's `executeTick()`, the one place a node is ticked: pre-conditions, `_tick()`,
        store the status (SKIPPED is returned, never stored), report a change, post-conditions.

        `bt_interp.engine.fastpath` may put a generated function equal to this one on an instance."""
        if self._guarded:
            return self._full_tick()
        try:
            s = self._tick()
        except BaseException as exc:  # noqa: BLE001 - routed by _tick_error
            s = self._tick_error(exc)
        if s is not SKIPPED and s is not self.status:
            self.set_status(s)
        if s is not self._last:
            self._note(s)
        return s

    def set_status(self, new: Status) -> None:
        """BT.CPP's `setStatus`: store `new`; a change is told to the tree's status sink
        (`TreeContext.sink`, while something watches). Every stored status is written through it."""
        old = self.status
        if new is not old:
            sink = self.ctx.sink
            if sink is None:
                self.status = new
                return
            if new is IDLE:
                self._prev = old  # (before the store: a snapshot read between the two sees a consistent pair)
            self.status = new
            if sink is not SNAPSHOT_SINK:
                sink(self, old, new)

    def _full_tick(self) -> Status:
        """`execute_tick` of a node with scripted conditions or Groot2 hooks, in BT.CPP's order:
        pre-conditions, pre-hook, `_tick()`, store and report, post-conditions, post-hook."""
        conds = self._conds
        hooks = self._hooks
        s = conds.before(self) if conds is not None else None
        if s is None and hooks is not None:
            s = hooks.before(self)
        if s is None:
            try:
                s = self._tick()
            except BaseException as exc:  # noqa: BLE001 - routed by _tick_error
                s = self._tick_error(exc)
        s = self._decided(s)
        if conds is not None and (s is SUCCESS or s is FAILURE):
            conds.after(self, s)
        if hooks is not None:
            o = hooks.after(self, s)
            if o is not None:
                s = self._decided(o)
        return s

    def _tick(self) -> Status:
        """The node's own rule: this tick's status (see the class docstring)."""
        raise NotImplementedError(f"{type(self).__name__} must implement _tick()")

    def _tick_error(self, exc: BaseException) -> Status:
        """An exception out of `_tick()`: a tick-time error of ours, or anything a plugin's own
        class raised, goes to the tree's error policy (`_fail`); anything else is a bug of ours."""
        if self._contained or isinstance(exc, TICK_ERRORS):
            return self._fail(exc)
        raise exc

    def _halt(self) -> None:
        """Stop whatever the node is doing (the subclass's part of `halt()`)."""

    def _idle_child(self) -> LogicError:
        """BT.CPP's error for a child that returned IDLE (raised by controls and decorators)."""
        return LogicError(f"[{self.path}]: a child must not return IDLE", self.loc)

    def halt(self) -> None:
        """Stop whatever the node is doing and go IDLE (BT.CPP's `halt()`)."""
        self._halt()
        self.set_status(IDLE)

    def halt_node(self) -> None:
        """BT.CPP's `haltNode()`: `halt()` then the `_onHalted` script; reported as RUNNING -> IDLE."""
        try:
            self.halt()
        except BaseException as exc:  # noqa: BLE001
            if not self._contained:
                raise
            self._fail(exc)  # a plugin's own class failed to halt: report it, keep halting
            self.set_status(IDLE)
        if self._on_halted is not None:
            self._on_halted(self)
        if self._last is not IDLE:
            self._note(IDLE)

    def _decided(self, s: Status) -> Status:
        """End a tick with `s` (`execute_tick`'s bookkeeping, for the full path and a Groot2 hook
        that substitutes the result): store it (a SKIPPED node keeps its status), report a change."""
        if s is not SKIPPED and s is not self.status:
            self.set_status(s)
        if s is not self._last:
            self._note(s)
        return s

    def _note(self, s: Status) -> None:
        old = self._last
        self._last = s
        emit = self.ctx.emit
        if emit is not None:
            emit(self, old, s)

    def _fail(self, exc: BaseException) -> Status:
        """A plugin raised: FAILURE (reported once) or, in strict mode, a NodeExecutionError."""
        handler = self.ctx.on_error
        if handler is None:
            raise exc
        return handler(self, exc)

    def iter_nodes(self) -> Iterator["Node"]:
        yield self
        for c in self.children:
            yield from c.iter_nodes()

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.path} {self.status.name}>"


def make_factory(cls: "type[Node]") -> Callable[..., Node]:
    """A function `(name, path, ctx, blackboard, spec, ports, node_id) -> node` doing what
    `cls(..., loc=spec.loc, ...)` does, generated for the class (no `__init__` chain, no argument
    packing); the node's `loc` is read from `spec` (its NodeSpec) only when first asked for.

    Only for classes that keep `Node.__init__` and declare their state in `STATE`; a class with
    its own `__init__` (a user's custom node) gets `cls` itself, called with keywords.
    """
    made = _FACTORIES.get(cls)
    if made is not None:
        return made
    if cls.__init__ is not Node.__init__:
        def made(name: str, path: str, ctx: TreeContext, blackboard: Any, spec: Any, ports: Any, node_id: str,
                 cls: "type[Node]" = cls) -> Node:
            return cls(name, path, ctx, blackboard, spec.loc if spec is not None else None, ports=ports,
                       node_id=node_id)
    else:
        env: dict[str, Any] = {"new": object.__new__, "cls": cls, "IDLE": IDLE}
        lines = ["def made(name, path, ctx, blackboard, spec, ports, node_id):",
                 "    n = new(cls)", "    n.name = name", "    if path is not None:", "        n.path = path",
                 "    n.ctx = ctx",
                 "    n.blackboard = blackboard", "    n._spec = spec", "    n.status = IDLE", "    n._last = IDLE",
                 f"    n.node_id = node_id or {cls.ID!r}", "    if ports:", "        n._ports = ports"]
        for i, (attr, initial) in enumerate(cls.STATE):
            if not attr.isidentifier():
                raise ValueError(f"{cls.__name__}.STATE: {attr!r} is not an attribute name")
            env[f"v{i}"] = initial
            lines.append(f"    n.{attr} = v{i}()" if initial.__class__ is type else f"    n.{attr} = v{i}")
        lines.append("    return n")
        exec("\n".join(lines), env)  # noqa: S102 - generated from the class's own declarations
        made = env["made"]
        _prime_keys(cls)
    _FACTORIES[cls] = made
    return made


_FACTORIES: dict[type, Callable[..., Node]] = {}

#: the attributes the builder gives every built node after making it, in its order
_BUILT_KEYS = ("_up", "_seg", "uid")
#: and those a node with children may get later: its children, its path once read (`_TreePath`), the
#: fast path's installed tick
_INNER_KEYS = ("children", "path", "execute_tick", "_tick", "_fast")


def _prime_keys(cls: "type[Node]") -> None:
    """Give the class's shared instance-dict keys (CPython 3.11+) the attributes a node of it gets
    after it is made, before its nodes are made.

    CPython keeps instance attributes in a compact array indexed by keys shared across the class, and
    after a few dozen instances it stops adding new keys to them: a node that is then given an attribute
    none of the first instances had (`execute_tick` installed by the fast path, a path or segment made
    when a trace first reads it) gets a full dict of its own, and every attribute read in the generated
    ticks of such nodes takes the slower lookup. One throw-away instance that has them, made first,
    keeps every node of the class in the compact form. (Every key primed is a slot in each node's
    array: a leaf gets only the builder's keys, which it is given anyway.)"""
    try:
        dummy = object.__new__(cls)
    except TypeError:  # a class that cannot be made this way: nothing to prime
        return
    names = ["name", "ctx", "blackboard", "_spec", "status", "_last", "_prev", "node_id",
             *(attr for attr, _ in cls.STATE), *_BUILT_KEYS, *(_INNER_KEYS if cls.CHILDREN != (0, 0) else ())]
    for attr in dict.fromkeys(names):
        owner = next((k.__dict__[attr] for k in cls.__mro__ if attr in k.__dict__), None)
        if hasattr(type(owner), "__set__"):  # a property or slot of the class: not an instance key
            continue
        try:
            object.__setattr__(dummy, attr, None)
        except (AttributeError, TypeError):  # a class without an instance dict
            return


class _SpecLoc:
    """`Node.loc` of a built node: its NodeSpec's location, looked up when first read (a
    non-data descriptor: nodes made by `Node.__init__` carry their own `loc`)."""

    def __get__(self, node: "Node | None", owner: type | None = None) -> Any:
        if node is None:
            return self
        spec = node._spec
        loc = spec.loc if spec is not None else None
        node.loc = loc
        return loc


Node.loc = _SpecLoc()  # type: ignore[assignment]


class _TreePath:
    """`Node.path` of a built node: its parent's path, "/" and its own segment, made when read, so
    a tree holds no string per node that grows with its depth.  A node with children keeps its
    path once made (it is the prefix of every path below it); a leaf makes its path on each read.
    A non-data descriptor: a node given a path (`Node.__init__`, a factory call with a path)
    keeps that string."""

    def __get__(self, node: "Node | None", owner: type | None = None) -> Any:
        if node is None:
            return self
        up = node._up
        path = node._seg if up is None else f"{up.path}/{node._seg}"
        if node.children:
            node.path = path
        return path


Node.path = _TreePath()  # type: ignore[assignment]


class _ChildSegment:
    """`Node._seg` of a node the builder made as one of several children without naming it: its
    label among its siblings (`model.child_labels` of its parent's NodeSpec children), made for all
    the siblings at once when the first of them is asked (most paths are never read)."""

    def __get__(self, node: "Node | None", owner: type | None = None) -> Any:
        if node is None:
            return self
        up = node._up
        spec = up._spec if up is not None else None
        if spec is None:
            return ""
        from ..core.model import child_labels
        kids = up.children
        labels = child_labels(spec.children)
        # (the label is returned as found: reading `node.__dict__` would give the node a dict of its
        # own, and every attribute read in its generated tick the slower lookup, see `_prime_keys`)
        seg = ""
        if len(labels) == len(kids):
            for kid, label in zip(kids, labels):
                kid._seg = label
                if kid is node:
                    seg = label
        else:  # asked while the parent's children are being built: this node's label alone
            mine = node._spec
            for c, label in zip(spec.children, labels):
                if c is mine:
                    node._seg = seg = label
                    break
        return seg


Node._seg = _ChildSegment()  # type: ignore[assignment]


class _Pointer:
    """A port whose value is read from the blackboard at tick time (`port="{key}"`)."""

    __slots__ = ("key", "port", "type")

    def __init__(self, key: str, port: str, tp: Any):
        self.key = key
        self.port = port
        self.type = tp

    def read(self, node: Node, default: Any = _MISSING) -> Any:
        value = node.blackboard.get(self.key, _MISSING)
        if value is _MISSING:
            if default is not _MISSING:
                return default
            raise PortReadError(
                f"input port '{self.port}' of node '{node.path}' reads blackboard entry '{self.key}', "
                f"which is not set", node.loc,
                hint=f"set '{self.key}' before this node runs (SetBlackboard, a Script, or an output port)")
        tp = self.type
        if tp is not None and value.__class__ is not tp:
            if value.__class__ is str:
                if tp is not str:
                    try:
                        return convert(value, tp)
                    except ConversionError as exc:
                        raise PortReadError(f"input port '{self.port}' of node '{node.path}': blackboard entry "
                                            f"'{self.key}' = {value!r}: {exc}", node.loc) from None
            elif tp in _NUMBER_TYPES and not isinstance(value, Real):  # a plugin wrote a list where a number goes
                raise PortReadError(f"input port '{self.port}' of node '{node.path}': blackboard entry "
                                    f"'{self.key}' = {value!r} is a {type(value).__name__}, not {tp.__name__}",
                                    node.loc, hint=f"write a {tp.__name__} to '{self.key}'")
        return value

    def bind(self, node: Node) -> Callable[[], Any]:
        """`read(node)` as a function of no arguments, for a port read on every call of a plugin
        (`bt_interp.build`): the entry is resolved once and again only when the tree's blackboards
        change shape (`Blackboard.shape`: an entry created or removed, a remapping added), so a read
        is one lookup; a value that is missing or not of the port's type goes through `read`."""
        bb = node.blackboard
        key, tp, slow = self.key, self.type, self.read
        shape, owner = bb.shape, bb._owner
        resolved = -1
        data: dict[str, Any] = {}
        k = key
        if tp is None:
            def read() -> Any:
                nonlocal resolved, data, k
                if resolved != shape[0]:
                    o, k = owner(key)
                    data, resolved = o._data, shape[0]
                v = data.get(k, _MISSING)
                if v is not _MISSING:
                    return v
                return slow(node)
        else:
            def read() -> Any:
                nonlocal resolved, data, k
                if resolved != shape[0]:
                    o, k = owner(key)
                    data, resolved = o._data, shape[0]
                v = data.get(k, _MISSING)
                if v.__class__ is tp:
                    return v
                return slow(node)
        return read


#: the errors of ours that a node's `_tick()` may raise: the node's FAILURE, or exit 3 in strict mode
#: (`bt_interp.core.errors.TICK_TIME_ERRORS`: every TickError, and a script failing while it runs)
TICK_ERRORS: tuple[type[BaseException], ...] = TICK_TIME_ERRORS


def resolve_port_value(raw: str, info: PortInfo | None, port: str) -> Any:
    """Build-time: a constant (converted to the port type) or a `_Pointer` for `{key}`.

    Raises ConversionError for a constant that does not convert.
    """
    tp = info.type if info is not None else None
    if is_blackboard_pointer(raw):
        key = strip_pointer(raw)
        if key == "=":
            key = port
        return _Pointer(key, port, tp)
    return convert(raw, tp)


def port_defaults(ports: dict[str, PortInfo]) -> dict[str, Any]:
    return {n: p.default for n, p in ports.items() if p.default is not REQUIRED}


# ---------------------------------------------------------------------------------------------
def _reset(children: "list[Node] | tuple[Node, ...]", sink: Callable[[Node, Status, Status], None] | None) -> None:
    """BT.CPP's reset of children: halt a RUNNING one (`halt_node`, which reports it), then IDLE, each
    change kept in `_prev` and told to the tree's status sink (`Node.set_status`, written out: a wide
    node resets hundreds of children a tick)."""
    if sink is None:
        for c in children:
            if c.status is RUNNING:
                c.halt_node()
            c.status = IDLE
        return
    call = sink is not SNAPSHOT_SINK
    for c in children:
        st = c.status
        if st is RUNNING:
            c.halt_node()
            st = c.status
        if st is not IDLE:
            c._prev = st
            c.status = IDLE
            if call:
                sink(c, st, IDLE)


class LeafNode(Node):
    KIND = "Action"
    CHILDREN = (0, 0)


class ControlNode(Node):
    KIND = "Control"
    CHILDREN: tuple[int, int | None] = (1, None)

    def reset_children(self) -> None:
        _reset(self.children, self.ctx.sink)

    def halt_child(self, i: int) -> None:
        _reset((self.children[i],), self.ctx.sink)

    def halt_children(self, first: int = 0) -> None:
        _reset(self.children[first:], self.ctx.sink)

    def _halt(self) -> None:
        self.reset_children()


class DecoratorNode(Node):
    KIND = "Decorator"
    CHILDREN = (1, 1)

    @property
    def child(self) -> Node:
        return self.children[0]

    def reset_child(self) -> None:
        _reset(self.children, self.ctx.sink)

    def execute_tick(self) -> Status:
        """BT.CPP's `DecoratorNode::executeTick`: the node's tick, then a child that completed
        (SUCCESS/FAILURE) is set back to IDLE."""
        s = Node.execute_tick(self)
        c = self.children[0]
        cs = c.status
        if cs is SUCCESS or cs is FAILURE:
            c.set_status(IDLE)
        return s

    def _halt(self) -> None:
        self.reset_child()


__all__ = ["Node", "LeafNode", "ControlNode", "DecoratorNode", "TreeContext", "SNAPSHOT_SINK", "LogicError",
           "PortReadError", "TICK_ERRORS", "resolve_port_value", "port_defaults", "IDLE", "RUNNING", "SUCCESS",
           "FAILURE", "SKIPPED", "Status"]
