<root BTCPP_format="4">
  <include path="nowhere/gone.xml"/>
  <include ros_pkg="my_pkg" path="trees/x.xml"/>
  <BehaviorTree ID="Main">
    <AlwaysSuccess/>
  </BehaviorTree>
</root>
