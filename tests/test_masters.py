"""The FMUs in independent co-simulation engines: OSP libcosim (libcosimpy), Ecos (ecospy), fmutool -check.

Both engines couple in Jacobi order: they step every FMU from t_k, then pass
the outputs to the inputs. Given the same FMUs, start values, connections,
time points and step sizes, ntsmc's Jacobi loop
(`cosimulate(..., coupling="jacobi")`) makes the same FMI calls with the same
arguments in the same order per instance, so the binaries execute the same
floating-point operations: the trajectories are equal bit for bit, and the
tests assert equality, not a tolerance. The engines' own time arithmetic is
reproduced through `time_points` / `step_sizes`:

* libcosim counts time in integer nanoseconds and passes t_k = ns/1e9 and
  h_k = t_k+1 − t_k (both as doubles);
* Ecos passes t_k+1 = t_k + Ts (accumulated) and h = Ts.

On the default grid k·Ts these differ in the last bit at some k. For ST-NTSMC
and NTSMC sat/smooth that changes q by ≤ 3e-12 rad over 10 s; NTSMC with sign
switching chatters in a band of ~1e-5 rad and C-TSMC oscillates with period 2
(README), and there a last-bit change of t moves the trajectory to a different
but equally valid chattering sequence (measured over 10 s: 3.5e-5 rad for
NTSMC sign, 1.4e-6 rad for C-TSMC under the mismatch). So the per-law
comparison uses the engines' own time points, where equality is exact.

The actuator options (tau_max, anti_windup, discretisation) are set through each engine's own setters and
compared the same way, bit for bit, for ST-NTSMC and NTSMC sign.

Both engines ignore FMI enumerations, so they run the controller's integer-coded twin (the same binaries,
law, anti_windup and discretisation declared as integers) and ntsmc's loop the enumeration FMU: the equality
also shows that the twin is the same controller.

The loops run T = 2 s: every step exercises the coupling (a difference in any
step would show), and 2 s covers the reaching phase and the sliding phase of
every law (ST-NTSMC settles at 0.62 s / 0.73 s, NTSMC at 0.8-1.5 s); the
10 s loop is run through the SSP (tests/test_ssp.py).
"""

from __future__ import annotations

import importlib.metadata
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from ntsmc.delay import REDUCTION_TARGET
from ntsmc.fmu import FMI_VERSIONS, MODELS, cosimulate, locate
from ntsmc.laws import LAW_NAMES
from ntsmc.scenarios import mismatch_scenario, paper_scenario

T_LOOP = 2.0


def _loop_fmus(fmi: int) -> tuple[Path, Path]:
    """The controller and plant an engine runs: the integer-coded twin, as the engines ignore enumerations."""
    return locate("controller", fmi, integer_coded=True), locate("plant", fmi)


def _ntsmc_jacobi(law: str, fmi: int, sc: object, tr: object, step_sizes: object = None) -> object:
    return cosimulate(law, fmi, sc, coupling="jacobi", time_points=tr.t, step_sizes=step_sizes)


@pytest.mark.parametrize("law", LAW_NAMES)
def test_libcosim_fmi2_loop_is_ntsmc_jacobi_loop(libcosim, law: str) -> None:
    sc = paper_scenario().with_(T=T_LOOP)
    tr = libcosim.libcosim_loop(law, sc, *_loop_fmus(2))
    assert tr.x.shape == (int(round(T_LOOP / sc.Ts)) + 1, 4)
    np.testing.assert_allclose(tr.t, np.arange(tr.t.size) * sc.Ts, rtol=0, atol=1e-15)  # ns/1e9 ≈ k·Ts
    ours = _ntsmc_jacobi(law, 2, sc, tr, np.diff(tr.t))
    np.testing.assert_array_equal(tr.q, ours.q)
    np.testing.assert_array_equal(tr.qdot, ours.qdot)
    gs = cosimulate(law, 2, sc, time_points=tr.t, step_sizes=np.diff(tr.t))
    assert np.max(np.abs(tr.q - gs.q)) > 1e-7  # libcosim is not Gauss-Seidel: the comparison sees the order


def test_libcosim_mismatch_scenario_reaches_the_fmus(libcosim) -> None:
    """The start values (payload on link 2) arrive through libcosim's initial values."""
    sc = mismatch_scenario().with_(T=0.5)
    tr = libcosim.libcosim_loop("st-ntsmc", sc, *_loop_fmus(2))
    ours = _ntsmc_jacobi("st-ntsmc", 2, sc, tr, np.diff(tr.t))
    np.testing.assert_array_equal(tr.q, ours.q)
    paper = cosimulate("st-ntsmc", 2, paper_scenario().with_(T=0.5), coupling="jacobi")
    assert np.max(np.abs(paper.q - tr.q)) > 1e-4


@pytest.mark.parametrize("law", LAW_NAMES)
def test_libcosim_compensated_loop_is_ntsmc_compensated_jacobi_loop(libcosim, law: str) -> None:
    """With compensate_delay the controller FMU tells libcosim's stale reads from its own inputs: libcosim's
    loop is ntsmc's compensated Jacobi loop bit for bit."""
    sc = paper_scenario().with_(T=T_LOOP)
    tr = libcosim.libcosim_loop(law, sc, *_loop_fmus(2), compensate_delay=True)
    ours = cosimulate(law, 2, sc, coupling="jacobi", time_points=tr.t, step_sizes=np.diff(tr.t), compensate_delay=True)
    np.testing.assert_array_equal(tr.q, ours.q)
    np.testing.assert_array_equal(tr.qdot, ours.qdot)


@pytest.mark.parametrize("law", LAW_NAMES)
def test_libcosim_compensation_makes_the_delay_deviation_ten_times_smaller(libcosim, law: str) -> None:
    """The requirement measured in libcosim itself (FMI 2.0, the 10 s paper scenario), against the delay-free
    (Gauss-Seidel) loop on libcosim's own time points: max |Δq| at least 10 times smaller with compensate_delay.

    Measured: 114 (C-TSMC) to 7300 (NTSMC sat) times. NTSMC with sign switching chatters, and its loop is not
    reproducible below ~1e-5 rad (tests/test_coupling.py): for it the ratio is required over the first 2 s,
    where the delay's worst deviation (2.1e-4 rad) is reached.
    """
    sc = paper_scenario()
    paths = _loop_fmus(2)
    plain = libcosim.libcosim_loop(law, sc, *paths)
    comp = libcosim.libcosim_loop(law, sc, *paths, compensate_delay=True)
    gs = cosimulate(law, 2, sc, time_points=plain.t, step_sizes=np.diff(plain.t))
    window = gs.t <= (2.0 if law == "ntsmc-sign" else sc.T)
    delayed = np.abs(plain.q - gs.q)[window].max()
    compensated = np.abs(comp.q - gs.q)[window].max()
    assert delayed > 1e-4  # the delay is there: 1.1e-4 to 2.1e-4 rad
    assert delayed >= REDUCTION_TARGET * compensated, (delayed, compensated)


# The actuator options in the engines: tau_max (Real), anti_windup and discretisation (Integer parameters holding
# the choice's code), set through each engine's own API: libcosim's real_initial_value / integer_initial_value,
# an Ecos parameter set of floats and ints. 15 N.m binds in the reaching phase of both laws (their unlimited peaks
# on the paper scenario are larger, checked below); the implicit discretisation needs the communication step to be
# the controller's Ts, which both engines' steps are (libcosim's ns/1e9 differences to ~1e-16 s, within the FMU's
# 1e-9 relative check). The engines make the same FMI calls as ntsmc's Jacobi loop, so the trajectories are
# compared bit for bit; each option is shown to have reached the FMU by the difference it makes to ntsmc's loop
# with the option at its default (an engine that dropped it would give that loop). anti_windup's default is
# conditioned, so `none` is the case that shows an engine sets it.
#
# Implicit ST-NTSMC runs with compensate_delay: its perturbation estimate accumulates the residual between the
# measured and the predicted s, and under the one-sample delay of Jacobi coupling the measurement lags the
# prediction by a step, so without the compensation the loop is unstable once it slides (measured in ntsmc's
# own Jacobi loop: max |e| 1.9e-2 rad at 0.8 s where Gauss-Seidel has 1.3e-3, 0.26 rad and |tau| 1.3e7 N.m at
# 1 s, the plant's state non-finite at 1.09 s; with compensate_delay, max |e| over 2-10 s is 1.4e-9 rad).
TAU_MAX = 15.0  # N.m
LIMIT = {"tau_max": TAU_MAX, "anti_windup": "conditioned"}
ACTUATOR_CASES = [  # (law, gains, compensate_delay, the gains of the loop it must differ from)
    ("st-ntsmc", LIMIT, False, {}),
    ("st-ntsmc", {"tau_max": TAU_MAX, "anti_windup": "none"}, False, LIMIT),
    ("st-ntsmc", {"discretisation": "implicit"}, True, {}),
    ("ntsmc-sign", {"tau_max": TAU_MAX}, False, {}),  # NTSMC has no integral state: anti_windup is not its gain
    ("ntsmc-sign", {"discretisation": "implicit"}, False, {}),
]
ACTUATOR_IDS = [
    f"{law}-{'-'.join(f'{k}={v}' for k, v in g.items())}{'-compensated' if c else ''}"
    for law, g, c, _ in ACTUATOR_CASES
]


def _assert_option_reached_the_fmu(
    law: str, fmi: int, sc: object, tr: object, ours: object, steps: object, compensate: bool, baseline: dict
) -> None:
    """The option changed ntsmc's own Jacobi loop, so an engine that dropped it would not be equal to it."""
    other = cosimulate(
        law, fmi, sc, baseline, coupling="jacobi", time_points=tr.t, step_sizes=steps, compensate_delay=compensate
    )
    # a dropped option gives `other` itself (0); measured 6.9e-6 rad (NTSMC sign implicit) to 0.85 rad (its tau_max)
    assert np.max(np.abs(ours.q - other.q)) > 1e-7
    if "tau_max" in ours.meta["gains"]:
        assert np.max(np.abs(ours.tau)) == TAU_MAX  # the applied torque is clamped to the limit ...
        if "tau_max" not in baseline:
            assert np.max(np.abs(other.tau)) > TAU_MAX  # ... which binds


@pytest.mark.parametrize("law, gains, compensate, baseline", ACTUATOR_CASES, ids=ACTUATOR_IDS)
def test_libcosim_loop_with_actuator_options_is_ntsmc_jacobi_loop(
    libcosim, law: str, gains: dict, compensate: bool, baseline: dict
) -> None:
    sc = paper_scenario().with_(T=T_LOOP)
    paths = _loop_fmus(2)
    tr = libcosim.libcosim_loop(law, sc, *paths, compensate_delay=compensate, gains=gains)
    steps = np.diff(tr.t)
    ours = cosimulate(
        law, 2, sc, gains, coupling="jacobi", time_points=tr.t, step_sizes=steps, compensate_delay=compensate
    )
    np.testing.assert_array_equal(tr.q, ours.q)
    np.testing.assert_array_equal(tr.qdot, ours.qdot)
    _assert_option_reached_the_fmu(law, 2, sc, tr, ours, steps, compensate, baseline)


@pytest.mark.parametrize("v", FMI_VERSIONS)
@pytest.mark.parametrize("law, gains, compensate, baseline", ACTUATOR_CASES, ids=ACTUATOR_IDS)
def test_ecos_loop_with_actuator_options_is_ntsmc_jacobi_loop(
    ecos, law: str, gains: dict, compensate: bool, baseline: dict, v: int
) -> None:
    sc = paper_scenario().with_(T=T_LOOP)
    paths = _loop_fmus(v)
    tr = ecos.ecos_loop(law, sc, *paths, compensate_delay=compensate, gains=gains)
    ours = cosimulate(law, v, sc, gains, coupling="jacobi", time_points=tr.t, compensate_delay=compensate)
    np.testing.assert_array_equal(tr.q, ours.q)
    np.testing.assert_array_equal(tr.qdot, ours.qdot)
    _assert_option_reached_the_fmu(law, v, sc, tr, ours, None, compensate, baseline)


def _fmil_errors(text: str) -> list[int]:
    """Line numbers of the modelDescription.xml elements FMI Library reported an error for."""
    lines = []
    for m in re.finditer(r"\[Line:(\d+)\] Detected during parsing:\s*\n[^\n]*\[error\][^\n]*", text):
        lines.append(int(m.group(1)))
    return lines


def test_libcosim_fmil_warns_only_about_the_time_variable(libcosim, capfd) -> None:
    """libcosim's bundled FMI Library wants a start value on the independent variable `time`; FMI 2.0 forbids one.

    FMI 2.0 (section 2.2.7) gives the independent variable no start value;
    FMIL's check of the causality/variability/initial combinations flags it as
    an error but loads the FMU. The test checks that this is the only error it
    reports, and that it concerns `time` in each FMU.
    """
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.INFO)  # the line numbers are logged at info level
    try:
        capfd.readouterr()
        ex = CosimExecution.from_step_size(100_000)
        for model, path in zip(MODELS, _loop_fmus(2), strict=True):
            ex.add_local_slave(CosimLocalSlave(fmu_path=str(path), instance_name=model))
        out = capfd.readouterr()
    finally:
        log_output_level(CosimLogLevel.WARNING)
    text = out.out + out.err
    assert text.count("[error]") == len(_fmil_errors(text)) > 0, text[-3000:]
    assert "Start attribute is required" in text
    md_lines = {
        m: zipfile.ZipFile(p).read("modelDescription.xml").decode().splitlines()
        for m, p in zip(MODELS, _loop_fmus(2), strict=True)
    }
    for line in _fmil_errors(text):
        # the element FMIL flags is the <Real> of a ScalarVariable named "time", in one of the two FMUs
        assert any(
            line >= 2 and 'name="time"' in ls[line - 2] and 'causality="independent"' in ls[line - 2]
            for ls in md_lines.values()
        ), line


def test_libcosim_ignores_the_enumerations_the_twin_declares_as_integers(libcosim) -> None:
    """libcosim 0.0.6 lists no Enumeration variable ("FMI 2.0 Enumeration variable type not supported"), so of the
    enumeration FMU a user cannot set the law: the reason for the twin, where it lists them as integers."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimSlave import CosimLocalSlave

    ex = CosimExecution.from_step_size(100_000)
    listed = {}
    for name, path in (("enumeration", locate("controller", 2)), ("twin", locate("controller", 2, integer_coded=True))):
        i = ex.add_local_slave(CosimLocalSlave(fmu_path=str(path), instance_name=name))
        listed[name] = {v.name.decode(): v.type for v in ex.slave_variables(i)}
    coded = ("law", "anti_windup", "discretisation")
    assert not set(coded) & set(listed["enumeration"])
    assert all(listed["twin"][k] == CosimVariableType.INTEGER.value for k in coded), listed["twin"]
    assert set(listed["twin"]) == set(listed["enumeration"]) | set(coded)


@pytest.mark.parametrize("v", FMI_VERSIONS)
def test_ecos_ignores_the_enumerations_the_twin_declares_as_integers(ecos, v: int) -> None:
    """Ecos skips an Enumeration variable ("of unsupported type, skipping"), so a parameter set naming the law of
    the enumeration FMU is refused; the twin's integer law it sets, and reads back."""
    from ecospy import EcosSimulation, EcosSimulationStructure

    got = {}
    for coded in (False, True):
        ss = EcosSimulationStructure()
        ss.add_model("controller", str(locate("controller", v, integer_coded=coded)))
        ss.add_parameter_set("law", {"controller::law": 4})
        sim = EcosSimulation(structure=ss, step_size=1e-4)
        try:
            sim.init(parameter_set="law")
            got[coded] = sim.get_integer("controller::law")
        except Exception as exc:  # noqa: BLE001 - ecospy raises a bare Exception
            got[coded] = str(exc)
        finally:
            sim.terminate()
            sim.free()
    assert "No int property controller::law found" in str(got[False])
    assert got[True] == 4


_LIBCOSIM_FMI3 = """
import sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimSlave import CosimLocalSlave
ex = CosimExecution.from_step_size(100_000)
for name, path in (("controller", sys.argv[1]), ("plant", sys.argv[2])):
    ex.add_local_slave(CosimLocalSlave(fmu_path=path, instance_name=name))
print("steps", ex.step(10), flush=True)
"""


def test_libcosim_0_0_6_cannot_load_fmi3_fmus(libcosim) -> None:
    """libcosimpy 0.0.6 crashes (SIGSEGV) loading an FMI 3.0 FMU; libcosim supports FMI 1.0 and 2.0 only.

    Checked in a subprocess: the crash is asserted for 0.0.6, so that a
    release that loads FMI 3.0 fails this test and the FMI 3 loop is added.
    The FMI 3 FMUs are run in Ecos instead.
    """
    import libcosimpy

    version = getattr(libcosimpy, "__version__", None) or importlib.metadata.version("libcosimpy")
    proc = subprocess.run(
        [sys.executable, "-c", _LIBCOSIM_FMI3, str(locate("controller", 3)), str(locate("plant", 3))],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert version == "0.0.6", f"libcosimpy {version}: check whether it loads FMI 3.0 and add the FMI 3 loop"
    assert proc.returncode != 0 and "steps" not in proc.stdout, (proc.returncode, proc.stdout[-500:])


@pytest.mark.parametrize("v", FMI_VERSIONS)
@pytest.mark.parametrize("law", LAW_NAMES)
def test_ecos_loop_is_ntsmc_jacobi_loop(ecos, law: str, v: int) -> None:
    sc = paper_scenario().with_(T=T_LOOP)
    tr = ecos.ecos_loop(law, sc, *_loop_fmus(v))
    assert tr.x.shape == (int(round(T_LOOP / sc.Ts)) + 1, 4)
    np.testing.assert_allclose(tr.t, np.arange(tr.t.size) * sc.Ts, rtol=0, atol=1e-12)  # accumulated t + Ts
    ours = _ntsmc_jacobi(law, v, sc, tr)
    np.testing.assert_array_equal(tr.q, ours.q)
    np.testing.assert_array_equal(tr.qdot, ours.qdot)
    gs = cosimulate(law, v, sc, time_points=tr.t)
    assert np.max(np.abs(tr.q - gs.q)) > 1e-7  # Ecos is not Gauss-Seidel


@pytest.mark.parametrize("v", FMI_VERSIONS)
@pytest.mark.parametrize("law", LAW_NAMES)
def test_ecos_compensated_loop_is_ntsmc_compensated_jacobi_loop(ecos, law: str, v: int) -> None:
    """Ecos (FMI 2.0 and 3.0) with compensate_delay: the same loop as ntsmc's, bit for bit, so the ratios of
    the libcosim test and of tests/test_coupling.py hold in Ecos too."""
    sc = paper_scenario().with_(T=T_LOOP)
    tr = ecos.ecos_loop(law, sc, *_loop_fmus(v), compensate_delay=True)
    ours = cosimulate(law, v, sc, coupling="jacobi", time_points=tr.t, compensate_delay=True)
    np.testing.assert_array_equal(tr.q, ours.q)
    np.testing.assert_array_equal(tr.qdot, ours.qdot)
    plain = _ntsmc_jacobi(law, v, sc, tr)
    gs = cosimulate(law, v, sc, time_points=tr.t)
    assert np.max(np.abs(tr.q - gs.q)) < np.max(np.abs(plain.q - gs.q)) / REDUCTION_TARGET


def _fmutool_check(path: Path) -> subprocess.CompletedProcess[str]:
    exe = Path(sys.executable).with_name("fmutool")
    return subprocess.run([str(exe), "-input", str(path), "-check"], capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("v", FMI_VERSIONS)
@pytest.mark.parametrize("model", MODELS)
def test_fmutool_check_passes(model: str, v: int) -> None:
    proc = _fmutool_check(locate(model, v))
    text = proc.stdout + proc.stderr
    assert proc.returncode == 0, text[-3000:]
    assert f"This FMU seems to be compliant with FMI-{v}.0." in text
    assert f"No semantic error against the FMI-{v} standard." in text
    assert "ERROR" not in text


def test_fmutool_check_fails_on_a_broken_model_description(tmp_path: Path) -> None:
    """The checker does reject: the controller with one valueReference removed."""
    src = locate("controller", 2)
    bad = tmp_path / "broken.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(bad, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "modelDescription.xml":
                data = data.replace(b' valueReference="1"', b"", 1)
            zout.writestr(item, data)
    proc = _fmutool_check(bad)
    assert proc.returncode != 0
    assert "missing required attribute 'valueReference'" in proc.stdout + proc.stderr
