# btrun validate as a pre-commit hook.  Every XML/YAML file of a commit is offered; the hook passes
# --skip-non-trees, so btrun decides by content which are trees (XML with a <root> root, YAML with
# btcpp_format/main_tree/trees) and skips the others (.pre-commit-config.yaml, CI workflows,
# campaign plans, scenarios), naming how many in its summary; and --allow-empty, so a commit that
# holds no tree passes.  (`btrun validate FILE` without these flags judges every file it is given.)
# Plugins, palettes (--models), excludes and warnings-as-errors come from [tool.btrun] in
# pyproject.toml or a btrun.toml (see docs/ci.md); `args:` in your config adds flags.
- id: btrun-validate
  name: btrun validate
  description: Check BehaviorTree.CPP v4 / YAML tree files (schema, node IDs, ports, subtrees, v3 constructs)
  entry: btrun validate --skip-non-trees --allow-empty
  language: python
  files: '\.(xml|ya?ml|btproj|groot|bt)$'
