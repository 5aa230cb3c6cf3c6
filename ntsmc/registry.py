"""The single source of truth for every name, id, range, default and unit that ntsmc shares.

The Python oracle (ntsmc.laws), the native engine (ntsmc.native), the FMUs' start
values, the command line, the one file reader (ntsmc.config), campaign specs,
`gains check` and the verification suite take their names, ranges and defaults from
here. The C core (fmu_src/core) and the two modelDescription.xml files are an
independent copy that tests/test_registry.py checks against this module, so a renamed
or re-ranged gain fails a test, not a user.

Names are the paper's symbols at every boundary a user sees (CLI flags, TOML/JSON keys,
FMI variables, messages): `lambda`, `beta1`, `k1`, … Inside Python, where `lambda` is
reserved, the keyword is `lam`; `python_kwargs` is the one place that converts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Mapping, Sequence

Shape = Literal["joint", "scalar"]
N_JOINTS = 2  # the two-link arm (47); the laws themselves are stated for any n


@dataclass(frozen=True)
class Range:
    """An interval of allowed real values; `text` is the phrase the C core's messages use too."""

    lo: float
    hi: float = math.inf
    lo_open: bool = True
    hi_open: bool = True

    def contains(self, v: float) -> bool:
        """Whether the number v lies in the interval (infinite only as the closed end hi = +inf)."""
        if not math.isfinite(v) and not (v == self.hi and not self.hi_open):
            return False
        ok_lo = v > self.lo if self.lo_open else v >= self.lo
        ok_hi = v < self.hi if self.hi_open else v <= self.hi
        return ok_lo and ok_hi

    @property
    def text(self) -> str:
        """'must be finite and > 0', 'must be in (0, 1)', …"""
        if math.isinf(self.hi) and not self.hi_open:
            return f"must be {'>' if self.lo_open else '>='} {_g(self.lo)} or inf (no limit)"
        if math.isinf(self.hi):
            return f"must be finite and {'>' if self.lo_open else '>='} {_g(self.lo)}"
        lb, rb = ("(" if self.lo_open else "["), (")" if self.hi_open else "]")
        return f"must be in {lb}{_g(self.lo)}, {_g(self.hi)}{rb}"


def _g(x: float) -> str:
    return f"{x:g}"


POSITIVE = Range(0.0)
NON_NEGATIVE = Range(0.0, lo_open=False)
OPEN_UNIT = Range(0.0, 1.0)
OPEN_1_2 = Range(1.0, 2.0)
POSITIVE_OR_INF = Range(0.0, math.inf, hi_open=False)  # a limit: +inf means none


@dataclass(frozen=True)
class Param:
    """One real parameter: a law's gain, an arm parameter or a bound of a gain condition.

    `key` is its name at every boundary; `attr` its Python keyword (differs only for λ);
    `shape` 'joint' means one value per joint (a scalar broadcasts), 'scalar' one value.
    `default` is Table 1's value where the paper gives one (None: no default, e.g. a
    perturbation bound). `equation` cites the paper.
    """

    key: str
    symbol: str
    shape: Shape
    range: Range
    default: float | None
    unit: str
    equation: str
    description: str
    attr: str = ""
    choices: tuple[str, ...] = ()  # a choice: its value is the index of one of these names

    def choice_name(self, code: float) -> str:
        """The name of a choice's code: 1.0 → 'implicit'."""
        return self.choices[int(code)]

    @property
    def py(self) -> str:
        """The Python keyword."""
        return self.attr or self.key

    def fmi_names(self, n: int = N_JOINTS) -> list[str]:
        """The FMU variable names: `k1[1]`, `k1[2]` for a per-joint gain, `alpha` for a scalar."""
        return [f"{self.key}[{i + 1}]" for i in range(n)] if self.shape == "joint" else [self.key]

    def coerce(self, value: object, n: int = N_JOINTS, *, where: str = "") -> float | tuple[float, ...]:
        """The validated value: a float (scalar shape) or n floats (joint shape; a scalar broadcasts).

        Strict about types: a bool or a string is never a number. ValueError with a
        one-line message naming the parameter, the value and what is allowed.
        """
        name = f"{where}{self.key}"
        if self.choices:
            return self._choice(name, value)
        if self.shape == "scalar":
            v = _real(name, value, f"a number that {self.range.text}")
            if not self.range.contains(v):
                raise ValueError(f"{name} = {_show(value)} is invalid: {self.key} {self.range.text}")
            return v
        items = list(value) if isinstance(value, (list, tuple)) else None
        if items is None and hasattr(value, "tolist") and not isinstance(value, (str, bytes)):
            listed = value.tolist()  # a numpy array or scalar
            items = listed if isinstance(listed, list) else None
            value = listed if items is None else value
        if items is None:
            v = _real(name, value, f"a number or {n} numbers (one per joint)")
            vals = (v,) * n
        else:
            if len(items) != n:
                raise ValueError(
                    f"{name} must be a number or {n} numbers (one per joint), got {len(items)}: {_show(value)}"
                )
            vals = tuple(_real(f"{name}[{i + 1}]", x, "a number") for i, x in enumerate(items))
        for i, v in enumerate(vals):
            if not self.range.contains(v):
                sub = f"{name}[{i + 1}]" if items is not None else name
                shown = items[i] if items is not None else value
                raise ValueError(f"{sub} = {_show(shown)} is invalid: {self.key} {self.range.text}")
        return vals

    def _choice(self, name: str, value: object) -> float:
        """A choice by name ('implicit') or by its integer code (1): the code as a float."""
        allowed = f"one of {', '.join(self.choices)} (or its code 0..{len(self.choices) - 1})"
        if isinstance(value, str) and value in self.choices:
            return float(self.choices.index(value))
        if not isinstance(value, (bool, str)) and (isinstance(value, (int, float)) or _is_np_number(value)):
            v = float(value)  # type: ignore[arg-type]
            if v.is_integer() and 0 <= v < len(self.choices):
                return v
        raise ValueError(f"{name} = {_show(value)} is invalid: {self.key} must be {allowed}")


def _real(name: str, value: object, allowed: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) and not _is_np_number(value):
        raise ValueError(f"{name} must be {allowed}, got {_show(value)}")
    try:
        return float(value)
    except OverflowError:  # an int beyond any double (a JSON or TOML integer of hundreds of digits)
        raise ValueError(f"{name} must be {allowed}, got {huge_int(value)}") from None


def allows_inf(key: str) -> bool:
    """Whether gain `key` takes +inf (its range includes it: a limit such as tau_max, where inf is none)."""
    return key in GAINS and not GAINS[key].choices and GAINS[key].range.contains(math.inf)


def huge_int(value: object) -> str:
    """'an integer of about 400 digits': an int too large for a double (str() of it may itself be refused)."""
    bits = value.bit_length() if isinstance(value, int) else 0
    return f"an integer of about {int(bits * 0.30103) + 1} digits"


def _is_np_number(value: object) -> bool:
    import numpy as np  # deferred: the registry module imports nothing heavy

    return isinstance(value, (np.integer, np.floating))


def _show(value: object) -> str:
    """A value as the user wrote it: 9.81, not 9.8100000000000005 nor np.float64(9.81)."""
    import numpy as np  # deferred: the registry module imports nothing heavy

    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_show(x) for x in value) + "]"
    if value is None or isinstance(value, (bool, str, bytes)):
        return repr(value)
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        x = float(value)
        return f"{x:.17g}" if float(f"{x:.15g}") != x else f"{x:.15g}"
    return str(value)


def _table(*params: Param) -> dict[str, Param]:
    return {p.key: p for p in params}


def _p(
    key: str,
    symbol: str,
    shape: Shape,
    rng: Range,
    default: float | None,
    unit: str,
    eq: str,
    desc: str,
    attr: str = "",
    choices: tuple[str, ...] = (),
) -> Param:
    return Param(key, symbol, shape, rng, default, unit, eq, desc, attr, choices)


# The actuator options (docs/equations.md, "Actuator limits", "Implicit discretisation"): the names of
# the choices, whose index is the value everywhere a number is stored (C enum, FMU enumeration parameter)
ANTI_WINDUP: tuple[str, ...] = ("none", "conditioned")
DISCRETISATION: tuple[str, ...] = ("explicit", "implicit")


# ----------------------------------------------------------------------------- gains
GAINS: dict[str, Param] = _table(
    _p("beta1", "β₁", "joint", POSITIVE, 12.0, "1/s", "(3)", "surface linear gain"),
    _p("beta2", "β₂", "joint", POSITIVE, 10.0, "", "(3)", "surface terminal gain"),
    _p("alpha", "α", "scalar", OPEN_UNIT, 0.3, "", "(3)", "surface exponent"),
    _p("lambda", "λ", "scalar", POSITIVE, 3.0, "1/s", "(3)", "decay rate of the terminal term e^(−λt)", attr="lam"),
    _p(
        "eps_guard",
        "ε_g",
        "scalar",
        POSITIVE,
        1e-9,
        "rad",
        "(3)",
        "error norm below which (εᵀε)^(−α) is frozen (the guard at ε = 0)",
    ),
    _p("k1", "k₁", "joint", POSITIVE, 9.0, "", "(30)", "super-twisting gain"),
    _p("k2", "k₂", "joint", POSITIVE, 5.0, "rad/s3", "(30)", "super-twisting integral gain"),
    _p("eta", "η", "joint", POSITIVE, 15.0, "rad/s2", "(20)", "switching gain (not in Table 1: ntsmc's default)"),
    _p(
        "boundary_layer",
        "φ_b",
        "scalar",
        POSITIVE,
        0.05,
        "rad/s",
        "(20), Remark 8",
        "boundary layer of sat and smooth switching",
    ),
    _p("beta", "β", "joint", POSITIVE, 10.0, "", "(52)", "C-TSMC surface gain"),
    _p("eta1", "η₁", "joint", POSITIVE, 25.0, "1/s2", "(52)", "C-TSMC linear reaching gain"),
    _p("eta2", "η₂", "joint", POSITIVE, 45.0, "", "(52)", "C-TSMC power reaching gain"),
    _p("gamma", "γ", "scalar", OPEN_1_2, 1.5, "", "(52)", "C-TSMC surface exponent"),
    _p("phi", "φ", "scalar", OPEN_UNIT, 0.3, "", "(52)", "C-TSMC reaching exponent"),
    _p(
        "tau_max",
        "τmax",
        "joint",
        POSITIVE_OR_INF,
        math.inf,
        "N.m",
        "(47)",
        "actuator limit: the applied torque is clamped to [−τmax, τmax] (inf: no limit)",
    ),
    _p(
        "anti_windup",
        "aw",
        "scalar",
        Range(0.0, len(ANTI_WINDUP) - 1.0, lo_open=False, hi_open=False),
        1.0,
        "",
        "(30)",
        "what z does while the torque saturates: none (plain saturation) or conditioned (0 none, 1 conditioned)",
        choices=ANTI_WINDUP,
    ),
    _p(
        "discretisation",
        "disc",
        "scalar",
        Range(0.0, len(DISCRETISATION) - 1.0, lo_open=False, hi_open=False),
        0.0,
        "",
        "(20), (30)",
        "sampled form of the switching term: explicit (forward Euler) or implicit (0 explicit, 1 implicit)",
        choices=DISCRETISATION,
    ),
)
ACTUATOR_GAINS = ("tau_max",)

SURFACE_GAINS = ("beta1", "beta2", "alpha", "lambda", "eps_guard")


@dataclass(frozen=True)
class Law:
    """A control law: its name (CLI, specs), id (C enum, FMU parameter `law`), family and gains."""

    name: str
    id: int
    title: str
    family: Literal["st-ntsmc", "ntsmc", "c-tsmc"]
    equations: str
    gains: tuple[str, ...]
    switching: str | None = None  # NTSMC's ψ of (20): sign, sat or smooth

    def defaults(self) -> dict[str, float | tuple[float, ...]]:
        """Every gain of the law at its default (Table 1), by boundary key."""
        return {k: GAINS[k].coerce(GAINS[k].default) for k in self.gains}


LAWS: tuple[Law, ...] = (
    Law(
        "st-ntsmc",
        0,
        "ST-NTSMC",
        "st-ntsmc",
        "(28)-(30)",
        SURFACE_GAINS + ("k1", "k2") + ACTUATOR_GAINS + ("anti_windup", "discretisation"),
    ),
    Law(
        "ntsmc-sign",
        1,
        "NTSMC sign",
        "ntsmc",
        "(20)",
        SURFACE_GAINS + ("eta", "boundary_layer") + ACTUATOR_GAINS + ("discretisation",),
        "sign",
    ),
    Law(
        "ntsmc-sat", 2, "NTSMC sat", "ntsmc", "(20)", SURFACE_GAINS + ("eta", "boundary_layer") + ACTUATOR_GAINS, "sat"
    ),
    Law(
        "ntsmc-smooth",
        3,
        "NTSMC smooth",
        "ntsmc",
        "(20), Remark 8",
        SURFACE_GAINS + ("eta", "boundary_layer") + ACTUATOR_GAINS,
        "smooth",
    ),
    Law("c-tsmc", 4, "C-TSMC", "c-tsmc", "(52)", ("beta", "eta1", "eta2", "gamma", "phi") + ACTUATOR_GAINS),
)
LAW_NAMES: tuple[str, ...] = tuple(law.name for law in LAWS)
LAW_IDS: dict[str, int] = {law.name: law.id for law in LAWS}
_LAWS_BY_NAME: dict[str, Law] = {law.name: law for law in LAWS}


def get_law(name: str | Law) -> Law:
    """The law called `name` (a Law already looked up: itself); ValueError listing the laws otherwise.

    One dictionary look-up: a command resolves its law once and hands the Law on, and the functions that take
    a name or a Law (law_gains, make_law, provenance, native.law_params) resolve it here at no cost.
    """
    if isinstance(name, Law):
        return name
    law = _LAWS_BY_NAME.get(name) if isinstance(name, str) else None
    if law is None:
        raise ValueError(f"law must be one of {', '.join(LAW_NAMES)}; got {_show(name)}")
    return law


def law_gains(
    law: str | Law, gains: Mapping[str, object] | None, n: int = N_JOINTS, *, where: str = ""
) -> dict[str, float | tuple[float, ...]]:
    """The user's gains for `law`, validated and shaped (boundary keys, no defaults filled in).

    ValueError for a key the law does not take (naming the ones it takes) or a bad value.
    """
    spec = get_law(law)
    out: dict[str, float | tuple[float, ...]] = {}
    for key, value in (gains or {}).items():
        if key not in spec.gains:
            hint = " (λ is spelled lambda)" if key == "lam" else ""
            raise ValueError(f"{where}{key} is not a gain of {spec.name}{hint}; its gains are {', '.join(spec.gains)}")
        out[key] = GAINS[key].coerce(value, n, where=where)
    return out


def python_kwargs(gains: Mapping[str, object]) -> dict[str, object]:
    """Boundary keys → the Python laws' keywords (`lambda` → `lam`): the one conversion."""
    return {GAINS[k].py if k in GAINS else k: v for k, v in gains.items()}


# ---------------------------------------------------------------- arm and scenario
ARM_PARAMS: dict[str, Param] = _table(
    _p("m1", "m₁", "scalar", POSITIVE, 1.0, "kg", "(48)", "mass of link 1"),
    _p("m2", "m₂", "scalar", POSITIVE, 1.0, "kg", "(48)", "mass of link 2"),
    _p("l1", "l₁", "scalar", POSITIVE, 1.0, "m", "(48)", "length of link 1"),
    _p("l2", "l₂", "scalar", POSITIVE, 1.0, "m", "(48)", "length of link 2"),
    _p("g", "g", "scalar", NON_NEGATIVE, 9.81, "m/s2", "(48)", "gravity"),
)
ARM_KEYS: tuple[str, ...] = tuple(ARM_PARAMS)

# (51): the paper's initial state; (49) as printed
Q0_PAPER = (1.3, 0.3)  # rad
QDOT0_PAPER = (0.0, 0.0)  # rad/s
DISTURBANCE_AMPLITUDE = 0.2  # N·m, (49)
DISTURBANCE_FREQUENCY = 1.0  # rad/s of joint 1 (joint 2 at twice it), (49)
MISMATCH_PAYLOAD = 0.5  # kg at the tip of link 2 in the `mismatch` scenario: +50 % on m2

TERMS49: dict[str, Param] = _table(
    _p("friction_scale", "k_F", "scalar", NON_NEGATIVE, 1.0, "", "(49)", "scale of the friction F"),
    _p(
        "disturbance_amplitude",
        "A_d",
        "scalar",
        NON_NEGATIVE,
        DISTURBANCE_AMPLITUDE,
        "N.m",
        "(49)",
        "amplitude of the disturbance τ_d",
    ),
    _p(
        "disturbance_frequency",
        "ω_d",
        "scalar",
        POSITIVE,
        DISTURBANCE_FREQUENCY,
        "rad/s",
        "(49)",
        "frequency of τ_d (joint 2 at twice it)",
    ),
)

# ------------------------------------------------------------ the plants beyond the arm
N_MAX_PLANT = 8  # the largest chain: the C core's plant arrays are this long (fmu_src/core/ntsmc_plants.h)

SERVO_PARAMS: dict[str, Param] = _table(
    _p("J_m", "J_m", "scalar", POSITIVE, 1e-5, "kg.m2", "servo", "rotor inertia of the motor"),
    _p("N", "N", "scalar", POSITIVE, 20.0, "", "servo", "gear ratio (motor turns per load turn)"),
    _p("J_l", "J_l", "scalar", POSITIVE, 0.01, "kg.m2", "servo", "inertia of the load"),
    _p("b", "b", "scalar", NON_NEGATIVE, 0.02, "N.m.s/rad", "servo", "viscous friction at the load"),
    _p("tau_c", "τ_c", "scalar", NON_NEGATIVE, 0.05, "N.m", "servo", "Coulomb friction at the load (unmodelled)"),
    _p("v_s", "v_s", "scalar", POSITIVE, 0.05, "rad/s", "servo", "velocity scale of the smoothed Coulomb tanh(q̇/v_s)"),
    _p("m_l", "m_l", "scalar", NON_NEGATIVE, 0.2, "kg", "servo", "point mass of the load"),
    _p("r", "r", "scalar", NON_NEGATIVE, 0.1, "m", "servo", "radius of the load's mass (q = 0 hangs down)"),
    _p("g", "g", "scalar", NON_NEGATIVE, 9.81, "m/s2", "servo", "gravity"),
)

CHAIN_PARAMS: dict[str, Param] = _table(
    _p("m", "mᵢ", "joint", POSITIVE, 1.0, "kg", "chain", "point mass at the end of link i"),
    _p("l", "lᵢ", "joint", POSITIVE, 1.0, "m", "chain", "length of link i"),
    _p("g", "g", "scalar", NON_NEGATIVE, 9.81, "m/s2", "chain", "gravity"),
    _p("b", "bᵢ", "joint", NON_NEGATIVE, 0.1, "N.m.s/rad", "chain", "viscous friction of joint i (unmodelled)"),
)


@dataclass(frozen=True)
class Model:
    """A plant model the closed loop runs on: its joint count, parameters and default scenario.

    `params` is its parameter table (ARM_PARAMS, SERVO_PARAMS, CHAIN_PARAMS); the reference is
    q_d,i = offset_i + amplitude_i sin(omega t + phase_i); `gains` are the defaults this model
    runs with where they differ from Table 1 (a key applies to the laws that take it).
    """

    name: str
    kind: Literal["arm", "servo", "chain"]
    n: int
    title: str
    q0: tuple[float, ...]
    qdot0: tuple[float, ...]
    offset: tuple[float, ...]
    amplitude: tuple[float, ...]
    omega: float
    phase: tuple[float, ...]
    T: float
    Ts: float
    gains: tuple[tuple[str, float], ...] = ()

    @property
    def params(self) -> dict[str, Param]:
        return {"arm": ARM_PARAMS, "servo": SERVO_PARAMS, "chain": CHAIN_PARAMS}[self.kind]

    def default_gains(self, law: "Law") -> dict[str, float | tuple[float, ...]]:
        """This model's gain defaults for `law` (only the keys the law takes), validated for n joints."""
        return {k: GAINS[k].coerce(v, self.n) for k, v in self.gains if k in law.gains}


def _chain_model(n: int) -> Model:
    # link 1 near 1 rad, the others near 0.5 rad; the phases alternate as in (50); q(0) 0.2 rad off
    offset = (1.0,) + (0.5,) * (n - 1)
    phase = tuple(0.0 if i % 2 == 0 else -0.5 * math.pi for i in range(n))
    return Model(
        f"chain{n}",
        "chain",
        n,
        f"{n}-link planar chain",
        q0=tuple(o + 0.2 for o in offset),
        qdot0=(0.0,) * n,
        offset=offset,
        amplitude=(0.2,) * n,
        omega=0.5 * math.pi,
        phase=phase,
        T=5.0,
        Ts=1e-3,
    )


MODELS: tuple[Model, ...] = (
    Model(
        "arm",
        "arm",
        2,
        "two-link arm (47)-(49)",
        q0=Q0_PAPER,
        qdot0=QDOT0_PAPER,
        offset=(1.0, 1.0),  # (50)
        amplitude=(0.2, 0.2),
        omega=0.5 * math.pi,
        phase=(0.0, -0.5 * math.pi),
        T=10.0,
        Ts=1e-4,
    ),
    Model(
        "servo",
        "servo",
        1,
        "one-joint servo (motor, gear, load)",
        q0=(0.3,),
        qdot0=(0.0,),
        offset=(0.0,),
        amplitude=(0.5,),
        omega=0.5 * math.pi,
        phase=(0.0,),
        T=5.0,
        Ts=1e-4,
        # k2 above the ~88 rad/s³ the smoothed Coulomb term changes at on each reversal (docs/equations.md)
        gains=(("k1", 20.0), ("k2", 120.0)),
    ),
    _chain_model(3),
    _chain_model(6),
)
MODEL_NAMES: tuple[str, ...] = tuple(m.name for m in MODELS)


def get_model(name: str) -> Model:
    """The model called `name`: one of MODEL_NAMES, or chainN for any 1 <= N <= N_MAX_PLANT."""
    for m in MODELS:
        if m.name == name:
            return m
    if isinstance(name, str) and name.startswith("chain") and name[5:].isdigit():
        n = int(name[5:])
        if 1 <= n <= N_MAX_PLANT and name[5:] == str(n):
            return _chain_model(n)
    raise ValueError(
        f"model must be one of {', '.join(MODEL_NAMES)} (or chainN, 1 <= N <= {N_MAX_PLANT}); got {_show(name)}"
    )


# The keys of a [scenario] table (simulate configs, worst-case configs) and their kinds
SCENARIO_KEYS: dict[str, str] = {
    "model": "the plant: arm (default), servo, chain3, chain6 or chainN (MODELS)",
    "T": "s, duration (> 0)",
    "Ts": "s, controller sample time (> 0)",
    "h": "s, plant RK4 step (> 0, at most Ts)",
    "q0": "rad, initial joint angles (two numbers)",
    "qdot0": "rad/s, initial joint velocities (two numbers)",
    "payload": "kg at the tip of link 2, unknown to the controller (>= 0)",
    "friction": "true/false: F of (49) in the true arm",
    "disturbance": "true/false: τ_d of (49) in the true arm",
    **{
        k: f"{p.unit + ', ' if p.unit else ''}{p.description} ({p.range.text.removeprefix('must be ')})"
        for k, p in TERMS49.items()
    },
    "plant": "table of the true plant's parameters (arm: m1 m2 l1 l2 g; servo: SERVO_PARAMS; chain: m l g b)",
    "nominal": "table of the controller's nominal parameters (the same keys as plant)",
}

ENGINES: tuple[str, ...] = ("native", "python")
# The engine a run takes unless told otherwise: the C core, which runs every model of MODELS (the arm by
# ntsmc_closed_loop, the servo and the chains by ntsmc_plant_closed_loop) with the oracle's values bit for bit.
DEFAULT_ENGINE = "native"


def check_engine(engine: str) -> str:
    """`engine` if it is one of ENGINES; ValueError otherwise."""
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {', '.join(ENGINES)}; got {_show(engine)}")
    return engine


# ----------------------------------------------------- bounds of the gain conditions
BOUNDS: dict[str, Param] = _table(
    _p("delta", "δ", "joint", POSITIVE, None, "", "(33)", "perturbation bound |d| ≤ δ|s|^½ (Theorem 9)"),
    _p("dbar", "D̄", "joint", NON_NEGATIVE, None, "rad/s2", "(2)", "bound max_i |d_i| ≤ D̄ (Theorem 7)"),
    _p("delta1", "δ₁", "joint", NON_NEGATIVE, None, "", "Moreno–Osorio", "Lipschitz route: |ρ₁| ≤ δ₁|s|^½"),
    _p("delta2", "δ₂", "joint", NON_NEGATIVE, None, "", "Moreno–Osorio", "Lipschitz route: |dρ₂/dt| ≤ δ₂"),
    _p(
        "eps0",
        "ε(0)",
        "joint",
        Range(-math.inf, math.inf),
        None,
        "rad",
        "(6)",
        "ε at the start of the sliding phase, for Theorem 4's time bound",
    ),
)
# The sample time of the sampled-data loop as `gains check` reads it (the controller FMU's parameter Ts,
# a simulate config's [scenario] Ts): the (I7) bound |s| ≤ L·Ts² of the implicit discretisation
SAMPLING: dict[str, Param] = _table(
    _p("Ts", "T_s", "scalar", POSITIVE, None, "s", "the sampled-data loop", "controller sample time"),
)
# The keys `gains check` reads: the gains its conditions involve (with the actuator options), the bounds, Ts
CONDITION_GAINS: tuple[str, ...] = (
    ("k1", "k2", "beta1", "beta2", "alpha", "lambda", "eta") + ACTUATOR_GAINS + ("anti_windup", "discretisation")
)
CONDITION_KEYS: tuple[str, ...] = CONDITION_GAINS + tuple(BOUNDS) + tuple(SAMPLING)


def param(key: str) -> Param:
    """Any registered parameter by key (gain, bound, arm or (49) term)."""
    for table in (GAINS, BOUNDS, SAMPLING, ARM_PARAMS, TERMS49):
        if key in table:
            return table[key]
    raise KeyError(key)


def joint_values(value: float | Sequence[float], n: int = N_JOINTS) -> tuple[float, ...]:
    """A scalar broadcast to n joints, or the n values as they are (already validated)."""
    if isinstance(value, (int, float)):
        return (float(value),) * n
    return tuple(float(v) for v in value)


# ------------------------------------------------------------------ controller options
@dataclass(frozen=True)
class Option:
    """A Boolean switch of the controller FMU: a fixed parameter whose FMI name is `key`.

    `default` leaves every figure of the paper's reproduction unchanged; `section` names the section of
    docs/equations.md that derives what the switch does.
    """

    key: str
    default: bool
    description: str
    section: str


CONTROLLER_OPTIONS: dict[str, Option] = {
    o.key: o
    for o in (
        Option(
            "compensate_delay",
            False,
            "predict q, q̇ at t_k from the nominal model, the held torque and the last residuals when the master "
            "has not set them since the last doStep (Jacobi coupling: a one-sample-old measurement); "
            "discretisation = implicit predicts them whatever this says",
            "Stale measurement",
        ),
    )
}


# ------------------------------------------------------------------ FMU enumerations
@dataclass(frozen=True)
class EnumItem:
    """One item of an FMU enumeration: its name (the CLI's spelling of the choice), value (the code) and text."""

    name: str
    value: int
    description: str


@dataclass(frozen=True)
class Enumeration:
    """A fixed parameter of the controller FMU that is an FMI enumeration (`type_name` its declared type).

    Its value is the code the C core and the Python laws use: a law's id (`law`, the laws (20), (28)-(30),
    (52)) or the index of an actuator option in ANTI_WINDUP / DISCRETISATION ((30), (20)).
    """

    variable: str
    type_name: str
    items: tuple[EnumItem, ...]

    @property
    def allowed(self) -> str:
        """The items as a reader sees them: '0 none, 1 conditioned'."""
        return ", ".join(f"{it.value} {it.name}" for it in self.items)

    def item(self, value: int) -> EnumItem:
        """The item whose value is `value`; ValueError naming the value and the items otherwise."""
        for it in self.items:
            if it.value == value:
                return it
        raise ValueError(f"{self.variable} = {_show(value)} is invalid: {self.variable} must be one of {self.allowed}")


# What each actuator option does (docs/equations.md, "Actuator limits", "Implicit discretisation")
_OPTION_TEXT: dict[str, dict[str, str]] = {
    "anti_windup": {
        "none": "plain saturation: z of (30) integrates on while a torque saturates",
        "conditioned": "a step of z of (30) that would deepen the saturation is dropped, so z stays in the box of "
        "the torques the actuator can give",
    },
    "discretisation": {
        "explicit": "forward Euler of (30), sign(s) in (20)",
        "implicit": "the implicit super-twisting step with the residual estimate for law st-ntsmc, the projection "
        "sign law for ntsmc-sign; the other laws refuse it",
    },
}


ENUMERATIONS: dict[str, Enumeration] = {
    "law": Enumeration("law", "Law", tuple(EnumItem(law.name, law.id, f"{law.title} {law.equations}") for law in LAWS)),
    "anti_windup": Enumeration(
        "anti_windup",
        "AntiWindup",
        tuple(EnumItem(name, k, _OPTION_TEXT["anti_windup"][name]) for k, name in enumerate(ANTI_WINDUP)),
    ),
    "discretisation": Enumeration(
        "discretisation",
        "Discretisation",
        tuple(EnumItem(name, k, _OPTION_TEXT["discretisation"][name]) for k, name in enumerate(DISCRETISATION)),
    ),
}
