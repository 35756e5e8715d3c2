"""`bt_interp.schema` is `bt_interp.formats.schema`, the same module under its old name.

The JSON Schema of tree files describes the readers' data form (`formats.data`) and the YAML
reader checks a file with it as written, so it lives in `formats/`: `formats` imports nothing
above it.  This name stays for whoever imports it (README names `bt_interp.schema`)."""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

from .formats import schema as _schema

if TYPE_CHECKING:  # what the type checker sees under this name: the module's own names
    from .formats.schema import *  # noqa: F401,F403

sys.modules[__name__] = _schema  # `import bt_interp.schema` and `from bt_interp import schema` give it
