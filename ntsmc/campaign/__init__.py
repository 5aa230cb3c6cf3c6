"""Robustness campaigns: Monte Carlo over initial states, model mismatch, disturbances and gains.

A campaign spec (TOML, see examples/campaign.toml) gives distributions for the
initial state (51), the true arm parameters (47)-(48) against the controller's
nominal ones, friction and disturbance of (49), and the gains of each law; a
sample count, a seed, T, Ts and pass criteria. Every sample is one draw of the
scenario, run with every controller of the spec: one run = one closed loop = one row.

The package, one concept per module:

* `dist`: distributions; a draw is a pure function of (seed, sample index, variable name);
* `spec`: the spec schema and its strict parser (`load_spec`, `parse_spec`), the spec hash;
* `runs`: one run (the closed loop of one sample with one controller), metrics, verdicts;
* `store`: the SQLite database (WAL), one committed row per finished run, resumable;
* `executors`: in-process, local process pool or Dask cluster (`run_campaign`), runs batched per task;
* `daskplugin`: the Dask worker plugin that sets each worker up once;
* `export`: CSV and Parquet;
* `summary`: pass rates, worst cases (each re-runnable as one command), plots, `rerun`.
"""

from ntsmc.campaign.dist import Dist, parse_dist
from ntsmc.campaign.executors import (
    CampaignRun,
    auto_chunk,
    calibrate,
    default_workers,
    execute_chunk,
    keep_run_memory,
    load_core,
    pending_runs,
    run_campaign,
    worker_setup,
    worker_state,
)
from ntsmc.campaign.export import export, export_columns
from ntsmc.campaign.runs import (
    execute,
    execute_with_result,
    run_metrics,
    simulate_task,
    verdicts,
)
from ntsmc.campaign.spec import (
    Campaign,
    Controller,
    Criteria,
    load_spec,
    metrics_window,
    parse_spec,
)
from ntsmc.campaign.store import VOLATILE_COLUMNS, Store
from ntsmc.campaign.summary import (
    rerun,
    simulate_config,
    slug,
    summarize,
    summary_markdown,
)
from ntsmc.errors import DatabaseBusy, SpecError

__all__ = [
    "VOLATILE_COLUMNS",
    "Campaign",
    "CampaignRun",
    "Controller",
    "Criteria",
    "DatabaseBusy",
    "Dist",
    "SpecError",
    "Store",
    "auto_chunk",
    "calibrate",
    "default_workers",
    "execute",
    "execute_chunk",
    "execute_with_result",
    "export",
    "export_columns",
    "keep_run_memory",
    "load_core",
    "load_spec",
    "metrics_window",
    "parse_dist",
    "parse_spec",
    "pending_runs",
    "rerun",
    "run_campaign",
    "run_metrics",
    "simulate_config",
    "simulate_task",
    "slug",
    "summarize",
    "summary_markdown",
    "verdicts",
    "worker_setup",
    "worker_state",
]
