<root BTCPP_format="4">
  <BehaviorTree ID="Surface">
    <GoToSurface/>
  </BehaviorTree>
</root>
