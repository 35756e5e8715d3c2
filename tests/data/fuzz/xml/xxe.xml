<?xml version="1.0"?>
<!DOCTYPE root [<!ENTITY xxe SYSTEM "file:///etc/passwd">]>
<root BTCPP_format="4" main_tree_to_execute="T"><BehaviorTree ID="T"><Say text="&xxe;"/></BehaviorTree></root>
