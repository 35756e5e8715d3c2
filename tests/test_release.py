"""The release process (CHANGELOG.md, "Releasing"): the version is written once, in
bt_interp/_version.py, and everything that names it agrees -- pyproject.toml (which reads it),
`btrun --version`, CHANGELOG.md's top entry, and the tags the docs tell users to pin."""

from __future__ import annotations

import re
import sys
from pathlib import Path

from click.testing import CliRunner

from bt_interp._version import __version__
from bt_interp.cli import main

REPO = Path(__file__).resolve().parent.parent
DOCS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]


def test_the_version_is_written_once():
    text = (REPO / "pyproject.toml").read_text(encoding="utf-8")
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib
    data = tomllib.loads(text)
    assert "version" not in data["project"] and data["project"]["dynamic"] == ["version"]
    assert data["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "bt_interp._version.__version__"}
    assert re.fullmatch(r"\d+\.\d+\.\d+", __version__)
    # no other file of the package spells the version out
    spelled = [p for p in (REPO / "bt_interp").rglob("*.py") if __version__ in p.read_text(encoding="utf-8")]
    assert spelled == [REPO / "bt_interp" / "_version.py"], spelled


def test_btrun_version_prints_it():
    r = CliRunner().invoke(main, ["--version"])
    assert (r.exit_code, r.output) == (0, f"btrun, version {__version__}\n")


def test_changelog_top_entry_is_this_version():
    text = (REPO / "CHANGELOG.md").read_text(encoding="utf-8")
    headings = re.findall(r"^## (.+)$", text, re.MULTILINE)
    assert headings[:2] == ["Releasing", "Unreleased"], headings
    top = headings[2]
    assert re.fullmatch(rf"{re.escape(__version__)} - \d{{4}}-\d{{2}}-\d{{2}}", top), top
    section = text.split(f"## {top}\n", 1)[1].split("\n## ", 1)[0]
    assert "### " in section and section.count("\n- ") >= 5      # an entry that says what changed


def test_every_pinned_tag_in_the_docs_is_this_version():
    pins = []
    for doc in DOCS:
        text = doc.read_text(encoding="utf-8")
        pins += [(doc.name, m) for m in re.findall(r"rev: (v[\w.]+)", text)]
        pins += [(doc.name, m) for m in re.findall(r"<owner>/bt_interp@(v[\w.]+)", text)]
        pins += [(doc.name, m) for m in re.findall(r"`(v\d+\.\d+\.\d+)`", text)]
    assert len(pins) >= 8, pins
    assert {tag for _, tag in pins} == {f"v{__version__}"}, pins
