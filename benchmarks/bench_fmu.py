"""Benchmark of the FMUs: controller doStep from C, the closed loop through fmpy and
through fmpy's container FMU, each side by side with the Python simulator.

(a) controller doStep: benchmarks/fmu_dostep.c, compiled here, loads the
    controller FMU's binary with dlopen and times fmi*DoStep alone (the step's
    own work: s_k and z for ST-NTSMC, nothing for the stateless laws, whose
    outputs are computed when read) and the whole per-step cycle (set q, q̇;
    get τ, s, e, ė, z, which evaluates the law; doStep), for every law;
(b) the 10 s paper scenario (Ts = 1e-4 s: 100,000 macro steps, two FMUs)
    through fmpy with `ntsmc.fmu.cosimulate` (wall time of the step loop, and of
    the whole call with extraction and instantiation);
(c) the same loop inside fmpy's container FMU (fmpy.container_fmu), which couples
    the two FMUs in compiled code, driven with 1000 communication steps of 0.01 s;
    its result is compared with the native simulator with the same coupling;
(d) the Python simulator (ntsmc.simulate, the oracle) on the same scenario.

Medians over --repeat rounds; every round runs (b), (c) and (d) one after the
other so that the ratios compare runs made under the same machine load.
Writes benchmarks/results/fmu.json and prints a markdown table.

    .venv/bin/python benchmarks/bench_fmu.py [--repeat 5] [--python-repeat 3]
"""

from __future__ import annotations

import argparse
import copy
import json
import platform
import shutil
import statistics
import subprocess
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np

from ntsmc import fmu as nfmu
from ntsmc.build import fmi_include_dir
from ntsmc.laws import LAW_NAMES
from ntsmc.scenarios import paper_scenario, run

ROOT = Path(__file__).resolve().parent.parent
HARNESS = ROOT / "benchmarks" / "fmu_dostep.c"
TS = 1e-4
T = 10.0
STEPS = int(round(T / TS))
LAW = "st-ntsmc"  # the paper's controller, for (b)-(d)
CONTAINER_STEP = 0.01  # s: communication step of the master driving the container (100 fixed steps inside)
TARGETS = {"doStep_ns": 200.0, "fmpy_loop_s": 1.5, "container_s": 0.2}  # issue 3, performance


# ---- (a) doStep from C ------------------------------------------------------------


def harness(v: int, work: Path) -> Path:
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise SystemExit("a C compiler (cc or gcc) is needed for the doStep harness")
    exe = work / f"fmu_dostep_fmi{v}"
    subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror", f"-DFMI_VERSION={v}",
                    f"-I{fmi_include_dir()}", str(HARNESS), "-ldl", "-lm", "-o", str(exe)], check=True)  # fmt: skip
    return exe


def dostep_costs(v: int, work: Path, steps: int, repeat: int) -> dict[str, dict[str, float]]:
    exe = harness(v, work)
    path = nfmu.locate("controller", v)
    inf = nfmu.info(path)
    vr = {x.name: x.value_reference for x in inf.variables}
    q = [vr[n] for n in ("q[1]", "q[2]", "qdot[1]", "qdot[2]")]
    out = [vr[n] for n in ("tau[1]", "tau[2]", "s[1]", "s[2]", "e[1]", "e[2]", "edot[1]", "edot[2]", "z[1]", "z[2]")]
    assert q == list(range(q[0], q[0] + 4)) and out == list(range(out[0], out[0] + 10)), "harness needs contiguous vrs"
    unz = work / f"controller{v}"
    with zipfile.ZipFile(path) as z:
        z.extractall(unz)
    so = unz / "binaries" / ("linux64" if v == 2 else "x86_64-linux") / f"{inf.model_identifier}.so"  # the host's
    rows = {}
    for law in LAW_NAMES:
        proc = subprocess.run([str(exe), str(so), inf.instantiation_token, str(nfmu.LAW_INDEX[law]), str(vr["law"]),
                               str(q[0]), str(out[0]), str(steps), str(repeat)], capture_output=True, text=True)  # fmt: skip
        if proc.returncode != 0:
            raise SystemExit(f"doStep harness failed ({proc.returncode}): {proc.stderr}")
        res = json.loads(proc.stdout)
        rows[law] = {"doStep_ns": statistics.median(res["doStep_ns"]), "cycle_ns": statistics.median(res["cycle_ns"]),
                     "doStep_min_ns": min(res["doStep_ns"]), "cycle_min_ns": min(res["cycle_ns"])}  # fmt: skip
    return rows


# ---- (c) container FMU ---------------------------------------------------------------


def _as_fmi3_type(var: object) -> object:
    """The variable with its FMI 3.0 type name: the container's configuration knows only those
    (fmpy writes an FMI 2.0 connection as type "Real", which the container refuses)."""
    var = copy.copy(var)
    var.type = {"Real": "Float64", "Integer": "Int32"}.get(var.type, var.type)
    return var


def container_fmu(v: int, work: Path, reversed_order: bool = False) -> Path:
    """A container FMU (FMI 3.0) holding the controller and plant FMUs of FMI version v.

    fmpy's container steps every component with its current inputs, then
    updates the connections one after the other in the listed order. Listed
    plant → controller first, the controller gets q(t_k+1) before its τ is
    read (direct feedthrough), so τ(t_k+1) is u_k+1 of the fresh state: no
    delay, the semantics of ntsmc.simulate. `reversed_order` lists
    controller → plant first: τ is then read before q arrives (a one-step
    measurement delay), shown for contrast.
    """
    from fmpy import read_model_description
    from fmpy.container_fmu.cli import create_container_fmu
    from fmpy.container_fmu.config import Component, Configuration, Connection
    from fmpy.model_description import CoSimulation, DefaultExperiment, ModelDescription, ModelVariable

    cpath, ppath = nfmu.locate("controller", v), nfmu.locate("plant", v)
    cmd, pmd = read_model_description(str(cpath)), read_model_description(str(ppath))
    cv, pv = ({x.name: _as_fmi3_type(x) for x in m.modelVariables} for m in (cmd, pmd))
    ctrl = Component(name="controller", filename=cpath, modelDescription=cmd)
    plant = Component(name="plant", filename=ppath, modelDescription=pmd)
    state = ["q[1]", "q[2]", "qdot[1]", "qdot[2]"]
    law = ModelVariable(type="Int32", variability="fixed", causality="parameter", initial="exact", name="law",
                        start=str(nfmu.LAW_INDEX[LAW]))  # fmt: skip
    # the container numbers its variables in this order: keep the mapping dict in the same order
    mappings: dict = {law: [(ctrl, cv["law"])]}
    outputs = []
    for comp, vars_, names in ((plant, pv, state), (ctrl, cv, ["tau[1]", "tau[2]", "z[1]", "z[2]"])):
        for n in names:
            mv = ModelVariable(type="Float64", variability="continuous", causality="output", initial="calculated",
                               name=f"{comp.name}.{n}")  # fmt: skip
            outputs.append(mv)
            mappings[mv] = [(comp, vars_[n])]
    time_var = ModelVariable(type="Float64", variability="continuous", causality="independent", name="time")
    md = ModelDescription(
        fmiVersion="3.0", modelName="ntsmc_closed_loop", instantiationToken="{ntsmc-closed-loop}",
        defaultExperiment=DefaultExperiment(startTime="0", stopTime=str(T), stepSize=str(TS)),
        coSimulation=CoSimulation(fixedInternalStepSize=TS), modelVariables=[time_var, law, *outputs],
    )  # fmt: skip
    to_ctrl = Connection(plant, [pv[n] for n in state], ctrl, [cv[n] for n in state])
    to_plant = Connection(ctrl, [cv["tau[1]"], cv["tau[2]"]], plant, [pv["tau[1]"], pv["tau[2]"]])
    conns = [to_plant, to_ctrl] if reversed_order else [to_ctrl, to_plant]
    cfg = Configuration(parallelDoStep=False, modelDescription=md, components=[ctrl, plant], connections=conns,
                        variableMappings=mappings)  # fmt: skip
    unz = work / f"container{v}{'r' if reversed_order else ''}"
    unz.mkdir()
    out = work / f"ntsmc_closed_loop_fmi{v}{'_reversed' if reversed_order else ''}.fmu"
    create_container_fmu(cfg, unz, out)
    return out


def run_container(path: Path) -> tuple[float, float, np.ndarray, np.ndarray]:
    """(loop wall s, total wall s, times, q rows) of the container over 10 s in steps of CONTAINER_STEP."""
    t0 = time.perf_counter()
    with nfmu.Slave(path, "loop") as s:
        s.initialize(0.0, T)
        n = int(round(T / CONTAINER_STEP))
        names = ["plant.q[1]", "plant.q[2]"]
        q = np.empty((n + 1, 2))
        q[0] = s.get(names)
        step = s.fmu.doStep
        t1 = time.perf_counter()
        for j in range(n):
            step(currentCommunicationPoint=j * CONTAINER_STEP, communicationStepSize=CONTAINER_STEP)
            q[j + 1] = s.get(names)
        t2 = time.perf_counter()
    return t2 - t1, time.perf_counter() - t0, np.arange(n + 1) * CONTAINER_STEP, q


# ---- main -------------------------------------------------------------------------


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=5, help="rounds of (b) and (c) (medians reported)")
    ap.add_argument("--python-repeat", type=int, default=3, help="rounds that also run the Python simulator (~10 s each)")
    ap.add_argument("--dostep-steps", type=int, default=200_000, help="doStep calls per timed repeat in (a)")
    args = ap.parse_args()
    sc = paper_scenario()
    work = Path(tempfile.mkdtemp(prefix="ntsmc-bench-fmu-"))
    try:
        print("(a) controller doStep from C ...", flush=True)
        dostep = {v: dostep_costs(v, work, args.dostep_steps, 7) for v in nfmu.FMI_VERSIONS}
        containers = {v: container_fmu(v, work) for v in nfmu.FMI_VERSIONS}
        reversed_c = container_fmu(3, work, reversed_order=True)
        native_ref = run(sc, LAW, engine="native")
        fmpy_loop: dict[int, list[float]] = {v: [] for v in nfmu.FMI_VERSIONS}
        fmpy_total: dict[int, list[float]] = {v: [] for v in nfmu.FMI_VERSIONS}
        cont_loop: dict[int, list[float]] = {v: [] for v in nfmu.FMI_VERSIONS}
        cont_total: dict[int, list[float]] = {v: [] for v in nfmu.FMI_VERSIONS}
        python: list[float] = []
        dq_python = float("nan")
        dq_fmpy: dict[int, float] = {}
        dq_cont: dict[int, float] = {}
        rounds = max(args.repeat, args.python_repeat)
        for r in range(rounds):
            print(f"round {r + 1}/{rounds}: (b) fmpy, (c) container" + (", (d) Python" if r < args.python_repeat
                                                                        else ""), flush=True)  # fmt: skip
            for v in nfmu.FMI_VERSIONS:
                if r < args.repeat:
                    t0 = time.perf_counter()
                    res = nfmu.cosimulate(LAW, v, sc)
                    fmpy_total[v].append(time.perf_counter() - t0)
                    fmpy_loop[v].append(float(res.meta["wall_s"]))
                    dq_fmpy[v] = float(np.max(np.abs(res.q - native_ref.q)))
                    loop, total, tt, q = run_container(containers[v])
                    cont_loop[v].append(loop)
                    cont_total[v].append(total)
                    idx = np.round(tt / TS).astype(int)
                    dq_cont[v] = float(np.max(np.abs(q - native_ref.q[idx])))
            if r < args.python_repeat:
                t0 = time.perf_counter()
                py = run(sc, LAW, engine="python")
                python.append(time.perf_counter() - t0)
                dq_python = float(np.max(np.abs(py.q - native_ref.q)))
        _, _, tt, q_rev = run_container(reversed_c)
        dq_reversed = float(np.max(np.abs(q_rev - native_ref.q[np.round(tt / TS).astype(int)])))
    finally:
        shutil.rmtree(work, ignore_errors=True)

    py_med = statistics.median(python)
    med = statistics.median
    result = {
        "machine": platform.platform(), "python": platform.python_version(), "law": LAW, "scenario": "paper",
        "steps": STEPS, "Ts": TS, "T": T, "repeat": args.repeat, "python_repeat": args.python_repeat,
        "targets": TARGETS,
        "python_simulator_s": py_med, "python_simulator_runs_s": python,
        "python_vs_native_max_dq_rad": dq_python,
        "dostep": {f"fmi{v}": dostep[v] for v in dostep},
        "fmpy": {f"fmi{v}": {"loop_s": med(fmpy_loop[v]), "total_s": med(fmpy_total[v]), "runs_loop_s": fmpy_loop[v],
                             "ratio_python_over_loop": py_med / med(fmpy_loop[v]),
                             "max_dq_vs_native_rad": dq_fmpy[v]} for v in nfmu.FMI_VERSIONS},
        "container": {f"fmi{v}": {"loop_s": med(cont_loop[v]), "total_s": med(cont_total[v]),
                                  "runs_loop_s": cont_loop[v], "ratio_python_over_loop": py_med / med(cont_loop[v]),
                                  "max_dq_vs_native_rad": dq_cont[v]} for v in nfmu.FMI_VERSIONS},
        "container_semantics": (
            "fmpy container FMU, connections plant.q,qdot -> controller then controller.tau -> plant, fixed step "
            "Ts: each fixed step, both FMUs doStep with their inputs, then the connections are updated in that "
            "order; the controller has direct feedthrough, so the tau handed to the plant is u_{k+1} computed from "
            "q(t_{k+1}): no delay, the semantics of ntsmc.simulate (compared at every 0.01 s with the native "
            "engine). With the connections listed the other way round tau is read before q arrives (one-step "
            "measurement delay)."),
        "container_reversed_order_max_dq_vs_no_delay_rad": dq_reversed,
        "container_fmi3_note": (
            "with FMI 3.0 components the container formats a text for every FMI call it makes (its call "
            "logging), which costs more than the two FMUs' own work; the FMI 2.0 components do not pay it"),
    }  # fmt: skip
    out = ROOT / "benchmarks" / "results" / "fmu.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1))

    per_step_py_ns = py_med / STEPS * 1e9
    print()
    print(f"FMU benchmark, paper scenario, {LAW}, {STEPS:,} steps of Ts = {TS:g} s; medians; "
          f"Python simulator {py_med:.2f} s ({per_step_py_ns / 1e3:.0f} µs/step)")  # fmt: skip
    print()
    print("| measurement | FMI 2.0 | FMI 3.0 | target | Python simulator / this |")
    print("|---|---|---|---|---|")
    for law in LAW_NAMES:
        a2, a3 = dostep[2][law], dostep[3][law]
        print(f"| (a) controller doStep, {law} (ns/call; min) | {a2['doStep_ns']:.0f} ({a2['doStep_min_ns']:.0f}) | "
              f"{a3['doStep_ns']:.0f} ({a3['doStep_min_ns']:.0f}) | "
              f"≤ {TARGETS['doStep_ns']:.0f} | {per_step_py_ns / a3['doStep_ns']:,.0f}× (per step) |")  # fmt: skip
    for law in LAW_NAMES:
        a2, a3 = dostep[2][law], dostep[3][law]
        print(f"| (a) set + get + doStep cycle, {law} (ns) | {a2['cycle_ns']:.0f} | {a3['cycle_ns']:.0f} | | |")
    f2, f3 = result["fmpy"]["fmi2"], result["fmpy"]["fmi3"]
    print(f"| (b) 10 s loop through fmpy, step loop (s) | {f2['loop_s']:.3f} | {f3['loop_s']:.3f} | "
          f"≤ {TARGETS['fmpy_loop_s']} | {f2['ratio_python_over_loop']:.0f}× / {f3['ratio_python_over_loop']:.0f}× |")
    print(f"| (b) same, whole call incl. extraction and instantiation (s) | {f2['total_s']:.3f} | {f3['total_s']:.3f} "
          f"| | |")  # fmt: skip
    c2, c3 = result["container"]["fmi2"], result["container"]["fmi3"]
    print(f"| (c) 10 s loop in fmpy's container FMU (s) | {c2['loop_s']:.3f} | {c3['loop_s']:.3f} | "
          f"≤ {TARGETS['container_s']} | {c2['ratio_python_over_loop']:.0f}× / {c3['ratio_python_over_loop']:.0f}× |")
    print(f"| (c) same, whole call incl. extraction and instantiation (s) | {c2['total_s']:.3f} | {c3['total_s']:.3f} "
          f"| | |")  # fmt: skip
    print(f"| (d) Python simulator, 10 s (s) | {py_med:.2f} | | | 1× |")
    print()
    print(f"max |Δq| vs the native engine over 10 s: fmpy loop {dq_fmpy[2]:.1e} / {dq_fmpy[3]:.1e} rad, "
          f"container {dq_cont[2]:.1e} / {dq_cont[3]:.1e} rad (no delay, at every 0.01 s), Python simulator "
          f"{dq_python:.1e} rad; container with the connections reversed (one-step delay): {dq_reversed:.1e} rad")
    print("(c) with FMI 3.0 components the container formats a log text for every FMI call it makes, "
          "which dominates its time; the FMUs' own cost is the FMI 2.0 figure.")
    print(f"wrote {out.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
