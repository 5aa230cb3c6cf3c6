"""The HTML view of report.json: one self-contained page (inline SVG figures, no network).

The page opens with the verdicts (each row links to its evidence further down),
has a table of contents linked to section ids, folds long evidence into
<details>, and formats every number for people (ntsmc.fmt). The raw
benchmark records are offered as downloads (data: links), never printed.
"""

from __future__ import annotations

import base64
import json
from pathlib import Path
from typing import Any, Mapping

from jinja2 import Environment, select_autoescape
from markupsafe import Markup, escape

from ntsmc.fmt import flatten, num
from ntsmc.report.benchmarks import headlines
from ntsmc.report.figures import LABELS as FIGURE_LABELS
from ntsmc.report.figures import Figure
from ntsmc.reproduce import LABELS
from ntsmc.verification.summary import headline

METRIC_UNITS = {
    "rms_error": ("RMS error, t ≥ 2 s", "rad"),
    "iae": ("∫|e| dt", "rad·s"),
    "settling_time": ("settling", "s"),
    "peak_torque": ("peak |τ|", "N·m"),
    "control_effort": ("∫τ² dt", "N²·m²·s"),
    "chattering_index": ("chattering", "N·m/s"),
    "reaching_time": ("reaching", "s"),
    "sign_reversals": ("sign reversals of τ, t ≥ 2 s", ""),
    "max_error": ("max |e|", "rad"),
    "final_error": ("final |e|", "rad"),
}
CLAIM_UNITS = {k: v[1] for k, v in METRIC_UNITS.items()}

SECTIONS = (
    ("verdicts", "Verdicts on the paper's claims", "verification"),
    ("reproduction", "Reproduction of Section 4", "reproduction"),
    ("gains", "Gains and their certificate", "gains"),
    ("equivalence", "FMU co-simulation against the Python side", "cosimulation"),
    ("fmus", "The FMUs", "fmus"),
    ("campaign", "Robustness campaign", "campaign"),
    ("tune", "Certified gain tuning", "tune"),
    ("benchmarks", "Benchmarks", "benchmarks"),
    ("evidence", "Evidence of each check", "verification"),
    ("about", "About this report", None),
)

TEMPLATE = (Path(__file__).with_name("page.html.j2")).read_text(encoding="utf-8")  # the page, a Jinja template


def record_headline(record: Mapping[str, Any]) -> str:
    """The record's own headline when it carries one, else the one `ntsmc verify` prints, else a few scalars."""
    own = record.get("headline")
    if isinstance(own, str) and own:
        return own
    try:
        text = headline(dict(record))
        if text:
            return text
    except Exception:  # noqa: BLE001 - a record of a check that crashed has no headline
        pass
    evidence = record.get("evidence", {})
    if not isinstance(evidence, Mapping):
        return num(evidence)
    items = [
        f"{k} = {v}"
        for k, v in flatten({k: v for k, v in evidence.items() if isinstance(v, (int, float, str)) and k != "seconds"})
    ]
    return "; ".join(items[:4])[:300]


def _metrics_table(metrics: Mapping[str, Mapping[str, Mapping[str, Any]]]) -> Markup:
    """controller × joint rows, one column per metric, each header with its unit."""
    names = list(next(iter(next(iter(metrics.values())).values())))
    head = "".join(
        f"<th>{escape(METRIC_UNITS.get(n, (n, ''))[0])}"
        + (f" ({escape(METRIC_UNITS[n][1])})" if METRIC_UNITS.get(n, ("", ""))[1] else "")
        + "</th>"
        for n in names
    )
    rows = "".join(
        f"<tr><td>{escape(LABELS.get(c, c))}</td><td>{escape(j)}</td>"
        + "".join(f'<td class="n">{escape(num(v))}</td>' for v in vals.values())
        + "</tr>"
        for c, joints in metrics.items()
        for j, vals in joints.items()
    )
    return Markup(f'<div class="wide"><table><tr><th>controller</th><th>joint</th>{head}</tr>{rows}</table></div>')


def certificates(fmus: Mapping[str, Any]) -> list[tuple[list[str], Any]]:
    """The FMUs' gain evaluations, grouped: FMUs with equal evaluations share one entry."""
    groups: list[tuple[list[str], Any]] = []
    for name, cert in fmus.items():
        for names, c in groups:
            if c == cert:
                names.append(name)
                break
        else:
            groups.append(([name], cert))
    return groups


def certificate_tables(cert: Mapping[str, Any]) -> Markup:
    """The conditions (with margins per joint) and the certified bounds of one gain evaluation, as HTML tables."""
    rows = []
    for c in cert.get("conditions", []):
        ok = bool(c.get("passed"))
        rows.append(
            f"<tr><td>{escape(c.get('id', ''))}</td><td>{escape(', '.join(c.get('equations') or []))}</td>"
            f'<td>{escape(c.get("statement", ""))}</td><td class="n">{escape(num(c.get("margin")))}</td>'
            f"<td>{escape(c.get('margin_of', ''))}</td>"
            f'<td class="{"pass" if ok else "fail"}">{"pass" if ok else "FAIL"}</td></tr>'
        )
    cond = (
        '<div class="wide"><table><tr><th>condition</th><th>equations</th><th>statement</th><th>margin per joint</th>'
        "<th>margin of</th><th>result</th></tr>" + "".join(rows) + "</table></div>"
    )
    bounds = "".join(
        f"<tr><td><code>{escape(k)}</code></td><td>{escape(CERTIFICATE_MEANING.get(k, ''))}</td>"
        f'<td class="n">{escape(num(v))}</td></tr>'
        for k, v in cert.get("certificates", {}).items()
    )
    cert_table = (
        '<div class="wide"><table><tr><th>certified bound</th><th>meaning</th><th>value per joint</th></tr>'
        + bounds
        + "</table></div>"
    )
    return Markup(cond + cert_table)


CERTIFICATE_MEANING = {
    "delta_max_34": "largest δ of (33), |d| ≤ δ|s|^½, that (34) certifies",
    "delta_max_exact_P36": "largest δ of (33) for which the P of (36) is a Lyapunov function (exact)",
    "delta2_max_lipschitz": "largest δ₂ of |ḋ| ≤ δ₂ (Moreno–Osorio condition)",
    "delta2_max_exact_P36": "largest δ₂ of |ḋ| ≤ δ₂ for the P of (36) (exact)",
    "dbar_max_theorem7": "largest D̄ of (2) that Theorem 7 allows (λmin(η))",
    "lipschitz_max_implicit_I7": "largest L of |ḋ| ≤ L for which the implicit steady state |s| ≤ L·Ts² holds (I7)",
}


def _start(v: Any) -> str:
    try:
        return num(float(v))
    except (TypeError, ValueError):
        return "—" if v is None else str(v)


def _dostep(f: Mapping[str, Any]) -> str:
    d = next((v for k, v in f.items() if k.startswith("doStep_ns")), None)
    if not isinstance(d, Mapping) or not d:
        return "—"
    vals = [v.get("doStep_ns") for v in d.values() if isinstance(v, Mapping) and v.get("doStep_ns") is not None]
    if not vals:
        return "—"
    return f"{num(min(vals))}–{num(max(vals), 'ns')} over {len(vals)} laws"


def _criteria(c: Mapping[str, Any]) -> str:
    names = {
        "error_tol": ("max |e|", "rad"),
        "error_time": ("from t", "s"),
        "peak_torque": ("peak |τ|", "N·m"),
        "rms_error": ("RMS error", "rad"),
    }
    parts = []
    for k, v in c.items():
        what, unit = names.get(k, (k, ""))
        parts.append(f"{what} {'≥' if k == 'error_time' else '≤'} {num(v, unit)}")
    return ", ".join(parts) or "none (a run passes when it finishes)"


def _data_uri(obj: Any) -> str:
    raw = json.dumps(obj, indent=2, default=str).encode()
    return "data:application/json;base64," + base64.b64encode(raw).decode()


def toc(report: Mapping[str, Any]) -> list[tuple[str, str]]:
    """(section id, title) of the sections the page holds, in page order."""
    parts = report.get("parts", {})
    return [(sid, title) for sid, title, part in SECTIONS if part is None or parts.get(part, {}).get("ok")]


def render_html(report: dict[str, Any], figures: Mapping[str, Figure]) -> str:
    """The page for a report dict (as written to report.json) and its figures."""
    numbers: dict[str, int] = {}

    def fig(key: str, cls: str = "") -> Markup:
        f = figures.get(key)
        if f is None:
            return Markup("")
        numbers[key] = numbers.get(key) or len(numbers) + 1
        return Markup(
            f'<figure id="fig-{escape(key)}" class="{escape(cls)}"><div class="wide">{f.svg}</div>'
            f"<figcaption><b>Figure {numbers[key]}.</b> {escape(f.caption)}</figcaption></figure>"
        )

    def verdict_counts(records: list[Mapping[str, Any]]) -> dict[str, int]:
        out: dict[str, int] = {}
        for v in ("holds", "corrected", "fails"):
            n = sum(1 for r in records if r.get("verdict") == v)
            if n:
                out[v] = n
        return out

    env = Environment(autoescape=select_autoescape(default=True))
    failed = [p for p in report.get("parts", {}).values() if not p.get("ok")]
    return env.from_string(TEMPLATE).render(
        r=report,
        figures=figures,
        failed=failed,
        toc=toc(report),
        fig=fig,
        num=num,
        headline=record_headline,
        metrics_table=_metrics_table,
        claim_unit=lambda m: CLAIM_UNITS.get(m, ""),
        label=lambda k: FIGURE_LABELS.get(k, k),
        certificates=certificates,
        certificate_tables=certificate_tables,
        start=_start,
        dostep=_dostep,
        criteria=_criteria,
        pct=lambda x: "—" if x is None else f"{100 * x:.1f} %",
        bench_rows=headlines,
        data_uri=_data_uri,
        flatten=flatten,
        verdict_counts=verdict_counts,
        diff=lambda v, unit: "0 (bit-identical)" if v == 0 else num(v, unit),
    )
