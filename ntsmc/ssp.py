"""The closed loop as an SSP 1.0 package (System Structure and Parameterization).

`export_ssp` writes one ``.ssp`` archive holding:

* ``resources/``: the controller FMU (the laws (20), (28)-(30), (52)) and the
  plant FMU (the arm (47)-(49)), both FMI 2.0 (the default, which every SSP
  engine loads) or both FMI 3.0. The controller is its integer-coded twin
  (``ntsmc_controller_int_fmi2.fmu``): OSP libcosim and Ecos, the engines that
  run SSP archives, ignore FMI enumerations, and in the twin ``law``,
  ``anti_windup`` and ``discretisation`` are integers (the same binaries);
* ``SystemStructure.ssd``: the system ``closed_loop`` with both components,
  a connector with its unit for every input and output of each FMU, the six
  connections plant.q[i], plant.qdot[i] → controller and controller.tau[i] →
  plant, the units (SI base-unit exponents, read from the FMUs'
  UnitDefinitions), the DefaultExperiment (start 0, stop T) and the
  communication step Ts as an OSP fixed-step annotation;
* one SSV parameter set per component for every named scenario of
  ntsmc.scenarios (``resources/<scenario>.controller.ssv``,
  ``resources/<scenario>.plant.ssv``): the controller's law, every gain at
  Table 1 (or the given overrides), the reference (50) and the nominal model;
  the plant's true parameters, (49) switched and scaled, its RK4 step and the
  initial state (51);
* the default SSD binds the ``paper`` sets (or those of the scenario asked
  for); each other scenario has a variant
  SSD ``<scenario>.ssd`` in the archive root (SSP 1.0, section 8: further SSD
  files in the root are variants of the system) binding its own sets.

The parameter names are those of the FMUs' modelDescription.xml: a value that
the Python side holds as one number for a variable the FMU declares per joint
(``k1`` → ``k1[1]``, ``k1[2]``) is written to each joint's variable, and a name
the FMU does not declare is an error, so a renamed FMU variable cannot be
silently skipped.

The connections give no evaluation order: engines that step every FMU and then
exchange (Jacobi order: OSP libcosim, Ecos) run the loop of
``ntsmc.fmu.cosimulate(..., coupling="jacobi")``.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

from ntsmc.atomic import atomic_path
from ntsmc.fmu import FMI_VERSIONS, controller_parameters, locate, plant_parameters
from ntsmc.laws import LAW_NAMES
from ntsmc.scenarios import SCENARIOS

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OSP_NS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
SSP_VERSION = "1.0"
DEFAULT_SSD = "SystemStructure.ssd"
SYSTEM_NAME = "closed_loop"
DEFAULT_SCENARIO = "paper"
FMU_MIME = "application/x-fmu-sharedlibrary"

# the loop's wiring: (from component, variable) -> (to component, variable)
CONNECTIONS: tuple[tuple[str, str, str, str], ...] = (
    *(("plant", f"{v}[{i}]", "controller", f"{v}[{i}]") for v in ("q", "qdot") for i in (1, 2)),
    *(("controller", f"tau[{i}]", "plant", f"tau[{i}]") for i in (1, 2)),
)
_BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
_ZIP_DATE = (2015, 1, 1, 0, 0, 0)  # fixed member times: the same inputs give the same archive bytes

# engines match the element names with these exact prefixes (libcosim reads the XML without namespaces)
for _prefix, _uri in (("ssd", SSD_NS), ("ssc", SSC_NS), ("ssv", SSV_NS), ("osp", OSP_NS)):
    ET.register_namespace(_prefix, _uri)


@dataclass(frozen=True)
class FMUVariable:
    """One variable of a modelDescription.xml, as an SSP connector or parameter needs it."""

    name: str
    type: str  # Real, Integer or Boolean (FMI 3 Float64/Int32/Int64 and every Enumeration are mapped)
    causality: str
    unit: str | None


@dataclass(frozen=True)
class FMUVariables:
    """The variables (type, causality, unit) and unit definitions of one FMU's modelDescription.xml."""

    path: Path
    fmi: int
    variables: dict[str, FMUVariable]
    units: dict[str, dict[str, float]]  # unit name -> BaseUnit attributes that are not 0 (factor, offset: not 1, 0)


def read_model(path: str | Path) -> FMUVariables:
    """Read the variables and UnitDefinitions of the FMU at `path` (FMI 2 or 3; FMI 3 types as FMI 2 names)."""
    from fmpy import read_model_description  # deferred: fmpy is slow to import

    md = read_model_description(str(path))
    # an Enumeration's parameter is an ssv:Integer holding the item's value: SSP 1.0's ssv:Enumeration names the
    # item, and libcosim reads only ssv:Real, Integer, Boolean and String; the integer-coded twin's FMI 3.0
    # Int64 is an ssv:Integer too (Ecos sets it through fmi3SetInt64)
    types = {"Float64": "Real", "Int32": "Integer", "Int64": "Integer", "Enumeration": "Integer"}
    variables: dict[str, FMUVariable] = {}
    for v in md.modelVariables:
        unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None)
        variables[v.name] = FMUVariable(v.name, types.get(str(v.type), str(v.type)), str(v.causality), unit)
    units: dict[str, dict[str, float]] = {}
    for u in md.unitDefinitions:
        base = u.baseUnit
        exps: dict[str, float] = {}
        if base is not None:
            for k in _BASE_UNITS:
                if getattr(base, k, 0):
                    exps[k] = int(getattr(base, k))
            if getattr(base, "factor", 1.0) not in (None, 1.0):
                exps["factor"] = float(base.factor)
            if getattr(base, "offset", 0.0) not in (None, 0.0):
                exps["offset"] = float(base.offset)
        units[u.name] = exps
    return FMUVariables(path=Path(path), fmi=int(str(md.fmiVersion).split(".")[0]), variables=variables, units=units)


def fmu_values(model: FMUVariables, values: Mapping[str, float | int | bool]) -> dict[str, float | int | bool]:
    """`values` keyed by the FMU's variable names: a scalar for a per-joint variable goes to each `name[i]`."""
    out: dict[str, float | int | bool] = {}
    for name, value in values.items():
        if name in model.variables:
            out[name] = value
            continue
        per_joint = sorted(v for v in model.variables if v.startswith(name + "[") and v.endswith("]"))
        if not per_joint:
            raise ValueError(f"{model.path.name} declares no variable {name!r} (nor {name}[i])")
        for v in per_joint:
            out[v] = value
    return out


def _fmt(value: float | int | bool, typ: str) -> str:
    if typ == "Boolean":
        return "true" if value else "false"
    if typ == "Integer":
        return str(int(value))
    if math.isinf(float(value)):  # xs:double spells them INF and -INF
        return "INF" if float(value) > 0 else "-INF"
    return repr(float(value))  # shortest repr that round-trips the double


def _units_element(tag: str, names: set[str], known: dict[str, dict[str, float]]) -> ET.Element | None:
    if not names:
        return None
    units = ET.Element(tag)
    for name in sorted(names):
        if name not in known:
            raise ValueError(f"unit {name!r} has no definition in the FMUs' UnitDefinitions")
        u = ET.SubElement(units, f"{{{SSC_NS}}}Unit", name=name)
        ET.SubElement(
            u,
            f"{{{SSC_NS}}}BaseUnit",
            {k: _fmt(v, "Integer" if k in _BASE_UNITS else "Real") for k, v in known[name].items()},
        )
    return units


def parameter_set(model: FMUVariables, name: str, values: Mapping[str, float | int | bool]) -> bytes:
    """The SSV document (SSP 1.0) of parameter set `name` for `model`, with the units it uses."""
    root = ET.Element(f"{{{SSV_NS}}}ParameterSet", version=SSP_VERSION, name=name)
    params = ET.SubElement(root, f"{{{SSV_NS}}}Parameters")
    used: set[str] = set()
    for vname, value in fmu_values(model, values).items():
        if isinstance(value, float) and value == math.inf:
            # +INF is a limit that is off (tau_max), the start value of every FMU variable that may hold it;
            # left to the start value, because libcosim does not parse INF
            continue
        var = model.variables[vname]
        if var.type not in ("Real", "Integer", "Boolean"):
            raise ValueError(f"{vname} is of type {var.type}, which an ntsmc parameter set does not hold")
        p = ET.SubElement(params, f"{{{SSV_NS}}}Parameter", name=vname)
        attrs = {"value": _fmt(value, var.type)}
        if var.type == "Real" and var.unit:
            attrs["unit"] = var.unit
            used.add(var.unit)
        ET.SubElement(p, f"{{{SSV_NS}}}{var.type}", attrs)
    units = _units_element(f"{{{SSV_NS}}}Units", used, model.units)
    if units is not None:
        root.append(units)
    return _xml(root)


def _xml(root: ET.Element) -> bytes:
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def system_description(
    models: Mapping[str, FMUVariables],
    sources: Mapping[str, str],
    bindings: Mapping[str, str],
    name: str,
    T: float,
    Ts: float,
) -> bytes:
    """The SSD document: components `models` (from `sources` in the archive) bound to the SSV files `bindings`."""
    root = ET.Element(f"{{{SSD_NS}}}SystemStructureDescription", version=SSP_VERSION, name=name)
    system = ET.SubElement(
        root, f"{{{SSD_NS}}}System", name=SYSTEM_NAME, description="ntsmc controller driving the two-link arm (47)-(49)"
    )
    elements = ET.SubElement(system, f"{{{SSD_NS}}}Elements")
    used: set[str] = set()
    for comp, model in models.items():
        el = ET.SubElement(elements, f"{{{SSD_NS}}}Component", name=comp, type=FMU_MIME, source=sources[comp])
        conns = ET.SubElement(el, f"{{{SSD_NS}}}Connectors")
        for var in model.variables.values():
            if var.causality not in ("input", "output"):
                continue
            c = ET.SubElement(conns, f"{{{SSD_NS}}}Connector", name=var.name, kind=var.causality)
            attrs = {}
            if var.type == "Real" and var.unit:
                attrs["unit"] = var.unit
                used.add(var.unit)
            ET.SubElement(c, f"{{{SSC_NS}}}{var.type}", attrs)
        pb = ET.SubElement(el, f"{{{SSD_NS}}}ParameterBindings")
        ET.SubElement(
            pb, f"{{{SSD_NS}}}ParameterBinding", type="application/x-ssp-parameter-set", source=bindings[comp]
        )
    connections = ET.SubElement(system, f"{{{SSD_NS}}}Connections")
    for a, av, b, bv in CONNECTIONS:
        for comp, var in ((a, av), (b, bv)):
            if var not in models[comp].variables:
                raise ValueError(f"{models[comp].path.name} declares no variable {var!r} for the connection")
        ET.SubElement(
            connections, f"{{{SSD_NS}}}Connection", startElement=a, startConnector=av, endElement=b, endConnector=bv
        )
    known = {k: v for m in models.values() for k, v in m.units.items()}
    units = _units_element(f"{{{SSD_NS}}}Units", used, known)
    if units is not None:
        root.append(units)
    exp = ET.SubElement(root, f"{{{SSD_NS}}}DefaultExperiment", startTime="0", stopTime=repr(float(T)))
    anns = ET.SubElement(exp, f"{{{SSD_NS}}}Annotations")
    ann = ET.SubElement(anns, f"{{{SSC_NS}}}Annotation", type="com.opensimulationplatform")
    alg = ET.SubElement(ann, f"{{{OSP_NS}}}Algorithm")
    ET.SubElement(alg, f"{{{OSP_NS}}}FixedStepAlgorithm", baseStepSize=repr(float(Ts)))
    return _xml(root)


def export_ssp(
    dest: str | Path,
    *,
    fmi: int = 2,
    law: str = "st-ntsmc",
    gains: Mapping[str, object] | None = None,
    scenario: str = DEFAULT_SCENARIO,
    controller_fmu: str | Path | None = None,
    plant_fmu: str | Path | None = None,
) -> Path:
    """Write the closed loop as an SSP 1.0 archive at `dest` (a ``.ssp`` file, or a directory: then
    ``dest/closed_loop.ssp``); return its path.

    fmi: 2 or 3, the version of both FMUs; law: the controller's law (a name
    of ntsmc.laws.LAW_NAMES) in every parameter set; gains: overrides of
    Table 1 with the Python laws' keyword names; scenario: the named
    scenario that ``SystemStructure.ssd`` binds (every other one is a variant
    SSD; engines that read only the default SSD, such as Ecos, run this one);
    controller_fmu: the controller to pack, by default the integer-coded twin
    (ntsmc.fmu.locate(..., integer_coded=True)).
    The archive is written to a
    temporary file next to `dest` and moved into place; an FMU it packs is
    never overwritten. ValueError for a bad argument or an FMU that lacks a
    variable of the loop; ntsmc.atomic.WriteError (an OSError) for a `dest` that cannot be written.
    """

    if fmi not in FMI_VERSIONS:
        raise ValueError(f"fmi must be 2 or 3; got {fmi!r}")
    if law not in LAW_NAMES:
        raise ValueError(f"law must be one of {', '.join(LAW_NAMES)}; got {law!r}")
    dest = Path(dest)
    if scenario not in SCENARIOS:
        raise ValueError(f"scenario must be one of {', '.join(SCENARIOS)}; got {scenario!r}")
    if dest.is_dir():
        dest = dest / "closed_loop.ssp"
    if dest.suffix != ".ssp":
        raise ValueError(f"the SSP file name must end in .ssp; got {str(dest)!r}")
    paths = {
        "controller": Path(controller_fmu or locate("controller", fmi, integer_coded=True)),
        "plant": Path(plant_fmu or locate("plant", fmi)),
    }
    for p in paths.values():
        if not p.is_file():
            raise ValueError(f"{p} is not a file")
        if dest.exists() and dest.resolve() == p.resolve():
            raise ValueError(f"{dest} is an input FMU; choose another file name")
    models = {comp: read_model(p) for comp, p in paths.items()}
    for m in models.values():
        if m.fmi != fmi:
            raise ValueError(f"{m.path.name} is an FMI {m.fmi} FMU; the SSP is for FMI {fmi}")
    sources = {comp: f"resources/{p.name}" for comp, p in paths.items()}
    files: dict[str, bytes] = {}
    for sname, make in SCENARIOS.items():
        sc = make()
        values = {"controller": controller_parameters(law, gains, sc), "plant": plant_parameters(sc)}
        bindings = {}
        for comp in models:
            arcname = f"resources/{sname}.{comp}.ssv"
            files[arcname] = parameter_set(models[comp], sname, values[comp])
            bindings[comp] = arcname
        ssd = DEFAULT_SSD if sname == scenario else f"{sname}.ssd"
        files[ssd] = system_description(models, sources, bindings, f"ntsmc {sname}", float(sc.T), float(sc.Ts))
    with atomic_path(dest) as tmp, zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as z:
        for arcname in sorted(files, key=lambda n: (n != DEFAULT_SSD, n)):
            z.writestr(zipfile.ZipInfo(arcname, _ZIP_DATE), files[arcname], compress_type=zipfile.ZIP_DEFLATED)
        for comp, p in paths.items():
            # the FMU is already compressed: stored as it is
            z.writestr(zipfile.ZipInfo(sources[comp], _ZIP_DATE), p.read_bytes(), compress_type=zipfile.ZIP_STORED)
    return dest
