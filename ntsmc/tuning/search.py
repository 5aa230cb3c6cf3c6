"""The search: NSGA-II (pymoo) over the gains, the certificate and the robustness set as constraints.

Each generation asks pymoo for a population of gain vectors and answers, for each candidate:

* the certificate, ntsmc.gains.evaluate on the candidate's gains and the spec's bounds: one inequality
  constraint −margin ≤ 0 per required condition (a condition that fails is a violated constraint); a candidate
  that fails one is never simulated;
* the robustness constraint: the number of runs of the robustness set that diverge or miss the spec's
  criteria, which must be 0;
* the objectives, each the worst case (or a stated quantile) over the robustness set of one run metric.

The runs of the certified candidates of a generation are one campaign (ntsmc.campaign: the spec's
[robustness] as its [scenario], one controller per candidate), executed by the campaign's executors (local
pool, or a Dask cluster) on the native engine and stored in the campaign database as they finish. A tuning run
killed and started again finds the runs of the generations it did in the database: pymoo, seeded, asks for
the same candidates, gets the same answers and goes on from where the first run stopped, to the same front.

On a user's own plant (ntsmc.tuning.userplant) the runs are the Python engine's, on a local pool, stored in the
same database under a hash of what each depends on; the rest of the search is the same.

Every point reported (the front, the pick) is one whose certificate passes: the front is taken over the
certified and robust candidates only.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ntsmc.campaign.executors import connect, run_campaign
from ntsmc.campaign.spec import JOINTS
from ntsmc.campaign.spec import parse_spec as parse_campaign
from ntsmc.campaign.store import Store
from ntsmc.gains import evaluate
from ntsmc.registry import get_law
from ntsmc.tuning.spec import Objective, TuneSpec, condition_inputs
from ntsmc.tuning.userplant import run_all, tasks_for

# pymoo's objective value of a candidate that is never simulated (its certificate or the robustness set
# fails): finite, so that pymoo's crowding arithmetic stays finite; such a candidate is ranked by its
# constraint violation alone (feasibility first), so the value never decides anything.
UNEVALUATED = 1e30
# the bound of a constraint value handed to pymoo (a margin of +inf, a joint without torque limit)
CONSTRAINT_CAP = 1e30
# the violation given to a condition whose margin is exactly 0 and which is strict (fails at 0): pymoo counts
# g ≤ 0 as satisfied, ntsmc's strict conditions do not
STRICT_EPS = 1e-12


@dataclass
class Evaluation:
    """One candidate: its gains, certificate, objectives over the robustness set and verdict."""

    generation: int
    x: list[float]
    gains: dict[str, Any]
    certificate: dict[str, Any]  # ntsmc.gains.evaluate's result: every condition, with its margin
    margins: dict[str, float]  # worst margin of each required condition
    certified: bool
    failed_runs: int | None = None  # runs of the robustness set that diverged or missed the criteria
    objectives: dict[str, float] = field(default_factory=dict)

    @property
    def feasible(self) -> bool:
        """Certified, and every run of the robustness set finished and met the criteria."""
        return self.certified and self.failed_runs == 0

    def to_dict(self) -> dict[str, Any]:
        return {
            "generation": self.generation,
            "gains": self.gains,
            "certified": self.certified,
            "failed_runs": self.failed_runs,
            "feasible": self.feasible,
            "objectives": self.objectives,
            "margins": self.margins,
            "certificate": self.certificate,
        }


@dataclass
class TuneResult:
    """What a tuning run found: every evaluation, the front (indices into them), Table 1, the history."""

    spec: TuneSpec
    evaluations: list[Evaluation]
    front: list[int]
    table1: Evaluation
    reference: list[float]
    history: list[dict[str, Any]]
    db: Path
    executor: str
    wall_s: float
    runs: int  # runs of the robustness set done by this call (not found in the database)

    def front_points(self) -> list[Evaluation]:
        return [self.evaluations[i] for i in self.front]

    def hypervolume(self) -> float:
        return hypervolume(
            [[e.objectives[o.name] for o in self.spec.objectives] for e in self.front_points()], self.reference
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "spec": self.spec.to_spec(),
            "spec_hash": self.spec.spec_hash,
            "objectives": [o.name for o in self.spec.objectives],
            "objective_labels": [o.label for o in self.spec.objectives],
            "searched": list(self.spec.names),
            "reference": self.reference,
            "hypervolume": self.hypervolume(),
            "front": [self.evaluations[i].to_dict() for i in self.front],
            "table1": self.table1.to_dict(),
            "history": self.history,
            "evaluations": len(self.evaluations),
            "certified": sum(e.certified for e in self.evaluations),
            "feasible": sum(e.feasible for e in self.evaluations),
            "executor": self.executor,
            "wall_s": self.wall_s,
            "runs": self.runs,
        }


# ------------------------------------------------------------------------ one run's metrics, aggregates
def run_value(objective: str, row: Mapping[str, Any], T: float) -> float:
    """The metric `objective` (ntsmc.tuning.spec.OBJECTIVES) of one stored campaign row (ok status)."""
    joints = _joint_metrics(row)
    if objective == "settling_time":
        vals = [m.get("settling_time") for m in joints]
        return max(T if v is None else float(v) for v in vals)  # never settled within T: counts as T
    if objective == "rms_error":
        return float(row["rms_error"])
    if objective == "peak_torque":
        return float(row["peak_torque"])
    if objective == "chattering":
        return max(float(m["chattering_index"]) for m in joints)
    if objective == "control_effort":
        return float(sum(float(m["control_effort"]) for m in joints))
    if objective == "sign_reversals":
        vals = [m.get("sign_reversals") for m in joints]
        if any(v is None for v in vals):
            raise ValueError(
                "objectives.sign_reversals: the database holds runs of this robustness set stored before the "
                "campaign rows recorded sign_reversals; tune into another --db"
            )
        return max(float(v) for v in vals)
    raise ValueError(f"unknown objective {objective!r}")


def _joint_metrics(row: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The per-joint metrics of a row: the arm's <metric>_q1 columns, a servo's or chain's JSON."""
    if "joint_metrics" in row and row["joint_metrics"] is not None:
        jm = json.loads(row["joint_metrics"]) if isinstance(row["joint_metrics"], str) else row["joint_metrics"]
        names = sorted({k.rsplit("_", 1)[1] for k in jm})
        return [{k.rsplit("_", 1)[0]: v for k, v in jm.items() if k.endswith("_" + j)} for j in names]
    return [{k[: -len(j) - 1]: v for k, v in row.items() if k.endswith("_" + j)} for j in JOINTS]


def aggregate(values: Sequence[float], objective: Objective) -> float:
    """The worst case (max) or the stated quantile (the smallest value at least that fraction of runs reach)."""
    arr = np.asarray(values, dtype=float)
    if objective.quantile is None:
        return float(arr.max())
    return float(np.quantile(arr, objective.quantile, method="higher"))


def hypervolume(points: Sequence[Sequence[float]], reference: Sequence[float]) -> float:
    """Hypervolume (pymoo) of the points dominating the reference point; 0 for none."""
    from pymoo.indicators.hv import HV  # here: pymoo is imported only by the commands that search

    ref = np.asarray(reference, dtype=float)
    pts = np.asarray([p for p in points if np.all(np.asarray(p) < ref)], dtype=float)
    if pts.size == 0:
        return 0.0
    return float(HV(ref_point=ref)(pts))


def nondominated(points: Sequence[Sequence[float]]) -> list[int]:
    """Indices of the points no other point dominates (pymoo's non-dominated sorting), in index order."""
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting  # here: heavy, see hypervolume

    if not points:
        return []
    idx = NonDominatedSorting().do(np.asarray(points, dtype=float), only_non_dominated_front=True)
    return sorted(int(i) for i in idx)


# ------------------------------------------------------------------------------ certificate
def certify(spec: TuneSpec, gains: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, float], bool]:
    """(the certificate of `gains`, the worst margin of each required condition, whether every one passes)."""
    if spec.plant is not None:  # no registry model: the conditions that need one are refused by the spec
        cert = evaluate(condition_inputs(spec, gains), joints=spec.plant.n, require=list(spec.require))
        cert["model"] = spec.model
    else:
        cert = evaluate(condition_inputs(spec, gains), model=spec.model, require=list(spec.require), run=spec.simulates)
    by_id = {c["id"]: c for c in cert["conditions"]}
    margins = {cid: float(by_id[cid]["worst_margin"]) for cid in spec.require}  # "inf" (no limit) reads as inf
    passed = all(by_id[cid]["passed"] for cid in spec.require)
    return cert, margins, passed


def constraint_values(spec: TuneSpec, e: Evaluation) -> list[float]:
    """pymoo's inequality constraints (≤ 0 satisfied): −margin per required condition, then the failed runs."""
    by_id = {c["id"]: c for c in e.certificate["conditions"]}
    g = []
    for cid in spec.require:
        m = e.margins[cid]
        v = -m if by_id[cid]["passed"] else max(-m, 0.0) + STRICT_EPS
        g.append(float(np.clip(v, -CONSTRAINT_CAP, CONSTRAINT_CAP)))
    g.append(float(spec.samples if e.failed_runs is None else e.failed_runs))  # not run: counted as failing all
    return g


def label_of(gains: Mapping[str, Any]) -> str:
    """A controller label that is a function of the gains alone (12 hex digits of their SHA-256)."""
    return "g" + hashlib.sha256(json.dumps(gains, sort_keys=True).encode()).hexdigest()[:12]


# ------------------------------------------------------------------------------- the search
class Evaluator:
    """Evaluates batches of candidates: certificates here, the robustness set through the campaign executors."""

    def __init__(self, spec: TuneSpec, db: Path, workers: int | None, client: Any) -> None:
        self.spec, self.db, self.workers, self.client = spec, db, workers, client
        self.runs = 0
        self.executor = "serial"

    def robustness(self, gains_list: list[dict[str, Any]]) -> list[tuple[int, dict[str, float]]]:
        """(failed runs, objectives) of each gain set on the robustness set: one campaign for the batch."""
        if not gains_list:
            return []
        law = self.spec.law
        labels = [label_of(g) for g in gains_list]
        unique = {lab: g for lab, g in zip(labels, gains_list)}
        if self.spec.plant is not None:
            rows = self._user_rows(unique)
        else:
            ctrls = [{"name": lab, "law": law, "gains": g} for lab, g in unique.items()]
            campaign = parse_campaign(self.spec.campaign_spec(ctrls))
            done = run_campaign(campaign, self.db, workers=self.workers, client=self.client)
            self.runs += done.completed
            self.executor = done.executor
            with Store(self.db) as store:
                rows = store.rows(campaign.spec_hash)
        by_label: dict[str, list[dict[str, Any]]] = {}
        for r in rows:
            by_label.setdefault(r["controller"], []).append(r)
        out = []
        for lab in labels:
            rs = by_label[lab]
            ok = [r for r in rs if r["status"] == "ok"]
            failed = sum(1 for r in rs if r["status"] != "ok" or not r["passed"])
            objs = {
                o.name: aggregate([run_value(o.name, r, self.spec.T) for r in ok], o) if ok else UNEVALUATED
                for o in self.spec.objectives
            }
            out.append((failed, objs))
        return out

    def _user_rows(self, controllers: Mapping[str, Mapping[str, Any]]) -> list[dict[str, Any]]:
        """The rows of a user's plant (ntsmc.tuning.userplant): the Python engine on a local pool."""
        spec = self.spec
        assert spec.plant is not None and spec.user_robustness is not None
        tasks = tasks_for(
            spec.plant,
            spec.user_robustness,
            law=spec.law,
            controllers=controllers,
            samples=spec.samples,
            seed=spec.seed,
            T=spec.T,
            Ts=spec.Ts,
            h=spec.h,
            criteria=spec.criteria,
        )
        rows, ran = run_all(tasks, self.db, self.workers)
        self.runs += ran
        self.executor = "python"
        return rows

    def evaluate(self, X: np.ndarray, generation: int) -> list[Evaluation]:
        """The evaluations of the search vectors X (one row per candidate)."""
        xs = [[float(v) for v in x] for x in X]
        return self.evaluate_gains([self.spec.gains_of(x) for x in xs], generation, xs)

    def evaluate_gains(
        self, gain_sets: list[dict[str, Any]], generation: int = -1, xs: list[list[float]] | None = None
    ) -> list[Evaluation]:
        """The evaluations of gain sets: each certified one is run on the robustness set (one campaign)."""
        evs = []
        for i, gains in enumerate(gain_sets):
            cert, margins, passed = certify(self.spec, gains)
            evs.append(Evaluation(generation, xs[i] if xs else [], gains, cert, margins, passed))
        certified = [e for e in evs if e.certified]
        for e, (failed, objs) in zip(certified, self.robustness([e.gains for e in certified])):
            e.failed_runs, e.objectives = failed, objs
        return evs


def table1_gains(spec: TuneSpec) -> dict[str, Any]:
    """The law's Table 1 gains with the spec's fixed gains (the actuator options the tuned gains have too)."""
    d = {k: (list(v) if isinstance(v, tuple) else v) for k, v in get_law(spec.law).defaults().items()}
    return {**{k: d[k] for k in spec.names}, **spec.fixed}


def front_of(spec: TuneSpec, evaluations: Sequence[Evaluation]) -> list[int]:
    """Indices of the non-dominated feasible evaluations, each gain vector once (its first evaluation)."""
    seen: set[str] = set()
    cand: list[int] = []
    for i, e in enumerate(evaluations):
        key = label_of(e.gains)
        if e.feasible and key not in seen:
            seen.add(key)
            cand.append(i)
    pts = [[evaluations[i].objectives[o.name] for o in spec.objectives] for i in cand]
    return [cand[j] for j in nondominated(pts)]


def tune(
    spec: TuneSpec,
    db: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[dict[str, Any]], None] | None = None,
) -> TuneResult:
    """Run NSGA-II (pymoo) on `spec`, the runs stored in the campaign database `db`; resumable (see the module).

    progress(entry) after each generation: generation, evaluations done, the current front's size and its
    hypervolume against the reference point.
    """
    from pymoo.algorithms.moo.nsga2 import NSGA2  # here: pymoo is imported only by the commands that search
    from pymoo.core.evaluator import Evaluator as PymooEvaluator  # deferred: pymoo, as above
    from pymoo.core.problem import Problem  # deferred: pymoo, as above
    from pymoo.problems.static import StaticProblem  # deferred: pymoo, as above

    t0 = time.perf_counter()
    db = Path(db)
    if spec.plant is not None and scheduler is not None:
        raise ValueError("a user's Python plant runs on the local pool (--workers), not on a Dask --scheduler")
    client = connect(scheduler) if scheduler is not None else None
    try:
        ev = Evaluator(spec, db, workers, client)
        table1 = _evaluate_table1(ev)
        reference = _reference(spec, table1)
        lo = np.array([spec.ranges[k][0] for k in spec.names])
        hi = np.array([spec.ranges[k][1] for k in spec.names])
        problem = Problem(n_var=len(lo), n_obj=len(spec.objectives), n_ieq_constr=len(spec.require) + 1, xl=lo, xu=hi)
        algorithm = NSGA2(pop_size=spec.population)
        algorithm.setup(problem, termination=("n_gen", spec.generations), seed=spec.seed, verbose=False)
        evaluations: list[Evaluation] = []
        history: list[dict[str, Any]] = []
        gen = 0
        while algorithm.has_next():
            pop = algorithm.ask()
            evs = ev.evaluate(pop.get("X"), gen)
            F = np.array([[e.objectives.get(o.name, UNEVALUATED) for o in spec.objectives] for e in evs])
            G = np.array([constraint_values(spec, e) for e in evs])
            PymooEvaluator().eval(StaticProblem(problem, F=F, G=G), pop)
            algorithm.tell(infills=pop)
            evaluations += evs
            front = front_of(spec, evaluations)
            pts = [[evaluations[i].objectives[o.name] for o in spec.objectives] for i in front]
            entry = {
                "generation": gen,
                "evaluations": len(evaluations),
                "certified": sum(e.certified for e in evaluations),
                "feasible": sum(e.feasible for e in evaluations),
                "front": len(front),
                "hypervolume": hypervolume(pts, reference),
                "wall_s": time.perf_counter() - t0,
            }
            history.append(entry)
            if progress is not None:
                progress(entry)
            gen += 1
    finally:
        if client is not None:
            client.close()
    return TuneResult(
        spec,
        evaluations,
        front_of(spec, evaluations),
        table1,
        reference,
        history,
        db,
        ev.executor,
        time.perf_counter() - t0,
        ev.runs,
    )


def _evaluate_table1(ev: Evaluator) -> Evaluation:
    """Table 1's gains through the same robustness set as every candidate, whatever their certificate says
    (the anchor of the comparison and of the default hypervolume reference)."""
    gains = table1_gains(ev.spec)
    cert, margins, passed = certify(ev.spec, gains)
    e = Evaluation(-1, [], gains, cert, margins, passed)
    e.failed_runs, e.objectives = ev.robustness([gains])[0]
    return e


def _reference(spec: TuneSpec, table1: Evaluation) -> list[float]:
    """The hypervolume reference point: the spec's, else twice Table 1's objectives on the robustness set."""
    out = []
    for o in spec.objectives:
        if o.name in spec.reference:
            out.append(spec.reference[o.name])
            continue
        v = table1.objectives.get(o.name, UNEVALUATED)
        if not (math.isfinite(v) and v < UNEVALUATED):
            raise ValueError(
                f"Table 1's gains do not finish on the robustness set, so objectives.{o.name} needs ref = a value "
                "(the hypervolume reference)"
            )
        out.append(2.0 * v if v > 0 else 1.0)
    return out


def evaluate_gain_sets(
    spec: TuneSpec, db: str | Path, gain_sets: list[dict[str, Any]], *, workers: int | None = None
) -> list[Evaluation]:
    """Certificate and robustness set of given gain sets (e.g. another method's), stored in `db`."""
    return Evaluator(spec, Path(db), workers, None).evaluate_gains(gain_sets)
