"""The run-time-error proof's preconditions against the registry, its record, and that EVA finds a seeded fault.

The preconditions (fmu_src/core/ntsmc_contracts.h) are ACSL predicates a C compiler never reads: these tests are
what ties them to ntsmc/registry.py. The seeded-fault test runs Frama-C EVA on one function of the actuator
(about 2 s): it needs frama-c on PATH, which ./run installs (Debian's frama-c-base). What the proof assumes
instead of proving is checked here too: each `admit` of the C sources, the guard of the delay predictor's arm
step (it never refuses an arm of the box, by the rounding bound derived in ntsmc_core.c).
"""

from __future__ import annotations

import ctypes as ct
import ctypes.util
import json
import math
import random
import re
import shutil
import subprocess
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from ntsmc import native
from ntsmc.delay import nominal_step
from ntsmc.errors import NotPositiveDefinite
from ntsmc.plants import ArmParams
from ntsmc.registry import GAINS, Range
from ntsmc.verification import eva

ROOT = Path(__file__).resolve().parents[1]
CONTRACTS = (ROOT / "fmu_src" / "core" / "ntsmc_contracts.h").read_text(encoding="utf-8")
# the ACSL predicate of each range kind, as the registry states the range
KINDS: dict[str, Range] = {
    "positive": Range(0.0),
    "open_unit": Range(0.0, 1.0),
    "open_1_2": Range(1.0, 2.0),
    "positive_or_inf": Range(0.0, math.inf, hi_open=False),
}


def _registry_predicate() -> str:
    m = re.search(r"predicate ntsmc_registry_ranges\(ntsmc_law_params \*p\) =(.*?);\n", CONTRACTS, re.S)
    assert m is not None, "ntsmc_contracts.h has no predicate ntsmc_registry_ranges"
    return m[1]


def test_contract_ranges_are_the_registry_ranges() -> None:
    body = _registry_predicate()
    seen: dict[str, Range] = {}
    for kind, name, joint in re.findall(r"\b(positive_or_inf|positive|open_unit|open_1_2)\(p->(\w+)(\[i\])?\)", body):
        assert name not in seen, f"{name} has two ranges in the contract"
        seen[name] = KINDS[kind]
        assert bool(joint) == (GAINS[name].shape == "joint"), f"{name}: per-joint in one, scalar in the other"
    for lo, name, hi in re.findall(r"(-?\d+) <= p->(\w+) <= (-?\d+)", body):
        seen[name] = Range(float(lo), float(hi), lo_open=False, hi_open=False)
    seen.pop("law")
    seen.pop("n")
    assert sorted(seen) == sorted(GAINS), "the contract and the registry name different gains"
    for key, param in GAINS.items():
        if param.choices:
            assert seen[key] == Range(0.0, len(param.choices) - 1.0, lo_open=False, hi_open=False), key
        else:
            assert seen[key] == param.range, f"{key}: contract {seen[key]}, registry {param.range}"
    assert "0 <= p->law <= 4 && 1 <= p->n <= 8" in body


def test_the_box_lies_inside_the_registry_ranges() -> None:
    b = eva.box()
    for key in ("beta1", "beta2", "k1", "k2", "eta", "beta", "eta1", "eta2", "lambda", "boundary_layer", "tau_max"):
        assert GAINS[key].range.contains(b["gain_lo"]) and GAINS[key].range.contains(b["gain_hi"]), key
    # the exponents over their whole open ranges: the doubles nearest inside each end, not a sub-interval
    for key, lo, hi in (("alpha", 0.0, 1.0), ("phi", 0.0, 1.0), ("gamma", 1.0, 2.0)):
        assert b[f"{key}_lo"] == math.nextafter(lo, hi) and b[f"{key}_hi"] == math.nextafter(hi, lo), key
        assert GAINS[key].range == Range(lo, hi)
    assert GAINS["eps_guard"].range.contains(b["eps_guard_lo"]) and b["eps_guard_lo"] < b["eps_guard_hi"]
    assert 0.0 < b["ts_lo"] < b["ts_hi"] and b["m_off"] < b["m_lo"] < b["m_hi"]


def test_record_covers_every_joint_count_law_and_limit_case() -> None:
    record = json.loads((ROOT / "benchmarks" / "results" / "eva.json").read_text(encoding="utf-8"))
    cases = {(r["n"], r["law"], r["limited"]) for r in record["runs"]}
    assert cases == {(n, law, lim) for n in eva.JOINTS for law in eva.LAWS for lim in (0, 1, 2)}
    assert record["alarms"] == sum(r["alarms"] for r in record["runs"])
    assert record["box"] == eva.box(), "eva.json was made with another box: run python -m ntsmc.verification.eva"
    assert record["options"] == " ".join(eva.OPTIONS)


_SIGN_DRIVER = """
#include "__fc_builtin.h"
#include "ntsmc_actuator.h"
int main(void)
{
    double s[2], eta[2], psi[2];
    int i;
    for (i = 0; i < 2; i++) {
        s[i] = Frama_C_double_interval(-1e3, 1e3);
        eta[i] = Frama_C_double_interval(ETA_LO, 1e3);
    }
    ntsmc_act_implicit_sign(2, s, eta, Frama_C_double_interval(1e-6, 0.1), psi);
    return psi[0] > 0.0;
}
"""


def _alarms(tmp_path: Path, eta_lo: str) -> list[str]:
    driver = tmp_path / f"drive_{len(list(tmp_path.iterdir()))}.c"
    driver.write_text(_SIGN_DRIVER.replace("ETA_LO", eta_lo), encoding="utf-8")
    core = ROOT / "fmu_src" / "core"
    out = subprocess.run(
        ["frama-c", f"-cpp-extra-args=-I{core}", str(driver), str(core / "ntsmc_actuator.c"), *eva.OPTIONS],
        capture_output=True,
        text=True,
        check=True,
        cwd=tmp_path,
    ).stdout
    return eva.parse(out)[1]


def test_each_controller_certificate_states_the_run_time_error_proof_and_its_preconditions() -> None:
    """A controller FMU's certificate names the functions EVA analysed, the contracts and the box of inputs they
    were analysed under, and the open alarms, all from the record; a plant's certificate claims no such proof."""
    from ntsmc.report.certificate import certificate_section

    record = json.loads((ROOT / "benchmarks" / "results" / "eva.json").read_text(encoding="utf-8"))
    report = {"parts": {"benchmarks": {"data": {"eva": record}}}}
    html = certificate_section(report, "ntsmc_controller_fmi3.fmu")
    assert "Absence of run-time errors in the controller" in html, html
    assert all(f"<code>{f}</code>" in html for f in record["functions"]), html
    assert f"Open alarms: {record['alarms']};" in html and record["alarms"] == 0
    assert "fmu_src/core/ntsmc_contracts.h" in html and all(f"{k} = " in html for k in record["box"])
    assert f"{record['clean']} of {record['analyses']}" in html
    assert "Absence of run-time errors" not in certificate_section(report, "ntsmc_plant_fmi3.fmu")


def test_eva_reports_a_division_by_a_parameter_that_may_be_zero(tmp_path: Path) -> None:
    if shutil.which("frama-c") is None:
        pytest.fail("frama-c is not on PATH: ./run installs Debian's frama-c-base (as root with apt)")
    # (P1) divides s by Ts eta: clean with eta > 0 as the registry says, and 0/0 (NaN) reported at that
    # division once a range lets eta = 0 through
    assert _alarms(tmp_path, "1e-3") == []
    seeded = _alarms(tmp_path, "0.0")
    assert any(a.startswith("fmu_src/core/ntsmc_actuator.c:") and "NaN" in a for a in seeded), seeded


# Each `admit` of the C sources is a relation the interval domain loses, assumed by EVA and checked here instead
ADMITS = {"unfloored_m", "ratio_below_norm", "pow_quotient"}


def test_every_admitted_fact_of_the_c_sources_has_its_check_here() -> None:
    names = set()
    for path in sorted((ROOT / "fmu_src" / "core").glob("*.[ch]")):
        names |= set(re.findall(r"\badmit\s+(\w+)\s*:", path.read_text(encoding="utf-8")))
    assert names == ADMITS


def test_unfloored_iterate_is_at_least_half_the_smallest_guard() -> None:
    # unfloored_m (ntsmc_actuator.c, zoh_norm): m m >= floor = eps_guard^2 >= EPS_GUARD_LO^2 (rounding is
    # monotone); m m is monotone in m >= 0, so the largest double below EPS_GUARD_LO / 2 bounds every smaller one
    lo = eva.box()["eps_guard_lo"]
    m = math.nextafter(0.5 * lo, 0.0)
    assert m * m < lo * lo


def _zoh_ratio(b: list[float], c: list[float], beta2: list[float], rho: float) -> tuple[float, float]:
    # the operations of zoh_norm (ntsmc_actuator.c) and of ntsmc/actuator.py's norm_w, in their order
    acc = dacc = 0.0
    for bi, ci, b2 in zip(b, c, beta2, strict=True):
        den = ci + b2 * rho
        w = bi / den
        acc = acc + w * w
        dacc = dacc + (w * w) * (b2 * rho / den)
    nw = math.sqrt(acc)
    return (dacc / nw if nw != 0.0 else 0.0), nw  # nw = 0: zoh_norm's slope is 0, the quotient not formed


def test_slope_ratio_stays_below_twice_the_norm() -> None:
    # ratio_below_norm: each beta2 rho / den <= 1, so dacc <= acc and dacc / nw <= nw to a few ulp; over the box's
    # extremes (b from 0 to 1e80, c = 2/Ts + beta1 in [20, 2e6 + 1e3], rho from 0 to 1e24) and random draws
    rng = random.Random(20261224)
    edges_b = [5e-324, 1e-300, 1e-12, 1.0, 1e12, 1e80]
    edges_c = [20.0, 2e6 + 1e3]
    edges_rho = [0.0, 5e-324, 1e-12, 1.0, 1e24]
    cases = [
        ([b] * n, [c] * n, [b2] * n, rho)
        for b in edges_b
        for c in edges_c
        for b2 in (1e-3, 1e3)
        for rho in edges_rho
        for n in (1, 8)
    ]
    for _ in range(20000):
        n = rng.randint(1, 8)
        b = [rng.choice((1.0, -1.0)) * 10.0 ** rng.uniform(-320, 80) for _ in range(n)]
        c = [rng.uniform(20.0, 2e6 + 1e3) for _ in range(n)]
        beta2 = [10.0 ** rng.uniform(-3, 3) for _ in range(n)]
        cases.append((b, c, beta2, rng.choice((0.0, 10.0 ** rng.uniform(-300, 24)))))
    for b, c, beta2, rho in cases:
        ratio, nw = _zoh_ratio(b, c, beta2, rho)
        assert math.isfinite(ratio) and ratio <= 2.0 * nw, (b, c, beta2, rho)


def test_pow_quotient_of_the_ctsmc_surface_is_at_most_x_plus_two() -> None:
    # pow_quotient (ntsmc_core.c, sig_pair): |x| / |x|^(gamma - 1) = |x|^(2 - gamma) <= max(|x|, 1), gamma in
    # (1, 2); Python's math.pow is the C library's pow the core calls. Over subnormal, unit and large |x| and
    # gamma at both ends of its open range and between
    rng = random.Random(20261225)
    xs = [5e-324, 1e-310, 1e-300, 1e-12, math.nextafter(1.0, 0.0), 1.0, math.nextafter(1.0, 2.0), 2e3, 1e300]
    xs += [10.0 ** rng.uniform(-323, 308) for _ in range(20000)]
    gammas = [math.nextafter(1.0, 2.0), 1.0 + 1e-9, 1.5, 2.0 - 1e-9, math.nextafter(2.0, 1.0)]
    for ax in xs:
        for gamma in [*gammas, rng.uniform(1.0, 2.0)]:
            a = math.pow(ax, gamma - 1.0)
            q = ax / a if a > 0.0 else 0.0
            assert math.isfinite(q) and q <= ax + 2.0, (ax, gamma)


def test_regressions_report_each_case_worse_than_its_baseline() -> None:
    def run(alarms: int = 0, outputs: int = 0, pre: int = 0, error: str = "") -> dict[str, object]:
        return {
            "n": 2,
            "law": 0,
            "limited": 1,
            "alarms": alarms,
            "assertions_unknown": outputs,
            "preconditions_unknown": pre,
            "error": error,
        }

    base = {"runs": [run(pre=1)]}
    assert eva.regressions({"runs": [run(pre=1)]}, base) == []
    assert eva.regressions({"runs": [run(pre=0)]}, base) == []  # better is not a regression
    for worse in (run(alarms=1, pre=1), run(outputs=1, pre=1), run(pre=2), run(pre=1, error="frama-c failed")):
        (line,) = eva.regressions({"runs": [worse]}, base)
        assert line.startswith("n = 2, law 0, limited 1: ")
    (line,) = eva.regressions({"runs": [{**run(), "n": 3}]}, base)
    assert line.endswith("not in the baseline")


# ---- the delay predictor: the arm's guard (ntsmc_arm_rk4) ---------------------------------------------------

_U = 2.0**-53


def _gamma(k: int) -> float:
    return k * _U / (1.0 - k * _U)


def _det_and_floor(m1: float, m2: float, l1: float, l2: float, q2: float) -> tuple[float, float]:
    # det M of (48) as arm_terms_trig and ntsmc_la_det2 form it, and the guard's floor as arm_const_guarded forms
    # it (ntsmc_core.c), each operation in the C order
    c2 = math.cos(q2)
    l22m2, two_l1l2m2, l11m12, l1l2m2 = l2 * l2 * m2, 2.0 * l1 * l2 * m2, l1 * l1 * (m1 + m2), l1 * l2 * m2
    m11, m12, m22 = l22m2 + two_l1l2m2 * c2 + l11m12, l22m2 + l1l2m2 * c2, l22m2
    return m11 * m22 - m12 * m12, 0.5 * (l1 * l1) * (l2 * l2) * (m2 * m1)


def _k(m1: float, m2: float, l1: float, l2: float) -> float:
    return 1.0 + (m2 / m1) * (1.0 + l2 / l1) ** 2


def test_arm_guard_never_refuses_an_arm_of_the_box() -> None:
    # ntsmc_core.c, arm_const_guarded: the guard det M >= l1^2 l2^2 m2 m1 / 2 never refuses an arm with
    # K <= (1 - gamma_5) / (4 gamma_10); every arm of the box has a smaller K (the largest at m2 / m1 and l2 / l1
    # at their most), and over the box's corners and random arms det M clears the floor at every q2
    b = eva.box()
    lo, hi = b["arm_lo"], b["arm_hi"]
    k_box = _k(lo, hi, lo, hi)
    assert k_box <= (1.0 - _gamma(5)) / (4.0 * _gamma(10)) / 1e8  # eight orders of magnitude to spare
    rng = random.Random(20261226)
    q2s = [0.0, math.pi, -math.pi, 0.5 * math.pi, 1e-300, math.nextafter(math.pi, 0.0), 1e3, -1e3]
    arms = [(m1, m2, l1, l2) for m1 in (lo, hi) for m2 in (lo, hi) for l1 in (lo, hi) for l2 in (lo, hi)]
    arms += [tuple(10.0 ** rng.uniform(math.log10(lo), math.log10(hi)) for _ in range(4)) for _ in range(5000)]
    for arm in arms:
        for q2 in [*q2s, rng.uniform(-1e3, 1e3)]:
            det, floor = _det_and_floor(*arm, q2)
            assert det >= floor > 0.0 and math.isfinite(det), (arm, q2)


def test_arm_guard_rounding_bound_holds_inside_and_outside_the_box() -> None:
    # the derivation of the guard's factor: det M as formed is within 2 gamma_10 K L of the real det of its
    # cos q2 (exact rational arithmetic over the computed cos), for arms of every conditioning up to K ~ 1e17
    rng = random.Random(20261227)
    for _ in range(4000):
        m1, m2, l1, l2 = (10.0 ** rng.uniform(-3.0, 3.0) for _ in range(4))
        if rng.random() < 0.3:
            m1 = m2 * 10.0 ** rng.uniform(-17.0, -8.0)
        q2 = rng.choice([0.0, math.pi, rng.uniform(-4.0, 4.0)])
        det, _ = _det_and_floor(m1, m2, l1, l2, q2)
        c = Fraction(math.cos(q2))
        F = [Fraction(v) for v in (m1, m2, l1, l2)]
        L = F[2] ** 2 * F[3] ** 2 * F[1] * F[0]
        real = L + F[2] ** 2 * F[3] ** 2 * F[1] ** 2 * (1 - c * c)
        assert abs(Fraction(det) - real) <= Fraction(2.0 * _gamma(10) * _k(m1, m2, l1, l2)) * L * (1 + 1e-12)


def test_the_oracle_of_the_prediction_refuses_the_arms_the_fmu_refuses() -> None:
    # ntsmc.delay.nominal_step applies ntsmc_arm_rk4's guard as the FMU does (tests/test_native.py, TestArmRK4Guard,
    # the C side; tests/test_coupling.py the FMU's message), and the law's own rule refuses that arm's M0 there
    arm, x0 = ArmParams(m1=3e-16, m2=1.0, l1=1.0, l2=0.02), np.array([0.5, 0.0, 0.0, 0.0])
    det, floor = _det_and_floor(arm.m1, arm.m2, arm.l1, arm.l2, 0.0)
    assert 0.0 < det < floor and _k(arm.m1, arm.m2, arm.l1, arm.l2) > 2.2e14
    with pytest.raises(NotPositiveDefinite, match="singular to working precision"):
        nominal_step(arm, x0, [0.5, -0.25], 1e-4)
    M = native.arm_terms(arm, x0[:2], x0[2:])[0]
    assert "singular or not positive definite" in native.nominal_refusal(2, M)
    lib, e, tau = native._lib(), native.terms49(False, False), np.array([0.5, -0.25])
    for arm in (ArmParams(), ArmParams(m1=0.1, m2=10.0, l1=0.1, l2=10.0)):
        x = x0.copy()
        assert (
            lib.ntsmc_arm_rk4(
                ct.byref(native.arm_params(arm)), ct.byref(e), 0.0, 1e-2, 1, native._ptr(tau), native._ptr(x)
            )
            == 0
        )
        assert list(x) == list(nominal_step(arm, x0, tau, 1e-2))
