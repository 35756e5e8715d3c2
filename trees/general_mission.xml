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
        <PerformSafetyAction/>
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
</root>
