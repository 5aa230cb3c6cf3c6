"""ntsmc.jobs.simulate: the simulate use case as a library call gives what `ntsmc simulate` writes and prints."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from ntsmc.cli import main
from ntsmc.errors import InvalidRequest
from ntsmc.jobs import SimulateRequest, simulate
from ntsmc.result import SimulationResult
from ntsmc.scenarios import model_scenario, run


def test_a_request_writes_the_run_of_the_scenario_and_its_record(tmp_path: Path) -> None:
    out = tmp_path / "servo.csv"
    outcome = simulate(SimulateRequest(law="c-tsmc", model="servo", T=0.05, out=out, gains={"eta1": 30.0}))
    assert (outcome.law, outcome.title, outcome.out) == ("c-tsmc", "c-tsmc on servo", out)
    assert outcome.metrics_file == tmp_path / "servo.metrics.json" and outcome.diverged is None
    ref = run(model_scenario("servo").with_(T=0.05), "c-tsmc", {"eta1": 30.0}, engine="native")
    got = SimulationResult.from_csv(out)
    assert outcome.rows == len(ref.t) == len(got.t)
    for name in ("t", "q", "qdot", "s", "tau", "z"):
        np.testing.assert_array_equal(getattr(got, name), getattr(ref, name))  # CSV: every double read back
    record = json.loads(outcome.metrics_file.read_text())
    assert record["c-tsmc"] == outcome.metrics["c-tsmc"]
    assert record["provenance"]["law"] == "c-tsmc" and record["provenance"]["gains"]["eta1"] == [30.0]  # one joint


def test_the_command_writes_the_bytes_of_the_library_call(tmp_path: Path) -> None:
    lib = simulate(SimulateRequest(T=0.1, out=tmp_path / "lib.csv", every=3))
    cli = CliRunner().invoke(main, ["simulate", "--T", "0.1", "--every", "3", "--out", str(tmp_path / "cli.csv")])
    assert cli.exit_code == 0, cli.output
    assert (tmp_path / "cli.csv").read_bytes() == lib.out.read_bytes()
    records = [json.loads(p.read_text()) for p in (lib.metrics_file, tmp_path / "cli.metrics.json")]
    for rec in records:
        rec["provenance"].pop("output")  # the one field that names the file
    assert records[0] == records[1]


def test_every_beyond_the_run_names_the_field(tmp_path: Path) -> None:
    # 0.01 s at the paper's Ts = 1e-4 s: 101 samples
    with pytest.raises(InvalidRequest) as info:
        simulate(SimulateRequest(T=0.01, every=102, out=tmp_path / "x.csv"))
    assert info.value.field == "every"
    assert str(info.value).startswith("102 is more than the 101 samples of this run") and "1..101" in str(info.value)
    assert not (tmp_path / "x.csv").exists() and not (tmp_path / "x.metrics.json").exists()
