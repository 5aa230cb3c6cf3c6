"""Coupling order of `ntsmc cosim`: Gauss-Seidel (controller first) and Jacobi (step all, then exchange)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from ntsmc.cli import main
from ntsmc.fmu import COUPLINGS, FMI_VERSIONS, cosimulate, coupling_delay_effect
from ntsmc.laws import make_law
from ntsmc.metrics import SETTLE_TOL, settle_time
from ntsmc.models import TwoLinkArm
from ntsmc.scenarios import paper_scenario, run
from ntsmc.simulate import SimulationResult

# The Python oracle and the C core evaluate the laws in the same order (tests/test_native.py), but
# the laws' pow/exp/trig come from two libms: at these points ST-NTSMC's torques agree to a few ulp
# of the largest term (|τ| ≤ 50 N·m, terms of A up to ~1e3), so 1e-9 relative to 1 + |τ| is ample.
LAW_REL_TOL = 1e-9

SHORT = paper_scenario().with_(T=0.05)  # 500 steps: every claim below is per step


@pytest.mark.parametrize("v", FMI_VERSIONS)
def test_default_coupling_is_gauss_seidel_and_the_sampled_data_loop(v: int) -> None:
    default = cosimulate("st-ntsmc", v, SHORT)
    gs = cosimulate("st-ntsmc", v, SHORT, coupling="gauss-seidel")
    nat = run(SHORT, "st-ntsmc", engine="native")
    assert default.meta["coupling"] == "gauss-seidel"
    for name in ("q", "qdot", "tau", "s", "z"):
        np.testing.assert_array_equal(getattr(default, name), getattr(gs, name), err_msg=name)
        np.testing.assert_array_equal(getattr(gs, name), getattr(nat, name), err_msg=name)


@pytest.mark.parametrize("v", FMI_VERSIONS)
def test_jacobi_torque_is_the_law_at_the_previous_measurement(v: int) -> None:
    """τ_k = u(t_k, q(t_k−1), q̇(t_k−1), z_k) for k ≥ 1, τ_0 = u(t_0, q(t_0), q̇(t_0), z_0).

    And z advances with s(t_k, q(t_k)), the row's s.
    """
    res = cosimulate("st-ntsmc", v, SHORT, coupling="jacobi")
    law = make_law("st-ntsmc", TwoLinkArm(SHORT.nominal))
    z = np.zeros(2)
    for k in range(len(res.t) - 1):
        t = float(res.t[k])
        m = max(k - 1, 0)  # the measurement the controller holds when its outputs are read at t_k
        xd, vd, ad = SHORT.reference(t)
        u, _ = law.control(t, res.q[m], res.qdot[m], xd, vd, ad, z)
        np.testing.assert_allclose(res.tau[k], u, rtol=0, atol=LAW_REL_TOL * (1 + np.abs(u).max()), err_msg=f"k={k}")
        np.testing.assert_array_equal(res.z[k], z, err_msg=f"k={k}")
        _, s_true = law.control(t, res.q[k], res.qdot[k], xd, vd, ad, z)
        np.testing.assert_allclose(res.s[k], s_true, rtol=0, atol=LAW_REL_TOL, err_msg=f"s, k={k}")
        z = law.z_update(SHORT.Ts, res.s[k], z)  # doStep at t_k holds q(t_k): the row's s


def test_jacobi_rows_hold_the_tracking_error_of_the_plant_state() -> None:
    res = cosimulate("ntsmc-sat", 2, SHORT, coupling="jacobi")
    qd = np.array([SHORT.reference(float(t))[0] for t in res.t])
    np.testing.assert_allclose(res.e, res.q - qd, rtol=0, atol=1e-15)  # e = q − q_d: one subtraction


def test_jacobi_delays_the_loop_and_gauss_seidel_does_not() -> None:
    """The two orders are different loops: a measurable difference within 0.05 s, none at t_0 and t_1."""
    gs = cosimulate("c-tsmc", 3, SHORT)
    ja = cosimulate("c-tsmc", 3, SHORT, coupling="jacobi")
    np.testing.assert_array_equal(gs.q[:2], ja.q[:2])  # both apply τ_0 = u(t_0, q(t_0)) over the first step
    np.testing.assert_array_equal(gs.tau[0], ja.tau[0])
    assert np.any(gs.tau[1] != ja.tau[1])  # from t_1 on, Jacobi's τ is computed from q(t_0)
    assert np.max(np.abs(gs.q - ja.q)) > 1e-9


def test_explicit_time_points_and_step_sizes_equal_the_default_grid() -> None:
    K = int(round(SHORT.T / SHORT.Ts))
    for c in COUPLINGS:
        a = cosimulate("ntsmc-smooth", 2, SHORT, coupling=c)
        b = cosimulate(
            "ntsmc-smooth", 2, SHORT, coupling=c, time_points=np.arange(K + 1) * SHORT.Ts, step_sizes=[SHORT.Ts] * K
        )
        np.testing.assert_array_equal(a.q, b.q)
        np.testing.assert_array_equal(a.t, b.t)


def test_coupling_and_time_arguments_are_checked() -> None:
    with pytest.raises(ValueError, match="coupling must be one of gauss-seidel, jacobi"):
        cosimulate("st-ntsmc", 2, SHORT, coupling="parallel")
    with pytest.raises(ValueError, match="time_points must be 501 increasing"):
        cosimulate("st-ntsmc", 2, SHORT, time_points=[0.0, 1.0])
    with pytest.raises(ValueError, match="step_sizes must be 500 positive"):
        cosimulate("st-ntsmc", 2, SHORT, step_sizes=[-1e-4] * 500)


def test_cli_cosim_coupling_option(tmp_path: Path) -> None:
    out = tmp_path / "jacobi.csv"
    res = CliRunner().invoke(
        main, ["cosim", "--fmi", "2", "--law", "ntsmc-sign", "--T", "0.05", "--coupling", "jacobi", "--out", str(out)]
    )
    assert res.exit_code == 0, res.output
    got = SimulationResult.from_csv(out)
    ref = cosimulate("ntsmc-sign", 2, SHORT, coupling="jacobi")
    for name in ("t", "q", "qdot", "tau", "s", "z"):
        np.testing.assert_array_equal(getattr(got, name), getattr(ref, name), err_msg=name)
    bad = CliRunner().invoke(main, ["cosim", "--T", "0.01", "--coupling", "parallel"])
    assert bad.exit_code == 2 and "parallel" in bad.output


def test_delay_effect_is_measured_from_both_loops() -> None:
    """coupling_delay_effect's figures are those of the two loops it runs (2 s: reaching and sliding are covered)."""
    sc = paper_scenario().with_(T=2.0)
    d = coupling_delay_effect("st-ntsmc", 2, sc, window_start=1.0)
    gs = cosimulate("st-ntsmc", 2, sc)
    ja = cosimulate("st-ntsmc", 2, sc, coupling="jacobi")
    assert d["max_dq"] == [float(np.max(np.abs(ja.q[:, j] - gs.q[:, j]))) for j in range(2)]
    assert d["settling_time"]["jacobi"] == [settle_time(ja.t, ja.e[:, j], SETTLE_TOL) for j in range(2)]
    win = ja.t >= 1.0
    assert d["steady_s"]["gauss-seidel"] == [float(np.max(np.abs(gs.s[win, j]))) for j in range(2)]
    # the delay is felt: measured 4.8e-5 and 1.5e-4 rad on the 10 s paper scenario (README)
    assert min(d["max_dq"]) > 1e-6
