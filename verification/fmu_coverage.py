"""Branch coverage of the FMUs' own C (the FMI wrapper and each model's model.c) by the test suite.

The core (fmu_src/core) is measured by verification/coverage.py through the shared library; the FMUs compile
the wrapper fmu_src/fmi (cosimulation.c, fmi2Functions.c, fmi3Functions.c and their headers) and one model
folder each, under the defines of their variant. Here a copy of the tree is built with gcc --coverage (every
FMU target, host platform only, -O3 as shipped), the suite's FMU-facing tests run in that copy on those
binaries, and gcov reads each target's counts.

A line's branches are counted once per distinct compiled form: targets whose copy of a line has the same number
of branches (the same defines and inlining) share them, and a branch is taken if any of those targets took it;
a line compiled differently by another variant is counted again, as the code it is. Every line with a branch not
taken is listed with its source text and the targets that compile it.
"""

from __future__ import annotations

import argparse
import gzip
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ntsmc.atomic import atomic_path
from ntsmc.verification.mutation import copy_tree, out_and_jobs_refusal

ROOT = Path(__file__).resolve().parents[1]
# the suite (its FMU tests, the masters, the twins, the memory checks: every test that loads an FMU binary)
TESTS = ("tests",)


def _env(tree: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "NTSMC_CORE_LIB"}
    env.update(
        PATH=os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")]),  # the venv's tools (z3)
        PYTHONPATH=str(tree),  # the copy's ntsmc, which builds and finds the copy's FMUs
        NTSMC_CROSS="OFF",  # the host binaries only: the others cannot run here
        CFLAGS="--coverage",
        LDFLAGS="--coverage",
        HYPOTHESIS_PROFILE="ci",
        PYTHONDONTWRITEBYTECODE="1",
    )
    return env


def _gcov(objdir: Path, work: Path) -> list[dict]:
    """gcov's JSON records of the sources compiled into one target (its .gcda files)."""
    gcda = sorted(str(p) for p in objdir.rglob("*.gcda"))
    if not gcda:
        return []
    work.mkdir(parents=True, exist_ok=True)
    subprocess.run(
        ["gcov", "--json-format", "--branch-probabilities", *gcda], check=True, cwd=work, capture_output=True
    )
    out = []
    for gz in sorted(work.glob("*.gcov.json.gz")):
        out.extend(json.loads(gzip.decompress(gz.read_bytes()))["files"])
        gz.unlink()
    return out


def measure(tree: Path, work: Path) -> dict[str, object]:
    """The counts of every FMU target of the built copy `tree`, merged as the module docstring says."""
    src_root = (tree / "fmu_src").resolve()
    groups: dict[tuple[str, int, int], dict[str, object]] = {}
    targets: dict[str, dict[str, int]] = {}
    for objdir in sorted((tree / "build").rglob("*.dir")):
        name = objdir.name.removesuffix(".dir")
        if not name.startswith("ntsmc_") or not name.endswith(("_fmi2", "_fmi3")) or "state_fields" in name:
            continue  # the FMU targets, not the test programs built from the same sources
        total = taken_total = 0
        for f in _gcov(objdir, work / name):
            path = Path(f["file"])
            path = path if path.is_absolute() else (objdir / path).resolve()
            if src_root not in path.parents or path.parent.name in ("core", "tests"):
                continue  # the core is verification/coverage.py's, the test drivers are not the FMU's
            rel = path.relative_to(src_root).as_posix()
            for line in f["lines"]:
                br = line.get("branches", [])
                if not br:
                    continue
                key = (rel, int(line["line_number"]), len(br))
                g = groups.setdefault(key, {"taken": set(), "targets": []})
                g["taken"] |= {i for i, b in enumerate(br) if b["count"] > 0}  # type: ignore[operator]
                g["targets"].append(name)  # type: ignore[union-attr]
                total += len(br)
                taken_total += sum(1 for b in br if b["count"] > 0)
        targets[name] = {"branches": total, "taken": taken_total}
    files: dict[str, dict[str, object]] = {}
    for (rel, line, nbr), g in sorted(groups.items()):
        entry = files.setdefault(rel, {"branches": 0, "taken": 0, "uncovered": []})
        ntaken = len(g["taken"])  # type: ignore[arg-type]
        entry["branches"] = int(entry["branches"]) + nbr  # type: ignore[call-overload]
        entry["taken"] = int(entry["taken"]) + ntaken  # type: ignore[call-overload]
        if ntaken < nbr:
            text = (src_root / rel).read_text(encoding="utf-8").splitlines()[line - 1].strip()
            entry["uncovered"].append(  # type: ignore[union-attr]
                {"line": line, "not_taken": nbr - ntaken, "source": text, "targets": sorted(g["targets"])}  # type: ignore[arg-type]
            )
    return {"targets": targets, "files": files}


def run(tests: tuple[str, ...] = TESTS, jobs: int = 2, progress=print) -> dict[str, object]:
    """Copy the tree, build it with --coverage, run the tests there, read the counts: the record."""
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="ntsmc-fmu-coverage-") as tmp:
        tree = Path(tmp) / "tree"
        copy_tree(tree)
        env = _env(tree)
        progress("building the FMUs with --coverage (host platform)")
        built = subprocess.run([sys.executable, "-m", "ntsmc.build"], cwd=tree, env=env, capture_output=True, text=True)
        if built.returncode != 0:
            raise RuntimeError(f"the coverage build failed:\n{(built.stderr or built.stdout)[-2000:]}")
        progress(f"running {' '.join(tests)} on them (minutes)")
        proc = subprocess.run(
            [sys.executable, "-m", "pytest", "-q", "-rfEs", "-p", "no:cacheprovider", "-n", str(jobs), *tests]
            # the record being made is checked by the first; the second runs the docs' commands in a git checkout
            + ["--ignore=tests/test_fmu_coverage.py", "--ignore=tests/test_docs_commands.py"],
            cwd=tree,
            env=env,
            capture_output=True,
            text=True,
            check=False,
        )
        counts = measure(tree, Path(tmp) / "gcov")
    files = counts["files"]
    total = sum(int(f["branches"]) for f in files.values())  # type: ignore[union-attr, call-overload]
    taken = sum(int(f["taken"]) for f in files.values())  # type: ignore[union-attr, call-overload]
    summary = proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else ""
    failures = re.findall(r"^(?:FAILED|ERROR) (\S+)", proc.stdout, flags=re.MULTILINE)
    skips = re.findall(r"^SKIPPED \[\d+\] (.+)$", proc.stdout, flags=re.MULTILINE)
    return {
        "what": "branch coverage of the FMUs' wrapper and model sources (fmu_src/fmi, fmu_src/<Model>) by the "
        "suite, every FMU target built with gcc --coverage (gcov)",
        "tests": list(tests),
        "tests_passed": proc.returncode == 0,
        "tests_summary": summary,
        "tests_failed": failures,
        "tests_skipped": sorted(set(skips)),  # where and why, as pytest reports them
        "branches": total,
        "taken": taken,
        "percent": round(100.0 * taken / total, 1) if total else 0.0,
        "seconds": round(time.perf_counter() - t0, 1),
        "targets": counts["targets"],
        "files": files,
    }


def main(argv: list[str] | None = None) -> int:
    """Command line: measure and write DIR/fmu_coverage.json."""
    ap = argparse.ArgumentParser(prog="python -m ntsmc.verification.fmu_coverage", description=__doc__.splitlines()[0])
    ap.add_argument("--tests", nargs="+", default=list(TESTS), help="the test files to run")
    ap.add_argument("--jobs", type=int, default=2, help="test worker processes (default 2)")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results", help="directory of fmu_coverage.json")
    args = ap.parse_args(argv)
    refusal = out_and_jobs_refusal(args.out, args.jobs, "fmu_coverage.json goes into it")
    if refusal:
        print(refusal, file=sys.stderr)
        return 2
    try:
        record = run(tuple(args.tests), args.jobs)
    except RuntimeError as exc:
        print(exc, file=sys.stderr)
        return 1
    args.out.mkdir(parents=True, exist_ok=True)
    with atomic_path(args.out / "fmu_coverage.json") as tmp:
        Path(tmp).write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
    print(f"{record['taken']} of {record['branches']} branches taken ({record['percent']} %)")
    print(f"tests: {record['tests_summary']}")
    return 0 if record["tests_passed"] else 1


if __name__ == "__main__":
    sys.exit(main())
