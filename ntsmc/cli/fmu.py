"""`ntsmc fmu export|info` and `ntsmc cosim`."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import click
import numpy as np
from rich.table import Table

from ntsmc.cli.options import (
    Output,
    OutputConsole,
    PathArg,
    check_output,
    check_output_dir,
    check_outputs,
    collect_gains,
    gain_options,
    usage_error,
)
from ntsmc.registry import GAINS, LAW_NAMES, law_gains
from ntsmc.result import RESULT_SUFFIXES, check_run_size
from ntsmc.scenarios import SCENARIOS

console = OutputConsole()
err_console = OutputConsole(stderr=True)


@click.group("fmu")
def fmu() -> None:
    """The controller and plant FMUs (FMI 2.0 and 3.0 co-simulation)."""


@fmu.command("export")
@click.argument("directory", type=PathArg(file_okay=False, path_type=Path))
@click.option(
    "--gains",
    "gains_file",
    type=PathArg(exists=True, dir_okay=False, path_type=Path),
    default=None,
    help="A gain config (e.g. the tuned.toml of `ntsmc gains tune`): write the two-joint controller FMUs only, "
    "with these gains (Table 1 for the others) as start values and their certificate inside.",
)
@click.option(
    "--law",
    type=click.Choice(LAW_NAMES),
    default="st-ntsmc",
    show_default=True,
    help="The law of --gains (the FMU parameter `law`).",
)
def export_cmd(directory: Path, gains_file: Path | None, law: str) -> None:
    """Copy the .fmu files into DIRECTORY for use in other FMI tools.

    The four two-joint FMUs (controller and plant, FMI 2.0 and 3.0), the controller's integer-coded
    twins (law, anti_windup, discretisation as integers, for OSP libcosim and Ecos), the controller
    for other joint counts: FMI 2.0 for n = 1, 3, 6 (q[1]..q[n]) and FMI 3.0 with arrays sized by its
    structural parameter n (1..8), and the FMI 3.0 controllers whose sample time is a clock (two joints
    and arrays). With --gains: the two-joint controllers with those start values."""
    from ntsmc.fmu import (  # deferred: a subcommand's modules load when it runs
        all_fmus,
        clocked_controllers,
        export,
        exported_fmus,
        integer_coded_fmus,
    )

    check_output_dir(directory, [gains_file], option="DIRECTORY")
    if gains_file is not None:
        _export_with_gains(directory, gains_file, law)
        return
    try:
        sources = exported_fmus()
    except (ValueError, FileNotFoundError) as exc:
        raise click.ClickException(str(exc)) from None
    check_outputs([Output(directory / p.name, "DIRECTORY", (".fmu",)) for p in sources], sources)
    try:
        paths = export(directory)
    except (ValueError, FileNotFoundError, OSError) as exc:
        raise click.ClickException(str(exc)) from None
    from ntsmc.fmu import missing_platforms, platforms  # deferred: a subcommand's modules load when it runs
    from ntsmc.report.certificate import issued  # deferred: a subcommand's modules load when it runs

    certified = {p.name for p in all_fmus()}  # the report certifies the two-joint FMUs
    twins = {p.name for p in integer_coded_fmus()}
    clocked = {p.name for p in clocked_controllers()}
    missing = []
    for p in paths:
        when = issued(p)
        if p.name in clocked:
            console.print(
                f"wrote {p} (FMI 3.0 with the sample time Ts as a time-based periodic clock, for masters with "
                "event mode or Scheduled Execution: docs/use/clocks.md)"
            )
            console.print(f"  binaries: {', '.join(platforms(p))}", highlight=False)
            continue
        if p.name in twins:
            console.print(
                f"wrote {p} (integer-coded twin for masters that ignore enumerations: the binaries of "
                f"{p.name.replace('_int_', '_')})"
            )
            console.print(f"  binaries: {', '.join(platforms(p))}", highlight=False)
            continue
        if p.name not in certified:
            console.print(f"wrote {p} (n-joint controller; the report certifies the two-joint FMUs)")
            console.print(f"  binaries: {', '.join(platforms(p))}", highlight=False)
            continue
        console.print(f"wrote {p}" + (f" (certificate of {when})" if when else " (no certificate)"))
        console.print(f"  binaries: {', '.join(platforms(p))}", highlight=False)
        for folder, why in missing_platforms(p).items():
            console.print(f"  no {folder} binary: {why}", highlight=False)
        if when is None:
            missing.append(p.name)
    if missing:
        # a rebuild of the FMUs (changed sources) drops the certificate that `ntsmc report` embeds
        console.print(
            f"[yellow]warning:[/] {', '.join(missing)} carry no certificate; run `ntsmc report` "
            "and export again to embed one"
        )


def _export_with_gains(directory: Path, gains_file: Path, law: str) -> None:
    """`fmu export DIR --gains FILE`: the controller FMUs with the file's gains and their certificate."""
    from ntsmc import gains as G  # here: numpy and the domain, which `fmu --help` does not need
    from ntsmc.config import read_gain_file, read_simulate_config  # here: as above
    from ntsmc.fmu import locate  # here: as above
    from ntsmc.fmu_gains import export_with_gains  # here: as above

    try:
        gains, _ = read_simulate_config(gains_file)
        gains = law_gains(law, gains)
        certificate = G.evaluate(read_gain_file(gains_file), joints=2, model="arm")
    except ValueError as exc:
        raise usage_error(exc) from None
    try:
        sources = [locate("controller", v) for v in (2, 3)]
    except (ValueError, FileNotFoundError) as exc:
        raise click.ClickException(str(exc)) from None
    check_outputs([Output(directory / p.name, "DIRECTORY", (".fmu",)) for p in sources], [*sources, gains_file])
    try:
        paths = export_with_gains(directory, law, gains, certificate)
    except (ValueError, OSError) as exc:
        raise click.ClickException(str(exc)) from None
    verdict = "passes" if certificate["passed"] else "FAILS"
    ids = ", ".join(c["id"] for c in certificate["conditions"])
    for p in paths:
        console.print(f"wrote {p} ({law}, the gains of {gains_file}; certificate {verdict}: {ids})", highlight=False)


def _fmt(v: object) -> str:
    return "" if v is None else str(v)


@fmu.command("info")
@click.argument("file", type=PathArg(exists=True, path_type=Path))
@click.option("--json", "as_json", is_flag=True, help="Print the same facts as one JSON object, for programs.")
def info_cmd(file: Path, as_json: bool) -> None:
    """List the model, capabilities and variables (start values, units) of an FMU FILE.

    Piped or redirected, lines are not wrapped (one line per variable)."""
    from ntsmc.fmu import info  # deferred: a subcommand's modules load when it runs

    try:
        inf = info(file)
    except Exception as exc:  # noqa: BLE001 - an unreadable or foreign file: say so, not a traceback
        raise click.UsageError(
            f"cannot read {file} as an FMU: {str(exc).splitlines()[0] if str(exc) else exc!r}"
        ) from None
    if as_json:
        record = dataclasses.asdict(inf)
        record["path"] = str(inf.path)
        click.echo(json.dumps(record, indent=1))
        return
    console.print(
        f"[bold]{inf.model_name}[/bold]  FMI {inf.fmi_version}  (model identifier {inf.model_identifier}, "
        f"version {_fmt(inf.version)})"
    )
    if inf.description:
        console.print(inf.description)
    de = inf.default_experiment
    console.print(
        f"default experiment: start {_fmt(de['startTime'])} s, stop {_fmt(de['stopTime'])} s, "
        f"step {_fmt(de['stepSize'])} s"
    )
    console.print("capabilities: " + ", ".join(f"{k}={v}" for k, v in inf.capabilities.items()))
    console.print("log categories: " + ", ".join(n for n, _ in inf.log_categories))
    console.print(f"{len(inf.variables)} variables:")
    table = Table(show_lines=False)
    for col in ("vr", "name", "type", "causality", "variability", "start", "unit", "description"):
        table.add_column(col, overflow="fold", justify="right" if col == "vr" else "left")
    for v in inf.variables:
        table.add_row(
            str(v.value_reference),
            v.name,
            v.type,
            v.causality,
            v.variability,
            _fmt(v.start),
            _fmt(v.unit),
            _fmt(v.description),
        )
    console.print(table)


@click.command("cosim")
@click.option(
    "--fmi", "fmi", type=click.Choice(["2", "3"]), default="3", show_default=True, help="FMI version of both FMUs."
)
@click.option("--law", type=click.Choice(LAW_NAMES), default="st-ntsmc", show_default=True)
@click.option("--scenario", "scenario_name", type=click.Choice(list(SCENARIOS)), default="paper", show_default=True)
@click.option("--T", "T", type=float, default=None, help="Duration (s); the scenario's by default (10 s).")
@click.option("--Ts", "Ts", type=float, default=None, help="Communication step = controller sample time (s).")
@click.option(
    "--out",
    "out_file",
    type=PathArg(dir_okay=False, path_type=Path),
    default=None,
    help="Write the result: CSV, or Parquet for a .parquet / .pq name (the columns of `ntsmc simulate`).",
)
@click.option(
    "--coupling",
    type=click.Choice(["gauss-seidel", "jacobi"]),
    default="gauss-seidel",
    show_default=True,
    help="gauss-seidel: controller first, no delay; jacobi: step both, then exchange (libcosim, Ecos).",
)
@click.option(
    "--compensate-delay/--no-compensate-delay",
    "compensate_delay",
    default=False,
    show_default=True,
    help="Set the controller's compensate_delay: under jacobi it predicts q, qdot from the stale measurement.",
)
@gain_options(GAINS)
def cosim(
    fmi: str,
    law: str,
    scenario_name: str,
    T: float | None,
    Ts: float | None,
    out_file: Path | None,
    coupling: str,
    compensate_delay: bool,
    **flag_gains: str | None,
) -> None:
    """Co-simulate the controller FMU and the plant FMU through fmpy (by default controller first: no delay)."""
    from ntsmc.errors import FMUError  # deferred: a subcommand's modules load when it runs
    from ntsmc.fmu import cosimulate  # deferred: a subcommand's modules load when it runs
    from ntsmc.scenarios import get_scenario  # deferred: a subcommand's modules load when it runs

    if out_file is not None:
        check_output(out_file, kinds=RESULT_SUFFIXES)
    try:
        gains = law_gains(law, collect_gains(flag_gains, GAINS))
    except ValueError as exc:
        raise usage_error(exc) from None
    try:
        sc = get_scenario(scenario_name)
        changes = {k: v for k, v in (("T", T), ("Ts", Ts)) if v is not None}
        if changes:
            sc = sc.with_(**changes)
        check_run_size(sc.T, sc.Ts)
    except ValueError as exc:
        raise usage_error(exc) from None
    try:
        res = cosimulate(law, int(fmi), sc, gains, coupling=coupling, compensate_delay=compensate_delay)
    except ValueError as exc:  # a value the FMUs refuse, with their message
        raise usage_error(exc) from None
    except (FMUError, FileNotFoundError) as exc:
        raise click.ClickException(str(exc)) from None
    e = np.abs(res.e)
    how = f"{coupling}{', delay compensated' if compensate_delay else ''}"
    table = Table(title=f"{law} through FMI {fmi} FMUs ({how}), scenario {scenario_name}, Ts = {res.meta['Ts']:g} s")
    for col in ("joint", "|e| at T (rad)", "max |e| last second (rad)", "max |tau| (N.m)"):
        table.add_column(col, justify="right")
    last = res.t >= res.t[-1] - 1.0
    for j in range(res.n):
        table.add_row(str(j + 1), f"{e[-1, j]:.3e}", f"{e[last, j].max():.3e}", f"{np.abs(res.tau[:, j]).max():.4g}")
    console.print(table)
    console.print(f"{len(res.t) - 1} communication steps in {res.meta['wall_s']:.3f} s")
    if out_file is not None:
        res.save(out_file)  # the format its suffix names
        console.print(f"wrote {out_file}")
