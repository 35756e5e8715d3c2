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
</root>
