# Mission synchronisation (paper, Fig. "sbt"): the survey changes twice.
# The operator sends new waypoints acoustically after the second survey
# waypoint; the new rows pass over an anomaly that the payload detects, and
# the on-board autonomy proposes an alternative survey around it.  The seabed
# comes from a grid file (bathy_small.asc).
name: replan
description: operator and autonomy waypoint updates over a gridded seabed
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
    grid: bathy_small.asc
  current: {north: 0.05, east: 0.03}
  anomaly:
    x: 420
    y: 0
    radius: 25
    threshold: 0.5
    survey:
      lawnmower: {origin: [390, -30], length: 60, width: 60, spacing: 15, heading: 0}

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
  - kind: waypoints
    when: {waypoint_reached: 2}
    delay: 5
    retry: 60
    waypoints: [[600, -40], [250, -40], [250, 0], [600, 0]]

faults: []
