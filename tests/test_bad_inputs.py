"""The bad-input corpus: what a careless or hostile user types, each answered by exit code 2 and a one-line
message naming the culprit, never a traceback, and never a changed input file.

Every case runs the real command line (click's runner, in this process) on files it writes itself, hashes
every input before and after, and checks the exit code, the message and the absence of a Python stack.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator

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
    """A command (with {d} for the case's directory, also its working directory), the files it finds there,
    and what it must say."""

    args: str
    culprit: str
    files: dict[str, str | bytes] = field(default_factory=dict)
    campaign_db: bool = False  # a small stored campaign p.db (and its spec s.toml) in the directory
    links: dict[str, str] = field(default_factory=dict)  # symbolic links: name -> target ({d} allowed)
    fifos: tuple[str, ...] = ()  # named pipes (a writer that opened one would block: the refusal must come first)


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
        "simulate --T 0.1 --out {d}/other.toml --force", "the name other.toml must end in .csv", {"other.toml": CONFIG}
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
    "tiny-T": Case("simulate --T 1e-300 --out {d}/r.csv", "a run of T = 1e-300 s at Ts = 0.0001 s has no sample"),
    "cosim-tiny-T": Case("cosim --T 1e-9 --out {d}/co.csv", "has no sample after t = 0 (round(T/Ts) = 0)"),
    "design-nan": Case("gains design --k1 nan --delta 0.2", "k1 = nan is invalid: k1 must be finite and > 0"),
    "design-inf": Case("gains design --k1 9 --k2 1e999", "k2 = inf is invalid"),
    "gains-joints-huge": Case(
        "gains check --joints 99999999999999999999 --k1 9 --k2 5 --delta 0.2",
        "99999999999999999999 is not in the range 1<=x<=8",
    ),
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
    # tracebacks and silent wrong results before: what every output path goes through (ntsmc.cli.options)
    "every-beyond-the-samples": Case(
        "simulate --T 0.01 --every 99999999999999999999999 --out {d}/ev.csv",
        "--every: 99999999999999999999999 is more than the 101 samples of this run (T = 0.01 s at Ts = 0.0001 s); "
        "must be in 1..101",
    ),
    "out-empty": Case("simulate --T 0.01 --out ''", "Invalid value for '--out': an empty path names no file; got ''"),
    "out-blank": Case("simulate --T 0.01 --out ' '", "an empty path names no file; got ' '"),
    "out-trailing-slash": Case(
        "simulate --T 0.01 --out {d}/r.csv/", "ends in a slash, which names a directory; give a file name"
    ),
    "out-unknown-suffix": Case(
        "simulate --T 0.01 --out {d}/r.txt",
        "the name r.txt must end in .csv or .parquet or .pq (the suffix chooses the format written); got '.txt'",
    ),
    "out-no-suffix": Case("simulate --T 0.01 --out {d}/result", "got no suffix"),
    "out-metrics-is-a-directory": Case(
        "simulate --T 0.01 --out {d}/r.csv",
        "r.metrics.json is a directory; give a file name",
        {"r.metrics.json/x": "x"},
    ),
    "out-name-too-long": Case(
        "simulate --T 0.01 --out {d}/" + "a" * 240 + ".csv",
        "is 244 bytes; at most 236 here (the file system takes 255, and the temporary file written beside it adds 19)",
    ),
    "out-directory-name-too-long": Case(
        "simulate --T 0.01 --out {d}/" + "a" * 300 + "/r.csv", "is 300 bytes; the file system takes at most 255"
    ),
    "summary-out-name-too-long": Case(
        "campaign summary {d}/p.db --out {d}/" + "a" * 300, "is 300 bytes; the file system takes", campaign_db=True
    ),
    "out-a-link-loop": Case(
        "simulate --T 0.01 --out {d}/loop.csv", "loop.csv is a loop of symbolic links", links={"loop.csv": "loop.csv"}
    ),
    "out-under-a-dangling-link": Case(
        "simulate --T 0.01 --out {d}/gone/r.csv",
        "gone is a link to nothing, not a directory",
        links={"gone": "nowhere"},
    ),
    "model-empty": Case("simulate --model '' --T 0.01 --out {d}/r.csv", "model must be one of arm"),
    "refused-run-creates-no-directory": Case(
        "simulate --T 0.01 --out {d}/newdir/r.csv --tau-max 0", "tau_max = 0 is invalid: tau_max must be > 0 or inf"
    ),
    "out-fifo-even-with-force": Case(
        "simulate --T 0.01 --out {d}/r.csv --force", "r.csv is a FIFO, not a regular file", fifos=("r.csv",)
    ),
    "out-link-to-a-device": Case(
        "simulate --T 0.01 --out {d}/dev.csv --force",
        "dev.csv is a link to /dev/null, a character device, not a regular file",
        links={"dev.csv": "/dev/null"},
    ),
    "out-a-device": Case(
        "simulate --T 0.01 --out /dev/full --force", "/dev/full is a character device, not a regular file"
    ),
    "cosim-unknown-suffix": Case("cosim --T 0.01 --out {d}/co.txt", "the name co.txt must end in .csv or .parquet"),
    "cosim-out-empty": Case("cosim --T 0.01 --out ''", "an empty path names no file"),
    "verify-json-suffix": Case("verify --json {d}/v.txt", "the name v.txt must end in .json"),
    "verify-json-fifo": Case("verify --json {d}/v.json", "v.json is a FIFO", fifos=("v.json",)),
    "ssp-empty": Case("ssp export ''", "an empty path names no file", {"closed_loop.ssp": "someone else's"}),
    "ssp-into-a-fifo": Case("ssp export {d}/c.ssp", "c.ssp is a FIFO", fifos=("c.ssp",)),
    "ssp-suffix": Case("ssp export {d}/c.zip", "the name c.zip must end in .ssp"),
    "export-unknown-spec-hash": Case(
        "campaign export {d}/p.db --csv {d}/ex.csv --spec-hash bogus",
        "spec hash must be one of",
        campaign_db=True,
    ),
    "export-empty-spec-hash": Case(
        "campaign export {d}/p.db --csv {d}/ex.csv --spec-hash ''", "got ''", campaign_db=True
    ),
    "export-one-path-twice": Case(
        "campaign export {d}/p.db --csv {d}/x.csv --parquet {d}/x.csv",
        "--parquet: {d}/x.csv is also the file of --csv; give each output its own file",
        campaign_db=True,
    ),
    "export-one-file-through-a-link": Case(
        "campaign export {d}/p.db --csv {d}/x.csv --parquet {d}/x.parquet",
        "x.parquet is also the file of --csv",
        {"x.csv": "old"},
        campaign_db=True,
        links={"x.parquet": "x.csv"},
    ),
    "export-csv-suffix": Case(
        "campaign export {d}/p.db --csv {d}/x.parquet", "the name x.parquet must end in .csv", campaign_db=True
    ),
    "export-onto-db-through-a-link": Case(
        "campaign export {d}/p.db --csv {d}/l.csv", "also an input", campaign_db=True, links={"l.csv": "p.db"}
    ),
    "rerun-unknown-suffix": Case(
        "campaign rerun {d}/p.db --sample 1 --controller ST-NTSMC --out {d}/r.txt",
        "the name r.txt must end in .csv or .parquet or .pq",
        campaign_db=True,
    ),
    "summary-out-is-a-file": Case(
        "campaign summary {d}/p.db --out {d}/f.txt", "f.txt' is a file.", {"f.txt": "x"}, True
    ),
    "summary-unknown-spec-hash": Case(
        "campaign summary {d}/p.db --spec-hash bogus", "spec hash must be one of", campaign_db=True
    ),
    "campaign-db-is-a-fifo": Case(
        "campaign run {d}/s.toml --db {d}/f.db", "f.db is a FIFO", {"s.toml": SMALL_SPEC}, fifos=("f.db",)
    ),
    "campaign-db-empty": Case("campaign run {d}/s.toml --db ''", "an empty path names no file", {"s.toml": SMALL_SPEC}),
    "campaign-summary-dir-is-a-file": Case(
        "campaign run {d}/s.toml --db {d}/q.db",
        "q_summary is a file, not a directory",
        {"s.toml": SMALL_SPEC, "q_summary": "x"},
    ),
    "reproduce-out-is-a-file": Case("reproduce --out {d}/f.txt", "f.txt' is a file.", {"f.txt": "x"}),
    "reproduce-out-under-a-file": Case(
        "reproduce --out {d}/f.txt/paper", "f.txt is a file, not a directory", {"f.txt": "x"}
    ),
    "report-out-is-a-fifo": Case("report --out {d}/r", "r is a FIFO, not a directory", fifos=("r",)),
    "fmu-export-into-a-file": Case("fmu export {d}/f.txt", "f.txt' is a file.", {"f.txt": "x"}),
    "fmu-export-onto-a-fifo": Case(
        "fmu export {d}/x", "ntsmc_controller_fmi2.fmu is a FIFO", fifos=("x/ntsmc_controller_fmi2.fmu",)
    ),
    "config-is-a-fifo": Case(
        "simulate --config {d}/c.toml --out {d}/r.csv", "c.toml is a FIFO, not a regular file", fifos=("c.toml",)
    ),
    "config-links-to-a-device": Case(
        "simulate --config {d}/c.toml --out {d}/r.csv",
        "c.toml is a link to /dev/null, a character device, not a regular file",
        links={"c.toml": "/dev/null"},
    ),
    "spec-is-a-fifo": Case("campaign run {d}/s.toml --db {d}/q.db", "s.toml is a FIFO", fifos=("s.toml",)),
    "export-db-is-a-fifo": Case("campaign export {d}/x.db --csv {d}/e.csv", "x.db is a FIFO", fifos=("x.db",)),
    "fmu-info-fifo": Case("fmu info {d}/x.fmu", "x.fmu is a FIFO, not a regular file or a directory", fifos=("x.fmu",)),
    "gains-from-fifo": Case("gains check --from {d}/g.json", "g.json is a FIFO", fifos=("g.json",)),
    "gains-from-empty": Case("gains check --from ''", "an empty path names no file"),
    "gains-model-empty": Case("gains check --model '' --k1 9 --k2 5 --delta 0.2", "model must be one of arm"),
    # numbers: TOML reads inf where the command line does; a string is never a number, nor a giant integer one
    "tau-max-string-inf": Case(
        "simulate --config {d}/c.toml --out {d}/r.csv",
        "tau_max must be a number or a list of numbers, got 'inf' (a string: write inf unquoted in TOML",
        {"c.toml": '[gains]\ntau_max = "inf"\n[scenario]\nT = 0.01\n'},
    ),
    "k1-inf": Case(
        "simulate --config {d}/c.toml --out {d}/r.csv",
        "k1 must be a number or a list of numbers, got Infinity",
        {"c.toml": "[gains]\nk1 = inf\n[scenario]\nT = 0.01\n"},
    ),
    "tau-max-nan": Case(
        "simulate --config {d}/c.toml --out {d}/r.csv",
        "tau_max must be a number or a list of numbers, got NaN",
        {"c.toml": "[gains]\ntau_max = nan\n[scenario]\nT = 0.01\n"},
    ),
    "tau-max-minus-inf": Case(
        "simulate --config {d}/c.toml --out {d}/r.csv",
        "got -Infinity",
        {"c.toml": "[gains]\ntau_max = -inf\n[scenario]\nT = 0.01\n"},
    ),
    "gain-flag-nan": Case("simulate --T 0.01 --k1 nan --out {d}/r.csv", "k1 = nan is invalid"),
    "gain-huge-integer": Case(
        "simulate --config {d}/c.toml --out {d}/r.csv",
        "k1 must be a number or a list of numbers, got an integer of about 400 digits",
        {"c.toml": "[gains]\nk1 = 1" + "0" * 399 + "\n[scenario]\nT = 0.01\n"},
    ),
    "gain-integer-beyond-python": Case(
        "simulate --config {d}/c.toml --out {d}/r.csv",
        "cannot be read: Exceeds the limit (4300 digits) for integer string conversion",
        {"c.toml": "[gains]\nk1 = 1" + "0" * 5000 + "\n"},
    ),
    "gains-json-huge-integer": Case(
        "gains check --from {d}/g.json", "got an integer of about 400 digits", {"g.json": '{"k1": 1' + "0" * 399 + "}"}
    ),
    "campaign-tau-max-string-inf": Case(
        "campaign run {d}/s.toml --db {d}/q.db --dry-run",
        "controller[0].gains.tau_max must be a finite number, inf or a distribution table, got 'inf'",
        {"s.toml": SMALL_SPEC.replace("\nk2 = 5.0\n", '\nk2 = 5.0\ntau_max = "inf"\n')},
    ),
    "huge-campaign-needs-yes": Case(
        "campaign run {d}/big.toml --db {d}/big.db",
        "add --yes to start it",
        {"big.toml": SMALL_SPEC.replace("samples = 3 ", "samples = 10000000 ")},
    ),
}


def _hashes(d: Path) -> dict[str, str]:
    """Every entry under d: a regular file by its bytes' hash, anything else (directory, link, FIFO) by its kind."""
    import os
    import stat

    out = {}
    for p in sorted(d.rglob("*")):
        mode = p.lstat().st_mode
        if stat.S_ISREG(mode):
            out[str(p.relative_to(d))] = hashlib.sha256(p.read_bytes()).hexdigest()
        elif stat.S_ISLNK(mode):
            out[str(p.relative_to(d))] = "link to " + os.readlink(p)
        else:
            out[str(p.relative_to(d))] = stat.filemode(mode)[0]
    return out


@pytest.fixture
def writes_stay_in(monkeypatch: pytest.MonkeyPatch) -> Callable[[Path], None]:
    """Make every rename into place outside a directory an error, so a test of a refused device path (/dev/full)
    cannot replace the device even if the refusal were lost."""
    import os

    import ntsmc.atomic

    def guard(root: Path) -> None:
        real = os.replace

        def replace(src: str | Path, dst: str | Path) -> None:
            if not Path(os.path.abspath(dst)).is_relative_to(root):
                raise AssertionError(f"a refused command renamed a file onto {dst}")
            real(src, dst)

        monkeypatch.setattr(ntsmc.atomic.os, "replace", replace)

    return guard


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
def test_bad_input_is_a_clear_message_and_changes_no_file(
    name: str,
    tmp_path: Path,
    stored_campaign: Path,
    monkeypatch: pytest.MonkeyPatch,
    writes_stay_in: Callable[[Path], None],
) -> None:
    import os
    import shlex
    import shutil

    case = CASES[name]
    if case.campaign_db:
        for f in ("s.toml", "p.db"):
            shutil.copy(stored_campaign / f, tmp_path / f)
    for rel, content in case.files.items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_bytes(content if isinstance(content, bytes) else content.encode())
    for rel, target in case.links.items():
        (tmp_path / rel).symlink_to(target.format(d=tmp_path))
    for rel in case.fifos:
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        os.mkfifo(tmp_path / rel)
    monkeypatch.chdir(tmp_path)  # a relative or empty path names something here, never in the tree
    writes_stay_in(tmp_path)
    before = _hashes(tmp_path)
    code, out, exc = _run(shlex.split(case.args.format(d=tmp_path)))
    text = " ".join(out.split())  # rich may wrap a long line
    assert code == 2, out
    assert case.culprit.format(d=tmp_path) in text, out
    assert "Traceback" not in out and (exc is None or isinstance(exc, SystemExit)), out
    assert len([line for line in out.splitlines() if line.startswith("Error")]) == 1, out
    assert _hashes(tmp_path) == before  # nothing created, removed or changed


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


def test_an_unreachable_scheduler_is_named_with_its_address(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from ntsmc.campaign import executors

    # a refused port answers at once, but Dask retries until the timeout: 1 s instead of the product's 10 s
    monkeypatch.setattr(executors, "SCHEDULER_TIMEOUT_S", 1.0)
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


@pytest.mark.parametrize("how", ("symbolic-link", "link-to-its-directory", "relative-path"))
def test_every_path_to_a_busy_database_meets_the_same_lock(stored_campaign: Path, tmp_path: Path, how: str) -> None:
    import os
    import shutil

    from ntsmc.campaign.executors import exclusive

    real = tmp_path / "data"
    real.mkdir()
    for f in ("s.toml", "p.db"):
        shutil.copy(stored_campaign / f, real / f)
    if how == "symbolic-link":
        (tmp_path / "L1link.db").symlink_to(real / "p.db")
        other = tmp_path / "L1link.db"
    elif how == "link-to-its-directory":
        (tmp_path / "alias").symlink_to(real)
        other = tmp_path / "alias" / "p.db"
    else:
        other = Path(os.path.relpath(real / "p.db"))
    before = _hashes(tmp_path)
    with exclusive(real / "p.db"):  # another campaign holds the database
        code, out, _ = _run(["campaign", "run", str(real / "s.toml"), "--db", str(other), "--workers", "1"])
        assert _hashes(tmp_path) == {**before, "data/p.db.lock": _hashes(tmp_path)["data/p.db.lock"]}
    assert code == 2 and "is in use by another campaign (pid" in " ".join(out.split()), out
    assert "IntegrityError" not in out and _hashes(tmp_path) == before  # the holder removed its lock file


def test_a_campaign_removes_its_lock_file(stored_campaign: Path) -> None:
    # the fixture's campaign has ended: its database is there, its lock file is not
    assert (stored_campaign / "p.db").is_file()
    assert not list(stored_campaign.glob("*.lock"))


def test_a_lock_file_removed_under_a_waiting_campaign_is_not_trusted(tmp_path: Path) -> None:
    import fcntl
    import os

    from ntsmc.campaign.executors import exclusive, lock_path

    db = tmp_path / "p.db"
    stale = os.open(lock_path(db), os.O_RDWR | os.O_CREAT, 0o666)
    os.unlink(lock_path(db))  # as a campaign that ended just after this one opened the file
    try:
        with exclusive(db):
            held = os.open(lock_path(db), os.O_RDWR)
            try:  # the lock is on the file at the path, where the next campaign looks
                with pytest.raises(BlockingIOError):
                    fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
            finally:
                os.close(held)
    finally:
        os.close(stale)
    assert not lock_path(db).exists()


@pytest.fixture
def full_disk(tmp_path: Path) -> Iterator[Path]:
    """A 64 kB tmpfs holding old.csv (a previous result) and a filler that takes every other free block."""
    import errno
    import subprocess

    d = tmp_path / "full"
    d.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(d)], capture_output=True)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here (needs root): {mounted.stderr.decode().strip()}")
    try:
        (d / "old.csv").write_text("t,q1\n0,1\n")
        with open(d / "filler", "wb", buffering=0) as f:
            try:
                while True:
                    f.write(b"\0" * 512)
            except OSError as exc:
                assert exc.errno == errno.ENOSPC
        yield d
    finally:
        import gc

        gc.collect()  # a failed test's traceback may still hold a writer's open file on the tmpfs
        if subprocess.run(["umount", str(d)]).returncode != 0:
            subprocess.run(["umount", "-l", str(d)], check=True)


@pytest.mark.parametrize("name", ("old.csv", "new.parquet", "new.csv", "sub/new.csv"))
def test_a_full_disk_is_one_line_naming_the_file_and_keeps_the_old_one(
    full_disk: Path, name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(full_disk.parent)
    before = _hashes(full_disk)
    code, out, exc = _run(["simulate", "--T", "1", "--out", str(full_disk / name)])
    assert code == 1, out
    assert f"Error: cannot write {full_disk / name}: No space left on device" in " ".join(out.split()), out
    assert "Traceback" not in out and isinstance(exc, SystemExit), out
    assert _hashes(full_disk) == before  # the old file kept, no temporary file, no new directory


@pytest.mark.parametrize("name", ("r.csv", "r.parquet"))
def test_an_io_error_while_writing_is_one_line_and_exit_1(
    tmp_path: Path, name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    import resource
    import signal

    # without root (no tmpfs): the file-size limit makes the writer's own write fail (EFBIG) part way
    (tmp_path / name).write_bytes(b"the previous result")
    before = _hashes(tmp_path)
    preload = _run(["simulate", "--T", "0.01", "--out", str(tmp_path / "warm.csv")])  # imports done before the limit
    assert preload[0] == 0, preload[1]
    (tmp_path / "warm.csv").unlink()
    (tmp_path / "warm.metrics.json").unlink()
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    old = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (16384, hard))
    try:
        code, out, exc = _run(["simulate", "--T", "1", "--out", str(tmp_path / name)])
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
        signal.signal(signal.SIGXFSZ, old)
    assert code == 1 and f"Error: cannot write {tmp_path / name}: " in " ".join(out.split()), out
    assert "Traceback" not in out and isinstance(exc, SystemExit), out
    assert _hashes(tmp_path) == before


def test_every_path_parameter_refuses_an_empty_name() -> None:
    import click

    from ntsmc.cli import COMMANDS, main
    from ntsmc.cli.options import PathArg

    ctx = click.Context(main)
    seen = 0

    def walk(cmd: click.Command, trail: list[str]) -> None:
        nonlocal seen
        if isinstance(cmd, click.Group):
            for sub in cmd.list_commands(ctx):
                walk(cmd.get_command(ctx, sub), [*trail, sub])
            return
        for p in cmd.params:
            if isinstance(p.type, click.Path):
                seen += 1
                assert isinstance(p.type, PathArg), f"{' '.join(trail)} {p.name}: a path without the empty-name check"
                with pytest.raises(click.BadParameter, match="an empty path names no file"):
                    p.type.convert("", p, ctx)

    for name in COMMANDS:
        walk(main.get_command(ctx, name), [name])
    assert seen >= 15


def test_cosim_and_rerun_write_the_format_their_suffix_names(tmp_path: Path, stored_campaign: Path) -> None:
    import pyarrow.parquet as pq

    from ntsmc.result import read_columns

    code, out, _ = _run(["cosim", "--T", "0.01", "--out", str(tmp_path / "co.parquet")])
    assert code == 0, out
    assert pq.read_table(tmp_path / "co.parquet").num_rows == 101  # a Parquet file, not CSV text
    code, out, _ = _run(
        ["campaign", "rerun", str(stored_campaign / "p.db"), "--sample", "1", "--controller", "ST-NTSMC"]
        + ["--out", str(tmp_path / "r.pq")]
    )
    assert code == 0, out
    assert pq.read_table(tmp_path / "r.pq").num_rows == len(read_columns(tmp_path / "r.pq")["t"]) > 2


def test_every_as_large_as_the_run_keeps_the_first_and_last_sample(tmp_path: Path) -> None:
    code, out, _ = _run(["simulate", "--T", "0.01", "--every", "101", "--out", str(tmp_path / "e.csv")])
    assert code == 0, out
    assert len((tmp_path / "e.csv").read_text().splitlines()) == 1 + 2  # header, t = 0 and t = T


@pytest.mark.parametrize("value", ("inf", "[inf, 30.0]"))
def test_a_config_reads_inf_where_the_flag_does(tmp_path: Path, value: str) -> None:
    import json

    (tmp_path / "c.toml").write_text(f"[gains]\ntau_max = {value}\n[scenario]\nT = 0.01\n")
    code, out, _ = _run(["simulate", "--config", str(tmp_path / "c.toml"), "--out", str(tmp_path / "r.csv")])
    assert code == 0, out
    flag = _run(
        ["simulate", "--T", "0.01", "--tau-max", value.strip("[]").replace(" ", ""), "--out", str(tmp_path / "f.csv")]
    )
    assert flag[0] == 0, flag[1]
    assert (tmp_path / "r.csv").read_bytes() == (tmp_path / "f.csv").read_bytes()
    gains = [
        json.loads((tmp_path / f).read_text())["provenance"]["gains"] for f in ("r.metrics.json", "f.metrics.json")
    ]
    assert gains[0] == gains[1] and gains[0]["tau_max"][0] == "inf"


def test_a_campaign_spec_reads_inf_for_tau_max(tmp_path: Path) -> None:
    spec = SMALL_SPEC.replace("\nk2 = 5.0\n", "\nk2 = 5.0\ntau_max = inf\n")
    assert "tau_max = inf" in spec
    (tmp_path / "s.toml").write_text(spec)
    code, out, _ = _run(["campaign", "run", str(tmp_path / "s.toml"), "--db", str(tmp_path / "p.db"), "--dry-run"])
    assert code == 0 and "6 of 6 runs to do" in " ".join(out.split()), out
    code, out, _ = _run(["campaign", "run", str(tmp_path / "s.toml"), "--db", str(tmp_path / "p.db"), "--workers", "1"])
    assert code == 0, out  # the summary's JSON is strict: the limit that is off as "inf"
    worst = sorted((tmp_path / "p_summary" / "worst").glob("ST-NTSMC_s*.toml"))[0]
    assert "tau_max = inf" in worst.read_text()
    code, out, _ = _run(["simulate", "--config", str(worst), "--out", str(tmp_path / "w.csv")])
    assert code == 0, out  # a worst case written with inf is read back


def test_a_chunk_larger_than_the_campaign_is_one_task(tmp_path: Path) -> None:
    (tmp_path / "s.toml").write_text(SMALL_SPEC)
    args = ["campaign", "run", str(tmp_path / "s.toml"), "--db", str(tmp_path / "p.db"), "--no-summary"]
    code, out, _ = _run([*args, "--workers", "2", "--chunk", "99999999999999999999"])
    assert code == 0 and "6 runs stored" in " ".join(out.split()) and "6 run(s) per task" in " ".join(out.split()), out


def test_a_result_and_its_metrics_change_together_or_not_at_all(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import errno

    import ntsmc.jobs

    (tmp_path / "r.csv").write_text("t,q1\n0,1\n")
    (tmp_path / "r.metrics.json").write_text("{}\n")
    before = _hashes(tmp_path)

    def full(*args: object, **kwargs: object) -> None:  # the metrics' write fails after the result's bytes
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(ntsmc.jobs, "column_units", full)
    code, out, _ = _run(["simulate", "--T", "0.05", "--out", str(tmp_path / "r.csv")])
    assert code == 1 and f"cannot write {tmp_path / 'r.metrics.json'}: No space left on device" in out, out
    assert _hashes(tmp_path) == before  # the old result kept with its old metrics, no temporary file
