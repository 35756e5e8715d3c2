# Issue 24: a leak while the vehicle is submerged beside the ship (the paper's start).  The
# ship has a hull (world.ship.radius, 25 m by default): the abort drives clear of it first,
# while it still has propulsion, then drops the weight and surfaces outside the footprint.
name: leak_beside_ship
description: a leak while submerged beside the ship
seed: 1
time_limit: 5400            # s
step: 0.1                   # s

vehicle:
  start: {x: 4, y: 3, depth: 8, heading: 0}
  cruise_speed: 1.5
  calibration_time: 60
  battery: {initial: 0.95, capacity_wh: 1000, hotel_w: 20, payload_w: 15, drag_w: 30}

world:
  ship: {x: 0, y: 0, stand_off: 50, radius: 25}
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

faults:
  - kind: leak
    at: 1
