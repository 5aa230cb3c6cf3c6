"""The closed loop in fmpy: the controller FMU drives the plant FMU through a Gauss-Seidel master written out.

    python examples/masters/fmpy_loop.py CONTROLLER.fmu PLANT.fmu

Both FMUs of one FMI version (2.0 or 3.0). At each communication point t_k the plant's q, q̇ are set on the
controller, its τ is read and set on the plant, then both step by the controller's Ts. Setting the inputs
before the read is Gauss-Seidel order: the loop has no delay and needs no `compensate_delay`. It runs the
paper's scenario for 2 s and prints the largest tracking error |q − q_d| of the last second.
"""

from __future__ import annotations

import sys
import tempfile

from fmpy import extract, instantiate_fmu, read_model_description

STATE = ("q[1]", "q[2]", "qdot[1]", "qdot[2]")  # plant outputs → controller inputs
TAU = ("tau[1]", "tau[2]")  # controller outputs → plant inputs
ERROR = ("e[1]", "e[2]")  # the controller's e = q − q_d, for the printout


def run(controller: str, plant: str, T: float = 2.0) -> float:
    """max |e| (rad) over the second half of a loop from 0 to T at the controller's sample time Ts."""
    md = {"controller": read_model_description(controller), "plant": read_model_description(plant)}
    vr = {name: {v.name: v.valueReference for v in m.modelVariables} for name, m in md.items()}
    Ts = float(next(v.start for v in md["controller"].modelVariables if v.name == "Ts"))
    fmi3 = md["controller"].fmiVersion.startswith("3")
    with tempfile.TemporaryDirectory() as tmp:
        fmu = {
            name: instantiate_fmu(extract(path, unzipdir=f"{tmp}/{name}"), md[name], fmi_type="CoSimulation")
            for name, path in (("controller", controller), ("plant", plant))
        }
        for f in fmu.values():
            if fmi3:
                f.enterInitializationMode(startTime=0.0)
            else:
                f.setupExperiment(startTime=0.0)
                f.enterInitializationMode()
            f.exitInitializationMode()
        c, p = fmu["controller"], fmu["plant"]
        get, put = (c.getFloat64, c.setFloat64) if fmi3 else (c.getReal, c.setReal)
        p_get, p_put = (p.getFloat64, p.setFloat64) if fmi3 else (p.getReal, p.setReal)
        steps, worst = round(T / Ts), 0.0
        for k in range(steps):
            put([vr["controller"][n] for n in STATE], p_get([vr["plant"][n] for n in STATE]))
            p_put([vr["plant"][n] for n in TAU], get([vr["controller"][n] for n in TAU]))
            if 2 * k >= steps:
                worst = max(worst, *map(abs, get([vr["controller"][n] for n in ERROR])))
            c.doStep(k * Ts, Ts)
            p.doStep(k * Ts, Ts)
        for f in fmu.values():
            f.terminate()
            f.freeInstance()
    return worst


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: python examples/masters/fmpy_loop.py CONTROLLER.fmu PLANT.fmu")
    print(f"max |q - q_d| over the last second: {run(sys.argv[1], sys.argv[2]):.3g} rad")
