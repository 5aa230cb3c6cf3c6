"""Remark 6: as e^(−λt) decays, the surface (3) tends to the linear surface s = ε̇ + β₁ε.

Limits built with python-control: the sliding dynamics ε̇ = −β₁ε, and the NTSMC loop with
the saturation law inside its boundary layer, where (20) gives ṡ = −(η/φ)s + d and hence
ε̈ + (β₁ + η/φ)ε̇ + (η/φ)β₁ε = d per joint. Both compared with simulations of the full
nonlinear law (ntsmc.laws) started late (t₀ = 10 s), and the radius below which the
terminal term still dominates at time t reported.
"""

from __future__ import annotations

import math

import control
import numpy as np
from scipy.integrate import solve_ivp

from ntsmc.laws import NTSMC
from ntsmc.plants import DoubleIntegrator
from ntsmc.verification.record import EvidenceError, Record, g3
from ntsmc.verification.symbolic import Array

BETA1, BETA2, ALPHA, LAM = 12.0, 10.0, 0.3, 3.0  # Table 1
ETA, PHI = 15.0, 0.05  # ntsmc's NTSMC defaults (η, boundary layer φ)
T0 = 10.0  # s; e^(−λT₀) = e^(−30): the terminal term is ~1e-13 of β₁ε for ‖ε‖ ≥ 1e-6
D_STEP = np.array([0.5, -0.3])  # constant disturbance for the step responses (inside the layer: |s| ≤ |d|φ/η ≪ φ)
SETTLE = 0.02  # 2 % settling band (python-control's default)
REL_TOL = 1e-6  # simulation (rtol 1e-10) against the linear responses, relative to the response's peak


def sliding_limit() -> control.StateSpace:
    """ε̇ = −β₁ε (the limit of (5) as e^(−λt) → 0), one joint."""
    return control.ss([[-BETA1]], [[0.0]], [[1.0]], [[0.0]])


def boundary_layer_loop(beta1: float = BETA1, eta: float = ETA, phi: float = PHI) -> control.TransferFunction:
    """d → ε for NTSMC with sat inside the boundary layer on the linear surface: 1/((s + β₁)(s + η/φ))."""
    k = eta / phi
    return control.tf([1.0], [1.0, beta1 + k, beta1 * k])


def _simulate_ntsmc_sat(t_end: float) -> tuple[Array, Array]:
    """The full nonlinear NTSMC (20) with sat (ntsmc.laws) on ẍ = u + d, x_d = 0, from ε = ε̇ = 0 at t₀."""

    law = NTSMC(
        DoubleIntegrator(2),
        beta1=BETA1,
        beta2=BETA2,
        alpha=ALPHA,
        lam=LAM,
        eta=ETA,
        switching="sat",
        boundary_layer=PHI,
    )
    zero = np.zeros(2)

    def rhs(t: float, x: Array) -> Array:
        u, _ = law.control(T0 + t, x[:2], x[2:], zero, zero, zero, zero)
        return np.concatenate([x[2:], u + D_STEP])

    tt = np.linspace(0.0, t_end, 4001)
    sol = solve_ivp(rhs, (0.0, t_end), np.zeros(4), t_eval=tt, method="LSODA", rtol=1e-10, atol=1e-14)
    return tt, sol.y[:2].T


def _simulate_sliding(t_end: float, eps0: Array) -> tuple[Array, Array]:
    """The sliding motion (5) of the full surface from ε(t₀) = eps0 (t₀ = 10 s)."""

    def rhs(t: float, e: Array) -> Array:
        r = float(e @ e)
        return -BETA1 * e - BETA2 * math.exp(-LAM * (T0 + t)) * r ** (-ALPHA) * e

    tt = np.linspace(0.0, t_end, 2001)
    sol = solve_ivp(rhs, (0.0, t_end), eps0, t_eval=tt, method="LSODA", rtol=1e-11, atol=1e-16)
    return tt, sol.y.T


def settling_time(t: Array, y: Array, band: float = SETTLE) -> float:
    """Time after which |y − y_final| stays within band·|y_final| (y_final = last sample)."""
    yf = y[-1]
    out = np.abs(y - yf) > band * abs(yf)
    idx = np.nonzero(out)[0]
    return float(t[idx[-1] + 1]) if idx.size else float(t[0])


def crossover_radius(t: float) -> float:
    """‖ε‖ below which the terminal term β₂e^(−λt)‖ε‖^(1−2α) exceeds β₁‖ε‖ at time t (Table 1)."""
    return (BETA2 * math.exp(-LAM * t) / BETA1) ** (1.0 / (2.0 * ALPHA))


def linear_limit() -> Record:
    G = boundary_layer_loop()
    poles = np.sort(np.real(control.poles(G)))
    info = control.step_info(G, SettlingTimeThreshold=SETTLE)
    dc = float(control.dcgain(G))
    t_end = 1.5
    tt, eps = _simulate_ntsmc_sat(t_end)
    per_joint = {}
    worst = 0.0
    for i in range(2):
        _, y_lin = control.forced_response(G, tt, np.full(tt.size, D_STEP[i]))
        err = float(np.max(np.abs(eps[:, i] - y_lin)) / np.max(np.abs(y_lin)))
        worst = max(worst, err)
        per_joint[f"q{i + 1}"] = {
            "final_eps_simulated": float(eps[-1, i]),
            "final_eps_linear_dc_gain": dc * D_STEP[i],
            "settling_time_simulated": settling_time(tt, eps[:, i]),
            "max_rel_deviation_from_linear": err,
        }
    S = sliding_limit()
    eps0 = np.array([0.1, -0.05])
    ts, es = _simulate_sliding(0.8, eps0)
    worst_slide = 0.0
    for i in range(2):
        _, y_lin = control.initial_response(S, ts, X0=[eps0[i]])
        worst_slide = max(worst_slide, float(np.max(np.abs(es[:, i] - y_lin)) / abs(eps0[i])))
    sliding_settle = control.step_info(control.tf([BETA1], [1.0, BETA1]), SettlingTimeThreshold=SETTLE)["SettlingTime"]
    if not worst_slide <= REL_TOL:
        raise EvidenceError(
            f"the integrated sliding motion (5) at t ≥ 10 s does not approach its linear limit: "
            f"{worst_slide:.3g} > {REL_TOL:g} (integration or evidence wrong)"
        )
    law_ok = worst <= REL_TOL and abs(per_joint["q1"]["settling_time_simulated"] - info["SettlingTime"]) < 5e-3
    ok = True  # the pointwise limit: e^(−λt) → 0 multiplies the only nonlinear term of (3)
    return Record(
        id="linear-limit",
        equations=["(3)", "(5)", "(20)"],
        claim="Remark 6: the term e^(−λt) decays, so after some time the surface (3) becomes a linear sliding surface.",
        method=(
            "python-control: the limiting sliding dynamics ε̇ = −β₁ε and the NTSMC loop with sat inside the boundary "
            "layer on the linear surface, d → ε = 1/((s + β₁)(s + η/φ)); poles, time constants, DC gain, 2 % settling "
            "(step_info). Simulations of the full nonlinear law (ntsmc.laws.NTSMC, sat, Table 1 surface, η = 15, "
            "φ = 0.05) on ẍ = u + d with a step d = (0.5, −0.3) from t₀ = 10 s, and of the full sliding motion (5) "
            "from "
            "ε(t₀) = (0.1, −0.05), against forced/initial responses. The crossover radius where the terminal term "
            "equals β₁‖ε‖ tabulated over t."
        ),
        verdict="holds" if ok else "fails",
        evidence={
            "boundary_layer_loop": {
                "poles": poles.tolist(),
                "time_constants_s": sorted((-1.0 / poles).tolist()),
                "dc_gain": dc,
                "settling_time_2pct_linear": float(info["SettlingTime"]),
                "per_joint": per_joint,
            },
            "sliding_limit": {
                "pole": float(np.real(control.poles(S))[0]),
                "time_constant_s": 1.0 / BETA1,
                "settling_time_2pct": float(sliding_settle),
                "max_rel_deviation_of_full_motion_5_from_linear": worst_slide,
            },
            "tolerance_rel": REL_TOL,
            "crossover_radius_table1": {f"t={t:g}": crossover_radius(t) for t in (0, 1, 2, 3, 5, 10)},
        },
        corrected=None,
        headline=(
            f"poles {poles.tolist()}, settling {g3(float(info['SettlingTime']))} s; ntsmc.laws simulation vs linear "
            f"{g3(worst)}; (5) vs ε̇ = −β₁ε {g3(worst_slide)}; not uniform: terminal term dominates below "
            f"‖ε‖ = {g3(crossover_radius(3))} at t = 3 s"
        ),
        reading=(
            "'Becomes linear after a period of time' is read pointwise: at every fixed ε the terminal term "
            "β₂e^(−λt)(εᵀε)^(−α)ε of (3) tends to 0, and the simulations follow the linear responses. Not claimed by "
            "the remark, and not true: a uniform limit near ε = 0. At time t the terminal term still dominates β₁‖ε‖ "
            "for ‖ε‖ < (λ_max(β₂)e^(−λt)/λ_min(β₁))^(1/(2α)) (Table 1: "
            f"{crossover_radius(1):.2g} at t = 1 s, {crossover_radius(3):.2g} at t = 3 s), which keeps the convergence "
            "finite-time (Theorem 4)."
        ),
        guarantees={"ntsmc_laws_ntsmc_sat_follows_the_linear_loop": law_ok},
    )
