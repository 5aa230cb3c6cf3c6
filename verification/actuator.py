"""Checks of ntsmc's own actuator options (docs/equations.md, "Actuator limits", "Implicit discretisation").

* ``actuator-anti-windup``: the conditioned integrator (S4) on fuzzed states of the arm, by the C core
  (ntsmc.native.control_step) against the guarantees G1-G3 derived there, the Python oracle
  (ntsmc.actuator) bit for bit, and G4's consequence on a loop whose limit holds for seconds.
* ``implicit-discretisation``: the implicit super-twisting step (I1)-(I5) in the discrete
  closed loop s_{k+1} = s_k + Ts(ν_k − δ̂_k + d̄_k): the exact fixed point s = 0 without
  perturbation, the two-sample convergence of (I2), and the steady-state bound (I7)
  |s| ≤ L Ts² against simulation at three sample times, with the explicit scheme beside it; the
  zero-order-hold landing (I6) on fuzzed states down to ε = 0, and the arm's implicit loops (peak |τ|
  not above the explicit loop's, at most 1 % torque sign reversals from t = 2 s).

Both are claims of ntsmc (subject ``ntsmc``): a failure is a failure of ntsmc.
"""

from __future__ import annotations

import math

import numpy as np

from ntsmc import actuator, native
from ntsmc.laws import SurfaceParams, make_law, surface
from ntsmc.plants import ArmParams, TwoLinkArm
from ntsmc.plants.arm import inertia_ratio
from ntsmc.scenarios import get_scenario, heavier_nominal_scenario, run
from ntsmc.verification.record import Record, g3

SEED = 20260613
N_FUZZ = 2000


def _arm_state(rng: np.random.Generator) -> dict[str, np.ndarray | float]:
    """A random state, reference and integral of the arm, large enough that limits of 1..30 N·m bind."""
    return {
        "t": float(rng.uniform(0.0, 5.0)),
        "q": rng.uniform(-3.0, 3.0, 2),
        "qdot": rng.uniform(-5.0, 5.0, 2),
        "qd": rng.uniform(-3.0, 3.0, 2),
        "qd_dot": rng.uniform(-2.0, 2.0, 2),
        "qd_ddot": rng.uniform(-2.0, 2.0, 2),
        "z": rng.uniform(-20.0, 20.0, 2),
    }


def _box(M0: np.ndarray, tau_max: np.ndarray) -> np.ndarray:
    """Z of (S3) computed independently (numpy's inverse, no ordering shared with the core)."""
    return np.abs(np.linalg.inv(M0)) @ tau_max


def anti_windup() -> Record:
    rng = np.random.default_rng(SEED)
    arm = ArmParams()
    model = TwoLinkArm(arm)
    bound_violations = deepening = unconditioned_mismatch = oracle_mismatch = saturated = 0
    worst_ratio = 0.0
    for k in range(N_FUZZ):
        x = _arm_state(rng)
        implicit = k % 2 == 1
        tau_max = rng.uniform(1.0, 30.0, 2) if k % 4 != 3 else np.full(2, 1e5)  # a quarter that rarely binds
        Ts = float(10.0 ** rng.uniform(-4, -2))
        M0, C0, G0 = native.arm_terms(arm, x["q"], x["qdot"])
        h0 = C0 + G0
        st = np.zeros(native.STATE_LEN)
        st[:2] = x["z"]
        if implicit:  # a primed implicit state with a random estimate and prediction
            st[2:4] = rng.uniform(-5.0, 5.0, 2)
            st[4:6] = rng.uniform(-1.0, 1.0, 2)
            st[6] = 1.0
        gains = {"tau_max": list(tau_max), "discretisation": "implicit" if implicit else "explicit"}
        args = (Ts, x["t"], x["q"], x["qdot"], x["qd"], x["qd_dot"], x["qd_ddot"], M0.reshape(4), h0)
        tau, s, nxt = native.control_step("st-ntsmc", gains, *args, st)
        free = {"tau_max": math.inf, "discretisation": gains["discretisation"]}
        u, _, nxt_free = native.control_step("st-ntsmc", free, *args, st)
        Z = _box(M0.reshape(2, 2), tau_max)
        dw = np.linalg.solve(M0.reshape(2, 2), tau - u)
        sat = bool(np.any(tau != u))
        saturated += sat
        zn = nxt[:2]
        # G1: the bound, to 1e-12 relative (the core's Z and numpy's differ in the last bits)
        ratio = float(np.max(np.abs(zn) / Z))
        worst_ratio = max(worst_ratio, ratio)
        bound_violations += ratio > 1.0 + 1e-12
        # G2: an applied step (z moved and was not projected) never opposes the shortfall
        step = zn - x["z"]
        inside = np.abs(zn) < Z * (1.0 - 1e-12)
        deepening += int(np.sum((step * dw < -1e-300) & inside & (np.abs(dw) > 1e-12 * (1.0 + np.abs(u)))))
        # G3: unsaturated and inside the box: the unconditioned update
        if not sat and np.all(np.abs(nxt_free[:2]) < Z):
            unconditioned_mismatch += int(not np.array_equal(zn, nxt_free[:2]))
        # the Python oracle, bit for bit
        law = make_law("st-ntsmc", model, **gains)
        pst = actuator.ActuatorState(st[:2].copy(), st[2:4].copy(), st[4:6].copy(), bool(st[6]))
        ptau, ps, _, pnext = law.control_step(Ts, x["t"], x["q"], x["qdot"], x["qd"], x["qd_dot"], x["qd_ddot"], pst)
        same = (
            np.array_equal(ptau, tau)
            and np.array_equal(ps, s)
            and np.array_equal(pnext.z, zn)
            and (not implicit or (np.array_equal(pnext.dhat, nxt[2:4]) and np.array_equal(pnext.spred, nxt[4:6])))
        )
        oracle_mismatch += int(not same)
    # G4's consequence on a loop: the mismatch scenario at 15 N·m holds the limit for seconds

    sc = get_scenario("mismatch")
    runs = {aw: run(sc, "st-ntsmc", {"tau_max": 15.0, "anti_windup": aw}) for aw in ("none", "conditioned")}
    q2 = np.linspace(-math.pi, math.pi, 721)
    zbar = np.zeros(2)
    for a in q2:
        M0, _, _ = native.arm_terms(sc.nominal, np.array([0.0, a]), np.zeros(2))
        zbar = np.maximum(zbar, _box(M0.reshape(2, 2), np.array([15.0, 15.0])))
    zmax = {aw: np.abs(r.z).max(axis=0).tolist() for aw, r in runs.items()}
    sat_s = {aw: float((np.abs(r.tau[:-1]) >= 15.0).any(axis=1).sum() * sc.Ts) for aw, r in runs.items()}
    g4_bound = bool(np.all(np.asarray(zmax["conditioned"]) <= zbar * (1 + 1e-9)))
    holds = bound_violations == 0 and deepening == 0 and unconditioned_mismatch == 0 and g4_bound
    guarantees = {"python oracle = C core bit for bit on the fuzzed states": oracle_mismatch == 0}
    headline = (
        f"{N_FUZZ} fuzzed states ({saturated} saturated): max |z⁺|/Z = {g3(worst_ratio)}, deepening steps "
        f"{deepening}, G3 mismatches {unconditioned_mismatch}; mismatch at 15 N·m ({g3(sat_s['conditioned'])} s "
        f"saturated): max|z| {g3(max(zmax['conditioned']))} (Z̄ ≥ {g3(float(zbar.min()))}) vs plain "
        f"{g3(max(zmax['none']))}"
    )
    return Record(
        id="actuator-anti-windup",
        equations=["(30)", "(32)", "(47)"],
        claim=(
            "With a torque limit, the conditioned super-twisting integrator of ntsmc keeps |z_i| ≤ Z_i(q) (S3) (G1), "
            "never applies a step that deepens the saturation (G2), is the unconditioned update when nothing "
            "saturates (G3), and so bounds the state from which convergence resumes (G4)."
        ),
        method=(
            f"{N_FUZZ} fuzzed arm states (half explicit, half implicit with a primed state; τmax 1..30 N·m, Ts "
            "1e-4..1e-2 s) through ntsmc.native.control_step; Z and Δw recomputed with numpy's inverse; the same "
            "states through the Python oracle ntsmc.actuator; the mismatch scenario at τmax = 15 N·m with and "
            "without the conditioning, against Z̄ = max over q₂ of Z (721 points)."
        ),
        verdict="holds" if holds else "fails",
        evidence={
            "fuzzed": N_FUZZ,
            "saturated": saturated,
            "max_z_over_Z": worst_ratio,
            "bound_violations": bound_violations,
            "deepening_steps": deepening,
            "g3_mismatches": unconditioned_mismatch,
            "oracle_mismatches": oracle_mismatch,
            "zbar_15Nm": zbar.tolist(),
            "max_abs_z_15Nm": zmax,
            "saturated_seconds_15Nm": sat_s,
        },
        corrected=None
        if holds
        else "the conditioned integrator does not keep the guarantees G1-G3 of docs/equations.md",
        headline=headline,
        subject="ntsmc",
        guarantees=guarantees,
    )


def _scalar_loop(
    Ts: float, T: float, k1: float, k2: float, A: float, w: float, implicit: bool, s0: float = 0.5, b: float = 1.0
) -> np.ndarray:
    """s_k of ṡ = b ν + d, d = A sin(w t) + 0.3 held-input exact: d̄_k = ∫d/Ts over the sample; b the loop gain
    of (I8) (b = 1: the nominal model)."""
    K = int(round(T / Ts))
    s, z, dhat, spred, primed = s0, 0.0, 0.0, 0.0, False
    out = np.empty(K + 1)
    for k in range(K + 1):
        t = k * Ts
        out[k] = s
        if implicit:
            if primed:
                dhat = dhat + (s - spred) / Ts
            shat, zp, nu = actuator.implicit_st(s, z, Ts, k1, k2)
            v = nu - dhat
            z, spred, primed = zp, shat, True
        else:
            v = -k1 * math.sqrt(abs(s)) * math.copysign(1.0, s) * (s != 0.0) + z
            z = z - Ts * k2 * (1.0 if s > 0 else -1.0 if s < 0 else 0.0)
        dbar = A * (math.cos(w * t) - math.cos(w * (t + Ts))) / (w * Ts) + 0.3
        s = s + Ts * (b * v + dbar)
    return out


# (I8) on either side of b = 4/3, the scalar loop of (I7) (d = sin 2t + 0.3, L = 2, k₂ = 5) at Ts = 1e-3: inside,
# its last second is at the level L Ts²/b of a perturbation ramping at L (the lag of (I5) scaled by 1/b; 1 % for
# the sinusoid's curvature over the loop's few samples of memory); outside, the linear loop of the band (I2) grows
# until it leaves the band: |s| above θ = Ts² k₂, where the branch (I3) holds it in a bounded orbit
GAIN_SIDES = (1.3, 1.37)


def _loop_gain() -> dict[str, object]:
    """(I8): the spectral radius of landing_loop on both sides of 4/3, the scalar implicit loop with b there, and
    the arm with a payload on the nominal model only (b up to 1.1 and 1.5) from the end of the stiff phase."""
    Ts, T, k2, L = 1e-3, 4.0, 5.0, 2.0
    scalar = []
    for b in GAIN_SIDES:
        out = _scalar_loop(Ts, T, 9.0, k2, 1.0, 2.0, True, b=b)
        last = float(np.max(np.abs(out[-1000:])))
        radius = float(max(abs(np.linalg.eigvals(actuator.landing_loop(b)))))
        inside = b < actuator.LANDING_GAIN_LIMIT
        ok = (radius < 1.0 and last <= 1.01 * L * Ts * Ts / b) if inside else (radius > 1.0 and last > Ts * Ts * k2)
        scalar.append({"b": b, "spectral_radius": radius, "max_s_last_second": last, "ok": ok})
    t_x = actuator.stiff_until(Ts, np.full(2, 12.0), np.full(2, 10.0), 0.3, 3.0, 1e-9)
    arm = []
    for payload in (0.1, 0.5):
        sc = heavier_nominal_scenario(payload).with_(Ts=Ts)
        r = run(sc, "st-ntsmc", {"discretisation": "implicit"})
        b_max = max(float(inertia_ratio(sc.plant, sc.nominal, q)[-1]) for q in r.q[::50])
        d = np.diff(r.tau[:-1][r.t[:-1] >= t_x], axis=0)
        rev = float(((d[1:] * d[:-1]) < 0).mean(axis=0).min())
        inside = b_max < actuator.LANDING_GAIN_LIMIT
        arm.append(
            {
                "payload_on_nominal": payload,
                "b_max": b_max,
                "reversals_from_stiff_end": rev,
                "ok": rev <= 0.01 if inside else rev > 0.99,
            }
        )
    return {"scalar": scalar, "arm": arm, "ok": all(x["ok"] for x in scalar + arm)}


STIFF_FUZZ = 200
# (I9) to the rounding of ε' = ε + Ts ε̇ + Ts² a/2, terms of up to (1 + x)|ε| each
STIFF_TOL = 1e-11


def _stiff(rng: np.random.Generator) -> dict[str, object]:
    """(I9): from a point on s = 0 below the floor, the landing (I6) on s' = 0 maps ε by (2 − x)/(2 + x')."""
    p = SurfaceParams.build(2, [12.0, 12.0], [10.0, 10.0], 0.3, 3.0, 1e-9)
    worst, alternating = 0.0, 0
    for _ in range(STIFF_FUZZ):
        Ts = float(10.0 ** rng.uniform(-4, -2))
        t = float(rng.uniform(0.0, 4.0))
        eps = rng.standard_normal(2) * 1e-10  # below the floor ε_g = 1e-9, and so ε' too
        K = p.beta1 + p.beta2 * math.exp(-p.lam * t) * p.eps_guard ** (-2.0 * p.alpha)
        K1 = p.beta1 + p.beta2 * math.exp(-p.lam * (t + Ts)) * p.eps_guard ** (-2.0 * p.alpha)
        a = actuator.zoh_accel(Ts, t, eps, -K * eps, np.zeros(2), p.beta1, p.beta2, p.alpha, p.lam, p.eps_guard)
        ratio = (eps + Ts * (-K * eps) + 0.5 * Ts * Ts * a) / eps
        expected = (2.0 - Ts * K) / (2.0 + Ts * K1)
        worst = max(worst, float(np.max(np.abs(ratio - expected) / (1.0 + Ts * K))))
        alternating += int(bool(np.all(ratio < 0.0)) == bool(Ts * float(K.max()) > 2.0))
    return {
        "worst_relative": worst,
        "tolerance": STIFF_TOL,
        "sign_as_derived": alternating,
        "fuzzed": STIFF_FUZZ,
        "ok": worst <= STIFF_TOL and alternating == STIFF_FUZZ,
    }


LANDING_FUZZ = 500
# |s' − target| relative to the scale of the terms that cancel in it: the solve stops at a bracket of
# 4e-16 relative in ‖ε'‖, and s' is a sum of terms of size (2/Ts)‖ε‖ and |ε̇|, so 1e-9 is far above rounding
LANDING_TOL = 1e-9


def _landing(rng: np.random.Generator) -> dict[str, object]:
    """(I6): the guarded surface at t + Ts of ε' = ε + Ts ε̇ + Ts² a/2, ε̇' = ε̇ + Ts a against the target."""
    p = SurfaceParams.build(2, [12.0, 12.0], [10.0, 10.0], 0.3, 3.0, 1e-9)
    worst = 0.0
    for _ in range(LANDING_FUZZ):
        Ts = float(10.0 ** rng.uniform(-4, -2))
        t = float(rng.uniform(0.0, 5.0))
        eps = rng.standard_normal(2) * 10.0 ** rng.uniform(-13, -1)
        deps = rng.standard_normal(2) * 10.0 ** rng.uniform(-8, 0)
        target = rng.standard_normal(2) * 10.0 ** rng.uniform(-10, -1)
        a = actuator.zoh_accel(Ts, t, eps, deps, target, p.beta1, p.beta2, p.alpha, p.lam, p.eps_guard)
        e1, d1 = eps + Ts * deps + 0.5 * Ts * Ts * a, deps + Ts * a
        got = surface(t + Ts, e1, d1, p)
        scale = (2.0 / Ts) * float(np.max(np.abs(eps))) + float(np.max(np.abs(deps))) + float(np.max(np.abs(target)))
        worst = max(worst, float(np.max(np.abs(got - target))) / scale)
    return {"worst_relative": worst, "tolerance": LANDING_TOL, "ok": worst <= LANDING_TOL}


def _arm_loops() -> list[dict[str, object]]:
    """The implicit against the explicit loop on the arm, native engine, 10 s at Ts = 1e-3 (t ≥ 2 s)."""
    rows = []
    for law in ("st-ntsmc", "ntsmc-sign"):
        for name in ("paper", "mismatch"):
            sc = get_scenario(name).with_(Ts=1e-3)
            r = {d: run(sc, law, {"discretisation": d}) for d in ("explicit", "implicit")}
            x = r["implicit"].tau[:-1][r["implicit"].t[:-1] >= 2.0]
            d = np.diff(x, axis=0)
            rev = float(((d[1:] * d[:-1]) < 0).mean(axis=0).max())
            peaks = {k: float(np.abs(v.tau[:-1]).max()) for k, v in r.items()}
            rows.append(
                {
                    "law": law,
                    "scenario": name,
                    "reversals": rev,
                    "peak_abs_tau": peaks,
                    "reversals_ok": rev <= 0.01,
                    "peak_ok": peaks["implicit"] <= peaks["explicit"],
                }
            )
    return rows


def implicit_discretisation() -> Record:
    rng = np.random.default_rng(SEED + 1)
    k1, k2 = 9.0, 5.0
    # the exact fixed point and the two-sample convergence of (I2), C core and Python oracle
    fixed_ok = True
    s, z = 0.0, 0.0
    for _ in range(1000):
        shat, zp, nu = native.implicit_st(s, z, 1e-3, k1, k2)
        s, z = s + 1e-3 * nu, zp
        fixed_ok &= s == 0.0 and z == 0.0
    two_step_fail = oracle_diff = 0
    worst_after_two = 0.0
    for _ in range(500):
        Ts = float(10.0 ** rng.uniform(-4, -2))
        th = Ts * Ts * k2
        s0 = float(rng.uniform(-0.999, 0.999)) * th  # |s0| < θ and |s0 + Ts z0| < θ
        z0 = (float(rng.uniform(-0.999, 0.999)) * th - s0) / Ts
        s, z = s0, z0
        for _ in range(2):
            c = native.implicit_st(s, z, Ts, k1, k2)
            p = actuator.implicit_st(s, z, Ts, k1, k2)
            oracle_diff += int(c != p)
            s, z = c[0], c[1]  # ŝ is the next s in the nominal loop
        worst_after_two = max(worst_after_two, abs(s), abs(z) * Ts)
        # exact up to the rounding of w/θ·θ: the two-step claim is s = 0 exactly and |z| at rounding level
        two_step_fail += int(not (s == 0.0 and abs(z) <= 1e-12 * (th / Ts)))
    # explicit from the same neighbourhood: a period-2 orbit, never at rest
    s, z = 1e-9, 0.0
    explicit_rest = 0
    for _ in range(1000):
        v = -k1 * math.sqrt(abs(s)) * math.copysign(1.0, s) * (s != 0.0) + z
        z = z - 1e-3 * k2 * (1.0 if s > 0 else -1.0 if s < 0 else 0.0)
        s = s + 1e-3 * v
        explicit_rest += int(s == 0.0 and z == 0.0)
    # the steady-state bound (I7): d = A sin(wt) + 0.3, L = A w, k2 ≥ 2L
    A, w = 1.0, 2.0
    L = A * w
    rows = []
    bound_ok = True
    for Ts in (1e-4, 1e-3, 1e-2):
        T = 12.0
        imp = _scalar_loop(Ts, T, k1, k2, A, w, True)
        exp = _scalar_loop(Ts, T, k1, k2, A, w, False)
        tail = slice(int(round(4.0 / Ts)), None)  # after the transient of s(0) = 0.5
        mi, me = float(np.max(np.abs(imp[tail]))), float(np.max(np.abs(exp[tail])))
        # (I7) with 1 % for the rounding of the residual sums
        ok = mi <= 1.01 * L * Ts * Ts
        bound_ok &= ok
        rows.append({"Ts": Ts, "max_s_implicit": mi, "L_Ts2": L * Ts * Ts, "max_s_explicit": me, "holds": ok})
    landing = _landing(rng)
    loop = _arm_loops()
    loop_ok = all(r["reversals_ok"] and r["peak_ok"] for r in loop)
    gain, stiff = _loop_gain(), _stiff(rng)
    holds = fixed_ok and two_step_fail == 0 and bound_ok and explicit_rest == 0 and landing["ok"] and loop_ok
    holds = holds and gain["ok"] and stiff["ok"]
    guarantees = {"python oracle = C core bit for bit on (I1)-(I4)": oracle_diff == 0}
    r1 = rows[0]
    headline = (
        f"s = 0 fixed: {fixed_ok}; {two_step_fail} of 500 fuzzed |s|, |s + Ts z| ≤ θ not at 0 after 2 samples; "
        f"(I7) L = {g3(L)}: max|s| {g3(r1['max_s_implicit'])} ≤ L Ts² = {g3(r1['L_Ts2'])} at Ts = 1e-4 "
        f"(explicit {g3(r1['max_s_explicit'])}), holds at all 3 Ts: {bound_ok}; (I6) lands within "
        f"{g3(landing['worst_relative'])} on {LANDING_FUZZ} fuzzed states; arm loops at Ts = 1e-3: peak |τ| and "
        f"reversals within their targets: {loop_ok}; (I8) converges at b = {GAIN_SIDES[0]:g}, leaves the band (I2) at "
        f"{GAIN_SIDES[1]:g}, the arm with M₀ heavier alternates past b = 4/3 only: {gain['ok']}; (I9) within "
        f"{g3(stiff['worst_relative'])} on {STIFF_FUZZ} fuzzed states"
    )
    return Record(
        id="implicit-discretisation",
        equations=["(20)", "(30)", "(32)"],
        claim=(
            "The implicit super-twisting step of ntsmc (I1)-(I5) has s = 0 as an exact fixed point of the "
            "unperturbed discrete loop, reaches it in two samples from |s|, |s + Ts z| ≤ Ts² k₂, and in steady state "
            "keeps |s| ≤ L Ts² for a perturbation with |ḋ| ≤ L ≤ 2k₂/3 (I7; the perturbation here has L ≤ k₂/2). "
            "The landing (I6) takes the nominal motion onto the target s of the next sample at every error, ε = 0 "
            "included, and on the arm (ST-NTSMC and NTSMC sign, paper and mismatch scenarios) the implicit loop's "
            "peak |τ| is not above the explicit loop's and its torque reverses sign in at most 1 % of the steps "
            "from t = 2 s. Under a loop gain b (the plant delivers b times the commanded s-acceleration; for the arm "
            "an eigenvalue of M⁻¹M₀) the landing with (I5) converges if and only if 0 < b < 4/3 (I8), and below the "
            "floor ε_g one landing on s = 0 maps ε by (2 − x)/(2 + x'), x = Ts K(t) (I9)."
        ),
        method=(
            "The discrete loop s_{k+1} = s_k + Ts ν_k with the C core's step (ntsmc.native.implicit_st) from "
            "s = z = 0 for 1000 samples; 500 fuzzed states in the projection region (Ts 1e-4..1e-2 s), C core and "
            "Python oracle; the explicit loop from s = 1e-9 beside it. The loop with d = sin(2t) + 0.3 (L = 2, "
            "k₂ = 5 ≥ 2L), exact sample means d̄_k, 12 s at Ts = 1e-4, 1e-3, 1e-2, max|s| after 4 s against L Ts². "
            f"(I6) on {LANDING_FUZZ} fuzzed two-joint states (‖ε‖ from 1e-13 to 1e-1 rad, Ts 1e-4..1e-2 s): the "
            "guarded surface (3) of the held-acceleration motion at t + Ts against the target. The arm loops: the "
            "native engine, 10 s at Ts = 1e-3. (I8): the spectral radius of the loop's matrix and the scalar loop "
            f"with b = {GAIN_SIDES[0]:g} and {GAIN_SIDES[1]:g}, 4 s at Ts = 1e-3 (|s| of the last second against "
            "the first); the arm with 0.1 and 0.5 kg on the nominal model only, torque reversals from the end of the "
            f"stiff phase. (I9): {STIFF_FUZZ} fuzzed points on s = 0 below the floor (Ts 1e-4..1e-2 s, t 0..4 s)."
        ),
        verdict="holds" if holds else "fails",
        evidence={
            "fixed_point_exact": fixed_ok,
            "two_sample_failures": two_step_fail,
            "worst_after_two_samples": worst_after_two,
            "explicit_samples_at_rest": explicit_rest,
            "steady_state": rows,
            "oracle_mismatches": oracle_diff,
            "landing": landing,
            "arm_loops": loop,
            "loop_gain": gain,
            "stiff_phase": stiff,
        },
        corrected=None if holds else "the implicit step does not have the derived fixed point or steady-state bound",
        headline=headline,
        subject="ntsmc",
        guarantees=guarantees,
    )
