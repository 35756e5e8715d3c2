name: mini-faults
base: mini.yaml
seed: 7
limits: {sim_time: 400, wall_time: 30}
phases:
  first_leg: {when: {depth_gt: 4}, delay: 5}
  second_leg: {when: {waypoint_reached: 1}, delay: 10}
faults:
  kinds: [none, leak, prop_stuck]
  inject: [first_leg, second_leg]
properties:
  - finalises_without_fault
  - surfaces_after_abort: {within: 60}
  - abort_latched
  - weight_dropped
  - no_action_after_abort
  - no_plugin_error
  - stays_near_ship
