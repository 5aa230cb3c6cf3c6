"""Benchmark of `ntsmc reproduce`: two 10 s runs at Ts = 1e-4 (2 × 100,000 controller steps).

Target: ≤ 20 s wall on a 2-core machine. Measures, side by side in one run, the
median wall time of the whole command (simulation, metrics, figures, files), of
the two simulations alone in the native engine, and of the Python oracle on a
1 s slice (scaled to 10 s), and prints their ratios. Writes
benchmarks/results/reproduce.json.

    .venv/bin/python benchmarks/bench_reproduce.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from baseline import Measured, bench_main  # noqa: E402

from ntsmc.scenarios import paper_scenario, run  # noqa: E402


def _median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def bench(args: argparse.Namespace, work: Path, rev: str | None) -> Measured:
    """The whole command, the two native simulations and the oracle's slice: benchmarks/results/reproduce.json."""
    sc = paper_scenario()
    cmd = [sys.executable, "-m", "ntsmc", "reproduce", "--out", str(work / "out")]
    whole = _median_time(lambda: subprocess.run(cmd, check=True, capture_output=True), args.repeat)
    native = _median_time(lambda: [run(sc, law, engine="native") for law in ("st-ntsmc", "c-tsmc")], args.repeat)
    short = sc.with_(T=1.0)
    python_1s = _median_time(
        lambda: [run(short, law, engine="python") for law in ("st-ntsmc", "c-tsmc")], max(1, args.repeat // 2)
    )
    python = python_1s * 10.0
    res = {
        "what": "ntsmc reproduce: 2 x 10 s at Ts = 1e-4 (2 x 100,000 steps)",
        "machine": f"{platform.machine()}, {platform.python_implementation()} {platform.python_version()}",
        "repeat": args.repeat,
        "reproduce_command_s": whole,
        "native_simulations_s": native,
        "python_oracle_simulations_s (from 1 s slice x 10)": python,
        "ratio_python_over_native": python / native,
        "target_s": 20.0,
        "meets_target": whole <= 20.0,
    }

    def show() -> None:
        print("| measurement (median of %d) | wall time |" % args.repeat)
        print("|---|---|")
        print(f"| `ntsmc reproduce` (whole command) | {whole:.2f} s |")
        print(f"| two 10 s simulations, native engine | {native:.3f} s |")
        print(f"| two 10 s simulations, Python oracle | {python:.1f} s |")
        print(f"| Python oracle / native | {python / native:.0f}x |")

    return Measured(res, show)


def main() -> None:
    bench_main(
        __doc__,
        "reproduce",
        bench,
        options=lambda ap: ap.add_argument("--repeat", type=int, default=5, help="runs of each (medians reported)"),
    )


if __name__ == "__main__":
    main()
