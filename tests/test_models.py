"""ntsmc.plants.arm: the arm (47)-(48) against Lagrangian mechanics, nominal f and b, validation."""

from __future__ import annotations

import numpy as np
import pytest

from ntsmc.plants import ArmParams, ArmPlant, DoubleIntegrator, TwoLinkArm, arm_terms

from conftest import SEED

FD = 1e-6  # central differences of O(1) functions with step 1e-6: error ≈ 1e-10 + 1e-16/1e-6
ROUND = 1e-12


def _kinetic(p: ArmParams, q: np.ndarray, qdot: np.ndarray) -> float:
    """T of two point masses at the link ends, from their Cartesian velocities (independent of (48))."""
    v1 = p.l1 * qdot[0] * np.array([-np.sin(q[0]), np.cos(q[0])])
    v2 = v1 + p.l2 * (qdot[0] + qdot[1]) * np.array([-np.sin(q[0] + q[1]), np.cos(q[0] + q[1])])
    return 0.5 * p.m1 * v1 @ v1 + 0.5 * p.m2 * v2 @ v2


def _potential(p: ArmParams, q: np.ndarray) -> float:
    return p.g * (p.m1 * p.l1 * np.sin(q[0]) + p.m2 * (p.l1 * np.sin(q[0]) + p.l2 * np.sin(q[0] + q[1])))


def _grad(fn, x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    return np.array([(fn(x + h * e) - fn(x - h * e)) / (2 * h) for e in np.eye(x.size)])


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(SEED)


def test_mass_matrix_from_kinetic_energy(rng: np.random.Generator) -> None:
    p = ArmParams(m1=1.3, m2=0.7, l1=0.9, l2=1.2)
    for _ in range(20):
        q, qdot = rng.uniform(-np.pi, np.pi, 2), rng.normal(size=2)
        M, _, _ = arm_terms(p, q, qdot)
        assert 0.5 * qdot @ M @ qdot == pytest.approx(_kinetic(p, q, qdot), rel=ROUND)
        assert np.all(np.linalg.eigvalsh(M) > 0)


def test_gravity_is_the_potential_gradient(rng: np.random.Generator) -> None:
    p = ArmParams(m1=1.3, m2=0.7, l1=0.9, l2=1.2)
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 2)
        _, _, G = arm_terms(p, q, np.zeros(2))
        np.testing.assert_allclose(G, _grad(lambda x: _potential(p, x), q), atol=FD)


def test_coriolis_from_christoffel_symbols(rng: np.random.Generator) -> None:
    """C(q, q̇)ᵢ = Σⱼₖ (∂Mᵢⱼ/∂qₖ − ½ ∂Mⱼₖ/∂qᵢ) q̇ⱼ q̇ₖ, the Euler-Lagrange form of (48)."""
    p = ArmParams()
    for _ in range(20):
        q, qdot = rng.uniform(-np.pi, np.pi, 2), rng.normal(size=2)
        dM = np.stack(
            [(arm_terms(p, q + 1e-6 * e, qdot)[0] - arm_terms(p, q - 1e-6 * e, qdot)[0]) / 2e-6 for e in np.eye(2)],
            axis=-1,
        )  # dM[i, j, k] = ∂M_ij/∂q_k
        C_el = np.einsum("ijk,j,k->i", dM, qdot, qdot) - 0.5 * np.einsum("jki,j,k->i", dM, qdot, qdot)
        np.testing.assert_allclose(arm_terms(p, q, qdot)[1], C_el, atol=FD)


def test_unforced_arm_conserves_energy() -> None:
    """Without τ, friction and disturbance, RK4 at 1e-4 s keeps T + P to ~1e-9 over 2 s."""
    p = ArmParams()
    plant = ArmPlant(p, friction=False, disturbance=False)
    q, qd, dt = np.array([1.3, 0.3]), np.array([0.5, -1.0]), 1e-4
    e0 = _kinetic(p, q, qd) + _potential(p, q)
    for _ in range(20000):
        f = lambda q_, v_: (v_, plant.accel(0.0, q_, v_, np.zeros(2)))  # noqa: E731
        a1 = f(q, qd)
        a2 = f(q + 0.5 * dt * a1[0], qd + 0.5 * dt * a1[1])  # noqa: E702
        a3 = f(q + 0.5 * dt * a2[0], qd + 0.5 * dt * a2[1])
        a4 = f(q + dt * a3[0], qd + dt * a3[1])  # noqa: E702
        q = q + dt / 6 * (a1[0] + 2 * a2[0] + 2 * a3[0] + a4[0])
        qd = qd + dt / 6 * (a1[1] + 2 * a2[1] + 2 * a3[1] + a4[1])
    assert _kinetic(p, q, qd) + _potential(p, q) == pytest.approx(e0, abs=1e-9)


def test_nominal_model_inverts_the_plant(rng: np.random.Generator) -> None:
    """With friction and disturbance off, plant q̈ = f + b τ of the nominal model of the same arm."""
    p = ArmParams(m2=1.5)
    arm, plant = TwoLinkArm(p), ArmPlant(p, friction=False, disturbance=False)
    for _ in range(20):
        q, qd, tau = rng.uniform(-3, 3, 2), rng.normal(size=2), rng.normal(size=2) * 10
        np.testing.assert_allclose(
            plant.accel(0.0, q, qd, tau), arm.f(q, qd, 0.0) + arm.b(q, qd, 0.0) @ tau, rtol=ROUND, atol=ROUND
        )
        np.testing.assert_allclose(arm.b_inv(q, qd, 0.0) @ arm.b(q, qd, 0.0), np.eye(2), atol=ROUND)


def test_payload_and_validation() -> None:
    assert ArmParams().with_payload(0.5).m2 == 1.5
    for kw, name in (({"m1": 0.0}, "m1"), ({"l2": -1.0}, "l2"), ({"g": float("inf")}, "g")):
        with pytest.raises(ValueError, match=name):
            ArmParams(**kw)
    with pytest.raises(ValueError, match="payload"):
        ArmParams().with_payload(-0.1)
    with pytest.raises(ValueError, match="gain"):
        DoubleIntegrator(2, gain=0.0)


def test_scaled_49_terms() -> None:
    """ArmPlant's (49): at the printed values exactly (49); A = 0 or scale 0 adds exactly nothing; τ_d enters
    linearly through M⁻¹ with amplitude A and frequency ω."""
    p, q, qd, tau = ArmParams(m2=1.5), np.array([0.4, -0.7]), np.array([0.3, 1.1]), np.array([2.0, -1.0])
    for t in (0.0, 0.7, 3.1):
        printed = ArmPlant(p, True, True).accel(t, q, qd, tau)
        assert np.array_equal(ArmPlant(p, True, True, 1.0, 0.2, 1.0).accel(t, q, qd, tau), printed)
        assert np.array_equal(
            ArmPlant(p, True, True, disturbance_amplitude=0.0).accel(t, q, qd, tau),
            ArmPlant(p, True, False).accel(t, q, qd, tau),
        )
        assert np.array_equal(
            ArmPlant(p, True, True, friction_scale=0.0).accel(t, q, qd, tau),
            ArmPlant(p, False, True).accel(t, q, qd, tau),
        )
        # (48) with m1 = 1, m2 = 1.5, l = 1: m11 = m2 + 2 m2 c2 + (m1 + m2), m12 = m2 + m2 c2, m22 = m2
        M = np.array([[1.5 + 2 * 1.5 * np.cos(q[1]) + 2.5, 1.5 + 1.5 * np.cos(q[1])], [1.5 + 1.5 * np.cos(q[1]), 1.5]])
        d = np.array([0.7 * np.sin(3.0 * t), 0.7 * np.cos(6.0 * t)])
        got = ArmPlant(p, False, True, disturbance_amplitude=0.7, disturbance_frequency=3.0).accel(t, q, qd, tau)
        np.testing.assert_allclose(
            got - ArmPlant(p, False, False).accel(t, q, qd, tau), np.linalg.solve(M, d), rtol=1e-12, atol=1e-14
        )  # a difference of two accelerations: a few ulps of them


@pytest.mark.parametrize(
    "kw,message",
    [
        ({"friction_scale": -1.0}, "friction_scale must be finite and >= 0"),
        (
            {"disturbance_amplitude": float("nan")},
            "disturbance_amplitude = nan is invalid: disturbance_amplitude must be finite and >= 0",
        ),
        (
            {"disturbance_frequency": 0.0},
            "disturbance_frequency = 0 is invalid: disturbance_frequency must be finite and > 0",
        ),
    ],
)
def test_scaled_49_terms_are_validated(kw: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        ArmPlant(ArmParams(), **kw)
