<?xml version="1.0" encoding="UTF-8"?>
<!-- Mission execution (paper, Fig. "sbt"): go to the next waypoint until all are visited. -->
<root BTCPP_format="4">
  <BehaviorTree ID="Execution">
    <ReactiveFallback name="Execution">
      <MissionComplete/>
      <ReactiveSequence name="FollowWaypoints">
        <ReactiveFallback name="ReachWaypoint">
          <AtTargetWaypoint/>
          <GoToTargetWaypoint/>
        </ReactiveFallback>
        <UpdateTargetWaypoint/>
      </ReactiveSequence>
    </ReactiveFallback>
  </BehaviorTree>
</root>
