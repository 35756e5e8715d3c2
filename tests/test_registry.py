"""Registry: explicit registration, ports from signatures, plugin loading, name checks."""

from __future__ import annotations

import textwrap

import pytest

import bt_interp
from bt_interp import Output, Registry, Status
from bt_interp.core.errors import RegistrationError
from bt_interp.nodes.ports import REQUIRED


def test_fresh_registry_holds_every_builtin():
    reg = Registry()
    for node_id in ["Sequence", "SequenceWithMemory", "ReactiveSequence", "Fallback", "ReactiveFallback",
                    "AsyncSequence", "AsyncFallback", "Parallel", "ParallelAll", "IfThenElse", "WhileDoElse",
                    "Switch2", "Switch3", "Switch4", "Switch5", "Switch6", "TryCatch", "Inverter", "ForceSuccess",
                    "ForceFailure", "Repeat", "RetryUntilSuccessful", "KeepRunningUntilFailure", "Timeout", "Delay",
                    "RunOnce", "SubTree", "AlwaysSuccess", "AlwaysFailure", "Sleep", "SetBlackboard",
                    "UnsetBlackboard", "Script", "ScriptCondition", "Precondition", "LoopInt", "LoopDouble",
                    "LoopString", "LoopBool", "SkipUnlessUpdated", "WaitValueUpdate", "WasEntryUpdated"]:
        assert node_id in reg, node_id
        assert reg[node_id].builtin
    assert reg["Sequence"].kind == "Control"
    assert reg["Inverter"].kind == "Decorator"
    assert reg["ScriptCondition"].kind == "Condition"
    assert reg["Parallel"].ports["success_count"].default == -1


def test_registries_are_independent():
    a, b = Registry(), Registry()

    @a.condition("OnlyInA")
    def only_in_a():
        return True

    assert "OnlyInA" in a and "OnlyInA" not in b


def test_ports_come_from_the_signature():
    reg = Registry()

    @reg.action("GoTo")
    def go_to(vehicle, x: float, y: float, depth: float = 5.0, label="wp", found: Output[bool] = None):
        return True

    nt = reg["GoTo"]
    assert nt.kind == "Action" and not nt.is_generator
    assert list(nt.ports) == ["x", "y", "depth", "label", "found"]
    assert nt.ports["x"].type is float and nt.ports["x"].default is REQUIRED and nt.ports["x"].required
    assert nt.ports["depth"].default == 5.0 and not nt.ports["depth"].required
    assert nt.ports["label"].type is None
    assert nt.ports["found"].direction == "output" and nt.ports["found"].type is bool
    assert nt.context_params == ("vehicle",)


def test_generator_is_a_stateful_action_and_refused_as_condition():
    reg = Registry()

    @reg.action("Wait")
    def wait():
        yield
        return True

    assert reg["Wait"].is_generator
    with pytest.raises(RegistrationError, match="generator"):
        @reg.condition("Bad")
        def bad():
            yield


@pytest.mark.parametrize("name", ["", "1abc", "has space", "x<y"])
def test_bad_names_are_refused(name):
    with pytest.raises(RegistrationError, match="invalid node ID"):
        Registry().register_action(name, lambda: True)


def test_clashes_are_refused_unless_replace():
    reg = Registry()
    with pytest.raises(RegistrationError, match="built-in"):
        reg.register_action("Sequence", lambda: True)
    reg.register_action("Mine", lambda: True)
    with pytest.raises(RegistrationError, match="already registered"):
        reg.register_action("Mine", lambda: False)
    reg.register_action("Mine", lambda: False, replace=True)
    assert reg["Mine"].fn() is False


def test_varargs_are_refused_with_the_signature():
    with pytest.raises(RegistrationError, match=r"\*args"):
        Registry().register_action("Var", lambda *args: True)


def test_load_plugin_file_with_register(tmp_path):
    f = tmp_path / "my_nodes.py"
    f.write_text(textwrap.dedent("""
        def register(registry):
            @registry.condition("IsEven")
            def is_even(n: int) -> bool:
                return n % 2 == 0
    """))
    reg = Registry()
    added = reg.load_plugin(str(f))
    assert added == ["IsEven"]
    tree = bt_interp.loads('<root BTCPP_format="4"><BehaviorTree ID="T"><IsEven n="4"/></BehaviorTree></root>',
                           registry=reg)
    assert tree.tick() is Status.SUCCESS


def test_load_plugin_with_markers_changes_no_global_state(tmp_path):
    f = tmp_path / "marked.py"
    f.write_text(textwrap.dedent("""
        import bt_interp
        @bt_interp.condition("Marked")
        def marked() -> bool:
            return True
        @bt_interp.action("MarkedAction")
        def act():
            yield
            return True
    """))
    fresh = Registry()
    reg = Registry()
    assert reg.load_plugin(str(f)) == ["Marked", "MarkedAction"]
    assert "Marked" not in fresh
    assert reg["MarkedAction"].is_generator


def test_plugin_that_registers_nothing(tmp_path):
    f = tmp_path / "empty.py"
    f.write_text("x = 1\n")
    with pytest.raises(RegistrationError, match="registers nothing"):
        Registry().load_plugin(str(f))


def test_missing_plugin_module():
    with pytest.raises(RegistrationError, match="not found"):
        Registry().load_plugin("no_such_module_xyz")


def test_the_same_plugin_file_loaded_twice_is_not_a_clash(tmp_path):
    f = tmp_path / "twice.py"
    f.write_text("def register(registry):\n    registry.register_condition('Once', lambda: True)\n")
    reg = Registry()
    reg.load_plugin(str(f))
    # loaded again under another module name (an entry point and --plugin PATH, say)
    import importlib.util
    spec = importlib.util.spec_from_file_location("twice_again", f)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    reg.load_plugin(mod)
    assert reg["Once"].fn() is True


@pytest.mark.parametrize("source,stage,line", [
    ("def register(registry:\n", "importing", 1),
    ("import no_such_module_for_bt_interp\n", "importing", 1),
    ("def register(registry):\n    d = {}\n    d['k']\n", "register()", 3),
])
def test_a_broken_plugin_is_located_in_its_own_file(tmp_path, source, stage, line):
    f = tmp_path / "broken.py"
    f.write_text(source)
    with pytest.raises(RegistrationError) as ei:
        Registry().load_plugin(str(f))
    err = ei.value
    assert f"failed while {stage}" in err.message
    assert err.loc.file == str(f) and err.loc.line == line
