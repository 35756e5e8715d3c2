<root BTCPP_format="4" main_tree_to_execute="T"><BehaviorTree ID="T"><Sequence name="&#27;[2J&#10;::add-mask::x"><Nope/></Sequence></BehaviorTree></root>
