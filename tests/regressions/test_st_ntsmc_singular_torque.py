"""Counterexamples hypothesis found to the closed-loop property over the full box of initial states.

Both are properties of the law (3)/(28)-(30) with Table 1's gains sampled at
Ts = 1e-4 s, not of the code (the C core and the Python oracle agree on them
bit for bit). The equivalent control contains β₂A with
A ⊇ e^(−λt) r^(−α) ε̇, r = εᵀε (21): it is unbounded when the error vector
ε approaches 0 while ε̇ ≠ 0, and only the guard ε_g = 1e-9 caps it
(|β₂A| ≤ β₂ e^(−λt) ε_g^(−2α)(λ‖ε‖ + ‖ε̇‖) ≈ 2.5e5·β₂‖ε̇‖ for α = 0.3). So the
surface is not "nonsingular" for the torque: a start on the reference
position with a velocity error, or a reaching phase in which one joint has
converged while the other crosses zero, demands torques far above any
actuator. tests/test_properties.py therefore excludes ‖ε(0)‖ < (Ts β₂)^(1/(2α))
and bounds the torque only in the sliding phase.

The two counterexamples are pinned here as what they show: the torque leaves
any actuator's range (the `nonsingularity` check of ntsmc verify derives the
growth rate, ‖ε‖^(−2α) in the reaching phase), stays finite thanks to the
guard, and the loop still converges afterwards. If the law or its guard is
changed so that the torque stays bounded, these tests fail and the property
tests' exclusion can be lifted.
"""

from __future__ import annotations

import numpy as np

from ntsmc.laws import SurfaceParams, surface_A
from ntsmc.plants import ArmParams, arm_terms
from ntsmc.references import SineReference
from ntsmc.scenarios import paper_scenario, run

# Stated actuator limit for the whole run: ~34x the largest static gravity
# torque of the arm ((m1 + m2) l1 g + m2 l2 g = 29.4 N·m) and ~2x the largest
# first-sample torque from the box away from ε(0) = 0 (≈ 630 N·m measured).
TAU_LIMIT = 1000.0  # N·m
E_CONVERGED = 1e-5  # rad: the property's ε ball is ≤ 1e-5 rad (S_BAND / (θ λmin(β₁)) with margin)
T = 8.0  # s

# q(0) = q_d(0), q̇(0) = q̇_d(0) + (5, 0): ε(0) = 0 exactly, ‖ε̇(0)‖ = 5 rad/s.
ZERO_ERROR_START = ((0.0, 0.0), (5.0, 0.0))
# Found by a sweep of the box (seeded): joint 2 converges first (ε₂ ≈ 0) and
# ε₁ crosses zero at t ≈ 1.03 s with ε̇₁ ≈ −0.12 rad/s: ‖ε‖ ≈ 6e-8 rad there.
NEAR_ZERO_PASS = ((0.93, -0.01), (4.34, 2.33))


def _run(offsets: tuple[tuple[float, float], tuple[float, float]]):
    qd0, vd0, _ = SineReference()(0.0)
    dq, dv = (np.asarray(x) for x in offsets)
    sc = paper_scenario().with_(q0=tuple(map(float, qd0 + dq)), qdot0=tuple(map(float, vd0 + dv)), T=T)
    return run(sc, "st-ntsmc", {}, engine="native")


def test_zero_error_start_demands_unbounded_torque() -> None:
    """ε(0) = 0 with ε̇(0) ≠ 0: the first-sample torque is capped only by the guard (measured ≈ 5e7 N·m)."""
    res = _run(ZERO_ERROR_START)
    peak = float(np.abs(res.tau).max())
    assert np.all(np.isfinite(res.tau)), "the guard must keep the torque finite"
    assert peak > 1e3 * TAU_LIMIT, f"peak |τ| = {peak:.3g} N·m: the singularity at ε = 0 no longer shows"


def test_near_zero_pass_exceeds_the_actuator_limit() -> None:
    """ε passes ~6e-8 rad from 0 with ε̇₁ ≈ 0.12 rad/s in the reaching phase: a spike (measured 4.6e3 N·m)."""
    res = _run(NEAR_ZERO_PASS)
    peak = float(np.abs(res.tau).max())
    assert peak > TAU_LIMIT, f"peak |τ| = {peak:.3g} N·m: the near-zero pass no longer spikes"


def test_near_zero_pass_spike_is_the_terminal_term() -> None:
    """The spike of NEAR_ZERO_PASS is the β₂A term of (29) at a near-zero ε, and the loop still converges.

    Evidence for the cause: at the peak sample ‖ε‖ < 1e-6 rad, and M₀β₂A alone
    accounts for more than 90 % of the torque; away from ε = 0 the same run
    stays within the sliding-phase limit of tests/test_properties.py.
    """
    res = _run(NEAR_ZERO_PASS)
    k = int(np.abs(res.tau).max(axis=1).argmax())
    assert res.t[k] > 0.3, "the spike is in the reaching phase, not the first samples"
    eps, deps = res.e[k], res.edot[k]
    assert float(np.linalg.norm(eps)) < 1e-6
    p = SurfaceParams.build(2, 12.0, 10.0, 0.3, 3.0, 1e-9)
    M0, _, _ = arm_terms(ArmParams(), res.q[k], res.qdot[k])
    terminal = M0 @ (p.beta2 * surface_A(float(res.t[k]), eps, deps, p))
    assert float(np.abs(terminal).max()) >= 0.9 * float(np.abs(res.tau[k]).max())
    assert float(np.linalg.norm(res.e[-10_000:], axis=1).max()) <= E_CONVERGED
