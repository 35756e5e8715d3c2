btcpp_format: 4
main_tree: M
trees:
  M:
    Repeat:
      num_cycles: "１０"
      children: [AlwaysSuccess: {}]
