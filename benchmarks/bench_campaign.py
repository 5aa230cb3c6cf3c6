"""Benchmark of robustness campaigns: ten-second closed-loop runs at Ts = 1e-4 per minute.

Targets: >= 3000 runs per minute on 2 free cores with the local process pool, and Dask with 2 workers
at least 1.6 times Dask with 1 worker. Runs the campaign of examples/campaign.toml (ST-NTSMC and C-TSMC,
random q(0), payload, m1, friction) end to end through `run_campaign` -- sampling, closed loop in the C
core, metrics, SQLite commits -- side by side in one run, in interleaved repetitions:

* 1 worker (the campaign's own process) and a 2-process local pool;
* Dask LocalClusters of 1 and of 2 worker processes (one thread each; workers set up once, as always);
* the previous code (--baseline REV, default the commit before runs were batched per task) with a
  2-process pool and a 2-worker Dask cluster, in a subprocess on its own C core, built from its tree, so
  that the ratio is that of the whole code (--baseline-core current: on the current C core library
  through NTSMC_CORE_LIB, for the ratio of the campaign machinery alone, where the C interface is the
  same). Its rows must equal the current ones.

Medians of the repetitions. The machine may be shared: the load average before and after is recorded,
and beside the wall-clock figures the CPU time of every process of a campaign (this process with the
Dask scheduler and client, the pool's or the cluster's worker and nanny processes) per run. From it:
what free cores would give, 60 / (CPU s per run of the whole campaign) runs per minute per core; with
two workers on two free cores twice that; with one worker on two free cores the worker's own CPU time
is the limit (the rest runs on the other core). Writes benchmarks/results/campaign.json and prints
Markdown tables. About two minutes on two quiet cores.

    ./run python benchmarks/bench_campaign.py [--runs 120] [--repeat 3] [--no-dask] [--no-baseline]
        [--baseline REV] [--baseline-core current|own]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))
from baseline import Measured, bench_main, load_average, tree  # noqa: E402

TARGET_POOL_PER_MIN = 3000.0  # runs per minute on 2 free cores, local process pool
TARGET_DASK_SCALING = 1.6  # Dask, 2 workers over 1 worker, on 2 cores
# The commit before campaign runs were batched per task, Dask workers set up once and the metrics vectorised
BASELINE = "a92d880"
VOLATILE = ("runtime_s", "cpu_s", "worker", "session", "finished")


def _self_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)  # children that were waited for: the pool's processes
    return r.ru_utime + r.ru_stime


def _procs_cpu(procs: list[Any]) -> float:
    total = 0.0
    for p in procs:
        try:
            total += sum(p.cpu_times()[:2])
        except Exception:  # noqa: BLE001 - a process that ended (a nanny restarting a worker) has no more time
            pass
    return total


def _dask_cli() -> list[str]:
    script = Path(sys.executable).with_name("dask")
    return [str(script)] if script.is_file() else [sys.executable, "-m", "dask"]


class Cluster:
    """A Dask cluster of `dask scheduler` and `dask worker` processes on 127.0.0.1 (the kernel picks the
    port), each in a process group of its own, so that its CPU time is its own and not this process's."""

    def __init__(self, workers: int, tmp: Path, env: dict[str, str] | None = None) -> None:
        import psutil

        self.popens: list[subprocess.Popen[bytes]] = []
        sched = tmp / f"scheduler-{workers}-{id(self)}.json"
        common: dict[str, Any] = {
            "env": env,
            "cwd": tmp,
            "stdin": subprocess.DEVNULL,
            "stdout": subprocess.DEVNULL,
            "stderr": subprocess.DEVNULL,
            "start_new_session": True,
        }
        self.popens.append(
            subprocess.Popen(
                [*_dask_cli(), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard"]
                + ["--scheduler-file", str(sched), "--idle-timeout", "600"],
                **common,
            )
        )
        deadline = time.monotonic() + 120
        while not (sched.is_file() and sched.read_text().strip()):
            if self.popens[0].poll() is not None or time.monotonic() > deadline:
                self.close()
                raise SystemExit("the dask scheduler did not start")
            time.sleep(0.1)
        self.address = json.loads(sched.read_text())["address"]
        self.popens.append(
            subprocess.Popen(
                [*_dask_cli(), "worker", self.address, "--host", "127.0.0.1", "--nworkers", str(workers)]
                + ["--nthreads", "1", "--no-dashboard", "--death-timeout", "60"]
                + ["--local-directory", str(tmp / "dask-worker-space")],
                **common,
            )
        )
        from distributed import Client

        with Client(self.address, timeout=60) as client:
            client.wait_for_workers(workers, timeout=120)
            import importlib.util

            self.packages = {s.origin for s in client.run(importlib.util.find_spec, "ntsmc").values()}
        sched_proc, worker_proc = (psutil.Process(p.pid) for p in self.popens)
        self.others = [sched_proc, *sched_proc.children(recursive=True)]
        self.workers = [worker_proc, *worker_proc.children(recursive=True)]  # the CLI, nannies, workers

    def pause(self) -> None:
        """Stop every process of the cluster (SIGSTOP), so that its idle activity takes no CPU from another."""
        for p in self.popens:
            os.killpg(p.pid, signal.SIGSTOP)

    def resume(self) -> None:
        for p in reversed(self.popens):  # the scheduler last... and first to answer: both are back at once
            os.killpg(p.pid, signal.SIGCONT)

    def close(self) -> None:
        for p in self.popens:
            try:
                os.killpg(p.pid, signal.SIGCONT)  # a stopped process cannot act on SIGTERM
            except ProcessLookupError:
                pass
        for p in reversed(self.popens):
            if p.poll() is None:
                try:
                    os.killpg(p.pid, signal.SIGTERM)
                    p.wait(timeout=15)
                except (ProcessLookupError, subprocess.TimeoutExpired):
                    pass
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.wait(timeout=15)


def _stripped(db: Path) -> list[dict[str, Any]]:
    from ntsmc.campaign import Store

    with Store(db) as st:
        return [{k: v for k, v in r.items() if k not in VOLATILE} for r in st.rows()]


def idle_rates(workers: list[Any], others: list[Any], seconds: float = 2.0) -> tuple[float, float]:
    """CPU seconds per second that a cluster's worker processes and its scheduler use while idle."""
    w0, o0, t0 = _procs_cpu(workers), _procs_cpu(others), time.perf_counter()
    time.sleep(seconds)
    dt = time.perf_counter() - t0
    return (_procs_cpu(workers) - w0) / dt, (_procs_cpu(others) - o0) / dt


def measure(
    camp: Any,
    kw: dict[str, Any],
    workers: list[Any],
    others: list[Any],
    keep_rows: bool = False,
    idle: tuple[float, float] = (0.0, 0.0),
) -> dict[str, Any]:
    """One campaign: wall time, CPU time of all its processes and of its workers, the rows if asked.

    workers, others: psutil handles of a Dask cluster's worker (and nanny) processes and of its scheduler;
    a local pool's processes are this process's children, reaped when the campaign ends. idle: the
    cluster's idle CPU rates (idle_rates), for the part of its CPU time that the wall time, not the
    runs, accounts for.
    """
    from ntsmc.campaign import Store, run_campaign

    with tempfile.TemporaryDirectory() as tmp:
        db = Path(tmp) / "b.db"
        s0, c0, w0, o0 = _self_cpu(), _children_cpu(), _procs_cpu(workers), _procs_cpu(others)
        t0 = time.perf_counter()
        res = run_campaign(camp, db, **kw)
        wall = time.perf_counter() - t0
        own, children = _self_cpu() - s0, _children_cpu() - c0
        cluster_workers, cluster_others = _procs_cpu(workers) - w0, _procs_cpu(others) - o0
        assert res.completed == camp.n_runs, (res.completed, camp.n_runs)
        with Store(db) as st:
            run_cpu = sum(r["cpu_s"] for r in st.rows())
        worker_cpu = children + cluster_workers
        out = {
            "wall_s": wall,
            "cpu_s": own + children + cluster_workers + cluster_others,
            "worker_cpu_s": worker_cpu if worker_cpu > 0 else run_cpu,  # in process (1 worker): the runs' own
            "runs_cpu_s": run_cpu,
            "idle_worker_cpu_s": idle[0] * wall,
            "idle_cpu_s": (idle[0] + idle[1]) * wall,
            "idle_rate": idle[0] + idle[1],
            "idle_worker_rate": idle[0],
            "chunk": getattr(res, "chunk", 1),
        }
        if keep_rows:
            out["rows"] = _stripped(db)
    return out


def _campaign(runs: int) -> Any:
    from ntsmc.campaign import load_spec, parse_spec

    spec = load_spec(ROOT / "examples" / "campaign.toml").to_spec()
    spec["samples"] = max(1, runs // 2)  # two controllers per sample
    camp = parse_spec(spec)
    assert camp.T == 10.0 and camp.Ts == 1e-4 and camp.engine == "native"
    return camp


def baseline_main(runs: int, scheduler: str | None) -> None:
    """--as-baseline: in a subprocess on the baseline's package; prints one JSON line per measurement."""
    import ntsmc

    print(json.dumps({"package": ntsmc.__file__}), flush=True)
    camp = _campaign(runs)
    configs: list[tuple[str, dict[str, Any], list[Any], list[Any]]] = [("pool 2", {"workers": 2}, [], [])]
    if scheduler is not None:
        import psutil

        pids = json.loads(os.environ["BENCH_CLUSTER_PIDS"])
        workers, others = ([psutil.Process(p) for p in pids[k]] for k in ("workers", "others"))
        configs.append(("dask 2", {"scheduler": scheduler}, workers, others))
    idle = tuple(json.loads(os.environ.get("BENCH_CLUSTER_IDLE", "[0, 0]")))
    pgids = json.loads(os.environ.get("BENCH_CLUSTER_PGIDS", "[]"))
    for name, kw, workers, others in configs:
        for g in pgids if workers else ():  # the benchmark keeps the cluster stopped while it is not measured
            os.killpg(g, signal.SIGCONT)
        try:
            m = measure(camp, kw, workers, others, keep_rows=True, idle=idle if workers else (0.0, 0.0))
        finally:
            for g in pgids if workers else ():
                os.killpg(g, signal.SIGSTOP)
        print(json.dumps({"name": name, **m}), flush=True)


def _per_run(tasks: list[dict[str, Any]], fn: Callable[[dict[str, Any]], Any]) -> dict[str, float]:
    """Mean wall, user and system time of fn over the tasks (os.times: this process)."""
    t0, w0 = os.times(), time.perf_counter()
    for t in tasks:
        fn(t)
    t1, w1 = os.times(), time.perf_counter()
    n = len(tasks)
    return {"wall_s": (w1 - w0) / n, "user_s": (t1.user - t0.user) / n, "sys_s": (t1.system - t0.system) / n}


def where_the_time_goes(camp: Any) -> dict[str, Any]:
    """One run's parts, in this process: closed loop with its result arrays, metrics (reference and
    vectorised), row marshalling and an SQLite commit."""
    import numpy as np

    from ntsmc.campaign import Store, execute, keep_run_memory, load_core, simulate_task
    from ntsmc.campaign.spec import metrics_window
    from ntsmc.metrics import joint_metrics, vectorised_metrics

    tasks = [camp.task(i, c.label) for i in range(4) for c in camp.controllers]
    load_core()
    execute(tasks[0])
    per_run: dict[str, Any] = {"default_allocator": _per_run(tasks, execute)}
    keep_run_memory()
    per_run["keep_run_memory"] = _per_run(tasks, execute)
    per_run["closed_loop_in_C_with_marshalling"] = _per_run(tasks, simulate_task)
    ref, vec = [], []
    for t in tasks:  # each right after its run, as in a campaign (the result's arrays not in cache); CPU time
        w, et = metrics_window(t["T"]), t["error_time"] - 1e-9 * t["Ts"]
        res = simulate_task(t)
        t0 = time.thread_time()
        joint_metrics(res, window_start=w)  # and the previous code's max |e| terms
        float(np.max(np.abs(res.e[res.t >= et]))), float(np.max(np.abs(res.e[-1])))
        ref.append(time.thread_time() - t0)
        del res
        res = simulate_task(t)
        t0 = time.thread_time()
        vectorised_metrics(res, window_start=w, error_time=et)
        vec.append(time.thread_time() - t0)
        del res
    per_run["metrics_reference_cpu_s"] = statistics.median(ref)
    per_run["metrics_vectorised_cpu_s"] = statistics.median(vec)
    with tempfile.TemporaryDirectory() as tmp, Store(Path(tmp) / "s.db") as st:
        rows = [execute(t) for t in tasks]
        t0 = time.perf_counter()
        for k, r in enumerate(rows):
            st.add({**r, "sample": 1000 + k}, 0)
        per_run["sqlite_commit_wall_s"] = (time.perf_counter() - t0) / len(rows)
    return per_run


class BaselineFailed(Exception):
    """The previous code could not be measured (e.g. its Python no longer fits the current C core)."""


def _baseline(base: dict[str, Any], argv: list[str], results: dict[str, list], rows: dict[str, list]) -> None:
    """Run the baseline's campaigns in a subprocess on its own package, collecting its measurements."""
    proc = subprocess.run(argv, env=base["env"], cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        raise BaselineFailed(f"the baseline {base['rev']} failed: {proc.stderr.strip().splitlines()[-1:]}")
    for line in proc.stdout.splitlines():
        m = json.loads(line)
        if "package" in m:
            if not Path(m["package"]).resolve().is_relative_to(base["src"].resolve()):
                raise BaselineFailed(f"the baseline ran {m['package']}, not the package of {base['src']}")
            continue
        name = {"pool 2": "2 workers (process pool)", "dask 2": "Dask, 2 workers"}[m.pop("name")]
        name = f"previous code: {name}"
        rows.setdefault(name, m.pop("rows"))
        results.setdefault(name, []).append(m)


def options(ap: argparse.ArgumentParser) -> None:
    """The campaign's size, the executors and the baseline's C core, beside bench_main's --baseline."""
    ap.add_argument("--runs", type=int, default=120, help="closed-loop runs per campaign (even)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-dask", action="store_true", help="leave out the Dask cluster measurements")
    ap.add_argument(
        "--baseline-core",
        choices=("current", "own"),
        default="own",
        help="the C core the previous code runs on: its own, built from its tree (the ratio is the whole "
        "code's; the default, as the C interface has changed since the default baseline) or the current "
        "build's (the ratio is the campaign code's alone; needs the same C interface)",
    )
    ap.add_argument("--as-baseline", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--scheduler", default=None, help=argparse.SUPPRESS)


def bench(args: argparse.Namespace, work: Path, rev: str | None) -> Measured:
    """Every executor, interleaved with the baseline's; the record of benchmarks/results/campaign.json. With
    --as-baseline (the baseline's subprocess) the measurements go to stdout for the parent, and no record."""
    if args.as_baseline:
        baseline_main(args.runs, args.scheduler)
        return Measured(None, lambda: None)

    from ntsmc import native

    camp = _campaign(args.runs)
    small = _campaign(8)
    load_before = load_average()
    t_start = time.perf_counter()
    per_run = where_the_time_goes(camp)

    results: dict[str, list[dict[str, Any]]] = {}
    rows: dict[str, list[dict[str, Any]]] = {}
    clusters: list[Cluster] = []
    tmp = work
    try:
        configs: list[tuple[str, dict[str, Any], Cluster | None]] = [
            ("1 worker (in process)", {"workers": 1}, None),
            ("2 workers (process pool)", {"workers": 2}, None),
        ]
        if not args.no_dask:
            for n in (1, 2):
                clusters.append(Cluster(n, tmp))
                clusters[-1].pause()
                # the CLI's path: run_campaign connects to the scheduler's address itself
                name = f"Dask, {n} worker{'s' if n > 1 else ''}"
                configs.append((name, {"scheduler": clusters[-1].address}, clusters[-1]))

        def run(name: str, kw: dict[str, Any], cluster: Cluster | None, c: Any, **more: Any) -> dict[str, Any]:
            # only the cluster measured runs: the others are stopped, their idle activity takes nothing
            if cluster is None:
                return measure(c, kw, [], [], **more)
            cluster.resume()
            try:
                return measure(c, kw, cluster.workers, cluster.others, **more)
            finally:
                cluster.pause()

        for name, kw, cluster in configs:
            run(name, kw, cluster, small)  # warm: worker set-up, C core loaded, caches
        idle: dict[str, tuple[float, float]] = {}
        for name, _, cluster in configs:
            if cluster is not None:
                cluster.resume()
                idle[name] = idle_rates(cluster.workers, cluster.others)
                cluster.pause()
        base = None
        if rev is not None:
            src = tree(rev, tmp / "baseline")
            env = {**os.environ, "PYTHONPATH": str(src) + os.pathsep + os.environ.get("PYTHONPATH", "")}
            if args.baseline_core == "current":  # the same C loop: only the campaign code differs
                env["NTSMC_CORE_LIB"] = native.core_library_path()
            else:
                env.pop("NTSMC_CORE_LIB", None)
                print(f"building the baseline {rev[:10]} (host only) ...", flush=True)
                build_env = {**env, "NTSMC_CROSS": "OFF"}
                subprocess.run([sys.executable, "-m", "ntsmc.build"], env=build_env, cwd=src, check=True)
            argv = [sys.executable, __file__, "--as-baseline"]
            if not args.no_dask:  # its own workers: they run the baseline's code
                bc = Cluster(2, tmp, env)
                clusters.append(bc)
                argv += ["--scheduler", bc.address]
                if not all(Path(p).resolve().is_relative_to(src.resolve()) for p in bc.packages):
                    raise SystemExit(f"the baseline's Dask workers import {bc.packages}, not {src}")
                pids = {k: [p.pid for p in getattr(bc, k)] for k in ("workers", "others")}
                env["BENCH_CLUSTER_PIDS"] = json.dumps(pids)
                env["BENCH_CLUSTER_PGIDS"] = json.dumps([p.pid for p in bc.popens])
                env["BENCH_CLUSTER_IDLE"] = json.dumps(idle_rates(bc.workers, bc.others))
                bc.pause()  # the baseline's subprocess resumes it for its Dask campaign only
            base = {"rev": args.baseline, "commit": rev, "env": env, "src": src, "core": args.baseline_core}
            try:
                _baseline(base, argv + ["--runs", "8"], results={}, rows={})  # warm: its workers load the C core
            except BaselineFailed as exc:
                base["error"] = str(exc)
        # interleaved repetitions: every executor sees the same mix of load
        for rep in range(args.repeat):
            for name, kw, cluster in configs:
                m = run(name, kw, cluster, camp, keep_rows=rep == 0, idle=idle.get(name, (0.0, 0.0)))
                if "rows" in m:
                    rows[name] = m.pop("rows")
                results.setdefault(name, []).append(m)
            if base is not None and "error" not in base:
                try:
                    _baseline(base, argv + ["--runs", str(args.runs)], results, rows)
                except BaselineFailed as exc:
                    base["error"] = str(exc)
    finally:
        for c in clusters:
            c.close()
    load_after = load_average()
    elapsed = time.perf_counter() - t_start

    n = camp.n_runs
    ref_rows = rows["1 worker (in process)"]
    identical = {k: v == ref_rows for k, v in rows.items()}
    fields = ("wall_s", "cpu_s", "worker_cpu_s", "idle_cpu_s", "idle_worker_cpu_s", "idle_rate", "idle_worker_rate")
    med = {k: {f: statistics.median(m[f] for m in v) for f in fields} for k, v in results.items()}
    table: dict[str, dict[str, Any]] = {}
    for k, m in med.items():
        workers = 1 if k.startswith("1 worker") or k.startswith("Dask, 1") else 2
        cpu_run, worker_run = m["cpu_s"] / n, m["worker_cpu_s"] / n
        # On 2 free cores: a Dask cluster's idle activity (heartbeats, monitors) takes its rate of the cores,
        # the rest of the CPU time is the runs'; two workers share both cores with everything else, and one
        # worker is bound by its own core (everything else fits on the other one).
        work, work_w = m["cpu_s"] - m["idle_cpu_s"], m["worker_cpu_s"] - m["idle_worker_cpu_s"]
        wall_free = work / (2 - m["idle_rate"])
        if workers == 1:
            wall_free = max(wall_free, work_w / (1 - m["idle_worker_rate"]))
        free = 60.0 * n / wall_free
        table[k] = {
            "wall_s": m["wall_s"],
            "runs_per_minute": 60.0 * n / m["wall_s"],
            "cores_obtained": m["cpu_s"] / m["wall_s"],
            "cpu_s_per_run_all_processes": cpu_run,
            "cpu_s_per_run_workers": worker_run,
            "idle_cpu_rate_of_the_cluster": m["idle_rate"],
            "runs_per_cpu_minute": 60.0 / cpu_run,
            "runs_per_minute_on_2_free_cores_from_cpu_time": free,
            "runs_per_task": results[k][0]["chunk"],
            "rows_identical_to_1_worker": identical.get(k),
        }
    pool = table["2 workers (process pool)"]
    res: dict[str, Any] = {
        "what": (
            f"campaign of examples/campaign.toml: {n} runs of 10 s at Ts = 1e-4 (100,000 steps each), native engine"
        ),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, {platform.python_implementation()} "
        f"{platform.python_version()}",
        "load_average_before_after": [load_before, load_after],
        "repeat": args.repeat,
        "benchmark_wall_s": elapsed,
        "executors": table,
        "per_run": per_run,
        "targets": {
            "pool_runs_per_minute_on_2_free_cores": TARGET_POOL_PER_MIN,
            "dask_2_over_1_worker": TARGET_DASK_SCALING,
        },
        "pool_runs_per_minute": pool["runs_per_minute"],
        "pool_runs_per_minute_on_2_free_cores_from_cpu_time": pool["runs_per_minute_on_2_free_cores_from_cpu_time"],
        "scaling_pool_2_over_1_worker": pool["runs_per_minute"] / table["1 worker (in process)"]["runs_per_minute"],
        "rows_identical": all(identical.values()),
    }
    if not args.no_dask:
        d1, d2 = table["Dask, 1 worker"], table["Dask, 2 workers"]
        res["scaling_dask_2_over_1_worker"] = d2["runs_per_minute"] / d1["runs_per_minute"]
        res["scaling_dask_2_over_1_worker_on_free_cores_from_cpu_time"] = (
            d2["runs_per_minute_on_2_free_cores_from_cpu_time"] / d1["runs_per_minute_on_2_free_cores_from_cpu_time"]
        )
    if base is not None:
        res["baseline"] = {"rev": base["rev"], "commit": base["commit"], "c_core": base["core"]}
        if "error" in base:
            res["baseline"]["error"] = base["error"] + " (--baseline-core own runs it on its own C core)"
        for k in ("2 workers (process pool)", "Dask, 2 workers"):
            if "error" not in base and f"previous code: {k}" in table:
                old = table[f"previous code: {k}"]
                res["baseline"][f"{k}: current / previous, runs per minute"] = (
                    table[k]["runs_per_minute"] / old["runs_per_minute"]
                )
                res["baseline"][f"{k}: current / previous, CPU s per run"] = (
                    table[k]["cpu_s_per_run_all_processes"] / old["cpu_s_per_run_all_processes"]
                )
    res["meets_targets"] = {
        "pool_wall_clock_this_run": pool["runs_per_minute"] >= TARGET_POOL_PER_MIN,
        "pool_from_cpu_time": pool["runs_per_minute_on_2_free_cores_from_cpu_time"] >= TARGET_POOL_PER_MIN,
    }
    if not args.no_dask:
        res["meets_targets"]["dask_scaling_wall_clock_this_run"] = res["scaling_dask_2_over_1_worker"] >= 1.6
        res["meets_targets"]["dask_scaling_from_cpu_time"] = (
            res["scaling_dask_2_over_1_worker_on_free_cores_from_cpu_time"] >= TARGET_DASK_SCALING
        )
    return Measured(res, lambda: show(res, table, per_run, n, args.no_dask))


def show(res: dict[str, Any], table: dict[str, dict[str, Any]], per_run: dict[str, Any], n: int, no_dask: bool) -> None:
    """The executors' table, the targets, the baseline's ratios and where one run's time goes."""
    pool = table["2 workers (process pool)"]
    (load_before, load_after), elapsed = res["load_average_before_after"], res["benchmark_wall_s"]
    print(
        f"{n} ten-second runs at Ts = 1e-4, native engine (median of {res['repeat']}; load average "
        f"{load_before[:1]} -> {load_after[:1]} on {os.cpu_count()} cores; {elapsed:.0f} s in all)\n"
    )
    print(
        "| executor | runs/task | wall | runs/min | cores obtained | CPU s/run (all processes) "
        "| runs/min on 2 free cores (from CPU time) | rows identical |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for k, r in table.items():
        print(
            f"| {k} | {r['runs_per_task']} | {r['wall_s']:.2f} s | {r['runs_per_minute']:.0f} | "
            f"{r['cores_obtained']:.2f} | {1e3 * r['cpu_s_per_run_all_processes']:.1f} ms | "
            f"{r['runs_per_minute_on_2_free_cores_from_cpu_time']:.0f} | {r['rows_identical_to_1_worker']} |"
        )
    print(
        f"\npool, 2 workers: {pool['runs_per_minute']:.0f} runs/min here, "
        f"{pool['runs_per_minute_on_2_free_cores_from_cpu_time']:.0f} on 2 free cores (CPU time); "
        f"target >= {TARGET_POOL_PER_MIN:.0f}"
    )
    if not no_dask:
        print(
            f"Dask 2 / 1 workers: {res['scaling_dask_2_over_1_worker']:.2f}x here, "
            f"{res['scaling_dask_2_over_1_worker_on_free_cores_from_cpu_time']:.2f}x on free cores (CPU time); "
            f"target >= {TARGET_DASK_SCALING}"
        )
    if "baseline" in res:
        for k, v in res["baseline"].items():
            if k not in ("rev", "commit", "c_core"):
                print(f"{k}: {v:.2f}" if isinstance(v, float) else f"{k}: {v}")
    print("\n| one run (mean of 8; metrics: median CPU time) | wall | user CPU | system CPU |")
    print("|---|---|---|---|")
    for key, label in (
        ("default_allocator", "whole run, glibc default (arrays page-faulted in every run)"),
        ("keep_run_memory", "whole run, as in a campaign (keep_run_memory)"),
        ("closed_loop_in_C_with_marshalling", "of which the C closed loop + result arrays"),
    ):
        p = per_run[key]
        print(f"| {label} | {1e3 * p['wall_s']:.1f} ms | {1e3 * p['user_s']:.1f} ms | {1e3 * p['sys_s']:.1f} ms |")
    ref, vec = per_run["metrics_reference_cpu_s"], per_run["metrics_vectorised_cpu_s"]
    print(f"| of which metrics, vectorised (joint_metrics, the reference: {1e3 * ref:.2f} ms) || {1e3 * vec:.2f} ms ||")
    print(f"| SQLite insert + commit (WAL) | {1e3 * per_run['sqlite_commit_wall_s']:.2f} ms | | |")


def main() -> None:
    bench_main(
        __doc__,
        "campaign",
        bench,
        baseline=BASELINE,
        baseline_help="commit whose campaign code is timed beside the current",
        options=options,
    )


if __name__ == "__main__":
    main()
