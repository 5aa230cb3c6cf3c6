"""The two-link arm (47)-(49), the paper's plant (Section 4).

`TwoLinkArm` is the nominal model: f = −M₀⁻¹(C₀ + G₀), b = M₀⁻¹ of (1) from nominal parameters, and
(M₀, h₀ = C₀ + G₀) as every nominal model of ntsmc.plants gives them; `ArmPlant` the true arm (47) with the
friction and disturbance of (49) that the controller does not know. `ARM` is the arm's PlantKind.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from ntsmc.linalg import nominal_inverse, nominal_solve, solve2
from ntsmc.plants.base import Matrix, NominalModel, PlantKind, Vector
from ntsmc.registry import (
    ARM_PARAMS,
    DISTURBANCE_AMPLITUDE,
    DISTURBANCE_FREQUENCY,
    TERMS49,
    Model,
)

G_EARTH = float(ARM_PARAMS["g"].default or 0.0)  # m/s², the paper's g


@dataclass(frozen=True)
class ArmParams:
    """Point masses m1, m2 (kg) at the ends of links l1, l2 (m); gravity g (m/s²).

    The defaults are the paper's (Section 4; its units "(m)" and "(kg)" are swapped
    in print).
    """

    m1: float = 1.0
    m2: float = 1.0
    l1: float = 1.0
    l2: float = 1.0
    g: float = G_EARTH

    def __post_init__(self) -> None:
        for key, spec in ARM_PARAMS.items():
            spec.coerce(getattr(self, key))  # ValueError naming the field and its range

    def with_payload(self, payload: float) -> "ArmParams":
        """The same arm with a point payload (kg) at the tip of link 2."""
        if isinstance(payload, bool) or not (
            isinstance(payload, (int, float)) and math.isfinite(payload) and payload >= 0
        ):
            raise ValueError(f"payload must be a finite number >= 0 kg, got {payload!r}")
        return ArmParams(self.m1, self.m2 + payload, self.l1, self.l2, self.g)


def arm_terms(p: ArmParams, q: Vector, qdot: Vector) -> tuple[Matrix, Vector, Vector]:
    """M(q), C(q, q̇) (a vector) and G(q) of (48)."""
    m1, m2, l1, l2, g = p.m1, p.m2, p.l1, p.l2, p.g
    c1, c2 = math.cos(q[0]), math.cos(q[1])
    s2 = math.sin(q[1])
    c12 = math.cos(q[0] + q[1])
    m11 = l2 * l2 * m2 + 2.0 * l1 * l2 * m2 * c2 + l1 * l1 * (m1 + m2)
    m12 = l2 * l2 * m2 + l1 * l2 * m2 * c2
    m22 = l2 * l2 * m2
    h = m2 * l1 * l2 * s2
    # x * x, not x ** 2: numpy's power is not correctly rounded (SIMD pow), the C core's x * x is
    C = np.array([-h * (qdot[1] * qdot[1]) - 2.0 * h * qdot[0] * qdot[1], h * (qdot[0] * qdot[0])])
    G = np.array([m2 * l2 * g * c12 + (m1 + m2) * l1 * g * c1, m2 * l2 * g * c12])
    return np.array([[m11, m12], [m12, m22]]), C, G


def inertia_ratio(true: ArmParams, nominal: ArmParams, q: Vector) -> Vector:
    """The eigenvalues of M(q)⁻¹M₀(q), ascending: the loop gains b of (I8) (docs/equations.md, Implicit
    discretisation), real and positive since M⁻¹M₀ is similar to M^(−½)M₀M^(−½)."""
    zero = np.zeros(len(q))
    ratio = np.linalg.solve(arm_terms(true, q, zero)[0], arm_terms(nominal, q, zero)[0])
    return np.sort(np.linalg.eigvals(ratio).real)


class TwoLinkArm(NominalModel):
    """Nominal two-link arm: f = −M₀⁻¹(C₀ + G₀), b = M₀⁻¹ from (47)-(48)."""

    n = 2

    def __init__(self, params: ArmParams | None = None) -> None:
        self.params = params or ArmParams()

    def terms(self, q: Vector, qdot: Vector) -> tuple[Matrix, Vector, Vector]:
        """M₀(q), C₀(q, q̇), G₀(q) of (48) with the nominal parameters."""
        return arm_terms(self.params, q, qdot)

    def nominal(self, q: Vector, qdot: Vector) -> tuple[Matrix, Vector]:
        """(M₀, h₀ = C₀ + G₀) of (47)-(48): what the arm's plant FMU outputs for use_external_model."""
        M, C, G = self.terms(q, qdot)
        return M, C + G

    def f(self, x1: Vector, x2: Vector, t: float) -> Vector:
        """f = −M₀⁻¹(C₀ + G₀) by ntsmc.linalg.nominal_solve: M₀'s checks, then Cramer's rule (LAPACK's solve rounds
        differently from the C core)."""
        M, C, G = self.terms(x1, x2)
        return -nominal_solve(M, C + G)

    def b(self, x1: Vector, x2: Vector, t: float) -> Matrix:
        """b = M₀⁻¹ of (1) (ntsmc.linalg.nominal_inverse)."""
        M, _, _ = self.terms(x1, x2)
        return nominal_inverse(M)

    def b_inv(self, x1: Vector, x2: Vector, t: float) -> Matrix:
        """b⁻¹ = M₀(q): the laws multiply by it instead of inverting b."""
        M, _, _ = self.terms(x1, x2)
        return M


def friction_49(q: Vector, qdot: Vector) -> Vector:
    """F(q̇) of (49) as printed: [q̇₁ + 2 sin q₁, 0.5 sin q₂]."""
    return np.array([qdot[0] + 2.0 * math.sin(q[0]), 0.5 * math.sin(q[1])])


def disturbance_49(
    t: float, amplitude: float = DISTURBANCE_AMPLITUDE, frequency: float = DISTURBANCE_FREQUENCY
) -> Vector:
    """τ_d(t) of (49), A [sin ωt, cos 2ωt] (N·m); as printed A = 0.2, ω = 1 (then ω t is t exactly)."""
    wt = frequency * t
    return np.array([amplitude * math.sin(wt), amplitude * math.cos(2.0 * wt)])


class ArmPlant:
    """True arm (47): M q̈ + C + G = τ + τ_d + F, with F and τ_d of (49) switchable and scalable.

    F = friction_scale · F₄₉(q, q̇), τ_d = disturbance_49(t, disturbance_amplitude, disturbance_frequency);
    the defaults are (49) as printed, and there every factor is exact (1.0, 0.2, 1.0).
    """

    n = 2

    def __init__(
        self,
        params: ArmParams | None = None,
        friction: bool = True,
        disturbance: bool = True,
        friction_scale: float = 1.0,
        disturbance_amplitude: float = DISTURBANCE_AMPLITUDE,
        disturbance_frequency: float = DISTURBANCE_FREQUENCY,
    ) -> None:
        self.params = params or ArmParams()
        self.friction = bool(friction)
        self.disturbance = bool(disturbance)
        self.friction_scale = float(TERMS49["friction_scale"].coerce(friction_scale))
        self.disturbance_amplitude = float(TERMS49["disturbance_amplitude"].coerce(disturbance_amplitude))
        self.disturbance_frequency = float(TERMS49["disturbance_frequency"].coerce(disturbance_frequency))

    def accel(self, t: float, q: Vector, qdot: Vector, tau: Vector) -> Vector:
        """q̈ from (47); Cramer's rule on the 2×2 M (ntsmc.linalg.solve2) because this is the simulator's hot path."""
        M, C, G = arm_terms(self.params, q, qdot)
        rhs = tau - C - G
        if self.friction:
            rhs += self.friction_scale * friction_49(q, qdot)
        if self.disturbance:
            rhs += disturbance_49(t, self.disturbance_amplitude, self.disturbance_frequency)
        return solve2(M, rhs)

    def torque(self, t: float, q: Vector, qdot: Vector, qddot: Vector) -> Vector:
        """The inverse dynamics of (47): the τ = M q̈ + C + G − τ_d − F that gives q̈ at (t, q, q̇)."""
        M, C, G = arm_terms(self.params, q, qdot)
        tau = M @ qddot + C + G
        if self.friction:
            tau -= self.friction_scale * friction_49(q, qdot)
        if self.disturbance:
            tau -= disturbance_49(t, self.disturbance_amplitude, self.disturbance_frequency)
        return tau


class ArmKind(PlantKind):
    """The two-link arm (47)-(49): ArmParams, TwoLinkArm, ArmPlant; (49)'s five switches and scales."""

    kind = "arm"
    params_type = ArmParams
    options: Mapping[str, object] = {
        "friction": True,
        "disturbance": True,
        **{key: float(spec.default or 0.0) for key, spec in TERMS49.items()},
    }
    records_model = False

    def params(self, model: Model, values: Mapping[str, Any]) -> ArmParams:
        """ArmParams with `values` (m1, m2, l1, l2, g) over the paper's."""
        return ArmParams(**values)

    def nominal_model(self, params: ArmParams) -> TwoLinkArm:
        """The nominal arm (47)-(48) of these parameters."""
        return TwoLinkArm(params)

    def true_plant(self, params: ArmParams, **options: Any) -> ArmPlant:
        """The true arm (47) with (49) switched and scaled by `options` (ArmPlant's keywords)."""
        return ArmPlant(params, **self.check_options(options))  # type: ignore[arg-type]


ARM = ArmKind()
