"""Where the runs of a campaign execute: in-process, a local process pool or a Dask cluster."""

from __future__ import annotations

import ctypes
import json
import math
import multiprocessing as mp
import os
import signal
import socket
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from contextlib import contextmanager
from dataclasses import dataclass
from itertools import islice
from multiprocessing.connection import wait as wait_for_exit
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping
from uuid import uuid4

from ntsmc import native
from ntsmc.campaign.runs import execute
from ntsmc.campaign.spec import Campaign
from ntsmc.campaign.store import Store
from ntsmc.errors import DatabaseBusy

SCHEDULER_TIMEOUT_S = 10.0  # a scheduler that does not answer in this time is not there


def lock_path(db: str | Path) -> Path:
    """The lock file of a campaign database: beside the file itself, every link and `..` resolved.

    So every path to one database (a symbolic link, a link to its directory, a relative path) meets
    the same lock; a lock per path string let a second campaign through a link duplicate the runs.
    """
    real = Path(os.path.realpath(db))
    return real.with_name(real.name + ".lock")


@contextmanager
def exclusive(db: str | Path) -> Iterator[None]:
    """Hold the campaign database's lock (`<db>.lock` beside the real file, an flock) for one campaign at a time.

    A second campaign on the same database is refused at once (DatabaseBusy names the
    holder), instead of duplicating work and dying on a unique-key conflict. The lock
    is released by the kernel when the process ends, however it ends, and its file is
    removed when the campaign ends. Readers (summary, export) need no lock: SQLite's WAL
    lets them read while a campaign writes. The database file itself is not flocked:
    closing another descriptor of it would drop SQLite's own POSIX locks in this process.
    """
    import fcntl  # platform-specific: only where it exists

    path = lock_path(db)
    path.parent.mkdir(parents=True, exist_ok=True)
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 200, 0).decode(errors="replace").strip() or "another process"
            os.close(fd)
            raise DatabaseBusy(
                f"{db} is in use by another campaign ({holder}); wait for it to finish or use another --db"
            ) from None
        # the holder before us may have removed the file between our open and our lock: then this lock
        # is on a file no one else will open, and we take the lock again on the file at the path
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(path))
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"pid {os.getpid()} on {socket.gethostname()} since {time.strftime('%H:%M:%S')}\n".encode(), 0)
        yield
    finally:
        try:
            path.unlink(missing_ok=True)  # while still holding the lock, so no one else holds one on this file
        except OSError:
            pass  # a directory that became read-only: the stale file is harmless, its lock is gone with us
        os.close(fd)


def connect(scheduler: str) -> Any:
    """A dask.distributed Client of `scheduler`; ValueError with the address on any connection problem."""
    from distributed import Client  # deferred: Dask is slow to import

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
    chunk: int = 1  # runs per task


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


def _iter_serial(tasks: Iterator[dict[str, Any]]) -> Iterator[list[dict[str, Any]]]:
    for t in tasks:
        yield [execute(t)]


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
        try:
            ctypes.CDLL("libc.so.6").prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM))
        except (OSError, AttributeError):
            pass


def load_core() -> None:
    """Load (and if needed build) the C core now, not inside the first run (e.g. client.run(load_core) on Dask)."""
    native.load()


_SET_UP: set[int] = set()  # pids of the processes whose worker set-up is done (a forked child starts anew)


def worker_setup() -> None:
    """A worker process's set-up, done once per process however often it is called: glibc keeps one run's
    result memory for the next (keep_run_memory) and the C core is loaded (built if needed) before the
    first run. The pool's initializer and the Dask worker plugin call it; execute_chunk too, so that a
    worker that started its tasks without either is set up all the same."""
    if os.getpid() in _SET_UP:
        return
    keep_run_memory()
    load_core()
    _SET_UP.add(os.getpid())


def worker_state() -> dict[str, Any]:
    """This process's campaign set-up, e.g. for client.run(worker_state) on a Dask cluster: whether
    worker_setup ran here, and how many times the C core was loaded (once, however many tasks ran)."""
    return {"pid": os.getpid(), "set_up": os.getpid() in _SET_UP, "core_loads": native.core_loads()}


def execute_chunk(tasks: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows of several runs executed one after the other in this worker: one pool or Dask task."""
    worker_setup()
    return [execute(t) for t in tasks]


def _worker_init() -> None:
    """Initializer of the local pool's processes (the campaign's own: Dask workers get the plugin)."""
    _die_with_parent()
    # the default actions: a handler inherited by fork (a library's in the parent) could let a worker outlive
    # its pool's terminate()
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    worker_setup()


# Chunking: several runs per pool or Dask task, so that the cost of a task (pickling, queues; for Dask the
# scheduler's round trips, several ms) is spread over the runs. A chunk is sized to take about TASK_SECONDS
# from an estimate of one run's time (steps x seconds per step of the engine, an upper bound of this
# machine's figures), and small enough that every worker gets at least BALANCE_TASKS chunks, so that the
# workers finish within about one chunk of one another.
SECONDS_PER_STEP = {"native": 4e-7, "python": 1e-4}  # one closed-loop sample, plant sub-steps included
TASK_SECONDS = {"pool": 0.25, "dask": 1.0}
BALANCE_TASKS = 8


def auto_chunk(campaign: Campaign, pending: int, workers: int, executor: str) -> int:
    """Runs per task for `pending` runs of `campaign` on `workers` workers of `executor` ("pool" or "dask")."""
    steps = campaign.T / campaign.Ts * (1 if campaign.h is None else max(1, math.ceil(campaign.Ts / campaign.h)))
    per_run = steps * SECONDS_PER_STEP.get(campaign.engine, SECONDS_PER_STEP["python"])
    by_time = int(TASK_SECONDS[executor] / per_run)
    by_balance = pending // (BALANCE_TASKS * max(1, workers))
    return max(1, min(by_time, by_balance))


def _chunks(tasks: Iterator[dict[str, Any]], size: int) -> Iterator[list[dict[str, Any]]]:
    while chunk := list(islice(tasks, size)):
        yield chunk


def _iter_pool(tasks: Iterator[dict[str, Any]], workers: int, chunk: int) -> Iterator[list[dict[str, Any]]]:

    # fork (Linux): workers start in milliseconds with everything imported, and need no importable
    # __main__ (scripts on stdin, notebooks). The executor forks all of them before it starts its own
    # thread; the CLI draws its progress bar without a thread. Elsewhere: spawn, the platform default.
    method = "fork" if sys.platform.startswith("linux") else "spawn"
    ctx = mp.get_context(method)
    window = 2 * workers  # chunks in flight, bounded: a campaign of a million runs is never all in memory
    chunks = _chunks(tasks, chunk)
    ex = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init)
    inflight: set[Any] = set()
    try:
        inflight = {ex.submit(execute_chunk, c) for c in islice(chunks, window)}
        while inflight:
            done, inflight = wait(inflight, return_when=FIRST_COMPLETED)
            for fut in done:
                for c in islice(chunks, 1):
                    inflight.add(ex.submit(execute_chunk, c))
                yield fut.result()
    except BaseException:
        # Interrupted (Ctrl-C, a kill, the consumer closing the generator, a failed run): the workers are
        # stopped, not waited for, since the chunks in flight are not stored anyway. Waiting could hang: an
        # interrupt that lands inside the executor's own bookkeeping (a submit that is starting the workers)
        # can leave idle workers that nothing wakes, and the interpreter joins its children at exit.
        stop_pool(ex)
        raise
    ex.shutdown(wait=True)


STOP_GRACE_SECONDS = 2.0  # a worker that SIGTERM has not ended by then is killed (SIGKILL cannot be caught)


def stop_pool(ex: ProcessPoolExecutor) -> None:
    """Terminate the pool's worker processes, kill any that outlive ``STOP_GRACE_SECONDS``, and shut the pool down
    without waiting for its tasks.

    A process's exit is read from its sentinel, not from ``is_alive``: the executor's own thread may reap the
    process at the same time, and the loser of that race sees a live process that is gone."""
    procs = list((getattr(ex, "_processes", None) or {}).values())  # CPython's executor keeps them there
    for proc in procs:
        if proc.exitcode is None:
            proc.terminate()
    ex.shutdown(wait=False, cancel_futures=True)
    pending = {proc.sentinel: proc for proc in procs if proc.exitcode is None}
    deadline = time.monotonic() + STOP_GRACE_SECONDS
    while pending and (left := deadline - time.monotonic()) > 0:
        for sentinel in wait_for_exit(list(pending), timeout=left):
            pending.pop(int(sentinel))  # type: ignore[call-overload]
    for proc in pending.values():
        proc.kill()


def _iter_dask(tasks: Iterator[dict[str, Any]], client: Any, chunk: int) -> Iterator[list[dict[str, Any]]]:

    from distributed import as_completed  # deferred: Dask is slow to import

    from ntsmc.campaign.daskplugin import CampaignWorkerSetup  # here: it imports distributed (heavy)

    client.register_plugin(CampaignWorkerSetup())  # each worker, and each that joins later, once before its tasks
    threads = max(1, sum(client.nthreads().values()))
    window = 2 * threads  # chunks in flight: one running and one waiting on each worker thread
    chunks = _chunks(tasks, chunk)

    def submit(c: list[dict[str, Any]]) -> Any:
        t = c[0]  # a key of its own: a chunk of an earlier session that starts at the same run is another task
        key = f"ntsmc-{t['spec_hash']}-{t['sample']}-{t['controller']}-{len(c)}-{uuid4().hex[:8]}"
        return client.submit(execute_chunk, c, key=key, pure=False)

    # with_results: each task's rows are fetched as it finishes, not by a round trip when its turn comes
    pending = as_completed([submit(c) for c in islice(chunks, window)], with_results=True)
    for fut, rows in pending:
        fut.release()
        for c in islice(chunks, 1):
            pending.add(submit(c))
        yield rows


def run_campaign(
    campaign: Campaign,
    db: str | Path,
    workers: int | None = None,
    scheduler: str | None = None,
    client: Any = None,
    progress: Callable[[int, int, Mapping[str, Any] | None], None] | None = None,
    limit: int | None = None,
    chunk: int | None = None,
) -> CampaignRun:
    """Run every run of `campaign` not yet stored in `db`, storing the rows as they come back.

    workers: local processes (default: all cores; 1 runs in this process).
    scheduler: address of a Dask distributed scheduler (e.g. "tcp://host:8786"),
    or client: a dask.distributed Client to use; then `workers` is ignored.
    progress(done, total, row): called once before the first run (row None) and
    after each stored row; `done` counts stored rows of the campaign.
    limit: stop after storing this many rows (None: all).
    chunk: runs per pool or Dask task (None: auto_chunk's choice). The rows of a
    task are committed together when it returns, so an interrupted campaign loses
    the runs of the tasks still executing, never a stored row.
    """
    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    if limit is not None and not (isinstance(limit, int) and limit >= 0):
        raise ValueError(f"limit must be an integer >= 0, got {limit!r}")
    if chunk is not None and not (isinstance(chunk, int) and not isinstance(chunk, bool) and chunk >= 1):
        raise ValueError(f"chunk must be an integer >= 1 (runs per task), got {chunk!r}")
    t0 = time.perf_counter()
    h = campaign.spec_hash
    own_client = None
    chunk = None if chunk is None else min(chunk, campaign.n_runs)  # no task holds more runs than there are
    with exclusive(db), Store(db) as store:
        store.register(campaign)
        done = store.done(h)
        done_here = {k for k in done if k[0] < campaign.samples and k[1] in {c.label for c in campaign.controllers}}
        total = campaign.n_runs
        pending = total - len(done_here)
        todo = pending if limit is None else min(pending, limit)
        tasks = campaign.tasks(skip=done_here)
        if limit is not None:
            tasks = islice(tasks, limit)
        if client is None and scheduler is not None:
            client = own_client = connect(scheduler)
        if client is not None:
            executor, n_workers = f"dask {client.scheduler.address}", max(1, sum(client.nthreads().values()))
            size = chunk or auto_chunk(campaign, todo, n_workers, "dask")
            chunks = _iter_dask(tasks, client, size)
        else:
            n_workers = workers or default_workers()
            n_workers = max(1, min(n_workers, pending or 1))
            executor = "serial" if n_workers == 1 else "process-pool"
            size = 1 if n_workers == 1 else chunk or auto_chunk(campaign, todo, n_workers, "pool")
            chunks = _iter_serial(tasks) if n_workers == 1 else _iter_pool(tasks, n_workers, size)
        session = store.start_session(h, executor, n_workers, pending)
        completed = 0
        if progress is not None:
            progress(len(done_here), total, None)
        try:
            for rows in chunks:
                store.add_many(rows, session)
                for row in rows:
                    completed += 1
                    if progress is not None:
                        progress(len(done_here) + completed, total, row)
        finally:
            close = getattr(chunks, "close", None)
            if close is not None:
                close()
            store.end_session(session, completed)
            if own_client is not None:
                own_client.close()
    return CampaignRun(
        h, Path(db), session, total, len(done_here), completed, executor, n_workers, time.perf_counter() - t0, size
    )
