"""Do the paper's own simulation terms (49) satisfy Assumption 2 and condition (33)?

Along the paper's closed loop (ST-NTSMC, Table 1, (47)-(51), nominal model = true arm) the
perturbation of (1) is d = M⁻¹(τ_d + F) (48)-(49). It does not vanish where s = 0, so (33)
|d| ≤ δ|s|^½ cannot hold for any δ. The established result that does cover a non-vanishing
d is the super-twisting algorithm with a Lipschitz perturbation (Moreno & Osorio 2012):
write d = ρ₁ + ρ₂ with |ρ₁| ≤ δ₁|s|^½ and |ρ̇₂| ≤ δ₂ (here ρ₁ = 0, ρ₂ = d, so z + d is the
new integral state and ż̄ = −k₂ sign(s) + ḋ).
"""

from __future__ import annotations

import math
from functools import lru_cache

import casadi as ca
import numpy as np
import z3

from ntsmc import gains
from ntsmc.plants import ArmPlant, TwoLinkArm
from ntsmc.scenarios import paper_scenario, run
from ntsmc.verification.conformance import guarded_functions
from ntsmc.verification.exact import decide, matmul, pd2, transpose
from ntsmc.verification.record import EvidenceError, Record, g3
from ntsmc.verification.symbolic import Array, arm_sx, batch

K1, K2 = 9.0, 5.0  # Table 1
ARM = (1.0, 1.0, 1.0, 1.0, 9.81)  # m1, m2, l1, l2, g of Section 4
STEADY_FROM = 2.0  # s; the reaching transient of the paper scenario is over by then (|s| < 1e-6 after it)
MODEL_REL_TOL = 1e-12  # this module's CasADi arm against ntsmc.plants.arm at the same states


@lru_cache(maxsize=1)
def _accel_fn() -> ca.Function:
    """q̈ of (47) from this module's own (48)-(49): M⁻¹(τ + τ_d + F − C − G)."""
    terms, _ = arm_sx()
    q, qd, tau, t, p = ca.SX.sym("q", 2), ca.SX.sym("qd", 2), ca.SX.sym("tau", 2), ca.SX.sym("t"), ca.SX.sym("p", 5)
    M, C, G = terms(q, qd, p)
    F = ca.vertcat(qd[0] + 2 * ca.sin(q[0]), 0.5 * ca.sin(q[1]))
    tau_d = ca.vertcat(0.2 * ca.sin(t), 0.2 * ca.cos(2 * t))
    return ca.Function("accel", [t, q, qd, tau, p], [ca.solve(M, tau + tau_d + F - C - G)])


def trajectory_perturbation() -> dict[str, Array]:
    """The paper scenario's trajectory (native engine) with d and ḋ at every sample (CasADi, AD for ḋ)."""

    res = run(paper_scenario(), "st-ntsmc", engine="native")
    N = res.t.size
    p = np.array(ARM)
    qdd = np.asarray(_accel_fn().map(N)(res.t[None, :], res.q.T, res.qdot.T, res.tau.T, p)).T
    _, dist = arm_sx()
    d, d_dot = (np.asarray(v).T for v in dist.map(N)(res.t[None, :], res.q.T, res.qdot.T, qdd.T, p))
    return {
        "t": res.t,
        "q": res.q,
        "qdot": res.qdot,
        "tau": res.tau,
        "s": res.s,
        "e": res.e,
        "edot": res.edot,
        "z": res.z,
        "qdd": qdd,
        "d": d,
        "d_dot": d_dot,
    }


# --- the trajectory validated before it is used as evidence
BETA1, BETA2, ALPHA, LAM, EPS_GUARD = 12.0, 10.0, 0.3, 3.0, 1e-9  # Table 1 and ntsmc's guard
TS = 1e-4  # the paper's sampling period
FINE_SUBSTEPS = 8  # RK4 substeps per sample of the independent re-integration (error ~8⁴ = 4096× smaller)
WINDOWS = tuple(float(k) for k in range(10))  # starts (s) of the re-integrated windows
WINDOW_SAMPLES = 1000  # 0.1 s each: 10 % of the run, spread over all of it
# RK4 at Ts against RK4 at Ts/8 over 1000 steps: truncation ~1e-16 rad, rounding ~1e-13; a real plant or integrator
# fault (a sign, a stage time, a coefficient) moves q by > 1e-8 within 0.1 s. 1e-10 rad / 1e-8 rad/s separate them.
STATE_TOL_Q, STATE_TOL_QDOT = 1e-10, 1e-8
REF_TOL = 1e-12  # rad: e and ė against this module's (50) (one rounding of sin/cos)
LAW_REL_TOL = 1e-10  # τ and s against the CasADi law, relative to the summed term sizes (as c-conformance)


@lru_cache(maxsize=1)
def _fine_window() -> ca.Function:
    """WINDOW_SAMPLES samples of the true arm with τ held per sample, each by FINE_SUBSTEPS RK4 steps (CasADi)."""
    accel = _accel_fn()
    x, tau, t, p = ca.SX.sym("x", 4), ca.SX.sym("tau", 2), ca.SX.sym("t"), ca.SX.sym("p", 5)
    h = TS / FINE_SUBSTEPS

    def f(tt: ca.SX, xx: ca.SX) -> ca.SX:
        return ca.vertcat(xx[2:], accel(tt, xx[:2], xx[2:], tau, p))

    y = x
    for j in range(FINE_SUBSTEPS):
        tj = t + j * h
        k1 = f(tj, y)
        k2 = f(tj + h / 2, y + h / 2 * k1)
        k3 = f(tj + h / 2, y + h / 2 * k2)
        k4 = f(tj + h, y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    step = ca.Function("fine_step", [x, tau, t, p], [y])
    return step.mapaccum("fine_window", WINDOW_SAMPLES)


def _reference_50(t: Array) -> tuple[Array, Array]:
    """(50) written here: q₁d = 1 + 0.2 sin(πt/2), q₂d = 1 − 0.2 cos(πt/2), and their derivatives."""
    w = 0.5 * math.pi
    qd = np.stack([1 + 0.2 * np.sin(w * t), 1 - 0.2 * np.cos(w * t)], axis=1)
    vd = np.stack([0.2 * w * np.cos(w * t), 0.2 * w * np.sin(w * t)], axis=1)
    return qd, vd


def validate_trajectory(T: dict[str, Array]) -> dict[str, object]:
    """The native trajectory checked independently of ntsmc before any number is read off it.

    * plant and integrator: from the recorded state at the start of each window, the recorded τ (held per
      sample) drives this module's own arm (48)-(49) through RK4 at Ts/8 (CasADi); q and q̇ at every sample of
      the window against the record;
    * reference and errors: e, ė against (50) as written here;
    * law: s and τ of ST-NTSMC at every 10th sample against the CasADi law of c-conformance (guarded surface,
      b = M⁻¹, f = −M⁻¹(C + G) from this module's arm) with the recorded z; z against Euler of ż = −k₂ sign s;
    * convergence: every sample finite and the run complete.

    Raises EvidenceError when a check fails (the trajectory is then no evidence); returns the accuracies.
    """

    t, q, qd, tau, s, z = T["t"], T["q"], T["qdot"], T["tau"], T["s"], T["z"]
    N = t.size
    if N != 100_001 or not all(np.all(np.isfinite(T[k])) for k in ("q", "qdot", "tau", "s", "z")):
        raise EvidenceError(f"the paper scenario did not run to 10 s with finite values ({N} samples)")
    p = np.array(ARM)
    fine = _fine_window()
    dq = dqd = 0.0
    for t0 in WINDOWS:
        k0 = int(round(t0 / TS))
        ks = slice(k0, k0 + WINDOW_SAMPLES)
        x0 = np.concatenate([q[k0], qd[k0]])
        X = np.asarray(fine(x0, tau[ks].T, t[ks][None, :], p)).T  # states at t_{k0+1} .. t_{k0+W}
        ref = slice(k0 + 1, k0 + WINDOW_SAMPLES + 1)
        dq = max(dq, float(np.abs(X[:, :2] - q[ref]).max()))
        dqd = max(dqd, float(np.abs(X[:, 2:] - qd[ref]).max()))
    qref, vref = _reference_50(t)
    de = float(np.abs(T["e"] - (q - qref)).max())
    dde = float(np.abs(T["edot"] - (qd - vref)).max())
    # the law at every 10th sample
    _, lawf = guarded_functions()
    terms, _ = arm_sx()
    idx = np.arange(0, N, 10)
    M, C, G = (np.asarray(v) for v in terms.map(idx.size)(q[idx].T, qd[idx].T, p))
    M0 = M.reshape(2, 2, idx.size, order="F").transpose(2, 0, 1).reshape(idx.size, 4)  # row-major per sample
    h0 = (C + G).T
    w = 0.5 * math.pi
    ad = np.stack([-0.2 * w * w * np.sin(w * t[idx]), 0.2 * w * w * np.cos(w * t[idx])], axis=1)
    Mn = idx.size
    # the recorded e, ė (checked against (50) above to REF_TOL): e = q − q_d cancels to ~1e-16 absolute, which
    # near ε = 0 is a large relative change of the terminal term
    cols = [
        t[idx],
        T["e"][idx],
        T["edot"][idx],
        np.full((Mn, 2), BETA1),
        np.full((Mn, 2), BETA2),
        np.full(Mn, ALPHA),
        np.full(Mn, LAM),
        np.full(Mn, EPS_GUARD),
        M0,
        h0,
        ad,
        z[idx],
        np.full((Mn, 2), K1),
        np.full((Mn, 2), K2),
        np.zeros((Mn, 2)),
        np.full(Mn, 1.0),
        np.zeros(Mn),
    ]
    u_ad, s_ad, u_sc, s_sc = batch(lawf, *cols)
    du = float(np.max(np.abs(tau[idx] - u_ad) / u_sc))
    ds = float(np.max(np.abs(s[idx] - s_ad) / s_sc))
    dz = float(np.abs(z[1:] - (z[:-1] - TS * K2 * np.sign(s[:-1]))).max())
    out = {
        "reintegrated": {
            "windows_s": list(WINDOWS),
            "samples_each": WINDOW_SAMPLES,
            "rk4_substeps": FINE_SUBSTEPS,
            "max_abs_q_difference_rad": dq,
            "max_abs_qdot_difference_rad_s": dqd,
            "tolerance_q_rad": STATE_TOL_Q,
            "tolerance_qdot_rad_s": STATE_TOL_QDOT,
        },
        "reference_50": {"max_abs_e_difference": de, "max_abs_edot_difference": dde, "tolerance": REF_TOL},
        "law": {
            "samples": int(Mn),
            "tau_max_rel": du,
            "s_max_rel": ds,
            "tolerance_rel": LAW_REL_TOL,
            "z_update_max_abs_error": dz,
        },
    }
    bad = []
    if not (dq <= STATE_TOL_Q and dqd <= STATE_TOL_QDOT):
        bad.append(f"plant/integrator: |Δq| = {dq:.3g} rad, |Δq̇| = {dqd:.3g} rad/s against an independent RK4 at Ts/8")
    if not (de <= REF_TOL and dde <= REF_TOL):
        bad.append(f"reference (50): |Δe| = {de:.3g}, |Δė| = {dde:.3g}")
    if not (du <= LAW_REL_TOL and ds <= LAW_REL_TOL and dz <= 1e-15):
        bad.append(f"law: τ {du:.3g}, s {ds:.3g} (relative), z update {dz:.3g}")
    if bad:
        raise EvidenceError("the paper scenario's trajectory failed its independent validation: " + "; ".join(bad))
    return out


def _model_cross_check(T: dict[str, Array], every: int = 997) -> float:
    """This module's q̈ and d against ntsmc.plants.arm (ArmPlant.accel − nominal f − b τ) at every `every`-th sample."""

    plant, nominal = ArmPlant(), TwoLinkArm()
    worst = 0.0
    for k in range(0, T["t"].size, every):
        t, q, qd, tau = T["t"][k], T["q"][k], T["qdot"][k], T["tau"][k]
        acc = plant.accel(t, q, qd, tau)
        d_models = acc - (nominal.f(q, qd, t) + nominal.b(q, qd, t) @ tau)
        scale = np.abs(acc).max() + np.abs(d_models).max() + 1.0
        worst = max(
            worst, float(np.abs(acc - T["qdd"][k]).max() / scale), float(np.abs(d_models - T["d"][k]).max() / scale)
        )
    return worst


def settle_time(x: Array, t: Array, bound: float) -> float:
    """Smallest t* with |x(t)| < bound for all t ≥ t* on the samples (inf if the last sample violates it)."""
    ok = np.abs(x) < bound
    if not ok[-1]:
        return math.inf
    bad = np.nonzero(~ok)[0]
    return float(t[bad[-1] + 1]) if bad.size else float(t[0])


def lipschitz_lemmas() -> dict[str, object]:
    """z3: the Moreno-Osorio condition makes −(AᵀP + PA) ≻ 0 on the whole perturbation box; the exact
    condition for ρ₁ = 0 with the P of (36) is k₂ > δ₂ + 2δ₂²/k₁²."""
    k1, k2, d1, d2, r1, r2 = z3.Reals("k1 k2 delta1 delta2 r1 r2")
    P = [[(k1 * k1 + 4 * k2) / 2, -k1 / 2], [-k1 / 2, z3.RealVal(1)]]

    def Qm(a: z3.ArithRef, b: z3.ArithRef) -> list[list[z3.ArithRef]]:
        A = [[-(k1 - a) / 2, z3.RealVal(1) / 2], [-(k2 - b), z3.RealVal(0)]]
        AtP, PA = matmul(transpose(A), P), matmul(P, A)
        return [[-(AtP[i][j] + PA[i][j]) for j in range(2)] for i in range(2)]

    pos = z3.And(k1 > 0, k2 > 0, d1 >= 0, d2 >= 0)
    mo = z3.And(k1 > 2 * d1, k2 > k1 * (5 * d1 * k1 + 6 * d2 + 4 * (d1 + d2 / k1) ** 2) / (2 * (k1 - 2 * d1)))
    box = z3.And(r1 >= -d1, r1 <= d1, r2 >= -d2, r2 <= d2)
    mo_suff = decide(z3.Implies(z3.And(pos, mo, box), pd2(Qm(r1, r2))))
    exact = k2 > d2 + 2 * d2 * d2 / (k1 * k1)
    ex_suff = decide(z3.Implies(z3.And(pos, exact, r2 >= -d2, r2 <= d2), pd2(Qm(0, r2))))
    ex_nec = decide(z3.Implies(z3.And(pos, z3.Not(exact)), z3.Not(pd2(Qm(0, d2)))))
    return {
        "moreno_osorio_sufficient_for_P36": mo_suff.to_dict(),
        "exact_rho1_0_sufficient": ex_suff.to_dict(),
        "exact_rho1_0_necessary": ex_nec.to_dict(),
        "all_proved": all(x.status == "proved" for x in (mo_suff, ex_suff, ex_nec)),
    }


def paper_assumptions() -> Record:
    T = trajectory_perturbation()
    validation = validate_trajectory(T)
    cross = _model_cross_check(T)
    t, d, dd, s = T["t"], T["d"], T["d_dot"], T["s"]
    steady = t >= STEADY_FROM
    abs_s = np.abs(s)
    with np.errstate(divide="ignore"):
        need = np.where(abs_s > 0, np.abs(d) / np.sqrt(abs_s), np.inf)
    dmax34 = gains.delta_max_34(K1, K2)
    d2_mo = gains.delta2_max_lipschitz(K1, K2, 0.0)
    d2_exact = gains.delta2_max_exact(K1, K2, 0.0)
    lemmas = lipschitz_lemmas()
    per_joint = {}
    for i in range(2):
        k_min = int(np.argmin(abs_s[steady, i]))
        sup_dd = float(np.abs(dd[:, i]).max())
        sup_dd_steady = float(np.abs(dd[steady, i]).max())
        per_joint[f"q{i + 1}"] = {
            "sup_|d|": float(np.abs(d[:, i]).max()),
            "sup_|d|_steady": float(np.abs(d[steady, i]).max()),
            "delta_33_needed_sup": float(need[:, i].max()),
            "at_min_|s|_steady": {
                "t": float(t[steady][k_min]),
                "|s|": float(abs_s[steady, i][k_min]),
                "|d|": float(abs(d[steady, i][k_min])),
            },
            "fraction_of_steady_samples_violating_33_with_delta_max_34": float(np.mean(need[steady, i] >= dmax34)),
            "sup_|d_dot|": sup_dd,
            "sup_|d_dot|_steady": sup_dd_steady,
            "margin_moreno_osorio_whole_run": d2_mo - sup_dd,
            "margin_moreno_osorio_steady": d2_mo - sup_dd_steady,
            "margin_exact_P36_whole_run": d2_exact - sup_dd,
            "margin_exact_P36_steady": d2_exact - sup_dd_steady,
            "t_from_which_moreno_osorio_holds": settle_time(dd[:, i], t, d2_mo),
            "t_from_which_exact_P36_holds": settle_time(dd[:, i], t, d2_exact),
        }
    worst_dd = max(v["sup_|d_dot|"] for v in per_joint.values())
    rec_k1, rec_k2 = gains.recommend_lipschitz(0.0, worst_dd)
    rec_ok = gains.condition_lipschitz(rec_k1, rec_k2, 0.0, worst_dd).passes
    with np.errstate(divide="ignore", invalid="ignore"):
        one_sided = np.where(abs_s > 0, d / np.sqrt(abs_s), np.where(d > 0, np.inf, 0.0))
    one_sided_need = {f"q{i + 1}": float(one_sided[:, i].max()) for i in range(2)}
    fails_33 = all(v["delta_33_needed_sup"] > dmax34 for v in per_joint.values()) and all(
        v > dmax34 for v in one_sided_need.values()
    )
    return Record(
        id="paper-assumptions",
        equations=["(2)", "(33)", "(34)", "(47)", "(48)", "(49)"],
        claim=(
            "The paper's simulation (47)-(51) with Table 1's gains is an instance of Theorem 9: its perturbation "
            "satisfies Assumption 2 and (33) with a δ that k₁ = 9, k₂ = 5 certify through (34)."
        ),
        method=(
            "The paper scenario (Ts = 1e-4 s, 10 s, ST-NTSMC, Table 1) run by ntsmc's native engine; at every sample "
            "d = M⁻¹(τ_d + F) and ḋ (AD along q̇ and q̈ = M⁻¹(τ + τ_d + F − C − G)) from this suite's own CasADi "
            "(48)-(49), cross-checked against ntsmc.models. (33) needs δ ≥ |d_i|/|s_i|^½; the Lipschitz route "
            "(ρ₁ = 0, ρ₂ = d) needs δ₂ ≥ sup|ḋ_i|, compared with the δ₂ that k₁ = 9, k₂ = 5 certify (Moreno-Osorio, "
            "and the exact condition for the P of (36)), both conditions proved by z3."
        ),
        verdict="fails" if fails_33 else "holds",
        evidence={
            "trajectory_validation": validation,
            "models_cross_check_max_rel": cross,
            "models_agree": cross <= MODEL_REL_TOL,
            "one_sided_33": {"delta_needed_for_d_le_delta_sqrt_abs_s": one_sided_need},
            "assumption_2": "holds along the trajectory with D̄ = max_i sup|d_i|; not globally: F grows with |q̇₁|",
            "delta_max_34_table1": dmax34,
            "delta2_max_moreno_osorio_table1": d2_mo,
            "delta2_max_exact_P36_table1": d2_exact,
            "per_joint": per_joint,
            "z3": lemmas,
            "steady_from_s": STEADY_FROM,
            "max_|e|_last_second": float(np.abs(T["e"][t >= t[-1] - 1.0]).max()),
            "recommended_gains_for_sup_d_dot": {"delta2": worst_dd, "k1": rec_k1, "k2": rec_k2, "check_passes": rec_ok},
        },
        corrected=(
            "The paper's own example violates (33): d = M⁻¹(τ_d + F) does not vanish on s = 0 (δ would have to be "
            "unbounded), so Theorem 9 does not cover it; Assumption 2 holds on bounded velocity sets only. The case is "
            "covered by the super-twisting result for Lipschitz perturbations (Moreno & Osorio 2012: ρ₂ = d, "
            "|ḋ| ≤ δ₂, k₂ > 3δ₂ + 2δ₂²/k₁² for ρ₁ = 0; exactly, for the P of (36), k₂ > δ₂ + 2δ₂²/k₁²). Table 1's "
            f"k₁ = 9, k₂ = 5 certify δ₂ < {d2_mo:.4g} (published) / {d2_exact:.4g} (exact for P of (36)); see "
            "per_joint "
            "for sup|ḋ| along the trajectory and from when each condition holds."
        )
        if fails_33
        else None,
        headline=(
            f"(33) needs δ ≥ {g3(min(v['delta_33_needed_sup'] for v in per_joint.values()))} ≫ {g3(dmax34)}; "
            f"Lipschitz route: sup|ḋ| = {g3(worst_dd)} (t ≥ 2 s: "
            f"{g3(max(v['sup_|d_dot|_steady'] for v in per_joint.values()))}) vs δ₂ < {g3(d2_mo)} (published) / "
            f"{g3(d2_exact)} (P of (36)); trajectory validated to "
            f"{g3(validation['reintegrated']['max_abs_q_difference_rad'])} rad"
        ),
        reading=(
            "Refuted: the perturbation of the paper's own simulation satisfies (33) with a δ that (34) certifies for "
            "k₁ = 9, k₂ = 5. Read with the absolute value, |d_i| ≤ δ|s_i|^½, δ would have to exceed "
            "sup |d_i|/|s_i|^½ (evidence.per_joint); read one-sided as printed, d_i ≤ δ|s_i|^½, it fails as well, "
            "since d "
            "takes both signs where s is near 0 (evidence.one_sided_33). d is the friction and disturbance of (49), "
            "unknown to the controller, and does not vanish on s = 0: no δ bounds it there."
        )
        if fails_33
        else "",
        guarantees={"this_suites_arm_agrees_with_ntsmc_plants_arm": cross <= MODEL_REL_TOL},
    )
