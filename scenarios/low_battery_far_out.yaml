# Issue 24: a cell fails 3.5 km out, on the first survey row: the charge drops to 10 % (the
# mission's minimum is 15 %), with several km of range left.  A low battery needs no drop
# weight: the abort is a powered ascent on course for the recovery point (stand_off from the
# ship), and at the surface the vehicle keeps making for it while the battery holds.
name: low_battery_far_out
description: a cell failure 3.5 km from the ship drops the charge to 10 percent
seed: 1
time_limit: 7200            # s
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
    slope: {north: 0.0, east: 0.0}
  current: {north: 0.05, east: 0.03}

mission:
  target_depth: 10
  survey:
    lawnmower: {origin: [3500, -100], length: 500, width: 200, spacing: 40, heading: 0}
  waypoint_tolerance: 1.5
  depth_tolerance: 0.5
  max_depth: 20
  min_altitude: 2
  min_battery: 0.15

comms:
  wifi: {range: 1000, latency: 0.5}
  acoustic: {range: 5000, latency: 2.0, jitter: 2.0, loss: 0.1}

messages:
  - kind: go
    when: {at_surface: true, ship_distance_gt: 50}
    delay: 10
    retry: 30
  - kind: continue
    when: {depth_gt: 9, compass_calibrated: true, payload_on: true}
    delay: 20
    retry: 60

faults:
  - kind: low_battery
    when: {waypoint_reached: 1}
    delay: 60
    level: 0.1
