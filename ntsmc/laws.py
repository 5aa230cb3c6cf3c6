"""Control laws of Tran & Kang (2015) and the C-TSMC baseline of Yu et al.

The Python implementation is the project's numerical oracle: written from the
derivations in docs/equations.md, independently of the C core in fmu_src/core.

* surface (3) and its time derivative term A (21);
* NTSMC (20) with sign, saturation or s/(‖s‖+φ) switching (Remark 8);
* ST-NTSMC (28)-(30) in the sign convention under which the closed loop is (32):
  u_STW = −b⁻¹(k₁|s|^½ sign(s) − z), ż = −k₂ sign(s). The printed (30) has
  `+ z`, which makes the integral state feed back with the wrong sign;
* C-TSMC (52).

Every law shares one interface, used by the simulator::

    u, s = law.control(t, x1, x2, xd, xd_dot, xd_ddot, z)
    z_next = law.z_update(Ts, s, z)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ntsmc.linalg import b_inverse_times, sum_in_order
from ntsmc.plants.base import SecondOrderModel
from ntsmc.registry import GAINS, LAW_NAMES, get_law, python_kwargs
from ntsmc.registry import Law as LawSpec

Vector = NDArray[np.float64]

__all__ = ["LAW_NAMES", "NTSMC", "STNTSMC", "CTSMC", "Law", "SurfaceParams", "make_law", "surface", "surface_A"]

# Every gain's default, as the registry gives it (Table 1, or ntsmc's where the paper gives none): the
# constructors' keyword defaults, which are written nowhere else
_DEFAULTS: dict[str, float] = {key: float(p.default) for key, p in GAINS.items() if p.default is not None}
EPS_GUARD_DEFAULT = _DEFAULTS["eps_guard"]  # rad; below this ‖ε‖ the terminal term is frozen


def _gain(key: str, value: ArrayLike, n: int) -> Vector | float:
    """A gain validated by its registry entry: a float, or an n-vector for a per-joint gain."""
    v = GAINS[key].coerce(value, n)
    return np.array(v, dtype=float) if isinstance(v, tuple) else v


def _dot(a: Vector, b: Vector) -> float:
    """aᵀb as a plain sum of products in order: BLAS ddot fuses multiply-adds and rounds differently."""
    return float(sum_in_order(a * b))


def sig(x: Vector, power: float) -> Vector:
    """sig(x)^γ = |x|^γ sign(x), componentwise (Yu et al., used in (52))."""
    # libm pow, as the C core uses; numpy's SIMD power rounds differently in the last bit
    return np.array([math.pow(abs(float(v)), power) for v in x]) * np.sign(x)


def sig_pair(x: Vector, gamma: float) -> tuple[Vector, Vector]:
    """(sig(x)^γ, sig(x)^(2−γ)) of (52) from one power: |x|·|x|^(γ−1) and |x|/|x|^(γ−1) (0 at x = 0)."""
    ax = np.abs(x)
    a = np.array([math.pow(float(v), gamma - 1.0) for v in ax])
    sg = np.sign(x)
    ratio = np.divide(ax, a, out=np.zeros_like(ax), where=a > 0.0)
    return ax * a * sg, ratio * sg


@dataclass(frozen=True)
class SurfaceParams:
    """Parameters of the surface (3): β₁, β₂ (diagonals), 0 < α < 1, λ > 0, and the ε = 0 guard."""

    beta1: Vector
    beta2: Vector
    alpha: float
    lam: float
    eps_guard: float = EPS_GUARD_DEFAULT

    @classmethod
    def build(
        cls, n: int, beta1: ArrayLike, beta2: ArrayLike, alpha: float, lam: float, eps_guard: float
    ) -> "SurfaceParams":
        """Validated construction; scalars broadcast to all n joints."""
        return cls(
            beta1=_gain("beta1", beta1, n),
            beta2=_gain("beta2", beta2, n),
            alpha=_gain("alpha", alpha, n),
            lam=_gain("lambda", lam, n),
            eps_guard=_gain("eps_guard", eps_guard, n),
        )


def _guarded_r(eps: Vector, p: SurfaceParams) -> tuple[float, bool]:
    """r = εᵀε, floored at ε_g²; the flag says whether the floor is active."""
    r = _dot(eps, eps)
    floor = p.eps_guard * p.eps_guard
    return (floor, True) if r < floor else (r, False)


def surface(t: float, eps: Vector, deps: Vector, p: SurfaceParams) -> Vector:
    """s = ε̇ + β₁ε + β₂ e^(−λt) (εᵀε)^(−α) ε  (3), with εᵀε floored at eps_guard²."""
    r, _ = _guarded_r(eps, p)
    return deps + p.beta1 * eps + p.beta2 * (math.exp(-p.lam * t) * r ** (-p.alpha)) * eps


def surface_A(t: float, eps: Vector, deps: Vector, p: SurfaceParams) -> Vector:
    """A = d/dt[e^(−λt) (εᵀε)^(−α) ε] (21), so that ṡ = ε̈ + β₁ε̇ + β₂A (23).

    Derived: A = e^(−λt)[−λ r^(−α) ε − 2α r^(−α−1)(εᵀε̇) ε + r^(−α) ε̇], r = εᵀε.
    (The x in the middle term of the printed (21) is a multiplication sign.) Where the
    guard is active (‖ε‖ < eps_guard), r is the constant eps_guard², so the middle
    term vanishes and A stays the exact derivative of the guarded surface.
    """
    r, floored = _guarded_r(eps, p)
    decay = math.exp(-p.lam * t)
    r_a = r ** (-p.alpha)
    A = decay * r_a * (deps - p.lam * eps)
    if not floored:
        A = A - (decay * 2.0 * p.alpha * r_a / r * _dot(eps, deps)) * eps
    return A


class Law(Protocol):
    """What the simulator needs from a control law."""

    name: str
    model: SecondOrderModel

    def control(
        self, t: float, x1: Vector, x2: Vector, xd: Vector, xd_dot: Vector, xd_ddot: Vector, z: Vector
    ) -> tuple[Vector, Vector]:
        """Return (u, s) at time t."""
        ...

    def z_update(self, Ts: float, s: Vector, z: Vector) -> Vector:
        """Advance the law's integral state over one sample of length Ts."""
        ...


class _SurfaceLaw:
    """Common part of (20) and (28): the surface (3) and the equivalent control (29)."""

    name = ""

    def __init__(
        self,
        model: SecondOrderModel,
        beta1: ArrayLike,
        beta2: ArrayLike,
        alpha: float,
        lam: float,
        eps_guard: float,
    ) -> None:
        self.model = model
        self.n = model.n
        self.surface_params = SurfaceParams.build(model.n, beta1, beta2, alpha, lam, eps_guard)

    def _equivalent(
        self, t: float, x1: Vector, x2: Vector, xd: Vector, xd_dot: Vector, xd_ddot: Vector
    ) -> tuple[Vector, Vector]:
        """(s, bracket of (29)) with bracket = f − ẍ₁d + β₁ε̇ + β₂A."""
        p = self.surface_params
        eps = x1 - xd
        deps = x2 - xd_dot
        s = surface(t, eps, deps, p)
        A = surface_A(t, eps, deps, p)
        bracket = self.model.f(x1, x2, t) - xd_ddot + p.beta1 * deps + p.beta2 * A
        return s, bracket

    def z_update(self, Ts: float, s: Vector, z: Vector) -> Vector:
        return z


class NTSMC(_SurfaceLaw):
    """NTSMC (20): u = −b⁻¹[f − ẍ₁d + β₁ε̇ + β₂A + η ψ(s)].

    ψ is sign(s) (`switching='sign'`), sat(s/φ) (`'sat'`) or s/(‖s‖₂ + φ)
    (`'smooth'`, Remark 8), with φ = `boundary_layer`. Theorem 7: with η larger
    than the bound D̄ of (2), s reaches 0 in finite time.
    """

    def __init__(
        self,
        model: SecondOrderModel,
        beta1: ArrayLike = _DEFAULTS["beta1"],
        beta2: ArrayLike = _DEFAULTS["beta2"],
        alpha: float = _DEFAULTS["alpha"],
        lam: float = _DEFAULTS["lambda"],
        eta: ArrayLike = _DEFAULTS["eta"],
        switching: Literal["sign", "sat", "smooth"] = "sign",
        boundary_layer: float = _DEFAULTS["boundary_layer"],
        eps_guard: float = EPS_GUARD_DEFAULT,
    ) -> None:
        super().__init__(model, beta1, beta2, alpha, lam, eps_guard)
        if switching not in ("sign", "sat", "smooth"):
            raise ValueError(f"switching must be one of 'sign', 'sat', 'smooth', got {switching!r}")
        self.switching = switching
        self.name = f"ntsmc-{switching}"
        self.eta: Vector = _gain("eta", eta, self.n)
        self.boundary_layer = float(_gain("boundary_layer", boundary_layer, self.n))

    def psi(self, s: Vector) -> Vector:
        """The switching function of (20) / Remark 8."""
        if self.switching == "sign":
            return np.sign(s)
        if self.switching == "sat":
            return np.clip(s / self.boundary_layer, -1.0, 1.0)
        return s / (math.sqrt(_dot(s, s)) + self.boundary_layer)

    def control(
        self, t: float, x1: Vector, x2: Vector, xd: Vector, xd_dot: Vector, xd_ddot: Vector, z: Vector | None = None
    ) -> tuple[Vector, Vector]:
        s, bracket = self._equivalent(t, x1, x2, xd, xd_dot, xd_ddot)
        return -b_inverse_times(self.model, x1, x2, t, bracket + self.eta * self.psi(s)), s


class STNTSMC(_SurfaceLaw):
    """ST-NTSMC (28)-(30): u = u_eq + u_STW.

    u_eq = −b⁻¹[f − ẍ₁d + β₁ε̇ + β₂A] (29) and, in the convention that gives the
    closed loop (32) ṡ = −k₁|s|^½ sign(s) + z + d, ż = −k₂ sign(s):

        u_STW = −b⁻¹(k₁|s|^½ sign(s) − z),   ż = −k₂ sign(s).

    The printed (30) writes `+ z`; substituted into (31) it yields ṡ = … − z + d
    with ż = −k₂ sign(s), a positive feedback of the integral state, not (32).
    The z returned by the simulator is the z of (32).
    """

    name = "st-ntsmc"

    def __init__(
        self,
        model: SecondOrderModel,
        beta1: ArrayLike = _DEFAULTS["beta1"],
        beta2: ArrayLike = _DEFAULTS["beta2"],
        alpha: float = _DEFAULTS["alpha"],
        lam: float = _DEFAULTS["lambda"],
        k1: ArrayLike = _DEFAULTS["k1"],
        k2: ArrayLike = _DEFAULTS["k2"],
        eps_guard: float = EPS_GUARD_DEFAULT,
    ) -> None:
        super().__init__(model, beta1, beta2, alpha, lam, eps_guard)
        self.k1: Vector = _gain("k1", k1, self.n)
        self.k2: Vector = _gain("k2", k2, self.n)

    def control(
        self, t: float, x1: Vector, x2: Vector, xd: Vector, xd_dot: Vector, xd_ddot: Vector, z: Vector
    ) -> tuple[Vector, Vector]:
        s, bracket = self._equivalent(t, x1, x2, xd, xd_dot, xd_ddot)
        stw = self.k1 * np.sqrt(np.abs(s)) * np.sign(s) - z
        return -b_inverse_times(self.model, x1, x2, t, bracket + stw), s

    def z_update(self, Ts: float, s: Vector, z: Vector) -> Vector:
        """Forward Euler of ż = −k₂ sign(s) over one sample."""
        return z - Ts * self.k2 * np.sign(s)


class CTSMC:
    """C-TSMC of Yu et al. (52), the paper's baseline, for a general model (1).

    s = e + β sig(ė)^γ and
    u = b⁻¹[−f + ẍ₁d − β⁻¹γ⁻¹ sig(ė)^(2−γ) − η₁ s − η₂ sig(s)^φ],
    which for the arm (f = −M₀⁻¹(C₀+G₀), b = M₀⁻¹) is exactly (52).
    Nominal closed loop: ṡ = −βγ|ė|^(γ−1)(η₁ s + η₂ sig(s)^φ).
    """

    name = "c-tsmc"

    def __init__(
        self,
        model: SecondOrderModel,
        beta: ArrayLike = _DEFAULTS["beta"],
        eta1: ArrayLike = _DEFAULTS["eta1"],
        eta2: ArrayLike = _DEFAULTS["eta2"],
        gamma: float = _DEFAULTS["gamma"],
        phi: float = _DEFAULTS["phi"],
    ) -> None:
        self.model = model
        self.n = model.n
        self.beta: Vector = _gain("beta", beta, self.n)
        self.eta1: Vector = _gain("eta1", eta1, self.n)
        self.eta2: Vector = _gain("eta2", eta2, self.n)
        self.gamma = float(_gain("gamma", gamma, self.n))
        self.phi = float(_gain("phi", phi, self.n))

    def control(
        self, t: float, x1: Vector, x2: Vector, xd: Vector, xd_dot: Vector, xd_ddot: Vector, z: Vector | None = None
    ) -> tuple[Vector, Vector]:
        e = x1 - xd
        de = x2 - xd_dot
        sig_g, sig_2g = sig_pair(de, self.gamma)
        s = e + self.beta * sig_g
        v = xd_ddot - sig_2g / (self.beta * self.gamma) - self.eta1 * s - self.eta2 * sig(s, self.phi)
        return b_inverse_times(self.model, x1, x2, t, v - self.model.f(x1, x2, t)), s

    def z_update(self, Ts: float, s: Vector, z: Vector) -> Vector:
        return z


def make_law(name: str | LawSpec, model: SecondOrderModel, **gains: object) -> Law:
    """Build a law of the registry by name (or its registry Law), with gains by their boundary keys (`lambda`, `k1`, …).

    Gains not given take the registry's defaults (ntsmc.registry.GAINS): Table 1 (ST-NTSMC (28)-(30), C-TSMC
    (52)) or ntsmc's NTSMC (20) defaults for η and φ, with the ST-NTSMC surface (3) of Table 1.
    ValueError names a gain the law does not take, or a bad value.
    """
    spec = get_law(name)
    unknown = sorted(set(gains) - set(spec.gains))
    if unknown:
        hint = " (λ is spelled lambda)" if "lam" in unknown else ""
        raise ValueError(
            f"{', '.join(unknown)} is not a gain of {spec.name}{hint}; its gains are {', '.join(spec.gains)}"
        )
    from ntsmc.actuator import ACTUATOR_KEYS, wrap  # τmax, anti-windup, discretisation (ntsmc.actuator)

    options = {k: gains.pop(k) for k in ACTUATOR_KEYS if k in gains}
    kw = python_kwargs(gains)
    if spec.family == "st-ntsmc":
        return wrap(STNTSMC(model, **kw), options)  # type: ignore[return-value]
    if spec.family == "ntsmc":
        return wrap(NTSMC(model, switching=spec.switching, **kw), options)  # type: ignore[return-value]
    return wrap(CTSMC(model, **kw), options)  # type: ignore[return-value]
