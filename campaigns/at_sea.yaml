# Issue 24's cases at sea, across seeds: the paper's nominal survey with
#   - no fault (in 40 m of water and in 150 m, deeper than the altimeter's range),
#   - a leak whose drop weight does not release (the abort surfaces under power),
#   - a blind sonar while an obstacle appears on the path (no collision),
#   - the acoustic link lost for good before the continue (the wait has a limit: surface and wait),
#   - a low battery (a powered ascent, the weight kept).
#
#   btrun campaign trees/auv_mission.xml --plan campaigns/at_sea.yaml -j 2
#
# 5 cases x 4 draws: 20 runs.  The paper's trees (auv_mission.xml, general_mission.xml) pass
# every run; trees/fragile_mission.xml (safety under a plain Sequence) fails 16: surfaces_after_abort,
# abort_latched and aborts_within (the leak and the low battery during the survey go unnoticed),
# no_collision (the obstacle met blind) and no_timeout (it waits for a continue that never comes).  The other cases of the issue (operator abort, strong current, leak beside the ship,
# low battery far out) are shipped scenarios flown by tests/test_at_sea.py.
name: at_sea
description: issue 24's cases across seeds
base: nominal                # scenarios/nominal.yaml
seed: 2024
limits:
  sim_time: 5400             # s per run
  wall_time: 120             # s per run

grid:
  faults:                    # each value replaces the base scenario's fault list
    - []
    - - {kind: drop_weight_stuck, when: {waypoint_reached: 2}, delay: 60, mode: refused}
      - {kind: leak, when: {waypoint_reached: 2}, delay: 60}
    - - {kind: sensor_dropout, sensor: sonar, when: {waypoint_reached: 3}, delay: 30, clears_after: 120}
      - {kind: obstacle, when: {waypoint_reached: 3}, delay: 40, distance: 15, radius: 5, clears_after: 300}
    - - {kind: comms_loss, channel: acoustic, when: {depth_gt: 5}}
    - - {kind: low_battery, when: {waypoint_reached: 1}, delay: 60, level: 0.1}

samples:
  count: 4
  seed: 24
  vary:
    world.current.north: {uniform: [-0.1, 0.1]}       # m/s
    world.current.east: {uniform: [-0.1, 0.1]}        # m/s
    comms.acoustic.loss: {uniform: [0.0, 0.3]}        # share of messages lost
    world.bathymetry.depth: {choice: [40, 150]}       # m: 150 is beyond the altimeter's 100 m

properties:
  - finalises_without_fault
  - surfaces_after_abort: {within: 180}
  - abort_latched
  - no_action_after_abort
  - no_plugin_error
  - no_collision
  - no_seabed_contact
  - aborts_within: {ticks: 1}
  - no_timeout
  - surfaced_after_abort: {within: 180}
