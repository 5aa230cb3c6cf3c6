"""ntsmc.metrics on signals whose metrics are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ntsmc.metrics import joint_metrics, settle_time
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
