"""ntsmc.simulate: zero-order hold semantics, RK4 accuracy, references, result files, convergence."""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
import pytest

from ntsmc.laws import STNTSMC, make_law
from ntsmc.plants import ArmPlant, DoubleIntegrator, TwoLinkArm
from ntsmc.references import CallableReference, SineReference, TableReference
from ntsmc.result import SimulationResult
from ntsmc.simulate import n_substeps, simulate

CONVERGED = 1e-6  # rad: ST-NTSMC on the paper scenario holds |e| ~ 1e-8 after 2 s; 1e-6 leaves 100x margin


class ConstantLaw:
    """u = const, to check the hold and the integrator without a feedback law in the way."""

    name = "constant"

    def __init__(self, u: float) -> None:
        self.model = DoubleIntegrator(1)
        self.u = np.array([u])

    def control(self, t, x1, x2, xd, xd_dot, xd_ddot, z):
        return self.u.copy(), x1 - xd

    def z_update(self, Ts, s, z):
        return z


class UnitPlant:
    n = 1

    def accel(self, t, q, qdot, tau):
        return tau.copy()


ZERO_REF = CallableReference(lambda t: (0.0, 0.0, 0.0), n=1)


def test_constant_input_is_integrated_exactly() -> None:
    """q̈ = u constant is a polynomial of degree 2: RK4 is exact up to rounding."""
    res = simulate(ConstantLaw(2.0), UnitPlant(), ZERO_REF, [1.0], [0.5], T=1.0, Ts=0.01)
    np.testing.assert_allclose(res.q[:, 0], 1.0 + 0.5 * res.t + res.t**2, atol=1e-12)
    assert res.t.size == 101 and res.tau.shape == (101, 1)


def test_zero_order_hold_delays_nothing() -> None:
    """A law reading q at t_k acts on [t_k, t_k+1): the first sample already applies u_0."""

    class Step(ConstantLaw):
        def control(self, t, x1, x2, xd, xd_dot, xd_ddot, z):
            return np.array([1.0 if t >= 0.05 - 1e-12 else 0.0]), x1

    res = simulate(Step(0.0), UnitPlant(), ZERO_REF, [0.0], [0.0], T=0.1, Ts=0.01)
    k = 5  # t = 0.05: the step is applied over [0.05, 0.06)
    assert res.qdot[k, 0] == 0.0 and res.qdot[k + 1, 0] == pytest.approx(0.01, abs=1e-15)


def test_rk4_is_fourth_order() -> None:
    """Error of the undriven arm at 0.2 s against a reference at h/16 falls ~16x per halving."""
    plant = ArmPlant(friction=True, disturbance=True)
    law = ConstantLaw(0.0)
    law.model = TwoLinkArm()
    law.u = np.zeros(2)
    ref = CallableReference(lambda t: (np.zeros(2), np.zeros(2), np.zeros(2)), n=2)
    run = lambda h: simulate(law, plant, ref, [1.3, 0.3], [0.0, 0.0], T=0.2, Ts=0.02, h=h).q[-1]  # noqa: E731
    fine = run(0.02 / 64)
    e1, e2 = np.abs(run(0.02 / 2) - fine).max(), np.abs(run(0.02 / 4) - fine).max()
    assert 12.0 < e1 / e2 < 20.0  # 16 for an exactly fourth-order method


def test_substeps() -> None:
    assert n_substeps(1e-4, None) == 1
    assert n_substeps(1e-4, 1e-4 / 3) == 3
    assert n_substeps(1e-4, 4e-5) == 3
    with pytest.raises(ValueError, match="h"):
        n_substeps(1e-4, 2e-4)
    with pytest.raises(ValueError, match="Ts"):
        n_substeps(0.0, None)


def test_st_integral_state_follows_sign_of_s() -> None:
    law = STNTSMC(DoubleIntegrator(1), k2=5.0)
    res = simulate(law, UnitPlant(), CallableReference(lambda t: (0.0, 0.0, 0.0), 1), [1.0], [0.0], T=0.01, Ts=1e-3)
    dz = np.diff(res.z[:, 0])
    np.testing.assert_allclose(dz, -1e-3 * 5.0 * np.sign(res.s[:-1, 0]), atol=1e-15)


def test_table_reference_matches_the_sine() -> None:
    sine = SineReference()
    t = np.linspace(0, 10, 2001)
    table = TableReference(t, np.array([sine(tk)[0] for tk in t]))
    for tk in (0.3, 4.2, 7.77):
        qd, vd, ad = table(tk)
        q_ref, v_ref, a_ref = sine(tk)
        np.testing.assert_allclose(qd, q_ref, atol=1e-9)  # cubic spline, h = 5 ms: O(h⁴)
        np.testing.assert_allclose(vd, v_ref, atol=1e-6)
        np.testing.assert_allclose(ad, a_ref, atol=1e-3)


def test_reference_validation() -> None:
    with pytest.raises(ValueError, match="amplitude"):
        SineReference(offset=(1.0, 1.0), amplitude=(0.1, 0.2, 0.3))
    with pytest.raises(ValueError, match="omega"):
        SineReference(omega=-1.0)
    with pytest.raises(ValueError, match="increasing"):
        TableReference([0, 2, 1, 3], [0, 0, 0, 0])


def test_dimension_mismatch_is_an_error() -> None:
    with pytest.raises(ValueError, match="dimensions"):
        simulate(make_law("st-ntsmc", DoubleIntegrator(1)), ArmPlant(), SineReference(), [0, 0], [0, 0], T=0.1)
    with pytest.raises(ValueError, match="q0"):
        simulate(make_law("st-ntsmc", TwoLinkArm()), ArmPlant(), SineReference(), [0, np.nan], [0, 0], T=0.1)


def test_result_files_round_trip(tmp_path) -> None:
    law = make_law("st-ntsmc", TwoLinkArm())
    res = simulate(law, ArmPlant(), SineReference(), [1.3, 0.3], [0, 0], T=0.05)
    back = SimulationResult.from_csv(res.to_csv(tmp_path / "r.csv"))
    for name in ("t", "q", "qdot", "e", "edot", "s", "tau", "z"):
        np.testing.assert_array_equal(getattr(back, name), getattr(res, name))  # shortest round-trip form
    header = (tmp_path / "r.csv").read_text().splitlines()[0]
    assert header == "t,q1,q2,qdot1,qdot2,e1,e2,edot1,edot2,s1,s2,tau1,tau2,z1,z2"
    npz = SimulationResult.from_npz(res.to_npz(tmp_path / "r.npz"))
    np.testing.assert_array_equal(npz.tau, res.tau)
    assert npz.meta["law"] == "st-ntsmc"


def test_st_ntsmc_converges_on_the_paper_scenario(paper_oracle: Callable[[str], SimulationResult]) -> None:
    res = paper_oracle("st-ntsmc")
    late = res.t >= 2.0
    assert np.abs(res.e[late]).max() < CONVERGED
    assert np.all(np.isfinite(res.tau))
    # the error actually started large: the test is not passing on a trivially small trajectory
    assert np.abs(res.e[0]).max() == pytest.approx(0.5)
    assert math.isclose(res.t[-1], 10.0)


def test_every_keeps_every_nth_row_and_the_last() -> None:
    from ntsmc.scenarios import paper_scenario, run

    res = run(paper_scenario().with_(T=0.0105), "st-ntsmc")  # 106 rows: 105 is not a multiple of 10
    dec = res.every(10)
    np.testing.assert_array_equal(dec.t, res.t[[*range(0, 106, 10), 105]])
    np.testing.assert_array_equal(dec.tau, res.tau[[*range(0, 106, 10), 105]])
    assert res.every(1) is res
    with pytest.raises(ValueError, match="every must be an integer >= 1"):
        res.every(0)
