"""Robustness campaigns: Monte Carlo over initial states, model mismatch, disturbances and gains.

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

Both engines apply (49) switched (`friction`, `disturbance`) and scaled
(`friction_scale`, `disturbance_amplitude`, `disturbance_frequency`), as
ntsmc.models.ArmPlant defines it; they agree bit for bit.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import socket
import sqlite3
import sys
import time
import tomllib
import zlib
from dataclasses import dataclass, field
from functools import cached_property
from datetime import datetime, timezone
from itertools import islice
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Mapping, Sequence

import numpy as np

from ntsmc.laws import LAW_NAMES
from ntsmc.metrics import METRIC_NAMES, RMS_WINDOW_START
from ntsmc.models import DISTURBANCE_AMPLITUDE, DISTURBANCE_FREQUENCY, ArmParams

SPEC_FORMAT = 1  # bumped when the meaning of a spec (and so of its hash) changes
# bumped when the computation of a row changes, so that stored rows are not mixed with new ones:
# 2 = τ_d computed as A·sin(ωt) in both engines (1: (A/0.2)·(0.2 sin ωt), Python engine only)
ROWS_VERSION = 2
ENGINES = ("native", "python")
DIST_KINDS = ("constant", "uniform", "normal", "loguniform", "choice")
# A truncated normal whose bounds hold less probability than this is almost surely a typo in the spec.
MIN_NORMAL_MASS = 1e-9
JOINTS = ("q1", "q2")


class SpecError(ValueError):
    """A campaign spec that cannot be run; the message names the key and what is allowed."""


# --------------------------------------------------------------------------- distributions


@dataclass(frozen=True)
class Dist:
    """One scalar distribution of a spec.

    kind: constant (value), uniform (low, high), loguniform (0 < low < high),
    normal (mean, std, optional low/high: truncated by inverse-CDF sampling,
    so one uniform number per draw), choice (values, optional weights).
    """

    kind: str
    value: Any = None
    low: float = -math.inf
    high: float = math.inf
    mean: float = 0.0
    std: float = 1.0
    values: tuple[Any, ...] = ()
    weights: tuple[float, ...] = ()

    @property
    def varies(self) -> bool:
        return self.kind != "constant" and not (self.kind == "choice" and len(set(self.values)) == 1)

    def support(self) -> list[Any]:
        """The values a draw can reach at the extremes (infinite ends included)."""
        if self.kind == "constant":
            return [self.value]
        if self.kind == "choice":
            return list(self.values)
        return [self.low, self.high]

    def draw(self, rng: np.random.Generator) -> Any:
        if self.kind == "constant":
            return self.value
        if self.kind == "uniform":
            return float(rng.uniform(self.low, self.high))
        if self.kind == "loguniform":
            return float(math.exp(rng.uniform(math.log(self.low), math.log(self.high))))
        if self.kind == "normal":
            from scipy.special import ndtri

            a, b = _normal_cdf_bounds(self)
            x = self.mean + self.std * float(ndtri(rng.uniform(a, b)))
            return float(min(max(x, self.low), self.high))  # rounding of ndtri at the bounds
        p = np.asarray(self.weights, dtype=float) if self.weights else None
        return self.values[int(rng.choice(len(self.values), p=None if p is None else p / p.sum()))]

    def to_spec(self) -> Any:
        """The spec (TOML) form: a bare value for a constant, else a table."""
        if self.kind == "constant":
            return self.value
        if self.kind in ("uniform", "loguniform"):
            return {"dist": self.kind, "low": self.low, "high": self.high}
        if self.kind == "normal":
            out: dict[str, Any] = {"dist": "normal", "mean": self.mean, "std": self.std}
            if math.isfinite(self.low):
                out["low"] = self.low
            if math.isfinite(self.high):
                out["high"] = self.high
            return out
        out = {"dist": "choice", "values": list(self.values)}
        if self.weights:
            out["weights"] = list(self.weights)
        return out

    def describe(self) -> str:
        spec = self.to_spec()
        if not isinstance(spec, dict):
            return f"constant {spec!r}"
        return spec["dist"] + " " + " ".join(f"{k}={v!r}" for k, v in spec.items() if k != "dist")


def _normal_cdf_bounds(d: Dist) -> tuple[float, float]:
    from scipy.special import ndtr

    return float(ndtr((d.low - d.mean) / d.std)), float(ndtr((d.high - d.mean) / d.std))


def _is_number(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _finite_number(path: str, v: object, what: str = "a finite number") -> float:
    if not (_is_number(v) and math.isfinite(float(v))):  # type: ignore[arg-type]
        raise SpecError(f"{path} must be {what}, got {v!r}")
    return float(v)  # type: ignore[arg-type]


@dataclass(frozen=True)
class Domain:
    """What a variable may take: a real interval or the booleans."""

    kind: str = "real"  # real | bool
    lo: float = -math.inf
    hi: float = math.inf
    lo_closed: bool = True
    hi_closed: bool = True
    unit: str = ""

    def contains(self, v: Any) -> bool:
        if self.kind == "bool":
            return isinstance(v, bool)
        if not _is_number(v) or math.isnan(v):
            return False
        above = v >= self.lo if self.lo_closed else v > self.lo
        below = v <= self.hi if self.hi_closed else v < self.hi
        # an infinite end of a distribution is fine where the domain is unbounded on that side
        return above and below and (math.isfinite(v) or (v < 0 and self.lo == -math.inf) or (v > 0 and self.hi == math.inf))

    def describe(self) -> str:
        if self.kind == "bool":
            return "true or false"
        lb = "[" if self.lo_closed and math.isfinite(self.lo) else "("
        rb = "]" if self.hi_closed and math.isfinite(self.hi) else ")"
        unit = f" {self.unit}" if self.unit else ""
        return f"{lb}{self.lo:g}, {self.hi:g}{rb}{unit}"


REAL = Domain()
POSITIVE = Domain(lo=0.0, lo_closed=False)
NONNEG = Domain(lo=0.0)
BOOL = Domain(kind="bool")


def parse_dist(path: str, raw: Any, domain: Domain = REAL) -> Dist:
    """A Dist from its spec form (a bare value or a table with `dist`), checked against `domain`.

    Raises SpecError naming `path` and what is allowed.
    """
    if isinstance(raw, dict):
        d = _parse_dist_table(path, raw, domain)
    elif domain.kind == "bool":
        if not isinstance(raw, bool):
            raise SpecError(f"{path} must be true, false or a choice table, got {raw!r}")
        d = Dist("constant", value=raw)
    else:
        d = Dist("constant", value=_finite_number(path, raw, "a finite number or a distribution table"))
    for v in d.support():
        if not domain.contains(v):
            reach = "is" if d.kind == "constant" else f"({d.describe()}) can take"
            hint = " (bound it with low/high)" if d.kind == "normal" and not math.isfinite(v) else ""
            raise SpecError(f"{path} {reach} {v!r}, outside the allowed {domain.describe()}{hint}")
    return d


_DIST_KEYS = {
    "constant": ({"value"}, set()),
    "uniform": ({"low", "high"}, set()),
    "loguniform": ({"low", "high"}, set()),
    "normal": ({"mean", "std"}, {"low", "high"}),
    "choice": ({"values"}, {"weights"}),
}


def _parse_dist_table(path: str, raw: dict[str, Any], domain: Domain) -> Dist:
    kind = raw.get("dist")
    if kind not in DIST_KINDS:
        raise SpecError(f"{path}.dist must be one of {', '.join(DIST_KINDS)}; got {kind!r}")
    if domain.kind == "bool" and kind not in ("constant", "choice"):
        raise SpecError(f"{path} is true/false: its dist must be constant or choice, got {kind!r}")
    required, optional = _DIST_KEYS[kind]
    keys = set(raw) - {"dist"}
    missing, unknown = required - keys, keys - required - optional
    if missing:
        raise SpecError(f"{path}: dist = {kind!r} needs {', '.join(sorted(missing))}")
    if unknown:
        allowed = ", ".join(sorted(required | optional))
        raise SpecError(f"{path}: dist = {kind!r} takes no {', '.join(sorted(unknown))}; it takes {allowed}")
    if kind == "constant":
        v = raw["value"]
        if domain.kind == "bool":
            if not isinstance(v, bool):
                raise SpecError(f"{path}.value must be true or false, got {v!r}")
            return Dist("constant", value=v)
        return Dist("constant", value=_finite_number(f"{path}.value", v))
    if kind == "choice":
        vals = raw["values"]
        if not (isinstance(vals, list) and vals):
            raise SpecError(f"{path}.values must be a non-empty list, got {vals!r}")
        if domain.kind == "bool":
            if not all(isinstance(v, bool) for v in vals):
                raise SpecError(f"{path}.values must be true/false values, got {vals!r}")
            values: tuple[Any, ...] = tuple(vals)
        else:
            values = tuple(_finite_number(f"{path}.values[{i}]", v) for i, v in enumerate(vals))
        weights: tuple[float, ...] = ()
        if "weights" in raw:
            w = raw["weights"]
            if not (isinstance(w, list) and len(w) == len(values)):
                raise SpecError(f"{path}.weights must be a list of {len(values)} numbers (one per value), got {w!r}")
            weights = tuple(_finite_number(f"{path}.weights[{i}]", x, "a finite number >= 0") for i, x in enumerate(w))
            if any(x < 0 for x in weights) or sum(weights) <= 0:
                raise SpecError(f"{path}.weights must be >= 0 with a positive sum, got {w!r}")
        return Dist("choice", values=values, weights=weights)
    if kind in ("uniform", "loguniform"):
        lo, hi = _finite_number(f"{path}.low", raw["low"]), _finite_number(f"{path}.high", raw["high"])
        if not lo < hi:
            raise SpecError(f"{path}: low must be < high, got low={lo!r} high={hi!r} (use a constant for one value)")
        if kind == "loguniform" and lo <= 0:
            raise SpecError(f"{path}: loguniform needs low > 0, got {lo!r}")
        return Dist(kind, low=lo, high=hi)
    mean = _finite_number(f"{path}.mean", raw["mean"])
    std = _finite_number(f"{path}.std", raw["std"], "a finite number > 0")
    if std <= 0:
        raise SpecError(f"{path}.std must be > 0, got {std!r}")
    lo = _finite_number(f"{path}.low", raw["low"]) if "low" in raw else -math.inf
    hi = _finite_number(f"{path}.high", raw["high"]) if "high" in raw else math.inf
    if not lo < hi:
        raise SpecError(f"{path}: low must be < high, got low={lo!r} high={hi!r}")
    d = Dist("normal", mean=mean, std=std, low=lo, high=hi)
    a, b = _normal_cdf_bounds(d)
    if b - a < MIN_NORMAL_MASS:
        raise SpecError(f"{path}: [low, high] = [{lo:g}, {hi:g}] holds almost none of normal(mean={mean:g}, std={std:g})")
    return d


def _rng(seed: int, index: int, name: str) -> np.random.Generator:
    """The stream of one variable of one sample: independent of every other variable and sample."""
    return np.random.default_rng([seed, index, zlib.crc32(name.encode())])


# --------------------------------------------------------------------------- spec


# scenario variable -> (domain, default); q0_1 … are the spec's q0 = [a, b] entries
SCENARIO_VARS: dict[str, tuple[Domain, Any]] = {
    "q0_1": (Domain(unit="rad"), 1.3),
    "q0_2": (Domain(unit="rad"), 0.3),
    "qdot0_1": (Domain(unit="rad/s"), 0.0),
    "qdot0_2": (Domain(unit="rad/s"), 0.0),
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
_SCENARIO_KEYS = ("q0", "qdot0", "plant", "nominal", "payload", "friction", "friction_scale", "disturbance",
                  "disturbance_amplitude", "disturbance_frequency")  # fmt: skip
_ARM_KEYS = ("m1", "m2", "l1", "l2")
_TOP_KEYS = ("name", "description", "samples", "seed", "engine", "T", "Ts", "h", "scenario", "controller", "criteria")
_CRITERIA = {
    "error_tol": (POSITIVE, "rad: max |e| (all joints) allowed from error_time on"),
    "error_time": (NONNEG, "s: when error_tol starts to apply"),
    "peak_torque": (POSITIVE, "N·m: max |τ| allowed (all joints, whole run)"),
    "rms_error": (POSITIVE, "rad: max RMS error allowed (worst joint, metrics window)"),
}


def _law_keys() -> dict[str, tuple[str, ...]]:
    from ntsmc.native import LAW_KEYS  # the laws' keyword names, shared by both engines

    return LAW_KEYS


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
                out[key] = [d.draw(_rng(seed, index, f"{base}[{j}]")) for j, d in enumerate(g)]
            else:
                out[key] = g.draw(_rng(seed, index, base))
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
    engine: str = "native"
    T: float = 10.0
    Ts: float = 1e-4
    h: float | None = None
    name: str = "campaign"
    description: str = ""

    # ---- identity

    def to_spec(self, full: bool = True) -> dict[str, Any]:
        """The normalized spec in the TOML schema (defaults filled in); parse_spec(to_spec()) == self.

        full=False leaves out what does not change a row (samples, name, description): the hashed part.
        """
        sc: dict[str, Any] = {
            "q0": [self.scenario["q0_1"].to_spec(), self.scenario["q0_2"].to_spec()],
            "qdot0": [self.scenario["qdot0_1"].to_spec(), self.scenario["qdot0_2"].to_spec()],
            "plant": {k: self.scenario[k].to_spec() for k in _ARM_KEYS},
            "nominal": {k: getattr(self.nominal, k) for k in _ARM_KEYS},
        }
        for k in _SCENARIO_KEYS[4:]:
            sc[k] = self.scenario[k].to_spec()
        ctrls = []
        for c in self.controllers:
            gains = {k: ([d.to_spec() for d in g] if isinstance(g, tuple) else g.to_spec()) for k, g in c.gains.items()}
            ctrls.append({"name": c.label, "law": c.law, "gains": gains})
        crit = {k: v for k, v in vars(self.criteria).items() if v is not None}
        spec: dict[str, Any] = {"format": SPEC_FORMAT, "seed": self.seed, "engine": self.engine, "T": self.T,
                                "Ts": self.Ts}  # fmt: skip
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
        return {k: d.draw(_rng(self.seed, int(index), f"scenario.{k}")) for k, d in self.scenario.items()}

    def task(self, index: int, label: str) -> dict[str, Any]:
        """Everything one run needs, as plain data (it travels to process-pool and Dask workers)."""
        c = self.controller(label)
        return {
            "spec_hash": self.spec_hash,
            "sample": int(index),
            "controller": c.label,
            "law": c.law,
            "gains": c.draw(self.seed, int(index)),
            "inputs": self.draw_scenario(index),
            "nominal": {k: getattr(self.nominal, k) for k in _ARM_KEYS},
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
            for c in self.controllers:
                if (i, c.label) not in done:
                    yield self.task(i, c.label)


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
        raise SpecError(f"{path} must be a list of two entries (joint 1, joint 2), each a number or a distribution table; got {raw!r}")
    for j, (name, item) in enumerate(zip(names, raw)):
        out[name] = parse_dist(f"{path}[{j}]", item, SCENARIO_VARS[name][0])


def _parse_controllers(raw: Any, nominal: ArmParams, engine: str) -> tuple[Controller, ...]:
    if raw is None:
        raise SpecError("the spec needs at least one [[controller]] table with law = one of " + ", ".join(LAW_NAMES))
    if isinstance(raw, dict):
        raw = [raw]
    if not (isinstance(raw, list) and raw):
        raise SpecError("controller must be one or more [[controller]] tables")
    keys = _law_keys()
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
            raise SpecError(f"{path}: a controller named {label!r} already exists; give each a distinct name = \"...\"")
        gains_raw = _require_table(f"{path}.gains", c.get("gains", {}))
        _check_keys(f"{path}.gains", gains_raw, keys[law])
        gains: dict[str, Dist | tuple[Dist, ...]] = {}
        for key, g in gains_raw.items():
            gpath = f"{path}.gains.{key}"
            if isinstance(g, list):
                if len(g) != 2:
                    raise SpecError(f"{gpath} must be a number, a distribution table or two of them (one per joint); got {g!r}")
                gains[key] = tuple(parse_dist(f"{gpath}[{j}]", x) for j, x in enumerate(g))
            else:
                gains[key] = parse_dist(gpath, g)
        ctrl = Controller(label, law, gains)
        _check_gains(path, ctrl, nominal, engine)
        out.append(ctrl)
    return tuple(out)


def _check_gains(path: str, c: Controller, nominal: ArmParams, engine: str) -> None:
    """Every extreme of every gain distribution must be accepted by the law (and the C core for native).

    Each gain alone is moved to each end of its support (the other gains at
    their defaults), then all gains together at their first value; the laws'
    own checks give the allowed ranges and messages. Constraints that couple
    gains can still fail inside the range: such runs are stored with status
    "error" and the law's message.
    """
    from ntsmc import native
    from ntsmc.laws import make_law
    from ntsmc.models import TwoLinkArm

    def first(g: Dist | tuple[Dist, ...]) -> Any:
        return [d.support()[0] for d in g] if isinstance(g, tuple) else g.support()[0]

    cases: list[tuple[str, dict[str, Any]]] = []
    for key, g in c.gains.items():
        for j, d in enumerate(g if isinstance(g, tuple) else (g,)):
            where = f"{path}.gains.{key}" + (f"[{j}]" if isinstance(g, tuple) else "")
            if any(_is_number(v) and not math.isfinite(v) for v in d.support()):
                raise SpecError(f"{where} ({d.describe()}) is unbounded: a gain distribution needs low and high")
            for v in d.support():
                val: Any = v
                if isinstance(g, tuple):
                    val = first(g)
                    val[j] = v
                what = "is" if d.kind == "constant" else f"({d.describe()}) can be"
                cases.append((f"{where} {what} {v!r}", {key: val}))
    cases.append((f"{path}.gains (all at the first value of their range)", {k: first(g) for k, g in c.gains.items()}))
    model = TwoLinkArm(nominal)
    for where, gains in cases:
        try:
            make_law(c.law, model, **gains)
            if engine == "native":
                native.law_params(c.law, gains)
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
    engine = data.get("engine", "native")
    if engine not in ENGINES:
        raise SpecError(f"engine must be one of {', '.join(ENGINES)}; got {engine!r}")
    T = _finite_number("T", data.get("T", 10.0), "a finite number > 0 (s)")
    Ts = _finite_number("Ts", data.get("Ts", 1e-4), "a finite number > 0 (s)")
    if T <= 0:
        raise SpecError(f"T must be > 0 s, got {T!r}")
    if Ts <= 0 or Ts > T / 2:
        raise SpecError(f"Ts must be in (0, T/2] = (0, {T / 2:g}] s, got {Ts!r}")
    h = data.get("h")
    if h is not None:
        h = _finite_number("h", h, "a finite number in (0, Ts] (s)")
        if not 0 < h <= Ts:
            raise SpecError(f"h (plant RK4 step) must be in (0, Ts] = (0, {Ts:g}] s, got {h!r}")

    sc_raw = _require_table("scenario", data.get("scenario", {}))
    _check_keys("scenario", sc_raw, _SCENARIO_KEYS)
    nom_raw = _require_table("scenario.nominal", sc_raw.get("nominal", {}))
    _check_keys("scenario.nominal", nom_raw, _ARM_KEYS)
    nom = {k: _finite_number(f"scenario.nominal.{k}", v, "a finite number > 0 (constant: the controller's model)")
           for k, v in nom_raw.items()}  # fmt: skip
    try:
        nominal = ArmParams(**nom)
    except ValueError as exc:
        raise SpecError(f"scenario.nominal: {exc}") from None
    scenario: dict[str, Dist] = {}
    _parse_pair("scenario.q0", sc_raw.get("q0", [1.3, 0.3]), ("q0_1", "q0_2"), scenario)
    _parse_pair("scenario.qdot0", sc_raw.get("qdot0", [0.0, 0.0]), ("qdot0_1", "qdot0_2"), scenario)
    plant_raw = _require_table("scenario.plant", sc_raw.get("plant", {}))
    _check_keys("scenario.plant", plant_raw, _ARM_KEYS)
    for k in _ARM_KEYS:
        scenario[k] = parse_dist(f"scenario.plant.{k}", plant_raw.get(k, getattr(nominal, k)), SCENARIO_VARS[k][0])
    for k in _SCENARIO_KEYS[4:]:
        dom, default = SCENARIO_VARS[k]
        scenario[k] = parse_dist(f"scenario.{k}", sc_raw.get(k, default), dom)

    crit_raw = _require_table("criteria", data.get("criteria", {}))
    _check_keys("criteria", crit_raw, tuple(_CRITERIA))
    crit: dict[str, float] = {}
    for k, v in crit_raw.items():
        dom, meaning = _CRITERIA[k]
        x = _finite_number(f"criteria.{k}", v)
        if not dom.contains(x):
            raise SpecError(f"criteria.{k} must be in {dom.describe()} ({meaning}), got {v!r}")
        crit[k] = x
    if ("error_tol" in crit) != ("error_time" in crit):
        raise SpecError("criteria.error_tol and criteria.error_time go together: give both or neither")
    if crit.get("error_time", 0.0) >= T:
        raise SpecError(f"criteria.error_time must be < T = {T:g} s, got {crit['error_time']!r}")

    controllers = _parse_controllers(data.get("controller"), nominal, engine)
    return Campaign(samples=samples, seed=seed, controllers=controllers, scenario=scenario, nominal=nominal,
                    criteria=Criteria(**crit), engine=engine, T=T, Ts=Ts, h=h, name=name,
                    description=description)  # fmt: skip


def load_spec(path: str | Path) -> Campaign:
    """Read and validate a campaign spec file (TOML)."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise SpecError(f"cannot read the spec {path}: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{path} is not valid TOML: {exc}") from None
    return parse_spec(data)


# --------------------------------------------------------------------------- one run


def plant_of(inputs: Mapping[str, Any]) -> ArmParams:
    """The true arm of a row: the drawn m1, m2, l1, l2 with the payload added to m2."""
    return ArmParams(inputs["m1"], inputs["m2"], inputs["l1"], inputs["l2"]).with_payload(inputs["payload"])


def simulate_task(task: Mapping[str, Any]) -> Any:
    """The SimulationResult of one run (FloatingPointError if it diverges)."""
    from ntsmc.scenarios import Scenario, run

    x = task["inputs"]
    sc = Scenario(name="campaign", plant=plant_of(x), nominal=ArmParams(**task["nominal"]), friction=x["friction"],
                  disturbance=x["disturbance"], friction_scale=x["friction_scale"],
                  disturbance_amplitude=x["disturbance_amplitude"], disturbance_frequency=x["disturbance_frequency"],
                  q0=(x["q0_1"], x["q0_2"]), qdot0=(x["qdot0_1"], x["qdot0_2"]), T=task["T"], Ts=task["Ts"],
                  h=task["h"])  # fmt: skip
    return run(sc, task["law"], task["gains"], engine=task["engine"])


METRIC_COLUMNS = tuple(f"{m}_{j}" for j in JOINTS for m in METRIC_NAMES)
SUMMARY_METRICS = ("max_error", "final_error", "rms_error", "peak_torque")
VERDICTS = ("pass_error", "pass_torque", "pass_rms", "passed")


def run_metrics(res: Any, task: Mapping[str, Any]) -> dict[str, float | None]:
    """Per-joint metrics (ntsmc.metrics) flattened as <metric>_q<j>, and the campaign's own:

    max_error: max |e| over joints and t ≥ error_time; final_error: max |e(T)|;
    rms_error: the worst joint's RMS error; peak_torque: max |τ| over joints.
    """
    from ntsmc.metrics import joint_metrics

    jm = joint_metrics(res, window_start=metrics_window(task["T"]))
    out: dict[str, float | None] = {f"{m}_{j}": jm[j][m] for j in JOINTS for m in METRIC_NAMES}
    after = res.t >= task["error_time"] - 1e-9 * task["Ts"]
    out["max_error"] = float(np.max(np.abs(res.e[after])))
    out["final_error"] = float(np.max(np.abs(res.e[-1])))
    out["rms_error"] = max(jm[j]["rms_error"] for j in JOINTS)  # type: ignore[type-var]
    out["peak_torque"] = max(jm[j]["peak_torque"] for j in JOINTS)  # type: ignore[type-var]
    return out


def verdicts(metrics: Mapping[str, float | None], status: str, criteria: Mapping[str, float]) -> dict[str, int | None]:
    """1/0 per criterion (None where the spec sets none); passed = ran to the end and met every criterion."""
    ok = status == "ok"

    def check(metric: str, limit_key: str) -> int | None:
        if limit_key not in criteria:
            return None
        v = metrics.get(metric)
        return int(ok and v is not None and v <= criteria[limit_key])

    out = {
        "pass_error": check("max_error", "error_tol"),
        "pass_torque": check("peak_torque", "peak_torque"),
        "pass_rms": check("rms_error", "rms_error"),
    }
    out["passed"] = int(ok and all(v != 0 for v in out.values()))
    return out


def execute(task: Mapping[str, Any]) -> dict[str, Any]:
    """Run one task and return its row (inputs, metrics, verdicts, status, runtime). Picklable, top level."""
    return execute_with_result(task)[0]


def execute_with_result(task: Mapping[str, Any]) -> tuple[dict[str, Any], Any]:
    """(row, SimulationResult or None if the run did not finish) of one task."""
    t0, c0 = time.perf_counter(), time.thread_time()  # thread: Dask may run several runs in one process
    status, message = "ok", ""
    metrics: dict[str, float | None] = dict.fromkeys(METRIC_COLUMNS + SUMMARY_METRICS)
    res = None
    try:
        with np.errstate(all="ignore"):  # a diverging run overflows on its way to NaN; it is detected and stored
            res = simulate_task(task)
        metrics = run_metrics(res, task)
    except FloatingPointError as exc:
        status, message, res = "diverged", str(exc), None
    except ValueError as exc:  # e.g. a gain combination the law refuses
        status, message, res = "error", f"{type(exc).__name__}: {exc}", None
    row: dict[str, Any] = {
        "spec_hash": task["spec_hash"],
        "sample": task["sample"],
        "controller": task["controller"],
        "law": task["law"],
        **{k: task["inputs"][k] for k in SCENARIO_VARS},
        "gains": json.dumps(task["gains"], sort_keys=True),
        **metrics,
        **verdicts(metrics, status, task["criteria"]),
        "status": status,
        "message": message,
        "runtime_s": time.perf_counter() - t0,
        "cpu_s": time.thread_time() - c0,
        "worker": f"{socket.gethostname()}:{os.getpid()}",
    }
    return row, res


# --------------------------------------------------------------------------- store

_INPUT_TYPES = {k: ("INTEGER" if dom.kind == "bool" else "REAL") for k, (dom, _) in SCENARIO_VARS.items()}
RUN_COLUMNS: tuple[tuple[str, str], ...] = (
    ("spec_hash", "TEXT NOT NULL"), ("sample", "INTEGER NOT NULL"), ("controller", "TEXT NOT NULL"),
    ("law", "TEXT NOT NULL"),
    *((k, t) for k, t in _INPUT_TYPES.items()),
    ("gains", "TEXT NOT NULL"),
    *((k, "REAL") for k in METRIC_COLUMNS + SUMMARY_METRICS),
    *((k, "INTEGER") for k in VERDICTS),
    ("status", "TEXT NOT NULL"), ("message", "TEXT"), ("runtime_s", "REAL"), ("cpu_s", "REAL"), ("worker", "TEXT"),
    ("session", "INTEGER"), ("finished", "TEXT"),
)  # fmt: skip
# columns that describe how a row was computed, not what: they differ between executions
VOLATILE_COLUMNS = ("runtime_s", "cpu_s", "worker", "session", "finished")

_SCHEMA = f"""
CREATE TABLE IF NOT EXISTS campaigns (
    spec_hash TEXT PRIMARY KEY, name TEXT, spec TEXT NOT NULL, created TEXT, updated TEXT);
CREATE TABLE IF NOT EXISTS sessions (
    session INTEGER PRIMARY KEY AUTOINCREMENT, spec_hash TEXT NOT NULL, started TEXT, executor TEXT,
    workers INTEGER, pending INTEGER, finished TEXT, completed INTEGER);
CREATE TABLE IF NOT EXISTS runs (
    {", ".join(f"{n} {t}" for n, t in RUN_COLUMNS)},
    PRIMARY KEY (spec_hash, sample, controller));
"""


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds")


class Store:
    """The SQLite file of one or more campaigns: tables campaigns, sessions, runs (one row per run).

    WAL journal: readers (export, summary, a test polling) never block the
    writer. Each row is committed on its own, so a killed process loses at
    most the runs that were still executing.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.conn = sqlite3.connect(self.path, timeout=60.0)
        self.conn.execute("PRAGMA journal_mode=WAL")
        # NORMAL: a commit survives the process being killed (not a power cut), without an fsync per row
        self.conn.execute("PRAGMA synchronous=NORMAL")
        self.conn.executescript(_SCHEMA)
        self.conn.commit()

    def close(self) -> None:
        self.conn.close()

    def __enter__(self) -> "Store":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def register(self, campaign: Campaign) -> None:
        """Store (or update) the spec under its hash; the stored spec keeps the largest sample count."""
        h = campaign.spec_hash
        row = self.conn.execute("SELECT spec FROM campaigns WHERE spec_hash = ?", (h,)).fetchone()
        spec = campaign.to_spec()
        if row is not None:
            spec["samples"] = max(spec["samples"], json.loads(row[0])["samples"])
        self.conn.execute(
            "INSERT INTO campaigns (spec_hash, name, spec, created, updated) VALUES (?, ?, ?, ?, ?) "
            "ON CONFLICT(spec_hash) DO UPDATE SET name = excluded.name, spec = excluded.spec, updated = excluded.updated",
            (h, campaign.name, json.dumps(spec), _now(), _now()),
        )
        self.conn.commit()

    def campaign(self, spec_hash: str | None = None) -> Campaign:
        """The stored spec of `spec_hash`, or of the campaign last run in this file."""
        if spec_hash is None:
            row = self.conn.execute("SELECT spec_hash FROM sessions ORDER BY session DESC LIMIT 1").fetchone()
            row = row or self.conn.execute("SELECT spec_hash FROM campaigns ORDER BY updated DESC LIMIT 1").fetchone()
            if row is None:
                raise ValueError(f"{self.path} holds no campaign")
            spec_hash = row[0]
        got = self.conn.execute("SELECT spec FROM campaigns WHERE spec_hash = ?", (spec_hash,)).fetchone()
        if got is None:
            known = [r[0] for r in self.conn.execute("SELECT spec_hash FROM campaigns")]
            raise ValueError(f"spec hash must be one of {', '.join(known) or '(none)'} in {self.path}; got {spec_hash!r}")
        return parse_spec(json.loads(got[0]))

    def done(self, spec_hash: str) -> set[tuple[int, str]]:
        return {(int(s), str(c)) for s, c in
                self.conn.execute("SELECT sample, controller FROM runs WHERE spec_hash = ?", (spec_hash,))}  # fmt: skip

    def start_session(self, spec_hash: str, executor: str, workers: int, pending: int) -> int:
        cur = self.conn.execute(
            "INSERT INTO sessions (spec_hash, started, executor, workers, pending, completed) VALUES (?, ?, ?, ?, ?, 0)",
            (spec_hash, _now(), executor, workers, pending),
        )
        self.conn.commit()
        return int(cur.lastrowid)  # type: ignore[arg-type]

    def end_session(self, session: int, completed: int) -> None:
        self.conn.execute("UPDATE sessions SET finished = ?, completed = ? WHERE session = ?", (_now(), completed, session))
        self.conn.commit()

    def add(self, row: Mapping[str, Any], session: int) -> None:
        """Insert one finished run and commit. A second row for the same key is an error, never an overwrite."""
        vals = {**row, "session": session, "finished": _now()}
        names = [n for n, _ in RUN_COLUMNS]
        self.conn.execute(f"INSERT INTO runs ({', '.join(names)}) VALUES ({', '.join('?' * len(names))})",
                          [_sql_value(vals.get(n)) for n in names])  # fmt: skip
        self.conn.commit()

    def rows(self, spec_hash: str | None = None) -> list[dict[str, Any]]:
        """The stored runs (of one campaign if given) in (spec_hash, sample, controller) order."""
        self.conn.row_factory = sqlite3.Row
        try:
            q = "SELECT * FROM runs" + (" WHERE spec_hash = ?" if spec_hash else "") + " ORDER BY spec_hash, sample, controller"
            return [dict(r) for r in self.conn.execute(q, (spec_hash,) if spec_hash else ())]
        finally:
            self.conn.row_factory = None


def _sql_value(v: Any) -> Any:
    if isinstance(v, (bool, np.bool_)):
        return int(v)
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None  # SQLite has no inf/NaN literal semantics worth relying on; NULL = not measured
    return v


# --------------------------------------------------------------------------- engine


@dataclass
class CampaignRun:
    """What one call of run_campaign did."""

    spec_hash: str
    db: Path
    session: int
    total: int  # runs of the campaign
    skipped: int  # already stored when it started
    completed: int  # stored by this call
    executor: str
    workers: int
    wall_s: float


def default_workers() -> int:
    """All cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def _iter_serial(tasks: Iterator[dict[str, Any]]) -> Iterator[dict[str, Any]]:
    for t in tasks:
        yield execute(t)


# glibc mallopt parameters (malloc.h)
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
_KEEP_BYTES = 32 * 2**20  # above one run's 12 MB of result arrays (100,001 rows x 15 doubles); glibc's mmap maximum


def keep_run_memory() -> bool:
    """Let this process reuse the memory of one run's result arrays for the next (glibc only).

    By default glibc hands each 1.6 MB array back to the kernel when it is
    freed, so every 10 s run page-faults its 12 MB in afresh: about 10 ms of
    system time in a 65 ms run (benchmarks/bench_campaign.py). Serving them
    from the heap instead costs at most _KEEP_BYTES of resident memory.
    Called in the campaign's own worker processes and by the CLI; returns
    whether the setting took effect.
    """
    if not sys.platform.startswith("linux"):
        return False
    import ctypes

    try:
        libc = ctypes.CDLL("libc.so.6")
        return bool(libc.mallopt(_M_MMAP_THRESHOLD, _KEEP_BYTES)) and bool(libc.mallopt(_M_TRIM_THRESHOLD, 4 * _KEEP_BYTES))
    except (OSError, AttributeError):  # not glibc
        return False


_PR_SET_PDEATHSIG = 1  # linux/prctl.h


def _die_with_parent() -> None:
    """Linux: end this worker when the campaign process dies, even by SIGKILL (it would idle forever)."""
    if sys.platform.startswith("linux"):
        import ctypes
        import signal

        try:
            ctypes.CDLL("libc.so.6").prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM))
        except (OSError, AttributeError):
            pass


def load_core() -> None:
    """Load (and if needed build) the C core now, not inside the first run (e.g. client.run(load_core) on Dask)."""
    from ntsmc import native

    native._lib()


def _worker_init() -> None:
    """Initializer of the local pool's processes (the campaign's own: Dask workers are left as they are)."""
    _die_with_parent()
    keep_run_memory()
    load_core()


def _iter_pool(tasks: Iterator[dict[str, Any]], workers: int) -> Iterator[dict[str, Any]]:
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    # fork (Linux): workers start in milliseconds with everything imported, and need no importable
    # __main__ (scripts on stdin, notebooks). The executor forks all of them before it starts its own
    # thread; the CLI draws its progress bar without a thread. Elsewhere: spawn, the platform default.
    method = "fork" if sys.platform.startswith("linux") else "spawn"
    ctx = mp.get_context(method)
    window = 4 * workers  # bounded: a campaign of a million runs is never all in memory
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init) as ex:
        inflight = {ex.submit(execute, t) for t in islice(tasks, window)}
        try:
            while inflight:
                done, inflight = wait(inflight, return_when=FIRST_COMPLETED)
                for fut in done:
                    yield fut.result()
                    for t in islice(tasks, 1):
                        inflight.add(ex.submit(execute, t))
        finally:
            for fut in inflight:
                fut.cancel()


def _iter_dask(tasks: Iterator[dict[str, Any]], client: Any) -> Iterator[dict[str, Any]]:
    from distributed import as_completed

    threads = max(1, sum(client.nthreads().values()))
    window = 4 * threads
    pending = as_completed()
    n = 0
    for t in islice(tasks, window):
        pending.add(client.submit(execute, t, key=f"ntsmc-{t['spec_hash']}-{t['sample']}-{t['controller']}", pure=False))
        n += 1
    for fut in pending:
        row = fut.result()
        fut.release()
        yield row
        for t in islice(tasks, 1):
            pending.add(client.submit(execute, t, key=f"ntsmc-{t['spec_hash']}-{t['sample']}-{t['controller']}", pure=False))


def run_campaign(
    campaign: Campaign,
    db: str | Path,
    workers: int | None = None,
    scheduler: str | None = None,
    client: Any = None,
    progress: Callable[[int, int, Mapping[str, Any] | None], None] | None = None,
    limit: int | None = None,
) -> CampaignRun:
    """Run every run of `campaign` not yet stored in `db`, storing each row as it finishes.

    workers: local processes (default: all cores; 1 runs in this process).
    scheduler: address of a Dask distributed scheduler (e.g. "tcp://host:8786"),
    or client: a dask.distributed Client to use; then `workers` is ignored.
    progress(done, total, row): called once before the first run (row None) and
    after each stored row; `done` counts stored rows of the campaign.
    limit: stop after storing this many rows (None: all).
    """
    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    if limit is not None and not (isinstance(limit, int) and limit >= 0):
        raise ValueError(f"limit must be an integer >= 0, got {limit!r}")
    t0 = time.perf_counter()
    h = campaign.spec_hash
    own_client = None
    with Store(db) as store:
        store.register(campaign)
        done = store.done(h)
        done_here = {k for k in done if k[0] < campaign.samples and k[1] in {c.label for c in campaign.controllers}}
        total = campaign.n_runs
        pending = total - len(done_here)
        tasks = campaign.tasks(skip=done_here)
        if limit is not None:
            tasks = islice(tasks, limit)
        if client is None and scheduler is not None:
            from distributed import Client

            client = own_client = Client(scheduler)
        if client is not None:
            executor, n_workers = f"dask {client.scheduler.address}", max(1, sum(client.nthreads().values()))
            rows = _iter_dask(tasks, client)
        else:
            n_workers = workers or default_workers()
            n_workers = max(1, min(n_workers, pending or 1))
            executor = "serial" if n_workers == 1 else "process-pool"
            rows = _iter_serial(tasks) if n_workers == 1 else _iter_pool(tasks, n_workers)
        session = store.start_session(h, executor, n_workers, pending)
        completed = 0
        if progress is not None:
            progress(len(done_here), total, None)
        try:
            for row in rows:
                store.add(row, session)
                completed += 1
                if progress is not None:
                    progress(len(done_here) + completed, total, row)
        finally:
            close = getattr(rows, "close", None)
            if close is not None:
                close()
            store.end_session(session, completed)
            if own_client is not None:
                own_client.close()
    return CampaignRun(h, Path(db), session, total, len(done_here), completed, executor, n_workers,
                       time.perf_counter() - t0)  # fmt: skip


# --------------------------------------------------------------------------- export


def export_columns(rows: Sequence[Mapping[str, Any]]) -> dict[str, list[Any]]:
    """The stored rows as columns, with the gains JSON also spread into gain_<key>[_<joint>] columns."""
    names = [n for n, _ in RUN_COLUMNS]
    cols: dict[str, list[Any]] = {n: [r.get(n) for r in rows] for n in names}
    gains = [json.loads(r["gains"]) for r in rows]
    gkeys: dict[str, int] = {}
    for g in gains:
        for k, v in g.items():
            gkeys[k] = max(gkeys.get(k, 0), len(v) if isinstance(v, list) else 0)
    for k in sorted(gkeys):
        if gkeys[k] == 0:
            cols[f"gain_{k}"] = [_gain_at(g.get(k), None) for g in gains]
        else:
            for j in range(gkeys[k]):
                cols[f"gain_{k}_{j + 1}"] = [_gain_at(g.get(k), j) for g in gains]
    return cols


def _gain_at(v: Any, j: int | None) -> float | None:
    if v is None:
        return None
    if j is None:
        return float(v) if not isinstance(v, list) else None
    return float(v[j]) if isinstance(v, list) else float(v)


def export(db: str | Path, csv: str | Path | None = None, parquet: str | Path | None = None,
           spec_hash: str | None = None) -> dict[str, Any]:  # fmt: skip
    """Write the runs of `db` (all campaigns, or one) to CSV and/or Parquet; returns {'rows': n, 'files': [...]}."""
    if csv is None and parquet is None:
        raise ValueError("give csv and/or parquet: the file(s) to write")
    if not Path(db).is_file():
        raise ValueError(f"db must be an existing campaign database, got {str(db)!r}")
    with Store(db) as store:
        rows = store.rows(spec_hash)
    cols = export_columns(rows)
    files = []
    if csv is not None:
        import csv as csvmod

        csv = Path(csv)
        csv.parent.mkdir(parents=True, exist_ok=True)
        with open(csv, "w", newline="") as fh:
            w = csvmod.writer(fh)
            w.writerow(cols)
            for i in range(len(rows)):
                w.writerow(["" if c[i] is None else (repr(c[i]) if isinstance(c[i], float) else c[i]) for c in cols.values()])
        files.append(csv)
    if parquet is not None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        types = {n: t.split()[0] for n, t in RUN_COLUMNS}
        pa_type = {"TEXT": pa.string(), "INTEGER": pa.int64(), "REAL": pa.float64()}
        arrays = {n: pa.array(v, type=pa_type[types[n]] if n in types else pa.float64()) for n, v in cols.items()}
        parquet = Path(parquet)
        parquet.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(pa.table(arrays), parquet)
        files.append(parquet)
    return {"rows": len(rows), "files": files}


# --------------------------------------------------------------------------- summary


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v)) if isinstance(v, float) else str(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, str):
        return json.dumps(v)
    raise TypeError(f"cannot write {v!r} as TOML")


def _toml(tables: Mapping[str, Mapping[str, Any]]) -> str:
    lines = []
    for name, table in tables.items():
        lines.append(f"[{name}]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in table.items()]
        lines.append("")
    return "\n".join(lines)


def _inputs(row: Mapping[str, Any]) -> dict[str, Any]:
    return {k: (bool(row[k]) if SCENARIO_VARS[k][0].kind == "bool" else row[k]) for k in SCENARIO_VARS}


def simulate_config(campaign: Campaign, row: Mapping[str, Any]) -> tuple[dict[str, Any], list[str]]:
    """The `ntsmc simulate --config` tables of a row, and why they would not reproduce it exactly ([] if they do).

    The tables give `ntsmc simulate --scenario paper` the row's true arm (drawn m1, m2, l1, l2 and g of the
    nominal arm, the payload on m2), its nominal arm and its (49) switched and scaled: the same run.
    """
    x = _inputs(row)
    scen = {"T": campaign.T, "Ts": campaign.Ts, "q0": [x["q0_1"], x["q0_2"]], "qdot0": [x["qdot0_1"], x["qdot0_2"]],
            "payload": x["payload"], "friction": x["friction"], "disturbance": x["disturbance"],
            "friction_scale": x["friction_scale"], "disturbance_amplitude": x["disturbance_amplitude"],
            "disturbance_frequency": x["disturbance_frequency"]}  # fmt: skip
    if campaign.h is not None:
        scen["h"] = campaign.h
    # plant_of: ArmParams(m1, m2, l1, l2) with the default g, then the payload
    plant = {k: x[k] for k in _ARM_KEYS} | {"g": ArmParams().g}
    nominal = {k: getattr(campaign.nominal, k) for k in (*_ARM_KEYS, "g")}
    cfg = {"gains": json.loads(row["gains"]), "scenario": scen, "scenario.plant": plant, "scenario.nominal": nominal}
    return cfg, []


def _severity(row: Mapping[str, Any], crit: Criteria) -> float:
    """How far a run is beyond its limits: the largest metric/limit ratio (inf if it did not finish)."""
    if row["status"] != "ok":
        return math.inf
    ratios = []
    for metric, limit in (("max_error", crit.error_tol), ("peak_torque", crit.peak_torque), ("rms_error", crit.rms_error)):
        if limit is not None and row[metric] is not None:
            ratios.append(row[metric] / limit)
    if not ratios:  # no criteria: rank by tracking error
        return float(row["max_error"] or 0.0)
    return max(ratios)


def _finite_or_none(v: float) -> float | None:
    """JSON has no infinity: a run that did not finish has no severity number."""
    return v if math.isfinite(v) else None


def _slug(s: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "-" for ch in s).strip("-") or "controller"


def _quantiles(vals: list[float]) -> dict[str, float | None]:
    if not vals:
        return {"median": None, "p95": None, "max": None}
    a = np.asarray(vals, dtype=float)
    return {"median": float(np.median(a)), "p95": float(np.quantile(a, 0.95)), "max": float(a.max())}


def summarize(db: str | Path, out_dir: str | Path | None = None, spec_hash: str | None = None,
              worst: int = 3, plots: bool = True) -> dict[str, Any]:  # fmt: skip
    """Pass rates, metric quantiles and worst cases of one campaign in `db` (default: the last one run).

    With out_dir: writes summary.json, summary.md, a re-run config per worst
    case (worst/<controller>_s<sample>.toml) and PNG plots; their paths are in
    the result under 'files' and 'figures'. Every worst case carries
    `rerun_command` (exact: `ntsmc campaign-rerun`) and, where the run is
    expressible there, `simulate_command` (`ntsmc simulate --config`).
    """
    if not Path(db).is_file():
        raise ValueError(f"db must be an existing campaign database, got {str(db)!r}")
    with Store(db) as store:
        camp = store.campaign(spec_hash)
        h = camp.spec_hash
        rows = store.rows(h)
        sessions = store.conn.execute("SELECT COUNT(*) FROM sessions WHERE spec_hash = ?", (h,)).fetchone()[0]
    out = Path(out_dir) if out_dir is not None else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    crit = camp.criteria
    varying = [k for k, d in camp.scenario.items() if d.varies]
    summary: dict[str, Any] = {
        "name": camp.name, "description": camp.description, "spec_hash": h, "db": str(db), "engine": camp.engine,
        "T": camp.T, "Ts": camp.Ts, "seed": camp.seed, "samples": camp.samples, "runs_expected": camp.n_runs,
        "runs_stored": len(rows), "sessions": sessions,
        "criteria": {k: v for k, v in vars(crit).items() if v is not None},
        "varying_inputs": varying, "controllers": {}, "worst": {}, "files": [], "figures": [],
    }  # fmt: skip
    for c in camp.controllers:
        rs = [r for r in rows if r["controller"] == c.label]
        ok = [r for r in rs if r["status"] == "ok"]
        n = len(rs)
        entry: dict[str, Any] = {
            "law": c.law, "runs": n,
            "passed": sum(r["passed"] for r in rs),
            "pass_rate": (sum(r["passed"] for r in rs) / n) if n else None,
            "diverged": sum(r["status"] == "diverged" for r in rs),
            "errors": sum(r["status"] == "error" for r in rs),
            "criteria_pass_rates": {v: (sum(r[v] for r in rs) / n if n else None)
                                    for v in ("pass_error", "pass_torque", "pass_rms") if rs and rs[0][v] is not None},
            "metrics": {m: _quantiles([r[m] for r in ok if r[m] is not None]) for m in SUMMARY_METRICS},
            "median_runtime_s": float(np.median([r["runtime_s"] for r in rs])) if rs else None,
        }  # fmt: skip
        summary["controllers"][c.label] = entry
        ranked = sorted(rs, key=lambda r: (-_severity(r, crit), r["sample"]))[:worst]
        cases = []
        for r in ranked:
            cfg, why = simulate_config(camp, r)
            case: dict[str, Any] = {
                "sample": r["sample"], "controller": c.label, "law": c.law, "passed": bool(r["passed"]),
                "status": r["status"], "severity": _finite_or_none(_severity(r, crit)), "inputs": _inputs(r),
                "gains": cfg["gains"], "metrics": {m: r[m] for m in SUMMARY_METRICS},
                "rerun_command": f"ntsmc campaign-rerun {db} --spec-hash {h} --sample {r['sample']} "
                                 f"--controller {_shell_quote(c.label)}",
                "simulate_command": None, "simulate_exact": not why, "simulate_differs": why,
            }  # fmt: skip
            if out is not None:
                wdir = out / "worst"
                wdir.mkdir(exist_ok=True)
                path = wdir / f"{_slug(c.label)}_s{r['sample']}.toml"
                header = (f"# campaign {camp.name} ({h}), sample {r['sample']}, controller {c.label}\n"
                          + ("" if not why else "# approximate: " + "; ".join(why) + "\n"))  # fmt: skip
                path.write_text(header + _toml(cfg))
                engine = " --engine python" if camp.engine == "python" else ""
                case["config"] = str(path)
                case["simulate_command"] = (f"ntsmc simulate --law {c.law} --scenario paper --config {path}{engine} "
                                            f"--out {path.with_suffix('.csv')}")  # fmt: skip
                summary["files"].append(str(path))
            cases.append(case)
        summary["worst"][c.label] = cases
    if out is not None:
        if plots and rows:
            summary["figures"] = _plots(camp, rows, varying, out)
        jpath, mpath = out / "summary.json", out / "summary.md"
        summary["files"] += [str(jpath), str(mpath)]
        jpath.write_text(json.dumps(summary, indent=2, allow_nan=False, default=_json_default) + "\n")
        mpath.write_text(summary_markdown(summary))
    return summary


def _json_default(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)
    if isinstance(v, Path):
        return str(v)
    raise TypeError(repr(v))


def _shell_quote(s: str) -> str:
    import shlex

    return shlex.quote(s)


def _fmt(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def summary_markdown(s: Mapping[str, Any]) -> str:
    """The summary as a Markdown section (for reports)."""
    lines = [f"## Campaign {s['name']} (spec {s['spec_hash']})", ""]
    if s["description"]:
        lines += [s["description"], ""]
    crit = ", ".join(f"{k} = {v:g}" for k, v in s["criteria"].items()) or "none (a run passes when it finishes)"
    lines += [f"{s['runs_stored']} of {s['runs_expected']} runs stored ({s['samples']} samples, seed {s['seed']}, "
              f"engine {s['engine']}, T = {s['T']:g} s, Ts = {s['Ts']:g} s). Criteria: {crit}. "
              f"Varying inputs: {', '.join(s['varying_inputs']) or 'none'}.", ""]  # fmt: skip
    lines += ["| controller | runs | pass rate | diverged | max_error median / p95 / max (rad) | peak_torque p95 (N·m) |",
              "|---|---|---|---|---|---|"]  # fmt: skip
    for label, c in s["controllers"].items():
        me, pt = c["metrics"]["max_error"], c["metrics"]["peak_torque"]
        rate = "—" if c["pass_rate"] is None else f"{100 * c['pass_rate']:.1f} %"
        lines.append(f"| {label} | {c['runs']} | {rate} | {c['diverged']} | {_fmt(me['median'])} / {_fmt(me['p95'])} / "
                     f"{_fmt(me['max'])} | {_fmt(pt['p95'])} |")  # fmt: skip
    lines.append("")
    for label, cases in s["worst"].items():
        lines += [f"### Worst cases: {label}", ""]
        for c in cases:
            varying = {k: c["inputs"][k] for k in s["varying_inputs"]}
            lines.append(f"- sample {c['sample']} ({c['status']}, {'pass' if c['passed'] else 'fail'}, severity "
                         f"{_fmt(c['severity'])}): max_error {_fmt(c['metrics']['max_error'])} rad, peak_torque "
                         f"{_fmt(c['metrics']['peak_torque'])} N·m; inputs "
                         f"{', '.join(f'{k} = {_fmt(v)}' for k, v in varying.items()) or '(fixed)'}")  # fmt: skip
            lines.append(f"  - re-run: `{c['rerun_command']}`")
            if c["simulate_command"]:
                note = "" if c["simulate_exact"] else " (approximate: " + "; ".join(c["simulate_differs"]) + ")"
                lines.append(f"  - or: `{c['simulate_command']}`{note}")
        lines.append("")
    if s["figures"]:
        lines += [f"![{Path(f).stem}]({Path(f).name})" for f in s["figures"]] + [""]
    return "\n".join(lines)


def _plots(camp: Campaign, rows: list[dict[str, Any]], varying: list[str], out: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = [c.label for c in camp.controllers]
    figs = []
    # distributions of the campaign metrics, one histogram per metric, controllers overlaid
    metrics = [m for m in ("max_error", "rms_error", "peak_torque") if any(r[m] is not None for r in rows)]
    fig, axes = plt.subplots(1, len(metrics), figsize=(4.2 * len(metrics), 3.4), squeeze=False)
    for ax, m in zip(axes[0], metrics):
        allv = np.array([r[m] for r in rows if r[m] is not None and r[m] > 0], dtype=float)
        log = allv.size > 0 and allv.max() / max(allv.min(), 1e-300) > 100
        bins = np.geomspace(allv.min(), allv.max() * 1.0001, 30) if log and allv.size else 30
        for lab in labels:
            v = [r[m] for r in rows if r["controller"] == lab and r[m] is not None and (r[m] > 0 or not log)]
            if v:
                ax.hist(v, bins=bins, histtype="step", linewidth=1.5, label=lab)
        if log:
            ax.set_xscale("log")
        limit = {"max_error": camp.criteria.error_tol, "rms_error": camp.criteria.rms_error,
                 "peak_torque": camp.criteria.peak_torque}[m]  # fmt: skip
        if limit is not None:
            ax.axvline(limit, color="k", linestyle="--", linewidth=1, label="limit")
        ax.set_xlabel({"max_error": f"max |e| for t ≥ {camp.error_time:g} s (rad)", "rms_error": "RMS error, worst joint (rad)",
                       "peak_torque": "peak |τ| (N·m)"}[m])  # fmt: skip
        ax.set_ylabel("runs")
    axes[0][0].legend(fontsize=8)
    fig.suptitle(f"{camp.name}: distributions over {len(rows)} runs")
    fig.tight_layout()
    path = out / "distributions.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    figs.append(str(path))
    # severity against each varying input, failures marked
    if varying:
        ncol = min(3, len(varying))
        nrow = math.ceil(len(varying) / ncol)
        fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.2 * nrow), squeeze=False)
        for ax, k in zip(axes.flat, varying):
            boolean = SCENARIO_VARS[k][0].kind == "bool"
            for n, lab in enumerate(labels):
                rs = [r for r in rows if r["controller"] == lab]
                # booleans: the controllers side by side around 0 and 1 instead of on top of each other
                shift = 0.08 * (n - (len(labels) - 1) / 2) if boolean else 0.0
                x = np.array([float(r[k]) + shift for r in rs])
                y = np.array([_severity(r, camp.criteria) for r in rs])
                y = np.where(np.isfinite(y), y, np.nan)
                passed = np.array([bool(r["passed"]) for r in rs])
                ax.scatter(x[passed], y[passed], s=8, color=f"C{n}", label=lab)
                ax.scatter(x[~passed], y[~passed], s=14, marker="x", color=f"C{n}")
            if boolean:
                ax.set_xticks([0, 1], ["false", "true"])
            if any(getattr(camp.criteria, c) is not None for c in ("error_tol", "peak_torque", "rms_error")):
                ax.axhline(1.0, color="k", linestyle="--", linewidth=1)
                ax.set_ylabel("severity (metric / limit)")
            else:
                ax.set_ylabel("max |e| (rad)")
            ax.set_yscale("log")
            ax.set_xlabel(k)
        for ax in list(axes.flat)[len(varying):]:
            ax.set_visible(False)
        axes[0][0].legend(fontsize=8)
        fig.suptitle(f"{camp.name}: severity vs inputs (x = failed)")
        fig.tight_layout()
        path = out / "inputs.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        figs.append(str(path))
    return figs


def rerun(db: str | Path, sample: int, controller: str, spec_hash: str | None = None) -> tuple[dict[str, Any], Any, dict[str, Any] | None]:
    """Run one stored (sample, controller) of `db` again from its stored spec.

    Returns (the new row, its SimulationResult or None if it did not finish,
    the stored row or None).
    """
    with Store(db) as store:
        camp = store.campaign(spec_hash)
        stored = [r for r in store.rows(camp.spec_hash) if r["sample"] == sample and r["controller"] == controller]
    row, res = execute_with_result(camp.task(sample, controller))
    return row, res, (stored[0] if stored else None)
