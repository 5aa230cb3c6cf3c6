"""How `ntsmc report` is assembled: the parts run, the page's figures drawn, the three files written.

build_report runs the parts of ntsmc.report.parts (those in BESIDE in threads of their own, the others one
after another), draws the figures from their data, writes report.json (the source of truth), junit.xml
(ntsmc.report.junit) and index.html (ntsmc.report.html), and embeds the certificate into each FMU.
"""

from __future__ import annotations

import json
import platform
import threading
import time
import traceback
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any, Callable

from ntsmc import __version__
from ntsmc.atomic import write_text
from ntsmc.gains import delta_max_34
from ntsmc.metrics import REACH_TOL, RMS_WINDOW_START, SETTLE_TOL
from ntsmc.provenance import code_version
from ntsmc.report import figures
from ntsmc.report.benchmarks import headlines
from ntsmc.report.certificate import certify_all
from ntsmc.report.html import render_html
from ntsmc.report.junit import junit_xml
from ntsmc.report.parts import BESIDE, PARTS, Part, PartFn, ReportContext
from ntsmc.reproduce import CONTROLLERS
from ntsmc.scenarios import paper_scenario, run
from ntsmc.theorems import theorem7_bounds, time_bounds
from ntsmc.verification.record import jsonable

PACKAGES = ("numpy", "scipy", "casadi", "control", "fmpy", "matplotlib", "z3-solver", "hypothesis")


def _versions() -> dict[str, str]:
    out = {
        "ntsmc": __version__,
        "git": code_version()["git"] or "not a git checkout",
        "python": platform.python_version(),
        "platform": platform.platform(),
    }
    for pkg in PACKAGES:
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


# ---------------------------------------------------------------- figures


def fmu_starts(fmus: dict[str, Any], model: str = "controller") -> dict[str, float | list[float]]:
    """Numeric start values of the first FMU of `model` in the fmus part ('beta[1]', 'beta[2]' → 'beta': [..])."""
    out: dict[str, Any] = {}
    for f in fmus.values():
        if f.get("model") != model:
            continue
        for v in f.get("variables", []):
            try:
                x = float(v.get("start"))
            except (TypeError, ValueError):
                continue
            base, _, idx = str(v.get("name", "")).partition("[")
            if idx:
                out.setdefault(base, []).append(x)
            else:
                out[base] = x
        break
    return out


def _first(v: Any) -> float:
    return float(v[0]) if isinstance(v, (list, tuple)) else float(v)


NTSMC_LAW = "ntsmc-sign"  # the NTSMC (20) that Theorem 7 is about: sign switching


def _figures(ctx: ReportContext, parts: dict[str, Part]) -> None:
    """The page's figures from the parts' data and the simulation results (each part's figures need that part)."""
    fmus = parts["fmus"].data.get("fmus", {}) if "fmus" in parts else {}
    gains_inputs: dict[str, Any] = {}
    if "gains" in parts:
        first = next(iter(parts["gains"].data.get("fmus", {}).values()), {})
        gains_inputs = dict(first.get("inputs", {}))
    starts = fmu_starts(fmus)
    runs = {law: ctx.results[f"{ctx.engine}:{law}"] for law in CONTROLLERS if f"{ctx.engine}:{law}" in ctx.results}
    if runs:
        bounds: dict[str, list[dict[str, Any]]] = {}
        if "st-ntsmc" in runs and gains_inputs:
            bounds["st-ntsmc"] = time_bounds(runs["st-ntsmc"], gains_inputs)
            if "reproduction" in parts:
                parts["reproduction"].data["time_bounds"] = bounds
        conv_runs = dict(runs)
        eta = gains_inputs.get("eta", starts.get("eta"))
        if eta is not None:
            try:  # NTSMC (20) on the same scenario, for Theorem 7's bound; the C core, bit-identical to the oracle
                conv_runs[NTSMC_LAW] = run(paper_scenario(), NTSMC_LAW, engine="native")
                bounds[NTSMC_LAW] = theorem7_bounds(conv_runs[NTSMC_LAW], eta)
                if "reproduction" in parts:
                    parts["reproduction"].data["time_bounds"] = bounds
            except (ImportError, OSError, ValueError, FileNotFoundError):
                conv_runs.pop(NTSMC_LAW, None)  # no native engine here: the two paper controllers only
        for fig in (figures.tracking(runs), figures.convergence(conv_runs, bounds)):
            ctx.figures[fig.key] = fig
        surfaces: dict[str, dict[str, float]] = {}
        if "beta1" in gains_inputs or "beta1" in starts:
            surfaces["st-ntsmc"] = {"beta1": _first(gains_inputs.get("beta1", starts.get("beta1")))}
        if "beta" in starts and "gamma" in starts:
            surfaces["c-tsmc"] = {"beta": _first(starts["beta"]), "gamma": _first(starts["gamma"])}
        for fig in (figures.phase_portraits(runs, surfaces), figures.torques(runs)):
            ctx.figures[fig.key] = fig
    if gains_inputs.get("k1") is not None and gains_inputs.get("k2") is not None:
        k1, k2 = _first(gains_inputs["k1"]), _first(gains_inputs["k2"])
        d2_lines: list[tuple[float, str]] = []
        d_lines: list[tuple[float, str]] = []
        ver = parts.get("verification")
        rec = (
            next((r for r in ver.data.get("records", []) if r.get("id") == "paper-assumptions"), None) if ver else None
        )
        joints = (rec or {}).get("evidence", {}).get("per_joint", {})
        try:
            steady = max(float(v["sup_|d_dot|_steady"]) for v in joints.values())
            whole = max(float(v["sup_|d_dot|"]) for v in joints.values())
            d2_lines = [(steady, "scenario, sup|ḋ| for t ≥ 2 s"), (whole, "scenario, sup|ḋ|")]
        except (KeyError, TypeError, ValueError):
            pass  # no scenario bounds without the check's evidence: the certified boundaries only
        ctx.figures["gain-region"] = figures.gain_region(k1, k2, delta_max_34(k1, k2), d2_lines, d_lines)
        ctx.figures["delta-max"] = figures.delta_max_curve(k1, k2)
    if "benchmarks" in parts:
        fig = figures.benchmark_bars(headlines(parts["benchmarks"].data))
        if fig is not None:
            ctx.figures[fig.key] = fig
        cases = parts["benchmarks"].data.get("actuator", {}).get("implicit_vs_explicit")
        fig = figures.discretisation(cases) if isinstance(cases, list) else None
        if fig is not None:
            ctx.figures[fig.key] = fig
        limits = parts["benchmarks"].data.get("actuator", {}).get("torque_limit")
        fig = figures.torque_limit(limits) if isinstance(limits, list) else None
        if fig is not None:
            ctx.figures[fig.key] = fig


# ---------------------------------------------------------------- the build


def _run_part(ctx: ReportContext, name: str, title: str, fn: PartFn) -> Part:
    part = Part(name, title)
    t0 = time.perf_counter()
    try:
        part.data = fn(ctx)
    except Exception as exc:  # noqa: BLE001 - a failed part is reported and the report goes on
        part.ok = False
        part.error = f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=8)}"
    part.seconds = time.perf_counter() - t0
    return part


def build_report(
    out_dir: str | Path = "reports",
    engine: str = "native",
    campaign_db: str | Path | None = None,
    tune_result: str | Path | None = None,
    on_part: Callable[[str, str], None] | None = None,
    on_done: Callable[[Part], None] | None = None,
    parts: list[tuple[str, str, PartFn]] | None = None,
) -> list[Part]:
    """Run every part and write report.json, index.html and junit.xml into out_dir.

    The parts named in BESIDE start first, each in a thread (on_part is called as they start, on_done when the
    others are done and they have finished); the others run one after another. The parts keep their listed
    order in the files.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ctx = ReportContext(
        out_dir=out,
        campaign_db=Path(campaign_db) if campaign_db else None,
        engine=engine,
        tune_result=Path(tune_result) if tune_result else None,
    )
    listed = list(parts or PARTS)
    finished: dict[int, Part] = {}
    beside: list[tuple[int, threading.Thread]] = []
    for k, (name, title, fn) in enumerate(listed):
        if name not in BESIDE:
            continue
        if on_part is not None:
            on_part(name, title)

        def work(k: int = k, name: str = name, title: str = title, fn: PartFn = fn) -> None:
            finished[k] = _run_part(ctx, name, title, fn)

        thread = threading.Thread(target=work, name=f"report-{name}", daemon=True)
        thread.start()
        beside.append((k, thread))
    for k, (name, title, fn) in enumerate(listed):
        if name in BESIDE:
            continue
        if on_part is not None:
            on_part(name, title)
        finished[k] = _run_part(ctx, name, title, fn)
        if on_done is not None:
            on_done(finished[k])
    for k, thread in beside:
        thread.join()
        if on_done is not None:
            on_done(finished[k])
    done = [finished[k] for k in range(len(listed))]
    try:
        _figures(ctx, {p.name: p for p in done if p.ok})
    except Exception as exc:  # noqa: BLE001 - a figure that fails is reported and the report goes on
        done.append(
            Part("figures", "Figures", ok=False, error=f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=8)}")
        )
    report = {
        "generated": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "versions": _versions(),
        "tolerances": {"rms_window_start_s": RMS_WINDOW_START, "settle_tol_rad": SETTLE_TOL, "reach_tol": REACH_TOL},
        "parts": {
            p.name: {"title": p.title, "ok": p.ok, "seconds": round(p.seconds, 3), "error": p.error, "data": p.data}
            for p in done
        },
    }
    report = jsonable(report)
    certify = Part("certify", "Certificates written into the FMUs")
    fmus_part = report["parts"].get("fmus", {})
    if fmus_part.get("ok"):
        try:
            certify.data["fmus"] = certify_all(report)
        except Exception as exc:  # noqa: BLE001
            certify.ok = False
            certify.error = f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=8)}"
        done.append(certify)
        report["parts"]["certify"] = {
            "title": certify.title,
            "ok": certify.ok,
            "seconds": 0.0,
            "error": certify.error,
            "data": certify.data,
        }
    write_text(out / "report.json", json.dumps(report, indent=2) + "\n")
    write_text(out / "junit.xml", junit_xml(done))
    write_text(out / "index.html", render_html(report, ctx.figures))
    return done
