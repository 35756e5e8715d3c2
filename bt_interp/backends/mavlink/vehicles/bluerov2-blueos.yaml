# A BlueROV2 on BlueOS (Navigator or Pixhawk, ArduSub 4.1 or later), reached through a BlueOS
# MAVLink endpoint (docs/mavlink.md, "A BlueROV2 on BlueOS"):
#   btrun ... --backend mavlink --connect udpin:0.0.0.0:14551 --vehicle-config bluerov2-blueos
# Not flown by this project's tests (no vehicle here): check each line on yours, in a tank first.
target_system: 1
target_component: 1
system_id: 255              # MAV_GCS_SYSID / SYSID_MYGCS: the ground station ArduSub's failsafe watches
component_id: 190
depth: scaled_pressure2     # the Bar30/Bar02 on the I2C bus: ArduSub's depth sensor
ground_pressure: auto       # BARO2_GND_PRESS, calibrated at boot at the surface
battery: battery_status     # the Power Sense Module (BATT_MONITOR 4)
leak: any                   # the SOS leak probes: "Leak Detected" (FS_LEAK_ENABLE)
altitude: distance_sensor   # a Ping sonar through BlueOS (DISTANCE_SENSOR, orientation 25)
drop_weight: none           # a BlueROV2 has no drop weight: the tree's abort ascends under power
payload: {relay: 0}         # wire the payload to RELAY1 (RELAY1_FUNCTION 1 and a pin), or say none
compass_calibration: skip   # calibrate on deck, disarmed (QGroundControl / BlueOS)
motion: guided              # GUIDED needs a position estimate: a DVL (or GPS at the surface)
connect_timeout: 15.0
ready_timeout: 120.0
command_timeout: 1.5        # a tether and a router add latency
command_budget: 10.0
link_timeout: 3.0
