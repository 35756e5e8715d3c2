# Behaviour tree (bt_interp YAML form of BT.CPP v4; see docs/yaml-format.md)
btcpp_format: 4
trees:
  Synchronisation:
    ReactiveFallback:
      name: Synchronisation
      children:
        - MissionSynchronised
        - ReactiveSequence:
            name: Synchronise
            children:
              - ReactiveFallback:
                  name: SurfaceCommand
                  children:
                    - NoGoToSurfaceCommand
                    - GoToSurface
              - ReactiveFallback:
                  name: OperatorWaypoints
                  children:
                    - NoCommandedWaypoints
                    - UpdateCommandedWaypoints
              - ReactiveFallback:
                  name: AutonomyWaypoints
                  children:
                    - NoAutonomyWaypoints
                    - UpdateAutonomyWaypoints
models:
  GoToSurface:
    kind: Action
    description: "Rise to the surface; done at the surface.  A queued operator surface command is served by this (the mission is then complete: `surface_commanded`)."
  UpdateAutonomyWaypoints:
    kind: Action
    description: "Replace the remaining survey with the on-board autonomy's proposal."
  UpdateCommandedWaypoints:
    kind: Action
    description: "Replace the remaining survey with the operator's waypoints (oldest update first)."
  MissionSynchronised:
    kind: Condition
    description: No operator command or autonomy proposal is waiting to be applied to the mission.
  NoAutonomyWaypoints: {kind: Condition, description: The on-board autonomy proposes no new survey.}
  NoCommandedWaypoints: {kind: Condition, description: No operator waypoint update is waiting.}
  NoGoToSurfaceCommand: {kind: Condition, description: No operator surface command is waiting.}
