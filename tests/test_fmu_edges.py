"""FMU and C paths with no second implementation to compare with, against hand-derived values.

* doStep without a prior read of the outputs, at a step where s changes sign: z must be advanced with
  sign(s) at t_k (the start of the step), not at t_k + h;
* a valid but ill-conditioned nominal inertia M₀, and the singularity tolerance of the rule every M₀ is checked
  by (ntsmc_linalg.h): a Cholesky pivot d_j > 1e-14 M_jj;
* anisotropic gains, where λmin and λmax differ (Theorem 4's and Theorem 7's conditions and bounds).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ntsmc import gains
from ntsmc.fmu import CONTROLLER_INPUTS, LAW_INDEX, Slave, locate
from ntsmc.verification.conformance import start_values

INPUTS = list(CONTROLLER_INPUTS)

# ST-NTSMC with round gains: β₁ = β₂ = 1, α = ½, λ = 1, k₂ = 2; external reference q_d = 0 and model M₀ = I, h₀ = 0
ST_GAINS = {
    "beta1[1]": 1.0,
    "beta1[2]": 1.0,
    "beta2[1]": 1.0,
    "beta2[2]": 1.0,
    "alpha": 0.5,
    "lambda": 1.0,
    "k1": 3.0,
    "k2": 2.0,
}
H = 0.1  # s, the communication step


def _controller(fmi: int, law: str, gains_: dict[str, float], name: str) -> Slave:
    sl = Slave(locate("controller", fmi), name)
    sl.set_start(
        {
            "law": LAW_INDEX[law],
            "use_external_reference": True,
            "use_external_model": True,
            **start_values(sl.vr, gains_),
        }
    )
    sl.initialize(0.0)
    return sl


def _set(sl: Slave, values: dict[str, float]) -> None:
    setf = sl.fmu.setReal if sl.fmi == 2 else sl.fmu.setFloat64
    setf([sl.vr[n] for n in values], list(values.values()))


def _state(q: tuple[float, float], qdot: tuple[float, float]) -> dict[str, float]:
    zero = dict.fromkeys(INPUTS, 0.0)
    zero.update({"q[1]": q[0], "q[2]": q[1], "qdot[1]": qdot[0], "qdot[2]": qdot[1], "M0[1,1]": 1.0, "M0[2,2]": 1.0})
    return zero


@pytest.mark.parametrize("read_first", [False, True], ids=["without-read", "with-read"])
@pytest.mark.parametrize("fmi", [2, 3])
def test_dostep_advances_z_with_the_sign_of_s_at_the_start_of_the_step(fmi: int, read_first: bool) -> None:
    # ε = (0.5, 0): r = ¼, r^(−½) = 2, so the terminal term is w = e^(−t)(1, 0) and s₁ = ε̇₁ + 0.5 + e^(−t).
    # Step 1 at t = 0: ε̇₁ = −1.45 gives s₁(0) = +0.05, while at t = h the same inputs give
    #   s₁ = −0.95 + e^(−0.1) = −0.0452 < 0.  ε̇₂ = −0.3 gives s₂ = −0.3 throughout.
    # Step 2 at t = h: ε̇₁ = 0.01 − 0.5 − e^(−0.1) gives s₁(h) = +0.01, s₁(2h) = 0.01 − e^(−0.1)(1 − e^(−0.1)) < 0.
    # z ← z − h k₂ sign(s(t_k)) = z ∓ 0.2: z = (−0.2, 0.2), then (−0.4, 0.4); sign(s(t_k + h)) would give +0.2, +0.4.
    with _controller(fmi, "st-ntsmc", ST_GAINS, "edge-sign") as sl:
        for k, (qdot1, z_expected) in enumerate([(-1.45, (-0.2, 0.2)), (0.01 - 0.5 - math.exp(-H), (-0.4, 0.4))]):
            _set(sl, _state((0.5, 0.0), (qdot1, -0.3)))
            if read_first:
                s = sl.get(["s[1]", "s[2]"])
                assert s[0] == pytest.approx(0.05 if k == 0 else 0.01, abs=1e-12) and s[1] == pytest.approx(-0.3)
            sl.fmu.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
            assert sl.get(["z[1]", "z[2]"]) == pytest.approx(list(z_expected), abs=1e-15)


def _tau(
    sl: Slave, M0: tuple[float, float, float, float], h0: tuple[float, float], qddot_d: tuple[float, float]
) -> list[float]:
    v = _state((0.0, 0.0), (0.0, 0.0))
    v.update(dict(zip(["M0[1,1]", "M0[1,2]", "M0[2,1]", "M0[2,2]"], M0)))
    v.update({"h0[1]": h0[0], "h0[2]": h0[1], "qddot_d[1]": qddot_d[0], "qddot_d[2]": qddot_d[1]})
    _set(sl, v)
    return sl.get(["tau[1]", "tau[2]"])


CTSMC_GAINS = {
    "beta[1]": 10.0,
    "beta[2]": 10.0,
    "eta1[1]": 25.0,
    "eta1[2]": 25.0,
    "eta2[1]": 45.0,
    "eta2[2]": 45.0,
    "gamma": 1.5,
    "phi": 0.3,
}


@pytest.mark.parametrize("law,gains_", [("st-ntsmc", ST_GAINS), ("c-tsmc", CTSMC_GAINS)], ids=["st-ntsmc", "c-tsmc"])
@pytest.mark.parametrize("fmi", [2, 3])
def test_an_ill_conditioned_nominal_inertia_is_valid_and_solved_exactly(fmi: int, law: str, gains_: dict) -> None:
    # M₀ = [[1, 1], [1, 1 + 2⁻⁴⁰]]: the second Cholesky pivot d₂ = 2⁻⁴⁰ ≈ 9.1e-13 > 1e-14 m₂₂ (valid, condition
    # number ≈ 4e12). h₀ = M₀(1, 2) = (3, 3 + 2⁻³⁹), so f = −M₀⁻¹h₀ = −(1, 2) exactly (every
    # intermediate of the 2×2 solve is representable). With e = ė = 0 both laws reduce to τ = M₀(ẍ_d − f) (s = 0,
    # A = 0, z = 0): ẍ_d = (0.5, −0.25) gives τ = M₀(1.5, 1.75) = (3.25, 3.25 + 1.75·2⁻⁴⁰), exactly.
    # A singularity tolerance raised by even two orders of magnitude would refuse this M₀.
    eps = 2.0**-40
    with _controller(fmi, law, gains_, "edge-M0") as sl:
        tau = _tau(sl, (1.0, 1.0, 1.0, 1.0 + eps), (3.0, 3.0 + 2 * eps), (0.5, -0.25))
        assert tau == [3.25, 3.25 + 1.75 * eps]


@pytest.mark.parametrize(
    "M0",
    [(1.0, 1.0, 1.0, 1.0), (1.0, 1.0, 1.0, 1.0 + 2.0**-48), (0.0, 0.0, 0.0, 0.0), (1e300, 1e300, 1e300, 1e300)],
    ids=["det-0", "pivot-3.6e-15", "zero", "overflow"],
)
@pytest.mark.parametrize("fmi", [2, 3])
def test_a_numerically_singular_nominal_inertia_is_refused(fmi: int, M0: tuple[float, float, float, float]) -> None:
    # the second Cholesky pivot d₂ = 2⁻⁴⁸ ≈ 3.6e-15 < 1e-14 m₂₂: refused, like an exactly singular M₀ and one of
    # 1e300 entries (d₂ = 1e300 − L₂₁² ≈ 1.5e284, the rounding of L₂₁ = 1e300/√1e300: 1.5e-16 m₂₂); together with
    # the test above this pins the pivot tolerance between 3.6e-15 and 9.1e-13 (relative to m₂₂ = 1).
    with _controller(fmi, "st-ntsmc", ST_GAINS, "edge-M0-singular") as sl:
        with pytest.raises(Exception):  # noqa: B017 - fmpy raises its own exception type for an error status
            _tau(sl, M0, (0.0, 0.0), (0.0, 0.0))
        assert any("singular" in m for _, _, m in sl.messages)


# ------------------------------------------------------------- gains: λmin against λmax
def test_theorem4_condition_uses_the_smallest_beta1() -> None:
    # β₁ = diag(12, 2), α = 0.3, λ = 3: 2αλmin(β₁) − λ = 1.2 − 3 = −1.8 (fails); λmax would give 7.2 − 3 = +4.2
    c = gains.condition_theorem4(0.3, [12.0, 2.0], 3.0)
    assert c.margin == pytest.approx((-1.8,), abs=1e-12)
    assert not c.passes
    assert gains.condition_theorem4(0.3, [12.0, 6.0], 3.0).margin == pytest.approx((0.6,), abs=1e-12)


def test_theorem4_rates_and_bound_use_the_smallest_gains() -> None:
    # c = 2αλmin(β₁) = 2·0.3·6 = 3.6, b = 2^(1−α)αλmin(β₂) = 2^0.7·0.3·4; ε(0) = (0.3, 0.4): V(0) = ⅛
    c, b = gains.theorem4_rates(0.3, [12.0, 6.0], [10.0, 4.0])
    assert c == pytest.approx(3.6, rel=1e-15) and b == pytest.approx(2**0.7 * 1.2, rel=1e-15)
    T = gains.theorem4_time_bound([0.3, 0.4], 0.3, [12.0, 6.0], [10.0, 4.0], 3.0)
    assert T == pytest.approx(math.log1p((3.6 - 3.0) * 0.125**0.3 / (2**0.7 * 1.2)) / 0.6, rel=1e-12)


def test_theorem7_bound_uses_the_smallest_eta() -> None:
    # η = diag(15, 5), D̄ = 4, s(0) = (3, 4): ‖s(0)‖/(λmin(η) − D̄) = 5/1; λmax(η) would give 5/11
    assert gains.theorem7_reaching_bound([3.0, 4.0], [15.0, 5.0], 4.0) == pytest.approx(5.0, rel=1e-15)
    assert gains.theorem7_reaching_bound([3.0, 4.0], [15.0, 4.0], 4.0) == math.inf
    c = gains.condition_theorem7([15.0, 5.0], 4.0)
    assert c.margin == pytest.approx((11.0, 1.0), abs=1e-12) and c.passes
    assert not gains.condition_theorem7([15.0, 3.9], 4.0).passes


def test_gains_check_reports_the_anisotropic_theorem4_margin() -> None:
    from click.testing import CliRunner

    from ntsmc.cli import main

    res = CliRunner().invoke(main, ["gains", "check", "--alpha", "0.3", "--beta1", "12,2", "--lambda", "3", "--json"])
    assert res.exit_code == 1, res.output  # a failing condition
    import json

    conds = {c["id"]: c for c in json.loads(res.output)["conditions"]}
    assert conds["theorem4"]["margin"] == pytest.approx([-1.8], abs=1e-12)
    assert np.isclose(conds["theorem4"]["margin"][0], 2 * 0.3 * 2 - 3)


# ------------------------------------------------------------- the ε = 0 guard's boundary
def _native_surface(params: dict[str, object], t: float, eps: np.ndarray, deps: np.ndarray) -> tuple:
    from ntsmc import native

    legacy = {("lam" if k == "lambda" else k): v for k, v in params.items()}
    try:
        return native.surface(legacy, t, eps, deps)
    except ValueError:  # the boundary spells it lambda
        return native.surface(params, t, eps, deps)


def test_the_guard_keeps_the_exact_formula_on_its_boundary() -> None:
    # ε = (g, 0) with g = ε_g = 2⁻³⁰, so εᵀε = ε_g² exactly: the boundary belongs to the exact formula
    # (docs/equations.md: ‖ε‖ ≥ ε_g), whose middle term −2α e^(−λt) r^(−α−1)(εᵀε̇)ε is present.
    # With ε̇ = (1, 0), t = 0, λ = 1, α = ½: r^(−α) = g⁻¹ = 2³⁰, so
    #   A = 2³⁰[(−g, 0) − 2·½·(1, 0) + (1, 0)] = (−1, 0), s = ε̇ + β₁ε + β₂·2³⁰ε = (1 + g + 1, 0) with β = 1.
    # The guarded branch (no middle term) would give A = 2³⁰(1 − g, 0) ≈ (1.07e9, 0).
    from ntsmc.laws import SurfaceParams, surface, surface_A

    g = 2.0**-30
    eps, deps = np.array([g, 0.0]), np.array([1.0, 0.0])
    p = SurfaceParams.build(2, 1.0, 1.0, 0.5, 1.0, g)
    assert surface_A(0.0, eps, deps, p) == pytest.approx([-1.0, 0.0], abs=1e-6)
    assert surface(0.0, eps, deps, p) == pytest.approx([2.0 + g, 0.0], rel=1e-15)
    s, A = _native_surface(
        {"beta1": [1.0, 1.0], "beta2": [1.0, 1.0], "alpha": 0.5, "lambda": 1.0, "eps_guard": g}, 0.0, eps, deps
    )
    assert A == pytest.approx([-1.0, 0.0], abs=1e-6)
    assert s == pytest.approx([2.0 + g, 0.0], rel=1e-15)


# ------------------------------------------------------------- the built-in reference runs on the master's clock
@pytest.mark.parametrize("fmi", [2, 3])
def test_the_builtin_reference_is_a_function_of_the_masters_time(fmi: int) -> None:
    # (50): q₁d = 1 + 0.2 sin(πt/2), q₂d = 1 − 0.2 cos(πt/2), t the master's time (not the time since the start).
    # Started at t₀ = 1 s with q = 0: e = −q_d(1) = (−1.2, −1.0); after a step of 0.5 s, e = −q_d(1.5)
    # = (−1 − 0.2 sin(3π/4), −1 + 0.2 cos(3π/4)) = (−1 − 0.1√2, −1 − 0.1√2). Time since the start would give
    # −q_d(0) = (−1.0, −0.8) and then −q_d(0.5) instead.
    sl = Slave(locate("controller", fmi), "edge-reference")
    with sl:
        sl.set_start({"law": LAW_INDEX["st-ntsmc"], "use_external_reference": False, "use_external_model": False})
        sl.initialize(1.0)
        _set(sl, {"q[1]": 0.0, "q[2]": 0.0, "qdot[1]": 0.0, "qdot[2]": 0.0})
        assert sl.get(["e[1]", "e[2]"]) == pytest.approx([-1.2, -1.0], abs=1e-15)
        sl.fmu.doStep(currentCommunicationPoint=1.0, communicationStepSize=0.5)
        assert sl.get(["e[1]", "e[2]"]) == pytest.approx([-1 - 0.1 * math.sqrt(2)] * 2, abs=1e-15)
