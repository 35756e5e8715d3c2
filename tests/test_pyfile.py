"""One of each (issue 16): one importer of Python files by path (`bt_interp.core.pyfile`: plugins and
backend modules alike) and one Clock protocol."""

from __future__ import annotations

import sys

import pytest
from click.testing import CliRunner

from bt_interp import Registry
from bt_interp.backends import resolve_factory
from bt_interp.cli import main
from bt_interp.core.errors import LoadError, RegistrationError
from bt_interp.core.pyfile import NotSourceFile, import_file, module_name


def test_two_files_of_one_name_are_two_modules_and_a_failed_one_leaves_nothing(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    (tmp_path / "a" / "nodes.py").write_text("WHO = 'a'\n")
    (tmp_path / "b" / "nodes.py").write_text("WHO = 'b'\n")
    ma = import_file(tmp_path / "a" / "nodes.py", module_name(tmp_path / "a" / "nodes.py", "t_"))
    mb = import_file(tmp_path / "b" / "nodes.py", module_name(tmp_path / "b" / "nodes.py", "t_"))
    assert (ma.WHO, mb.WHO) == ("a", "b")
    assert import_file(tmp_path / "a" / "nodes.py", ma.__name__) is ma       # imported once
    bad = tmp_path / "bad.py"
    bad.write_text("x = 1\nraise RuntimeError('at import')\n")
    name = module_name(bad, "t_")
    with pytest.raises(RuntimeError, match="at import"):
        import_file(bad, name)
    assert name not in sys.modules
    for m in (ma, mb):
        sys.modules.pop(m.__name__)
    with pytest.raises(NotSourceFile):
        import_file(tmp_path / "a", module_name(tmp_path / "a", "t_"))


def test_a_plugin_file_and_a_backend_file_fail_alike_at_their_own_line(tmp_path):
    src = "def create(scenario, seed):\n    return None\n\nraise ValueError('half-written')\n"
    plugin = tmp_path / "plug.py"
    plugin.write_text(src)
    with pytest.raises(RegistrationError) as p:
        Registry().load_plugin(str(plugin))
    with pytest.raises(LoadError) as b:
        resolve_factory(f"{plugin}:create")
    assert (p.value.loc.file, p.value.loc.line) == (b.value.loc.file, b.value.loc.line) == (str(plugin), 4)
    assert p.value.message == f"plugin '{plugin}' failed while importing: ValueError: half-written"
    assert b.value.message == f"backend module '{plugin}' failed while importing: ValueError: half-written"
    assert p.value.exit_code == b.value.exit_code == 2


@pytest.mark.parametrize("src,error", [("def create(:\n", "SyntaxError"), ("import sys\nsys.exit(4)\n", "SystemExit: 4")])
def test_a_broken_backend_file_is_a_located_load_error_not_an_internal_error(tmp_path, src, error):
    be = tmp_path / "be.py"
    be.write_text(src)
    r = CliRunner().invoke(main, ["trees/auv_mission.xml", "--backend", f"{be}:create", "--ticks", "1"])
    assert r.exit_code == 2, r.output
    assert f"{be}:" in r.output and f"error: backend module '{be}' failed while importing: {error}" in r.output
    assert "internal error" not in r.output and "Traceback" not in r.output


def test_one_clock_protocol():
    from bt_interp import Clock, ManualClock, WallClock
    from bt_interp.backends import Clock as BackendClock
    from bt_interp.backends.base import Clock as BaseClock
    from bt_interp.backends.sim import Simulator
    assert BackendClock is BaseClock is Clock
    assert isinstance(ManualClock(), Clock) and isinstance(WallClock(), Clock)
    assert isinstance(Simulator("nominal").clock, Clock) and not isinstance(object(), Clock)
