"""Distributions of a campaign spec: the draws of one variable of one sample, a pure function of the seed."""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from ntsmc.errors import SpecError

DIST_KINDS = ("constant", "uniform", "normal", "loguniform", "choice")
# A truncated normal whose bounds hold less probability than this is almost surely a typo in the spec.
MIN_NORMAL_MASS = 1e-9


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
            from scipy.special import ndtri  # deferred: SciPy is slow to import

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
    from scipy.special import ndtr  # deferred: SciPy is slow to import

    return float(ndtr((d.low - d.mean) / d.std)), float(ndtr((d.high - d.mean) / d.std))


def is_number(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def finite_number(path: str, v: object, what: str = "a finite number") -> float:
    if not (is_number(v) and math.isfinite(float(v))):
        raise SpecError(f"{path} must be {what}, got {v!r}")
    return float(v)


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
        if not is_number(v) or math.isnan(v):
            return False
        above = v >= self.lo if self.lo_closed else v > self.lo
        below = v <= self.hi if self.hi_closed else v < self.hi
        # an infinite end of a distribution is fine where the domain is unbounded on that side
        return (
            above
            and below
            and (math.isfinite(v) or (v < 0 and self.lo == -math.inf) or (v > 0 and self.hi == math.inf))
        )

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


def _constant(path: str, v: object, what: str, inf: bool) -> float:
    """A constant's value: a finite number, or +inf where `inf` (a limit such as tau_max, as TOML's `inf`)."""
    if inf and is_number(v) and float(v) == math.inf:
        return math.inf
    return finite_number(path, v, what.replace("a finite number", "a finite number, inf") if inf else what)


def parse_dist(path: str, raw: Any, domain: Domain = REAL, *, inf: bool = False) -> Dist:
    """A Dist from its spec form (a bare value or a table with `dist`), checked against `domain`.

    inf: a constant may be +inf (a parameter whose range includes it, e.g. tau_max: no limit).
    Raises SpecError naming `path` and what is allowed.
    """
    if isinstance(raw, dict):
        d = _parse_dist_table(path, raw, domain, inf)
    elif domain.kind == "bool":
        if not isinstance(raw, bool):
            raise SpecError(f"{path} must be true, false or a choice table, got {raw!r}")
        d = Dist("constant", value=raw)
    else:
        d = Dist("constant", value=_constant(path, raw, "a finite number or a distribution table", inf))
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


def _parse_dist_table(path: str, raw: dict[str, Any], domain: Domain, inf: bool = False) -> Dist:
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
        return Dist("constant", value=_constant(f"{path}.value", v, "a finite number", inf))
    if kind == "choice":
        vals = raw["values"]
        if not (isinstance(vals, list) and vals):
            raise SpecError(f"{path}.values must be a non-empty list, got {vals!r}")
        if domain.kind == "bool":
            if not all(isinstance(v, bool) for v in vals):
                raise SpecError(f"{path}.values must be true/false values, got {vals!r}")
            values: tuple[Any, ...] = tuple(vals)
        else:
            values = tuple(finite_number(f"{path}.values[{i}]", v) for i, v in enumerate(vals))
        weights: tuple[float, ...] = ()
        if "weights" in raw:
            w = raw["weights"]
            if not (isinstance(w, list) and len(w) == len(values)):
                raise SpecError(f"{path}.weights must be a list of {len(values)} numbers (one per value), got {w!r}")
            weights = tuple(finite_number(f"{path}.weights[{i}]", x, "a finite number >= 0") for i, x in enumerate(w))
            if any(x < 0 for x in weights) or sum(weights) <= 0:
                raise SpecError(f"{path}.weights must be >= 0 with a positive sum, got {w!r}")
        return Dist("choice", values=values, weights=weights)
    if kind in ("uniform", "loguniform"):
        lo, hi = finite_number(f"{path}.low", raw["low"]), finite_number(f"{path}.high", raw["high"])
        if not lo < hi:
            raise SpecError(f"{path}: low must be < high, got low={lo!r} high={hi!r} (use a constant for one value)")
        if kind == "loguniform" and lo <= 0:
            raise SpecError(f"{path}: loguniform needs low > 0, got {lo!r}")
        return Dist(kind, low=lo, high=hi)
    mean = finite_number(f"{path}.mean", raw["mean"])
    std = finite_number(f"{path}.std", raw["std"], "a finite number > 0")
    if std <= 0:
        raise SpecError(f"{path}.std must be > 0, got {std!r}")
    lo = finite_number(f"{path}.low", raw["low"]) if "low" in raw else -math.inf
    hi = finite_number(f"{path}.high", raw["high"]) if "high" in raw else math.inf
    if not lo < hi:
        raise SpecError(f"{path}: low must be < high, got low={lo!r} high={hi!r}")
    d = Dist("normal", mean=mean, std=std, low=lo, high=hi)
    a, b = _normal_cdf_bounds(d)
    if b - a < MIN_NORMAL_MASS:
        raise SpecError(
            f"{path}: [low, high] = [{lo:g}, {hi:g}] holds almost none of normal(mean={mean:g}, std={std:g})"
        )
    return d


def stream(seed: int, index: int, name: str) -> np.random.Generator:
    """The stream of one variable of one sample: independent of every other variable and sample."""
    return np.random.default_rng([seed, index, zlib.crc32(name.encode())])
