# The nominal survey flown on dead reckoning that drifts (issue 24): submerged, the position
# estimate drifts by 0.5 % of the distance travelled; only the GPS fix at the surface resets it.
# The tree steers by the estimate and believes it visits all 12 waypoints; at the true position
# the vehicle comes within the 1.5 m tolerance of 1 of them (the misses grow past 12 m), so the
# verdict is "mission finalised, 11 of 12 waypoints missed" and btrun exits 5 (docs/auv-mission.md).
#
#   btrun trees/auv_mission.xml --sim --scenario nav_drift
#
# The nominal scenario without the operator's waypoint update (which waits for the 4th waypoint
# reached, and that never comes here).
name: nav_drift
description: nominal lawnmower survey on drifting dead reckoning (0.5 % of distance travelled)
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
faults: []

sensing:
  navigation:
    drift: 0.005            # m of position error per m travelled submerged
    drift_heading: -2.3     # rad clockwise from north (about south-west)
    fix_at_surface: true    # a GPS fix at the surface resets the estimate
