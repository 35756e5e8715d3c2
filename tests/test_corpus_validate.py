"""`btrun validate` over the 57 real BT.CPP files of the shared corpus.

Never a crash; every problem located; the negative files get their precise diagnostic;
v4 files whose custom nodes are declared (in the file, or in the nav2 palette) are clean
except for includes broken by the corpus' flattened file names.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from bt_interp import Registry, formats
from bt_interp.cli import validate_file

# shared/ lies beside the checkout (here and in CI)
CORPUS = Path(__file__).resolve().parents[2] / "shared" / "corpus" / "btcpp"
FILES = sorted(p for p in CORPUS.glob("*") if p.suffix in (".xml", ".btproj")) if CORPUS.is_dir() else []
NAV2_PALETTE = CORPUS / "ros-navigation__navigation2__nav2_behavior_tree__nav2_tree_nodes.xml"

pytestmark = pytest.mark.skipif(not FILES, reason="shared corpus not found")


@pytest.fixture(scope="module")
def registry():
    return Registry()


@pytest.fixture(scope="module")
def nav2_models():
    return formats.load_file(str(NAV2_PALETTE), resolve_includes=False).models


def _diags(path, registry, models=None):
    return validate_file(str(path), registry, models=models)


def test_the_corpus_has_57_files():
    assert len(FILES) == 57


@pytest.mark.parametrize("path", FILES, ids=[p.name[:80] for p in FILES])
def test_every_file_validates_without_crashing_and_every_problem_is_located(path, registry):
    for d in _diags(path, registry):
        assert d.loc is not None and d.loc.file and d.loc.line >= 1, d.format()
        assert d.message


def by_name(fragment: str) -> Path:
    (match,) = [p for p in FILES if fragment in p.name]
    return match


def messages(path, registry, models=None):
    return [(d.loc.line, d.message) for d in _diags(path, registry, models)]


def test_negative_timeout_port(registry):
    msgs = messages(by_name("corpus2"), registry)
    assert any("has no port 'timeout_ms'" in m for _, m in msgs)
    assert any("missing the required port 'msec'" in m for _, m in msgs)


def test_negative_malformed_xml(registry):
    (d,) = _diags(by_name("04908b8"), registry)
    assert "malformed XML" in d.message and (d.loc.line, d.loc.col) == (2, 23)


def test_negative_lowercase_inverter(registry):
    ds = [d for d in _diags(by_name("application_example"), registry) if "'inverter'" in d.message]
    assert ds and "did you mean 'Inverter'" in ds[0].hint


def test_broken_includes_are_located_on_the_include_line(registry):
    ds = _diags(by_name("blueye_bt__behavior_trees__MissionControl"), registry)
    inc = [d for d in ds if "included file not found" in d.message]
    assert len(inc) == 8
    text = by_name("blueye_bt__behavior_trees__MissionControl").read_text().splitlines()
    for d in inc:
        assert "<include" in text[d.loc.line - 1]


@pytest.mark.parametrize("fragment", ["BehaviorTree.CPP@3.8.8__examples__test_files__subtrees__Talk",
                                      "Groot__test_data__show_all", "robotx_bt_planner__behavior_trees__task5"])
def test_v3_files_are_reported_as_v3(fragment, registry):
    ds = _diags(by_name(fragment), registry)
    assert any(d.code == "v3" or "v3" in d.message for d in ds)


V4_DECLARED = [p for p in FILES if "ros-navigation__navigation2__nav2_bt_navigator" in p.name
               and "@humble" not in p.name]


@pytest.mark.parametrize("path", V4_DECLARED, ids=[p.name[-60:] for p in V4_DECLARED])
def test_nav2_v4_trees_are_clean_with_the_nav2_palette(path, registry, nav2_models):
    ds = _diags(path, registry, nav2_models)
    assert [d.format() for d in ds if d.severity == "error"] == []


@pytest.mark.parametrize("fragment", ["blueye_bt__behavior_trees__UnDocking", "blueye_bt__behavior_trees__Transit_1",
                                      "turtlebot3_behavior_demos__tb_autonomy__bt_xml__tree_naive",
                                      "auto-apms__auto_apms_examples__behavior__my_behavior_tree"])
def test_v4_files_with_their_own_tree_nodes_model_are_clean(fragment, registry):
    ds = _diags(by_name(fragment), registry)
    assert [d.format() for d in ds if d.severity == "error"] == []
