"""Groot2 may watch a run, and decides results only when asked to (issue 25): hooks and breakpoints
need `btrun --groot-control`; every result a hook decided is marked in the trace, the narrative and
the summary, and makes the exit non-zero unless --groot-control was given; a bad or huge request gets
an error reply (or the connection dropped), never the server's end. Through the CLI, with
tests/grootclient.py speaking as Groot2."""

from __future__ import annotations

import json
import os
import signal
import struct
import subprocess
import sys

import pytest

pytest.importorskip("zmq")
pytest.importorskip("msgpack")

import zmq  # noqa: E402
from grootclient import Client, free_port_pair, hook_json, wait_for  # noqa: E402

from bt_interp import ManualClock, Registry, Status, loads  # noqa: E402
from bt_interp.groot import Publisher  # noqa: E402
from bt_interp.groot.publisher import CONTROL_REFUSED, MAX_REQUEST_BYTES  # noqa: E402
from bt_interp.run.runner import RunOptions, run_file  # noqa: E402

#: a tree that can never succeed: it sleeps (long enough for a client to act), then fails
NEVER = """<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence>
      <Sleep msec="800"/>
      <AlwaysFailure name="never"/>
    </Sequence>
  </BehaviorTree>
</root>
"""


def _btrun(tmp_path, *args: str, sleep: int = 800) -> subprocess.Popen:
    (tmp_path / "never.xml").write_text(NEVER.replace('msec="800"', f'msec="{sleep}"'))
    cmd = [sys.executable, "-c", "from bt_interp.cli import main; main()", str(tmp_path / "never.xml"),
           "--rate", "50", "--ticks", "2000", "--trace", str(tmp_path / "run.jsonl"), *args]
    return subprocess.Popen(cmd, stdout=open(tmp_path / "out.txt", "w"), stderr=open(tmp_path / "err.txt", "w"),
                            cwd=str(tmp_path))


def _finish(proc: subprocess.Popen, tmp_path) -> tuple[int, str, str, list[dict]]:
    try:
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    trace = [json.loads(line) for line in (tmp_path / "run.jsonl").read_text().splitlines()]
    return proc.returncode, (tmp_path / "out.txt").read_text(), (tmp_path / "err.txt").read_text(), trace


def _uid_of(c: Client, tag: str) -> int:
    import xml.etree.ElementTree as ET
    (uid,) = [int(e.get("_uid")) for e in ET.fromstring(c.fulltree()).iter() if e.tag == tag and e.get("_uid")]
    return uid


def test_without_groot_control_a_replace_hook_is_refused_and_the_tree_keeps_its_own_verdict(tmp_path):
    port = free_port_pair()
    proc = _btrun(tmp_path, "--groot", str(port))
    try:
        with Client(port, timeout=30) as c:
            uid = _uid_of(c, "AlwaysFailure")
            reply = c.request("I", hook_json(uid, mode=1, desired="SUCCESS"))
            assert reply == [b"error", CONTROL_REFUSED]
            assert json.loads(c.request("D")[1]) == []          # no hook was inserted
            unlock = {"uid": uid, "desired_status": "SUCCESS", "position": 0, "remove_when_done": True}
            assert c.request("U", json.dumps(unlock)) == [b"error", CONTROL_REFUSED]
            assert len(c.status()) == 9                          # watching still works
    finally:
        code, out, err, trace = _finish(proc, tmp_path)
    assert code == 1, out + err
    assert "outcome: tree returned FAILURE" in out and "DECIDED" not in out
    assert "watch-only: hooks and breakpoints need --groot-control" in err
    assert not [r for r in trace if r["type"] == "hook"]


def test_with_groot_control_a_hook_decides_and_every_output_says_so(tmp_path):
    port = free_port_pair()
    proc = _btrun(tmp_path, "--groot", str(port), "--groot-control")
    try:
        with Client(port, timeout=30) as c:
            uid = _uid_of(c, "AlwaysFailure")
            assert c.request("I", hook_json(uid, mode=1, desired="SUCCESS"))[0] != b"error"
            wait_for(lambda: proc.poll() is not None, timeout=60)
    finally:
        code, out, err, trace = _finish(proc, tmp_path)
    assert code == 0, out + err          # asked for: the exit follows the (decided) result
    assert "hooks and breakpoints allowed (--groot-control)" in err
    hooks = [r for r in trace if r["type"] == "hook"]
    assert [(r["path"], r["status"], r["by"]) for r in hooks] == [
        ("Main/never", "SUCCESS", "Groot2 REPLACE hook (pre)")]
    # the hook's record comes right before the status change it decided
    i = trace.index(hooks[0])
    assert trace[i + 1]["type"] == "status" and trace[i + 1]["path"] == "Main/never"
    summary = trace[-1]
    assert summary["type"] == "summary" and summary["status"] == "SUCCESS"
    assert summary["hook_decisions"] == 1 and summary["groot_control"] is True
    assert "never: SUCCESS DECIDED BY A GROOT2 REPLACE HOOK (PRE), not by the node" in out
    assert "outcome: tree returned SUCCESS  (DECIDED BY A HOOK, not by the tree alone)" in out
    assert ("hook decisions: 1 result(s) decided by a hook instead of the node (first: Main/never SUCCESS "
            "at tick") in out and "allowed by --groot-control" in out
    # btrun replay of the trace says it too
    from click.testing import CliRunner
    from bt_interp.cli import main
    res = CliRunner().invoke(main, ["replay", str(tmp_path / "run.jsonl")])
    assert "DECIDED BY A GROOT2 REPLACE HOOK" in res.output and "hook decisions: 1" in res.output


def test_a_result_decided_by_a_hook_nobody_allowed_makes_the_exit_non_zero(tmp_path):
    # a publisher that takes control by itself (a plugin, the API): the run was not asked to let hooks
    # decide (RunOptions.groot_control False), so its SUCCESS is not a pass
    (tmp_path / "never.xml").write_text(NEVER.replace('<Sleep msec="800"/>', ""))
    pubs = []

    def attach(tree):
        pub = Publisher(tree, free_port_pair(), control=True)
        pubs.append(pub)
        pub.insert_hook(json.loads(hook_json(tree.find("never").uid, mode=1, desired="SUCCESS")))

    try:
        result = run_file(RunOptions(file=str(tmp_path / "never.xml"), trace=str(tmp_path / "t.jsonl")),
                          on_tree=attach)
    finally:
        for p in pubs:
            p.close()
    assert result.status is Status.SUCCESS and result.outcome == "tree returned SUCCESS"
    assert result.hook_decision_count == 1 and result.exit_code == 1
    from bt_interp.render.narrative import summary_lines
    summary = json.loads((tmp_path / "t.jsonl").read_text().splitlines()[-1])
    text = "\n".join(summary_lines(summary))
    assert "DECIDED BY A HOOK" in text and "not asked for (no --groot-control): exit 1" in text
    allowed = run_file(RunOptions(file=str(tmp_path / "never.xml"), groot_control=True), on_tree=attach)
    for p in pubs:
        p.close()
    assert allowed.hook_decision_count == 1 and allowed.exit_code == 0


def test_the_api_publisher_is_read_only_unless_asked():
    reg = Registry()
    tree = loads('<root BTCPP_format="4"><BehaviorTree ID="M"><AlwaysFailure/></BehaviorTree></root>', registry=reg,
                 clock=ManualClock())
    port = free_port_pair()
    with Publisher(tree, port) as pub, Client(port) as c:
        assert c.request("I", hook_json(1, mode=1, desired="SUCCESS")) == [b"error", CONTROL_REFUSED]
        with pytest.raises(PermissionError):
            pub.insert_hook(json.loads(hook_json(1, mode=1, desired="SUCCESS")))
        assert tree.tick() is Status.FAILURE and tree.hook_decision_count == 0


def _vm_hwm_kib(pid: int) -> int:
    with open(f"/proc/{pid}/status") as fh:
        for line in fh:
            if line.startswith("VmHWM:"):
                return int(line.split()[1])
    raise AssertionError("no VmHWM")


@pytest.mark.skipif(not os.path.exists("/proc/self/status"), reason="needs /proc")
def test_huge_and_bad_requests_leave_memory_bounded_and_the_server_serving(tmp_path):
    port = free_port_pair()
    proc = _btrun(tmp_path, "--groot", str(port), sleep=600_000)  # runs until interrupted below
    try:
        with Client(port, timeout=30) as c:
            c.fulltree()
            before = _vm_hwm_kib(proc.pid)
        ctx = zmq.Context()
        try:
            for size in (64 << 20, MAX_REQUEST_BYTES + 1):  # one huge part: ZMQ drops the peer
                s = ctx.socket(zmq.DEALER)
                s.setsockopt(zmq.LINGER, 0)
                s.connect(f"tcp://127.0.0.1:{port}")
                s.send_multipart([b"", struct.pack("<BcI", 2, b"B", 1), b"x" * size])
                assert not s.poll(1500)                   # no reply: the connection was dropped
                s.close()
            s = ctx.socket(zmq.DEALER)                    # many parts: read and dropped
            s.setsockopt(zmq.LINGER, 0)
            s.connect(f"tcp://127.0.0.1:{port}")
            s.send_multipart([b"", struct.pack("<BcI", 2, b"B", 2)] + [b"k"] * 20000)
            assert s.poll(10000)
            assert s.recv_multipart()[1] == b"error"
            s.close()
        finally:
            ctx.destroy(linger=0)  # every socket closed, whatever failed
        with Client(port, timeout=30) as c:
            bad = [
                [struct.pack("<BcI", 2, b"I", 1), b"{" * 100000],               # nesting: RecursionError
                [struct.pack("<BcI", 2, b"B", 1), b"\xff\xfe"],                 # not UTF-8
                [struct.pack("<BcI", 2, b"U", 1), b"[1, 2]"],                   # not an object
                [struct.pack("<BcI", 2, b"R", 1), b'{"uid": "x", "position": 0}'],
                [struct.pack("<BcI", 2, b"Z", 1)],                              # unknown request
                [b"short"],
                [struct.pack("<BcI", 2, b"I", 1), json.dumps([1, 2, 3]).encode()],
            ]
            for parts in bad:
                reply = c.raw(parts)
                assert reply[0] == b"error" and reply[1], (parts[0], reply)
            assert len(c.status()) == 9 and c.fulltree().startswith("<")
            after = _vm_hwm_kib(proc.pid)
        assert after - before < 32 * 1024, (before, after)   # the 64 MiB request was never stored
        assert proc.poll() is None                           # still flying
        proc.send_signal(signal.SIGINT)
    finally:
        code, out, err, _trace = _finish(proc, tmp_path)
    assert code == 128 + signal.SIGINT and "Traceback" not in err and "interrupted" in out + err, out + err


def test_groot_control_without_groot_is_a_usage_error(tmp_path):
    from click.testing import CliRunner
    from bt_interp.cli import main
    (tmp_path / "never.xml").write_text(NEVER)
    res = CliRunner().invoke(main, [str(tmp_path / "never.xml"), "--ticks", "1", "--groot-control"])
    assert res.exit_code == 2 and "--groot-control goes with --groot [PORT]" in res.output, res.output
