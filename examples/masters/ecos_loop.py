"""The closed loop in Ecos (ecospy): a Jacobi master, so the controller compensates the delay.

    python examples/masters/ecos_loop.py CONTROLLER.fmu PLANT.fmu

Ecos runs FMI 2.0 and FMI 3.0 FMUs. It steps every FMU from t_k and then passes the outputs on, so the
controller reads q, q̇ one sample old: `compensate_delay = true` predicts them at t_k. The step is the
controller's Ts. It runs the paper's scenario for 2 s and prints the final tracking error. Ecos ignores FMI
enumerations: CONTROLLER is the integer-coded twin (ntsmc_controller_int_fmi3.fmu or _fmi2.fmu), whose law,
anti_windup and discretisation a parameter set can give as integers.
"""

from __future__ import annotations

import ctypes
import importlib.metadata
import sys
import xml.etree.ElementTree as ET
import zipfile

CONNECTIONS = [("plant", f"{v}[{i}]", "controller") for v in ("q", "qdot") for i in (1, 2)]
CONNECTIONS += [("controller", f"tau[{i}]", "plant") for i in (1, 2)]


def load_tbb() -> None:
    """Ecos's Linux library needs libtbb.so.12: load the one of the `tbb` wheel before ecospy."""
    if sys.platform.startswith("linux"):
        lib = next(f for f in importlib.metadata.files("tbb") or [] if f.name == "libtbb.so.12")
        ctypes.CDLL(str(lib.locate()), mode=ctypes.RTLD_GLOBAL)


def sample_time(fmu: str) -> float:
    """The controller's Ts: the start value in its modelDescription.xml (FMI 2.0 or 3.0)."""
    with zipfile.ZipFile(fmu) as z:
        var = next(v for v in ET.fromstring(z.read("modelDescription.xml")).iter() if v.get("name") == "Ts")
    return float(var.get("start") or var[0].get("start") or 0.0)


def run(controller: str, plant: str, T: float = 2.0) -> list[float]:
    """|e| per joint (rad) after T seconds of the loop."""
    load_tbb()
    from ecospy import EcosLib, EcosSimulation, EcosSimulationStructure  # after libtbb: it loads at import

    EcosLib.set_log_level("warn")
    Ts = sample_time(controller)
    ss = EcosSimulationStructure()
    ss.add_model("controller", controller)
    ss.add_model("plant", plant)
    for source, var, sink in CONNECTIONS:
        ss.make_real_connection(f"{source}::{var}", f"{sink}::{var}")
    ss.add_parameter_set("jacobi", {"controller::compensate_delay": True})
    sim = EcosSimulation(structure=ss, step_size=Ts)
    sim.init(parameter_set="jacobi")
    sim.step(round(T / Ts))
    e = [abs(sim.get_real(f"controller::e[{i}]")) for i in (1, 2)]
    sim.terminate()
    sim.free()
    return e


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: python examples/masters/ecos_loop.py CONTROLLER.fmu PLANT.fmu")
    print("|q - q_d| at t = 2 s: " + ", ".join(f"{x:.3g}" for x in run(sys.argv[1], sys.argv[2])) + " rad")
