"""ntsmc.native (the C core of fmu_src/core): hand-derived values, the ε = 0 guard,
parameter validation, agreement with the independent Python laws at fuzzed
points, and the native closed loop against the Python simulator."""

from __future__ import annotations

import ctypes as ct
import math
import sys

import numpy as np
import pytest

from ntsmc import native
from ntsmc.errors import Diverged
from ntsmc.laws import LAW_NAMES, make_law, surface, surface_A
from ntsmc.plants import ArmParams, ArmPlant, TwoLinkArm, arm_terms
from ntsmc.references import SineReference
from ntsmc.registry import python_kwargs
from ntsmc.simulate import simulate

from conftest import SEED

EXACT = 1e-12  # hand-derived values: a few roundings of O(1)..O(1e3) numbers
# C vs Python at one point, relative to the largest summand of the law: both evaluate
# the same formula but numpy's BLAS (dot, matvec) fuses multiply-adds, so single
# operations differ by an ulp; 1e-12 leaves ~4 decades of room for cancellation.
POINTWISE_REL = 1e-12
# The project's equivalence tolerance for the closed loop (the FMUs and the native engine against the oracle).
LOOP_Q_TOL = 1e-9  # rad

SQRT6 = math.sqrt(6.0)

# A simple nominal model for the hand-derived law values: M0 = diag(2, 1),
# h0 = (1, -1), so f = -M0^-1 h0 = (-0.5, 1) and b^-1 = M0.
M0 = np.array([[2.0, 0.0], [0.0, 1.0]])
H0 = np.array([1.0, -1.0])
SURF = dict(beta1=2.0, beta2=3.0, alpha=0.25, **{"lambda": 1.0})


class TestSurfaceByHand:
    def test_unit_r(self) -> None:
        # ε = (0.6, 0.8): r = 1, so r^(−α) = 1 for every α; t = 0; ε̇ = (1, 2), εᵀε̇ = 2.2
        s, A = native.surface(SURF, 0.0, [0.6, 0.8], [1.0, 2.0])
        # s = ε̇ + 2ε + 3ε
        np.testing.assert_allclose(s, [4.0, 6.0], atol=EXACT)
        # A = −ε − 2·0.25·2.2·ε + ε̇
        np.testing.assert_allclose(A, [-0.26, 0.32], atol=EXACT)

    def test_decay_and_power(self) -> None:
        # ε = (2, 0): r = 4, α = 1/2: r^(−α) = 1/2, r^(−α−1) = 1/8; λ = 1, t = ln 2: e^(−λt) = 1/2
        p = dict(beta1=1.0, beta2=4.0, alpha=0.5, **{"lambda": 1.0})
        s, A = native.surface(p, math.log(2.0), [2.0, 0.0], [1.0, 3.0])
        # s = ε̇ + ε + 4·(1/2)(1/2)ε = (1 + 2 + 2, 3)
        np.testing.assert_allclose(s, [5.0, 3.0], atol=EXACT)
        # A = ½[−½ε − 2·½·⅛·2·ε + ½ε̇] = ½[(−1, 0) − (0.5, 0) + (0.5, 1.5)]
        np.testing.assert_allclose(A, [-0.5, 0.75], atol=EXACT)

    def test_per_joint_gains(self) -> None:
        p = dict(beta1=[1.0, 2.0], beta2=[3.0, 5.0], alpha=0.25, **{"lambda": 1.0})
        s, _ = native.surface(p, 0.0, [0.6, 0.8], [0.0, 0.0])
        np.testing.assert_allclose(s, [0.6 + 1.8, 1.6 + 4.0], atol=EXACT)


class TestGuard:
    def test_eps_zero_is_finite_with_default_guard(self) -> None:
        s, A = native.surface({}, 0.0, [0.0, 0.0], [0.3, -0.7])
        assert np.all(np.isfinite(s)) and np.all(np.isfinite(A))
        np.testing.assert_array_equal(s, [0.3, -0.7])  # ε = 0: only ε̇ remains
        # A = e^0 ε_g^(−2α) ε̇ with ε_g = 1e-9, α = 0.3
        np.testing.assert_allclose(A, 1e-18**-0.3 * np.array([0.3, -0.7]), rtol=EXACT)

    def test_below_guard_is_linear_term(self) -> None:
        # ε_g = 1e-3, α = 1/2: r_g^(−α) = 1e3 while ‖ε‖ < 1e-3; λ = 2, t = 0
        p = dict(beta1=1.0, beta2=1.0, alpha=0.5, eps_guard=1e-3, **{"lambda": 2.0})
        eps, deps = np.array([1e-4, -2e-4]), np.array([1.0, -2.0])
        s, A = native.surface(p, 0.0, eps, deps)
        np.testing.assert_allclose(s, deps + eps + 1e3 * eps, rtol=EXACT)
        np.testing.assert_allclose(A, 1e3 * (deps - 2.0 * eps), rtol=EXACT)

    def test_surface_continuous_across_guard(self) -> None:
        p = dict(beta1=1.0, beta2=1.0, alpha=0.5, eps_guard=1e-3, **{"lambda": 2.0})
        d = np.array([0.6, 0.8])
        inside, _ = native.surface(p, 0.0, d * (1e-3 * (1 - 1e-12)), [0.0, 0.0])
        outside, _ = native.surface(p, 0.0, d * (1e-3 * (1 + 1e-12)), [0.0, 0.0])
        np.testing.assert_allclose(inside, outside, rtol=1e-9)

    @pytest.mark.parametrize("law", LAW_NAMES)
    def test_every_law_finite_at_eps_zero(self, law: str) -> None:
        q = np.array([1.0, 0.5])
        u, s = native.control(law, {}, 0.0, q, [0.2, -0.1], q, [0.0, 0.0], [0.0, 0.0], M0, H0, [0.0, 0.0])
        assert np.all(np.isfinite(u)) and np.all(np.isfinite(s))
        # and exactly on the reference, ε = ε̇ = 0
        u, s = native.control(law, {}, 0.0, q, [0.0, 0.0], q, [0.0, 0.0], [0.0, 0.0], M0, H0, [0.0, 0.0])
        np.testing.assert_array_equal(s, [0.0, 0.0])
        # every term but f vanishes: u = −M0 f = h0 for (20)/(28), u = M0(0 − f) = h0 for (52)
        np.testing.assert_allclose(u, H0, atol=EXACT)


class TestLawsByHand:
    # Point: ε = (0.6, 0.8), ε̇ = (1, 2), t = 0 with SURF gains, so s = (4, 6) and
    # A = (−0.26, 0.32) (TestSurfaceByHand); q̈_d = (0.5, −1).
    # bracket = f − q̈_d + β₁ε̇ + β₂A = (−0.5 − 0.5 + 2 − 0.78, 1 + 1 + 4 + 0.96) = (0.22, 6.96)
    args = dict(t=0.0, q=[1.6, 1.8], qdot=[1.5, 2.5], qd=[1.0, 1.0], qd_dot=[0.5, 0.5], qd_ddot=[0.5, -1.0])

    def _u(self, law: str, params: dict, z: list[float] | None = None) -> tuple[np.ndarray, np.ndarray]:
        a = self.args
        return native.control(law, params, a["t"], a["q"], a["qdot"], a["qd"], a["qd_dot"], a["qd_ddot"], M0, H0, z)

    def test_st_ntsmc(self) -> None:
        # u = −M0[bracket + k₁|s|^½ sign(s) − z] with k₁ = 4, z = (0.5, −0.25)
        u, s = self._u("st-ntsmc", dict(SURF, k1=4.0, k2=1.0), [0.5, -0.25])
        np.testing.assert_allclose(s, [4.0, 6.0], atol=EXACT)
        np.testing.assert_allclose(u, [-2.0 * (0.22 + 8.0 - 0.5), -(6.96 + 4.0 * SQRT6 + 0.25)], atol=EXACT)

    def test_st_z_enters_with_minus_sign(self) -> None:
        # (32): ṡ = … + z needs u_STW = −b⁻¹(… − z): raising z by δ raises u by b⁻¹δ = M0 δ
        u0, _ = self._u("st-ntsmc", dict(SURF, k1=4.0, k2=1.0), [0.0, 0.0])
        u1, _ = self._u("st-ntsmc", dict(SURF, k1=4.0, k2=1.0), [1.0, 0.0])
        np.testing.assert_allclose(u1 - u0, M0 @ [1.0, 0.0], atol=EXACT)

    def test_ntsmc_sign(self) -> None:
        u, _ = self._u("ntsmc-sign", dict(SURF, eta=[5.0, 7.0]))
        np.testing.assert_allclose(u, [-2.0 * (0.22 + 5.0), -(6.96 + 7.0)], atol=EXACT)

    def test_ntsmc_sat(self) -> None:
        # s/φ = (0.4, 0.6) inside the layer φ = 10; with φ = 1 both saturate
        u, _ = self._u("ntsmc-sat", dict(SURF, eta=[5.0, 7.0], boundary_layer=10.0))
        np.testing.assert_allclose(u, [-2.0 * (0.22 + 2.0), -(6.96 + 4.2)], atol=EXACT)
        u, _ = self._u("ntsmc-sat", dict(SURF, eta=[5.0, 7.0], boundary_layer=1.0))
        np.testing.assert_allclose(u, [-2.0 * (0.22 + 5.0), -(6.96 + 7.0)], atol=EXACT)

    def test_ntsmc_smooth(self) -> None:
        # ψ = s/(‖s‖₂ + φ), ‖s‖ = √52, φ = 2
        u, _ = self._u("ntsmc-smooth", dict(SURF, eta=[5.0, 7.0], boundary_layer=2.0))
        d = math.sqrt(52.0) + 2.0
        np.testing.assert_allclose(u, [-2.0 * (0.22 + 5.0 * 4.0 / d), -(6.96 + 7.0 * 6.0 / d)], atol=EXACT)

    def test_c_tsmc(self) -> None:
        # e = (0.5, −1), ė = (4, −1); β = (1, 2), γ = 1.5, φ = 0.5, η₁ = 1, η₂ = 2
        # sig(ė)^1.5 = (8, −1): s = (0.5 + 8, −1 − 2) = (8.5, −3)
        # sig(ė)^0.5/(βγ) = (2/1.5, −1/3); sig(s)^0.5 = (√8.5, −√3)
        # v = q̈_d − … − η₁s − η₂ sig(s)^φ; u = M0(v − f), f = (−0.5, 1)
        p = dict(beta=[1.0, 2.0], gamma=1.5, phi=0.5, eta1=1.0, eta2=2.0)
        u, s = native.control("c-tsmc", p, 0.0, [1.5, 0.0], [4.5, -1.0], [1.0, 1.0], [0.5, 0.0], [0.5, -1.0], M0, H0)
        np.testing.assert_allclose(s, [8.5, -3.0], atol=EXACT)
        v0 = 0.5 - 2.0 / 1.5 - 8.5 - 2.0 * math.sqrt(8.5)
        v1 = -1.0 + 1.0 / 3.0 + 3.0 + 2.0 * math.sqrt(3.0)
        np.testing.assert_allclose(u, [2.0 * (v0 + 0.5), v1 - 1.0], atol=EXACT)

    def test_c_tsmc_saturated(self) -> None:
        # the point of test_c_tsmc gives u = (2 (v0 + 0.5), v1 − 1) ≈ (−29.3, 4.8); tau_max = 1 clamps both (S1)
        p = dict(beta=[1.0, 2.0], gamma=1.5, phi=0.5, eta1=1.0, eta2=2.0, tau_max=1.0)
        u, s, _ = native.control_step(
            "c-tsmc", p, 1e-3, 0.0, [1.5, 0.0], [4.5, -1.0], [1.0, 1.0], [0.5, 0.0], [0.5, -1.0], M0, H0
        )
        np.testing.assert_allclose(s, [8.5, -3.0], atol=EXACT)
        np.testing.assert_array_equal(u, [-1.0, 1.0])

    def test_integral_update(self) -> None:
        p = dict(SURF, k1=4.0, k2=5.0)
        z = native.integral_update("st-ntsmc", p, 1e-3, [2.0, 0.0], [0.1, 0.2])
        np.testing.assert_allclose(z, [0.1 - 5e-3, 0.2], atol=EXACT)  # sign(0) = 0
        z = native.integral_update("ntsmc-sign", {}, 1e-3, [2.0, -1.0], [0.1, 0.2])
        np.testing.assert_array_equal(z, [0.1, 0.2])

    def test_singular_m0_refused(self) -> None:
        with pytest.raises(ValueError, match=r"singular or not positive definite \(Cholesky pivot 2"):
            native.control("st-ntsmc", {}, 0.0, [1, 1], [0, 0], [1, 1], [0, 0], [0, 0], [[1, 2], [2, 4]], H0)


class TestLawsAtTheEdges:
    """Each law's compiled copy (n = 2, and any n at n = 3) exactly on the reference and with a refused M0."""

    # n = 3: M0 = diag(2, 1, 4), h0 = (1, −1, 2), q̈_d = (0.25, −0.5, 0.5); on the reference s = 0 and every
    # term but f and q̈_d vanishes, so u = −M0 (f − q̈_d) = h0 + M0 q̈_d = (1.5, −1.5, 4) for (20)/(28) and (52)
    M3 = np.diag([2.0, 1.0, 4.0])
    H3 = np.array([1.0, -1.0, 2.0])
    QDD3 = np.array([0.25, -0.5, 0.5])

    @pytest.mark.parametrize("law", LAW_NAMES)
    def test_every_law_on_the_reference_at_three_joints(self, law: str) -> None:
        p = native.law_params(law, n=3)
        q = np.array([1.0, 0.5, -0.25])
        u, s = native.control(law, p, 0.0, q, [0.0] * 3, q, [0.0] * 3, self.QDD3, self.M3, self.H3, [0.0] * 3)
        np.testing.assert_array_equal(s, [0.0] * 3)
        np.testing.assert_array_equal(u, [1.5, -1.5, 4.0])  # exact: every product and sum is of binary fractions

    def test_the_surface_below_the_guard_at_three_joints(self) -> None:
        # ‖ε‖² = 1e-20 < eps_guard² = 1e-18: r is frozen at 1e-18, so at t = 0, ε̇ = 0 (3) and (21) are linear in
        # ε: s = (β1 + β2 r^-α) ε, A = −λ r^-α ε, with r^-α = (1e-18)^-0.25 (SURF gains)
        p = native.law_params("st-ntsmc", SURF, n=3)
        eps = np.array([1e-10, 0.0, 0.0])
        ra = 1e-18**-0.25
        s, A = native.surface(p, 0.0, eps, np.zeros(3))
        np.testing.assert_allclose(s, [(2.0 + 3.0 * ra) * 1e-10, 0.0, 0.0], rtol=EXACT, atol=0.0)
        np.testing.assert_allclose(A, [-1.0 * ra * 1e-10, 0.0, 0.0], rtol=EXACT, atol=0.0)
        s, A = native.surface(p, 0.0, np.zeros(3), np.zeros(3))  # on the reference: both 0
        np.testing.assert_array_equal(np.concatenate([s, A]), np.zeros(6))

    def test_the_explicit_st_step_on_the_reference_keeps_z(self) -> None:
        # s = 0 exactly, so (30) by forward Euler gives z⁺ = z − Ts k2 sign(0) = z; the state's other entries
        # (δ̂, ŝ) pass through and the primed flag is set
        q = np.array([1.0, 0.5])
        state = np.array([0.5, -0.25, 0.125, 0.0625, 1.5, -1.5, 0.0])
        u, s, nxt = native.control_step(
            "st-ntsmc", {}, 1e-3, 0.0, q, [0.0, 0.0], q, [0.0, 0.0], [0.0, 0.0], M0, H0, state
        )
        np.testing.assert_array_equal(s, [0.0, 0.0])
        np.testing.assert_array_equal(nxt, [*state[:6], 1.0])
        # u = −M0 [f + sw] with sw = k1·0 − z: −M0 (f − z) = h0 + M0 z = (1 + 1, −1 − 0.25)
        np.testing.assert_array_equal(u, [2.0, -1.25])

    @pytest.mark.parametrize("n", [2, 3])
    @pytest.mark.parametrize("law", LAW_NAMES)
    def test_a_refused_m0_gives_no_torque_and_still_the_surface(self, law: str, n: int) -> None:
        # M0 = 0 fails its first Cholesky pivot: ntsmc_control returns -1, u = 0, and s is the surface at the point:
        # ε = (0.6, 0.8, 0), ε̇ = (1, 2, 0), t = 0: (3) with SURF gives s = (4, 6, 0) (TestSurfaceByHand);
        # (52) with the defaults β = 10, γ = 1.5: s = ε + β sig(ε̇)^1.5 = (0.6 + 10, 0.8 + 10·2^1.5, 0)
        # and on the reference, ε = ε̇ = 0, s = 0 (below the guard for (3))
        p = native.law_params(law, SURF if law != "c-tsmc" else {}, n=n)
        e, de = np.array([0.6, 0.8, 0.0])[:n], np.array([1.0, 2.0, 0.0])[:n]
        want = [4.0, 6.0, 0.0] if law != "c-tsmc" else [10.6, 0.8 + 10.0 * 2.0**1.5, 0.0]
        lib, zero = native._lib(), np.zeros(n)
        for eps, deps, s_want in ((e, de, want[:n]), (zero, zero, [0.0] * n)):
            u, s = np.full(n, np.nan), np.full(n, np.nan)
            args = [np.ascontiguousarray(a, dtype=np.float64) for a in (eps, deps, zero, zero, zero)]
            M, h, z = np.zeros(n * n), np.ones(n), np.zeros(n)
            rc = lib.ntsmc_control(ct.byref(p), 0.0, *(native._ptr(a) for a in args + [M, h, z, u, s]))
            assert rc == -1
            np.testing.assert_array_equal(u, np.zeros(n))
            np.testing.assert_allclose(s, s_want, rtol=EXACT, atol=EXACT)

    @pytest.mark.parametrize("n", [0, 9])
    def test_the_nominal_check_refuses_a_joint_count_out_of_range(self, n: int) -> None:
        buf = ct.create_string_buffer(256)
        M = np.eye(2).reshape(4)
        assert native._lib().ntsmc_nominal_check(n, native._ptr(M), buf, 256) == -1
        assert buf.value.decode() == f"n = {n} is invalid: the joint count n must be an integer in 1..8"
        assert native._lib().ntsmc_nominal_check(n, native._ptr(M), None, 0) == -1

    def test_the_nominal_check_refuses_without_a_message_buffer(self) -> None:
        M = np.zeros(4)  # not positive definite
        assert native._lib().ntsmc_nominal_check(2, native._ptr(M), None, 0) == -1
        assert native._lib().ntsmc_nominal_check(2, native._ptr(np.eye(2).reshape(4)), None, 0) == 0

    def test_the_core_reference_default_is_50(self) -> None:
        # (50): q1d = 1 + 0.2 sin(0.5πt), q2d = 1 − 0.2 cos(0.5πt) = 1 + 0.2 sin(0.5πt − π/2); joints 3.. as joint 1
        lib = native._lib()
        lib.ntsmc_reference_default.restype = None
        lib.ntsmc_reference_default.argtypes = [ct.POINTER(native.ReferenceC)]
        r = native.ReferenceC()
        lib.ntsmc_reference_default(ct.byref(r))
        assert r.n == 2 and r.omega == 0.5 * math.pi
        assert list(r.offset) == [1.0] * native.NMAX and list(r.amplitude) == [0.2] * native.NMAX
        assert list(r.phase) == [0.0, -0.5 * math.pi] + [0.0] * (native.NMAX - 2)

    @pytest.mark.parametrize("law, gains", [("ntsmc-sign", {"eta": 1e150}), ("st-ntsmc", {"k1": 1e150})])
    def test_a_diverging_arm_loop_keeps_the_rows_before_the_refused_m0(self, law: str, gains: dict) -> None:
        # a switching gain of 1e150 drives the arm out of the finite numbers within one Ts = 0.1 s step, so at
        # t_1 the nominal M0 of (48) is no longer finite: the loop stops there with row 0 only, the law's own
        # value at t_0 (ntsmc_control at the nominal arm's M0, h0 of q0)
        ref, q0, qdot0, Ts = SineReference(), np.array([1.3, 0.3]), np.zeros(2), 0.1
        with np.errstate(all="ignore"), pytest.raises(Diverged) as info:
            native.closed_loop(law, gains, ArmParams(), ArmParams(), ref, q0, qdot0, Ts, 1, 40)
        assert info.value.t == Ts and "M0 could no longer be inverted" in str(info.value)
        part = info.value.result
        assert part is not None
        M, C, G = native.arm_terms(ArmParams(), q0, qdot0)
        qd, qd_dot, qd_ddot = native.reference_eval(ref, 0.0)
        u0, s0 = native.control(law, gains, 0.0, q0, qdot0, qd, qd_dot, qd_ddot, M, C + G, [0.0, 0.0])
        np.testing.assert_array_equal(part.t, [0.0])
        np.testing.assert_array_equal(part.q, [q0])
        np.testing.assert_array_equal(part.tau, [u0])  # the same compiled law, the same bits
        np.testing.assert_array_equal(part.s, [s0])


class _MemoC(ct.Structure):
    """ntsmc_rk4_memo of ntsmc_core.h."""

    _fields_ = [
        ("valid", ct.c_int),
        ("t", ct.c_double),
        ("amplitude", ct.c_double),
        ("frequency", ct.c_double),
        ("d", ct.c_double * 2),
    ]


class TestArmRK4:
    """ntsmc_arm_rk4 and ntsmc_arm_rk4_memo, the plant step the closed loop and the plant FMU take."""

    @pytest.mark.parametrize("n_sub", [1, 3])
    @pytest.mark.parametrize("friction, disturbance", [(True, True), (True, False), (False, True), (False, False)])
    def test_the_rk4_step_is_the_closed_loops_plant_step(self, friction: bool, disturbance: bool, n_sub: int) -> None:
        # row k+1 of the loop is ntsmc_arm_rk4 from row k with u_k held: the loop's reuse of the trigonometry and
        # of tau_d changes no bit
        Ts, arm = 1e-3, ArmParams()
        out = native.closed_loop(
            "st-ntsmc", {}, arm, arm, SineReference(), [1.3, 0.3], [0.0, 0.0], Ts, n_sub, 4,
            friction=friction, disturbance=disturbance,
        )  # fmt: skip
        a, e = native.arm_params(arm), native.terms49(friction, disturbance)
        for k in range(4):
            x = np.concatenate([out["q"][k], out["qdot"][k]])
            tau = np.ascontiguousarray(out["u"][k])
            native._lib().ntsmc_arm_rk4(ct.byref(a), ct.byref(e), k * Ts, Ts, n_sub, native._ptr(tau), native._ptr(x))
            np.testing.assert_array_equal(x, np.concatenate([out["q"][k + 1], out["qdot"][k + 1]]))

    @pytest.mark.parametrize("friction, disturbance", [(True, True), (False, True), (True, False)])
    def test_the_memo_changes_no_bit_and_misses_on_a_new_time_amplitude_or_frequency(
        self, friction: bool, disturbance: bool
    ) -> None:
        # one memo across the calls against a fresh step each: equal bits whether the memo hits (t = (k+1) H after
        # a step ending there, same terms) or misses (a changed amplitude, frequency or time). H = 2^-13 s: every
        # stage time is exact, so a step's last stage time is the next step's t and only the terms decide
        lib, a, H = native._lib(), native.arm_params(ArmParams()), 2.0**-13
        fn = lib.ntsmc_arm_rk4_memo
        fn.restype = None
        fn.argtypes = [*lib.ntsmc_arm_rk4.argtypes, ct.POINTER(_MemoC)]
        memo = _MemoC()
        memo.valid = 0
        x_memo, x_fresh = np.array([1.3, 0.3, 0.0, 0.0]), np.array([1.3, 0.3, 0.0, 0.0])
        tau = np.array([1.0, -2.0])
        steps = [(0, 0.2, 1.0), (1, 0.2, 1.0), (2, 0.3, 1.0), (3, 0.3, 2.0), (7, 0.3, 2.0), (8, 0.3, 2.0)]
        for k, amplitude, frequency in steps:
            e = native.terms49(friction, disturbance, 1.0, amplitude, frequency)
            fn(ct.byref(a), ct.byref(e), k * H, H, 2, native._ptr(tau), native._ptr(x_memo), ct.byref(memo))
            lib.ntsmc_arm_rk4(ct.byref(a), ct.byref(e), k * H, H, 2, native._ptr(tau), native._ptr(x_fresh))
            np.testing.assert_array_equal(x_memo, x_fresh)
            # the key: the last stage time of the last substep, te = (t + 1·h) + h with h = H/2, as the C sums it
            te = (k * H + 1 * (H / 2)) + H / 2
            if disturbance:  # the memo holds tau_d only where (49) has it
                assert (memo.valid, memo.t, memo.amplitude, memo.frequency) == (1, te, amplitude, frequency)


# ntsmc_arm_rk4's guard (ntsmc_core.c, arm_const_guarded): an arm whose M is singular to working precision at
# q2 = 0, K = 1 + (m2 / m1) (1 + l2 / l1)^2 ~ 3.5e15 > 2.2e14, where det M as formed (5.4e-20) has lost more than
# half of the real det (1.2e-19) to rounding; the other side (every arm of the EVA box accepted) is
# tests/test_eva.py's
SINGULAR_ARM = ArmParams(m1=3e-16, m2=1.0, l1=1.0, l2=0.02)
# l^4 = DBL_MAX / 4.9 with unit masses: m11 m22 = l^4 (3 + 2 cos q2) overflows where cos q2 > 0.95, q2 < 0.3176 rad.
# From q2 = 0.3236 at q2' = -0.4 rad/s over h = 0.02 s the stages sit at 0.3236, 0.3196 (twice) and 0.3156 rad (the
# accelerations are ~ g / l, nothing): only the fourth stage's det overflows; over h = 0.01 s it sits at 0.3196
OVERFLOW_ARM = ArmParams(m1=1.0, m2=1.0, l1=(sys.float_info.max / 4.9) ** 0.25, l2=(sys.float_info.max / 4.9) ** 0.25)
OVERFLOW_START = [0.5, 0.3235604292915224, 0.0, -0.4]


class TestArmRK4Guard:
    """ntsmc_arm_rk4 (the delay predictor's step) refuses, x untouched, where ntsmc_arm_rk4_memo (the plant's,
    unguarded) takes a det M with no correct digit or gives NaN, and is the memo's step bit for bit otherwise."""

    @staticmethod
    def _steps(arm: ArmParams, x0: list[float], h: float) -> tuple[int, np.ndarray, np.ndarray]:
        lib, a, e = native._lib(), native.arm_params(arm), native.terms49(False, False)
        tau = np.array([0.5, -0.25])
        x, x_memo = np.array(x0), np.array(x0)
        status = lib.ntsmc_arm_rk4(ct.byref(a), ct.byref(e), 0.0, h, 1, native._ptr(tau), native._ptr(x))
        fn = lib.ntsmc_arm_rk4_memo
        fn.restype = None
        fn.argtypes = [*lib.ntsmc_arm_rk4.argtypes, ct.POINTER(_MemoC)]
        memo = _MemoC()
        memo.valid = 0
        fn(ct.byref(a), ct.byref(e), 0.0, h, 1, native._ptr(tau), native._ptr(x_memo), ct.byref(memo))
        return status, x, x_memo

    @pytest.mark.parametrize(
        "arm, x0, h, memo_finite",
        [
            (SINGULAR_ARM, [0.5, 0.0, 0.0, 0.0], 1e-4, True),  # at the first stage (q2 = 0)
            (SINGULAR_ARM, [0.5, -0.5, 0.0, 2.0], 0.5, True),  # at the second: q2 + h/2 qdot2 = 0 exactly
            (ArmParams(m1=1e-80, m2=1e-80, l1=1e-80, l2=1e-80), [0.5, 0.3, 0.0, 0.0], 1e-4, False),  # 0 >= floor 0
            (ArmParams(l1=1e150, l2=1e5), [0.5, math.pi / 2, 0.0, 0.0], 1e-4, False),  # det = floor = +inf
            (OVERFLOW_ARM, OVERFLOW_START, 0.02, False),  # at the fourth stage alone
        ],
        ids=["singular-stage-1", "singular-stage-2", "floor-underflows", "det-overflows", "det-overflows-stage-4"],
    )
    def test_a_singular_arm_is_refused_and_x_left_as_it_was(
        self, arm: ArmParams, x0: list[float], h: float, memo_finite: bool
    ) -> None:
        status, x, x_memo = self._steps(arm, x0, h)
        assert status == -1 and list(x) == x0
        assert bool(np.all(np.isfinite(x_memo))) == memo_finite  # a det ntsmc_la_solve2 refuses gives NaN

    def test_the_start_refused_at_the_fourth_stage_is_accepted_over_a_shorter_step(self) -> None:
        status, x, x_memo = self._steps(OVERFLOW_ARM, OVERFLOW_START, 0.01)
        assert status == 0 and list(x) == list(x_memo) and list(x) != OVERFLOW_START

    @pytest.mark.parametrize("arm", [ArmParams(), ArmParams(m1=0.1, m2=10.0, l1=0.1, l2=10.0)], ids=["default", "k"])
    def test_an_arm_of_the_box_is_the_unguarded_step_to_the_bit(self, arm: ArmParams) -> None:
        status, x, x_memo = self._steps(arm, [0.5, 0.0, 1.0, -2.0], 1e-2)
        assert status == 0 and list(x) == list(x_memo)


class TestArmByHand:
    # q = (0, π/2), q̇ = (1, 0), m = l = 1: c1 = 1, c2 = 0, s2 = 1, c12 = cos(π/2) ≈ 0
    # M = [[3, 1], [1, 1]] (det 2), C = (0, 1), G = (2g, 0)
    q, qd = np.array([0.0, math.pi / 2]), np.array([1.0, 0.0])
    g = 9.81

    def test_terms(self) -> None:
        M, C, G = native.arm_terms(ArmParams(), self.q, self.qd)
        np.testing.assert_allclose(M, [[3.0, 1.0], [1.0, 1.0]], atol=EXACT)
        np.testing.assert_allclose(C, [0.0, 1.0], atol=EXACT)
        np.testing.assert_allclose(G, [2.0 * self.g, 0.0], atol=EXACT)

    def test_accel(self) -> None:
        tau = np.array([2.0 * self.g, 1.0])  # cancels C + G
        np.testing.assert_allclose(
            native.arm_accel(ArmParams(), False, False, 0.0, self.q, self.qd, tau), [0, 0], atol=EXACT
        )
        # F = (q̇₁ + 2 sin q₁, 0.5 sin q₂) = (1, 0.5): q̈ = M⁻¹(1, 0.5) = (0.25, 0.25)
        np.testing.assert_allclose(
            native.arm_accel(ArmParams(), True, False, 0.0, self.q, self.qd, tau), [0.25, 0.25], atol=EXACT
        )
        # + τ_d(0) = (0, 0.2): q̈ = M⁻¹(1, 0.7) = (0.15, 0.55)
        np.testing.assert_allclose(
            native.arm_accel(ArmParams(), True, True, 0.0, self.q, self.qd, tau), [0.15, 0.55], atol=EXACT
        )

    def test_reference_50(self) -> None:
        # t = 1: q1d = 1 + 0.2 sin(π/2) = 1.2, q2d = 1 − 0.2 cos(π/2) = 1
        qd, vd, ad = native.reference_eval(SineReference(), 1.0)
        w = 0.5 * math.pi
        np.testing.assert_allclose(qd, [1.2, 1.0], atol=EXACT)
        np.testing.assert_allclose(vd, [0.0, 0.2 * w], atol=EXACT)
        np.testing.assert_allclose(ad, [-0.2 * w * w, 0.0], atol=EXACT)


class TestValidation:
    @pytest.mark.parametrize(
        "law, key, value, text",
        [
            ("st-ntsmc", "alpha", 1.0, "alpha = 1 is invalid: alpha must be in (0, 1)"),
            ("st-ntsmc", "alpha", 0.0, "alpha must be in (0, 1)"),
            ("st-ntsmc", "lambda", 0.0, "lambda must be finite and > 0"),
            ("st-ntsmc", "beta1", [1.0, -1.0], "beta1[2] = -1 is invalid: beta1 must be finite and > 0"),
            ("st-ntsmc", "beta2", 0.0, "beta2 = 0 is invalid"),
            ("st-ntsmc", "k1", [9.0, 0.0], "k1[2] = 0 is invalid: k1 must be finite and > 0"),
            ("st-ntsmc", "k1", True, "k1 must be a number"),
            ("st-ntsmc", "alpha", [0.3, 0.3], "alpha must be a number"),
            ("st-ntsmc", "k1", -9.0, "k1 = -9 is invalid"),
            ("st-ntsmc", "k2", 0.0, "k2"),
            ("st-ntsmc", "eps_guard", 0.0, "eps_guard must be finite and > 0"),
            ("st-ntsmc", "alpha", float("nan"), "alpha = nan is invalid"),
            ("st-ntsmc", "lambda", float("inf"), "lambda = inf is invalid"),
            ("ntsmc-sign", "eta", [15.0, 0.0], "eta[2]"),
            ("ntsmc-sat", "boundary_layer", -0.05, "boundary_layer must be finite and > 0"),
            ("c-tsmc", "gamma", 2.0, "gamma must be in (1, 2)"),
            ("c-tsmc", "gamma", 1.0, "gamma must be in (1, 2)"),
            ("c-tsmc", "phi", 1.0, "phi must be in (0, 1)"),
            ("c-tsmc", "beta", 0.0, "beta = 0 is invalid"),
            ("c-tsmc", "eta1", -1.0, "eta1 = -1 is invalid"),
            ("c-tsmc", "eta2", [45.0, float("nan")], "eta2[2] = nan"),
        ],
    )
    def test_message_names_parameter_and_range(self, law: str, key: str, value: object, text: str) -> None:
        with pytest.raises(ValueError) as info:
            native.law_params(law, {key: value})
        assert text in str(info.value)

    def test_defaults_are_table_1(self) -> None:
        p = native.law_params("st-ntsmc")
        assert (list(p.beta1)[: p.n], list(p.beta2)[: p.n], list(p.k1)[: p.n], list(p.k2)[: p.n], p.alpha) == (
            [12.0] * 2,
            [10.0] * 2,
            [9.0] * 2,
            [5.0] * 2,
            0.3,
        )
        assert getattr(p, "lambda") == 3.0 and p.eps_guard == 1e-9
        assert (list(p.eta)[: p.n], p.boundary_layer) == ([15.0] * 2, 0.05)
        assert (list(p.beta)[: p.n], list(p.eta1)[: p.n], list(p.eta2)[: p.n], p.gamma, p.phi) == (
            [10.0] * 2,
            [25.0] * 2,
            [45.0] * 2,
            1.5,
            0.3,
        )

    def test_law_id_out_of_range(self) -> None:
        p = native.law_params("st-ntsmc")
        p.law = 5
        with pytest.raises(ValueError, match=r"law = 5 is invalid: law must be an integer in 0\.\.4"):
            native.check_params(p)

    def test_unknown_key_and_law(self) -> None:
        with pytest.raises(ValueError, match="k1 is not a gain of c-tsmc"):
            native.law_params("c-tsmc", {"k1": 9.0})
        with pytest.raises(ValueError, match="law must be one of"):
            native.law_params("pid", {})

    def test_k1_k2_are_per_joint_in_the_c_core(self) -> None:
        p = native.law_params("st-ntsmc", {"k1": [7.0, 8.0], "k2": 3.0})
        assert (list(p.k1)[: p.n], list(p.k2)[: p.n]) == ([7.0, 8.0], [3.0, 3.0])

    def test_the_c_check_refuses_what_the_registry_refuses(self) -> None:
        p = native.law_params("st-ntsmc")
        p.k2[1] = -1.0  # past the registry: the C core's own check
        with pytest.raises(ValueError, match=r"k2\[2\] = -1 is invalid: k2 must be finite and > 0"):
            native.check_params(p)

    @pytest.mark.parametrize(
        "field, value, text",
        [
            ("m1", 0.0, "m1 = 0 is invalid: m1 must be finite and > 0"),
            ("l2", -1.0, "l2"),
            ("g", -9.81, "g = -9.81 is invalid: g must be finite and >= 0"),
            ("m2", float("nan"), "m2 = nan"),
        ],
    )
    def test_arm_params_check(self, field: str, value: float, text: str) -> None:
        a = native.ArmParamsC(1.0, 1.0, 1.0, 1.0, 9.81)
        setattr(a, field, value)
        buf = ct.create_string_buffer(256)
        assert native._lib().ntsmc_arm_params_check(ct.byref(a), buf, 256) == -1
        assert text in buf.value.decode()

    def test_message_truncated_safely(self) -> None:
        p = native.law_params("st-ntsmc")
        p.alpha = 2.0
        buf = ct.create_string_buffer(b"x" * 8, 8)
        assert native._lib().ntsmc_law_params_check(ct.byref(p), buf, 8) == -1
        assert buf.raw[7:8] == b"\0" and buf.value == b"alpha ="

    def test_loop_config(self) -> None:
        base = dict(
            law="st-ntsmc",
            params={},
            plant=ArmParams(),
            nominal=ArmParams(),
            friction=True,
            disturbance=True,
            reference=SineReference(),
            q0=[1.3, 0.3],
            qdot0=[0, 0],
            Ts=1e-4,
            n_sub=1,
            n_steps=10,
        )
        with pytest.raises(ValueError, match="Ts = 0 is invalid: Ts must be finite and > 0"):
            native.closed_loop(**{**base, "Ts": 0.0})
        with pytest.raises(ValueError, match="n_sub must be an integer >= 1"):
            native.closed_loop(**{**base, "n_sub": 0})
        with pytest.raises(ValueError, match="q0"):
            native.closed_loop(**{**base, "q0": [float("nan"), 0.0]})
        with pytest.raises(ValueError, match="alpha must be in"):
            native.closed_loop(**{**base, "params": {"alpha": 1.5}})


def _random_gains(rng: np.random.Generator, law: str) -> dict[str, object]:
    if law == "c-tsmc":
        return dict(
            beta=rng.uniform(0.5, 20, 2),
            eta1=rng.uniform(1, 50, 2),
            eta2=rng.uniform(1, 80, 2),
            gamma=rng.uniform(1.05, 1.95),
            phi=rng.uniform(0.05, 0.95),
        )
    g: dict[str, object] = dict(
        beta1=rng.uniform(0.5, 20, 2),
        beta2=rng.uniform(0.5, 20, 2),
        alpha=rng.uniform(0.02, 0.98),
        **{"lambda": rng.uniform(0.1, 10)},
    )
    if law == "st-ntsmc":
        g.update(k1=rng.uniform(0.5, 20), k2=rng.uniform(0.5, 20))
    else:
        g.update(eta=rng.uniform(0.5, 30, 2), boundary_layer=rng.uniform(0.01, 1.0))
    return g


def _random_arm(rng: np.random.Generator) -> ArmParams:
    m1, m2, l1, l2 = rng.uniform(0.3, 3.0, 4)
    return ArmParams(float(m1), float(m2), float(l1), float(l2), 9.81)


def _error_scale(rng: np.random.Generator) -> float:
    """Mostly O(1) errors, some tiny ones (terminal region) and some below the guard."""
    return float(rng.choice([1.0, 1e-3, 1e-7, 1e-11]))


class TestAgainstPythonLaws:
    N_POINTS = 300  # per law; each point is a fresh nominal arm, gains, state and reference

    @pytest.mark.parametrize("law", LAW_NAMES)
    def test_fuzzed_points(self, law: str) -> None:
        rng = np.random.default_rng([SEED, LAW_NAMES.index(law)])
        for _ in range(self.N_POINTS):
            gains = _random_gains(rng, law)
            model = TwoLinkArm(_random_arm(rng))
            py = make_law(law, model, **gains)
            t = float(rng.uniform(0, 3))
            qd, vd, ad = rng.normal(size=2), rng.normal(size=2), rng.normal(size=2)
            q = qd + _error_scale(rng) * rng.normal(size=2)
            qdot = vd + _error_scale(rng) * rng.normal(size=2)
            z = rng.normal(size=2)
            u_py, s_py = py.control(t, q, qdot, qd, vd, ad, z)
            M, C, G = model.terms(q, qdot)
            u_c, s_c = native.control(law, gains, t, q, qdot, qd, vd, ad, M, C + G, z)
            # the largest summand inside the law sets the rounding scale
            if law == "c-tsmc":
                terms = [
                    np.abs(model.f(q, qdot, t)),
                    np.abs(ad),
                    np.abs(s_py) * (gains["eta1"] + gains["eta2"]),
                    np.abs(qdot - vd) ** (2 - gains["gamma"]) / gains["beta"],
                ]
                s_terms = [np.abs(q - qd), gains["beta"] * np.abs(qdot - vd) ** gains["gamma"]]
            else:
                sp = py.surface_params
                A = surface_A(t, q - qd, qdot - vd, sp)
                terms = [
                    np.abs(model.f(q, qdot, t)),
                    np.abs(ad),
                    sp.beta1 * np.abs(qdot - vd),
                    sp.beta2 * np.abs(A),
                    np.full(2, 30.0 + float(np.max(np.abs(z))) + 20 * math.sqrt(float(np.max(np.abs(s_py))))),
                ]
                s_terms = [
                    np.abs(qdot - vd),
                    sp.beta1 * np.abs(q - qd),
                    np.abs(surface(t, q - qd, qdot - vd, sp))
                    + sp.beta2 * np.abs(q - qd) * max(float((q - qd) @ (q - qd)), sp.eps_guard**2) ** -sp.alpha,
                ]
            u_scale = float(np.max(np.abs(M))) * float(np.max(sum(terms)))
            s_scale = float(np.max(sum(s_terms)))
            np.testing.assert_allclose(s_c, s_py, rtol=0, atol=POINTWISE_REL * s_scale)
            np.testing.assert_allclose(u_c, u_py, rtol=0, atol=POINTWISE_REL * u_scale)
            np.testing.assert_allclose(
                native.integral_update(law, gains, 1e-4, s_c, z), py.z_update(1e-4, s_py, z), rtol=0, atol=1e-15
            )

    def test_surface_and_A(self) -> None:
        rng = np.random.default_rng([SEED, 99])
        from ntsmc.laws import SurfaceParams

        for _ in range(1000):
            g = dict(
                beta1=rng.uniform(0.5, 20, 2),
                beta2=rng.uniform(0.5, 20, 2),
                alpha=float(rng.uniform(0.02, 0.98)),
                eps_guard=float(rng.choice([1e-9, 1e-6, 1e-3])),
                **{"lambda": float(rng.uniform(0.1, 10))},
            )
            sp = SurfaceParams.build(2, **python_kwargs(g))
            t = float(rng.uniform(0, 3))
            eps, deps = _error_scale(rng) * rng.normal(size=2), rng.normal(size=2)
            s_c, A_c = native.surface(g, t, eps, deps)
            A_py = surface_A(t, eps, deps, sp)
            ra = max(float(eps @ eps), sp.eps_guard**2) ** -sp.alpha
            scale = (
                math.exp(-sp.lam * t)
                * ra
                * (float(np.max(np.abs(deps))) + (sp.lam + 2) * float(np.max(np.abs(eps))) * 2)
            )
            np.testing.assert_allclose(A_c, A_py, rtol=0, atol=POINTWISE_REL * scale)
            np.testing.assert_allclose(s_c, surface(t, eps, deps, sp), rtol=POINTWISE_REL, atol=POINTWISE_REL)

    def test_arm_accel_and_reference(self) -> None:
        rng = np.random.default_rng([SEED, 100])
        for _ in range(300):
            a = _random_arm(rng)
            fr, di = bool(rng.integers(2)), bool(rng.integers(2))
            t = float(rng.uniform(0, 10))
            q, qd, tau = rng.uniform(-4, 4, 2), rng.normal(size=2) * 3, rng.normal(size=2) * 50
            np.testing.assert_allclose(
                native.arm_accel(a, fr, di, t, q, qd, tau),
                ArmPlant(a, fr, di).accel(t, q, qd, tau),
                rtol=1e-12,
                atol=1e-12,
            )
            M, C, G = native.arm_terms(a, q, qd)
            for x, y in zip((M, C, G), arm_terms(a, q, qd)):
                np.testing.assert_allclose(x, y, rtol=1e-14, atol=1e-13)
            ref = SineReference(
                tuple(rng.normal(size=2)),
                tuple(rng.uniform(0, 1, 2)),
                float(rng.uniform(0, 5)),
                tuple(rng.uniform(-3, 3, 2)),
            )
            for x, y in zip(native.reference_eval(ref, t), ref(t)):
                np.testing.assert_allclose(x, y, rtol=1e-14, atol=1e-14)


class TestClosedLoop:
    T_SHORT = 0.5  # s: the Python oracle takes ~0.5 s for this per law

    def _native(self, law: str, T: float) -> dict[str, np.ndarray]:
        return native.closed_loop(
            law, {}, ArmParams(), ArmParams(), SineReference(), [1.3, 0.3], [0.0, 0.0], 1e-4, 1, int(round(T / 1e-4))
        )

    @pytest.mark.parametrize("law", LAW_NAMES)
    def test_matches_python_simulator_short(self, law: str) -> None:
        out = self._native(law, self.T_SHORT)
        py = simulate(
            make_law(law, TwoLinkArm()), ArmPlant(), SineReference(), [1.3, 0.3], [0.0, 0.0], T=self.T_SHORT, Ts=1e-4
        )
        np.testing.assert_array_equal(out["t"], py.t)
        assert float(np.max(np.abs(out["q"] - py.q))) <= LOOP_Q_TOL
        assert float(np.max(np.abs(out["qdot"] - py.qdot))) <= 1e3 * LOOP_Q_TOL
        np.testing.assert_allclose(out["e"], py.e, atol=LOOP_Q_TOL)
        np.testing.assert_allclose(out["z"], py.z, atol=1e-12)

    @pytest.mark.parametrize("law", LAW_NAMES)
    def test_matches_python_oracle_10s(self, law: str, paper_oracle) -> None:
        py = paper_oracle(law)
        out = self._native(law, 10.0)
        assert out["q"].shape == py.q.shape == (100_001, 2)
        dq = float(np.max(np.abs(out["q"] - py.q)))
        assert dq <= LOOP_Q_TOL, f"{law}: max |Δq| = {dq:.3g} rad over 10 s"

    def test_row_semantics(self) -> None:
        out = self._native("st-ntsmc", 1e-3)  # 10 steps
        assert out["t"].shape == (11,) and out["q"].shape == (11, 2)
        np.testing.assert_array_equal(out["t"], np.arange(11) * 1e-4)
        np.testing.assert_array_equal(out["q"][0], [1.3, 0.3])
        np.testing.assert_array_equal(out["z"][0], [0.0, 0.0])
        # z_{k+1} = z_k − Ts k₂ sign(s_k), row k holding z_k
        np.testing.assert_allclose(np.diff(out["z"], axis=0), -1e-4 * 5.0 * np.sign(out["s"][:-1]), atol=1e-15)
        qd, vd, _ = SineReference()(out["t"][5])
        np.testing.assert_allclose(out["e"][5], out["q"][5] - qd, atol=1e-15)
        np.testing.assert_allclose(out["edot"][5], out["qdot"][5] - vd, atol=1e-15)
        # the control stored in row k is the law at row k's state (with z_k)
        M, C, G = arm_terms(ArmParams(), out["q"][5], out["qdot"][5])
        u, s = native.control(
            "st-ntsmc",
            {},
            out["t"][5],
            out["q"][5],
            out["qdot"][5],
            *SineReference()(out["t"][5]),
            M,
            C + G,
            out["z"][5],
        )
        np.testing.assert_array_equal(u, out["u"][5])
        np.testing.assert_array_equal(s, out["s"][5])

    def test_substeps_converge(self) -> None:
        # the plant's RK4 error falls as (Ts/n_sub)^4: n_sub = 1 and 4 agree closely over 0.1 s
        a, b = (
            native.closed_loop(
                "c-tsmc",
                {},
                ArmParams(),
                ArmParams(),
                SineReference(),
                [1.3, 0.3],
                [0, 0],
                1e-3,
                n_sub,
                100,
                friction=False,
                disturbance=False,
            )
            for n_sub in (1, 4)
        )
        assert 0 < float(np.max(np.abs(a["q"] - b["q"]))) < 1e-6

    def test_payload_mismatch_runs_and_tracks(self) -> None:
        plant = ArmParams().with_payload(0.5)
        out = native.closed_loop(
            "st-ntsmc", {}, plant, ArmParams(), SineReference(), [1.3, 0.3], [0, 0], 1e-4, 1, 50_000
        )
        assert float(np.max(np.abs(out["e"][-1]))) < 1e-3


class TestResultMemory:
    """closed_loop's result arrays: views of one block, reused only once an earlier result is gone."""

    def _run(self, law: str = "st-ntsmc", steps: int = 2000) -> dict[str, np.ndarray]:
        return native.closed_loop(
            law, {}, ArmParams(), ArmParams(), SineReference(), [1.3, 0.3], [0.0, 0.0], 1e-4, 1, steps
        )

    @staticmethod
    def _address(out: dict[str, np.ndarray]) -> int:
        return int(out["t"].__array_interface__["data"][0])

    def test_a_held_result_is_never_written_by_a_later_run(self) -> None:
        a = self._run("st-ntsmc")
        keep = {k: v.copy() for k, v in a.items()}
        b = self._run("c-tsmc")
        c = self._run("ntsmc-sat")
        for x, y in ((a, b), (a, c), (b, c)):
            assert not any(np.shares_memory(x[k], y[k2]) for k in x for k2 in y)
        for k, v in keep.items():
            np.testing.assert_array_equal(a[k], v)
        assert not np.array_equal(b["u"], a["u"])

    def test_a_dropped_result_lends_its_memory_to_the_next(self) -> None:
        first = self._run()
        ref = {k: v.copy() for k, v in first.items()}
        address = self._address(first)
        del first
        again = self._run()
        assert self._address(again) == address  # the same block, so no page faults for it
        for k, v in ref.items():
            np.testing.assert_array_equal(again[k], v)  # and the same bits as on fresh memory

    def test_one_array_kept_keeps_the_block(self) -> None:
        out = self._run()
        q = out["q"]
        q_copy = q.copy()
        address = self._address(out)
        del out
        other = self._run("c-tsmc")
        assert self._address(other) != address
        np.testing.assert_array_equal(q, q_copy)

    def test_layout_is_that_of_separate_arrays(self) -> None:
        out = self._run(steps=10)
        assert out["t"].shape == (11,) and all(out[k].shape == (11, 2) for k in out if k != "t")
        assert all(v.flags.c_contiguous and v.flags.writeable and v.dtype == np.float64 for v in out.values())

    @pytest.mark.parametrize("steps", [10, 11, 2000])
    def test_every_array_starts_on_a_cache_line(self, steps: int) -> None:
        # packed end to end, a (rows, 2) array starts 8 bytes into a row when rows is odd, and a quarter of its
        # rows straddle two cache lines: the C loop's stores measurably slow down
        out = self._run(steps=steps)
        assert all(v.__array_interface__["data"][0] % 64 == 0 for v in out.values())
        assert not any(np.shares_memory(out[a], out[b]) for a in out for b in out if a != b)


# ---- the ctypes structs against the C headers (ntsmc_struct_layouts) -------------------------------


def test_every_ctypes_struct_has_the_c_layout() -> None:
    """Each struct the library describes has a ctypes mirror with the same fields at the same offsets."""
    lib = native._lib()
    c = native.c_layouts(lib)
    assert set(c) == set(native.ctypes_structs())
    for name, struct in native.ctypes_structs().items():
        size, fields = c[name]
        assert ct.sizeof(struct) == size, name
        assert [f for f, *_ in fields] == [f for f, *_ in struct._fields_], name
    native.check_layouts(lib)  # no error


def test_the_law_struct_lists_the_registry_gains_in_order() -> None:
    from ntsmc.registry import GAINS

    _, fields = native.c_layouts(native._lib())["ntsmc_law_params"]
    assert [f for f, *_ in fields] == ["law", "n", *GAINS]


class _MissingGain(ct.Structure):
    """ntsmc_law_params without its last gain: every field before it agrees, the end does not."""

    _fields_ = native.LawParamsC._fields_[:-1]


class _SwappedGains(ct.Structure):
    """ntsmc_law_params with alpha and lambda swapped: the same size, a field named at the other's offset."""

    _fields_ = [
        (("lambda", "alpha")[("alpha", "lambda").index(name)] if name in ("alpha", "lambda") else name, t)
        for name, t in native.LawParamsC._fields_
    ]


@pytest.mark.parametrize(
    ("wrong", "named"),
    [
        (
            _MissingGain,
            f"field {len(native.LawParamsC._fields_)} of ntsmc_law_params: C {native.LawParamsC._fields_[-1][0]} at",
        ),
        (_SwappedGains, "field 5 of ntsmc_law_params: C alpha at offset"),
    ],
)
def test_a_wrong_ctypes_struct_is_refused_naming_the_struct_and_field(wrong: type[ct.Structure], named: str) -> None:
    structs = {**native.ctypes_structs(), "ntsmc_law_params": wrong}
    with pytest.raises(native.BuildError, match="struct layout differs") as err:
        native.check_layouts(native._lib(), structs)
    assert named in str(err.value)


def test_a_struct_without_its_mirror_is_refused() -> None:
    structs = dict(native.ctypes_structs())
    del structs["ntsmc_terms49"]
    with pytest.raises(native.BuildError, match="different structs: ntsmc_terms49"):
        native.check_layouts(native._lib(), structs)
