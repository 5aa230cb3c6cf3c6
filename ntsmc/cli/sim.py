"""`ntsmc reproduce` and `ntsmc simulate`."""

from __future__ import annotations

import json
import threading
from pathlib import Path

import click
import numpy as np
from rich.table import Table

from ntsmc.cli.options import (
    FORCE_HELP,
    PathArg,
    check_output_dir,
    check_result_outputs,
    collect_gains,
    console,
    gain_options,
    progress,
    usage_error,
)
from ntsmc.metrics import joint_metrics
from ntsmc.output import write_result_and_record
from ntsmc.provenance import code_version, column_units, provenance
from ntsmc.registry import (
    DEFAULT_ENGINE,
    ENGINES,
    GAINS,
    LAW_NAMES,
    MODEL_NAMES,
    N_MAX_PLANT,
    get_law,
    get_model,
    law_gains,
)
from ntsmc.scenarios import SCENARIOS, model_scenario, run
from ntsmc.simulate import Diverged, check_run_size


def metrics_table(title: str, metrics: dict[str, dict[str, dict[str, float | None]]]) -> Table:
    """One row per metric, one column per controller and joint (fits an 80-column terminal)."""
    cols = [(ctrl, joint) for ctrl, joints in metrics.items() for joint in joints]
    names = list(metrics[cols[0][0]][cols[0][1]])
    table = Table(title=title)
    table.add_column("metric")
    for ctrl, joint in cols:
        table.add_column(f"{ctrl} {joint}", justify="right")
    for n in names:
        table.add_row(n, *("—" if (v := metrics[c][j][n]) is None else f"{v:.4g}" for c, j in cols))
    return table


@click.command()
@click.option(
    "--out",
    "out_dir",
    type=PathArg(file_okay=False, path_type=Path),
    default=Path("reports/paper"),
    show_default=True,
    help="Directory for figures, metrics.json, metrics.md and trajectories.",
)
@click.option(
    "--engine",
    type=click.Choice(ENGINES),
    default="native",
    show_default=True,
    help="native: the C core (fast); python: the pure-Python oracle (about 10 s per controller).",
)
def reproduce(out_dir: Path, engine: str) -> None:
    """Reproduce the paper's Section 4: ST-NTSMC vs C-TSMC, Figures 2-5 and metrics."""
    from ntsmc.reproduce import CONTROLLERS
    from ntsmc.reproduce import reproduce as run_reproduce

    check_output_dir(out_dir)
    with progress("reproduction (two 10 s runs at Ts = 1e-4 s)") as prog:
        done: dict[str, float] = {}

        def update(name: str, k: int, K: int) -> None:
            done[name] = k / max(K, 1)
            prog.update(round(1000 * sum(done.values())), 1000 * len(CONTROLLERS))

        rep = run_reproduce(out_dir, engine=engine, progress=update)
    console.print(metrics_table("Paper scenario (50)-(51), Table 1 gains", rep.metrics))
    disagree = [c for c in rep.claims if not c["holds"]]
    console.print(
        f"{len(rep.claims) - len(disagree)} of {len(rep.claims)} paper claims agree with the measurement "
        f"(details in {out_dir / 'metrics.md'})."
    )
    console.print(f"wrote {len(rep.files)} files to {out_dir}/")


def preload_writer(path: Path) -> None:
    """Import the modules that write `path` (pyarrow's CSV or Parquet writer)."""
    import pyarrow.csv  # noqa: F401

    from ntsmc.output import format_of

    if format_of(path) == "parquet":
        import pyarrow.parquet  # noqa: F401


@click.command()
@click.option("--law", type=click.Choice(LAW_NAMES), default="st-ntsmc", show_default=True)
@click.option(
    "--model",
    "model_name",
    default=None,
    metavar="|".join(MODEL_NAMES),
    help="The plant: arm (default; the paper's), servo, chain3, chain6 or chainN (N links, 1 <= N <= "
    f"{N_MAX_PLANT}); a config's [scenario] model otherwise.",
)
@click.option(
    "--scenario",
    "scenario_name",
    type=click.Choice(list(SCENARIOS)),
    default=None,
    help="The arm's scenario [default: paper]; the other models have one default scenario each.",
)
@click.option(
    "--config",
    type=PathArg(dir_okay=False, path_type=Path),
    default=None,
    help="TOML file with [gains] and [scenario] tables; flags override it.",
)
@click.option("--T", "T", type=float, default=None, help="Duration (s).")
@click.option("--Ts", "Ts", type=float, default=None, help="Controller sample time (s).")
@click.option(
    "--engine",
    type=click.Choice(ENGINES),
    default=DEFAULT_ENGINE,
    show_default=True,
    help="native: the C core (every model, the oracle's values bit for bit); python: the oracle.",
)
@click.option(
    "--out",
    "out_file",
    type=PathArg(dir_okay=False, path_type=Path),
    default=Path("result.csv"),
    show_default=True,
    help="Result CSV; its metrics go beside it as <name>.metrics.json.",
)
@click.option(
    "--every",
    type=click.IntRange(min=1),
    default=1,
    show_default=True,
    help="Write every N-th sample (and the last); the metrics use every sample.",
)
@click.option("--force", is_flag=True, hidden=True, help=FORCE_HELP)
@gain_options(GAINS)
def simulate(
    law: str,
    model_name: str | None,
    scenario_name: str | None,
    config: Path | None,
    T: float | None,
    Ts: float | None,
    engine: str,
    out_file: Path,
    every: int,
    force: bool,
    **flag_gains: str | None,
) -> None:
    """Run one law on a plant model's scenario and write the result CSV and its metrics."""
    from ntsmc.config import apply_scenario, read_simulate_config, scenario_model

    mpath = check_result_outputs(out_file, [config])
    try:
        gains, scen = read_simulate_config(config) if config is not None else ({}, {})
        cfg_model = scenario_model(scen, f"{config}: [scenario]")
        # '' is a name given, and refused by get_model: not the default
        model = get_model(model_name if model_name is not None else cfg_model or "arm")
        gains.update(collect_gains(flag_gains, GAINS))
        gains = law_gains(get_law(law), gains, model.n)
        scenario = apply_scenario(model_scenario(model.name, scenario_name), scen)
        flags = {k: v for k, v in (("T", T), ("Ts", Ts)) if v is not None}
        if flags:
            scenario = scenario.with_(**flags)
        rows = check_run_size(scenario.T, scenario.Ts, model.n) + 1
        if every > rows:
            raise click.BadParameter(
                f"{every} is more than the {rows} samples of this run (T = {scenario.T:g} s at Ts = "
                f"{scenario.Ts:g} s); must be in 1..{rows}",
                param_hint="--every",
            )
        diverged: Diverged | None = None
        # While the loop runs (in C, without the GIL): the provenance's version lookup and `git describe`, and
        # the import of the result writer (pyarrow), each some tens of ms of a short command. Not daemons: an
        # early exit waits for them rather than stopping an import half way.
        helpers = [
            threading.Thread(target=code_version, name="ntsmc-code-version"),
            threading.Thread(target=preload_writer, args=(out_file,), name="ntsmc-writer-import"),
        ]
        for thread in helpers:
            thread.start()
        with progress(f"{law} on {scenario.name} ({scenario.T:g} s)") as prog:
            try:
                with np.errstate(all="ignore"):  # a diverging loop overflows on its way to NaN; it is reported
                    res = run(scenario, law, gains, engine=engine, progress=prog.update)
            except Diverged as exc:
                if exc.result is None or len(exc.result.t) < 2:
                    raise click.ClickException(str(exc)) from None
                diverged, res = exc, exc.result
        metrics = joint_metrics(res, window_start=min(2.0, float(res.t[-1]) / 2))
    except ValueError as exc:
        raise usage_error(exc) from None

    def record() -> str:
        for thread in helpers:
            thread.join()  # code_version() is then answered from its cache
        prov = provenance(
            engine=engine,
            law=law,
            gains=res.meta.get("gains", gains) if model.kind != "arm" else gains,
            scenario=scenario,
            columns=column_units(res.n),
            output=str(out_file),
            every=every,
        )
        rec: dict[str, object] = {law: metrics, "provenance": prov}
        if diverged is not None:
            rec["diverged"] = {"t": diverged.t, "message": str(diverged), "rows": len(res.t)}
        return json.dumps(rec, indent=2) + "\n"

    # CSV, or Parquet for a .parquet / .pq name, and the metrics beside it: both files change, or neither
    write_result_and_record(res.every(every), out_file, mpath, record)
    if diverged is not None:
        raise click.ClickException(
            f"{diverged}; wrote the {len(res.t)} rows before it to {out_file} (marked as diverged in {mpath})"
        )
    console.print(metrics_table(f"{law} on {scenario.name}", {law: metrics}))
    console.print(f"wrote {out_file} and {mpath}")
