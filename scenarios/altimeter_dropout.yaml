# Issue 15: the altimeter fails for good over a seabed that rises along the survey, with the
# mission flying at constant altitude.  Holding the last depth blind would put the vehicle
# on the seabed; the paper's tree climbs to the safe depth and aborts after the grace period.
name: altimeter_dropout
description: the altimeter fails for good over a rising seabed (altitude mode)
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
    depth: 30
    slope: {north: -0.04, east: 0.0}   # 30 m at the ship, 10 m at 500 m north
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
    delay: 20
    sensor: altitude
