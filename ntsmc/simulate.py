"""Sampled-data closed loop: controller at Ts with zero-order hold, plant by fixed-step RK4.

Semantics (docs/equations.md, "Sampled-data loop"): at t_k = k·Ts the law reads
q(t_k), q̇(t_k) and the reference at t_k and computes u_k, s_k from z_k; u_k is
held over [t_k, t_k+1) while the plant takes N = ceil(Ts/h) RK4 steps of Ts/N;
the ST integral state is advanced by z_{k+1} = z_k − Ts·k₂ sign(s_k).

Two engines run these semantics: ``"python"`` (the oracle: ntsmc.laws and
ntsmc.plants, any model and reference) and ``"native"`` (the C core of
fmu_src/core through ntsmc.native: the arm, the servo and the n-link chain with a
sine reference).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ntsmc.atomic import atomic_path
from ntsmc.errors import NotPositiveDefinite
from ntsmc.laws import Law
from ntsmc.output import read_columns, write_result
from ntsmc.plants.base import Plant
from ntsmc.references import Reference

Array = NDArray[np.float64]

CSV_COLUMNS = ("t", "q", "qdot", "e", "edot", "s", "tau", "z")


@dataclass
class SimulationResult:
    """Sampled closed-loop trajectory: row k is the state at t_k and the τ, s, z computed there.

    The last row's τ, s, z were computed at the final time but not applied.
    """

    t: Array
    q: Array
    qdot: Array
    e: Array
    edot: Array
    s: Array
    tau: Array
    z: Array
    meta: dict[str, object] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return int(self.q.shape[1])

    def every(self, step: int) -> "SimulationResult":
        """Every `step`-th row (the first one included; the last one too, so the end of the run is kept)."""
        if isinstance(step, bool) or not isinstance(step, int) or step < 1:
            raise ValueError(f"every must be an integer >= 1, got {step!r}")
        if step == 1:
            return self
        # a step beyond the rows keeps the first and the last (np.arange takes no step above int64)
        idx = np.arange(0, len(self.t), min(step, max(1, len(self.t))))
        if idx[-1] != len(self.t) - 1:
            idx = np.append(idx, len(self.t) - 1)
        arrays = {name: getattr(self, name)[idx] for name in CSV_COLUMNS}
        return SimulationResult(**arrays, meta={**self.meta, "every": step})

    def columns(self) -> dict[str, Array]:
        """Flat columns t, q1, q2, …, qdot1, …, z_n in the project's CSV order."""
        cols: dict[str, Array] = {"t": self.t}
        for name in CSV_COLUMNS[1:]:
            arr = getattr(self, name)
            for i in range(self.n):
                cols[f"{name}{i + 1}"] = arr[:, i]
        return cols

    def to_csv(self, path: str | Path) -> Path:
        """Write the columns as CSV with a header row (ntsmc.output: every value reads back bit for bit)."""

        return write_result(self, path, "csv")

    def to_parquet(self, path: str | Path) -> Path:
        """Write the columns as a Parquet file of float64 columns (ntsmc.output)."""

        return write_result(self, path, "parquet")

    def save(self, path: str | Path) -> Path:
        """Write the columns as Parquet if the name ends in .parquet or .pq, else as CSV."""

        return write_result(self, path)

    def to_npz(self, path: str | Path) -> Path:
        """Write every array (and the metadata as JSON) to a compressed NPZ file."""
        import json

        path = Path(path)
        arrays = {name: getattr(self, name) for name in CSV_COLUMNS}
        with atomic_path(path) as tmp:
            np.savez_compressed(tmp, meta=np.array(json.dumps(self.meta, default=str)), **arrays)
        return path

    @classmethod
    def from_npz(cls, path: str | Path) -> "SimulationResult":
        """Read a file written by `to_npz`."""
        import json

        with np.load(path) as f:
            arrays = {name: f[name] for name in CSV_COLUMNS}
            meta = json.loads(str(f["meta"])) if "meta" in f else {}
        return cls(**arrays, meta=meta)

    @classmethod
    def from_csv(cls, path: str | Path) -> "SimulationResult":
        """Read a file written by `to_csv` (or, by its suffix, `to_parquet`)."""

        col = read_columns(path)
        n = sum(1 for h in col if h.startswith("q") and h[1:].isdigit())
        arrays = {name: np.column_stack([col[f"{name}{i + 1}"] for i in range(n)]) for name in CSV_COLUMNS[1:]}
        return cls(t=col["t"], **arrays)


class Diverged(FloatingPointError):
    """The closed loop stopped being finite at time `t`; `result` holds the rows before it (None if unknown)."""

    def __init__(self, message: str, t: float, result: "SimulationResult | None") -> None:
        super().__init__(message)
        self.t = t
        self.result = result


# The arrays of one result (t and seven 2-column arrays) may take at most this much memory. A run
# above it (T = 1e9 s, or Ts = 1e-12 s) is refused before anything is allocated.
MAX_RESULT_BYTES = 4 * 2**30
BYTES_PER_SAMPLE = 8 * (1 + 7 * 2)


def check_run_size(T: float, Ts: float, n_joints: int = 2) -> int:
    """The number of samples round(T/Ts); ValueError naming the figure and the way out above MAX_RESULT_BYTES."""
    samples = T / Ts
    need = (samples + 1) * 8 * (1 + 7 * n_joints)
    if not math.isfinite(need) or need > MAX_RESULT_BYTES:
        raise ValueError(
            f"a run of T = {T:g} s at Ts = {Ts:g} s has {samples:.3g} samples ({need / 2**30:.3g} GiB of "
            f"results), above the {MAX_RESULT_BYTES / 2**30:g} GiB limit: use a larger --Ts or a "
            "shorter --T"
        )
    if round(samples) < 1:  # else the run ends before its first sample and fails later, without the figures
        raise ValueError(
            f"a run of T = {T:g} s at Ts = {Ts:g} s has no sample after t = 0 (round(T/Ts) = 0): give T >= Ts"
        )
    return int(round(samples))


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
