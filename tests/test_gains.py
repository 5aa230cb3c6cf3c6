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


# ------------------------------------------------- (I7): implicit discretisation
def _implicit_loop_worst_w(L: float, k1: float = 9.0, k2: float = 5.0, Ts: float = 1e-3) -> tuple[float, float]:
    """The discrete loop of (I1)-(I5), s_{k+1} = s_k + Ts(ν_k − δ̂_k + d̄_k), with the ḋ = ±L that maximises |w|.

    d is at rest (0) until the adversarial pattern ḋ = L sign(Λ_k − Λ_{k−1}) on [t_{k−2}, t_{k+1}] of the
    derivation; ḋ is piecewise constant on 64 sub-steps per sample, so d is piecewise linear and the sample
    means d̄ are exact trapezoid sums. Returns (max |w|/θ, max |s|/(L Ts²)) over the run.
    """
    from ntsmc.actuator import implicit_st

    sub, k, K = 64, 7, 12
    h = Ts / sub
    ddot = np.zeros(K * sub)
    for j in range((k - 2) * sub, (k + 1) * sub):
        t = (j + 0.5) * h  # the midpoint of the sub-step: Λ_k − Λ_{k−1} has one sign on each
        lam_k, lam_km1 = max(0.0, Ts - abs(t - k * Ts)), max(0.0, Ts - abs(t - (k - 1) * Ts))
        ddot[j] = L * math.copysign(1.0, lam_k - lam_km1)
    d = np.concatenate([[0.0], np.cumsum(ddot) * h])
    dbar = [float(np.mean(0.5 * (d[i * sub : (i + 1) * sub] + d[i * sub + 1 : (i + 1) * sub + 1]))) for i in range(K)]
    s = z = dhat = spred = 0.0
    primed = False
    worst_w = worst_s = 0.0
    for i in range(K):
        if primed:
            dhat += (s - spred) / Ts  # (I5)
        worst_w = max(worst_w, abs(s + Ts * z) / (Ts * Ts * k2))
        worst_s = max(worst_s, abs(s) / (L * Ts * Ts))
        shat, z, nu = implicit_st(s, z, Ts, k1, k2)
        spred, primed = shat, True
        s = s + Ts * (nu - dhat + dbar[i])
    return worst_w, worst_s


def test_i7_is_sharp_at_two_thirds_of_k2_on_the_discrete_loop() -> None:
    # the derivation: sup |w| = (3/2) L Ts², so the branch (I2) is kept iff L ≤ 2k₂/3
    w, s = _implicit_loop_worst_w(0.5 * 5.0)
    assert w == pytest.approx(0.75, rel=1e-9) and s <= 1.0  # L = k₂/2: |w| = 3/4 θ
    # 1e-6 either side of 2k₂/3: far above the rounding of the loop's sums (about 1e-13 relative)
    w_in, s_in = _implicit_loop_worst_w(2.0 * 5.0 / 3.0 * (1 - 1e-6))
    w_out, _ = _implicit_loop_worst_w(2.0 * 5.0 / 3.0 * (1 + 1e-6))
    assert w_in <= 1.0 < w_out
    assert s_in <= 1.0  # |s| ≤ L Ts² while the branch holds
    # the condition agrees with the loop on both sides
    assert G.condition_implicit_i7(5.0, 2.0 * 5.0 / 3.0 * (1 - 1e-6)).passes
    assert not G.condition_implicit_i7(5.0, 2.0 * 5.0 / 3.0 * (1 + 1e-6)).passes


def test_i7_margin_on_both_sides_of_its_bound() -> None:
    L_max = G.lipschitz_max_implicit(5.0)
    assert L_max == 2.0 * 5.0 / 3.0
    at = G.condition_implicit_i7(5.0, L_max)
    assert at.passes and at.margin == (0.0,) and not at.strict  # L = 2k₂/3 keeps |w| ≤ θ: inclusive
    below = G.condition_implicit_i7(5.0, math.nextafter(L_max, 0.0))
    above = G.condition_implicit_i7(5.0, math.nextafter(L_max, math.inf))
    assert below.passes and below.margin[0] > 0
    assert not above.passes and above.margin[0] < 0
    c = G.condition_implicit_i7([5.0, 4.0], [3.0, 3.0], Ts=1e-3)
    assert c.margin[0] > 0 > c.margin[1] and not c.passes
    assert c.details["s_bound_L_Ts2"] == [pytest.approx(3e-6, rel=EXACT)] * 2


def test_evaluate_i7_needs_implicit_delta2_and_no_delta1() -> None:
    r = G.evaluate({"k2": 5.0, "delta2": 3.0, "discretisation": "implicit"})
    assert r["evaluated"] == ["I7"] and r["passed"]
    assert r["inputs"]["discretisation"] == "implicit"
    r = G.evaluate({"k2": 5.0, "delta2": 3.0, "discretisation": 1})  # the FMU's Int32 code
    assert r["evaluated"] == ["I7"]
    with pytest.raises(ValueError, match=r"I7 holds for discretisation = implicit only \(given: explicit\)"):
        G.evaluate({"k1": 9.0, "k2": 5.0, "delta2": 1.0}, require=["I7"])
    with pytest.raises(ValueError, match="I7 needs delta1 = 0"):
        G.evaluate({"k1": 9.0, "k2": 5.0, "delta1": 0.1, "delta2": 1.0, "discretisation": "implicit"}, require=["i7"])
    with pytest.raises(ValueError, match="I7 needs k2 and delta2"):
        G.evaluate({"k1": 9.0, "k2": 5.0, "delta": 0.2, "discretisation": "implicit"}, require=["I7"])
    with pytest.raises(ValueError, match="discretisation = 'implicite' is invalid"):
        G.evaluate({"k2": 5.0, "delta2": 1.0, "discretisation": "implicite"})
    r = G.evaluate({"k1": 9.0, "k2": 5.0, "delta": 0.2, "discretisation": "implicit"})
    assert "I7 needs k2 and delta2" in r["not_evaluated"]["I7"]  # named, since the inputs ask for implicit


# ------------------------------------------------ torque limit (T1), box (T2)
def _servo_torque_by_hand(dbar: float = 0.0) -> float:
    """max_t |J q̈_d + b q̇_d + m_l g r sin q_d|/N + (J/N)·D̄ on the servo's reference, on a 10⁶-point grid.

    Written from docs/equations.md (servo) and the registry's parameters, not from ntsmc.plants.
    """
    from ntsmc.registry import SERVO_PARAMS, get_model

    p = {k: v.default for k, v in SERVO_PARAMS.items()}
    J = p["J_l"] + p["N"] ** 2 * p["J_m"]
    m = get_model("servo")
    t = np.linspace(0.0, 2 * math.pi / m.omega, 1_000_001)
    a, w = m.amplitude[0], m.omega
    q = m.offset[0] + a * np.sin(w * t + m.phase[0])
    qd = a * w * np.cos(w * t + m.phase[0])
    qdd = -a * w * w * np.sin(w * t + m.phase[0])
    tau = (J * qdd + p["b"] * qd + p["m_l"] * p["g"] * p["r"] * np.sin(q)) / p["N"]
    return float(np.max(np.abs(tau))) + J / p["N"] * dbar


def test_peak_torque_of_the_servo_reference_by_hand() -> None:
    # grid spacing 4e-6 s: the grid maximum is within (ω dt)² ~ 1e-11 (relative) of the true one
    need = G.reference_needs("servo")
    assert need["peak_torque"][0] == pytest.approx(_servo_torque_by_hand(), rel=1e-9)
    # the servo's M₀ is constant, so D̄ adds (J/N)·D̄ at the same instant
    assert G.reference_needs("servo", 40.0)["peak_torque"][0] == pytest.approx(_servo_torque_by_hand(40.0), rel=1e-9)


@pytest.mark.parametrize("model", ["servo", "arm", "chain3"])
def test_torque_limit_on_both_sides_of_the_peak(model: str) -> None:
    peak = G.reference_needs(model, 0.5)["peak_torque"]
    at = G.condition_torque_limit(peak, model, 0.5)
    assert not at.passes and max(at.margin) == 0.0  # strict: τmax = the need leaves nothing for the correction
    up = [math.nextafter(x, math.inf) for x in peak]
    down = [math.nextafter(x, 0.0) for x in peak]
    assert G.condition_torque_limit(up, model, 0.5).passes
    assert not G.condition_torque_limit(down, model, 0.5).passes
    # one joint unlimited: its margin is +inf, the others decide
    if len(peak) > 1:
        c = G.condition_torque_limit([math.inf] + down[1:], model, 0.5)
        assert c.margin[0] == math.inf and not c.passes
        assert G.condition_torque_limit([math.inf] + up[1:], model, 0.5).passes


def test_z_box_on_both_sides_of_the_servo_box() -> None:
    # the servo's M₀⁻¹ = N/J is constant: Z = N·τmax/J exactly, and the margin is Z − D̄
    need = G.reference_needs("servo", None, 0.5)
    Z = need["z_box_min"][0]
    assert Z == pytest.approx(20.0 * 0.5 / (0.01 + 400 * 1e-5), rel=EXACT)
    assert not G.condition_z_box(0.5, "servo", Z).passes  # strict
    assert G.condition_z_box(0.5, "servo", math.nextafter(Z, 0.0)).passes
    c = G.condition_z_box(0.5, "servo", 100.0, k2=120.0, Ts=1e-4)
    assert c.details["margin_after_k2_Ts"] == [pytest.approx(Z - 100.0 - 120.0 * 1e-4, rel=EXACT)]


def test_evaluate_torque_conditions_and_why_not() -> None:
    r = G.evaluate({"tau_max": 0.5, "dbar": 100.0}, model="servo")
    assert r["evaluated"] == ["torque-limit", "z-box"] and r["model"] == "servo"
    r = G.evaluate({"tau_max": 0.5, "dbar": 100.0, "anti_windup": "none"}, model="servo")
    assert r["evaluated"] == ["torque-limit"]
    assert "anti_windup = conditioned (given: none)" in r["not_evaluated"]["z-box"]
    with pytest.raises(
        ValueError, match=r"torque-limit needs tau_max finite on some joint \(given: \['inf', 'inf'\]\)"
    ):
        G.evaluate({"k1": 9, "k2": 5, "delta": 0.2, "tau_max": [math.inf, math.inf]}, require=["torque"])
    with pytest.raises(ValueError, match="the torque conditions need the model"):
        G.evaluate({"k1": 9, "k2": 5, "delta": 0.2, "tau_max": 10.0}, joints=3, require=["torque-limit"])
    with pytest.raises(ValueError, match="z-box needs dbar"):
        G.evaluate({"tau_max": 10.0}, require=["zbox"])
    with pytest.raises(ValueError, match=r"tau_max must be in \(0, inf\]"):
        G.evaluate({"tau_max": -1.0})
    with pytest.raises(ValueError, match="tau_max has 3 values; give one or 2"):
        G.evaluate({"tau_max": [1.0, 2.0, 3.0]})
    with pytest.raises(ValueError, match="joints = 2 contradicts model chain3"):
        G.evaluate({"tau_max": 1.0}, joints=2, model="chain3")


@pytest.mark.parametrize(
    "args, culprit",
    [
        (("--k2", "5", "--delta2", "1", "--discretisation", "implicite"), "discretisation = 'implicite' is invalid"),
        (("--k2", "5", "--delta2", "1", "--require", "I7"), "I7 holds for discretisation = implicit only"),
        (("--k2", "5", "--discretisation", "implicit", "--require", "I7"), "I7 needs k2 and delta2"),
        (("--tau-max", "-3"), "tau_max must be in (0, inf]"),
        (("--tau-max", "x"), "must be a number or comma-separated numbers"),
        (("--tau-max", "1,2,3"), "tau_max has 3 values; give one or 2"),
        (("--model", "chain3", "--tau-max", "1,2"), "tau_max has 2 values; give one or 3"),
        (("--model", "servo", "--tau-max", "1", "--anti-windup", "none", "--require", "z-box"), "anti_windup"),
        (("--Ts", "0", "--k2", "5", "--delta2", "1", "--discretisation", "implicit"), "Ts must be finite"),
    ],
)
def test_check_refuses_bad_actuator_inputs(args: tuple[str, ...], culprit: str) -> None:
    code, out = run("check", *args)
    assert code == 2 and culprit in out and "Traceback" not in out, out
    assert len([line for line in out.splitlines() if line.startswith("Error")]) == 1


def test_check_i7_and_torque_from_flags() -> None:
    L_max = repr(2.0 * 5.0 / 3.0)
    above = repr(math.nextafter(2.0 * 5.0 / 3.0, math.inf))
    base = ("check", "--k2", "5", "--discretisation", "implicit", "--require", "I7", "--json")
    code, out = run(*base, "--delta2", L_max)
    assert code == 0 and json.loads(out)["conditions"][0]["margin"] == [0.0]
    assert run(*base, "--delta2", above)[0] == 1
    peak = G.reference_needs("chain3", 1.0)["peak_torque"]
    flags = ("check", "--model", "chain3", "--dbar", "1", "--require", "torque", "--json", "--tau-max")
    code, out = run(*flags, ",".join(repr(math.nextafter(x, math.inf)) for x in peak))
    r = json.loads(out)
    assert code == 0 and len(r["conditions"][0]["margin"]) == 3 and r["evaluated"] == ["torque-limit", "z-box"]
    code, out = run(*flags, ",".join(repr(x) for x in peak))
    assert code == 1 and json.loads(out)["conditions"][0]["passed"] is False


def _with_start_values(src, dest, values: dict[str, str]):
    """A copy of the FMU `src` whose modelDescription.xml has these start values, as an exporting tool writes them."""
    import re
    import zipfile

    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                for name, start in values.items():
                    # FMI 3.0: <Float64 name="Ts" … start="…"/>; FMI 2.0: <ScalarVariable name="Ts" …> <Real start="…"
                    pat = re.compile(r'(name="' + re.escape(name) + r'"[^>]*?(?:>\s*<\w+)?[^>]*? start=")[^"]*(")')
                    text, count = pat.subn(lambda m, v=start: m.group(1) + v + m.group(2), text, count=1)
                    assert count == 1, name
                data = text.encode()
            zout.writestr(item, data)
    return dest


@pytest.mark.parametrize("fmi", [2, 3])
def test_check_from_an_fmu_exported_with_implicit_discretisation(tmp_path, fmi: int) -> None:
    from ntsmc.config import read_gain_file
    from ntsmc.fmu import locate

    starts = {
        "discretisation": "1",
        "anti_windup": "0",
        "Ts": "0.001",
        "tau_max[1]": "40",
        "tau_max[2]": "INF",
        "k2[1]": "6",
    }
    fmu = _with_start_values(locate("controller", fmi), tmp_path / f"implicit_fmi{fmi}.fmu", starts)
    got = read_gain_file(fmu)
    assert got["discretisation"] == "implicit" and got["anti_windup"] == "none" and got["Ts"] == 0.001
    assert got["tau_max"] == [40.0, math.inf] and got["k2"] == [6.0, 5.0]
    code, out = run("check", "--from", str(fmu), "--delta2", "3.5", "--require", "I7,torque-limit", "--json")
    r = json.loads(out)
    i7 = next(c for c in r["conditions"] if c["id"] == "I7")
    # joint 1: 2·6/3 − 3.5 = 0.5; joint 2: 2·5/3 − 3.5 < 0
    assert code == 1 and i7["margin"] == [pytest.approx(0.5, rel=EXACT), pytest.approx(10 / 3 - 3.5, rel=EXACT)]
    assert i7["details"]["s_bound_L_Ts2"] == [pytest.approx(3.5e-6, rel=EXACT)] * 2
    torque = next(c for c in r["conditions"] if c["id"] == "torque-limit")
    assert torque["margin"][1] == "inf" and torque["passed"]
    assert "anti_windup = conditioned (given: none)" in r["not_evaluated"]["z-box"]
    # δ₂ = 1.5 is also below what Moreno–Osorio certifies for k1 = 9, k2 = 5 (1.64): every condition passes
    assert run("check", "--from", str(fmu), "--delta2", "1.5", "--require", "I7")[0] == 0


def test_check_from_the_default_fmu_reads_the_actuator_options_without_evaluating_them() -> None:
    from ntsmc.fmu import locate

    code, out = run("check", "--from", str(locate("controller", 3)), "--json")
    r = json.loads(out)
    assert code == 0 and r["inputs"]["tau_max"] == ["inf", "inf"] and r["inputs"]["discretisation"] == "explicit"
    assert r["inputs"]["Ts"] == 1e-4 and r["inputs"]["anti_windup"] == "conditioned"
    assert "torque-limit" not in r["evaluated"] and "I7" not in r["evaluated"]


def test_check_from_toml_with_actuator_options(tmp_path) -> None:
    cfg = tmp_path / "run.toml"
    cfg.write_text(
        '[gains]\nk1 = 9.0\nk2 = 5.0\ntau_max = [60.0, inf]\ndiscretisation = "implicit"\n'
        "[bounds]\ndelta2 = 3.0\n[scenario]\nTs = 1e-3\nT = 2.0\n"
    )
    code, out = run("check", "--from", str(cfg), "--require", "I7,torque", "--json")
    r = json.loads(out)
    assert r["inputs"]["Ts"] == 1e-3 and r["inputs"]["tau_max"] == [60.0, "inf"]
    assert set(r["evaluated"]) >= {"I7", "torque-limit"} and code == 1  # lipschitz fails at δ₂ = 3
    bad = tmp_path / "bad.toml"
    bad.write_text('[gains]\nk2 = 5.0\ndiscretisation = "implicite"\n')
    code, out = run("check", "--from", str(bad))
    assert code == 2 and "discretisation = 'implicite' is invalid" in out


def test_torque_run_on_both_sides_of_the_runs_peak() -> None:
    # the paper scenario without a limit demands peak |u_i|; a limit one ulp above never clamps, so the
    # limited run is the same bit for bit (G3); one ulp below clamps the peak sample and the runs part
    free = G.condition_torque_run(math.inf, "arm").details
    peak = free["peak_torque_unlimited"]
    assert free["limited_run_identical"] and all(p > 10.0 for p in peak)  # the reaching phase asks tens of N·m
    up = G.condition_torque_run([math.nextafter(p, math.inf) for p in peak], "arm")
    assert up.passes and up.details["limited_run_identical"]
    at = G.condition_torque_run(peak, "arm")
    assert not at.passes and at.details["limited_run_identical"]  # strict; (S1) leaves |u| = τmax as it is
    down = G.condition_torque_run([math.nextafter(peak[0], 0.0), math.inf], "arm")
    assert not down.passes and down.margin[1] == math.inf and not down.details["limited_run_identical"]


def test_check_run_flag_and_its_absence() -> None:
    code, out = run("check", "--model", "servo", "--tau-max", "0.5", "--require", "torque-run")
    assert code == 2 and "torque-run simulates the model's scenario: give --run" in out
    code, out = run("check", "--model", "servo", "--tau-max", "0.5", "--run", "--json")
    r = json.loads(out)
    tr = next(c for c in r["conditions"] if c["id"] == "torque-run")
    # the servo's reaching phase asks about 1.17 N·m (docs/equations.md), more than 0.5 but not more than 2
    assert code == 1 and not tr["passed"] and 1.0 < tr["details"]["peak_torque_unlimited"][0] < 2.0
    assert not tr["details"]["limited_run_identical"]
    assert run("check", "--model", "servo", "--tau-max", "2", "--run", "--require", "torque-run")[0] == 0


def test_check_from_the_array_controller_fmu() -> None:
    from ntsmc.fmu import locate_controller

    code, out = run("check", "--from", str(locate_controller(None)), "--delta", "0.2", "--tau-max", "60,30", "--json")
    r = json.loads(out)  # FMI 3.0 arrays: the start values "12.0 12.0" of the default n = 2
    assert code == 0 and r["inputs"]["beta1"] == [12.0, 12.0] and "torque-limit" in r["evaluated"]
