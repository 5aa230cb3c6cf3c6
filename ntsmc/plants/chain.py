"""The n-link planar chain: M(q) q̈ + C(q, q̇) + G(q) = τ − B q̇ (docs/equations.md, "n-link planar chain").

Link i has length lᵢ (m) and a point mass mᵢ (kg) at its far end, as the paper's arm (47)-(48)
has; joint angles are relative (θᵢ = q₁ + … + qᵢ is the absolute angle of link i, measured from
the horizontal, gravity g along −y). With μⱼ = Σ_{i≥j} mᵢ (the mass beyond joint j) and
aⱼₖ = μ_max(j,k) lⱼ lₖ, the absolute-angle terms are

    D_jk = a_jk cos(θⱼ − θₖ),   c_j = Σₖ a_jk sin(θⱼ − θₖ) θ̇ₖ²,   g_j = g μⱼ lⱼ cos θⱼ,

and with θ = S q (S lower triangular, all ones) the joint-space terms are M = SᵀDS, C = Sᵀc,
G = Sᵀg: suffix sums. The n = 2 chain is the arm (48). Everything is scalar code in a fixed
order, the same order as fmu_src/core/ntsmc_plants.c, so that the plant FMUs reproduce this
oracle bit for bit; the n×n solve is ntsmc.linalg's Cholesky factorisation (M is symmetric positive definite).

The friction B q̇ (B = diag(bᵢ), N·m·s/rad) is the plant's only term the nominal model leaves out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from ntsmc.linalg import cholesky_solve
from ntsmc.plants.base import Matrix, NominalModel, PlantKind, Vector
from ntsmc.registry import CHAIN_PARAMS, N_MAX_PLANT, Model


def _joint(key: str, value: object, n: int) -> tuple[float, ...]:
    v = CHAIN_PARAMS[key].coerce(value, n)
    assert isinstance(v, tuple)
    return v


@dataclass(frozen=True)
class ChainParams:
    """Link masses m (kg) and lengths l (m), one per link; gravity g (m/s²); joint viscous friction b (N·m·s/rad).

    Scalars broadcast to the n links. Validated by the registry (CHAIN_PARAMS).
    """

    n: int = 3
    m: tuple[float, ...] | float = 1.0
    l: tuple[float, ...] | float = 1.0  # noqa: E741 - the paper's symbol
    g: float = float(CHAIN_PARAMS["g"].default or 0.0)
    b: tuple[float, ...] | float = float(CHAIN_PARAMS["b"].default or 0.0)

    def __post_init__(self) -> None:
        if isinstance(self.n, bool) or not isinstance(self.n, int) or not 1 <= self.n <= N_MAX_PLANT:
            raise ValueError(f"n = {self.n!r} is invalid: the chain has 1 to {N_MAX_PLANT} links")
        object.__setattr__(self, "m", _joint("m", self.m, self.n))
        object.__setattr__(self, "l", _joint("l", self.l, self.n))
        object.__setattr__(self, "b", _joint("b", self.b, self.n))
        object.__setattr__(self, "g", float(CHAIN_PARAMS["g"].coerce(self.g)))  # type: ignore[arg-type]

    @property
    def masses(self) -> tuple[float, ...]:
        return self.m  # type: ignore[return-value]

    @property
    def lengths(self) -> tuple[float, ...]:
        return self.l  # type: ignore[return-value]

    @property
    def friction(self) -> tuple[float, ...]:
        return self.b  # type: ignore[return-value]


def _angles(q: Vector, qdot: Vector, n: int) -> tuple[list[float], list[float], list[float]]:
    """cos θⱼ, sin θⱼ and θ̇ⱼ, the absolute angles accumulated joint by joint."""
    c, s, w = [0.0] * n, [0.0] * n, [0.0] * n
    th = 0.0
    om = 0.0
    for j in range(n):
        th = th + float(q[j])
        om = om + float(qdot[j])
        c[j] = math.cos(th)
        s[j] = math.sin(th)
        w[j] = om
    return c, s, w


def _outboard(p: ChainParams) -> list[float]:
    """μⱼ = mⱼ + mⱼ₊₁ + … + mₙ (summed from the tip)."""
    n = p.n
    mu = [0.0] * n
    acc = 0.0
    for j in range(n - 1, -1, -1):
        acc = acc + p.masses[j]
        mu[j] = acc
    return mu


def chain_terms(p: ChainParams, q: Vector, qdot: Vector) -> tuple[Matrix, Vector, Vector]:
    """M(q) (n×n), C(q, q̇) (the vector C q̇ of Coriolis and centrifugal torques) and G(q).

    The order of every operation is that of ntsmc_chain_terms in fmu_src/core/ntsmc_plants.c.
    """
    n = p.n
    ll = p.lengths
    c, s, w = _angles(q, qdot, n)
    mu = _outboard(p)
    # D (upper triangle, mirrored) and the absolute-angle Coriolis and gravity terms
    D = [[0.0] * n for _ in range(n)]
    cabs = [0.0] * n
    for j in range(n):
        acc = 0.0
        for k in range(n):
            a = mu[max(j, k)] * ll[j] * ll[k]
            if k >= j:
                D[j][k] = a * (c[j] * c[k] + s[j] * s[k])
                D[k][j] = D[j][k]
            acc = acc + a * (s[j] * c[k] - c[j] * s[k]) * (w[k] * w[k])
        cabs[j] = acc
    # R[j][b] = sum_{k >= b} D[j][k]; M[a][b] = sum_{j >= a} R[j][b] for a <= b, mirrored
    R = [[0.0] * n for _ in range(n)]
    for j in range(n):
        acc = 0.0
        for k in range(n - 1, -1, -1):
            acc = acc + D[j][k]
            R[j][k] = acc
    M = np.empty((n, n))
    for b in range(n):
        acc = 0.0
        for a in range(n - 1, -1, -1):
            acc = acc + R[a][b]
            if a <= b:
                M[a, b] = acc
                M[b, a] = acc
    C = np.empty(n)
    G = np.empty(n)
    acc_c = 0.0
    acc_g = 0.0
    for a in range(n - 1, -1, -1):
        acc_c = acc_c + cabs[a]
        acc_g = acc_g + p.g * mu[a] * ll[a] * c[a]
        C[a] = acc_c
        G[a] = acc_g
    return M, C, G


def coriolis_matrix(p: ChainParams, q: Vector, qdot: Vector) -> Matrix:
    """The Christoffel matrix C(q, q̇) with C q̇ = the vector of `chain_terms` and Ṁ − 2C skew-symmetric.

    In absolute angles C_θ,jk = a_jk sin(θⱼ − θₖ) θ̇ₖ; in joint space C = Sᵀ C_θ S.
    """
    n = p.n
    c, s, w = _angles(q, qdot, n)
    mu = _outboard(p)
    ll = p.lengths
    Ct = np.array(
        [[mu[max(j, k)] * ll[j] * ll[k] * (s[j] * c[k] - c[j] * s[k]) * w[k] for k in range(n)] for j in range(n)]
    )
    S = np.tril(np.ones((n, n)))
    return S.T @ Ct @ S


def chain_energy(p: ChainParams, q: Vector, qdot: Vector) -> float:
    """Kinetic plus potential energy ½q̇ᵀMq̇ + Σ mᵢ g yᵢ (J), from the point masses' positions and velocities."""
    n = p.n
    x = y = vx = vy = 0.0
    th = om = 0.0
    e = 0.0
    for i in range(n):
        th += float(q[i])
        om += float(qdot[i])
        x += p.lengths[i] * math.cos(th)
        y += p.lengths[i] * math.sin(th)
        vx += -p.lengths[i] * math.sin(th) * om
        vy += p.lengths[i] * math.cos(th) * om
        e += p.masses[i] * (0.5 * (vx * vx + vy * vy) + p.g * y)
    return e


class ChainModel(NominalModel):
    """Nominal n-link chain for the laws: f = −M₀⁻¹(C₀ + G₀), b = M₀⁻¹, b⁻¹ = M₀ (no friction)."""

    def __init__(self, params: ChainParams | None = None) -> None:
        self.params = params or ChainParams()
        self.n = self.params.n

    def nominal(self, q: Vector, qdot: Vector) -> tuple[Matrix, Vector]:
        """(M₀, h₀ = C₀ + G₀): what the plant FMU outputs for a controller's use_external_model."""
        M, C, G = chain_terms(self.params, q, qdot)
        return M, C + G

    def b_inv(self, x1: Vector, x2: Vector, t: float) -> Matrix:
        """b⁻¹ = M₀ (without h₀, which the laws' multiplication does not need)."""
        M, _, _ = chain_terms(self.params, x1, x2)
        return M


class ChainPlant:
    """True chain: M q̈ = τ − C − G − B q̇; the accel is the order of ntsmc_chain_accel in C."""

    def __init__(self, params: ChainParams | None = None, friction: bool = True) -> None:
        self.params = params or ChainParams()
        self.n = self.params.n
        self.friction = bool(friction)

    def accel(self, t: float, q: Vector, qdot: Vector, tau: Vector) -> Vector:
        M, C, G = chain_terms(self.params, q, qdot)
        rhs = np.empty(self.n)
        for i in range(self.n):
            r = float(tau[i]) - C[i] - G[i]
            if self.friction:
                r = r - self.params.friction[i] * float(qdot[i])
            rhs[i] = r
        return cholesky_solve(M, rhs, "the chain's inertia", "M")  # ntsmc_la_spd_solve, at every n


class ChainKind(PlantKind):
    """The n-link planar chain: ChainParams (n from the model: chain3, chain6, chainN), ChainModel, ChainPlant."""

    kind = "chain"
    params_type = ChainParams
    options: Mapping[str, object] = {"friction": True}

    def params(self, model: Model, values: Mapping[str, Any]) -> ChainParams:
        """ChainParams of the model's n links with `values` (m, l, g, b) over the registry's."""
        return ChainParams(n=model.n, **values)

    def nominal_model(self, params: ChainParams) -> ChainModel:
        """The nominal chain (no friction) of these parameters."""
        return ChainModel(params)

    def true_plant(self, params: ChainParams, **options: Any) -> ChainPlant:
        """The true chain, its joint friction B q̇ as `friction` says."""
        return ChainPlant(params, **self.check_options(options))  # type: ignore[arg-type]


CHAIN = ChainKind()
