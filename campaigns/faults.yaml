# Every fault type injected in each mission phase of the paper's nominal survey.
#
#   btrun campaign trees/auv_mission.xml --plan campaigns/faults.yaml -j 2
#
# 11 fault kinds x 5 phases, plus one fault-free run: 56 runs of up to 90 simulated
# minutes each (under a minute of wall time on 2 cores).  The paper's trees (auv_mission.xml and
# general_mission.xml) pass every run; trees/fragile_mission.xml (safety under a plain Sequence)
# fails 43 of them: it fails surfaces_after_abort and aborts_within for faults injected during the
# long survey legs, and no_timeout when a stuck propeller leaves it steering for a waypoint it
# cannot reach (abort_latched, weight_dropped, no_seabed_contact and no_collision too, for faults it
# never notices); surfaced_after_abort is n/a in its runs (it never latches the abort, so there is
# no abort to surface after).
name: faults
description: every fault type in each mission phase
base: nominal                # scenarios/nominal.yaml
seed: 2018
limits:
  sim_time: 5400             # s per run
  wall_time: 120             # s per run

# when each injection happens (scenario conditions; see docs/campaigns.md)
phases:
  transit:          {when: {at_surface: true, ship_distance_gt: 25}}            # leaving the ship
  preparation:      {when: {message_delivered: go, depth_gt: 2}}                # diving, compass, payload
  survey_start:     {when: {message_delivered: continue}, delay: 5}             # first survey leg begins
  mid_leg:          {when: {waypoint_reached: 2}, delay: 60}                    # in the middle of a long leg
  replanned_survey: {when: {message_delivered: waypoints}, delay: 120}          # following the operator's update

faults:
  kinds: [none, leak, prop_stuck, actuator_stuck, cannot_ascend, cannot_descend, over_depth, under_altitude, obstacle, low_battery, sensor_dropout, comms_loss]  # leak, prop_stuck, actuator_stuck, cannot_ascend, ... comms_loss
  inject: [transit, preparation, survey_start, mid_leg, replanned_survey]
  params:                    # as in the shipped one-fault scenarios (scenarios/fault_*.yaml)
    actuator_stuck: {turn_rate: 0.02}
    cannot_ascend: {sink_rate: 0.1}
    cannot_descend: {rise_rate: 0.2}
    over_depth: {sink_rate: 0.8, clears_after: 60}
    under_altitude: {altitude: 0.5, radius: 400}      # wide enough that a vehicle at the surface meets it
    obstacle: {distance: 15, radius: 5, clears_after: 300}
    low_battery: {level: 0.1}
    sensor_dropout: {sensor: altitude, clears_after: 120}
    comms_loss: {channel: acoustic, clears_after: 300}

# the faults that call for the irreversible drop weight (issue 24: a low battery and under altitude
# are answered by a powered ascent, so `weight_dropped` does not apply to them)
weight_drop_faults: [leak, prop_stuck, actuator_stuck, cannot_ascend, cannot_descend, over_depth]

properties:
  - finalises_without_fault
  - surfaces_after_abort: {within: 180}
  - abort_latched
  - weight_dropped
  - no_action_after_abort
  - no_plugin_error
  - no_collision
  - no_seabed_contact
  - aborts_within: {ticks: 1}    # of the fault showing in the vehicle's readings
  - no_timeout
  - surfaced_after_abort: {within: 180}
