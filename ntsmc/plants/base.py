"""One interface for every plant: the nominal model a law uses and the true plant a loop integrates.

Every plant of ntsmc (the two-link arm (47)-(49), the one-joint servo, the n-link chain, and a user's own
through a controller's use_external_model) is a second-order system ẍ₁ = f(x, t) + b(x, t) u + d of (1)
seen two ways:

* its *nominal model* (`NominalModel`): the controller's knowledge, the inertia and bias
  `nominal(q, q̇)` = (M₀, h₀) of M₀ q̈ + h₀ = τ, from which f = −M₀⁻¹h₀, b = M₀⁻¹ and b⁻¹ = M₀ of (1)
  follow (Assumption 1: M₀ invertible);
* its *true plant* (`Plant`): q̈ = accel(t, q, q̇, τ), with what the nominal model leaves out (d of (1):
  friction, disturbance, an unmodelled payload).

`PlantKind` ties one family of plants to the rest of ntsmc: its parameter class, how a registry model
(ntsmc.registry.MODELS) makes its parameters, its nominal model and true plant, and the switches of the
unmodelled terms a scenario sets (ntsmc.scenarios.Scenario). A new plant is a module of this package with a
subclass of each, listed in ntsmc.plants.PLANT_KINDS.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar, Mapping, Protocol

import numpy as np
from numpy.typing import NDArray

from ntsmc.linalg import nominal_inverse, nominal_solve
from ntsmc.registry import Model

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

__all__ = ["Matrix", "NominalModel", "Plant", "PlantKind", "SecondOrderModel", "Vector"]


class SecondOrderModel(Protocol):
    """What a law needs of a model of (1): f(x, t) and b(x, t) (Assumption 1: b invertible); b⁻¹ optionally."""

    n: int

    def f(self, x1: Vector, x2: Vector, t: float) -> Vector:
        """Drift term f(x, t) of (1)."""
        ...

    def b(self, x1: Vector, x2: Vector, t: float) -> Matrix:
        """Input matrix b(x, t) of (1)."""
        ...


class NominalModel(ABC):
    """A nominal model of (1) from its inertia and bias: M₀(q) q̈ + h₀(q, q̇) = τ.

    A subclass gives `n` and `nominal`; f = −M₀⁻¹h₀ and b = M₀⁻¹ are ntsmc.linalg's solve and inverse (the
    C core's operations, so that the oracle and the C laws agree bit for bit), and b⁻¹ = M₀, which the laws
    multiply by instead of inverting b (ntsmc.linalg.b_inverse_times). A subclass may compute them another
    way where its C counterpart does.
    """

    n: int

    @abstractmethod
    def nominal(self, q: Vector, qdot: Vector) -> tuple[Matrix, Vector]:
        """(M₀ (n×n), h₀ (n)) at (q, q̇): what a plant FMU outputs for a controller's use_external_model."""

    def f(self, x1: Vector, x2: Vector, t: float) -> Vector:
        """f = −M₀⁻¹h₀ of (1)."""
        M0, h0 = self.nominal(x1, x2)
        return -nominal_solve(M0, h0)

    def b(self, x1: Vector, x2: Vector, t: float) -> Matrix:
        """b = M₀⁻¹ of (1)."""
        M0, _ = self.nominal(x1, x2)
        return nominal_inverse(M0)

    def b_inv(self, x1: Vector, x2: Vector, t: float) -> Matrix:
        """b⁻¹ = M₀."""
        M0, _ = self.nominal(x1, x2)
        return M0


class Plant(Protocol):
    """True dynamics: q̈ = accel(t, q, q̇, τ) (the plant of (1), d included)."""

    n: int

    def accel(self, t: float, q: Vector, qdot: Vector, tau: Vector) -> Vector:
        """q̈ at time t, state (q, q̇), input τ held."""
        ...


class PlantKind(ABC):
    """One family of plants (a `kind` of ntsmc.registry.Model): its parameters, nominal model and true plant.

    `options` are the switches of the true plant's unmodelled terms a scenario sets, with their defaults (every
    plant has `friction`; the arm has (49)'s disturbance and scales too). `records_model`: a closed loop's
    metadata names the model and records every gain it ran with; the arm's records predate that, keeping the
    gains as given and no model, so that its outputs stay what they were.
    """

    kind: ClassVar[str]
    params_type: ClassVar[type]
    options: ClassVar[Mapping[str, object]]
    records_model: ClassVar[bool] = True

    def check_options(self, options: Mapping[str, object]) -> dict[str, object]:
        """`options` over this kind's defaults; ValueError naming a switch this plant does not have."""
        unknown = sorted(set(options) - set(self.options))
        if unknown:
            raise ValueError(
                f"{', '.join(unknown)} is not a switch of the {self.kind}'s unmodelled terms; "
                f"it takes {', '.join(self.options)}"
            )
        return {**self.options, **options}

    @abstractmethod
    def params(self, model: Model, values: Mapping[str, Any]) -> Any:
        """The parameters of `model` with `values` over the registry's defaults (ValueError for a bad value)."""

    @abstractmethod
    def nominal_model(self, params: Any) -> NominalModel:
        """The controller's model (f, b, b⁻¹ of (1); M₀, h₀) of these parameters."""

    @abstractmethod
    def true_plant(self, params: Any, **options: Any) -> Plant:
        """The true plant of these parameters, its unmodelled terms switched by `options` (keys of `options`)."""
