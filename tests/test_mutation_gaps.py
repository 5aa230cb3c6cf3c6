"""The kinds of bug a generated mutant plants where the rest of the suite does not look.

* The rule for M0 (fmu_src/core/ntsmc_linalg.h, ntsmc/linalg.py): the pivot and the symmetry thresholds pinned
  from both sides (the pivot between two adjacent doubles, the symmetry difference exactly on its threshold), at
  n = 2 and n = 3 with the near-singular pair on joints other than the first, in the C core and the Python
  solver alike; a valid, nearly singular M0 at n = 3 solved by the Cholesky path, to the bit in both.
* Late regimes: the implicit sign law inside its last band |s| < Ts·η (on joint 2), and the FMU's delay predictor
  under a reversing torque, through every regime of its correction's clamp, to the bit against ntsmc.delay.
* The FMU state: the step counter's upper bound from both sides; a Terminated state restored, and its ranges and
  clock checked as in step mode; every clause of the clock check broken alone in the machine state it applies to,
  and every machine-state value the FMU does not have.
* Every gain's range from both sides (each bound, one ulp either side, NaN, ±inf), on the last joint at n = 3 in
  the C core and on joint 2 through the FMU, against the registry's range; every choice's codes.
* The output check joint by joint: a surface that overflows on one joint past the first under a bounded torque.
* The delay compensation: a measurement of q̇ alone (q left as it was, or one joint's q̇) is a fresh one.
* The delay compensation's residual history past 2n in a restored state (no state the FMU produces), at n = 2, 3,
  6; the sampled gain (I6') with εᵀε on its floor exactly and one ulp either side, C core against the oracle.
"""

from __future__ import annotations

import ctypes as ct
import math
import struct
from pathlib import Path

import numpy as np
import pytest
from test_fmu_state_adversarial import LAYOUTS, H, Rig, _rig_in, field_table, stepped_rig
from test_fmu_state_adversarial import _fmu as layout_fmu
from test_fmu_state_integrity import _at, _put, _refuses

from ntsmc import actuator, native
from ntsmc.delay import HISTORY
from ntsmc.errors import NotPositiveDefinite
from ntsmc.laws import LAW_NAMES, make_law
from ntsmc.linalg import PIVOT_TOL, SYM_TOL, cholesky_factor, nominal_solve
from ntsmc.plants import ArmParams, ExternalModel, TwoLinkArm
from ntsmc.registry import GAINS, Range
from ntsmc.verification.fmu_twins import predictor

from fmi_driver import ERROR, OK, Instance

TERMINATED = 1 << 3  # the ModelState Terminated of fmu_src/fmi/model.h
INSTANTIATED = 1 << 0  # and Instantiated


def _refused_py(M: np.ndarray) -> bool:
    try:
        cholesky_factor(M)
    except NotPositiveDefinite:
        return True
    return False


def _refused_c(M: np.ndarray) -> bool:
    return native.nominal_refusal(M.shape[0], M) != ""


def _pair(m11: float, n: int, at: int) -> np.ndarray:
    """The block [[1, 1], [1, m11]] (pivot m11 − 1 at its second joint) on joints at, at + 1 of I_n."""
    M = np.eye(n)
    M[at : at + 2, at : at + 2] = [[1.0, 1.0], [1.0, m11]]
    return M


def _pivot_boundary() -> float:
    """The least double m11 whose second pivot m11 − 1 (exact: Sterbenz) the Python rule accepts, by stepping
    ulp by ulp from 1 + PIVOT_TOL: the doubles between it and the one below it hold the threshold."""
    m = 1.0 + PIVOT_TOL
    while not _refused_py(_pair(math.nextafter(m, 0.0), 2, 0)):
        m = math.nextafter(m, 0.0)
    while _refused_py(_pair(m, 2, 0)):
        m = math.nextafter(m, math.inf)
    return m


@pytest.mark.parametrize(("n", "at"), [(2, 0), (3, 1)])
def test_the_pivot_threshold_is_pinned_from_both_sides(n: int, at: int) -> None:
    edge = _pivot_boundary()
    below = math.nextafter(edge, 0.0)
    # the threshold lies between the two pivots, one ulp of 1 apart: within 3 % of PIVOT_TOL, both sides
    assert (below - 1.0) / below <= PIVOT_TOL < (edge - 1.0) / edge < 1.03 * PIVOT_TOL
    cases = {
        "the least accepted pivot": (edge, False),
        "one ulp below it": (below, True),
        "at half the threshold": (1.0 + 0.5 * PIVOT_TOL, True),
        "at twice the threshold": (1.0 + 2.0 * PIVOT_TOL, False),
    }
    for what, (m11, refused) in cases.items():
        M = _pair(m11, n, at)
        assert (_refused_py(M), _refused_c(M)) == (refused, refused), what


@pytest.mark.parametrize("n", [2, 3])
def test_the_symmetry_threshold_is_pinned_from_both_sides(n: int) -> None:
    # max|M| = 1 (the diagonal), so the threshold is SYM_TOL itself; M_ij − M_ji = d exactly for these d
    for d, refused in (
        (SYM_TOL, False),
        (0.5 * SYM_TOL, False),
        (2.0 * SYM_TOL, True),
        (math.nextafter(SYM_TOL, 1), True),
    ):
        M = np.eye(n)
        M[n - 1, n - 2] = d  # below the diagonal, on the last two joints: not the first
        assert abs(M[n - 1, n - 2] - M[n - 2, n - 1]) == d
        assert (_refused_py(M), _refused_c(M)) == (refused, refused), d


def test_a_nearly_singular_valid_m0_is_solved_at_n3() -> None:
    """C-TSMC at e = ė = 0 is u = M0 (q̈_d + M0⁻¹h0): with pivots 1, ~1e-9, 1 (condition number ~1e10: accepted,
    yet every sign and order of the substitution shows in M0⁻¹h0) the Python law and the C core agree to the bit,
    and M0⁻¹h0 agrees with an independent LU solve to cond·eps, with a factor 10 for the two algorithms' roundings."""
    M0 = _pair(1.0, 3, 1)
    M0[0, 0], M0[0, 1], M0[1, 0] = 4.0, 0.25, 0.25  # pivots 2, 0.984375 (exact), then M0[2,2] − 1/0.984375
    M0[2, 2] = 1.0 / 0.984375 + 1e-9
    h0 = np.array([0.3, -1.2, 0.7])
    x = np.asarray(nominal_solve(M0, h0))
    ref = np.linalg.solve(M0, h0)
    assert np.max(np.abs(x - ref)) <= 10 * np.linalg.cond(M0) * np.finfo(float).eps * np.max(np.abs(ref))
    model = ExternalModel(3)
    model.set(M0, h0)
    law = make_law("c-tsmc", model)
    z, qdd = np.zeros(3), np.array([0.5, -0.25, 1.5])
    u_py, _ = law.control(0.0, z, z, z, z, qdd, z)
    u_c, _ = native.control("c-tsmc", native.law_params("c-tsmc", n=3), 0.0, z, z, z, z, qdd, M0, h0)
    assert u_py.tolist() == u_c.tolist()
    # u − M0 q̈_d = M0 (−f) = M0 M0⁻¹h0 = h0 up to a backward-stable solve's residual, eps·‖M0‖·‖x‖ (a factor 10
    # for the two products' roundings): the solve is M0⁻¹, not another matrix
    tol = 10 * np.finfo(float).eps * np.abs(M0).sum(axis=1).max() * np.abs(x).max()
    assert np.max(np.abs(u_c - M0 @ qdd - h0)) <= tol


# ---- the late regimes: the implicit sign law inside its last band, the predictor under a reversing torque --------


def test_the_implicit_sign_law_inside_its_last_band_on_the_second_joint() -> None:
    """(P1) at 0 < |s₂| = 0.3 Ts η₂ < Ts η₂ (joint 2; joint 1 far outside): ψ₂ = 0.3, not sign(s₂) = 1, so
    the step plans ŝ₂ = s₂ − Ts η₂ ψ₂ = 0 on joint 2 and ŝ₁ = s₁ − Ts η₁ on joint 1 (the landing (I6) then
    aims at them). The C core and the Python law agree to the bit in both schemes: the band is what the
    step used."""

    Ts, t = 1e-3, 2.0
    eta = np.asarray(make_law("ntsmc-sign", TwoLinkArm(ArmParams())).eta, dtype=float) * np.ones(2)
    q, qdot = np.array([0.4, -0.2]), np.array([0.1, 0.05])
    # joint 2 on its reference in position (ε₂ = 0), so s₂ = ε̇₂ (3): put ε̇₂ = 0.3 Ts η₂
    qd, qd_dot = np.array([0.1, -0.2]), np.array([0.6, 0.05 - 0.3 * Ts * eta[1]])
    qd_ddot = np.array([0.2, -0.3])
    arm = ArmParams()
    M0, C0, G0 = native.arm_terms(arm, q, qdot)
    args = (Ts, t, q, qdot, qd, qd_dot, qd_ddot, M0.reshape(4), C0 + G0)
    out, planned = {}, {}
    for disc in ("implicit", "explicit"):
        tau, s, planned[disc] = native.control_step("ntsmc-sign", {"discretisation": disc}, *args)
        law = make_law("ntsmc-sign", TwoLinkArm(arm), discretisation=disc)
        if disc == "implicit":
            ptau, ps, _, _ = law.control_step(Ts, t, q, qdot, qd, qd_dot, qd_ddot, actuator.ActuatorState.zero(2))
        else:  # the defaults: the law itself (ntsmc.actuator.wrap)
            ptau, ps = law.control(t, q, qdot, qd, qd_dot, qd_ddot, np.zeros(2))
        np.testing.assert_array_equal(ptau, tau)
        np.testing.assert_array_equal(ps, s)
        out[disc] = tau
    assert abs(s[1] - 0.3 * Ts * eta[1]) <= 1e-12 and abs(s[0]) > Ts * eta[0]
    # the state's planned s (z[2], δ̂[2], ŝ[2], primed): inside the band exactly 0, outside one step Ts η₁ closer
    spred = planned["implicit"][4:6]
    assert spred[1] == 0.0
    assert spred[0] == s[0] - Ts * eta[0]
    assert not np.array_equal(out["implicit"], out["explicit"])  # the implicit step is not the explicit law


@pytest.mark.parametrize("v", [2, 3])
def test_the_estimate_under_a_reversing_torque_is_the_prediction_to_the_bit(v: int) -> None:
    """The FMU's stale estimate is ntsmc.delay's, bit for bit, while the torque reverses every step (the
    measurements alternate about the reference, growing, then shrinking) and then drifts: the correction then
    takes an older residual (the nearest torque level) and the newest, over a history that fills and drops its
    oldest, which a run whose torque never reverses, or shorter than the history, leaves unexercised. The run is
    ntsmc verify's (fmu-twins)."""
    p = predictor(v)
    assert p["max_abs_difference"] == 0.0
    assert p["pick_regimes"] == {"newest": True, "older": True, "history_full": True}


# ---- the FMU state: the step counter's bound from both sides, a Terminated state restored and checked ---------


def _u64(data: bytes, table: dict, name: str) -> int:
    return struct.unpack_from("<Q", data, _at(table, name))[0]


def _f64(data: bytes, table: dict, name: str) -> float:
    return struct.unpack_from("<d", data, _at(table, name))[0]


def _clocked(data: bytes, table: dict, steps: int) -> bytes:
    """The state with nSteps = steps and the time doStep would then hold, outputs marked stale (so the cached
    outputs, which belong to the old time, are never compared)."""
    t = _f64(data, table, "stepBase") + float(steps) * _f64(data, table, "stepSize")
    raw = _put(data, _at(table, "nSteps"), struct.pack("<Q", steps))
    raw = _put(raw, _at(table, "time"), struct.pack("<d", t))
    return _put(raw, _at(table, "isDirtyValues"), struct.pack("<i", 1))


@pytest.mark.parametrize("layout_name", ["fmi2", "fmi3"])
def test_the_step_counter_bound_is_pinned_from_both_sides(layout_name: str, tmp_path: Path) -> None:
    """nSteps ≤ 2^53 (where (double)nSteps is still exact): 2^53 steps with the matching time are restored,
    2^53 + 1 (whose double is 2^53 again, so the time matches too) is refused naming the bound."""
    layout = LAYOUTS[layout_name]
    rig = stepped_rig(layout_fmu(layout, tmp_path), layout)
    table = field_table(layout)
    try:
        data = rig.serialize()
        status, state = rig.deserialize(_clocked(data, table, 1 << 53))
        assert status == OK, rig.inst.text()
        assert rig.inst.free_state(state) == OK
        _refuses(rig, _clocked(data, table, (1 << 53) + 1), "nSteps", "2^53")
    finally:
        rig.free()


@pytest.mark.parametrize("layout_name", ["fmi2", "fmi3", "fmi3-array-n8"])
def test_a_terminated_state_is_restored_and_checked_as_a_stepping_one(layout_name: str, tmp_path: Path) -> None:
    """A state saved after Terminate restores into a fresh instance as Terminated (doStep refused there, its
    outputs the saved ones); a gain out of its range or an inconsistent step counter in it is refused, as in
    step mode: the parameters' ranges and the clock apply to a Terminated state too."""
    layout = LAYOUTS[layout_name]
    fmu = layout_fmu(layout, tmp_path)
    rig = stepped_rig(fmu, layout)
    table = field_table(layout)
    other = stepped_rig(fmu, layout, steps=3)
    try:
        assert rig.inst.terminate() == OK
        outputs = rig.outputs()
        data = rig.serialize()
        assert struct.unpack_from("<i", data, _at(table, "machineState"))[0] == TERMINATED
        status, state = other.deserialize(data)
        assert status == OK and other.inst.set_state(state) == OK and other.inst.free_state(state) == OK
        assert other.outputs() == outputs
        n0 = len(other.inst.messages)
        assert other.inst.do_step(other.k * H, H) == ERROR and "Terminated" in other.inst.since(n0)
        _refuses(rig, _put(data, _at(table, "k1"), struct.pack("<d", -1.0)), "k1")
        _refuses(rig, _put(data, _at(table, "nSteps"), struct.pack("<Q", _u64(data, table, "nSteps") + 1)), "nSteps")
    finally:
        rig.free()
        other.free()


# the choices, any integer until initialization ends, and their code counts
AFTER_INIT = {"law": len(LAW_NAMES), **{k: len(g.choices) for k, g in GAINS.items() if g.choices}}


@pytest.mark.parametrize("layout_name", ["fmi2", "fmi3", "fmi3-array-n8"])
@pytest.mark.parametrize("key", AFTER_INIT)
def test_a_choice_out_of_its_codes_is_checked_exactly_once_initialization_ended(
    layout_name: str, key: str, tmp_path: Path
) -> None:
    """A choice (law, anti_windup, discretisation) holds any integer before ExitInitializationMode, as its setter
    takes it, and one of its codes from then on: a state in initialization mode with the code one past the last
    is restored (and refused by ExitInitializationMode, the choice named); the same patch of a Terminated state
    and of a stepping one is refused naming the choice."""
    layout = LAYOUTS[layout_name]
    fmu = layout_fmu(layout, tmp_path)
    table = field_table(layout)
    bad = struct.pack("<i", AFTER_INIT[key])
    rig, _ = _rig_in("initialization", fmu, layout)
    try:
        # outputs marked stale: clean cached outputs are checked against a recomputation, which the bad code refuses
        data = _put(rig.serialize(), _at(table, "isDirtyValues"), struct.pack("<i", 1))
        status, state = rig.deserialize(_put(data, _at(table, key), bad))
        assert status == OK, rig.inst.text()
        assert rig.inst.set_state(state) == OK and rig.inst.free_state(state) == OK, rig.inst.text()
        n0 = len(rig.inst.messages)
        assert rig.inst.exit_init() == ERROR and key in rig.inst.since(n0), rig.inst.since(n0)
    finally:
        rig.free()
    for mode in ("step", "terminated"):
        rig, _ = _rig_in(mode, fmu, layout)
        try:
            _refuses(rig, _put(rig.serialize(), _at(table, key), bad), key)
        finally:
            rig.free()


# ---- every range bound of the C core's parameter check, from both sides, on the last of three joints ------------


def _probes(r: Range) -> list[float]:
    """Each bound, the doubles next to it on either side, and NaN and ±inf."""
    out = [r.lo, math.nextafter(r.lo, math.inf), math.nextafter(r.lo, -math.inf), math.nan, math.inf, -math.inf]
    if math.isfinite(r.hi):
        out += [r.hi, math.nextafter(r.hi, math.inf), math.nextafter(r.hi, -math.inf)]
    return out


@pytest.mark.parametrize("key", [k for k, g in GAINS.items() if not g.choices])
def test_every_gain_bound_is_the_registrys_from_both_sides_in_the_c_core(key: str) -> None:
    """ntsmc_law_params_check accepts exactly the values the registry's range holds: at each bound, one ulp
    inside and one outside, NaN and ±inf; a per-joint gain on joint 3 of n = 3 (every joint is checked, not only
    the first), refused with −1 (the header's contract) and a message naming the gain."""
    lib = native._lib()
    r = GAINS[key].range
    for v in _probes(r):
        p = native.law_params("st-ntsmc", n=3)
        if GAINS[key].shape == "joint":
            getattr(p, key)[2] = v
        else:
            setattr(p, key, v)
        msg = ct.create_string_buffer(512)
        rc = lib.ntsmc_law_params_check(ct.byref(p), msg, 512)
        assert rc == (0 if r.contains(v) else -1), (key, v, msg.value)
        assert rc == 0 or key.encode() in msg.value, msg.value


@pytest.mark.parametrize("key", [k for k, g in GAINS.items() if g.choices])
def test_every_choice_code_is_the_registrys_in_the_c_core(key: str) -> None:
    lib = native._lib()
    for code in range(-1, len(GAINS[key].choices) + 1):
        p = native.law_params("st-ntsmc", n=3)
        setattr(p, key, code)
        msg = ct.create_string_buffer(512)
        rc = lib.ntsmc_law_params_check(ct.byref(p), msg, 512)
        assert rc == (0 if 0 <= code < len(GAINS[key].choices) else -1), (key, code, msg.value)


@pytest.mark.parametrize("v", [2, 3])
def test_every_gain_bound_is_the_registrys_from_both_sides_through_the_fmu(unzipped_fmu, v: int) -> None:
    """The controller FMU accepts (the set and ExitInitializationMode both OK) exactly the values the registry's
    range holds, on joint 2 of a per-joint gain, at each bound and one ulp either side, NaN and ±inf."""
    fmu = unzipped_fmu("controller", v)
    for key, g in GAINS.items():
        if g.choices:
            continue
        name = f"{key}[2]" if g.shape == "joint" else key
        for x in _probes(g.range):
            inst = Instance(fmu, name="c")
            try:
                assert inst.enter_init(0.0) == OK, inst.text()
                accepted = inst.set([name], [x]) == OK and inst.exit_init() == OK
                assert accepted == g.range.contains(x), (name, x, inst.text())
            finally:
                inst.free()


def test_the_implicit_scheme_is_accepted_for_exactly_its_two_laws() -> None:
    lib = native._lib()
    for law in LAW_NAMES:
        p = native.law_params(law, n=3)
        p.discretisation = 1  # implicit
        msg = ct.create_string_buffer(512)
        rc = lib.ntsmc_law_params_check(ct.byref(p), msg, 512)
        assert rc == (0 if law in ("st-ntsmc", "ntsmc-sign") else -1), (law, msg.value)


def test_a_refused_loop_configuration_returns_the_headers_codes() -> None:
    """ntsmc_loop_config_check has ntsmc_law_params_check's contract (0, else −1 and the reason); the loop itself
    returns −2 for a configuration the check refuses (ntsmc_core.h). An all-zero configuration has n = 0."""
    lib = native._lib()
    cfg = native.LoopConfigC()
    msg = ct.create_string_buffer(512)
    assert lib.ntsmc_loop_config_check(ct.byref(cfg), msg, 512) == -1
    assert b"n = 0" in msg.value


def test_the_implicit_super_twisting_step_from_a_primed_state_on_every_joint() -> None:
    """With the implicit scheme primed (δ̂, ŝ from the last sample), the estimate δ̂ ← δ̂ + (s − ŝ)/Ts uses each
    joint's own δ̂ and ŝ: distinct values per joint, the C core and the Python law to the bit."""
    arm = ArmParams()
    q, qdot = np.array([0.4, -0.2]), np.array([0.1, 0.05])
    qd, qd_dot, qd_ddot = np.array([0.35, -0.1]), np.array([0.2, -0.3]), np.array([0.2, -0.3])
    M0, C0, G0 = native.arm_terms(arm, q, qdot)
    Ts, t = 1e-3, 0.7
    z, dhat, spred = np.array([0.3, -0.7]), np.array([2.0, -5.0]), np.array([0.01, -0.04])
    state = np.concatenate([z, dhat, spred, [1.0]])
    tau, s, nxt = native.control_step(
        "st-ntsmc", {"discretisation": "implicit"}, Ts, t, q, qdot, qd, qd_dot, qd_ddot, M0.reshape(4), C0 + G0, state
    )
    law = make_law("st-ntsmc", TwoLinkArm(arm), discretisation="implicit")
    pst = actuator.ActuatorState(z.copy(), dhat.copy(), spred.copy(), True)
    ptau, ps, _, pnext = law.control_step(Ts, t, q, qdot, qd, qd_dot, qd_ddot, pst)
    np.testing.assert_array_equal(ptau, tau)
    np.testing.assert_array_equal(ps, s)
    np.testing.assert_array_equal(np.concatenate([pnext.z, pnext.dhat, pnext.spred]), nxt[:6])
    # and the primed estimate is what entered: starting unprimed gives another torque
    cold, _, _ = native.control_step(
        "st-ntsmc",
        {"discretisation": "implicit"},
        Ts,
        t,
        q,
        qdot,
        qd,
        qd_dot,
        qd_ddot,
        M0.reshape(4),
        C0 + G0,
        np.concatenate([z, dhat, spred, [0.0]]),
    )
    assert np.all(cold != tau)


@pytest.mark.parametrize("v", [2, 3])
def test_the_reference_frequency_bound_is_pinned_from_both_sides_through_the_fmu(unzipped_fmu, v: int) -> None:
    """omega of the built-in reference is finite and ≥ 0 rad/s: 0 (a constant reference) and −0 are taken, the
    double below 0, NaN and ±inf refused with omega named; the closed side of the bound is its own probe."""
    fmu = unzipped_fmu("controller", v)
    below = math.nextafter(0.0, -math.inf)
    for x, taken in [(0.0, True), (-0.0, True), (5e-324, True), (below, False), (math.nan, False)] + [
        (math.inf, False),
        (-math.inf, False),
    ]:
        inst = Instance(fmu, name="c")
        try:
            assert inst.enter_init(0.0) == OK, inst.text()
            accepted = inst.set(["omega"], [x]) == OK and inst.exit_init() == OK
            assert accepted == taken, (x, inst.text())
            assert taken or "omega" in inst.text(), inst.text()
        finally:
            inst.free()


@pytest.mark.parametrize("layout_name", ["fmi2", "fmi3"])
@pytest.mark.parametrize("start", [0.0, 4.0])
def test_the_step_base_tolerance_is_pinned_from_both_sides(layout_name: str, start: float, tmp_path: Path) -> None:
    """A restored stepping state's stepBase may lie below startTime by the time tolerance 1e-9 s times
    max(1, |startTime|) (a master's rounding of the start), no more: half of it is restored, one and a half times
    it refused naming stepBase; at startTime = 0 and at startTime = 4, where the relative tolerance applies."""
    layout = LAYOUTS[layout_name]
    rig = stepped_rig(layout_fmu(layout, tmp_path), layout)
    table = field_table(layout)
    tol = 1e-9 * max(1.0, abs(start))
    try:
        data = rig.serialize()
        steps, h = _u64(data, table, "nSteps"), _f64(data, table, "stepSize")

        def shifted(below: float) -> bytes:
            base = start - below
            raw = _put(data, _at(table, "startTime"), struct.pack("<d", start))
            raw = _put(raw, _at(table, "stepBase"), struct.pack("<d", base))
            raw = _put(raw, _at(table, "time"), struct.pack("<d", base + float(steps) * h))
            return _put(raw, _at(table, "isDirtyValues"), struct.pack("<i", 1))

        status, state = rig.deserialize(shifted(0.5 * tol))
        assert status == OK, rig.inst.text()
        assert rig.inst.free_state(state) == OK
        _refuses(rig, shifted(1.5 * tol), "stepBase")
    finally:
        rig.free()


@pytest.mark.parametrize("v", [2, 3])
@pytest.mark.parametrize("start", [0.0, 1.5, 6.0])
def test_the_communication_point_tolerance_is_pinned_from_both_sides(unzipped_fmu, v: int, start: float) -> None:
    """doStep takes a currentCommunicationPoint within 1e-9 s times max(1, |t|) of the FMU's time t (a master's
    accumulated rounding) and refuses one further off, naming both times: 0.9 and 1.1 times the tolerance, at
    t = 0, at 1.5 (inside (1, 2]: a relative tolerance only once |t| > 1) and at 6."""
    tol = 1e-9 * max(1.0, abs(start))
    for off, taken in [(0.9 * tol, True), (-0.9 * tol, True), (1.1 * tol, False), (-1.1 * tol, False)]:
        inst = Instance(unzipped_fmu("controller", v), name="c")
        try:
            inst.init(start)
            n0 = len(inst.messages)
            assert (inst.do_step(start + off, 1e-3) == OK) == taken, (off, inst.since(n0))
            assert taken or "currentCommunicationPoint" in inst.since(n0), inst.since(n0)
        finally:
            inst.free()


def test_the_array_fmus_n_reads_back_as_set_in_configuration_mode(tmp_path: Path) -> None:
    """In configuration mode n holds what the master set, even a count outside 1..8, which only
    ExitConfigurationMode refuses: n's value reference maps to its element before any joint count applies."""
    fmu = layout_fmu(LAYOUTS["fmi3-array-n8"], tmp_path)
    inst = Instance(fmu, name="c", logging_on=True)
    try:
        assert inst.fn("fmi3EnterConfigurationMode")(inst.c) == OK
        for n in (9, 0, -3, 8):
            assert inst.set(["n"], [n]) == OK, inst.text()
            assert inst.get(["n"], "Int32") == (OK, [n]), inst.text()
        assert inst.set(["n"], [9]) == OK
        n0 = len(inst.messages)
        assert inst.fn("fmi3ExitConfigurationMode")(inst.c) == ERROR and "n = 9" in inst.since(n0), inst.since(n0)
    finally:
        inst.free()


@pytest.mark.parametrize("layout_name", ["fmi2", "fmi3", "fmi3-array-n8"])
def test_a_state_before_initialization_has_the_clock_its_fmi_version_gives(layout_name: str, tmp_path: Path) -> None:
    """Before initialization the clock has not started: nSteps, stepSize, startTime 0 and time = stepBase. FMI 2.0's
    fmi2SetupExperiment sets time = stepBase = its start time there, so an Instantiated FMI 2.0 state at time 5 s is
    one the FMU makes and restores; FMI 3.0 has no such call, so the same state is refused in FMI 3.0 (and its
    time = stepBase = 0 restored)."""
    layout = LAYOUTS[layout_name]
    rig = Rig(layout_fmu(layout, tmp_path), layout.n_array)
    table = field_table(layout)
    try:
        fmi2 = rig.inst.fmi == 2
        if fmi2:
            assert rig.inst.setup(5.0) == OK, rig.inst.text()
        data = rig.serialize()
        assert struct.unpack_from("<i", data, _at(table, "machineState"))[0] == INSTANTIATED
        at5 = data
        for name in ("time", "stepBase"):
            at5 = _put(at5, _at(table, name), struct.pack("<d", 5.0))
        assert (at5 == data) == fmi2  # the state FMI 2.0's setup made
        status, state = rig.deserialize(at5 if fmi2 else data)
        assert status == OK and rig.inst.set_state(state) == OK and rig.inst.free_state(state) == OK, rig.inst.text()
        if not fmi2:
            _refuses(rig, at5, "the clock has not started before initialization")
    finally:
        rig.free()


# Ts = 4.6e15 * 2^-66 s (6.23e-5 s) is chosen so that 1e-9 Ts rounds to exactly 4.6e6 * 2^-66, a multiple of Ts's
# ulp: Ts ± 1e-9 Ts is then a double whose distance from Ts is exactly the implicit step's tolerance 1e-9 Ts
EDGE_TS = math.ldexp(4_600_000_000_000_000, -66)
EDGE_D = math.ldexp(4_600_000, -66)
EDGE_ULP = math.ldexp(1, -66)


@pytest.mark.parametrize("v", (2, 3))
@pytest.mark.parametrize("sign", (1.0, -1.0), ids=("longer", "shorter"))
def test_the_implicit_step_size_tolerance_is_pinned_from_both_sides(unzipped_fmu, v: int, sign: float) -> None:
    """The implicit discretisation takes a communication step h with |h - Ts| <= 1e-9 Ts, Ts's own: h at the bound
    exactly is accepted, one ulp beyond it refused with the reason, longer and shorter than Ts."""
    assert 1e-9 * EDGE_TS == EDGE_D and abs((EDGE_TS + sign * EDGE_D) - EDGE_TS) == EDGE_D  # the edge is exact
    for h, status in ((EDGE_TS + sign * EDGE_D, OK), (EDGE_TS + sign * (EDGE_D + EDGE_ULP), ERROR)):
        with Instance(unzipped_fmu("controller", v), name="edge") as f:
            assert f.enter_init() == OK
            assert f.set(["discretisation"], [1]) == OK and f.set(["Ts"], [EDGE_TS]) == OK, f.text()
            assert f.exit_init() == OK, f.text()
            assert f.set(["q[1]", "q[2]"], [1.3, 0.3]) == OK
            n0 = len(f.messages)
            assert f.do_step(0.0, h) == status, (h, f.text())
            if status == ERROR:
                assert "differs from Ts" in f.since(n0), f.since(n0)


def test_the_implicit_sign_step_keeps_each_joints_integral_state() -> None:
    """NTSMC sign has no integral: its implicit step carries z over unchanged, each joint its own (z = (0.3, −0.7),
    joint 2's different from joint 1's), while it plans ŝ and primes the estimate."""
    Ts, t = 1e-3, 2.0
    q, qdot = np.array([0.4, -0.2]), np.array([0.1, 0.05])
    qd, qd_dot, qd_ddot = np.array([0.1, -0.2]), np.array([0.6, 0.3]), np.array([0.2, -0.3])
    M0, C0, G0 = native.arm_terms(ArmParams(), q, qdot)
    z = [0.3, -0.7]
    state = np.array([*z, 0.0, 0.0, 0.0, 0.0, 0.0])  # z, δ̂, ŝ, primed = 0
    args = (Ts, t, q, qdot, qd, qd_dot, qd_ddot, M0.reshape(4), C0 + G0)
    _, _, nxt = native.control_step("ntsmc-sign", {"discretisation": "implicit"}, *args, state)
    assert nxt[:2].tolist() == z
    assert nxt[6] == 1.0  # primed: the step ran the implicit branch


# ---- the residual history of the FMU state beyond the joints -------------------------------------------------


@pytest.mark.parametrize("layout_name", ["fmi2", "fmi3", "fmi2-n3", "fmi2-n6"])
def test_a_residual_beyond_the_joints_in_a_restored_state_is_refused(layout_name: str, tmp_path: Path) -> None:
    """The delay compensation's residual history holds HISTORY rows of measured minus predicted (q, q̇): 2n
    doubles of each row's 2·NTSMC_NMAX. The FMU never writes the elements past 2n of a row (they keep their
    start value 0), so a state holding a finite value there, validly checksummed, is no state the FMU can
    produce: refused naming the element, each of them in every row, at two, three and six joints (the last
    element beyond 2n of a row is NTSMC_NMAX's own, at n = 6 the buffer's end)."""
    layout = LAYOUTS[layout_name]
    table = field_table(layout)
    rig = stepped_rig(layout_fmu(layout, tmp_path), layout)
    try:
        n = rig.n
        (f,) = [f for f in table["fields"] if f["name"] == "delay.residual"]
        width = f["count"] // HISTORY
        data = rig.serialize()
        assert f["count"] == HISTORY * width and width > 2 * n
        residual = [struct.unpack_from("<d", data, _at(table, "delay.residual", k))[0] for k in range(f["count"])]
        assert any(residual[: 2 * n])  # the newest row measured on the joints
        beyond = [k for k in range(f["count"]) if k % width >= 2 * n]
        assert not any(residual[k] for k in beyond)  # the start value past the joints, in every row
        for k in beyond:
            patched = _put(data, _at(table, "delay.residual", k), struct.pack("<d", 1e-3))
            _refuses(rig, patched, f"delay.residual[{k + 1}]", "not a state the FMU can produce")
    finally:
        rig.free()


# ---- the sampled gain (I6') at its floor exactly ----------------------------------------------------------------


@pytest.mark.parametrize("n", [1, 3])
def test_the_sampled_gain_at_its_floor_exactly_keeps_the_shape_factor(n: int) -> None:
    """(I6'): r = εᵀε is floored where r < ε_g², so at r = ε_g² exactly it is not floored and the last factor is
    1 − 2α εᵢ²/r, not the floored 1. With ε = (ε_g, 0, ...) r is ε_g·ε_g, the floor's own product, to the bit; one
    ulp of ε_g below it floors, one above does not. The C core is the oracle to the bit on each side, and at the
    floor the gain of joint 1 is 1 + Ts/2 (β₁ + β₂ e^(−λt) r^(−α) (1 − 2α)), below the floored 1 + Ts/2 (β₁ + β₂
    e^(−λt) r^(−α))."""
    fn = native._lib().ntsmc_act_sampled_gain
    D = ct.POINTER(ct.c_double)
    fn.argtypes = [ct.c_int, ct.c_double, ct.c_double, D, D, D, *[ct.c_double] * 3, D]
    fn.restype = None
    Ts, t, alpha, lam, guard = 1e-3, 0.25, 0.3, 2.0, 1e-6
    beta1, beta2 = np.linspace(2.0, 5.0, n), np.linspace(40.0, 10.0, n)

    def gains(e1: float) -> tuple[np.ndarray, np.ndarray]:
        eps = np.zeros(n)
        eps[0] = e1
        g_c = np.full(n, np.nan)
        fn(n, Ts, t, *(a.ctypes.data_as(D) for a in (eps, beta1, beta2)), alpha, lam, guard, g_c.ctypes.data_as(D))
        return g_c, actuator.sampled_gain(Ts, t, eps, beta1, beta2, alpha, lam, guard)

    below, above = math.nextafter(guard, 0.0), math.nextafter(guard, 1.0)
    assert below * below < guard * guard < above * above
    decay_ra = math.exp(-lam * t) * math.pow(guard * guard, -alpha)
    floored = 1.0 + 0.5 * Ts * (beta1[0] + beta2[0] * (decay_ra * 1.0))
    at_floor = 1.0 + 0.5 * Ts * (beta1[0] + beta2[0] * (decay_ra * (1.0 - 2.0 * alpha)))
    for e1 in (below, guard, above):
        g_c, g_py = gains(e1)
        assert g_c.tolist() == g_py.tolist(), e1
    assert gains(below)[0][0] == floored
    assert gains(guard)[0][0] == at_floor < floored
    assert gains(above)[0][0] < floored  # not floored: the shape factor 1 − 2α < 1 again


# ---- the FMU state: every clause of the clock check, in every machine state it applies to ----------------------


def _machine_state_rig(fmu, layout, mode: str) -> Rig:
    """A rig left in `mode`: before initialization, in it (start time 0.25 s, so that startTime, time and
    stepBase are not 0), in step mode before its first step, or after 5 steps."""
    rig = Rig(fmu, layout.n_array)
    rig.configure()
    if mode == "instantiated":
        return rig
    assert rig.inst.enter_init(0.25) == OK, rig.inst.text()
    if rig.array:  # the built-in nominal model is the two-link arm: n joints feed M0 (identity), h0 (0)
        assert rig.set("use_external_model", [True]) == OK, rig.inst.text()
    if mode == "initialization":
        return rig
    assert rig.inst.exit_init() == OK, rig.inst.text()
    if mode == "stepped":
        for k in range(5):
            assert rig.measurement(k) == OK and rig.inst.do_step(0.25 + k * H, H) == OK, rig.inst.text()
    return rig


# (machine state, the fields set, the reason the refusal gives): each edit breaks one clause and only it
_CLOCK_CLAUSES = [
    ("instantiated", {"isDirtyValues": ("<i", 0)}, "outputs are never computed before initialization"),
    ("instantiated", {"nSteps": ("<Q", 1)}, "the clock has not started before initialization"),
    ("instantiated", {"stepSize": ("<d", H)}, "the clock has not started before initialization"),
    ("instantiated", {"startTime": ("<d", 0.5)}, "the clock has not started before initialization"),
    ("instantiated", {"time": ("<d", 0.5)}, "the clock has not started before initialization"),
    ("instantiated", {"stepBase": ("<d", 0.5)}, "the clock has not started before initialization"),
    ("initialization", {"nSteps": ("<Q", 1)}, "in initialization mode time = startTime = stepBase"),
    ("initialization", {"stepSize": ("<d", H)}, "in initialization mode time = startTime = stepBase"),
    ("initialization", {"time": ("<d", 0.5)}, "in initialization mode time = startTime = stepBase"),
    ("initialization", {"stepBase": ("<d", 0.5)}, "in initialization mode time = startTime = stepBase"),
    ("initialization", {"startTime": ("<d", 0.5)}, "in initialization mode time = startTime = stepBase"),
    ("step", {"stepSize": ("<d", H)}, "before the first step time = startTime = stepBase"),
    ("step", {"time": ("<d", 0.5)}, "before the first step time = startTime = stepBase"),
    ("step", {"stepBase": ("<d", 0.5)}, "before the first step time = startTime = stepBase"),
    ("step", {"startTime": ("<d", 0.5)}, "before the first step time = startTime = stepBase"),
    ("stepped", {"stepSize": ("<d", 0.0)}, "stepSize: after a step it is the step size, > 0"),
    ("stepped", {"stepSize": ("<d", -H)}, "stepSize: after a step it is the step size, > 0"),
    ("stepped", {"stepSize": ("<d", 2 * H)}, "time must be stepBase + nSteps * stepSize"),
    ("stepped", {"nSteps": ("<Q", 4)}, "time must be stepBase + nSteps * stepSize"),
]


@pytest.mark.parametrize("layout_name", ["fmi2", "fmi3", "fmi3-array-n8"])
@pytest.mark.parametrize(("mode", "edit", "reason"), _CLOCK_CLAUSES)
def test_every_clause_of_the_clock_check_is_refused_with_its_reason(
    layout_name: str, mode: str, edit: dict, reason: str, tmp_path: Path
) -> None:
    """A state whose clock breaks one clause of the check of its machine state (the clock has not started before
    initialization; time = startTime = stepBase in initialization mode and before the first step; after a step a
    step size > 0 and time = stepBase + nSteps·stepSize) is refused naming that clause, the instance unchanged;
    the same state unedited is restored. FMI 2.0's fmi2SetupExperiment sets time = stepBase before
    initialization, so those two edits alone make a state FMI 2.0 reaches (and restores)."""
    layout = LAYOUTS[layout_name]
    rig = _machine_state_rig(layout_fmu(layout, tmp_path), layout, mode)
    table = field_table(layout)
    try:
        data = rig.serialize()
        status, state = rig.deserialize(data)
        assert status == OK and rig.inst.free_state(state) == OK, rig.inst.text()
        edited = data
        for name, (fmt, value) in edit.items():
            edited = _put(edited, _at(table, name), struct.pack(fmt, value))
        assert edited != data
        reachable = rig.inst.fmi == 2 and mode == "instantiated" and set(edit) <= {"time", "stepBase"}
        if reachable:  # time = stepBase = 0.5 with the other 0: the state fmi2SetupExperiment(0.5) leaves
            both = _put(
                _put(data, _at(table, "time"), struct.pack("<d", 0.5)), _at(table, "stepBase"), struct.pack("<d", 0.5)
            )
            status, state = rig.deserialize(both)
            assert status == OK and rig.inst.free_state(state) == OK, rig.inst.text()
        _refuses(rig, edited, "is not one the FMU can reach", reason)
    finally:
        rig.free()


@pytest.mark.parametrize("layout_name", ["fmi2", "fmi3", "fmi3-array-n8"])
def test_a_machine_state_the_fmu_does_not_have_is_refused(layout_name: str, tmp_path: Path) -> None:
    """machineState holds one bit of the instance's states: 0, two bits at once, the event and clock activation
    modes (no state of an FMU that is not clocked), a bit past them and -1 are refused, naming the value; so is
    configuration mode in a layout without structural parameters, which the array FMU restores."""
    layout = LAYOUTS[layout_name]
    rig = _machine_state_rig(layout_fmu(layout, tmp_path), layout, "instantiated")
    table = field_table(layout)
    try:
        data = rig.serialize()
        at = _at(table, "machineState")
        for value in (0, INSTANTIATED | TERMINATED, 1 << 5, 1 << 6, 1 << 7, -1):
            _refuses(rig, _put(data, at, struct.pack("<i", value)), f"machineState = {value}", "not a machine state")
        configuration = _put(data, at, struct.pack("<i", 1 << 4))
        if layout.n_array is None:
            _refuses(rig, configuration, f"machineState = {1 << 4}", "not a machine state")
        else:
            status, state = rig.deserialize(configuration)
            assert status == OK and rig.inst.free_state(state) == OK, rig.inst.text()
    finally:
        rig.free()


# ---- the delay compensation: a measurement of q̇ alone is a fresh measurement -------------------------------


def _inputs(rig: Rig, base: str) -> list[float]:
    """The values the instance holds for the input `base` (q or qdot) on every joint."""
    if rig.array:
        vr, values = (ct.c_uint * 1)(rig.inst.vr[base]), (ct.c_double * rig.n)()
        status = rig.inst.lib["GetFloat64"](rig.inst.c, vr, 1, values, rig.n)
    else:
        status, values = rig.inst.get(rig.names(base), "Float64")
    assert status == OK, rig.inst.text()
    return list(values)


@pytest.mark.parametrize(("layout_name", "last_only"), [("fmi2", False), ("fmi2-n3", True), ("fmi3-array-n8", False)])
def test_a_measurement_of_qdot_alone_is_fresh(layout_name: str, last_only: bool, tmp_path: Path) -> None:
    """With the delay compensation on, the law uses the inputs q, q̇ when the master has set either since the last
    doStep, else the estimate. A master that sets q̇ alone (q left as it was; at n = 3 only the last joint's q̇)
    makes the measurement fresh: the law gives the torque of a twin that sets q to the values it holds and the
    same q̇, not that of a twin that sets nothing (which the estimate drives)."""
    layout = LAYOUTS[layout_name]
    fmu = layout_fmu(layout, tmp_path)
    alone, both, none = rigs = [stepped_rig(fmu, layout, steps=8) for _ in range(3)]
    try:
        n = alone.n
        qdot = _inputs(alone, "qdot")
        qdot[-1] += 0.25
        if not last_only:
            qdot = [v - 0.1 for v in qdot]
        if last_only:
            assert alone.inst.set([f"qdot[{n}]"], [qdot[-1]]) == OK, alone.inst.text()
        else:
            assert alone.set("qdot", qdot) == OK, alone.inst.text()
        assert both.set("q", _inputs(both, "q")) == OK and both.set("qdot", qdot) == OK, both.inst.text()
        fresh, twin, stale = alone.outputs(), both.outputs(), none.outputs()
        assert fresh[0] == twin[0] == stale[0] == OK
        assert fresh == twin
        assert fresh[1][:n] != stale[1][:n]  # tau: the inputs' against the estimate's
    finally:
        for rig in rigs:
            rig.free()


# ---- the outputs' finiteness check, joint by joint ------------------------------------------------------------


@pytest.mark.parametrize("layout_name", ["fmi2", "fmi2-n3", "fmi3-array-n8"])
@pytest.mark.parametrize("law", [1, 2], ids=["ntsmc-sign", "ntsmc-sat"])
def test_a_surface_that_overflows_on_one_joint_under_a_bounded_torque_is_refused(
    layout_name: str, law: int, tmp_path: Path
) -> None:
    """The sign and saturation laws bound their switching term, so a measurement far off the reference on one joint
    (q_j = 1.6e307, whose surface (3) s_j = ė_j + λ e_j passes the largest double) leaves every torque finite while
    s_j is not. The output check is joint by joint: the read is refused naming tau[j] (finite) and s[j] = inf, for
    every joint past the first; with the measurement back, the outputs are the earlier ones."""
    layout = LAYOUTS[layout_name]
    fmu = layout_fmu(layout, tmp_path)
    probe = Rig(fmu, layout.n_array, name="count")
    joints = probe.n
    probe.free()
    for j in range(1, joints):
        rig = Rig(fmu, layout.n_array, name=f"joint{j + 1}")
        try:
            rig.configure()
            f, n = rig.inst, rig.n
            assert f.enter_init() == OK and f.set(["law"], [law]) == OK, f.text()
            assert rig.set("use_external_model", [True]) == OK, f.text()
            eye = [1.0 if r == c else 0.0 for r in range(n) for c in range(n)]
            names = [f"M0[{r + 1},{c + 1}]" for r in range(n) for c in range(n)]
            assert (rig.set("M0", eye) if rig.array else f.set(names, eye)) == OK, f.text()
            assert f.exit_init() == OK, f.text()
            assert rig.set("q", [0.1] * n) == OK and rig.set("qdot", [0.0] * n) == OK
            kept = rig.outputs()
            assert kept[0] == OK, f.text()
            assert rig.set("q", [1.6e307 if i == j else 0.1 for i in range(n)]) == OK
            n0 = len(f.messages)
            status, _ = rig.outputs()
            said = f.since(n0)
            assert status == ERROR and f"s[{j + 1}] = inf) for q[{j + 1}] = 1.6e+307" in said, said
            assert f"tau[{j + 1}] = inf" not in said and f"tau[{j + 1}] = nan" not in said, said
            assert rig.set("q", [0.1] * n) == OK and rig.outputs() == kept
        finally:
            rig.free()
