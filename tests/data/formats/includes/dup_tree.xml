<root BTCPP_format="4">
  <include path="sub/surface.xml"/>
  <BehaviorTree ID="Surface">
    <AlwaysSuccess/>
  </BehaviorTree>
</root>
