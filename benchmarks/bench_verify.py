"""Benchmark of `ntsmc verify`: the whole suite, target <= 60 s wall on a 2-core machine.

Runs the command end to end (`python -m ntsmc verify --json`, a fresh interpreter per
round, so imports and CasADi/z3 set-up are included) --repeat times and records the median
wall time, and the per-check seconds from the records of each round (medians). The machine
may be shared: the load average before and after is recorded with the figures. Writes
benchmarks/results/verify.json and prints a Markdown table.

    .venv/bin/python benchmarks/bench_verify.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TARGET_S = 60.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    load_before = os.getloadavg()[0]
    walls: list[float] = []
    per_check: dict[str, list[float]] = {}
    verdicts: dict[str, str] = {}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "verify.json"
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            subprocess.run(
                [sys.executable, "-m", "ntsmc", "verify", "--json", str(out)],
                cwd=ROOT,
                check=True,
                stdout=subprocess.DEVNULL,
            )
            walls.append(time.perf_counter() - t0)
            for rec in json.loads(out.read_text()):
                per_check.setdefault(rec["id"], []).append(float(rec["evidence"]["seconds"]))
                verdicts[rec["id"]] = rec["verdict"]
    med = statistics.median(walls)
    result = {
        "what": "ntsmc verify --json (all checks, fresh interpreter per round)",
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, CPython {platform.python_version()}",
        "load_average_before_after": [round(load_before, 2), round(os.getloadavg()[0], 2)],
        "repeat": args.repeat,
        "wall_s_median": med,
        "wall_s_all": walls,
        "per_check_s_median": {k: statistics.median(v) for k, v in per_check.items()},
        "verdicts": verdicts,
        "target_s": TARGET_S,
        "meets_target": med <= TARGET_S,
    }
    dest = ROOT / "benchmarks" / "results" / "verify.json"
    dest.parent.mkdir(parents=True, exist_ok=True)
    dest.write_text(json.dumps(result, indent=2) + "\n")
    print(
        f"| ntsmc verify | median {med:.1f} s over {args.repeat} | target ≤ {TARGET_S:.0f} s | "
        f"{'meets' if med <= TARGET_S else 'misses'} |"
    )
    print("\n| check | median s |\n|---|---|")
    for k, v in result["per_check_s_median"].items():
        print(f"| {k} | {v:.2f} |")


if __name__ == "__main__":
    main()
