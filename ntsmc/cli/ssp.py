"""`ntsmc ssp export`: the closed loop as an SSP 1.0 archive (ntsmc.ssp)."""

from __future__ import annotations

import zipfile
from pathlib import Path

import click

from ntsmc.cli.options import Output, PathArg, check_outputs
from ntsmc.laws import LAW_NAMES
from ntsmc.scenarios import SCENARIOS
from ntsmc.ssp import DEFAULT_SCENARIO, DEFAULT_SSD, export_ssp


@click.group("ssp")
def ssp() -> None:
    """The closed loop as an SSP 1.0 package, for SSP engines (OSP libcosim, Ecos, ...)."""


@ssp.command("export")
@click.argument("file", type=PathArg(path_type=Path))
@click.option(
    "--fmi",
    "fmi",
    type=click.Choice(["2", "3"]),
    default="2",
    show_default=True,
    help="FMI version of both FMUs (libcosim loads FMI 2.0 only).",
)
@click.option(
    "--law",
    type=click.Choice(LAW_NAMES),
    default="st-ntsmc",
    show_default=True,
    help="The controller's law in every parameter set.",
)
@click.option(
    "--scenario",
    "scenario_name",
    type=click.Choice(list(SCENARIOS)),
    default=DEFAULT_SCENARIO,
    show_default=True,
    help="The scenario SystemStructure.ssd binds; every other one is a variant SSD.",
)
def export_cmd(file: Path, fmi: str, law: str, scenario_name: str) -> None:
    """Write the controller, the plant, their connections and a parameter set per scenario to FILE (.ssp).

    FILE may be a directory: the archive is then DIRECTORY/closed_loop.ssp."""
    from ntsmc.fmu import locate  # deferred: a subcommand's modules load when it runs

    dest = file / "closed_loop.ssp" if file.is_dir() else file
    try:
        fmus = [locate("controller", int(fmi)), locate("plant", int(fmi))]
    except FileNotFoundError as exc:
        raise click.ClickException(str(exc)) from None
    check_outputs([Output(dest, "FILE", (".ssp",))], fmus)
    try:
        path = export_ssp(dest, fmi=int(fmi), law=law, scenario=scenario_name)
    except (ValueError, FileNotFoundError) as exc:  # a bad argument, a missing FMU, an unwritable FILE
        raise click.UsageError(str(exc)) from None
    with zipfile.ZipFile(path) as z:
        variants = [n for n in z.namelist() if n.endswith(".ssd") and n != DEFAULT_SSD]
    click.echo(
        f"wrote {path}: FMI {fmi}, law {law}; {DEFAULT_SSD} binds {scenario_name}; "
        f"variants {', '.join(variants) or 'none'}"
    )
