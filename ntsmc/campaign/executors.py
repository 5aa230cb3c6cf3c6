"""Where the runs of a campaign execute: in-process, a local process pool or a Dask cluster."""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass
from itertools import islice
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping

from ntsmc.campaign.runs import execute
from ntsmc.campaign.spec import Campaign
from ntsmc.campaign.store import Store

# --------------------------------------------------------------------------- engine


@dataclass
class CampaignRun:
    """What one call of run_campaign did."""

    spec_hash: str
    db: Path
    session: int
    total: int  # runs of the campaign
    skipped: int  # already stored when it started
    completed: int  # stored by this call
    executor: str
    workers: int
    wall_s: float


def default_workers() -> int:
    """All cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def _iter_serial(tasks: Iterator[dict[str, Any]]) -> Iterator[dict[str, Any]]:
    for t in tasks:
        yield execute(t)


# glibc mallopt parameters (malloc.h)
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
_KEEP_BYTES = 32 * 2**20  # above one run's 12 MB of result arrays (100,001 rows x 15 doubles); glibc's mmap maximum


def keep_run_memory() -> bool:
    """Let this process reuse the memory of one run's result arrays for the next (glibc only).

    By default glibc hands each 1.6 MB array back to the kernel when it is
    freed, so every 10 s run page-faults its 12 MB in afresh: about 10 ms of
    system time in a 65 ms run (benchmarks/bench_campaign.py). Serving them
    from the heap instead costs at most _KEEP_BYTES of resident memory.
    Called in the campaign's own worker processes and by the CLI; returns
    whether the setting took effect.
    """
    if not sys.platform.startswith("linux"):
        return False
    import ctypes

    try:
        libc = ctypes.CDLL("libc.so.6")
        return bool(libc.mallopt(_M_MMAP_THRESHOLD, _KEEP_BYTES)) and bool(libc.mallopt(_M_TRIM_THRESHOLD, 4 * _KEEP_BYTES))
    except (OSError, AttributeError):  # not glibc
        return False


_PR_SET_PDEATHSIG = 1  # linux/prctl.h


def _die_with_parent() -> None:
    """Linux: end this worker when the campaign process dies, even by SIGKILL (it would idle forever)."""
    if sys.platform.startswith("linux"):
        import ctypes
        import signal

        try:
            ctypes.CDLL("libc.so.6").prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM))
        except (OSError, AttributeError):
            pass


def load_core() -> None:
    """Load (and if needed build) the C core now, not inside the first run (e.g. client.run(load_core) on Dask)."""
    from ntsmc import native

    native._lib()


def _worker_init() -> None:
    """Initializer of the local pool's processes (the campaign's own: Dask workers are left as they are)."""
    _die_with_parent()
    keep_run_memory()
    load_core()


def _iter_pool(tasks: Iterator[dict[str, Any]], workers: int) -> Iterator[dict[str, Any]]:
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    # fork (Linux): workers start in milliseconds with everything imported, and need no importable
    # __main__ (scripts on stdin, notebooks). The executor forks all of them before it starts its own
    # thread; the CLI draws its progress bar without a thread. Elsewhere: spawn, the platform default.
    method = "fork" if sys.platform.startswith("linux") else "spawn"
    ctx = mp.get_context(method)
    window = 4 * workers  # bounded: a campaign of a million runs is never all in memory
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init) as ex:
        inflight = {ex.submit(execute, t) for t in islice(tasks, window)}
        try:
            while inflight:
                done, inflight = wait(inflight, return_when=FIRST_COMPLETED)
                for fut in done:
                    yield fut.result()
                    for t in islice(tasks, 1):
                        inflight.add(ex.submit(execute, t))
        finally:
            for fut in inflight:
                fut.cancel()


def _iter_dask(tasks: Iterator[dict[str, Any]], client: Any) -> Iterator[dict[str, Any]]:
    from distributed import as_completed

    threads = max(1, sum(client.nthreads().values()))
    window = 4 * threads
    pending = as_completed()
    n = 0
    for t in islice(tasks, window):
        pending.add(client.submit(execute, t, key=f"ntsmc-{t['spec_hash']}-{t['sample']}-{t['controller']}", pure=False))
        n += 1
    for fut in pending:
        row = fut.result()
        fut.release()
        yield row
        for t in islice(tasks, 1):
            pending.add(client.submit(execute, t, key=f"ntsmc-{t['spec_hash']}-{t['sample']}-{t['controller']}", pure=False))


def run_campaign(
    campaign: Campaign,
    db: str | Path,
    workers: int | None = None,
    scheduler: str | None = None,
    client: Any = None,
    progress: Callable[[int, int, Mapping[str, Any] | None], None] | None = None,
    limit: int | None = None,
) -> CampaignRun:
    """Run every run of `campaign` not yet stored in `db`, storing each row as it finishes.

    workers: local processes (default: all cores; 1 runs in this process).
    scheduler: address of a Dask distributed scheduler (e.g. "tcp://host:8786"),
    or client: a dask.distributed Client to use; then `workers` is ignored.
    progress(done, total, row): called once before the first run (row None) and
    after each stored row; `done` counts stored rows of the campaign.
    limit: stop after storing this many rows (None: all).
    """
    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    if limit is not None and not (isinstance(limit, int) and limit >= 0):
        raise ValueError(f"limit must be an integer >= 0, got {limit!r}")
    t0 = time.perf_counter()
    h = campaign.spec_hash
    own_client = None
    with Store(db) as store:
        store.register(campaign)
        done = store.done(h)
        done_here = {k for k in done if k[0] < campaign.samples and k[1] in {c.label for c in campaign.controllers}}
        total = campaign.n_runs
        pending = total - len(done_here)
        tasks = campaign.tasks(skip=done_here)
        if limit is not None:
            tasks = islice(tasks, limit)
        if client is None and scheduler is not None:
            from distributed import Client

            client = own_client = Client(scheduler)
        if client is not None:
            executor, n_workers = f"dask {client.scheduler.address}", max(1, sum(client.nthreads().values()))
            rows = _iter_dask(tasks, client)
        else:
            n_workers = workers or default_workers()
            n_workers = max(1, min(n_workers, pending or 1))
            executor = "serial" if n_workers == 1 else "process-pool"
            rows = _iter_serial(tasks) if n_workers == 1 else _iter_pool(tasks, n_workers)
        session = store.start_session(h, executor, n_workers, pending)
        completed = 0
        if progress is not None:
            progress(len(done_here), total, None)
        try:
            for row in rows:
                store.add(row, session)
                completed += 1
                if progress is not None:
                    progress(len(done_here) + completed, total, row)
        finally:
            close = getattr(rows, "close", None)
            if close is not None:
                close()
            store.end_session(session, completed)
            if own_client is not None:
                own_client.close()
    return CampaignRun(h, Path(db), session, total, len(done_here), completed, executor, n_workers,
                       time.perf_counter() - t0)  # fmt: skip
