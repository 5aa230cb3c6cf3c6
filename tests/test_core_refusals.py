"""The C core's own parameter checks (fmu_src/core), reached past the Python validation: every refusal of
ntsmc_law_params_check, ntsmc_arm_params_check, ntsmc_terms49_check, ntsmc_loop_config_check and
ntsmc_plant_loop_config_check (with the servo's and the chain's checks) gives its message, and refuses alike
without a message buffer (NULL, 0), as the closed loops call them; a refused configuration runs no step."""

from __future__ import annotations

import ctypes as ct
import math
from typing import Callable

import numpy as np
import pytest

from ntsmc import native
from ntsmc.laws import LAW_NAMES
from ntsmc.plants import ArmParams, ChainParams, ServoParams
from ntsmc.references import SineReference

NAN, INF = math.nan, math.inf
# 0.1 + 0.2 is the double 0.30000000000000004: its %.15g (0.3) does not read back, so the message has its %.17g
NOT_15_DIGITS = 0.1 + 0.2
MSG_LEN = 256
FINITE_ARM = "q0, qdot0 and the reference offset, amplitude, phase must be finite"


def _check(fn: Callable[..., int], struct: ct.Structure) -> str:
    """Call a C check with a buffer and without one: both refuse (-1); the buffer's message."""
    buf = ct.create_string_buffer(MSG_LEN)
    assert fn(ct.byref(struct), buf, MSG_LEN) == -1
    assert fn(ct.byref(struct), None, 0) == -1
    return buf.value.decode()


def _set(struct: ct.Structure, path: str, value: object) -> None:
    """struct.a.b = value, or struct.a.b[i] = value for path 'a.b[i]'."""
    *outer, last = path.split(".")
    for name in outer:
        struct = getattr(struct, name)
    if last.endswith("]"):
        name, index = last[:-1].split("[")
        getattr(struct, name)[int(index)] = value
    else:
        setattr(struct, last, value)


@pytest.mark.parametrize(
    "law, field, value, message",
    [
        (
            "st-ntsmc",
            "law",
            -1,
            "law = -1 is invalid: law must be an integer in 0..4 "
            "(0 st-ntsmc, 1 ntsmc-sign, 2 ntsmc-sat, 3 ntsmc-smooth, 4 c-tsmc)",
        ),
        ("st-ntsmc", "n", 0, "n = 0 is invalid: the joint count n must be an integer in 1..8"),
        ("st-ntsmc", "n", 9, "n = 9 is invalid: the joint count n must be an integer in 1..8"),
        ("st-ntsmc", "beta1[0]", 0.0, "beta1[1] = 0 is invalid: beta1 must be finite and > 0"),
        ("st-ntsmc", "beta2[1]", -1.0, "beta2[2] = -1 is invalid: beta2 must be finite and > 0"),
        ("st-ntsmc", "alpha", 0.0, "alpha = 0 is invalid: alpha must be in (0, 1)"),
        ("st-ntsmc", "alpha", 1.0, "alpha = 1 is invalid: alpha must be in (0, 1)"),
        (
            "st-ntsmc",
            "lambda",
            -NOT_15_DIGITS,
            "lambda = -0.30000000000000004 is invalid: lambda must be finite and > 0",
        ),
        ("st-ntsmc", "eps_guard", NAN, "eps_guard = nan is invalid: eps_guard must be finite and > 0"),
        ("st-ntsmc", "k1[0]", INF, "k1[1] = inf is invalid: k1 must be finite and > 0"),
        ("st-ntsmc", "k2[1]", 0.0, "k2[2] = 0 is invalid: k2 must be finite and > 0"),
        ("ntsmc-sign", "eta[0]", 0.0, "eta[1] = 0 is invalid: eta must be finite and > 0"),
        ("ntsmc-sat", "boundary_layer", 0.0, "boundary_layer = 0 is invalid: boundary_layer must be finite and > 0"),
        ("c-tsmc", "beta[1]", -2.0, "beta[2] = -2 is invalid: beta must be finite and > 0"),
        ("c-tsmc", "eta1[0]", 0.0, "eta1[1] = 0 is invalid: eta1 must be finite and > 0"),
        ("c-tsmc", "eta2[1]", NAN, "eta2[2] = nan is invalid: eta2 must be finite and > 0"),
        ("c-tsmc", "gamma", 1.0, "gamma = 1 is invalid: gamma must be in (1, 2)"),
        ("c-tsmc", "gamma", 2.0, "gamma = 2 is invalid: gamma must be in (1, 2)"),
        ("c-tsmc", "gamma", INF, "gamma = inf is invalid: gamma must be in (1, 2)"),
        ("c-tsmc", "phi", 0.0, "phi = 0 is invalid: phi must be in (0, 1)"),
        ("c-tsmc", "phi", 1.0, "phi = 1 is invalid: phi must be in (0, 1)"),
        ("st-ntsmc", "tau_max[0]", 0.0, "tau_max[1] = 0 is invalid: tau_max must be > 0 or inf (no limit)"),
        ("st-ntsmc", "tau_max[1]", NAN, "tau_max[2] = nan is invalid: tau_max must be > 0 or inf (no limit)"),
        ("st-ntsmc", "tau_max[0]", -INF, "tau_max[1] = -inf is invalid: tau_max must be > 0 or inf (no limit)"),
        (
            "st-ntsmc",
            "anti_windup",
            2,
            "anti_windup = 2 is invalid: anti_windup must be one of none, conditioned (or its code 0..1)",
        ),
        (
            "st-ntsmc",
            "discretisation",
            -1,
            "discretisation = -1 is invalid: discretisation must be one of explicit, implicit (or its code 0..1)",
        ),
        (
            "ntsmc-sat",
            "discretisation",
            1,
            "discretisation = 1 is invalid for law 2: implicit is defined for st-ntsmc (0) and ntsmc-sign (1)",
        ),
        (
            "c-tsmc",
            "discretisation",
            1,
            "discretisation = 1 is invalid for law 4: implicit is defined for st-ntsmc (0) and ntsmc-sign (1)",
        ),
    ],
)
def test_the_law_check_alone_refuses_each_gain_with_its_range(
    law: str, field: str, value: object, message: str
) -> None:
    p = native.law_params(law)  # valid: the registry's defaults, which the C check accepts
    _set(p, field, value)
    assert _check(native._lib().ntsmc_law_params_check, p) == message


def test_the_law_check_accepts_an_implicit_st_ntsmc_and_ntsmc_sign_and_an_infinite_limit() -> None:
    for law in ("st-ntsmc", "ntsmc-sign"):
        p = native.law_params(law)
        p.discretisation, p.tau_max[0] = 1, INF
        native.check_params(p)


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("m1", 0.0, "m1 = 0 is invalid: m1 must be finite and > 0"),
        ("m2", INF, "m2 = inf is invalid: m2 must be finite and > 0"),
        ("l1", -1.0, "l1 = -1 is invalid: l1 must be finite and > 0"),
        ("l2", NAN, "l2 = nan is invalid: l2 must be finite and > 0"),
        ("g", -9.81, "g = -9.81 is invalid: g must be finite and >= 0"),
    ],
)
def test_the_arm_check_refuses_each_parameter(field: str, value: float, message: str) -> None:
    a = native.arm_params(ArmParams())
    setattr(a, field, value)
    assert _check(native._lib().ntsmc_arm_params_check, a) == message


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("friction_scale", -1.0, "friction_scale = -1 is invalid: friction_scale must be finite and >= 0"),
        (
            "disturbance_amplitude",
            NAN,
            "disturbance_amplitude = nan is invalid: disturbance_amplitude must be finite and >= 0",
        ),
        (
            "disturbance_frequency",
            0.0,
            "disturbance_frequency = 0 is invalid: disturbance_frequency must be finite and > 0",
        ),
    ],
)
def test_the_terms49_check_refuses_each_parameter(field: str, value: float, message: str) -> None:
    e = native.Terms49C(1, 1, 1.0, 0.2, 1.0)
    setattr(e, field, value)
    assert _check(native._lib().ntsmc_terms49_check, e) == message


def _arm_config() -> native.LoopConfigC:
    """A valid configuration of the arm's closed loop, as native.closed_loop fills it."""
    cfg = native.LoopConfigC()
    cfg.law = native.law_params("st-ntsmc")
    cfg.plant = native.arm_params(ArmParams())
    cfg.nominal = native.arm_params(ArmParams())
    cfg.terms = native.Terms49C(1, 1, 1.0, 0.2, 1.0)
    cfg.ref = native.reference_params(SineReference())
    cfg.q0[:2] = [1.3, 0.3]
    cfg.Ts, cfg.n_sub = 1e-3, 1
    return cfg


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("law.alpha", 2.0, "alpha = 2 is invalid: alpha must be in (0, 1)"),
        ("law.n", 1, "n = 1 is invalid: the closed loop drives the two-link arm (47), n must be 2"),
        ("ref.n", 3, "n = 3 is invalid: the closed loop drives the two-link arm (47), n must be 2"),
        ("plant.m1", 0.0, "plant m1 = 0 is invalid: m1 must be finite and > 0"),
        ("nominal.l2", -1.0, "nominal l2 = -1 is invalid: l2 must be finite and > 0"),
        ("terms.friction_scale", -1.0, "friction_scale = -1 is invalid: friction_scale must be finite and >= 0"),
        ("n_sub", 0, "n_sub = 0 is invalid: n_sub must be an integer >= 1"),
        ("Ts", 0.0, "Ts = 0 is invalid: Ts must be finite and > 0"),
        ("q0[0]", NAN, FINITE_ARM),
        ("qdot0[1]", INF, FINITE_ARM),
        ("ref.offset[0]", NAN, FINITE_ARM),
        ("ref.amplitude[1]", -INF, FINITE_ARM),
        ("ref.phase[0]", NAN, FINITE_ARM),
        # every per-joint input on the other joint too: a check of joint 1 alone misses these
        ("q0[1]", -INF, FINITE_ARM),
        ("qdot0[0]", NAN, FINITE_ARM),
        ("ref.offset[1]", INF, FINITE_ARM),
        ("ref.amplitude[0]", NAN, FINITE_ARM),
        ("ref.phase[1]", NAN, FINITE_ARM),
        ("ref.omega", -1.0, "omega = -1 is invalid: omega must be finite and >= 0"),
    ],
)
def test_the_arm_loop_check_refuses_each_input_and_the_loop_runs_no_step(
    field: str, value: object, message: str
) -> None:
    cfg = _arm_config()
    lib = native._lib()
    buf = ct.create_string_buffer(MSG_LEN)
    assert lib.ntsmc_loop_config_check(ct.byref(cfg), buf, MSG_LEN) == 0 and buf.value == b""
    _set(cfg, field, value)
    assert _check(lib.ntsmc_loop_config_check, cfg) == message
    out = [np.full((3, 2), NAN) for _ in range(8)]
    ptrs = [a.ctypes.data_as(ct.POINTER(ct.c_double)) for a in out]
    assert lib.ntsmc_closed_loop(ct.byref(cfg), 2, *ptrs) == -2  # refused: no row written
    assert all(np.isnan(a).all() for a in out)


def test_a_law_that_refuses_mid_loop_returns_minus_one_with_the_rows_before_it() -> None:
    """ntsmc_closed_loop's codes are distinct: a switching gain of 1e150 drives the arm out of the finite numbers
    within the first Ts = 0.1 s, so at t_1 the law refuses the nominal M0: -1 (not the -2 of a refused
    configuration), row 0 written, t[1] not."""
    cfg = _arm_config()
    cfg.law = native.law_params("ntsmc-sign", {"eta": 1e150})
    cfg.Ts = 0.1
    out = [np.full((3, 2), NAN) for _ in range(8)]
    ptrs = [a.ctypes.data_as(ct.POINTER(ct.c_double)) for a in out]
    with np.errstate(all="ignore"):
        assert native._lib().ntsmc_closed_loop(ct.byref(cfg), 2, *ptrs) == -1
    t = out[0].reshape(-1)
    assert t[0] == 0.0 and math.isnan(t[1])
    assert np.all(np.isfinite(out[1][0]))  # q of row 0: the initial state


def _plant_config(plant: ServoParams | ChainParams) -> native.PlantLoopConfigC:
    """A valid configuration of the servo's or the chain's closed loop, as native.closed_loop fills it."""
    cfg = native.PlantLoopConfigC()
    if isinstance(plant, ServoParams):
        cfg.kind, n = 1, 1
        cfg.servo = cfg.servo_nominal = native._servo_c(plant)
        cfg.chain.n = cfg.chain_nominal.n = 1
    else:
        cfg.kind, n = 2, plant.n
        cfg.chain = cfg.chain_nominal = native._chain_c(plant)
    cfg.law = native.law_params("st-ntsmc", n=n)
    cfg.ref = native.reference_params(SineReference(offset=(1.0,) * n, amplitude=0.2, phase=0.0))
    cfg.Ts, cfg.n_sub, cfg.friction = 1e-3, 1, 1
    return cfg


SERVO, CHAIN = ServoParams(), ChainParams(n=3)


@pytest.mark.parametrize(
    "plant, field, value, message",
    [
        (SERVO, "kind", 3, "kind = 3 is invalid: the plant is 1 (servo) or 2 (chain)"),
        (SERVO, "servo.J_m", 0.0, "J_m = 0 is invalid: J_m must be finite and > 0"),
        (SERVO, "servo.N", NAN, "N = nan is invalid: N must be finite and > 0"),
        (SERVO, "servo.J_l", -1.0, "J_l = -1 is invalid: J_l must be finite and > 0"),
        (SERVO, "servo.b", -NOT_15_DIGITS, "b = -0.30000000000000004 is invalid: b must be finite and >= 0"),
        (SERVO, "servo.tau_c", INF, "tau_c = inf is invalid: tau_c must be finite and >= 0"),
        (SERVO, "servo.v_s", 0.0, "v_s = 0 is invalid: v_s must be finite and > 0"),
        (SERVO, "servo.m_l", -1.0, "m_l = -1 is invalid: m_l must be finite and >= 0"),
        (SERVO, "servo.r", NAN, "r = nan is invalid: r must be finite and >= 0"),
        (SERVO, "servo.g", -9.81, "g = -9.81 is invalid: g must be finite and >= 0"),
        (SERVO, "servo_nominal.J_m", -1.0, "J_m = -1 is invalid: J_m must be finite and > 0"),
        (CHAIN, "chain.n", 0, "n = 0 is invalid: the chain has 1 to 8 links"),
        (CHAIN, "chain.n", 9, "n = 9 is invalid: the chain has 1 to 8 links"),
        (CHAIN, "chain.m[2]", 0.0, "m[3] = 0 is invalid: m must be finite and > 0"),
        (CHAIN, "chain.l[1]", NAN, "l[2] = nan is invalid: l must be finite and > 0"),
        (CHAIN, "chain.g", -1.0, "g = -1 is invalid: g must be finite and >= 0"),
        (CHAIN, "chain.b[0]", -0.5, "b[1] = -0.5 is invalid: b must be finite and >= 0"),
        (CHAIN, "chain_nominal.m[0]", INF, "m[1] = inf is invalid: m must be finite and > 0"),
        (CHAIN, "chain_nominal.n", 2, "the nominal chain must have as many links as the true chain"),
        (CHAIN, "law.n", 2, "law n = 2 and reference n = 3 must equal the plant's joint count 3"),
        (CHAIN, "ref.n", 4, "law n = 3 and reference n = 4 must equal the plant's joint count 3"),
        (SERVO, "law.k1[0]", 0.0, "k1[1] = 0 is invalid: k1 must be finite and > 0"),
        (SERVO, "Ts", 0.0, "Ts must be finite and > 0 s"),
        (SERVO, "Ts", NAN, "Ts must be finite and > 0 s"),
        (SERVO, "n_sub", 0, "n_sub must be >= 1"),
        (CHAIN, "q0[2]", NAN, "q0 and qdot0 must be finite"),
        (CHAIN, "qdot0[0]", INF, "q0 and qdot0 must be finite"),
        (CHAIN, "ref.offset[1]", NAN, "the reference must be finite"),
        (CHAIN, "ref.amplitude[2]", INF, "the reference must be finite"),
        (CHAIN, "ref.phase[0]", NAN, "the reference must be finite"),
        (SERVO, "ref.omega", INF, "the reference must be finite"),
    ],
)
def test_the_plant_loop_check_refuses_each_input_and_the_loop_runs_no_step(
    plant: ServoParams | ChainParams, field: str, value: object, message: str
) -> None:
    cfg = _plant_config(plant)
    lib = native._plant_lib()
    buf = ct.create_string_buffer(MSG_LEN)
    assert lib.ntsmc_plant_loop_config_check(ct.byref(cfg), buf, MSG_LEN) == 0 and buf.value == b""
    _set(cfg, field, value)
    assert _check(lib.ntsmc_plant_loop_config_check, cfg) == message
    out = [np.full((3, 3), NAN) for _ in range(8)]
    ptrs = [a.ctypes.data_as(ct.POINTER(ct.c_double)) for a in out]
    assert lib.ntsmc_plant_closed_loop(ct.byref(cfg), 2, *ptrs) == -2  # refused: no row written
    assert all(np.isnan(a).all() for a in out)


def test_the_plant_loop_check_refuses_a_missing_configuration() -> None:
    lib = native._plant_lib()
    buf = ct.create_string_buffer(MSG_LEN)
    assert lib.ntsmc_plant_loop_config_check(None, buf, MSG_LEN) == -1
    assert buf.value == b"the loop configuration is missing"
    assert lib.ntsmc_plant_loop_config_check(None, None, 0) == -1


@pytest.mark.parametrize(
    ("Ts", "k1", "code", "rows"),
    [
        (0.2, 500.0, -1, 3),  # the law refuses the nominal M0 of row 3: rows 0..2 written
        (0.1, 1e150, -3, 2),  # the true M of an RK4 stage after row 1 is no longer positive definite: rows 0..1
    ],
)
def test_the_plant_loop_tells_a_refused_nominal_model_from_a_failed_plant_step(
    Ts: float, k1: float, code: int, rows: int
) -> None:
    """ntsmc_plant_closed_loop's codes as its header states them, on the three-link chain driven out of the finite
    numbers: -1 where the law refuses a nominal M0 (row k's t not written), -3 where the chain's own M stops being
    positive definite in an RK4 stage (rows up to k written); -2 is the refused configuration's."""
    cfg = _plant_config(ChainParams(n=3))
    cfg.law = native.law_params("st-ntsmc", {"k1": k1, "k2": 5000.0}, n=3)
    cfg.Ts = Ts
    steps = 20
    out = [np.full((steps + 1, 3), NAN) for _ in range(8)]
    ptrs = [a.ctypes.data_as(ct.POINTER(ct.c_double)) for a in out]
    with np.errstate(all="ignore"):
        assert native._plant_lib().ntsmc_plant_closed_loop(ct.byref(cfg), steps, *ptrs) == code
    t = out[0].reshape(-1)[: steps + 1]
    np.testing.assert_array_equal(t[:rows], Ts * np.arange(rows))
    assert np.isnan(t[rows:]).all()


@pytest.mark.parametrize("size", [1, 2])
def test_a_check_given_a_message_buffer_of_one_or_two_bytes_leaves_a_terminated_string(size: int) -> None:
    """The checks write their message into the caller's buffer of `len` bytes, cleared first: an accepted set of
    parameters leaves "" even in a buffer of one byte (filled with 'x' before the call), and a refused one
    leaves as much of its message as fits, terminated."""
    lib = native._lib()
    for law in LAW_NAMES:
        p = native.law_params(law)
        buf = ct.create_string_buffer(b"x" * size, size)
        assert lib.ntsmc_law_params_check(ct.byref(p), buf, size) == 0
        assert buf.raw == b"\0" + b"x" * (size - 1)
        p.alpha = 2.0
        buf = ct.create_string_buffer(b"x" * size, size)
        assert lib.ntsmc_law_params_check(ct.byref(p), buf, size) == -1
        assert buf.raw[-1:] == b"\0" and buf.value == b"alpha"[: size - 1]
