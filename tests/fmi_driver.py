"""The tests' one FMI driver: FMI 2.0 and 3.0 co-simulation FMUs called through their own binary.

Every FMI function is called through ctypes on the binary of an unzipped FMU, with no importer in
between: a refusal is seen as the status code the standard prescribes (never as an exception), and
every message the instance logs is kept with its status and category in `Instance.messages`.

    fmu = unzip(archive, directory)            # the archive extracted, its modelDescription read
    with Instance(fmu, name="a") as f:         # fmi2Instantiate / fmi3InstantiateCoSimulation
        f.set(["q[1]"], [1.0])                 # by name (the type from the modelDescription) ...
        f.set_vr("Float64", [vr], [1.0])       # ... or by value reference, also with bad arguments
        f.init()                               # enter (after fmi2SetupExperiment) and exit initialization
        f.do_step(0.0, 1e-4)
        f.real(["tau[1]"])                     # get, asserting OK

Variable types are spelled as in FMI 3.0 (Float64, Int32, Boolean) for both versions, an enumeration by the
functions that access it: Int32 (fmi2GetInteger) in FMI 2.0, Int64 (fmi3GetInt64) in FMI 3.0.
"""

from __future__ import annotations

import ctypes as ct
import itertools
import platform
import zipfile
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, Callable

from fmpy import read_model_description

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
FMI2_MODEL_EXCHANGE, FMI2_CO_SIMULATION = 0, 1  # fmi2Type

TYPES = {
    "Real": "Float64",
    "Float64": "Float64",
    "Integer": "Int32",
    "Int32": "Int32",
    "Int64": "Int64",  # the integer-coded twin's FMI 3.0 law, anti_windup, discretisation
    "Boolean": "Boolean",
}
ENUMERATION_ACCESS = {2: "Int32", 3: "Int64"}  # the get/set functions of an Enumeration, by FMI version


def access_type(fmpy_type: str, fmi: int) -> str:
    """The driver's type of a variable fmpy reads as `fmpy_type`: that of the functions that get and set it."""
    return ENUMERATION_ACCESS[fmi] if fmpy_type == "Enumeration" else TYPES[fmpy_type]


# ---- the unzipped FMU -------------------------------------------------------------------


@dataclass(frozen=True)
class Var:
    """One model variable: name, value reference, FMI 3.0 type, kind and parsed start value.

    kind: independent, fixed or tunable (parameters), input, exact_output (initial="exact", e.g. the
    integral state z or the plant state) or calculated (an output computed from the inputs).
    """

    name: str
    vr: int
    type: str
    kind: str
    start: object


def _kind(v: Any) -> str:
    if v.causality == "independent":
        return "independent"
    if v.causality == "parameter":
        return "fixed" if v.variability == "fixed" else "tunable"
    if v.causality == "input":
        return "input"
    return "exact_output" if v.initial == "exact" else "calculated"


def _parse_start(t: str, s: object) -> object:
    if s is None:
        return None
    if t == "Float64" and len(str(s).split()) > 1:  # an FMI 3.0 array: its elements, row-major
        return tuple(float(x) for x in str(s).split())
    if t == "Float64":
        return float(str(s))
    if t in ("Int32", "Int64"):
        return int(str(s))
    return str(s).lower() in ("true", "1")


@dataclass(frozen=True)
class FMU:
    """An FMU archive extracted into `unzipdir`, with what its modelDescription.xml says."""

    archive: Path
    unzipdir: Path
    fmi: int
    identifier: str
    token: str  # FMI 2.0 guid, FMI 3.0 instantiationToken
    variables: tuple[Var, ...]
    md: Any = field(compare=False, repr=False)  # fmpy's ModelDescription, for what Var does not carry

    def by_type(self, t: str) -> list[Var]:
        return [v for v in self.variables if v.type == t]

    @cached_property
    def var(self) -> dict[str, Var]:
        return {v.name: v for v in self.variables}

    @property
    def binary(self) -> Path:
        """The shared library of this platform in binaries/ (FMI 2.0 and 3.0 name the platforms differently)."""
        machine = platform.machine().lower().replace("amd64", "x86_64")
        if self.fmi == 2:
            name = {"x86_64": "linux64", "i686": "linux32"}.get(machine, f"{machine}-linux")
        else:
            name = f"{machine}-linux"
        return self.unzipdir / "binaries" / name / f"{self.identifier}.so"


def unzip(archive: str | Path, dest: str | Path) -> FMU:
    """Extract the FMU `archive` into directory `dest` and read its modelDescription.xml."""
    archive, dest = Path(archive), Path(dest)
    md = read_model_description(str(archive))
    with zipfile.ZipFile(archive) as z:
        z.extractall(dest)
    fmi = int(md.fmiVersion.split(".")[0])
    variables = tuple(
        Var(v.name, int(v.valueReference), t, _kind(v), _parse_start(t, v.start))
        for v in md.modelVariables
        if v.type != "Clock"  # a clocked variant's sample clock: no getter or setter of a value type
        for t in [access_type(v.type, fmi)]
    )
    token = md.guid if fmi == 2 else md.instantiationToken
    return FMU(archive, dest, fmi, md.coSimulation.modelIdentifier, token, variables, md)


# ---- the binary ----------------------------------------------------------------------------

_vp, _sz, _d, _i, _b, _s = ct.c_void_p, ct.c_size_t, ct.c_double, ct.c_int, ct.c_bool, ct.c_char_p

FMI2_LOGGER = ct.CFUNCTYPE(None, _vp, _s, _i, _s, _s)  # variadic in C; the FMUs pass no arguments
FMI2_ALLOCATE = ct.CFUNCTYPE(_vp, _sz, _sz)
FMI2_FREE = ct.CFUNCTYPE(None, _vp)
FMI2_STEP_FINISHED = ct.CFUNCTYPE(None, _vp, _i)
FMI3_LOG_MESSAGE = ct.CFUNCTYPE(None, _vp, _i, _s, _s)


class _Fmi2Callbacks(ct.Structure):
    _fields_ = [
        ("logger", FMI2_LOGGER),
        ("allocateMemory", FMI2_ALLOCATE),
        ("freeMemory", FMI2_FREE),
        ("stepFinished", FMI2_STEP_FINISHED),
        ("componentEnvironment", _vp),
    ]


_LIBC = ct.CDLL(None)
_CALLOC = FMI2_ALLOCATE(ct.cast(_LIBC.calloc, _vp).value)
_FREE = FMI2_FREE(ct.cast(_LIBC.free, _vp).value)

_GET_SET2 = (_i, [_vp, _vp, _sz, _vp])  # component, vr[], nvr, value[]
_GET_SET3 = (_i, [_vp, _vp, _sz, _vp, _sz])  # component, vr[], nvr, value[], nValues
_PROTOTYPES: dict[int, dict[str, tuple[Any, list[Any]]]] = {
    2: {
        "fmi2Instantiate": (_vp, [_s, _i, _s, _s, _vp, _i, _i]),
        "fmi2FreeInstance": (None, [_vp]),
        "fmi2SetDebugLogging": (_i, [_vp, _i, _sz, _vp]),
        "fmi2SetupExperiment": (_i, [_vp, _i, _d, _d, _i, _d]),
        "fmi2EnterInitializationMode": (_i, [_vp]),
        "fmi2ExitInitializationMode": (_i, [_vp]),
        "fmi2Terminate": (_i, [_vp]),
        "fmi2Reset": (_i, [_vp]),
        **{f"fmi2{op}{t}": _GET_SET2 for op in ("Get", "Set") for t in ("Real", "Integer", "Boolean")},
        "fmi2DoStep": (_i, [_vp, _d, _d, _i]),
        "fmi2GetFMUstate": (_i, [_vp, _vp]),
        "fmi2SetFMUstate": (_i, [_vp, _vp]),
        "fmi2FreeFMUstate": (_i, [_vp, _vp]),
        "fmi2SerializedFMUstateSize": (_i, [_vp, _vp, _vp]),
        "fmi2SerializeFMUstate": (_i, [_vp, _vp, _vp, _sz]),
        "fmi2DeSerializeFMUstate": (_i, [_vp, _vp, _sz, _vp]),
    },
    3: {
        "fmi3InstantiateCoSimulation": (_vp, [_s, _s, _s, _b, _b, _b, _b, _vp, _sz, _vp, FMI3_LOG_MESSAGE, _vp]),
        "fmi3FreeInstance": (None, [_vp]),
        "fmi3SetDebugLogging": (_i, [_vp, _b, _sz, _vp]),
        "fmi3EnterInitializationMode": (_i, [_vp, _b, _d, _d, _b, _d]),
        "fmi3ExitInitializationMode": (_i, [_vp]),
        "fmi3Terminate": (_i, [_vp]),
        "fmi3Reset": (_i, [_vp]),
        **{f"fmi3{op}{t}": _GET_SET3 for op in ("Get", "Set") for t in ("Float64", "Int32", "Int64", "Boolean")},
        "fmi3DoStep": (_i, [_vp, _d, _d, _b, _vp, _vp, _vp, _vp]),
        "fmi3GetFMUState": (_i, [_vp, _vp]),
        "fmi3SetFMUState": (_i, [_vp, _vp]),
        "fmi3FreeFMUState": (_i, [_vp, _vp]),
        "fmi3SerializedFMUStateSize": (_i, [_vp, _vp, _vp]),
        "fmi3SerializeFMUState": (_i, [_vp, _vp, _vp, _sz]),
        "fmi3DeserializeFMUState": (_i, [_vp, _vp, _sz, _vp]),
    },
}
# the functions whose names differ between the versions beyond the fmi2/fmi3 prefix
_NAMES = {
    2: {
        "GetFMUState": "GetFMUstate",
        "SetFMUState": "SetFMUstate",
        "FreeFMUState": "FreeFMUstate",
        "SerializedFMUStateSize": "SerializedFMUstateSize",
        "SerializeFMUState": "SerializeFMUstate",
        "DeserializeFMUState": "DeSerializeFMUstate",
        "GetFloat64": "GetReal",
        "SetFloat64": "SetReal",
        "GetInt32": "GetInteger",
        "SetInt32": "SetInteger",
    },
    3: {},
}


class _Library:
    """The loaded binary with the FMI functions of its version, prototyped once."""

    def __init__(self, path: Path, fmi: int) -> None:
        self.dll = ct.CDLL(str(path), mode=ct.RTLD_LOCAL)
        self.fmi = fmi
        self.functions: dict[str, Callable[..., Any]] = {}
        for name, (restype, argtypes) in _PROTOTYPES[fmi].items():
            f = self.dll[name]
            f.restype, f.argtypes = restype, argtypes
            self.functions[name] = f

    def __getitem__(self, name: str) -> Callable[..., Any]:
        """An FMI function by its FMI 3.0 name without the prefix, e.g. "GetFloat64", "DeserializeFMUState"."""
        return self.functions[f"fmi{self.fmi}{_NAMES[self.fmi].get(name, name)}"]


_LIBRARIES: dict[Path, _Library] = {}


def library(fmu: FMU) -> _Library:
    """The binary of `fmu`, loaded once per path (every instance of one unzipped FMU shares it)."""
    path = fmu.binary.resolve()
    if path not in _LIBRARIES:
        _LIBRARIES[path] = _Library(path, fmu.fmi)
    return _LIBRARIES[path]


# ---- one instance ----------------------------------------------------------------------------

_ENVIRONMENTS = itertools.count(1)


class Instance:
    """One co-simulation instance; every call returns its FMI status code.

    `messages` holds what the instance logged, as (status, category, message). `c` is the
    instance pointer, None when instantiation was refused (the reason is then in `messages`).
    Nothing here asserts anything about the FMU, except where a method says so.
    """

    def __init__(
        self,
        fmu: FMU,
        name: str = "inst",
        logging_on: bool = False,
        token: str | None = None,
        fmi2_type: int = FMI2_CO_SIMULATION,
        event_mode: bool = False,
    ) -> None:
        self.fmu = fmu
        self.fmi = fmu.fmi
        self.md = fmu.md
        self.vr = {v.name: v.vr for v in fmu.variables}
        self.var = fmu.var
        self.lib = library(fmu)
        self.env = next(_ENVIRONMENTS)  # the instance environment passed to the FMU
        self.messages: list[tuple[int, str, str]] = []
        self.names: list[str] = []  # the instance name each FMI 2.0 logger call carried
        tok = (fmu.token if token is None else token).encode()
        self.c: int | None
        if self.fmi == 2:
            self._logger = FMI2_LOGGER(self._log2)
            self._callbacks = _Fmi2Callbacks(self._logger, _CALLOC, _FREE, FMI2_STEP_FINISHED(), self.env)
            uri = (fmu.unzipdir / "resources").resolve().as_uri().encode()
            self.c = self.lib.functions["fmi2Instantiate"](
                name.encode(), fmi2_type, tok, uri, ct.byref(self._callbacks), False, logging_on
            )
        else:
            self._logger = FMI3_LOG_MESSAGE(self._log3)
            resources = (str(fmu.unzipdir.resolve()) + "/resources/").encode()
            self.c = self.lib.functions["fmi3InstantiateCoSimulation"](
                name.encode(),
                tok,
                resources,
                False,
                logging_on,
                event_mode,
                False,
                None,
                0,
                self.env,
                self._logger,
                None,
            )

    # -- logging
    def _log2(self, env: object, name: bytes, status: int, category: bytes, message: bytes) -> None:
        # an FMI 2.0 message is a printf format: the FMUs escape a literal % as %% and pass no arguments
        text = (message or b"").decode(errors="replace").replace("%%", "%")
        self.names.append((name or b"").decode(errors="replace"))
        self.messages.append((int(status), (category or b"").decode(errors="replace"), text))

    def _log3(self, env: object, status: int, category: bytes, message: bytes) -> None:
        self.messages.append(
            (int(status), (category or b"").decode(errors="replace"), (message or b"").decode(errors="replace"))
        )

    def text(self) -> str:
        """Every message logged so far, joined."""
        return self.since(0)

    def since(self, n0: int) -> str:
        """The messages logged after the first n0, joined."""
        return " | ".join(m for _, _, m in self.messages[n0:])

    def errors(self) -> list[str]:
        """The messages logged with status Error or worse."""
        return [m for s, _, m in self.messages if s >= ERROR]

    def fn(self, name: str, *argtypes: object) -> Callable[..., int]:
        """Any exported function, e.g. one the driver does not wrap: argtypes after the instance pointer."""
        f = self.lib.dll[name]  # a new function object: the prototyped ones keep their argtypes
        f.argtypes = [_vp, *argtypes]
        f.restype = ct.c_int
        return f

    # -- mode changes
    def debug_logging(self, on: bool, categories: list[str]) -> int:
        arr = (ct.c_char_p * max(len(categories), 1))(*(c.encode() for c in categories))
        return self.lib["SetDebugLogging"](self.c, on, len(categories), arr if categories else None)

    def setup(self, start: float) -> int:
        """fmi2SetupExperiment(start time `start`, no tolerance, no stop time); FMI 2.0 only."""
        return self.lib.functions["fmi2SetupExperiment"](self.c, False, 0.0, start, False, 0.0)

    def enter_initialization_mode(self, start: float) -> int:
        """The bare call: fmi2EnterInitializationMode (`start` unused) or fmi3EnterInitializationMode(start)."""
        if self.fmi == 2:
            return self.lib.functions["fmi2EnterInitializationMode"](self.c)
        return self.lib.functions["fmi3EnterInitializationMode"](self.c, False, 0.0, start, False, 0.0)

    def enter_init(self, t0: float = 0.0) -> int:
        """Into initialization mode with start time t0 (FMI 2.0: fmi2SetupExperiment first)."""
        if self.fmi == 2:
            return self.setup(t0) or self.enter_initialization_mode(t0)
        return self.enter_initialization_mode(t0)

    def exit_init(self) -> int:
        return self.lib["ExitInitializationMode"](self.c)

    def init(self, t0: float = 0.0) -> None:
        """Enter and exit initialization mode, asserting OK."""
        assert self.enter_init(t0) == OK, self.text()
        assert self.exit_init() == OK, self.text()

    def do_step(self, t: float, h: float, null_outputs: bool = False) -> int:
        """doStep(t, h), no rollback requested. FMI 3.0 with `null_outputs` passes NULL for the four outputs;
        on OK it asserts that no event, termination or early return is asked for and that
        lastSuccessfulTime is the FMU's time."""
        if self.fmi == 2:
            return self.lib.functions["fmi2DoStep"](self.c, t, h, True)
        out = [ct.c_bool(), ct.c_bool(), ct.c_bool(), ct.c_double()]
        args = [None] * 4 if null_outputs else [ct.byref(o) for o in out]
        status = self.lib.functions["fmi3DoStep"](self.c, t, h, True, *args)
        if status == OK and not null_outputs:
            assert not out[0].value and not out[1].value and not out[2].value, "doStep asked for events/termination"
            assert out[3].value == self.time_now(), "lastSuccessfulTime is not the FMU's time"
        return status

    def time_now(self) -> float:
        """The FMU's time (the independent variable), asserting OK."""
        (time,) = [v for v in self.fmu.variables if v.kind == "independent"]
        status, (t,) = self.get_vr("Float64", [time.vr])
        assert status == OK, self.text()
        return float(t)

    def terminate(self) -> int:
        return self.lib["Terminate"](self.c)

    def reset(self) -> int:
        return self.lib["Reset"](self.c)

    def free(self) -> None:
        """fmiFreeInstance (once; a refused instantiation has nothing to free)."""
        if self.c:
            self.lib["FreeInstance"](self.c)
        self.c = None

    def __enter__(self) -> Instance:
        assert self.c, f"instantiation failed: {self.messages}"
        return self

    def __exit__(self, *exc: object) -> None:
        self.free()

    # -- variables
    def _ctype(self, t: str) -> Any:
        if t == "Boolean":
            return ct.c_int if self.fmi == 2 else ct.c_bool
        return {"Float64": ct.c_double, "Int32": ct.c_int32, "Int64": ct.c_int64}[t]

    def get_vr(
        self, t: str, vrs: list[int], n_values: int | None = None, null_values: bool = False, fill: object = None
    ) -> tuple[int, list]:
        """Get of type t by value reference; FMI 3.0 passes nValues = `n_values` (default: len(vrs));
        `null_values` passes NULL as the value array; otherwise its elements are `fill` before the call (default
        0). The values are those of the array after the call."""
        n = len(vrs)
        vr_arr = (ct.c_uint * max(1, n))(*vrs)
        size = max(1, n, n_values or 0) + 1  # one spare element
        vals = (self._ctype(t) * size)(*([] if fill is None else [fill] * size))
        arg = None if null_values else vals
        f = self.lib[f"Get{t}"]
        if self.fmi == 2:
            status = f(self.c, vr_arr, n, arg)
        else:
            status = f(self.c, vr_arr, n, arg, n if n_values is None else n_values)
        return status, [bool(x) if t == "Boolean" else x for x in vals[:n]]

    def set_vr(
        self, t: str, vrs: list[int], values: list, n_values: int | None = None, null_values: bool = False
    ) -> int:
        """Set of type t by value reference (arguments as for get_vr)."""
        n = len(vrs)
        vr_arr = (ct.c_uint * max(1, n))(*vrs)
        vals = (self._ctype(t) * (max(1, n, n_values or 0) + 1))(*values)
        arg = None if null_values else vals
        f = self.lib[f"Set{t}"]
        if self.fmi == 2:
            return f(self.c, vr_arr, n, arg)
        return f(self.c, vr_arr, n, arg, n if n_values is None else n_values)

    def get(self, names: list[str], t: str | None = None) -> tuple[int, list]:
        """Get by name; the type is the first variable's (or `t`, e.g. a wrong one on purpose)."""
        return self.get_vr(t or self.var[names[0]].type, [self.vr[n] for n in names])

    def set(self, names: list[str], values: list, t: str | None = None) -> int:
        """Set by name; the type is the first variable's (or `t`, e.g. a wrong one on purpose)."""
        return self.set_vr(t or self.var[names[0]].type, [self.vr[n] for n in names], values)

    def real(self, names: list[str]) -> list[float]:
        """Get Float64 values by name, asserting OK."""
        status, vals = self.get(names, "Float64")
        assert status == OK, self.text()
        return vals

    # -- FMU state
    def get_state(self, state: ct.c_void_p | None = None, null: bool = False) -> tuple[int, ct.c_void_p]:
        """GetFMUState into `state` (a new pointer, or one returned before to be overwritten);
        `null` passes NULL as the pointer to the state."""
        s = state if state is not None else ct.c_void_p()
        return self.lib["GetFMUState"](self.c, None if null else ct.byref(s)), s

    def set_state(self, s: ct.c_void_p) -> int:
        return self.lib["SetFMUState"](self.c, s)

    def free_state(self, s: ct.c_void_p) -> int:
        """FreeFMUState; on OK it asserts that the pointer was set to NULL."""
        status = self.lib["FreeFMUState"](self.c, ct.byref(s))
        if status == OK:
            assert not s.value, "FreeFMUState did not set the state pointer to NULL"
        return status

    def serialize(self, s: ct.c_void_p) -> tuple[int, bytes]:
        """SerializedFMUStateSize, then SerializeFMUState into a buffer of that size."""
        size = ct.c_size_t()
        status = self.lib["SerializedFMUStateSize"](self.c, s, ct.byref(size))
        if status != OK:
            return status, b""
        buf = ct.create_string_buffer(size.value)
        status = self.lib["SerializeFMUState"](self.c, s, buf, size.value)
        return status, buf.raw

    def deserialize(self, data: bytes, into: ct.c_void_p | None = None) -> tuple[int, ct.c_void_p]:
        """DeserializeFMUState of `data` into a new state (or into `into`, one returned before)."""
        s = into if into is not None else ct.c_void_p()
        buf = ct.create_string_buffer(data, len(data)) if data else ct.create_string_buffer(1)
        return self.lib["DeserializeFMUState"](self.c, buf, len(data), ct.byref(s)), s

    def fingerprint(self) -> bytes:
        """The instance's serialized FMU state (allowed in every state): its whole memory, for independence checks."""
        status, s = self.get_state()
        assert status == OK, "GetFMUState failed on a bystander instance"
        status, data = self.serialize(s)
        assert status == OK
        assert self.free_state(s) == OK
        return data


# ---- the project's four FMUs -------------------------------------------------------------------

ALL = [(m, v) for m in ("controller", "plant") for v in (2, 3)]  # (model, FMI version)
IDS = [f"{m}-fmi{v}" for m, v in ALL]
TS = 1e-4  # the paper's sample time (s)
