"""Pausing the cyclic garbage collector while many objects that all survive are made.

Used by loading (`bt_interp.api`) and by the fast path's code generation (`Tree.specialise`);
a module of its own so that neither imports the other for it.
"""

from __future__ import annotations

import gc
from contextlib import contextmanager
from typing import Iterator


#: objects moved straight to the oldest generation (`no_gc`) since the last full collection, and
#: the gen2 collection count and tracked objects then: CPython counts only objects a collection
#: promoted when it decides on a full one, so without this the moved ones were never collected
#: in a process that does little else (loading a tree 300 times kept 480,000 dead objects alive,
#: and the collection that finally came took seconds)
_moved = [0]
_full_seen = [-1]
_alive_then = [0]
#: the least number of moved objects that triggers a full collection
MIN_FULL = 100_000


@contextmanager
def no_gc() -> Iterator[None]:
    """Loading a large tree allocates tens of thousands of objects that all survive.

    The cyclic GC would rescan them all many times over while they are made, and once more on
    the first allocation after it is re-enabled (every one of them is still in the youngest
    generation): 10-20 ms for a 10,000-node tree.  So the GC is paused meanwhile, and at the
    end the survivors go straight to the oldest generation (`gc.freeze()` then `gc.unfreeze()`
    moves every tracked object there without scanning it), which is where a collection would
    have put them anyway.  CPython does not count them towards its next full collection, so
    this module does: once more objects were moved than a quarter of those alive after the last
    full collection (CPython's own rule, at least `MIN_FULL`), a full collection runs, and a
    dropped tree's objects are freed as they would be without the pause.  When the process
    already keeps objects frozen (`btrun`, campaign workers), unfreezing would undo that, so the
    GC is only re-enabled.
    """
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            if not gc.get_freeze_count():
                made = gc.get_count()[0]
                gc.freeze()
                gc.unfreeze()
                _account(made)
            gc.enable()


def _account(made: int) -> None:
    full = gc.get_stats()[2]["collections"]
    if full != _full_seen[0]:           # a full collection ran since: it saw what was moved before
        _full_seen[0] = full
        _moved[0] = 0
    _moved[0] += max(made, 0)
    if _moved[0] > max(MIN_FULL, _alive_then[0] // 4):
        gc.collect()
        _alive_then[0] = len(gc.get_objects())
        _full_seen[0] = gc.get_stats()[2]["collections"]
        _moved[0] = 0


__all__ = ["no_gc"]
