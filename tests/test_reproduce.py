"""ntsmc.reproduce and the CLI: the paper's Section 4 claims, the files `ntsmc reproduce` writes."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable

import numpy as np
import pytest
from click.testing import CliRunner

from ntsmc.cli import main
from ntsmc.metrics import METRIC_NAMES, joint_metrics
from ntsmc.plants import ArmParams
from ntsmc.reproduce import FIGURES
from ntsmc.result import SimulationResult
from ntsmc.scenarios import paper_scenario, run

ISSUE_METRICS = {"rms_error", "settling_time", "peak_torque", "control_effort", "chattering_index"}


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("paper")
    res = CliRunner().invoke(main, ["reproduce", "--out", str(out)])
    assert res.exit_code == 0, res.output
    return out


def test_paper_claims_hold_in_the_oracle(paper_oracle: Callable[[str], SimulationResult]) -> None:
    """Section 4: ST-NTSMC converges faster and with less control effort than C-TSMC (both joints).

    Measured with the Python oracle, 10 s, Ts = 1e-4: settling 0.62 / 0.73 s against 7.98 / 9.70 s,
    ∫τ² dt 480 / 281 against 2834 / 540. C-TSMC's effort rides on a rounding-sensitive period-2
    oscillation of its torque (another, mathematically equal, evaluation order of (52) gave
    2694 / 508, and a 1-ulp change of q₁(0) under it 7512 / 1630), so only the ordering is asserted.
    """
    st, ct = joint_metrics(paper_oracle("st-ntsmc")), joint_metrics(paper_oracle("c-tsmc"))
    for joint in ("q1", "q2"):
        assert st[joint]["settling_time"] is not None
        assert ct[joint]["settling_time"] is None or st[joint]["settling_time"] < ct[joint]["settling_time"]
        assert st[joint]["control_effort"] < ct[joint]["control_effort"]
        assert st[joint]["rms_error"] < 1e-6 < ct[joint]["rms_error"]


def test_metrics_json_has_every_key(reproduced: Path) -> None:
    data = json.loads((reproduced / "metrics.json").read_text())
    assert set(data) == {"st-ntsmc", "c-tsmc"}
    for ctrl in data.values():
        assert set(ctrl) == {"q1", "q2"}
        for joint in ctrl.values():
            assert ISSUE_METRICS <= set(joint) and set(joint) == set(METRIC_NAMES)
            assert all(v is None or np.isfinite(v) for v in joint.values())


def test_figures_show_both_controllers_on_both_joints(reproduced: Path) -> None:
    for key in FIGURES:
        assert (reproduced / f"{key}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        svg = (reproduced / f"{key}.svg").read_text()
        for label in ("ST-NTSMC", "C-TSMC", "joint 1", "joint 2"):
            assert label in svg, (key, label)


def test_figures_are_the_same_bytes_when_written_again(reproduced: Path, tmp_path: Path) -> None:
    """The SVGs carry no date and no random ids: the same run writes the same files."""
    res = CliRunner().invoke(main, ["reproduce", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    for key in FIGURES:
        for ext in ("png", "svg"):
            assert (tmp_path / f"{key}.{ext}").read_bytes() == (reproduced / f"{key}.{ext}").read_bytes(), key


def test_metrics_md_sets_claims_against_measurement(reproduced: Path) -> None:
    md = (reproduced / "metrics.md").read_text()
    assert "| st-ntsmc | q1 |" in md and "| c-tsmc | q2 |" in md
    assert "faster convergence" in md and ("agrees" in md or "disagrees" in md)


def test_simulate_cli_writes_csv_and_metrics(tmp_path: Path) -> None:
    cfg = tmp_path / "run.toml"
    cfg.write_text("[gains]\nk1 = 12.0\nbeta1 = [12.0, 10.0]\n[scenario]\nT = 0.5\npayload = 0.5\n")
    out = tmp_path / "r.csv"
    res = CliRunner().invoke(
        main,
        [
            "simulate",
            "--law",
            "st-ntsmc",
            "--scenario",
            "mismatch",
            "--config",
            str(cfg),
            "--k2",
            "6",
            "--out",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.output
    r = SimulationResult.from_csv(out)
    assert r.t[-1] == pytest.approx(0.5)
    meta = json.loads(out.with_suffix(".metrics.json").read_text())
    assert set(meta["st-ntsmc"]) == {"q1", "q2"}


def test_simulate_cli_takes_true_and_nominal_arms_from_the_config(tmp_path: Path) -> None:
    """[scenario.plant] / [scenario.nominal] change fields of the scenario's arms: the run is the API's run of
    that scenario, bit for bit, and not the default one."""
    cfg = tmp_path / "arms.toml"
    cfg.write_text("[scenario]\nT = 0.2\n[scenario.plant]\nm1 = 1.5\nl2 = 0.8\n[scenario.nominal]\nm2 = 1.2\n")
    out = tmp_path / "arms.csv"
    res = CliRunner().invoke(main, ["simulate", "--config", str(cfg), "--out", str(out)])
    assert res.exit_code == 0, res.output
    got = SimulationResult.from_csv(out)
    sc = paper_scenario().with_(T=0.2, plant=ArmParams(m1=1.5, l2=0.8), nominal=ArmParams(m2=1.2))
    want = run(sc, "st-ntsmc")
    np.testing.assert_array_equal(got.q, want.q)
    np.testing.assert_array_equal(got.tau, want.tau)
    assert np.max(np.abs(got.tau - run(paper_scenario().with_(T=0.2), "st-ntsmc").tau)) > 1e-3


@pytest.mark.parametrize(
    "table,message",
    [
        ("[scenario.plant]\nmass = 2.0\n", "unknown key(s) mass in [scenario].plant; allowed: m1, m2, l1, l2, g"),
        ("[scenario.nominal]\nl1 = -1.0\n", "l1 = -1 is invalid: l1 must be finite and > 0"),
        ("[scenario]\nplant = 3\n", "[scenario].plant must be a table, got 3"),
        ('[scenario]\nfriction = "false"\n', "[scenario] friction must be true or false, got 'false'"),
        ("[scenario]\ndisturbance = 0\n", "[scenario] disturbance must be true or false, got 0"),
        ('[scenario]\nT = "10"\n', "[scenario] T must be a finite number > 0 (s), got '10'"),
        ("[gains]\nk1 = true\n", "[gains] k1 must be a number or a list of numbers, got True"),
        ("[gains]\nlam = 3.0\n", "lam is not a gain of st-ntsmc (λ is spelled lambda)"),
        ("[scenario]\nq0 = [1.3]\n", "[scenario] q0 must be 2 numbers (one per joint of arm), got [1.3]"),
        ("[scenario]\nTs = 1e-4\nT = 10\nmass = 1\n", "unknown key(s) mass in"),
    ],
)
def test_simulate_cli_rejects_bad_arm_tables(table: str, message: str, tmp_path: Path) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text(table)
    res = CliRunner().invoke(main, ["simulate", "--T", "0.1", "--config", str(cfg), "--out", str(tmp_path / "x.csv")])
    assert res.exit_code == 2
    assert message in res.output


@pytest.mark.parametrize(
    "args,message",
    [
        (["--alpha", "1.5"], "alpha must be in (0, 1)"),
        (["--law", "c-tsmc", "--k1", "3"], "k1 is not a gain of c-tsmc; its gains are beta, eta1, eta2, gamma, phi"),
        (["--lambda", "-1"], "lambda = -1 is invalid: lambda must be finite and > 0"),
        (["--k1", "abc"], "must be a number or comma-separated numbers (one per joint), got 'abc'"),
        (["--k1", ""], "must be a number or comma-separated numbers (one per joint), got ''"),
        (["--k2", "5,6,7"], "k2 must be a number or 2 numbers (one per joint), got 3"),
        (["--Ts", "0"], "Ts must be finite and > 0"),
    ],
)
def test_simulate_cli_rejects_bad_input(args: list[str], message: str, tmp_path: Path) -> None:
    res = CliRunner().invoke(main, ["simulate", "--T", "0.1", "--out", str(tmp_path / "x.csv"), *args])
    assert res.exit_code == 2
    assert message in res.output
