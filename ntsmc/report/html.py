"""The HTML view of report.json: one self-contained page (figures inline, no network)."""

from __future__ import annotations

import json
from typing import Any

from jinja2 import Environment, select_autoescape

TEMPLATE = r"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>ntsmc verification report</title>
<style>
 body { font: 14px/1.45 system-ui, sans-serif; margin: 2em auto; max-width: 1100px; color: #222; padding: 0 1em; }
 h1 { font-size: 1.6em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: .2em; margin-top: 2em; }
 table { border-collapse: collapse; margin: .8em 0; font-size: 13px; }
 th, td { border: 1px solid #ddd; padding: 3px 7px; text-align: left; vertical-align: top; }
 th { background: #f3f3f3; }
 .holds, .ok, .pass { background: #e3f6e3; } .corrected { background: #fff4d6; }
 .fails, .error, .fail { background: #fde2e2; }
 code, pre { font-family: ui-monospace, monospace; font-size: 12px; }
 pre { background: #f7f7f7; padding: .6em; overflow-x: auto; }
 img { max-width: 100%; border: 1px solid #eee; margin: .4em 0; }
 .small { color: #666; font-size: 12px; }
</style></head>
<body>
<h1>ntsmc verification report</h1>
<p class="small">Generated {{ r.generated }} · ntsmc {{ r.versions.ntsmc }} · Python {{ r.versions.python }} ·
{% for k, v in r.versions.items() if k not in ("ntsmc", "python", "platform") %}{{ k }} {{ v }}{% if not loop.last %} · {% endif %}{% endfor %}
<br>{{ r.versions.platform }}. Source of truth: <code>report.json</code>; CI view: <code>junit.xml</code>.</p>

<table><tr><th>part</th><th>status</th><th>time</th></tr>
{% for name, p in r.parts.items() %}<tr class="{{ 'ok' if p.ok else 'error' }}"><td>{{ p.title }}</td>
<td>{{ 'done' if p.ok else 'FAILED' }}</td><td>{{ '%.1f' % p.seconds }} s</td></tr>{% endfor %}
</table>
{% for name, p in r.parts.items() if not p.ok %}
<h3>Part “{{ p.title }}” failed</h3><pre>{{ p.error }}</pre>
{% endfor %}

{% set ver = r.parts.get('verification') %}
{% if ver and ver.ok %}
<h2 id="verdicts">Verdicts on the paper's claims</h2>
<table><tr><th>check</th><th>equations</th><th>claim</th><th>verdict</th><th>evidence</th></tr>
{% for rec in ver.data.records %}<tr><td><code>{{ rec.id }}</code></td><td>{{ rec.equations | join(', ') }}</td>
<td>{{ rec.claim }}</td><td class="{{ rec.verdict }}">{{ rec.verdict }}</td><td>{{ one_line(rec) }}</td></tr>
{% endfor %}</table>
<h3>Corrected statements</h3>
<table><tr><th>check</th><th>correction</th></tr>
{% for rec in ver.data.records if rec.corrected %}<tr><td><code>{{ rec.id }}</code></td><td>{{ rec.corrected }}</td></tr>{% endfor %}
</table>
{% endif %}

{% set gains = r.parts.get('gains') %}
{% if gains and gains.ok %}
<h2 id="gains">Gain certificate (FMU default parameters)</h2>
{% for fmu, cert in gains.data.fmus.items() %}
<h3><code>{{ fmu }}</code></h3>
<table><tr><th>condition</th><th>equations</th><th>statement</th><th>margin per joint</th><th>result</th></tr>
{% for c in cert.conditions %}<tr><td>{{ c.id }}</td><td>{{ (c.equations or []) | join(', ') }}</td><td>{{ c.statement }}</td>
<td>{{ c.margin | map('fmtn') | join(', ') }} <span class="small">({{ c.margin_of }})</span></td>
<td class="{{ 'pass' if c.passed else 'fail' }}">{{ 'pass' if c.passed else 'fail' }}</td></tr>{% endfor %}
</table>
<table><tr><th>certified bound (the largest perturbation these gains tolerate)</th><th>value per joint</th></tr>
{% for k, v in cert.certificates.items() %}<tr><td><code>{{ k }}</code></td><td>{{ (v if v is iterable and v is not string else [v]) | map('fmtn') | join(', ') }}</td></tr>{% endfor %}
</table>
{% endfor %}
{% endif %}

{% set rep = r.parts.get('reproduction') %}
{% if rep and rep.ok %}
<h2 id="reproduction">Reproduction of Section 4</h2>
<p>Reference (50), initial state (51), friction and disturbance (49), Table 1 gains, Ts = 1e-4 s, 10 s; engine
<code>{{ rep.data.engine }}</code>. RMS over t ≥ {{ r.tolerances.rms_window_start_s }} s; settling tolerance
{{ r.tolerances.settle_tol_rad }} rad.</p>
{{ metrics_table(rep.data.metrics) }}
<table><tr><th>paper's claim</th><th>joint</th><th>ST-NTSMC</th><th>C-TSMC</th><th>measured</th></tr>
{% for c in rep.data.claims %}<tr><td>{{ c.claim }} ({{ c.metric }})</td><td>{{ c.joint }}</td><td>{{ fmt(c['st-ntsmc']) }}</td>
<td>{{ fmt(c['c-tsmc']) }}</td><td class="{{ 'holds' if c.holds else 'fails' }}">{{ 'agrees' if c.holds else 'disagrees' }}</td></tr>{% endfor %}
</table>
{% for key in ('tracking', 'errors', 'torques', 'surfaces') if ('reproduction-' ~ key) in figures %}
<img alt="reproduction {{ key }}" src="{{ figures['reproduction-' ~ key] }}">
{% endfor %}
{% endif %}

{% set cos = r.parts.get('cosimulation') %}
{% if cos and cos.ok %}
<h2 id="equivalence">FMU co-simulation and equivalence with the Python simulator</h2>
<table><tr><th>run</th><th>max |Δq| (rad)</th><th>max |Δτ| (N·m)</th></tr>
{% for k, d in cos.data.differences.items() %}<tr><td>{{ k }}</td><td>{{ fmt(d.max_abs_dq) }}</td><td>{{ fmt(d.max_abs_dtau) }}</td></tr>{% endfor %}
</table>
{% if cos.data.note %}<p>{{ cos.data.note }}</p>{% endif %}
{% for key in figures if key.startswith('equivalence') %}<img alt="{{ key }}" src="{{ figures[key] }}">{% endfor %}
{% endif %}

{% set fm = r.parts.get('fmus') %}
{% if fm and fm.ok %}
<h2 id="fmus">FMU facts</h2>
{% for name, f in fm.data.fmus.items() %}
<h3><code>{{ name }}</code></h3>
<p>FMI {{ f.fmi_version }} co-simulation · model <code>{{ f.model_name }}</code> · platforms {{ f.platforms | join(', ') }} ·
glibc floor <b>{{ f.glibc_floor }}</b> · exported symbols {{ f.exported | length }} (all FMI: {{ f.only_fmi_exported }}) ·
validation: {% if f.validation %}<span class="fails">{{ f.validation | join('; ') }}</span>{% else %}<span class="holds">no problems</span>{% endif %}</p>
{% if f['doStep_ns (benchmarks/results/fmu.json)'] %}<p class="small">doStep cost (median ns, committed benchmark):
{% for law, d in f['doStep_ns (benchmarks/results/fmu.json)'].items() %}{{ law }} {{ fmt(d.doStep_ns) }}{% if not loop.last %} · {% endif %}{% endfor %}</p>{% endif %}
<details><summary>{{ f.variables | length }} variables</summary>
<table><tr><th>name</th><th>causality</th><th>variability</th><th>start</th><th>unit</th><th>description</th></tr>
{% for v in f.variables %}<tr><td><code>{{ v.name }}</code></td><td>{{ v.causality }}</td><td>{{ v.variability }}</td>
<td>{{ v.start }}</td><td>{{ v.unit }}</td><td>{{ v.description }}</td></tr>{% endfor %}
</table></details>
{% endfor %}
{% endif %}

{% set camp = r.parts.get('campaign') %}
{% if camp and camp.ok %}
<h2 id="campaign">Robustness campaign</h2>
{% if camp.data.skipped %}<p>{{ camp.data.skipped }}</p>{% else %}<pre>{{ camp.data.markdown }}</pre>{% endif %}
{% for key in figures if key.startswith('campaign') %}<img alt="{{ key }}" src="{{ figures[key] }}">{% endfor %}
{% endif %}

{% set bench = r.parts.get('benchmarks') %}
{% if bench and bench.ok %}
<h2 id="benchmarks">Benchmarks (latest committed figures)</h2>
{% for name, b in bench.data.items() %}<h3>{{ name }}</h3><pre>{{ pretty(b) }}</pre>{% endfor %}
{% endif %}

<script>
 // lets a headless browser (and the tests) see that every figure decoded
 window.addEventListener('load', function () {
   var imgs = Array.prototype.slice.call(document.images);
   var ok = imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; }).length;
   document.body.setAttribute('data-images', ok + '/' + imgs.length);
 });
</script>
</body></html>
"""


def _fmt(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, (int, float)):
        return f"{v:.4g}"
    return str(v)


def _one_line(record: dict[str, Any]) -> str:
    """The record's key evidence in one line (the headline `ntsmc verify` prints), else a few scalar entries."""
    from verification.summary import headline

    try:
        return headline(record)
    except Exception:  # noqa: BLE001 - a record of a check that crashed has no headline
        pass
    evidence = record.get("evidence", {})
    if not isinstance(evidence, dict):
        return _fmt(evidence)
    for key in ("summary", "headline"):
        if key in evidence:
            return str(evidence[key])[:300]
    # tolerances and timings say how a check was run, not what it found
    items = [f"{k} = {_fmt(v)}" for k, v in evidence.items()
             if isinstance(v, (int, float, str)) and k != "seconds" and not k.startswith("tolerance")]
    return "; ".join(items[:4])[:300]


def _metrics_table(metrics: dict[str, dict[str, dict[str, Any]]]) -> str:
    names = list(next(iter(next(iter(metrics.values())).values())))
    head = "<tr><th>controller</th><th>joint</th>" + "".join(f"<th>{n}</th>" for n in names) + "</tr>"
    rows = [
        f"<tr><td>{c}</td><td>{j}</td>" + "".join(f"<td>{_fmt(v)}</td>" for v in vals.values()) + "</tr>"
        for c, joints in metrics.items()
        for j, vals in joints.items()
    ]
    return "<table>" + head + "".join(rows) + "</table>"


def render_html(report: dict[str, Any], figures: dict[str, str]) -> str:
    """The page for a report dict (as written to report.json) and its inline figures."""
    from markupsafe import Markup

    env = Environment(autoescape=select_autoescape(default=True))
    env.filters["fmtn"] = _fmt
    env.globals.update(
        fmt=_fmt,
        one_line=_one_line,
        pretty=lambda d: json.dumps(d, indent=2, default=str),
        metrics_table=lambda m: Markup(_metrics_table(m)),
    )
    return env.from_string(TEMPLATE).render(r=report, figures=figures)
