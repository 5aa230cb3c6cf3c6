"""Pass rates, worst cases (each re-runnable as one command), plots, and reruns of stored runs."""

from __future__ import annotations

import json
import math
import shlex
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ntsmc.atomic import atomic_path, write_text
from ntsmc.campaign.models import model_vars, plant_scenario_of
from ntsmc.campaign.runs import SUMMARY_METRICS, execute_with_result
from ntsmc.campaign.spec import SCENARIO_VARS, SPEC_ARM_KEYS, Campaign, Criteria
from ntsmc.campaign.store import Store, flatten_model_row
from ntsmc.fmt import num
from ntsmc.plants import ArmParams
from ntsmc.provenance import finite_or_text
from ntsmc.registry import get_model

# --------------------------------------------------------------------------- summary


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v)) if isinstance(v, float) else str(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, str):
        return json.dumps(v)
    raise TypeError(f"cannot write {v!r} as TOML")


def _toml(tables: Mapping[str, Mapping[str, Any]]) -> str:
    lines = []
    for name, table in tables.items():
        lines.append(f"[{name}]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in table.items()]
        lines.append("")
    return "\n".join(lines)


def _vars(model: str = "arm") -> Mapping[str, Any]:
    """The drawn variables (name -> (domain, default)) of a campaign over `model`."""
    if model == "arm":
        return SCENARIO_VARS

    return model_vars(model)


def _inputs(row: Mapping[str, Any], model: str = "arm") -> dict[str, Any]:
    vs = _vars(model)
    return {k: (bool(row[k]) if vs[k][0].kind == "bool" else row[k]) for k in vs}


def _model_config(campaign: Campaign, row: Mapping[str, Any]) -> dict[str, Any]:
    """simulate_config of a servo or chain row: `ntsmc simulate --model <model> --config` reruns it."""

    x = _inputs(row, campaign.model)
    sc = plant_scenario_of(
        {
            "model": campaign.model,
            "inputs": x,
            "nominal": campaign.model_nominal,
            "T": campaign.T,
            "Ts": campaign.Ts,
            "h": campaign.h,
        }
    )
    scen: dict[str, Any] = {
        "T": campaign.T,
        "Ts": campaign.Ts,
        "q0": list(sc.q0),
        "qdot0": list(sc.qdot0),
        "friction": x["friction"],
    }
    if campaign.h is not None:
        scen["h"] = campaign.h

    def params(p: Any) -> dict[str, Any]:
        return {
            k: (list(getattr(p, k)) if isinstance(getattr(p, k), tuple) else getattr(p, k))
            for k in get_model(campaign.model).params
        }

    return {
        "gains": json.loads(row["gains"]),
        "scenario": scen,
        "scenario.plant": params(sc.plant),
        "scenario.nominal": params(sc.nominal),
    }


def simulate_config(campaign: Campaign, row: Mapping[str, Any]) -> dict[str, Any]:
    """The `ntsmc simulate --config` tables of a row: they reproduce the run exactly.

    The tables give `ntsmc simulate --scenario paper` the row's true arm (drawn m1, m2, l1, l2 and g of the
    nominal arm, the payload on m2), its nominal arm and its (49) switched and scaled: the same run.
    """
    if campaign.model != "arm":
        return _model_config(campaign, row)
    x = _inputs(row)
    scen = {
        "T": campaign.T,
        "Ts": campaign.Ts,
        "q0": [x["q0_1"], x["q0_2"]],
        "qdot0": [x["qdot0_1"], x["qdot0_2"]],
        "payload": x["payload"],
        "friction": x["friction"],
        "disturbance": x["disturbance"],
        "friction_scale": x["friction_scale"],
        "disturbance_amplitude": x["disturbance_amplitude"],
        "disturbance_frequency": x["disturbance_frequency"],
    }
    if campaign.h is not None:
        scen["h"] = campaign.h
    # plant_of: ArmParams(m1, m2, l1, l2) with the default g, then the payload
    plant = {k: x[k] for k in SPEC_ARM_KEYS} | {"g": ArmParams().g}
    nominal = {k: getattr(campaign.nominal, k) for k in (*SPEC_ARM_KEYS, "g")}
    cfg = {"gains": json.loads(row["gains"]), "scenario": scen, "scenario.plant": plant, "scenario.nominal": nominal}
    return cfg


def _coverage(rows: list[dict[str, Any]], camp: Campaign) -> dict[str, int]:
    """Which samples the stored rows cover: how many have every controller, and the first sample that does not.

    The spec hash does not include the sample count (so that raising it extends a campaign); this says
    exactly which part of the stored spec the summary describes.
    """
    per: dict[int, int] = {}
    for r in rows:
        per[r["sample"]] = per.get(r["sample"], 0) + 1
    full = {s for s, n in per.items() if n >= len(camp.controllers)}
    first_missing = next((s for s in range(camp.samples) if s not in full), camp.samples)
    return {"complete": len(full), "of": camp.samples, "complete_through": first_missing - 1}


def _severity(row: Mapping[str, Any], crit: Criteria) -> float:
    """How far a run is beyond its limits: the largest metric/limit ratio (inf if it did not finish)."""
    if row["status"] != "ok":
        return math.inf
    ratios = []
    for metric, limit in (
        ("max_error", crit.error_tol),
        ("peak_torque", crit.peak_torque),
        ("rms_error", crit.rms_error),
    ):
        if limit is not None and row[metric] is not None:
            ratios.append(row[metric] / limit)
    if not ratios:  # no criteria: rank by tracking error
        return float(row["max_error"] or 0.0)
    return max(ratios)


def _finite_or_none(v: float) -> float | None:
    """JSON has no infinity: a run that did not finish has no severity number."""
    return v if math.isfinite(v) else None


def slug(s: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "-" for ch in s).strip("-") or "controller"


def _quantiles(vals: list[float]) -> dict[str, float | None]:
    if not vals:
        return {"median": None, "p95": None, "max": None}
    a = np.asarray(vals, dtype=float)
    return {"median": float(np.median(a)), "p95": float(np.quantile(a, 0.95)), "max": float(a.max())}


def summarize(
    db: str | Path, out_dir: str | Path | None = None, spec_hash: str | None = None, worst: int = 3, plots: bool = True
) -> dict[str, Any]:
    """Pass rates, metric quantiles and worst cases of one campaign in `db` (default: the last one run).

    With out_dir: writes summary.json, summary.md, a re-run config per worst
    case (worst/<controller>_s<sample>.toml) and PNG plots; their paths are in
    the result under 'files' and 'figures'. Every worst case carries
    `rerun_command` (exact: `ntsmc campaign rerun`) and, where the run is
    expressible there, `simulate_command` (`ntsmc simulate --config`).
    """
    if not Path(db).is_file():
        raise ValueError(f"db must be an existing campaign database, got {str(db)!r}")
    with Store(db, create=False) as store:
        camp = store.campaign(spec_hash)
        h = camp.spec_hash
        rows = store.rows(h)
        sessions = store.conn.execute("SELECT COUNT(*) FROM sessions WHERE spec_hash = ?", (h,)).fetchone()[0]
    # the directories are made by the first file written into them (ntsmc.atomic), and removed again if it fails
    out = Path(out_dir) if out_dir is not None else None
    crit = camp.criteria
    varying = [k for k, d in camp.scenario.items() if d.varies]
    summary: dict[str, Any] = {
        "name": camp.name,
        "description": camp.description,
        "spec_hash": h,
        "db": str(db),
        "engine": camp.engine,
        **({"model": camp.model} if camp.model != "arm" else {}),
        "T": camp.T,
        "Ts": camp.Ts,
        "seed": camp.seed,
        "samples": camp.samples,
        "runs_expected": camp.n_runs,
        "runs_stored": len(rows),
        "sessions": sessions,
        "samples_covered": _coverage(rows, camp),
        "criteria": {k: v for k, v in vars(crit).items() if v is not None},
        "varying_inputs": varying,
        "controllers": {},
        "worst": {},
        "files": [],
        "figures": [],
    }
    for c in camp.controllers:
        rs = [r for r in rows if r["controller"] == c.label]
        ok = [r for r in rs if r["status"] == "ok"]
        n = len(rs)
        entry: dict[str, Any] = {
            "law": c.law,
            "runs": n,
            "passed": sum(r["passed"] for r in rs),
            "pass_rate": (sum(r["passed"] for r in rs) / n) if n else None,
            "diverged": sum(r["status"] == "diverged" for r in rs),
            "errors": sum(r["status"] == "error" for r in rs),
            "criteria_pass_rates": {
                v: (sum(r[v] for r in rs) / n if n else None)
                for v in ("pass_error", "pass_torque", "pass_rms")
                if rs and rs[0][v] is not None
            },
            "metrics": {m: _quantiles([r[m] for r in ok if r[m] is not None]) for m in SUMMARY_METRICS},
            "median_runtime_s": float(np.median([r["runtime_s"] for r in rs])) if rs else None,
        }
        summary["controllers"][c.label] = entry
        ranked = sorted(rs, key=lambda r: (-_severity(r, crit), r["sample"]))[:worst]
        cases = []
        for r in ranked:
            cfg = simulate_config(camp, r)
            case: dict[str, Any] = {
                "sample": r["sample"],
                "controller": c.label,
                "law": c.law,
                "passed": bool(r["passed"]),
                "status": r["status"],
                "severity": _finite_or_none(_severity(r, crit)),
                "inputs": _inputs(r, camp.model),
                "gains": cfg["gains"],
                "metrics": {m: r[m] for m in SUMMARY_METRICS},
                "rerun_command": f"ntsmc campaign rerun {db} --spec-hash {h} --sample {r['sample']} "
                f"--controller {_shell_quote(c.label)}",
                "simulate_command": None,
            }
            if out is not None:
                path = out / "worst" / f"{slug(c.label)}_s{r['sample']}.toml"
                header = f"# campaign {camp.name} ({h}), sample {r['sample']}, controller {c.label}\n"
                write_text(path, header + _toml(cfg))
                engine = " --engine python" if camp.engine == "python" else ""
                where = "--scenario paper" if camp.model == "arm" else f"--model {camp.model}"
                case["config"] = str(path)
                case["simulate_command"] = (
                    f"ntsmc simulate --law {c.law} {where} --config {path}{engine} --out {path.with_suffix('.csv')}"
                )
                summary["files"].append(str(path))
            cases.append(case)
        summary["worst"][c.label] = cases
    if out is not None:
        if plots and rows:
            summary["figures"] = _plots(camp, rows, varying, out)
        jpath, mpath = out / "summary.json", out / "summary.md"
        summary["files"] += [str(jpath), str(mpath)]
        # a worst case's gains may hold tau_max = inf (no limit): 'inf', as the provenance records write it
        strict = finite_or_text(summary)
        write_text(jpath, json.dumps(strict, indent=2, allow_nan=False, default=_json_default) + "\n")
        write_text(mpath, summary_markdown(summary))
    return summary


def _json_default(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)
    if isinstance(v, Path):
        return str(v)
    raise TypeError(repr(v))


def _shell_quote(s: str) -> str:

    return shlex.quote(s)


def _fmt(v: Any) -> str:
    return num(v, digits=4, plain=True)


def summary_markdown(s: Mapping[str, Any]) -> str:
    """The summary as a Markdown section (for reports)."""
    lines = [f"## Campaign {s['name']} (spec {s['spec_hash']})", ""]
    if s["description"]:
        lines += [s["description"], ""]
    crit = ", ".join(f"{k} = {v:g}" for k, v in s["criteria"].items()) or "none (a run passes when it finishes)"
    cov = s["samples_covered"]
    lines += [
        f"{s['runs_stored']} of {s['runs_expected']} runs stored ({s['samples']} samples, seed {s['seed']}; "
        f"samples 0..{cov['complete_through']} complete, {cov['complete']} of {cov['of']} in all; "
        f"engine {s['engine']}, T = {s['T']:g} s, Ts = {s['Ts']:g} s). Criteria: {crit}. "
        f"Varying inputs: {', '.join(s['varying_inputs']) or 'none'}.",
        "",
    ]
    lines += [
        "| controller | runs | pass rate | diverged | max_error median / p95 / max (rad) | peak_torque p95 (N·m) |",
        "|---|---|---|---|---|---|",
    ]
    for label, c in s["controllers"].items():
        me, pt = c["metrics"]["max_error"], c["metrics"]["peak_torque"]
        rate = "—" if c["pass_rate"] is None else f"{100 * c['pass_rate']:.1f} %"
        lines.append(
            f"| {label} | {c['runs']} | {rate} | {c['diverged']} | {_fmt(me['median'])} / {_fmt(me['p95'])} / "
            f"{_fmt(me['max'])} | {_fmt(pt['p95'])} |"
        )
    lines.append("")
    for label, cases in s["worst"].items():
        lines += [f"### Worst cases: {label}", ""]
        for c in cases:
            varying = {k: c["inputs"][k] for k in s["varying_inputs"]}
            lines.append(
                f"- sample {c['sample']} ({c['status']}, {'pass' if c['passed'] else 'fail'}, severity "
                f"{_fmt(c['severity'])}): max_error {_fmt(c['metrics']['max_error'])} rad, peak_torque "
                f"{_fmt(c['metrics']['peak_torque'])} N·m; inputs "
                f"{', '.join(f'{k} = {_fmt(v)}' for k, v in varying.items()) or '(fixed)'}"
            )
            lines.append(f"  - re-run: `{c['rerun_command']}`")
            if c["simulate_command"]:
                lines.append(f"  - or: `{c['simulate_command']}`")
        lines.append("")
    if s["figures"]:
        lines += [f"![{Path(f).stem}]({Path(f).name})" for f in s["figures"]] + [""]
    return "\n".join(lines)


def _save_png(fig: Any, path: Path) -> str:
    """Write a matplotlib figure as PNG atomically, close it, and return its path."""
    import matplotlib.pyplot as plt  # deferred: matplotlib is slow to import

    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)
    return str(path)


def _plots(camp: Campaign, rows: list[dict[str, Any]], varying: list[str], out: Path) -> list[str]:
    import matplotlib  # deferred: matplotlib is slow to import

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # deferred: matplotlib is slow to import

    labels = [c.label for c in camp.controllers]
    figs = []
    # distributions of the campaign metrics, one histogram per metric, controllers overlaid
    metrics = [m for m in ("max_error", "rms_error", "peak_torque") if any(r[m] is not None for r in rows)]
    fig, axes = plt.subplots(1, len(metrics), figsize=(4.2 * len(metrics), 3.4), squeeze=False)
    for ax, m in zip(axes[0], metrics):
        allv = np.array([r[m] for r in rows if r[m] is not None and r[m] > 0], dtype=float)
        log = allv.size > 0 and allv.max() / max(allv.min(), 1e-300) > 100
        bins = np.geomspace(allv.min(), allv.max() * 1.0001, 30) if log and allv.size else 30
        for lab in labels:
            v = [r[m] for r in rows if r["controller"] == lab and r[m] is not None and (r[m] > 0 or not log)]
            if v:
                ax.hist(v, bins=bins, histtype="step", linewidth=1.5, label=lab)
        if log:
            ax.set_xscale("log")
        limit = {
            "max_error": camp.criteria.error_tol,
            "rms_error": camp.criteria.rms_error,
            "peak_torque": camp.criteria.peak_torque,
        }[m]
        if limit is not None:
            ax.axvline(limit, color="k", linestyle="--", linewidth=1, label="limit")
        ax.set_xlabel(
            {
                "max_error": f"max |e| for t ≥ {camp.error_time:g} s (rad)",
                "rms_error": "RMS error, worst joint (rad)",
                "peak_torque": "peak |τ| (N·m)",
            }[m]
        )
        ax.set_ylabel("runs")
    axes[0][0].legend(fontsize=8)
    fig.suptitle(f"{camp.name}: distributions over {len(rows)} runs")
    fig.tight_layout()
    figs.append(_save_png(fig, out / "distributions.png"))
    # severity against each varying input, failures marked
    if varying:
        ncol = min(3, len(varying))
        nrow = math.ceil(len(varying) / ncol)
        fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.2 * nrow), squeeze=False)
        for ax, k in zip(axes.flat, varying):
            boolean = _vars(camp.model)[k][0].kind == "bool"
            for n, lab in enumerate(labels):
                rs = [r for r in rows if r["controller"] == lab]
                # booleans: the controllers side by side around 0 and 1 instead of on top of each other
                shift = 0.08 * (n - (len(labels) - 1) / 2) if boolean else 0.0
                x = np.array([float(r[k]) + shift for r in rs])
                y = np.array([_severity(r, camp.criteria) for r in rs])
                y = np.where(np.isfinite(y), y, np.nan)
                passed = np.array([bool(r["passed"]) for r in rs])
                ax.scatter(x[passed], y[passed], s=8, color=f"C{n}", label=lab)
                ax.scatter(x[~passed], y[~passed], s=14, marker="x", color=f"C{n}")
            if boolean:
                ax.set_xticks([0, 1], ["false", "true"])
            if any(getattr(camp.criteria, c) is not None for c in ("error_tol", "peak_torque", "rms_error")):
                ax.axhline(1.0, color="k", linestyle="--", linewidth=1)
                ax.set_ylabel("severity (metric / limit)")
            else:
                ax.set_ylabel("max |e| (rad)")
            ax.set_yscale("log")
            ax.set_xlabel(k)
        for ax in list(axes.flat)[len(varying) :]:
            ax.set_visible(False)
        axes[0][0].legend(fontsize=8)
        fig.suptitle(f"{camp.name}: severity vs inputs (x = failed)")
        fig.tight_layout()
        figs.append(_save_png(fig, out / "inputs.png"))
    return figs


def rerun(
    db: str | Path, sample: int, controller: str, spec_hash: str | None = None
) -> tuple[dict[str, Any], Any, dict[str, Any] | None]:
    """Run one stored (sample, controller) of `db` again from its stored spec.

    Returns (the new row, its SimulationResult or None if it did not finish,
    the stored row or None).
    """
    with Store(db, create=False) as store:
        camp = store.campaign(spec_hash)
        stored = [r for r in store.rows(camp.spec_hash) if r["sample"] == sample and r["controller"] == controller]
    if not 0 <= sample < camp.samples:
        raise ValueError(
            f"sample must be in 0..{camp.samples - 1} (the campaign {camp.spec_hash} has {camp.samples} "
            f"samples); got {sample}"
        )
    labels = [c.label for c in camp.controllers]
    if controller not in labels:
        raise ValueError(f"controller must be one of {', '.join(labels)}; got {controller!r}")
    row, res = execute_with_result(camp.task(sample, controller))
    if "joint_metrics" in row:  # a servo or chain row: in the stored rows' columns, to compare them
        row = flatten_model_row(row)
    return row, res, (stored[0] if stored else None)
