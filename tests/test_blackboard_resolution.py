"""Blackboard reads of keys that are not local resolve once and are then one lookup: the cached
resolution must give what a fresh walk (`_owner`, BT.CPP's getEntry) gives after every change
that can move a key to another entry."""

from __future__ import annotations

from bt_interp import Blackboard

_MISSING = object()


def fresh(bb: Blackboard, key: str):
    owner, k = bb._owner(key)
    return owner._data.get(k, _MISSING)


def check(bb: Blackboard, *keys: str):
    for key in keys:
        assert bb.get(key, _MISSING) is fresh(bb, key), key


def test_reads_follow_entries_created_after_the_first_read():
    root = Blackboard()
    mid = Blackboard(root, autoremap=True, name="mid")
    leaf = Blackboard(mid, autoremap=True, name="leaf")
    assert leaf.get("x") is None and leaf.get("@x") is None
    root["x"] = 1
    assert leaf.get("x") == 1 and leaf.get("@x") == 1
    mid.set_local("x", 5)  # a SubTree literal port between the reader and the root
    assert leaf.get("x") == 5 and leaf.get("@x") == 1
    check(leaf, "x", "@x")


def test_reads_follow_removed_entries_and_new_remappings():
    root = Blackboard()
    root["x"] = 1
    child = Blackboard(root, autoremap=True, name="c")
    child.set_local("x", 2)
    grandchild = Blackboard(child, autoremap=True, name="g")
    assert grandchild.get("x") == 2
    child.unset("x")
    assert grandchild.get("x") == 1
    del root["x"]
    assert grandchild.get("x", "gone") == "gone"
    plain = Blackboard(root, name="p")  # no autoremap: 'y' is its own entry until remapped
    root["target"] = "T"
    assert plain.get("y") is None
    plain.add_remapping("y", "target")
    assert plain.get("y") == "T"
    plain["y"] = "U"  # the write goes where the read looks: the remapped parent entry
    assert root["target"] == "U" and plain.get("y") == "U"
    check(plain, "y", "target", "@target")
    check(grandchild, "x", "target")


def test_writes_through_a_cached_resolution_reach_the_owner():
    root = Blackboard()
    sub = Blackboard(root, remap={"speed": "cruise"}, name="s")
    assert sub.get("speed") is None
    sub["speed"] = 1.5
    assert root["cruise"] == 1.5 and "speed" not in sub.keys()
    root["cruise"] = 2.0
    assert sub["speed"] == 2.0
    check(sub, "speed", "cruise", "@cruise", "_private")


def test_a_resolved_key_is_not_walked_again(monkeypatch):
    root = Blackboard()
    root["plan"] = [1]
    sub = Blackboard(Blackboard(root, autoremap=True), autoremap=True)
    assert sub.get("@plan") == [1] and sub.get("plan") == [1]
    walks = []
    real = Blackboard._owner
    monkeypatch.setattr(Blackboard, "_owner", lambda self, key: walks.append(key) or real(self, key))
    for i in range(100):
        assert sub.get("@plan") == sub["plan"]
        sub["plan"] = [i]  # writes to an existing entry keep the shape
    assert walks == [] and root["plan"] == [99]
    sub["fresh"] = 1  # a new entry: the next read of another key resolves once more
    assert sub.get("plan") == [99] and walks == ["fresh", "plan"]


import pytest  # noqa: E402


@pytest.mark.parametrize("typed", [True, False])
def test_a_plugin_port_bound_to_the_blackboard_follows_every_change_of_shape(typed):
    # a plugin's "{key}" port is read by a function bound at build time (`_Pointer.bind`): the
    # entry is resolved once per shape; each change that moves the key to another entry is seen
    import bt_interp
    from bt_interp import ManualClock, Registry

    seen: list = []
    reg = Registry()

    def probe(a: float, b: float, c: float):
        seen.append((a, b, c))
        return True

    def untyped(a, b, c):
        seen.append((a, b, c))
        return True

    reg.register_condition("Probe", probe if typed else untyped)
    s = 4.5 if typed else "4.5"  # an untyped port passes the string on
    xml = ('<root BTCPP_format="4" main_tree_to_execute="Main">'
           '<BehaviorTree ID="Main"><SubTree ID="Mid" _autoremap="true"/></BehaviorTree>'
           '<BehaviorTree ID="Mid"><SubTree ID="Inner" y="{x}"/></BehaviorTree>'
           '<BehaviorTree ID="Inner"><Probe a="{y}" b="{@x}" c="{z}"/></BehaviorTree></root>')
    tree = bt_interp.loads(xml, registry=reg, clock=ManualClock())
    root = tree.blackboard
    mid = tree.find("Main/SubTree").blackboard      # the SubTree node lives in its parent's scope
    inner = tree.find("Main/SubTree/Probe").blackboard
    root["x"], inner["z"] = 1.0, 3.0
    tree.tick()
    tree.tick()  # the fast path is installed before the second tick
    mid.set_local("x", 2.0)   # an entry created between the reader and the root: y now finds it
    tree.tick()
    root["x"] = "4.5"         # a string entry is converted on every read (the slow path)
    tree.tick()
    del mid["x"]              # removed: y reads the root's x again (autoremap)
    tree.tick()
    inner.add_remapping("z", "x")  # a remapping added: z is not local, so it does not move
    tree.tick()
    inner.unset("z")          # removed: z now follows the remapping to mid, and on to the root
    tree.tick()
    assert seen == [(1.0, 1.0, 3.0), (1.0, 1.0, 3.0), (2.0, 1.0, 3.0), (2.0, s, 3.0), (s, s, 3.0),
                    (s, s, 3.0), (s, s, s)]
    del root["x"]             # gone everywhere: the port read fails, the node with it
    assert tree.tick() is bt_interp.Status.FAILURE
    (record,) = tree.plugin_errors.values()
    assert "input port 'a' of node 'Main/SubTree/Probe' reads blackboard entry 'y', which is not set" \
        in str(record.error), str(record.error)
    assert len(seen) == 7
