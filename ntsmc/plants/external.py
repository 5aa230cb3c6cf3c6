"""A user's own plant, as a controller with use_external_model sees it: M₀ and h₀ fed from outside.

The plant (an FMU of any tool, or any code) outputs its inertia M₀ and bias h₀ at each sample; the
controller's nominal model is then those values, whatever its own state says. `ExternalModel` is that
nominal model for the Python oracle, behind the interface of every other plant (ntsmc.plants.base).
"""

from __future__ import annotations

import numpy as np

from ntsmc.plants.base import Matrix, NominalModel, Vector


class ExternalModel(NominalModel):
    """A nominal model fed from outside, as a controller's use_external_model is: M₀ and h₀ set at each sample.

    f = −M₀⁻¹h₀, b⁻¹ = M₀ (b = M₀⁻¹) of (1), whatever (q, q̇, t) the law passes: call `set` before each
    control step with the plant's outputs M0, h0 at that state.
    """

    def __init__(self, n: int) -> None:
        self.n = n
        self.M0 = np.eye(n)
        self.h0 = np.zeros(n)

    def set(self, M0: Matrix, h0: Vector) -> None:
        """The nominal model at the current state (M0 row-major n×n, h0 an n-vector)."""
        self.M0 = np.asarray(M0, dtype=float).reshape(self.n, self.n)
        self.h0 = np.asarray(h0, dtype=float).reshape(self.n)

    def nominal(self, q: Vector, qdot: Vector) -> tuple[Matrix, Vector]:
        """(M₀, h₀) as last `set`, at any state."""
        return self.M0, self.h0
