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
# btrun verify as a second hook: proves the default safety properties of the mission trees named in
# `args:` (e.g. `args: [trees/auv_mission.xml]`) over every run, whenever a tree file changes;
# exit 1 with the shortest counterexample (docs/verify.md).
- id: btrun-verify
  name: btrun verify
  description: Prove a mission tree's safety properties over every possible run (the trees to prove go in args)
  entry: btrun verify
  language: python
  files: '\.(xml|ya?ml)$'
  pass_filenames: false
