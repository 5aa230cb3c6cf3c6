"""Certified gain tuning (`ntsmc gains tune`): only certified points are reported, the search is reproducible and
resumable, the pick rules, and the exported FMUs carry the picked gains and their certificate."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

from ntsmc.campaign.store import Store
from ntsmc.cli import main
from ntsmc.config import read_gain_file
from ntsmc.errors import SpecError
from ntsmc.gains import evaluate
from ntsmc.tuning import parse_rule, parse_spec, pick, tune
from ntsmc.tuning.output import write_outputs
from ntsmc.tuning.search import label_of
from ntsmc.tuning.spec import condition_inputs

# A tiny spec (seconds): 2 plants, a 0.4 s horizon, 4 candidates × 3 generations. δ = 0.5 puts most of the k1, k2
# box outside (34) (Table 1's gains certify δ < 0.208 only), so the search meets candidates it must discard.
TINY: dict[str, Any] = {
    "name": "tiny",
    "law": "st-ntsmc",
    "seed": 7,
    "T": 0.4,
    "Ts": 1e-4,
    "robustness": {"samples": 2, "payload": {"dist": "uniform", "low": 0.4, "high": 0.6}},
    "gains": {"k1": [2.0, 30.0], "k2": [1.0, 60.0]},
    "objectives": {"settling_time": "worst", "peak_torque": "worst"},
    "certificate": {"require": ["34", "theorem4"], "delta": 0.5},
    "search": {"population": 4, "generations": 3},
}


def _front(result: Any) -> list[tuple[dict[str, Any], dict[str, float]]]:
    return [(e.gains, e.objectives) for e in result.front_points()]


@pytest.fixture(scope="module")
def tuned(tmp_path_factory: pytest.TempPathFactory) -> Any:
    db = tmp_path_factory.mktemp("tune") / "tune.db"
    return tune(parse_spec(TINY), db, workers=1)


def test_a_candidate_that_fails_the_certificate_is_never_reported(tuned: Any, tmp_path: Path) -> None:
    spec = tuned.spec
    failed = [e for e in tuned.evaluations if not e.certified]
    assert failed, "the tiny spec must meet candidates outside (34) for this test to mean anything"
    assert all(e.failed_runs is None for e in failed)  # never simulated
    assert tuned.front, "the tiny spec must find certified points"
    for e in tuned.front_points():
        again = evaluate(condition_inputs(spec, e.gains), model="arm", require=list(spec.require))
        assert again["passed"], e.gains
        assert all(m > 0 for m in e.margins.values())
    write_outputs(tuned, tmp_path, 0, "knee", figures=False)
    doc = json.loads((tmp_path / "front.json").read_text())
    reported = [p["gains"] for p in doc["front"]]
    for e in failed:
        assert e.gains not in reported
    assert all(p["certified"] and p["certificate"]["passed"] for p in doc["front"])
    csv_rows = (tmp_path / "front.csv").read_text().splitlines()
    assert len(csv_rows) == 1 + len(reported)
    import pyarrow.parquet as pq

    table = pq.read_table(tmp_path / "front.parquet").to_pylist()
    assert [{k: r[k] for k in spec.names} for r in table] == [{k: g[k] for k in spec.names} for g in reported]


def test_same_seed_same_front_and_resumed_equals_uninterrupted(tuned: Any, tmp_path: Path) -> None:
    spec = parse_spec(TINY)

    class Stop(Exception):
        pass

    def stop_after_first(entry: dict[str, Any]) -> None:
        if entry["generation"] == 0:
            raise Stop

    db = tmp_path / "resumed.db"
    with pytest.raises(Stop):
        tune(spec, db, workers=1, progress=stop_after_first)
    resumed = tune(spec, db, workers=1)
    assert _front(resumed) == _front(tuned)
    assert resumed.history[-1]["hypervolume"] == tuned.history[-1]["hypervolume"]
    assert resumed.runs < tuned.runs  # the first generation's runs came from the database


def test_pick_rules() -> None:
    # front (settling, peak): the knee is the point nearest (0, 0) once each axis is scaled to [0, 1]:
    # (1, 10) → (0, 1), (2, 4) → (0.5, 0.25): 0.559, (4, 2) → (1, 0): 1
    pts = [[1.0, 10.0], [2.0, 4.0], [4.0, 2.0]]
    names = ["settling_time", "peak_torque"]
    assert pick(parse_rule("knee", names), pts, names) == 1
    assert pick(parse_rule("min:settling_time,peak_torque<=5", names), pts, names) == 1
    assert pick(parse_rule("min:peak_torque", names), pts, names) == 2
    with pytest.raises(ValueError, match="peak_torque ≥ 2"):
        pick(parse_rule("min:settling_time,peak_torque<=1", names), pts, names)
    with pytest.raises(ValueError, match="not an objective"):
        parse_rule("min:chattering", names)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"gains": {"k1": [5.0, 2.0]}}, "low < high"),
        ({"gains": {"kappa": [1.0, 2.0]}}, "unknown key"),
        ({"objectives": {"speed": "worst"}}, "unknown key"),
        ({"certificate": {"require": ["34"]}}, "delta"),
    ],
)
def test_a_bad_spec_is_one_line_naming_the_key(change: dict[str, Any], message: str) -> None:
    with pytest.raises(SpecError, match=message):
        parse_spec({**TINY, **change})


def test_the_exported_fmus_carry_the_picked_gains_and_their_certificate(tuned: Any, tmp_path: Path) -> None:
    from ntsmc.fmu_gains import certificate_of

    names = [o.name for o in tuned.spec.objectives]
    chosen = pick(parse_rule("knee", names), [[e.objectives[n] for n in names] for e in tuned.front_points()], names)
    write_outputs(tuned, tmp_path, chosen, "knee", figures=False)
    cfg = tmp_path / "tuned.toml"
    runner = CliRunner()
    out = runner.invoke(main, ["gains", "check", "--from", str(cfg), "--require", "34,theorem4"])
    assert out.exit_code == 0, out.output
    got = runner.invoke(main, ["fmu", "export", str(tmp_path / "fmus"), "--gains", str(cfg)])
    assert got.exit_code == 0, got.output
    picked = tuned.front_points()[chosen].gains
    for fmu in sorted((tmp_path / "fmus").glob("*.fmu")):
        start = read_gain_file(fmu)
        for k in tuned.spec.names:
            assert start[k] == [picked[k], picked[k]], (fmu.name, k)
        assert certificate_of(fmu)["passed"]
        check = runner.invoke(main, ["gains", "check", "--from", str(fmu), "--delta", "0.5", "--require", "34"])
        assert check.exit_code == 0, check.output
    assert len(list((tmp_path / "fmus").glob("*.fmu"))) == 2


def test_the_report_has_a_tuning_section(tuned: Any, tmp_path: Path) -> None:
    from ntsmc.report import PARTS, build_report

    write_outputs(tuned, tmp_path / "tuned", 0, "knee", figures=False)
    only = [p for p in PARTS if p[0] == "tune"]
    (part,) = build_report(tmp_path / "report", tune_result=tmp_path / "tuned", parts=only)
    assert part.ok, part.error
    assert len(part.data["front"]) == len(tuned.front)
    page = (tmp_path / "report" / "index.html").read_text()
    assert "Certified gain tuning" in page and "tune-front" in page


def test_the_command_refuses_a_bad_spec_or_rule_in_one_line(tmp_path: Path) -> None:
    spec = tmp_path / "bad.toml"
    spec.write_text('law = "st-ntsmc"\n[gains]\nk1 = [5.0, 2.0]\n')
    got = CliRunner().invoke(main, ["gains", "tune", str(spec), "--db", str(tmp_path / "t.db")])
    assert got.exit_code == 2
    assert "gains.k1 = [low, high] needs low < high" in got.output
    assert "Traceback" not in got.output
    good = tmp_path / "good.toml"
    good.write_text(
        'seed = 1\nT = 0.4\n[robustness]\nsamples = 1\n[gains]\nk1 = [2.0, 30.0]\n[objectives]\npeak_torque = "worst"\n'
        '[certificate]\nrequire = ["34"]\ndelta = 0.5\n'
    )
    got = CliRunner().invoke(main, ["gains", "tune", str(good), "--db", str(tmp_path / "t.db"), "--pick", "max:x"])
    assert got.exit_code == 2
    assert "--pick 'max:x' is not a rule" in got.output
    assert not (tmp_path / "t.db").exists()  # refused before any run


def test_the_other_certificates_are_constraints_too() -> None:
    """The Lipschitz route, (I7) of the implicit discretisation and the torque limit, each with its bound."""
    from ntsmc.tuning.search import certify

    spec = parse_spec(
        {
            **TINY,
            "gains": {"k1": [2.0, 30.0], "k2": [1.0, 60.0], "discretisation": "implicit", "tau_max": 60.0},
            "certificate": {"require": ["lipschitz", "I7", "torque-limit"], "delta2": 3.0},
        }
    )
    assert spec.require == ("lipschitz", "I7", "torque-limit")
    # k2 = 1 < 3·L/2 = 4.5: (I7) fails; k2 = 40 with k1 = 20: the Lipschitz route (k2 > 9.05 for δ2 = 3) and (I7) hold
    _, margins, passed = certify(spec, spec.gains_of([20.0, 1.0]))
    assert not passed and margins["I7"] < 0
    _, margins, passed = certify(spec, spec.gains_of([20.0, 40.0]))
    assert margins["lipschitz"] > 0 and margins["I7"] > 0
    assert passed == (margins["torque-limit"] > 0)


def test_sign_reversals_is_an_objective_on_the_arm(tmp_path: Path) -> None:
    """A tiny arm tune minimising the reversals: each value is the worst joint's of the stored campaign rows."""
    spec = parse_spec(
        {
            **TINY,
            "seed": 3,
            "objectives": {"sign_reversals": "worst", "peak_torque": "worst"},
            "certificate": {"require": ["34"], "delta": 0.5},
            "search": {"population": 4, "generations": 1},
        }
    )
    db = tmp_path / "arm.db"
    result = tune(spec, db, workers=1)
    with Store(db) as store:
        got = store.conn.execute("SELECT controller, sign_reversals_q1, sign_reversals_q2 FROM runs").fetchall()
    worst: dict[str, float] = {}
    for label, r1, r2 in got:
        worst[label] = max(worst.get(label, 0.0), r1, r2)
    e = result.table1
    assert e.objectives["sign_reversals"] == worst[label_of(e.gains)]
    assert 0.0 < e.objectives["sign_reversals"] < 1.0  # Table 1's explicit loop chatters on part of its samples
