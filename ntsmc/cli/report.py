"""`ntsmc report`."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import click

from ntsmc.cli.options import OutputConsole, PathArg, check_output_dir

console = OutputConsole(stderr=True)


@click.command()
@click.option(
    "--out",
    "out_dir",
    type=PathArg(file_okay=False, path_type=Path),
    default=Path("reports"),
    show_default=True,
    help="Directory for index.html, report.json and junit.xml.",
)
@click.option(
    "--engine",
    type=click.Choice(["python", "native"]),
    default="native",
    show_default=True,
    help="Engine of the reproduction (native: the C core, with the oracle run on the first 1.2 s and required to "
    "agree bit for bit; python: the oracle for all 10 s, about 20 s more).",
)
@click.option(
    "--campaign",
    "campaign_db",
    type=PathArg(exists=True, dir_okay=False, path_type=Path),
    default=None,
    help="A campaign database (ntsmc campaign) whose summary the report includes.",
)
@click.option(
    "--tune",
    "tune_result",
    type=PathArg(exists=True, path_type=Path),
    default=None,
    help="A tuning result (the --out directory of `ntsmc gains tune`, or its front.json) whose front the report "
    "includes.",
)
def report(out_dir: Path, engine: str, campaign_db: Path | None, tune_result: Path | None) -> None:
    """Build the verification report: FMUs, reproduction (native, FMUs, the oracle against both), verify, gains."""
    from ntsmc.report import BESIDE, PARTS, Part, build_report  # deferred: a subcommand's modules load when it runs

    check_output_dir(out_dir, [campaign_db, tune_result])
    if tune_result is not None and tune_result.is_dir() and not (tune_result / "front.json").is_file():
        raise click.BadParameter(
            f"{tune_result} holds no front.json (the --out of ntsmc gains tune)", param_hint="--tune"
        )
    total = len(PARTS)
    state: dict[str, Any] = {"i": 0, "last": None}

    def on_part(name: str, title: str) -> None:
        state["i"] += 1
        state["last"] = name
        beside = " (beside the others)" if name in BESIDE else ""
        console.print(f"[bold][{state['i']}/{total}][/bold] {title}{beside} …")

    def on_done(part: Part) -> None:
        who = "" if part.name == state["last"] else f"{part.title}: "  # a part that ran beside the others
        if part.ok:
            console.print(f"      {who}done in {part.seconds:.1f} s")
        else:
            console.print(f"      {who}[red]FAILED[/red] after {part.seconds:.1f} s: {part.error.splitlines()[0]}")

    parts = build_report(
        out_dir, engine=engine, campaign_db=campaign_db, tune_result=tune_result, on_part=on_part, on_done=on_done
    )
    failed = [p.name for p in parts if not p.ok]
    console.print(f"wrote {out_dir / 'index.html'}, {out_dir / 'report.json'}, {out_dir / 'junit.xml'}")
    if failed:
        console.print(f"[red]{len(failed)} part(s) failed: {', '.join(failed)}[/red] (the report holds the rest)")
        sys.exit(1)
