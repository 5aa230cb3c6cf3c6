"""Where the runs of a campaign execute: in-process, a local process pool or a Dask cluster."""

from __future__ import annotations

import os
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass
from itertools import islice
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping

from ntsmc.campaign.runs import execute
from ntsmc.campaign.spec import Campaign
from ntsmc.campaign.store import Store

SCHEDULER_TIMEOUT_S = 10.0  # a scheduler that does not answer in this time is not there


class DatabaseBusy(ValueError):
    """Another campaign holds the database's lock."""


@contextmanager
def exclusive(db: str | Path) -> Iterator[None]:
    """Hold the campaign database's lock (`<db>.lock`, an flock) for one campaign at a time.

    A second campaign on the same database is refused at once (DatabaseBusy names the
    holder), instead of duplicating work and dying on a unique-key conflict. The lock
    is released by the kernel when the process ends, however it ends. Readers
    (summary, export) need no lock: SQLite's WAL lets them read while a campaign writes.
    """
    import fcntl
    import socket

    path = Path(str(db) + ".lock")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 200, 0).decode(errors="replace").strip() or "another process"
            raise DatabaseBusy(
                f"{db} is in use by another campaign ({holder}); wait for it to finish or use another --db"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"pid {os.getpid()} on {socket.gethostname()} since {time.strftime('%H:%M:%S')}\n".encode(), 0)
        yield
    finally:
        os.close(fd)


def connect(scheduler: str) -> Any:
    """A dask.distributed Client of `scheduler`; ValueError with the address on any connection problem."""
    from distributed import Client

    try:
        return Client(scheduler, timeout=SCHEDULER_TIMEOUT_S)
    except (OSError, TimeoutError) as exc:
        raise ValueError(
            f"cannot reach the Dask scheduler at {scheduler} within {SCHEDULER_TIMEOUT_S:g} s: "
            f"{exc.__class__.__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
        ) from None
    except Exception as exc:  # noqa: BLE001 - a listener that is not a Dask scheduler answers with garbage
        raise ValueError(f"{scheduler} does not answer as a Dask scheduler ({exc.__class__.__name__})") from None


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


def pending_runs(campaign: Campaign, db: str | Path) -> int:
    """How many runs of `campaign` are not yet stored in `db` (all of them for a new database)."""
    if not Path(db).is_file():
        return campaign.n_runs
    labels = {c.label for c in campaign.controllers}
    with Store(db) as store:
        done = store.done(campaign.spec_hash)
    return campaign.n_runs - sum(1 for s, c in done if s < campaign.samples and c in labels)


def calibrate(campaign: Campaign, runs: int = 2) -> dict[str, float]:
    """Seconds and database bytes per run, from `runs` runs of the campaign executed here and not stored."""
    import json

    load_core()
    tasks = list(islice(campaign.tasks(skip=set()), runs))
    t0 = time.perf_counter()
    rows = [execute(t) for t in tasks]
    seconds = (time.perf_counter() - t0) / max(1, len(rows))
    # a row's stored size: its values as text plus SQLite's per-row and index overhead (about 100 bytes)
    row_bytes = sum(len(json.dumps(r, default=str)) for r in rows) / max(1, len(rows)) + 100.0
    return {"seconds_per_run": seconds, "bytes_per_run": row_bytes}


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
        return bool(libc.mallopt(_M_MMAP_THRESHOLD, _KEEP_BYTES)) and bool(
            libc.mallopt(_M_TRIM_THRESHOLD, 4 * _KEEP_BYTES)
        )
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

    native.load()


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
        pending.add(
            client.submit(execute, t, key=f"ntsmc-{t['spec_hash']}-{t['sample']}-{t['controller']}", pure=False)
        )
        n += 1
    for fut in pending:
        row = fut.result()
        fut.release()
        yield row
        for t in islice(tasks, 1):
            pending.add(
                client.submit(execute, t, key=f"ntsmc-{t['spec_hash']}-{t['sample']}-{t['controller']}", pure=False)
            )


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
    with exclusive(db), Store(db) as store:
        store.register(campaign)
        done = store.done(h)
        done_here = {k for k in done if k[0] < campaign.samples and k[1] in {c.label for c in campaign.controllers}}
        total = campaign.n_runs
        pending = total - len(done_here)
        tasks = campaign.tasks(skip=done_here)
        if limit is not None:
            tasks = islice(tasks, limit)
        if client is None and scheduler is not None:
            client = own_client = connect(scheduler)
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
    return CampaignRun(
        h, Path(db), session, total, len(done_here), completed, executor, n_workers, time.perf_counter() - t0
    )
