"""Gain conditions of Tran & Kang (2015) and gain design: pure functions, but for the one that simulates.

Each condition returns a `Condition` with a *margin* that is positive exactly
when the condition holds, in the units of the quantity it bounds. The
conditions, as corrected by the verification suite (`ntsmc verify`):

* Theorem 9, (33)-(34): ST closed loop (32) with |d| ≤ δ|s|^½ (33) is finite-time
  stable if k₁ > 2δ and k₂ > k₁δ(5k₁ + 4δ)/(2(k₁ − 2δ)) (34), i.e. Q of (41) ≻ 0.
  Equivalently δ < δ_max(k₁, k₂) (`delta_max_34`), the margin reported.
* Theorem 4, (6): the sliding motion (5) reaches ε = 0 in finite time for every
  ε(0) if 2αλ_min(β₁) − λ > 0; the bound is (derived; the printed (6) has a
  spurious factor e^(2αλ_min(β₁)T_s))
      T_s ≤ ln(1 + (c − λ)V^α(0)/b)/(c − λ),  c = 2αλ_min(β₁), b = 2^(1−α)αλ_min(β₂),
  V(0) = ½‖ε(0)‖²; for c ≤ λ it is finite only while (λ − c)V^α(0) < b.
* Theorem 7, (24)-(27): NTSMC (20) reaches s = 0 if λ_min(η) > D̄ with
  max_i |d_i| ≤ D̄ (2); T_r ≤ ‖s(0)‖₂/(λ_min(η) − D̄).
* Lipschitz perturbation (Moreno & Osorio 2012): d = ρ₁ + ρ₂ with |ρ₁| ≤ δ₁|s|^½,
  |ρ̇₂| ≤ δ₂: finite-time if k₁ > 2δ₁ and
      k₂ > k₁(5δ₁k₁ + 6δ₂ + 4(δ₁ + δ₂/k₁)²)/(2(k₁ − 2δ₁)).
  `lyapunov_q` gives the exact matrix condition for the P of (36), which the
  suite proves weaker than both published conditions.
* (I7), `discretisation = implicit` (docs/equations.md, Implicit discretisation): with |ḋ| ≤ L
  the steady state ŝ = 0, |s| ≤ L Ts² is invariant iff L ≤ 2k₂/3 (inclusive; Ts cancels).
* Actuator limits (docs/equations.md, "What can be checked before a run"): the torque exact
  tracking of the model's reference needs, max_t |M₀(q̈_d − d) + h₀| < τmax for |d| ≤ D̄ (T1),
  and for the conditioned anti-windup D̄ < min_t Z(q_d) (T2), both necessary; with a run of the
  model's scenario, its peak demanded torque below τmax (G4's hypothesis on that scenario).

All gains are per joint (the ST loop (32) is componentwise); vector inputs
give one margin per joint and a condition passes when every joint passes.

Every function here is a pure function of its inputs (and of the model's reference and nominal model)
except `condition_torque_run`, which simulates the model's scenario twice through
ntsmc.scenarios.scenario_run_torque; `evaluate` calls it only with run=True. The time bounds the
theorems give along a simulated run are ntsmc.theorems'.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any, Sequence, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ntsmc.linalg import nominal_inverse
from ntsmc.plants import model_params, plant_kind
from ntsmc.references import SineReference
from ntsmc.registry import CONDITION_KEYS, GAINS, get_model, param
from ntsmc.scenarios import scenario_run_torque

Array = NDArray[np.float64]
Gain = Union[float, Sequence[float], Array]


@dataclass(frozen=True)
class Condition:
    """One evaluated condition: passes iff every joint's margin is > 0 (>= 0 when not `strict`)."""

    id: str
    equations: tuple[str, ...]
    statement: str
    margin: tuple[float, ...]  # per joint; > 0 iff the condition holds for that joint
    margin_of: str  # what the margin measures
    details: dict[str, object] = field(default_factory=dict)
    strict: bool = True  # False: the condition is a non-strict inequality, margin 0 passes

    @property
    def passes(self) -> bool:
        return all((m > 0) if self.strict else (m >= 0) for m in self.margin)

    @property
    def worst_margin(self) -> float:
        return min(self.margin)

    def to_dict(self) -> dict[str, object]:
        return {
            "id": self.id,
            "equations": list(self.equations),
            "statement": self.statement,
            "passed": self.passes,
            "margin": [_num(m) for m in self.margin],
            "worst_margin": _num(self.worst_margin),
            "margin_of": self.margin_of,
            "strict": self.strict,
            "details": _clean(self.details),
        }


def _num(x: float) -> float | str:
    x = float(x)
    return x if math.isfinite(x) else ("inf" if x > 0 else "-inf" if x < 0 else "nan")


def _clean(v: object) -> object:
    """Plain JSON values (floats, lists, dicts; non-finite floats as strings)."""
    if isinstance(v, dict):
        return {str(k): _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple, np.ndarray)):
        return [_clean(x) for x in v]
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return _num(float(v))
    return v


# ---------------------------------------------------------------- validation
def positive(name: str, value: ArrayLike, *, allow_zero: bool = False) -> Array:
    """A finite vector of values > 0 (>= 0 with allow_zero); ValueError naming the parameter otherwise."""
    try:
        arr = np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number or a list of numbers, got {value!r}") from None
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name} must be a number or a 1-D list of numbers, got shape {arr.shape}")
    bad = ~np.isfinite(arr) | ((arr < 0) if allow_zero else (arr <= 0))
    if np.any(bad):
        rng = "[0, inf)" if allow_zero else "(0, inf)"
        raise ValueError(f"{name} must be finite and in {rng}, got {arr.tolist()}")
    return arr


def unit_interval(name: str, value: float) -> float:
    """A scalar in the open interval (0, 1)."""
    v = float(value)
    if not (math.isfinite(v) and 0.0 < v < 1.0):
        raise ValueError(f"{name} must be in (0, 1), got {value!r}")
    return v


def _broadcast(*arrays: Array) -> list[Array]:
    n = max(a.size for a in arrays)
    out = []
    for a in arrays:
        if a.size not in (1, n):
            raise ValueError(f"per-joint values must all have 1 or {n} entries, got sizes {[b.size for b in arrays]}")
        out.append(np.full(n, a[0]) if a.size == 1 else a)
    return out


# ------------------------------------------------------------ Theorem 9 (34)
def p_matrix_36(k1: float, k2: float) -> Array:
    """P of (36): ½[[k₁² + 4k₂, −k₁], [−k₁, 2]]."""
    return 0.5 * np.array([[k1 * k1 + 4.0 * k2, -k1], [-k1, 2.0]])


def q_matrix_41(k1: float, k2: float, delta: float) -> Array:
    """Q of (41) as printed: (k₁/2)[[k₁² + 2k₂ − (4k₂/k₁ + k₁)δ, −(k₁ + 2δ)], [−(k₁ + 2δ), 1]]."""
    q11 = k1 * k1 + 2.0 * k2 - (4.0 * k2 / k1 + k1) * delta
    q12 = -(k1 + 2.0 * delta)
    return 0.5 * k1 * np.array([[q11, q12], [q12, 1.0]])


def lyapunov_q(k1: float, k2: float, r1: float = 0.0, r2: float = 0.0) -> Array:
    """−(AᵀP + PA) for the P of (36) and the ST loop in ξ = (|s|^½ sign s, z) and time dτ = dt/|ξ₁|.

    With the perturbation written as ρ₁ = r₁ ξ₁ (so |ρ₁| ≤ δ₁|s|^½ ⟺ |r₁| ≤ δ₁)
    entering ṡ, and r₂ = ρ₂ sign(s) entering ż, |ξ₁|ξ̇ = Aξ with
    A = [[−(k₁ − r₁)/2, 1/2], [−(k₂ − r₂), 0]], hence |s|^½ V̇ = −ξᵀ lyapunov_q ξ.
    r₁ = r₂ = 0 gives Q₁ of (39).
    """
    A = np.array([[-(k1 - r1) / 2.0, 0.5], [-(k2 - r2), 0.0]])
    P = p_matrix_36(k1, k2)
    return -(A.T @ P + P @ A)


def k2_min_34(k1: float, delta: float) -> float:
    """Infimum of the k₂ allowed by (34) for k₁, δ (k₂ must exceed it); inf when k₁ ≤ 2δ."""
    if k1 <= 2.0 * delta:
        return math.inf
    return k1 * delta * (5.0 * k1 + 4.0 * delta) / (2.0 * (k1 - 2.0 * delta))


def delta_max_34(k1: float, k2: float) -> float:
    """Supremum of the δ that (34) certifies for k₁, k₂: (34) ⟺ 0 < δ < delta_max_34.

    The positive root of 4k₁δ² + (5k₁² + 4k₂)δ − 2k₁k₂ = 0 (from 2k₂(k₁ − 2δ) = k₁δ(5k₁ + 4δ)),
    written without cancellation; it lies below k₁/2, so k₁ > 2δ holds there too.
    """
    b = 5.0 * k1 * k1 + 4.0 * k2
    return 4.0 * k1 * k2 / (b + math.sqrt(b * b + 32.0 * k1 * k1 * k2))


def delta_max_p36(k1: float, k2: float) -> float:
    """Supremum of δ for which ξᵀ lyapunov_q(k₁, k₂, r₁) ξ > 0 for all |r₁| ≤ δ (the exact bound for P of (36)).

    det at r₁ = δ: 2k₂(1 − 2δ/k₁) − δ²/4 > 0 ⟺ k₁δ² + 16k₂δ − 8k₁k₂ < 0 (r₁ = −δ is weaker).
    """
    return 16.0 * k1 * k2 / (16.0 * k2 + math.sqrt(256.0 * k2 * k2 + 32.0 * k1 * k1 * k2))


def theorem9_kappa(k1: float, k2: float, delta: float, sharp: bool = False) -> float:
    """κ of (44): λ_min^½(P)λ_min(Q)/λ_max(P) with Q of (41); 0 if Q is not positive definite.

    sharp=True uses |s|^½ ≤ ‖ξ‖ directly: κ' = λ_min(Q)/λ_max^½(P) ≥ κ (also valid).
    """
    lq = float(np.linalg.eigvalsh(q_matrix_41(k1, k2, delta))[0])
    if lq <= 0:
        return 0.0
    lp = np.linalg.eigvalsh(p_matrix_36(k1, k2))
    if sharp:
        return lq / math.sqrt(lp[1])
    return math.sqrt(lp[0]) * lq / lp[1]


def theorem9_time_bound(s0: float, z0: float, k1: float, k2: float, delta: float, sharp: bool = False) -> float:
    """T = 2V^½(0)/κ (46) with V = ξᵀPξ (35), ξ₀ = (|s₀|^½ sign s₀, z₀); inf if κ = 0."""
    kappa = theorem9_kappa(k1, k2, delta, sharp)
    if kappa <= 0:
        return math.inf
    xi = np.array([math.sqrt(abs(s0)) * math.copysign(1.0, s0) if s0 != 0 else 0.0, z0])
    return 2.0 * math.sqrt(float(xi @ p_matrix_36(k1, k2) @ xi)) / kappa


def condition_34(k1: Gain, k2: Gain, delta: Gain) -> Condition:
    """Theorem 9's gain condition (34) per joint; margin = δ_max(k₁, k₂) − δ."""
    k1v, k2v, dv = _broadcast(positive("k1", k1), positive("k2", k2), positive("delta", delta))
    dmax = [delta_max_34(a, b) for a, b in zip(k1v, k2v)]
    k2min = [k2_min_34(a, d) for a, d in zip(k1v, dv)]
    lq = [float(np.linalg.eigvalsh(q_matrix_41(a, b, d))[0]) for a, b, d in zip(k1v, k2v, dv)]
    return Condition(
        id="theorem9-34",
        equations=("(33)", "(34)", "(41)"),
        statement="k1 > 2δ and k2 > k1·δ(5k1 + 4δ)/(2(k1 − 2δ))  (Q of (41) positive definite)",
        margin=tuple(float(a - d) for a, d in zip(dmax, dv)),
        margin_of="δ_max(k1, k2) − δ, the perturbation bound δ of (33) still certified",
        details={
            "delta_max": dmax,
            "k2_min": k2min,
            "k2_margin": [float(b - m) for b, m in zip(k2v, k2min)],
            "lambda_min_Q41": lq,
        },
    )


# ------------------------------------------------------------- Theorem 4 (6)
def theorem4_rates(alpha: float, beta1: Gain, beta2: Gain) -> tuple[float, float]:
    """(c, b) = (2αλ_min(β₁), 2^(1−α)αλ_min(β₂)) of (10)-(12)."""
    a = unit_interval("alpha", alpha)
    b1, b2 = positive("beta1", beta1), positive("beta2", beta2)
    return 2.0 * a * float(b1.min()), 2.0 ** (1.0 - a) * a * float(b2.min())


def theorem4_time_bound(eps0: ArrayLike, alpha: float, beta1: Gain, beta2: Gain, lam: float, t0: float = 0.0) -> float:
    """Upper bound on the time (from t0) for the sliding motion (5) to reach ε = 0, from ε(t0) = eps0.

    Integrating (12) from t0 to t0 + T with V(t0 + T) = 0 (V = ½εᵀε (7)):
        V^α(t0)e^(λt0) ≥ b(e^((c−λ)T) − 1)/(c − λ)
    so T ≤ ln(1 + q)/(c − λ), q = (c − λ)V^α(t0)e^(λt0)/b (T ≤ V^α e^(λt0)/b at c = λ);
    inf when q ≤ −1 (c < λ and a large V(t0): no finite-time guarantee). For n = 1
    (9) is an equality and this is the exact convergence time.
    """
    c, b = theorem4_rates(alpha, beta1, beta2)
    lam_v = float(lam)
    if not (math.isfinite(lam_v) and lam_v > 0):
        raise ValueError(f"lambda must be finite and > 0, got {lam!r}")
    e = np.asarray(eps0, dtype=float).ravel()
    V0 = 0.5 * float(e @ e)
    if V0 == 0.0:
        return 0.0
    Va = V0 ** float(alpha) * math.exp(lam_v * t0)
    g = c - lam_v
    q = g * Va / b
    if abs(q) < 1e-8:  # ln(1+q)/g → (Va/b)(1 − q/2 + q²/3): the c ≈ λ limit without 0/0
        return Va / b * (1.0 - q / 2.0 + q * q / 3.0)
    if q <= -1.0:
        return math.inf
    return math.log1p(q) / g


def theorem4_printed_rhs(T: float, eps0: ArrayLike, alpha: float, beta1: Gain, beta2: Gain, lam: float) -> float:
    """Right side of the printed (6) at T_s = T: ln(1 + e^(cT)V^α(0)/a₂)/(c − λ), a₂ of (15) (c > λ only)."""
    c, b = theorem4_rates(alpha, beta1, beta2)
    g = c - float(lam)
    if g <= 0:
        return math.nan
    a2 = b / g
    e = np.asarray(eps0, dtype=float).ravel()
    Va = (0.5 * float(e @ e)) ** float(alpha)
    return (math.log(Va / a2) + c * T + math.log1p(math.exp(-c * T) * a2 / Va)) / g


def condition_theorem4(
    alpha: float, beta1: Gain, lam: float, beta2: Gain | None = None, eps0: ArrayLike | None = None
) -> Condition:
    """Theorem 4's condition 2αλ_min(β₁) − λ > 0; margin = 2αλ_min(β₁) − λ (1/s).

    With beta2 and eps0 the details add the derived bound on T_s (finite also for
    c ≤ λ when V^α(0) is small enough).
    """
    a = unit_interval("alpha", alpha)
    b1 = positive("beta1", beta1)
    lam_v = float(positive("lambda", lam)[0])
    c = 2.0 * a * float(b1.min())
    details: dict[str, object] = {"c": c, "lambda": lam_v}
    if beta2 is not None and eps0 is not None:
        details["T_s_bound"] = theorem4_time_bound(eps0, a, b1, beta2, lam_v)
    return Condition(
        id="theorem4",
        equations=("(5)", "(6)", "(15)"),
        statement="2·α·λmin(β1) − λ > 0  (finite-time sliding motion (5) from every ε(0))",
        margin=(c - lam_v,),
        margin_of="2αλmin(β1) − λ (1/s)",
        details=details,
    )


# ------------------------------------------------------------ Theorem 7 (24)
def theorem7_reaching_bound(s0: ArrayLike, eta: Gain, dbar: float) -> float:
    """T_r ≤ ‖s(0)‖₂/(λ_min(η) − D̄) = √2V^½(0)/(λ_min(η) − D̄) ((25)-(27), relabelled); inf if λ_min(η) ≤ D̄."""
    g = float(positive("eta", eta).min()) - float(dbar)
    if g <= 0:
        return math.inf
    return float(np.linalg.norm(np.asarray(s0, dtype=float))) / g


def condition_theorem7(eta: Gain, dbar: Gain) -> Condition:
    """Theorem 7: η_i > D̄ for every joint (max_i |d_i| ≤ D̄ of (2)); margin η_i − D̄."""
    ev, dv = _broadcast(positive("eta", eta), positive("dbar", dbar, allow_zero=True))
    return Condition(
        id="theorem7",
        equations=("(2)", "(24)", "(27)"),
        statement="λmin(η) > D̄ with max_i |d_i| ≤ D̄  (s reaches 0 by T_r ≤ ‖s(0)‖/(λmin(η) − D̄))",
        margin=tuple(float(e - d) for e, d in zip(ev, dv)),
        margin_of="η_i − D̄",
        details={"lambda_min_eta": float(ev.min())},
    )


# ---------------------------------------------- Lipschitz perturbation (MO12)
def k2_min_lipschitz(k1: float, delta1: float, delta2: float) -> float:
    """Moreno & Osorio (2012): k₂ > k₁(5δ₁k₁ + 6δ₂ + 4(δ₁ + δ₂/k₁)²)/(2(k₁ − 2δ₁)); inf if k₁ ≤ 2δ₁."""
    if k1 <= 2.0 * delta1:
        return math.inf
    return k1 * (5.0 * delta1 * k1 + 6.0 * delta2 + 4.0 * (delta1 + delta2 / k1) ** 2) / (2.0 * (k1 - 2.0 * delta1))


def delta2_max_lipschitz(k1: float, k2: float, delta1: float = 0.0) -> float:
    """Supremum of δ₂ certified by the Moreno-Osorio condition for k₁, k₂, δ₁ (0 if none).

    The condition is 4δ₂²/k₁² + (6 + 8δ₁/k₁)δ₂ + 5δ₁k₁ + 4δ₁² − 2k₂(k₁ − 2δ₁)/k₁ < 0, a quadratic in δ₂.
    """
    if k1 <= 2.0 * delta1:
        return 0.0
    a = 4.0 / (k1 * k1)
    b = 6.0 + 8.0 * delta1 / k1
    c = 5.0 * delta1 * k1 + 4.0 * delta1 * delta1 - 2.0 * k2 * (k1 - 2.0 * delta1) / k1
    if c >= 0:
        return 0.0
    return -2.0 * c / (b + math.sqrt(b * b - 4.0 * a * c))


def lipschitz_exact_min_eig(k1: float, k2: float, delta1: float, delta2: float) -> float:
    """min over the box |r₁| ≤ δ₁, |r₂| ≤ δ₂ of λ_min(lyapunov_q): > 0 iff V of (35)-(36) decreases strictly.

    lyapunov_q is affine in (r₁, r₂), so its minimum eigenvalue (concave) is attained at a vertex.
    """
    return min(
        float(np.linalg.eigvalsh(lyapunov_q(k1, k2, a * delta1, b * delta2))[0]) for a in (-1, 1) for b in (-1, 1)
    )


def delta2_max_exact(k1: float, k2: float, delta1: float = 0.0) -> float:
    """Supremum of δ₂ with lipschitz_exact_min_eig > 0 (bisection; 0 if δ₁ alone already fails)."""
    if lipschitz_exact_min_eig(k1, k2, delta1, 0.0) <= 0:
        return 0.0
    lo, hi = 0.0, max(1.0, k2)
    while lipschitz_exact_min_eig(k1, k2, delta1, hi) > 0:
        lo, hi = hi, 2.0 * hi
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if lipschitz_exact_min_eig(k1, k2, delta1, mid) > 0:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-15 * hi:
            break
    return lo


def condition_lipschitz(k1: Gain, k2: Gain, delta1: Gain, delta2: Gain) -> Condition:
    """Moreno-Osorio condition per joint; margin = δ₂_max(k₁, k₂, δ₁) − δ₂ (positive iff it holds)."""
    k1v, k2v, d1v, d2v = _broadcast(
        positive("k1", k1),
        positive("k2", k2),
        positive("delta1", delta1, allow_zero=True),
        positive("delta2", delta2, allow_zero=True),
    )
    d2max = [delta2_max_lipschitz(a, b, d1) for a, b, d1 in zip(k1v, k2v, d1v)]
    # k₂_min grows with δ₂, so the condition holds ⟺ δ₂ < δ₂_max (δ₂_max = 0 when k₁ ≤ 2δ₁ or k₂ is too small)
    margin = [float(dm - d2) for dm, d2 in zip(d2max, d2v)]
    return Condition(
        id="lipschitz",
        equations=("(32)",),
        statement="k1 > 2δ1 and k2 > k1(5δ1k1 + 6δ2 + 4(δ1 + δ2/k1)²)/(2(k1 − 2δ1))  (Moreno & Osorio 2012)",
        margin=tuple(margin),
        margin_of="δ2_max(k1, k2, δ1) − δ2, the bound on |ρ̇2| still certified",
        details={
            "delta2_max": d2max,
            "k2_min": [k2_min_lipschitz(a, d1, d2) for a, d1, d2 in zip(k1v, d1v, d2v)],
            "exact_p36_min_eig": [lipschitz_exact_min_eig(a, b, d1, d2) for a, b, d1, d2 in zip(k1v, k2v, d1v, d2v)],
            "exact_p36_delta2_max": [delta2_max_exact(a, b, d1) for a, b, d1 in zip(k1v, k2v, d1v)],
        },
    )


# -------------------------------------------------------------------- design
K1_OPT_34 = 2.0 + math.sqrt(5.6)  # argmin over x = k1/δ > 2 of x(5x + 4)/(2(x − 2)): 5x² − 20x − 8 = 0


def recommend_34(delta: float, safety: float = 0.2) -> tuple[float, float]:
    """(k₁, k₂) for the bound δ of (33): the pair on the boundary of (34) for δ(1 + safety) with the smallest k₂.

    k₁ = x*·δ', k₂ = k2_min_34(k₁, δ'), δ' = (1 + safety)δ, x* = 2 + √5.6; so (34) holds for δ with
    δ_max(k₁, k₂) = δ'.
    """
    d = float(positive("delta", delta)[0])
    if not (math.isfinite(safety) and safety > 0):
        raise ValueError(f"safety must be > 0, got {safety!r}")
    dd = d * (1.0 + safety)
    k1 = K1_OPT_34 * dd
    return k1, k2_min_34(k1, dd)


def recommend_lipschitz(delta1: float, delta2: float, safety: float = 0.2) -> tuple[float, float]:
    """(k₁, k₂) minimising k₁ + k₂ on the boundary of the Moreno-Osorio condition for (1 + safety)(δ₁, δ₂)."""
    from scipy.optimize import minimize_scalar  # deferred: SciPy is slow to import

    d1 = float(positive("delta1", delta1, allow_zero=True)[0]) * (1.0 + safety)
    d2 = float(positive("delta2", delta2, allow_zero=True)[0]) * (1.0 + safety)
    if d1 == 0 and d2 == 0:
        raise ValueError("delta1 and delta2 must not both be 0")
    scale = max(d1, math.sqrt(d2), 1e-12)
    lo = math.log(max(2.0 * d1, 1e-3 * scale) * (1 + 1e-9))
    res = minimize_scalar(
        lambda lk: math.exp(lk) + k2_min_lipschitz(math.exp(lk), d1, d2),
        bounds=(lo, math.log(1e3 * scale)),
        method="bounded",
        options={"xatol": 1e-10},
    )
    k1 = math.exp(res.x)
    return k1, k2_min_lipschitz(k1, d1, d2)


# ------------------------------------------ implicit discretisation (I7)
def lipschitz_max_implicit(k2: float) -> float:
    """Largest L with |ḋ| ≤ L for which the implicit steady state of (I7) is invariant: 2k₂/3 (L ≤ it, inclusive).

    In the projection branch w_{k+1} = η_{k+1} − η_k = ∫ ḋ (Λ_k − Λ_{k−1}) dt with Λ_k the hat of height Ts
    on [t_{k−1}, t_{k+1}]; ∫|Λ_k − Λ_{k−1}| = 3Ts²/2, so sup|w| = (3/2)L Ts² ≤ θ = k₂Ts² ⟺ L ≤ 2k₂/3
    (docs/equations.md, Implicit discretisation). The printed 2L ≤ k₂ bounds |η_{k+1}| + |η_k| instead.
    """
    return 2.0 * k2 / 3.0


def condition_implicit_i7(k2: Gain, lipschitz: Gain, Ts: float | None = None) -> Condition:
    """(I7) per joint for discretisation = implicit: L ≤ 2k₂/3 with |ḋ| ≤ L (L is δ₂ with δ₁ = 0).

    Margin 2k₂/3 − L (rad/s³), non-strict: L = 2k₂/3 still keeps |w| ≤ θ, the projection branch (I2).
    With Ts the details give the steady-state bound |s| ≤ L·Ts² it certifies.
    """
    k2v, lv = _broadcast(positive("k2", k2), positive("delta2", lipschitz, allow_zero=True))
    sup = [lipschitz_max_implicit(b) for b in k2v]
    details: dict[str, object] = {"L_max": sup, "k2_over_2_printed": [b / 2.0 for b in k2v]}
    if Ts is not None:
        details["Ts"] = Ts
        details["s_bound_L_Ts2"] = [float(v) * Ts * Ts for v in lv]
    return Condition(
        id="I7",
        equations=("(32)", "(I1)-(I5)", "(I7)"),
        statement="discretisation = implicit, |ḋ| ≤ L = δ2: L ≤ 2·k2/3 keeps ŝ = 0 and |s| ≤ L·Ts² in steady state",
        margin=tuple(float(m - v) for m, v in zip(sup, lv)),
        margin_of="2k2/3 − δ2 (rad/s³), the bound on |ḋ| the implicit steady state still holds for",
        details=details,
        strict=False,
    )


# ------------------------------------------------------- actuator limits (S1)-(S4)
REFERENCE_SAMPLES = 2048  # per period of the reference; the largest sample is then refined by a bounded search


def _nominal_and_reference(model: str) -> tuple[Any, Any, float]:
    """The model's nominal (f, b⁻¹ of (1)), its default reference (ntsmc.registry.MODELS) and period (0: constant)."""
    spec = get_model(model)
    nominal = plant_kind(spec).nominal_model(model_params(spec))
    ref = SineReference(spec.offset, spec.amplitude, spec.omega, spec.phase)
    return nominal, ref, (2.0 * math.pi / spec.omega if spec.omega > 0 else 0.0)


def _reference_terms(nominal: Any, ref: Any, t: float) -> tuple[Array, Array, Array]:
    """At q_d(t): M₀(q̈_d − f) (the torque of (1) with d = 0), |M₀| and |M₀⁻¹| (entrywise)."""
    qd, qd_dot, qd_ddot = ref(t)
    M0 = np.atleast_2d(nominal.b_inv(qd, qd_dot, t))
    return M0 @ (qd_ddot - nominal.f(qd, qd_dot, t)), np.abs(M0), np.abs(nominal_inverse(M0))


@functools.lru_cache(maxsize=32)
def _reference_samples(model: str, samples: int) -> tuple[Array, Array, Array, Array]:
    """t_k, M₀(q̈_d − f), |M₀|, |M₀⁻¹| at `samples` instants of one period of the model's reference (cached)."""
    nominal, ref, period = _nominal_and_reference(model)
    ts = np.linspace(0.0, period, samples, endpoint=False) if period > 0 else np.zeros(1)
    terms = [_reference_terms(nominal, ref, float(t)) for t in ts]
    out = (ts, np.array([x[0] for x in terms]), np.array([x[1] for x in terms]), np.array([x[2] for x in terms]))
    for a in out:
        a.setflags(write=False)  # shared by every call: read-only
    return out


def reference_needs(
    model: str, dbar: ArrayLike | None = None, tau_max: ArrayLike | None = None, samples: int = REFERENCE_SAMPLES
) -> dict[str, Any]:
    """What tracking the model's default reference exactly needs of the actuator, per joint.

    On q = q_d the true plant needs τ* = M₀(q_d)(q̈_d − d) + h₀(q_d, q̇_d) (from (1) with f = −M₀⁻¹h₀,
    b = M₀⁻¹): `peak_torque_i` = max_t |M₀(q̈_d − f)|_i + Σ_j |M₀,ij| D̄_j bounds |τ*_i| for every |d_j| ≤ D̄_j
    and is attained by a d of that bound (d = 0 without dbar). With tau_max, `z_box_min_i` = min_t Z_i(q_d)
    of (S3). Maxima over one period: REFERENCE_SAMPLES samples, the largest refined by a bounded search.
    """
    from scipy.optimize import minimize_scalar  # deferred: SciPy is slow to import

    nominal, ref, period = _nominal_and_reference(model)
    n = ref.n
    dv = np.zeros(n) if dbar is None else np.broadcast_to(np.asarray(dbar, dtype=float), (n,))
    tm = None if tau_max is None else np.broadcast_to(np.asarray(tau_max, dtype=float), (n,))
    unbounded = tm is None or bool(np.any(np.isinf(tm)))  # (S3): Z_i = +inf as soon as one τmax_j is

    def at(t: float) -> tuple[Array, Array]:
        tau, absM, absMinv = _reference_terms(nominal, ref, t)
        return np.abs(tau) + absM @ dv, (np.full(n, math.inf) if unbounded else absMinv @ tm)

    ts, tau_s, absM_s, absMinv_s = _reference_samples(model, samples)
    need = np.abs(tau_s) + absM_s @ dv
    box = np.full((len(ts), n), math.inf) if unbounded else absMinv_s @ tm
    peak = need.max(axis=0)
    t_peak = ts[need.argmax(axis=0)]
    zmin = box.min(axis=0)
    if period > 0:
        dt = period / samples
        for i in range(n):
            j = int(need[:, i].argmax())
            res = minimize_scalar(
                lambda t, i=i: -at(float(t))[0][i],
                bounds=(ts[j] - dt, ts[j] + dt),
                method="bounded",
                options={"xatol": 1e-12 * period},
            )
            if -res.fun > peak[i]:
                peak[i], t_peak[i] = -res.fun, res.x
            if math.isfinite(zmin[i]):
                j = int(box[:, i].argmin())
                res = minimize_scalar(
                    lambda t, i=i: at(float(t))[1][i],
                    bounds=(ts[j] - dt, ts[j] + dt),
                    method="bounded",
                    options={"xatol": 1e-12 * period},
                )
                zmin[i] = min(zmin[i], res.fun)
    return {
        "model": model,
        "peak_torque": [float(x) for x in peak],
        "t_peak": [float(x) for x in t_peak],
        "z_box_min": [float(x) for x in zmin],
        "period": period,
    }


def condition_torque_limit(tau_max: Gain, model: str, dbar: Gain | None = None) -> Condition:
    """The torque exact tracking of the model's reference needs stays below τmax: margin τmax_i − peak_torque_i (N·m).

    Necessary for (S1) to let the loop track the reference under every |d| ≤ D̄ (d = 0 without dbar): on
    q = q_d the applied torque must be τ*, and (S1) gives at most τmax. It is G4's hypothesis |u| < τmax in the
    limit of convergence (u → τ*), not a sufficient condition for convergence: the reaching and sliding
    phases demand the extra M₀(β₁ε̇ + β₂A + k₁|s|^½ sign s − z − d), which only a run of the loop can bound.
    """
    n = _model_joints(model)
    tmv = _per_joint("tau_max", _limit("tau_max", tau_max), n, model)
    dv = None if dbar is None else _per_joint("dbar", positive("dbar", dbar, allow_zero=True), n, model)
    need = reference_needs(model, dv, tmv)
    margin = tuple(float(t - p) for t, p in zip(tmv, need["peak_torque"]))
    return Condition(
        id="torque-limit",
        equations=("(1)", "(47)", "(S1)"),
        statement="max over the reference of |M0(q̈d − d) + h0| < τmax for every |d| ≤ D̄  (the torque tracking "
        "needs; necessary, not sufficient)",
        margin=margin,
        margin_of="τmax_i − peak needed torque (N·m)",
        details={
            "model": model,
            "peak_torque": need["peak_torque"],
            "t_peak": need["t_peak"],
            "dbar": None if dv is None else [float(x) for x in dv],
            "unlimited_joints": [i for i in range(n) if math.isinf(tmv[i])],
        },
    )


def condition_z_box(
    tau_max: Gain, model: str, dbar: Gain, k2: Gain | None = None, Ts: float | None = None
) -> Condition:
    """anti_windup = conditioned: the box (S3) holds every z = −d the loop needs, D̄_i < min_t Z_i(q_d(t)).

    In steady state z of (32) (explicit) or δ̂ of (I5) (implicit) equals −d or d̄, and (S4) projects both onto
    [−Z, Z]: a d outside the box cannot be compensated. Margin min Z_i − D̄_i (rad/s²); necessary. The
    explicit z moves by k₂Ts per sample around −d, so with k2 and Ts the details give the margin left after it.
    """
    n = _model_joints(model)
    tmv = _per_joint("tau_max", _limit("tau_max", tau_max), n, model)
    dv = _per_joint("dbar", positive("dbar", dbar, allow_zero=True), n, model)
    need = reference_needs(model, None, tmv)
    margin = tuple(float(z - d) for z, d in zip(need["z_box_min"], dv))
    details: dict[str, object] = {"model": model, "z_box_min": need["z_box_min"], "dbar": [float(x) for x in dv]}
    if k2 is not None and Ts is not None:
        step = _per_joint("k2", positive("k2", k2), n, model) * Ts
        details["margin_after_k2_Ts"] = [float(m - st) for m, st in zip(margin, step)]
    return Condition(
        id="z-box",
        equations=("(32)", "(S3)", "(S4)"),
        statement="anti_windup = conditioned: D̄ < min over the reference of Z = |M0⁻¹|·τmax  (z can reach −d)",
        margin=margin,
        margin_of="min_t Z_i − D̄_i (rad/s²)",
        details={**details, "unlimited_joints": [i for i in range(n) if math.isinf(need["z_box_min"][i])]},
    )


def condition_torque_run(
    tau_max: Gain, model: str, gains: dict[str, object] | None = None, Ts: float | None = None
) -> Condition:
    """G4 on one scenario: the unlimited run of ST-NTSMC demands |u_i| < τmax_i at every sample.

    Margin τmax_i − max_k |u_i(t_k)| (N·m). It passes exactly when (S1) never clamps in this run. The details
    say whether the limited run then equals the unlimited one bit for bit (G3; with anti_windup = conditioned
    the box (S4) may still clip z or δ̂, then it differs) and give the tracking error of both. One scenario, not a
    proof for others. Not a pure function: it runs the scenario (ntsmc.scenarios.scenario_run_torque).
    """
    n = _model_joints(model)
    tmv = _per_joint("tau_max", _limit("tau_max", tau_max), n, model)
    runs = scenario_run_torque(model, dict(gains or {}), tmv, Ts)
    margin = tuple(float(t - p) for t, p in zip(tmv, runs["peak_torque_unlimited"]))
    return Condition(
        id="torque-run",
        equations=("(28)-(30)", "(S1)", "G4"),
        statement="the unlimited ST-NTSMC run of the model's default scenario demands max_k |u(t_k)| < τmax  "
        "((S1) never clamps in it)",
        margin=margin,
        margin_of="τmax_i − peak demanded torque of the run (N·m)",
        details={"model": model, **runs, "unlimited_joints": [i for i in range(n) if math.isinf(tmv[i])]},
    )


def _model_joints(model: str) -> int:
    return get_model(model).n


def _per_joint(name: str, arr: Array, n: int, model: str) -> Array:
    """arr broadcast to the n joints of `model`; ValueError when it has neither 1 nor n entries."""
    if arr.size not in (1, n):
        raise ValueError(f"{name} has {arr.size} values; give one or {n} (one per joint of the {model} model)")
    return np.full(n, arr[0]) if arr.size == 1 else arr


def _limit(name: str, value: ArrayLike) -> Array:
    """A per-joint actuator limit: values in (0, inf], +inf meaning no limit; ValueError naming it otherwise."""
    try:
        arr = np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number or a list of numbers, got {value!r}") from None
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name} must be a number or a 1-D list of numbers, got shape {arr.shape}")
    if np.any(np.isnan(arr) | (arr <= 0)):
        raise ValueError(f"{name} must be in (0, inf] (inf: no limit), got {arr.tolist()}")
    return arr


# ------------------------------------------------------------------ evaluate
GAIN_KEYS = CONDITION_KEYS  # registry keys: the gains the conditions involve, then the bounds, then Ts
CONDITION_IDS = ("theorem9-34", "theorem4", "theorem7", "lipschitz", "I7", "torque-limit", "z-box", "torque-run")
CONDITION_ALIASES = {
    "34": "theorem9-34",
    "theorem9": "theorem9-34",
    "(34)": "theorem9-34",
    "4": "theorem4",
    "7": "theorem7",
    "lipschitz": "lipschitz",
    "i7": "I7",
    "(i7)": "I7",
    "implicit": "I7",
    "torque": "torque-limit",
    "s1": "torque-limit",
    "zbox": "z-box",
    "s3": "z-box",
    "run": "torque-run",
    "g4": "torque-run",
}
_NEEDS = {
    "theorem9-34": "k1, k2 and delta",
    "theorem4": "alpha, beta1 and lambda",
    "theorem7": "eta and dbar",
    "lipschitz": "k1, k2 and delta1 or delta2",
    "I7": "k2, delta2 (the bound L on |ḋ|, with delta1 absent or 0) and discretisation = implicit",
    "torque-limit": "tau_max (finite on some joint) and the model (--model; the arm for 2 joints), dbar optional",
    "z-box": "tau_max (finite on every joint), dbar, anti_windup = conditioned (the default) and the model",
    "torque-run": "tau_max (finite on some joint), the model and --run (a simulation of its default scenario)",
}


def condition_id(name: str) -> str:
    """A condition id from its id or a short alias ('34', 'theorem4', 'i7', 'torque', …); ValueError listing them."""
    key = name.strip().lower()
    cid = CONDITION_ALIASES.get(key, key)
    if cid not in CONDITION_IDS:
        raise ValueError(
            f"unknown condition {name!r}; known: {', '.join(CONDITION_IDS)} (or 34, 4, 7, i7, torque, zbox)"
        )
    return cid


def _g(v: object) -> str:
    return str(_clean(v))


def _choice(p: dict[str, object], key: str) -> str:
    """The name of an actuator choice (anti_windup, discretisation), the registry default when absent."""
    prm = GAINS[key]
    value = p.get(key)
    code = prm.coerce(prm.default if value is None else value)
    return prm.choice_name(float(code))  # type: ignore[arg-type]


# The part of evaluate's record that one condition (or the torque pair) gives: the conditions it evaluated,
# and why each of its conditions that it could not evaluate was not (by condition id).
_Part = tuple[list[Condition], dict[str, str]]


def evaluate(
    params: dict[str, object],
    *,
    joints: int | None = None,
    require: Sequence[str] = (),
    model: str | None = None,
    run: bool = False,
) -> dict[str, object]:
    """Every condition that the given keys allow (ntsmc.registry.CONDITION_KEYS).

    Returns {"inputs", "conditions": [Condition.to_dict()...], "evaluated", "certificates",
    "passed"}: conditions need a perturbation bound (δ for (34), D̄ for Theorem 7, δ₁/δ₂
    for the Lipschitz condition, L = δ₂ for (I7)) except Theorem 4's and the torque limit's;
    certificates are the largest bounds the gains certify (no pass/fail). `passed` is true
    only when at least one condition was evaluated and every one passes. `joints`: per-joint
    values must have 1 or this many entries. `require`: condition ids (or aliases) that must
    be evaluated. `model`: the plant whose default reference and nominal model the torque
    conditions use (ntsmc.registry.MODELS; the arm when absent and joints is 2 or absent).
    `run`: also simulate ST-NTSMC on the model's default scenario for `torque-run` (native engine):
    the one condition that is not a pure function of the inputs (condition_torque_run).

    ValueError for an unknown key, a bad value, a per-joint list of the wrong length,
    a required condition the inputs cannot evaluate, no condition at all, or a
    non-finite margin (inputs at the edge of floating point, not a verdict).
    """
    p = dict(params)
    joints, model = _joints_and_model(p, joints, model)
    disc, aw = _choice(p, "discretisation"), _choice(p, "anti_windup")
    Ts = _sample_time(p)
    tau_max = _limit("tau_max", p["tau_max"]) if _given(p, "tau_max") else None
    limited = tau_max is not None and bool(np.any(np.isfinite(tau_max)))
    parts: list[_Part] = []
    with np.errstate(all="ignore"):  # inputs at the edge of double precision: refused below, not warned about
        parts += [_theorem9_part(p), _theorem4_part(p), _theorem7_part(p), _lipschitz_part(p)]
        d1 = positive("delta1", p["delta1"], allow_zero=True) if _given(p, "delta1") else np.zeros(1)
        parts.append(_implicit_part(p, disc, d1, Ts))
        parts.append(_actuator_part(p, tau_max, model, joints, aw, Ts))
        parts.append(_torque_run_part(p, tau_max, model, joints, run, Ts))
    conds = [c for part_conds, _ in parts for c in part_conds]
    why = {cid: text for _, part_why in parts for cid, text in part_why.items()}
    _check_finite(conds)
    evaluated = [c.id for c in conds]
    _check_required(require, evaluated, why)
    cert = _certificates(p, d1)
    _check_some(p, conds)
    inputs = {k: v for k, v in p.items() if v is not None}
    for key, name in (("discretisation", disc), ("anti_windup", aw)):
        if key in inputs:
            inputs[key] = name
    return {
        "inputs": _clean(inputs),
        "model": model,
        "conditions": [c.to_dict() for c in conds],
        "evaluated": evaluated,
        # why a condition of an actuator option that is on (implicit, a finite limit) was not evaluated
        "not_evaluated": {
            cid: why[cid]
            for cid, on in (
                ("I7", disc == "implicit"),
                ("torque-limit", limited),
                ("z-box", limited),
                ("torque-run", run),
            )
            if on and cid in why and cid not in evaluated
        },
        "certificates": _clean(cert),
        "passed": all(c.passes for c in conds),
    }


def _given(p: dict[str, object], *keys: str) -> bool:
    return all(p.get(k) is not None for k in keys)


def _joints_and_model(p: dict[str, object], joints: int | None, model: str | None) -> tuple[int | None, str | None]:
    """The joint count and the model of evaluate's inputs, after checking the keys and the per-joint sizes.

    The model sets the joint count (ValueError if `joints` contradicts it); without a model, 2 joints (or none
    given) mean the arm. Every value must have 1 or `joints` entries.
    """
    unknown = sorted(set(p) - set(GAIN_KEYS))
    if unknown:
        hint = " (λ is spelled lambda)" if "lam" in unknown else ""
        raise ValueError(f"unknown key(s) {', '.join(unknown)}{hint}; allowed: {', '.join(GAIN_KEYS)}")
    if model is not None:
        n_model = get_model(model).n
        if joints is not None and joints != n_model:
            raise ValueError(f"joints = {joints} contradicts model {model}, which has {n_model} joints")
        joints = n_model
    elif joints in (None, 2):
        model = "arm"
    if joints is not None:
        for k, v in p.items():
            size = len(v) if isinstance(v, (list, tuple, np.ndarray)) else 1
            if size not in (1, joints):
                raise ValueError(
                    f"{k} has {size} values; give one or {joints} (one per joint of the {joints}-joint model)"
                )
    return joints, model


def _sample_time(p: dict[str, object]) -> float | None:
    """Ts of the inputs (one number, s), None when not given."""
    if not _given(p, "Ts"):
        return None
    ts = positive("Ts", p["Ts"])
    if ts.size != 1:
        raise ValueError(f"Ts must be one number (s), got {ts.tolist()}")
    return float(ts[0])


def _theorem9_part(p: dict[str, object]) -> _Part:
    """Theorem 9's (34) for δ, with k1, k2 and delta."""
    return ([condition_34(p["k1"], p["k2"], p["delta"])] if _given(p, "k1", "k2", "delta") else []), {}


def _theorem4_part(p: dict[str, object]) -> _Part:
    """Theorem 4's 2αλ_min(β₁) > λ, with alpha, beta1 and lambda (the bound T_s too with beta2 and eps0)."""
    if not _given(p, "alpha", "beta1", "lambda"):
        return [], {}
    return [condition_theorem4(p["alpha"], p["beta1"], p["lambda"], p.get("beta2"), p.get("eps0"))], {}


def _theorem7_part(p: dict[str, object]) -> _Part:
    """Theorem 7's λ_min(η) > D̄, with eta and dbar."""
    return ([condition_theorem7(p["eta"], p["dbar"])] if _given(p, "eta", "dbar") else []), {}


def _lipschitz_part(p: dict[str, object]) -> _Part:
    """The Lipschitz route (Moreno & Osorio 2012), with k1, k2 and delta1 or delta2 (the other one 0)."""
    if not (_given(p, "k1", "k2") and (_given(p, "delta1") or _given(p, "delta2"))):
        return [], {}
    return [condition_lipschitz(p["k1"], p["k2"], p.get("delta1") or 0.0, p.get("delta2") or 0.0)], {}


def _implicit_part(p: dict[str, object], disc: str, d1: Array, Ts: float | None) -> _Part:
    """(I7) for the implicit discretisation, with k2 and delta2 (L) and delta1 absent or 0 (d1)."""
    if disc != "implicit":
        return [], {"I7": f"I7 holds for discretisation = implicit only (given: {disc})"}
    if not _given(p, "k2", "delta2"):
        return [], {"I7": "I7 needs k2 and delta2 (the bound L on |ḋ|) with discretisation = implicit"}
    if np.any(d1 > 0):
        return [], {"I7": "I7 needs delta1 = 0: (I7) bounds |ḋ| ≤ L = delta2 for the whole perturbation"}
    return [condition_implicit_i7(p["k2"], p["delta2"], Ts)], {}


def _why_no_torque(cid: str, tau_max: Array | None, model: str | None, joints: int | None) -> str:
    """Why the torque condition `cid` cannot be evaluated at all ('' when it can: a finite limit and a model)."""
    if tau_max is None or not bool(np.any(np.isfinite(tau_max))):
        given = "none" if tau_max is None else _g(tau_max.tolist())
        return f"{cid} needs tau_max finite on some joint (given: {given})"
    if model is None:
        return (
            f"the torque conditions need the model (--model) of the {joints}-joint plant: its reference and "
            "nominal model"
        )
    return ""


def _actuator_part(
    p: dict[str, object], tau_max: Array | None, model: str | None, joints: int | None, aw: str, Ts: float | None
) -> _Part:
    """The torque limit (the torque tracking the model's reference needs) and, for anti_windup = conditioned
    with dbar and tau_max finite on every joint, the z-box; pure functions of the inputs and the model."""
    why = {cid: _why_no_torque(cid, tau_max, model, joints) for cid in ("torque-limit", "z-box")}
    if why["torque-limit"] or tau_max is None or model is None:
        return [], why
    conds = [condition_torque_limit(tau_max, model, p.get("dbar"))]
    if aw != "conditioned":
        return conds, {"z-box": f"z-box is a condition of anti_windup = conditioned (given: {aw})"}
    if not _given(p, "dbar"):
        return conds, {"z-box": "z-box needs dbar, the bound on |d| that z must compensate"}
    if not np.all(np.isfinite(tau_max)):
        return conds, {"z-box": "z-box needs tau_max finite on every joint (the box (S3) is unbounded otherwise)"}
    return [*conds, condition_z_box(tau_max, model, p["dbar"], p.get("k2"), Ts)], {}


def _torque_run_part(
    p: dict[str, object], tau_max: Array | None, model: str | None, joints: int | None, run: bool, Ts: float | None
) -> _Part:
    """torque-run, the one condition that simulates (the model's default scenario, native engine, twice): only
    with `run`, a finite tau_max and the model."""
    why = _why_no_torque("torque-run", tau_max, model, joints)
    if why or tau_max is None or model is None:
        return [], {"torque-run": why}
    if not run:
        return [], {"torque-run": "torque-run simulates the model's scenario: give --run"}
    return [condition_torque_run(tau_max, model, p, Ts)], {}


def _check_finite(conds: Sequence[Condition]) -> None:
    """ValueError when a margin is not a finite number (+inf is one only on a joint without a limit)."""
    for c in conds:
        unlimited = set(c.details.get("unlimited_joints", ()))  # type: ignore[call-overload]
        if not all(math.isfinite(m) or (m == math.inf and i in unlimited) for i, m in enumerate(c.margin)):
            raise ValueError(
                f"condition {c.id}: the margin is not a finite number ({list(c.margin)}) for these "
                "inputs; they are beyond what double precision can decide"
            )


def _check_required(require: Sequence[str], evaluated: Sequence[str], why: dict[str, str]) -> None:
    """ValueError naming why each required condition (an id or an alias) was not evaluated."""
    missing = [cid for cid in (condition_id(r) for r in require) if cid not in evaluated]
    if missing:
        raise ValueError(
            "required condition(s) not evaluated: " + "; ".join(why.get(m, f"{m} needs {_NEEDS[m]}") for m in missing)
        )


def _check_some(p: dict[str, object], conds: Sequence[Condition]) -> None:
    """ValueError when no condition was evaluated, with what each one needs."""
    if not conds:
        got = ", ".join(sorted(p)) or "nothing"
        raise ValueError(
            f"no condition can be evaluated from {got}: "
            + "; ".join(f"{cid} needs {need}" for cid, need in _NEEDS.items())
            + " (a certificate alone certifies nothing)"
        )


def _certificates(p: dict[str, object], d1: Array) -> dict[str, object]:
    """The largest bounds the gains certify (no pass/fail): δ of (34), δ₂ of the Lipschitz route and of P (36)
    (for δ₁ = max d1), L of (I7), D̄ of Theorem 7."""
    cert: dict[str, object] = {}
    if _given(p, "k1", "k2"):
        k1v, k2v = _broadcast(positive("k1", p["k1"]), positive("k2", p["k2"]))
        d1max = float(d1.max())
        cert["delta_max_34"] = [delta_max_34(a, b) for a, b in zip(k1v, k2v)]
        cert["delta_max_exact_P36"] = [delta_max_p36(a, b) for a, b in zip(k1v, k2v)]
        cert["delta2_max_lipschitz"] = [delta2_max_lipschitz(a, b, d1max) for a, b in zip(k1v, k2v)]
        cert["delta2_max_exact_P36"] = [delta2_max_exact(a, b, d1max) for a, b in zip(k1v, k2v)]
    if _given(p, "k2"):
        # discretisation = implicit: the steady state |s| ≤ L Ts² holds for |ḋ| ≤ L ≤ 2k₂/3
        # (docs/equations.md, Implicit discretisation, (I7))
        cert["lipschitz_max_implicit_I7"] = [lipschitz_max_implicit(b) for b in positive("k2", p["k2"])]
    if _given(p, "eta"):
        cert["dbar_max_theorem7"] = float(positive("eta", p["eta"]).min())
    return cert


# ------------------------------------------------------------------ design
BOUNDARY_STEP = 1e-9  # relative step across a condition's boundary when verifying a supremum/infimum


def design(
    k1: float | None, k2: float | None, delta: float | None, delta1: float | None, delta2: float | None, safety: float
) -> dict[str, Any]:
    """The design answers the given arguments allow, each verified by this module's conditions.

    Smallest k₂ of (34) for k₁ and δ; largest δ (34) and δ₂ (Lipschitz route) that k₁, k₂
    certify; recommended (k₁, k₂) for δ or for δ₁, δ₂. Every answer is checked on both
    sides of its boundary (BOUNDARY_STEP) before it is returned.
    """
    if not (math.isfinite(safety) and safety > 0):
        raise ValueError(f"safety must be > 0, got {safety!r}")

    for key, v in (("k1", k1), ("k2", k2), ("delta", delta), ("delta1", delta1), ("delta2", delta2)):
        if v is not None:
            param(key).coerce(v, 1)  # NaN, inf or a value out of range: the registry's message, not a design
    items: list[dict[str, Any]] = []

    def add(what: str, value: str, note: str, verified: bool, **data: Any) -> None:
        items.append({"what": what, "value": value, "note": note, "verified": bool(verified), **data})

    if k1 is not None and delta is not None:
        inf = k2_min_34(k1, delta)
        if not math.isfinite(inf):
            raise ValueError(f"no k2 works for k1 = {k1:g}, delta = {delta:g}: (34) needs k1 > 2·delta = {2 * delta:g}")
        rec = inf * (1 + safety)
        ok = (
            condition_34(k1, rec, delta).passes
            and condition_34(k1, inf * (1 + BOUNDARY_STEP), delta).passes
            and not condition_34(k1, inf * (1 - BOUNDARY_STEP), delta).passes
        )
        add(
            "smallest k2 (34)",
            f"k2 > {inf:.6g}",
            f"recommended k2 = {rec:.6g} (safety {safety:g})",
            ok,
            k2_infimum=inf,
            k2_recommended=rec,
        )
    if k1 is not None and k2 is not None:
        sup = delta_max_34(k1, k2)
        ok = (
            condition_34(k1, k2, sup * (1 - BOUNDARY_STEP)).passes
            and not condition_34(k1, k2, sup * (1 + BOUNDARY_STEP)).passes
        )
        add(
            "largest δ (34)",
            f"δ < {sup:.6g}",
            f"(33) |d| ≤ δ|s|^½ certified for δ below this; exact for P of (36): δ < {delta_max_p36(k1, k2):.6g}",
            ok,
            delta_supremum=sup,
            delta_supremum_exact_P36=delta_max_p36(k1, k2),
        )
        d1 = delta1 or 0.0
        sup2 = delta2_max_lipschitz(k1, k2, d1)
        if sup2 > 0:
            ok2 = (
                condition_lipschitz(k1, k2, d1, sup2 * (1 - BOUNDARY_STEP)).passes
                and not condition_lipschitz(k1, k2, d1, sup2 * (1 + BOUNDARY_STEP)).passes
            )
            add(
                "largest δ2 (Lipschitz)",
                f"δ2 < {sup2:.6g}",
                f"|dρ2/dt| ≤ δ2 certified (δ1 = {d1:g}); exact for P of (36): δ2 < {delta2_max_exact(k1, k2, d1):.6g}",
                ok2,
                delta2_supremum=sup2,
            )
    if delta is not None and k1 is None and k2 is None:
        rk1, rk2 = recommend_34(delta, safety)
        c = condition_34(rk1, rk2, delta)
        add(
            "recommended (k1, k2) for δ",
            f"k1 = {rk1:.6g}, k2 = {rk2:.6g}",
            f"smallest k2 on (34) for δ(1 + {safety:g}); margin {c.worst_margin:.3g}",
            c.passes,
            k1=rk1,
            k2=rk2,
        )
    if (delta1 is not None or delta2 is not None) and k1 is None and k2 is None:
        rk1, rk2 = recommend_lipschitz(delta1 or 0.0, delta2 or 0.0, safety)
        c = condition_lipschitz(rk1, rk2, delta1 or 0.0, delta2 or 0.0)
        add(
            "recommended (k1, k2) for δ1, δ2",
            f"k1 = {rk1:.6g}, k2 = {rk2:.6g}",
            f"least k1 + k2 on the Moreno-Osorio boundary for (1 + {safety:g})·(δ1, δ2); margin {c.worst_margin:.3g}",
            c.passes,
            k1=rk1,
            k2=rk2,
        )
    if not items:
        raise ValueError(
            "give --k1 with --delta (smallest k2), --k1 with --k2 (largest δ), or --delta / --delta1, "
            "--delta2 alone (recommended gains)"
        )
    return {"items": items, "verified": all(i["verified"] for i in items)}
