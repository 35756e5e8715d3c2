# Behaviour tree (bt_interp YAML form of BT.CPP v4; see docs/yaml-format.md)
btcpp_format: 4
trees:
  Preparation:
    ReactiveFallback:
      name: Preparation
      children:
        - ContinueCommandReceived
        - ReactiveSequence:
            name: Prepare
            children:
              - ReactiveFallback:
                  name: KeepAway
                  children:
                    - AwayFromShip
                    - KeepDistance: {margin: 10}
              - ReactiveFallback:
                  name: Go
                  children:
                    - GoCommandReceived
                    - WaitForGo
              - ReactiveFallback:
                  name: Compass
                  children:
                    - CompassCalibrated
                    - CalibrateCompass
              - ReactiveFallback:
                  name: Payload
                  children:
                    - PayloadOn
                    - TurnOnPayload
              - ReactiveFallback:
                  name: Depth
                  children:
                    - AtTargetDepth
                    - AdjustDepth
              - ReactiveFallback:
                  name: Continue
                  children:
                    - ContinueCommandReceived
                    - WaitForContinue
models:
  AdjustDepth:
    kind: Action
    description: "Go to the target depth (or altitude), diving on the way to the target waypoint (an AUV needs way on to dive); loiter down when there is no waypoint."
    ports:
      tolerance: {type: double, default: "{depth_tolerance}"}
  CalibrateCompass:
    kind: Action
    description: "Run the in-water compass calibration; done when the vehicle reports it calibrated."
  KeepDistance:
    kind: Action
    description: "Transit radially away from the ship, at the current depth, to stand_off + margin (m)."
    ports:
      ship: {type: "std::vector<double>", default: "{ship}"}
      stand_off: {type: double, default: "{stand_off}"}
      margin: {type: double, default: 10.0}
  TurnOnPayload:
    kind: Action
    description: "Power the payload on; done when the vehicle reports it on."
  WaitForContinue:
    kind: Action
    description: "Hold at depth until the operator's acoustic *continue* arrives; take it off the queue."
  WaitForGo:
    kind: Action
    description: "Wait at the surface for the operator's *go* (Wi-Fi reaches only a surfaced vehicle): a vehicle below the surface climbs back first; take the go off the queue."
  AtTargetDepth:
    kind: Condition
    description: "Within tolerance (m) of target_depth, or of target_altitude when the mission has one."
    ports:
      tolerance: {type: double, default: "{depth_tolerance}"}
  AwayFromShip:
    kind: Condition
    description: At least stand_off (m) from the ship.
    ports:
      ship: {type: "std::vector<double>", default: "{ship}"}
      stand_off: {type: double, default: "{stand_off}"}
  CompassCalibrated: {kind: Condition, description: The compass has been calibrated in the water.}
  ContinueCommandReceived:
    kind: Condition
    description: "The operator's acoustic *continue* has been received (latched)."
  GoCommandReceived:
    kind: Condition
    description: "The operator's *go* (Wi-Fi, at the surface) has been received (latched)."
  PayloadOn: {kind: Condition, description: The science payload is powered.}
