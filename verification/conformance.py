"""The C core (fmu_src/core) against the CasADi expressions of s, A and u.

Two access paths to the same C code: ntsmc.native (ctypes, for s and A, which the FMU
does not output) and the controller FMUs themselves (FMI 2.0 and 3.0 through fmpy, with
the reference and the nominal model M₀, h₀ = C₀ + G₀ taken from inputs), for u and s of
every law built on the surface (3), and for the ST integral state z across doStep.

c-conformance does this at n = 2 joints (the arm, the two-joint FMUs); c-conformance-n at n = 1, 3 and 6, through
ntsmc.native at n, the FMI 2.0 controllers for n joints and the FMI 3.0 array controller instantiated with n, against
the same expressions built in CasADi for n joints.
"""

from __future__ import annotations

import math
from functools import lru_cache

import casadi as ca
import numpy as np

from ntsmc import native
from ntsmc.fmu import CONTROLLER_INPUTS, LAW_INDEX, Slave, locate, locate_controller
from ntsmc.registry import GAINS, LAW_NAMES, SURFACE_GAINS, get_law
from ntsmc.verification.record import Record, g3
from ntsmc.verification.symbolic import Array, batch, function, surface_sx

SEED = 20150186
N_SURFACE = 10_000  # points for s and A through ntsmc.native
N_FMU = 1000  # points per FMU instance; 2 instances × 5 laws × 2 FMI versions = 20,000 points
# The C and the CasADi evaluations differ in operation order: a few ulps of the summed term sizes,
# times cond(M0) ≤ 1e2 for u. 1e-10 (the required figure) holds everywhere, the guard region included,
# because residuals are measured against the summed sizes of the terms, which do not cancel.
REL_TOL = 1e-10
SIGN_SKIP_REL = 1e-12  # a point whose s_i is within this (relative) of 0 can switch sign(s) between C and CasADi
LAWS = LAW_NAMES  # every law of the registry: one without a CasADi term below fails its conformance


def _guarded(n: int = 2) -> tuple[ca.Function, ca.Function]:
    """(s, A, term scale) of the guarded surface (AD) and u of each law for n joints, from the definitions."""
    S = surface_sx(n, guard=True)
    e, de, b1, b2, a, lam, eg = S.eps, S.deps, S.beta1, S.beta2, S.alpha, S.lam, S.eps_guard
    r = ca.fmax(ca.dot(e, e), eg * eg)
    decay = ca.exp(-lam * S.t)
    # summed sizes of the terms of A (the guarded r is constant below ε_g, so its middle term is absent there)
    mid = ca.if_else(ca.dot(e, e) >= eg * eg, 2 * a * r ** (-a - 1) * ca.fabs(ca.dot(e, de)) * ca.fabs(e), 0 * e)
    A_scale = decay * (lam * r ** (-a) * ca.fabs(e) + mid + r ** (-a) * ca.fabs(de))
    s_scale = ca.fabs(de) + b1 * ca.fabs(e) + b2 * decay * r ** (-a) * ca.fabs(e)
    surf = function("guarded_surface", [S.t, e, de, b1, b2, a, lam, eg], [S.s, S.A, s_scale, A_scale])
    # the laws for the arm-shaped model f = −M₀⁻¹h₀, b = M₀⁻¹ (Assumption 1: M₀ invertible)
    M0v, h0, xdd, z = ca.SX.sym("M0", n * n), ca.SX.sym("h0", n), ca.SX.sym("xdd", n), ca.SX.sym("z", n)
    k1, k2, eta = ca.SX.sym("k1", n), ca.SX.sym("k2", n), ca.SX.sym("eta", n)
    phi, law = ca.SX.sym("phi"), ca.SX.sym("law")
    M0 = ca.reshape(M0v, n, n).T  # row-major input, as the FMU's M0[i,j]
    f = -ca.solve(M0, h0)
    b = ca.inv(M0)
    s = S.s
    terms = {
        0: k1 * ca.sqrt(ca.fabs(s)) * ca.sign(s) - z,  # (30) in the (32) convention
        1: eta * ca.sign(s),
        2: eta * ca.fmin(ca.fmax(s / phi, -1), 1),
        3: eta * s / (ca.norm_2(s) + phi),
    }
    term = terms[3]
    for k in (2, 1, 0):
        term = ca.if_else(law == k, terms[k], term)
    bracket = f - xdd + b1 * de + b2 * S.A
    u = -ca.solve(b, bracket + term)
    u_scale = ca.fabs(h0) + ca.mtimes(ca.fabs(M0), ca.fabs(xdd) + b1 * ca.fabs(de) + b2 * A_scale + ca.fabs(term))
    lawf = function(
        "guarded_law",
        [S.t, e, de, b1, b2, a, lam, eg, M0v, h0, xdd, z, k1, k2, eta, phi, law],
        [u, s, u_scale, s_scale],
    )
    return surf, lawf


def _ctsmc(n: int = 2) -> ca.Function:
    """u and s of C-TSMC (52) for n joints and the arm-shaped model (b = M₀⁻¹, f = −M₀⁻¹h₀), from (52), and their term
    sizes.

    s = e + β sig(ė)^γ, u = b⁻¹[−f + ẍ_d − sig(ė)^(2−γ)/(βγ) − η₁s − η₂ sig(s)^φ] = h₀ + M₀(ẍ_d − …).
    """
    e, de, M0v, h0, xdd = (
        ca.SX.sym("e", n),
        ca.SX.sym("de", n),
        ca.SX.sym("M0", n * n),
        ca.SX.sym("h0", n),
        ca.SX.sym("xdd", n),
    )
    beta, eta1, eta2, gamma, phi = (
        ca.SX.sym("beta", n),
        ca.SX.sym("eta1", n),
        ca.SX.sym("eta2", n),
        ca.SX.sym("g"),
        ca.SX.sym("p"),
    )
    M0 = ca.reshape(M0v, n, n).T

    def sig(x: ca.SX, power: ca.SX) -> ca.SX:
        return ca.fabs(x) ** power * ca.sign(x)

    s = e + beta * sig(de, gamma)
    v = xdd - sig(de, 2 - gamma) / (beta * gamma) - eta1 * s - eta2 * sig(s, phi)
    u = h0 + ca.mtimes(M0, v)
    v_scale = ca.fabs(xdd) + ca.fabs(de) ** (2 - gamma) / (beta * gamma) + eta1 * ca.fabs(s) + eta2 * ca.fabs(s) ** phi
    u_scale = ca.fabs(h0) + ca.mtimes(ca.fabs(M0), v_scale)
    s_scale = ca.fabs(e) + beta * ca.fabs(de) ** gamma
    return function("ctsmc_52", [e, de, M0v, h0, xdd, beta, eta1, eta2, gamma, phi], [u, s, u_scale, s_scale])


@lru_cache(maxsize=None)
def ctsmc_function(n: int = 2) -> ca.Function:
    return _ctsmc(n)


@lru_cache(maxsize=None)
def guarded_functions(n: int = 2) -> tuple[ca.Function, ca.Function]:
    return _guarded(n)


def _eps(rng: np.random.Generator, N: int, n: int = 2) -> Array:
    """ε (n joints) over decades 1e-12..1 (the guard ε_g = 1e-9 inside), a few exact zeros."""
    u = rng.normal(size=(N, n))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    eps = u * 10.0 ** rng.uniform(-12, 0, size=(N, 1))
    eps[rng.random(N) < 0.01] = 0.0
    return eps


def surface_conformance(rng: np.random.Generator, n: int = 2, points: int = N_SURFACE) -> dict[str, float]:
    """ntsmc.native.surface (C, n joints) against AD of the guarded surface at `points` fuzzed points."""

    surf, _ = guarded_functions(n)
    N = points
    t = rng.uniform(0, 5, N)
    eps = _eps(rng, N, n)
    deps = rng.normal(size=(N, n)) * 10.0 ** rng.uniform(-3, 1, size=(N, 1))
    b1, b2 = 10.0 ** rng.uniform(-0.5, 1.7, (N, n)), 10.0 ** rng.uniform(-0.5, 1.7, (N, n))
    alpha, lam = rng.uniform(0.01, 0.99, N), 10.0 ** rng.uniform(-1, 1, N)
    eg = 10.0 ** rng.uniform(-12, -6, N)
    s_ad, A_ad, s_sc, A_sc = batch(surf, t, eps, deps, b1, b2, alpha, lam, eg)
    worst_s = worst_A = worst_s_guard = worst_A_guard = 0.0
    for i in range(N):
        par = {"beta1": b1[i], "beta2": b2[i], "alpha": alpha[i], "lambda": lam[i], "eps_guard": eg[i]}
        s_c, A_c = native.surface(native.law_params("st-ntsmc", par, keys=SURFACE_GAINS, n=n), t[i], eps[i], deps[i])
        rs = float(np.max(np.abs(s_c - s_ad[i]) / np.maximum(s_sc[i], 1e-300)))
        ra = float(np.max(np.abs(A_c - A_ad[i]) / np.maximum(A_sc[i], 1e-300)))
        if np.linalg.norm(eps[i]) < eg[i]:
            worst_s_guard, worst_A_guard = max(worst_s_guard, rs), max(worst_A_guard, ra)
        else:
            worst_s, worst_A = max(worst_s, rs), max(worst_A, ra)
    return {
        "points": N,
        "points_in_guard": int(np.sum(np.linalg.norm(eps, axis=1) < eg)),
        "s_max_rel": worst_s,
        "A_max_rel": worst_A,
        "s_max_rel_guard": worst_s_guard,
        "A_max_rel_guard": worst_A_guard,
    }


def _random_params(rng: np.random.Generator) -> dict[str, float]:
    return {
        "beta1[1]": 10.0 ** rng.uniform(-0.3, 1.7),
        "beta1[2]": 10.0 ** rng.uniform(-0.3, 1.7),
        "beta2[1]": 10.0 ** rng.uniform(-0.3, 1.7),
        "beta2[2]": 10.0 ** rng.uniform(-0.3, 1.7),
        "alpha": rng.uniform(0.05, 0.95),
        "lambda": 10.0 ** rng.uniform(-1, 1),
        "eps_guard": 10.0 ** rng.uniform(-11, -7),
        "k1": 10.0 ** rng.uniform(-0.3, 1.7),
        "k2": 10.0 ** rng.uniform(-0.3, 1.7),
        "eta[1]": 10.0 ** rng.uniform(0, 1.7),
        "eta[2]": 10.0 ** rng.uniform(0, 1.7),
        "boundary_layer": 10.0 ** rng.uniform(-2, 0),
        "beta[1]": 10.0 ** rng.uniform(-0.5, 1.5),
        "beta[2]": 10.0 ** rng.uniform(-0.5, 1.5),
        "eta1[1]": 10.0 ** rng.uniform(0, 1.7),
        "eta1[2]": 10.0 ** rng.uniform(0, 1.7),
        "eta2[1]": 10.0 ** rng.uniform(0, 1.7),
        "eta2[2]": 10.0 ** rng.uniform(0, 1.7),
        "gamma": rng.uniform(1.05, 1.95),
        "phi": rng.uniform(0.05, 0.95),
    }


def start_values(vr: dict[str, int], par: dict[str, float]) -> dict[str, float]:
    """The parameters by the FMU's own names: a scalar gain the FMU declares per joint (k1[1], k1[2]) gets both."""
    out = {}
    for name, value in par.items():
        if name in vr:
            out[name] = value
        elif f"{name}[1]" in vr:
            out.update({f"{name}[{i}]": value for i in (1, 2)})
        else:
            raise ValueError(f"the controller FMU has no parameter {name!r}")
    return out


def _sign_change_rates(par: dict[str, float], t_surf: float, eps: Array, h: float) -> Array:
    """ε̇ that puts s_i(t) a little on the side of the terminal term w_i and s_i(t + h) on the other side.

    s = ε̇ + β₁ε + w with w = β₂e^(−λt)r^(−α)ε: ε̇ = −β₁ε − w + δ with δ_i = 0.1·(1 − e^(−λh))·w_i gives
    s(t) = δ and s(t + h) = δ − (1 − e^(−λh))w = −0.9(1 − e^(−λh))w: the sign of s changes within the step, so a
    doStep that evaluated s at t + h instead of t would integrate z the wrong way.
    """
    b1 = np.array([par["beta1[1]"], par["beta1[2]"]])
    b2 = np.array([par["beta2[1]"], par["beta2[2]"]])
    r = max(float(eps @ eps), par["eps_guard"] ** 2)
    w = b2 * math.exp(-par["lambda"] * t_surf) * r ** (-par["alpha"]) * eps
    return -b1 * eps - w + 0.1 * (1.0 - math.exp(-par["lambda"] * h)) * w


def fmu_conformance(fmi: int, law: str, rng: np.random.Generator, instances: int = 2) -> dict[str, float]:
    """u, s and z of the controller FMU against the CasADi law at `instances` × N_FMU fuzzed points.

    Both FMU paths are driven: at about a third of the steps doStep follows the inputs without a read of the
    outputs (the FMU then evaluates s_k itself for the z update); for ST-NTSMC, some of those steps are
    built so that s changes sign within the step (_sign_change_rates). z is compared after every step with
    the Euler step of ż = −k₂ sign(s_k), s_k from CasADi.
    """

    _, lawf = guarded_functions()
    inputs = list(CONTROLLER_INPUTS)
    outputs = ["tau[1]", "tau[2]", "s[1]", "s[2]", "z[1]", "z[2]"]
    rows: list[dict[str, object]] = []
    for inst in range(instances):
        par = _random_params(rng)
        t0 = float(rng.uniform(-2, 2))  # the master's start time: the surface's t counts from it
        with Slave(locate("controller", fmi), f"conformance{inst}") as sl:
            sl.set_start(
                {
                    "law": LAW_INDEX[law],
                    "use_external_reference": True,
                    "use_external_model": True,
                    **start_values(sl.vr, par),
                }
            )
            sl.initialize(t0)
            # one long first step, so that the points cover surface times t - t0 in [0, 2] s
            # (inputs at their start values 0: s = 0, z stays)
            t = t0 + float(rng.uniform(0, 2))
            sl.fmu.doStep(currentCommunicationPoint=t0, communicationStepSize=t - t0)
            setf = sl.fmu.setReal if fmi == 2 else sl.fmu.setFloat64
            getf = sl.fmu.getReal if fmi == 2 else sl.fmu.getFloat64
            vin = [sl.vr[n] for n in inputs]
            vout = [sl.vr[n] for n in outputs]
            eps = _eps(rng, N_FMU)
            for k in range(N_FMU):
                h = float(10.0 ** rng.uniform(-4, -2))
                read = bool(rng.random() >= 1 / 3)
                qd = rng.uniform(-np.pi, np.pi, 2)
                q = qd + eps[k]
                vd = rng.normal(size=2)
                if not read and law == "st-ntsmc" and rng.random() < 0.5:
                    qdot = vd + _sign_change_rates(par, t - t0, eps[k], h)
                else:
                    qdot = vd + rng.normal(size=2) * 10.0 ** rng.uniform(-3, 1)
                ad = rng.normal(size=2)
                L = rng.normal(size=(2, 2))
                M0 = L @ L.T + 0.1 * np.eye(2)  # symmetric positive definite, like an inertia matrix
                h0 = rng.normal(size=2) * 10
                setf(vin, [*q, *qdot, *qd, *vd, *ad, *M0.ravel(), *h0])
                out = getf(vout) if read else [math.nan] * 6
                sl.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
                z_after = np.array(getf([sl.vr["z[1]"], sl.vr["z[2]"]]))
                rows.append(
                    {
                        "inst": inst,
                        "t": t - t0,
                        "e": q - qd,
                        "de": qdot - vd,
                        "M0": M0.ravel(),
                        "h0": h0,
                        "ad": ad,
                        "u": np.array(out[0:2]),
                        "s": np.array(out[2:4]),
                        "z": np.array(out[4:6]),
                        "read": read,
                        "h": h,
                        "z_after": z_after,
                        "par": par,
                    }
                )
                t += h
    N = len(rows)
    col = lambda key: np.array([r[key] for r in rows], dtype=float)  # noqa: E731
    pcol = lambda key: np.array([r["par"][key] for r in rows], dtype=float)  # noqa: E731
    read = np.array([r["read"] for r in rows])
    # z before each step: the previous step's z_after (0 at the start of an instance: inputs at 0 gave s = 0)
    z_before = np.array(
        [rows[i - 1]["z_after"] if i and rows[i - 1]["inst"] == rows[i]["inst"] else np.zeros(2) for i in range(N)],
        dtype=float,
    )
    if law == "c-tsmc":
        u_ad, s_ad, u_sc, s_sc = batch(
            ctsmc_function(),
            col("e"),
            col("de"),
            col("M0"),
            col("h0"),
            col("ad"),
            np.stack([pcol("beta[1]"), pcol("beta[2]")], 1),
            np.stack([pcol("eta1[1]"), pcol("eta1[2]")], 1),
            np.stack([pcol("eta2[1]"), pcol("eta2[2]")], 1),
            pcol("gamma"),
            pcol("phi"),
        )
    else:
        cols = [
            col("t"),
            col("e"),
            col("de"),
            np.stack([pcol("beta1[1]"), pcol("beta1[2]")], 1),
            np.stack([pcol("beta2[1]"), pcol("beta2[2]")], 1),
            pcol("alpha"),
            pcol("lambda"),
            pcol("eps_guard"),
            col("M0"),
            col("h0"),
            col("ad"),
            z_before,
            np.stack([pcol("k1")] * 2, 1),  # one k₁, k₂ for both joints (start_values)
            np.stack([pcol("k2")] * 2, 1),
            np.stack([pcol("eta[1]"), pcol("eta[2]")], 1),
            pcol("boundary_layer"),
            np.full(N, LAW_INDEX[law]),
        ]
        u_ad, s_ad, u_sc, s_sc = batch(lawf, *cols)
    u_c, s_c, z_c = col("u"), col("s"), col("z")
    rs = np.max(np.abs(s_c - s_ad) / s_sc, axis=1)
    ru = np.max(np.abs(u_c - u_ad) / u_sc, axis=1)
    near = np.zeros(N, dtype=bool)
    if law in ("st-ntsmc", "ntsmc-sign"):
        near = np.any(np.abs(s_ad) <= SIGN_SKIP_REL * s_sc, axis=1)
    in_guard = np.linalg.norm(col("e"), axis=1) < (pcol("eps_guard") if law != "c-tsmc" else 0.0)
    z_read_err = float(np.max(np.abs(z_c[read] - z_before[read]))) if read.any() else 0.0
    # z after the step: Euler of ż = −k₂ sign(s_k) for ST-NTSMC, unchanged for the other laws
    k2 = pcol("k2")[:, None]
    z_exp = z_before - col("h")[:, None] * k2 * np.sign(s_ad) if law == "st-ntsmc" else z_before
    zmask = ~near
    z_err_read = float(np.max(np.abs(col("z_after") - z_exp)[zmask & read])) if np.any(zmask & read) else 0.0
    z_err_noread = float(np.max(np.abs(col("z_after") - z_exp)[zmask & ~read])) if np.any(zmask & ~read) else 0.0
    crossing = np.zeros(N, dtype=bool)
    if law == "st-ntsmc":  # the no-read steps at which s has another sign at t + h than at t (CasADi)
        surf, _ = guarded_functions()
        s_next, _, _, _ = batch(surf, col("t") + col("h"), *cols[1:8])
        crossing = ~read & np.any(np.sign(s_next) != np.sign(s_ad), axis=1) & ~near
    rr = read & ~near
    extra = {}
    if law == "st-ntsmc":
        # the same comparison against the printed (30) (+z) fails: the check can tell the conventions apart
        cols_p = list(cols)
        cols_p[11] = -z_before
        u_p, _, _, _ = batch(lawf, *cols_p)
        extra["printed_plus_z_u_max_rel"] = float(np.max((np.abs(u_c - u_p) / u_sc)[rr]))
        extra["no_read_steps_with_s_near_a_sign_change"] = int(crossing.sum())
    return {
        **extra,
        "points": N,
        "points_read": int(read.sum()),
        "points_doStep_without_read": int((~read).sum()),
        "points_in_guard": int(in_guard.sum()),
        "skipped_sign_of_s_near_0": int(near.sum()),
        "u_max_rel": float(ru[rr].max()),
        "s_max_rel": float(rs[read].max()),
        "u_max_rel_guard": float(ru[in_guard & rr].max()) if np.any(in_guard & rr) else 0.0,
        "z_read_equals_state": z_read_err == 0.0,
        "z_update_max_abs_error_after_read": z_err_read,
        "z_update_max_abs_error_without_read": z_err_noread,
        "z_update_max_abs_error": max(z_err_read, z_err_noread, z_read_err),
    }


def c_conformance() -> Record:
    rng = np.random.default_rng(SEED)
    surf = surface_conformance(rng)
    fmus = {f"fmi{v}/{law}": fmu_conformance(v, law, rng) for v in (2, 3) for law in LAWS}
    worst = max(
        surf["s_max_rel"],
        surf["A_max_rel"],
        surf["s_max_rel_guard"],
        surf["A_max_rel_guard"],
        *(max(r["u_max_rel"], r["s_max_rel"]) for r in fmus.values()),
    )
    z_ok = all(r["z_update_max_abs_error"] == 0.0 and r["z_read_equals_state"] for r in fmus.values())
    crossings = sum(r.get("no_read_steps_with_s_near_a_sign_change", 0) for r in fmus.values())
    ok = worst <= REL_TOL and z_ok
    total = surf["points"] + sum(r["points"] for r in fmus.values())
    no_read = sum(r["points_doStep_without_read"] for r in fmus.values())
    return Record(
        id="c-conformance",
        equations=["(3)", "(20)", "(21)", "(28)", "(29)", "(30)", "(52)"],
        claim=(
            "The C core inside the FMUs computes the same s, A, u and z as the equations (an implementation "
            "claim of ntsmc, not of the paper)."
        ),
        method=(
            f"s, A: ntsmc.native.surface (the C core by ctypes) at {N_SURFACE} fuzzed points (‖ε‖ 1e-12..1 and 0, "
            "ε_g 1e-12..1e-6, α in (0.01, 0.99)) against AD of the guarded surface. u, s: the controller FMUs "
            "(FMI 2.0 and 3.0, external reference and nominal model M₀ SPD, h₀) for every law (ST-NTSMC, NTSMC "
            f"sign/sat/smooth, C-TSMC), {2 * N_FMU} fuzzed points each with random parameters and doStep sizes "
            "1e-4..1e-2 s, against (20)/(28)-(30) and (52) in CasADi with b = M₀⁻¹, f = −M₀⁻¹h₀. A third of the steps "
            "call doStep without reading the outputs first; for ST-NTSMC half of those change the sign of s within the "
            "step. z after every doStep against the Euler step of ż = −k₂ sign(s_k) (unchanged for the other laws), "
            "exactly. Residuals relative to the summed term sizes."
        ),
        verdict="holds" if ok else "fails",
        evidence={
            "tolerance_rel": REL_TOL,
            "total_points": total,
            "max_rel_residual": worst,
            "native_surface": surf,
            "fmus": fmus,
            "z_update_exact": z_ok,
            "doStep_without_read": no_read,
            "no_read_steps_with_sign_change_of_s": crossings,
        },
        corrected=None if ok else "the C core deviates from the equations beyond the tolerance; see evidence.",
        headline=(
            f"{total:,} points (native + FMI 2/3, 5 laws), max rel. residual {g3(worst)}; z after doStep exact: "
            f"{z_ok} ({no_read:,} steps without a read, {crossings} across a sign change of s)"
        ),
        subject="ntsmc",
    )


# ---- n joints: the same comparison at the joint counts of the n-joint controllers ----------------------------

JOINTS_N = (1, 3, 6)  # the FMI 2.0 variants' joint counts (ntsmc.fmu.CONTROLLER_JOINTS_FMI2); the array FMU at each
N_SURFACE_N = 200  # s, A points per n through ntsmc.native.surface
N_LAW_N = 40  # u, s, z points per law and n through ntsmc.native.control (random parameters at every point)
N_FMU_N = 40  # points per law, n and FMU (the FMI 2.0 variant and the FMI 3.0 array FMU with its n set)
# REL_TOL's reason assumes cond(M₀) ≤ 1e2: the fuzzed nominal inertias have eigenvalues in [0.1, 10].
M0_EIGENVALUES = (0.1, 10.0)


def _random_params_n(rng: np.random.Generator, n: int) -> dict[str, float | Array]:
    """Gains by registry key, each joint gain drawn per joint (a C index error between joints shows)."""

    def joint(lo: float, hi: float) -> Array:
        return 10.0 ** rng.uniform(lo, hi, n)

    return {
        "beta1": joint(-0.3, 1.7),
        "beta2": joint(-0.3, 1.7),
        "alpha": float(rng.uniform(0.05, 0.95)),
        "lambda": float(10.0 ** rng.uniform(-1, 1)),
        "eps_guard": float(10.0 ** rng.uniform(-11, -7)),
        "k1": joint(-0.3, 1.7),
        "k2": joint(-0.3, 1.7),
        "eta": joint(0, 1.7),
        "boundary_layer": float(10.0 ** rng.uniform(-2, 0)),
        "beta": joint(-0.5, 1.5),
        "eta1": joint(0, 1.7),
        "eta2": joint(0, 1.7),
        "gamma": float(rng.uniform(1.05, 1.95)),
        "phi": float(rng.uniform(0.05, 0.95)),
    }


def _law_gains(law: str, par: dict[str, float | Array]) -> dict[str, float | Array]:

    keys = get_law(law).gains
    return {k: v for k, v in par.items() if k in keys}


def _spd(rng: np.random.Generator, n: int) -> Array:
    """A symmetric positive definite M₀ (n × n) with eigenvalues in M0_EIGENVALUES, exactly symmetric."""
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    lo, hi = M0_EIGENVALUES
    M = (Q * 10.0 ** rng.uniform(math.log10(lo), math.log10(hi), n)) @ Q.T
    return (M + M.T) / 2  # the n-joint solve takes only a symmetric M0 (a + b = b + a exactly)


def _point_n(rng: np.random.Generator, n: int, eps: Array, qdot_err: Array | None = None) -> dict[str, Array]:
    """One fuzzed input point: q = q_d + ε, q̇ = q̇_d + ε̇, M₀ SPD, random h₀, q̈_d."""
    qd = rng.uniform(-np.pi, np.pi, n)
    vd = rng.normal(size=n)
    de = rng.normal(size=n) * 10.0 ** rng.uniform(-3, 1) if qdot_err is None else qdot_err
    return {
        "q": qd + eps,
        "qdot": vd + de,
        "q_d": qd,
        "qdot_d": vd,
        "qddot_d": rng.normal(size=n),
        "M0": _spd(rng, n),
        "h0": rng.normal(size=n) * 10,
    }


def _casadi_n(law: str, n: int, rows: list[dict[str, object]]) -> tuple[Array, Array, Array, Array]:
    """(u, s, u scale, s scale) of the CasADi law for n joints at the rows (keys t, e, de, M0, h0, ad, z, par)."""

    N = len(rows)

    def col(key: str) -> Array:
        return np.array([r[key] for r in rows], dtype=float).reshape(N, -1)

    def pcol(key: str) -> Array:
        return np.array([np.broadcast_to(r["par"][key], (n,)) for r in rows], dtype=float)  # type: ignore[index]

    def scol(key: str) -> Array:
        return np.array([r["par"][key] for r in rows], dtype=float)  # type: ignore[index]

    if law == "c-tsmc":
        return tuple(  # type: ignore[return-value]
            batch(
                ctsmc_function(n),
                col("e"),
                col("de"),
                col("M0"),
                col("h0"),
                col("ad"),
                pcol("beta"),
                pcol("eta1"),
                pcol("eta2"),
                scol("gamma"),
                scol("phi"),
            )
        )
    _, lawf = guarded_functions(n)
    return tuple(  # type: ignore[return-value]
        batch(
            lawf,
            col("t"),
            col("e"),
            col("de"),
            pcol("beta1"),
            pcol("beta2"),
            scol("alpha"),
            scol("lambda"),
            scol("eps_guard"),
            col("M0"),
            col("h0"),
            col("ad"),
            col("z"),
            pcol("k1"),
            pcol("k2"),
            pcol("eta"),
            scol("boundary_layer"),
            np.full(N, LAW_INDEX[law]),
        )
    )


def _residuals_n(law: str, n: int, rows: list[dict[str, object]]) -> dict[str, float | int | bool]:
    """u, s (where read) against CasADi and z after the step against the Euler step of ż = −k₂ sign(s_k), exactly."""
    N = len(rows)
    u_ad, s_ad, u_sc, s_sc = _casadi_n(law, n, rows)
    read = np.array([bool(r["read"]) for r in rows])
    u_c = np.array([r["u"] for r in rows], dtype=float).reshape(N, n)
    s_c = np.array([r["s"] for r in rows], dtype=float).reshape(N, n)
    z = np.array([r["z"] for r in rows], dtype=float).reshape(N, n)
    z_after = np.array([r["z_after"] for r in rows], dtype=float).reshape(N, n)
    h = np.array([r["h"] for r in rows], dtype=float)[:, None]
    near = np.zeros(N, dtype=bool)
    if law in ("st-ntsmc", "ntsmc-sign"):
        near = np.any(np.abs(s_ad) <= SIGN_SKIP_REL * s_sc, axis=1)
    rr = read & ~near
    ru = np.max(np.abs(u_c - u_ad) / u_sc, axis=1)
    rs = np.max(np.abs(s_c - s_ad) / s_sc, axis=1)
    if law == "st-ntsmc":
        k2 = np.array([r["par"]["k2"] for r in rows], dtype=float).reshape(N, n)  # type: ignore[index]
        z_exp = z - h * k2 * np.sign(s_ad)
    else:
        z_exp = z
    z_err = float(np.max(np.abs(z_after - z_exp)[~near])) if np.any(~near) else 0.0
    extra: dict[str, int] = {}
    if law != "c-tsmc":
        eg = np.array([r["par"]["eps_guard"] for r in rows], dtype=float)  # type: ignore[index]
        in_guard = int(np.sum(np.linalg.norm(np.array([r["e"] for r in rows], dtype=float), axis=1) < eg))
    else:
        in_guard = 0
    if law == "st-ntsmc":  # the no-read steps at which s has another sign at t + h than at t (CasADi)
        surf, _ = guarded_functions(n)

        def pc(key: str) -> Array:
            return np.array([np.broadcast_to(r["par"][key], (n,)) for r in rows], dtype=float)  # type: ignore[index]

        def sc(key: str) -> Array:
            return np.array([r["par"][key] for r in rows], dtype=float)  # type: ignore[index]

        t_next = np.array([float(r["t"]) + float(r["h"]) for r in rows])  # type: ignore[arg-type]
        e = np.array([r["e"] for r in rows], dtype=float).reshape(N, n)
        de = np.array([r["de"] for r in rows], dtype=float).reshape(N, n)
        args = (pc("beta1"), pc("beta2"), sc("alpha"), sc("lambda"), sc("eps_guard"))
        s_next = batch(surf, t_next, e, de, *args)[0]
        crossing = ~read & np.any(np.sign(s_next) != np.sign(s_ad), axis=1) & ~near
        extra["no_read_steps_with_s_near_a_sign_change"] = int(crossing.sum())
    return {
        **extra,
        "points": N,
        "points_doStep_without_read": int((~read).sum()),
        "points_in_guard": in_guard,
        "skipped_sign_of_s_near_0": int(near.sum()),
        "u_max_rel": float(ru[rr].max()) if rr.any() else 0.0,
        "s_max_rel": float(rs[read].max()) if read.any() else 0.0,
        "z_update_max_abs_error": z_err,
    }


def native_laws_n(n: int, law: str, rng: np.random.Generator) -> dict[str, float | int | bool]:
    """ntsmc.native.control and integral_update (C, n joints) at N_LAW_N points, new random gains at each."""

    rows: list[dict[str, object]] = []
    eps = _eps(rng, N_LAW_N, n)
    for k in range(N_LAW_N):
        par = _random_params_n(rng, n)
        p = native.law_params(law, _law_gains(law, par), n=n)
        x = _point_n(rng, n, eps[k])
        t = float(rng.uniform(0, 2))
        z = rng.normal(size=n)
        h = float(10.0 ** rng.uniform(-4, -2))
        u, s = native.control(law, p, t, x["q"], x["qdot"], x["q_d"], x["qdot_d"], x["qddot_d"], x["M0"], x["h0"], z)
        z_after = native.integral_update(law, p, h, s, z)
        rows.append(
            {
                "t": t,
                "e": x["q"] - x["q_d"],  # the C core's e (q − q_d rounds ε: near 0 a large relative change)
                "de": x["qdot"] - x["qdot_d"],
                "M0": x["M0"].ravel(),
                "h0": x["h0"],
                "ad": x["qddot_d"],
                "z": z,
                "u": u,
                "s": s,
                "read": True,
                "h": h,
                "z_after": z_after,
                "par": par,
            }
        )
    return _residuals_n(law, n, rows)


def _sign_change_rates_n(par: dict[str, float | Array], t_surf: float, eps: Array, h: float) -> Array:
    """ε̇ with which s_i changes sign within the step (as _sign_change_rates, n joints, per-joint gains)."""
    b1, b2 = np.asarray(par["beta1"]), np.asarray(par["beta2"])
    lam, alpha, eg = float(par["lambda"]), float(par["alpha"]), float(par["eps_guard"])  # type: ignore[arg-type]
    r = max(float(eps @ eps), eg**2)
    w = b2 * math.exp(-lam * t_surf) * r ** (-alpha) * eps
    return -b1 * eps - w + 0.1 * (1.0 - math.exp(-lam * h)) * w


def fmu_conformance_n(fmi: int, n: int, law: str, rng: np.random.Generator) -> dict[str, float | int | bool]:
    """u, s, z of an n-joint controller FMU at N_FMU_N fuzzed points against the CasADi law for n joints.

    fmi = 2: the FMI 2.0 variant for n joints (scalar names q[1]..q[n], M0[i,j]); fmi = 3: the FMI 3.0 array FMU
    with its structural parameter n set in configuration mode. A third of the steps call doStep without a read
    (for ST-NTSMC half of those with a sign change of s within the step); z after every doStep, exactly.
    """

    par = _random_params_n(rng, n)
    t0 = float(rng.uniform(-2, 2))
    rows: list[dict[str, object]] = []
    with Slave(locate_controller(n if fmi == 2 else None), f"conformance-n{n}") as sl:
        f = sl.fmu
        if fmi == 3:
            f.enterConfigurationMode()
            f.setInt32([sl.vr["n"]], [n])
            f.exitConfigurationMode()
        setf = f.setReal if fmi == 2 else f.setFloat64
        getf = f.getReal if fmi == 2 else f.getFloat64

        def vrs(name: str, matrix: bool = False) -> list[int]:
            if fmi == 3:
                return [sl.vr[name]]
            if matrix:
                return [sl.vr[f"{name}[{i},{j}]"] for i in range(1, n + 1) for j in range(1, n + 1)]
            return [sl.vr[f"{name}[{i}]"] for i in range(1, n + 1)]

        sl.set_start({"law": LAW_INDEX[law], "use_external_reference": True, "use_external_model": True})
        for key, value in _law_gains(law, par).items():
            if GAINS[key].shape == "joint":
                setf(vrs(key), [float(x) for x in np.asarray(value)])
            else:
                sl.set_start({key: float(value)})  # type: ignore[arg-type]
        sl.initialize(t0)
        t = t0 + float(rng.uniform(0, 2))  # one long first step (inputs at their start values: s = 0)
        f.doStep(currentCommunicationPoint=t0, communicationStepSize=t - t0)
        vin = [v for name in ("q", "qdot", "q_d", "qdot_d", "qddot_d") for v in vrs(name)]
        vin += vrs("M0", matrix=True) + vrs("h0")
        vout = vrs("tau") + vrs("s") + vrs("z")
        vz = vrs("z")

        def get(v: list[int], count: int) -> Array:
            return np.array(getf(v) if fmi == 2 else getf(v, count), dtype=float)

        z = get(vz, n)
        eps = _eps(rng, N_FMU_N, n)
        for k in range(N_FMU_N):
            h = float(10.0 ** rng.uniform(-4, -2))
            read = bool(rng.random() >= 1 / 3)
            rates = None
            if not read and law == "st-ntsmc" and rng.random() < 0.5:
                rates = _sign_change_rates_n(par, t - t0, eps[k], h)
            x = _point_n(rng, n, eps[k], rates)
            values = [*x["q"], *x["qdot"], *x["q_d"], *x["qdot_d"], *x["qddot_d"], *x["M0"].ravel(), *x["h0"]]
            setf(vin, [float(v) for v in values])
            out = get(vout, 3 * n) if read else np.full(3 * n, math.nan)
            f.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            z_after = get(vz, n)
            if read and not np.array_equal(out[2 * n :], z):
                raise RuntimeError(f"{sl.path.name}: z read before doStep is not the state z of the last step")
            rows.append(
                {
                    "t": t - t0,
                    "e": x["q"] - x["q_d"],  # the C core's e (q − q_d rounds ε: near 0 a large relative change)
                    "de": x["qdot"] - x["qdot_d"],
                    "M0": x["M0"].ravel(),
                    "h0": x["h0"],
                    "ad": x["qddot_d"],
                    "z": z,
                    "u": out[:n],
                    "s": out[n : 2 * n],
                    "read": read,
                    "h": h,
                    "z_after": z_after,
                    "par": par,
                }
            )
            z = z_after
            t += h
    return _residuals_n(law, n, rows)


def c_conformance_n() -> Record:
    """c-conformance at the joint counts of the n-joint controllers (JOINTS_N): native and both n-joint FMUs."""
    rng = np.random.default_rng(SEED + 1)
    per_n: dict[str, dict[str, object]] = {}
    for n in JOINTS_N:
        surf = surface_conformance(rng, n, N_SURFACE_N)
        paths: dict[str, dict[str, float | int | bool]] = {}
        for law in LAWS:
            paths[f"native/{law}"] = native_laws_n(n, law, rng)
            for v in (2, 3):
                paths[f"fmi{v}/{law}"] = fmu_conformance_n(v, n, law, rng)
        worst = max(
            surf["s_max_rel"],
            surf["A_max_rel"],
            surf["s_max_rel_guard"],
            surf["A_max_rel_guard"],
            *(max(float(r["u_max_rel"]), float(r["s_max_rel"])) for r in paths.values()),
        )
        per_n[str(n)] = {
            "points": int(surf["points"] + sum(int(r["points"]) for r in paths.values())),
            "max_rel_residual": worst,
            "z_update_exact": all(r["z_update_max_abs_error"] == 0.0 for r in paths.values()),
            "native_surface": surf,
            "laws": paths,
        }
    worst = max(float(r["max_rel_residual"]) for r in per_n.values())  # type: ignore[arg-type]
    z_ok = all(bool(r["z_update_exact"]) for r in per_n.values())
    ok = worst <= REL_TOL and z_ok
    total = sum(int(r["points"]) for r in per_n.values())  # type: ignore[call-overload]
    per = "; ".join(
        f"n = {k}: {int(r['points']):,} points, max rel. residual {g3(float(r['max_rel_residual']))}"  # type: ignore[call-overload]
        for k, r in per_n.items()
    )
    return Record(
        id="c-conformance-n",
        equations=["(3)", "(20)", "(21)", "(28)", "(29)", "(30)", "(52)"],
        claim=(
            "The C core computes the same s, A, u and z as the equations for any joint count n: at n = 1, 3 and 6, "
            "through ntsmc.native and through the n-joint controller FMUs (an implementation claim of ntsmc)."
        ),
        method=(
            f"For each n in {', '.join(map(str, JOINTS_N))}: s, A by ntsmc.native.surface at {N_SURFACE_N} fuzzed "
            "points against AD of the guarded surface for n joints (ε over 1e-12..1 and 0); u, s and z of every law "
            f"by ntsmc.native.control and integral_update at {N_LAW_N} points each (new random gains at each point, "
            "per-joint gains drawn per joint), and by the FMI 2.0 controller for n joints and the FMI 3.0 array "
            f"controller instantiated with that n, {N_FMU_N} points each (a third of the doSteps without a read, for "
            "ST-NTSMC half of those with a sign change of s within the step; z after every doStep exactly against "
            "the Euler step of ż = −k₂ sign(s_k)), against (20)/(28)-(30) and "
            "(52) built in CasADi for n joints with b = M₀⁻¹, f = −M₀⁻¹h₀; M₀ symmetric positive definite with "
            f"eigenvalues in [{M0_EIGENVALUES[0]}, {M0_EIGENVALUES[1]}] (cond ≤ 1e2, the premise of the tolerance), "
            "random h₀. Residuals relative to the summed term sizes."
        ),
        verdict="holds" if ok else "fails",
        evidence={
            "tolerance_rel": REL_TOL,
            "joints": list(JOINTS_N),
            "total_points": total,
            "max_rel_residual": worst,
            "z_update_exact": z_ok,
            "per_n": per_n,
        },
        corrected=None
        if ok
        else "the C core deviates from the equations at some n beyond the tolerance; see evidence.",
        headline=f"{per} (native, FMI 2 variants, FMI 3 arrays; 5 laws); z after doStep exact: {z_ok}",
        subject="ntsmc",
    )
