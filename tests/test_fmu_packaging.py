"""The controller and plant FMUs as files: archive layout, validation, a rebuild from the shipped sources,
the binary's glibc floor and exports, the modelDescription against the binary, and the `ntsmc fmu` commands.
"""

from __future__ import annotations

import math
import re
import shutil
import subprocess
import zipfile
from pathlib import Path
from typing import Callable

import numpy as np
import pytest
from click.testing import CliRunner
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from ntsmc import fmu as nfmu
from ntsmc.binary import GLIBC_FLOOR, binary_facts, fmi_api
from ntsmc.build import fmi_include_dir
from ntsmc.cli import main
from ntsmc.report import certificate
from ntsmc.scenarios import paper_scenario

from fmi_driver import ALL, ERROR, IDS, OK, Instance, access_type


def source_files(md: object) -> list[str]:
    """The C files of the FMU's build description (FMI 2.0: SourceFiles; FMI 3.0: buildDescription.xml)."""
    (conf,) = md.buildConfigurations
    return [f for fs in conf.sourceFileSets for f in fs.sourceFiles]


# ---- packaging ----------------------------------------------------------------------


@pytest.mark.parametrize("model,v", ALL, ids=IDS)
def test_validate_fmu_finds_no_problem(fmu_paths: dict, model: str, v: int) -> None:
    assert validate_fmu(str(fmu_paths[model, v])) == []


@pytest.mark.parametrize("model,v", ALL, ids=IDS)
def test_fmu_archive_layout(fmu_paths: dict, model: str, v: int) -> None:
    md = read_model_description(str(fmu_paths[model, v]))
    ident = md.coSimulation.modelIdentifier
    platform = "linux64" if v == 2 else "x86_64-linux"
    with zipfile.ZipFile(fmu_paths[model, v]) as z:
        names = set(z.namelist())
    assert "modelDescription.xml" in names
    assert f"binaries/{platform}/{ident}.so" in names
    assert "documentation/index.html" in names
    assert md.fmiVersion == f"{v}.0"
    sources = {n[len("sources/") :] for n in names if n.startswith("sources/") and not n.endswith("/")}
    if v == 3:
        assert "buildDescription.xml" in sources
    listed = set(source_files(md))
    assert {"model.c", "cosimulation.c", f"fmi{v}Functions.c", "ntsmc_core.c"} <= listed
    assert listed <= sources
    # every quoted include resolves inside sources/ or to an FMI header the importer provides
    with zipfile.ZipFile(fmu_paths[model, v]) as z:
        for name in sources:
            if name.endswith((".c", ".h")):
                for inc in re.findall(r'#include\s+"([^"]+)"', z.read(f"sources/{name}").decode()):
                    assert inc in sources or re.fullmatch(r"fmi[23]\w*\.h", inc), (name, inc)
        assert not any(re.fullmatch(r"fmi[23]\w*\.h", s) for s in sources)  # FMI headers are not shipped


@pytest.mark.parametrize("model,v", ALL, ids=IDS)
def test_sources_rebuild_an_identical_fmu(fmu_paths: dict, model: str, v: int, tmp_path: Path) -> None:
    """The C sources in the FMU alone (plus the standard FMI headers) compile to a binary that behaves the same."""
    src = fmu_paths[model, v]
    md = read_model_description(str(src))
    ident = md.coSimulation.modelIdentifier
    unz = tmp_path / "fmu"
    with zipfile.ZipFile(src) as z:
        z.extractall(unz)
    files = source_files(md)
    cc = shutil.which("cc") or shutil.which("gcc")
    assert cc, "a C compiler is needed (the FMUs are built with one)"
    so = tmp_path / f"{ident}.so"
    cmd = [
        cc,
        "-std=c99",
        "-O2",
        "-Wall",
        "-Wextra",
        "-Wpedantic",
        "-Werror",
        "-shared",
        "-fPIC",
        f"-DFMI_VERSION={v}",
        f"-I{unz / 'sources'}",
        f"-I{fmi_include_dir()}",
        *(str(unz / "sources" / f) for f in files),
        "-lm",
        "-o",
        str(so),
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    platform = "linux64" if v == 2 else "x86_64-linux"
    shutil.copy(so, unz / "binaries" / platform / so.name)
    rebuilt = tmp_path / src.name
    with zipfile.ZipFile(rebuilt, "w") as z:
        for p in unz.rglob("*"):
            z.write(p, p.relative_to(unz).as_posix())
    sc = paper_scenario().with_(T=0.2)
    other = "plant" if model == "controller" else "controller"
    kw = {f"{model}_fmu": rebuilt, f"{other}_fmu": fmu_paths[other, v]}
    a = nfmu.cosimulate("st-ntsmc", v, sc, **kw)
    b = nfmu.cosimulate("st-ntsmc", v, sc)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.tau, b.tau)


# ---- binaries: glibc floor and exports ---------------------------------------------


@pytest.mark.parametrize("model,v", ALL, ids=IDS)
def test_binary_needs_glibc_2_17_at_most_and_exports_only_the_fmi_api(fmu_paths: dict, model: str, v: int) -> None:
    md = read_model_description(str(fmu_paths[model, v]))
    facts = binary_facts(fmu_paths[model, v], v, md.coSimulation.modelIdentifier)
    assert facts.glibc_versions, "the binary should need some glibc symbols (libc, libm)"
    assert max(facts.glibc_versions) <= GLIBC_FLOOR, facts.glibc_versions
    assert not [n for n in facts.other_versions if n.startswith("GCC_")]  # libgcc linked statically or unused
    assert set(facts.exported) == fmi_api(v)  # the whole API of the FMI version, nothing else
    assert len(fmi_api(v)) > 40


# ---- modelDescription against the binary --------------------------------------------


def _start(v: object) -> object:
    if v.type in ("Real", "Float64"):
        return float(v.start)
    if v.type in ("Integer", "Int32", "Enumeration"):
        return int(v.start)
    return v.start in ("true", "1", True)


@pytest.mark.parametrize("model,v", ALL, ids=IDS)
def test_every_variable_has_the_described_name_type_and_start(unzipped_fmu: Callable, model: str, v: int) -> None:
    with Instance(unzipped_fmu(model, v)) as f:
        for var in f.md.modelVariables:
            kind = access_type(var.type, v)
            n0 = len(f.messages)
            if kind == "Float64":
                # the binary names the variable with this value reference in its refusal
                assert f.set([var.name], [math.nan]) == ERROR
                msg = f.since(n0)
                assert var.name in msg, (var.name, msg)
                expect = {
                    "independent": "independent",
                    "output": "calculated output" if var.initial == "calculated" else "must be finite",
                }.get(var.causality, "must be finite")
                assert expect in msg, (var.name, msg)
            else:
                wrong = "Int32" if kind == "Boolean" else "Boolean"
                assert f.set([var.name], [1], wrong) == ERROR
                assert f"{var.name} (value reference {var.valueReference}, index 0 of the call) is of type" in f.since(
                    n0
                )
        assert f.enter_init() == OK
        for var in f.md.modelVariables:
            if var.start is not None:
                st, (val,) = f.get([var.name], access_type(var.type, v))
                assert st == OK and val == _start(var), (var.name, val, var.start)


# ---- CLI ----------------------------------------------------------------------------


def test_cli_fmu_export_writes_the_four_fmus_the_twins_the_n_joint_and_the_clocked_controllers(tmp_path: Path) -> None:
    res = CliRunner().invoke(main, ["fmu", "export", str(tmp_path / "out")], env={"COLUMNS": "250"})
    assert res.exit_code == 0, res.output
    got = sorted(p.name for p in (tmp_path / "out").iterdir())
    four = sorted(nfmu.fmu_filename(m, v) for m, v in ALL)
    twins = sorted(nfmu.fmu_filename("controller", v, integer_coded=True) for v in nfmu.FMI_VERSIONS)
    variants = sorted(p.name for p in nfmu.controller_variants())
    clocked = sorted(nfmu.CLOCKED_CONTROLLERS.values())
    assert got == sorted(four + twins + variants + clocked)
    for name in got:
        assert validate_fmu(str(tmp_path / "out" / name)) == []
    # each of the four says whether it carries the certificate of `ntsmc report`; a missing one is a warning
    missing = [n for n in four if certificate.issued(tmp_path / "out" / n) is None]
    out = "".join(res.output.split())  # the console may wrap anywhere
    for name in four:
        assert f"{name}(nocertificate)" in out if name in missing else f"{name}(certificateof" in out
    assert ("carrynocertificate" in out) == bool(missing)
    for name in variants:  # not certified: the report verifies the two-joint FMUs
        assert f"{name}(n-jointcontroller;thereportcertifiesthetwo-jointFMUs)" in out
    for name in twins:
        assert f"{name}(integer-codedtwinformastersthatignoreenumerations:thebinariesof" in out
    for name in clocked:
        assert f"{name}(FMI3.0withthesampletimeTsasatime-basedperiodicclock" in out


def test_certificate_issue_date_is_read_back(fmu_paths: dict, tmp_path: Path) -> None:
    fmu = Path(shutil.copy2(fmu_paths["controller", 3], tmp_path / "c.fmu"))
    with zipfile.ZipFile(fmu) as z, zipfile.ZipFile(tmp_path / "bare.fmu", "w") as bare:
        for info in z.infolist():
            if info.filename != certificate.REPORT:
                bare.writestr(info, z.read(info.filename))
    assert certificate.issued(tmp_path / "bare.fmu") is None
    certificate.embed(fmu, {"generated": "2026-12-13T07:00:00Z"})
    assert certificate.issued(fmu) == "2026-12-13T07:00:00Z"
    assert validate_fmu(str(fmu)) == []


def test_cli_fmu_info_lists_variables_defaults_and_units(fmu_paths: dict) -> None:
    res = CliRunner().invoke(main, ["fmu", "info", str(fmu_paths["controller", 2])], env={"COLUMNS": "250"})
    assert res.exit_code == 0, res.output
    for text in (
        "ntsmc_controller",
        "FMI 2.0",
        "beta1[1]",
        "12.0",
        "1/s",
        "tau[2]",
        "N.m",
        "lambda",
        "3.0",
        "canGetAndSetFMUstate=True",
        "logStatusError",
    ):
        assert text in res.output, text
    res = CliRunner().invoke(main, ["fmu", "info", str(fmu_paths["plant", 3])], env={"COLUMNS": "250"})
    assert res.exit_code == 0 and "h_max" in res.output and "0.0001" in res.output and "1.3" in res.output


def test_cli_fmu_info_on_a_non_fmu_is_a_clean_error(tmp_path: Path) -> None:
    bad = tmp_path / "x.fmu"
    bad.write_text("not a zip")
    res = CliRunner().invoke(main, ["fmu", "info", str(bad)])
    assert res.exit_code != 0 and "cannot read" in res.output


def test_cli_fmu_info_piped_puts_each_variable_on_one_line_with_its_whole_description(fmu_paths: dict) -> None:
    """CliRunner's output is not a terminal, like a pipe: no wrapping at rich's fallback of 80 columns."""
    from ntsmc.fmu import info

    inf = info(fmu_paths["controller", 2])
    res = CliRunner().invoke(main, ["fmu", "info", str(fmu_paths["controller", 2])], env={"COLUMNS": None})
    assert res.exit_code == 0, res.output
    lines = res.output.splitlines()
    for v in inf.variables:
        row = [line for line in lines if f"│ {v.name} " in line]
        assert len(row) == 1, (v.name, row)
        assert v.description is None or v.description in row[0], v.name
    # the model, its description, experiment, capabilities, log categories and the count; the table's top
    # border, head and rule; its rows; its bottom border
    assert len(lines) == 6 + 3 + len(inf.variables) + 1


def test_cli_fmu_info_json_has_every_variable_of_the_model_description(fmu_paths: dict) -> None:
    import json

    from ntsmc.fmu import info

    for key in (("controller", 2), ("controller", 3), ("plant", 3)):
        res = CliRunner().invoke(main, ["fmu", "info", "--json", str(fmu_paths[key])])
        assert res.exit_code == 0, res.output
        record = json.loads(res.output)
        inf = info(fmu_paths[key])
        assert record["fmi_version"] == inf.fmi_version and record["model_identifier"] == inf.model_identifier
        assert [(v["name"], v["value_reference"], v["start"]) for v in record["variables"]] == [
            (v.name, v.value_reference, v.start) for v in inf.variables
        ]
