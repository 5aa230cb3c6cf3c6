"""The bad-input corpus: what a careless or hostile user types, each answered by exit code 2 and a one-line
message naming the culprit, never a traceback, and never a changed input file.

Every case runs the real command line (click's runner, in this process) on files it writes itself, hashes
every input before and after, and checks the exit code, the message and the absence of a Python stack.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from click.testing import CliRunner

from ntsmc.cli import main

ROOT = Path(__file__).resolve().parents[1]
SMALL_SPEC = (
    (ROOT / "examples" / "campaign.toml")
    .read_text()
    .replace("samples = 500 ", "samples = 3 ")
    .replace("T = 10.0 ", "T = 0.2 ")
    .replace("error_time = 2.0 ", "error_time = 0.1 ")
)


@dataclass(frozen=True)
class Case:
    """A command (with {d} for the case's directory), the files it finds there, and what it must say."""

    args: str
    culprit: str
    files: dict[str, str | bytes] = field(default_factory=dict)
    campaign_db: bool = False  # a small stored campaign p.db (and its spec s.toml) in the directory


CONFIG = "[gains]\nk1 = 9.0\n[scenario]\nT = 0.1\n"
CASES = {
    # outputs that are inputs
    "export-csv-onto-db": Case("campaign export {d}/p.db --csv {d}/p.db", "also an input", campaign_db=True),
    "export-parquet-onto-db": Case("campaign export {d}/p.db --parquet {d}/p.db", "also an input", campaign_db=True),
    "old-export-onto-db": Case("campaign-export {d}/p.db --csv {d}/p.db", "also an input", campaign_db=True),
    "rerun-onto-db": Case(
        "campaign rerun {d}/p.db --sample 1 --controller ST-NTSMC --out {d}/p.db", "also an input", campaign_db=True
    ),
    "simulate-onto-config": Case(
        "simulate --config {d}/mine.toml --out {d}/mine.toml", "also an input", {"mine.toml": CONFIG}
    ),
    "simulate-replaces-a-toml": Case(
        "simulate --T 0.1 --out {d}/other.toml", "refusing to replace it", {"other.toml": CONFIG}
    ),
    "campaign-db-is-the-spec": Case(
        "campaign run {d}/s.toml --db {d}/s.toml", "is the spec itself", {"s.toml": SMALL_SPEC}
    ),
    # values read wrongly before
    "friction-string-false": Case(
        "simulate --config {d}/c.toml --out {d}/r.csv",
        "friction must be true or false, got 'false'",
        {"c.toml": '[scenario]\nfriction = "false"\nT = 0.1\n'},
    ),
    "disturbance-string-false": Case(
        "simulate --config {d}/c.toml --out {d}/r.csv",
        "disturbance must be true or false, got 'false'",
        {"c.toml": '[scenario]\ndisturbance = "false"\nT = 0.1\n'},
    ),
    "gain-boolean": Case(
        "simulate --config {d}/c.toml --out {d}/r.csv",
        "k1 must be a number",
        {"c.toml": "[gains]\nk1 = true\n[scenario]\nT = 0.1\n"},
    ),
    "duration-string": Case(
        "simulate --config {d}/c.toml --out {d}/r.csv",
        "T must be a finite number > 0 (s), got '10'",
        {"c.toml": '[scenario]\nT = "10"\n'},
    ),
    "binary-config": Case(
        "simulate --config {d}/c.toml --out {d}/r.csv", "is not UTF-8 text", {"c.toml": b"\xff\xfe\x00\x01binary"}
    ),
    "unknown-table": Case(
        "simulate --config {d}/c.toml --out {d}/r.csv", "unknown key(s) plot", {"c.toml": "[plot]\nx = 1\n"}
    ),
    "lam-spelling": Case(
        "simulate --config {d}/c.toml --out {d}/r.csv",
        "λ is spelled lambda",
        {"c.toml": "[gains]\nlam = 3.0\n[scenario]\nT = 0.1\n"},
    ),
    # a gain check that certifies nothing must not pass
    "gains-no-delta": Case("gains check --k1 9 --k2 5", "no condition can be evaluated"),
    "gains-no-dbar": Case("gains check --eta 15", "no condition can be evaluated"),
    "gains-nan-margin": Case("gains check --k1 9 --k2 1e308 --delta 1e-308", "not a finite number"),
    "gains-three-joints": Case("gains check --k1 9,9,9 --k2 5 --delta 0.2", "k1 has 3 values"),
    "gains-require": Case(
        "gains check --from {d}/g.json --require 34",
        "theorem9-34 needs k1, k2 and delta",
        {"g.json": '{"alpha": 0.3, "beta1": 12, "lambda": 3}'},
    ),
    "gains-bad-json": Case("gains check --from {d}/g.json", "is not valid JSON", {"g.json": "{k1: 9"}),
    "rerun-sample-outside": Case(
        "campaign rerun {d}/p.db --sample 99999 --controller ST-NTSMC", "sample must be in 0..2", campaign_db=True
    ),
    "rerun-unknown-controller": Case(
        "campaign rerun {d}/p.db --sample 1 --controller PID",
        "controller must be one of ST-NTSMC, C-TSMC",
        campaign_db=True,
    ),
    # tracebacks before
    "gain-letters": Case("simulate --T 0.1 --k1 abc --out {d}/r.csv", "got 'abc'"),
    "gain-empty": Case("simulate --T 0.1 --k1 '' --out {d}/r.csv", "got ''"),
    "huge-T": Case("simulate --T 1e9 --out {d}/r.csv", "above the 4 GiB limit: use a larger --Ts or a shorter --T"),
    "tiny-Ts": Case("simulate --Ts 1e-12 --out {d}/r.csv", "above the 4 GiB limit"),
    "cosim-huge-T": Case("cosim --T 1e9", "above the 4 GiB limit"),
    "cosim-bad-gain": Case("cosim --T 0.01 --alpha 2", "alpha = 2 is invalid: alpha must be in (0, 1)"),
    "out-under-a-file": Case("simulate --T 0.1 --out {d}/f.txt/r.csv", "is a file, not a directory", {"f.txt": "x"}),
    "verify-json-under-a-file": Case("verify --json {d}/f.txt/v.json", "is a file, not a directory", {"f.txt": "x"}),
    "corrupt-db": Case("campaign summary {d}/x.db", "is not a campaign database", {"x.db": b"not sqlite at all"}),
    "foreign-db": Case(
        "campaign export {d}/x.db --csv {d}/o.csv",
        "is not a usable campaign database",
        {"x.db": b"SQLite format 3\x00" + bytes(100)},
    ),
    "fmu-info-not-an-fmu": Case("fmu info {d}/x.fmu", "cannot read", {"x.fmu": "garbage"}),
    "huge-campaign-needs-yes": Case(
        "campaign run {d}/big.toml --db {d}/big.db",
        "add --yes to start it",
        {"big.toml": SMALL_SPEC.replace("samples = 3 ", "samples = 10000000 ")},
    ),
}


def _hashes(d: Path) -> dict[str, str]:
    return {
        str(p.relative_to(d)): hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(d.rglob("*")) if p.is_file()
    }


@pytest.fixture(scope="module")
def stored_campaign(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("campaign")
    (d / "s.toml").write_text(SMALL_SPEC)
    res = CliRunner().invoke(
        main, ["campaign", "run", str(d / "s.toml"), "--db", str(d / "p.db"), "--workers", "1", "--no-summary"]
    )
    assert res.exit_code == 0, res.output
    return d


def _run(args: list[str]) -> tuple[int, str, BaseException | None]:
    res = CliRunner().invoke(main, args)
    return res.exit_code, res.output, res.exception


@pytest.mark.parametrize("name", list(CASES))
def test_bad_input_is_a_clear_message_and_changes_no_file(name: str, tmp_path: Path, stored_campaign: Path) -> None:
    import shlex
    import shutil

    case = CASES[name]
    if case.campaign_db:
        for f in ("s.toml", "p.db"):
            shutil.copy(stored_campaign / f, tmp_path / f)
    for rel, content in case.files.items():
        (tmp_path / rel).write_bytes(content if isinstance(content, bytes) else content.encode())
    before = _hashes(tmp_path)
    code, out, exc = _run(shlex.split(case.args.format(d=tmp_path)))
    assert code == 2, out
    assert case.culprit in " ".join(out.split()), out  # rich may wrap a long line
    assert "Traceback" not in out and (exc is None or isinstance(exc, SystemExit)), out
    after = _hashes(tmp_path)
    assert {k: v for k, v in after.items() if k in before} == before  # no input file changed


def test_a_second_campaign_on_a_busy_database_is_refused_at_once(stored_campaign: Path, tmp_path: Path) -> None:
    import shutil

    from ntsmc.campaign.executors import exclusive

    for f in ("s.toml", "p.db"):
        shutil.copy(stored_campaign / f, tmp_path / f)
    with exclusive(tmp_path / "p.db"):  # another campaign holds the database
        code, out, exc = _run(
            ["campaign", "run", str(tmp_path / "s.toml"), "--db", str(tmp_path / "p.db"), "--workers", "1"]
        )
    assert code == 2 and "is in use by another campaign (pid" in " ".join(out.split()), out


def test_an_unreachable_scheduler_is_named_with_its_address(tmp_path: Path) -> None:
    (tmp_path / "s.toml").write_text(SMALL_SPEC)
    code, out, _ = _run(
        [
            "campaign",
            "run",
            str(tmp_path / "s.toml"),
            "--db",
            str(tmp_path / "p.db"),
            "--scheduler",
            "tcp://127.0.0.1:1",
        ]
    )
    assert code == 2 and "cannot reach the Dask scheduler at tcp://127.0.0.1:1" in " ".join(out.split()), out


def test_dry_run_estimates_time_and_disk_and_runs_nothing(tmp_path: Path) -> None:
    (tmp_path / "s.toml").write_text(SMALL_SPEC)
    code, out, _ = _run(["campaign", "run", str(tmp_path / "s.toml"), "--db", str(tmp_path / "p.db"), "--dry-run"])
    text = " ".join(out.split())
    assert code == 0 and "6 of 6 runs to do (3 samples x 2 controllers)" in text and " MB in " in text, out
    assert not (tmp_path / "p.db").exists()


def test_outputs_have_the_normal_file_mode(tmp_path: Path) -> None:
    import os

    out = tmp_path / "r.csv"
    code, text, _ = _run(["simulate", "--T", "0.05", "--out", str(out)])
    assert code == 0, text
    mask = os.umask(0)
    os.umask(mask)
    for f in (out, out.with_suffix(".metrics.json")):
        assert f.stat().st_mode & 0o777 == 0o666 & ~mask, f


@pytest.mark.parametrize("engine", ("native", "python"))
def test_a_diverged_run_writes_what_it_has_and_exits_non_zero(tmp_path: Path, engine: str) -> None:
    import json

    out = tmp_path / "d.csv"
    # C-TSMC sampled at 0.05 s (500 times the paper's Ts) leaves the arm within a few samples
    code, text, exc = _run(
        ["simulate", "--law", "c-tsmc", "--Ts", "0.05", "--T", "5", "--engine", engine, "--out", str(out)]
    )
    assert code == 1 and "diverged at t = " in text and "Traceback" not in text, text
    record = json.loads(out.with_suffix(".metrics.json").read_text())
    rows = out.read_text().splitlines()[1:]
    assert record["diverged"]["rows"] == len(rows) >= 2  # the rows before the divergence, each finite
    assert record["diverged"]["t"] == pytest.approx(len(rows) * 0.05, rel=1e-12)
    import math

    header = out.read_text().splitlines()[0].split(",")
    state = [header.index(c) for c in ("q1", "q2", "qdot1", "qdot2")]
    assert all(math.isfinite(float(r.split(",")[i])) for r in rows for i in state)  # the state before it is finite


def test_a_listener_that_is_not_a_dask_scheduler_is_named(tmp_path: Path) -> None:
    import socket
    import threading

    server = socket.socket()
    server.bind(("127.0.0.1", 0))  # loopback only, a port the kernel picks
    server.listen(4)
    server.settimeout(0.5)
    port = server.getsockname()[1]
    stop = threading.Event()

    def answer_garbage() -> None:  # bounded: stops with the test, at the latest after 60 accepts
        for _ in range(60):
            if stop.is_set():
                break
            try:
                conn, _ = server.accept()
            except OSError:
                continue
            with conn:
                conn.sendall(b"\xff" * 64 + b"not a dask scheduler")

    thread = threading.Thread(target=answer_garbage, daemon=True)
    thread.start()
    try:
        (tmp_path / "s.toml").write_text(SMALL_SPEC)
        code, out, _ = _run(
            [
                "campaign",
                "run",
                str(tmp_path / "s.toml"),
                "--db",
                str(tmp_path / "p.db"),
                "--scheduler",
                f"tcp://127.0.0.1:{port}",
            ]
        )
    finally:
        stop.set()
        thread.join(timeout=5)
        server.close()
    assert code == 2 and f"tcp://127.0.0.1:{port} does not answer as a Dask scheduler" in " ".join(out.split()), out
