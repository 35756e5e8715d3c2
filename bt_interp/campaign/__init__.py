"""Robustness campaigns: fly a mission under every fault at every moment, check safety on each run.

    from bt_interp.campaign import run_campaign
    res = run_campaign("trees/auv_mission.xml", "campaigns/faults.yaml", jobs=2, out="results")
    res.failed, res.failures, res.report_path

Modules: `plan` (YAML plan -> runs), `properties` (what each run must satisfy, and the
`run_property` marker for custom ones), `execute` (one run; local worker processes; Dask),
`results` (the resumable table, failing scenarios), `report` (Markdown/HTML with pictures),
`run` (`run_campaign`, which ties them together).  ``btrun campaign`` calls `run_campaign`.
"""

from .plan import Plan, RunSpec, load_plan, loads_plan
from .properties import RunRecord, run_property
from .run import CampaignResult, run_campaign

__all__ = ["run_campaign", "CampaignResult", "run_property", "RunRecord", "Plan", "RunSpec", "load_plan",
           "loads_plan"]
