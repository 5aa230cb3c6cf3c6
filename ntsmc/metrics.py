"""Per-joint performance metrics of a sampled closed-loop result.

τ is zero-order held, so integrals over τ are exact sums τ_k² Ts over the
applied samples; integrals over e use the trapezoidal rule.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ntsmc.result import SimulationResult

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
    "sign_reversals",
)


def settle_time(t: NDArray[np.float64], x: NDArray[np.float64], tol: float) -> float | None:
    """The time after which |x| stays ≤ tol; None if |x| is above tol at the last sample."""
    above = np.flatnonzero(np.abs(x) > tol)
    if above.size == 0:
        return float(t[0])
    if above[-1] == x.size - 1:
        return None
    return float(t[above[-1] + 1])


def reach_index(s: NDArray[np.float64], tol: float) -> int | None:
    """First sample from which max_i |s_i| stays at or below tol (None if it never does)."""
    inside = np.abs(s).max(axis=1) <= tol
    if not inside[-1]:
        return None
    outside = np.flatnonzero(~inside)
    return 0 if outside.size == 0 else int(outside[-1] + 1)


def sign_reversals(tau: NDArray[np.float64]) -> float:
    """The share of torque sign reversals of one joint's applied torque samples τ_k (in time order).

    A reversal at k is Δτ_k Δτ_{k+1} < 0 with Δτ_k = τ_{k+1} − τ_k: the torque turns back from one
    sample to the next, the period-2 numerical chattering of the explicit discretisation of (20) and (30)
    (sign(s) flipping each sample). The value is the number of reversals over the number of consecutive
    step pairs: 1 for a torque that alternates every sample, 0 for a monotone one; 0 for fewer than three
    samples (no pair of steps). It is the sign of the torque's increment that reverses, not of τ itself: a
    torque chattering about a load it holds (gravity) keeps its sign and still reverses every sample.
    """
    if tau.size < 3:
        return 0.0
    d = np.diff(tau)
    return float(np.count_nonzero(d[1:] * d[:-1] < 0.0) / (tau.size - 2))


def _check_duration(t: NDArray[np.float64]) -> None:
    """The chattering index is a total variation per second of the run: it needs t[-1] > t[0]."""
    if not t[-1] > t[0]:
        raise ValueError(f"the result must end after it starts: its t runs from {t[0]:g} s to {t[-1]:g} s")


def _check_window(window_start: float, tw: NDArray[np.float64]) -> None:
    """The RMS error divides by the window's span: the window's samples must not all be at one time."""
    if tw[-1] == tw[0]:
        raise ValueError(
            f"window_start = {window_start} s leaves a window that spans no time (it starts and ends at {tw[0]:g} s)"
        )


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
    reaching_time: time after which |s| ≤ reach_tol (None if never); sign_reversals: the share of
    torque sign reversals (`sign_reversals`) of the applied τ at t ≥ window_start.

    ValueError for a tolerance that is not finite and > 0, a result that does not end after it
    starts (no time to take the chattering index per second over), and a window of fewer than two
    samples or of no time span (no RMS over it).
    """
    for name, v in (("settle_tol", settle_tol), ("reach_tol", reach_tol)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be finite and > 0, got {v!r}")
    t = result.t
    if t.size < 2:
        raise ValueError("the result must have at least two samples")
    Ts = float(t[1] - t[0])
    duration = float(t[-1] - t[0])
    _check_duration(t)
    win = t >= window_start - 1e-12 * max(1.0, abs(window_start))
    if win.sum() < 2:
        raise ValueError(f"window_start = {window_start} s leaves fewer than two samples (result ends at {t[-1]:g} s)")
    tw = t[win]
    _check_window(window_start, tw)
    applied = result.tau[:-1]  # the last row was computed, never applied
    applied_win = applied[win[:-1]]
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
            "sign_reversals": sign_reversals(applied_win[:, i]),
        }
    return out


# --------------------------------------------------------------------------- the same metrics, vectorised


@dataclass(frozen=True)
class RunMetrics:
    """What `vectorised_metrics` computes in one pass over a result's arrays."""

    joints: dict[str, dict[str, float | None]]  # joint_metrics' dict, value for value
    max_error_after: float  # max |e| over every joint and t ≥ error_time
    final_error: float  # max |e(T)| over the joints


def _suffix(t: NDArray[np.float64], start: float, ascending: bool) -> slice | NDArray[np.bool_]:
    """The rows with t ≥ start: a slice when t is ascending (they are its tail), else the boolean mask."""
    if ascending:
        return slice(int(np.searchsorted(t, start, side="left")), t.size)
    return t >= start


def _trapezoid_rows(y: NDArray[np.float64], d: NDArray[np.float64]) -> list[float]:
    """np.trapezoid(y[r], x) per row r for d = np.diff(x), bit for bit.

    The same expression as numpy's, d·(y[k+1] + y[k]) / 2 (IEEE products and sums commute exactly),
    evaluated in place, and each row summed on its own as a contiguous vector, as np.trapezoid sums it
    (numpy's pairwise summation depends on the layout that it reduces).
    """
    s = y[:, 1:] + y[:, :-1]
    s *= d
    s /= 2.0
    return [float(s[r].sum()) for r in range(s.shape[0])]


def _settle_rows(t: NDArray[np.float64], a: NDArray[np.float64], tol: float) -> list[float | None]:
    """settle_time(t, ±a[r], tol) for each row r of a = |x|, found from the end without the index list."""
    above = a > tol
    out: list[float | None] = []
    for r in range(a.shape[0]):
        j = int(np.argmax(above[r, ::-1]))  # the first True from the end: the last sample above tol
        if not above[r, -1 - j]:
            out.append(float(t[0]))
        elif j == 0:
            out.append(None)
        else:
            out.append(float(t[a.shape[1] - j]))
    return out


def vectorised_metrics(
    result: SimulationResult,
    window_start: float = RMS_WINDOW_START,
    error_time: float = 0.0,
    settle_tol: float = SETTLE_TOL,
    reach_tol: float = REACH_TOL,
) -> RunMetrics:
    """joint_metrics(result, window_start, settle_tol, reach_tol), the same values bit for bit, with
    max |e| over t ≥ error_time and max |e(T)| (a campaign's verdict metrics), at a fraction of its cost.

    Every joint at once: |e|, |s| and τ are transposed once into contiguous rows, each intermediate is
    formed once and shared (|e| serves the IAE, the settling time and the error maxima; e² = |e|²
    exactly), the integrals are evaluated in place, and the settling times are found from the end
    without building the list of samples above the tolerance. The per-sample expressions and the
    summation of each sum are joint_metrics' own, so every value is identical (checked by the tests
    against joint_metrics, which stays the readable definition). ValueError as joint_metrics, and
    for an error_time that leaves no sample.
    """
    for name, v in (("settle_tol", settle_tol), ("reach_tol", reach_tol)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be finite and > 0, got {v!r}")
    t = result.t
    if t.size < 2:
        raise ValueError("the result must have at least two samples")
    Ts = float(t[1] - t[0])
    duration = float(t[-1] - t[0])
    _check_duration(t)
    dt = np.diff(t)
    ascending = bool((dt >= 0.0).all())  # a simulation's t is; then every window is a tail of the rows
    win = _suffix(t, window_start - 1e-12 * max(1.0, abs(window_start)), ascending)
    tw = t[win]
    if tw.size < 2:
        raise ValueError(f"window_start = {window_start} s leaves fewer than two samples (result ends at {t[-1]:g} s)")
    _check_window(window_start, tw)
    n = result.n
    abs_e = np.abs(result.e.T, order="C")  # (joints, rows)
    # ∫|e| and ∫e² (e² = |e|² exactly) over the window, per joint
    ew = abs_e[:, win]
    d = dt[win.start :] if isinstance(win, slice) else np.diff(tw)
    integrals = _trapezoid_rows(ew, d) + _trapezoid_rows(np.square(ew), d)
    span = tw[-1] - tw[0]
    settling = _settle_rows(t, abs_e, settle_tol)
    reaching = _settle_rows(t, np.abs(result.s.T, order="C"), reach_tol)
    tau = np.ascontiguousarray(result.tau[:-1].T)  # the last row was computed, never applied
    applied_win = tau[:, win.start :] if isinstance(win, slice) else tau[:, win[:-1]]
    reversals = [sign_reversals(applied_win[i]) for i in range(n)]
    dtau = np.diff(tau, axis=1)
    np.abs(dtau, out=dtau)
    # max |τ| = max(max τ, −min τ), independent of order; + 0.0 makes a zero peak +0.0, as |τ| gives it
    peak = np.maximum(tau.max(axis=1), -tau.min(axis=1)) + 0.0
    np.square(tau, out=tau)
    out: dict[str, dict[str, float | None]] = {}
    for i in range(n):
        out[f"q{i + 1}"] = {
            "rms_error": float(math.sqrt(integrals[n + i] / span)),
            "iae": integrals[i],
            "settling_time": settling[i],
            "peak_torque": float(peak[i]),
            "control_effort": float(tau[i].sum() * Ts),
            "chattering_index": float(dtau[i].sum() / duration),
            "reaching_time": reaching[i],
            "sign_reversals": reversals[i],
        }
    # no sample from error_time on: np.max's ValueError, as max |e[t ≥ error_time]| itself raises it
    after = abs_e[:, _suffix(t, error_time, ascending)]
    return RunMetrics(out, float(np.max(after)), float(np.max(abs_e[:, -1])))
