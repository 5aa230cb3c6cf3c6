"""Benchmark of the native closed-loop engine (the C core, and ntsmc.native.closed_loop around it).

The paper scenario (47)-(51), Table 1 gains, Ts = 1e-4 s, 10 s: 100,000
controller steps with one RK4 step of the arm each, for every law. Three
measurements, each side by side in the same run so that the ratios compare
runs made under the same machine load (the load average is recorded):

(a) the raw C loop (benchmarks/loop_raw.c: ntsmc_closed_loop into arrays
    touched once) built from the current core and from a baseline commit's
    core (--baseline, default the commit before the libm reuse), each at the
    optimisation level of its own fmu_src/CMakeLists.txt, runs
    interleaved; ns per controller step (wall clock and CPU time: on a shared
    machine the CPU time leaves out the waits for a core), the ratio, whether
    both give the same final state bit for bit, and (where valgrind is
    installed) the instructions per step, which no load changes;
(b) the overhead of `ntsmc.native.closed_loop` (parameter checks, the result
    arrays, the divergence check) over the bare ctypes call of
    ntsmc_closed_loop of the same library, interleaved: into the memory
    closed_loop itself writes (its overhead), and into separate reused arrays
    of the bare call's own (which adds the effect of where the arrays lie);
    and split within each call (the time of closed_loop outside its foreign
    call over the foreign call's), which the load disturbs least;
(c) `ntsmc.native.closed_loop` per law (median, min, max) and the Python
    oracle (ntsmc.simulate) on a 0.5 s slice scaled to 10 s.
Writes benchmarks/results/native.json.

    .venv/bin/python benchmarks/bench_native.py [--repeat 7] [--rounds 5] [--baseline REV] [--python-slice 0.5]
"""

from __future__ import annotations

import argparse
import ctypes as ct
import json
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable

import numpy as np

try:
    import resource  # POSIX: page-fault counts
except ImportError:  # pragma: no cover - Windows
    resource = None

sys.path.insert(0, str(Path(__file__).resolve().parent))
from baseline import (  # noqa: E402
    DEFAULT,
    ROOT,
    Measured,
    bench_main,
    cmake_opt,
    compile_harness,
    core_sources,
    load_average,
)

from ntsmc import native  # noqa: E402
from ntsmc.laws import LAW_NAMES, make_law  # noqa: E402
from ntsmc.plants import ArmParams, ArmPlant, TwoLinkArm  # noqa: E402
from ntsmc.references import SineReference  # noqa: E402
from ntsmc.simulate import simulate  # noqa: E402

HARNESS = ROOT / "benchmarks" / "loop_raw.c"
TS = 1e-4
T = 10.0
STEPS = int(round(T / TS))
TARGETS = {"raw_ns_per_step_st_ntsmc": 250.0, "closed_loop_overhead": 0.05}


def _times(fn: Callable[[], object], repeat: int) -> list[float]:
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def _native(law: str) -> None:
    native.closed_loop(law, {}, ArmParams(), ArmParams(), SineReference(), [1.3, 0.3], [0.0, 0.0], TS, 1, STEPS)


def _python(law: str, T_slice: float) -> None:
    simulate(make_law(law, TwoLinkArm()), ArmPlant(), SineReference(), [1.3, 0.3], [0.0, 0.0], T=T_slice, Ts=TS)


# ---- (a) raw C loop, current and baseline core ---------------------------------------


def raw_loops(rev: str, rounds: int, repeat: int) -> dict[str, dict[str, object]]:
    work = Path(tempfile.mkdtemp(prefix="ntsmc-bench-native-"))
    exes = {
        # each core with the optimisation level of its own build (fmu_src/CMakeLists.txt)
        "current": compile_harness(HARNESS, ROOT / "fmu_src" / "core", work / "loop_current", cmake_opt()),
        "baseline": compile_harness(HARNESS, core_sources(rev, work / "base"), work / "loop_baseline", cmake_opt(rev)),
    }
    rows: dict[str, dict[str, object]] = {}
    for law in LAW_NAMES:
        law_id = str(native.LAW_IDS[law])
        ns: dict[str, list[float]] = {k: [] for k in exes}
        cpu: dict[str, list[float]] = {k: [] for k in exes}
        q_end: dict[str, list[float]] = {}
        for _ in range(rounds):
            for key, exe in exes.items():
                res = json.loads(
                    subprocess.run(
                        [str(exe), law_id, str(STEPS), str(repeat)], capture_output=True, text=True, check=True
                    ).stdout
                )
                ns[key] += res["ns_per_step"]
                cpu[key] += res["cpu_ns_per_step"]
                q_end[key] = res["q_end"]
        cur, base = statistics.median(ns["current"]), statistics.median(ns["baseline"])
        rows[law] = {
            "current_ns_per_step": cur,
            "baseline_ns_per_step": base,
            "ratio_current_over_baseline": cur / base,
            "current_min_ns": min(ns["current"]),
            "baseline_min_ns": min(ns["baseline"]),
            "same_final_state_bits": q_end["current"] == q_end["baseline"],
        }
        ir = {k: instructions_per_step(exe, law_id) for k, exe in exes.items()}
        rows[law]["instructions_per_step"] = ir
        ccur, cbase = statistics.median(cpu["current"]), statistics.median(cpu["baseline"])
        rows[law].update(
            current_cpu_ns_per_step=ccur, baseline_cpu_ns_per_step=cbase, cpu_ratio_current_over_baseline=ccur / cbase
        )
        print(
            f"  {law:<14}{cur:>9.0f}{base:>10.0f}{cur / base:>8.2f}{min(ns['current']):>8.0f}"
            f"{min(ns['baseline']):>9.0f}{ccur:>9.0f}{cbase:>10.0f}{ccur / cbase:>8.2f}   "
            f"{'yes' if rows[law]['same_final_state_bits'] else 'NO'}"
            + (f"   instructions/step {ir['current']:.0f} vs {ir['baseline']:.0f}" if ir["current"] else ""),
            flush=True,
        )
    shutil.rmtree(work, ignore_errors=True)  # the two harness builds
    return rows


def instructions_per_step(exe: Path, law_id: str, steps: int = 10_000) -> float | None:
    """Instructions per controller step of the raw loop, counted by valgrind's callgrind (None without valgrind):
    a figure the machine's load does not change."""
    if shutil.which("valgrind") is None:
        return None
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "callgrind.out"
        counts = []
        for n in (steps, 2 * steps):  # the difference removes start-up and set-up
            subprocess.run(
                ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", str(exe), law_id, str(n), "1"],
                check=True,
                capture_output=True,
            )
            summary = next(line for line in out.read_text().splitlines() if line.startswith(("summary:", "totals:")))
            counts.append(int(summary.split()[1]))
    return (counts[1] - counts[0]) / steps


# ---- (b) closed_loop over the bare ctypes call ------------------------------------------


def overhead(law: str, pairs: int) -> dict[str, float]:
    from ntsmc.registry import DISTURBANCE_AMPLITUDE, DISTURBANCE_FREQUENCY

    cfg = native.LoopConfigC()
    cfg.law = native.law_params(law, {})
    cfg.plant = native.arm_params(ArmParams())
    cfg.nominal = native.arm_params(ArmParams())
    cfg.terms = native.terms49(True, True, 1.0, DISTURBANCE_AMPLITUDE, DISTURBANCE_FREQUENCY)
    cfg.ref = native.reference_params(SineReference())
    cfg.q0[:] = [1.3, 0.3]
    cfg.qdot0[:] = [0.0, 0.0]
    cfg.Ts = TS
    cfg.n_sub = 1
    lib = native._lib()
    bufs = [np.zeros(STEPS + 1)] + [np.zeros((STEPS + 1, 2)) for _ in range(7)]  # touched once, reused
    ptrs = [native._ptr(b) for b in bufs]

    # The same bare call into the very memory closed_loop writes: the block its result memory lends to the next
    # result once the last one is dropped (the block stays owned by the result memory, so the pointers stay
    # valid; no result holds it while the bare call writes). Where the arrays lie moves the C loop by a few per
    # cent either way, by law (cache-set and 4K-alias effects of the two layouts), which is not closed_loop's
    # overhead: the ratio to this call is.
    _, block = native._RESULT_MEMORY.views(STEPS + 1)
    block_ptrs = [native._ptr(block[k]) for k in native._OUT_KEYS]
    del block, _

    def raw() -> None:
        lib.ntsmc_closed_loop(ct.byref(cfg), STEPS, *ptrs)

    def raw_same_memory() -> None:
        lib.ntsmc_closed_loop(ct.byref(cfg), STEPS, *block_ptrs)

    raw()
    raw_same_memory()
    _native(law)
    api_s, raw_s, same_s, api_cpu, raw_cpu = [], [], [], [], []
    for _ in range(pairs):
        t0, c0 = time.perf_counter(), time.thread_time()
        raw()
        raw_s.append(time.perf_counter() - t0)
        raw_cpu.append(time.thread_time() - c0)
        t0 = time.perf_counter()
        raw_same_memory()
        same_s.append(time.perf_counter() - t0)
        t0, c0 = time.perf_counter(), time.thread_time()
        _native(law)
        api_s.append(time.perf_counter() - t0)
        api_cpu.append(time.thread_time() - c0)
    # the same split inside each call: the foreign call timed by a wrapper, the rest of closed_loop around it
    # (both halves of one call see the same machine load)
    foreign = lib.ntsmc_closed_loop
    inner: list[float] = []

    def timed(*a: object) -> object:
        t0 = time.perf_counter()
        rc = foreign(*a)
        inner.append(time.perf_counter() - t0)
        return rc

    lib.ntsmc_closed_loop = timed
    split, faults = [], []
    try:
        for _ in range(2 * pairs):
            f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt if resource else 0
            t0 = time.perf_counter()
            _native(law)
            split.append((time.perf_counter() - t0 - inner[-1]) / inner[-1])
            faults.append((resource.getrusage(resource.RUSAGE_SELF).ru_minflt if resource else 0) - f0)
    finally:
        lib.ntsmc_closed_loop = foreign
    out = native.closed_loop(law, {}, ArmParams(), ArmParams(), SineReference(), [1.3, 0.3], [0.0, 0.0], TS, 1, STEPS)
    same = all(np.array_equal(b, out[k]) for b, k in zip(bufs, ("t", "q", "qdot", "e", "edot", "s", "u", "z")))
    ratios = [a / r for a, r in zip(api_s, raw_s)]
    return {
        "raw_s": statistics.median(raw_s),
        "raw_same_memory_s": statistics.median(same_s),
        "closed_loop_s": statistics.median(api_s),
        "overhead_over_the_same_memory": statistics.median(api_s) / statistics.median(same_s) - 1.0,
        "overhead_over_the_same_memory_median_of_triples": statistics.median([a / r for a, r in zip(api_s, same_s)])
        - 1.0,
        "overhead": statistics.median(api_s) / statistics.median(raw_s) - 1.0,
        "overhead_median_of_pairs": statistics.median(ratios) - 1.0,
        "same_bits": same,
        "raw_cpu_s": statistics.median(raw_cpu),
        "closed_loop_cpu_s": statistics.median(api_cpu),
        "cpu_overhead": statistics.median(api_cpu) / statistics.median(raw_cpu) - 1.0,
        "overhead_within_call": statistics.median(split),
        "page_faults_per_call": statistics.median(faults) if resource else None,
    }


def options(ap: argparse.ArgumentParser) -> None:
    """--repeat and --python-slice, beside bench_main's --rounds and --baseline."""
    ap.add_argument("--repeat", type=int, default=7, help="runs per law in (c) (median reported)")
    ap.add_argument(
        "--python-slice",
        type=float,
        default=0.5,
        help="seconds of simulated time for the Python oracle (0 to skip); scaled to 10 s",
    )


def bench(args: argparse.Namespace, work: Path, rev: str | None) -> Measured:
    """(a), (b) and (c), each printed as it is measured; the record of benchmarks/results/native.json."""
    assert rev is not None  # the baseline is not optional here: (a) is the ratio to it
    load_before = load_average()

    _native("st-ntsmc")  # builds / loads the library outside the timing
    print(
        f"(a) raw C loop, paper scenario, {STEPS:,} steps; current core vs baseline {rev[:10]}, "
        f"{args.rounds} interleaved rounds of 3 runs; ns/step"
    )
    print(
        f"  {'law':<14}{'current':>9}{'baseline':>10}{'ratio':>8}{'min cur':>8}{'min base':>9}{'cpu cur':>9}"
        f"{'cpu base':>10}{'ratio':>8}   same bits"
    )
    raw = raw_loops(rev, args.rounds, 3)

    print("(b) native.closed_loop over the bare ctypes call into the same memory and into its own arrays (interleaved)")
    over = {}
    for law in LAW_NAMES:
        over[law] = overhead(law, 2 * args.rounds)
        o = over[law]
        print(
            f"  {law:<14} raw {o['raw_s'] * 1e3:6.2f} ms, into closed_loop's memory "
            f"{o['raw_same_memory_s'] * 1e3:6.2f} ms  closed_loop {o['closed_loop_s'] * 1e3:6.2f} ms  "
            "over the same memory "
            f"{o['overhead_over_the_same_memory']:+.1%} (median of triples "
            f"{o['overhead_over_the_same_memory_median_of_triples']:+.1%}); "
            f"over the bare call's own arrays {o['overhead']:+.1%} "
            f"(median of pairs {o['overhead_median_of_pairs']:+.1%}; "
            f"CPU time {o['cpu_overhead']:+.1%}; within one call {o['overhead_within_call']:+.2%}; "
            f"{o['page_faults_per_call']} page faults per call)"
            f"{'' if o['same_bits'] else '  DIFFERENT BITS'}",
            flush=True,
        )

    rows = []
    print(f"(c) native closed loop, median of {args.repeat}")
    header = f"  {'law':<14}{'median s':>10}{'min s':>9}{'max s':>9}{'ns/step':>9}"
    if args.python_slice > 0:
        header += f"{'python s (scaled)':>19}{'ratio':>8}"
    print(header)
    for law in LAW_NAMES:
        ts = _times(lambda law=law: _native(law), args.repeat)
        med = statistics.median(ts)
        row = {"law": law, "median_s": med, "min_s": min(ts), "max_s": max(ts), "ns_per_step": med / STEPS * 1e9}
        line = f"  {law:<14}{med:>10.4f}{min(ts):>9.4f}{max(ts):>9.4f}{row['ns_per_step']:>9.0f}"
        if args.python_slice > 0:
            py = statistics.median(_times(lambda law=law: _python(law, args.python_slice), 1)) * (T / args.python_slice)
            row.update(python_scaled_s=py, ratio=py / med)
            line += f"{py:>19.2f}{py / med:>8.0f}"
        rows.append(row)
        print(line, flush=True)
    load_after = load_average()
    record = {
        "machine": platform.platform(),
        "python": platform.python_version(),
        "steps": STEPS,
        "Ts": TS,
        "load_average_before_after": [load_before, load_after],
        "targets": TARGETS,
        "raw_loop": {
            "baseline": args.baseline,
            "baseline_commit": rev,
            "rounds": args.rounds,
            "runs_per_round": 3,
            "laws": raw,
        },
        "closed_loop_overhead": over,
        "repeat": args.repeat,
        "rows": rows,
    }
    return Measured(record, lambda: print(f"load average before / after: {load_before} / {load_after}"))


def main() -> None:
    bench_main(
        __doc__,
        "native",
        bench,
        rounds=5,
        rounds_help="interleaved rounds in (a) (3 runs each) and (b) (2 pairs)",
        baseline=DEFAULT,
        baseline_help="commit whose core (a) times beside the current one",
        baseline_optional=False,
        options=options,
        indent=1,
        final_newline=False,
    )


if __name__ == "__main__":
    main()
