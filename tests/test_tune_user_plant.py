"""Tuning on a user's own plant (model = {python = "file.py:Class"}): the front is certified and the same seed gives
the same front; the certificate conditions that need a registry model are refused; a bad plant is one line, exit 2."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

from ntsmc.cli import main
from ntsmc.errors import SpecError
from ntsmc.gains import evaluate
from ntsmc.tuning import parse_spec, tune
from ntsmc.tuning.output import write_outputs
from ntsmc.tuning.spec import condition_inputs, load_spec

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

# A small tune of the example gantry (seconds): 2 plants, a 2 s horizon at Ts = 1 ms, 4 candidates × 2 generations.
# δ = 0.5 puts part of the k1, k2 box outside (34), so the search meets candidates it must discard.
GANTRY: dict[str, Any] = {
    "name": "gantry-small",
    "law": "st-ntsmc",
    "model": {"python": "gantry_plant.py:Gantry"},
    "seed": 11,
    "T": 2.0,
    "Ts": 1e-3,
    "robustness": {
        "samples": 2,
        "q0": [{"dist": "uniform", "low": -0.05, "high": 0.05}, 0.0],
        "plant": {"m_x": {"dist": "uniform", "low": 1.8, "high": 2.2}},
    },
    "gains": {"k1": [2.0, 30.0], "k2": [1.0, 60.0]},
    "objectives": {"settling_time": "worst", "sign_reversals": "worst"},
    "criteria": {"error_tol": 0.01, "error_time": 1.5},
    "certificate": {"require": ["34", "theorem4"], "delta": 0.5},
    "search": {"population": 4, "generations": 2},
}


def _front(result: Any) -> list[tuple[dict[str, Any], dict[str, float]]]:
    return [(e.gains, e.objectives) for e in result.front_points()]


@pytest.fixture(scope="module")
def gantry(tmp_path_factory: pytest.TempPathFactory) -> Any:
    return tune(parse_spec(GANTRY, EXAMPLES), tmp_path_factory.mktemp("gantry") / "g.db", workers=1)


def test_the_front_on_a_users_plant_is_certified_and_robust(gantry: Any, tmp_path: Path) -> None:
    spec = gantry.spec
    assert gantry.front, "the small gantry spec must find certified points"
    assert any(not e.certified for e in gantry.evaluations), "it must meet candidates outside (34) too"
    for e in gantry.front_points():
        again = evaluate(condition_inputs(spec, e.gains), joints=2, require=list(spec.require))
        assert again["passed"] and e.failed_runs == 0, e.gains
        assert 0.0 <= e.objectives["sign_reversals"] <= 1.0
        assert 0.0 < e.objectives["settling_time"] <= spec.T
    assert gantry.table1.failed_runs == 0  # Table 1's gains track the gantry too (the hypervolume's anchor)
    paths = write_outputs(gantry, tmp_path, 0, "knee", figures=True)
    doc = json.loads(paths["front.json"].read_text())
    assert doc["spec"]["model"] == {"python": "gantry_plant.py:Gantry"}
    assert all(p["certificate"]["passed"] for p in doc["front"])
    assert "a user's plant" in paths["tuned.toml"].read_text()
    assert paths["response.png"].stat().st_size > 0


def test_the_same_seed_gives_the_same_front_and_the_database_resumes(gantry: Any, tmp_path: Path) -> None:
    spec = parse_spec(GANTRY, EXAMPLES)
    again = tune(spec, tmp_path / "again.db", workers=2)  # another database and a pool: the same runs
    assert _front(again) == _front(gantry)
    assert again.hypervolume() == gantry.hypervolume()
    resumed = tune(spec, tmp_path / "again.db", workers=1)
    assert resumed.runs == 0 and _front(resumed) == _front(gantry)  # every run came from the database


def test_an_edited_plant_file_is_new_runs(tmp_path: Path) -> None:
    src = (EXAMPLES / "gantry_plant.py").read_text()
    (tmp_path / "plant.py").write_text(src)
    small = {**GANTRY["robustness"], "samples": 1}
    spec = {**GANTRY, "model": {"python": "plant.py:Gantry"}, "robustness": small, "search": {"generations": 1}}
    db = tmp_path / "t.db"
    first = tune(parse_spec(spec, tmp_path), db, workers=1)
    (tmp_path / "plant.py").write_text(src.replace("G = 9.81", "G = 9.80"))
    second = tune(parse_spec(spec, tmp_path), db, workers=1)
    assert second.runs == first.runs > 0  # the plant's bytes are part of each run's identity


def _plant(tmp_path: Path, body: str) -> Path:
    p = tmp_path / "mine.py"
    p.write_text("import numpy as np\n\n" + body)
    return p


GOOD = """
class P:
    n = 1
    reference = {"offset": [0.1], "amplitude": [0.0], "omega": 0.0, "phase": [0.0]}

    def __init__(self, m=1.0):
        self.m = m

    def nominal(self, q, qdot):
        return np.array([[self.m]]), np.zeros(1)

    def accel(self, t, q, qdot, tau):
        return tau / self.m
"""


@pytest.mark.parametrize(
    ("model", "body", "change", "message"),
    [
        ("nowhere.py:P", GOOD, {}, "model.python: no such file"),
        ("mine.py", GOOD, {}, 'must be "file.py:ClassName"'),
        ("mine.py:Q", GOOD, {}, "has no class Q"),
        ("mine.py:P", "raise RuntimeError('broken')\n", {}, "importing .* failed: RuntimeError: broken"),
        ("mine.py:P", GOOD.replace("    def accel", "    def _accel"), {}, "P lacks accel"),
        ("mine.py:P", GOOD.replace("m=1.0", "m"), {}, r"P\(m=…\) needs a number as its default"),
        ("mine.py:P", GOOD.replace("np.zeros(1)", "np.zeros(2)"), {}, "nominal's h0 must be 1 finite numbers"),
        ("mine.py:P", GOOD, {"certificate": {"require": ["torque-run"]}}, "torque-run is computed from a registry"),
        ("mine.py:P", GOOD, {"gains": {"k1": [2.0, 30.0], "tau_max": 50.0}}, "gains.tau_max: a torque limit"),
        ("mine.py:P", GOOD, {"engine": "native"}, "runs on the Python engine"),
        ("mine.py:P", GOOD, {"robustness": {"plant": {"mass": 1.0}}}, r"unknown key\(s\) mass .*parameters: m"),
        ("mine.py:P", GOOD, {"robustness": {"payload": 0.5}}, r"unknown key\(s\) payload in \[robustness\]"),
    ],
)
def test_a_bad_users_plant_is_one_line_naming_it(
    tmp_path: Path, model: str, body: str, change: dict[str, Any], message: str
) -> None:
    _plant(tmp_path, body)
    spec = {
        "model": {"python": model},
        "gains": {"k1": [2.0, 30.0]},
        "objectives": {"settling_time": "worst"},
        "certificate": {"require": ["34"], "delta": 0.5},
        **change,
    }
    with pytest.raises(SpecError, match=message) as got:
        parse_spec(spec, tmp_path)
    assert "\n" not in str(got.value)


def test_the_command_refuses_a_bad_users_plant_with_exit_2(tmp_path: Path) -> None:
    _plant(tmp_path, GOOD)
    spec = tmp_path / "t.toml"
    spec.write_text(
        'model = {python = "mine.py:Missing"}\n[gains]\nk1 = [2.0, 30.0]\n[objectives]\nsettling_time = "worst"\n'
        '[certificate]\nrequire = ["34"]\ndelta = 0.5\n'
    )
    got = CliRunner().invoke(main, ["gains", "tune", str(spec), "--db", str(tmp_path / "t.db")])
    assert got.exit_code == 2
    assert "has no class Missing" in got.output and "Traceback" not in got.output
    assert not (tmp_path / "t.db").exists()  # refused before any run


def test_the_example_spec_on_a_users_plant_parses() -> None:
    spec = load_spec(EXAMPLES / "tune_gantry.toml")
    assert spec.plant is not None and spec.plant.cls == "Gantry" and spec.engine == "python"
    assert spec.plant.params == {"m_x": 2.0, "m_y": 1.5, "b_x": 0.8, "b_y": 0.5, "nominal_scale": 0.9}
    assert parse_spec(spec.to_spec(), EXAMPLES) == spec  # the normalised spec reads back to itself
