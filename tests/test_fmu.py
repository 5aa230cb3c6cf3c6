"""The controller and plant FMUs: packaging, binaries, modelDescription, FMI behaviour.

Every FMU is exercised through its own binary with raw FMI calls (ctypes), so
that refusals are seen as status codes and the FMU's log messages, not as
exceptions of an importer.
"""

from __future__ import annotations

import ctypes as ct
import math
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from ntsmc import fmu as nfmu
from ntsmc import native
from ntsmc.binary import GLIBC_FLOOR, binary_facts, fmi_api
from ntsmc.build import fmi_include_dir
from ntsmc.cli import main
from ntsmc.models import ArmParams
from ntsmc.references import SineReference
from ntsmc.report import certificate
from ntsmc.scenarios import paper_scenario

OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3
TS = 1e-4  # the paper's sample time (s)
CATEGORIES = {"logEvents", "logStatusWarning", "logStatusError"}

ALL = [(m, v) for m in nfmu.MODELS for v in nfmu.FMI_VERSIONS]
IDS = [f"{m}-fmi{v}" for m, v in ALL]


@pytest.fixture(scope="module")
def paths() -> dict[tuple[str, int], Path]:
    return {(m, v): nfmu.locate(m, v) for m, v in ALL}


# ---- raw FMI access ----------------------------------------------------------------

_vp, _sz, _d = ct.c_void_p, ct.c_size_t, ct.c_double


class Inst:
    """One instance of an FMU, instantiated through fmpy (ntsmc.fmu.Slave), driven by raw calls.

    Every method returns the FMI status code; messages logged by the FMU are in
    `self.messages` as (status, category, text).
    """

    def __init__(self, path: Path, logging_on: bool = False, name: str = "inst") -> None:
        self.slave = nfmu.Slave(path, name, logging_on)
        self.v = self.slave.fmi
        self.c = _vp(self.slave.fmu.component)
        self.dll = self.slave.fmu.dll
        self.md = self.slave.md
        self.vr = self.slave.vr
        self.var = {v.name: v for v in self.md.modelVariables}

    @property
    def messages(self) -> list[tuple[int, str, str]]:
        return self.slave.messages

    def text(self) -> str:
        return " | ".join(m for _, _, m in self.messages)

    def fn(self, name: str, *argtypes: object) -> ct._CFuncPtr:
        f = self.dll[name]
        f.argtypes = [_vp, *argtypes]
        f.restype = ct.c_int
        return f

    def _arr(self, names: list[str]) -> ct.Array:
        return (ct.c_uint * len(names))(*(self.vr[n] for n in names))

    def get(self, names: list[str], kind: str = "real") -> tuple[int, list]:
        n = len(names)
        ctype = {"real": ct.c_double, "int": ct.c_int32,
                 "bool": ct.c_int if self.v == 2 else ct.c_bool}[kind]  # fmt: skip
        out = (ctype * max(n, 1))()
        name = {2: {"real": "fmi2GetReal", "int": "fmi2GetInteger", "bool": "fmi2GetBoolean"},
                3: {"real": "fmi3GetFloat64", "int": "fmi3GetInt32", "bool": "fmi3GetBoolean"}}[self.v][kind]
        if self.v == 2:
            st = self.fn(name, _vp, _sz, _vp)(self.c, self._arr(names), n, out)
        else:
            st = self.fn(name, _vp, _sz, _vp, _sz)(self.c, self._arr(names), n, out, n)
        return st, [out[i] for i in range(n)]

    def raw_get(self, vrs: list[int], n_values: int, null: bool = False) -> int:
        """fmi*GetReal/GetFloat64 with raw value references; `null` passes NULL as the value array."""
        out = None if null else (ct.c_double * max(n_values, 1))()
        arr = (ct.c_uint * len(vrs))(*vrs)
        if self.v == 2:
            return self.fn("fmi2GetReal", _vp, _sz, _vp)(self.c, arr, len(vrs), out)
        return self.fn("fmi3GetFloat64", _vp, _sz, _vp, _sz)(self.c, arr, len(vrs), out, n_values)

    def real(self, names: list[str]) -> list[float]:
        st, vals = self.get(names)
        assert st == OK, self.text()
        return vals

    def set(self, names: list[str], values: list, kind: str = "real") -> int:
        n = len(names)
        ctype = {"real": ct.c_double, "int": ct.c_int32,
                 "bool": ct.c_int if self.v == 2 else ct.c_bool}[kind]  # fmt: skip
        vals = (ctype * max(n, 1))(*values)
        name = {2: {"real": "fmi2SetReal", "int": "fmi2SetInteger", "bool": "fmi2SetBoolean"},
                3: {"real": "fmi3SetFloat64", "int": "fmi3SetInt32", "bool": "fmi3SetBoolean"}}[self.v][kind]
        if self.v == 2:
            return self.fn(name, _vp, _sz, _vp)(self.c, self._arr(names), n, vals)
        return self.fn(name, _vp, _sz, _vp, _sz)(self.c, self._arr(names), n, vals, n)

    def enter_init(self, t0: float = 0.0) -> int:
        if self.v == 2:
            st = self.fn("fmi2SetupExperiment", ct.c_int, _d, _d, ct.c_int, _d)(self.c, 0, 0.0, t0, 0, 0.0)
            return st or self.fn("fmi2EnterInitializationMode")(self.c)
        return self.fn("fmi3EnterInitializationMode", ct.c_bool, _d, _d, ct.c_bool, _d)(self.c, False, 0.0, t0,
                                                                                         False, 0.0)  # fmt: skip

    def exit_init(self) -> int:
        return self.fn(f"fmi{self.v}ExitInitializationMode")(self.c)

    def init(self, t0: float = 0.0) -> None:
        assert self.enter_init(t0) == OK, self.text()
        assert self.exit_init() == OK, self.text()

    def step(self, t: float, h: float) -> int:
        if self.v == 2:
            return self.fn("fmi2DoStep", _d, _d, ct.c_int)(self.c, t, h, 1)
        b = [ct.c_bool() for _ in range(3)]
        last = ct.c_double()
        pb = ct.POINTER(ct.c_bool)
        return self.fn("fmi3DoStep", _d, _d, ct.c_bool, pb, pb, pb, ct.POINTER(ct.c_double))(
            self.c, t, h, True, *(ct.byref(x) for x in b), ct.byref(last))

    def terminate(self) -> int:
        return self.fn(f"fmi{self.v}Terminate")(self.c)

    def reset(self) -> int:
        return self.fn(f"fmi{self.v}Reset")(self.c)

    def debug_logging(self, on: bool, categories: list[str]) -> int:
        arr = (ct.c_char_p * max(len(categories), 1))(*(c.encode() for c in categories))
        return self.fn(f"fmi{self.v}SetDebugLogging", ct.c_int if self.v == 2 else ct.c_bool, _sz, _vp)(
            self.c, on, len(categories), arr if categories else None)

    # FMU state
    def _sname(self, what: str) -> str:
        return {2: {"get": "fmi2GetFMUstate", "set": "fmi2SetFMUstate", "free": "fmi2FreeFMUstate",
                    "size": "fmi2SerializedFMUstateSize", "ser": "fmi2SerializeFMUstate",
                    "de": "fmi2DeSerializeFMUstate"},
                3: {"get": "fmi3GetFMUState", "set": "fmi3SetFMUState", "free": "fmi3FreeFMUState",
                    "size": "fmi3SerializedFMUStateSize", "ser": "fmi3SerializeFMUState",
                    "de": "fmi3DeserializeFMUState"}}[self.v][what]  # fmt: skip

    def get_state(self, state: ct.c_void_p | None = None) -> tuple[int, ct.c_void_p]:
        s = state if state is not None else _vp()
        return self.fn(self._sname("get"), ct.POINTER(_vp))(self.c, ct.byref(s)), s

    def set_state(self, s: ct.c_void_p) -> int:
        return self.fn(self._sname("set"), _vp)(self.c, s)

    def free_state(self, s: ct.c_void_p) -> int:
        return self.fn(self._sname("free"), ct.POINTER(_vp))(self.c, ct.byref(s))

    def serialize(self, s: ct.c_void_p) -> tuple[int, bytes]:
        size = _sz()
        st = self.fn(self._sname("size"), _vp, ct.POINTER(_sz))(self.c, s, ct.byref(size))
        if st:
            return st, b""
        buf = (ct.c_ubyte * size.value)()
        st = self.fn(self._sname("ser"), _vp, _vp, _sz)(self.c, s, buf, size.value)
        return st, bytes(buf)

    def deserialize(self, data: bytes) -> tuple[int, ct.c_void_p]:
        buf = (ct.c_ubyte * len(data)).from_buffer_copy(data) if data else (ct.c_ubyte * 1)()
        s = _vp()
        return self.fn(self._sname("de"), _vp, _sz, ct.POINTER(_vp))(self.c, buf, len(data), ct.byref(s)), s

    def close(self) -> None:
        self.slave.close()

    def __enter__(self) -> "Inst":
        return self

    def __exit__(self, *a: object) -> None:
        self.close()


def new_messages(inst: Inst, n0: int) -> str:
    return " | ".join(m for _, _, m in inst.messages[n0:])


def source_files(md: object) -> list[str]:
    """The C files of the FMU's build description (FMI 2.0: SourceFiles; FMI 3.0: buildDescription.xml)."""
    (conf,) = md.buildConfigurations
    return [f for fs in conf.sourceFileSets for f in fs.sourceFiles]


# ---- packaging ----------------------------------------------------------------------


@pytest.mark.parametrize("model,v", ALL, ids=IDS)
def test_validate_fmu_finds_no_problem(paths: dict, model: str, v: int) -> None:
    assert validate_fmu(str(paths[model, v])) == []


@pytest.mark.parametrize("model,v", ALL, ids=IDS)
def test_fmu_archive_layout(paths: dict, model: str, v: int) -> None:
    md = read_model_description(str(paths[model, v]))
    ident = md.coSimulation.modelIdentifier
    platform = "linux64" if v == 2 else "x86_64-linux"
    with zipfile.ZipFile(paths[model, v]) as z:
        names = set(z.namelist())
    assert "modelDescription.xml" in names
    assert f"binaries/{platform}/{ident}.so" in names
    assert "documentation/index.html" in names
    assert md.fmiVersion == f"{v}.0"
    sources = {n[len("sources/"):] for n in names if n.startswith("sources/") and not n.endswith("/")}
    if v == 3:
        assert "buildDescription.xml" in sources
    listed = set(source_files(md))
    assert {"model.c", "cosimulation.c", f"fmi{v}Functions.c", "ntsmc_core.c"} <= listed
    assert listed <= sources
    # every quoted include resolves inside sources/ or to an FMI header the importer provides
    with zipfile.ZipFile(paths[model, v]) as z:
        for name in sources:
            if name.endswith((".c", ".h")):
                for inc in re.findall(r'#include\s+"([^"]+)"', z.read(f"sources/{name}").decode()):
                    assert inc in sources or re.fullmatch(r"fmi[23]\w*\.h", inc), (name, inc)
        assert not any(re.fullmatch(r"fmi[23]\w*\.h", s) for s in sources)  # FMI headers are not shipped


@pytest.mark.parametrize("model,v", ALL, ids=IDS)
def test_sources_rebuild_an_identical_fmu(paths: dict, model: str, v: int, tmp_path: Path) -> None:
    """The C sources in the FMU alone (plus the standard FMI headers) compile to a binary that behaves the same."""
    src = paths[model, v]
    md = read_model_description(str(src))
    ident = md.coSimulation.modelIdentifier
    unz = tmp_path / "fmu"
    with zipfile.ZipFile(src) as z:
        z.extractall(unz)
    files = source_files(md)
    cc = shutil.which("cc") or shutil.which("gcc")
    assert cc, "a C compiler is needed (the FMUs are built with one)"
    so = tmp_path / f"{ident}.so"
    cmd = [cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-shared", "-fPIC",
           f"-DFMI_VERSION={v}", f"-I{unz / 'sources'}", f"-I{fmi_include_dir()}",
           *(str(unz / "sources" / f) for f in files), "-lm", "-o", str(so)]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    platform = "linux64" if v == 2 else "x86_64-linux"
    shutil.copy(so, unz / "binaries" / platform / so.name)
    rebuilt = tmp_path / src.name
    with zipfile.ZipFile(rebuilt, "w") as z:
        for p in unz.rglob("*"):
            z.write(p, p.relative_to(unz).as_posix())
    sc = paper_scenario().with_(T=0.2)
    other = "plant" if model == "controller" else "controller"
    kw = {f"{model}_fmu": rebuilt, f"{other}_fmu": paths[other, v]}
    a = nfmu.cosimulate("st-ntsmc", v, sc, **kw)
    b = nfmu.cosimulate("st-ntsmc", v, sc)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.tau, b.tau)


# ---- binaries: glibc floor and exports ---------------------------------------------


@pytest.mark.parametrize("model,v", ALL, ids=IDS)
def test_binary_needs_glibc_2_17_at_most_and_exports_only_the_fmi_api(paths: dict, model: str, v: int) -> None:
    md = read_model_description(str(paths[model, v]))
    facts = binary_facts(paths[model, v], v, md.coSimulation.modelIdentifier)
    assert facts.glibc_versions, "the binary should need some glibc symbols (libc, libm)"
    assert max(facts.glibc_versions) <= GLIBC_FLOOR, facts.glibc_versions
    assert not [n for n in facts.other_versions if n.startswith("GCC_")]  # libgcc linked statically or unused
    assert set(facts.exported) == fmi_api(v)  # the whole API of the FMI version, nothing else
    assert len(fmi_api(v)) > 40


# ---- modelDescription against the binary --------------------------------------------


def _start(v: object) -> object:
    if v.type in ("Real", "Float64"):
        return float(v.start)
    if v.type in ("Integer", "Int32"):
        return int(v.start)
    return v.start in ("true", "1", True)


@pytest.mark.parametrize("model,v", ALL, ids=IDS)
def test_every_variable_has_the_described_name_type_and_start(paths: dict, model: str, v: int) -> None:
    with Inst(paths[model, v]) as f:
        kinds = {"Real": "real", "Float64": "real", "Integer": "int", "Int32": "int", "Boolean": "bool"}
        for var in f.md.modelVariables:
            kind = kinds[var.type]
            n0 = len(f.messages)
            if kind == "real":
                # the binary names the variable with this value reference in its refusal
                assert f.set([var.name], [math.nan]) == ERROR
                msg = new_messages(f, n0)
                assert var.name in msg, (var.name, msg)
                expect = {"independent": "independent", "output": "calculated output" if var.initial ==
                          "calculated" else "must be finite"}.get(var.causality, "must be finite")  # fmt: skip
                assert expect in msg, (var.name, msg)
            else:
                wrong = "int" if kind == "bool" else "bool"
                assert f.set([var.name], [1], wrong) == ERROR
                assert f"{var.name} (value reference {var.valueReference}) is of type" in new_messages(f, n0)
        assert f.enter_init() == OK
        for var in f.md.modelVariables:
            if var.start is not None:
                st, (val,) = f.get([var.name], kinds[var.type])
                assert st == OK and val == _start(var), (var.name, val, var.start)


# ---- state machine ------------------------------------------------------------------


@pytest.mark.parametrize("model,v", ALL, ids=IDS)
def test_illegal_call_order_is_refused_with_a_message_and_changes_nothing(paths: dict, model: str, v: int) -> None:
    out = ["tau[1]", "tau[2]", "z[1]"] if model == "controller" else ["q[1]", "qdot[2]"]
    inp = "q[1]" if model == "controller" else "tau[1]"
    fixed = "law" if model == "controller" else "friction"
    fkind = "int" if model == "controller" else "bool"
    with Inst(paths[model, v]) as f, Inst(paths[model, v], name="reference") as ref:
        refusals = [
            ("doStep before initialization", lambda: f.step(0.0, TS)),
            ("get in Instantiated", lambda: f.get(out)[0]),
            ("exit without enter", f.exit_init),
            ("terminate in Instantiated", f.terminate),
        ]
        for what, call in refusals:
            n0 = len(f.messages)
            assert call() == ERROR, what
            assert "illegal call sequence" in new_messages(f, n0), what
        assert f.enter_init() == OK
        n0 = len(f.messages)
        assert f.enter_init() == ERROR and "illegal call sequence" in new_messages(f, n0)
        assert f.exit_init() == OK
        assert f.set([inp], [0.25]) == OK and ref.set([inp], [0.25]) == OK
        ref.init()
        for what, call, text in [
            ("fixed parameter in step mode", lambda: f.set([fixed], [1], fkind), "only be set before"),
            ("wrong communication point", lambda: f.step(1.0, TS), "currentCommunicationPoint"),
            ("zero step", lambda: f.step(0.0, 0.0), "must be finite and > 0"),
            ("negative step", lambda: f.step(0.0, -TS), "must be finite and > 0"),
            ("NaN step", lambda: f.step(0.0, math.nan), "must be finite and > 0"),
            ("unknown value reference", lambda: f.raw_get([9999], 1), "unknown value reference"),
            ("null value array", lambda: f.raw_get([f.vr[out[0]]], 1, null=True), "NULL"),
            ("unknown log category", lambda: f.debug_logging(True, ["logNothing"]), "unknown log category"),
            ("directional derivative", lambda: f.fn(f"fmi{v}GetDirectionalDerivative", _vp, _sz, _vp, _sz, _vp, _vp,
                                                    *([_sz, _vp, _sz] if v == 3 else []))(
                f.c, None, 0, None, 0, None, None, *([0, None, 0] if v == 3 else [])), "not supported"),
            ("event mode", lambda: f.fn(f"fmi{v}EnterEventMode")(f.c), "not supported"),
        ]:  # fmt: skip
            n0 = len(f.messages)
            assert call() == ERROR, what
            assert text in new_messages(f, n0), (what, new_messages(f, n0))
        if v == 3:
            n0 = len(f.messages)
            assert f.raw_get([f.vr[n] for n in out], 8) == ERROR and "nValues" in new_messages(f, n0)
        # after all these refusals the instance still computes exactly what a fresh one does
        assert f.real(out) == ref.real(out)
        for k in range(20):
            assert f.step(k * TS, TS) == OK and ref.step(k * TS, TS) == OK
        assert f.real(out) == ref.real(out)
        assert f.terminate() == OK
        n0 = len(f.messages)
        assert f.step(20 * TS, TS) == ERROR and "illegal call sequence" in new_messages(f, n0)
        assert f.get(out)[0] == OK  # reading is allowed after termination
        assert f.reset() == OK
        assert f.get(out)[0] == ERROR  # back in Instantiated


@pytest.mark.parametrize("v", nfmu.FMI_VERSIONS)
def test_instantiation_refuses_a_wrong_token_and_model_exchange(paths: dict, v: int) -> None:
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    path = paths["controller", v]
    md = read_model_description(str(path))
    unz = extract(str(path))
    try:
        logged: list[bytes] = []
        if v == 2:
            slave = FMU2Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=unz,
                              modelIdentifier=md.coSimulation.modelIdentifier)  # fmt: skip
            with pytest.raises(Exception):
                slave.instantiate()
            # Model Exchange: fmi2Instantiate with fmi2ModelExchange returns NULL
            from fmpy.fmi2 import defaultCallbacks

            f = slave.dll["fmi2Instantiate"]
            f.argtypes = [ct.c_char_p, ct.c_int, ct.c_char_p, ct.c_char_p, ct.c_void_p, ct.c_int, ct.c_int]
            f.restype = ct.c_void_p
            assert f(b"me", 0, md.guid.encode(), b"", ct.addressof(defaultCallbacks), 0, 0) is None
        else:
            slave = FMU3Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=unz,
                              modelIdentifier=md.coSimulation.modelIdentifier)  # fmt: skip
            with pytest.raises(Exception):
                slave.instantiate(logMessage=lambda env, st, cat, msg: logged.append(msg))
            assert any(b"instantiation token" in m for m in logged)
            logged.clear()
            with pytest.raises(Exception):  # hasEventMode="false"
                FMU3Slave(guid=md.instantiationToken, unzipDirectory=unz,
                          modelIdentifier=md.coSimulation.modelIdentifier).instantiate(
                    eventModeUsed=True, logMessage=lambda env, st, cat, msg: logged.append(msg))  # fmt: skip
            assert any(b"eventModeUsed" in m for m in logged)
    finally:
        shutil.rmtree(unz, ignore_errors=True)


# ---- parameter refusals -------------------------------------------------------------

CONTROLLER_BAD = [
    ("alpha", 0.0, "alpha must be in (0, 1)"), ("alpha", 1.0, "alpha must be in (0, 1)"),
    ("alpha", 1.5, "alpha must be in (0, 1)"), ("lambda", 0.0, "lambda must be finite and > 0"),
    ("lambda", -3.0, "lambda must be finite and > 0"), ("beta1[1]", -1.0, "beta1 must be finite and > 0"),
    ("beta2[2]", 0.0, "beta2 must be finite and > 0"), ("k1[2]", 0.0, "k1 must be finite and > 0"),
    ("k2[1]", -5.0, "k2 must be finite and > 0"), ("eta[2]", 0.0, "eta must be finite and > 0"),
    ("boundary_layer", 0.0, "boundary_layer must be finite and > 0"),
    ("eps_guard", 0.0, "eps_guard must be finite and > 0"), ("gamma", 1.0, "gamma must be in (1, 2)"),
    ("gamma", 2.0, "gamma must be in (1, 2)"), ("phi", 1.0, "phi must be in (0, 1)"),
    ("beta[1]", 0.0, "beta must be finite and > 0"), ("eta1[2]", -1.0, "eta1 must be finite and > 0"),
    ("eta2[1]", 0.0, "eta2 must be finite and > 0"), ("m2", 0.0, "m2 must be finite and > 0"),
    ("l1", -1.0, "l1 must be finite and > 0"), ("g", -9.81, "g must be finite and >= 0"),
    ("omega", -1.0, "omega must be finite and >= 0"),
]  # fmt: skip
PLANT_BAD = [
    ("m1", 0.0, "m1 must be finite and > 0"), ("l2", -1.0, "l2 must be finite and > 0"),
    ("g", -1.0, "g must be finite and >= 0"), ("h_max", 0.0, "h_max must be finite and > 0"),
    ("h_max", -1e-4, "h_max must be finite and > 0"),
]  # fmt: skip
BAD = [("controller", *b) for b in CONTROLLER_BAD] + [("plant", *b) for b in PLANT_BAD]


@pytest.mark.parametrize("v", nfmu.FMI_VERSIONS)
@pytest.mark.parametrize("model,name,value,rule", BAD, ids=[f"{m}-{n}={x:g}" for m, n, x, _ in BAD])
def test_invalid_parameter_is_refused_naming_parameter_and_range(paths: dict, v: int, model: str, name: str,
                                                                 value: float, rule: str) -> None:
    with Inst(paths[model, v]) as f:
        good = f.var[name].start
        # accepted while instantiated (ranges are checked as a whole at the end of initialization) ...
        assert f.set([name], [value]) == OK
        assert f.enter_init() == OK
        n0 = len(f.messages)
        assert f.exit_init() == ERROR
        msg = new_messages(f, n0)
        assert f"{name} = " in msg and rule in msg, msg
        # ... and the instance stays in initialization mode: corrected, it goes on
        assert f.set([name], [float(good)]) == OK
        assert f.exit_init() == OK
        # a tunable parameter set in step mode is checked at once and the whole call undone
        other = "beta1[2]" if model == "controller" else "m2"
        before = f.real([name, other])
        n0 = len(f.messages)
        assert f.set([other, name], [7.0, value]) == ERROR
        assert rule in new_messages(f, n0)
        assert f.real([name, other]) == before
        assert f.step(0.0, TS) == OK


@pytest.mark.parametrize("v", nfmu.FMI_VERSIONS)
@pytest.mark.parametrize("law", [-1, 5])
def test_law_index_outside_0_to_4_is_refused(paths: dict, v: int, law: int) -> None:
    with Inst(paths["controller", v]) as f:
        assert f.set(["law"], [law], "int") == OK
        assert f.enter_init() == OK
        n0 = len(f.messages)
        assert f.exit_init() == ERROR
        assert f"law = {law} is invalid" in new_messages(f, n0) and "0..4" in new_messages(f, n0)


# ---- non-finite inputs, singular model ---------------------------------------------


@pytest.mark.parametrize("model,v", ALL, ids=IDS)
def test_nan_and_inf_inputs_are_refused_and_no_output_is_ever_nan(paths: dict, model: str, v: int) -> None:
    inputs = [v_.name for v_ in read_model_description(str(paths[model, v])).modelVariables if v_.causality == "input"]
    outs = [v_.name for v_ in read_model_description(str(paths[model, v])).modelVariables if v_.causality == "output"]
    with Inst(paths[model, v]) as f:
        f.init()
        before = f.real(outs)
        for name in inputs:
            for bad in (math.nan, math.inf, -math.inf):
                n0 = len(f.messages)
                assert f.set([name], [bad]) == ERROR
                assert name in new_messages(f, n0) and "finite" in new_messages(f, n0)
        assert f.real(outs) == before  # nothing was stored
        assert f.step(0.0, TS) == OK
        assert all(math.isfinite(x) for x in f.real(outs))
        if model == "controller":
            # finite inputs so large that the law overflows: an error, and the outputs stay finite
            assert f.set(["qdot[1]"], [1e308]) == OK
            n0 = len(f.messages)
            st, vals = f.get(outs)
            assert st == ERROR and "non-finite" in new_messages(f, n0)
            assert all(math.isfinite(x) for x in vals)
        else:
            assert f.set(["tau[1]"], [1e300]) == OK
            n0 = len(f.messages)
            assert f.step(TS, TS) == ERROR and "non-finite" in new_messages(f, n0)
            assert all(math.isfinite(x) for x in f.real(outs))  # the state was kept


@pytest.mark.parametrize("v", nfmu.FMI_VERSIONS)
def test_singular_external_inertia_is_an_error_not_a_nan(paths: dict, v: int) -> None:
    with Inst(paths["controller", v]) as f:
        assert f.set(["use_external_model"], [True], "bool") == OK
        f.init()
        assert f.set(["M0[1,1]", "M0[2,2]"], [0.0, 0.0]) == OK
        n0 = len(f.messages)
        st, tau = f.get(["tau[1]", "tau[2]"])
        assert st == ERROR and "singular" in new_messages(f, n0)
        assert all(math.isfinite(x) for x in tau)


# ---- equations: direct feedthrough, z update, external inputs, plant steps ----------


@pytest.mark.parametrize("law", list(nfmu.LAW_INDEX))
@pytest.mark.parametrize("v", nfmu.FMI_VERSIONS)
def test_controller_outputs_are_the_core_law_at_the_inputs_just_set(paths: dict, v: int, law: str) -> None:
    """Direct feedthrough: set q, qdot at t_k, get tau: it is u_k of those very inputs (no delay)."""
    rng = np.random.default_rng(20150101)
    ref = SineReference()
    arm = ArmParams()
    with Inst(paths["controller", v]) as f:
        assert f.set(["law"], [nfmu.LAW_INDEX[law]], "int") == OK
        f.init()
        z = np.zeros(2)
        for k in range(40):
            t = k * TS
            q, qd = 1.0 + 0.3 * rng.standard_normal(2), rng.standard_normal(2)
            assert f.set(["q[1]", "q[2]", "qdot[1]", "qdot[2]"], [*q, *qd]) == OK
            tau1, tau2, s1, s2, e1, e2, z1, z2 = f.real(["tau[1]", "tau[2]", "s[1]", "s[2]", "e[1]", "e[2]",
                                                         "z[1]", "z[2]"])  # fmt: skip
            xd, vd, ad = native.reference_eval(ref, t)
            M, C, G = native.arm_terms(arm, q, qd)
            u, s = native.control(law, None, t, q, qd, xd, vd, ad, M, C + G, z)
            assert [tau1, tau2, s1, s2] == [*u, *s]
            assert [e1, e2] == list(q - xd) and [z1, z2] == list(z)
            assert f.step(t, TS) == OK
            z = native.integral_update(law, None, TS, s, z)


@pytest.mark.parametrize("v", nfmu.FMI_VERSIONS)
def test_external_reference_and_model_inputs_reproduce_the_built_in_ones(paths: dict, v: int) -> None:
    ref = SineReference()
    arm = ArmParams()
    names = ["tau[1]", "tau[2]", "s[1]", "s[2]", "e[1]", "e[2]", "edot[1]", "edot[2]", "z[1]", "z[2]"]
    with Inst(paths["controller", v], name="built-in") as a, Inst(paths["controller", v], name="external") as b:
        assert b.set(["use_external_reference", "use_external_model"], [True, True], "bool") == OK
        a.init()
        b.init()
        x = np.array([1.3, 0.3, 0.0, 0.0])
        for k in range(200):
            t = k * TS
            xd, vd, ad = ref(t)
            M, C, G = native.arm_terms(arm, x[:2], x[2:])
            for f in (a, b):
                assert f.set(["q[1]", "q[2]", "qdot[1]", "qdot[2]"], list(x)) == OK
            assert b.set(["q_d[1]", "q_d[2]", "qdot_d[1]", "qdot_d[2]", "qddot_d[1]", "qddot_d[2]",
                          "M0[1,1]", "M0[1,2]", "M0[2,1]", "M0[2,2]", "h0[1]", "h0[2]"],
                         [*xd, *vd, *ad, *M.ravel(), *(C + G)]) == OK  # fmt: skip
            ya, yb = a.real(names), b.real(names)
            np.testing.assert_allclose(yb, ya, rtol=1e-12, atol=1e-12)  # numpy's sine vs the C one: a few ulps
            assert a.step(t, TS) == OK and b.step(t, TS) == OK
            x = x + TS * np.array([x[2], x[3], -0.5, 0.5])  # any smooth motion


@pytest.mark.parametrize("v", nfmu.FMI_VERSIONS)
@pytest.mark.parametrize("law", ["st-ntsmc", "ntsmc-smooth"])
@pytest.mark.parametrize("t0", [10.0, -1000.0])
def test_surface_time_counts_from_the_start_time(paths: dict, v: int, law: str, t0: float) -> None:
    """e^(-lambda t) of (3) decays from the start of the experiment: a controller started at t0
    gives, step for step, exactly the outputs of one started at 0 (same inputs, external reference).
    With the master's absolute time, t0 = 10 s would leave e^(-30) of the terminal term and
    t0 = -1000 s would overflow it."""
    names = ["tau[1]", "tau[2]", "s[1]", "s[2]", "z[1]", "z[2]"]
    with Inst(paths["controller", v], name="at0") as a, Inst(paths["controller", v], name="att0") as b:
        for f in (a, b):
            assert f.set(["law"], [nfmu.LAW_INDEX[law]], "int") == OK
            assert f.set(["use_external_reference"], [True], "bool") == OK
        a.init(0.0)
        b.init(t0)
        x = np.array([1.3, 0.3, 0.0, 0.0])
        for k in range(100):
            for f in (a, b):
                assert f.set(["q[1]", "q[2]", "qdot[1]", "qdot[2]"], list(x)) == OK
                assert f.set(["q_d[1]", "q_d[2]"], [1.0, 1.0]) == OK
            assert a.real(names) == b.real(names)
            assert a.step(k * TS, TS) == OK and b.step(t0 + k * TS, TS) == OK
            x = x + TS * np.array([x[2], x[3], -0.5, 0.5])


@pytest.mark.parametrize("v", nfmu.FMI_VERSIONS)
def test_dostep_does_only_the_work_of_the_step(paths: dict, v: int) -> None:
    """The law is evaluated when its outputs are read; doStep needs only s_k, and only for ST-NTSMC's z.
    Inputs for which the torque overflows (and ST-NTSMC's s is finite): a stateless law steps and
    ST-NTSMC advances z by -h k2 sign(s_k); the read then reports the overflow. An infinite s refuses ST-NTSMC's step."""
    big = {"q[1]": 1.0, "q[2]": 1.0, "qdot[1]": 1e308, "qdot[2]": 0.0}
    for law in ("c-tsmc", "ntsmc-sign", "st-ntsmc"):
        with Inst(paths["controller", v]) as f:
            assert f.set(["law"], [nfmu.LAW_INDEX[law]], "int") == OK
            f.init()
            assert f.set(list(big), list(big.values())) == OK
            assert f.step(0.0, TS) == OK, f.text()
            q, qd = np.array([big["q[1]"], big["q[2]"]]), np.array([big["qdot[1]"], big["qdot[2]"]])
            xd, vd, ad = native.reference_eval(SineReference(), 0.0)
            M, C, G = native.arm_terms(ArmParams(), q, qd)
            _, s = native.control(law, None, 0.0, q, qd, xd, vd, ad, M, C + G, np.zeros(2))
            if law == "st-ntsmc":  # C-TSMC's s = e + beta sig(edot)^1.5 overflows too: not needed to step
                assert np.isfinite(s).all() and s[0] > 0.0
            assert f.real(["z[1]", "z[2]"]) == list(native.integral_update(law, None, TS, s, np.zeros(2)))
            n0 = len(f.messages)
            st, _ = f.get(["tau[1]", "tau[2]"])
            assert st == ERROR and "non-finite" in new_messages(f, n0)
    with Inst(paths["controller", v]) as f:
        f.init()
        assert f.set(["q[1]", "qdot[1]"], [1e307, 1.7e308]) == OK  # s = edot + beta1 e overflows
        n0 = len(f.messages)
        assert f.step(0.0, TS) == ERROR and "surface (3) is non-finite" in new_messages(f, n0)
        assert f.real(["z[1]", "z[2]"]) == [0.0, 0.0] and f.real(["time"]) == [0.0]


PRINTED_49 = {"friction_scale": 1.0, "disturbance_amplitude": 0.2, "disturbance_frequency": 1.0}
SCALED_49 = {"friction_scale": 1.7, "disturbance_amplitude": 0.9, "disturbance_frequency": 3.3}


@pytest.mark.parametrize("v", nfmu.FMI_VERSIONS)
@pytest.mark.parametrize("terms", [PRINTED_49, SCALED_49], ids=["49-printed", "49-scaled"])
@pytest.mark.parametrize("H,h_max,n", [(1e-4, 1e-4, 1), (1e-4, 1e-4 / 3, 3), (3e-4, 1e-4, 3), (1e-4, 3e-5, 4)])
def test_plant_step_is_n_rk4_substeps_of_the_core(paths: dict, v: int, terms: dict, H: float, h_max: float,
                                                  n: int) -> None:  # fmt: skip
    arm = ArmParams()
    with Inst(paths["plant", v]) as f:
        assert f.set(["h_max", *terms], [h_max, *terms.values()]) == OK
        f.init()
        x = np.array([1.3, 0.3, 0.0, 0.0])
        lib = native._lib()
        e = native.terms49(True, True, **terms)
        for k in range(50):
            tau = np.array([3.0 * math.sin(k), -2.0])
            assert f.set(["tau[1]", "tau[2]"], list(tau)) == OK
            assert f.step(k * H, H) == OK
            lib.ntsmc_arm_rk4(ct.byref(native.arm_params(arm)), ct.byref(e), k * H, H, n, native._ptr(tau),
                              native._ptr(x))  # fmt: skip
            assert f.real(["q[1]", "q[2]", "qdot[1]", "qdot[2]"]) == list(x)


@pytest.mark.parametrize("v", nfmu.FMI_VERSIONS)
def test_plant_step_after_a_49_change_is_the_cores(paths: dict, v: int) -> None:
    """The plant carries tau_d of a step's last stage time to the next step; a changed amplitude or
    frequency between the steps must not reuse it (the step equals the core's RK4 without the carry)."""
    arm, H = ArmParams(), 1e-4
    with Inst(paths["plant", v]) as f:
        f.init()
        x = np.array([1.3, 0.3, 0.0, 0.0])
        lib = native._lib()
        tau = np.array([1.0, -2.0])
        assert f.set(["tau[1]", "tau[2]"], list(tau)) == OK
        steps = [PRINTED_49, PRINTED_49, SCALED_49, SCALED_49, {**SCALED_49, "disturbance_amplitude": 0.3},
                 {**SCALED_49, "disturbance_frequency": 2.0}]  # k H + H == (k + 1) H for these k: the carry would hit
        for k, terms in enumerate(steps):
            assert f.set(list(terms), list(terms.values())) == OK
            assert f.step(k * H, H) == OK
            e = native.terms49(True, True, **terms)
            lib.ntsmc_arm_rk4(ct.byref(native.arm_params(arm)), ct.byref(e), k * H, H, 1, native._ptr(tau),
                              native._ptr(x))  # fmt: skip
            assert f.real(["q[1]", "q[2]", "qdot[1]", "qdot[2]"]) == list(x), k


@pytest.mark.parametrize("v", nfmu.FMI_VERSIONS)
@pytest.mark.parametrize("name,value,message", [
    ("friction_scale", -1.0, "friction_scale = -1 is invalid: friction_scale must be finite and >= 0"),
    ("disturbance_amplitude", -0.1, "disturbance_amplitude must be finite and >= 0"),
    ("disturbance_frequency", 0.0, "disturbance_frequency must be finite and > 0"),
])  # fmt: skip
def test_plant_refuses_invalid_49_scales(paths: dict, v: int, name: str, value: float, message: str) -> None:
    with Inst(paths["plant", v]) as f:
        assert f.set([name], [value]) == OK  # checked when initialization ends
        f.enter_init()
        n0 = len(f.messages)
        assert f.exit_init() == ERROR and message in new_messages(f, n0)


@pytest.mark.parametrize("v", nfmu.FMI_VERSIONS)
def test_instances_share_no_state(paths: dict, v: int) -> None:
    """No globals: two interleaved instances compute what each computes alone."""
    sc = paper_scenario().with_(T=0.05)
    alone = {law: nfmu.cosimulate(law, v, sc) for law in ("st-ntsmc", "c-tsmc")}
    with Inst(paths["controller", v], name="a") as a, Inst(paths["controller", v], name="b") as b:
        assert b.set(["law"], [4], "int") == OK
        a.init()
        b.init()
        for k in range(len(alone["st-ntsmc"].t) - 1):
            for f, law in ((a, "st-ntsmc"), (b, "c-tsmc")):
                r = alone[law]
                assert f.set(["q[1]", "q[2]", "qdot[1]", "qdot[2]"], [*r.q[k], *r.qdot[k]]) == OK
                assert f.real(["tau[1]", "tau[2]"]) == list(r.tau[k])
                assert f.step(k * TS, TS) == OK


# ---- no allocation in the step loop ----------------------------------------------

_ALLOC_PROBE = r"""
/* Counts malloc/calloc/realloc/free while an FMU runs set/get/doStep cycles. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include "fmi%(v)dFunctions.h"
extern void *__libc_malloc(size_t), *__libc_calloc(size_t, size_t), *__libc_realloc(void *, size_t);
extern void __libc_free(void *);
static long counting = 1, calls, setup_calls;
void *malloc(size_t n) { calls += counting; return __libc_malloc(n); }
void *calloc(size_t a, size_t b) { calls += counting; return __libc_calloc(a, b); }
void *realloc(void *p, size_t n) { calls += counting; return __libc_realloc(p, n); }
void free(void *p) { calls += counting && p; __libc_free(p); }
#define SYM(var, name) *(void **)(&var) = dlsym(h, name); if (!var) return 2
int main(int argc, char **argv) {
    void *h = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    unsigned int in[4] = {%(in)s}, out[4] = {%(out)s};
    double x[4] = {1.2, 0.4, 0.1, -0.1}, y[4];
    int k, failed = 0;
    (void)argc;
    if (!h) return 2;
#if %(v)d == 2
    {
        fmi2InstantiateTYPE *inst; fmi2SetupExperimentTYPE *setup; fmi2EnterInitializationModeTYPE *enter;
        fmi2ExitInitializationModeTYPE *exitInit; fmi2SetRealTYPE *set; fmi2GetRealTYPE *get; fmi2DoStepTYPE *step;
        fmi2CallbackFunctions cb = {NULL, calloc, free, NULL, NULL};
        fmi2Component c;
        SYM(inst, "fmi2Instantiate"); SYM(setup, "fmi2SetupExperiment"); SYM(enter, "fmi2EnterInitializationMode");
        SYM(exitInit, "fmi2ExitInitializationMode"); SYM(set, "fmi2SetReal"); SYM(get, "fmi2GetReal");
        SYM(step, "fmi2DoStep");
        c = inst("probe", fmi2CoSimulation, argv[2], "", &cb, 0, 0);
        if (!c || setup(c, 0, 0.0, 0.0, 0, 0.0) || enter(c) || exitInit(c)) return 3;
        setup_calls = calls;
        calls = 0;
        for (k = 0; k < 1000; k++) {
            failed |= set(c, in, %(nin)d, x); failed |= get(c, out, 4, y); failed |= step(c, k * 1e-4, 1e-4, 1);
            failed |= (step(c, 0.5, 1e-4, 1) != fmi2Error); /* a refusal, logged: no allocation either */
        }
    }
#else
    {
        fmi3InstantiateCoSimulationTYPE *inst; fmi3EnterInitializationModeTYPE *enter;
        fmi3ExitInitializationModeTYPE *exitInit; fmi3SetFloat64TYPE *set; fmi3GetFloat64TYPE *get;
        fmi3DoStepTYPE *step;
        fmi3Instance c; fmi3Boolean a, b, e; fmi3Float64 last;
        SYM(inst, "fmi3InstantiateCoSimulation"); SYM(enter, "fmi3EnterInitializationMode");
        SYM(exitInit, "fmi3ExitInitializationMode"); SYM(set, "fmi3SetFloat64"); SYM(get, "fmi3GetFloat64");
        SYM(step, "fmi3DoStep");
        c = inst("probe", argv[2], NULL, 0, 0, 0, 0, NULL, 0, NULL, NULL, NULL);
        if (!c || enter(c, 0, 0.0, 0.0, 0, 0.0) || exitInit(c)) return 3;
        setup_calls = calls;
        calls = 0;
        for (k = 0; k < 1000; k++) {
            failed |= set(c, in, %(nin)d, x, %(nin)d); failed |= get(c, out, 4, y, 4);
            failed |= step(c, k * 1e-4, 1e-4, 1, &a, &b, &e, &last);
            failed |= (step(c, 0.5, 1e-4, 1, &a, &b, &e, &last) != fmi3Error);
        }
    }
#endif
    counting = 0;
    printf("%%ld %%ld %%d\n", setup_calls, calls, failed);
    return 0;
}
"""


@pytest.mark.parametrize("model,v", ALL, ids=IDS)
def test_no_memory_is_allocated_in_the_set_get_dostep_cycle(paths: dict, model: str, v: int, tmp_path: Path) -> None:
    md = read_model_description(str(paths[model, v]))
    vr = {x.name: x.valueReference for x in md.modelVariables}
    names_in = ["q[1]", "q[2]", "qdot[1]", "qdot[2]"] if model == "controller" else ["tau[1]", "tau[2]"]
    names_out = ["tau[1]", "tau[2]", "s[1]", "z[2]"] if model == "controller" else ["q[1]", "q[2]", "qdot[1]", "qdot[2]"]
    src = tmp_path / "probe.c"
    src.write_text(_ALLOC_PROBE % {"v": v, "in": ", ".join(str(vr[n]) for n in names_in), "nin": len(names_in),
                                   "out": ", ".join(str(vr[n]) for n in names_out)})  # fmt: skip
    cc = shutil.which("cc") or shutil.which("gcc")
    assert cc, "a C compiler is needed (the FMUs are built with one)"
    exe = tmp_path / "probe"
    subprocess.run([cc, "-std=c99", "-O1", f"-I{fmi_include_dir()}", str(src), "-rdynamic", "-ldl", "-o", str(exe)],
                   check=True)  # fmt: skip
    with zipfile.ZipFile(paths[model, v]) as z:
        z.extractall(tmp_path / "fmu")
    (so,) = (tmp_path / "fmu" / "binaries").rglob("*.so")
    token = md.guid if v == 2 else md.instantiationToken
    proc = subprocess.run([str(exe), str(so), token], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    setup_calls, calls, failed = map(int, proc.stdout.split())
    assert failed == 0
    assert setup_calls > 0  # the probe sees the FMU's allocations (instantiation allocates)
    assert calls == 0, f"{calls} allocations in 1000 cycles"


# ---- FMU state ----------------------------------------------------------------------


def _drive(f: Inst, model: str, k0: int, n: int) -> list[list[float]]:
    """n steps from t = k0 Ts with deterministic inputs; the outputs after each."""
    rows = []
    for k in range(k0, k0 + n):
        if model == "controller":
            x = [1.0 + 0.1 * math.sin(k), 0.5, 0.2 * math.cos(k), -0.1]
            assert f.set(["q[1]", "q[2]", "qdot[1]", "qdot[2]"], x) == OK
            names = ["tau[1]", "tau[2]", "s[1]", "s[2]", "z[1]", "z[2]"]
        else:
            assert f.set(["tau[1]", "tau[2]"], [20.0 * math.sin(0.01 * k), 5.0]) == OK
            names = ["q[1]", "q[2]", "qdot[1]", "qdot[2]"]
        rows.append(f.real(names))
        assert f.step(k * TS, TS) == OK, f.text()
        rows.append(f.real(names))
    return rows


@pytest.mark.parametrize("model,v", ALL, ids=IDS)
def test_fmu_state_get_set_and_serialization_round_trip_bit_exactly(paths: dict, model: str, v: int) -> None:
    with Inst(paths[model, v]) as f, Inst(paths[model, v], name="second") as g:
        f.init()
        g.init()
        _drive(f, model, 0, 150)
        st, s = f.get_state()
        assert st == OK
        first = _drive(f, model, 150, 300)
        assert f.set_state(s) == OK
        assert _drive(f, model, 150, 300) == first  # == on floats: bit for bit
        st, data = f.serialize(s)
        assert st == OK and len(data) > 0
        st, s2 = f.deserialize(data)
        assert st == OK
        assert f.serialize(s2) == (OK, data)
        assert g.set_state(s2) == OK  # into another instance
        assert _drive(g, model, 150, 300) == first
        st, s3 = f.get_state(s2)  # overwriting a state returned before
        assert st == OK and s3.value == s2.value
        n0 = len(f.messages)
        assert f.deserialize(data[:-1])[0] == ERROR and "bytes" in new_messages(f, n0)
        assert f.deserialize(bytes(len(data)))[0] == ERROR  # zeros: not a state of this FMU
        assert f.free_state(s) == OK and f.free_state(s2) == OK
        assert s.value is None


def test_fmu_state_of_another_model_is_refused(paths: dict) -> None:
    with Inst(paths["controller", 3]) as c, Inst(paths["plant", 3]) as p:
        c.init()
        p.init()
        st, s = p.get_state()
        st, data = p.serialize(s)
        assert st == OK
        n0 = len(c.messages)
        assert c.deserialize(data)[0] == ERROR
        assert "bytes" in new_messages(c, n0)  # the sizes differ
        st, own = c.get_state()
        st, cdata = c.serialize(own)
        n0 = len(c.messages)
        assert c.deserialize(data + cdata[len(data):])[0] == ERROR  # right size, plant's header
        assert "not a state of this FMU" in new_messages(c, n0)
        p.free_state(s)
        c.free_state(own)


# ---- logging ------------------------------------------------------------------------


@pytest.mark.parametrize("model,v", ALL, ids=IDS)
def test_log_categories_are_declared_and_honoured(paths: dict, model: str, v: int) -> None:
    md = read_model_description(str(paths[model, v]))
    assert {c.name for c in md.logCategories} == CATEGORIES
    with Inst(paths[model, v], logging_on=False) as f:
        f.init()
        assert f.step(1.0, TS) == ERROR
        # without debug logging only the refusal is reported
        assert [c for _, c, _ in f.messages] == ["logStatusError"]
        assert f.debug_logging(False, ["logStatusError"]) == OK
        assert f.step(1.0, TS) == ERROR
        assert len(f.messages) == 1  # errors switched off: nothing
        assert f.debug_logging(True, ["logEvents"]) == OK
        assert f.terminate() == OK
        assert [c for _, c, _ in f.messages[1:]] == ["logEvents"]
    with Inst(paths[model, v], logging_on=True) as f:
        f.init()
        assert f.step(1.0, TS) == ERROR
        cats = [c for _, c, _ in f.messages]
        assert "logEvents" in cats and "logStatusError" in cats
        assert set(cats) <= CATEGORIES
        assert all(st == ERROR for st, c, _ in f.messages if c == "logStatusError")
        assert f.debug_logging(False, []) == OK  # all categories off
        n0 = len(f.messages)
        assert f.step(1.0, TS) == ERROR and f.terminate() == OK  # an error and an event, both silent
        assert len(f.messages) == n0


# ---- CLI ----------------------------------------------------------------------------


def test_cli_fmu_export_writes_the_four_fmus(tmp_path: Path) -> None:
    res = CliRunner().invoke(main, ["fmu", "export", str(tmp_path / "out")], env={"COLUMNS": "250"})
    assert res.exit_code == 0, res.output
    got = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert got == sorted(nfmu.fmu_filename(m, v) for m, v in ALL)
    for name in got:
        assert validate_fmu(str(tmp_path / "out" / name)) == []
    # each file says whether it carries the certificate of `ntsmc report`; a missing one is a warning
    missing = [n for n in got if certificate.issued(tmp_path / "out" / n) is None]
    out = "".join(res.output.split())  # the console may wrap anywhere
    for name in got:
        assert f"{name}(nocertificate)" in out if name in missing else f"{name}(certificateof" in out
    assert ("carrynocertificate" in out) == bool(missing)


def test_certificate_issue_date_is_read_back(paths: dict, tmp_path: Path) -> None:
    fmu = Path(shutil.copy2(paths["controller", 3], tmp_path / "c.fmu"))
    with zipfile.ZipFile(fmu) as z, zipfile.ZipFile(tmp_path / "bare.fmu", "w") as bare:
        for info in z.infolist():
            if info.filename != certificate.REPORT:
                bare.writestr(info, z.read(info.filename))
    assert certificate.issued(tmp_path / "bare.fmu") is None
    certificate.embed(fmu, {"generated": "2026-12-13T07:00:00Z"})
    assert certificate.issued(fmu) == "2026-12-13T07:00:00Z"
    assert validate_fmu(str(fmu)) == []


def test_cli_fmu_info_lists_variables_defaults_and_units(paths: dict) -> None:
    res = CliRunner().invoke(main, ["fmu", "info", str(paths["controller", 2])], env={"COLUMNS": "250"})
    assert res.exit_code == 0, res.output
    for text in ("ntsmc_controller", "FMI 2.0", "beta1[1]", "12.0", "1/s", "tau[2]", "N.m", "lambda", "3.0",
                 "canGetAndSetFMUstate=True", "logStatusError"):
        assert text in res.output, text
    res = CliRunner().invoke(main, ["fmu", "info", str(paths["plant", 3])], env={"COLUMNS": "250"})
    assert res.exit_code == 0 and "h_max" in res.output and "0.0001" in res.output and "1.3" in res.output


def test_cli_fmu_info_on_a_non_fmu_is_a_clean_error(tmp_path: Path) -> None:
    bad = tmp_path / "x.fmu"
    bad.write_text("not a zip")
    res = CliRunner().invoke(main, ["fmu", "info", str(bad)])
    assert res.exit_code != 0 and "cannot read" in res.output
