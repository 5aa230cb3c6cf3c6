"""The closed-loop result and its files: `SimulationResult`, CSV (a header row, then one row per sample t_k),
Parquet and NPZ.

CSV and Parquet hold the flat columns of `SimulationResult.columns` (t, q1, q2, …, z2) as float64. The CSV is
written by pyarrow's columnar writer: every value in the shortest decimal form that reads back as the same double
(so `read_csv` and numpy's `loadtxt` give back every value bit for bit, -0.0, nan and ±inf included), about five
times faster than numpy's `savetxt` with ``%.17g``. The NPZ holds every array and the metadata as JSON.

A file is written atomically (ntsmc.atomic): into a temporary file beside the target, which then replaces it, so
a reader never sees half a file; its mode is the usual one for a new file (0o666 less the umask).

In the layer of shared types: it imports only ntsmc.atomic and ntsmc.errors, so that every engine (the oracle
loop, the C core, the FMUs) and every reader (metrics, report, campaign) meets the one result type.
"""

from __future__ import annotations

import json
import math
import os
from collections import deque
from contextlib import nullcontext
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Literal, Mapping

import numpy as np
from numpy.typing import NDArray

from ntsmc.atomic import atomic_path, atomic_write, reason
from ntsmc.errors import WriteError

if TYPE_CHECKING:
    import pyarrow as pa

Array = NDArray[np.float64]

CSV_COLUMNS = ("t", "q", "qdot", "e", "edot", "s", "tau", "z")


@dataclass
class SimulationResult:
    """Sampled closed-loop trajectory: row k is the state at t_k and the τ, s, z computed there.

    The last row's τ, s, z were computed at the final time but not applied.
    """

    t: Array
    q: Array
    qdot: Array
    e: Array
    edot: Array
    s: Array
    tau: Array
    z: Array
    meta: dict[str, object] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return int(self.q.shape[1])

    def every(self, step: int) -> "SimulationResult":
        """Every `step`-th row (the first one included; the last one too, so the end of the run is kept)."""
        if isinstance(step, bool) or not isinstance(step, int) or step < 1:
            raise ValueError(f"every must be an integer >= 1, got {step!r}")
        if step == 1:
            return self
        # a step beyond the rows keeps the first and the last (np.arange takes no step above int64)
        idx = np.arange(0, len(self.t), min(step, max(1, len(self.t))))
        if idx[-1] != len(self.t) - 1:
            idx = np.append(idx, len(self.t) - 1)
        arrays = {name: getattr(self, name)[idx] for name in CSV_COLUMNS}
        return SimulationResult(**arrays, meta={**self.meta, "every": step})

    def columns(self) -> dict[str, Array]:
        """Flat columns t, q1, q2, …, qdot1, …, z_n in the project's CSV order."""
        cols: dict[str, Array] = {"t": self.t}
        for name in CSV_COLUMNS[1:]:
            arr = getattr(self, name)
            for i in range(self.n):
                cols[f"{name}{i + 1}"] = arr[:, i]
        return cols

    def to_csv(self, path: str | Path) -> Path:
        """Write the columns as CSV with a header row (every value reads back bit for bit)."""
        return write_result(self, path, "csv")

    def to_parquet(self, path: str | Path) -> Path:
        """Write the columns as a Parquet file of float64 columns."""
        return write_result(self, path, "parquet")

    def save(self, path: str | Path) -> Path:
        """Write the columns as Parquet if the name ends in .parquet or .pq, else as CSV."""
        return write_result(self, path)

    def to_npz(self, path: str | Path) -> Path:
        """Write every array (and the metadata as JSON) to a compressed NPZ file."""
        path = Path(path)
        arrays = {name: getattr(self, name) for name in CSV_COLUMNS}
        with atomic_path(path) as tmp:
            np.savez_compressed(tmp, meta=np.array(json.dumps(self.meta, default=str)), **arrays)
        return path

    @classmethod
    def from_npz(cls, path: str | Path) -> "SimulationResult":
        """Read a file written by `to_npz`."""
        with np.load(path) as f:
            arrays = {name: f[name] for name in CSV_COLUMNS}
            meta = json.loads(str(f["meta"])) if "meta" in f else {}
        return cls(**arrays, meta=meta)

    @classmethod
    def from_csv(cls, path: str | Path) -> "SimulationResult":
        """Read a file written by `to_csv` (or, by its suffix, `to_parquet`)."""
        col = read_columns(path)
        n = sum(1 for h in col if h.startswith("q") and h[1:].isdigit())
        arrays = {name: np.column_stack([col[f"{name}{i + 1}"] for i in range(n)]) for name in CSV_COLUMNS[1:]}
        return cls(t=col["t"], **arrays)


# The arrays of one result (t and seven n-column arrays) may take at most this much memory. A run
# above it (T = 1e9 s, or Ts = 1e-12 s) is refused before anything is allocated.
MAX_RESULT_BYTES = 4 * 2**30


def check_run_size(T: float, Ts: float, n_joints: int = 2) -> int:
    """The number of samples round(T/Ts); ValueError naming the figure and the way out above MAX_RESULT_BYTES."""
    samples = T / Ts
    need = (samples + 1) * 8 * (1 + 7 * n_joints)
    if not math.isfinite(need) or need > MAX_RESULT_BYTES:
        raise ValueError(
            f"a run of T = {T:g} s at Ts = {Ts:g} s has {samples:.3g} samples ({need / 2**30:.3g} GiB of "
            f"results), above the {MAX_RESULT_BYTES / 2**30:g} GiB limit: use a larger --Ts or a "
            "shorter --T"
        )
    if round(samples) < 1:  # else the run ends before its first sample and fails later, without the figures
        raise ValueError(
            f"a run of T = {T:g} s at Ts = {Ts:g} s has no sample after t = 0 (round(T/Ts) = 0): give T >= Ts"
        )
    return int(round(samples))


Format = Literal["csv", "parquet"]
FORMATS: tuple[Format, ...] = ("csv", "parquet")
# file suffixes that select Parquet; every other suffix is CSV
PARQUET_SUFFIXES = (".parquet", ".pq")
# the suffixes a result file may have (the commands refuse any other: the suffix names the format)
RESULT_SUFFIXES = (".csv", *PARQUET_SUFFIXES)


def metrics_path(out: str | Path) -> Path:
    """The metrics record beside a result file: <name>.metrics.json (a path with no file name: the path itself,
    which the checks of an output refuse)."""
    out = Path(out)
    return out.with_suffix(".metrics.json") if out.name not in ("", ".", "..") else out


def format_of(path: str | Path) -> Format:
    """The format a file name asks for: Parquet for .parquet / .pq, else CSV."""
    return "parquet" if Path(path).suffix.lower() in PARQUET_SUFFIXES else "csv"


def _table(columns: Mapping[str, NDArray[np.float64]]) -> "pa.Table":
    """The columns as float64 arrays over the same memory (no copy of a contiguous float64 column).

    Built from the buffers rather than by `pa.array`, which looks for numpy's masked arrays and so
    imports numpy.ma (a third of pyarrow's own import time) on a command's short path.
    """
    import pyarrow as pa  # deferred: pyarrow's import is a large part of a short command

    arrays = {}
    for name, col in columns.items():
        data = np.ascontiguousarray(col, dtype=np.float64)
        if data.ndim != 1:
            raise ValueError(f"column {name!r} must be one-dimensional, got shape {data.shape}")
        arrays[name] = pa.Array.from_buffers(pa.float64(), len(data), [None, pa.py_buffer(data)])
    return pa.table(arrays)


_ROWS_PER_THREAD = 25_000  # below this a block is not worth a thread
# Rows formatted as one block: the threads take blocks in turn and the file gets them in order, a few at a
# time, so the memory the formatting touches stays at a few MB, reused block after block (fresh pages for
# the whole text cost more system time than the formatting saves).
_BLOCK_ROWS = 8192


def _row_parts(rows: int) -> list[tuple[int, int]]:
    """[start, stop) row blocks for formatting a CSV: one per usable core, at least _ROWS_PER_THREAD rows each."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        cores = os.cpu_count() or 1
    n = max(1, min(cores, rows // _ROWS_PER_THREAD))
    edges = [rows * i // n for i in range(n + 1)]
    return list(zip(edges[:-1], edges[1:]))


def write_columns(columns: Mapping[str, NDArray[np.float64]], path: str | Path, fmt: Format | None = None) -> Path:
    """Write float64 columns of equal length to `path` as CSV or Parquet (`fmt`, else by suffix); returns the path.

    CSV: the header row is the column names joined by commas (unquoted), then
    one row per index; Parquet: one float64 column each, uncompressed metadata
    aside, as pyarrow writes it.
    """
    path = Path(path)
    fmt = format_of(path) if fmt is None else fmt
    if fmt not in FORMATS:
        raise ValueError(f"format must be one of {', '.join(FORMATS)}; got {fmt!r}")
    with atomic_path(path) as tmp:
        _write_columns(columns, tmp, fmt)
    return path


def _write_columns(columns: Mapping[str, NDArray[np.float64]], tmp: Path, fmt: Format) -> None:
    """Write the columns into the (temporary) file `tmp`, as `write_columns` describes."""
    import pyarrow as pa  # deferred, as in _table
    import pyarrow.csv as pcsv  # deferred: pyarrow is slow to import

    for name in columns:
        if "," in name or '"' in name or "\n" in name:
            raise ValueError(f"column name {name!r} cannot be written unquoted in a CSV header")
    table = _table(columns)

    def write_csv(tmp: Path) -> None:
        options = pcsv.WriteOptions(include_header=False, quoting_style="none")
        with open(tmp, "wb") as fh:
            fh.write((",".join(columns) + "\n").encode())
            rows = table.num_rows
            parts = _row_parts(rows)
            if len(parts) == 1:
                pcsv.write_csv(table, fh, options)
                return
            # the formatting of the numbers dominates: blocks of rows formatted on the cores at once
            # (pyarrow releases the GIL), then written in their order: the same bytes as one pass
            from concurrent.futures import Future, ThreadPoolExecutor  # deferred: imports logging, for large CSVs

            step = max(1, min(_BLOCK_ROWS, parts[0][1] - parts[0][0]))

            def block(start: int) -> "pa.Buffer":
                sink = pa.BufferOutputStream()
                pcsv.write_csv(table.slice(start, min(step, rows - start)), sink, options)
                return sink.getvalue()  # written from pyarrow's memory: no copy into a bytes object

            with ThreadPoolExecutor(len(parts)) as pool:
                pending: deque[Future[pa.Buffer]] = deque()
                for start in range(0, rows, step):
                    pending.append(pool.submit(block, start))
                    if len(pending) > 2 * len(parts):  # a bounded number of blocks in memory
                        fh.write(pending.popleft().result())
                while pending:
                    fh.write(pending.popleft().result())

    def write_parquet(tmp: Path) -> None:
        import pyarrow.parquet as pq  # deferred: only a Parquet file needs it

        pq.write_table(table, tmp)

    (write_csv if fmt == "csv" else write_parquet)(tmp)


def preload_writer(path: str | Path) -> None:
    """Import the modules that write `path` (pyarrow's CSV or Parquet writer), e.g. in a thread while a run goes on."""
    import pyarrow.csv  # noqa: F401  (deferred: the import is the point, on the caller's thread)

    if format_of(path) == "parquet":
        import pyarrow.parquet  # noqa: F401  (as above)


def write_result(res: SimulationResult, path: str | Path, fmt: Format | None = None) -> Path:
    """Write a result's flat columns (SimulationResult.columns) as CSV or Parquet (`fmt`, else by suffix)."""
    return write_columns(res.columns(), path, fmt)


def write_result_and_record(
    res: SimulationResult | None, path: str | Path, record_path: str | Path, record: Callable[[], str]
) -> Path:
    """Write a result (CSV or Parquet by suffix; None: none) and its JSON record so that both change or neither.

    Both go to temporary files first, so a failed write (a full disk) leaves the old pair as it was; only
    then is the record renamed into place, and the result after it. `record()` gives the record's text once
    the result's bytes are written, so that it may wait for work done meanwhile.
    """
    path = Path(path)
    with atomic_path(path) if res is not None else nullcontext(None) as tmp, atomic_write(record_path) as f:
        if res is not None:
            try:
                _write_columns(res.columns(), tmp, format_of(path))
            except OSError as exc:  # named here: the record's context around it would name the record
                raise WriteError(path, reason(exc), exc.errno) from exc
        f.write(record())
    return path


def read_columns(path: str | Path, fmt: Format | None = None) -> dict[str, NDArray[np.float64]]:
    """The float64 columns of a file written by `write_columns` (CSV or Parquet, `fmt` else by suffix)."""
    path = Path(path)
    fmt = format_of(path) if fmt is None else fmt
    if fmt == "parquet":
        import pyarrow.parquet as pq  # deferred, as in _table

        table = pq.read_table(path)
    elif fmt == "csv":
        import pyarrow as pa  # deferred, as in _table
        import pyarrow.csv as pcsv  # deferred: pyarrow is slow to import

        with open(path) as fh:
            names = fh.readline().strip().split(",")
        table = pcsv.read_csv(path, convert_options=pcsv.ConvertOptions(column_types={n: pa.float64() for n in names}))
    else:
        raise ValueError(f"format must be one of {', '.join(FORMATS)}; got {fmt!r}")
    return {name: table.column(name).to_numpy().astype(np.float64, copy=False) for name in table.column_names}
