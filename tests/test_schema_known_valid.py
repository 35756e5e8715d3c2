"""Data found valid before is known valid without jsonschema-rs (`bt_interp.formats.schema.KnownValid`).

A run of an unchanged file does not import jsonschema-rs (about 10 ms and 11 MB of start-up): the
digests of the data each schema found valid are kept in the code cache's folder. Only a valid
verdict is kept; a file that is not the user's own, is writable by others, is a link or is not
whole is ignored; `BT_INTERP_CODE_CACHE=off` keeps nothing.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent

#: loads a tree (and so checks it against the tree schema), then says whether jsonschema-rs was
#: imported and what the check found
PROBE = """
import json, sys
import bt_interp
from bt_interp.core.errors import BTError
try:
    bt_interp.load(sys.argv[1])
    problems = []
except BTError as exc:
    problems = [str(exc).splitlines()[0]]
print(json.dumps({"rust": "jsonschema_rs" in sys.modules, "problems": problems}))
"""

GOOD = """<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence name="s">
      <AlwaysSuccess/>
      <AlwaysFailure/>
    </Sequence>
  </BehaviorTree>
</root>
"""


def probe(tree: Path, cache: Path | str) -> dict:
    env = dict(os.environ, BT_INTERP_CODE_CACHE=str(cache))
    out = subprocess.run([sys.executable, "-c", PROBE, str(tree)], cwd=REPO, env=env, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


@pytest.fixture
def tree(tmp_path) -> Path:
    p = tmp_path / "t.xml"
    p.write_text(GOOD)
    return p


def known_files(cache: Path) -> list[Path]:
    return sorted((cache / "valid").glob("*.ok")) if (cache / "valid").is_dir() else []


def test_an_unchanged_valid_file_is_known_valid_the_second_time(tmp_path, tree):
    cache = tmp_path / "cache"
    assert probe(tree, cache) == {"rust": True, "problems": []}
    files = known_files(cache)
    assert files and all(f.stat().st_mode & 0o777 == 0o600 for f in files)
    assert probe(tree, cache) == {"rust": False, "problems": []}
    # a change to the file is judged again
    tree.write_text(GOOD.replace('name="s"', 'name="t"'))
    assert probe(tree, cache) == {"rust": True, "problems": []}


def test_an_invalid_file_is_never_known_valid(tmp_path):
    # a YAML tree is checked against the schema as written: a list where the main tree's ID goes
    cache = tmp_path / "cache"
    tree = tmp_path / "t.yaml"
    tree.write_text("btcpp_format: 4\nmain_tree: [Main]\ntrees:\n  Main:\n    Sequence:\n"
                    "      children: [AlwaysSuccess]\n")
    first = probe(tree, cache)
    assert first["rust"] and first["problems"] and "'main_tree' must be text, not a list" in first["problems"][0], first
    assert probe(tree, cache) == first       # judged by jsonschema-rs again: the same problem


def test_a_file_of_verdicts_that_is_not_the_users_own_or_not_whole_is_ignored(tmp_path, tree):
    cache = tmp_path / "cache"
    probe(tree, cache)
    files = known_files(cache)
    for f in files:
        f.chmod(0o620)                        # group-writable: anyone in the group could add a verdict
    assert probe(tree, cache)["rust"] is True
    for f in known_files(cache):
        f.chmod(0o600)
    assert probe(tree, cache)["rust"] is False
    for f in known_files(cache):
        f.write_bytes(f.read_bytes()[:-3])    # cut: not whole
    assert probe(tree, cache)["rust"] is True
    for f in known_files(cache):              # (written whole again by that run)
        target = tmp_path / f"{f.name}.real"
        f.rename(target)
        f.symlink_to(target)                  # a link: never followed
    assert probe(tree, cache)["rust"] is True


def test_off_keeps_no_verdicts(tmp_path, tree):
    cache = tmp_path / "cache"
    env_off = "off"
    assert probe(tree, env_off)["rust"] is True
    assert probe(tree, env_off)["rust"] is True
    assert not cache.exists() and not known_files(cache)


def test_the_verdict_file_holds_the_newest_digests_up_to_its_bound(tmp_path):
    from bt_interp.formats.schema import KnownValid
    path = tmp_path / "valid" / "x.ok"
    known = KnownValid(str(path))
    keys = [i.to_bytes(16, "big") for i in range(KnownValid.MAX_KEYS + 5)]
    for k in keys:
        known.add(k)
    known.save()
    again = KnownValid(str(path))
    assert again._order == keys[5:] and again.keys == set(keys[5:])
