<root BTCPP_format="4">
  <BehaviorTree ID="Broken">
    <Sequence>
      <AlwaysSuccess/>
  </BehaviorTree>
</root>
