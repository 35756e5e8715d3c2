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
  <TreeNodesModel>
    <Action ID="GoToSurface">
      <description>Rise to the surface; done at the surface.  A queued operator surface command is served by this (the mission is then complete: `surface_commanded`).</description>
    </Action>
    <Action ID="ShutdownPayload">
      <description>Power the payload off; done when the vehicle reports it off.</description>
    </Action>
    <Condition ID="AtSurface">
      <description>The vehicle is at the surface.</description>
    </Condition>
    <Condition ID="MissionFinalised">
      <description>The mission is complete, the vehicle at the surface and the payload off.</description>
    </Condition>
    <Condition ID="PayloadOff">
      <description>The payload is not powered.</description>
    </Condition>
  </TreeNodesModel>
</root>
