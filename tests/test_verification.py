"""verification/: every check's verdict and key evidence, pinned; the checks can fail; Theorem 4 by property."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from ntsmc import gains, verification
from ntsmc.verification.record import VERDICTS, Record

# The verdicts the suite reaches; a change in any of them is a change in what ntsmc claims about the paper.
EXPECTED_VERDICTS = {
    "surface-derivative": "holds",
    "closed-loop-ntsmc": "holds",
    "closed-loop-stw": "corrected",
    "lyapunov-stw": "corrected",
    "gain-condition": "holds",
    "theorem4-bound": "holds",
    "theorem7-reaching": "holds",
    "theorem9-reaching": "holds",
    "nonsingularity": "fails",
    "paper-assumptions": "fails",
    "c-conformance": "holds",
    "c-conformance-n": "holds",
    "linear-limit": "holds",
    "delay-prediction": "holds",
    "actuator-anti-windup": "holds",
    "implicit-discretisation": "holds",
    "fmu-twins": "holds",
}
# the claims that are ntsmc's own (a verdict other than holds there is a failure of ntsmc, not a finding)
NTSMC_CLAIMS = {
    "c-conformance",
    "c-conformance-n",
    "delay-prediction",
    "actuator-anti-windup",
    "implicit-discretisation",
    "fmu-twins",
}
PIN = 1e-9  # pinned numbers are deterministic (fixed seeds, closed forms); 1e-9 allows libm differences only
PIN_SIM = 1e-6  # numbers read off an integrated trajectory (the native engine's RK4 with libm sin/cos)


@pytest.fixture(scope="module")
def records(shared) -> dict[str, dict]:  # type: ignore[no-untyped-def]
    """Every check's record, run once per session for every worker (the tests only read them)."""
    return shared("test-verification-records", lambda: {r["id"]: r for r in verification.run()})


def ev(records: dict[str, dict], cid: str) -> dict:
    return records[cid]["evidence"]


# ------------------------------------------------------------------ records
def test_the_docs_verify_record_is_what_the_checks_give_now(records: dict[str, dict]) -> None:
    """docs/records/verify.json feeds the documentation's verdict table: a change to the code that moves a
    headline must re-record it (`./run ntsmc verify --json docs/records/verify.json`, then
    `./run python -m ntsmc.docs build`). Compared on x86_64 Linux, where the record is made; the verdicts
    everywhere. A figure below RESIDUE is a rounding residue whose last digits differ between x86_64 CPUs (numpy and
    libm choose their code paths by the CPU's features: the same commit gave 4.55e-14 on one machine and
    4.75e-14 on another): it is compared by being below RESIDUE on both sides, every other figure digit for
    digit."""
    import platform
    from pathlib import Path

    from ntsmc.verification.summary import headline

    path = Path(__file__).resolve().parents[1] / "docs" / "records" / "verify.json"
    stored = {r["id"]: r for r in json.loads(path.read_text())}
    assert list(stored) == list(records)
    for cid, r in records.items():
        assert stored[cid]["verdict"] == r["verdict"], cid
        if platform.system() == "Linux" and platform.machine() == "x86_64":
            assert _unresidued(headline(stored[cid])) == _unresidued(headline(r)), (
                f"{cid}: re-record docs/records/verify.json"
            )


# Rounding, not a change: the double rounding unit 1.1e-16 grown over some 1e5 operations, a decade below the
# conformance checks' own tolerance (verification/conformance.py REL_TOL = 1e-10), above which their verdict fails
RESIDUE = 1e-11
_FIGURE = re.compile(r"\b\d(?:\.\d+)?e-\d+\b")


def _unresidued(text: str) -> str:
    """`text` with every figure below RESIDUE replaced by a mark (a figure at or above it is kept as printed)."""
    return _FIGURE.sub(lambda m: "<residue>" if float(m.group()) < RESIDUE else m.group(), text)


def test_a_headline_is_compared_digit_for_digit_above_the_rounding_residue() -> None:
    assert _unresidued("max rel. residual 4.55e-14 (n = 2)") == _unresidued("max rel. residual 4.75e-14 (n = 2)")
    assert _unresidued("max rel. residual 4.55e-10") != _unresidued("max rel. residual 4.75e-10")
    assert _unresidued("error 2.5e-3, ratio 594") != _unresidued("error 2.6e-3, ratio 594")


def test_every_check_runs_in_the_listed_order(records: dict[str, dict]) -> None:
    assert list(records) == list(verification.CHECK_IDS) == list(EXPECTED_VERDICTS)
    assert [cid for cid, _ in verification.CHECKS] == list(verification.CHECK_IDS)


def test_records_have_the_schema(records: dict[str, dict]) -> None:
    for r in records.values():
        assert set(r) == {
            "id",
            "equations",
            "claim",
            "method",
            "verdict",
            "evidence",
            "corrected",
            "headline",
            "reading",
            "subject",
            "guarantees",
        }
        assert r["verdict"] in VERDICTS
        assert r["subject"] == ("ntsmc" if r["id"] in NTSMC_CLAIMS else "paper"), r["id"]
        assert r["headline"] and "\n" not in r["headline"] and "see the JSON" not in r["headline"], r["id"]
        if r["subject"] == "paper" and r["verdict"] != "holds":
            assert "Refuted" in r["reading"] or "refuted" in r["reading"], r["id"]  # the reading it refutes, stated
        assert all(r["guarantees"].values()), (r["id"], r["guarantees"])
        assert r["equations"] and all(re.fullmatch(r"\(\d+\)", e) for e in r["equations"]), r["id"]
        assert r["claim"] and r["method"]
        assert (r["corrected"] is None) == (r["verdict"] == "holds"), r["id"]
        assert "error" not in r["evidence"], r["evidence"].get("error")
        json.dumps(r, allow_nan=False)  # the JSON file is the source of truth: strict JSON


def test_verdicts_are_pinned(records: dict[str, dict]) -> None:
    assert {k: r["verdict"] for k, r in records.items()} == EXPECTED_VERDICTS
    assert verification.failures(records.values()) == []
    assert verification.exit_code(records.values()) == 0


def test_the_summary_prints_the_records_own_headline(records: dict[str, dict]) -> None:
    from ntsmc.verification.summary import headline

    for r in records.values():
        assert headline(r) == r["headline"]
    assert headline({"id": "x", "evidence": {"error": "boom\nmore"}}) == "error: boom"


def _rec(**kw: object) -> dict:
    base = {"id": "x", "verdict": "holds", "evidence": {}, "subject": "paper", "guarantees": {}}
    return {**base, **kw}


def test_failures_tell_findings_about_the_paper_from_failures_of_ntsmc() -> None:
    assert verification.failures([_rec(verdict="fails"), _rec(verdict="corrected")]) == []
    assert verification.failures([_rec(subject="ntsmc", verdict="fails")]) == ["x: ntsmc's claim fails"]
    assert verification.failures([_rec(guarantees={"g": False, "h": True})]) == ["x: guarantee g failed"]
    assert verification.failures([_rec(evidence={"error": "EvidenceError: no"})]) == [
        "x: could not run: EvidenceError: no"
    ]
    assert verification.exit_code([_rec(verdict="fails")]) == 0
    assert verification.exit_code([_rec(guarantees={"g": False})]) == 1


def test_a_record_without_correction_is_refused() -> None:
    with pytest.raises(ValueError, match="corrected statement"):
        Record("x", ["(1)"], "c", "m", "fails", headline="h", reading="r")
    with pytest.raises(ValueError, match="verdict"):
        Record("x", ["(1)"], "c", "m", "maybe", corrected="y", headline="h")
    with pytest.raises(ValueError, match="headline"):
        Record("x", ["(1)"], "c", "m", "holds")
    with pytest.raises(ValueError, match="reading"):
        Record("x", ["(1)"], "c", "m", "fails", corrected="y", headline="h")
    Record("x", ["(1)"], "c", "m", "fails", corrected="y", headline="h", subject="ntsmc")  # ntsmc's claims need none


# ------------------------------------------------------------ per check
def test_surface_derivative(records: dict[str, dict]) -> None:
    e = ev(records, "surface-derivative")
    # x read as a multiplication sign: (21) is the derivative to rounding
    assert e["max_rel_residual_A_21_x_as_product"] <= 1e-12
    assert e["max_rel_residual_sdot_23"] <= 1e-12
    assert "multiplication" in records["surface-derivative"]["reading"]
    # as a scalar symbol only x = 1 fits: without the middle term (x = 0) A is wrong
    assert e["max_rel_residual_A_21_x_as_a_scalar_symbol"]["x=0"] > 0.1
    assert e["residual_is_affine_in_x"]
    assert e["ntsmc_laws"]["agrees"] and e["ntsmc_laws_guard_region"]["agrees"]
    assert sum(v["points"] for k, v in e["per_sample_set"].items() if k.startswith("n=")) >= 3000


def test_closed_loops(records: dict[str, dict]) -> None:
    e = ev(records, "closed-loop-ntsmc")
    assert all(r["A_21_x_dropped"] <= 1e-11 for g in e["generic_model_max_rel_residual"].values() for r in g.values())
    assert e["min_rel_residual_with_printed_x"] > 0.1
    e = ev(records, "closed-loop-stw")
    for g in e["generic_model"].values():
        assert g["printed_residual_plus_2z_max_rel"] <= 1e-11  # the printed (30) gives exactly −2z off (32)
        assert g["corrected_minus_z_max_rel_residual"] <= 1e-11
    # λ² + (k₁/2)λ ∓ k₂/2 with k₁ = 9, k₂ = 5: printed roots (−4.5 ± 5.5)/2, corrected (−4.5 ± √10.25)/2
    assert e["quasi_time_eigenvalues_printed_plus_z"] == pytest.approx([-5.0, 0.5], abs=1e-12)
    # on the unstable eigenvector dt = |ξ₁|dτ and dξ₁/dτ = ξ₁/2 give |ξ₁| = t/2: |s(2)| = 1
    assert e["printed_plus_z_from_s0_0.01"]["abs_s_at_t_end"] == pytest.approx(1.0, rel=1e-6)
    assert e["minus_z_from_s0_0.01"]["t_at_xi_below_1e-12"] < 0.1


def test_lyapunov_counterexample_by_hand(records: dict[str, dict]) -> None:
    e = ev(records, "lyapunov-stw")
    c = e["counterexample_confirmed_by_AD"]
    xi = np.array([math.copysign(math.sqrt(abs(c["s"])), c["s"]), c["z"]])
    assert abs(c["d"]) <= 0.2 * abs(xi[0])  # the witness satisfies (33) with δ = 0.2
    # V̇ = −(ξᵀQ₁ξ − dQ₂ᵀξ)/|s|^½ (38) with Q₁ = 4.5[[91, −9], [−9, 1]], Q₂ = (60.5, −4.5) for k₁ = 9, k₂ = 5;
    # z3's witness here is ξ = (−1, 4), d = 0: V̇ = −4.5·179 = −805.5 against −ξᵀQξ = −809.8
    Q1 = 4.5 * np.array([[91.0, -9.0], [-9.0, 1.0]])
    Q2 = np.array([60.5, -4.5])
    assert c["Vdot_AD"] == pytest.approx(-(xi @ Q1 @ xi - c["d"] * Q2 @ xi) / abs(xi[0]), rel=1e-12)
    assert c["Vdot_AD"] > c["paper_bound_-xiTQxi/|s|^0.5"]
    assert e["z3_identity_38_39"]["status"] == "proved"
    assert all(v["status"] == "proved" for v in e["z3_second_inequality_40"].values())
    assert e["sampled_second_inequality"]["max_normalised_slack"] < 0


def test_gain_condition_margins(records: dict[str, dict]) -> None:
    e = ev(records, "gain-condition")
    for k in (
        "z3_Q41_pd_iff_34",
        "z3_exact_condition_sufficient",
        "z3_exact_condition_necessary",
        "z3_34_implies_exact",
    ):
        assert e[k]["status"] == "proved", k
    # 36δ² + 425δ − 90 = 0 and 9δ² + 80δ − 360 = 0 for k₁ = 9, k₂ = 5
    assert e["table1_delta_max_34"] == pytest.approx((-425 + math.sqrt(425**2 + 4 * 36 * 90)) / 72, rel=PIN)
    assert e["table1_delta_max_exact_P36"] == pytest.approx((-80 + math.sqrt(80**2 + 4 * 9 * 360)) / 18, rel=PIN)
    assert e["table1_delta_max_34"] == pytest.approx(0.20809658632325165, rel=PIN)
    lo, hi = e["table1_lambda_min_Q41_at_delta_max_minus_plus"]
    assert lo > 0 > hi
    assert e["sampled_Q41_vs_34"]["disagreements"] == 0 and e["sampled_Q41_vs_34"]["points"] == 200_000
    assert e["sampled_exact_condition"]["disagreements"] == 0


def test_theorem4_bound(records: dict[str, dict]) -> None:
    e = ev(records, "theorem4-bound")
    assert e["bound_violations"] == []
    assert e["integrated_cases"] >= 40
    assert e["max_measured_over_bound"] <= 1 + 1e-7
    assert e["n1_max_rel_error_vs_closed_form"] <= 1e-7
    assert e["polar_vs_eps_coordinates_max_rel_time_difference"] <= 1e-6
    acc = e["integration_accuracy"]
    assert acc["max_rel_time_difference_at_rtol_over_100"] <= 1e-8 and acc["cases_at_rtol_over_100"] >= 7
    assert "t = 0" in records["theorem4-bound"]["reading"]
    t1 = e["table1"]
    # c = 7.2, b = 2^0.7·0.3·10, V(0) = 0.17: T = ln(1 + (c − λ)V^α/b)/(c − λ)
    b = 2**0.7 * 3.0  # c − λ = 7.2 − 3 = 4.2 below
    assert t1["T_bound_derived"] == pytest.approx(math.log1p(4.2 * 0.17**0.3 / b) / 4.2, rel=PIN)
    assert t1["T_measured_to_1e-9_V^alpha"] <= t1["T_bound_derived"]
    assert t1["printed_6"]["min_rhs_minus_T"] > 0  # with t = T_s every T satisfies (6): that reading bounds nothing
    cl = e["c_le_lambda_n1"]
    assert cl["below_threshold_T_measured"] == pytest.approx(cl["below_threshold_T_bound"], rel=1e-7)
    assert not cl["above_threshold_reached_zero_by_t20"]
    assert cl["above_threshold_V^alpha*e^(ct)_at_t20_measured"] == pytest.approx(
        cl["above_threshold_V^alpha*e^(ct)_at_t20_exact"], rel=1e-6
    )
    assert cl["above_threshold_limit_t_to_inf"] > 0


def test_theorem7_reaching(records: dict[str, dict]) -> None:
    e = ev(records, "theorem7-reaching")
    assert e["bound_violations"] == []
    assert e["componentwise_bound_exact_for_worst_constant"]
    c = e["diag_eta_counterexample"]
    assert c["measured_T_r"] == pytest.approx(1.0, rel=1e-12)  # |s₂(0)|/(η₂ − D̄) = 1/(5 − 4)
    assert c["bound_with_lambda_max"] == pytest.approx(math.sqrt(2) / 11, rel=1e-12)
    assert not e["sliding_phase_without_theorem4_condition"]["reached_zero_by_t20"]
    assert "λ_min(η)" in records["theorem7-reaching"]["reading"]


def test_theorem9_reaching(records: dict[str, dict]) -> None:
    e = ev(records, "theorem9-reaching")
    assert e["bound_violations"] == []
    assert e["max_relative_increase_of_V"] < 0
    assert e["integration_accuracy"]["max_rel_time_difference_at_rtol_over_100"] <= 1e-8
    assert min(v["min_bound_over_measured"] for v in e["perturbations"].values()) > 10
    t = e["table1_s0_1_z0_0"]["delta=0.2"]
    # V(0) = ξᵀPξ at ξ = (1, 0): (81 + 20)/2; T = 2√V(0)/κ
    assert t["T_bound_46"] == pytest.approx(2 * math.sqrt(50.5) / gains.theorem9_kappa(9, 5, 0.2), rel=PIN)
    assert t["T_bound_46"] == pytest.approx(47324.219053206914, rel=PIN)
    assert t["T_measured_worst_for_V"] == pytest.approx(0.3681644588490162, rel=PIN_SIM)


def test_nonsingularity_ranges(records: dict[str, dict]) -> None:
    e = ev(records, "nonsingularity")
    assert e["fits_predictions"]
    assert e["alpha_with_s_bounded"] == [0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5]
    assert e["alpha_with_u_bounded_reaching_phase"] == []
    assert e["alpha_with_u_bounded_on_surface_isotropic_beta"] == [0.05, 0.1, 0.15, 0.2, 0.25, 0.5]
    assert e["alpha_with_u_bounded_on_surface_beta2_diag_10_5"] == [0.05, 0.1, 0.15, 0.2, 0.25]
    a3 = e["table1_alpha_0.3"]["exponents_isotropic"]
    assert a3["A_sliding"] == pytest.approx(1 - 4 * 0.3, abs=0.02)
    u = e["ntsmc_laws_|u|_table1_t0"]
    assert u["1e-08"]["reaching_|u|"] > 1e3 * u["0.01"]["reaching_|u|"]  # ‖ε‖^-0.6 over six decades
    assert all(math.isfinite(v) for row in u.values() for v in row.values())  # the guard keeps ntsmc finite


def test_paper_assumptions(records: dict[str, dict]) -> None:
    e = ev(records, "paper-assumptions")
    assert e["models_agree"]
    assert e["z3"]["all_proved"]
    assert e["delta2_max_moreno_osorio_table1"] == pytest.approx(2 * 5 / (3 + math.sqrt(9 + 40 / 81)), rel=PIN)
    assert e["delta2_max_exact_P36_table1"] == pytest.approx(4.5, rel=1e-9)  # 40.5(5 − δ₂) = δ₂²
    j1, j2 = e["per_joint"]["q1"], e["per_joint"]["q2"]
    for j in (j1, j2):
        assert j["delta_33_needed_sup"] > 1e4 > e["delta_max_34_table1"]
        assert j["margin_moreno_osorio_whole_run"] < 0 and j["margin_exact_P36_whole_run"] < 0
        assert j["margin_exact_P36_steady"] > 0
    assert j1["margin_moreno_osorio_steady"] > 0 > j2["margin_moreno_osorio_steady"]
    assert j1["sup_|d_dot|"] == pytest.approx(10.863875209436864, rel=PIN_SIM)
    assert j2["sup_|d_dot|"] == pytest.approx(15.34763694617238, rel=PIN_SIM)
    assert j2["sup_|d_dot|_steady"] == pytest.approx(2.21730946476217, rel=PIN_SIM)
    assert e["recommended_gains_for_sup_d_dot"]["check_passes"]
    # the one-sided reading of (33), d ≤ δ|s|^½ as printed, fails too
    assert all(v > 1e4 for v in e["one_sided_33"]["delta_needed_for_d_le_delta_sqrt_abs_s"].values())
    v = e["trajectory_validation"]
    assert v["reintegrated"]["max_abs_q_difference_rad"] <= 1e-10
    assert v["reference_50"]["max_abs_e_difference"] <= 1e-12
    assert v["law"]["tau_max_rel"] <= 1e-10 and v["law"]["z_update_max_abs_error"] == 0.0


def test_c_conformance(records: dict[str, dict]) -> None:
    e = ev(records, "c-conformance")
    assert e["total_points"] >= 30_000 and e["native_surface"]["points"] >= 10_000
    assert e["max_rel_residual"] <= 1e-10
    assert e["z_update_exact"]
    assert all(r["points_in_guard"] > 0 for k, r in e["fmus"].items() if not k.endswith("c-tsmc"))
    assert e["fmus"]["fmi3/st-ntsmc"]["printed_plus_z_u_max_rel"] > 1e-3
    assert set(e["fmus"]) == {
        f"fmi{v}/{law}" for v in (2, 3) for law in ("st-ntsmc", "ntsmc-sign", "ntsmc-sat", "ntsmc-smooth", "c-tsmc")
    }
    assert all(r["points_doStep_without_read"] > 100 for r in e["fmus"].values())
    assert all(e["fmus"][f"fmi{v}/st-ntsmc"]["no_read_steps_with_s_near_a_sign_change"] > 50 for v in (2, 3))


def test_c_conformance_n(records: dict[str, dict]) -> None:
    e = ev(records, "c-conformance-n")
    laws = ("st-ntsmc", "ntsmc-sign", "ntsmc-sat", "ntsmc-smooth", "c-tsmc")
    assert e["joints"] == [1, 3, 6] and set(e["per_n"]) == {"1", "3", "6"}
    assert e["max_rel_residual"] <= 1e-10 and e["z_update_exact"]
    for n, r in e["per_n"].items():
        assert set(r["laws"]) == {f"{path}/{law}" for path in ("native", "fmi2", "fmi3") for law in laws}, n
        assert r["points"] >= 600 and r["native_surface"]["points_in_guard"] > 0
        assert all(r["laws"][f"fmi{v}/{law}"]["points_doStep_without_read"] > 0 for v in (2, 3) for law in laws)
        assert sum(x["points_in_guard"] for x in r["laws"].values()) > 0
        assert all(r["laws"][f"fmi{v}/st-ntsmc"]["no_read_steps_with_s_near_a_sign_change"] > 0 for v in (2, 3)), n
    n = "6"
    assert f"n = {n}: {e['per_n'][n]['points']:,} points" in records["c-conformance-n"]["headline"]


@pytest.fixture()
def fresh_conformance_functions():  # noqa: ANN201 - a fixture that yields nothing
    """The cached CasADi functions of ntsmc.verification.conformance rebuilt before and after the test."""
    from ntsmc.verification import conformance

    for fn in (conformance.guarded_functions, conformance.ctsmc_function):
        fn.cache_clear()
    yield
    for fn in (conformance.guarded_functions, conformance.ctsmc_function):
        fn.cache_clear()


def test_c_conformance_n_catches_a_surface_summed_over_two_joints(
    monkeypatch: pytest.MonkeyPatch, fresh_conformance_functions: None
) -> None:
    """r = εᵀε of (3) summed over the first two joints only (the fixed two-joint core's sum): the same at n = 1,
    wrong at n = 3 and 6, and the check says so through ntsmc.native and both n-joint FMUs."""
    import dataclasses

    import casadi as ca

    from ntsmc.verification import conformance, symbolic

    def two_joint_r(n: int, guard: bool = False) -> symbolic.SurfaceSX:
        S = symbolic.surface_sx(n, guard)
        e = S.eps[: min(n, 2)]
        r = ca.dot(e, e)
        if S.eps_guard is not None:
            r = ca.fmax(r, S.eps_guard**2)
        w = symbolic.terminal_term(S.t, S.eps, S.alpha, S.lam, r)
        s = S.deps + S.beta1 * S.eps + S.beta2 * w
        A = ca.jtimes(w, ca.vertcat(S.t, S.eps), ca.vertcat(1, S.deps))
        return dataclasses.replace(S, w=w, s=s, A=A)

    monkeypatch.setattr(conformance, "surface_sx", two_joint_r)
    rec = conformance.c_conformance_n().to_dict()
    assert rec["verdict"] == "fails"
    per = rec["evidence"]["per_n"]
    assert per["1"]["max_rel_residual"] <= 1e-10
    for n in ("3", "6"):
        assert per[n]["native_surface"]["s_max_rel"] > 1e-3 and per[n]["native_surface"]["A_max_rel"] > 1e-3
        for path in ("native", "fmi2", "fmi3"):
            assert per[n]["laws"][f"{path}/ntsmc-smooth"]["u_max_rel"] > 1e-3, (n, path)
    assert verification.failures([rec]) == ["c-conformance-n: ntsmc's claim fails"]


def test_c_conformance_n_catches_a_z_update_with_the_wrong_joints_gain(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """z⁺ = z − Ts k₂,₁ sign(s) (the first joint's k₂ for every joint) from ntsmc.native: the check sees it at n > 1."""
    from ntsmc import native
    from ntsmc.verification import conformance

    real = native.integral_update

    def first_k2(law: str, params: object, Ts: float, s: np.ndarray, z: np.ndarray) -> np.ndarray:
        out = real(law, params, Ts, s, z)
        if law == "st-ntsmc":
            k2 = np.array(params.k2[: len(z)])  # type: ignore[attr-defined]
            out = out + Ts * (k2 - k2[0]) * np.sign(s)
        return out

    monkeypatch.setattr(native, "integral_update", first_k2)
    rec = conformance.c_conformance_n().to_dict()
    assert rec["verdict"] == "fails" and not rec["evidence"]["z_update_exact"]
    per = rec["evidence"]["per_n"]
    assert per["1"]["z_update_exact"] and not per["3"]["z_update_exact"] and not per["6"]["z_update_exact"]
    assert per["3"]["laws"]["native/st-ntsmc"]["z_update_max_abs_error"] > 0
    assert per["3"]["laws"]["fmi2/st-ntsmc"]["z_update_max_abs_error"] == 0.0  # the FMUs' own z is right


def test_linear_limit(records: dict[str, dict]) -> None:
    e = ev(records, "linear-limit")
    b = e["boundary_layer_loop"]
    assert b["poles"] == pytest.approx([-300.0, -12.0], rel=1e-12)  # −η/φ and −β₁
    assert b["dc_gain"] == pytest.approx(1 / 3600, rel=1e-12)  # φ/(ηβ₁)
    assert all(v["max_rel_deviation_from_linear"] <= 1e-6 for v in b["per_joint"].values())
    assert e["sliding_limit"]["max_rel_deviation_of_full_motion_5_from_linear"] <= 1e-6
    assert e["crossover_radius_table1"]["t=3"] == pytest.approx((10 / 12 * math.exp(-9)) ** (1 / 0.6), rel=1e-12)


# --------------------------------------------------- the checks can fail
def test_surface_check_catches_the_printed_x(monkeypatch: pytest.MonkeyPatch) -> None:
    import ntsmc.laws as laws

    real = laws.surface_A

    def with_x(t: float, eps: np.ndarray, deps: np.ndarray, p: laws.SurfaceParams) -> np.ndarray:
        r = max(float(eps @ eps), p.eps_guard**2)
        extra = math.exp(-p.lam * t) * (-2 * p.alpha) * 0.3 * r ** (-p.alpha - 1) * float(eps @ deps) * eps
        return real(t, eps, deps, p) + extra  # the middle term times x = 1.3 instead of 1

    monkeypatch.setattr(laws, "surface_A", with_x)
    rec = verification.run_one("surface-derivative")
    assert "error" not in rec["evidence"]
    assert not rec["evidence"]["ntsmc_laws"]["agrees"]
    assert rec["verdict"] == "holds"  # the paper is right; ntsmc is not
    assert "surface-derivative: guarantee ntsmc_laws_surface_and_A_agree failed" in verification.failures([rec])


def test_stw_check_catches_the_printed_sign(monkeypatch: pytest.MonkeyPatch) -> None:
    from ntsmc.laws import STNTSMC
    from ntsmc.linalg import b_inverse_times

    def printed(self: STNTSMC, t, x1, x2, xd, xd_dot, xd_ddot, z):
        s, bracket = self._equivalent(t, x1, x2, xd, xd_dot, xd_ddot)
        return -b_inverse_times(self.model, x1, x2, t, bracket + self.k1 * np.sqrt(np.abs(s)) * np.sign(s) + z), s

    monkeypatch.setattr(STNTSMC, "control", printed)
    rec = verification.run_one("closed-loop-stw")
    assert rec["verdict"] == "corrected"  # a finding about the paper, unchanged
    assert rec["guarantees"] == {"ntsmc_laws_stntsmc_gives_32": False}


def test_gain_check_catches_a_wrong_margin(monkeypatch: pytest.MonkeyPatch) -> None:
    real = gains.delta_max_34
    monkeypatch.setattr(gains, "delta_max_34", lambda k1, k2: 1.01 * real(k1, k2))
    rec = verification.run_one("gain-condition")
    assert rec["verdict"] == "holds"  # z3 decides the paper's claim; the wrong margin is ntsmc's
    assert not rec["guarantees"]["ntsmc_gains_certified_delta_is_the_boundary"]


def test_ntsmc_check_catches_a_switching_function_that_agrees_with_itself(monkeypatch: pytest.MonkeyPatch) -> None:
    from ntsmc.laws import NTSMC

    real = NTSMC.psi
    monkeypatch.setattr(NTSMC, "psi", lambda self, s: 0.5 * real(self, s))  # half the switching gain
    rec = verification.run_one("closed-loop-ntsmc")
    assert rec["verdict"] == "holds"
    assert rec["guarantees"] == {"ntsmc_laws_ntsmc_gives_24": False}


def test_unvalidated_evidence_is_an_error_not_a_finding(monkeypatch: pytest.MonkeyPatch) -> None:
    import ntsmc.verification.theorem4 as t4

    real = t4.measured_time
    # a sloppier integration whenever the check asks for the tighter one: the two disagree
    monkeypatch.setattr(
        t4,
        "measured_time",
        lambda case, *a, rtol=t4.RTOL, **k: real(case, *a, rtol=1e-4, **k) if rtol < t4.RTOL else real(case, *a, **k),
    )
    rec = verification.run_one("theorem4-bound")
    assert rec["evidence"]["error"].startswith("EvidenceError: integrated reaching times not reproduced")
    assert verification.exit_code([rec]) == 1


def test_a_violation_confirmed_by_the_tighter_integration_is_a_finding(monkeypatch: pytest.MonkeyPatch) -> None:
    import ntsmc.verification.theorem4 as t4

    monkeypatch.setattr(t4, "N_FUZZ", 3)
    monkeypatch.setattr(t4, "bound_to_level", lambda case, *a: 0.5 * 1e-3)  # a bound every run exceeds
    rec = verification.run_one("theorem4-bound")
    assert "error" not in rec["evidence"], rec["evidence"].get("error")
    assert rec["verdict"] == "fails" and len(rec["evidence"]["bound_violations"]) == rec["evidence"]["integrated_cases"]


# ------------------------------------------------------------------ CLI
def test_cli_writes_the_records(tmp_path) -> None:
    from ntsmc.cli import main

    out = tmp_path / "v.json"
    res = CliRunner().invoke(
        main, ["verify", "--only", "surface-derivative", "--only", "nonsingularity", "--json", str(out)]
    )
    assert res.exit_code == 0, res.output  # a claim of the paper that fails is a finding: exit 0
    data = json.loads(out.read_text())
    assert [r["id"] for r in data] == ["surface-derivative", "nonsingularity"]
    assert "fails" in res.output and "holds" in res.output


def test_cli_exits_non_zero_when_an_ntsmc_guarantee_fails(monkeypatch: pytest.MonkeyPatch) -> None:
    from ntsmc.cli import main

    real = gains.delta_max_34
    monkeypatch.setattr(gains, "delta_max_34", lambda k1, k2: 1.01 * real(k1, k2))
    res = CliRunner().invoke(main, ["verify", "--only", "gain-condition"])
    assert res.exit_code == 1, res.output
    assert "guarantee ntsmc_gains_certified_delta_is_the_boundary failed" in " ".join(res.output.split())  # rich wraps


def test_cli_rejects_an_unknown_check() -> None:
    from ntsmc.cli import main

    res = CliRunner().invoke(main, ["verify", "--only", "no-such-check"])
    assert res.exit_code == 2
    assert "unknown check id" in res.output


# ------------------------------------------------ Theorem 4 by property
case_strategy = st.builds(
    lambda n, e, b1, b2, a, lam: (n, e[:n], b1[:n], b2[:n], a, lam),
    st.integers(1, 3),
    st.lists(st.floats(0.01, 10).flatmap(lambda m: st.sampled_from([m, -m])), min_size=3, max_size=3),
    st.lists(st.floats(0.1, 30), min_size=3, max_size=3),
    st.lists(st.floats(0.1, 30), min_size=3, max_size=3),
    st.floats(0.05, 0.95),
    st.floats(0.1, 10),
)


# each example integrates (5) to V^α/V^α(0) = 1e-9 (~0.1-1 s): the CI profile runs 12, the thorough one all it asks
THEOREM4_EXAMPLES = 12 if settings.default.max_examples <= 100 else settings.default.max_examples


@settings(max_examples=THEOREM4_EXAMPLES)
@given(case_strategy)
def test_sliding_motion_never_exceeds_the_derived_bound(c: tuple) -> None:
    from ntsmc.verification.theorem4 import T_MAX, TIME_REL_TOL, Case, bound_to_level, measured_time

    n, e0, b1, b2, a, lam = c
    case = Case(tuple(e0), tuple(b1), tuple(b2), a, lam)
    T_lvl = bound_to_level(case)
    assume(T_lvl <= T_MAX)
    T_meas, _ = measured_time(case)
    assert T_meas <= T_lvl * (1 + TIME_REL_TOL)
    T_star = gains.theorem4_time_bound(case.eps0, a, b1, b2, lam)
    assert T_meas <= T_star * (1 + TIME_REL_TOL)
    if n == 1:  # (9) is an equality: the bound is the exact time
        assert T_meas == pytest.approx(T_lvl, rel=TIME_REL_TOL)


@given(
    st.integers(1, 3).flatmap(
        lambda n: st.tuples(
            st.lists(st.floats(0.3, 30), min_size=n, max_size=n),
            st.floats(0.0, 0.95),
            st.lists(st.floats(0.01, 10), min_size=n, max_size=n),
            st.lists(st.floats(0.5, 20), min_size=n, max_size=n),
        )
    )
)
def test_ntsmc_reaching_never_exceeds_the_corrected_27(c: tuple) -> None:
    from ntsmc.verification.reaching import reach_time_component

    eta, frac, s0, om = (np.asarray(x, dtype=float) if isinstance(x, list) else x for x in c)
    dbar = float(eta.min() * frac)
    T = max(
        reach_time_component(s0[i], eta[i], lambda t, i=i: -dbar / om[i] * (math.cos(om[i] * t) - 1.0), s0[i] / eta[i])
        for i in range(eta.size)
    )
    assert T <= gains.theorem7_reaching_bound(s0, eta, dbar) * (1 + 1e-9)


# ------------------------------------------------------------- the documentation's record
def test_the_documentations_verify_record_has_the_pinned_verdicts() -> None:
    """docs/records/verify.json, from which the verdict page and the README's count are generated, gives the
    pinned verdicts."""
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "docs" / "records" / "verify.json"
    records = json.loads(path.read_text())
    assert {r["id"]: r["verdict"] for r in records} == EXPECTED_VERDICTS
    assert set(EXPECTED_VERDICTS.values()) <= set(VERDICTS)


def test_the_fmus_agree_with_their_twins(records: dict[str, dict]) -> None:
    """The shipped FMUs' predictor (to the bit, taking the newest residual and older ones), their closed loop
    against the Python oracle (the requirement's 1e-9 rad) and their FMU state (restored exactly), FMI 2.0 and
    3.0."""
    e = ev(records, "fmu-twins")
    assert set(e["predictor"]) == set(e["fmu_state"]) == set(e["loop_max_abs_dq"]) == {"fmi2", "fmi3"}
    for p in e["predictor"].values():
        assert p["max_abs_difference"] == 0.0 and all(p["pick_regimes"].values())
    assert max(d for r in e["loop_max_abs_dq"].values() for d in r.values()) <= e["loop_q_tol"] == 1e-9
    assert all(s["restored_equal"] and s["deserialized_equal"] for s in e["fmu_state"].values())


def test_delay_prediction_has_the_derived_orders(records: dict[str, dict]) -> None:
    """The compensated estimate's local error: O(h³) in q, O(h²) in q̇ (docs/equations.md, "Stale measurement")."""
    e = ev(records, "delay-prediction")
    assert e["median_order_q_qdot"]["compensated"] == pytest.approx([3.0, 2.0], abs=e["median_tolerance"])
    assert e["median_order_q_qdot"]["stale"] == pytest.approx([1.0, 1.0], abs=e["median_tolerance"])
    assert e["alternating_torque_mismatch"]["max_error_ratio_compensated_to_last_residual"] < 0.1
