"""btrun's start-up path (issue 17): what a short run does not pay for, and that it still works.

No timings here (they live in benchmarks/startup_bench.py); these check the mechanisms."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BTRUN = Path(sys.executable).with_name("btrun")

PLUGIN = '''
import gc, sys

def register(reg):
    @reg.action("GcState")
    def gc_state() -> bool:
        print("GC", gc.isenabled(), gc.get_freeze_count() > 0, "SCRIPT", "bt_interp.script" in sys.modules)
        return True
'''

TREE = '''<root BTCPP_format="4" main_tree_to_execute="M">
  <BehaviorTree ID="M"><Sequence><GcState/></Sequence></BehaviorTree>
</root>
'''


def _btrun(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(BTRUN), *args], capture_output=True, text=True, cwd=cwd, timeout=120,
                          stdin=subprocess.DEVNULL)


def test_the_gc_paused_for_start_up_runs_again_when_the_tree_ticks(tmp_path: Path) -> None:
    (tmp_path / "p.py").write_text(PLUGIN)
    (tmp_path / "t.xml").write_text(TREE)
    r = _btrun("t.xml", "--plugin", "p.py", "--ticks", "1", "--no-default-plugins", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    # the cyclic GC is on during the run, with start-up's objects frozen; a tree without scripts
    # did not import the script language
    assert "GC True True SCRIPT False" in r.stdout, r.stdout


def test_other_commands_run_with_the_gc_on(tmp_path: Path) -> None:
    code = ("import gc, sys\nsys.argv[0] = 'btrun'\nimport bt_interp\npaused = not gc.isenabled()\n"
            "from bt_interp.cli import main\nsys.argv = ['btrun', 'validate', sys.argv[1]]\n"
            "import atexit\natexit.register(lambda: print('PAUSED', paused, 'AFTER', gc.isenabled()))\nmain()\n")
    r = subprocess.run([sys.executable, "-c", code, str(ROOT / "trees" / "auv_mission.xml")], capture_output=True,
                       text=True, cwd=tmp_path, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "PAUSED True AFTER True" in r.stdout, r.stdout


def test_the_cli_run_in_a_process_of_ones_own_freezes_nothing(tmp_path: Path) -> None:
    """`btrun` freezes what is alive when its run starts (it lives to the end); `main()` called in a
    script's or a test's own process must not: what was garbage then would never be collected."""
    (tmp_path / "t.xml").write_text(TREE.replace("<GcState/>", "<AlwaysSuccess/>"))
    code = ("import gc, sys\nfrom bt_interp.cli import main\ngc.collect()\n"
            "sys.argv = ['python', 't.xml', '--ticks', '2', '--quiet', '--no-default-plugins']\n"
            "try:\n    main()\nexcept SystemExit as e:\n    print('EXIT', e.code, 'FROZEN', gc.get_freeze_count())\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert "EXIT 0 FROZEN 0" in r.stdout, (r.stdout, r.stderr)


def test_importing_bt_interp_outside_btrun_leaves_the_gc_alone() -> None:
    r = subprocess.run([sys.executable, "-c", "import gc, bt_interp; print(gc.isenabled())"], capture_output=True,
                       text=True, timeout=60)
    assert r.stdout.strip() == "True", r.stderr


def test_a_script_in_the_tree_still_compiles_and_runs(tmp_path: Path) -> None:
    (tmp_path / "s.xml").write_text('<root BTCPP_format="4"><BehaviorTree ID="M"><Sequence>'
                                    '<Script code="x := 2"/><ScriptCondition code="x == 2"/>'
                                    '<Script code="y := x +"/></Sequence></BehaviorTree></root>')
    r = _btrun("s.xml", "--ticks", "1", "--no-default-plugins", cwd=tmp_path)
    assert r.returncode == 2 and "s.xml:1:" in r.stderr and "error" in r.stderr, r.stderr
    (tmp_path / "ok.xml").write_text('<root BTCPP_format="4"><BehaviorTree ID="M"><Sequence>'
                                     '<Script code="x := 2"/><ScriptCondition code="x == 2"/>'
                                     '</Sequence></BehaviorTree></root>')
    r = _btrun("ok.xml", "--ticks", "1", "--no-default-plugins", cwd=tmp_path)
    assert r.returncode == 0, r.stderr


def test_xml_files_named_trees_without_parsing_agree_with_lxml(monkeypatch) -> None:
    """`discover` decides a file whose first element is <root> without importing lxml; every
    verdict is the one the lxml parse gives."""
    import re

    import bt_interp.formats as formats
    from bt_interp.formats.discover import _xml_reason
    cases = [p.read_bytes() for p in sorted((ROOT / "trees").glob("*.xml"))] + [
        b'<root BTCPP_format="4"><BehaviorTree ID="M"><AlwaysSuccess/></BehaviorTree></root>',
        b'\xef\xbb\xbf<?xml version="1.0"?>\n<!-- a comment -->\n<root/>',
        b'<!DOCTYPE root [ <!ELEMENT root ANY> ]>\n<root>\n</root>',
        b'<root><BehaviorTree ID="M"><Sequence></BehaviorTree></root>',      # a half-edited tree
        b'<root>', b'  <root\n BTCPP_format="4">', b'<?pi x?><root/>',
        b'<launch><root/></launch>', b'<!-- <root> -->\n<launch/>', b'<rooted/>', b'<ns:root xmlns:ns="u"/>',
        b'<BehaviorTree ID="x"/>', b'not xml at all', b'<a><b></a>', b'', b'<?xml version="1.0"?><robot/>',
        b'<!DOCTYPE r [ <!ENTITY x "]"> ]><root/>', b'<?xml version="1.0" encoding="latin-1"?><root>\xe9</root>',
    ]
    fast = [_xml_reason(c) for c in cases]
    monkeypatch.setattr(formats, "_XML_TREE", re.compile(rb"(?!)"))   # never matches: lxml decides all
    slow = [_xml_reason(c) for c in cases]
    assert fast == slow
    assert fast[-12] is None and fast[-11] is not None                  # the shortcut said "tree"; a launch file is not
