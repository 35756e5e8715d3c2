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
  <TreeNodesModel>
    <Action ID="GoToTargetWaypoint">
      <input_port name="tolerance" type="double" default="{waypoint_tolerance}"/>
      <description>Steer to the target waypoint at the mission's depth or altitude (following the plan as it changes); done within tolerance (m).  Fails when there is no target.</description>
    </Action>
    <Action ID="UpdateTargetWaypoint">
      <description>Make the next waypoint the target.  Stays RUNNING for the tick it advances: the execution is not finished until MissionComplete holds (the PPA's postcondition).</description>
    </Action>
    <Condition ID="AtTargetWaypoint">
      <input_port name="tolerance" type="double" default="{waypoint_tolerance}"/>
      <description>Within tolerance (m) of the target waypoint.</description>
    </Condition>
    <Condition ID="MissionComplete">
      <description>Every waypoint of the current plan has been visited (or the operator called the vehicle up).</description>
    </Condition>
  </TreeNodesModel>
</root>
