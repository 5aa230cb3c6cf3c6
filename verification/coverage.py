"""Branch coverage of the C core (fmu_src/core) by the tests that call it, measured with gcc --coverage and gcov.

Builds the core's shared library as CMake does (the same sources, -O3 -DNTSMC_SHARED_BUILD) with --coverage into a
scratch directory, runs the C-facing tests against it (NTSMC_CORE_LIB), and reads gcov's JSON: per file the
branches, how many were taken, and each branch never taken, with its line and source text and, where one is
known, the reason it is not covered (REASONS).

    python -m ntsmc.verification.coverage [--tests tests/test_native.py ...] [--out DIR]

writes DIR/coverage.json (default benchmarks/results/). A few minutes: the tests run once, in one process.
"""

from __future__ import annotations

import argparse
import gzip
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ntsmc.atomic import atomic_path

ROOT = Path(__file__).resolve().parents[1]
CORE = ROOT / "fmu_src" / "core"
SOURCES = ("ntsmc_core.c", "ntsmc_actuator.c", "ntsmc_plants.c", "ntsmc_plant_loop.c", "ntsmc_layout.c")
# the tests that call the core library through ntsmc.native (the FMUs carry their own copy of the core)
TESTS = (
    "tests/test_native.py",
    "tests/test_actuator.py",
    "tests/test_linalg.py",
    "tests/test_joints.py",
    "tests/test_plants.py",
    "tests/test_core_refusals.py",
)
# Why a branch is not taken, by a piece of its source line: checks of a caller's buffer that no caller leaves out,
# and guards the callers make unreachable.
REASONS = {
    "msg != NULL && len > 0": "no caller passes a NULL or empty message buffer together with an invalid value",
    "msg == NULL || len == 0": "no caller passes a NULL or empty message buffer",
    "unreachable": "unreachable: accepted pivots give det > 0 (the comment says so)",
    "strtod(buf, NULL) != v": "only values whose %.15g does not read back take the %.17g branch",
}


def build(out: Path) -> Path:
    """The core's shared library with --coverage in `out` (its .gcno files beside it)."""
    lib = out / "libntsmc_core_cov.so"
    cmd = ["gcc", "-O3", "-fPIC", "-shared", "--coverage", "-DNTSMC_SHARED_BUILD", f"-I{CORE}"]
    cmd += [str(CORE / s) for s in SOURCES] + ["-lm", "-o", str(lib)]
    subprocess.run(cmd, check=True, cwd=out)
    return lib


def branches(out: Path) -> dict[str, dict[str, object]]:
    """gcov's branch counts per source file of the core, from the .gcda files in `out`."""
    gcda = sorted(str(p) for p in out.glob("*.gcda"))
    subprocess.run(["gcov", "--json-format", "--branch-probabilities", *gcda], check=True, cwd=out, capture_output=True)
    files: dict[str, dict[str, object]] = {}
    for gz in sorted(out.glob("*.gcov.json.gz")):
        data = json.loads(gzip.decompress(gz.read_bytes()))
        for f in data["files"]:
            path = Path(f["file"])
            if not path.is_absolute():
                path = (out / path).resolve()
            if CORE not in path.parents:
                continue
            text = path.read_text(encoding="utf-8").splitlines()
            entry = files.setdefault(str(path.relative_to(ROOT)), {"branches": 0, "taken": 0, "uncovered": []})
            for line in f["lines"]:
                br = line.get("branches", [])
                if not br:
                    continue
                taken = sum(1 for b in br if b["count"] > 0)
                entry["branches"] = int(entry["branches"]) + len(br)  # type: ignore[call-overload]
                entry["taken"] = int(entry["taken"]) + taken  # type: ignore[call-overload]
                if taken < len(br):
                    src = text[line["line_number"] - 1].strip()
                    reason = next((r for k, r in REASONS.items() if k in src), "")
                    entry["uncovered"].append(  # type: ignore[union-attr]
                        {"line": line["line_number"], "not_taken": len(br) - taken, "source": src, "reason": reason}
                    )
    return files


def run(tests: tuple[str, ...] = TESTS) -> dict[str, object]:
    """Build, run the tests, read the counts: the record coverage.json holds."""
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        lib = build(out)
        env = dict(os.environ, NTSMC_CORE_LIB=str(lib))
        proc = subprocess.run(
            [sys.executable, "-m", "pytest", "-q", "-p", "no:randomly", "-n", "0", *tests],
            cwd=ROOT,
            env=env,
            capture_output=True,
            text=True,
            check=False,
        )
        files = branches(out)
    total = sum(int(f["branches"]) for f in files.values())  # type: ignore[call-overload]
    taken = sum(int(f["taken"]) for f in files.values())  # type: ignore[call-overload]
    return {
        "what": "branch coverage of fmu_src/core by the tests that call the core library (gcc --coverage, gcov)",
        "tests": list(tests),
        "tests_passed": proc.returncode == 0,
        "branches": total,
        "taken": taken,
        "percent": round(100.0 * taken / total, 1) if total else 0.0,
        "seconds": round(time.perf_counter() - t0, 1),
        "files": files,
    }


def main(argv: list[str] | None = None) -> int:
    """Command line: measure and write DIR/coverage.json."""
    ap = argparse.ArgumentParser(prog="python -m ntsmc.verification.coverage", description=__doc__.splitlines()[0])
    ap.add_argument("--tests", nargs="+", default=list(TESTS), help="the test files to run")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results", help="directory of coverage.json")
    args = ap.parse_args(argv)
    record = run(tuple(args.tests))
    args.out.mkdir(parents=True, exist_ok=True)
    with atomic_path(args.out / "coverage.json") as tmp:
        Path(tmp).write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
    print(f"{record['taken']} of {record['branches']} branches taken ({record['percent']} %)")
    return 0 if record["tests_passed"] else 1


if __name__ == "__main__":
    sys.exit(main())
