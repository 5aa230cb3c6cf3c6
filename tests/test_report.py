"""ntsmc.report: files written, parts that fail, JUnit structure, and the page as a person sees it in Chromium."""

from __future__ import annotations

import html
import json
import re
import subprocess
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import chromium
import numpy as np
import pytest

from ntsmc.fmt import num
from ntsmc.laws import LAW_NAMES
from ntsmc.report import PARTS, ReportContext, build_report

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM_FLAGS = chromium.FLAGS
# The page must stay light enough to open on a phone: the full `ntsmc report --campaign` page is about 0.57 MB
# (figures are inline SVG reduced to per-pixel envelopes); 1.5 MB leaves room for more sections, not for raw dumps.
PAGE_BUDGET_BYTES = 1_500_000
WIDTHS = (1400, 390)  # px: a desktop window and a phone-width viewport
# cheap checks (about 3 s together) whose records give the verdict table, its links and the gain figure's scenario lines
VERIFY_IDS = ("surface-derivative", "gain-condition", "paper-assumptions")
FIGURES = (
    "convergence",
    "torques",
    "phase",
    "tracking",
    "gain-region",
    "delta-max",
    "campaign-pass",
    "campaign-cdf",
    "benchmarks",
    "discretisation",
    "torque-limit",
    "coupling",
)

# Runs inside the page (a same-origin srcdoc frame of the given width) and reports what a reader would meet.
PROBE = r"""
function probe(doc, win) {
  var ids = function (sel) { return Array.prototype.slice.call(doc.querySelectorAll(sel)); };
  var toc = ids('nav#toc a[href^="#"]');
  var links = ids('a[href^="#"]');
  var unresolved = links.filter(function (a) { return !doc.getElementById(a.getAttribute('href').slice(1)); })
                        .map(function (a) { return a.getAttribute('href'); });
  var figs = ids('figure').map(function (f) {
    var cap = f.querySelector('figcaption');
    var pic = f.querySelector('svg, img');
    var alt = pic ? (pic.getAttribute('aria-label') || pic.getAttribute('alt') || '') : '';
    var box = pic ? pic.getBoundingClientRect() : {width: 0, height: 0};
    return {id: f.id, caption: cap ? cap.textContent.trim() : '', alt: alt, w: box.width, h: box.height};
  });
  return {text: doc.body.innerText, toc: toc.length,
          tocHrefs: toc.map(function (a) { return a.getAttribute('href'); }),
          links: links.length, unresolved: unresolved, figures: figs,
          width: win.innerWidth, scrollWidth: doc.documentElement.scrollWidth,
          height: doc.documentElement.scrollHeight};
}
"""


def _chromium() -> str:
    return chromium.executable()


def _broken_part(ctx: ReportContext) -> dict:
    raise RuntimeError("this part is broken on purpose")


def _some_checks(ctx: ReportContext) -> dict:
    from ntsmc.verification.runner import run

    return {"records": run(VERIFY_IDS)}


def _campaign_db(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The example campaign cut to 4 samples (8 native runs, about 1 s)."""
    from ntsmc.campaign import parse_spec, run_campaign

    spec = tomllib.loads((ROOT / "examples" / "campaign.toml").read_text())
    spec["samples"] = 4
    db = tmp_path_factory.mktemp("campaign") / "campaign.db"
    run_campaign(parse_spec(spec), db, workers=1)
    return db


def _report_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    campaign_db = _campaign_db(tmp_path_factory)
    out = tmp_path_factory.mktemp("reports")
    parts = [p if p[0] != "verification" else ("verification", p[1], _some_checks) for p in PARTS]
    parts.append(("broken", "A part that fails", _broken_part))
    build_report(out, parts=parts, campaign_db=campaign_db)
    return out


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory: pytest.TempPathFactory, shared) -> Path:  # type: ignore[no-untyped-def]
    """The report, built once per session for every worker: the tests only read it."""
    return shared("test-report-dir", lambda: _report_dir(tmp_path_factory))


def test_files_and_failed_part(report_dir: Path) -> None:
    data = json.loads((report_dir / "report.json").read_text())
    assert data["parts"]["reproduction"]["ok"] is True
    assert data["parts"]["broken"]["ok"] is False
    assert "broken on purpose" in data["parts"]["broken"]["error"]
    assert set(data["parts"]["reproduction"]["data"]["metrics"]) == {"st-ntsmc", "c-tsmc"}
    assert "numpy" in data["versions"] and data["tolerances"]["settle_tol_rad"] == 1e-3
    assert "figures" not in data["parts"], data["parts"].get("figures", {}).get("error")  # every figure was drawn
    # the one-sample delay of Jacobi coupling is measured for each law: small, but not zero; and the
    # controller's compensate_delay shrinks it (tests/test_coupling.py asserts the tenfold requirement)
    coupling = data["parts"]["cosimulation"]["data"]["coupling"]
    assert set(coupling) == set(LAW_NAMES)
    assert all(0 < dq < 1e-2 for c in coupling.values() for dq in c["max_dq"])
    assert all(max(c["max_dq_compensated"]) < max(c["max_dq"]) for c in coupling.values())
    # the oracle repeated the start of both runs, and every engine beside it agreed bit for bit
    oracle = data["parts"]["oracle"]
    assert oracle["ok"], oracle["error"]
    assert set(oracle["data"]["controllers"]) == {"st-ntsmc", "c-tsmc"}
    for per in oracle["data"]["controllers"].values():
        assert per["steps"] == round(oracle["data"]["slice_s"] / 1e-4)
        assert all(per[eng]["compared"] and per[eng]["identical"] for eng in ("native", "fmi2", "fmi3")), per
    page = (report_dir / "index.html").read_text()
    assert "The Python oracle against the engines" in page
    assert "A part that fails" in page and "FAILED" in page
    assert not re.search(r"""(src|href)=["']https?://""", page)  # self-contained: nothing fetched
    assert len(page.encode()) < PAGE_BUDGET_BYTES


def test_the_oracle_part_fails_when_an_engine_differs_by_one_ulp(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import dataclasses

    import ntsmc.report.parts as report
    from ntsmc.reproduce import CONTROLLERS
    from ntsmc.scenarios import paper_scenario, run

    monkeypatch.setattr(report, "ORACLE_SLICE_S", 0.02)  # 200 oracle steps: the comparison is tested, not the run
    ctx = ReportContext(out_dir=tmp_path)
    for law in CONTROLLERS:
        ctx.results[f"native:{law}"] = run(paper_scenario().with_(T=0.1), law, engine="native")
    data = report.part_oracle(ctx)
    assert all(per["native"]["identical"] and not per["fmi2"]["compared"] for per in data["controllers"].values())
    good = ctx.results["native:st-ntsmc"]
    q = good.q.copy()
    q[150, 1] = np.nextafter(q[150, 1], np.inf)  # one ulp, inside the slice
    ctx.results["fmi2:st-ntsmc"] = dataclasses.replace(good, q=q)
    with pytest.raises(RuntimeError, match="st-ntsmc fmi2: q$"):
        report.part_oracle(ctx)
    q[150, 1] = good.q[150, 1]
    q[-1, 1] += 1.0  # outside the slice: not the oracle's to judge
    assert report.part_oracle(ctx)["controllers"]["st-ntsmc"]["fmi2"]["identical"]


def test_time_bounds_of_the_theorems_are_recorded(report_dir: Path) -> None:
    data = json.loads((report_dir / "report.json").read_text())
    bounds = data["parts"]["reproduction"]["data"]["time_bounds"]["st-ntsmc"]
    kinds = {b["theorem"] for b in bounds}
    assert {"Theorem 9 (46)", "Theorem 4 (6), closed form", "measured"} <= kinds
    t_r = next(b["t"] for b in bounds if b["theorem"] == "measured")
    t4 = next(b["t"] for b in bounds if b["theorem"].startswith("Theorem 4"))
    assert 0 < t_r < t4 < 10.0  # the sliding motion's bound starts where s was reached and ends within the run
    ntsmc = data["parts"]["reproduction"]["data"]["time_bounds"]["ntsmc-sign"]
    t7 = next(b["t"] for b in ntsmc if b["theorem"].startswith("Theorem 7"))
    t7_measured = next(b["t"] for b in ntsmc if b["theorem"] == "measured")
    assert t7_measured <= t7 < 10.0  # Theorem 7's bound holds on NTSMC's own run


def test_junit_has_one_case_per_part(report_dir: Path) -> None:
    root = ET.parse(report_dir / "junit.xml").getroot()
    suite = root.find("testsuite")
    assert suite is not None
    names = [c.get("name") for c in suite.findall("testcase")]
    assert "reproduction" in names and "broken" in names
    broken = next(c for c in suite.findall("testcase") if c.get("name") == "broken")
    assert broken.find("error") is not None
    assert int(suite.get("errors", "0")) >= 1 and int(suite.get("tests", "0")) == len(names)


def _probe_page(page: Path, width: int, profile: Path) -> dict:
    """Load the page in a same-origin frame `width` px wide (Chromium's windows are at least 500 px) and probe it."""
    frame = profile.parent / f"probe_{width}.html"
    wrapper = (
        '<!DOCTYPE html><html><body style="margin:0">'
        f'<iframe id="f" style="width:{width}px;height:1200px;border:0" srcdoc="{html.escape(page.read_text())}">'
        f"</iframe><script>{PROBE}"
        "document.getElementById('f').addEventListener('load', function () {"
        " var f = document.getElementById('f');"
        " document.body.setAttribute('data-probe', JSON.stringify(probe(f.contentDocument, f.contentWindow)));"
        "});</script></body></html>"
    )
    frame.write_text(wrapper)
    return chromium.probe(frame, width, profile)


@pytest.mark.parametrize("width", WIDTHS)
def test_page_reads_well_in_headless_chromium(report_dir: Path, tmp_path: Path, width: int) -> None:
    p = _probe_page(report_dir / "index.html", width, tmp_path / "profile")
    assert p["width"] == width
    text = p["text"]
    # no raw dumps: a JSON object, a Markdown table or image, or a Python float repr
    assert not re.search(r'\{\s*"[^"\n]{1,80}"\s*:', text), "a JSON object is visible"
    md_row = re.search(r"^\s*\|(?:[^|\n]*\|){2,}\s*$", text, re.M)  # | a | b |: three bars or more (|e1| is a norm)
    assert not md_row and not re.search(r"\|\s*:?-{3,}", text), f"Markdown table: {md_row}"
    assert "![" not in text, "a Markdown image is visible"
    long_floats = re.findall(r"\d\.\d{8,}", text)
    assert not long_floats, f"numbers not formatted for people: {long_floats[:5]}"
    # navigation: a table of contents whose links, like every other in-page link, land somewhere
    assert p["toc"] >= 7 and p["links"] > p["toc"]
    assert p["unresolved"] == [], f"in-page links without a target: {p['unresolved']}"
    assert {"#verdicts", "#reproduction", "#gains", "#campaign", "#benchmarks", "#evidence"} <= set(p["tocHrefs"])
    # every figure: drawn at a readable size, with alt text and a caption
    figs = {f["id"]: f for f in p["figures"]}
    assert {f"fig-{k}" for k in FIGURES} <= set(figs), sorted(figs)
    for f in figs.values():
        assert len(f["alt"]) > 20 and len(f["caption"]) > 20, f["id"]
        assert f["w"] >= min(300, 0.7 * width) and f["h"] > 100, f
    # the page does not scroll sideways (wide tables scroll in their own box)
    assert p["scrollWidth"] <= width + 1, f"page is {p['scrollWidth']} px wide in a {width} px viewport"
    assert p["height"] > 2000


def test_page_screenshot_is_not_blank(report_dir: Path, tmp_path: Path) -> None:
    import matplotlib.image as mpimg

    page = (report_dir / "index.html").resolve().as_uri()
    shot = tmp_path / "page.png"
    subprocess.run(
        [
            _chromium(),
            *CHROMIUM_FLAGS,
            f"--user-data-dir={tmp_path / 'profile'}",
            f"--screenshot={shot}",
            "--window-size=1400,2400",
            page,
        ],
        capture_output=True,
        timeout=120,
        check=False,
    )
    img = mpimg.imread(shot)
    assert img.shape[0] >= 2000 and img.shape[1] >= 1400
    # not blank: a white page has one colour; text, tables and figures give many
    assert np.unique((img[..., :3] * 255).astype(np.uint8).reshape(-1, 3), axis=0).shape[0] > 50


def test_numbers_for_people() -> None:
    assert num(0.20809658632325165) == "0.208"
    assert num(4.199999999999999) == "4.2"
    assert num([0.20809658632325165, 3.2855676137449272]) == "0.208, 3.29"
    assert num(423716.6386953583) == "4.24 × 10⁵"
    assert num(6.49506413952958e-09, "rad") == "6.5 × 10⁻⁹ rad"
    assert num(30000) == "30,000" and num(0.0) == "0" and num(None) == "—" and num(float("inf")) == "∞"
    assert num(-0.0526) == "−0.0526"


def test_every_fmu_carries_its_certificate(report_dir: Path) -> None:
    import zipfile

    from fmpy.validation import validate_fmu

    from ntsmc.fmu import iter_fmus
    from ntsmc.report.certificate import certify_all

    report = json.loads((report_dir / "report.json").read_text())
    certify_all(report)  # a second certificate, as a rebuilt report writes it, replaces the first
    for model, _fmi, path in iter_fmus():
        with zipfile.ZipFile(path) as z:
            doc = z.read("documentation/index.html").decode()
            rep = json.loads(z.read("documentation/report.json"))
        assert doc.count("Certificate of this FMU") == 1, path.name  # replaced, never stacked
        assert path.name in doc and "ntsmc_" in doc
        section = doc.split("<!-- ntsmc-certificate:begin -->")[1].split("<!-- ntsmc-certificate:end -->")[0]
        assert not re.findall(r"\d\.\d{8,}", section), "the certificate prints Python reprs"
        if model == "controller":
            conds = rep["parts"]["gains"]["data"]["fmus"][path.name]["conditions"]
            assert {c["id"] for c in conds} >= {"theorem4"} and all(c["passed"] for c in conds)
            assert "theorem4" in doc and "delta_max_34" in doc and "0.208" in section
            assert "compensate_delay" in section and "max |Δq|, compensated" in section  # the delay certificate
        else:
            assert "max |Δq|, compensated" not in section
        assert validate_fmu(str(path)) == []  # the rewritten archive is still a valid FMU


def test_the_integer_coded_twins_carry_their_enumeration_fmus_certificate(report_dir: Path) -> None:
    """The report certifies each controller's twin too (the same binary and start values): its documentation and
    report.json are the enumeration FMU's, byte for byte."""
    import zipfile

    from ntsmc.fmu import FMI_VERSIONS, locate

    for fmi in FMI_VERSIONS:
        with (
            zipfile.ZipFile(locate("controller", fmi)) as a,
            zipfile.ZipFile(locate("controller", fmi, integer_coded=True)) as b,
        ):
            for name in ("documentation/index.html", "documentation/report.json"):
                assert b.read(name) == a.read(name), f"FMI {fmi}: {name}"
            assert "Certificate of this FMU" in b.read("documentation/index.html").decode()
