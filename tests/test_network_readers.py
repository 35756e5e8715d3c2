"""The two network readers at their edges (issue 25), case by case with the exact replies: the Groot2
publisher's request handler (`Publisher.handle`, what its REP socket hands it) and `serve-sim`'s
MAVLink reader (`SimServer.poll`/`handle`, bytes through pymavlink's parser).  tests/test_fuzz.py
fuzzes both (targets `groot`, `mavlink`); the cases it found are kept there and named here."""

from __future__ import annotations

import json
import struct

import pytest


# -- Groot2 --------------------------------------------------------------------------------------
def _hook(**kw):
    return json.dumps({"enabled": True, "uid": 2, "mode": 1, "once": False, "desired_status": "SUCCESS",
                       "position": 0, **kw}).encode()


def _head(kind: str, rid: int = 7) -> bytes:
    return struct.pack("<BcI", 2, kind.encode(), rid)


@pytest.fixture(scope="module")
def groot():
    pytest.importorskip("zmq")
    pytest.importorskip("msgpack")
    from grootclient import free_port_pair

    from bt_interp import ManualClock, loads
    from bt_interp.groot import Publisher
    tree = loads('<root BTCPP_format="4"><BehaviorTree ID="M"><Sequence><AlwaysSuccess/><AlwaysFailure/>'
                 "</Sequence></BehaviorTree></root>", clock=ManualClock())
    pubs = {c: Publisher(tree if c else loads('<root BTCPP_format="4"><BehaviorTree ID="M"><AlwaysSuccess/>'
                                               "</BehaviorTree></root>", clock=ManualClock()),
                         free_port_pair(), control=c) for c in (True, False)}
    yield pubs
    for p in pubs.values():
        p.close()


@pytest.mark.parametrize("parts,message", [
    ([_head("I"), b"1" * 5000], "the payload holds an integer of more than 20 digits"),
    ([_head("I"), b"[" * 100000], "the payload's JSON is nested too deeply"),
    ([_head("I"), b'{"uid": NaN, "position": 0}'], "the payload holds NaN, which is not JSON"),
    ([_head("I"), b'{"uid": 2, "position": 0} x'], "the payload is not JSON: Extra data at character 26"),
    ([_head("B"), b"\xff\xfe"], "the payload is not UTF-8 text"),
    ([_head("r"), b"\xc3"], "the payload is not UTF-8 text"),
    ([_head("R"), b"[]"], "the payload is not a JSON object"),
    ([_head("U"), b"null"], "the payload is not a JSON object"),
    ([_head("I"), b"[1, 2]"], "the payload is not a JSON object"),
    ([_head("U"), b'{"uid": 1e999, "position": 0, "desired_status": "SUCCESS", "remove_when_done": true}'],
     "the field 'uid' is not an integer from 0 to 65535"),
    ([_head("R"), b'{"uid": "2", "position": 0}'], "the field 'uid' is not an integer from 0 to 65535"),
    ([_head("R"), b'{"uid": 2}'], "the field 'position' is missing"),
    ([_head("I"), _hook(mode=5)], "the field 'mode' is not an integer from 0 to 1"),
    ([_head("I"), _hook(position=7)], "the field 'position' is not an integer from 0 to 1"),
    ([_head("I"), _hook(enabled=1)], "the field 'enabled' is not true or false"),
    ([_head("I"), _hook(desired_status="\x1b[2J")],
     "Cannot convert this to NodeStatus: desired_status is none of IDLE, RUNNING, SUCCESS, FAILURE, SKIPPED"),
    ([_head("U"), b'{"uid": 2, "position": 0, "desired_status": 3, "remove_when_done": true}'],
     "the field 'desired_status' is not a string"),
    ([_head("S"), b"a", b"b", b"c", b"d"], "the request is too large"),
    ([_head("B"), b"x" * ((1 << 20) + 1)], "the request is too large"),
])
def test_a_bad_groot2_request_gets_an_error_reply_in_our_words(groot, parts, message):
    pub = groot[True]
    assert pub.handle(parts) == [b"error", message.encode()]
    assert not pub._pre and not pub._post
    assert pub.handle([_head("S")])[0] == _head("S") + pub.uuid          # and it goes on answering


def test_a_list_of_hooks_with_one_bad_inserts_none(groot):
    pub = groot[True]
    reply = pub.handle([_head("I"), b"[" + _hook() + b"," + _hook(uid="x") + b"]"])
    assert reply == [b"error", b"the field 'uid' is not an integer from 0 to 65535"]
    assert json.loads(pub.handle([_head("D")])[1]) == []
    assert pub.handle([_head("I"), b"[" + _hook() + b"," + _hook(uid=3, mode=1) + b"]"]) == [_head("I") + pub.uuid]
    assert [h["uid"] for h in json.loads(pub.handle([_head("D")])[1])] == [2, 3]
    pub.remove_all_hooks()


def test_read_only_the_hook_requests_are_refused_whatever_their_payload(groot):
    from bt_interp.groot.publisher import CONTROL_REFUSED
    pub = groot[False]
    for payload in (_hook(), b"\xff", b"[" * 5000, b"1" * 5000):
        assert pub.handle([_head("I"), payload]) == [b"error", CONTROL_REFUSED]
        assert pub.handle([_head("U"), payload]) == [b"error", CONTROL_REFUSED]
    assert not pub._pre and not pub._post


def test_many_names_of_one_subtree_are_dumped_once(groot):
    import msgpack
    pub = groot[True]
    reply = pub.handle([_head("B"), b"M;" * 100_000])
    assert reply[0] == _head("B") + pub.uuid and list(msgpack.unpackb(reply[1])) == ["M"]


# -- operator messages heard over MAVLink ----------------------------------------------------------
@pytest.mark.parametrize("waypoints", ["[[NaN, 1]]", "[[1, Infinity]]", "[[-Infinity, 0]]", "[[1e7, 0]]",
                                       "[[0, -1e300]]", "[" + ",".join(["[1, 2]"] * 201) + "]"])
def test_an_operator_message_with_waypoints_btrun_send_refuses_is_no_message(waypoints):
    """What `btrun send` refuses (non-finite, 1e7 m away or more, more than 200) is ignored when it is
    heard from any other sender: a NaN waypoint never reaches the tree."""
    pytest.importorskip("pymavlink")
    from bt_interp.backends.mavlink.protocol import decode_operator
    assert decode_operator('BT {"k":"waypoints","w":' + waypoints + "}") is None
    ok = decode_operator('BT {"k":"waypoints","w":[[40, -20], [9999999, 0]]}')
    assert ok is not None and ok["waypoints"] == ((40.0, -20.0), (9999999.0, 0.0))
