"""The controller and plant FMUs (fmu_src/): locate, export, describe, co-simulate.

Four FMUs are built from fmu_src/ by `ntsmc.build.ensure_built`: the controller
(the laws (20), (28)-(30), (52)) and the plant (the arm (47)-(49)), each for
FMI 2.0 and FMI 3.0 co-simulation. The controller's `law`, `anti_windup` and
`discretisation` are FMI enumerations; its integer-coded twin
(``ntsmc_controller_int_fmi2.fmu``, ``_fmi3.fmu``: the same binaries, the three
declared Integer / Int64) serves the masters that ignore enumerations (OSP
libcosim, Ecos).

`cosimulate` couples a controller FMU and a plant FMU through fmpy at the
communication step Ts, controller first (no added delay): at t_k it sets the
controller inputs q(t_k), q̇(t_k), gets u_k, s_k, e_k, ė_k, z_k, steps the
controller (z_{k+1} = z_k − Ts k₂ sign(s_k)), sets the plant input τ = u_k and
steps the plant over [t_k, t_k+1). These are the semantics of
ntsmc.simulate (docs/equations.md, "Sampled-data loop"), and the result is the
same `SimulationResult`.

The loop calls the FMI functions of the loaded binaries directly through
ctypes, with the value references resolved once and the values read and
written in place in the result arrays, so that the FMI call overhead, not
Python, dominates: 100,000 macro steps take well under a second.
"""

from __future__ import annotations

import ctypes as ct
import itertools
import shutil
import tempfile
import time
import weakref
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping, Sequence

import numpy as np

from ntsmc.atomic import copy_file
from ntsmc.binary import PLATFORMS, fmu_platforms
from ntsmc.build import ensure_built
from ntsmc.errors import FMUError
from ntsmc.laws import LAW_NAMES
from ntsmc.registry import (
    ARM_KEYS,
    GAINS,
    LAW_IDS,
    N_JOINTS,
    get_law,
    law_gains,
)
from ntsmc.result import SimulationResult
from ntsmc.scenarios import paper_scenario

MODELS = ("controller", "plant")
FMI_VERSIONS = (2, 3)

LAW_INDEX = LAW_IDS  # the values of the controller FMU's enumeration parameter `law`

# controller outputs in the order they are read each step (contiguous value references)
_CTRL_OUTPUTS = ("tau[1]", "tau[2]", "s[1]", "s[2]", "e[1]", "e[2]", "edot[1]", "edot[2]", "z[1]", "z[2]")
_STATE = ("q[1]", "q[2]", "qdot[1]", "qdot[2]")  # plant outputs = controller measurement inputs
_TAU = ("tau[1]", "tau[2]")
# Every input of the controller FMU in value-reference order: the measurement, the external reference
# (use_external_reference) and the external nominal model M0, h0 = C0 + G0 (use_external_model)
CONTROLLER_INPUTS = (
    *_STATE,
    *(f"{name}[{i}]" for name in ("q_d", "qdot_d", "qddot_d") for i in (1, 2)),
    *(f"M0[{i},{j}]" for i in (1, 2) for j in (1, 2)),
    "h0[1]",
    "h0[2]",
)

# Orders of the exchange at a communication point (see `cosimulate`).
COUPLINGS = ("gauss-seidel", "jacobi")


# The integer-coded twin of the two-joint controller (fmu_src/fmus.cmake, TWIN): its file name puts this after the
# model, ntsmc_controller_int_fmi2.fmu; its model identifier (the binary's name) is the controller's.
INTEGER_CODED = "_int"


def fmu_filename(model: str, fmi: int, *, integer_coded: bool = False) -> str:
    """File name of a built FMU, e.g. ``ntsmc_controller_fmi3.fmu``; integer_coded: the controller's twin that
    declares law, anti_windup and discretisation as integers, ``ntsmc_controller_int_fmi3.fmu``."""
    if model not in MODELS:
        raise ValueError(f"model must be one of {', '.join(MODELS)}; got {model!r}")
    if fmi not in FMI_VERSIONS:
        raise ValueError(f"fmi must be 2 or 3; got {fmi!r}")
    if integer_coded and model != "controller":
        raise ValueError(f"model {model!r} declares no enumeration: only the controller has an integer-coded twin")
    return f"ntsmc_{model}{INTEGER_CODED if integer_coded else ''}_fmi{fmi}.fmu"


def model_identifier(path: str | Path) -> str:
    """The model identifier (the binaries' name) of one of ntsmc's .fmu files, from its file name: that of the
    FMU it is named after, the twin's that of the controller."""
    stem = Path(path).stem.rsplit("_fmi", 1)[0]
    return stem.removesuffix(INTEGER_CODED) if stem == f"ntsmc_controller{INTEGER_CODED}" else stem


def fmu_dir() -> Path:
    """The directory of the built .fmu files (builds fmu_src/ first when needed)."""

    return ensure_built().fmu_dir


def locate(model: str, fmi: int = 3, *, integer_coded: bool = False) -> Path:
    """Path of the built controller or plant FMU for FMI 2.0 or 3.0 (integer_coded: the controller's twin for the
    masters that ignore enumerations, see fmu_filename)."""
    path = fmu_dir() / fmu_filename(model, fmi, integer_coded=integer_coded)
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: run `python -m ntsmc.build --force` and read its output")
    return path


def all_fmus() -> list[Path]:
    """The four built FMUs (controller and plant, FMI 2.0 and 3.0)."""
    return [locate(m, v) for m in MODELS for v in FMI_VERSIONS]


def integer_coded_fmus() -> list[Path]:
    """The integer-coded twins of the two-joint controller, FMI 2.0 then 3.0."""
    return [locate("controller", v, integer_coded=True) for v in FMI_VERSIONS]


# The controller for other joint counts (fmu_src/fmus.cmake, ntsmc.fmu_xml): FMI 2.0 with scalar
# variables q[1]..q[n] for each n, and FMI 3.0 with arrays sized by its structural parameter n.
CONTROLLER_JOINTS_FMI2 = (1, 3, 6)


def controller_variant_filename(n: int | None) -> str:
    """``ntsmc_controller_n3_fmi2.fmu`` for n = 3 (FMI 2.0, n joints), ``ntsmc_controller_n_fmi3.fmu`` for None
    (FMI 3.0, n a structural parameter)."""
    if n is None:
        return "ntsmc_controller_n_fmi3.fmu"
    if n not in CONTROLLER_JOINTS_FMI2:
        raise ValueError(
            f"n = {n!r} is invalid: the FMI 2.0 controllers have n = {', '.join(map(str, CONTROLLER_JOINTS_FMI2))} "
            "joints (n = 2: ntsmc_controller_fmi2.fmu, or its integer-coded twin ntsmc_controller_int_fmi2.fmu; "
            "any n: the FMI 3.0 ntsmc_controller_n_fmi3.fmu)"
        )
    return f"ntsmc_controller_n{n}_fmi2.fmu"


def locate_controller(n: int | None) -> Path:
    """Path of the built controller FMU for n joints (see controller_variant_filename)."""
    path = fmu_dir() / controller_variant_filename(n)
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: run `python -m ntsmc.build --force` and read its output")
    return path


def controller_variants() -> list[Path]:
    """The built controllers for other joint counts: FMI 2.0 for each of CONTROLLER_JOINTS_FMI2, then FMI 3.0 arrays."""
    return [locate_controller(n) for n in CONTROLLER_JOINTS_FMI2] + [locate_controller(None)]


# The plants beyond the arm (fmu_src/Servo, fmu_src/Chain): the servo and the chains of fmu_src/fmus.cmake
PLANT_VARIANT_GLOBS = ("ntsmc_servo_fmi*.fmu", "ntsmc_chain*_fmi*.fmu")


def plant_variants() -> list[Path]:
    """The built plant FMUs beyond the arm (the servo, then the chains), FMI 2.0 before FMI 3.0 of each."""
    return [p for pattern in PLANT_VARIANT_GLOBS for p in sorted(fmu_dir().glob(pattern))]


def platforms(path: str | Path) -> list[str]:
    """The binaries/<platform> folders of one of ntsmc's .fmu files that hold its binary, in the
    order of ntsmc.binary.PLATFORMS (e.g. x86_64-linux, x86_64-windows, aarch64-linux)."""

    path = Path(path)
    fmi = 2 if path.stem.endswith("_fmi2") else 3
    found = fmu_platforms(path, model_identifier(path))
    order = {name: i for i, name in enumerate(PLATFORMS[fmi])}
    return sorted(found, key=lambda f: (order.get(f, len(order)), f))


def missing_platforms(path: str | Path) -> dict[str, str]:
    """The platforms of ntsmc.binary.PLATFORMS one of ntsmc's .fmu files lacks, each with why
    (the cross toolchain was not installed when it was built, or FMI 2.0 names no such folder)."""

    path = Path(path)
    fmi = 2 if path.stem.endswith("_fmi2") else 3
    have = set(platforms(path))
    cross = ensure_built().cross_platforms()
    reasons = {}
    for folder in PLATFORMS[fmi]:
        if folder in have:
            continue
        rec = next((r for name, r in cross.items() if folder in (r.get("fmi3"), r.get("fmi2"), name)), None)
        reasons[folder] = str(rec.get("reason")) if rec and rec.get("reason") else "not built on this machine"
    if fmi == 2:
        reasons["aarch64 Linux"] = (
            "FMI 2.0 names no platform folder for it: use the FMI 3.0 FMU (aarch64-linux) "
            "or rebuild this one from its sources/"
        )
    return reasons


# The FMI 3.0 controllers that declare the sample time Ts as a time-based periodic clock (ntsmc.clocked):
# two joints, and (True) the array one sized by n
CLOCKED_CONTROLLERS = {False: "ntsmc_controller_clocked_fmi3.fmu", True: "ntsmc_controller_n_clocked_fmi3.fmu"}


def locate_clocked(arrays: bool = False) -> Path:
    """Path of the built clocked controller: two joints, or (arrays) the array one sized by n."""
    path = fmu_dir() / CLOCKED_CONTROLLERS[arrays]
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: run `python -m ntsmc.build --force` and read its output")
    return path


def clocked_controllers() -> list[Path]:
    """The built clocked controllers, two joints then arrays (CLOCKED_CONTROLLERS)."""
    return [locate_clocked(False), locate_clocked(True)]


def exported_fmus() -> list[Path]:
    """What `export` copies: the four .fmu files, the controller's integer-coded twins, the controllers for
    other joint counts (controller_variants) and the clocked controllers (clocked_controllers)."""
    return all_fmus() + integer_coded_fmus() + controller_variants() + clocked_controllers()


def export(dest: str | Path) -> list[Path]:
    """Copy the .fmu files of `exported_fmus` into directory `dest` (created if needed); return the new paths.

    Each file is written atomically. `platforms` says which binaries each carries."""
    dest = Path(dest)
    if dest.exists() and not dest.is_dir():
        raise ValueError(f"{dest} exists and is not a directory")
    # dest is made by the first copy (ntsmc.atomic), and removed again if that copy fails
    return [copy_file(src, dest / src.name) for src in exported_fmus()]


# ---- description ---------------------------------------------------------------


@dataclass(frozen=True)
class VariableInfo:
    """One model variable of a modelDescription.xml."""

    name: str
    value_reference: int
    type: str
    causality: str
    variability: str
    initial: str | None
    start: str | None
    unit: str | None
    description: str | None
    min: str | None = None  # the modelDescription's min and max attributes (None where it gives none)
    max: str | None = None


@dataclass(frozen=True)
class FMUInfo:
    """What `ntsmc fmu info` shows: the model, its capabilities and its variables."""

    path: Path
    fmi_version: str
    model_name: str
    model_identifier: str
    description: str | None
    instantiation_token: str
    version: str | None
    default_experiment: dict[str, float | None]
    capabilities: dict[str, object]
    log_categories: list[tuple[str, str | None]]
    variables: list[VariableInfo] = field(default_factory=list)


_CAPABILITIES = (
    "canHandleVariableCommunicationStepSize",
    "canGetAndSetFMUstate",
    "canSerializeFMUstate",
    "canBeInstantiatedOnlyOncePerProcess",
    "canInterpolateInputs",
    "maxOutputDerivativeOrder",
    "providesDirectionalDerivative",
    "hasEventMode",
    "needsExecutionTool",
)


def info(path: str | Path) -> FMUInfo:
    """Read an FMU's modelDescription.xml (any FMU, not only ntsmc's)."""
    from fmpy import read_model_description  # deferred: fmpy is slow to import

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path} does not exist")
    md = read_model_description(str(path))
    cs = md.coSimulation
    if cs is None:
        raise ValueError(f"{path} is not a co-simulation FMU")
    de = md.defaultExperiment
    exp = {
        k: (None if de is None or getattr(de, k) is None else float(getattr(de, k)))
        for k in ("startTime", "stopTime", "stepSize", "tolerance")
    }
    caps = {k: getattr(cs, k) for k in _CAPABILITIES if hasattr(cs, k)}
    variables = [
        VariableInfo(
            name=v.name,
            value_reference=int(v.valueReference),
            type=str(v.type),
            causality=str(v.causality),
            variability=str(v.variability),
            initial=v.initial,
            start=None if v.start is None else str(v.start),
            unit=v.unit or (v.declaredType.unit if v.declaredType is not None else None),
            description=v.description,
            min=None if getattr(v, "min", None) is None else str(v.min),
            max=None if getattr(v, "max", None) is None else str(v.max),
        )
        for v in md.modelVariables
    ]
    return FMUInfo(
        path=path,
        fmi_version=str(md.fmiVersion),
        model_name=str(md.modelName),
        model_identifier=str(cs.modelIdentifier),
        description=md.description,
        instantiation_token=str(md.guid if md.fmiVersion.startswith("2") else md.instantiationToken),
        version=md.version,
        default_experiment=exp,
        capabilities=caps,
        log_categories=[(c.name, c.description) for c in md.logCategories],
        variables=variables,
    )


# ---- running an FMU --------------------------------------------------------------

_P = ct.c_void_p

# FMI 2.0 loggers are variadic; fmpy's C proxy formats the message first but
# keeps a single Python logger for the whole process. So there is one logger,
# alive as long as the module, and it hands each message to the Slave named by
# the componentEnvironment the FMU passes back.
_SLAVES: dict[int, "weakref.ref[Slave]"] = {}
_KEYS = itertools.count(1)
_FMI2_LOGGER: list[object] = []


def _fmi2_log(
    env: int | None, instance: bytes | None, status: int, category: bytes | None, message: bytes | None
) -> None:
    ref = _SLAVES.get(env or 0)
    slave = ref() if ref is not None else None
    if slave is not None:
        slave._log(status, category, message)


def _fmi2_logger() -> object:
    if not _FMI2_LOGGER:
        from fmpy.fmi2 import fmi2CallbackLoggerTYPE  # deferred: fmpy is slow to import

        _FMI2_LOGGER.append(fmi2CallbackLoggerTYPE(_fmi2_log))
    return _FMI2_LOGGER[0]


class Slave:
    """One co-simulation instance of an FMU through fmpy, with fast raw calls.

    `fmpy` loads the binary and drives instantiation and initialization; the
    step loop uses `set_real_at`/`get_real_at`/`do_step`, the FMI functions of
    the same binary called through ctypes with value references resolved
    once. Log messages of the instance are kept in `messages`.
    """

    def __init__(self, path: str | Path, instance_name: str, logging_on: bool = False) -> None:
        from fmpy import extract, read_model_description  # deferred: fmpy is slow to import

        self.path = Path(path)
        self.md = read_model_description(str(self.path))
        self.fmi = int(self.md.fmiVersion.split(".")[0])
        self.vr = {v.name: int(v.valueReference) for v in self.md.modelVariables}
        self.types = {v.name: str(v.type) for v in self.md.modelVariables}
        self.messages: list[tuple[int, str, str]] = []  # (status, category, message)
        self._unzip = extract(str(self.path), unzipdir=tempfile.mkdtemp(prefix="ntsmc-fmu-"))
        ident = self.md.coSimulation.modelIdentifier
        try:
            if self.fmi == 2:
                self._open2(ident, instance_name, logging_on)
            else:
                self._open3(ident, instance_name, logging_on)
        except Exception:
            shutil.rmtree(self._unzip, ignore_errors=True)
            raise
        self._bind()

    def _log(self, status: int, category: bytes | None, message: bytes | None) -> None:
        self.messages.append(
            (int(status), (category or b"").decode(errors="replace"), (message or b"").decode(errors="replace"))
        )

    def _open2(self, ident: str, name: str, logging_on: bool) -> None:
        from fmpy import calloc, free  # deferred: fmpy is slow to import
        from fmpy.fmi2 import (
            FMU2Slave,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
        )  # deferred: fmpy is slow to import
        from fmpy.logging import addLoggerProxy  # deferred: fmpy is slow to import

        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self._unzip, modelIdentifier=ident, instanceName=name)
        self._key = next(_KEYS)
        _SLAVES[self._key] = weakref.ref(self)
        cb = fmi2CallbackFunctions()
        cb.logger = _fmi2_logger()
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        cb.componentEnvironment = self._key
        addLoggerProxy(ct.byref(cb))  # (re)claims fmpy's proxy for _fmi2_log
        self._callbacks = cb
        self._guard(lambda: self.fmu.instantiate(callbacks=cb, loggingOn=logging_on), "fmi2Instantiate")

    def _open3(self, ident: str, name: str, logging_on: bool) -> None:
        from fmpy.fmi3 import FMU3Slave  # deferred: fmpy is slow to import

        self.fmu = FMU3Slave(
            guid=self.md.instantiationToken, unzipDirectory=self._unzip, modelIdentifier=ident, instanceName=name
        )
        self._guard(
            lambda: self.fmu.instantiate(
                loggingOn=logging_on, logMessage=lambda env, status, cat, msg: self._log(status, cat, msg)
            ),
            "fmi3InstantiateCoSimulation",
        )

    def _bind(self) -> None:
        """Raw FMI functions of the loaded binary for the step loop.

        Without argtypes, ctypes passes the prepared ctypes objects as they are
        (no per-call conversion): about twice as fast as converting Python ints.
        """
        dll, p = self.fmu.dll, "fmi2" if self.fmi == 2 else "fmi3"

        def fn(name: str) -> Callable[..., int]:
            f = dll[name]  # a new function object: fmpy's own keep their argtypes
            f.argtypes = None
            f.restype = ct.c_int
            return f

        self.component = _P(self.fmu.component)
        self._get = fn(p + ("GetReal" if self.fmi == 2 else "GetFloat64"))
        self._set = fn(p + ("SetReal" if self.fmi == 2 else "SetFloat64"))
        self._step = fn(p + "DoStep")
        # the times are Python floats: doStep converts them through its argtypes
        if self.fmi == 2:
            self._step.argtypes = [_P, ct.c_double, ct.c_double, ct.c_int]
        else:
            pb = ct.POINTER(ct.c_bool)
            self._step.argtypes = [_P, ct.c_double, ct.c_double, ct.c_bool, pb, pb, pb, ct.POINTER(ct.c_double)]

    # -- value references ---------------------------------------------------------

    def vrs(self, names: Sequence[str]) -> tuple[ct.Array[ct.c_uint], int]:
        """A C array of the value references of `names` and its address (resolved once)."""
        try:
            arr = (ct.c_uint * len(names))(*(self.vr[n] for n in names))
        except KeyError as exc:
            raise ValueError(f"{self.path.name} has no variable {exc.args[0]!r}") from None
        return arr, ct.addressof(arr)

    # -- fmpy-level calls with the FMU's messages on failure ------------------------

    def _guard(self, call: Callable[[], object], what: str, exc: type[Exception] = FMUError) -> object:
        n = len(self.messages)
        try:
            return call()
        except Exception as e:  # fmpy raises FMICallException / Exception
            log = "; ".join(m for _, _, m in self.messages[n:]) or str(e)
            raise exc(f"{self.path.name}: {what} failed: {log}") from None

    def set_start(self, values: Mapping[str, float | int | bool]) -> None:
        """Set parameters and start values by name (before or during initialization)."""
        for name, value in values.items():
            if name not in self.vr:
                raise ValueError(f"{self.path.name} has no variable {name!r}")
            t, vr = self.types[name], [self.vr[name]]
            if t in ("Real", "Float64"):
                setter = (
                    (lambda v=vr, x=float(value): self.fmu.setReal(v, [x]))
                    if self.fmi == 2
                    else (lambda v=vr, x=float(value): self.fmu.setFloat64(v, [x]))
                )
            elif t in ("Integer", "Int32") or (t == "Enumeration" and self.fmi == 2):
                setter = (
                    (lambda v=vr, x=int(value): self.fmu.setInteger(v, [x]))
                    if self.fmi == 2
                    else (lambda v=vr, x=int(value): self.fmu.setInt32(v, [x]))
                )
            elif t in ("Enumeration", "Int64"):  # FMI 3.0: an enumeration, or the twin's Int64, through fmi3SetInt64
                setter = lambda v=vr, x=int(value): self.fmu.setInt64(v, [x])  # noqa: E731
            elif t == "Boolean":
                setter = lambda v=vr, x=bool(value): self.fmu.setBoolean(v, [x])  # noqa: E731
            else:
                raise ValueError(f"{name} is of type {t}, which ntsmc does not set")
            self._guard(setter, f"setting {name} = {value!r}", ValueError)

    def initialize(self, start_time: float = 0.0, stop_time: float | None = None) -> None:
        """Enter and exit initialization mode; ValueError with the FMU's message if a parameter is refused."""
        if self.fmi == 2:
            self._guard(
                lambda: self.fmu.setupExperiment(startTime=start_time, stopTime=stop_time), "fmi2SetupExperiment"
            )
            self._guard(self.fmu.enterInitializationMode, "fmi2EnterInitializationMode")
            self._guard(self.fmu.exitInitializationMode, "fmi2ExitInitializationMode", ValueError)
        else:
            self._guard(
                lambda: self.fmu.enterInitializationMode(startTime=start_time, stopTime=stop_time),
                "fmi3EnterInitializationMode",
            )
            self._guard(self.fmu.exitInitializationMode, "fmi3ExitInitializationMode", ValueError)

    def get(self, names: Sequence[str]) -> list[float]:
        """Float64/Real values by name."""
        vr = [self.vr[n] for n in names]
        f = self.fmu.getReal if self.fmi == 2 else self.fmu.getFloat64
        return list(self._guard(lambda: f(vr), "get " + ", ".join(names)))

    # -- raw calls for the step loop: status codes, no exceptions -----------------

    def raw(self) -> tuple[ct.c_void_p, Callable[..., int], Callable[..., int], Callable[..., int]]:
        """(component, set, get, doStep): the FMI functions without argtypes, for loops that pass ctypes objects."""
        return self.component, self._set, self._get, self._step

    def failure(self, what: str) -> FMUError:
        """An FMUError for a failed raw call, with the instance's last messages."""
        log = "; ".join(m for _, _, m in self.messages[-5:]) or "no message"
        return FMUError(f"{self.path.name}: {what} failed: {log}")

    def close(self) -> None:
        """Terminate (when possible), free the instance and unload the binary, delete the extracted files."""
        fmu = getattr(self, "fmu", None)
        if fmu is not None and getattr(fmu, "component", None):
            try:
                fmu.terminate()
            except Exception:
                pass  # not in step mode: freeing is still allowed
            try:
                fmu.freeInstance()  # fmpy unloads the binary here too
            except Exception:
                pass
            fmu.component = None
        shutil.rmtree(getattr(self, "_unzip", ""), ignore_errors=True)
        _SLAVES.pop(getattr(self, "_key", 0), None)

    def __enter__(self) -> "Slave":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ---- co-simulation -----------------------------------------------------------------


def gain_start_values(law: str, gains: Mapping[str, object] | None = None) -> dict[str, float | int]:
    """The controller FMU's `law` and every gain of the law by FMI name (`k1[1]`, `alpha`, …).

    The gains (registry keys) are validated by the registry; those not given take
    their registry default (Table 1).
    """
    spec = get_law(law)
    start: dict[str, float | int] = {"law": spec.id}
    for key, value in {**spec.defaults(), **law_gains(spec, gains)}.items():
        vals = value if isinstance(value, tuple) else (value,)
        cast = int if GAINS[key].choices else float  # a choice is an enumeration parameter: its code
        start.update({name: cast(v) for name, v in zip(GAINS[key].fmi_names(), vals, strict=True)})
    return start


def controller_parameters(
    law: str, gains: Mapping[str, object] | None, scenario: object
) -> dict[str, float | int | bool]:
    """Start values of the controller FMU for `law` with `gains` on `scenario` (ntsmc.scenarios.Scenario).

    The gains (registry keys) are validated by the registry; every gain of the law
    is set, the ones not given at their registry default (Table 1). The FMU checks
    them again when it leaves initialization.
    """
    ref, nom = scenario.reference, scenario.nominal
    if ref.n != N_JOINTS:
        raise ValueError(f"the controller FMU drives {N_JOINTS} joints; the reference has {ref.n}")
    start: dict[str, float | int | bool] = {
        **gain_start_values(law, gains),
        "use_external_reference": False,
        "use_external_model": False,
        "Ts": float(scenario.Ts),  # the sample time the implicit discretisation assumes
    }
    for i in range(N_JOINTS):
        start[f"offset[{i + 1}]"] = float(ref.offset[i])
        start[f"amplitude[{i + 1}]"] = float(ref.amplitude[i])
        start[f"phase[{i + 1}]"] = float(ref.phase[i])
    start["omega"] = float(ref.omega)
    for name in ARM_KEYS:
        start[name] = float(getattr(nom, name))
    return start


def plant_parameters(scenario: object) -> dict[str, float | bool]:
    """Start values of the plant FMU for `scenario`: true parameters, (49) switched and scaled, RK4 step, (51)."""
    sc = scenario
    h = sc.h if sc.h is not None else sc.Ts
    start: dict[str, float | bool] = {name: float(getattr(sc.plant, name)) for name in ("m1", "m2", "l1", "l2", "g")}
    start.update(
        friction=bool(sc.friction),
        disturbance=bool(sc.disturbance),
        h_max=float(h),
        friction_scale=float(sc.friction_scale),
        disturbance_amplitude=float(sc.disturbance_amplitude),
        disturbance_frequency=float(sc.disturbance_frequency),
    )
    for i in range(2):
        start[f"q[{i + 1}]"] = float(sc.q0[i])
        start[f"qdot[{i + 1}]"] = float(sc.qdot0[i])
    return start


def cosimulate(
    law: str = "st-ntsmc",
    fmi: int = 3,
    scenario: object | None = None,
    gains: Mapping[str, object] | None = None,
    *,
    controller_fmu: str | Path | None = None,
    plant_fmu: str | Path | None = None,
    progress: Callable[[int, int], None] | None = None,
    coupling: str = "gauss-seidel",
    time_points: Sequence[float] | None = None,
    step_sizes: Sequence[float] | None = None,
    compensate_delay: bool = False,
) -> SimulationResult:
    """Co-simulate the controller FMU and the plant FMU through fmpy (no added delay).

    law: one of ntsmc.laws.LAW_NAMES; fmi: 2 or 3; scenario: an
    ntsmc.scenarios.Scenario (default: the paper's, (47)-(51), Ts = 1e-4 s,
    10 s); gains: overrides with the Python laws' keyword names (beta1, lam,
    k1, ...). The FMU files default to the built ones. Returns the same
    SimulationResult (row k: the state at t_k = k Ts and the τ, s, z computed
    there) as ntsmc.simulate; meta["engine"] = "fmi2"/"fmi3", meta["wall_s"]
    the loop's wall time, meta["coupling"] the coupling order.

    coupling (one of COUPLINGS): "gauss-seidel" (default) sets the
    controller's inputs q(t_k), q̇(t_k) before its outputs are read, so
    τ_k = u(t_k, q(t_k), q̇(t_k), z_k), the sampled-data loop of
    ntsmc.simulate. "jacobi" steps both FMUs from t_k with the inputs they
    hold, then reads every output at t_k+1 and only then sets every input, as
    OSP libcosim, Ecos and Simulink do: the controller's outputs at t_k are
    evaluated at time t_k with z_k but with the measurement of t_k−1,
    τ_k = u(t_k, q(t_k−1), q̇(t_k−1), z_k) for k ≥ 1 (τ_0 from q(t_0): both
    engines exchange once at initialization), while doStep still advances z
    with s from the inputs it holds, s(t_k, q(t_k)). Row k of the result holds
    the τ_k and z_k so applied, and the e, ė, s of the state at t_k (the
    controller's outputs read again once q(t_k) is set: they are functions of
    time, inputs and z only, so the extra read changes nothing).

    time_points, step_sizes: the K + 1 times t_k passed to doStep (and the
    result's t), by default k·Ts, and the K step sizes, by default Ts. Other
    engines compute them their own way (libcosim: t_k = an integer count of
    nanoseconds / 1e9 and h_k = t_k+1 − t_k; Ecos: t_k+1 = t_k + Ts, h_k =
    Ts), which differs from k·Ts, Ts in the last bit at some k; with their
    values the same FMUs are given the same calls.

    compensate_delay: sets the controller FMU's `compensate_delay` (the
    stale-measurement prediction of docs/equations.md, "Stale measurement"):
    under Jacobi coupling τ_k is then computed from the controller's estimate
    of q(t_k), q̇(t_k). Under Gauss-Seidel it changes nothing: the inputs are
    set before every read. meta["compensate_delay"] records it.

    ValueError for a law, gain or scenario the FMUs refuse (with their
    message); FMUError if a step fails.
    """

    if law not in LAW_NAMES:
        raise ValueError(f"law must be one of {', '.join(LAW_NAMES)}; got {law!r}")
    if fmi not in FMI_VERSIONS:
        raise ValueError(f"fmi must be 2 or 3; got {fmi!r}")
    if coupling not in COUPLINGS:
        raise ValueError(f"coupling must be one of {', '.join(COUPLINGS)}; got {coupling!r}")
    sc = scenario if scenario is not None else paper_scenario()
    cstart = controller_parameters(law, gains, sc)
    if compensate_delay:
        cstart["compensate_delay"] = True
    pstart = plant_parameters(sc)
    Ts, T = float(sc.Ts), float(sc.T)
    K = int(round(T / Ts))
    tk = (np.arange(K + 1) * Ts).tolist()  # t_k = k Ts, as in ntsmc.simulate and the C loop
    if time_points is not None:
        tp = np.asarray(time_points, dtype=float)
        if tp.shape != (K + 1,) or not np.all(np.isfinite(tp)) or np.any(np.diff(tp) <= 0):
            raise ValueError(f"time_points must be {K + 1} increasing finite times (t_0 .. t_K); got shape {tp.shape}")
        tk = tp.tolist()
    hk = [Ts] * K
    if step_sizes is not None:
        hs = np.asarray(step_sizes, dtype=float)
        if hs.shape != (K,) or not np.all(np.isfinite(hs)) or np.any(hs <= 0):
            raise ValueError(f"step_sizes must be {K} positive finite step sizes; got shape {hs.shape}")
        hk = hs.tolist()
    with (
        Slave(controller_fmu or locate("controller", fmi), "controller") as ctrl,
        Slave(plant_fmu or locate("plant", fmi), "plant") as plant,
    ):
        ctrl.set_start(cstart)
        plant.set_start(pstart)
        ctrl.initialize(tk[0], tk[-1])
        plant.initialize(tk[0], tk[-1])
        X = np.empty((K + 1, 4))  # q1, q2, qdot1, qdot2 at t_k
        Y = np.empty((K + 1, len(_CTRL_OUTPUTS)))  # tau, s, e, edot, z computed at t_k
        X[0] = plant.get(_STATE)
        wall = _loop(ctrl, plant, X, Y, Ts, K, progress, coupling, tk, hk)
    t = np.asarray(tk)
    cols = {
        name: np.ascontiguousarray(Y[:, 2 * j : 2 * j + 2]) for j, name in enumerate(("tau", "s", "e", "edot", "z"))
    }
    return SimulationResult(
        t=t,
        q=np.ascontiguousarray(X[:, :2]),
        qdot=np.ascontiguousarray(X[:, 2:]),
        **cols,
        meta={
            "engine": f"fmi{fmi}",
            "law": law,
            "Ts": Ts,
            "T": K * Ts,
            "wall_s": wall,
            "coupling": coupling,
            "compensate_delay": bool(compensate_delay),
            "scenario": getattr(sc, "name", None),
            "gains": {k: np.asarray(v).tolist() for k, v in dict(gains or {}).items()},
        },
    )


def _wiring(ctrl: Slave, plant: Slave, X: np.ndarray, Y: np.ndarray) -> tuple[Any, ...]:
    """What both coupling loops call through: the value references, the raw FMI functions and the row addresses.

    Returns (c_in, c_out, p_in, p_out, cc, c_set, c_get, c_step, pc, p_set, p_get, p_step, n2, n4, ny,
    x0, y0, xs, ys): the controller's inputs q, q̇ and its outputs, the plant's input τ and outputs q, q̇;
    each FMU's instance and its set/get/doStep; the counts 2, 4 and Y's width; the base addresses and
    row strides of X (plant state) and Y (controller outputs).
    """
    c_in, _ = ctrl.vrs(_STATE)  # controller inputs q[1], q[2], qdot[1], qdot[2]
    c_out, _ = ctrl.vrs(_CTRL_OUTPUTS)
    p_in, _ = plant.vrs(_TAU)
    p_out, _ = plant.vrs(_STATE)
    cc, c_set, c_get, c_step = ctrl.raw()
    pc, p_set, p_get, p_step = plant.raw()
    n2, n4, ny = ct.c_size_t(2), ct.c_size_t(4), ct.c_size_t(Y.shape[1])
    x0, y0, xs, ys = X.ctypes.data, Y.ctypes.data, X.strides[0], Y.strides[0]
    return c_in, c_out, p_in, p_out, cc, c_set, c_get, c_step, pc, p_set, p_get, p_step, n2, n4, ny, x0, y0, xs, ys


def _loop(
    ctrl: Slave,
    plant: Slave,
    X: np.ndarray,
    Y: np.ndarray,
    Ts: float,
    K: int,
    progress: Callable[[int, int], None] | None,
    coupling: str = "gauss-seidel",
    tk: list[float] | None = None,
    hk: list[float] | None = None,
) -> float:
    """The step loop; returns its wall time (s). X[0] holds the initial plant state.

    Values are read and written in place in the rows of X and Y through
    pointer objects whose address is moved each step; every FMI status is
    checked (any non-OK status stops the loop with the FMU's message).
    `coupling` is the exchange order of `cosimulate`, `tk` the times t_k (default k·Ts), `hk` the step
    sizes (default Ts).
    """
    if tk is None:
        tk = (np.arange(K + 1) * Ts).tolist()
    if hk is None:
        hk = [Ts] * K
    if coupling == "jacobi":
        return _loop_jacobi(ctrl, plant, X, Y, K, progress, tk, hk)
    (c_in, c_out, p_in, p_out, cc, c_set, c_get, c_step, pc, p_set, p_get, p_step, n2, n4, ny, x0, y0, xs, ys) = (
        _wiring(ctrl, plant, X, Y)
    )
    xk, yk, xn = ct.c_void_p(x0), ct.c_void_p(y0), ct.c_void_p(x0 + xs)  # rows k, k and k + 1
    chunk = 1000 if progress is not None else K + 1
    fmi2 = ctrl.fmi == 2
    if fmi2:
        no_set = ct.c_int(1)
    else:
        no_set_b, last = ct.c_bool(True), ct.c_double()
        ev, term, early, lst = ct.byref(ct.c_bool()), ct.byref(ct.c_bool()), ct.byref(ct.c_bool()), ct.byref(last)
    start = time.perf_counter()
    for k0 in range(0, K + 1, chunk):
        k1 = min(k0 + chunk, K + 1)
        if fmi2:
            for k in range(k0, k1):
                xk.value, yk.value = x0 + k * xs, y0 + k * ys
                if c_set(cc, c_in, n4, xk) or c_get(cc, c_out, ny, yk):
                    raise ctrl.failure(f"setting q, qdot / getting the outputs at t = {tk[k]:.17g} s")
                if k == K:
                    break
                t, h = tk[k], hk[k]
                if c_step(cc, t, h, no_set):
                    raise ctrl.failure(f"the step from t = {t:.17g} s")
                xn.value = x0 + (k + 1) * xs
                if p_set(pc, p_in, n2, yk) or p_step(pc, t, h, no_set) or p_get(pc, p_out, n4, xn):
                    raise plant.failure(f"the step from t = {t:.17g} s")
        else:
            for k in range(k0, k1):
                xk.value, yk.value = x0 + k * xs, y0 + k * ys
                if c_set(cc, c_in, n4, xk, n4) or c_get(cc, c_out, ny, yk, ny):
                    raise ctrl.failure(f"setting q, qdot / getting the outputs at t = {tk[k]:.17g} s")
                if k == K:
                    break
                t, h = tk[k], hk[k]
                if c_step(cc, t, h, no_set_b, ev, term, early, lst):
                    raise ctrl.failure(f"the step from t = {t:.17g} s")
                xn.value = x0 + (k + 1) * xs
                if (
                    p_set(pc, p_in, n2, yk, n2)
                    or p_step(pc, t, h, no_set_b, ev, term, early, lst)
                    or p_get(pc, p_out, n4, xn, n4)
                ):
                    raise plant.failure(f"the step from t = {t:.17g} s")
        if progress is not None:
            progress(min(k1, K), K)
    return time.perf_counter() - start


def _loop_jacobi(
    ctrl: Slave,
    plant: Slave,
    X: np.ndarray,
    Y: np.ndarray,
    K: int,
    progress: Callable[[int, int], None] | None,
    tk: list[float],
    hk: list[float],
) -> float:
    """Jacobi order: at t_0 set q(t_0) and read τ_0; then per step: doStep both, read every output, set every input.

    Row k of Y holds the controller's τ and z read at t_k before q(t_k) is set
    (from the measurement of t_k−1 for k ≥ 1), and its s, e, ė read after;
    row k of X the plant state.
    """
    (c_in, c_out, p_in, p_out, cc, c_set, c_get, c_step, pc, p_set, p_get, p_step, n2, n4, ny, x0, y0, xs, ys) = (
        _wiring(ctrl, plant, X, Y)
    )
    xk, yk = ct.c_void_p(x0), ct.c_void_p(y0)
    W = np.empty_like(Y)  # the outputs read once q(t_k) is set: s, e, edot of the state at t_k
    w0, ws = W.ctypes.data, W.strides[0]
    wk = ct.c_void_p(w0)
    chunk = 1000 if progress is not None else K + 1
    if ctrl.fmi == 2:
        no_set = ct.c_int(1)

        def step(f: Callable[..., int], c: ct.c_void_p, t: float, h: float) -> int:
            return f(c, t, h, no_set)
    else:
        no_set_b, last = ct.c_bool(True), ct.c_double()
        ev, term, early, lst = ct.byref(ct.c_bool()), ct.byref(ct.c_bool()), ct.byref(ct.c_bool()), ct.byref(last)

        def step(f: Callable[..., int], c: ct.c_void_p, t: float, h: float) -> int:
            return f(c, t, h, no_set_b, ev, term, early, lst)

    def sized(n: ct.c_size_t) -> tuple[object, ...]:
        return () if ctrl.fmi == 2 else (n,)  # FMI 3 get/set take the number of values as well

    e2, e4, ey = sized(n2), sized(n4), sized(ny)
    start = time.perf_counter()
    # initial exchange (the engines' initialization): q(t_0) into the controller, τ_0 into the plant
    if c_set(cc, c_in, n4, xk, *e4) or c_get(cc, c_out, ny, yk, *ey):
        raise ctrl.failure("setting q, qdot / getting the outputs at t = 0 s")
    if p_set(pc, p_in, n2, yk, *e2):
        raise plant.failure("setting tau at t = 0 s")
    W[0] = Y[0]
    for k0 in range(0, K, chunk):
        k1 = min(k0 + chunk, K)
        for k in range(k0, k1):
            t, h = tk[k], hk[k]
            if step(c_step, cc, t, h):
                raise ctrl.failure(f"the step from t = {t:.17g} s")
            if step(p_step, pc, t, h):
                raise plant.failure(f"the step from t = {t:.17g} s")
            xk.value, yk.value = x0 + (k + 1) * xs, y0 + (k + 1) * ys
            if c_get(cc, c_out, ny, yk, *ey):  # outputs at t_k+1, inputs still q(t_k)
                raise ctrl.failure(f"getting the outputs at t = {tk[k + 1]:.17g} s")
            if p_get(pc, p_out, n4, xk, *e4):
                raise plant.failure(f"getting q, qdot at t = {tk[k + 1]:.17g} s")
            wk.value = w0 + (k + 1) * ws
            if c_set(cc, c_in, n4, xk, *e4) or c_get(cc, c_out, ny, wk, *ey):
                raise ctrl.failure(f"setting q, qdot / getting the outputs at t = {tk[k + 1]:.17g} s")
            if p_set(pc, p_in, n2, yk, *e2):
                raise plant.failure(f"setting tau at t = {tk[k + 1]:.17g} s")
        if progress is not None:
            progress(k1, K)
    wall = time.perf_counter() - start
    Y[:, 2:8] = W[:, 2:8]  # s, e, edot (see _CTRL_OUTPUTS)
    return wall


def iter_fmus() -> Iterator[tuple[str, int, Path]]:
    """(model, FMI version, path) of every built FMU."""
    for m in MODELS:
        for v in FMI_VERSIONS:
            yield m, v, locate(m, v)
