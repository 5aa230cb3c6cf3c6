"""Certified tuning (`ntsmc gains tune`) against the way sliding-mode gains are usually tuned, on the paper's arm.

The problem: ST-NTSMC on the arm (47)-(49) with the 0.5 kg payload the controller does not know and the paper's
disturbance (49), a robustness set of ROBUST_SAMPLES plants (q(0) scattered around (51), m1 ± 5 %, the
disturbance's amplitude and frequency, the friction's scale); k1, k2, beta1, alpha searched; the certificate
(34) for δ = DELTA and Theorem 4's condition.

(a) NSGA-II (ntsmc gains tune: certificate and robustness set as constraints) against a particle swarm
    (pyswarms' global-best PSO) that minimises the weighted sum of the objectives (each scaled by Table 1's)
    on the nominal scenario alone, without constraints, at the same number of candidate evaluations: the
    swarm's non-dominated points are then checked as ntsmc checks its own, and the hypervolume of the
    certified and robust ones on the robustness set is compared with the front's (the same reference point).
(b) The front against Table 1's gains on the robustness set: the front points that dominate Table 1.
(c) Evaluations per second of the search: the local pool of WORKERS processes and a Dask cluster of WORKERS
    single-threaded workers (dask.distributed.LocalCluster), the same spec, fresh databases.

Runs (a)-(b) for settling time and peak |τ|, then (a) again with the chattering index as a third objective.
Writes benchmarks/results/tune.json (atomically).

    .venv/bin/python benchmarks/bench_tune.py                      # the budget of the docs (minutes on 2 cores)
    .venv/bin/python benchmarks/bench_tune.py --population 8 --generations 2 --samples 8   # a quick look
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))

from baseline import load_average  # noqa: E402

from ntsmc.atomic import write_text  # noqa: E402
from ntsmc.tuning import hypervolume, nondominated, parse_spec, tune  # noqa: E402
from ntsmc.tuning.search import UNEVALUATED, Evaluator  # noqa: E402

OUT = ROOT / "benchmarks" / "results" / "tune.json"
DELTA = 0.5
WORKERS = 2
PSO_OPTIONS = {"c1": 0.5, "c2": 0.3, "w": 0.9}  # pyswarms' documented example values for GlobalBestPSO


def spec_dict(samples: int, population: int, generations: int, objectives: dict[str, Any]) -> dict[str, Any]:
    """The benchmark's tuning spec (ntsmc.tuning.spec)."""
    return {
        "name": "bench-tune",
        "law": "st-ntsmc",
        "seed": 2015,
        "T": 3.0,
        "Ts": 1e-4,
        "robustness": {
            "samples": samples,
            "q0": [{"dist": "uniform", "low": 1.0, "high": 1.6}, {"dist": "uniform", "low": 0.0, "high": 0.6}],
            "payload": 0.5,
            "disturbance": True,
            "disturbance_amplitude": {"dist": "uniform", "low": 0.1, "high": 0.3},
            "disturbance_frequency": {"dist": "uniform", "low": 0.5, "high": 2.0},
            "friction_scale": {"dist": "uniform", "low": 0.8, "high": 1.2},
            "plant": {"m1": {"dist": "uniform", "low": 0.95, "high": 1.05}},
        },
        "gains": {"k1": [2.0, 30.0], "k2": [1.0, 60.0], "beta1": [4.0, 30.0], "alpha": [0.2, 0.8]},
        "objectives": objectives,
        "certificate": {"require": ["34", "theorem4"], "delta": DELTA},
        "search": {"population": population, "generations": generations},
    }


def nominal_spec(spec: dict[str, Any]) -> dict[str, Any]:
    """The same problem on the one nominal scenario the swarm sees: (51), the 0.5 kg payload, (49) as printed."""
    return {**spec, "name": "bench-tune-nominal", "robustness": {"samples": 1, "payload": 0.5, "disturbance": True}}


def pso(spec_d: dict[str, Any], db: Path, budget: int, table1: dict[str, float], seed: int) -> list[dict[str, Any]]:
    """pyswarms' GlobalBestPSO on the nominal scenario, unconstrained: the gains of every particle evaluated."""
    import pyswarms as ps

    spec = parse_spec(nominal_spec(spec_d))
    ev = Evaluator(spec, db, WORKERS, None)
    names = [o.name for o in spec.objectives]
    lo = np.array([spec.ranges[k][0] for k in spec.names])
    hi = np.array([spec.ranges[k][1] for k in spec.names])
    seen: list[dict[str, Any]] = []

    def cost(X: np.ndarray) -> np.ndarray:
        gains = [spec.gains_of(list(map(float, x))) for x in X]
        out = []
        for g, (failed, objs) in zip(gains, ev.robustness(gains)):
            seen.append({"gains": g, "objectives": objs, "failed": failed})
            out.append(sum(objs[n] / table1[n] for n in names) if failed == 0 else UNEVALUATED)
        return np.array(out)

    n_particles = spec.population
    np.random.seed(seed)  # pyswarms draws from numpy's global generator
    opt = ps.single.GlobalBestPSO(n_particles=n_particles, dimensions=len(lo), options=PSO_OPTIONS, bounds=(lo, hi))
    opt.optimize(cost, iters=max(1, budget // n_particles), verbose=False)
    return seen


def compare(spec_d: dict[str, Any], work: Path, label: str) -> dict[str, Any]:
    """(a) and (b) for one set of objectives."""
    spec = parse_spec(spec_d)
    names = [o.name for o in spec.objectives]
    t0 = time.perf_counter()
    res = tune(spec, work / f"{label}-nsga.db", workers=WORKERS)
    nsga_s = time.perf_counter() - t0
    ref = res.reference
    front = res.front_points()
    F = [[e.objectives[n] for n in names] for e in front]
    t1 = res.table1.objectives
    budget = len(res.evaluations)
    seen = pso(spec_d, work / f"{label}-pso-nominal.db", budget, t1, spec.seed)
    ok = [s for s in seen if s["failed"] == 0]
    nd = nondominated([[s["objectives"][n] for n in names] for s in ok])
    pso_points = [ok[i]["gains"] for i in nd]
    checked = Evaluator(spec, work / f"{label}-nsga.db", WORKERS, None).evaluate_gains(pso_points)
    good = [e for e in checked if e.feasible]
    dominating = [
        i
        for i, f in enumerate(F)
        if all(a <= b for a, b in zip(f, (t1[n] for n in names)))
        and any(a < b for a, b in zip(f, (t1[n] for n in names)))
    ]
    return {
        "objectives": names,
        "reference": ref,
        "budget_evaluations": budget,
        "nsga2": {
            "evaluations": budget,
            "certified": sum(e.certified for e in res.evaluations),
            "feasible": sum(e.feasible for e in res.evaluations),
            "front_points": len(front),
            "hypervolume": res.hypervolume(),
            "wall_s": nsga_s,
            "front": [
                {"gains": {k: e.gains[k] for k in spec.names}, "objectives": e.objectives, "margins": e.margins}
                for e in front
            ],
            "history": res.history,
        },
        "pso": {
            "evaluations": len(seen),
            "nondominated_on_nominal": len(pso_points),
            "fail_34": sum(1 for e in checked if e.margins["theorem9-34"] <= 0),
            "fail_certificate": sum(1 for e in checked if not e.certified),
            "fail_robustness_set": sum(1 for e in checked if e.certified and e.failed_runs != 0),
            "certified_and_robust": len(good),
            "hypervolume_certified_on_robustness_set": hypervolume(
                [[e.objectives[n] for n in names] for e in good], ref
            ),
            "points": [
                {
                    "gains": {k: e.gains[k] for k in spec.names},
                    "certified": e.certified,
                    "failed_runs": e.failed_runs,
                    "objectives": e.objectives,
                    "margins": e.margins,
                }
                for e in checked
            ],
        },
        "table1": {
            "gains": {k: res.table1.gains[k] for k in spec.names},
            "objectives": t1,
            "certified": res.table1.certified,
            "margins": res.table1.margins,
            "failed_runs": res.table1.failed_runs,
            "front_points_dominating": len(dominating),
            "dominating": [F[i] for i in dominating],
        },
    }


def throughput(spec_d: dict[str, Any], work: Path) -> dict[str, Any]:
    """(c): evaluations and runs per second, local pool and a LocalCluster of WORKERS workers."""
    from distributed import LocalCluster

    spec = parse_spec(spec_d)
    out: dict[str, Any] = {}
    t0 = time.perf_counter()
    r = tune(spec, work / "pool.db", workers=WORKERS)
    out[f"local pool, {WORKERS} processes"] = _rate(r, time.perf_counter() - t0)
    with LocalCluster(n_workers=WORKERS, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        t0 = time.perf_counter()
        r = tune(spec, work / "dask.db", scheduler=cluster.scheduler_address)
        out[f"Dask LocalCluster, {WORKERS} workers"] = _rate(r, time.perf_counter() - t0)
    return out


def _rate(r: Any, wall: float) -> dict[str, Any]:
    return {
        "evaluations": len(r.evaluations),
        "runs": r.runs,
        "wall_s": wall,
        "evaluations_per_s": len(r.evaluations) / wall,
        "runs_per_s": r.runs / wall,
        "hypervolume": r.hypervolume(),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=64, help="plants of the robustness set")
    ap.add_argument("--population", type=int, default=12)
    ap.add_argument("--generations", type=int, default=6)
    ap.add_argument("--throughput-samples", type=int, default=16, help="plants of the robustness set of (c)")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args()
    two = {"settling_time": "worst", "peak_torque": "worst"}
    three = {**two, "chattering": "worst"}
    load0 = load_average()
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        d2 = spec_dict(args.samples, args.population, args.generations, two)
        record = {
            "what": f"ST-NTSMC on the arm with the 0.5 kg payload and (49)'s disturbance: NSGA-II under the "
            f"certificate (34) (δ = {DELTA}) and Theorem 4 against an unconstrained PSO on the nominal "
            f"scenario; {args.samples} plants, {args.population} × {args.generations} candidate evaluations",
            "machine": platform.machine(),
            "python": platform.python_version(),
            "cpus": WORKERS,
            "samples": args.samples,
            "population": args.population,
            "generations": args.generations,
            "two_objectives": compare(d2, work, "two"),
            "three_objectives": compare(
                spec_dict(args.samples, args.population, args.generations, three), work, "three"
            ),
            "throughput_samples": args.throughput_samples,
            "throughput": throughput(spec_dict(args.throughput_samples, args.population, args.generations, two), work),
        }
    record["wall_s"] = time.perf_counter() - t0
    record["load_average"] = [load0, load_average()]
    write_text(args.out, json.dumps(record, indent=1, allow_nan=False) + "\n")
    print(f"wrote {args.out} in {record['wall_s']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
