"""The FMUs' branch coverage record (benchmarks/results/fmu_coverage.json, verification/fmu_coverage.py) against
itself and the sources: its sums, its targets, and each line it lists as not fully covered, which must still be
that line of the source (a C edit makes the record stale until it is measured again)."""

from __future__ import annotations

import json
from pathlib import Path

from ntsmc.verification import fmu_coverage

ROOT = Path(__file__).resolve().parents[1]
RECORD = ROOT / "benchmarks" / "results" / "fmu_coverage.json"


def test_the_record_sums_its_files_and_names_its_targets() -> None:
    record = json.loads(RECORD.read_text(encoding="utf-8"))
    files = record["files"]
    assert record["branches"] == sum(f["branches"] for f in files.values())
    assert record["taken"] == sum(f["taken"] for f in files.values())
    assert record["percent"] == round(100.0 * record["taken"] / record["branches"], 1)
    assert record["tests"] == list(fmu_coverage.TESTS) and record["tests_passed"]
    # the wrapper of both FMI versions and every model folder, measured in every FMU target the build makes
    assert {"fmi/cosimulation.c", "fmi/fmi2Functions.c", "fmi/fmi3Functions.c", "Controller/model.c"} <= set(files)
    assert {"Plant/model.c", "Servo/model.c", "Chain/model.c"} <= set(files)
    assert {"ntsmc_controller_fmi2", "ntsmc_controller_n_fmi3", "ntsmc_plant_fmi3", "ntsmc_servo_fmi2"} <= set(
        record["targets"]
    )
    assert not any("state_fields" in t for t in record["targets"])  # test programs, not FMUs


def test_every_line_the_record_lists_is_that_line_of_the_source() -> None:
    record = json.loads(RECORD.read_text(encoding="utf-8"))
    for name, f in record["files"].items():
        assert (f["taken"] < f["branches"]) == bool(f["uncovered"]), name
        source = (ROOT / "fmu_src" / name).read_text(encoding="utf-8").splitlines()
        for u in f["uncovered"]:
            assert source[u["line"] - 1].strip() == u["source"], (name, u["line"])
            assert 0 < u["not_taken"] and u["targets"], (name, u["line"])


def test_a_careless_command_line_is_refused_before_anything_runs(tmp_path: Path, capsys) -> None:
    a_file = tmp_path / "record.json"
    a_file.write_text("{}", encoding="utf-8")
    assert fmu_coverage.main(["--out", str(a_file)]) == 2
    assert fmu_coverage.main(["--jobs", "0"]) == 2
    said = capsys.readouterr().err
    assert f"--out {a_file}: not a directory" in said and "--jobs 0: the worker count must be at least 1" in said
    assert a_file.read_text(encoding="utf-8") == "{}"  # the file named is not written over


def test_every_branch_the_suite_does_not_take_is_explained() -> None:
    record = json.loads(RECORD.read_text(encoding="utf-8"))
    unexplained = [
        (name, u["line"], u["source"]) for name, f in record["files"].items() for u in f["uncovered"] if not u["reason"]
    ]
    assert not unexplained, unexplained
    lines = sum(len(f["uncovered"]) for f in record["files"].values())
    assert record["uncovered_lines"] == record["explained"] == lines
    for f in record["files"].values():  # the reason is the one REASONS gives the line today
        for u in f["uncovered"]:
            assert u["reason"] == fmu_coverage.reason_for(u["source"]), u["source"]


def test_every_reason_names_a_line_of_the_fmu_sources() -> None:
    # a key that matches no line of fmu_src (outside the core) is stale: the line it explained was edited away
    lines = [
        line.strip()
        for path in sorted((ROOT / "fmu_src").rglob("*"))
        if path.suffix in (".c", ".h") and "core" not in path.relative_to(ROOT / "fmu_src").parts
        for line in path.read_text(encoding="utf-8").splitlines()
    ]
    stale = [key for key in fmu_coverage.REASONS if not any(key in line for line in lines)]
    assert not stale, stale
    assert all(r.strip() for r in fmu_coverage.REASONS.values())
