"""Benchmark of `ntsmc report` after set-up: target <= 25 s wall on a 2-core machine.

Runs the command as a user does after the first `./run` (the environment exists and the FMUs
are built: a new process per round, `python -m ntsmc report --out DIR`), and, side by side in
the same run, the command of a baseline commit (--baseline, by default the last commit before
the report reproduced through the native engine; its tree extracted and built in a temporary
directory outside the timing). The commands take turns in every round, so their ratio compares
runs made under the same load; the load average is recorded, and each command's CPU time (its
own and its worker processes') beside its wall time. Checks that the current report keeps every
part, figure, file and JUnit case of the baseline's (it adds the oracle part and its case), that
its reproduction metrics equal the baseline's (the oracle's, then) bit for bit, that the oracle
part found every engine bit for bit equal to the oracle, and that the verdicts and headlines
agree. Records the per-part seconds (medians). Writes benchmarks/results/report.json.

    .venv/bin/python benchmarks/bench_report.py [--rounds 3] [--baseline REV] [--no-baseline]
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from baseline import Measured, bench_main, command_rounds  # noqa: E402
from bench_verify import VERIFY_BASELINE, compare_records  # noqa: E402

TARGET_S = 25.0


def _figures(page: str) -> set[str]:
    return set(re.findall(r'<figure id="([^"]+)"', page))


def _cases(junit: Path) -> set[str]:
    root = ET.parse(junit).getroot()
    return {f"{c.get('classname')}::{c.get('name')}" for c in root.iter("testcase")}


def _files(out: Path) -> set[str]:
    return {str(p.relative_to(out)) for p in out.rglob("*") if p.is_file()}


def compare_reports(cur: Path, base: Path) -> dict[str, Any]:
    """What the current report keeps of the baseline's, and whether its numbers are the same."""
    rc, rb = (json.loads((d / "report.json").read_text()) for d in (cur, base))
    pc, pb = rc["parts"], rb["parts"]
    fig_c, fig_b = (_figures((d / "index.html").read_text()) for d in (cur, base))
    case_c, case_b = _cases(cur / "junit.xml"), _cases(base / "junit.xml")
    file_c, file_b = _files(cur), _files(base)
    oracle = pc.get("oracle", {})
    identical = oracle.get("ok", False) and all(
        c.get("compared") and c.get("identical")
        for per in oracle.get("data", {}).get("controllers", {}).values()
        for k, c in per.items()
        if k != "steps"
    )
    return {
        "parts_missing": sorted(set(pb) - set(pc)),
        "parts_added": sorted(set(pc) - set(pb)),
        "parts_failed": sorted(k for k, p in pc.items() if not p["ok"]),
        "figures_missing": sorted(fig_b - fig_c),
        "figures": len(fig_c),
        "junit_cases_missing": sorted(case_b - case_c),
        "junit_cases_added": sorted(case_c - case_b),
        "files_missing": sorted(file_b - file_c),
        "reproduction_metrics_equal_bits": pc["reproduction"]["data"]["metrics"]
        == pb["reproduction"]["data"]["metrics"],
        "reproduction_engines": [pc["reproduction"]["data"]["engine"], pb["reproduction"]["data"]["engine"]],
        "oracle_slice_s": oracle.get("data", {}).get("slice_s"),
        "oracle_identical_to_native_fmi2_fmi3": bool(identical),
        "verification": compare_records(pc["verification"]["data"]["records"], pb["verification"]["data"]["records"]),
    }


def measure(args: argparse.Namespace, work: Path, rev: str | None) -> Measured:
    """Rounds of `ntsmc report` in this tree and the baseline's; the record of benchmarks/results/report.json."""

    def parts(k: str) -> dict[str, float]:
        rep = json.loads((work / f"out-{k}" / "report.json").read_text())
        return {name: float(part["seconds"]) for name, part in rep["parts"].items()}

    bench = command_rounds(
        work,
        rev,
        lambda k: [sys.executable, "-m", "ntsmc", "report", "--out", str(work / f"out-{k}")],
        parts,
        args.rounds,
    )
    checks = compare_reports(work / "out-current", work / "out-baseline") if rev is not None else None
    result = bench.result(
        "ntsmc report --out DIR after set-up (environment and FMUs built; a new process per round)",
        TARGET_S,
        "ntsmc report after set-up",
        "per_part_s_median",
    )
    if rev is not None:
        result["baseline"] = {**bench.baseline_record(args.baseline, rev), "checks": checks}

    def show() -> None:
        bench.print_summary("ntsmc report", "≤ 25", "part", result["baseline"])
        if rev is not None:
            print(f"checks: {json.dumps(checks)}")

    return Measured(result, show)


def main() -> None:
    bench_main(
        __doc__,
        "report",
        measure,
        rounds=3,
        baseline=VERIFY_BASELINE,
        baseline_help="commit whose `ntsmc report` is timed beside",
    )


if __name__ == "__main__":
    main()
