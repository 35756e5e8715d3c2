"""The on-disk cache of compiled generated code (`nodes.composite._code_object`).

A tree is specialised before its first tick, so compiling a large tree's generated function would
be paid by every short run; its code object is kept in the user's cache folder. A file there is
used only if it is whole and made for the same source, name and Python: anything else is ignored.
The source itself is kept too (`.src`), under the key of what it is made from (the generator's
files, the shape written out, the observer), so a second run does not generate it again.
"""

from __future__ import annotations

import os
import traceback

import pytest

import bt_interp
from bt_interp.nodes import composite
from bt_interp.nodes.composite import CODE_CACHE_MIN, SOURCES, code_cache_dir

#: a generated-looking source large enough to be cached; it raises at a known line
_LINES = [f"    v{i} = {i}" for i in range(CODE_CACHE_MIN // 10)]
_CODE = "def make():\n  def tick(x):\n" + "\n".join(_LINES) + \
        "\n    if x:\n      raise ValueError('boom')\n    return v7\n  return tick\n"


@pytest.fixture
def cache(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    monkeypatch.setenv("BT_INTERP_CODE_CACHE", str(folder))
    compiles: list[str] = []
    real = compile

    def counting(src, filename, mode, *a, **k):
        compiles.append(filename)
        return real(src, filename, mode, *a, **k)

    monkeypatch.setattr(composite, "compile", counting, raising=False)
    return folder, compiles


def _make(name: str = "bt_interp.engine.fastpath test code") -> object:
    tick = composite.compiled(_CODE, name, {})["make"]()
    assert tick(False) == 7
    return tick


def _files(folder) -> list:
    return sorted(p for p in folder.iterdir() if p.suffix == ".bin") if folder.exists() else []


def test_a_large_code_is_compiled_once_then_read_from_the_cache(cache):
    folder, compiles = cache
    _make()
    assert len(compiles) == 1 and len(_files(folder)) == 1
    _make()
    assert len(compiles) == 1  # read, not compiled
    assert [p.name for p in folder.iterdir()] == [_files(folder)[0].name]  # no temporary file left


def test_code_read_from_the_cache_still_shows_its_lines_in_a_traceback(cache):
    _make()
    tick = _make()
    with pytest.raises(ValueError) as info:
        tick(True)  # type: ignore[operator]
    frame = traceback.extract_tb(info.tb)[-1]
    assert frame.filename in SOURCES and frame.filename.startswith("<bt_interp.engine.fastpath test code")
    assert frame.line == "raise ValueError('boom')"


@pytest.mark.parametrize("damage", ["flip a byte of the code", "truncate", "empty", "foreign", "another key"])
def test_a_damaged_or_foreign_file_is_ignored_and_replaced(cache, damage):
    folder, compiles = cache
    _make()
    (path,) = _files(folder)
    data = path.read_bytes()
    if damage == "flip a byte of the code":
        data = data[:-40] + bytes([data[-40] ^ 0x55]) + data[-39:]
    elif damage == "truncate":
        data = data[: len(data) // 2]
    elif damage == "empty":
        data = b""
    elif damage == "foreign":
        data = b"\x00" * 64 + data[64:]
    else:  # a whole, valid file made for another source, under this source's name
        other = _CODE.replace("return v7", "return v8")
        composite.compiled(other, "bt_interp.engine.fastpath other code", {})
        (newer,) = [p for p in _files(folder) if p != path]
        data = newer.read_bytes()
    path.write_bytes(data)
    before = len(compiles)
    _make()
    assert len(compiles) == before + 1  # compiled again: the file was not used
    _make()
    assert len(compiles) == before + 1  # and the file written again is whole


def test_the_same_source_under_another_name_is_another_entry(cache):
    folder, compiles = cache
    _make("bt_interp.engine.fastpath one")
    _make("bt_interp.engine.fastpath two")
    assert len(compiles) == 2 and len(_files(folder)) == 2


def test_the_folder_keeps_the_files_written_last(cache, monkeypatch):
    folder, compiles = cache
    monkeypatch.setattr(composite, "CODE_CACHE_MAX_FILES", 3)
    for n in range(5):
        composite.compiled(_CODE.replace("return v7", f"return v{n}"), f"bt_interp.engine.fastpath code {n}", {})
        newest = max(_files(folder), key=os.path.getmtime)
        os.utime(newest, (1000 + n, 1000 + n))  # (distinct times in order: a coarse clock would tie them)
    assert len(_files(folder)) == 3
    (folder / "notes.txt").write_text("not ours")
    composite.compiled(_CODE.replace("return v7", "return v9"), "bt_interp.engine.fastpath code 9", {})
    assert len(_files(folder)) == 3 and (folder / "notes.txt").exists()  # only its own files are pruned
    before = len(compiles)
    composite.compiled(_CODE.replace("return v7", "return v9"), "bt_interp.engine.fastpath code 9", {})
    assert len(compiles) == before  # the newest is kept


def test_small_code_is_not_cached(cache):
    folder, compiles = cache
    assert composite.compiled("def make():\n  return 3\n", "bt_interp.engine.fastpath small", {})["make"]() == 3
    assert compiles and not _files(folder)


def test_a_folder_that_cannot_be_made_leaves_compiling_as_it_was(cache, tmp_path, monkeypatch):
    blocker = tmp_path / "a file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("BT_INTERP_CODE_CACHE", str(blocker / "cache"))
    _make()
    _make()
    assert len(cache[1]) == 2


def test_a_symlinked_cache_file_is_not_followed(cache, tmp_path):
    folder, compiles = cache
    _make()
    (path,) = _files(folder)
    target = tmp_path / "elsewhere.bin"
    target.write_bytes(path.read_bytes())
    path.unlink()
    path.symlink_to(target)
    _make()
    assert len(compiles) == 2  # not read through the link


def test_where_the_cache_is(monkeypatch, tmp_path):
    monkeypatch.setenv("BT_INTERP_CODE_CACHE", "off")
    assert code_cache_dir() is None
    monkeypatch.setenv("BT_INTERP_CODE_CACHE", "")
    assert code_cache_dir() is None
    monkeypatch.delenv("BT_INTERP_CODE_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert code_cache_dir() == os.path.join(str(tmp_path), "bt_interp", "compiled")
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/path")  # invalid by the XDG spec: ~/.cache
    assert code_cache_dir() == os.path.join(os.path.expanduser("~"), ".cache", "bt_interp", "compiled")


def test_the_auv_mission_runs_the_same_from_the_cache(cache, monkeypatch):
    """The mission's generated function is large: compiled on the first build, read on the second
    (the process's own cache of generated code emptied in between), and both trees tick as the classes' own code does."""
    from bt_interp.engine import fastpath
    from bt_interp.run.runner import make_registry

    folder, compiles = cache
    statuses, large = [], []
    for _ in range(2):
        monkeypatch.setattr(fastpath, "_CACHES", tuple({} for _ in fastpath._CACHES))
        del compiles[:]
        tree = bt_interp.load("trees/auv_mission.xml", make_registry((), True))
        statuses.append([tree.tick().name for _ in range(3)])
        large.append([name for name in compiles if len(SOURCES[name]) >= CODE_CACHE_MIN])
    assert large[0] and len(_files(folder)) == len(large[0])
    assert large[1] == []
    with fastpath.disabled():  # the classes' own code
        tree = bt_interp.load("trees/auv_mission.xml", make_registry((), True))
    assert statuses[0] == statuses[1] == [tree.tick().name for _ in range(3)]


def test_a_cache_file_others_may_write_is_not_run(cache):
    """In a shared folder a file that another user could have written is not trusted: its code
    would run as ours. It is compiled again (and the file written anew, this user's, 0o600)."""
    import os
    folder, compiles = cache
    _make()
    (path,) = _files(folder)
    os.chmod(path, 0o666)
    _make()
    assert len(compiles) == 2
    assert os.stat(path).st_mode & 0o777 == 0o600
    _make()
    assert len(compiles) == 2


# -- the generated source of a tree shape, kept under the key of what it is made from ---------------
def _auv_build(monkeypatch, generated: list) -> tuple[list[str], dict[str, str]]:
    """Build and tick the AUV mission as a fresh process would (the process's generated code
    emptied); `generated`: the bodies of the sources generated (not read) meanwhile; (statuses,
    the large sources its nodes run)."""
    from bt_interp.engine import fastpath
    from bt_interp.run.runner import make_registry

    monkeypatch.setattr(fastpath, "_CACHES", tuple({} for _ in fastpath._CACHES))
    monkeypatch.setattr(fastpath, "_BODIES", {})
    real = fastpath._finish

    def finishing(body):   # (called only where a source is generated, not read)
        extra, lines = real(body)
        generated.append("\n".join(lines))
        return extra, lines

    monkeypatch.setattr(fastpath, "_finish", finishing)
    tree = bt_interp.load("trees/auv_mission.xml", make_registry((), True))
    statuses = [tree.tick().name for _ in range(3)]
    sources = {name: code for name, code, _ in fastpath.compiled_sources(tree.nodes) if len(code) >= CODE_CACHE_MIN}
    return statuses, sources


def _sources(folder) -> list:
    return sorted(p for p in folder.iterdir() if p.suffix == ".src") if folder.exists() else []


def test_a_large_source_is_generated_once_then_read_from_the_cache(cache, monkeypatch):
    folder, _ = cache
    first: list = []
    statuses, sources = _auv_build(monkeypatch, first)
    assert sources and [c for c in first if len(c) >= CODE_CACHE_MIN] and len(_sources(folder)) >= 1
    again: list = []
    statuses2, sources2 = _auv_build(monkeypatch, again)
    assert again == [] or all(len(c) < CODE_CACHE_MIN for c in again)   # read, not generated
    assert sources2 == sources and statuses2 == statuses


def test_another_generator_or_observer_is_another_source(cache, monkeypatch):
    """The key holds the generator's files (a changed fast path generates its sources again), who
    observes the tree and whether the node is guarded."""
    from bt_interp.engine import fastpath
    folder, _ = cache
    _auv_build(monkeypatch, [])
    kept = len(_sources(folder))
    monkeypatch.setattr(fastpath, "_GENERATOR", [b"another generator"])
    generated: list = []
    _auv_build(monkeypatch, generated)
    assert [c for c in generated if len(c) >= CODE_CACHE_MIN] and len(_sources(folder)) == 2 * kept
    keys = set()
    for mode in range(4):   # listened to, watched, snapshot, nothing observing: four codes
        monkeypatch.setattr(fastpath, "_OBSERVED", [mode])
        keys |= {fastpath._source_key("L", False), fastpath._source_key("L", True)}
    assert len(keys) == 8


@pytest.mark.parametrize("damage", ["cut", "byte", "foreign", "group-writable"])
def test_a_damaged_or_foreign_source_file_is_ignored_and_made_again(cache, monkeypatch, damage):
    folder, _ = cache
    statuses, sources = _auv_build(monkeypatch, [])
    for path in _sources(folder):
        data = path.read_bytes()
        if damage == "cut":
            path.write_bytes(data[:-10])
        elif damage == "byte":
            path.write_bytes(data[:-10] + bytes([data[-10] ^ 1]) + data[-9:])
        elif damage == "foreign":
            path.write_bytes(b"not ours\n" + data)
        else:
            os.chmod(path, 0o664)
    generated: list = []
    statuses2, sources2 = _auv_build(monkeypatch, generated)
    assert [c for c in generated if len(c) >= CODE_CACHE_MIN]       # generated again, not read
    assert sources2 == sources and statuses2 == statuses


def test_no_source_is_kept_with_the_cache_off(monkeypatch, tmp_path):
    monkeypatch.setenv("BT_INTERP_CODE_CACHE", "off")
    generated: list = []
    _auv_build(monkeypatch, generated)
    _auv_build(monkeypatch, generated)
    assert len([c for c in generated if len(c) >= CODE_CACHE_MIN]) >= 2
