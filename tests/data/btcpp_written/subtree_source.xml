<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence name="seq">
      <Script code="x := 1"/>
      <SubTree ID="Sub" value="{x}" _autoremap="true"/>
      <RetryUntilSuccessful num_attempts="2"><AlwaysSuccess/></RetryUntilSuccessful>
      <Fallback><AlwaysFailure/><AlwaysSuccess/></Fallback>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Sub">
    <Sequence><ScriptCondition code="value == 1"/><Sleep msec="0"/></Sequence>
  </BehaviorTree>
</root>
