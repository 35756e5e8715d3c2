"""`btrun convert -o` into another folder rebases the includes, so the new file still resolves."""

from __future__ import annotations

import shutil
from pathlib import Path

from click.testing import CliRunner

from bt_interp import formats
from bt_interp.cli import main

REPO = Path(__file__).resolve().parent.parent


def test_convert_to_another_folder_rebases_includes_both_ways(tmp_path, monkeypatch):
    shutil.copytree(REPO / "trees", tmp_path / "trees")
    monkeypatch.chdir(tmp_path)
    r = CliRunner().invoke(main, ["convert", "trees/auv_mission.xml", "-o", "auv_mission.yaml"])
    assert r.exit_code == 0, r.output
    doc = formats.load_file("auv_mission.yaml", resolve_includes=False)
    assert [i.path for i in doc.includes] == [f"trees/auv/{n}.xml" for n in
                                              ("safety", "preparation", "synchronisation", "execution", "finalisation")]
    full = formats.load_file("auv_mission.yaml")
    assert "Safety" in full.trees and len(full.trees) == len(formats.load_file("trees/auv_mission.xml").trees)
    (tmp_path / "out" / "deep").mkdir(parents=True)
    # named from the new place they would be outside its folder: it could not load (issue 28 item 4)
    r = CliRunner().invoke(main, ["convert", "auv_mission.yaml", "-o", "out/deep/m.xml"])
    assert r.exit_code == 2 and not Path("out/deep/m.xml").exists()
    assert "the include 'trees/auv/safety.xml' would become '../../trees/auv/safety.xml' in out/deep/m.xml" in r.output
    # with the folder that holds them as an include root, the same files, named from the new place
    r = CliRunner().invoke(main, ["convert", "auv_mission.yaml", "-o", "out/deep/m.xml", "--include-root", "."])
    assert r.exit_code == 0, r.output
    assert formats.load_file("out/deep/m.xml", include_roots=["."]).trees.keys() == full.trees.keys()
    deep = formats.load_file("out/deep/m.xml", resolve_includes=False)
    assert [i.path for i in deep.includes] == [f"../../trees/auv/{n}.xml" for n in
                                               ("safety", "preparation", "synchronisation", "execution", "finalisation")]
    assert all((Path("out/deep") / i.path).resolve() == (tmp_path / "trees/auv" / Path(i.path).name).resolve()
               for i in deep.includes)


def test_same_folder_and_absolute_includes_are_kept(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    sub = tmp_path / "sub.xml"
    sub.write_text('<root BTCPP_format="4"><BehaviorTree ID="S"><AlwaysSuccess/></BehaviorTree></root>\n')
    Path("m.xml").write_text(f'<root BTCPP_format="4" main_tree_to_execute="M"><include path="sub.xml"/>'
                             f'<include path="{sub}"/><BehaviorTree ID="M"><SubTree ID="S"/></BehaviorTree></root>\n')
    r = CliRunner().invoke(main, ["convert", "m.xml", "-o", "m.yaml"])
    assert r.exit_code == 0
    assert [i.path for i in formats.load_file("m.yaml", resolve_includes=False).includes] == ["sub.xml", str(sub)]
