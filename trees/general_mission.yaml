# Behaviour tree (bt_interp YAML form of BT.CPP v4; see docs/yaml-format.md)
btcpp_format: 4
main_tree: GeneralMission
trees:
  GeneralMission:
    ReactiveSequence:
      name: GeneralMission
      children:
        - ReactiveFallback:
            name: Safety
            children:
              - Safe
              - PerformSafetyAction: {clearance: 15}
        - ReactiveFallback:
            name: Preparation
            children:
              - ContinueCommandIssued
              - DoSystemPreparations: {margin: 10}
        - ReactiveFallback:
            name: Synchronisation
            children:
              - MissionSynchronised
              - UpdateMission
        - ReactiveFallback:
            name: Execution
            children:
              - MissionComplete
              - ExecuteMission
        - ReactiveFallback:
            name: Finalisation
            children:
              - MissionFinalised
              - FinaliseMission
models:
  DoSystemPreparations:
    kind: Action
    description: "Keep away from the ship, wait for go, calibrate the compass, payload on, go to the target depth, wait for continue: each step only when its condition does not hold."
    ports:
      ship: {type: "std::vector<double>", default: "{ship}"}
      stand_off: {type: double, default: "{stand_off}"}
      margin: {type: double, default: 10.0}
      depth_tolerance: {type: double, default: "{depth_tolerance}"}
  ExecuteMission:
    kind: Action
    description: "Visit the plan's waypoints in order (the plan may change while it runs)."
    ports:
      tolerance: {type: double, default: "{waypoint_tolerance}"}
  FinaliseMission: {kind: Action, description: "Surface, then power the payload off."}
  PerformSafetyAction:
    kind: Action
    description: "Re-decided every tick, in the safety module's priority order: when a health or envelope check fails, latch the abort, drop the weight, surface and stay there (never finishes); else climb to the safe depth while the altimeter has no bottom lock; else avoid an obstacle on the path.  Done when none is needed."
    ports:
      max_depth: {type: double, default: "{max_depth}"}
      min_altitude: {type: double, default: "{min_altitude}"}
      min_battery: {type: double, default: "{min_battery}"}
      clearance: {type: double, default: 15.0}
      tolerance: {type: double, default: "{waypoint_tolerance}"}
  UpdateMission:
    kind: Action
    description: "Apply what is waiting: a surface command ends the survey; waypoint updates from the operator, then from the on-board autonomy, replace the plan."
  ContinueCommandIssued:
    kind: Condition
    description: "The operator's *continue* has been received (latched)."
  MissionComplete:
    kind: Condition
    description: Every waypoint of the current plan has been visited (or the operator called the vehicle up).
  MissionFinalised:
    kind: Condition
    description: "The mission is complete, the vehicle at the surface and the payload off."
  MissionSynchronised:
    kind: Condition
    description: No operator command or autonomy proposal is waiting to be applied to the mission.
  Safe:
    kind: Condition
    description: "Not aborted, every health and envelope check of the AUV safety module passes, the altimeter has bottom lock and the path is free of obstacles."
    ports:
      max_depth: {type: double, default: "{max_depth}"}
      min_altitude: {type: double, default: "{min_altitude}"}
      min_battery: {type: double, default: "{min_battery}"}
