"""Campaigns over the servo and the n-link chains: spec, oracle runs, store, export, summary, refusals."""

from __future__ import annotations

import csv
import json
import sqlite3
from contextlib import closing
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner

from ntsmc.campaign import VOLATILE_COLUMNS, Store, load_spec, parse_spec, summarize
from ntsmc.campaign.models import model_vars
from ntsmc.cli import main
from ntsmc.metrics import METRIC_NAMES, joint_metrics
from ntsmc.plants import model_params
from ntsmc.registry import get_model
from ntsmc.scenarios import model_scenario, run

from conftest import SEED

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "campaign_chain3.toml"

SERVO_TOML = f"""
name = "servo"
model = "servo"
samples = 3
seed = {SEED}
T = 0.2
Ts = 1e-3

[scenario]
q0 = [{{dist = "uniform", low = 0.1, high = 0.5}}]
friction = {{dist = "choice", values = [true, false]}}

[scenario.plant]
J_l = {{dist = "uniform", low = 0.008, high = 0.012}}
tau_c = {{dist = "uniform", low = 0.0, high = 0.1}}

[[controller]]
law = "st-ntsmc"
[controller.gains]
k1 = {{dist = "uniform", low = 15.0, high = 25.0}}

[[controller]]
law = "c-tsmc"

[criteria]
error_tol = 0.5
error_time = 0.1
"""

CHAIN3_TOML = f"""
name = "chain3"
model = "chain3"
samples = 3
seed = {SEED}
T = 0.2
Ts = 1e-3

[scenario]
q0 = [{{dist = "uniform", low = 1.0, high = 1.4}}, 0.7, 0.7]

[scenario.plant]
m = {{dist = "uniform", low = 0.8, high = 1.2}}
b = [0.0, {{dist = "uniform", low = 0.0, high = 0.2}}, 0.1]

[scenario.nominal]
l = [1.0, 1.0, 1.0]

[[controller]]
law = "st-ntsmc"
[controller.gains]
k1 = [10.0, {{dist = "uniform", low = 8.0, high = 12.0}}, 10.0]
"""


def _oracle(camp: Any, sample: int, label: str) -> Any:
    """The same draw run directly: ntsmc.scenarios.model_scenario changed by hand, then ntsmc.scenarios.run."""
    m = get_model(camp.model)
    x = camp.draw_scenario(sample)
    gains = camp.controller(label).draw(camp.seed, sample)
    values = {
        k: (tuple(x[f"{k}_{j + 1}"] for j in range(m.n)) if p.shape == "joint" else x[k]) for k, p in m.params.items()
    }
    nominal = {k: tuple(v) if isinstance(v, list) else v for k, v in camp.model_nominal.items()}
    sc = model_scenario(m.name).with_(
        plant=model_params(m, values),
        nominal=model_params(m, nominal),
        q0=tuple(x[f"q0_{j + 1}"] for j in range(m.n)),
        qdot0=tuple(x[f"qdot0_{j + 1}"] for j in range(m.n)),
        friction=bool(x["friction"]),
        T=camp.T,
        Ts=camp.Ts,
    )
    return x, run(sc, camp.controller(label).law, gains, engine="python")


@pytest.mark.parametrize("text", [SERVO_TOML, CHAIN3_TOML], ids=["servo", "chain3"])
def test_model_campaign_rows_are_the_oracle_runs(text: str, tmp_path: Path) -> None:
    spec_file = tmp_path / "spec.toml"
    spec_file.write_text(text)
    db = tmp_path / "c.db"
    res = CliRunner().invoke(main, ["campaign", str(spec_file), "--db", str(db), "--workers", "1", "--no-summary"])
    assert res.exit_code == 0, res.output
    camp = load_spec(spec_file)
    n = get_model(camp.model).n
    with Store(db) as st:
        rows = st.rows()
    assert len(rows) == camp.n_runs and all(r["status"] == "ok" and r["model"] == camp.model for r in rows)
    for r in rows:
        x, ref = _oracle(camp, r["sample"], r["controller"])
        for k, v in x.items():  # the drawn inputs, as stored (booleans as 0/1)
            assert r[k] == (int(v) if isinstance(v, bool) else v), k
        window = min(2.0, camp.T / 2)
        jm = joint_metrics(ref, window_start=window)
        for j in range(1, n + 1):  # per-joint metrics bit for bit (vectorised_metrics equals joint_metrics)
            for m in METRIC_NAMES:
                want = jm[f"q{j}"][m]
                got = r[f"{m}_q{j}"]
                assert got == want or (got is None and (want is None or not np.isfinite(want))), (m, j)
        assert r["peak_torque"] == max(jm[f"q{j}"]["peak_torque"] for j in range(1, n + 1))
        assert r["rms_error"] == max(jm[f"q{j}"]["rms_error"] for j in range(1, n + 1))
        assert r["final_error"] == float(np.max(np.abs(ref.e[-1])))
    # resumed: nothing to do, the rows unchanged
    res = CliRunner().invoke(main, ["campaign", str(spec_file), "--db", str(db), "--workers", "1", "--no-summary"])
    assert res.exit_code == 0 and "0 runs stored" in " ".join(res.output.split())
    with Store(db) as st:
        assert [{k: v for k, v in r.items() if k not in VOLATILE_COLUMNS} for r in st.rows()] == [
            {k: v for k, v in r.items() if k not in VOLATILE_COLUMNS} for r in rows
        ]


def test_model_campaign_export_and_summary(tmp_path: Path) -> None:
    spec_file = tmp_path / "spec.toml"
    spec_file.write_text(CHAIN3_TOML)
    db = tmp_path / "c.db"
    res = CliRunner().invoke(main, ["campaign", str(spec_file), "--db", str(db), "--workers", "1", "--no-summary"])
    assert res.exit_code == 0, res.output
    out_csv, out_pq = tmp_path / "o.csv", tmp_path / "o.parquet"
    res = CliRunner().invoke(main, ["campaign-export", str(db), "--csv", str(out_csv), "--parquet", str(out_pq)])
    assert res.exit_code == 0, res.output
    with open(out_csv) as f:
        table = list(csv.DictReader(f))
    assert len(table) == 3
    cols = list(table[0])
    # the chain's own columns, and none of the arm's
    for c in ("q0_3", "m_1", "m_3", "b_2", "g", "rms_error_q3", "peak_torque_q3", "model"):
        assert c in cols, c
    assert not {"m1", "payload", "disturbance"} & set(cols)
    import pyarrow.parquet as pq

    pt = pq.read_table(out_pq)
    assert pt.num_rows == 3 and pt.column("m_2").to_pylist() == [float(r["m_2"]) for r in table]
    s = summarize(db, out_dir=tmp_path / "s")
    assert s["model"] == "chain3" and s["controllers"]["st-ntsmc"]["runs"] == 3
    assert (tmp_path / "s" / "distributions.png").is_file() and (tmp_path / "s" / "inputs.png").is_file()
    # `campaign rerun` computes the same row, every per-joint metric included
    from ntsmc.campaign import rerun

    new, _, stored = rerun(db, 1, "st-ntsmc")
    assert stored is not None and "rms_error_q3" in new
    assert {k: v for k, v in new.items() if k not in VOLATILE_COLUMNS} == {
        k: v for k, v in stored.items() if k not in VOLATILE_COLUMNS
    }
    # the worst case's simulate command reruns the row: same peak torque
    case = s["worst"]["st-ntsmc"][0]
    assert "--model chain3" in case["simulate_command"]
    args = case["simulate_command"].split()[1:]
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 0, res.output
    prov = json.loads(Path(args[args.index("--out") + 1]).with_suffix(".metrics.json").read_text())
    assert max(j["peak_torque"] for j in prov["st-ntsmc"].values()) == case["metrics"]["peak_torque"]


# C-TSMC, and ST-NTSMC with large gains, sampled at 50 ms on the chain blow up within 0.2 s; ST-NTSMC with its
# defaults tracks: the campaign holds rows of both kinds
DIVERGING_CHAIN3_TOML = f"""
name = "chain3-diverging"
model = "chain3"
samples = 2
seed = {SEED}
T = 1.0
Ts = 0.05

[scenario.plant]
m = {{dist = "uniform", low = 0.8, high = 1.2}}

[[controller]]
law = "st-ntsmc"

[[controller]]
law = "st-ntsmc"
name = "hot"
[controller.gains]
k1 = 2000.0
k2 = 50000.0

[[controller]]
law = "c-tsmc"
"""


@pytest.mark.parametrize("text", [CHAIN3_TOML, DIVERGING_CHAIN3_TOML], ids=["tracking", "diverging"])
def test_model_campaign_rows_are_the_same_on_both_engines(text: str, tmp_path: Path) -> None:
    """A chain3 campaign run on the native engine (the default) and on the oracle: the same rows bit for bit, a
    diverged run a row with its status on both, never a crash; only the volatile columns and the hash differ."""
    rows = {}
    for engine in ("default", "native", "python"):
        spec_file = tmp_path / f"{engine}.toml"
        spec_file.write_text(text if engine == "default" else f'engine = "{engine}"\n{text}')
        db = tmp_path / f"{engine}.db"
        args = ["campaign", "run", str(spec_file), "--db", str(db), "--workers", "1", "--no-summary"]
        res = CliRunner().invoke(main, args)
        assert res.exit_code == 0, res.output
        camp = load_spec(spec_file)
        assert camp.engine == ("python" if engine == "python" else "native")
        with Store(db) as st:
            rows[engine] = [
                {k: v for k, v in r.items() if k not in (*VOLATILE_COLUMNS, "spec_hash")} for r in st.rows()
            ]
            assert {r["spec_hash"] for r in st.rows()} == {camp.spec_hash}
        assert len(rows[engine]) == camp.n_runs
    assert rows["default"] == rows["native"] == rows["python"]
    statuses = sorted({r["status"] for r in rows["python"]})
    if text is DIVERGING_CHAIN3_TOML:
        assert statuses == ["diverged", "ok"]
        for r in rows["python"]:
            assert (r["status"] == "ok") == (r["controller"] == "st-ntsmc"), r
            if r["status"] == "diverged":
                assert r["message"].startswith("the closed loop diverged at t = ") and r["rms_error"] is None
    else:
        assert statuses == ["ok"]


def test_arm_spec_hash_is_unchanged() -> None:
    """The arm's example spec keeps its hash (its stored rows stay those of this spec) with the native default."""
    camp = load_spec(ROOT / "examples" / "campaign.toml")
    assert (camp.model, camp.engine) == ("arm", "native")
    assert camp.spec_hash == "83962bab3b57dfae"


def test_arm_database_keeps_its_schema(tmp_path: Path) -> None:
    """An arm campaign's database gets no servo/chain table; a chain campaign added to it leaves the arm rows alone."""
    from test_campaign import SMALL_TOML

    arm_spec = tmp_path / "arm.toml"
    arm_spec.write_text(SMALL_TOML)
    db = tmp_path / "c.db"
    assert CliRunner().invoke(main, ["campaign", str(arm_spec), "--db", str(db), "--no-summary"]).exit_code == 0
    with closing(sqlite3.connect(db)) as conn:
        tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        arm_rows = conn.execute("SELECT * FROM runs ORDER BY sample, controller").fetchall()
    assert "model_runs" not in tables
    chain = tmp_path / "chain.toml"
    chain.write_text(CHAIN3_TOML)
    assert CliRunner().invoke(main, ["campaign", str(chain), "--db", str(db), "--no-summary"]).exit_code == 0
    with closing(sqlite3.connect(db)) as conn:
        assert conn.execute("SELECT * FROM runs ORDER BY sample, controller").fetchall() == arm_rows
        assert conn.execute("SELECT COUNT(*) FROM model_runs").fetchone()[0] == 3
    arm_hash = load_spec(arm_spec).spec_hash
    with Store(db) as st:
        assert {r["spec_hash"] for r in st.rows(arm_hash)} == {arm_hash} and len(st.rows()) == 6


def test_model_spec_round_trip_and_hash() -> None:
    camp = load_spec(EXAMPLE)
    assert camp.model == "chain3" and camp.engine == "native" and camp.samples == 20
    again = parse_spec(camp.to_spec())
    assert again == camp and again.spec_hash == camp.spec_hash
    assert set(camp.scenario) == set(model_vars("chain3"))
    other = camp.to_spec()
    other["scenario"]["plant"]["m"][0] = 1.0
    assert parse_spec(other).spec_hash != camp.spec_hash


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ('engine = "fortran"', "engine must be one of native, python; got 'fortran'"),
        ("[scenario.plant]\nm1 = 1.0", "unknown key(s) m1 in [scenario.plant]; servo's parameters:"),
        ("[scenario]\nq0 = [0.1, 0.2]", "scenario.q0 must be a list of 1 entries (one per joint) for servo"),
        ("[scenario]\npayload = 0.5", "unknown key(s) payload in [scenario] of model servo"),
        ("[scenario.plant]\nJ_l = -1.0", "scenario.plant.J_l"),
        ('[[controller]]\nlaw = "st-ntsmc"\nname = "x"\n[controller.gains]\nk1 = [1.0, 2.0]', "k1 must be a number"),
    ],
)
def test_bad_model_specs_are_refused(change: str, message: str, tmp_path: Path) -> None:
    base = 'name = "s"\nmodel = "servo"\nsamples = 2\nseed = 1\nT = 0.1\nTs = 1e-3\n'
    spec_file = tmp_path / "bad.toml"
    if change.startswith("engine"):
        spec_file.write_text(base + change + '\n[[controller]]\nlaw = "st-ntsmc"\n')
    else:
        spec_file.write_text(base + '[[controller]]\nlaw = "st-ntsmc"\nname = "a"\n' + change + "\n")
    res = CliRunner().invoke(main, ["campaign", str(spec_file), "--db", str(tmp_path / "bad.db")])
    assert res.exit_code == 2, res.output
    assert message in " ".join(res.output.split())
    assert "Traceback" not in res.output
    assert not (tmp_path / "bad.db").exists()
