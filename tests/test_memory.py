"""Memory safety of the FMU sources.

Five checks, the first three for the controller and the plant, FMI 2.0 and FMI 3.0:

1. fmu_src/tests/fmi_cycle.c, compiled with the FMU's sources by gcc with
   AddressSanitizer + UndefinedBehaviorSanitizer (-O1 -g,
   -fno-sanitize-recover=all: the first report aborts), runs CYCLES
   instantiate / set up / step / get / set / FMU state / reset / free cycles
   with LeakSanitizer on: zero reports, every status as prescribed.
2. The same program built plainly (-O1 -g) under valgrind memcheck
   (--leak-check=full --error-exitcode=1, every leak kind an error): no
   invalid access, no uninitialised value used, all heap blocks freed.
3. The stateful tests (tests/test_fmi_stateful.py) run again, in a child
   process (the first examples of their derandomized search: the profile
   `sanitized` of tests/conftest.py), on FMUs whose binaries are the sanitizer builds of the same sources
   (libasan preloaded into Python; leak detection off there because the
   interpreter itself keeps memory until exit, leaks are covered by 1 and 2).

4. The FMI 3.0 array controller's sanitizer build at n = 8 (its buffers full) with the external nominal
   model and the stale-measurement compensation: the estimate through its residual history to its Python
   twin's bit, and every law, stale and fresh steps, the implicit scheme and a binding limit, no report.
   The core library's sanitizer build runs every native loop at n = 8 likewise.

5. fmu_src/tests/alloc_probe.c, built with the FMUs, counts the allocations of
   each FMU binary in 1000 set / get / doStep cycles: none, in the plain step
   and in every path the controller's actuator and delay options open
   (compensate_delay with stale inputs, the implicit discretisation of
   ST-NTSMC and NTSMC sign, a binding tau_max with and without the conditioned
   integrator), FMI 2.0 and 3.0, two joints and the n-joint controllers.

Nothing is skipped: a missing compiler, sanitizer runtime or valgrind is a
failure that says what to install.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import pytest

from ntsmc.binary import PLATFORM_DIR
from ntsmc.build import ensure_built, fmi_include_dir
from ntsmc.fmu import locate, locate_controller

REPO = Path(__file__).resolve().parents[1]
SRC = REPO / "fmu_src"
DRIVER = SRC / "tests" / "fmi_cycle.c"
CYCLES = 10_000  # instantiate/step/free cycles the requirement asks for
MODELS = {"controller": "Controller", "plant": "Plant"}
CASES = [(m, v) for m in MODELS for v in (2, 3)]

WARNINGS = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror"]
SANITIZE = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer"]
DEBUG = ["-O1", "-g"]
ASAN_OPTIONS = "detect_leaks=1:halt_on_error=1:abort_on_error=0:strict_string_checks=1:detect_stack_use_after_return=1"
UBSAN_OPTIONS = "print_stacktrace=1:halt_on_error=1"
TAIL = 4000  # characters of a failing tool's output shown in the assertion


def _require(tool: str, package: str) -> str:
    path = shutil.which(tool)
    if path is None:
        pytest.fail(
            f"{tool} is required for the memory tests and was not found on PATH: "
            f"install it (Debian: apt-get install {package})"
        )
    return path


def _headers() -> Path:
    d = fmi_include_dir()  # the vendored standard headers, fmu_src/include/
    if not (d / "fmi2Functions.h").is_file():
        pytest.fail(f"the FMI headers are missing from {d}: restore fmu_src/include/ from the repository")
    return d


def _sources(model: str, fmi: int) -> tuple[list[str], list[str]]:
    """(the FMU's C sources, its include flags), as fmu_src/fmus.cmake compiles them."""
    folder = SRC / MODELS[model]
    sources = [
        SRC / "fmi" / f"fmi{fmi}Functions.c",
        SRC / "fmi" / "cosimulation.c",
        folder / "model.c",
        SRC / "core" / "ntsmc_core.c",
        SRC / "core" / "ntsmc_actuator.c",
    ]
    includes = [f"-I{p}" for p in (folder, SRC / "fmi", SRC / "core", _headers())]
    return [str(s) for s in sources], includes + [f"-DFMI_VERSION={fmi}"]


def _run(
    cmd: list[str], what: str, env: dict[str, str] | None = None, timeout: float = 600
) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, timeout=timeout)
    assert proc.returncode == 0, (
        f"{what} exited with {proc.returncode}\n$ {' '.join(cmd)}\n"
        f"--- stdout\n{proc.stdout[-TAIL:]}\n--- stderr\n{proc.stderr[-TAIL:]}"
    )
    return proc


def _compile_driver(out: Path, model: str, fmi: int, flags: list[str]) -> Path:
    gcc = _require("gcc", "gcc")
    sources, includes = _sources(model, fmi)
    _run([gcc, *WARNINGS, *flags, *includes, str(DRIVER), *sources, "-o", str(out), "-lm"], f"compiling {out.name}")
    return out


@pytest.fixture(scope="module")
def work(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("memory")


def _check_summary(proc: subprocess.CompletedProcess[str], model: str, fmi: int) -> None:
    assert f"ntsmc_{model} FMI {fmi}: {CYCLES} cycles, 0 failures" in proc.stdout, proc.stdout + proc.stderr[-TAIL:]


@pytest.mark.parametrize("model, fmi", CASES)
def test_cycle_loop_under_asan_and_ubsan(work: Path, model: str, fmi: int) -> None:
    exe = _compile_driver(work / f"cycle_{model}{fmi}_asan", model, fmi, DEBUG + SANITIZE)
    env = dict(os.environ, ASAN_OPTIONS=ASAN_OPTIONS, UBSAN_OPTIONS=UBSAN_OPTIONS)
    proc = _run([str(exe), str(CYCLES)], f"{exe.name} (ASan + UBSan)", env=env)
    for marker in ("ERROR: AddressSanitizer", "ERROR: LeakSanitizer", "runtime error:"):
        assert marker not in proc.stderr, proc.stderr[-TAIL:]
    _check_summary(proc, model, fmi)


@pytest.mark.parametrize("model, fmi", CASES)
def test_cycle_loop_under_valgrind(work: Path, model: str, fmi: int) -> None:
    valgrind = _require("valgrind", "valgrind")
    exe = _compile_driver(work / f"cycle_{model}{fmi}", model, fmi, DEBUG)
    proc = _run(
        [
            valgrind,
            "--leak-check=full",
            "--error-exitcode=1",
            "--errors-for-leak-kinds=all",
            "--show-leak-kinds=all",
            # no --track-origins: it finds nothing more (memcheck reports every use of an uninitialised value
            # without it) and takes a third of the run; rerun with it to see where such a value came from
            str(exe),
            str(CYCLES),
        ],
        f"valgrind {exe.name}",
    )
    assert "ERROR SUMMARY: 0 errors" in proc.stderr, proc.stderr[-TAIL:]
    assert "All heap blocks were freed -- no leaks are possible" in proc.stderr, proc.stderr[-TAIL:]
    _check_summary(proc, model, fmi)


def _asan_runtime() -> str:
    gcc = _require("gcc", "gcc")
    lib = subprocess.run([gcc, "-print-file-name=libasan.so"], stdout=subprocess.PIPE, text=True).stdout.strip()
    if not lib or not Path(lib).is_file():
        pytest.fail(
            f"gcc's AddressSanitizer runtime libasan.so was not found ({lib!r}): "
            "install it (Debian: apt-get install libasan8, which comes with gcc 12)"
        )
    return str(Path(lib).resolve())


def _sanitized_fmu(name: str, model: str, fmi: int, dest: Path, defines: Sequence[str] = ()) -> Path:
    """A copy of the built FMU `name` whose host binary is the ASan + UBSan build of the same sources (with the
    variant's `defines`, as fmu_src/fmus.cmake compiles it)."""
    gcc = _require("gcc", "gcc")
    dest.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(ensure_built().fmu_dir / f"{name}.fmu") as zin:
        host = "linux64" if fmi == 2 else "x86_64-linux"  # the cross-built binaries are not instrumented
        binaries = [n for n in zin.namelist() if n.startswith(f"binaries/{host}/") and n.endswith(".so")]
        assert len(binaries) == 1, f"{name}.fmu: expected one Linux binary, found {binaries}"
        so = dest / f"{name}.so"
        sources, includes = _sources(model, fmi)
        if defines:  # a variant: its token and identifier from its description, as fmus.cmake passes them
            xml = zin.read("modelDescription.xml").decode()
            token = re.search(r'(?:guid|instantiationToken)="([^"]*)"', xml)
            assert token, f"{name}.fmu: no instantiation token in its description"
            defines = [*defines, f'NTSMC_VARIANT_TOKEN="{token[1]}"', f'NTSMC_VARIANT_NAME="{name}"']
        _run(
            [gcc, *WARNINGS, *DEBUG, *SANITIZE, "-shared", "-fPIC", *includes, *(f"-D{d}" for d in defines)]
            + [*sources, "-o", str(so), "-lm"],
            f"compiling the sanitized {name}",
        )
        assert b"__asan_init" in so.read_bytes() and b"__ubsan_handle" in so.read_bytes(), f"{so} is not instrumented"
        with zipfile.ZipFile(dest / f"{name}.fmu", "w", zipfile.ZIP_DEFLATED) as zout:
            for item in zin.infolist():
                data = so.read_bytes() if item.filename == binaries[0] else zin.read(item.filename)
                zout.writestr(item, data)
    return dest / f"{name}.fmu"


def _sanitized_fmus(dest: Path) -> Path:
    """Copies of the four built FMUs whose binaries are ASan + UBSan builds of the same sources."""
    for model, fmi in CASES:
        _sanitized_fmu(f"ntsmc_{model}_fmi{fmi}", model, fmi, dest)
    return dest


def _sanitized_python(logs: Path, **extra: str) -> dict[str, str]:
    """The environment of a Python child that loads sanitizer builds: libasan preloaded, leak detection off (the
    interpreter keeps memory until exit), and the reports written under `logs` (pytest captures fd 2 in the
    child, and a report ends the process)."""
    logs.mkdir(exist_ok=True)
    return dict(
        os.environ,
        LD_PRELOAD=_asan_runtime(),
        ASAN_OPTIONS=f"detect_leaks=0:halt_on_error=1:log_path={logs}/asan",
        UBSAN_OPTIONS=f"{UBSAN_OPTIONS}:log_path={logs}/ubsan",
        **extra,
    )


def _sanitized_child(logs: Path, script: str, *args: str, **extra: str) -> tuple[subprocess.CompletedProcess, str]:
    """`script` run by a Python child under the sanitizers' environment (_sanitized_python, reports under `logs`):
    the finished process and every sanitizer report it left, joined."""
    proc = subprocess.run(
        [sys.executable, "-c", script, *args],
        capture_output=True,
        text=True,
        env=_sanitized_python(logs, **extra),
        timeout=600,
    )
    return proc, "".join(p.read_text(errors="replace") for p in sorted(logs.iterdir()))


def test_stateful_machines_on_sanitized_binaries(work: Path) -> None:
    fmus = _sanitized_fmus(work / "sanitized_fmus")
    logs = work / "sanitizer_logs"
    env = _sanitized_python(logs, NTSMC_STATEFUL_FMU_DIR=str(fmus), HYPOTHESIS_PROFILE="sanitized")  # conftest.py
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            str(REPO / "tests" / "test_fmi_stateful.py"),
            "-q",
            "-p",
            "no:cacheprovider",
            "-x",
            "-n",
            "0",  # one process: this test already runs on a worker of the suite
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        timeout=600,
    )
    reports = "".join(p.read_text(errors="replace") for p in sorted(logs.iterdir()))
    assert not reports, f"sanitizer reports from the stateful tests:\n{reports[-TAIL:]}"
    assert proc.returncode == 0, (
        f"the stateful tests on sanitized FMUs failed:\n{proc.stdout[-TAIL:]}{proc.stderr[-TAIL:]}"
    )
    assert re.search(r"\b4 passed\b", proc.stdout), proc.stdout[-TAIL:]


# What the child runs on each sanitized FMU: a get and a set of every type at the first value reference past the
# declared ones, where the FMU's access table (one entry per value reference) ends: refused, nothing read past it
_EDGE_UNDER_ASAN = """
import sys
sys.path.insert(0, sys.argv[1])
from fmi_driver import ERROR, Instance, unzip
from test_fmi_every_fmu import first_unknown
for k, path in enumerate(sys.argv[3:]):
    fmu = unzip(path, f"{sys.argv[2]}/{k}")
    past = first_unknown(fmu)
    with Instance(fmu, name="edge") as f:
        assert f.enter_init() == 0
        for t in ("Float64", "Int32", "Boolean"):
            assert f.get_vr(t, [past])[0] == ERROR and f.set_vr(t, [past], [0]) == ERROR, (path, t)
print("edges done")
"""


def test_the_first_reference_past_the_table_is_refused_under_asan_and_ubsan(work: Path) -> None:
    """The four FMUs' sanitizer builds: the first value reference past the declared variables, in a get and a set
    of each type, is refused without a read past the access table (an off-by-one in its bound is out of bounds
    exactly there)."""
    fmus = _sanitized_fmus(work / "sanitized_edge")
    logs = work / "edge_sanitizer_logs"
    paths = [str(fmus / f"ntsmc_{model}_fmi{fmi}.fmu") for model, fmi in CASES]
    proc, reports = _sanitized_child(logs, _EDGE_UNDER_ASAN, str(REPO / "tests"), str(work / "edge_unzipped"), *paths)
    assert not reports, f"sanitizer reports at the table's edge:\n{reports[-TAIL:]}"
    assert proc.returncode == 0 and "edges done" in proc.stdout, proc.stdout[-TAIL:] + proc.stderr[-TAIL:]


# ---- the native library under the sanitizers, at the largest joint count ------------------------------------

# What the child runs on the sanitized library: every native loop at its largest joint count and at one, each law,
# the actuator options at 8 joints (the buffers are NTSMC_NMAX long: only n = 8 fills them, so an index one past
# n is out of bounds there and nowhere else)
_NATIVE_UNDER_ASAN = """
from ntsmc.laws import LAW_NAMES
from ntsmc.scenarios import model_scenario, run
for model in ("servo", "chain1", "chain8", "arm"):
    sc = model_scenario(model).with_(T=0.02)
    for law in LAW_NAMES:
        assert run(sc, law, engine="native").meta["engine"] == "native"
    for options in ({"discretisation": "implicit"}, {"tau_max": 5.0, "anti_windup": "conditioned"}):
        run(sc, "st-ntsmc", options, engine="native")
    run(sc, "ntsmc-sign", {"discretisation": "implicit", "tau_max": 5.0}, engine="native")
print("native loops done")
"""


def test_the_native_loops_at_eight_joints_under_asan_and_ubsan(work: Path) -> None:
    """The ctypes library (the C core, the plants, the plant loop: ntsmc_core's sources) built with ASan + UBSan
    and loaded by Python through NTSMC_CORE_LIB: every native closed loop at n = 1 and n = 8 (the chain), the
    servo and the arm, each law and the actuator options, with no sanitizer report."""
    gcc = _require("gcc", "gcc")
    core = SRC / "core"
    sources = [core / f for f in ("ntsmc_core.c", "ntsmc_actuator.c", "ntsmc_plants.c", "ntsmc_plant_loop.c")]
    so = work / "libntsmc_core_asan.so"
    _run(
        [gcc, *WARNINGS, *DEBUG, *SANITIZE, "-shared", "-fPIC", "-DNTSMC_SHARED_BUILD", f"-I{core}"]
        + [str(p) for p in (*sources, core / "ntsmc_layout.c")]
        + ["-o", str(so), "-lm"],
        "compiling the sanitized core library",
    )
    logs = work / "native_sanitizer_logs"
    proc, reports = _sanitized_child(logs, _NATIVE_UNDER_ASAN, NTSMC_CORE_LIB=str(so))
    assert not reports, f"sanitizer reports from the native loops:\n{reports[-TAIL:]}"
    assert proc.returncode == 0 and "native loops done" in proc.stdout, proc.stdout[-TAIL:] + proc.stderr[-TAIL:]


# What the child runs on the sanitized FMI 3.0 array controller at n = 8, where its buffers (NTSMC_NMAX long, 2n
# for (q, q̇)) are full: the stale-measurement estimate under an external model through its residual history, to
# the bit of its Python twin (tests/test_linalg.py), and every law with the implicit scheme and a binding limit
_ARRAY_UNDER_ASAN = """
import sys
sys.path.insert(0, sys.argv[2])
from fmi_driver import OK, unzip
from test_linalg import Controller, stale_history_twin
from ntsmc.fmu import LAW_INDEX
fmu = unzip(sys.argv[1], sys.argv[3])
stale_history_twin(fmu, 8, True)
for law in LAW_INDEX:
    implicit = law in ("st-ntsmc", "ntsmc-sign")
    with Controller(fmu, 8, True, compensate=True, law=law, implicit=implicit, tau_max=3.0) as c:
        c.set("M0", [float(i == j) * (2.0 + i) for i in range(8) for j in range(8)])
        c.set("h0", [0.5 - 0.1 * i for i in range(8)])
        Ts = c.f.real(["Ts"])[0]  # the implicit scheme steps with h = Ts
        for k in range(40):
            if k % 2 == 0:  # every other doStep on a stale measurement: predicted, then a residual
                c.set("q", [0.3 - 0.05 * i - 1e-3 * k for i in range(8)])
                c.set("qdot", [-0.2 + 0.04 * i for i in range(8)])
            status, tau = c.get("tau")
            assert status == OK and max(abs(t) for t in tau) <= 3.0, (law, k, c.f.text())
            assert c.f.do_step(k * Ts, Ts) == OK, c.f.text()
print("array controller done")
"""


def _sanitized_array_controller(work: Path) -> Path:
    """The FMI 3.0 array controller's ASan + UBSan build, compiled once per module's work directory."""
    dest = work / "sanitized_array"
    fmu = dest / "ntsmc_controller_n_fmi3.fmu"
    if not fmu.is_file():
        _sanitized_fmu("ntsmc_controller_n_fmi3", "controller", 3, dest, ["NTSMC_FMI3_ARRAYS"])
    return fmu


def test_the_array_controller_at_eight_joints_under_asan_and_ubsan(work: Path) -> None:
    """The FMI 3.0 array controller built with ASan + UBSan, at n = 8 with the external nominal model and the
    stale-measurement compensation: its estimate is its twin's to the bit through the residual history, and every
    law runs stale and fresh steps under a binding limit, with no sanitizer report (an index one past 2n, or a
    copy of one column too many of M0, is out of bounds only at n = 8)."""
    fmu = _sanitized_array_controller(work)
    logs = work / "array_sanitizer_logs"
    args = [str(fmu), str(REPO / "tests"), str(work / "array_unzipped")]
    proc, reports = _sanitized_child(logs, _ARRAY_UNDER_ASAN, *args)
    assert not reports, f"sanitizer reports from the array controller:\n{reports[-TAIL:]}"
    assert proc.returncode == 0 and "array controller done" in proc.stdout, proc.stdout[-TAIL:] + proc.stderr[-TAIL:]


# What the child runs on the sanitized array controller at n = 8 with the implicit scheme and the delay compensation
# (tests/test_fmu_state_adversarial.py's LIVE options): a state taken after 12 steps, restored by SetFMUState and
# by DeserializeFMUState + SetFMUState, and the run from it, fresh and stale measurements alternating (the residual
# history in use), compared with the run that continued without a restore
_ROUND_TRIP_UNDER_ASAN = """
import sys
sys.path.insert(0, sys.argv[2])
from fmi_driver import OK, unzip
from test_fmu_state_adversarial import H, LAYOUTS, stepped_rig
rig = stepped_rig(unzip(sys.argv[1], sys.argv[3]), LAYOUTS["fmi3-array-n8"])
k0 = rig.k

def carry_on():
    outs = []
    for k in range(k0, k0 + 10):
        if k % 2 == 0:  # every other step on a stale measurement: predicted from the residuals
            assert rig.measurement(k) == OK, rig.inst.text()
        status, out = rig.outputs()
        assert status == OK, rig.inst.text()
        outs.append(out)
        assert rig.inst.do_step(k * H, H) == OK, rig.inst.text()
    return outs

status, state = rig.inst.get_state()
assert status == OK, rig.inst.text()
status, data = rig.inst.serialize(state)
assert status == OK, rig.inst.text()
unrestored = carry_on()
assert rig.inst.set_state(state) == OK, rig.inst.text()
assert carry_on() == unrestored, "SetFMUState"
status, copy = rig.inst.deserialize(data)
assert status == OK and rig.inst.set_state(copy) == OK, rig.inst.text()
assert carry_on() == unrestored, "DeserializeFMUState"
assert rig.inst.free_state(state) == OK and rig.inst.free_state(copy) == OK
rig.free()
print("round trip done", len(unrestored[0]))
"""


def test_the_array_controllers_restored_state_continues_bit_for_bit_under_asan_and_ubsan(work: Path) -> None:
    """The sanitized FMI 3.0 array controller at n = 8 (its residual history 2n = 16 doubles, the buffers full),
    implicit scheme and delay compensation on: a state taken after 12 steps and restored, directly and through its
    serialization, continues over fresh and stale steps to the bit of the run that was never restored (every
    output of every joint), with no sanitizer report from the restore's checks of the state."""
    fmu = _sanitized_array_controller(work)
    logs = work / "round_trip_sanitizer_logs"
    args = [str(fmu), str(REPO / "tests"), str(work / "round_trip_unzipped")]
    proc, reports = _sanitized_child(logs, _ROUND_TRIP_UNDER_ASAN, *args)
    assert not reports, f"sanitizer reports from the state round trip:\n{reports[-TAIL:]}"
    assert proc.returncode == 0 and "round trip done 40" in proc.stdout, proc.stdout[-TAIL:] + proc.stderr[-TAIL:]


# ---- no allocation in the step loop ---------------------------------------------------------------------------
#
# fmu_src/tests/alloc_probe.c counts every malloc/calloc/realloc/free the FMU binary makes (its own
# definitions of them, exported, interpose glibc's) during 1000 set/get/doStep cycles, each with one refused
# doStep. The actuator and delay options take other paths through get and doStep (the implicit
# discretisation, the saturation and its conditioned integrator, the stale-measurement prediction): each is
# run, and shown to have taken effect, by comparing the probe's outputs with those of a run without it.

PROBE_IO = {  # model -> (inputs set each cycle, the four outputs read)
    "controller": (("q[1]", "q[2]", "qdot[1]", "qdot[2]"), ("tau[1]", "tau[2]", "s[1]", "z[2]")),
    "plant": (("tau[1]", "tau[2]"), ("q[1]", "q[2]", "qdot[1]", "qdot[2]")),
}
_KIND = {"Real": "r", "Float64": "r", "Integer": "i", "Int32": "i", "Enumeration": "e", "Boolean": "b"}
ST_NTSMC, NTSMC_SIGN = 0, 1  # the controller's `law`
EXPLICIT, IMPLICIT = 0, 1  # its `discretisation`
NO_ANTI_WINDUP, CONDITIONED = 0, 1  # its `anti_windup`
TAU_MAX = 4.0  # N.m: below the unlimited |tau| of both joints at the probe's inputs (8.9 and 4.3 N.m)


@dataclass(frozen=True)
class ProbeRun:
    """One probe run: setup and cycle allocation counts, and max |y_j| and sum of y_j over the cycles."""

    setup_calls: int
    calls: int
    failed: int
    ymax: tuple[float, ...]
    ysum: tuple[float, ...]


def _probe(
    fmu: Path,
    model: str,
    fmi: int,
    tmp: Path,
    parameters: Mapping[str, float | int | bool | Sequence[float]] | None = None,
    outputs: tuple[str, ...] | None = None,
    values: Sequence[float] | None = None,
    every: int = 1,
    inputs: tuple[str, ...] | None = None,
    outvalues: int | None = None,
) -> ProbeRun:
    """Run ntsmc_alloc_probe on the host binary of `fmu` with `parameters` set before initialization (by FMI
    name; a structural parameter in configuration mode, a sequence as the elements of an FMI 3.0 array),
    reading `outputs` (outvalues values: FMI 3.0 arrays), `inputs` (both by default PROBE_IO's) set to `values`
    every `every`-th cycle."""
    from fmpy import read_model_description

    md = read_model_description(str(fmu))
    var = {x.name: x for x in md.modelVariables}
    exe = ensure_built().tests_dir / "ntsmc_alloc_probe"  # fmu_src/tests/alloc_probe.c, built by CMake
    assert exe.is_file(), f"{exe} is missing: the build makes it on Linux hosts"
    binary = tmp / f"{md.coSimulation.modelIdentifier}_fmi{fmi}.so"
    if not binary.is_file():
        with zipfile.ZipFile(fmu) as z:
            binary.write_bytes(z.read(f"binaries/{PLATFORM_DIR[fmi]}/{md.coSimulation.modelIdentifier}.so"))
    default_inputs, default_outputs = PROBE_IO[model]
    options = []
    for name, value in (parameters or {}).items():
        kind = "c" if var[name].causality == "structuralParameter" else _KIND[var[name].type]
        if kind == "r":  # strtod reads "inf"
            text = ",".join(repr(float(x)) for x in (value if isinstance(value, Sequence) else [value]))
        else:
            text = str(int(value))  # a Boolean is 0 or 1
        options.append(f"{kind}:{var[name].valueReference}={text}")
    if values is not None:
        options.append("values=" + ",".join(repr(float(x)) for x in values))
    if outvalues is not None:
        options.append(f"outvalues={outvalues}")
    options.append(f"every={every}")
    inputs = inputs or default_inputs
    cmd = [
        str(exe),
        str(fmi),
        str(binary),
        md.guid if fmi == 2 else md.instantiationToken,
        ",".join(str(var[n].valueReference) for n in inputs),
        ",".join(str(var[n].valueReference) for n in outputs or default_outputs),
        *options,
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"$ {' '.join(cmd)}\nexit {proc.returncode}\n{proc.stderr[-TAIL:]}"
    fields = proc.stdout.split()
    assert len(fields) == 11, proc.stdout
    y = [float(f) for f in fields[3:]]
    return ProbeRun(int(fields[0]), int(fields[1]), int(fields[2]), tuple(y[0::2]), tuple(y[1::2]))


def _assert_allocation_free(run: ProbeRun, what: str) -> None:
    assert run.failed == 0, f"{what}: an FMI call of the cycle did not return the status it should"
    assert run.setup_calls > 0, f"{what}: the probe saw no allocation at all (instantiation allocates)"
    assert run.calls == 0, f"{what}: {run.calls} allocations in 1000 set/get/doStep cycles"


@pytest.fixture(scope="module")
def probe_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("alloc_probe")


@pytest.mark.parametrize("model, fmi", CASES)
def test_no_memory_is_allocated_in_the_set_get_dostep_cycle(probe_dir: Path, model: str, fmi: int) -> None:
    _assert_allocation_free(_probe(locate(model, fmi), model, fmi, probe_dir), f"{model} FMI {fmi}")


@pytest.mark.parametrize("fmi", (2, 3))
def test_no_memory_is_allocated_by_the_stale_measurement_prediction(probe_dir: Path, fmi: int) -> None:
    """compensate_delay with q, q̇ set every other cycle: every second doStep predicts them (RK4 of the
    nominal arm), and the get after it uses the prediction, which changes tau from the uncompensated run."""
    fmu = locate("controller", fmi)
    on = _probe(fmu, "controller", fmi, probe_dir, {"compensate_delay": True}, every=2)
    _assert_allocation_free(on, f"compensate_delay, FMI {fmi}")
    off = _probe(fmu, "controller", fmi, probe_dir, every=2)
    assert on.ysum[0] != off.ysum[0]  # the stale steps used the prediction
    fresh = _probe(fmu, "controller", fmi, probe_dir, {"compensate_delay": True}, every=1)
    _assert_allocation_free(fresh, f"compensate_delay with fresh inputs, FMI {fmi}")
    assert fresh == _probe(fmu, "controller", fmi, probe_dir)  # inputs set before every get: nothing to predict


@pytest.mark.parametrize("fmi", (2, 3))
@pytest.mark.parametrize("law", (ST_NTSMC, NTSMC_SIGN), ids=("st-ntsmc", "ntsmc-sign"))
def test_no_memory_is_allocated_by_the_implicit_discretisation(probe_dir: Path, law: int, fmi: int) -> None:
    """discretisation implicit: ST-NTSMC's implicit super-twisting step (in doStep) and NTSMC's projected sign
    (in get). The projection differs from sign(s) only for |s| < eta Ts (1.5e-3 at the defaults), so the
    NTSMC run holds the reference still (amplitudes 0) and measures e = 0, q̇ = ±1e-5 rad/s."""
    fmu = locate("controller", fmi)
    near = {"amplitude[1]": 0.0, "amplitude[2]": 0.0} if law == NTSMC_SIGN else {}
    values = (1.0, 1.0, 1e-5, -1e-5) if law == NTSMC_SIGN else None
    runs = {
        disc: _probe(fmu, "controller", fmi, probe_dir, {"law": law, "discretisation": disc, **near}, values=values)
        for disc in (EXPLICIT, IMPLICIT)
    }
    _assert_allocation_free(runs[IMPLICIT], f"law {law} implicit, FMI {fmi}")
    assert runs[IMPLICIT].ysum[0] != runs[EXPLICIT].ysum[0]  # the implicit form was evaluated


@pytest.mark.parametrize("fmi", (2, 3))
def test_no_memory_is_allocated_by_a_binding_torque_limit_with_conditioned_anti_windup(
    probe_dir: Path, fmi: int
) -> None:
    """tau_max = 4 N.m binds on both joints; the conditioned integrator (doStep) then holds z at 0 where the
    unconditioned one winds up: at the inputs q = (0.8, 1.2) rad, q̇ = 0 each step of z would deepen the
    saturation."""
    fmu = locate("controller", fmi)
    outputs = ("tau[1]", "tau[2]", "z[1]", "z[2]")
    limit = {"tau_max[1]": TAU_MAX, "tau_max[2]": TAU_MAX}
    runs = {
        aw: _probe(fmu, "controller", fmi, probe_dir, {**limit, "anti_windup": aw}, outputs, (0.8, 1.2, 0.0, 0.0))
        for aw in (CONDITIONED, NO_ANTI_WINDUP)
    }
    _assert_allocation_free(runs[CONDITIONED], f"tau_max with conditioned anti-windup, FMI {fmi}")
    _assert_allocation_free(runs[NO_ANTI_WINDUP], f"tau_max without anti-windup, FMI {fmi}")
    unlimited = _probe(fmu, "controller", fmi, probe_dir, outputs=outputs, values=(0.8, 1.2, 0.0, 0.0))
    assert min(unlimited.ymax[:2]) > TAU_MAX  # the limit binds ...
    assert runs[CONDITIONED].ymax[:2] == (TAU_MAX, TAU_MAX)  # ... and is applied
    assert runs[CONDITIONED].ymax[2:] == (0.0, 0.0) and min(runs[NO_ANTI_WINDUP].ymax[2:]) > 0.4


@pytest.mark.parametrize("fmi", (2, 3))
def test_no_memory_is_allocated_with_every_actuator_and_delay_option_at_once(probe_dir: Path, fmi: int) -> None:
    """ST-NTSMC with compensate_delay (inputs set every third cycle), the implicit discretisation and
    tau_max = 4 N.m with conditioned anti-windup: every path of doStep in one run."""
    fmu = locate("controller", fmi)
    options = {"compensate_delay": True, "discretisation": IMPLICIT, "tau_max[1]": TAU_MAX, "tau_max[2]": TAU_MAX}
    run = _probe(fmu, "controller", fmi, probe_dir, options, every=3)
    _assert_allocation_free(run, f"every option, FMI {fmi}")
    assert run.ymax[:2] == (TAU_MAX, TAU_MAX)


def _n_joint_io(n: int, fmi: int) -> tuple[tuple[str, ...], tuple[str, ...], list[float], int | None]:
    """(inputs, outputs, input values, output values) of an n-joint controller: q, q̇, M0, h0 in; the first
    three torques (one for n = 1) and z[1] out. M0 is diagonally dominant, so symmetric positive definite."""
    q = [1.2, 0.4, 0.9, 1.1, 0.7, 1.3][:n]
    qdot = [0.1, -0.1, 0.2, -0.2, 0.05, -0.05][:n]
    M0 = [(1.0 + 0.1 * i if i == j else 0.1) for i in range(n) for j in range(n)]
    values = q + qdot + M0 + [0.5] * n
    if fmi == 3:  # arrays of n (M0: n x n) elements
        outputs = ("tau", "z", "s", "e") if n == 1 else ("tau", "z")
        return ("q", "qdot", "M0", "h0"), outputs, values, len(outputs) * n
    vec = [f"{name}[{i + 1}]" for name in ("q", "qdot") for i in range(n)]
    mat = [f"M0[{i + 1},{j + 1}]" for i in range(n) for j in range(n)]
    taus = tuple(f"tau[{i + 1}]" for i in range(min(n, 3)))
    outputs = ("tau[1]", "z[1]", "s[1]", "e[1]") if n == 1 else (*taus, "z[1]")
    return (*vec, *mat, *(f"h0[{i + 1}]" for i in range(n))), outputs, values, None


N_JOINT_CASES = [(2, 1), (2, 3), (2, 6), (3, 1), (3, 3), (3, 6)]  # (FMI version, n)
TAU_MAX_N = 0.5  # N.m: below the unlimited |tau_i| of every joint at _n_joint_io's inputs


@pytest.mark.parametrize("fmi, n", N_JOINT_CASES, ids=[f"fmi{v}-n{n}" for v, n in N_JOINT_CASES])
def test_no_memory_is_allocated_by_the_n_joint_controllers_with_every_option(probe_dir: Path, fmi: int, n: int) -> None:
    """The n-joint controllers (FMI 2.0 variants of fixed n, the FMI 3.0 one with n set in configuration mode)
    with the external nominal model: the plain law, and ST-NTSMC and NTSMC sign with compensate_delay (inputs
    set every third cycle: the prediction solves M0 a = tau - h0), the implicit discretisation and a binding
    tau_max (ST-NTSMC: the conditioned integrator, which inverts M0: Cholesky for n != 2)."""
    fmu = locate_controller(n) if fmi == 2 else locate_controller(None)
    inputs, outputs, values, outvalues = _n_joint_io(n, fmi)
    base: dict[str, float | int | bool | Sequence[float]] = {"use_external_model": True}
    if fmi == 3:
        base["n"] = n
    limit = {"tau_max": [TAU_MAX_N] * n} if fmi == 3 else {f"tau_max[{i + 1}]": TAU_MAX_N for i in range(n)}
    every_option = {"compensate_delay": True, "discretisation": IMPLICIT, **limit}
    ntau = 1 if n == 1 else 3

    def run(options: dict, every: int = 1) -> ProbeRun:
        return _probe(fmu, "controller", fmi, probe_dir, {**base, **options}, outputs, values, every, inputs, outvalues)

    plain = run({})
    _assert_allocation_free(plain, f"n = {n}, FMI {fmi}")
    assert min(plain.ymax[:ntau]) > TAU_MAX_N
    for law in (ST_NTSMC, NTSMC_SIGN):
        limited = run({"law": law, **limit})
        full = run({"law": law, **every_option}, every=3)
        _assert_allocation_free(full, f"law {law} with every option, n = {n}, FMI {fmi}")
        assert full.ymax[:ntau] == (TAU_MAX_N,) * ntau  # the limit applied on every joint read
        assert full.ysum != limited.ysum  # the prediction and the implicit form changed the torques
