<root BTCPP_format="4" main_tree_to_execute="M"><BehaviorTree ID="M"><RetryUntilSuccessful num_attempts="١٠"><AlwaysSuccess/></RetryUntilSuccessful></BehaviorTree></root>
