"""A log whose writes fail mid-run (issue 25): disk full (a file-size limit, RLIMIT_FSIZE, in the
child btrun; /dev/full), for `--trace`, `--log x.btlog` and `--log x.db3`.  The write fails inside a
tick (one tick of thousands of status changes); the tree flies on to its outcome (a log is a record,
not a control: docs/guarantees.md), the user is told at once on stderr, the summary and --json are
delivered, and the exit is 6 (not 0, never 70) unless the outcome's own code is already non-zero."""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys

import pytest

#: 5,000 cycles, one a tick (in simulated time: --sim), about 40,000 status changes: far more than
#: 50 kB of any log; the .db3 logger writes every 4,096 changes, from inside a tick
TREE = """<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence>
      <Repeat num_cycles="5000">
        <Sequence><AlwaysSuccess/><Inverter><AlwaysFailure/></Inverter></Sequence>
      </Repeat>
      <{last}/>
    </Sequence>
  </BehaviorTree>
</root>
"""
LIMIT = 50_000   # bytes any file of the child may grow to


def _limited() -> None:
    resource.setrlimit(resource.RLIMIT_FSIZE, (LIMIT, LIMIT))


def _no_bytecode() -> dict[str, str]:
    """The child writes no bytecode: under the file-size limit CPython writes a .pyc cut at the
    limit and renames it into place (its raw write is not retried), and every later process that
    imports the module fails with "marshal data too short" (tests/conftest.py shares one bytecode
    cache among the session's processes)."""
    env = dict(os.environ)
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    return env


def btrun(tmp_path, *args, last="AlwaysSuccess", limit=True):
    (tmp_path / "t.xml").write_text(TREE.format(last=last))
    res = subprocess.run([sys.executable, "-m", "bt_interp.cli", "t.xml", "--no-default-plugins", "--sim", "-q", *args],
                         cwd=tmp_path, capture_output=True, text=True, timeout=300,
                         preexec_fn=_limited if limit else None, env=_no_bytecode())
    assert "Traceback" not in res.stdout + res.stderr and "internal error" not in res.stdout + res.stderr, res
    assert res.returncode != 70
    return res.returncode, res.stdout, res.stderr


REASON = {"t.jsonl": "File too large", "x.btlog": "File too large", "x.db3": "disk I/O error"}


@pytest.mark.parametrize("option,path", [("--trace", "t.jsonl"), ("--log", "x.btlog"), ("--log", "x.db3")])
def test_a_log_the_disk_cannot_take_is_said_and_the_tree_flies_to_its_outcome(tmp_path, option, path):
    code, out, err = btrun(tmp_path, option, path)
    assert code == 6, (code, out, err)
    assert (f"error: {option} {path}: could not write {path}: {REASON[path]}; nothing more is written to it "
            "(the tree flies on)") in err, err
    assert err.rstrip().endswith(f"error: {option} {path} is incomplete (could not write it, above)"), err
    assert err.count("could not write") == 2
    assert "outcome: tree returned SUCCESS" in out, out          # flew on: the last node ran too
    assert (tmp_path / path).stat().st_size <= LIMIT


def test_with_json_the_summary_is_delivered_and_names_the_failure(tmp_path):
    code, out, err = btrun(tmp_path, "--trace", "t.jsonl", "--log", "x.btlog", "--json")
    assert code == 6, (code, out, err)
    data = json.loads(out)
    assert data["status"] == "SUCCESS" and data["outcome"] == "tree returned SUCCESS"
    assert [m.split(":")[0] for m in data["write_errors"]] == ["--log x.btlog", "--trace t.jsonl"] or \
        [m.split(":")[0] for m in data["write_errors"]] == ["--trace t.jsonl", "--log x.btlog"]


def test_the_outcomes_own_exit_code_is_kept(tmp_path):
    code, out, err = btrun(tmp_path, "--log", "x.db3", last="AlwaysFailure")
    assert code == 1 and "outcome: tree returned FAILURE" in out, (code, out, err)
    assert "error: --log x.db3: could not write x.db3: disk I/O error" in err


def test_a_trace_to_a_full_device(tmp_path):
    code, out, err = btrun(tmp_path, "--trace", "/dev/full", limit=False)
    assert code == 6, (code, out, err)
    assert ("error: --trace /dev/full: could not write /dev/full: No space left on device; nothing more is "
            "written to it (the tree flies on)") in err, err


def test_without_a_limit_the_same_runs_write_their_logs_whole(tmp_path):
    import sqlite3
    code, out, err = btrun(tmp_path, "--trace", "t.jsonl", "--log", "x.db3", limit=False)
    assert code == 0 and "could not write" not in err, (code, out, err)
    assert json.loads((tmp_path / "t.jsonl").read_text().splitlines()[-1])["type"] == "summary"
    con = sqlite3.connect(tmp_path / "x.db3")
    assert con.execute("SELECT COUNT(*) FROM Transitions").fetchone()[0] > 20_000
    con.close()


def test_one_runs_failure_is_not_the_next_ones(tmp_path, monkeypatch):
    """In one process (the API, a test runner): a run after one whose log failed exits on its own."""
    from click.testing import CliRunner

    from bt_interp.cli import main
    monkeypatch.chdir(tmp_path)
    (tmp_path / "t.xml").write_text(TREE.format(last="AlwaysSuccess").replace('num_cycles="5000"', 'num_cycles="3"'))
    failed = CliRunner().invoke(main, ["t.xml", "--no-default-plugins", "--sim", "-q", "--trace", "/dev/full"])
    assert failed.exit_code == 6 and "could not write /dev/full: No space left on device" in failed.output
    again = CliRunner().invoke(main, ["t.xml", "--no-default-plugins", "--sim", "-q", "--trace", "ok.jsonl"])
    assert again.exit_code == 0 and "could not write" not in again.output, again.output
