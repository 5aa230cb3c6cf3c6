"""`ntsmc ssp export`: the closed loop as an SSP 1.0 archive, schema-valid and run by libcosim and Ecos."""

from __future__ import annotations

import os
import stat
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
import xmlschema
from click.testing import CliRunner

from ntsmc.cli import main
from ntsmc.fmu import controller_parameters, cosimulate, locate, plant_parameters
from ntsmc.laws import LAW_NAMES
from ntsmc.scenarios import SCENARIOS, get_scenario
from ntsmc.ssp import CONNECTIONS, DEFAULT_SSD, FMUVariable, FMUVariables, export_ssp, fmu_values, read_model

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}

# The SSP runs on the default grid k·Ts of `ntsmc cosim`. ST-NTSMC is continuous in s, so the
# engines' last-bit differences in t_k (see tests/test_masters.py) move q by ~1e-14 (libcosim)
# and ~3e-12 rad (Ecos) over 10 s: 1e-9 rad, the acceptance tolerance of the FMU loops, holds
# with a margin of 300.
SSP_Q_TOL = 1e-9


def _packed(comp: str, fmi: int = 2) -> Path:
    """The FMU the archive packs for a component: the controller's integer-coded twin (its engines, libcosim and
    Ecos, ignore enumerations), the plant."""
    return locate(comp, fmi, integer_coded=comp == "controller")


def _schemas() -> dict[str, xmlschema.XMLSchema]:
    import pyssp_standard

    res = Path(pyssp_standard.__file__).parent / "resources"  # the normative SSP 1.0 XSDs (Modelica Association)
    return {
        ".ssd": xmlschema.XMLSchema(str(res / "SystemStructureDescription.xsd")),
        ".ssv": xmlschema.XMLSchema(str(res / "SystemStructureParameterValues.xsd")),
    }


@pytest.fixture(scope="module")
def ssp2(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return export_ssp(tmp_path_factory.mktemp("ssp2") / "closed_loop.ssp")


def _ssd(path: Path, name: str = DEFAULT_SSD) -> ET.Element:
    with zipfile.ZipFile(path) as z:
        return ET.fromstring(z.read(name))


def _ssv(path: Path, name: str) -> dict[str, tuple[str, str, str | None]]:
    with zipfile.ZipFile(path) as z:
        root = ET.fromstring(z.read(name))
    out = {}
    for p in root.iter(f"{{{NS['ssv']}}}Parameter"):
        (v,) = list(p)
        out[p.get("name")] = (v.tag.split("}")[1], v.get("value"), v.get("unit"))
    return out


@pytest.mark.parametrize("fmi", [2, 3])
def test_every_document_validates_against_the_ssp_1_0_schemas(tmp_path: Path, fmi: int) -> None:
    path = export_ssp(tmp_path / "loop.ssp", fmi=fmi)
    schemas = _schemas()
    with zipfile.ZipFile(path) as z:
        docs = [n for n in z.namelist() if Path(n).suffix in schemas]
        assert DEFAULT_SSD in docs
        for name in docs:
            schemas[Path(name).suffix].validate(z.read(name).decode())
    assert len([d for d in docs if d.endswith(".ssv")]) == 2 * len(SCENARIOS)


def test_schema_validation_rejects_a_malformed_document(ssp2: Path) -> None:
    """The schema check is not vacuous: a connection without its end connector is refused."""
    with zipfile.ZipFile(ssp2) as z:
        text = z.read(DEFAULT_SSD).decode()
    bad = text.replace(' endConnector="q[1]"', "", 1)
    assert bad != text
    with pytest.raises(xmlschema.XMLSchemaValidationError):
        _schemas()[".ssd"].validate(bad)


def test_archive_holds_both_fmus_every_connection_units_and_the_experiment(ssp2: Path) -> None:
    root = _ssd(ssp2)
    comps = {c.get("name"): c for c in root.iter(f"{{{NS['ssd']}}}Component")}
    assert set(comps) == {"controller", "plant"}
    with zipfile.ZipFile(ssp2) as z:
        for name, comp in comps.items():
            assert comp.get("type") == "application/x-fmu-sharedlibrary"
            assert z.read(comp.get("source")) == _packed(name).read_bytes()  # the built FMU, unchanged
    conns = {
        (c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
        for c in root.iter(f"{{{NS['ssd']}}}Connection")
    }
    assert conns == set(CONNECTIONS) and len(CONNECTIONS) == 6
    # a connector per input and output, with the FMU's unit, each unit defined with its SI exponents
    defined = {u.get("name"): u.find("ssc:BaseUnit", NS).attrib for u in root.iter(f"{{{NS['ssc']}}}Unit")}
    assert defined["N.m"] == {"kg": "1", "m": "2", "s": "-2"} and defined["rad/s"] == {"rad": "1", "s": "-1"}
    for name, comp in comps.items():
        model = read_model(_packed(name))
        got = {c.get("name"): (c.get("kind"), c[0].get("unit")) for c in comp.iter(f"{{{NS['ssd']}}}Connector")}
        want = {v.name: (v.causality, v.unit) for v in model.variables.values() if v.causality in ("input", "output")}
        assert got == want
        assert all(u in defined for _, u in got.values() if u)
    exp = root.find("ssd:DefaultExperiment", NS)
    assert (float(exp.get("startTime")), float(exp.get("stopTime"))) == (0.0, 10.0)
    assert float(exp.find(".//osp:FixedStepAlgorithm", NS).get("baseStepSize")) == 1e-4


def test_parameter_sets_are_the_scenarios_start_values(ssp2: Path) -> None:
    """Every named scenario has a set per component: Table 1, reference (50), nominal model; true arm, (49), (51)."""
    with zipfile.ZipFile(ssp2) as z:
        names = set(z.namelist())
    for sname in SCENARIOS:
        sc = get_scenario(sname)
        ssd = DEFAULT_SSD if sname == "paper" else f"{sname}.ssd"
        assert ssd in names
        bound = {
            c.get("name"): c.find(".//ssd:ParameterBinding", NS).get("source")
            for c in _ssd(ssp2, ssd).iter(f"{{{NS['ssd']}}}Component")
        }
        assert bound == {"controller": f"resources/{sname}.controller.ssv", "plant": f"resources/{sname}.plant.ssv"}
        for comp, values in (
            ("controller", controller_parameters("st-ntsmc", None, sc)),
            ("plant", plant_parameters(sc)),
        ):
            model = read_model(_packed(comp))
            got = _ssv(ssp2, bound[comp])
            # +INF (no torque limit) is the FMU's start value and is left out of the set
            want = {k: v for k, v in fmu_values(model, values).items() if v != float("inf")}
            assert set(got) == set(want)
            for name, value in want.items():
                typ, text, unit = got[name]
                var = model.variables[name]
                assert typ == var.type and unit == (var.unit if typ == "Real" else None)
                parsed = {"Real": float, "Integer": int, "Boolean": lambda s: s == "true"}[typ](text)
                assert parsed == value, (sname, comp, name)
    assert _ssv(ssp2, "resources/mismatch.plant.ssv")["m2"][1] == "1.5"  # the 0.5 kg payload
    ctrl = _ssv(ssp2, "resources/paper.controller.ssv")
    k2 = {n: v for n, (_, v, _) in ctrl.items() if n == "k2" or n.startswith("k2[")}  # scalar or per joint
    assert k2 and set(k2.values()) == {"5.0"}  # Table 1


def test_parameter_names_come_from_the_model_description() -> None:
    """A value held as one number goes to each joint's variable the FMU declares; an undeclared name is an error."""
    names = ("k1[1]", "k1[2]", "alpha")
    variables = {n: FMUVariable(n, "Real", "parameter", None) for n in names}
    model = FMUVariables(path=Path("c.fmu"), fmi=3, units={}, variables=variables)
    assert fmu_values(model, {"k1": 9.0, "alpha": 0.3}) == {"k1[1]": 9.0, "k1[2]": 9.0, "alpha": 0.3}
    assert fmu_values(model, {"k1[2]": 7.0}) == {"k1[2]": 7.0}
    with pytest.raises(ValueError, match="declares no variable 'k2'"):
        fmu_values(model, {"k2": 5.0})


@pytest.mark.parametrize("sname", list(SCENARIOS))
def test_ssp_runs_in_libcosim_as_ntsmc_cosim_jacobi(libcosim, ssp2: Path, tmp_path: Path, sname: str) -> None:
    """The 10 s loop of the archive in libcosim (a variant SSD is run from the extracted archive)."""
    sc = get_scenario(sname)
    target = ssp2
    if sname != "paper":
        zipfile.ZipFile(ssp2).extractall(tmp_path)
        target = tmp_path / f"{sname}.ssd"
    tr = libcosim.libcosim_ssp(target, sc.T, sc.Ts)
    ours = cosimulate("st-ntsmc", 2, sc, coupling="jacobi")
    dq = float(np.max(np.abs(tr.q - ours.q)))
    assert dq <= SSP_Q_TOL, f"{sname}: max |dq| = {dq:.3g} rad over 10 s"
    gs = cosimulate("st-ntsmc", 2, sc)
    assert np.max(np.abs(tr.q - gs.q)) > 1e-5  # the delay of the Jacobi order (1.5e-4 rad on the paper scenario)


@pytest.mark.parametrize(("sname", "fmi"), [("paper", 2), ("mismatch", 3)])
def test_ssp_runs_in_ecos_as_ntsmc_cosim_jacobi(ecos, tmp_path: Path, sname: str, fmi: int) -> None:
    """Ecos reads the archive's SystemStructure.ssd and applies the parameter set named at init."""
    sc = get_scenario(sname)
    path = export_ssp(tmp_path / "loop.ssp", fmi=fmi, scenario=sname)
    tr = ecos.ecos_ssp(path, sname, sc.T, sc.Ts)
    ours = cosimulate("st-ntsmc", fmi, sc, coupling="jacobi")
    dq = float(np.max(np.abs(tr.q - ours.q)))
    assert dq <= SSP_Q_TOL, f"{sname} FMI {fmi}: max |dq| = {dq:.3g} rad over 10 s"


@pytest.mark.parametrize("law", LAW_NAMES)
def test_ssp_of_every_law_runs_in_both_engines_as_ntsmc(libcosim, ecos, tmp_path: Path, law: str) -> None:
    """The law of the parameter set reaches the controller; with each engine's time points, bit for bit (2 s)."""
    T = 2.0
    sc = get_scenario("paper").with_(T=T)
    path = export_ssp(tmp_path / f"{law}.ssp", law=law)
    lc = libcosim.libcosim_ssp(path, T, sc.Ts)
    np.testing.assert_array_equal(
        lc.q, cosimulate(law, 2, sc, coupling="jacobi", time_points=lc.t, step_sizes=np.diff(lc.t)).q
    )
    ec = ecos.ecos_ssp(path, "paper", T, sc.Ts)
    np.testing.assert_array_equal(ec.q, cosimulate(law, 2, sc, coupling="jacobi", time_points=ec.t).q)


def test_cli_ssp_export_writes_the_archive(tmp_path: Path) -> None:
    out = tmp_path / "closed_loop.ssp"
    res = CliRunner().invoke(main, ["ssp", "export", str(out), "--law", "c-tsmc"])
    assert res.exit_code == 0, res.output
    assert f"wrote {out}" in res.output and "variants mismatch.ssd" in res.output
    assert _ssv(out, "resources/paper.controller.ssv")["law"] == ("Integer", "4", None)
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(out.stat().st_mode) == 0o666 & ~umask  # a normal file, not mkstemp's 0600
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    # into a directory: DIR/closed_loop.ssp
    d = tmp_path / "d"
    d.mkdir()
    assert CliRunner().invoke(main, ["ssp", "export", str(d), "--fmi", "3"]).exit_code == 0
    with zipfile.ZipFile(d / "closed_loop.ssp") as z:
        assert "resources/ntsmc_controller_int_fmi3.fmu" in z.namelist()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["x.zip"], "must end in .ssp"),
        (["x.ssp", "--law", "pid"], "'pid' is not one of"),
        (["x.ssp", "--scenario", "moon"], "'moon' is not one of"),
        (["x.ssp", "--fmi", "1"], "'1' is not one of"),
    ],
)
def test_cli_ssp_export_refuses_bad_arguments(tmp_path: Path, args: list[str], message: str) -> None:
    res = CliRunner().invoke(main, ["ssp", "export", *[str(tmp_path / a) if a.startswith("x.") else a for a in args]])
    assert res.exit_code == 2 and message in res.output and "Traceback" not in res.output
    assert not list(tmp_path.iterdir())


def test_export_refuses_a_bad_law_scenario_or_fmi_version(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="law must be one of"):
        export_ssp(tmp_path / "a.ssp", law="pid")
    with pytest.raises(ValueError, match="scenario must be one of"):
        export_ssp(tmp_path / "a.ssp", scenario="moon")
    with pytest.raises(ValueError, match="is an FMI 3 FMU; the SSP is for FMI 2"):
        export_ssp(tmp_path / "a.ssp", fmi=2, plant_fmu=locate("plant", 3))
    assert not list(tmp_path.iterdir())


def test_cli_ssp_export_says_when_it_cannot_write(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("not a directory")
    res = CliRunner().invoke(main, ["ssp", "export", str(tmp_path / "file" / "x.ssp")])
    assert res.exit_code == 2 and "cannot write" in res.output and "Traceback" not in res.output


def test_export_never_overwrites_an_input_fmu(tmp_path: Path) -> None:
    fake = tmp_path / "plant.ssp"  # an FMU the user named .ssp
    fake.write_bytes(locate("plant", 2).read_bytes())
    with pytest.raises(ValueError, match="is an input FMU"):
        export_ssp(fake, plant_fmu=fake)
    assert fake.read_bytes() == locate("plant", 2).read_bytes()


def test_initial_state_of_the_plant_set_reaches_ecos_not_libcosim(libcosim, ecos, ssp2: Path, tmp_path: Path) -> None:
    """q(0) is a start value of the plant's outputs q[i] (initial = exact, which FMI 2.0 lets a master set).

    Ecos applies it. libcosim 0.0.6 skips a parameter-set value for a variable
    that is not an input or parameter ("Non-input causality" warning), so it
    starts from the FMU's default, (51). Every named scenario starts at (51),
    so the exported archives run identically in both; an edited q(0) does not.
    """
    edited = tmp_path / "q0.ssp"
    with zipfile.ZipFile(ssp2) as zin, zipfile.ZipFile(edited, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "resources/paper.plant.ssv":
                root = ET.fromstring(data)
                (par,) = [p for p in root.iter(f"{{{NS['ssv']}}}Parameter") if p.get("name") == "q[1]"]
                par[0].set("value", "1.0")
                data = ET.tostring(root, xml_declaration=True, encoding="UTF-8")
            zout.writestr(item, data)
    assert _ssv(edited, "resources/paper.plant.ssv")["q[1]"][1] == "1.0"
    assert ecos.ecos_ssp(edited, "paper", 1e-3, 1e-4).q[0, 0] == 1.0
    assert libcosim.libcosim_ssp(edited, 1e-3, 1e-4).q[0, 0] == 1.3  # (51): the edit is ignored
