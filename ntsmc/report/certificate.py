"""The certificate each .fmu carries: documentation/index.html and documentation/report.json.

`ntsmc report` evaluates the gain conditions on each controller FMU's own
start values and writes, into every FMU, a certificate section (between two
markers, so a later report replaces it) in front of the FMU's own
documentation, and the report JSON beside it.
"""

from __future__ import annotations

import json
import time
import zipfile
from pathlib import Path
from typing import Any

from jinja2 import Environment, select_autoescape

from ntsmc.atomic import atomic_path
from ntsmc.fmt import num
from ntsmc.fmu import iter_fmus, locate
from ntsmc.report.html import CERTIFICATE_MEANING, record_headline

BEGIN, END = "<!-- ntsmc-certificate:begin -->", "<!-- ntsmc-certificate:end -->"
DOC, REPORT = "documentation/index.html", "documentation/report.json"

SECTION = Path(__file__).with_name("certificate.html.j2").read_text(encoding="utf-8")  # a Jinja template


def certificate_section(report: dict[str, Any], fmu_name: str) -> str:
    """The HTML section for one FMU, from a report dict (as in report.json)."""
    parts = report.get("parts", {})
    facts = parts.get("fmus", {}).get("data", {}).get("fmus", {}).get(fmu_name, {})
    gains = parts.get("gains", {}).get("data", {}).get("fmus", {}).get(fmu_name)
    records = parts.get("verification", {}).get("data", {}).get("records", [])
    # what a one-sample delay does, for the controller (the plant has no law to delay)
    delay = parts.get("cosimulation", {}).get("data", {}).get("coupling") if "controller" in fmu_name else None
    # the run-time-error proof of the controller's C (benchmarks/results/eva.json, through the report's benchmarks)
    proof = parts.get("benchmarks", {}).get("data", {}).get("eva") if "controller" in fmu_name else None
    # the deductive proof of the torque limit and the integrator's box (benchmarks/results/wp.json)
    functional = parts.get("benchmarks", {}).get("data", {}).get("wp") if "controller" in fmu_name else None

    env = Environment(autoescape=select_autoescape(default=True))
    body = env.from_string(SECTION).render(
        versions=report.get("versions", {}),
        generated=report.get("generated"),
        fmu=fmu_name,
        facts=facts,
        gains=gains,
        records=records,
        delay=delay,
        proof=proof,
        functional=functional,
        num=num,
        meaning=CERTIFICATE_MEANING,
        headline=record_headline,
    )
    return f"{BEGIN}\n{body}\n{END}"


def _with_section(doc: str, section: str) -> str:
    if BEGIN in doc and END in doc:
        head, rest = doc.split(BEGIN, 1)
        return head + section + rest.split(END, 1)[1]
    marker = "<body>"
    i = doc.find(marker)
    if i < 0:
        return section + doc
    return doc[: i + len(marker)] + "\n" + section + doc[i + len(marker) :]


def issued(fmu: str | Path) -> str | None:
    """When the certificate in the .fmu was issued (its report's `generated`), or None if it has none."""
    with zipfile.ZipFile(fmu) as z:
        if REPORT not in z.namelist():
            return None
        try:
            return str(json.loads(z.read(REPORT)).get("generated", "an unknown date"))
        except (ValueError, AttributeError):
            return None


def embed(fmu: str | Path, report: dict[str, Any], as_name: str | None = None) -> None:
    """Write the certificate and report.json into the .fmu (atomically: a new archive replaces the old).

    `as_name`: the FMU whose facts the certificate states, when not this file's own name (the integer-coded
    twin carries its enumeration FMU's certificate: the same binary and start values, so the same certificate,
    byte for byte)."""
    fmu = Path(fmu)
    with zipfile.ZipFile(fmu) as z:
        entries = [(info, z.read(info.filename)) for info in z.infolist() if info.filename != REPORT]
    doc = next((data.decode() for info, data in entries if info.filename == DOC), "<html><body></body></html>")
    new_doc = _with_section(doc, certificate_section(report, as_name or fmu.name))
    with atomic_path(fmu) as tmp:  # the normal file mode, not mkstemp's 0600: others must read the FMU
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as out:
            for info, data in entries:
                out.writestr(info, new_doc.encode() if info.filename == DOC else data)
            if not any(info.filename == DOC for info, _ in entries):
                out.writestr(_entry(DOC), new_doc)
            out.writestr(_entry(REPORT), json.dumps(report, indent=2) + "\n")


def certify_all(report: dict[str, Any]) -> list[str]:
    """Embed the certificate of `report` into every built controller and plant FMU and into each controller's
    integer-coded twin (the same binary and start values: its enumeration FMU's certificate); the names written."""
    done = []
    for model, fmi, path in iter_fmus():
        embed(path, report)
        done.append(path.name)
        if model == "controller":
            twin = locate(model, fmi, integer_coded=True)
            embed(twin, report, as_name=path.name)
            done.append(twin.name)
    return done


def _entry(name: str) -> zipfile.ZipInfo:
    """A new archive entry readable by everyone (rw-r--r--), dated now; writestr(name) would make it 0600."""
    info = zipfile.ZipInfo(name, date_time=time.localtime()[:6])
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = 0o100644 << 16
    return info
