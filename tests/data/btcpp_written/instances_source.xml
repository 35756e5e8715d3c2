<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence name="seq">
      <Script code="x := 1; goal := 'dock'"/>
      <SubTree ID="Leg" value="{x}" _autoremap="true"/>
      <SubTree ID="Leg" name="second_leg" value="{x}"/>
      <Fire _skipIf="x == 2" _onSuccess="done := true"/>
      <Parallel success_count="1"><AlwaysSuccess/><Fire/></Parallel>
      <ReactiveFallback><ScriptCondition code="done"/><AlwaysFailure/></ReactiveFallback>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Leg">
    <Sequence><ScriptCondition code="value == 1"/><SubTree ID="Inner" goal="dock"/></Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Inner">
    <Fallback><ScriptCondition code="goal == 'dock'"/><Fire/></Fallback>
  </BehaviorTree>
</root>
