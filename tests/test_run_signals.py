"""How runs end from outside: SIGINT, SIGTERM and SIGHUP halt the tree (its cleanup runs), the trace
ends with a summary naming the signal, and the exit code is 128 + the signal; a closed stdout
does not stop a run; a campaign stopped by a signal ends its workers quietly and resumes.

The processes signal themselves (a plugin calls os.kill at a set simulated time) or are signalled
when a file says they reached a point, so nothing here depends on timing."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
BTRUN = [sys.executable, "-m", "bt_interp.cli"]
DATA = Path(__file__).parent / "data" / "campaign"

SELF_KILL = '''
import os, signal
from pathlib import Path

def register(reg):
    @reg.action("SignalSelf")
    def signal_self(clock, at: float, sig: str, log: str):
        try:
            while clock.now() < at:
                yield
            os.kill(os.getpid(), getattr(signal, sig))
            while True:
                yield
        finally:
            Path(log).write_text("cleanup ran at %.1f" % clock.now())
        return True
'''

TREE = '''<root BTCPP_format="4" main_tree_to_execute="M">
  <BehaviorTree ID="M">
    <Sequence>
      <SignalSelf at="2.0" sig="{sig}" log="{log}"/>
    </Sequence>
  </BehaviorTree>
</root>
'''


def assert_complete_trace(path) -> list[dict]:
    recs = [json.loads(line) for line in Path(path).read_text(encoding="utf-8").splitlines()]
    assert recs and recs[0]["type"] == "run" and recs[-1]["type"] == "summary", recs[-1:]
    return recs


def default_signals() -> None:
    """In a child: SIGINT as in a terminal, even when pytest runs as a background job (which
    inherits SIGINT ignored, and btrun rightly keeps an inherited ignore)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def run(args, **kw):
    return subprocess.run(BTRUN + args, capture_output=True, text=True, cwd=REPO, timeout=300,
                          preexec_fn=default_signals, **kw)


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM", "SIGHUP"])
@pytest.mark.parametrize("sim", [True, False])
def test_a_signal_halts_the_tree_writes_the_summary_and_exits_128_plus_n(tmp_path, sig, sim):
    (tmp_path / "p.py").write_text(SELF_KILL)
    log = tmp_path / "log"
    tree = tmp_path / "t.xml"
    tree.write_text(TREE.format(sig=sig, log=log))
    trace = tmp_path / "t.jsonl"
    r = run([str(tree), "--plugin", str(tmp_path / "p.py"), "--no-default-plugins", "--trace", str(trace),
             "--rate", "20" if sim else "200"] + (["--sim"] if sim else []))
    n = int(getattr(signal, sig))
    assert r.returncode == 128 + n, r.stderr
    assert "Traceback" not in r.stderr
    assert f"interrupted by {sig}: the tree was halted; the trace {trace} is complete" in r.stderr
    assert "outcome: interrupted" in r.stdout
    assert log.read_text().startswith("cleanup ran")            # the action's finally ran: it was halted
    recs = assert_complete_trace(trace)
    assert recs[-1]["outcome"] == "interrupted" and recs[-1]["signal"] == sig
    halts = [x for x in recs if x["type"] == "status" and x["node_id"] == "SignalSelf" and x["new"] == "IDLE"]
    assert len(halts) == 1 and halts[0]["old"] == "RUNNING"


def test_the_api_reports_the_signal_and_its_exit_code(tmp_path):
    from bt_interp.run.runner import RunOptions, run_file
    (tmp_path / "p.py").write_text(SELF_KILL)
    tree = tmp_path / "t.xml"
    tree.write_text(TREE.format(sig="SIGTERM", log=tmp_path / "log"))
    previous = signal.getsignal(signal.SIGTERM)
    res = run_file(RunOptions(file=str(tree), plugins=(str(tmp_path / "p.py"),), default_plugins=False, sim=True))
    assert (res.outcome, res.signal, res.exit_code) == ("interrupted", "SIGTERM", 128 + signal.SIGTERM)
    assert signal.getsignal(signal.SIGTERM) is previous           # the handler is put back


def test_ctrl_c_while_btrun_imports_exits_quietly(tmp_path):
    # a Ctrl-C that lands while `btrun` is still importing its modules: delivered deterministically
    # by a finder that signals the process when click is first imported
    code = f'''
import os, signal, sys
sys.argv = ["{sys.prefix}/bin/btrun", "--version"]
class Finder:
    def find_spec(self, name, path=None, target=None):
        if name == "click":
            os.kill(os.getpid(), signal.SIGINT)
        return None
sys.meta_path.insert(0, Finder())
from bt_interp.cli import main
main()
'''
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=REPO,
                       preexec_fn=default_signals)
    assert (r.returncode, r.stderr, r.stdout) == (130, "interrupted\n", "")


def test_a_closed_stdout_does_not_stop_the_run_nor_lose_the_trace(tmp_path):
    trace = tmp_path / "t.jsonl"
    p = subprocess.Popen(BTRUN + ["trees/auv_mission.xml", "--sim", "--trace", str(trace)], cwd=REPO,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first = p.stdout.readline()                  # `| head -1`: read one line, then go away
    p.stdout.close()
    err = p.stderr.read()
    p.stderr.close()
    assert p.wait(timeout=300) == 0, err         # the mission finalised: the run decides the code
    assert first.strip().startswith("1.")
    assert "Traceback" not in err and "BrokenPipe" not in err and "Exception ignored" not in err
    recs = assert_complete_trace(trace)
    assert recs[-1]["outcome"] == "mission finalised"


GATE = '''
import os, time
from pathlib import Path

def register(reg):
    @reg.condition("TestGate")
    def gate(clock, hold: str, counter: str):
        if clock.now() == 0.0:
            with open(counter, "a") as fh:       # one byte per run, appended: no torn counts
                fh.write("x")
            n = Path(counter).stat().st_size
            while n >= 3 and Path(hold).exists():
                time.sleep(0.005)
        return True
'''


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_a_signal_to_a_campaign_ends_its_workers_quietly_and_it_resumes(tmp_path, sig):
    from bt_interp.campaign import run_campaign
    (tmp_path / "gate.py").write_text(GATE)
    hold, counter = tmp_path / "hold", tmp_path / "count"
    tree = tmp_path / "gated.xml"
    tree.write_text((DATA / "mini_fragile.xml").read_text().replace(
        '<Sequence name="root">', f'<Sequence name="root">\n<TestGate hold="{hold}" counter="{counter}"/>', 1))
    plugins = (str(DATA / "mini_auv.py"), str(tmp_path / "gate.py"))
    plan = str(DATA / "mini_plan.yaml")
    full = run_campaign(str(tree), plan, out=str(tmp_path / "full"), plugins=plugins, default_plugins=False,
                        report=False)
    counter.unlink()
    hold.write_text("")
    out = tmp_path / "out"
    p = subprocess.Popen(BTRUN + ["campaign", str(tree), "--plan", plan, "-o", str(out), "--plugin", plugins[0],
                                  "--plugin", plugins[1], "--no-default-plugins", "-j", "2"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO,
                         preexec_fn=default_signals)
    try:
        while p.poll() is None and not (counter.is_file() and counter.stat().st_size >= 3):
            pass
        p.send_signal(getattr(signal, sig))
        stdout, stderr = p.communicate(timeout=120)
    finally:
        hold.unlink()
    assert p.returncode == 128 + int(getattr(signal, sig)), stderr
    assert "Traceback" not in stderr and "BrokenPipeError" not in stderr
    assert f"interrupted by {sig}: " in stderr and "the same command resumes from there" in stderr
    with open(out / "runs.csv") as fh:
        kept = len(fh.read().splitlines()) - 1
    assert 0 < kept < 5
    res = run_campaign(str(tree), plan, out=str(out), plugins=plugins, default_plugins=False, report=False)
    assert (res.resumed, res.flown) == (kept, 5 - kept)
    strip = [{k: v for k, v in r.items() if k not in ("wall_time", "row_digest")} for r in res.rows]
    assert strip == [{k: v for k, v in r.items() if k not in ("wall_time", "row_digest")} for r in full.rows]


def test_other_commands_stop_quietly_when_stdout_is_closed(tmp_path):
    r, w = os.pipe()
    os.close(r)                                  # the reader is gone before anything is written
    try:
        p = subprocess.run(BTRUN + ["nodes"], stdout=w, stderr=subprocess.PIPE, text=True, cwd=REPO, timeout=120)
    finally:
        os.close(w)
    assert (p.returncode, p.stderr) == (128 + signal.SIGPIPE, "")


def test_a_run_whose_stdout_is_closed_from_the_start_still_flies_and_writes_its_trace(tmp_path):
    trace = tmp_path / "t.jsonl"
    r, w = os.pipe()
    os.close(r)
    try:
        p = subprocess.run(BTRUN + ["trees/auv_mission.xml", "--sim", "--scenario", "leak", "--trace", str(trace)],
                           stdout=w, stderr=subprocess.PIPE, text=True, cwd=REPO, timeout=300)
    finally:
        os.close(w)
    recs = assert_complete_trace(trace)
    assert recs[-1]["outcome"] == "aborted and surfaced" and p.stderr == ""
    assert p.returncode == 4                    # the run's own code: a safe abort


def test_a_signal_the_process_was_started_ignoring_stays_ignored(tmp_path):
    # nohup: SIGHUP ignored from the start; the run goes on to its tick limit
    (tmp_path / "p.py").write_text(SELF_KILL)
    tree = tmp_path / "t.xml"
    tree.write_text(TREE.format(sig="SIGHUP", log=tmp_path / "log"))
    trace = tmp_path / "t.jsonl"

    def nohup():
        signal.signal(signal.SIGHUP, signal.SIG_IGN)

    r = subprocess.run(BTRUN + [str(tree), "--plugin", str(tmp_path / "p.py"), "--no-default-plugins", "--sim",
                                "--rate", "20", "--ticks", "60", "--trace", str(trace)],
                       capture_output=True, text=True, cwd=REPO, timeout=300, preexec_fn=nohup)
    assert r.returncode == 1 and "outcome: tick limit" in r.stdout, r.stderr
    recs = assert_complete_trace(trace)
    assert recs[-1]["outcome"] == "tick limit" and "signal" not in recs[-1]
