"""The sample clock as FMI 3.0 clocks: the clocked controllers in Co-Simulation event mode and in Scheduled
Execution, through fmpy's FMI 3.0 interfaces, give the Gauss-Seidel loop of the plain controller bit for bit;
they refuse the calls the clock forbids, and pass fmpy's validation and fmutool -check."""

from __future__ import annotations

import dataclasses
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3ScheduledExecution, FMU3Slave
from fmpy.validation import validate_fmu

from ntsmc.build import fmi_include_dir
from ntsmc.clocked import CLOCK_NAME, cosimulate_clocked
from ntsmc.fmu import CLOCKED_CONTROLLERS, cosimulate, fmu_dir, locate_clocked
from ntsmc.fmu_xml import N_VR, layout, token, two_joint_elements
from ntsmc.scenarios import paper_scenario

# Short runs: 1 s of the paper's scenario at Ts = 1e-3 s is 1000 ticks, in the reaching phase where the
# torque is largest and every digit of it depends on the clock's ordering (a one-tick delay changes tau at
# the first tick it reaches).
SHORT = dataclasses.replace(paper_scenario(), T=1.0, Ts=1e-3)
FIELDS = ("t", "q", "qdot", "tau", "s", "e", "edot", "z")


@pytest.fixture(scope="module")
def gauss_seidel() -> dict[tuple[str, str | None], object]:
    """The plain FMI 3.0 controller's Gauss-Seidel loops, computed once per (law, discretisation)."""
    return {}


def _reference(cache: dict, law: str, gains: dict | None) -> object:
    key = (law, None if gains is None else str(sorted(gains.items())))
    if key not in cache:
        cache[key] = cosimulate(law, fmi=3, scenario=SHORT, gains=gains)
    return cache[key]


@pytest.mark.parametrize(
    "mode, arrays, law, gains",
    [
        ("event-mode", False, "st-ntsmc", None),
        ("scheduled", False, "st-ntsmc", None),
        ("event-mode", True, "st-ntsmc", None),
        ("scheduled", True, "ntsmc-sign", None),
        ("event-mode", False, "st-ntsmc", {"discretisation": "implicit"}),
        ("scheduled", True, "c-tsmc", None),
    ],
)
def test_the_clocked_loop_is_the_gauss_seidel_loop_bit_for_bit(
    gauss_seidel: dict, mode: str, arrays: bool, law: str, gains: dict | None
) -> None:
    ref = _reference(gauss_seidel, law, gains)
    got = cosimulate_clocked(law, SHORT, gains, mode=mode, arrays=arrays)
    assert got.meta["coupling"] == f"clock: {mode}" and not got.meta["compensate_delay"]
    for name in FIELDS:
        a, b = np.asarray(getattr(got, name)), np.asarray(getattr(ref, name))
        assert a.shape == b.shape and np.array_equal(a, b), (name, np.max(np.abs(a - b)))
    assert np.max(np.abs(got.tau)) > 1.0  # the loop ran: a torque that does something


def test_the_clock_follows_every_variable_in_both_layouts() -> None:
    for arrays, expected in ((False, sum(len(two_joint_elements(v)) for v in layout(2))), (True, N_VR + 1)):
        md = read_model_description(locate_clocked(arrays), validate=True)
        clock = next(v for v in md.modelVariables if v.name == CLOCK_NAME)
        assert clock.valueReference == expected and clock.type == "Clock" and clock.causality == "input"
        assert md.coSimulation.hasEventMode and md.scheduledExecution is not None
        clocked = {v.name for v in md.modelVariables if v.clocks}
        io = {v.name for v in md.modelVariables if v.causality in ("input", "output") and v.type != "Clock"}
        assert clocked == io and all(v.variability == "discrete" for v in md.modelVariables if v.clocks)


class _Messages(list):
    def __call__(self, env: object, status: int, category: bytes, message: bytes) -> None:
        self.append(message.decode())


def _instance(tmp: str, kind: type, log: _Messages, **kw: object) -> object:
    path = locate_clocked(False)
    md = read_model_description(path)
    iface = md.scheduledExecution if kind is FMU3ScheduledExecution else md.coSimulation
    f = kind(
        guid=md.guid,
        unzipDirectory=extract(path, unzipdir=tmp),
        modelIdentifier=iface.modelIdentifier,
        instanceName="c",
    )
    f.instantiate(logMessage=log, **kw)
    f.vr = {v.name: v.valueReference for v in md.modelVariables}
    return f


def test_a_master_without_event_mode_is_refused_with_the_plain_controller_named() -> None:
    log = _Messages()
    with tempfile.TemporaryDirectory() as tmp, pytest.raises(Exception, match="Failed to instantiate"):
        _instance(tmp, FMU3Slave, log)
    assert any("eventModeUsed = false" in m and "ntsmc_controller_fmi3.fmu" in m for m in log), log


def test_event_mode_refuses_what_the_clock_forbids() -> None:
    log = _Messages()
    with tempfile.TemporaryDirectory() as tmp:
        f = _instance(tmp, FMU3Slave, log, eventModeUsed=True)
        vr = f.vr
        f.setFloat64([vr["Ts"]], [1e-3])
        f.enterInitializationMode(startTime=0.0)
        f.exitInitializationMode()  # event mode at the first tick, the clock not yet active
        with pytest.raises(FMICallException):
            f.setFloat64([vr["alpha"]], [1.5])  # a tunable parameter is checked in event mode too
        assert "alpha" in log[-1] and "is invalid" in log[-1], log[-1]
        with pytest.raises(FMICallException):
            f.setFloat64([vr["q[1]"]], [0.1])
        assert "clocked by the sample clock" in log[-1] and "the clock inactive" in log[-1], log[-1]
        with pytest.raises(FMICallException):
            f.enterStepMode()
            f.doStep(0.0, 1e-3)  # the tick at t = 0 was not handled
        assert "was not handled" in log[-1], log[-1]
        f.enterEventMode()
        f.setClock([vr[CLOCK_NAME]], [True])
        f.setFloat64([vr["q[1]"]], [0.1])
        assert np.isfinite(f.getFloat64([vr["tau[1]"]])[0])
        with pytest.raises(FMICallException):
            f.enterStepMode()  # the tick is handled by fmi3UpdateDiscreteStates first
        assert "fmi3UpdateDiscreteStates" in log[-1], log[-1]
        f.updateDiscreteStates()
        assert f.getClock([vr[CLOCK_NAME]]) == [False]
        f.enterStepMode()
        with pytest.raises(FMICallException):
            f.getFloat64([vr["tau[1]"]])  # clocked: not readable in step mode
        with pytest.raises(FMICallException):
            f.doStep(0.0, 1.5e-3)  # passes the tick at 1e-3
        assert "passes the tick" in log[-1], log[-1]
        event, *_ = f.doStep(0.0, 5e-4)
        assert not event
        event, *_ = f.doStep(5e-4, 5e-4)
        assert event  # the step ended on the next tick
        f.enterEventMode()
        f.setClock([vr[CLOCK_NAME]], [True])
        f.setFloat64([vr["q[1]"]], [0.1])
        assert np.isfinite(f.getFloat64([vr["tau[1]"]])[0])  # readable again while the clock ticks
        f.updateDiscreteStates()
        with pytest.raises(FMICallException):
            f.setClock([vr[CLOCK_NAME]], [True])  # t = 1e-3 was handled: the next tick is at 2e-3
        assert "no tick of the sample clock" in log[-1], log[-1]
        with pytest.raises(FMICallException):
            f.getFMUState()
        assert 'canGetAndSetFMUState="false"' in log[-1], log[-1]
        f.terminate()
        f.freeInstance()


def test_scheduled_execution_activates_the_ticks_in_order() -> None:
    log = _Messages()
    with tempfile.TemporaryDirectory() as tmp:
        f = _instance(tmp, FMU3ScheduledExecution, log)
        vr = f.vr
        f.setFloat64([vr["Ts"]], [1e-3])
        f.enterInitializationMode(startTime=0.0)
        f.exitInitializationMode()
        with pytest.raises(FMICallException):
            f.activateModelPartition(vr[CLOCK_NAME], 1e-3)  # the tick at 0 comes first
        assert "not the next tick" in log[-1], log[-1]
        with pytest.raises(FMICallException):
            f.activateModelPartition(vr["tau[1]"], 0.0)
        assert "is no clock" in log[-1], log[-1]
        f.setFloat64([vr["q[1]"], vr["q[2]"]], [0.0, 0.0])
        f.activateModelPartition(vr[CLOCK_NAME], 0.0)
        tau0 = f.getFloat64([vr["tau[1]"], vr["tau[2]"]])
        assert all(np.isfinite(tau0)) and any(abs(x) > 0 for x in tau0)
        f.activateModelPartition(vr[CLOCK_NAME], 1e-3)
        f.terminate()
        f.freeInstance()


def test_the_plain_controller_still_refuses_event_mode() -> None:
    path = fmu_dir() / "ntsmc_controller_fmi3.fmu"
    md = read_model_description(path)
    assert not md.coSimulation.hasEventMode and md.scheduledExecution is None
    assert not any(v.type == "Clock" for v in md.modelVariables)


@pytest.mark.parametrize("arrays", [False, True])
def test_the_clocked_fmus_pass_fmpy_validation(arrays: bool) -> None:
    assert validate_fmu(str(locate_clocked(arrays))) == []


@pytest.mark.parametrize("name", sorted(CLOCKED_CONTROLLERS.values()))
def test_fmutool_checks_the_clocked_controllers(name: str) -> None:
    exe = Path(sys.executable).with_name("fmutool")
    assert exe.is_file() or shutil.which("fmutool"), "fmutool (fmu-manipulation-toolbox) is a test dependency"
    out = subprocess.run(
        [str(exe) if exe.is_file() else "fmutool", "-input", str(fmu_dir() / name), "-check"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    text = out.stdout + out.stderr
    assert out.returncode == 0, text
    assert "This FMU seems to be compliant with FMI-3.0." in text, text
    assert "No semantic error against the FMI-3 standard." in text, text
    assert "ERROR" not in text, text


def test_the_clocked_sources_name_their_fmu_with_the_generated_token() -> None:
    """config.h's names and tokens of the clocked variants (their sources/ rebuild them without CMake)."""
    text = (Path(__file__).resolve().parents[1] / "fmu_src" / "Controller" / "config.h").read_text()
    for ident in ("ntsmc_controller_clocked", "ntsmc_controller_n_clocked"):
        assert f'#define NTSMC_VARIANT_NAME "{ident}"\n#define NTSMC_VARIANT_TOKEN "{token(ident)}"' in text, ident
        md = read_model_description(fmu_dir() / f"{ident}_fmi3.fmu")
        assert md.guid == token(ident) and md.coSimulation.modelIdentifier == ident


def test_the_clocked_array_fmu_rebuilds_from_its_sources_and_build_description(tmp_path: Path) -> None:
    """sources/ and buildDescription.xml alone (its preprocessor definitions) give the same clocked FMU."""
    src = locate_clocked(True)
    md = read_model_description(src)
    (conf,) = md.buildConfigurations
    files = [f for fs in conf.sourceFileSets for f in fs.sourceFiles]
    defs = [
        f"-D{d.name}" + (f"={d.value}" if d.value else "")
        for fs in conf.sourceFileSets
        for d in fs.preprocessorDefinitions
    ]
    assert "-DNTSMC_CLOCKED" in defs and "-DNTSMC_FMI3_ARRAYS" in defs, defs
    unz = tmp_path / "fmu"
    with zipfile.ZipFile(src) as z:
        z.extractall(unz)
    cc = shutil.which("cc") or shutil.which("gcc")
    assert cc, "a C compiler is needed (the FMUs are built with one)"
    so = unz / "binaries" / "x86_64-linux" / f"{md.coSimulation.modelIdentifier}.so"
    cmd = [cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-shared", "-fPIC", *defs]
    cmd += [f"-I{unz / 'sources'}", f"-I{fmi_include_dir()}", *(str(unz / "sources" / f) for f in files)]
    proc = subprocess.run([*cmd, "-lm", "-o", str(so)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    rebuilt = tmp_path / src.name
    with zipfile.ZipFile(rebuilt, "w") as z:
        for p in unz.rglob("*"):
            z.write(p, p.relative_to(unz).as_posix())
    sc = dataclasses.replace(SHORT, T=0.1)
    a = cosimulate_clocked("st-ntsmc", sc, mode="scheduled", arrays=True, controller_fmu=rebuilt)
    b = cosimulate_clocked("st-ntsmc", sc, mode="scheduled", arrays=True)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.tau, b.tau)


def test_every_requested_interval_is_written_with_its_qualifier() -> None:
    """fmi3GetIntervalDecimal writes an interval and a qualifier for each value reference asked for, the clock
    named twice in one call included: changed in initialization mode (the master reads the fixed Ts there),
    unchanged afterwards."""
    from fmpy.fmi3 import fmi3Float64, fmi3IntervalQualifier, fmi3ValueReference

    unset = 7  # no qualifier of the standard: a slot the call did not write keeps it
    log = _Messages()
    with tempfile.TemporaryDirectory() as tmp:
        f = _instance(tmp, FMU3Slave, log, eventModeUsed=True)
        clock = f.vr[CLOCK_NAME]
        f.setFloat64([f.vr["Ts"]], [2e-3])

        def ask() -> tuple[list[float], list[int]]:
            refs = (fmi3ValueReference * 2)(clock, clock)
            intervals, qualifiers = (fmi3Float64 * 2)(-1.0, -1.0), (fmi3IntervalQualifier * 2)(unset, unset)
            f.getIntervalDecimal(refs, intervals, qualifiers)
            return list(intervals), list(qualifiers)

        f.enterInitializationMode(startTime=0.0)
        assert ask() == ([2e-3, 2e-3], [2, 2])  # fmi3IntervalChanged
        f.exitInitializationMode()
        assert ask() == ([2e-3, 2e-3], [1, 1])  # fmi3IntervalUnchanged
        f.terminate()
        f.freeInstance()


def test_a_missing_reference_array_is_refused_by_every_clock_call() -> None:
    """The clock calls with nValueReferences = 1 and valueReferences = NULL: refused with the argument named (a
    call that read through the null pointer would end the master)."""
    from fmpy.fmi3 import fmi3Boolean, fmi3Float64, fmi3IntervalQualifier

    log = _Messages()
    with tempfile.TemporaryDirectory() as tmp:
        f = _instance(tmp, FMU3Slave, log, eventModeUsed=True)
        f.enterInitializationMode(startTime=0.0)
        calls = {
            "fmi3GetIntervalDecimal": lambda: f.fmi3GetIntervalDecimal(
                f.component, None, 1, (fmi3Float64 * 1)(), (fmi3IntervalQualifier * 1)()
            ),
            "fmi3GetShiftDecimal": lambda: f.fmi3GetShiftDecimal(f.component, None, 1, (fmi3Float64 * 1)()),
        }
        for name, call in calls.items():
            n0 = len(log)
            with pytest.raises(FMICallException):
                call()
            assert any(name in m and "valueReferences" in m for m in log[n0:]), log[n0:]
        f.exitInitializationMode()  # event mode at the first tick
        for name, call in {
            "fmi3GetClock": lambda: f.fmi3GetClock(f.component, None, 1, (fmi3Boolean * 1)()),
            "fmi3SetClock": lambda: f.fmi3SetClock(f.component, None, 1, (fmi3Boolean * 1)(True)),
        }.items():
            n0 = len(log)
            with pytest.raises(FMICallException):
                call()
            assert any(name in m and "valueReferences" in m for m in log[n0:]), log[n0:]
        f.terminate()
        f.freeInstance()


@pytest.mark.parametrize("values", [(True, False), (False, True), (True, True, False)], ids=["on-off", "off-on", "3"])
def test_the_clock_named_twice_with_two_values_is_refused_and_with_one_value_set(values: tuple[bool, ...]) -> None:
    """fmi3SetClock with the sample clock named several times: every value compared with the first, so a call that
    both activates and deactivates it is refused with the reason (whichever element disagrees), and one that names
    it twice with the same value sets it."""
    from fmpy.fmi3 import fmi3Boolean, fmi3ValueReference

    log = _Messages()
    with tempfile.TemporaryDirectory() as tmp:
        f = _instance(tmp, FMU3Slave, log, eventModeUsed=True)
        clock = f.vr[CLOCK_NAME]
        f.enterInitializationMode(startTime=0.0)
        f.exitInitializationMode()  # event mode at the first tick
        n = len(values)
        refs = (fmi3ValueReference * n)(*([clock] * n))
        n0 = len(log)
        with pytest.raises(FMICallException):
            f.fmi3SetClock(f.component, refs, n, (fmi3Boolean * n)(*values))
        assert any("both activated and deactivated in one call" in m for m in log[n0:]), log[n0:]
        f.fmi3SetClock(f.component, refs, n, (fmi3Boolean * n)(*([values[0]] * n)))  # the same value: set
        got = (fmi3Boolean * 1)()
        f.fmi3GetClock(f.component, refs, 1, got)
        assert bool(got[0]) == values[0]
        f.terminate()
        f.freeInstance()
