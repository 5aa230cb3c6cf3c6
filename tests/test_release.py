"""`ntsmc release DIR`: the bundle's tree, its sums and manifest, the FMU pages, a re-run and a refusal, and a
closed loop of the bundle's own files.

One bundle is written per session (by the command line, from another directory) and read by every test; the
re-run test replaces a copy of it.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner

import ntsmc.release as release
from ntsmc.cli import main
from ntsmc.config import read_gain_file
from ntsmc.delay import REDUCTION_TARGET
from ntsmc.fmt import file_tree
from ntsmc.fmu import Slave, cosimulate, info, platforms
from ntsmc.gains import evaluate
from ntsmc.registry import GAINS
from ntsmc.scenarios import paper_scenario, run
from ntsmc.ssp import DEFAULT_SSD

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def bundle(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any], dict[str, Any], str]:
    """(DIR, its manifest, the --json summary, stderr) of one `ntsmc release DIR --json`, run in another directory."""
    elsewhere = tmp_path_factory.mktemp("elsewhere")
    dest = tmp_path_factory.mktemp("release") / "bundle"
    done = subprocess.run(
        [sys.executable, "-m", "ntsmc", "release", str(dest), "--json"],
        cwd=elsewhere,
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    assert done.returncode == 0, done.stderr
    assert list(elsewhere.iterdir()) == []  # nothing written where it was run
    manifest = json.loads((dest / release.MANIFEST).read_text())
    return dest, manifest, json.loads(done.stdout), done.stderr


def _files(dest: Path) -> set[str]:
    return {p.relative_to(dest).as_posix() for p in dest.rglob("*") if not p.is_dir()}


def test_the_bundle_holds_every_built_fmu_its_page_certificate_plot_the_ssp_and_the_index(bundle) -> None:
    dest, manifest, summary, stderr = bundle
    fmus = release.bundle_fmus()
    # 2 × controller + plant, 2 integer-coded twins, 4 n-joint controllers, servo and two chains in FMI 2 and 3
    assert len(fmus) >= 16
    want = {f"fmus/{f.name}" for f in fmus} | {f"pages/{f.stem}.md" for f in fmus}
    want |= {f"certificates/{f.stem}.json" for f in fmus if f.kind == "controller"}
    want |= {f"plots/{loop}.svg" for loop in ("arm", "servo", "chain3", "chain6")}
    want |= {"closed_loop.ssp", "index.md", "index.html", "manifest.json", "SHA256SUMS"}
    assert _files(dest) == want
    for f in fmus:  # the built files, byte for byte
        assert (dest / "fmus" / f.name).read_bytes() == f.source.read_bytes(), f.name
    for loop in ("arm", "servo", "chain3", "chain6"):
        root = ET.parse(dest / "plots" / f"{loop}.svg").getroot()
        assert root.tag == "{http://www.w3.org/2000/svg}svg"
    assert "copying ntsmc_controller_fmi2.fmu" in stderr and "running the arm closed loop" in stderr
    assert summary["files"] == len(want) and summary["total_size"] == manifest["total_size"]
    assert [f["file"] for f in summary["fmus"]] == [f"fmus/{f.name}" for f in fmus]


def test_the_sums_verify_with_sha256sum_and_catch_a_changed_byte(bundle, tmp_path: Path) -> None:
    dest = bundle[0]
    done = subprocess.run(["sha256sum", "-c", "--strict", "SHA256SUMS"], cwd=dest, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    listed = {line.split("  ", 1)[1] for line in (dest / "SHA256SUMS").read_text().splitlines()}
    assert listed == _files(dest) - {"SHA256SUMS"}
    copy = tmp_path / "copy"
    shutil.copytree(dest, copy)
    page = copy / "pages" / "ntsmc_plant_fmi2.md"
    page.write_bytes(page.read_bytes().replace(b"#", b"=", 1))
    bad = subprocess.run(["sha256sum", "-c", "SHA256SUMS"], cwd=copy, capture_output=True, text=True)
    assert bad.returncode == 1 and "pages/ntsmc_plant_fmi2.md: FAILED" in bad.stdout


def test_the_manifest_matches_the_files(bundle) -> None:
    dest, manifest, _, _ = bundle
    assert manifest["kind"] == release.BUNDLE_KIND and manifest["complete"] is True
    assert {e["path"] for e in manifest["files"]} == _files(dest)
    for e in manifest["files"]:
        if e["path"] in (release.MANIFEST, release.SUMS):
            assert set(e) == {"path"}  # neither can hold its own hash
            continue
        assert e["size"] == (dest / e["path"]).stat().st_size and e["sha256"] == release.sha256(dest / e["path"])
    assert manifest["total_size"] == sum(e.get("size", 0) for e in manifest["files"])
    index_md, index_html = (dest / "index.md").read_text(), (dest / "index.html").read_text()
    for f in manifest["fmus"]:
        path = dest / f["file"]
        assert f["sha256"] == release.sha256(path) and f["size"] == path.stat().st_size
        assert f["platforms"] == platforms(path) and f["fmi_version"] == info(path).fmi_version
        assert f["sha256"] in index_md and f["sha256"] in index_html and f"]({f['page']})" in index_md
    assert manifest["ssp"]["sha256"] == release.sha256(dest / "closed_loop.ssp")
    # the index's tree: every file, the index pages without their own size
    unsized = [{"path": e["path"]} if e["path"].startswith("index.") else e for e in manifest["files"]]
    assert release.bundle_tree({"files": unsized}) in index_md


def _rows(page: str, section: str) -> dict[str, list[str]]:
    """The rows of the table under `## section` by their first cell (the variable's name, backticks off)."""
    part = page.split(f"## {section}\n", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in part.splitlines() if line.startswith("| `")]
    out = {}
    for line in rows:
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
        out[cells[0].strip("`")] = [c.replace("\\|", "|") for c in cells]
    return out


def test_each_page_names_every_input_and_output_and_states_the_parameters_of_its_fmu(bundle) -> None:
    dest, manifest, _, _ = bundle
    for f in release.bundle_fmus():
        page = (dest / f.page).read_text()
        fi = info(dest / f.file)
        connect = _rows(page, "Variables to connect")
        io = {v.name: v for v in fi.variables if v.causality in ("input", "output")}
        assert set(connect) == set(io) and io, f.name
        for name, v in io.items():
            assert connect[name][1:4] == [v.causality, v.type, v.unit or ""], (f.name, name)
        params = _rows(page, "Parameters")
        declared = {v.name: v for v in fi.variables if v.causality in ("parameter", "structuralParameter")}
        assert set(params) == set(declared), f.name
        for name, v in declared.items():
            assert params[name][2] == (v.start or "") and params[name][4] == (v.unit or ""), (f.name, name)
        if f.kind == "controller":  # a gain's range is the registry's, not typed
            k1 = next(n for n in params if n.partition("[")[0] == "k1")
            assert params[k1][3] == GAINS["k1"].range.text.removeprefix("must be ")
            assert "`compensate_delay = true`" in page and "Jacobi" in page
        assert f"](../plots/{f.loop}.svg)" in page and "native engine" in page


def test_the_controllers_certificates_are_the_gain_conditions_of_their_defaults(bundle) -> None:
    dest, manifest, _, _ = bundle
    facts = {f["name"]: f for f in manifest["fmus"]}
    for f in release.bundle_fmus():
        if f.kind != "controller":
            assert facts[f.name]["certificate"] is None
            continue
        cert = json.loads((dest / f.certificate).read_text())
        want = evaluate(read_gain_file(dest / f.file))
        assert {k: cert[k] for k in ("conditions", "evaluated", "passed")} == {
            k: want[k] for k in ("conditions", "evaluated", "passed")
        }
        assert "theorem4" in cert["evaluated"] and cert["sha256"] == release.sha256(dest / f.file)
        assert facts[f.name]["certificate"]["passed"] is cert["passed"]
        assert ("every evaluated condition passes" in (dest / f.page).read_text()) is cert["passed"]


def test_the_coupling_evidence_is_measured_for_the_two_joint_controllers(bundle) -> None:
    dest, manifest, _, _ = bundle
    two_joint = [f for f in manifest["fmus"] if f["kind"] == "controller" and f["loop"] == "arm"]
    assert len(two_joint) == 4  # FMI 2.0 and 3.0, each with its integer-coded twin
    for f in two_joint:
        ev = f["coupling_evidence"]
        assert ev["reduction"] > REDUCTION_TARGET and max(ev["max_dq"]) > max(ev["max_dq_compensated"])
        assert "times less" in (dest / f["page"]).read_text()


def test_every_fmu_of_the_bundle_loads_in_fmpy(bundle) -> None:
    dest = bundle[0]
    for f in release.bundle_fmus():
        with Slave(dest / f.file, "bundle") as s:
            assert s.component.value, f.name  # fmpy instantiated the bundle's binary for this platform


def test_a_closed_loop_of_the_bundles_ssp_fmus_is_the_native_engines(bundle, tmp_path: Path) -> None:
    """The FMUs inside closed_loop.ssp are the bundle's, and their loop (Gauss-Seidel, 1 s) equals the native
    engine's bit for bit, as `ntsmc cosim` does."""
    dest = bundle[0]
    with zipfile.ZipFile(dest / "closed_loop.ssp") as z:
        assert DEFAULT_SSD in z.namelist()
        for name in ("ntsmc_controller_int_fmi2.fmu", "ntsmc_plant_fmi2.fmu"):  # the controller's twin (ntsmc.ssp)
            z.extract(f"resources/{name}", tmp_path)
            assert (tmp_path / "resources" / name).read_bytes() == (dest / "fmus" / name).read_bytes()
    sc = paper_scenario().with_(T=1.0)
    fmu = cosimulate(
        "st-ntsmc",
        2,
        sc,
        controller_fmu=tmp_path / "resources" / "ntsmc_controller_int_fmi2.fmu",
        plant_fmu=tmp_path / "resources" / "ntsmc_plant_fmi2.fmu",
    )
    native = run(sc, "st-ntsmc", engine="native")
    for field in ("q", "qdot", "tau", "s", "z"):
        assert np.array_equal(getattr(fmu, field), getattr(native, field)), field


def test_a_re_run_replaces_the_previous_bundle_and_removes_only_its_own_stale_files(
    bundle, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    dest, manifest, _, _ = bundle
    copy = tmp_path / "bundle"
    shutil.copytree(dest, copy)
    # a previous bundle that had a file this one has not, and a temporary file of a killed write beside a listed one
    (copy / "fmus" / "ntsmc_retired_fmi2.fmu").write_bytes(b"old")
    (copy / "fmus" / ".ntsmc_plant_fmi2.fmu.abc123.part.fmu").write_bytes(b"torn")
    old = dict(manifest, files=[*manifest["files"], {"path": "fmus/ntsmc_retired_fmi2.fmu", "size": 3}])
    (copy / "manifest.json").write_text(json.dumps(old))
    # the delay figures are the slow part (six 10 s FMU loops) and were checked above: reused here
    evidence = {f["fmi_version"][0]: f["coupling_evidence"] for f in manifest["fmus"] if "coupling_evidence" in f}
    monkeypatch.setattr(
        release, "delay_effect", lambda law, fmi: {**evidence[str(fmi)], "law": law, "fmi": fmi, "scenario": "paper"}
    )
    new = release.build_bundle(copy)
    assert _files(copy) == _files(dest)  # the retired file and the temporary are gone, nothing else is
    assert subprocess.run(["sha256sum", "-c", "--quiet", "SHA256SUMS"], cwd=copy).returncode == 0
    assert [f["sha256"] for f in new["fmus"]] == [f["sha256"] for f in manifest["fmus"]]


def test_a_killed_run_leaves_a_directory_the_next_run_may_replace(tmp_path: Path) -> None:
    """The incomplete manifest written before the first file lists what the run meant to write."""
    dest = tmp_path / "b"
    dest.mkdir()
    (dest / "fmus").mkdir()
    (dest / "fmus" / "ntsmc_plant_fmi2.fmu").write_bytes(b"half")
    with pytest.raises(release.BundleError, match="holds no ntsmc bundle"):
        release.previous_bundle(dest)
    pending = {"kind": release.BUNDLE_KIND, "complete": False, "files": [{"path": "fmus/ntsmc_plant_fmi2.fmu"}]}
    (dest / "manifest.json").write_text(json.dumps(pending))
    assert release.previous_bundle(dest) == pending


@pytest.mark.parametrize(
    ("files", "message"),
    [
        ({"notes.txt": "mine"}, "is not empty (notes.txt) and holds no ntsmc bundle"),
        (
            {
                "manifest.json": json.dumps({"kind": release.BUNDLE_KIND, "files": [{"path": "index.md"}]}),
                "x/y.csv": "",
            },
            "holds 1 file(s) its bundle's manifest does not list (x/y.csv)",
        ),
        ({"manifest.json": json.dumps({"kind": "something else", "files": []})}, "holds no ntsmc bundle"),
    ],
)
def test_a_directory_with_files_of_someone_else_is_refused_and_left_alone(
    tmp_path: Path, files: dict[str, str], message: str
) -> None:
    dest = tmp_path / "d"
    for rel, text in files.items():
        (dest / rel).parent.mkdir(parents=True, exist_ok=True)
        (dest / rel).write_text(text)
    before = {p: p.read_bytes() for p in dest.rglob("*") if p.is_file()}
    res = CliRunner().invoke(main, ["release", str(dest)])
    assert res.exit_code == 2, res.output
    assert message in " ".join(res.output.split()) and "Traceback" not in res.output
    assert {p: p.read_bytes() for p in dest.rglob("*") if p.is_file()} == before


def test_the_file_tree_is_drawn_as_tree_draws_it() -> None:
    paths = ["b.txt", "fmus/x.fmu", "fmus/a.fmu", "SUMS"]
    assert file_tree("DIR", paths, {"fmus/a.fmu": 1500, "b.txt": 12}) == (
        "DIR/\n├── fmus/\n│   ├── a.fmu  (1.5 kB)\n│   └── x.fmu\n├── SUMS\n└── b.txt  (12 B)\n"
    )


def test_the_docs_page_shows_the_tree_of_its_record_and_the_record_is_a_bundles_tree(bundle) -> None:
    """docs/release.md is generated from docs/records/release.json, a bundle's manifest whose files are the ones a
    bundle has now (regenerate it as the page says when the FMUs change)."""
    manifest = bundle[1]
    record = json.loads((ROOT / "docs" / "records" / "release.json").read_text())
    assert record["kind"] == release.BUNDLE_KIND
    assert [e["path"] for e in record["files"]] == [e["path"] for e in manifest["files"]]
    page = (ROOT / "docs" / "release.md").read_text()
    assert release.bundle_tree(record) in page
