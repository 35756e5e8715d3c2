"""Built nodes keep CPython's compact attribute layout through tracing and the fast path.

CPython 3.11 keeps an instance's attributes in a values array indexed by keys its class shares,
until something reads the instance's `__dict__` or gives it an attribute the shared keys have no
room for (they stop growing after a few dozen instances). The instance then gets a dict of its own,
and every attribute read of it in the generated ticks takes a slower lookup: that was issue 17's
wide-tree regression with tracing on (a lazily made path segment read `node.__dict__`), and the
fast path's own installed ticks did it to every control of a class with many nodes. The check reads
CPython 3.11's object pre-header, so it runs on 3.11 only.
"""

from __future__ import annotations

import ctypes
import sys
from collections import Counter

import pytest

import bt_interp
from bt_interp import ManualClock

pytestmark = pytest.mark.skipif(sys.implementation.name != "cpython" or sys.version_info[:2] != (3, 11),
                                reason="reads CPython 3.11's object layout")


def _has_own_dict(node: object) -> bool:
    # CPython 3.11: a managed-dict object has its values pointer 4 words before it, NULL once the
    # attributes moved into a dict of the object's own
    return ctypes.c_void_p.from_address(id(node) - 4 * ctypes.sizeof(ctypes.c_void_p)).value is None


def _wide_with_everything(n: int) -> str:
    fallback = "<Fallback><No/><Yes/></Fallback>"
    sub = '<SubTree ID="S"/>'
    return (f'<root BTCPP_format="4" main_tree_to_execute="Main"><BehaviorTree ID="Main">'
            f'<Sequence>{(fallback + sub + "<Inverter><No/></Inverter><Run/>") * n}</Sequence></BehaviorTree>'
            f'<BehaviorTree ID="S"><Sequence><Yes/><AlwaysSuccess/></Sequence></BehaviorTree></root>')


@pytest.mark.parametrize("trace", [False, True])
def test_nodes_keep_their_compact_layout_when_traced_and_specialised(trace):
    reg = bt_interp.Registry()
    reg.condition("No")(lambda: False)
    reg.condition("Yes")(lambda: True)

    def run():
        yield
        return True

    reg.action("Run")(run)
    tree = bt_interp.loads(_wide_with_everything(150), registry=reg, clock=ManualClock())
    events: list[object] = []
    if trace:
        tree.add_listener(events.append)  # the first tick's events read every changed node's path
    for _ in range(3):
        tree.tick()
    assert tree.nodes[0]._fast
    assert not trace or events
    own = Counter(type(n).__name__ for n in tree.nodes if _has_own_dict(n))
    assert not own, own
