"""Coupling order of `ntsmc cosim`: Gauss-Seidel (controller first) and Jacobi (step all, then exchange)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from ntsmc.cli import main
from ntsmc.delay import (
    HISTORY,
    REDUCTION_TARGET,
    correction,
    delay_effect,
    delay_runs,
    deviation,
    jacobi_estimates,
    nominal_step,
    remember,
    sensitivity,
)
from ntsmc.fmu import COUPLINGS, FMI_VERSIONS, cosimulate
from ntsmc.laws import LAW_NAMES, make_law
from ntsmc.metrics import SETTLE_TOL, settle_time
from ntsmc.plants import ArmParams, TwoLinkArm
from ntsmc.result import SimulationResult
from ntsmc.scenarios import mismatch_scenario, paper_scenario, run

from fmi_driver import FMU, OK, Instance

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
    """delay_effect's figures are those of the two loops it runs (2 s: reaching and sliding are covered)."""
    sc = paper_scenario().with_(T=2.0)
    d = delay_effect("st-ntsmc", 2, sc, window_start=1.0)
    gs = cosimulate("st-ntsmc", 2, sc)
    ja = cosimulate("st-ntsmc", 2, sc, coupling="jacobi")
    assert d["max_dq"] == [float(np.max(np.abs(ja.q[:, j] - gs.q[:, j]))) for j in range(2)]
    assert d["settling_time"]["jacobi"] == [settle_time(ja.t, ja.e[:, j], SETTLE_TOL) for j in range(2)]
    win = ja.t >= 1.0
    assert d["steady_s"]["gauss-seidel"] == [float(np.max(np.abs(gs.s[win, j]))) for j in range(2)]
    # the delay is felt: measured 4.8e-5 and 1.5e-4 rad on the 10 s paper scenario (README)
    assert min(d["max_dq"]) > 1e-6


# ---- the stale-measurement compensation (compensate_delay) -------------------------------------------


@pytest.mark.parametrize("v", FMI_VERSIONS)
def test_compensated_jacobi_torque_is_the_law_at_the_estimate(v: int) -> None:
    """With compensate_delay, τ_k = u(t_k, x̂_k, z_k), x̂_k the estimate of ntsmc.delay.jacobi_estimates.

    x̂_k = Φ_h(x_k−1, τ_k−1) + the correction of the residuals: recomputed here from the rows of the
    run (the plant states x_k and the torques τ_k it held). The law is compared at LAW_REL_TOL (two
    libms); the estimate itself is checked to the bit in test_stale_estimate_is_the_prediction_to_the_bit.
    """
    res = cosimulate("st-ntsmc", v, SHORT, coupling="jacobi", compensate_delay=True)
    assert res.meta["compensate_delay"] is True
    x = np.hstack([res.q, res.qdot])
    est = jacobi_estimates(x, res.tau, SHORT.Ts, SHORT.nominal)
    law = make_law("st-ntsmc", TwoLinkArm(SHORT.nominal))
    for k in range(len(res.t) - 1):
        t = float(res.t[k])
        xd, vd, ad = SHORT.reference(t)
        u, _ = law.control(t, est[k, :2], est[k, 2:], xd, vd, ad, res.z[k])
        np.testing.assert_allclose(res.tau[k], u, rtol=0, atol=LAW_REL_TOL * (1 + np.abs(u).max()), err_msg=f"k={k}")
    # and the estimate is closer to x_k than the stale x_k−1: at t_1 (no residual yet: the nominal model
    # alone, which ignores the friction (49)) and by 1000 times from t_3 on, once residuals are measured
    err, stale = np.abs(est - x).max(axis=1), np.abs(x[:-1] - x[1:]).max(axis=1)
    assert err[1] < stale[0]
    assert np.all(err[3:] < 1e-3 * stale[2:])


@pytest.mark.parametrize("v", FMI_VERSIONS)
def test_compensation_changes_nothing_under_gauss_seidel(v: int) -> None:
    """A master that sets q, q̇ before every read never leaves a stale measurement: the loop is bit-identical."""
    on = cosimulate("c-tsmc", v, SHORT, compensate_delay=True)
    off = cosimulate("c-tsmc", v, SHORT)
    for name in ("q", "qdot", "tau", "s", "z"):
        np.testing.assert_array_equal(getattr(on, name), getattr(off, name), err_msg=name)


def _external_reference_controller(fmu: FMU, compensate: bool) -> Instance:
    """A controller instance in step mode with q_d = q̇_d = q̈_d = 0 from its inputs, so e, ė are the q, q̇ it uses."""
    inst = Instance(fmu, name="c")
    assert inst.enter_init(0.0) == OK, inst.text()
    assert inst.set(["use_external_reference", "compensate_delay"], [True, compensate]) == OK, inst.text()
    assert inst.set(["law"], [2]) == OK, inst.text()  # NTSMC sat: any law; no integral state to advance
    assert inst.exit_init() == OK, inst.text()
    return inst


def _used(inst: Instance) -> list[float]:
    """The (q, q̇) the law used at the FMU's time: its e, ė (the reference is 0)."""
    return inst.real(["e[1]", "e[2]", "edot[1]", "edot[2]"])


@pytest.mark.parametrize("v", FMI_VERSIONS)
def test_stale_estimate_is_the_prediction_to_the_bit(unzipped_fmu, v: int) -> None:
    """The FMU's estimate while q, q̇ are stale is ntsmc.delay's, bit for bit, through each case of the rule.

    A master sequence with every case: a fresh first measurement (no prediction before the first step),
    Jacobi steps (stale read, then set), a set with unchanged values (fresh: a set, not a change, counts),
    and two doSteps without a set (the estimate is advanced from the estimate).
    """
    h = 1e-4
    nominal = ArmParams()
    names = ["q[1]", "q[2]", "qdot[1]", "qdot[2]"]
    with _external_reference_controller(unzipped_fmu("controller", v), True) as inst:
        x = [np.array([1.3, 0.3, 0.0, 0.0])]
        assert inst.set(names, list(x[0])) == OK
        assert _used(inst) == list(x[0])  # before the first doStep: fresh
        taus = [np.array(inst.real(["tau[1]", "tau[2]"]))]
        history: list[tuple[np.ndarray, np.ndarray]] = []
        pred = None
        for k in range(6):
            if pred is not None:
                history = remember(history, x[k] - pred, taus[k - 1])
            pred = nominal_step(nominal, x[k], taus[k], h)
            assert inst.do_step(k * h, h) == OK, inst.text()
            est = pred + correction(history, taus[k])
            assert _used(inst) == list(est), k  # stale: the estimate, to the bit
            taus.append(np.array(inst.real(["tau[1]", "tau[2]"])))
            # the plant's state: the prediction plus a drift the nominal model does not know
            x.append(pred + np.array([1e-7, -2e-7, 3e-4, -1e-4]) * (1 + 0.3 * k))
            assert inst.set(names, list(x[k + 1])) == OK
            assert _used(inst) == list(x[k + 1])  # set: the measurement itself
        # a set with the values it already holds is a fresh measurement: no estimate, a new residual
        k = 6
        assert inst.do_step(k * h, h) == OK
        assert inst.set(names, list(x[k])) == OK  # unchanged values
        assert _used(inst) == list(x[k])
        tau = np.array(inst.real(["tau[1]", "tau[2]"]))  # a fresh read: the torque a Gauss-Seidel master hands on
        history = remember(history, x[k] - pred, taus[k - 1])  # measured at t_6
        pred = nominal_step(nominal, x[k], taus[k], h)  # the prediction for t_7 (never used: the set came first)
        # two steps without a set: the first starts from the measurement, the second from the estimate
        history = remember(history, x[k] - pred, taus[k])  # measured at t_7 (the same x: a set, not a change)
        assert inst.do_step((k + 1) * h, h) == OK
        est = nominal_step(nominal, x[k], tau, h) + correction(history, tau)
        assert _used(inst) == list(est)
        tau2 = np.array(inst.real(["tau[1]", "tau[2]"]))  # a stale read: the torque a Jacobi master hands on
        assert inst.do_step((k + 2) * h, h) == OK
        assert _used(inst) == list(nominal_step(nominal, est, tau2, h) + correction(history, tau2))


@pytest.mark.parametrize("v", FMI_VERSIONS)
def test_a_change_of_step_size_drops_the_residual_history_and_its_correction(unzipped_fmu, v: int) -> None:
    """Residuals are measured over one step size (docs/equations.md, "Model and residual"): after Jacobi steps of
    h have built the history and a correction that moves every element of the estimate, a step of 2h drops it,
    and the estimate is the nominal prediction alone, to the bit, in each element (q1 too, the first the
    correction would have kept); the steps of 2h then build a new history."""
    h, nominal = 1e-4, ArmParams()
    names = ["q[1]", "q[2]", "qdot[1]", "qdot[2]"]
    with _external_reference_controller(unzipped_fmu("controller", v), True) as inst:
        x = np.array([1.3, 0.3, 0.0, 0.0])
        drift = np.array([1e-7, -2e-7, 3e-4, -1e-4])
        assert inst.set(names, list(x)) == OK
        tau = np.array(inst.real(["tau[1]", "tau[2]"]))  # before the first doStep: fresh, and held
        history: list[tuple[np.ndarray, np.ndarray]] = []
        pred, tau_prev = None, None
        for k in range(5):
            if pred is not None:
                history = remember(history, x - pred, tau_prev)
            pred, tau_prev = nominal_step(nominal, x, tau, h), tau
            assert inst.do_step(k * h, h) == OK, inst.text()
            assert _used(inst) == list(pred + correction(history, tau))
            tau = np.array(inst.real(["tau[1]", "tau[2]"]))  # stale: the torque a Jacobi master hands on
            x = pred + drift * (1 + k)
            assert inst.set(names, list(x)) == OK
        assert np.all(remember(history, x - pred, tau_prev)[-1][0] != 0.0)  # the residual the step of 2h drops
        assert inst.do_step(5 * h, 2 * h) == OK, inst.text()
        long = nominal_step(nominal, x, tau, 2 * h)
        assert _used(inst) == list(long)  # no correction: the history is gone
        tau2 = np.array(inst.real(["tau[1]", "tau[2]"]))
        x2 = long + drift
        assert inst.set(names, list(x2)) == OK
        assert inst.do_step(7 * h, 2 * h) == OK, inst.text()
        fresh = remember([], x2 - long, tau)  # the first residual over 2h
        assert _used(inst) == list(nominal_step(nominal, x2, tau2, 2 * h) + correction(fresh, tau2))


@pytest.mark.parametrize("v", FMI_VERSIONS)
def test_prediction_with_a_nominal_arm_singular_to_working_precision_is_refused_with_its_reason(
    unzipped_fmu, v: int
) -> None:
    """ntsmc_arm_rk4's guard (det M below half of l1^2 l2^2 m2 m1) refuses the doStep that predicts with such an
    arm, and the FMU logs why; the same arm's step is accepted without compensate_delay (nothing is predicted)."""
    names = ["q[1]", "q[2]", "qdot[1]", "qdot[2]"]
    arm = {"m1": 3e-16, "m2": 1.0, "l1": 1.0, "l2": 0.02}  # K ~ 3.5e15 (tests/test_native.py, SINGULAR_ARM)
    for compensate in (True, False):
        inst = Instance(unzipped_fmu("controller", v), name="c")
        with inst:
            assert inst.enter_init(0.0) == OK, inst.text()
            assert inst.set(["use_external_reference", "compensate_delay"], [True, compensate]) == OK
            assert inst.set(["law"], [2]) == OK, inst.text()
            assert inst.set(list(arm), list(arm.values())) == OK, inst.text()
            assert inst.exit_init() == OK, inst.text()
            assert inst.set(names, [0.5, 0.0, 0.0, 0.0]) == OK
            if compensate:
                assert inst.do_step(0.0, 1e-4) != OK
                assert "inertia M (48) is singular to working precision at a stage of the prediction" in inst.text()
            else:
                assert inst.do_step(0.0, 1e-4) == OK, inst.text()


@pytest.mark.parametrize("v", FMI_VERSIONS)
def test_without_compensation_a_stale_measurement_is_used_as_it_is(unzipped_fmu, v: int) -> None:
    names = ["q[1]", "q[2]", "qdot[1]", "qdot[2]"]
    with _external_reference_controller(unzipped_fmu("controller", v), False) as inst:
        assert inst.set(names, [1.3, 0.3, 0.5, -0.5]) == OK
        for k in range(3):
            assert inst.do_step(k * 1e-4, 1e-4) == OK
            assert _used(inst) == [1.3, 0.3, 0.5, -0.5]


# The requirement on the paper scenario (10 s, Ts = 1e-4 s): under Jacobi coupling with compensate_delay
# the max |Δq| to the delay-free loop is at least REDUCTION_TARGET (10) times smaller than without.
SMOOTH_LAWS = [law for law in LAW_NAMES if law != "ntsmc-sign"]


@pytest.mark.parametrize("law", SMOOTH_LAWS)
def test_compensation_makes_the_delay_deviation_ten_times_smaller(law: str) -> None:
    """Measured in ntsmc's Jacobi loop: 136 (C-TSMC) to 7300 (NTSMC sat) times smaller; the threshold is the
    requirement itself. Steady-state sliding precision and settling return to those of the delay-free loop."""
    d = delay_effect(law, 2)
    assert d["reduction"] >= REDUCTION_TARGET, d
    gs, comp = d["steady_s"]["gauss-seidel"], d["steady_s"]["jacobi-compensated"]
    # ST-NTSMC's |s| in steady state: 5.7e-7 → 1.6e-4 with the delay, back to 6.0e-7 with the compensation;
    # 1.25 leaves room for the residual error, far below the factor 280 the delay costs
    assert all(c <= 1.25 * g for c, g in zip(comp, gs, strict=True)), d["steady_s"]
    for j in range(2):  # the settling instant moves by no more than 2 samples
        a, b = d["settling_time"]["gauss-seidel"][j], d["settling_time"]["jacobi-compensated"][j]
        assert a is not None and b is not None and abs(a - b) <= 2 * SHORT.Ts + 1e-12, d["settling_time"]


def test_ntsmc_sign_compensated_deviation_is_the_loops_own_sensitivity() -> None:
    """NTSMC with sign switching chatters: its loop is not reproducible below ~1e-5 rad. A 1e-12 rad change of
    q1(0) moves the delay-free trajectory by 1.6e-5 rad over 10 s, so no compensation can bring the deviation
    below that floor, and a ratio over 10 s measures the floor. The requirement is therefore checked where the
    loop is reproducible, the first 2 s (reaching and the start of sliding, where the delay's 2.1e-4 rad is
    reached: 231 times smaller with compensation), and over 10 s the compensated deviation must be the floor's
    size (within 2 times the deviation a 1e-12 rad perturbation causes)."""
    sc = paper_scenario()
    runs = delay_runs("ntsmc-sign", 2, sc)
    gs = runs["gauss-seidel"]
    early = gs.t <= 2.0
    delayed, comp = deviation(runs["jacobi"], gs), deviation(runs["jacobi-compensated"], gs)
    assert delayed[early].max() >= REDUCTION_TARGET * comp[early].max()
    assert delayed[early].max() == delayed.max()  # the delay's worst deviation is in that window
    floor = sensitivity("ntsmc-sign", 2, sc, gauss_seidel=gs)
    assert comp.max() <= 2 * floor, (comp.max(), floor)


@pytest.mark.parametrize("law", LAW_NAMES)
def test_under_the_mass_mismatch_compensation_makes_every_laws_delay_deviation_ten_times_smaller(law: str) -> None:
    """The 0.5 kg payload the nominal model does not know (the mismatch scenario, 10 s): the model error then
    depends on the torque, and the sign laws' torque switches between levels from sample to sample; the
    correction takes the residual measured under the nearest torque, so the deviation from the delay-free loop
    is at least REDUCTION_TARGET times smaller for every law (measured: 50 for NTSMC sign, 97 for C-TSMC, over
    2000 for the others). Each joint's settling instant is no farther from the delay-free loop's than the
    uncompensated loop's is, and a joint that does not settle there does not here."""
    d = delay_effect(law, 2, mismatch_scenario())
    assert d["reduction"] >= REDUCTION_TARGET, d
    for j in range(2):
        a, b, c = (d["settling_time"][loop][j] for loop in ("gauss-seidel", "jacobi", "jacobi-compensated"))
        assert (a is None and c is None) or (None not in (a, b, c) and abs(c - a) <= abs(b - a)), d["settling_time"]


def test_under_the_mass_mismatch_the_sign_laws_compensated_deviation_is_its_loops_own_sensitivity() -> None:
    """As on the paper's scenario, NTSMC sign's delay-free loop under the mismatch moves by a few 1e-6 rad over
    10 s when q1(0) moves by 1e-12 rad: the compensated deviation is within 2 times that floor, so the reduction
    measures the delay's deviation over the floor, and no correction could give more."""
    sc = mismatch_scenario()
    runs = delay_runs("ntsmc-sign", 2, sc)
    gs = runs["gauss-seidel"]
    floor = sensitivity("ntsmc-sign", 2, sc, gauss_seidel=gs)
    comp = deviation(runs["jacobi-compensated"], gs).max()
    assert comp <= 2 * floor, (comp, floor)
    assert deviation(runs["jacobi"], gs).max() >= REDUCTION_TARGET * floor


def test_the_residual_history_is_as_long_as_the_fmus() -> None:
    """ntsmc.delay.HISTORY, the twin's, is the controller FMU's NTSMC_DELAY_HISTORY (its config.h)."""
    text = (Path(__file__).resolve().parents[1] / "fmu_src" / "Controller" / "config.h").read_text()
    (value,) = re.findall(r"^#define NTSMC_DELAY_HISTORY (\d+)$", text, re.M)
    assert int(value) == HISTORY


def test_cli_cosim_compensate_delay_option(tmp_path: Path) -> None:
    out = tmp_path / "compensated.csv"
    args = ["cosim", "--fmi", "3", "--law", "st-ntsmc", "--T", "0.05", "--coupling", "jacobi"]
    res = CliRunner().invoke(main, [*args, "--compensate-delay", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "jacobi, delay compensated" in res.output
    got = SimulationResult.from_csv(out)
    ref = cosimulate("st-ntsmc", 3, SHORT, coupling="jacobi", compensate_delay=True)
    plain = cosimulate("st-ntsmc", 3, SHORT, coupling="jacobi")
    for name in ("t", "q", "qdot", "tau", "s", "z"):
        np.testing.assert_array_equal(getattr(got, name), getattr(ref, name), err_msg=name)
    assert np.any(got.tau != plain.tau)  # the option reached the FMU


def test_compensated_loop_is_the_same_under_fmi2_and_fmi3() -> None:
    """The certificate's delay figures are measured with the FMI 2.0 FMUs and stated for both: same C code."""
    for law in ("ntsmc-sign", "c-tsmc"):
        a = cosimulate(law, 2, SHORT, coupling="jacobi", compensate_delay=True)
        b = cosimulate(law, 3, SHORT, coupling="jacobi", compensate_delay=True)
        for name in ("q", "qdot", "tau", "s", "z"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=f"{law}: {name}")


@pytest.mark.parametrize("v", FMI_VERSIONS)
def test_implicit_discretisation_predicts_a_stale_measurement_without_the_switch(unzipped_fmu, v: int) -> None:
    """The implicit scheme predicts q, q̇ whenever they are stale, whatever compensate_delay says: under
    Jacobi coupling the loop without the switch is the compensated one bit for bit, and nothing is warned."""
    for law in ("st-ntsmc", "ntsmc-sign"):
        plain = cosimulate(law, v, SHORT, {"discretisation": "implicit"}, coupling="jacobi")
        comp = cosimulate(law, v, SHORT, {"discretisation": "implicit"}, coupling="jacobi", compensate_delay=True)
        for name in ("q", "qdot", "tau", "s", "z"):
            np.testing.assert_array_equal(getattr(plain, name), getattr(comp, name), err_msg=f"{law}: {name}")
        stale = cosimulate(law, v, SHORT, coupling="jacobi")  # the explicit scheme uses the inputs as they are
        assert np.any(stale.tau != cosimulate(law, v, SHORT, coupling="jacobi", compensate_delay=True).tau)
    h = 1e-4
    names = ["q[1]", "q[2]", "qdot[1]", "qdot[2]"]
    with Instance(unzipped_fmu("controller", v), name="c", logging_on=True) as inst:
        assert inst.enter_init(0.0) == OK, inst.text()
        assert inst.set(["discretisation"], [1]) == OK, inst.text()
        assert inst.exit_init() == OK, inst.text()
        x = [1.3, 0.3, 0.0, 0.0]
        for k in range(5):
            inst.real(["tau[1]", "tau[2]"])  # Jacobi: read after the step, before the set
            assert inst.set(names, x) == OK
            assert inst.do_step(k * h, h) == OK, inst.text()
        warnings = [m for s, _, m in inst.messages if s == 1]
    assert warnings == [], inst.messages


# Every law, explicit and implicit, 10 s under Jacobi coupling without compensate_delay: 10,000 steps at
# Ts = 1e-3 s (one of the sample times the discretisation is measured at) keep the test at ~1 s per loop.
JACOBI_CASES = [(law, "explicit") for law in LAW_NAMES] + [(law, "implicit") for law in ("st-ntsmc", "ntsmc-sign")]
# bounded: the delayed loop's peak |τ| over the delay-free one's, measured 1.00 to 1.17 (ST-NTSMC explicit)
JACOBI_PEAK_FACTOR = 1.25
# converging: max |e| over the last second over the delay-free loop's, measured 1.0 (implicit) to 5.5 (ST-NTSMC
# explicit, the delay's own cost); a loop that drifts or oscillates away leaves that precision by decades
JACOBI_ERROR_FACTOR = 10.0


@pytest.mark.parametrize(("law", "discretisation"), JACOBI_CASES, ids=[f"{a}-{b}" for a, b in JACOBI_CASES])
def test_every_law_under_jacobi_without_compensation_is_bounded_and_converges(law: str, discretisation: str) -> None:
    sc = paper_scenario().with_(Ts=1e-3)
    gains = {"discretisation": discretisation} if discretisation == "implicit" else {}
    gs = cosimulate(law, 2, sc, gains)
    jac = cosimulate(law, 2, sc, gains, coupling="jacobi")
    assert np.all(np.isfinite(jac.q)) and np.all(np.isfinite(jac.tau))
    assert np.abs(jac.tau).max() <= JACOBI_PEAK_FACTOR * np.abs(gs.tau).max(), (law, np.abs(jac.tau).max())
    late = jac.t >= sc.T - 1.0
    for j in range(2):
        last, free = np.abs(jac.e[late, j]).max(), np.abs(gs.e[late, j]).max()
        assert last <= JACOBI_ERROR_FACTOR * free, (law, j, last, free)
        assert last <= 0.05 * abs(jac.e[0, j]), (law, j, last)  # far below where it started
