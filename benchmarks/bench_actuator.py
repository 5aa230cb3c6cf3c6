"""The actuator options against their targets, measured by the native engine (the C core).

(a) Implicit vs explicit ST-NTSMC on the paper scenario at Ts = 1e-4, 1e-3, 1e-2 s, over
    t >= 2 s (and t >= 3.25 s, after the last period-2 episode of the coarser Ts), per joint:
    the fraction of torque steps that reverse sign (target <= 1 % at 1e-4), the chattering index
    (total variation of tau per second; target >= 10x lower), max |s| (target >= 10x lower) and
    the rms tracking error (target: no worse).
(b) A torque limit tau_max on the paper and the 0.5 kg mismatch scenarios (30 N.m, and 15 N.m
    where the limit holds for seconds), plain saturation vs the conditioned integrator: settling
    time (1e-3 rad), overshoot (the largest excursion of e to the side opposite its start), the
    time the limit is active, max |z|.

Writes benchmarks/results/actuator.json and benchmarks/results/actuator.png (atomically).

    .venv/bin/python benchmarks/bench_actuator.py
"""

from __future__ import annotations

import argparse
import platform
import sys
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))

from baseline import Measured, bench_main, load_average  # noqa: E402

from ntsmc.atomic import atomic_path  # noqa: E402
from ntsmc.metrics import joint_metrics  # noqa: E402
from ntsmc.scenarios import get_scenario, run  # noqa: E402

OUT = ROOT / "benchmarks" / "results"
SAMPLE_TIMES = (1e-4, 1e-3, 1e-2)
WINDOWS = (2.0, 3.25)  # s


def reversal_fraction(tau: np.ndarray, t: np.ndarray, t0: float) -> list[float]:
    """Per joint, the fraction of consecutive torque steps Δτ_k, Δτ_{k+1} of opposite sign, over t >= t0."""
    x = tau[:-1][t[:-1] >= t0 - 1e-12]
    d = np.diff(x, axis=0)
    return ((d[1:] * d[:-1]) < 0).mean(axis=0).tolist()


def chattering(tau: np.ndarray, t: np.ndarray, t0: float) -> list[float]:
    """Per joint, the total variation of the applied τ per second over t >= t0 (N·m/s)."""
    x = tau[:-1][t[:-1] >= t0 - 1e-12]
    return (np.abs(np.diff(x, axis=0)).sum(axis=0) / (t[-1] - t0)).tolist()


def window_stats(res, t0: float) -> dict[str, list[float]]:
    w = res.t >= t0 - 1e-12
    return {
        "sign_reversal_fraction": reversal_fraction(res.tau, res.t, t0),
        "chattering_index": chattering(res.tau, res.t, t0),
        "max_abs_s": np.abs(res.s[w]).max(axis=0).tolist(),
        "rms_error": np.sqrt((res.e[w] ** 2).mean(axis=0)).tolist(),
    }


def overshoot(e: np.ndarray) -> list[float]:
    """Per joint, the largest excursion of e to the side opposite its initial sign (rad)."""
    return np.maximum(0.0, -np.sign(e[0]) * e).max(axis=0).tolist()


def implicit_table() -> list[dict[str, object]]:
    rows = []
    for Ts in SAMPLE_TIMES:
        sc = get_scenario("paper").with_(Ts=Ts)
        runs = {d: run(sc, "st-ntsmc", {"discretisation": d}) for d in ("explicit", "implicit")}
        for t0 in WINDOWS:
            st = {d: window_stats(r, t0) for d, r in runs.items()}
            ratio = {
                k: [a / b if b > 0 else float("inf") for a, b in zip(st["explicit"][k], st["implicit"][k])]
                for k in ("chattering_index", "max_abs_s", "rms_error")
            }
            rows.append({"Ts": Ts, "t_from": t0, **st, "explicit_over_implicit": ratio})
    return rows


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
    """The report's rows (ntsmc.report.benchmarks): the worse joint of each target, t >= 2 s, per Ts."""
    out: list[dict[str, object]] = []
    for row in rows:
        if row["t_from"] != WINDOWS[0]:
            continue
        Ts, imp, ratio = row["Ts"], row["implicit"], row["explicit_over_implicit"]
        out += [
            {
                "what": f"implicit ST-NTSMC, Ts = {Ts:g} s, t ≥ 2 s: torque sign reversals (worse joint)",
                "measured": 100.0 * max(imp["sign_reversal_fraction"]),
                "unit": "%",
                "target": 1.0,
                "kind": "max",
            },
            {
                "what": f"implicit ST-NTSMC, Ts = {Ts:g} s: chattering index, explicit / implicit (worse joint)",
                "measured": min(ratio["chattering_index"]),
                "unit": "",
                "target": 10.0,
                "kind": "min",
            },
            {
                "what": f"implicit ST-NTSMC, Ts = {Ts:g} s: max |s|, explicit / implicit (worse joint)",
                "measured": min(ratio["max_abs_s"]),
                "unit": "",
                "target": 10.0,
                "kind": "min",
            },
            {
                "what": f"implicit ST-NTSMC, Ts = {Ts:g} s: rms error, explicit / implicit (worse joint)",
                "measured": min(ratio["rms_error"]),
                "unit": "",
                "target": 1.0,
                "kind": "min",
            },
        ]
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


def bench(args: argparse.Namespace, work: Path, rev: str | None) -> Measured:
    """Both tables and the figure (benchmarks/results/actuator.png); the record of benchmarks/results/actuator.json."""
    res = {
        "what": "the actuator options of ST-NTSMC (docs/equations.md, Actuator limits, Implicit discretisation)",
        "machine": f"{platform.machine()}, {platform.python_implementation()} {platform.python_version()}",
        "load_average_before": load_average(),
        "implicit_vs_explicit": implicit_table(),
        "torque_limit": limit_table(),
        "targets": {
            "sign_reversal_fraction_implicit_Ts_1e-4": "<= 0.01 per joint",
            "chattering_index_ratio": ">= 10",
            "max_abs_s_ratio": ">= 10",
            "rms_error_ratio": ">= 1 (no worse)",
        },
        "load_average_after": load_average(),
    }
    res["headline"] = headline_rows(res["implicit_vs_explicit"])
    figure(OUT / "actuator.png")
    return Measured(res, lambda: show(res))


def show(res: dict[str, Any]) -> None:
    """The tables, one line per row."""
    for row in res["implicit_vs_explicit"]:
        imp, ratio = row["implicit"], row["explicit_over_implicit"]
        print(
            f"Ts {row['Ts']:g} t>={row['t_from']:g}: reversals impl "
            f"{[f'{x:.2%}' for x in imp['sign_reversal_fraction']]}"
            f" expl {[f'{x:.2%}' for x in row['explicit']['sign_reversal_fraction']]}; chattering x"
            f"{[f'{x:.3g}' for x in ratio['chattering_index']]}; max|s| x{[f'{x:.3g}' for x in ratio['max_abs_s']]};"
            f" rms e x{[f'{x:.3g}' for x in ratio['rms_error']]}"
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
