"""Every real BT.CPP file of the corpus: parsed, schema-checked and scanned for v3 constructs.

Never a crash; v4 files are clean; v3 files get v3 diagnostics; the malformed one gets a
precise location; includes broken by the corpus's flattened names give "included file not
found" on the include line.  (The negative file with an unknown port is the registry check's
business, not the reader's: it parses and is schema-valid.)
"""

from __future__ import annotations

import glob
import os
import re

import pytest

from bt_interp import formats
from bt_interp.formats import schema
from bt_interp.core.errors import LoadError
from bt_interp.formats import v3

CORPUS = "/work/shared/corpus/btcpp"
pytestmark = pytest.mark.skipif(not os.path.isdir(CORPUS), reason="corpus not available")


def _sources() -> dict[str, tuple[str, str]]:
    """file name -> (Format column, Notes column) from SOURCES.md."""
    out = {}
    path = os.path.join(CORPUS, "SOURCES.md")
    if not os.path.exists(path):
        return out
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            cells = [c.strip() for c in line.split("|")]
            if len(cells) > 9 and re.fullmatch(r"\d+", cells[1] or ""):
                out[cells[2].strip("`")] = (cells[6], cells[8])
    return out


SOURCES = _sources()
FILES = sorted(f for f in glob.glob(os.path.join(CORPUS, "*")) if not f.endswith(".md"))


def _run(path: str):
    """(doc or None, diagnostics) for one file: load with includes, schema, v3."""
    try:
        doc = formats.load_file(path)
    except LoadError as exc:
        return None, list(exc.diagnostics)
    return doc, schema.validate_document(doc) + v3.detect(doc)


def test_the_corpus_is_all_there():
    assert len(FILES) == 57 and len(SOURCES) == 57


@pytest.mark.parametrize("path", FILES, ids=os.path.basename)
def test_corpus_file(path):
    name = os.path.basename(path)
    fmt, notes = SOURCES.get(name, ("", ""))
    doc, diags = _run(path)
    for d in diags:
        assert d.loc is not None and d.loc.file, d
        assert d.format().startswith(d.loc.format() + ": ")
    if doc is None:
        codes = {d.code for d in diags}
        if "malformed" in fmt:
            (d,) = diags
            assert (d.code, d.loc.line, d.loc.col) == ("xml-syntax", 2, 23)
            return
        # the only other load failures are includes the flattened names broke
        # (an absolute include path outside the corpus folder is refused before it is looked for)
        assert codes <= {"include-not-found", "outside-root"} and codes, [d.format() for d in diags]
        with open(path, encoding="utf-8") as fh:
            lines = fh.read().splitlines()
        for d in diags:
            assert d.loc.file == path
            assert lines[d.loc.line - 1][d.loc.col - 1:].startswith("<include")
            if d.code == "outside-root":
                assert d.message.startswith("included file /") and "outside the include root" in d.message
            else:
                assert d.message.startswith("included file not found: ")
        # without includes the file itself is fine
        doc = formats.load_file(path, resolve_includes=False)
        diags = schema.validate_document(doc) + v3.detect(doc)
    errors = [d for d in diags if d.code != "v3"]
    assert errors == [], [d.format() for d in errors]
    v3_diags = [d for d in diags if d.code == "v3"]
    if fmt == "v4" or doc.format_version == "4":
        assert v3_diags == [], [d.format() for d in v3_diags]
    if fmt.startswith("v3"):
        assert v3_diags, "a v3 file must get v3 diagnostics"


def test_v3_constructs_named_in_the_sources_are_found():
    expected = {
        "BehaviorTree__BehaviorTree.CPP@3.8.8__examples__test_files__subtrees__Talk.xml": "SequenceStar",
        "BehaviorTree__Groot__test_data__show_all.xml": "BlackboardCheckString",
        "BehaviorTree__Groot__test_data__subtree_with_remapping.xml": "SubTree remap without braces",
        "OUXT-Polaris__robotx_behavior_tree__robotx_bt_planner__behavior_trees__task5.xml": "RetryUntilSuccesful",
    }
    for name, construct in expected.items():
        doc = formats.load_file(os.path.join(CORPUS, name), resolve_includes=False)
        assert any(construct in d.message for d in v3.detect(doc)), name


def test_corpus_round_trips_through_yaml():
    for path in FILES:
        try:
            doc = formats.load_file(path, resolve_includes=False)
        except LoadError:
            continue
        back = formats.parse(formats.dumps(formats.parse(formats.dumps(doc, "yaml"), format="yaml"), "xml"))
        back.format_version = doc.format_version
        assert formats.canonical(back) == formats.canonical(doc), path
