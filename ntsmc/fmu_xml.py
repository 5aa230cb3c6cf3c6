"""The modelDescription.xml of every controller FMU, generated from the registry.

The files are generated here from ntsmc.registry (names, defaults, ranges, units) and the controller's
variable layout (fmu_src/Controller/config.h, CONTROLLER_VARIABLES, whose order tests/test_joints.py
checks against `layout`), and committed so that a plain CMake build needs no Python:

* ``fmu_src/Controller/FMI2.xml``, ``FMI3.xml``, ``buildDescription.xml``: the two-joint controller
  (``ntsmc_controller``), one scalar variable per element, with the descriptions of `TWO_JOINT_TEXT`;
* ``fmu_src/Controller/variants/FMI2_n<n>.xml``: FMI 2.0, one scalar variable per element, ``q[1]`` …
  ``q[n]``, ``M0[i,j]``; value references numbered element by element in the layout's order (at n = 2
  exactly those of FMI2.xml);
* ``variants/FMI3_arrays.xml`` and ``variants/buildDescription.xml``: FMI 3.0, one array variable per
  vector with ``<Dimension valueReference>`` of the structural parameter ``n`` (1..NTSMC_NMAX, default 2);
* ``variants/FMI2_int.xml``, ``variants/FMI3_int.xml``: the integer-coded twin of the two-joint controller
  (``ntsmc_controller_int_fmi2.fmu``, ``_fmi3.fmu``, packed with the same binaries), for masters that ignore
  enumerations (OSP libcosim, Ecos): the enumerations ``law``, ``anti_windup`` and ``discretisation`` declared
  FMI 2.0 ``Integer`` / FMI 3.0 ``Int64`` (the type through which the binary serves them) with the items'
  range as min and max; every value reference, name, start value and the token as in FMI2.xml / FMI3.xml.
* ``variants/clocked/`` and ``variants/n_clocked/`` (FMI3.xml, buildDescription.xml): the
  two-joint and the array controller with the sample clock (`CLOCK_NAME`), a time-based periodic input
  clock of interval Ts whose inputs and outputs are its clocked variables, for Co-Simulation with event
  mode and Scheduled Execution (docs/use/clocks.md).

    python -m ntsmc.fmu_xml [--check]    # rewrite the files (or only check that they are current)
"""

from __future__ import annotations

import argparse
import math
import sys
import uuid
from dataclasses import dataclass, replace
from pathlib import Path
from xml.sax.saxutils import quoteattr

from ntsmc.atomic import write_text
from ntsmc.registry import ARM_PARAMS, ENUMERATIONS, GAINS, LAWS, Range

NMAX = 8  # NTSMC_NMAX of fmu_src/core/ntsmc_core.h
FMI2_JOINTS = (1, 3, 6)  # the extra FMI 2.0 controllers (fmus.cmake: NTSMC_FMI2_JOINTS)
CONTROLLER_DIR = Path(__file__).resolve().parent.parent / "fmu_src" / "Controller"
VARIANTS_DIR = CONTROLLER_DIR / "variants"
_NAMESPACE = uuid.UUID("58fc917e-d28c-4c6b-b4a9-9f630a65f321")  # the two-joint controller's token


@dataclass(frozen=True)
class Var:
    """One entry of the layout: shape 'scalar', 'vector' (per joint) or 'matrix' (n × n)."""

    name: str
    type: str  # Float64, Int32, Boolean, Enumeration (of the registry's ENUMERATIONS[name])
    shape: str
    causality: str
    variability: str
    description: str
    start: object = None  # a number, a bool, or a function of the joint index (vectors) / (i, j) (M0)
    unit: str = ""
    initial: str = ""
    min: str = ""
    max: str = ""


def _gain(key: str) -> Var:
    p = GAINS[key]
    shape = "vector" if p.shape == "joint" else "scalar"
    text = f"{p.equation}: {p.description} {p.key} ({p.range.text.removeprefix('must be ')})"
    return Var(key, "Float64", shape, "parameter", "tunable", text, p.default, p.unit, "exact")


def _arm(key: str) -> Var:
    p = ARM_PARAMS[key]
    rng = p.range.text.removeprefix("must be ")
    mn = "0" if not p.range.lo_open else ""
    return Var(
        key,
        "Float64",
        "scalar",
        "parameter",
        "tunable",
        f"Built-in nominal arm (n = 2): {p.description} ({rng})",
        p.default,
        p.unit,
        "exact",
        min=mn,
    )


def _input(name: str, text: str, unit: str) -> Var:
    return Var(name, "Float64", "vector", "input", "continuous", text, 0.0, unit)


def _output(name: str, text: str, unit: str = "") -> Var:
    return Var(name, "Float64", "vector", "output", "continuous", text, None, unit, "calculated")


def layout(n: int) -> list[Var]:
    """The controller's variables in value-reference order (config.h's CONTROLLER_VARIABLES).

    A gain of the registry not listed here comes after the listed variables, in the registry's order: a
    gain added later appends its value references, so that every earlier one stays.
    """
    listed = _listed(n)
    names = {v.name for v in listed}
    return listed + [_gain(k) for k in GAINS if k not in names]


def _listed(n: int) -> list[Var]:
    laws = ", ".join(f"{law.id} {law.title} {law.equations}" for law in LAWS)
    return [
        Var("time", "Float64", "scalar", "independent", "continuous", "Simulation time", unit="s"),
        Var("law", "Enumeration", "scalar", "parameter", "fixed", f"Control law: {laws}", 0, "", "exact"),
        Var(
            "use_external_reference",
            "Boolean",
            "scalar",
            "parameter",
            "fixed",
            "true: the reference comes from the inputs q_d, qdot_d, qddot_d; false: the internal reference "
            "q_d,i = offset_i + amplitude_i sin(omega t + phase_i), (50) by default",
            False,
            initial="exact",
        ),
        Var(
            "use_external_model",
            "Boolean",
            "scalar",
            "parameter",
            "fixed",
            "true: the nominal model comes from the inputs M0 and h0 = C0 + G0; false: the built-in two-link arm "
            "(48) with m1, m2, l1, l2, g, only for n = 2",
            n != 2,
            initial="exact",
        ),
        _gain("beta1"),
        _gain("beta2"),
        _gain("alpha"),
        _gain("lambda"),
        _gain("eps_guard"),
        _gain("k1"),
        _gain("k2"),
        _gain("eta"),
        _gain("boundary_layer"),
        _gain("beta"),
        _gain("eta1"),
        _gain("eta2"),
        _gain("gamma"),
        _gain("phi"),
        Var("offset", "Float64", "vector", "parameter", "tunable", "Internal reference: offset", 1.0, "rad", "exact"),
        Var(
            "amplitude",
            "Float64",
            "vector",
            "parameter",
            "tunable",
            "Internal reference: amplitude",
            0.2,
            "rad",
            "exact",
        ),
        Var(
            "omega",
            "Float64",
            "scalar",
            "parameter",
            "tunable",
            "Internal reference: angular frequency (>= 0)",
            0.5 * math.pi,
            "rad/s",
            "exact",
            min="0",
        ),
        Var(
            "phase",
            "Float64",
            "vector",
            "parameter",
            "tunable",
            "Internal reference: phase",
            lambda i: -0.5 * math.pi if i == 1 else 0.0,
            "rad",
            "exact",
        ),
        _arm("m1"),
        _arm("m2"),
        _arm("l1"),
        _arm("l2"),
        _arm("g"),
        _input("q", "Measured joint angle", "rad"),
        _input("qdot", "Measured joint angular velocity", "rad/s"),
        _input("q_d", "Reference angle (used if use_external_reference)", "rad"),
        _input("qdot_d", "Reference velocity (used if use_external_reference)", "rad/s"),
        _input("qddot_d", "Reference acceleration (used if use_external_reference)", "rad/s2"),
        Var(
            "M0",
            "Float64",
            "matrix",
            "input",
            "continuous",
            "Nominal inertia matrix M0, row-major (used if use_external_model; symmetric positive definite)",
            lambda i, j: 1.0 if i == j else 0.0,
            "kg.m2",
        ),
        _input("h0", "Nominal C0 + G0 (used if use_external_model)", "N.m"),
        _output(
            "tau", "Control torque u_k from the inputs at the current communication point, held until the next", "N.m"
        ),
        _output("s", "Sliding variable: surface (3) for laws 0-3, e + beta sig(edot)^gamma for law 4"),
        _output("e", "Tracking error q - q_d", "rad"),
        _output("edot", "Tracking error velocity qdot - qdot_d", "rad/s"),
        Var(
            "z",
            "Float64",
            "vector",
            "output",
            "discrete",
            "Super-twisting integral state z_k of (30) and (32) (stays at its start value for laws 1-4); the start "
            "value is z(0)",
            0.0,
            "rad/s2",
            "exact",
        ),
        Var(
            "compensate_delay",
            "Boolean",
            "scalar",
            "parameter",
            "fixed",
            (
                "true: when q and qdot were not set since the last doStep (a master that steps every FMU, then "
                "exchanges), predict them at the current time by one RK4 step of the nominal model with the "
                "held torque plus the residual of an earlier step held at the nearest torque (docs/equations.md, "
                "Stale measurement); false: use the "
                "inputs as they are, except with discretisation = implicit, which predicts them in either case"
            ),
            False,
            initial="exact",
        ),
        _gain("tau_max"),
        Var(
            "anti_windup",
            "Enumeration",
            "scalar",
            "parameter",
            "fixed",
            (
                "What z of (30) does while a torque saturates: 0 none (plain saturation, z integrates on), 1 "
                "conditioned (a step that would deepen the saturation is dropped and z stays in the box of the "
                "torques the actuator can give; docs/equations.md, Actuator limits)"
            ),
            1,
            initial="exact",
        ),
        Var(
            "discretisation",
            "Enumeration",
            "scalar",
            "parameter",
            "fixed",
            (
                "Sampled form of the switching term of (20), (30): 0 explicit (forward Euler of (30), sign(s) "
                "in (20)), 1 implicit (the implicit super-twisting step for law 0, the projection sign law for "
                "law 1, each with the residual estimate and the zero-order-hold landing; other laws refuse it)"
            ),
            0,
            initial="exact",
        ),
        Var(
            "Ts",
            "Float64",
            "scalar",
            "parameter",
            "fixed",
            (
                "Sample time the implicit discretisation assumes; doStep's communication step must equal "
                "it when discretisation = 1 (> 0)"
            ),
            1e-4,
            "s",
            "exact",
        ),
    ]


def _fmt(value: object) -> str:
    if isinstance(value, float) and math.isinf(value):
        return "INF" if value > 0 else "-INF"  # xs:double spells infinity INF
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    return repr(float(value))


def elements(v: Var, n: int) -> list[tuple[str, object, str]]:
    """(name, start, description) of each scalar element of v for n joints."""

    def start(*idx: int) -> object:
        return v.start(*idx) if callable(v.start) else v.start

    if v.shape == "scalar":
        return [(v.name, v.start, v.description)]
    if v.shape == "vector":
        return [(f"{v.name}[{i + 1}]", start(i), f"{v.description}, joint {i + 1}") for i in range(n)]
    return [
        (f"{v.name}[{i + 1},{j + 1}]", start(i, j), f"{v.description}: row {i + 1}, column {j + 1}")
        for i in range(n)
        for j in range(n)
    ]


def token(identifier: str) -> str:
    """The instantiation token (FMI 2.0 guid) of a variant: a name-based UUID, stable across builds."""
    return "{" + str(uuid.uuid5(_NAMESPACE, identifier)) + "}"


_UNITS = """  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="1/s"><BaseUnit s="-1"/></Unit>
    <Unit name="1/s2"><BaseUnit s="-2"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
    <Unit name="rad/s2"><BaseUnit rad="1" s="-2"/></Unit>
    <Unit name="rad/s3"><BaseUnit rad="1" s="-3"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logEvents" description="Mode changes: instantiation, initialization, parameters accepted, \
termination, reset"/>
    <Category name="logStatusWarning" description="Warnings"/>
    <Category name="logStatusError" description="Refused calls and failed steps, with the reason (on by default)"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="10" stepSize="1e-4"/>
"""


def _type_definitions(fmi: int) -> str:
    """<TypeDefinitions> of the enumerations (registry ENUMERATIONS), placed before <LogCategories>."""
    rows = ["  <TypeDefinitions>"]
    for e in ENUMERATIONS.values():
        items = [
            f'      <Item name={quoteattr(it.name)} value="{it.value}" description={quoteattr(it.description)}/>'
            for it in e.items
        ]
        if fmi == 2:
            rows += [f'    <SimpleType name="{e.type_name}">', "      <Enumeration>"]
            rows += ["  " + r for r in items] + ["      </Enumeration>", "    </SimpleType>"]
        else:
            rows += [f'    <EnumerationType name="{e.type_name}">'] + items + ["    </EnumerationType>"]
    return "\n".join(rows) + "\n  </TypeDefinitions>\n"


def _units(fmi: int, *, integer_coded: bool = False) -> str:
    """The unit definitions, type definitions, log categories and default experiment of a description
    (integer_coded: the twin's, which declares no enumeration type)."""
    if integer_coded:
        return _UNITS
    head, tail = _UNITS.split("\n  <LogCategories>", 1)
    return f"{head}\n{_type_definitions(fmi)}\n  <LogCategories>{tail}"


def integer_coded(variables: list[Var], fmi: int) -> list[Var]:
    """The variables of the integer-coded twin: each enumeration declared FMI 2.0 Integer / FMI 3.0 Int64 (the
    type of the calls that serve it, model.h accessType), min and max its items' values; the rest as it is."""
    out = []
    for v in variables:
        if v.type == "Enumeration":
            values = [it.value for it in ENUMERATIONS[v.name].items]
            v = replace(v, type="Int32" if fmi == 2 else "Int64", min=str(min(values)), max=str(max(values)))
        out.append(v)
    return out


def _description(n: int | None) -> str:
    joints = "n joints (the structural parameter n)" if n is None else f"{n} joint{'s' if n != 1 else ''}"
    return (
        "Nonsingular terminal sliding-mode controllers of Tran and Kang (2015) for a model M0 qddot + h0 = tau of "
        f"{joints}: ST-NTSMC, NTSMC (sign, sat, smooth) and C-TSMC, sampled at the communication step"
    )


def _dependencies(name: str, i: int, index: dict[str, int], n: int) -> list[int]:
    """The element indices (FMI 2.0) an output element depends on (i is 0-based)."""

    def vec(v: str, j: int) -> int:
        return index[f"{v}[{j + 1}]"]

    inputs = [k for k in ("q", "qdot", "q_d", "qdot_d", "qddot_d")]
    if name == "tau":
        deps = [vec(v, j) for v in inputs for j in range(n)]
        deps += [index[f"M0[{a + 1},{b + 1}]"] for a in range(n) for b in range(n)]
        deps += [vec("h0", j) for j in range(n)]
        return deps
    if name == "s":  # r = eps^T eps couples every joint's angle error
        return (
            [vec("q", j) for j in range(n)] + [vec("qdot", i)] + [vec("q_d", j) for j in range(n)] + [vec("qdot_d", i)]
        )
    if name == "e":
        return [vec("q", i), vec("q_d", i)]
    if name == "edot":
        return [vec("qdot", i), vec("qdot_d", i)]
    return []


# The descriptions of the two-joint controller's elements (FMI2.xml, FMI3.xml), by variable: {j} the joint,
# {i}, {j} the row and column of M0. A variable not listed has the description of the n-joint variants.
TWO_JOINT_TEXT: dict[str, str] = {
    "law": (
        "Control law: 0 ST-NTSMC (28)-(30), 1 NTSMC (20) with sign(s), 2 NTSMC with sat(s/boundary_layer), "
        "3 NTSMC with s/(||s||+boundary_layer) (Remark 8), 4 C-TSMC (52)"
    ),
    "use_external_model": (
        "true: the nominal model comes from the inputs M0 and h0 = C0 + G0; false: the built-in two-link arm "
        "(48) with m1, m2, l1, l2, g"
    ),
    "beta1": "Surface (3): linear gain beta1, joint {j} (> 0)",
    "beta2": "Surface (3): terminal gain beta2, joint {j} (> 0)",
    "alpha": "Surface (3): exponent alpha, 0 < alpha < 1",
    "lambda": (
        "Surface (3): decay rate lambda of the terminal term e^(-lambda t), t counted from the start time (> 0)"
    ),
    "eps_guard": "Surface (3): error norm below which (eps^T eps)^-alpha is frozen, the guard at eps = 0 (> 0)",
    "k1": "ST-NTSMC (30): super-twisting gain k1, joint {j} (> 0)",
    "k2": "ST-NTSMC (30): super-twisting integral gain k2, joint {j} (> 0)",
    "eta": "NTSMC (20): switching gain eta, joint {j} (> 0)",
    "boundary_layer": "NTSMC (20), Remark 8: boundary layer of sat and smooth switching (> 0)",
    "beta": "C-TSMC (52): surface gain beta, joint {j} (> 0)",
    "eta1": "C-TSMC (52): linear reaching gain eta1, joint {j} (> 0)",
    "eta2": "C-TSMC (52): power reaching gain eta2, joint {j} (> 0)",
    "gamma": "C-TSMC (52): surface exponent gamma, 1 < gamma < 2",
    "phi": "C-TSMC (52): reaching exponent phi, 0 < phi < 1",
    "offset": "Internal reference: offset of joint {j}",
    "amplitude": "Internal reference: amplitude of joint {j}",
    "phase": "Internal reference: phase of joint {j}",
    "m1": "Built-in nominal arm: mass of link 1 (> 0)",
    "m2": "Built-in nominal arm: mass of link 2 (> 0)",
    "l1": "Built-in nominal arm: length of link 1 (> 0)",
    "l2": "Built-in nominal arm: length of link 2 (> 0)",
    "g": "Built-in nominal arm: gravity (>= 0)",
    "q": "Measured angle of joint {j}",
    "qdot": "Measured angular velocity of joint {j}",
    "q_d": "Reference angle of joint {j} (used if use_external_reference)",
    "qdot_d": "Reference velocity of joint {j} (used if use_external_reference)",
    "qddot_d": "Reference acceleration of joint {j} (used if use_external_reference)",
    "M0": "Nominal inertia matrix M0, row {i}, column {j} (used if use_external_model)",
    "h0": "Nominal C0 + G0, joint {j} (used if use_external_model)",
    "tau": (
        "Control torque of joint {j}: u_k from the inputs at the current communication point, to be held until the next"
    ),
    "s": "Sliding variable of joint {j}: surface (3) for laws 0-3, e + beta sig(edot)^gamma for law 4",
    "e": "Tracking error q - q_d of joint {j}",
    "edot": "Tracking error velocity qdot - qdot_d of joint {j}",
    "z": (
        "Super-twisting integral state z_k of (30) and (32), joint {j} (stays at its start value for laws 1-4); "
        "the start value is z(0)"
    ),
    "tau_max": (
        "Actuator limit of (47): the applied torque tau[{j}] is clamped to [-tau_max[{j}], tau_max[{j}]] "
        "(> 0; INF: no limit)"
    ),
}
TWO_JOINT_IDENT = "ntsmc_controller"
# what the integer-coded twin's description adds to the two-joint controller's
_CODED = (
    "; integer-coded: law, anti_windup and discretisation are integers holding the codes that the enumeration "
    "FMU of the same binaries names (for masters that ignore enumerations)"
)
_TWO_JOINT_DESCRIPTION = (
    "Nonsingular terminal sliding-mode controllers of Tran and Kang (2015) for a two-joint arm: ST-NTSMC, NTSMC "
    "(sign, sat, smooth) and C-TSMC, sampled at the communication step"
)


def two_joint_elements(v: Var) -> list[tuple[str, object, str]]:
    """(name, start, description) of each element of v in the two-joint controller."""
    text = TWO_JOINT_TEXT.get(v.name)
    out = elements(v, 2)
    if text is None:
        return out
    if v.shape == "scalar":
        return [(name, start, text) for name, start, _ in out]
    if v.shape == "vector":
        return [(name, start, text.format(j=k + 1)) for k, (name, start, _) in enumerate(out)]
    return [(name, start, text.format(i=k // 2 + 1, j=k % 2 + 1)) for k, (name, start, _) in enumerate(out)]


def _declared(v: Var) -> str:
    """The declaredType attribute of an enumeration (its type in <TypeDefinitions>), else nothing."""
    return f' declaredType="{ENUMERATIONS[v.name].type_name}"' if v.type == "Enumeration" else ""


def _value_attrs(v: Var, start: object) -> str:
    """The start, unit, min and max attributes of an element (a start given as text is written as it is)."""
    out = "" if start is None else f' start="{start if isinstance(start, str) else _fmt(start)}"'
    out += f' unit="{v.unit}"' if v.unit else ""
    out += f' min="{v.min}"' if v.min else ""
    return out + (f' max="{v.max}"' if v.max else "")


def fmi2(n: int, *, two_joint: bool = False, coded: bool = False) -> str:
    """modelDescription.xml (FMI 2.0 template for CMake's configure_file) of the n-joint controller.

    two_joint (n = 2): the two-joint controller ``ntsmc_controller`` (Controller/FMI2.xml), whose token CMake
    fills in from config.h; with coded, its integer-coded twin (variants/FMI2_int.xml, `integer_coded`).
    """
    ident = TWO_JOINT_IDENT if two_joint else f"ntsmc_controller_n{n}"
    rows: list[str] = []
    index: dict[str, int] = {}
    vr = 0
    for v in integer_coded(layout(n), 2) if coded else layout(n):
        for name, start, text in two_joint_elements(v) if two_joint else elements(v, n):
            index[name] = vr + 1
            attrs = f'name="{name}" valueReference="{vr}" description={quoteattr(text)} causality="{v.causality}"'
            attrs += f' variability="{v.variability}"'
            if v.initial and (two_joint or not (v.causality == "output" and v.initial == "calculated")):
                attrs += f' initial="{v.initial}"'
            tag = {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean", "Enumeration": "Enumeration"}[v.type]
            inner = _declared(v) + _value_attrs(v, start)
            rows.append(
                f"    <!-- index {vr + 1} -->\n    <ScalarVariable {attrs}>\n      <{tag}{inner}/>\n"
                "    </ScalarVariable>"
            )
            vr += 1
    outputs = [(v.name, i) for v in layout(n) if v.causality == "output" for i in range(n)]
    out_rows = [
        f'      <Unknown index="{index[f"{name}[{i + 1}]"]}" dependencies="'
        + " ".join(map(str, _dependencies(name, i, index, n)))
        + '"/>'
        for name, i in outputs
    ]
    init_rows = [f'      <Unknown index="{index[f"{name}[{i + 1}]"]}"/>' for name, i in outputs if name != "z"]
    text = (_TWO_JOINT_DESCRIPTION + (_CODED if coded else "")) if two_joint else _description(n)
    return f"""<?xml version="1.0" encoding="UTF-8"?>
{_generated(two_joint and not coded)}<fmiModelDescription
  fmiVersion="2.0"
  modelName="{ident}"
  description="{text}"
  guid="{"@INSTANTIATION_TOKEN@" if two_joint else token(ident)}"
  version="@NTSMC_FMU_VERSION@"
  generationTool="ntsmc"
  license="BSD-2-Clause"
  variableNamingConvention="structured"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="{ident}"
    needsExecutionTool="false"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="false">
    <SourceFiles>
      <File name="fmi2Functions.c"/>
      <File name="cosimulation.c"/>
      <File name="model.c"/>
      <File name="ntsmc_core.c"/>
      <File name="ntsmc_actuator.c"/>
    </SourceFiles>
  </CoSimulation>

{_units(2, integer_coded=coded)}
  <ModelVariables>
{chr(10).join(rows)}
  </ModelVariables>

  <ModelStructure>
    <Outputs>
{chr(10).join(out_rows)}
    </Outputs>
    <InitialUnknowns>
{chr(10).join(init_rows)}
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
"""


def _generated(two_joint: bool) -> str:
    """The marker line of a variant; none in the two-joint descriptions, which stay as they were first published."""
    return (
        ""
        if two_joint
        else "<!-- generated by `python -m ntsmc.fmu_xml` from ntsmc/registry.py: edit that, not this file -->\n"
    )


CLOCK_NAME = "sample_clock"
CLOCKED_SUFFIX = "_clocked"  # of the model identifier of a clocked variant


def _clocked_attrs(v: Var, clock_vr: int | None) -> str:
    """variability and clocks of an input or output of a clocked variant (clock_vr), else variability."""
    if clock_vr is None or v.causality not in ("input", "output"):
        return f' variability="{v.variability}"'
    return f' variability="discrete" clocks="{clock_vr}"'


def _clock_row(vr: int) -> str:
    """The sample clock: fixed periodic, its interval the fixed parameter Ts (fmi3GetIntervalDecimal), shift 0."""
    text = (
        "Sample clock of the law: ticks at the start time + k Ts; at each tick the outputs are computed from "
        "the inputs set for it and the controller state advances over Ts (fmi3GetIntervalDecimal gives Ts)"
    )
    return (
        f'    <Clock name="{CLOCK_NAME}" valueReference="{vr}" description={quoteattr(text)} causality="input" '
        'variability="discrete" intervalVariability="fixed" priority="0"/>'
    )


def fmi3_two_joint(*, coded: bool = False, clocked: bool = False) -> str:
    """modelDescription.xml (FMI 3.0 template) of the two-joint controller: one scalar variable per element.

    coded: of its integer-coded twin, variants/FMI3_int.xml (`integer_coded`); clocked: the variant
    ``ntsmc_controller_clocked`` with the sample clock after every variable.
    """
    clock_vr = sum(len(two_joint_elements(v)) for v in layout(2)) if clocked else None
    ident = TWO_JOINT_IDENT + (CLOCKED_SUFFIX if clocked else "")
    rows: list[str] = []
    vrs: dict[str, int] = {}
    vr = 0
    for v in integer_coded(layout(2), 3) if coded else layout(2):
        for name, start, text in two_joint_elements(v):
            vrs[name] = vr
            attrs = f'name="{name}" valueReference="{vr}" description={quoteattr(text)}'
            attrs += f' causality="{v.causality}"' + _clocked_attrs(v, clock_vr)
            if v.initial:
                attrs += f' initial="{v.initial}"'
            attrs += _declared(v) + _value_attrs(v, start)
            rows.append(f"    <{v.type} {attrs}/>")
            vr += 1
    if clock_vr is not None:
        rows.append(_clock_row(clock_vr))
    index = {name: k + 1 for name, k in vrs.items()}
    outputs = [(v.name, i) for v in layout(2) if v.causality == "output" for i in range(2)]
    structure = [
        f'    <Output valueReference="{vrs[f"{name}[{i + 1}]"]}" dependencies="'
        + " ".join(str(k - 1) for k in _dependencies(name, i, index, 2))
        + '"/>'
        for name, i in outputs
    ]
    if not clocked:  # a clocked output is initialized at the clock's first tick, not declared (optional in FMI 3.0)
        structure += [
            f'    <InitialUnknown valueReference="{vrs[f"{name}[{i + 1}]"]}"/>' for name, i in outputs if name != "z"
        ]
    units = _units(3, integer_coded=coded)
    tail = _fmi3_tail(ident, units, rows, structure, clocked)
    if clocked:
        description = f"{_TWO_JOINT_DESCRIPTION}; the sample clock as an FMI 3.0 clock"
        return _fmi3_document(ident, description, token(ident), tail, marked=True)
    description = _TWO_JOINT_DESCRIPTION + (_CODED if coded else "")
    return _fmi3_document(TWO_JOINT_IDENT, description, "@INSTANTIATION_TOKEN@", tail, marked=coded)


def _fmi3_document(ident: str, description: str, token_text: str, tail: str, *, marked: bool) -> str:
    """An FMI 3.0 modelDescription: the head naming the model and its token, then `tail` (_fmi3_tail); marked:
    with the generated-file marker line (every variant; the published two-joint description has none)."""
    return f"""<?xml version="1.0" encoding="UTF-8"?>
{_generated(not marked)}<fmiModelDescription
  fmiVersion="3.0"
  modelName="{ident}"
  description="{description}"
  instantiationToken="{token_text}"
{tail}"""


N_VR = len(layout(2))  # the value reference of the structural parameter n: after every variable of the layout


def fmi3_arrays(*, clocked: bool = False) -> str:
    """modelDescription.xml (FMI 3.0 template) of the array controller, sized by the structural parameter n.

    clocked: the variant ``ntsmc_controller_n_clocked`` with the sample clock after n.
    """
    ident = "ntsmc_controller_n" + (CLOCKED_SUFFIX if clocked else "")
    clock_vr = N_VR + 1 if clocked else None
    rows: list[str] = []
    vrs: dict[str, int] = {}
    variables = layout(2)
    for vr, v in enumerate(variables):
        vrs[v.name] = vr
        attrs = f'name="{v.name}" valueReference="{vr}" description={quoteattr(v.description)}'
        attrs += f' causality="{v.causality}"' + _clocked_attrs(v, clock_vr)
        if v.initial:
            attrs += f' initial="{v.initial}"'
        if v.shape == "scalar":
            start = v.start
        else:  # the start values at the default n = 2
            start = " ".join(_fmt(s) for _, s, _ in elements(v, 2)) if v.start is not None else None
        if v.name == "use_external_model":
            start = False
        attrs += _declared(v) + _value_attrs(v, start)
        if v.shape == "scalar":
            rows.append(f"    <{v.type} {attrs}/>")
        else:
            dims = f'<Dimension valueReference="{N_VR}"/>' * (1 if v.shape == "vector" else 2)
            rows.append(f"    <{v.type} {attrs}>{dims}</{v.type}>")
    assert len(variables) == N_VR, len(variables)
    rows.append(
        f'    <Int32 name="n" valueReference="{N_VR}" description="Number of joints: the size of every per-joint '
        f'array (M0: n x n); the built-in arm model needs n = 2" causality="structuralParameter" variability="fixed" '
        f'start="2" min="1" max="{NMAX}"/>'
    )
    if clock_vr is not None:
        rows.append(_clock_row(clock_vr))
    inputs = ["q", "qdot", "q_d", "qdot_d", "qddot_d", "M0", "h0"]
    deps = {
        "tau": inputs,
        "s": ["q", "qdot", "q_d", "qdot_d"],
        "e": ["q", "q_d"],
        "edot": ["qdot", "qdot_d"],
        "z": [],
    }
    structure = [
        f'    <Output valueReference="{vrs[name]}" dependencies="{" ".join(str(vrs[d]) for d in ds)}"/>'
        for name, ds in deps.items()
    ]
    if not clocked:  # as in fmi3_two_joint
        structure += [f'    <InitialUnknown valueReference="{vrs[name]}"/>' for name in ("tau", "s", "e", "edot")]
    tail = _fmi3_tail(ident, _units(3), rows, structure, clocked)
    return _fmi3_document(ident, _description(None), token(ident), tail, marked=True)


def _fmi3_tail(ident: str, units: str, rows: list[str], structure: list[str], clocked: bool) -> str:
    """The description after its instantiationToken; clocked: event mode and Scheduled Execution, no FMU state."""
    text = _FMI3_TAIL.format(ident=ident, units=units, rows="\n".join(rows), structure="\n".join(structure))
    if not clocked:
        return text
    text = text.replace('canGetAndSetFMUState="true"', 'canGetAndSetFMUState="false"')
    text = text.replace('canSerializeFMUState="true"', 'canSerializeFMUState="false"')
    return text.replace(
        '    hasEventMode="false"/>\n',
        '    hasEventMode="true"\n    providesEvaluateDiscreteStates="false"/>\n\n'
        f'  <ScheduledExecution\n    modelIdentifier="{ident}"\n    needsExecutionTool="false"\n'
        '    canBeInstantiatedOnlyOncePerProcess="false"\n    canGetAndSetFMUState="false"\n'
        '    canSerializeFMUState="false"\n    providesDirectionalDerivatives="false"\n'
        '    providesAdjointDerivatives="false"/>\n',
    )


# an FMI 3.0 description after its instantiationToken
_FMI3_TAIL = """  version="@NTSMC_FMU_VERSION@"
  generationTool="ntsmc"
  license="BSD-2-Clause"
  variableNamingConvention="structured">

  <CoSimulation
    modelIdentifier="{ident}"
    needsExecutionTool="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canGetAndSetFMUState="true"
    canSerializeFMUState="true"
    providesDirectionalDerivatives="false"
    providesAdjointDerivatives="false"
    canHandleVariableCommunicationStepSize="true"
    maxOutputDerivativeOrder="0"
    providesIntermediateUpdate="false"
    mightReturnEarlyFromDoStep="false"
    canReturnEarlyAfterIntermediateUpdate="false"
    hasEventMode="false"/>

{units}
  <ModelVariables>
{rows}
  </ModelVariables>

  <ModelStructure>
{structure}
  </ModelStructure>

</fmiModelDescription>
"""


_BUILD_MARKER = "<!-- generated by `python -m ntsmc.fmu_xml`: edit that, not this file -->\n"


def build_description(*, two_joint: bool = False, clocked: bool = False) -> str:
    """sources/buildDescription.xml of the array controller (two_joint: of the two-joint one; clocked: of its
    clocked variant)."""
    ident, marker = (TWO_JOINT_IDENT, "") if two_joint else ("ntsmc_controller_n", _BUILD_MARKER)
    arrays = "" if two_joint else '\n      <PreprocessorDefinition name="NTSMC_FMI3_ARRAYS"/>'
    if clocked:
        ident, marker = ident + CLOCKED_SUFFIX, _BUILD_MARKER
        arrays += '\n      <PreprocessorDefinition name="NTSMC_CLOCKED"/>'
    return f"""<?xml version="1.0" encoding="UTF-8"?>
{marker}<fmiBuildDescription fmiVersion="3.0">
  <BuildConfiguration modelIdentifier="{ident}" \
description="C99; link with the math library (-lm) where it is separate">
    <SourceFileSet language="C99">
      <SourceFile name="fmi3Functions.c"/>
      <SourceFile name="cosimulation.c"/>
      <SourceFile name="model.c"/>
      <SourceFile name="ntsmc_core.c"/>
      <SourceFile name="ntsmc_actuator.c"/>
      <PreprocessorDefinition name="FMI_VERSION" value="3"/>{arrays}
    </SourceFileSet>
    <Library name="m" external="true" description="libm (sin, cos, exp, pow, sqrt, ceil)"/>
  </BuildConfiguration>
</fmiBuildDescription>
"""


# ---------------------------------------------------------------------------------- the proof's preconditions
CONTRACTS_H = CONTROLLER_DIR.parent / "core" / "ntsmc_contracts.h"
CONTRACT_BEGIN = "    // generated by `python -m ntsmc.fmu_xml` from the registry's GAINS: edit that, not these lines\n"
CONTRACT_END = "    // end generated\n"
# the ACSL predicate of each kind of registry range (ntsmc_contracts.h defines them)
_RANGE_PREDICATE = {
    Range(0.0, math.inf): "positive",
    Range(0.0, 1.0): "open_unit",
    Range(1.0, 2.0): "open_1_2",
    Range(0.0, math.inf, hi_open=False): "positive_or_inf",
}


def _range_term(key: str) -> str:
    """The contract's term for gain `key`: its range's predicate, for each joint where it is per joint."""
    param = GAINS[key]
    if param.choices:
        return f"0 <= p->{key} <= {len(param.choices) - 1}"
    kind = _RANGE_PREDICATE.get(param.range)
    if kind is None:
        raise ValueError(f"gain {key}: no ACSL predicate for its range {param.range} (add one to ntsmc_contracts.h)")
    if param.shape == "joint":
        return f"(\\forall integer i; 0 <= i < p->n ==> {kind}(p->{key}[i]))"
    return f"{kind}(p->{key})"


def _box_term(key: str, x: str) -> str | None:
    """The analysis box's term for gain `key` at `x` (None: the exponents range over their whole open ranges)."""
    param = GAINS[key]
    if param.choices or _RANGE_PREDICATE.get(param.range) in ("open_unit", "open_1_2"):
        return None
    if key == "eps_guard":
        return f"in_box({x}, NTSMC_BOX_EPS_GUARD_LO, NTSMC_BOX_EPS_GUARD_HI)"
    if _RANGE_PREDICATE[param.range] == "positive_or_inf":
        return f"limit_in_box({x})"
    return f"in_box({x}, NTSMC_BOX_GAIN_LO, NTSMC_BOX_GAIN_HI)"


def contract_predicates() -> str:
    """ntsmc_registry_ranges (every gain in its registry range) and ntsmc_gains_in_box (the analysis box inside
    them), as the generated lines of ntsmc_contracts.h hold them."""
    ranges = [f"0 <= p->law <= {len(LAWS) - 1} && 1 <= p->n <= {NMAX}"] + [_range_term(k) for k in GAINS]
    # the implicit discretisation exists for the laws that take the gain (the first ones by id)
    implicit = [law.id for law in LAWS if "discretisation" in law.gains]
    if implicit != list(range(len(implicit))):
        raise ValueError(f"the laws with the implicit discretisation are not the first ones: {implicit}")
    ranges.append(f"(p->discretisation == 1 ==> p->law <= {max(implicit)})")
    joint = [t for k in GAINS if GAINS[k].shape == "joint" and (t := _box_term(k, f"p->{k}[i]"))]
    scalar = [t for k in GAINS if GAINS[k].shape != "joint" and (t := _box_term(k, f"p->{k}"))]
    lines = ["    predicate ntsmc_registry_ranges(ntsmc_law_params *p) ="]
    lines += [f"      {t}" + (" &&" if i < len(ranges) - 1 else ";") for i, t in enumerate(ranges)]
    lines += ["    predicate ntsmc_gains_in_box(ntsmc_law_params *p) =", "      (\\forall integer i; 0 <= i < p->n ==>"]
    lines += [f"         {t}" + (" &&" if i < len(joint) - 1 else ") &&") for i, t in enumerate(joint)]
    lines += [f"      {t}" + (" &&" if i < len(scalar) - 1 else ";") for i, t in enumerate(scalar)]
    return "\n".join(lines) + "\n"


def contracts_header() -> str:
    """ntsmc_contracts.h with its generated lines current (the rest of the file is written by hand)."""
    text = CONTRACTS_H.read_text(encoding="utf-8")
    a, b = text.index(CONTRACT_BEGIN) + len(CONTRACT_BEGIN), text.index(CONTRACT_END)
    return text[:a] + contract_predicates() + text[b:]


def files() -> dict[Path, str]:
    """Every generated file, by path: the two-joint controller's in Controller/, the variants' in variants/."""
    out = {
        CONTROLLER_DIR / "FMI2.xml": fmi2(2, two_joint=True),
        CONTROLLER_DIR / "FMI3.xml": fmi3_two_joint(),
        CONTROLLER_DIR / "buildDescription.xml": build_description(two_joint=True),
    }
    out[VARIANTS_DIR / "FMI2_int.xml"] = fmi2(2, two_joint=True, coded=True)
    out[VARIANTS_DIR / "FMI3_int.xml"] = fmi3_two_joint(coded=True)
    out.update({VARIANTS_DIR / f"FMI2_n{n}.xml": fmi2(n) for n in FMI2_JOINTS})
    out[VARIANTS_DIR / "FMI3_arrays.xml"] = fmi3_arrays()
    out[VARIANTS_DIR / "buildDescription.xml"] = build_description()
    # the clocked variants, a folder each: an FMU packs its build description as sources/buildDescription.xml
    out[VARIANTS_DIR / "clocked" / "FMI3.xml"] = fmi3_two_joint(clocked=True)
    out[VARIANTS_DIR / "clocked" / "buildDescription.xml"] = build_description(two_joint=True, clocked=True)
    out[VARIANTS_DIR / "n_clocked" / "FMI3.xml"] = fmi3_arrays(clocked=True)
    out[VARIANTS_DIR / "n_clocked" / "buildDescription.xml"] = build_description(clocked=True)
    out[CONTRACTS_H] = contracts_header()
    return out


def main(argv: list[str] | None = None) -> int:
    """Write (or with --check compare) the generated descriptions of fmu_src/Controller/."""
    ap = argparse.ArgumentParser(prog="python -m ntsmc.fmu_xml", description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="only check that the committed files are current")
    args = ap.parse_args(argv)
    generated = files()
    stale = [path for path, text in generated.items() if not path.is_file() or path.read_text() != text]
    if args.check:
        for path in stale:
            print(f"{path} is not current: run python -m ntsmc.fmu_xml", file=sys.stderr)
        return 1 if stale else 0
    for path in stale:
        write_text(path, generated[path])
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
