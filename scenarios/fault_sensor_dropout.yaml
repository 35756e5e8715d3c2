# Fault scenario: sensor dropout.
# The altimeter loses bottom lock while the vehicle follows the seabed at
# constant altitude; it comes back after two minutes.
name: fault_sensor_dropout
description: the altimeter loses bottom lock for two minutes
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
    depth: 22
    slope: {north: 0.005, east: 0.0}
  current: {north: 0.05, east: 0.03}

mission:
  target_altitude: 8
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

faults:
  - kind: sensor_dropout
    when: {waypoint_reached: 1}
    delay: 60
    sensor: altitude
    clears_after: 120
