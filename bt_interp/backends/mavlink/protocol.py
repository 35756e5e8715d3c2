"""MAVLink facts shared by the backend and `serve-sim`, each checked in ArduSub's sources.

* Modes are HEARTBEAT ``custom_mode`` numbers (ArduSub/mode.h ``Mode::Number``); armed is
  ``base_mode & MAV_MODE_FLAG_SAFETY_ARMED`` (128).
* A mode change is COMMAND_LONG MAV_CMD_DO_SET_MODE (176), param1 =
  MAV_MODE_FLAG_CUSTOM_MODE_ENABLED (1), param2 = the mode number (or the legacy SET_MODE).
* ArduSub takes SET_POSITION_TARGET_GLOBAL_INT with only z in ALT_HOLD (a depth target,
  ``alt`` in metres, up positive) and SET_POSITION_TARGET_LOCAL_NED only in GUIDED
  (ArduSub/GCS_MAVLink_Sub.cpp).
* A leak is STATUSTEXT "Leak Detected", severity CRITICAL, repeated every 20 s while wet
  (ArduSub/failsafe.cpp ``failsafe_leak_check``).  ArduSub also takes a leak from a
  detector on another MAVLink subsystem as SYS_STATUS with bit 0x20000000 enabled and
  unhealthy (its private ``MAV_SENSOR_WATER``; in MAVLink's common set that bit is
  MAV_SYS_STATUS_OBSTACLE_AVOIDANCE, so use ``leak: statustext`` with other autopilots).
* The GCS failsafe fires when no HEARTBEAT from SYSID_MYGCS (MAV_GCS_SYSID from ArduPilot
  4.7; 255 by default) arrived for FS_GCS_TIMEOUT seconds, only once a GCS has been seen and
  only while armed; the vehicle says "MYGCS: 255, heartbeat lost" (severity WARNING).

Operator messages (bt_interp's own convention, not ArduSub's): a STATUSTEXT whose text
starts with ``BT `` carries one `Message` as compact JSON, in MAVLink 2 chunks (``id`` and
``chunk_seq``) when it is longer than the 50 characters of one STATUSTEXT.
"""

from __future__ import annotations

import json
import math
import os
from typing import Any

from ...core.errors import LoadError

# ArduSub/mode.h, Mode::Number
MODES = {"STABILIZE": 0, "ACRO": 1, "ALT_HOLD": 2, "AUTO": 3, "GUIDED": 4, "CIRCLE": 7, "SURFACE": 9,
         "POSHOLD": 16, "MANUAL": 19, "MOTOR_DETECT": 20, "SURFTRAK": 21}
MODE_NAMES = {number: name for name, number in MODES.items()}

MAV_MODE_FLAG_SAFETY_ARMED = 128
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1

# MAV_CMD
CMD_DO_SET_MODE = 176
CMD_DO_CHANGE_SPEED = 178
CMD_DO_SET_RELAY = 181
CMD_DO_SET_SERVO = 183
CMD_COMPONENT_ARM_DISARM = 400
CMD_SET_MESSAGE_INTERVAL = 511
CMD_DO_START_MAG_CAL = 42424

# MAV_RESULT
RESULT_ACCEPTED = 0
RESULT_TEMPORARILY_REJECTED = 1
RESULT_DENIED = 2
RESULT_UNSUPPORTED = 3
RESULT_FAILED = 4
RESULT_IN_PROGRESS = 5
RESULT_NAMES = {0: "ACCEPTED", 1: "TEMPORARILY_REJECTED", 2: "DENIED", 3: "UNSUPPORTED", 4: "FAILED",
                5: "IN_PROGRESS", 6: "CANCELLED"}

MAV_SEVERITY_CRITICAL = 2
MAV_SEVERITY_WARNING = 4
MAV_SEVERITY_INFO = 6
MAV_SYS_STATUS_SENSOR_WATER = 0x20000000   # ArduSub's MAV_SENSOR_WATER (GCS_MAVLink_Sub.cpp)
MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS = 0x8000
MAV_SENSOR_ROTATION_PITCH_270 = 25   # a downward-looking DISTANCE_SENSOR
MAG_CAL_SUCCESS = 4
MAV_TYPE_GCS = 6
MAV_TYPE_SUBMARINE = 12
MAV_AUTOPILOT_INVALID = 8
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_STATE_STANDBY = 3
MAV_STATE_ACTIVE = 4
MAV_STATE_CRITICAL = 5
MAV_FRAME_LOCAL_NED = 1
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = 6
#: SET_POSITION_TARGET type_mask bits: ignore vx vy vz (8|16|32), ax ay az (64|128|256), yaw (1024),
#: yaw rate (2048); position x y (1|2) and z (4)
MASK_POSITION_ONLY = 8 | 16 | 32 | 64 | 128 | 256 | 1024 | 2048
MASK_Z_ONLY = MASK_POSITION_ONLY | 1 | 2

LEAK_TEXT = "Leak Detected"
OPERATOR_PREFIX = "BT "
STATUSTEXT_LEN = 50
MAX_CHUNKS = 64   # chunks of one STATUSTEXT at most (3,200 characters)
MAX_OPEN_TEXTS = 64   # chunked texts being gathered at once (the oldest is dropped)
MAX_OPERATOR_MESSAGES = 1000   # operator messages heard and not yet taken by the tree, at most
MAX_WAYPOINTS = 200   # waypoints in one operator message
MAX_COORDINATE = 1e7  # m: |north|, |east| of an operator waypoint below this

EARTH_RADIUS = 6378137.0  # m, WGS-84 equatorial (as ArduPilot's Location uses)


def mavlink():
    """pymavlink's `mavutil`, speaking MAVLink 2; a LoadError with the fix when it is missing."""
    os.environ.setdefault("MAVLINK20", "1")
    try:
        from pymavlink import mavutil
    except ImportError:
        raise LoadError("the MAVLink backend needs pymavlink, which is not installed",
                        hint="pip install 'bt_interp[mavlink]'", code="missing-dependency") from None
    return mavutil


def dialect():
    """The ardupilotmega MAVLink 2 message definitions (pymavlink's generated module)."""
    mavlink()
    from pymavlink.dialects.v20 import ardupilotmega
    return ardupilotmega


# ---- operator messages as STATUSTEXT --------------------------------------------------------
def encode_operator(message, time_sent: float | None = None) -> str:
    """The text of one operator `Message` (a `bt_interp.backends.base.Message`)."""
    d: dict[str, Any] = {"k": message.kind, "c": message.channel}
    if message.waypoints:
        d["w"] = [[round(float(x), 2), round(float(y), 2)] for x, y in message.waypoints]
    if message.data:
        d["d"] = dict(message.data)
    if time_sent is not None:
        d["t"] = round(float(time_sent), 2)
    return OPERATOR_PREFIX + json.dumps(d, separators=(",", ":"))


def decode_operator(text: str) -> dict | None:
    """The fields of an operator message text, or None when `text` is not one (or is malformed)."""
    if not text.startswith(OPERATOR_PREFIX):
        return None
    try:
        d = json.loads(text[len(OPERATOR_PREFIX):])
    except ValueError:
        return None
    if not isinstance(d, dict) or not isinstance(d.get("k"), str):
        return None
    wps = d.get("w", [])
    try:
        waypoints = tuple((float(w[0]), float(w[1])) for w in wps)
    except (TypeError, ValueError, IndexError):
        return None
    if len(waypoints) > MAX_WAYPOINTS or not all(math.isfinite(c) and abs(c) < MAX_COORDINATE
                                                 for w in waypoints for c in w):
        return None   # NaN, infinite or far-away waypoints are no waypoints (what `btrun send` refuses)
    data = d.get("d", {})
    return {"kind": d["k"], "channel": str(d.get("c", "acoustic")), "waypoints": waypoints,
            "data": data if isinstance(data, dict) else {}, "time_sent": d.get("t")}


def chunks(text: str) -> list[str]:
    """`text` cut into STATUSTEXT chunks: the last one is shorter than 50 characters (an
    empty chunk ends a text whose length is a multiple of 50), as MAVLink 2 specifies."""
    parts = [text[i:i + STATUSTEXT_LEN] for i in range(0, len(text), STATUSTEXT_LEN)] or [""]
    if len(parts[-1]) == STATUSTEXT_LEN:
        parts.append("")
    return parts


class StatustextAssembler:
    """Reassembles chunked STATUSTEXTs (MAVLink 2 ``id`` / ``chunk_seq``) per sender."""

    def __init__(self):
        self._parts: dict[tuple, list[str]] = {}

    def add(self, sender: tuple, text: str, id_: int, seq: int) -> str | None:
        """The whole text once its last chunk arrived, else None.  A text with ``id`` 0 is
        complete in itself; a chunk out of order drops what was gathered for that id."""
        if not id_:
            return text
        key = (sender, id_)
        parts = self._parts.get(key, [])
        if seq != len(parts):
            parts = []
            if seq != 0:
                self._parts.pop(key, None)
                return None
        parts.append(text)
        if len(parts) > MAX_CHUNKS:   # a text that never ends: dropped, not gathered for ever
            self._parts.pop(key, None)
            return None
        if len(text) < STATUSTEXT_LEN:
            self._parts.pop(key, None)
            return "".join(parts)
        self._parts[key] = parts
        if len(self._parts) > MAX_OPEN_TEXTS:   # a sender that never finishes its texts
            self._parts.pop(next(iter(self._parts)))
        return None


def finite(value: Any, lo: float = -math.inf, hi: float = math.inf) -> float | None:
    """`value` as a float when it is a finite number within [lo, hi], else None (a missing reading)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    v = float(value)
    return v if math.isfinite(v) and lo <= v <= hi else None


def text_of(field) -> str:
    """A STATUSTEXT text field as str (pymavlink gives str or bytes), cut at the first NUL."""
    if isinstance(field, (bytes, bytearray)):
        field = bytes(field).decode("utf-8", errors="replace")
    return str(field).split("\x00", 1)[0]
