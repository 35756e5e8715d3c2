# Behaviour tree (bt_interp YAML form of BT.CPP v4; see docs/yaml-format.md)
btcpp_format: 4
trees:
  Safety:
    ReactiveSequence:
      name: Safety
      children:
        - ReactiveFallback:
            name: SafeOrAbort
            children:
              - ReactiveSequence:
                  name: SafetyChecks
                  children:
                    - MissionNotAborted
                    - AbleToAscend
                    - AbleToDescend
                    - ActuatorOperational
                    - PropOperational
                    - NoLeaks
                    - DepthOkay
                    - AltitudeOkay
                    - BatteryOkay
                    - NoAbortCommand
                    - TimeBudgetOkay
              - Sequence:
                  name: AbortMission
                  children:
                    - SetMissionAbort
                    - ReactiveFallback:
                        name: ClearShip
                        children:
                          - ClearOfShip
                          - LeaveShip
                    - Fallback:
                        name: Ascend
                        children:
                          - ReactiveSequence:
                              name: ProportionateAscent
                              children:
                                - NoDropWeightNeeded
                                - PoweredAscent
                          - Sequence:
                              name: WeightAscent
                              children:
                                - DropWeight
                                - GoToSurface
                          - EmergencySurface
                    - ReturnToRecovery
                    - WaitForRecovery
        - ReactiveFallback:
            name: BottomLock
            children:
              - BottomLockOkay
              - ClimbToSafeDepth
        - ReactiveFallback:
            name: ObstacleSafety
            children:
              - PathObstacleFree
              - AvoidObstacles: {clearance: 15}
models:
  AvoidObstacles:
    kind: Action
    description: "Side-step `clearance` m perpendicular to the heading, on the side of the target waypoint (right when it is dead ahead), then hand back to the mission."
    ports:
      clearance: {type: double, default: 15.0}
      tolerance: {type: double, default: "{waypoint_tolerance}"}
  ClimbToSafeDepth:
    kind: Action
    description: "Without bottom lock: stop the track and climb to `safe_depth` (blackboard; a shallower vehicle holds its depth).  Never finishes: it runs until the lock is back (BottomLockOkay halts it) or the grace period ends (AltitudeOkay fails: the abort takes over)."
  DropWeight:
    kind: Action
    description: "Release the drop weight; done once the vehicle reports it released.  Fails when the vehicle reports the release failed (refused), or has not released it within `drop_weight_limit` s (a stuck release): the abort then surfaces under power (EmergencySurface)."
  EmergencySurface:
    kind: Action
    description: "The last resort of the abort (SMaRC SAM's A_EmergencySurfaceByForce): drive to the surface under power, on a straight course away from the ship; done at the surface.  Never gives up."
  PoweredAscent:
    kind: Action
    description: "To the surface under power, keeping the weight: after a low-battery abort on course for the recovery point, else straight up (loitering); done at the surface; fails after `ascent_limit` s (the abort then drops the weight)."
  ReturnToRecovery:
    kind: Action
    description: "After a low-battery abort, at the surface: make for the recovery point (`recovery_point`, default the ship) until `stand_off` m from it, while the battery holds `return_min_battery`; done there.  After any other abort: done at once (stay where the abort surfaced)."
  LeaveShip:
    kind: Action
    description: "Drive straight away from the ship at the current depth until ClearOfShip holds; gives up (succeeds) after `leave_ship_limit` s: then the ascent matters more."
  GoToSurface:
    kind: Action
    description: "Rise to the surface; done at the surface.  A queued operator surface command is served by this (the mission is then complete: `surface_commanded`)."
  SetMissionAbort:
    kind: Action
    description: "Latch the mission abort on the blackboard (`mission_aborted` = true), take a queued operator abort off the queue, and record why (`abort_reason`)."
  WaitForRecovery:
    kind: Action
    description: "Stay at the surface until picked up: never finishes (the operator ends the run)."
  AbleToAscend: {kind: Condition, description: The buoyancy and fins can make the vehicle rise.}
  AbleToDescend: {kind: Condition, description: The buoyancy and fins can make the vehicle dive.}
  ActuatorOperational: {kind: Condition, description: No fin/rudder actuator is stuck.}
  AltitudeOkay:
    kind: Condition
    description: "At least min_altitude (m) above the seabed (true at the surface).  Without a reading (no bottom lock, a failed altimeter) it fails once the lock has been lost for longer than `bottom_lock_grace` s (blackboard): a missing reading is not a safe one."
    ports:
      min_altitude: {type: double, default: "{min_altitude}"}
  BottomLockOkay:
    kind: Condition
    description: "The altimeter has bottom lock (or the vehicle is at the surface, or the mission does not need the lock: `bottom_lock_required` false)."
  BatteryOkay:
    kind: Condition
    description: "State of charge at least min_battery (a fraction); a missing reading is not okay."
    ports:
      min_battery: {type: double, default: "{min_battery}"}
  ClearOfShip:
    kind: Condition
    description: "Surfacing here is clear of the ship: `ship_radius` + `ship_clearance` m from it, or already at the surface, or there is no propulsion to move away with (the ascent then comes first)."
  NoDropWeightNeeded:
    kind: Condition
    description: "Neither the abort's reason (`abort_reason`) nor any check failing now calls for the drop weight (a leak, loss of depth control, over depth): a powered ascent will do."
  DepthOkay:
    kind: Condition
    description: "Not deeper than max_depth (m); a missing depth reading (stale telemetry, lost link) is not okay."
    ports:
      max_depth: {type: double, default: "{max_depth}"}
  MissionNotAborted:
    kind: Condition
    description: "The mission abort has not been set (it is latched: once set, this stays False)."
  NoAbortCommand:
    kind: Condition
    description: No operator abort is waiting (SetMissionAbort takes it off the queue and latches the abort).
  TimeBudgetOkay:
    kind: Condition
    description: "The running mission step is within its time budget (`deadline`): a survey leg (distance and speed, scaled by `leg_time_factor`), the wait for the operator (`operator_wait_limit`), the transit, the dive, the calibration, the final ascent.  Once one runs out this fails: the abort surfaces under power and waits there (lost comms: surface and wait)."
  NoLeaks:
    kind: Condition
    description: No leak sensor reports water in the hull (no reading is not a dry hull).
  PathObstacleFree:
    kind: Condition
    description: The forward sonar sees nothing on the path and no avoidance manoeuvre is under way.
  PropOperational: {kind: Condition, description: The propeller is not stuck.}
