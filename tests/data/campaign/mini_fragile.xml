<root BTCPP_format="4" main_tree_to_execute="Mission">
  <!-- Fragile on purpose: safety under a plain Sequence, so it is not re-checked while a
       waypoint action runs (BT.CPP's Sequence resumes at the running child). -->
  <BehaviorTree ID="Mission">
    <Sequence name="root">
      <Fallback name="Safety">
        <Sequence name="safe">
          <MiniMissionNotAborted/>
          <MiniVehicleHealthy/>
        </Sequence>
        <Sequence name="abort">
          <MiniSetMissionAbort/>
          <MiniDropWeight/>
          <MiniSurfaceAndWait/>
        </Sequence>
      </Fallback>
      <Sequence name="Execution">
        <MiniGoToWaypoint index="0"/>
        <MiniGoToWaypoint index="1"/>
        <MiniGoToWaypoint index="2"/>
      </Sequence>
      <MiniSurface name="Finalisation"/>
    </Sequence>
  </BehaviorTree>
</root>
