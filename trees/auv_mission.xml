<?xml version="1.0" encoding="UTF-8"?>
<!-- The paper's AUV mission BT (Sprague et al. 2018, Fig. "sbt"), structured as the general
     mission-critical BT (Fig. "gbt"): a memoryless (reactive) sequence of five
     postcondition-precondition-action modules in priority order, so safety is re-checked on
     every tick and halts whatever the vehicle was doing.
     Fly it in the simulator: see docs/auv-mission.md. -->
<root BTCPP_format="4" main_tree_to_execute="AUVMission">
  <include path="auv/safety.xml"/>
  <include path="auv/preparation.xml"/>
  <include path="auv/synchronisation.xml"/>
  <include path="auv/execution.xml"/>
  <include path="auv/finalisation.xml"/>
  <BehaviorTree ID="AUVMission">
    <ReactiveSequence name="AUVMission">
      <SubTree ID="Safety" _autoremap="true"/>
      <SubTree ID="Preparation" _autoremap="true"/>
      <SubTree ID="Synchronisation" _autoremap="true"/>
      <SubTree ID="Execution" _autoremap="true"/>
      <SubTree ID="Finalisation" _autoremap="true"/>
    </ReactiveSequence>
  </BehaviorTree>
</root>
