# Issue 24: the acoustic link goes down for good while the vehicle waits at depth for the
# operator's continue.  The wait has a limit (operator_wait_limit, 900 s by default): then the
# tree surfaces (lost comms: surface and wait, where Wi-Fi reaches it) without dropping the weight.
name: comms_lost_for_good
description: the acoustic link is lost for good before the continue
seed: 1
time_limit: 5400            # s
step: 0.1                   # s

vehicle:
  start: {x: 10, y: 5, depth: 0, heading: 0}
  cruise_speed: 1.5         # m/s (REMUS 100 class)
  max_speed: 2.5
  calibration_time: 60      # s for the in-water compass calibration
  battery: {initial: 0.95, capacity_wh: 1000, hotel_w: 20, payload_w: 15, drag_w: 30}

world:
  ship: {x: 0, y: 0, stand_off: 50}
  bathymetry:
    depth: 40               # m at the origin
    slope: {north: 0.01, east: 0.0}
    hills:
      - {x: 350, y: 60, radius: 60, height: 12}
  current: {north: 0.05, east: 0.03}

mission:
  target_depth: 10
  survey:
    lawnmower: {origin: [100, -100], length: 500, width: 200, spacing: 40, heading: 0}
  waypoint_tolerance: 1.5
  depth_tolerance: 0.5
  max_depth: 20
  min_altitude: 2
  min_battery: 0.15

comms:
  wifi: {range: 1000, latency: 0.5}
  acoustic: {range: 2000, latency: 2.0, jitter: 2.0, loss: 0.1}

messages:
  # the operator clears the dive once the vehicle waits at the stand-off distance
  - kind: go
    when: {at_surface: true, ship_distance_gt: 50}
    delay: 10
    retry: 30
  # ...and the survey once it holds at depth with the payload on
  - kind: continue
    when: {depth_gt: 9, compass_calibrated: true, payload_on: true}
    delay: 20
    retry: 60
  # mid-survey the operator moves the rest of the survey over the hill
  - kind: waypoints
    when: {waypoint_reached: 4}
    delay: 5
    retry: 60
    survey:
      lawnmower: {origin: [400, -20], length: 250, width: 120, spacing: 40, heading: 0}

faults:
  - kind: comms_loss
    when: {depth_gt: 5}
    channel: acoustic
