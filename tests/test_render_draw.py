"""Tree diagrams: DOT, SVG (own layout) and Mermaid, with the paper's symbols and trace colours."""

from __future__ import annotations

import io
import re

import pytest
from lxml import etree

from bt_interp import ManualClock, Registry, Status, loads
from bt_interp.formats import parse
from bt_interp.render.draw import draw, draw_file, statuses_from_trace
from bt_interp.engine.trace import JsonlTrace, read_jsonl

SVG_NS = "{http://www.w3.org/2000/svg}"

MISSION = """<root BTCPP_format="4" main_tree_to_execute="Mission">
  <BehaviorTree ID="Mission">
    <ReactiveSequence name="mission">
      <SubTree ID="Safety"/>
      <Sequence>
        <Fallback>
          <IsAway/>
          <KeepDistance speed="1.5"/>
        </Fallback>
        <Timeout msec="10000">
          <Survey/>
        </Timeout>
        <Parallel success_count="1" failure_count="1">
          <Surface/>
          <AlwaysSuccess/>
        </Parallel>
      </Sequence>
    </ReactiveSequence>
  </BehaviorTree>
  <BehaviorTree ID="Safety">
    <ReactiveFallback>
      <NoLeak/>
      <SetMissionAbort/>
    </ReactiveFallback>
  </BehaviorTree>
  <TreeNodesModel>
    <Condition ID="NoLeak"/>
    <Condition ID="IsAway"/>
    <Action ID="KeepDistance"><input_port name="speed"/></Action>
    <Action ID="Survey"/>
    <Action ID="Surface"/>
    <Action ID="SetMissionAbort"/>
  </TreeNodesModel>
</root>
"""
# Mission, ReactiveSequence, SubTree Safety, ReactiveFallback, NoLeak, SetMissionAbort, Sequence, Fallback,
# IsAway, KeepDistance, Timeout, Survey, Parallel, Surface, AlwaysSuccess
N_EXPANDED = 14


def doc():
    return parse(MISSION, path="mission.xml")


def svg_root(text: str):
    return etree.fromstring(text.encode("utf-8"))


def svg_nodes(text: str):
    return svg_root(text).findall(f".//{SVG_NS}g[@class]")


def node_groups(text: str):
    return [g for g in svg_nodes(text) if g.get("class").split()[0] == "node"]


def texts(g) -> list[str]:
    return [t.text for t in g.iter(f"{SVG_NS}text")]


# ---------------------------------------------------------------------------------------------
# SVG
# ---------------------------------------------------------------------------------------------

def test_svg_is_valid_xml_with_one_group_per_node_and_one_edge_per_child():
    text = draw(doc(), "svg")
    root = svg_root(text)
    assert root.tag == f"{SVG_NS}svg"
    assert len(node_groups(text)) == N_EXPANDED
    edges = root.find(f".//{SVG_NS}g[@class='edges']")
    assert len(edges.findall(f"{SVG_NS}path")) == N_EXPANDED - 1


def test_svg_paths_are_the_runtime_paths():
    reg = Registry()
    for cid in ("NoLeak", "IsAway"):
        reg.register_condition(cid, lambda: True)
    for aid in ("Survey", "Surface", "SetMissionAbort"):
        reg.register_action(aid, lambda: True)
    reg.register_action("KeepDistance", lambda speed: True)
    tree = loads(MISSION, registry=reg, clock=ManualClock())
    drawn = {g.get("data-path") for g in node_groups(draw(doc(), "svg"))}
    assert drawn == {n.path for n in tree.nodes}


def test_svg_uses_the_papers_symbols_and_shapes():
    groups = {g.get("data-path"): g for g in node_groups(draw(doc(), "svg"))}
    assert texts(groups["Mission"]) == ["→ mission", "ReactiveSequence"]
    assert texts(groups["Mission/Safety/ReactiveFallback"]) == ["?", "ReactiveFallback"]
    assert texts(groups["Mission/Sequence/Parallel"])[0] == "⇉"
    assert texts(groups["Mission/Sequence/Timeout"]) == ["◇ Timeout 10 s"]
    assert texts(groups["Mission/Safety"]) == ["▸ Safety"]
    assert texts(groups["Mission/Sequence/Fallback/KeepDistance"]) == ["KeepDistance", "speed=1.5"]
    # conditions are stadiums (rx = half the height), decorators polygons, subtrees double-barred boxes
    cond = groups["Mission/Safety/ReactiveFallback/NoLeak"]
    assert "condition" in cond.get("class")
    rect = cond.find(f"{SVG_NS}rect")
    assert float(rect.get("rx")) == pytest.approx(float(rect.get("height")) / 2, abs=0.1)
    assert groups["Mission/Sequence/Timeout"].find(f"{SVG_NS}polygon") is not None
    assert len(groups["Mission/Safety"].findall(f"{SVG_NS}line")) == 2
    assert "action" in groups["Mission/Sequence/Timeout/Survey"].get("class")


def test_svg_layout_is_layered_and_parents_sit_over_their_children():
    groups = {g.get("data-path"): g for g in node_groups(draw(doc(), "svg"))}

    def box(path):
        shape = groups[path].find(f"{SVG_NS}rect")
        if shape is None:
            pts = [tuple(map(float, p.split(","))) for p in groups[path].find(f"{SVG_NS}polygon").get("points").split()]
            xs, ys = [p[0] for p in pts], [p[1] for p in pts]
            return min(xs), min(ys), max(xs) - min(xs), max(ys) - min(ys)
        return tuple(float(shape.get(k)) for k in ("x", "y", "width", "height"))

    seq = box("Mission/Sequence")
    kids = [box(f"Mission/Sequence/{k}") for k in ("Fallback", "Timeout", "Parallel")]
    assert all(k[1] > seq[1] + seq[3] for k in kids)          # children below the parent
    assert len({round(k[1], 1) for k in kids}) == 1            # on one row
    assert kids[0][0] + kids[0][2] < kids[1][0] < kids[1][0] + kids[1][2] < kids[2][0]  # in order, no overlap
    centre = seq[0] + seq[2] / 2
    assert kids[0][0] < centre < kids[2][0] + kids[2][2]


def test_labels_are_escaped_in_every_format():
    text = """<root BTCPP_format="4"><BehaviorTree ID="T">
      <Sequence name="a &lt;b&gt; &amp; &quot;c&quot; #1">
        <Script code="x := 'a&lt;b'"/>
        <AlwaysSuccess/>
      </Sequence></BehaviorTree></root>"""
    d = parse(text)
    svg = draw(d, "svg")
    root = svg_root(svg)  # would raise on a bad escape
    assert any(t.text == '→ a <b> & "c" #1' for t in root.iter(f"{SVG_NS}text"))
    dot = draw(d, "dot")
    assert r'label="→ a <b> & \"c\" #1\nSequence"' in dot
    mm = draw(d, "mermaid")
    assert "→ a #lt;b#gt; #amp; #quot;c#quot; #35;1" in mm
    assert '"c"' not in mm and "<b>" not in mm


# ---------------------------------------------------------------------------------------------
# DOT and Mermaid
# ---------------------------------------------------------------------------------------------

def test_dot_has_every_node_and_edge_with_kind_shapes():
    dot = draw(doc(), "dot")
    assert dot.startswith('digraph "Mission" {') and dot.rstrip().endswith("}")
    nodes = re.findall(r"^  (n\d+) \[(.*)\];$", dot, re.M)
    edges = re.findall(r"^  (n\d+) -> (n\d+);$", dot, re.M)
    assert len(nodes) == N_EXPANDED and len(edges) == N_EXPANDED - 1
    assert {b for _, b in edges} == {k for k, _ in nodes} - {"n1"}  # a tree: every node but the root has a parent
    attrs = {re.search(r'tooltip="([^"]*)"', a).group(1): a for _, a in nodes}
    assert "shape=ellipse" in attrs["Mission/Sequence/Fallback/IsAway"]
    assert "shape=hexagon" in attrs["Mission/Sequence/Timeout"]
    assert "peripheries=2" in attrs["Mission/Safety"]
    assert 'label="⇉\\nParallel\\nsuccess_count=1\\nfailure_count=1"' in attrs["Mission/Sequence/Parallel"]


def test_mermaid_shapes_edges_and_fenced_markdown():
    mm = draw(doc(), "mermaid")
    lines = mm.splitlines()
    assert lines[0] == "flowchart TD"
    decls = [ln for ln in lines if re.match(r"^  n\d+[\[\(\{]", ln)]
    edges = [ln for ln in lines if re.match(r"^  n\d+ --> n\d+$", ln)]
    assert len(decls) == N_EXPANDED and len(edges) == N_EXPANDED - 1
    assert any(ln.endswith('(["NoLeak"])') for ln in decls)          # condition: stadium
    assert any(ln.endswith('[["▸ Safety"]]') for ln in decls)        # subtree: subroutine
    assert any(ln.endswith('{{"◇ Timeout 10 s"}}') for ln in decls)  # decorator: hexagon
    assert "classDef condition" in mm and re.search(r"^  class [n\d,]+ condition$", mm, re.M)
    md = draw(doc(), "md")
    assert md.startswith("```mermaid\nflowchart TD\n") and md.endswith("```\n")
    assert md[len("```mermaid\n"):-len("```\n")] == mm


def test_subtrees_can_stay_collapsed_and_other_trees_can_be_drawn():
    collapsed = draw(doc(), "svg", expand_subtrees=False)
    paths = {g.get("data-path") for g in node_groups(collapsed)}
    assert "Mission/Safety" in paths and not any(p.startswith("Mission/Safety/") for p in paths)
    safety = draw(doc(), "svg", tree_id="Safety")
    assert {g.get("data-path") for g in node_groups(safety)} == {
        "Safety", "Safety/NoLeak", "Safety/SetMissionAbort"}


def test_recursive_subtrees_stop_at_the_cycle():
    text = """<root BTCPP_format="4" main_tree_to_execute="A">
      <BehaviorTree ID="A"><Sequence><SubTree ID="B"/></Sequence></BehaviorTree>
      <BehaviorTree ID="B"><Sequence><SubTree ID="A"/></Sequence></BehaviorTree></root>"""
    paths = [g.get("data-path") for g in node_groups(draw(parse(text), "svg"))]
    assert paths == ["A", "A/B", "A/B/Sequence", "A/B/Sequence/A"]


def test_kinds_come_from_the_registry_when_the_file_has_no_model():
    text = """<root BTCPP_format="4"><BehaviorTree ID="T"><Fallback>
        <BatteryOk/><Recharge/><IsDocked/></Fallback></BehaviorTree></root>"""
    reg = Registry()

    @reg.condition("BatteryOk")
    def battery_ok() -> bool:
        return True

    guessed = draw(parse(text), "mermaid")
    assert '["BatteryOk"]' in guessed and '(["IsDocked"])' in guessed  # no registry: guessed from the ID
    known = draw(parse(text), "mermaid", registry=reg)
    assert '(["BatteryOk"])' in known and '["Recharge"]' in known


def test_unknown_format_is_a_clear_error():
    with pytest.raises(ValueError, match="unknown diagram format 'png'.*dot, svg, mermaid, md"):
        draw(doc(), "png")
    with pytest.raises(ValueError, match="no tree 'Nope'"):
        draw(doc(), "svg", tree_id="Nope")


# ---------------------------------------------------------------------------------------------
# statuses from a trace
# ---------------------------------------------------------------------------------------------

RUN = """<root BTCPP_format="4"><BehaviorTree ID="T">
  <ReactiveSequence>
    <Check/>
    <Fallback><Fails/><Work/></Fallback>
  </ReactiveSequence></BehaviorTree></root>"""


def traced_records(ticks_ok: int):
    """Check succeeds `ticks_ok` times then fails, so the running Work is halted."""
    reg = Registry()
    state = {"n": 0}

    @reg.condition("Check")
    def check() -> bool:
        state["n"] += 1
        return state["n"] <= ticks_ok

    @reg.condition("Fails")
    def fails() -> bool:
        return False

    @reg.action("Work")
    def work():
        while True:
            yield

    buf = io.StringIO()
    tree = loads(RUN, registry=reg, clock=ManualClock())
    trace = JsonlTrace(buf)
    tree.add_listener(trace)
    for _ in range(ticks_ok + 1):
        tree.tick()
    path = "trace.jsonl"
    return buf.getvalue(), path


def test_statuses_from_trace_keeps_last_status_and_marks_halts(tmp_path):
    text, name = traced_records(2)
    p = tmp_path / name
    p.write_text(text)
    st = statuses_from_trace(read_jsonl(str(p)))
    assert st["T/Check"] == "FAILURE"
    assert st["T/Fallback/Fails"] == "FAILURE"
    assert st["T/Fallback/Work"] == "HALTED"
    assert st["T"] == "FAILURE"
    svg = draw(parse(RUN), "svg", statuses=st)
    cls = {g.get("data-path"): g.get("class") for g in node_groups(svg)}
    assert cls["T/Check"].endswith("failure") and cls["T/Fallback/Work"].endswith("halted")
    work = next(g for g in node_groups(svg) if g.get("data-path") == "T/Fallback/Work")
    assert work.find(f"{SVG_NS}rect").get("stroke-dasharray")
    assert svg_root(svg).find(f".//{SVG_NS}g[@class='legend']") is not None
    # names work as keys too
    by_name = draw(parse(RUN), "mermaid", statuses={"Check": "SUCCESS"})
    assert re.search(r"^  class n2 success$", by_name, re.M)


def test_draw_file_picks_the_format_by_extension(tmp_path):
    tree = tmp_path / "m.xml"
    tree.write_text(MISSION)
    text, _ = traced_records(1)
    trace = tmp_path / "t.jsonl"
    trace.write_text(text)
    for ext, check in ((".svg", lambda s: svg_root(s) is not None), (".dot", lambda s: s.startswith("digraph")),
                       (".md", lambda s: s.startswith("```mermaid")), (".mmd", lambda s: s.startswith("flowchart"))):
        out = tmp_path / f"tree{ext}"
        draw_file(str(tree), str(out))
        assert check(out.read_text(encoding="utf-8")), ext
    draw_file(str(tree), str(tmp_path / "c.svg"), trace=str(trace), tree_id="Safety", expand_subtrees=False)
    assert len(node_groups((tmp_path / "c.svg").read_text(encoding="utf-8"))) == 3
    with pytest.raises(ValueError, match=r"'\.png' is not a diagram format \(use \.svg"):
        draw_file(str(tree), str(tmp_path / "tree.png"))
    assert not (tmp_path / "tree.png").exists()


def test_status_enum_values_match_the_colour_table():
    from bt_interp.render.draw import STATUS_COLORS
    assert {s.value for s in Status} <= set(STATUS_COLORS)


# ---------------------------------------------------------------------------------------------
# layouts, depth, wrapping (issue 18: the expanded AUV mission was 6584 px in one row)
# ---------------------------------------------------------------------------------------------
from pathlib import Path  # noqa: E402

from click.testing import CliRunner  # noqa: E402

from bt_interp.cli import main  # noqa: E402

AUV = str(Path(__file__).resolve().parent.parent / "trees" / "auv_mission.xml")


def boxes(text):
    """{path: (x, y, w, h)} of every node's outline."""
    out = {}
    for g in node_groups(text):
        shape = g.find(f"{SVG_NS}rect")
        if shape is None:
            pts = [tuple(map(float, p.split(","))) for p in g.find(f"{SVG_NS}polygon").get("points").split()]
            xs, ys = [p[0] for p in pts], [p[1] for p in pts]
            out[g.get("data-path")] = (min(xs), min(ys), max(xs) - min(xs), max(ys) - min(ys))
        else:
            out[g.get("data-path")] = tuple(float(shape.get(k)) for k in ("x", "y", "width", "height"))
    return out


def no_overlaps(bx):
    items = list(bx.values())
    for i, a in enumerate(items):
        for b in items[i + 1:]:
            if a[0] < b[0] + b[2] and b[0] < a[0] + a[2] and a[1] < b[1] + b[3] and b[1] < a[1] + a[3]:
                return False
    return True


def size(text):
    root = svg_root(text)
    return float(root.get("width")), float(root.get("height"))


def auv_doc():
    from bt_interp.formats import load_file
    return load_file(AUV)


def test_wide_levels_wrap_into_rows_that_fit_and_never_overlap():
    text = draw(auv_doc(), "svg")
    bx = boxes(text)
    assert len(bx) == 90  # every node of the expanded mission (BottomLock, issue 15; 12 nodes of issue 24)
    w, h = size(text)
    assert w <= 1700 and h < 2200   # 90 nodes (issue 24) in rows that fit 1,700 px
    assert all(x >= 0 and y >= 0 and x + bw <= w and y + bh <= h for x, y, bw, bh in bx.values())
    assert no_overlaps(bx)
    # the root's five branches no longer share one row: Execution and Finalisation sit below Safety
    assert bx["AUVMission/Execution"][1] > bx["AUVMission/Safety"][1]
    edges = svg_root(text).find(f".//{SVG_NS}g[@class='edges']")
    assert len(edges.findall(f"{SVG_NS}path")) == 89
    # without wrapping: the old single row
    one_row = draw(auv_doc(), "svg", wrap=None)
    assert size(one_row)[0] > 6000 and no_overlaps(boxes(one_row))


def test_left_right_layout_puts_children_right_of_their_parent_in_order():
    text = draw(doc(), "svg", layout="lr")
    bx = boxes(text)
    seq = bx["Mission/Sequence"]
    kids = [bx[f"Mission/Sequence/{k}"] for k in ("Fallback", "Timeout", "Parallel")]
    assert all(k[0] > seq[0] + seq[2] for k in kids)  # to the right
    assert len({round(k[0], 1) for k in kids}) == 1    # one column
    assert kids[0][1] + kids[0][3] < kids[1][1] < kids[1][1] + kids[1][3] < kids[2][1]  # top to bottom
    assert no_overlaps(bx)
    assert "rankdir=LR" in draw(doc(), "dot", layout="lr")
    assert draw(doc(), "mermaid", layout="lr").startswith("flowchart LR\n")
    with pytest.raises(ValueError, match="unknown layout 'up'"):
        draw(doc(), "svg", layout="up")


def test_depth_collapses_subtrees_below_it_and_says_how_many_nodes_they_hold():
    text = draw(auv_doc(), "svg", depth=0)
    groups = {g.get("data-path"): g for g in node_groups(text)}
    assert sorted(groups) == ["AUVMission"] + sorted(f"AUVMission/{b}" for b in (
        "Safety", "Preparation", "Synchronisation", "Execution", "Finalisation"))
    assert texts(groups["AUVMission/Safety"]) == ["▸ Safety", "+35 nodes"]  # with BottomLock (issue 15) and issue 24
    assert texts(groups["AUVMission/Execution"]) == ["▸ Execution", "+7 nodes"]
    assert len(boxes(draw(auv_doc(), "svg", depth=1))) == 90  # nothing deeper to collapse in this tree
    assert "+35 nodes" in draw(auv_doc(), "mermaid", depth=0)


def test_draw_command_takes_layout_depth_and_wrap(tmp_path):
    out = tmp_path / "auv.svg"
    r = CliRunner().invoke(main, ["draw", AUV, "-o", str(out), "--layout", "lr", "--depth", "0"])
    assert r.exit_code == 0, r.output
    bx = boxes(out.read_text())
    assert len(bx) == 6 and bx["AUVMission/Safety"][0] > bx["AUVMission"][0] + bx["AUVMission"][2]
    r = CliRunner().invoke(main, ["draw", AUV, "-o", str(out), "--wrap", "0"])
    assert size(out.read_text())[0] > 6000
    r = CliRunner().invoke(main, ["draw", AUV, "-o", str(out), "--layout", "diagonal"])
    assert r.exit_code == 2 and "'diagonal' is not one of 'tb', 'lr'" in r.output
