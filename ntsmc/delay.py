"""The one-sample delay of Jacobi coupling and the controller FMU's compensation of it.

A master that steps every FMU and then exchanges values (Jacobi order: OSP
libcosim, Ecos and, by its documentation, Simulink) hands the controller q, q̇
of the previous communication point t_k−1 when it reads τ_k at t_k. The
controller FMU's `compensate_delay` then predicts q(t_k), q̇(t_k) from the
stale measurement by one RK4 step of its nominal model (48) with the torque it
held over [t_k−1, t_k], plus the residual of an earlier prediction, the one
with the nearest torque among the last HISTORY
(docs/equations.md, "Stale measurement").

`delay_effect` measures what the delay does to a law on a scenario, with and
without the compensation, against the delay-free (Gauss-Seidel) loop of the
paper's sampled-data analysis; `delay_certificate` does it for every law, for
the report and the FMU certificate.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike

from ntsmc.errors import NotPositiveDefinite
from ntsmc.fmu import cosimulate
from ntsmc.laws import LAW_NAMES
from ntsmc.linalg import nominal_solve
from ntsmc.metrics import RMS_WINDOW_START, SETTLE_TOL, joint_metrics, settle_time
from ntsmc.plants import ArmPlant, arm_terms
from ntsmc.result import SimulationResult
from ntsmc.scenarios import paper_scenario

# The three loops a delay figure compares: the delay-free loop, the delayed one and the compensated one
LOOPS: tuple[str, ...] = ("gauss-seidel", "jacobi", "jacobi-compensated")
# What the compensation must achieve: max |Δq| to the delay-free loop at least this many times smaller
REDUCTION_TARGET = 10.0
# How many residuals the compensation keeps (NTSMC_DELAY_HISTORY of fmu_src/Controller/config.h, tested equal)
HISTORY = 16


def delay_runs(
    law: str,
    fmi: int = 2,
    scenario: object | None = None,
    gains: Mapping[str, object] | None = None,
    gauss_seidel: SimulationResult | None = None,
) -> dict[str, SimulationResult]:
    """The three co-simulated loops of LOOPS for `law` (ntsmc.fmu.cosimulate), keyed by loop.

    gauss_seidel: an already computed Gauss-Seidel run of the same law, FMI
    version, scenario and gains, reused instead of running it again.
    """

    sc = scenario if scenario is not None else paper_scenario()
    gs = gauss_seidel if gauss_seidel is not None else cosimulate(law, fmi, sc, gains)
    return {
        "gauss-seidel": gs,
        "jacobi": cosimulate(law, fmi, sc, gains, coupling="jacobi"),
        "jacobi-compensated": cosimulate(law, fmi, sc, gains, coupling="jacobi", compensate_delay=True),
    }


def deviation(a: SimulationResult, b: SimulationResult) -> np.ndarray:
    """max over the joints of |q_a − q_b| at each t_k (rad)."""
    return np.max(np.abs(a.q - b.q), axis=1)


def delay_metrics(runs: Mapping[str, SimulationResult], window_start: float | None = None) -> dict[str, object]:
    """The delay figures of `runs` (as `delay_runs` returns them), per joint (lists, joint 1 first).

    * ``max_dq``, ``max_dq_compensated``: max over the run of |q − q_gauss-seidel| of the Jacobi loop
      without and with the compensation (rad);
    * ``reduction``: max |Δq| without over max |Δq| with the compensation, both over the joints
      (inf if the compensated loop is the delay-free one);
    * ``settling_time``: {loop: time after which |e| ≤ ntsmc.metrics.SETTLE_TOL, None if never};
    * ``steady_s``: {loop: max |s| over t ≥ window_start (default ntsmc.metrics.RMS_WINDOW_START)};
    * ``rms_error``: {loop: RMS of e over t ≥ window_start (rad)};

    with e = q − q_d and s the surface (3) (C-TSMC: its surface of (52)) at the
    plant state of t_k in every loop.
    """

    gs = runs["gauss-seidel"]
    w0 = RMS_WINDOW_START if window_start is None else float(window_start)
    n = gs.n
    out: dict[str, object] = {
        "Ts": gs.meta.get("Ts"),
        "T": gs.meta.get("T"),
        "window_start": w0,
        "max_dq": [float(np.max(np.abs(runs["jacobi"].q[:, j] - gs.q[:, j]))) for j in range(n)],
        "max_dq_compensated": [
            float(np.max(np.abs(runs["jacobi-compensated"].q[:, j] - gs.q[:, j]))) for j in range(n)
        ],
    }
    worst, comp = max(out["max_dq"]), max(out["max_dq_compensated"])
    out["reduction"] = float(worst / comp) if comp > 0 else float("inf")
    win = gs.t >= w0 - 1e-12 * max(1.0, abs(w0))
    out["settling_time"] = {c: [settle_time(r.t, r.e[:, j], SETTLE_TOL) for j in range(n)] for c, r in runs.items()}
    out["steady_s"] = {c: [float(np.max(np.abs(r.s[win, j]))) for j in range(n)] for c, r in runs.items()}
    out["rms_error"] = {
        c: [joint_metrics(r, window_start=w0)[f"q{j + 1}"]["rms_error"] for j in range(n)] for c, r in runs.items()
    }
    return out


def delay_effect(
    law: str = "st-ntsmc",
    fmi: int = 2,
    scenario: object | None = None,
    gains: Mapping[str, object] | None = None,
    window_start: float | None = None,
) -> dict[str, object]:
    """What the one-sample measurement delay of Jacobi coupling does to `law` on `scenario` (default: the
    paper's (47)-(51), Ts = 1e-4 s, 10 s), with and without `compensate_delay`: `delay_metrics` of the three
    loops of `delay_runs`, with the law, FMI version and scenario name."""
    sc_name = getattr(scenario, "name", None) if scenario is not None else "paper"
    runs = delay_runs(law, fmi, scenario, gains)
    return {"law": law, "fmi": fmi, "scenario": sc_name, **delay_metrics(runs, window_start)}


def delay_certificate(
    fmi: int = 2,
    scenario: object | None = None,
    laws: Sequence[str] | None = None,
    gauss_seidel: Mapping[str, SimulationResult] | None = None,
) -> dict[str, dict[str, object]]:
    """`delay_effect` for each law (default: every law of ntsmc.laws.LAW_NAMES), keyed by law.

    gauss_seidel: already computed Gauss-Seidel runs by law, reused.
    """

    out: dict[str, dict[str, object]] = {}
    for law in laws if laws is not None else LAW_NAMES:
        runs = delay_runs(law, fmi, scenario, None, (gauss_seidel or {}).get(law))
        out[law] = {"law": law, "fmi": fmi, **delay_metrics(runs)}
    return out


# The change of q1(0) (rad) whose effect on the delay-free loop `sensitivity` measures
NUDGE = 1e-12


def sensitivity(
    law: str,
    fmi: int = 2,
    scenario: object | None = None,
    gains: Mapping[str, object] | None = None,
    gauss_seidel: SimulationResult | None = None,
) -> float:
    """max over the run and the joints of |Δq| between the delay-free (Gauss-Seidel) loop and the same loop with
    q1(0) moved by NUDGE: how reproducible the loop is. A law that chatters (NTSMC sign) switches at other samples
    once two runs differ at all, and its trajectories part by about its chattering band, so no compensation of
    the delay can bring the deviation from the delay-free loop below this floor."""
    sc = scenario if scenario is not None else paper_scenario()
    gs = gauss_seidel if gauss_seidel is not None else cosimulate(law, fmi, sc, gains)
    q0 = (sc.q0[0] + NUDGE, *sc.q0[1:])  # type: ignore[attr-defined]
    nudged = cosimulate(law, fmi, sc.with_(q0=q0), gains)  # type: ignore[attr-defined]
    return float(deviation(nudged, gs).max())


# ---- the compensation's prediction, as the controller FMU computes it -------------------------------


def nominal_step(nominal: object, x: Sequence[float], tau: Sequence[float], h: float) -> np.ndarray:
    """(q, q̇) = x advanced over h by one classic RK4 step of the nominal arm (47)-(48) without the
    unknown terms (49), τ held: Φ_h(x, τ) of docs/equations.md ("Stale measurement").

    nominal: an ntsmc.plants.ArmParams. The operations are those of the controller FMU (and of
    ntsmc.simulate's RK4), in the same order, so the result is the FMU's to the bit. NotPositiveDefinite where the
    FMU refuses the step (ntsmc_arm_rk4's guard): at a stage det M of (48), as the solve forms it, is below half
    its lower bound l₁²l₂²m₂m₁, not positive or not finite (M singular to working precision; never in the EVA
    proof's box, nor for any arm with 1 + (m₂/m₁)(1 + l₂/l₁)² ≤ 2.2e14: fmu_src/core/ntsmc_core.c).
    """

    plant = ArmPlant(nominal, friction=False, disturbance=False)
    p = plant.params
    floor = 0.5 * (p.l1 * p.l1) * (p.l2 * p.l2) * (p.m2 * p.m1)

    def accel(t: float, q: np.ndarray, qd: np.ndarray, u: np.ndarray) -> np.ndarray:
        M = arm_terms(p, q, qd)[0]
        det = float(M[0, 0]) * float(M[1, 1]) - float(M[0, 1]) * float(M[1, 0])  # ntsmc_la_det2
        if not (det >= floor) or not (det > 0.0) or not math.isfinite(det):
            raise NotPositiveDefinite(
                f"the built-in nominal arm's inertia M (48) is singular to working precision at a stage of the "
                f"prediction (det M = {det:.17g} below half of l1^2 l2^2 m2 m1 = {2.0 * floor:.17g})"
            )
        return plant.accel(t, q, qd, u)

    x = np.asarray(x, dtype=float)
    u = np.asarray(tau, dtype=float)
    q, qd = x[:2], x[2:]
    k1q, k1v = qd, accel(0.0, q, qd, u)
    k2q, k2v = qd + 0.5 * h * k1v, accel(0.0, q + 0.5 * h * k1q, qd + 0.5 * h * k1v, u)
    k3q, k3v = qd + 0.5 * h * k2v, accel(0.0, q + 0.5 * h * k2q, qd + 0.5 * h * k2v, u)
    k4q, k4v = qd + h * k3v, accel(0.0, q + h * k3q, qd + h * k3v, u)
    return np.concatenate(
        [
            q + (h / 6.0) * (k1q + 2.0 * k2q + 2.0 * k3q + k4q),
            qd + (h / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v),
        ]
    )


def external_step(M0: ArrayLike, h0: ArrayLike, x: Sequence[float], tau: Sequence[float], h: float) -> np.ndarray:
    """(q, q̇) = x of n joints advanced over h under the constant acceleration a = M₀⁻¹(τ − h₀) of a nominal model
    fed from outside (use_external_model): q + h q̇ + h²a/2, q̇ + h a (docs/equations.md, "Stale measurement",
    "External model"). a is solved as the law solves M₀⁻¹h₀ (ntsmc.linalg.nominal_solve), and every operation is
    the controller FMU's in its order, so the result is the FMU's to the bit. NotPositiveDefinite for an M₀ the
    law refuses."""

    x = np.asarray(x, dtype=float)
    hv = np.asarray(h0, dtype=float)
    n = len(hv)
    a = nominal_solve(np.asarray(M0, dtype=float).reshape(n, n), np.asarray(tau, dtype=float) - hv)
    q, qd = x[:n], x[n:]
    return np.concatenate([q + (h * qd + 0.5 * h * h * a), qd + h * a])


def remember(
    history: Sequence[tuple[np.ndarray, np.ndarray]], residual: ArrayLike, tau: ArrayLike
) -> list[tuple[np.ndarray, np.ndarray]]:
    """The residual history after a fresh measurement: `history` (oldest first) with (residual, τ) appended,
    the oldest dropped beyond HISTORY, as the controller FMU keeps it."""
    return [*history, (np.asarray(residual, dtype=float), np.asarray(tau, dtype=float))][-HISTORY:]


def nearest(history: Sequence[tuple[np.ndarray, np.ndarray]], tau: Sequence[float]) -> int:
    """The age j (0: the newest) of the residual the correction takes for the prediction made with torque `tau`:
    the one minimising (1 + j) |τ − τ_j|², the newest of equal weights (docs/equations.md, "The estimate").

    history: the last (at most HISTORY) residuals r = x_measured − Φ_h(x_previous, τ_r), oldest first, each
    with the torque τ_r held over its step; not empty.
    """
    best, pick = 0.0, 0
    for age, (_, t) in enumerate(reversed(history)):
        dist = 0.0
        for i in range(len(t)):  # summed in joint order, as the FMU does
            e = float(tau[i]) - float(t[i])
            dist += e * e
        dist *= 1.0 + age
        if age == 0 or dist < best:
            best, pick = dist, age
    return pick


def correction(history: Sequence[tuple[np.ndarray, np.ndarray]], tau: Sequence[float]) -> np.ndarray:
    """The correction added to the prediction made with torque `tau` (docs/equations.md, "The estimate"): 0
    without a residual, else the residual of `nearest`, the last step with the torque nearest the one
    predicted with, whose torque-dependent part of the model error (an inertia mismatch) is then the one
    that step measured, where the newest residual's would carry it to another torque level."""
    if not history:
        return np.zeros(2 * len(tau))
    return np.array(history[-1 - nearest(history, tau)][0], dtype=float)


def jacobi_estimates(x: np.ndarray, tau: np.ndarray, h: float, nominal: object) -> np.ndarray:
    """The compensated controller's estimates x̂_k of (q, q̇)(t_k) under a Jacobi master.

    x: (K+1, 4) the measurements q, q̇ the master sets after reading τ_k (those of t_k); tau: (K+1, 2)
    the torques τ_k the plant holds over [t_k, t_k+1); h: the communication step; nominal: the
    controller's ntsmc.plants.ArmParams. Row 0 is x_0 (before the first step the measurement is fresh);
    row k ≥ 1 is Φ_h(x_k−1, τ_k−1) + the correction of the residuals measured up to t_k−1.
    """
    K = len(x) - 1
    out = np.empty((K + 1, 4))
    out[0] = x[0]
    history: list[tuple[np.ndarray, np.ndarray]] = []
    pred: np.ndarray | None = None
    for k in range(K):
        if pred is not None:
            history = remember(history, x[k] - pred, tau[k - 1])
        pred = nominal_step(nominal, x[k], tau[k], h)
        out[k + 1] = pred + correction(history, tau[k])
    return out
