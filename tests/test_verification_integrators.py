"""The machinery the checks' integrations run on: CasADi functions translated into Python, the side-by-side
RK45 of Theorem 9, and the runner's worker processes. Each must give what the slow original gives."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ntsmc import verification
from ntsmc.verification.compiled import agreement, scalar_function
from ntsmc.verification.reaching import STRun, st_runs
from ntsmc.verification.rk45 import dopri45_lanes
from ntsmc.verification.theorem4 import eps_rhs, polar_rhs

SEED = 20150101


# --------------------------------------------------------- translated CasADi functions
@pytest.mark.parametrize("n", [1, 2, 3])
def test_translated_right_hand_sides_give_casadis_bits(n: int) -> None:
    rng = np.random.default_rng(SEED + n)
    polar, eps = [], []
    for _ in range(200):
        u = rng.normal(size=n)
        p = (10.0 ** rng.uniform(-1, 1.5, n), 10.0 ** rng.uniform(-1, 1.5, n), rng.uniform(0.05, 0.95))
        x = np.concatenate([[10.0 ** rng.uniform(-14, 2)], u / np.linalg.norm(u), [rng.uniform(0, 60)]])
        polar.append((x, *p, 10.0 ** rng.uniform(-1, 1)))
        eps.append((rng.uniform(0, 60), u * 10.0 ** rng.uniform(-10, 1), *p, 10.0 ** rng.uniform(-1, 1)))
    assert agreement(polar_rhs(n), scalar_function(polar_rhs(n)), polar) == 0.0
    assert agreement(eps_rhs(n), scalar_function(eps_rhs(n)), eps) == 0.0


def test_every_translated_operation_matches_casadi_including_inf_and_nan() -> None:
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    exprs = [
        x + y,
        x - y,
        x * y,
        x / y,
        -x,
        x**2,
        2 * x,
        1 / x,
        ca.exp(x),
        ca.log(x),
        ca.sqrt(x),
        ca.sin(x),
        ca.cos(x),
        ca.tan(x),
        ca.fabs(x),
        ca.sign(x),
        x**y,
        x**0.3,
        ca.fmin(x, y),
        ca.fmax(x, y),
    ]
    fn = ca.Function("ops", [x, y], [ca.vertcat(*exprs)])
    compiled = scalar_function(fn)
    # ordinary points, and the ones where Python raises and C returns inf or NaN (1/0, log 0, sqrt and pow of
    # negatives, exp overflow): those are handed back to CasADi
    points = [(a, b) for a in (-2.5, -1.0, -0.0, 0.0, 0.7, 3.0, 800.0) for b in (-1.5, 0.0, 0.5, 2.0)]
    assert agreement(fn, compiled, points) == 0.0
    assert np.isinf(compiled(0.0, 1.0)[0][7, 0])  # 1/x at 0: inf, as CasADi gives


def test_an_operation_without_a_translation_is_refused() -> None:
    x = ca.SX.sym("x")
    with pytest.raises(ValueError, match="not translated"):
        scalar_function(ca.Function("f", [x], [ca.atan2(x, 2 * x)]))


# ------------------------------------------------------ RK45 lanes against solve_ivp
class _Oscillators:
    """y'' + 2ζωy' + ω²y = 0 per lane, event: y crosses 0.5·y(0)·sign; a lane ends at its first event."""

    def __init__(self, omega: np.ndarray, zeta: np.ndarray, level: np.ndarray) -> None:
        self.omega, self.zeta, self.level = omega, zeta, level
        self.points: dict[int, list[tuple[float, list[float]]]] = {i: [] for i in range(omega.size)}
        self.ends: dict[int, tuple[float, int | None]] = {}

    def rhs(self, t: np.ndarray, y: np.ndarray) -> np.ndarray:
        return np.stack([y[1], -2 * self.zeta * self.omega * y[1] - self.omega**2 * y[0]])

    def rhs_lane(self, i: int, t: float, y: list[float]) -> list[float]:
        w, z = float(self.omega[i]), float(self.zeta[i])
        return [y[1], -2 * z * w * y[1] - w**2 * y[0]]

    def events(self, t: np.ndarray, y: np.ndarray) -> np.ndarray:
        return np.stack([y[0] - self.level])

    def events_lane(self, i: int, t: float, y: list[float]) -> list[float]:
        return [y[0] - float(self.level[i])]

    def output(self, lanes: np.ndarray, t: np.ndarray, y: np.ndarray) -> None:
        for k, i in enumerate(lanes):
            self.points[int(i)].append((float(t[k]), y[:, k].tolist()))

    def segment_end(self, i: int, t: float, y: list[float], event: int | None):
        self.ends[i] = (t, event)
        return None


def test_lanes_take_the_steps_solve_ivp_takes() -> None:
    rng = np.random.default_rng(SEED)
    L = 7
    omega, zeta = 10.0 ** rng.uniform(-0.5, 1, L), rng.uniform(0.0, 0.8, L)
    y0 = rng.normal(size=(L, 2))
    level = 0.3 * y0[:, 0]
    level[-1] = 1e9  # never reached: the last lane runs to its t_bound
    rtol = [1e-11] * (L - 2) + [1e-6, 1e-13]
    atol = [1e-14] * L
    prob = _Oscillators(omega, zeta, level)
    dopri45_lanes(prob, [(0.0, list(y0[i]), 5.0) for i in range(L)], rtol, atol)
    for i in range(L):

        def f(t: float, y: np.ndarray, i: int = i) -> np.ndarray:
            return np.array(prob.rhs_lane(i, t, list(y)))

        def ev(t: float, y: np.ndarray, i: int = i) -> float:
            return float(y[0] - level[i])

        ev.terminal = True
        ref = solve_ivp(f, (0.0, 5.0), y0[i], method="RK45", rtol=rtol[i], atol=atol[i], events=ev)
        t_got = np.array([p[0] for p in prob.points[i]])
        y_got = np.array([p[1] for p in prob.points[i]]).T
        assert t_got.size == ref.t.size - 1, i  # the same steps: solve_ivp's first point is the initial one
        # The step sizes follow the error estimate, a difference of nearly equal sums (1e-11 of the terms at
        # rtol 1e-11); formed term by term here and by BLAS in scipy, it differs from the 5th digit on, and so do
        # the step times (measured: 1e-5; at rtol 1e-13 the estimate is rounding itself, and the step times agree
        # to 1e-3 only); the solution and the event times agree to the integration's accuracy.
        np.testing.assert_allclose(t_got, ref.t[1:], rtol=1e-4 if rtol[i] >= 1e-11 else 1e-2, atol=0)
        scale = np.abs(ref.y).max()
        np.testing.assert_allclose(y_got[:, -1], ref.y[:, -1], rtol=0, atol=max(100 * rtol[i], 1e-9) * scale)
        t_end, event = prob.ends[i]
        if ref.status == 1:
            assert event == 0 and t_end == pytest.approx(float(ref.t_events[0][0]), rel=max(100 * rtol[i], 1e-9))
        else:
            assert event is None and t_end == 5.0


def test_runs_side_by_side_are_the_runs_alone() -> None:
    runs = [
        STRun(9.0, 5.0, 1.0, 0.0, "worst_for_V", 0.2),
        STRun(3.0, 20.0, -0.3, 2.0, "sinusoid", 0.1),
        STRun(12.0, 2.0, 0.05, -0.4, "plus_delta", 0.05, rtol=1e-13),
        STRun(1.5, 1.2, 4.0, 1.0, "none", 0.0),
    ]
    together = st_runs(runs)
    alone = [st_runs([r])[0] for r in runs]
    assert together == alone  # lanes share no state: bit for bit
    assert all(math.isfinite(r["T"]) and r["max_rel_V_rise"] < 0 for r in together)


# ------------------------------------------------------------- the runner's workers
def test_checks_in_worker_processes_give_the_records_of_one_process() -> None:
    ids = ["nonsingularity", "surface-derivative", "linear-limit"]  # cheap, deterministic; given out of order
    seen: list[str] = []
    parallel = verification.run(ids, progress=lambda cid, rec: seen.append(cid), jobs=2)
    serial = verification.run(ids, jobs=1)
    assert [r["id"] for r in parallel] == ["surface-derivative", "nonsingularity", "linear-limit"]  # CHECKS order
    assert sorted(seen) == sorted(ids)
    for a, b in zip(parallel, serial):
        a["evidence"].pop("seconds"), b["evidence"].pop("seconds")
        assert a == b
