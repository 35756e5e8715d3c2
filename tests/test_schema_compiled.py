"""The schema checks' fast path, jsonschema-rs (`bt_interp.formats.schema.compiled_check`), against
`jsonschema` (the complete validator that reports the errors): on every schema the project ships,
shipped and mutated data alike, it never calls valid what jsonschema does not, and the verdict and
messages of a check do not depend on what the process checked before (issue 26 item 3: the
hand-written checker and its process-wide budget are gone)."""

from __future__ import annotations

import copy
import datetime
import json
import random
import sys
from pathlib import Path
from typing import Any

import jsonschema
import pytest
import yaml

import bt_interp
from bt_interp.formats import schema as bschema
from bt_interp.formats.schema import compiled_check

ROOT = Path(__file__).resolve().parents[1]


def _schema(name: str) -> dict[str, Any]:
    return json.loads((ROOT / "schemas" / f"{name}.schema.json").read_text(encoding="utf-8"))


def _full(schema: dict[str, Any]) -> Any:
    return jsonschema.validators.validator_for(schema)(schema)


def _samples(name: str) -> list[Any]:
    if name == "scenario":
        return [yaml.safe_load(p.read_text()) for p in sorted((ROOT / "scenarios").glob("*.yaml"))]
    if name == "campaign":
        return [yaml.safe_load(p.read_text()) for p in sorted((ROOT / "campaigns").glob("*.yaml"))]
    from bt_interp import formats
    from bt_interp.formats.data import to_data
    out = []
    for p in sorted((ROOT / "trees").glob("*")):
        if p.suffix in (".xml", ".yaml", ".yml"):
            try:
                out.append(to_data(formats.load_file(str(p), resolve_includes=False)))
            except Exception:  # noqa: BLE001 - a tree the reader refuses is not a sample
                continue
    return out


_ODD = [None, True, False, 0, 1, -1, 0.5, 3.0, -1e9, 1e300, "", "x", "Sequence", "ID", [], [1, 1], [[0, 0]],
        {}, {"x": 1}, {"ID": "a"}, "AlwaysSuccess", "_description", 10_001, 2 ** 70, float("nan")]


def _paths(x: Any, path: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [path]
    if isinstance(x, dict):
        for k, v in x.items():
            out += _paths(v, path + (k,))
    elif isinstance(x, list):
        for i, v in enumerate(x):
            out += _paths(v, path + (i,))
    return out


def _mutate(data: Any, rng: random.Random) -> Any:
    data = copy.deepcopy(data)
    for _ in range(rng.choice((1, 1, 2, 3))):
        paths = _paths(data)
        path = rng.choice(paths)
        if not path:
            continue
        parent = data
        for p in path[:-1]:
            parent = parent[p]
        key = path[-1]
        kind = rng.random()
        if kind < 0.15 and isinstance(parent, dict):
            del parent[key]
        elif kind < 0.25 and isinstance(parent, dict):
            parent[rng.choice(("extra", "Extra", "_x", "name", "ID", "port", "1"))] = rng.choice(_ODD)
        elif kind < 0.32 and isinstance(parent, list):
            parent.append(copy.deepcopy(parent[key]))
        elif kind < 0.38 and isinstance(parent, list):
            del parent[key]
        elif kind < 0.45 and isinstance(parent[key], (int, float)) and not isinstance(parent[key], bool):
            parent[key] = rng.choice((-parent[key], parent[key] * 1000, 0, float(parent[key]), -0.0001))
        elif kind < 0.5 and isinstance(parent[key], str):
            parent[key] = rng.choice((parent[key] + "x", parent[key].upper(), "", "a b", "1abc", parent[key][:1]))
        else:
            parent[key] = copy.deepcopy(rng.choice(_ODD))
    return data


def _numbers_fit(x: Any) -> bool:
    """No integer beyond 64 bits and no NaN (jsonschema-rs cannot take the first; jsonschema's
    answers for NaN follow Python's comparisons): where the two must agree exactly."""
    if isinstance(x, bool) or x is None or isinstance(x, str):
        return True
    if isinstance(x, int):
        return -2 ** 63 <= x < 2 ** 63
    if isinstance(x, float):
        return x == x
    if isinstance(x, dict):
        return all(_numbers_fit(v) for v in x.values())
    if isinstance(x, list):
        return all(_numbers_fit(v) for v in x)
    return False


@pytest.mark.parametrize("name", ["scenario", "campaign", "tree", "mission", "verify-spec"])
def test_never_valid_where_jsonschema_is_not(name: str, depth: str) -> None:
    """Mutated samples judged by both (`depth`: 300 of them in the first step, 1,500 in the second)."""
    schema = _schema(name)
    check = compiled_check(schema)
    assert check is not None
    full = _full(schema)
    samples = _samples(name) if name in ("scenario", "campaign", "tree") else [{}]
    for s in samples:
        assert check(s) == full.is_valid(s)
    rng = random.Random(17)
    seen = {True: 0, False: 0}
    n = 300 if depth == "sample" else 1500
    for i in range(n):
        data = _mutate(samples[i % len(samples)], rng)
        want = full.is_valid(data)
        got = check(data)
        assert not (got and not want), (name, i, data)         # a false "valid" is the bug
        if _numbers_fit(data):
            assert got == want, (name, i, data)
        seen[want] += 1
    if name in ("scenario", "campaign", "tree"):
        assert seen[True] > n // 30 and seen[False] > n // 8     # both sides of the line are exercised


def test_tree_definitions_agree() -> None:
    schema = _schema("tree")
    for definition, cases in (("node", ["AlwaysSuccess", {"Sequence": ["AlwaysSuccess", {"Inverter": ["AlwaysFailure"]}]},
                                        {"Action": {"ID": "Go", "x": "1"}}, {"Sequence": {"children": [], "name": "s"}},
                                        {"a b": []}, {"Sequence": 3}, {"X": {"children": "no"}}, {}, {"A": [], "B": []},
                                        {"SubTree": {"ID": "t", "_autoremap": True}}, 5, None, ["x"]]),
                              ("tree", [{"Sequence": ["A"]}, {"_description": "d", "A": None}, [], "x"])):
        check = bschema._fast("tree", definition)
        assert check is not None
        wrapped = {"$schema": schema["$schema"], "$ref": f"#/definitions/{definition}",
                   "definitions": schema["definitions"]}
        full = _full(wrapped)
        rng = random.Random(3)
        cases = cases + [_mutate(rng.choice(cases), rng) for _ in range(400)]
        for data in cases:
            assert check(data) == full.is_valid(data), (definition, data)


def test_data_it_cannot_take_is_not_known_valid_and_jsonschema_judges() -> None:
    schema = {"$schema": "http://json-schema.org/draft-07/schema#", "type": "object"}
    check = compiled_check(schema)
    assert check is not None and check({"a": 1})
    for data in ({"when": datetime.date(2026, 1, 1)}, {1: "a"}, {"a": b"x"}, {"a": (1, 2)}):
        assert check(data) is False                         # "not known valid", never a crash
    # jsonschema-rs reads a tuple as an array, jsonschema does not: never a "valid" jsonschema denies
    arrays = {"$schema": "http://json-schema.org/draft-07/schema#", "properties": {"w": {"type": "array"}}}
    assert _full(arrays).is_valid({"w": (1, 2)}) is False
    assert compiled_check(arrays)({"w": (1, 2)}) is False and compiled_check(arrays)({"w": [1, 2]}) is True
    deep: dict[str, Any] = {}
    for _ in range(sys.getrecursionlimit() + 10):
        deep = {"c": deep}
    assert check(deep) in (True, False)                     # no RecursionError escapes
    # a YAML scenario with a date where a number belongs: the complete validator gives the message
    from bt_interp.formats.yamlloc import schema_validator
    errors = list(schema_validator(ROOT / "schemas" / "scenario.schema.json")
                  .iter_errors({"when": datetime.date(2026, 1, 1)}))
    want = list(_full(_schema("scenario")).iter_errors({"when": datetime.date(2026, 1, 1)}))
    assert [(e.message, list(e.absolute_path)) for e in errors] == [(e.message, list(e.absolute_path)) for e in want]
    assert errors


BAD_YAML = """btcpp_format: 4
main_tree: T
trees:
  T:
    Sequence:
      - GoTo: {target: {wp}}
      - Retry: {children: 3}
models:
  GoTo: {kind: Action, ports: {_bad: input}}
"""


def test_verdicts_and_messages_do_not_depend_on_what_the_process_checked_before(tmp_path) -> None:
    """The old checker answered in pure Python for the first 5,000 values a process checked and
    then switched validators: the same file is judged, with the same messages, before and after
    many checks."""
    path = tmp_path / "bad.yaml"
    path.write_text(BAD_YAML)
    def judged() -> list[tuple]:
        return [(d.severity, d.code, d.message, d.loc.line, d.loc.col) for d in bt_interp.validate(path)]
    before = judged()
    assert before == [
        ("error", "schema", "port 'target' of node 'GoTo' must be text or empty, not a mapping", 6, 24),
        ("error", "schema", "the children of node 'Retry' must be a list, not text", 7, 27),
        ("error", "schema", "'ports' of node model 'GoTo': '_bad' is not a valid name", 9, 32)]
    tree_ok = bschema._fast("tree")
    sample = _samples("tree")[0]
    for _ in range(300):                                     # far past the old 5,000-value budget
        assert tree_ok(sample)
    assert judged() == before
    assert bt_interp.validate(ROOT / "trees" / "auv_mission.xml") == []


def test_schemas_the_fast_path_compiles_are_the_files_shipped() -> None:
    assert bschema._fast("tree") is not None
    assert bschema.is_valid(_samples("tree")[0]) is True
    assert bschema.is_valid({"trees": 3}) is False
    assert [e.message for e in bschema.schema_errors({"trees": 3})] == \
        [e.message for e in _full(_schema("tree")).iter_errors({"trees": 3})]
