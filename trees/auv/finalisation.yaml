# Behaviour tree (bt_interp YAML form of BT.CPP v4; see docs/yaml-format.md)
btcpp_format: 4
trees:
  Finalisation:
    ReactiveFallback:
      name: Finalisation
      children:
        - MissionFinalised
        - ReactiveSequence:
            name: Finalise
            children:
              - ReactiveFallback:
                  name: Surface
                  children:
                    - AtSurface
                    - GoToSurface
              - ReactiveFallback:
                  name: SwitchOffPayload
                  children:
                    - PayloadOff
                    - ShutdownPayload
models:
  GoToSurface:
    kind: Action
    description: "Rise to the surface; done at the surface.  A queued operator surface command is served by this (the mission is then complete: `surface_commanded`)."
  ShutdownPayload:
    kind: Action
    description: "Power the payload off; done when the vehicle reports it off."
  AtSurface: {kind: Condition, description: The vehicle is at the surface.}
  MissionFinalised:
    kind: Condition
    description: "The mission is complete, the vehicle at the surface and the payload off."
  PayloadOff: {kind: Condition, description: The payload is not powered.}
