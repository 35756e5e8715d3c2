<root BTCPP_format="4" main_tree_to_execute="Mission">
  <!-- The paper's shape in miniature: safety re-checked every tick (reactive root) -->
  <BehaviorTree ID="Mission">
    <ReactiveSequence name="root">
      <ReactiveFallback name="Safety">
        <ReactiveSequence name="safe">
          <MiniMissionNotAborted/>
          <MiniVehicleHealthy/>
        </ReactiveSequence>
        <Sequence name="abort">
          <MiniSetMissionAbort/>
          <MiniDropWeight/>
          <MiniSurfaceAndWait/>
        </Sequence>
      </ReactiveFallback>
      <Sequence name="Execution">
        <MiniGoToWaypoint index="0"/>
        <MiniGoToWaypoint index="1"/>
        <MiniGoToWaypoint index="2"/>
      </Sequence>
      <MiniSurface name="Finalisation"/>
    </ReactiveSequence>
  </BehaviorTree>
</root>
