"""Exact decisions with z3 (nonlinear real arithmetic): a claim is proved when its negation is unsatisfiable."""

from __future__ import annotations

import time
from dataclasses import dataclass
from fractions import Fraction

import z3

TIMEOUT_MS = 30_000  # per query; every query of the suite is decided in well under a second


@dataclass(frozen=True)
class Decision:
    """z3's answer about a claim: 'proved', 'refuted' (with a counterexample) or 'unknown'."""

    status: str
    seconds: float
    counterexample: dict[str, float] | None = None

    def to_dict(self) -> dict[str, object]:
        d: dict[str, object] = {"status": self.status, "seconds": round(self.seconds, 4)}
        if self.counterexample is not None:
            d["witness" if self.status == "witness" else "counterexample"] = self.counterexample
        return d


def _value(v: z3.ExprRef) -> float:
    if z3.is_rational_value(v):
        return float(Fraction(v.numerator_as_long(), v.denominator_as_long()))
    if z3.is_algebraic_value(v):
        return float(Fraction(v.approx(20).as_fraction()))
    return float(str(v))


def decide(claim: z3.BoolRef, timeout_ms: int = TIMEOUT_MS) -> Decision:
    """Prove `claim` (implicitly ∀ over its free variables) or return a counterexample."""
    s = z3.Solver()
    s.set("timeout", timeout_ms)
    s.add(z3.Not(claim))
    t0 = time.perf_counter()
    r = s.check()
    dt = time.perf_counter() - t0
    if r == z3.unsat:
        return Decision("proved", dt)
    if r == z3.sat:
        m = s.model()
        return Decision("refuted", dt, {d.name(): _value(m[d]) for d in m.decls() if d.arity() == 0})
    return Decision("unknown", dt)


def find(condition: z3.BoolRef, timeout_ms: int = TIMEOUT_MS) -> Decision:
    """A witness of `condition` ('refuted' here means: a witness exists and is returned)."""
    s = z3.Solver()
    s.set("timeout", timeout_ms)
    s.add(condition)
    t0 = time.perf_counter()
    r = s.check()
    dt = time.perf_counter() - t0
    if r == z3.sat:
        m = s.model()
        return Decision("witness", dt, {d.name(): _value(m[d]) for d in m.decls() if d.arity() == 0})
    return Decision("none" if r == z3.unsat else "unknown", dt)


def quad(M: list[list[z3.ArithRef]], x: list[z3.ArithRef]) -> z3.ArithRef:
    """xᵀMx for a 2×2 (symmetric or not) matrix."""
    return sum(x[i] * M[i][j] * x[j] for i in range(2) for j in range(2))


def pd2(M: list[list[z3.ArithRef]]) -> z3.BoolRef:
    """Sylvester's criterion for a symmetric 2×2 matrix: M ≻ 0 ⟺ M₁₁ > 0 ∧ det M > 0."""
    return z3.And(M[0][0] > 0, M[0][0] * M[1][1] - M[0][1] * M[1][0] > 0)


def matmul(A: list[list[z3.ArithRef]], B: list[list[z3.ArithRef]]) -> list[list[z3.ArithRef]]:
    return [[A[i][0] * B[0][j] + A[i][1] * B[1][j] for j in range(2)] for i in range(2)]


def transpose(A: list[list[z3.ArithRef]]) -> list[list[z3.ArithRef]]:
    return [[A[0][0], A[1][0]], [A[0][1], A[1][1]]]
