btcpp_format: 5
main_tree: M
trees:
  M:
    AlwaysSuccess: {}
