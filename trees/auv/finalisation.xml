<?xml version="1.0" encoding="UTF-8"?>
<!-- Mission finalisation (paper, Fig. "sbt"): go to the surface, turn the payload off. -->
<root BTCPP_format="4">
  <BehaviorTree ID="Finalisation">
    <ReactiveFallback name="Finalisation">
      <MissionFinalised/>
      <ReactiveSequence name="Finalise">
        <ReactiveFallback name="Surface">
          <AtSurface/>
          <GoToSurface/>
        </ReactiveFallback>
        <ReactiveFallback name="SwitchOffPayload">
          <PayloadOff/>
          <ShutdownPayload/>
        </ReactiveFallback>
      </ReactiveSequence>
    </ReactiveFallback>
  </BehaviorTree>
</root>
