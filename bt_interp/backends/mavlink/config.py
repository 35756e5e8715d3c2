"""The vehicle mapping file (``--vehicle-config FILE``): what is specific to one vehicle.

ArduSub has no notion of a drop weight, a science payload or an operator "go"; this file
says which relay or servo does what, where depth, altitude and the leak come from, the
origin of the local frame, the ids on the link and the timing of the backend.  Every key
is optional; `DEFAULTS` match the simulator served by ``btrun serve-sim`` (which reads the
same file, so both sides agree on the relays).

    target_system: 1            # the vehicle's SYSID_THISMAV
    target_component: 1
    system_id: 255              # ours: ArduSub's SYSID_MYGCS (its GCS failsafe watches it)
    component_id: 190
    drop_weight: {relay: 1}     # or {servo: 9, pwm: 1900}
    payload: {relay: 0}
    leak: any                   # statustext ("Leak Detected") | sys_status (water sensor bit) | any
    depth: global_position_int  # or vfr_hud
    altitude: any               # distance_sensor (orientation 25) | rangefinder | any
    origin: {lat: 47.0, lon: 8.0}   # then x/y come from GLOBAL_POSITION_INT; else LOCAL_POSITION_NED
    compass_calibration: mag_cal    # MAV_CMD_DO_START_MAG_CAL; "skip": report it calibrated
    auto_arm: true              # arm when the tree first commands motion
    request_streams: true       # ask for the telemetry with MAV_CMD_SET_MESSAGE_INTERVAL
    surface_depth: 0.5          # m: at_surface below this depth
    stale_after: 2.0            # vehicle-time s a telemetry value stays valid
    link_timeout: 3.0           # wall s without any message from the vehicle: link lost
    command_timeout: 1.0        # wall s to wait for a COMMAND_ACK, per attempt
    command_retries: 2          # resends after the first attempt
    connect_timeout: 10.0       # wall s to wait for the vehicle's first HEARTBEAT
    mission: {target_depth: 10} # mission parameters (override the scenario's)
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ...errors import Diagnostic, LoadError, did_you_mean
from ...yamlloc import Locator, compose, path_text, read_text

DEFAULTS: dict[str, Any] = {
    "target_system": 1, "target_component": 1, "system_id": 255, "component_id": 190,
    "drop_weight": {"relay": 1}, "payload": {"relay": 0},
    "leak": "any", "depth": "global_position_int", "altitude": "any", "origin": None,
    "compass_calibration": "mag_cal", "auto_arm": True, "request_streams": True, "surface_depth": 0.5,
    "stale_after": 2.0, "link_timeout": 3.0, "command_timeout": 1.0, "command_retries": 2,
    "connect_timeout": 10.0, "mission": {},
}
CHOICES = {"leak": ("statustext", "sys_status", "any"), "depth": ("global_position_int", "vfr_hud"),
           "altitude": ("distance_sensor", "rangefinder", "any"),
           "compass_calibration": ("mag_cal", "skip")}
IDS = ("target_system", "target_component", "system_id", "component_id")
POSITIVE = ("surface_depth", "stale_after", "link_timeout", "command_timeout", "connect_timeout")


@dataclass
class Actuator:
    """A relay (DO_SET_RELAY: instance, on/off) or a servo (DO_SET_SERVO: instance, PWM)."""

    relay: int | None = None
    servo: int | None = None
    pwm: int = 1900       # servo PWM for "on" (drop / payload on)
    off_pwm: int = 1100   # servo PWM for "off"


@dataclass
class VehicleConfig:
    target_system: int = 1
    target_component: int = 1
    system_id: int = 255
    component_id: int = 190
    drop_weight: Actuator = field(default_factory=lambda: Actuator(relay=1))
    payload: Actuator = field(default_factory=lambda: Actuator(relay=0))
    leak: str = "any"
    depth: str = "global_position_int"
    altitude: str = "any"
    origin: tuple[float, float] | None = None
    compass_calibration: str = "mag_cal"
    auto_arm: bool = True
    request_streams: bool = True
    surface_depth: float = 0.5
    stale_after: float = 2.0
    link_timeout: float = 3.0
    command_timeout: float = 1.0
    command_retries: int = 2
    connect_timeout: float = 10.0
    mission: dict = field(default_factory=dict)
    source: str | None = None


def load_vehicle_config(path: str | Path | None) -> VehicleConfig:
    """The mapping file at `path` (None: the defaults).  Errors are located LoadErrors."""
    if path is None:
        return from_dict({})
    p = Path(path)
    if not p.is_file():
        raise LoadError(f"vehicle config '{path}' not found", hint="give the path of a YAML mapping file "
                        "(see docs/mavlink.md)", code="bad-vehicle-config")
    text = read_text(p, "vehicle config")
    data, nodes = compose(text, p)
    return from_dict(data if data is not None else {}, Locator(nodes, p), source=str(p))


def from_dict(data: Any, locate: Locator | None = None, source: str | None = None) -> VehicleConfig:
    """A `VehicleConfig` from parsed YAML, every problem reported at once."""
    diags: list[Diagnostic] = []

    def bad(jp: tuple, msg: str, hint: str | None = None, key: str | None = None) -> None:
        loc = locate(jp, key) if locate is not None else None
        diags.append(Diagnostic(msg, loc, hint=hint, code="bad-vehicle-config"))

    if not isinstance(data, dict):
        bad((), "a vehicle config must be a mapping (target_system:, drop_weight:, ...)")
        raise LoadError(diags)
    merged = copy.deepcopy(DEFAULTS)
    for key, value in data.items():
        if key not in DEFAULTS:
            bad((key,), f"unknown key '{key}' in the vehicle config",
                hint=did_you_mean(str(key), DEFAULTS) or "see docs/mavlink.md for the keys", key=key)
            continue
        merged[key] = value
    cfg = VehicleConfig(source=source)
    for key in IDS:
        v = merged[key]
        if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= 255:
            bad((key,), f"{key} must be an integer 0-255, not {v!r}")
        else:
            setattr(cfg, key, v)
    for key, choices in CHOICES.items():
        v = merged[key]
        if v not in choices:
            bad((key,), f"{key} must be one of {', '.join(choices)}, not {v!r}",
                hint=did_you_mean(str(v), choices))
        else:
            setattr(cfg, key, v)
    for key in POSITIVE:
        v = merged[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or v <= 0:
            bad((key,), f"{key} must be a positive number (seconds or metres), not {v!r}")
        else:
            setattr(cfg, key, float(v))
    v = merged["command_retries"]
    if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= 20:
        bad(("command_retries",), f"command_retries must be an integer 0-20, not {v!r}")
    else:
        cfg.command_retries = v
    for key in ("auto_arm", "request_streams"):
        if not isinstance(merged[key], bool):
            bad((key,), f"{key} must be true or false, not {merged[key]!r}")
        else:
            setattr(cfg, key, merged[key])
    for key in ("drop_weight", "payload"):
        act = _actuator(merged[key], (key,), bad)
        if act is not None:
            setattr(cfg, key, act)
    origin = merged["origin"]
    if origin is not None:
        if (not isinstance(origin, dict) or set(origin) != {"lat", "lon"}
                or not all(isinstance(origin[k], (int, float)) and not isinstance(origin[k], bool)
                           for k in ("lat", "lon"))
                or not (-90 <= origin["lat"] <= 90 and -180 <= origin["lon"] <= 180)):
            bad(("origin",), "origin must be {lat: DEGREES, lon: DEGREES}", hint="e.g. origin: {lat: 47.37, lon: 8.54}")
        else:
            cfg.origin = (float(origin["lat"]), float(origin["lon"]))
    if not isinstance(merged["mission"], dict):
        bad(("mission",), "mission must be a mapping of mission parameters (target_depth:, waypoints:, ...)")
    else:
        cfg.mission = dict(merged["mission"])
    if diags:
        raise LoadError(diags)
    return cfg


def _actuator(spec: Any, jp: tuple, bad) -> Actuator | None:
    keys = ("relay", "servo", "pwm", "off_pwm")
    if not isinstance(spec, dict) or not spec:
        bad(jp, f"{path_text(jp)} must be {{relay: N}} or {{servo: N, pwm: PWM}}")
        return None
    unknown = [k for k in spec if k not in keys]
    for k in unknown:
        bad(jp + (k,), f"unknown key '{k}' in {path_text(jp)}", hint=did_you_mean(str(k), keys), key=k)
    if ("relay" in spec) == ("servo" in spec):
        bad(jp, f"{path_text(jp)} needs exactly one of relay: or servo:")
        return None
    out = Actuator()
    for k in keys:
        if k in spec:
            v = spec[k]
            limit = (0, 255) if k in ("relay", "servo") else (800, 2200)
            if isinstance(v, bool) or not isinstance(v, int) or not limit[0] <= v <= limit[1]:
                bad(jp + (k,), f"{path_text(jp + (k,))} must be an integer {limit[0]}-{limit[1]}, not {v!r}")
                return None
            setattr(out, k, v)
    return None if unknown else out


__all__ = ["VehicleConfig", "Actuator", "load_vehicle_config", "from_dict", "DEFAULTS"]
