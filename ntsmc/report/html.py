"""The HTML view of report.json: one self-contained page (inline SVG figures, no network).

The page opens with the verdicts (each row links to its evidence further down),
has a table of contents linked to section ids, folds long evidence into
<details>, and formats every number for people (ntsmc.report.fmt). The raw
benchmark records are offered as downloads (data: links), never printed.
"""

from __future__ import annotations

import base64
import json
from typing import Any, Mapping

from jinja2 import Environment, select_autoescape
from markupsafe import Markup

from ntsmc.report.benchmarks import headlines
from ntsmc.report.figures import Figure
from ntsmc.report.fmt import flatten, num

METRIC_UNITS = {
    "rms_error": ("RMS error, t ≥ 2 s", "rad"),
    "iae": ("∫|e| dt", "rad·s"),
    "settling_time": ("settling", "s"),
    "peak_torque": ("peak |τ|", "N·m"),
    "control_effort": ("∫τ² dt", "N²·m²·s"),
    "chattering_index": ("chattering", "N·m/s"),
    "reaching_time": ("reaching", "s"),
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
    ("benchmarks", "Benchmarks", "benchmarks"),
    ("evidence", "Evidence of each check", "verification"),
    ("about", "About this report", None),
)

TEMPLATE = r"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>ntsmc verification report</title>
<style>
 :root { --ok: #e3f6e3; --mid: #fff4d6; --bad: #fde2e2; --line: #ddd; --muted: #666; }
 * { box-sizing: border-box; }
 body { font: 15px/1.5 system-ui, -apple-system, "Segoe UI", sans-serif; margin: 0 auto; max-width: 1120px;
        color: #222; padding: 1em 1.2em 4em; }
 h1 { font-size: 1.6em; margin: .3em 0; } h2 { border-bottom: 1px solid #ccc; padding-bottom: .2em; margin-top: 2.2em; }
 h3 { margin: 1.4em 0 .4em; font-size: 1.05em; }
 p { max-width: 52em; }
 a { color: #1a5fa8; }
 .wide { overflow-x: auto; max-width: 100%; }
 table { border-collapse: collapse; margin: .6em 0; font-size: 13.5px; }
 th, td { border: 1px solid var(--line); padding: 3px 8px; text-align: left; vertical-align: top; }
 th { background: #f3f3f3; font-weight: 600; }
 td.n { text-align: right; white-space: nowrap; font-variant-numeric: tabular-nums; }
 .holds, .ok, .pass { background: var(--ok); } .corrected { background: var(--mid); }
 .fails, .error, .fail { background: var(--bad); }
 code { font-family: ui-monospace, "SFMono-Regular", Menlo, monospace; font-size: 12.5px; }
 code.cmd { display: block; white-space: pre-wrap; word-break: break-all; background: #f6f6f6; padding: .2em .4em; }
 pre { background: #f7f7f7; padding: .6em; overflow-x: auto; font-size: 12px; white-space: pre-wrap; }
 nav#toc { background: #f8f8f8; border: 1px solid #e4e4e4; padding: .5em 1em; margin: 1em 0; }
 nav#toc ol { margin: .2em 0; padding-left: 1.4em; columns: 2 16em; }
 figure { margin: 1em 0 1.6em; }
 figure svg { display: block; width: 100%; height: auto; max-width: 820px; }
 figure.half svg { max-width: 520px; }
 figcaption { font-size: 13px; color: #444; max-width: 52em; margin-top: .3em; }
 .pair { display: grid; grid-template-columns: repeat(auto-fit, minmax(300px, 1fr)); gap: 0 1.5em; }
 details { margin: .4em 0; border: 1px solid #e6e6e6; border-radius: 4px; padding: .2em .7em; }
 details[open] { padding-bottom: .6em; }
 summary { cursor: pointer; padding: .2em 0; }
 .small, .muted { color: var(--muted); font-size: 13px; }
 .verdict { display: inline-block; padding: 0 .45em; border-radius: 3px; font-weight: 600; font-size: 13px; }
 .notice { border: 2px solid #c0392b; background: var(--bad); padding: .5em 1em; }
 @media (max-width: 640px) {
   body { font-size: 14px; padding: .6em .7em 3em; }
   table { font-size: 12.5px; } th, td { padding: 2px 5px; }
   nav#toc ol { columns: 1; }
   figure:not(.half) svg { min-width: 600px; }  /* multi-panel figures keep legible labels: swipe inside the box */
 }
</style></head>
<body>
<h1>ntsmc verification report</h1>
<p class="small">Generated {{ r.generated }} · ntsmc {{ r.versions.ntsmc }} · Python {{ r.versions.python }}.
Source of truth: <code>report.json</code>; CI view: <code>junit.xml</code>.</p>

{% set ver = r.parts.get('verification') %}
{% if ver and ver.ok %}{% set counts = verdict_counts(ver.data.records) %}
<p><b>{{ ver.data.records | length }} checks of the paper's claims:</b>
{% for v, n in counts.items() %}<span class="verdict {{ v }}">{{ n }} {{ v }}</span>{% if not loop.last %} · {% endif %}{% endfor %}.</p>
{% endif %}
{% if failed %}<p class="notice">{{ failed | length }} part(s) FAILED: {% for p in failed %}“{{ p.title }}”{% if not loop.last %}, {% endif %}{% endfor %}.
Their errors are in <a href="#about">About this report</a>; the rest of the page holds what could be established.</p>{% endif %}

<nav id="toc" aria-label="Contents"><b>Contents</b><ol>
{% for sid, title in toc %}<li><a href="#{{ sid }}">{{ title }}</a></li>{% endfor %}
</ol></nav>

{% if ver and ver.ok %}
<section id="verdicts"><h2>Verdicts on the paper's claims</h2>
<p>Each check re-derives a claim of the paper and tests it; <span class="verdict holds">holds</span>: as printed,
<span class="verdict corrected">corrected</span>: true after a correction ntsmc implements,
<span class="verdict fails">fails</span>: false, with a counterexample. The check's name leads to its evidence.</p>
<div class="wide"><table><tr><th>check</th><th>equations</th><th>verdict</th><th>key evidence</th></tr>
{% for rec in ver.data.records %}<tr><td><a href="#check-{{ rec.id }}"><code>{{ rec.id }}</code></a></td>
<td>{{ rec.equations | join(', ') }}</td><td class="{{ rec.verdict }}">{{ rec.verdict }}</td>
<td>{{ headline(rec) }}</td></tr>
{% endfor %}</table></div>
</section>
{% endif %}

{% set rep = r.parts.get('reproduction') %}
{% if rep and rep.ok %}
<section id="reproduction"><h2>Reproduction of Section 4</h2>
<p>Reference (50), initial state (51), friction and disturbance (49), Table 1 gains, Ts = 0.1 ms with
zero-order hold, 10 s; engine <code>{{ rep.data.engine }}</code>. RMS over t ≥ {{ num(r.tolerances.rms_window_start_s, 's') }};
settling tolerance {{ num(r.tolerances.settle_tol_rad, 'rad') }}.</p>
{{ metrics_table(rep.data.metrics) }}
<h3>The paper's claims against the measurement</h3>
<div class="wide"><table><tr><th>paper's claim</th><th>joint</th><th>ST-NTSMC</th><th>C-TSMC</th><th>measured</th></tr>
{% for c in rep.data.claims %}{% set u = claim_unit(c.metric) %}<tr><td>{{ c.claim }}</td><td>{{ c.joint }}</td>
<td class="n">{{ num(c['st-ntsmc'], u) }}</td><td class="n">{{ num(c['c-tsmc'], u) }}</td>
<td class="{{ 'holds' if c.holds else 'fails' }}">{{ 'agrees' if c.holds else 'disagrees' }}</td></tr>{% endfor %}
</table></div>
{{ fig('convergence') }}
{% if rep.data.time_bounds %}
<div class="wide"><table><tr><th>controller</th><th>time bound</th><th>value</th><th>premise</th></tr>
{% for law, bs in rep.data.time_bounds.items() %}{% for b in bs %}<tr><td>{{ label(law) }}</td>
<td>{{ b.theorem }}: {{ b.what or b.label }}</td>
<td class="n">{{ num(b.t, 's') if b.t is not none else '∞ (no bound)' }}</td><td>{{ b.premise }}</td></tr>
{% endfor %}{% endfor %}
</table></div>
<p class="small">C-TSMC (52) is the paper's baseline; no theorem of the paper bounds its times.</p>
{% endif %}
{{ fig('torques') }}
{{ fig('phase') }}
{{ fig('tracking') }}
</section>
{% endif %}

{% set gains = r.parts.get('gains') %}
{% if gains and gains.ok %}
<section id="gains"><h2>Gains and their certificate</h2>
<div class="pair">{{ fig('gain-region', 'half') }}{{ fig('delta-max', 'half') }}</div>
{% for names, cert in certificates(gains.data.fmus) %}
<h3>Gain conditions on the default parameters of {% for n in names %}<code>{{ n }}</code>{% if not loop.last %} and {% endif %}{% endfor %}</h3>
{{ certificate_tables(cert) }}
{% endfor %}
</section>
{% endif %}

{% set cos = r.parts.get('cosimulation') %}
{% if cos and cos.ok %}
<section id="equivalence"><h2>FMU co-simulation against the Python side</h2>
<div class="wide"><table><tr><th>run</th><th>max |Δq|</th><th>max |Δτ|</th></tr>
{% for k, d in cos.data.differences.items() %}<tr><td>{{ k }}</td><td class="n">{{ diff(d.max_abs_dq, 'rad') }}</td>
<td class="n">{{ diff(d.max_abs_dtau, 'N·m') }}</td></tr>{% endfor %}
</table></div>
{% if cos.data.note %}<p>{{ cos.data.note }}</p>{% endif %}
{% if 'equivalence' in figures %}{{ fig('equivalence') }}{% else %}<p>Every sample of every FMU run equals the Python-side
run exactly (Δ = 0), so there is no difference to plot.</p>{% endif %}
</section>
{% endif %}

{% set fm = r.parts.get('fmus') %}
{% if fm and fm.ok %}
<section id="fmus"><h2>The FMUs</h2>
<div class="wide"><table><tr><th>FMU</th><th>FMI</th><th>model</th><th>platform</th><th>glibc floor</th>
<th>exported symbols</th><th>fmpy validation</th><th>doStep (median)</th></tr>
{% for name, f in fm.data.fmus.items() %}<tr><td><code>{{ name }}</code></td><td>{{ f.fmi_version }}</td>
<td>{{ f.model_name }}</td>
<td>{{ f.platforms | join(', ') }}</td><td>{{ f.glibc_floor }}</td>
<td>{{ f.exported | length }}{{ ', all FMI' if f.only_fmi_exported else ', NOT only FMI' }}</td>
<td class="{{ 'fails' if f.validation else 'holds' }}">{{ f.validation | join('; ') if f.validation else 'no problems' }}</td>
<td>{{ dostep(f) }}</td></tr>{% endfor %}
</table></div>
{% for name, f in fm.data.fmus.items() %}
<details><summary><code>{{ name }}</code>: {{ f.variables | length }} variables</summary>
<div class="wide"><table><tr><th>name</th><th>causality</th><th>variability</th><th>start</th><th>unit</th>
<th>description</th></tr>
{% for v in f.variables %}<tr><td><code>{{ v.name }}</code></td><td>{{ v.causality }}</td><td>{{ v.variability }}</td>
<td class="n">{{ start(v.start) }}</td><td>{{ v.unit }}</td><td>{{ v.description }}</td></tr>{% endfor %}
</table></div></details>
{% endfor %}
</section>
{% endif %}

{% set camp = r.parts.get('campaign') %}
{% if camp and camp.ok %}
<section id="campaign"><h2>Robustness campaign</h2>
{% if camp.data.skipped %}<p>{{ camp.data.skipped }}.</p>{% else %}{% set s = camp.data.summary %}
<p><b>{{ s.name }}</b> (spec {{ s.spec_hash }}){% if s.description %}: {{ s.description }}{% endif %}</p>
<p>{{ num(s.runs_stored) }} of {{ num(s.runs_expected) }} runs stored ({{ num(s.samples) }} samples, seed {{ s.seed }},
engine {{ s.engine }}, T = {{ num(s.T, 's') }}, Ts = {{ num(s.Ts, 's') }}). Pass criteria: {{ criteria(s.criteria) }}.
Varying inputs: {{ s.varying_inputs | join(', ') or 'none' }}.</p>
<div class="wide"><table><tr><th>controller</th><th>runs</th><th>pass rate</th><th>diverged</th><th>errors</th>
<th>max |e| median / p95 / max</th><th>peak |τ| median / p95</th></tr>
{% for label, c in s.controllers.items() %}{% set me = c.metrics.max_error %}{% set pt = c.metrics.peak_torque %}
<tr><td>{{ label }}</td><td class="n">{{ num(c.runs) }}</td><td class="n">{{ pct(c.pass_rate) }}</td>
<td class="n">{{ c.diverged }}</td>
<td class="n">{{ c.errors }}</td><td class="n">{{ num(me.median) }} / {{ num(me.p95) }} / {{ num(me.max, 'rad') }}</td>
<td class="n">{{ num(pt.median) }} / {{ num(pt.p95, 'N·m') }}</td></tr>{% endfor %}
</table></div>
{{ fig('campaign-pass') }}
{{ fig('campaign-cdf') }}
<h3>Worst cases</h3>
<p class="small">Ranked by severity, the largest metric/limit ratio. Each runs again on its own with its command.</p>
<div class="wide"><table><tr><th>controller</th><th>sample</th><th>result</th><th>severity</th><th>max |e|</th>
<th>peak |τ|</th>
<th>inputs that vary</th><th>re-run</th></tr>
{% for label, cases in s.worst.items() %}{% for c in cases %}<tr><td>{{ label }}</td><td class="n">{{ c.sample }}</td>
<td class="{{ 'pass' if c.passed else 'fail' }}">{{ c.status }}, {{ 'pass' if c.passed else 'fail' }}</td>
<td class="n">{{ num(c.severity) }}</td><td class="n">{{ num(c.metrics.max_error, 'rad') }}</td>
<td class="n">{{ num(c.metrics.peak_torque, 'N·m') }}</td>
<td>{% for k in s.varying_inputs if k in c.inputs %}{{ k }} = {{ num(c.inputs[k]) }}{% if not loop.last %}, {% endif %}{% endfor %}</td>
<td><code class="cmd">{{ c.rerun_command }}</code>{% if c.simulate_command %}<details><summary>as ntsmc simulate</summary>
<code class="cmd">{{ c.simulate_command }}</code></details>{% endif %}</td></tr>{% endfor %}{% endfor %}
</table></div>
{% endif %}
</section>
{% endif %}

{% set bench = r.parts.get('benchmarks') %}
{% if bench and bench.ok %}{% set rows = bench_rows(bench.data) %}
<section id="benchmarks"><h2>Benchmarks</h2>
<p>The latest committed figures of the scripts in <code>benchmarks/</code> (medians; they were measured on a shared
2-core machine, see each record).</p>
<div class="wide"><table><tr><th>what</th><th>script</th><th>measured</th><th>target</th><th>meets it</th></tr>
{% for b in rows %}<tr><td>{{ b.what }}</td><td><code>{{ b.script }}</code></td><td class="n">{{ b.measured_text }}</td>
<td class="n">{{ b.target_text }}</td>
<td class="{{ '' if b.meets is none else ('holds' if b.meets else 'fails') }}">{{ '—' if b.meets is none else ('yes' if b.meets else 'NO') }}</td></tr>{% endfor %}
</table></div>
{{ fig('benchmarks') }}
<p>Raw records: {% for name, b in bench.data.items() %}<a download="{{ name }}.json" href="{{ data_uri(b) }}">{{ name }}.json</a>{% if not loop.last %} · {% endif %}{% endfor %}.</p>
</section>
{% endif %}

{% if ver and ver.ok %}
<section id="evidence"><h2>Evidence of each check</h2>
{% for rec in ver.data.records %}
<details id="check-{{ rec.id }}"><summary><code>{{ rec.id }}</code> <span class="verdict {{ rec.verdict }}">{{ rec.verdict }}</span>
{{ rec.equations | join(', ') }}: {{ headline(rec) }}</summary>
<p><b>Claim.</b> {{ rec.claim }}</p>
{% if rec.method %}<p><b>Method.</b> {{ rec.method }}</p>{% endif %}
{% if rec.corrected %}<p><b>Correction.</b> {{ rec.corrected }}</p>{% endif %}
<div class="wide"><table><tr><th>evidence</th><th>value</th></tr>
{% for k, v in flatten(rec.evidence) %}<tr><td>{{ k }}</td><td>{{ v }}</td></tr>{% endfor %}
</table></div></details>
{% endfor %}
</section>
{% endif %}

<section id="about"><h2>About this report</h2>
<div class="wide"><table><tr><th>part</th><th>status</th><th>time</th></tr>
{% for name, p in r.parts.items() %}<tr class="{{ 'ok' if p.ok else 'error' }}"><td>{{ p.title }}</td>
<td>{{ 'done' if p.ok else 'FAILED' }}</td><td class="n">{{ num(p.seconds, 's') }}</td></tr>{% endfor %}
</table></div>
{% for p in failed %}<details open><summary>Part “{{ p.title }}” failed</summary><pre>{{ p.error }}</pre></details>{% endfor %}
<p class="small">{% for k, v in r.versions.items() if k != 'platform' %}{{ k }} {{ v }}{% if not loop.last %} · {% endif %}{% endfor %}<br>
{{ r.versions.platform }}</p>
</section>

<script>
 // a link to a check's evidence opens its <details>
 function openTarget() {
   var el = location.hash && document.getElementById(location.hash.slice(1));
   if (el && el.tagName === 'DETAILS') { el.open = true; el.scrollIntoView(); }
 }
 window.addEventListener('hashchange', openTarget);
 window.addEventListener('load', openTarget);
</script>
</body></html>
"""


def record_headline(record: Mapping[str, Any]) -> str:
    """The record's own headline when it carries one, else the one `ntsmc verify` prints, else a few scalars."""
    own = record.get("headline")
    if isinstance(own, str) and own:
        return own
    try:
        from verification.summary import headline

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
    from markupsafe import escape

    from ntsmc.reproduce import LABELS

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
    from markupsafe import escape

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
    from markupsafe import escape

    from ntsmc.reproduce import LABELS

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
        label=lambda k: LABELS.get(k, k),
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
