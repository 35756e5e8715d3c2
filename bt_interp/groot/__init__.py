"""Groot2 and BT.CPP's log formats for bt_interp trees.

- `Publisher(tree, port=1667)`: serve a running tree to Groot2 (BT.CPP's Groot2 protocol: live
  statuses, blackboards, breakpoints, recording); needs the `groot` extra (pyzmq, msgpack).
- `FileLogger2(tree, "run.btlog")` and `read_btlog(path)`: BT.CPP's FileLogger2 format.
- `SqliteLogger(tree, "run.db3")`: BT.CPP's SQLite logger schema (Transitions, Nodes, Definitions).
- `write_tree_xml(tree)`: the tree XML (with `_uid`/`_fullpath` and the node models) they all carry.

See docs/groot2.md.
"""

from .btlog import BtLog, FileLogger2, read_btlog
from .publisher import GrootError, Publisher, require_extra
from .sqlite import SqliteLogger
from .treeinfo import tree_info, write_tree_xml

__all__ = ["Publisher", "GrootError", "require_extra", "FileLogger2", "BtLog", "read_btlog", "SqliteLogger",
           "tree_info", "write_tree_xml"]
