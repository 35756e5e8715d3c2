<root BTCPP_format="4" main_tree_to_execute="M"><BehaviorTree ID="M"><Script code="x := +１０"/></BehaviorTree></root>
