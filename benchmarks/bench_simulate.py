"""Benchmark of the whole `ntsmc simulate` command: the paper scenario, 10 s, native engine, result file out.

Times the command as a user runs it (a new Python process: start-up, imports,
the C loop, the metrics, writing the result and its metrics) with CSV and
with Parquet output, and, side by side in the same run, the command of a
baseline commit (--baseline, default the commit before the libm reuse; its
tree extracted and built in a temporary directory outside the timing)
writing CSV. The commands take turns in every round, so the ratio compares
runs made under the same machine load (the load average is recorded, and
the CPU time of each command beside its wall time: on a shared machine it
leaves out the waits for a core). Every command runs from bytecode caches,
as a user's second run does (in a directory of the benchmark's own, also
where the environment turns their writing off). Checks that the current and the baseline
CSV hold the same values bit for bit, and that the Parquet file holds them
too. Writes benchmarks/results/simulate.json.

    .venv/bin/python benchmarks/bench_simulate.py [--rounds 7] [--baseline REV] [--no-baseline]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
from pathlib import Path

import numpy as np

from ntsmc.result import read_columns

sys.path.insert(0, str(Path(__file__).resolve().parent))
from baseline import DEFAULT, Measured, bench_main, load_average, timed, tree  # noqa: E402

TARGET_CSV_S = 0.5


def _command(tree_root: Path | None, out: Path) -> tuple[list[str], dict[str, str]]:
    """argv and environment of `ntsmc simulate --out out` for the current tree (None) or another one."""
    env = dict(os.environ)
    # As a user runs it a second time: from bytecode caches (the warm-up run writes them). An environment that
    # turns their writing off (PYTHONDONTWRITEBYTECODE) would time the compilation of every module instead; the
    # caches go to a directory of the benchmark's own, next to the output, never into a source tree.
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    env["PYTHONPYCACHEPREFIX"] = str(out.parent / "pycache")
    if tree_root is not None:  # the baseline's package first on the path (the editable install comes after)
        env["PYTHONPATH"] = str(tree_root) + os.pathsep + env.get("PYTHONPATH", "")
    return [sys.executable, "-m", "ntsmc", "simulate", "--out", str(out)], env


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def measure(args: argparse.Namespace, work: Path, rev: str | None) -> Measured:
    """Rounds of `ntsmc simulate` (CSV, Parquet, the baseline's CSV); the record of benchmarks/results/simulate.json."""
    cmds: dict[str, tuple[list[str], dict[str, str]]] = {
        "csv": _command(None, work / "run.csv"),
        "parquet": _command(None, work / "run.parquet"),
    }
    if rev is not None:
        base = tree(rev, work / "baseline")
        print(f"building the baseline {rev[:10]} in {base} ...", flush=True)
        argv, env = _command(base, work / "x")
        subprocess.run([sys.executable, "-m", "ntsmc.build"], env=env, cwd=base, check=True, capture_output=True)
        cmds["baseline csv"] = _command(base, work / "baseline.csv")
    for argv, env in cmds.values():  # warm: build check, bytecode caches (written here), page cache
        timed(argv, env, work)
    load_before = load_average()
    walls: dict[str, list[float]] = {k: [] for k in cmds}
    cpus: dict[str, list[float]] = {k: [] for k in cmds}
    for r in range(args.rounds):
        for key, (argv, env) in cmds.items():
            wall, cpu = timed(argv, env, work)
            walls[key].append(wall)
            cpus[key].append(cpu)
        print(
            f"round {r + 1}/{args.rounds}: "
            + ", ".join(f"{k} {walls[k][-1]:.3f} s ({cpus[k][-1]:.3f} s CPU)" for k in walls),
            flush=True,
        )
    load_after = load_average()

    cur = read_columns(work / "run.csv")
    pq = read_columns(work / "run.parquet")
    checks = {"parquet_equals_csv_bits": all(np.array_equal(_bits(cur[k]), _bits(pq[k])) for k in cur)}
    if rev is not None:
        old = np.loadtxt(work / "baseline.csv", delimiter=",", skiprows=1, ndmin=2)
        checks["csv_equals_baseline_csv_bits"] = old.shape[1] == len(cur) and all(
            np.array_equal(_bits(old[:, i]), _bits(col)) for i, col in enumerate(cur.values())
        )
    files = (("csv", "run.csv"), ("parquet", "run.parquet"), ("baseline csv", "baseline.csv"))
    sizes = {k: (work / n).stat().st_size for k, n in files if (work / n).exists()}

    med = {k: statistics.median(v) for k, v in walls.items()}
    result = {
        "what": "ntsmc simulate (paper scenario, st-ntsmc, 10 s at Ts = 1e-4: 100,001 rows x 15 columns, native "
        "engine), whole command in a new process",
        "machine": platform.platform(),
        "python": platform.python_version(),
        "cpus": os.cpu_count(),
        "load_average_before_after": [load_before, load_after],
        "rounds": args.rounds,
        "target_csv_s": TARGET_CSV_S,
        "median_s": med,
        "min_s": {k: min(v) for k, v in walls.items()},
        "median_cpu_s": {k: statistics.median(v) for k, v in cpus.items()},
        "runs_cpu_s": cpus,
        "runs_s": walls,
        "file_bytes": sizes,
        "checks": checks,
        "baseline": None
        if rev is None
        else {"rev": args.baseline, "commit": rev, "ratio_csv_current_over_baseline": med["csv"] / med["baseline csv"]},
    }

    def show() -> None:
        print()
        print("| `ntsmc simulate`, 10 s, native | median s | min s | median CPU s | target |")
        print("|---|---|---|---|---|")
        for k in walls:
            print(
                f"| {k} | {med[k]:.3f} | {min(walls[k]):.3f} | {statistics.median(cpus[k]):.3f} | "
                f"{'≤ 0.5' if k == 'csv' else ''} |"
            )
        if rev is not None:
            print(f"current / baseline (CSV): {med['csv'] / med['baseline csv']:.2f}")
        print(f"checks: {checks}; load average before / after: {load_before} / {load_after}")

    return Measured(result, show)


def main() -> None:
    bench_main(
        __doc__,
        "simulate",
        measure,
        rounds=7,
        baseline=DEFAULT,
        baseline_help="commit whose `ntsmc simulate` is timed beside the current one",
        indent=1,
        final_newline=False,
    )


if __name__ == "__main__":
    main()
