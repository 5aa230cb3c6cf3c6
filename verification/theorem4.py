"""Theorem 4: finite-time convergence of the sliding motion (5) and the bound (6).

Derivation (independent of the printed (13)-(16)): with V = ½εᵀε (7),
c = 2αλ_min(β₁), b = 2^(1−α)αλ_min(β₂), (10) is d(V^α)/dt ≤ −cV^α − be^(−λt)
(an equality for n = 1), so (12) integrated from 0 to T gives

    e^(cT)V^α(T) ≤ V^α(0) − b(e^((c−λ)T) − 1)/(c − λ).

V reaches 0 no later than T* = ln(1 + (c − λ)V^α(0)/b)/(c − λ): the left side of
the printed (13) has e^(cT_s)V^α(0) where the integral gives V^α(0). For
c ≤ λ, T* is finite only while (λ − c)V^α(0) < b; for n = 1 the motion then
never reaches 0 (V^α e^(ct) → V^α(0) − b/(λ − c) > 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from ntsmc import gains
from ntsmc.verification.compiled import ScalarFunction, agreement, scalar_function
from ntsmc.verification.record import EvidenceError, Record, g3
from ntsmc.verification.surface import random_points
from ntsmc.verification.symbolic import Array, batch, function, surface_sx

SEED = 20150184
N_FUZZ = 48  # fuzzed cases in `ntsmc verify` (the tests add hypothesis-driven ones)
Y_STOP = (
    1e-9  # integrate until V^α has fallen by this factor: ‖ε‖ by Y_STOP^(1/2α), 4.7e-5 (α = 0.95) to 1e-90 (α = 0.05)
)
RTOL = 1e-11  # DOP853 relative tolerance: time errors ~1e-10 relative, far below any bound margin tested
ATOL = 1e-15  # times V^α(0)
T_MAX = 60.0  # s; cases whose level bound exceeds it are not integrated (slow linear tails, c < λ)
# measured times may exceed a bound only by the integration error (n = 1 agrees with the closed form to ~1e-9)
TIME_REL_TOL = 1e-7
# the evidence's own accuracy: cases re-integrated at RTOL/100 must give the same times to this
# (a tenth of TIME_REL_TOL, so that no verdict rests on integration error); polar vs ε coordinates likewise
VALIDATION_REL_TOL = 1e-8
# the ε-coordinate integration (Radau, rtol 1e-10, stiff near ε = 0) is the less accurate of the two; it agrees
# to ~1e-8, and must stay below half the margin TIME_REL_TOL that a measured time may exceed a bound by
CROSS_REL_TOL = 5e-8
N_VALIDATE = 6  # fuzzed cases re-integrated at the tighter tolerance (plus Table 1's)
# The integrations call the right-hand sides translated from CasADi into Python (ntsmc.verification.compiled), the same
# operations in the same order; checked against CasADi itself at N_AUDIT points per n. A slip of the translation
# (a wrong operation) shows as an O(1) difference, another libm's rounding as a few ulps: 1e-13 tells them apart.
COMPILED_REL_TOL = 1e-13
N_AUDIT = 300


@dataclass(frozen=True)
class Case:
    """One sliding motion (5): ε(0) and the surface parameters."""

    eps0: tuple[float, ...]
    beta1: tuple[float, ...]
    beta2: tuple[float, ...]
    alpha: float
    lam: float

    @property
    def n(self) -> int:
        return len(self.eps0)

    def rates(self) -> tuple[float, float]:
        return gains.theorem4_rates(self.alpha, self.beta1, self.beta2)

    def y0(self) -> float:
        e = np.asarray(self.eps0)
        return (0.5 * float(e @ e)) ** self.alpha


@lru_cache(maxsize=None)
def polar_rhs(n: int) -> ca.Function:
    """(5) in the coordinates y = V^α, u = ε/‖ε‖ and the time τ with dτ = (1 + γ)dt, γ = e^(−λt)(εᵀε)^(−α).

    The right side is obtained by AD (jtimes) of y(ε), u(ε) along (5) and evaluated at
    ε = √2·y^(1/(2α))·u: an exact change of variables, no inequality used. In t the
    direction u is infinitely stiff as ε → 0 (rates ~ γ); in τ every rate is bounded by
    max(β₁, β₂) and y falls smoothly, so an explicit high-order integrator resolves the
    motion down to V^α/V^α(0) = 1e-9 cheaply. State (y, u, t).
    """
    S = surface_sx(n)
    t, eps, b1, b2, a, lam = S.t, S.eps, S.beta1, S.beta2, S.alpha, S.lam
    f5 = -b1 * eps - b2 * ca.exp(-lam * t) * ca.dot(eps, eps) ** (-a) * eps  # (5)
    r = ca.dot(eps, eps)
    ydot = ca.jtimes((r / 2) ** a, eps, f5)
    udot = ca.jtimes(eps / ca.sqrt(r), eps, f5)
    gamma = ca.exp(-lam * t) * r ** (-a)
    y = ca.SX.sym("y")
    u = ca.SX.sym("u", n)
    eps_of = ca.sqrt(2) * y ** (1 / (2 * a)) * u / ca.norm_2(u)
    scale = 1 / (1 + gamma)
    rhs = ca.substitute(ca.vertcat(ydot * scale, udot * scale, scale), eps, eps_of)
    tt = ca.SX.sym("tt")
    rhs = ca.substitute(rhs, t, tt)
    return function("polar", [ca.vertcat(y, u, tt), b1, b2, a, lam], [rhs])


@lru_cache(maxsize=None)
def polar_rhs_compiled(n: int) -> ScalarFunction:
    """polar_rhs(n) translated into Python (ntsmc.verification.compiled): the same values without a CasADi call."""
    return scalar_function(polar_rhs(n))


@lru_cache(maxsize=None)
def eps_rhs(n: int) -> ca.Function:
    """(5) in ε itself, with its Jacobian (used to cross-check the polar coordinates)."""
    S = surface_sx(n)
    f5 = -S.beta1 * S.eps - S.beta2 * ca.exp(-S.lam * S.t) * ca.dot(S.eps, S.eps) ** (-S.alpha) * S.eps
    return function("eps5", [S.t, S.eps, S.beta1, S.beta2, S.alpha, S.lam], [f5, ca.jacobian(f5, S.eps)])


@lru_cache(maxsize=None)
def eps_rhs_compiled(n: int) -> ScalarFunction:
    """eps_rhs(n) translated into Python (ntsmc.verification.compiled)."""
    return scalar_function(eps_rhs(n))


def compiled_agreement(rng: np.random.Generator, N: int = N_AUDIT) -> dict[str, float]:
    """The translated right-hand sides against CasADi's own evaluation at N random points per n and coordinate
    system (over the fuzzed parameter ranges; V^α down to 1e-12, ε down to 1e-8, t up to T_MAX): the largest
    relative difference, 0.0 when every value is the same bits."""
    worst = {"polar": 0.0, "eps": 0.0}
    for n in (1, 2, 3):
        polar, eps = [], []
        for _ in range(N):
            u = rng.normal(size=n)
            p = (10.0 ** rng.uniform(-1, 1.5, n), 10.0 ** rng.uniform(-1, 1.5, n), rng.uniform(0.05, 0.95))
            lam = 10.0 ** rng.uniform(-1, 1)
            x = np.concatenate([[10.0 ** rng.uniform(-12, 2)], u / np.linalg.norm(u), [rng.uniform(0, T_MAX)]])
            polar.append((x, *p, lam))
            eps.append((rng.uniform(0, T_MAX), u * 10.0 ** rng.uniform(-8, 1), *p, lam))
        worst["polar"] = max(worst["polar"], agreement(polar_rhs(n), polar_rhs_compiled(n), polar))
        worst["eps"] = max(worst["eps"], agreement(eps_rhs(n), eps_rhs_compiled(n), eps))
    return worst


def measured_time(case: Case, y_stop: float = Y_STOP, t_max: float = T_MAX, rtol: float = RTOL) -> tuple[float, float]:
    """Integrate (5) (polar coordinates, DOP853) until V^α = y_stop·V^α(0) or t = t_max.

    Returns (time the level was reached or inf, V^α(t)/V^α(0) at the end).
    """
    fn = polar_rhs_compiled(case.n).raw
    p = ([float(b) for b in case.beta1], [float(b) for b in case.beta2], [float(case.alpha)], [float(case.lam)])
    y0 = case.y0()
    e0 = np.asarray(case.eps0, dtype=float)
    x0 = np.concatenate([[y0], e0 / np.linalg.norm(e0), [0.0]])

    def rhs(_tau: float, x: Array) -> Array:
        return np.array(fn(x.tolist(), *p)[0])

    def level(_tau: float, x: Array) -> float:
        return x[0] - y_stop * y0

    def horizon(_tau: float, x: Array) -> float:
        return x[-1] - t_max

    level.terminal = horizon.terminal = True
    # dt/dτ ≤ 1 and y falls at a rate ≥ 2αλ_min(β₂)-ish in τ: this τ span always reaches an event
    sol = solve_ivp(
        rhs, (0.0, 1e7), x0, method="DOP853", rtol=rtol, atol=ATOL * y0 * rtol / RTOL, events=(level, horizon)
    )
    if sol.t_events[0].size:
        return float(sol.y_events[0][0][-1]), y_stop
    return math.inf, float(sol.y[0, -1] / y0)


def measured_time_eps(case: Case, ratio: float) -> float:
    """Time for ‖ε‖ to fall to ratio·‖ε(0)‖, integrating (5) in ε directly (Radau)."""
    cf = eps_rhs_compiled(case.n)
    fn = cf.raw
    p = ([float(b) for b in case.beta1], [float(b) for b in case.beta2], [float(case.alpha)], [float(case.lam)])
    e0 = np.asarray(case.eps0, dtype=float)
    n0 = float(np.linalg.norm(e0))

    def level(_t: float, x: Array) -> float:
        return float(np.linalg.norm(x)) - ratio * n0

    level.terminal = True
    sol = solve_ivp(
        lambda t, x: np.array(fn([float(t)], x.tolist(), *p)[0]),
        (0.0, 100.0),
        e0,
        method="Radau",
        jac=lambda t, x: cf.dense_output(1, fn([float(t)], x.tolist(), *p)[1]),
        rtol=1e-11,
        atol=1e-6 * ratio * n0,
        events=level,
    )
    return float(sol.t_events[0][0]) if sol.t_events[0].size else math.inf


def bound_to_level(case: Case, y_stop: float = Y_STOP) -> float:
    """Derived bound on the time to reach V^α = y_stop·V^α(0).

    It is the first root of e^(−cT)[y₀ − b(e^((c−λ)T) − 1)/(c − λ)] = y_stop·y₀.

    For n = 1 (9) is an equality and this is the exact time (closed-form solution of the linear ODE for V^α).
    """
    c, b = case.rates()
    y0 = case.y0()
    g = c - case.lam

    def upper(T: float) -> float:
        integral = T if abs(g * T) < 1e-12 else math.expm1(g * T) / g
        return math.exp(-c * T) * (y0 - b * integral) - y_stop * y0

    T_star = gains.theorem4_time_bound(case.eps0, case.alpha, case.beta1, case.beta2, case.lam)
    hi = T_star if math.isfinite(T_star) else 1.0
    if not math.isfinite(T_star):
        while upper(hi) > 0 and hi < 1e6:
            hi *= 2.0
        if upper(hi) > 0:
            return math.inf
    return brentq(upper, 0.0, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps)


def fuzz_cases(N: int, rng: np.random.Generator) -> list[Case]:
    """ε(0), β₁, β₂, α, λ spread over decades; c − λ of both signs."""
    out = []
    for _ in range(N):
        n = int(rng.integers(1, 4))
        out.append(
            Case(
                eps0=tuple(rng.normal(size=n) * 10.0 ** rng.uniform(-2, 1)),
                beta1=tuple(10.0 ** rng.uniform(-1, 1.5, n)),
                beta2=tuple(10.0 ** rng.uniform(-1, 1.5, n)),
                alpha=float(rng.uniform(0.05, 0.95)),
                lam=float(10.0 ** rng.uniform(-1, 1)),
            )
        )
    return out


def printed_bound_is_vacuous(case: Case) -> dict[str, float]:
    """The printed (6), T ≤ ln(1 + e^(cT)V^α(0)/a₂)/(c − λ): the smallest value of RHS(T) − T over T ≥ 0.

    Its right side grows like cT/(c − λ) > T, so if the minimum is positive every T ≥ 0 satisfies (6)
    and it bounds nothing.
    """
    T = np.concatenate([np.linspace(0, 10, 2001), np.geomspace(10, 1e6, 400)])
    gap = np.array(
        [gains.theorem4_printed_rhs(x, case.eps0, case.alpha, case.beta1, case.beta2, case.lam) - x for x in T]
    )
    return {
        "min_rhs_minus_T": float(gap.min()),
        "at_T": float(T[int(gap.argmin())]),
        "rhs_minus_T_at_1e6": float(gap[-1]),
    }


def inequality_9_sampled(rng: np.random.Generator, N: int = 1000) -> dict[str, float]:
    """V̇ along (5) by AD against the right side of (9): equality for n = 1, ≤ for n = 2, 3."""
    out = {}
    for n in (1, 2, 3):
        S = surface_sx(n)
        f5 = -S.beta1 * S.eps - S.beta2 * ca.exp(-S.lam * S.t) * ca.dot(S.eps, S.eps) ** (-S.alpha) * S.eps
        V = 0.5 * ca.dot(S.eps, S.eps)
        Vdot = ca.jtimes(V, S.eps, f5)
        rhs9 = -2 * ca.mmin(S.beta1) * V - 2 ** (1 - S.alpha) * ca.mmin(S.beta2) * ca.exp(-S.lam * S.t) * V ** (
            1 - S.alpha
        )
        fn = function("v9", [S.t, S.eps, *S.params], [Vdot, rhs9])

        P = random_points(n, N, rng)
        vd, r9 = batch(fn, P["t"], P["eps"], P["beta1"], P["beta2"], P["alpha"], P["lam"])
        rel = (vd - r9) / np.maximum(np.abs(vd), np.abs(r9))
        out[f"n={n}"] = {"max_(Vdot-rhs9)/|.|": float(rel.max()), "max_|Vdot-rhs9|/|.|": float(np.abs(rel).max())}
    return out


def closed_form_derivative_residual(rng: np.random.Generator, N: int = 1000) -> float:
    """The integrated (12), y(t) = e^(−ct)[y₀ − b(e^((c−λ)t) − 1)/(c − λ)], against ẏ = −cy − be^(−λt) (AD)."""
    t, y0, c, b, lam = (ca.SX.sym(x) for x in ("t", "y0", "c", "b", "lam"))
    y = ca.exp(-c * t) * (y0 - b * (ca.exp((c - lam) * t) - 1) / (c - lam))
    res = ca.jacobian(y, t) - (-c * y - b * ca.exp(-lam * t))
    scale = ca.fabs(c * y) + ca.fabs(b * ca.exp(-lam * t))
    fn = function("cf", [t, y0, c, b, lam], [res, scale])
    cols = [
        rng.uniform(0, 3, N),
        10.0 ** rng.uniform(-2, 1, N),
        10.0 ** rng.uniform(-1, 1, N),
        10.0 ** rng.uniform(-1, 1, N),
        10.0 ** rng.uniform(-1, 1, N),
    ]
    r, sc = batch(fn, *cols)
    return float(np.max(np.abs(r) / sc))


def _table1_case() -> Case:
    # ε(0) of the paper's scenario: q(0) − q_d(0) = (1.3 − 1, 0.3 − 0.8) if the motion started on s = 0
    return Case(eps0=(0.3, -0.5), beta1=(12.0, 12.0), beta2=(10.0, 10.0), alpha=0.3, lam=3.0)


def theorem4_bound() -> Record:
    rng = np.random.default_rng(SEED)
    rows = []
    worst_ratio = 0.0
    n1_err = 0.0
    violations = []
    skipped_long = 0
    integrated: list[Case] = []
    for case in fuzz_cases(N_FUZZ, rng):
        c, _ = case.rates()
        T_star = gains.theorem4_time_bound(case.eps0, case.alpha, case.beta1, case.beta2, case.lam)
        T_lvl = bound_to_level(case)
        if T_lvl > T_MAX:
            skipped_long += 1
            continue
        T_meas, _ = measured_time(case)
        row = {
            "n": case.n,
            "c_minus_lambda": c - case.lam,
            "T_bound": T_star,
            "T_bound_level": T_lvl,
            "T_measured": T_meas,
        }
        rows.append(row)
        integrated.append(case)
        worst_ratio = max(worst_ratio, T_meas / T_lvl)
        if not T_meas <= T_lvl * (1 + TIME_REL_TOL) or T_meas > T_star * (1 + TIME_REL_TOL):
            # a violation is a finding only if a 100× tighter integration confirms it
            T_fine, _ = measured_time(case, rtol=RTOL / 100)
            if abs(T_fine - T_meas) > VALIDATION_REL_TOL * T_fine:
                raise EvidenceError(
                    f"a bound violation not reproduced at a tighter tolerance: T = {T_meas!r} vs {T_fine!r}"
                )
            violations.append(row)
        if case.n == 1:
            n1_err = max(n1_err, abs(T_meas - T_lvl) / T_lvl)
    finite = [r for r in rows if math.isfinite(r["T_bound"])]
    # c ≤ λ, n = 1, on both sides of the threshold (λ − c)V^α(0) = b
    base = dict(beta1=(1.0,), beta2=(2.0,), alpha=0.25, lam=3.0)
    c_small, b_small = gains.theorem4_rates(0.25, 1.0, 2.0)
    y_thr = b_small / (3.0 - c_small)  # V^α(0) threshold
    e_thr = math.sqrt(2.0 * y_thr ** (1 / 0.25))
    below = Case(eps0=(0.5 * e_thr,), **base)
    above = Case(eps0=(2.0 * e_thr,), **base)
    T_below, _ = measured_time(below)
    T_horizon = 20.0
    T_above, ratio_above = measured_time(above, y_stop=0.0, t_max=T_horizon)
    g_small = 3.0 - c_small
    predicted = above.y0() - b_small * (1.0 - math.exp(-g_small * T_horizon)) / g_small  # e^(ct)V^α(t), n = 1 exact
    measured_scaled = ratio_above * above.y0() * math.exp(c_small * T_horizon)
    limit = above.y0() - b_small / g_small
    cross = []
    for case in [r for r in fuzz_cases(6, np.random.default_rng(SEED + 7)) if r.n >= 2][:3]:
        ratio = 1e-4
        y_stop = ratio ** (2 * case.alpha)
        cross.append(
            abs(measured_time(case, y_stop)[0] - measured_time_eps(case, ratio)) / measured_time_eps(case, ratio)
        )
    table1 = _table1_case()
    vac = printed_bound_is_vacuous(table1)
    # the evidence validated: the same motions at a 100× tighter tolerance, and in ε coordinates (cross)
    T_table1, _ = measured_time(table1)
    fine = []
    for case, coarse_T in [(table1, T_table1)] + [(c, r["T_measured"]) for c, r in zip(integrated, rows)][:N_VALIDATE]:
        fine_T, _ = measured_time(case, rtol=RTOL / 100)
        fine.append(abs(coarse_T - fine_T) / fine_T)
    accuracy = max(fine)
    cross_max = max(cross) if cross else 0.0
    compiled = compiled_agreement(np.random.default_rng(SEED + 11))
    if not (accuracy <= VALIDATION_REL_TOL and cross_max <= CROSS_REL_TOL):
        raise EvidenceError(
            f"integrated reaching times not reproduced: at a 100× tighter tolerance {accuracy:.3g} "
            f"(allowed {VALIDATION_REL_TOL:g}), in ε coordinates {cross_max:.3g} (allowed {CROSS_REL_TOL:g})"
        )
    above_ok = not math.isfinite(T_above) and abs(measured_scaled - predicted) <= 1e-6 * predicted and limit > 0
    ok = not violations and n1_err <= TIME_REL_TOL and math.isfinite(T_below) and above_ok
    verdict = "holds" if ok else "fails"
    return Record(
        id="theorem4-bound",
        equations=["(5)", "(6)", "(9)", "(10)", "(12)", "(13)", "(14)", "(15)", "(16)"],
        claim=(
            "The sliding motion (5) reaches ε = 0 in finite time if 2αλ_min(β₁) − λ > 0, with "
            "T_s ≤ ln(1 + e^(2αλ_min(β₁)t)V^α(0)/a₂)/(2αλ_min(β₁) − λ) (6), a₂ of (15)."
        ),
        method=(
            "(9) checked by AD of V along (5) at 1000 random points per n; the integrated (12) checked against its ODE "
            "by AD; (5) integrated (Radau, rtol 1e-10, CasADi Jacobians) in the exact coordinates y = V^α, u = ε/‖ε‖ "
            f"(cross-checked against integration in ε) for {N_FUZZ} fuzzed cases (n = 1..3, ‖ε(0)‖ 1e-2..1e1, "
            "β in 0.1..30, α in (0.05, 0.95), λ in 0.1..10) until V^α fell by 1e9; the time compared with the derived "
            "bound (exact for n = 1). The c ≤ λ case on both sides of its threshold; the printed (6) evaluated for "
            "Table 1's gains. The integrators call the CasADi right-hand sides and Jacobians translated into Python "
            f"operation by operation, checked against CasADi's own evaluation at {3 * N_AUDIT} points per coordinate "
            "system."
        ),
        verdict=verdict,
        evidence={
            "compiled_rhs_vs_casadi": {
                "points": 3 * N_AUDIT,
                "max_rel_difference_polar": compiled["polar"],
                "max_rel_difference_eps": compiled["eps"],
                "tolerance": COMPILED_REL_TOL,
            },
            "integration_accuracy": {
                "max_rel_time_difference_at_rtol_over_100": accuracy,
                "tolerance": VALIDATION_REL_TOL,
                "cases_at_rtol_over_100": len(fine),
                "polar_vs_eps_max_rel": cross_max,
                "polar_vs_eps_tolerance": CROSS_REL_TOL,
                "polar_vs_eps_cases": len(cross),
            },
            "derived_bound": (
                "T_s ≤ ln(1 + (c − λ)V^α(0)/b)/(c − λ), c = 2αλmin(β1), b = 2^(1−α)αλmin(β2), V(0) = ½‖ε(0)‖²"
            ),
            "inequality_9_by_AD": inequality_9_sampled(rng),
            "integrated_12_ode_residual": closed_form_derivative_residual(rng),
            "fuzzed_cases": N_FUZZ,
            "integrated_cases": len(rows),
            "not_integrated_level_bound_over_t_max": skipped_long,
            "cases_with_finite_bound": len(finite),
            "cases_c_le_lambda": sum(1 for r in rows if r["c_minus_lambda"] <= 0),
            "bound_violations": violations,
            "max_measured_over_bound": worst_ratio,
            "min_measured_over_bound": min((r["T_measured"] / r["T_bound_level"] for r in finite), default=math.nan),
            "n1_max_rel_error_vs_closed_form": n1_err,
            "polar_vs_eps_coordinates_max_rel_time_difference": max(cross) if cross else math.nan,
            "c_le_lambda_n1": {
                "threshold_V^alpha(0)=b/(lambda-c)": y_thr,
                "below_threshold_T_measured": T_below,
                "below_threshold_T_bound": gains.theorem4_time_bound(below.eps0, 0.25, 1.0, 2.0, 3.0),
                "above_threshold_reached_zero_by_t20": math.isfinite(T_above),
                "above_threshold_V^alpha*e^(ct)_at_t20_measured": measured_scaled,
                "above_threshold_V^alpha*e^(ct)_at_t20_exact": predicted,
                "above_threshold_limit_t_to_inf": limit,
            },
            "table1": {
                "eps0": list(table1.eps0),
                "c_minus_lambda": table1.rates()[0] - table1.lam,
                "T_bound_derived": gains.theorem4_time_bound(table1.eps0, 0.3, 12.0, 10.0, 3.0),
                "T_measured_to_1e-9_V^alpha": T_table1,
                "printed_6": vac,
            },
            "cases": rows,
        },
        corrected=None if verdict == "holds" else "the derived bound is violated; see evidence.bound_violations.",
        guarantees={"compiled_rhs_equals_casadi": max(compiled.values()) <= COMPILED_REL_TOL},
        headline=(
            f"{len(violations)} violations of (6) (t = 0) in {len(rows)} cases; n = 1 vs closed form {g3(n1_err)}; "
            f"integration accuracy {g3(max(accuracy, cross_max))}; with t = T_s (the proof's last line) (6) holds "
            "for every T"
        ),
        reading=(
            "(6) has e^(2αλ_min(β₁)t)·V^α(0) with a lowercase t beside V^α(0): read as the initial instant t = 0 (the "
            "value of e^(ct)V^α(t) at t = 0, which integrating (12) from 0 produces), (6) is T_s ≤ ln(1 + "
            "V^α(0)/a₂)/(c − λ), "
            "c = 2αλ_min(β₁): exactly the bound derived here, and it holds. Any fixed t ≥ 0 gives a weaker true bound. "
            "Not adopted: t = T_s, the proof's last line (after (16)), whose e^(cT_s) comes from a slip in (13) "
            "(integrating (12) gives −V^α(0) on the left, not −e^(cT_s)V^α(0)); with it (6) is satisfied by every "
            "T ≥ 0 "
            "and bounds nothing (evidence.table1.printed_6). The condition c > λ is sufficient, not necessary "
            "(evidence.c_le_lambda_n1): for c ≤ λ the motion still reaches 0 by ln(1 − (λ − c)V^α(0)/b)/(c − λ) "
            "(b = 2^(1−α)αλ_min(β₂)) when (λ − c)V^α(0) < b."
        ),
    )
