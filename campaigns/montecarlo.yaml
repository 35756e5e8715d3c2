# Monte-Carlo: the paper's nominal survey under seeded random conditions, with and
# without a leak in the middle of a survey leg.
#
#   btrun campaign trees/auv_mission.xml --plan campaigns/montecarlo.yaml --dask local:2
#
# 30 draws x {no fault, leak}: 60 runs.  Each draw is the same in both cells (common random
# numbers), so a difference between the cells is the fault's, not the weather's.
name: montecarlo
description: random currents, acoustic loss and latency, seabed depth and sensor noise
base: nominal
seed: 2018
limits:
  sim_time: 5400
  wall_time: 120

faults:
  kinds: [none, leak]
  inject: [mid_leg]

samples:
  count: 30
  seed: 7
  vary:
    world.current.north: {uniform: [-0.15, 0.15]}      # m/s
    world.current.east: {uniform: [-0.15, 0.15]}       # m/s
    comms.acoustic.loss: {uniform: [0.0, 0.4]}         # share of messages lost
    comms.acoustic.latency: {uniform: [1.0, 6.0]}      # s
    world.bathymetry.depth: {uniform: [30.0, 60.0]}    # m at the origin
    vehicle.altitude_noise: {uniform: [0.0, 0.2]}      # m, 1 sigma
    sensing.leak.delay: {uniform: [0.0, 3.0]}          # s, leak sensor detection delay
    sensing.navigation.drift: {uniform: [0.0, 0.002]}  # dead-reckoning error per metre travelled

properties:
  - finalises_without_fault
  - surfaces_after_abort: {within: 180}
  - abort_latched
  - weight_dropped
  - no_action_after_abort
  - no_plugin_error
  - no_collision
  - no_seabed_contact
  - aborts_within: {ticks: 1}
  - no_timeout
  - surfaced_after_abort: {within: 180}
