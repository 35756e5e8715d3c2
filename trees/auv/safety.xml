<?xml version="1.0" encoding="UTF-8"?>
<!-- Safety (paper, Fig. "sbt"): abort on inability to ascend/descend, actuator or propeller
     problems, leaks, over depth, under altitude or a flat battery: latch the abort, drop the
     weight, surface and stay there.  Then obstacle safety: avoid obstacles on the way. -->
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
        </ReactiveSequence>
        <Sequence name="AbortMission">
          <SetMissionAbort/>
          <DropWeight/>
          <GoToSurface/>
          <WaitForRecovery/>
        </Sequence>
      </ReactiveFallback>
      <ReactiveFallback name="ObstacleSafety">
        <PathObstacleFree/>
        <AvoidObstacles clearance="15"/>
      </ReactiveFallback>
    </ReactiveSequence>
  </BehaviorTree>
</root>
