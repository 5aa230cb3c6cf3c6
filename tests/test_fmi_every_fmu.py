"""Every FMU the build makes (the controllers and their variants, the plants, the clocked controllers, FMI 2.0 and
3.0) answers the FMI functions alike: what the standard forbids is refused with a logged reason and changes
nothing, the functions of types it has no variables of name the variable, a NULL instance or array is an error
and never a crash, and the plain Co-Simulation life cycle (initialise, step, FMU state round trip, terminate,
reset) runs with the start values. Every instance function of the standard's header, called with NULL pointers and
zero numbers in each machine state, answers with one of the standard's statuses.

Driven through each FMU's own binary with raw FMI calls (tests/fmi_driver.py), the clocked ones through their
plain Co-Simulation interface (their clocked use: tests/test_clocks.py).
"""

from __future__ import annotations

import ctypes as ct
import re
from pathlib import Path

import pytest

from ntsmc.fmu import fmu_dir

from fmi_driver import ERROR, FMU, OK, Instance, unzip

FMUS = sorted(p.name for p in fmu_dir().glob("*.fmu"))
# the FMI 3.0 variable types no ntsmc FMU has variables of (fmi3Functions.c ABSENT_GETTER / ABSENT_SETTER)
ABSENT_TYPES = {
    "Float32": ct.c_float,
    "Int8": ct.c_int8,
    "UInt8": ct.c_uint8,
    "Int16": ct.c_int16,
    "UInt16": ct.c_uint16,
    "UInt32": ct.c_uint32,
    "UInt64": ct.c_uint64,
    "String": ct.c_char_p,
}
STEP = 1e-4  # s: the controllers' default Ts, a step every FMU takes
_vp, _sz = ct.c_void_p, ct.c_size_t
HEADERS = Path(__file__).resolve().parents[1] / "fmu_src" / "include"
# the parameter types that are not a C int: the floating-point ones (x86-64 and AArch64 pass them in other
# registers), the 64-bit and bool ones, and the typedefs of pointers (an instance, a state, a string, an environment)
_POINTERS = (
    "fmi2Component",
    "fmi3Instance",
    "fmi2FMUstate",
    "fmi3FMUState",
    "fmi2String",
    "fmi3String",
    "fmi3Binary",
    "fmi2ComponentEnvironment",
    "fmi3InstanceEnvironment",
)
_SCALARS = {
    **{t: _vp for t in _POINTERS},
    "fmi2Real": ct.c_double,
    "fmi3Float64": ct.c_double,
    "fmi3Float32": ct.c_float,
    "fmi3Boolean": ct.c_bool,
    "size_t": _sz,
    "fmi3UInt64": ct.c_uint64,
    "fmi3Int64": ct.c_int64,
    "fmi3Clock": ct.c_bool,
}


def _prototypes(v: int) -> dict[str, list[object]]:
    """The parameter types of every instance function of the standard's FMI v header (its `fmiNXxxTYPE(...)`
    typedefs): a pointer or array is a pointer, a scalar its C type (int when not in _SCALARS)."""
    text = (HEADERS / f"fmi{v}FunctionTypes.h").read_text(encoding="utf-8")
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.DOTALL)
    out: dict[str, list[object]] = {}
    for name, params in re.findall(rf"typedef\s+fmi{v}Status\s+(fmi{v}\w+)TYPE\s*\(([^)]*)\)", text):
        types: list[object] = []
        for param in (x.strip() for x in params.split(",")):
            if "*" in param or "[" in param:
                types.append(_vp)
            else:
                words = param.replace("const ", "").split()
                types.append(_SCALARS.get(words[0], ct.c_int) if len(words) > 1 else ct.c_int)
        assert types and types[0] is _vp, (name, params)  # every one takes the instance first
        out[name] = types
    return out


def test_the_build_makes_every_fmu_this_file_sweeps() -> None:
    # the two-joint controllers and plants, the integer-coded twin, the n-joint and clocked variants, the servo and
    # the chains: a build that lost one would shrink the sweep without a failure
    assert len(FMUS) >= 18, FMUS
    assert {"ntsmc_controller_fmi2.fmu", "ntsmc_plant_fmi3.fmu", "ntsmc_controller_n_clocked_fmi3.fmu"} <= set(FMUS)


@pytest.fixture(params=FMUS, ids=[n.removesuffix(".fmu") for n in FMUS])
def fmu(request: pytest.FixtureRequest, tmp_path: Path) -> FMU:
    return unzip(fmu_dir() / request.param, tmp_path / "u")


def _output(fmu: FMU) -> tuple[int, int]:
    """A Float64 output of the FMU: its value reference and value count (an FMI 3.0 array's count is its
    structural parameter n at its start value)."""
    out = next(v for v in fmu.variables if v.kind in ("calculated", "exact_output") and v.type == "Float64")
    md = next(m for m in fmu.md.modelVariables if m.name == out.name)
    return out.vr, int(fmu.var["n"].start) if getattr(md, "dimensions", None) else 1


def first_unknown(fmu: FMU) -> int:
    """The smallest value reference past every declared variable but the sample clock (which the clocked FMUs
    number right after them): an FMU's access table ends there."""
    clock = {m.valueReference for m in fmu.md.modelVariables if m.type == "Clock"}
    return 1 + max(m.valueReference for m in fmu.md.modelVariables if m.valueReference not in clock)


def _refused(f: Instance, what: str, call, *words: str) -> None:
    n0 = len(f.messages)
    assert call() == ERROR, what
    said = f.since(n0)
    for w in words:
        assert w in said, (what, said)


def test_every_fmu_refuses_what_the_standard_forbids_and_runs_its_life_cycle(fmu: FMU) -> None:
    v = fmu.fmi
    vr, count = _output(fmu)
    out = next(x.name for x in fmu.variables if x.vr == vr)
    clocked = fmu.md.modelIdentifier.endswith("_clocked")  # its clock needs event mode (tests/test_clocks.py)

    def read(g: Instance) -> tuple[int, list[float]]:
        return g.get_vr("Float64", [vr], n_values=count) if v == 3 else g.get_vr("Float64", [vr])

    with (
        Instance(fmu, name="sweep", logging_on=True, event_mode=clocked) as f,
        Instance(fmu, name="reference", event_mode=clocked) as ref,
    ):
        assert f.c and ref.c, f.text()
        # the state machine: nothing runs before initialization
        _refused(f, "doStep before initialization", lambda: f.do_step(0.0, STEP), "illegal call sequence")
        _refused(f, "exit without enter", f.exit_init, "illegal call sequence")
        _refused(f, "terminate in Instantiated", f.terminate, "illegal call sequence")
        if v == 3:
            _refused(f, "get in Instantiated", lambda: read(f)[0], "illegal call sequence")
        _refused(f, "unknown log category", lambda: f.debug_logging(True, ["logNothing"]), "unknown log category")
        assert f.enter_init() == OK and ref.enter_init() == OK, f.text()
        _refused(f, "enter twice", f.enter_init, "illegal call sequence")
        # arguments: an unknown reference, a NULL value or reference array, a type the FMU has none of
        _refused(f, "unknown value reference", lambda: f.get_vr("Float64", [9999])[0], "unknown value reference 9999")
        past = first_unknown(fmu)  # the first reference past the declared ones: the edge of the access table
        for t in ("Float64", "Int32", "Boolean"):
            _refused(f, f"{t} reference {past}", lambda t=t: f.get_vr(t, [past])[0], f"value reference {past}")
            _refused(f, f"set {t} reference {past}", lambda t=t: f.set_vr(t, [past], [0]), f"value reference {past}")
        _refused(f, "NULL values", lambda: f.get_vr("Float64", [vr], null_values=True)[0], "NULL")
        get = f.lib["GetFloat64"]
        null_refs = get(f.c, None, 1, (ct.c_double * 4)(), *([4] if v == 3 else []))
        assert null_refs == ERROR and "NULL" in f.text()
        if v == 3:
            for t, ctype in ABSENT_TYPES.items():
                for op in ("Get", "Set"):
                    fn = f.fn(f"fmi3{op}{t}", ct.POINTER(ct.c_uint), _sz, ct.POINTER(ctype), _sz)
                    refs, vals = (ct.c_uint * 1)(vr), (ctype * 1)()
                    assert fn(f.c, refs, 0, vals, 0) == OK, (op, t)  # nothing asked: nothing wrong
                    _refused(f, f"{op}{t}", lambda fn=fn, refs=refs, vals=vals: fn(f.c, refs, 1, vals, 1), t, out)
                    unknown = (ct.c_uint * 1)(9999)
                    _refused(f, f"{op}{t} 9999", lambda fn=fn, u=unknown, vals=vals: fn(f.c, u, 1, vals, 1), "9999")
                    _refused(f, f"{op}{t} NULL", lambda fn=fn, vals=vals: fn(f.c, None, 1, vals, 1), "NULL")
        # a NULL instance is an error, not a crash
        assert f.lib["GetFloat64"](None, (ct.c_uint * 1)(vr), 1, (ct.c_double * 2)(), *([1] if v == 3 else [])) == ERROR
        assert f.fn(f"fmi{v}Terminate")(None) == ERROR
        assert f.exit_init() == OK and ref.exit_init() == OK, f.text()
        steps = 0 if clocked else 5  # a clocked FMU's outputs are read in its clock's events (tests/test_clocks.py)
        if clocked:  # initialization ends in event mode: out of it, into step mode
            assert f.fn("fmi3EnterStepMode")(f.c) == OK, f.text()
        # after the refusals the instance computes what a fresh one does, step by step, and its state round-trips
        for k in range(steps):
            assert f.do_step(k * STEP, STEP) == OK and ref.do_step(k * STEP, STEP) == OK, f.text()
            assert read(f) == read(ref), k
            assert read(f)[0] == OK, f.text()
        if fmu.md.coSimulation.canGetAndSetFMUstate:
            status, state = f.get_state()
            assert status == OK, f.text()
            status, data = f.serialize(state)
            assert status == OK, f.text()
            before = read(f)
            assert f.do_step(steps * STEP, STEP) == OK
            status, back = f.deserialize(data)
            assert status == OK and f.set_state(back) == OK, f.text()
            assert f.serialize(back) == (OK, data) and read(f) == before
            assert f.free_state(back) == OK and f.free_state(state) == OK
            steps += 1
        else:  # as its description says (the clocked controllers)
            _refused(f, "FMU state", lambda: f.get_state()[0], "not supported", 'canGetAndSetFMUState="false"')
        _refused(f, "wrong communication point", lambda: f.do_step(1.0, STEP), "currentCommunicationPoint")
        _refused(f, "zero step", lambda: f.do_step(steps * STEP, 0.0), "must be finite and > 0")
        assert f.terminate() == OK, f.text()
        _refused(f, "doStep after terminate", lambda: f.do_step(steps * STEP, STEP), "illegal call sequence")
        if not clocked:
            assert read(f)[0] == OK  # reading is allowed after termination
        assert f.reset() == OK, f.text()
        _refused(f, "get after reset", lambda: read(f)[0], "illegal call sequence")


@pytest.mark.parametrize("state", ("null instance", "instantiated", "step mode", "terminated"))
def test_every_fmi_function_with_null_arguments_answers_with_a_status_in_every_machine_state(
    fmu: FMU, state: str
) -> None:
    """Every instance function of the standard's header, called with a NULL instance, or on a live instance in
    Instantiated, in step mode or Terminated with every pointer NULL and every number 0: a status from the
    standard's set (an error where the call is not allowed or an argument is missing), never a crash; the instance
    is freed afterwards. A NULL instance is always an error."""
    v = fmu.fmi
    protos = _prototypes(v)
    assert len(protos) >= (30 if v == 2 else 45), sorted(protos)  # the header was read
    clocked = fmu.md.modelIdentifier.endswith("_clocked")
    f = Instance(fmu, name="null-args", logging_on=True, event_mode=clocked)
    assert f.c, f.text()
    try:
        if state in ("step mode", "terminated"):
            assert f.enter_init() == OK and f.exit_init() == OK, f.text()
            if clocked:
                assert f.fn("fmi3EnterStepMode")(f.c) == OK, f.text()
            if state == "terminated":
                assert f.terminate() == OK, f.text()
        for name, types in sorted(protos.items()):
            if name.endswith(("Instantiate", "FreeInstance")) or name == f"fmi{v}Reset":
                continue  # the life cycle itself: made and ended around this loop
            fn = f.lib.dll[name]
            fn.argtypes, fn.restype = types, ct.c_int
            args = [None if t is _vp else t(0) for t in types]  # type: ignore[operator]
            if state != "null instance":
                args[0] = f.c
            status = fn(*args)
            assert status in (OK, 1, 2, ERROR), (name, status)  # 1 warning, 2 discard
            if state == "null instance":
                assert status == ERROR, name
    finally:
        f.free()
