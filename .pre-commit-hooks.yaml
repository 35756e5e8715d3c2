- id: btrun-validate
  name: btrun validate
  description: Check BehaviorTree.CPP v4 / YAML tree files (schema, node IDs, ports, subtrees, v3 constructs)
  entry: btrun validate
  language: python
  files: '\.(xml|ya?ml)$'
  exclude: '^(scenarios|schemas|\.github)/'
- id: btrun-validate-safety
  name: btrun validate --safety
  description: The checks of btrun-validate plus the safety lints (docs/safety-lints.md)
  entry: btrun validate --safety
  language: python
  files: '\.(xml|ya?ml)$'
  exclude: '^(scenarios|schemas|campaigns|\.github)/'
