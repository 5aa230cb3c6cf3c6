"""The figures of a tuning run: the front in objective space, the gains in parallel coordinates, and the
picked point's time responses against Table 1's gains (PNG files)."""

from __future__ import annotations

import dataclasses
from itertools import combinations
from pathlib import Path
from typing import Any

import numpy as np

from ntsmc.atomic import atomic_path
from ntsmc.scenarios import model_scenario, run
from ntsmc.tuning.search import TuneResult
from ntsmc.tuning.userplant import nominal_task, simulate_task


def _plt() -> Any:
    import matplotlib  # here: matplotlib is heavy and only the figures need it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # here: as above

    plt.rcParams.update({"font.size": 8, "axes.grid": True, "grid.alpha": 0.3, "lines.linewidth": 1.1})
    return plt


def _save(fig: Any, path: Path) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=130, bbox_inches="tight", metadata={"Software": None})
    fig.clf()


def front_figure(result: TuneResult, chosen: int, path: Path) -> None:
    """Every certified candidate and the front, pair by pair of objectives, the pick and Table 1 marked."""
    plt = _plt()
    objs = result.spec.objectives
    pairs = list(combinations(range(len(objs)), 2)) or [(0, 0)]
    fig, axes = plt.subplots(1, len(pairs), figsize=(4.2 * len(pairs), 3.4), squeeze=False)
    feas = [e for e in result.evaluations if e.feasible]
    front = result.front_points()
    for ax, (i, j) in zip(axes[0], pairs):
        oi, oj = objs[i].name, objs[j].name
        ax.scatter(
            [e.objectives[oi] for e in feas],
            [e.objectives[oj] for e in feas],
            s=8,
            c="0.7",
            label="certified, robust candidates",
        )
        pts = sorted((e.objectives[oi], e.objectives[oj]) for e in front)
        ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-", ms=4, label="front")
        c = front[chosen]
        ax.plot(c.objectives[oi], c.objectives[oj], "*", ms=13, color="C3", label="pick")
        if result.table1.failed_runs == 0:
            ax.plot(result.table1.objectives[oi], result.table1.objectives[oj], "s", ms=7, color="k", label="Table 1")
        ax.set_xlabel(objs[i].label)
        ax.set_ylabel(objs[j].label)
        # the view of the front and Table 1: a candidate far beyond them (a torque peak of 1e8 N·m) is left out
        shown = [(e.objectives[oi], e.objectives[oj]) for e in front]
        if result.table1.failed_runs == 0:
            shown.append((result.table1.objectives[oi], result.table1.objectives[oj]))
        for axis, vals in ((ax.set_xlim, [p[0] for p in shown]), (ax.set_ylim, [p[1] for p in shown])):
            lo, hi = min(vals), max(vals)
            pad = 0.15 * (hi - lo) if hi > lo else 0.15 * abs(hi) or 1.0
            axis(lo - pad, hi + pad)
    axes[0][0].legend(loc="best")
    fig.suptitle(f"{result.spec.name}: front over {result.spec.samples} plants")
    _save(fig, path)


def gains_figure(result: TuneResult, chosen: int, path: Path) -> None:
    """Parallel coordinates of the front's searched gains, each axis scaled to its search range."""
    plt = _plt()
    names = result.spec.names
    fig, ax = plt.subplots(figsize=(1.2 + 1.3 * len(names), 3.2))
    x = np.arange(len(names))
    for k, e in enumerate(result.front_points()):
        y = [
            (e.gains[n] - result.spec.ranges[n][0]) / (result.spec.ranges[n][1] - result.spec.ranges[n][0])
            for n in names
        ]
        ax.plot(
            x, y, color="C3" if k == chosen else "C0", alpha=1.0 if k == chosen else 0.4, lw=2.2 if k == chosen else 1.0
        )
    ax.set_xticks(x, [f"{n}\n[{result.spec.ranges[n][0]:g}, {result.spec.ranges[n][1]:g}]" for n in names])
    ax.set_ylim(-0.05, 1.05)
    ax.set_ylabel("position in the search range")
    ax.set_title("front gains (pick in red)")
    _save(fig, path)


def response_figure(result: TuneResult, chosen: int, path: Path) -> None:
    """Tracking error and torque of the picked gains and Table 1's on the model's nominal-mismatch scenario
    (the arm: the paper's with the 0.5 kg payload), over the spec's horizon T."""
    plt = _plt()
    spec = result.spec
    picked = {"pick": result.front_points()[chosen].gains, "Table 1": result.table1.gains}
    if spec.plant is not None and spec.user_robustness is not None:  # a user's plant: its defaults, Python engine
        title = f"{spec.plant.cls} (its defaults)"
        runs = {
            label: simulate_task(
                nominal_task(spec.plant, spec.user_robustness, spec.law, g, T=spec.T, Ts=spec.Ts, h=spec.h)
            )
            for label, g in picked.items()
        }
    else:
        sc = model_scenario(spec.model, "mismatch" if spec.model == "arm" else None)
        sc = dataclasses.replace(sc, T=spec.T, Ts=spec.Ts)
        title = sc.name
        runs = {label: run(sc, spec.law, g) for label, g in picked.items()}
    n = next(iter(runs.values())).n
    fig, axes = plt.subplots(2, n, figsize=(3.6 * n, 4.6), squeeze=False, sharex=True)
    for label, res in runs.items():
        for j in range(n):
            axes[0][j].plot(res.t, res.e[:, j], label=label)
            axes[1][j].plot(res.t, res.tau[:, j], label=label)
            axes[0][j].set_title(f"joint {j + 1}")
    user = spec.plant is not None  # a user's plant: its own units (metres and newtons for a gantry)
    axes[0][0].set_ylabel("e (the plant's units)" if user else "e (rad)")
    axes[1][0].set_ylabel("τ (the plant's units)" if user else "τ (N·m)")
    for ax in axes[1]:
        ax.set_xlabel("t (s)")
    axes[0][0].legend()
    fig.suptitle(f"{title}: picked gains against Table 1")
    _save(fig, path)
