"""Plants beyond the two-link arm: the one-joint servo and the n-link planar chain, and their scenarios.

Each plant comes as a *nominal model* (f, b, b⁻¹ of (1) for ntsmc.laws, and `nominal(q, q̇)` =
(M₀, h₀) for a controller's use_external_model) and a *true plant* (`accel` for ntsmc.simulate)
that adds what the nominal model leaves out (friction). Names, parameters, ranges, units and the
default scenario of each model are in ntsmc.registry (MODELS, SERVO_PARAMS, CHAIN_PARAMS).

These plants run on the Python oracle, in the native C closed loop (ntsmc.native.plant_closed_loop,
fmu_src/core/ntsmc_plant_loop.c), and as plant FMUs (fmu_src/Servo, fmu_src/Chain): all three
reproduce the oracle bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Mapping

import numpy as np

from ntsmc.plants.chain import (
    ChainModel,
    ChainParams,
    ChainPlant,
    ExternalModel,
    chain_energy,
    chain_terms,
    coriolis_matrix,
)
from ntsmc.plants.servo import ServoModel, ServoParams, ServoPlant, servo_energy
from ntsmc.references import SineReference
from ntsmc.registry import Model, get_model
from ntsmc.simulate import n_substeps

__all__ = [
    "ChainModel",
    "ChainParams",
    "ChainPlant",
    "ExternalModel",
    "PlantScenario",
    "ServoModel",
    "ServoParams",
    "ServoPlant",
    "chain_energy",
    "chain_terms",
    "coriolis_matrix",
    "model_params",
    "plant_scenario",
    "servo_energy",
]

Params = ServoParams | ChainParams


def model_params(model: Model, values: Mapping[str, Any] | None = None) -> Params:
    """The parameters of a servo or chain model, the registry's defaults overridden by `values`."""
    values = dict(values or {})
    unknown = sorted(set(values) - set(model.params))
    if unknown:
        raise ValueError(
            f"{', '.join(unknown)} is not a parameter of {model.name}; its parameters are {', '.join(model.params)}"
        )
    if model.kind == "servo":
        return ServoParams(**values)
    if model.kind == "chain":
        return ChainParams(n=model.n, **values)
    raise ValueError(f"{model.name} is the arm: its parameters are ntsmc.models.ArmParams")


@dataclass(frozen=True)
class PlantScenario:
    """A closed-loop scenario on a servo or chain: true plant, nominal model, reference, initial state, timing.

    `friction` switches the plant's unmodelled friction (the servo's Coulomb term, the chain's B q̇).
    """

    name: str
    plant: Params
    nominal: Params
    reference: SineReference
    q0: tuple[float, ...]
    qdot0: tuple[float, ...]
    friction: bool = True
    T: float = 5.0
    Ts: float = 1e-3
    h: float | None = None
    model: str = field(default="")

    def __post_init__(self) -> None:
        if not self.model:
            object.__setattr__(self, "model", self.name)
        spec = get_model(self.model)
        if isinstance(self.T, bool) or not (isinstance(self.T, (int, float)) and math.isfinite(self.T) and self.T > 0):
            raise ValueError(f"T must be a finite number > 0 s, got {self.T!r}")
        n_substeps(self.Ts, self.h)
        for name in ("q0", "qdot0"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape != (spec.n,) or not np.all(np.isfinite(v)):
                raise ValueError(f"{name} must be {spec.n} finite numbers (one per joint), got {getattr(self, name)!r}")
            object.__setattr__(self, name, tuple(float(x) for x in v))

    @property
    def n(self) -> int:
        return get_model(self.model).n

    def nominal_model(self) -> ServoModel | ChainModel:
        """The controller's model (f, b, b⁻¹; M₀, h₀)."""
        return ServoModel(self.nominal) if isinstance(self.nominal, ServoParams) else ChainModel(self.nominal)

    def plant_model(self) -> ServoPlant | ChainPlant:
        """The true plant, with the unmodelled friction as `friction` says."""
        if isinstance(self.plant, ServoParams):
            return ServoPlant(self.plant, self.friction)
        return ChainPlant(self.plant, self.friction)

    def with_(self, **changes: object) -> "PlantScenario":
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)


def plant_scenario(name: str) -> PlantScenario:
    """The default scenario of the servo or chain model `name` (ntsmc.registry.MODELS): nominal = true parameters."""
    spec = get_model(name)
    params = model_params(spec)
    return PlantScenario(
        name=spec.name,
        plant=params,
        nominal=params,
        reference=SineReference(spec.offset, spec.amplitude, spec.omega, spec.phase),
        q0=spec.q0,
        qdot0=spec.qdot0,
        T=spec.T,
        Ts=spec.Ts,
    )
