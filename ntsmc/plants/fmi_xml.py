"""The modelDescription.xml templates of the Servo and Chain FMUs, written from the registry.

The committed templates (fmu_src/Servo/FMI2.xml, FMI3.xml, buildDescription.xml; fmu_src/Chain/ntsmc_chain<n>/
FMI2.xml, FMI3.xml, buildDescription.xml and chain_size.h, which carries the size and the size's own instantiation
token) are this module's output, so that the FMU build needs no Python; tests/test_plants.py checks that
they are still equal to it, and that the C variable tables (Servo/config.h, Chain/config.h) give
the same names in the same value-reference order. Regenerate with
``python -m ntsmc.plants.fmi_xml`` after changing a parameter in ntsmc.registry.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

from ntsmc.fmu_xml import token as variant_token
from ntsmc.registry import CHAIN_PARAMS, SERVO_PARAMS, Param, get_model

CHAIN_SIZES = (3, 6)  # the chain FMUs built (fmu_src/fmus.cmake)
UNITS = {
    "s": '<BaseUnit s="1"/>',
    "rad": '<BaseUnit rad="1"/>',
    "rad/s": '<BaseUnit rad="1" s="-1"/>',
    "rad/s2": '<BaseUnit rad="1" s="-2"/>',
    "N.m": '<BaseUnit kg="1" m="2" s="-2"/>',
    "N.m.s/rad": '<BaseUnit kg="1" m="2" s="-1" rad="-1"/>',
    "kg": '<BaseUnit kg="1"/>',
    "kg.m2": '<BaseUnit kg="1" m="2"/>',
    "m": '<BaseUnit m="1"/>',
    "m/s2": '<BaseUnit m="1" s="-2"/>',
}


@dataclass(frozen=True)
class Var:
    """One FMU variable in value-reference order."""

    name: str
    causality: str  # independent, parameter, input, output
    variability: str  # continuous, tunable, fixed
    description: str
    start: str | None = None
    unit: str = ""
    kind: str = "Float64"  # or Boolean
    initial: str | None = None
    min: str | None = None


def _num(x: float) -> str:
    return repr(float(x))


def _param(key: str, p: Param, index: int = 0) -> Var:
    rng = p.range.text.removeprefix("must be ")
    what = p.description
    if index:
        what = what.replace("link i", f"link {index}").replace("joint i", f"joint {index}")
    return Var(
        f"{key}[{index}]" if index else key,
        "parameter",
        "tunable",
        f"{what[0].upper()}{what[1:]}, {p.unit or 'no unit'} ({rng})",
        _num(p.default or 0.0),
        p.unit,
        initial="exact",
        min=None if p.range.lo_open else _num(p.range.lo),
    )


def _common(friction: str) -> list[Var]:
    return [
        Var(
            "friction",
            "parameter",
            "fixed",
            f"{friction} acts on the plant (the nominal outputs M0, h0 leave it out)",
            "true",
            kind="Boolean",
            initial="exact",
        ),
        Var(
            "h_max",
            "parameter",
            "tunable",
            "Largest RK4 step: a communication step H takes ceil(H/h_max) steps of equal size (> 0)",
            "0.0001",
            "s",
            initial="exact",
        ),
    ]


def _state_and_nominal(n: int, q0: tuple[float, ...], torque: str) -> list[Var]:
    out = [
        Var(f"tau[{i + 1}]", "input", "continuous", f"{torque} {i + 1}, held over the step", "0.0", "N.m")
        for i in range(n)
    ]
    out += [
        Var(
            f"q[{i + 1}]",
            "output",
            "continuous",
            f"Angle of joint {i + 1}; the start value is q(0)",
            _num(q0[i]),
            "rad",
            initial="exact",
        )
        for i in range(n)
    ]
    out += [
        Var(
            f"qdot[{i + 1}]",
            "output",
            "continuous",
            f"Angular velocity of joint {i + 1}; the start value is qdot(0)",
            "0.0",
            "rad/s",
            initial="exact",
        )
        for i in range(n)
    ]
    return out


def _nominal(n: int, servo: bool) -> list[Var]:
    m_unit, h_unit = "kg.m2", "N.m"
    h0 = [
        Var(
            f"h0[{i + 1}]",
            "output",
            "continuous",
            f"Nominal h0 = C0 + G0 of joint {i + 1} at the current state, for a controller's use_external_model",
            unit=h_unit,
        )
        for i in range(n)
    ]
    m0 = [
        Var(
            f"M0[{i + 1},{j + 1}]",
            "output",
            "continuous",
            f"Nominal inertia matrix M0, row {i + 1}, column {j + 1}, at the current state",
            unit=m_unit,
        )
        for i in range(n)
        for j in range(n)
    ]
    return (m0 + h0) if servo else (h0 + m0)


def servo_variables() -> list[Var]:
    """The Servo FMU's variables, in the order of fmu_src/Servo/config.h."""
    spec = get_model("servo")
    out = [Var("time", "independent", "continuous", "Simulation time", unit="s")]
    out += [_param(k, p) for k, p in SERVO_PARAMS.items()]
    out += _common("The Coulomb friction tau_c tanh(qdot/v_s)")
    out += _state_and_nominal(1, spec.q0, "Motor torque of joint")
    out += _nominal(1, servo=True)
    return out


def chain_variables(n: int) -> list[Var]:
    """The Chain FMU's variables for n links, in the order of fmu_src/Chain/config.h."""
    spec = get_model(f"chain{n}")
    out = [Var("time", "independent", "continuous", "Simulation time", unit="s")]
    out.append(_param("g", CHAIN_PARAMS["g"]))
    out += _common("The joint friction b_i qdot_i")
    for key in ("m", "l", "b"):
        p = CHAIN_PARAMS[key]
        out += [_param(key, p, i + 1) for i in range(n)]
    out += _state_and_nominal(n, spec.q0, "Applied torque of joint")
    out += _nominal(n, servo=False)
    return out


def _attrs(v: Var, vr: int, fmi: int) -> str:
    a = f'name={quoteattr(v.name)} valueReference="{vr}" description={quoteattr(v.description)} '
    a += f'causality="{v.causality}" variability="{v.variability}"'
    if v.initial:
        a += f' initial="{v.initial}"'
    return a


def _type_attrs(v: Var) -> str:
    t = ""
    if v.start is not None:
        t += f' start="{v.start}"'
    if v.unit:
        t += f' unit="{v.unit}"'
    if v.min is not None:
        t += f' min="{v.min}"'
    return t


def chain_token(n: int) -> str:
    """The instantiation token of ntsmc_chain<n>: a name-based UUID of the identifier, so that each size has its own
    (a chain3 modelDescription does not instantiate the chain6 binary), stable across builds."""
    return variant_token(f"ntsmc_chain{n}")


def model_description(
    identifier: str, description: str, variables: list[Var], fmi: int, token: str = "@INSTANTIATION_TOKEN@"
) -> str:
    """The modelDescription.xml template (CMake fills in @NTSMC_FMU_VERSION@, and @INSTANTIATION_TOKEN@ from the
    model's config.h where `token` is left at that placeholder)."""
    units = sorted({v.unit for v in variables if v.unit})
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', "<fmiModelDescription"]
    if fmi == 2:
        lines += [
            '  fmiVersion="2.0"',
            f'  modelName="{identifier}"',
            f"  description={quoteattr(description)}",
            f'  guid="{token}"',
        ]
    else:
        lines += [
            '  fmiVersion="3.0"',
            f'  modelName="{identifier}"',
            f"  description={quoteattr(description)}",
            f'  instantiationToken="{token}"',
        ]
    lines += [
        '  version="@NTSMC_FMU_VERSION@"',
        '  generationTool="ntsmc"',
        '  license="BSD-2-Clause"',
        '  variableNamingConvention="structured"' + ('\n  numberOfEventIndicators="0">' if fmi == 2 else ">"),
        "",
    ]
    if fmi == 2:
        lines += [
            "  <CoSimulation",
            f'    modelIdentifier="{identifier}"',
            '    needsExecutionTool="false"',
            '    canHandleVariableCommunicationStepSize="true"',
            '    canInterpolateInputs="false"',
            '    maxOutputDerivativeOrder="0"',
            '    canRunAsynchronuously="false"',
            '    canBeInstantiatedOnlyOncePerProcess="false"',
            '    canNotUseMemoryManagementFunctions="true"',
            '    canGetAndSetFMUstate="true"',
            '    canSerializeFMUstate="true"',
            '    providesDirectionalDerivative="false">',
            "    <SourceFiles>",
            '      <File name="fmi2Functions.c"/>',
            '      <File name="cosimulation.c"/>',
            '      <File name="model.c"/>',
            '      <File name="ntsmc_plants.c"/>',
            "    </SourceFiles>",
            "  </CoSimulation>",
        ]
    else:
        lines += [
            "  <CoSimulation",
            f'    modelIdentifier="{identifier}"',
            '    needsExecutionTool="false"',
            '    canBeInstantiatedOnlyOncePerProcess="false"',
            '    canGetAndSetFMUState="true"',
            '    canSerializeFMUState="true"',
            '    providesDirectionalDerivatives="false"',
            '    providesAdjointDerivatives="false"',
            '    canHandleVariableCommunicationStepSize="true"',
            '    maxOutputDerivativeOrder="0"',
            '    providesIntermediateUpdate="false"',
            '    mightReturnEarlyFromDoStep="false"',
            '    canReturnEarlyAfterIntermediateUpdate="false"',
            '    hasEventMode="false"/>',
        ]
    lines += ["", "  <UnitDefinitions>"]
    lines += [f'    <Unit name="{u}">{UNITS[u]}</Unit>' for u in units]
    lines += [
        "  </UnitDefinitions>",
        "",
        "  <LogCategories>",
        '    <Category name="logEvents" description="Mode changes: instantiation, initialization, parameters '
        'accepted, termination, reset"/>',
        '    <Category name="logStatusWarning" description="Warnings"/>',
        '    <Category name="logStatusError" description="Refused calls and failed steps, with the reason (on by '
        'default)"/>',
        "  </LogCategories>",
        "",
        '  <DefaultExperiment startTime="0" stopTime="5" stepSize="1e-4"/>',
        "",
        "  <ModelVariables>",
    ]
    outputs = []
    for vr, v in enumerate(variables):
        if v.causality == "output":
            outputs.append((vr, vr + 1))
        if fmi == 2:
            lines.append(f"    <!-- index {vr + 1} -->")
            lines.append(f"    <ScalarVariable {_attrs(v, vr, 2)}>")
            lines.append(f"      <{'Real' if v.kind == 'Float64' else 'Boolean'}{_type_attrs(v)}/>")
            lines.append("    </ScalarVariable>")
        else:
            lines.append(f"    <{v.kind} {_attrs(v, vr, 3)}{_type_attrs(v)}/>")
    lines += ["  </ModelVariables>", "", "  <ModelStructure>"]
    # the calculated outputs (M0, h0) are initial unknowns: they depend on the start state and parameters
    calculated = [(vr, vr + 1) for vr, v in enumerate(variables) if v.causality == "output" and v.initial is None]
    if fmi == 2:
        lines.append("    <Outputs>")
        lines += [f'      <Unknown index="{idx}" dependencies=""/>' for _, idx in outputs]
        lines.append("    </Outputs>")
        lines.append("    <InitialUnknowns>")
        lines += [f'      <Unknown index="{idx}"/>' for _, idx in calculated]
        lines.append("    </InitialUnknowns>")
    else:
        lines += [f'    <Output valueReference="{vr}" dependencies=""/>' for vr, _ in outputs]
        lines += [f'    <InitialUnknown valueReference="{vr}"/>' for vr, _ in calculated]
    lines += ["  </ModelStructure>", "", "</fmiModelDescription>", ""]
    return "\n".join(lines)


SERVO_DESCRIPTION = (
    "One-joint servo (motor, gear, load; viscous and smoothed Coulomb friction, gravity on the load) integrated "
    "by fixed-step RK4 with the motor torque held over each step; outputs its nominal M0, h0"
)


def chain_description(n: int) -> str:
    return (
        f"{n}-link planar chain (point masses at the link ends, viscous joint friction) integrated by fixed-step "
        "RK4 with the input torques held over each step; outputs its nominal M0 (row-major), h0 = C0 + G0"
    )


def templates(src: Path) -> dict[Path, str]:
    """Every template this module writes, by path under fmu_src/ (`src`)."""
    out = {
        src / "Servo" / f"FMI{v}.xml": model_description("ntsmc_servo", SERVO_DESCRIPTION, servo_variables(), v)
        for v in (2, 3)
    }
    for n in CHAIN_SIZES:
        for v in (2, 3):
            out[src / "Chain" / f"ntsmc_chain{n}" / f"FMI{v}.xml"] = model_description(
                f"ntsmc_chain{n}", chain_description(n), chain_variables(n), v, chain_token(n)
            )
        out[src / "Chain" / f"ntsmc_chain{n}" / "buildDescription.xml"] = build_description(f"ntsmc_chain{n}")
        out[src / "Chain" / f"ntsmc_chain{n}" / "chain_size.h"] = (
            f"/* The number of links of ntsmc_chain{n} (written by ntsmc/plants/fmi_xml.py). */\n"
            f"#define NTSMC_PLANT_N {n}\n"
            f"/* its instantiation token, the one of its modelDescription.xml */\n"
            f'#define NTSMC_CHAIN_TOKEN "{chain_token(n)}"\n'
        )
    out[src / "Servo" / "buildDescription.xml"] = build_description("ntsmc_servo")
    return out


def build_description(identifier: str) -> str:
    """sources/buildDescription.xml of an FMI 3.0 plant FMU."""
    what = "C99; link with the math library (-lm) where it is separate"
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiBuildDescription fmiVersion="3.0">
  <BuildConfiguration modelIdentifier="{identifier}" description="{what}">
    <SourceFileSet language="C99">
      <SourceFile name="fmi3Functions.c"/>
      <SourceFile name="cosimulation.c"/>
      <SourceFile name="model.c"/>
      <SourceFile name="ntsmc_plants.c"/>
      <PreprocessorDefinition name="FMI_VERSION" value="3"/>
    </SourceFileSet>
    <Library name="m" external="true" description="libm (sin, cos, tanh, sqrt, ceil)"/>
  </BuildConfiguration>
</fmiBuildDescription>
"""


def main() -> None:
    """Write the templates into the checkout's fmu_src/."""
    src = Path(__file__).resolve().parents[2] / "fmu_src"
    for path, text in templates(src).items():
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
