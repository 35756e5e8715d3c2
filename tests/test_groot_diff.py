"""Differential tests of the Groot2 protocol and the .btlog format: bt_interp against BT.CPP 4.8.2's
own `Groot2Publisher` and `FileLogger2` (behaviortreepy), on the random trees of tests/treegen.py.

Both engines build the same XML with the same scripted leaves (btcpp_oracle); each gets a
publisher on a loopback port pair chosen free now and a plain pyzmq client (what Groot2 sends):

- FULLTREE: equal after normalising attribute order and the order of ports in a node model
  (BT.CPP takes both from hash maps);
- STATUS: the buffers are byte-equal after every tick and after the final halt;
- BLACKBOARD: every subtree's dump decodes to equal values after every tick;
- TOGGLE_RECORDING / GET_TRANSITIONS: the same (uid, status) sequence over the run;
- .btlog: the same header and tree XML (normalised as FULLTREE) and the same (uid, status)
  transitions; only timestamps differ;
- error replies: equal for bad headers and incomplete requests;
- a REPLACE hook on one node: the same statuses, STATUS buffers and leaf calls tick by tick.

Runs whose tick raises (a script error) are left out: where an exception leaves the statuses is
not part of the protocol. Reproduce one case: `python tests/treegen.py SEED`.
"""

from __future__ import annotations

import gc
import os

import pytest

bt = pytest.importorskip("behaviortreepy")
pytest.importorskip("zmq")
msgpack = pytest.importorskip("msgpack")
if not getattr(bt, "GROOT2_AVAILABLE", False):  # pragma: no cover - depends on the wheel
    pytest.skip("behaviortreepy was built without Groot2", allow_module_level=True)

import btcpp_oracle as O  # noqa: E402
from grootclient import Client, free_port_pair, hook_json, normalise_tree_xml, wait_for  # noqa: E402
from treegen import generate, generate_scripted  # noqa: E402

from bt_interp import ManualClock, loads  # noqa: E402
from bt_interp.core.errors import BTError  # noqa: E402
from bt_interp.groot import FileLogger2, Publisher, read_btlog, tree_info  # noqa: E402

TICKS = 8
SEEDS = range(int(os.environ.get("BT_GROOT_SEEDS", "40")))


class Side:
    """One engine's run: what its publisher and logger gave."""

    def __init__(self) -> None:
        self.fulltree = ""
        self.statuses: list[tuple[str, bytes]] = []
        self.blackboards: list[dict] = []
        self.transitions: list[tuple[int, int]] = []
        self.raised = False


def _drive(side: Side, tick, halt, client: Client, names: str) -> None:
    side.fulltree = client.fulltree()
    assert client.request("r", "start")[1].isdigit()
    for _ in range(TICKS):
        try:
            s = tick()
        except Exception:  # noqa: BLE001 - a script error: this case is not compared
            side.raised = True
            return
        side.statuses.append((s, client.status()))
        side.blackboards.append(msgpack.unpackb(client.request("B", names)[1]))
    halt()
    side.statuses.append(("halt", client.status()))
    client.request("r", "stop")
    side.transitions = [(uid, st) for _t, uid, st in _transitions(client.request("t")[1])]


def _transitions(data: bytes) -> list[tuple[int, int, int]]:
    return [(int.from_bytes(data[i:i + 6], "little"), data[i + 6] | data[i + 7] << 8, data[i + 8])
            for i in range(0, len(data), 9)]


def run_both(xml: str, script: O.Script, tmp_path) -> tuple[Side, Side] | None:
    reg = O.make_bt_interp_registry(O.Leaves(script))
    try:
        ours_tree = loads(xml, registry=reg, clock=ManualClock(), strict=True)
    except BTError:
        return None
    factory = bt.BehaviorTreeFactory()
    O._register_btcpp(factory, O.Leaves(script))
    try:
        theirs_tree = factory.create_tree_from_text(xml)
    except Exception:  # noqa: BLE001 - rejected by BT.CPP: not a protocol case
        return None
    names = ";".join([s.key for s in tree_info(ours_tree).subtrees] + ["NoSuchTree"])

    ours, theirs = Side(), Side()
    port = free_port_pair()
    pub = Publisher(ours_tree, port)
    log = FileLogger2(ours_tree, str(tmp_path / "ours.btlog"))
    try:
        with Client(port) as c:
            _drive(ours, lambda: ours_tree.tick().name, ours_tree.halt, c, names)
    finally:
        pub.close()
        log.close()

    port = free_port_pair()
    cpub = bt.Groot2Publisher(theirs_tree, port)
    clog = bt.FileLogger(theirs_tree, str(tmp_path / "theirs.btlog"))
    try:
        with Client(port) as c:
            _drive(theirs, lambda: theirs_tree.tick_exactly_once().name, theirs_tree.halt_tree, c, names)
        if not (ours.raised or theirs.raised):
            # BT.CPP's logger writes from a thread: wait (bounded) for the file to hold as much as ours
            size = os.path.getsize(tmp_path / "ours.btlog")
            wait_for(lambda: os.path.getsize(tmp_path / "theirs.btlog") >= size, timeout=10)
    finally:
        del clog, cpub
        gc.collect()
    if ours.raised or theirs.raised:
        return None
    return ours, theirs


def _compare(title: str, xml: str, pair, tmp_path) -> None:
    if pair is None:
        return
    ours, theirs = pair
    ctx = f"{title}\n{xml}"
    assert normalise_tree_xml(ours.fulltree) == normalise_tree_xml(theirs.fulltree), ctx
    for i, ((s1, b1), (s2, b2)) in enumerate(zip(ours.statuses, theirs.statuses)):
        assert (s1, b1.hex()) == (s2, b2.hex()), f"{ctx}\nSTATUS after step {i + 1}"
    assert len(ours.statuses) == len(theirs.statuses)
    assert ours.blackboards == theirs.blackboards, ctx
    assert ours.transitions == theirs.transitions, ctx
    a, b = read_btlog(str(tmp_path / "ours.btlog")), read_btlog(str(tmp_path / "theirs.btlog"))
    assert normalise_tree_xml(a.xml) == normalise_tree_xml(b.xml), ctx
    assert len(a.xml) == len(b.xml)
    assert [(u, s) for _t, u, s in a.transitions] == [(u, s) for _t, u, s in b.transitions], ctx
    assert (a.trailing, b.trailing) == (0, 0)


@pytest.mark.parametrize("seed", SEEDS)
def test_random_tree_protocol_and_btlog(seed: int, tmp_path) -> None:
    case = generate(seed)
    _compare(f"seed {seed} (python tests/treegen.py {seed})", case.xml, run_both(case.xml, case.script, tmp_path),
             tmp_path)


@pytest.mark.parametrize("seed", SEEDS)
def test_random_scripted_tree_protocol_and_btlog(seed: int, tmp_path) -> None:
    case = generate_scripted(seed)
    _compare(f"scripted seed {seed}", case.xml, run_both(case.xml, case.script, tmp_path), tmp_path)


def test_enough_random_cases_are_compared(tmp_path) -> None:
    # the skips (rejected trees, script errors) must not hollow the campaign out
    compared = sum(run_both(generate(s).xml, generate(s).script, tmp_path) is not None for s in range(8))
    assert compared >= 6


SUBTREES = """<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence name="top">
      <Script code="x := 3; s := 'hi'; d := 1.5; b := true"/>
      <Parallel><AlwaysSuccess _successIf="x==3" _post="y:=1"/><RunOnce><AlwaysSuccess/></RunOnce></Parallel>
      <SubTree ID="Sub" inner="{x}" other="lit"/>
      <SubTree ID="Sub2" name="named" _autoremap="true"/>
      <SetBlackboard output_key="z" value="42"/>
      <RetryUntilSuccessful num_attempts="{n}"><AlwaysSuccess/></RetryUntilSuccessful>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Sub">
    <Sequence><Script code="inner := inner + 1; loc := 'a'"/><SubTree ID="Inner"/></Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Sub2"><Script code="w := x"/></BehaviorTree>
  <BehaviorTree ID="Inner"><AlwaysSuccess/></BehaviorTree>
</root>"""


def test_subtrees_paths_uids_and_blackboards(tmp_path) -> None:
    # nested and named SubTrees, literal and {key} remappings, autoremap, an entry a port declares
    xml = SUBTREES.replace('num_attempts="{n}"', 'num_attempts="2"')
    pair = run_both(xml, O.Script(), tmp_path)
    assert pair is not None
    _compare("subtrees", xml, pair, tmp_path)
    ours, _ = pair
    assert ours.blackboards[0]["Sub::7"] == {"loc": "a", "other": "lit"}
    assert ours.blackboards[0]["Main"]["x"] == 4
    assert 'BehaviorTree ID="Inner" _fullpath="Sub::7/Inner::10"' in ours.fulltree


def test_error_replies_equal(tmp_path) -> None:
    xml = SUBTREES.replace('num_attempts="{n}"', 'num_attempts="2"')
    ours_tree = loads(xml, clock=ManualClock())
    theirs_tree = bt.BehaviorTreeFactory().create_tree_from_text(xml)
    requests = [
        [b""], [b"\x02S"], [b"\x02S\x00\x00\x00\x00\x00"],          # wrong header sizes
        [b"\x02Z\x01\x00\x00\x00"],                                  # unknown request
        [b"\x02B\x02\x00\x00\x00"], [b"\x02I\x03\x00\x00\x00"],      # a payload part missing
        [b"\x02U\x04\x00\x00\x00"], [b"\x02R\x05\x00\x00\x00"], [b"\x02r\x06\x00\x00\x00"],
        [b"\x02R\x07\x00\x00\x00", hook_json(3).encode()],          # no such hook
        [b"\x02U\x08\x00\x00\x00", b'{"uid": 3, "desired_status": "SUCCESS", "position": 0, '
                                   b'"remove_when_done": false}'],
        [b"\x02I\x09\x00\x00\x00", hook_json(2, mode=1, desired="FAILURE").encode()],
        [b"\x02D\x0a\x00\x00\x00"],                                  # the hook just inserted
        [b"\x02R\x0b\x00\x00\x00", hook_json(2).encode()],
        [b"\x02D\x0c\x00\x00\x00"],
        [b"\x02A\x0d\x00\x00\x00"], [b"\x02X\x0e\x00\x00\x00"], [b"\x02r\x0f\x00\x00\x00", b"bogus"],
    ]

    def replies(port: int) -> list[list[bytes]]:
        out = []
        with Client(port) as c:
            for parts in requests:
                rep = c.raw(parts)
                out.append([rep[0] if rep[0] == b"error" else rep[0][:6]] + rep[1:])
        return out

    port = free_port_pair()
    with Publisher(ours_tree, port, control=True):  # hooks allowed, as BT.CPP allows them
        ours = replies(port)
    port = free_port_pair()
    pub = bt.Groot2Publisher(theirs_tree, port)
    try:
        theirs = replies(port)
    finally:
        del pub
        gc.collect()
    assert ours == theirs
    assert ours[0] == [b"error", b"wrong request header"]
    assert ours[3] == [b"error", b"Request not recognized"]
    assert ours[4] == [b"error", b"must be 2 parts message"]
    assert ours[9] == [b"error", b"Node ID not found"]
    assert ours[12][1] == (b'[{"desired_status":"FAILURE","enabled":true,"mode":1,"once":false,"position":0,'
                           b'"uid":2}]')


def _hooked_run(tick, halt, leaves: O.Leaves, client: Client, uid: int, desired: str) -> list:
    rep = client.request("I", hook_json(uid, mode=1, desired=desired))  # REPLACE: never stops
    assert rep[0] != b"error"
    rows = []
    for _ in range(6):
        leaves.log = []
        try:
            s = tick()
        except Exception:  # noqa: BLE001 - not compared
            return []
        rows.append((s, client.status().hex(), list(leaves.log)))
    halt()
    rows.append(("halt", client.status().hex(), []))
    return rows


@pytest.mark.parametrize("seed", [x for i in range(20) for x in (i, f"s{i}")])   # plain and scripted in turn
def test_replace_hook_substitutes_as_btcpp(seed) -> None:
    # a REPLACE hook on one node (chosen by the seed) with SUCCESS or FAILURE: the node is not
    # ticked while it is IDLE or RUNNING, its status is the hook's; the rest of the tree follows.
    # "sN": a scripted tree, where the hook comes after the node's pre-conditions, as in BT.CPP
    case = generate_scripted(int(seed[1:])) if isinstance(seed, str) else generate(seed)
    seed = int(seed[1:]) if isinstance(seed, str) else seed
    ours_leaves, theirs_leaves = O.Leaves(case.script), O.Leaves(case.script)
    try:
        ours_tree = loads(case.xml, registry=O.make_bt_interp_registry(ours_leaves), clock=ManualClock(),
                          strict=True)
    except BTError:
        return
    factory = bt.BehaviorTreeFactory()
    O._register_btcpp(factory, theirs_leaves)
    try:
        theirs_tree = factory.create_tree_from_text(case.xml)
    except Exception:  # noqa: BLE001
        return
    uid = 2 + seed % max(len(ours_tree.nodes) - 1, 1)
    desired = "SUCCESS" if seed % 2 == 0 else "FAILURE"
    port = free_port_pair()
    with Publisher(ours_tree, port, control=True), Client(port) as c:
        ours = _hooked_run(lambda: ours_tree.tick().name, ours_tree.halt, ours_leaves, c, uid, desired)
    port = free_port_pair()
    cpub = bt.Groot2Publisher(theirs_tree, port)
    try:
        with Client(port) as c:
            theirs = _hooked_run(lambda: theirs_tree.tick_exactly_once().name, theirs_tree.halt_tree, theirs_leaves,
                                 c, uid, desired)
    finally:
        del cpub
        gc.collect()
    if not ours or not theirs:
        return
    assert ours == theirs, f"seed {seed}, hook on uid {uid} -> {desired}\n{case.xml}"
