"""Plugins shipped with bt_interp: the paper's AUV conditions and actions (`bt_interp.plugins.auv`,
entry point `auv` of group `bt_interp.plugins`).

The source is the repository's top-level `plugins/auv.py`; building the wheel copies it into this
package (see `_build_hooks.py`), so no top-level `plugins` module lands in site-packages.  From a
checkout (editable install) this package reads the checkout's folder instead.
"""

from __future__ import annotations

import os

_here = os.path.dirname(os.path.abspath(__file__))
_checkout = os.path.dirname(os.path.dirname(_here))
if (not os.path.isfile(os.path.join(_here, "auv.py"))
        and os.path.isfile(os.path.join(_checkout, "pyproject.toml"))
        and os.path.isfile(os.path.join(_checkout, "plugins", "auv.py"))):
    __path__.append(os.path.join(_checkout, "plugins"))
