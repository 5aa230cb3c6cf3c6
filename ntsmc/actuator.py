"""Actuator limits with anti-windup, and the implicit discretisation of the switching laws.

The Python oracle of docs/equations.md, "Actuator limits" and "Implicit discretisation",
written from the derivations there, independently of the C core
(fmu_src/core/ntsmc_actuator.c). Per joint i, with the closed loop (32) in the sampled
form s_{k+1} = s_k + Ts (ν_k + d̄_k):

* saturation (S1): τ_i = clamp(u_i, −τmax_i, τmax_i) for every law;
* the realised shortfall (S2): Δw = M₀⁻¹(τ − u), the part of the demanded s-acceleration
  the actuator did not deliver, and the box (S3) Z_i = Σ_j |(M₀⁻¹)_ij| τmax_j of every
  s-acceleration the actuator can deliver;
* the conditioned integrator (S4): the step of z_i is dropped when it has the sign
  opposite to Δw_i (it would deepen the saturation), and z is projected onto [−Z, Z];
* the implicit super-twisting step (I1)-(I4): ŝ_{k+1} = s_k + Ts(−k₁⌈ŝ_{k+1}⌋^½ + z_{k+1}),
  z_{k+1} = z_k − Ts k₂ σ, σ ∈ Sgn(ŝ_{k+1}), solved in closed form with the set-valued
  sign handled exactly (projection onto [−1, 1]), plus the perturbation estimate (I5)
  δ̂_k = δ̂_{k−1} + (s_k − ŝ_k)/(Ts g_k) that accumulates the residual between the measured and
  the predicted s as an error acceleration (g_k the linearised gain (I6') of the surface), and the
  exact zero-order-hold landing (I6): the error acceleration held over the sample that takes the
  nominal motion to ŝ_{k+1} on the surface (3) (zoh_accel), less δ̂_k;
* the implicit sign law (P1) for NTSMC (20): ψ = proj_[−1,1](s/(Ts η)), ŝ_{k+1} = s − Ts η ψ, with the
  same estimate (I5) and landing (I6).

The controller's state is `ActuatorState` (z, δ̂, ŝ, primed). With the defaults
(τmax = +inf, explicit) every law is exactly the one of ntsmc.laws.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ntsmc.linalg import b_inverse_times, nominal_inverse
from ntsmc.registry import ANTI_WINDUP, DISCRETISATION, GAINS

Vector = NDArray[np.float64]

ACTUATOR_KEYS = ("tau_max", "anti_windup", "discretisation")

__all__ = [
    "ACTUATOR_KEYS",
    "LANDING_GAIN_LIMIT",
    "ActuatedLaw",
    "ActuatorState",
    "conditioned_update",
    "implicit_sign",
    "implicit_sign_next",
    "implicit_st",
    "landing_loop",
    "saturate",
    "shortfall",
    "stiff_until",
    "z_box",
    "zoh_accel",
]


@dataclass(frozen=True)
class ActuatorState:
    """The discrete controller state at t_k: z (32), δ̂ (I5), the prediction ŝ_k (I3), primed."""

    z: Vector
    dhat: Vector
    spred: Vector
    primed: bool = False

    @classmethod
    def zero(cls, n: int) -> "ActuatorState":
        """The state before the first sample: everything 0, no prediction."""
        return cls(np.zeros(n), np.zeros(n), np.zeros(n), False)


def saturate(u: Vector, tau_max: Vector) -> Vector:
    """(S1) τ_i = clamp(u_i, −τmax_i, τmax_i); τmax_i = +inf leaves u_i as it is."""
    return np.array([t if ui > t else (-t if ui < -t else ui) for ui, t in zip(u.tolist(), tau_max.tolist())])


def shortfall(Minv: NDArray[np.float64], tau: Vector, u: Vector) -> Vector:
    """(S2) Δw = M₀⁻¹(τ − u), summed over j in order."""
    d = tau - u
    n = len(d)
    return np.array([sum_ordered(float(Minv[i, j]) * float(d[j]) for j in range(n)) for i in range(n)])


def sum_ordered(terms: object) -> float:
    """A left-to-right sum (as the C loops add), starting from the first term."""
    it = iter(terms)  # type: ignore[call-overload]
    acc = float(next(it))
    for x in it:
        acc = acc + float(x)
    return acc


def z_box(Minv: NDArray[np.float64], tau_max: Vector) -> Vector:
    """(S3) Z_i = Σ_j |(M₀⁻¹)_ij| τmax_j, +inf as soon as one τmax_j is +inf."""
    n = len(tau_max)
    out = np.empty(n)
    for i in range(n):
        acc = 0.0
        for j in range(n):
            if tau_max[j] == math.inf:  # > 0 or +inf (checked): as the C core tests it
                acc = math.inf
                break
            acc = acc + abs(float(Minv[i, j])) * float(tau_max[j])
        out[i] = acc
    return out


def conditioned_update(z: Vector, step: Vector, dw: Vector, Z: Vector) -> Vector:
    """(S4) z⁺_i = clamp(z_i + c_i step_i, −Z_i, Z_i), c_i = 0 if step_i Δw_i < 0 else 1."""
    out = np.empty(len(z))
    for i in range(len(z)):
        st = 0.0 if step[i] * dw[i] < 0.0 else float(step[i])
        v = float(z[i]) + st
        out[i] = Z[i] if v > Z[i] else (-Z[i] if v < -Z[i] else v)
    return out


def implicit_st(s: float, z: float, Ts: float, k1: float, k2: float) -> tuple[float, float, float]:
    """The implicit super-twisting step (I1)-(I4) of one joint: (ŝ_{k+1}, z_{k+1}, ν_k).

    Solves ŝ = s + Ts(−k₁⌈ŝ⌋^½ + z⁺), z⁺ = z − Ts k₂ σ, σ ∈ Sgn(ŝ) exactly: with
    w = s + Ts z and θ = Ts² k₂, |w| ≤ θ gives ŝ = 0, σ = w/θ (the projection of w/θ onto
    [−1, 1]); otherwise σ = sign(w) and r = √|ŝ| is the positive root of
    r² + Ts k₁ r = |w| − θ, r = 2c/(Ts k₁ + √((Ts k₁)² + 4c)), c = |w| − θ (no cancellation).
    ν = −k₁ σ r + z⁺ is the s-acceleration that reaches ŝ from s in one step.
    """
    w = s + Ts * z
    th = Ts * Ts * k2
    if abs(w) <= th:
        sigma = w / th
        r = 0.0
        shat = 0.0
    else:
        sigma = 1.0 if w > 0.0 else -1.0
        a = Ts * k1
        c = abs(w) - th
        r = 2.0 * c / (a + math.sqrt(a * a + 4.0 * c))
        shat = sigma * (r * r)
    zp = z - Ts * k2 * sigma
    nu = -k1 * (sigma * r) + zp
    return shat, zp, nu


def sampled_gain(
    Ts: float, t: float, eps: Vector, beta1: Vector, beta2: Vector, alpha: float, lam: float, eps_guard: float
) -> Vector:
    """(I6') g_i = 1 + Ts/2 (β₁ᵢ + β₂ᵢ e^(−λt) r^(−α) max(0, 1 − 2α εᵢ²/r)), r = εᵀε floored at ε_g².

    ∂s_{k+1}/∂a_i for an s-acceleration a held over [t_k, t_k + Ts]: Ts g_i (the diagonal of
    Ts(I + Ts/2 (β₁ + β₂ ∂A/∂ε̇)), from (3) and (21)); where the floor is active the last factor is 1. The
    last factor is negative only for α > 1/2 and εᵢ²/r > 1/(2α), where it could make g_i = 0 (the command
    divides by g_i): there it counts as 0, so g_i ≥ 1 always.
    """
    n = len(eps)
    r = 0.0
    for i in range(n):
        r = r + float(eps[i]) * float(eps[i])
    floor = eps_guard * eps_guard
    floored = r < floor
    if floored:
        r = floor
    decay_ra = math.exp(-lam * t) * math.pow(r, -alpha)
    g = np.empty(n)
    for i in range(n):
        # the last factor counted where it is >= 0: below it (alpha > 1/2 only) g could reach 0, a division by 0
        shape = 1.0 if floored else max(0.0, 1.0 - 2.0 * alpha * (float(eps[i]) * float(eps[i])) / r)
        g[i] = 1.0 + 0.5 * Ts * (float(beta1[i]) + float(beta2[i]) * (decay_ra * shape))
    return g


ZOH_ITERATIONS = 100  # the safeguarded Newton of zoh_accel stops earlier: at a bracket of a few ulp


def zoh_accel(
    Ts: float,
    t: float,
    eps: Vector,
    deps: Vector,
    target: Vector,
    beta1: Vector,
    beta2: Vector,
    alpha: float,
    lam: float,
    eps_guard: float,
) -> Vector:
    """(I6) the error acceleration a, held over [t, t + Ts], that lands the nominal motion on s = target at t + Ts.

    Under ε̈ = a held, ε' = ε + Ts ε̇ + Ts² a/2 and ε̇' = (2/Ts)(ε' − ε) − ε̇, so the guarded surface (3) at
    t + Ts is s' = (2/Ts + β₁ + β₂ ρ) ε' − (2/Ts) ε − ε̇ with ρ = e^(−λ(t+Ts)) φ(‖ε'‖), φ(m) = max(m², ε_g²)^(−α).
    s' = target gives ε'_i = b_i/(c_i + β₂ᵢ ρ), b = target + (2/Ts)ε + ε̇, c = 2/Ts + β₁, and m = ‖ε'‖ is the one
    root of H(m) = m − ‖ε'(m)‖ (H' > 1 − 2α > 0 at every root): found by Newton safeguarded by bisection on
    [0, ‖b/c‖]. Then a_i = (2/Ts²)(target_i − (ε̇_i + (β₁ᵢ + β₂ᵢ ρ) p_i))/(c_i + β₂ᵢ ρ), p = ε + Ts ε̇.
    """
    n = len(eps)
    decay = math.exp(-lam * (t + Ts))
    floor = eps_guard * eps_guard
    inv = 2.0 / Ts
    b = [float(target[i]) + inv * float(eps[i]) + float(deps[i]) for i in range(n)]
    c = [inv + float(beta1[i]) for i in range(n)]
    b2 = [float(beta2[i]) for i in range(n)]

    def norm_w(m: float) -> tuple[float, float, float]:
        """(‖ε'(m)‖, ρ(m), d‖ε'‖/dm)."""
        r = m * m
        floored = r < floor
        rho = decay * math.pow(floor if floored else r, -alpha)
        acc = 0.0
        dacc = 0.0
        for i in range(n):
            den = c[i] + b2[i] * rho
            w = b[i] / den
            acc = acc + w * w
            dacc = dacc + (w * w) * (b2[i] * rho / den)
        nw = math.sqrt(acc)
        if floored or nw == 0.0:
            return nw, rho, 0.0
        return nw, rho, (2.0 * alpha / m) * (dacc / nw)

    lo = 0.0
    hi = 0.0
    for i in range(n):
        hi = hi + (b[i] / c[i]) * (b[i] / c[i])
    hi = math.sqrt(hi)
    m = hi
    for _ in range(ZOH_ITERATIONS):
        if not (hi - lo > 4e-16 * hi):
            break
        nw, _, dnw = norm_w(m)
        h = m - nw
        if h > 0.0:
            hi = m
        elif h < 0.0:
            lo = m
        else:
            break
        slope = 1.0 - dnw
        nxt = m - h / slope if slope > 0.0 else 0.5 * (lo + hi)
        m = nxt if lo < nxt < hi else 0.5 * (lo + hi)
    _, rho, _ = norm_w(m)
    a = np.empty(n)
    for i in range(n):
        p = float(eps[i]) + Ts * float(deps[i])
        drift = float(deps[i]) + (float(beta1[i]) + b2[i] * rho) * p  # the part of s' free of a, ρ at the landed error
        a[i] = (inv / Ts) * ((float(target[i]) - drift) / (c[i] + b2[i] * rho))
    return a


# (I8) the landing (I6) with the estimate (I5) converges for a loop gain b in (0, 4/3), b an eigenvalue of M⁻¹M₀
LANDING_GAIN_LIMIT = 4.0 / 3.0


def landing_loop(b: float) -> NDArray[np.float64]:
    """(I8) the map (s_k, Ts δ̂_k) → (s_k+1, Ts δ̂_k+1) of the projection branch under a loop gain b.

    In the scalar loop s_{k+1} = s_k + Ts(b ν_k + d̄_k) the plant delivers b times the commanded s-acceleration
    ν_k = a_k − δ̂_k (b = 1: the nominal model; for the arm b is an eigenvalue of M⁻¹M₀, nominal over true
    inertia). In the branch (I2) the landing plans ŝ = 0, a_k = −s_k/Ts, and (I5) reads δ̂_k+1 = δ̂_k + (s_k+1 −
    ŝ_k+1)/Ts. Its characteristic polynomial is μ² − 2(1 − b)μ + (1 − b): both roots lie inside the unit
    circle if and only if 0 < b < 4/3 (Jury: b > 0, 4 − 3b > 0, |1 − b| < 1), and at b = 4/3 one root is −1, a
    period-2 oscillation.
    """
    return np.array([[1.0 - b, -b], [1.0 - b, 1.0 - b]])


def stiff_until(Ts: float, beta1: Vector, beta2: Vector, alpha: float, lam: float, eps_guard: float) -> float:
    """(I9) the end of the stiff phase: the time after which x_i = Ts(β₁ᵢ + β₂ᵢ e^(−λt) ε_g^(−2α)) ≤ 2 on every joint.

    Below the floor ε_g the guarded surface (3) is linear, s = ε̇ + K ε with K_i = β₁ᵢ + β₂ᵢ e^(−λt) ε_g^(−2α),
    the largest K at time t. Landing s = 0 at each sample (I6) under a held acceleration maps ε_k to
    ε_k+1 = ε_k (2 − x)/(2 + x'), x = Ts K(t), x' = Ts K(t + Ts): for x > 2 the sampled error alternates in sign.
    The phase ends at
    t = ln(Ts β₂ᵢ ε_g^(−2α)/(2 − Ts β₁ᵢ))/λ (0 if that is negative; +inf if Ts β₁ᵢ ≥ 2, where it never ends).
    """
    out = 0.0
    for b1, b2 in zip(np.asarray(beta1, dtype=float).tolist(), np.asarray(beta2, dtype=float).tolist()):
        room = 2.0 - Ts * b1
        if room <= 0.0:
            return math.inf
        out = max(out, math.log(Ts * b2 * eps_guard ** (-2.0 * alpha) / room) / lam)
    return out


def implicit_sign(s: Vector, eta: Vector, Ts: float) -> Vector:
    """(P1) the implicit sign law of (20): ψ_i = proj_[−1,1](s_i/(Ts η_i)), so that η ψ = η Sgn(ŝ_{k+1})."""
    r = s / (Ts * eta)
    return np.clip(r, -1.0, 1.0)


def implicit_sign_next(s: Vector, eta: Vector, Ts: float) -> Vector:
    """(P1) the s it plans: ŝ = s − Ts η ψ, exactly 0 where |s| ≤ Ts η (the projection branch)."""
    out = np.empty(len(s))
    for i in range(len(s)):
        r = float(s[i]) / (Ts * float(eta[i]))
        if -1.0 <= r <= 1.0:
            out[i] = 0.0
        else:
            out[i] = float(s[i]) - Ts * float(eta[i]) * (1.0 if r > 0.0 else -1.0)
    return out


class ActuatedLaw:
    """A law of ntsmc.laws behind an actuator: τmax (S1), anti-windup (S4), discretisation (I), (P1).

    `control_step(Ts, t, x1, x2, xd, xd_dot, xd_ddot, state)` returns
    (τ, s, z_k, state_{k+1}); the simulator records z_k of the state at t_k. Attributes
    not defined here are those of the wrapped law.
    """

    def __init__(self, law: object, tau_max: object, anti_windup: object, discretisation: object) -> None:
        self._law = law
        n = int(law.n)  # type: ignore[attr-defined]
        tm = GAINS["tau_max"].coerce(tau_max, n)
        self.tau_max: Vector = np.array(tm, dtype=float)
        self.anti_windup = float(GAINS["anti_windup"].coerce(anti_windup, n))  # type: ignore[arg-type]
        self.discretisation = float(GAINS["discretisation"].coerce(discretisation, n))  # type: ignore[arg-type]
        self.name = law.name  # type: ignore[attr-defined]
        self.model = law.model  # type: ignore[attr-defined]
        self.n = n
        self.limited = bool(np.any(np.isfinite(self.tau_max)))
        self.implicit = self.discretisation == DISCRETISATION.index("implicit")
        self.conditioned = self.anti_windup == ANTI_WINDUP.index("conditioned")
        family = "st" if self.name == "st-ntsmc" else ("sign" if self.name == "ntsmc-sign" else "other")
        if self.implicit and family == "other":
            raise ValueError(f"discretisation = implicit is defined for st-ntsmc and ntsmc-sign, not for {self.name}")
        self.family = family

    def __getattr__(self, name: str) -> object:
        if name == "_law":
            raise AttributeError(name)
        return getattr(self._law, name)

    def initial_state(self) -> ActuatorState:
        return ActuatorState.zero(self.n)

    def z_of(self, state: ActuatorState) -> Vector:
        return state.z

    def control(
        self, t: float, x1: Vector, x2: Vector, xd: Vector, xd_dot: Vector, xd_ddot: Vector, z: Vector
    ) -> tuple[Vector, Vector]:
        """(τ, s) from z alone, as ntsmc_control: the explicit switching term (it has no Ts) and the limit."""
        n = self.n
        st = ActuatorState(np.asarray(z, dtype=float), np.zeros(n), np.zeros(n), False)
        law = ActuatedLaw(self._law, self.tau_max, self.anti_windup, 0.0) if self.implicit else self
        tau, s, _, _ = law.control_step(1.0, t, x1, x2, xd, xd_dot, xd_ddot, st, need_next=False)
        return tau, s

    def control_step(
        self,
        Ts: float,
        t: float,
        x1: Vector,
        x2: Vector,
        xd: Vector,
        xd_dot: Vector,
        xd_ddot: Vector,
        state: ActuatorState,
        need_next: bool = True,
    ) -> tuple[Vector, Vector, Vector, ActuatorState]:
        """One sample: the applied τ_k, s_k, z_k and the state at t_{k+1}."""

        law = self._law
        z = state.z
        shat = zp = dhat = gain = None
        if self.family == "other":
            u, s = law.control(t, x1, x2, xd, xd_dot, xd_ddot, z)  # type: ignore[attr-defined]
        else:
            s, bracket = law._equivalent(t, x1, x2, xd, xd_dot, xd_ddot)  # type: ignore[attr-defined]
            if self.implicit:
                # (I5) the residual of the last prediction, as an error acceleration through the gain (I6');
                # (I1)-(I4) or (P1) the next s planned, ŝ; (I6) the held acceleration that lands the nominal
                # motion on ŝ, less the estimate δ̂
                sp_ = law.surface_params  # type: ignore[attr-defined]
                eps, deps = x1 - xd, x2 - xd_dot
                gain = sampled_gain(Ts, t, eps, sp_.beta1, sp_.beta2, sp_.alpha, sp_.lam, sp_.eps_guard)
                dhat = state.dhat + (s - state.spred) / (Ts * gain) if state.primed else state.dhat.copy()
                if self.family == "st":
                    res = [
                        implicit_st(float(s[i]), float(z[i]), Ts, float(law.k1[i]), float(law.k2[i]))
                        for i in range(self.n)
                    ]  # type: ignore[attr-defined]
                    shat = np.array([r[0] for r in res])
                    zp = np.array([r[1] for r in res])
                else:
                    shat = implicit_sign_next(s, law.eta, Ts)  # type: ignore[attr-defined]
                    zp = z
                a = zoh_accel(Ts, t, eps, deps, shat, sp_.beta1, sp_.beta2, sp_.alpha, sp_.lam, sp_.eps_guard)
                v = (law.model.f(x1, x2, t) - xd_ddot) - (a - dhat)  # type: ignore[attr-defined]
            else:
                if self.family == "st":
                    sw = law.k1 * np.sqrt(np.abs(s)) * np.sign(s) - z  # type: ignore[attr-defined]
                else:  # ntsmc-sign
                    sw = law.eta * np.sign(s)  # type: ignore[attr-defined]
                v = bracket + sw
            u = -b_inverse_times(law.model, x1, x2, t, v)  # type: ignore[attr-defined]
        tau = saturate(u, self.tau_max) if self.limited else u
        if not need_next:
            return tau, s, z, state
        if self.family == "other" or (self.family == "sign" and not self.implicit):
            return tau, s, z, state
        if self.limited and self.conditioned:
            # M₀ was accepted by the law's f (ntsmc.linalg.nominal_solve); its inverse in the C core's order
            Minv = nominal_inverse(law.model.b_inv(x1, x2, t))  # type: ignore[attr-defined]
            dw = shortfall(Minv, tau, u)
            Z = z_box(Minv, self.tau_max)
        else:
            dw = Z = None
        if not self.implicit:
            step = -Ts * law.k2 * np.sign(s)  # type: ignore[attr-defined]
            zn = conditioned_update(z, step, dw, Z) if dw is not None else z + step
            return tau, s, z, ActuatorState(zn, state.dhat, state.spred, True)
        assert shat is not None and zp is not None and dhat is not None
        if dw is not None:
            zn = conditioned_update(z, zp - z, dw, Z)
            dn = conditioned_update(dhat, np.zeros(self.n), np.zeros(self.n), Z)
            sp = shat + Ts * (gain * dw)
        else:
            zn, dn, sp = zp, dhat, shat
        return tau, s, z, ActuatorState(zn, dn, sp, True)

    def z_update(self, Ts: float, s: Vector, z: Vector) -> Vector:
        """The explicit, unconditioned update of ntsmc.laws (the simulator uses control_step)."""
        return self._law.z_update(Ts, s, z)  # type: ignore[attr-defined]


def wrap(law: object, options: dict[str, object]) -> object:
    """`law` behind the actuator options (registry keys tau_max, anti_windup, discretisation), or `law` itself
    when they are all at their defaults (no limit, explicit): then every result is the law's own, bit for bit."""
    n = int(law.n)  # type: ignore[attr-defined]
    tm = GAINS["tau_max"].coerce(options.get("tau_max", math.inf), n)
    disc = GAINS["discretisation"].coerce(options.get("discretisation", 0.0), n)
    aw = GAINS["anti_windup"].coerce(options.get("anti_windup", GAINS["anti_windup"].default), n)
    if all(math.isinf(v) for v in tm) and disc == 0.0:  # type: ignore[union-attr]
        return law
    return ActuatedLaw(law, tm, aw, disc)
