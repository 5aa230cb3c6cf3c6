"""A user's own plant in a tuning spec: ``model = {python = "my_plant.py:MyPlant"}``, run on the Python engine.

The class is the user's plant seen as ntsmc sees every plant (ntsmc.plants.base), and as a controller with
use_external_model sees a plant FMU:

* ``MyPlant(**params)``: keyword parameters, each with a default (the nominal plant); the robustness set
  draws them by name (``[robustness.plant]``);
* ``n``: the number of joints;
* ``nominal(q, qdot) -> (M0, h0)``: the controller's model at the plant's state, M₀ q̈ + h₀ = τ (what a plant
  FMU outputs as M0, h0): the law's f = −M₀⁻¹h₀, b⁻¹ = M₀ of (1), fed from the plant at each sample, as
  ntsmc.plants.external.ExternalModel is;
* ``accel(t, q, qdot, tau) -> qddot``: the true plant (d of (1) included), integrated by the oracle's RK4;
* optional class attributes ``q0``, ``qdot0`` (default zeros) and ``reference`` (the keyword arguments of
  ntsmc.references.SineReference: offset, amplitude, omega, phase), which ``[robustness]`` may override.

Each run is ntsmc.simulate's sampled-data loop (the oracle), its metrics ntsmc.metrics.vectorised_metrics and
its verdict the campaign's criteria (ntsmc.campaign.runs.verdicts), as a campaign row. The rows are stored in the
tuning's database, keyed by a hash of everything a run depends on (the plant file's bytes included), so an
interrupted tuning started again finds them.

The certificate conditions that need a registry model's reference and nominal model (torque-limit, z-box,
torque-run) are not computed for a user's plant: a spec that requires them, or sets a torque limit, is refused.
"""

from __future__ import annotations

import hashlib
import importlib.util
import inspect
import json
import math
import multiprocessing as mp
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ntsmc.campaign.dist import Dist, parse_dist, stream
from ntsmc.campaign.executors import default_workers, stop_pool
from ntsmc.campaign.runs import verdicts
from ntsmc.campaign.spec import metrics_window
from ntsmc.campaign.store import Store
from ntsmc.errors import Diverged, SpecError
from ntsmc.laws import make_law
from ntsmc.metrics import vectorised_metrics
from ntsmc.plants.base import Matrix, NominalModel, Vector
from ntsmc.references import SineReference
from ntsmc.registry import get_law, law_gains
from ntsmc.result import SimulationResult
from ntsmc.simulate import simulate

# conditions of ntsmc.gains that use a registry model's default reference and nominal model
MODEL_CONDITIONS = ("torque-limit", "z-box", "torque-run")
ROBUSTNESS_KEYS = ("q0", "qdot0", "plant", "reference")
REFERENCE_KEYS = ("offset", "amplitude", "omega", "phase")
_TABLE = "user_plant_runs"


@dataclass(frozen=True)
class UserPlant:
    """A user's plant class, located and checked: where it is, its joints, parameters and defaults."""

    text: str  # as the spec gives it: "my_plant.py:MyPlant"
    path: Path  # the file, resolved
    cls: str
    digest: str  # SHA-256 of the file's bytes: a run of an edited plant is another run
    n: int
    params: dict[str, float]  # constructor keywords and their defaults
    q0: tuple[float, ...]
    qdot0: tuple[float, ...]
    reference: dict[str, Any]

    @property
    def name(self) -> str:
        """The model's name in messages and outputs."""
        return f"{self.cls} ({self.path.name})"


def _load_module(path: Path, digest: str) -> Any:
    """The user's module, imported from its file (ValueError with the import's error on one line)."""
    name = f"ntsmc_user_plant_{digest[:16]}"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ValueError(f"model.python: {path} is not a Python module")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except Exception as exc:  # the user's code: any error it raises is reported, never a traceback
        del sys.modules[name]
        first = str(exc).splitlines()[0] if str(exc) else ""
        raise ValueError(f"model.python: importing {path} failed: {type(exc).__name__}: {first}") from None
    return module


@lru_cache(maxsize=8)
def plant_class(path: str, cls: str, digest: str) -> Any:
    """The class `cls` of the file at `path` (cached per process: the pool's workers load it once)."""
    module = _load_module(Path(path), digest)
    c = getattr(module, cls, None)
    if c is None:
        raise ValueError(f"model.python: {path} has no class {cls}")
    if not inspect.isclass(c):
        raise ValueError(f"model.python: {cls} in {path} is a {type(c).__name__}, not a class")
    return c


def _vector(where: str, v: Any, n: int) -> tuple[float, ...]:
    arr = np.atleast_1d(np.asarray(v, dtype=float))
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{where} must be {n} finite numbers, got {v!r}")
    return tuple(float(x) for x in arr)


def load_plant(raw: Mapping[str, Any], base: Path | None) -> UserPlant:
    """The user's plant of ``model = {python = "file.py:Class"}``, the file relative to the spec's folder.

    ValueError (one line) for a bad path, a module that does not import, a missing class, a constructor
    keyword without a default or a default that is not a number, or a default plant without n, nominal or
    accel, or whose nominal or accel do not give the shapes they must at the initial state.
    """
    if set(raw) != {"python"} or not isinstance(raw["python"], str):
        raise ValueError(
            f'model must be arm, servo, chainN or a table {{python = "my_plant.py:MyPlant"}}, got {dict(raw)!r}'
        )
    text = raw["python"]
    file, sep, cls = text.rpartition(":")
    if not (sep and file and cls.isidentifier()):
        raise ValueError(f'model.python must be "file.py:ClassName", got {text!r}')
    path = Path(file).expanduser()
    if not path.is_absolute() and base is not None:
        path = base / path
    path = path.resolve()
    if not path.is_file():
        raise ValueError(f"model.python: no such file {path}")
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    c = plant_class(str(path), cls, digest)
    params: dict[str, float] = {}
    for name, p in inspect.signature(c).parameters.items():
        if p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
            continue
        if p.default is p.empty or isinstance(p.default, bool) or not isinstance(p.default, (int, float)):
            raise ValueError(
                f"model.python: {cls}({name}=…) needs a number as its default (the nominal plant the robustness "
                f"set draws around), got {'none' if p.default is p.empty else repr(p.default)}"
            )
        params[name] = float(p.default)
    try:
        plant = c(**params)
    except Exception as exc:  # the user's code
        raise ValueError(f"model.python: {cls}() with its defaults failed: {type(exc).__name__}: {exc}") from None
    missing = [a for a in ("n", "nominal", "accel") if not hasattr(plant, a)]
    if missing:
        raise ValueError(
            f"model.python: {cls} lacks {', '.join(missing)}; a plant has n, nominal(q, qdot) -> (M0, h0) and "
            "accel(t, q, qdot, tau) -> qddot"
        )
    n = plant.n
    if not (isinstance(n, int) and not isinstance(n, bool) and n >= 1):
        raise ValueError(f"model.python: {cls}.n must be an integer >= 1 (the joints), got {n!r}")
    q0 = _vector(f"model.python: {cls}.q0", getattr(c, "q0", np.zeros(n)), n)
    qdot0 = _vector(f"model.python: {cls}.qdot0", getattr(c, "qdot0", np.zeros(n)), n)
    reference = dict(getattr(c, "reference", {}))
    _check_shapes(plant, cls, n, np.array(q0), np.array(qdot0))
    return UserPlant(text, path, cls, digest, n, params, q0, qdot0, reference)


def _check_shapes(plant: Any, cls: str, n: int, q: Vector, qd: Vector) -> None:
    """nominal gives an n×n M₀ and an n-vector h₀, accel an n-vector, finite, at the initial state."""
    try:
        M0, h0 = plant.nominal(q, qd)
        a = plant.accel(0.0, q, qd, np.zeros(n))
    except Exception as exc:  # the user's code
        raise ValueError(
            f"model.python: {cls}'s nominal or accel failed at the initial state: {type(exc).__name__}: {exc}"
        ) from None
    for what, v, shape in (("nominal's M0", M0, (n, n)), ("nominal's h0", h0, (n,)), ("accel", a, (n,))):
        arr = np.asarray(v, dtype=float)
        if arr.shape != shape or not np.all(np.isfinite(arr)):
            raise ValueError(
                f"model.python: {cls}.{what} must be {' × '.join(map(str, shape))} finite numbers, got shape "
                f"{arr.shape}"
            )


@dataclass(frozen=True)
class UserRobustness:
    """The robustness set of a user's plant: the drawn initial states and parameters, the constant reference."""

    variables: dict[str, Dist]  # q0_1 … q0_n, qdot0_1 …, then the plant's parameters by name
    reference: dict[str, Any]

    def draw(self, seed: int, index: int) -> dict[str, Any]:
        """The inputs of sample `index`: each variable from its own stream (ntsmc.campaign.dist.stream)."""
        return {k: d.draw(stream(seed, index, f"scenario.{k}")) for k, d in self.variables.items()}

    def to_spec(self, n: int) -> dict[str, Any]:
        v = self.variables
        return {
            "q0": [v[f"q0_{j + 1}"].to_spec() for j in range(n)],
            "qdot0": [v[f"qdot0_{j + 1}"].to_spec() for j in range(n)],
            "plant": {k: d.to_spec() for k, d in v.items() if not k.startswith(("q0_", "qdot0_"))},
            "reference": dict(self.reference),
        }


def parse_robustness(plant: UserPlant, raw: Mapping[str, Any]) -> UserRobustness:
    """The [robustness] table (without samples) of a user's plant; SpecError naming the offending key."""
    unknown = sorted(set(raw) - set(ROBUSTNESS_KEYS))
    if unknown:
        raise SpecError(
            f"unknown key(s) {', '.join(unknown)} in [robustness] of a user's plant; allowed: "
            f"samples, {', '.join(ROBUSTNESS_KEYS)}"
        )
    variables: dict[str, Dist] = {}
    for base, default in (("q0", plant.q0), ("qdot0", plant.qdot0)):
        items = raw.get(base, list(default))
        if not (isinstance(items, list) and len(items) == plant.n):
            raise SpecError(f"robustness.{base} must be a list of {plant.n} entries (one per joint), got {items!r}")
        for j, item in enumerate(items):
            variables[f"{base}_{j + 1}"] = parse_dist(f"robustness.{base}[{j}]", item)
    table = raw.get("plant", {})
    if not isinstance(table, dict):
        raise SpecError(f"[robustness.plant] must be a table, got {table!r}")
    bad = sorted(set(table) - set(plant.params))
    if bad:
        raise SpecError(
            f"unknown key(s) {', '.join(bad)} in [robustness.plant]; {plant.cls}'s parameters: "
            f"{', '.join(plant.params) or '(none)'}"
        )
    for key, default in plant.params.items():
        variables[key] = parse_dist(f"robustness.plant.{key}", table.get(key, default))
    ref = {**plant.reference, **_table("robustness.reference", raw.get("reference", {}))}
    bad = sorted(set(ref) - set(REFERENCE_KEYS))
    if bad:
        raise SpecError(f"unknown key(s) {', '.join(bad)} in the reference; allowed: {', '.join(REFERENCE_KEYS)}")
    if "offset" not in ref:
        raise SpecError(
            f"[robustness.reference] needs offset (and amplitude, omega, phase: a sine per joint), or {plant.cls} "
            "a class attribute reference = {...}"
        )
    try:
        r = SineReference(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in ref.items()})
    except (TypeError, ValueError) as exc:
        raise SpecError(f"robustness.reference: {exc}") from None
    if r.n != plant.n:
        raise SpecError(f"robustness.reference has {r.n} joints; {plant.cls} has {plant.n}")
    clean = {"offset": list(r.offset), "amplitude": list(r.amplitude), "omega": float(r.omega), "phase": list(r.phase)}
    return UserRobustness(variables, clean)


def _table(where: str, v: Any) -> dict[str, Any]:
    if not isinstance(v, dict):
        raise SpecError(f"[{where}] must be a table, got {v!r}")
    return dict(v)


def check_conditions(require: tuple[str, ...], fixed: Mapping[str, Any]) -> None:
    """Refuse what the certificate cannot compute for a user's plant (SpecError, one line)."""
    for cid in require:
        if cid in MODEL_CONDITIONS:
            raise SpecError(
                f"certificate.require: {cid} is computed from a registry model's reference and nominal model "
                "(arm, servo, chainN); for a user's plant it is not, so it cannot be required"
            )
    tm = fixed.get("tau_max")
    if tm is not None and np.any(np.isfinite(np.asarray(tm, dtype=float))):
        raise SpecError(
            "gains.tau_max: a torque limit needs the torque-limit and z-box conditions, which are computed from a "
            "registry model's reference and nominal model; for a user's plant they are not, so tau_max stays inf"
        )


# ------------------------------------------------------------------------------------------ one run
class PlantModel(NominalModel):
    """The law's nominal model: M₀, h₀ from the user's plant at the sampled state (use_external_model's feed)."""

    def __init__(self, plant: Any) -> None:
        self.plant = plant
        self.n = plant.n

    def nominal(self, q: Vector, qdot: Vector) -> tuple[Matrix, Vector]:
        """(M₀, h₀) of the user's plant at (q, q̇), as floats of the shapes (n×n, n)."""
        M0, h0 = self.plant.nominal(q, qdot)
        return np.asarray(M0, dtype=float).reshape(self.n, self.n), np.asarray(h0, dtype=float).reshape(self.n)


class _Accel:
    """The user's accel as ntsmc.plants.base.Plant: q̈ as an n-vector of floats."""

    def __init__(self, plant: Any) -> None:
        self.plant = plant
        self.n = plant.n

    def accel(self, t: float, q: Vector, qdot: Vector, tau: Vector) -> Vector:
        return np.asarray(self.plant.accel(t, q, qdot, tau), dtype=float).reshape(self.n)


def simulate_task(task: Mapping[str, Any]) -> SimulationResult:
    """The closed loop of one task: the law on the user's plant of the drawn parameters (ntsmc.simulate)."""
    c = plant_class(task["path"], task["cls"], task["digest"])
    x = task["inputs"]
    n = task["n"]
    plant = c(**{k: x[k] for k in task["params"]})
    law = make_law(task["law"], PlantModel(plant), **task["gains"])
    return simulate(
        law,
        _Accel(plant),
        SineReference(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in task["reference"].items()}),
        [x[f"q0_{j + 1}"] for j in range(n)],
        [x[f"qdot0_{j + 1}"] for j in range(n)],
        T=task["T"],
        Ts=task["Ts"],
        h=task["h"],
    )


def execute(task: Mapping[str, Any]) -> dict[str, Any]:
    """One run of a user's plant: the row (inputs, metrics, verdicts, status) as a campaign row's columns."""
    t0 = time.perf_counter()
    status, message = "ok", ""
    metrics: dict[str, Any] = {}
    try:
        with np.errstate(all="ignore"):  # a diverging run overflows on its way to NaN; it is detected and stored
            res = simulate_task(task)
        m = vectorised_metrics(
            res, window_start=metrics_window(task["T"]), error_time=task["error_time"] - 1e-9 * task["Ts"]
        )
        joints = list(m.joints)
        metrics = {f"{k}_{j}": v for j in joints for k, v in m.joints[j].items()}
        metrics["max_error"] = m.max_error_after
        metrics["final_error"] = m.final_error
        metrics["rms_error"] = max(m.joints[j]["rms_error"] for j in joints)  # type: ignore[type-var]
        metrics["peak_torque"] = max(m.joints[j]["peak_torque"] for j in joints)  # type: ignore[type-var]
    except (Diverged, FloatingPointError) as exc:
        status, message = "diverged", str(exc).splitlines()[0]
    except Exception as exc:  # the user's plant raised: a failed run, recorded with its reason
        status, message = "error", f"{type(exc).__name__}: {exc}"
    summary = ("max_error", "final_error", "rms_error", "peak_torque")
    return {
        "controller": task["controller"],
        "sample": task["sample"],
        "joint_metrics": {k: v for k, v in metrics.items() if k not in summary},
        **{k: metrics.get(k) for k in summary},
        **verdicts(metrics, status, task["criteria"]),
        "status": status,
        "message": message,
        "runtime_s": time.perf_counter() - t0,
    }


def nominal_task(plant: UserPlant, robustness: UserRobustness, law: str, gains: Mapping[str, Any], **run: Any) -> Any:
    """The task of the plant with its constructor's defaults and the class's initial state (the response figure).

    `run`: T, Ts, h.
    """
    inputs: dict[str, Any] = dict(plant.params)
    inputs.update({f"q0_{j + 1}": v for j, v in enumerate(plant.q0)})
    inputs.update({f"qdot0_{j + 1}": v for j, v in enumerate(plant.qdot0)})
    return _task(plant, robustness, law, gains, inputs, **run)


def _task(
    plant: UserPlant,
    robustness: UserRobustness,
    law: str,
    gains: Mapping[str, Any],
    inputs: Mapping[str, Any],
    **more: Any,
) -> dict[str, Any]:
    """One run of the plant: which plant (its file's digest included), the law and its gains, the drawn inputs
    and the reference, then `more` (the run's times, and for a robustness run its criteria and place)."""
    return {
        "path": str(plant.path),
        "cls": plant.cls,
        "digest": plant.digest,
        "n": plant.n,
        "params": list(plant.params),
        "law": law,
        "gains": _shaped(law, gains, plant.n),
        "inputs": inputs,
        "reference": robustness.reference,
        **more,
    }


def _key(task: Mapping[str, Any]) -> str:
    """The identity of a run: everything it depends on, the plant file's bytes included (not its label)."""
    body = {k: v for k, v in task.items() if k not in ("controller", "sample")}
    return hashlib.sha256(json.dumps(body, sort_keys=True, default=str).encode()).hexdigest()


def _execute_chunk(tasks: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [execute(t) for t in tasks]


def run_all(tasks: list[dict[str, Any]], db: Path, workers: int | None) -> tuple[list[dict[str, Any]], int]:
    """The rows of `tasks` (in order): those stored in `db`, the others run (a local pool) and stored.

    Returns (rows, how many were run).
    """
    with Store(db) as store:  # a campaign database (refuses a file that is something else)
        conn = store.conn
        conn.execute(f"CREATE TABLE IF NOT EXISTS {_TABLE} (key TEXT PRIMARY KEY, row TEXT NOT NULL)")
        conn.commit()
        keys = [_key(t) for t in tasks]
        found: dict[str, dict[str, Any]] = {}
        for k in dict.fromkeys(keys):
            got = conn.execute(f"SELECT row FROM {_TABLE} WHERE key = ?", (k,)).fetchone()
            if got is not None:
                found[k] = json.loads(got[0])
        todo = [(k, t) for k, t in zip(keys, tasks) if k not in found]
        todo = list({k: t for k, t in todo}.items())
        w = max(1, min(workers or default_workers(), len(todo)))
        for (k, _), row in zip(todo, _rows([t for _, t in todo], w)):
            found[k] = row
            conn.execute(f"INSERT OR REPLACE INTO {_TABLE} (key, row) VALUES (?, ?)", (k, json.dumps(row)))
            conn.commit()  # each run on its own: a killed tuning loses only the runs still executing
    out = []
    for k, t in zip(keys, tasks):
        out.append({**found[k], "controller": t["controller"], "sample": t["sample"]})
    return out, len(todo)


def _rows(tasks: list[dict[str, Any]], workers: int) -> Any:
    """The rows of tasks in order: in this process for one worker, else a pool (fork on Linux, as the campaign's)."""
    if workers <= 1 or len(tasks) <= 1:
        yield from (execute(t) for t in tasks)
        return
    method = "fork" if sys.platform.startswith("linux") else "spawn"
    chunk = max(1, math.ceil(len(tasks) / (4 * workers)))
    chunks = [tasks[i : i + chunk] for i in range(0, len(tasks), chunk)]
    ex = ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context(method))
    try:
        for rows in ex.map(_execute_chunk, chunks):
            yield from rows
    except BaseException:
        stop_pool(ex)  # interrupted: the workers are terminated, not waited for (ntsmc.campaign.executors)
        raise
    ex.shutdown(wait=True)


def tasks_for(
    plant: UserPlant,
    robustness: UserRobustness,
    *,
    law: str,
    controllers: Mapping[str, Mapping[str, Any]],
    samples: int,
    seed: int,
    T: float,
    Ts: float,
    h: float | None,
    criteria: Mapping[str, float],
) -> list[dict[str, Any]]:
    """One task per (sample, controller): the drawn inputs of the sample, the controller's gains."""
    error_time = float(criteria.get("error_time", metrics_window(T)))
    crit = {k: v for k, v in criteria.items() if k != "error_time"}
    out = []
    for i in range(samples):
        inputs = robustness.draw(seed, i)
        for label, gains in controllers.items():
            out.append(
                _task(
                    plant,
                    robustness,
                    law,
                    gains,
                    inputs,
                    T=T,
                    Ts=Ts,
                    h=h,
                    error_time=error_time,
                    criteria=crit,
                    controller=label,
                    sample=i,
                )
            )
    return out


def _shaped(law: str, gains: Mapping[str, Any], n: int) -> dict[str, Any]:
    """The gains validated by the registry for n joints, as JSON values (lists for per-joint ones)."""
    g = law_gains(get_law(law), gains, n)
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in g.items()}


__all__ = [
    "MODEL_CONDITIONS",
    "PlantModel",
    "UserPlant",
    "UserRobustness",
    "check_conditions",
    "execute",
    "load_plant",
    "parse_robustness",
    "run_all",
    "tasks_for",
]
