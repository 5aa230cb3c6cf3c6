"""Writing a closed-loop result: CSV (a header row, then one row per sample t_k) or Parquet.

Both hold the flat columns of `SimulationResult.columns` (t, q1, q2, …, z2) as
float64. The CSV is written by pyarrow's columnar writer: every value in the
shortest decimal form that reads back as the same double (so `read_csv` and
numpy's `loadtxt` give back every value bit for bit, -0.0, nan and ±inf
included), about five times faster than numpy's `savetxt` with ``%.17g``.

A file is written atomically (ntsmc.atomic): into a temporary file beside the
target, which then replaces it, so a reader never sees half a file; its mode
is the usual one for a new file (0o666 less the umask).
"""

from __future__ import annotations

import os
from contextlib import nullcontext
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Literal, Mapping

import numpy as np
from numpy.typing import NDArray

from ntsmc.atomic import atomic_path

if TYPE_CHECKING:
    import pyarrow as pa

    from ntsmc.simulate import SimulationResult

Format = Literal["csv", "parquet"]
FORMATS: tuple[Format, ...] = ("csv", "parquet")
# file suffixes that select Parquet; every other suffix is CSV
PARQUET_SUFFIXES = (".parquet", ".pq")
# the suffixes a result file may have (the commands refuse any other: the suffix names the format)
RESULT_SUFFIXES = (".csv", *PARQUET_SUFFIXES)


def format_of(path: str | Path) -> Format:
    """The format a file name asks for: Parquet for .parquet / .pq, else CSV."""
    return "parquet" if Path(path).suffix.lower() in PARQUET_SUFFIXES else "csv"


def _table(columns: Mapping[str, NDArray[np.float64]]) -> "pa.Table":
    """The columns as float64 arrays over the same memory (no copy of a contiguous float64 column).

    Built from the buffers rather than by `pa.array`, which looks for numpy's masked arrays and so
    imports numpy.ma (a third of pyarrow's own import time) on a command's short path.
    """
    import pyarrow as pa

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
    import pyarrow as pa
    import pyarrow.csv as pcsv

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
            from collections import deque
            from concurrent.futures import Future, ThreadPoolExecutor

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
        import pyarrow.parquet as pq

        pq.write_table(table, tmp)

    (write_csv if fmt == "csv" else write_parquet)(tmp)


def write_result(res: "SimulationResult", path: str | Path, fmt: Format | None = None) -> Path:
    """Write a result's flat columns (SimulationResult.columns) as CSV or Parquet (`fmt`, else by suffix)."""
    return write_columns(res.columns(), path, fmt)


def write_result_and_record(
    res: "SimulationResult | None", path: str | Path, record_path: str | Path, record: Callable[[], str]
) -> Path:
    """Write a result (CSV or Parquet by suffix; None: none) and its JSON record so that both change or neither.

    Both go to temporary files first, so a failed write (a full disk) leaves the old pair as it was; only
    then is the record renamed into place, and the result after it. `record()` gives the record's text once
    the result's bytes are written, so that it may wait for work done meanwhile.
    """
    from ntsmc.atomic import WriteError, atomic_write, reason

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
        import pyarrow.parquet as pq

        table = pq.read_table(path)
    elif fmt == "csv":
        import pyarrow as pa
        import pyarrow.csv as pcsv

        with open(path) as fh:
            names = fh.readline().strip().split(",")
        table = pcsv.read_csv(path, convert_options=pcsv.ConvertOptions(column_types={n: pa.float64() for n in names}))
    else:
        raise ValueError(f"format must be one of {', '.join(FORMATS)}; got {fmt!r}")
    return {name: table.column(name).to_numpy().astype(np.float64, copy=False) for name in table.column_names}
