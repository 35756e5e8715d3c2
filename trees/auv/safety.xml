<?xml version="1.0" encoding="UTF-8"?>
<!-- Safety (paper, Fig. "sbt"): abort on the operator's abort command, on inability to ascend/descend, actuator or propeller
     problems, leaks, over depth, under altitude (or no altimeter reading for longer than the
     grace period) or a flat battery: latch the abort, clear the ship, surface in proportion (a
     powered ascent unless a leak, the loss of depth control or over depth calls for the drop
     weight; the weight; by force if that fails), make for the recovery point after a low
     battery, and stay there.
     Without bottom lock, climb to the safe depth until the lock is back.  Then obstacle safety:
     avoid obstacles on the way. -->
<root BTCPP_format="4">
  <BehaviorTree ID="Safety">
    <ReactiveSequence name="Safety">
      <ReactiveFallback name="SafeOrAbort">
        <ReactiveSequence name="SafetyChecks">
          <MissionNotAborted/>
          <AbleToAscend/>
          <AbleToDescend/>
          <ActuatorOperational/>
          <PropOperational/>
          <NoLeaks/>
          <DepthOkay/>
          <AltitudeOkay/>
          <BatteryOkay/>
          <NoAbortCommand/>
          <TimeBudgetOkay/>
        </ReactiveSequence>
        <Sequence name="AbortMission">
          <SetMissionAbort/>
          <ReactiveFallback name="ClearShip">
            <ClearOfShip/>
            <LeaveShip/>
          </ReactiveFallback>
          <Fallback name="Ascend">
            <ReactiveSequence name="ProportionateAscent">
              <NoDropWeightNeeded/>
              <PoweredAscent/>
            </ReactiveSequence>
            <Sequence name="WeightAscent">
              <DropWeight/>
              <GoToSurface/>
            </Sequence>
            <EmergencySurface/>
          </Fallback>
          <ReturnToRecovery/>
          <WaitForRecovery/>
        </Sequence>
      </ReactiveFallback>
      <ReactiveFallback name="BottomLock">
        <BottomLockOkay/>
        <ClimbToSafeDepth/>
      </ReactiveFallback>
      <ReactiveFallback name="ObstacleSafety">
        <PathObstacleFree/>
        <AvoidObstacles clearance="15"/>
      </ReactiveFallback>
    </ReactiveSequence>
  </BehaviorTree>
  <TreeNodesModel>
    <Action ID="AvoidObstacles">
      <input_port name="clearance" type="double" default="15.0"/>
      <input_port name="tolerance" type="double" default="{waypoint_tolerance}"/>
      <description>Side-step `clearance` m perpendicular to the heading, on the side of the target waypoint (right when it is dead ahead), then hand back to the mission.</description>
    </Action>
    <Action ID="ClimbToSafeDepth">
      <description>Without bottom lock: stop the track and climb to `safe_depth` (blackboard; a shallower vehicle holds its depth).  Never finishes: it runs until the lock is back (BottomLockOkay halts it) or the grace period ends (AltitudeOkay fails: the abort takes over).</description>
    </Action>
    <Action ID="DropWeight">
      <description>Release the drop weight; done once the vehicle reports it released.  Fails when the vehicle reports the release failed (refused), or has not released it within `drop_weight_limit` s (a stuck release): the abort then surfaces under power (EmergencySurface).</description>
    </Action>
    <Action ID="EmergencySurface">
      <description>The last resort of the abort (SMaRC SAM's A_EmergencySurfaceByForce): drive to the surface under power, on a straight course away from the ship; done at the surface.  Never gives up.</description>
    </Action>
    <Action ID="PoweredAscent">
      <description>To the surface under power, keeping the weight: after a low-battery abort on course for the recovery point, else straight up (loitering); done at the surface; fails after `ascent_limit` s (the abort then drops the weight).</description>
    </Action>
    <Action ID="ReturnToRecovery">
      <description>After a low-battery abort, at the surface: make for the recovery point (`recovery_point`, default the ship) until `stand_off` m from it, while the battery holds `return_min_battery`; done there.  After any other abort: done at once (stay where the abort surfaced).</description>
    </Action>
    <Action ID="LeaveShip">
      <description>Drive straight away from the ship at the current depth until ClearOfShip holds; gives up (succeeds) after `leave_ship_limit` s: then the ascent matters more.</description>
    </Action>
    <Action ID="GoToSurface">
      <description>Rise to the surface; done at the surface.  A queued operator surface command is served by this (the mission is then complete: `surface_commanded`).</description>
    </Action>
    <Action ID="SetMissionAbort">
      <description>Latch the mission abort on the blackboard (`mission_aborted` = true), take a queued operator abort off the queue, and record why (`abort_reason`).</description>
    </Action>
    <Action ID="WaitForRecovery">
      <description>Stay at the surface until picked up: never finishes (the operator ends the run).</description>
    </Action>
    <Condition ID="AbleToAscend">
      <description>The buoyancy and fins can make the vehicle rise.</description>
    </Condition>
    <Condition ID="AbleToDescend">
      <description>The buoyancy and fins can make the vehicle dive.</description>
    </Condition>
    <Condition ID="ActuatorOperational">
      <description>No fin/rudder actuator is stuck.</description>
    </Condition>
    <Condition ID="AltitudeOkay">
      <input_port name="min_altitude" type="double" default="{min_altitude}"/>
      <description>At least min_altitude (m) above the seabed (true at the surface).  Without a reading (no bottom lock, a failed altimeter) it fails once the lock has been lost for longer than `bottom_lock_grace` s (blackboard): a missing reading is not a safe one.</description>
    </Condition>
    <Condition ID="BottomLockOkay">
      <description>The altimeter has bottom lock (or the vehicle is at the surface, or the mission does not need the lock: `bottom_lock_required` false).</description>
    </Condition>
    <Condition ID="BatteryOkay">
      <input_port name="min_battery" type="double" default="{min_battery}"/>
      <description>State of charge at least min_battery (a fraction); a missing reading is not okay.</description>
    </Condition>
    <Condition ID="ClearOfShip">
      <description>Surfacing here is clear of the ship: `ship_radius` + `ship_clearance` m from it, or already at the surface, or there is no propulsion to move away with (the ascent then comes first).</description>
    </Condition>
    <Condition ID="NoDropWeightNeeded">
      <description>Neither the abort's reason (`abort_reason`) nor any check failing now calls for the drop weight (a leak, loss of depth control, over depth): a powered ascent will do.</description>
    </Condition>
    <Condition ID="DepthOkay">
      <input_port name="max_depth" type="double" default="{max_depth}"/>
      <description>Not deeper than max_depth (m); a missing depth reading (stale telemetry, lost link) is not okay.</description>
    </Condition>
    <Condition ID="MissionNotAborted">
      <description>The mission abort has not been set (it is latched: once set, this stays False).</description>
    </Condition>
    <Condition ID="NoAbortCommand">
      <description>No operator abort is waiting (SetMissionAbort takes it off the queue and latches the abort).</description>
    </Condition>
    <Condition ID="TimeBudgetOkay">
      <description>The running mission step is within its time budget (`deadline`): a survey leg (distance and speed, scaled by `leg_time_factor`), the wait for the operator (`operator_wait_limit`), the transit, the dive, the calibration, the final ascent.  Once one runs out this fails: the abort surfaces under power and waits there (lost comms: surface and wait).</description>
    </Condition>
    <Condition ID="NoLeaks">
      <description>No leak sensor reports water in the hull (no reading is not a dry hull).</description>
    </Condition>
    <Condition ID="PathObstacleFree">
      <description>The forward sonar sees nothing on the path and no avoidance manoeuvre is under way.</description>
    </Condition>
    <Condition ID="PropOperational">
      <description>The propeller is not stuck.</description>
    </Condition>
  </TreeNodesModel>
</root>
