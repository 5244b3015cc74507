"""Campaigns: many runs from one file or one call, on this machine or a Dask cluster.

    from mmgen.runtime.campaign import Store, make_runs, run_campaign, read_campaign
    runs = make_runs(scenarios, parameters={"limit_floor": 1.0}, scales={"delta": 0.5})
    table = run_campaign(runs, Store("out"), client).table()     # a pyarrow Table, one row per run

Modules: :mod:`.spec_file` (reading and checking campaign files),
:mod:`.axes` (the [vary] axes and their product), :mod:`.runs` (RunSpec,
make_runs, CampaignSpec: runs to scenarios), :mod:`.schema` (the row
columns), :mod:`.local` (``run_one``, in process), :mod:`.dask` (the cluster
executor), :mod:`.store` (Parquet part files), :mod:`.runner`
(``run_campaign``), :mod:`.report` (summary, report.md, figures).  None of
them prints or exits: the command is :mod:`mmgen.runtime.commands.campaign`.
"""
from mmgen.runtime.campaign.local import run_batch, run_one
from mmgen.runtime.campaign.runner import resolve_client, run_campaign
from mmgen.runtime.campaign.schema import SCHEMA_VERSION, STATUS_WORDS, TIMING, arrow_schema, row_from_result, untimed
from mmgen.runtime.campaign.runs import CampaignSpec, RunSpec, make_runs
from mmgen.runtime.campaign.spec_file import CampaignError, campaign_from_toml, read_campaign
from mmgen.runtime.campaign.store import Store, StoreError, load_campaign_folder, open_campaign_folder, read_runs

__all__ = ["run_one", "run_batch", "run_campaign", "resolve_client", "SCHEMA_VERSION", "STATUS_WORDS",
           "TIMING", "arrow_schema", "row_from_result", "untimed", "CampaignError", "CampaignSpec", "RunSpec",
           "campaign_from_toml", "make_runs", "read_campaign", "Store", "StoreError", "load_campaign_folder",
           "open_campaign_folder", "read_runs"]
