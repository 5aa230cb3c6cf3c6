"""ntsmc.gains and `ntsmc gains check|design`: hand-derived values, margins, validation, exit codes."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from ntsmc import gains as G
from ntsmc.cli import main

from conftest import SEED

EXACT = 1e-12  # closed forms of a few roundings
K1, K2 = 9.0, 5.0  # Table 1
DELTA_MAX_TABLE1 = 0.20809658632325165  # (−425 + √193585)/72, pinned: a change here changes every certificate


# --------------------------------------------------------------- (34), (41)
def test_delta_max_of_table1_by_hand() -> None:
    assert G.delta_max_34(K1, K2) == pytest.approx((-425 + math.sqrt(193585)) / 72, rel=EXACT)
    assert G.delta_max_34(K1, K2) == pytest.approx(DELTA_MAX_TABLE1, rel=EXACT)
    assert G.k2_min_34(K1, G.delta_max_34(K1, K2)) == pytest.approx(K2, rel=EXACT)


def test_k2_min_by_hand() -> None:
    # k1 = 9, δ = 0.2: 9·0.2·(45 + 0.8)/(2·8.6) = 82.44/17.2
    assert G.k2_min_34(9.0, 0.2) == pytest.approx(82.44 / 17.2, rel=EXACT)
    assert G.k2_min_34(1.0, 0.5) == math.inf  # k1 ≤ 2δ: no k2 works


def test_q41_positive_definite_iff_34() -> None:
    rng = np.random.default_rng(SEED)
    for _ in range(5000):
        k1, k2 = 10.0 ** rng.uniform(-1, 2, 2)
        d = k1 * 10.0 ** rng.uniform(-3, 0.3)
        lam = np.linalg.eigvalsh(G.q_matrix_41(k1, k2, d))
        if abs(lam[0]) < 1e-9 * abs(lam[1]):
            continue
        assert (lam[0] > 0) == G.condition_34(k1, k2, d).passes


def test_condition_34_margin_sign_and_joints() -> None:
    c = G.condition_34(K1, K2, 0.2)
    assert c.passes and c.worst_margin == pytest.approx(DELTA_MAX_TABLE1 - 0.2, rel=EXACT)
    c = G.condition_34([9.0, 9.0], [5.0, 1.0], 0.2)
    assert not c.passes and c.margin[0] > 0 > c.margin[1]
    d = c.to_dict()
    assert d["passed"] is False and len(d["margin"]) == 2
    json.dumps(d, allow_nan=False)


def test_lyapunov_q_is_q1_without_perturbation() -> None:
    # −(AᵀP + PA) at r = 0 is Q₁ of (39): (k₁/2)[[k₁² + 2k₂, −k₁], [−k₁, 1]]
    Q1 = 4.5 * np.array([[91.0, -9.0], [-9.0, 1.0]])
    assert G.lyapunov_q(K1, K2) == pytest.approx(Q1, rel=EXACT)


def test_exact_delta_of_p36_by_hand() -> None:
    assert G.delta_max_p36(K1, K2) == pytest.approx((-80 + math.sqrt(19360)) / 18, rel=EXACT)
    d = G.delta_max_p36(K1, K2)
    for r, sign in ((d * (1 - 1e-9), 1), (d * (1 + 1e-9), -1)):
        lam = np.linalg.eigvalsh(G.lyapunov_q(K1, K2, r, 0.0))[0]
        assert np.sign(lam) == sign


def test_kappa_and_time_bound_by_hand() -> None:
    P = G.p_matrix_36(K1, K2)
    Q = G.q_matrix_41(K1, K2, 0.1)
    lp, lq = np.linalg.eigvalsh(P), np.linalg.eigvalsh(Q)
    assert G.theorem9_kappa(K1, K2, 0.1) == pytest.approx(math.sqrt(lp[0]) * lq[0] / lp[1], rel=EXACT)
    assert G.theorem9_kappa(K1, K2, 0.1, sharp=True) == pytest.approx(lq[0] / math.sqrt(lp[1]), rel=EXACT)
    # ξ(0) = (1, 0): V(0) = P₁₁ = 50.5
    assert G.theorem9_time_bound(1.0, 0.0, K1, K2, 0.1) == pytest.approx(
        2 * math.sqrt(50.5) / G.theorem9_kappa(K1, K2, 0.1), rel=EXACT
    )
    assert G.theorem9_time_bound(1.0, 0.0, K1, K2, 0.3) == math.inf  # (34) fails: no bound


# ------------------------------------------------------------- Theorem 4 / 7
def test_theorem4_bound_by_hand() -> None:
    # c = 2·0.3·12 = 7.2, b = 2^0.7·0.3·10, V(0) = 0.17
    b = 2**0.7 * 3.0
    T = G.theorem4_time_bound([0.3, -0.5], 0.3, 12.0, 10.0, 3.0)
    assert T == pytest.approx(math.log1p(4.2 * 0.17**0.3 / b) / 4.2, rel=EXACT)
    assert G.theorem4_time_bound([0.0, 0.0], 0.3, 12.0, 10.0, 3.0) == 0.0


def test_theorem4_bound_below_and_above_the_threshold() -> None:
    c, b = G.theorem4_rates(0.25, 1.0, 2.0)  # c = 0.5 < λ = 3
    y_thr = b / (3.0 - c)
    e_thr = math.sqrt(2 * y_thr**4)
    assert math.isfinite(G.theorem4_time_bound([0.9 * e_thr], 0.25, 1.0, 2.0, 3.0))
    assert G.theorem4_time_bound([1.1 * e_thr], 0.25, 1.0, 2.0, 3.0) == math.inf
    # c = λ: the limit V^α(0)/b, continuous from both sides
    a = 0.25
    lam = 2 * a * 6.0
    at = G.theorem4_time_bound([0.1], a, 6.0, 2.0, lam)
    assert at == pytest.approx((0.005**a) / G.theorem4_rates(a, 6.0, 2.0)[1], rel=1e-9)
    assert G.theorem4_time_bound([0.1], a, 6.0, 2.0, lam * (1 + 1e-6)) == pytest.approx(at, rel=1e-5)


def test_printed_6_is_satisfied_by_every_large_T() -> None:
    # RHS(T) − T grows like λT/(c − λ): any large T satisfies (6), so it bounds nothing
    gap = [G.theorem4_printed_rhs(T, [0.3, -0.5], 0.3, 12.0, 10.0, 3.0) - T for T in (0.0, 1.0, 10.0, 100.0)]
    assert all(g > 0 for g in gap) and gap[-1] > gap[-2] > gap[-3]


def test_theorem7_uses_lambda_min_of_eta() -> None:
    c = G.condition_theorem7([15.0, 5.0], 4.0)
    assert c.passes and c.margin == (11.0, 1.0)
    assert not G.condition_theorem7([15.0, 5.0], 5.0).passes
    assert G.theorem7_reaching_bound([1.0, 1.0], [15.0, 5.0], 4.0) == pytest.approx(math.sqrt(2), rel=EXACT)
    assert G.theorem7_reaching_bound([1.0], 3.0, 3.0) == math.inf


# ---------------------------------------------------------------- Lipschitz
def test_lipschitz_delta2_max_by_hand() -> None:
    # δ₁ = 0: k₂ = 3δ₂ + 2δ₂²/k₁² ⟹ δ₂ = 2k₂/(3 + √(9 + 8k₂/k₁²))
    d2 = G.delta2_max_lipschitz(K1, K2)
    assert d2 == pytest.approx(10 / (3 + math.sqrt(9 + 40 / 81)), rel=EXACT)
    assert G.k2_min_lipschitz(K1, 0.0, d2) == pytest.approx(K2, rel=EXACT)
    # with δ₁ > 0 the quadratic root still sits on the boundary
    d2 = G.delta2_max_lipschitz(K1, 20.0, 0.5)
    assert G.k2_min_lipschitz(K1, 0.5, d2) == pytest.approx(20.0, rel=1e-10)
    assert G.delta2_max_lipschitz(1.0, 5.0, 0.5) == 0.0  # k1 ≤ 2δ1


def test_lipschitz_exact_is_weaker_and_on_its_boundary() -> None:
    d2 = G.delta2_max_exact(K1, K2)
    assert d2 == pytest.approx(4.5, rel=1e-12)  # k₂ = δ₂ + 2δ₂²/k₁²: 40.5(5 − δ₂) = δ₂²
    assert (
        G.lipschitz_exact_min_eig(K1, K2, 0.0, d2 * (1 - 1e-9))
        > 0
        > G.lipschitz_exact_min_eig(K1, K2, 0.0, d2 * (1 + 1e-9))
    )
    assert d2 > G.delta2_max_lipschitz(K1, K2)


def test_condition_lipschitz_margin() -> None:
    c = G.condition_lipschitz(K1, K2, 0.0, 1.0)
    assert c.passes and c.worst_margin == pytest.approx(G.delta2_max_lipschitz(K1, K2) - 1.0, rel=EXACT)
    assert not G.condition_lipschitz(K1, K2, 0.0, 2.0).passes


# ------------------------------------------------------------------- design
@pytest.mark.parametrize("delta", [0.01, 0.2, 3.0])
def test_recommend_34_certifies_the_inflated_bound(delta: float) -> None:
    k1, k2 = G.recommend_34(delta, safety=0.2)
    assert G.condition_34(k1, k2, delta).passes
    assert G.delta_max_34(k1, k2) == pytest.approx(1.2 * delta, rel=1e-10)
    # the recommended k1 minimises k2 on the boundary: neighbours need a larger k2
    assert G.k2_min_34(k1 * 1.01, 1.2 * delta) > k2 < G.k2_min_34(k1 * 0.99, 1.2 * delta)


@pytest.mark.parametrize("d1,d2", [(0.0, 1.0), (0.3, 2.0), (1.0, 0.0)])
def test_recommend_lipschitz_passes(d1: float, d2: float) -> None:
    k1, k2 = G.recommend_lipschitz(d1, d2, safety=0.2)
    assert G.condition_lipschitz(k1, k2, d1, d2).passes
    assert not G.condition_lipschitz(k1, k2, 1.3 * d1, 1.3 * d2).passes


# --------------------------------------------------------------- validation
@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: G.condition_34(-1.0, 5.0, 0.1), "k1"),
        (lambda: G.condition_34(9.0, 5.0, 0.0), "delta"),
        (lambda: G.condition_theorem4(1.5, 12.0, 3.0), "alpha"),
        (lambda: G.condition_theorem4(0.3, 12.0, -3.0), "lambda"),
        (lambda: G.condition_theorem7(15.0, -1.0), "dbar"),
        (lambda: G.condition_34([9.0, 9.0, 9.0], [5.0, 5.0], 0.1), "per-joint"),
        (lambda: G.evaluate({"kk1": 3}), "unknown key"),
        (lambda: G.evaluate({"lam": 3}), "λ is spelled lambda"),
        (lambda: G.evaluate({}), "no condition can be evaluated"),
        (lambda: G.evaluate({"k1": 9, "k2": 5}), "no condition can be evaluated"),
        (lambda: G.evaluate({"k1": [9, 9, 9], "k2": 5, "delta": 0.2}, joints=2), "k1 has 3 values; give one or 2"),
        (
            lambda: G.evaluate({"k1": 9, "k2": 5, "alpha": 0.3, "beta1": 12, "lambda": 3}, require=["34"]),
            "theorem9-34 needs k1, k2 and delta",
        ),
        (lambda: G.evaluate({"k1": 9, "k2": 1e308, "delta": 1e-308}), "not a finite number"),
    ],
)
def test_bad_values_name_the_parameter(call, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        call()


def test_evaluate_applies_what_it_can() -> None:
    r = G.evaluate({"k1": 9, "k2": 5, "alpha": 0.3, "beta1": [12, 12], "lambda": 3})
    assert [c["id"] for c in r["conditions"]] == ["theorem4"] and r["evaluated"] == ["theorem4"]
    assert r["certificates"]["delta_max_34"] == [pytest.approx(DELTA_MAX_TABLE1, rel=EXACT)]
    assert r["passed"]


# ----------------------------------------------------------------------- CLI
def run(*args: str) -> tuple[int, str]:
    res = CliRunner().invoke(main, ["gains", *args])
    return res.exit_code, res.output


def test_check_exit_codes() -> None:
    assert run("check", "--k1", "9", "--k2", "5", "--delta", "0.2")[0] == 0
    code, out = run("check", "--k1", "9", "--k2", "5", "--delta", "0.25")
    assert code == 1 and "FAIL" in out
    assert run("check", "--alpha", "1.2", "--beta1", "12", "--lambda", "3")[0] == 2
    assert run("check", "--k1", "x")[0] == 2
    assert run("check")[0] == 2


@pytest.mark.parametrize(
    "args, culprit",
    [
        (("--k1", "9", "--k2", "5"), "no condition can be evaluated"),  # a gate that checks nothing must not pass
        (("--eta", "15"), "no condition can be evaluated"),
        (("--k1", "9,9,9", "--k2", "5", "--delta", "0.2"), "k1 has 3 values"),
        (("--k2", "1e308", "--k1", "9", "--delta", "1e-308"), "not a finite number"),
        (
            ("--k1", "9", "--k2", "5", "--alpha", "0.3", "--beta1", "12", "--lambda", "3", "--require", "34"),
            "theorem9-34 needs k1, k2 and delta",
        ),
        (("--k1", "9", "--k2", "5", "--delta", "0.2", "--require", "pid"), "unknown condition 'pid'"),
    ],
)
def test_check_refuses_inputs_that_certify_nothing(args: tuple[str, ...], culprit: str) -> None:
    code, out = run("check", *args)
    assert code == 2 and culprit in out and "Traceback" not in out


def test_check_require_passes_when_the_condition_is_evaluated() -> None:
    assert run("check", "--k1", "9", "--k2", "5", "--delta", "0.2", "--require", "34")[0] == 0


def test_check_json_and_per_joint_flags() -> None:
    code, out = run(
        "check",
        "--k1",
        "9",
        "--k2",
        "5",
        "--delta",
        "0.1,0.3",
        "--alpha",
        "0.3",
        "--beta1",
        "12,6",
        "--lambda",
        "3",
        "--eta",
        "15",
        "--dbar",
        "2",
        "--delta2",
        "1",
        "--json",
    )
    assert code == 1
    r = json.loads(out)
    by_id = {c["id"]: c for c in r["conditions"]}
    assert set(by_id) == {"theorem9-34", "theorem4", "theorem7", "lipschitz"}
    assert by_id["theorem9-34"]["margin"] == [
        pytest.approx(DELTA_MAX_TABLE1 - 0.1),
        pytest.approx(DELTA_MAX_TABLE1 - 0.3),
    ]
    assert by_id["theorem4"]["margin"] == [pytest.approx(2 * 0.3 * 6 - 3)]  # λmin(β1) = 6
    assert not r["passed"]


def test_check_from_toml_json_and_flag_override(tmp_path) -> None:
    toml = tmp_path / "g.toml"
    toml.write_text("k1 = 9.0\nk2 = 5.0\ndelta = 0.3\nbeta1 = [12.0, 12.0]\nalpha = 0.3\nlambda = 3.0\n")
    assert run("check", "--from", str(toml))[0] == 1
    assert run("check", "--from", str(toml), "--delta", "0.2")[0] == 0  # the flag wins
    js = tmp_path / "g.json"
    js.write_text(json.dumps({"k1": 9, "k2": 5, "delta": 0.2}))
    assert run("check", "--from", str(js))[0] == 0
    bad = tmp_path / "b.toml"
    bad.write_text("k3 = 1\n")
    code, out = run("check", "--from", str(bad))
    assert code == 2 and "unknown key" in out
    assert run("check", "--from", str(tmp_path / "missing.toml"))[0] == 2


def test_check_from_the_controller_fmu() -> None:
    from ntsmc.fmu import locate

    code, out = run("check", "--from", str(locate("controller", 3)), "--json")
    assert code == 0
    r = json.loads(out)
    assert r["inputs"]["k1"] == [9.0, 9.0] and r["inputs"]["beta1"] == [12.0, 12.0]  # Table 1 start values
    assert r["certificates"]["delta_max_34"] == [pytest.approx(DELTA_MAX_TABLE1, rel=EXACT)] * 2
    code, _ = run("check", "--from", str(locate("controller", 2)), "--delta", "0.3")
    assert code == 1
    code, _ = run("check", "--from", str(locate("controller", 2)), "--delta", "0.2", "--require", "34,theorem4")
    assert code == 0


def test_check_from_a_simulate_config_reads_its_gains_table(tmp_path) -> None:
    cfg = tmp_path / "run.toml"
    cfg.write_text("[gains]\nk1 = [9.0, 8.5]\nk2 = 5.0\neps_guard = 1e-9\n[bounds]\ndelta = 0.2\n[scenario]\nT = 2.0\n")
    code, out = run("check", "--from", str(cfg), "--json")
    assert code == 0, out
    assert json.loads(out)["inputs"] == {"k1": [9.0, 8.5], "k2": 5.0, "delta": 0.2}


def test_design_prints_verified_values() -> None:
    code, out = run("design", "--k1", "9", "--delta", "0.2", "--json")
    assert code == 0
    item = json.loads(out)["items"][0]
    assert item["k2_infimum"] == pytest.approx(82.44 / 17.2, rel=EXACT) and item["verified"]
    code, out = run("design", "--k1", "9", "--k2", "5", "--json")
    items = json.loads(out)["items"]
    assert code == 0 and items[0]["delta_supremum"] == pytest.approx(DELTA_MAX_TABLE1, rel=EXACT)
    assert items[1]["delta2_supremum"] == pytest.approx(G.delta2_max_lipschitz(K1, K2), rel=EXACT)
    code, out = run("design", "--delta", "0.2")
    assert code == 0 and "verified" in out
    assert run("design", "--delta2", "2")[0] == 0
    assert run("design")[0] == 2
    assert run("design", "--k1", "0.1", "--delta", "0.2")[0] == 2  # k1 ≤ 2δ: no k2
