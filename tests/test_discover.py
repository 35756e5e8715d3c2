"""Which files `btrun validate DIR` and the hook treat as trees (bt_interp.discover), through the CLI too."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from bt_interp.cli import main
from bt_interp.discover import discover, tree_kind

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
    ("deep.yaml", "a: " + "[" * 5000 + "]" * 5000 + "\n", "YAML without the tree keys "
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
    write(tmp_path, "venv/lib/e.xml", TREE_XML)
    write(tmp_path, "env/conda-meta/history", "")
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
    # an exclude by file glob, and files given one by one are classified by content too
    found = discover([root / "trees/a.xml", root / "plan.yaml"], excludes=["*.xml"])
    assert found.trees == [] and [why for _, why in found.skipped] == [
        "excluded", "YAML without the tree keys (btcpp_format/main_tree/trees); top-level keys: base, name"]


def test_validate_dir_verbose_lists_the_skipped(tmp_path, monkeypatch):
    root = make_repo(tmp_path)
    monkeypatch.chdir(root)
    r = CliRunner().invoke(main, ["validate", "--no-config", "-v", "--exclude", "build", "."])
    assert r.exit_code == 0, r.output
    assert r.stdout == "2 file(s) checked: 2 clean, 0 error(s), 0 warning(s); 1 skipped\n"
    assert "skipped plan.yaml: YAML without the tree keys" in r.stderr
    assert "skipped venv/: virtual environment" in r.stderr and "skipped build/: excluded" in r.stderr
    r = CliRunner().invoke(main, ["validate", "--no-config", "."])
    assert r.stdout == "3 file(s) checked: 3 clean, 0 error(s), 0 warning(s); 1 skipped (--verbose lists them)\n"
    assert r.stderr == ""


def test_only_non_trees_given_is_clean_and_says_so(tmp_path, monkeypatch):
    """What the hook sees on a commit of .pre-commit-config.yaml alone: nothing to check, exit 0."""
    monkeypatch.chdir(tmp_path)
    write(tmp_path, ".pre-commit-config.yaml", "repos: []\n")
    r = CliRunner().invoke(main, ["validate", "--no-config", ".pre-commit-config.yaml"])
    assert (r.exit_code, r.stdout) == (0, "0 file(s) checked: 0 clean, 0 error(s), 0 warning(s); "
                                          "1 skipped (--verbose lists them)\n")
    r = CliRunner().invoke(main, ["validate", "--no-config", "--format", "json",
                                                  ".pre-commit-config.yaml"])
    assert json.loads(r.stdout)["skipped"] == {".pre-commit-config.yaml": "YAML without the tree keys "
                                               "(btcpp_format/main_tree/trees); top-level keys: repos"}


def test_half_edited_tree_is_reported_not_skipped(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    write(tmp_path, "t.xml", '<root BTCPP_format="4">\n  <BehaviorTree ID="M">\n    <Sequence>\n</root>\n')
    r = CliRunner().invoke(main, ["validate", "--no-config", "."])
    assert r.exit_code == 1
    assert r.stdout.startswith("t.xml:4:3: error: malformed XML"), r.stdout


def test_empty_folder_is_a_usage_error(tmp_path):
    r = CliRunner().invoke(main, ["validate", "--no-config", str(tmp_path)])
    assert r.exit_code == 2 and "no tree files (.xml, .btproj, .groot, .bt, .yaml, .yml) found" in r.stderr


def test_validate_dir_checks_every_suffix_btrun_runs(tmp_path):
    """One suffix table (formats.TREE_EXTENSIONS): `validate DIR` used to skip the .groot and .bt
    files that `btrun f.groot` runs."""
    from bt_interp import formats
    from bt_interp.discover import TREE_SUFFIXES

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
