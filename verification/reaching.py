"""Reaching-time bounds: Theorem 7 (24)-(27) for NTSMC and Theorem 9 (43)-(46) for ST-NTSMC."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Callable

import numpy as np
from scipy.optimize import brentq

from ntsmc import gains
from ntsmc.verification.record import EvidenceError, Record, g3
from ntsmc.verification.rk45 import Segment, dopri45_lanes
from ntsmc.verification.symbolic import Array
from ntsmc.verification.theorem4 import Case, measured_time

SEED = 20150185
N_FUZZ_7 = 60  # fuzzed (η, D̄, s(0)) cases per disturbance type
N_FUZZ_9 = 16  # fuzzed (k₁, k₂, δ, s(0), z(0)) cases per disturbance type
RTOL = 1e-11  # integration tolerances: reaching times to ~1e-9 relative
XI_STOP = 1e-9  # ST runs end when ‖ξ‖ has fallen by this factor; the remaining time is O(1e-9) of the whole
TIME_REL_TOL = 1e-7  # a measured time may exceed a bound only by this (integration error)
VALIDATION_REL_TOL = 1e-8  # runs repeated at RTOL/100 must reproduce their times to this (a tenth of TIME_REL_TOL)
K1, K2 = 9.0, 5.0  # Table 1


# ------------------------------------------------------------------ Theorem 7
def reach_time_component(s0: float, eta: float, D: Callable[[float], float], t_hint: float) -> float:
    """First time s reaches 0 under ṡ = −η sign(s) + d(t) with |d| < η, given D(t) = ∫₀ᵗ d.

    While s ≠ 0, ṡ has the sign of −s, so s(t) = s₀ − η sign(s₀)t + D(t) until its unique root: found
    by bracketing (starting from t_hint, doubled until the sign changes) and brentq.
    """
    sgn = math.copysign(1.0, s0)

    def s(t: float) -> float:
        return s0 - eta * sgn * t + D(t)

    hi = t_hint
    while s(hi) * sgn > 0:
        hi *= 2.0
    return brentq(s, 0.0, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps)


def disturbances_7(kind: str, dbar: float, s0: Array, rng: np.random.Generator) -> list[Callable[[float], float]]:
    """Antiderivatives D_i(t) = ∫₀ᵗ d_i of disturbances with |d_i| ≤ D̄: worst constant (pushing away from
    0), sinusoids, random piecewise-constant steps of 0.05 s."""
    n = s0.size
    if kind == "worst-constant":
        return [lambda t, i=i: dbar * math.copysign(1.0, s0[i]) * t for i in range(n)]
    if kind == "sinusoid":
        om, ph = rng.uniform(0.5, 20, n), rng.uniform(0, 2 * math.pi, n)
        return [lambda t, i=i: -dbar / om[i] * (math.cos(om[i] * t + ph[i]) - math.cos(ph[i])) for i in range(n)]
    width = 0.05
    levels = rng.uniform(-dbar, dbar, (n, 4096))
    cum = np.concatenate([np.zeros((n, 1)), np.cumsum(levels * width, axis=1)], axis=1)

    def steps(t: float, i: int) -> float:
        k = min(int(t / width), 4095)
        return float(cum[i, k] + levels[i, k] * (t - k * width))

    return [lambda t, i=i: steps(t, i) for i in range(n)]


def counterexample_lambda_max() -> dict[str, float]:
    """η = diag(15, 5), D̄ = 4, s(0) = (1, 1), worst constant d: reading η − D̄ as λ_max(η) − D̄ is not a bound."""
    eta, dbar, s0 = np.array([15.0, 5.0]), 4.0, np.array([1.0, 1.0])
    T = max(reach_time_component(s0[i], eta[i], lambda t: dbar * t, 1.0) for i in range(2))
    return {
        "measured_T_r": T,
        "bound_with_lambda_min": float(np.linalg.norm(s0)) / (eta.min() - dbar),
        "bound_with_lambda_max": float(np.linalg.norm(s0)) / (eta.max() - dbar),
        "bound_with_mean": float(np.linalg.norm(s0)) / (eta.mean() - dbar),
    }


def theorem7_reaching() -> Record:
    rng = np.random.default_rng(SEED)
    out: dict[str, dict[str, float]] = {}
    violations = []
    for kind in ("worst-constant", "sinusoid", "random-steps"):
        ratios, per_comp = [], []
        for _ in range(N_FUZZ_7):
            n = int(rng.integers(1, 4))
            eta = 10.0 ** rng.uniform(-0.5, 1.5, n)
            dbar = float(eta.min() * rng.uniform(0.0, 0.95))
            s0 = rng.normal(size=n) * 10.0 ** rng.uniform(-2, 1)
            ds = disturbances_7(kind, dbar, s0, rng)
            bound = gains.theorem7_reaching_bound(s0, eta, dbar)
            Ti = [reach_time_component(s0[i], eta[i], ds[i], abs(s0[i]) / eta[i]) for i in range(n)]
            T = max(Ti)
            if not T <= bound * (1 + TIME_REL_TOL):
                violations.append(
                    {"kind": kind, "eta": eta.tolist(), "dbar": dbar, "s0": s0.tolist(), "T": T, "bound": bound}
                )
            ratios.append(bound / T)
            per_comp.append(max(abs(s0[i]) / (eta[i] - dbar) for i in range(n)) / T)
        out[kind] = {
            "cases": N_FUZZ_7,
            "min_bound_over_measured": float(min(ratios)),
            "median_bound_over_measured": float(np.median(ratios)),
            "max_bound_over_measured": float(max(ratios)),
            "componentwise_bound_over_measured_min": float(min(per_comp)),
        }
    cex = counterexample_lambda_max()
    # ε after reaching: the sliding motion (5) is Theorem 4's, which needs its own condition

    c_small, b_small = gains.theorem4_rates(0.25, 1.0, 2.0)
    e_thr = math.sqrt(2.0 * (b_small / (3.0 - c_small)) ** 4)
    stuck = Case(eps0=(2.0 * e_thr,), beta1=(1.0,), beta2=(2.0,), alpha=0.25, lam=3.0)
    T_stuck, ratio_stuck = measured_time(stuck, y_stop=0.0, t_max=20.0)
    worst_tight = out["worst-constant"]["componentwise_bound_over_measured_min"]
    ok = not violations and cex["measured_T_r"] > cex["bound_with_lambda_max"] and not math.isfinite(T_stuck)
    return Record(
        id="theorem7-reaching",
        equations=["(2)", "(20)", "(24)", "(25)", "(26)", "(27)"],
        claim=(
            "With (20) and η larger than the bound D̄ of (2), V̇ ≤ −(η − D̄)|s| (24), s reaches 0 by "
            "T_s ≤ √2V^½(T_r)/(η − D̄) + T_r (27), and ε converges to zero in finite time."
        ),
        method=(
            "ṡ = −η sign(s) + d(t) simulated componentwise (event at s = 0; while |d| < η, s keeps its sign until it "
            f"reaches 0) for {N_FUZZ_7} fuzzed (n = 1..3, η_i in 0.3..30, D̄ < λ_min(η), s(0)) per disturbance: worst "
            "constant d_i = D̄ sign(s_i(0)), sinusoids, random steps, all with |d_i| ≤ D̄; measured reaching time of the "
            "vector s against ‖s(0)‖/(λ_min(η) − D̄). A diagonal η with unequal entries against other readings of "
            "η − D̄. The sliding phase from s = 0 with 2αλ_min(β₁) < λ integrated with theorem4's integrator."
        ),
        verdict="holds" if ok else "fails",
        evidence={
            "disturbances": out,
            "bound_violations": violations,
            "componentwise_bound_exact_for_worst_constant": abs(worst_tight - 1.0) <= 1e-7,
            "diag_eta_counterexample": cex,
            "sliding_phase_without_theorem4_condition": {
                "alpha": 0.25,
                "beta1": 1.0,
                "beta2": 2.0,
                "lambda": 3.0,
                "eps_at_T_r": stuck.eps0[0],
                "reached_zero_by_t20": math.isfinite(T_stuck),
                "V^alpha_ratio_at_t20": ratio_stuck,
            },
        },
        corrected=None if ok else "the reaching time exceeds ‖s(0)‖/(λ_min(η) − D̄); see evidence.bound_violations.",
        headline=(
            f"{len(violations)} violations of (27) with η − D̄ read as λ_min(η) − D̄; λ_max(η) is no bound "
            f"(T_r = {g3(cex['measured_T_r'])} > {g3(cex['bound_with_lambda_max'])}); ε needs Theorem 4's condition"
        ),
        reading=(
            "η = diag(η_i) enters (24)-(27) as the scalar η − D̄. Read as λ_min(η) − D̄ = min_i η_i − D̄ (the hypothesis "
            "'η larger than the upper bounds' asks every η_i > D̄, and V̇ = −Σ η_i|s_i| + sᵀd ≤ −(λ_min(η) − D̄)‖s‖₁ "
            "is what (24) needs), (27) holds: with T_r the instant the reaching starts, s is 0 by "
            "T_r + ‖s(T_r)‖₂/(λ_min(η) − D̄) (sharper: max_i |s_i|/(η_i − D̄)). Read as λ_max(η) or the mean it fails "
            "(evidence.diag_eta_counterexample). 'ε converges to zero in finite time' is read with the surface of "
            "Section 3.1, that is, under Theorem 4's condition 2αλ_min(β₁) > λ; without it ε may only decay "
            "asymptotically (evidence.sliding_phase_without_theorem4_condition)."
        ),
    )


# ------------------------------------------------------------------ Theorem 9
# The perturbations d = ρ|s|^½ satisfying (33) that the check applies, as ρ = δ(c₀ + c_s sin 7t + c_m mode):
# none, ±δ, a sinusoid in t, and the V̇-maximising one. d·Q₂ᵀξ in (38) is largest for d = δ|ξ₁| sign(Q₂ᵀξ):
# ρ = δ·mode with mode = sign(Q₂ᵀξ), so that kind switches where Q₂ᵀξ changes sign.
PERTURBATIONS: dict[str, tuple[float, float, float]] = {
    "none": (0.0, 0.0, 0.0),
    "plus_delta": (1.0, 0.0, 0.0),
    "minus_delta": (-1.0, 0.0, 0.0),
    "sinusoid": (0.0, 1.0, 0.0),
    "worst_for_V": (0.0, 0.0, 1.0),
}
SWITCHED = {"worst_for_V"}
MAX_SEGMENTS = 20_000  # per run: more restarts than this is a run that chatters on a switching surface


@dataclass(frozen=True)
class STRun:
    """One run of (32): gains, s(0), z(0), the perturbation (a key of PERTURBATIONS) with its δ, and the stop rule."""

    k1: float
    k2: float
    s0: float
    z0: float
    kind: str
    delta: float
    xi_stop: float = XI_STOP
    t_max: float = 1e4
    rtol: float = RTOL


class _STLanes:
    """(32) in quasi-time for many runs at once (a ntsmc.verification.rk45.LaneProblem): lane i is runs[i].

    State (ξ₁, ξ₂, t); |ξ₁| = sx·ξ₁ and the mode are frozen over a segment, and a segment ends where either
    would change (events 0 and 1), where ‖ξ‖ fell below xi_stop·‖ξ(0)‖ (event 2) or t passed t_max (event 3).
    """

    def __init__(self, runs: Sequence[STRun]) -> None:
        self.runs = list(runs)
        col = lambda f: np.array([float(f(r)) for r in self.runs])  # noqa: E731
        self.k1, self.k2, self.delta = col(lambda r: r.k1), col(lambda r: r.k2), col(lambda r: r.delta)
        coef = np.array([PERTURBATIONS[r.kind] for r in self.runs], dtype=float).reshape(-1, 3)
        self.c0, self.cs, self.cm = coef.T
        self.switched = np.array([r.kind in SWITCHED for r in self.runs])
        self.any_sin = bool(np.any(self.cs != 0))
        self.neg_k1, self.neg_k2 = -self.k1, -self.k2
        self.q20 = self.k1 * self.k1 / 2 + 2 * self.k2  # Q₂ of (38)
        self.q21 = -self.k1 / 2
        xi0 = [(math.copysign(math.sqrt(abs(r.s0)), r.s0), r.z0) for r in self.runs]
        self.n0 = [float(np.linalg.norm(x)) for x in xi0]
        self.stop = np.array([r.xi_stop * n0 for r, n0 in zip(self.runs, self.n0)])
        self.t_max = col(lambda r: r.t_max)
        self.P = [gains.p_matrix_36(r.k1, r.k2) for r in self.runs]
        self.p = np.array([P.ravel() for P in self.P]).T.reshape(4, -1)  # p00, p01, p10, p11 per lane
        self.V_prev = np.array([float(np.array(x) @ P @ np.array(x)) for x, P in zip(xi0, self.P)])
        self.worst = np.full(len(self.runs), -math.inf)
        self.sx = np.ones(len(self.runs))
        self.mode = np.ones(len(self.runs))
        self.segments = [0] * len(self.runs)
        self.T = [math.nan] * len(self.runs)
        self.first = [self._segment(i, 0.0, [x[0], x[1], 0.0]) for i, x in enumerate(xi0)]
        # the lanes' parameters as floats, for the one-lane evaluations
        self._f = [
            (float(a), float(b), float(d), float(c0), float(cs), float(cm), float(q0), float(q1), bool(sw))
            for a, b, d, c0, cs, cm, q0, q1, sw in zip(
                self.k1, self.k2, self.delta, self.c0, self.cs, self.cm, self.q20, self.q21, self.switched
            )
        ]

    def _segment(self, i: int, tau: float, y: list[float]) -> Segment:
        self.segments[i] += 1
        if self.segments[i] > MAX_SEGMENTS:
            raise RuntimeError("st_run: too many switching events")
        self.sx[i] = 1.0 if y[0] > 0 or (y[0] == 0 and y[1] > 0) else -1.0
        r = self.runs[i]
        sw = self.q20[i] * y[0] + self.q21[i] * y[1] if r.kind in SWITCHED else 1.0
        self.mode[i] = 1.0 if sw >= 0 else -1.0
        return tau, y, tau + 1e3

    # |ξ₁|ξ̇ = ((−k₁ξ₁ + ξ₂ + ρ|ξ₁|)/2, −k₂ξ₁) and dt/dτ = |ξ₁|
    def rhs(self, t: Array, y: Array) -> Array:
        sin = np.sin(7.0 * y[2]) if self.any_sin else 0.0  # cs·0.0 is the cs·sin of a lane without one: 0
        r = self.delta * (self.c0 + self.cs * sin + self.cm * self.mode)
        out = np.empty_like(y)
        out[0] = (self.neg_k1 * y[0] + y[1] + r * self.sx * y[0]) / 2.0
        out[1] = self.neg_k2 * y[0]
        out[2] = self.sx * y[0]
        return out

    def rhs_lane(self, i: int, t: float, y: list[float]) -> list[float]:
        k1, k2, d, c0, cs, cm, _, _, _ = self._f[i]
        sx, mode = float(self.sx[i]), float(self.mode[i])
        r = d * (c0 + cs * math.sin(7.0 * y[2]) + cm * mode)
        return [(-k1 * y[0] + y[1] + r * sx * y[0]) / 2.0, -k2 * y[0], sx * y[0]]

    def events(self, t: Array, y: Array) -> Array:
        flip = np.where(self.switched, self.q20 * y[0] + self.q21 * y[1], 1.0)
        return np.stack([y[0], flip, np.sqrt(y[0] * y[0] + y[1] * y[1]) - self.stop, y[2] - self.t_max])

    def events_lane(self, i: int, t: float, y: list[float]) -> list[float]:
        _, _, _, _, _, _, q0, q1, sw = self._f[i]
        flip = q0 * y[0] + q1 * y[1] if sw else 1.0
        return [y[0], flip, math.sqrt(y[0] * y[0] + y[1] * y[1]) - float(self.stop[i]), y[2] - float(self.t_max[i])]

    def output(self, lanes: Array, t: Array, y: Array) -> None:
        a, b = y[0], y[1]
        p00, p01, p10, p11 = self.p[:, lanes]
        V = (a * p00 + b * p10) * a + (a * p01 + b * p11) * b  # ξᵀPξ, formed as numpy's ξ @ P @ ξ
        Vp = self.V_prev[lanes]
        self.worst[lanes] = np.maximum(self.worst[lanes], (V - Vp) / Vp)
        self.V_prev[lanes] = V

    def segment_end(self, i: int, t: float, y: list[float], event: int | None) -> Segment | None:
        if event in (2, 3):
            self.T[i] = float(y[2]) if event == 2 else math.inf
            return None
        if event is not None:  # step just past the surface the event found, in the direction of the flow
            step = self.rhs_lane(i, t, y)
            c = 1e-9 * math.sqrt(y[0] * y[0] + y[1] * y[1])
            d = max(math.sqrt(step[0] * step[0] + step[1] * step[1]), 1e-300)
            y = [yi + c * si / d for yi, si in zip(y, step)]
        return self._segment(i, t, y)


def st_runs(runs: Sequence[STRun]) -> list[dict[str, float]]:
    """(32) with d = ρ(t, ξ, mode)|ξ₁| (so |d| ≤ δ|s|^½ ⟺ |ρ| ≤ δ), in quasi-time τ (dt = |ξ₁| dτ), for each run.

    |ξ₁|ξ̇ = ((−k₁ξ₁ + ξ₂ + ρ|ξ₁|)/2, −k₂ξ₁) is smooth between sign changes of ξ₁ and of Q₂ᵀξ for the switched
    perturbation (ρ is piecewise constant in mode = sign(Q₂ᵀξ)): those are events at which the integration
    restarts, each segment an RK45 integration with solve_ivp's semantics (ntsmc.verification.rk45, all runs side by
    side). Returns, per run, the time T at which ‖ξ‖ fell below xi_stop·‖ξ(0)‖ (inf if t passed t_max first)
    and the largest relative increase of V = ξᵀPξ (35) between output points.
    """
    if not runs:
        return []
    lanes = _STLanes(runs)
    atol = [1e-15 * max(n0, 1.0) * r.rtol / RTOL for r, n0 in zip(runs, lanes.n0)]
    dopri45_lanes(lanes, lanes.first, [r.rtol for r in runs], atol)
    return [{"T": T, "max_rel_V_rise": float(w)} for T, w in zip(lanes.T, lanes.worst)]


def st_run(
    k1: float, k2: float, s0: float, z0: float, kind: str, delta: float, rtol: float = RTOL, **stop: float
) -> dict[str, float]:
    """One run of st_runs."""
    return st_runs([STRun(k1, k2, s0, z0, kind, delta, rtol=rtol, **stop)])[0]


def theorem9_reaching() -> Record:
    rng = np.random.default_rng(SEED + 1)
    out: dict[str, dict[str, float]] = {}
    violations = []
    V_rise = -math.inf
    accuracy9 = 0.0
    # every case is drawn first (the draws do not depend on results), then all runs go side by side
    cases: dict[str, list[STRun]] = {}
    for kind in PERTURBATIONS:
        cases[kind] = []
        for _ in range(N_FUZZ_9):
            k1 = float(10.0 ** rng.uniform(0, 1.5))
            k2 = float(10.0 ** rng.uniform(0, 1.5))
            delta = gains.delta_max_34(k1, k2) * float(rng.uniform(0.05, 0.95))
            s0, z0 = float(rng.normal() * 10.0 ** rng.uniform(-2, 1)), float(rng.normal() * 10.0 ** rng.uniform(-2, 1))
            cases[kind].append(STRun(k1, k2, s0, z0, kind, delta))
    table1_runs = {delta: STRun(K1, K2, 1.0, 0.0, "worst_for_V", delta) for delta in (0.0, 0.1, 0.2)}
    # the first case of each perturbation, again at a 100× tighter tolerance
    fine_runs = {kind: replace(c[0], rtol=RTOL / 100) for kind, c in cases.items()}
    batch = [r for c in cases.values() for r in c] + list(fine_runs.values()) + list(table1_runs.values())
    res_of = dict(zip(map(id, batch), st_runs(batch)))
    for kind, runs in cases.items():
        ratios, ratios_sharp = [], []
        fine = res_of[id(fine_runs[kind])]
        first = res_of[id(runs[0])]
        accuracy9 = max(accuracy9, abs(fine["T"] - first["T"]) / fine["T"])
        for run in runs:
            res = res_of[id(run)]
            k1, k2, s0, z0, delta = run.k1, run.k2, run.s0, run.z0, run.delta
            bound = gains.theorem9_time_bound(s0, z0, k1, k2, delta)
            sharp = gains.theorem9_time_bound(s0, z0, k1, k2, delta, sharp=True)
            V_rise = max(V_rise, res["max_rel_V_rise"])
            if not res["T"] <= sharp * (1 + TIME_REL_TOL):
                # a violation (a run that did not converge included) is a finding only if a tighter run confirms it
                fine_v = st_runs([replace(run, rtol=RTOL / 100)])[0]
                if not (fine_v["T"] == res["T"] or abs(fine_v["T"] - res["T"]) <= VALIDATION_REL_TOL * fine_v["T"]):
                    raise EvidenceError(
                        f"a reaching-time violation not reproduced at a tighter tolerance: "
                        f"T = {res['T']!r} vs {fine_v['T']!r}"
                    )
                violations.append(
                    {
                        "kind": kind,
                        "k1": k1,
                        "k2": k2,
                        "delta": delta,
                        "s0": s0,
                        "z0": z0,
                        "T": res["T"],
                        "bound": bound,
                    }
                )
            ratios.append(bound / res["T"])
            ratios_sharp.append(sharp / res["T"])
        out[kind] = {
            "cases": N_FUZZ_9,
            "min_bound_over_measured": float(min(ratios)),
            "median_bound_over_measured": float(np.median(ratios)),
            "min_sharp_bound_over_measured": float(min(ratios_sharp)),
        }
    table1 = {}
    for delta, run in table1_runs.items():
        res = res_of[id(run)]
        d_eval = max(delta, 1e-300)
        table1[f"delta={delta:g}"] = {
            "kappa_44": gains.theorem9_kappa(K1, K2, d_eval),
            "T_bound_46": gains.theorem9_time_bound(1.0, 0.0, K1, K2, d_eval),
            "T_bound_sharp": gains.theorem9_time_bound(1.0, 0.0, K1, K2, d_eval, sharp=True),
            "T_measured_worst_for_V": res["T"],
        }
    if not accuracy9 <= VALIDATION_REL_TOL:
        raise EvidenceError(
            f"super-twisting reaching times not reproduced at a 100× tighter tolerance: rel. difference "
            f"{accuracy9:.3g} > {VALIDATION_REL_TOL:g}"
        )
    ok = not violations and V_rise <= 1e-9
    return Record(
        id="theorem9-reaching",
        equations=["(32)", "(33)", "(34)", "(42)", "(43)", "(44)", "(45)", "(46)"],
        claim="Under (33)-(34), s of (32) reaches 0 no later than T = 2V^½(0)/κ with κ of (44).",
        method=(
            "(32) with d = ρ|s|^½, |ρ| ≤ δ < δ_max(k₁, k₂) of (34), integrated exactly in ξ = (|s|^½ sign s, z) and "
            "quasi-time dτ = dt/|ξ₁| (linear between events; restarts at sign changes of ξ₁ and ρ) until ‖ξ‖ fell by "
            f"1e9, for {N_FUZZ_9} fuzzed (k₁, k₂ in 1..30, δ, s(0), z(0)) per perturbation: none, ρ = ±δ, a sinusoid, "
            "and ρ = δ sign(Q₂ᵀξ), which maximises V̇. Measured time against (46) and against the sharper "
            "κ' = λ_min(Q)/λ_max^½(P) (from |s|^½ ≤ ‖ξ‖); V = ξᵀPξ monitored for any increase."
        ),
        verdict="holds" if ok else "fails",
        evidence={
            "integration_accuracy": {
                "max_rel_time_difference_at_rtol_over_100": accuracy9,
                "tolerance": VALIDATION_REL_TOL,
                "cases": 5,
            },
            "perturbations": out,
            "bound_violations": violations,
            "max_relative_increase_of_V": V_rise,
            "table1_s0_1_z0_0": table1,
        },
        corrected=None if ok else "the reaching-time bound (46) was exceeded; see bound_violations.",
        headline=(
            f"{len(violations)} violations; bound/measured ≥ "
            f"{g3(min(v['min_bound_over_measured'] for v in out.values()))}; "
            f"Table 1, δ = 0.2, s(0) = 1: T(46) = {g3(table1['delta=0.2']['T_bound_46'])} s vs "
            f"{g3(table1['delta=0.2']['T_measured_worst_for_V'])} s; integration accuracy {g3(accuracy9)}"
        ),
        reading="" if ok else "(46) read as printed, with κ of (44), for every perturbation allowed by (33).",
    )
