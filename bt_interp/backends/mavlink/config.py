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
    drop_weight: {relay: 1}     # or {servo: 9, pwm: 1900}, or none (the vehicle has none)
    payload: {relay: 0}         # or a servo, or none
    leak: any                   # statustext ("Leak Detected") | sys_status (water sensor bit) | any
    depth: scaled_pressure2     # the pressure sensor ArduSub uses (or scaled_pressure, scaled_pressure3)
    ground_pressure: auto       # hPa at the surface; auto: the vehicle's BARO<n>_GND_PRESS
    battery: any                # sys_status | battery_status | any
    motion: guided              # guided: depth and hold by GUIDED position targets too (no mode
                                #   changes between them); modes: ALT_HOLD for depth, POSHOLD for hold
    params: {FS_LEAK_ENABLE: 2} # set with PARAM_SET and read back at connection (else exit 2)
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
    ready_timeout: 60.0         # wall s to wait until status, depth and position have been heard
    command_budget: 10.0        # wall s a command may stay IN_PROGRESS before it fails
    mission: {target_depth: 10} # mission parameters (override the scenario's)
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ...core.errors import Diagnostic, LoadError, did_you_mean
from ...formats.yamlloc import Locator, compose, path_text, read_text

DEFAULTS: dict[str, Any] = {
    "target_system": 1, "target_component": 1, "system_id": 255, "component_id": 190,
    "drop_weight": {"relay": 1}, "payload": {"relay": 0},
    "leak": "any", "depth": "scaled_pressure2", "altitude": "any", "origin": None,
    "ground_pressure": "auto", "battery": "any", "motion": "modes", "params": {},
    "ready_timeout": 60.0, "command_budget": 10.0,
    "compass_calibration": "mag_cal", "auto_arm": True, "request_streams": True, "surface_depth": 0.5,
    "stale_after": 2.0, "link_timeout": 3.0, "command_timeout": 1.0, "command_retries": 2,
    "connect_timeout": 10.0, "mission": {},
}
#: depth sources: the pressure sensors ArduSub reports (SCALED_PRESSURE2 is a BlueROV2's Bar30 and
#: SITL's external barometer).  GLOBAL_POSITION_INT relative_alt and VFR_HUD alt are not depths:
#: they depend on the home altitude (+583.8 m at the surface with ArduPilot's default home)
DEPTH_SOURCES = {"scaled_pressure": 1, "scaled_pressure2": 2, "scaled_pressure3": 3}
CHOICES = {"leak": ("statustext", "sys_status", "any"), "depth": tuple(DEPTH_SOURCES),
           "battery": ("sys_status", "battery_status", "any"), "motion": ("guided", "modes"),
           "altitude": ("distance_sensor", "rangefinder", "any"),
           "compass_calibration": ("mag_cal", "skip")}
IDS = ("target_system", "target_component", "system_id", "component_id")
POSITIVE = ("surface_depth", "stale_after", "link_timeout", "command_timeout", "connect_timeout", "ready_timeout",
            "command_budget")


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
    drop_weight: Actuator | None = field(default_factory=lambda: Actuator(relay=1))
    payload: Actuator | None = field(default_factory=lambda: Actuator(relay=0))
    leak: str = "any"
    depth: str = "scaled_pressure2"
    ground_pressure: float | None = None   # hPa; None: read BARO<n>_GND_PRESS from the vehicle
    battery: str = "any"
    motion: str = "modes"
    params: dict = field(default_factory=dict)
    ready_timeout: float = 60.0
    command_budget: float = 10.0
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


#: the shipped vehicle configurations (``--vehicle-config NAME``), one YAML file each
VEHICLES_DIR = Path(__file__).resolve().parent / "vehicles"


def shipped_vehicle_configs() -> list[str]:
    """The names ``--vehicle-config`` takes besides a path (``ardusub-sitl``, ``bluerov2-blueos``)."""
    return sorted(p.stem for p in VEHICLES_DIR.glob("*.yaml"))


def resolve_vehicle_config(name_or_path: str | Path) -> Path:
    """A shipped name (``ardusub-sitl``) or the path of a mapping file; a LoadError otherwise."""
    p = Path(name_or_path)
    if p.is_file():
        return p
    s = str(name_or_path)
    if "/" not in s and "\\" not in s and p.suffix not in (".yaml", ".yml"):
        candidate = VEHICLES_DIR / f"{s}.yaml"
        if candidate.is_file():
            return candidate
        names = shipped_vehicle_configs()
        raise LoadError(f"unknown vehicle config '{s}'", code="bad-vehicle-config",
                        hint=did_you_mean(s, names) or "shipped: " + ", ".join(names) + ", or a path")
    raise LoadError(f"vehicle config '{s}' not found", hint="give the path of a YAML mapping file or a shipped "
                    "name (" + ", ".join(shipped_vehicle_configs()) + "; see docs/mavlink.md)",
                    code="bad-vehicle-config")


def load_vehicle_config(path: str | Path | None) -> VehicleConfig:
    """The mapping file at `path`, or a shipped one by name (None: the defaults).  Errors are
    located LoadErrors."""
    if path is None:
        return from_dict({})
    p = resolve_vehicle_config(path)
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
        if act is not False:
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
    gp = merged["ground_pressure"]
    if gp != "auto":
        if isinstance(gp, bool) or not isinstance(gp, (int, float)) or not 300.0 <= gp <= 1200.0:
            bad(("ground_pressure",), f"ground_pressure must be auto or hPa (300-1200), not {gp!r}")
        else:
            cfg.ground_pressure = float(gp)
    params = merged["params"]
    if not isinstance(params, dict):
        bad(("params",), "params must be a mapping of ArduSub parameter names to numbers",
            hint="e.g. params: {FS_LEAK_ENABLE: 2}")
    else:
        for k, v in params.items():
            if not isinstance(k, str) or not k or len(k) > 16 or not all(c.isupper() or c.isdigit() or c == "_"
                                                                        for c in k):
                bad(("params", k), f"bad parameter name {k!r} (ArduPilot names: up to 16 of A-Z 0-9 _)", key=str(k))
            elif isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                bad(("params", k), f"params.{k} must be a finite number, not {v!r}")
            else:
                cfg.params[k] = float(v)
    if not isinstance(merged["mission"], dict):
        bad(("mission",), "mission must be a mapping of mission parameters (target_depth:, waypoints:, ...)")
    else:
        cfg.mission = dict(merged["mission"])
    if diags:
        raise LoadError(diags)
    return cfg


def _actuator(spec: Any, jp: tuple, bad) -> Actuator | None | bool:
    """The actuator, None when the vehicle has none (``none``), False when `spec` is bad."""
    keys = ("relay", "servo", "pwm", "off_pwm")
    if spec is None or spec == "none":
        return None
    if not isinstance(spec, dict) or not spec:
        bad(jp, f"{path_text(jp)} must be {{relay: N}}, {{servo: N, pwm: PWM}} or none")
        return False
    unknown = [k for k in spec if k not in keys]
    for k in unknown:
        bad(jp + (k,), f"unknown key '{k}' in {path_text(jp)}", hint=did_you_mean(str(k), keys), key=k)
    if ("relay" in spec) == ("servo" in spec):
        bad(jp, f"{path_text(jp)} needs exactly one of relay: or servo:")
        return False
    out = Actuator()
    for k in keys:
        if k in spec:
            v = spec[k]
            limit = (0, 255) if k in ("relay", "servo") else (800, 2200)
            if isinstance(v, bool) or not isinstance(v, int) or not limit[0] <= v <= limit[1]:
                bad(jp + (k,), f"{path_text(jp + (k,))} must be an integer {limit[0]}-{limit[1]}, not {v!r}")
                return False
            setattr(out, k, v)
    return False if unknown else out


__all__ = ["VehicleConfig", "Actuator", "load_vehicle_config", "from_dict", "DEFAULTS", "shipped_vehicle_configs",
           "resolve_vehicle_config"]
