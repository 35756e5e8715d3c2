"""Groot2's wire protocol (BT.CPP 4.x `groot2_protocol.h`), pure data: no sockets here.

Every request is a ZMQ multipart message whose first part is a 6-byte header: protocol (uint8,
2), request type (one ASCII character), a request id (uint32, little-endian). A reply echoes the
header (protocol set to 2) followed by the tree's 16-byte UUID, then its payload parts; an error
reply is the two parts `"error"`, message.
"""

from __future__ import annotations

import json
import os
import struct

from ..core.status import Status

PROTOCOL_ID = 2
HEADER_SIZE = 6

FULLTREE = ord("T")
STATUS = ord("S")
BLACKBOARD = ord("B")
HOOK_INSERT = ord("I")
HOOK_REMOVE = ord("R")
BREAKPOINT_REACHED = ord("N")
BREAKPOINT_UNLOCK = ord("U")
HOOKS_DUMP = ord("D")
REMOVE_ALL_HOOKS = ord("A")
DISABLE_ALL_HOOKS = ord("X")
TOGGLE_RECORDING = ord("r")
GET_TRANSITIONS = ord("t")

#: BT.CPP's NodeStatus numbers
STATUS_CODE = {Status.IDLE: 0, Status.RUNNING: 1, Status.SUCCESS: 2, Status.FAILURE: 3, Status.SKIPPED: 4}
CODE_STATUS = {v: k for k, v in STATUS_CODE.items()}

_HEADER = struct.Struct("<BBI")


def request_header(kind: int, request_id: int) -> bytes:
    return _HEADER.pack(PROTOCOL_ID, kind, request_id & 0xFFFFFFFF)


def parse_request_header(data: bytes) -> tuple[int, int, int]:
    """(protocol, type, id) of a 6-byte header."""
    return _HEADER.unpack(data)


def reply_header(kind: int, request_id: int, uuid: bytes) -> bytes:
    return request_header(kind, request_id) + uuid


def random_uuid() -> bytes:
    """16 random bytes with the version-4 and variant bits set, as BT.CPP's CreateRandomUUID."""
    b = bytearray(os.urandom(16))
    b[8] = (b[8] & 0xBF) | 0x80
    b[6] = (b[6] & 0x4F) | 0x40
    return bytes(b)


def status_byte(old: Status, new: Status) -> int:
    """The STATUS buffer's byte for a change: the status, or 10 + previous when back to IDLE."""
    if new is Status.IDLE:
        return 10 + STATUS_CODE[old]
    return STATUS_CODE[new]


#: a transition's bytes: a 6-byte timestamp (µs), the UID (uint16), the status (uint8), little-endian
TRANSITION_SIZE = 9
#: the UID and status code after a transition's timestamp
pack_transition_tail = struct.Struct("<HB").pack


def pack_time(usec: int) -> bytes:
    """A transition's 6-byte timestamp."""
    return (usec & 0xFFFFFFFFFFFF).to_bytes(6, "little")


def pack_transition(usec: int, uid: int, status: Status) -> bytes:
    """One transition's `TRANSITION_SIZE` bytes."""
    return pack_time(usec) + pack_transition_tail(uid, STATUS_CODE[status])


def unpack_transitions(data: bytes) -> list[tuple[int, int, int]]:
    """[(usec, uid, status code)] of a GET_TRANSITIONS payload or a .btlog body."""
    out = []
    for i in range(0, len(data) - len(data) % 9, 9):
        out.append((int.from_bytes(data[i:i + 6], "little"), data[i + 6] | (data[i + 7] << 8), data[i + 8]))
    return out


def hook_json(hook) -> dict:
    """A hook as BT.CPP's `to_json` writes it."""
    return {"enabled": hook.enabled, "uid": hook.uid, "mode": hook.mode, "once": hook.once,
            "desired_status": hook.desired.value, "position": hook.position}


def dumps(obj) -> str:
    """JSON as nlohmann's `dump()`: keys sorted, no spaces."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"))


__all__ = ["PROTOCOL_ID", "HEADER_SIZE", "STATUS_CODE", "CODE_STATUS", "request_header", "parse_request_header",
           "reply_header", "random_uuid", "status_byte", "pack_transition", "unpack_transitions", "hook_json",
           "dumps"]
