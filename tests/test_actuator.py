"""The actuator options: saturation (S1), the conditioned integrator (S2)-(S4), the implicit super-twisting
step (I1)-(I6) and the implicit sign law (P1) of docs/equations.md, in the Python oracle (ntsmc.actuator)
and the C core (ntsmc.native), fuzzed by hypothesis (the derandomized profile of conftest.py)."""

from __future__ import annotations

import ctypes as ct
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ntsmc import actuator, native
from ntsmc.laws import make_law
from ntsmc.plants import ArmParams, TwoLinkArm
from ntsmc.scenarios import get_scenario, run

finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)
small = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)
Ts_ = st.floats(1e-5, 1e-1, allow_nan=False)
gain = st.floats(0.1, 50.0, allow_nan=False)
limit = st.one_of(st.floats(0.1, 100.0, allow_nan=False), st.just(math.inf))


@given(st.lists(finite, min_size=2, max_size=2), st.lists(limit, min_size=2, max_size=2))
def test_saturation_clamps_to_the_limit_and_leaves_what_is_inside(u: list[float], tm: list[float]) -> None:
    tau = actuator.saturate(np.array(u), np.array(tm))
    for ui, ti, t in zip(u, tau, tm):
        assert abs(ti) <= t
        assert ti == (ui if abs(ui) <= t else math.copysign(t, ui))


@given(small, small, Ts_, gain, gain)
def test_the_implicit_step_solves_its_equation_with_the_set_valued_sign(
    s: float, z: float, Ts: float, k1: float, k2: float
) -> None:
    """(I1): ŝ + Ts k₁⌈ŝ⌋^½ + θσ = w with σ ∈ Sgn(ŝ); C core and oracle bit for bit."""
    shat, zp, nu = actuator.implicit_st(s, z, Ts, k1, k2)
    assert native.implicit_st(s, z, Ts, k1, k2) == (shat, zp, nu)
    w, th = s + Ts * z, Ts * Ts * k2
    sigma = (z - zp) / (Ts * k2)
    assert -1.0 - 1e-9 <= sigma <= 1.0 + 1e-9
    if shat != 0.0:
        assert math.copysign(1.0, shat) == math.copysign(1.0, w)
        assert sigma == pytest.approx(math.copysign(1.0, shat), abs=1e-9)
    else:
        assert abs(w) <= th
    lhs = shat + Ts * k1 * math.sqrt(abs(shat)) * math.copysign(1.0, shat) + th * sigma
    # relative to the magnitudes summed; the step is written without cancellation
    assert lhs == pytest.approx(w, rel=1e-9, abs=1e-12 * (abs(s) + abs(Ts * z) + th))
    # ν takes s to ŝ in one sample of the nominal loop
    assert s + Ts * nu == pytest.approx(shat, rel=1e-9, abs=1e-12 * (abs(s) + abs(Ts * z) + th))


@given(st.lists(small, min_size=2, max_size=2), Ts_)
def test_the_implicit_sign_law_is_the_projection(s: list[float], Ts: float) -> None:
    """(P1): ψ = proj(s/(Ts η)) ∈ [−1, 1], the sign outside |s| ≤ Ts η."""
    eta = np.array([15.0, 7.0])
    psi = actuator.implicit_sign(np.array(s), eta, Ts)
    for si, p, e in zip(s, psi, eta):
        assert -1.0 <= p <= 1.0
        if abs(si) > Ts * e:
            assert p == math.copysign(1.0, si)


def _state(data: st.DataObject) -> dict[str, object]:
    v2 = st.lists(st.floats(-3.0, 3.0, allow_nan=False), min_size=2, max_size=2)
    return {
        "t": data.draw(st.floats(0.0, 5.0)),
        "q": np.array(data.draw(v2)),
        "qdot": np.array(data.draw(v2)),
        "qd": np.array(data.draw(v2)),
        "qd_dot": np.array(data.draw(v2)),
        "qd_ddot": np.array(data.draw(v2)),
        "z": np.array(data.draw(st.lists(st.floats(-20.0, 20.0), min_size=2, max_size=2))),
    }


@given(st.data())
def test_the_conditioned_integrator_keeps_its_guarantees_and_matches_the_oracle(data: st.DataObject) -> None:
    """G1 |z⁺| ≤ Z, G2 no step against the shortfall, and the oracle bit for bit (explicit and implicit)."""
    x = _state(data)
    tm = np.array(data.draw(st.lists(st.floats(0.5, 40.0), min_size=2, max_size=2)))
    implicit = data.draw(st.booleans())
    Ts = data.draw(st.floats(1e-4, 1e-2))
    arm = ArmParams()
    M0, C0, G0 = native.arm_terms(arm, x["q"], x["qdot"])
    h0 = C0 + G0
    st_ = np.zeros(native.STATE_LEN)
    st_[:2] = x["z"]
    gains = {"tau_max": list(tm), "discretisation": "implicit" if implicit else "explicit"}
    args = (Ts, x["t"], x["q"], x["qdot"], x["qd"], x["qd_dot"], x["qd_ddot"], M0.reshape(4), h0)
    tau, s, nxt = native.control_step("st-ntsmc", gains, *args, st_)
    u, _, _ = native.control_step("st-ntsmc", {**gains, "tau_max": math.inf}, *args, st_)
    assert np.all(np.abs(tau) <= tm)
    Z = np.abs(np.linalg.inv(M0.reshape(2, 2))) @ tm
    assert np.all(np.abs(nxt[:2]) <= Z * (1 + 1e-12))  # the core's Z and numpy's differ in the last bits
    dw = np.linalg.solve(M0.reshape(2, 2), tau - u)
    moved = nxt[:2] - x["z"]
    inside = np.abs(nxt[:2]) < Z * (1 - 1e-12)
    assert not np.any((moved * dw < 0) & inside & (np.abs(dw) > 1e-12 * (1 + np.abs(u))))
    law = make_law("st-ntsmc", TwoLinkArm(arm), **gains)
    pst = actuator.ActuatorState(x["z"].copy(), np.zeros(2), np.zeros(2), False)
    ptau, ps, _, pnext = law.control_step(Ts, x["t"], x["q"], x["qdot"], x["qd"], x["qd_dot"], x["qd_ddot"], pst)
    np.testing.assert_array_equal(ptau, tau)
    np.testing.assert_array_equal(ps, s)
    np.testing.assert_array_equal(pnext.z, nxt[:2])


@given(st.data())
def test_with_the_defaults_the_step_is_the_old_law_bit_for_bit(data: st.DataObject) -> None:
    """τmax = +inf, explicit: ntsmc_control_step = ntsmc_control + ntsmc_integral_update, for every law."""
    x = _state(data)
    law = data.draw(st.sampled_from(["st-ntsmc", "ntsmc-sign", "ntsmc-sat", "ntsmc-smooth", "c-tsmc"]))
    Ts = data.draw(st.floats(1e-4, 1e-2))
    M0, C0, G0 = native.arm_terms(ArmParams(), x["q"], x["qdot"])
    h0 = C0 + G0
    st_ = np.zeros(native.STATE_LEN)
    st_[:2] = x["z"]
    tail = (x["qd"], x["qd_dot"], x["qd_ddot"], M0.reshape(4), h0)
    tau, s, nxt = native.control_step(law, None, Ts, x["t"], x["q"], x["qdot"], *tail, st_)
    u0, s0 = native.control(law, None, x["t"], x["q"], x["qdot"], *tail, x["z"])
    np.testing.assert_array_equal(tau, u0)
    np.testing.assert_array_equal(s, s0)
    np.testing.assert_array_equal(nxt[:2], native.integral_update(law, None, Ts, s0, x["z"]))


@given(st.data())
def test_no_limit_gives_the_bits_of_a_limit_that_never_binds(data: st.DataObject) -> None:
    """τmax = +inf skips the saturation (S1), which is then the identity: the same τ, s and next state, every
    bit (the sign of a zero too), as a finite limit that no torque reaches, which saturates."""
    x = _state(data)
    law = data.draw(st.sampled_from(["st-ntsmc", "ntsmc-sign", "ntsmc-sat", "ntsmc-smooth", "c-tsmc"]))
    M0, C0, G0 = native.arm_terms(ArmParams(), x["q"], x["qdot"])
    st_ = np.zeros(native.STATE_LEN)
    st_[:2] = x["z"]
    tail = (x["qd"], x["qd_dot"], x["qd_ddot"], M0.reshape(4), C0 + G0, st_)
    free = native.control_step(law, {"tau_max": math.inf}, 1e-3, x["t"], x["q"], x["qdot"], *tail)
    # a finite limit (so saturated, and for ST-NTSMC the conditioned integrator) far above any torque here
    bound = native.control_step(law, {"tau_max": 1e300}, 1e-3, x["t"], x["q"], x["qdot"], *tail)
    for a, b in zip(free, bound):
        assert a.tobytes() == b.tobytes()


OPTIONS = [
    ("st-ntsmc", {"discretisation": "implicit"}),
    ("st-ntsmc", {"tau_max": [6.0, 3.0]}),
    ("st-ntsmc", {"tau_max": 6.0, "anti_windup": "none"}),
    ("st-ntsmc", {"tau_max": 6.0, "discretisation": "implicit"}),
    ("st-ntsmc", {"tau_max": 6.0, "discretisation": "implicit", "anti_windup": "none"}),
    ("ntsmc-sign", {"discretisation": "implicit"}),
    ("ntsmc-sign", {"discretisation": "implicit", "tau_max": 6.0}),
    ("ntsmc-sat", {"tau_max": 6.0}),
    ("c-tsmc", {"tau_max": 6.0}),
]


@pytest.mark.parametrize("law, gains", OPTIONS, ids=[f"{law}-{'-'.join(map(str, g.values()))}" for law, g in OPTIONS])
def test_the_python_oracle_and_the_native_loop_agree_bit_for_bit(law: str, gains: dict[str, object]) -> None:
    sc = get_scenario("mismatch").with_(T=0.3)
    nat = run(sc, law, gains, engine="native")
    py = run(sc, law, gains, engine="python")
    for name in ("q", "qdot", "s", "tau", "z"):
        np.testing.assert_array_equal(getattr(py, name), getattr(nat, name), err_msg=name)
    if "tau_max" in gains:  # the limit binds in this window, so the comparison exercises it
        tm = np.broadcast_to(np.asarray(gains["tau_max"], dtype=float), (2,))
        assert np.any(np.abs(nat.tau) == tm) and np.all(np.abs(nat.tau) <= tm)


def test_the_implicit_loop_has_no_numerical_chattering_on_the_paper_scenario() -> None:
    """At Ts = 1e-4, t ≥ 2 s: at most 1 % torque sign reversals per joint (explicit: 93-99 %)."""
    sc = get_scenario("paper").with_(T=4.0)
    for disc, bound in (("implicit", 0.01), ("explicit", None)):
        r = run(sc, "st-ntsmc", {"discretisation": disc})
        d = np.diff(r.tau[:-1][r.t[:-1] >= 2.0], axis=0)
        frac = ((d[1:] * d[:-1]) < 0).mean(axis=0)
        if bound is not None:
            assert np.all(frac <= bound), frac
        else:
            assert np.all(frac > 0.9), frac  # the explicit loop's period-2 oscillation


@pytest.mark.parametrize("fmi", (2, 3))
def test_the_fmu_refuses_a_step_other_than_ts_under_the_implicit_scheme(unzipped_fmu, fmi: int) -> None:
    """The implicit step assumes Ts: a doStep of another size is refused with the reason; h = Ts steps."""
    from fmi_driver import ERROR, OK, Instance

    with Instance(unzipped_fmu("controller", fmi), name="implicit") as f:
        assert f.set(["discretisation"], [1]) == OK
        assert f.set(["Ts"], [1e-3]) == OK
        f.init()
        assert f.do_step(0.0, 1e-4) == ERROR
        assert "differs from Ts" in f.text()
    with Instance(unzipped_fmu("controller", fmi), name="implicit-ok") as f:
        assert f.set(["discretisation"], [1]) == OK
        assert f.set(["Ts"], [1e-3]) == OK
        f.init()
        assert f.do_step(0.0, 1e-3) == OK


@pytest.mark.parametrize("fmi", (2, 3))
def test_the_fmu_takes_an_infinite_limit_and_refuses_a_bad_one(unzipped_fmu, fmi: int) -> None:
    from fmi_driver import ERROR, OK, Instance

    with Instance(unzipped_fmu("controller", fmi), name="limits") as f:
        assert f.set(["tau_max[1]"], [math.inf]) == OK  # +INF: no limit, the start value
        assert f.set(["tau_max[2]"], [-math.inf]) == ERROR
        assert f.set(["tau_max[2]"], [-1.0]) == OK  # checked when initialization ends
        f.enter_init()
        assert f.exit_init() == ERROR
        assert "tau_max" in f.text()


@given(
    st.floats(0.1, 2.0),
    st.floats(0.3, 3.0),
    st.sampled_from([1e-3, 1e-2]),
)
def test_the_implicit_loop_keeps_s_within_l_ts_squared(A: float, w: float, Ts: float) -> None:
    """(I7) on the discrete loop with d = A sin(wt) + 0.3 (L = A w): k₂ = 5 ≥ 2L gives |s| ≤ L Ts² after
    the transient; the explicit loop stays above it (its period-2 orbit has amplitude of order k₂ Ts²)."""
    from hypothesis import assume

    from ntsmc.verification.actuator import _scalar_loop

    L = A * w
    assume(2.0 * L <= 5.0)
    imp = _scalar_loop(Ts, 8.0, 9.0, 5.0, A, w, True)
    exp = _scalar_loop(Ts, 8.0, 9.0, 5.0, A, w, False)
    tail = slice(int(round(4.0 / Ts)), None)
    # 1 %: the rounding of the accumulated residual sums
    assert np.max(np.abs(imp[tail])) <= 1.01 * L * Ts * Ts
    assert np.max(np.abs(exp[tail])) > np.max(np.abs(imp[tail]))


def test_gains_check_certifies_the_lipschitz_bound_of_the_implicit_steady_state() -> None:
    """(I7): with k₂ the implicit loop's |s| ≤ L Ts² holds for L ≤ 2k₂/3; `gains check` states it per joint."""
    from ntsmc.gains import evaluate

    r = evaluate({"k1": 9.0, "k2": [5.0, 4.0], "delta": 0.2})
    assert r["certificates"]["lipschitz_max_implicit_I7"] == [2.0 * 5.0 / 3.0, 2.0 * 4.0 / 3.0]


def test_the_sampled_gain_stays_at_least_one_where_alpha_exceeds_one_half() -> None:
    """(I6) with α = 0.9 at one joint: 1 − 2α ε²/r = −0.8 and β₂ e^(−λt) r^(−α) Ts/2 = 10 · 1e-2^(−1.8) · 5e-3
    ≈ 200, which without the max(0, ·) would make g ≈ 1 + 0.06 − 160 < 0, through zero on the way; with it g is
    1 + Ts/2 β₁ exactly, and the implicit command is finite and the same in the C core and the oracle."""
    eps = np.array([0.01])
    g = actuator.sampled_gain(1e-2, 0.0, eps, [12.0], [10.0], 0.9, 3.0, 1e-9)
    assert g[0] == 1.0 + 0.5 * 1e-2 * 12.0
    gains = {"alpha": 0.9, "discretisation": "implicit"}
    arm = ArmParams()
    q, qd = np.array([1.01, 1.0]), np.array([1.0, 1.0])
    M0, C0, G0 = native.arm_terms(arm, q, np.zeros(2))
    args = (1e-2, 0.0, q, np.zeros(2), qd, np.zeros(2), np.zeros(2), M0.reshape(4), C0 + G0)
    tau, s, _ = native.control_step("st-ntsmc", gains, *args)
    assert np.all(np.isfinite(tau))
    law = make_law("st-ntsmc", TwoLinkArm(arm), **gains)
    pst = actuator.ActuatorState(np.zeros(2), np.zeros(2), np.zeros(2), False)
    ptau, ps, _, _ = law.control_step(1e-2, 0.0, q, np.zeros(2), qd, np.zeros(2), np.zeros(2), pst)
    np.testing.assert_array_equal(ptau, tau)
    np.testing.assert_array_equal(ps, s)


def _act(name: str, *argtypes: object, restype: object = None) -> ct._CFuncPtr:
    """An actuator function of the core library (ntsmc_actuator.h) with its C signature."""
    fn = getattr(native._lib(), name)
    fn.argtypes, fn.restype = list(argtypes), restype
    return fn


_D = ct.POINTER(ct.c_double)


def _p(a: np.ndarray) -> "ct._Pointer[ct.c_double]":
    return a.ctypes.data_as(_D)


def test_a_limit_is_active_if_any_joint_has_a_finite_one() -> None:
    limited = _act("ntsmc_act_limited", ct.c_int, _D, restype=ct.c_int)
    assert limited(2, _p(np.array([math.inf, math.inf]))) == 0
    assert limited(2, _p(np.array([math.inf, 5.0]))) == 1
    assert limited(2, _p(np.array([5.0, math.inf]))) == 1


def test_the_z_box_is_infinite_where_a_row_meets_an_infinite_limit() -> None:
    # Z_i = sum_j |M0^-1_ij| tau_max_j (S3); an infinite tau_max_j makes every row infinite (+inf is the one
    # infinity a limit takes), finite limits give the sum: |(0.5, -0.25)|.(2, 4) = 2, |(-0.25, 1)|.(2, 4) = 4.5
    z_box = _act("ntsmc_act_z_box", ct.c_int, _D, _D, _D)
    Minv = np.array([0.5, -0.25, -0.25, 1.0])
    Z = np.full(2, np.nan)
    z_box(2, _p(Minv), _p(np.array([2.0, 4.0])), _p(Z))
    np.testing.assert_array_equal(Z, [2.0, 4.5])
    for tau_max in ([math.inf, 4.0], [2.0, math.inf]):
        z_box(2, _p(Minv), _p(np.array(tau_max)), _p(Z))
        np.testing.assert_array_equal(Z, [math.inf, math.inf])


def test_the_implicit_sign_and_its_next_surface_by_hand() -> None:
    # r = s / (Ts eta) with Ts eta = 1: psi = clip(r, -1, 1); the next s is 0 inside the band |r| <= 1 (the
    # deadbeat) and s - Ts eta sign(r) outside it; each value a binary fraction, so exact
    sign = _act("ntsmc_act_implicit_sign", ct.c_int, _D, _D, ct.c_double, _D)
    nxt = _act("ntsmc_act_implicit_sign_next", ct.c_int, _D, _D, ct.c_double, _D)
    s, eta = np.array([2.0, -2.0, 0.5, -1.0]), np.full(4, 10.0)
    psi, shat = np.full(4, np.nan), np.full(4, np.nan)
    sign(4, _p(s), _p(eta), 0.1, _p(psi))
    nxt(4, _p(s), _p(eta), 0.1, _p(shat))
    np.testing.assert_allclose(psi, [1.0, -1.0, 0.5, -1.0], rtol=1e-15)  # 0.1 * 10 rounds to 1 exactly
    np.testing.assert_allclose(shat, [1.0, -1.0, 0.0, 0.0], rtol=1e-15)


def test_the_implicit_sign_reads_each_joints_own_eta() -> None:
    # Ts eta = (1, 2, 4, 8) (0.1 times 10, 20, 40, 80 rounds to them exactly): r = s / (Ts eta) = (0.5, -2.5,
    # 0.5, -2.125); inside the band on joints 1 and 3, outside on 2 and 4, where the next s is s - Ts eta sign(r)
    sign = _act("ntsmc_act_implicit_sign", ct.c_int, _D, _D, ct.c_double, _D)
    nxt = _act("ntsmc_act_implicit_sign_next", ct.c_int, _D, _D, ct.c_double, _D)
    s, eta = np.array([0.5, -5.0, 2.0, -17.0]), np.array([10.0, 20.0, 40.0, 80.0])
    psi, shat = np.full(4, np.nan), np.full(4, np.nan)
    sign(4, _p(s), _p(eta), 0.1, _p(psi))
    nxt(4, _p(s), _p(eta), 0.1, _p(shat))
    np.testing.assert_array_equal(psi, [0.5, -1.0, 0.5, -1.0])
    np.testing.assert_array_equal(shat, [0.0, -3.0, 0.0, -9.0])
    np.testing.assert_array_equal(shat, actuator.implicit_sign_next(s, eta, 0.1))
    np.testing.assert_array_equal(psi, actuator.implicit_sign(s, eta, 0.1))
