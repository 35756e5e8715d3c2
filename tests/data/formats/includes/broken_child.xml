<root BTCPP_format="4">
  <include path="sub/broken.xml"/>
  <BehaviorTree ID="Main">
    <AlwaysSuccess/>
  </BehaviorTree>
</root>
