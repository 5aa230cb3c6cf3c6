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
from ntsmc.plants.arm import inertia_ratio
from ntsmc.scenarios import get_scenario, heavier_nominal_scenario, run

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


@pytest.mark.parametrize(
    "switches",
    [{"friction": False}, {"disturbance": False}, {"friction": False, "disturbance": False}],
    ids=["no-friction", "no-disturbance", "neither"],
)
def test_the_arm_loop_with_a_term_of_49_switched_off_is_the_oracle_bit_for_bit(switches: dict[str, bool]) -> None:
    """With the friction F or the disturbance τ_d of (49) off, the C core's RK4 stages take exactly nothing for
    it (not a value left from before): the native arm loop is the Python oracle's to the bit, explicit and
    implicit, on the mismatch scenario."""
    sc = get_scenario("mismatch").with_(T=0.1, **switches)
    for law, gains in (("st-ntsmc", {}), ("ntsmc-sign", {"discretisation": "implicit"})):
        nat = run(sc, law, gains, engine="native")
        py = run(sc, law, gains, engine="python")
        for name in ("q", "qdot", "s", "tau", "z"):
            np.testing.assert_array_equal(getattr(py, name), getattr(nat, name), err_msg=f"{law} {name}")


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


# Inputs of the zero-order-hold solve (I6) found by a seeded search over the implicit step's inputs: (Ts, t, eps,
# deps, target, beta1, beta2, alpha, lambda, eps_guard). At the first three the safeguarded Newton iterate leaves its
# bracket [lo, hi] at least once and the bisection midpoint is taken (n = 1, 2, 3); at the last two the solve stops
# on its bracket width (a few ulp of hi) with an iterate that further steps would move by an ulp (about 1 input in
# 10,000 tells that stop from running on until H(m) = 0 in the acceleration's bits).
ZOH_POINTS = {
    "bisection-n1": (
        0.005595175390256491,
        0.13996862813214994,
        [8.504847421602186e-08],
        [-0.0034257402537812343],
        [-0.00015720432014992343],
        [0.2472982422629497],
        [53.70950736426504],
        0.1798163314975643,
        2.290804932358668,
        3.1629522258205545e-09,
    ),
    "bisection-n2": (
        0.00018804806624218924,
        0.6081097719209033,
        [-1.4447674282916425e-07, 1.9203782226140123e-06],
        [-7.535142813657947e-05, -0.06930190216921257],
        [0.00637883650753967, -8.83460975211719e-06],
        [0.25808562099440857, 2.5305066667391696],
        [17.379860113115793, 0.19159154320008667],
        0.4347677820465354,
        0.8139758553308041,
        1.016243582851801e-08,
    ),
    "bisection-n3": (
        0.008341198561372543,
        3.523268314065411,
        [-3.5734453668591244e-10, 9.618391430281053e-06, -6.470244463287731e-10],
        [-0.0003826642524608268, -0.000470906896180954, 0.015992511241654492],
        [-6.577342304783173e-05, -5.581633155934834e-05, 1.7523960559413057e-06],
        [3.0696357156657674, 0.3992467681750794, 19.841354645766057],
        [0.3817682396625579, 2.485090566980627, 0.6238294410335502],
        0.436880260568617,
        0.5450403299900469,
        5.515464428415893e-09,
    ),
    "bracket-stop-n1": (
        0.0002215853075897994,
        4.027498071274386,
        [-6.240830880597007e-10],
        [-0.00020126451781480667],
        [-0.00016492414119094467],
        [43.52560039631718],
        [72.09941762984865],
        0.3405090452948159,
        1.5762540187017304,
        3.798540092965263e-12,
    ),
    "bracket-stop-n2": (
        0.0011911197523050547,
        0.1641192865137836,
        [0.0008425283355669705, -4.644821862092846e-05],
        [0.0005618659662381039, 0.0001275770897939057],
        [-0.00021815577713585658, 2.3594029616124284e-06],
        [46.4043608212699, 0.4675998874890357],
        [13.952829015736812, 1.3024253959995868],
        0.39565663884272373,
        2.898109265080273,
        5.9014468174742834e-09,
    ),
}
# The landing s' = target holds to the rounding of the terms it cancels: m is bracketed to 4e-16 of itself, rho
# follows it as m^(-2 alpha), and s' subtracts terms of the size (2/Ts)|eps| + |deps| + |target|; measured
# 1e-14 of that size at the points above, so 1e-13 is ten times the rounding and far below a wrong root (the m
# of a misplaced bisection is off by tens of percent, its s' by as much of the size)
LANDING_TOL = 1e-13


@pytest.mark.parametrize("point", ZOH_POINTS.values(), ids=ZOH_POINTS)
def test_the_zoh_solve_lands_on_its_target_at_its_bisection_and_its_stop(point: tuple) -> None:
    """(I6) where the Newton iterate leaves [lo, hi] and the bisection midpoint is taken, and where the solve stops
    on its bracket width: the C core's acceleration is the oracle's bit for bit, and under it held over Ts the
    guarded surface (3) lands on the target on every joint: ε' = ε + Ts ε̇ + Ts²a/2, ε̇' = ε̇ + Ts a,
    s' = ε̇' + (β₁ + β₂ρ) ε' with ρ = e^(−λ(t+Ts)) max(‖ε'‖², ε_g²)^(−α)."""
    Ts, t, eps_l, deps_l, target_l, b1_l, b2_l, alpha, lam, guard = point
    eps, deps, target, b1, b2 = (np.array(v) for v in (eps_l, deps_l, target_l, b1_l, b2_l))
    n = len(eps)
    zoh = _act("ntsmc_act_zoh_accel", ct.c_int, ct.c_double, ct.c_double, _D, _D, _D, _D, _D, *[ct.c_double] * 3, _D)
    a_c = np.full(n, np.nan)
    zoh(n, Ts, t, _p(eps), _p(deps), _p(target), _p(b1), _p(b2), alpha, lam, guard, _p(a_c))
    a = actuator.zoh_accel(Ts, t, eps, deps, target, b1, b2, alpha, lam, guard)
    np.testing.assert_array_equal(a_c, a)
    e1 = eps + Ts * deps + 0.5 * Ts * Ts * a
    rho = math.exp(-lam * (t + Ts)) * max(float(e1 @ e1), guard * guard) ** (-alpha)
    s1 = deps + Ts * a + (b1 + b2 * rho) * e1
    size = np.abs(target) + (2.0 / Ts) * np.abs(eps) + np.abs(deps)
    assert np.all(np.abs(s1 - target) <= LANDING_TOL * size), (s1 - target) / size


# A point of the same seeded search with alpha > 1/2 where the Newton slope 1 − d‖ε'‖/dm is negative at the fourth
# iterate (−0.16): the solve takes the bisection midpoint there instead of a Newton step
NONPOSITIVE_SLOPE = (
    0.033637744861819904,
    4.251932750565026,
    [0.01649396376847978, 0.08216031956602139],
    [-2.3807098482621127e-06, 0.01183774801357377],
    [0.008526895200361395, 0.29403501088960515],
    [12.35172072531874, 0.978516200832367],
    [8.456876594257729, 0.21165530025086596],
    0.9372420224896814,
    0.030720897940857923,
    2.2730470230854146e-10,
)


def test_the_zoh_solve_where_the_newton_slope_is_not_positive_is_the_oracles_to_the_bit() -> None:
    """(I6) with α > 1/2, where H(m) = m − ‖ε'(m)‖ may fall as m grows. By hand, with H'(m) = 1 − (2α/m) Σ w_i²
    β₂ᵢρ/(c_i + β₂ᵢρ) / ‖w‖ (ρ from m itself: not floored at these m): from m₀ = ‖b/c‖ two Newton steps stay in
    the bracket (0, m), the third leaves it below 0, so m₃ is the midpoint m₂/2, where H > 0 and H' < 0: the solve
    bisects there instead of a Newton step. The C core's acceleration is the oracle's bit for bit and finite."""
    Ts, t, eps_l, deps_l, target_l, b1_l, b2_l, alpha, lam, guard = NONPOSITIVE_SLOPE
    eps, deps, target, b1, b2 = (np.array(v) for v in (eps_l, deps_l, target_l, b1_l, b2_l))
    n = len(eps)
    b, c = target + (2.0 / Ts) * eps + deps, 2.0 / Ts + b1

    def h_and_slope(m: float) -> tuple[float, float]:
        assert m * m >= guard * guard  # not floored
        rho = math.exp(-lam * (t + Ts)) * (m * m) ** (-alpha)
        w = b / (c + b2 * rho)
        nw = math.sqrt(float(w @ w))
        return m - nw, 1.0 - (2.0 * alpha / m) * float(np.sum(w * w * (b2 * rho / (c + b2 * rho)))) / nw

    m = math.sqrt(float(np.sum((b / c) ** 2)))
    for newton_in_bracket in (True, True, False):
        h, slope = h_and_slope(m)
        assert h > 0.0 and slope > 0.0  # above the root (the bracket's upper end becomes m), Newton's slope
        nxt = m - h / slope
        assert (0.0 < nxt < m) == newton_in_bracket
        m = nxt if newton_in_bracket else 0.5 * m
    h, slope = h_and_slope(m)
    assert h > 0.0 and slope < -0.1  # far below 0: the sign is not the rounding's
    zoh = _act("ntsmc_act_zoh_accel", ct.c_int, ct.c_double, ct.c_double, _D, _D, _D, _D, _D, *[ct.c_double] * 3, _D)
    a_c = np.full(n, np.nan)
    zoh(n, Ts, t, _p(eps), _p(deps), _p(target), _p(b1), _p(b2), alpha, lam, guard, _p(a_c))
    a = actuator.zoh_accel(Ts, t, eps, deps, target, b1, b2, alpha, lam, guard)
    assert np.all(np.isfinite(a))
    np.testing.assert_array_equal(a_c, a)


# --- What bounds the implicit loop: (I8) the loop gain, (I9) the stiff phase, the tracking torque -----------------

# The spectral radius at the boundary b = 4/3 is 1 up to the rounding of a 2 x 2 eigenvalue solve (a few ulp)
RADIUS_ROUNDING = 1e-12


@pytest.mark.parametrize("b", [0.02, 0.3, 0.667, 1.0, 1.1, 1.3, 1.33])
def test_the_landing_loop_converges_for_loop_gains_inside_zero_to_four_thirds(b: float) -> None:
    """(I8) inside 0 < b < 4/3 both roots of μ² − 2(1 − b)μ + (1 − b) lie inside the unit circle."""
    roots = np.linalg.eigvals(actuator.landing_loop(b))
    np.testing.assert_allclose(np.sort_complex(roots), np.sort_complex(np.roots([1.0, -2.0 * (1.0 - b), 1.0 - b])))
    assert max(abs(roots)) < 1.0


@pytest.mark.parametrize("b", [-0.1, 0.0, actuator.LANDING_GAIN_LIMIT, 1.34, 1.5, 2.0])
def test_the_landing_loop_does_not_converge_outside_zero_to_four_thirds(b: float) -> None:
    """(I8) at and beyond both ends of (0, 4/3) a root is on or outside the unit circle (at 4/3: μ = −1)."""
    assert max(abs(np.linalg.eigvals(actuator.landing_loop(b)))) >= 1.0 - RADIUS_ROUNDING


@given(st.floats(-1e-6, 1e-6), st.floats(-1e-3, 1e-3), st.floats(0.05, 2.0), st.floats(-10.0, 10.0), Ts_)
def test_the_landing_loop_is_one_step_of_the_scalar_implicit_loop(
    s: float, y: float, b: float, d: float, Ts: float
) -> None:
    """(I8) is the scalar loop itself: in the band (I2) (|s + Ts z| ≤ Ts² k₂), the plan ŝ of implicit_st, the
    command ν = (ŝ − s)/Ts − δ̂ delivered b times, and the estimate (I5) give landing_loop(b) (s, Ts δ̂) + Ts d̄."""
    k1, k2 = 9.0, 5.0
    z = -s / Ts  # w = 0: inside the band
    shat, _, _ = actuator.implicit_st(s, z, Ts, k1, k2)
    assert shat == 0.0
    dhat = y / Ts
    nu = (shat - s) / Ts - dhat
    s1 = s + Ts * (b * nu + d)
    dhat1 = dhat + (s1 - shat) / Ts
    expected = actuator.landing_loop(b) @ np.array([s, y]) + Ts * d
    size = abs(s) + abs(y) + Ts * abs(d)  # the terms each row sums, for the rounding of the sums
    np.testing.assert_allclose([s1, Ts * dhat1], expected, rtol=0, atol=1e-14 * size + 1e-300)


@pytest.mark.parametrize(("payload", "oscillates"), [(0.1, False), (0.5, True)])
@pytest.mark.parametrize("law", ["st-ntsmc", "ntsmc-sign"])
def test_a_nominal_inertia_more_than_four_thirds_of_the_arms_makes_the_implicit_loop_alternate(
    law: str, payload: float, oscillates: bool
) -> None:
    """(I8) on the arm: with the payload on the nominal model only, b = eig(M⁻¹M₀) reaches 1.1 (0.1 kg) or 1.5
    (0.5 kg). After the stiff phase (I9) the loop at b < 4/3 reverses its torque at the reference's pace (≤ 1 % of
    the samples), the one past 4/3 at every sample (a period-2 orbit, bounded)."""
    sc = heavier_nominal_scenario(payload).with_(Ts=1e-3)
    r = run(sc, law, {"discretisation": "implicit"})
    b_max = max(float(inertia_ratio(sc.plant, sc.nominal, q)[-1]) for q in r.q[::50])
    assert (b_max > actuator.LANDING_GAIN_LIMIT) == oscillates
    t_from = actuator.stiff_until(sc.Ts, np.full(2, 12.0), np.full(2, 10.0), 0.3, 3.0, 1e-9)
    d = np.diff(r.tau[:-1][r.t[:-1] >= t_from], axis=0)
    reversals = ((d[1:] * d[:-1]) < 0).mean(axis=0)
    assert np.all(np.isfinite(r.q))
    if oscillates:
        assert np.all(reversals > 0.99)
    else:
        assert np.all(reversals <= 0.01)


def test_the_stiff_phase_ends_where_the_sampled_floor_gain_reaches_two() -> None:
    """(I9) at t = stiff_until the joint with the stiffer surface has Ts(β₁ + β₂ e^(−λt) ε_g^(−2α)) = 2, the other
    less; Ts β₁ ≥ 2 never ends it."""
    Ts, b1, b2, alpha, lam, guard = 1e-3, np.array([12.0, 30.0]), np.array([10.0, 4.0]), 0.3, 3.0, 1e-9
    t = actuator.stiff_until(Ts, b1, b2, alpha, lam, guard)
    x = Ts * (b1 + b2 * math.exp(-lam * t) * guard ** (-2.0 * alpha))
    assert x[0] == pytest.approx(2.0, rel=1e-12) and x[1] < 2.0
    assert actuator.stiff_until(0.2, b1, b2, alpha, lam, guard) == math.inf


@pytest.mark.parametrize("t", [1.0, 1.5, 2.0, 3.0])
@pytest.mark.parametrize("Ts", [1e-4, 1e-3, 1e-2])
def test_below_the_floor_one_landing_maps_the_error_by_two_minus_x_over_two_plus_x(Ts: float, t: float) -> None:
    """(I9) from a point on s = 0 below the floor ε_g, the landing (I6) on s' = 0, C core and oracle alike, gives
    ε' = ε (2 − x)/(2 + x'), x = Ts K(t), x' = Ts K(t + Ts), K = β₁ + β₂ e^(−λt) ε_g^(−2α): the sampled error
    changes sign wherever x > 2."""
    b1, b2, alpha, lam, guard = np.array([12.0, 12.0]), np.array([10.0, 10.0]), 0.3, 3.0, 1e-9
    K = b1 + b2 * math.exp(-lam * t) * guard ** (-2.0 * alpha)
    K1 = b1 + b2 * math.exp(-lam * (t + Ts)) * guard ** (-2.0 * alpha)
    eps = np.array([3e-10, -4e-10])  # ‖ε‖ = 5e-10 < ε_g, and ‖ε'‖ < ‖ε‖
    deps = -K * eps
    zoh = _act("ntsmc_act_zoh_accel", ct.c_int, ct.c_double, ct.c_double, _D, _D, _D, _D, _D, *[ct.c_double] * 3, _D)
    a = actuator.zoh_accel(Ts, t, eps, deps, np.zeros(2), b1, b2, alpha, lam, guard)
    a_c = np.full(2, np.nan)
    zoh(2, Ts, t, _p(eps), _p(deps), _p(np.zeros(2)), _p(b1), _p(b2), alpha, lam, guard, _p(a_c))
    np.testing.assert_array_equal(a_c, a)
    e1 = eps + Ts * deps + 0.5 * Ts * Ts * a
    # the ratio to the rounding of the terms ε, Ts ε̇, Ts² a/2 of up to (1 + x) |ε| each: 1e-12 relative
    np.testing.assert_allclose(e1 / eps, (2.0 - Ts * K) / (2.0 + Ts * K1), rtol=1e-12 * (1.0 + Ts * float(K.max())))


@given(st.lists(small, min_size=2, max_size=2), st.lists(finite, min_size=2, max_size=2), st.floats(0.0, 10.0))
def test_the_arms_inverse_dynamics_inverts_its_acceleration(q: list[float], qdd: list[float], t: float) -> None:
    """ArmPlant.torque is (47) solved for τ: accel(t, q, q̇, torque(t, q, q̇, q̈)) = q̈, with the friction and the
    disturbance of (49) and the payload of the mismatch scenario."""
    plant = get_scenario("mismatch").plant_model()
    q_, qd_, qdd_ = np.array(q), np.array(q[::-1]), np.array(qdd)
    back = plant.accel(t, q_, qd_, plant.torque(t, q_, qd_, qdd_))
    # the torque sums terms of up to |M||q̈| and the solve divides by det M >= l1^2 l2^2 m1 m2: 1e-12 of |q̈| + 1
    np.testing.assert_allclose(back, qdd_, rtol=0, atol=1e-12 * (1.0 + np.abs(qdd_).max()))


# The implicit loop's torque varies as the tracking torque does: measured 1.0000 of it on the mismatch scenario at
# Ts = 1e-3 (what it adds is the correction of errors of 1e-7 rad); 1 % is far below the 5.6 x of the explicit loop
TRACKING_TV_TOL = 0.01


def test_the_implicit_torque_varies_as_the_tracking_torque_and_the_explicit_one_less_than_ten_times_more() -> None:
    """On the 0.5 kg mismatch the total variation of τ over t ≥ 2 s is, for the implicit ST-NTSMC, that of the
    torque the true arm needs to follow the reference (its inverse dynamics), and the explicit loop's is less than
    ten times that: no loop that tracks can reach a total-variation ratio of 10 there."""
    sc = get_scenario("mismatch").with_(Ts=1e-3)
    plant = sc.plant_model()
    runs = {d: run(sc, "st-ntsmc", {"discretisation": d}) for d in ("explicit", "implicit")}
    t = runs["implicit"].t[:-1]
    w = t >= 2.0 - 1e-12
    need = np.array([plant.torque(tk, *sc.reference(tk)) for tk in t[w].tolist()])

    def tv(x: np.ndarray) -> np.ndarray:
        return np.abs(np.diff(x, axis=0)).sum(axis=0)

    tv_need = tv(need)
    np.testing.assert_allclose(tv(runs["implicit"].tau[:-1][w]), tv_need, rtol=TRACKING_TV_TOL)
    assert tv(runs["explicit"].tau[:-1][w])[1] < 10.0 * tv_need[1]
