"""Every plant of ntsmc behind one interface: the two-link arm, the one-joint servo, the n-link chain, a user's own.

Each plant comes as a *nominal model* (f, b, b⁻¹ of (1) for ntsmc.laws, and `nominal(q, q̇)` = (M₀, h₀)
for a controller's use_external_model; ntsmc.plants.base.NominalModel) and a *true plant* (`accel` for
ntsmc.simulate; ntsmc.plants.base.Plant) that adds what the nominal model leaves out (friction, the arm's
disturbance (49)). `PLANT_KINDS` holds one ntsmc.plants.base.PlantKind per family (the `kind` of a
ntsmc.registry.Model): its parameters, nominal model, true plant and the switches a scenario sets. Names,
parameters, ranges, units and the default scenario of each model are in ntsmc.registry (MODELS,
ARM_PARAMS, SERVO_PARAMS, CHAIN_PARAMS).

These plants run on the Python oracle, in the native C closed loop (ntsmc.native.closed_loop: the arm's
two-joint loop fmu_src/core/ntsmc_core.c, the others' fmu_src/core/ntsmc_plant_loop.c), and as plant FMUs:
all three reproduce the oracle bit for bit. A user's own plant is an FMU whose outputs M0, h0 feed a
controller's use_external_model (`ExternalModel` is that nominal model in Python).
"""

from __future__ import annotations

from typing import Any, Mapping

from ntsmc.plants.arm import (
    ARM,
    ArmParams,
    ArmPlant,
    TwoLinkArm,
    arm_terms,
    disturbance_49,
    friction_49,
)
from ntsmc.plants.base import NominalModel, Plant, PlantKind, SecondOrderModel
from ntsmc.plants.chain import (
    CHAIN,
    ChainModel,
    ChainParams,
    ChainPlant,
    chain_energy,
    chain_terms,
    coriolis_matrix,
)
from ntsmc.plants.external import ExternalModel
from ntsmc.plants.integrator import DoubleIntegrator
from ntsmc.plants.servo import SERVO, ServoModel, ServoParams, ServoPlant, servo_energy
from ntsmc.registry import Model, get_model

__all__ = [
    "PLANT_KINDS",
    "ArmParams",
    "ArmPlant",
    "ChainModel",
    "ChainParams",
    "ChainPlant",
    "DoubleIntegrator",
    "ExternalModel",
    "NominalModel",
    "Params",
    "Plant",
    "PlantKind",
    "SecondOrderModel",
    "ServoModel",
    "ServoParams",
    "ServoPlant",
    "TwoLinkArm",
    "arm_terms",
    "chain_energy",
    "chain_terms",
    "coriolis_matrix",
    "disturbance_49",
    "friction_49",
    "kind_of",
    "model_of",
    "model_params",
    "plant_kind",
    "servo_energy",
]

Params = ArmParams | ServoParams | ChainParams

PLANT_KINDS: dict[str, PlantKind] = {k.kind: k for k in (ARM, SERVO, CHAIN)}


def plant_kind(model: Model | str) -> PlantKind:
    """The PlantKind of a registry model (or of a model's name)."""
    spec = model if isinstance(model, Model) else get_model(model)
    return PLANT_KINDS[spec.kind]


def kind_of(params: object) -> PlantKind:
    """The PlantKind whose parameters `params` are; ValueError for anything else."""
    for k in PLANT_KINDS.values():
        if isinstance(params, k.params_type):
            return k
    names = ", ".join(k.params_type.__name__ for k in PLANT_KINDS.values())
    raise ValueError(f"plant parameters must be one of {names}, got {type(params).__name__}")


def model_of(params: object) -> Model:
    """The registry model whose plant `params` are: arm, servo, or the chain of their n links (chainN)."""
    k = kind_of(params)
    return get_model(f"chain{params.n}" if isinstance(params, ChainParams) else k.kind)


def model_params(model: Model | str, values: Mapping[str, Any] | None = None) -> Params:
    """The parameters of a model, the registry's defaults overridden by `values`."""
    spec = model if isinstance(model, Model) else get_model(model)
    values = dict(values or {})
    unknown = sorted(set(values) - set(spec.params))
    if unknown:
        raise ValueError(
            f"{', '.join(unknown)} is not a parameter of {spec.name}; its parameters are {', '.join(spec.params)}"
        )
    params: Params = plant_kind(spec).params(spec, values)
    return params
