"""Benchmark of `ntsmc verify`: the whole suite, target <= 12 s wall on a 2-core machine.

Runs the command end to end (`python -m ntsmc verify --json`, a new process per round, so
start-up, imports, CasADi/z3 set-up and the worker processes are included), and, side by side
in the same run, the command of a baseline commit (--baseline, by default the last commit
before the checks ran in worker processes; its tree extracted and its C core built in a
temporary directory outside the timing). The two commands take turns in every round, so their
ratio compares runs made under the same machine load; the load average before and after is
recorded, and each command's CPU time (its own and its workers', which leaves out the waits
for a core on a shared machine) beside its wall time. Checks that both give the same verdicts
and the same headlines (every margin to the digits it is stated to), and records the
per-check seconds (medians). Writes benchmarks/results/verify.json and prints a Markdown table.

    .venv/bin/python benchmarks/bench_verify.py [--rounds 3] [--baseline REV] [--no-baseline]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from baseline import Measured, bench_main, command_rounds  # noqa: E402

TARGET_S = 12.0
# the last commit before the checks ran side by side and the CasADi right-hand sides were translated
VERIFY_BASELINE = "a92d880fa1db0407fcddf58387a7a347d6eef7b3"


def compare_records(cur: list[dict[str, Any]], base: list[dict[str, Any]]) -> dict[str, Any]:
    """Verdicts and headlines (the key evidence, each number to its stated digits) of two runs, check by check."""
    b = {r["id"]: r for r in base}
    common = [r["id"] for r in cur if r["id"] in b]
    return {
        "checks_compared": len(common),
        "verdicts_equal": all(r["verdict"] == b[r["id"]]["verdict"] for r in cur if r["id"] in b),
        "headlines_equal": all(r["headline"] == b[r["id"]]["headline"] for r in cur if r["id"] in b),
        "headlines_differing": [r["id"] for r in cur if r["id"] in b and r["headline"] != b[r["id"]]["headline"]],
        "only_in_current": [r["id"] for r in cur if r["id"] not in b],
    }


def measure(args: argparse.Namespace, work: Path, rev: str | None) -> Measured:
    """Rounds of `ntsmc verify --json` in this tree and the baseline's; the record of benchmarks/results/verify.json."""
    records: dict[str, list[dict[str, Any]]] = {}

    def checks(k: str) -> dict[str, float]:
        records[k] = json.loads((work / f"{k}.json").read_text())
        return {rec["id"]: float(rec["evidence"]["seconds"]) for rec in records[k]}

    bench = command_rounds(
        work,
        rev,
        lambda k: [sys.executable, "-m", "ntsmc", "verify", "--json", str(work / f"{k}.json")],
        checks,
        args.rounds,
        warm=lambda argv: [*argv[:-2], "--only", "linear-limit"],  # one cheap check
    )
    result = bench.result(
        "ntsmc verify --json (all checks, a new process per round, worker processes included)",
        TARGET_S,
        "ntsmc verify, all checks",
        "per_check_s_median",
    )
    result["verdicts"] = {rec["id"]: rec["verdict"] for rec in records["current"]}
    if rev is not None:
        result["baseline"] = {
            **bench.baseline_record(args.baseline, rev),
            "records": compare_records(records["current"], records["baseline"]),
        }

    def show() -> None:
        b = result["baseline"]
        bench.print_summary("ntsmc verify", "≤ 12", "check", b, f"; records: {b['records']}" if b else "")

    return Measured(result, show)


def main() -> None:
    bench_main(
        __doc__,
        "verify",
        measure,
        rounds=3,
        baseline=VERIFY_BASELINE,
        baseline_help="commit whose `ntsmc verify` is timed beside",
    )


if __name__ == "__main__":
    main()
