"""The paper's AUV conditions and actions (Sprague et al. 2018, Fig. "sbt"), against `Vehicle` only.

Each leaf is a small function: conditions answer at once, long actions are generators
that `yield` while running and clean up in `finally` (a halt is `generator.close()`).
Loading this module changes nothing; `register(registry)` registers every node.  Installed, it is
the `auv` entry point of group `bt_interp.plugins` (module `bt_interp.plugins.auv`), loaded by
default.  A copy made by `btrun examples` replaces the installed one wherever it is named: `btrun
trees/auv_mission.xml --sim --plugin plugins/auv.py`, or the copied folder's `btrun.toml`
(`plugins = ["plugins/auv.py"]`), which `btrun run`, `validate` and `campaign` read there; btrun
says so once ("note: plugin plugins/auv.py replaces the installed plugin 'auv'").

Where the numbers come from
    Mission parameters are input ports whose defaults point at the blackboard entries
    the runner seeds from the scenario (`max_depth="{max_depth}"`, `stand_off="{stand_off}"`,
    `tolerance="{waypoint_tolerance}"` ...), so a tree can override any of them.  The
    vertical reference is read from the blackboard: `target_altitude` when set (terrain
    following), else `target_depth`.  Tuning knobs that are not mission parameters
    (`margin`, `clearance`) are ports with a default, set explicitly in the shipped trees.

Mission state (on the root blackboard, `@key`, so every SubTree shares it and traces show it)
    mission_aborted     latched True by SetMissionAbort; never cleared by a plugin (`AuvMission`,
                        the mission hook, ends an aborted run once the vehicle has stayed at
                        the surface)
    abort_time          simulated time of the abort
    go_received, continue_received    latched when WaitForGo / WaitForContinue take the message
    surface_commanded   latched when a surface command is served: the mission is then complete
    waypoints           the current survey plan (seeded from the scenario, replaced by updates)
    waypoint_index      index of the target waypoint in `waypoints`
    waypoints_visited   how many waypoints the vehicle has reached
    waypoint_updates    how many plan updates were applied
    detour              the point AvoidObstacles steers to, None when not avoiding
    motion_owner        path of the node that gave the last motion command
    bottom_lock_lost_at simulated time the altimeter lost bottom lock while submerged (None: it has one)
    bottom_lock_seen    the altimeter has had bottom lock in this dive (reset at the surface)

Sensor health (a missing or stale reading is `None` on the `Vehicle`, and unsafe for the checks
that need it).  Parameters, read from the blackboard (seeded from the scenario's mission block,
or set with SetBlackboard), with these defaults when a backend does not give them:
    bottom_lock_required   auto (default): a submerged vehicle must keep the altimeter's bottom
                           lock when it flies at constant altitude, or at constant depth once
                           this dive has had the lock (so water deeper than the altimeter's
                           range aborts nothing); true: always; false: never
    bottom_lock_grace      180 s: how long a submerged vehicle may be without bottom lock
                           (holding or climbing to `safe_depth`) before AltitudeOkay fails: abort
    safe_depth             5 m: ClimbToSafeDepth's depth while the lock is lost (a shallower
                           vehicle holds its depth)

Why `motion_owner`: a reactive parent ticks the new running child *before* it halts the
old one (BT.CPP's order), so a halted action that blindly called `vehicle.hold()` would
overwrite the set-point its successor has just given.  A halted motion action holds the
vehicle only when it still owns the motion.
"""

from __future__ import annotations

import math
import os

from bt_interp.backends.base import capabilities_of, wrap_angle
from bt_interp.core.mission import MissionHook, MissionState
from bt_interp.core.status import SUCCESS

# ---- blackboard keys (root entries) ---------------------------------------------------
ABORTED = "@mission_aborted"
ABORT_TIME = "@abort_time"
GO = "@go_received"
CONTINUE = "@continue_received"
SURFACE_COMMANDED = "@surface_commanded"
WAYPOINTS = "@waypoints"
INDEX = "@waypoint_index"
VISITED = "@waypoints_visited"
UPDATES = "@waypoint_updates"
DETOUR = "@detour"
OWNER = "@motion_owner"
LOCK_LOST_AT = "@bottom_lock_lost_at"
LOCK_SEEN = "@bottom_lock_seen"
DEADLINES = "@deadlines"
ABORT_REASON = "@abort_reason"
UNMONITORED = "@unmonitored"

#: sensor-health parameters (blackboard key: default when the backend does not seed it)
HEALTH_DEFAULTS = {"bottom_lock_required": "auto", "bottom_lock_grace": 180.0, "safe_depth": 5.0,
                   "drop_weight_limit": 10.0, "ship_radius": 25.0, "ship_clearance": 10.0,
                   "leave_ship_limit": 60.0, "ascent_limit": 300.0, "return_min_battery": 0.03,
                   "leg_time_factor": 2.0, "leg_time_margin": 180.0, "operator_wait_limit": 900.0,
                   "calibration_limit": 300.0}


# ---- helpers ---------------------------------------------------------------------------
# Every condition runs on every tick, so the helpers read each blackboard entry once per call,
# write an entry only when its value changes, and keep what is computed from the plan (the
# target waypoint, whether the plan is complete) until the next blackboard write: the tree's
# blackboards share one write counter, `Blackboard.version`, and a value computed while the
# counter stood at n stays right for as long as it stands at n.  (The plan is replaced, never
# changed in place: `_set_plan` writes a new list.)
def _command(bb, me: str, fn, *args, **kwargs) -> bool:
    """Give a motion command as the node whose path is `me` and record who gave it (the entry is
    written only when the owner changes); True when the vehicle reports that command failed
    (refused, or not acknowledged in time): the action then fails."""
    if bb.get(OWNER) != me:
        bb[OWNER] = me
    fn(*args, **kwargs)
    vehicle = getattr(fn, "__self__", None)
    return vehicle is not None and _failed(vehicle, fn.__name__)


def _reader(bb, key: str, default=None):
    """A function of no arguments reading `key` as `bb.get(key, default)` does: the blackboard's
    bound reader (`Blackboard.reader`: one lookup a read), or a plain mapping's `get`."""
    reader = getattr(bb, "reader", None)
    if reader is not None:
        return reader(key, default)
    return lambda: bb.get(key, default)


def _release(bb, me: str, vehicle) -> None:
    """A motion action (the node whose path is `me`) stopped without finishing: hold, unless
    another node has taken over."""
    if bb.get(OWNER) == me:
        bb[OWNER] = None
        vehicle.hold()


def _vertical(bb) -> tuple[str, float]:
    """('altitude', m) when the mission flies at constant altitude, else ('depth', m)."""
    alt = bb.get("target_altitude")
    if alt is not None:
        return "altitude", float(alt)
    depth = bb.get("target_depth")
    if depth is None:
        raise KeyError("the blackboard has neither 'target_depth' nor 'target_altitude' "
                       "(set one in the scenario's mission block or with SetBlackboard)")
    return "depth", float(depth)


def _at_vertical(vehicle, mode: str, target: float, tolerance: float) -> bool:
    now = vehicle.altitude if mode == "altitude" else vehicle.depth
    return now is not None and abs(now - target) <= tolerance


def _plan(bb) -> tuple[list, int]:
    return list(bb.get(WAYPOINTS) or ()), int(bb.get(INDEX, 0) or 0)


#: the last `_target` and `_complete` answers: (the tree's write counter, its value then, answer)
_TARGET: list = [None]
_COMPLETE: list = [None]


def _target(bb) -> tuple[float, float] | None:
    version = getattr(bb, "version", None)  # None: not a bt_interp Blackboard (a dict): no cache
    hit = _TARGET[0]
    if hit is not None and hit[0] is version and hit[1] == version[0]:
        return hit[2]
    wps, i = _plan(bb)
    t = None
    if i < len(wps):
        x, y = wps[i][0], wps[i][1]
        t = float(x), float(y)
    if version is not None:
        _TARGET[0] = (version, version[0], t)
    return t


def _complete(bb) -> bool:
    version = getattr(bb, "version", None)
    hit = _COMPLETE[0]
    if hit is not None and hit[0] is version and hit[1] == version[0]:
        return hit[2]
    if bb.get(SURFACE_COMMANDED, False):
        done = True
    else:
        wps, i = _plan(bb)
        done = i >= len(wps)
    if version is not None:
        _COMPLETE[0] = (version, version[0], done)
    return done


def _set_plan(bb, waypoints) -> None:
    bb[WAYPOINTS] = [tuple(float(c) for c in w) for w in waypoints]
    bb[INDEX] = 0
    bb[UPDATES] = int(bb.get(UPDATES, 0) or 0) + 1


# =========================================================================================
# Safety
# =========================================================================================
def mission_not_aborted(blackboard) -> bool:
    """The mission abort has not been set (it is latched: once set, this stays False)."""
    return not blackboard.get(ABORTED, False)


def no_abort_command(vehicle) -> bool:
    """No operator abort is waiting (SetMissionAbort takes it off the queue and latches the abort)."""
    return not vehicle.has_message("abort")


def _unmonitored(vehicle, blackboard, check: str) -> bool:
    """True when the backend has no source for the reading `check` needs (its `capabilities`): the
    check then passes unmonitored, and its name joins `unmonitored` on the blackboard (the run's
    summary says so).  A reading the backend has but is missing now is not this: it fails the check."""
    caps = getattr(vehicle, "capabilities", None)
    if type(caps) is not frozenset:   # (a frozenset, as declared, is read as it is: 10 checks a tick)
        caps = capabilities_of(vehicle)
    if READINGS[check] in caps:
        return False
    if blackboard is not None:
        seen = blackboard.get(UNMONITORED) or ()
        if check not in seen:
            blackboard[UNMONITORED] = tuple(sorted((*seen, check)))
    return True


def able_to_ascend(vehicle, blackboard=None) -> bool:
    """The buoyancy and fins can make the vehicle rise (no reading: no)."""
    if _unmonitored(vehicle, blackboard, "AbleToAscend"):
        return True
    return bool(vehicle.can_ascend)


def able_to_descend(vehicle, blackboard=None) -> bool:
    """The buoyancy and fins can make the vehicle dive (no reading: no)."""
    if _unmonitored(vehicle, blackboard, "AbleToDescend"):
        return True
    return bool(vehicle.can_descend)


def actuator_operational(vehicle, blackboard=None) -> bool:
    """No fin/rudder actuator is stuck (no reading: not known to be free)."""
    if _unmonitored(vehicle, blackboard, "ActuatorOperational"):
        return True
    return bool(vehicle.actuator_ok)


def prop_operational(vehicle, blackboard=None) -> bool:
    """The propeller is not stuck (no reading: not known to turn)."""
    if _unmonitored(vehicle, blackboard, "PropOperational"):
        return True
    return bool(vehicle.prop_ok)


def no_leaks(vehicle, blackboard=None) -> bool:
    """No leak sensor reports water in the hull (no reading is not a dry hull)."""
    if _unmonitored(vehicle, blackboard, "NoLeaks"):
        return True
    leak = vehicle.leak
    return leak is not None and not leak


def depth_okay(vehicle, blackboard=None, max_depth: float = "{max_depth}") -> bool:
    """Not deeper than max_depth (m); a missing depth reading (stale telemetry, lost link) is not okay."""
    if _unmonitored(vehicle, blackboard, "DepthOkay"):
        return True
    depth = vehicle.depth
    return depth is not None and depth <= max_depth


def _param(bb, key: str):
    v = bb.get(key)
    return HEALTH_DEFAULTS[key] if v is None else v


def _lock_required(bb):
    """`bottom_lock_required`: true, false (a string from a file: false/0/no/off are false), or
    ``auto`` (the default): required when the mission flies at constant altitude (it needs the
    reading to fly), and on a constant-depth mission once the altimeter has had bottom lock in
    this dive (then losing it is a failure, not deep water: the seabed was in range)."""
    required = _param(bb, "bottom_lock_required")
    if isinstance(required, str):
        word = required.strip().lower()
        if word == "auto":
            return bb.get("target_altitude") is not None or bool(bb.get(LOCK_SEEN))
        required = word not in ("false", "0", "no", "off")
    return required


def _lock_lost(bb, clock, locked: bool, surfaced: bool = False) -> float | None:
    """Seconds the altimeter has been without bottom lock while submerged; None while it has a
    reading or is at the surface (`locked`: the caller read the vehicle once, it does not read it
    again here; `surfaced`: because it is at the surface), or when the mission does not require
    the lock.  Keeps the time the lock was lost on the blackboard (`bottom_lock_lost_at`), so every
    node sees the same loss, and whether this dive has had the lock (`bottom_lock_seen`)."""
    if locked:
        seen = not surfaced
        if bool(bb.get(LOCK_SEEN)) != seen:
            bb[LOCK_SEEN] = seen
    if locked or not _lock_required(bb):
        if bb.get(LOCK_LOST_AT) is not None:
            bb[LOCK_LOST_AT] = None
        return None
    now = clock.now() if clock is not None else 0.0
    lost = bb.get(LOCK_LOST_AT)
    if lost is None:
        bb[LOCK_LOST_AT] = lost = now
    return now - float(lost)


def altitude_okay(vehicle, blackboard, clock, min_altitude: float = "{min_altitude}") -> bool:
    """At least min_altitude (m) above the seabed (true at the surface).  Without a reading
    (no bottom lock, a failed altimeter) it fails once the lock has been lost for longer than
    `bottom_lock_grace` s (blackboard): a missing reading is not a safe one."""
    if vehicle.at_surface:
        _lock_lost(blackboard, clock, True, surfaced=True)
        return True
    alt = vehicle.altitude
    if alt is None:
        lost = _lock_lost(blackboard, clock, False)
        return lost is None or lost <= float(_param(blackboard, "bottom_lock_grace"))
    _lock_lost(blackboard, clock, True)
    return alt >= min_altitude


def bottom_lock_okay(vehicle, blackboard, clock) -> bool:
    """The altimeter has bottom lock (or the vehicle is at the surface, or the mission does not
    need the lock: `bottom_lock_required` false)."""
    if _unmonitored(vehicle, blackboard, "BottomLockOkay"):
        return True
    surfaced = bool(vehicle.at_surface)
    return _lock_lost(blackboard, clock, surfaced or vehicle.altitude is not None, surfaced) is None


def climb_to_safe_depth(vehicle, blackboard, node):
    """Without bottom lock: stop the track and climb to `safe_depth` (blackboard; a shallower
    vehicle holds its depth).  Never finishes: it runs until the lock is back (BottomLockOkay
    halts it) or the grace period ends (AltitudeOkay fails: the abort takes over)."""
    me = node.path  # once: a leaf builds its path on each read
    depth = vehicle.depth
    safe_depth = float(_param(blackboard, "safe_depth"))
    target = safe_depth if depth is None else min(float(depth), safe_depth)
    try:
        if _command(blackboard, me, vehicle.hold):
            return False
        while True:
            if _command(blackboard, me, vehicle.go_to_depth, target):
                return False
            yield
    finally:
        _release(blackboard, me, vehicle)


def battery_okay(vehicle, blackboard=None, min_battery: float = "{min_battery}") -> bool:
    """State of charge at least min_battery (a fraction); a missing reading is not okay."""
    if _unmonitored(vehicle, blackboard, "BatteryOkay"):
        return True
    battery = vehicle.battery
    return battery is not None and battery >= min_battery


def _budget(bb, clock, key: tuple, seconds: float, what: str) -> None:
    """Start the time budget `key` (`seconds` from now, for `what`) unless it is running: a halt and
    a restart of the same step (a climb without bottom lock, an obstacle, two steps taking turns)
    do not reset it.  TimeBudgetOkay fails once one has run out."""
    if clock is None:
        return
    budgets = bb.get(DEADLINES) or {}
    if key in budgets:
        return
    bb[DEADLINES] = {**budgets, key: (clock.now() + float(seconds), what)}


def _budget_done(bb, key: tuple) -> None:
    """The step with budget `key` has reached its goal: its budget ends."""
    budgets = bb.get(DEADLINES) or {}
    if key in budgets:
        bb[DEADLINES] = {k: v for k, v in budgets.items() if k != key}


def _leg_key(bb) -> tuple:
    return ("leg", int(bb.get(UPDATES, 0) or 0), int(bb.get(INDEX, 0) or 0))


def _leg_budget(bb, distance: float) -> float:
    """Seconds for `distance` m at the mission's speed: `leg_time_factor` x the time it takes, plus
    `leg_time_margin` (turns, dives, a climb or a detour on the way)."""
    speed = float(bb.get("speed") or 1.5)
    return (float(_param(bb, "leg_time_factor")) * distance / max(speed, 0.1)
            + float(_param(bb, "leg_time_margin")))


def time_budget_okay(blackboard, clock) -> bool:
    """Every running mission step is within its time budget (`deadlines`): a survey leg (distance
    and speed, scaled by `leg_time_factor`), the wait for the operator (`operator_wait_limit`), the
    transit, the dive, the calibration, the final ascent.  Once one runs out this fails: the abort
    surfaces under power and waits there (lost comms: surface and wait)."""
    budgets = blackboard.get(DEADLINES)
    if not budgets or clock is None:
        return True
    now = clock.now()
    leg = None
    for key, (until, _what) in budgets.items():
        if now <= until:
            continue
        if key[0] == "leg":
            leg = _leg_key(blackboard) if leg is None else leg
            if tuple(key) != leg:
                continue     # the leg it timed is no longer the target
        elif key[0] != "surface" and blackboard.get(CONTINUE, False):
            continue         # a preparation step's budget: the preparation is over
        return False
    return True


def expired_budget(blackboard, clock) -> str | None:
    """What the budget that ran out was for ("the survey leg", "the operator's continue"...), or None."""
    budgets = blackboard.get(DEADLINES) or {}
    for key, (until, what) in budgets.items():
        probe = {DEADLINES: {key: (until, what)}, INDEX: blackboard.get(INDEX), UPDATES: blackboard.get(UPDATES),
                 CONTINUE: blackboard.get(CONTINUE)}
        if not time_budget_okay(probe, clock):
            return what
    return None


def set_mission_abort(vehicle, blackboard, clock) -> bool:
    """Latch the mission abort on the blackboard (`mission_aborted` = true), take a queued
    operator abort off the queue, and record why (`abort_reason`)."""
    operator = vehicle.pop_message("abort") is not None
    if not blackboard.get(ABORTED, False):
        blackboard[ABORTED] = True
        blackboard[ABORT_TIME] = clock.now() if clock is not None else None
        failing = _failing_checks(vehicle, blackboard, clock)
        blackboard[ABORT_REASON] = "operator" if operator else (failing[0] if failing else "safety check")
    return True


def _failing_checks(vehicle, blackboard, clock) -> list[str]:
    """The health and envelope checks that fail now, in the safety module's order (ports at the
    mission's values)."""
    m = blackboard.get
    checks = (("AbleToAscend", lambda: able_to_ascend(vehicle, blackboard)),
              ("AbleToDescend", lambda: able_to_descend(vehicle, blackboard)),
              ("ActuatorOperational", lambda: actuator_operational(vehicle, blackboard)),
              ("PropOperational", lambda: prop_operational(vehicle, blackboard)),
              ("NoLeaks", lambda: no_leaks(vehicle, blackboard)),
              ("DepthOkay", lambda: m("max_depth") is None or depth_okay(vehicle, blackboard, float(m("max_depth")))),
              ("AltitudeOkay", lambda: m("min_altitude") is None
               or altitude_okay(vehicle, blackboard, clock, float(m("min_altitude")))),
              ("BatteryOkay", lambda: m("min_battery") is None
               or battery_okay(vehicle, blackboard, float(m("min_battery")))),
              ("TimeBudgetOkay", lambda: time_budget_okay(blackboard, clock)))
    return [name for name, ok in checks if not ok()]


#: the failed checks that call for the irreversible drop weight (DOMAIN.md §6, the paper's
#: "open ocean: drop a weight and surface"): a leak, the loss of depth control (buoyancy, fins,
#: propeller) and over depth.  The others (under altitude, a low battery, a time budget run out,
#: the operator's abort) are answered by a powered ascent.
WEIGHT_CHECKS = frozenset({"AbleToAscend", "AbleToDescend", "ActuatorOperational", "PropOperational", "NoLeaks",
                           "DepthOkay"})
#: the abort reasons after which the vehicle, at the surface, makes for the recovery point
RETURN_REASONS = frozenset({"BatteryOkay"})


def no_drop_weight_needed(vehicle, blackboard, clock) -> bool:
    """Neither the abort's reason (`abort_reason`) nor any check failing now calls for the drop
    weight (a leak, loss of depth control, over depth): a powered ascent will do."""
    if blackboard.get(ABORT_REASON) in WEIGHT_CHECKS:
        return False
    return not (set(_failing_checks(vehicle, blackboard, clock)) & WEIGHT_CHECKS)


def _recovery_aim(vehicle, blackboard) -> tuple[float, float]:
    """Where the recovery is: `stand_off` m from `recovery_point` (default: the ship), on the
    vehicle's side of it."""
    point = blackboard.get("recovery_point") or blackboard.get("ship") or (0.0, 0.0)
    px, py = float(point[0]), float(point[1])
    if vehicle.x is None or vehicle.y is None:
        return px, py
    bx, by = vehicle.x - px, vehicle.y - py
    n = math.hypot(bx, by)
    if n < 1e-6:
        return vehicle.x, vehicle.y
    r = float(blackboard.get("stand_off") or 50.0)
    return px + bx / n * r, py + by / n * r


def powered_ascent(vehicle, blackboard, node, clock):
    """To the surface under power, keeping the weight: after a low-battery abort on course for the
    recovery point, else straight up (loitering); done at the surface; fails after
    `ascent_limit` s (the abort then drops the weight)."""
    me = node.path  # once: a leaf builds its path on each read
    home = blackboard.get(ABORT_REASON) in RETURN_REASONS
    aim = _recovery_aim(vehicle, blackboard) if home else None
    start = clock.now() if clock is not None else None
    limit = float(_param(blackboard, "ascent_limit"))
    done = False
    try:
        while not vehicle.at_surface:
            if start is not None and clock.now() - start > limit:
                return False
            if aim is not None:
                failed = _command(blackboard, me, vehicle.go_to, aim[0], aim[1], depth=0.0)
            else:
                failed = _command(blackboard, me, vehicle.surface)
            if failed:
                return False
            yield
        done = True
        return True
    finally:
        if not done and not vehicle.at_surface:
            _release(blackboard, me, vehicle)


def return_to_recovery(vehicle, blackboard, node):
    """After a low-battery abort, at the surface: make for the recovery point (`recovery_point`,
    default the ship) until `stand_off` m from it, while the battery holds `return_min_battery`;
    done there.  After any other abort: done at once (stay where the abort surfaced)."""
    me = node.path  # once: a leaf builds its path on each read
    if blackboard.get(ABORT_REASON) not in RETURN_REASONS or vehicle.x is None or vehicle.y is None:
        return True
    point = blackboard.get("recovery_point") or blackboard.get("ship") or (0.0, 0.0)
    reach = float(blackboard.get("stand_off") or 50.0) + float(blackboard.get("waypoint_tolerance") or 1.5)
    reserve = float(_param(blackboard, "return_min_battery"))
    aim = _recovery_aim(vehicle, blackboard)
    done = False
    try:
        while vehicle.distance_to(float(point[0]), float(point[1])) > reach:
            battery = vehicle.battery
            if battery is None or battery < reserve or not _propelled(vehicle):
                break
            if _command(blackboard, me, vehicle.go_to, aim[0], aim[1], depth=0.0):
                break
            yield
        done = True
        return True
    finally:
        if not done:
            _release(blackboard, me, vehicle)


def _failed(vehicle, command: str) -> bool:
    """The vehicle reports its last `command` failed (refused, or not acknowledged in time)."""
    failure = getattr(vehicle, "command_failure", None)  # backends written before it existed
    return failure is not None and failure(command) is not None


def drop_weight(vehicle, blackboard, clock):
    """Release the drop weight; done once the vehicle reports it released.  Fails when the vehicle
    reports the release failed (refused), or has not released it within `drop_weight_limit` s
    (a stuck release): the abort then surfaces under power (EmergencySurface)."""
    start = clock.now() if clock is not None else None
    limit = float(_param(blackboard, "drop_weight_limit"))
    vehicle.drop_weight()
    while not vehicle.weight_dropped:
        yield
        if _failed(vehicle, "drop_weight"):
            return False
        if start is not None and not vehicle.link_ok:
            start = clock.now()          # the limit counts while the vehicle hears the command
        if start is not None and clock.now() - start > limit:
            return False
        vehicle.drop_weight()
    return True


def _away_from_ship(vehicle, blackboard, reach: float = 200.0) -> tuple[float, float] | None:
    """A point `reach` m from the vehicle, straight away from the ship (ahead when over it); None
    when the vehicle does not know where it is (a lost link)."""
    if vehicle.x is None or vehicle.y is None:
        return None
    ship = blackboard.get("ship") or (0.0, 0.0)
    sx, sy = float(ship[0]), float(ship[1])
    bx, by = vehicle.x - sx, vehicle.y - sy
    n = math.hypot(bx, by)
    if n < 1e-6:
        h = vehicle.heading or 0.0
        bx, by, n = math.cos(h), math.sin(h), 1.0
    return vehicle.x + bx / n * reach, vehicle.y + by / n * reach


def _propelled(vehicle) -> bool:
    """The vehicle can drive itself (propeller and fins answer, battery not flat)."""
    battery = vehicle.battery
    return bool(vehicle.prop_ok) and bool(vehicle.actuator_ok) and (battery is None or battery > 0.0)


def clear_of_ship(vehicle, blackboard) -> bool:
    """Surfacing here is clear of the ship: `ship_radius` + `ship_clearance` m from it, or already at
    the surface, or there is no propulsion to move away with (the ascent then comes first)."""
    if vehicle.at_surface or not _propelled(vehicle) or vehicle.x is None or vehicle.y is None:
        return True
    ship = blackboard.get("ship") or (0.0, 0.0)
    reach = float(_param(blackboard, "ship_radius")) + float(_param(blackboard, "ship_clearance"))
    return vehicle.distance_to(float(ship[0]), float(ship[1])) >= reach


def leave_ship(vehicle, blackboard, node, clock):
    """Drive straight away from the ship at the current depth until ClearOfShip holds; gives up
    (succeeds) after `leave_ship_limit` s: then the ascent matters more."""
    me = node.path  # once: a leaf builds its path on each read
    aim = _away_from_ship(vehicle, blackboard)
    start = clock.now() if clock is not None else None
    limit = float(_param(blackboard, "leave_ship_limit"))
    depth = vehicle.depth
    done = False
    try:
        while aim is not None and not clear_of_ship(vehicle, blackboard):
            if start is not None and clock.now() - start > limit:
                break
            if _command(blackboard, me, vehicle.go_to, aim[0], aim[1], **({} if depth is None else {"depth": depth})):
                break
            yield
        done = True
        return True
    finally:
        if not done:
            _release(blackboard, me, vehicle)


def emergency_surface(vehicle, blackboard, node):
    """The last resort of the abort (SMaRC SAM's A_EmergencySurfaceByForce): drive to the surface
    under power, on a straight course away from the ship; done at the surface.  Never gives up."""
    me = node.path  # once: a leaf builds its path on each read
    aim = _away_from_ship(vehicle, blackboard)
    done = False
    try:
        while not vehicle.at_surface:
            if aim is None:
                _command(blackboard, me, vehicle.surface)
            else:
                _command(blackboard, me, vehicle.go_to, aim[0], aim[1], depth=0.0)
            yield
        done = True
        return True
    finally:
        if not done:
            _release(blackboard, me, vehicle)


def go_to_surface(vehicle, blackboard, node, clock=None):
    """Rise to the surface; done at the surface.  A queued operator surface command is
    served by this (the mission is then complete: `surface_commanded`).  Within `ascent_limit` s:
    after the abort it fails then (the abort surfaces by force); otherwise that is its time
    budget (TimeBudgetOkay)."""
    me = node.path  # once: a leaf builds its path on each read
    if vehicle.has_message("surface"):
        vehicle.pop_message("surface")
        blackboard[SURFACE_COMMANDED] = True
    limit = float(_param(blackboard, "ascent_limit"))
    aborted = bool(blackboard.get(ABORTED, False))
    start = clock.now() if clock is not None else None
    if not aborted:
        _budget(blackboard, clock, ("surface",), limit, "the ascent")
    done = False
    try:
        while not vehicle.at_surface:
            if aborted and start is not None and clock.now() - start > limit:
                return False
            if _command(blackboard, me, vehicle.surface):
                return False
            yield
        done = True
        return True
    finally:
        if vehicle.at_surface:
            _budget_done(blackboard, ("surface",))
        if not done and not vehicle.at_surface:
            _release(blackboard, me, vehicle)


def wait_for_recovery(vehicle, blackboard, node):
    """Stay at the surface until picked up: never finishes (the operator ends the run)."""
    me = node.path  # once: a leaf builds its path on each read
    try:
        while True:
            if vehicle.at_surface:
                _command(blackboard, me, vehicle.hold)
            else:
                _command(blackboard, me, vehicle.surface)
            yield
    finally:
        _release(blackboard, me, vehicle)


def path_obstacle_free(vehicle, blackboard) -> bool:
    """The forward sonar sees nothing on the path and no avoidance manoeuvre is under way (a blind
    sonar, None, does not see a clear path)."""
    if _unmonitored(vehicle, blackboard, "PathObstacleFree"):
        return blackboard.get(DETOUR) is None
    ahead = vehicle.obstacle_ahead
    return ahead is not None and not ahead and blackboard.get(DETOUR) is None


def avoid_obstacles(vehicle, blackboard, node, clearance: float = 15.0,
                    tolerance: float = "{waypoint_tolerance}"):
    """Side-step `clearance` m perpendicular to the heading, on the side of the target
    waypoint (right when it is dead ahead), then hand back to the mission.  Blind (the sonar
    gives no reading): stop until it sees again."""
    me = node.path  # once: a leaf builds its path on each read
    if vehicle.obstacle_ahead is None or vehicle.heading is None:
        # blind (no sonar picture, or no heading to side-step from): no way on without eyes; stop,
        # drift up on the positive buoyancy, until the sonar is back (the mission's time budget, or
        # the operator, ends a wait that lasts)
        try:
            while vehicle.obstacle_ahead is None or vehicle.heading is None:
                if _command(blackboard, me, vehicle.stop):
                    return False
                yield
            return True
        finally:
            _release(blackboard, me, vehicle)
    detour = blackboard.get(DETOUR)
    if detour is None:
        h = vehicle.heading
        side = 1.0  # +1: right (clockwise), -1: left
        target = _target(blackboard)
        if target is not None:
            bearing = math.atan2(target[1] - vehicle.y, target[0] - vehicle.x)
            if wrap_angle(bearing - h) < -1e-3:
                side = -1.0
        # stopped close to an obstacle (the sonar came back after a blind stop): side-step
        # backwards too, a sharp turn away instead of an arc towards it
        near = vehicle.obstacle_distance
        back = clearance if near is not None and near < clearance and (vehicle.speed or 0.0) < 0.5 else 0.0
        detour = (vehicle.x - side * clearance * math.sin(h) - back * math.cos(h),
                  vehicle.y + side * clearance * math.cos(h) - back * math.sin(h))
        blackboard[DETOUR] = detour
    done = False
    try:
        while vehicle.distance_to(*detour) > tolerance:
            if _command(blackboard, me, vehicle.go_to, detour[0], detour[1]):
                return False
            yield
        done = True
        return True
    finally:
        blackboard[DETOUR] = None
        if not done:
            _release(blackboard, me, vehicle)


# =========================================================================================
# System preparation
# =========================================================================================
def continue_command_received(blackboard) -> bool:
    """The operator's acoustic *continue* has been received (latched)."""
    return bool(blackboard.get(CONTINUE, False))


def away_from_ship(vehicle, ship: list[float] = "{ship}", stand_off: float = "{stand_off}") -> bool:
    """At least stand_off (m) from the ship."""
    return vehicle.distance_to(float(ship[0]), float(ship[1])) >= stand_off


def keep_distance(vehicle, blackboard, node, clock=None, ship: list[float] = "{ship}",
                  stand_off: float = "{stand_off}", margin: float = 10.0):
    """Transit radially away from the ship, at the current depth, to stand_off + margin (m)."""
    me = node.path  # once: a leaf builds its path on each read
    sx, sy = float(ship[0]), float(ship[1])
    goal = stand_off + margin
    bx, by = vehicle.x - sx, vehicle.y - sy
    n = math.hypot(bx, by)
    if n < 1e-6:  # on top of the ship: any direction is away
        bx, by, n = math.cos(vehicle.heading), math.sin(vehicle.heading), 1.0
    # aim beyond the goal: the vehicle does not stop at a go_to point
    aim = (sx + bx / n * (goal + margin), sy + by / n * (goal + margin))
    _budget(blackboard, clock, ("transit",), _leg_budget(blackboard, max(0.0, goal - n)), "the transit")
    done = False
    try:
        while vehicle.distance_to(sx, sy) < goal:
            if _command(blackboard, me, vehicle.go_to, *aim):
                return False
            yield
        done = True
        return True
    finally:
        if vehicle.distance_to(sx, sy) >= stand_off:   # AwayFromShip holds: the transit is over
            _budget_done(blackboard, ("transit",))
        if not done:
            _release(blackboard, me, vehicle)


def go_command_received(blackboard) -> bool:
    """The operator's *go* (Wi-Fi, at the surface) has been received (latched)."""
    return bool(blackboard.get(GO, False))


def _wait_for(kind: str, key: str, vehicle, blackboard, node, clock=None, at_surface: bool = False):
    me = node.path  # once: a leaf builds its path on each read
    _budget(blackboard, clock, ("wait", kind), float(_param(blackboard, "operator_wait_limit")),
            f"the operator's {kind}")
    done = False
    try:
        while True:
            msg = vehicle.pop_message(kind)
            if msg is not None:
                blackboard[key] = True
                done = True
                _budget_done(blackboard, ("wait", kind))
                return True
            move = vehicle.surface if at_surface and not vehicle.at_surface else vehicle.hold
            if _command(blackboard, me, move):
                return False
            yield
    finally:
        if not done:
            _release(blackboard, me, vehicle)


def wait_for_go(vehicle, blackboard, node, clock=None):
    """Wait at the surface for the operator's *go* (Wi-Fi reaches only a surfaced vehicle): a
    vehicle below the surface climbs back first; take the go off the queue."""
    return (yield from _wait_for("go", GO, vehicle, blackboard, node, clock, at_surface=True))


def compass_calibrated(vehicle) -> bool:
    """The compass has been calibrated in the water."""
    return bool(vehicle.compass_calibrated)


def calibrate_compass(vehicle, blackboard=None, clock=None):
    """Run the in-water compass calibration; done when the vehicle reports it calibrated."""
    if blackboard is not None:
        _budget(blackboard, clock, ("compass",), float(_param(blackboard, "calibration_limit")),
                "the compass calibration")
    try:
        if not vehicle.compass_calibrated and not vehicle.compass_calibrating:
            vehicle.calibrate_compass()
        while not vehicle.compass_calibrated:
            yield
            if _failed(vehicle, "calibrate_compass"):
                return False
            if not vehicle.compass_calibrated and not vehicle.compass_calibrating:
                vehicle.calibrate_compass()
        return True
    finally:
        if blackboard is not None and vehicle.compass_calibrated:
            _budget_done(blackboard, ("compass",))


def payload_on(vehicle) -> bool:
    """The science payload is powered."""
    return bool(vehicle.payload_on)


def turn_on_payload(vehicle):
    """Power the payload on; done when the vehicle reports it on."""
    vehicle.set_payload(True)
    while not vehicle.payload_on:
        yield
        if _failed(vehicle, "set_payload"):
            return False
    return True


def at_target_depth(vehicle, blackboard, tolerance: float = "{depth_tolerance}") -> bool:
    """Within tolerance (m) of target_depth, or of target_altitude when the mission has one."""
    mode, target = _vertical(blackboard)
    return _at_vertical(vehicle, mode, target, tolerance)


def adjust_depth(vehicle, blackboard, node, clock=None, tolerance: float = "{depth_tolerance}"):
    """Go to the target depth (or altitude), diving on the way to the target waypoint
    (an AUV needs way on to dive); loiter down when there is no waypoint."""
    me = node.path  # once: a leaf builds its path on each read
    mode, target = _vertical(blackboard)
    depth = vehicle.depth
    change = abs(target - depth) if mode == "depth" and depth is not None else target
    _budget(blackboard, clock, ("depth",), _leg_budget(blackboard, 6.0 * change), "the dive")  # ~0.25 m/s
    done = False
    try:
        while not _at_vertical(vehicle, mode, target, tolerance):
            wp = _target(blackboard)
            if wp is not None:
                failed = _command(blackboard, me, vehicle.go_to, wp[0], wp[1], **{mode: target})
            elif mode == "altitude":
                failed = _command(blackboard, me, vehicle.go_to_altitude, target)
            else:
                failed = _command(blackboard, me, vehicle.go_to_depth, target)
            if failed:
                return False
            yield
        done = True
        return True
    finally:
        # halted at the target level (AtTargetDepth turned true): the next action takes over
        at_level = _at_vertical(vehicle, mode, target, tolerance)
        if at_level:
            _budget_done(blackboard, ("depth",))
        if not done and not at_level:
            _release(blackboard, me, vehicle)


def wait_for_continue(vehicle, blackboard, node, clock=None):
    """Hold at depth until the operator's acoustic *continue* arrives; take it off the queue."""
    return (yield from _wait_for("continue", CONTINUE, vehicle, blackboard, node, clock))


# =========================================================================================
# Mission synchronisation
# =========================================================================================
def mission_synchronised(vehicle) -> bool:
    """No operator command or autonomy proposal is waiting to be applied to the mission."""
    return not (vehicle.has_message("surface") or vehicle.has_message("waypoints") or vehicle.proposals())


def no_go_to_surface_command(vehicle) -> bool:
    """No operator surface command is waiting."""
    return not vehicle.has_message("surface")


def no_commanded_waypoints(vehicle) -> bool:
    """No operator waypoint update is waiting."""
    return not vehicle.has_message("waypoints")


def update_commanded_waypoints(vehicle, blackboard) -> bool:
    """Replace the remaining survey with the operator's waypoints (oldest update first)."""
    msg = vehicle.pop_message("waypoints")
    if msg is not None and msg.waypoints:
        _set_plan(blackboard, msg.waypoints)
    return True


def no_autonomy_waypoints(vehicle) -> bool:
    """The on-board autonomy proposes no new survey."""
    return not vehicle.proposals()


def update_autonomy_waypoints(vehicle, blackboard) -> bool:
    """Replace the remaining survey with the on-board autonomy's proposal."""
    msg = vehicle.pop_proposal()
    if msg is not None and msg.waypoints:
        _set_plan(blackboard, msg.waypoints)
    return True


# =========================================================================================
# Mission execution
# =========================================================================================
def mission_complete(blackboard) -> bool:
    """Every waypoint of the current plan has been visited (or the operator called the vehicle up)."""
    return _complete(blackboard)


def at_target_waypoint(vehicle, blackboard, tolerance: float = "{waypoint_tolerance}") -> bool:
    """Within tolerance (m) of the target waypoint."""
    t = _target(blackboard)
    return t is not None and vehicle.distance_to(*t) <= tolerance


def go_to_target_waypoint(vehicle, blackboard, node, clock=None, tolerance: float = "{waypoint_tolerance}"):
    """Steer to the target waypoint at the mission's depth or altitude (following the plan
    as it changes); done within tolerance (m).  Fails when there is no target."""
    me = node.path  # once: a leaf builds its path on each read
    mode, level = _vertical(blackboard)
    vertical = {mode: level}
    # `_command(blackboard, me, vehicle.go_to, ...)` written out, with what it looks up every
    # tick looked up once: this runs on every tick of a survey leg
    owner, go_to, distance_to = _reader(blackboard, OWNER), vehicle.go_to, vehicle.distance_to
    failure = getattr(vehicle, "command_failure", None)
    t = _target(blackboard)
    if t is not None:
        _budget(blackboard, clock, _leg_key(blackboard), _leg_budget(blackboard, distance_to(*t)),
                "the survey leg")
    reached = False
    try:
        while True:
            t = _target(blackboard)
            if t is None:
                return False
            x, y = t
            if distance_to(x, y) <= tolerance:
                reached = True
                _budget_done(blackboard, _leg_key(blackboard))
                return True
            if owner() != me:
                blackboard[OWNER] = me
            go_to(x, y, **vertical)
            if failure is not None and failure("go_to") is not None:
                return False
            yield
    finally:
        # halted because the waypoint was reached: keep way on for the next leg
        if not reached:
            t = _target(blackboard)
            if t is None or vehicle.distance_to(*t) > tolerance:
                _release(blackboard, me, vehicle)
            else:
                _budget_done(blackboard, _leg_key(blackboard))


def update_target_waypoint(blackboard):
    """Make the next waypoint the target.  Stays RUNNING for the tick it advances: the
    execution is not finished until MissionComplete holds (the PPA's postcondition)."""
    wps, i = _plan(blackboard)
    blackboard[INDEX] = i + 1
    blackboard[VISITED] = int(blackboard.get(VISITED, 0) or 0) + 1
    yield
    return True


# =========================================================================================
# Mission finalisation
# =========================================================================================
def mission_finalised(vehicle, blackboard) -> bool:
    """The mission is complete, the vehicle at the surface and the payload off."""
    return _complete(blackboard) and vehicle.at_surface and not vehicle.payload_on


def at_surface(vehicle) -> bool:
    """The vehicle is at the surface."""
    return bool(vehicle.at_surface)


def payload_off(vehicle) -> bool:
    """The payload is not powered."""
    return not vehicle.payload_on


def shutdown_payload(vehicle):
    """Power the payload off; done when the vehicle reports it off."""
    vehicle.set_payload(False)
    while vehicle.payload_on:
        yield
        if _failed(vehicle, "set_payload"):
            return False
    return True


# =========================================================================================
# The general mission-critical BT (Fig. "gbt"): each leaf runs a whole module of Fig. "sbt"
# with the same functions, so `trees/general_mission.xml` flies the same mission.
# =========================================================================================
def _step_until(cond, gen):
    """The body of FB(cond, action): run `gen` until `cond()` holds (False if it cannot)."""
    try:
        while not cond():
            try:
                next(gen)
            except StopIteration as stop:
                return bool(stop.value) and cond()
            yield
        return True
    finally:
        gen.close()


def _abort_checks(vehicle, blackboard, clock, max_depth, min_altitude, min_battery) -> bool:
    """Not aborted, and every health and envelope check of the AUV safety module passes."""
    return (mission_not_aborted(blackboard) and no_abort_command(vehicle) and able_to_ascend(vehicle, blackboard)
            and able_to_descend(vehicle, blackboard) and actuator_operational(vehicle, blackboard)
            and prop_operational(vehicle, blackboard) and no_leaks(vehicle, blackboard)
            and depth_okay(vehicle, blackboard, max_depth) and altitude_okay(vehicle, blackboard, clock, min_altitude)
            and battery_okay(vehicle, blackboard, min_battery) and time_budget_okay(blackboard, clock))


def _abort_procedure(vehicle, blackboard, node, clock):
    """The AUV tree's AbortMission after SetMissionAbort, step for step: clear the ship; a powered
    ascent when nothing calls for the drop weight, else (or when that fails) drop the weight and
    surface, else (the release failed) surface under power; after a low battery make for the
    recovery point; then stay there.  Never finishes."""
    if not clear_of_ship(vehicle, blackboard):
        yield from leave_ship(vehicle, blackboard, node, clock)
    up = no_drop_weight_needed(vehicle, blackboard, clock) and \
        (yield from _step_while(lambda: no_drop_weight_needed(vehicle, blackboard, clock),
                                powered_ascent(vehicle, blackboard, node, clock)))
    if not up and not ((yield from drop_weight(vehicle, blackboard, clock))
                       and (yield from go_to_surface(vehicle, blackboard, node, clock))):
        yield from emergency_surface(vehicle, blackboard, node)
    yield from return_to_recovery(vehicle, blackboard, node)
    yield from wait_for_recovery(vehicle, blackboard, node)


def _step_while(cond, gen):
    """The body of ReactiveSequence(cond, action): run `gen` while `cond()` holds; its result, or
    False once `cond()` fails (the action is halted)."""
    try:
        while cond():
            try:
                next(gen)
            except StopIteration as stop:
                return bool(stop.value)
            yield
        return False
    finally:
        gen.close()


def safe(vehicle, blackboard, clock, max_depth: float = "{max_depth}", min_altitude: float = "{min_altitude}",
         min_battery: float = "{min_battery}") -> bool:
    """Not aborted, every health and envelope check of the AUV safety module passes, the
    altimeter has bottom lock and the path is free of obstacles."""
    return (_abort_checks(vehicle, blackboard, clock, max_depth, min_altitude, min_battery)
            and bottom_lock_okay(vehicle, blackboard, clock) and path_obstacle_free(vehicle, blackboard))


def perform_safety_action(vehicle, blackboard, node, clock, max_depth: float = "{max_depth}",
                          min_altitude: float = "{min_altitude}", min_battery: float = "{min_battery}",
                          clearance: float = 15.0, tolerance: float = "{waypoint_tolerance}"):
    """Re-decided every tick, in the safety module's priority order: when a health or envelope
    check fails, latch the abort, drop the weight, surface and stay there (never finishes);
    else climb to the safe depth while the altimeter has no bottom lock; else avoid an obstacle
    on the path.  Done when none is needed."""
    current, sub = None, None
    try:
        while True:
            if not _abort_checks(vehicle, blackboard, clock, max_depth, min_altitude, min_battery):
                if sub is not None:
                    sub.close()
                    sub = None
                set_mission_abort(vehicle, blackboard, clock)
                yield from _abort_procedure(vehicle, blackboard, node, clock)
            if not bottom_lock_okay(vehicle, blackboard, clock):
                want = "climb"
            elif not path_obstacle_free(vehicle, blackboard):
                want = "avoid"
            else:
                return True
            if want != current:
                if sub is not None:
                    sub.close()
                current = want
                sub = (climb_to_safe_depth(vehicle, blackboard, node) if want == "climb" else
                       avoid_obstacles(vehicle, blackboard, node, clearance, tolerance))
            try:
                next(sub)
            except StopIteration:
                current, sub = None, None
            yield
    finally:
        if sub is not None:
            sub.close()


def continue_command_issued(blackboard) -> bool:
    """The operator's *continue* has been received (latched)."""
    return continue_command_received(blackboard)


def do_system_preparations(vehicle, blackboard, node, clock, ship: list[float] = "{ship}",
                           stand_off: float = "{stand_off}", margin: float = 10.0,
                           depth_tolerance: float = "{depth_tolerance}"):
    """Keep away from the ship, wait for go, calibrate the compass, payload on, go to the
    target depth, wait for continue: each step only when its condition does not hold."""
    steps = (
        (lambda: away_from_ship(vehicle, ship, stand_off),
         lambda: keep_distance(vehicle, blackboard, node, clock, ship, stand_off, margin)),
        (lambda: go_command_received(blackboard), lambda: wait_for_go(vehicle, blackboard, node, clock)),
        (lambda: compass_calibrated(vehicle), lambda: calibrate_compass(vehicle, blackboard, clock)),
        (lambda: payload_on(vehicle), lambda: turn_on_payload(vehicle)),
        (lambda: at_target_depth(vehicle, blackboard, depth_tolerance),
         lambda: adjust_depth(vehicle, blackboard, node, clock, depth_tolerance)),
        (lambda: continue_command_received(blackboard), lambda: wait_for_continue(vehicle, blackboard, node, clock)),
    )
    for cond, action in steps:
        if not cond() and not (yield from _step_until(cond, action())):
            return False
    return True


def update_mission(vehicle, blackboard) -> bool:
    """Apply what is waiting: a surface command ends the survey; waypoint updates from the
    operator, then from the on-board autonomy, replace the plan."""
    if vehicle.pop_message("surface") is not None:
        blackboard[SURFACE_COMMANDED] = True
    while vehicle.has_message("waypoints"):
        update_commanded_waypoints(vehicle, blackboard)
    while vehicle.proposals():
        update_autonomy_waypoints(vehicle, blackboard)
    return True


def execute_mission(vehicle, blackboard, node, clock, tolerance: float = "{waypoint_tolerance}"):
    """Visit the plan's waypoints in order (the plan may change while it runs)."""
    while not _complete(blackboard):
        if at_target_waypoint(vehicle, blackboard, tolerance):
            wps, i = _plan(blackboard)
            blackboard[INDEX] = i + 1
            blackboard[VISITED] = int(blackboard.get(VISITED, 0) or 0) + 1
            continue
        ok = yield from _step_until(lambda: at_target_waypoint(vehicle, blackboard, tolerance) or
                                    _complete(blackboard),
                                    go_to_target_waypoint(vehicle, blackboard, node, clock, tolerance))
        if not ok:
            return False
    return True


def finalise_mission(vehicle, blackboard, node, clock):
    """Surface, then power the payload off."""
    if not (yield from _step_until(lambda: at_surface(vehicle), go_to_surface(vehicle, blackboard, node, clock))):
        return False
    return (yield from _step_until(lambda: payload_off(vehicle), shutdown_payload(vehicle)))


# =========================================================================================
# Registration
# =========================================================================================
CONDITIONS = {
    # safety
    "MissionNotAborted": mission_not_aborted,
    "NoAbortCommand": no_abort_command,
    "TimeBudgetOkay": time_budget_okay,
    "AbleToAscend": able_to_ascend,
    "AbleToDescend": able_to_descend,
    "ActuatorOperational": actuator_operational,
    "PropOperational": prop_operational,
    "NoLeaks": no_leaks,
    "DepthOkay": depth_okay,
    "AltitudeOkay": altitude_okay,
    "BatteryOkay": battery_okay,
    "PathObstacleFree": path_obstacle_free,
    "ClearOfShip": clear_of_ship,
    "NoDropWeightNeeded": no_drop_weight_needed,
    "BottomLockOkay": bottom_lock_okay,
    # preparation
    "ContinueCommandReceived": continue_command_received,
    "AwayFromShip": away_from_ship,
    "GoCommandReceived": go_command_received,
    "CompassCalibrated": compass_calibrated,
    "PayloadOn": payload_on,
    "AtTargetDepth": at_target_depth,
    # synchronisation
    "MissionSynchronised": mission_synchronised,
    "NoGoToSurfaceCommand": no_go_to_surface_command,
    "NoCommandedWaypoints": no_commanded_waypoints,
    "NoAutonomyWaypoints": no_autonomy_waypoints,
    # execution
    "MissionComplete": mission_complete,
    "AtTargetWaypoint": at_target_waypoint,
    # finalisation
    "MissionFinalised": mission_finalised,
    "AtSurface": at_surface,
    "PayloadOff": payload_off,
    # the general BT
    "Safe": safe,
    "ContinueCommandIssued": continue_command_issued,
}

ACTIONS = {
    "SetMissionAbort": set_mission_abort,
    "DropWeight": drop_weight,
    "EmergencySurface": emergency_surface,
    "PoweredAscent": powered_ascent,
    "ReturnToRecovery": return_to_recovery,
    "LeaveShip": leave_ship,
    "GoToSurface": go_to_surface,
    "WaitForRecovery": wait_for_recovery,
    "AvoidObstacles": avoid_obstacles,
    "ClimbToSafeDepth": climb_to_safe_depth,
    "KeepDistance": keep_distance,
    "WaitForGo": wait_for_go,
    "CalibrateCompass": calibrate_compass,
    "TurnOnPayload": turn_on_payload,
    "AdjustDepth": adjust_depth,
    "WaitForContinue": wait_for_continue,
    "UpdateCommandedWaypoints": update_commanded_waypoints,
    "UpdateAutonomyWaypoints": update_autonomy_waypoints,
    "GoToTargetWaypoint": go_to_target_waypoint,
    "UpdateTargetWaypoint": update_target_waypoint,
    "ShutdownPayload": shutdown_payload,
    # the general BT
    "PerformSafetyAction": perform_safety_action,
    "DoSystemPreparations": do_system_preparations,
    "UpdateMission": update_mission,
    "ExecuteMission": execute_mission,
    "FinaliseMission": finalise_mission,
}

#: the conditions that are safety checks (`safety=True` in the registry: `btrun validate --safety`)
SAFETY_CHECKS = ("MissionNotAborted", "NoAbortCommand", "TimeBudgetOkay", "AbleToAscend", "AbleToDescend", "ActuatorOperational", "PropOperational",
                 "NoLeaks", "DepthOkay", "AltitudeOkay", "BatteryOkay", "BottomLockOkay", "PathObstacleFree",
                 "Safe")

#: the operator message kinds each node takes off the queue: a tree obeys a kind when it holds one of
#: its handlers (every kind `schemas/scenario.schema.json` accepts has one in each shipped tree)
MESSAGE_HANDLERS = {
    "WaitForGo": ("go",), "WaitForContinue": ("continue",), "NoGoToSurfaceCommand": ("surface",),
    "UpdateCommandedWaypoints": ("waypoints",), "NoAbortCommand": ("abort",),
    # the general tree's
    "DoSystemPreparations": ("go", "continue"), "UpdateMission": ("surface", "waypoints"), "Safe": ("abort",),
}


def handled_message_kinds(node_ids) -> set[str]:
    """The operator message kinds a tree made of `node_ids` obeys (see `MESSAGE_HANDLERS`)."""
    return {kind for n in node_ids for kind in MESSAGE_HANDLERS.get(n, ())}


#: the reading (`Vehicle.capabilities`) each safety check needs: without it the check is unmonitored
READINGS = {"AbleToAscend": "buoyancy", "AbleToDescend": "buoyancy", "ActuatorOperational": "actuator",
            "PropOperational": "prop", "NoLeaks": "leak", "DepthOkay": "depth", "AltitudeOkay": "altitude",
            "BatteryOkay": "battery", "BottomLockOkay": "altitude", "PathObstacleFree": "sonar"}
#: the same, as the readings each registered check needs (`Safe` runs them all): what
#: `btrun validate --safety --backend NAME` reads (the callable's `readings` attribute)
for _name, _fn in CONDITIONS.items():
    if _name in READINGS:
        _fn.readings = (READINGS[_name],)
safe.readings = tuple(sorted(set(READINGS.values())))

#: the nodes the general tree (Fig. "gbt") uses; the rest are the AUV tree's (Fig. "sbt")
GENERAL_NODES = ("Safe", "PerformSafetyAction", "ContinueCommandIssued", "DoSystemPreparations",
                 "MissionSynchronised", "UpdateMission", "MissionComplete", "ExecuteMission",
                 "MissionFinalised", "FinaliseMission")


#: what `btrun verify` may assume of these nodes (`Registry.contract`, docs/verify.md): SetMissionAbort
#: latches the abort that MissionNotAborted reads back, GoToSurface is what an abort must reach, and
#: the actions that run until something else halts them never finish
VERIFY_CONTRACTS = {
    "SetMissionAbort": {"latch": ABORTED, "outcomes": ("SUCCESS",)},
    "MissionNotAborted": {"latch": ABORTED},
    "GoToSurface": {"abort_goal": True},
    # the abort's other ways up (issue 24): a powered ascent when the weight is not needed, and the
    # powered emergency ascent when the weight does not release
    "PoweredAscent": {"abort_goal": True},
    "EmergencySurface": {"abort_goal": True},
    "WaitForRecovery": {"outcomes": ("RUNNING",)},
    "ClimbToSafeDepth": {"outcomes": ("RUNNING", "FAILURE")},
    # the general tree: Safe fails once the abort is latched; PerformSafetyAction latches it on some
    # ticks (a failed health check) and from then on drops the weight, surfaces and stays (never ends)
    "Safe": {"latch": ABORTED, "latch_mode": "may"},
    "PerformSafetyAction": {"latch": ABORTED, "latch_mode": "may", "latched_outcomes": ("RUNNING",),
                            "abort_goal": True},
}


def _same_source(existing, fn) -> bool:
    """The node is already registered from this very file (entry point + `--plugin plugins/auv.py`)."""
    other = getattr(existing, "fn", None)
    code, mine = getattr(other, "__code__", None), fn.__code__
    return (code is not None and code.co_name == mine.co_name
            and os.path.realpath(code.co_filename) == os.path.realpath(mine.co_filename))


#: the node whose presence makes a tree's SUCCESS a finalised mission, and the phase's name
MISSION_FINAL_NODE = "MissionFinalised"
MISSION_FINAL_PHASE = "Finalisation"


def has_mission_phases(tree) -> bool:
    """The tree has the paper's finalisation phase (a `MissionFinalised` node, or a node or SubTree
    named "Finalisation"), so its SUCCESS means "mission finalised"; any other tree only
    "returned SUCCESS"."""
    return any(n.node_id == MISSION_FINAL_NODE or n.name == MISSION_FINAL_PHASE for n in tree.iter_nodes())


class AuvMission(MissionHook):
    """The AUV mission's rules (`bt_interp.core.mission`), which the runner asks after every tick:

    - aborted: `mission_aborted` is latched on the root blackboard; aborted and safe: latched and
      the vehicle is at the surface;
    - finalised: a tree with the finalisation phase (`has_mission_phases`) returned SUCCESS with a
      vehicle (a backend) flying it;
    - an aborted vehicle that has stayed at the surface for `RunOptions.surface_hold` seconds ends
      the run ("aborted and surfaced"), the tree still running (WaitForRecovery never ends).

    Every tree with a backend follows them (the latch is the AUV trees' convention), so the
    built-in simulator names this hook too (`Simulator.mission_hook`)."""

    words = {MissionState.FINALISED: "mission finalised", MissionState.ABORTED: "aborted",
             MissionState.ABORTED_SAFE: "aborted and surfaced"}

    def __init__(self, context) -> None:
        super().__init__(context)
        tree = context.tree
        self._tree = tree
        self._aborted = _reader(tree.blackboard, "mission_aborted", False)  # read every tick: one lookup
        self._vehicle = context.vehicle
        self._hold = float(context.options.surface_hold)
        self._since = None   # when the aborted vehicle was last seen reaching the surface
        self.is_mission = has_mission_phases(tree)

    def state(self, status) -> MissionState:
        if self._aborted():
            v = self._vehicle
            if v is not None and v.at_surface:
                return MissionState.ABORTED_SAFE
            self._since = None
            return MissionState.ABORTED
        self._since = None
        if status is SUCCESS and self.is_mission and self._vehicle is not None:
            return MissionState.FINALISED
        return MissionState.RUNNING

    def aborted(self) -> bool:
        return bool(self._aborted())

    def may_end(self, state: MissionState, now: float) -> bool:
        if state is not MissionState.ABORTED_SAFE:
            return False
        if self._since is None:
            self._since = now
        return now - self._since >= self._hold

    def summarise(self, summary: dict) -> None:
        bb = self._tree.blackboard
        visited = bb.get("waypoints_visited")
        if summary and isinstance(visited, int) and not isinstance(visited, bool):
            # what the tree believed, beside what the simulator measured at the true position
            # (`waypoints_reached`, `backends.sim.truth`)
            summary["waypoints_believed"] = visited
        elif "waypoints_passed" in summary:
            summary["waypoints_believed"] = summary["waypoints_passed"]
        unmonitored = bb.get("unmonitored")  # safety checks the backend cannot feed
        if unmonitored:
            summary["unmonitored"] = list(unmonitored)


def register(registry) -> None:
    """Register every AUV condition and action (and the general tree's) in `registry`, and the
    mission's rules (`AuvMission`).

    Loading this module twice (as the `auv` entry point and again by path) is harmless:
    a node this file registered already is left as it is.
    """
    for name, fn in CONDITIONS.items():
        existing = registry.get(name)
        if existing is not None and _same_source(existing, fn):
            continue
        registry.register_condition(name, fn, safety=name in SAFETY_CHECKS)
    for name, fn in ACTIONS.items():
        existing = registry.get(name)
        if existing is not None and _same_source(existing, fn):
            continue
        registry.register_action(name, fn)
    for name, contract in VERIFY_CONTRACTS.items():
        registry.contract(name, **contract)
    registry.register_mission_hook("auv", AuvMission)


__all__ = ["register", "AuvMission", "has_mission_phases", "CONDITIONS", "ACTIONS", "GENERAL_NODES", "SAFETY_CHECKS", "ABORTED", "HEALTH_DEFAULTS",
           "MESSAGE_HANDLERS", "handled_message_kinds", "READINGS"]
