"""`ntsmc verify`: the verification suite."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

import click

from ntsmc.atomic import write_text
from ntsmc.cli.options import OutputConsole, PathArg, check_output

VERDICT_STYLE = {"holds": "green", "corrected": "yellow", "fails": "red"}


# --------------------------------------------------------------------- verify
@click.command("verify")
@click.option(
    "--json",
    "json_path",
    type=PathArg(dir_okay=False, path_type=Path),
    default=None,
    help="Write the records (a JSON list, the source of truth) to this file.",
)
@click.option("--only", multiple=True, metavar="ID", help="Run only these checks (repeatable; default: all).")
@click.option(
    "--workers",
    type=click.IntRange(min=1),
    default=None,
    help="Worker processes the checks run in, side by side (default: all cores; 1 runs them in this process).",
)
def verify(json_path: Path | None, only: tuple[str, ...], workers: int | None) -> None:
    """Check each claim of the paper from its definitions; print a summary table.

    The checks are independent and run side by side on the usable cores; the records
    keep the order of the suite. Exit code 0 when only the paper's claims fail (a
    verdict is a finding about the paper); 1 when an ntsmc guarantee fails
    (conformance, an internal consistency check, a check that could not run); 2 on
    bad arguments.
    """

    from ntsmc.verification.runner import CHECK_IDS, run  # deferred: a subcommand's modules load when it runs

    bad = [i for i in only if i not in CHECK_IDS]
    if bad:
        raise click.BadParameter(
            f"unknown check id(s) {', '.join(bad)}; known: {', '.join(CHECK_IDS)}", param_hint="--only"
        )
    if json_path is not None:
        check_output(json_path, option="--json", kinds=(".json",))  # before the work, not after
    console = OutputConsole(stderr=True)
    ids = list(only) or list(CHECK_IDS)
    done: list[dict[str, Any]] = []
    t0 = time.monotonic()
    if console.is_terminal:
        with console.status("verifying …") as status:

            def progress(cid: str, rec: dict[str, Any]) -> None:
                done.append(rec)
                status.update(f"verifying … {len(done)}/{len(ids)} ({cid}: {rec['verdict']})")

            records = run(ids, progress=progress, jobs=workers)
    else:  # piped or in CI: one plain line per finished check, so the log shows life

        def progress(cid: str, rec: dict[str, Any]) -> None:
            done.append(rec)
            console.print(
                f"verify: {len(done)}/{len(ids)} {cid}: {rec['verdict']} ({time.monotonic() - t0:.1f} s)",
                highlight=False,
            )

        records = run(ids, progress=progress, jobs=workers)
    if json_path is not None:
        write_text(json_path, json.dumps(records, indent=2, ensure_ascii=False) + "\n")
    _print_records(records, json_path, time.monotonic() - t0)
    from ntsmc.verification.runner import failures  # deferred: a subcommand's modules load when it runs

    for line in failures(records):
        console.print(f"[red]ntsmc failure[/] {line}")
    if failures(records):
        sys.exit(1)


def _print_records(records: list[dict[str, Any]], json_path: Path | None, wall: float) -> None:
    from rich.table import Table  # deferred: rich is slow to import

    from ntsmc.verification.summary import headline  # deferred: a subcommand's modules load when it runs

    table = Table(title="ntsmc verify: claims of Tran & Kang (2015)", show_lines=False)
    table.add_column("check")
    table.add_column("equations")
    table.add_column("verdict")
    table.add_column("key evidence", overflow="fold")
    table.add_column("s", justify="right")
    for r in records:
        v = r["verdict"]
        table.add_row(
            r["id"],
            " ".join(r["equations"]),
            f"[{VERDICT_STYLE[v]}]{v}[/]",
            headline(r),
            f"{r['evidence'].get('seconds', 0):.1f}",
        )
    console = OutputConsole()
    console.print(table)
    counts = {v: sum(r["verdict"] == v for r in records) for v in VERDICT_STYLE}
    total = sum(r["evidence"].get("seconds", 0) for r in records)
    console.print(
        f"{counts['holds']} hold, {counts['corrected']} corrected, {counts['fails']} fail "
        f"({total:.1f} s of checks, {wall:.1f} s wall)" + (f"; records in {json_path}" if json_path else "")
    )
