"""The time bounds of the paper's theorems along one run, each with its premise, and the matched perturbation.

Tran & Kang (2015), evaluated on a simulated run (a SimulationResult) of the paper scenario (50)-(51):

* Theorem 9 (46): ST-NTSMC's s_i reaches 0 by T = 2V^½(0)/κ, V of (35)-(36) and κ of (44), if the
  perturbation satisfies |d| ≤ δ|s|^½ (33) with (34) for δ (`time_bounds`, per joint from (s_i(0), z_i(0))).
* Theorem 4 (6), as derived (ntsmc.gains.theorem4_time_bound): once s ≡ 0 from t_r (the sliding motion (5)),
  ε reaches 0 within T_s of t_r (`time_bounds`, t_r measured).
* Theorem 7 (27): NTSMC (20) reaches s = 0 by T_r ≤ ‖s(0)‖/(λ_min(η) − D̄) if max_i |d_i| ≤ D̄ (2)
  (`theorem7_bounds`), with D̄ the sup along the run of the matched perturbation d = M(q)⁻¹(τ_d + F) of
  (47)-(49) (`matched_perturbation_sup`).

Each bound is a record {"theorem", "row" (the signal it bounds: "s" or "e"), "t" (s; None when infinite),
"label", "what", "premise"}, beside the measured reaching time. The closed forms are ntsmc.gains';
this module applies them to a run. Pure functions: nothing here simulates.
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

from ntsmc.gains import delta_max_34, theorem4_time_bound, theorem7_reaching_bound, theorem9_time_bound
from ntsmc.linalg import inverse2
from ntsmc.metrics import REACH_TOL, reach_index
from ntsmc.plants import ArmParams
from ntsmc.registry import DISTURBANCE_AMPLITUDE, DISTURBANCE_FREQUENCY
from ntsmc.result import SimulationResult

THEOREM9_DELTA = 0.2  # the δ of (33) at which the theorem9-reaching check evaluates Table 1 (just below δ_max = 0.208)


def time_bounds(
    res: SimulationResult, gains: dict[str, Any], reach_tol: float = REACH_TOL, delta: float = THEOREM9_DELTA
) -> list[dict[str, Any]]:
    """The time bounds of Theorems 4 and 9 for an ST-NTSMC run, with their premises.

    Theorem 9 (46): s reaches 0 by T = 2V^½(0)/κ (35), (44) if |d| ≤ δ|s|^½ (33) with (34) for δ; per joint
    from (s_i(0), z_i(0)). Theorem 4 (6), as derived: once s = 0 at t_r, ε reaches 0 within T_s of t_r;
    t_r is the measured time from which max_i |s_i| ≤ reach_tol.
    """
    out: list[dict[str, Any]] = []
    k1, k2 = gains.get("k1"), gains.get("k2")
    if k1 is not None and k2 is not None:
        for j in range(res.s.shape[1]):
            k1j = float(k1[j]) if isinstance(k1, (list, tuple)) else float(k1)
            k2j = float(k2[j]) if isinstance(k2, (list, tuple)) else float(k2)
            T9 = theorem9_time_bound(float(res.s[0, j]), float(res.z[0, j]), k1j, k2j, delta)
            out.append(
                {
                    "theorem": "Theorem 9 (46)",
                    "row": "s",
                    "t": T9 if math.isfinite(T9) else None,
                    "label": f"Thm 9 bound, s{j + 1}",
                    "what": f"s{j + 1} reaches 0 by",
                    "premise": f"|d| ≤ δ|s|^½ (33) with δ = {delta:g} < δ_max(34) = "
                    f"{delta_max_34(k1j, k2j):.3g}; the paper's perturbation needs a far larger δ "
                    "(paper-assumptions)",
                }
            )
    i_r = reach_index(res.s, reach_tol)
    if i_r is not None:
        t_r = float(res.t[i_r])
        out.append(
            {
                "theorem": "measured",
                "row": "s",
                "t": t_r,
                "label": f"‖s‖∞ ≤ {reach_tol:g} from here",
                "what": f"max_i |s_i| ≤ {reach_tol:g} from",
                "premise": "measured reaching time t_r (the last time max_i |s_i| exceeds the band)",
            }
        )
        if all(gains.get(k) is not None for k in ("alpha", "beta1", "beta2", "lambda")):
            Ts = theorem4_time_bound(
                res.e[i_r], float(gains["alpha"]), gains["beta1"], gains["beta2"], float(gains["lambda"]), t0=t_r
            )
            out.append(
                {
                    "theorem": "Theorem 4 (6), closed form",
                    "row": "e",
                    "t": t_r + Ts if math.isfinite(Ts) else None,
                    "label": "Thm 4 bound: ε = 0",
                    "what": "ε reaches 0 by",
                    "premise": f"s ≡ 0 from t_r = {t_r:.3g} s (sliding motion (5)); bound T_s = {Ts:.3g} s from ε(t_r)",
                }
            )
    return out


def matched_perturbation_sup(res: SimulationResult) -> float:
    """max_i sup_t |d_i| along a run of the paper scenario, with d = M(q)⁻¹(τ_d(t) + F(q, q̇)) of (47)-(49).

    On the paper's arm (nominal model = true arm) this is the perturbation of (2) that enters ṡ of NTSMC (24).
    The expressions of ntsmc.plants.arm_terms, disturbance_49 and friction_49, evaluated for every sample at
    once (the same operations in the same order, libm's sin and cos, one LAPACK solve per sample).
    """
    p = ArmParams()
    m1, m2, l1, l2 = p.m1, p.m2, p.l1, p.l2
    q0, q1, qd0 = res.q[:, 0], res.q[:, 1], res.qdot[:, 0]

    def libm(fn: Callable[[float], float], x: np.ndarray) -> np.ndarray:
        return np.fromiter(map(fn, x.tolist()), dtype=float, count=x.size)

    c2 = libm(math.cos, q1)
    m11 = l2 * l2 * m2 + 2.0 * l1 * l2 * m2 * c2 + l1 * l1 * (m1 + m2)
    m12 = l2 * l2 * m2 + l1 * l2 * m2 * c2
    m22 = np.full_like(m11, l2 * l2 * m2)
    M = np.stack([np.stack([m11, m12], axis=-1), np.stack([m12, m22], axis=-1)], axis=-2)
    wt = DISTURBANCE_FREQUENCY * res.t
    rhs = np.stack(
        [
            DISTURBANCE_AMPLITUDE * libm(math.sin, wt) + (qd0 + 2.0 * libm(math.sin, q0)),
            DISTURBANCE_AMPLITUDE * libm(math.cos, 2.0 * wt) + 0.5 * libm(math.sin, q1),
        ],
        axis=-1,
    )
    d = (inverse2(M) @ rhs[..., None])[..., 0]  # the arm's M of (47) at every sample, by its adjugate
    return float(np.abs(d).max()) if d.size else 0.0


def theorem7_bounds(res: SimulationResult, eta: Any, reach_tol: float = REACH_TOL) -> list[dict[str, Any]]:
    """Theorem 7's reaching bound T_r ≤ ‖s(0)‖/(λmin(η) − D̄) (27) for an NTSMC run, D̄ its measured sup|d_i|."""
    dbar = matched_perturbation_sup(res)
    bound = theorem7_reaching_bound(res.s[0], eta, dbar)
    eta_min = min(eta) if isinstance(eta, (list, tuple)) else float(eta)
    out = [
        {
            "theorem": "Theorem 7 (27)",
            "row": "s",
            "t": bound if math.isfinite(bound) else None,
            "label": "Thm 7 bound: s = 0",
            "what": "s reaches 0 by",
            "premise": f"max_i |d_i| ≤ D̄ (2), with D̄ = {dbar:.3g} the sup along this run (d = M⁻¹(τ_d + F)), "
            f"λmin(η) = {eta_min:.3g} > D̄",
        }
    ]
    i_r = reach_index(res.s, reach_tol)
    if i_r is not None:
        out.append(
            {
                "theorem": "measured",
                "row": "s",
                "t": float(res.t[i_r]),
                "label": f"‖s‖∞ ≤ {reach_tol:g} from here",
                "what": f"max_i |s_i| ≤ {reach_tol:g} from",
                "premise": "measured reaching time (the last time max_i |s_i| exceeds the band)",
            }
        )
    return out
