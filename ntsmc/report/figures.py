"""The report's figures, as inline SVG: convergence on log axes, phase portraits, torques, gains, equivalence.

Every function takes data ntsmc computed (simulation results, gain functions of
ntsmc.gains, stored campaign rows, benchmark records) and returns a `Figure`:
the SVG markup, its alt text and its caption. Long trajectories are reduced to
per-bucket envelopes (min and max of each bucket of samples), so a chattering
torque shows as the band it is and the SVG stays small.
"""

from __future__ import annotations

import io
import math
import re
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from ntsmc.fmt import num
from ntsmc.gains import (
    delta2_max_exact,
    delta2_max_lipschitz,
    delta_max_34,
    delta_max_p36,
    k2_min_34,
    k2_min_lipschitz,
)

LABELS = {"st-ntsmc": "ST-NTSMC", "c-tsmc": "C-TSMC", "ntsmc-sign": "NTSMC (sign)"}
COLORS = {"st-ntsmc": "#c0392b", "c-tsmc": "#2c6fbb", "ntsmc-sign": "#1e8449"}
JOINT_STYLES = ("-", "--")
BUCKETS = 500  # envelope buckets per trajectory: ~2 per pixel column of a 700 px wide panel


@dataclass
class Figure:
    """One figure of the page: inline SVG markup, alt text and caption (plain text)."""

    key: str
    svg: str
    alt: str
    caption: str


def _plt() -> Any:
    import matplotlib  # deferred: matplotlib is slow to import

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # deferred: matplotlib is slow to import

    return plt


def _style() -> dict[str, Any]:
    return {
        "font.size": 8,
        "axes.titlesize": 8.5,
        "axes.labelsize": 8,
        "legend.fontsize": 7,
        "xtick.labelsize": 7,
        "ytick.labelsize": 7,
        "axes.grid": True,
        "grid.alpha": 0.3,
        "svg.fonttype": "none",
        "lines.linewidth": 1.1,
        "axes.spines.top": False,
        "axes.spines.right": False,
    }


def to_svg(fig: Any, key: str, alt: str, caption: str) -> Figure:
    """The figure as inline SVG markup (no XML prologue, ids salted by key, scalable by CSS)."""
    plt = _plt()
    buf = io.StringIO()
    # text stays text (selectable, small, crisp); the salt keeps ids distinct between the figures of one page
    with plt.rc_context({"svg.hashsalt": key, "svg.fonttype": "none"}):
        fig.savefig(buf, format="svg", metadata={"Date": None, "Creator": None})
    plt.close(fig)
    svg = buf.getvalue()
    svg = svg[svg.index("<svg") :]
    svg = re.sub(r"<metadata>.*?</metadata>", "", svg, flags=re.S)
    # width/height in pt are replaced by CSS (width 100 %, height from the viewBox)
    svg = re.sub(r'^<svg([^>]*?) width="[^"]*" height="[^"]*"', r"<svg\1", svg, count=1)
    svg = svg.replace("<svg", f'<svg role="img" aria-label="{_attr(alt)}"', 1)
    # coordinates to 0.01 pt (a hundredth of a point is far below a pixel even at 4x zoom): a third of the bytes
    svg = re.sub(r'(?<=[ "MLCz,-])(\d+\.\d\d)\d+', r"\1", svg)
    return Figure(key=key, svg=svg, alt=alt, caption=caption)


def _attr(s: str) -> str:
    return s.replace("&", "&amp;").replace('"', "&quot;").replace("<", "&lt;")


def envelope(t: np.ndarray, y: np.ndarray, buckets: int = BUCKETS) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t of each bucket's midpoint, min, max of y over the bucket): what a pixel column of the curve shows."""
    n = t.size
    k = max(1, n // buckets)
    m = (n // k) * k
    tt = t[:m].reshape(-1, k)
    yy = y[:m].reshape(-1, k)
    tm, lo, hi = tt.mean(axis=1), yy.min(axis=1), yy.max(axis=1)
    if m < n:
        tm = np.append(tm, t[m:].mean())
        lo, hi = np.append(lo, y[m:].min()), np.append(hi, y[m:].max())
    return tm, lo, hi


def _floor(y: np.ndarray, tiny: float = 1e-300) -> np.ndarray:
    return np.maximum(y, tiny)


# ------------------------------------------------------------------ reproduction


def convergence(results: Mapping[str, Any], bounds: Mapping[str, Sequence[Mapping[str, Any]]]) -> Figure:
    """|e_i(t)| and ‖s(t)‖ on log axes, one column per controller, time bounds as vertical markers.

    bounds: {law: [{"t": s, "label": text, "row": "e"|"s"}...]}; a bound beyond the run is written in the panel.
    """
    plt = _plt()
    laws = list(results)
    with plt.rc_context(_style()):
        fig, axes = plt.subplots(
            2,
            len(laws),
            figsize=(3.6 * len(laws) if len(laws) < 3 else 3.0 * len(laws), 4.2),
            sharex=True,
            sharey="row",
            squeeze=False,
            constrained_layout=True,
        )
        for c, law in enumerate(laws):
            res = results[law]
            ax_e, ax_s = axes[0][c], axes[1][c]
            for j in range(res.e.shape[1]):
                tm, _, hi = envelope(res.t, np.abs(res.e[:, j]))
                ax_e.semilogy(tm, _floor(hi), JOINT_STYLES[j % 2], color=COLORS.get(law), label=f"|e{j + 1}|")
            tm, _, hi = envelope(res.t, np.linalg.norm(res.s, axis=1))
            ax_s.semilogy(tm, _floor(hi), color=COLORS.get(law), label="‖s‖")
            ax_e.set_title(LABELS.get(law, law))
            ax_e.set_ylabel("|e_i| (rad)")
            ax_s.set_ylabel("‖s‖ (rad/s)")
            ax_s.set_xlabel("t (s)")
            T = float(res.t[-1])
            off = {"e": 0, "s": 0}
            for b in bounds.get(law, []):
                ax = ax_e if b.get("row") == "e" else ax_s
                tb = b.get("t")
                if tb is not None and math.isfinite(tb) and 0 <= tb <= T:
                    measured = b.get("theorem") == "measured"
                    ax.axvline(
                        tb,
                        color="0.45" if measured else "k",
                        ls="--" if measured else ":",
                        lw=1.0,
                        label=f"{b['label']} ({num(tb, 's')})",
                    )
                else:
                    ax.text(
                        0.98,
                        0.96 - 0.09 * off[b.get("row", "s")],
                        b["label"] + (f" = {num(tb, 's')}, beyond the run" if tb is not None else ""),
                        transform=ax.transAxes,
                        ha="right",
                        va="top",
                        fontsize=6.5,
                    )
                    off[b.get("row", "s")] += 1
            ax_e.legend(loc="lower left", ncol=2)
            if any(b.get("row", "s") == "s" and b.get("t") is not None and b["t"] <= T for b in bounds.get(law, [])):
                ax_s.legend(loc="center right" if off["s"] else "upper right", fontsize=6)
    alt = (
        "Log-scale tracking error |e_i(t)| and sliding variable norm ‖s(t)‖ against time, one column per "
        "controller, with the theorems' time bounds as dotted vertical lines."
    )
    cap = (
        "Finite-time convergence and steady-state precision. Upper envelope of |e_i| (rad, both joints) and of "
        "‖s‖ over buckets of 20 samples (Ts = 0.1 ms). Dotted: the time bounds of the theorems that apply; dashed: "
        "the measured reaching time "
        "(their values and premises are in the table below)."
        + (
            " NTSMC (20) with sign switching, not in the paper's figures, runs the same scenario for Theorem 7."
            if "ntsmc-sign" in results
            else ""
        )
    )
    return to_svg(fig, "convergence", alt, cap)


def phase_portraits(results: Mapping[str, Any], surfaces: Mapping[str, Mapping[str, float]]) -> Figure:
    """(e_j, ė_j) per joint, both controllers, with each law's sliding surface drawn as a curve.

    surfaces: {"st-ntsmc": {"beta1": β₁ (first joint's)}, "c-tsmc": {"beta": β, "gamma": γ}}: ST-NTSMC's
    surface (3) tends to ė = −β₁e as e^(−λt) → 0; C-TSMC's e + β sig(ė)^γ = 0 is ė = −sig(e/β)^(1/γ).
    """
    plt = _plt()
    n = next(iter(results.values())).e.shape[1]
    with plt.rc_context(_style()):
        fig, axes = plt.subplots(1, n, figsize=(3.6 * n, 3.0), squeeze=False, constrained_layout=True)
        for j in range(n):
            ax = axes[0][j]
            emax = 0.0
            for law, res in results.items():
                step = max(1, res.t.size // 3000)
                e, de = res.e[::step, j], res.edot[::step, j]
                emax = max(emax, float(np.abs(e).max()))
                ax.plot(e, de, color=COLORS.get(law), lw=0.9, label=LABELS.get(law, law))
                ax.plot(e[:1], de[:1], "o", color=COLORS.get(law), ms=3)
            ylo, yhi = ax.get_ylim()  # the trajectories' range: the surface curves are cut to it
            grid = np.linspace(-1.1 * emax, 1.1 * emax, 201)
            st = surfaces.get("st-ntsmc", {})
            if "beta1" in st:
                ax.plot(
                    grid,
                    -st["beta1"] * grid,
                    color="k",
                    ls="--",
                    lw=0.8,
                    label=f"ST-NTSMC surface as t → ∞: ė = −{num(st['beta1'])} e",
                )
            ct = surfaces.get("c-tsmc", {})
            if "beta" in ct and "gamma" in ct:
                x = grid / ct["beta"]
                ax.plot(
                    grid,
                    -np.sign(x) * np.abs(x) ** (1.0 / ct["gamma"]),
                    color="k",
                    ls=":",
                    lw=0.9,
                    label=f"C-TSMC surface: e + {num(ct['beta'])} sig(ė)^{num(ct['gamma'])} = 0",
                )
            ax.set_ylim(ylo, yhi)
            ax.set_xlabel(f"e{j + 1} (rad)")
            ax.set_ylabel(f"ė{j + 1} (rad/s)")
            ax.set_title(f"joint {j + 1}")
        axes[0][0].legend(loc="best")
    alt = (
        "Phase portraits of the tracking error: ė against e for each joint, both controllers, with the sliding "
        "surfaces."
    )
    cap = (
        "Phase portraits (e_j, ė_j), dots at t = 0. ST-NTSMC's surface (3) depends on time and on both joints; "
        "drawn is its limit as e^(−λt) → 0. C-TSMC's surface (52) is drawn exactly."
    )
    return to_svg(fig, "phase", alt, cap)


def torques(results: Mapping[str, Any]) -> Figure:
    """τ per controller on its own panel (its own y-range), as min/max envelopes; z(t) for ST-NTSMC below."""
    plt = _plt()
    laws = list(results)
    has_z = "st-ntsmc" in results
    rows = len(laws) + (1 if has_z else 0)
    with plt.rc_context(_style()):
        fig, axes = plt.subplots(
            rows, 1, figsize=(7.2, 1.75 * rows), sharex=True, squeeze=False, constrained_layout=True
        )
        for r, law in enumerate(laws):
            ax, res = axes[r][0], results[law]
            for j in range(res.tau.shape[1]):
                tm, lo, hi = envelope(res.t, res.tau[:, j])
                shade = COLORS.get(law) if j == 0 else "#555555"
                ax.fill_between(tm, lo, hi, color=shade, alpha=0.55 if j == 0 else 0.4, lw=0.4, label=f"τ{j + 1}")
            _robust_ylim(ax, res.t, res.tau, "N·m")
            ax.set_ylabel("τ (N·m)")
            ax.set_title(f"{LABELS.get(law, law)} torque", loc="left")
            ax.legend(loc="upper right", ncol=2)
        if has_z:
            ax, res = axes[-1][0], results["st-ntsmc"]
            for j in range(res.z.shape[1]):
                tm, lo, hi = envelope(res.t, res.z[:, j])
                ax.plot(tm, hi, JOINT_STYLES[j % 2], color=COLORS["st-ntsmc"], label=f"z{j + 1}")
            ax.set_ylabel("z (rad/s²)")
            ax.set_title("ST-NTSMC integral state z of (29)", loc="left")
            ax.legend(loc="upper right", ncol=2)
        axes[-1][0].set_xlabel("t (s)")
    alt = "Control torques against time, one panel per controller with its own scale, and ST-NTSMC's z(t)."
    cap = (
        "Control torques τ1, τ2 (N·m), each controller on its own scale; the band is the range of τ within "
        "each 20-sample bucket, so chattering shows as a wide band. Bottom: ST-NTSMC's super-twisting "
        "state z (its units are those of s per second)."
    )
    return to_svg(fig, "torques", alt, cap)


def _robust_ylim(ax: Any, t: np.ndarray, y: np.ndarray, unit: str, q: float = 0.002) -> None:
    """A y-range that the bulk of the signal fills: a short spike beyond it is written at the panel's edge."""
    lo, hi = float(np.quantile(y, q)), float(np.quantile(y, 1.0 - q))
    pad = 0.15 * (hi - lo) or 1.0
    lo, hi = lo - pad, hi + pad
    ymin, ymax = float(y.min()), float(y.max())
    if ymin >= lo and ymax <= hi:
        return
    ax.set_ylim(lo, hi)
    for val, edge, va in ((ymax, hi, "top"), (ymin, lo, "bottom")):
        if (val > hi) if edge == hi else (val < lo):
            i = int(np.unravel_index(np.argmax(y) if edge == hi else np.argmin(y), y.shape)[0])
            ax.annotate(
                f"peak {num(val, unit)} at t = {num(float(t[i]), 's')}, off scale",
                (float(t[i]), edge),
                xytext=(6, -3 if va == "top" else 3),
                textcoords="offset points",
                fontsize=6.5,
                va=va,
            )


def tracking(results: Mapping[str, Any], reference: Mapping[str, np.ndarray] | None = None) -> Figure:
    """q(t) per joint for each controller (Figure 2 of the paper)."""
    plt = _plt()
    res0 = next(iter(results.values()))
    n = res0.q.shape[1]
    with plt.rc_context(_style()):
        fig, axes = plt.subplots(1, n, figsize=(3.6 * n, 2.4), squeeze=False, constrained_layout=True)
        for j in range(n):
            ax = axes[0][j]
            for law, res in results.items():
                step = max(1, res.t.size // 1500)
                ax.plot(res.t[::step], res.q[::step, j], color=COLORS.get(law), label=LABELS.get(law, law))
            qd = res0.q[:, j] - res0.e[:, j]
            step = max(1, res0.t.size // 1500)
            ax.plot(res0.t[::step], qd[::step], color="k", ls=":", lw=1.0, label="reference (50)")
            ax.set_xlabel("t (s)")
            ax.set_ylabel(f"q{j + 1} (rad)")
        axes[0][0].legend(loc="best")
    alt = "Joint angles against time for both controllers and the reference."
    cap = "Tracking of the reference (50) from the initial state (51) (the paper's Figure 2)."
    return to_svg(fig, "tracking", alt, cap)


def closed_loop(res: Any, key: str, title: str, caption: str) -> Figure:
    """One closed loop: q_i(t) with its reference q_d,i = q_i − e_i, and |e_i(t)| on a log axis (upper envelope).

    For a release bundle's page of one FMU: any joint count, one colour per joint, the reference dotted.
    """
    plt = _plt()
    n = res.q.shape[1]
    colors = plt.get_cmap("tab10").colors
    step = max(1, res.t.size // 1500)
    with plt.rc_context(_style()):
        fig, (ax_q, ax_e) = plt.subplots(1, 2, figsize=(7.2, 2.6), constrained_layout=True)
        for j in range(n):
            c = colors[j % len(colors)]
            ax_q.plot(res.t[::step], res.q[::step, j], color=c, label=f"q{j + 1}")
            ax_q.plot(res.t[::step], res.q[::step, j] - res.e[::step, j], color=c, ls=":", lw=1.0)
            tm, _, hi = envelope(res.t, np.abs(res.e[:, j]))
            ax_e.semilogy(tm, _floor(hi), color=c, label=f"|e{j + 1}|")
        ax_q.set_title(title)
        ax_q.set_xlabel("t (s)")
        ax_q.set_ylabel("q (rad); dotted: q_d")
        ax_e.set_xlabel("t (s)")
        ax_e.set_ylabel("|e_i| (rad)")
        ax_q.legend(loc="best", ncol=2 if n > 3 else 1)
    alt = f"{title}: joint angles and their references against time, and the tracking errors on a log axis."
    return to_svg(fig, key, alt, caption)


def equivalence(diffs: Mapping[str, np.ndarray], t: np.ndarray, tol: float) -> Figure | None:
    """max_i |Δq_i(t)| of each FMU run against the Python-side run, on a log axis; None if all are exactly 0."""
    if all(not np.any(d) for d in diffs.values()):
        return None
    plt = _plt()
    with plt.rc_context(_style()):
        fig, ax = plt.subplots(figsize=(7.2, 2.4), constrained_layout=True)
        for name, d in diffs.items():
            nz = d > 0
            if np.any(nz):
                tm, _, hi = envelope(t, d)
                keep = hi > 0
                ax.semilogy(tm[keep], hi[keep], label=f"{name} ({int((~nz).sum()):,} samples exactly 0)")
        ax.axhline(tol, color="k", ls="--", lw=0.8, label=f"{num(tol, 'rad')} (acceptance)")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("max |Δq| (rad)")
        ax.legend()
    alt = "Difference between the FMU co-simulations and the Python-side simulation against time, log scale."
    cap = (
        "max_i |Δq_i| of each FMU co-simulation against the Python-side run; samples where they agree exactly "
        "are left out."
    )
    return to_svg(fig, "equivalence", alt, cap)


def coupling(diffs: Mapping[str, np.ndarray], t: np.ndarray) -> Figure:
    """max_i |q_i(Jacobi) − q_i(Gauss-Seidel)| against time per law, on a log axis: the one-sample delay."""
    plt = _plt()
    with plt.rc_context(_style()):
        fig, ax = plt.subplots(figsize=(7.2, 2.4), constrained_layout=True)
        for name, d in diffs.items():
            tm, _, hi = envelope(t, d)
            keep = hi > 0
            ax.semilogy(tm[keep], hi[keep], label=f"{name} (max {num(float(d.max()), 'rad')})")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("max |Δq| (rad)")
        ax.legend()
    alt = "Difference between Jacobi and Gauss-Seidel coupling of the two FMUs against time, log scale, per law."
    cap = (
        "What a master that steps both FMUs and then exchanges values (Jacobi: libcosim, Ecos, Simulink) does "
        "to the paper scenario: max_i |q_i| difference from ntsmc's controller-first loop (Gauss-Seidel), "
        "without and with the controller's compensate_delay."
    )
    return to_svg(fig, "coupling", alt, cap)


# ------------------------------------------------------------------ gains


def gain_region(
    k1: float,
    k2: float,
    delta_cert: float,
    delta2_lines: Iterable[tuple[float, str]],
    delta_lines: Iterable[tuple[float, str]] = (),
) -> Figure:
    """The k₁–k₂ plane: the boundary k₂ = k₂min(k₁, δ) of (34), the Lipschitz (Moreno–Osorio) boundary, the point.

    delta_cert: the δ that (k₁, k₂) certify through (34) (the boundary through the point);
    delta2_lines: (δ₂, what it is) for the Lipschitz boundaries k₂ = k₂min_L(k₁, 0, δ₂);
    delta_lines: further (δ, what it is) boundaries of (34).
    """
    plt = _plt()
    kmax = max(4.0 * k1, 30.0)
    with plt.rc_context(_style()):
        fig, ax = plt.subplots(figsize=(4.6, 3.4), constrained_layout=True)
        k1s = np.linspace(0.05, kmax, 400)
        ymax = max(6.0 * k2, 40.0)

        def curve(fn: Any, *args: float) -> np.ndarray:
            y = np.array([fn(a, *args) for a in k1s], dtype=float)
            return np.where(np.isfinite(y) & (y < 10 * ymax), y, np.nan)

        y34 = curve(k2_min_34, delta_cert)
        ax.fill_between(
            k1s,
            np.nan_to_num(y34, nan=ymax),
            ymax,
            color="#2a7",
            alpha=0.12,
            lw=0,
            label=f"(34) holds for δ = {num(delta_cert)}",
        )
        ax.plot(k1s, y34, color="#2a7", lw=1.4, label=f"(34) boundary, δ = {num(delta_cert)} (certified)")
        for d, what in delta_lines:
            ax.plot(k1s, curve(k2_min_34, d), color="#2a7", lw=0.9, ls="--", label=f"(34), δ = {num(d)} ({what})")
        d2_own = delta2_max_lipschitz(k1, k2)
        ax.plot(
            k1s,
            curve(k2_min_lipschitz, 0.0, d2_own),
            color="#8e44ad",
            lw=1.2,
            label=f"Lipschitz boundary, δ₂ = {num(d2_own)} (certified)",
        )
        for d2, what in delta2_lines:
            ax.plot(
                k1s,
                curve(k2_min_lipschitz, 0.0, d2),
                color="#8e44ad",
                lw=0.9,
                ls="--",
                label=f"Lipschitz, δ₂ = {num(d2)} ({what})",
            )
        ax.plot([k1], [k2], "o", color="k", ms=5, zorder=5)
        ax.annotate(
            f"Table 1 (k1 = {num(k1)}, k2 = {num(k2)})\nδ < {num(delta_cert)}, δ₂ < {num(d2_own)}",
            (k1, k2),
            xytext=(8, -4),
            textcoords="offset points",
            fontsize=7,
            va="top",
        )
        ax.set_xlim(0, kmax)
        ax.set_ylim(0, ymax)
        ax.set_xlabel("k1 (rad^½/s)")
        ax.set_ylabel("k2 (rad/s²)")
        ax.legend(loc="upper left", fontsize=6.3)
    alt = "The k1–k2 gain plane with the boundary of condition (34), the Lipschitz boundary and the Table 1 point."
    cap = (
        "Gains above a boundary certify its perturbation bound: (34) for |d| ≤ δ|s|^½ (33), and the "
        "Moreno–Osorio condition for a perturbation with |ḋ| ≤ δ₂. Dashed: the bounds the paper's scenario "
        "would need (from the paper-assumptions check)."
    )
    return to_svg(fig, "gain-region", alt, cap)


def delta_max_curve(k1: float, k2: float) -> Figure:
    """δ_max(k₁) at fixed k₂ for (34), for the exact bound of P (36), and δ₂max for the Lipschitz conditions."""
    plt = _plt()
    k1s = np.geomspace(max(k1 / 30.0, 0.05), k1 * 10.0, 120)
    with plt.rc_context(_style()):
        fig, ax = plt.subplots(figsize=(4.6, 3.4), constrained_layout=True)
        for fn, lab, ls in (
            (delta_max_34, "δ_max of (34)", "-"),
            (delta_max_p36, "δ_max, exact for P (36)", "--"),
            (delta2_max_lipschitz, "δ₂max, Moreno–Osorio", "-"),
            (delta2_max_exact, "δ₂max, exact for P (36)", "--"),
        ):
            y = np.array([fn(a, k2) for a in k1s], dtype=float)
            y = np.where(y > 0, y, np.nan)
            color = "#2a7" if "δ_max" in lab else "#8e44ad"
            ax.loglog(k1s, y, ls, color=color, label=lab)
        ax.axvline(k1, color="k", ls=":", lw=0.8)
        ax.plot([k1], [delta_max_34(k1, k2)], "o", color="k", ms=4)
        ax.annotate(
            f"Table 1: {num(delta_max_34(k1, k2))}",
            (k1, delta_max_34(k1, k2)),
            xytext=(5, -10),
            textcoords="offset points",
            fontsize=7,
        )
        ax.set_xlabel("k1 (rad^½/s)")
        ax.set_ylabel("largest certified bound")
        ax.set_title(f"k2 = {num(k2)}")
        ax.legend(loc="lower right", fontsize=6.5)
    alt = "The largest certified perturbation bounds as functions of k1 at the Table 1 value of k2, log-log."
    cap = (
        f"The largest perturbation bound the gains certify, as a function of k1 at k2 = {num(k2)}: δ of (33) "
        "through (34) and through the exact condition for P of (36); δ₂ (|ḋ| ≤ δ₂) through Moreno–Osorio and "
        "exactly for P of (36)."
    )
    return to_svg(fig, "delta-max", alt, cap)


# ------------------------------------------------------------------ campaign


CAMPAIGN_METRICS = (
    ("max_error", "max |e| after the error time (rad)", "error_tol"),
    ("rms_error", "RMS error, worst joint (rad)", "rms_error"),
    ("peak_torque", "peak |τ| (N·m)", "peak_torque"),
)


def campaign_cdfs(rows: Sequence[Mapping[str, Any]], labels: Sequence[str], criteria: Mapping[str, float]) -> Figure:
    """Empirical CDFs of the campaign metrics per controller, the criteria as vertical lines."""
    plt = _plt()
    metrics = [m for m in CAMPAIGN_METRICS if any(r.get(m[0]) is not None for r in rows)]
    with plt.rc_context(_style()):
        fig, axes = plt.subplots(
            1, len(metrics), figsize=(2.5 * len(metrics), 2.5), squeeze=False, constrained_layout=True
        )
        for ax, (m, xlabel, crit) in zip(axes[0], metrics):
            allv = np.array([r[m] for r in rows if r.get(m) is not None and r[m] > 0], dtype=float)
            log = allv.size > 1 and allv.max() / allv.min() > 30
            for i, lab in enumerate(labels):
                v = np.sort([float(r[m]) for r in rows if r["controller"] == lab and r.get(m) is not None])
                n_all = sum(1 for r in rows if r["controller"] == lab)
                if v.size:
                    # runs that did not finish have no metric: the curve tops out below 1
                    ax.step(v, np.arange(1, v.size + 1) / max(n_all, 1), where="post", color=f"C{i}", label=lab)
            if criteria.get(crit) is not None:
                ax.axvline(criteria[crit], color="k", ls="--", lw=0.8, label="limit")
            if log:
                ax.set_xscale("log")
            ax.set_ylim(0, 1.02)
            ax.set_xlabel(xlabel)
            ax.set_ylabel("fraction of runs ≤ x")
        axes[0][0].legend(loc="lower right")
    alt = "Cumulative distributions of the campaign's maximum error, RMS error and peak torque, per controller."
    cap = (
        "Empirical CDFs over the campaign's runs, per controller; dashed: the pass criterion. A curve that "
        "ends below 1 has runs that did not finish."
    )
    return to_svg(fig, "campaign-cdf", alt, cap)


def campaign_pass_rates(controllers: Mapping[str, Mapping[str, Any]]) -> Figure:
    """Pass rate per controller, overall and per criterion, as horizontal bars (%)."""
    plt = _plt()
    names = {"passed": "all criteria", "pass_error": "error", "pass_torque": "peak torque", "pass_rms": "RMS error"}
    labels = list(controllers)
    with plt.rc_context(_style()):
        fig, ax = plt.subplots(figsize=(7.2, 0.5 + 0.75 * len(labels)), constrained_layout=True)
        keys = ["passed"] + sorted({k for c in controllers.values() for k in c.get("criteria_pass_rates", {})})
        h = 0.8 / len(keys)
        for i, lab in enumerate(labels):
            c = controllers[lab]
            for k_i, key in enumerate(keys):
                rate = c.get("pass_rate") if key == "passed" else c.get("criteria_pass_rates", {}).get(key)
                if rate is None:
                    continue
                y = i + (k_i - (len(keys) - 1) / 2) * h
                ax.barh(
                    y,
                    100 * rate,
                    height=h * 0.9,
                    color=f"C{k_i}" if key != "passed" else "#333",
                    label=names.get(key, key) if i == 0 else None,
                )
                ax.text(100 * rate + 1, y, f"{100 * rate:.0f} %", va="center", fontsize=6.5)
        ax.set_yticks(range(len(labels)), labels)
        ax.invert_yaxis()
        ax.set_xlim(0, 112)
        ax.set_xlabel("runs passing (%)")
        ax.legend(loc="lower right", ncol=len(keys), fontsize=6.5)
    alt = "Pass rates of each controller in the campaign, overall and per criterion, as horizontal bars."
    cap = "Share of the runs that pass all criteria (dark) and each criterion on its own."
    return to_svg(fig, "campaign-pass", alt, cap)


# ------------------------------------------------------------------ benchmarks


def tune_front(doc: Mapping[str, Any]) -> Figure:
    """The front of a tuning run (front.json of `ntsmc gains tune`) in its first two objectives, Table 1 beside."""
    plt = _plt()
    o = doc["objectives"]
    labels = doc["objective_labels"]
    j = 1 if len(o) > 1 else 0
    with plt.rc_context(_style()):
        fig, ax = plt.subplots(figsize=(5.2, 3.4))
        pts = sorted((p["objectives"][o[0]], p["objectives"][o[j]]) for p in doc["front"])
        ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-", ms=4, label="front (certified, robust)")
        pick = doc.get("pick")
        if pick is not None:
            c = doc["front"][pick["index"]]["objectives"]
            ax.plot(c[o[0]], c[o[j]], "*", ms=12, color="C3", label=f"pick ({pick['rule']})")
        t1 = doc["table1"]
        if t1.get("failed_runs") == 0:
            ax.plot(t1["objectives"][o[0]], t1["objectives"][o[j]], "s", color="k", ms=6, label="Table 1")
        ax.set_xlabel(labels[0])
        ax.set_ylabel(labels[j])
        ax.legend()
    alt = f"The tuning front in {labels[0]} against {labels[j]}, the picked point and Table 1's gains."
    cap = (
        "Every point is certified by the required conditions and finished every run of the robustness set; each "
        "objective is aggregated over that set."
    )
    return to_svg(fig, "tune-front", alt, cap)


def benchmark_bars(rows: Sequence[Mapping[str, Any]]) -> Figure | None:
    """Measured figure over its target for every headline benchmark that has one (log axis; < 1 meets a ≤ target)."""
    rows = [r for r in rows if r.get("ratio") is not None and r["ratio"] > 0]
    if not rows:
        return None
    plt = _plt()
    with plt.rc_context(_style()):
        fig, ax = plt.subplots(figsize=(7.2, 0.45 + 0.3 * len(rows)), constrained_layout=True)
        y = np.arange(len(rows))
        ratios = [r["ratio"] for r in rows]
        ax.barh(y, ratios, color=["#2a7" if r["meets"] else "#c0392b" for r in rows], height=0.6)
        ax.axvline(1.0, color="k", lw=0.9)
        ax.set_xscale("log")
        ax.set_yticks(y, [r["what"] for r in rows])
        ax.invert_yaxis()
        ax.set_xlabel("share of the target used (measured / limit; left of 1 meets it)")
        lo, hi = min(ratios + [0.5]), max(ratios + [1.5])
        ax.set_xlim(lo / 1.6, hi * 1.6)
    alt = "Each benchmark's measured figure as a share of its target, log-scale bars, with the target at 1."
    cap = (
        "Headline benchmarks against their targets, as the share of the target each uses "
        "(for a throughput target, target over measured): green meets it."
    )
    return to_svg(fig, "benchmarks", alt, cap)


def discretisation(cases: Sequence[Mapping[str, Any]]) -> Figure | None:
    """Explicit against implicit discretisation (benchmarks/results/actuator.json, `implicit_vs_explicit`): per law,
    scenario and sample time, the worse joint's share of torque sign reversals, its max |s| on the guarded surface
    and on the unguarded surface (3), all on log axes."""
    rows = []
    for c in cases:
        try:
            ex, im = c["explicit"], c["implicit"]
            label = (
                f"{c.get('law', 'st-ntsmc')}, {c.get('scenario', 'paper')}, Ts = {num(float(c['Ts']), 's', plain=True)}"
            )
            rows.append(
                (
                    label,
                    100.0 * max(ex["sign_reversal_fraction"]),
                    100.0 * max(im["sign_reversal_fraction"]),
                    max(ex["max_abs_s"]),
                    max(im["max_abs_s"]),
                    max(ex.get("max_abs_s_unguarded", ex["max_abs_s"])),
                    max(im.get("max_abs_s_unguarded", im["max_abs_s"])),
                )
            )
        except (KeyError, TypeError, ValueError):
            continue  # a record without these fields draws no bar, never a broken figure
    if not rows:
        return None
    plt = _plt()
    with plt.rc_context(_style()):
        fig, axes = plt.subplots(1, 3, figsize=(7.2, 0.8 + 0.3 * len(rows)), constrained_layout=True, sharey=True)
        y = np.arange(len(rows))
        for ax, (i_ex, i_im), label in (
            (axes[0], (1, 2), "sign reversals, % of steps"),
            (axes[1], (3, 4), "max |s|, guarded"),
            (axes[2], (5, 6), "max |s|, surface (3)"),
        ):
            ax.barh(y - 0.2, [max(r[i_ex], 1e-12) for r in rows], height=0.38, color="#c0392b", label="explicit")
            ax.barh(y + 0.2, [max(r[i_im], 1e-12) for r in rows], height=0.38, color="#2a7", label="implicit")
            ax.set_xscale("log")
            ax.set_xlabel(label)
        axes[0].axvline(1.0, color="k", lw=0.9)  # the 1 % target
        axes[0].set_yticks(y, [r[0] for r in rows])
        axes[0].invert_yaxis()
        axes[0].legend(loc="lower right")
    alt = (
        "Bars per law, scenario and sample time: the share of torque sign reversals and the max |s| on the guarded "
        "and on the unguarded surface of the explicit and the implicit loop, log axes."
    )
    cap = (
        "Explicit (red) against implicit (green) discretisation of ST-NTSMC and NTSMC sign on the paper and the "
        "0.5 kg mismatch scenarios, t ≥ 2 s (ntsmc's `discretisation` option; benchmarks/bench_actuator.py): the "
        "worse joint's share of steps where the torque changes sign, with the 1 % target, and its max |s| on the "
        "surface with the ε_g floor the controller evaluates and on the paper's surface (3) without it."
    )
    return to_svg(fig, "discretisation", alt, cap)


def torque_limit(rows: Sequence[Mapping[str, Any]]) -> Figure | None:
    """Plain saturation against the conditioned integrator (benchmarks/results/actuator.json, `torque_limit`): per
    scenario and limit, the worse joint's settling time and overshoot, and the time the limit is active."""
    cases: dict[tuple[str, float], dict[str, Mapping[str, Any]]] = {}
    for r in rows:
        try:
            cases.setdefault((str(r["scenario"]), float(r["tau_max"])), {})[str(r["anti_windup"])] = r
        except (KeyError, TypeError, ValueError):
            continue
    pairs = [(k, v) for k, v in cases.items() if {"none", "conditioned"} <= set(v)]
    if not pairs:
        return None

    def worst(r: Mapping[str, Any], key: str) -> float:
        vals = [float("nan") if x is None else float(x) for x in r[key]]
        return max(vals)

    plt = _plt()
    with plt.rc_context(_style()):
        fig, axes = plt.subplots(1, 3, figsize=(7.2, 0.9 + 0.45 * len(pairs)), constrained_layout=True, sharey=True)
        y = np.arange(len(pairs))
        for ax, key, label in (
            (axes[0], "settling_time", "settling time (s)"),
            (axes[1], "overshoot", "overshoot (rad)"),
            (axes[2], "limit_active_s", "limit active (s)"),
        ):
            for dy, aw, colour in ((-0.2, "none", "#c0392b"), (0.2, "conditioned", "#2a7")):
                ax.barh(y + dy, [worst(v[aw], key) for _, v in pairs], height=0.38, color=colour, label=aw)
            ax.set_xlabel(label)
        axes[0].set_yticks(y, [f"{sc}, τmax = {num(tm, 'N·m', plain=True)}" for (sc, tm), _ in pairs])
        axes[0].invert_yaxis()
        axes[0].legend(loc="lower right", title="anti_windup")
    alt = (
        "Bars per scenario and torque limit: settling time, overshoot and time at the limit of ST-NTSMC with "
        "plain saturation and with the conditioned integrator."
    )
    cap = (
        "A torque limit on ST-NTSMC (benchmarks/bench_actuator.py): plain saturation (red) against the conditioned "
        "integrator (green), the worse joint, on the paper scenario and the 0.5 kg mismatch, down to the limit where "
        "it binds for the longest."
    )
    return to_svg(fig, "torque-limit", alt, cap)
