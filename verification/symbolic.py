"""CasADi SX definitions the checks derive from: system (1), surface (3), the laws.

Everything here is built from the *definitions* only. Derivatives are taken by
CasADi's algorithmic differentiation (``jtimes``) along the vector field of
(1), never copied from the paper; the printed formulas the checks compare
against are kept separate (``printed_A_21``) and are written exactly as
printed, including the factor ``x`` of (21).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class SurfaceSX:
    """Symbols and expressions of the surface (3) for n joints.

    ``w`` is the terminal term e^(−λt)(εᵀε)^(−α)ε, ``s`` the surface,
    ``A`` = dw/dt along ε̇ (derived by jtimes over (t, ε)), ``sdot`` = ds/dt
    along (1, ε̇, ε̈) (derived by jtimes over (t, ε, ε̇)).
    """

    n: int
    t: ca.SX
    eps: ca.SX
    deps: ca.SX
    ddeps: ca.SX
    beta1: ca.SX
    beta2: ca.SX
    alpha: ca.SX
    lam: ca.SX
    eps_guard: ca.SX | None
    w: ca.SX
    s: ca.SX
    A: ca.SX
    sdot: ca.SX

    @property
    def params(self) -> list[ca.SX]:
        return [self.beta1, self.beta2, self.alpha, self.lam]


def terminal_term(t: ca.SX, eps: ca.SX, alpha: ca.SX, lam: ca.SX, r: ca.SX | None = None) -> ca.SX:
    """e^(−λt) r^(−α) ε with r = εᵀε (or the given r, e.g. a guarded one)."""
    if r is None:
        r = ca.dot(eps, eps)
    return ca.exp(-lam * t) * r ** (-alpha) * eps


@lru_cache(maxsize=None)
def surface_sx(n: int, guard: bool = False) -> SurfaceSX:
    """Surface (3) and its derivatives for n joints.

    guard=True builds the surface with r replaced by max(r, ε_g²) (the rule of
    docs/equations.md) with a symbol ``eps_guard``; its derivative is again taken
    by AD, so the guarded A is the exact derivative of the guarded surface,
    whichever branch is active.
    """
    t = ca.SX.sym("t")
    eps = ca.SX.sym("eps", n)
    deps = ca.SX.sym("deps", n)
    ddeps = ca.SX.sym("ddeps", n)
    beta1 = ca.SX.sym("beta1", n)
    beta2 = ca.SX.sym("beta2", n)
    alpha = ca.SX.sym("alpha")
    lam = ca.SX.sym("lam")
    r = ca.dot(eps, eps)
    eg = ca.SX.sym("eps_guard") if guard else None
    if eg is not None:
        r = ca.fmax(r, eg * eg)
    w = terminal_term(t, eps, alpha, lam, r)
    s = deps + beta1 * eps + beta2 * w
    A = ca.jtimes(w, ca.vertcat(t, eps), ca.vertcat(1, deps))
    sdot = ca.jtimes(s, ca.vertcat(t, eps, deps), ca.vertcat(1, deps, ddeps))
    return SurfaceSX(n, t, eps, deps, ddeps, beta1, beta2, alpha, lam, eg, w, s, A, sdot)


def printed_A_21(S: SurfaceSX, x: ca.SX | float) -> ca.SX:
    """(21) exactly as printed, with its factor x in the middle term.

    A = (−λ)e^(−λt)(εᵀε)^(−α)ε + e^(−λt)(−2α) x (εᵀε)^(−α−1)(εᵀε̇)ε + e^(−λt)(εᵀε)^(−α)ε̇
    """
    e, de, a, lam, t = S.eps, S.deps, S.alpha, S.lam, S.t
    r = ca.dot(e, e)
    decay = ca.exp(-lam * t)
    return (
        (-lam) * decay * r ** (-a) * e
        + decay * (-2 * a) * x * r ** (-a - 1) * ca.dot(e, de) * e
        + decay * r ** (-a) * de
    )


def printed_A_terms(S: SurfaceSX) -> ca.SX:
    """Absolute sizes of the three terms of (21) (x = 1), per component: the scale of a residual."""
    e, de, a, lam, t = S.eps, S.deps, S.alpha, S.lam, S.t
    r = ca.dot(e, e)
    decay = ca.exp(-lam * t)
    return decay * (
        lam * r ** (-a) * ca.fabs(e)
        + 2 * a * r ** (-a - 1) * ca.fabs(ca.dot(e, de)) * ca.fabs(e)
        + r ** (-a) * ca.fabs(de)
    )


def function(name: str, inputs: list[ca.SX], outputs: list[ca.SX]) -> ca.Function:
    """A CasADi Function of SX expressions (no code generation: evaluated by the SX virtual machine)."""
    return ca.Function(name, inputs, outputs)


def batch(fn: ca.Function, *columns: Array) -> list[Array]:
    """Evaluate fn on N points at once (fn.map): each input is (N, k) or (N,); outputs are (N, m)."""
    N = columns[0].shape[0]
    mapped = fn.map(N)
    args = [np.atleast_2d(np.asarray(c, dtype=float).reshape(N, -1)).T for c in columns]
    res = mapped(*args)
    if not isinstance(res, (list, tuple)):
        res = [res]
    return [np.asarray(r).T for r in res]


@lru_cache(maxsize=None)
def arm_sx() -> tuple[ca.Function, ca.Function]:
    """The two-link arm of (47)-(49), written here from the printed (48)-(49).

    Returns (terms, disturbance): terms(q, qdot, p) -> (M, C, G) with
    p = (m1, m2, l1, l2, g); disturbance(t, q, qdot, qddot, p) -> (d, ḋ) with
    d = M⁻¹(τ_d + F), the d of (1) when the controller's nominal model is the
    true arm, and ḋ its time derivative along (q̇, q̈) (AD by jtimes).
    """
    q = ca.SX.sym("q", 2)
    qd = ca.SX.sym("qdot", 2)
    p = ca.SX.sym("p", 5)
    m1, m2, l1, l2, g = (p[i] for i in range(5))
    c1, c2, s2 = ca.cos(q[0]), ca.cos(q[1]), ca.sin(q[1])
    c12 = ca.cos(q[0] + q[1])
    M = ca.vertcat(
        ca.horzcat(l2**2 * m2 + 2 * l1 * l2 * m2 * c2 + l1**2 * (m1 + m2), l2**2 * m2 + l1 * l2 * m2 * c2),
        ca.horzcat(l2**2 * m2 + l1 * l2 * m2 * c2, l2**2 * m2),
    )
    C = ca.vertcat(
        -m2 * l1 * l2 * s2 * qd[1] ** 2 - 2 * m2 * l1 * l2 * s2 * qd[0] * qd[1], m2 * l1 * l2 * s2 * qd[0] ** 2
    )
    G = ca.vertcat(m2 * l2 * g * c12 + (m1 + m2) * l1 * g * c1, m2 * l2 * g * c12)
    terms = ca.Function("arm_terms", [q, qd, p], [M, C, G])
    t = ca.SX.sym("t")
    F = ca.vertcat(qd[0] + 2 * ca.sin(q[0]), 0.5 * ca.sin(q[1]))
    tau_d = ca.vertcat(0.2 * ca.sin(t), 0.2 * ca.cos(2 * t))
    d = ca.solve(M, tau_d + F)
    qdd = ca.SX.sym("qddot", 2)
    d_dot = ca.jtimes(d, ca.vertcat(t, q, qd), ca.vertcat(1, qd, qdd))
    return terms, ca.Function("arm_disturbance", [t, q, qd, qdd, p], [d, d_dot])
