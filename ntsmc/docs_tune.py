"""The tuning benchmark in the docs: the regions of docs/tune.md and its figures, from benchmarks/results/tune.json.

Regions: ``tune-compare KEY`` ((a): the certified front against the particle swarm, KEY two_objectives or
three_objectives), ``tune-table1`` ((b): the front against Table 1's gains), ``tune-throughput`` ((c)).
Figures: docs/tune-front.svg (the two-objective comparison in objective space) and docs/tune-rate.svg ((c)).
"""

from __future__ import annotations

import html
import math
from typing import Any, Mapping, Sequence

from ntsmc.fmt import num

TUNE_RECORD = "tune"
FRONT_SVG = "docs/tune-front.svg"
RATE_SVG = "docs/tune-rate.svg"


def _fig(x: object) -> str:
    """A measured figure, three significant digits; a per-joint list whose joints agree as one value."""
    if isinstance(x, list) and x and all(v == x[0] for v in x):
        x = x[0]
    return num(x, plain=True)


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def compare_table(record: Mapping[str, Any], key: str) -> str:
    """(a) for one objective set: each method's points, how many fail, the hypervolume on the robustness set."""
    c = record[key]
    n, p = c["nsga2"], c["pso"]
    rows = [
        [
            "NSGA-II, certificate and robustness set as constraints",
            str(n["evaluations"]),
            str(n["front_points"]),
            "0",
            "0",
            _fig(n["hypervolume"]),
        ],
        [
            "PSO on the nominal scenario, unconstrained (its non-dominated points)",
            str(p["evaluations"]),
            f"{p['certified_and_robust']} of {p['nondominated_on_nominal']}",
            str(p["fail_34"]),
            str(p["fail_robustness_set"]),
            _fig(p["hypervolume_certified_on_robustness_set"]),
        ],
    ]
    header = [
        "method",
        "candidate evaluations",
        "certified, robust points",
        "points failing (34)",
        "certified points failing on the robustness set",
        "hypervolume of the certified points on the robustness set",
    ]
    objs = ", ".join(f"`{o}`" for o in c["objectives"])
    ref = ", ".join(_fig(r) for r in c["reference"])
    return f"Objectives {objs} (worst case over {record['samples']} plants); reference point ({ref}).\n\n" + _table(
        header, rows
    )


def table1_table(record: Mapping[str, Any]) -> str:
    """(b): Table 1's gains on the robustness set against the front."""
    c = record["two_objectives"]
    t = c["table1"]
    names = c["objectives"]
    rows = [
        [
            "Table 1 (" + ", ".join(f"{k} = {_fig(v)}" for k, v in t["gains"].items()) + ")",
            *(_fig(t["objectives"][o]) for o in names),
            _fig(t["margins"]["theorem9-34"]),
        ]
    ]
    for f in c["nsga2"]["front"]:
        rows.append(
            [
                "front: " + ", ".join(f"{k} = {_fig(v)}" for k, v in f["gains"].items()),
                *(_fig(f["objectives"][o]) for o in names),
                _fig(f["margins"]["theorem9-34"]),
            ]
        )
    head = ["gains", *(f"{o} (worst)" for o in names), "(34) margin δmax − δ"]
    dom = t["front_points_dominating"]
    lead = f"{dom} of the {len(c['nsga2']['front'])} front points dominate Table 1 on the robustness set"
    lead += " (no worse in every objective, better in one)." if dom else "."
    return lead + "\n\n" + _table(head, rows)


def throughput_table(record: Mapping[str, Any]) -> str:
    """(c): evaluations and runs per second on each executor."""
    rows = [
        [
            name,
            str(r["evaluations"]),
            str(r["runs"]),
            _fig(r["wall_s"]),
            _fig(r["evaluations_per_s"]),
            _fig(r["runs_per_s"]),
        ]
        for name, r in record["throughput"].items()
    ]
    load = record.get("load_average") or []
    note = f" Load average at the start and the end: {load}." if load else ""
    return (
        _table(["executor", "evaluations", "runs", "wall (s)", "evaluations/s", "runs/s"], rows)
        + f"\nMeasured on a machine shared with other work ({record['cpus']} workers).{note}\n"
    )


# ------------------------------------------------------------------------------------------------ figures
W, H, PAD = 620, 340, 72
LEGEND_ROW = 16  # px per legend line, below the plot
LOG_RATIO = 20.0  # an axis whose values span more than this factor is drawn logarithmic


def _scale(lo: float, hi: float, a: float, b: float) -> Any:
    span = (hi - lo) or 1.0
    return lambda v: a + (v - lo) / span * (b - a)


def front_svg(record: Mapping[str, Any]) -> str:
    """The two-objective comparison: the front, the swarm's points (certified or not) and Table 1."""
    c = record["two_objectives"]
    o1, o2 = c["objectives"][:2]
    groups: list[tuple[str, str, list[tuple[float, float]]]] = [
        (
            "NSGA-II front (certified, robust)",
            "#c0392b",
            [(f["objectives"][o1], f["objectives"][o2]) for f in c["nsga2"]["front"]],
        ),
        (
            "PSO points, certified and robust",
            "#2471a3",
            [
                (p["objectives"][o1], p["objectives"][o2])
                for p in c["pso"]["points"]
                if p["certified"] and p["failed_runs"] == 0
            ],
        ),
        ("PSO points failing the certificate (not run)", "#999999", []),
        ("Table 1", "#000000", [(c["table1"]["objectives"][o1], c["table1"]["objectives"][o2])]),
    ]
    pts = [p for _, _, g in groups for p in g]
    xs, ys = [p[0] for p in pts] or [0.0, 1.0], [p[1] for p in pts] or [0.0, 1.0]
    fx = _scale(min(xs) * 0.95, max(xs) * 1.05, PAD, W - 20)
    if min(ys) > 0 and max(ys) / min(ys) > LOG_RATIO:  # a torque axis over decades: logarithmic
        gy = _scale(math.log10(min(ys) * 0.9), math.log10(max(ys) * 1.1), H - PAD, 20)

        def fy(v: float) -> float:
            return gy(math.log10(v))

        o2_axis = f"{o2} (worst, log scale)"
    else:
        fy = _scale(min(ys) * 0.95, max(ys) * 1.05, H - PAD, 20)
        o2_axis = f"{o2} (worst)"
    total = H + LEGEND_ROW * len(groups) + 10
    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {W} {total}" width="{W}" height="{total}" '
        'font-family="sans-serif" font-size="12" role="img">',
        f"<title>{html.escape(o1)} against {html.escape(o2)} on the robustness set</title>",
        f'<rect x="0" y="0" width="{W}" height="{total}" fill="#fff"/>',
        f'<line x1="{PAD}" y1="{H - PAD}" x2="{W - 20}" y2="{H - PAD}" stroke="#333"/>',
        f'<line x1="{PAD}" y1="{H - PAD}" x2="{PAD}" y2="20" stroke="#333"/>',
    ]
    for v in (min(xs), max(xs)):
        out.append(f'<text x="{fx(v):.1f}" y="{H - PAD + 16}" text-anchor="middle">{_fig(v)}</text>')
    for v in (min(ys), max(ys)):
        out.append(f'<text x="{PAD - 6}" y="{fy(v) + 4:.1f}" text-anchor="end">{_fig(v)}</text>')
    out.append(
        f'<text x="{(W + PAD) / 2:.0f}" y="{H - PAD + 36}" text-anchor="middle">{html.escape(o1)} (worst)</text>'
    )
    mid = (H - PAD) / 2
    out.append(
        f'<text x="16" y="{mid:.0f}" transform="rotate(-90 16 {mid:.0f})" text-anchor="middle">'
        f"{html.escape(o2_axis)}</text>"
    )
    failing = c["pso"]["fail_certificate"]
    for i, (label, colour, g) in enumerate(groups):
        for x, y in sorted(g):
            if label == "Table 1":
                out.append(f'<rect x="{fx(x) - 4:.1f}" y="{fy(y) - 4:.1f}" width="8" height="8" fill="{colour}"/>')
            else:
                out.append(f'<circle cx="{fx(x):.1f}" cy="{fy(y):.1f}" r="4" fill="{colour}" fill-opacity="0.8"/>')
        text = f"{label}: {failing}" if label == groups[2][0] else label
        y0 = H + LEGEND_ROW * i
        out.append(f'<circle cx="{PAD + 6}" cy="{y0 - 4}" r="4" fill="{colour}"/>')
        out.append(f'<text x="{PAD + 16}" y="{y0}">{html.escape(text)}</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


def rate_svg(record: Mapping[str, Any]) -> str:
    """(c) as bars: evaluations per second of each executor."""
    items = list(record["throughput"].items())
    top = max(r["evaluations_per_s"] for _, r in items) or 1.0
    bar_h, gap = 26, 14
    h = 30 + len(items) * (bar_h + gap) + 20
    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {W} {h}" width="{W}" height="{h}" '
        'font-family="sans-serif" font-size="12" role="img">',
        "<title>candidate evaluations per second by executor</title>",
        f'<rect x="0" y="0" width="{W}" height="{h}" fill="#fff"/>',
    ]
    for i, (name, r) in enumerate(items):
        y = 24 + i * (bar_h + gap)
        w = (W - 260) * r["evaluations_per_s"] / top
        out.append(f'<text x="8" y="{y + 17}">{html.escape(name)}</text>')
        out.append(f'<rect x="200" y="{y}" width="{w:.1f}" height="{bar_h}" fill="#2471a3"/>')
        out.append(f'<text x="{206 + w:.1f}" y="{y + 17}">{_fig(r["evaluations_per_s"])}/s</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


def figures(benchmarks: Mapping[str, Mapping[str, Any]]) -> dict[str, str]:
    """The figures by their path in the checkout (none without the record)."""
    rec = benchmarks.get(TUNE_RECORD)
    if rec is None:
        return {}
    return {FRONT_SVG: front_svg(rec), RATE_SVG: rate_svg(rec)}
