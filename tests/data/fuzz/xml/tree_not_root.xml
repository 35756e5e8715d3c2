<tree><BehaviorTree ID="M"><AlwaysSuccess/></BehaviorTree></tree>
