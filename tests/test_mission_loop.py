"""The mission loop's cheap paths (issue 17): `Blackboard.reader` (a bound read of one key), plugin
calls made by position where the function's own parameters allow, and the AUV plugin's readers.
Each must give what the plain path gives after every change that can move a key or rebind an
argument."""

from __future__ import annotations

import functools

import pytest

import bt_interp
from bt_interp import Blackboard, ManualClock, Registry

_MISSING = object()


def fresh(bb: Blackboard, key: str, default=None):
    owner, k = bb._owner(key)
    return owner._data.get(k, default)


def test_a_reader_follows_every_change_of_shape_as_get_does():
    root = Blackboard()
    mid = Blackboard(root, autoremap=True, name="mid")
    leaf = Blackboard(mid, remap={"y": "x"}, name="leaf")
    keys = ("x", "y", "@x", "@@x", "z", "_private")
    readers = {k: leaf.reader(k, "none") for k in keys}
    at_root = {k: root.reader(k, "none") for k in ("x", "@x")}

    def check(expect):
        got = {k: r() for k, r in readers.items()}
        assert got == {k: leaf.get(k, "none") for k in keys} == {k: fresh(leaf, k, "none") for k in keys}
        assert got == expect
        assert {k: r() for k, r in at_root.items()} == {"x": root.get("x", "none"), "@x": root.get("x", "none")}

    check({"x": "none", "y": "none", "@x": "none", "@@x": "none", "z": "none", "_private": "none"})
    root["x"] = 1
    check({"x": "none", "y": 1, "@x": 1, "@@x": 1, "z": "none", "_private": "none"})
    mid.set_local("x", 2)          # between the leaf and the root: the remapped y finds it
    check({"x": "none", "y": 2, "@x": 1, "@@x": 1, "z": "none", "_private": "none"})
    leaf["y"] = 3                  # a write goes where the read looks (mid's x)
    check({"x": "none", "y": 3, "@x": 1, "@@x": 1, "z": "none", "_private": "none"})
    leaf.add_remapping("z", "x")   # a remapping added
    check({"x": "none", "y": 3, "@x": 1, "@@x": 1, "z": 3, "_private": "none"})
    leaf.set_local("z", 4)         # now local: no longer remapped
    leaf.set_local("_private", 5)
    check({"x": "none", "y": 3, "@x": 1, "@@x": 1, "z": 4, "_private": 5})
    mid.unset("x")                 # removed: y goes on to the root's x (mid auto-remaps)
    check({"x": "none", "y": 1, "@x": 1, "@@x": 1, "z": 4, "_private": 5})
    del root["x"]
    check({"x": "none", "y": "none", "@x": "none", "@@x": "none", "z": 4, "_private": 5})


def test_a_root_entry_reader_is_the_roots_own_lookup_and_walks_nothing(monkeypatch):
    root = Blackboard()
    child = Blackboard(Blackboard(root, autoremap=True), autoremap=True)
    walks = []
    real = Blackboard._owner
    monkeypatch.setattr(Blackboard, "_owner", lambda self, key: walks.append(key) or real(self, key))
    aborted = child.reader("@mission_aborted", False)
    assert isinstance(aborted, functools.partial) and aborted() is False
    child["@mission_aborted"] = True          # the writes resolve (walk) their keys ...
    child["other"] = 1                        # ... and this one changes the shape
    assert walks == ["@mission_aborted", "other"]
    assert aborted() is True and aborted() is True and walks == ["@mission_aborted", "other"]  # no walk
    remapped = child.reader("other")
    assert remapped() == 1 and remapped() == 1 and walks == ["@mission_aborted", "other", "other"]  # once


def test_root_entry_reads_through_get_follow_writes_removals_and_a_local_entry_of_the_same_name():
    root = Blackboard()
    child = Blackboard(Blackboard(root, autoremap=True), autoremap=True)
    seen = []
    for step in ("unset", "write", "local", "remove", "rewrite"):
        if step == "write":
            root["x"] = 1
        elif step == "local":
            child.set_local("@x", "mine")   # a local entry named '@x' is read before the root's
        elif step == "remove":
            del root["x"]
        elif step == "rewrite":
            child["@@x"] = 2
        seen.append((child.get("@x", "-"), child.get("@@x", "-"), child.get("x", "-")))
        assert child.get("@@x", "-") == fresh(child, "@@x", "-")
    assert seen == [("-", "-", "-"), (1, 1, 1), ("mine", 1, 1), ("mine", "-", "-"), ("mine", 2, 2)]


def _tree(reg: Registry, node: str, **bb):
    xml = f'<root BTCPP_format="4"><BehaviorTree ID="T">{node}</BehaviorTree></root>'
    tree = bt_interp.loads(xml, registry=reg, clock=ManualClock())
    for k, v in bb.items():
        tree.blackboard[k] = v
    return tree


def test_plugin_arguments_bound_by_position_or_keyword_reach_the_same_parameters():
    seen = []
    reg = Registry()

    def plain(blackboard, a: int, b: int = 2, *, c: int = 3):
        seen.append(("plain", blackboard.get("k"), a, b, c))
        return True

    def dynamic(blackboard, a: int, b: int = 5, *, c: int = 6):
        seen.append(("dynamic", blackboard.get("k"), a, b, c))
        return True

    def gap(a: int, b=None, c: int = 9):  # b has no port value: c goes by keyword after it
        seen.append(("gap", a, b, c))
        return True

    def kwargs_by_name(fn):
        @functools.wraps(fn)
        def wrapper(*args, **kwargs):   # a decorator that reads its arguments by name
            assert not args, args
            seen.append(("wrapped", sorted(kwargs)))
            return fn(**kwargs)
        return wrapper

    reg.register_condition("Plain", plain)
    reg.register_condition("Dynamic", dynamic)
    reg.register_condition("Gap", gap)
    reg.register_condition("Wrapped", kwargs_by_name(plain))
    tree = _tree(reg, '<Sequence><Plain a="1" c="7"/><Dynamic a="{x}" c="{y}"/><Gap a="1" c="{y}"/>'
                      '<Wrapped a="4"/></Sequence>', k="K", x=10, y=11)
    for _ in range(2):  # the second tick runs the generated fast path
        assert tree.tick() is bt_interp.Status.SUCCESS
    once = [("plain", "K", 1, 2, 7), ("dynamic", "K", 10, 5, 11), ("gap", 1, None, 11),
            ("wrapped", ["a", "b", "blackboard", "c"]), ("plain", "K", 4, 2, 3)]
    assert seen == once * 2
    calls = {n.name: n.call for n in tree.nodes if hasattr(n, "call")}
    assert isinstance(calls["Plain"], functools.partial) and calls["Plain"].args[1:] == (1, 2)
    assert calls["Plain"].keywords == {"c": 7}
    assert calls["Wrapped"].args == ()  # a wrapper's own code takes no positional parameter


def test_a_positional_only_parameter_is_still_refused_as_it_was():
    reg = Registry()

    def posonly(a: int, /):
        return True

    reg.register_condition("PosOnly", posonly)
    tree = _tree(reg, '<PosOnly a="1"/>')
    assert tree.tick() is bt_interp.Status.FAILURE
    (record,) = tree.plugin_errors.values()
    assert "positional-only" in str(record.error) or "unexpected keyword" in str(record.error), str(record.error)


def test_the_auv_plugins_reader_reads_a_plain_mapping_and_a_blackboard_alike():
    import plugins.auv as auv
    plain = {"@motion_owner": "a"}
    read = auv._reader(plain, "@motion_owner")
    assert read() == "a"
    plain["@motion_owner"] = "b"
    assert read() == "b"
    bb = Blackboard(Blackboard(), autoremap=True)
    read = auv._reader(bb, "@motion_owner")
    assert read() is None
    bb["@motion_owner"] = "c"
    assert read() == "c" and bb.root.get("motion_owner") == "c"


@pytest.mark.parametrize("failing", [False, True])
def test_go_to_target_waypoint_owns_commands_and_fails_as_the_vehicle_reports(failing):
    import plugins.auv as auv

    class Vehicle:
        def __init__(self):
            self.commands, self.x, self.y = [], 0.0, 0.0

        def go_to(self, x, y, depth=None, altitude=None):
            self.commands.append((x, y, depth, altitude))

        def distance_to(self, x, y):
            return ((x - self.x) ** 2 + (y - self.y) ** 2) ** 0.5

        def command_failure(self, name):
            return "refused" if failing and name == "go_to" and len(self.commands) > 1 else None

        def hold(self):
            self.commands.append("hold")

    class Node:
        path = "T/Go"

    v = Vehicle()
    bb = Blackboard()
    bb["target_depth"] = 5.0
    bb["@waypoints"] = [(10.0, 0.0)]
    bb["@motion_owner"] = "someone else"
    g = auv.go_to_target_waypoint(v, bb, Node(), tolerance=1.0)
    next(g)
    assert bb["motion_owner"] == "T/Go" and v.commands == [(10.0, 0.0, 5.0, None)]
    seq = bb.sequence_id("motion_owner")
    if failing:
        with pytest.raises(StopIteration) as stop:
            next(g)
        assert stop.value.value is False
        assert v.commands[-1] == "hold"             # released: it still owned the motion
        return
    next(g)
    assert bb.sequence_id("motion_owner") == seq    # the owner unchanged: not written again
    v.x = 9.5
    with pytest.raises(StopIteration) as stop:
        next(g)
    assert stop.value.value is True and v.commands == [(10.0, 0.0, 5.0, None)] * 2
