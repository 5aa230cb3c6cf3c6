"""The double integrator ẍ₁ = gain · u, the simplest model of (1): f = 0, b = gain · I, no d.

A nominal model for the laws alone (the linear limit of the verification suite, the laws' tests): it has no
inertia form (M₀, h₀) and no true plant of its own, so it is not a PlantKind; b is inverted by
ntsmc.linalg.b_inverse_times's general solve.
"""

from __future__ import annotations

import math

import numpy as np

from ntsmc.plants.base import Matrix, Vector


class DoubleIntegrator:
    """ẍ₁ = gain · u: f = 0, b = gain · I (n joints)."""

    def __init__(self, n: int = 1, gain: float = 1.0) -> None:
        if not (isinstance(n, int) and n >= 1):
            raise ValueError(f"n must be an integer >= 1, got {n!r}")
        if not (math.isfinite(gain) and gain != 0):
            raise ValueError(f"gain must be finite and non-zero (Assumption 1), got {gain!r}")
        self.n = n
        self.gain = float(gain)

    def f(self, x1: Vector, x2: Vector, t: float) -> Vector:
        """f = 0 of (1)."""
        return np.zeros(self.n)

    def b(self, x1: Vector, x2: Vector, t: float) -> Matrix:
        """b = gain · I of (1)."""
        return self.gain * np.eye(self.n)
