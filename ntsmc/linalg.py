"""The one n×n solver of the Python oracle: the 2×2 closed form and the Cholesky factorisation.

The C sources share theirs in fmu_src/core/ntsmc_linalg.h; every function here performs the same operations in
the same order on Python floats (IEEE doubles, sqrt correctly rounded in both), so the oracle's f = −M₀⁻¹h₀
of (1), (47)-(48) and the chain's q̈ are the C core's to the bit, and a refused matrix is refused with the C
core's message (ntsmc_nominal_check).

One rule decides whether an inertia M is solved with, at every n (docs/equations.md, "Nominal model"): every
entry finite, |M_ij − M_ji| ≤ SYM_TOL max|M| (symmetric), and every Cholesky pivot d_j > PIVOT_TOL M_jj and
d_j > 0 (positive definite and not singular to working precision). The laws need b = M₀⁻¹ of Assumption 1; a
physical inertia is symmetric positive definite, and an M₀ that is not is a model error the controller refuses
rather than a matrix it inverts. numpy's LAPACK routines are not used: they fuse multiply-adds and sum in
blocks, and round differently from the C loops.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ntsmc.errors import NotPositiveDefinite

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


class InputGain(Protocol):
    """What b_inverse_times needs of a model of (2): its input gain b(x, t) (and, optionally, b_inv)."""

    def b(self, x1: Vector, x2: Vector, t: float) -> Matrix: ...


__all__ = [
    "NotPositiveDefinite",
    "PIVOT_TOL",
    "SYM_TOL",
    "cholesky_factor",
    "cholesky_inverse",
    "cholesky_solve",
    "cholesky_substitute",
    "inverse2",
    "nominal_inverse",
    "nominal_solve",
    "b_inverse_times",
    "solve2",
    "sum_in_order",
]

# The tolerances of the rule, NTSMC_LA_SYM_TOL and NTSMC_LA_PIVOT_TOL of ntsmc_linalg.h: an entry pair
# differing by more than 1e-12 max|M| is a model error, not the few ulp of an assembly in another order; a
# pivot at or below 1e-14 M_jj is a condition number near 1e14, where a solve keeps no digit.
SYM_TOL = 1e-12
PIVOT_TOL = 1e-14


def _entries(M: ArrayLike) -> tuple[int, list[list[float]]]:
    """(n, the rows of M as Python floats) for a square M."""
    a = np.asarray(M, dtype=float)
    if a.ndim != 2 or a.shape[0] != a.shape[1] or a.shape[0] < 1:
        raise ValueError(f"M must be a square n×n matrix with n ≥ 1, got shape {a.shape}")
    return a.shape[0], a.tolist()


def _refusal(n: int, m: list[list[float]], why: str, i: int, j: int, what: str, sym: str) -> NotPositiveDefinite:
    """The exception of a refusal, with ntsmc_la_message's text (C's %g and %.17g, which Python's % shares)."""
    if why == "finite":
        return NotPositiveDefinite("%s %s[%d,%d] = %g is not finite" % (what, sym, i + 1, j + 1, m[i][j]))
    if why == "symmetric":
        fmt = (
            "%s %s (%d x %d) is not symmetric: %s[%d,%d] = %.17g but %s[%d,%d] = %.17g; "
            "%s must be symmetric positive definite"
        )
        args: tuple[object, ...] = (what, sym, n, n, sym, i + 1, j + 1, m[i][j], sym, j + 1, i + 1, m[j][i], sym)
    else:
        fmt = (
            "%s %s (%d x %d) is singular or not positive definite (Cholesky pivot %d <= %g %s[%d,%d]); "
            "%s must be symmetric positive definite"
        )
        args = (what, sym, n, n, i + 1, PIVOT_TOL, sym, i + 1, i + 1, sym)
    return NotPositiveDefinite(fmt % args)


def cholesky_factor(M: ArrayLike, what: str = "the nominal inertia", sym: str = "M0") -> list[list[float]]:
    """L (lower triangular, rows) with M = LLᵀ, from M's lower triangle, after the rule's checks, in the order of
    ntsmc_la_cholesky. NotPositiveDefinite (a ValueError) naming the first entry or pivot that fails, the matrix
    called `what` `sym` in the message."""
    n, m = _entries(M)
    scale = 0.0
    for i in range(n):
        for j in range(n):
            v = m[i][j]
            if not math.isfinite(v):
                raise _refusal(n, m, "finite", i, j, what, sym)
            if abs(v) > scale:
                scale = abs(v)
    for i in range(n):
        for j in range(i):
            if abs(m[i][j] - m[j][i]) > SYM_TOL * scale:
                raise _refusal(n, m, "symmetric", i, j, what, sym)
    L = [[0.0] * n for _ in range(n)]
    for j in range(n):
        d = m[j][j]
        Lj = L[j]
        for k in range(j):
            d = d - Lj[k] * Lj[k]
        if not d > PIVOT_TOL * abs(m[j][j]) or not d > 0.0:
            raise _refusal(n, m, "pivot", j, j, what, sym)
        Lj[j] = math.sqrt(d)
        for i in range(j + 1, n):
            v = m[i][j]
            Li = L[i]
            for k in range(j):
                v = v - Li[k] * Lj[k]
            Li[j] = v / Lj[j]
    return L


def cholesky_substitute(L: list[list[float]], rhs: ArrayLike) -> Vector:
    """x with LLᵀ x = rhs: L y = rhs forward, then Lᵀ x = y backward, each sum left to right
    (ntsmc_la_cholesky_solve)."""
    b = np.asarray(rhs, dtype=float).tolist()
    n = len(b)
    x = [0.0] * n
    for i in range(n):
        v = b[i]
        for k in range(i):
            v = v - L[i][k] * x[k]
        x[i] = v / L[i][i]
    for i in range(n - 1, -1, -1):
        v = x[i]
        for k in range(i + 1, n):
            v = v - L[k][i] * x[k]
        x[i] = v / L[i][i]
    return np.array(x)


def cholesky_solve(M: ArrayLike, rhs: ArrayLike, what: str = "the nominal inertia", sym: str = "M0") -> Vector:
    """x with M x = rhs by M = LLᵀ at every n (ntsmc_la_spd_solve: the chain plant's q̈). NotPositiveDefinite as
    cholesky_factor."""
    return cholesky_substitute(cholesky_factor(M, what, sym), rhs)


def cholesky_inverse(L: list[list[float]]) -> Matrix:
    """M⁻¹ from the factor L of M, column j solving M x = e_j (ntsmc_la_cholesky_inverse)."""
    n = len(L)
    out = np.empty((n, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = 1.0
        out[:, j] = cholesky_substitute(L, e)
    return out


def solve2(M: ArrayLike, b: ArrayLike) -> Vector:
    """M⁻¹b of a 2×2 M by its explicit inverse (Cramer's rule, ntsmc_la_solve2), the two-joint arm's fast path:
    x₁ = (m₂₂b₁ − m₁₂b₂)/det, x₂ = (m₁₁b₂ − m₂₁b₁)/det, det = m₁₁m₂₂ − m₁₂m₂₁. No check: NaN where det is zero
    or not finite (the true arm (47) is then no longer finite; C's plant writes NaN there too)."""
    a = np.asarray(M, dtype=float)
    m11, m12, m21, m22 = float(a[0, 0]), float(a[0, 1]), float(a[1, 0]), float(a[1, 1])
    b1, b2 = float(b[0]), float(b[1])  # type: ignore[index]
    det = m11 * m22 - m12 * m21
    if det == 0.0 or not math.isfinite(det):
        return np.array([math.nan, math.nan])
    return np.array([(m22 * b1 - m12 * b2) / det, (m11 * b2 - m21 * b1) / det])


def inverse2(M: ArrayLike) -> Matrix:
    """M⁻¹ of a 2×2 M by its adjugate (ntsmc_la_inverse2; det M nonzero: M was accepted); M may be a stack of
    them (shape (..., 2, 2)), each inverted alone."""
    a = np.asarray(M, dtype=float)
    m11, m12, m21, m22 = a[..., 0, 0], a[..., 0, 1], a[..., 1, 0], a[..., 1, 1]
    det = m11 * m22 - m12 * m21
    return np.stack([np.stack([m22 / det, -m12 / det], axis=-1), np.stack([-m21 / det, m11 / det], axis=-1)], axis=-2)


def nominal_solve(M0: ArrayLike, h0: ArrayLike) -> Vector:
    """M₀⁻¹h₀ as the laws form it (f = −M₀⁻¹h₀ of (1), (48); ntsmc_la_nominal_solve): the rule's checks at every
    n, then the 2×2 closed form for two joints (the arm's arithmetic, `solve2`) and the Cholesky solve for any
    other n (one joint included: (h/√M)/√M). NotPositiveDefinite, with the controller's message, for an M₀
    the rule refuses."""
    L = cholesky_factor(M0)
    if len(L) == 2:
        return solve2(M0, h0)
    return cholesky_substitute(L, h0)


def nominal_inverse(M0: ArrayLike) -> Matrix:
    """M₀⁻¹ = b of (1) as the conditioned integrator (S2)-(S4) takes it (ntsmc_la_nominal_inverse): the rule's
    checks, then the adjugate for two joints and the Cholesky inverse for any other n. NotPositiveDefinite as
    nominal_solve."""
    L = cholesky_factor(M0)
    return inverse2(M0) if len(L) == 2 else cholesky_inverse(L)


def sum_in_order(terms: NDArray[np.float64]) -> NDArray[np.float64]:
    """Σ_j terms[..., j], added left to right from the first term: the C core's order. (numpy's sum adds eight or
    more terms pairwise, in another order, so that a chain of eight links would round differently.)"""
    acc = terms[..., 0]
    for j in range(1, terms.shape[-1]):
        acc = acc + terms[..., j]
    return acc


def b_inverse_times(model: InputGain, x1: Vector, x2: Vector, t: float, v: Vector) -> Vector:
    """b(x, t)⁻¹ v, using the model's own b⁻¹ when it supplies one (the arm: b⁻¹ = M₀).

    Every model with an inertia supplies b⁻¹ = M₀ and solves its f = −M₀⁻¹h₀ by ntsmc.linalg.nominal_solve, which
    refuses an M₀ that is not symmetric positive definite as the C core does. A model without b⁻¹ (the double
    integrator, b = gain·I) needs only b invertible (Assumption 1), of either sign, so its b is solved by LAPACK,
    not by the Cholesky factorisation: no C path shares that case."""
    b_inv = getattr(model, "b_inv", None)
    if b_inv is not None:
        return sum_in_order(b_inv(x1, x2, t) * v)  # not @: BLAS dgemv fuses multiply-adds
    return np.linalg.solve(model.b(x1, x2, t), v)
