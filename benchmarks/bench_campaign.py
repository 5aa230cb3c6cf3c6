"""Benchmark of robustness campaigns: ten-second closed-loop runs at Ts = 1e-4 per minute.

Target: >= 1000 runs per minute on 2 cores with the native engine. Runs the
campaign of examples/campaign.toml (ST-NTSMC and C-TSMC, random q(0),
payload, m1, friction) end to end through `run_campaign` -- sampling,
closed loop in the C core, metrics, one SQLite commit per row -- with
1 worker (in this process), a 2-process local pool and a 2-worker Dask
LocalCluster, side by side in one run, and reports median throughput, the
1 -> 2 worker scaling and where the time of one run goes. The machine may be
shared: the load average before and after is recorded with the figures.
Writes benchmarks/results/campaign.json and prints a Markdown table.

    .venv/bin/python benchmarks/bench_campaign.py [--runs 120] [--repeat 3] [--no-dask]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import tempfile
import time
from contextlib import ExitStack
from pathlib import Path
from typing import Any, Callable

ROOT = Path(__file__).resolve().parent.parent
TARGET_PER_MIN = 1000.0


def _median_time(fn: Callable[[], Any], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _per_run(tasks: list[dict[str, Any]], fn: Callable[[dict[str, Any]], Any]) -> dict[str, float]:
    """Mean wall, user and system time of fn over the tasks (os.times: this process)."""
    t0, w0 = os.times(), time.perf_counter()
    for t in tasks:
        fn(t)
    t1, w1 = os.times(), time.perf_counter()
    n = len(tasks)
    return {"wall_s": (w1 - w0) / n, "user_s": (t1.user - t0.user) / n, "sys_s": (t1.system - t0.system) / n}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=120, help="closed-loop runs per campaign (even)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-dask", action="store_true", help="leave out the Dask LocalCluster measurement")
    args = ap.parse_args()

    from ntsmc.campaign import (
        Store,
        execute,
        keep_run_memory,
        load_core,
        load_spec,
        parse_spec,
        run_campaign,
        run_metrics,
        simulate_task,
    )

    spec = load_spec(ROOT / "examples" / "campaign.toml").to_spec()
    spec["samples"] = max(1, args.runs // 2)  # two controllers per sample
    camp = parse_spec(spec)
    assert camp.T == 10.0 and camp.Ts == 1e-4 and camp.engine == "native"
    load_before = os.getloadavg()

    # where the time of one run goes: first with glibc's default allocator, then as the campaign runs
    tasks = [camp.task(i, c.label) for i in range(4) for c in camp.controllers]
    execute(tasks[0])  # load the C core
    per_run = {"default_allocator": _per_run(tasks, execute)}
    keep_run_memory()
    per_run["keep_run_memory"] = _per_run(tasks, execute)
    per_run["closed_loop_in_C_with_marshalling"] = _per_run(tasks, simulate_task)
    results = [simulate_task(t) for t in tasks]
    t0 = time.perf_counter()
    for r, t in zip(results, tasks):
        run_metrics(r, t)
    per_run["metrics_wall_s"] = (time.perf_counter() - t0) / len(tasks)
    with tempfile.TemporaryDirectory() as tmp, Store(Path(tmp) / "s.db") as st:
        rows = [execute(t) for t in tasks]
        t0 = time.perf_counter()
        for k, r in enumerate(rows):
            st.add({**r, "sample": 1000 + k}, 0)
        per_run["sqlite_commit_wall_s"] = (time.perf_counter() - t0) / len(rows)

    cpu: dict[str, float] = {}
    cores: dict[str, list[float]] = {}

    def campaign(name: str, **kw: Any) -> Callable[[], None]:
        def go() -> None:
            with tempfile.TemporaryDirectory() as tmp:
                res = run_campaign(camp, Path(tmp) / "b.db", **kw)
                assert res.completed == camp.n_runs
                with Store(Path(tmp) / "b.db") as st:
                    rows = st.rows()
                cpu[name] = statistics.median(r["cpu_s"] for r in rows)
                # CPU time the runs got per second of wall time: 2.0 when two free cores did the work
                cores.setdefault(name, []).append(sum(r["cpu_s"] for r in rows) / res.wall_s)

        return go

    configs: list[tuple[str, dict[str, Any]]] = [
        ("1 worker (in process)", {"workers": 1}),
        ("2 workers (process pool)", {"workers": 2}),
    ]
    times: dict[str, list[float]] = {}
    with ExitStack() as stack:
        if not args.no_dask:
            from distributed import Client, LocalCluster

            cluster = stack.enter_context(
                LocalCluster(
                    n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
                )
            )
            client = stack.enter_context(Client(cluster))
            client.run(load_core)  # before timing; Dask workers keep glibc's default allocator
            configs.append(("2 workers (Dask LocalCluster)", {"client": client}))
        # interleaved repetitions: on a shared machine every executor sees the same mix of load
        for _ in range(args.repeat):
            for name, kw in configs:
                times.setdefault(name, []).append(_median_time(campaign(name, **kw), 1))
    walls = {k: statistics.median(v) for k, v in times.items()}
    load_after = os.getloadavg()

    n = camp.n_runs
    per_min = {k: 60.0 * n / w for k, w in walls.items()}
    one, two = per_min["1 worker (in process)"], per_min["2 workers (process pool)"]
    res = {
        "what": (
            f"campaign of examples/campaign.toml: {n} runs of 10 s at Ts = 1e-4 (100,000 steps each), native engine"
        ),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, {platform.python_implementation()} "
        f"{platform.python_version()}",
        "load_average_before_after": [round(load_before[0], 2), round(load_after[0], 2)],
        "repeat": args.repeat,
        "wall_s": walls,
        "runs_per_minute": per_min,
        "scaling_1_to_2_workers": two / one,
        "per_run": per_run,
        "median_cpu_s_per_run_in_campaign": cpu,
        "cores_obtained": {k: statistics.median(v) for k, v in cores.items()},
        "runs_per_minute_with_2_free_cores_from_cpu_time": 2 * 60.0 / cpu["2 workers (process pool)"],
        "target_runs_per_minute_on_2_cores": TARGET_PER_MIN,
        "meets_target": two >= TARGET_PER_MIN,
    }
    out = ROOT / "benchmarks" / "results" / "campaign.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=2) + "\n")
    print(
        f"{n} ten-second runs at Ts = 1e-4, native engine (median of {args.repeat}; "
        f"load average {load_before[0]:.2f} -> {load_after[0]:.2f} on {os.cpu_count()} cores)\n"
    )
    print("| executor | wall time | runs per minute | cores obtained (run CPU time / wall) |")
    print("|---|---|---|---|")
    for k, w in walls.items():
        print(f"| {k} | {w:.2f} s | {per_min[k]:.0f} | {statistics.median(cores[k]):.2f} |")
    print(
        f"\nscaling 1 -> 2 workers: {two / one:.2f}x; target >= {TARGET_PER_MIN:.0f} runs/min on 2 cores: "
        f"{'met' if two >= TARGET_PER_MIN else 'NOT met'}\n"
    )
    print(f"| one run (mean of {len(tasks)}) | wall | user CPU | system CPU |")
    print("|---|---|---|---|")
    for key, label in (
        ("default_allocator", "whole run, glibc default (arrays page-faulted in every run)"),
        ("keep_run_memory", "whole run, as in a campaign (keep_run_memory)"),
        ("closed_loop_in_C_with_marshalling", "of which the C closed loop + result arrays"),
    ):
        p = per_run[key]
        print(f"| {label} | {1e3 * p['wall_s']:.1f} ms | {1e3 * p['user_s']:.1f} ms | {1e3 * p['sys_s']:.1f} ms |")
    print(f"| of which metrics (numpy) | {1e3 * per_run['metrics_wall_s']:.1f} ms | | |")
    print(f"| SQLite insert + commit (WAL) | {1e3 * per_run['sqlite_commit_wall_s']:.2f} ms | | |")
    print(
        "\nmedian CPU time per run inside the campaigns: "
        + ", ".join(f"{k}: {1e3 * v:.1f} ms" for k, v in cpu.items())
        + f"; two free cores at that CPU time: {res['runs_per_minute_with_2_free_cores_from_cpu_time']:.0f} runs/min"
    )


if __name__ == "__main__":
    main()
