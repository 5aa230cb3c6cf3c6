"""ntsmc.metrics at the edges of its windows, against hand-derived values.

The RMS window t ≥ window_start includes a sample at window_start even when the sample time is a few
ulps below it; the last row of a result (computed, never applied) enters no torque metric.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ntsmc.metrics import joint_metrics
from ntsmc.result import SimulationResult


def _result(t: np.ndarray, e: np.ndarray, tau: np.ndarray) -> SimulationResult:
    def col(x: np.ndarray) -> np.ndarray:
        return x[:, None]

    zero = col(np.zeros_like(t))
    return SimulationResult(t=t, q=col(e), qdot=zero, e=col(e), edot=zero, s=col(e), tau=col(tau), z=zero)


def test_the_rms_window_starts_at_the_sample_on_its_boundary() -> None:
    # samples every 0.5 s on [0, 4]; e = 1 only at the sample just below t = 2 (by 1e-13 s), 0 elsewhere.
    # The window t ≥ 2 − 1e-12·2 holds that sample: trapezoid ∫ e² = ½·0.5·1 = 0.25 over 2 − 1e-13 .. 4,
    # rms = √(0.25/(2 + 1e-13)); iae = 0.25. Without that sample both would be 0.
    t = np.arange(9) * 0.5
    t[4] = 2.0 - 1e-13
    e = np.zeros(9)
    e[4] = 1.0
    m = joint_metrics(_result(t, e, np.zeros(9)), window_start=2.0)["q1"]
    assert m["rms_error"] == pytest.approx(math.sqrt(0.25 / (2.0 + 1e-13)), rel=1e-12)
    assert m["iae"] == pytest.approx(0.25, rel=1e-12)


def test_a_sample_before_the_window_is_left_out() -> None:
    # the same signal with the 1 at t = 1.5: the window [2, 4] sees e = 0 only
    t = np.arange(9) * 0.5
    e = np.zeros(9)
    e[3] = 1.0
    m = joint_metrics(_result(t, e, np.zeros(9)), window_start=2.0)["q1"]
    assert m["rms_error"] == 0.0 and m["iae"] == 0.0


def test_the_last_row_enters_no_torque_metric() -> None:
    # τ = (1, −1, 2, 1000): the last row was computed at the final time and never applied.
    # Over the applied rows (Ts = 0.5): peak 2, ∫τ² = (1 + 1 + 4)·0.5 = 3, chattering (2 + 3)/1.5 = 10/3.
    t = np.array([0.0, 0.5, 1.0, 1.5])
    m = joint_metrics(_result(t, np.zeros(4), np.array([1.0, -1.0, 2.0, 1000.0])), window_start=0.0)["q1"]
    assert m["peak_torque"] == 2.0
    assert m["control_effort"] == pytest.approx(3.0, rel=1e-15)
    assert m["chattering_index"] == pytest.approx(5.0 / 1.5, rel=1e-15)
