"""Stateful testing of the four FMUs (controller and plant, FMI 2.0 and FMI 3.0).

A hypothesis RuleBasedStateMachine drives up to three instances of one FMU
through random sequences of the co-simulation API, in legal and illegal
orders, with good and bad values: instantiate (also with a wrong token, an
empty name, the wrong interface type), setup / enter / exit initialization,
set and get of every variable (good values, out-of-range parameters,
NaN/inf, huge values, wrong types, unknown value references, batches with one
bad element, NULL arrays), doStep with varied step sizes and communication
points, get / set / free / serialize / deserialize of FMU states (also corrupt
buffers), reset, terminate and free.

A shadow model says, for every call, which status the standard prescribes in
the instance's current state: OK for a legal call; Error, with an error
message logged for that instance, for a call in the wrong state, on a
variable that may not be set there, or with an invalid argument. Invariants:

* no crash (the process survives every sequence; tests/test_memory.py runs
  the same kind of sequences under AddressSanitizer and valgrind);
* the prescribed status, and a logged reason for every Error;
* a refused call changes nothing (values, time, mode);
* every value read back is the one set (bit for bit), every output finite;
* an FMU state round trip (get/set, serialize/deserialize) restores every
  variable bit for bit, and the steps replayed from it are bit-identical;
* instances are independent: a call on one leaves the serialized state of
  every other instance byte-identical.

Huge finite inputs (1e300) may make the law overflow; then the FMU must
either compute finite outputs or refuse with Error and a log message naming
the non-finite result (or the singular M0), keeping its last finite outputs.
"""

from __future__ import annotations

import ctypes as ct
import math
import os
import shutil
import struct
import tempfile
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Callable

import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from hypothesis.stateful import Bundle, RuleBasedStateMachine, consumes, initialize, invariant, precondition, rule

from ntsmc.build import ensure_built

from fmi_driver import ERROR, FMI2_MODEL_EXCHANGE, FMU, OK, Instance, Var, unzip

MAX_INSTANCES = 3  # enough to see cross-talk, few enough to keep every rule cheap
# The FMUs accept a communication point within 1e-9·max(1, |t|) of their own time
# (cosimulation.c, TIME_TOLERANCE); a master accumulating t += h stays within
# ~100 ulps over a run, so "tiny" offsets are well inside and "wrong" well outside.
TIME_TOLERANCE = 1e-9
TIME_AGREEMENT = 1e-12  # FMU time vs the shadow's accumulated time, relative to max(1, |t|)


# ------------------------------------------------------------- variables
# Allowed ranges of the parameters (modelDescription.xml descriptions, ntsmc_core.c checks).
POSITIVE = {
    "beta1[1]",
    "beta1[2]",
    "beta2[1]",
    "beta2[2]",
    "lambda",
    "eps_guard",
    "k1[1]",
    "k1[2]",
    "k2[1]",
    "k2[2]",
    "eta[1]",
    "eta[2]",
    "boundary_layer",
    "beta[1]",
    "beta[2]",
    "eta1[1]",
    "eta1[2]",
    "eta2[1]",
    "eta2[2]",
    "m1",
    "m2",
    "l1",
    "l2",
    "h_max",
    "disturbance_frequency",
    "Ts",
}
# A torque limit: > 0 or +inf (no limit, the start value); the one kind of Float64 that may be infinite.
POSITIVE_OR_INF = {"tau_max[1]", "tau_max[2]"}
# The actuator choices (enumerations: Int32 access in FMI 2.0, Int64 in 3.0): anti_windup 0..1; discretisation
# 0..1, implicit (1) only for laws 0 and 1.
# The machine keeps discretisation explicit: the implicit scheme refuses a doStep of another size than
# Ts, which tests/test_actuator.py checks; here the steps are of every size.
CHOICES = {"anti_windup": (0, 1), "discretisation": (0, 1)}
OPEN_UNIT = {"alpha", "phi"}
ACCESS_TYPES = ("Float64", "Int32", "Int64", "Boolean")  # fmi_driver's: Int64 the FMI 3.0 enumerations
OPEN_1_2 = {"gamma"}
NON_NEGATIVE = {"g", "omega", "friction_scale", "disturbance_amplitude"}


def in_range(name: str, value: object) -> bool:
    """Whether a parameter value is inside its allowed range (every other variable: any finite value)."""
    if name == "law":
        return 0 <= int(value) <= 4
    if name in CHOICES:
        return CHOICES[name][0] <= int(value) <= CHOICES[name][1]
    if not isinstance(value, float):
        return True
    if name in POSITIVE_OR_INF:
        return value > 0
    if name in POSITIVE:
        return value > 0
    if name in OPEN_UNIT:
        return 0 < value < 1
    if name in OPEN_1_2:
        return 1 < value < 2
    if name in NON_NEGATIVE:
        return value >= 0
    return True


# tests/test_memory.py runs this module again on FMUs whose binaries are built with
# AddressSanitizer and UndefinedBehaviorSanitizer, found in this directory:
FMU_DIR_OVERRIDE = "NTSMC_STATEFUL_FMU_DIR"


@lru_cache(maxsize=None)
def fmu_file(model: str, fmi: int) -> FMU:
    override = os.environ.get(FMU_DIR_OVERRIDE)
    path = (Path(override) if override else ensure_built().fmu_dir) / f"ntsmc_{model}_fmi{fmi}.fmu"
    assert path.is_file(), f"{path} was not built: run `python -m ntsmc.build` and read its output"
    unzipdir = tempfile.mkdtemp(prefix=f"ntsmc-stateful-{model}{fmi}-")
    _TMPDIRS.append(unzipdir)
    return unzip(path, unzipdir)


_TMPDIRS: list[str] = []


@pytest.fixture(scope="module", autouse=True)
def _cleanup_unzipped():
    yield
    for d in _TMPDIRS:
        shutil.rmtree(d, ignore_errors=True)
    _TMPDIRS.clear()
    fmu_file.cache_clear()


# ------------------------------------------------------------- the shadow
READABLE = {"init", "step", "terminated"}
# What an output read or a doStep may refuse after huge values or an arbitrary external M0 (one the nominal
# inertia's rule refuses as singular, indefinite or not symmetric), with the words its message then holds
WILD_REASONS = ("non-finite", "singular", "not symmetric")
WILD_STEP_REASONS = (*WILD_REASONS, "too many")
SETTABLE = {"instantiated", "init", "step"}


@dataclass
class Shadow:
    """What the standard and the model description say the instance must look like."""

    f: FMU
    mode: str = "instantiated"
    time: float = 0.0
    values: dict[int, object] | None = None  # vr -> value; absent = not predictable; None = the start values
    wild: bool = False  # a huge value was set: outputs may overflow (then Error is allowed)

    def __post_init__(self) -> None:
        if self.values is None:
            self.restart()

    def restart(self) -> None:
        self.mode, self.time, self.wild = "instantiated", 0.0, False
        self.values = {v.vr: v.start for v in self.f.variables if v.kind not in ("calculated", "independent")}

    def copy(self) -> "Shadow":
        return Shadow(self.f, self.mode, self.time, dict(self.values), self.wild)

    def var(self, vr: int) -> Var:
        return next(v for v in self.f.variables if v.vr == vr)

    def params_valid(self) -> bool:
        for v in self.f.variables:
            if v.kind in ("fixed", "tunable") and v.vr in self.values and not in_range(v.name, self.values[v.vr]):
                return False
        by_name = {v.name: self.values.get(v.vr) for v in self.f.variables}
        if by_name.get("discretisation") == 1 and by_name.get("law") not in (0, 1):
            return False  # the implicit scheme is defined for ST-NTSMC and NTSMC sign only
        return True

    def settable(self, v: Var) -> bool:
        if self.mode not in SETTABLE or v.kind in ("independent", "calculated"):
            return False
        if v.kind in ("fixed", "exact_output"):
            return self.mode in ("instantiated", "init")
        return True


# -------------------------------------------------------------- strategies
def good_value(v: Var) -> st.SearchStrategy[object]:
    if v.type == "Boolean":
        return st.booleans()
    if v.type in ("Int32", "Int64"):
        if v.name == "discretisation":
            return st.just(0)
        return st.integers(*CHOICES[v.name]) if v.name in CHOICES else st.integers(0, 4)
    n = v.name
    if n == "eps_guard":
        return st.sampled_from([1e-12, 1e-9, 1e-6, 1e-3])
    if n == "h_max":
        return st.sampled_from([1e-5, 1e-4, 1e-3])
    if n in ("m1", "m2", "l1", "l2"):
        return st.floats(0.2, 5.0)
    if n in ("friction_scale", "disturbance_amplitude"):
        return st.floats(0.0, 3.0)  # (49) is 1 and 0.2 N·m; F grows with qdot, so keep it physical
    if n == "Ts":
        return st.sampled_from([1e-4, 1e-3])
    if n in POSITIVE_OR_INF:
        return st.one_of(st.just(math.inf), st.floats(0.5, 200.0))
    if n in POSITIVE:
        return st.floats(0.05, 50.0)
    if n in OPEN_UNIT:
        return st.floats(0.05, 0.95)
    if n in OPEN_1_2:
        return st.floats(1.05, 1.95)
    if n in NON_NEGATIVE:
        return st.floats(0.0, 20.0)
    if n.startswith("tau"):
        return st.floats(-100.0, 100.0)
    return st.floats(-10.0, 10.0)


def bad_range_value(v: Var) -> st.SearchStrategy[object] | None:
    n = v.name
    if n == "law":
        return st.sampled_from([-1, 5, 2**31 - 1])
    if n in CHOICES:
        return st.sampled_from([-1, CHOICES[n][1] + 1])
    if n in POSITIVE_OR_INF:
        return st.sampled_from([0.0, -1.0, -1e-300])
    if n in POSITIVE:
        return st.sampled_from([0.0, -1.0, -1e-300])
    if n in OPEN_UNIT:
        return st.sampled_from([0.0, 1.0, 1.5, -0.1])
    if n in OPEN_1_2:
        return st.sampled_from([1.0, 2.0, 0.5])
    if n in NON_NEGATIVE:
        return st.sampled_from([-1.0, -1e-300])
    return None


NON_FINITE = st.sampled_from([math.nan, math.inf, -math.inf])
HUGE = st.sampled_from([1e300, -1e300, 1e-300])
STEP_SIZES = st.sampled_from([1e-4, 2.5e-4, 1e-3, 1e-2, 5e-2])
BAD_STEP_SIZES = st.sampled_from([0.0, -1e-3, math.nan, math.inf, -math.inf])
# Mostly t0 >= 0, some negative: the surface (3) counts t from the start time, so any finite t0 is valid.
START_TIMES = st.one_of(st.just(0.0), st.floats(0.0, 1e3), st.floats(-1e3, 0.0))
UNKNOWN_VRS = st.sampled_from([9999, 2**32 - 1, 1000])
VALUE_KINDS = st.sampled_from(["good", "good", "good", "range", "nonfinite", "huge"])  # mostly good values


def _same(a: object, b: object) -> bool:
    """Bit-exact equality (NaN-safe) for floats; plain equality otherwise."""
    if isinstance(a, float) and isinstance(b, float):
        return struct.pack("<d", a) == struct.pack("<d", b)
    return a == b


# ------------------------------------------------------------ the machine
class FMIMachine(RuleBasedStateMachine):
    """Random call sequences on up to MAX_INSTANCES instances of one FMU (set by the subclass)."""

    MODEL = "controller"
    FMI = 3

    instances = Bundle("instances")
    states = Bundle("states")

    def __init__(self) -> None:
        super().__init__()
        self.f = fmu_file(self.MODEL, self.FMI)
        self.alive: dict[int, tuple[Instance, Shadow]] = {}
        self.saved: dict[int, tuple[int, ct.c_void_p, Shadow, dict]] = {}  # key -> (instance env, ptr, shadow, reads)
        self._keys = iter(range(1 << 30))

    # ---- bookkeeping
    def teardown(self) -> None:
        for env, ptr, _, _ in list(self.saved.values()):
            if env in self.alive:
                self.alive[env][0].free_state(ptr)
        self.saved.clear()
        for inst, _ in self.alive.values():
            inst.free()
        self.alive.clear()

    def _expect(
        self, inst: Instance, status: int, expected: int | set[int], what: str, logged: tuple[str, ...] = ()
    ) -> None:
        allowed = {expected} if isinstance(expected, int) else expected
        msgs = inst.errors()
        assert status in allowed, (
            f"{what}: status {status}, the standard prescribes {sorted(allowed)}; log: {msgs[-3:]}"
        )
        if status == ERROR:
            assert msgs, f"{what}: returned Error without logging why"
            if logged:
                assert any(any(w in m for w in logged) for m in msgs), (
                    f"{what}: Error, but the log {msgs[-3:]} does not say {logged}"
                )

    def _call(self, env: int, what: str, fn: Callable[[Instance], int]) -> int:
        """Run fn on one instance with a fresh log; every other instance's memory must not change."""
        inst, _ = self.alive[env]
        others = {e: i.fingerprint() for e, (i, _) in self.alive.items() if e != env}
        inst.messages.clear()
        status = fn(inst)
        for e, before in others.items():
            assert self.alive[e][0].fingerprint() == before, f"{what} on one instance changed another instance"
        return status

    def _read_all(self, inst: Instance, sh: Shadow, calculated: bool = True) -> dict[int, object]:
        """Every variable's value, by type; asserts the values the shadow knows and that floats are finite."""
        out: dict[int, object] = {}
        for t in ACCESS_TYPES:
            vs = [v for v in self.f.by_type(t) if calculated or v.kind != "calculated"]
            if not vs:
                continue
            status, vals = inst.get_vr(t, [v.vr for v in vs])
            if sh.mode == "init" and not sh.params_valid() and any(v.kind == "calculated" for v in vs):
                assert status == ERROR, f"outputs read in init mode with invalid parameters: status {status}"
                continue
            if status != OK:
                assert sh.wild and status == ERROR, f"reading every {t} failed with {status}: {inst.errors()[-3:]}"
                continue
            for v, x in zip(vs, vals):
                if t == "Float64":
                    assert math.isfinite(x) or (v.name in POSITIVE_OR_INF and x == math.inf), (
                        f"{v.name} = {x} is not finite"
                    )
                if v.vr in sh.values:
                    assert _same(x, sh.values[v.vr]), f"{v.name} = {x!r}, but {sh.values[v.vr]!r} was set"
                out[v.vr] = x
        return out

    # ---- instances
    @initialize(target=instances, mode=st.sampled_from(["instantiated", "init", "step", "step"]))
    def first_instance(self, mode: str) -> int:
        """The first instance, brought legally to `mode` (random sequences rarely walk there on their own)."""
        env = self._new()
        while self.alive[env][1].mode != mode:
            self._advance(env, 1e-3)
        return env

    def _new(self) -> int:
        inst = Instance(self.f, name=f"i{len(self.alive)}")
        assert inst.c, f"instantiation failed: {inst.messages}"
        self.alive[inst.env] = (inst, Shadow(self.f))
        return inst.env

    @precondition(lambda self: len(self.alive) < MAX_INSTANCES)
    @rule(target=instances)
    def another_instance(self) -> int:
        return self._new()

    def instantiate_wrongly(self, kind: str) -> None:
        """Wrong token, empty name, Model Exchange (FMI 2) / event mode (FMI 3): NULL and a logged reason."""
        if kind == "token":
            inst = Instance(self.f, token="{00000000-0000-0000-0000-000000000000}")
        elif kind == "name":
            inst = Instance(self.f, name="")
        elif self.FMI == 2:
            inst = Instance(self.f, fmi2_type=FMI2_MODEL_EXCHANGE)
        else:
            inst = Instance(self.f, event_mode=True)
        assert not inst.c, f"instantiation with a wrong {kind} succeeded"
        assert any(s >= ERROR for s, _, _ in inst.messages), f"instantiation with a wrong {kind}: nothing logged"

    @rule(env=consumes(instances))
    def free_instance(self, env: int) -> None:
        if env not in self.alive:
            return
        for key, (e, ptr, _, _) in list(self.saved.items()):
            if e == env:  # a master frees its states before the instance
                assert self.alive[env][0].free_state(ptr) == OK
                del self.saved[key]
        inst, _ = self.alive.pop(env)
        inst.free()

    # ---- mode changes
    @rule(env=instances, start=st.one_of(START_TIMES, NON_FINITE))
    def setup_experiment(self, env: int, start: float) -> None:
        if self.FMI != 2 or env not in self.alive:
            return
        inst, sh = self.alive[env]
        status = self._call(env, "setupExperiment", lambda i: i.setup(start))
        ok = sh.mode == "instantiated" and math.isfinite(start)
        self._expect(inst, status, OK if ok else ERROR, f"fmi2SetupExperiment in {sh.mode}")
        if ok:
            sh.time = start

    @rule(env=instances, start=st.one_of(START_TIMES, NON_FINITE))
    def enter_initialization(self, env: int, start: float) -> None:
        if env not in self.alive:
            return
        inst, sh = self.alive[env]
        status = self._call(env, "enterInitializationMode", lambda i: i.enter_initialization_mode(start))
        ok = sh.mode == "instantiated" and (self.FMI == 2 or math.isfinite(start))
        self._expect(inst, status, OK if ok else ERROR, f"EnterInitializationMode in {sh.mode}")
        if ok:
            sh.mode = "init"
            if self.FMI == 3:
                sh.time = start

    @rule(env=instances)
    def exit_initialization(self, env: int) -> None:
        if env not in self.alive:
            return
        inst, sh = self.alive[env]
        status = self._call(env, "exitInitializationMode", lambda i: i.exit_init())
        ok = sh.mode == "init" and sh.params_valid()
        self._expect(
            inst,
            status,
            OK if ok else ERROR,
            f"ExitInitializationMode in {sh.mode} (parameters {'valid' if sh.params_valid() else 'invalid'})",
            logged=() if ok or sh.mode != "init" else ("is invalid",),
        )
        if ok:
            sh.mode = "step"

    @rule(env=instances)
    def terminate(self, env: int) -> None:
        if env not in self.alive:
            return
        inst, sh = self.alive[env]
        status = self._call(env, "terminate", lambda i: i.terminate())
        ok = sh.mode == "step"
        self._expect(inst, status, OK if ok else ERROR, f"Terminate in {sh.mode}")
        if ok:
            sh.mode = "terminated"

    @rule(env=instances)
    def reset(self, env: int) -> None:
        if env not in self.alive:
            return
        inst, sh = self.alive[env]
        status = self._call(env, "reset", lambda i: i.reset())
        self._expect(inst, status, OK, f"Reset in {sh.mode}")
        sh.restart()

    # ---- variables
    @rule(env=instances, data=st.data(), value_kind=VALUE_KINDS)
    def set_one(self, env: int, data: st.DataObject, value_kind: str) -> None:
        if env not in self.alive:
            return
        inst, sh = self.alive[env]
        v = data.draw(st.sampled_from(self.f.variables), label="variable")
        if value_kind == "range" and bad_range_value(v) is not None:
            value = data.draw(bad_range_value(v), label="value")
        elif value_kind == "nonfinite" and v.type == "Float64":
            value = data.draw(NON_FINITE, label="value")
        elif value_kind == "huge" and v.type == "Float64":
            value = data.draw(HUGE, label="value")
        else:
            value = data.draw(good_value(v), label="value")
        self._set(env, [v], [value])

    @rule(env=instances, data=st.data())
    def set_batch_with_one_bad(self, env: int, data: st.DataObject) -> None:
        """A refused call changes nothing: a batch of good Float64 values plus one non-finite one."""
        if env not in self.alive:
            return
        floats = [v for v in self.f.by_type("Float64") if v.kind not in ("independent", "calculated")]
        vs = data.draw(st.lists(st.sampled_from(floats), min_size=2, max_size=6, unique=True), label="variables")
        values = [data.draw(good_value(v)) for v in vs]
        values[data.draw(st.integers(0, len(vs) - 1))] = math.nan
        self._set(env, vs, values)

    def _set(self, env: int, vs: list[Var], values: list) -> None:
        inst, sh = self.alive[env]
        t = vs[0].type
        status = self._call(env, f"set {[v.name for v in vs]}", lambda i: i.set_vr(t, [v.vr for v in vs], values))
        finite = all(
            not isinstance(x, float) or math.isfinite(x) or (v.name in POSITIVE_OR_INF and x == math.inf)
            for v, x in zip(vs, values)
        )
        ok = finite and all(sh.settable(v) for v in vs)
        # a tunable parameter set in step mode is checked at once (model.h, TunableParameter)
        trial = dict(sh.values)
        trial.update({v.vr: (bool(x) if v.type == "Boolean" else x) for v, x in zip(vs, values)})
        trial_shadow = Shadow(self.f, sh.mode, sh.time, trial, sh.wild)
        if ok and sh.mode == "step" and any(v.kind == "tunable" for v in vs) and not trial_shadow.params_valid():
            ok = False
        self._expect(inst, status, OK if ok else ERROR, f"set {[v.name for v in vs]} = {values} in {sh.mode}")
        if ok:
            sh.values = trial
            if any(isinstance(x, float) and (abs(x) > 1e100 or 0 < abs(x) < 1e-100) for x in values):
                sh.wild = True
            if any(v.name.startswith(("M0", "h0")) for v in vs):
                sh.wild = True  # an arbitrary external M0 may be singular
        # nothing else may have changed, whatever the status
        if sh.mode in READABLE:
            self._read_all(inst, sh, calculated=False)

    @rule(env=instances, data=st.data())
    def get_some(self, env: int, data: st.DataObject) -> None:
        if env not in self.alive:
            return
        inst, sh = self.alive[env]
        t = data.draw(st.sampled_from([x for x in ACCESS_TYPES if self.f.by_type(x)]), label="type")
        vs = data.draw(st.lists(st.sampled_from(self.f.by_type(t)), min_size=1, max_size=8), label="variables")
        status, vals = self._call(env, "get", lambda i: i.get_vr(t, [v.vr for v in vs]))
        if sh.mode not in READABLE:
            self._expect(inst, status, ERROR, f"get in {sh.mode}")
            return
        needs = any(v.kind == "calculated" for v in vs)
        if needs and sh.mode == "init" and not sh.params_valid():
            self._expect(inst, status, ERROR, "get of outputs in init mode with invalid parameters", ("is invalid",))
            return
        if needs and sh.wild:
            self._expect(inst, status, {OK, ERROR}, "get of outputs after huge inputs", WILD_REASONS)
        else:
            self._expect(inst, status, OK, f"get {[v.name for v in vs]} in {sh.mode}")
        if status != OK:
            return
        for v, x in zip(vs, vals):
            if t == "Float64":
                assert math.isfinite(x) or (v.name in POSITIVE_OR_INF and x == math.inf), f"{v.name} = {x}"
            if v.kind == "independent":
                assert abs(x - sh.time) <= TIME_AGREEMENT * max(1.0, abs(sh.time)), f"time {x} != {sh.time}"
            elif v.vr in sh.values:
                assert _same(x, sh.values[v.vr]), f"{v.name} = {x!r}, but {sh.values[v.vr]!r} was set"

    def bad_access(self, env: int, data: st.DataObject, kind: str) -> None:
        """Wrong type, unknown value reference, NULL value array, (FMI 3) nValues ≠ nValueReferences:
        Error, no change."""
        if env not in self.alive:
            return
        inst, sh = self.alive[env]
        op = data.draw(st.sampled_from(["get", "set"]), label="op")
        if kind == "wrong_type":
            v = data.draw(st.sampled_from(self.f.variables))
            types = [x for x in ACCESS_TYPES if x != v.type and (self.f.fmi == 3 or x != "Int64")]
            t = data.draw(st.sampled_from(types))
            vrs = [v.vr]
        elif kind == "unknown_vr":
            t, vrs = "Float64", [data.draw(UNKNOWN_VRS)]
        else:
            t, vrs = "Float64", [v.vr for v in self.f.by_type("Float64")[1:3]]
        if kind == "n_values" and self.FMI == 2:
            return
        n_values = len(vrs) + 1 if kind == "n_values" else None
        null = kind == "null"
        values = [1.0 if t == "Float64" else 1] * len(vrs)
        if op == "get":
            status = self._call(env, f"get ({kind})", lambda i: i.get_vr(t, vrs, n_values, null)[0])
            legal_state = sh.mode in READABLE
        else:
            status = self._call(env, f"set ({kind})", lambda i: i.set_vr(t, vrs, values, n_values, null))
            legal_state = sh.mode in SETTABLE
        self._expect(inst, status, ERROR, f"{op} with {kind} in {sh.mode}")
        assert legal_state or inst.errors(), "refused without a log message"
        if sh.mode in READABLE:
            self._read_all(inst, sh, calculated=False)

    @rule(env=instances, h=STEP_SIZES)
    def advance(self, env: int, h: float) -> None:
        """The next legal call of a normal run: (setup +) enter, (repair parameters +) exit, a step."""
        if env in self.alive:
            self._advance(env, h)

    @rule(env=instances, h=STEP_SIZES)
    def advance_more(self, env: int, h: float) -> None:
        """The same as advance: a second rule doubles the chance that a sequence gets into step mode."""
        if env in self.alive:
            self._advance(env, h)

    def _advance(self, env: int, h: float) -> None:
        inst, sh = self.alive[env]
        if sh.mode == "instantiated":
            if self.FMI == 2:
                self._expect(
                    inst,
                    self._call(env, "setupExperiment", lambda i: i.setup(sh.time)),
                    OK,
                    "fmi2SetupExperiment in instantiated",
                )
            self._expect(
                inst,
                self._call(env, "enter", lambda i: i.enter_initialization_mode(sh.time)),
                OK,
                "EnterInitializationMode in instantiated",
            )
            sh.mode = "init"
        elif sh.mode == "init":
            repair = [
                v for v in self.f.variables if v.kind in ("fixed", "tunable") and not in_range(v.name, sh.values[v.vr])
            ]
            for v in repair:
                self._set(env, [v], [v.start])
            self._expect(inst, self._call(env, "exit", lambda i: i.exit_init()), OK, "ExitInitializationMode")
            sh.mode = "step"
        elif sh.mode == "step":
            status = self._call(env, "doStep", lambda i: i.do_step(sh.time, h))
            if sh.wild:
                self._expect(inst, status, {OK, ERROR}, "doStep after huge values", WILD_STEP_REASONS)
            else:
                self._expect(inst, status, OK, "doStep in step mode")
            if status == OK:
                sh.time = inst.time_now()
                for v in self.f.variables:
                    if v.kind == "exact_output":
                        sh.values.pop(v.vr, None)

    # ---- stepping
    @rule(
        env=instances,
        h=st.one_of(STEP_SIZES, STEP_SIZES, STEP_SIZES, BAD_STEP_SIZES),
        offset=st.sampled_from(["exact", "exact", "exact", "tiny", "wrong", "nan"]),
    )
    def do_step(self, env: int, h: float, offset: str) -> None:
        if env not in self.alive:
            return
        inst, sh = self.alive[env]
        scale = max(1.0, abs(sh.time))
        t = {
            "exact": sh.time,
            "tiny": sh.time + 0.05 * TIME_TOLERANCE * scale,
            "wrong": sh.time + 1e3 * TIME_TOLERANCE * scale + 1e-6,
            "nan": math.nan,
        }[offset]
        status = self._call(env, "doStep", lambda i: i.do_step(t, h))
        ok = sh.mode == "step" and math.isfinite(h) and h > 0 and offset in ("exact", "tiny")
        if ok and sh.wild:
            self._expect(inst, status, {OK, ERROR}, "doStep after huge values", WILD_STEP_REASONS)
        else:
            self._expect(inst, status, OK if ok else ERROR, f"doStep(t {offset}, h = {h}) in {sh.mode}")
        if status == OK:
            sh.time = t + h
            for v in self.f.variables:
                if v.kind == "exact_output":
                    sh.values.pop(v.vr, None)  # z and the plant state evolve
        if sh.mode in READABLE:
            now = inst.time_now()
            assert abs(now - sh.time) <= TIME_AGREEMENT * scale, f"FMU time {now!r}, expected {sh.time!r}"
            sh.time = now

    def null_step_outputs(self, env: int) -> None:
        """FMI 3 doStep with NULL output pointers: Error, nothing stepped."""
        if self.FMI != 3 or env not in self.alive:
            return
        inst, sh = self.alive[env]
        status = self._call(env, "doStep(NULL outputs)", lambda i: i.do_step(sh.time, 1e-3, null_outputs=True))
        self._expect(inst, status, ERROR, "fmi3DoStep with NULL output pointers")

    # ---- FMU state
    @rule(target=states, env=instances)
    def get_state(self, env: int) -> int:
        if env not in self.alive:
            return -1
        inst, sh = self.alive[env]
        reads = self._read_all(inst, sh) if sh.mode in READABLE else {}
        status, ptr = self._call(env, "GetFMUState", lambda i: i.get_state())
        self._expect(inst, status, OK, f"GetFMUState in {sh.mode}")
        key = next(self._keys)
        self.saved[key] = (env, ptr, sh.copy(), reads)
        return key

    @rule(key=states)
    def set_state(self, key: int) -> None:
        if key not in self.saved:
            return
        env, ptr, snap, reads = self.saved[key]
        inst, sh = self.alive[env]
        status = self._call(env, "SetFMUState", lambda i: i.set_state(ptr))
        self._expect(inst, status, OK, f"SetFMUState in {sh.mode}")
        restored = snap.copy()
        self.alive[env] = (inst, restored)
        if restored.mode in READABLE:
            now = self._read_all(inst, restored)
            for vr, x in reads.items():
                if vr in now:
                    assert _same(now[vr], x), f"{restored.var(vr).name}: {now[vr]!r} after the round trip, was {x!r}"

    @rule(key=consumes(states))
    def free_state(self, key: int) -> None:
        if key not in self.saved:
            return
        env, ptr, _, _ = self.saved.pop(key)
        inst, sh = self.alive[env]
        status = self._call(env, "FreeFMUState", lambda i: i.free_state(ptr))
        self._expect(inst, status, OK, f"FreeFMUState in {sh.mode}")
        status = self._call(env, "FreeFMUState(NULL state)", lambda i: i.free_state(ptr))
        self._expect(inst, status, OK, "FreeFMUState of a NULL state (nothing to free)")

    @rule(target=states, key=states)
    def serialize_round_trip(self, key: int) -> int:
        if key not in self.saved:
            return -1
        env, ptr, snap, reads = self.saved[key]
        inst, sh = self.alive[env]
        status, data = self._call(env, "SerializeFMUState", lambda i: i.serialize(ptr))
        self._expect(inst, status, OK, "SerializeFMUState")
        status, copy = self._call(env, "DeserializeFMUState", lambda i: i.deserialize(data))
        self._expect(inst, status, OK, "DeserializeFMUState")
        status, again = inst.serialize(copy)
        assert status == OK and again == data, "serialize(deserialize(b)) != b"
        new = next(self._keys)
        self.saved[new] = (env, copy, snap.copy(), dict(reads))
        return new

    def deserialize_corrupt(self, env: int, kind: str) -> None:
        """A buffer that is not a state of this FMU: Error, a log message, no state created."""
        if env not in self.alive:
            return
        inst, sh = self.alive[env]
        st_, ptr = inst.get_state()
        _, good = inst.serialize(ptr)
        inst.free_state(ptr)
        data = {
            "short": good[:-1],
            "long": good + b"\0",
            "garbage": bytes(range(256)) * (len(good) // 256 + 1),
            "flipped_magic": bytes([good[0] ^ 0xFF]) + good[1:],
            "empty": b"",
        }[kind]
        if kind == "garbage":
            data = data[: len(good)]
        status, s = self._call(env, f"DeserializeFMUState({kind})", lambda i: i.deserialize(data))
        self._expect(inst, status, ERROR, f"DeserializeFMUState of a {kind} buffer")
        assert not s.value, "a refused deserialization returned a state"

    def get_state_null(self, env: int) -> None:
        if env not in self.alive:
            return
        inst, sh = self.alive[env]
        status = self._call(env, "GetFMUState(NULL)", lambda i: i.get_state(null=True)[0])
        self._expect(inst, status, ERROR, "GetFMUState with a NULL pointer")

    @rule(env=instances, h=STEP_SIZES, serialize=st.booleans())
    def replay_from_state(self, env: int, h: float, serialize: bool) -> None:
        """From a saved state the same step gives bit-identical results (also via a serialized copy)."""
        if env not in self.alive:
            return
        inst, sh = self.alive[env]
        if sh.mode != "step" or sh.wild:
            return
        status, s = inst.get_state()
        assert status == OK
        if serialize:
            status, data = inst.serialize(s)
            assert status == OK and inst.free_state(s) == OK
            status, s = inst.deserialize(data)
            assert status == OK
        t = sh.time
        assert inst.do_step(t, h) == OK, inst.errors()[-3:]
        first = self._read_all(inst, Shadow(self.f, "step", t + h, {}, False))
        assert inst.set_state(s) == OK
        assert inst.time_now() == t
        assert inst.do_step(t, h) == OK
        second = self._read_all(inst, Shadow(self.f, "step", t + h, {}, False))
        assert inst.free_state(s) == OK
        for vr, x in first.items():
            assert _same(second[vr], x), f"{sh.var(vr).name}: {second[vr]!r} on replay, {x!r} the first time"
        sh.time = inst.time_now()
        for v in self.f.variables:
            if v.kind == "exact_output":
                sh.values.pop(v.vr, None)

    @rule(
        env=instances,
        data=st.data(),
        kind=st.sampled_from(["instantiate", "access", "access", "access", "null_step", "corrupt_state", "null_state"]),
    )
    def misuse(self, env: int, data: st.DataObject, kind: str) -> None:
        """One misuse of the API (the cases are cheap and deterministic, so they share one rule)."""
        if kind == "instantiate":
            self.instantiate_wrongly(data.draw(st.sampled_from(["token", "name", "type"]), label="wrong"))
        elif kind == "access":
            self.bad_access(env, data, data.draw(st.sampled_from(["wrong_type", "unknown_vr", "null", "n_values"])))
        elif kind == "null_step":
            self.null_step_outputs(env)
        elif kind == "corrupt_state":
            corruption = st.sampled_from(["short", "long", "garbage", "flipped_magic", "empty"])
            self.deserialize_corrupt(env, data.draw(corruption))
        else:
            self.get_state_null(env)

    @rule(env=instances, data=st.data(), value_kind=VALUE_KINDS)
    def set_one_more(self, env: int, data: st.DataObject, value_kind: str) -> None:
        """set_one again: setting values is the most varied part of the API, so it gets twice the share."""
        self.set_one(env, data, value_kind)

    @rule(env=instances, data=st.data())
    def get_some_more(self, env: int, data: st.DataObject) -> None:
        """get_some again, for the same reason."""
        self.get_some(env, data)

    @rule(
        env=instances,
        h=st.one_of(STEP_SIZES, STEP_SIZES, STEP_SIZES, BAD_STEP_SIZES),
        offset=st.sampled_from(["exact", "exact", "exact", "tiny", "wrong", "nan"]),
    )
    def do_step_more(self, env: int, h: float, offset: str) -> None:
        """do_step again, for the same reason."""
        self.do_step(env, h, offset)

    @invariant()
    def time_is_what_the_shadow_says(self) -> None:
        for inst, sh in self.alive.values():
            if sh.mode in READABLE:
                now = inst.time_now()
                assert abs(now - sh.time) <= TIME_AGREEMENT * max(1.0, abs(sh.time)), f"FMU time {now!r} vs {sh.time!r}"


# The active profile (tests/conftest.py) sets max_examples and derandomization; each example is a
# sequence of up to 100 rules on up to MAX_INSTANCES instances.
STATEFUL_SETTINGS = settings(
    settings.default, stateful_step_count=100, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much]
)


def _machine(model: str, fmi: int) -> type[FMIMachine]:
    return type(f"FMIMachine_{model}_fmi{fmi}", (FMIMachine,), {"MODEL": model, "FMI": fmi})


ControllerFMI2 = _machine("controller", 2)
ControllerFMI3 = _machine("controller", 3)
PlantFMI2 = _machine("plant", 2)
PlantFMI3 = _machine("plant", 3)

for _m in (ControllerFMI2, ControllerFMI3, PlantFMI2, PlantFMI3):
    _m.TestCase.settings = STATEFUL_SETTINGS
TestControllerFMI2 = ControllerFMI2.TestCase
TestControllerFMI3 = ControllerFMI3.TestCase
TestPlantFMI2 = PlantFMI2.TestCase
TestPlantFMI3 = PlantFMI3.TestCase
