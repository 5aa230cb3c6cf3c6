"""Closed-loop and equivalence properties, fuzzed by hypothesis.

Closed loop: from initial states in a box around the
reference, with gains the gain checker (ntsmc.gains) passes and perturbations
inside the bounds those gains are certified for, ST-NTSMC drives the tracking
error into a ball whose radius and entry time are derived below, without NaN,
and with the torque of the sliding phase under a limit derived from the arm's
inverse dynamics. The same check runs on the native engine (many examples),
the Python oracle and the FMU co-simulation (a few each: they are slower).

Equivalence: the Python laws, the C core and the controller FMU give
the same outputs for the same inputs, at fuzzed points that include ε = 0,
values below the guard, huge and tiny values; and the closed loops of the two
engines agree within a tolerance measured from the loop's own sensitivity to
rounding.

Known failures of the law (not of the code) are kept as explicit examples in
tests/regressions/ and marked there; see that module's docstring.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Callable

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from ntsmc import gains as gain_check
from ntsmc.plants import ArmParams, arm_terms, disturbance_49, friction_49
from ntsmc.references import SineReference
from ntsmc.result import SimulationResult
from ntsmc.scenarios import Scenario, paper_scenario, run

from fmi_driver import FMU, Instance

# ---------------------------------------------------------------- constants
TS = 1e-4  # s, the paper's sample time
T_HORIZON = 8.0  # s simulated; the derived bounds below must fall inside it
# |s| band that counts as "reached": the sampled super-twisting loop holds
# ‖s‖∞ ≈ 3e-7..7e-7 once sliding (measured over 200 fuzzed runs); 1e-5 is
# >10x above that and ~1e-6 of the initial |s| (≈ 10..50).
S_BAND = 1e-5
# Reaching is measured, not derived: the arm's d violates (33) (d ≠ 0 at s = 0)
# and during reaching |ḋ| reaches 20..100 > k2, so neither Theorem 9 nor the
# Moreno-Osorio bound applies before sliding. The phase is dominated by the
# wind-up of z while s keeps its sign (z must swing back to −d before s can stay
# small): measured 0.8..3.8 s over 200 runs in the box below. 5 s is the stated
# requirement, not a fit.
T_REACH_MAX = 5.0
# Split of β₁ in the ε-ball argument (see _check_st_closed_loop): a fraction
# THETA absorbs the residual s, the rest gives the decay rate.
THETA = 0.5
# Safety factor on the perturbation's Lipschitz bound δ₂ computed along the
# reference: in sliding the state is within ~1e-2 rad of the reference, where
# d and ḋ differ from their values on it by a few percent; 1.5 covers that.
DELTA2_SAFETY = 1.5
# Torque in the sliding phase relative to the torque the true arm needs to
# follow the reference exactly (its inverse dynamics): measured ≤ 1.17 over 200
# runs (the residual ε(t_r) ≤ 2e-2 rad and z ≈ −d); 1.5 is the stated limit.
SLIDING_TORQUE_MARGIN = 1.5

# The box of gains around Table 1 (β1 = 12, β2 = 10, α = 0.3, λ = 3, k1 = 9,
# k2 = 5) from which the gain checker's survivors are drawn.
BETA1 = (8.0, 16.0)
BETA2 = (5.0, 15.0)
ALPHA = (0.2, 0.35)
LAM = (2.0, 4.0)
K1 = (6.0, 14.0)
K2 = (4.0, 15.0)
PAYLOADS = (0.0, 0.125, 0.25, 0.375, 0.5)  # kg at the tip of link 2 unknown to the controller

TABLE_1 = {"beta1": 12.0, "beta2": 10.0, "alpha": 0.3, "lambda": 3.0, "k1": 9.0, "k2": 5.0}


def _slow_examples(divisor: int) -> int:
    """Examples for an expensive test: the active profile's max_examples / divisor (at least 1)."""
    return max(1, settings().max_examples // divisor)


# ------------------------------------------------------ perturbation bounds
@dataclass(frozen=True)
class SlidingBounds:
    """What the ST loop must reject near the reference, per joint.

    delta2: sup |ḋ| (the Lipschitz bound of the perturbation, Moreno-Osorio's δ₂);
    tau_ref: sup |τ| the true arm needs to follow the reference exactly.
    """

    delta2: tuple[float, float]
    tau_ref: tuple[float, float]


@lru_cache(maxsize=None)
def sliding_bounds(payload: float, friction: bool, disturbance: bool) -> SlidingBounds:
    """δ₂ and the inverse-dynamics torque along the reference (50) over [0, T_HORIZON].

    On the reference (q, q̇, q̈) = (q_d, q̇_d, q̈_d) the true arm needs
    τ_ref = M q̈_d + C + G − τ_d − F; the controller's nominal model then sees
    d = q̈_d − f₀ − b₀ τ_ref = q̈_d + M₀⁻¹(C₀ + G₀ − τ_ref), the d of (1) and (32).
    ḋ by central differences at h = 1e-3 s (d is smooth: error ~h²·d‴ ≈ 1e-6).
    """
    ref = SineReference()
    plant, nominal = ArmParams().with_payload(payload), ArmParams()
    h = 1e-3
    ts = np.arange(0.0, T_HORIZON + h / 2, h)
    d = np.empty((ts.size, 2))
    tau = np.empty((ts.size, 2))
    for k, t in enumerate(ts):
        q, v, a = ref(float(t))
        M, C, G = arm_terms(plant, q, v)
        F = friction_49(q, v) if friction else np.zeros(2)
        td = disturbance_49(float(t)) if disturbance else np.zeros(2)
        tau[k] = M @ a + C + G - td - F
        M0, C0, G0 = arm_terms(nominal, q, v)
        d[k] = a + np.linalg.solve(M0, C0 + G0 - tau[k])
    ddot = np.abs(np.gradient(d, h, axis=0)).max(axis=0)
    return SlidingBounds(tuple(map(float, ddot)), tuple(map(float, np.abs(tau).max(axis=0))))


# ------------------------------------------------------------ strategies
@dataclass(frozen=True)
class Case:
    """One fuzzed closed loop: start offset from the reference, plant variant, gains."""

    dq: tuple[float, float]
    dqdot: tuple[float, float]
    payload: float
    friction: bool
    disturbance: bool
    gains: dict[str, object]

    def scenario(self, T: float = T_HORIZON) -> Scenario:
        qd0, vd0, _ = SineReference()(0.0)
        return paper_scenario().with_(
            name="property",
            plant=ArmParams().with_payload(self.payload),
            friction=self.friction,
            disturbance=self.disturbance,
            q0=tuple(map(float, qd0 + np.array(self.dq))),
            qdot0=tuple(map(float, vd0 + np.array(self.dqdot))),
            T=T,
            Ts=TS,
        )


def _in(lo_hi: tuple[float, float]) -> st.SearchStrategy[float]:
    return st.floats(*lo_hi, allow_nan=False, allow_infinity=False)


# Offsets reach ±π in q and ±5 rad/s in q̇ (the required box); mixing in
# tiny magnitudes lets hypothesis probe the neighbourhood of ε = 0, where the
# first sample's torque grows like ‖ε(0)‖^(−2α) (see the exclusion in _admissible).
_offset_q = st.one_of(
    st.floats(-math.pi, math.pi),
    st.floats(-8.0, 0.0).map(lambda x: 10.0**x),
    st.floats(-8.0, 0.0).map(lambda x: -(10.0**x)),
)
_offset_v = st.floats(-5.0, 5.0)

cases = st.builds(
    Case,
    dq=st.tuples(_offset_q, _offset_q),
    dqdot=st.tuples(_offset_v, _offset_v),
    payload=st.sampled_from(PAYLOADS),
    friction=st.booleans(),
    disturbance=st.booleans(),
    gains=st.fixed_dictionaries(
        {
            "beta1": st.tuples(_in(BETA1), _in(BETA1)),
            "beta2": st.tuples(_in(BETA2), _in(BETA2)),
            "alpha": _in(ALPHA),
            "lambda": _in(LAM),
            "k1": _in(K1),
            "k2": _in(K2),
        }
    ),
)

PAPER_CASE = Case((0.3, -0.5), (0.0, 0.1 * math.pi), 0.0, True, True, dict(TABLE_1))  # (51): q(0) = (1.3, 0.3)


def _admissible(case: Case) -> SlidingBounds:
    """Keep the cases the theory covers (hypothesis.assume); return their perturbation bounds.

    * Theorem 4's condition 2αλmin(β₁) − λ > 0 (gain checker, condition_theorem4);
    * the exact Lyapunov condition of P (36) for a Lipschitz perturbation
      |ḋ| ≤ δ₂ (gain checker, lipschitz_exact_min_eig > 0) per joint, with δ₂
      of this plant variant along the reference times DELTA2_SAFETY;
    * ‖ε(0)‖ ≥ (Ts λmax(β₂))^(1/(2α)): below it the first sample's β₂A term,
      ~β₂‖ε‖^(−2α)‖ε̇‖, kicks q̇ by more than ε̇(0) itself within one sample, and
      the sampled law is no longer an approximation of the continuous one
      (tests/regressions: from ε(0) = 0, ε̇(0) = (5, 0) the loop is still 10 rad
      off after 5 s).
    """
    g = case.gains
    b1, b2 = np.asarray(g["beta1"]), np.asarray(g["beta2"])
    alpha, lam = float(g["alpha"]), float(g["lambda"])
    assume(gain_check.condition_theorem4(alpha, b1, lam).passes)
    bounds = sliding_bounds(case.payload, case.friction, case.disturbance)
    for d2 in bounds.delta2:
        assume(gain_check.lipschitz_exact_min_eig(float(g["k1"]), float(g["k2"]), 0.0, DELTA2_SAFETY * d2) > 0)
    assume(float(np.linalg.norm(case.dq)) >= (TS * float(b2.max())) ** (1.0 / (2.0 * alpha)))
    return bounds


# -------------------------------------------------------------- the check
def reaching_index(s: np.ndarray, band: float) -> int | None:
    """First k with ‖s_j‖∞ ≤ band for every j ≥ k; None if the last sample is outside the band."""
    outside = np.abs(s).max(axis=1) > band
    if outside[-1]:
        return None
    idx = np.flatnonzero(outside)
    return 0 if idx.size == 0 else int(idx[-1]) + 1


def check_st_closed_loop(res: SimulationResult, case: Case, bounds: SlidingBounds) -> dict[str, float]:
    """Assert the closed-loop property of ST-NTSMC on one trajectory; return the measured numbers.

    1. Every sample finite (no NaN, no overflow).
    2. Reaching: t_r = first sample after which ‖s‖∞ ≤ S_BAND for good; t_r ≤ T_REACH_MAX.
    3. Tracking (derived): with s̄ ≥ ‖s(t)‖₂ for t ≥ t_r, the definition (3) gives
           ε̇ = s − β₁ε − β₂ e^(−λt) r^(−α) ε,   r = εᵀε (guarded: r ≥ ε_g²),
       so V = ½εᵀε has V̇ ≤ ‖ε‖s̄ − λmin(β₁)‖ε‖² − λmin(β₂)e^(−λt) r^(1−α)
       (the β₂ term is ≥ 0 for diagonal β₂ > 0, guard or not). Outside the ball
       ‖ε‖ ≥ ρ = s̄/(θ λmin(β₁)) the first term is at most θλmin(β₁)‖ε‖², hence
           V̇ ≤ −2(1−θ)λmin(β₁) V − 2^(1−α) λmin(β₂) e^(−λt) V^(1−α),
       which is (9) of Theorem 4 with β₁ → (1−θ)β₁. Two valid bounds on the
       time from t_r to enter the ball follow:
         T_lin = ln(‖ε(t_r)‖/ρ)/((1−θ)λmin(β₁))        (drop the β₂ term), and
         T_4   = ln(1 + (c−λ)V^α(t_r)e^(λt_r)/b)/(c−λ)  (Theorem 4 corrected,
                 integrated from t_r: c = 2α(1−θ)λmin(β₁), b = 2^(1−α)αλmin(β₂);
                 gains.theorem4_time_bound with t0 = t_r).
       The ball is invariant (V̇ < 0 on its boundary). So ‖ε(t)‖ ≤ ρ for
       t ≥ t_r + min(T_lin, T_4). s̄ is measured on the samples; between samples
       s moves by at most about one sample difference, so
       s̄ = max‖s_k‖₂ + max‖s_{k+1} − s_k‖₂ over k ≥ k_r.
    4. Sliding torque: |τ_k| ≤ SLIDING_TORQUE_MARGIN · τ_ref per joint for k ≥ k_r.
    """
    for name in ("q", "qdot", "s", "tau", "z"):
        assert np.isfinite(getattr(res, name)).all(), f"non-finite {name} in the closed loop"
    kr = reaching_index(res.s, S_BAND)
    assert kr is not None, f"‖s‖∞ = {np.abs(res.s[-1]).max():.3g} > {S_BAND:g} at the end of {T_HORIZON:g} s"
    t_r = float(res.t[kr])
    assert t_r <= T_REACH_MAX, f"reaching took {t_r:.3f} s > {T_REACH_MAX:g} s"

    g = case.gains
    b1 = float(np.min(g["beta1"]))
    s_tail = res.s[kr:]
    s_bar = float(np.linalg.norm(s_tail, axis=1).max())
    if len(s_tail) > 1:
        s_bar += float(np.linalg.norm(np.diff(s_tail, axis=0), axis=1).max())
    rho = s_bar / (THETA * b1)
    e_r = res.e[kr]
    e_r_norm = float(np.linalg.norm(e_r))
    T_lin = math.log(e_r_norm / rho) / ((1.0 - THETA) * b1) if e_r_norm > rho else 0.0
    T_4 = gain_check.theorem4_time_bound(
        e_r, float(g["alpha"]), (1.0 - THETA) * np.asarray(g["beta1"]), g["beta2"], float(g["lambda"]), t0=t_r
    )
    t_e = t_r + min(T_lin, T_4)
    assert t_e <= res.t[-1] - 1.0, f"the derived bound t_r + T = {t_e:.3f} s leaves < 1 s of the horizon to check"
    k_e = int(math.ceil(t_e / TS - 1e-9))
    e_tail = np.linalg.norm(res.e[k_e:], axis=1)
    assert e_tail.max() <= rho, (
        f"‖ε‖ = {e_tail.max():.3g} > ρ = {rho:.3g} rad after t = {t_e:.3f} s "
        f"(t_r = {t_r:.3f} s, T_lin = {T_lin:.3f} s, T_4 = {T_4:.3f} s)"
    )

    tau_lim = SLIDING_TORQUE_MARGIN * np.asarray(bounds.tau_ref)
    tau_tail = np.abs(res.tau[kr:]).max(axis=0)
    assert np.all(tau_tail <= tau_lim), f"sliding-phase torque {tau_tail} > limit {tau_lim} N·m"
    return dict(t_r=t_r, T_lin=T_lin, T_4=T_4, rho=rho, e_max=float(e_tail.max()), tau_sliding=float(tau_tail.max()))


# ----------------------------------------------------------- closed loop
@given(case=cases)
@example(case=PAPER_CASE)
def test_st_ntsmc_closed_loop_native(case: Case) -> None:
    """The property on the C core's closed loop (ntsmc.native), many fuzzed cases."""
    bounds = _admissible(case)
    res = run(case.scenario(), "st-ntsmc", case.gains, engine="native")
    check_st_closed_loop(res, case, bounds)


@settings(max_examples=_slow_examples(40))
@given(case=cases)
def test_st_ntsmc_closed_loop_python(case: Case) -> None:
    """The same property on the pure-Python oracle (≈1 s of wall time per simulated second), on fuzzed cases
    only: the paper's case runs on the C core and both FMUs above and below, and test_native's oracle loops."""
    bounds = _admissible(case)
    res = run(case.scenario(), "st-ntsmc", case.gains, engine="python")
    check_st_closed_loop(res, case, bounds)


@pytest.mark.parametrize("fmi", [2, 3])
@settings(max_examples=_slow_examples(4))
@given(case=cases)
@example(case=PAPER_CASE)
def test_st_ntsmc_closed_loop_fmu(fmi: int, case: Case) -> None:
    """The property on the co-simulation of the controller FMU and the plant FMU (ntsmc.fmu.cosimulate)."""
    from ntsmc.fmu import cosimulate

    bounds = _admissible(case)
    res = cosimulate("st-ntsmc", fmi, case.scenario(), case.gains)
    check_st_closed_loop(res, case, bounds)


# ------------------------------------------------------------ equivalence
# Python (ntsmc.laws) against the C core (ntsmc.native) and the controller FMU
# at one point: the same formulas, evaluated in the same order, so they differ
# by at most a few roundings of each summand. Relative to the largest summand
# of the law (times ‖M₀‖), 1e-12 is ~5000 ulps: room for the cancellation of a
# few terms, and still far below any wrong term (a missing or extra summand is
# at least ~1e-3 of the scale at these points).
POINTWISE_REL = 1e-12
REFERENCE_REL = 1e-14  # sin/cos of the reference: a few ulps of O(1) values


def _mag(lo: float, hi: float) -> st.SearchStrategy[float]:
    """10**x for x uniform in [lo, hi], with either sign."""
    return st.tuples(st.floats(lo, hi), st.booleans()).map(lambda p: (-1.0 if p[1] else 1.0) * 10.0 ** p[0])


def _pos(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(lo, hi).map(lambda x: 10.0**x)


# an error component: exactly 0, subnormal/tiny, around the guard 1e-9, ordinary, huge
_err = st.one_of(st.just(0.0), _mag(-320, -200), _mag(-12, -7), _mag(-6, 1), _mag(2, 6))
_rate = st.one_of(st.just(0.0), _mag(-320, -200), _mag(-8, 1), _mag(2, 6))

_surface_gains = st.fixed_dictionaries(
    {
        "beta1": st.tuples(_pos(-3, 3), _pos(-3, 3)),
        "beta2": st.tuples(_pos(-3, 3), _pos(-3, 3)),
        "alpha": st.one_of(st.floats(1e-3, 1 - 1e-3), st.sampled_from([1e-9, 0.25, 0.5, 1 - 1e-9])),
        "lambda": _pos(-3, 2),
        "eps_guard": _pos(-12, -1),
    }
)


def _law_gains(law: str) -> st.SearchStrategy[dict[str, object]]:
    if law == "c-tsmc":
        return st.fixed_dictionaries(
            {
                "beta": st.tuples(_pos(-2, 2), _pos(-2, 2)),
                "eta1": st.tuples(_pos(-2, 3), _pos(-2, 3)),
                "eta2": st.tuples(_pos(-2, 3), _pos(-2, 3)),
                "gamma": st.floats(1 + 1e-6, 2 - 1e-6),
                "phi": st.floats(1e-6, 1 - 1e-6),
            }
        )
    extra = (
        {"k1": _pos(-3, 3), "k2": _pos(-3, 3)}
        if law == "st-ntsmc"
        else {"eta": st.tuples(_pos(-3, 3), _pos(-3, 3)), "boundary_layer": _pos(-4, 1)}
    )
    return st.tuples(_surface_gains, st.fixed_dictionaries(extra)).map(lambda p: {**p[0], **p[1]})


@dataclass(frozen=True)
class Point:
    """One evaluation of a law: time, nominal arm, reference, state around it, z."""

    law: str
    gains: dict[str, object]
    t: float
    arm: ArmParams
    reference: SineReference | None  # None: the reference values below are given directly
    qd: tuple[float, float, float, float, float, float]  # q_d, q̇_d, q̈_d (used when reference is None)
    eps: tuple[float, float]
    deps: tuple[float, float]
    z: tuple[float, float]


_refs = st.builds(
    SineReference,
    offset=st.tuples(st.one_of(st.just(0.0), st.floats(-3, 3)), st.one_of(st.just(0.0), st.floats(-3, 3))),
    amplitude=st.tuples(st.floats(0, 2), st.floats(0, 2)),
    omega=st.one_of(st.just(0.0), st.floats(0, 10)),
    phase=st.tuples(st.floats(-math.pi, math.pi), st.floats(-math.pi, math.pi)),
)

points = st.sampled_from(("st-ntsmc", "ntsmc-sign", "ntsmc-sat", "ntsmc-smooth", "c-tsmc")).flatmap(
    lambda law: st.builds(
        Point,
        law=st.just(law),
        gains=_law_gains(law),
        t=st.one_of(st.just(0.0), st.floats(0, 100)),
        arm=st.builds(ArmParams, _pos(-1, 1), _pos(-1, 1), _pos(-1, 1), _pos(-1, 1), st.floats(0, 20)),
        reference=st.one_of(st.none(), _refs),
        qd=st.tuples(*([st.one_of(st.just(0.0), st.floats(-5, 5))] * 6)),
        eps=st.tuples(_err, _err),
        deps=st.tuples(_rate, _rate),
        z=st.tuples(
            st.one_of(st.just(0.0), st.floats(-10, 10), _mag(2, 4)), st.one_of(st.just(0.0), st.floats(-10, 10))
        ),
    )
)


def _reference_values(p: Point) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q_d, q̇_d, q̈_d at p.t: given directly, or the C core's value of the sine (compared with Python separately)."""
    if p.reference is None:
        return np.array(p.qd[0:2]), np.array(p.qd[2:4]), np.array(p.qd[4:6])
    from ntsmc import native

    c = native.reference_eval(p.reference, p.t)
    for x, y in zip(c, p.reference(p.t)):
        np.testing.assert_allclose(x, y, rtol=REFERENCE_REL, atol=REFERENCE_REL)
    return c


def _python_law(p: Point, q: np.ndarray, qdot: np.ndarray, qd: np.ndarray, vd: np.ndarray, ad: np.ndarray):
    """(u, s, rounding scale of u, rounding scale of s) of the Python oracle at the point."""
    from ntsmc.laws import make_law
    from ntsmc.plants import TwoLinkArm

    model = TwoLinkArm(p.arm)
    law = make_law(p.law, model, **p.gains)
    z = np.array(p.z)
    with np.errstate(all="ignore"):
        u, s = law.control(p.t, q, qdot, qd, vd, ad, z)
    M, C, G = model.terms(q, qdot)
    e, de = q - qd, qdot - vd
    f_scale = np.abs(np.linalg.solve(M, C + G)) + np.abs(np.linalg.inv(M)) @ np.abs(C + G)
    if p.law == "c-tsmc":
        g = law
        u_terms = (
            f_scale
            + np.abs(ad)
            + np.abs(de) ** (2 - g.gamma) / (g.beta * g.gamma)
            + g.eta1 * np.abs(s)
            + g.eta2 * np.abs(s) ** g.phi
        )
        s_scale = np.abs(e) + g.beta * np.abs(de) ** g.gamma
        s_switch = np.zeros(2)
    else:
        from ntsmc.laws import surface_A

        sp = law.surface_params
        A = surface_A(p.t, e, de, sp)
        r = max(float(e @ e), sp.eps_guard**2)
        term = sp.beta2 * math.exp(-sp.lam * p.t) * r ** (-sp.alpha) * np.abs(e)
        s_scale = np.abs(de) + sp.beta1 * np.abs(e) + term
        # |A| summands: λr^(−α)|ε|, 2α r^(−α−1)|εᵀε̇||ε|, r^(−α)|ε̇|, all times e^(−λt)
        A_scale = (
            math.exp(-sp.lam * p.t)
            * r ** (-sp.alpha)
            * (sp.lam * np.abs(e) + np.abs(de) + 2 * sp.alpha * float(np.abs(e) @ np.abs(de)) / r * np.abs(e))
        )
        assert np.all(np.abs(A) <= A_scale * (1 + 1e-9) + 1e-300)
        if p.law == "st-ntsmc":
            sw = law.k1 * np.sqrt(np.abs(s)) + np.abs(z)
            s_switch = 2 * law.k1 * np.sqrt(POINTWISE_REL * s_scale)
        else:
            eta = law.eta
            sw = eta * (np.abs(s) / law.boundary_layer if p.law != "ntsmc-sign" else 1.0)
            s_switch = 2 * eta * (1.0 if p.law == "ntsmc-sign" else POINTWISE_REL * s_scale / law.boundary_layer)
        u_terms = f_scale + np.abs(ad) + sp.beta1 * np.abs(de) + sp.beta2 * A_scale + sw
    m = float(np.abs(M).max())
    u_tol = POINTWISE_REL * m * float(u_terms.max())
    # a sign(s) (or √|s|, or sat) that rounding may flip where |s| is below its own rounding
    flip = np.abs(s) <= POINTWISE_REL * s_scale
    u_tol_vec = u_tol + m * np.where(flip, s_switch, 0.0).max()
    return u, s, u_tol_vec, POINTWISE_REL * float(s_scale.max()), (M, C + G)


def _native_outputs(p: Point, q, qdot, qd, vd, ad, M, h):
    from ntsmc import native

    return native.control(p.law, p.gains, p.t, q, qdot, qd, vd, ad, M, h, p.z)


def _fmu_start(p: Point) -> dict[str, object]:
    """The controller FMU's parameters and start values for the point (internal or external reference)."""
    from ntsmc.fmu import gain_start_values

    start: dict[str, object] = {**gain_start_values(p.law, p.gains), "use_external_reference": p.reference is None}
    if p.reference is not None:
        for i in range(2):
            start[f"offset[{i + 1}]"] = float(p.reference.offset[i])
            start[f"amplitude[{i + 1}]"] = float(p.reference.amplitude[i])
            start[f"phase[{i + 1}]"] = float(p.reference.phase[i])
        start["omega"] = float(p.reference.omega)
    for name in ("m1", "m2", "l1", "l2", "g"):
        start[name] = float(getattr(p.arm, name))
    start["z[1]"], start["z[2]"] = map(float, p.z)
    return start


class _ControllerFMU:
    """One reusable controller instance per FMI version: reset, parameters, initialize, step to t, inputs, outputs."""

    def __init__(self, fmu: FMU) -> None:
        self.fmi = fmu.fmi
        self.inst = Instance(fmu, name="equivalence")
        assert self.inst.c, self.inst.messages

    def evaluate(self, p: Point, q, qdot, qd, vd, ad, use_external_model: bool, M, h):
        inst = self.inst
        assert inst.reset() == 0
        start = _fmu_start(p)
        start["use_external_model"] = use_external_model
        for name, value in start.items():
            assert inst.set([name], [value]) == 0, f"{name} = {value}: {inst.errors()[-2:]}"
        assert inst.enter_init(0.0) == 0 and inst.exit_init() == 0, inst.errors()[-2:]  # FMI 2.0: after setup
        if p.t > 0:
            # to t by one step from the start (the surface's t counts from the start time), with
            # inputs that make ε = ε̇ = 0 at 0: s = 0 there, so the step leaves z at its start value
            if p.reference is not None:
                from ntsmc import native

                x0, v0, _ = native.reference_eval(p.reference, 0.0)
                assert inst.set(["q[1]", "q[2]", "qdot[1]", "qdot[2]"], [*map(float, x0), *map(float, v0)]) == 0
            assert inst.do_step(0.0, p.t) == 0, inst.errors()[-2:]
        inputs = {
            "q[1]": q[0],
            "q[2]": q[1],
            "qdot[1]": qdot[0],
            "qdot[2]": qdot[1],
            "q_d[1]": qd[0],
            "q_d[2]": qd[1],
            "qdot_d[1]": vd[0],
            "qdot_d[2]": vd[1],
            "qddot_d[1]": ad[0],
            "qddot_d[2]": ad[1],
            "M0[1,1]": M[0, 0],
            "M0[1,2]": M[0, 1],
            "M0[2,1]": M[1, 0],
            "M0[2,2]": M[1, 1],
            "h0[1]": h[0],
            "h0[2]": h[1],
        }
        names = list(inputs)
        assert inst.set(names, [float(inputs[n]) for n in names]) == 0
        outs = ["tau[1]", "tau[2]", "s[1]", "s[2]", "e[1]", "e[2]", "edot[1]", "edot[2]", "z[1]", "z[2]"]
        status, vals = inst.get(outs)
        assert status == 0, inst.errors()[-2:]
        return np.array(vals[0:2]), np.array(vals[2:4]), np.array(vals[4:6]), np.array(vals[6:8]), np.array(vals[8:10])

    def close(self) -> None:
        self.inst.free()


@pytest.fixture(scope="module")
def controller_fmus(unzipped_fmu: Callable[[str, int], FMU]):
    fmus = {v: _ControllerFMU(unzipped_fmu("controller", v)) for v in (2, 3)}
    yield fmus
    for f in fmus.values():
        f.close()


@given(p=points, use_external_model=st.booleans())
@example(
    p=Point(
        "st-ntsmc", dict(TABLE_1), 0.0, ArmParams(), SineReference(), (0.0,) * 6, (0.0, 0.0), (0.3, -0.7), (0.0, 0.0)
    ),
    use_external_model=False,
)  # ε = 0: the guard
@example(
    p=Point(
        "ntsmc-sign",
        {"beta1": 12.0, "beta2": 10.0, "alpha": 0.3, "lambda": 3.0},
        0.0,
        ArmParams(),
        None,
        (0.0,) * 6,
        (1e-300, -1e-300),
        (0.0, 0.0),
        (0.0, 0.0),
    ),
    use_external_model=True,
)  # subnormal ε, s ≈ 0
def test_laws_agree_pointwise(controller_fmus, p: Point, use_external_model: bool) -> None:
    """Python oracle = C core = controller FMU (FMI 2 and 3) at fuzzed points, within POINTWISE_REL of the law's scale.

    The FMU gets the nominal M₀, h₀ = C₀ + G₀ either from its built-in arm or
    through its inputs (use_external_model), and the reference either as the
    internal sine or through its inputs; e and ė must be the plain differences.
    """
    qd, vd, ad = _reference_values(p)
    q, qdot = qd + np.array(p.eps), vd + np.array(p.deps)
    u_py, s_py, u_tol, s_tol, (M, h) = _python_law(p, q, qdot, qd, vd, ad)
    assume(np.all(np.isfinite(u_py)) and np.all(np.isfinite(s_py)))
    u_c, s_c = _native_outputs(p, q, qdot, qd, vd, ad, M, h)
    np.testing.assert_allclose(s_c, s_py, rtol=0, atol=s_tol, err_msg="C core s")
    np.testing.assert_allclose(u_c, u_py, rtol=0, atol=u_tol, err_msg="C core u")
    for fmi, fmu in controller_fmus.items():
        tau, s, e, edot, z = fmu.evaluate(p, q, qdot, qd, vd, ad, use_external_model, M, h)
        np.testing.assert_allclose(s, s_py, rtol=0, atol=s_tol, err_msg=f"FMI {fmi} s")
        np.testing.assert_allclose(tau, u_py, rtol=0, atol=u_tol, err_msg=f"FMI {fmi} tau")
        np.testing.assert_array_equal(e, q - qd, err_msg=f"FMI {fmi} e")
        np.testing.assert_array_equal(edot, qdot - vd, err_msg=f"FMI {fmi} edot")
        np.testing.assert_array_equal(z, np.array(p.z), err_msg=f"FMI {fmi} z (its start value)")


# ------------------------------------------------ trajectory-level equivalence
# The sampled sliding-mode loops are sensitive to rounding: in a period-2 torque
# oscillation episode a 1-ulp difference grows to ~1e-7 rad (measured: a 1-ulp
# change of q(0) changes q by up to 2.5e-5 rad over 10 s for ntsmc-sign and by
# 5e-7 rad within 0.5 s for c-tsmc; most runs stay at 1e-16). So two loops that
# agree at every step to a few ulps cannot be held to a fixed tolerance; each
# comparison measures the loop's own sensitivity on the same case and allows
# TRAJ_FACTOR times it, or TRAJ_FLOOR_ULPS ulps of the state where the
# perturbation happened not to grow.
TRAJ_FACTOR = 10.0  # a few ulps per step instead of one
TRAJ_FLOOR_ULPS = 1000.0
T_SHORT = 0.3  # s: the Python oracle runs ~1 s per simulated second, and it runs twice here
LAWS = ("st-ntsmc", "ntsmc-sign", "ntsmc-sat", "ntsmc-smooth", "c-tsmc")

starts = st.tuples(
    st.tuples(st.floats(-math.pi, math.pi), st.floats(-math.pi, math.pi)),
    st.tuples(st.floats(-5.0, 5.0), st.floats(-5.0, 5.0)),
)


class _OneUlpNoise:
    """A law whose torque is moved by one ulp, in a seeded random direction, at every sample."""

    def __init__(self, law, seed: int) -> None:
        self.law, self.name, self.model = law, law.name, law.model
        self.rng = np.random.default_rng(seed)

    def control(self, t, x1, x2, xd, xd_dot, xd_ddot, z):
        u, s = self.law.control(t, x1, x2, xd, xd_dot, xd_ddot, z)
        return np.nextafter(u, np.where(self.rng.random(u.shape) < 0.5, -np.inf, np.inf)), s

    def z_update(self, Ts, s, z):
        return self.law.z_update(Ts, s, z)


def _tolerance(reference: np.ndarray, perturbed: list[np.ndarray]) -> float:
    sens = max(float(np.abs(p - reference).max()) for p in perturbed)
    floor = TRAJ_FLOOR_ULPS * float(np.spacing(np.abs(reference).max()))
    return max(floor, TRAJ_FACTOR * sens)


@settings(max_examples=_slow_examples(8))
@given(law=st.sampled_from(LAWS), start=starts)
@example(law="st-ntsmc", start=((0.3, -0.5), (0.0, 0.1 * math.pi)))
def test_python_and_native_loops_agree(law: str, start) -> None:
    """The Python oracle's loop and the C core's loop, from the same start, agree within the loop's rounding
    sensitivity.

    Sensitivity: the Python loop with every torque moved by one ulp (seeded
    random direction), the closest model of "the same law rounded differently".
    """
    from ntsmc.laws import make_law
    from ntsmc.plants import ArmPlant, TwoLinkArm
    from ntsmc.simulate import simulate

    from conftest import SEED

    case = Case(start[0], start[1], 0.0, True, True, {})
    sc = case.scenario(T=T_SHORT)
    py = run(sc, law, {}, engine="python")
    nat = run(sc, law, {}, engine="native")
    noisy = simulate(
        _OneUlpNoise(make_law(law, TwoLinkArm(sc.nominal)), SEED),
        ArmPlant(sc.plant, True, True),
        sc.reference,
        sc.q0,
        sc.qdot0,
        T=sc.T,
        Ts=sc.Ts,
    )
    tol = _tolerance(py.q, [noisy.q])
    dq = float(np.abs(nat.q - py.q).max())
    assert dq <= tol, (
        f"{law}: max |Δq| = {dq:.3g} rad > {tol:.3g} (1-ulp sensitivity {float(np.abs(noisy.q - py.q).max()):.3g})"
    )
    np.testing.assert_array_equal(nat.t, py.t)


@pytest.mark.parametrize("fmi", [2, 3])
@settings(max_examples=_slow_examples(4))
@given(law=st.sampled_from(LAWS), start=starts)
def test_fmu_and_native_loops_agree(fmi: int, law: str, start) -> None:
    """The FMU co-simulation and the C core's loop agree over the full horizon within the loop's sensitivity.

    Sensitivity: the native loop from q(0), q̇(0) moved by one ulp in each of
    the four components (up and down), the largest deviation of the eight.
    """
    from ntsmc.fmu import cosimulate

    case = Case(start[0], start[1], 0.0, True, True, {})
    sc = case.scenario(T=T_HORIZON)
    nat = run(sc, law, {}, engine="native")
    fmu = cosimulate(law, fmi, sc)
    perturbed = []
    for field_ in ("q0", "qdot0"):
        for i in range(2):
            for direction in (-np.inf, np.inf):
                x = list(getattr(sc, field_))
                x[i] = float(np.nextafter(x[i], direction))
                perturbed.append(run(sc.with_(**{field_: tuple(x)}), law, {}, engine="native").q)
    tol = _tolerance(nat.q, perturbed)
    dq = float(np.abs(fmu.q - nat.q).max())
    assert dq <= tol, f"{law}, FMI {fmi}: max |Δq| = {dq:.3g} rad > {tol:.3g}"
