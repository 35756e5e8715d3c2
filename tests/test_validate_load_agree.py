"""The judge of issue 16's one rule set: `btrun validate` reports an error exactly when
`bt_interp.load` refuses the tree, with the same message at the same location.

Hundreds of trees are made by mutating the project's trees (`trees/`, includes merged into one
file) and the shared BT.CPP corpus: attributes and ports dropped or renamed, wrong child counts,
unknown IDs, bad `{}` pointers and remaps, `_autoremap` spellings, SubTree recursion, v3
constructs, bad scripts, a missing or extra `main_tree_to_execute`, nodes only declared in a
TreeNodesModel.  The generator is seeded: every run checks the same trees.

`bt_interp.validate(..., runnable=True)` (`btrun validate --runnable`) is what `load` decides;
plain `validate` differs from it by exactly two rules, checked here too: a node declared in a
TreeNodesModel is enough (its C++ implementation lives elsewhere), and a file of several trees
without a main tree is a library, not an error.
"""

from __future__ import annotations

import random
import shutil
from pathlib import Path

import pytest

import bt_interp
from bt_interp import LoadError, formats
from bt_interp.core.model import Document, NodeModel, NodeSpec, PortModel, TreeSpec
from bt_interp.run.runner import make_registry

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT.parent / "shared" / "corpus" / "btcpp"
OWN = sorted(p for p in (ROOT / "trees").glob("*") if p.suffix in (".xml", ".yaml"))
CORPUS_FILES = sorted(p for p in CORPUS.glob("*") if p.suffix in (".xml", ".btproj")) if CORPUS.is_dir() else []

#: the two rules where plain validate and load differ on purpose
RUN_ONLY = {"unimplemented-node", "no-main-tree"}

SEED = 16
MUTANTS_PER_FILE_OWN = 40
MUTANTS_PER_FILE_CORPUS = 6


@pytest.fixture(scope="module")
def registry():
    return make_registry()


# -- the mutations ----------------------------------------------------------------------------
def _nodes(doc: Document) -> list[NodeSpec]:
    return [s for t in doc.trees.values() if t.root is not None for s in t.root.walk()]


def _parents(doc: Document) -> list[tuple[NodeSpec, int]]:
    return [(s, i) for s in _nodes(doc) for i in range(len(s.children))]


def _with_port(nodes: list[NodeSpec]) -> list[NodeSpec]:
    return [s for s in nodes if s.ports]


BAD_VALUES = ["not_a_number", "-1", "1.5", "", "{", "{a b}", "{}", "{=}", "{x}}", "{{x}}", "true", "3;4"]
AUTOREMAP = ["true", "TRUE", "True", "1", "false", "FALSE", "False", "0", "yes", "", " true", "tru"]
SCRIPTS = ["x := ", "1 +", "", "a == 1", "x := 1; y := x + 2", "(", "'unterminated", "x = = 1", "@"]
V3_IDS = ["SequenceStar", "SubTreePlus", "RetryUntilSuccesful", "BlackboardCheckInt", "ManualSelector"]


def _mutate(doc: Document, rng: random.Random, registry) -> str:
    """Apply one random mutation to `doc`; returns what it did (for the failure message)."""
    nodes = _nodes(doc)
    kinds = ["drop-port", "rename-port", "add-port", "bad-value", "children", "unknown-id", "subtree-ref",
             "autoremap", "recursion", "script", "condition", "main-tree", "v3", "model-only", "empty-tree",
             "extra-tree", "format", "model-port"]
    kind = rng.choice(kinds)
    if not nodes:
        kind = "main-tree"
    n = rng.choice(nodes) if nodes else None
    if kind == "drop-port" and _with_port(nodes):
        n = rng.choice(_with_port(nodes))
        p = rng.choice(sorted(n.ports))
        del n.ports[p]
        return f"{kind} {n.id}.{p}"
    if kind == "rename-port" and _with_port(nodes):
        n = rng.choice(_with_port(nodes))
        p = rng.choice(sorted(n.ports))
        n.ports[p[:-1] or "x"] = n.ports.pop(p)
        return f"{kind} {n.id}.{p}"
    if kind == "add-port":
        assert n is not None
        n.ports[rng.choice(["timeout_ms", "msec", "value", "num_attempts", "foo"])] = rng.choice(BAD_VALUES)
        return f"{kind} {n.id}"
    if kind == "bad-value" and _with_port(nodes):
        n = rng.choice(_with_port(nodes))
        p = rng.choice(sorted(n.ports))
        n.ports[p] = rng.choice(BAD_VALUES)
        return f"{kind} {n.id}.{p}={n.ports[p]!r}"
    if kind == "children":
        assert n is not None
        how = rng.choice(["drop", "dup", "add"])
        if how == "drop" or (how == "dup" and not n.children):
            n.children = []
        elif how == "dup":
            n.children = n.children + [n.children[0]]
        else:
            n.children = n.children + [NodeSpec("AlwaysSuccess", n.loc)]
        return f"{kind}-{how} {n.id}"
    if kind == "unknown-id":
        assert n is not None
        old = n.id
        n.id = rng.choice([old.lower(), old + "x", "NoSuchNode", next(iter(doc.trees))])
        n.ref = None if n.id != "SubTree" else n.ref
        return f"{kind} {old}->{n.id}"
    subs = [s for s in nodes if s.id == "SubTree"]
    if kind == "subtree-ref" and subs:
        s = rng.choice(subs)
        how = rng.choice(["unknown", "none", "remap", "literal"])
        if how == "unknown":
            s.ref = s.ref + "X" if s.ref else "X"
        elif how == "none":
            s.ref = None
        elif how == "remap":
            s.ports[rng.choice(["goal", "target", "x"])] = rng.choice(["{goal}", "{=}", "plain", "{a b}"])
        else:
            s.children = [NodeSpec("AlwaysSuccess", s.loc)]
        return f"{kind}-{how} {s.ref}"
    if kind == "autoremap" and subs:
        s = rng.choice(subs)
        s.meta["_autoremap"] = rng.choice(AUTOREMAP)
        return f"{kind} {s.meta['_autoremap']!r}"
    if kind == "recursion" and len(doc.trees) >= 1:
        tid = rng.choice(sorted(doc.trees))
        tree = doc.trees[tid]
        if tree.root is not None:
            target = tree.root if tree.root.children or rng.random() < 0.5 else tree.root
            target.children = target.children + [NodeSpec("SubTree", target.loc, ref=rng.choice(sorted(doc.trees)))]
            return f"{kind} in {tid}"
    if kind == "script":
        assert n is not None
        n.id, n.ref, n.children, n.ports = rng.choice(["Script", "ScriptCondition"]), None, [], \
            {"code": rng.choice(SCRIPTS)}
        return f"{kind} {n.ports['code']!r}"
    if kind == "condition":
        assert n is not None
        n.conditions[rng.choice(["_skipIf", "_while", "_onSuccess", "_post"])] = rng.choice(SCRIPTS)
        return f"{kind} {n.conditions}"
    if kind == "main-tree":
        how = rng.choice(["drop", "unknown", "other"])
        if how == "drop":
            doc.main_tree = None
        elif how == "unknown":
            doc.main_tree = "NoSuchTree"
        else:
            doc.main_tree = rng.choice(sorted(doc.trees)) if doc.trees else "X"
        return f"{kind}-{how}"
    if kind == "v3":
        assert n is not None
        new = rng.choice(V3_IDS + ["Parallel"])
        if new == "Parallel":
            n.id, n.ref = "Parallel", None
            n.ports = {"success_threshold": "1"}
            n.children = n.children or [NodeSpec("AlwaysSuccess", n.loc)]
        else:
            n.id = new
            if new == "BlackboardCheckInt":
                n.ports = {"value_A": "{x}", "value_B": "1", "return_on_mismatch": "FAILURE"}
        return f"{kind} {new}"
    if kind == "model-only":
        assert n is not None
        mid = "DeclaredOnly"
        doc.models[mid] = NodeModel(mid, rng.choice(["Action", "Condition"]),
                                    [PortModel("speed", "input", "double")])
        n.id, n.ref, n.children = mid, None, []
        n.ports = rng.choice([{}, {"speed": "2.5"}, {"speed": "fast"}, {"sped": "1"}])
        return f"{kind} {n.ports}"
    if kind == "model-port":
        tid = rng.choice(sorted(doc.trees))
        doc.models[tid] = NodeModel(tid, "SubTree", [PortModel("goal", "input", None,
                                                               rng.choice([None, "{goal}", ""]))])
        return f"{kind} {tid}"
    if kind == "empty-tree":
        tid = rng.choice(sorted(doc.trees))
        doc.trees[tid].root = None
        return f"{kind} {tid}"
    if kind == "extra-tree":
        doc.trees["Extra"] = TreeSpec("Extra", NodeSpec(rng.choice(["AlwaysSuccess", "Nope", "Sequence"]),
                                                        next(iter(doc.trees.values())).loc), doc.loc)
        return kind
    if kind == "format":
        doc.format_version = rng.choice([None, "3", "4"])
        return f"{kind} {doc.format_version}"
    # the mutation did not apply to this document: drop a port value's braces instead
    assert n is not None
    n.name = None
    return "unnamed"


def _mutants(files: list[Path], per_file: int, tmp: Path, registry, seed: int):
    rng = random.Random(seed)
    out = []
    for f in files:
        try:
            base = formats.load_file(str(f))
        except LoadError:
            base = None
        if base is None:
            continue
        base.includes = []  # the included trees are merged in: one self-contained file
        text = formats.dumps(base, "xml" if f.suffix != ".yaml" else "yaml")
        for i in range(per_file):
            doc = formats.parse(text, path=str(f), format="xml" if f.suffix != ".yaml" else "yaml")
            doc.includes = []
            what = [_mutate(doc, rng, registry) for _ in range(rng.choice([1, 1, 2]))]
            try:
                mut = formats.dumps(doc, "xml" if f.suffix != ".yaml" else "yaml")
            except (ValueError, LoadError, KeyError, TypeError):
                continue
            p = tmp / f"{f.stem[:60]}_{i}{f.suffix if f.suffix != '.btproj' else '.xml'}"
            p.write_text(mut)
            out.append((p, what))
    return out


# -- the judgement --------------------------------------------------------------------------------
def _key(d) -> tuple:
    loc = d.loc
    return (d.message, loc.file if loc else None, loc.line if loc else None, loc.col if loc else None)


def _load_errors(path: Path, registry) -> list[tuple] | str:
    try:
        bt_interp.load(str(path), registry=registry)
    except LoadError as exc:
        return sorted(_key(d) for d in exc.diagnostics if d.severity == "error")
    except Exception as exc:  # noqa: BLE001 - a crash is a disagreement to report
        return f"load crashed: {type(exc).__name__}: {exc}"
    return []


def _disagreements(mutants, registry) -> list[str]:
    bad = []
    for path, what in mutants:
        loaded = _load_errors(path, registry)
        try:
            strict = bt_interp.validate(path, registry=registry, runnable=True)
            plain = bt_interp.validate(path, registry=registry)
        except Exception as exc:  # noqa: BLE001
            bad.append(f"{path.name} {what}: validate crashed: {type(exc).__name__}: {exc}")
            continue
        if isinstance(loaded, str):
            bad.append(f"{path.name} {what}: {loaded}")
            continue
        got = sorted(_key(d) for d in strict if d.severity == "error")
        if got != loaded:
            bad.append(f"{path.name} {what}:\n   validate --runnable: {got}\n   load: {loaded}")
        plain_errors = sorted(_key(d) for d in plain if d.severity == "error")
        expected = sorted(_key(d) for d in strict if d.severity == "error" and d.code not in RUN_ONLY)
        if plain_errors != expected:
            bad.append(f"{path.name} {what}:\n   validate: {plain_errors}\n   validate --runnable: {expected}")
    return bad


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    d = tmp_path_factory.mktemp("agree")
    yield d
    shutil.rmtree(d, ignore_errors=True)


def test_mutants_of_the_projects_trees_agree(workdir, registry, depth):
    # a quarter of the mutants in the first step (the `depth` fixture), all of them in the second
    per_file = MUTANTS_PER_FILE_OWN if depth == "full" else MUTANTS_PER_FILE_OWN // 4
    mutants = _mutants(OWN, per_file, workdir, registry, SEED)
    assert len(mutants) >= (200 if depth == "full" else 50)
    bad = _disagreements(mutants, registry)
    assert not bad, f"{len(bad)} of {len(mutants)} disagree:\n" + "\n".join(bad[:30])


@pytest.mark.skipif(not CORPUS_FILES, reason="shared corpus not found")
def test_mutants_of_the_corpus_agree(workdir, registry):
    mutants = _mutants(CORPUS_FILES, MUTANTS_PER_FILE_CORPUS, workdir, registry, SEED + 1)
    assert len(mutants) >= 200
    bad = _disagreements(mutants, registry)
    assert not bad, f"{len(bad)} of {len(mutants)} disagree:\n" + "\n".join(bad[:30])


def test_btrun_validate_runnable_prints_what_load_refuses(workdir, registry):
    """The CLI is formatting around `bt_interp.validate`: for a sample of the mutants, `btrun validate
    --runnable` exits 1 exactly when load refuses, printing each of load's errors located."""
    from click.testing import CliRunner

    from bt_interp.cli import main

    mutants = _mutants(OWN, 4, workdir, registry, SEED + 2)
    assert len(mutants) >= 20
    runner = CliRunner()
    refused = 0
    for path, what in mutants:
        loaded = _load_errors(path, registry)
        assert not isinstance(loaded, str), loaded
        res = runner.invoke(main, ["validate", "--runnable", "--no-config", str(path)])
        assert res.exit_code == (1 if loaded else 0), (what, res.output)
        for message, file, line, col in loaded:
            assert f"{file}:{line}:{col}: error: {message}" in res.output, (what, res.output)
        refused += bool(loaded)
    assert 0 < refused < len(mutants)
