<root BTCPP_format="4" main_tree_to_execute="Main">
  <include path="sub/survey.xml"/>
  <BehaviorTree ID="Main">
    <Sequence>
      <SubTree ID="Survey" depth="{depth}"/>
      <SubTree ID="Surface"/>
    </Sequence>
  </BehaviorTree>
</root>
