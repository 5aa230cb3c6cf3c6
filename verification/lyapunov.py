"""Theorem 9's Lyapunov argument (35)-(41) and the gain condition (34)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import z3

from ntsmc import gains
from ntsmc.verification.exact import decide, find, pd2, quad
from ntsmc.verification.record import Record, g3
from ntsmc.verification.symbolic import Array, batch, function

SEED = 20150183
N_POINTS = 1000  # random points per side of s = 0
N_SAMPLED = 200_000  # random gain triples for the sampled cross-check of Q ≻ 0 ⟺ (34)
REL_TOL = 1e-12  # V̇ from AD vs (38): a few roundings of the summed term sizes
BOUNDARY_REL = 1e-9  # sampled points this close (relative) to a condition's boundary are not counted
K1, K2 = 9.0, 5.0  # Table 1
DELTA_EXAMPLE = 0.2  # a δ that Table 1's gains certify under (34) (δ_max ≈ 0.208)

# ------------------------------------------------------------------ z3 model
k1, k2, de, x1, x2, rho, mu, dist = z3.Reals("k1 k2 delta xi1 xi2 rho mu d")
POS = z3.And(k1 > 0, k2 > 0, de > 0)
C34 = z3.And(k1 > 2 * de, k2 > k1 * de * (5 * k1 + 4 * de) / (2 * (k1 - 2 * de)))
EXACT_P36 = z3.And(k1 > 2 * de, k1 * de * de + 16 * k2 * de - 8 * k1 * k2 < 0)


def z3_P() -> list[list[z3.ArithRef]]:
    """P of (36)."""
    return [[(k1 * k1 + 4 * k2) / 2, -k1 / 2], [-k1 / 2, z3.RealVal(1)]]


def z3_Q41(delta: z3.ArithRef = de) -> list[list[z3.ArithRef]]:
    """Q of (41) as printed."""
    q12 = -(k1 / 2) * (k1 + 2 * delta)
    return [[(k1 / 2) * (k1 * k1 + 2 * k2 - (4 * k2 / k1 + k1) * delta), q12], [q12, k1 / 2]]


def z3_Q1() -> list[list[z3.ArithRef]]:
    """Q₁ of (39)."""
    return [[(k1 / 2) * (k1 * k1 + 2 * k2), -(k1 / 2) * k1], [-(k1 / 2) * k1, k1 / 2]]


def z3_Q2x(a: z3.ArithRef, b: z3.ArithRef) -> z3.ArithRef:
    """Q₂ᵀξ of (39)."""
    return (k1 * k1 / 2 + 2 * k2) * a - (k1 / 2) * b


def z3_Qrho(r: z3.ArithRef) -> list[list[z3.ArithRef]]:
    """Q₁ − r·sym(e₁Q₂ᵀ): ξᵀQ₁ξ − dQ₂ᵀξ with d = rξ₁ (so |d| ≤ δ|s|^½ ⟺ |r| ≤ δ)."""
    q = z3_Q1()
    return [[q[0][0] - r * (k1 * k1 / 2 + 2 * k2), q[0][1] + r * k1 / 4], [q[1][0] + r * k1 / 4, q[1][1]]]


# ----------------------------------------------------------- CasADi (35)-(39)
def _vdot_fns() -> dict[int, ca.Function]:
    """V = ξᵀPξ as a function of (s, z) on one side of s = 0 and V̇ along (32) by AD, against (38)."""
    s, z, d, a, b = (ca.SX.sym(n) for n in ("s", "z", "d", "k1", "k2"))
    P = 0.5 * ca.vertcat(ca.horzcat(a**2 + 4 * b, -a), ca.horzcat(-a, 2))
    Q1 = a / 2 * ca.vertcat(ca.horzcat(a**2 + 2 * b, -a), ca.horzcat(-a, 1))
    Q2 = ca.vertcat(a**2 / 2 + 2 * b, -a / 2)
    fns = {}
    for side in (+1, -1):
        xi1 = side * ca.sqrt(side * s)  # |s|^½ sign(s) where sign(s) = side
        xi = ca.vertcat(xi1, z)
        V = ca.mtimes([xi.T, P, xi])
        sdot = -a * xi1 + z + d  # (32)
        zdot = -b * side
        Vdot = ca.jtimes(V, ca.vertcat(s, z), ca.vertcat(sdot, zdot))
        rhs38 = -(1 / ca.sqrt(side * s)) * (ca.mtimes([xi.T, Q1, xi]) - d * ca.mtimes(Q2.T, xi))
        scale = (1 / ca.sqrt(side * s)) * (
            ca.mtimes([ca.fabs(xi).T, ca.fabs(Q1), ca.fabs(xi)]) + ca.fabs(d) * ca.mtimes(ca.fabs(Q2).T, ca.fabs(xi))
        )
        fns[side] = function("vdot_pos" if side > 0 else "vdot_neg", [s, z, d, a, b], [Vdot, rhs38, scale])
    return fns


def _random_st(N: int, side: int, rng: np.random.Generator) -> list[Array]:
    s = side * 10.0 ** rng.uniform(-8, 2, N)
    z = rng.normal(size=N) * 10.0 ** rng.uniform(-3, 2, N)
    d = rng.normal(size=N) * 10.0 ** rng.uniform(-3, 2, N)
    return [s, z, d, 10.0 ** rng.uniform(-1, 2, N), 10.0 ** rng.uniform(-1, 2, N)]


def _second_inequality_sampled(rng: np.random.Generator, fns: dict[int, ca.Function], N: int) -> dict[str, float]:
    """|s|^½V̇ + λ_min(Q)‖ξ‖² ≤ 0 under (33)-(34), V̇ by AD, at random points (ρ on and inside [−δ, δ])."""
    worst = -np.inf
    count = 0
    for side in (+1, -1):
        for _ in range(N):
            a, b = 10.0 ** rng.uniform(-0.5, 1.5, 2)
            dm = gains.delta_max_34(a, b)
            delta = dm * rng.uniform(0.01, 0.999)
            s = side * 10.0 ** rng.uniform(-6, 1)
            z = rng.normal() * 10.0 ** rng.uniform(-2, 1)
            r = delta * rng.choice([-1.0, 1.0, rng.uniform(-1, 1)])
            xi1 = side * np.sqrt(abs(s))
            d = r * abs(xi1)
            Vdot, _, _ = (float(v) for v in fns[side](s, z, d, a, b))
            lq = float(np.linalg.eigvalsh(gains.q_matrix_41(a, b, delta))[0])
            val = (np.sqrt(abs(s)) * Vdot + lq * (xi1**2 + z**2)) / (abs(np.sqrt(abs(s)) * Vdot) + lq * (xi1**2 + z**2))
            worst = max(worst, val)
            count += 1
    return {"points": count, "max_normalised_slack": float(worst)}


def lyapunov_stw() -> Record:
    rng = np.random.default_rng(SEED)
    fns = _vdot_fns()
    ad = {}
    for side in (+1, -1):
        cols = _random_st(N_POINTS, side, rng)
        Vdot, rhs, scale = batch(fns[side], *cols)
        ad["s>0" if side > 0 else "s<0"] = float(np.max(np.abs(Vdot - rhs) / scale))
    xi = [x1, x2]
    # |ξ₁|ξ̇ on either side of s = 0 (chain rule of ξ₁ = |s|^½ sign s, ż = −k₂ sign s): the same vector field
    g = [(-k1 * x1 + x2 + dist) / 2, -k2 * x1]
    P = z3_P()
    lhs = 2 * (x1 * (P[0][0] * g[0] + P[0][1] * g[1]) + x2 * (P[1][0] * g[0] + P[1][1] * g[1]))
    identity = decide(lhs == -(quad(z3_Q1(), xi) - dist * z3_Q2x(x1, x2)))
    # first inequality of (40): V̇ ≤ −ξᵀQξ/|s|^½ pointwise, Table 1's gains and δ = 0.2 (satisfying (34))
    table = z3.And(k1 == K1, k2 == K2, de == DELTA_EXAMPLE)
    abs1 = z3.If(x1 >= 0, x1, -x1)
    cex = find(
        z3.And(
            table,
            x1 != 0,
            dist <= de * abs1,
            dist >= -de * abs1,
            quad(z3_Q1(), xi) - dist * z3_Q2x(x1, x2) < quad(z3_Q41(), xi),
        )
    )
    cex_check = None
    if cex.counterexample is not None:
        c = cex.counterexample
        sc = c["xi1"] * abs(c["xi1"])
        Vdot, _, _ = (float(v) for v in fns[1 if sc > 0 else -1](sc, c["xi2"], c["d"], K1, K2))
        xv = np.array([c["xi1"], c["xi2"]])
        bound = -float(xv @ gains.q_matrix_41(K1, K2, DELTA_EXAMPLE) @ xv) / np.sqrt(abs(sc))
        cex_check = {
            "s": sc,
            "z": c["xi2"],
            "d": c["d"],
            "Vdot_AD": Vdot,
            "paper_bound_-xiTQxi/|s|^0.5": bound,
            "violates": Vdot > bound,
        }
    # second inequality of (40), proved in three steps (Rayleigh for the 2×2 Q of (41))
    abs2 = z3.If(x2 >= 0, x2, -x2)
    Q = z3_Q41()
    step_a = decide(
        z3.Implies(
            z3.And(POS, rho >= -de, rho <= de),  # needs no gain condition
            quad(z3_Qrho(rho), xi) >= Q[0][0] * x1 * x1 + 2 * Q[0][1] * abs1 * abs2 + Q[1][1] * x2 * x2,
        )
    )
    m11, m12, m22, u, v = z3.Reals("m11 m12 m22 u v")
    step_b = decide(
        z3.Implies(
            z3.And(m11 >= 0, m22 >= 0, m11 * m22 - m12 * m12 >= 0), m11 * u * u + 2 * m12 * u * v + m22 * v * v >= 0
        )
    )
    detm = (Q[0][0] - mu) * (Q[1][1] - mu) - Q[0][1] * Q[1][0]
    step_c = decide(
        z3.Implies(z3.And(detm == 0, 2 * mu <= Q[0][0] + Q[1][1]), z3.And(Q[0][0] - mu >= 0, Q[1][1] - mu >= 0))
    )
    sampled = _second_inequality_sampled(rng, fns, N_POINTS // 2)
    ok_38 = max(ad.values()) <= REL_TOL and identity.status == "proved"
    second_ok = all(x.status == "proved" for x in (step_a, step_b, step_c)) and sampled["max_normalised_slack"] <= 1e-9
    first_fails = cex_check is not None and bool(cex_check["violates"])
    verdict = "corrected" if ok_38 and second_ok and first_fails else ("holds" if ok_38 and second_ok else "fails")
    return Record(
        id="lyapunov-stw",
        equations=["(33)", "(35)", "(36)", "(38)", "(39)", "(40)", "(41)"],
        claim=(
            "With V = ξᵀPξ (35)-(36), along (32) V̇ = −(ξᵀQ₁ξ − dQ₂ᵀξ)/|s|^½ (38)-(39); under (33) "
            "V̇ ≤ −ξᵀQξ/|s|^½ ≤ −λ_min(Q)‖ξ‖²/|s|^½ (40) with Q of (41)."
        ),
        method=(
            "CasADi: V as a function of (s, z) on each side of s = 0 (ξ₁ = ±√(±s)), V̇ = jtimes along (32), against "
            "(38) at 1000 random points per side. z3: the polynomial identity |ξ₁|V̇ = −(ξᵀQ₁ξ − dQ₂ᵀξ) (both sides "
            "of s = 0 give the same |ξ₁|ξ̇); a witness against the first inequality of (40) for Table 1's gains and "
            "δ = 0.2, confirmed by the AD V̇; the second inequality proved as ξᵀQ(ρ)ξ ≥ |ξ|ᵀQ|ξ| (d = ρξ₁, |ρ| ≤ δ) "
            "and Rayleigh's bound for 2×2 matrices; sampled at 1000 points under (34)."
        ),
        verdict=verdict,
        evidence={
            "tolerance_rel": REL_TOL,
            "AD_Vdot_vs_38_max_rel_residual": ad,
            "z3_identity_38_39": identity.to_dict(),
            "z3_first_inequality_40_counterexample": cex.to_dict(),
            "counterexample_confirmed_by_AD": cex_check,
            "z3_second_inequality_40": {
                "|xi|-bound": step_a.to_dict(),
                "psd_2x2": step_b.to_dict(),
                "lambda_min_shift_psd": step_c.to_dict(),
            },
            "sampled_second_inequality": sampled,
        },
        corrected=(
            "(38)-(39) hold exactly on both sides of s = 0. Under |d| ≤ δ|s|^½ ((33) needs the absolute value), "
            "V̇ ≤ −λ_min(Q)‖ξ‖²/|s|^½ holds with Q of (41) whenever Q ≻ 0, but the intermediate bound "
            "V̇ ≤ −ξᵀQξ/|s|^½ does not hold pointwise (it fails where ξ₁ξ₂ < 0); the correct intermediate step is "
            "V̇ ≤ −|ξ|ᵀQ|ξ|/|s|^½ with |ξ| = (|ξ₁|, |ξ₂|)."
        )
        if verdict != "holds"
        else None,
        headline=(
            f"(38)-(39) {identity.status} (z3); first inequality of (40) fails at s = "
            f"{g3((cex_check or {}).get('s'))}, "
            f"z = {g3((cex_check or {}).get('z'))}, d = {g3((cex_check or {}).get('d'))}; "
            f"second one {'proved' if second_ok else 'not proved'}"
        ),
        reading=(
            "Refuted: the first inequality of (40), V̇ ≤ −ξᵀQξ/|s|^½, for every d allowed by (33). The witness has "
            "d = 0, "
            "which every reading of (33) allows (with or without the absolute value), so neither the pointwise reading "
            "nor the worst case over admissible d rescues it: there −ξᵀQ₁ξ > −ξᵀQξ because Q₁ − Q is indefinite (its "
            "(2,2) entry is 0, its off-diagonal 2δ·k₁/2 ≠ 0). The conclusion of (40), and Theorem 9 with it, survive "
            "through the corrected intermediate step."
        )
        if verdict != "holds"
        else "",
    )


def _sampled_34(rng: np.random.Generator, N: int) -> dict[str, float]:
    """Q of (41) ≻ 0 (numpy eigenvalues) against (34) at N random (k₁, k₂, δ); points near either boundary skipped."""
    a = 10.0 ** rng.uniform(-1, 2, N)
    b = 10.0 ** rng.uniform(-1, 2, N)
    d = a * 10.0 ** rng.uniform(-3, 0.3, N)
    lam = np.linalg.eigvalsh(np.stack([gains.q_matrix_41(ai, bi, di) for ai, bi, di in zip(a, b, d)]))
    k2m = np.array([gains.k2_min_34(ai, di) for ai, di in zip(a, d)])
    c34 = (a > 2 * d) & (b > k2m)
    with np.errstate(invalid="ignore"):
        near = (np.abs(lam[:, 0]) <= BOUNDARY_REL * np.abs(lam[:, 1])) | (
            np.isfinite(k2m) & (np.abs(b - k2m) <= BOUNDARY_REL * b)
        )
    skipped = int(near.sum())
    disagree = int(((lam[:, 0] > 0) != c34)[~near].sum())
    return {"points": N, "disagreements": disagree, "skipped_near_boundary": skipped}


def _sampled_exact(rng: np.random.Generator, N: int) -> dict[str, float]:
    """min over ρ ∈ [−δ, δ] (21 values) of λ_min(lyapunov_q) > 0 against the closed-form exact condition."""
    disagree = 0
    vertex_gap = 0.0
    for _ in range(N):
        a, b = 10.0 ** rng.uniform(-1, 2, 2)
        d = a * 10.0 ** rng.uniform(-2, 0)
        # one batched eigvalsh call per point: LAPACK on each matrix of the stack, as 21 calls would
        grid = np.linalg.eigvalsh(np.stack([gains.lyapunov_q(a, b, r, 0.0) for r in np.linspace(-d, d, 21)]))[:, 0]
        grid = [float(v) for v in grid]
        vert = min(grid[0], grid[-1])
        vertex_gap = max(vertex_gap, vert - min(grid))
        exact = d < gains.delta_max_p36(a, b)
        if abs(d - gains.delta_max_p36(a, b)) > BOUNDARY_REL * d:
            disagree += int((vert > 0) != exact)
    return {"points": N, "disagreements": disagree, "max_interior_below_vertices": vertex_gap}


def gain_condition() -> Record:
    rng = np.random.default_rng(SEED + 1)
    Q = z3_Q41()
    equiv = decide(z3.Implies(POS, pd2(Q) == C34))
    Qd = z3_Qrho(de)
    exact_suff = decide(z3.Implies(z3.And(POS, EXACT_P36, rho >= -de, rho <= de), pd2(z3_Qrho(rho))))
    exact_nec = decide(z3.Implies(z3.And(POS, z3.Not(EXACT_P36)), z3.Not(pd2(Qd))))
    implies = decide(z3.Implies(z3.And(POS, C34), EXACT_P36))
    weaker = find(z3.And(POS, EXACT_P36, z3.Not(C34), k1 == K1, k2 == K2))
    sampled = _sampled_34(rng, N_SAMPLED)
    sampled_exact = _sampled_exact(rng, 2000)
    dmax = gains.delta_max_34(K1, K2)
    lam_in = float(np.linalg.eigvalsh(gains.q_matrix_41(K1, K2, dmax * (1 - 1e-9)))[0])
    lam_out = float(np.linalg.eigvalsh(gains.q_matrix_41(K1, K2, dmax * (1 + 1e-9)))[0])
    dmax_exact = gains.delta_max_p36(K1, K2)
    lam_exact_in = min(
        float(np.linalg.eigvalsh(gains.lyapunov_q(K1, K2, r * dmax_exact * (1 - 1e-9), 0))[0]) for r in (-1, 1)
    )
    lam_exact_out = float(np.linalg.eigvalsh(gains.lyapunov_q(K1, K2, dmax_exact * (1 + 1e-9), 0))[0])
    proved = all(x.status == "proved" for x in (equiv, exact_suff, exact_nec, implies))
    margins_ok = lam_in > 0 > lam_out and lam_exact_in > 0 > lam_exact_out
    ok = proved
    return Record(
        id="gain-condition",
        equations=["(34)", "(41)"],
        claim="Q of (41) is positive definite exactly when the gains satisfy (34).",
        method=(
            "z3 (nonlinear real arithmetic) decides ∀k₁, k₂, δ > 0: Sylvester(Q of (41)) ⟺ (34). Beyond the paper: the "
            "exact condition for V̇ < 0 with the P of (36) under |d| ≤ δ|s|^½ (Q(ρ) = Q₁ − ρ·sym(e₁Q₂ᵀ) ≻ 0 for all "
            "|ρ| ≤ δ, affine in ρ) proved equivalent to k₁ > 2δ ∧ k₁δ² + 16k₂δ − 8k₁k₂ < 0 and implied by (34). "
            f"Sampled: numpy eigenvalues at {N_SAMPLED} random gain triples. Certified δ of Table 1's k₁ = 9, k₂ = 5 "
            "from ntsmc.gains, confirmed by the sign of λ_min(Q) at δ_max(1 ∓ 1e-9)."
        ),
        verdict="holds" if ok else "fails",
        evidence={
            "z3_Q41_pd_iff_34": equiv.to_dict(),
            "z3_exact_condition_sufficient": exact_suff.to_dict(),
            "z3_exact_condition_necessary": exact_nec.to_dict(),
            "z3_34_implies_exact": implies.to_dict(),
            "z3_exact_weaker_than_34_witness": weaker.to_dict(),
            "sampled_Q41_vs_34": sampled,
            "sampled_exact_condition": sampled_exact,
            "table1_delta_max_34": dmax,
            "table1_lambda_min_Q41_at_delta_max_minus_plus": [lam_in, lam_out],
            "table1_delta_max_exact_P36": dmax_exact,
            "table1_lambda_min_exact_at_delta_max_minus_plus": [lam_exact_in, lam_exact_out],
            "table1_k2_min_34_at_delta_0.2": gains.k2_min_34(K1, DELTA_EXAMPLE),
        },
        corrected=None if ok else "Q ≻ 0 and (34) are not equivalent; see the z3 counterexample.",
        headline=(
            f"Q(41) ≻ 0 ⟺ (34) {equiv.status}; Table 1 certifies δ < {g3(dmax)} "
            f"(exact for P(36): {g3(dmax_exact)}); sampled disagreements {sampled['disagreements']}"
        ),
        reading="" if ok else "Q ≻ 0 and (34) read as printed, for all k₁, k₂, δ > 0.",
        guarantees={
            "ntsmc_gains_agree_with_sampled_eigenvalues": sampled["disagreements"] == 0
            and sampled_exact["disagreements"] == 0,
            "ntsmc_gains_certified_delta_is_the_boundary": margins_ok,
        },
    )
