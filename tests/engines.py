"""Drivers of the independent co-simulation engines the tests compare ntsmc's loop with.

* OSP libcosim through libcosimpy (FMI 2.0; SSP): a fixed-step (Jacobi)
  execution, the plant's q, q̇ recorded by libcosim's time-series observer.
* Ecos through ecospy (FMI 2.0 and 3.0; SSP): a fixed-step (Jacobi)
  simulation, q, q̇ read by a post-step listener.

Each returns a `Trajectory`: t_k and the plant's q, q̇ at every communication
point from t_0 to T, the rows of `ntsmc.fmu.cosimulate`'s result.
"""

from __future__ import annotations

import ctypes as ct
import importlib.metadata
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from ntsmc.fmu import controller_parameters, plant_parameters
from ntsmc.ssp import CONNECTIONS, fmu_values, read_model

STATE = ("q[1]", "q[2]", "qdot[1]", "qdot[2]")
NS = 1_000_000_000  # libcosim's time unit is the nanosecond


@dataclass(frozen=True)
class Trajectory:
    """t (K+1,), x (K+1, 4): q1, q2, qdot1, qdot2 of the plant at each communication point."""

    t: np.ndarray
    x: np.ndarray

    @property
    def q(self) -> np.ndarray:
        return self.x[:, :2]

    @property
    def qdot(self) -> np.ndarray:
        return self.x[:, 2:]


def start_values(
    law: str,
    scenario: object,
    paths: Mapping[str, Path],
    compensate_delay: bool = False,
    gains: Mapping[str, object] | None = None,
) -> dict[str, dict[str, float | int | bool]]:
    """The start values ntsmc.fmu.cosimulate sets, keyed by the FMUs' own variable names.

    gains: registry keys, as cosimulate's `gains` (the actuator options among them: tau_max, a Real per
    joint; anti_windup and discretisation, Integer parameters holding the choice's code).
    """
    values = {"controller": controller_parameters(law, gains, scenario), "plant": plant_parameters(scenario)}
    if compensate_delay:  # as cosimulate(..., compensate_delay=True) sets it
        values["controller"]["compensate_delay"] = True
    return {comp: fmu_values(read_model(paths[comp]), values[comp]) for comp in paths}


# ---- OSP libcosim ----------------------------------------------------------------------------


def libcosim_quiet() -> None:
    """libcosim logs every FMI call at its default level; keep warnings and errors."""
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.WARNING)


def _libcosim_record(ex: object, plant: int, K: int) -> tuple[np.ndarray, np.ndarray]:
    """Run the execution to step K with a time-series observer on the plant's q, q̇: (t, x) of steps 0..K.

    libcosimpy 0.0.6's `time_series_real_samples` drops the last sample (it
    counts step number 0 as an unused slot), so the C function is called here.
    """
    from libcosimpy._internal import libcosimc, wrap_function
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimObserver import CosimObserver

    refs = {v.name.decode(): v.reference for v in ex.slave_variables(plant)}
    obs = CosimObserver.create_time_series(buffer_size=K + 1)
    ex.add_observer(obs)
    for name in STATE:
        obs.start_time_series(plant, refs[name], CosimVariableType.REAL)
    if not ex.step(K):
        raise RuntimeError(f"libcosim's execution stopped before step {K}")
    get = wrap_function(
        lib=libcosimc(),
        funcname="cosim_observer_slave_get_real_samples",
        argtypes=[
            ct.c_void_p,
            ct.c_int,
            ct.c_uint32,
            ct.c_int64,
            ct.c_size_t,
            ct.POINTER(ct.c_double),
            ct.POINTER(ct.c_int64),
            ct.POINTER(ct.c_int64),
        ],
        restype=ct.c_int64,
    )
    x = np.empty((K + 1, len(STATE)))
    steps, times = (ct.c_int64 * (K + 1))(), (ct.c_int64 * (K + 1))()
    for j, name in enumerate(STATE):
        vals = (ct.c_double * (K + 1))()
        n = get(ct.cast(obs.ptr(), ct.c_void_p), plant, refs[name], 0, K + 1, vals, steps, times)
        if n != K + 1:
            raise RuntimeError(f"libcosim returned {n} samples of plant.{name}, expected {K + 1}")
        x[:, j] = np.frombuffer(vals, dtype=np.float64)
    if list(steps) != list(range(K + 1)):
        raise RuntimeError("libcosim's samples are not the steps 0..K")
    # libcosim's time of a sample, as it passes it to the FMUs: duration<double>(nanoseconds) = ns / 1e9
    return np.asarray(times, dtype=np.int64).astype(np.float64) / 1e9, x


def libcosim_loop(
    law: str,
    scenario: object,
    controller: Path,
    plant: Path,
    compensate_delay: bool = False,
    gains: Mapping[str, object] | None = None,
) -> Trajectory:
    """The FMI 2.0 closed loop in libcosim: fixed step Ts, start values as ntsmc sets them (`gains` as
    cosimulate's), each through libcosim's setter of its type (real, integer, boolean), the six connections."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimSlave import CosimLocalSlave

    Ts, K = float(scenario.Ts), int(round(scenario.T / scenario.Ts))
    step_ns = int(round(Ts * NS))
    if step_ns / NS != Ts:
        raise ValueError(f"Ts = {Ts!r} s is not a whole number of nanoseconds")
    paths = {"controller": controller, "plant": plant}
    ex = CosimExecution.from_step_size(step_ns)
    idx = {comp: ex.add_local_slave(CosimLocalSlave(fmu_path=str(p), instance_name=comp)) for comp, p in paths.items()}
    refs = {comp: {v.name.decode(): v.reference for v in ex.slave_variables(i)} for comp, i in idx.items()}
    for comp, values in start_values(law, scenario, paths, compensate_delay, gains).items():
        model = read_model(paths[comp])
        for name, value in values.items():
            if model.variables[name].causality == "output":
                continue  # the plant's q(0), q̇(0): its defaults are (51), which every named scenario uses
            typ = model.variables[name].type
            setter = {
                "Real": ex.real_initial_value,
                "Integer": ex.integer_initial_value,
                "Boolean": ex.boolean_initial_value,
            }[typ]
            cast = {"Real": float, "Integer": int, "Boolean": bool}[typ]
            if not setter(idx[comp], refs[comp][name], cast(value)):
                raise RuntimeError(f"libcosim refused {comp}.{name} = {value!r}")
    for a, av, b, bv in CONNECTIONS:
        if ex.connect_real_variables(idx[a], refs[a][av], idx[b], refs[b][bv]) != 0:  # the C status: 0 = success
            raise RuntimeError(f"libcosim refused the connection {a}.{av} -> {b}.{bv}")
    return Trajectory(*_libcosim_record(ex, idx["plant"], K))


def libcosim_ssp(path: Path, T: float, Ts: float) -> Trajectory:
    """Run an SSP (an .ssp archive, or an .ssd file of an extracted one) in libcosim for T seconds at Ts."""
    from libcosimpy.CosimExecution import CosimExecution

    K = int(round(T / Ts))
    ex = CosimExecution.from_ssp_file(str(path))
    names = {i.name.decode(): i.index for i in ex.slave_infos()}
    return Trajectory(*_libcosim_record(ex, names["plant"], K))


# ---- Ecos --------------------------------------------------------------------------------------


def load_ecos() -> None:
    """Make ecospy's library loadable: it needs libtbb.so.12, which the `tbb` wheel installs into the venv.

    The library is loaded once with RTLD_GLOBAL, so that the dynamic linker
    finds it by its soname when ecospy loads libecosc.so.
    """
    files = importlib.metadata.files("tbb") or []
    libs = [f for f in files if f.name == "libtbb.so.12"]
    if not libs:
        raise RuntimeError("the tbb wheel installed no libtbb.so.12")
    ct.CDLL(str(libs[0].locate()), mode=ct.RTLD_GLOBAL)
    from ecospy import EcosLib

    EcosLib.set_log_level("warn")


def _ecos_run(sim: object, T: float, Ts: float, parameter_set: str | None) -> Trajectory:
    from ecospy import SimulationListener

    K = int(round(T / Ts))
    ids = [f"plant::{n}" for n in STATE]
    rows: list[list[float]] = []
    times: list[float] = []

    class Record(SimulationListener):
        def post(self, info: object) -> None:
            times.append(float(info.time))
            rows.append([sim.get_real(i) for i in ids])

    sim.add_listener("ntsmc-record", Record())
    sim.init(parameter_set=parameter_set)
    times.append(sim.get_time())
    rows.append([sim.get_real(i) for i in ids])
    sim.step(K)
    sim.terminate()
    sim.free()
    if len(rows) != K + 1:
        raise RuntimeError(f"Ecos made {len(rows) - 1} steps, expected {K}")
    return Trajectory(np.asarray(times), np.asarray(rows))


def ecos_loop(
    law: str,
    scenario: object,
    controller: Path,
    plant: Path,
    compensate_delay: bool = False,
    gains: Mapping[str, object] | None = None,
) -> Trajectory:
    """The closed loop (FMI 2.0 or 3.0 FMUs) in Ecos: fixed step Ts, start values (`gains` as cosimulate's) as
    an Ecos parameter set, each value of its variable's Python type (float, int, bool), which Ecos applies at
    init through the FMU's setter of that type."""
    from ecospy import EcosSimulation, EcosSimulationStructure

    paths = {"controller": controller, "plant": plant}
    ss = EcosSimulationStructure()
    for comp, p in paths.items():
        ss.add_model(comp, str(p))
    for a, av, b, bv in CONNECTIONS:
        ss.make_real_connection(f"{a}::{av}", f"{b}::{bv}")
    params: dict[str, float | int | bool] = {}
    for comp, values in start_values(law, scenario, paths, compensate_delay, gains).items():
        model = read_model(paths[comp])
        for name, value in values.items():
            cast = {"Real": float, "Integer": int, "Boolean": bool}[model.variables[name].type]
            params[f"{comp}::{name}"] = cast(value)
    ss.add_parameter_set("ntsmc", params)
    sim = EcosSimulation(structure=ss, step_size=float(scenario.Ts))
    return _ecos_run(sim, float(scenario.T), float(scenario.Ts), "ntsmc")


def ecos_ssp(path: Path, parameter_set: str, T: float, Ts: float) -> Trajectory:
    """Run an .ssp archive in Ecos (its SystemStructure.ssd) with the named parameter set applied at init."""
    from ecospy import EcosSimulation

    return _ecos_run(EcosSimulation(ssp_path=str(path), step_size=Ts), T, Ts, parameter_set)


def python() -> str:
    """The interpreter of the test run (for subprocesses)."""
    return sys.executable
