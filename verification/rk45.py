"""The Dormand–Prince 5(4) integrator of scipy's ``solve_ivp(method="RK45")``, for many small systems at once.

A small system integrated in many short segments (the super-twisting runs of Theorem 9 restart at
every sign change of ξ₁) spends its time in scipy's per-step machinery, not in the arithmetic: about
60 µs a step for a 3-state system, 128,000 steps for the check. `dopri45_lanes` takes the same steps
for L independent systems ("lanes") side by side, one numpy operation per lane-wise expression: the
tableau and the quartic dense output of scipy's RK45, the initial step of ``select_initial_step``,
the RMS error norm, the step-size control (safety 0.9, factors 0.2..10, no growth right after a
rejection, failure below 10 ulp of t) and ``solve_ivp``'s events (all terminal, either direction:
the first sign change in a step, located by brentq on the dense output, xtol = rtol = 4ε). Each lane
takes exactly the steps it would take alone. The error estimate, a difference of nearly
equal sums, is formed term by term where scipy forms it by BLAS, so the step sizes agree with
scipy's to about 1e-5 and the solution to the integration's accuracy, not bit for bit
(tests/test_verification_integrators.py compares the two).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Protocol

import numpy as np
from scipy.optimize import brentq

from ntsmc.verification.symbolic import Array

EPS = 2.220446049250313e-16  # np.finfo(float).eps
SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
ERROR_EXPONENT = -1.0 / 5.0  # the error estimator's order is 4
# Dormand–Prince 5(4), scipy.integrate._ivp.rk.RK45
C = (0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0)
A = (
    (),
    (1 / 5,),
    (3 / 40, 9 / 40),
    (44 / 45, -56 / 15, 32 / 9),
    (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
    (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
)
B = (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84)
E = (-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40)
P = (
    (1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432),
    (0.0, 0.0, 0.0, 0.0),
    (0.0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799),
    (0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072),
    (0.0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632),
    (0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844),
    (0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423),
)

Vector = list[float]
Segment = tuple[float, Vector, float]  # (t0, y0, t_bound) of one solve_ivp call
Rhs = Callable[[float, Vector], Vector]
Event = Callable[[float, Vector], float]


def _rms(x: Sequence[float]) -> float:
    return math.sqrt(sum(v * v for v in x)) / len(x) ** 0.5


def _initial_step(fun: Rhs, t0: float, y0: Vector, t_bound: float, f0: Vector, rtol: float, atol: float) -> float:
    """scipy.integrate._ivp.common.select_initial_step (direction +1, no max_step, order 4)."""
    interval = abs(t_bound - t0)
    if interval == 0.0:
        return 0.0
    scale = [atol + abs(v) * rtol for v in y0]
    d0 = _rms([v / s for v, s in zip(y0, scale)])
    d1 = _rms([v / s for v, s in zip(f0, scale)])
    h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
    h0 = min(h0, interval)
    y1 = [v + h0 * f for v, f in zip(y0, f0)]
    f1 = fun(t0 + h0, y1)
    d2 = _rms([(a - b) / s for a, b, s in zip(f1, f0, scale)]) / h0
    h1 = max(1e-6, h0 * 1e-3) if d1 <= 1e-15 and d2 <= 1e-15 else (0.01 / max(d1, d2)) ** (1 / 5)
    return min(100 * h0, h1, interval)


def _dense(t_old: float, h: float, y_old: Vector, K: list[Vector]) -> Callable[[float], Vector]:
    """RK45's quartic interpolant over the last step (scipy's RkDenseOutput with Q = KᵀP)."""
    n = len(y_old)
    Q = [[sum(K[s][i] * P[s][j] for s in range(7)) for j in range(4)] for i in range(n)]

    def sol(t: float) -> Vector:
        x = (t - t_old) / h
        p = (x, x * x, x * x * x, x * x * x * x)
        return [h * (q[0] * p[0] + q[1] * p[1] + q[2] * p[2] + q[3] * p[3]) + y for q, y in zip(Q, y_old)]

    return sol


class LaneProblem(Protocol):
    """L systems y' = f_i(t, y) of n states, integrated side by side by `dopri45_lanes`.

    `rhs` and `events` evaluate every lane at once (t of shape (L,), y of shape (n, L)); `rhs_lane` and
    `events_lane` one lane on floats, with the same expressions (so that a sign change seen by `events` is
    bracketed by `events_lane`). A lane's parameters may change between its segments: `segment_end` may
    change them before it returns the lane's next segment.
    """

    def rhs(self, t: Array, y: Array) -> Array: ...

    def rhs_lane(self, i: int, t: float, y: Vector) -> Vector: ...

    def events(self, t: Array, y: Array) -> Array: ...

    def events_lane(self, i: int, t: float, y: Vector) -> Vector: ...

    def output(self, lanes: Array, t: Array, y: Array) -> None:
        """The lanes' new output points (one per accepted step; at an event, the event point instead)."""

    def segment_end(self, i: int, t: float, y: Vector, event: int | None) -> Segment | None:
        """Lane i's segment ended at (t, y): at event number `event` (terminal), or (None) at its t_bound or
        because its step fell below 10 ulp of t (solve_ivp's status 0 and -1). Returns the lane's next segment
        (t0, y0, t_bound) or None when the lane is done."""


def dopri45_lanes(
    problem: LaneProblem,
    segments: Sequence[Segment],
    rtol: Sequence[float],
    atol: Sequence[float],
) -> None:
    """Integrate each lane's segments (its first one given as (t0, y0, t_bound), the next ones returned by
    problem.segment_end) as consecutive solve_ivp(method="RK45", events=...) calls would, until every lane
    is done. Results are what the problem records from `output` and `segment_end`."""
    L = len(segments)
    n = len(segments[0][1])
    rt = np.maximum(np.asarray(rtol, dtype=float), 100 * EPS)
    at = np.asarray(atol, dtype=float)
    t = np.zeros(L)
    t_bound = np.zeros(L)
    y = np.zeros((n, L))
    f = np.zeros((n, L))
    h_abs = np.zeros(L)
    g = np.zeros((0, L))
    rejected = np.zeros(L, dtype=bool)
    running = np.ones(L, dtype=bool)

    def start(i: int, seg: Segment | None) -> None:
        nonlocal g
        if seg is None:
            running[i] = False
            return
        t0, y0, tb = float(seg[0]), [float(v) for v in seg[1]], float(seg[2])
        t[i], t_bound[i], y[:, i] = t0, tb, y0
        f0 = problem.rhs_lane(i, t0, y0)
        f[:, i] = f0
        h_abs[i] = _initial_step(lambda s, v: problem.rhs_lane(i, s, v), t0, y0, tb, f0, float(rt[i]), float(at[i]))
        ev = problem.events_lane(i, t0, y0)
        if g.shape[0] != len(ev):
            g = np.zeros((len(ev), L))
        g[:, i] = ev
        rejected[i] = False

    for i, seg in enumerate(segments):
        start(i, seg)
    a1, a2, a3, a4, a5 = A[1:]
    with np.errstate(all="ignore"):  # lanes that are done keep stepping in place; their values are not used
        while running.any():
            min_step = 10 * np.abs(np.nextafter(t, np.inf) - t)
            h_abs = np.where(~rejected & (h_abs < min_step), min_step, h_abs)
            too_small = running & (h_abs < min_step)
            go = running & ~too_small
            for i in np.flatnonzero(too_small):
                start(i, problem.segment_end(i, float(t[i]), y[:, i].tolist(), None))
            t_new = np.where(go, np.minimum(t + h_abs, t_bound), t)
            h = t_new - t
            h_abs = np.where(go, np.abs(h), h_abs)
            k0 = f
            k1 = problem.rhs(t + C[1] * h, y + (k0 * a1[0]) * h)
            k2 = problem.rhs(t + C[2] * h, y + (k0 * a2[0] + k1 * a2[1]) * h)
            k3 = problem.rhs(t + C[3] * h, y + (k0 * a3[0] + k1 * a3[1] + k2 * a3[2]) * h)
            k4 = problem.rhs(t + C[4] * h, y + (k0 * a4[0] + k1 * a4[1] + k2 * a4[2] + k3 * a4[3]) * h)
            k5 = problem.rhs(t + C[5] * h, y + (k0 * a5[0] + k1 * a5[1] + k2 * a5[2] + k3 * a5[3] + k4 * a5[4]) * h)
            y_new = y + h * (k0 * B[0] + k2 * B[2] + k3 * B[3] + k4 * B[4] + k5 * B[5])
            f_new = problem.rhs(t + h, y_new)
            err = (k0 * E[0] + k2 * E[2] + k3 * E[3] + k4 * E[4] + k5 * E[5] + f_new * E[6]) * h
            err = err / (at + np.maximum(np.abs(y), np.abs(y_new)) * rt)
            error_norm = np.sqrt((err * err).sum(axis=0)) / n**0.5
            ok = error_norm < 1
            grow = np.where(error_norm == 0, MAX_FACTOR, np.minimum(MAX_FACTOR, SAFETY * error_norm**ERROR_EXPONENT))
            grow = np.where(rejected, np.minimum(1.0, grow), grow)
            shrink = np.fmax(MIN_FACTOR, SAFETY * error_norm**ERROR_EXPONENT)  # fmax: a NaN error shrinks by 0.2
            h_abs = np.where(go, h_abs * np.where(ok, grow, shrink), h_abs)
            acc = go & ok
            rejected = np.where(go, ~ok, rejected)
            if not acc.any():
                continue
            g_new = problem.events(t_new, y_new)
            crossed = ((g <= 0) & (g_new >= 0)) | ((g >= 0) & (g_new <= 0))
            fired = acc & crossed.any(axis=0)
            plain = acc & ~fired
            t_old, y_old = t.copy(), y.copy()
            t = np.where(acc, t_new, t)
            y = np.where(acc, y_new, y)
            f = np.where(acc, f_new, f)
            g = np.where(plain, g_new, g)
            lanes = np.flatnonzero(plain)
            if lanes.size:
                problem.output(lanes, t[lanes], y[:, lanes])
                for i in lanes[t[lanes] >= t_bound[lanes]]:
                    start(i, problem.segment_end(i, float(t[i]), y[:, i].tolist(), None))
            for i in np.flatnonzero(fired):
                ks = [k[:, i].tolist() for k in (k0, k1, k2, k3, k4, k5, f_new)]
                sol = _dense(float(t_old[i]), float(h[i]), y_old[:, i].tolist(), ks)
                roots = [
                    (
                        brentq(
                            lambda s, j=j, i=i, sol=sol: problem.events_lane(i, s, sol(s))[j],
                            float(t_old[i]),
                            float(t[i]),
                            xtol=4 * EPS,
                            rtol=4 * EPS,
                        ),
                        j,
                    )
                    for j in np.flatnonzero(crossed[:, i])
                ]
                root, j = min(roots)
                y_ev = sol(root)
                problem.output(np.array([i]), np.array([root]), np.array(y_ev).reshape(n, 1))
                start(i, problem.segment_end(i, root, y_ev, int(j)))
