# Behaviour tree (bt_interp YAML form of BT.CPP v4; see docs/yaml-format.md)
btcpp_format: 4
main_tree: FragileMission
includes:
  - auv/safety.yaml
  - auv/preparation.yaml
  - auv/synchronisation.yaml
  - auv/execution.yaml
  - auv/finalisation.yaml
trees:
  FragileMission:
    Sequence:
      name: FragileMission
      children:
        - SubTree: {ID: Safety, _autoremap: "true"}
        - SubTree: {ID: Preparation, _autoremap: "true"}
        - SubTree: {ID: Synchronisation, _autoremap: "true"}
        - SubTree: {ID: Execution, _autoremap: "true"}
        - SubTree: {ID: Finalisation, _autoremap: "true"}
