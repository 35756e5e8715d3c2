<root BTCPP_format="4" main_tree_to_execute="M"><BehaviorTree ID="M"><RunOnce then_skip=" true"><AlwaysSuccess/></RunOnce></BehaviorTree></root>
