"""Benchmark of the FMUs: controller doStep from C, the closed loop through fmpy and
through fmpy's container FMU, each side by side with the Python simulator.

(a) doStep from C: benchmarks/fmu_dostep.c, compiled here, loads the FMU
    binaries with dlopen and times fmi*DoStep alone (the step's own work: the
    controller's s_k and z for ST-NTSMC, nothing for the stateless laws, whose
    outputs are computed when read; the plant's RK4) and the whole per-step
    cycle (controller: set q, q̇; get τ, s, e, ė, z, which evaluates the law;
    plant: set τ; get q, q̇; and doStep), for every law and the plant, of the
    current FMUs and, in turns with them, of the FMUs built from a baseline
    commit (--baseline, default the commit before the libm reuse; built in a temporary directory),
    and, where valgrind is installed, the instructions per call of the ST-NTSMC
    controller's cycle and doStep and of the plant's doStep for both builds (a
    figure no machine load changes);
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
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from baseline import DEFAULT, Measured, bench_main, cc, load_average, tree  # noqa: E402

from ntsmc import fmu as nfmu  # noqa: E402
from ntsmc.binary import PLATFORM_DIR  # noqa: E402
from ntsmc.build import fmi_include_dir  # noqa: E402
from ntsmc.laws import LAW_NAMES  # noqa: E402
from ntsmc.scenarios import paper_scenario, run  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
HARNESS = ROOT / "benchmarks" / "fmu_dostep.c"
TS = 1e-4
T = 10.0
STEPS = int(round(T / TS))
LAW = "st-ntsmc"  # the paper's controller, for (b)-(d)
CONTAINER_STEP = 0.01  # s: communication step of the master driving the container (100 fixed steps inside)
TARGETS = {"doStep_ns": 200.0, "cycle_ns_st_ntsmc": 150.0, "fmpy_loop_s": 1.5, "container_s": 0.2}
CONTROLLER_OUT = ("tau[1]", "tau[2]", "s[1]", "s[2]", "e[1]", "e[2]", "edot[1]", "edot[2]", "z[1]", "z[2]")


# ---- (a) doStep from C ------------------------------------------------------------


def harness(v: int, work: Path) -> Path:
    exe = work / f"fmu_dostep_fmi{v}"
    subprocess.run(
        [
            cc(),
            "-std=c99",
            "-O2",
            "-Wall",
            "-Wextra",
            "-Wpedantic",
            "-Werror",
            f"-DFMI_VERSION={v}",
            f"-I{fmi_include_dir()}",
            str(HARNESS),
            "-ldl",
            "-lm",
            "-o",
            str(exe),
        ],
        check=True,
    )
    return exe


@dataclass(frozen=True)
class Binary:
    """An FMU's shared library, extracted, with what the harness needs to drive it."""

    so: Path
    token: str
    vr_law: str  # the harness's VR_LAW: the value reference, ":64" for an FMI 3.0 Enumeration (set as Int64)
    vr_in: int
    vr_out: int
    n_in: int
    n_out: int


def binary(fmu: Path, model: str, work: Path, tag: str) -> Binary:
    """The extracted binary of a controller or plant .fmu and its (contiguous) input and output references."""
    inf = nfmu.info(fmu)
    vr = {x.name: x.value_reference for x in inf.variables}
    ins, outs = (
        (("q[1]", "q[2]", "qdot[1]", "qdot[2]"), CONTROLLER_OUT)
        if model == "controller"
        else (("tau[1]", "tau[2]"), ("q[1]", "q[2]", "qdot[1]", "qdot[2]"))
    )
    q, out = [vr[n] for n in ins], [vr[n] for n in outs]
    assert q == list(range(q[0], q[0] + len(q))) and out == list(range(out[0], out[0] + len(out))), (
        "the harness needs contiguous value references"
    )
    unz = work / f"{tag}-{fmu.stem}"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(unz)
    so = unz / "binaries" / PLATFORM_DIR[2 if inf.fmi_version.startswith("2") else 3] / f"{inf.model_identifier}.so"
    fmi3 = not inf.fmi_version.startswith("2")
    law = next((x for x in inf.variables if x.name == "law"), None)
    vr_law = f"{law.value_reference}:64" if law and fmi3 and law.type == "Enumeration" else str(vr.get("law", 0))
    return Binary(so, inf.instantiation_token, vr_law, q[0], out[0], len(q), len(out))


def run_harness(exe: Path, b: Binary, law: int, steps: int, repeat: int) -> dict[str, list[float]]:
    argv = [
        str(exe),
        str(b.so),
        b.token,
        str(law),
        b.vr_law,
        str(b.vr_in),
        str(b.vr_out),
        str(steps),
        str(repeat),
        str(b.n_in),
        str(b.n_out),
    ]
    proc = subprocess.run(argv, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"doStep harness failed ({proc.returncode}): {proc.stderr}")
    return json.loads(proc.stdout)


def dostep_costs(
    exes: dict[int, Path], binaries: dict[str, dict[tuple[str, int], Binary]], steps: int, rounds: int
) -> dict[str, dict[str, dict[str, dict[str, float]]]]:
    """{fmi<v>: {case: {build: figures}}}: cases are the controller for every law and the plant; builds are
    "current" and, if given, "baseline", run in turns (rounds x 3 timed repeats each)."""
    out: dict[str, dict[str, dict[str, dict[str, float]]]] = {}
    cases = [("controller", law, nfmu.LAW_INDEX[law]) for law in LAW_NAMES] + [("plant", "plant", -1)]
    for v, exe in exes.items():
        out[f"fmi{v}"] = {}
        for model, case, law in cases:
            keys = ("doStep_ns", "cycle_ns", "doStep_cpu_ns", "cycle_cpu_ns")
            samples: dict[str, dict[str, list[float]]] = {k: {key: [] for key in keys} for k in binaries}
            for _ in range(rounds):
                for build, bins in binaries.items():
                    res = run_harness(exe, bins[model, v], law, steps, 3)
                    for key in keys:
                        samples[build][key] += res[key]
            out[f"fmi{v}"][case] = {
                build: {
                    **{key: statistics.median(x[key]) for key in keys},
                    "doStep_min_ns": min(x["doStep_ns"]),
                    "cycle_min_ns": min(x["cycle_ns"]),
                }
                for build, x in samples.items()
            }
            row = out[f"fmi{v}"][case]
            text = "  ".join(
                f"{b} doStep {r['doStep_ns']:.0f} ({r['doStep_cpu_ns']:.0f} CPU) "
                f"cycle {r['cycle_ns']:.0f} ({r['cycle_cpu_ns']:.0f} CPU) ns"
                for b, r in row.items()
            )
            print(f"  FMI {v} {case:<13} {text}", flush=True)
    return out


def instructions(exe: Path, b: Binary, law: int, what: str, steps: int = 5000) -> float | None:
    """Instructions per call of the harness's `what` loop ("cycle" or "doStep"), the harness's own share
    included (the same for every build), counted by valgrind's callgrind: a figure the machine's load does
    not change. None without valgrind."""
    if shutil.which("valgrind") is None:
        return None
    counts = []
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "callgrind.out"
        for n in (steps, 3 * steps):  # the difference removes loading, instantiation and set-up
            argv = [str(exe), str(b.so), b.token, str(law), b.vr_law, str(b.vr_in), str(b.vr_out), str(n), "1"]
            subprocess.run(
                ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", *argv, str(b.n_in), str(b.n_out), what],
                check=True,
                capture_output=True,
            )
            summary = next(line for line in out.read_text().splitlines() if line.startswith(("summary:", "totals:")))
            counts.append(int(summary.split()[1]))
    return (counts[1] - counts[0]) / (2 * steps)


def instruction_counts(
    exes: dict[int, Path], binaries: dict[str, dict[tuple[str, int], Binary]]
) -> dict[str, dict[str, dict[str, float | None]]]:
    """{fmi<v>: {what: {build: instructions per call}}} for the ST-NTSMC controller's cycle and doStep and the
    plant's doStep."""
    cases = (
        ("st-ntsmc cycle", "controller", "cycle"),
        ("st-ntsmc doStep", "controller", "doStep"),
        ("plant doStep", "plant", "doStep"),
    )
    out: dict[str, dict[str, dict[str, float | None]]] = {}
    for v, exe in exes.items():
        out[f"fmi{v}"] = {}
        for name, model, what in cases:
            law = nfmu.LAW_INDEX["st-ntsmc"] if model == "controller" else -1
            row = {build: instructions(exe, bins[model, v], law, what) for build, bins in binaries.items()}
            out[f"fmi{v}"][name] = row
            if row.get("current") is not None:
                text = "  ".join(f"{b} {n:.0f}" for b, n in row.items() if n is not None)
                print(f"  FMI {v} {name:<16} instructions per call: {text}", flush=True)
    return out


def baseline_fmus(rev: str, work: Path) -> dict[tuple[str, int], Path]:
    """The four FMUs built from the tree of commit `rev` (in work/, outside the timing)."""
    base = tree(rev, work / "baseline")
    env = dict(os.environ, PYTHONPATH=str(base) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    subprocess.run([sys.executable, "-m", "ntsmc.build"], cwd=base, env=env, check=True, capture_output=True)
    fmus = base / "build" / "out" / "fmus"
    return {(m, v): fmus / f"ntsmc_{m}_fmi{v}.fmu" for m in ("controller", "plant") for v in nfmu.FMI_VERSIONS}


# ---- (c) container FMU ---------------------------------------------------------------


def _as_fmi3_type(var: object, fmi: int) -> object:
    """The variable with the FMI 3.0 type name of the functions that access it: the container's configuration
    knows only those (fmpy writes an FMI 2.0 connection as type "Real", which the container refuses), and an
    Enumeration is set through fmi2SetInteger in FMI 2.0, through fmi3SetInt64 in FMI 3.0."""
    var = copy.copy(var)
    enumeration = "Int32" if fmi == 2 else "Int64"
    var.type = {"Real": "Float64", "Integer": "Int32", "Enumeration": enumeration}.get(var.type, var.type)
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
    cv, pv = ({x.name: _as_fmi3_type(x, v) for x in m.modelVariables} for m in (cmd, pmd))
    ctrl = Component(name="controller", filename=cpath, modelDescription=cmd)
    plant = Component(name="plant", filename=ppath, modelDescription=pmd)
    state = ["q[1]", "q[2]", "qdot[1]", "qdot[2]"]
    law = ModelVariable(
        type=cv["law"].type,
        variability="fixed",
        causality="parameter",
        initial="exact",
        name="law",
        start=str(nfmu.LAW_INDEX[LAW]),
    )
    # the container numbers its variables in this order: keep the mapping dict in the same order
    mappings: dict = {law: [(ctrl, cv["law"])]}
    outputs = []
    for comp, vars_, names in ((plant, pv, state), (ctrl, cv, ["tau[1]", "tau[2]", "z[1]", "z[2]"])):
        for n in names:
            mv = ModelVariable(
                type="Float64",
                variability="continuous",
                causality="output",
                initial="calculated",
                name=f"{comp.name}.{n}",
            )
            outputs.append(mv)
            mappings[mv] = [(comp, vars_[n])]
    time_var = ModelVariable(type="Float64", variability="continuous", causality="independent", name="time")
    md = ModelDescription(
        fmiVersion="3.0",
        modelName="ntsmc_closed_loop",
        instantiationToken="{ntsmc-closed-loop}",
        defaultExperiment=DefaultExperiment(startTime="0", stopTime=str(T), stepSize=str(TS)),
        coSimulation=CoSimulation(fixedInternalStepSize=TS),
        modelVariables=[time_var, law, *outputs],
    )
    to_ctrl = Connection(plant, [pv[n] for n in state], ctrl, [cv[n] for n in state])
    to_plant = Connection(ctrl, [cv["tau[1]"], cv["tau[2]"]], plant, [pv["tau[1]"], pv["tau[2]"]])
    conns = [to_plant, to_ctrl] if reversed_order else [to_ctrl, to_plant]
    cfg = Configuration(
        parallelDoStep=False,
        modelDescription=md,
        components=[ctrl, plant],
        connections=conns,
        variableMappings=mappings,
    )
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


def _print_dostep(dostep: dict[str, dict[str, dict[str, dict[str, float]]]]) -> None:
    """(a) with the baseline beside the current build: medians in ns, and current / baseline."""
    print("| (a) from C, ns (median) | FMI 2.0 current | baseline | ratio | FMI 3.0 current | baseline | ratio |")
    print("|---|---|---|---|---|---|---|")
    for case in dostep["fmi2"]:
        for key, what in (
            ("cycle_ns", "set + get + doStep cycle"),
            ("cycle_cpu_ns", "cycle, CPU time"),
            ("doStep_ns", "doStep alone"),
            ("doStep_cpu_ns", "doStep alone, CPU time"),
        ):
            cells = []
            for v in ("fmi2", "fmi3"):
                row = dostep[v][case]
                cur, base = row["current"][key], row.get("baseline", {}).get(key)
                cells += [
                    f"{cur:.0f}",
                    "" if base is None else f"{base:.0f}",
                    "" if base is None else f"{cur / base:.2f}",
                ]
            name = f"plant {what}" if case == "plant" else f"controller {case}, {what}"
            print(f"| {name} | " + " | ".join(cells) + " |")


def options(ap: argparse.ArgumentParser) -> None:
    """The rounds of each part and --only-dostep, beside bench_main's --baseline and --no-baseline."""
    ap.add_argument("--repeat", type=int, default=5, help="rounds of (b) and (c) (medians reported)")
    ap.add_argument("--python-repeat", type=int, default=3, help="rounds that also run the Python simulator")
    ap.add_argument("--dostep-steps", type=int, default=200_000, help="doStep calls per timed repeat in (a)")
    ap.add_argument("--dostep-rounds", type=int, default=5, help="rounds of (a), 3 timed repeats per build each")
    ap.add_argument("--only-dostep", action="store_true", help="run (a) only (and keep the other figures of fmu.json)")


def bench(args: argparse.Namespace, work: Path, rev: str | None) -> Measured:
    """(a) to (d); the record of benchmarks/results/fmu.json (with --only-dostep: its other figures kept)."""
    sc = paper_scenario()
    load_before = load_average()
    fmus = {"current": {(m, v): nfmu.locate(m, v) for m in ("controller", "plant") for v in nfmu.FMI_VERSIONS}}
    if rev is not None:
        print(f"building the FMUs of the baseline {rev[:10]} ...", flush=True)
        fmus["baseline"] = baseline_fmus(rev, work)
    bins = {b: {k: binary(p, k[0], work, b) for k, p in f.items()} for b, f in fmus.items()}
    exes = {v: harness(v, work) for v in nfmu.FMI_VERSIONS}
    print(f"(a) doStep from C, {' and '.join(bins)} in turns ...", flush=True)
    dostep = dostep_costs(exes, bins, args.dostep_steps, args.dostep_rounds)
    print("(a) instructions per call (callgrind; the harness's own share included) ...", flush=True)
    dostep_instructions = instruction_counts(exes, bins)
    if args.only_dostep:
        out = ROOT / "benchmarks" / "results" / "fmu.json"
        old = json.loads(out.read_text()) if out.is_file() else {}
        load_after = load_average()
        old.update(
            dostep=dostep,
            dostep_instructions=dostep_instructions,
            dostep_load_average_before_after=[load_before, load_after],
            dostep_baseline=None if rev is None else {"rev": args.baseline, "commit": rev},
            targets=TARGETS,
        )

        def show_dostep() -> None:
            _print_dostep(dostep)
            print(f"load average before / after: {load_before} / {load_after}")

        return Measured(old, show_dostep)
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
        print(
            f"round {r + 1}/{rounds}: (b) fmpy, (c) container" + (", (d) Python" if r < args.python_repeat else ""),
            flush=True,
        )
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

    py_med = statistics.median(python)
    med = statistics.median
    result = {
        "machine": platform.platform(),
        "python": platform.python_version(),
        "law": LAW,
        "scenario": "paper",
        "steps": STEPS,
        "Ts": TS,
        "T": T,
        "repeat": args.repeat,
        "python_repeat": args.python_repeat,
        "targets": TARGETS,
        "python_simulator_s": py_med,
        "python_simulator_runs_s": python,
        "python_vs_native_max_dq_rad": dq_python,
        "dostep": dostep,
        "dostep_instructions": dostep_instructions,
        "dostep_baseline": None if rev is None else {"rev": args.baseline, "commit": rev},
        "load_average_before_after": [load_before, load_average()],
        "fmpy": {
            f"fmi{v}": {
                "loop_s": med(fmpy_loop[v]),
                "total_s": med(fmpy_total[v]),
                "runs_loop_s": fmpy_loop[v],
                "ratio_python_over_loop": py_med / med(fmpy_loop[v]),
                "max_dq_vs_native_rad": dq_fmpy[v],
            }
            for v in nfmu.FMI_VERSIONS
        },
        "container": {
            f"fmi{v}": {
                "loop_s": med(cont_loop[v]),
                "total_s": med(cont_total[v]),
                "runs_loop_s": cont_loop[v],
                "ratio_python_over_loop": py_med / med(cont_loop[v]),
                "max_dq_vs_native_rad": dq_cont[v],
            }
            for v in nfmu.FMI_VERSIONS
        },
        "container_semantics": (
            "fmpy container FMU, connections plant.q,qdot -> controller then controller.tau -> plant, fixed step "
            "Ts: each fixed step, both FMUs doStep with their inputs, then the connections are updated in that "
            "order; the controller has direct feedthrough, so the tau handed to the plant is u_{k+1} computed from "
            "q(t_{k+1}): no delay, the semantics of ntsmc.simulate (compared at every 0.01 s with the native "
            "engine). With the connections listed the other way round tau is read before q arrives (one-step "
            "measurement delay)."
        ),
        "container_reversed_order_max_dq_vs_no_delay_rad": dq_reversed,
        "container_fmi3_note": (
            "with FMI 3.0 components the container formats a text for every FMI call it makes (its call "
            "logging), which costs more than the two FMUs' own work; the FMI 2.0 components do not pay it"
        ),
    }
    return Measured(result, lambda: show(result))


def show(result: dict[str, Any]) -> None:
    """The table of (a) to (d) and the trajectories' agreement, from the record."""
    dostep, py_med = result["dostep"], result["python_simulator_s"]
    dq_fmpy = {v: result["fmpy"][f"fmi{v}"]["max_dq_vs_native_rad"] for v in nfmu.FMI_VERSIONS}
    dq_cont = {v: result["container"][f"fmi{v}"]["max_dq_vs_native_rad"] for v in nfmu.FMI_VERSIONS}
    dq_python = result["python_vs_native_max_dq_rad"]
    dq_reversed = result["container_reversed_order_max_dq_vs_no_delay_rad"]
    per_step_py_ns = py_med / STEPS * 1e9
    print()
    print(
        f"FMU benchmark, paper scenario, {LAW}, {STEPS:,} steps of Ts = {TS:g} s; medians; "
        f"Python simulator {py_med:.2f} s ({per_step_py_ns / 1e3:.0f} µs/step)"
    )
    print()
    print("| measurement | FMI 2.0 | FMI 3.0 | target | Python simulator / this |")
    print("|---|---|---|---|---|")
    for law in LAW_NAMES:
        a2, a3 = dostep["fmi2"][law]["current"], dostep["fmi3"][law]["current"]
        print(
            f"| (a) controller doStep, {law} (ns/call; min) | {a2['doStep_ns']:.0f} ({a2['doStep_min_ns']:.0f}) | "
            f"{a3['doStep_ns']:.0f} ({a3['doStep_min_ns']:.0f}) | "
            f"≤ {TARGETS['doStep_ns']:.0f} | {per_step_py_ns / a3['doStep_ns']:,.0f}× (per step) |"
        )
    for law in LAW_NAMES:
        a2, a3 = dostep["fmi2"][law]["current"], dostep["fmi3"][law]["current"]
        target = f"≤ {TARGETS['cycle_ns_st_ntsmc']:.0f}" if law == "st-ntsmc" else ""
        print(
            f"| (a) set + get + doStep cycle, {law} (ns) | {a2['cycle_ns']:.0f} | {a3['cycle_ns']:.0f} | {target} | |"
        )
    print()
    _print_dostep(dostep)
    f2, f3 = result["fmpy"]["fmi2"], result["fmpy"]["fmi3"]
    print(
        f"| (b) 10 s loop through fmpy, step loop (s) | {f2['loop_s']:.3f} | {f3['loop_s']:.3f} | "
        f"≤ {TARGETS['fmpy_loop_s']} | {f2['ratio_python_over_loop']:.0f}× / {f3['ratio_python_over_loop']:.0f}× |"
    )
    print(
        f"| (b) same, whole call incl. extraction and instantiation (s) | {f2['total_s']:.3f} | {f3['total_s']:.3f} "
        f"| | |"
    )
    c2, c3 = result["container"]["fmi2"], result["container"]["fmi3"]
    print(
        f"| (c) 10 s loop in fmpy's container FMU (s) | {c2['loop_s']:.3f} | {c3['loop_s']:.3f} | "
        f"≤ {TARGETS['container_s']} | {c2['ratio_python_over_loop']:.0f}× / {c3['ratio_python_over_loop']:.0f}× |"
    )
    print(
        f"| (c) same, whole call incl. extraction and instantiation (s) | {c2['total_s']:.3f} | {c3['total_s']:.3f} "
        f"| | |"
    )
    print(f"| (d) Python simulator, 10 s (s) | {py_med:.2f} | | | 1× |")
    print()
    print(
        f"max |Δq| vs the native engine over 10 s: fmpy loop {dq_fmpy[2]:.1e} / {dq_fmpy[3]:.1e} rad, "
        f"container {dq_cont[2]:.1e} / {dq_cont[3]:.1e} rad (no delay, at every 0.01 s), Python simulator "
        f"{dq_python:.1e} rad; container with the connections reversed (one-step delay): {dq_reversed:.1e} rad"
    )
    print(
        "(c) with FMI 3.0 components the container formats a log text for every FMI call it makes, "
        "which dominates its time; the FMUs' own cost is the FMI 2.0 figure."
    )


def main() -> None:
    bench_main(
        __doc__,
        "fmu",
        bench,
        baseline=DEFAULT,
        baseline_help="commit whose FMUs (a) times beside the current ones",
        options=options,
        indent=1,
        final_newline=False,
    )


if __name__ == "__main__":
    main()
