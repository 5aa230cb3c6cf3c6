"""The FMI wrapper's answers to calls a careless or hostile master makes, which the rest of the suite does not
make: FMI 2.0's status queries, a NULL array of each get and set function, instantiation without a logger, a NULL
instance name or token, a literal % in a message, a NULL instance to the functions the NULL sweep skips, an
array of the wrong length to FMI 3.0's Int32, Int64 and Boolean functions, and the FMU state functions given a
state that is not one, a wrong size or a state to overwrite. Each answer is the status the standard prescribes
and, where the instance can log, a message naming what was wrong (benchmarks/results/fmu_coverage.json lists
the branches no test takes, with the reason)."""

from __future__ import annotations

import ctypes as ct
from pathlib import Path
from typing import Callable, Iterator

import pytest

from ntsmc.fmu import fmu_dir

from fmi_driver import (
    _CALLOC,
    _FREE,
    DISCARD,
    ERROR,
    FMI2_CO_SIMULATION,
    FMI2_LOGGER,
    FMI2_MODEL_EXCHANGE,
    FMI2_STEP_FINISHED,
    FMI3_LOG_MESSAGE,
    OK,
    TS,
    Instance,
    _Fmi2Callbacks,
    unzip,
)

_vp, _sz, _i = ct.c_void_p, ct.c_size_t, ct.c_int
# fmi2StatusKind
DO_STEP_STATUS, PENDING_STATUS, LAST_SUCCESSFUL_TIME, TERMINATED = 0, 1, 2, 3


def _refused(f: Instance, call: Callable[[], int], *words: str) -> str:
    """The call returns fmi*Error and logs a message with every word; the message."""
    n0 = len(f.messages)
    assert call() == ERROR
    said = f.since(n0)
    for w in words:
        assert w in said, (w, said)
    return said


# ---- FMI 2.0 ---------------------------------------------------------------------------------------------


def test_fmi2_status_queries_answer_their_own_kind_and_refuse_the_others(unzipped_fmu: Callable) -> None:
    with Instance(unzipped_fmu("controller", 2), name="status") as f:
        f.init()
        assert f.do_step(0.0, TS) == OK
        status = f.fn("fmi2GetStatus", _i, ct.POINTER(_i))
        real = f.fn("fmi2GetRealStatus", _i, ct.POINTER(ct.c_double))
        boolean = f.fn("fmi2GetBooleanStatus", _i, ct.POINTER(_i))
        string = f.fn("fmi2GetStringStatus", _i, ct.POINTER(ct.c_char_p))
        i, x, s = _i(7), ct.c_double(-1.0), ct.c_char_p(b"untouched")
        # fmi2DoStep never returns fmi2Pending, so the doStep status is not defined: fmi2Discard
        assert status(f.c, DO_STEP_STATUS, ct.byref(i)) == DISCARD
        assert real(f.c, LAST_SUCCESSFUL_TIME, ct.byref(x)) == OK and x.value == f.time_now() == TS
        assert boolean(f.c, TERMINATED, ct.byref(i)) == OK and i.value == 0  # the models never ask to end
        assert string(f.c, PENDING_STATUS, ct.byref(s)) == DISCARD and s.value == b""
        # a kind of another type is refused, naming the kind
        _refused(f, lambda: status(f.c, TERMINATED, ct.byref(i)), "fmi2GetStatus", "status kind 3 is not a fmi2Status")
        _refused(f, lambda: real(f.c, DO_STEP_STATUS, ct.byref(x)), "status kind 0 is not a Real status")
        _refused(f, lambda: boolean(f.c, PENDING_STATUS, ct.byref(i)), "status kind 1 is not a Boolean status")
        _refused(f, lambda: string(f.c, TERMINATED, ct.byref(s)), "status kind 3 is not a String status")
        assert x.value == TS and s.value == b""  # a refused query writes nothing
        # a NULL value pointer is an argument error, named
        for name, fn in (("fmi2GetStatus", status), ("fmi2GetRealStatus", real), ("fmi2GetBooleanStatus", boolean)):
            _refused(f, lambda fn=fn: fn(f.c, LAST_SUCCESSFUL_TIME, None), name, "invalid argument value = NULL")
        _refused(f, lambda: string(f.c, PENDING_STATUS, None), "fmi2GetStringStatus", "value = NULL")
        # before initialization there is no step to report on
        assert f.reset() == OK
        integer = f.fn("fmi2GetIntegerStatus", _i, ct.POINTER(_i))
        queries = {"Status": status, "RealStatus": real, "IntegerStatus": integer, "BooleanStatus": boolean}
        for name, fn in {**queries, "StringStatus": string}.items():  # the state is checked first
            _refused(f, lambda fn=fn: fn(f.c, 0, None), f"fmi2Get{name}", "illegal call sequence", "Instantiated")


@pytest.mark.parametrize("op", ("Get", "Set"))
@pytest.mark.parametrize("t", ("Real", "Integer", "Boolean", "String"))
def test_fmi2_refuses_a_null_reference_or_value_array_naming_it(unzipped_fmu: Callable, op: str, t: str) -> None:
    with Instance(unzipped_fmu("controller", 2), name="arrays") as f:
        assert f.enter_init() == OK
        fn = f.fn(f"fmi2{op}{t}", ct.POINTER(ct.c_uint), _sz, _vp)
        vr = f.vr["tau[1]" if op == "Get" else "q[1]"]
        refs, values = (ct.c_uint * 1)(vr), (ct.c_double * 1)()
        _refused(f, lambda: fn(f.c, None, 1, values), f"fmi2{op}{t}", "invalid argument vr[] = NULL")
        _refused(f, lambda: fn(f.c, refs, 1, None), f"fmi2{op}{t}", "invalid argument value[] = NULL")
        assert fn(f.c, None, 0, None) == OK  # nothing asked, nothing to point to
        if t == "String":  # the models have no String variables: the reference is named
            _refused(f, lambda: fn(f.c, refs, 1, values), f"value reference {vr}", "has no String variables")


def test_fmi2_string_functions_are_refused_outside_their_states(unzipped_fmu: Callable) -> None:
    with Instance(unzipped_fmu("controller", 2), name="strings") as f:
        get = f.fn("fmi2GetString", ct.POINTER(ct.c_uint), _sz, _vp)
        _refused(f, lambda: get(f.c, None, 0, None), "fmi2GetString", "illegal call sequence", "Instantiated")


def _fmi2_callbacks(logger: object) -> _Fmi2Callbacks:
    return _Fmi2Callbacks(logger, _CALLOC, _FREE, FMI2_STEP_FINISHED(), None)


def test_fmi2_instantiate_refuses_what_it_cannot_log_to_without_a_crash(unzipped_fmu: Callable) -> None:
    fmu = unzipped_fmu("controller", 2)
    with Instance(fmu) as f:
        inst = f.lib.functions["fmi2Instantiate"]
        guid = fmu.token.encode()
        # no callbacks at all: refused before anything is read through them
        assert inst(b"a", FMI2_CO_SIMULATION, guid, None, None, False, False) is None
        # Model Exchange with no logger: refused, nothing to say it with
        quiet = _fmi2_callbacks(FMI2_LOGGER())
        assert inst(b"a", FMI2_MODEL_EXCHANGE, guid, None, ct.byref(quiet), False, False) is None
        # with a logger, a NULL instance name is logged as "?" (Model Exchange and Co-Simulation alike)
        said: list[tuple[bytes, bytes]] = []
        logger = FMI2_LOGGER(lambda env, name, status, cat, msg: said.append((name, msg)))
        cbs = _fmi2_callbacks(logger)
        assert inst(None, FMI2_MODEL_EXCHANGE, guid, None, ct.byref(cbs), False, False) is None
        assert said[-1][0] == b"?" and b"Model Exchange is not supported" in said[-1][1], said
        assert inst(None, FMI2_CO_SIMULATION, guid, None, ct.byref(cbs), False, False) is None
        assert said[-1] == (b"?", b"Instantiate: the instance name must be a non-empty string"), said
        assert inst(b"", FMI2_CO_SIMULATION, guid, None, ct.byref(cbs), False, False) is None
        assert said[-1][1] == b"Instantiate: the instance name must be a non-empty string", said
        assert inst(b"a", FMI2_CO_SIMULATION, None, None, ct.byref(cbs), False, False) is None
        assert b'wrong instantiation token / GUID "(null)"' in said[-1][1], said
        assert len(said) == 4  # one message per refusal


def test_fmi2_messages_escape_a_literal_percent_for_the_printf_logger(unzipped_fmu: Callable) -> None:
    # an FMI 2.0 logger treats the message as a printf format: the FMU writes a % of the text as %%
    fmu = unzipped_fmu("controller", 2)
    raw: list[bytes] = []
    logger = FMI2_LOGGER(lambda env, name, status, cat, msg: raw.append(msg))
    cbs = _fmi2_callbacks(logger)
    with Instance(fmu) as f:
        inst = f.lib.functions["fmi2Instantiate"]
        c = inst(b"100%", FMI2_CO_SIMULATION, fmu.token.encode(), None, ct.byref(cbs), False, True)
        assert c
        f.lib["FreeInstance"](c)
    assert raw and raw[0] == b'Instantiate: instance "100%%" of ntsmc_controller created', raw


@pytest.mark.parametrize("v", (2, 3))
def test_reset_and_free_instance_of_a_null_instance_are_harmless(unzipped_fmu: Callable, v: int) -> None:
    # the NULL-argument sweep (tests/test_fmi_every_fmu.py) skips the life-cycle functions
    with Instance(unzipped_fmu("controller", v), name="bystander") as f:
        before = f.fingerprint()
        assert f.lib["Reset"](None) == ERROR
        f.lib["FreeInstance"](None)  # a no-op: the standard allows it, and nothing is freed
        assert f.fingerprint() == before and f.errors() == []


# ---- FMI 3.0 ---------------------------------------------------------------------------------------------


def test_fmi3_instantiation_without_a_log_callback_is_refused_silently(unzipped_fmu: Callable) -> None:
    fmu = unzipped_fmu("controller", 3)
    with Instance(fmu) as f:
        me = f.lib.dll["fmi3InstantiateModelExchange"]
        me.restype, me.argtypes = _vp, [ct.c_char_p, ct.c_char_p, ct.c_char_p, ct.c_bool, ct.c_bool, _vp, _vp]
        assert me(b"a", fmu.token.encode(), None, False, False, None, None) is None
        said: list[bytes] = []
        log = FMI3_LOG_MESSAGE(lambda env, status, cat, msg: said.append(msg))
        assert me(b"a", fmu.token.encode(), None, False, False, None, log) is None
        assert said == [b"fmi3InstantiateModelExchange: ntsmc_controller is a co-simulation FMU"]


@pytest.mark.parametrize("t", ("Int32", "Int64", "Boolean"))
@pytest.mark.parametrize("op", ("Get", "Set"))
def test_fmi3_scalar_functions_refuse_a_value_count_that_is_not_the_reference_count(
    unzipped_fmu: Callable, op: str, t: str
) -> None:
    fmu = unzipped_fmu("controller", 3)
    vr = fmu.var["law"].vr  # the count is checked before the reference and its type
    with Instance(fmu, name="counts") as f:
        assert f.enter_init() == OK
        before = f.fingerprint()
        if op == "Get":
            _refused(f, lambda: f.get_vr(t, [vr], n_values=2)[0], f"fmi3{op}{t}", "nValues = 2, but 1 value")
        else:
            _refused(f, lambda: f.set_vr(t, [vr], [1, 1], n_values=2), f"fmi3{op}{t}", "nValues = 2, but 1 value")
        assert f.fingerprint() == before


# ---- the FMU state functions ------------------------------------------------------------------------------


@pytest.fixture(params=(2, 3), ids=("fmi2", "fmi3"))
def stepped(request: pytest.FixtureRequest, unzipped_fmu: Callable) -> Iterator[Instance]:
    f = Instance(unzipped_fmu("controller", request.param), name="state")
    assert f.c
    f.init()
    assert f.do_step(0.0, TS) == OK
    yield f
    f.free()


def _corrupt(state: ct.c_void_p) -> None:
    """Flip a bit of the state's time (FMUStateData's fifth field, after the four uint32 of its header)."""
    ct.cast(state, ct.POINTER(ct.c_ubyte))[16] ^= 1


def test_a_state_to_overwrite_or_free_must_be_a_state_of_this_fmu(stepped: Instance) -> None:
    f = stepped
    status, s = f.get_state()
    assert status == OK
    _corrupt(s)
    _refused(f, lambda: f.get_state(s)[0], "GetFMU", "the FMU state is corrupt")
    _refused(f, lambda: f.free_state(s), "FreeFMU", "the FMU state is corrupt")
    _refused(f, lambda: f.serialize(s)[0], "SerializeFMU", "the FMU state is corrupt")
    _refused(f, lambda: f.deserialize(f.fingerprint(), into=s)[0], f"fmi{f.fmi}De", "the FMU state is corrupt")
    _corrupt(s)  # intact again: overwritten, then freed
    status, same = f.get_state(s)
    assert status == OK and same.value == s.value
    assert f.free_state(s) == OK


def test_a_serialized_state_is_deserialized_into_a_state_returned_before(stepped: Instance) -> None:
    f = stepped
    status, s = f.get_state()
    assert status == OK
    status, data = f.serialize(s)
    assert status == OK
    assert f.do_step(TS, TS) == OK
    later = f.fingerprint()
    assert later != data
    status, into = f.deserialize(later, into=s)
    assert status == OK and into.value == s.value  # the same block, holding the later state now
    assert f.serialize(s) == (OK, later)
    assert f.free_state(s) == OK


def test_serialize_refuses_a_buffer_of_the_wrong_size_and_a_null_one(stepped: Instance) -> None:
    f = stepped
    status, s = f.get_state()
    assert status == OK
    size = len(f.fingerprint())
    ser = f.lib["SerializeFMUState"]
    buf = ct.create_string_buffer(size + 8)
    _refused(f, lambda: ser(f.c, s, buf, size - 1), f"size = {size - 1}, but a serialized FMU state has {size} bytes")
    _refused(f, lambda: ser(f.c, s, None, size), "invalid argument serializedState = NULL")
    _refused(
        f,
        lambda: f.lib["SerializedFMUStateSize"](f.c, None, ct.byref(ct.c_size_t())),
        "FMUstate = NULL" if f.fmi == 2 else "FMUState = NULL",
    )
    _refused(f, lambda: f.get_state(null=True)[0], "invalid argument FMUState = NULL")
    assert f.free_state(s) == OK


# ---- the plants and the array controller ------------------------------------------------------------------

PLANTS = [f"ntsmc_{m}_fmi{v}.fmu" for m in ("plant", "servo", "chain3") for v in (2, 3)]


@pytest.mark.parametrize("name", PLANTS)
def test_a_plant_refuses_a_step_of_more_rk4_steps_than_an_int_counts(name: str, tmp_path: Path) -> None:
    with Instance(unzip(fmu_dir() / name, tmp_path), name="substeps") as f:
        assert f.set(["h_max"], [1e-15]) == OK  # valid: finite and > 0
        f.init()
        before = f.fingerprint()
        _refused(f, lambda: f.do_step(0.0, 1e-4), "communicationStepSize / h_max = 1e+11 RK4 steps is too many")
        assert f.fingerprint() == before


@pytest.mark.parametrize("name", [p for p in PLANTS if "plant" not in p])
def test_a_torque_that_drives_the_state_to_infinity_is_refused_and_the_state_kept(name: str, tmp_path: Path) -> None:
    with Instance(unzip(fmu_dir() / name, tmp_path), name="blow-up") as f:
        f.init()
        assert f.set(["tau[1]"], [1e308]) == OK
        before = f.fingerprint()
        said = _refused(f, lambda: f.do_step(0.0, 1e-3), "integrating from t = 0 s over 0.001 s")
        assert "became non-finite" in said or "lost positive definiteness" in said, said
        assert f.fingerprint() == before


def test_the_array_controller_names_an_invalid_n_when_an_array_is_read_in_configuration_mode(tmp_path: Path) -> None:
    with Instance(unzip(fmu_dir() / "ntsmc_controller_n_fmi3.fmu", tmp_path), name="config") as f:
        assert f.fn("fmi3EnterConfigurationMode")(f.c) == OK
        n = f.var["n"]
        assert f.set_vr(n.type, [n.vr], [0]) == OK  # checked when configuration mode ends
        tau = f.vr["tau"]
        said = _refused(f, lambda: f.get_vr("Float64", [tau], n_values=2)[0], "fmi3GetFloat64")
        assert "structural parameter n = 0 is invalid" in said, said
        _refused(f, lambda: f.fn("fmi3ExitConfigurationMode")(f.c), "structural parameter n = 0 is invalid")


def test_the_clock_calls_refuse_a_null_output_array_and_a_reference_that_is_no_clock(tmp_path: Path) -> None:
    with Instance(unzip(fmu_dir() / "ntsmc_controller_clocked_fmi3.fmu", tmp_path), event_mode=True) as f:
        clock = next(m.valueReference for m in f.md.modelVariables if m.type == "Clock")
        refs, u = (ct.c_uint * 1)(clock), ct.POINTER(ct.c_uint)
        get = f.fn("fmi3GetClock", u, _sz, _vp)
        put = f.fn("fmi3SetClock", u, _sz, _vp)
        interval = f.fn("fmi3GetIntervalDecimal", u, _sz, _vp, _vp)
        shift = f.fn("fmi3GetShiftDecimal", u, _sz, _vp)
        update = f.fn("fmi3UpdateDiscreteStates", *[_vp] * 6)
        x, q = (ct.c_double * 1)(), (ct.c_int * 1)()
        assert f.enter_init() == OK
        _refused(f, lambda: interval(f.c, refs, 1, None, q), "fmi3GetIntervalDecimal", "intervals = NULL")
        _refused(f, lambda: interval(f.c, refs, 1, x, None), "fmi3GetIntervalDecimal", "qualifiers = NULL")
        _refused(f, lambda: shift(f.c, refs, 1, None), "fmi3GetShiftDecimal", "shifts = NULL")
        assert f.exit_init() == OK  # event mode at the first tick
        tau = (ct.c_uint * 1)(f.vr["tau[1]"])
        _refused(
            f,
            lambda: get(f.c, tau, 1, (ct.c_bool * 1)()),
            f"value reference {tau[0]} (index 0 of the call) is no clock",
        )
        _refused(f, lambda: get(f.c, refs, 1, None), "fmi3GetClock", "values = NULL")
        _refused(f, lambda: put(f.c, refs, 1, None), "fmi3SetClock", "values = NULL")
        # no tick activated: nothing to update, and every output pointer may be NULL
        assert update(f.c, None, None, None, None, None, None) == OK, f.text()
        on, state = (ct.c_bool * 1)(True), (ct.c_bool * 1)()
        assert put(f.c, refs, 1, on) == OK and put(f.c, refs, 1, on) == OK  # activating an active clock: no-op
        assert get(f.c, refs, 1, state) == OK and state[0]
        assert update(f.c, None, None, None, None, None, None) == OK, f.text()
        assert get(f.c, refs, 1, state) == OK and not state[0]  # the tick handled


@pytest.mark.parametrize("missing", (1, 2, 3))
def test_fmi3_do_step_names_each_null_output_pointer(unzipped_fmu: Callable, missing: int) -> None:
    names = ("eventHandlingNeeded", "terminateSimulation", "earlyReturn", "lastSuccessfulTime")
    with Instance(unzipped_fmu("controller", 3), name="outputs") as f:
        f.init()
        out = [ct.c_bool(), ct.c_bool(), ct.c_bool(), ct.c_double()]
        args = [None if k == missing else ct.byref(o) for k, o in enumerate(out)]
        step = f.lib.functions["fmi3DoStep"]
        _refused(f, lambda: step(f.c, 0.0, TS, True, *args), f"invalid argument {names[missing]} = NULL")
        assert f.time_now() == 0.0  # not stepped


def test_serialized_state_size_refuses_a_null_size_pointer(stepped: Instance) -> None:
    f = stepped
    status, s = f.get_state()
    assert status == OK
    _refused(f, lambda: f.lib["SerializedFMUStateSize"](f.c, s, None), "invalid argument size = NULL")
    assert f.free_state(s) == OK


NOT_A_SAMPLE_TIME = (0.0, -0.0, -5e-324, -1e-4)  # finite, so the setter accepts them: zero, both zeros, negative
NOT_A_SAMPLE_TIME_IDS = ("0", "minus-0", "minus-denormal", "negative")


@pytest.mark.parametrize("v", (2, 3), ids=("fmi2", "fmi3"))
@pytest.mark.parametrize("Ts", NOT_A_SAMPLE_TIME, ids=NOT_A_SAMPLE_TIME_IDS)
def test_a_sample_time_the_law_cannot_use_is_refused_by_the_first_read_of_an_output_and_by_initialization_end(
    unzipped_fmu: Callable, v: int, Ts: float
) -> None:
    """Ts is a fixed parameter: its setter accepts any finite value in initialization mode (a non-finite one it
    refuses itself), and the parameters are checked when an output is first computed there and when initialization
    ends. Both refuse Ts <= 0, naming Ts and what it must be, and a valid Ts set afterwards is accepted."""
    with Instance(unzipped_fmu("controller", v), name="Ts", logging_on=True) as f:
        assert f.enter_init() == OK, f.text()
        assert f.set(["Ts"], [Ts]) == OK, f.text()
        why = f"parameter Ts = {Ts:.17g} is invalid: Ts must be finite and > 0 s"
        getter = "fmi2GetReal" if v == 2 else "fmi3GetFloat64"
        _refused(f, lambda: f.get(["tau[1]"])[0], getter, why)
        _refused(f, f.exit_init, why)
        assert f.set(["Ts"], [1e-4]) == OK and f.exit_init() == OK, f.text()


# exactly representable and no value a controller output or an input of the tests takes
UNWRITTEN = 7.25


@pytest.mark.parametrize("v", (2, 3), ids=("fmi2", "fmi3"))
@pytest.mark.parametrize("reason", ("parameters", "outputs"))
def test_a_get_whose_outputs_cannot_be_computed_writes_no_value(unzipped_fmu: Callable, v: int, reason: str) -> None:
    """A get of outputs in initialization mode checks the parameters, then computes the outputs. Where either
    refuses (Ts = 0; an external nominal inertia M0 = 0, finite but singular), the get returns Error with the reason
    and writes none of the caller's values, not even those of the inputs read in the same call: no value an FMU
    did not compute reaches a master. Once the reason is gone, the same get returns every value."""
    with Instance(unzipped_fmu("controller", v), name="unwritten", logging_on=True) as f:
        assert f.enter_init() == OK, f.text()
        if reason == "parameters":
            assert f.set(["Ts"], [0.0]) == OK, f.text()
            why, fix = "Ts must be finite and > 0 s", lambda: f.set(["Ts"], [1e-4])
        else:
            inertia = [f"M0[{r},{c}]" for r in (1, 2) for c in (1, 2)]
            assert f.set(["use_external_model"], [True]) == OK and f.set(inertia, [0.0] * 4) == OK, f.text()
            why, fix = "M0", lambda: f.set(inertia, [1.0, 0.0, 0.0, 1.0])
        names = ["q[1]", "tau[1]", "s[2]", "edot[2]", "e[1]"]
        read = lambda: f.get_vr(f.var[names[0]].type, [f.vr[n] for n in names], fill=UNWRITTEN)  # noqa: E731
        n0 = len(f.messages)
        status, values = read()
        assert status == ERROR and why in f.since(n0), f.since(n0)
        assert values == [UNWRITTEN] * len(names)
        assert fix() == OK, f.text()
        status, values = read()
        assert status == OK and UNWRITTEN not in values, (status, values, f.text())


@pytest.mark.parametrize("Ts", NOT_A_SAMPLE_TIME, ids=NOT_A_SAMPLE_TIME_IDS)
def test_the_clocked_controller_refuses_to_give_the_interval_of_a_sample_time_it_cannot_use(
    tmp_path: Path, Ts: float
) -> None:
    """fmi3GetIntervalDecimal answers with Ts, the interval of the sample clock: a Ts set to a value the law cannot
    use (initialization mode accepts any finite value, to be checked when it ends) is refused, naming Ts and the
    clock."""
    with Instance(unzip(fmu_dir() / "ntsmc_controller_clocked_fmi3.fmu", tmp_path), event_mode=True) as f:
        clock = next(m.valueReference for m in f.md.modelVariables if m.type == "Clock")
        refs, u = (ct.c_uint * 1)(clock), ct.POINTER(ct.c_uint)
        interval = f.fn("fmi3GetIntervalDecimal", u, _sz, _vp, _vp)
        x, q = (ct.c_double * 1)(-1.0), (ct.c_int * 1)(-1)
        assert f.enter_init() == OK
        assert f.set(["Ts"], [Ts]) == OK, f.text()
        _refused(
            f,
            lambda: interval(f.c, refs, 1, x, q),
            "fmi3GetIntervalDecimal",
            f"parameter Ts = {Ts:.17g} is invalid: Ts, the interval of the sample clock, must be finite and > 0 s",
        )
        assert x[0] == -1.0 and q[0] == -1  # nothing written
        assert f.set(["Ts"], [2e-4]) == OK
        assert interval(f.c, refs, 1, x, q) == OK and x[0] == 2e-4, f.text()


# Finite values the setters accept in initialization mode and the core's checks refuse when it ends, one from each
# checked block of parameters (the law's gains, per joint and scalar, and the nominal arm), per joint not only on
# joint 1, with the range the core states for each
CORE_REFUSED = (
    ("beta1[2]", -1.0, "beta1 must be finite and > 0"),
    ("k2[1]", 0.0, "k2 must be finite and > 0"),
    ("eta[2]", -0.0, "eta must be finite and > 0"),
    ("alpha", 1.0, "alpha must be in (0, 1)"),
    ("m2", 0.0, "m2 must be finite and > 0"),
    ("l1", -2.5, "l1 must be finite and > 0"),
)


@pytest.mark.parametrize("v", (2, 3), ids=("fmi2", "fmi3"))
@pytest.mark.parametrize(("name", "value", "rule"), CORE_REFUSED, ids=[c[0] for c in CORE_REFUSED])
def test_a_parameter_the_core_refuses_is_named_by_its_fmi_name_with_its_value(
    unzipped_fmu: Callable, v: int, name: str, value: float, rule: str
) -> None:
    """The core's checks name a struct field (beta1); the refusal at the end of initialization names the FMI
    variable the master set (beta1[2]) and its value, found by trying each tunable parameter of the refused block
    alone against the defaults."""
    with Instance(unzipped_fmu("controller", v), name="core", logging_on=True) as f:
        assert f.enter_init() == OK, f.text()
        assert f.set([name], [value]) == OK, f.text()
        _refused(f, f.exit_init, f"parameter {name} = {value:.17g} is invalid: {rule}")


@pytest.mark.parametrize("v", [2, 3])
def test_a_get_repeating_a_checked_list_is_checked_again_for_its_type(unzipped_fmu: Callable, v: int) -> None:
    """GetFloat64 remembers the last list of value references it checked, so that a master reading the same
    outputs every step is not checked again; the memory is of the list and its type. The same list read as
    Int32 or Boolean is refused naming the variable's type; read as Float64 again after its input changed, it
    is recomputed (the value a fresh instance gives for that input)."""
    names = ["tau[1]", "q[1]", "tau[2]"]
    with (
        Instance(unzipped_fmu("controller", v), name="cache") as f,
        Instance(unzipped_fmu("controller", v), name="fresh") as g,
    ):
        f.init()
        g.init()
        first = f.real(names)
        real = "Real" if v == 2 else "Float64"  # the type's name in the FMI version's own terms
        for t in ("Int32", "Boolean"):
            _refused(f, lambda t=t: f.get(names, t)[0], "tau[1]", f"is of type {real}")
        assert f.real(names) == first
        assert f.set(["q[1]"], [0.4]) == OK and g.set(["q[1]"], [0.4]) == OK
        again = f.real(names)
        assert again == g.real(names) and again[0] != first[0], (first, again)


def test_the_clock_calls_check_and_answer_every_reference_of_the_call(tmp_path: Path) -> None:
    """A clock call names the sample clock any number of times: fmi3GetClock writes the clock's state into every
    element, and a reference that is no clock is refused naming its own index (here the second), for both calls;
    with no references both are harmless, a NULL array included."""
    with Instance(unzip(fmu_dir() / "ntsmc_controller_clocked_fmi3.fmu", tmp_path), event_mode=True) as f:
        clock = next(m.valueReference for m in f.md.modelVariables if m.type == "Clock")
        u = ct.POINTER(ct.c_uint)
        get, put = f.fn("fmi3GetClock", u, _sz, _vp), f.fn("fmi3SetClock", u, _sz, _vp)
        assert f.enter_init() == OK and f.exit_init() == OK  # event mode at the first tick
        both, mixed = (ct.c_uint * 2)(clock, clock), (ct.c_uint * 2)(clock, f.vr["tau[2]"])
        for active in (True, False, True):
            assert put(f.c, both, 2, (ct.c_bool * 2)(active, active)) == OK, f.text()
            got = (ct.c_bool * 2)(not active, not active)
            assert get(f.c, both, 2, got) == OK and list(got) == [active, active]
        for name, call in (("fmi3GetClock", get), ("fmi3SetClock", put)):
            _refused(
                f,
                lambda call=call: call(f.c, mixed, 2, (ct.c_bool * 2)(True, True)),
                name,
                f"value reference {f.vr['tau[2]']} (index 1 of the call) is no clock",
            )
            assert call(f.c, None, 0, None) == OK, f.text()
        got = (ct.c_bool * 1)()
        assert get(f.c, both, 1, got) == OK and got[0]  # the refused and the empty calls changed nothing


@pytest.mark.parametrize("v", (2, 3), ids=("fmi2", "fmi3"))
@pytest.mark.parametrize("law", (2, 3, 4))
def test_a_combination_no_single_parameter_breaks_is_refused_with_the_cores_reason(
    unzipped_fmu: Callable, v: int, law: int
) -> None:
    """The implicit discretisation with a law it is not defined for: each parameter is in its range alone, so no
    single one is to blame, and the refusal at the end of initialization gives the core's reason whole, the
    instance left in initialization mode (the same law with the explicit discretisation is then accepted)."""
    with Instance(unzipped_fmu("controller", v), name="combination", logging_on=True) as f:
        assert f.enter_init() == OK, f.text()
        assert f.set(["law"], [law]) == OK and f.set(["discretisation"], [1]) == OK, f.text()
        said = _refused(
            f,
            f.exit_init,
            f"invalid parameter: discretisation = 1 is invalid for law {law}: implicit is defined for st-ntsmc (0)",
        )
        assert "parameter discretisation =" not in said and "parameter law =" not in said, said
        assert f.set(["discretisation"], [0]) == OK and f.exit_init() == OK, f.text()


@pytest.mark.parametrize("layout_name", ["fmi2", "fmi2-n3", "fmi3-array-n8"])
def test_a_prediction_that_overflows_on_one_joint_is_refused_naming_that_element(
    layout_name: str, tmp_path: Path
) -> None:
    """The delay compensation predicts q, qdot over the step under the external nominal model's acceleration
    M0^-1 (tau - h0). With M0 = I, |tau| <= tau_max = 1 and h0_j = -1e306 on joint j alone, the step of 100 s puts
    q_j at 0.5 h^2 1e306 (beyond the largest double) and qdot_j at 1e308 (below it): the prediction is non-finite
    in element j of (q, qdot) only, and doStep is refused naming that element, for every joint, the instance left
    at t = 0 (a step of 1 ms, whose prediction is finite, is then made)."""
    from test_fmu_state_adversarial import LAYOUTS, Rig
    from test_fmu_state_adversarial import _fmu as layout_fmu

    layout = LAYOUTS[layout_name]
    fmu = layout_fmu(layout, tmp_path)
    counter = Rig(fmu, layout.n_array, name="count")
    joints = counter.n
    counter.free()
    for j in range(joints):
        rig = Rig(fmu, layout.n_array, name=f"joint{j + 1}")
        try:
            rig.configure()
            n, f = rig.n, rig.inst
            assert f.enter_init() == OK, f.text()
            for base, value in (("use_external_model", True), ("compensate_delay", True)):
                assert rig.set(base, [value]) == OK, f.text()
            eye = [1.0 if r == c else 0.0 for r in range(n) for c in range(n)]
            names = [f"M0[{r + 1},{c + 1}]" for r in range(n) for c in range(n)]
            assert (rig.set("M0", eye) if rig.array else f.set(names, eye)) == OK, f.text()
            assert rig.set("tau_max", [1.0] * n) == OK, f.text()
            assert f.exit_init() == OK, f.text()
            assert rig.set("h0", [-1e306 if i == j else 0.0 for i in range(n)]) == OK, f.text()
            assert rig.outputs()[0] == OK, f.text()
            _refused(f, lambda f=f: f.do_step(0.0, 100.0), f"is non-finite (element {j + 1} of (q, qdot)")
            assert f.time_now() == 0.0
            assert f.do_step(0.0, 1e-3) == OK, f.text()
        finally:
            rig.free()


@pytest.mark.parametrize("layout_name", ["fmi3", "fmi3-array-n1", "fmi3-array-n8"])
def test_a_type_the_fmu_lacks_is_refused_naming_the_variable_as_declared(layout_name: str, tmp_path: Path) -> None:
    """fmi3GetFloat32 / fmi3SetInt8 (types no model has) refuse naming the variable the value reference declares
    in modelDescription.xml: the array variables q, M0, tau (not their first element) and the scalars alpha and n
    of the array FMU, q[2] and alpha of the scalar one; in configuration mode, a variable that is no structural
    parameter is refused by its declared name too; a value reference past the last is refused as unknown."""
    from test_fmu_state_adversarial import LAYOUTS, Rig
    from test_fmu_state_adversarial import _fmu as layout_fmu

    layout = LAYOUTS[layout_name]
    rig = Rig(layout_fmu(layout, tmp_path), layout.n_array)
    f = rig.inst
    declared = {m.name for m in f.md.modelVariables}
    try:
        names = ["q", "M0", "tau", "alpha", "n"] if rig.array else ["q[2]", "alpha", "tau[1]"]
        assert set(names) <= declared
        u = ct.POINTER(ct.c_uint)
        get = f.fn("fmi3GetFloat32", u, _sz, _vp, _sz)
        put = f.fn("fmi3SetInt8", u, _sz, _vp, _sz)
        if rig.array:
            assert rig.call("EnterConfigurationMode") == OK, f.text()
            for name in ("q", "M0", "alpha"):
                vr = (ct.c_uint * 1)(f.vr[name])
                _refused(
                    f,
                    lambda vr=vr: f.get_vr("Float64", [vr[0]], n_values=64)[0],
                    f"{name} (value reference {vr[0]}, index 0 of the call): only the structural parameters",
                )
            assert rig.call("ExitConfigurationMode") == OK, f.text()
        assert f.enter_init() == OK, f.text()
        unknown = (ct.c_uint * 1)(max(f.vr.values()) + 1)
        for fn, fname in ((get, "fmi3GetFloat32"), (put, "fmi3SetInt8")):
            buf = (ct.c_byte * 512)()
            _refused(
                f,
                lambda fn=fn, buf=buf: fn(f.c, unknown, 1, buf, 64),
                fname,
                f"unknown value reference {unknown[0]} (index 0 of the call)",
            )
        for name in names:
            vr, buf = (ct.c_uint * 1)(f.vr[name]), (ct.c_byte * 512)()
            for fn, fname, t in ((get, "fmi3GetFloat32", "Float32"), (put, "fmi3SetInt8", "Int8")):
                _refused(
                    f,
                    lambda fn=fn, vr=vr, buf=buf: fn(f.c, vr, 1, buf, 64),
                    fname,
                    f": {name} (value reference {vr[0]}, index 0 of the call) is not of type {t}",
                )
    finally:
        rig.free()
