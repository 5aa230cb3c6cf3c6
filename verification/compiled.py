"""CasADi SX functions translated into plain Python, for inner loops of ODE integrations.

A CasADi ``Function`` call from Python costs about 40 µs (argument conversion, the SX virtual
machine, the result as a DM), which dominates an integration that calls a right-hand side
100,000 times. `scalar_function` translates the function's SX algorithm, instruction by
instruction, into the source of a Python function on floats: the same operations in the same
order, each evaluated by the same C library routine (``pow``, ``exp``, ``sqrt``, …) as CasADi's
virtual machine, so that the values are the same bits (`agreement` measures it; theorem4-bound
records it as a guarantee). Where Python raises and C returns inf or NaN (1/0, log 0, pow or sqrt
of a negative, exp overflow), that point is evaluated by CasADi itself. A function with an
operation the translation does not know is refused (ValueError).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ntsmc.verification.symbolic import Array

# CasADi operation code -> Python expression template over the operands {0}, {1}, as CasADi's
# calculus.h evaluates them (OP_SQ is x*x, OP_TWICE 2*x, OP_INV 1/x; pow, exp, … the C library's)
_UNARY = {
    ca.OP_NEG: "-{0}",
    ca.OP_SQ: "{0}*{0}",
    ca.OP_TWICE: "2.0*{0}",
    ca.OP_INV: "1.0/{0}",
    ca.OP_EXP: "_exp({0})",
    ca.OP_LOG: "_log({0})",
    ca.OP_SQRT: "_sqrt({0})",
    ca.OP_SIN: "_sin({0})",
    ca.OP_COS: "_cos({0})",
    ca.OP_TAN: "_tan({0})",
    ca.OP_FABS: "_fabs({0})",
    ca.OP_ASSIGN: "{0}",
    ca.OP_SIGN: "_sign({0})",
}
_BINARY = {
    ca.OP_ADD: "{0}+{1}",
    ca.OP_SUB: "{0}-{1}",
    ca.OP_MUL: "{0}*{1}",
    ca.OP_DIV: "{0}/{1}",
    ca.OP_POW: "_pow({0},{1})",
    ca.OP_CONSTPOW: "_pow({0},{1})",
    ca.OP_FMIN: "_fmin({0},{1})",
    ca.OP_FMAX: "_fmax({0},{1})",
}


def _sign(x: float) -> float:
    return 1.0 if x > 0 else -1.0 if x < 0 else 0.0 if x == 0 else math.nan


def _fmin(x: float, y: float) -> float:  # C's fmin: a NaN operand yields the other operand
    return y if x != x else x if y != y else min(x, y)


def _fmax(x: float, y: float) -> float:
    return y if x != x else x if y != y else max(x, y)


_NAMESPACE = {
    "_exp": math.exp,
    "_log": math.log,
    "_sqrt": math.sqrt,
    "_sin": math.sin,
    "_cos": math.cos,
    "_tan": math.tan,
    "_fabs": math.fabs,
    "_sign": _sign,
    "_pow": math.pow,
    "_fmin": _fmin,
    "_fmax": _fmax,
}


@dataclass(frozen=True)
class ScalarFunction:
    """A translated CasADi function: `raw` maps flat float lists (one per input, its nonzeros in CasADi's
    column-major order) to a tuple of flat float lists (one per output); `__call__` takes and returns arrays."""

    name: str
    raw: Callable[..., tuple[list[float], ...]]
    source: str
    out_shapes: tuple[tuple[int, int], ...]
    out_dense: tuple[bool, ...]
    out_triplets: tuple[tuple[list[int], list[int]], ...]

    def __call__(self, *args: object) -> list[Array]:
        flat = [np.asarray(a, dtype=float).ravel(order="F").tolist() for a in args]
        return [self.dense_output(k, v) for k, v in enumerate(self.raw(*flat))]

    def dense_output(self, k: int, nz: list[float]) -> Array:
        """Output k as a dense array from its flat nonzeros (as `raw` returns them)."""
        rows, cols = self.out_shapes[k]
        if self.out_dense[k]:
            return np.array(nz, dtype=float).reshape((rows, cols), order="F")
        out = np.zeros((rows, cols))
        r, c = self.out_triplets[k]
        out[r, c] = nz
        return out


def scalar_function(fn: ca.Function) -> ScalarFunction:
    """The SX function `fn` as Python source on floats (ValueError for an operation it does not translate)."""
    if not fn.is_a("SXFunction"):
        raise ValueError(f"{fn.name()}: only SX functions are translated, not {fn.class_name()}")
    for k in range(fn.n_in()):
        if not fn.sparsity_in(k).is_dense():
            raise ValueError(f"{fn.name()}: input {k} is sparse; only dense inputs are translated")
    params = ", ".join(f"i{k}" for k in range(fn.n_in()))
    lines = [f"def {fn.name()}({params}):", "    try:"]
    out_expr: list[list[str]] = [["0.0"] * fn.sparsity_out(k).nnz() for k in range(fn.n_out())]
    for k in range(fn.n_instructions()):
        op = fn.instruction_id(k)
        if op == ca.OP_INPUT:
            (o,) = fn.instruction_output(k)
            i, nz = fn.instruction_input(k)
            lines.append(f"        w{o} = i{i}[{nz}]")
        elif op == ca.OP_OUTPUT:
            (w,) = fn.instruction_input(k)
            o, nz = fn.instruction_output(k)
            # an output slot is read from a work variable that later instructions may overwrite: copy it now
            lines.append(f"        o{o}_{nz} = w{w}")
            out_expr[o][nz] = f"o{o}_{nz}"
        elif op == ca.OP_CONST:
            (o,) = fn.instruction_output(k)
            lines.append(f"        w{o} = {float(fn.instruction_constant(k))!r}")
        elif op in _UNARY or op in _BINARY:
            (o,) = fn.instruction_output(k)
            args = [f"w{a}" for a in fn.instruction_input(k)]
            lines.append(f"        w{o} = " + (_UNARY.get(op) or _BINARY[op]).format(*args))
        else:
            raise ValueError(f"{fn.name()}: CasADi operation {op} is not translated")
    # Python raises where C returns inf or NaN (1/0, pow or sqrt of a negative, exp overflow): such a
    # point is evaluated by CasADi itself
    lines += [
        "    except (ArithmeticError, ValueError):",
        f"        return _fallback({params})",
        "    return (" + "".join(f"[{', '.join(e)}], " for e in out_expr) + ")",
    ]
    source = "\n".join(lines) + "\n"
    shapes_in = [(fn.sparsity_in(k).size1(), fn.sparsity_in(k).size2()) for k in range(fn.n_in())]

    def _fallback(*flat: list[float]) -> tuple[list[float], ...]:
        args = [np.array(v, dtype=float).reshape(shape, order="F") for v, shape in zip(flat, shapes_in)]
        res = fn(*args)
        res = res if isinstance(res, (list, tuple)) else [res]
        return tuple(ca.DM(r).nonzeros() for r in res)

    ns = dict(_NAMESPACE, _fallback=_fallback)
    exec(compile(source, f"<casadi {fn.name()}>", "exec"), ns)  # noqa: S102 - source generated above
    sp = [fn.sparsity_out(k) for k in range(fn.n_out())]
    return ScalarFunction(
        name=fn.name(),
        raw=ns[fn.name()],
        source=source,
        out_shapes=tuple((s.size1(), s.size2()) for s in sp),
        out_dense=tuple(s.is_dense() for s in sp),
        out_triplets=tuple(tuple(s.get_triplet()) for s in sp),  # type: ignore[misc]
    )


def agreement(fn: ca.Function, compiled: ScalarFunction, points: Sequence[Sequence[object]]) -> float:
    """Largest |compiled − CasADi| relative to |CasADi| over the given argument tuples (0.0: the same bits
    everywhere); NaN in the same places counts as agreement, NaN in one of them as inf."""
    worst = 0.0
    for args in points:
        ref = [np.asarray(r, dtype=float) for r in fn(*args)] if fn.n_out() > 1 else [np.asarray(fn(*args))]
        got = compiled(*args)
        for a, b in zip(ref, got):
            a = a.reshape(b.shape)
            nan_a, nan_b = np.isnan(a), np.isnan(b)
            if np.any(nan_a != nan_b):
                return math.inf
            ok = ~nan_a
            if not np.array_equal(a[ok], b[ok]):
                rel = np.abs(a[ok] - b[ok]) / np.maximum(np.abs(a[ok]), np.finfo(float).tiny)
                worst = max(worst, float(rel.max()))
    return worst
