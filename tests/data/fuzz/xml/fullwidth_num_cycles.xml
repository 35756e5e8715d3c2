<root BTCPP_format="4" main_tree_to_execute="M"><BehaviorTree ID="M"><Repeat num_cycles="１０"><AlwaysSuccess/></Repeat></BehaviorTree></root>
