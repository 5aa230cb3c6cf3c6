"""The copies that must exist agree with ntsmc.registry: the C core's enum, defaults and ranges, both
controller modelDescription.xml files, the plant's, and the Python laws' defaults.

The C sources and the XML files are written by hand (reviewable in a diff, like Reference-FMUs'), so
each shared name, id, default, range and unit is checked here against the registry: a gain renamed
or re-ranged in one place fails this file, not a user.
"""

from __future__ import annotations

import ast
import inspect
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from ntsmc import native
from ntsmc.actuator import ACTUATOR_KEYS
from ntsmc.laws import CTSMC, NTSMC, STNTSMC, make_law
from ntsmc.plants import ArmParams, ArmPlant, TwoLinkArm
from ntsmc.registry import (
    ANTI_WINDUP,
    ARM_PARAMS,
    CONTROLLER_OPTIONS,
    DISCRETISATION,
    ENUMERATIONS,
    GAINS,
    LAW_NAMES,
    LAWS,
    TERMS49,
    Param,
    Range,
    get_law,
    law_gains,
)

SRC = Path(__file__).resolve().parents[1] / "fmu_src"
# The non-gain parameters of the controller FMU: the law switch, the reference (50) and the nominal arm
CONTROLLER_OTHER = {
    "law",
    "use_external_reference",
    "use_external_model",
    "offset[1]",
    "offset[2]",
    "amplitude[1]",
    "amplitude[2]",
    "omega",
    "phase[1]",
    "phase[2]",
    "Ts",  # the sample time the implicit discretisation assumes (the loop's Ts elsewhere)
    *ARM_PARAMS,
    *CONTROLLER_OPTIONS,
}


def _variables(model: str, fmi: int, path: Path | None = None) -> dict[str, dict[str, str | None]]:
    """name -> {start, unit, min, max, causality, description} from fmu_src/<model>/FMI<fmi>.xml (or `path`)."""
    root = ET.parse(path or SRC / model / f"FMI{fmi}.xml").getroot()
    out: dict[str, dict[str, str | None]] = {}
    for v in root.find("ModelVariables"):
        typed = v if fmi == 3 else next(iter(v))
        out[v.get("name", "")] = {
            "start": typed.get("start"),
            "unit": typed.get("unit"),
            "min": typed.get("min"),
            "max": typed.get("max"),
            "causality": v.get("causality"),
            "description": v.get("description"),
            "tag": typed.tag,
            "declaredType": typed.get("declaredType"),
        }
    return out


def _enumerations(path: Path, fmi: int) -> dict[str, list[tuple[str, int, str]]]:
    """type name -> its items (name, value, description) from the <TypeDefinitions> of the file at `path`."""
    root = ET.parse(path).getroot()
    types = root.find("TypeDefinitions")
    assert types is not None, path
    out: dict[str, list[tuple[str, int, str]]] = {}
    for t in types:
        items = t.find("Enumeration") if fmi == 2 else t
        assert t.tag == ("SimpleType" if fmi == 2 else "EnumerationType") and items is not None, (path, t.tag)
        out[t.get("name", "")] = [
            (i.get("name", ""), int(i.get("value", "")), i.get("description", "")) for i in items.iter("Item")
        ]
    return out


def _check_enumerations(path: Path, fmi: int) -> None:
    """law, anti_windup and discretisation are enumerations whose items are the registry's, in its order."""
    variables = _variables("Controller", fmi, path)
    expected = {e.type_name: [(it.name, it.value, it.description) for it in e.items] for e in ENUMERATIONS.values()}
    assert _enumerations(path, fmi) == expected
    for name, e in ENUMERATIONS.items():
        v = variables[name]
        assert (v["tag"], v["declaredType"]) == ("Enumeration", e.type_name), (path, name)
        assert int(v["start"] or "-1") in {it.value for it in e.items}, (path, name)
    # the registry's items are the laws' ids and names and the actuator options' indices and names
    assert [(it.value, it.name) for it in ENUMERATIONS["law"].items] == [(law.id, law.name) for law in LAWS]
    assert [it.name for it in ENUMERATIONS["anti_windup"].items] == list(ANTI_WINDUP)
    assert [it.name for it in ENUMERATIONS["discretisation"].items] == list(DISCRETISATION)


def _probes(r: Range) -> list[tuple[float, bool]]:
    """Values on both sides of each end of the range, with whether the range holds them."""
    out = [(math.nan, False), (math.inf, math.isinf(r.hi) and not r.hi_open), (-math.inf, False)]
    for end, is_open, inside in ((r.lo, r.lo_open, 1.0), (r.hi, r.hi_open, -1.0)):
        if math.isfinite(end):
            out += [
                (end, not is_open),
                (math.nextafter(end, end + inside), True),
                (math.nextafter(end, end - inside), False),
            ]
    return out


@pytest.mark.parametrize("law", LAWS, ids=lambda law: law.name)
def test_the_c_enum_names_each_law_with_its_registry_id(law) -> None:
    p = native.law_params(law.name)
    assert p.law == law.id
    p.law = max(x.id for x in LAWS) + 1
    with pytest.raises(ValueError) as info:
        native.check_params(p)
    for other in LAWS:  # the C message lists every id with the registry's name
        assert f"{other.id} {other.name}" in str(info.value)
    assert f"0..{len(LAWS) - 1}" in str(info.value)


def test_the_python_laws_defaults_are_the_registry_defaults() -> None:
    """The constructors of (20), (28)-(30) and (52) default every gain to the registry's value, and take it from
    there: no default of theirs is a number typed in ntsmc/laws.py."""
    keys = {p.py: k for k, p in GAINS.items()}
    seen = set()
    for cls in (NTSMC, STNTSMC, CTSMC):
        for name, prm in inspect.signature(cls).parameters.items():
            if name in ("model", "switching"):
                continue
            assert prm.default == GAINS[keys[name]].default, (cls.__name__, name)
            seen.add(keys[name])
    assert seen == {k for law in LAWS for k in law.gains} - set(ACTUATOR_KEYS)
    tree = ast.parse((Path(__file__).resolve().parents[1] / "ntsmc" / "laws.py").read_text())
    typed = [
        (node.name, d.value)
        for node in ast.walk(tree)
        if isinstance(node, ast.FunctionDef) and node.name == "__init__"
        for d in node.args.defaults
        if isinstance(d, ast.Constant) and isinstance(d.value, (int, float)) and not isinstance(d.value, bool)
    ]
    assert typed == []


def test_the_c_defaults_are_the_registry_defaults() -> None:
    p, a = native.core_defaults()
    for key, g in GAINS.items():
        got = list(getattr(p, key)) if g.shape == "joint" else [getattr(p, key)]
        assert got == [g.default] * len(got), key
    assert {k: getattr(a, k) for k in ARM_PARAMS} == {k: p.default for k, p in ARM_PARAMS.items()}


@pytest.mark.parametrize("key", [k for k, g in GAINS.items() if not g.choices])
def test_the_c_check_and_the_registry_allow_the_same_values(key: str) -> None:
    g = GAINS[key]
    law = next(law.name for law in LAWS if key in law.gains)
    for value, allowed in _probes(g.range):
        assert g.range.contains(value) == allowed, (key, value)
        p = native.law_params(law)
        if g.shape == "joint":
            getattr(p, key)[1] = value
        else:
            setattr(p, key, value)
        if allowed:
            native.check_params(p)
        else:
            with pytest.raises(ValueError) as info:  # the C message: "<name> = v is invalid: <name> <range text>"
                native.check_params(p)
            assert f"is invalid: {key} {g.range.text}" in str(info.value), (key, value)
        with pytest.raises(ValueError) if not allowed else _nothing():
            law_gains(law, {key: value})


@pytest.mark.parametrize("key", [k for k, g in GAINS.items() if g.choices])
def test_a_choice_is_its_name_or_its_code_in_the_registry_and_the_c_check(key: str) -> None:
    g = GAINS[key]
    law = next(law.name for law in LAWS if key in law.gains)
    for code, name in enumerate(g.choices):
        assert law_gains(law, {key: name})[key] == float(code) == law_gains(law, {key: code})[key]
        p = native.law_params(law)
        setattr(p, key, code)
        native.check_params(p)
    for bad in (len(g.choices), -1, 0.5, "other", True, math.nan):
        with pytest.raises(ValueError, match=f"{key} must be one of {', '.join(g.choices)}"):
            law_gains(law, {key: bad})
    for bad_code in (len(g.choices), -1):
        p = native.law_params(law)
        setattr(p, key, bad_code)
        with pytest.raises(ValueError, match=f"{key} must be one of {', '.join(g.choices)}"):
            native.check_params(p)


def test_the_implicit_discretisation_is_refused_where_it_is_not_defined() -> None:
    for law in LAWS:
        if "discretisation" in law.gains:
            continue
        with pytest.raises(ValueError, match="discretisation is not a gain of"):
            law_gains(law.name, {"discretisation": "implicit"})
        p = native.law_params(law.name)
        p.discretisation = 1  # the C check refuses it on its own too
        with pytest.raises(ValueError, match="implicit is defined for st-ntsmc"):
            native.check_params(p)


class _nothing:
    def __enter__(self) -> None:
        return None

    def __exit__(self, *exc: object) -> None:
        return None


@pytest.mark.parametrize("fmi", (2, 3))
def test_the_controller_model_description_has_every_gain_at_its_default(fmi: int) -> None:
    variables = _variables("Controller", fmi)
    params = {n for n, v in variables.items() if v["causality"] == "parameter"}
    gain_names = {name for g in GAINS.values() for name in g.fmi_names()}
    assert params == gain_names | CONTROLLER_OTHER  # no gain the registry does not know, none missing
    for g in GAINS.values():
        for name in g.fmi_names():
            v = variables[name]
            assert float(v["start"] or "nan") == g.default, name
            assert (v["unit"] or "") == g.unit, name
            assert g.equation.split(",")[0] in (v["description"] or ""), name  # cites the paper's equation
            _check_min_max(name, v, g)
    _check_enumerations(SRC / "Controller" / f"FMI{fmi}.xml", fmi)
    law = variables["law"]
    for law_spec in LAWS:  # the description lists every law's id
        assert f"{law_spec.id} " in (law["description"] or "")


def _check_min_max(name: str, v: dict[str, str | None], p: Param) -> None:
    """FMI's min/max are inclusive: present only where the registry's range is closed at that end."""
    if v["min"] is not None:
        assert not p.range.lo_open and float(v["min"]) == p.range.lo, name
    if v["max"] is not None:
        assert not p.range.hi_open and float(v["max"]) == p.range.hi, name


@pytest.mark.parametrize("fmi", (2, 3))
@pytest.mark.parametrize("model", ("Controller", "Plant"))
def test_arm_parameters_agree_with_the_registry(model: str, fmi: int) -> None:
    variables = _variables(model, fmi)
    for key, p in ARM_PARAMS.items():
        v = variables[key]
        assert float(v["start"] or "nan") == p.default and (v["unit"] or "") == p.unit, key
        _check_min_max(key, v, p)
    if model == "Plant":
        for key, p in TERMS49.items():
            v = variables[key]
            assert float(v["start"] or "nan") == p.default and (v["unit"] or "") == p.unit, key
            _check_min_max(key, v, p)


@pytest.mark.parametrize("name", LAW_NAMES)
def test_the_python_laws_take_the_registry_defaults(name: str) -> None:
    law = make_law(name, TwoLinkArm())
    for key, value in get_law(name).defaults().items():
        if key in ACTUATOR_KEYS:  # at their defaults the law is the plain one; the wrapper holds them otherwise
            wrapped = make_law(name, TwoLinkArm(), tau_max=1.0, **{key: value} if key != "tau_max" else {})
            got = getattr(wrapped, key)
            expected = [1.0] * 2 if key == "tau_max" else value
            assert (list(got) if hasattr(got, "__len__") else got) == expected, (name, key)
            assert not hasattr(law, "control_step")
            continue
        got = (
            getattr(law.surface_params, GAINS[key].py)
            if hasattr(law, "surface_params") and key in ("beta1", "beta2", "alpha", "lambda", "eps_guard")
            else getattr(law, key)
        )
        expected = list(value) if isinstance(value, tuple) else value
        assert (list(got) if hasattr(got, "__len__") else got) == expected, (name, key)


def test_python_arm_and_plant_defaults_are_the_registry_defaults() -> None:
    assert {k: getattr(ArmParams(), k) for k in ARM_PARAMS} == {k: p.default for k, p in ARM_PARAMS.items()}
    plant = ArmPlant()
    assert {k: getattr(plant, k) for k in TERMS49} == {k: p.default for k, p in TERMS49.items()}


@pytest.mark.parametrize(
    "value, message",
    [
        (True, "k1 must be a number or 2 numbers (one per joint), got True"),
        ("9", "k1 must be a number or 2 numbers (one per joint), got '9'"),
        ([9.0, "8"], "k1[2] must be a number, got '8'"),
        ([9.0, 8.0, 7.0], "k1 must be a number or 2 numbers (one per joint), got 3: [9, 8, 7]"),
        ([9.0, -8.0], "k1[2] = -8 is invalid: k1 must be finite and > 0"),
    ],
)
def test_a_gain_is_strictly_typed_and_named_in_every_message(value: object, message: str) -> None:
    with pytest.raises(ValueError) as info:
        law_gains("st-ntsmc", {"k1": value})
    assert str(info.value) == message


def test_lambda_has_one_spelling() -> None:
    with pytest.raises(ValueError, match="lam is not a gain of st-ntsmc"):
        law_gains("st-ntsmc", {"lam": 3.0})
    assert law_gains("st-ntsmc", {"lambda": 3})["lambda"] == 3.0


@pytest.mark.parametrize("fmi", (2, 3))
def test_the_controller_inputs_are_those_of_the_model_description(fmi: int) -> None:
    from ntsmc.fmu import CONTROLLER_INPUTS

    variables = _variables("Controller", fmi)
    assert tuple(n for n, v in variables.items() if v["causality"] == "input") == CONTROLLER_INPUTS


# ---- the controllers for other joint counts (fmu_src/Controller/variants/, ntsmc.fmu_xml) --------

VARIANTS = SRC / "Controller" / "variants"
# (file, FMI version, joint count of its names; None: FMI 3.0 arrays named by the registry key)
VARIANT_FILES = [(f"FMI2_n{n}.xml", 2, n) for n in (1, 3, 6)] + [("FMI3_arrays.xml", 3, None)]


def _names(p: Param, n: int | None) -> list[str]:
    return [p.key] if n is None else p.fmi_names(n)


@pytest.mark.parametrize(("name", "fmi", "n"), VARIANT_FILES)
def test_the_n_joint_controller_descriptions_have_every_gain_at_its_default(name: str, fmi: int, n: int | None) -> None:
    variables = _variables("Controller", fmi, VARIANTS / name)
    params = {k for k, v in variables.items() if v["causality"] == "parameter"}
    per_joint = ("offset", "amplitude", "phase")
    other = {"law", "use_external_reference", "use_external_model", "omega", "Ts", *ARM_PARAMS, *CONTROLLER_OPTIONS}
    other |= {x for k in per_joint for x in ([k] if n is None else [f"{k}[{i + 1}]" for i in range(n)])}
    assert params == {x for g in GAINS.values() for x in _names(g, n)} | other
    for g in GAINS.values():
        for x in _names(g, n):
            v = variables[x]
            starts = [float(t) for t in (v["start"] or "nan").split()]
            # FMI 3.0 arrays: the start values of the default n = 2
            assert starts == [g.default] * (2 if n is None and g.shape == "joint" else 1), x
            assert (v["unit"] or "") == g.unit, x
            assert g.equation.split(",")[0] in (v["description"] or ""), x
            _check_min_max(x, v, g)
    for key, p in ARM_PARAMS.items():
        v = variables[key]
        assert float(v["start"] or "nan") == p.default and (v["unit"] or "") == p.unit, key
        _check_min_max(key, v, p)
    _check_enumerations(VARIANTS / name, fmi)
    if n is None:
        assert variables["n"]["causality"] == "structuralParameter"
        assert (variables["n"]["min"], variables["n"]["max"]) == ("1", str(native.NMAX))


@pytest.mark.parametrize(("name", "fmi", "n"), VARIANT_FILES)
def test_the_n_joint_controller_inputs_follow_the_two_joint_order(name: str, fmi: int, n: int | None) -> None:
    from ntsmc.fmu import CONTROLLER_INPUTS

    variables = _variables("Controller", fmi, VARIANTS / name)
    inputs = tuple(k for k, v in variables.items() if v["causality"] == "input")
    groups = list(dict.fromkeys(x.split("[")[0] for x in CONTROLLER_INPUTS))  # q, qdot, ..., M0, h0
    if n is None:
        assert inputs == tuple(groups)
    else:
        expected = [
            f"M0[{i + 1},{j + 1}]" if g == "M0" else f"{g}[{i + 1}]"
            for g in groups
            for i in range(n)
            for j in (range(n) if g == "M0" else [0])
        ]
        assert inputs == tuple(expected)


def test_the_joint_bound_is_the_c_cores() -> None:
    from ntsmc import fmu_xml

    header = (SRC / "core" / "ntsmc_core.h").read_text()
    assert f"#define NTSMC_NMAX {native.NMAX}\n" in header
    assert fmu_xml.NMAX == native.NMAX
    p = native.law_params("st-ntsmc")
    assert p.n == 2 and len(p.beta1) == native.NMAX


@pytest.mark.parametrize("fmi", (2, 3))
def test_the_controller_options_are_fixed_booleans_at_the_registry_default(fmi: int) -> None:
    """Each option of CONTROLLER_OPTIONS is a fixed Boolean parameter of both modelDescriptions, its start value
    the registry's default, its description naming the derivation; and the C start value is the same."""
    root = ET.parse(SRC / "Controller" / f"FMI{fmi}.xml").getroot()
    elements = {v.get("name"): v for v in root.find("ModelVariables")}
    for key, option in CONTROLLER_OPTIONS.items():
        v = elements[key]
        typed = v if fmi == 3 else next(iter(v))
        assert typed.tag == "Boolean", key
        assert (v.get("causality"), v.get("variability"), v.get("initial")) == ("parameter", "fixed", "exact"), key
        assert typed.get("start") == str(option.default).lower(), key
        assert option.section in (v.get("description") or ""), key


@pytest.mark.parametrize("fmi", (2, 3))
def test_the_controller_fmu_starts_each_option_at_the_registry_default(unzipped_fmu, fmi: int) -> None:
    from fmi_driver import OK, Instance

    with Instance(unzipped_fmu("controller", fmi)) as inst:
        inst.init()  # FMI 2.0 allows a get from initialization mode on
        status, values = inst.get(list(CONTROLLER_OPTIONS), "Boolean")
        assert status == OK, inst.text()
        assert values == [o.default for o in CONTROLLER_OPTIONS.values()]
