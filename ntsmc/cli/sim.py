"""`ntsmc reproduce` and `ntsmc simulate`."""

from __future__ import annotations

from pathlib import Path

import click
from rich.table import Table

from ntsmc import jobs
from ntsmc.cli.options import (
    FORCE_HELP,
    PathArg,
    check_output_dir,
    check_result_outputs,
    collect_gains,
    console,
    flag,
    gain_options,
    progress,
    usage_error,
)
from ntsmc.errors import Diverged, InvalidRequest
from ntsmc.registry import DEFAULT_ENGINE, ENGINES, GAINS, LAW_NAMES, MODEL_NAMES, N_MAX_PLANT
from ntsmc.scenarios import SCENARIOS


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
    from ntsmc.reproduce import CONTROLLERS  # deferred: a subcommand's modules load when it runs
    from ntsmc.reproduce import reproduce as run_reproduce  # deferred: a subcommand's modules load when it runs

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
    mpath = check_result_outputs(out_file, [config])
    request = jobs.SimulateRequest(
        law=law,
        model=model_name,
        scenario=scenario_name,
        config=config,
        T=T,
        Ts=Ts,
        engine=engine,
        out=out_file,
        metrics=mpath,
        every=every,
        gains=collect_gains(flag_gains, GAINS),
    )
    try:
        outcome = jobs.simulate(request, progress)
    except InvalidRequest as exc:
        raise click.BadParameter(str(exc), param_hint=flag(exc.field)) from None
    except ValueError as exc:
        raise usage_error(exc) from None
    except Diverged as exc:  # before its second row: nothing was written
        raise click.ClickException(str(exc)) from None
    if outcome.diverged is not None:
        raise click.ClickException(
            f"{outcome.diverged}; wrote the {outcome.rows} rows before it to {outcome.out} (marked as diverged in "
            f"{outcome.metrics_file})"
        )
    console.print(metrics_table(outcome.title, outcome.metrics))
    console.print(f"wrote {outcome.out} and {outcome.metrics_file}")
