"""The one ordered list of checks; runs them and collects their records; the CI gate.

``CHECKS`` is the only place a check is listed: its id and the function that returns its
Record. ``run`` runs the checks independently of one another, in a pool of worker processes
(one per usable core, at most one per check), and returns their records in the order of
``CHECKS`` whatever order they finish in. ``failures`` tells the paper's findings (any
verdict) from failures of ntsmc (a check that could not run, a false guarantee, a failed
claim of ntsmc itself); ``ntsmc verify`` exits non-zero exactly when there is one.
"""

from __future__ import annotations

import importlib
import multiprocessing
import os
import time
import traceback
from collections.abc import Callable, Iterable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any

from ntsmc.verification.record import Record

# (id, "module:function"), in the order of the paper's claims; the conformance of ntsmc's C core last but one.
CHECKS: tuple[tuple[str, str], ...] = (
    ("surface-derivative", "ntsmc.verification.surface:surface_derivative"),
    ("closed-loop-ntsmc", "ntsmc.verification.closed_loop:closed_loop_ntsmc"),
    ("closed-loop-stw", "ntsmc.verification.closed_loop:closed_loop_stw"),
    ("lyapunov-stw", "ntsmc.verification.lyapunov:lyapunov_stw"),
    ("gain-condition", "ntsmc.verification.lyapunov:gain_condition"),
    ("theorem4-bound", "ntsmc.verification.theorem4:theorem4_bound"),
    ("theorem7-reaching", "ntsmc.verification.reaching:theorem7_reaching"),
    ("theorem9-reaching", "ntsmc.verification.reaching:theorem9_reaching"),
    ("nonsingularity", "ntsmc.verification.surface:nonsingularity"),
    ("paper-assumptions", "ntsmc.verification.assumptions:paper_assumptions"),
    ("c-conformance", "ntsmc.verification.conformance:c_conformance"),
    ("c-conformance-n", "ntsmc.verification.conformance:c_conformance_n"),
    ("linear-limit", "ntsmc.verification.linear_limit:linear_limit"),
    ("delay-prediction", "ntsmc.verification.delay_prediction:delay_prediction"),
    ("actuator-anti-windup", "ntsmc.verification.actuator:anti_windup"),
    ("implicit-discretisation", "ntsmc.verification.actuator:implicit_discretisation"),
    ("fmu-twins", "ntsmc.verification.fmu_twins:fmu_twins"),
)
CHECK_IDS: tuple[str, ...] = tuple(cid for cid, _ in CHECKS)
_TARGET = dict(CHECKS)


def _known(check_id: str) -> None:
    if check_id not in _TARGET:
        raise ValueError(f"unknown check id {check_id!r}; known: {', '.join(CHECK_IDS)}")


def check_function(check_id: str) -> Callable[[], Record]:
    """The function that runs one check (ValueError for an unknown id; the module's own errors otherwise)."""
    _known(check_id)
    module, _, name = _TARGET[check_id].partition(":")
    fn: Callable[[], Record] = getattr(importlib.import_module(module), name)
    return fn


def _error_record(check_id: str, exc: BaseException, tb: str) -> dict[str, Any]:
    error = f"{type(exc).__name__}: {exc}"
    return Record(
        id=check_id,
        equations=[],
        claim="(the check raised before reaching a verdict)",
        method="",
        verdict="fails",
        evidence={"error": error, "traceback": tb},
        corrected="not established: the check could not run (see evidence.error)",
        headline=f"error: {error}".splitlines()[0],
        reading="(no verdict: the check could not run)",
    ).to_dict()


def run_one(check_id: str) -> dict[str, Any]:
    """Run one check; its record as a dict with the wall time in evidence['seconds'].

    A check that raises (an EvidenceError included: evidence it could not validate) is
    recorded as `fails` with the exception in evidence.error: the claim was not confirmed,
    and ntsmc failed to check it (see failures()).
    """
    _known(check_id)
    t0 = time.perf_counter()
    try:
        fn = check_function(check_id)
        t0 = time.perf_counter()  # the check's own time, without importing its module
        rec = fn()
        if rec.id != check_id:
            raise RuntimeError(f"check {check_id!r} returned the record of {rec.id!r}")
        out = rec.to_dict()
    except Exception as exc:  # noqa: BLE001 - a crashing check is a failed check, reported with its cause
        out = _error_record(check_id, exc, traceback.format_exc(limit=6))
    out["evidence"]["seconds"] = round(time.perf_counter() - t0, 3)
    return out


def usable_cores() -> int:
    """The number of CPUs this process may run on (its affinity mask where the system has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def run(
    ids: Iterable[str] | None = None,
    progress: Callable[[str, dict[str, Any]], None] | None = None,
    jobs: int | None = None,
    in_this_process: bool | None = None,
) -> list[dict[str, Any]]:
    """Run the given checks (all by default); returns their records in the order of CHECKS.

    The checks share no state, so they run in `jobs` worker processes (default: one per usable core, at
    most one per check); with one job they run one after the other in this process, unless
    in_this_process is False (then in one worker process, which leaves this process free for other work).
    Workers are started fresh ("spawn"), so each sees this process's environment (NTSMC_CORE_LIB, for
    instance) but not changes made to modules in memory. `progress(id, record)` is called in this process
    as each check finishes. A worker that dies records its check as one that could not run.
    """
    wanted = list(CHECK_IDS if ids is None else ids)
    for i in wanted:
        _known(i)
    order = [cid for cid in CHECK_IDS if cid in wanted]
    jobs = max(1, min(usable_cores() if jobs is None else int(jobs), len(order)))
    if in_this_process or (in_this_process is None and jobs <= 1) or not order:
        records = []
        for cid in order:
            rec = run_one(cid)
            records.append(rec)
            if progress is not None:
                progress(cid, rec)
        return records
    done: dict[str, dict[str, Any]] = {}
    with ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        pending: dict[Future[dict[str, Any]], tuple[str, float]] = {
            pool.submit(run_one, cid): (cid, time.perf_counter()) for cid in order
        }
        try:
            while pending:
                finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in finished:
                    cid, t0 = pending.pop(fut)
                    try:
                        rec = fut.result()
                    except Exception as exc:  # noqa: BLE001 - the worker died (killed, out of memory): no verdict
                        rec = _error_record(cid, exc, "".join(traceback.format_exception(exc, limit=6)))
                        rec["evidence"]["seconds"] = round(time.perf_counter() - t0, 3)
                    done[cid] = rec
                    if progress is not None:
                        progress(cid, rec)
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)
            raise
    return [done[cid] for cid in order]


def failures(records: Iterable[dict[str, Any]]) -> list[str]:
    """Failures of ntsmc among the records, one line each ([] when ntsmc's guarantees all hold).

    A check that could not run (evidence.error), a false guarantee, and a verdict other than
    `holds` on a claim of ntsmc itself (subject `ntsmc`) are failures; a verdict on a claim of
    the paper is a finding, not a failure.
    """
    out = []
    for r in records:
        ev = r.get("evidence", {})
        if "error" in ev:
            out.append(f"{r['id']}: could not run: {str(ev['error']).splitlines()[0]}")
            continue
        if r.get("subject") == "ntsmc" and r.get("verdict") != "holds":
            out.append(f"{r['id']}: ntsmc's claim {r.get('verdict')}")
        for name, ok in r.get("guarantees", {}).items():
            if not ok:
                out.append(f"{r['id']}: guarantee {name} failed")
    return out


def exit_code(records: Iterable[dict[str, Any]]) -> int:
    """1 when ntsmc failed (see failures), 0 otherwise: the exit code of `ntsmc verify`."""
    return 1 if failures(records) else 0
