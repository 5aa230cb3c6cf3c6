"""ntsmc.laws: hand-derived values, the closed loops (24) and (32), the ε = 0 guard, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ntsmc.laws import CTSMC, NTSMC, STNTSMC, SurfaceParams, make_law, surface, surface_A
from ntsmc.plants import ArmParams, ArmPlant, DoubleIntegrator, TwoLinkArm, arm_terms, disturbance_49, friction_49

from conftest import SEED

EXACT = 1e-12  # hand-derived values involve a few roundings of O(1) numbers
FD_REL = 1e-6  # central differences with step 1e-5: truncation O(h²) ≈ 1e-10, roundoff ≈ 1e-11/h ≈ 1e-6
IDENTITY = 1e-9  # closed-loop identities: cancellation of terms up to ~1e3 in size


def p1(**kw: float) -> SurfaceParams:
    base = dict(beta1=2.0, beta2=3.0, alpha=0.5, lam=1.0, eps_guard=1e-9)
    base.update(kw)
    return SurfaceParams.build(1, **base)


class TestSurface:
    def test_scalar_point_by_hand(self) -> None:
        # ε = 1, ε̇ = 0, t = 0: s = 0 + 2·1 + 3·1·1 = 5; A = −λ r^(−α) ε = −1
        eps, deps = np.array([1.0]), np.array([0.0])
        assert surface(0.0, eps, deps, p1()) == pytest.approx([5.0], abs=EXACT)
        assert surface_A(0.0, eps, deps, p1()) == pytest.approx([-1.0], abs=EXACT)

    def test_vector_point_by_hand(self) -> None:
        # ε = (3, 4): r = 25, r^(−1/2) = 0.2; ε̇ = (1, 0), εᵀε̇ = 3, λ = 2, t = 0
        p = SurfaceParams.build(2, beta1=1.0, beta2=1.0, alpha=0.5, lam=2.0, eps_guard=1e-9)
        eps, deps = np.array([3.0, 4.0]), np.array([1.0, 0.0])
        assert surface(0.0, eps, deps, p) == pytest.approx([4.6, 4.8], abs=EXACT)
        # A = −2·0.2·ε − 2·0.5·(0.2/25)·3·ε + 0.2·ε̇
        assert surface_A(0.0, eps, deps, p) == pytest.approx([-1.072, -1.696], abs=EXACT)

    def test_decay_factor(self) -> None:
        p = p1()
        eps, deps = np.array([1.0]), np.array([0.0])
        # at t = ln 2 the terminal term is halved: s = 2 + 1.5
        assert surface(math.log(2.0), eps, deps, p) == pytest.approx([3.5], abs=EXACT)

    @pytest.mark.parametrize("alpha", [0.05, 0.3, 0.5, 0.7, 0.95])
    def test_A_is_the_time_derivative(self, alpha: float) -> None:
        """ṡ = ε̈ + β₁ε̇ + β₂A (23), against a central difference along ε(t) = ε₀ + ε̇₀t + ½ε̈t²."""
        rng = np.random.default_rng(SEED)
        p = SurfaceParams.build(
            3, beta1=rng.uniform(1, 5, 3), beta2=rng.uniform(1, 5, 3), alpha=alpha, lam=2.0, eps_guard=1e-9
        )
        for _ in range(20):
            e0, v0, a0 = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
            t0, h = rng.uniform(0, 2), 1e-5

            def s_at(
                dt: float, t0: float = t0, e0: np.ndarray = e0, v0: np.ndarray = v0, a0: np.ndarray = a0
            ) -> np.ndarray:
                return surface(t0 + dt, e0 + v0 * dt + 0.5 * a0 * dt**2, v0 + a0 * dt, p)

            fd = (s_at(h) - s_at(-h)) / (2 * h)
            analytic = a0 + p.beta1 * v0 + p.beta2 * surface_A(t0, e0, v0, p)
            np.testing.assert_allclose(analytic, fd, rtol=FD_REL, atol=FD_REL)


class TestGuard:
    """The guard r ← max(εᵀε, eps_guard²) of docs/equations.md keeps everything finite at ε = 0."""

    @pytest.mark.parametrize("alpha", [0.01, 0.3, 0.5, 0.99])
    def test_exact_zero_is_finite(self, alpha: float) -> None:
        p = SurfaceParams.build(2, 12.0, 10.0, alpha, 3.0, 1e-9)
        eps, deps = np.zeros(2), np.array([0.7, -0.2])
        s, A = surface(0.0, eps, deps, p), surface_A(0.0, eps, deps, p)
        assert np.all(np.isfinite(s)) and np.all(np.isfinite(A))
        np.testing.assert_array_equal(s, deps)  # the terminal term is exactly zero at ε = 0
        # inside the guard A = e^(−λt) r_g^(−α) (ε̇ − λε): the derivative of the frozen-r term
        np.testing.assert_allclose(A, 1e-18 ** (-alpha) * deps, rtol=EXACT)

    def test_continuous_at_guard_boundary(self) -> None:
        p = SurfaceParams.build(2, 12.0, 10.0, 0.3, 3.0, 1e-6)
        d = np.array([0.6, 0.8])
        inside = surface(0.0, d * (1e-6 * (1 - 1e-9)), np.zeros(2), p)
        outside = surface(0.0, d * (1e-6 * (1 + 1e-9)), np.zeros(2), p)
        np.testing.assert_allclose(inside, outside, rtol=1e-8)

    @pytest.mark.parametrize("name", ["st-ntsmc", "ntsmc-sign", "ntsmc-sat", "ntsmc-smooth", "c-tsmc"])
    def test_every_law_finite_at_zero_error(self, name: str) -> None:
        law = make_law(name, TwoLinkArm())
        q = np.array([1.0, 0.8])
        for qdot in (np.zeros(2), np.array([3.0, -2.0])):
            u, s = law.control(0.0, q, qdot, q.copy(), np.zeros(2), np.zeros(2), np.zeros(2))
            assert np.all(np.isfinite(u)) and np.all(np.isfinite(s))


class TestLawsByHand:
    """Scalar double integrator ẍ = 2u, point ε = 1, ε̇ = 0, t = 0 (s = 5, A = −1 as above), ẍd = 0.5."""

    model = DoubleIntegrator(1, gain=2.0)
    args = (0.0, np.array([1.0]), np.array([0.0]), np.array([0.0]), np.array([0.0]), np.array([0.5]))
    surf = dict(beta1=2.0, beta2=3.0, alpha=0.5, lam=1.0)

    def test_st_ntsmc(self) -> None:
        law = STNTSMC(self.model, k1=2.0, k2=1.0, **self.surf)
        u, s = law.control(*self.args, z=np.array([0.25]))
        # bracket = f − ẍd + β₁ε̇ + β₂A = −0.5 − 3; u = −(bracket + k₁√s − z)/b
        assert s == pytest.approx([5.0], abs=EXACT)
        assert u == pytest.approx([-(-3.5 + 2.0 * math.sqrt(5.0) - 0.25) / 2.0], abs=EXACT)
        assert law.z_update(0.1, s, np.array([0.25])) == pytest.approx([0.15], abs=EXACT)

    @pytest.mark.parametrize("switching,psi", [("sign", 1.0), ("sat", 0.5), ("smooth", 1.0 / 3.0)])
    def test_ntsmc(self, switching: str, psi: float) -> None:
        law = NTSMC(self.model, eta=4.0, switching=switching, boundary_layer=10.0, **self.surf)
        u, s = law.control(*self.args)
        assert u == pytest.approx([-(-3.5 + 4.0 * psi) / 2.0], abs=EXACT)
        assert law.z_update(0.1, s, np.array([0.25])) == pytest.approx([0.25], abs=0)

    def test_c_tsmc(self) -> None:
        law = CTSMC(DoubleIntegrator(1), beta=0.5, eta1=1.0, eta2=2.0, gamma=1.5, phi=0.5)
        # e = 1, ė = 4: sig(ė)^1.5 = 8, sig(ė)^0.5 = 2, s = 1 + 0.5·8 = 5
        u, s = law.control(0.0, np.array([1.0]), np.array([4.0]), np.zeros(1), np.zeros(1), np.array([0.5]))
        assert s == pytest.approx([5.0], abs=EXACT)
        assert u == pytest.approx([0.5 - 2.0 / 0.75 - 5.0 - 2.0 * math.sqrt(5.0)], abs=EXACT)

    def test_smooth_uses_the_euclidean_norm(self) -> None:
        law = NTSMC(DoubleIntegrator(2), eta=1.0, switching="smooth", boundary_layer=1.0)
        np.testing.assert_allclose(law.psi(np.array([3.0, 4.0])), [0.5, 2.0 / 3.0], rtol=EXACT)


def _random_arm_point(
    rng: np.random.Generator,
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    return (
        float(rng.uniform(0, 3)),
        rng.uniform(-np.pi, np.pi, 2),
        rng.uniform(-3, 3, 2),
        rng.uniform(-np.pi, np.pi, 2),
        rng.uniform(-3, 3, 2),
        rng.uniform(-3, 3, 2),
    )


class TestClosedLoops:
    """Substitute the law into the true arm (47) and compare ṡ with the claimed closed loops."""

    def _sdot_and_d(self, law, t, q, qd, xd, vd, ad, z):
        plant = ArmPlant(ArmParams(), friction=True, disturbance=True)
        u, s = law.control(t, q, qd, xd, vd, ad, z)
        qdd = plant.accel(t, q, qd, u)
        M, _, _ = arm_terms(ArmParams(), q, qd)
        d = np.linalg.solve(M, friction_49(q, qd) + disturbance_49(t))  # everything the nominal model lacks
        p = law.surface_params
        A = surface_A(t, q - xd, qd - vd, p)
        return qdd - ad + p.beta1 * (qd - vd) + p.beta2 * A, s, d

    def test_ntsmc_gives_24(self) -> None:
        rng = np.random.default_rng(SEED)
        law = NTSMC(TwoLinkArm(), eta=np.array([7.0, 9.0]))
        for _ in range(50):
            t, q, qd, xd, vd, ad = _random_arm_point(rng)
            sdot, s, d = self._sdot_and_d(law, t, q, qd, xd, vd, ad, None)
            np.testing.assert_allclose(sdot, -law.eta * np.sign(s) + d, atol=IDENTITY, rtol=IDENTITY)

    def test_st_ntsmc_gives_32(self) -> None:
        rng = np.random.default_rng(SEED + 1)
        law = STNTSMC(TwoLinkArm())
        for _ in range(50):
            t, q, qd, xd, vd, ad = _random_arm_point(rng)
            z = rng.normal(size=2)
            sdot, s, d = self._sdot_and_d(law, t, q, qd, xd, vd, ad, z)
            np.testing.assert_allclose(
                sdot, -law.k1 * np.sqrt(np.abs(s)) * np.sign(s) + z + d, atol=IDENTITY, rtol=IDENTITY
            )

    def test_c_tsmc_is_52_for_the_arm(self) -> None:
        """The generic form used by CTSMC equals the printed (52) when f, b come from the arm."""
        rng = np.random.default_rng(SEED + 2)
        law = CTSMC(TwoLinkArm())
        for _ in range(50):
            t, q, qd, xd, vd, ad = _random_arm_point(rng)
            u, s = law.control(t, q, qd, xd, vd, ad, None)
            M0, C0, G0 = arm_terms(ArmParams(), q, qd)
            de = qd - vd
            sig = lambda x, a: np.abs(x) ** a * np.sign(x)  # noqa: E731
            s52 = (q - xd) + 10.0 * sig(de, 1.5)
            tau52 = C0 + G0 + M0 @ ad - M0 @ (sig(de, 0.5) / (10.0 * 1.5)) - M0 @ (25.0 * s52 + 45.0 * sig(s52, 0.3))
            np.testing.assert_allclose(s, s52, atol=IDENTITY)
            np.testing.assert_allclose(u, tau52, atol=IDENTITY, rtol=IDENTITY)


class TestValidation:
    @pytest.mark.parametrize(
        "kwargs,name",
        [
            ({"alpha": 0.0}, "alpha"),
            ({"alpha": 1.0}, "alpha"),
            ({"alpha": float("nan")}, "alpha"),
            ({"lam": 0.0}, "lam"),
            ({"lam": -1.0}, "lam"),
            ({"beta1": 0.0}, "beta1"),
            ({"beta2": -2.0}, "beta2"),
            ({"k1": 0.0}, "k1"),
            ({"k2": -5.0}, "k2"),
            ({"beta1": [1.0, 2.0, 3.0]}, "beta1"),
            ({"eps_guard": 0.0}, "eps_guard"),
        ],
    )
    def test_st_ntsmc_rejects(self, kwargs: dict, name: str) -> None:
        with pytest.raises(ValueError, match=name):
            STNTSMC(TwoLinkArm(), **kwargs)

    @pytest.mark.parametrize(
        "kwargs,name",
        [
            ({"gamma": 1.0}, "gamma"),
            ({"gamma": 2.0}, "gamma"),
            ({"phi": 1.0}, "phi"),
            ({"phi": 0.0}, "phi"),
            ({"beta": 0.0}, "beta"),
            ({"eta1": -1.0}, "eta1"),
            ({"eta2": [1.0] * 3}, "eta2"),
        ],
    )
    def test_c_tsmc_rejects(self, kwargs: dict, name: str) -> None:
        with pytest.raises(ValueError, match=name):
            CTSMC(TwoLinkArm(), **kwargs)

    def test_ntsmc_rejects(self) -> None:
        with pytest.raises(ValueError, match="eta"):
            NTSMC(TwoLinkArm(), eta=0.0)
        with pytest.raises(ValueError, match="boundary_layer"):
            NTSMC(TwoLinkArm(), boundary_layer=0.0)
        with pytest.raises(ValueError, match="switching"):
            NTSMC(TwoLinkArm(), switching="tanh")

    def test_message_names_the_range(self) -> None:
        with pytest.raises(ValueError, match=r"alpha must be in \(0, 1\)"):
            STNTSMC(TwoLinkArm(), alpha=1.2)

    def test_make_law(self) -> None:
        assert make_law("ntsmc-sat", TwoLinkArm()).name == "ntsmc-sat"
        with pytest.raises(ValueError, match="law must be one of"):
            make_law("pid", TwoLinkArm())
        with pytest.raises(ValueError, match="k1"):
            make_law("c-tsmc", TwoLinkArm(), k1=3.0)

    def test_per_joint_gains(self) -> None:
        law = STNTSMC(TwoLinkArm(), beta1=[12.0, 8.0], k1=[9.0, 4.0])
        np.testing.assert_array_equal(law.surface_params.beta1, [12.0, 8.0])
        np.testing.assert_array_equal(law.k1, [9.0, 4.0])
