"""The plants beyond the arm: the servo and the n-link chain, in Python and as plant FMUs.

The chain's M, C, G are checked against an independent derivation (CasADi differentiates the
Lagrangian of the point masses), for the properties of a mechanical system (M symmetric positive
definite, Ṁ − 2C skew, energy conserved without input or friction) and, at n = 2, against the
paper's arm. The plant FMUs are checked bit for bit against the Python oracle, and the ST-NTSMC
loop is shown to track on each plant, from the oracle and through the FMUs with the controller's
model fed by the FMU's M0, h0.
"""

from __future__ import annotations

import math
from functools import lru_cache
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given, seed
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from ntsmc import fmu as nfmu
from ntsmc.cli import main
from ntsmc.laws import make_law
from ntsmc.plants import (
    ArmParams,
    ArmPlant,
    ChainParams,
    ChainPlant,
    ExternalModel,
    NominalModel,
    ServoModel,
    ServoParams,
    ServoPlant,
    TwoLinkArm,
    arm_terms,
    chain_energy,
    chain_terms,
    coriolis_matrix,
    kind_of,
    model_of,
    model_params,
    plant_kind,
    servo_energy,
)
from ntsmc.plants.fmi_xml import CHAIN_SIZES, chain_token, templates
from ntsmc.registry import CHAIN_PARAMS, LAW_NAMES, N_MAX_PLANT, SERVO_PARAMS, get_law, get_model
from ntsmc.result import SimulationResult
from ntsmc.scenarios import model_scenario, run

from conftest import SEED
from fmi_driver import FMU, OK, Instance, unzip

ROOT = Path(__file__).resolve().parents[1]
angle = st.floats(-math.pi, math.pi, allow_nan=False)
rate = st.floats(-5.0, 5.0, allow_nan=False)
positive = st.floats(0.2, 3.0, allow_nan=False)


# ------------------------------------------------------------------ an independent derivation
@lru_cache(maxsize=None)
def lagrangian_terms(n: int) -> ca.Function:
    """(q, q̇, m, l, g) -> (M, C q̇, G, Ṁ) from the Lagrangian of the point masses, by CasADi's differentiation."""
    q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)
    m, ll, g = ca.SX.sym("m", n), ca.SX.sym("l", n), ca.SX.sym("g")
    x = y = th = ca.SX(0)
    T = V = ca.SX(0)
    for i in range(n):
        th = th + q[i]
        x = x + ll[i] * ca.cos(th)
        y = y + ll[i] * ca.sin(th)
        v = ca.jtimes(ca.vertcat(x, y), q, qd)  # the velocity of mass i
        T = T + 0.5 * m[i] * ca.dot(v, v)
        V = V + m[i] * g * y
    M = ca.hessian(T, qd)[0]
    dT_dqd = ca.gradient(T, qd)
    Cq = ca.jtimes(dT_dqd, q, qd) - ca.gradient(T, q)  # d/dt(∂T/∂q̇) − ∂T/∂q without the M q̈ part
    G = ca.gradient(V, q)
    Mdot = ca.reshape(ca.jtimes(ca.vec(M), q, qd), n, n)
    return ca.Function("lag", [q, qd, m, ll, g], [M, Cq, G, Mdot])


def _state(draw: st.DrawFn, n: int) -> tuple[np.ndarray, np.ndarray]:
    q = np.array(draw(st.lists(angle, min_size=n, max_size=n)))
    qd = np.array(draw(st.lists(rate, min_size=n, max_size=n)))
    return q, qd


@st.composite
def chains(draw: st.DrawFn, sizes: tuple[int, ...] = tuple(range(1, N_MAX_PLANT + 1))) -> tuple:
    n = draw(st.sampled_from(sizes))
    p = ChainParams(
        n=n,
        m=tuple(draw(st.lists(positive, min_size=n, max_size=n))),
        l=tuple(draw(st.lists(positive, min_size=n, max_size=n))),
        g=draw(st.floats(0.0, 20.0)),
        b=0.0,
    )
    q, qd = _state(draw, n)
    return p, q, qd


@seed(SEED)
@given(chains())
def test_chain_terms_equal_the_lagrangian_derivation(case: tuple) -> None:
    p, q, qd = case
    M, C, G = chain_terms(p, q, qd)
    Mr, Cr, Gr, _ = (np.array(a) for a in lagrangian_terms(p.n)(q, qd, p.masses, p.lengths, p.g))
    # two evaluations of the same sums of O(n²) products of values near 1 (masses, lengths ≤ 3, n ≤ 8):
    # each term carries a few ulps, so 1e-12 of the largest magnitude bounds the difference
    scale_m = np.abs(Mr).max()
    assert np.abs(M - Mr).max() <= 1e-12 * scale_m
    assert np.abs(C - Cr.ravel()).max() <= 1e-12 * max(1.0, np.abs(Cr).max(), scale_m * np.abs(qd).max() ** 2)
    assert np.abs(G - Gr.ravel()).max() <= 1e-12 * max(1.0, np.abs(Gr).max(), scale_m * p.g)


@seed(SEED)
@given(chains())
def test_chain_inertia_is_symmetric_positive_definite(case: tuple) -> None:
    p, q, qd = case
    M, _, _ = chain_terms(p, q, qd)
    assert np.array_equal(M, M.T)  # the code fills the upper triangle and mirrors it: exactly symmetric
    # M = SᵀDS with D = Σ mᵢ JᵢᵀJᵢ ≻ 0; its smallest eigenvalue is positive (relative to its largest)
    eig = np.linalg.eigvalsh(M)
    assert eig[0] > 1e-12 * eig[-1]
    np.linalg.cholesky(M)  # LAPACK agrees that M is positive definite


@seed(SEED)
@given(chains())
def test_mdot_minus_2c_is_skew_symmetric(case: tuple) -> None:
    p, q, qd = case
    C = coriolis_matrix(p, q, qd)
    *_, Mdot = lagrangian_terms(p.n)(q, qd, p.masses, p.lengths, p.g)
    N = np.array(Mdot) - 2.0 * C
    _, Cvec, _ = chain_terms(p, q, qd)
    scale = max(1.0, np.abs(np.array(Mdot)).max(), np.abs(C).max())
    # N + Nᵀ = 0 exactly in exact arithmetic; in floating point, rounding of O(n²) terms
    assert np.abs(N + N.T).max() <= 1e-12 * scale
    # and this C is the matrix of the Coriolis vector the equations of motion use
    assert np.abs(C @ qd - Cvec).max() <= 1e-12 * max(1.0, np.abs(Cvec).max(), scale * np.abs(qd).max())


@seed(SEED)
@given(chains(sizes=(2,)))
def test_two_link_chain_is_the_paper_arm(case: tuple) -> None:
    p, q, qd = case
    arm = ArmParams(m1=p.masses[0], m2=p.masses[1], l1=p.lengths[0], l2=p.lengths[1], g=p.g)
    M, C, G = chain_terms(p, q, qd)
    Ma, Ca, Ga = arm_terms(arm, q, qd)
    # the chain forms cos(θ₁ − θ₂) as c₁c₂ + s₁s₂ and sums in another order: a few ulps of each term
    tol = 1e-13 * max(1.0, np.abs(Ma).max() * max(1.0, np.abs(qd).max() ** 2, p.g))
    assert np.abs(M - Ma).max() <= tol
    assert np.abs(C - Ca).max() <= tol
    assert np.abs(G - Ga).max() <= tol
    tau = np.array([3.0, -2.0])
    qdd = ChainPlant(p, friction=False).accel(0.0, q, qd, tau)
    qdd_arm = ArmPlant(arm, friction=False, disturbance=False).accel(0.0, q, qd, tau)
    assert np.abs(qdd - qdd_arm).max() <= 1e-9 * max(1.0, np.abs(qdd_arm).max())  # M⁻¹ amplifies by cond(M)


def _energy_drift(plant: ChainPlant | ServoPlant, energy, x0: np.ndarray, T: float) -> float:
    n = plant.n

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        return np.concatenate([x[n:], plant.accel(t, x[:n], x[n:], np.zeros(n))])

    sol = solve_ivp(rhs, (0.0, T), x0, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=False)
    assert sol.success
    e = np.array([energy(sol.y[:n, k], sol.y[n:, k]) for k in range(sol.y.shape[1])])
    return float(np.abs(e - e[0]).max() / max(1.0, abs(e[0])))


@pytest.mark.parametrize("n", [3, 6])
def test_chain_conserves_energy_without_input_or_friction(n: int) -> None:
    p = ChainParams(n=n, m=tuple(1.0 + 0.1 * i for i in range(n)), l=tuple(1.0 - 0.05 * i for i in range(n)), b=0.0)
    x0 = np.concatenate([np.linspace(0.3, -0.4, n), np.linspace(1.0, -0.5, n)])
    plant = ChainPlant(p, friction=False)
    # DOP853 at rtol = atol = 1e-12 keeps its own energy error near 1e-11 over 2 s (the motion stays
    # bounded); a wrong Coriolis or gravity term changes the energy at the percent level (below)
    drift = _energy_drift(plant, lambda q, qd: chain_energy(p, q, qd), x0, 2.0)
    assert drift < 1e-9

    class Wrong(ChainPlant):  # the same chain with the Coriolis vector 1 % too large
        def accel(self, t, q, qd, tau):  # type: ignore[no-untyped-def]
            M, C, G = chain_terms(self.params, q, qd)
            return np.linalg.solve(M, tau - 1.01 * C - G)

    assert _energy_drift(Wrong(p, friction=False), lambda q, qd: chain_energy(p, q, qd), x0, 2.0) > 1e-4


def test_servo_conserves_energy_without_input_or_friction() -> None:
    p = ServoParams(b=0.0, tau_c=0.0)
    plant = ServoPlant(p, coulomb=False)
    drift = _energy_drift(plant, lambda q, qd: servo_energy(p, float(q[0]), float(qd[0])), np.array([1.0, 3.0]), 2.0)
    assert drift < 1e-9  # the same integrator tolerance as the chain's


def test_servo_nominal_model_is_the_plant_without_coulomb_friction() -> None:
    p = ServoParams()
    model, plant = ServoModel(p), ServoPlant(p, coulomb=True)
    q, qd, tau = np.array([0.7]), np.array([0.3]), np.array([0.05])
    M0, h0 = model.nominal(q, qd)
    J = p.J_l + p.N**2 * p.J_m
    # by hand: J q̈ = N τ − b q̇ − τ_c tanh(q̇/v_s) − m g r sin q, and M₀ q̈ + h₀ = τ − τ_c tanh(q̇/v_s)/N
    assert M0[0, 0] == pytest.approx(J / p.N, rel=1e-15)
    qdd = plant.accel(0.0, q, qd, tau)[0]
    assert M0[0, 0] * qdd + h0[0] == pytest.approx(tau[0] - p.tau_c * math.tanh(qd[0] / p.v_s) / p.N, rel=1e-13)
    # f + b u is the plant without Coulomb friction
    assert model.f(q, qd, 0.0)[0] + model.b(q, qd, 0.0)[0, 0] * tau[0] == pytest.approx(
        ServoPlant(p, coulomb=False).accel(0.0, q, qd, tau)[0], rel=1e-12
    )


def test_parameters_are_validated_by_the_registry() -> None:
    with pytest.raises(ValueError, match=r"m\[2\] = -1 is invalid: m must be finite and > 0"):
        ChainParams(n=3, m=(1.0, -1.0, 1.0))
    with pytest.raises(ValueError, match="the chain has 1 to 8 links"):
        ChainParams(n=9)
    with pytest.raises(ValueError, match="v_s = 0 is invalid"):
        ServoParams(v_s=0.0)
    with pytest.raises(ValueError, match="chainN, 1 <= N <= 8"):
        get_model("chain0")


# ------------------------------------------------------------------ the closed loop on each plant
def _tracking_bound(model: str) -> float:
    """(k₁² + k₂) Ts² / β₁: the sampled super-twisting keeps |s| at O(Ts²) (over one sample the k₁√|s|
    term moves s by about Ts·k₁√|s|, a fixed point at |s| ~ k₁²Ts², and the integral state by k₂Ts, which
    moves s by k₂Ts²); on the surface ε̇ = −β₁ε + s − (the terminal term, which only helps), so |ε| ≤ |s|/β₁
    once e^(−β₁t) has decayed (t ≥ 2 s: e^(−24))."""
    spec = get_model(model)
    g = get_law("st-ntsmc").defaults()
    g.update(spec.default_gains(get_law("st-ntsmc")))
    k1, k2, b1 = (float(np.max(g[k])) for k in ("k1", "k2", "beta1"))
    return (k1 * k1 + k2) * spec.Ts**2 / b1


@pytest.mark.parametrize("model", ["servo", "chain3", "chain6"])
def test_st_ntsmc_tracks_the_reference_on_each_plant(model: str) -> None:
    sc = model_scenario(model).with_(T=3.0)
    res = run(sc, "st-ntsmc", engine="python")
    late = res.t >= 2.0
    err = np.abs(res.e[late]).max()
    assert err <= _tracking_bound(model), (model, err, _tracking_bound(model))
    assert np.abs(res.e[0]).max() >= 0.2  # it started 0.2 rad or more away (0.3 rad for the servo)
    assert np.all(np.isfinite(res.tau))


@pytest.mark.parametrize("model", ["servo", "chain3", "chain6"])
def test_st_ntsmc_tracks_the_reference_on_each_plant_natively(model: str) -> None:
    # the whole default scenario in the C core: the same bound as the oracle's, to its last sample
    sc = model_scenario(model)
    res = run(sc, "st-ntsmc", engine="native")
    assert res.t[-1] >= 3.0
    late = res.t >= 2.0
    err = np.abs(res.e[late]).max()
    assert err <= _tracking_bound(model), (model, err, _tracking_bound(model))
    assert np.all(np.isfinite(res.tau))


def test_servo_defaults_need_the_larger_super_twisting_gains() -> None:
    # the smoothed Coulomb term's derivative |ḋ| ≤ τ_c/(J v_s)·|q̈| ≈ 88 rad/s³ at the reference's peak
    # q̈ = 0.5(π/2)² rad/s²; Table 1's k₂ = 5 is below it (the error stays at the 1e-2 rad level after
    # each reversal), the servo's default k₂ = 120 above it
    sc = model_scenario("servo").with_(T=3.0)
    res = run(sc, "st-ntsmc", {"k1": 9.0, "k2": 5.0}, engine="python")
    assert np.abs(res.e[res.t >= 2.0]).max() > 100 * _tracking_bound("servo")


_RESULT_ARRAYS = ("t", "q", "qdot", "e", "edot", "s", "tau", "z")


def _assert_bit_identical(a: SimulationResult, b: SimulationResult) -> None:
    for name in _RESULT_ARRAYS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape, (name, x.shape, y.shape)
        assert np.array_equal(x, y), (name, float(np.max(np.abs(x - y))))


@pytest.mark.parametrize("friction", [True, False])
@pytest.mark.parametrize("model", ["servo", "chain3", "chain6"])
def test_native_plant_loop_is_the_oracle_bit_for_bit(model: str, friction: bool) -> None:
    # the same operations in the same order (law with the nominal M0, h0, z update, RK4 with tau held):
    # every array equal, not close; with the plant's friction (the servo's Coulomb term, the chain's b) and without
    sc = model_scenario(model).with_(T=0.3, friction=friction)
    native_res = run(sc, "st-ntsmc", engine="native")
    python_res = run(sc, "st-ntsmc", engine="python")
    _assert_bit_identical(native_res, python_res)
    assert native_res.meta["engine"] == "native" and native_res.meta["gains"] == python_res.meta["gains"]
    assert np.abs(native_res.e).max() > 0.0  # a loop that moves: the comparison is not of constants


@pytest.mark.parametrize("law", ["ntsmc-sign", "ntsmc-sat", "ntsmc-smooth", "c-tsmc"])
def test_native_plant_loop_other_laws_are_the_oracle_bit_for_bit(law: str) -> None:
    sc = model_scenario("chain3").with_(T=0.1)
    _assert_bit_identical(run(sc, law, engine="native"), run(sc, law, engine="python"))


@pytest.mark.parametrize("n", range(1, N_MAX_PLANT + 1))
def test_native_plant_loop_is_the_oracle_bit_for_bit_on_every_chain_size(n: int) -> None:
    """Every chainN the default (native) engine runs gives the oracle's bits, eight links included (where a sum of
    eight or more terms in numpy's own order would round differently), for every law."""
    sc = model_scenario(f"chain{n}").with_(T=0.05)
    for law in LAW_NAMES:
        _assert_bit_identical(run(sc, law, engine="native"), run(sc, law, engine="python"))


def _uneven_chain(n: int, scale: float) -> ChainParams:
    """A chain whose links all differ (masses, lengths, frictions): a term that reads one link's parameter for
    another's changes the dynamics, which the default chains (equal links) cannot show."""
    k = np.arange(n)
    return ChainParams(
        n=n,
        m=tuple(float(x) for x in scale * (1.2 - 0.1 * k)),
        l=tuple(float(x) for x in 0.9 - 0.08 * k),
        b=tuple(float(x) for x in 0.05 + 0.02 * k),
    )


@pytest.mark.parametrize("n", [3, N_MAX_PLANT])
def test_native_plant_loop_with_uneven_links_is_the_oracle_bit_for_bit(n: int) -> None:
    """Links of different masses, lengths and frictions, and a nominal model that differs from the plant (so the
    terms of both are used): the native loop is the oracle's to the bit for every law, each link's parameters
    read for that link in the inertia, Coriolis and gravity terms."""
    sc = model_scenario(f"chain{n}").with_(plant=_uneven_chain(n, 1.0), nominal=_uneven_chain(n, 0.9), T=0.05)
    for law in LAW_NAMES:
        _assert_bit_identical(run(sc, law, engine="native"), run(sc, law, engine="python"))


@pytest.mark.parametrize("law", ["ntsmc-sat", "c-tsmc"])
def test_native_plant_loop_saturated_laws_without_a_state_are_the_oracle_bit_for_bit(law: str) -> None:
    # (S1) on the laws with no integrator, at any n (the compiled general law): the limit is reached
    sc = model_scenario("chain3").with_(T=0.2)
    native_res = run(sc, law, {"tau_max": 5.0}, engine="native")
    _assert_bit_identical(native_res, run(sc, law, {"tau_max": 5.0}, engine="python"))
    assert np.abs(native_res.tau).max() == 5.0


@pytest.mark.parametrize("options", [{"discretisation": "implicit"}, {"discretisation": "implicit", "tau_max": 20.0}])
@pytest.mark.parametrize("model", ["chain3", "chain8"])
def test_native_plant_loop_implicit_ntsmc_sign_is_the_oracle_bit_for_bit(
    model: str, options: dict[str, object]
) -> None:
    # the implicit scheme's other law (the conditioned integrator is the ST law's only): at any n the compiled
    # general law, not the n = 2 one
    sc = model_scenario(model).with_(T=0.2)
    _assert_bit_identical(
        run(sc, "ntsmc-sign", options, engine="native"), run(sc, "ntsmc-sign", options, engine="python")
    )


@pytest.mark.parametrize(
    "options",
    [
        {"tau_max": 20.0, "anti_windup": "conditioned"},
        {"discretisation": "implicit"},
        {"tau_max": 20.0, "anti_windup": "conditioned", "discretisation": "implicit"},
    ],
    ids=["saturated-conditioned", "implicit", "saturated-conditioned-implicit"],
)
@pytest.mark.parametrize("model", ["chain3", "chain8"])
def test_native_plant_loop_actuator_options_are_the_oracle_bit_for_bit(model: str, options: dict[str, object]) -> None:
    # the conditioned integrator needs M0^-1: by the Cholesky factor, as the C core, not by LAPACK
    sc = model_scenario(model).with_(T=0.2)
    native_res = run(sc, "st-ntsmc", options, engine="native")
    _assert_bit_identical(native_res, run(sc, "st-ntsmc", options, engine="python"))
    if "tau_max" in options:
        assert np.abs(native_res.tau).max() == 20.0  # the limit was reached: the saturated path ran


def test_native_plant_loop_keeps_nominal_and_true_plant_apart() -> None:
    # a nominal chain lighter than the true one, friction off, two RK4 substeps per sample
    base = model_scenario("chain3")
    sc = base.with_(T=0.2, nominal=ChainParams(n=3, m=(0.8, 1.2, 0.6)), friction=False, h=base.Ts / 2)
    native_res = run(sc, "st-ntsmc", engine="native")
    _assert_bit_identical(native_res, run(sc, "st-ntsmc", engine="python"))
    assert native_res.meta["n_sub"] == 2
    same = run(base.with_(T=0.2, friction=False, h=base.Ts / 2), "st-ntsmc", engine="native")
    assert not np.array_equal(native_res.tau, same.tau)  # the nominal model reached the law


def test_native_plant_loop_reports_a_diverging_chain_with_the_rows_before() -> None:
    # Ts = 0.2 s with k1 = 500, k2 = 5000: the sampled super-twisting overshoots and the state blows up
    from ntsmc.errors import Diverged

    sc = model_scenario("chain3").with_(T=20.0, Ts=0.2)
    with np.errstate(all="ignore"), pytest.raises(Diverged) as info:
        run(sc, "st-ntsmc", {"k1": 500.0, "k2": 5000.0}, engine="native")
    part = info.value.result
    assert part is not None and 1 <= len(part.t) < 100
    assert np.isfinite(part.q).all() and np.isfinite(part.qdot).all()
    assert part.q.shape == (len(part.t), 3)


def test_native_closed_loop_refuses_a_mismatched_nominal_and_a_foreign_switch() -> None:
    from ntsmc import native

    sc = model_scenario("servo")
    args = (sc.reference, sc.q0, sc.qdot0, sc.Ts, 1, 10)
    with pytest.raises(ValueError, match="parameters of one plant, got ServoParams and ChainParams"):
        native.closed_loop("st-ntsmc", None, sc.plant, ChainParams(n=1), *args)
    with pytest.raises(ValueError, match="parameters of one plant, got ArmParams and ServoParams"):
        native.closed_loop("st-ntsmc", None, ArmParams(), sc.nominal, *args)
    with pytest.raises(
        ValueError, match="disturbance is not a switch of the servo's unmodelled terms; it takes friction"
    ):
        native.closed_loop("st-ntsmc", None, sc.plant, sc.nominal, *args, disturbance=False)
    with pytest.raises(ValueError, match="Ts must be finite and > 0 s"):  # the C core's own check
        native.closed_loop("st-ntsmc", None, sc.plant, sc.nominal, sc.reference, sc.q0, sc.qdot0, 0.0, 1, 10)


def test_a_scenario_takes_only_its_plants_switches() -> None:
    """A servo or chain scenario has friction and no (49) disturbance or scales; the arm's has all five."""
    servo = model_scenario("servo")
    assert servo.options() == {"friction": True} and servo.disturbance is None and servo.friction_scale is None
    with pytest.raises(ValueError, match="disturbance = True is invalid: model servo has no disturbance"):
        servo.with_(disturbance=True)
    with pytest.raises(ValueError, match="friction_scale = 2.0 is invalid: model chain3 has no friction_scale"):
        model_scenario("chain3").with_(friction_scale=2.0)
    with pytest.raises(ValueError, match="nominal must be the parameters of the same plant"):
        servo.with_(nominal=ArmParams())
    with pytest.raises(ValueError, match="reference has 2 joints; model servo has 1"):
        servo.with_(reference=model_scenario("arm").reference)
    arm = model_scenario("arm")
    assert arm.model == "arm" and arm.options() == {
        "friction": True,
        "disturbance": True,
        "friction_scale": 1.0,
        "disturbance_amplitude": 0.2,
        "disturbance_frequency": 1.0,
    }
    assert model_scenario("chain4").with_(friction=False).plant_model().friction is False


def test_arm_model_is_the_paper_scenario_unchanged() -> None:
    a = run(model_scenario("arm").with_(T=0.2), "st-ntsmc", engine="native")
    b = run(model_scenario().with_(T=0.2), "st-ntsmc", engine="native")
    from ntsmc.scenarios import paper_scenario

    c = run(paper_scenario().with_(T=0.2), "st-ntsmc", engine="native")
    for name in ("q", "qdot", "tau", "s", "z"):
        assert np.array_equal(getattr(a, name), getattr(c, name))
        assert np.array_equal(getattr(b, name), getattr(c, name))


# ------------------------------------------------------------------ the plant FMUs
PLANT_FMUS = ["servo"] + [f"chain{n}" for n in CHAIN_SIZES]


@pytest.fixture(scope="module")
def plant_fmu(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    """(model, FMI version) -> the built plant FMU, unzipped once per module."""
    cache: dict[tuple[str, int], FMU] = {}

    def get(model: str, fmi: int) -> FMU:
        if (model, fmi) not in cache:
            archive = nfmu.fmu_dir() / f"ntsmc_{model}_fmi{fmi}.fmu"
            cache[model, fmi] = unzip(archive, tmp_path_factory.mktemp(f"{model}-fmi{fmi}"))
        return cache[model, fmi]

    return get


def test_committed_templates_are_the_generator_output() -> None:
    for path, text in templates(ROOT / "fmu_src").items():
        assert path.read_text(encoding="utf-8") == text, f"{path} differs: run python -m ntsmc.plants.fmi_xml"


@pytest.mark.parametrize("model", PLANT_FMUS)
@pytest.mark.parametrize("fmi", [2, 3])
def test_plant_fmu_validates_with_fmpy(model: str, fmi: int) -> None:
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(nfmu.fmu_dir() / f"ntsmc_{model}_fmi{fmi}.fmu")) == []


@pytest.mark.parametrize("model", PLANT_FMUS)
@pytest.mark.parametrize("fmi", [2, 3])
def test_plant_fmu_start_values_are_the_registry_defaults(plant_fmu, model: str, fmi: int) -> None:  # type: ignore[no-untyped-def]
    fmu = plant_fmu(model, fmi)
    spec = get_model(model)
    table = SERVO_PARAMS if spec.kind == "servo" else CHAIN_PARAMS
    with Instance(fmu) as inst:
        assert inst.enter_init() == OK, inst.text()
        for key, p in table.items():
            names = [f"{key}[{i + 1}]" for i in range(spec.n)] if p.shape == "joint" else [key]
            assert inst.real(names) == [p.default] * len(names), key  # the C defaults, not only the XML's
        assert inst.real([f"q[{i + 1}]" for i in range(spec.n)]) == list(spec.q0)
        assert inst.real([f"qdot[{i + 1}]" for i in range(spec.n)]) == list(spec.qdot0)


@pytest.mark.parametrize("fmi", [2, 3])
def test_plant_fmu_refuses_an_invalid_parameter_with_its_range(plant_fmu, fmi: int) -> None:  # type: ignore[no-untyped-def]
    with Instance(plant_fmu("chain3", fmi)) as inst:
        assert inst.enter_init() == OK
        assert inst.set(["m[2]"], [-1.0]) == OK  # checked when initialization ends
        assert inst.exit_init() != OK
        assert "m[2] = -1 is invalid: m must be finite and > 0" in inst.text()
    with Instance(plant_fmu("servo", fmi)) as inst:
        inst.init()
        assert inst.set(["v_s"], [0.0]) != OK  # a tunable parameter in step mode: refused at once
        assert "v_s = 0 is invalid" in inst.text()


def _fmu_closed_loop(fmu: FMU, model: str, T: float, fed: bool) -> dict[str, np.ndarray]:
    """ST-NTSMC of the oracle on the plant FMU, the FMU stepped by Ts with h_max = Ts (one RK4 step, as the
    oracle's default); `fed`: the law's model is the FMU's outputs M0, h0 (use_external_model)."""
    sc = model_scenario(model).with_(T=T)
    n = sc.n
    spec = get_model(model)
    law_spec = get_law("st-ntsmc")
    gains = spec.default_gains(law_spec)
    ext = ExternalModel(n)
    law = make_law("st-ntsmc", ext if fed else sc.nominal_model(), **gains)
    qn = [f"q[{i + 1}]" for i in range(n)]
    vn = [f"qdot[{i + 1}]" for i in range(n)]
    mn = [f"M0[{i + 1},{j + 1}]" for i in range(n) for j in range(n)]
    hn = [f"h0[{i + 1}]" for i in range(n)]
    tn = [f"tau[{i + 1}]" for i in range(n)]
    K = int(round(T / sc.Ts))
    out = {k: np.empty((K + 1, n)) for k in ("q", "qdot", "tau", "h0")}
    out["M0"] = np.empty((K + 1, n * n))
    z = np.zeros(n)
    with Instance(fmu) as inst:
        assert inst.enter_init() == OK
        assert inst.set(["h_max"], [sc.Ts]) == OK
        assert inst.exit_init() == OK, inst.text()
        for k in range(K + 1):
            t = k * sc.Ts
            q, qd = np.array(inst.real(qn)), np.array(inst.real(vn))
            M0, h0 = np.array(inst.real(mn)), np.array(inst.real(hn))
            ext.set(M0, h0)
            xd, vd, ad = sc.reference(t)
            u, s = law.control(t, q, qd, xd, vd, ad, z)
            for key, v in (("q", q), ("qdot", qd), ("tau", u), ("h0", h0), ("M0", M0)):
                out[key][k] = v
            if k == K:
                break
            z = law.z_update(sc.Ts, s, z)
            assert inst.set(tn, list(u)) == OK
            assert inst.do_step(t, sc.Ts) == OK, inst.text()
    return out


@pytest.mark.parametrize("model", PLANT_FMUS)
@pytest.mark.parametrize("fmi", [2, 3])
def test_plant_fmu_reproduces_the_oracle_bit_for_bit(plant_fmu, model: str, fmi: int) -> None:  # type: ignore[no-untyped-def]
    T = 0.3
    ref = run(model_scenario(model).with_(T=T), "st-ntsmc", engine="python")
    got = _fmu_closed_loop(plant_fmu(model, fmi), model, T, fed=False)
    # the same RK4, the same accel in the same order of operations: the same doubles
    assert np.array_equal(got["q"], ref.q)
    assert np.array_equal(got["qdot"], ref.qdot)
    assert np.array_equal(got["tau"], ref.tau)
    # and the FMU's M0, h0 are the oracle's nominal model at each state
    nominal = model_scenario(model).nominal_model()
    for k in (0, len(ref.t) // 2, len(ref.t) - 1):
        M0, h0 = nominal.nominal(ref.q[k], ref.qdot[k])
        assert np.array_equal(got["M0"][k], M0.ravel())
        assert np.array_equal(got["h0"][k], h0)


@pytest.mark.parametrize("model", PLANT_FMUS)
def test_law_fed_by_the_fmu_nominal_outputs_tracks_like_the_oracle(plant_fmu, model: str) -> None:  # type: ignore[no-untyped-def]
    # the controller's use_external_model path: the law knows nothing of the plant but M0, h0 from the FMU
    T = 0.3
    ref = run(model_scenario(model).with_(T=T), "st-ntsmc", engine="python")
    got = _fmu_closed_loop(plant_fmu(model, 3), model, T, fed=True)
    assert np.array_equal(got["q"], ref.q)
    assert np.array_equal(got["tau"], ref.tau)


# ------------------------------------------------------------------ the command line
def test_simulate_model_servo_writes_one_joint(tmp_path: Path) -> None:
    out = tmp_path / "servo.csv"
    res = CliRunner().invoke(main, ["simulate", "--model", "servo", "--T", "0.05", "--out", str(out)])
    assert res.exit_code == 0, res.output
    header = out.read_text().splitlines()[0]
    assert header == "t,q1,qdot1,e1,edot1,s1,tau1,z1"
    import json

    prov = json.loads(out.with_suffix(".metrics.json").read_text())["provenance"]
    assert prov["engine"] == "native" and prov["scenario"]["model"] == "servo"  # the default engine, as the arm's
    assert prov["gains"]["k2"] == [120.0]  # the servo's default, not Table 1's


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--model", "chain9"], "model must be one of arm, servo, chain3, chain6"),
        (["--model", "servo", "--scenario", "mismatch"], "scenario mismatch is one of the arm's"),
        (["--model", "servo", "--k1", "9,8"], "k1 must be a number or 1 numbers"),
    ],
)
def test_simulate_model_user_errors_exit_2(tmp_path: Path, args: list[str], message: str) -> None:
    res = CliRunner().invoke(main, ["simulate", *args, "--T", "0.01", "--out", str(tmp_path / "r.csv")])
    assert res.exit_code == 2, res.output
    assert message in res.output
    assert "Traceback" not in res.output


@pytest.mark.parametrize("model", ["servo", "chain3"])
def test_simulate_model_default_engine_is_native_with_the_python_engine_values(model: str, tmp_path: Path) -> None:
    import json

    outs = {}
    for engine in ("default", "native", "python"):
        outs[engine] = tmp_path / f"{engine}.csv"
        args = ["simulate", "--model", model, "--T", "0.1", "--out", str(outs[engine])]
        res = CliRunner().invoke(main, args if engine == "default" else [*args, "--engine", engine])
        assert res.exit_code == 0, res.output
    got = {engine: SimulationResult.from_csv(path) for engine, path in outs.items()}
    spec = get_model(model)
    assert got["default"].q.shape == (round(0.1 / spec.Ts) + 1, spec.n)
    _assert_bit_identical(got["default"], got["python"])  # the CSV writes every value so that it reads back exactly
    _assert_bit_identical(got["native"], got["python"])
    prov = {e: json.loads(p.with_suffix(".metrics.json").read_text())["provenance"] for e, p in outs.items()}
    assert [prov[e]["engine"] for e in ("default", "native", "python")] == ["native", "native", "python"]
    metrics = {e: json.loads(p.with_suffix(".metrics.json").read_text())["st-ntsmc"] for e, p in outs.items()}
    assert metrics["default"] == metrics["python"]


def test_simulate_diverging_chain_writes_the_same_rows_on_both_engines(tmp_path: Path) -> None:
    """A run that diverges is no usage error on either engine: the rows before it, marked as diverged, exit 1."""
    import json

    got = {}
    for engine in ("native", "python"):
        out = tmp_path / f"{engine}.csv"
        args = ["simulate", "--model", "chain3", "--engine", engine, "--T", "20", "--Ts", "0.2", "--out", str(out)]
        res = CliRunner().invoke(main, [*args, "--k1", "500", "--k2", "5000"])
        assert res.exit_code == 1 and "diverged at t = 0.6 s" in res.output, res.output
        record = json.loads(out.with_suffix(".metrics.json").read_text())
        assert record["diverged"]["rows"] == 3 and record["provenance"]["engine"] == engine
        got[engine] = SimulationResult.from_csv(out)
    _assert_bit_identical(got["native"], got["python"])


def test_oracle_reports_a_diverging_chain_as_the_native_loop_does() -> None:
    """The chain's Cholesky solve fails at an RK4 stage that is no longer finite: the oracle raises Diverged at the
    native loop's time, with the native loop's rows (and not the solve's ValueError)."""
    from ntsmc.errors import Diverged

    sc = model_scenario("chain3").with_(T=20.0, Ts=0.2)
    gains = {"k1": 500.0, "k2": 5000.0}
    caught = {}
    for engine in ("native", "python"):
        with np.errstate(all="ignore"), pytest.raises(Diverged) as info:
            run(sc, "st-ntsmc", gains, engine=engine)
        caught[engine] = info.value
    # the case where the oracle's solve refuses: the plant's M at a stage that is no longer finite
    assert "(the plant: the chain's inertia M[1,1] = nan is not finite)" in str(caught["python"])
    assert caught["python"].t == caught["native"].t
    a, b = caught["native"].result, caught["python"].result
    assert a is not None and b is not None and len(a.t) >= 2
    _assert_bit_identical(a, b)


def test_simulate_config_picks_the_model_and_its_parameters(tmp_path: Path) -> None:
    cfg = tmp_path / "chain.toml"
    cfg.write_text(
        '[scenario]\nmodel = "chain3"\nT = 0.02\nq0 = [1.1, 0.6, 0.6]\nfriction = false\n'
        "[scenario.plant]\nm = [1.0, 1.5, 0.5]\n"
    )
    out = tmp_path / "r.csv"
    res = CliRunner().invoke(main, ["simulate", "--config", str(cfg), "--out", str(out)])
    assert res.exit_code == 0, res.output
    lines = out.read_text().splitlines()
    assert lines[0].startswith("t,q1,q2,q3,qdot1")
    assert lines[1].startswith("0,1.1,0.6,0.6,")
    bad = tmp_path / "bad.toml"
    bad.write_text('[scenario]\nmodel = "servo"\npayload = 0.5\n')
    res = CliRunner().invoke(main, ["simulate", "--config", str(bad), "--out", str(tmp_path / "b.csv")])
    assert res.exit_code == 2 and "payload belong(s) to the arm's (49)" in res.output


def test_gains_check_per_joint_of_a_model() -> None:
    res = CliRunner().invoke(
        main, ["gains", "check", "--model", "chain3", "--k1", "9,9,9", "--k2", "5", "--delta", "0.1"]
    )
    assert res.exit_code == 0, res.output
    res = CliRunner().invoke(
        main, ["gains", "check", "--model", "chain3", "--k1", "9,9", "--k2", "5", "--delta", "0.1"]
    )
    assert res.exit_code == 2 and "3-joint" in res.output


def _source_files(md: object) -> list[str]:
    (conf,) = md.buildConfigurations  # type: ignore[attr-defined]
    return [f for fs in conf.sourceFileSets for f in fs.sourceFiles]


@pytest.mark.parametrize("model", PLANT_FMUS)
@pytest.mark.parametrize("fmi", [2, 3])
def test_plant_fmu_sources_alone_rebuild_the_same_plant(plant_fmu, model: str, fmi: int, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """The shipped C sources (plus the FMI headers) compile without warnings to a binary with the same steps."""
    import re
    import shutil
    import subprocess

    from ntsmc.build import fmi_include_dir

    fmu = plant_fmu(model, fmi)
    src = fmu.unzipdir / "sources"
    files = _source_files(fmu.md)
    assert "ntsmc_plants.c" in files and "model.c" in files
    for name in sorted(p.name for p in src.iterdir() if p.suffix in (".c", ".h")):
        for inc in re.findall(r'#include\s+"([^"]+)"', (src / name).read_text()):
            assert (src / inc).is_file() or re.fullmatch(r"fmi[23]\w*\.h", inc), (name, inc)
    cc = shutil.which("cc") or shutil.which("gcc")
    assert cc, "a C compiler is needed (the FMUs are built with one)"
    copy = tmp_path / "fmu"
    shutil.copytree(fmu.unzipdir, copy)
    so = fmu.binary.name
    cmd = [cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-shared", "-fPIC",
           f"-DFMI_VERSION={fmi}", f"-I{src}", f"-I{fmi_include_dir()}", *(str(src / f) for f in files), "-lm",
           "-o", str(copy / fmu.binary.relative_to(fmu.unzipdir))]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    rebuilt = FMU(fmu.archive, copy, fmu.fmi, fmu.identifier, fmu.token, fmu.variables, fmu.md)
    assert rebuilt.binary.name == so
    a = _fmu_closed_loop(rebuilt, model, 0.05, fed=False)
    b = _fmu_closed_loop(fmu, model, 0.05, fed=False)
    assert np.array_equal(a["q"], b["q"]) and np.array_equal(a["qdot"], b["qdot"])


@pytest.mark.parametrize("model", PLANT_FMUS)
@pytest.mark.parametrize("fmi", [2, 3])
def test_plant_fmu_binary_exports_only_the_fmi_api(model: str, fmi: int) -> None:
    from ntsmc.binary import GLIBC_FLOOR, binary_facts, fmi_api

    facts = binary_facts(nfmu.fmu_dir() / f"ntsmc_{model}_fmi{fmi}.fmu", fmi, f"ntsmc_{model}")
    assert facts.glibc_versions and max(facts.glibc_versions) <= GLIBC_FLOOR
    assert set(facts.exported) == fmi_api(fmi)


@pytest.mark.parametrize("fmi", [2, 3])
def test_each_fmu_refuses_the_instantiation_token_of_every_other(fmi: int, tmp_path: Path) -> None:
    """Every FMU of one FMI version (the plants, each chain size, the controllers and their n-joint variants) has
    its own token; its binary instantiates with it and refuses each other FMU's token, logging why."""
    fmus = {p.name: unzip(p, tmp_path / p.stem) for p in sorted(nfmu.fmu_dir().glob(f"ntsmc_*_fmi{fmi}.fmu"))}
    # the controller's integer-coded twin is its binary with another description: its token is the controller's
    twin = fmus.pop(nfmu.fmu_filename("controller", fmi, integer_coded=True))
    assert twin.token == fmus[nfmu.fmu_filename("controller", fmi)].token
    names = set(fmus)
    assert {f"ntsmc_{m}_fmi{fmi}.fmu" for m in PLANT_FMUS} <= names
    controllers = (
        {f"ntsmc_controller_n{n}_fmi2.fmu" for n in (1, 3, 6)} if fmi == 2 else {"ntsmc_controller_n_fmi3.fmu"}
    )
    assert {f"ntsmc_controller_fmi{fmi}.fmu", *controllers} <= names
    tokens = {name: f.token for name, f in fmus.items()}
    assert len(set(tokens.values())) == len(tokens), tokens
    # the clocked variants (FMI 3.0) instantiate only with event mode (tests/test_clocks.py): their tokens are
    # among the others every FMU here refuses
    for name in [n for n in fmus if "_clocked_" in n]:
        del fmus[name]
    for n in CHAIN_SIZES:
        assert tokens[f"ntsmc_chain{n}_fmi{fmi}.fmu"] == chain_token(n)
    for name, fmu in fmus.items():
        with Instance(fmu) as own:
            assert own.c is not None, (name, own.text())
        for other, token in tokens.items():
            if other == name:
                continue
            wrong = Instance(fmu, token=token)
            assert wrong.c is None, (name, other)
            reason = f'wrong instantiation token / GUID "{token}" for {fmu.identifier}'
            assert any(reason in m for m in wrong.errors()), (name, other, wrong.messages)


@pytest.mark.parametrize("model", ["servo", "chain3"])
@pytest.mark.parametrize("fmi", [2, 3])
def test_plant_fmu_range_checks_are_the_registry_ranges(plant_fmu, model: str, fmi: int) -> None:  # type: ignore[no-untyped-def]
    """Each parameter probed on both sides of its registry bound: the C check and the registry agree."""
    spec = get_model(model)
    table = SERVO_PARAMS if spec.kind == "servo" else CHAIN_PARAMS
    with Instance(plant_fmu(model, fmi)) as inst:
        inst.init()
        for key, p in table.items():
            name = f"{key}[{spec.n}]" if p.shape == "joint" else key
            lo = p.range.lo
            for v in (lo, math.nextafter(lo, -math.inf), math.nextafter(lo, math.inf), 2.0 * (p.default or 1.0)):
                accepted = inst.set([name], [v]) == OK
                assert accepted == p.range.contains(v), (name, v, inst.text())
            assert inst.set([name], [p.default]) == OK


def test_campaign_spec_takes_every_model_on_either_engine_native_by_default() -> None:
    from ntsmc.campaign.spec import parse_spec
    from ntsmc.errors import SpecError

    base = {"samples": 1, "seed": 1, "controller": [{"law": "st-ntsmc"}]}
    assert parse_spec({**base, "model": "arm"}).to_spec() == parse_spec(base).to_spec()  # the same campaign, hash
    for model, n in (("arm", 2), ("servo", 1), ("chain3", 3), ("chain5", 5)):
        camp = parse_spec({**base, "model": model})
        assert (camp.model, camp.engine, camp.n) == (model, "native", n)
        python = parse_spec({**base, "model": model, "engine": "python"})
        assert python.engine == "python" and python.spec_hash != camp.spec_hash  # the engine is part of the spec
    with pytest.raises(SpecError, match="engine must be one of native, python"):
        parse_spec({**base, "model": "servo", "engine": "fortran"})
    with pytest.raises(SpecError, match="model must be one of arm, servo"):
        parse_spec({**base, "model": "crane"})


# ------------------------------------------------------------------ the n-joint controller FMUs on these plants
class _Slave:
    """An FMU instance through fmpy, its variables set and read by base name: `q` is q[1]…q[n] in FMI 2.0
    (scalars) and the array q in FMI 3.0; `M0` is row-major either way."""

    def __init__(self, path: Path, tmp: Path, name: str, n: int | None = None) -> None:
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave
        from fmpy.fmi3 import FMU3Slave

        self.md = read_model_description(str(path))
        self.fmi3 = self.md.fmiVersion.startswith("3")
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.arrays = self.fmi3 and "n" in self.vr  # the controller with arrays
        cls = FMU3Slave if self.fmi3 else FMU2Slave
        token = self.md.instantiationToken if self.fmi3 else self.md.guid
        self.s = cls(
            guid=token,
            unzipDirectory=extract(str(path), str(tmp / name)),
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.s.instantiate()
        if self.arrays:
            self.s.enterConfigurationMode()
            self.s.setInt32([self.vr["n"]], [n])
            self.s.exitConfigurationMode()
        if self.fmi3:
            self.s.enterInitializationMode(startTime=0.0)
        else:
            self.s.setupExperiment(startTime=0.0)
            self.s.enterInitializationMode()

    def _vrs(self, name: str, count: int) -> list[int]:
        if self.arrays or count == 0:
            return [self.vr[name]]
        if name == "M0":
            n = math.isqrt(count)
            return [self.vr[f"M0[{i + 1},{j + 1}]"] for i in range(n) for j in range(n)]
        return [self.vr[f"{name}[{i + 1}]"] for i in range(count)]

    def set(self, name: str, values: list[float]) -> None:
        """A vector (or M0) by its base name."""
        (self.s.setFloat64 if self.fmi3 else self.s.setReal)(self._vrs(name, len(values)), list(values))

    def set_scalar(self, name: str, value: float) -> None:
        (self.s.setFloat64 if self.fmi3 else self.s.setReal)([self.vr[name]], [value])

    def get(self, name: str, count: int) -> list[float]:
        vrs = self._vrs(name, count)
        if self.fmi3:
            return list(self.s.getFloat64(vrs, nValues=count))
        return list(self.s.getReal(vrs))

    def set_bool(self, name: str, value: bool) -> None:
        self.s.setBoolean([self.vr[name]], [value])

    def free(self) -> None:
        self.s.terminate()
        self.s.freeInstance()


def _controller_fmu(n: int, fmi: int) -> Path:
    """The n-joint controller FMU of this build; skipped (with the reason) only where the tree builds none."""
    if "ntsmc_controller_n" not in (ROOT / "fmu_src" / "fmus.cmake").read_text():
        pytest.skip("this tree builds no n-joint controller FMU (fmu_src/fmus.cmake has none)")
    path = nfmu.fmu_dir() / (f"ntsmc_controller_n{n}_fmi2.fmu" if fmi == 2 else "ntsmc_controller_n_fmi3.fmu")
    assert path.is_file(), f"{path} is missing although fmu_src/fmus.cmake builds it"
    return path


@pytest.mark.parametrize("model", PLANT_FMUS)
@pytest.mark.parametrize("fmi", [2, 3])
def test_n_joint_controller_fmu_drives_each_plant_fmu_like_the_oracle(model: str, fmi: int, tmp_path: Path) -> None:
    """ST-NTSMC in the controller FMU with use_external_model fed by the plant FMU's M0, h0, through fmpy."""
    T = 2.5
    sc = model_scenario(model).with_(T=T)
    n = sc.n
    ctrl = _Slave(_controller_fmu(n, fmi), tmp_path, "ctrl", n)
    plant = _Slave(nfmu.fmu_dir() / f"ntsmc_{model}_fmi{fmi}.fmu", tmp_path, "plant")
    law = get_law("st-ntsmc")
    gains = {**law.defaults(), **get_model(model).default_gains(law)}
    try:
        ctrl.set_bool("use_external_model", True)
        for key in ("beta1", "beta2", "k1", "k2"):
            v = gains[key]
            ctrl.set(key, [float(v[0])] * n if len(v) != n else list(v))
        for key in ("offset", "amplitude", "phase"):
            ctrl.set(key, list(getattr(sc.reference, key)))
        ctrl.set_scalar("omega", sc.reference.omega)
        plant.set_scalar("h_max", sc.Ts)
        ctrl.s.exitInitializationMode()
        plant.s.exitInitializationMode()
        K = int(round(T / sc.Ts))
        q = np.empty((K + 1, n))
        for k in range(K + 1):
            t = k * sc.Ts
            y = {name: plant.get(name, c) for name, c in (("q", n), ("qdot", n), ("M0", n * n), ("h0", n))}
            for name, vals in y.items():
                ctrl.set(name, vals)
            tau = ctrl.get("tau", n)
            q[k] = y["q"]
            if k == K:
                break
            plant.set("tau", tau)
            ctrl.s.doStep(t, sc.Ts)
            plant.s.doStep(t, sc.Ts)
    finally:
        ctrl.free()
        plant.free()
    ref = run(sc, "st-ntsmc", engine="python")
    # the same law and nominal solve in C as in the oracle, the same plant: 1e-9 rad is the agreement asked
    # of the FMUs (measured: equal bit for bit), far below the tracking error bound below
    assert np.abs(q - ref.q).max() <= 1e-9
    late = ref.t >= 2.0
    assert np.abs(q[late] - np.array([sc.reference(t)[0] for t in ref.t[late]])).max() <= _tracking_bound(model)


@pytest.mark.parametrize("model", ["arm", "servo", "chain3", "chain1"])
def test_every_plant_answers_one_interface(model: str) -> None:
    """Every PlantKind's nominal model gives (M₀, h₀) with b⁻¹ = M₀ and f = −M₀⁻¹h₀ of (1); its true plant with
    the unmodelled terms switched off is that nominal model: q̈ = f + b τ."""
    spec = get_model(model)
    kind = plant_kind(spec)
    params = model_params(spec)
    assert isinstance(params, kind.params_type) and kind_of(params) is kind and model_of(params) == spec
    nominal = kind.nominal_model(params)
    assert isinstance(nominal, NominalModel) and nominal.n == spec.n
    rng = np.random.default_rng(SEED)
    q, qdot, tau = (rng.uniform(-1.0, 1.0, spec.n) for _ in range(3))
    M0, h0 = nominal.nominal(q, qdot)
    assert M0.shape == (spec.n, spec.n) and h0.shape == (spec.n,)
    np.testing.assert_array_equal(nominal.b_inv(q, qdot, 0.0), M0)  # the servo's J/N is its M₀ to the bit
    # M₀ f = −h₀ and M₀ b = I up to the rounding of one n×n solve (a few ulp of |M₀| |f|)
    np.testing.assert_allclose(M0 @ nominal.f(q, qdot, 0.0), -h0, rtol=1e-12, atol=1e-12 * float(np.abs(h0).max()))
    np.testing.assert_allclose(M0 @ nominal.b(q, qdot, 0.0), np.eye(spec.n), atol=1e-12)
    off = {key: False for key in ("friction", "disturbance") if key in kind.options}
    plant = kind.true_plant(params, **off)
    assert plant.n == spec.n
    exact = nominal.f(q, qdot, 0.0) + nominal.b(q, qdot, 0.0) @ tau
    # the true plant solves M q̈ = τ − h (Cramer or Cholesky) where the model forms f + b τ: rounding apart
    np.testing.assert_allclose(plant.accel(0.3, q, qdot, tau), exact, rtol=1e-10, atol=1e-10)


def test_the_arms_nominal_model_is_its_terms() -> None:
    """TwoLinkArm.nominal is (M₀, C₀ + G₀) of (48), bit for bit: what the arm's plant FMU outputs as M0, h0."""
    q, qdot = np.array([1.3, 0.3]), np.array([0.2, -0.4])
    M, C, G = arm_terms(ArmParams(), q, qdot)
    M0, h0 = TwoLinkArm().nominal(q, qdot)
    np.testing.assert_array_equal(M0, M)
    np.testing.assert_array_equal(h0, C + G)
    ext = ExternalModel(2)
    ext.set(M0, h0)
    np.testing.assert_array_equal(ext.f(q, qdot, 0.0), TwoLinkArm().f(q, qdot, 0.0))
    np.testing.assert_array_equal(ext.b(q, qdot, 0.0), TwoLinkArm().b(q, qdot, 0.0))


def test_a_plant_kind_refuses_a_switch_it_does_not_have() -> None:
    with pytest.raises(ValueError, match="disturbance is not a switch of the chain's unmodelled terms"):
        plant_kind("chain3").true_plant(ChainParams(), disturbance=True)
    with pytest.raises(ValueError, match="plant parameters must be one of ArmParams, ServoParams, ChainParams"):
        kind_of({"m1": 1.0})
