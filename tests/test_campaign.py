"""Robustness campaigns (ntsmc.campaign, `ntsmc campaign*`): spec validation, sampling, engines, store, summary."""

from __future__ import annotations

import copy
import csv
import json
import math
import os
import signal
import sqlite3
import subprocess
import sys
import time
from contextlib import closing
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner

from ntsmc.campaign import (
    VOLATILE_COLUMNS,
    SpecError,
    Store,
    auto_chunk,
    execute,
    export,
    load_spec,
    parse_spec,
    run_campaign,
    summarize,
)
from ntsmc.campaign.executors import BALANCE_TASKS, SECONDS_PER_STEP, TASK_SECONDS
from ntsmc.campaign.store import RUN_COLUMNS
from ntsmc.cli import main
from ntsmc.metrics import joint_metrics
from ntsmc.plants import ArmParams
from ntsmc.scenarios import Scenario, run

from conftest import SEED

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "campaign.toml"
# The project's closed-loop equivalence tolerance of C vs Python (test_native.LOOP_Q_TOL): a max |e| of
# the two engines differs by at most the largest |Δq| between them.
LOOP_Q_TOL = 1e-9  # rad
# Monte Carlo means of N draws: 5 standard errors, so a correct sampler fails about once in 3.5 million runs.
MC_SIGMAS = 5.0


def spec(**top: Any) -> dict[str, Any]:
    """A small, fast campaign: 0.3 s runs, two controllers, random q0, payload, friction and a random gain."""
    base: dict[str, Any] = {
        "name": "test",
        "samples": 4,
        "seed": SEED,
        "T": 0.3,
        "Ts": 1e-4,
        "scenario": {
            "q0": [{"dist": "uniform", "low": 1.0, "high": 1.6}, 0.3],
            "qdot0": [0.0, {"dist": "normal", "mean": 0.0, "std": 0.1, "low": -0.2, "high": 0.2}],
            "payload": {"dist": "uniform", "low": 0.0, "high": 1.0},
            "friction": {"dist": "choice", "values": [True, False]},
            "plant": {"m1": {"dist": "normal", "mean": 1.0, "std": 0.05, "low": 0.9, "high": 1.1}},
        },
        "controller": [
            {"law": "st-ntsmc", "gains": {"k1": {"dist": "uniform", "low": 8.0, "high": 10.0}}},
            {"law": "c-tsmc", "name": "yu"},
        ],
        "criteria": {"error_tol": 0.05, "error_time": 0.25, "peak_torque": 400.0},
    }
    base.update(top)
    return base


def strip(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows without the columns that record how they were computed (runtime, worker, session, time)."""
    return [{k: v for k, v in r.items() if k not in VOLATILE_COLUMNS} for r in rows]


def rows_of(db: Path) -> list[dict[str, Any]]:
    with Store(db) as st:
        return st.rows()


def flat(text: str) -> str:
    """Console output with rich's line wrapping undone."""
    return " ".join(text.split())


def write_toml(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


SMALL_TOML = """
name = "cli"
samples = 3
seed = 11
T = 0.3
[scenario]
q0 = [{dist = "uniform", low = 1.0, high = 1.6}, 0.3]
payload = {dist = "uniform", low = 0.0, high = 0.5}
[[controller]]
law = "st-ntsmc"
[criteria]
error_tol = 0.05
error_time = 0.25
"""


# --------------------------------------------------------------------------- spec


class TestSpec:
    def test_example_parses_and_round_trips(self) -> None:
        c = load_spec(EXAMPLE)
        assert c.samples == 500 and [x.label for x in c.controllers] == ["ST-NTSMC", "C-TSMC"]
        again = parse_spec(c.to_spec())
        assert again == c and again.spec_hash == c.spec_hash

    def test_hash_ignores_what_does_not_change_a_row(self) -> None:
        h = parse_spec(spec()).spec_hash
        assert parse_spec(spec(samples=40, name="other", description="x")).spec_hash == h
        # writing a default explicitly is the same spec
        s = spec()
        s["scenario"]["disturbance"] = True
        s["scenario"]["friction_scale"] = 1.0
        s["scenario"]["nominal"] = {"m1": 1.0, "l2": 1.0}
        assert parse_spec(s).spec_hash == h

    @pytest.mark.parametrize(
        "change",
        [
            lambda s: s.update(seed=SEED + 1),
            lambda s: s.update(T=0.4),
            lambda s: s["scenario"]["payload"].update(high=1.5),
            lambda s: s["criteria"].update(error_tol=0.01),
            lambda s: s["controller"][1].update(name="yu2"),
            lambda s: s.update(engine="python"),
        ],
    )
    def test_hash_changes_with_what_changes_a_row(self, change: Any) -> None:
        s = spec()
        change(s)
        assert parse_spec(s).spec_hash != parse_spec(spec()).spec_hash

    @pytest.mark.parametrize(
        ("change", "message"),
        [
            (lambda s: s.update(samples=0), "samples must be an integer >= 1"),
            (lambda s: s.update(seed=-1), "seed must be an integer in [0, 2^63)"),
            (lambda s: s.update(engine="gpu"), "engine must be one of native, python"),
            (lambda s: s.update(Ts=0.2), "Ts must be in (0, T/2]"),
            (lambda s: s.update(bogus=1), "unknown key(s) bogus at the top level; allowed: name"),
            (lambda s: s["scenario"].update(q1=1), "unknown key(s) q1 in [scenario]; allowed: q0, qdot0"),
            (lambda s: s["scenario"].update(q0=[1.0]), "scenario.q0 must be a list of two entries"),
            (
                lambda s: s["scenario"].update(payload={"dist": "uniform", "low": -0.5, "high": 1}),
                "scenario.payload (uniform low=-0.5 high=1.0) can take -0.5, outside the allowed [0, inf) kg",
            ),
            (
                lambda s: s["scenario"].update(payload={"dist": "normal", "mean": 0.5, "std": 0.1}),
                "scenario.payload (normal mean=0.5 std=0.1) can take -inf, outside the allowed [0, inf) kg (bound it",
            ),
            (
                lambda s: s["scenario"].update(payload={"dist": "gamma", "k": 2}),
                "scenario.payload.dist must be one of constant",
            ),
            (
                lambda s: s["scenario"].update(payload={"dist": "uniform", "low": 0.0}),
                "scenario.payload: dist = 'uniform' needs high",
            ),
            (
                lambda s: s["scenario"].update(payload={"dist": "uniform", "low": 0, "high": 1, "mean": 2}),
                "takes no mean; it takes high, low",
            ),
            (
                lambda s: s["scenario"].update(payload={"dist": "uniform", "low": 1.0, "high": 1.0}),
                "low must be < high",
            ),
            (
                lambda s: s["scenario"].update(payload={"dist": "normal", "mean": 0, "std": 1, "low": 40, "high": 41}),
                "holds almost none of normal",
            ),
            (lambda s: s["scenario"].update(friction=1), "scenario.friction must be true, false or a choice table"),
            (
                lambda s: s["scenario"].update(friction={"dist": "uniform", "low": 0, "high": 1}),
                "its dist must be constant or choice",
            ),
            (
                lambda s: s["scenario"].update(friction={"dist": "choice", "values": [True, False], "weights": [1]}),
                "weights must be a list of 2 numbers",
            ),
            (
                lambda s: s["scenario"]["plant"].update(m1=0.0),
                "scenario.plant.m1 is 0.0, outside the allowed (0, inf) kg",
            ),
            (
                lambda s: s["scenario"].update(nominal={"m1": {"dist": "uniform", "low": 1, "high": 2}}),
                "scenario.nominal.m1 must be a finite number > 0 (constant",
            ),
            (
                lambda s: s["scenario"].update(disturbance_amplitude=-0.4),
                "scenario.disturbance_amplitude is -0.4, outside the allowed [0, inf) N·m",
            ),
            (
                lambda s: s["scenario"].update(disturbance_frequency={"dist": "uniform", "low": 0.0, "high": 2}),
                "scenario.disturbance_frequency",
            ),
            (lambda s: s.update(controller=[]), "controller must be one or more [[controller]] tables"),
            (lambda s: s.pop("controller"), "needs at least one [[controller]]"),
            (lambda s: s["controller"][0].update(law="pid"), "controller[0].law must be one of st-ntsmc, ntsmc-sign"),
            (lambda s: s["controller"][1].update(name="st-ntsmc"), "a controller named 'st-ntsmc' already exists"),
            (
                lambda s: s["controller"][1].update(gains={"k1": 3}),
                "unknown key(s) k1 in [controller[1].gains]; allowed: beta, eta1",
            ),
            (
                lambda s: s["controller"][0]["gains"].update(alpha={"dist": "uniform", "low": 0.5, "high": 1.5}),
                "controller[0].gains.alpha (uniform low=0.5 high=1.5) can be 1.5: alpha = 1.5 is invalid: alpha "
                "must be in (0, 1)",
            ),
            (
                lambda s: s["controller"][0]["gains"].update(k2={"dist": "normal", "mean": 5, "std": 1}),
                "controller[0].gains.k2 (normal mean=5.0 std=1.0) is unbounded",
            ),
            (
                lambda s: s["controller"][0]["gains"].update(alpha=[0.3, 0.3]),
                "controller[0].gains.alpha is one value for all joints",
            ),
            (
                lambda s: s["controller"][0]["gains"].update(k1=[9.0, 8.0, 7.0]),
                "controller[0].gains.k1 must be a number, a distribution table or two of them",
            ),
            (lambda s: s["controller"][0]["gains"].update(k1=True), "controller[0].gains.k1"),
            (lambda s: s["criteria"].update(error_time=0.3), "criteria.error_time must be < T = 0.3 s"),
            (lambda s: s["criteria"].pop("error_time"), "criteria.error_tol and criteria.error_time go together"),
            (lambda s: s["criteria"].update(peak_torque=-1), "criteria.peak_torque must be in (0, inf)"),
            (lambda s: s["criteria"].update(settle=1), "unknown key(s) settle in [criteria]; allowed: error_tol"),
        ],
    )
    def test_bad_spec_names_the_key_and_what_is_allowed(self, change: Any, message: str) -> None:
        s = copy.deepcopy(spec())
        change(s)
        with pytest.raises(SpecError) as info:
            parse_spec(s)
        assert message in str(info.value)
        assert isinstance(info.value, ValueError)

    def test_python_engine_takes_the_scaled_disturbance(self) -> None:
        s = spec(engine="python")
        s["scenario"]["disturbance_amplitude"] = {"dist": "uniform", "low": 0.0, "high": 1.0}
        s["scenario"]["friction_scale"] = 2.0
        s["controller"][0]["gains"]["k1"] = [9.0, 8.0]  # per joint, in both engines
        c = parse_spec(s)
        assert c.scenario["disturbance_amplitude"].varies

    def test_bad_toml_file(self, tmp_path: Path) -> None:
        with pytest.raises(SpecError, match="is not valid TOML"):
            load_spec(write_toml(tmp_path / "x.toml", "samples = = 3"))
        with pytest.raises(SpecError, match="missing.toml: no such file"):
            load_spec(tmp_path / "missing.toml")


# --------------------------------------------------------------------------- sampling


class TestSampling:
    def test_a_draw_depends_only_on_seed_index_and_variable(self) -> None:
        a, b = parse_spec(spec(samples=3)), parse_spec(spec(samples=50))
        assert a.draw_scenario(2) == b.draw_scenario(2)
        assert a.task(2, "yu") == b.task(2, "yu")
        assert a.draw_scenario(1) != a.draw_scenario(2)
        assert parse_spec(spec(seed=SEED + 1)).draw_scenario(2)["q0_1"] != a.draw_scenario(2)["q0_1"]
        # adding a random variable leaves the draws of the others alone
        s = spec()
        s["scenario"]["qdot0"][0] = {"dist": "uniform", "low": -1.0, "high": 1.0}
        c = parse_spec(s)
        for i in range(5):
            x, y = a.draw_scenario(i), c.draw_scenario(i)
            assert x["qdot0_1"] == 0.0 and y["qdot0_1"] != 0.0
            assert {k: v for k, v in x.items() if k != "qdot0_1"} == {k: v for k, v in y.items() if k != "qdot0_1"}

    def test_distributions(self) -> None:
        n = 4000
        s = spec(samples=n)
        s["scenario"].update(
            {
                "q0": [{"dist": "uniform", "low": 1.0, "high": 2.0}, {"dist": "loguniform", "low": 0.01, "high": 1.0}],
                "qdot0": [{"dist": "normal", "mean": 0.0, "std": 1.0, "low": 0.0}, {"dist": "constant", "value": 0.5}],
                "friction": {"dist": "choice", "values": [True, False], "weights": [3.0, 1.0]},
            }
        )
        c = parse_spec(s)
        draws = [c.draw_scenario(i) for i in range(n)]
        u = np.array([d["q0_1"] for d in draws])
        lu = np.log10([d["q0_2"] for d in draws])
        tn = np.array([d["qdot0_1"] for d in draws])
        fr = np.array([d["friction"] for d in draws], dtype=float)
        assert u.min() >= 1.0 and u.max() <= 2.0 and lu.min() >= -2.0 and lu.max() <= 0.0 and tn.min() >= 0.0
        assert {d["qdot0_2"] for d in draws} == {0.5}
        se = 1.0 / math.sqrt(n)
        assert abs(u.mean() - 1.5) <= MC_SIGMAS * se * math.sqrt(1 / 12)
        assert abs(lu.mean() - (-1.0)) <= MC_SIGMAS * se * 2 * math.sqrt(1 / 12)
        # half-normal: mean sqrt(2/pi), variance 1 - 2/pi
        assert abs(tn.mean() - math.sqrt(2 / math.pi)) <= MC_SIGMAS * se * math.sqrt(1 - 2 / math.pi)
        assert abs(fr.mean() - 0.75) <= MC_SIGMAS * se * math.sqrt(0.75 * 0.25)


# --------------------------------------------------------------------------- one run


class TestRun:
    def test_row_is_the_closed_loop_of_its_inputs(self) -> None:
        c = parse_spec(spec())
        row = execute(c.task(1, "st-ntsmc"))
        x, gains = c.draw_scenario(1), c.task(1, "st-ntsmc")["gains"]
        assert row["payload"] == x["payload"] > 0 and json.loads(row["gains"]) == gains
        # rebuilt by hand: the payload sits on the true m2, the nominal model stays at m = l = 1
        sc = Scenario(
            name="check",
            plant=ArmParams(m1=x["m1"], m2=1.0 + x["payload"]),
            nominal=ArmParams(),
            friction=x["friction"],
            disturbance=True,
            q0=(x["q0_1"], x["q0_2"]),
            qdot0=(x["qdot0_1"], x["qdot0_2"]),
            T=0.3,
        )
        res = run(sc, "st-ntsmc", gains)
        jm = joint_metrics(res, window_start=0.15)
        for j in ("q1", "q2"):  # the row's vectorised metrics are joint_metrics' values exactly
            for m in ("rms_error", "iae", "peak_torque", "control_effort", "chattering_index"):
                assert row[f"{m}_{j}"] == jm[j][m]
        after = res.t >= 0.25 - 1e-12
        assert row["max_error"] == float(np.max(np.abs(res.e[after])))
        assert row["peak_torque"] == max(jm[j]["peak_torque"] for j in ("q1", "q2"))
        assert row["pass_error"] == int(row["max_error"] <= 0.05)
        assert row["pass_torque"] == int(row["peak_torque"] <= 400.0)
        assert row["passed"] == row["pass_error"] * row["pass_torque"]
        assert row["pass_rms"] is None and row["status"] == "ok"

    def test_payload_reaches_the_plant(self) -> None:
        heavy, light = spec(), spec()
        heavy["scenario"]["payload"], light["scenario"]["payload"] = 2.0, 0.0
        a, b = execute(parse_spec(heavy).task(0, "yu")), execute(parse_spec(light).task(0, "yu"))
        # (the peak torque is at t = 0, computed from the nominal model alone: the same for both)
        assert a["control_effort_q1"] != b["control_effort_q1"] and a["max_error"] != b["max_error"]

    @pytest.mark.parametrize(
        "scaled",
        [
            {},
            {
                "friction_scale": {"dist": "uniform", "low": 0.5, "high": 2.0},
                "disturbance_amplitude": {"dist": "uniform", "low": 0.0, "high": 1.0},
                "disturbance_frequency": 3.0,
            },
        ],
    )
    def test_engines_agree_with_49_as_printed_and_scaled(self, scaled: dict) -> None:
        s = spec(T=0.05)
        s["scenario"].update(scaled)
        s["criteria"] = {}
        c_nat, c_py = parse_spec(s), parse_spec({**s, "engine": "python"})
        for label in ("st-ntsmc", "yu"):
            a, b = execute(c_nat.task(0, label)), execute(c_py.task(0, label))
            assert c_nat.task(0, label)["inputs"] == c_py.task(0, label)["inputs"]
            assert abs(a["max_error"] - b["max_error"]) <= LOOP_Q_TOL

    def test_python_engine_applies_the_scaled_disturbance(self) -> None:
        def row(**scenario: Any) -> dict[str, Any]:
            s = spec(T=0.05, engine="python")
            s["scenario"].update(scenario)
            s["criteria"] = {}
            return {k: v for k, v in execute(parse_spec(s).task(0, "st-ntsmc")).items() if k.endswith(("_q1", "_q2"))}

        off, zero = row(disturbance=False), row(disturbance_amplitude=0.0)
        assert zero == off  # A = 0 adds exactly nothing
        assert row(disturbance_amplitude=2.0) != row() != off
        assert row(disturbance_frequency=3.0) != row()

    @pytest.mark.parametrize("engine", ["native", "python"])
    def test_divergence_is_a_failed_row(self, engine: str) -> None:
        # C-TSMC sampled at 10 ms with a 5 kg payload blows up within 0.2 s
        c = parse_spec(
            {
                "samples": 1,
                "seed": 1,
                "T": 1.0,
                "Ts": 0.01,
                "engine": engine,
                "controller": [{"law": "c-tsmc"}],
                "scenario": {"payload": 5.0},
            }
        )
        row = execute(c.task(0, "c-tsmc"))
        assert row["status"] == "diverged" and row["passed"] == 0 and row["max_error"] is None

    def test_divergence_tops_the_worst_cases(self, tmp_path: Path) -> None:
        s = {
            "samples": 2,
            "seed": 1,
            "T": 1.0,
            "Ts": 0.01,
            "controller": [{"law": "c-tsmc"}],
            "scenario": {"payload": {"dist": "choice", "values": [0.0, 5.0]}},
        }
        run_campaign(parse_spec(s), tmp_path / "d.db", workers=1)
        summ = summarize(tmp_path / "d.db", out_dir=tmp_path / "sum", plots=False)
        statuses = sorted(r["status"] for r in rows_of(tmp_path / "d.db"))
        worst = summ["worst"]["c-tsmc"]
        assert worst[0]["status"] == "diverged" and worst[0]["severity"] is None
        assert summ["controllers"]["c-tsmc"]["diverged"] == statuses.count("diverged") >= 1
        json.loads((tmp_path / "sum" / "summary.json").read_text(), parse_constant=lambda c: pytest.fail(c))


# --------------------------------------------------------------------------- engines and store


class TestEngines:
    def test_serial_pool_and_dask_store_identical_rows(self, tmp_path: Path) -> None:
        from distributed import Client, LocalCluster

        c = parse_spec(spec(samples=5))
        a = run_campaign(c, tmp_path / "serial.db", workers=1)
        b = run_campaign(c, tmp_path / "pool.db", workers=2, chunk=3)  # 4 tasks: 3 + 3 + 3 + 1 runs
        # in-process cluster: no sockets, threads run the C core in parallel (ctypes drops the GIL)
        with (
            LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cluster,
            Client(cluster) as client,
        ):
            d = run_campaign(c, tmp_path / "dask.db", client=client)
        assert (a.executor, b.executor) == ("serial", "process-pool") and d.executor.startswith("dask")
        assert (b.chunk, d.chunk) == (3, 1)  # 10 runs on 2 workers: too few to batch (BALANCE_TASKS each)
        rows = [rows_of(tmp_path / f"{n}.db") for n in ("serial", "pool", "dask")]
        assert len(rows[0]) == c.n_runs == 10
        assert strip(rows[0]) == strip(rows[1]) == strip(rows[2])
        assert all(not r["worker"].endswith(f":{os.getpid()}") for r in rows[1])  # ran in the pool's processes

    @pytest.mark.parametrize("chunk", [1, 4, None])
    def test_chunking_changes_no_row(self, tmp_path: Path, chunk: int | None) -> None:
        c = parse_spec(spec(samples=9))
        ref = run_campaign(c, tmp_path / "serial.db", workers=1)
        seen: list[int] = []
        res = run_campaign(c, tmp_path / "pool.db", workers=2, chunk=chunk, progress=lambda d, t, r: seen.append(d))
        assert res.chunk == (chunk or auto_chunk(c, c.n_runs, 2, "pool")) and res.completed == ref.completed == 18
        assert seen == list(range(19))  # progress after every stored row, chunked or not
        assert strip(rows_of(tmp_path / "pool.db")) == strip(rows_of(tmp_path / "serial.db"))
        assert all(not r["worker"].endswith(f":{os.getpid()}") for r in rows_of(tmp_path / "pool.db"))

    def test_auto_chunk(self) -> None:
        ten_s = load_spec(EXAMPLE)  # 10 s at Ts = 1e-4, native: about 0.04 s a run
        per_run = 1e5 * SECONDS_PER_STEP["native"]
        assert auto_chunk(ten_s, 1000, 2, "pool") == int(TASK_SECONDS["pool"] / per_run)
        assert auto_chunk(ten_s, 1000, 2, "dask") == int(TASK_SECONDS["dask"] / per_run)
        assert auto_chunk(ten_s, 48, 2, "dask") == 48 // (BALANCE_TASKS * 2)  # every worker gets 8 tasks
        assert auto_chunk(ten_s, 10, 2, "dask") == 1
        python = parse_spec({**ten_s.to_spec(), "engine": "python"})  # about 10 s a run: one run per task
        assert auto_chunk(python, 1000, 2, "dask") == 1
        fine = parse_spec({**ten_s.to_spec(), "h": 2.5e-5})  # 4 plant steps per sample: a quarter of the runs
        assert auto_chunk(fine, 1000, 2, "dask") == int(TASK_SECONDS["dask"] / (4 * per_run))

    def test_a_bad_chunk_is_refused(self, tmp_path: Path) -> None:
        with pytest.raises(ValueError, match="chunk must be an integer >= 1"):
            run_campaign(parse_spec(spec()), tmp_path / "c.db", workers=2, chunk=0)
        spec_file = write_toml(tmp_path / "c.toml", SMALL_TOML)
        db = tmp_path / "d.db"
        r = CliRunner().invoke(main, ["campaign", "run", str(spec_file), "--db", str(db), "--chunk", "0"])
        assert r.exit_code == 2 and "--chunk" in r.output and "Traceback" not in r.output
        assert not db.exists()

    def test_scheduler_address(self, tmp_path: Path) -> None:
        from distributed import LocalCluster

        c = parse_spec(spec(samples=2))
        with LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
        ) as cluster:
            res = run_campaign(c, tmp_path / "d.db", scheduler=cluster.scheduler_address)
        assert res.executor == f"dask {cluster.scheduler_address}" and res.completed == 4
        run_campaign(c, tmp_path / "s.db", workers=1)
        assert strip(rows_of(tmp_path / "d.db")) == strip(rows_of(tmp_path / "s.db"))

    def test_resume_and_extend(self, tmp_path: Path) -> None:
        db = tmp_path / "r.db"
        c = parse_spec(spec(samples=4))
        first = run_campaign(c, db, workers=1, limit=3)
        assert (first.completed, first.skipped) == (3, 0)
        second = run_campaign(c, db, workers=1)
        assert (second.completed, second.skipped, second.total) == (5, 3, 8)
        third = run_campaign(parse_spec(spec(samples=6)), db, workers=1)  # more samples: same campaign
        assert (third.completed, third.skipped) == (4, 8) and third.spec_hash == first.spec_hash
        with Store(db) as st:
            rows = st.rows()
            assert [
                r["session"]
                for r in rows
                if (r["sample"], r["controller"]) in {(0, "st-ntsmc"), (0, "yu"), (1, "st-ntsmc")}
            ] == [1, 1, 1]
            assert len(rows) == 12
            with pytest.raises(sqlite3.IntegrityError):  # a stored run is never replaced
                st.add(rows[0], session=99)
        fresh = run_campaign(parse_spec(spec(samples=6)), tmp_path / "fresh.db", workers=1)
        assert fresh.completed == 12 and strip(rows_of(db)) == strip(rows_of(tmp_path / "fresh.db"))

    @pytest.mark.parametrize("workers", [1, 2])
    def test_killed_campaign_restarts_without_rerunning(self, tmp_path: Path, workers: int) -> None:
        import psutil

        samples = 100
        spec_file = write_toml(
            tmp_path / "kill.toml",
            SMALL_TOML.replace("samples = 3", f"samples = {samples}").replace("T = 0.3", "T = 1.0"),
        )
        db = tmp_path / "kill.db"
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "ntsmc",
                "campaign",
                str(spec_file),
                "--db",
                str(db),
                "--workers",
                str(workers),
                "--no-summary",
            ],
            cwd=tmp_path,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        try:
            deadline = time.monotonic() + 60
            stored = 0
            while stored < 10:
                assert proc.poll() is None, "the campaign ended before it could be killed"
                assert time.monotonic() < deadline, "the campaign stored nothing in 60 s"
                time.sleep(0.02)
                if db.exists():
                    try:
                        with closing(sqlite3.connect(db)) as conn:
                            stored = conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
                    except sqlite3.OperationalError:  # the schema is not written yet
                        pass
            pool = psutil.Process(proc.pid).children()
            assert len(pool) == (workers if workers > 1 else 0)
            os.kill(proc.pid, signal.SIGKILL)  # the campaign process only: its pool must follow by itself
            proc.wait(timeout=30)
            _, alive = psutil.wait_procs(pool, timeout=10)
            assert not alive, f"pool processes outlived the campaign: {alive}"
        finally:
            try:
                os.killpg(proc.pid, signal.SIGKILL)  # whatever is left of the session this test started
            except ProcessLookupError:
                pass
            proc.wait(timeout=30)
        assert proc.returncode == -signal.SIGKILL
        before = {(r["sample"], r["controller"]): r for r in rows_of(db)}
        assert 10 <= len(before) < samples
        res = run_campaign(load_spec(spec_file), db, workers=1)
        after = rows_of(db)
        assert (res.skipped, res.completed) == (len(before), samples - len(before))
        assert len(after) == samples and len({(r["sample"], r["controller"]) for r in after}) == samples
        for r in after:
            key = (r["sample"], r["controller"])
            if key in before:
                assert r == before[key]  # untouched: same session, same finish time
            else:
                assert r["session"] == res.session
        with closing(sqlite3.connect(db)) as conn:
            (killed_finished,) = conn.execute("SELECT finished FROM sessions WHERE session = 1").fetchone()
        assert killed_finished is None  # the killed session never ended cleanly


# --------------------------------------------------------------------------- export, summary, CLI


@pytest.fixture(scope="module")
def small_db(tmp_path_factory: pytest.TempPathFactory) -> Path:
    db = tmp_path_factory.mktemp("campaign") / "small.db"
    run_campaign(parse_spec(spec(samples=6)), db, workers=1)
    return db


def test_export_csv_and_parquet(small_db: Path, tmp_path: Path) -> None:
    import pyarrow.parquet as pq

    res = export(small_db, csv=tmp_path / "r.csv", parquet=tmp_path / "r.parquet")
    rows = rows_of(small_db)
    assert res["rows"] == len(rows) == 12
    with open(tmp_path / "r.csv") as fh:
        got = list(csv.DictReader(fh))
    table = pq.read_table(tmp_path / "r.parquet").to_pydict()
    for i, r in enumerate(rows):
        assert float(got[i]["max_error"]) == r["max_error"] == table["max_error"][i]  # full precision
        assert got[i]["controller"] == r["controller"] == table["controller"][i]
        k1 = json.loads(r["gains"]).get("k1")
        assert table["gain_k1"][i] == k1 and (got[i]["gain_k1"] == "" if k1 is None else float(got[i]["gain_k1"]) == k1)
    assert set(table) >= {"q0_1", "payload", "friction", "passed", "runtime_s", "gain_k1"}


def test_summary(small_db: Path, tmp_path: Path) -> None:
    out = tmp_path / "sum"
    s = summarize(small_db, out_dir=out, worst=2)
    rows = rows_of(small_db)
    for label in ("st-ntsmc", "yu"):
        rs = [r for r in rows if r["controller"] == label]
        assert s["controllers"][label]["runs"] == 6
        assert s["controllers"][label]["pass_rate"] == sum(r["passed"] for r in rs) / 6
        cases = s["worst"][label]
        assert len(cases) == 2 and cases[0]["severity"] >= cases[1]["severity"]
        # the worst is the run furthest beyond its limits, error 0.05 rad and torque 400 N·m
        worst = max(rs, key=lambda r: max(r["max_error"] / 0.05, r["peak_torque"] / 400.0))
        assert cases[0]["sample"] == worst["sample"] and cases[0]["inputs"]["payload"] == worst["payload"]
    assert sorted(s["varying_inputs"]) == ["friction", "m1", "payload", "q0_1", "qdot0_2"]
    for f in s["figures"]:
        assert Path(f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(s["figures"]) == 2
    md = (out / "summary.md").read_text()
    assert "| st-ntsmc | 6 |" in md and "ntsmc campaign rerun" in md
    assert json.loads((out / "summary.json").read_text())["spec_hash"] == s["spec_hash"]


def test_worst_case_commands_reproduce_the_row(small_db: Path, tmp_path: Path) -> None:
    import shlex

    s = summarize(small_db, out_dir=tmp_path / "sum", worst=1, plots=False)
    case = s["worst"]["yu"][0]
    stored = next(r for r in rows_of(small_db) if r["sample"] == case["sample"] and r["controller"] == "yu")
    # the exact re-run from the stored spec
    res = CliRunner().invoke(main, shlex.split(case["rerun_command"])[1:] + ["--out", str(tmp_path / "re.csv")])
    assert res.exit_code == 0, res.output
    assert "identical to the stored row" in flat(res.output)
    again = json.loads((tmp_path / "re.metrics.json").read_text())
    assert again["max_error"] == stored["max_error"] and again["payload"] == stored["payload"]
    assert (tmp_path / "re.csv").read_text().startswith("t,q1,q2,")
    # `ntsmc simulate` with the written config is the same run: the drawn m1 is in its [scenario.plant]
    res = CliRunner().invoke(main, shlex.split(case["simulate_command"])[1:])
    assert res.exit_code == 0, res.output
    metrics = json.loads(Path(case["config"]).with_suffix(".metrics.json").read_text())[case["law"]]
    for j in ("q1", "q2"):
        for m in ("rms_error", "peak_torque", "control_effort"):
            assert metrics[j][m] == stored[f"{m}_{j}"]  # same C loop, same inputs: bit for bit


def test_simulate_command_is_exact_when_expressible(tmp_path: Path) -> None:
    import shlex

    s = spec(samples=2)
    del s["scenario"]["plant"]
    db = tmp_path / "x.db"
    run_campaign(parse_spec(s), db, workers=1)
    summ = summarize(db, out_dir=tmp_path / "sum", worst=1, plots=False)
    case = summ["worst"]["st-ntsmc"][0]
    res = CliRunner().invoke(main, shlex.split(case["simulate_command"])[1:])
    assert res.exit_code == 0, res.output
    metrics = json.loads(Path(case["config"]).with_suffix(".metrics.json").read_text())["st-ntsmc"]
    stored = next(r for r in rows_of(db) if r["sample"] == case["sample"] and r["controller"] == "st-ntsmc")
    for j in ("q1", "q2"):
        for m in ("rms_error", "peak_torque", "control_effort"):
            assert metrics[j][m] == stored[f"{m}_{j}"]  # same C loop, same inputs: bit for bit


def test_cli(tmp_path: Path) -> None:
    spec_file = write_toml(tmp_path / "cli.toml", SMALL_TOML)
    res = CliRunner().invoke(main, ["campaign", str(spec_file), "--db", str(tmp_path / "cli.db"), "--workers", "1"])
    assert res.exit_code == 0, res.output
    assert "3 runs stored" in flat(res.output) and (tmp_path / "cli_summary" / "summary.md").is_file()
    res = CliRunner().invoke(main, ["campaign", str(spec_file), "--db", str(tmp_path / "cli.db"), "--no-summary"])
    assert res.exit_code == 0 and "0 runs stored" in flat(res.output) and "(3 were already there)" in flat(res.output)
    res = CliRunner().invoke(main, ["campaign-export", str(tmp_path / "cli.db"), "--csv", str(tmp_path / "o.csv")])
    assert res.exit_code == 0 and len((tmp_path / "o.csv").read_text().splitlines()) == 4
    res = CliRunner().invoke(main, ["campaign-summary", str(tmp_path / "cli.db"), "--out", str(tmp_path / "s")])
    assert res.exit_code == 0 and (tmp_path / "s" / "distributions.png").is_file()
    bad = write_toml(tmp_path / "bad.toml", SMALL_TOML.replace("T = 0.3", "T = 0.3\nTs = 0"))
    res = CliRunner().invoke(main, ["campaign", str(bad), "--db", str(tmp_path / "bad.db")])
    assert res.exit_code == 2 and "Ts must be in (0, T/2]" in flat(res.output)
    assert not (tmp_path / "bad.db").exists()


def test_a_database_made_before_sign_reversals_gets_its_columns(tmp_path: Path) -> None:
    db = tmp_path / "old.db"
    old = [(n, t) for n, t in RUN_COLUMNS if not n.startswith("sign_reversals")]
    with sqlite3.connect(db) as conn:
        conn.execute(f"CREATE TABLE runs ({', '.join(f'{n} {t}' for n, t in old)})")
        conn.execute(
            "CREATE TABLE campaigns (spec_hash TEXT PRIMARY KEY, name TEXT, spec TEXT NOT NULL, created TEXT, "
            "updated TEXT)"
        )
    with Store(db) as store:
        cols = {c[1] for c in store.conn.execute("PRAGMA table_info(runs)")}
    assert {"sign_reversals_q1", "sign_reversals_q2"} <= cols


def _slow_rows(tasks: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """A stand-in for executors.execute_chunk in the pool's workers (forked: they see the patched module)."""
    time.sleep(0.05)
    return tasks


def _exited_within(workers: list[Any], timeout: float) -> bool:
    """Whether every process has exited within timeout, read from their sentinels (the pool's own thread may
    reap them first, and is_alive in the thread that loses that race reads a live process that is gone)."""
    from multiprocessing.connection import wait

    pending = {w.sentinel for w in workers}
    deadline = time.monotonic() + timeout
    while pending and (left := deadline - time.monotonic()) > 0:
        pending.difference_update(wait(list(pending), timeout=left))
    return not pending


def _stubborn_rows(tasks: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """A worker that ignores SIGTERM (as one with an inherited handler could); from the third run on it runs
    for STUBBORN_SECONDS."""
    import signal

    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    time.sleep(STUBBORN_SECONDS if tasks[0]["run"] >= 2 else 0.01)
    return tasks


STUBBORN_SECONDS = 60.0


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the forked workers see the patched module")
def test_a_worker_that_ignores_the_stop_is_killed_after_the_grace_period(monkeypatch: pytest.MonkeyPatch) -> None:
    """A worker that survives the pool's SIGTERM inside a long chunk is killed once the grace period has passed:
    none outlives the stop, whatever signal handler it runs."""
    import multiprocessing as mp

    from ntsmc.campaign import executors

    monkeypatch.setattr(executors, "execute_chunk", _stubborn_rows)
    monkeypatch.setattr(executors, "STOP_GRACE_SECONDS", 0.5)
    rows = executors._iter_pool(iter([{"run": k} for k in range(1000)]), 2, 1)
    next(rows)
    next(rows)  # both workers have run a chunk (both ignore SIGTERM now) and take the long ones
    time.sleep(0.3)
    workers = mp.active_children()
    assert len(workers) == 2
    t0 = time.monotonic()
    rows.close()
    # exited (read from the sentinels) long before the chunks' STUBBORN_SECONDS: killed, since SIGTERM is ignored
    assert _exited_within(workers, 10.0), workers
    assert time.monotonic() - t0 < STUBBORN_SECONDS / 2


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the forked workers see the patched module")
@pytest.mark.parametrize("how", ["close", "interrupt"])
def test_an_interrupted_pool_stops_its_workers_at_once(monkeypatch: pytest.MonkeyPatch, how: str) -> None:
    """A campaign or a tune interrupted while its pool runs (Ctrl-C in the loop that stores the rows, or the loop
    stopping early) leaves no worker process behind, and the interrupt reaches the caller: the workers are
    terminated, not waited for (an interrupt inside the executor's bookkeeping could leave idle workers that the
    interpreter waits for at exit forever)."""
    import multiprocessing as mp

    from ntsmc.campaign import executors

    monkeypatch.setattr(executors, "execute_chunk", _slow_rows)
    rows = executors._iter_pool(iter([{"run": k} for k in range(1000)]), 2, 1)
    assert next(rows) in ([{"run": 0}], [{"run": 1}], [{"run": 2}], [{"run": 3}])  # the first window's chunks
    workers = mp.active_children()
    assert len(workers) == 2
    if how == "close":
        rows.close()
    else:
        with pytest.raises(KeyboardInterrupt):
            rows.throw(KeyboardInterrupt())
    # within the stop's grace period plus a margin for a loaded machine, far less than the 1000 chunks of
    # 0.05 s a wait for them would take
    assert _exited_within(workers, executors.STOP_GRACE_SECONDS + 5.0), workers
