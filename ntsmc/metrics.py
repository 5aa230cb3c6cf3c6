"""Per-joint performance metrics of a sampled closed-loop result.

τ is zero-order held, so integrals over τ are exact sums τ_k² Ts over the
applied samples; integrals over e use the trapezoidal rule.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ntsmc.simulate import SimulationResult

RMS_WINDOW_START = 2.0  # s: the paper's transients are over by then; the steady-state metrics start here
SETTLE_TOL = 1e-3  # rad: settling tolerance of `ntsmc reproduce`
REACH_TOL = 1e-2  # units of s: |s| band that counts as "reached" the surface

METRIC_NAMES = (
    "rms_error",
    "iae",
    "settling_time",
    "peak_torque",
    "control_effort",
    "chattering_index",
    "reaching_time",
)


def settle_time(t: NDArray[np.float64], x: NDArray[np.float64], tol: float) -> float | None:
    """The time after which |x| stays ≤ tol; None if |x| is above tol at the last sample."""
    above = np.flatnonzero(np.abs(x) > tol)
    if above.size == 0:
        return float(t[0])
    if above[-1] == x.size - 1:
        return None
    return float(t[above[-1] + 1])


def joint_metrics(
    result: SimulationResult,
    window_start: float = RMS_WINDOW_START,
    settle_tol: float = SETTLE_TOL,
    reach_tol: float = REACH_TOL,
) -> dict[str, dict[str, float | None]]:
    """Metrics per joint ('q1', 'q2', …).

    rms_error, iae: RMS and integral of |e| over t ≥ window_start; settling_time:
    time after which |e| ≤ settle_tol (None if never); peak_torque: max |τ|;
    control_effort: ∫ τ² dt; chattering_index: total variation of τ per second;
    reaching_time: time after which |s| ≤ reach_tol (None if never).
    """
    for name, v in (("settle_tol", settle_tol), ("reach_tol", reach_tol)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be finite and > 0, got {v!r}")
    t = result.t
    if t.size < 2:
        raise ValueError("the result must have at least two samples")
    Ts = float(t[1] - t[0])
    duration = float(t[-1] - t[0])
    win = t >= window_start - 1e-12 * max(1.0, abs(window_start))
    if win.sum() < 2:
        raise ValueError(f"window_start = {window_start} s leaves fewer than two samples (result ends at {t[-1]:g} s)")
    tw = t[win]
    applied = result.tau[:-1]  # the last row was computed, never applied
    out: dict[str, dict[str, float | None]] = {}
    for i in range(result.n):
        e = result.e[:, i]
        ew = e[win]
        tau = applied[:, i]
        out[f"q{i + 1}"] = {
            "rms_error": float(math.sqrt(np.trapezoid(ew**2, tw) / (tw[-1] - tw[0]))),
            "iae": float(np.trapezoid(np.abs(ew), tw)),
            "settling_time": settle_time(t, e, settle_tol),
            "peak_torque": float(np.max(np.abs(tau))),
            "control_effort": float(np.sum(tau**2) * Ts),
            "chattering_index": float(np.sum(np.abs(np.diff(tau))) / duration),
            "reaching_time": settle_time(t, result.s[:, i], reach_tol),
        }
    return out
