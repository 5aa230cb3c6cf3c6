"""One run of a campaign: the closed loop of one sample with one controller, its metrics and verdicts."""

from __future__ import annotations

import json
import os
import socket
import time
from typing import Any, Mapping

import numpy as np

from ntsmc.campaign.models import plant_scenario_of
from ntsmc.campaign.spec import JOINTS, SCENARIO_VARS, metrics_window
from ntsmc.errors import Diverged
from ntsmc.metrics import METRIC_NAMES, vectorised_metrics
from ntsmc.plants import ArmParams
from ntsmc.scenarios import Scenario, run

# --------------------------------------------------------------------------- one run


def plant_of(inputs: Mapping[str, Any]) -> ArmParams:
    """The true arm of a row: the drawn m1, m2, l1, l2 with the payload added to m2."""
    return ArmParams(inputs["m1"], inputs["m2"], inputs["l1"], inputs["l2"]).with_payload(inputs["payload"])


def simulate_task(task: Mapping[str, Any]) -> Any:
    """The SimulationResult of one run (FloatingPointError if it diverges)."""

    if task.get("model", "arm") != "arm":
        return run(plant_scenario_of(task), task["law"], task["gains"], engine=task["engine"])
    x = task["inputs"]
    sc = Scenario(
        name="campaign",
        plant=plant_of(x),
        nominal=ArmParams(**task["nominal"]),
        friction=x["friction"],
        disturbance=x["disturbance"],
        friction_scale=x["friction_scale"],
        disturbance_amplitude=x["disturbance_amplitude"],
        disturbance_frequency=x["disturbance_frequency"],
        q0=(x["q0_1"], x["q0_2"]),
        qdot0=(x["qdot0_1"], x["qdot0_2"]),
        T=task["T"],
        Ts=task["Ts"],
        h=task["h"],
    )
    return run(sc, task["law"], task["gains"], engine=task["engine"])


METRIC_COLUMNS = tuple(f"{m}_{j}" for j in JOINTS for m in METRIC_NAMES)
SUMMARY_METRICS = ("max_error", "final_error", "rms_error", "peak_torque")
VERDICTS = ("pass_error", "pass_torque", "pass_rms", "passed")


def run_metrics(res: Any, task: Mapping[str, Any]) -> dict[str, float | None]:
    """Per-joint metrics (ntsmc.metrics) flattened as <metric>_q<j>, and the campaign's own:

    max_error: max |e| over joints and t ≥ error_time; final_error: max |e(T)|;
    rms_error: the worst joint's RMS error; peak_torque: max |τ| over joints.
    Computed by ntsmc.metrics.vectorised_metrics, whose values are joint_metrics' bit for bit.
    """

    m = vectorised_metrics(
        res, window_start=metrics_window(task["T"]), error_time=task["error_time"] - 1e-9 * task["Ts"]
    )
    jm = m.joints
    joints = JOINTS if task.get("model", "arm") == "arm" else tuple(jm)
    out: dict[str, float | None] = {f"{k}_{j}": jm[j][k] for j in joints for k in METRIC_NAMES}
    out["max_error"] = m.max_error_after
    out["final_error"] = m.final_error
    out["rms_error"] = max(jm[j]["rms_error"] for j in joints)
    out["peak_torque"] = max(jm[j]["peak_torque"] for j in joints)
    return out


def verdicts(metrics: Mapping[str, float | None], status: str, criteria: Mapping[str, float]) -> dict[str, int | None]:
    """1/0 per criterion (None where the spec sets none); passed = ran to the end and met every criterion."""
    ok = status == "ok"

    def check(metric: str, limit_key: str) -> int | None:
        if limit_key not in criteria:
            return None
        v = metrics.get(metric)
        return int(ok and v is not None and v <= criteria[limit_key])

    out = {
        "pass_error": check("max_error", "error_tol"),
        "pass_torque": check("peak_torque", "peak_torque"),
        "pass_rms": check("rms_error", "rms_error"),
    }
    out["passed"] = int(ok and all(v != 0 for v in out.values()))
    return out


def execute(task: Mapping[str, Any]) -> dict[str, Any]:
    """Run one task and return its row (inputs, metrics, verdicts, status, runtime). Picklable, top level."""
    return execute_with_result(task)[0]


def execute_with_result(task: Mapping[str, Any]) -> tuple[dict[str, Any], Any]:
    """(row, SimulationResult or None if the run did not finish) of one task."""
    t0, c0 = time.perf_counter(), time.thread_time()  # thread: Dask may run several runs in one process
    status, message = "ok", ""
    metrics: dict[str, float | None] = dict.fromkeys(METRIC_COLUMNS + SUMMARY_METRICS)
    res = None
    try:
        with np.errstate(all="ignore"):  # a diverging run overflows on its way to NaN; it is detected and stored
            res = simulate_task(task)
        metrics = run_metrics(res, task)
    except Diverged as exc:
        status, message, res = "diverged", _diverged_message(task, exc), None
    except FloatingPointError as exc:
        status, message, res = "diverged", str(exc), None
    except ValueError as exc:  # e.g. a gain combination the law refuses
        status, message, res = "error", f"{type(exc).__name__}: {exc}", None
    if task.get("model", "arm") != "arm":
        return _model_row(task, metrics, status, message, t0, c0), res
    row: dict[str, Any] = {
        "spec_hash": task["spec_hash"],
        "sample": task["sample"],
        "controller": task["controller"],
        "law": task["law"],
        **{k: task["inputs"][k] for k in SCENARIO_VARS},
        "gains": json.dumps(task["gains"], sort_keys=True),
        **metrics,
        **verdicts(metrics, status, task["criteria"]),
        "status": status,
        "message": message,
        "runtime_s": time.perf_counter() - t0,
        "cpu_s": time.thread_time() - c0,
        "worker": f"{socket.gethostname()}:{os.getpid()}",
    }
    return row, res


def _diverged_message(task: Mapping[str, Any], exc: Diverged) -> str:
    """The message of a diverged row. A servo or chain row names the time alone, so that both engines write the same
    row (the native loop stops at the first state that is not finite, the oracle says which value it was)."""
    if task.get("model", "arm") == "arm":
        return str(exc)
    return f"the closed loop diverged at t = {exc.t:.6g} s"


def _model_row(
    task: Mapping[str, Any], metrics: Mapping[str, float | None], status: str, message: str, t0: float, c0: float
) -> dict[str, Any]:
    """The row of a servo or chain run: inputs and per-joint metrics as JSON, the campaign's metrics as columns."""
    joint = {k: v for k, v in metrics.items() if k not in SUMMARY_METRICS} if status == "ok" else {}
    return {
        "spec_hash": task["spec_hash"],
        "sample": task["sample"],
        "controller": task["controller"],
        "law": task["law"],
        "model": task["model"],
        "inputs": json.dumps(task["inputs"], sort_keys=True),
        "gains": json.dumps(task["gains"], sort_keys=True),
        "joint_metrics": json.dumps({k: _json_float(v) for k, v in joint.items()}, sort_keys=True),
        **{k: metrics.get(k) for k in SUMMARY_METRICS},
        **verdicts(metrics, status, task["criteria"]),
        "status": status,
        "message": message,
        "runtime_s": time.perf_counter() - t0,
        "cpu_s": time.thread_time() - c0,
        "worker": f"{socket.gethostname()}:{os.getpid()}",
    }


def _json_float(v: Any) -> float | None:
    """A metric for JSON: a float, or None where it was not measured or is not finite."""
    if v is None:
        return None
    f = float(v)
    return f if np.isfinite(f) else None
