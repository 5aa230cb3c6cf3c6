"""Sampled-data closed loop: controller at Ts with zero-order hold, plant by fixed-step RK4.

Semantics (docs/equations.md, "Sampled-data loop"): at t_k = k·Ts the law reads
q(t_k), q̇(t_k) and the reference at t_k and computes u_k, s_k from z_k; u_k is
held over [t_k, t_k+1) while the plant takes N = ceil(Ts/h) RK4 steps of Ts/N;
the ST integral state is advanced by z_{k+1} = z_k − Ts·k₂ sign(s_k).

Two engines run these semantics: ``"python"`` (the oracle: ntsmc.laws and
ntsmc.plants, any model and reference) and ``"native"`` (the C core of
fmu_src/core through ntsmc.native: the arm, the servo and the n-link chain with a
sine reference). Both give a `ntsmc.result.SimulationResult`.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ntsmc.errors import Diverged, NotPositiveDefinite
from ntsmc.laws import Law
from ntsmc.plants.base import Plant
from ntsmc.references import Reference
from ntsmc.result import CSV_COLUMNS, SimulationResult

Array = NDArray[np.float64]


def n_substeps(Ts: float, h: float | None) -> int:
    """Number of RK4 steps per sample: ceil(Ts/h), with h = Ts when not given."""
    if not (math.isfinite(Ts) and Ts > 0):
        raise ValueError(f"Ts must be finite and > 0 s, got {Ts!r}")
    if h is None:
        return 1
    if not (math.isfinite(h) and 0 < h <= Ts):
        raise ValueError(f"h (plant RK4 step) must be in (0, Ts] = (0, {Ts:g}] s, got {h!r}")
    # the slack keeps h = Ts/N (up to rounding) at N substeps, not N + 1; the plant FMU uses the same 1e-12
    return max(1, math.ceil(Ts / h - 1e-12))


def _validate_common(T: float, q0: Array, qdot0: Array, n: int) -> int:
    if not (math.isfinite(T) and T >= 0):
        raise ValueError(f"T must be finite and >= 0 s, got {T!r}")
    for name, v in (("q0", q0), ("qdot0", qdot0)):
        if v.shape != (n,) or not np.all(np.isfinite(v)):
            raise ValueError(f"{name} must be {n} finite values, got {v.tolist()}")
    return n


def simulate(
    law: Law,
    plant: Plant,
    reference: Reference,
    q0: ArrayLike,
    qdot0: ArrayLike,
    T: float,
    Ts: float = 1e-4,
    h: float | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SimulationResult:
    """Run the sampled-data closed loop with the Python oracle (ntsmc.laws, ntsmc.plants).

    T: duration (s); Ts: controller sample time (s), 1e-4 in the paper; h: plant
    RK4 step (≤ Ts, default Ts). The number of samples is round(T/Ts).
    `progress(k, K)` is called every 1000 samples when given.
    """
    q = np.asarray(q0, dtype=float).copy()
    qd = np.asarray(qdot0, dtype=float).copy()
    n = _validate_common(T, q, qd, plant.n)
    if reference.n != n or law.model.n != n:
        raise ValueError(f"dimensions differ: plant n={n}, reference n={reference.n}, law model n={law.model.n}")
    N = n_substeps(Ts, h)
    K = int(round(T / Ts))
    dt = Ts / N
    out = {name: np.empty((K + 1, n)) for name in CSV_COLUMNS[1:]}
    tt = np.arange(K + 1) * Ts
    z = np.zeros(n)
    accel = plant.accel
    step = getattr(law, "control_step", None)  # a law behind an actuator (ntsmc.actuator): state beyond z
    state = law.initial_state() if step is not None else None  # type: ignore[attr-defined]

    def diverged(rows: int, why: str) -> Diverged:
        """Diverged at t_rows, with the `rows` rows before it (those of the native loop in the same case)."""
        part = SimulationResult(
            t=tt[:rows],
            **{name: a[:rows] for name, a in out.items()},
            meta={"engine": "python", "law": law.name, "Ts": Ts, "n_sub": N, "T": max(rows - 1, 0) * Ts},
        )
        return Diverged(f"the closed loop diverged at t = {tt[rows]:.6g} s ({why})", float(tt[rows]), part)

    for k in range(K + 1):
        t = tt[k]
        xd, vd, ad = reference(t)
        try:
            if step is not None:
                u, s, z, state = step(Ts, t, q, qd, xd, vd, ad, state)
            else:
                u, s = law.control(t, q, qd, xd, vd, ad, z)
        except NotPositiveDefinite as exc:  # the nominal model at a state that is no longer finite
            raise diverged(k, f"the law's nominal model: {exc}") from None
        out["q"][k] = q
        out["qdot"][k] = qd
        out["e"][k] = q - xd
        out["edot"][k] = qd - vd
        out["s"][k] = s
        out["tau"][k] = u
        out["z"][k] = z
        if k == K:
            break
        if step is None:
            z = law.z_update(Ts, s, z)
        try:
            for j in range(N):
                ts = t + j * dt
                k1q, k1v = qd, accel(ts, q, qd, u)
                k2q, k2v = qd + 0.5 * dt * k1v, accel(ts + 0.5 * dt, q + 0.5 * dt * k1q, qd + 0.5 * dt * k1v, u)
                k3q, k3v = qd + 0.5 * dt * k2v, accel(ts + 0.5 * dt, q + 0.5 * dt * k2q, qd + 0.5 * dt * k2v, u)
                k4q, k4v = qd + dt * k3v, accel(ts + dt, q + dt * k3q, qd + dt * k3v, u)
                q = q + (dt / 6.0) * (k1q + 2.0 * k2q + 2.0 * k3q + k4q)
                qd = qd + (dt / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
        except NotPositiveDefinite as exc:  # the plant at an RK4 stage that is no longer finite
            raise diverged(k + 1, f"the plant: {exc}") from None
        if progress is not None and k % 1000 == 0:
            progress(k, K)
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            raise diverged(k + 1, f"q = {q.tolist()}, qdot = {qd.tolist()}")
    if progress is not None:
        progress(K, K)
    return SimulationResult(t=tt, **out, meta={"engine": "python", "law": law.name, "Ts": Ts, "n_sub": N, "T": K * Ts})
