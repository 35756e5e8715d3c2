"""Untrusted input, through the CLI as a CI job runs it: every case issue 10 lists (and the
class around it) ends in a located error with exit 1 or 2, reads no file outside the include
roots, quotes nothing of a file that is not a tree file, prints no raw control character and
no GitHub workflow command, and stays small (the big cases run in a child process whose peak
resident memory must stay under 200 MB; one that hangs is killed and fails)."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from bt_interp.cli import main

REPO = Path(__file__).resolve().parent.parent
TREES = REPO / "trees"
SCENARIOS = REPO / "scenarios"
CANARY = "CANARY-7f3a9c-SECRET"

_opened: list[str] = []
_watch = [False]


def _audit(event: str, args: tuple) -> None:
    if _watch[0] and event == "open" and isinstance(args[0], (str, bytes, os.PathLike)):
        _opened.append(os.fsdecode(args[0]))


sys.addaudithook(_audit)


# the peak resident memory of this process image: VmHWM (ru_maxrss would carry over the forking
# parent's peak across exec on Linux)
_CHILD = ("import atexit, resource, sys\n"
          "def peak():\n"
          "    try:\n"
          "        for line in open('/proc/self/status'):\n"
          "            if line.startswith('VmHWM:'):\n"
          "                return int(line.split()[1])\n"
          "    except OSError:\n"
          "        pass\n"
          "    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss\n"
          "atexit.register(lambda: sys.stderr.write('\\nMAXRSS_KB=%d\\n' % peak()))\n"
          "from bt_interp.cli import main\n"
          "sys.argv = ['btrun'] + sys.argv[1:]\n"
          "main()\n")


def btrun_bounded(*args, seconds: int = 60, megabytes: int = 200) -> tuple[int, str]:
    """`btrun` in a child process that reports its own peak resident memory (the whole
    interpreter included) as it exits; a child still running after `seconds` is killed and
    fails the case as a hang (a hang detector, not a speed assertion)."""
    import re
    import subprocess
    try:
        res = subprocess.run([sys.executable, "-c", _CHILD, *map(str, args)], capture_output=True,
                             timeout=seconds, env={**os.environ, "PYTHONIOENCODING": "utf-8"})
    except subprocess.TimeoutExpired:
        raise AssertionError(f"btrun {' '.join(map(str, args))[:200]} did not finish in {seconds} s (a hang)")
    err = res.stderr.decode("utf-8", "replace")
    m = re.search(r"\nMAXRSS_KB=(\d+)\n$", err)
    assert m, err[-2000:]
    err = err[:m.start()]
    text = res.stdout.decode("utf-8", "replace") + err
    assert "Traceback" not in text and "internal error" not in text, text[-2000:]
    assert res.returncode in (0, 1, 2), (res.returncode, text[-2000:])
    assert int(m.group(1)) < megabytes * 1000, f"peak memory {int(m.group(1)) / 1000:.0f} MB"
    return res.returncode, text


def btrun(*args, cwd=None):
    """(exit code, stdout + stderr) of one in-process `btrun` call, and the files it opened."""
    runner = CliRunner()
    _opened.clear()
    _watch[0] = True
    try:
        old = os.getcwd()
        if cwd:
            os.chdir(cwd)
        try:
            res = runner.invoke(main, [str(a) for a in args], catch_exceptions=False)
        finally:
            os.chdir(old)
    finally:
        _watch[0] = False
    out = res.output + (res.stderr if res.stderr_bytes is not None and res.stderr_bytes else "")
    assert "Traceback" not in out and "internal error" not in out, out
    assert res.exit_code in (0, 1, 2), (res.exit_code, out)
    return res.exit_code, out


def clean_output(out: str) -> None:
    """No raw control character and no line a GitHub runner would take for a command."""
    for ch in out:
        assert ch in "\n\t" or not (ord(ch) < 32 or 0x7f <= ord(ch) < 0xa0), repr(ch)
    for line in out.splitlines():
        assert not line.lstrip().startswith("::") or line.startswith(("::error ", "::warning ",
                                                                       "::notice title=btrun validate::")), line


@pytest.fixture
def secret(tmp_path):
    """A folder `proj/` (the include root) next to a secret file holding the canary."""
    s = tmp_path / "secret.xml"
    s.write_text(f'<root BTCPP_format="4"><BehaviorTree ID="{CANARY}"><{CANARY}/></BehaviorTree></root>\n'
                 f"{CANARY}\n")
    (tmp_path / "secret.txt").write_text(f"{CANARY}\n")
    proj = tmp_path / "proj"
    proj.mkdir()
    return s


def _tree(path: Path, include: str) -> Path:
    path.write_text('<root BTCPP_format="4" main_tree_to_execute="T">\n'
                    f'  <include path="{include}"/>\n'
                    '  <BehaviorTree ID="T"><AlwaysSuccess/></BehaviorTree>\n</root>\n')
    return path


REFERENCES = ["absolute", "dotdot", "symlink", "file-url", "proc"]


def _reference(kind: str, proj: Path, secret: Path) -> str:
    if kind == "absolute":
        return str(secret)
    if kind == "dotdot":
        return "../secret.xml"
    if kind == "symlink":
        (proj / "inner.xml").symlink_to(secret)
        return "inner.xml"
    if kind == "file-url":
        return f"file://{secret}"
    return "/proc/self/environ"


def _never_leaked(out: str, secret: Path) -> None:
    assert CANARY not in out
    real = os.path.realpath(secret)
    assert real not in [os.path.realpath(p) for p in _opened], "the secret file was opened"
    assert not any(p.startswith("/proc/") and "environ" in p for p in _opened)


@pytest.mark.parametrize("kind", REFERENCES)
@pytest.mark.parametrize("command", ["validate", "run", "convert", "show", "draw"])
def test_secret_canary_through_includes(tmp_path, secret, kind, command):
    proj = tmp_path / "proj"
    tree = _tree(proj / "t.xml", _reference(kind, proj, secret))
    args = {"validate": ["validate", tree], "run": ["run", tree], "convert": ["convert", tree],
            "show": ["show", tree, "--expand"], "draw": ["draw", tree, "-o", tmp_path / "o.svg"]}[command]
    code, out = btrun(*args)
    _never_leaked(out, secret)
    if command in ("convert",):
        assert code == 0  # convert does not follow includes: it writes the include line back
        return
    assert code in (1, 2)
    if kind in ("absolute", "dotdot", "symlink", "proc"):
        assert "t.xml:2:3: error: included file " in out and "is outside the include root" in out
        assert str(proj.resolve()) in out
        assert "--include-root DIR" in out
    for fmt in ("json", "github"):
        if command == "validate":
            _, out = btrun("validate", "--format", fmt, tree)
            _never_leaked(out, secret)


@pytest.mark.parametrize("kind", ["absolute", "dotdot", "symlink"])
def test_secret_canary_through_scenario_grids_plan_bases_and_palettes(tmp_path, secret, kind):
    proj = tmp_path / "proj"
    grid = {"absolute": str(tmp_path / "secret.txt"), "dotdot": "../secret.txt", "symlink": "g.asc"}[kind]
    if kind == "symlink":
        (proj / "g.asc").symlink_to(tmp_path / "secret.txt")
    text = (SCENARIOS / "nominal.yaml").read_text()
    sc = proj / "sc.yaml"
    sc.write_text(text.replace("bathymetry:\n", f"bathymetry:\n    grid: {grid}\n    _x:\n", 1)
                  if False else _with_grid(text, grid))
    code, out = btrun("run", TREES / "auv_mission.xml", "--sim", "--scenario", sc, "--ticks", "1")
    assert code == 2 and "bathymetry grid" in out and "is outside the include root" in out, out
    _never_leaked(out, secret)
    # a plan whose base is outside its folder
    base = {"absolute": str(tmp_path / "secret.txt"), "dotdot": "../secret.txt", "symlink": "b.yaml"}[kind]
    if kind == "symlink":
        (proj / "b.yaml").symlink_to(tmp_path / "secret.txt")
    plan = proj / "plan.yaml"
    plan.write_text(f"base: {base}\nfaults: {{kinds: [leak]}}\n")
    code, out = btrun("campaign", TREES / "auv_mission.xml", "--plan", plan, "-o", tmp_path / "res")
    assert code == 2 and "plan.yaml:1:7: error: base scenario" in out and "outside the include root" in out, out
    _never_leaked(out, secret)
    # a palette is a tree file named on the command line: a symlink out of its folder is refused
    (proj / "pal.xml").symlink_to(secret)
    code, out = btrun("validate", "--models", proj / "pal.xml", TREES / "auv_mission.xml")
    assert code == 2 and "outside the include root" in out
    _never_leaked(out, secret)


def _with_grid(text: str, grid: str) -> str:
    lines = text.splitlines()
    out, skip = [], False
    for line in lines:
        if line.startswith("  bathymetry:"):
            out += ["  bathymetry:", f"    grid: {grid}"]
            skip = True
            continue
        if skip and (line.startswith("    ") or not line.strip()):
            continue
        skip = False
        out.append(line)
    return "\n".join(out) + "\n"


def test_include_root_widens_the_confinement(tmp_path):
    (tmp_path / "lib").mkdir()
    (tmp_path / "proj").mkdir()
    (tmp_path / "lib" / "sub.xml").write_text(
        '<root BTCPP_format="4"><BehaviorTree ID="Sub"><AlwaysSuccess/></BehaviorTree></root>\n')
    tree = tmp_path / "proj" / "t.xml"
    tree.write_text('<root BTCPP_format="4" main_tree_to_execute="T"><include path="../lib/sub.xml"/>'
                    '<BehaviorTree ID="T"><SubTree ID="Sub"/></BehaviorTree></root>\n')
    code, out = btrun("validate", tree)
    assert code == 1 and "outside the include root" in out
    for command in (["validate"], ["run"], ["show", "--expand"], ["draw", "-o", tmp_path / "o.dot"]):
        code, out = btrun(*command, "--include-root", tmp_path / "lib", tree)
        assert code == 0, out


def test_shipped_trees_need_no_flag():
    code, out = btrun("validate", TREES)
    assert code == 0, out
    code, out = btrun("run", TREES / "auv_mission.xml", "--sim", "-q")
    assert code == 0, out


def test_symlinked_tree_in_a_validated_folder_is_refused(tmp_path, secret):
    proj = tmp_path / "proj"
    (proj / "ok.xml").write_text('<root BTCPP_format="4"><BehaviorTree ID="T"><AlwaysSuccess/></BehaviorTree></root>')
    (proj / "evil.yaml").symlink_to(tmp_path / "secret.txt")
    code, out = btrun("validate", proj)
    assert code == 1
    assert "evil.yaml: error: tree file" in out and "is outside the include root" in out
    _never_leaked(out, secret)


def test_included_non_tree_file_inside_the_root_is_named_not_shown(tmp_path):
    proj = tmp_path / "proj"
    proj.mkdir()
    (proj / ".env").write_text(f"TOKEN={CANARY}\n")
    (proj / "cfg.yaml").write_text(f"token: {CANARY}\n")
    for target in (".env", "cfg.yaml"):
        tree = _tree(proj / "t.xml", target)
        for fmt in ("text", "json", "github"):
            code, out = btrun("validate", "--format", fmt, tree)
            assert code == 1 and CANARY not in out
        _, out = btrun("validate", tree)
        assert f"t.xml:2:3: error: included file {target} is not " in out


@pytest.mark.parametrize("content", [f"{CANARY}\n", f"token: {CANARY}\n", f"- {CANARY}\n",
                                     f"<html>{CANARY}</html>\n", f"\x00{CANARY}\n"])
def test_a_non_tree_file_named_directly_is_never_quoted(tmp_path, content):
    f = tmp_path / "x.yaml"
    f.write_text(content)
    for args in (["--format", "text"], ["--format", "json"], ["--format", "github"], ["--verbose"]):
        code, out = btrun("validate", *args, f)  # skipped as not a tree (exit 0), or refused (exit 1)
        assert CANARY not in out, out
    for command in (["show"], ["convert"], ["run"], ["draw", "-o", tmp_path / "o.svg"]):
        code, out = btrun(*command, f)
        assert code == 2 and CANARY not in out, out


@pytest.mark.parametrize("special", ["/dev/zero", "/dev/null", "fifo", "dir"])
def test_only_regular_files_are_read(tmp_path, special):
    if special == "fifo":
        path = tmp_path / "pipe"
        os.mkfifo(path)
    elif special == "dir":
        path = tmp_path / "d.xml"
        path.mkdir()
        proj = tmp_path
        tree = _tree(proj / "t.xml", "d.xml")
        code, out = btrun("validate", tree)
        assert code == 1 and "is a directory" in out
        return
    else:
        path = Path(special)
    tree = _tree(tmp_path / "t.xml", str(path) if special.startswith("/") else path.name)
    code, out = btrun_bounded("validate", tree)
    assert code == 1
    for args in (["replay", path], ["convert", "--from-v3", path], ["draw", TREES / "auv_mission.xml",
                                                                     "-o", tmp_path / "o.svg", "--trace", path]):
        code, out = btrun_bounded(*args, seconds=30)
        assert code == 2 and "not a regular file" in out, out


# -- escaping ---------------------------------------------------------------------------------
def test_github_annotations_cannot_be_injected(tmp_path):
    d = tmp_path / "pr"
    d.mkdir()
    name = d / "x\n::add-mask::foo\n::error file=a,line=1::pwn.xml"
    name.write_text('<root BTCPP_format="4"><BehaviorTree ID="T"><Nope\x1b[31m/></BehaviorTree></root>')
    (d / "esc.xml").write_text('<root BTCPP_format="4">\n<BehaviorTree ID="T">\n'
                               '  <Foo name="&#10;::add-mask::bar&#27;[2J&#7;"/></BehaviorTree></root>\n')
    code, out = btrun("validate", "--format", "github", d)
    assert code == 1
    lines = out.splitlines()
    assert all(line.startswith(("::error ", "::warning ")) for line in lines[:-1]), lines
    assert lines[-1].startswith("::notice title=btrun validate::2 file(s) checked: "), lines
    assert any("file=" in line and "%3A%3Aadd-mask%3A%3Afoo" in line and "%2Cline=1" in line for line in lines)
    clean_output(out)
    code, out = btrun("validate", d)
    clean_output(out)
    assert "x\\n::add-mask::foo" in out  # the name is shown escaped, on one line
    code, out = btrun("validate", "--format", "json", d)
    data = json.loads(out)
    assert len(data["files"]) == 2
    clean_output(out)


def test_text_output_escapes_control_characters(tmp_path):
    f = tmp_path / "t.yaml"
    f.write_text('trees:\n  T:\n    Sequence:\n      name: "a\\x1b[2Jb\\a\\0"\n      children:\n'
                 '        - "Unknown\\x1b]0;pwn\\x07"\n')
    code, out = btrun("validate", f)
    assert code == 1
    clean_output(out)
    assert "\\x1b]0;pwn\\x07" in out
    ok = tmp_path / "ok.yaml"
    ok.write_text('trees:\n  T:\n    Sequence:\n      name: "a\\x1b[2Jb\\n::add-mask::x"\n      children: [AlwaysSuccess]\n')
    code, out = btrun("show", ok)
    assert code == 0
    clean_output(out)
    assert 'Sequence "a\\x1b[2Jb\\n::add-mask::x"' in out
    code, out = btrun("run", ok)
    clean_output(out)


# -- quadratic and exponential inputs ----------------------------------------------------------
def _xml(body: str, main: str = "T") -> str:
    return f'<root BTCPP_format="4" main_tree_to_execute="{main}">{body}</root>'


def test_long_one_line_files_are_linear(tmp_path):
    cases = {
        "siblings.xml": _xml('<BehaviorTree ID="T"><Sequence>' + "<AlwaysSuccess/>" * 40_000 + "</Sequence></BehaviorTree>"),
        "trees.xml": _xml("".join(f'<BehaviorTree ID="T{i}"><AlwaysSuccess/></BehaviorTree>' for i in range(40_000)),
                          "T0"),
        "unknown.xml": _xml('<BehaviorTree ID="T"><Sequence>' + "".join(f"<Unk{i}/>" for i in range(20_000))
                            + "</Sequence></BehaviorTree>"),
        "unknown.yaml": "trees: {T: {Sequence: [" + ", ".join(f"U{i}" for i in range(20_000)) + "]}}\n",
    }
    for name, text in cases.items():
        (tmp_path / name).write_text(text)
        code, out = btrun_bounded("validate", tmp_path / name)
        assert code == (1 if "unknown" in name else 0), out[-500:]
        if "unknown" in name:
            assert "20000 errors" not in out and out.count("error: unknown node") == 20_000


def test_files_past_the_node_count_are_refused_quickly(tmp_path):
    f = tmp_path / "big.xml"
    f.write_text(_xml('<BehaviorTree ID="T"><Sequence>' + "<AlwaysSuccess/>" * 400_000 + "</Sequence></BehaviorTree>"))
    code, out = btrun_bounded("validate", f)
    assert code == 1 and "error: the file has more than 100,000 nodes" in out
    f = tmp_path / "big.yaml"
    f.write_text("trees: {T: {Sequence: [" + ", ".join(["A"] * 2_000_000) + "]}}\n")
    code, out = btrun_bounded("validate", f)
    assert code == 1 and "error: the file has more than 300,000 YAML values" in out


def _doubling(n: int) -> str:
    body = "".join(f'<BehaviorTree ID="T{i}"><Sequence><SubTree ID="T{i + 1}"/><SubTree ID="T{i + 1}"/>'
                   "</Sequence></BehaviorTree>" for i in range(n))
    return _xml(body + f'<BehaviorTree ID="T{n}"><AlwaysSuccess/></BehaviorTree>', "T0")


def test_exponential_subtree_expansion_is_refused_everywhere(tmp_path):
    f = tmp_path / "exp.xml"
    f.write_text(_doubling(40))
    for args in (["validate", f], ["run", f], ["show", "--expand", f], ["draw", f, "-o", tmp_path / "o.svg"]):
        code, out = btrun_bounded(*args)
        assert code in (1, 2) and "error: tree 'T0' has 4,398,046,511,101 nodes with its SubTrees expanded " \
            "(the limit is 1,000,000)" in out, out
    # without expansion it is a small file
    code, out = btrun("show", f)
    assert code == 0
    code, out = btrun("draw", f, "--no-expand", "-o", tmp_path / "o.dot")
    assert code == 0


@pytest.mark.parametrize("n", [500, 10_000])
def test_long_subtree_chains_hit_the_one_depth_limit(tmp_path, n):
    body = "".join(f'<BehaviorTree ID="T{i}"><SubTree ID="T{i + 1}"/></BehaviorTree>\n' for i in range(n))
    f = tmp_path / "chain.xml"
    f.write_text(_xml(body + f'<BehaviorTree ID="T{n}"><AlwaysSuccess/></BehaviorTree>', "T0"))
    for args in (["validate", f], ["run", f], ["show", "--expand", f], ["draw", f, "-o", tmp_path / "o.svg"]):
        code, out = btrun_bounded(*args)
        assert code in (1, 2) and f"error: tree 'T0' is {n + 1:,} levels deep with its SubTrees expanded " \
            "(the limit is 256)" in out, out


def test_script_with_deep_parentheses_is_a_located_error_and_hides_nothing(tmp_path):
    (tmp_path / "a.xml").write_text(_xml('<BehaviorTree ID="T"><Script code="x:=' + "(" * 150 + "1" + ")" * 150
                                         + '"/></BehaviorTree>'))
    (tmp_path / "b.xml").write_text(_xml('<BehaviorTree ID="T"><Nope/></BehaviorTree>'))
    code, out = btrun("validate", tmp_path)
    assert code == 1
    assert "a.xml:1:" in out and "script is nested too deeply (more than 100 levels" in out
    assert "b.xml:1:" in out and "unknown node 'Nope'" in out
    code, out = btrun("run", tmp_path / "a.xml")
    assert code == 2 and "script is nested too deeply" in out


def test_string_doubling_script_fails_at_its_node(tmp_path):
    f = tmp_path / "d.xml"
    f.write_text(_xml('<BehaviorTree ID="T"><Sequence><Script code="s:=\'ab\'"/><Repeat num_cycles="100">'
                      '<Script code="s:=s+s"/></Repeat></Sequence></BehaviorTree>'))
    code, out = btrun_bounded("run", f, "--rate", "1000")
    assert code in (1, 2) and "string too long (2,097,152 characters; a script's strings are limited to " \
        "1,048,576)" in out, out
    assert "d.xml:1:" in out


DECORATORS = {"Repeat": 'num_cycles="3"', "RetryUntilSuccessful": 'num_attempts="2"', "Inverter": "",
              "ForceSuccess": "", "KeepRunningUntilFailure": "", "Timeout": 'msec="10000"', "RunOnce": "",
              "Sequence": "", "ReactiveSequence": "", "Fallback": "", "Parallel": "", "SequenceWithMemory": ""}


@pytest.mark.parametrize("tag", sorted(DECORATORS))
def test_the_runtime_works_up_to_the_depth_limit(tag):
    from bt_interp import loads
    d = 254  # + the leaf's Sequence and the leaves: 256 node levels
    xml = _xml('<BehaviorTree ID="T">' + f"<{tag} {DECORATORS[tag]}>" * d
               + '<Sequence><AlwaysSuccess/><Sleep msec="1"/></Sequence>' + f"</{tag}>" * d + "</BehaviorTree>")
    tree = loads(xml)
    for _ in range(3):
        tree.tick()
    tree.halt()


def test_repeat_253_deep_validates_and_runs(tmp_path):
    f = tmp_path / "r.xml"
    f.write_text(_xml('<BehaviorTree ID="T">' + '<Repeat num_cycles="1">' * 253 + "<AlwaysSuccess/>"
                      + "</Repeat>" * 253 + "</BehaviorTree>"))
    assert btrun("validate", f)[0] == 0
    code, out = btrun("run", f)
    assert code == 0 and "outcome: tree returned SUCCESS" in out


@pytest.mark.parametrize("levels", [100, 256])
def test_convert_output_always_loads_back(tmp_path, levels):
    f = tmp_path / "deep.xml"
    f.write_text(_xml('<BehaviorTree ID="T">' + "".join(f'<Sequence name="n{i}">' for i in range(levels - 1))
                      + "<AlwaysSuccess/>" + "</Sequence>" * (levels - 1) + "</BehaviorTree>"))
    assert btrun("convert", f, "-o", tmp_path / "deep.yaml")[0] == 0
    assert btrun("validate", tmp_path / "deep.yaml") == (0, "1 file(s) checked: 1 clean, 0 error(s), 0 warning(s)\n")
    assert btrun("convert", tmp_path / "deep.yaml", "-o", tmp_path / "back.xml")[0] == 0
    assert btrun("validate", tmp_path / "back.xml")[0] == 0
    assert btrun("run", tmp_path / "deep.yaml")[0] == 0


def test_depth_limit_is_the_same_in_both_formats(tmp_path):
    f = tmp_path / "d.xml"
    f.write_text(_xml('<BehaviorTree ID="T">' + "<Inverter>" * 256 + "<AlwaysSuccess/>" + "</Inverter>" * 256
                      + "</BehaviorTree>"))
    code, out = btrun("validate", f)
    assert code == 1 and "error: nodes are nested more than 256 levels deep" in out
    y = tmp_path / "d.yaml"
    y.write_text("trees:\n  T:\n" + "".join("  " * (i + 2) + "- Inverter:\n" if i else "    Inverter:\n"
                                             for i in range(256)) + "  " * 258 + "- AlwaysSuccess\n")
    code, out = btrun("validate", y)
    assert code == 1 and "error: nodes are nested more than 256 levels deep" in out, out[-400:]


# -- traces ------------------------------------------------------------------------------------
TRACES = {
    "list.jsonl": ("[1, 2]\n", "1:1: error: a trace line must be a JSON object, not a list"),
    "string.jsonl": ('"x"\n', "1:1: error: a trace line must be a JSON object, not a string"),
    "types.jsonl": ('{"type":"run"}\n{"type":"status","tick":"1","time":0,"path":"/T","node_id":"A",'
                    '"old":"IDLE","new":"RUNNING"}\n', "2:1: error: 'status' record: \"tick\" must be an integer"),
    "missing.jsonl": ('{"type":"run"}\n{"type":"status","tick":1}\n', "2:1: error: 'status' record is missing"),
    "status.jsonl": ('{"type":"run"}\n{"type":"status","tick":1,"time":0,"path":"/T","node_id":"A",'
                     '"old":"IDLE","new":"MAYBE"}\n', "2:1: error: 'status' record: \"new\" must be one of"),
    "deep.jsonl": ("[" * 100_000 + "]" * 100_000 + "\n", "1:1: error: record is nested more than 16 levels deep"),
    "deepobj.jsonl": ('{"type":"run","world":' + '{"a":' * 50 + "1" + "}" * 51 + "\n",
                      "1:1: error: record is nested more than 16 levels deep"),
    "binary.jsonl": (b"\x80\x81\xfe" * 300 + b"\n", "1:1: error: not UTF-8 text (byte 0x80)"),
    "summary.jsonl": ('{"type":"run"}\n{"type":"summary","summary":{"distance":"far"}}\n',
                      "2:1: error: 'summary' record: \"summary.distance\" must be a number"),
    "nan.jsonl": ('{"type":"run"}\n{"type":"sim","kind":"x","time":NaN}\n',
                  "2:1: error: 'sim' record: \"time\" must be a finite number"),
    "long.jsonl": ('{"type":"run","file":"' + "a" * (2 << 20) + '"}\n', "1:1: error: line is longer than 1,048,576 bytes"),
}


@pytest.mark.parametrize("name", sorted(TRACES))
def test_malformed_traces_are_located_errors(tmp_path, name):
    content, expected = TRACES[name]
    f = tmp_path / name
    (f.write_bytes if isinstance(content, bytes) else f.write_text)(content)
    for args in (["replay", f], ["draw", TREES / "auv_mission.xml", "-o", tmp_path / "o.svg", "--trace", f]):
        code, out = btrun_bounded(*args)
        line, message = expected.split(": error: ")
        assert code == 2 and f"{name}:{line}" in out and message in out, out[-300:]
        assert "aaaa" not in out
        clean_output(out)


# -- scenarios and plans -------------------------------------------------------------------------
@pytest.mark.parametrize("edit,expected", [
    (("step: 0.1", "step: .nan"), "step must be a finite number, not nan"),
    (("step: 0.1", "step: 1e-7"), "step must be a number"),  # YAML 1.1: 1e-7 is a string
    (("step: 0.1", "step: 1.0e-7"), "step must be >= 0.01, not 1e-07"),
    (("time_limit: 5400", "time_limit: 1.0e+9"), "time_limit must be <= 86400"),
    (("spacing: 40", "spacing: 0.000001"), "spacing must be >= 0.1"),
    (("width: 200, spacing: 40", "width: 1.0e+9, spacing: 40"), "the lawnmower makes 50,000,002 waypoints"),
])
def test_scenario_numbers_are_bounded(tmp_path, edit, expected):
    text = (SCENARIOS / "nominal.yaml").read_text()
    assert edit[0] in text
    f = tmp_path / "s.yaml"
    f.write_text(text.replace(edit[0], edit[1], 1))
    code, out = btrun_bounded("run", TREES / "auv_mission.xml", "--sim", "--scenario", f, "--ticks", "1")
    assert code == 2 and expected in out, out
    assert "s.yaml:" in out


def test_plan_run_count_is_bounded(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("base: nominal\nsamples:\n  count: 100000000\n  vary:\n    world.current.north: {uniform: [0, 0.2]}\n")
    code, out = btrun_bounded("campaign", TREES / "auv_mission.xml", "--plan", f, "-o", tmp_path / "r")
    assert code == 2 and "p.yaml:3:10: error: samples.count: 100000000 is greater than the maximum of 100000" in out, out
    f.write_text("base: nominal\nfaults: {kinds: all, inject: [" + ", ".join(str(i) for i in range(1000))
                 + "]}\ngrid:\n  world.current.north: [" + ", ".join(["0.1"] * 1000) + "]\n")
    code, out = btrun_bounded("campaign", TREES / "auv_mission.xml", "--plan", f, "-o", tmp_path / "r")
    assert code == 2 and "error: the plan makes 12,000,000 runs (the limit is 100,000)" in out, out


def test_validate_verbose_reports_each_trees_expanded_size(tmp_path):
    # issue 10: validate reports the expanded size (the bound is 1,000,000 nodes, 256 levels)
    f = tmp_path / "twice.xml"
    f.write_text('<root BTCPP_format="4" main_tree_to_execute="M">'
                 '<BehaviorTree ID="M"><Sequence><SubTree ID="S"/><SubTree ID="S"/></Sequence></BehaviorTree>'
                 '<BehaviorTree ID="S"><Sequence><AlwaysSuccess/><AlwaysSuccess/></Sequence></BehaviorTree>'
                 '</root>')
    r = CliRunner().invoke(main, ["validate", "-v", str(f)])
    assert r.exit_code == 0, r.output
    # M: Sequence + 2 x (SubTree + Sequence + 2 leaves) = 9 nodes; Sequence > SubTree > Sequence > leaf = 4
    assert f"{f}: tree 'M': 9 nodes, 4 levels with its SubTrees expanded (limits 1,000,000 and 256)" in r.stderr
    assert "SubTrees expanded" not in CliRunner().invoke(main, ["validate", str(f)]).stderr
