# A short mission for the campaign tests: three waypoints at 5 m, about 3 simulated minutes.
name: mini
description: three close waypoints at 5 m depth
seed: 3
time_limit: 600
step: 0.1
vehicle:
  start: {x: 0, y: 0, depth: 0, heading: 0}
  cruise_speed: 1.5
world:
  ship: {x: -20, y: 0, stand_off: 10}
  bathymetry: {depth: 30}
  current: {north: 0.0, east: 0.0}
mission:
  target_depth: 5
  survey:
    waypoints: [[60, 0], [60, 60], [0, 60]]
  waypoint_tolerance: 2
  max_depth: 20
  min_altitude: 1
comms:
  acoustic: {range: 2000, latency: 2.0, jitter: 1.0, loss: 0.1}
messages: []
faults: []
