"""The headline figures of the committed benchmark records (benchmarks/results/*.json) against their targets.

Records are read defensively: a missing or renamed field drops its row, never the
section; a record carrying its own `headline` list (rows of what/measured/target)
is used as it is.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

from ntsmc.report.fmt import num


def _get(d: Any, *path: str) -> Any:
    for p in path:
        if not isinstance(d, Mapping) or p not in d:
            return None
        d = d[p]
    return d


def _row(
    what: str, script: str, measured: float | None, unit: str, target: float | None, kind: str = "max", detail: str = ""
) -> dict[str, Any] | None:
    """kind 'max': measured ≤ target meets it; 'min': measured ≥ target does."""
    if not isinstance(measured, (int, float)) or not math.isfinite(measured):
        return None
    meets = None
    ratio = None
    if isinstance(target, (int, float)) and target > 0 and measured > 0:
        meets = measured <= target if kind == "max" else measured >= target
        ratio = measured / target if kind == "max" else target / measured
    return {
        "what": what,
        "script": script,
        "measured": float(measured),
        "unit": unit,
        "measured_text": num(float(measured), unit) + (f" ({detail})" if detail else ""),
        "target": target,
        "target_text": "—" if target is None else ("≤ " if kind == "max" else "≥ ") + num(target, unit),
        "meets": meets,
        "ratio": ratio,
    }


def headlines(results: Mapping[str, Any]) -> list[dict[str, Any]]:
    """One row per headline figure: what, script, measured (text), target (text), meets, ratio (measured/limit)."""
    rows: list[dict[str, Any] | None] = []
    for name, rec in results.items():
        own = rec.get("headline") if isinstance(rec, Mapping) else None
        if isinstance(own, list):
            for h in own:
                if isinstance(h, Mapping):
                    rows.append(
                        _row(
                            str(h.get("what", name)),
                            f"bench_{name}.py",
                            h.get("measured"),
                            str(h.get("unit", "")),
                            h.get("target"),
                            str(h.get("kind", "max")),
                        )
                    )
            continue
        if name == "reproduce":
            rows.append(
                _row(
                    "ntsmc reproduce, two 10 s runs",
                    "bench_reproduce.py",
                    _get(rec, "reproduce_command_s"),
                    "s",
                    _get(rec, "target_s"),
                )
            )
        elif name == "verify":
            rows.append(
                _row(
                    "ntsmc verify, all checks",
                    "bench_verify.py",
                    _get(rec, "wall_s_median"),
                    "s",
                    _get(rec, "target_s"),
                )
            )
        elif name == "campaign":
            rpm = _get(rec, "runs_per_minute")
            best = max(rpm.items(), key=lambda kv: kv[1]) if isinstance(rpm, Mapping) and rpm else None
            if best is not None:
                rows.append(
                    _row(
                        "campaign throughput",
                        "bench_campaign.py",
                        best[1],
                        "runs/min",
                        _get(rec, "target_runs_per_minute_on_2_cores"),
                        "min",
                        best[0],
                    )
                )
        elif name == "fmu":
            targets = _get(rec, "targets") or {}
            for fmi in ("fmi2", "fmi3"):
                dostep = _get(rec, "dostep", fmi)
                if isinstance(dostep, Mapping) and dostep:
                    worst = max(dostep.items(), key=lambda kv: _get(kv[1], "doStep_ns") or 0.0)
                    rows.append(
                        _row(
                            f"controller doStep, {fmi.upper()[:3]} {fmi[3:]}",
                            "bench_fmu.py",
                            _get(worst[1], "doStep_ns"),
                            "ns",
                            targets.get("doStep_ns"),
                            "max",
                            f"slowest law, {worst[0]}",
                        )
                    )
            for key, what, tkey in (
                ("fmpy", "10 s loop of two FMUs through fmpy", "fmpy_loop_s"),
                ("container", "10 s loop in fmpy's container FMU", "container_s"),
            ):
                for fmi in ("fmi2", "fmi3"):
                    rows.append(
                        _row(
                            f"{what}, FMI {fmi[3:]}",
                            "bench_fmu.py",
                            _get(rec, key, fmi, "loop_s"),
                            "s",
                            targets.get(tkey),
                        )
                    )
        elif name == "native":
            per = [r for r in (_get(rec, "rows") or []) if isinstance(r, Mapping) and "median_s" in r]
            if per:
                worst = max(per, key=lambda r: r["median_s"])
                rows.append(
                    _row(
                        "native closed loop, 10 s",
                        "bench_native.py",
                        worst["median_s"],
                        "s",
                        None,
                        "max",
                        f"slowest law, {worst.get('law')}",
                    )
                )
    return [r for r in rows if r is not None]
