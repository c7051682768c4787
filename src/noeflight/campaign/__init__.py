"""Monte Carlo campaigns: many flights from one spec, in parallel, resumable (cli.md).

``run_campaign(spec_path, out_dir, workers=None, scheduler=None, keep_flights=False,
progress=None) -> CampaignResult``; see ``runner`` for the runners, ``rows`` for how results
are stored, ``stats`` for the Wilson intervals, ``spec`` for the spec file.
"""

from noeflight.campaign.runner import (
    CampaignResult,
    FlightRecord,
    FlightTask,
    execute,
    fly_task,
    run_campaign,
)
from noeflight.campaign.spec import CampaignSpec, Case, load_spec
from noeflight.campaign.stats import wilson_interval

__all__ = [
    "CampaignResult",
    "CampaignSpec",
    "Case",
    "FlightRecord",
    "FlightTask",
    "execute",
    "fly_task",
    "load_spec",
    "run_campaign",
    "wilson_interval",
]
