# User properties of the paper's AUV mission for `btrun verify --spec` (docs/verify.md).
verify: 1
assume:
  - NoLeaks stays false once false
properties:
  - name: leak-aborts
    within: 1
    after: returned(NoLeaks, FAILURE)
    then: ticked(SetMissionAbort) or bb.mission_aborted
  - name: no-survey-after-abort
    never: bb.mission_aborted and ticked(GoToTargetWaypoint)
