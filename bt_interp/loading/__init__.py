"""A file's model judged against the registry and built into a runnable tree: the semantic rules,
`bt_interp.validate`, unwritten blackboard keys, the safety lints, the build, and what `btrun
validate` reports (text, SARIF).
"""
