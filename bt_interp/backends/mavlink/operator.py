"""``btrun send``: an operator message to a running ``btrun --backend mavlink``, sent the way a
ground station would, on another link of the vehicle.

The message is a STATUSTEXT whose text is ``BT `` and compact JSON (`protocol.encode_operator`;
MAVLink 2 chunks when it is longer than 50 characters).  A STATUSTEXT has no target: ArduSub
forwards it from the link it came in on to every other link (checked on ArduSub SITL 4.7: a
STATUSTEXT, NAMED_VALUE_*, DEBUG, TUNNEL or COMMAND_LONG sent on SERIAL1 by system 254 reaches
a client on SERIAL0 with system 254 as its source), so the running ``btrun`` hears it whatever
link it is on.  The backend takes operator texts from any system; only the vehicle's own texts
are reports (a ground station cannot fake a leak).
"""

from __future__ import annotations

import json
import math
import time
from typing import Any

from ...core.errors import LoadError
from .protocol import MAV_AUTOPILOT_INVALID, MAV_SEVERITY_INFO, MAV_STATE_ACTIVE, MAV_TYPE_GCS, MAX_COORDINATE, \
    MAX_WAYPOINTS, chunks, dialect, encode_operator
from .transport import open_transport, wait_readable

#: the kinds `btrun send` sends (those the shipped plugins understand)
SEND_KINDS = ("go", "continue", "surface", "abort", "waypoints")
CHANNELS = ("wifi", "acoustic")
#: the longest --data
MAX_DATA = 16384
#: wall s `btrun send` waits for the vehicle's HEARTBEAT
HEARTBEAT_WAIT = 10.0


def operator_message(kind: str, data: str | None) -> Any:
    """The `Message` for `btrun send KIND --data JSON`; a LoadError (exit 2) for bad input.

    `data` is a JSON object: ``{"waypoints": [[north, east], ...]}`` for ``waypoints`` (required
    there), and optionally ``"channel"`` (wifi | acoustic, default wifi) and ``"data"`` (an object
    handed to the tree with the message)."""
    from ..base import Message
    if kind not in SEND_KINDS:
        raise LoadError(f"unknown operator message '{kind}'", hint="one of " + ", ".join(SEND_KINDS),
                        code="bad-message")
    fields: Any = {}
    if data is not None:
        if len(data) > MAX_DATA:
            raise LoadError("--data is longer than 16 KiB", code="bad-message")
        try:
            fields = json.loads(data, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))
        except (ValueError, RecursionError) as exc:
            raise LoadError(f"--data is not JSON: {str(exc)[:200]}",
                            hint='e.g. --data \'{"waypoints": [[40, -20], [60, -20]]}\'', code="bad-message") from None
        if not isinstance(fields, dict):
            raise LoadError("--data must be a JSON object", hint='e.g. --data \'{"channel": "acoustic"}\'',
                            code="bad-message")
    unknown = sorted(set(fields) - {"waypoints", "channel", "data"})
    if unknown:
        raise LoadError(f"unknown key(s) in --data: {', '.join(unknown)}", hint="keys: waypoints, channel, data",
                        code="bad-message")
    channel = fields.get("channel", "wifi")
    if channel not in CHANNELS:
        raise LoadError(f"channel must be one of {', '.join(CHANNELS)}, not {channel!r}", code="bad-message")
    wps = fields.get("waypoints")
    waypoints: tuple[tuple[float, float], ...] = ()
    if kind == "waypoints" and not wps:
        raise LoadError("'waypoints' needs --data '{\"waypoints\": [[north, east], ...]}'", code="bad-message")
    if wps is not None:
        if kind != "waypoints":
            raise LoadError(f"'{kind}' takes no waypoints", code="bad-message")
        ok = isinstance(wps, list) and 0 < len(wps) <= MAX_WAYPOINTS and all(
            isinstance(w, list) and len(w) == 2 and all(isinstance(c, (int, float)) and not isinstance(c, bool)
                                                         and math.isfinite(c) and abs(c) < MAX_COORDINATE for c in w)
            for w in wps)
        if not ok:
            raise LoadError("waypoints must be a list of 1-200 [north, east] pairs of finite numbers (metres)",
                            code="bad-message")
        waypoints = tuple((float(w[0]), float(w[1])) for w in wps)
    extra = fields.get("data", {})
    if not isinstance(extra, dict):
        raise LoadError("data must be a JSON object", code="bad-message")
    return Message(kind=kind, time_sent=0.0, time_received=0.0, channel=channel, waypoints=waypoints, data=extra)


def send_operator(message: Any, connect: str, *, target_system: int = 1, system_id: int = 254,
                  component_id: int = 190, timeout: float = HEARTBEAT_WAIT) -> int:
    """Wait (at most `timeout` wall s) for the vehicle's HEARTBEAT on `connect`, then send
    `message` as a ground station's STATUSTEXT(s); the number of STATUSTEXTs sent.  A LoadError
    when the vehicle is not heard."""
    d = dialect()
    transport = open_transport(connect, source_system=system_id, source_component=component_id)
    try:
        mav = d.MAVLink(transport, srcSystem=system_id, srcComponent=component_id)
        mav.robust_parsing = True
        end = time.monotonic() + timeout
        heard = False
        next_beat = 0.0
        while not heard:
            now = time.monotonic()
            if now >= end:
                raise LoadError(f"no HEARTBEAT from system {target_system} on {connect} within {timeout:g} s",
                                hint="is the vehicle's other link there? (ArduSub SITL: the second port, "
                                     "run-sitl.sh's PORT+2)", code="no-connection")
            if now >= next_beat:   # say who we are: a ground station
                mav.send(d.MAVLink_heartbeat_message(MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, 0, 0, MAV_STATE_ACTIVE, 3))
                next_beat = now + 1.0
            wait_readable(transport, 0.05)
            try:
                data = transport.recv()
            except OSError:
                data = b""
            if not data:
                continue
            try:
                msgs = mav.parse_buffer(data) or []
            except Exception:  # noqa: BLE001 - garbage on the link: keep listening
                msgs = []
            heard = any(m.get_type() == "HEARTBEAT" and m.get_srcSystem() == target_system
                        and getattr(m, "type", MAV_TYPE_GCS) != MAV_TYPE_GCS for m in msgs)
        text = encode_operator(message, None)
        parts = chunks(text)
        text_id = (int(time.monotonic() * 1000) % 65535) + 1 if len(parts) > 1 else 0
        for seq, part in enumerate(parts):
            mav.send(d.MAVLink_statustext_message(MAV_SEVERITY_INFO, part.encode("utf-8"), text_id, seq))
        time.sleep(0.2)   # let the bytes leave before the socket closes
        return len(parts)
    finally:
        transport.close()


__all__ = ["operator_message", "send_operator", "SEND_KINDS"]
