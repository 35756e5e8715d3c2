# The operator aborts the mission mid-survey with an acoustic "abort" (issue 24): the safety
# branch reads it, the abort latches and the abort branch brings the vehicle up.
name: operator_abort
description: the operator aborts the mission during the survey
seed: 1
time_limit: 5400            # s
step: 0.1                   # s

vehicle:
  start: {x: 10, y: 5, depth: 0, heading: 0}
  cruise_speed: 1.5
  calibration_time: 60
  battery: {initial: 0.95, capacity_wh: 1000, hotel_w: 20, payload_w: 15, drag_w: 30}

world:
  ship: {x: 0, y: 0, stand_off: 50}
  bathymetry:
    depth: 40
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
  - kind: go
    when: {at_surface: true, ship_distance_gt: 50}
    delay: 10
    retry: 30
  - kind: continue
    when: {depth_gt: 9, compass_calibrated: true, payload_on: true}
    delay: 20
    retry: 60
  - kind: abort
    when: {waypoint_reached: 3}
    delay: 20
    retry: 60

faults: []
