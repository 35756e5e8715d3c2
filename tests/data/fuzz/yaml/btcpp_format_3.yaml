btcpp_format: 3
main_tree: M
trees:
  M:
    AlwaysSuccess: {}
