"""Fuzzing every reader of outside input (hypothesis): tree files (XML, YAML, includes), the
script lexer/parser/evaluator, scenarios, campaign plans, traces, `.btlog` and `.db3` logs, a
campaign's `runs.csv`, and the two network readers: the Groot2 publisher's request handler (any
frames in: a reply or an error reply out, in our words) and `serve-sim`'s MAVLink reader (any bytes
and any field values in: refused with a MAVLink result code where the protocol has one, the
simulated vehicle lives on).

Inputs are structure-aware (trees built from real node IDs, includes aimed inside and outside
the root, scripts from the language's tokens) and byte or line mutations of real files (the
corpus in `../shared/corpus/btcpp/`, `trees/`, `scenarios/`, `campaigns/`).  Each input must
end in success or a located bt_interp error (what the CLI turns into exit 0, 1 or 2: never an
internal error), print no raw control character, open no file outside the root (an audit hook;
the secret next to the root is never opened) and stay small (a tracemalloc peak).

Profiles: CI runs a bounded, derandomised one (about a minute in all); `FUZZ_LONG=1` runs many
more examples with fresh randomness (`python tests/fuzz_long.py TARGET 600`: rounds of them for ten
minutes).  An input that ever failed is kept under
`tests/data/fuzz/<target>/` and replayed by `test_fuzz_corpus` (with `FUZZ_SAVE=1`, a failing
input found here is written there).
"""

from __future__ import annotations

import glob
import hashlib
import json
import os
import sys
import tracemalloc
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bt_interp import formats
from bt_interp.core.errors import BTError
from bt_interp.engine.registry import Registry

REPO = Path(__file__).resolve().parent.parent
CORPUS_DIR = Path(__file__).resolve().parent / "data" / "fuzz"
LONG = bool(os.environ.get("FUZZ_LONG"))
#: under FUZZ_LONG, each target runs this many times its CI examples (FUZZ_MULT=4 for short rounds in a loop)
LONG_MULT = int(os.environ.get("FUZZ_MULT", "40"))
SAVE = bool(os.environ.get("FUZZ_SAVE")) or LONG
CANARY = "FUZZ-CANARY-91b2"


def profile(ci_examples: int):
    return settings(max_examples=ci_examples * LONG_MULT if LONG else ci_examples, deadline=None,
                    derandomize=not LONG, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.filter_too_much, HealthCheck.function_scoped_fixture])


# -- the sandbox: a root with files to include, a secret beside it -----------------------------
BASE = Path(os.environ.get("TMPDIR", "/tmp")) / f"bt_fuzz_{os.getpid()}"
ROOT = BASE / "root"
SECRET = BASE / "secret.xml"


def _sandbox() -> None:
    if ROOT.is_dir():
        return
    (ROOT / "sub").mkdir(parents=True)
    SECRET.write_text(f'<root BTCPP_format="4"><BehaviorTree ID="S"><{CANARY}/></BehaviorTree></root>\n{CANARY}\n')
    (ROOT / "inc.xml").write_text('<root BTCPP_format="4"><BehaviorTree ID="Inc"><AlwaysSuccess/></BehaviorTree></root>\n')
    (ROOT / "sub" / "inc.yaml").write_text("trees:\n  IncY:\n    AlwaysFailure\n")
    (ROOT / "link.xml").symlink_to(SECRET)
    (ROOT / ".env").write_text(f"TOKEN={CANARY}\n")


@pytest.fixture(scope="module", autouse=True)
def sandbox():
    _sandbox()
    yield
    import shutil
    shutil.rmtree(BASE, ignore_errors=True)
    for pub, _tree in _PUBS.values():
        pub.close()
    _PUBS.clear()


_opened: list[str] = []
_watch = [False]


def _audit(event: str, args: tuple) -> None:
    if _watch[0] and event == "open" and isinstance(args[0], (str, bytes, os.PathLike)):
        _opened.append(os.fsdecode(args[0]))


sys.addaudithook(_audit)


def _check_text(text: str) -> None:
    assert CANARY not in text
    for ch in text:
        assert ch in "\n\t" or not (ord(ch) < 32 or 0x7f <= ord(ch) < 0xa0), repr(ch)


def guarded(target: str, data: bytes, fn) -> None:
    """Run `fn()`: it may succeed or raise a located BTError; anything else fails the case (and,
    with FUZZ_SAVE, keeps the input under tests/data/fuzz/<target>/)."""
    _sandbox()
    _opened.clear()
    tracemalloc.start()
    _watch[0] = True
    try:
        try:
            fn()
        except BTError as exc:
            for d in exc.diagnostics:
                assert d.loc is not None, d
                _check_text(d.format())
                json.dumps(d.as_dict())
        finally:
            _watch[0] = False
        peak = tracemalloc.get_traced_memory()[1]
        assert peak < 200e6, f"peak memory {peak / 1e6:.0f} MB"
        real_secret = os.path.realpath(SECRET)
        for p in _opened:
            real = os.path.realpath(p)
            assert real != real_secret, "the secret outside the root was opened"
            assert not real.startswith(str(BASE.resolve()) + os.sep) or real.startswith(str(ROOT.resolve())), real
            assert not real.startswith("/proc/") and not real.startswith("/dev/"), real
    except BaseException:
        if SAVE:
            d = CORPUS_DIR / target
            d.mkdir(parents=True, exist_ok=True)
            (d / hashlib.sha256(data).hexdigest()[:16]).write_bytes(data)
        raise
    finally:
        tracemalloc.stop()
        _watch[0] = False


# -- targets -------------------------------------------------------------------------------------
_REGISTRY = Registry()


def tree_target(data: bytes, suffix: str = ".xml") -> None:
    """validate (includes resolved inside ROOT), then load and tick what validates."""
    from bt_interp.api import build
    from bt_interp.cli import validate_file
    path = ROOT / f"fuzz{suffix}"
    path.write_bytes(data)

    def run():
        diags = validate_file(str(path), _REGISTRY)
        for d in diags:
            assert d.loc is not None
            _check_text(d.format())
        if any(d.severity == "error" for d in diags):
            return
        doc = formats.load_file(str(path))
        for fmt in ("xml", "yaml"):  # whatever convert writes loads back
            formats.parse(formats.dumps(doc, fmt), format=fmt)
        tree = build(doc, _REGISTRY)
        for _ in range(3):
            tree.tick()
        tree.halt()
    guarded("yaml" if suffix == ".yaml" else "xml", data, run)


def script_target(data: bytes) -> None:
    from bt_interp.script import DictEnv, compile_script
    source = data.decode("utf-8", "replace")

    def run():
        from bt_interp.core.model import SourceLoc
        script = compile_script(source, SourceLoc(None, 1, 1, text=source))
        env = DictEnv({"x": 1.0, "s": "ab", "flag": True})
        for _ in range(3):
            script.run(env)
    guarded("script", data, run)


def scenario_target(data: bytes) -> None:
    from bt_interp.backends.sim import Simulator
    from bt_interp.backends.sim.scenario import load_scenario
    path = ROOT / "scenario.yaml"
    path.write_bytes(data)

    def run():
        sc = load_scenario(str(path))
        Simulator(sc, seed=1)
    guarded("scenario", data, run)


def plan_target(data: bytes) -> None:
    from bt_interp.campaign import load_plan
    path = ROOT / "plan.yaml"
    path.write_bytes(data)

    def run():
        plan = load_plan(str(path))
        if len(plan.data.get("faults", {}).get("kinds", []) or []) * 1 < 50 and \
                int((plan.data.get("samples") or {}).get("count", 0)) <= 20:
            plan.expand()
    guarded("plan", data, run)


def trace_target(data: bytes) -> None:
    from bt_interp.render.draw import statuses_from_trace
    from bt_interp.render.narrative import replay
    from bt_interp.engine.trace import read_jsonl
    path = ROOT / "trace.jsonl"
    path.write_bytes(data)

    def run():
        records = read_jsonl(str(path))
        lines: list[str] = []
        replay(records, lines.append)
        statuses_from_trace(records)
        for line in lines:
            _check_text(line)
    guarded("trace", data, run)


def btlog_target(data: bytes) -> None:
    """`btrun replay X.btlog`: read, expand the tree, narrate; a BtLogError is the clear error
    the CLI prints (exit 2)."""
    from bt_interp.groot.btlog import BtLogError, btlog_records, read_btlog
    from bt_interp.render.narrative import replay
    path = ROOT / "fuzz.btlog"
    path.write_bytes(data)

    def run():
        try:
            records = btlog_records(read_btlog(str(path)), file=str(path))
        except BtLogError as exc:
            _check_text(str(exc)[:2000])
            return
        lines: list[str] = []
        replay(records, lines.append)
        for line in lines:
            _check_text(line)
    guarded("btlog", data, run)


_LOG_TREE = None


def db3_target(data: bytes) -> None:
    """`btrun TREE --log X.db3` on a file that is there: judged (`check_log_file`), then written
    as BT.CPP's logger writes it; a LogFileError is the clear error the CLI prints (exit 2)."""
    import sqlite3

    from bt_interp import loads
    from bt_interp.groot.sqlite import LogFileError, SqliteLogger, check_log_file
    global _LOG_TREE
    if _LOG_TREE is None:
        _LOG_TREE = loads('<root BTCPP_format="4"><BehaviorTree ID="T"><Sequence><AlwaysSuccess/>'
                          '<AlwaysFailure/></Sequence></BehaviorTree></root>')
    path = ROOT / "fuzz.db3"
    for leftover in (path, ROOT / "fuzz.db3-journal"):
        leftover.unlink(missing_ok=True)
    path.write_bytes(data)

    def run():
        try:
            check_log_file(str(path))
            with SqliteLogger(_LOG_TREE, str(path)):
                _LOG_TREE.tick()
                _LOG_TREE.halt()
        except LogFileError as exc:
            _check_text(str(exc)[:2000])
            return
        con = sqlite3.connect(path)
        try:
            assert con.execute("SELECT COUNT(*) FROM Definitions").fetchone()[0] == 1
        finally:
            con.close()
    guarded("db3", data, run)


def runs_csv_target(data: bytes) -> None:
    """A campaign's resume over a `runs.csv` it finds: every row it keeps is one btrun wrote (its
    digest matches, it parses strictly and agrees with itself); anything else is flown again, a
    file it cannot read is a located LoadError (exit 2)."""
    from bt_interp.campaign.results import ResultsTable, check_row
    d = ROOT / "campaign"
    d.mkdir(exist_ok=True)
    (d / "runs.csv").write_bytes(data)

    def run():
        table = ResultsTable(d, _CSV_COLS)
        found = table.resume()
        for key, row in found.items():
            assert check_row(row, _CSV_COLS) == "" and row["key"] == key
            assert isinstance(row["passed"], bool)
        table.keep(found.values())
        again = ResultsTable(d, _CSV_COLS).resume()      # what it kept reads back the same
        assert again.keys() == found.keys()
    guarded("runs_csv", data, run)


# -- the Groot2 request reader ---------------------------------------------------------------------
#: one publisher read-only, one with --groot-control, each on a tree of its own (ticked between requests)
_PUBS: dict[bool, tuple] = {}
GROOT_TREE = """<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence>
      <Script code="n := 1; s := 'x'"/>
      <Fallback><AlwaysFailure/><SubTree ID="Sub" v="{n}"/></Fallback>
      <Inverter><ScriptCondition code="n == 2"/></Inverter>
      <SetBlackboard output_key="k" value="{s}"/>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Sub">
    <Sequence><ScriptCondition code="v == 1"/><AlwaysSuccess/></Sequence>
  </BehaviorTree>
</root>"""


def _publisher(control: bool):
    if control not in _PUBS:
        import socket

        from bt_interp import ManualClock, loads
        from bt_interp.groot import Publisher
        tree = loads(GROOT_TREE, clock=ManualClock())
        for _ in range(200):
            a, b = socket.socket(), socket.socket()
            try:
                a.bind(("127.0.0.1", 0))
                port = a.getsockname()[1]
                b.bind(("127.0.0.1", port + 1))
                break
            except OSError:
                continue
            finally:
                a.close()
                b.close()
        _PUBS[control] = (Publisher(tree, port, control=control), tree)
    return _PUBS[control]


def groot_frames(data: bytes) -> list[list[bytes]]:
    """The requests a kept input holds: records of (number of parts: 1 byte, then each part: its
    length in 3 bytes little-endian and its bytes); a truncated record ends the list."""
    out, i = [], 0
    while i < len(data):
        n, i, parts = data[i], i + 1, []
        for _ in range(n):
            if i + 3 > len(data):
                return out
            size = int.from_bytes(data[i:i + 3], "little")
            parts.append(data[i + 3:i + 3 + size])
            i += 3 + size
        out.append(parts)
    return out


def groot_bytes(requests: list[list[bytes]]) -> bytes:
    return b"".join(bytes([len(r)]) + b"".join(len(p).to_bytes(3, "little") + p for p in r) for r in requests)


def _check_groot_reply(pub, request: list[bytes], reply) -> None:
    from bt_interp.groot import protocol as P
    assert isinstance(reply, list) and reply and all(isinstance(p, bytes) for p in reply), reply
    if reply[0] == b"error":
        assert len(reply) == 2 and 0 < len(reply[1]) <= 1000, reply
        text = reply[1].decode("ascii")                   # our own words, never the request's bytes
        _check_text(text)
        assert "internal error" not in text, text
        return
    assert len(request[0]) == P.HEADER_SIZE
    assert reply[0] == bytes([P.PROTOCOL_ID]) + request[0][1:] + pub.uuid, (request[0], reply[0])


def groot_target(data: bytes) -> None:
    """Groot2's requests (`Publisher.handle`, what the REP socket hands it) to a read-only publisher and to
    one under --groot-control, the tree ticked between them: every request gets its reply or an error
    reply, never an exception; read-only, no hook is ever inserted and no result decided."""
    requests = groot_frames(data)

    def run():
        for control in (False, True):
            pub, tree = _publisher(control)
            decided = tree.hook_decision_count
            try:
                for parts in requests:
                    _check_groot_reply(pub, parts, pub.handle(parts))
                    with pub._lock:       # a breakpoint would wait for Groot2: let it pass
                        for table in (pub._pre, pub._post):
                            for hook in table.values():
                                if hook.mode == 0:
                                    hook.enabled = False
                    tree.tick()
                if not control:
                    assert not pub._pre and not pub._post and tree.hook_decision_count == decided
                assert len(pub.handle([b"\x02S\x01\x00\x00\x00"])[1]) == len(pub._status)   # still serving
            finally:
                pub.remove_all_hooks()
                pub._recording = False
                tree.halt()
    guarded("groot", data, run)


# -- serve-sim's MAVLink reader ----------------------------------------------------------------------
_MAV: dict[str, object] = {}


class _Link:
    """serve-sim's byte transport in memory (the bytes a TCP peer would deliver, 4 KiB a read)."""

    def __init__(self, data: bytes) -> None:
        self.inbox = [data[i:i + 4096] for i in range(0, len(data), 4096)]
        self.out = bytearray()

    def recv(self) -> bytes:
        return self.inbox.pop(0) if self.inbox else b""

    def write(self, data: bytes) -> None:
        self.out += data

    def fileno(self) -> None:
        return None

    def close(self) -> None:
        pass


def _mav():
    if not _MAV:
        pytest.importorskip("pymavlink")
        from bt_interp.backends.mavlink.protocol import dialect
        from bt_interp.backends.sim import load_scenario
        _MAV["D"] = dialect()
        _MAV["scenario"] = load_scenario("nominal")
    return _MAV["D"], _MAV["scenario"]


def mavlink_target(data: bytes) -> None:
    """Bytes from a ground station into `btrun serve-sim`'s vehicle (`SimServer.poll`: pymavlink's
    parser, then the command handler), then vehicle time: no exception escapes, every COMMAND_LONG /
    COMMAND_INT for this vehicle is answered with a COMMAND_ACK carrying a MAVLink result code, what the
    vehicle sends is well-formed MAVLink 2, one with a parameter not finite is DENIED, the simulated vehicle's state stays finite and it flies on
    and still obeys a good command."""
    import math

    from bt_interp.backends.mavlink import SimServer
    from bt_interp.backends.mavlink.protocol import RESULT_DENIED, RESULT_NAMES
    D, scenario = _mav()

    def run():
        wall = [0.0]
        link = _Link(data)
        server = SimServer(scenario, "tcpin:127.0.0.1:0", transport=link, wall=lambda: wall[0],
                           log=lambda line: _check_text(line), seed=1)
        # then a good command, after enough bytes for any frame the input left open to end
        gcs = D.MAVLink(None, srcSystem=255, srcComponent=190)
        good = [b"\x00" * 300, D.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(gcs)]
        ref = D.MAVLink(None)                          # what the vehicle's parser sees in the same bytes
        ref.robust_parsing = True
        expected, denied = [], []
        for chunk in link.inbox + good:
            for m in ref.parse_buffer(chunk) or []:
                if m.get_type() in ("COMMAND_LONG", "COMMAND_INT") and m.target_system in (0, 1):
                    params = [m.param1, m.param2, m.param3, m.param4] + (
                        [m.param5, m.param6, m.param7] if m.get_type() == "COMMAND_LONG" else [m.z])
                    expected.append(m.command)
                    denied.append(not all(math.isfinite(p) for p in params))
        while link.inbox:
            server.poll()
        for _ in range(10):
            wall[0] += 0.1
            server.step()
            server.poll()
        link.inbox += good
        while link.inbox:
            server.poll()
        v = server.sim.vehicle
        assert server.armed and server.sim.time > 0
        for value in (v._x, v._y, v._depth, v._heading, v._speed, v._battery):
            assert math.isfinite(value), (v._x, v._y, v._depth, v._heading, v._speed, v._battery)
        out = D.MAVLink(None)
        out.robust_parsing = False
        sent = out.parse_buffer(bytes(link.out)) or []
        assert all(m.get_type() != "BAD_DATA" for m in sent)
        acks = [m for m in sent if m.get_type() == "COMMAND_ACK"]
        assert [a.command for a in acks] == expected and expected[-1] == 400, ([a.command for a in acks], expected)
        assert all(a.result in RESULT_NAMES for a in acks) and acks[-1].result == 0
        for ack, bad in zip(acks, denied):     # a command with a parameter not finite: DENIED, never acted on
            assert ack.result == RESULT_DENIED or not bad, (ack, bad)
    guarded("mavlink", data, run)


TARGETS = {"xml": tree_target, "yaml": lambda d: tree_target(d, ".yaml"), "script": script_target,
           "scenario": scenario_target, "plan": plan_target, "trace": trace_target, "btlog": btlog_target,
           "db3": db3_target, "runs_csv": runs_csv_target, "groot": groot_target,
           "mavlink": mavlink_target}


# -- inputs ----------------------------------------------------------------------------------------
def _files(pattern: str) -> list[bytes]:
    return [Path(p).read_bytes() for p in sorted(glob.glob(pattern, recursive=True)) if os.path.isfile(p)]


XML_SEEDS = _files("/work/shared/corpus/btcpp/*.xml") or _files(str(REPO / "tests/data/**/*.xml"))
XML_SEEDS += _files(str(REPO / "trees/**/*.xml"))
YAML_SEEDS = _files(str(REPO / "trees/**/*.yaml"))
SCENARIO_SEEDS = _files(str(REPO / "scenarios/*.yaml"))
PLAN_SEEDS = _files(str(REPO / "campaigns/*.yaml"))

TOKENS = [b"<include path=\"../secret.xml\"/>", b"<include path=\"link.xml\"/>", b"<include path=\"/proc/self/environ\"/>",
          b"<include path=\".env\"/>", b"<include path=\"inc.xml\"/>", b"<include path=\"/dev/zero\"/>",
          b"<!DOCTYPE r [<!ENTITY e SYSTEM \"file:///etc/passwd\">]>", b"&e;", b"&#27;", b"&#10;::add-mask::x",
          b"\x00", b"\x1b[2J", b"\r", b"]]>", b"<![CDATA[", b"<SubTree ID=\"T\"/>", b"<Repeat num_cycles=\"-1\">",
          b"{x}", b"\"", b"'", b"<", b">", b"/>", b"\xff\xfe", b"\xc3", b"*a", b"&a ", b"!!python/object:os.system",
          b"\n---\n", b"includes: [../secret.xml]\n", b"  - SubTree: {ID: T}\n", b"code=\"" + b"(" * 60 + b"\"",
          b".nan", b".inf", b"-1", b"1e400", b"99999999999999999999", b"[", b"{", b"\t"]


@st.composite
def mutated(draw, seeds: list[bytes]):
    data = bytearray(draw(st.sampled_from(seeds)))
    for _ in range(draw(st.integers(1, 6))):
        op = draw(st.integers(0, 4))
        pos = draw(st.integers(0, len(data))) if data else 0
        if op == 0 and data:
            data[min(pos, len(data) - 1)] = draw(st.integers(0, 255))
        elif op == 1:
            data[pos:pos] = draw(st.sampled_from(TOKENS))
        elif op == 2:
            data[pos:pos] = draw(st.binary(max_size=8))
        elif op == 3 and data:
            end = draw(st.integers(pos, min(len(data), pos + 200)))
            del data[pos:end]
        else:
            end = draw(st.integers(pos, min(len(data), pos + 200)))
            data[pos:pos] = data[pos:end]
    return bytes(data)


_IDS = sorted(nt.id for nt in _REGISTRY)[:80] + ["SubTree", "Unknown", "Script", "Sleep", "Repeat"]
_VALUES = st.one_of(st.sampled_from(["1", "-1", "0", "{x}", "{=}", "true", "x := x + 1", "1e309", "nan",
                                     "(" * 30, "s:='a'..s", "", "\x1b[31m", "::add-mask::y", "T", "Inc"]),
                    st.text(max_size=12))
_ATTRS = st.sampled_from(["num_cycles", "num_attempts", "msec", "code", "ID", "name", "if", "else",
                          "_skipIf", "_while", "_onSuccess", "value", "key", "_autoremap", "queue"])


@st.composite
def xml_tree(draw):
    def node(depth):
        tag = draw(st.sampled_from(_IDS))
        attrs = draw(st.dictionaries(_ATTRS, _VALUES, max_size=3))
        a = "".join(f' {k}="{_esc(v)}"' for k, v in attrs.items())
        kids = [] if depth > 4 else [node(depth + 1) for _ in range(draw(st.integers(0, 3)))]
        return f"<{tag}{a}/>" if not kids else f"<{tag}{a}>{''.join(kids)}</{tag}>"
    incs = draw(st.lists(st.sampled_from(["inc.xml", "sub/inc.yaml", "../secret.xml", "link.xml", ".env",
                                          str(SECRET), "/proc/self/environ", "/dev/zero", "sub", "nope.xml",
                                          "fuzz.xml", "file:///etc/passwd"]), max_size=3))
    trees = draw(st.lists(st.sampled_from(["T", "A", "B", "Inc"]), min_size=1, max_size=3, unique=True))
    body = "".join(f'<include path="{i}"/>' for i in incs)
    body += "".join(f'<BehaviorTree ID="{t}">{node(0)}</BehaviorTree>' for t in trees)
    main = draw(st.sampled_from(trees + ["Nope"]))
    return f'<root BTCPP_format="4" main_tree_to_execute="{main}">{body}</root>'.encode()


def _esc(v: str) -> str:
    return v.replace("&", "&amp;").replace("<", "&lt;").replace('"', "&quot;")


@st.composite
def yaml_tree(draw):
    import yaml

    def node(depth):
        nid = draw(st.sampled_from(_IDS))
        attrs = draw(st.dictionaries(_ATTRS, _VALUES, max_size=3))
        kids = [] if depth > 4 else [node(depth + 1) for _ in range(draw(st.integers(0, 3)))]
        if kids:
            attrs["children"] = kids
        return {nid: attrs} if attrs else nid
    data = {"btcpp_format": 4, "trees": {t: node(0) for t in draw(st.lists(st.sampled_from(["T", "A"]),
                                                                           min_size=1, max_size=2, unique=True))}}
    if draw(st.booleans()):
        data["includes"] = draw(st.lists(st.sampled_from(["inc.xml", "../secret.xml", "link.xml", ".env",
                                                          str(SECRET)]), max_size=2))
    return yaml.safe_dump(data, allow_unicode=True).encode()


_SCRIPT_TOKENS = ["x", "s", "flag", "1", "2.5", "'a'", "\"b\"", "+", "-", "*", "/", "..", ":=", "=", "+=", "==",
                  "!=", "<", ">", "&&", "||", "!", "~", "&", "|", "^", "?", ":", "(", ")", ";", " ", "true",
                  "0x1F", "1e308", "nan", "\x00", "\x1b", "s:=s+s", "s:=s..s"]


JSON_VALUES = st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=10),
                           lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=6), c, max_size=4),
                           max_leaves=20)
RECORD_KEYS = ["type", "tick", "time", "path", "node_id", "name", "old", "new", "kind", "detail", "data", "t",
               "x", "y", "depth", "summary", "outcome", "status", "file", "tree", "seed", "faults"]


@st.composite
def trace_lines(draw):
    lines = []
    for _ in range(draw(st.integers(1, 6))):
        rec = draw(st.dictionaries(st.sampled_from(RECORD_KEYS), JSON_VALUES | st.sampled_from(
            ["status", "sim", "run", "summary", "sample", "IDLE", "RUNNING", "SUCCESS", "/T"]), max_size=8))
        if draw(st.booleans()):
            rec["type"] = draw(st.sampled_from(["status", "sim", "run", "summary", "sample", "other"]))
        lines.append(json.dumps(rec) if draw(st.integers(0, 9)) else json.dumps(draw(JSON_VALUES)))
    return ("\n".join(lines) + "\n").encode()


def _real_trace() -> bytes:
    from bt_interp.engine.trace import JsonlTrace
    import io
    buf = io.StringIO()
    from bt_interp import loads
    tree = loads('<root BTCPP_format="4"><BehaviorTree ID="T"><Sequence><AlwaysSuccess/><Sleep msec="1"/>'
                 "</Sequence></BehaviorTree></root>")
    t = JsonlTrace(buf)
    t.record({"type": "run", "file": "t.xml", "tree": "T", "sim": False, "scenario": None, "seed": None, "rate": 10})
    tree.add_listener(t)
    for _ in range(3):
        tree.tick()
    t.record({"type": "summary", "status": "SUCCESS", "outcome": "success", "ticks": 3, "sim_time": None,
              "summary": {"distance": 1.0, "faults": []}, "plugin_errors": []})
    return buf.getvalue().encode()


TRACE_SEEDS = [_real_trace()]


def _real_btlog() -> bytes:
    from bt_interp import loads
    from bt_interp.groot.btlog import FileLogger2
    tree = loads('<root BTCPP_format="4" main_tree_to_execute="T"><BehaviorTree ID="T"><Sequence><AlwaysSuccess/>'
                 '<SubTree ID="S" _autoremap="true"/><Sleep msec="1"/></Sequence></BehaviorTree>'
                 '<BehaviorTree ID="S"><Fallback><AlwaysFailure/><AlwaysSuccess name="x"/></Fallback>'
                 "</BehaviorTree></root>")
    import tempfile
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "seed.btlog")
        with FileLogger2(tree, path):
            for _ in range(3):
                tree.tick()
        return Path(path).read_bytes()


def _real_db3() -> bytes:
    from bt_interp import loads
    from bt_interp.groot.sqlite import SqliteLogger
    tree = loads('<root BTCPP_format="4"><BehaviorTree ID="T"><Sequence><AlwaysSuccess/><Sleep msec="1"/>'
                 "</Sequence></BehaviorTree></root>")
    import tempfile
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "seed.db3")
        with SqliteLogger(tree, path):
            for _ in range(2):
                tree.tick()
        return Path(path).read_bytes()


def _csv_cols() -> list[str]:
    from bt_interp.campaign.results import columns
    return columns(["fault", "inject"], ["abort_latched", "no_plugin_error"])


_CSV_COLS = _csv_cols()


def _real_runs_csv() -> bytes:
    import tempfile

    from bt_interp.campaign.results import ResultsTable
    with tempfile.TemporaryDirectory() as d:
        t = ResultsTable(d, _CSV_COLS)
        t.open()
        for i, (status, fault, verdicts) in enumerate([
                ("ok", "none", {"abort_latched": ("n/a", ""), "no_plugin_error": ("pass", "")}),
                ("ok", "leak", {"abort_latched": ("fail", "never set"), "no_plugin_error": ("pass", "")}),
                ("crash", "leak", {}), ("worker lost", "prop_stuck", {})]):
            passed = status == "ok" and all(v[0] != "fail" for v in verdicts.values())
            t.append({"run_id": f"r{i:05d}", "key": f"{i:016x}", "seed": 1000 + i, "status": status,
                      "outcome": "mission finalised" if status == "ok" else status, "passed": passed,
                      "params": {"fault": fault, "inject": 15.5 if i % 2 else "first_leg"}, "verdicts": verdicts,
                      "reason": "; ".join(f"{k}: {v[1]}" for k, v in verdicts.items() if v[0] == "fail"),
                      "time_to_surface": 12.25 if i == 1 else None, "sim_time": 100.0 + i, "ticks": 1000 + i,
                      "wall_time": 0.5, "collisions": 0, "max_depth_excess": 0.0, "abort_latency_ticks": 1,
                      "content_key": "ab" * 16, "tree_hash": "cd" * 8, "plugins_hash": "ef" * 8,
                      "bt_interp_version": "0.1.0+src.0"})
        t.close()
        return (Path(d) / "runs.csv").read_bytes()


BTLOG_SEEDS = [_real_btlog()]
DB3_SEEDS = [_real_db3()]
CSV_SEEDS = [_real_runs_csv()]
CSV_TOKENS = [b"FALSE", b"TRUE", b"false", b"1", b"nan", b"inf", b"1e999", b"\xef\xbc\x91", b"[" * 40, b"{\"a\":",
              b"\"", b"\r", b"\n", b",", b"\x00", b"x" * 300, b"r99999", b"pass", b"fail", b"n/a", b"-0"]


@st.composite
def csv_edits(draw):
    """The seed table with cells replaced as a spreadsheet or an editor would."""
    import csv
    import io
    rows = list(csv.reader(io.StringIO(CSV_SEEDS[0].decode())))
    for _ in range(draw(st.integers(1, 4))):
        r = draw(st.integers(0, len(rows) - 1))
        c = draw(st.integers(0, len(rows[r]) - 1))
        rows[r][c] = draw(st.sampled_from(CSV_TOKENS)).decode("utf-8", "replace") if draw(st.booleans()) \
            else rows[r][c].upper()
    buf = io.StringIO()
    csv.writer(buf).writerows(rows)
    return buf.getvalue().encode()


@st.composite
def btlog_structured(draw):
    """A .btlog with a generated tree: SubTrees naming trees through _fullpath (themselves, each
    other, several times), odd UIDs, random transitions."""
    import struct
    names = ["", "A", "B", "C"]
    uid = [0]

    def node(depth):
        uid[0] += 1
        u = draw(st.sampled_from([str(uid[0]), "0", "65535", "65536", "x", "-1", "1e3", str(uid[0])]))
        if depth > 3 or draw(st.integers(0, 3)) == 0:
            if draw(st.booleans()):
                ref = draw(st.sampled_from(names))
                return f'<SubTree ID="{ref or "Main"}" _fullpath="{ref}" _uid="{u}"/>'
            return f'<AlwaysSuccess _uid="{u}"/>'
        kids = "".join(node(depth + 1) for _ in range(draw(st.integers(0, 3))))
        return f'<Sequence _uid="{u}">{kids}</Sequence>'
    trees = "".join(f'<BehaviorTree ID="{n or "Main"}" _fullpath="{n}">{node(0)}</BehaviorTree>'
                    for n in draw(st.lists(st.sampled_from(names), min_size=1, max_size=4, unique=True)))
    xml = f'<root BTCPP_format="4">{trees}</root>'.encode()
    body = b"".join((t & 0xFFFFFFFFFFFF).to_bytes(6, "little") + struct.pack("<HB", u, c) for t, u, c in draw(
        st.lists(st.tuples(st.integers(0, 2 ** 48 - 1), st.integers(0, uid[0] + 1), st.integers(0, 5)), max_size=30)))
    return (b"BTCPP4-FileLogger2\x01" + struct.pack("<i", len(xml)) + xml + struct.pack("<q", draw(
        st.integers(-2 ** 63, 2 ** 63 - 1))) + body + draw(st.binary(max_size=8)))


_GROOT_KINDS = b"TSBIRNUDAXrtZ\x00\xff"
_GROOT_VALUES = st.one_of(st.integers(-2, 14), st.sampled_from([65535, 65536, 2 ** 63, -2 ** 63, 10 ** 30]),
                          st.booleans(), st.none(), st.floats(), st.sampled_from(
                              ["SUCCESS", "FAILURE", "SKIPPED", "IDLE", "RUNNING", "success", "", "1", "\x1b[2J"]),
                          st.lists(st.integers(0, 3), max_size=3))
_HOOK_FIELDS = ["enabled", "uid", "mode", "once", "desired_status", "position", "remove_when_done"]


@st.composite
def groot_hook(draw):
    hook = {"enabled": True, "uid": draw(st.integers(0, 14)), "mode": draw(st.integers(0, 1)), "once": draw(
        st.booleans()), "desired_status": draw(st.sampled_from(["SUCCESS", "FAILURE", "SKIPPED"])),
        "position": draw(st.integers(0, 1)), "remove_when_done": draw(st.booleans())}
    for _ in range(draw(st.integers(0, 2))):
        field = draw(st.sampled_from(_HOOK_FIELDS))
        if draw(st.booleans()):
            hook[field] = draw(_GROOT_VALUES)
        else:
            hook.pop(field, None)
    return hook


GROOT_PAYLOAD_TOKENS = [b"[" * 3000, b"{\"a\":" * 2000, b"1" * 5000, b"-" + b"9" * 30, b"NaN", b"Infinity",
                        b"1e400", b"\xff\xfe", b"\xc3", b"start", b"stop", b"Main;Sub::5", b"Main;" * 2000,
                        b"", b"\x00", b'{"uid": 1e999, "position": 0}', b'{"uid": "1", "position": 0}']


@st.composite
def groot_request(draw):
    kind = draw(st.sampled_from(list(_GROOT_KINDS)))
    header = bytes([draw(st.sampled_from([2, 2, 2, 1, 0, 255])), kind]) + draw(st.integers(0, 2 ** 32 - 1)).to_bytes(
        4, "little")
    if draw(st.integers(0, 9)) == 0:
        header = draw(st.binary(max_size=9))
    payloads = draw(st.lists(st.one_of(
        groot_hook().map(lambda h: json.dumps(h).encode()),
        st.lists(groot_hook(), max_size=3).map(lambda h: json.dumps(h).encode()),
        JSON_VALUES.map(lambda v: json.dumps(v).encode()),
        st.sampled_from(GROOT_PAYLOAD_TOKENS), st.binary(max_size=40)), max_size=draw(st.sampled_from([1, 1, 2, 6]))))
    return [header, *payloads]


GROOT_SEEDS = [groot_bytes([[b"\x02T\x01\x00\x00\x00"], [b"\x02S\x02\x00\x00\x00"], [b"\x02B\x03\x00\x00\x00", b"Main;Sub::5"],
                            [b"\x02I\x04\x00\x00\x00", json.dumps({"enabled": True, "uid": 2, "mode": 1, "once": False,
                                                                  "desired_status": "SUCCESS", "position": 0}).encode()],
                            [b"\x02D\x05\x00\x00\x00"], [b"\x02r\x06\x00\x00\x00", b"start"], [b"\x02t\x07\x00\x00\x00"],
                            [b"\x02R\x08\x00\x00\x00", b'{"uid": 2, "position": 0}'], [b"\x02A\x09\x00\x00\x00"]])]


#: what a ground station sends serve-sim, and the commands it answers
MAV_MESSAGES = ["COMMAND_LONG", "COMMAND_INT", "SET_MODE", "PARAM_SET", "PARAM_REQUEST_READ", "PARAM_REQUEST_LIST",
                "SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT", "HEARTBEAT", "MISSION_REQUEST_LIST",
                "MANUAL_CONTROL", "STATUSTEXT"]
MAV_COMMANDS = [176, 400, 181, 183, 42424, 511, 512, 520, 178, 0, 65535]
_INT_RANGES = {"uint8_t": (0, 255), "int8_t": (-128, 127), "uint16_t": (0, 65535), "int16_t": (-32768, 32767),
               "uint32_t": (0, 2 ** 32 - 1), "int32_t": (-2 ** 31, 2 ** 31 - 1), "uint64_t": (0, 2 ** 64 - 1),
               "int64_t": (-2 ** 63, 2 ** 63 - 1)}
_MAV_FLOATS = st.one_of(st.floats(width=32), st.sampled_from([float("nan"), float("inf"), -float("inf"), 3.4e38,
                                                               -3.4e38, 1e-45, 0.0, 1.0, 2.0, 4.0, 9.0, 19.0, 21.0]))


@st.composite
def mav_message(draw):
    D, _ = _mav()
    name = draw(st.sampled_from(MAV_MESSAGES + ["COMMAND_LONG", "COMMAND_LONG", "COMMAND_INT"]))
    cls = getattr(D, f"MAVLink_{name.lower()}_message")
    args = []
    for field, kind in zip(cls.fieldnames, cls.fieldtypes):
        length = cls.array_lengths[cls.ordered_fieldnames.index(field)]
        if kind == "char":
            v = draw(st.one_of(st.sampled_from([b"FS_GCS_ENABLE", b"FS_GCS_TIMEOUT", b"SYSID_MYGCS", b"FS_LEAK_ENABLE",
                                                b"RELAY1_FUNCTION", b"BT {\"kind\":"]), st.binary(max_size=length)))
            v = v[:length]
        elif kind in ("float", "double"):
            v = draw(_MAV_FLOATS)
        elif field in ("target_system", "target_component"):
            v = draw(st.sampled_from([0, 1, 1, 1, 2, 255]))
        elif field == "command":
            v = draw(st.sampled_from(MAV_COMMANDS))
        elif field == "custom_mode":
            v = draw(st.one_of(st.sampled_from([0, 2, 3, 4, 9, 16, 19, 21]), st.integers(0, 2 ** 32 - 1)))
        else:
            lo, hi = _INT_RANGES[kind]
            v = draw(st.one_of(st.integers(lo, hi), st.sampled_from([lo, hi, min(max(0, lo), hi), min(1, hi)])))
        args.append([v] * length if length and kind != "char" else v)
    floats = [i for i, kind in enumerate(cls.fieldtypes) if kind == "float"]
    if floats and draw(st.integers(0, 2)) == 0:      # one parameter not finite: the classic
        args[draw(st.sampled_from(floats))] = draw(st.sampled_from([float("nan"), float("inf"), -float("inf")]))
    msg = cls(*args)
    gcs = D.MAVLink(None, srcSystem=draw(st.sampled_from([255, 255, 1, 0])), srcComponent=190)
    if draw(st.integers(0, 9)) == 0:
        gcs.WIRE_PROTOCOL_VERSION = "1.0"
    return msg.pack(gcs, force_mavlink1=draw(st.integers(0, 9)) == 0)


@st.composite
def mav_stream(draw):
    """Messages a ground station might send, some damaged (a byte changed, cut, noise between)."""
    out = bytearray()
    for _ in range(draw(st.integers(1, 8))):
        frame = bytearray(draw(mav_message()))
        if draw(st.integers(0, 5)) == 0 and frame:
            frame[draw(st.integers(0, len(frame) - 1))] = draw(st.integers(0, 255))
        if draw(st.integers(0, 7)) == 0:
            del frame[draw(st.integers(0, len(frame))):]
        out += frame
        if draw(st.integers(0, 5)) == 0:
            out += draw(st.one_of(st.binary(max_size=20), st.sampled_from([b"\xfd", b"\xfe", b"\xfd\xff" * 10])))
    return bytes(out)


def _mav_seed() -> bytes:
    D, _ = _mav()
    gcs = D.MAVLink(None, srcSystem=255, srcComponent=190)
    msgs = [D.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3), D.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0),
            D.MAVLink_command_long_message(1, 1, 176, 0, 1, 4, 0, 0, 0, 0, 0),
            D.MAVLink_set_position_target_local_ned_message(0, 1, 1, 1, 0b110111111000, 20, 5, 3, 0, 0, 0, 0, 0, 0, 0, 0),
            D.MAVLink_param_set_message(1, 1, b"FS_GCS_TIMEOUT", 2.5, 9), D.MAVLink_param_request_list_message(1, 1),
            D.MAVLink_command_int_message(1, 1, 6, 176, 0, 0, 1, 2, 0, 0, 0, 0, 0),
            D.MAVLink_set_mode_message(1, 1, 9), D.MAVLink_command_long_message(1, 1, 181, 0, 0, 1, 0, 0, 0, 0, 0)]
    return b"".join(m.pack(gcs) for m in msgs)


# -- the tests -----------------------------------------------------------------------------------
@profile(250)
@given(mutated(XML_SEEDS))
def test_fuzz_xml_mutations(data):
    tree_target(data)


@profile(150)
@given(xml_tree())
def test_fuzz_xml_structured(data):
    tree_target(data)


@profile(150)
@given(st.one_of(mutated(YAML_SEEDS), yaml_tree()))
def test_fuzz_yaml(data):
    tree_target(data, ".yaml")


@profile(600)
@given(st.one_of(st.lists(st.sampled_from(_SCRIPT_TOKENS), max_size=40).map(lambda t: "".join(t).encode()),
                 st.binary(max_size=60)))
def test_fuzz_script(data):
    script_target(data)


@profile(150)
@given(mutated(SCENARIO_SEEDS))
def test_fuzz_scenario(data):
    scenario_target(data)


@profile(60)
@given(mutated(PLAN_SEEDS))
def test_fuzz_plan(data):
    plan_target(data)


@profile(300)
@given(st.one_of(mutated(TRACE_SEEDS), trace_lines(), st.binary(max_size=200)))
def test_fuzz_trace(data):
    trace_target(data)


@profile(200)
@given(st.one_of(mutated(BTLOG_SEEDS), btlog_structured(), st.binary(max_size=64)))
def test_fuzz_btlog(data):
    btlog_target(data)


@profile(60)
@given(st.one_of(mutated(DB3_SEEDS), st.binary(max_size=200)))
def test_fuzz_db3(data):
    db3_target(data)


@profile(150)
@given(st.one_of(mutated(CSV_SEEDS), csv_edits()))
def test_fuzz_runs_csv(data):
    runs_csv_target(data)


@profile(150)
@given(st.one_of(st.lists(groot_request(), min_size=1, max_size=6).map(groot_bytes), mutated(GROOT_SEEDS)))
def test_fuzz_groot_requests(data):
    groot_target(data)


@profile(80)
@given(st.one_of(mav_stream(), st.deferred(lambda: mutated([_mav_seed()])), st.binary(max_size=300)))
def test_fuzz_mavlink_commands(data):
    mavlink_target(data)


KEPT = sorted(glob.glob(str(CORPUS_DIR / "*" / "*")))


@pytest.mark.parametrize("path", KEPT, ids=lambda p: "/".join(Path(p).parts[-2:]))
def test_fuzz_corpus(path):
    """Every input that ever failed, replayed."""
    TARGETS[Path(path).parent.name](Path(path).read_bytes())


def test_the_corpus_is_replayed():
    assert {Path(p).parent.name for p in KEPT} == set(TARGETS)
