"""The parts of `ntsmc report`: each establishes one section of the report from what it runs or reads.

A part is a function of the ReportContext that returns its section's data (JSON values) and may add
figures or simulation results to the context for the parts after it; PARTS lists them in the report's
order and BESIDE names the ones that run beside the others (ntsmc.report.assembly runs them).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ntsmc.binary import binary_facts, fmi_api
from ntsmc.build import BENCHMARK_RECORDS, ensure_built
from ntsmc.campaign import Store, summarize
from ntsmc.config import read_gain_file
from ntsmc.delay import delay_metrics, delay_runs, deviation
from ntsmc.fmu import controller_variants, cosimulate, info, iter_fmus, plant_variants, platforms
from ntsmc.gains import evaluate
from ntsmc.laws import LAW_NAMES
from ntsmc.metrics import joint_metrics
from ntsmc.report import figures
from ntsmc.report.figures import Figure
from ntsmc.reproduce import CONTROLLERS, LABELS, reproduce
from ntsmc.result import SimulationResult
from ntsmc.scenarios import paper_scenario, run
from ntsmc.verification.runner import run as run_checks
from ntsmc.verification.runner import usable_cores

ROOT = Path(__file__).resolve().parents[2]


@dataclass
class Part:
    """One section of the report: its data, or the error that stopped it."""

    name: str
    title: str
    ok: bool = True
    seconds: float = 0.0
    data: dict[str, Any] = field(default_factory=dict)
    error: str | None = None


@dataclass
class ReportContext:
    """What the parts share while the report is built."""

    out_dir: Path
    figures: dict[str, Figure] = field(default_factory=dict)  # key -> inline SVG with alt text and caption
    results: dict[str, SimulationResult] = field(default_factory=dict)  # "<engine>:st-ntsmc", "fmi3:c-tsmc", …
    campaign_db: Path | None = None
    engine: str = "native"
    tune_result: Path | None = None  # the --out directory of `ntsmc gains tune`, or its front.json


# ---------------------------------------------------------------- parts


def part_reproduction(ctx: ReportContext) -> dict[str, Any]:
    """Section 4 through ctx.engine (native: the C core; python: the oracle): `ntsmc reproduce` into <out>/paper/,
    kept for the overlays and the comparisons."""
    rep = reproduce(ctx.out_dir / "paper", engine=ctx.engine)
    for law, res in rep.results.items():
        ctx.results[f"{ctx.engine}:{law}"] = res
    return {
        "scenario": "paper",
        "engine": ctx.engine,
        "metrics": rep.metrics,
        "claims": rep.claims,
        "files": [str(p) for p in rep.files],
    }


def part_verification(ctx: ReportContext) -> dict[str, Any]:
    """`ntsmc verify`: every check's record. It runs beside the other parts (BESIDE), which keep this process
    busy: its checks take the other cores (one worker process on a 2-core machine)."""
    records = run_checks(jobs=max(1, usable_cores() - 1), in_this_process=False)
    return {"records": records}


def part_benchmarks(ctx: ReportContext) -> dict[str, Any]:
    """The latest committed benchmark figures (benchmarks/results/*.json)."""
    out = {}
    for path in sorted(BENCHMARK_RECORDS.glob("*.json")):
        out[path.stem] = json.loads(path.read_text())
    if not out:
        raise FileNotFoundError("no benchmark results in benchmarks/results/ (run the scripts in benchmarks/)")
    return out


def part_fmus(ctx: ReportContext) -> dict[str, Any]:
    """Build (or find) the FMUs and state their facts: variables, validation, glibc floor, exports, doStep cost."""
    from fmpy.validation import validate_fmu  # here: fmpy loads its XML schemas, for this part only

    ensure_built()
    bench = BENCHMARK_RECORDS / "fmu.json"
    dostep = json.loads(bench.read_text()).get("dostep", {}) if bench.is_file() else {}
    out: dict[str, Any] = {}
    for model, fmi, path in iter_fmus():
        fi = info(path)
        facts = binary_facts(path, fmi, fi.model_identifier)
        out[path.name] = {
            "model": model,
            "fmi_version": fi.fmi_version,
            "model_name": fi.model_name,
            "platforms": platforms(path),  # every binaries/<platform> the FMU carries (host first)
            "validation": [str(p) for p in validate_fmu(str(path))],
            "glibc_floor": facts.glibc_floor,
            "exported": list(facts.exported),
            "only_fmi_exported": set(facts.exported) == fmi_api(fmi),
            "capabilities": fi.capabilities,
            "default_experiment": fi.default_experiment,
            "doStep_ns (benchmarks/results/fmu.json)": dostep.get(f"fmi{fmi}") if model == "controller" else None,
            "variables": [
                {
                    "name": v.name,
                    "causality": v.causality,
                    "variability": v.variability,
                    "start": v.start,
                    "unit": v.unit or "",
                    "description": v.description or "",
                }
                for v in fi.variables
            ],
        }
    return {"fmus": out, "other_fmus": other_fmus()}


def other_fmus() -> dict[str, dict[str, Any]]:
    """The n-joint controllers (FMI 2.0 for each fixed n, FMI 3.0 arrays) and the plant FMUs beyond the arm (servo,
    chains): FMI version, model name, joint count, platforms and fmpy's validation, by file name."""
    from fmpy.validation import validate_fmu  # here: fmpy loads its XML schemas, for this part only

    paths = controller_variants()
    paths += plant_variants()
    out: dict[str, dict[str, Any]] = {}
    for path in paths:
        fi = info(path)
        names = [v.name for v in fi.variables]
        if "n" in names:  # the FMI 3.0 arrays: n is a structural parameter
            joints = next(f"structural parameter n (start {v.start})" for v in fi.variables if v.name == "n")
        else:
            joints = str(sum(1 for x in names if x.startswith("q[")))
        out[path.name] = {
            "kind": "controller" if "controller" in path.name else "plant",
            "fmi_version": fi.fmi_version,
            "model_name": fi.model_name,
            "joints": joints,
            "variables": len(names),
            "platforms": platforms(path),
            "validation": [str(x) for x in validate_fmu(str(path))],
        }
    return out


def part_cosimulation(ctx: ReportContext) -> dict[str, Any]:
    """Section 4 through the FMUs (FMI 2 and FMI 3, fmpy) against the Python-side results."""
    diffs: dict[str, dict[str, float]] = {}
    metrics: dict[str, Any] = {}
    for fmi in (2, 3):
        for law in CONTROLLERS:
            res = cosimulate(law, fmi=fmi)
            ctx.results[f"fmi{fmi}:{law}"] = res
            metrics[f"fmi{fmi}:{law}"] = joint_metrics(res)
            ref = ctx.results.get(f"{ctx.engine}:{law}")
            if ref is not None:
                diffs[f"{law}, FMI {fmi} vs {ctx.engine}"] = trajectory_difference(res, ref)
    _equivalence_figure(ctx)
    coupling = _coupling(ctx)
    return {
        "differences": diffs,
        "metrics": metrics,
        "coupling": coupling,
        "note": "Controller first, then plant, at each communication step Ts = 1e-4 s: no added delay. "
        "The C core evaluates every expression in the order of the Python oracle, so the "
        "trajectories agree bit for bit; the tolerance of the acceptance test is 1e-9 rad.",
    }


def _coupling(ctx: ReportContext) -> dict[str, Any]:
    """The one-sample delay of Jacobi coupling (FMI 2 FMUs) for each law, without and with the controller's
    compensate_delay (ntsmc.delay): max |Δq| to the delay-free loop, settling, steady |s|."""
    out: dict[str, Any] = {}
    diffs: dict[str, np.ndarray] = {}
    t = None
    for law in LAW_NAMES:
        runs = delay_runs(law, 2, gauss_seidel=ctx.results.get(f"fmi2:{law}"))
        m = delay_metrics(runs)
        loops = {"gauss_seidel": "gauss-seidel", "jacobi": "jacobi", "compensated": "jacobi-compensated"}
        out[law] = {
            "max_dq": m["max_dq"],
            "max_dq_compensated": m["max_dq_compensated"],
            "reduction": m["reduction"],
            **{f"settling_{k}": m["settling_time"][loop] for k, loop in loops.items()},
            **{f"steady_s_{k}": m["steady_s"][loop] for k, loop in loops.items()},
        }
        if law in CONTROLLERS:
            gs = runs["gauss-seidel"]
            diffs[LABELS.get(law, law)] = deviation(runs["jacobi"], gs)
            diffs[f"{LABELS.get(law, law)}, compensated"] = deviation(runs["jacobi-compensated"], gs)
            t = gs.t
    if t is not None:
        fig = figures.coupling(diffs, t)
        ctx.figures[fig.key] = fig
    return out


EQUIVALENCE_TOL = 1e-9  # rad: the acceptance tolerance of the FMU equivalence test (tests/test_fmu.py)


def _equivalence_figure(ctx: ReportContext) -> None:
    """max |Δq| of each FMU run against the Python-side run; no figure when every difference is exactly 0."""
    diffs, t = {}, None
    for name, res in ctx.results.items():
        src, law = name.split(":")
        ref = ctx.results.get(f"{ctx.engine}:{law}")
        if src.startswith("fmi") and ref is not None and res.t.shape == ref.t.shape:
            diffs[f"{LABELS.get(law, law)}, FMI {src[3:]}"] = np.abs(res.q - ref.q).max(axis=1)
            t = res.t
    fig = figures.equivalence(diffs, t, EQUIVALENCE_TOL) if diffs and t is not None else None
    if fig is not None:
        ctx.figures[fig.key] = fig


ORACLE_SLICE_S = 1.2  # s of each paper run the oracle repeats: both joints of both controllers reach s = 0 by 1.02 s
TRAJECTORY_FIELDS = ("t", "q", "qdot", "e", "edot", "s", "tau", "z")


def same_bits(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    """True when the two arrays hold the same float64 values bit for bit (−0.0 ≠ 0.0, a NaN equals itself)."""
    if a is None or b is None:
        return a is None and b is None
    a, b = np.ascontiguousarray(a, dtype=np.float64), np.ascontiguousarray(b, dtype=np.float64)
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))


def trajectory_difference(a: SimulationResult, b: SimulationResult) -> dict[str, float]:
    """max |Δq|, |Δτ| between two results on the same time grid."""
    if a.t.shape != b.t.shape or not np.array_equal(a.t, b.t):
        raise ValueError("results are on different time grids")
    return {"max_abs_dq": float(np.abs(a.q - b.q).max()), "max_abs_dtau": float(np.abs(a.tau - b.tau).max())}


def part_oracle(ctx: ReportContext) -> dict[str, Any]:
    """The Python oracle against the engines the report shows: every sample bit for bit, or the part fails.

    With the native engine the oracle runs the first ORACLE_SLICE_S seconds of the paper scenario (the reaching
    phase and the start of sliding) for each controller, and each of its samples of t, q, q̇, e, ė, s, τ, z must
    equal the same sample of the native, FMI 2 and FMI 3 runs of the report. With --engine python the whole
    reproduction is the oracle's, and the native engine's full runs are compared instead.
    """
    scenario = paper_scenario()
    whole = ctx.engine == "python"
    engines = ("native", "fmi2", "fmi3")
    out: dict[str, Any] = {"slice_s": scenario.T if whole else ORACLE_SLICE_S, "controllers": {}}
    mismatched: list[str] = []
    for law in CONTROLLERS:
        oracle = ctx.results.get(f"python:{law}") if whole else None
        if oracle is None:
            oracle = run(scenario if whole else scenario.with_(T=ORACLE_SLICE_S), law, engine="python")
        rows = oracle.t.size
        per: dict[str, Any] = {"steps": rows - 1}
        for eng in engines:
            res = ctx.results.get(f"{eng}:{law}")
            if res is None and eng == "native":
                res = ctx.results[f"native:{law}"] = run(scenario, law, engine="native")
            if res is None:
                per[eng] = {"compared": False, "why": "no such run in this report (its part did not run)"}
                continue
            fields = {
                f: same_bits(getattr(oracle, f), None if getattr(res, f) is None else getattr(res, f)[:rows])
                for f in TRAJECTORY_FIELDS
            }
            identical = all(fields.values())
            per[eng] = {
                "compared": True,
                "identical": identical,
                "max_abs_dq": float(np.abs(res.q[:rows] - oracle.q).max()) if res.t.size >= rows else None,
                "max_abs_dtau": float(np.abs(res.tau[:rows] - oracle.tau).max()) if res.t.size >= rows else None,
                "fields_differing": [f for f, ok in fields.items() if not ok],
            }
            if not identical:
                mismatched.append(f"{law} {eng}: {', '.join(per[eng]['fields_differing'])}")
        out["controllers"][law] = per
    if mismatched:
        raise RuntimeError("the Python oracle and the engines differ: " + "; ".join(mismatched))
    return out


def part_gains(ctx: ReportContext) -> dict[str, Any]:
    """The gain conditions evaluated on each controller FMU's default (start) parameters."""
    out: dict[str, Any] = {}
    for model, _fmi, path in iter_fmus():
        if model == "controller":
            out[path.name] = evaluate(read_gain_file(path))
    return {"fmus": out}


def part_campaign(ctx: ReportContext) -> dict[str, Any]:
    """The summary of a campaign database given with --campaign: pass rates, CDFs, worst cases."""
    if ctx.campaign_db is None:
        return {"skipped": "no campaign database given (ntsmc report --campaign DB)"}
    summary = summarize(ctx.campaign_db, out_dir=ctx.out_dir / "campaign", plots=False)
    with Store(ctx.campaign_db) as store:
        rows = store.rows(summary["spec_hash"])
    labels = list(summary.get("controllers", {}))
    if rows:
        ctx.figures["campaign-pass"] = figures.campaign_pass_rates(summary["controllers"])
        ctx.figures["campaign-cdf"] = figures.campaign_cdfs(rows, labels, summary.get("criteria", {}))
    return {"summary": summary}


def part_tune(ctx: ReportContext) -> dict[str, Any]:
    """The front of a tuning run given with --tune: its points with their certificates, Table 1, the pick."""
    if ctx.tune_result is None:
        return {"skipped": "no tuning result given (ntsmc report --tune DIR)"}
    path = ctx.tune_result / "front.json" if ctx.tune_result.is_dir() else ctx.tune_result
    doc = json.loads(path.read_text(encoding="utf-8"))
    if doc["front"]:
        ctx.figures["tune-front"] = figures.tune_front(doc)
    spec = doc["spec"]
    return {
        "source": str(path),
        "name": spec["name"],
        "spec_hash": doc["spec_hash"],
        "law": spec["law"],
        "model": spec["model"],
        "samples": spec["robustness"]["samples"],
        "require": spec["certificate"]["require"],
        "objectives": doc["objectives"],
        "objective_labels": doc["objective_labels"],
        "searched": doc["searched"],
        "front": [{k: p[k] for k in ("gains", "objectives", "margins")} for p in doc["front"]],
        "table1": {k: doc["table1"][k] for k in ("gains", "objectives", "margins", "certified", "failed_runs")},
        "pick": doc.get("pick"),
        "evaluations": doc["evaluations"],
        "certified": doc["certified"],
        "feasible": doc["feasible"],
        "hypervolume": doc["hypervolume"],
        "reference": doc["reference"],
    }


PartFn = Callable[[ReportContext], dict[str, Any]]
PARTS: list[tuple[str, str, PartFn]] = [
    ("fmus", "FMUs: build and facts", part_fmus),
    ("reproduction", "Reproduction of Section 4", part_reproduction),
    ("cosimulation", "Reproduction of Section 4 through the FMUs (fmpy)", part_cosimulation),
    ("oracle", "The Python oracle against the engines, bit for bit", part_oracle),
    ("verification", "Verification of the paper's claims", part_verification),
    ("gains", "Gain certificate of the FMUs' default parameters", part_gains),
    ("campaign", "Robustness campaign", part_campaign),
    ("tune", "Certified gain tuning", part_tune),
    ("benchmarks", "Benchmarks", part_benchmarks),
]


# Parts whose work runs in other processes and reads nothing the other parts write: each runs in a thread of
# its own, started before the others, so its worker processes compute while this process builds the rest.
BESIDE = frozenset({"verification"})
