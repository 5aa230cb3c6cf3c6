"""Reproduction of the paper's Section 4: Figures 2-5 and the metrics of both controllers.

`reproduce(out_dir)` runs ST-NTSMC and C-TSMC (Table 1) on the paper scenario,
writes figures equivalent to Figures 2-5 (PNG and SVG), `metrics.json`
({controller: {joint: {metric: value}}}), `metrics.md` (the table and the
paper's claims set against the measurement) and the trajectories as NPZ.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ntsmc.atomic import atomic_path, write_text
from ntsmc.fmt import num
from ntsmc.metrics import RMS_WINDOW_START, SETTLE_TOL, joint_metrics
from ntsmc.result import SimulationResult
from ntsmc.scenarios import Engine, Scenario, paper_scenario, run

CONTROLLERS = ("st-ntsmc", "c-tsmc")
LABELS = {"st-ntsmc": "ST-NTSMC", "c-tsmc": "C-TSMC"}
COLORS = {"st-ntsmc": "tab:red", "c-tsmc": "tab:blue"}
FIGURES = {
    "fig2_tracking": "Tracking (Figure 2)",
    "fig3_errors": "Tracking errors (Figure 3)",
    "fig4_torques": "Control torques (Figure 4)",
    "fig5_surfaces": "Sliding surfaces (Figure 5)",
}


@dataclass
class Reproduction:
    """What `reproduce` produced."""

    results: dict[str, SimulationResult]
    metrics: dict[str, dict[str, dict[str, float | None]]]
    claims: list[dict[str, object]]
    files: list[Path]


def compare_claims(metrics: dict[str, dict[str, dict[str, float | None]]]) -> list[dict[str, object]]:
    """The paper's Section 4 claims, per joint, each set against the measured metrics.

    A claim "ST-NTSMC has the smaller X" holds on a joint when its value is
    strictly smaller (a controller that never settles counts as infinitely slow).
    """
    claims = [
        ("faster convergence", "settling_time"),
        ("higher precision", "rms_error"),
        ("smaller control effort", "control_effort"),
        ("smoother control", "chattering_index"),
        ("smaller peak torque", "peak_torque"),
    ]
    out: list[dict[str, object]] = []
    st, ct = metrics["st-ntsmc"], metrics["c-tsmc"]
    for text, key in claims:
        for joint in st:
            a, b = st[joint][key], ct[joint][key]
            a_v = float("inf") if a is None else float(a)
            b_v = float("inf") if b is None else float(b)
            out.append(
                {
                    "claim": f"ST-NTSMC has {text} than C-TSMC",
                    "metric": key,
                    "joint": joint,
                    "st-ntsmc": a,
                    "c-tsmc": b,
                    "holds": bool(a_v < b_v),
                }
            )
    return out


def _plot(results: dict[str, SimulationResult], out_dir: Path) -> list[Path]:
    import matplotlib  # deferred: matplotlib is slow to import

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # deferred: matplotlib is slow to import

    plt.rcParams["svg.fonttype"] = "none"  # keep text as text: searchable, and smaller files

    scen_ref = paper_scenario().reference
    files: list[Path] = []
    any_res = next(iter(results.values()))
    n = any_res.n
    for key, title in FIGURES.items():
        fig, axes = plt.subplots(n, 1, figsize=(8, 2.6 * n), sharex=True, constrained_layout=True)
        for i, ax in enumerate(np.atleast_1d(axes)):
            if key == "fig2_tracking":
                t = any_res.t
                qd = np.array([scen_ref(tk)[0][i] for tk in t[:: max(1, t.size // 2000)]])
                ax.plot(t[:: max(1, t.size // 2000)], qd, "k--", lw=1.2, label="reference (50)")
            for name, res in results.items():
                y = {"fig2_tracking": res.q, "fig3_errors": res.e, "fig4_torques": res.tau, "fig5_surfaces": res.s}[key]
                ax.plot(res.t, y[:, i], color=COLORS.get(name), lw=1.0, label=LABELS.get(name, name))
            ylabel = {
                "fig2_tracking": f"q{i + 1} (rad)",
                "fig3_errors": f"e{i + 1} (rad)",
                "fig4_torques": f"τ{i + 1} (N·m)",
                "fig5_surfaces": f"s{i + 1}",
            }[key]
            ax.set_ylabel(ylabel)
            ax.grid(True, alpha=0.3)
            ax.set_title(f"({'ab'[i] if i < 2 else i}) joint {i + 1}", fontsize=9, loc="left")
        np.atleast_1d(axes)[0].legend(loc="best", fontsize=8)
        np.atleast_1d(axes)[-1].set_xlabel("t (s)")
        fig.suptitle(title)
        for ext in ("png", "svg"):
            path = out_dir / f"{key}.{ext}"
            # no date and ids salted by the figure's name: the same run writes the same bytes
            meta = {"Date": None} if ext == "svg" else {}
            with atomic_path(path) as tmp, plt.rc_context({"svg.hashsalt": key}):
                fig.savefig(tmp, dpi=120, format=ext, metadata=meta)
            files.append(path)
        plt.close(fig)
    return files


def _fmt(v: float | None) -> str:
    return num(v, digits=4, plain=True, none="not settled")


def _markdown(scenario: Scenario, metrics: dict, claims: list[dict[str, object]], engine: str) -> str:
    lines = [
        "# Reproduction of Tran & Kang (2015), Section 4",
        "",
        f"Scenario `{scenario.name}`: reference (50), initial state (51), friction and disturbance (49), "
        f"Ts = {scenario.Ts:g} s, plant RK4 at Ts, {scenario.T:g} s, engine `{engine}`. Gains: Table 1.",
        f"`rms_error` over t ≥ {RMS_WINDOW_START:g} s; `settling_time` with tolerance {SETTLE_TOL:g} rad; "
        "`control_effort` = ∫τ² dt (N²·m²·s); `chattering_index` = total variation of τ per second (N·m/s).",
        "",
        "| controller | joint | " + " | ".join(next(iter(next(iter(metrics.values())).values())).keys()) + " |",
        "|---|---|" + "---|" * len(next(iter(next(iter(metrics.values())).values()))),
    ]
    for ctrl, joints in metrics.items():
        for joint, vals in joints.items():
            lines.append(f"| {ctrl} | {joint} | " + " | ".join(_fmt(v) for v in vals.values()) + " |")
    lines += ["", "## The paper's claims against this measurement", ""]
    lines += ["| claim | joint | ST-NTSMC | C-TSMC | measured |", "|---|---|---|---|---|"]
    for c in claims:
        verdict = "agrees" if c["holds"] else "**disagrees**"
        lines.append(
            f"| {c['claim']} ({c['metric']}) | {c['joint']} | {_fmt(c['st-ntsmc'])} | {_fmt(c['c-tsmc'])} | {verdict} |"
        )
    bad = [c for c in claims if not c["holds"]]
    lines.append("")
    if bad:
        lines.append(
            "Where the table says **disagrees**, this measurement contradicts the paper's Section 4 text; "
            "the value is what ntsmc measured with the paper's printed parameters, not tuned."
        )
    else:
        lines.append("Every claim checked here agrees with the measurement.")
    return "\n".join(lines) + "\n"


def reproduce(
    out_dir: str | Path = "reports/paper",
    engine: Engine = "native",
    scenario: Scenario | None = None,
    on_start: Callable[[str], None] | None = None,
    progress: Callable[[str, int, int], None] | None = None,
) -> Reproduction:
    """Run both controllers on the paper scenario and write figures, metrics and trajectories."""
    scenario = scenario or paper_scenario()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    results: dict[str, SimulationResult] = {}
    files: list[Path] = []
    for name in CONTROLLERS:
        if on_start is not None:
            on_start(name)
        cb = None if progress is None else (lambda k, K, _n=name: progress(_n, k, K))
        res = run(scenario, name, engine=engine, progress=cb)
        results[name] = res
        files.append(res.to_npz(out / f"{name}.npz"))
    metrics = {name: joint_metrics(res) for name, res in results.items()}
    claims = compare_claims(metrics)
    write_text(out / "metrics.json", json.dumps(metrics, indent=2) + "\n")
    write_text(out / "claims.json", json.dumps(claims, indent=2) + "\n")
    write_text(out / "metrics.md", _markdown(scenario, metrics, claims, engine))
    files += [out / "metrics.json", out / "claims.json", out / "metrics.md"]
    files += _plot(results, out)
    return Reproduction(results=results, metrics=metrics, claims=claims, files=files)
