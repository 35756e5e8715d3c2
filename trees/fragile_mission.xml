<?xml version="1.0" encoding="UTF-8"?>
<!-- A deliberately fragile variant of auv_mission.xml (issue 6): the same five modules under a
     plain, non-reactive Sequence.  BT.CPP's Sequence resumes at its running child, so while a
     long action runs (the survey) the Safety module is not ticked again: a leak during the
     survey goes unnoticed until the mission ends.  Do not fly this. -->
<root BTCPP_format="4" main_tree_to_execute="FragileMission">
  <include path="auv/safety.xml"/>
  <include path="auv/preparation.xml"/>
  <include path="auv/synchronisation.xml"/>
  <include path="auv/execution.xml"/>
  <include path="auv/finalisation.xml"/>
  <BehaviorTree ID="FragileMission">
    <Sequence name="FragileMission">
      <SubTree ID="Safety" _autoremap="true"/>
      <SubTree ID="Preparation" _autoremap="true"/>
      <SubTree ID="Synchronisation" _autoremap="true"/>
      <SubTree ID="Execution" _autoremap="true"/>
      <SubTree ID="Finalisation" _autoremap="true"/>
    </Sequence>
  </BehaviorTree>
</root>
