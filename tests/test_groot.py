"""bt_interp.groot on its own: the watching listener, hooks and breakpoints, the SQLite logger,
.btlog export and replay, the CLI options. (tests/test_groot_diff.py compares with BT.CPP.)"""

from __future__ import annotations

import json
import os
import sqlite3
import threading

import pytest

pytest.importorskip("zmq")
pytest.importorskip("msgpack")

from click.testing import CliRunner  # noqa: E402
from grootclient import Client, free_port_pair, hook_json, status_map, wait_for  # noqa: E402

from bt_interp import ManualClock, Registry, Status, loads
from bt_interp.engine import fastpath  # noqa: E402
from bt_interp.cli import main  # noqa: E402
from bt_interp.groot import FileLogger2, Publisher, SqliteLogger, read_btlog, tree_info  # noqa: E402
from bt_interp.groot.btlog import btlog_records  # noqa: E402
from bt_interp.groot.protocol import CODE_STATUS  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

XML = """<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence>
      <Check name="first"/>
      <Fallback>
        <Check name="second"/>
        <Count/>
      </Fallback>
      <SubTree ID="Sub"/>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Sub"><Count name="inner"/></BehaviorTree>
</root>"""


def make_tree(calls: list | None = None, results: dict | None = None):
    calls = [] if calls is None else calls
    results = {} if results is None else results
    reg = Registry()

    @reg.condition("Check")
    def check(node) -> bool:
        calls.append(node.name)
        return results.get(node.name, True)

    @reg.action("Count")
    def count(node) -> bool:
        calls.append(node.name)
        return True

    return loads(XML, registry=reg, clock=ManualClock())


# -- the watching listener ------------------------------------------------------------------------
def test_watching_listener_sees_resets_the_trace_omits() -> None:
    tree = make_tree()
    plain, every = [], []
    tree.add_listener(plain.append)
    tree.add_listener(every.append, resets=True)
    tree.tick()
    changes = [(e.path, e.old.value, e.new.value) for e in every]
    # the Sequence resets its children when it completes: IDLE again, as BT.CPP reports
    assert ("Main/first", "SUCCESS", "IDLE") in changes
    assert ("Main/first", "IDLE", "SUCCESS") in changes
    assert ("Main", "RUNNING", "SUCCESS") in changes and changes[-1] == ("Main", "SUCCESS", "IDLE")
    assert all(e.new is not Status.IDLE for e in plain)
    assert {(e.path, e.new) for e in plain} <= {(e.path, e.new) for e in every}


def test_watching_keeps_the_classes_and_the_fast_path() -> None:
    # issue 26: watching goes through the tree's status sink; it used to swap every node's class for
    # a watched subclass and take the generated ticks off (a Groot2 publisher made a tree 10x slower)
    tree = make_tree()
    tree.tick()
    tree.tick()  # specialised before the second tick
    fast = {n.path for n in tree.nodes if n._fast}
    classes = [type(n) for n in tree.nodes]
    assert fast, "the fast path should have specialised something"
    seen = []
    tree.add_listener(seen.append, resets=True)
    tree.tick()
    assert [type(n) for n in tree.nodes] == classes and not any("tick" in n.__dict__ for n in tree.nodes)
    assert {n.path for n in tree.nodes if n._fast} == fast   # compiled again, for the sink
    assert tree.ctx.sink is not None and seen
    watched = [(e.path, e.old, e.new) for e in seen]
    plain = make_tree()
    plain_seen: list = []
    with fastpath.disabled():
        plain = make_tree()
    plain.add_listener(plain_seen.append, resets=True)
    for _ in range(3):
        plain.tick()
    # the same stream as the classes' own code gives, resets included
    assert watched == [(e.path, e.old, e.new) for e in plain_seen if e.tick == 3]
    tree.remove_listener(seen.append)
    assert tree.ctx.sink is None
    n = len(seen)
    tree.tick()
    tree.tick()
    assert len(seen) == n
    assert {n.path for n in tree.nodes if n._fast} == fast and [type(n) for n in tree.nodes] == classes


def test_watched_and_fast_runs_tick_the_same() -> None:
    a_calls, b_calls = [], []
    a, b = make_tree(a_calls, {"second": False}), make_tree(b_calls, {"second": False})
    b.add_listener(lambda e: None, resets=True)
    assert [a.tick() for _ in range(5)] == [b.tick() for _ in range(5)]
    assert a_calls == b_calls


# -- hooks and breakpoints (API) --------------------------------------------------------------------
def _ticking(tree, n: int):
    out: list = []
    t = threading.Thread(target=lambda: out.extend(tree.tick() for _ in range(n)), daemon=True)
    t.start()
    return t, out


def test_breakpoint_pauses_before_the_node_until_unlocked_with_a_status() -> None:
    calls: list = []
    tree = make_tree(calls)
    uid = tree.find("Main/first").uid
    port = free_port_pair()
    with Publisher(tree, port, control=True) as pub, Client(port, sub=True) as c:
        assert c.request("I", hook_json(uid))[0] != b"error"
        wait_for(lambda: c.sub.poll(0) == 0 or True)
        t, out = _ticking(tree, 1)
        wait_for(lambda: pub.paused_at == uid)
        reached = c.sub.recv_multipart() if c.sub.poll(10000) else None
        assert reached is not None and reached[0][1:2] == b"N" and reached[1] == str(uid).encode()
        assert calls == [] and t.is_alive()  # stopped before the node ran
        before = c.status()
        assert c.status() == before
        unlock = {"uid": uid, "desired_status": "FAILURE", "position": 0, "remove_when_done": True}
        assert c.request("U", json.dumps(unlock))[0] != b"error"
        t.join(10)
        assert out == [Status.FAILURE] and calls == []  # the node's result was substituted
        assert json.loads(c.request("D")[1]) == []      # removed when done
        tree.tick()
        assert calls[:1] == ["first"]                   # the node runs again without the hook


def test_replace_hook_substitutes_without_stopping() -> None:
    calls: list = []
    tree = make_tree(calls)
    uid = tree.find("Main/first").uid
    port = free_port_pair()
    with Publisher(tree, port, control=True), Client(port) as c:
        c.request("I", hook_json(uid, mode=1, desired="FAILURE"))
        assert tree.tick() is Status.FAILURE and calls == []
        dump = json.loads(c.request("D")[1])
        assert dump == [{"desired_status": "FAILURE", "enabled": True, "mode": 1, "once": False, "position": 0,
                         "uid": uid}]
        c.request("A")
        assert tree.tick() is Status.SUCCESS and calls[0] == "first"


def test_post_breakpoint_pauses_after_the_node_and_overrides_its_result() -> None:
    calls: list = []
    tree = make_tree(calls)
    uid = tree.find("Main/first").uid
    port = free_port_pair()
    with Publisher(tree, port, control=True) as pub, Client(port) as c:
        c.request("I", hook_json(uid, position=1))
        t, out = _ticking(tree, 1)
        wait_for(lambda: pub.paused_at == uid)
        assert calls == ["first"]  # it ran, the tree waits after it
        assert status_map(c.status())[uid] == 2  # SUCCESS, as the node returned
        c.request("U", json.dumps({"uid": uid, "desired_status": "FAILURE", "position": 1,
                                   "remove_when_done": False}))
        t.join(10)
        assert out == [Status.FAILURE]


def test_heartbeat_loss_disables_hooks_and_a_paused_tree_goes_on() -> None:
    tree = make_tree()
    uid = tree.find("Main/first").uid
    port = free_port_pair()
    with Publisher(tree, port, max_heartbeat_delay=0.3, control=True) as pub:
        with Client(port) as c:
            c.request("I", hook_json(uid))
            t, out = _ticking(tree, 1)
            wait_for(lambda: pub.paused_at == uid)
        # no more requests: after the heartbeat delay the hook is disabled and the tick finishes
        t.join(20)
        assert out == [Status.SUCCESS]
        with Client(port) as c:
            dump = json.loads(c.request("D")[1])
            assert dump[0]["enabled"] is True  # a request again: hooks enabled again


def test_close_wakes_a_paused_tree_and_restores_it() -> None:
    tree = make_tree()
    uid = tree.find("Main/first").uid
    classes = [type(n) for n in tree.nodes]
    port = free_port_pair()
    pub = Publisher(tree, port, control=True)
    with Client(port) as c:
        c.request("I", hook_json(uid))
    t, out = _ticking(tree, 1)
    wait_for(lambda: pub.paused_at == uid)
    pub.close()
    t.join(10)
    assert out == [Status.SUCCESS]
    assert [type(n) for n in tree.nodes] == classes and not any("tick" in n.__dict__ for n in tree.nodes)
    with Publisher(tree, port):  # the ports are free again
        pass


def test_port_in_use_is_a_clear_error() -> None:
    from bt_interp.groot import GrootError
    port = free_port_pair()
    with Publisher(make_tree(), port):
        with pytest.raises(GrootError, match=f"ports {port} and {port + 1}"):
            Publisher(make_tree(), port)


def test_recording_timestamps_are_the_tree_clock() -> None:
    tree = make_tree()
    port = free_port_pair()
    with Publisher(tree, port), Client(port) as c:
        c.request("r", "start")
        tree.tick()
        tree.clock.advance(2.5)
        tree.tick()
        data = c.request("t")[1]
    stamps = [int.from_bytes(data[i:i + 6], "little") for i in range(0, len(data), 9)]
    assert stamps[0] == 0 and stamps[-1] == 2_500_000 and sorted(stamps) == stamps


# -- SQLite ------------------------------------------------------------------------------------------
#: BT.CPP 4.8.2 src/loggers/bt_sqlite_logger.cpp, its CREATE statements as SQLite stores them
BTCPP_SCHEMA = {
    "Transitions": "CREATE TABLE Transitions (timestamp  INTEGER PRIMARY KEY NOT NULL, session_id INTEGER NOT NULL, "
                   "node_uid   INTEGER NOT NULL, duration   INTEGER, state      INTEGER NOT NULL,extra_data VARCHAR )",
    "Nodes": "CREATE TABLE Nodes (session_id INTEGER NOT NULL, fullpath   VARCHAR, node_uid   INTEGER NOT NULL )",
    "Definitions": "CREATE TABLE Definitions (session_id INTEGER PRIMARY KEY AUTOINCREMENT, date       TEXT NOT "
                   "NULL,xml_tree   TEXT NOT NULL)",
}


def test_sqlite_logger_schema_and_rows_match_the_btlog(tmp_path) -> None:
    tree = make_tree(results={"second": False})
    db, log = str(tmp_path / "run.db3"), str(tmp_path / "run.btlog")
    with SqliteLogger(tree, db), FileLogger2(tree, log):
        for _ in range(3):
            tree.tick()
            tree.clock.advance(0.1)
    con = sqlite3.connect(db)
    try:
        schema = dict(con.execute("SELECT name, sql FROM sqlite_master WHERE type = 'table' AND name != "
                                  "'sqlite_sequence'"))
        assert schema == BTCPP_SCHEMA
        rows = con.execute("SELECT timestamp, session_id, node_uid, duration, state, extra_data FROM Transitions "
                           "ORDER BY timestamp").fetchall()
        nodes = con.execute("SELECT session_id, fullpath, node_uid FROM Nodes").fetchall()
        (xml,) = con.execute("SELECT xml_tree FROM Definitions").fetchone()
    finally:
        con.close()
    btlog = read_btlog(log)
    assert [(r[2], r[4]) for r in rows] == [(u, s) for _t, u, s in btlog.transitions]
    assert xml == btlog.xml
    assert all(r[1] == 1 and r[5] == "" for r in rows)
    stamps = [r[0] for r in rows]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))  # strictly increasing, as BT.CPP makes them
    assert nodes == [(1, p, u) for u, p in
                     [(1, "Sequence::1"), (2, "first"), (3, "Fallback::3"), (4, "second"), (5, "Count::5"),
                      (6, "Sub::6"), (7, "Sub::6/inner")]]
    # duration: set when a RUNNING phase ends (the Sequence runs within each tick)
    seq_end = [r for r in rows if r[2] == 1 and r[4] == 2]
    assert len(seq_end) == 3 and all(r[3] >= 0 for r in seq_end)


def test_sqlite_full_paths_are_btcpp_s(tmp_path) -> None:
    bt = pytest.importorskip("behaviortreepy")
    seen: dict[int, str] = {}
    factory = bt.BehaviorTreeFactory()

    def leaf(node):
        seen[node.uid()] = node.full_path()
        return bt.NodeStatus.SUCCESS

    factory.register_simple_condition("Check", leaf)
    factory.register_simple_action("Count", leaf)
    btree = factory.create_tree_from_text(XML.replace("<Check name=\"second\"/>", "<Check name=\"second\"/>"))
    btree.tick_exactly_once()
    info = tree_info(make_tree())
    assert seen and {u: info.fullpath[u] for u in seen} == seen


# -- CLI ---------------------------------------------------------------------------------------------
def test_groot_without_the_extra_names_it(monkeypatch, tmp_path) -> None:
    monkeypatch.setitem(__import__("sys").modules, "zmq", None)
    res = CliRunner().invoke(main, [os.path.join(REPO, "trees/auv_mission.xml"), "--sim", "--groot"])
    assert res.exit_code == 2
    assert "pip install 'bt_interp[groot]'" in res.output and "Traceback" not in res.output


def test_a_btlog_holds_every_change_in_order_across_its_buffer_and_a_flush(tmp_path) -> None:
    # the logger buffers its transitions (FileLogger2.BUFFER bytes): what a flush or close writes is
    # every change the tree made, in order, stamped with the tree's clock, none twice, none lost
    tree = make_tree()
    every: list = []
    tree.add_listener(every.append, resets=True)
    log = tmp_path / "run.btlog"
    logger = FileLogger2(tree, str(log))
    logger.BUFFER = 9 * 7            # a drain every 7 changes, mid-tick
    for _ in range(5):
        tree.tick()
        tree.clock.advance(0.25)
    logger.flush()
    flushed = len(read_btlog(str(log)).transitions)
    assert flushed == logger.count == len(every) > 7
    tree.tick()
    assert len(read_btlog(str(log)).transitions) < logger.count     # the last tick waits in the buffer
    logger.close()
    got = read_btlog(str(log)).transitions
    assert len(got) == logger.count == len(every)
    assert [(uid, CODE_STATUS[code]) for _usec, uid, code in got] == [(e.uid, e.new) for e in every]
    assert [usec for usec, _uid, _status in got] == [round(e.time * 1e6) for e in every]


def test_log_with_an_unknown_suffix_is_a_usage_error(tmp_path) -> None:
    res = CliRunner().invoke(main, [os.path.join(REPO, "trees/auv_mission.xml"), "--sim", "--log",
                                    str(tmp_path / "run.txt")])
    assert res.exit_code == 2 and "unknown log format" in res.output and ".btlog" in res.output


def _status_lines(text: str) -> list[str]:
    return [line.split(None, 2)[2] for line in text.splitlines()
            if line[:6].strip().endswith(".") and "[" not in line]


def test_log_export_and_replay_agree_with_the_trace(tmp_path) -> None:
    tree_file = os.path.join(REPO, "trees/auv_mission.xml")
    trace, log, db = str(tmp_path / "run.jsonl"), str(tmp_path / "run.btlog"), str(tmp_path / "run.db3")
    run = CliRunner().invoke(main, [tree_file, "--sim", "--scenario", "leak", "-q", "--trace", trace, "--log", log])
    assert run.exit_code == 4, run.output       # the leak: aborted and surfaced
    r = CliRunner()
    from_trace = r.invoke(main, ["replay", trace])
    from_log = r.invoke(main, ["replay", log, "--plot", str(tmp_path / "run.png")])
    assert from_log.exit_code == 0, from_log.output
    lines = _status_lines(from_trace.output)
    assert len(lines) > 30 and _status_lines(from_log.output) == lines
    assert "DropWeight done" in "\n".join(lines)
    assert os.path.getsize(tmp_path / "run.png") > 0
    exported = str(tmp_path / "exported.btlog")
    res = r.invoke(main, ["export", trace, "-o", exported])
    assert res.exit_code == 0, res.output
    assert _status_lines(r.invoke(main, ["replay", exported]).output) == lines
    assert read_btlog(exported).xml == read_btlog(log).xml
    res = r.invoke(main, ["export", trace, "-o", db])
    assert res.exit_code == 0 and "transitions" in res.output
    con = sqlite3.connect(db)
    try:
        n = con.execute("SELECT COUNT(*) FROM Transitions").fetchone()[0]
    finally:
        con.close()
    assert n == len(read_btlog(exported).transitions)


def test_export_of_a_trace_that_does_not_match_its_tree(tmp_path) -> None:
    trace = tmp_path / "t.jsonl"
    trace.write_text(json.dumps({"type": "run", "file": os.path.join(REPO, "trees/auv_mission.xml")}) + "\n"
                     + json.dumps({"type": "status", "tick": 1, "time": 0, "path": "Nope/x", "uid": 3,
                                   "node_id": "X", "old": "IDLE", "new": "SUCCESS"}) + "\n")
    res = CliRunner().invoke(main, ["export", str(trace), "-o", str(tmp_path / "o.btlog")])
    assert res.exit_code == 2 and "does not match" in res.output and "--tree-file" in res.output


def test_export_never_opens_a_tree_file_outside_the_trace_folder_or_the_current_one(tmp_path, monkeypatch) -> None:
    # a trace is untrusted input: the tree file it names is confined like an include
    secret = tmp_path / "secret" / "token.xml"
    secret.parent.mkdir()
    secret.write_text("CANARY-7f3a9\n")
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    trace = work / "t.jsonl"
    for named in (str(secret), "../secret/token.xml"):
        trace.write_text(json.dumps({"type": "run", "file": named}) + "\n")
        res = CliRunner().invoke(main, ["export", str(trace), "-o", str(work / "o.btlog")])
        assert res.exit_code == 2, res.output
        assert "the tree file named by the trace" in res.output and "is outside" in res.output
        assert "CANARY" not in res.output and not (work / "o.btlog").exists()


def test_replay_of_a_btlog_written_by_btcpp(tmp_path) -> None:
    bt = pytest.importorskip("behaviortreepy")
    import gc

    xml = XML.replace("<Check", "<AlwaysSuccess").replace("<Count", "<AlwaysFailure")
    btree = bt.BehaviorTreeFactory().create_tree_from_text(xml)
    path = str(tmp_path / "cpp.btlog")
    logger = bt.FileLogger(btree, path)
    for _ in range(2):
        btree.tick_exactly_once()
    ours = loads(xml, clock=ManualClock())
    mine = str(tmp_path / "ours.btlog")
    with FileLogger2(ours, mine):
        ours.tick()
        ours.tick()
    wait_for(lambda: os.path.getsize(path) >= os.path.getsize(mine), timeout=10)
    del logger
    gc.collect()
    theirs_rec = [(r["path"], r["old"], r["new"]) for r in btlog_records(read_btlog(path)) if r["type"] == "status"]
    ours_rec = [(r["path"], r["old"], r["new"]) for r in btlog_records(read_btlog(mine)) if r["type"] == "status"]
    assert theirs_rec == ours_rec and ("Main/Fallback/second", "IDLE", "SUCCESS") in theirs_rec
    res = CliRunner().invoke(main, ["replay", path, "--plot", str(tmp_path / "cpp.png")])
    assert res.exit_code == 0, res.output
    assert "second done" in res.output and "inner failed" in res.output
    assert "outcome: the log ends: failure  (root FAILURE)" in res.output and os.path.exists(tmp_path / "cpp.png")


def test_replay_of_a_broken_btlog(tmp_path) -> None:
    bad = tmp_path / "bad.btlog"
    bad.write_bytes(b"BTCPP4-FileLogger2\x01\xff\x00\x00\x00<root")
    res = CliRunner().invoke(main, ["replay", str(bad)])
    assert res.exit_code != 0 and "truncated .btlog" in res.output and "Traceback" not in res.output


# -- btrun --groot on the AUV mission, as Groot2 sees it ------------------------------------------
def test_btrun_auv_mission_groot_breakpoint_on_dropweight(tmp_path) -> None:
    import subprocess
    import sys
    import time
    import xml.etree.ElementTree as ET

    port = free_port_pair()
    out, err = open(tmp_path / "out.txt", "w"), open(tmp_path / "err.txt", "w")
    cmd = [sys.executable, "-c", "from bt_interp.cli import main; main()", os.path.join(REPO, "trees/auv_mission.xml"),
           "--sim", "--scenario", "leak", "--groot", str(port), "--groot-control", "--realtime", "200",
           "--time-limit", "1200"]
    proc = subprocess.Popen(cmd, stdout=out, stderr=err, cwd=str(tmp_path))
    try:
        with Client(port, sub=True, timeout=30) as c:
            tree_xml = c.fulltree()
            root = ET.fromstring(tree_xml)
            uids = {e.get("_uid"): e.tag for e in root.iter() if e.get("_uid")}
            assert len(uids) > 20  # more than Groot2's free edition shows
            (drop,) = [int(u) for u, tag in uids.items() if tag == "DropWeight"]
            assert c.request("I", hook_json(drop))[0] != b"error"
            first = c.status()
            assert len(first) == 3 * len(uids)
            wait_for(lambda: c.status() != first, timeout=30)      # statuses change as it flies
            seen: list = []

            def reached():
                if c.sub.poll(200):
                    seen.append(c.sub.recv_multipart())
                    return True
                c.status()  # a heartbeat meanwhile, as Groot2 polls
                return False

            wait_for(reached, timeout=60)                          # the leak: DropWeight is next
            assert seen[0][0][1:2] == b"N" and seen[0][1] == str(drop).encode()
            paused = c.status()
            assert status_map(paused)[drop] in (0, 10, 12, 13)     # not run yet: IDLE
            for _ in range(5):                                     # 200x: a second is 200 s of mission
                time.sleep(0.2)
                assert c.status() == paused and proc.poll() is None
            c.request("U", json.dumps({"uid": drop, "desired_status": "SKIPPED", "position": 0,
                                       "remove_when_done": True}))
            wait_for(lambda: status_map(c.status())[drop] in (1, 2, 11, 12), timeout=30)
        proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        out.close()
        err.close()
    stdout, stderr = (tmp_path / "out.txt").read_text(), (tmp_path / "err.txt").read_text()
    assert proc.returncode == 4, stdout + stderr      # the leak: aborted and surfaced (a safe abort)
    assert f"Groot2: serving 'AUVMission' on tcp://127.0.0.1:{port}" in stderr
    assert "monitors at most 20 nodes" in stderr
    assert "DropWeight done" in stdout and "aborted and surfaced" in stdout


def test_ctrl_c_ends_a_run_stopped_at_a_breakpoint(tmp_path) -> None:
    import signal
    import subprocess
    import sys

    port = free_port_pair()
    err, out = open(tmp_path / "err.txt", "w"), open(tmp_path / "out.txt", "w")
    cmd = [sys.executable, "-c", "from bt_interp.cli import main; main()", os.path.join(REPO, "trees/auv_mission.xml"),
           "--sim", "--groot", str(port), "--groot-control", "-q"]
    proc = subprocess.Popen(cmd, stdout=out, stderr=err, cwd=str(tmp_path))
    try:
        with Client(port, sub=True, timeout=30) as c:
            c.fulltree()
            c.request("I", hook_json(1))  # the root: RUNNING, so its pre-hook runs every tick
            assert c.sub.poll(30000), "the breakpoint was not reached"
            assert c.sub.recv_multipart()[1] == b"1"
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        err.close()
        out.close()
    text = (tmp_path / "out.txt").read_text() + (tmp_path / "err.txt").read_text()
    # the stopped tick is interrupted like any other: the tree is halted and the run says so
    assert proc.returncode != 0 and "interrupted" in text and "Traceback" not in text, text


def test_groot_port_in_use_exits_2_with_a_hint(tmp_path) -> None:
    import zmq
    port = free_port_pair()
    ctx = zmq.Context()
    busy = ctx.socket(zmq.REP)
    busy.setsockopt(zmq.LINGER, 0)
    busy.bind(f"tcp://127.0.0.1:{port}")
    try:
        res = CliRunner().invoke(main, [os.path.join(REPO, "trees/auv_mission.xml"), "--sim", "--ticks", "2",
                                        "--groot", str(port), "--log", str(tmp_path / "run.btlog")])
    finally:
        busy.close()
        ctx.term()
    assert res.exit_code == 2, res.output
    assert f"cannot serve Groot2 on 127.0.0.1 ports {port} and {port + 1}" in res.output
    assert "pick another port: --groot PORT" in res.output


def test_a_btlog_that_cannot_be_written_counts_only_what_reached_the_file(tmp_path) -> None:
    # a disk that fills (ENOSPC on a drain): the log stops, says why, and its count is the changes
    # written before it, however many the tree makes after
    import errno
    tree = make_tree()
    log = tmp_path / "run.btlog"
    logger = FileLogger2(tree, str(log))
    logger.BUFFER = 9 * 4
    tree.tick()
    logger.flush()
    written = logger.count
    assert written > 0 and logger.failed is None

    def full(_data):
        raise OSError(errno.ENOSPC, "No space left on device")

    logger._write = full
    logger.BUFFER = 9 * 4            # (a tick makes 15 changes: some wait in the buffer)
    counts = []
    for _ in range(4):
        tree.clock.advance(0.25)
        tree.tick()
        counts.append(logger.count)
    assert logger.failed is not None and "--log" in logger.failed
    assert counts == [written] * 4
    logger.close()
    assert logger.count == written
