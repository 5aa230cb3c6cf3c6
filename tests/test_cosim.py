"""Closed loop through the controller and plant FMUs (fmpy) against the simulators."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from ntsmc.cli import main
from ntsmc.fmu import FMI_VERSIONS, cosimulate
from ntsmc.laws import LAW_NAMES
from ntsmc.result import CSV_COLUMNS, SimulationResult
from ntsmc.scenarios import mismatch_scenario, paper_scenario, run

# Requirement: the co-simulated loop reproduces the Python oracle to this
# accuracy over the 10 s paper scenario (rad).
LOOP_Q_TOL = 1e-9

COLUMNS = ("q", "qdot", "e", "edot", "s", "tau", "z")


@pytest.mark.parametrize("v", FMI_VERSIONS)
@pytest.mark.parametrize("law", LAW_NAMES)
def test_cosimulated_loop_matches_the_python_oracle(paper_oracle, law: str, v: int) -> None:
    fmu = cosimulate(law, v)
    oracle = paper_oracle(law)
    np.testing.assert_array_equal(fmu.t, oracle.t)
    assert fmu.meta["engine"] == f"fmi{v}"
    dq = float(np.max(np.abs(fmu.q - oracle.q)))
    assert dq <= LOOP_Q_TOL, f"{law} FMI {v}: max |dq| = {dq:.3g} rad over 10 s"


@pytest.mark.parametrize("v", FMI_VERSIONS)
@pytest.mark.parametrize("law", LAW_NAMES)
def test_cosimulated_loop_is_the_native_loop_bit_for_bit(law: str, v: int) -> None:
    """The FMUs run the C core the native engine runs, with the same time stamps: identical results."""
    fmu = cosimulate(law, v, paper_scenario().with_(T=2.0))
    nat = run(paper_scenario().with_(T=2.0), law, engine="native")
    for name in COLUMNS:
        np.testing.assert_array_equal(getattr(fmu, name), getattr(nat, name), err_msg=name)


ACTUATOR_OPTIONS = [
    ("st-ntsmc", {"discretisation": "implicit"}),
    ("st-ntsmc", {"tau_max": [6.0, 3.0]}),
    ("st-ntsmc", {"tau_max": 6.0, "anti_windup": "none"}),
    ("st-ntsmc", {"tau_max": 6.0, "discretisation": "implicit"}),
    ("ntsmc-sign", {"discretisation": "implicit", "tau_max": 6.0}),
    ("c-tsmc", {"tau_max": 6.0}),
]


@pytest.mark.parametrize("v", FMI_VERSIONS)
@pytest.mark.parametrize(
    "law, gains", ACTUATOR_OPTIONS, ids=[f"{law}-{'-'.join(map(str, g.values()))}" for law, g in ACTUATOR_OPTIONS]
)
def test_the_actuator_options_reach_the_fmus_bit_for_bit(law: str, gains: dict, v: int) -> None:
    """tau_max, anti_windup, discretisation (and Ts) in both controller FMUs: the native loop exactly."""
    sc = mismatch_scenario().with_(T=0.5)
    fmu = cosimulate(law, v, sc, gains)
    nat = run(sc, law, gains, engine="native")
    for name in COLUMNS:
        np.testing.assert_array_equal(getattr(fmu, name), getattr(nat, name), err_msg=name)
    assert np.max(np.abs(fmu.tau - run(sc, law, engine="native").tau)) > 1e-3  # the option made a difference


@pytest.mark.parametrize("v", FMI_VERSIONS)
def test_mismatch_scenario_gains_and_substeps_reach_the_fmus(v: int) -> None:
    """Plant parameters (payload), gain overrides and the plant's RK4 substeps all arrive in the FMUs."""
    sc = mismatch_scenario().with_(T=0.5, h=0.5e-4)
    gains = {"beta1": [11.0, 13.0], "lambda": 2.5, "k1": [8.0, 9.5], "k2": 6.0}
    fmu = cosimulate("st-ntsmc", v, sc, gains)
    nat = run(sc, "st-ntsmc", gains, engine="native")
    for name in COLUMNS:
        np.testing.assert_array_equal(getattr(fmu, name), getattr(nat, name), err_msg=name)
    plain = cosimulate("st-ntsmc", v, paper_scenario().with_(T=0.5))
    assert np.max(np.abs(plain.q - fmu.q)) > 1e-4  # the payload and gains made a difference


def test_cosim_result_has_the_simulator_columns(tmp_path: Path) -> None:
    sc = paper_scenario().with_(T=0.01)
    a = cosimulate("ntsmc-smooth", 3, sc).to_csv(tmp_path / "fmu.csv")
    b = run(sc, "ntsmc-smooth", engine="native").to_csv(tmp_path / "native.csv")
    header = a.read_text().splitlines()[0]
    assert header == b.read_text().splitlines()[0]
    assert header.split(",")[0] == "t" and {c.rstrip("12") for c in header.split(",")[1:]} == set(CSV_COLUMNS[1:])


def test_cli_cosim_writes_the_result_csv(tmp_path: Path) -> None:
    out = tmp_path / "run.csv"
    res = CliRunner().invoke(
        main, ["cosim", "--fmi", "2", "--law", "ntsmc-sat", "--T", "0.05", "--eta", "12,14", "--out", str(out)]
    )
    assert res.exit_code == 0, res.output
    assert "500 communication steps" in res.output
    got = SimulationResult.from_csv(out)
    ref = cosimulate("ntsmc-sat", 2, paper_scenario().with_(T=0.05), {"eta": [12.0, 14.0]})
    assert np.max(np.abs(ref.tau - cosimulate("ntsmc-sat", 2, paper_scenario().with_(T=0.05)).tau)) > 0
    for name in ("t",) + COLUMNS:
        np.testing.assert_array_equal(getattr(got, name), getattr(ref, name), err_msg=name)  # %.17g round-trips


def test_invalid_gains_and_arguments_are_value_errors() -> None:
    with pytest.raises(ValueError, match="alpha"):
        cosimulate("st-ntsmc", 3, paper_scenario().with_(T=0.01), {"alpha": 1.5})
    with pytest.raises(ValueError, match="fmi must be 2 or 3"):
        cosimulate("st-ntsmc", 1)
    with pytest.raises(ValueError, match="law must be one of"):
        cosimulate("pid", 3)
    res = CliRunner().invoke(main, ["cosim", "--T", "0.01", "--Ts", "-1"])
    assert res.exit_code != 0 and "Ts" in res.output
    res = CliRunner().invoke(main, ["cosim", "--law", "c-tsmc", "--alpha", "0.5", "--T", "0.01"])
    assert res.exit_code != 0 and "alpha" in res.output


def test_lambda_and_per_joint_gains_give_one_result_in_every_engine(tmp_path: Path) -> None:
    """`lambda` and per-joint k1, k2 reach the oracle, the C core and both FMUs alike: the same bits everywhere,
    from the library and from the command line."""
    sc = mismatch_scenario().with_(T=0.2)
    gains = {"lambda": 2.5, "k1": [8.0, 10.5], "k2": [6.0, 4.5], "beta1": [11.0, 13.0]}
    runs = {"python": run(sc, "st-ntsmc", gains, engine="python"), "native": run(sc, "st-ntsmc", gains)}
    runs.update({f"fmi{v}": cosimulate("st-ntsmc", v, sc, gains) for v in FMI_VERSIONS})
    for name, res in runs.items():
        for col in COLUMNS:
            np.testing.assert_array_equal(getattr(res, col), getattr(runs["native"], col), err_msg=f"{name} {col}")
    plain = run(sc, "st-ntsmc", {"lambda": 2.5, "beta1": [11.0, 13.0]})
    assert np.max(np.abs(plain.z - runs["native"].z)) > 1e-3  # the per-joint k1, k2 made a difference
    out = tmp_path / "cli.csv"
    res = CliRunner().invoke(
        main,
        [
            "simulate",
            "--scenario",
            "mismatch",
            "--T",
            "0.2",
            "--lambda",
            "2.5",
            "--k1",
            "8,10.5",
            "--k2",
            "6,4.5",
            "--beta1",
            "11,13",
            "--out",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.output
    np.testing.assert_array_equal(SimulationResult.from_csv(out).z, runs["native"].z)
