<?xml version="1.0" encoding="UTF-8"?>
<!-- Mission synchronisation (paper, Fig. "sbt"): go to the surface if commanded; update the
     waypoints if the operator sent new ones acoustically or the on-board autonomy proposes
     an alternative survey from its sensor data. -->
<root BTCPP_format="4">
  <BehaviorTree ID="Synchronisation">
    <ReactiveFallback name="Synchronisation">
      <MissionSynchronised/>
      <ReactiveSequence name="Synchronise">
        <ReactiveFallback name="SurfaceCommand">
          <NoGoToSurfaceCommand/>
          <GoToSurface/>
        </ReactiveFallback>
        <ReactiveFallback name="OperatorWaypoints">
          <NoCommandedWaypoints/>
          <UpdateCommandedWaypoints/>
        </ReactiveFallback>
        <ReactiveFallback name="AutonomyWaypoints">
          <NoAutonomyWaypoints/>
          <UpdateAutonomyWaypoints/>
        </ReactiveFallback>
      </ReactiveSequence>
    </ReactiveFallback>
  </BehaviorTree>
  <TreeNodesModel>
    <Action ID="GoToSurface">
      <description>Rise to the surface; done at the surface.  A queued operator surface command is served by this (the mission is then complete: `surface_commanded`).</description>
    </Action>
    <Action ID="UpdateAutonomyWaypoints">
      <description>Replace the remaining survey with the on-board autonomy's proposal.</description>
    </Action>
    <Action ID="UpdateCommandedWaypoints">
      <description>Replace the remaining survey with the operator's waypoints (oldest update first).</description>
    </Action>
    <Condition ID="MissionSynchronised">
      <description>No operator command or autonomy proposal is waiting to be applied to the mission.</description>
    </Condition>
    <Condition ID="NoAutonomyWaypoints">
      <description>The on-board autonomy proposes no new survey.</description>
    </Condition>
    <Condition ID="NoCommandedWaypoints">
      <description>No operator waypoint update is waiting.</description>
    </Condition>
    <Condition ID="NoGoToSurfaceCommand">
      <description>No operator surface command is waiting.</description>
    </Condition>
  </TreeNodesModel>
</root>
