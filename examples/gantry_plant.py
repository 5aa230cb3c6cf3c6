"""A user's own plant for `ntsmc gains tune` (examples/tune_gantry.toml): the two-axis gantry of
examples/external_plant.py as a class that ntsmc's Python engine runs.

    M q̈ + B q̇ + G = τ,   M = diag(m_x, m_y),  B = diag(b_x, b_y),  G = (0, m_y g).

`nominal(q, qdot)` is what the controller is told (as the plant FMU's outputs M0, h0 feed a controller with
use_external_model): the masses and friction `nominal_scale` of the true ones (10 % light by default), so the law
has a model error to reject. `accel` is the true plant. The tuning spec draws the constructor's parameters by
name ([robustness.plant]) and the initial state per axis ([robustness] q0, qdot0).
"""

from __future__ import annotations

import math

import numpy as np

G = 9.81  # m/s²


class Gantry:
    """Two decoupled masses, x horizontal and y vertical, with viscous friction; positions in metres."""

    n = 2
    q0 = (0.0, 0.0)  # m: at rest, away from the reference
    qdot0 = (0.0, 0.0)
    reference = {"offset": [0.3, 0.2], "amplitude": [0.1, 0.05], "omega": 1.0, "phase": [0.0, math.pi / 2]}

    def __init__(
        self, m_x: float = 2.0, m_y: float = 1.5, b_x: float = 0.8, b_y: float = 0.5, nominal_scale: float = 0.9
    ) -> None:
        self.m = np.array([m_x, m_y])
        self.b = np.array([b_x, b_y])
        self.scale = nominal_scale

    def nominal(self, q: np.ndarray, qdot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(M0, h0) of the controller's model: M0 = s·M, h0 = s·B q̇ + (0, s·m_y g)."""
        m0, b0 = self.scale * self.m, self.scale * self.b
        return np.diag(m0), b0 * qdot + np.array([0.0, m0[1] * G])

    def accel(self, t: float, q: np.ndarray, qdot: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """q̈ = M⁻¹ (τ − B q̇ − G) of the true gantry."""
        return (tau - self.b * qdot - np.array([0.0, self.m[1] * G])) / self.m
