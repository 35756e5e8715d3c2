<root BTCPP_format="4" main_tree_to_execute="T"><include path="link.xml"/><BehaviorTree ID="T"><AlwaysSuccess/></BehaviorTree></root>
