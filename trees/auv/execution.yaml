# Behaviour tree (bt_interp YAML form of BT.CPP v4; see docs/yaml-format.md)
btcpp_format: 4
trees:
  Execution:
    ReactiveFallback:
      name: Execution
      children:
        - MissionComplete
        - ReactiveSequence:
            name: FollowWaypoints
            children:
              - ReactiveFallback:
                  name: ReachWaypoint
                  children:
                    - AtTargetWaypoint
                    - GoToTargetWaypoint
              - UpdateTargetWaypoint
models:
  GoToTargetWaypoint:
    kind: Action
    description: "Steer to the target waypoint at the mission's depth or altitude (following the plan as it changes); done within tolerance (m).  Fails when there is no target."
    ports:
      tolerance: {type: double, default: "{waypoint_tolerance}"}
  UpdateTargetWaypoint:
    kind: Action
    description: "Make the next waypoint the target.  Stays RUNNING for the tick it advances: the execution is not finished until MissionComplete holds (the PPA's postcondition)."
  AtTargetWaypoint:
    kind: Condition
    description: Within tolerance (m) of the target waypoint.
    ports:
      tolerance: {type: double, default: "{waypoint_tolerance}"}
  MissionComplete:
    kind: Condition
    description: Every waypoint of the current plan has been visited (or the operator called the vehicle up).
