<root BTCPP_format="4" main_tree_to_execute="T"><BehaviorTree ID="T"><Sequence><Script code="s:='ab'"/><Repeat num_cycles="30"><Script code="s:=s+s"/></Repeat></Sequence></BehaviorTree></root>
