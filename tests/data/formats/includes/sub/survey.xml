<root BTCPP_format="4">
  <include path="surface.xml"/>
  <BehaviorTree ID="Survey">
    <GoToDepth depth="{depth}"/>
  </BehaviorTree>
  <TreeNodesModel>
    <Action ID="GoToDepth">
      <input_port name="depth" type="double">target depth [m]</input_port>
    </Action>
  </TreeNodesModel>
</root>
