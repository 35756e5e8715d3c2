# Issue 24: the nominal survey in 150 m of water, deeper than the altimeter's 100 m range.  The
# altimeter never has bottom lock at 10 m depth: with bottom_lock_required auto (the default)
# that is deep water, not a failure, and the healthy mission finalises.
name: deep_water
description: the nominal survey in 150 m of water (no bottom lock at 10 m)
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
    depth: 150              # m: the altimeter (100 m range) never reaches the seabed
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

faults: []
