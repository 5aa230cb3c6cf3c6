"""The simulate use case: one law on one plant's scenario, its result file and the metrics record beside it.

`simulate(request)` is what `ntsmc simulate` does between parsing its flags and printing: it reads the config,
resolves the law (once, in the registry) and the model, shapes the gains, runs the sampled-data closed loop
(docs/equations.md, "Sampled-data loop") on the chosen engine, measures the run (ntsmc.metrics) and writes the
result (CSV or Parquet by its suffix, ntsmc.result) and `<name>.metrics.json` (the metrics and the provenance)
so that both files change or neither.

A run that diverges (`ntsmc.errors.Diverged`) with at least two rows before it is still written, marked as
diverged in the record; with fewer there is nothing to write, and the Diverged is raised.
"""

from __future__ import annotations

import json
import threading
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Protocol

import numpy as np

from ntsmc.config import apply_scenario, read_simulate_config, scenario_model
from ntsmc.errors import Diverged, InvalidRequest
from ntsmc.metrics import joint_metrics
from ntsmc.provenance import code_version, column_units, provenance
from ntsmc.registry import DEFAULT_ENGINE, get_law, get_model, law_gains
from ntsmc.result import check_run_size, metrics_path, preload_writer, write_result_and_record
from ntsmc.scenarios import model_scenario, run

__all__ = ["ProgressSink", "SimulateOutcome", "SimulateRequest", "simulate"]

Metrics = dict[str, dict[str, float | None]]


class ProgressSink(Protocol):
    """Where a run reports its progress: `update(k, K)` after k of K samples."""

    def update(self, done: int, total: int) -> None: ...


# A progress display for a run of the given title, open while the run goes on (ntsmc.cli.options.progress)
ProgressFactory = Callable[[str], AbstractContextManager[ProgressSink]]


@dataclass(frozen=True)
class SimulateRequest:
    """What to simulate and where to write it.

    law: a name of ntsmc.registry.LAW_NAMES; model: a plant of MODELS or chainN (None: the config's [scenario]
    model, else the arm); scenario: the arm's named scenario (None: paper; the other models have one each);
    config: a TOML file with [gains] and [scenario] tables, which `T`, `Ts` and `gains` override; gains: values
    by registry key (`lambda`, `k1`, …); out: the result file (.csv, .parquet or .pq); metrics: the record
    beside it (None: ntsmc.result.metrics_path(out)); every: write every N-th sample and the last (the metrics use all).
    """

    law: str = "st-ntsmc"
    model: str | None = None
    scenario: str | None = None
    config: Path | None = None
    T: float | None = None
    Ts: float | None = None
    engine: str = DEFAULT_ENGINE
    out: Path = Path("result.csv")
    metrics: Path | None = None
    every: int = 1
    gains: Mapping[str, object] = field(default_factory=dict)


@dataclass(frozen=True)
class SimulateOutcome:
    """What a simulate request did: the files it wrote and what to show of the run.

    title: '<law> on <scenario>'; metrics: {law: {joint: {metric: value}}}, the record's metrics; rows: the
    samples of the run (those before the divergence if it diverged); diverged: the Diverged of a run that
    stopped being finite after at least two rows (then written and marked as diverged), else None.
    """

    law: str
    title: str
    metrics: dict[str, Metrics]
    out: Path
    metrics_file: Path
    rows: int
    diverged: Diverged | None = None


def _no_progress(title: str) -> AbstractContextManager[ProgressSink]:
    """No display: a sink that drops every update."""

    class _Silent:
        def update(self, done: int, total: int) -> None:
            return None

    return nullcontext(_Silent())


def simulate(request: SimulateRequest, progress: ProgressFactory | None = None) -> SimulateOutcome:
    """Run `request` and write its result file and metrics record; the outcome names what was written.

    The law is one of (20), (28)-(30) or (52) with the gains of Table 1 (or the model's defaults) where the
    request gives none; the loop is that of ntsmc.simulate (engine "python") or the C core (engine "native"),
    the same values bit for bit. ValueError (a one-line message naming the value and what is allowed) for a
    request that cannot run, InvalidRequest naming the field for one whose values do not fit together,
    Diverged for a run that stops being finite before its second row, WriteError for a file that cannot be
    written (the old pair of files is then kept).
    """
    open_progress = progress or _no_progress
    spec = get_law(request.law)  # the one look-up of the law: its spec is handed on from here
    gains, scen = read_simulate_config(request.config) if request.config is not None else ({}, {})
    cfg_model = scenario_model(scen, f"{request.config}: [scenario]")
    # '' is a name given, and refused by get_model: not the default
    model = get_model(request.model if request.model is not None else cfg_model or "arm")
    gains.update(request.gains)
    gains = law_gains(spec, gains, model.n)
    scenario = apply_scenario(model_scenario(model.name, request.scenario), scen)
    flags = {k: v for k, v in (("T", request.T), ("Ts", request.Ts)) if v is not None}
    if flags:
        scenario = scenario.with_(**flags)
    rows = check_run_size(scenario.T, scenario.Ts, model.n) + 1
    if request.every > rows:
        raise InvalidRequest(
            "every",
            f"{request.every} is more than the {rows} samples of this run (T = {scenario.T:g} s at Ts = "
            f"{scenario.Ts:g} s); must be in 1..{rows}",
        )
    diverged: Diverged | None = None
    # While the loop runs (in C, without the GIL): the provenance's version lookup and `git describe`, and
    # the import of the result writer (pyarrow), each some tens of ms of a short command. Not daemons: an
    # early exit waits for them rather than stopping an import half way.
    helpers = [
        threading.Thread(target=code_version, name="ntsmc-code-version"),
        threading.Thread(target=preload_writer, args=(request.out,), name="ntsmc-writer-import"),
    ]
    for thread in helpers:
        thread.start()
    with open_progress(f"{spec.name} on {scenario.name} ({scenario.T:g} s)") as prog:
        try:
            with np.errstate(all="ignore"):  # a diverging loop overflows on its way to NaN; it is reported
                res = run(scenario, spec.name, gains, engine=request.engine, progress=prog.update)
        except Diverged as exc:
            if exc.result is None or len(exc.result.t) < 2:
                raise
            diverged, res = exc, exc.result
    metrics = joint_metrics(res, window_start=min(2.0, float(res.t[-1]) / 2))
    mpath = request.metrics if request.metrics is not None else metrics_path(request.out)

    def record() -> str:
        for thread in helpers:
            thread.join()  # code_version() is then answered from its cache
        prov = provenance(
            engine=request.engine,
            law=spec,
            gains=res.meta.get("gains", gains) if model.kind != "arm" else gains,
            scenario=scenario,
            columns=column_units(res.n),
            output=str(request.out),
            every=request.every,
        )
        rec: dict[str, Any] = {spec.name: metrics, "provenance": prov}
        if diverged is not None:
            rec["diverged"] = {"t": diverged.t, "message": str(diverged), "rows": len(res.t)}
        return json.dumps(rec, indent=2) + "\n"

    # CSV, or Parquet for a .parquet / .pq name, and the metrics beside it: both files change, or neither
    write_result_and_record(res.every(request.every), request.out, mpath, record)
    return SimulateOutcome(
        law=spec.name,
        title=f"{spec.name} on {scenario.name}",
        metrics={spec.name: metrics},
        out=request.out,
        metrics_file=mpath,
        rows=len(res.t),
        diverged=diverged,
    )
