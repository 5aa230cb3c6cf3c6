"""`ntsmc report`: the verification report in reports/ (HTML, JSON, JUnit).

The report is built from parts, each run on its own: a part that fails is
recorded with its error and the others still run, so the files always hold
what could be established. `report.json` is the source of truth; `index.html`
(self-contained, figures inline) and `junit.xml` (one test case per check) are
views of it.
"""

from __future__ import annotations

import base64
import io
import json
import platform
import time
import traceback
from dataclasses import dataclass, field
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any, Callable
from xml.sax.saxutils import escape, quoteattr

import numpy as np

from ntsmc import __version__
from ntsmc.metrics import REACH_TOL, RMS_WINDOW_START, SETTLE_TOL, joint_metrics
from ntsmc.reproduce import CONTROLLERS, LABELS
from ntsmc.simulate import SimulationResult

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("numpy", "scipy", "casadi", "control", "fmpy", "matplotlib", "z3-solver", "hypothesis")


@dataclass
class Part:
    """One section of the report: its data, or the error that stopped it."""

    name: str
    title: str
    ok: bool = True
    seconds: float = 0.0
    data: dict[str, Any] = field(default_factory=dict)
    error: str | None = None


@dataclass
class ReportContext:
    """What the parts share while the report is built."""

    out_dir: Path
    figures: dict[str, str] = field(default_factory=dict)  # name -> data URI of a PNG
    results: dict[str, SimulationResult] = field(default_factory=dict)  # "<engine>:st-ntsmc", "fmi3:c-tsmc", …
    campaign_db: Path | None = None
    engine: str = "python"


def _png(fig: Any) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode()


def _versions() -> dict[str, str]:
    out = {"ntsmc": __version__, "python": platform.python_version(), "platform": platform.platform()}
    for pkg in PACKAGES:
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


# ---------------------------------------------------------------- parts


def part_reproduction(ctx: ReportContext) -> dict[str, Any]:
    """Section 4 through the Python-side simulator: `ntsmc reproduce` into <out>/paper/, kept for the overlays."""
    from ntsmc.reproduce import reproduce

    rep = reproduce(ctx.out_dir / "paper", engine=ctx.engine)  # type: ignore[arg-type]
    for law, res in rep.results.items():
        ctx.results[f"{ctx.engine}:{law}"] = res
    return {"scenario": "paper", "engine": ctx.engine, "metrics": rep.metrics, "claims": rep.claims,
            "files": [str(p) for p in rep.files]}  # fmt: skip


def _overlay_figures(ctx: ReportContext) -> None:
    """Figures 2-5 with every available source (Python simulator, FMU co-simulations) overlaid."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    styles = {"python": ("-", 1.6), "native": ("-", 1.6), "fmi2": ("--", 1.0), "fmi3": (":", 1.0)}
    colors = {"st-ntsmc": "tab:red", "c-tsmc": "tab:blue"}
    series = {"tracking": ("q", "q{} (rad)"), "errors": ("e", "e{} (rad)"), "torques": ("tau", "τ{} (N·m)"),
              "surfaces": ("s", "s{}")}  # fmt: skip
    for key, (attr, ylabel) in series.items():
        fig, axes = plt.subplots(2, 1, figsize=(8, 4.8), sharex=True, constrained_layout=True)
        for name, res in ctx.results.items():
            src, law = name.split(":")
            ls, lw = styles.get(src, ("-", 1.0))
            step = max(1, res.t.size // 4000)
            for i, ax in enumerate(axes):
                ax.plot(res.t[::step], getattr(res, attr)[::step, i], ls, lw=lw, color=colors.get(law),
                        label=f"{LABELS.get(law, law)} ({src})")  # fmt: skip
        for i, ax in enumerate(axes):
            ax.set_ylabel(ylabel.format(i + 1))
            ax.grid(True, alpha=0.3)
        axes[0].legend(fontsize=7, ncol=2)
        axes[-1].set_xlabel("t (s)")
        fig.suptitle(f"Paper scenario: {key}")
        ctx.figures[f"reproduction-{key}"] = _png(fig)
        plt.close(fig)


def part_verification(ctx: ReportContext) -> dict[str, Any]:
    """`ntsmc verify`: every check's record."""
    from verification.runner import run

    records = run()
    return {"records": records}


def part_benchmarks(ctx: ReportContext) -> dict[str, Any]:
    """The latest committed benchmark figures (benchmarks/results/*.json)."""
    out = {}
    for path in sorted((ROOT / "benchmarks" / "results").glob("*.json")):
        out[path.stem] = json.loads(path.read_text())
    if not out:
        raise FileNotFoundError("no benchmark results in benchmarks/results/ (run the scripts in benchmarks/)")
    return out


def part_fmus(ctx: ReportContext) -> dict[str, Any]:
    """Build (or find) the FMUs and state their facts: variables, validation, glibc floor, exports, doStep cost."""
    from fmpy.validation import validate_fmu

    from ntsmc.binary import binary_facts, fmi_api
    from ntsmc.build import ensure_built
    from ntsmc.fmu import info, iter_fmus

    ensure_built()
    bench = ROOT / "benchmarks" / "results" / "fmu.json"
    dostep = json.loads(bench.read_text()).get("dostep", {}) if bench.is_file() else {}
    out: dict[str, Any] = {}
    for model, fmi, path in iter_fmus():
        fi = info(path)
        facts = binary_facts(path, fmi, fi.model_identifier)
        out[path.name] = {
            "model": model,
            "fmi_version": fi.fmi_version,
            "model_name": fi.model_name,
            "platforms": [facts.path.split("/")[1]],
            "validation": [str(p) for p in validate_fmu(str(path))],
            "glibc_floor": facts.glibc_floor,
            "exported": list(facts.exported),
            "only_fmi_exported": set(facts.exported) == fmi_api(fmi),
            "capabilities": fi.capabilities,
            "default_experiment": fi.default_experiment,
            "doStep_ns (benchmarks/results/fmu.json)": dostep.get(f"fmi{fmi}") if model == "controller" else None,
            "variables": [
                {"name": v.name, "causality": v.causality, "variability": v.variability, "start": v.start,
                 "unit": v.unit or "", "description": v.description or ""}
                for v in fi.variables
            ],
        }  # fmt: skip
    return {"fmus": out}


def part_cosimulation(ctx: ReportContext) -> dict[str, Any]:
    """Section 4 through the FMUs (FMI 2 and FMI 3, fmpy) against the Python-side results."""
    from ntsmc.fmu import cosimulate

    diffs: dict[str, dict[str, float]] = {}
    metrics: dict[str, Any] = {}
    for fmi in (2, 3):
        for law in CONTROLLERS:
            res = cosimulate(law, fmi=fmi)
            ctx.results[f"fmi{fmi}:{law}"] = res
            metrics[f"fmi{fmi}:{law}"] = joint_metrics(res)
            ref = ctx.results.get(f"{ctx.engine}:{law}")
            if ref is not None:
                diffs[f"{law}, FMI {fmi} vs {ctx.engine}"] = trajectory_difference(res, ref)
    _equivalence_figure(ctx)
    return {"differences": diffs, "metrics": metrics,
            "note": "Controller first, then plant, at each communication step Ts = 1e-4 s: no added delay. "
                    "The C core evaluates every expression in the order of the Python oracle, so the "
                    "trajectories agree bit for bit; the tolerance of the acceptance test is 1e-9 rad."}  # fmt: skip


def _equivalence_figure(ctx: ReportContext) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 3), constrained_layout=True)
    tiny = np.finfo(float).tiny  # exact agreement would vanish from a log axis; tiny marks it
    for name, res in ctx.results.items():
        src, law = name.split(":")
        ref = ctx.results.get(f"{ctx.engine}:{law}")
        if src.startswith("fmi") and ref is not None:
            d = np.abs(res.q - ref.q).max(axis=1)
            ax.semilogy(res.t[::50], np.maximum(d[::50], tiny), label=f"{LABELS.get(law, law)}, {src}")
    ax.axhline(1e-9, color="k", ls="--", lw=0.8, label="1e-9 rad (acceptance)")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("max |Δq| (rad)")
    ax.set_title(f"FMU co-simulation against the {ctx.engine} simulator")
    ax.legend(fontsize=7)
    ctx.figures["equivalence-dq"] = _png(fig)
    plt.close(fig)


def part_gains(ctx: ReportContext) -> dict[str, Any]:
    """The gain conditions evaluated on each controller FMU's default (start) parameters."""
    from ntsmc.config import read_gain_file
    from ntsmc.fmu import iter_fmus
    from ntsmc.gains import evaluate

    out: dict[str, Any] = {}
    for model, fmi, path in iter_fmus():
        if model == "controller":
            out[path.name] = evaluate(read_gain_file(path))
    return {"fmus": out}


def part_campaign(ctx: ReportContext) -> dict[str, Any]:
    """The summary of a campaign database given with --campaign."""
    from ntsmc.campaign import summarize, summary_markdown

    if ctx.campaign_db is None:
        return {"skipped": "no campaign database given (ntsmc report --campaign DB)"}
    summary = summarize(ctx.campaign_db, out_dir=ctx.out_dir / "campaign")
    for i, path in enumerate(summary.get("figures", [])):
        ctx.figures[f"campaign-{i}"] = "data:image/png;base64," + base64.b64encode(Path(path).read_bytes()).decode()
    return {"summary": summary, "markdown": summary_markdown(summary)}


PARTS: list[tuple[str, str, Callable[[ReportContext], dict[str, Any]]]] = [
    ("fmus", "FMUs: build and facts", part_fmus),
    ("reproduction", "Reproduction of Section 4 (Python simulator)", part_reproduction),
    ("cosimulation", "Reproduction of Section 4 through the FMUs (fmpy)", part_cosimulation),
    ("verification", "Verification of the paper's claims", part_verification),
    ("gains", "Gain certificate of the FMUs' default parameters", part_gains),
    ("campaign", "Robustness campaign", part_campaign),
    ("benchmarks", "Benchmarks", part_benchmarks),
]


# ---------------------------------------------------------------- writers


def junit_xml(parts: list[Part]) -> str:
    """One test case per verification check, per gain condition and per report part."""
    cases: list[str] = []
    failures = errors = 0
    for p in parts:
        body = ""
        if not p.ok:
            errors += 1
            body = f"<error message={quoteattr((p.error or '').splitlines()[0][:200])}>{escape(p.error or '')}</error>"
        cases.append(f'<testcase classname="ntsmc.report" name={quoteattr(p.name)} time="{p.seconds:.3f}">{body}</testcase>')
    ver = next((p for p in parts if p.name == "verification" and p.ok), None)
    for rec in (ver.data.get("records", []) if ver else []):
        body = f"<system-out>{escape(json.dumps(rec, default=str)[:4000])}</system-out>"
        if "error" in rec.get("evidence", {}):
            errors += 1
            body = f"<error message={quoteattr(str(rec['evidence']['error'])[:200])}/>" + body
        elif rec["verdict"] == "fails":
            failures += 1
            body = f"<failure message={quoteattr('claim fails: ' + str(rec.get('corrected'))[:300])}/>" + body
        cases.append(f'<testcase classname="ntsmc.verify" name={quoteattr(rec["id"])} '
                     f'time="{rec.get("evidence", {}).get("seconds", 0)}">{body}</testcase>')  # fmt: skip
    gains = next((p for p in parts if p.name == "gains" and p.ok), None)
    for fmu, conds in (gains.data.get("fmus", {}) if gains else {}).items():
        for c in conds.get("conditions", []):
            body = "" if c.get("passed") else f"<failure message={quoteattr(str(c.get('statement', ''))[:300])}/>"
            failures += 0 if c.get("passed") else 1
            cases.append(f'<testcase classname="ntsmc.gains.{escape(fmu)}" name={quoteattr(str(c.get("id")))}>{body}</testcase>')
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<testsuites><testsuite name="ntsmc-report" tests="{len(cases)}" failures="{failures}" errors="{errors}">\n'
        + "\n".join(cases)
        + "\n</testsuite></testsuites>\n"
    )


def build_report(
    out_dir: str | Path = "reports",
    engine: str = "python",
    campaign_db: str | Path | None = None,
    on_part: Callable[[str, str], None] | None = None,
    on_done: Callable[[Part], None] | None = None,
    parts: list[tuple[str, str, Callable[[ReportContext], dict[str, Any]]]] | None = None,
) -> list[Part]:
    """Run every part and write report.json, index.html and junit.xml into out_dir."""
    from ntsmc.report_html import render_html

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ctx = ReportContext(out_dir=out, campaign_db=Path(campaign_db) if campaign_db else None, engine=engine)
    done: list[Part] = []
    for name, title, fn in parts or PARTS:
        if on_part is not None:
            on_part(name, title)
        part = Part(name, title)
        t0 = time.perf_counter()
        try:
            part.data = fn(ctx)
        except Exception as exc:  # noqa: BLE001 - a failed part is reported and the report goes on
            part.ok = False
            part.error = f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=8)}"
        part.seconds = time.perf_counter() - t0
        done.append(part)
        if on_done is not None:
            on_done(part)
    if ctx.results:
        try:
            _overlay_figures(ctx)
        except Exception as exc:  # noqa: BLE001
            done.append(Part("figures", "Figures", ok=False, error=f"{type(exc).__name__}: {exc}"))
    report = {
        "generated": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "versions": _versions(),
        "tolerances": {"rms_window_start_s": RMS_WINDOW_START, "settle_tol_rad": SETTLE_TOL, "reach_tol": REACH_TOL},
        "parts": {p.name: {"title": p.title, "ok": p.ok, "seconds": round(p.seconds, 3), "error": p.error,
                           "data": p.data} for p in done},  # fmt: skip
    }
    from verification.record import jsonable

    report = jsonable(report)
    certify = Part("certify", "Certificates written into the FMUs")
    fmus_part = report["parts"].get("fmus", {})
    if fmus_part.get("ok"):
        from ntsmc.certificate import embed
        from ntsmc.fmu import iter_fmus

        try:
            for _, _, path in iter_fmus():
                embed(path, report)
                certify.data.setdefault("fmus", []).append(path.name)
        except Exception as exc:  # noqa: BLE001
            certify.ok = False
            certify.error = f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=8)}"
        done.append(certify)
        report["parts"]["certify"] = {"title": certify.title, "ok": certify.ok, "seconds": 0.0,
                                      "error": certify.error, "data": certify.data}  # fmt: skip
    (out / "report.json").write_text(json.dumps(report, indent=2) + "\n")
    (out / "junit.xml").write_text(junit_xml(done))
    (out / "index.html").write_text(render_html(report, ctx.figures))
    return done


def trajectory_difference(a: SimulationResult, b: SimulationResult) -> dict[str, float]:
    """max |Δq|, |Δτ| between two results on the same time grid."""
    if a.t.shape != b.t.shape or not np.array_equal(a.t, b.t):
        raise ValueError("results are on different time grids")
    return {"max_abs_dq": float(np.abs(a.q - b.q).max()), "max_abs_dtau": float(np.abs(a.tau - b.tau).max())}
