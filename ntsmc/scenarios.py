"""Named closed-loop scenarios and the engine-independent way to run them.

`paper`: Section 4 as printed: the arm (47)-(49) with m = l = 1, friction and
disturbance (49) unknown to the controller, reference (50), initial state (51),
Ts = 1e-4 s, 10 s. `mismatch`: the same with a payload on the tip of link 2
that the controller's nominal model does not know.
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
from ntsmc.models import ArmParams, ArmPlant, TwoLinkArm
from ntsmc.plants import PlantScenario, plant_scenario
from ntsmc.references import SineReference
from ntsmc.registry import (
    DISTURBANCE_AMPLITUDE,
    DISTURBANCE_FREQUENCY,
    ENGINES,
    GAINS,
    MISMATCH_PAYLOAD,
    N_JOINTS,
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
    "SCENARIOS",
    "PlantScenario",
    "Scenario",
    "get_scenario",
    "mismatch_scenario",
    "model_scenario",
    "paper_scenario",
    "run",
]
Engine = Literal["python", "native"]


@dataclass(frozen=True)
class Scenario:
    """Everything but the law: true plant, nominal model, reference, initial state, timing."""

    name: str
    plant: ArmParams = field(default_factory=ArmParams)
    nominal: ArmParams = field(default_factory=ArmParams)
    friction: bool = True
    disturbance: bool = True
    # (49) scaled, as in ArmPlant; the defaults are (49) as printed
    friction_scale: float = 1.0
    disturbance_amplitude: float = DISTURBANCE_AMPLITUDE
    disturbance_frequency: float = DISTURBANCE_FREQUENCY
    reference: SineReference = field(default_factory=SineReference)
    q0: tuple[float, float] = Q0_PAPER
    qdot0: tuple[float, float] = QDOT0_PAPER
    T: float = 10.0
    Ts: float = 1e-4
    h: float | None = None  # plant RK4 step; None = Ts

    def __post_init__(self) -> None:
        if isinstance(self.T, bool) or not (isinstance(self.T, (int, float)) and math.isfinite(self.T) and self.T > 0):
            raise ValueError(f"T must be a finite number > 0 s, got {self.T!r}")
        n_substeps(self.Ts, self.h)  # validates Ts and h
        self.plant_model()  # validates the (49) scales
        for name in ("q0", "qdot0"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape != (2,) or not np.all(np.isfinite(v)):
                raise ValueError(f"{name} must be two finite numbers, got {getattr(self, name)!r}")

    def plant_model(self) -> ArmPlant:
        """The true arm (47) with (49) as this scenario switches and scales it."""
        return ArmPlant(
            self.plant,
            self.friction,
            self.disturbance,
            self.friction_scale,
            self.disturbance_amplitude,
            self.disturbance_frequency,
        )

    def with_(self, **changes: object) -> "Scenario":
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)


def paper_scenario() -> Scenario:
    """Section 4 of the paper: (47)-(51), Ts = 1e-4 s, 10 s; nominal = true parameters."""
    return Scenario(name="paper")


def mismatch_scenario(payload: float = MISMATCH_PAYLOAD) -> Scenario:
    """The paper's scenario with an unmodelled payload (kg) at the tip of link 2."""
    base = ArmParams()
    return Scenario(name="mismatch", plant=base.with_payload(payload), nominal=base)


SCENARIOS: dict[str, Callable[[], Scenario]] = {"paper": paper_scenario, "mismatch": mismatch_scenario}


def get_scenario(name: str) -> Scenario:
    """A named scenario ('paper' or 'mismatch')."""
    try:
        return SCENARIOS[name]()
    except KeyError:
        raise ValueError(f"scenario must be one of {', '.join(SCENARIOS)}; got {name!r}") from None


def model_scenario(model: str = "arm", scenario: str | None = None) -> "Scenario | PlantScenario":
    """The scenario `scenario` of the arm ('paper' by default), or the default scenario of another model.

    The named scenarios paper and mismatch are the arm's; the servo and the chains have one
    default scenario each (ntsmc.registry.MODELS), changed through a config's [scenario] table.
    """
    spec = get_model(model)
    if spec.kind == "arm":
        return get_scenario(scenario or "paper")
    if scenario not in (None, spec.name):
        raise ValueError(
            f"scenario {scenario} is one of the arm's ({', '.join(SCENARIOS)}); model {spec.name} has its own "
            "default scenario: leave --scenario out and change it in a config's [scenario] table"
        )
    return plant_scenario(spec.name)


def _run_plant(
    scenario: PlantScenario,
    law: str,
    gains: Mapping[str, object] | None,
    engine: str,
    progress: Callable[[int, int], None] | None,
) -> SimulationResult:
    """The closed loop on a servo or chain: the Python oracle, or the same loop in the C core (native)."""
    spec = get_law(law)
    model = get_model(scenario.model)
    check_run_size(scenario.T, scenario.Ts, model.n)
    defaults = {k: GAINS[k].coerce(GAINS[k].default, model.n) for k in spec.gains}
    full = {**defaults, **model.default_gains(spec), **law_gains(spec, gains, model.n)}
    n_sub = n_substeps(scenario.Ts, scenario.h)
    if engine == "native":
        K = int(round(scenario.T / scenario.Ts))
        out = native.plant_closed_loop(
            law,
            full,
            plant=scenario.plant,
            nominal=scenario.nominal,
            friction=scenario.friction,
            reference=scenario.reference,
            q0=scenario.q0,
            qdot0=scenario.qdot0,
            Ts=scenario.Ts,
            n_sub=n_sub,
            n_steps=K,
        )
        res = SimulationResult(
            t=out["t"], q=out["q"], qdot=out["qdot"], e=out["e"], edot=out["edot"], s=out["s"], tau=out["u"], z=out["z"]
        )
        res.meta = {"engine": "native", "Ts": scenario.Ts, "n_sub": n_sub, "T": K * scenario.Ts}
        if progress is not None:
            progress(K, K)
    else:
        py_law = make_law(law, scenario.nominal_model(), **full)
        res = simulate(
            py_law,
            scenario.plant_model(),
            scenario.reference,
            scenario.q0,
            scenario.qdot0,
            T=scenario.T,
            Ts=scenario.Ts,
            h=scenario.h,
            progress=progress,
        )
    res.meta.update(
        {
            "scenario": scenario.name,
            "model": model.name,
            "law": law,
            "gains": {k: list(v) if isinstance(v, tuple) else v for k, v in full.items()},
        }
    )
    return res


def run(
    scenario: "Scenario | PlantScenario",
    law: str,
    gains: Mapping[str, object] | None = None,
    engine: Engine = "native",
    progress: Callable[[int, int], None] | None = None,
) -> SimulationResult:
    """Run `law` (a name of LAW_NAMES) with `gains` overrides on `scenario`.

    engine="python" runs the oracle (ntsmc.laws, ntsmc.simulate); "native" runs the
    same loop in the C core (ntsmc.native), about a thousand times faster.
    """
    spec = get_law(law)
    check_engine(engine)
    if isinstance(scenario, PlantScenario):
        return _run_plant(scenario, law, gains, engine, progress)
    check_run_size(scenario.T, scenario.Ts, N_JOINTS)  # before any array is allocated
    gains = law_gains(spec, gains)  # validated once, by the registry
    meta = {
        "scenario": scenario.name,
        "law": law,
        "gains": {k: list(v) if isinstance(v, tuple) else v for k, v in gains.items()},
    }
    if engine == "python":
        py_law = make_law(law, TwoLinkArm(scenario.nominal), **gains)
        res = simulate(
            py_law,
            scenario.plant_model(),
            scenario.reference,
            scenario.q0,
            scenario.qdot0,
            T=scenario.T,
            Ts=scenario.Ts,
            h=scenario.h,
            progress=progress,
        )
    elif engine == "native":
        K = int(round(scenario.T / scenario.Ts))
        out = native.closed_loop(
            law,
            gains,
            plant=scenario.plant,
            nominal=scenario.nominal,
            friction=scenario.friction,
            disturbance=scenario.disturbance,
            friction_scale=scenario.friction_scale,
            disturbance_amplitude=scenario.disturbance_amplitude,
            disturbance_frequency=scenario.disturbance_frequency,
            reference=scenario.reference,
            q0=scenario.q0,
            qdot0=scenario.qdot0,
            Ts=scenario.Ts,
            n_sub=n_substeps(scenario.Ts, scenario.h),
            n_steps=K,
        )
        res = SimulationResult(
            t=out["t"], q=out["q"], qdot=out["qdot"], e=out["e"], edot=out["edot"], s=out["s"], tau=out["u"], z=out["z"]
        )
        res.meta = {
            "engine": "native",
            "Ts": scenario.Ts,
            "n_sub": n_substeps(scenario.Ts, scenario.h),
            "T": K * scenario.Ts,
        }
        if progress is not None:
            progress(K, K)
    res.meta.update(meta)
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
