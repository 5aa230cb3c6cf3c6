"""The closed loop in OSP libcosim (libcosimpy): a Jacobi master, so the controller compensates the delay.

    python examples/masters/libcosim_loop.py CONTROLLER_FMI2.fmu PLANT_FMI2.fmu

libcosim loads FMI 2.0 FMUs. It steps every FMU from t_k and then passes the outputs on, so the controller
reads q, q̇ one sample old: `compensate_delay = true` predicts them at t_k. The step is the controller's
Ts, in libcosim's nanoseconds. It runs the paper's scenario for 2 s and prints the final tracking error.
libcosim ignores FMI enumerations: CONTROLLER_FMI2 is the integer-coded twin (ntsmc_controller_int_fmi2.fmu),
whose law, anti_windup and discretisation `integer_initial_value` sets.
"""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
import zipfile

from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

CONNECTIONS = [("plant", f"{v}[{i}]", "controller") for v in ("q", "qdot") for i in (1, 2)]
CONNECTIONS += [("controller", f"tau[{i}]", "plant") for i in (1, 2)]


def sample_time(fmu: str) -> float:
    """The controller's Ts: the start value in its modelDescription.xml."""
    with zipfile.ZipFile(fmu) as z:
        var = next(v for v in ET.fromstring(z.read("modelDescription.xml")).iter() if v.get("name") == "Ts")
    return float(var[0].get("start") or 0.0)


def run(controller: str, plant: str, T: float = 2.0) -> list[float]:
    """|e| per joint (rad) after T seconds of the loop."""
    Ts = sample_time(controller)
    ex = CosimExecution.from_step_size(round(Ts * 1e9))
    idx = {
        name: ex.add_local_slave(CosimLocalSlave(fmu_path=path, instance_name=name))
        for name, path in (("controller", controller), ("plant", plant))
    }
    vr = {name: {v.name.decode(): v.reference for v in ex.slave_variables(i)} for name, i in idx.items()}
    ex.boolean_initial_value(idx["controller"], vr["controller"]["compensate_delay"], True)
    for source, var, sink in CONNECTIONS:
        ex.connect_real_variables(idx[source], vr[source][var], idx[sink], vr[sink][var])
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    ex.step(round(T / Ts))
    e = observer.last_real_values(idx["controller"], [vr["controller"]["e[1]"], vr["controller"]["e[2]"]])
    return [abs(x) for x in e]


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: python examples/masters/libcosim_loop.py CONTROLLER_FMI2.fmu PLANT_FMI2.fmu")
    print("|q - q_d| at t = 2 s: " + ", ".join(f"{x:.3g}" for x in run(sys.argv[1], sys.argv[2])) + " rad")
