"""The campaign spec: its schema, its strict parser and its hash.

A campaign spec (TOML, see examples/campaign.toml) gives distributions for the
initial state (51), the true arm parameters (47)-(48) against the controller's
nominal ones, friction and disturbance of (49), and the gains of each law; a
sample count, a seed, T, Ts and pass criteria. Every sample is one draw of the
scenario, run with every controller of the spec: one run = one closed loop =
one row.

* Sampling is a pure function of (seed, sample index, variable name): each
  variable has its own stream ``default_rng([seed, index, crc32(name)])``, so
  any row can be drawn again on its own, on any worker or engine, and adding a
  variable to a spec does not change the draws of the others.
* Runs execute in-process (one worker), on a local process pool (default: all
  cores) or on a Dask distributed cluster; the results do not depend on which.
* Every finished run is committed at once to SQLite (WAL) under the key
  (spec hash, sample, controller). The spec hash covers everything that
  changes a row (not `samples`, `name`, `description`), so a killed campaign
  started again reruns only what is missing, and raising `samples` extends it.
* `export` writes CSV and Parquet; `summarize` computes pass rates, worst cases
  (each with a config file and a single `ntsmc` command that re-runs it) and
  distribution plots.

A spec with `model = "servo"` or `"chainN"` is a campaign over that plant instead
(ntsmc.campaign.models: its own scenario variables, its own table in the store; either
engine, the native one by default as for the arm); the arm's spec, hash and rows are
those of the arm-only schema.

Both engines apply (49) switched (`friction`, `disturbance`) and scaled
(`friction_scale`, `disturbance_amplitude`, `disturbance_frequency`), as
ntsmc.plants.ArmPlant defines it; they agree bit for bit.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping, Sequence

import numpy as np

from ntsmc.campaign.dist import BOOL, NONNEG, POSITIVE, Dist, Domain, finite_number, is_number, parse_dist, stream
from ntsmc.campaign.models import model_scenario_spec, parse_model_scenario
from ntsmc.config import read_document
from ntsmc.errors import ConfigError, SpecError
from ntsmc.metrics import RMS_WINDOW_START
from ntsmc.plants import ArmParams
from ntsmc.registry import (
    DEFAULT_ENGINE,
    DISTURBANCE_AMPLITUDE,
    DISTURBANCE_FREQUENCY,
    ENGINES,
    GAINS,
    LAW_NAMES,
    N_JOINTS,
    Q0_PAPER,
    QDOT0_PAPER,
    allows_inf,
    get_law,
    get_model,
    law_gains,
)

SPEC_FORMAT = 1  # bumped when the meaning of a spec (and so of its hash) changes
# bumped when the computation of a row changes, so that stored rows are not mixed with new ones:
# 2 = τ_d computed as A·sin(ωt) in both engines (1: (A/0.2)·(0.2 sin ωt), Python engine only)
ROWS_VERSION = 2
# the same for the rows of a servo or chain campaign (hashed only there, so that an arm spec keeps its hash):
# 2 = a run whose state stops being finite is a row of status "diverged" on both engines (1: on the Python
# engine, status "error" with the chain's "M is not positive definite")
MODEL_ROWS_VERSION = 2
JOINTS = ("q1", "q2")


# --------------------------------------------------------------------------- spec


# scenario variable -> (domain, default); q0_1 … are the spec's q0 = [a, b] entries
SCENARIO_VARS: dict[str, tuple[Domain, Any]] = {
    "q0_1": (Domain(unit="rad"), Q0_PAPER[0]),
    "q0_2": (Domain(unit="rad"), Q0_PAPER[1]),
    "qdot0_1": (Domain(unit="rad/s"), QDOT0_PAPER[0]),
    "qdot0_2": (Domain(unit="rad/s"), QDOT0_PAPER[1]),
    "m1": (Domain(lo=0.0, lo_closed=False, unit="kg"), None),  # None: the nominal value
    "m2": (Domain(lo=0.0, lo_closed=False, unit="kg"), None),
    "l1": (Domain(lo=0.0, lo_closed=False, unit="m"), None),
    "l2": (Domain(lo=0.0, lo_closed=False, unit="m"), None),
    "payload": (Domain(lo=0.0, unit="kg"), 0.0),
    "friction": (BOOL, True),
    "friction_scale": (Domain(lo=0.0), 1.0),
    "disturbance": (BOOL, True),
    "disturbance_amplitude": (Domain(lo=0.0, unit="N·m"), DISTURBANCE_AMPLITUDE),
    "disturbance_frequency": (Domain(lo=0.0, lo_closed=False, unit="rad/s"), DISTURBANCE_FREQUENCY),
}
_SCENARIO_KEYS = (
    "q0",
    "qdot0",
    "plant",
    "nominal",
    "payload",
    "friction",
    "friction_scale",
    "disturbance",
    "disturbance_amplitude",
    "disturbance_frequency",
)
SPEC_ARM_KEYS = ("m1", "m2", "l1", "l2")
_TOP_KEYS = (
    "name",
    "description",
    "model",
    "samples",
    "seed",
    "engine",
    "T",
    "Ts",
    "h",
    "scenario",
    "controller",
    "criteria",
)
_CRITERIA = {
    "error_tol": (POSITIVE, "rad: max |e| (all joints) allowed from error_time on"),
    "error_time": (NONNEG, "s: when error_tol starts to apply"),
    "peak_torque": (POSITIVE, "N·m: max |τ| allowed (all joints, whole run)"),
    "rms_error": (POSITIVE, "rad: max RMS error allowed (worst joint, metrics window)"),
}


@dataclass(frozen=True)
class Controller:
    """One law of a campaign with its (possibly random) gains; a gain is a Dist or one Dist per joint."""

    label: str
    law: str
    gains: dict[str, Dist | tuple[Dist, ...]]

    def draw(self, seed: int, index: int) -> dict[str, float | list[float]]:
        out: dict[str, float | list[float]] = {}
        for key, g in self.gains.items():
            base = f"controller.{self.label}.gains.{key}"
            if isinstance(g, tuple):
                out[key] = [d.draw(stream(seed, index, f"{base}[{j}]")) for j, d in enumerate(g)]
            else:
                out[key] = g.draw(stream(seed, index, base))
        return out


@dataclass(frozen=True)
class Criteria:
    """Pass criteria; each is optional. A diverged or failed run never passes."""

    error_tol: float | None = None
    error_time: float | None = None
    peak_torque: float | None = None
    rms_error: float | None = None


@dataclass(frozen=True)
class Campaign:
    """A validated campaign spec."""

    samples: int
    seed: int
    controllers: tuple[Controller, ...]
    scenario: dict[str, Dist]
    nominal: ArmParams = field(default_factory=ArmParams)
    criteria: Criteria = field(default_factory=Criteria)
    engine: str = DEFAULT_ENGINE
    T: float = 10.0
    Ts: float = 1e-4
    h: float | None = None
    name: str = "campaign"
    description: str = ""
    # a servo or chain campaign: the model (ntsmc.registry.MODELS) and its nominal parameters; "arm": the arm's
    model: str = "arm"
    model_nominal: dict[str, Any] = field(default_factory=dict)

    @property
    def n(self) -> int:
        """The joint count of the campaign's model."""
        return get_model(self.model).n

    # ---- identity

    def to_spec(self, full: bool = True) -> dict[str, Any]:
        """The normalized spec in the TOML schema (defaults filled in); parse_spec(to_spec()) == self.

        full=False leaves out what does not change a row (samples, name, description): the hashed part.
        """
        if self.model != "arm":
            return _model_to_spec(self, full)
        sc: dict[str, Any] = {
            "q0": [self.scenario["q0_1"].to_spec(), self.scenario["q0_2"].to_spec()],
            "qdot0": [self.scenario["qdot0_1"].to_spec(), self.scenario["qdot0_2"].to_spec()],
            "plant": {k: self.scenario[k].to_spec() for k in SPEC_ARM_KEYS},
            "nominal": {k: getattr(self.nominal, k) for k in SPEC_ARM_KEYS},
        }
        for k in _SCENARIO_KEYS[4:]:
            sc[k] = self.scenario[k].to_spec()
        ctrls = []
        for c in self.controllers:
            gains = {k: ([d.to_spec() for d in g] if isinstance(g, tuple) else g.to_spec()) for k, g in c.gains.items()}
            ctrls.append({"name": c.label, "law": c.law, "gains": gains})
        crit = {k: v for k, v in vars(self.criteria).items() if v is not None}
        spec: dict[str, Any] = {
            "format": SPEC_FORMAT,
            "seed": self.seed,
            "engine": self.engine,
            "T": self.T,
            "Ts": self.Ts,
        }
        if self.h is not None:
            spec["h"] = self.h
        spec.update({"scenario": sc, "controller": ctrls, "criteria": crit})
        if full:
            spec = {"name": self.name, "description": self.description, "samples": self.samples, **spec}
        return spec

    @cached_property
    def spec_hash(self) -> str:
        """SHA-256 (hex, 16 digits) of the part of the spec that determines the rows, and of ROWS_VERSION."""
        hashed = {"rows_version": ROWS_VERSION, **self.to_spec(full=False)}
        if self.model != "arm":
            hashed["model_rows_version"] = MODEL_ROWS_VERSION
        canon = json.dumps(hashed, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(canon.encode()).hexdigest()[:16]

    @property
    def n_runs(self) -> int:
        return self.samples * len(self.controllers)

    @property
    def error_time(self) -> float:
        """Start of the window of max_error: the criterion's time, else the metrics window."""
        if self.criteria.error_time is not None:
            return self.criteria.error_time
        return metrics_window(self.T)

    def controller(self, label: str) -> Controller:
        for c in self.controllers:
            if c.label == label:
                return c
        raise ValueError(f"controller must be one of {', '.join(c.label for c in self.controllers)}; got {label!r}")

    # ---- sampling

    def draw_scenario(self, index: int) -> dict[str, Any]:
        """The scenario inputs of sample `index` (a pure function of seed and index)."""
        if not (isinstance(index, (int, np.integer)) and index >= 0):
            raise ValueError(f"sample index must be an integer >= 0, got {index!r}")
        # a constant draws nothing from its stream: its value, without the stream's set-up
        return {
            k: d.value if d.kind == "constant" else d.draw(stream(self.seed, int(index), f"scenario.{k}"))
            for k, d in self.scenario.items()
        }

    def task(self, index: int, label: str, inputs: dict[str, Any] | None = None) -> dict[str, Any]:
        """Everything one run needs, as plain data (it travels to process-pool and Dask workers).

        inputs: draw_scenario(index), when the caller has drawn it already (one draw per sample).
        """
        c = self.controller(label)
        return {
            "spec_hash": self.spec_hash,
            "sample": int(index),
            "controller": c.label,
            "law": c.law,
            "gains": c.draw(self.seed, int(index)),
            "inputs": dict(self.draw_scenario(index) if inputs is None else inputs),
            "nominal": (
                dict(self.model_nominal)
                if self.model != "arm"
                else {k: getattr(self.nominal, k) for k in SPEC_ARM_KEYS}
            ),
            "model": self.model,
            "engine": self.engine,
            "T": self.T,
            "Ts": self.Ts,
            "h": self.h,
            "error_time": self.error_time,
            "criteria": {k: v for k, v in vars(self.criteria).items() if v is not None},
        }

    def tasks(self, skip: Iterable[tuple[int, str]] = ()) -> Iterator[dict[str, Any]]:
        """The runs of the campaign in (sample, controller) order, leaving out the keys in `skip`."""
        done = set(skip)
        for i in range(self.samples):
            todo = [c.label for c in self.controllers if (i, c.label) not in done]
            if todo:
                inputs = self.draw_scenario(i)  # once for all the controllers of the sample
                for label in todo:
                    yield self.task(i, label, inputs)


def metrics_window(T: float) -> float:
    """Start of the RMS/IAE window: the paper's 2 s, or T/2 for a run shorter than 4 s (as `ntsmc simulate`)."""
    return min(RMS_WINDOW_START, T / 2)


def _require_table(path: str, raw: Any) -> dict[str, Any]:
    if not isinstance(raw, dict):
        raise SpecError(f"{path} must be a table, got {raw!r}")
    return raw


def _check_keys(path: str, raw: Mapping[str, Any], allowed: Sequence[str]) -> None:
    unknown = sorted(set(raw) - set(allowed))
    if unknown:
        where = f"in [{path}]" if path else "at the top level"
        raise SpecError(f"unknown key(s) {', '.join(unknown)} {where}; allowed: {', '.join(allowed)}")


def _parse_pair(path: str, raw: Any, names: tuple[str, str], out: dict[str, Dist]) -> None:
    if not (isinstance(raw, list) and len(raw) == 2):
        raise SpecError(
            f"{path} must be a list of two entries (joint 1, joint 2), each a number or a distribution table; got "
            f"{raw!r}"
        )
    for j, (name, item) in enumerate(zip(names, raw)):
        out[name] = parse_dist(f"{path}[{j}]", item, SCENARIO_VARS[name][0])


def _parse_controllers(raw: Any, nominal: ArmParams, engine: str, n: int = N_JOINTS) -> tuple[Controller, ...]:
    if raw is None:
        raise SpecError("the spec needs at least one [[controller]] table with law = one of " + ", ".join(LAW_NAMES))
    if isinstance(raw, dict):
        raw = [raw]
    if not (isinstance(raw, list) and raw):
        raise SpecError("controller must be one or more [[controller]] tables")
    out: list[Controller] = []
    for i, c in enumerate(raw):
        path = f"controller[{i}]"
        c = _require_table(path, c)
        _check_keys(path, c, ("name", "law", "gains"))
        law = c.get("law")
        if law not in LAW_NAMES:
            raise SpecError(f"{path}.law must be one of {', '.join(LAW_NAMES)}; got {law!r}")
        label = c.get("name", law)
        if not (isinstance(label, str) and label.strip()):
            raise SpecError(f"{path}.name must be a non-empty string, got {label!r}")
        if any(o.label == label for o in out):
            raise SpecError(f'{path}: a controller named {label!r} already exists; give each a distinct name = "..."')
        gains_raw = _require_table(f"{path}.gains", c.get("gains", {}))
        _check_keys(f"{path}.gains", gains_raw, get_law(law).gains)
        gains: dict[str, Dist | tuple[Dist, ...]] = {}
        for key, g in gains_raw.items():
            gpath = f"{path}.gains.{key}"
            if GAINS[key].choices and isinstance(g, str):  # discretisation = "implicit": its code, a constant
                try:
                    g = GAINS[key].coerce(g)
                except ValueError as exc:
                    raise SpecError(f"{gpath}: {exc}") from None
            if isinstance(g, list):
                if GAINS[key].shape == "scalar":
                    raise SpecError(
                        f"{gpath} is one value for all joints: a number or a distribution table, not a list; got {g!r}"
                    )
                if len(g) != n:
                    raise SpecError(
                        f"{gpath} must be a number, a distribution table or {'two' if n == 2 else n} of them (one per "
                        f"joint); got {g!r}"
                    )
                gains[key] = tuple(parse_dist(f"{gpath}[{j}]", x, inf=allows_inf(key)) for j, x in enumerate(g))
            else:
                gains[key] = parse_dist(gpath, g, inf=allows_inf(key))
        ctrl = Controller(label, law, gains)
        _check_gains(path, ctrl, n)
        out.append(ctrl)
    return tuple(out)


def _check_gains(path: str, c: Controller, n: int = N_JOINTS) -> None:
    """Every extreme of every gain distribution must be in the registry's range for that gain.

    Each gain alone is moved to each end of its support (the other gains at their
    defaults), then all gains together at their first value; ntsmc.registry gives the
    allowed ranges and the messages, for both engines alike.
    """

    def first(g: Dist | tuple[Dist, ...]) -> Any:
        return [d.support()[0] for d in g] if isinstance(g, tuple) else g.support()[0]

    cases: list[tuple[str, dict[str, Any]]] = []
    for key, g in c.gains.items():
        for j, d in enumerate(g if isinstance(g, tuple) else (g,)):
            where = f"{path}.gains.{key}" + (f"[{j}]" if isinstance(g, tuple) else "")
            # a constant inf (tau_max: no limit) is for the registry to judge below; a range needs both ends
            if d.kind != "constant" and any(is_number(v) and not math.isfinite(v) for v in d.support()):
                raise SpecError(f"{where} ({d.describe()}) is unbounded: a gain distribution needs low and high")
            for v in d.support():
                val: Any = v
                if isinstance(g, tuple):
                    val = first(g)
                    val[j] = v
                what = "is" if d.kind == "constant" else f"({d.describe()}) can be"
                cases.append((f"{where} {what} {v!r}", {key: val}))
    cases.append((f"{path}.gains (all at the first value of their range)", {k: first(g) for k, g in c.gains.items()}))
    for where, gains in cases:
        try:
            law_gains(c.law, gains, n)
        except ValueError as exc:
            raise SpecError(f"{where}: {exc}") from None


def parse_spec(data: Mapping[str, Any]) -> Campaign:
    """Validate a spec (the dict of a TOML file) into a Campaign; SpecError names the offending key."""
    data = dict(data)
    _check_keys("", data, _TOP_KEYS + ("format",))
    if data.get("format", SPEC_FORMAT) != SPEC_FORMAT:
        raise SpecError(f"format must be {SPEC_FORMAT} (the spec schema this ntsmc reads), got {data['format']!r}")
    name = data.get("name", "campaign")
    description = data.get("description", "")
    if not isinstance(name, str) or not isinstance(description, str):
        raise SpecError("name and description must be strings")
    samples = data.get("samples")
    if not (isinstance(samples, int) and not isinstance(samples, bool) and samples >= 1):
        raise SpecError(f"samples must be an integer >= 1, got {samples!r}")
    seed = data.get("seed")
    if not (isinstance(seed, int) and not isinstance(seed, bool) and 0 <= seed < 2**63):
        raise SpecError(f"seed must be an integer in [0, 2^63), got {seed!r}")
    model = data.get("model", "arm")
    if not isinstance(model, str):
        raise SpecError(f"model must be a string (arm, servo, chain3, chain6, chainN), got {model!r}")
    try:
        model = get_model(model).name
    except ValueError as exc:
        raise SpecError(str(exc)) from None
    engine = data.get("engine", DEFAULT_ENGINE)
    if engine not in ENGINES:
        raise SpecError(f"engine must be one of {', '.join(ENGINES)}; got {engine!r}")
    T = finite_number("T", data.get("T", 10.0), "a finite number > 0 (s)")
    Ts = finite_number("Ts", data.get("Ts", 1e-4), "a finite number > 0 (s)")
    if T <= 0:
        raise SpecError(f"T must be > 0 s, got {T!r}")
    if Ts <= 0 or Ts > T / 2:
        raise SpecError(f"Ts must be in (0, T/2] = (0, {T / 2:g}] s, got {Ts!r}")
    h = data.get("h")
    if h is not None:
        h = finite_number("h", h, "a finite number in (0, Ts] (s)")
        if not 0 < h <= Ts:
            raise SpecError(f"h (plant RK4 step) must be in (0, Ts] = (0, {Ts:g}] s, got {h!r}")

    sc_raw = _require_table("scenario", data.get("scenario", {}))
    if model != "arm":
        scenario, model_nominal = parse_model_scenario(model, sc_raw)
    else:
        scenario, nominal = _parse_arm_scenario(sc_raw)
        model_nominal = {}
    crit = parse_criteria(data, T)
    controllers = _parse_controllers(
        data.get("controller"), nominal if model == "arm" else ArmParams(), engine, get_model(model).n
    )
    return Campaign(
        samples=samples,
        seed=seed,
        controllers=controllers,
        scenario=scenario,
        nominal=nominal if model == "arm" else ArmParams(),
        criteria=Criteria(**crit),
        engine=engine,
        T=T,
        Ts=Ts,
        h=h,
        name=name,
        description=description,
        model=model,
        model_nominal=model_nominal,
    )


def _parse_arm_scenario(sc_raw: Mapping[str, Any]) -> tuple[dict[str, Dist], ArmParams]:
    """The arm's [scenario] table: the drawn variables (SCENARIO_VARS) and the nominal arm."""
    _check_keys("scenario", sc_raw, _SCENARIO_KEYS)
    nom_raw = _require_table("scenario.nominal", sc_raw.get("nominal", {}))
    _check_keys("scenario.nominal", nom_raw, SPEC_ARM_KEYS)
    nom = {
        k: finite_number(f"scenario.nominal.{k}", v, "a finite number > 0 (constant: the controller's model)")
        for k, v in nom_raw.items()
    }
    try:
        nominal = ArmParams(**nom)
    except ValueError as exc:
        raise SpecError(f"scenario.nominal: {exc}") from None
    scenario: dict[str, Dist] = {}
    _parse_pair("scenario.q0", sc_raw.get("q0", list(Q0_PAPER)), ("q0_1", "q0_2"), scenario)
    _parse_pair("scenario.qdot0", sc_raw.get("qdot0", list(QDOT0_PAPER)), ("qdot0_1", "qdot0_2"), scenario)
    plant_raw = _require_table("scenario.plant", sc_raw.get("plant", {}))
    _check_keys("scenario.plant", plant_raw, SPEC_ARM_KEYS)
    for k in SPEC_ARM_KEYS:
        scenario[k] = parse_dist(f"scenario.plant.{k}", plant_raw.get(k, getattr(nominal, k)), SCENARIO_VARS[k][0])
    for k in _SCENARIO_KEYS[4:]:
        dom, default = SCENARIO_VARS[k]
        scenario[k] = parse_dist(f"scenario.{k}", sc_raw.get(k, default), dom)
    return scenario, nominal


def parse_criteria(data: Mapping[str, Any], T: float) -> dict[str, float]:
    """The [criteria] table of `data` (a campaign's, or a tuning spec's), validated for a horizon of T s."""
    crit_raw = _require_table("criteria", data.get("criteria", {}))
    _check_keys("criteria", crit_raw, tuple(_CRITERIA))
    crit: dict[str, float] = {}
    for k, v in crit_raw.items():
        dom, meaning = _CRITERIA[k]
        x = finite_number(f"criteria.{k}", v)
        if not dom.contains(x):
            raise SpecError(f"criteria.{k} must be in {dom.describe()} ({meaning}), got {v!r}")
        crit[k] = x
    if ("error_tol" in crit) != ("error_time" in crit):
        raise SpecError("criteria.error_tol and criteria.error_time go together: give both or neither")
    if crit.get("error_time", 0.0) >= T:
        raise SpecError(f"criteria.error_time must be < T = {T:g} s, got {crit['error_time']!r}")
    return crit


def load_spec(path: str | Path) -> Campaign:
    """Read and validate a campaign spec file (TOML), through the one file reader (ntsmc.config)."""

    try:
        data = read_document(path, kinds=(".toml",))
    except ConfigError as exc:
        raise SpecError(str(exc)) from None
    return parse_spec(data)


def _model_to_spec(c: Campaign, full: bool) -> dict[str, Any]:
    """to_spec of a servo or chain campaign (its own [scenario] schema, `model` in the spec and so in the hash)."""

    ctrls = []
    for ctl in c.controllers:
        gains = {k: ([d.to_spec() for d in g] if isinstance(g, tuple) else g.to_spec()) for k, g in ctl.gains.items()}
        ctrls.append({"name": ctl.label, "law": ctl.law, "gains": gains})
    spec: dict[str, Any] = {
        "format": SPEC_FORMAT,
        "model": c.model,
        "seed": c.seed,
        "engine": c.engine,
        "T": c.T,
        "Ts": c.Ts,
    }
    if c.h is not None:
        spec["h"] = c.h
    crit = {k: v for k, v in vars(c.criteria).items() if v is not None}
    spec.update({"scenario": model_scenario_spec(c), "controller": ctrls, "criteria": crit})
    if full:
        spec = {"name": c.name, "description": c.description, "samples": c.samples, **spec}
    return spec
