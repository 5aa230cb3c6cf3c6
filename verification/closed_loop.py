"""Closed loops: (20) into (1) against (24); (28)-(30) into (1) against (32)."""

from __future__ import annotations

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from ntsmc.laws import NTSMC, STNTSMC
from ntsmc.plants import TwoLinkArm
from ntsmc.verification.record import EvidenceError, Record, g3
from ntsmc.verification.surface import random_points
from ntsmc.verification.symbolic import Array, batch, function, printed_A_21, printed_A_terms, surface_sx

SEED = 20150182
N_POINTS = 1000  # random points per switching function / law
# ṡ is a sum of terms up to ~1e4 (β₂A near small ‖ε‖, b⁻¹ of condition ≤ 1e2);
# cancellation leaves ~1e-16 · cond(b) of the summed term sizes: 1e-11 flags any wrong term.
REL_TOL = 1e-11
K1, K2 = 9.0, 5.0  # Table 1
SIM_REL_TOL = 1e-6  # the scalar ST runs at rtol 1e-10 and 1e-12 must agree to this (the figures are pinned to it)


def _generic_symbols(n: int) -> dict[str, ca.SX]:
    """Unknown f(x, t), invertible b(x, t), disturbance d and reference acceleration ẍ₁d of (1) at one point."""
    Bv = ca.SX.sym("B", n * n)  # column-major entries of b, so that batch() can map over points
    return {
        "f": ca.SX.sym("f", n),
        "Bv": Bv,
        "B": ca.reshape(Bv, n, n),
        "d": ca.SX.sym("d", n),
        "xdd": ca.SX.sym("xdd", n),
    }


def _psi(kind: str, s: ca.SX, phi: ca.SX) -> ca.SX:
    if kind == "sign":
        return ca.sign(s)
    if kind == "sat":
        return ca.fmin(ca.fmax(s / phi, -1), 1)
    return s / (ca.norm_2(s) + phi)


def _random_system(n: int, N: int, rng: np.random.Generator) -> dict[str, Array]:
    """Random states and model values; b = R diag(σ) Rᵀ-like with condition number ≤ 100."""

    P = random_points(n, N, rng)
    B = np.empty((N, n * n))
    for i in range(N):
        Q1, _ = np.linalg.qr(rng.normal(size=(n, n)))
        Q2, _ = np.linalg.qr(rng.normal(size=(n, n)))
        B[i] = (Q1 @ np.diag(10.0 ** rng.uniform(-1, 1, n)) @ Q2).reshape(-1, order="F")
    P.update(
        f=rng.normal(size=(N, n)) * 10,
        B=B,
        d=rng.normal(size=(N, n)) * 3,
        xdd=rng.normal(size=(N, n)),
        eta=10.0 ** rng.uniform(-1, 2, size=(N, n)),
        phi=10.0 ** rng.uniform(-3, 0, N),
        z=rng.normal(size=(N, n)) * 5,
        k1=10.0 ** rng.uniform(-1, 2, size=(N, n)),
        k2=10.0 ** rng.uniform(-1, 2, size=(N, n)),
    )
    return P


def _sdot_closed(n: int, u: ca.SX, G: dict[str, ca.SX]) -> ca.SX:
    """ds/dt along (1) with the given control: ε̈ = f + d + b u − ẍ₁d substituted into the AD derivative of (3)."""
    S = surface_sx(n)
    eddot = G["f"] + G["d"] + ca.mtimes(G["B"], u) - G["xdd"]
    return ca.substitute(S.sdot, S.ddeps, eddot)


def ntsmc_residuals(n: int, N: int, rng: np.random.Generator) -> dict[str, dict[str, float]]:
    """Max relative residual of ṡ − (−ηψ(s) + d) for (20) with A of (21), x dropped and x = 1.3."""
    S = surface_sx(n)
    G = _generic_symbols(n)
    eta, phi, x = ca.SX.sym("eta", n), ca.SX.sym("phi"), ca.SX.sym("x")
    P = _random_system(n, N, rng)
    cols = [P[k] for k in ("t", "eps", "deps", "beta1", "beta2", "alpha", "lam", "f", "B", "d", "xdd", "eta", "phi")]
    out: dict[str, dict[str, float]] = {}
    for kind in ("sign", "sat", "smooth"):
        psi = _psi(kind, S.s, phi)
        row: dict[str, float] = {}
        for label, A_used in (("A_21_x_dropped", printed_A_21(S, 1.0)), ("A_21_x=1.3", printed_A_21(S, x))):
            if label == "A_21_x=1.3":
                A_used = ca.substitute(A_used, x, 1.3)
            u = -ca.solve(G["B"], G["f"] - G["xdd"] + S.beta1 * S.deps + S.beta2 * A_used + eta * psi)
            sdot = _sdot_closed(n, u, G)
            res = sdot - (-eta * psi + G["d"])
            scale = (
                ca.fabs(G["f"])
                + ca.fabs(G["d"])
                + ca.fabs(G["xdd"])
                + S.beta1 * ca.fabs(S.deps)
                + S.beta2 * printed_A_terms(S)
                + eta
            )
            fn = function(
                "res", [S.t, S.eps, S.deps, *S.params, G["f"], G["Bv"], G["d"], G["xdd"], eta, phi], [res, scale]
            )
            r, sc = batch(fn, *cols)
            row[label] = float(np.max(np.abs(r) / sc))
        out[kind] = row
    return out


def stw_residuals(n: int, N: int, rng: np.random.Generator) -> dict[str, float]:
    """Residuals of ṡ − (32) for (28)-(30) with u_STW as printed (+z) and with −z."""
    S = surface_sx(n)
    G = _generic_symbols(n)
    k1, z = ca.SX.sym("k1", n), ca.SX.sym("z", n)  # k₂ enters only ż, which the substitution leaves alone
    P = _random_system(n, N, rng)
    A = printed_A_21(S, 1.0)
    u_eq = -ca.solve(G["B"], G["f"] - G["xdd"] + S.beta1 * S.deps + S.beta2 * A)  # (29)
    st = k1 * ca.sqrt(ca.fabs(S.s)) * ca.sign(S.s)
    rhs_32 = -st + z + G["d"]
    scale = (
        ca.fabs(G["f"])
        + ca.fabs(G["d"])
        + ca.fabs(G["xdd"])
        + S.beta1 * ca.fabs(S.deps)
        + S.beta2 * printed_A_terms(S)
        + ca.fabs(st)
        + ca.fabs(z)
    )
    cols = [P[k] for k in ("t", "eps", "deps", "beta1", "beta2", "alpha", "lam", "f", "B", "d", "xdd", "k1", "z")]
    out: dict[str, float] = {}
    for label, u_stw in (
        ("printed_plus_z", -ca.solve(G["B"], st + z)),
        ("corrected_minus_z", -ca.solve(G["B"], st - z)),
    ):
        sdot = _sdot_closed(n, u_eq + u_stw, G)
        res = sdot - rhs_32
        fn = function(
            "res", [S.t, S.eps, S.deps, *S.params, G["f"], G["Bv"], G["d"], G["xdd"], k1, z], [res, scale, res + 2 * z]
        )
        r, sc, r2 = batch(fn, *cols)
        out[f"{label}_max_rel_residual"] = float(np.max(np.abs(r) / sc))
        if label == "printed_plus_z":
            out["printed_residual_plus_2z_max_rel"] = float(np.max(np.abs(r2) / sc))
    return out


def _arm_points(N: int, rng: np.random.Generator) -> list[dict[str, Array]]:
    pts = []
    for _ in range(N):
        pts.append(
            {
                "t": rng.uniform(0, 5),
                "q": rng.uniform(-np.pi, np.pi, 2),
                "qd": rng.normal(size=2) * 2,
                "xd": rng.uniform(-np.pi, np.pi, 2),
                "xd_dot": rng.normal(size=2),
                "xd_ddot": rng.normal(size=2),
                "d": rng.normal(size=2) * 3,
                "z": rng.normal(size=2) * 5,
            }
        )
    return pts


def _law_sdot_fn() -> ca.Function:
    S = surface_sx(2)
    return function("sdot", [S.t, S.eps, S.deps, S.ddeps, *S.params], [S.s, S.sdot])


# the gains given to ntsmc.laws here; the expected closed loop is built from these numbers and this
# module's own ψ, never from the law object's attributes or methods
LAW_BETA1, LAW_BETA2, LAW_ALPHA, LAM_LAW = np.array([12.0, 9.0]), np.array([10.0, 6.0]), 0.3, 3.0
LAW_ETA, LAW_PHI = np.array([15.0, 11.0]), 0.05


def _psi_np(kind: str, s: Array, phi: float) -> Array:
    """The switching functions of (20) and Remark 8: sign, sat(s/φ), s/(‖s‖₂ + φ)."""
    if kind == "sign":
        return np.sign(s)
    if kind == "sat":
        return np.clip(s / phi, -1.0, 1.0)
    return s / (float(np.linalg.norm(s)) + phi)


def laws_ntsmc_residual(N: int, rng: np.random.Generator) -> dict[str, float]:
    """ntsmc.laws.NTSMC on the arm: its u into (1) with a random d; AD ṡ against −ηψ(s) + d.

    The expected ṡ is built from the gains passed in and this module's ψ (anisotropic β₁, β₂, η), not from
    the law's own switching function, so a wrong ψ or gain in ntsmc.laws cannot agree with itself.
    """

    arm = TwoLinkArm()
    fn = _law_sdot_fn()
    out = {}
    for kind in ("sign", "sat", "smooth"):
        law = NTSMC(
            arm,
            beta1=LAW_BETA1,
            beta2=LAW_BETA2,
            alpha=LAW_ALPHA,
            lam=LAM_LAW,
            eta=LAW_ETA,
            switching=kind,
            boundary_layer=LAW_PHI,
        )

        worst = 0.0
        for P in _arm_points(N, rng):
            u, s = law.control(P["t"], P["q"], P["qd"], P["xd"], P["xd_dot"], P["xd_ddot"], P["z"])
            acc = arm.f(P["q"], P["qd"], P["t"]) + arm.b(P["q"], P["qd"], P["t"]) @ u + P["d"]
            s_ad, sdot = (
                np.asarray(v).ravel()
                for v in fn(
                    P["t"],
                    P["q"] - P["xd"],
                    P["qd"] - P["xd_dot"],
                    acc - P["xd_ddot"],
                    LAW_BETA1,
                    LAW_BETA2,
                    LAW_ALPHA,
                    LAM_LAW,
                )
            )
            target = -LAW_ETA * _psi_np(kind, s_ad, LAW_PHI) + P["d"]
            scale = np.abs(sdot - P["d"]) + np.abs(P["d"]) + np.abs(arm.b(P["q"], P["qd"], P["t"]) @ u) + LAW_ETA + 1.0
            worst = max(
                worst, float(np.max(np.abs(sdot - target) / scale)), float(np.max(np.abs(s - s_ad) / (np.abs(s) + 1)))
            )
        out[kind] = worst
    return out


def laws_stw_residual(N: int, rng: np.random.Generator) -> dict[str, float]:
    """ntsmc.laws.STNTSMC on the arm: AD ṡ against (32), and z_update against Euler of ż = −k₂ sign(s)."""

    arm = TwoLinkArm()
    k1, k2 = np.array([9.0, 7.0]), np.array([5.0, 4.0])
    law = STNTSMC(arm, beta1=LAW_BETA1, beta2=LAW_BETA2, alpha=LAW_ALPHA, lam=LAM_LAW, k1=k1, k2=k2)

    fn = _law_sdot_fn()
    worst = worst_z = 0.0
    Ts = 1e-4
    for P in _arm_points(N, rng):
        u, s = law.control(P["t"], P["q"], P["qd"], P["xd"], P["xd_dot"], P["xd_ddot"], P["z"])
        acc = arm.f(P["q"], P["qd"], P["t"]) + arm.b(P["q"], P["qd"], P["t"]) @ u + P["d"]
        s_ad, sdot = (
            np.asarray(v).ravel()
            for v in fn(
                P["t"],
                P["q"] - P["xd"],
                P["qd"] - P["xd_dot"],
                acc - P["xd_ddot"],
                LAW_BETA1,
                LAW_BETA2,
                LAW_ALPHA,
                LAM_LAW,
            )
        )
        target = -k1 * np.sqrt(np.abs(s_ad)) * np.sign(s_ad) + P["z"] + P["d"]
        scale = np.abs(sdot) + np.abs(target) + np.abs(arm.b(P["q"], P["qd"], P["t"]) @ u) + 1.0
        worst = max(worst, float(np.max(np.abs(sdot - target) / scale)))
        # ż = −k₂ sign(s) of (32), one forward-Euler step (docs/equations.md, sampled-data loop)
        z_next = law.z_update(Ts, s, P["z"])
        worst_z = max(worst_z, float(np.max(np.abs(z_next - (P["z"] + Ts * (-k2 * np.sign(s_ad)))))))
    return {"sdot_vs_32_max_rel_residual": worst, "z_update_max_abs_error": worst_z}


def quasi_time_matrix(k1: float, k2: float, z_sign: float) -> Array:
    """The s-dynamics in ξ = (|s|^½ sign s, z) and the time τ with dt = |ξ₁| dτ (d = 0).

    ṡ = −k₁ξ₁ + z_sign·z, ż = −k₂ sign(s) give dξ₁/dτ = (−k₁ξ₁ + z_sign ξ₂)/2, dξ₂/dτ = −k₂ξ₁:
    a linear system on both sides of s = 0, so its eigenvalues decide stability.
    """
    return np.array([[-k1 / 2.0, z_sign / 2.0], [-k2, 0.0]])


def simulate_scalar_stw(
    k1: float, k2: float, z_sign: float, s0: float, z0: float, t_end: float, rtol: float = 1e-10
) -> tuple[float, float]:
    """Integrate ṡ = −k₁|s|^½ sign s + z_sign·z, ż = −k₂ sign s in τ-time up to t = t_end or ‖ξ‖ → 0.

    Returns (t reached, |s| there). In τ-time the system is linear and smooth
    (quasi_time_matrix); t = ∫|ξ₁| dτ.
    """
    Aq = quasi_time_matrix(k1, k2, z_sign)

    def rhs(_tau: float, y: Array) -> Array:
        xi = y[:2]
        return np.array([*(Aq @ xi), abs(xi[0])])

    def reached_t(_tau: float, y: Array) -> float:
        return y[2] - t_end

    def vanished(_tau: float, y: Array) -> float:
        return float(np.hypot(y[0], y[1])) - 1e-12

    reached_t.terminal = True
    vanished.terminal = True
    xi0 = np.array([np.sqrt(abs(s0)) * np.sign(s0), z0, 0.0])
    sol = solve_ivp(rhs, (0.0, 1e4), xi0, rtol=rtol, atol=1e-14 * rtol / 1e-10, events=(reached_t, vanished))
    y = sol.y[:, -1]
    return float(y[2]), float(y[0] ** 2)


def closed_loop_ntsmc() -> Record:
    rng = np.random.default_rng(SEED)
    generic = {f"n={n}": ntsmc_residuals(n, N_POINTS, rng) for n in (1, 2)}
    laws = laws_ntsmc_residual(300, rng)
    ok = all(r["A_21_x_dropped"] <= REL_TOL for g in generic.values() for r in g.values())
    laws_ok = all(v <= REL_TOL for v in laws.values())
    x_shows = min(r["A_21_x=1.3"] for g in generic.values() for r in g.values())
    worst = max(r["A_21_x_dropped"] for g in generic.values() for r in g.values())
    return Record(
        id="closed-loop-ntsmc",
        equations=["(20)", "(23)", "(24)"],
        claim=(
            "Substituting the NTSMC law (20) into (1) gives ṡ = −η sign(s) + d (24); with sat or s/(‖s‖+φ) "
            "(Remark 8) ṡ = −ηψ(s) + d."
        ),
        method=(
            "CasADi: f, b (any invertible matrix), d, ẍ₁d as free symbols; u of (20) (ψ = sign, sat, s/(‖s‖₂+φ)) "
            "substituted into ε̈ = f + d + bu − ẍ₁d, ṡ by AD of (3) (jtimes); residual ṡ − (−ηψ(s) + d) at 1000 "
            "random points per ψ for n = 1, 2 (cond(b) up to 100). The same with the printed (21) (x = 1.3). "
            "ntsmc.laws.NTSMC on the arm (β₁ = (12, 9), β₂ = (10, 6), η = (15, 11)): its u into (1) with random d, ṡ "
            "by AD at 300 random states per ψ, against −ηψ(s) + d built from these gains and this check's own ψ."
        ),
        verdict="holds" if ok else "fails",
        evidence={
            "tolerance_rel": REL_TOL,
            "generic_model_max_rel_residual": generic,
            "min_rel_residual_with_printed_x": x_shows,
            "ntsmc_laws_max_rel_residual": laws,
            "note": "(24) holds with A of (21), its x read as a multiplication sign (check surface-derivative).",
        },
        corrected=None if ok else "(24) is not reproduced; see the residuals.",
        headline=(
            f"ṡ − (−ηψ(s) + d): {g3(worst)} (sign, sat, smooth); ntsmc.laws against its own "
            f"closed loop {g3(max(laws.values()))}"
        ),
        reading="" if ok else "(20) and (21) as printed, x read as multiplication.",
        guarantees={"ntsmc_laws_ntsmc_gives_24": laws_ok},
    )


def closed_loop_stw() -> Record:
    rng = np.random.default_rng(SEED + 1)
    generic = {f"n={n}": stw_residuals(n, N_POINTS, rng) for n in (1, 2)}
    laws = laws_stw_residual(300, rng)
    eig_printed = np.linalg.eigvals(quasi_time_matrix(K1, K2, -1.0))
    eig_corrected = np.linalg.eigvals(quasi_time_matrix(K1, K2, +1.0))
    t_p, s_p = simulate_scalar_stw(K1, K2, -1.0, 0.01, 0.0, 2.0)
    t_c, s_c = simulate_scalar_stw(K1, K2, +1.0, 0.01, 0.0, 2.0)
    # the two integrations validated by a 100× tighter tolerance (the figures are read off them)
    t_p2, s_p2 = simulate_scalar_stw(K1, K2, -1.0, 0.01, 0.0, 2.0, rtol=1e-12)
    t_c2, _ = simulate_scalar_stw(K1, K2, +1.0, 0.01, 0.0, 2.0, rtol=1e-12)
    accuracy = max(abs(s_p2 - s_p) / s_p2, abs(t_c2 - t_c) / t_c2)
    if not accuracy <= SIM_REL_TOL:
        raise EvidenceError(
            f"the scalar super-twisting runs are not reproduced at a 100× tighter tolerance: {accuracy:.3g}"
        )
    printed_off = all(
        g["printed_plus_z_max_rel_residual"] > 1e-3 and g["printed_residual_plus_2z_max_rel"] <= REL_TOL
        for g in generic.values()
    )
    corrected_ok = all(g["corrected_minus_z_max_rel_residual"] <= REL_TOL for g in generic.values())
    laws_ok = laws["sdot_vs_32_max_rel_residual"] <= REL_TOL and laws["z_update_max_abs_error"] == 0.0
    if printed_off and corrected_ok:
        verdict = "corrected"
    elif not printed_off and corrected_ok:
        verdict = "holds"
    else:
        verdict = "fails"
    g2 = generic["n=2"]
    return Record(
        id="closed-loop-stw",
        equations=["(28)", "(29)", "(30)", "(31)", "(32)"],
        claim=(
            "Substituting (29) and (30) into (31) yields the super-twisting closed loop (32): ṡ = −k₁|s|^½ "
            "sign(s) + z + d, ż = −k₂ sign(s)."
        ),
        method=(
            "CasADi: u = u_eq + u_STW with u_eq of (29) and u_STW of (30) as printed (+z) and with −z, substituted "
            "into "
            "(1) with free f, b, d, ẍ₁d; ṡ by AD of (3); residual against (32) at 1000 random points for n = 1, 2. "
            "Stability of each sign: the s-dynamics in ξ = (|s|^½ sign s, z) and time dτ = dt/|ξ₁| are linear; "
            "eigenvalues for Table 1's k₁ = 9, k₂ = 5, and an integration from s(0) = 0.01, z(0) = 0. "
            "ntsmc.laws.STNTSMC on the arm at 300 random states (ṡ against (32), z_update against Euler of ż = −k₂ "
            "sign s)."
        ),
        verdict=verdict,
        evidence={
            "tolerance_rel": REL_TOL,
            "generic_model": generic,
            "quasi_time_eigenvalues_printed_plus_z": [complex(e).real for e in eig_printed]
            if np.all(np.isreal(eig_printed))
            else [str(complex(e)) for e in eig_printed],
            "quasi_time_eigenvalues_minus_z": [str(complex(e)) for e in eig_corrected],
            "printed_plus_z_from_s0_0.01": {"t_end": t_p, "abs_s_at_t_end": s_p},
            "minus_z_from_s0_0.01": {"t_at_xi_below_1e-12": t_c, "abs_s_there": s_c},
            "scalar_runs_accuracy_rel": accuracy,
            "ntsmc_laws": laws,
        },
        corrected=(
            "u_STW = −b⁻¹(k₁|s|^½ sign(s) − z), ż = −k₂ sign(s). The printed +z gives ṡ = −k₁|s|^½ sign(s) − z + d "
            "(residual against (32) exactly −2z), an unstable loop (a positive quasi-time eigenvalue). Equivalently "
            "(z ↦ −z): keep +z in u_STW and print ż = +k₂ sign(s)."
        )
        if verdict != "holds"
        else None,
        headline=(
            f"printed +z: residual = −2z (to {g3(g2['printed_residual_plus_2z_max_rel'])}), quasi-time eigenvalues "
            f"{[round(complex(e).real, 6) for e in eig_printed]}; −z: {g3(g2['corrected_minus_z_max_rel_residual'])}"
        ),
        reading=(
            "Refuted: (30) as printed, u_STW = −b⁻¹(k₁|s|^½ sign s + z) with ż = −k₂ sign s, yields (32). Substituting "
            "gives ṡ = −k₁|s|^½ sign s − z + d. No renaming rescues it: z ↦ −z turns the −z into +z but also ż = "
            "−k₂ sign s "
            "into ż = +k₂ sign s, and (32) prints both +z and ż = −k₂ sign s; both signs are explicit in (30) and "
            "(32). "
            "The loop as printed is unstable (quasi-time eigenvalue +0.5 for Table 1), so it is not a harmless "
            "convention either. One sign of (30) is a misprint; (32) is the loop of the cited super-twisting algorithm."
        )
        if verdict != "holds"
        else "",
        guarantees={"ntsmc_laws_stntsmc_gives_32": laws_ok},
    )
