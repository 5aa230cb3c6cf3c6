"""Result files (ntsmc.result): CSV and Parquet give back every double bit for bit, are written
atomically with a new file's mode, and `ntsmc simulate --out` picks the format by suffix."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given
from hypothesis import strategies as st

from ntsmc.cli import main
from ntsmc.result import SimulationResult, format_of, read_columns, write_columns
from ntsmc.scenarios import paper_scenario, run

from conftest import SEED

# doubles at the edges of the format: signed zeros, subnormals, extremes, and values whose
# shortest decimal form needs all 17 digits
EDGE = np.array(
    [
        0.0,
        -0.0,
        5e-324,
        -5e-324,
        2.2250738585072014e-308,
        2.225073858507201e-308,
        1.7976931348623157e308,
        -1.7976931348623157e308,
        np.inf,
        -np.inf,
        0.1 + 0.2,
        1.3,
        1e-7,
        9007199254740993.0,
        123456789012345678.0,
        np.nextafter(1.0, 2.0),
        np.nextafter(1.0, 0.0),
    ]
)


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal bit for bit, except that any NaN equals any NaN (a text file keeps no NaN payload)."""
    nan = np.isnan(a)
    return (
        a.shape == b.shape
        and bool(np.array_equal(np.isnan(b), nan))
        and bool(np.array_equal(a[~nan].view(np.uint64), b[~nan].view(np.uint64)))
    )


def _random_doubles(n: int) -> np.ndarray:
    """Doubles drawn uniformly over bit patterns: every exponent and sign, NaNs included."""
    return np.random.default_rng(SEED).integers(0, 2**64, size=n, dtype=np.uint64).view(np.float64)


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_every_double_reads_back_bit_for_bit(tmp_path: Path, fmt: str) -> None:
    x = np.concatenate([EDGE, [np.nan], _random_doubles(20_000)])
    cols = {"t": x, "q1": x[::-1].copy(), "z2": np.random.default_rng(SEED + 1).standard_normal(x.size)}
    path = write_columns(cols, tmp_path / f"r.{fmt}")
    back = read_columns(path)
    assert list(back) == list(cols)
    for name, col in cols.items():
        assert _same_bits(col, back[name]), name
    if fmt == "csv":  # a plain CSV: numpy's own reader gives the same bits too
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        for i, col in enumerate(cols.values()):
            assert _same_bits(col, data[:, i])


@given(st.lists(st.floats(allow_nan=False, width=64), min_size=1, max_size=50))
def test_csv_round_trip_of_any_finite_or_infinite_double(values: list[float]) -> None:
    import tempfile

    x = np.array(values, dtype=np.float64)
    with tempfile.TemporaryDirectory() as d:
        back = read_columns(write_columns({"x": x}, Path(d) / "x.csv"))["x"]
    assert _same_bits(x, back)


def test_the_native_result_round_trips_in_both_formats(tmp_path: Path) -> None:
    res = run(paper_scenario().with_(T=0.2), "st-ntsmc", engine="native")
    for name in ("r.csv", "r.parquet"):
        back = SimulationResult.from_csv(res.save(tmp_path / name))
        for field in ("t", "q", "qdot", "e", "edot", "s", "tau", "z"):
            assert _same_bits(getattr(res, field), getattr(back, field)), (name, field)
    header = "t,q1,q2,qdot1,qdot2,e1,e2,edot1,edot2,s1,s2,tau1,tau2,z1,z2"
    assert (tmp_path / "r.csv").read_text().splitlines()[0] == header
    assert (tmp_path / "r.parquet").read_bytes()[:4] == b"PAR1"


def test_format_follows_the_suffix() -> None:
    assert format_of("a/run.parquet") == "parquet"
    assert format_of("run.PQ") == "parquet"
    assert format_of("run.csv") == format_of("run") == format_of("run.txt") == "csv"


def test_written_atomically_with_a_new_files_mode(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import pyarrow.csv as pcsv

    target = tmp_path / "sub" / "r.csv"
    old = os.umask(0o027)
    try:
        write_columns({"t": np.arange(3.0)}, target)
    finally:
        os.umask(old)
    assert stat.S_IMODE(target.stat().st_mode) == 0o640  # 0o666 less the umask, not mkstemp's 0o600
    assert [p.name for p in target.parent.iterdir()] == ["r.csv"]  # no temporary file left behind

    def fail_halfway(table: object, fh: object, options: object) -> None:
        fh.write(b"1,2\n")
        raise OSError("disk full")

    monkeypatch.setattr(pcsv, "write_csv", fail_halfway)
    with pytest.raises(OSError, match="disk full"):
        write_columns({"t": np.arange(5.0)}, target)
    assert target.read_text().splitlines() == ["t", "0", "1", "2"]  # the old file, whole
    assert [p.name for p in target.parent.iterdir()] == ["r.csv"]
    with pytest.raises(ValueError, match="unquoted"):
        write_columns({"a,b": np.arange(3.0)}, target)


def test_simulate_writes_parquet_for_a_parquet_name(tmp_path: Path) -> None:
    out = tmp_path / "run.parquet"
    res = CliRunner().invoke(main, ["simulate", "--T", "0.1", "--out", str(out)])
    assert res.exit_code == 0, res.output
    back = read_columns(out)
    ref = run(paper_scenario().with_(T=0.1), "st-ntsmc", engine="native").columns()
    assert list(back) == list(ref)
    for name, col in ref.items():
        assert _same_bits(col, back[name]), name
    assert (tmp_path / "run.metrics.json").is_file()


def test_csv_in_row_blocks_is_the_same_bytes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import ntsmc.result as output

    cols = {"t": np.arange(1001) * 1e-4, "q1": np.random.default_rng(SEED).standard_normal(1001)}
    one = write_columns(cols, tmp_path / "one.csv").read_bytes()
    monkeypatch.setattr(output, "_ROWS_PER_THREAD", 100)
    monkeypatch.setattr(output.os, "sched_getaffinity", lambda pid: {0, 1, 2}, raising=False)
    assert len(output._row_parts(1001)) == 3
    assert write_columns(cols, tmp_path / "blocks.csv").read_bytes() == one
