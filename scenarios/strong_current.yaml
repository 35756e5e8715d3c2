# Issue 24: a current stronger than the vehicle (1.8 m/s east; it cruises at 1.5 m/s) sweeps it
# off the survey.  Each leg has a time budget from its distance and the speed (x
# leg_time_factor, + leg_time_margin): when the first leg's runs out, the tree aborts and
# surfaces under power, long before the scenario's time limit.
name: strong_current
description: a 1.8 m/s cross current the vehicle cannot stem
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
  current: {north: 0.0, east: 1.8}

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
