# ArduSub SITL as ../shared/ardusub/run-sitl.sh starts it (ArduSub V4.7.0-dev, the vectored
# BlueROV2 frame, ArduPilot's sub.parm).  Every value below was checked against that SITL
# (docs/mavlink.md, "What ArduSub SITL does"):  btrun ... --vehicle-config ardusub-sitl
target_system: 1
target_component: 1
system_id: 255              # MAV_GCS_SYSID is 255: btrun is the ground station its failsafe watches
component_id: 190
depth: scaled_pressure2     # the external barometer ArduSub takes its depth from
ground_pressure: auto       # BARO2_GND_PRESS (Pa), with BARO_SPEC_GRAV for the water's density
battery: battery_status     # BATT_MONITOR 4 (analog voltage and current)
leak: any                   # "Leak Detected" STATUSTEXT from the vehicle, or the SYS_STATUS water bit
altitude: distance_sensor   # DISTANCE_SENSOR (RNGFND1, 0.2-30 m); RANGEFINDER reports beyond its range too
# sub.parm configures RELAY1 (RELAY1_FUNCTION 1, pin 13): DO_SET_RELAY 0 is accepted, 1 FAILS.
payload: {relay: 0}
# No drop weight on a BlueROV2; SERVO12 is a free output (SERVO12_FUNCTION 0) that DO_SET_SERVO
# accepts, a stand-in.  (SERVO10 is the camera mount: "Channel 10 is already in use".)
drop_weight: {servo: 12, pwm: 1900, off_pwm: 1100}
# ArduSub calibrates the compass only disarmed ("Disarm to allow compass calibration"), a job for
# the deck: the tree's in-water calibration is reported done.
compass_calibration: skip
motion: guided              # depth, hold and waypoints all by GUIDED position targets: no mode flapping
params:
  FS_GCS_ENABLE: 4          # lost ground station: SURFACE (sub.parm leaves 2, disarm)
  FS_LEAK_ENABLE: 2         # leak: SURFACE as well as the warning (default 1, warn only)
connect_timeout: 30.0
ready_timeout: 90.0         # SITL's EKF needs about 40 vehicle seconds for a GPS position
command_timeout: 1.0
command_budget: 10.0
