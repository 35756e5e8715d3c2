"""Which files `btrun validate DIR` and the hook treat as trees (bt_interp.formats.discover), through the CLI too."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from bt_interp.cli import main
from bt_interp.formats.discover import discover, tree_kind

REPO = Path(__file__).resolve().parent.parent

TREE_XML = '<root BTCPP_format="4" main_tree_to_execute="M"><BehaviorTree ID="M"><AlwaysSuccess/></BehaviorTree></root>\n'
TREE_YAML = "btcpp_format: 4\nmain_tree: M\ntrees:\n  M:\n    AlwaysSuccess: {}\n"


def write(root: Path, rel: str, text: str) -> Path:
    p = root / rel
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(text, encoding="utf-8")
    return p


@pytest.mark.parametrize("name,text,reason", [
    ("t.xml", TREE_XML, None),
    ("t.btproj", '<root BTCPP_format="4" project_format="1.0"><include path="t.xml"/></root>', None),
    ("t.yaml", TREE_YAML, None),
    ("half.xml", '<root BTCPP_format="4">\n  <BehaviorTree ID="M">\n    <Sequence>\n</root>\n', None),
    ("half.yaml", "btcpp_format: 4\ntrees:\n  M: [unclosed\n", None),
    ("launch.xml", '<launch><node pkg="x"/></launch>', "XML whose root is <launch>, not <root>"),
    ("pom.xml", "<project><modelVersion>4</modelVersion></project>", "XML whose root is <project>, not <root>"),
    ("junk.xml", "this is not xml", "XML that is neither well formed nor a tree"),
    (".pre-commit-config.yaml", "repos:\n- repo: x\n  rev: y\n", "YAML without the tree keys "
     "(btcpp_format/main_tree/trees); top-level keys: repos"),
    ("list.yaml", "- id: btrun-validate\n", "YAML that is not a mapping"),
    ("broken.yaml", "a: [1,\n", "YAML that does not parse and has no tree keys"),
    ("notes.txt", "hello", "not a tree file type (.txt)"),
    ("items.yaml", "- trees\n- btcpp_format\n", "YAML that is not a mapping"),
    ("values.yaml", "name: trees\nlist: [trees, main_tree]\nmap: {trees: 1}\n",
     "YAML without the tree keys (btcpp_format/main_tree/trees); top-level keys: list, map, name"),
    ("later.yaml", "meta: {a: [1, {b: 2}]}\nnotes: x\ntrees: {}\n", None),
    ("two.yaml", "name: a\n---\nbtcpp_format: 4\n", None),
    # (libyaml refuses nesting over 1,000 levels, as btrun's loader refuses it over 776)
    ("deep.yaml", "a: " + "[" * 5000 + "]" * 5000 + "\n", "YAML that does not parse and has no tree keys"),
    ("deep_ok.yaml", "a: " + "[" * 500 + "]" * 500 + "\n", "YAML without the tree keys "
     "(btcpp_format/main_tree/trees); top-level keys: a"),
    ("tagged.yaml", "x: !!python/object:os.system echo\n", "YAML without the tree keys "
     "(btcpp_format/main_tree/trees); top-level keys: x"),
    ("deep.xml", "<a>" * 3000 + "</a>" * 3000, "XML that is neither well formed nor a tree"),
])
def test_tree_kind(tmp_path, name, text, reason):
    assert tree_kind(write(tmp_path, name, text)) == reason


def test_a_huge_file_is_judged_by_its_start_without_being_read(tmp_path):
    from bt_interp.formats.limits import MAX_FILE_BYTES
    big = tmp_path / "big.xml"
    with open(big, "wb") as fh:
        fh.write(b'<root BTCPP_format="4">\n')
        fh.truncate(MAX_FILE_BYTES + 10)
    assert tree_kind(big) is None  # a tree: validate then reports it as too large
    other = tmp_path / "dump.yaml"
    with open(other, "wb") as fh:
        fh.write(b"rows:\n")
        fh.truncate(MAX_FILE_BYTES + 10)
    assert tree_kind(other) == "8 MB, and its start is not a tree's"


def test_shipped_non_trees_are_not_trees():
    assert tree_kind(REPO / "campaigns" / "faults.yaml").startswith("YAML without the tree keys")
    assert tree_kind(REPO / "scenarios" / "nominal.yaml").startswith("YAML without the tree keys")
    assert tree_kind(REPO / "trees" / "auv_mission.yaml") is None and tree_kind(REPO / "trees" / "auv" / "safety.xml") is None


def make_repo(tmp_path: Path) -> Path:
    write(tmp_path, "trees/a.xml", TREE_XML)
    write(tmp_path, "trees/b.yaml", TREE_YAML)
    write(tmp_path, "build/gen/c.xml", TREE_XML)
    write(tmp_path, ".github/workflows/ci.yml", "on: push\njobs: {}\n")
    write(tmp_path, ".hidden/d.xml", TREE_XML)
    write(tmp_path, "venv/pyvenv.cfg", "home = /usr\n")
    write(tmp_path, "venv/bin/python", "")
    write(tmp_path, "venv/lib/e.xml", TREE_XML)
    write(tmp_path, "env/conda-meta/history", "")
    write(tmp_path, "env/bin/python", "")
    write(tmp_path, "env/f.xml", TREE_XML)
    write(tmp_path, "node_modules/g.xml", TREE_XML)
    write(tmp_path, "plan.yaml", "name: p\nbase: nominal\n")
    write(tmp_path, "README.md", "# hi\n")
    return tmp_path


def test_walk_skips_hidden_folders_venvs_and_excludes(tmp_path):
    root = make_repo(tmp_path)
    found = discover([root], excludes=["build/*"])
    assert found.trees == [str(root / "trees/a.xml"), str(root / "trees/b.yaml")]
    assert sorted((f[len(str(root)) + 1:], why) for f, why in found.skipped) == [
        (".github/", "hidden folder"), (".hidden/", "hidden folder"), ("build/gen/", "excluded"),
        ("env/", "virtual environment"), ("node_modules/", "node_modules folder"),
        ("plan.yaml", "YAML without the tree keys (btcpp_format/main_tree/trees); top-level keys: base, name"),
        ("venv/", "virtual environment")]
    # a file named twice is checked once; excluding other files does not list them
    found = discover([root / "trees", root / "trees/a.xml"], excludes=["*.md"])
    assert found.trees == [str(root / "trees/a.xml"), str(root / "trees/b.yaml")] and found.skipped == []
    found = discover([root], excludes=["*.md", "build", ".github", "env", "venv", "node_modules", "plan.yaml"])
    assert "README.md" not in str(found.skipped)
    # an exclude by file glob; files given one by one are trees to judge, or, with
    # skip_non_trees (the pre-commit hook), classified by content too
    found = discover([root / "trees/a.xml", root / "plan.yaml"], excludes=["*.xml"])
    assert found.trees == [str(root / "plan.yaml")] and found.skipped == [(str(root / "trees/a.xml"), "excluded")]
    found = discover([root / "trees/a.xml", root / "plan.yaml"], excludes=["*.xml"], skip_non_trees=True)
    assert found.trees == [] and [why for _, why in found.skipped] == [
        "excluded", "YAML without the tree keys (btcpp_format/main_tree/trees); top-level keys: base, name"]


def test_validate_dir_verbose_lists_the_skipped(tmp_path, monkeypatch):
    root = make_repo(tmp_path)
    monkeypatch.chdir(root)
    r = CliRunner().invoke(main, ["validate", "--no-config", "-v", "--exclude", "build", "."])
    assert r.exit_code == 0, r.output
    assert r.stdout == ("2 file(s) checked: 2 clean, 0 error(s), 0 warning(s); 1 skipped; not walked: "
                        ".github/ (hidden folder), .hidden/ (hidden folder), build/ (excluded), "
                        "env/ (virtual environment), node_modules/ (node_modules folder), "
                        "venv/ (virtual environment)\n")
    assert "skipped plan.yaml: YAML without the tree keys" in r.stderr
    assert "skipped venv/: virtual environment" in r.stderr and "skipped build/: excluded" in r.stderr
    r = CliRunner().invoke(main, ["validate", "--no-config", "."])
    assert r.stdout == ("3 file(s) checked: 3 clean, 0 error(s), 0 warning(s); 1 skipped (--verbose lists them); "
                        "not walked: .github/ (hidden folder), .hidden/ (hidden folder), "
                        "env/ (virtual environment), node_modules/ (node_modules folder), "
                        "venv/ (virtual environment)\n")
    assert r.stderr == ""


NOT_TREES = {
    "garbage.xml": ("this is not xml\n", "garbage.xml:1:1: error: not XML: the file does not start with '<'"),
    "empty.xml": ("", "empty.xml:1:1: error: file is empty"),
    "blank.xml": ("  \n\n", "blank.xml:1:1: error: file is empty"),
    "empty.yaml": ("", "empty.yaml:1:1: error: file is empty"),
    "tree.xml": ('<tree><BehaviorTree ID="M"><AlwaysSuccess/></BehaviorTree></tree>\n',
                 "tree.xml:1:1: error: the top element must be <root>, found <tree>"),
    "launch.xml": ('<launch><node pkg="x"/></launch>\n', "launch.xml:1:1: error: the top element must be <root>, "
                   "found <launch>"),
    "bomb.yaml": ("a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{chr(97 + i)}: &{chr(97 + i)} [" + ", ".join([f"*{chr(96 + i)}"] * 9) + "]\n" for i in range(1, 10)),
        "bomb.yaml:1:4: error: YAML anchors (&a) are not allowed in tree files"),
    "config.yaml": ("repos: []\n", "config.yaml:1:1: error: "),
    "list.yaml": ("- a\n- b\n", "list.yaml:1:1: error: "),
    "notes.txt": ("<root/>\n", "notes.txt:1:1: error: not a tree file: .txt is none of the tree file types "
                  "(.xml, .btproj, .groot, .bt, .yaml, .yml)"),
    "noext": ("hello\n", "noext:1:1: error: not a tree file: no extension is none of the tree file types"),
}


@pytest.mark.parametrize("name", sorted(NOT_TREES))
def test_a_named_file_is_always_judged_never_skipped(tmp_path, monkeypatch, name):
    """Issue 25: `btrun validate garbage.xml` said "0 file(s) checked ... 1 skipped", exit 0."""
    monkeypatch.chdir(tmp_path)
    text, expected = NOT_TREES[name]
    write(tmp_path, name, text)
    r = CliRunner().invoke(main, ["validate", "--no-config", name])
    assert r.exit_code == 1, r.output
    assert r.stdout.startswith(expected), r.stdout
    assert r.stdout.splitlines()[-1].startswith("1 file(s) checked: 0 clean, "), r.stdout
    assert "skipped" not in r.stdout
    for fmt in ("json", "github", "sarif"):
        r = CliRunner().invoke(main, ["validate", "--no-config", "--format", fmt, name])
        assert r.exit_code == 1, (fmt, r.output)
    r = CliRunner().invoke(main, ["validate", "--no-config", "--format", "json", name])
    d = json.loads(r.stdout)["files"][name][0]
    assert (d["severity"], d["file"], d["line"]) == ("error", name, 1) and json.loads(r.stdout)["skipped"] == {}


def test_skip_non_trees_and_allow_empty_as_the_hook_passes_them(tmp_path, monkeypatch):
    """What the pre-commit hook sees on a commit of .pre-commit-config.yaml alone: it passes
    --skip-non-trees --allow-empty (.pre-commit-hooks.yaml), so nothing is checked and that is fine;
    without --allow-empty a run that checked nothing says so and exits 2."""
    monkeypatch.chdir(tmp_path)
    write(tmp_path, ".pre-commit-config.yaml", "repos: []\n")
    write(tmp_path, "garbage.xml", "not xml\n")
    r = CliRunner().invoke(main, ["validate", "--no-config", "--skip-non-trees", "--allow-empty",
                                  ".pre-commit-config.yaml", "garbage.xml"])
    assert (r.exit_code, r.stdout) == (0, "0 file(s) checked: 0 clean, 0 error(s), 0 warning(s); "
                                          "2 skipped (--verbose lists them)\n")
    r = CliRunner().invoke(main, ["validate", "--no-config", "--skip-non-trees", ".pre-commit-config.yaml"])
    assert r.exit_code == 2
    assert r.stderr == ("error: nothing was checked: no tree files (.xml, .btproj, .groot, .bt, .yaml, .yml) "
                        "found in the given paths (1 file(s) skipped as not trees)\n"
                        "  hint: name tree files or folders holding them; --allow-empty accepts a run that "
                        "checks nothing\n")
    r = CliRunner().invoke(main, ["validate", "--no-config", "--skip-non-trees", "--format", "json",
                                  "--allow-empty", ".pre-commit-config.yaml"])
    out = json.loads(r.stdout)
    assert r.exit_code == 0 and out["checked"] == 0
    assert out["skipped"] == {".pre-commit-config.yaml": "YAML without the tree keys "
                              "(btcpp_format/main_tree/trees); top-level keys: repos"}
    # a tree among them is checked
    write(tmp_path, "t.xml", TREE_XML.replace("AlwaysSuccess", "Nope"))
    r = CliRunner().invoke(main, ["validate", "--no-config", "--skip-non-trees", "--allow-empty",
                                  ".pre-commit-config.yaml", "t.xml"])
    assert r.exit_code == 1 and r.stdout.startswith("t.xml:1:70: error: unknown node 'Nope'")


def test_a_folder_with_nothing_checked_exits_2_unless_allow_empty(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    write(tmp_path, "plans/plan.yaml", "name: p\n")
    r = CliRunner().invoke(main, ["validate", "--no-config", "plans"])
    assert r.exit_code == 2 and r.stdout == "0 file(s) checked: 0 clean, 0 error(s), 0 warning(s); 1 skipped " \
        "(--verbose lists them)\n"
    assert r.stderr.startswith("error: nothing was checked:")
    r = CliRunner().invoke(main, ["validate", "--no-config", "--allow-empty", "plans"])
    assert r.exit_code == 0 and r.stderr == ""


@pytest.mark.parametrize("marker", ["empty-pyvenv", "pyvenv-without-python", "conda-meta", "python-without-cfg",
                                    "cfg-without-home"])
def test_a_marker_file_does_not_hide_a_folder(tmp_path, monkeypatch, marker):
    """Issue 25: an empty trees/pyvenv.cfg or a conda-meta/ folder made `btrun validate .` check
    nothing, exit 0. A folder is a virtual environment only when it looks like one."""
    monkeypatch.chdir(tmp_path)
    write(tmp_path, "trees/bad.xml", TREE_XML.replace("AlwaysSuccess", "Nope"))
    if marker == "empty-pyvenv":
        write(tmp_path, "trees/pyvenv.cfg", "")
    elif marker == "pyvenv-without-python":
        write(tmp_path, "trees/pyvenv.cfg", "home = /usr/bin\n")
    elif marker == "conda-meta":
        write(tmp_path, "trees/conda-meta/history", "")
    elif marker == "python-without-cfg":
        write(tmp_path, "trees/bin/python", "")
    else:
        write(tmp_path, "trees/pyvenv.cfg", "version = 3.11\n")
        write(tmp_path, "trees/bin/python", "")
    r = CliRunner().invoke(main, ["validate", "--no-config", "."])
    assert r.exit_code == 1, r.output
    assert r.stdout.startswith("trees/bad.xml:1:70: error: unknown node 'Nope'")
    assert r.stdout.splitlines()[-1] == "1 file(s) checked: 0 clean, 1 error(s), 0 warning(s)"


@pytest.mark.parametrize("kind", ["venv", "venv-windows", "conda", "conda-windows"])
def test_a_real_looking_venv_is_skipped_and_named_in_every_format(tmp_path, monkeypatch, kind):
    from bt_interp.formats.discover import looks_like_venv
    monkeypatch.chdir(tmp_path)
    write(tmp_path, "trees/a.xml", TREE_XML)
    write(tmp_path, "env/lib/b.xml", TREE_XML.replace("AlwaysSuccess", "Nope"))
    if kind.startswith("venv"):
        write(tmp_path, "env/pyvenv.cfg", "home = /usr/bin\ninclude-system-site-packages = false\n")
    else:
        write(tmp_path, "env/conda-meta/history", "")
    write(tmp_path, {"venv": "env/bin/python", "venv-windows": "env/Scripts/python.exe", "conda": "env/bin/python3",
                     "conda-windows": "env/python.exe"}[kind], "")
    assert looks_like_venv(tmp_path / "env") and not looks_like_venv(tmp_path / "trees")
    r = CliRunner().invoke(main, ["validate", "--no-config", "."])
    assert r.exit_code == 0, r.output
    assert r.stdout == "1 file(s) checked: 1 clean, 0 error(s), 0 warning(s); not walked: env/ (virtual environment)\n"
    r = CliRunner().invoke(main, ["validate", "--no-config", "--format", "github", "."])
    assert r.stdout == ("::notice title=btrun validate::1 file(s) checked: 1 clean, 0 error(s), 0 warning(s); "
                        "not walked: env/ (virtual environment)\n")
    out = json.loads(CliRunner().invoke(main, ["validate", "--no-config", "--format", "json", "."]).stdout)
    assert out["skipped_folders"] == {"env/": "virtual environment"} and out["summary"].endswith(
        "not walked: env/ (virtual environment)")
    log = json.loads(CliRunner().invoke(main, ["validate", "--no-config", "--format", "sarif", "."]).stdout)
    notes = log["runs"][0]["invocations"][0]["toolExecutionNotifications"]
    assert [n["message"]["text"] for n in notes] == [out["summary"], "not checked: env/: virtual environment"]
    assert notes[1]["locations"][0]["physicalLocation"]["artifactLocation"] == {"uri": "env/",
                                                                                 "uriBaseId": "%SRCROOT%"}


def test_many_skipped_folders_are_named_up_to_a_bound(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    write(tmp_path, "a.xml", TREE_XML)
    for i in range(12):
        write(tmp_path, f".d{i:02}/x.xml", TREE_XML)
    r = CliRunner().invoke(main, ["validate", "--no-config", "."])
    assert r.stdout.endswith("not walked: " + ", ".join(f".d{i:02}/ (hidden folder)" for i in range(8))
                             + " and 4 more (--verbose lists them)\n")


def test_half_edited_tree_is_reported_not_skipped(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    write(tmp_path, "t.xml", '<root BTCPP_format="4">\n  <BehaviorTree ID="M">\n    <Sequence>\n</root>\n')
    r = CliRunner().invoke(main, ["validate", "--no-config", "."])
    assert r.exit_code == 1
    assert r.stdout.startswith("t.xml:4:3: error: malformed XML"), r.stdout


def test_empty_folder_is_an_error(tmp_path):
    r = CliRunner().invoke(main, ["validate", "--no-config", str(tmp_path)])
    assert r.exit_code == 2 and "no tree files (.xml, .btproj, .groot, .bt, .yaml, .yml) found" in r.stderr
    r = CliRunner().invoke(main, ["validate", "--no-config", "--allow-empty", str(tmp_path)])
    assert (r.exit_code, r.stdout) == (0, "0 file(s) checked: 0 clean, 0 error(s), 0 warning(s)\n")


def test_validate_dir_checks_every_suffix_btrun_runs(tmp_path):
    """One suffix table (formats.TREE_EXTENSIONS): `validate DIR` used to skip the .groot and .bt
    files that `btrun f.groot` runs."""
    from bt_interp import formats
    from bt_interp.formats.discover import TREE_SUFFIXES

    assert TREE_SUFFIXES == formats.TREE_EXTENSIONS
    tree = '<root BTCPP_format="4"><BehaviorTree ID="T"><AlwaysSuccess/></BehaviorTree></root>'
    for name in ("a.groot", "b.bt", "c.btproj", "d.xml"):
        write(tmp_path, name, tree)
    write(tmp_path, "e.groot", tree.replace("AlwaysSuccess", "Nope"))
    assert sorted(Path(f).name for f in discover([tmp_path]).trees) == ["a.groot", "b.bt", "c.btproj", "d.xml",
                                                                        "e.groot"]
    r = CliRunner().invoke(main, ["validate", "--no-config", str(tmp_path)])
    assert r.exit_code == 1
    assert "e.groot:1:45: error: unknown node 'Nope'" in r.output
    assert "5 file(s) checked: 4 clean, 1 error(s)" in r.output
    r = CliRunner().invoke(main, ["run", "--no-default-plugins", str(tmp_path / "a.groot")])
    assert r.exit_code == 0, r.output
