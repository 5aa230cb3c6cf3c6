"""`ntsmc campaign run|summary|export|rerun`: robustness campaigns.

The spellings of the previous release (`ntsmc campaign SPEC`, `campaign-summary`,
`campaign-export`, `campaign-rerun`) still work, with a deprecation message.
"""

from __future__ import annotations

import json
import sqlite3
import sys
import time
from pathlib import Path
from typing import Any, Mapping

import click
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.table import Table

from ntsmc.cli.options import (
    FORCE_HELP,
    Output,
    OutputConsole,
    PathArg,
    check_output_dir,
    check_outputs,
    check_result_outputs,
    progress,
    scheduler_option,
    workers_option,
)
from ntsmc.fmt import num
from ntsmc.provenance import code_version, column_units

console = OutputConsole(stderr=True)
LARGE_CAMPAIGN_RUNS = 20_000  # above this, a campaign asks (or needs --yes) before it starts
REFRESH_S = 0.1  # s between progress-bar redraws: smooth to the eye, negligible next to 0.1 s runs


class SpecRefused(click.ClickException):
    """A bad campaign spec: exit code 2, like any other usage error."""

    exit_code = 2

    def show(self, file: Any = None) -> None:
        click.echo(f"Error: bad campaign spec: {self.format_message()}", err=True)


def _pass_table(summary: Mapping[str, Any]) -> Table:
    cov = summary["samples_covered"]
    table = Table(
        title=f"campaign {summary['name']} ({summary['spec_hash']}): "
        f"{summary['runs_stored']} of {summary['runs_expected']} runs; samples 0..{cov['complete_through']}"
        f" complete"
    )
    for col in ("controller", "runs", "pass rate", "diverged", "max |e| p95 (rad)", "peak |τ| p95 (N·m)"):
        table.add_column(col, justify="left" if col == "controller" else "right")
    for label, c in summary["controllers"].items():
        me, pt = c["metrics"]["max_error"]["p95"], c["metrics"]["peak_torque"]["p95"]
        table.add_row(
            label,
            str(c["runs"]),
            "—" if c["pass_rate"] is None else f"{100 * c['pass_rate']:.1f} %",
            str(c["diverged"]),
            "—" if me is None else f"{me:.3g}",
            "—" if pt is None else f"{pt:.4g}",
        )
    return table


class CampaignGroup(click.Group):
    """`ntsmc campaign SPEC …` (the old spelling) is `ntsmc campaign run SPEC …`, with a deprecation message."""

    def resolve_command(self, ctx: click.Context, args: list[str]) -> Any:
        if args and args[0] not in self.commands and not args[0].startswith("-"):
            click.echo("warning: `ntsmc campaign SPEC` is deprecated; use `ntsmc campaign run SPEC`", err=True)
            args = ["run", *args]
        return super().resolve_command(ctx, args)


@click.group("campaign", cls=CampaignGroup)
def campaign() -> None:
    """Robustness campaigns: run a spec, summarize, export and rerun stored runs (see examples/campaign.toml)."""


@campaign.command("run")
@click.argument("spec", type=PathArg(dir_okay=False, path_type=Path))
@click.option(
    "--db",
    type=PathArg(dir_okay=False, path_type=Path),
    default=None,
    help="SQLite file of the results (default: <spec name>.db in the current directory). "
    "Runs already stored in it are not run again.",
)
@workers_option
@scheduler_option
@click.option(
    "--chunk",
    type=click.IntRange(min=1),
    default=None,
    metavar="N",
    help="Runs per task sent to a pool or Dask worker (default: chosen from the run length and the number of "
    "workers). The runs of a task are stored together when it returns.",
)
@click.option(
    "--summary/--no-summary",
    "with_summary",
    default=True,
    show_default=True,
    help="Write the summary (pass rates, worst cases, plots) to <db>_summary/ at the end.",
)
@click.option("--dry-run", is_flag=True, help="Print the runs to do and an estimate of time and disk, then stop.")
@click.option("--yes", is_flag=True, help=f"Start a campaign of more than {LARGE_CAMPAIGN_RUNS:,} runs without asking.")
def run_cmd(
    spec: Path,
    db: Path | None,
    workers: int | None,
    scheduler: str | None,
    chunk: int | None,
    with_summary: bool,
    dry_run: bool,
    yes: bool,
) -> None:
    """Run the robustness campaign of SPEC.toml (see examples/campaign.toml)."""
    from ntsmc.campaign import (
        DatabaseBusy,
        SpecError,
        calibrate,
        default_workers,
        keep_run_memory,
        load_spec,
        pending_runs,
        run_campaign,
        summarize,
    )  # deferred: a subcommand's modules load when it runs

    if scheduler is not None and workers is not None:
        raise click.UsageError(
            "--workers sizes the local pool; with --scheduler the cluster's workers run the campaign"
        )
    try:
        camp = load_spec(spec)
    except SpecError as exc:
        raise SpecRefused(str(exc)) from None
    db = db if db is not None else Path(spec.stem + ".db")
    if db.resolve() == spec.resolve():
        raise click.BadParameter(f"{db} is the spec itself; the database must be another file", param_hint="--db")
    check_outputs([Output(db, "--db")], [spec])  # the database is written: a regular file in a writable place
    if with_summary:
        check_output_dir(db.with_name(db.stem + "_summary"), option="--db (its _summary directory)")
    try:
        pending = pending_runs(camp, db)
    except ValueError as exc:
        raise click.UsageError(str(exc)) from None
    n_workers = workers or default_workers()
    if dry_run or (pending > LARGE_CAMPAIGN_RUNS and not yes):
        cal = calibrate(camp)
        hours = pending * cal["seconds_per_run"] / max(1, min(n_workers, pending or 1)) / 3600.0
        mb = pending * cal["bytes_per_run"] / 1e6
        text = (
            f"{camp.name} [{camp.spec_hash}]: {pending} of {camp.n_runs} runs to do ({camp.samples} samples x "
            f"{len(camp.controllers)} controllers); about {_duration(hours)} on {n_workers} local worker(s) "
            f"({cal['seconds_per_run']:.3g} s per run measured here) and {mb:.3g} MB in {db}"
        )
        if dry_run:
            click.echo(text)
            return
        if not (sys.stdin.isatty() and click.confirm(text + ". Start it?", default=False, err=True)):
            raise click.UsageError(
                f"{text}: more than {LARGE_CAMPAIGN_RUNS:,} runs; add --yes to start it "
                "(or --dry-run to see the estimate only)"
            )
    keep_run_memory()  # this process runs the campaign itself with --workers 1
    counts = {"runs": 0, "passed": 0, "shown": 0.0}
    try:
        if console.is_terminal:
            with Progress(
                TextColumn("[bold]{task.description}"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("{task.fields[passed]}"),
                TimeElapsedColumn(),
                TimeRemainingColumn(),
                console=console,
                auto_refresh=False,
            ) as prog:
                # no refresh thread: the local pool forks its workers from this process
                task = prog.add_task(f"{camp.name} [{camp.spec_hash}]", total=camp.n_runs, passed="")

                def update(done: int, total: int, row: Mapping[str, Any] | None) -> None:
                    _count(counts, row)
                    text = f"passed {counts['passed']}/{counts['runs']} new" if counts["runs"] else ""
                    prog.update(task, completed=done, total=total, passed=text)
                    now = time.monotonic()
                    if now - counts["shown"] >= REFRESH_S or done == total:
                        prog.refresh()
                        counts["shown"] = now

                res = run_campaign(camp, db, workers=workers, scheduler=scheduler, progress=update, chunk=chunk)
        else:  # piped or in CI: plain lines every 10 % or 10 s
            with progress(f"campaign {camp.name} [{camp.spec_hash}]") as lines:

                def update(done: int, total: int, row: Mapping[str, Any] | None) -> None:
                    _count(counts, row)
                    lines.update(done, total)

                res = run_campaign(camp, db, workers=workers, scheduler=scheduler, progress=update, chunk=chunk)
    except DatabaseBusy as exc:
        raise click.UsageError(str(exc)) from None
    except ValueError as exc:
        raise click.UsageError(str(exc)) from None
    except sqlite3.OperationalError as exc:  # a full disk, a read-only file: the rows stored so far are kept
        raise click.ClickException(f"cannot write {db}: {exc}") from None
    console.print(
        f"{res.completed} runs stored in {db} ({res.skipped} were already there), "
        f"{res.executor} with {res.workers} worker(s), {res.chunk} run(s) per task, {res.wall_s:.1f} s; "
        f"passed {counts['passed']} of {counts['runs']} new"
    )
    out = db.with_name(db.stem + "_summary") if with_summary else None
    summary = summarize(db, out_dir=out, spec_hash=res.spec_hash, plots=with_summary)
    console.print(_pass_table(summary))
    if out is not None:
        console.print(f"summary, worst cases and plots in {out}/")


def _count(counts: dict[str, Any], row: Mapping[str, Any] | None) -> None:
    if row is not None:
        counts["runs"] += 1
        counts["passed"] += int(row["passed"])


def _duration(hours: float) -> str:
    return f"{hours * 3600:.0f} s" if hours < 1 / 60 else f"{hours * 60:.0f} min" if hours < 2 else f"{hours:.1f} h"


@campaign.command("summary")
@click.argument("db", type=PathArg(exists=True, dir_okay=False, path_type=Path))
@click.option(
    "--out",
    "out_dir",
    type=PathArg(file_okay=False, path_type=Path),
    default=None,
    help="Directory for summary.json, summary.md, worst-case configs and plots (default: <db>_summary).",
)
@click.option("--spec-hash", default=None, help="Which campaign of the file (default: the one run last).")
@click.option("--worst", type=click.IntRange(min=0), default=3, show_default=True, help="Worst cases per controller.")
def campaign_summary(db: Path, out_dir: Path | None, spec_hash: str | None, worst: int) -> None:
    """Pass rates, worst cases (each re-runnable as one command) and distribution plots of a campaign."""
    from ntsmc.campaign import summarize  # deferred: a subcommand's modules load when it runs

    out = out_dir if out_dir is not None else db.with_name(db.stem + "_summary")
    check_output_dir(out, [db])
    try:
        s = summarize(db, out_dir=out, spec_hash=spec_hash, worst=worst)
    except ValueError as exc:
        raise click.UsageError(str(exc)) from None
    console.print(_pass_table(s))
    for label, cases in s["worst"].items():
        for c in cases:
            console.print(
                f"[bold]{label}[/] worst: sample {c['sample']} ({c['status']}, "
                f"max |e| {_num(c['metrics']['max_error'])} rad) -> {c['rerun_command']}"
            )
    console.print(f"wrote {out}/summary.md, summary.json, {len(s['figures'])} figure(s)")


@campaign.command("export")
@click.argument("db", type=PathArg(exists=True, dir_okay=False, path_type=Path))
@click.option("--csv", "csv_file", type=PathArg(dir_okay=False, path_type=Path), default=None)
@click.option("--parquet", "parquet_file", type=PathArg(dir_okay=False, path_type=Path), default=None)
@click.option("--spec-hash", default=None, help="Only this campaign of the file (default: all).")
@click.option("--force", is_flag=True, hidden=True, help=FORCE_HELP)
def campaign_export(
    db: Path, csv_file: Path | None, parquet_file: Path | None, spec_hash: str | None, force: bool
) -> None:
    """Export the runs of a campaign database to CSV and/or Parquet (one row per run)."""
    from ntsmc.campaign import export  # deferred: a subcommand's modules load when it runs
    from ntsmc.result import PARQUET_SUFFIXES  # deferred: a subcommand's modules load when it runs

    wanted = (("--csv", csv_file, (".csv",)), ("--parquet", parquet_file, PARQUET_SUFFIXES))
    check_outputs([Output(f, opt, kinds) for opt, f, kinds in wanted if f is not None], [db])
    try:
        res = export(db, csv=csv_file, parquet=parquet_file, spec_hash=spec_hash)
    except ValueError as exc:
        raise click.UsageError(str(exc)) from None
    console.print(f"{res['rows']} rows -> {', '.join(str(f) for f in res['files'])}")


@campaign.command("rerun")
@click.argument("db", type=PathArg(exists=True, dir_okay=False, path_type=Path))
@click.option("--sample", type=click.IntRange(min=0), required=True)
@click.option("--controller", required=True, help="The controller's name in the spec.")
@click.option("--spec-hash", default=None, help="Which campaign of the file (default: the one run last).")
@click.option(
    "--out",
    "out_file",
    type=PathArg(dir_okay=False, path_type=Path),
    default=None,
    help="Trajectory CSV, or Parquet for a .parquet / .pq name (default: <db>_s<sample>_<controller>.csv); "
    "metrics beside it as .metrics.json.",
)
@click.option("--force", is_flag=True, hidden=True, help=FORCE_HELP)
def campaign_rerun(
    db: Path, sample: int, controller: str, spec_hash: str | None, out_file: Path | None, force: bool
) -> None:
    """Run one stored run of a campaign again (same draw, same engine) and write its trajectory."""
    from ntsmc.campaign import VOLATILE_COLUMNS, rerun, slug  # deferred: a subcommand's modules load when it runs
    from ntsmc.result import write_result_and_record  # deferred: a subcommand's modules load when it runs

    out = out_file if out_file is not None else db.with_name(f"{db.stem}_s{sample}_{slug(controller)}.csv")
    mpath = check_result_outputs(out, [db])
    try:
        row, res, stored = rerun(db, sample, controller, spec_hash)
    except ValueError as exc:
        raise click.UsageError(str(exc)) from None
    record = {k: v for k, v in row.items() if k not in VOLATILE_COLUMNS}
    record["provenance"] = {**code_version(), "campaign_db": str(db), "columns": column_units()}
    # CSV, or Parquet for a .parquet / .pq name, and the metrics beside it: both files change, or neither
    write_result_and_record(res, out, mpath, lambda: json.dumps(record, indent=2) + "\n")
    same = None
    if stored is not None:
        keys = [k for k in row if k not in VOLATILE_COLUMNS and k in stored]
        same = all(_same(row[k], stored[k]) for k in keys)
    console.print(
        f"sample {sample}, {controller}: {row['status']}, passed = {bool(row['passed'])}, "
        f"max |e| = {_num(row['max_error'])} rad, peak |τ| = {_num(row['peak_torque'])} N·m"
    )
    if same is not None:
        console.print("identical to the stored row" if same else "[red]differs from the stored row[/]")
    console.print(f"wrote {out if res is not None else ''} {mpath}")


def _num(v: Any) -> str:
    return num(v, digits=4, plain=True)


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, bool) or isinstance(b, bool):
        return int(a) == int(b)
    return a == b


def _deprecated(old: str, new: click.Command) -> click.Command:
    """The old top-level spelling `old` of `ntsmc campaign <new>`, hidden, with a deprecation message."""

    def callback(**kwargs: Any) -> Any:
        click.echo(f"warning: `ntsmc {old}` is deprecated; use `ntsmc campaign {new.name}`", err=True)
        return click.get_current_context().invoke(new, **kwargs)

    return click.Command(old, callback=callback, params=new.params, help=new.help, hidden=True)


# The previous release's top-level spellings (ntsmc.cli resolves them here)
DEPRECATED = {
    "campaign-summary": _deprecated("campaign-summary", campaign_summary),
    "campaign-export": _deprecated("campaign-export", campaign_export),
    "campaign-rerun": _deprecated("campaign-rerun", campaign_rerun),
}
