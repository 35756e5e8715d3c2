# A composite GitHub Action: `uses: <owner>/bt_interp@<tag>` installs btrun from this repository at
# that tag (pip, non-editable: the wheel carries schemas, scenarios and the AUV plugin) and runs
# `btrun validate`.  Settings (plugins, models, excludes, warnings-as-errors) come from
# [tool.btrun] in your pyproject.toml or a btrun.toml, as for the pre-commit hook -- except on a
# pull request: there the pull request's own settings are not read (they can name plugins, which
# validate imports: the pull request's code), `--no-config` is passed, and only the trusted `config`
# input (e.g. a file of the base branch) is read.  docs/ci.md shows whole workflows and what is
# safe on an untrusted pull request; tests/test_ci_recipes.py runs this file's steps.
name: btrun validate
description: Check BehaviorTree.CPP v4 / YAML behaviour trees (schema, node IDs, ports, subtrees) with btrun
branding:
  icon: check-circle
  color: blue
inputs:
  paths:
    description: Files or folders to check (space-separated); folders are searched for trees by content
    default: "."
  format:
    description: "github (annotations on the pull request), sarif (a SARIF 2.1.0 log in sarif-file), text or json"
    default: github
  sarif-file:
    description: With format sarif, the file the log is written to (upload it with github/codeql-action/upload-sarif)
    default: btrun.sarif
  args:
    description: More `btrun validate` arguments, e.g. "--plugin my_nodes.py --warnings-as-errors"
    default: ""
  verify:
    description: "Mission trees to prove with `btrun verify` (space-separated; empty: no proof), e.g. trees/auv_mission.xml"
    default: ""
  verify-args:
    description: More `btrun verify` arguments, e.g. "--spec mission.verify.yaml --plugin my_nodes.py"
    default: ""
  python-version:
    description: The Python that runs btrun
    default: "3.11"
  config:
    description: "A trusted settings file (btrun.toml or pyproject.toml with [tool.btrun]), e.g. one checked out from the base branch; read on every event (--config)"
    default: ""
  trust-pr-config:
    description: "true: on a pull request, read the pull request's own btrun.toml / [tool.btrun] too (only where every pull request's author is trusted: its plugins run)"
    default: "false"
  plugin-dependencies:
    description: Packages your plugins import, pip-installed before validating (space-separated requirement specifiers)
    default: ""
runs:
  using: composite
  steps:
    - uses: actions/setup-python@v5
      with:
        python-version: ${{ inputs.python-version }}
    - name: Install btrun
      shell: bash
      run: python -m pip install --disable-pip-version-check "${{ github.action_path }}"
    - name: Install plugin dependencies
      if: inputs.plugin-dependencies != ''
      shell: bash
      env:
        BTRUN_DEPS: ${{ inputs.plugin-dependencies }}
      run: |
        # word splitting of BTRUN_DEPS is intended: several requirement specifiers
        python -m pip install --disable-pip-version-check $BTRUN_DEPS
    - name: btrun validate
      shell: bash
      env:
        BTRUN_PATHS: ${{ inputs.paths }}
        BTRUN_FORMAT: ${{ inputs.format }}
        BTRUN_SARIF: ${{ inputs.sarif-file }}
        BTRUN_ARGS: ${{ inputs.args }}
        BTRUN_CONFIG: ${{ inputs.config }}
        BTRUN_TRUST_PR_CONFIG: ${{ inputs.trust-pr-config }}
        BTRUN_EVENT: ${{ github.event_name }}
      run: |
        # the settings: the trusted `config` input when given; else, on a pull request, none (the
        # pull request's btrun.toml / [tool.btrun] could name plugins: its own code); else the nearest
        settings=()
        if [ -n "$BTRUN_CONFIG" ]; then
          settings=(--config "$BTRUN_CONFIG")
        elif [ "$BTRUN_TRUST_PR_CONFIG" != true ] && case "$BTRUN_EVENT" in pull_request*) true;; *) false;; esac; then
          settings=(--no-config)
          echo "btrun: on a pull request the pull request's btrun.toml / [tool.btrun] is not read (--no-config); give the action a trusted 'config'" >&2
        fi
        # word splitting of BTRUN_ARGS and BTRUN_PATHS is intended: several flags, several paths
        if [ "$BTRUN_FORMAT" = sarif ]; then
          btrun validate --format sarif "${settings[@]}" $BTRUN_ARGS $BTRUN_PATHS > "$BTRUN_SARIF"
        else
          btrun validate --format "$BTRUN_FORMAT" "${settings[@]}" $BTRUN_ARGS $BTRUN_PATHS
        fi
    - name: btrun verify
      if: ${{ inputs.verify != '' }}
      shell: bash
      env:
        BTRUN_VERIFY: ${{ inputs.verify }}
        BTRUN_VERIFY_FORMAT: ${{ inputs.format }}
        BTRUN_VERIFY_ARGS: ${{ inputs.verify-args }}
      run: |
        # every default property over every run (docs/verify.md); a counterexample is exit 1, as an
        # annotation with format github (and with sarif: the SARIF file holds validate's problems)
        fmt="$BTRUN_VERIFY_FORMAT"
        if [ "$fmt" = sarif ]; then fmt=github; fi
        if [ -n "$BTRUN_VERIFY" ]; then
          btrun verify --format "$fmt" $BTRUN_VERIFY_ARGS $BTRUN_VERIFY
        fi
