"""Drive the ntsmc controller FMU from a plant that is not the two-link arm.

The plant is a two-axis gantry (x horizontal, y vertical), two decoupled
masses with viscous friction and gravity on y:

    M q̈ + B q̇ + G = τ,   M = diag(m_x, m_y),  B = diag(b_x, b_y),  G = (0, m_y g).

The controller FMU is told `use_external_model = true`: at every communication
point the master gives it the nominal model as inputs, M0 (the 2×2 inertia,
row by row: M0[1,1], M0[1,2], M0[2,1], M0[2,2]) and h0 = B0 q̇ + G0 (the
Coriolis/friction/gravity vector), next to the measurement q, q̇. Its
built-in reference (50) is reshaped through its parameters `offset`,
`amplitude`, `omega`, `phase` (here in metres). The nominal model is 10 %
light on both masses, so the law has a model error to reject.

The loop is Gauss-Seidel (controller first, as `ntsmc cosim`): set q, q̇, M0,
h0; read τ; step the controller; integrate the plant over [t_k, t_k+1) with τ
held (RK4). Run it with

    ./run python examples/external_plant.py [path/to/ntsmc_controller_fmi2.fmu]

(default: the FMU that ntsmc built). It prints the tracking error.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

TS = 1e-4  # s, communication step = controller sample time
M_TRUE = np.array([2.0, 1.5])  # kg
B_TRUE = np.array([0.8, 0.5])  # N·s/m
G = 9.81
NOMINAL_SCALE = 0.9  # the controller's masses and friction are 10 % low


def plant_accel(q: np.ndarray, qdot: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """q̈ of the gantry: M⁻¹ (τ − B q̇ − G)."""
    return (tau - B_TRUE * qdot - np.array([0.0, M_TRUE[1] * G])) / M_TRUE


def rk4(q: np.ndarray, qdot: np.ndarray, tau: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """One RK4 step of (q, q̇) with τ held."""
    k1q, k1v = qdot, plant_accel(q, qdot, tau)
    k2q, k2v = qdot + h / 2 * k1v, plant_accel(q + h / 2 * k1q, qdot + h / 2 * k1v, tau)
    k3q, k3v = qdot + h / 2 * k2v, plant_accel(q + h / 2 * k2q, qdot + h / 2 * k2v, tau)
    k4q, k4v = qdot + h * k3v, plant_accel(q + h * k3q, qdot + h * k3v, tau)
    return q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q), qdot + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)


def run(fmu_path: str | Path, T: float = 3.0) -> dict[str, np.ndarray]:
    """Run the gantry under the controller FMU (FMI 2.0) for T seconds; return t, q, q_d, tau."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipdir = extract(str(fmu_path), unzipdir=tempfile.mkdtemp(prefix="ntsmc-example-"))
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipdir,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="controller",
    )
    try:
        fmu.instantiate()
        fmu.setBoolean([vr["use_external_model"]], [True])
        fmu.setInteger([vr["law"]], [0])  # ST-NTSMC (28)-(30) with Table 1's gains
        reference = {
            "offset[1]": 0.30,
            "offset[2]": 0.20,
            "amplitude[1]": 0.10,
            "amplitude[2]": 0.05,
            "omega": 1.0,
            "phase[1]": 0.0,
            "phase[2]": 1.5707963267948966,
        }
        fmu.setReal([vr[n] for n in reference], list(reference.values()))
        fmu.setupExperiment(startTime=0.0, stopTime=T)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()

        inputs = [
            vr[n]
            for n in (
                "q[1]",
                "q[2]",
                "qdot[1]",
                "qdot[2]",
                "M0[1,1]",
                "M0[1,2]",
                "M0[2,1]",
                "M0[2,2]",
                "h0[1]",
                "h0[2]",
            )
        ]
        outputs = [vr[n] for n in ("tau[1]", "tau[2]", "e[1]", "e[2]")]
        m0, b0 = NOMINAL_SCALE * M_TRUE, NOMINAL_SCALE * B_TRUE
        K = int(round(T / TS))
        q, qdot = np.array([0.0, 0.0]), np.array([0.0, 0.0])  # start at rest, away from the reference
        t_out, q_out, qd_out, tau_out = np.arange(K + 1) * TS, np.empty((K + 1, 2)), np.empty((K + 1, 2)), []
        for k in range(K + 1):
            h0 = b0 * qdot + np.array([0.0, m0[1] * G])  # nominal B0 q̇ + G0
            fmu.setReal(inputs, [*q, *qdot, m0[0], 0.0, 0.0, m0[1], *h0])
            tau1, tau2, e1, e2 = fmu.getReal(outputs)  # τ_k from q(t_k): direct feedthrough
            q_out[k], qd_out[k] = q, q - np.array([e1, e2])
            if k == K:
                break
            tau = np.array([tau1, tau2])
            tau_out.append(tau)
            fmu.doStep(currentCommunicationPoint=k * TS, communicationStepSize=TS)
            q, qdot = rk4(q, qdot, tau, TS)
        fmu.terminate()
        fmu.freeInstance()
    finally:
        shutil.rmtree(unzipdir, ignore_errors=True)
    return {"t": t_out, "q": q_out, "q_d": qd_out, "tau": np.asarray(tau_out)}


def main(argv: list[str]) -> None:
    if len(argv) > 1:
        path = Path(argv[1])
    else:
        from ntsmc.fmu import locate

        path = locate("controller", 2)
    res = run(path)
    e = np.abs(res["q"] - res["q_d"])
    late = res["t"] >= 2.0
    print(
        f"gantry under {path.name}: max |e| for t >= 2 s: x {e[late, 0].max():.2e} m, y {e[late, 1].max():.2e} m; "
        f"peak |tau| {np.abs(res['tau']).max(axis=0).round(2).tolist()} N"
    )


if __name__ == "__main__":
    main(sys.argv)
