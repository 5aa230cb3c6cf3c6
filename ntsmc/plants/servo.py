"""The one-joint servo: a motor driving a load through a gear (docs/equations.md, "One-joint servo").

Motor torque τ (N·m, the input) on a rotor of inertia J_m (kg·m²); a gear of ratio N (motor
turns per load turn, lossless) to a load of inertia J_l (kg·m²) carrying a point mass m_l (kg) at
radius r (m) (q = 0 hangs down). On the load side, with J = J_l + N² J_m:

    J q̈ = N τ − b q̇ − τ_c tanh(q̇ / v_s) − m_l g r sin q

b (N·m·s/rad) is the viscous and τ_c (N·m) the Coulomb friction at the load. The Coulomb term is
*smoothed*: tanh(q̇/v_s) stands for sign(q̇) (|tanh − sign| < 0.01 for |q̇| > 2.65 v_s), so that
the fixed-step RK4 integrates a Lipschitz right-hand side; v_s (rad/s) sets the width.

The nominal model (of the controller, and the plant FMU's outputs M0, h0) is the part a user
identifies: M₀ q̈ + h₀ = τ with M₀ = J/N and h₀ = (b q̇ + m_l g r sin q)/N. The Coulomb friction is
what it leaves out: the matched perturbation d = −τ_c tanh(q̇/v_s)/J of (1), |d| ≤ τ_c/J.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Mapping

import numpy as np

from ntsmc.plants.base import Matrix, NominalModel, PlantKind, Vector
from ntsmc.registry import SERVO_PARAMS, Model


def _default(key: str) -> float:
    return float(SERVO_PARAMS[key].default or 0.0)


@dataclass(frozen=True)
class ServoParams:
    """The servo's parameters (SI units; the registry's SERVO_PARAMS give their ranges)."""

    J_m: float = _default("J_m")
    N: float = _default("N")
    J_l: float = _default("J_l")
    b: float = _default("b")
    tau_c: float = _default("tau_c")
    v_s: float = _default("v_s")
    m_l: float = _default("m_l")
    r: float = _default("r")
    g: float = _default("g")

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, float(SERVO_PARAMS[f.name].coerce(getattr(self, f.name))))  # type: ignore[arg-type]

    @property
    def inertia(self) -> float:
        """J = J_l + N² J_m (kg·m²), the inertia seen by the load."""
        return self.J_l + (self.N * self.N) * self.J_m


def servo_nominal(p: ServoParams, q: float, qdot: float) -> tuple[float, float]:
    """(M₀, h₀) = (J/N, (b q̇ + m_l g r sin q)/N): the order of ntsmc_servo_nominal in C."""
    return p.inertia / p.N, (p.b * qdot + p.m_l * p.g * p.r * math.sin(q)) / p.N


def servo_accel(p: ServoParams, q: float, qdot: float, tau: float, coulomb: bool = True) -> float:
    """q̈ of the true servo: the order of ntsmc_servo_accel in C."""
    rhs = p.N * tau - p.b * qdot
    if coulomb:
        rhs = rhs - p.tau_c * math.tanh(qdot / p.v_s)
    rhs = rhs - p.m_l * p.g * p.r * math.sin(q)
    return rhs / p.inertia


def servo_energy(p: ServoParams, q: float, qdot: float) -> float:
    """½ J q̇² + m_l g r (1 − cos q) (J): constant when τ = 0, b = 0, τ_c = 0."""
    return 0.5 * p.inertia * qdot * qdot + p.m_l * p.g * p.r * (1.0 - math.cos(q))


class ServoModel(NominalModel):
    """Nominal servo for the laws: f = −h₀/M₀, b = 1/M₀, b⁻¹ = M₀ (1×1).

    b and b⁻¹ are N/J and J/N as the C core forms them (ntsmc_servo_nominal), not M₀'s inverse.
    """

    n = 1

    def __init__(self, params: ServoParams | None = None) -> None:
        self.params = params or ServoParams()

    def nominal(self, q: Vector, qdot: Vector) -> tuple[Matrix, Vector]:
        """(M₀ as a 1×1 matrix, h₀ as a 1-vector)."""
        M0, h0 = servo_nominal(self.params, float(q[0]), float(qdot[0]))
        return np.array([[M0]]), np.array([h0])

    def b(self, x1: Vector, x2: Vector, t: float) -> Matrix:
        """b = N/J of (1)."""
        return np.array([[self.params.N / self.params.inertia]])

    def b_inv(self, x1: Vector, x2: Vector, t: float) -> Matrix:
        """b⁻¹ = J/N = M₀."""
        return np.array([[self.params.inertia / self.params.N]])


class ServoPlant:
    """The true servo; `coulomb=False` drops the Coulomb friction (then the nominal model is exact)."""

    n = 1

    def __init__(self, params: ServoParams | None = None, coulomb: bool = True) -> None:
        self.params = params or ServoParams()
        self.coulomb = bool(coulomb)

    def accel(self, t: float, q: Vector, qdot: Vector, tau: Vector) -> Vector:
        """q̈ of the true servo (ntsmc_servo_accel's order)."""
        return np.array([servo_accel(self.params, float(q[0]), float(qdot[0]), float(tau[0]), self.coulomb)])


class ServoKind(PlantKind):
    """The one-joint servo: ServoParams, ServoModel, ServoPlant; `friction` switches the Coulomb term."""

    kind = "servo"
    params_type = ServoParams
    options: Mapping[str, object] = {"friction": True}

    def params(self, model: Model, values: Mapping[str, Any]) -> ServoParams:
        """ServoParams with `values` over the registry's."""
        return ServoParams(**values)

    def nominal_model(self, params: ServoParams) -> ServoModel:
        """The nominal servo (no Coulomb friction) of these parameters."""
        return ServoModel(params)

    def true_plant(self, params: ServoParams, **options: Any) -> ServoPlant:
        """The true servo, its Coulomb friction as `friction` says."""
        return ServoPlant(params, coulomb=bool(self.check_options(options)["friction"]))


SERVO = ServoKind()
