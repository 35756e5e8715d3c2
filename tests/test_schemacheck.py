"""bt_interp.schemacheck: the pure-Python validity check must agree with jsonschema (the complete
validator that reports the errors) on every schema the project ships, valid data and mutated data
alike, and must never call valid what jsonschema does not."""

from __future__ import annotations

import copy
import datetime
import json
import random
from pathlib import Path
from typing import Any

import jsonschema
import pytest
import yaml

from bt_interp.schemacheck import compile_schema, plain_json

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


@pytest.mark.parametrize("name", ["scenario", "campaign", "tree"])
def test_agrees_with_jsonschema_on_shipped_and_mutated_data(name: str) -> None:
    schema = _schema(name)
    check = compile_schema(schema)
    assert check is not None, f"the {name} schema uses a keyword schemacheck does not implement"
    full = _full(schema)
    samples = _samples(name)
    assert samples
    for s in samples:
        assert check(s) and full.is_valid(s)
    rng = random.Random(17)
    seen = {True: 0, False: 0}
    for i in range(1500):
        data = _mutate(samples[i % len(samples)], rng)
        want = full.is_valid(data)
        assert check(data) == want, (name, i, data)
        seen[want] += 1
    assert seen[True] > 50 and seen[False] > 200      # both sides of the line are exercised


def test_tree_node_definition_agrees() -> None:
    schema = _schema("tree")
    check = compile_schema(schema, "#/definitions/node")
    assert check is not None
    wrapped = {"$schema": schema["$schema"], "$ref": "#/definitions/node", "definitions": schema["definitions"]}
    full = _full(wrapped)
    cases: list[Any] = ["AlwaysSuccess", {"Sequence": ["AlwaysSuccess", {"Inverter": ["AlwaysFailure"]}]},
                        {"Action": {"ID": "Go", "x": "1"}}, {"Sequence": {"children": [], "name": "s"}},
                        {"a b": []}, {"Sequence": 3}, {"X": {"children": "no"}}, {}, {"A": [], "B": []},
                        {"SubTree": {"ID": "t", "_autoremap": True}}, 5, None, ["x"]]
    rng = random.Random(3)
    for i in range(600):
        cases.append(_mutate(rng.choice(cases[:10]), rng))
    for data in cases:
        assert check(data) == full.is_valid(data), data


def test_not_plain_json_is_never_called_valid() -> None:
    schema = {"$schema": "https://json-schema.org/draft/2020-12/schema", "type": "object"}
    check = compile_schema(schema)
    assert check is not None
    assert check({"a": 1})
    assert not plain_json({"when": datetime.date(2026, 1, 1)})
    assert not check({"when": datetime.date(2026, 1, 1)})   # jsonschema_rs cannot say either: full judges
    assert not check({1: "a"})
    assert not check({"a": (1, 2)})


def test_true_and_one_are_different_values() -> None:
    for schema, value, valid in [({"enum": [1, 2]}, True, False), ({"enum": [True]}, 1, False),
                                 ({"const": 0}, False, False), ({"const": [1]}, [1.0], True),
                                 ({"enum": ["a"]}, "a", True), ({"type": "integer"}, 3.0, True),
                                 ({"type": "integer"}, True, False), ({"type": "number"}, False, False),
                                 ({"minimum": 5}, "3", True), ({"minimum": 5}, True, True),
                                 ({"uniqueItems": True}, [1, True], True)]:
        schema = {"$schema": "http://json-schema.org/draft-07/schema#", **schema}
        check = compile_schema(schema)
        assert check is not None
        assert _full(schema).is_valid(value) is valid
        assert check(value) is valid, (schema, value)


def test_duplicate_items_are_left_to_the_complete_validator() -> None:
    check = compile_schema({"$schema": "https://json-schema.org/draft/2020-12/schema", "uniqueItems": True})
    assert check is not None
    assert check([1, 2]) and not check([1, 1]) and not check([{"a": 1}, {"a": 1}])


@pytest.mark.parametrize("schema", [
    {"$schema": "http://json-schema.org/draft-04/schema#", "type": "object"},         # draft 4
    {"$schema": "https://json-schema.org/draft/2020-12/schema", "format": "email"},   # not implemented
    {"$schema": "https://json-schema.org/draft/2020-12/schema", "not": {"type": "string"}},
    {"$schema": "https://json-schema.org/draft/2020-12/schema", "$ref": "other.json#/x"},
    {"$schema": "https://json-schema.org/draft/2020-12/schema", "prefixItems": [{"type": "string"}]},
    {"type": "object"},                                                                 # no $schema
])
def test_what_it_does_not_implement_compiles_to_none(schema: dict[str, Any]) -> None:
    assert compile_schema(schema) is None


def test_ref_siblings_ignored_up_to_draft_7_applied_after() -> None:
    defs = {"s": {"type": "string"}}
    d7 = {"$schema": "http://json-schema.org/draft-07/schema#", "definitions": defs,
          "properties": {"a": {"$ref": "#/definitions/s", "minLength": 3}}}
    d2020 = {"$schema": "https://json-schema.org/draft/2020-12/schema", "$defs": defs,
             "properties": {"a": {"$ref": "#/$defs/s", "minLength": 3}}}
    for schema in (d7, d2020):
        check = compile_schema(schema)
        assert check is not None
        for value in ({"a": "ab"}, {"a": "abcd"}, {"a": 1}):
            assert check(value) == _full(schema).is_valid(value), (schema["$schema"], value)
    assert compile_schema(d7)({"a": "ab"}) and not compile_schema(d2020)({"a": "ab"})


def test_budgeted_check_switches_to_the_compiled_validator_with_the_same_verdicts(monkeypatch) -> None:
    import bt_interp.schemacheck as sc
    schema = _schema("scenario")
    made: list[str] = []

    def rust() -> Any:
        import jsonschema_rs
        made.append("rust")
        return jsonschema_rs.validator_for(schema).is_valid

    full = _full(schema)
    data = _samples("scenario")
    rng = random.Random(5)
    data += [_mutate(data[i % len(data)], rng) for i in range(60)]
    monkeypatch.setattr(sc, "_spent", [0])
    monkeypatch.setattr(sc, "BUDGET", 10**9)            # never spent: pure Python throughout
    check = sc.budgeted(schema, None, rust)
    assert isinstance(check, sc.BudgetedCheck)
    assert [check(d) for d in data] == [full.is_valid(d) for d in data]
    assert made == [] and check.compiled is None
    monkeypatch.setattr(sc, "BUDGET", 0)              # spent: the next call switches, once
    assert [check(d) for d in data] == [full.is_valid(d) for d in data]
    assert made == ["rust"] and check.compiled is not None


def test_a_schema_it_cannot_compile_goes_straight_to_the_other_validator() -> None:
    from bt_interp.schemacheck import budgeted
    other = lambda data: data == 1  # noqa: E731
    assert budgeted({"type": "object"}, None, lambda: other) is other


def test_a_short_btrun_run_and_validate_do_not_import_jsonschema_rs(tmp_path) -> None:
    """The start-up lever: a one-tick simulated run (scenario and tree schema checks included) and
    `btrun validate` of one file answer without importing jsonschema-rs (about 10 ms of imports)."""
    import subprocess
    import sys
    code = ("import sys\nfrom bt_interp.cli import main\nsys.argv = ['btrun'] + sys.argv[1:]\n"
            "try:\n    main()\nexcept SystemExit as e:\n    code = e.code\n"
            "print('RS', 'jsonschema_rs' in sys.modules, 'CODE', code)\n")
    for args, want in ([str(ROOT / "trees" / "auv_mission.xml"), "--sim", "--ticks", "1"], 1), \
            (["validate", str(ROOT / "trees" / "auv_mission.xml")], 0):
        r = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, cwd=tmp_path,
                           timeout=120)
        assert f"RS False CODE {want}" in r.stdout, (args, r.stdout[-500:], r.stderr[-2000:])


def test_large_data_goes_to_the_compiled_validator_at_once(monkeypatch) -> None:
    """At a microsecond or two a value, a 10,000-node document would cost more in pure Python than
    importing jsonschema-rs: data past MAX_VALUES switches at once, with the same verdict."""
    import bt_interp.schemacheck as sc
    schema = {"$schema": "https://json-schema.org/draft/2020-12/schema", "type": "array",
              "items": {"type": "integer", "minimum": 0}}
    made: list[int] = []

    def rust() -> Any:
        import jsonschema_rs
        made.append(1)
        return jsonschema_rs.validator_for(schema).is_valid

    monkeypatch.setattr(sc, "_spent", [0])
    monkeypatch.setattr(sc, "BUDGET", 10**9)
    monkeypatch.setattr(sc, "MAX_VALUES", 100)
    check = sc.budgeted(schema, None, rust)
    assert check(list(range(50))) and not check([1, -1]) and made == []
    assert sc.json_size(list(range(500)), 100) == 101 and sc.json_size({"a": b"x"}) == -1
    assert check(list(range(500))) and made == [1]
    assert not check(list(range(-1, 500)))


def test_data_nested_deeper_than_the_python_stack_goes_to_the_compiled_validator(monkeypatch) -> None:
    import sys

    import bt_interp.schemacheck as sc
    schema = {"$schema": "https://json-schema.org/draft/2020-12/schema", "$defs": {
        "n": {"type": "object", "properties": {"c": {"$ref": "#/$defs/n"}}, "additionalProperties": False}},
        "$ref": "#/$defs/n"}
    made: list[int] = []

    def rust() -> Any:
        import jsonschema_rs
        made.append(1)
        return jsonschema_rs.validator_for(schema).is_valid

    deep: dict[str, Any] = {}
    for _ in range(sys.getrecursionlimit()):
        deep = {"c": deep}
    monkeypatch.setattr(sc, "_spent", [0])
    monkeypatch.setattr(sc, "BUDGET", 10**9)
    monkeypatch.setattr(sc, "MAX_VALUES", 10**6)
    check = sc.budgeted(schema, None, rust)
    assert check({"c": {}}) and made == []
    assert check(deep) and made == [1]            # valid, said by jsonschema-rs, not "unknown"
    assert sc.compile_schema(schema)(deep) is False  # on its own: not known valid


def test_additional_properties_joins_the_patterns_as_jsonschema_does() -> None:
    # jsonschema decides what is "additional" with the patterns joined by "|" (the second pattern's
    # \1 then refers to the first's group): the check must say exactly what it says, quirk included
    schema = {"$schema": "http://json-schema.org/draft-07/schema#", "type": "object",
              "patternProperties": {"^(a)x$": {}, "^(b)\\1$": {}}, "additionalProperties": False}
    check = compile_schema(schema)
    assert check is not None
    for data in ({"ax": 1}, {"bb": 1}, {"ba": 1}, {"bx": 1}):
        assert check(data) is _full(schema).is_valid(data), data
