"""The controller's integer-coded twin (ntsmc_controller_int_fmi2.fmu, _fmi3.fmu), for masters that ignore FMI
enumerations (OSP libcosim, Ecos; tests/test_masters.py runs them on it).

It is the enumeration FMU packed again with another modelDescription.xml (fmu_src/fmus.cmake, TWIN): the same
files besides it, and a description that differs only where the declared type of law, anti_windup and
discretisation does. The expected twin description is derived here from the enumeration FMU's own file (its
items give min and max), not from the generator (ntsmc.fmu_xml) that wrote it.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

from ntsmc import fmu as nfmu
from ntsmc.registry import ENUMERATIONS
from ntsmc.report.certificate import BEGIN, DOC, END, REPORT
from ntsmc.scenarios import paper_scenario

from fmi_driver import ERROR, OK, Instance, unzip

CODED = tuple(ENUMERATIONS)  # law, anti_windup, discretisation
TWIN_TYPE = {2: "Integer", 3: "Int64"}  # the type through which the one binary serves an enumeration


def _description(path: object) -> ET.Element:
    with zipfile.ZipFile(path) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


def _expected_twin(enum: ET.Element, fmi: int) -> ET.Element:
    """The enumeration FMU's description with its enumerations declared as integers: no TypeDefinitions, each
    enumeration variable of type TWIN_TYPE without declaredType, min and max its type's smallest and largest
    item, and the description's sentence on the coding appended."""
    twin = ET.fromstring(ET.tostring(enum))
    types = twin.find("TypeDefinitions")
    items = {
        t.get("name"): [int(i.get("value")) for i in t.iter("Item")]
        for t in types
        if t.tag in ("SimpleType", "EnumerationType")
    }
    twin.remove(types)
    for el in twin.iter("Enumeration" if fmi == 2 else "ModelVariables"):
        candidates = [el] if fmi == 2 else [v for v in el if v.tag == "Enumeration"]
        for v in candidates:
            values = items[v.attrib.pop("declaredType")]
            v.tag = TWIN_TYPE[fmi]
            v.set("min", str(min(values)))
            v.set("max", str(max(values)))
    return twin


def _canonical(el: ET.Element) -> list[tuple[str, dict[str, str]]]:
    return [(e.tag, dict(e.attrib)) for e in el.iter()]


@pytest.mark.parametrize("fmi", nfmu.FMI_VERSIONS)
def test_the_twins_description_is_the_enumeration_fmus_but_for_the_declared_types(fmi: int) -> None:
    enum = _description(nfmu.locate("controller", fmi))
    twin = _description(nfmu.locate("controller", fmi, integer_coded=True))
    token = "guid" if fmi == 2 else "instantiationToken"
    assert twin.get(token) == enum.get(token) and twin.get("modelName") == enum.get("modelName")
    assert twin.get("description").startswith(enum.get("description") + "; integer-coded:")
    twin.set("description", enum.get("description"))
    want = _expected_twin(enum, fmi)
    assert _canonical(twin) == _canonical(want)  # every vr, name, start, unit, the structure and the token
    coded = {v.get("name"): v for v in twin.iter() if v.get("name") in CODED}
    assert set(coded) == set(CODED)
    for name, v in coded.items():  # the declared type and the items' range, the enumeration's start
        el = v if fmi == 3 else v[0]
        assert el.tag == TWIN_TYPE[fmi] and "declaredType" not in el.attrib
        values = [it.value for it in ENUMERATIONS[name].items]
        assert (el.get("min"), el.get("max")) == (str(min(values)), str(max(values)))


def _as_built(z: zipfile.ZipFile) -> dict[str, bytes]:
    """An FMU's files as the build packed them: without the certificate `ntsmc report` may have written since
    (documentation/report.json and its section of index.html; tests/test_report.py checks the twin's is the
    enumeration FMU's), which another test of the session may be writing at any moment."""
    files = {n: z.read(n) for n in z.namelist() if not n.endswith("/") and n != REPORT}
    if DOC in files and BEGIN.encode() in files[DOC]:
        head, rest = files[DOC].split(BEGIN.encode(), 1)
        files[DOC] = head + rest.split(END.encode(), 1)[1]
    return files


@pytest.mark.parametrize("fmi", nfmu.FMI_VERSIONS)
def test_the_twin_carries_the_enumeration_fmus_files_byte_for_byte(fmi: int) -> None:
    """Binaries (the host's and every cross-built one), sources and documentation: only the description differs."""
    with (
        zipfile.ZipFile(nfmu.locate("controller", fmi)) as a,
        zipfile.ZipFile(nfmu.locate("controller", fmi, integer_coded=True)) as b,
    ):
        fa, fb = _as_built(a), _as_built(b)
    assert sorted(fb) == sorted(fa)
    assert any(n.startswith("binaries/") for n in fa)
    assert [n for n in sorted(fa) if fa[n] != fb[n]] == ["modelDescription.xml"]
    assert nfmu.platforms(nfmu.locate("controller", fmi, integer_coded=True)) == nfmu.platforms(
        nfmu.locate("controller", fmi)
    )


@pytest.mark.parametrize("fmi", nfmu.FMI_VERSIONS)
def test_the_twin_sets_the_law_through_its_integer_type_and_refuses_a_code_beyond_the_items(
    fmi: int, tmp_path: Path
) -> None:
    """The binary serves the twin's Integer (FMI 2.0 fmi2SetInteger) or Int64 (FMI 3.0 fmi3SetInt64): a code is
    read back, and 5, no law's code, is refused when initialization ends, with the reason logged."""
    access = "Int32" if fmi == 2 else "Int64"
    unzipped = unzip(nfmu.locate("controller", fmi, integer_coded=True), tmp_path / "twin")
    with Instance(unzipped) as f:
        assert f.var["law"].type == access  # the driver reads the twin's declared type
        assert f.set(["law"], [4], access) == OK
        assert f.enter_init() == OK
        st, (val,) = f.get(["law"], access)
        assert st == OK and val == 4
        assert f.exit_init() == OK
    with Instance(unzipped) as f:
        assert f.set(["law"], [5], access) == OK  # a fixed parameter is checked when initialization ends
        assert f.enter_init() == OK
        n0 = len(f.messages)
        assert f.exit_init() == ERROR
        assert "law = 5 is invalid" in f.since(n0) and "0..4" in f.since(n0)


@pytest.mark.parametrize("fmi", nfmu.FMI_VERSIONS)
def test_the_twins_loop_is_the_enumeration_fmus_loop_bit_for_bit(fmi: int) -> None:
    """Law C-TSMC (code 4, not the default 0) through the twin: the enumeration FMU's loop, which ST-NTSMC's is not.
    0.2 s: 2000 steps, past the first switching of C-TSMC's reaching law."""
    sc = paper_scenario().with_(T=0.2)
    twin = nfmu.cosimulate("c-tsmc", fmi, sc, controller_fmu=nfmu.locate("controller", fmi, integer_coded=True))
    enum = nfmu.cosimulate("c-tsmc", fmi, sc)
    np.testing.assert_array_equal(twin.q, enum.q)
    np.testing.assert_array_equal(twin.tau, enum.tau)
    assert np.max(np.abs(nfmu.cosimulate("st-ntsmc", fmi, sc).tau - twin.tau)) > 0


def test_only_the_controller_has_a_twin() -> None:
    with pytest.raises(ValueError, match="only the controller has an integer-coded twin"):
        nfmu.fmu_filename("plant", 2, integer_coded=True)
    assert nfmu.model_identifier(nfmu.fmu_filename("controller", 3, integer_coded=True)) == "ntsmc_controller"
    assert nfmu.model_identifier("ntsmc_chain3_fmi2.fmu") == "ntsmc_chain3"
