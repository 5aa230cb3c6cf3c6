"""The tuning spec: which gains to search, over which robustness set, for which objectives and certificate.

A tuning spec (TOML, see examples/tune.toml)::

    name, law, model, seed, T, Ts, engine      # as a campaign spec's top level; model may be a user's plant,
                                               # {python = "file.py:Class"} (ntsmc.tuning.userplant)
    [robustness]                               # a campaign's [scenario] table: the population of plants
    samples = 64                               # ... and how many plants are drawn from it
    [gains]                                    # k1 = [2, 40]: searched in [2, 40]; k1 = 9: fixed;
                                               # k1 = "default": searched over the default range
    [objectives]                               # settling_time = "worst" | {quantile = 0.9}
    [certificate]                              # require = ["34", "theorem4"], and the bounds they need
    [criteria]                                 # optional: a campaign's pass criteria, every plant must pass
    [search]                                   # population, generations (NSGA-II)

Every candidate is evaluated on the same robustness set (the campaign draws of `seed`), so a
candidate's objectives are a pure function of its gains.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from ntsmc.campaign.spec import parse_criteria
from ntsmc.campaign.spec import parse_spec as parse_campaign
from ntsmc.config import read_document
from ntsmc.errors import ConfigError, SpecError
from ntsmc.gains import condition_id, evaluate
from ntsmc.registry import BOUNDS, CONDITION_KEYS, GAINS, LAW_NAMES, get_law, get_model
from ntsmc.tuning.userplant import UserPlant, UserRobustness, check_conditions, load_plant, parse_robustness

# The search range of a gain given as "default": the registry's range where it is bounded, else this factor
# around Table 1's value on the unbounded side (a decade would put most of the search where (34) fails).
DEFAULT_SPAN = 4.0
# How far inside an open end of the registry's range the search starts: a range (0, 1) is searched in
# [OPEN_END, 1 − OPEN_END] of its width, so that no candidate lands on the excluded end.
OPEN_END = 1e-3

OBJECTIVES: dict[str, str] = {
    "settling_time": "s: the time after which |e| ≤ 1e-3 rad on every joint (T if it never settles)",
    "rms_error": "rad: RMS tracking error of the worst joint after the transient (the metrics window)",
    "peak_torque": "N·m: max |τ| over the joints and the whole run",
    "chattering": "N·m/s: total variation of τ per second (the chattering index), worst joint",
    "control_effort": "N²·m²·s: ∫‖τ‖² dt, summed over the joints",
    "sign_reversals": "1: share of the torque sign reversals Δτ_k Δτ_{k+1} < 0 in the metrics window, worst joint",
}
_TOP = ("name", "description", "law", "model", "seed", "engine", "T", "Ts", "h")
_TABLES = ("robustness", "gains", "objectives", "certificate", "criteria", "search")
BOUND_KEYS = tuple(BOUNDS)  # delta, dbar, delta1, delta2, …: what the conditions assume of the perturbation


@dataclass(frozen=True)
class Objective:
    """One objective: the per-run metric and its aggregate over the robustness set (worst or a quantile)."""

    name: str
    quantile: float | None = None  # None: the worst case (the maximum over the plants)

    @property
    def label(self) -> str:
        return f"{self.name} ({'worst' if self.quantile is None else f'q{self.quantile:g}'})"

    def to_spec(self) -> Any:
        return "worst" if self.quantile is None else {"quantile": self.quantile}


@dataclass(frozen=True)
class TuneSpec:
    """A validated tuning spec."""

    name: str
    law: str
    model: str
    seed: int
    T: float
    Ts: float
    engine: str
    robustness: dict[str, Any]  # the campaign's [scenario] table, as given
    samples: int
    ranges: dict[str, tuple[float, float]]  # searched gains: (low, high), one value shared by every joint
    fixed: dict[str, Any]  # gains held at a value
    objectives: tuple[Objective, ...]
    require: tuple[str, ...]  # condition ids the certificate must carry
    bounds: dict[str, Any]  # delta, delta1, delta2, dbar, eps0 for the conditions
    criteria: dict[str, float] = field(default_factory=dict)
    population: int = 16
    generations: int = 6
    h: float | None = None
    description: str = ""
    reference: dict[str, float] = field(default_factory=dict)  # hypervolume reference point, per objective
    plant: UserPlant | None = None  # a user's plant (model = {python = "file.py:Class"}), else a registry model
    user_robustness: UserRobustness | None = None  # its robustness set (in place of the campaign's [scenario])

    @property
    def joints(self) -> int:
        """The plant's joint count."""
        return self.plant.n if self.plant is not None else get_model(self.model).n

    @property
    def simulates(self) -> bool:
        """Whether the certificate needs a run of the model's scenario (torque-run)."""
        return "torque-run" in self.require

    @property
    def names(self) -> tuple[str, ...]:
        """The searched gains, in the order of the search vector."""
        return tuple(self.ranges)

    def to_spec(self) -> dict[str, Any]:
        """The normalised spec (parse_spec(to_spec()) == self)."""
        out: dict[str, Any] = {
            "name": self.name,
            "description": self.description,
            "law": self.law,
            "model": self.model if self.plant is None else {"python": self.plant.text},
            "seed": self.seed,
            "engine": self.engine,
            "T": self.T,
            "Ts": self.Ts,
            "robustness": {
                "samples": self.samples,
                **(self.robustness if self.user_robustness is None else self.user_robustness.to_spec(self.joints)),
            },
            "gains": {**{k: list(v) for k, v in self.ranges.items()}, **self.fixed},
            "objectives": {
                o.name: (
                    o.to_spec()
                    if o.name not in self.reference
                    else {**({"quantile": o.quantile} if o.quantile is not None else {}), "ref": self.reference[o.name]}
                )
                for o in self.objectives
            },
            "certificate": {"require": list(self.require), **self.bounds},
            "criteria": dict(self.criteria),
            "search": {"population": self.population, "generations": self.generations},
        }
        if self.h is not None:
            out["h"] = self.h
        return out

    @property
    def spec_hash(self) -> str:
        """16 hex digits of SHA-256 over the normalised spec: the identity of a tuning run."""
        canon = json.dumps(self.to_spec(), sort_keys=True, separators=(",", ":"), default=str)
        return hashlib.sha256(canon.encode()).hexdigest()[:16]

    def gains_of(self, x: Any) -> dict[str, Any]:
        """The law's gains for the search vector x: the searched values (every joint alike) and the fixed ones."""
        g = dict(self.fixed)
        for name, v in zip(self.names, x, strict=True):
            g[name] = float(v)
        return g

    def campaign_spec(self, controllers: list[dict[str, Any]]) -> dict[str, Any]:
        """A campaign spec (ntsmc.campaign) running `controllers` on the robustness set."""
        spec: dict[str, Any] = {
            "name": f"tune-{self.name}",
            "samples": self.samples,
            "seed": self.seed,
            "engine": self.engine,
            "T": self.T,
            "Ts": self.Ts,
            "scenario": self.robustness,
            "controller": controllers,
            "criteria": self.criteria,
        }
        if self.model != "arm":
            spec["model"] = self.model
        if self.h is not None:
            spec["h"] = self.h
        return spec


def _check_keys(where: str, raw: Mapping[str, Any], allowed: tuple[str, ...]) -> None:
    unknown = sorted(set(raw) - set(allowed))
    if unknown:
        place = f"in [{where}]" if where else "at the top level"
        raise SpecError(f"unknown key(s) {', '.join(unknown)} {place}; allowed: {', '.join(allowed)}")


def _table(where: str, raw: Any) -> dict[str, Any]:
    if not isinstance(raw, dict):
        raise SpecError(f"[{where}] must be a table, got {raw!r}")
    return dict(raw)


def _int(where: str, v: Any, lo: int) -> int:
    if not (isinstance(v, int) and not isinstance(v, bool) and v >= lo):
        raise SpecError(f"{where} must be an integer >= {lo}, got {v!r}")
    return v


def _real(where: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise SpecError(f"{where} must be a finite number, got {v!r}")
    return float(v)


def default_range(key: str) -> tuple[float, float]:
    """The search range of `key` when the spec says "default" (DEFAULT_SPAN, OPEN_END)."""
    p = GAINS[key]
    if p.default is None or p.choices:
        raise SpecError(f"gains.{key} has no default range; give [low, high]")
    r = p.range
    lo = r.lo if math.isfinite(r.lo) and r.lo > 0 else p.default / DEFAULT_SPAN
    hi = r.hi if math.isfinite(r.hi) else p.default * DEFAULT_SPAN
    width = hi - lo
    if r.lo_open and lo == r.lo:
        lo += OPEN_END * width
    if r.hi_open and hi == r.hi:
        hi -= OPEN_END * width
    return (lo, hi)


def _parse_gains(law: str, raw: Mapping[str, Any], n: int) -> tuple[dict[str, tuple[float, float]], dict[str, Any]]:
    spec = get_law(law)
    _check_keys("gains", raw, spec.gains)
    ranges: dict[str, tuple[float, float]] = {}
    fixed: dict[str, Any] = {}
    for key, v in raw.items():
        where = f"gains.{key}"
        if v == "default":
            ranges[key] = default_range(key)
        elif isinstance(v, list) and len(v) == 2 and not GAINS[key].choices:
            lo, hi = _real(f"{where}[0]", v[0]), _real(f"{where}[1]", v[1])
            if not lo < hi:
                raise SpecError(f"{where} = [low, high] needs low < high, got {v!r}")
            for end in (lo, hi):
                if not GAINS[key].range.contains(end):
                    raise SpecError(f"{where}: {end:g} is outside the range of {key}: {GAINS[key].range.text()}")
            ranges[key] = (lo, hi)
        else:
            try:
                GAINS[key].coerce(v, n, where=f"{where}: ")
            except ValueError as exc:
                raise SpecError(
                    f'{exc} (a gain is [low, high] to search, "default" for its default range, or a fixed value)'
                ) from None
            fixed[key] = v
    if not ranges:
        raise SpecError('[gains] must name at least one gain to search: k1 = [low, high] or k1 = "default"')
    return ranges, fixed


def _parse_objectives(raw: Mapping[str, Any]) -> tuple[tuple[Objective, ...], dict[str, float]]:
    _check_keys("objectives", raw, tuple(OBJECTIVES))
    if not raw:
        raise SpecError(f"[objectives] must name at least one of {', '.join(OBJECTIVES)}")
    out: list[Objective] = []
    ref: dict[str, float] = {}
    for name, v in raw.items():
        where = f"objectives.{name}"
        q: float | None = None
        if isinstance(v, dict):
            _check_keys(where, v, ("quantile", "ref"))
            if "quantile" in v:
                q = _real(f"{where}.quantile", v["quantile"])
                if not 0.0 < q <= 1.0:
                    raise SpecError(f"{where}.quantile must be in (0, 1], got {v['quantile']!r}")
            if "ref" in v:
                ref[name] = _real(f"{where}.ref", v["ref"])
                if ref[name] <= 0:
                    raise SpecError(f"{where}.ref (the hypervolume reference) must be > 0, got {v['ref']!r}")
        elif v != "worst":
            raise SpecError(f'{where} must be "worst" or a table {{quantile = q, ref = r}}, got {v!r}')
        out.append(Objective(name, q))
    return tuple(out), ref


def _parse_certificate(raw: Mapping[str, Any]) -> tuple[tuple[str, ...], dict[str, Any]]:
    allowed = ("require", *BOUND_KEYS)
    _check_keys("certificate", raw, allowed)
    req = raw.get("require", [])
    if not (isinstance(req, list) and req and all(isinstance(r, str) for r in req)):
        raise SpecError(f'certificate.require must be a non-empty list of condition ids (e.g. ["34"]), got {req!r}')
    try:
        ids = tuple(dict.fromkeys(condition_id(r) for r in req))
    except ValueError as exc:
        raise SpecError(f"certificate.require: {exc}") from None
    bounds = {k: v for k, v in raw.items() if k != "require"}
    return ids, bounds


def parse_spec(data: Mapping[str, Any], base: str | Path | None = None) -> TuneSpec:
    """Validate a tuning spec (the table of a TOML file); SpecError names the offending key.

    `base`: the folder a user's plant file (model = {python = "file.py:Class"}) is relative to (the spec's).
    """
    data = dict(data)
    _check_keys("", data, _TOP + _TABLES)
    name = data.get("name", "tune")
    if not (isinstance(name, str) and name.strip()):
        raise SpecError(f"name must be a non-empty string, got {name!r}")
    law = data.get("law", "st-ntsmc")
    if law not in LAW_NAMES:
        raise SpecError(f"law must be one of {', '.join(LAW_NAMES)}; got {law!r}")
    model = data.get("model", "arm")
    plant: UserPlant | None = None
    try:
        if isinstance(model, dict):
            plant = load_plant(model, None if base is None else Path(base))
            model = f"python:{plant.text}"
        else:
            model = get_model(model).name
    except ValueError as exc:
        raise SpecError(str(exc)) from None
    seed = _int("seed", data.get("seed", 0), 0)
    rob = _table("robustness", data.get("robustness", {}))
    samples = _int("robustness.samples", rob.pop("samples", 64), 1)
    n = plant.n if plant is not None else get_model(model).n
    ranges, fixed = _parse_gains(law, _table("gains", data.get("gains", {})), n)
    objectives, reference = _parse_objectives(_table("objectives", data.get("objectives", {})))
    require, bounds = _parse_certificate(_table("certificate", data.get("certificate", {})))
    search = _table("search", data.get("search", {}))
    _check_keys("search", search, ("population", "generations"))
    spec = TuneSpec(
        name=name,
        description=str(data.get("description", "")),
        law=law,
        model=model,
        seed=seed,
        T=_real("T", data.get("T", 4.0)),
        Ts=_real("Ts", data.get("Ts", 1e-4)),
        h=None if data.get("h") is None else _real("h", data["h"]),
        engine=str(data.get("engine", "native" if plant is None else "python")),
        robustness=rob,
        samples=samples,
        ranges=ranges,
        fixed=fixed,
        objectives=objectives,
        reference=reference,
        require=require,
        bounds=bounds,
        criteria=_table("criteria", data.get("criteria", {})),
        population=_int("search.population", search.get("population", 16), 4),
        generations=_int("search.generations", search.get("generations", 6), 1),
    )
    if plant is not None:
        return _user_spec(spec, plant, rob)
    # the robustness set, the law's gains at their extremes and the criteria, as a campaign validates them
    probe = [{"name": "low", "law": law, "gains": {**fixed, **{k: r[0] for k, r in ranges.items()}}}]
    probe.append({"name": "high", "law": law, "gains": {**fixed, **{k: r[1] for k, r in ranges.items()}}})
    try:
        parse_campaign(spec.campaign_spec(probe))
    except SpecError as exc:
        raise SpecError(f"{exc} (in the campaign this spec runs: [robustness] is a campaign's [scenario])") from None
    try:  # the bounds and the required conditions, on the middle of the ranges
        middle = spec.gains_of([(a + b) / 2 for a, b in ranges.values()])
        evaluate(condition_inputs(spec, middle), model=model, require=list(require), run=spec.simulates)
    except ValueError as exc:
        raise SpecError(f"[certificate]: {exc}") from None
    return spec


def _user_spec(spec: TuneSpec, plant: UserPlant, rob: Mapping[str, Any]) -> TuneSpec:
    """The checks of a spec on a user's plant: the Python engine, its robustness set, criteria and certificate."""
    if spec.engine != "python":
        raise SpecError(f'engine: a user\'s plant runs on the Python engine (engine = "python"), got {spec.engine!r}')
    check_conditions(spec.require, spec.fixed)
    criteria = parse_criteria({"criteria": spec.criteria}, spec.T)
    user = parse_robustness(plant, rob)
    for key, v in (("T", spec.T), ("Ts", spec.Ts)):
        if not v > 0:
            raise SpecError(f"{key} must be > 0 s, got {v!r}")
    if spec.h is not None and not 0 < spec.h <= spec.Ts:
        raise SpecError(f"h (the plant's RK4 step) must be in (0, Ts] = (0, {spec.Ts:g}] s, got {spec.h!r}")
    out = dataclasses.replace(spec, plant=plant, user_robustness=user, robustness={}, criteria=criteria)
    try:  # the bounds and the required conditions, on the middle of the ranges
        middle = out.gains_of([(a + b) / 2 for a, b in out.ranges.values()])
        evaluate(condition_inputs(out, middle), joints=plant.n, require=list(out.require))
    except ValueError as exc:
        raise SpecError(f"[certificate]: {exc}") from None
    return out


def _condition_inputs(spec: TuneSpec, gains: Mapping[str, Any]) -> dict[str, Any]:
    """The inputs of ntsmc.gains.evaluate: the gains the conditions involve, the bounds and Ts."""
    p = {k: v for k, v in gains.items() if k in CONDITION_KEYS}
    for key in ("anti_windup", "discretisation"):
        if key in p and not isinstance(p[key], str):
            p[key] = GAINS[key].choice_name(GAINS[key].coerce(p[key]))  # type: ignore[arg-type]
    return {**p, **spec.bounds, "Ts": spec.Ts}


def condition_inputs(spec: TuneSpec, gains: Mapping[str, Any]) -> dict[str, Any]:
    """The inputs of ntsmc.gains.evaluate for a candidate: every gain of the law at its value (Table 1 where the
    spec neither searches nor fixes it), the certificate's bounds and Ts."""
    full = {**get_law(spec.law).defaults(), **gains}
    full = {k: (list(v) if isinstance(v, tuple) else v) for k, v in full.items()}
    return _condition_inputs(spec, full)


def load_spec(path: str | Path) -> TuneSpec:
    """Read and validate a tuning spec (TOML) through the one file reader (ntsmc.config)."""
    try:
        data = read_document(path, kinds=(".toml",))
    except ConfigError as exc:
        raise SpecError(str(exc)) from None
    return parse_spec(data, Path(path).parent)
