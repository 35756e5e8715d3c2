<?xml version="1.0" encoding="UTF-8"?>
<!-- The paper's general mission-critical BT (Sprague et al. 2018, Fig. "gbt"): a memoryless
     sequence of five postcondition-precondition-action pairs in priority order.  Its leaves
     (plugins/auv.py) run whole modules of the AUV tree, so this flies the same mission:
     see docs/auv-mission.md. -->
<root BTCPP_format="4" main_tree_to_execute="GeneralMission">
  <BehaviorTree ID="GeneralMission">
    <ReactiveSequence name="GeneralMission">
      <ReactiveFallback name="Safety">
        <Safe/>
        <PerformSafetyAction clearance="15"/>
      </ReactiveFallback>
      <ReactiveFallback name="Preparation">
        <ContinueCommandIssued/>
        <DoSystemPreparations margin="10"/>
      </ReactiveFallback>
      <ReactiveFallback name="Synchronisation">
        <MissionSynchronised/>
        <UpdateMission/>
      </ReactiveFallback>
      <ReactiveFallback name="Execution">
        <MissionComplete/>
        <ExecuteMission/>
      </ReactiveFallback>
      <ReactiveFallback name="Finalisation">
        <MissionFinalised/>
        <FinaliseMission/>
      </ReactiveFallback>
    </ReactiveSequence>
  </BehaviorTree>
  <TreeNodesModel>
    <Action ID="DoSystemPreparations">
      <input_port name="ship" type="std::vector&lt;double&gt;" default="{ship}"/>
      <input_port name="stand_off" type="double" default="{stand_off}"/>
      <input_port name="margin" type="double" default="10.0"/>
      <input_port name="depth_tolerance" type="double" default="{depth_tolerance}"/>
      <description>Keep away from the ship, wait for go, calibrate the compass, payload on, go to the target depth, wait for continue: each step only when its condition does not hold.</description>
    </Action>
    <Action ID="ExecuteMission">
      <input_port name="tolerance" type="double" default="{waypoint_tolerance}"/>
      <description>Visit the plan's waypoints in order (the plan may change while it runs).</description>
    </Action>
    <Action ID="FinaliseMission">
      <description>Surface, then power the payload off.</description>
    </Action>
    <Action ID="PerformSafetyAction">
      <input_port name="max_depth" type="double" default="{max_depth}"/>
      <input_port name="min_altitude" type="double" default="{min_altitude}"/>
      <input_port name="min_battery" type="double" default="{min_battery}"/>
      <input_port name="clearance" type="double" default="15.0"/>
      <input_port name="tolerance" type="double" default="{waypoint_tolerance}"/>
      <description>Re-decided every tick, in the safety module's priority order: when a health or envelope check fails, latch the abort, drop the weight, surface and stay there (never finishes); else climb to the safe depth while the altimeter has no bottom lock; else avoid an obstacle on the path.  Done when none is needed.</description>
    </Action>
    <Action ID="UpdateMission">
      <description>Apply what is waiting: a surface command ends the survey; waypoint updates from the operator, then from the on-board autonomy, replace the plan.</description>
    </Action>
    <Condition ID="ContinueCommandIssued">
      <description>The operator's *continue* has been received (latched).</description>
    </Condition>
    <Condition ID="MissionComplete">
      <description>Every waypoint of the current plan has been visited (or the operator called the vehicle up).</description>
    </Condition>
    <Condition ID="MissionFinalised">
      <description>The mission is complete, the vehicle at the surface and the payload off.</description>
    </Condition>
    <Condition ID="MissionSynchronised">
      <description>No operator command or autonomy proposal is waiting to be applied to the mission.</description>
    </Condition>
    <Condition ID="Safe">
      <input_port name="max_depth" type="double" default="{max_depth}"/>
      <input_port name="min_altitude" type="double" default="{min_altitude}"/>
      <input_port name="min_battery" type="double" default="{min_battery}"/>
      <description>Not aborted, every health and envelope check of the AUV safety module passes, the altimeter has bottom lock and the path is free of obstacles.</description>
    </Condition>
  </TreeNodesModel>
</root>
