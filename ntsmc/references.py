"""Reference trajectories x₁d(t) with their first two derivatives (Assumption 3).

`SineReference` generalises the paper's (50); `TableReference` takes a sampled
trajectory; `CallableReference` wraps any user function.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

Vector = NDArray[np.float64]


class Reference(Protocol):
    """A twice continuously differentiable reference (Assumption 3)."""

    n: int

    def __call__(self, t: float) -> tuple[Vector, Vector, Vector]:
        """Return (x₁d, ẋ₁d, ẍ₁d) at time t."""
        ...


def _vec(name: str, value: ArrayLike, n: int | None = None) -> Vector:
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a scalar or a 1-D sequence, got shape {arr.shape}")
    if n is not None and arr.size == 1 and n > 1:
        arr = np.full(n, arr[0])
    if n is not None and arr.size != n:
        raise ValueError(f"{name} must have {n} entries, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr


@dataclass(frozen=True)
class SineReference:
    """q_d,i(t) = offset_i + amplitude_i · sin(ω t + phase_i).

    The defaults are the paper's (50): q₁d = 1 + 0.2 sin(0.5πt) and
    q₂d = 1 − 0.2 cos(0.5πt) = 1 + 0.2 sin(0.5πt − π/2).
    """

    offset: tuple[float, ...] = (1.0, 1.0)
    amplitude: tuple[float, ...] = (0.2, 0.2)
    omega: float = 0.5 * math.pi
    phase: tuple[float, ...] = (0.0, -0.5 * math.pi)
    n: int = field(init=False)

    def __post_init__(self) -> None:
        off = _vec("offset", self.offset)
        n = off.size
        amp = _vec("amplitude", self.amplitude, n)
        ph = _vec("phase", self.phase, n)
        if not (math.isfinite(self.omega) and self.omega >= 0.0):
            raise ValueError(f"omega must be finite and >= 0 rad/s, got {self.omega}")
        object.__setattr__(self, "offset", tuple(off.tolist()))
        object.__setattr__(self, "amplitude", tuple(amp.tolist()))
        object.__setattr__(self, "phase", tuple(ph.tolist()))
        object.__setattr__(self, "n", n)

    def __call__(self, t: float) -> tuple[Vector, Vector, Vector]:
        off = np.asarray(self.offset)
        amp = np.asarray(self.amplitude)
        arg = self.omega * t + np.asarray(self.phase)
        w = self.omega
        return off + amp * np.sin(arg), amp * w * np.cos(arg), -amp * w * w * np.sin(arg)


class CallableReference:
    """Wraps a user function t -> (x₁d, ẋ₁d, ẍ₁d)."""

    def __init__(self, fn: Callable[[float], tuple[ArrayLike, ArrayLike, ArrayLike]], n: int) -> None:
        if n < 1:
            raise ValueError(f"n must be >= 1, got {n}")
        self._fn = fn
        self.n = n

    def __call__(self, t: float) -> tuple[Vector, Vector, Vector]:
        qd, vd, ad = self._fn(t)
        return _vec("x1d", qd, self.n), _vec("x1d_dot", vd, self.n), _vec("x1d_ddot", ad, self.n)


class TableReference:
    """A sampled reference: rows of times with x₁d (and optionally ẋ₁d, ẍ₁d).

    Missing derivatives are taken from a cubic spline through the samples
    (twice continuously differentiable, as Assumption 3 requires). Outside the
    table the reference is held at its end values with zero derivatives.
    """

    def __init__(
        self,
        t: ArrayLike,
        qd: ArrayLike,
        qd_dot: ArrayLike | None = None,
        qd_ddot: ArrayLike | None = None,
    ) -> None:
        from scipy.interpolate import CubicSpline  # deferred: SciPy is slow to import

        tt = np.asarray(t, dtype=float)
        q = np.asarray(qd, dtype=float)
        if q.ndim == 1:
            q = q[:, None]
        if tt.ndim != 1 or tt.size < 4:
            raise ValueError(f"t must be a 1-D array of at least 4 samples, got shape {tt.shape}")
        if np.any(np.diff(tt) <= 0):
            raise ValueError("t must be strictly increasing")
        if q.shape[0] != tt.size:
            raise ValueError(f"qd must have one row per time sample ({tt.size}), got {q.shape[0]}")
        self.n = q.shape[1]
        self._t0, self._t1 = float(tt[0]), float(tt[-1])
        self._spline = CubicSpline(tt, q, axis=0, bc_type="natural")
        self._vd = None if qd_dot is None else CubicSpline(tt, np.asarray(qd_dot, float).reshape(tt.size, -1), axis=0)
        self._ad = None if qd_ddot is None else CubicSpline(tt, np.asarray(qd_ddot, float).reshape(tt.size, -1), axis=0)

    def __call__(self, t: float) -> tuple[Vector, Vector, Vector]:
        tc = min(max(t, self._t0), self._t1)
        q = self._spline(tc)
        if t != tc:
            zero = np.zeros(self.n)
            return q, zero, zero
        v = self._spline(tc, 1) if self._vd is None else self._vd(tc)
        a = self._spline(tc, 2) if self._ad is None else self._ad(tc)
        return q, np.asarray(v, float), np.asarray(a, float)
