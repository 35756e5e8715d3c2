"""The Groot2 publisher as a snapshot observer (issue 26, item 2's speed): the STATUS buffer is made
when asked from each node's stored status and `Node._prev`, not written by a call per change.

Each test runs the same scripted tree twice, in one process: tree A served by a `Publisher`, tree B
watched by a listener of every stored-status change that keeps the buffer as BT.CPP's Groot2Publisher
keeps it (10 + previous status on a reset to IDLE, 0 until a node changes). The two buffers must be
equal after every tick, with the fast path on and off. (tests/test_groot_diff.py compares the
publisher with BT.CPP's own.)"""

from __future__ import annotations

import random
import struct
import threading
from typing import Any

import pytest

pytest.importorskip("zmq")
pytest.importorskip("msgpack")

from grootclient import Client, free_port_pair, wait_for  # noqa: E402

from bt_interp import ManualClock, Registry, Status, loads
from bt_interp.engine import fastpath, watch  # noqa: E402
from bt_interp.groot import Publisher  # noqa: E402
from bt_interp.groot import protocol as P  # noqa: E402
from bt_interp.nodes.base import SNAPSHOT_SINK  # noqa: E402

XML = """<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <ReactiveSequence name="top">
      <Check name="a"/>
      <Fallback name="fb">
        <Check name="b"/>
        <Check name="c"/>
        <Work name="w1"/>
      </Fallback>
      <Sequence name="seq">
        <Inverter><Check name="d"/></Inverter>
        <Check name="e" _skipIf="skip_e"/>
        <Fallback name="instant">
          <Check name="g"/>
          <Check name="h"/>
          <AlwaysFailure/>
        </Fallback>
        <SubTree ID="Sub"/>
      </Sequence>
    </ReactiveSequence>
  </BehaviorTree>
  <BehaviorTree ID="Sub">
    <ReactiveFallback name="rf">
      <Check name="f"/>
      <Work name="w2"/>
    </ReactiveFallback>
  </BehaviorTree>
</root>"""

CHECKS = "abcdefgh"


class Script:
    """The leaves' results, the same for trees A and B: `results[name]` for a Check, and for a Work the
    number of ticks it runs before it succeeds (`runs[name]`)."""

    def __init__(self) -> None:
        self.results: dict[str, bool] = {n: True for n in CHECKS}
        self.runs: dict[str, int] = {"w1": 2, "w2": 1}
        self.skip_e = False

    def randomise(self, rng: random.Random) -> None:
        for n in CHECKS:
            self.results[n] = rng.random() < 0.6
        for n in self.runs:
            self.runs[n] = rng.randrange(0, 3)
        self.skip_e = rng.random() < 0.2


def make_tree(script: Script, pause: Any = None) -> Any:
    """The tree of `XML` over `script`; `pause(node)`, when given, is called before each Check."""
    reg = Registry()

    @reg.condition("Check")
    def check(node) -> bool:
        if pause is not None:
            pause(node)
        return script.results[node.name]

    @reg.action("Work")
    def work(node):
        for _ in range(script.runs[node.name]):
            yield
        return True

    tree = loads(XML, registry=reg, clock=ManualClock())
    tree.blackboard["skip_e"] = False
    return tree


def tick(tree: Any, script: Script) -> None:
    if tree.blackboard["skip_e"] != script.skip_e:
        tree.blackboard["skip_e"] = script.skip_e
    tree.tick()


class Reference:
    """BT.CPP's Groot2Publisher buffer, kept by a listener of every stored-status change of `tree`
    (uid -> status byte, 0 until the node changes); and the transitions, while recording."""

    def __init__(self, tree: Any) -> None:
        self.tree = tree
        self.byte = {n.uid: 0 for n in tree.nodes}
        self.recording = False
        self.transitions: list[tuple[int, int]] = []
        watch.add(tree, self.change, raw=True)

    def change(self, node: Any, old: Status, new: Status) -> None:
        self.byte[node.uid] = P.status_byte(old, new)
        if self.recording:
            self.transitions.append((node.uid, P.STATUS_CODE[new]))


def request(pub: Publisher, kind: int, payload: bytes | None = None) -> list[bytes]:
    parts = [P.request_header(kind, 7)] + ([payload] if payload is not None else [])
    reply = pub.handle(parts)
    assert reply[0] != b"error", reply
    return reply


def buffer_of(pub: Publisher) -> dict[int, int]:
    """uid -> status byte, from the STATUS reply (checked to be uid, byte triples in the tree's order)."""
    data = request(pub, P.STATUS)[1]
    out = {}
    for i in range(0, len(data), 3):
        uid, byte = struct.unpack_from("<HB", data, i)
        out[uid] = byte
    assert len(out) * 3 == len(data)
    return out


@pytest.fixture
def publish():
    made: list[Publisher] = []

    def make(tree: Any) -> Publisher:
        pub = Publisher(tree, free_port_pair())
        made.append(pub)
        return pub

    yield make
    for pub in made:
        pub.close()


def by_name(tree: Any, name: str) -> Any:
    (node,) = [n for n in tree.nodes if n.name == name]
    return node


@pytest.mark.parametrize("fast", [True, False], ids=["fast", "plain"])
def test_snapshot_buffer_equals_a_listener_of_every_change(publish, fast: bool) -> None:
    rng = random.Random(26)
    script = Script()
    if fast:
        a, b = make_tree(script), make_tree(script)
    else:
        with fastpath.disabled():
            a, b = make_tree(script), make_tree(script)
    pub = publish(a)
    ref = Reference(b)
    assert pub.mode == "snapshot"
    assert buffer_of(pub) == ref.byte  # nothing ticked: every node 0
    seen: set[int] = set()
    for i in range(400):
        script.randomise(rng)
        tick(a, script)
        tick(b, script)
        assert buffer_of(pub) == ref.byte, f"tick {i + 1}"
        seen.update(ref.byte.values())
    assert a.ctx.sink is SNAPSHOT_SINK  # no call per change: the compiled form keeps `_prev` inline
    assert pub.mode == "snapshot"
    if fast:
        assert any(n._fast for n in a.nodes)
        names = {name for name, _, _ in fastpath.compiled_sources(a.nodes)}
        assert names and all(name.endswith(", snapshot>") for name in names), names
    assert seen == {0, 1, 2, 3, 11, 12, 13}  # the script reached every kind of entry


def test_fast_path_on_and_off_give_the_same_buffers(publish) -> None:
    rng = random.Random(7)
    script = Script()
    fast = make_tree(script)
    with fastpath.disabled():
        plain = make_tree(script)
    pubs = publish(fast), publish(plain)
    for i in range(300):
        script.randomise(rng)
        tick(fast, script)
        tick(plain, script)
        assert buffer_of(pubs[0]) == buffer_of(pubs[1]), f"tick {i + 1}"


@pytest.mark.parametrize("fast", [True, False], ids=["fast", "plain"])
def test_running_then_halted_within_one_poll_shows_10_plus_running(publish, fast: bool) -> None:
    script = Script()
    script.results.update(a=True, b=False, c=False)
    script.runs["w1"] = 5
    if fast:
        tree = make_tree(script)
    else:
        with fastpath.disabled():
            tree = make_tree(script)
    pub = publish(tree)
    w1, fb, top = by_name(tree, "w1"), by_name(tree, "fb"), by_name(tree, "top")
    for _ in range(3):  # specialised before the second tick: the compiled form runs too
        tick(tree, script)
    buf = buffer_of(pub)
    assert (buf[w1.uid], buf[fb.uid], buf[top.uid]) == (1, 1, 1)  # RUNNING
    b = by_name(tree, "b")
    assert buf[b.uid] == 3  # FAILURE: the Fallback resumes at its RUNNING action, b is not reset
    assert buf[by_name(tree, "a").uid] == 12  # IDLE, was SUCCESS (the ReactiveSequence reset it)
    # one tick, no poll: `a` fails, the ReactiveSequence halts the Fallback and its RUNNING action
    script.results["a"] = False
    tick(tree, script)
    buf = buffer_of(pub)
    assert buf[w1.uid] == 11 and buf[fb.uid] == 11  # IDLE, was RUNNING
    assert buf[b.uid] == 13  # IDLE, was FAILURE (the halted Fallback reset it)
    assert buf[by_name(tree, "a").uid] == 13 and buf[top.uid] == 13  # IDLE, was FAILURE (the root too)


@pytest.mark.parametrize("fast", [True, False], ids=["fast", "plain"])
def test_a_node_never_ticked_shows_idle(publish, fast: bool) -> None:
    script = Script()
    script.results["a"] = False
    if fast:
        tree = make_tree(script)
    else:
        with fastpath.disabled():
            tree = make_tree(script)
    pub = publish(tree)
    for _ in range(5):
        tick(tree, script)
    buf = buffer_of(pub)
    reached = {by_name(tree, "top").uid, by_name(tree, "a").uid}
    assert {uid: byte for uid, byte in buf.items() if uid in reached} == {uid: 13 for uid in reached}
    assert all(byte == 0 for uid, byte in buf.items() if uid not in reached)


def test_recording_started_mid_run_loses_no_transition(publish) -> None:
    rng = random.Random(3)
    script = Script()
    a, b = make_tree(script), make_tree(script)
    pub = publish(a)
    ref = Reference(b)
    for _ in range(40):  # snapshot mode, compiled form
        script.randomise(rng)
        tick(a, script)
        tick(b, script)
    assert pub.mode == "snapshot"
    assert request(pub, P.TOGGLE_RECORDING, b"start")[1].isdigit()
    ref.recording = True
    assert pub.mode == "listener"
    for round_ in range(3):
        for _ in range(30):
            script.randomise(rng)
            tick(a, script)
            tick(b, script)
            assert buffer_of(pub) == ref.byte
        got = P.unpack_transitions(request(pub, P.GET_TRANSITIONS)[1])
        assert [(uid, code) for _, uid, code in got] == ref.transitions, f"round {round_}"
        assert len(ref.transitions) > 100
        ref.transitions.clear()
    request(pub, P.TOGGLE_RECORDING, b"stop")
    ref.recording = False
    assert pub.mode == "snapshot" and a.ctx.sink is SNAPSHOT_SINK
    for _ in range(30):
        script.randomise(rng)
        tick(a, script)
        tick(b, script)
        assert buffer_of(pub) == ref.byte
    assert P.unpack_transitions(request(pub, P.GET_TRANSITIONS)[1]) == []


@pytest.mark.parametrize("fast", [True, False], ids=["fast", "plain"])
def test_attached_mid_run_shows_0_until_each_node_changes(publish, fast: bool) -> None:
    # BT.CPP's buffer starts all IDLE (0) and changes with each status change after the publisher
    # came: a node RUNNING (or reset while watched before) when it comes shows 0 until it changes
    rng = random.Random(11)
    script = Script()
    script.results.update(a=True, b=False, c=False)
    script.runs["w1"] = 50
    if fast:
        a, b = make_tree(script), make_tree(script)
    else:
        with fastpath.disabled():
            a, b = make_tree(script), make_tree(script)
    earlier = Publisher(a, free_port_pair())  # watched before: `_prev` set on reset nodes
    for _ in range(4):
        tick(a, script)
        tick(b, script)
    earlier.close()
    pub = publish(a)
    ref = Reference(b)
    assert pub.mode == "listener"  # until the nodes it shows as 0 have changed
    assert set(buffer_of(pub).values()) == {0}
    for _ in range(3):
        tick(a, script)
        tick(b, script)
        assert buffer_of(pub) == ref.byte
    script.runs["w1"] = 1
    for _ in range(200):
        tick(a, script)
        tick(b, script)
        assert buffer_of(pub) == ref.byte
        script.randomise(rng)
    assert pub.mode == "snapshot"  # every node changed: the buffer is the snapshot's from now on
    for _ in range(50):
        script.randomise(rng)
        tick(a, script)
        tick(b, script)
        assert buffer_of(pub) == ref.byte


def test_a_tree_with_an_unset_blackboard_keeps_a_listener(publish) -> None:
    # the blackboard dumps show the entry an UnsetBlackboard removed: that needs its SUCCESS as it happens
    xml = """<root BTCPP_format="4"><BehaviorTree ID="Main">
      <Sequence><SetBlackboard value="1" output_key="k"/><UnsetBlackboard key="k"/></Sequence>
    </BehaviorTree></root>"""
    tree = loads(xml, clock=ManualClock())
    pub = publish(tree)
    assert pub.mode == "listener"
    tree.tick()
    tree.tick()
    assert set(buffer_of(pub).values()) == {12}


def test_closing_the_publisher_leaves_the_tree_unwatched(publish) -> None:
    tree = make_tree(Script())
    pub = publish(tree)
    tree.tick()
    tree.tick()
    assert tree.ctx.sink is SNAPSHOT_SINK
    pub.close()
    assert tree.ctx.sink is None and not watch.watching(tree)
    tree.tick()
    assert not any(name.endswith("snapshot>") for name, _, _ in fastpath.compiled_sources(tree.nodes))


def test_recording_requested_mid_tick_starts_at_the_next_tick(publish) -> None:
    # Groot2 asks while a tick runs the compiled code made for the snapshot (which calls nothing): the
    # recording starts when the listener's code is installed, before the next tick, and the reply
    # waits for it, so the recording has every transition from its start on and none of the tick
    # under way (whose halts, done by the classes' code, would be told to the listener at once)
    k = 12
    states = []
    rng = random.Random(5)
    for i in range(60):
        st = Script()
        if i < k:
            st.results.update(a=True, b=False, c=False)
            st.runs["w1"] = 50
        elif i == k:
            st.results.update(a=False)  # halts the Fallback and its RUNNING action
        else:
            st.randomise(rng)
        states.append(st)
    script_a, script_b = Script(), Script()
    reached, gate = threading.Event(), threading.Event()

    def pause(node) -> None:
        if node.name == "a" and node.ctx.tick_count == k + 1:
            reached.set()
            assert gate.wait(10)

    a, b = make_tree(script_a, pause), make_tree(script_b)
    pub = publish(a)
    ref = Reference(b)

    def run() -> None:
        for st in states:
            script_a.__dict__.update(st.__dict__)
            tick(a, script_a)

    worker = threading.Thread(target=run)
    worker.start()
    with Client(pub.port) as client:
        assert reached.wait(10)
        assert pub.mode == "snapshot"
        client.req.send_multipart([P.request_header(P.TOGGLE_RECORDING, 1), b"start"])
        wait_for(lambda: pub.mode == "listener" and a._watch.on_install)
        gate.set()
        reply = client.req.recv_multipart()
        assert reply[1].isdigit()
        worker.join(10)
        assert not worker.is_alive()
        got = P.unpack_transitions(client.request("t")[1])
    for i, st in enumerate(states):
        ref.recording = i > k
        script_b.__dict__.update(st.__dict__)
        tick(b, script_b)
    assert len(ref.transitions) > 100
    assert [(uid, code) for _, uid, code in got] == ref.transitions
