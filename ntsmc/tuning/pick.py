"""Picking one point of the front: the knee, or the best in one objective subject to bounds on the others.

Rules (`ntsmc gains tune --pick RULE`):

* ``knee``: the point nearest the ideal point once each objective is scaled to [0, 1] over the front
  (0 the front's best value, 1 its worst; an objective constant over the front counts 0 everywhere);
* ``min:OBJ`` or ``min:OBJ,OTHER<=VALUE,…``: the least OBJ among the points whose other objectives are
  within the bounds (ties: the smaller of the next objectives, in the spec's order).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Sequence

import numpy as np

_BOUND = re.compile(r"^\s*([a-z_]+)\s*<=\s*([^\s]+)\s*$")


@dataclass(frozen=True)
class PickRule:
    """A parsed --pick rule: `knee`, or the objective to minimise and upper bounds on others."""

    kind: str  # "knee" or "min"
    objective: str | None = None
    bounds: tuple[tuple[str, float], ...] = ()

    def text(self) -> str:
        if self.kind == "knee":
            return "knee"
        return ",".join([f"min:{self.objective}", *(f"{k}<={v:g}" for k, v in self.bounds)])


def parse_rule(text: str, objectives: Sequence[str]) -> PickRule:
    """A PickRule from its text; ValueError naming what is wrong and what is allowed."""
    t = text.strip()
    if t == "knee":
        return PickRule("knee")
    allowed = f'"knee" or "min:OBJ[,OBJ<=VALUE…]" with OBJ one of {", ".join(objectives)}'
    parts = [p for p in t.split(",")]
    head = parts[0].strip()
    if not head.startswith("min:"):
        raise ValueError(f"--pick {text!r} is not a rule; give {allowed}")
    obj = head[4:].strip()
    if obj not in objectives:
        raise ValueError(f"--pick: {obj!r} is not an objective of this spec; give {allowed}")
    bounds = []
    for p in parts[1:]:
        m = _BOUND.match(p)
        if m is None or m.group(1) not in objectives:
            raise ValueError(f"--pick: {p.strip()!r} is not a bound OBJ<=VALUE; give {allowed}")
        try:
            v = float(m.group(2))
        except ValueError:
            raise ValueError(f"--pick: the bound {p.strip()!r} needs a number after <=") from None
        if not math.isfinite(v):
            raise ValueError(f"--pick: the bound {p.strip()!r} must be a finite number")
        bounds.append((m.group(1), v))
    return PickRule("min", obj, tuple(bounds))


def pick(rule: PickRule, points: Sequence[Sequence[float]], objectives: Sequence[str]) -> int:
    """The index (into points, one row of objective values per front point) the rule picks.

    ValueError when no point meets the bounds, naming the best value each bound's objective reaches.
    """
    if not points:
        raise ValueError("the front is empty: no candidate was certified and robust; widen the ranges or the budget")
    F = np.asarray(points, dtype=float)
    if rule.kind == "knee":
        lo, hi = F.min(axis=0), F.max(axis=0)
        span = np.where(hi > lo, hi - lo, 1.0)
        d = np.linalg.norm((F - lo) / span, axis=1)
        return int(np.argmin(d))  # the first of equal distances: a deterministic choice
    col = {o: i for i, o in enumerate(objectives)}
    ok = np.ones(len(F), dtype=bool)
    for name, v in rule.bounds:
        ok &= F[:, col[name]] <= v
    if not ok.any():
        best = ", ".join(f"{name} ≥ {F[:, col[name]].min():.6g}" for name, _ in rule.bounds)
        raise ValueError(f"--pick {rule.text()}: no front point meets the bounds (the front reaches {best})")
    order = [col[rule.objective or objectives[0]]] + [i for i in range(F.shape[1]) if i != col[rule.objective or ""]]
    idx = [i for i in np.lexsort([F[:, j] for j in reversed(order)]) if ok[i]]
    return int(idx[0])
