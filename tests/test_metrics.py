"""ntsmc.metrics on signals whose metrics are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ntsmc.metrics import joint_metrics, settle_time, sign_reversals, vectorised_metrics
from ntsmc.result import SimulationResult

QUAD = 1e-6  # trapezoidal rule on 1e-3 s samples of smooth signals: error O(h²) ≈ 1e-6


def _result(t: np.ndarray, e: np.ndarray, tau: np.ndarray, s: np.ndarray | None = None) -> SimulationResult:
    col = lambda x: x[:, None]  # noqa: E731
    s = e if s is None else s
    return SimulationResult(
        t=t,
        q=col(e),
        qdot=col(np.gradient(e, t)),
        e=col(e),
        edot=col(np.gradient(e, t)),
        s=col(s),
        tau=col(tau),
        z=col(np.zeros_like(t)),
    )


def test_known_signals() -> None:
    t = np.linspace(0.0, 4.0, 4001)
    e = np.exp(-t)
    tau = np.where(np.arange(t.size) % 2 == 0, 1.0, -1.0)  # alternates ±1 every sample
    m = joint_metrics(_result(t, e, tau), window_start=2.0, settle_tol=math.exp(-3.0) + 1e-12)["q1"]
    rms = math.sqrt((math.exp(-4) - math.exp(-8)) / 2 / 2)  # sqrt(∫₂⁴ e^(−2t) dt / 2)
    assert m["rms_error"] == pytest.approx(rms, rel=QUAD)
    assert m["iae"] == pytest.approx(math.exp(-2) - math.exp(-4), rel=QUAD)
    assert m["settling_time"] == pytest.approx(3.0, abs=1.5e-3)
    assert m["peak_torque"] == 1.0
    assert m["control_effort"] == pytest.approx(4.0, rel=1e-12)  # τ² = 1 held over 4 s
    assert m["chattering_index"] == pytest.approx(2.0 * 3999 / 4.0, rel=1e-12)  # |Δτ| = 2 per step
    assert m["sign_reversals"] == 1.0  # every pair of steps in the window reverses: a count, exact


def test_sign_reversals_counts_the_pairs_of_opposite_steps() -> None:
    # Δτ = (1, −1, 1, 1, 1): (1, −1) and (−1, 1) reverse, the two (1, 1) do not: 2 of 4 pairs
    assert sign_reversals(np.array([0.0, 1.0, 0.0, 1.0, 2.0, 3.0])) == 0.5
    assert sign_reversals(np.array([1.0, -1.0, 1.0])) == 1.0
    # a flat step is no reversal: Δτ = (1, 0, −1), 1·0 and 0·(−1) are not < 0
    assert sign_reversals(np.array([0.0, 1.0, 1.0, 0.0])) == 0.0
    assert sign_reversals(np.array([1.0, 2.0])) == 0.0  # one step: no pair to reverse


def test_sign_reversals_in_the_metrics_window_about_a_held_load() -> None:
    """τ chattering about the 10 N·m a joint holds keeps its sign and reverses every sample: 1; a smooth τ: 0.

    Before the window (t < 2 s) the smooth run chatters too, which the window must leave out. Exact values: the
    metric is a count over a count, and vectorised_metrics gives joint_metrics' value bit for bit.
    """
    t = np.linspace(0.0, 4.0, 4001)
    e = np.exp(-t)
    k = np.arange(t.size)
    chattering = 10.0 + np.where(k % 2 == 0, 0.5, -0.5)
    smooth = np.where(t < 2.0, chattering, 10.0 + np.sin(0.2 * t))  # increasing on [2, 4]: 0.4 t < π/2
    for tau, want in ((chattering, 1.0), (smooth, 0.0)):
        r = _result(t, e, tau)
        assert np.all(r.tau > 0)  # sign(τ) never changes: the reversals are the increments'
        assert joint_metrics(r, window_start=2.0)["q1"]["sign_reversals"] == want
        assert vectorised_metrics(r, window_start=2.0).joints["q1"]["sign_reversals"] == want


def test_settle_time_edge_cases() -> None:
    t = np.arange(5.0)
    assert settle_time(t, np.array([0.0, 0, 0, 0, 0]), 0.1) == 0.0
    assert settle_time(t, np.array([1.0, 1, 0, 0, 0]), 0.1) == 2.0
    assert settle_time(t, np.array([0.0, 0, 0, 0, 1]), 0.1) is None  # still out at the end: never settled


def test_reaching_time_uses_s() -> None:
    t = np.linspace(0.0, 1.0, 1001)
    s = np.where(t < 0.25, 1.0, 0.0)
    m = joint_metrics(_result(t, np.zeros_like(t), np.zeros_like(t), s), window_start=0.5)["q1"]
    assert m["reaching_time"] == pytest.approx(0.25, abs=1e-3)


def test_bad_arguments() -> None:
    t = np.linspace(0.0, 1.0, 11)
    r = _result(t, t, t)
    with pytest.raises(ValueError, match="settle_tol"):
        joint_metrics(r, settle_tol=0.0)
    with pytest.raises(ValueError, match="window_start"):
        joint_metrics(r, window_start=5.0)
