"""Closed-loop scenarios on every plant and the one engine-independent way to run them.

A `Scenario` names its plant (`model`, a name of ntsmc.registry.MODELS), holds the true plant's and the
nominal model's parameters (ntsmc.plants: ArmParams, ServoParams, ChainParams), the switches of the
unmodelled terms (every plant's `friction`; the arm's disturbance and scales of (49)), the reference,
the initial state and the timing. `run` runs a law on it, on the Python oracle or in the C core.

The arm's named scenarios: `paper`, Section 4 as printed: the arm (47)-(49) with m = l = 1, friction and
disturbance (49) unknown to the controller, reference (50), initial state (51), Ts = 1e-4 s, 10 s;
`mismatch`, the same with a payload on the tip of link 2 that the controller's nominal model does not
know. Every other model has one default scenario, named after it (ntsmc.registry.MODELS).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Callable, Literal, Mapping

import numpy as np
from numpy.typing import NDArray

from ntsmc import native
from ntsmc.errors import Diverged
from ntsmc.laws import make_law
from ntsmc.plants import ArmParams, NominalModel, Params, Plant, PlantKind, kind_of, model_of, model_params
from ntsmc.references import SineReference
from ntsmc.registry import (
    ENGINES,
    GAINS,
    MISMATCH_PAYLOAD,
    Q0_PAPER,
    QDOT0_PAPER,
    check_engine,
    get_law,
    get_model,
    law_gains,
)
from ntsmc.result import SimulationResult, check_run_size
from ntsmc.simulate import n_substeps, simulate

__all__ = [
    "ENGINES",
    "MODEL_SCENARIOS",
    "SCENARIOS",
    "Scenario",
    "get_scenario",
    "heavier_nominal_scenario",
    "mismatch_scenario",
    "model_scenario",
    "paper_scenario",
    "run",
]
Engine = Literal["python", "native"]
_OPTIONS = ("friction", "disturbance", "friction_scale", "disturbance_amplitude", "disturbance_frequency")


@dataclass(frozen=True)
class Scenario:
    """Everything but the law: the plant (`model`), true and nominal parameters, switches, reference, state, timing.

    `model` defaults to the model `plant` belongs to (ArmParams: arm; ServoParams: servo; ChainParams of n
    links: chainN). The switches of the unmodelled terms are those of the plant's ntsmc.plants.PlantKind:
    `friction` (the arm's F of (49), the servo's Coulomb term, the chain's B q̇) for every plant; for the arm
    also `disturbance` (τ_d of (49)) and (49)'s scales `friction_scale`, `disturbance_amplitude`,
    `disturbance_frequency`. A switch left None takes the plant's default ((49) as printed for the arm); a
    switch the plant does not have stays None, and setting it is a ValueError.
    """

    name: str
    plant: Params = field(default_factory=ArmParams)
    nominal: Params = field(default_factory=ArmParams)
    friction: bool | None = None
    disturbance: bool | None = None
    friction_scale: float | None = None
    disturbance_amplitude: float | None = None
    disturbance_frequency: float | None = None
    reference: SineReference = field(default_factory=SineReference)
    q0: tuple[float, ...] = Q0_PAPER
    qdot0: tuple[float, ...] = QDOT0_PAPER
    T: float = 10.0
    Ts: float = 1e-4
    h: float | None = None  # plant RK4 step; None = Ts
    model: str = ""

    def __post_init__(self) -> None:
        kind = kind_of(self.plant)
        if kind_of(self.nominal) is not kind:
            raise ValueError(
                f"nominal must be the parameters of the same plant as plant ({type(self.plant).__name__}), "
                f"got {type(self.nominal).__name__}"
            )
        spec = model_of(self.plant)
        if self.model and get_model(self.model) != spec:
            raise ValueError(f"model {self.model} is not the plant's: its parameters are {spec.name}'s")
        object.__setattr__(self, "model", spec.name)
        for key in _OPTIONS:
            value = getattr(self, key)
            if key not in kind.options:
                if value is not None:
                    raise ValueError(
                        f"{key} = {value!r} is invalid: model {spec.name} has no {key}; "
                        f"its switches are {', '.join(kind.options)}"
                    )
            elif value is None:
                object.__setattr__(self, key, kind.options[key])
        if isinstance(self.T, bool) or not (isinstance(self.T, (int, float)) and math.isfinite(self.T) and self.T > 0):
            raise ValueError(f"T must be a finite number > 0 s, got {self.T!r}")
        n_substeps(self.Ts, self.h)  # validates Ts and h
        self.plant_model()  # validates the switches and scales
        if getattr(self.reference, "n", spec.n) != spec.n:
            raise ValueError(
                f"reference has {self.reference.n} joints; model {spec.name} has {spec.n} (one reference per joint)"
            )
        for name in ("q0", "qdot0"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape != (spec.n,) or not np.all(np.isfinite(v)):
                raise ValueError(f"{name} must be {spec.n} finite numbers (one per joint), got {getattr(self, name)!r}")
            object.__setattr__(self, name, tuple(float(x) for x in v))

    @property
    def n(self) -> int:
        """The plant's joint count."""
        return get_model(self.model).n

    @property
    def kind(self) -> PlantKind:
        """The plant's family (ntsmc.plants.PLANT_KINDS)."""
        return kind_of(self.plant)

    def options(self) -> dict[str, Any]:
        """The switches of the plant's unmodelled terms, by name (the keywords of its true plant)."""
        return {key: getattr(self, key) for key in self.kind.options}

    def nominal_model(self) -> NominalModel:
        """The controller's model (f, b, b⁻¹ of (1); M₀, h₀) of the nominal parameters."""
        return self.kind.nominal_model(self.nominal)

    def plant_model(self) -> Plant:
        """The true plant with its unmodelled terms as this scenario switches and scales them."""
        return self.kind.true_plant(self.plant, **self.options())

    def with_(self, **changes: object) -> "Scenario":
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def as_record(self) -> dict[str, Any]:
        """The scenario as a result's record shows it (ntsmc.provenance): its fields, the plant's switches only.

        The arm's records predate `model` (PlantKind.records_model): they keep their fields and order, the
        switches after the parameters; the other plants' name their model, the switches after the state.
        """
        head = {"name": self.name, "plant": self.plant, "nominal": self.nominal}
        state = {"reference": self.reference, "q0": self.q0, "qdot0": self.qdot0}
        timing = {"T": self.T, "Ts": self.Ts, "h": self.h}
        if not self.kind.records_model:
            return {**head, **self.options(), **state, **timing}
        return {**head, **state, **self.options(), **timing, "model": self.model}


def paper_scenario() -> Scenario:
    """Section 4 of the paper: (47)-(51), Ts = 1e-4 s, 10 s; nominal = true parameters."""
    return Scenario(name="paper")


def mismatch_scenario(payload: float = MISMATCH_PAYLOAD) -> Scenario:
    """The paper's scenario with an unmodelled payload (kg) at the tip of link 2."""
    base = ArmParams()
    return Scenario(name="mismatch", plant=base.with_payload(payload), nominal=base)


def heavier_nominal_scenario(payload: float) -> Scenario:
    """The paper's scenario with a payload (kg) at the tip of link 2 of the nominal model only: M₀ above the true M,
    the loop gains b of (I8) (docs/equations.md, Implicit discretisation) above 1."""
    base = ArmParams()
    return Scenario(name="heavier", plant=base, nominal=base.with_payload(payload))


SCENARIOS: dict[str, Callable[[], Scenario]] = {"paper": paper_scenario, "mismatch": mismatch_scenario}
# the models with named scenarios (the first is the default); every other model has its default_scenario
MODEL_SCENARIOS: dict[str, dict[str, Callable[[], Scenario]]] = {"arm": SCENARIOS}


def get_scenario(name: str) -> Scenario:
    """A named scenario of the arm ('paper' or 'mismatch')."""
    try:
        return SCENARIOS[name]()
    except KeyError:
        raise ValueError(f"scenario must be one of {', '.join(SCENARIOS)}; got {name!r}") from None


def default_scenario(model: str) -> Scenario:
    """The default scenario of `model` from the registry (ntsmc.registry.MODELS): nominal = true parameters."""
    spec = get_model(model)
    params = model_params(spec)
    return Scenario(
        name=spec.name,
        plant=params,
        nominal=params,
        reference=SineReference(spec.offset, spec.amplitude, spec.omega, spec.phase),
        q0=spec.q0,
        qdot0=spec.qdot0,
        T=spec.T,
        Ts=spec.Ts,
    )


def model_scenario(model: str = "arm", scenario: str | None = None) -> Scenario:
    """The scenario `scenario` of `model`, or its default one (the arm's: 'paper').

    The named scenarios paper and mismatch are the arm's; the servo and the chains have one
    default scenario each (ntsmc.registry.MODELS), changed through a config's [scenario] table.
    """
    spec = get_model(model)
    named = MODEL_SCENARIOS.get(spec.name)
    if named is None:
        if scenario not in (None, spec.name):
            raise ValueError(
                f"scenario {scenario} is one of the arm's ({', '.join(SCENARIOS)}); model {spec.name} has its own "
                "default scenario: leave --scenario out and change it in a config's [scenario] table"
            )
        return default_scenario(spec.name)
    name = scenario or next(iter(named))
    if name not in named:
        raise ValueError(f"scenario must be one of {', '.join(named)}; got {name!r}")
    return named[name]()


def _listed(gains: Mapping[str, object]) -> dict[str, object]:
    return {k: list(v) if isinstance(v, tuple) else v for k, v in gains.items()}


def run(
    scenario: Scenario,
    law: str,
    gains: Mapping[str, object] | None = None,
    engine: Engine = "native",
    progress: Callable[[int, int], None] | None = None,
) -> SimulationResult:
    """Run `law` (a name of LAW_NAMES) with `gains` overrides on `scenario`, whatever its plant.

    The gains are the registry's defaults (Table 1), then the model's (ntsmc.registry.Model.gains), then
    `gains`, validated once by the registry. engine="python" runs the oracle (ntsmc.laws, ntsmc.simulate);
    "native" runs the same loop in the C core (ntsmc.native.closed_loop), about a thousand times faster,
    with the same values bit for bit.
    """
    spec = get_law(law)
    check_engine(engine)
    model = get_model(scenario.model)
    check_run_size(scenario.T, scenario.Ts, model.n)  # before any array is allocated
    given = law_gains(spec, gains, model.n)
    defaults = {k: GAINS[k].coerce(GAINS[k].default, model.n) for k in spec.gains}
    full = {**defaults, **model.default_gains(spec), **given}
    n_sub = n_substeps(scenario.Ts, scenario.h)
    if engine == "native":
        K = int(round(scenario.T / scenario.Ts))
        out = native.closed_loop(
            law,
            full,
            scenario.plant,
            scenario.nominal,
            scenario.reference,
            scenario.q0,
            scenario.qdot0,
            scenario.Ts,
            n_sub,
            K,
            **scenario.options(),
        )
        res = SimulationResult(
            t=out["t"], q=out["q"], qdot=out["qdot"], e=out["e"], edot=out["edot"], s=out["s"], tau=out["u"], z=out["z"]
        )
        res.meta = {"engine": "native", "Ts": scenario.Ts, "n_sub": n_sub, "T": K * scenario.Ts}
        if progress is not None:
            progress(K, K)
    else:
        res = simulate(
            make_law(law, scenario.nominal_model(), **full),
            scenario.plant_model(),
            scenario.reference,
            scenario.q0,
            scenario.qdot0,
            T=scenario.T,
            Ts=scenario.Ts,
            h=scenario.h,
            progress=progress,
        )
    # the arm's records keep their form (the gains as given, no model): PlantKind.records_model
    records_model = scenario.kind.records_model
    res.meta.update(
        {
            "scenario": scenario.name,
            **({"model": model.name} if records_model else {}),
            "law": law,
            "gains": _listed(full if records_model else given),
        }
    )
    return res


def scenario_run_torque(
    model: str, gains: Mapping[str, object], tau_max: NDArray[np.float64], Ts: float | None = None
) -> dict[str, Any]:
    """ST-NTSMC on the model's default scenario (model_scenario), native engine, without and with τmax.

    `gains`: registry keys of st-ntsmc (the others are ignored; the model's defaults fill the rest). Returns the
    peak |u_i| of the unlimited run, whether the limited run is the same bit for bit, and max|e_i| over the
    second half of each run. The evidence of the gain condition torque-run (ntsmc.gains.condition_torque_run),
    the one condition that simulates.
    """
    law = get_law("st-ntsmc")
    sc = model_scenario(model)
    if Ts is not None:
        sc = sc.with_(Ts=Ts)
    g = {k: (list(v) if isinstance(v, np.ndarray) else v) for k, v in gains.items() if k in law.gains}
    g.pop("tau_max", None)
    try:
        free = run(sc, law.name, g, engine="native")
        limited = run(sc, law.name, {**g, "tau_max": [float(x) for x in tau_max]}, engine="native")
    except Diverged as exc:
        raise ValueError(f"the run of the {model} scenario diverged: {str(exc).splitlines()[0]}") from None
    tail = free.t >= 0.5 * float(free.t[-1])
    same = all(np.array_equal(getattr(free, f), getattr(limited, f)) for f in ("q", "qdot", "s", "tau", "z"))
    return {
        "scenario": sc.name,
        "T": float(free.t[-1]),
        "Ts": float(sc.Ts),
        "peak_torque_unlimited": [float(x) for x in np.max(np.abs(free.tau), axis=0)],
        "peak_torque_limited": [float(x) for x in np.max(np.abs(limited.tau), axis=0)],
        "limited_run_identical": bool(same),
        "max_error_second_half_unlimited": [float(x) for x in np.max(np.abs(free.e[tail]), axis=0)],
        "max_error_second_half_limited": [float(x) for x in np.max(np.abs(limited.e[tail]), axis=0)],
    }
