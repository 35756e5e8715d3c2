"""The BT.CPP v4 files of the shared corpus that use the scripting layer.

Every such file parses and every script in it (Script / ScriptCondition ``code``,
Precondition ``if``, the ``_skipIf`` family) compiles. A file then loads with
`bt_interp.load` against a registry holding one stand-in per custom node it uses
(ports from its TreeNodesModel when declared, else from the attributes: ``{key}``
values are outputs, the rest inputs). Files whose SubTrees are all defined run for
some ticks and their script effects on the blackboard are asserted; MoveIt Pro
objectives call subtrees that live in other files, and must be refused for exactly
that reason.

Stand-ins: a condition returns SUCCESS; an action is a generator that stays RUNNING
once, writes "standin" into its outputs and succeeds (custom decorators and controls
cannot be stood in by functions, so a file using them is only loaded as far as that).
"""

from __future__ import annotations

import inspect
import re
from pathlib import Path

import pytest

CORPUS = Path(__file__).resolve().parents[2] / "shared" / "corpus" / "btcpp"
SCRIPT_HINT = re.compile(r"<(Script|ScriptCondition|Precondition|Loop(Int|Double|String|Bool)|"
                         r"SkipUnlessUpdated|WaitValueUpdate|WasEntryUpdated)\b|ID=\"(Script|"
                         r"ScriptCondition|Precondition)\"|\s_(skipIf|failureIf|successIf|while|"
                         r"onSuccess|onFailure|onHalted|post)=")


def scripted_files() -> list[Path]:
    if not CORPUS.is_dir():
        return []
    out = []
    for path in sorted(CORPUS.glob("*.xml")):
        text = path.read_text(encoding="utf-8", errors="replace")
        if 'BTCPP_format="4"' in text and SCRIPT_HINT.search(text):
            out.append(path)
    return out


FILES = scripted_files()
#: parameter names bt_interp passes context in (not ports)
RESERVED = {"node", "vehicle", "blackboard", "clock"}
pytestmark = pytest.mark.skipif(not FILES, reason=f"shared corpus not found at {CORPUS}")


def short(path: Path) -> str:
    return path.name.split("__")[0] + ":" + path.name.rsplit("__", 1)[-1]


def walk(spec):
    yield spec
    for child in spec.children:
        yield from walk(child)


def document(path: Path):
    from bt_interp.formats import load_file

    return load_file(str(path))


def scripts_of(doc) -> list[tuple[str, str, object]]:
    """(what, script, location) for every script in the document."""
    out = []
    for tree in doc.trees.values():
        for spec in walk(tree.root):
            for attr, code in spec.conditions.items():
                out.append((f"{spec.id} {attr}", code, spec.attr_loc(attr)))
            port = {"Script": "code", "ScriptCondition": "code", "Precondition": "if"}.get(spec.id)
            if port and port in spec.ports:
                out.append((f"{spec.id} {port}", spec.ports[port], spec.attr_loc(port)))
    return out


def standin_registry(doc):
    """A Registry with one stand-in per node ID of `doc` that is neither built in nor a tree."""
    from bt_interp import Output, Registry, Status
    from bt_interp.nodes.ports import PortInfo

    reg = Registry()
    used: dict[str, list] = {}
    for tree in doc.trees.values():
        for spec in walk(tree.root):
            used.setdefault(spec.id, []).append(spec)
    for node_id, specs in sorted(used.items()):
        if node_id in reg.ids() or node_id in doc.trees or node_id == "SubTree":
            continue
        model = doc.models.get(node_id)
        kind = model.kind if model is not None else (specs[0].kind_hint or "Action")
        if kind not in ("Action", "Condition"):
            continue   # a custom decorator / control: no function stand-in
        if model is not None:
            ports = {p.name: p.direction != "input" for p in model.ports}
        else:
            # an output where every use names an entry ({key}), otherwise an input
            ports = {}
            for spec in specs:
                for name, value in spec.ports.items():
                    pointer = value.startswith("{") and value.endswith("}")
                    ports[name] = ports.get(name, True) and pointer
        params = [inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY,
                                    annotation=Output[str] if out else str,
                                    **({} if out else {"default": ""}))
                  for name, out in sorted(ports.items()) if name not in RESERVED]
        outputs = [name for name, out in ports.items() if out]
        if kind == "Condition":
            def fn(**kw):
                return Status.SUCCESS
        else:
            def fn(_outputs=tuple(outputs), **kw):
                yield
                for name in _outputs:
                    kw[name].set("standin")
                return Status.SUCCESS
        fn.__signature__ = inspect.Signature(params)
        fn.__annotations__ = {p.name: p.annotation for p in params}
        fn.__name__ = f"standin_{node_id}"
        nt = (reg.register_condition if kind == "Condition" else reg.register_action)(node_id, fn)
        for name in RESERVED & set(ports):   # e.g. auto-apms' node="": a port the stand-in ignores
            nt.ports[name] = PortInfo(name, "input", str, "")
    return reg


def undefined_subtrees(doc) -> set[str]:
    return {spec.ref or spec.ports.get("ID", "") for tree in doc.trees.values() for spec in walk(tree.root)
            if spec.id == "SubTree" and (spec.ref or spec.ports.get("ID")) not in doc.trees}


@pytest.mark.parametrize("path", FILES, ids=[short(p) for p in FILES])
def test_every_script_compiles(path: Path) -> None:
    from bt_interp.script import compile_script

    scripts = scripts_of(document(path))
    assert scripts, "the file was selected for its scripts"
    for what, code, loc in scripts:
        compiled = compile_script(code, loc)
        assert compiled.source == code, what


@pytest.mark.parametrize("path", FILES, ids=[short(p) for p in FILES])
def test_loads_with_standins(path: Path) -> None:
    import bt_interp
    from bt_interp.core.errors import BTError

    doc = document(path)
    reg = standin_registry(doc)
    missing = undefined_subtrees(doc)
    if missing:
        with pytest.raises(BTError) as err:
            bt_interp.load(str(path), registry=reg, clock=bt_interp.ManualClock())
        assert "SubTree refers to unknown" in str(err.value), str(err.value)
        assert any(m in str(err.value) for m in missing)
        return
    tree = bt_interp.load(str(path), registry=reg, clock=bt_interp.ManualClock())
    assert tree.tick() in (bt_interp.Status.RUNNING, bt_interp.Status.SUCCESS, bt_interp.Status.FAILURE)


def corpus_file(fragment: str) -> Path:
    hits = [p for p in FILES if fragment in p.name]
    if not hits:
        pytest.skip(f"{fragment} not in the corpus")
    return hits[0]


def run_file(path: Path, ticks: int):
    import bt_interp

    clock = bt_interp.ManualClock()
    tree = bt_interp.load(str(path), registry=standin_registry(document(path)), clock=clock)
    statuses = []
    for _ in range(ticks):
        statuses.append(tree.tick().name)
        clock.advance(0.1)
    return tree, statuses


def test_auto_apms_demo_runs_its_script_and_post_condition() -> None:
    # Script name := 'not given'; GetParameterString (stand-in) writes {name}; the
    # ForceSuccess `_post` builds text := 'My name is ' + name; Logger (stand-in) reads it.
    # Ticks 0.1 s apart: Logger, Sleep 200 ms, GetParameterString, Logger, Sleep 200 ms.
    tree, statuses = run_file(corpus_file("auto_apms_examples__behavior__demo"), 8)
    assert statuses == ["RUNNING"] * 7 + ["SUCCESS"]
    assert tree.blackboard["name"] == "standin"
    assert tree.blackboard["text"] == "My name is standin"


def test_auto_apms_my_behavior_tree_succeeds() -> None:
    tree, statuses = run_file(corpus_file("my_behavior_tree"), 2)
    assert statuses == ["SUCCESS", "SUCCESS"]


def test_moveit_pro_scripts_evaluate_as_written() -> None:
    # ml_move_boxes_to_loading_zone: the loop's Script and ScriptConditions, run on their
    # own against a blackboard (the tree itself needs subtrees from other files)
    from bt_interp.engine.blackboard import Blackboard
    from bt_interp.script import compile_script

    doc = document(corpus_file("ml_move_boxes_to_loading_zone"))
    by_code = {code: compile_script(code, loc) for _, code, loc in scripts_of(doc)}
    bb = Blackboard()
    by_code["picked_at_wp1 := false; picked_at_wp2 := false; drained := false; placed_count := 0"].run(bb)
    assert (bb["drained"], bb["placed_count"]) == (False, 0)
    bb["picked_at_wp1"] = True
    by_code["drained := !(picked_at_wp1 || picked_at_wp2)"].run(bb)
    assert by_code["!drained"].run_bool(bb) and not by_code["drained"].run_bool(bb)
    bb["picked_at_wp1"] = False
    by_code["drained := !(picked_at_wp1 || picked_at_wp2)"].run(bb)
    assert by_code["drained"].run_bool(bb) and not by_code["!drained"].run_bool(bb)
    skip = [loc for what, code, loc in scripts_of(doc) if what.endswith("_skipIf")]
    assert skip and skip[0].line > 1
