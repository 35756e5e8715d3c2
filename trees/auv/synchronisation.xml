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
</root>
