"""The FMI API of the controller and plant FMUs: the state machine, refusals of wrong calls and invalid
values (each with a logged reason, and changing nothing), parameter range checks, and the log
categories (no allocation in the step loop: tests/test_memory.py).

Every FMU is driven through its own binary with raw FMI calls (tests/fmi_driver.py), so that refusals are
seen as status codes and the FMU's log messages, not as exceptions of an importer.
"""

from __future__ import annotations

import ctypes as ct
import math
from typing import Any, Callable

import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from ntsmc import fmu as nfmu
from ntsmc.registry import ENUMERATIONS

from fmi_driver import ALL, ERROR, FMI2_MODEL_EXCHANGE, IDS, OK, TS, Instance

CATEGORIES = {"logEvents", "logStatusWarning", "logStatusError"}
_vp, _sz = ct.c_void_p, ct.c_size_t


# ---- state machine ------------------------------------------------------------------


@pytest.mark.parametrize("model,v", ALL, ids=IDS)
def test_illegal_call_order_is_refused_with_a_message_and_changes_nothing(
    unzipped_fmu: Callable, model: str, v: int
) -> None:
    out = ["tau[1]", "tau[2]", "z[1]"] if model == "controller" else ["q[1]", "qdot[2]"]
    inp = "q[1]" if model == "controller" else "tau[1]"
    fixed = "law" if model == "controller" else "friction"
    fkind = None if model == "controller" else "Boolean"  # None: the variable's own type
    with Instance(unzipped_fmu(model, v)) as f, Instance(unzipped_fmu(model, v), name="reference") as ref:
        refusals = [
            ("doStep before initialization", lambda: f.do_step(0.0, TS)),
            ("get in Instantiated", lambda: f.get(out)[0]),
            ("exit without enter", f.exit_init),
            ("terminate in Instantiated", f.terminate),
        ]
        for what, call in refusals:
            n0 = len(f.messages)
            assert call() == ERROR, what
            assert "illegal call sequence" in f.since(n0), what
        assert f.enter_init() == OK
        n0 = len(f.messages)
        assert f.enter_init() == ERROR and "illegal call sequence" in f.since(n0)
        assert f.exit_init() == OK
        assert f.set([inp], [0.25]) == OK and ref.set([inp], [0.25]) == OK
        ref.init()
        for what, call, text in [
            ("fixed parameter in step mode", lambda: f.set([fixed], [1], fkind), "only be set before"),
            ("wrong communication point", lambda: f.do_step(1.0, TS), "currentCommunicationPoint"),
            ("zero step", lambda: f.do_step(0.0, 0.0), "must be finite and > 0"),
            ("negative step", lambda: f.do_step(0.0, -TS), "must be finite and > 0"),
            ("NaN step", lambda: f.do_step(0.0, math.nan), "must be finite and > 0"),
            ("unknown value reference", lambda: f.get_vr("Float64", [9999])[0], "unknown value reference"),
            ("null value array", lambda: f.get_vr("Float64", [f.vr[out[0]]], null_values=True)[0], "NULL"),
            ("unknown log category", lambda: f.debug_logging(True, ["logNothing"]), "unknown log category"),
            (
                "directional derivative",
                lambda: f.fn(
                    f"fmi{v}GetDirectionalDerivative",
                    _vp,
                    _sz,
                    _vp,
                    _sz,
                    _vp,
                    _vp,
                    *([_sz, _vp, _sz] if v == 3 else []),
                )(f.c, None, 0, None, 0, None, None, *([0, None, 0] if v == 3 else [])),
                "not supported",
            ),
            ("event mode", lambda: f.fn(f"fmi{v}EnterEventMode")(f.c), "not supported"),
        ]:
            n0 = len(f.messages)
            assert call() == ERROR, what
            assert text in f.since(n0), (what, f.since(n0))
        if v == 3:
            n0 = len(f.messages)
            assert f.get_vr("Float64", [f.vr[n] for n in out], 8)[0] == ERROR and "nValues" in f.since(n0)
        # after all these refusals the instance still computes exactly what a fresh one does
        assert f.real(out) == ref.real(out)
        for k in range(20):
            assert f.do_step(k * TS, TS) == OK and ref.do_step(k * TS, TS) == OK
        assert f.real(out) == ref.real(out)
        assert f.terminate() == OK
        n0 = len(f.messages)
        assert f.do_step(20 * TS, TS) == ERROR and "illegal call sequence" in f.since(n0)
        assert f.get(out)[0] == OK  # reading is allowed after termination
        assert f.reset() == OK
        assert f.get(out)[0] == ERROR  # back in Instantiated


@pytest.mark.parametrize("v", nfmu.FMI_VERSIONS)
def test_a_repeated_get_is_checked_like_a_new_one(unzipped_fmu: Callable, v: int) -> None:
    """The controller remembers the last list of value references that passed the checks of a get; a list
    that differs in one reference, or the same list asked as another type, is checked again and refused with
    its reason, and the remembered list still recomputes its outputs after new inputs."""
    out = ["tau[1]", "tau[2]", "s[1]", "s[2]", "z[1]"]
    with Instance(unzipped_fmu("controller", v)) as f, Instance(unzipped_fmu("controller", v), name="ref") as ref:
        f.init()
        ref.init()
        vrs = [f.vr[n] for n in out]
        assert f.set(["q[1]", "qdot[2]"], [1.25, 0.5]) == OK and ref.set(["q[1]", "qdot[2]"], [1.25, 0.5]) == OK
        status, first = f.get_vr("Float64", vrs)
        assert status == OK and first == ref.real(out)
        for what, call, text in [
            ("same list as Int32", lambda: f.get_vr("Int32", vrs)[0], "is of type"),
            ("one reference unknown", lambda: f.get_vr("Float64", vrs[:-1] + [9999])[0], "unknown value reference"),
            ("one reference of another type", lambda: f.get_vr("Float64", vrs[:-1] + [f.vr["law"]])[0], "is of type"),
            ("a shorter list, one unknown", lambda: f.get_vr("Float64", [9999])[0], "unknown value reference"),
        ]:
            n0 = len(f.messages)
            assert call() == ERROR, what
            assert text in f.since(n0), (what, f.since(n0))
        assert f.set(["q[2]"], [0.75]) == OK and ref.set(["q[2]"], [0.75]) == OK
        status, second = f.get_vr("Float64", vrs)
        assert status == OK and second == ref.real(out) and second != first


@pytest.mark.parametrize("v", nfmu.FMI_VERSIONS)
def test_instantiation_refuses_a_wrong_token_and_model_exchange(unzipped_fmu: Callable, v: int) -> None:
    fmu = unzipped_fmu("controller", v)
    wrong = Instance(fmu, token="{00000000-0000-0000-0000-000000000000}")
    assert wrong.c is None
    assert any("instantiation token" in m for m in wrong.errors()), wrong.messages
    if v == 2:
        # Model Exchange: fmi2Instantiate with fmi2ModelExchange returns NULL
        assert Instance(fmu, fmi2_type=FMI2_MODEL_EXCHANGE).c is None
    else:
        event_mode = Instance(fmu, event_mode=True)  # hasEventMode="false"
        assert event_mode.c is None
        assert any("eventModeUsed" in m for m in event_mode.errors()), event_mode.messages


# ---- parameter refusals -------------------------------------------------------------

CONTROLLER_BAD = [
    ("alpha", 0.0, "alpha must be in (0, 1)"),
    ("alpha", 1.0, "alpha must be in (0, 1)"),
    ("alpha", 1.5, "alpha must be in (0, 1)"),
    ("lambda", 0.0, "lambda must be finite and > 0"),
    ("lambda", -3.0, "lambda must be finite and > 0"),
    ("beta1[1]", -1.0, "beta1 must be finite and > 0"),
    ("beta2[2]", 0.0, "beta2 must be finite and > 0"),
    ("k1[2]", 0.0, "k1 must be finite and > 0"),
    ("k2[1]", -5.0, "k2 must be finite and > 0"),
    ("eta[2]", 0.0, "eta must be finite and > 0"),
    ("boundary_layer", 0.0, "boundary_layer must be finite and > 0"),
    ("eps_guard", 0.0, "eps_guard must be finite and > 0"),
    ("gamma", 1.0, "gamma must be in (1, 2)"),
    ("gamma", 2.0, "gamma must be in (1, 2)"),
    ("phi", 1.0, "phi must be in (0, 1)"),
    ("beta[1]", 0.0, "beta must be finite and > 0"),
    ("eta1[2]", -1.0, "eta1 must be finite and > 0"),
    ("eta2[1]", 0.0, "eta2 must be finite and > 0"),
    ("m2", 0.0, "m2 must be finite and > 0"),
    ("l1", -1.0, "l1 must be finite and > 0"),
    ("g", -9.81, "g must be finite and >= 0"),
    ("omega", -1.0, "omega must be finite and >= 0"),
]
PLANT_BAD = [
    ("m1", 0.0, "m1 must be finite and > 0"),
    ("l2", -1.0, "l2 must be finite and > 0"),
    ("g", -1.0, "g must be finite and >= 0"),
    ("h_max", 0.0, "h_max must be finite and > 0"),
    ("h_max", -1e-4, "h_max must be finite and > 0"),
]
BAD = [("controller", *b) for b in CONTROLLER_BAD] + [("plant", *b) for b in PLANT_BAD]


@pytest.mark.parametrize("v", nfmu.FMI_VERSIONS)
@pytest.mark.parametrize("model,name,value,rule", BAD, ids=[f"{m}-{n}={x:g}" for m, n, x, _ in BAD])
def test_invalid_parameter_is_refused_naming_parameter_and_range(
    unzipped_fmu: Callable, v: int, model: str, name: str, value: float, rule: str
) -> None:
    with Instance(unzipped_fmu(model, v)) as f:
        good = f.var[name].start
        # accepted while instantiated (ranges are checked as a whole at the end of initialization) ...
        assert f.set([name], [value]) == OK
        assert f.enter_init() == OK
        n0 = len(f.messages)
        assert f.exit_init() == ERROR
        msg = f.since(n0)
        assert f"{name} = " in msg and rule in msg, msg
        # ... and the instance stays in initialization mode: corrected, it goes on
        assert f.set([name], [float(good)]) == OK
        assert f.exit_init() == OK
        # a tunable parameter set in step mode is checked at once and the whole call undone
        other = "beta1[2]" if model == "controller" else "m2"
        before = f.real([name, other])
        n0 = len(f.messages)
        assert f.set([other, name], [7.0, value]) == ERROR
        assert rule in f.since(n0)
        assert f.real([name, other]) == before
        assert f.do_step(0.0, TS) == OK


@pytest.mark.parametrize("v", nfmu.FMI_VERSIONS)
@pytest.mark.parametrize("law", [-1, 5])
def test_law_index_outside_0_to_4_is_refused(unzipped_fmu: Callable, v: int, law: int) -> None:
    with Instance(unzipped_fmu("controller", v)) as f:
        assert f.set(["law"], [law]) == OK
        assert f.enter_init() == OK
        n0 = len(f.messages)
        assert f.exit_init() == ERROR
        assert f"law = {law} is invalid" in f.since(n0) and "0..4" in f.since(n0)


# ---- the enumerations law, anti_windup, discretisation ---------------------------------


@pytest.mark.parametrize("v", nfmu.FMI_VERSIONS)
def test_every_enumeration_item_is_set_and_read_back_through_fmpy(unzipped_fmu: Callable, v: int) -> None:
    """fmpy, as a tool would: FMI 2.0's fmi2SetInteger / fmi2GetInteger, FMI 3.0's fmi3SetInt64 / fmi3GetInt64."""
    fmu = unzipped_fmu("controller", v)
    md = fmu.md
    types = {t.name: t for t in md.typeDefinitions}
    cls = FMU3Slave if v == 3 else FMU2Slave
    slave: Any = cls(
        guid=md.guid,
        unzipDirectory=str(fmu.unzipdir),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="enumerations",
    )
    slave.instantiate()
    try:
        if v == 3:
            slave.enterInitializationMode(startTime=0.0)
        else:
            slave.setupExperiment(startTime=0.0)
            slave.enterInitializationMode()
        get, set_ = (slave.getInt64, slave.setInt64) if v == 3 else (slave.getInteger, slave.setInteger)
        for name, e in ENUMERATIONS.items():
            var = next(x for x in md.modelVariables if x.name == name)
            assert (var.type, var.declaredType.name) == ("Enumeration", e.type_name), name
            # fmpy reads the items the registry wrote
            assert [(it.name, int(it.value)) for it in types[e.type_name].items] == [
                (it.name, it.value) for it in e.items
            ], name
            for it in reversed(e.items):  # the last first: a value other than the start value
                set_([var.valueReference], [it.value])
                assert get([var.valueReference]) == [it.value], (name, it.name)
            set_([var.valueReference], [int(var.start)])
        slave.exitInitializationMode()
    finally:
        slave.freeInstance()


def test_fmi3_refuses_the_enumerations_through_the_int32_functions_and_says_why(unzipped_fmu: Callable) -> None:
    with Instance(unzipped_fmu("controller", 3)) as f:
        assert f.enter_init() == OK
        for name in ENUMERATIONS:
            for what in ("get", "set"):
                n0 = len(f.messages)
                status = f.get_vr("Int32", [f.vr[name]])[0] if what == "get" else f.set_vr("Int32", [f.vr[name]], [0])
                assert status == ERROR, (name, what)
                said, where = f.since(n0), f"{name} (value reference {f.vr[name]}, index 0 of the call)"
                assert f"{where} is of type Enumeration" in said, said
                assert "fmi3GetInt64 / fmi3SetInt64" in said, said
        assert f.get([*ENUMERATIONS]) == (OK, [0, 1, 0])  # the start values: st-ntsmc, conditioned, explicit


@pytest.mark.parametrize("value", [2**31, -(2**31) - 1, 2**40 + 1])
def test_fmi3_refuses_an_enumeration_value_beyond_int32_and_keeps_the_old_one(
    unzipped_fmu: Callable, value: int
) -> None:
    """An Int64 that would wrap when stored (2**40 + 1 would read as 1) is no item: refused at the set."""
    with Instance(unzipped_fmu("controller", 3)) as f:
        assert f.enter_init() == OK
        n0 = len(f.messages)
        assert f.set(["law"], [value]) == ERROR
        assert f"law (value reference {f.vr['law']}, index 0 of the call) = {value} refused" in f.since(n0)
        assert f.get(["law"]) == (OK, [0])
        assert f.exit_init() == OK


@pytest.mark.parametrize("value", [2**31 - 1, -(2**31)])
def test_fmi3_takes_an_enumeration_value_at_either_int32_bound_until_initialization_ends(
    unzipped_fmu: Callable, value: int
) -> None:
    """The Int64 bounds of the stored Int32, from the side the set takes: INT32_MAX and INT32_MIN are stored as
    they are (a choice is any integer until ExitInitializationMode, which refuses the code naming it)."""
    with Instance(unzipped_fmu("controller", 3)) as f:
        assert f.enter_init() == OK
        assert f.set(["law"], [value]) == OK, f.text()
        assert f.get(["law"]) == (OK, [value])
        n0 = len(f.messages)
        assert f.exit_init() == ERROR and "law" in f.since(n0), f.since(n0)


# ---- non-finite inputs, singular model ---------------------------------------------


@pytest.mark.parametrize("model,v", ALL, ids=IDS)
def test_nan_and_inf_inputs_are_refused_and_no_output_is_ever_nan(unzipped_fmu: Callable, model: str, v: int) -> None:
    fmu = unzipped_fmu(model, v)
    inputs = [v_.name for v_ in fmu.md.modelVariables if v_.causality == "input"]
    outs = [v_.name for v_ in fmu.md.modelVariables if v_.causality == "output"]
    with Instance(fmu) as f:
        f.init()
        before = f.real(outs)
        for name in inputs:
            for bad in (math.nan, math.inf, -math.inf):
                n0 = len(f.messages)
                assert f.set([name], [bad]) == ERROR
                assert name in f.since(n0) and "finite" in f.since(n0)
        assert f.real(outs) == before  # nothing was stored
        assert f.do_step(0.0, TS) == OK
        assert all(math.isfinite(x) for x in f.real(outs))
        if model == "controller":
            # finite inputs so large that the law overflows: an error, and the outputs stay finite
            assert f.set(["qdot[1]"], [1e308]) == OK
            n0 = len(f.messages)
            st, vals = f.get(outs)
            assert st == ERROR and "non-finite" in f.since(n0)
            assert all(math.isfinite(x) for x in vals)
        else:
            assert f.set(["tau[1]"], [1e300]) == OK
            n0 = len(f.messages)
            assert f.do_step(TS, TS) == ERROR and "non-finite" in f.since(n0)
            assert all(math.isfinite(x) for x in f.real(outs))  # the state was kept


@pytest.mark.parametrize("v", nfmu.FMI_VERSIONS)
def test_singular_external_inertia_is_an_error_not_a_nan(unzipped_fmu: Callable, v: int) -> None:
    with Instance(unzipped_fmu("controller", v)) as f:
        assert f.set(["use_external_model"], [True], "Boolean") == OK
        f.init()
        assert f.set(["M0[1,1]", "M0[2,2]"], [0.0, 0.0]) == OK
        n0 = len(f.messages)
        st, tau = f.get(["tau[1]", "tau[2]"])
        assert st == ERROR and "singular" in f.since(n0)
        assert all(math.isfinite(x) for x in tau)


@pytest.mark.parametrize("v", nfmu.FMI_VERSIONS)
@pytest.mark.parametrize(
    "name,value,message",
    [
        ("friction_scale", -1.0, "friction_scale = -1 is invalid: friction_scale must be finite and >= 0"),
        ("disturbance_amplitude", -0.1, "disturbance_amplitude must be finite and >= 0"),
        ("disturbance_frequency", 0.0, "disturbance_frequency must be finite and > 0"),
    ],
)
def test_plant_refuses_invalid_49_scales(unzipped_fmu: Callable, v: int, name: str, value: float, message: str) -> None:
    with Instance(unzipped_fmu("plant", v)) as f:
        assert f.set([name], [value]) == OK  # checked when initialization ends
        f.enter_init()
        n0 = len(f.messages)
        assert f.exit_init() == ERROR and message in f.since(n0)


# ---- logging ------------------------------------------------------------------------


@pytest.mark.parametrize("model,v", ALL, ids=IDS)
def test_log_categories_are_declared_and_honoured(fmu_paths: dict, unzipped_fmu: Callable, model: str, v: int) -> None:
    md = read_model_description(str(fmu_paths[model, v]))
    assert {c.name for c in md.logCategories} == CATEGORIES
    with Instance(unzipped_fmu(model, v), logging_on=False) as f:
        f.init()
        assert f.do_step(1.0, TS) == ERROR
        # without debug logging only the refusal is reported
        assert [c for _, c, _ in f.messages] == ["logStatusError"]
        assert f.debug_logging(False, ["logStatusError"]) == OK
        assert f.do_step(1.0, TS) == ERROR
        assert len(f.messages) == 1  # errors switched off: nothing
        assert f.debug_logging(True, ["logEvents"]) == OK
        assert f.terminate() == OK
        assert [c for _, c, _ in f.messages[1:]] == ["logEvents"]
    with Instance(unzipped_fmu(model, v), logging_on=True) as f:
        f.init()
        assert f.do_step(1.0, TS) == ERROR
        cats = [c for _, c, _ in f.messages]
        assert "logEvents" in cats and "logStatusError" in cats
        assert set(cats) <= CATEGORIES
        assert all(st == ERROR for st, c, _ in f.messages if c == "logStatusError")
        assert f.debug_logging(False, []) == OK  # all categories off
        n0 = len(f.messages)
        assert f.do_step(1.0, TS) == ERROR and f.terminate() == OK  # an error and an event, both silent
        assert len(f.messages) == n0


# ---- refusals name what the caller passed ----------------------------------------------------------------


def _refusal(f: Instance, call: Callable[[], object]) -> str:
    n0 = len(f.messages)
    status = call()
    assert (status[0] if isinstance(status, tuple) else status) == ERROR
    return f.since(n0)


@pytest.mark.parametrize("v", nfmu.FMI_VERSIONS)
def test_a_refused_get_or_set_names_the_value_reference_and_its_index_in_the_call(
    unzipped_fmu: Callable, v: int
) -> None:
    """Each refusal of a get or set names the value reference the caller passed and its index in the call."""
    with Instance(unzipped_fmu("controller", v)) as f:
        assert f.enter_init() == OK
        vr = f.vr
        q1, law, tau1, time = vr["q[1]"], vr["law"], vr["tau[1]"], vr["time"]
        cases = [
            (lambda: f.get_vr("Float64", [q1, law]), f"law (value reference {law}, index 1 of the call) is of type"),
            (lambda: f.get_vr("Float64", [q1, q1, 9999]), "unknown value reference 9999 (index 2 of the call)"),
            (
                lambda: f.set_vr("Float64", [q1, tau1], [0.0, 0.0]),
                f"(value reference {tau1}, index 1 of the call) is a",
            ),
            (lambda: f.set_vr("Float64", [time], [0.0]), f"time (value reference {time}, index 0 of the call) is the"),
            (lambda: f.set_vr("Float64", [q1, q1], [0.0, math.nan]), f"(value reference {q1}, index 1 of the call) ="),
        ]
        for call, text in cases:
            said = _refusal(f, call)
            assert text in said, said


def test_the_array_fmu_names_the_callers_value_reference_not_an_elements(tmp_path) -> None:
    """FMI 3.0 arrays: each value reference stands for elements that are the model's scalar variables; a
    refusal names the value reference the caller passed (n is 44), never the element's internal index."""
    from fmi_driver import unzip

    fmu = unzip(nfmu.locate_controller(None), tmp_path / "arr")
    with Instance(fmu) as f:
        vr = f.vr
        assert f.enter_init() == OK
        said = _refusal(f, lambda: f.get_vr("Float64", [vr["n"]]))
        assert f"n (value reference {vr['n']}, index 0 of the call) is of type Int32, not Float64" in said, said
        said = _refusal(f, lambda: f.set_vr("Float64", [vr["q"], vr["tau"]], [0.0] * 4, n_values=4))
        assert f"tau[1] (value reference {vr['tau']}, index 1 of the call) is a calculated output" in said, said
        said = _refusal(f, lambda: f.set_vr("Float64", [vr["alpha"], vr["q"]], [0.5, 0.0, math.nan], n_values=3))
        assert f"q[2] (value reference {vr['q']}, index 1 of the call) = nan refused" in said, said
        assert f.reset() == OK and f.fn("fmi3EnterConfigurationMode")(f.c) == OK
        said = _refusal(f, lambda: f.set_vr("Float64", [vr["alpha"]], [0.5]))
        assert f"alpha (value reference {vr['alpha']}, index 0 of the call): only the structural" in said, said
        internal = {str(x) for x in range(len(fmu.variables), 300)}  # the element indices beyond the FMU's own
        assert not any(f"value reference {x}" in m for m in f.errors() for x in internal), f.errors()


@pytest.mark.parametrize("model,v", ALL, ids=IDS)
def test_every_message_carries_the_instance_name_the_master_gave(unzipped_fmu: Callable, model: str, v: int) -> None:
    """The FMU keeps its own copy of instanceName, every byte of it: a one-character name and a long one with
    multibyte characters come back whole in the messages (and, in FMI 2.0, as the logger's instance name)."""
    for name in ["c", "ntsmc controller – joint 1 of 2 (ünïcode) " + "x" * 200]:
        inst = Instance(unzipped_fmu(model, v), name=name, logging_on=True)
        try:
            assert inst.c, inst.text()
            assert f'instance "{name}"' in inst.text(), inst.text()
            if v == 2:
                assert inst.names and set(inst.names) == {name}, inst.names
        finally:
            inst.free()


@pytest.mark.parametrize("v", nfmu.FMI_VERSIONS)
def test_a_type_mismatch_names_both_types_in_the_standards_own_words(unzipped_fmu: Callable, v: int) -> None:
    """A get through the functions of another type names the variable's type and the type asked for as the FMI
    version spells them: Real, Integer, Enumeration in FMI 2.0; Float64, Int32 and Enumeration (Int64), the
    enumerations' access type, in FMI 3.0."""
    real, integer, enum_access = ("Real", "Integer", "Enumeration") if v == 2 else ("Float64", "Int32", "Int64")
    enum_word = "Enumeration" if v == 2 else "Enumeration (Int64)"
    with Instance(unzipped_fmu("controller", v)) as f:
        assert f.enter_init() == OK
        q1, law = f.vr["q[1]"], f.vr["law"]
        cases = [
            (
                lambda: f.get_vr("Int32", [q1]),
                f"q[1] (value reference {q1}, index 0 of the call) is of type {real}, not {integer}",
            )
        ]
        if v == 2:  # an enumeration read as a Real
            cases.append(
                (
                    lambda: f.get_vr("Float64", [law]),
                    f"law (value reference {law}, index 0 of the call) is of type {enum_word}, not {real}",
                )
            )
        else:  # a Float64 read through the enumerations' Int64 functions
            cases.append(
                (
                    lambda: f.get_vr(enum_access, [q1]),
                    f"q[1] (value reference {q1}, index 0 of the call) is of type {real}, not {enum_word}",
                )
            )
        for call, text in cases:
            said = _refusal(f, call)
            assert text in said, said
