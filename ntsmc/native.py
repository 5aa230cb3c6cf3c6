"""ctypes binding of the C core in fmu_src/core (the code inside the FMUs).

Two uses: the native closed-loop engine (`closed_loop`, the sampled-data loop
of docs/equations.md at C speed, for every plant of ntsmc.plants) and pointwise access to the C laws
(`surface`, `control`, `arm_accel`, `integral_update`, `check_params`) so that
tests and the verification suite can compare the C implementation with the
independent Python one in ntsmc.laws.

Parameters use the registry's keys (ntsmc.registry: beta1, beta2, alpha, lambda,
k1, k2, eps_guard, eta, boundary_layer, beta, eta1, eta2, gamma, phi); per-joint
gains take a scalar (both joints) or one value per joint; what is not given takes
the C core's defaults (Table 1; NTSMC η = 15, boundary layer 0.05).
The laws take any joint count n, 1 <= n <= NMAX (`law_params(..., n=n)`; the vectors
then have n entries, M0 is n×n); the arm, its RK4 and its compiled closed loop are the
two-joint case, the servo and the chain run the core's plant loop.
The shared library is built on first use by `ntsmc.build.ensure_built`;
the environment variable NTSMC_CORE_LIB, when set, names a shared library
to load instead (a sanitizer or debug build of the same sources).
"""

from __future__ import annotations

import ctypes as ct
import os
import threading
import weakref
from dataclasses import dataclass
from functools import lru_cache
from typing import Callable, Mapping, Sequence, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ntsmc.build import ensure_built
from ntsmc.errors import BuildError, Diverged
from ntsmc.plants import ArmParams, ChainParams, Params, ServoParams, kind_of
from ntsmc.references import SineReference
from ntsmc.registry import (
    DISTURBANCE_AMPLITUDE,
    DISTURBANCE_FREQUENCY,
    GAINS,
    LAW_IDS,
    N_JOINTS,
    N_MAX_PLANT,
    SURFACE_GAINS,
    Law,
    get_law,
    law_gains,
)
from ntsmc.result import SimulationResult

Array = NDArray[np.float64]
N = N_JOINTS  # NTSMC_N: the two-link arm's joints (the arm, the closed loop)
NMAX = 8  # NTSMC_NMAX: the laws take any joint count 1 <= n <= NMAX
PLANT_NMAX = N_MAX_PLANT  # NTSMC_PLANT_N_MAX: the longest chain

_Vec = ct.c_double * N
_VecMax = ct.c_double * NMAX


def _gain_field(key: str) -> tuple[str, type]:
    """The C field of a gain of ntsmc_law_params: double[NMAX] per joint, an int code for a choice, else double."""
    p = GAINS[key]
    return (key, _VecMax if p.shape == "joint" else ct.c_int if p.choices else ct.c_double)


class LawParamsC(ct.Structure):
    """ntsmc_law_params of ntsmc_core.h: law, n, then the gains in the registry's order (NTSMC_LAW_GAINS)."""

    _fields_ = [("law", ct.c_int), ("n", ct.c_int), *(_gain_field(k) for k in GAINS)]


class ArmParamsC(ct.Structure):
    """ntsmc_arm_params."""

    _fields_ = [("m1", ct.c_double), ("m2", ct.c_double), ("l1", ct.c_double), ("l2", ct.c_double), ("g", ct.c_double)]


class ReferenceC(ct.Structure):
    """ntsmc_reference."""

    _fields_ = [
        ("n", ct.c_int),
        ("offset", _VecMax),
        ("amplitude", _VecMax),
        ("omega", ct.c_double),
        ("phase", _VecMax),
    ]


class Terms49C(ct.Structure):
    """ntsmc_terms49: (49) switched and scaled."""

    _fields_ = [
        ("friction", ct.c_int),
        ("disturbance", ct.c_int),
        ("friction_scale", ct.c_double),
        ("disturbance_amplitude", ct.c_double),
        ("disturbance_frequency", ct.c_double),
    ]


class LoopConfigC(ct.Structure):
    """ntsmc_loop_config."""

    _fields_ = [
        ("law", LawParamsC),
        ("plant", ArmParamsC),
        ("nominal", ArmParamsC),
        ("terms", Terms49C),
        ("ref", ReferenceC),
        ("q0", _Vec),
        ("qdot0", _Vec),
        ("Ts", ct.c_double),
        ("n_sub", ct.c_int),
    ]


_P = ct.POINTER(ct.c_double)
_MSG_LEN = 512


@lru_cache(maxsize=1)
def _lib() -> ct.CDLL:
    path = os.environ.get("NTSMC_CORE_LIB")
    if not path:
        path = str(ensure_built().core_lib)
    lib = ct.CDLL(path)
    sigs = {
        "ntsmc_law_params_default": (None, [ct.POINTER(LawParamsC)]),
        "ntsmc_arm_params_default": (None, [ct.POINTER(ArmParamsC)]),
        "ntsmc_law_params_check": (ct.c_int, [ct.POINTER(LawParamsC), ct.c_char_p, ct.c_size_t]),
        "ntsmc_arm_params_check": (ct.c_int, [ct.POINTER(ArmParamsC), ct.c_char_p, ct.c_size_t]),
        "ntsmc_loop_config_check": (ct.c_int, [ct.POINTER(LoopConfigC), ct.c_char_p, ct.c_size_t]),
        "ntsmc_reference_eval": (None, [ct.POINTER(ReferenceC), ct.c_double, _P, _P, _P]),
        "ntsmc_surface": (None, [ct.POINTER(LawParamsC), ct.c_double, _P, _P, _P, _P]),
        "ntsmc_arm_terms": (None, [ct.POINTER(ArmParamsC), _P, _P, _P, _P, _P]),
        "ntsmc_control": (ct.c_int, [ct.POINTER(LawParamsC), ct.c_double, _P, _P, _P, _P, _P, _P, _P, _P, _P, _P]),
        "ntsmc_integral_update": (None, [ct.POINTER(LawParamsC), ct.c_double, _P, _P]),
        "ntsmc_nominal_check": (ct.c_int, [ct.c_int, _P, ct.c_char_p, ct.c_size_t]),
        "ntsmc_act_implicit_st": (
            ct.c_double,
            [ct.c_double, ct.c_double, ct.c_double, ct.c_double, ct.c_double, _P, _P],
        ),
        "ntsmc_control_step": (
            ct.c_int,
            [ct.POINTER(LawParamsC), ct.c_double, ct.c_double, _P, _P, _P, _P, _P, _P, _P, _P, _P, _P, _P],
        ),
        "ntsmc_terms49_check": (ct.c_int, [ct.POINTER(Terms49C), ct.c_char_p, ct.c_size_t]),
        "ntsmc_arm_accel": (None, [ct.POINTER(ArmParamsC), ct.POINTER(Terms49C), ct.c_double, _P, _P, _P, _P]),
        "ntsmc_arm_rk4": (
            ct.c_int,
            [ct.POINTER(ArmParamsC), ct.POINTER(Terms49C), ct.c_double, ct.c_double, ct.c_int, _P, _P],
        ),
        "ntsmc_closed_loop": (ct.c_int, [ct.POINTER(LoopConfigC), ct.c_size_t, _P, _P, _P, _P, _P, _P, _P, _P]),
    }
    for name, (res, args) in sigs.items():
        fn = getattr(lib, name)
        fn.restype = res
        fn.argtypes = args
    check_layouts(lib)
    return lib


class _FieldLayoutC(ct.Structure):
    """ntsmc_field_layout of ntsmc_core.h."""

    _fields_ = [("name", ct.c_char_p), ("offset", ct.c_size_t), ("size", ct.c_size_t)]


class _StructLayoutC(ct.Structure):
    """ntsmc_struct_layout of ntsmc_core.h."""

    _fields_ = [
        ("name", ct.c_char_p),
        ("size", ct.c_size_t),
        ("n_fields", ct.c_size_t),
        ("fields", ct.POINTER(_FieldLayoutC)),
    ]


def c_layouts(lib: ct.CDLL) -> dict[str, tuple[int, list[tuple[str, int, int]]]]:
    """The layouts the library reports (ntsmc_struct_layouts): C type name → (size, [(field, offset, size)])."""
    fn = lib.ntsmc_struct_layouts
    fn.restype = ct.POINTER(_StructLayoutC)
    fn.argtypes = [ct.POINTER(ct.c_size_t)]
    count = ct.c_size_t()
    table = fn(ct.byref(count))
    out: dict[str, tuple[int, list[tuple[str, int, int]]]] = {}
    for i in range(count.value):
        s = table[i]
        fields = [(f.name.decode(), int(f.offset), int(f.size)) for f in (s.fields[j] for j in range(s.n_fields))]
        out[s.name.decode()] = (int(s.size), fields)
    return out


def ctypes_structs() -> dict[str, type[ct.Structure]]:
    """The ctypes mirror of each C struct the binding passes, by C type name."""
    return {
        "ntsmc_law_params": LawParamsC,
        "ntsmc_arm_params": ArmParamsC,
        "ntsmc_reference": ReferenceC,
        "ntsmc_terms49": Terms49C,
        "ntsmc_loop_config": LoopConfigC,
        "ntsmc_servo_params": ServoParamsC,
        "ntsmc_chain_params": ChainParamsC,
        "ntsmc_plant_loop_config": PlantLoopConfigC,
    }


def layout_mismatch(
    c_name: str, c_layout: tuple[int, list[tuple[str, int, int]]], struct: type[ct.Structure]
) -> str | None:
    """Why the ctypes struct differs from the C layout (the first field that does, or the size), or None."""
    size, fields = c_layout
    mine = [(name, getattr(struct, name).offset, getattr(struct, name).size) for name, *_ in struct._fields_]
    for k in range(max(len(fields), len(mine))):
        c = fields[k] if k < len(fields) else None
        py = mine[k] if k < len(mine) else None
        if c != py:
            where = f"field {k + 1} of {c_name}"
            cs = f"C {c[0]} at offset {c[1]}, {c[2]} bytes" if c else "C has no such field"
            ps = f"ctypes {struct.__name__}.{py[0]} at offset {py[1]}, {py[2]} bytes" if py else "ctypes has none"
            return f"{where}: {cs}; {ps}"
    if ct.sizeof(struct) != size:
        return f"{c_name} is {size} bytes in C, {ct.sizeof(struct)} bytes as ctypes {struct.__name__}"
    return None


def check_layouts(lib: ct.CDLL, structs: Mapping[str, type[ct.Structure]] | None = None) -> None:
    """Check every ctypes struct against the layout the C library reports; BuildError naming the struct and field.

    A struct the library does not describe, or a C struct without a ctypes mirror, is a mismatch too.
    """
    c = c_layouts(lib)
    mine = dict(ctypes_structs() if structs is None else structs)
    missing = sorted(set(mine) ^ set(c))
    if missing:
        raise BuildError(f"the C core and ntsmc.native describe different structs: {', '.join(missing)}")
    for name, struct in mine.items():
        why = layout_mismatch(name, c[name], struct)
        if why:
            raise BuildError(f"the C core's struct layout differs from ntsmc.native's: {why}")


def load() -> None:
    """Load (building if needed) the C core now, e.g. in a worker before its first run."""
    _lib()


def core_loads() -> int:
    """How many times this process has loaded the C core: 1 once it is loaded (it stays loaded), 0 before."""
    return _lib.cache_info().misses


def core_library_path() -> str:
    """The file of the C core this process runs (loaded, and built if needed, now): the value of NTSMC_CORE_LIB
    that makes another process load the same library."""
    return str(_lib()._name)


def _ptr(a: Array) -> "ct._Pointer[ct.c_double]":
    return a.ctypes.data_as(_P)


def _vec(name: str, value: ArrayLike, size: int = N) -> Array:
    """A float64 vector of `size` entries (a scalar broadcasts); ValueError otherwise."""
    try:
        arr = np.atleast_1d(np.asarray(value, dtype=np.float64))
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number or a sequence of {size} numbers, got {value!r}") from None
    if arr.ndim != 1 or arr.size not in (1, size):
        raise ValueError(f"{name} must be a scalar or have {size} entries, got shape {arr.shape}")
    return np.ascontiguousarray(np.full(size, arr[0]) if arr.size == 1 else arr)


def _raise_check(rc: int, buf: ct.Array[ct.c_char]) -> None:
    if rc != 0:
        raise ValueError(buf.value.decode(errors="replace"))


ParamValue = Union[float, Sequence[float], Array]


def law_params(
    law: str | Law, params: Mapping[str, ParamValue] | None = None, *, keys: Sequence[str] | None = None, n: int = N
) -> LawParamsC:
    """The C parameter struct for `law` (a name or its registry Law) with `params` (registry keys) over the core's
    defaults, for n joints.

    The values are validated by the registry (ntsmc.registry.law_gains) and again by
    the C core's own check, which is the core's guarantee. Raises ValueError for an
    unknown law, a key the law does not take, a malformed value, or a value out of range.
    """
    spec = get_law(law)
    if keys is not None:  # a subset of the law's gains (the surface alone)
        bad = sorted(set(params or {}) - set(keys))
        if bad:
            raise ValueError(f"{', '.join(bad)} is not a surface parameter; they are {', '.join(keys)}")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= NMAX:
        raise ValueError(f"n = {n!r} is invalid: the joint count n must be an integer in 1..{NMAX}")
    gains = law_gains(spec, params, int(n))
    p = LawParamsC()
    _lib().ntsmc_law_params_default(ct.byref(p))
    p.law = spec.id
    p.n = int(n)
    for key, value in gains.items():
        if GAINS[key].shape == "joint":
            getattr(p, key)[: int(n)] = list(value)
        elif GAINS[key].choices:
            setattr(p, key, int(value))  # a choice: its code (ntsmc_actuator.h's enums)
        else:
            setattr(p, key, float(value))
    check_params(p)
    return p


def core_defaults() -> tuple[LawParamsC, ArmParamsC]:
    """The C core's own defaults (ntsmc_law_params_default, ntsmc_arm_params_default), to compare with the registry."""
    p, a = LawParamsC(), ArmParamsC()
    _lib().ntsmc_law_params_default(ct.byref(p))
    _lib().ntsmc_arm_params_default(ct.byref(a))
    return p, a


def check_params(p: LawParamsC) -> None:
    """Run the C core's parameter check; ValueError with its message if it refuses."""
    buf = ct.create_string_buffer(_MSG_LEN)
    _raise_check(_lib().ntsmc_law_params_check(ct.byref(p), buf, _MSG_LEN), buf)


def arm_params(a: ArmParams) -> ArmParamsC:
    """The C struct of an ArmParams, validated by the C check."""
    c = ArmParamsC(float(a.m1), float(a.m2), float(a.l1), float(a.l2), float(a.g))
    buf = ct.create_string_buffer(_MSG_LEN)
    _raise_check(_lib().ntsmc_arm_params_check(ct.byref(c), buf, _MSG_LEN), buf)
    return c


def reference_params(r: SineReference) -> ReferenceC:
    """The C struct of an n-joint SineReference (1 <= n <= NMAX)."""
    if not 1 <= r.n <= NMAX:
        raise ValueError(f"the C core takes 1..{NMAX} joints; the reference has {r.n}")
    c = ReferenceC()
    c.n = r.n
    c.offset[: r.n] = [float(x) for x in r.offset]
    c.amplitude[: r.n] = [float(x) for x in r.amplitude]
    c.phase[: r.n] = [float(x) for x in r.phase]
    c.omega = float(r.omega)
    return c


def _as_struct(law: str, params: Mapping[str, ParamValue] | LawParamsC | None) -> LawParamsC:
    if isinstance(params, LawParamsC):
        if params.law != LAW_IDS.get(law, -1):
            raise ValueError(f"the parameter struct is for law id {params.law}, not {law!r}")
        return params
    return law_params(law, params)


def surface(
    params: Mapping[str, ParamValue] | LawParamsC | None, t: float, eps: ArrayLike, deps: ArrayLike
) -> tuple[Array, Array]:
    """(s, A) of the surface (3) and (21), with the eps_guard rule, from the C core.

    params: the surface keys (beta1, beta2, alpha, lambda, eps_guard) or a struct.
    """
    p = params if isinstance(params, LawParamsC) else law_params("st-ntsmc", params, keys=SURFACE_GAINS)
    n = p.n
    e, de = _vec("eps", eps, n), _vec("deps", deps, n)
    s, A = np.empty(n), np.empty(n)
    _lib().ntsmc_surface(ct.byref(p), float(t), _ptr(e), _ptr(de), _ptr(s), _ptr(A))
    return s, A


def control(
    law: str,
    params: Mapping[str, ParamValue] | LawParamsC | None,
    t: float,
    q: ArrayLike,
    qdot: ArrayLike,
    qd: ArrayLike,
    qd_dot: ArrayLike,
    qd_ddot: ArrayLike,
    M0: ArrayLike,
    h0: ArrayLike,
    z: ArrayLike | None = None,
) -> tuple[Array, Array]:
    """(u, s) of the C law for the nominal model M0 (n×n), h0 = C0 + G0 of the struct's n joints.

    s is the law's own surface: (3) for (20)/(28), Yu's s for (52). z is the
    ST-NTSMC integral state (ignored by the others). ValueError with the C core's
    reason if M0 is refused (at every n: not finite, not symmetric, or not positive definite; ntsmc.linalg).
    """
    p = _as_struct(law, params)
    n = p.n
    M = np.ascontiguousarray(np.asarray(M0, dtype=np.float64).reshape(n * n))
    args = [_vec(k, v, n) for k, v in (("q", q), ("qdot", qdot), ("qd", qd), ("qd_dot", qd_dot), ("qd_ddot", qd_ddot))]
    h = _vec("h0", h0, n)
    zz = _vec("z", 0.0 if z is None else z, n)
    u, s = np.empty(n), np.empty(n)
    rc = _lib().ntsmc_control(
        ct.byref(p), float(t), *(_ptr(a) for a in args), _ptr(M), _ptr(h), _ptr(zz), _ptr(u), _ptr(s)
    )
    if rc != 0:
        raise ValueError(nominal_refusal(n, M))
    return u, s


def nominal_refusal(n: int, M0: ArrayLike) -> str:
    """The C core's reason for refusing the nominal inertia M0 (n×n), or '' if it accepts it."""
    M = np.ascontiguousarray(np.asarray(M0, dtype=np.float64).reshape(n * n))
    buf = ct.create_string_buffer(_MSG_LEN)
    if _lib().ntsmc_nominal_check(int(n), _ptr(M), buf, _MSG_LEN) == 0:
        return ""
    return buf.value.decode(errors="replace")


STATE_LEN = 3 * N + 1  # NTSMC_ACT_STATE_LEN: z, dhat, spred, primed (ntsmc_actuator.h)


def control_step(
    law: str,
    params: Mapping[str, ParamValue] | LawParamsC | None,
    Ts: float,
    t: float,
    q: ArrayLike,
    qdot: ArrayLike,
    qd: ArrayLike,
    qd_dot: ArrayLike,
    qd_ddot: ArrayLike,
    M0: ArrayLike,
    h0: ArrayLike,
    state: ArrayLike | None = None,
) -> tuple[Array, Array, Array]:
    """(τ, s, next state) of ntsmc_control_step: one sample with the actuator options (tau_max,
    anti_windup, discretisation). state: STATE_LEN values (z, δ̂, ŝ, primed), zeros if None."""
    p = _as_struct(law, params)
    M = np.ascontiguousarray(np.asarray(M0, dtype=np.float64).reshape(N * N))
    args = [_vec(n, v) for n, v in (("q", q), ("qdot", qdot), ("qd", qd), ("qd_dot", qd_dot), ("qd_ddot", qd_ddot))]
    h = _vec("h0", h0)
    st = np.zeros(STATE_LEN) if state is None else np.ascontiguousarray(np.asarray(state, dtype=np.float64))
    if st.shape != (STATE_LEN,):
        raise ValueError(f"state must be {STATE_LEN} values (z, dhat, spred, primed), got shape {st.shape}")
    u, s, nxt = np.empty(N), np.empty(N), np.empty(STATE_LEN)
    rc = _lib().ntsmc_control_step(
        ct.byref(p),
        float(Ts),
        float(t),
        *(_ptr(a) for a in args),
        _ptr(M),
        _ptr(h),
        _ptr(st),
        _ptr(u),
        _ptr(s),
        _ptr(nxt),
    )
    if rc != 0:
        raise ValueError(f"M0 must be invertible (b = M0^-1, Assumption 1), got {M.reshape(N, N).tolist()}")
    return u, s, nxt


def implicit_st(s: float, z: float, Ts: float, k1: float, k2: float) -> tuple[float, float, float]:
    """(ŝ, z⁺, ν) of the C core's implicit super-twisting step (I1)-(I4) of one joint."""
    shat, zp = ct.c_double(), ct.c_double()
    nu = _lib().ntsmc_act_implicit_st(float(s), float(z), float(Ts), float(k1), float(k2), ct.byref(shat), ct.byref(zp))
    return float(shat.value), float(zp.value), float(nu)


def integral_update(
    law: str, params: Mapping[str, ParamValue] | LawParamsC | None, Ts: float, s: ArrayLike, z: ArrayLike
) -> Array:
    """z_next of the C core: z − Ts k2 sign(s) for ST-NTSMC, z for the other laws."""
    p = _as_struct(law, params)
    zz = _vec("z", z, p.n).copy()
    _lib().ntsmc_integral_update(ct.byref(p), float(Ts), _ptr(_vec("s", s, p.n)), _ptr(zz))
    return zz


def arm_terms(a: ArmParams, q: ArrayLike, qdot: ArrayLike) -> tuple[Array, Array, Array]:
    """M (2×2), C, G of (48) from the C core."""
    M, C, G = np.empty(N * N), np.empty(N), np.empty(N)
    _lib().ntsmc_arm_terms(
        ct.byref(arm_params(a)), _ptr(_vec("q", q)), _ptr(_vec("qdot", qdot)), _ptr(M), _ptr(C), _ptr(G)
    )
    return M.reshape(N, N), C, G


def terms49(
    friction: bool = True,
    disturbance: bool = True,
    friction_scale: float = 1.0,
    disturbance_amplitude: float = DISTURBANCE_AMPLITUDE,
    disturbance_frequency: float = DISTURBANCE_FREQUENCY,
) -> Terms49C:
    """The C struct of (49) switched and scaled (ArmPlant's meaning); ValueError (the C check's message)."""
    e = Terms49C(
        int(bool(friction)),
        int(bool(disturbance)),
        float(friction_scale),
        float(disturbance_amplitude),
        float(disturbance_frequency),
    )
    buf = ct.create_string_buffer(_MSG_LEN)
    _raise_check(_lib().ntsmc_terms49_check(ct.byref(e), buf, _MSG_LEN), buf)
    return e


def arm_accel(
    a: ArmParams,
    friction: bool,
    disturbance: bool,
    t: float,
    q: ArrayLike,
    qdot: ArrayLike,
    tau: ArrayLike,
    **scales: float,
) -> Array:
    """q̈ of the true arm (47) with F, τ_d of (49) switched by the flags and scaled by `scales`
    (friction_scale, disturbance_amplitude, disturbance_frequency), from the C core."""
    out = np.empty(N)
    _lib().ntsmc_arm_accel(
        ct.byref(arm_params(a)),
        ct.byref(terms49(friction, disturbance, **scales)),
        float(t),
        _ptr(_vec("q", q)),
        _ptr(_vec("qdot", qdot)),
        _ptr(_vec("tau", tau)),
        _ptr(out),
    )
    return out


def reference_eval(r: SineReference, t: float) -> tuple[Array, Array, Array]:
    """(q_d, q̇_d, q̈_d) at t from the C core."""
    qd, vd, ad = np.empty(r.n), np.empty(r.n), np.empty(r.n)
    _lib().ntsmc_reference_eval(ct.byref(reference_params(r)), float(t), _ptr(qd), _ptr(vd), _ptr(ad))
    return qd, vd, ad


_OUT_KEYS = ("t", "q", "qdot", "e", "edot", "s", "u", "z")


class _ResultMemory:
    """Memory for closed-loop results, reused once the arrays of an earlier result are gone.

    A 10 s run's arrays are 12 MB; allocated afresh, every run page-faults them
    in again (the kernel hands out zeroed pages), which costs about a fifth of
    the loop itself. Each result is a set of views of one block `mem` kept here,
    reached through a per-result ndarray `token` that every view holds as its
    base: when the caller drops the last array of a result the token dies (its
    weak reference clears) and the block serves the next result. Holds at most
    `slots` blocks (memory that stays allocated after the results are freed).
    """

    def __init__(self, slots: int = 2) -> None:

        self._slots = slots
        self._lock = threading.Lock()
        # (block, weak reference to the token of the result using it; dead = free)
        self._blocks: list[tuple[Array, Callable[[], object]]] = []

    def views(self, rows: int) -> tuple[Array, dict[str, Array]]:
        """(token, arrays) of a result of `rows` rows (uninitialised): t (rows,), the others (rows, N),
        in the order of _OUT_KEYS, all views of the 1-d `token`.

        Every array starts on a 64-byte boundary (a cache line): packed end to end, a (rows, 2) array
        would start 8 bytes into a 16-byte row whenever rows is odd, and a quarter of its rows would
        straddle two cache lines, which slows the C loop's stores by a few per cent.
        """
        t_len, a_len = _aligned(rows), _aligned(rows * N)
        size = t_len + a_len * (len(_OUT_KEYS) - 1) + _ALIGN
        with self._lock:
            free = [i for i, (_, user) in enumerate(self._blocks) if user() is None]
            slot = next((i for i in free if self._blocks[i][0].size == size), None)
            if slot is not None:
                mem = self._blocks[slot][0]
            else:
                mem = np.empty(size)
                slot = len(self._blocks) if len(self._blocks) < self._slots else (free[0] if free else None)
                if slot == len(self._blocks):
                    self._blocks.append((mem, _dead))
            token = np.frombuffer(memoryview(mem), dtype=np.float64)
            if slot is not None:  # else every block is in use: this one lives and dies with its result
                self._blocks[slot] = (mem, weakref.ref(token))
        start = (-token.ctypes.data % (8 * _ALIGN)) // 8  # numpy's blocks are 8-byte aligned at least
        out = {"t": token[start : start + rows]}
        for j, key in enumerate(_OUT_KEYS[1:]):
            lo = start + t_len + a_len * j
            out[key] = token[lo : lo + rows * N].reshape(rows, N)
        return token, out


_ALIGN = 8  # doubles in a 64-byte cache line


def _aligned(count: int) -> int:
    """count rounded up to a whole number of cache lines of doubles."""
    return -(-count // _ALIGN) * _ALIGN


def _dead() -> None:
    return None


_RESULT_MEMORY = _ResultMemory()


def _rows_before(out: dict[str, Array], k: int, law: str, Ts: float) -> SimulationResult:
    """The first k rows of a closed loop's arrays as the SimulationResult a Diverged carries."""
    part = {key: out[key][:k] for key in ("q", "qdot", "e", "edot", "s", "z")}
    return SimulationResult(
        t=out["t"][:k],
        tau=out["u"][:k],
        **part,
        meta={"engine": "native", "law": law, "Ts": float(Ts), "T": (k - 1) * float(Ts)},
    )


def closed_loop(
    law: str,
    params: Mapping[str, ParamValue] | None,
    plant: Params,
    nominal: Params,
    reference: SineReference,
    q0: ArrayLike,
    qdot0: ArrayLike,
    Ts: float,
    n_sub: int,
    n_steps: int,
    **options: object,
) -> dict[str, Array]:
    """The sampled-data closed loop (docs/equations.md) of `law` and any plant of ntsmc.plants, in C.

    At t_k = k·Ts the law (20), (28)-(30) or (52) reads q, q̇ and the reference and computes u_k, s_k from
    z_k with the nominal model of `nominal` (M₀, h₀); z advances by forward Euler of (30); the true `plant`
    takes n_sub RK4 steps of Ts/n_sub with u_k held (the arm's τ_d at the stage times): the order of
    ntsmc.simulate.simulate, bit for bit. `options` switch the plant's unmodelled terms, as its
    ntsmc.plants.PlantKind names them (every plant's `friction`; the arm's `disturbance`, `friction_scale`,
    `disturbance_amplitude`, `disturbance_frequency` of (49)); what is not given takes the plant's default.

    `plant` and `nominal` are the parameters of one plant: ArmParams run the arm's compiled two-joint loop
    (ntsmc_closed_loop), ServoParams and ChainParams the loop of the other plants (ntsmc_plant_closed_loop).
    Returns arrays t (n_steps+1,) and q, qdot, e, edot, s, u, z (n_steps+1, n); row k is the state at t_k
    and the u, s, z computed there (the last row's u, s are computed, not applied). The arm's arrays are
    views of one block, which serves a later call again once all of them are gone.

    ValueError for invalid parameters (the C check's message); Diverged if the state stops being finite.
    """
    if not (isinstance(n_steps, (int, np.integer)) and n_steps >= 0):
        raise ValueError(f"n_steps must be an integer >= 0, got {n_steps!r}")
    if not (isinstance(n_sub, (int, np.integer)) and 1 <= n_sub <= 2**31 - 1):
        raise ValueError(f"n_sub must be an integer >= 1, got {n_sub!r}")
    kind = kind_of(plant)
    if kind_of(nominal) is not kind:
        raise ValueError(
            f"plant and nominal must be the parameters of one plant, got {type(plant).__name__} and "
            f"{type(nominal).__name__}"
        )
    opts = kind.check_options(options)
    inputs = _LoopInputs(law, params, reference, q0, qdot0, float(Ts), int(n_sub))
    if isinstance(plant, ArmParams) and isinstance(nominal, ArmParams):
        return _arm_loop(plant, nominal, opts, inputs, int(n_steps))
    return _plant_loop(plant, nominal, opts, inputs, int(n_steps))  # type: ignore[arg-type]


@dataclass(frozen=True)
class _LoopInputs:
    """What every closed loop takes besides its plant: the law and its gains, reference, initial state, timing."""

    law: str
    params: Mapping[str, ParamValue] | None
    reference: SineReference
    q0: ArrayLike
    qdot0: ArrayLike
    Ts: float
    n_sub: int

    def fill(self, cfg: "LoopConfigC | PlantLoopConfigC", n: int) -> None:
        """The fields every closed-loop configuration shares, for n joints."""
        cfg.law = law_params(self.law, self.params, n=n)
        cfg.ref = reference_params(self.reference)
        cfg.q0[:n] = _vec("q0", self.q0, n).tolist()
        cfg.qdot0[:n] = _vec("qdot0", self.qdot0, n).tolist()
        cfg.Ts = self.Ts
        cfg.n_sub = self.n_sub


def _arm_loop(
    plant: ArmParams, nominal: ArmParams, opts: Mapping[str, object], inputs: _LoopInputs, n_steps: int
) -> dict[str, Array]:
    """closed_loop on the arm (47)-(49): the C core's two-joint loop, into reused result memory."""
    cfg = LoopConfigC()
    cfg.plant = arm_params(plant)
    cfg.nominal = arm_params(nominal)
    cfg.terms = Terms49C(
        int(bool(opts["friction"])),
        int(bool(opts["disturbance"])),
        float(opts["friction_scale"]),  # type: ignore[arg-type]
        float(opts["disturbance_amplitude"]),  # type: ignore[arg-type]
        float(opts["disturbance_frequency"]),  # type: ignore[arg-type]
    )
    inputs.fill(cfg, N)
    law, Ts = inputs.law, inputs.Ts
    lib = _lib()
    buf = ct.create_string_buffer(_MSG_LEN)
    _raise_check(lib.ntsmc_loop_config_check(ct.byref(cfg), buf, _MSG_LEN), buf)
    rows = int(n_steps) + 1
    _, out = _RESULT_MEMORY.views(rows)  # views of one block: they keep its token alive
    ptrs = [_ptr(out[k]) for k in _OUT_KEYS]
    rc = lib.ntsmc_closed_loop(ct.byref(cfg), int(n_steps), *ptrs)
    if rc != 0:
        # The C loop writes t[k] once row k is complete. The loop is deterministic: run it again into a t marked
        # NaN (only on this failure path, so that a successful run never pays for the marking) to find the row.
        out["t"].fill(np.nan)
        lib.ntsmc_closed_loop(ct.byref(cfg), int(n_steps), *ptrs)
        # det M0 = l1² l2² m2 (m1 + m2 sin² q2) > 0 for every finite q: a singular M0 means the state diverged
        k = int(np.argmax(np.isnan(out["t"])))  # the row whose law failed: the rows before it are the loop's
        partial = _rows_before(out, k, law, Ts)
        raise Diverged(
            f"the closed loop diverged at t = {k * float(Ts):.6g} s (law {law}): the state stopped being "
            "finite, so the nominal M0 could no longer be inverted",
            k * float(Ts),
            partial,
        )
    # The RK4 update is x + increment, and an IEEE sum with a non-finite operand is non-finite: a state that stops
    # being finite stays so to the last row. So the last row of q and qdot decides; the row only on failure.
    if not (np.isfinite(out["q"][-1]).all() and np.isfinite(out["qdot"][-1]).all()):
        finite = np.isfinite(out["q"]).all(axis=1) & np.isfinite(out["qdot"]).all(axis=1)
        k = int(np.argmin(finite))  # the first row whose state is not finite: rows before it are the loop's
        partial = _rows_before(out, k, law, Ts)
        raise Diverged(f"the closed loop diverged at t = {out['t'][k]:.6g} s (law {law})", float(out["t"][k]), partial)
    return out


class ServoParamsC(ct.Structure):
    """ntsmc_servo_params of ntsmc_plants.h."""

    _fields_ = [(k, ct.c_double) for k in ("J_m", "N", "J_l", "b", "tau_c", "v_s", "m_l", "r", "g")]


_VecPlant = ct.c_double * PLANT_NMAX


class ChainParamsC(ct.Structure):
    """ntsmc_chain_params of ntsmc_plants.h."""

    _fields_ = [("n", ct.c_int), ("m", _VecPlant), ("l", _VecPlant), ("b", _VecPlant), ("g", ct.c_double)]


class PlantLoopConfigC(ct.Structure):
    """ntsmc_plant_loop_config of ntsmc_plant_loop.h."""

    _fields_ = [
        ("kind", ct.c_int),
        ("law", LawParamsC),
        ("servo", ServoParamsC),
        ("servo_nominal", ServoParamsC),
        ("chain", ChainParamsC),
        ("chain_nominal", ChainParamsC),
        ("friction", ct.c_int),
        ("ref", ReferenceC),
        ("q0", _VecPlant),
        ("qdot0", _VecPlant),
        ("Ts", ct.c_double),
        ("n_sub", ct.c_int),
    ]


_PLANT_SERVO, _PLANT_CHAIN = 1, 2


def _plant_lib() -> ct.CDLL:
    lib = _lib()
    if not getattr(lib, "_ntsmc_plant_sigs", False):
        lib.ntsmc_plant_loop_config_check.restype = ct.c_int
        lib.ntsmc_plant_loop_config_check.argtypes = [ct.POINTER(PlantLoopConfigC), ct.c_char_p, ct.c_size_t]
        lib.ntsmc_plant_closed_loop.restype = ct.c_int
        lib.ntsmc_plant_closed_loop.argtypes = [ct.POINTER(PlantLoopConfigC), ct.c_size_t, *([_P] * 8)]
        lib._ntsmc_plant_sigs = True
    return lib


def _servo_c(p: ServoParams) -> ServoParamsC:
    return ServoParamsC(*(float(getattr(p, k)) for k, _ in ServoParamsC._fields_))


def _chain_c(p: ChainParams) -> ChainParamsC:
    c = ChainParamsC()
    c.n = int(p.n)
    c.m[: p.n] = [float(x) for x in p.masses]
    c.l[: p.n] = [float(x) for x in p.lengths]
    c.b[: p.n] = [float(x) for x in p.friction]
    c.g = float(p.g)
    return c


def _plant_loop(
    plant: ServoParams | ChainParams,
    nominal: ServoParams | ChainParams,
    opts: Mapping[str, object],
    inputs: _LoopInputs,
    n_steps: int,
) -> dict[str, Array]:
    """closed_loop on the servo or the n-link chain (use-external-model semantics): ntsmc_plant_closed_loop."""
    cfg = PlantLoopConfigC()
    if isinstance(plant, ServoParams) and isinstance(nominal, ServoParams):
        cfg.kind, n = _PLANT_SERVO, 1
        cfg.servo, cfg.servo_nominal = _servo_c(plant), _servo_c(nominal)
        cfg.chain.n = cfg.chain_nominal.n = 1
    elif isinstance(plant, ChainParams) and isinstance(nominal, ChainParams):
        cfg.kind, n = _PLANT_CHAIN, int(plant.n)
        cfg.chain, cfg.chain_nominal = _chain_c(plant), _chain_c(nominal)
    else:
        raise ValueError("plant and nominal must both be ServoParams or both ChainParams")
    inputs.fill(cfg, n)
    law, Ts = inputs.law, inputs.Ts
    cfg.friction = int(bool(opts["friction"]))
    lib = _plant_lib()
    buf = ct.create_string_buffer(_MSG_LEN)
    _raise_check(lib.ntsmc_plant_loop_config_check(ct.byref(cfg), buf, _MSG_LEN), buf)
    rows = int(n_steps) + 1
    out = {"t": np.full(rows, np.nan)}
    for key in _OUT_KEYS[1:]:
        out[key] = np.empty((rows, n))
    rc = lib.ntsmc_plant_closed_loop(ct.byref(cfg), int(n_steps), *(_ptr(out[k]) for k in _OUT_KEYS))
    finite = np.isfinite(out["q"]).all(axis=1) & np.isfinite(out["qdot"]).all(axis=1) & ~np.isnan(out["t"])
    if rc != 0 or not finite.all():
        k = int(np.argmin(finite)) if not finite.all() else rows
        partial = _rows_before(out, k, law, Ts)
        raise Diverged(
            f"the closed loop diverged at t = {k * float(Ts):.6g} s (law {law}): the state stopped being finite",
            k * float(Ts),
            partial,
        )
    return out
