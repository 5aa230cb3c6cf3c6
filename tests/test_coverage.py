"""The C branch coverage record (benchmarks/results/coverage.json, verification/coverage.py) against itself: its sums,
its source lines, and a reason for every branch not taken."""

from __future__ import annotations

import json
from pathlib import Path

from ntsmc.verification import coverage

ROOT = Path(__file__).resolve().parents[1]


def test_the_record_sums_its_files_and_lists_every_branch_not_taken() -> None:
    record = json.loads((ROOT / "benchmarks" / "results" / "coverage.json").read_text(encoding="utf-8"))
    files = record["files"]
    assert record["branches"] == sum(f["branches"] for f in files.values())
    assert record["taken"] == sum(f["taken"] for f in files.values())
    assert record["tests"] == list(coverage.TESTS) and record["tests_passed"]
    assert {Path(name).name for name in files} >= {"ntsmc_core.c", "ntsmc_actuator.c", "ntsmc_linalg.h"}
    for name, f in files.items():
        # a file whose branches are not all taken lists at least one line, each with its source text
        assert (f["taken"] < f["branches"]) == bool(f["uncovered"]), name
        source = (ROOT / name).read_text(encoding="utf-8").splitlines()
        for u in f["uncovered"]:
            assert source[u["line"] - 1].strip() == u["source"], (name, u["line"])
            # a branch not taken is covered by a test or explained: its reason from coverage.REASONS
            assert u["reason"], (name, u["line"], u["source"])
            assert u["reason"] == next(r for k, r in coverage.REASONS.items() if k in u["source"]), (name, u["line"])
