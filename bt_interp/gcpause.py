"""Pausing the cyclic garbage collector while many objects that all survive are made.

Used by loading (`bt_interp.api`) and by the fast path's code generation (`Tree.specialise`);
a module of its own so that neither imports the other for it.
"""

from __future__ import annotations

import gc
from contextlib import contextmanager
from typing import Iterator


@contextmanager
def no_gc() -> Iterator[None]:
    """Loading a large tree allocates tens of thousands of objects that all survive.

    The cyclic GC would rescan them all many times over while they are made, and once more on
    the first allocation after it is re-enabled (every one of them is still in the youngest
    generation): 10-20 ms for a 10,000-node tree.  So the GC is paused meanwhile, and at the
    end the survivors go straight to the oldest generation (`gc.freeze()` then `gc.unfreeze()`
    moves every tracked object there without scanning it), which is where a collection would
    have put them anyway.  They are still collected when the tree is dropped (at the next full
    collection).  When the process already keeps objects frozen (`btrun`, campaign workers),
    unfreezing would undo that, so the GC is only re-enabled.
    """
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            if not gc.get_freeze_count():
                gc.freeze()
                gc.unfreeze()
            gc.enable()


__all__ = ["no_gc"]
