"""Every file btrun writes goes through `bt_interp.core.safewrite` (issue 25): never through a link
(a symbolic link, dangling or not, or a hard link at the target is replaced, and what it points
at is left as it was), whole or not at all (no temporary left beside it), and a folder that is
a link is refused.  Each writer, through the CLI."""

from __future__ import annotations

import json
import os
import sqlite3
from pathlib import Path

import pytest
from click.testing import CliRunner

from bt_interp.cli import main

REPO = Path(__file__).resolve().parent.parent
MISSION = str(REPO / "trees" / "auv_mission.xml")
DATA = Path(__file__).parent / "data" / "campaign"
MINI_PLUGIN = str(DATA / "mini_auv.py")
MINI_TREE = str(DATA / "mini_mission.xml")
MINI_FRAGILE = str(DATA / "mini_fragile.xml")
MINI_PLAN = str(DATA / "mini_plan.yaml")

TREE = """<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence>
      <Script code="n := 1"/>
      <ScriptCondition code="n == 1"/>
    </Sequence>
  </BehaviorTree>
</root>
"""
SECRET = "do not touch: 7c1e\n"


def btrun(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


@pytest.fixture
def work(tmp_path, monkeypatch):
    """A working folder with a tree in it, a victim file outside it; run from inside."""
    d = tmp_path / "work"
    d.mkdir()
    (d / "tree.xml").write_text(TREE)
    (tmp_path / "victim.txt").write_text(SECRET)
    monkeypatch.chdir(d)
    return d


def victim(work):
    return work.parent / "victim.txt"


def plant(work, name, how):
    """Put a link at `name`: to the victim ('link'), to a missing file outside ('dangling') or
    another name of the victim ('hard')."""
    p = work / name
    p.parent.mkdir(parents=True, exist_ok=True)
    if how == "link":
        p.symlink_to(victim(work))
    elif how == "dangling":
        p.symlink_to(work.parent / "created-outside")
    else:
        os.link(victim(work), p)
    return p


def untouched(work, p):
    assert victim(work).read_text() == SECRET
    assert not (work.parent / "created-outside").exists()
    assert p.is_file() and not p.is_symlink() and p.stat().st_nlink == 1
    assert not [q.name for q in p.parent.iterdir() if q.name.endswith(".tmp")]


def a_trace(work):
    r = btrun("tree.xml", "--no-default-plugins", "-q", "--trace", "made.jsonl")
    assert r.exit_code == 0, r.output
    return "made.jsonl"


HOWS = ["link", "dangling", "hard"]


@pytest.mark.parametrize("how", HOWS)
def test_trace_and_logs_of_a_run_never_write_through_a_link(work, how):
    for name in ("t.jsonl", "l.btlog", "l.db3"):
        plant(work, name, how)
    r = btrun("tree.xml", "--no-default-plugins", "-q", "--trace", "t.jsonl", "--log", "l.btlog")
    assert r.exit_code == 0, r.output
    r = btrun("tree.xml", "--no-default-plugins", "-q", "--log", "l.db3")
    if how == "hard":       # another name of a file that is not a log: someone's data, refused
        assert r.exit_code == 2 and "error: --log 'l.db3' exists and is not an SQLite database" in r.output
        assert victim(work).read_text() == SECRET
        (work / "l.db3").unlink()
        plant(work, "l.db3", "link")
        r = btrun("tree.xml", "--no-default-plugins", "-q", "--log", "l.db3")
    assert r.exit_code == 0, r.output
    for name in ("t.jsonl", "l.btlog", "l.db3"):
        untouched(work, work / name)
    assert json.loads((work / "t.jsonl").read_text().splitlines()[0])["type"] == "run"
    assert (work / "l.btlog").read_bytes().startswith(b"BTCPP4-FileLogger2")
    con = sqlite3.connect(work / "l.db3")
    assert con.execute("SELECT COUNT(*) FROM Transitions").fetchone()[0] > 0
    con.close()


@pytest.mark.parametrize("how", HOWS)
@pytest.mark.parametrize("suffix", [".png", ".svg"])
def test_plots_never_write_through_a_link(work, how, suffix):
    p = plant(work, "p" + suffix, how)
    r = btrun(MISSION, "--sim", "-q", "--time-limit", "20", "--plot", p.name)
    assert r.exit_code in (0, 1), r.output
    assert f"plot written to {p.name}" in r.output
    untouched(work, p)
    q = plant(work, "q" + suffix, how if how != "hard" else "link")
    r = btrun("replay", a_trace(work), "-q", "--plot", q.name)
    assert r.exit_code == 0, r.output
    untouched(work, q)


@pytest.mark.parametrize("how", HOWS)
def test_nodes_convert_draw_export_never_write_through_a_link(work, how):
    trace = a_trace(work)
    outs = {"nodes.txt": ["nodes", "--no-default-plugins", "-o", "nodes.txt"],
            "tree.yaml": ["convert", "tree.xml", "-o", "tree.yaml"],
            "tree.svg": ["draw", "tree.xml", "-o", "tree.svg"],
            "e.btlog": ["export", trace, "-o", "e.btlog"],
            "e.db3": ["export", trace, "-o", "e.db3"]}
    for name, args in outs.items():
        p = plant(work, name, how)
        r = btrun(*args)
        if how == "hard" and name == "e.db3":   # another name of a file that is not a log: refused
            assert r.exit_code == 2 and "error: -o 'e.db3' exists and is not an SQLite database" in r.output
            assert victim(work).read_text() == SECRET
            continue
        assert r.exit_code == 0, (args, r.output)
        untouched(work, p)
    assert "Main" in (work / "tree.yaml").read_text()
    assert (work / "tree.svg").read_text().startswith("<")


def test_examples_never_write_through_a_link(work):
    p = plant(work, "ex/trees/auv_mission.xml", "link")
    r = btrun("examples", "ex", "--force")
    assert r.exit_code == 0, r.output
    untouched(work, p)
    assert p.read_text() == Path(MISSION).read_text()


def campaign(out, tree=MINI_FRAGILE, *extra):
    return btrun("campaign", tree, "--plan", MINI_PLAN, "-o", out, "--plugin", MINI_PLUGIN, "--no-default-plugins",
                 *extra)


def test_campaign_files_replace_links_and_never_follow_them(work):
    out = work / "results"
    plant(work, "results/report.md", "link")
    plant(work, "results/report.html", "hard")
    plant(work, "results/runs.csv", "dangling")
    outside = work.parent / "elsewhere"
    outside.mkdir()
    (outside / "r00001.yaml").write_text("mine\n")
    (outside / "r00002.png").write_text("mine\n")
    (out / "failures").symlink_to(outside)
    (out / "worst").symlink_to(outside)
    r = campaign(out)
    assert r.exit_code == 1 and "5 runs, 1 passed every property, 4 failed" in r.output, r.output
    for name in ("report.md", "report.html", "runs.csv", "passfail.png"):
        untouched(work, out / name)
    assert "Campaign 'mini-faults'" in (out / "report.md").read_text()
    for sub in ("failures", "worst"):
        assert (out / sub).is_dir() and not (out / sub).is_symlink()
    assert sorted(p.name for p in outside.iterdir()) == ["r00001.yaml", "r00002.png"]
    assert (outside / "r00001.yaml").read_text() == "mine\n"
    assert len(list((out / "failures").glob("r*.yaml"))) == 4
    # --fresh removes its own files, never through a link to another folder
    (out / "failures").rename(work / "old-failures")
    (out / "failures").symlink_to(outside)
    r = campaign(out, MINI_FRAGILE, "--fresh", "--no-report")
    assert r.exit_code == 1, r.output
    assert sorted(p.name for p in outside.iterdir()) == ["r00001.yaml", "r00002.png"]


def test_a_campaign_folder_that_is_a_link_is_refused(work):
    real = work.parent / "real-results"
    real.mkdir()
    (work / "results").symlink_to(real)
    r = campaign(work / "results")
    assert r.exit_code == 2, r.output
    assert (f"error: cannot write '{work / 'results'}': it is a symbolic link (to '{real}'); btrun does not "
            "write through links") in r.output
    assert "hint: name the folder it points to, or another folder" in r.output
    assert list(real.iterdir()) == []
    assert campaign(real).exit_code == 1


@pytest.mark.parametrize("args,message", [
    (["nodes", "--no-default-plugins", "-o", "sub"], "Invalid value for '-o' / '--output': File 'sub' is a directory"),
    (["convert", "tree.xml", "-o", "missing/t.yaml"], "error: cannot write 'missing/t.yaml': No such file or directory"),
    (["tree.xml", "--no-default-plugins", "-q", "--trace", "missing/t.jsonl"],
     "error: cannot write 'missing/t.jsonl': No such file or directory"),
    (["tree.xml", "--no-default-plugins", "-q", "--log", "missing/t.btlog"],
     "error: --log missing/t.btlog: cannot write it: its folder does not exist"),
    (["tree.xml", "--no-default-plugins", "-q", "--log", "sub.btlog"],
     "Invalid value for '--log': File 'sub.btlog' is a directory"),
])
def test_an_output_that_cannot_be_made_is_a_clear_error(work, args, message):
    (work / "sub").mkdir()
    (work / "sub.btlog").mkdir()
    r = btrun(*args)
    assert r.exit_code == 2, r.output
    assert message in r.output and "internal error" not in r.output
    assert sorted(p.name for p in work.iterdir()) == ["sub", "sub.btlog", "tree.xml"]


def test_a_failed_write_leaves_the_old_file_whole(work):
    """convert refuses output that would not load back: the file there stays as it was, no temporary."""
    (work / "old.yaml").write_text("kept\n")
    deep = "".join("<Inverter>" for _ in range(300)) + "<AlwaysSuccess/>" + "".join("</Inverter>" for _ in range(300))
    (work / "deep.xml").write_text(f'<root BTCPP_format="4"><BehaviorTree ID="M">{deep}</BehaviorTree></root>')
    r = btrun("convert", "deep.xml", "-o", "old.yaml")
    assert r.exit_code == 2
    assert (work / "old.yaml").read_text() == "kept\n"
    assert not [q for q in work.iterdir() if q.name.endswith(".tmp")]


# -- the report shows text from a tree as text, and embeds only its own pictures ----------------
PNG = b"\x89PNG\r\n\x1a\n" + b"SECRET-PICTURE-5e2b" * 8


@pytest.mark.parametrize("where", ["absolute", "dotdot", "html"])
def test_a_node_name_in_markdown_image_syntax_is_text_and_embeds_nothing(work, where):
    import base64
    secret = work.parent / "secret.png"
    secret.write_bytes(PNG)
    (work.parent / "secret.svg").write_text("<svg>SECRET-SVG-5e2b</svg>")
    name = {"absolute": f"![pwn]({secret})",
            "dotdot": "![pwn](../../secret.png) ![s](../../secret.svg)",
            "html": '<img src="../../secret.png"> <script>alert(1)</script> | **bold** `x`'}[where]
    from xml.sax.saxutils import quoteattr
    tree = work / "hazard.xml"
    tree.write_text(Path(MINI_TREE).read_text().replace(
        '<ReactiveSequence name="root">',
        f'<ReactiveSequence name="root">\n<MiniHazard mode="raise" name={quoteattr(name)}/>'))
    plan = work / "plan.yaml"
    plan.write_text(Path(MINI_PLAN).read_text().replace("base: mini.yaml", f"base: {DATA / 'mini.yaml'}")
                    .replace("name: mini-faults", "name: '![plan](/etc/x.png) <b>x</b>'"))
    out = work / "results"
    r = btrun("campaign", tree, "--plan", plan, "-o", out, "--plugin", MINI_PLUGIN, "--no-default-plugins",
              "--include-root", DATA)
    assert r.exit_code == 1, r.output
    md = (out / "report.md").read_text()
    page = (out / "report.html").read_text()
    assert "raised RuntimeError" in md or "boom" in md, md
    # Markdown: every such character escaped, so no image, link, HTML or table cell comes of it
    import re
    ours = re.compile(r"!\[[^\]]*\]\((passfail|time_to_surface|worst/r[0-9]+)\.png\)")
    for line in md.splitlines():
        if "pwn" in line or "script" in line or "plan" in line:
            assert not re.search(r"(?<!\\)[<\[`*]", ours.sub("", line)), line
    # HTML: the text shows as text; the only pictures are the report's own, embedded
    for secret_text in (base64.b64encode(PNG).decode()[:40], "SECRET-SVG", "U0VDUkVULVNWRy"):
        assert secret_text not in page
    assert "<script" not in page and "<b>x</b>" not in page
    imgs = page.count("<img")
    assert imgs == page.count('<img src="data:image/png;base64,') and imgs >= 1
    shown = {"absolute": f"![pwn]({secret})", "dotdot": "![pwn](../../secret.png)",
             "html": "&lt;img src=&quot;../../secret.png&quot;&gt; &lt;script&gt;alert(1)&lt;/script&gt; | **bold** `x`"}
    assert shown[where] in page, page[:3000]
    assert "Campaign &#x27;![plan](/etc/x.png) &lt;b&gt;x&lt;/b&gt;&#x27;" in page or \
        "Campaign '![plan](/etc/x.png) &lt;b&gt;x&lt;/b&gt;'" in page
    # the failure scenario's comments stay comments
    import yaml
    for f in (out / "failures").glob("r*.yaml"):
        assert isinstance(yaml.safe_load(f.read_text()), dict)
