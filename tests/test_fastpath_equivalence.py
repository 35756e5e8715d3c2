"""The fast path is `execute_tick`, compiled: on and off give the same run, tick by tick.

Always on (no BT.CPP needed): random trees from both generators of `tests/treegen.py` (plain and
scripted: guarded leaves and controls, post-conditions, script nodes), also in a wide variant
(roots with more children than `fastpath.MAX_CHILDREN`, single-child chains) and one dense in
SubTrees and simple decorators (ticked in place by their parent's generated code). Each tree is ticked
with the fast path on and off; after every tick each node's stored status, the leaf calls, the
trace events and the plugin errors must be the same, and so after the final halt.
"""

from __future__ import annotations

from typing import Any, Callable

import pytest

import bt_interp
from bt_interp import ManualClock
from bt_interp.engine import fastpath

import treegen
from btcpp_oracle import Leaves, make_bt_interp_registry


class _Wide:
    """Mixin for a generator: a wide root (up to 30 children) and, often, single-child chains."""

    def children(self, depth, low=1, high=4):
        variadic = (low, high) == (1, 4)  # a control that takes any number of children
        if depth == 0 and variadic:
            return super().children(depth, fastpath.MAX_CHILDREN + 1, 30)
        if variadic and self.rng.random() < 0.3:
            return super().children(depth, 1, 1)
        return super().children(depth, low, high)


class _Boundaries:
    """Mixin for a generator: many SubTrees and simple decorators (Inverter, ForceSuccess,
    ForceFailure) under the controls, which the fast path ticks in place of their own calls."""

    def node(self, depth):
        if 0 < depth < self.max_depth and self.rng.random() < 0.4:
            if self.rng.random() < 0.5:
                return self.subtree(depth)
            return treegen._Node(self.rng.choice(("Inverter", "ForceSuccess", "ForceFailure")),
                                 children=[self.node(depth + 1)])
        return super().node(depth)


class _BoundariesPlain(_Boundaries, treegen._Generator):
    pass


class _BoundariesScripted(_Boundaries, treegen._ScriptedGenerator):
    pass


class _WidePlain(_Wide, treegen._Generator):
    pass


class _WideScripted(_Wide, treegen._ScriptedGenerator):
    pass


class _WideTwoLevels:
    """Mixin for a generator: nodes with more children than the fast path unrolls
    (`fastpath.MAX_INSTANT_CHILDREN`) at the root and, often, one level below, so trees of more than
    `fastpath.MAX_NESTING_TREE` nodes come too; with `_Boundaries` their children are of every kind
    the loop form ticks in place (`fastpath.LOOP_KINDS`)."""

    def children(self, depth, low=1, high=4):
        variadic = (low, high) == (1, 4)
        if variadic and (depth == 0 or (depth == 1 and self.rng.random() < 0.35)):
            return super().children(depth, fastpath.MAX_INSTANT_CHILDREN + 1, 30 if depth == 0 else 22)
        return super().children(depth, low, high)


class _WideBoundariesPlain(_WideTwoLevels, _Boundaries, treegen._Generator):
    pass


class _WideBoundariesScripted(_WideTwoLevels, _Boundaries, treegen._ScriptedGenerator):
    pass


def _subtree_chain(seed: int) -> treegen.Case:
    """A chain of 30-80 SubTree levels (as `benchmarks/scale_bench.py`'s chain, with every kind of
    child): each level's tree is a control over leaves and the next level, in place or under a simple
    decorator, the level sometimes its only child (a single-child boundary), sometimes among more
    children than the fast path unrolls."""
    gen = treegen._Generator(seed)
    rng = gen.rng
    levels = rng.randint(30, 80)  # at most 3 levels each: within the builder's 256
    controls = treegen.SEQUENCES + ("AsyncSequence", "AsyncFallback")
    out = ['<root BTCPP_format="4" main_tree_to_execute="L0">']
    for i in range(levels):
        shape = rng.random()
        n = 0 if shape < 0.3 else rng.randint(1, 4) if shape < 0.7 else rng.randint(17, 26)
        leaves: list[list[str]] = []
        for _ in range(n):
            lines: list[str] = []
            gen.leaf().render(3, lines)
            leaves.append(lines)
        if i < levels - 1:
            sub = [f'      <SubTree ID="L{i + 1}"/>']
            r = rng.random()
            if r < 0.25:
                deco = rng.choice(("Inverter", "ForceSuccess", "ForceFailure"))
                sub = [f"      <{deco}>", "  " + sub[0], f"      </{deco}>"]
            leaves.insert(rng.randint(0, len(leaves)), sub)
        elif not leaves:
            lines = []
            gen.leaf().render(3, lines)
            leaves.append(lines)
        tag = rng.choice(controls)
        out.append(f'  <BehaviorTree ID="L{i}">')
        out.append(f"    <{tag}>")
        out += [line for lines in leaves for line in lines]
        out.append(f"    </{tag}>")
        out.append("  </BehaviorTree>")
    out.append("</root>")
    return treegen.Case(seed, "\n".join(out) + "\n", treegen.script_of(gen))


_case = treegen.case_of


GENERATORS: dict[str, Callable[[int], treegen.Case]] = {
    "plain": treegen.generate,
    "scripted": treegen.generate_scripted,
    "wide": lambda seed: _case(_WidePlain, seed),
    "wide-scripted": lambda seed: _case(_WideScripted, seed),
    "boundaries": lambda seed: _case(_BoundariesPlain, seed),
    "boundaries-scripted": lambda seed: _case(_BoundariesScripted, seed),
    "wide-boundaries": lambda seed: _case(_WideBoundariesPlain, seed),
    "wide-boundaries-scripted": lambda seed: _case(_WideBoundariesScripted, seed),
    "subtree-chain": _subtree_chain,
}
TICKS = 10


def _load(xml: str, reg: Any, fast: bool) -> Any:
    """The tree with the generated fast path (fast) or with the plain class ticks only."""
    if fast:
        return bt_interp.loads(xml, registry=reg, clock=ManualClock())
    with fastpath.disabled():
        return bt_interp.loads(xml, registry=reg, clock=ManualClock())


def _recorded(tree: Any) -> list[tuple]:
    """Every status change the tree reports, as (path, old, new), from now on."""
    events: list[tuple] = []
    tree.add_listener(lambda e: events.append((e.path, e.old.name, e.new.name)))
    return events


def _run(case: treegen.Case, fast: bool, listened: bool = True) -> list[Any]:
    """The rows of ten ticks and a halt. `listened=False`: no listener, so the fast path runs the code
    that reports no change (`fastpath._unnoted`); the rows' events are then empty."""
    leaves = Leaves(case.script)
    reg = make_bt_interp_registry(leaves)
    tree = _load(case.xml, reg, fast)
    events = _recorded(tree) if listened else []
    rows: list[Any] = []

    def row(label: str) -> None:
        rows.append((label, list(leaves.log), list(events), [(n.path, n.status.name) for n in tree.nodes],
                     sorted((p, r.count) for p, r in tree.plugin_errors.items())))
        leaves.log.clear()
        events.clear()

    for i in range(TICKS):
        try:
            label = tree.tick().name
        except Exception as exc:  # noqa: BLE001 - the same escape on both paths is the expectation
            row(f"tick {i}: {type(exc).__name__}: {exc}")
            return rows
        row(label)
    tree.halt()
    row("halt")
    rows.append(("fast nodes", sum(1 for n in tree.nodes if n._fast) > 0 if fast else None))
    return rows


SEEDS = range(120)
#: fewer for the generators of big trees (a SubTree chain is 100-700 nodes)
FEWER_SEEDS = {"subtree-chain": range(40)}


@pytest.mark.parametrize("kind", sorted(GENERATORS))
def test_fast_path_on_and_off_tick_the_same_on_random_trees(kind, depth):
    make = GENERATORS[kind]
    specialised = 0
    seeds = FEWER_SEEDS.get(kind, SEEDS)
    if depth == "sample":   # every eighth seed in the first step, all of them in the second
        seeds = seeds[::8]
    for seed in seeds:
        case = make(seed)
        fast, slow, unobserved = _run(case, True), _run(case, False), _run(case, True, listened=False)
        if fast[-1] == ("fast nodes", True):
            specialised += 1
        assert fast[:-1] == slow[:-1], f"{kind} {case.describe()}\nfast: {fast}\nslow: {slow}"
        # a tree nothing listens to ticks the same, its code reporting nothing
        unheard = [row[:2] + ([],) + row[3:] if len(row) == 5 else row for row in slow[:-1]]
        assert unobserved[:-1] == unheard, f"{kind} {case.describe()}\nunobserved: {unobserved}\nslow: {slow}"
    # the comparison means something only if the fast path was really used
    assert specialised > len(seeds) // 2, specialised


def _role(node) -> str | None:
    """A node's role in a chain of single-child nodes: "C" a control, "T" a SubTree, "M" a simple
    decorator (the fast path generates a chain in one function, `fastpath._one_child`), else None."""
    if type(node) in fastpath._SHAPES and not node._guarded and len(node.children) == 1:
        return "C"
    k = fastpath._kind(node)
    return k if k in ("T", "M") else None


def _chains(nodes) -> list[list]:
    """The chains of at least two single-child nodes, each headed by a control, top-down."""
    chains, inner = [], set()
    for node in nodes:
        if id(node) in inner or _role(node) != "C":
            continue
        chain = [node]
        while _role(chain[-1].children[0]) is not None:
            chain.append(chain[-1].children[0])
        if len(chain) >= 2:
            chains.append(chain)
            inner.update(id(n) for n in chain[1:])
    return chains


def test_the_random_trees_cover_the_shapes_the_fast_path_treats_specially():
    kinds: set[str] = set()
    loop_kinds: set[str] = set()
    roles: set[str | None] = set()
    wide = chains = guarded_controls = big = deep = 0
    for name, make in GENERATORS.items():
        for seed in FEWER_SEEDS.get(name, SEEDS):
            case = make(seed)
            tree = bt_interp.loads(case.xml, registry=make_bt_interp_registry(Leaves(case.script)),
                                   clock=ManualClock())
            for n in tree.nodes:
                if type(n) in fastpath._SHAPES:
                    kinds.update(fastpath._kind(c) for c in n.children)
                    wide += len(n.children) > fastpath.MAX_CHILDREN
                    guarded_controls += n._guarded
                    if len(n.children) > fastpath.MAX_INSTANT_CHILDREN:  # the loop form
                        loop_kinds.update(fastpath._loop_kind(c) for c in n.children)
            found = _chains(tree.nodes)
            chains += len(found)
            roles.update(_role(n) for chain in found for n in chain)
            big += len(tree.nodes) > fastpath.MAX_NESTING_TREE
            deep += sum(1 for n in tree.nodes if type(n) is bt_interp.nodes.decorators.SubTree) >= 30
    assert kinds == {"L", "N", "P", "G", "S", "F", "Y", "T", "M"}
    assert loop_kinds == set(fastpath.LOOP_KINDS)
    assert roles == {"C", "T", "M"}  # chains of single-child nodes through SubTrees and decorators
    assert wide > 50 and chains > 20 and guarded_controls > 100, (wide, chains, guarded_controls)
    assert big > 30 and deep >= 40, (big, deep)


@pytest.mark.parametrize("end", ['<C0 _skipIf="false"/>', '<C0 _skipIf="true"/>', '<C0 _failureIf="false"/>',
                                 '<C0 _skipIf="false" _failureIf="false"/>', '<SubTree ID="S"/>',
                                 '<Inverter><A0/></Inverter>', '<ForceFailure><C0/></ForceFailure>'])
def test_a_chain_of_single_child_controls_may_end_in_any_child(end):
    # a chain's last child used to be compiled in place whatever it was: one guarded by pure
    # conditions ("P"/"G") raised NameError on the second tick; it is now ticked by its own execute_tick
    xml = (f'<root BTCPP_format="4" main_tree_to_execute="Main"><BehaviorTree ID="Main">'
           f'<Sequence><ReactiveFallback><Fallback>{end}</Fallback></ReactiveFallback></Sequence></BehaviorTree>'
           f'<BehaviorTree ID="S"><Sequence><C0/><A0/></Sequence></BehaviorTree></root>')
    script = treegen.Script(conditions={"C0": ("SUCCESS", "FAILURE", "FAILURE", "SUCCESS")},
                            actions={"A0": ((1, "SUCCESS"), (0, "FAILURE"), (2, "SUCCESS"))})
    case = treegen.Case(0, xml, script)
    fast, slow = _run(case, True), _run(case, False)
    assert fast[-1] == ("fast nodes", True)
    assert not any(label.startswith("tick") for label, *_ in fast[:-1])  # no tick raised
    assert fast[:-1] == slow[:-1]


class _Odd(bt_interp.nodes.Node):
    """A user's class that breaks the tick contract in the ways a parent must still handle exactly:
    it answers IDLE (a LogicError at its parent), stores one status and returns another, and (its
    own `execute_tick`) returns SUCCESS while it stays RUNNING."""

    ID = "Odd"
    KIND = "Action"
    PLAN = ("RUNNING", "IDLE", "STORE_SUCCESS_SKIP", "RUNNING", "SUCCESS_BUT_RUNNING", "FAILURE")

    def _tick(self):
        what = self.PLAN[self.ctx.tick_count % len(self.PLAN)]
        if what == "STORE_SUCCESS_SKIP":
            self.status = bt_interp.Status.SUCCESS
            return bt_interp.Status.SKIPPED
        if what == "SUCCESS_BUT_RUNNING":
            self.status = bt_interp.Status.RUNNING
            return bt_interp.Status.SUCCESS
        return bt_interp.Status[what]

    def execute_tick(self):
        s = bt_interp.nodes.Node.execute_tick(self)
        if s is bt_interp.Status.SUCCESS and self.PLAN[self.ctx.tick_count % len(self.PLAN)] == "SUCCESS_BUT_RUNNING":
            self.status = bt_interp.Status.RUNNING
        return s


@pytest.mark.parametrize("wrap", ["SubTree", "Inverter", "ForceSuccess", "ForceFailure"])
@pytest.mark.parametrize("parent", ["Sequence", "ReactiveSequence", "Fallback", "ReactiveFallback"])
def test_subtrees_and_decorators_in_place_handle_a_child_breaking_the_contract(wrap, parent):
    inner = '<SubTree ID="S"/>' if wrap == "SubTree" else f"<{wrap}><Odd/></{wrap}>"
    xml = (f'<root BTCPP_format="4" main_tree_to_execute="Main"><BehaviorTree ID="Main">'
           f'<{parent}>{inner}<A0/></{parent}></BehaviorTree>'
           f'<BehaviorTree ID="S"><Odd/></BehaviorTree></root>')
    script = treegen.Script(actions={"A0": ((2, "SUCCESS"), (1, "FAILURE"))})

    def run(fast: bool) -> list[Any]:
        leaves = Leaves(script)
        reg = make_bt_interp_registry(leaves)
        reg.register_class(_Odd)
        tree = _load(xml, reg, fast)
        events = _recorded(tree)
        rows = []
        for _ in range(2 * len(_Odd.PLAN)):
            rows.append((tree.tick().name, list(events), [(n.path, n.status.name) for n in tree.nodes]))
            events.clear()
        rows.append(sorted((p, r.count, str(r.error)) for p, r in tree.plugin_errors.items()))
        rows.append(sum(n._fast for n in tree.nodes))
        return rows

    fast, slow = run(True), run(False)
    assert fast[-1] > 0 and slow[-1] == 0
    assert any("must not return IDLE" in err for _, _, err in fast[-2]), fast[-2]
    assert fast[:-1] == slow[:-1]


_CONTROLS = ["Sequence", "ReactiveSequence", "Fallback", "ReactiveFallback", "SequenceWithMemory"]


@pytest.mark.parametrize("tail", ["", "<C3/>"])
@pytest.mark.parametrize("inner", _CONTROLS)
@pytest.mark.parametrize("outer", _CONTROLS)
def test_a_nested_control_skipped_as_a_whole_keeps_its_parents_count(outer, inner, tail):
    # the inner control's body is generated inside the outer's function (its names prefixed): its
    # "every child skipped" must not leak into the outer's, which had a child answer first
    xml = (f'<root BTCPP_format="4" main_tree_to_execute="Main"><BehaviorTree ID="Main">'
           f'<{outer}><C0/><{inner}><C1 _skipIf="true"/><C2 _skipIf="true"/></{inner}>{tail}</{outer}>'
           f'</BehaviorTree></root>')
    script = treegen.Script(conditions={"C0": ("SUCCESS", "FAILURE"), "C1": ("SUCCESS",), "C2": ("FAILURE",),
                                        "C3": ("FAILURE", "FAILURE", "SUCCESS")})
    case = treegen.Case(0, xml, script)
    fast, slow = _run(case, True), _run(case, False)
    assert fast[-1] == ("fast nodes", True)
    assert fast[:-1] == slow[:-1]
    tree = bt_interp.loads(xml, registry=make_bt_interp_registry(Leaves(script)), clock=ManualClock())
    tree.tick()
    tree.tick()
    assert "q1_c0" in fastpath.source_for(tree.root)  # the inner control's first child, in the outer's code


#: what successive starts of the generator action G do: (yields before the end, the end)
_G_PLAN = [(1, True), (0, "raise"), (2, False), (0, "SKIPPED"), (0, None), (1, "raise"), (0, 7), (0, True)]


@pytest.mark.parametrize("parent", _CONTROLS + ["AsyncSequence", "AsyncFallback"])
@pytest.mark.parametrize("where", ["first", "last", "nested"])
def test_a_generator_action_ticked_in_place_starts_resumes_ends_and_fails_as_its_own_tick(parent, where):
    # the generated code enters and resumes the generator itself (GeneratorAction._tick in place):
    # results, raised errors (contained: FAILURE, reported once) and bad results must be the same
    def run(fast: bool) -> list[Any]:
        starts = iter(range(10_000))

        def g_action():
            n, end = _G_PLAN[next(starts) % len(_G_PLAN)]
            for _ in range(n):
                yield
            if end == "raise":
                raise RuntimeError("boom")
            return bt_interp.Status.SKIPPED if end == "SKIPPED" else end

        script = treegen.Script(conditions={"C0": ("SUCCESS", "FAILURE", "FAILURE")})
        reg = make_bt_interp_registry(Leaves(script))
        reg.register_action("G", g_action)
        kids = "<G/><C0/>" if where == "first" else "<C0/><G/>"
        body = f"<{parent}>{kids}</{parent}>"
        if where == "nested":
            body = f"<ReactiveFallback><{parent}>{kids}</{parent}><AlwaysSuccess/></ReactiveFallback>"
        xml = f'<root BTCPP_format="4"><BehaviorTree ID="Main">{body}</BehaviorTree></root>'
        tree = _load(xml, reg, fast)
        events = _recorded(tree)
        rows: list[Any] = []
        for _ in range(24):
            rows.append((tree.tick().name, list(events), [(n.path, n.status.name) for n in tree.nodes]))
            events.clear()
        tree.halt()
        rows.append(sorted((p, r.count, str(r.error)) for p, r in tree.plugin_errors.items()))
        rows.append(sum(n._fast for n in tree.nodes))
        return rows

    fast, slow = run(True), run(False)
    assert fast[-1] > 0 and slow[-1] == 0
    (path, count, first), = fast[-2]  # it raises, returns None and 7 in each round of the plan
    assert path.endswith("/G") and "boom" in first and count >= 2, fast[-2]
    assert fast[:-1] == slow[:-1]


# -- plugin results of every odd kind ---------------------------------------------------------------
class _RaisingHash:
    def __hash__(self):
        raise ValueError("no hash for you")


class _RaisingEq:
    """Hashes as SUCCESS does, so a dict lookup must compare it, and its comparison raises."""

    def __hash__(self):
        return hash(bt_interp.Status.SUCCESS)

    def __eq__(self, other):
        raise RuntimeError("no comparison either")


class _RaisingBool:
    def __bool__(self):
        raise RuntimeError("neither true nor false")

    def __len__(self):
        raise RuntimeError("no length")


class _RaisingRepr:
    def __repr__(self):
        raise RuntimeError("unprintable")


class _RaisingEverything(_RaisingHash, _RaisingBool, _RaisingRepr):
    def __eq__(self, other):
        raise RuntimeError("no comparison")

    __hash__ = _RaisingHash.__hash__


def _odd_results() -> list[Any]:
    return [_RaisingHash(), _RaisingEq(), _RaisingBool(), _RaisingRepr(), _RaisingEverything(),
            10 ** 5000, -(10 ** 4301), 1, 0, 1.0, "SUCCESS", None, [], {}, bt_interp.Status.RUNNING,
            bt_interp.Status.IDLE, bt_interp.Status.SKIPPED, float("nan"), b"\xff"]


#: made once: both runs of a tree see the same objects (their reprs name their addresses)
_ODD = _odd_results()
_ODD_CONTROLS = _CONTROLS + ["AsyncSequence", "AsyncFallback"]


def _odd_registry(log: list) -> Any:
    """O0..O3: conditions, B0..B1: plain function actions, returning True/False/SUCCESS and odd
    objects in turn (a different odd kind each time); G0: a generator action that returns odd objects;
    H0: one that runs, and raises when it is closed (halted)."""
    odd = _ODD
    calls = iter(range(10 ** 6))

    def make(name: str, offset: int):
        def fn():
            i = next(calls)
            log.append((name, "call"))
            k = (i + offset) % 4
            if k == 0:
                return True
            if k == 1:
                return bt_interp.Status.FAILURE
            if k == 2:
                return False
            return odd[(i // 4 + offset) % len(odd)]
        return fn

    def g0():
        i = next(calls)
        log.append(("G0", "start"))
        yield
        return odd[i % len(odd)] if i % 3 else bt_interp.Status.SUCCESS

    def h0():
        log.append(("H0", "start"))
        try:
            while True:
                yield
        finally:
            log.append(("H0", "close"))
            raise RuntimeError("cleanup failed")  # noqa: B012 - the case under test

    reg = bt_interp.Registry()
    for j in range(4):
        reg.register_condition(f"O{j}", make(f"O{j}", j))
    for j in range(2):
        reg.register_action(f"B{j}", make(f"B{j}", j + 1))
    reg.register_action("G0", g0)
    reg.register_action("H0", h0)
    return reg


def _odd_trees() -> list[tuple[str, str]]:
    leaves = ["<O0/>", "<O1/>", "<B0/>", "<O2/>", "<G0/>", "<B1/>", "<O3/>", "<H0/>"]
    trees = []
    for i, parent in enumerate(_ODD_CONTROLS):
        kids = leaves[i % 3:] + leaves[:i % 3]
        flat = f"<{parent}>{''.join(kids)}</{parent}>"
        trees.append((f"{parent}", flat))
        only = "".join(k for k in kids if k[1] in "OB")  # instant children only
        trees.append((f"{parent} instant", f"<{parent}>{only}</{parent}>"))
        wide = "".join(kids * 3)  # more children than are unrolled: the loop form
        trees.append((f"{parent} wide", f"<{parent}>{wide}</{parent}>"))
        trees.append((f"{parent} guarded", f"<{parent}>" + "".join(k.replace("/>", ' _skipIf="false"/>')
                                                                    for k in kids) + f"</{parent}>"))
        trees.append((f"{parent} nested", f"<ReactiveFallback><{parent}>{only}</{parent}>"
                                          f"<Inverter><Sequence>{''.join(kids[:3])}</Sequence></Inverter>"
                                          f"<SubTree ID=\"S\"/></ReactiveFallback>"))
        trees.append((f"{parent} chain", f"<{parent}><ForceFailure><Fallback><SubTree ID=\"S\"/></Fallback>"
                                         f"</ForceFailure></{parent}>"))
    return trees


def _odd_run(body: str, fast: bool) -> list[Any]:
    xml = (f'<root BTCPP_format="4" main_tree_to_execute="Main"><BehaviorTree ID="Main">{body}</BehaviorTree>'
           f'<BehaviorTree ID="S"><ReactiveSequence><O1/><B0/><O2/></ReactiveSequence></BehaviorTree></root>')
    log: list = []
    reg = _odd_registry(log)
    tree = _load(xml, reg, fast)
    events = _recorded(tree)
    rows: list[Any] = []

    def row(label: str) -> None:
        rows.append((label, list(log), list(events), [(n.path, n.status.name) for n in tree.nodes],
                     sorted((p, r.count, str(r.error)) for p, r in tree.plugin_errors.items())))
        log.clear()
        events.clear()

    for i in range(TICKS + 6):
        try:
            label = tree.tick().name
        except Exception as exc:  # noqa: BLE001 - recorded: neither path may raise (asserted below)
            row(f"tick {i}: {type(exc).__name__}")
            return rows
        row(label)
    tree.halt()
    row("halt")
    rows.append(("fast nodes", sum(1 for n in tree.nodes if n._fast) > 0 if fast else None))
    return rows


@pytest.mark.parametrize("name,body", _odd_trees(), ids=[name for name, _ in _odd_trees()])
def test_plugin_results_of_every_odd_kind_are_the_same_plugin_error_on_every_tick(name, body):
    # an object whose __hash__, __eq__, __bool__ or __repr__ raises, an int too long to print, a
    # generator whose cleanup raises: each is the plugin's error at its node (FAILURE, reported once,
    # the run goes on), on tick 1 as on every later tick and with the fast path on or off
    fast, slow = _odd_run(body, True), _odd_run(body, False)
    for rows in (fast, slow):
        raised = [r[0] for r in rows if r[0].startswith("tick")]
        assert not raised, (name, raised, rows[-2][-1] if len(rows) > 1 else rows)
    assert fast[-1] == ("fast nodes", True)
    assert fast[:-1] == slow[:-1], name
    errors = fast[-2][-1]
    assert errors and all(isinstance(msg, str) and msg for _, _, msg in errors), errors
    assert all(len(msg) < 2000 for _, _, msg in errors), [len(m) for _, _, m in errors]


@pytest.mark.parametrize("result,shown", [
    (10 ** 5000, "<a int that cannot be shown: its repr raised ValueError>"),
    (_RaisingRepr(), "<a _RaisingRepr that cannot be shown: its repr raised RuntimeError>"),
    ("x" * 300, repr("x" * 300)[:200] + "... (302 characters)"),
    (_RaisingHash(), None),
], ids=["huge-int", "raising-repr", "long-text", "raising-hash"])
def test_an_odd_result_is_named_in_its_message_without_raising(result, shown):
    reg = bt_interp.Registry()
    reg.register_condition("Odd", lambda: result)
    xml = '<root BTCPP_format="4"><BehaviorTree ID="M"><Sequence><Odd/><AlwaysSuccess/></Sequence></BehaviorTree></root>'
    for fast in (True, False):
        tree = _load(xml, reg, fast)
        assert [tree.tick() for _ in range(3)] == [bt_interp.Status.FAILURE] * 3
        (rec,) = tree.plugin_errors.values()
        assert rec.count == 3
        msg = rec.error.message
        assert msg.startswith("node 'M/Odd' returned ") and msg.endswith(
            "; a condition must return a bool or Status.SUCCESS/FAILURE"), msg
        if shown is not None:
            assert msg == f"node 'M/Odd' returned {shown}; a condition must return a bool or Status.SUCCESS/FAILURE"
