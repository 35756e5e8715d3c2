<?xml version="1.0" encoding="UTF-8"?>
<!-- System preparation (paper, Fig. "sbt"): keep away from the ship, wait for go, calibrate
     the compass, payload on, go to target depth, wait for continue.  Skipped as a whole once
     the continue command has been received. -->
<root BTCPP_format="4">
  <BehaviorTree ID="Preparation">
    <ReactiveFallback name="Preparation">
      <ContinueCommandReceived/>
      <ReactiveSequence name="Prepare">
        <ReactiveFallback name="KeepAway">
          <AwayFromShip/>
          <KeepDistance margin="10"/>
        </ReactiveFallback>
        <ReactiveFallback name="Go">
          <GoCommandReceived/>
          <WaitForGo/>
        </ReactiveFallback>
        <ReactiveFallback name="Compass">
          <CompassCalibrated/>
          <CalibrateCompass/>
        </ReactiveFallback>
        <ReactiveFallback name="Payload">
          <PayloadOn/>
          <TurnOnPayload/>
        </ReactiveFallback>
        <ReactiveFallback name="Depth">
          <AtTargetDepth/>
          <AdjustDepth/>
        </ReactiveFallback>
        <ReactiveFallback name="Continue">
          <ContinueCommandReceived/>
          <WaitForContinue/>
        </ReactiveFallback>
      </ReactiveSequence>
    </ReactiveFallback>
  </BehaviorTree>
  <TreeNodesModel>
    <Action ID="AdjustDepth">
      <input_port name="tolerance" type="double" default="{depth_tolerance}"/>
      <description>Go to the target depth (or altitude), diving on the way to the target waypoint (an AUV needs way on to dive); loiter down when there is no waypoint.</description>
    </Action>
    <Action ID="CalibrateCompass">
      <description>Run the in-water compass calibration; done when the vehicle reports it calibrated.</description>
    </Action>
    <Action ID="KeepDistance">
      <input_port name="ship" type="std::vector&lt;double&gt;" default="{ship}"/>
      <input_port name="stand_off" type="double" default="{stand_off}"/>
      <input_port name="margin" type="double" default="10.0"/>
      <description>Transit radially away from the ship, at the current depth, to stand_off + margin (m).</description>
    </Action>
    <Action ID="TurnOnPayload">
      <description>Power the payload on; done when the vehicle reports it on.</description>
    </Action>
    <Action ID="WaitForContinue">
      <description>Hold at depth until the operator's acoustic *continue* arrives; take it off the queue.</description>
    </Action>
    <Action ID="WaitForGo">
      <description>Wait at the surface for the operator's *go* (Wi-Fi reaches only a surfaced vehicle): a vehicle below the surface climbs back first; take the go off the queue.</description>
    </Action>
    <Condition ID="AtTargetDepth">
      <input_port name="tolerance" type="double" default="{depth_tolerance}"/>
      <description>Within tolerance (m) of target_depth, or of target_altitude when the mission has one.</description>
    </Condition>
    <Condition ID="AwayFromShip">
      <input_port name="ship" type="std::vector&lt;double&gt;" default="{ship}"/>
      <input_port name="stand_off" type="double" default="{stand_off}"/>
      <description>At least stand_off (m) from the ship.</description>
    </Condition>
    <Condition ID="CompassCalibrated">
      <description>The compass has been calibrated in the water.</description>
    </Condition>
    <Condition ID="ContinueCommandReceived">
      <description>The operator's acoustic *continue* has been received (latched).</description>
    </Condition>
    <Condition ID="GoCommandReceived">
      <description>The operator's *go* (Wi-Fi, at the surface) has been received (latched).</description>
    </Condition>
    <Condition ID="PayloadOn">
      <description>The science payload is powered.</description>
    </Condition>
  </TreeNodesModel>
</root>
