"""Inputs that ended btrun with exit 70 or without bound (issue 25), through the CLI: each is now a
clear error (exit 1 or 2) or a run that goes on, with bounded memory where the input is large."""

from __future__ import annotations

import json
import os
import sqlite3
import struct
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from bt_interp.cli import main
from test_untrusted_input import btrun_bounded

TREE = """<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence>
      <Script code="n := 1"/>
      <ScriptCondition code="n == 1"/>
    </Sequence>
  </BehaviorTree>
</root>
"""


def btrun(*args):
    r = CliRunner().invoke(main, [str(a) for a in args])
    assert "internal error" not in r.output and "Traceback" not in r.output, r.output
    return r


@pytest.fixture
def work(tmp_path, monkeypatch):
    (tmp_path / "tree.xml").write_text(TREE)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def a_trace(work, name="t.jsonl"):
    r = btrun("tree.xml", "--no-default-plugins", "-q", "--trace", name)
    assert r.exit_code == 0, r.output
    return [json.loads(line) for line in (work / name).read_text().splitlines()]


def write_trace(work, records, name="edited.jsonl"):
    (work / name).write_text("".join((r if isinstance(r, str) else json.dumps(r)) + "\n" for r in records))
    return name


# -- numbers in a trace ------------------------------------------------------------------------
@pytest.mark.parametrize("field,value", [("tick", "1" * 5000), ("tick", "9" * 30), ("uid", "-" + "7" * 4400),
                                         ("time", "1" * 4301)])
@pytest.mark.parametrize("command", ["replay", "export"])
def test_huge_integers_in_a_trace_are_located_errors(work, field, value, command):
    recs = a_trace(work)
    i = next(i for i, r in enumerate(recs) if r["type"] == "status")
    line = json.dumps(recs[i]).replace(f'"{field}": {json.dumps(recs[i][field])}', f'"{field}": {value}')
    assert value in line
    name = write_trace(work, [*recs[:i], line, *recs[i + 1:]])
    args = ["replay", name] if command == "replay" else ["export", name, "-o", "x.btlog"]
    r = btrun(*args)
    assert r.exit_code == 2, r.output
    assert f"{name}:{i + 1}:1: error: record holds an integer larger than 2^64" in r.output
    assert not (work / "x.btlog").exists()


@pytest.mark.parametrize("t", [1e13, 1e308, 2.9e8])
@pytest.mark.parametrize("out", ["x.btlog", "x.db3"])
def test_export_refuses_times_a_log_cannot_hold(work, t, out):
    recs = a_trace(work)
    for r in recs:
        if r["type"] == "status" and r["new"] == "SUCCESS":
            r["time"] = t
    name = write_trace(work, recs)
    r = btrun("export", name, "-o", out)
    assert r.exit_code == 2, r.output
    assert (f"error: {name}: the trace's status change at time {t:g} s is later than a BT.CPP log can hold "
            "(281,474,977 s, 2^48 µs)") in r.output
    assert not (work / out).exists() and not [p for p in work.iterdir() if p.name.endswith(".tmp")]
    assert btrun("replay", name, "-q").exit_code == 0          # a replay reads it as it is


# -- .db3 targets ----------------------------------------------------------------------------------
def other_db(path, schema):
    con = sqlite3.connect(path)
    con.execute(schema)
    con.execute("INSERT INTO " + schema.split()[2] + " VALUES (1)")
    con.commit()
    con.close()


@pytest.mark.parametrize("case,message", [
    ("text", "'x.db3' exists and is not an SQLite database: btrun does not overwrite it"),
    ("png", "'x.db3' exists and is not an SQLite database: btrun does not overwrite it"),
    ("other-tables", "'x.db3' is an SQLite database with other tables (accounts): it is not a BT.CPP log, "
                     "btrun does not overwrite it"),
    ("other-columns", "'x.db3' is an SQLite database with table Nodes with other columns than BT.CPP's "
                      "logger's: it is not a BT.CPP log, btrun does not overwrite it"),
    ("corrupt", "'x.db3' is not a readable SQLite database"),
    ("no-folder", "cannot create 'missing/x.db3': its folder does not exist"),
])
@pytest.mark.parametrize("command", ["run", "export"])
def test_a_db3_that_is_not_a_bt_cpp_log_is_refused_before_anything_flies(work, case, message, command):
    target = work / ("missing/x.db3" if case == "no-folder" else "x.db3")
    if case == "text":
        target.write_text("my notes\n")
    elif case == "png":
        target.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(100))
    elif case == "other-tables":
        other_db(target, "CREATE TABLE accounts (id INTEGER)")
    elif case == "other-columns":
        other_db(target, "CREATE TABLE Nodes (id INTEGER)")
    elif case == "corrupt":
        target.write_bytes(b"SQLite format 3\x00" + b"\xff" * 200)
    before = target.read_bytes() if target.exists() else None
    trace = "t.jsonl"
    if command == "export":
        a_trace(work, trace)
    rel = target.relative_to(work)
    args = (["tree.xml", "--no-default-plugins", "--trace", "run.jsonl", "--log", rel] if command == "run"
            else ["export", trace, "-o", rel])
    r = btrun(*args)
    assert r.exit_code == 2, r.output
    assert f"error: {'--log' if command == 'run' else '-o'} {message}" in r.output, r.output
    assert "hint: " in r.output
    assert (target.read_bytes() if target.exists() else None) == before
    assert not (work / "run.jsonl").exists()              # refused before anything flew


@pytest.mark.parametrize("command", ["run", "export"])
def test_a_bt_cpp_log_db3_is_written_again(work, command):
    for _ in range(2):
        if command == "run":
            r = btrun("tree.xml", "--no-default-plugins", "-q", "--log", "x.db3")
        else:
            a_trace(work)
            r = btrun("export", "t.jsonl", "-o", "x.db3")
        assert r.exit_code == 0, r.output
    con = sqlite3.connect(work / "x.db3")
    assert con.execute("SELECT COUNT(*) FROM Definitions").fetchone()[0] == 1
    con.close()


# -- trees a 16-bit UID cannot number ----------------------------------------------------------------
def big_tree(path, n_sub=230, leaves=300):
    leaf = "<AlwaysSuccess/>" * leaves
    subs = '<SubTree ID="Leaves"/>' * n_sub
    path.write_text(f'<root BTCPP_format="4" main_tree_to_execute="Main"><BehaviorTree ID="Main"><Sequence>{subs}'
                    f'</Sequence></BehaviorTree><BehaviorTree ID="Leaves"><Sequence>{leaf}</Sequence></BehaviorTree>'
                    "</root>")
    return 1 + n_sub * (2 + leaves)


@pytest.mark.parametrize("option", [["--log", "big.btlog"], ["--groot", "0"]])
def test_a_tree_over_65535_nodes_is_refused_before_flying_by_btlog_and_groot(work, option):
    pytest.importorskip("zmq") if option[0] == "--groot" else None
    n = big_tree(work / "big.xml")
    if option[0] == "--groot":
        import socket
        s = socket.socket()
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        s.close()
        option = ["--groot", str(port)]
    r = btrun("big.xml", "--no-default-plugins", "--trace", "run.jsonl", *option)
    assert r.exit_code == 2, r.output
    what, who = ("--log big.btlog", "a .btlog") if option[0] == "--log" else (" ".join(option), "Groot2's protocol")
    assert (f"error: {what}: this tree has {n:,} nodes; {who} numbers nodes with 16 bits "
            "(at most 65,535)") in r.output, r.output
    assert "hint: log to a .db3 file instead" in r.output
    assert not (work / "big.btlog").exists()
    assert not any(json.loads(x)["type"] == "status" for x in (work / "run.jsonl").read_text().splitlines()[:50]) \
        if (work / "run.jsonl").exists() else True
    r = btrun("big.xml", "--no-default-plugins", "-q", "--log", "big.db3")
    assert r.exit_code == 0, r.output                                  # .db3 has no such limit


# -- .btlog input --------------------------------------------------------------------------------------
MAGIC = b"BTCPP4-FileLogger2"


def btlog(path, xml, body=b""):
    data = xml.encode()
    path.write_bytes(MAGIC + b"\x01" + struct.pack("<i", len(data)) + data + struct.pack("<q", 0) + body)
    return path


def transition(usec, uid, code):
    return (usec & 0xFFFFFFFFFFFF).to_bytes(6, "little") + struct.pack("<HB", uid, code)


def levels(n, fan):
    """Trees L0..Ln, each with `fan` SubTrees naming the next one through its _fullpath."""
    uid = [0]

    def u():
        uid[0] += 1
        return uid[0]
    trees = []
    for i in range(n):
        kids = "".join(f'<SubTree ID="L{i + 1}" _fullpath="L{i + 1}" _uid="{u()}"/>' for _ in range(fan))
        trees.append(f'<BehaviorTree ID="L{i}" _fullpath="{"" if i == 0 else f"L{i}"}">'
                     f'<Sequence _uid="{u()}">{kids}</Sequence></BehaviorTree>')
    trees.append(f'<BehaviorTree ID="L{n}" _fullpath="L{n}"><AlwaysSuccess _uid="{u()}"/></BehaviorTree>')
    return '<root BTCPP_format="4">' + "".join(trees) + "</root>"


@pytest.mark.parametrize("case,message", [
    ("exponential", "the log's tree expands to more than 65,535 nodes (the most a .btlog can number)"),
    ("self", "the log's tree: SubTree 'Main' (uid 1) expands 'Main', a tree it is inside of"),
    ("cycle", "expands 'L0', a tree it is inside of"),
    ("chain", "the log's tree is more than 256 levels deep with its SubTrees expanded (the limit is 256)"),
    ("uid", "the log's tree XML: node <AlwaysSuccess> has _uid='1e9', not a number from 0 to 65535"),
    ("xml-size", "the log's tree XML is 16,777,217 bytes, more than the 16,777,216 read back"),
    ("changes", "more than 250,000 status changes (the most read back)"),
])
def test_hostile_btlogs_are_clear_errors_in_bounded_memory(work, case, message):
    body = b""
    if case == "exponential":
        xml = levels(24, 2)                      # 2^24 nodes if expanded
    elif case == "self":
        xml = ('<root BTCPP_format="4"><BehaviorTree ID="Main" _fullpath="">'
               '<SubTree ID="Main" _fullpath="" _uid="1"/></BehaviorTree></root>')
    elif case == "cycle":
        xml = levels(3, 1).replace('_fullpath="L3" _uid', '_fullpath="" _uid')
    elif case == "chain":
        xml = levels(10_000, 1)
    elif case == "uid":
        xml = '<root><BehaviorTree ID="M"><AlwaysSuccess _uid="1e9"/></BehaviorTree></root>'
    elif case == "xml-size":
        xml = "x" * (16 * 1024 * 1024 + 1)
    else:
        xml = '<root><BehaviorTree ID="M" _fullpath=""><Sequence _uid="1"/></BehaviorTree></root>'
        body = b"".join(transition(t, 1, 1 + t % 2) for t in range(260_000))   # RUNNING, SUCCESS, ...
    f = btlog(work / "bad.btlog", xml, body)
    code, out = btrun_bounded("replay", f, megabytes=250)
    assert code == 2 and message in out, out


@pytest.mark.parametrize("n,fan", [(1, 1), (3, 2), (5, 3), (9, 3)])
def test_a_btlogs_expansion_is_counted_per_tree_before_any_path_is_built(n, fan):
    """The bound on a log's expanded tree is checked by counting each tree once (`_expanded_size`),
    so a 4 KB log of trees naming the next one twice is refused at once, not after 65,535 paths
    were built (it took seconds); the count is exactly the number of nodes the walk visits."""
    from lxml import etree
    from bt_interp.groot.btlog import MAX_LOG_NODES, _expanded_size, _node_table
    xml = levels(n, fan)
    root = etree.fromstring(xml.encode())
    by_fullpath = {t.get("_fullpath", ""): t for t in root.findall("BehaviorTree")}
    size = _expanded_size(root.find("BehaviorTree"), by_fullpath)
    expected = 1                             # L<n>: one AlwaysSuccess; L<i>: a Sequence of `fan` SubTrees
    for _ in range(n):
        expected = 1 + fan * (1 + expected)
    assert size == expected
    assert len(_node_table(xml)[1]) == xml.count("_uid=")    # and the walk numbers each element (by _uid)
    big = etree.fromstring(levels(40, 2).encode())
    assert _expanded_size(big.find("BehaviorTree"), {t.get("_fullpath", ""): t for t in big.findall("BehaviorTree")}) \
        == MAX_LOG_NODES + 1
    cyc = etree.fromstring(levels(3, 1).replace('_fullpath="L3" _uid', '_fullpath="" _uid').encode())
    assert _expanded_size(cyc.find("BehaviorTree"), {t.get("_fullpath", ""): t for t in cyc.findall("BehaviorTree")}) == 0


def test_a_long_btlog_of_resets_reads_in_bounded_memory(work):
    """Resets (back to IDLE) are not records: 3 million of them cost no memory beyond the file."""
    xml = '<root><BehaviorTree ID="M" _fullpath=""><Sequence _uid="1"/></BehaviorTree></root>'
    body = transition(0, 1, 1) + transition(1, 1, 2) + b"".join(transition(t, 1, 0) for t in range(3_000_000))
    f = btlog(work / "long.btlog", xml, body)
    code, out = btrun_bounded("replay", f, megabytes=250)
    assert code == 0 and "outcome: the log ends: " in out, out


# -- non-finite float options, on every command ---------------------------------------------------
def float_options():
    from bt_interp.cliopts import FiniteFloat
    import click
    out = []
    for name, cmd in main.commands.items():
        for p in cmd.params:
            if isinstance(p, click.Option) and isinstance(p.type, click.types.FloatParamType):
                assert isinstance(p.type, FiniteFloat), f"btrun {name} {p.opts[0]} takes NaN"
                out.append((name, p.opts[-1] if p.opts[-1].startswith("--") else p.opts[0]))
    return out


def test_every_float_option_is_checked():
    opts = float_options()
    assert ("run", "--rate") in opts and ("run", "--realtime") in opts and ("serve-sim", "--speedup") in opts


@pytest.mark.parametrize("command,option", float_options())
@pytest.mark.parametrize("value", ["nan", "NaN", "inf", "-inf", "1e999"])
def test_non_finite_float_options_are_usage_errors(work, command, option, value):
    args = {"run": ["tree.xml", "--no-default-plugins"],
            "serve-sim": ["--mavlink", "udpin:127.0.0.1:9"],
            "send": ["go", "--connect", "udpout:127.0.0.1:9"]}[command]
    r = btrun(command, *args, option, value)
    assert r.exit_code == 2, r.output
    assert f"Invalid value for '{option}'" in r.output and "is not a finite number" in r.output, r.output


@pytest.mark.parametrize("value", ["nan:10", "10:nan", "inf:5", "10:inf"])
def test_link_loss_refuses_non_finite_numbers(value):
    r = btrun("serve-sim", "--mavlink", "udpin:127.0.0.1:9", "--link-loss", value)
    assert r.exit_code == 2 and "expected START:DURATION in vehicle seconds" in r.output, r.output


# -- a plugin that closes stdout, stderr or stdin ---------------------------------------------------
CLOSER = """\
import ctypes, os, sys

def register(reg):
    @reg.action("CloseStream")
    def close_stream(how: str) -> bool:
        if how == "sys.stdout":
            sys.stdout.close()
        elif how == "sys.stderr":
            sys.stderr.close()
        elif how == "sys.stdin":
            sys.stdin.close()
        elif how.startswith("fd"):
            os.close(int(how[2:]))
        elif how == "closerange":
            os.closerange(0, 64)
        elif how == "libc":
            ctypes.CDLL(None).close(1)       # out of Python's sight
        return True

    @reg.action("Shout")
    def shout() -> bool:
        print("plugin speaking")
        return True
"""

REFUSED = {
    "sys.stdout": "sys.stdout.close(): btrun's narrative and summary go to stdout (file descriptor 1); it stays open "
                  "(a plugin may write to it, not close it)",
    "sys.stderr": "sys.stderr.close(): btrun's messages go to stderr (file descriptor 2); it stays open "
                  "(a plugin may write to it, not close it)",
    "sys.stdin": "sys.stdin.close(): stdin is btrun's input (file descriptor 0); it stays open "
                 "(a plugin may read from it, not close it)",
    "fd0": "os.close(0): stdin is btrun's input (file descriptor 0); it stays open (a plugin may read from it, "
           "not close it)",
    "fd1": "os.close(1): btrun's narrative and summary go to stdout (file descriptor 1); it stays open "
           "(a plugin may write to it, not close it)",
    "fd2": "os.close(2): btrun's messages go to stderr (file descriptor 2); it stays open "
           "(a plugin may write to it, not close it)",
    "closerange": "os.closerange(0, 64): stdin is btrun's input (file descriptor 0); it stays open "
                  "(a plugin may read from it, not close it)",
}


def _closer_run(tmp_path, how, *extra):
    (tmp_path / "closer.py").write_text(CLOSER)
    (tmp_path / "t.xml").write_text(f"""<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence>
      <Fallback><CloseStream how="{how}"/><AlwaysSuccess/></Fallback>
      <Shout/>
      <Script code="n := 1"/>
      <ScriptCondition code="n == 1"/>
    </Sequence>
  </BehaviorTree>
</root>
""")
    res = subprocess.run([sys.executable, "-m", "bt_interp.cli", "t.xml", "--plugin", "closer.py",
                          "--no-default-plugins", "--trace", "run.jsonl", *extra], cwd=tmp_path, capture_output=True,
                         text=True, timeout=120, stdin=subprocess.PIPE)
    out, err = res.stdout, res.stderr
    assert "internal error" not in out + err and "Traceback" not in out + err, (out, err)
    assert res.returncode != 70
    last = json.loads((tmp_path / "run.jsonl").read_text().splitlines()[-1])
    assert last["type"] == "summary"
    return res.returncode, out, err, last


@pytest.mark.parametrize("how", list(REFUSED))
@pytest.mark.parametrize("as_json", [False, True])
def test_a_plugin_that_closes_a_standard_stream_fails_at_its_node_and_the_flight_goes_on(tmp_path, how, as_json):
    code, out, err, last = _closer_run(tmp_path, how, *(["--json"] if as_json else []))
    # refused at the node: nothing was closed, the fallback took over, the rest of the tree flew
    assert code == 0, (code, out, err)
    assert (f"t.xml:4:17: error: node 'Main/Fallback/CloseStream' raised StreamClosed: {REFUSED[how]}") in err, err
    assert "plugin speaking" in out and "warning: a plugin closed" not in err
    assert last["status"] == "SUCCESS" and [e["node"] for e in last["plugin_errors"]] == ["Main/Fallback/CloseStream"]
    if as_json:                                   # the JSON summary is delivered, whole, on stdout
        data = json.loads(out[out.index("{"):])
        assert data["status"] == "SUCCESS" and data["outcome"] == "tree returned SUCCESS"
        assert [e["node"] for e in data["plugin_errors"]] == ["Main/Fallback/CloseStream"]
    else:
        assert "outcome: tree returned SUCCESS" in out and "ScriptCondition? yes" in out, out


@pytest.mark.parametrize("as_json", [False, True])
def test_a_close_out_of_pythons_sight_still_delivers_the_summary_and_says_so(tmp_path, as_json):
    """`close(1)` from C (ctypes): the guards cannot see it; btrun's output goes to its own copy of
    the descriptor, so the summary (and --json) still arrive; the next plugin that prints fails at its
    own node, and at the end btrun says what happened."""
    code, out, err, last = _closer_run(tmp_path, "libc", *(["--json"] if as_json else []))
    assert code == 1, (code, out, err)
    assert "t.xml:5:7: error: node 'Main/Shout' raised OSError: [Errno 9] Bad file descriptor" in err, err
    assert ("warning: a plugin closed file descriptor 1 (stdout) during the run out of btrun's sight (not through "
            "os.close: C code); btrun's narrative and summary went to a copy of it, and it is open again") in err
    assert last["status"] == "FAILURE" and [e["node"] for e in last["plugin_errors"]] == ["Main/Shout"]
    if as_json:
        data = json.loads(out[out.index("{"):])
        assert data["status"] == "FAILURE" and [e["node"] for e in data["plugin_errors"]] == ["Main/Shout"]
    else:
        assert "outcome: tree returned FAILURE" in out and "Shout failed" in out, out
