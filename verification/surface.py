"""Checks on the surface (3): its derivative (21)/(23) and the nonsingularity claim."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from ntsmc import laws  # its functions looked up at each use: the check tests what ntsmc.laws holds then
from ntsmc.laws import STNTSMC, SurfaceParams
from ntsmc.plants import TwoLinkArm
from ntsmc.verification.record import Record, g3
from ntsmc.verification.symbolic import Array, batch, function, printed_A_21, printed_A_terms, surface_sx

SEED = 20150181  # fixed seed of every random sample in this module (paper: Article ID 181737)
N_RANDOM = 1000  # random points per dimension n (at least 1000 are required)
DIMS = (1, 2, 3)
# Two float64 evaluations of the same derivative in different operation orders
# differ by a few ulps of the largest term; 1e-12 of the summed term sizes leaves
# a factor ~1e3 for pow() of large arguments and still flags any wrong term.
REL_TOL = 1e-12
EPS_GUARD = 1e-9  # ntsmc.laws' default eps_guard (rad)


def _rel(a: Array, b: Array, scale: Array) -> float:
    """max |a − b| / scale over all points and components (scale > 0 where it matters)."""
    tiny = np.finfo(float).tiny
    return float(np.max(np.abs(a - b) / np.maximum(scale, tiny)))


def random_points(n: int, N: int, rng: np.random.Generator) -> dict[str, Array]:
    """Points (t, ε, ε̇, ε̈, β₁, β₂, α, λ) spread over decades: ‖ε‖ in [1e-6, 10]."""
    direction = rng.normal(size=(N, n))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    eps = direction * 10.0 ** rng.uniform(-6, 1, size=(N, 1))
    return {
        "t": rng.uniform(0.0, 5.0, N),
        "eps": eps,
        "deps": rng.normal(size=(N, n)) * 10.0 ** rng.uniform(-3, 1, size=(N, 1)),
        "ddeps": rng.normal(size=(N, n)) * 10.0,
        "beta1": 10.0 ** rng.uniform(-1, 2, size=(N, n)),
        "beta2": 10.0 ** rng.uniform(-1, 2, size=(N, n)),
        "alpha": rng.uniform(0.01, 0.99, N),
        "lam": 10.0 ** rng.uniform(-1, 1, N),
    }


def adversarial_points(rng: np.random.Generator) -> dict[str, Array]:
    """n = 2: tiny ‖ε‖ (down to just above the guard), α near 0 and 1, ε̇ ∥ ε, ⟂ ε, 0, random; t = 0 and 20."""
    rows = []
    for norm in (1.0001 * EPS_GUARD, 1e-8, 1e-6, 1e-3):
        for alpha in (1e-3, 0.25, 0.5, 0.999):
            for kind in ("parallel", "perpendicular", "zero", "random"):
                for t in (0.0, 20.0):
                    u = rng.normal(size=2)
                    u /= np.linalg.norm(u)
                    eps = norm * u
                    if kind == "parallel":
                        deps = 3.0 * u
                    elif kind == "perpendicular":
                        deps = 3.0 * np.array([-u[1], u[0]])
                    elif kind == "zero":
                        deps = np.zeros(2)
                    else:
                        deps = rng.normal(size=2)
                    rows.append((t, eps, deps, alpha))
    N = len(rows)
    return {
        "t": np.array([r[0] for r in rows]),
        "eps": np.array([r[1] for r in rows]),
        "deps": np.array([r[2] for r in rows]),
        "ddeps": rng.normal(size=(N, 2)),
        "beta1": np.full((N, 2), 12.0),
        "beta2": np.full((N, 2), 10.0),
        "alpha": np.array([r[3] for r in rows]),
        "lam": np.full(N, 3.0),
    }


def _fns(n: int) -> dict[str, ca.Function]:
    S = surface_sx(n)
    x = ca.SX.sym("x")
    args = [S.t, S.eps, S.deps, S.ddeps, *S.params]
    A_print = printed_A_21(S, x)
    res_x = A_print - S.A
    d2 = ca.jacobian(ca.jacobian(res_x, x), x)
    return {
        "derived": function("derived", args, [S.s, S.A, S.sdot, printed_A_terms(S)]),
        "printed": function("printed", args + [x], [A_print]),
        "sdot_23": function("sdot_23", args, [S.ddeps + S.beta1 * S.deps + S.beta2 * printed_A_21(S, 1.0)]),
        "linear_in_x": function("d2", args + [x], [d2]),
    }


def _eval(n: int, P: dict[str, Array], x_values: tuple[float, ...]) -> dict[str, object]:
    f = _fns(n)
    cols = [P["t"], P["eps"], P["deps"], P["ddeps"], P["beta1"], P["beta2"], P["alpha"], P["lam"]]
    s, A, sdot, scale = batch(f["derived"], *cols)
    out: dict[str, object] = {"points": int(P["t"].size)}
    N = P["t"].size
    for x in x_values:
        (Ap,) = batch(f["printed"], *cols, np.full(N, x))
        out[f"A_rel_residual_x={x:g}"] = _rel(Ap, A, scale)
    (sd23,) = batch(f["sdot_23"], *cols)
    sd_scale = np.abs(P["ddeps"]) + P["beta1"] * np.abs(P["deps"]) + P["beta2"] * scale
    out["sdot_rel_residual_23"] = _rel(sd23, sdot, sd_scale)
    (d2,) = batch(f["linear_in_x"], *cols, np.full(N, 1.3))
    out["residual_second_x_derivative_max"] = float(np.max(np.abs(d2)))
    out["_A"], out["_s"], out["_scale"] = A, s, scale
    return out


def _laws_residual(P: dict[str, Array], A: Array, s: Array, scale: Array) -> tuple[float, float]:

    rs, ra = 0.0, 0.0
    for i in range(P["t"].size):
        if np.linalg.norm(P["eps"][i]) < EPS_GUARD:
            continue
        p = SurfaceParams.build(
            P["eps"].shape[1], P["beta1"][i], P["beta2"][i], float(P["alpha"][i]), float(P["lam"][i]), EPS_GUARD
        )
        s_l = laws.surface(float(P["t"][i]), P["eps"][i], P["deps"][i], p)
        A_l = laws.surface_A(float(P["t"][i]), P["eps"][i], P["deps"][i], p)
        w_scale = (
            np.abs(P["deps"][i])
            + P["beta1"][i] * np.abs(P["eps"][i])
            + P["beta2"][i] * np.abs(s[i] - P["deps"][i] - P["beta1"][i] * P["eps"][i])
        )
        rs = max(rs, _rel(s_l, s[i], w_scale))
        ra = max(ra, _rel(A_l, A[i], scale[i]))
    return rs, ra


def _guard_residual(rng: np.random.Generator, n_points: int = 200) -> dict[str, float]:
    """ntsmc.laws' guarded s and A against AD of the guarded surface, ‖ε‖ in [0, ε_g) (ε = 0 included)."""

    S = surface_sx(2, guard=True)
    fn = function("guarded", [S.t, S.eps, S.deps, *S.params, S.eps_guard], [S.s, S.A])
    worst_s = worst_A = 0.0
    finite = True
    for k in range(n_points):
        u = rng.normal(size=2)
        u /= np.linalg.norm(u)
        eps = np.zeros(2) if k == 0 else u * EPS_GUARD * rng.uniform(0.0, 0.999)
        deps = rng.normal(size=2)
        t, alpha, lam = rng.uniform(0, 5), rng.uniform(0.01, 0.99), rng.uniform(0.1, 10)
        b1, b2 = 10.0 ** rng.uniform(-1, 2, 2), 10.0 ** rng.uniform(-1, 2, 2)
        s_ad, A_ad = (np.asarray(v).ravel() for v in fn(t, eps, deps, b1, b2, alpha, lam, EPS_GUARD))
        p = SurfaceParams.build(2, b1, b2, alpha, lam, EPS_GUARD)
        s_l, A_l = laws.surface(t, eps, deps, p), laws.surface_A(t, eps, deps, p)
        finite &= bool(np.all(np.isfinite(s_l)) and np.all(np.isfinite(A_l)))
        scale_A = math.exp(-lam * t) * EPS_GUARD ** (-2 * alpha) * (lam * np.abs(eps) + np.abs(deps))
        scale_s = np.abs(deps) + b1 * np.abs(eps) + b2 * math.exp(-lam * t) * EPS_GUARD ** (-2 * alpha) * np.abs(eps)
        worst_s = max(worst_s, _rel(s_l, s_ad, np.maximum(scale_s, 1e-300)))
        worst_A = max(worst_A, _rel(A_l, A_ad, np.maximum(scale_A, 1e-300)))
    return {"points": n_points, "s_rel_residual": worst_s, "A_rel_residual": worst_A, "all_finite": finite}


def surface_derivative() -> Record:
    rng = np.random.default_rng(SEED)
    x_values = (1.0, 1.3, 0.0, 2.0)
    per_n: dict[str, object] = {}
    worst = {f"A_rel_residual_x={x:g}": 0.0 for x in x_values}
    worst_lin = worst_sdot = worst_law_s = worst_law_A = 0.0
    for n in DIMS:
        P = random_points(n, N_RANDOM, rng)
        r = _eval(n, P, x_values)
        A, s, scale = r.pop("_A"), r.pop("_s"), r.pop("_scale")
        rs, ra = _laws_residual(P, A, s, scale)
        r["laws_s_rel_residual"], r["laws_A_rel_residual"] = rs, ra
        per_n[f"n={n}"] = r
    P = adversarial_points(rng)
    r = _eval(2, P, x_values)
    A, s, scale = r.pop("_A"), r.pop("_s"), r.pop("_scale")
    r["laws_s_rel_residual"], r["laws_A_rel_residual"] = _laws_residual(P, A, s, scale)
    per_n["adversarial(n=2)"] = r
    for r in per_n.values():
        assert isinstance(r, dict)
        for k in worst:
            worst[k] = max(worst[k], r[k])
        worst_sdot = max(worst_sdot, r["sdot_rel_residual_23"])
        worst_lin = max(worst_lin, r["residual_second_x_derivative_max"])
        worst_law_s = max(worst_law_s, r["laws_s_rel_residual"])
        worst_law_A = max(worst_law_A, r["laws_A_rel_residual"])
    guard = _guard_residual(rng)
    as_product_ok = worst["A_rel_residual_x=1"] <= REL_TOL and worst_sdot <= REL_TOL
    laws_ok = worst_law_A <= REL_TOL and worst_law_s <= REL_TOL
    guard_ok = guard["A_rel_residual"] <= REL_TOL and guard["s_rel_residual"] <= REL_TOL and guard["all_finite"]
    evidence = {
        "tolerance_rel": REL_TOL,
        "reading": "x in (21) is a multiplication sign: (−2α) x (εᵀε)^(−α−1) = (−2α)·(εᵀε)^(−α−1)",
        "max_rel_residual_A_21_x_as_product": worst["A_rel_residual_x=1"],
        "max_rel_residual_sdot_23": worst_sdot,
        "residual_is_affine_in_x": worst_lin == 0.0,
        # x as a free scalar: the residual vanishes only at x = 1 (the middle term is needed, and only once)
        "max_rel_residual_A_21_x_as_a_scalar_symbol": {
            "x=0": worst["A_rel_residual_x=0"],
            "x=1.3": worst["A_rel_residual_x=1.3"],
            "x=2": worst["A_rel_residual_x=2"],
        },
        "ntsmc_laws": {"max_rel_residual_s": worst_law_s, "max_rel_residual_A": worst_law_A, "agrees": laws_ok},
        "ntsmc_laws_guard_region": {**guard, "agrees": guard_ok},
        "per_sample_set": per_n,
    }
    verdict = "holds" if as_product_ok else "fails"
    return Record(
        id="surface-derivative",
        equations=["(3)", "(21)", "(23)"],
        claim="The time derivative of the surface (3) is ṡ = ε̈ + β₁ε̇ + β₂A (23) with A as printed in (21).",
        method=(
            "s(t, ε, ε̇) built from (3) in CasADi SX; ṡ = jtimes(s, (t, ε, ε̇), (1, ε̇, ε̈)) and "
            "A = jtimes(w, (t, ε), (1, ε̇)) for the terminal term w; compared with the printed (21), "
            "its x read as a multiplication sign, at 1000 random points for each n in {1, 2, 3} (‖ε‖ over "
            "1e-6..10, α in (0.01, 0.99)) and at 128 adversarial points (‖ε‖ down to 1.0001·ε_g, α in "
            "{0.001, 0.25, 0.5, 0.999}, ε̇ parallel/perpendicular/zero/random, t = 0 and 20); residuals "
            "relative to the summed sizes of the three terms of (21). x also kept as a free scalar symbol, to show "
            "that the printed middle term is needed exactly once. The same points against ntsmc.laws "
            "(surface, surface_A); for ‖ε‖ < ε_g (ε = 0 included) against AD of the guarded surface."
        ),
        verdict=verdict,
        evidence=evidence,
        corrected=None
        if verdict == "holds"
        else "A of (21) is not the derivative of the terminal term of (3); see evidence.",
        headline=(
            f"A(21), x read as ×: rel. residual {g3(worst['A_rel_residual_x=1'])} (ṡ of (23): {g3(worst_sdot)}); "
            f"as a scalar symbol x only x = 1 fits (x = 0: {g3(worst['A_rel_residual_x=0'])}); "
            f"ntsmc.laws {g3(worst_law_A)}"
        ),
        reading=(
            "The x in the middle term of (21), (−2α) x (εᵀε)^(−α−1)(εᵀε̇)ε, is read as a multiplication sign (the "
            "print uses juxtaposition elsewhere, and ×/x are easily confused in typesetting): (21) is then exactly "
            "the derivative of e^(−λt)(εᵀε)^(−α)ε along ε̇, to rounding. Read as a symbol, x has no definition in "
            "the paper; a state vector x ∈ ℝ²ⁿ would not even make the term dimensionally consistent (it already is "
            "an n-vector), and as a scalar the formula is right only for x = 1."
        ),
        guarantees={"ntsmc_laws_surface_and_A_agree": laws_ok, "ntsmc_laws_guard_region_agrees": guard_ok},
    )


# ------------------------------------------------------------------ nonsingularity
ALPHAS = tuple(round(0.05 * k, 2) for k in range(1, 20))  # 0.05 .. 0.95
RADII = tuple(10.0**-k for k in range(2, 13))  # ‖ε‖ from 1e-2 to 1e-12
FIT_POINTS = 5  # the slope is fitted over the five smallest radii (1e-8 .. 1e-12)
SLOPE_TOL = 0.02  # fitted log-log slopes against the predicted exponents (lower-order terms decay by ≥ 1e-4 there)
FIT_ALPHA_MIN = 0.15  # exponents are compared to SLOPE_TOL from here up (see nonsingularity)


def growth_exponents(beta2: tuple[float, float], t: float = 1.0) -> dict[str, dict[str, float]]:
    """Fitted exponent p in ‖·‖ ~ ‖ε‖^p as ε → 0 for ‖β₂w‖ (the part of s that depends on ε's size) and A.

    Two ways of approaching ε = 0: the reaching phase (ε̇ fixed, not parallel to ε) and the sliding surface
    s = 0 (ε̇ = −β₁ε − β₂w). A bounded quantity has p ≥ 0. A is the AD derivative (unguarded).
    """
    S = surface_sx(2)
    fn = function("nonsing", [S.t, S.eps, S.deps, *S.params], [S.beta2 * S.w, S.A])
    b1 = np.array([12.0, 12.0])
    b2 = np.array(beta2)
    u = np.array([0.6, 0.8])
    out: dict[str, dict[str, float]] = {}
    for alpha in ALPHAS:
        rows = {"w": [], "A_reaching": [], "A_sliding": []}
        for rad in RADII:
            eps = rad * u
            w_term = np.asarray(fn(t, eps, np.zeros(2), b1, b2, alpha, 3.0)[0]).ravel()
            deps_reach = np.array([1.0, -0.5])
            deps_slide = -b1 * eps - w_term  # on s = 0
            A_r = np.asarray(fn(t, eps, deps_reach, b1, b2, alpha, 3.0)[1]).ravel()
            A_s = np.asarray(fn(t, eps, deps_slide, b1, b2, alpha, 3.0)[1]).ravel()
            rows["w"].append(np.linalg.norm(w_term))
            rows["A_reaching"].append(np.linalg.norm(A_r))
            rows["A_sliding"].append(np.linalg.norm(A_s))
        lr = np.log10(RADII[-FIT_POINTS:])
        out[f"{alpha:g}"] = {
            k: float(np.polyfit(lr, np.log10(np.maximum(v[-FIT_POINTS:], 1e-300)), 1)[0]) for k, v in rows.items()
        }
    return out


def predicted_exponents(alpha: float, isotropic: bool) -> dict[str, float]:
    """Leading exponents derived by hand: β₂w ~ ‖ε‖^(1−2α); A ~ ‖ε‖^(−2α) (reaching, from r^(−α)ε̇);
    on s = 0, ε̇ ~ −β₂e^(−λt)‖ε‖^(−2α)ε makes A ~ (1 − 2α)‖ε‖^(1−4α) — for isotropic β and α = ½ that leading
    term vanishes and A = −λw (exponent 0)."""
    slide = 0.0 if (isotropic and abs(alpha - 0.5) < 1e-12) else 1.0 - 4.0 * alpha
    return {"w": 1.0 - 2.0 * alpha, "A_reaching": -2.0 * alpha, "A_sliding": slide}


def _law_u_growth() -> dict[str, object]:
    """|u| of ntsmc.laws.STNTSMC (Table 1, arm) as ε → 0, at t = 0, on the surface and in the reaching phase."""

    law = STNTSMC(TwoLinkArm())
    p = law.surface_params
    xd, vd, ad = np.array([1.0, 0.8]), np.array([0.3, 0.0]), np.array([0.0, 0.08])
    u_dir = np.array([0.6, 0.8])
    table = {}
    for rad in (1e-2, 1e-4, 1e-6, 1e-8, 1e-10, 0.0):
        eps = rad * u_dir
        r = max(float(eps @ eps), p.eps_guard**2)
        w = p.beta2 * r ** (-p.alpha) * eps
        slide = -p.beta1 * eps - w
        u_s, _ = law.control(0.0, xd + eps, vd + slide, xd, vd, ad, np.zeros(2))
        u_r, _ = law.control(0.0, xd + eps, vd + np.array([1.0, -0.5]), xd, vd, ad, np.zeros(2))
        table[f"{rad:g}"] = {"sliding_|u|": float(np.linalg.norm(u_s)), "reaching_|u|": float(np.linalg.norm(u_r))}
    return table


def nonsingularity() -> Record:
    iso = growth_exponents((10.0, 10.0))
    aniso = growth_exponents((10.0, 5.0))
    worst_fit = 0.0
    signs_agree = True
    for table, isotropic in ((iso, True), (aniso, False)):
        for a, row in table.items():
            pred = predicted_exponents(float(a), isotropic)
            for k in row:
                # below α = 0.15 the next term (exponent 1 − 2α vs 1 − 4α) is within 2α < 0.3 of the leading one
                # and still contributes at ‖ε‖ = 1e-12: only the sign (bounded or not) is compared there
                if float(a) >= FIT_ALPHA_MIN:
                    worst_fit = max(worst_fit, abs(row[k] - pred[k]))
                signs_agree &= (row[k] >= -SLOPE_TOL) == (pred[k] >= 0)
    bounded = lambda table, key: [float(a) for a, row in table.items() if row[key] >= -SLOPE_TOL]  # noqa: E731
    s_ok = bounded(iso, "w")
    reach_ok = bounded(iso, "A_reaching")
    slide_ok_iso = bounded(iso, "A_sliding")
    slide_ok_aniso = bounded(aniso, "A_sliding")
    fits = worst_fit <= SLOPE_TOL and signs_agree
    return Record(
        id="nonsingularity",
        equations=["(3)", "(20)", "(21)", "(29)"],
        claim=(
            "The surface (3) and the controls (20)/(28) contain no singularity for any exponent 0 < α < 1 "
            "(Remark 5, Conclusions): they stay bounded as ε → 0."
        ),
        method=(
            "Exponent p of ‖·‖ ~ ‖ε‖^p fitted (log-log, ‖ε‖ = 1e-8..1e-12) for the terminal term β₂w of s and for A "
            "(CasADi AD, no guard), t = 1, λ = 3, β₁ = 12, β₂ = 10 (Table 1) and β₂ = diag(10, 5), α = 0.05..0.95, "
            "approaching ε = 0 in the reaching phase (ε̇ = (1, −0.5)) and along the sliding surface s = 0; against "
            "the hand-derived exponents 1 − 2α, −2α, 1 − 4α. u = −b⁻¹[… + β₂A …] is bounded iff A is (ε̇ bounded). "
            "|u| of ntsmc.laws.STNTSMC (Table 1, with the ε_g guard) on the arm at t = 0 as ε → 0."
        ),
        verdict="holds"
        if len(s_ok) == len(reach_ok) == len(slide_ok_iso) == len(slide_ok_aniso) == len(ALPHAS)
        else "fails",
        evidence={
            "max_fit_error_vs_predicted_exponent_alpha_ge_0.15": worst_fit,
            "boundedness_agrees_with_prediction_all_alpha": signs_agree,
            "fits_predictions": fits,
            "alpha_with_s_bounded": s_ok,
            "alpha_with_u_bounded_reaching_phase": reach_ok,
            "alpha_with_u_bounded_on_surface_isotropic_beta": slide_ok_iso,
            "alpha_with_u_bounded_on_surface_beta2_diag_10_5": slide_ok_aniso,
            "table1_alpha_0.3": {
                "exponents_isotropic": iso["0.3"],
                "s": "bounded (→ 0 like ‖ε‖^0.4)",
                "u_reaching": "unbounded like ‖ε‖^-0.6",
                "u_on_surface": "unbounded like ‖ε‖^-0.2",
                "u_on_surface_in_time": "|A| ~ (T_s − t)^((1−4α)/(2α)) = (T_s − t)^(-1/3)",
            },
            "ntsmc_laws_|u|_table1_t0": _law_u_growth(),
            "exponents_isotropic": iso,
            "exponents_beta2_diag_10_5": aniso,
        },
        corrected=(
            "A of (21) contains (εᵀε)^(−α)ε̇, the singularity Remark 5 attributes to (17)-(18): as ε → 0 with ε̇ ≠ 0 "
            "(reaching phase) A, hence u of (20)/(28), grows like ‖ε‖^(−2α) for every α in (0, 1). On the sliding "
            "surface A ~ ‖ε‖^(1−4α): u stays bounded only for α ≤ 1/4 (and, for β₁, β₂ multiples of I, at α = 1/2, "
            "where A = −λw). s itself is bounded only for α ≤ 1/2 (the term ~ ‖ε‖^(1−2α)). Table 1's α = 0.3: s → 0, "
            "u unbounded (‖ε‖^−0.2 on the surface). Implementations need a guard (ntsmc: ε_g)."
        ),
        headline=(
            f"s bounded for α ≤ {max(s_ok) if s_ok else '—'}; u on s = 0 for α ≤ "
            f"{max((a for a in slide_ok_iso if a < 0.5), default='—')} (and 0.5, β ∝ I); reaching phase: "
            f"{'for no α' if not reach_ok else reach_ok}; α = 0.3: |u| ~ ‖ε‖^{g3(iso['0.3']['A_sliding'])} on s = 0"
        ),
        reading=(
            "Refuted under every reading tried, the most charitable last: (i) s and u bounded as ε → 0 for every "
            "α ∈ (0, 1): u grows like ‖ε‖^(−2α) in the reaching phase for every α; (ii) 'nonsingular' in the sense of "
            "the NTSM literature, u bounded during sliding (on s = 0): only for α ≤ 1/4, not for Table 1's α = 0.3 "
            "(‖ε‖^(−0.2)); (iii) only the surface s bounded: only for α ≤ 1/2, and the claim names the controls. The "
            "factor e^(−λt) is positive at every finite t and does not remove the singularity."
        ),
        guarantees={"fitted_exponents_match_hand_derivation": fits},
    )
