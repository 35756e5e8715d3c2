<?xml version="1.0" encoding="UTF-8"?>
<root BTCPP_format="4">
    <BehaviorTree ID="Main">
        <Sequence>
            <Script code="x := 1"/>
            <SubTree ID="Leg" value="{x}"/>
            <Fire/>
        </Sequence>
    </BehaviorTree>
    <BehaviorTree ID="Leg">
        <ScriptCondition code="value == 1"/>
    </BehaviorTree>
    <!-- Description of Node Models (used by Groot) -->
    <TreeNodesModel>
        <Action ID="Fire" editable="true"/>
    </TreeNodesModel>
</root>
