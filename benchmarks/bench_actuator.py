"""The actuator options against their targets, measured by the native engine (the C core).

(a) Implicit vs explicit ST-NTSMC and NTSMC sign on the paper and the 0.5 kg mismatch scenarios at
    Ts = 1e-4, 1e-3, 1e-2 s, over t >= 2 s, per joint: the fraction of torque steps that reverse sign
    (target <= 1 %), the total variation of tau, the rms and the max tracking error and max |s| on the
    guarded surface (targets: each >= 10x lower), max |s| on the unguarded surface (3) beside it, and
    over the whole run the peak |tau| (target: implicit not above explicit).
(b) A torque limit tau_max on the paper and the 0.5 kg mismatch scenarios (30 N.m, and 15 N.m
    where the limit holds for seconds), plain saturation vs the conditioned integrator: settling
    time (1e-3 rad), overshoot (the largest excursion of e to the side opposite its start), the
    time the limit is active, max |z|.
(c) What limits (a)'s error ratios: ST-NTSMC on the paper scenario at every Ts with the perturbation of (49)
    (friction, disturbance) off, beside the same loop with it on.
(d) What bounds (a)'s other ratios, per row: the total variation of the torque the reference itself needs
    (the inverse dynamics of the true arm along it, so the ceiling of the TV ratio for any loop that tracks),
    and the stiff phase (I9) with the max |s| ratio after it.
(e) The estimate of second order that (a)'s error ratios point to, measured on the Python oracle: (I5) plus a
    filtered slope; its error ratios and reversals, and what it costs the steady-state bound (I7).
(f) A nominal inertia above the true one (payload on the nominal model): the loop gain b of (I8) along the run
    and the reversals after the stiff phase.

Writes benchmarks/results/actuator.json, actuator.png and actuator-bounds.png (atomically).

    .venv/bin/python benchmarks/bench_actuator.py
"""

from __future__ import annotations

import argparse
import math
import platform
import sys
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))

from baseline import Measured, bench_main, load_average  # noqa: E402

import ntsmc.actuator as actuator  # noqa: E402
from ntsmc.actuator import LANDING_GAIN_LIMIT, stiff_until  # noqa: E402
from ntsmc.atomic import atomic_path  # noqa: E402
from ntsmc.metrics import joint_metrics  # noqa: E402
from ntsmc.plants.arm import inertia_ratio  # noqa: E402
from ntsmc.registry import GAINS  # noqa: E402
from ntsmc.scenarios import get_scenario, heavier_nominal_scenario, run  # noqa: E402

OUT = ROOT / "benchmarks" / "results"
SAMPLE_TIMES = (1e-4, 1e-3, 1e-2)
WINDOW = 2.0  # s: the figures of the sliding phase are taken from here on
LAWS = ("st-ntsmc", "ntsmc-sign")  # the laws with an implicit scheme
SCENARIOS = ("paper", "mismatch")


def reversal_fraction(tau: np.ndarray, t: np.ndarray, t0: float) -> list[float]:
    """Per joint, the fraction of consecutive torque steps Δτ_k, Δτ_{k+1} of opposite sign, over t >= t0."""
    x = tau[:-1][t[:-1] >= t0 - 1e-12]
    d = np.diff(x, axis=0)
    return ((d[1:] * d[:-1]) < 0).mean(axis=0).tolist()


def total_variation(tau: np.ndarray, t: np.ndarray, t0: float) -> list[float]:
    """Per joint, the total variation Σ|τ_{k+1} − τ_k| of the applied τ over t >= t0 (N·m)."""
    x = tau[:-1][t[:-1] >= t0 - 1e-12]
    return np.abs(np.diff(x, axis=0)).sum(axis=0).tolist()


def unguarded_surface(res, sc) -> np.ndarray:
    """The surface (3) at each sample without the ε_g floor: ε̇ + β₁ε + β₂ e^(−λt) (εᵀε)^(−α) ε.

    At ε = 0 the terminal term is its limit 0 (it is O(‖ε‖^(1−2α)), α < 1/2); the gains are the registry's
    defaults, those the runs use.
    """
    b1, b2 = (np.asarray(GAINS[k].coerce(GAINS[k].default, sc_n(sc)), dtype=float) for k in ("beta1", "beta2"))
    alpha, lam = float(GAINS["alpha"].default), float(GAINS["lambda"].default)
    r = (res.e**2).sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(r > 0.0, np.exp(-lam * res.t) * np.power(np.where(r > 0.0, r, 1.0), -alpha), 0.0)
    return res.edot + b1 * res.e + b2 * (scale[:, None] * res.e)


def sc_n(sc) -> int:
    """The scenario's joint count."""
    return len(sc.q0)


def surface_gains(n: int) -> tuple[np.ndarray, np.ndarray, float, float, float]:
    """β₁, β₂ (per joint), α, λ, ε_g: the registry's defaults, those the runs use."""
    b1, b2 = (np.asarray(GAINS[k].coerce(GAINS[k].default, n), dtype=float) for k in ("beta1", "beta2"))
    return b1, b2, float(GAINS["alpha"].default), float(GAINS["lambda"].default), float(GAINS["eps_guard"].default)


def phase_end(Ts: float, n: int) -> float:
    """(I9) the end of the stiff phase of the registry's surface at Ts (ntsmc.actuator.stiff_until)."""
    return stiff_until(Ts, *surface_gains(n))


def tracking_torque(res, sc) -> np.ndarray:
    """At each sample, the torque the true arm needs to move exactly along the reference: its inverse dynamics
    (ntsmc.plants.arm.ArmPlant.torque, friction and disturbance of (49) included) at (q_d, q̇_d, q̈_d)."""
    plant = sc.plant_model()
    return np.array([plant.torque(t, *sc.reference(t)) for t in res.t.tolist()])


def window_stats(res, sc, t0: float) -> dict[str, list[float]]:
    """Per joint over t >= t0: the figures of a discretisation's row (the peak |τ| over the whole run)."""
    w = res.t >= t0 - 1e-12
    return {
        "sign_reversal_fraction": reversal_fraction(res.tau, res.t, t0),
        "total_variation": total_variation(res.tau, res.t, t0),
        "max_abs_s": np.abs(res.s[w]).max(axis=0).tolist(),
        "max_abs_s_unguarded": np.abs(unguarded_surface(res, sc)[w]).max(axis=0).tolist(),
        "rms_error": np.sqrt((res.e[w] ** 2).mean(axis=0)).tolist(),
        "max_abs_error": np.abs(res.e[w]).max(axis=0).tolist(),
        "peak_abs_tau": np.abs(res.tau[:-1]).max(axis=0).tolist(),
        "peak_at_s": res.t[:-1][np.abs(res.tau[:-1]).argmax(axis=0)].tolist(),
    }


# (key of window_stats, at least this many times smaller implicit than explicit) for each ratio target
RATIO_TARGETS = (
    ("total_variation", 10.0),
    ("rms_error", 10.0),
    ("max_abs_error", 10.0),
    ("max_abs_s", 10.0),
)
REVERSAL_TARGET = 0.01  # per joint, implicit, t >= 2 s


def targets_of(st: dict[str, dict[str, list[float]]], ratio: dict[str, list[float]]) -> dict[str, bool]:
    """Which of the discretisation targets a row meets (every joint): the reversals, the ratios, the peak."""
    out = {"sign_reversals": max(st["implicit"]["sign_reversal_fraction"]) <= REVERSAL_TARGET}
    for key, least in RATIO_TARGETS:
        out[key] = min(ratio[key]) >= least
    out["peak_abs_tau"] = max(st["implicit"]["peak_abs_tau"]) <= max(st["explicit"]["peak_abs_tau"])
    return out


def implicit_table() -> list[dict[str, object]]:
    """Every law with an implicit scheme, on both scenarios, at every Ts: explicit against implicit, t >= 2 s."""
    rows = []
    for law in LAWS:
        for name in SCENARIOS:
            for Ts in SAMPLE_TIMES:
                sc = get_scenario(name).with_(Ts=Ts)
                runs = {d: run(sc, law, {"discretisation": d}) for d in ("explicit", "implicit")}
                st = {d: window_stats(r, sc, WINDOW) for d, r in runs.items()}
                ratio = {
                    k: [a / b if b > 0 else float("inf") for a, b in zip(st["explicit"][k], st["implicit"][k])]
                    for k in ("total_variation", "max_abs_s", "max_abs_s_unguarded", "rms_error", "max_abs_error")
                }
                row = {"law": law, "scenario": name, "Ts": Ts, "t_from": WINDOW, **st, "explicit_over_implicit": ratio}
                row["meets"] = targets_of(st, ratio)
                row["bounds"] = bounds_of(runs, sc, st)
                rows.append(row)
    return rows


def bounds_of(runs: dict[str, Any], sc, st: dict[str, dict[str, list[float]]]) -> dict[str, object]:
    """What bounds a row's ratios: the total variation of the tracking torque over the window and the TV ratio
    it allows (explicit over it: no loop that tracks applies less), the stiff phase's end (I9) and the max |s|
    ratio from it (or from the window's start, if later)."""
    need = total_variation(tracking_torque(runs["explicit"], sc), runs["explicit"].t, WINDOW)
    t_x = phase_end(sc.Ts, sc_n(sc))
    t_from = max(WINDOW, t_x)
    after = {d: np.abs(r.s[r.t >= t_from - 1e-12]).max(axis=0) for d, r in runs.items()}
    return {
        "tracking_torque_total_variation": need,
        "total_variation_ceiling": [a / b for a, b in zip(st["explicit"]["total_variation"], need)],
        "implicit_total_variation_over_tracking": [a / b for a, b in zip(st["implicit"]["total_variation"], need)],
        "stiff_until": t_x,
        "max_abs_s_from": t_from,
        "max_abs_s_ratio_after_stiff": (after["explicit"] / after["implicit"]).tolist(),
    }


SLOPE_GAIN = 0.1  # γ of the filtered slope in (e): its stability range in b is (0.09, 1.31), nearly (I8)'s (0, 4/3)


class SlopeEstimate:
    """(e) The estimate of (I5) with a filtered slope, on the Python oracle: E_k = δ̂_k−1 + (s_k − ŝ_k)/(Ts g_k)
    estimates d̄_k−1 as (I5) does, σ_k = σ_k−1 + γ((E_k − E_k−1) − σ_k−1) its slope (0 until two estimates are
    known), and the command uses δ̂_k = E_k + σ_k. Within the context every implicit ActuatedLaw steps this way
    (one loop at a time: E_k−1 and σ live here, not in the controller's state)."""

    def __init__(self, gamma: float = SLOPE_GAIN) -> None:
        self.gamma = gamma
        self.original = actuator.ActuatedLaw.control_step
        self.last: np.ndarray | None = None
        self.slope: np.ndarray | None = None

    def __enter__(self) -> "SlopeEstimate":
        original, est = self.original, self

        def step(law, Ts, t, x1, x2, xd, xd_dot, xd_ddot, state, need_next=True):  # noqa: ANN001, ANN202
            if not law.implicit or not state.primed:
                est.last = est.slope = None
                return original(law, Ts, t, x1, x2, xd, xd_dot, xd_ddot, state, need_next)
            inner = law._law
            s, _ = inner._equivalent(t, x1, x2, xd, xd_dot, xd_ddot)
            sp_ = inner.surface_params
            gain = actuator.sampled_gain(Ts, t, x1 - xd, sp_.beta1, sp_.beta2, sp_.alpha, sp_.lam, sp_.eps_guard)
            E = state.dhat + (s - state.spred) / (Ts * gain)
            est.slope = np.zeros_like(E) if est.last is None else est.slope + est.gamma * ((E - est.last) - est.slope)
            est.last = E
            shifted = actuator.ActuatorState(state.z, state.dhat + est.slope, state.spred, state.primed)
            return original(law, Ts, t, x1, x2, xd, xd_dot, xd_ddot, shifted, need_next)

        actuator.ActuatedLaw.control_step = step  # type: ignore[method-assign]
        return self

    def __exit__(self, *exc: object) -> None:
        actuator.ActuatedLaw.control_step = self.original  # type: ignore[method-assign]


def kernel_integrals(gamma: float, tail: float = 1e-15) -> tuple[float, float]:
    """(e) The steady-state constants of (I7) under the filtered slope, exactly: ∫|K_w| and ∫|K_η| over Ts².

    In the scalar loop of (I7), η_k+1 = Ts(Δ_k − σ_k), Δ_j = d̄_j − d̄_j−1, σ_k = γ Σ_m (1 − γ)^m Δ_k−1−m, and
    Ts Δ_j = ∫ ḋ Λ_j with the hat Λ_j(t) = max(0, Ts − |t − t_j|). So η_k+1 = ∫ ḋ K_η, w = η_k+1 − η_k = ∫ ḋ K_w,
    and over |ḋ| ≤ L the suprema are L ∫|K|: (I7)'s branch needs k₂ ≥ (∫|K_w|/Ts²) L, and then
    |s| ≤ (∫|K_η|/Ts²) L Ts².
    With γ = 0 they are 3/2 and 1, (I7) itself. Both kernels are linear between samples (Ts = 1 here): each
    segment's ∫|·| is taken in closed form, split at its root."""
    M = 0 if gamma == 0.0 else max(1, int(math.ceil(math.log(tail) / math.log(1.0 - gamma)))) if gamma < 1.0 else 1
    # the weights c_j of Λ_j (j = 0 is t_k) in η_k+1: 1 at j = 0, −γ(1 − γ)^m at j = −1 − m
    eta = {0: 1.0}
    for m in range(M):
        eta[-1 - m] = eta.get(-1 - m, 0.0) - gamma * (1.0 - gamma) ** m
    w: dict[int, float] = {}
    for j, c in eta.items():  # K_w = K_η(t) − K_η(t + 1): the weights of η_k shifted by one sample
        w[j] = w.get(j, 0.0) + c
        w[j - 1] = w.get(j - 1, 0.0) - c

    def integral(weights: dict[int, float]) -> float:
        lo, hi = min(weights) - 1, max(weights) + 1
        value = {t: weights.get(t, 0.0) for t in range(lo, hi + 1)}  # the kernel at the samples (Λ_j(t_j) = 1)
        total = 0.0
        for t in range(lo, hi):
            a, b = value[t], value[t + 1]
            total += 0.5 * (abs(a) + abs(b)) if a * b >= 0.0 else 0.5 * (a * a + b * b) / (abs(a) + abs(b))
        return total

    return integral(w), integral(eta)


def slope_table() -> dict[str, object]:
    """(e) Both laws with the implicit scheme and the filtered-slope estimate, on both scenarios at every Ts (the
    Python oracle; the explicit loop on the native engine, the same values bit for bit)."""
    rows = []
    for law in LAWS:
        for name in SCENARIOS:
            for Ts in SAMPLE_TIMES:
                sc = get_scenario(name).with_(Ts=Ts)
                explicit = run(sc, law, {"discretisation": "explicit"})
                with SlopeEstimate():
                    implicit = run(sc, law, {"discretisation": "implicit"}, engine="python")
                st = {"explicit": window_stats(explicit, sc, WINDOW), "implicit": window_stats(implicit, sc, WINDOW)}
                ratio = {
                    k: [a / b for a, b in zip(st["explicit"][k], st["implicit"][k])]
                    for k in ("total_variation", "max_abs_s", "rms_error", "max_abs_error")
                }
                rows.append(
                    {
                        "law": law,
                        "scenario": name,
                        "Ts": Ts,
                        "sign_reversal_fraction": st["implicit"]["sign_reversal_fraction"],
                        "explicit_over_implicit": ratio,
                        "meets": targets_of(st, ratio),
                    }
                )
    w, eta = kernel_integrals(SLOPE_GAIN)
    w0, eta0 = kernel_integrals(0.0)
    return {
        "gamma": SLOPE_GAIN,
        "rows": rows,
        "i7": {"branch_k2_over_L": w, "steady_s_over_L_Ts2": eta, "without_slope": [w0, eta0]},
        "stable_b": stable_range(SLOPE_GAIN),
    }


def slope_loop(b: float, gamma: float) -> np.ndarray:
    """(e) The three-state version of (I8), x = (s, Ts δ̂, Ts E) in the branch (I2) under a loop gain b, with
    σ = δ̂ − E: E' = (1 − b)(s + Ts δ̂), σ' = (1 − γ)σ + γ(E' − E), δ̂' = E' + σ'."""
    e_next = np.array([1.0 - b, 1.0 - b, 0.0])
    sigma = np.array([0.0, 1.0 - gamma, -(1.0 - gamma)]) + gamma * (e_next - np.array([0.0, 0.0, 1.0]))
    return np.array([[1.0 - b, -b, 0.0], e_next + sigma, e_next])


def stable_range(gamma: float, step: float = 1e-3) -> list[float]:
    """The loop gains b on a grid of `step` over (0, 2] at which slope_loop converges (spectral radius < 1): the
    ends of that range (one interval)."""
    ok = [b for b in np.arange(step, 2.0 + step / 2, step) if max(abs(np.linalg.eigvals(slope_loop(b, gamma)))) < 1]
    return [float(min(ok)), float(max(ok))]


HEAVIER = (0.1, 0.3, 0.5)  # kg on the tip of link 2 of the nominal model only: M₀ above the true M


def heavier_table() -> list[dict[str, object]]:
    """(f) ST-NTSMC and NTSMC sign, implicit, with a nominal model heavier than the arm, at every Ts: the range of
    the loop gain b (the eigenvalues of M⁻¹M₀ along the run) and the reversals from the end of the stiff phase."""
    rows = []
    for payload in HEAVIER:
        sc0 = heavier_nominal_scenario(payload)
        for law in LAWS:
            for Ts in SAMPLE_TIMES:
                sc = sc0.with_(Ts=Ts)
                r = run(sc, law, {"discretisation": "implicit"})
                b = np.array([inertia_ratio(sc.plant, sc.nominal, q) for q in r.q[:: max(1, len(r.q) // 400)]])
                t_from = max(WINDOW, phase_end(Ts, sc_n(sc)))
                rows.append(
                    {
                        "payload_on_nominal": payload,
                        "law": law,
                        "Ts": Ts,
                        "b_range": [float(b.min()), float(b.max())],
                        "converges_by_I8": bool(b.max() < LANDING_GAIN_LIMIT),
                        "t_from": t_from,
                        "sign_reversal_fraction": reversal_fraction(r.tau, r.t, t_from),
                    }
                )
    return rows


def exact_model_table() -> list[dict[str, object]]:
    """What limits the implicit loop's tracking error: ST-NTSMC on the paper scenario at every Ts with the
    perturbation of (49) the law does not model (friction F, disturbance tau_d) off, beside the same loop with it
    on. With it off the nominal model is the plant, and the error ratios explicit / implicit show what the scheme
    alone gains; the implicit error that the perturbation adds is the one-sample lag of its estimate (I5), which
    the held torque cannot follow within the sample (the L Ts^2 of (I7))."""
    rows = []
    for Ts in SAMPLE_TIMES:
        row: dict[str, object] = {"law": "st-ntsmc", "scenario": "paper", "Ts": Ts, "t_from": WINDOW}
        for label, on in (("perturbed", True), ("exact_model", False)):
            sc = get_scenario("paper").with_(Ts=Ts, friction=on, disturbance=on)
            runs = {d: run(sc, "st-ntsmc", {"discretisation": d}) for d in ("explicit", "implicit")}
            st = {d: window_stats(r, sc, WINDOW) for d, r in runs.items()}
            row[label] = {
                f"{d}_{k}": st[d][k] for d in ("explicit", "implicit") for k in ("rms_error", "max_abs_error")
            }
            row[f"{label}_explicit_over_implicit"] = {
                k: [a / b for a, b in zip(st["explicit"][k], st["implicit"][k])] for k in ("rms_error", "max_abs_error")
            }
        rows.append(row)
    return rows


def overshoot(e: np.ndarray) -> list[float]:
    """Per joint, the largest excursion of e to the side opposite its initial sign (rad)."""
    return np.maximum(0.0, -np.sign(e[0]) * e).max(axis=0).tolist()


def limit_table() -> list[dict[str, object]]:
    rows = []
    for name, tm in (("paper", 30.0), ("mismatch", 30.0), ("mismatch", 15.0)):
        sc = get_scenario(name)
        for aw in ("none", "conditioned"):
            r = run(sc, "st-ntsmc", {"tau_max": tm, "anti_windup": aw})
            m = joint_metrics(r)
            rows.append(
                {
                    "scenario": name,
                    "tau_max": tm,
                    "anti_windup": aw,
                    "settling_time": [m[j]["settling_time"] for j in ("q1", "q2")],
                    "overshoot": overshoot(r.e),
                    "limit_active_s": ((np.abs(r.tau[:-1]) >= tm).sum(axis=0) * sc.Ts).tolist(),
                    "max_abs_z": np.abs(r.z).max(axis=0).tolist(),
                    "rms_error": [m[j]["rms_error"] for j in ("q1", "q2")],
                }
            )
    return rows


def headline_rows(rows: list[dict[str, object]]) -> list[dict[str, object]]:
    """The report's rows (ntsmc.report.benchmarks): per law, scenario and Ts, the worse joint of each target."""
    out: list[dict[str, object]] = []
    for row in rows:
        Ts, imp, ratio = row["Ts"], row["implicit"], row["explicit_over_implicit"]
        head = f"implicit {row['law']}, {row['scenario']}, Ts = {Ts:g} s, t ≥ {row['t_from']:g} s"
        out.append(
            {
                "what": f"{head}: torque sign reversals (worse joint)",
                "measured": 100.0 * max(imp["sign_reversal_fraction"]),
                "unit": "%",
                "target": 100.0 * REVERSAL_TARGET,
                "kind": "max",
            }
        )
        for key, least in RATIO_TARGETS:
            out.append(
                {
                    "what": f"{head}: {key.replace('_', ' ')}, explicit / implicit (worse joint)",
                    "measured": min(ratio[key]),
                    "unit": "",
                    "target": least,
                    "kind": "min",
                }
            )
    return out


def figure(path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(13, 6.5), constrained_layout=True)
    for col, Ts in enumerate(SAMPLE_TIMES):
        sc = get_scenario("paper").with_(Ts=Ts)
        for d, colour in (("explicit", "tab:red"), ("implicit", "tab:blue")):
            r = run(sc, "st-ntsmc", {"discretisation": d})
            w = (r.t >= 4.0) & (r.t <= 4.0 + 60 * Ts)
            axes[0, col].plot(r.t[w], r.tau[w, 0], color=colour, lw=0.8, label=d)
            axes[1, col].semilogy(r.t[r.t >= 1.0], np.abs(r.s[r.t >= 1.0, 0]) + 1e-16, color=colour, lw=0.6, label=d)
        axes[0, col].set_title(f"Ts = {Ts:g} s: τ₁ (N·m)")
        axes[1, col].set_title(f"Ts = {Ts:g} s: |s₁|")
        axes[1, col].set_xlabel("t (s)")
        axes[1, col].axhline(2.22 * Ts * Ts, color="k", ls=":", lw=0.8, label="2.22 Ts² (L Ts², L = sup|ḋ₂|, t ≥ 2 s)")
    axes[0, 0].legend(loc="best", fontsize=8)
    axes[1, 0].legend(loc="best", fontsize=8)
    fig.suptitle("ST-NTSMC on the paper scenario: explicit (forward Euler) vs implicit discretisation")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)


def bounds_figure(path: Path) -> None:
    """What bounds the implicit loop (benchmarks/results/actuator-bounds.png): on the mismatch scenario at Ts = 1e-3
    the cumulative total variation of τ₂ of both schemes beside the tracking torque's; |s₁| of both with the end of
    the stiff phase (I9); and τ₁ of the implicit loop with 0.1 and 0.5 kg on the nominal model only (I8)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    Ts = 1e-3
    sc = get_scenario("mismatch").with_(Ts=Ts)
    runs = {d: run(sc, "st-ntsmc", {"discretisation": d}) for d in ("explicit", "implicit")}
    t = runs["implicit"].t[:-1]
    w = t >= WINDOW - 1e-12
    need = tracking_torque(runs["implicit"], sc)[:-1]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2), constrained_layout=True)
    colours = {"explicit": "tab:red", "implicit": "tab:blue"}
    for d, r in runs.items():
        tv = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(r.tau[:-1][w, 1])))])
        axes[0].plot(t[w], tv, color=colours[d], lw=1.0, label=d)
        axes[1].semilogy(r.t[r.t >= 1.0], np.abs(r.s[r.t >= 1.0, 0]) + 1e-16, color=colours[d], lw=0.6, label=d)
    need_tv = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(need[w, 1])))])
    axes[0].plot(t[w], need_tv, "k--", lw=1.0, label="tracking torque (inverse dynamics)")
    axes[0].set_title("mismatch, Ts = 1e-3: total variation of τ₂ from t = 2 s (N·m)")
    axes[1].axvline(phase_end(Ts, sc_n(sc)), color="k", ls=":", lw=0.8, label="end of the stiff phase (I9)")
    axes[1].set_title("mismatch, Ts = 1e-3: |s₁|")
    for payload, colour in ((0.1, "tab:green"), (0.5, "tab:purple")):
        sc_h = heavier_nominal_scenario(payload).with_(Ts=Ts)
        r = run(sc_h, "st-ntsmc", {"discretisation": "implicit"})
        k = (r.t >= 5.0) & (r.t <= 5.0 + 40 * Ts)
        axes[2].plot(r.t[k], r.tau[k, 0], color=colour, lw=0.9, marker=".", ms=3, label=f"M₀ with {payload:g} kg")
    axes[2].set_title("implicit, M₀ heavier than the arm: τ₁ (N·m) (I8)")
    for ax in axes:
        ax.set_xlabel("t (s)")
        ax.legend(loc="best", fontsize=8)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)


def bench(args: argparse.Namespace, work: Path, rev: str | None) -> Measured:
    """Both tables and the figure (benchmarks/results/actuator.png); the record of benchmarks/results/actuator.json."""
    res = {
        "what": "the actuator options of ST-NTSMC (docs/equations.md, Actuator limits, Implicit discretisation)",
        "machine": f"{platform.machine()}, {platform.python_implementation()} {platform.python_version()}",
        "load_average_before": load_average(),
        "implicit_vs_explicit": implicit_table(),
        "torque_limit": limit_table(),
        "implicit_error_without_the_perturbation": exact_model_table(),
        "second_order_estimate": slope_table(),
        "nominal_heavier": heavier_table(),
        "targets": {
            "sign_reversal_fraction": f"implicit, t >= {WINDOW:g} s: <= {REVERSAL_TARGET:g} per joint",
            **{f"{k}_ratio": f"explicit / implicit, t >= {WINDOW:g} s: >= {v:g} per joint" for k, v in RATIO_TARGETS},
            "peak_abs_tau": "implicit <= explicit over the whole run",
        },
        "load_average_after": load_average(),
    }
    res["headline"] = headline_rows(res["implicit_vs_explicit"])
    figure(OUT / "actuator.png")
    bounds_figure(OUT / "actuator-bounds.png")
    return Measured(res, lambda: show(res))


def show(res: dict[str, Any]) -> None:
    """The tables, one line per row."""
    for row in res["implicit_vs_explicit"]:
        imp, ratio = row["implicit"], row["explicit_over_implicit"]
        missed = [k for k, ok in row["meets"].items() if not ok]

        def g(key: str) -> list[str]:
            return [f"{x:.3g}" for x in ratio[key]]  # noqa: B023 - used at once, in this iteration

        print(
            f"{row['law']} {row['scenario']} Ts {row['Ts']:g}: reversals "
            f"{[f'{x:.3%}' for x in imp['sign_reversal_fraction']]}; TV x{g('total_variation')}; "
            f"rms e x{g('rms_error')}; max e x{g('max_abs_error')}; max|s| x{g('max_abs_s')} "
            f"(unguarded x{g('max_abs_s_unguarded')}); peak |tau| "
            f"{max(imp['peak_abs_tau']):.4g} vs {max(row['explicit']['peak_abs_tau']):.4g}; misses {missed}"
        )
    for row in res["implicit_error_without_the_perturbation"]:
        a, b = row["perturbed_explicit_over_implicit"], row["exact_model_explicit_over_implicit"]
        print(
            f"st-ntsmc paper Ts {row['Ts']:g}: rms e x{[f'{x:.3g}' for x in a['rms_error']]} with the perturbation, "
            f"x{[f'{x:.3g}' for x in b['rms_error']]} without; max e x{[f'{x:.3g}' for x in a['max_abs_error']]} "
            f"and x{[f'{x:.3g}' for x in b['max_abs_error']]}"
        )
    for row in res["implicit_vs_explicit"]:
        b = row["bounds"]
        print(
            f"{row['law']} {row['scenario']} Ts {row['Ts']:g}: TV ceiling"
            f" x{[f'{x:.3g}' for x in b['total_variation_ceiling']]}"
            f" (implicit TV / tracking TV {[f'{x:.4g}' for x in b['implicit_total_variation_over_tracking']]}); stiff"
            f" until {b['stiff_until']:.3g} s, max|s| x{[f'{x:.3g}' for x in b['max_abs_s_ratio_after_stiff']]} from"
            f" {b['max_abs_s_from']:.3g} s"
        )
    so = res["second_order_estimate"]
    for row in so["rows"]:
        r = row["explicit_over_implicit"]
        print(
            f"slope {so['gamma']:g}: {row['law']} {row['scenario']} Ts {row['Ts']:g}: reversals"
            f" {[f'{x:.3%}' for x in row['sign_reversal_fraction']]}; rms e x{[f'{x:.3g}' for x in r['rms_error']]};"
            f" max e x{[f'{x:.3g}' for x in r['max_abs_error']]}; max|s| x{[f'{x:.3g}' for x in r['max_abs_s']]};"
            f" misses {[k for k, ok in row['meets'].items() if not ok]}"
        )
    print(f"slope {so['gamma']:g}: (I7) constants {so['i7']}")
    for row in res["nominal_heavier"]:
        print(
            f"nominal +{row['payload_on_nominal']:g} kg {row['law']} Ts {row['Ts']:g}: b in"
            f" {[round(x, 3) for x in row['b_range']]} (converges by (I8): {row['converges_by_I8']}); reversals from"
            f" {row['t_from']:.3g} s {[f'{x:.3%}' for x in row['sign_reversal_fraction']]}"
        )
    for row in res["torque_limit"]:
        print(
            f"{row['scenario']} tau_max {row['tau_max']:g} {row['anti_windup']}: settling {row['settling_time']}"
            f" overshoot {[f'{x:.3g}' for x in row['overshoot']]}"
            f" active {[f'{x:.3g}' for x in row['limit_active_s']]} s"
            f" max|z| {[f'{x:.3g}' for x in row['max_abs_z']]}"
        )


def main() -> None:
    bench_main(__doc__, "actuator", bench)


if __name__ == "__main__":
    main()
