"""The sample clock from the master's side: the clocked controller FMUs in a loop with the plant FMU.

The clocked controllers (``ntsmc_controller_clocked_fmi3.fmu``, two joints, and
``ntsmc_controller_n_clocked_fmi3.fmu``, arrays sized by ``n``) declare the law's sample time Ts as an
FMI 3.0 time-based periodic input clock, ``sample_clock`` (intervalVariability ``fixed``: its interval is
the fixed parameter Ts, read with ``fmi3GetIntervalDecimal`` in initialization mode; its shift is 0). Their
inputs q, q̇, ... and outputs τ, s, e, ė, z are clocked variables: accessed only while the clock ticks. At
the tick t_k the master sets q(t_k), q̇(t_k), reads τ_k = u(t_k, q(t_k), q̇(t_k), z_k) and lets the FMU
advance z_k → z_k+1 (docs/equations.md, (30)); the clock makes the plant's output at t_k reach the law at
t_k, so the loop is the delay-free sampled-data loop of ntsmc.simulate with no `compensate_delay`.

`cosimulate_clocked` runs that loop through fmpy's FMI 3.0 interfaces in one of `CLOCK_MODES`, following
the call sequences of the FMI 3.0 reference importers (Reference-FMUs, examples/cs_event_mode.c and
examples/scs_synchronous.c):

* ``event-mode``: Co-Simulation instantiated with eventModeUsed; at each tick event mode, fmi3SetClock,
  the inputs, the outputs, fmi3UpdateDiscreteStates (the state update), fmi3EnterStepMode, then fmi3DoStep
  to the next tick (which reports eventHandlingNeeded there);
* ``scheduled``: Scheduled Execution; at each tick the inputs, fmi3ActivateModelPartition(sample_clock,
  t_k), the outputs. The activation also advances the state, so z read after it is z_k+1, the state the
  next tick starts from; z_k is read before it.

The plant FMU is the plain Co-Simulation one, stepped from tick to tick with the torque of the tick.
"""

from __future__ import annotations

import re
import tempfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ntsmc.errors import FMUError
from ntsmc.fmu import controller_parameters, fmu_dir, locate_clocked, plant_parameters
from ntsmc.laws import LAW_NAMES
from ntsmc.result import SimulationResult
from ntsmc.scenarios import paper_scenario

CLOCK_MODES = ("event-mode", "scheduled")
CLOCK_NAME = "sample_clock"  # ntsmc.fmu_xml.CLOCK_NAME, the clock of the clocked controllers
_STATE = ("q", "qdot")  # plant outputs -> controller inputs, two joints each
_OUTPUTS = ("tau", "s", "e", "edot", "z")
_ELEMENT = re.compile(r"^(\w+)\[(\d+)\]$")


class _Variables:
    """Value references and types of one FMU's description, by variable name (an element q[1] of an array
    controller is element 0 of its array q)."""

    def __init__(self, md: object) -> None:
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.type = {v.name: v.type for v in md.modelVariables}

    def refs(self, names: tuple[str, ...], arrays: bool) -> list[int]:
        """The value references of q[1], q[2], ... for names (q, ...): of the arrays, or of every element."""
        if arrays:
            return [self.vr[n] for n in names]
        return [self.vr[f"{n}[{j}]"] for n in names for j in (1, 2)]


def _set_start(fmu: object, var: _Variables, start: Mapping[str, object], arrays: bool) -> None:
    """Set each start value by its type; with arrays, the elements name[j] of one array in one call."""
    grouped: dict[str, list[object]] = {}
    for name, value in start.items():
        m = _ELEMENT.match(name)
        key = m.group(1) if arrays and m else name
        grouped.setdefault(key, []).append(value)
    for name, values in grouped.items():
        t = var.type[name]
        vr = [var.vr[name]]
        if t == "Float64":
            fmu.setFloat64(vr, [float(v) for v in values])
        elif t == "Boolean":
            fmu.setBoolean(vr, [bool(v) for v in values])
        elif t == "Enumeration":  # FMI 3.0 serves an enumeration through Int64
            fmu.setInt64(vr, [int(v) for v in values])
        else:
            fmu.setInt32(vr, [int(v) for v in values])


def cosimulate_clocked(
    law: str = "st-ntsmc",
    scenario: object | None = None,
    gains: Mapping[str, object] | None = None,
    *,
    mode: str = "event-mode",
    arrays: bool = False,
    controller_fmu: str | Path | None = None,
    plant_fmu: str | Path | None = None,
) -> SimulationResult:
    """The closed loop of a clocked controller FMU and the plant FMU, its ticks at t_k = k Ts.

    law, scenario, gains: as for ntsmc.fmu.cosimulate (default the paper's scenario (47)-(51)); mode: one
    of CLOCK_MODES; arrays: the array controller (n = 2) instead of the two-joint one. Row k of the result
    holds the plant state at t_k and the controller's outputs of the tick t_k, laid out as
    ntsmc.fmu.cosimulate's; meta["coupling"] is "clock: <mode>". ValueError for a mode the FMUs do not
    have; FMUError (with the FMU's messages) if a call fails.
    """
    from fmpy import extract, read_model_description  # deferred: fmpy loads its FMI bindings on import
    from fmpy.fmi3 import FMU3ScheduledExecution, FMU3Slave  # deferred with fmpy

    if mode not in CLOCK_MODES:
        raise ValueError(f"mode must be one of {', '.join(CLOCK_MODES)}; got {mode!r}")
    if law not in LAW_NAMES:
        raise ValueError(f"law must be one of {', '.join(LAW_NAMES)}; got {law!r}")
    sc = scenario if scenario is not None else paper_scenario()
    ctrl_path = Path(controller_fmu) if controller_fmu is not None else locate_clocked(arrays)
    plant_path = Path(plant_fmu) if plant_fmu is not None else fmu_dir() / "ntsmc_plant_fmi3.fmu"
    Ts, T = float(sc.Ts), float(sc.T)
    K = int(round(T / Ts))
    tk = (np.arange(K + 1) * Ts).tolist()  # the ticks, as ntsmc.fmu.cosimulate's communication points
    messages: list[str] = []

    def log(env: object, status: int, category: bytes, message: bytes) -> None:
        messages.append(f"[{status}] {message.decode(errors='replace')}")

    X = np.empty((K + 1, 4))
    Y = np.empty((K + 1, 2 * len(_OUTPUTS)))
    with tempfile.TemporaryDirectory() as tmp:
        md_c, md_p = read_model_description(ctrl_path), read_model_description(plant_path)
        if mode == "scheduled" and md_c.scheduledExecution is None:
            raise ValueError(f"{ctrl_path.name} has no Scheduled Execution interface")
        vc, vp = _Variables(md_c), _Variables(md_p)
        kind = FMU3ScheduledExecution if mode == "scheduled" else FMU3Slave
        common = {"guid": md_c.guid, "instanceName": "controller"}
        ident = (md_c.scheduledExecution if mode == "scheduled" else md_c.coSimulation).modelIdentifier
        ctrl = kind(unzipDirectory=extract(ctrl_path, unzipdir=f"{tmp}/c"), modelIdentifier=ident, **common)
        plant = FMU3Slave(
            guid=md_p.guid,
            unzipDirectory=extract(plant_path, unzipdir=f"{tmp}/p"),
            modelIdentifier=md_p.coSimulation.modelIdentifier,
            instanceName="plant",
        )
        try:
            if mode == "scheduled":
                ctrl.instantiate(logMessage=log)
            else:
                ctrl.instantiate(eventModeUsed=True, logMessage=log)
            plant.instantiate(logMessage=log)
            _set_start(ctrl, vc, controller_parameters(law, gains, sc), arrays)
            _set_start(plant, vp, plant_parameters(sc), False)
            clock = [vc.vr[CLOCK_NAME]]
            c_in, c_out, z_ref = vc.refs(_STATE, arrays), vc.refs(_OUTPUTS, arrays), vc.refs(("z",), arrays)
            p_in, p_out = vp.refs(("tau",), False), vp.refs(_STATE, False)
            ctrl.enterInitializationMode(startTime=tk[0], stopTime=tk[-1])
            plant.enterInitializationMode(startTime=tk[0], stopTime=tk[-1])
            _check_interval(ctrl, clock, Ts)
            ctrl.exitInitializationMode()  # event mode (Co-Simulation) or clock activation mode: the tick t_0
            plant.exitInitializationMode()
            X[0] = plant.getFloat64(p_out, 4)
            for k in range(K + 1):
                if mode == "scheduled":
                    ctrl.setFloat64(c_in, list(X[k]))
                    z_k = ctrl.getFloat64(z_ref, 2)  # the activation advances z: z_k is read before it
                    ctrl.activateModelPartition(clock[0], tk[k])
                    Y[k] = ctrl.getFloat64(c_out, Y.shape[1])
                    Y[k, -2:] = z_k
                else:
                    if k > 0:
                        ctrl.enterEventMode()
                    ctrl.setClock(clock, [True])
                    ctrl.setFloat64(c_in, list(X[k]))
                    Y[k] = ctrl.getFloat64(c_out, Y.shape[1])
                    while ctrl.updateDiscreteStates()[0]:  # discreteStatesNeedUpdate
                        pass
                if k == K:
                    break
                plant.setFloat64(p_in, list(Y[k, :2]))
                plant.doStep(tk[k], Ts)
                if mode == "event-mode":
                    ctrl.enterStepMode()
                    event, *_ = ctrl.doStep(tk[k], Ts)
                    if not event:
                        raise FMUError(f"the controller did not report the tick at t = {tk[k + 1]:.17g} s")
                X[k + 1] = plant.getFloat64(p_out, 4)
            ctrl.terminate()
            plant.terminate()
        except Exception as exc:
            if isinstance(exc, FMUError):
                raise
            raise FMUError(f"{exc}: " + " | ".join(messages[-3:])) from exc
        finally:
            ctrl.freeInstance()
            plant.freeInstance()
    cols = {name: np.ascontiguousarray(Y[:, 2 * j : 2 * j + 2]) for j, name in enumerate(_OUTPUTS)}
    return SimulationResult(
        t=np.asarray(tk),
        q=np.ascontiguousarray(X[:, :2]),
        qdot=np.ascontiguousarray(X[:, 2:]),
        **cols,
        meta={
            "engine": "fmi3",
            "law": law,
            "Ts": Ts,
            "T": K * Ts,
            "coupling": f"clock: {mode}",
            "compensate_delay": False,
            "scenario": getattr(sc, "name", None),
        },
    )


def _check_interval(ctrl: object, clock: list[int], Ts: float) -> None:
    """The clock's interval and shift, read in initialization mode as a master must for a fixed clock."""
    from fmpy.fmi3 import fmi3Float64, fmi3IntervalQualifier, fmi3ValueReference  # deferred with fmpy

    refs = (fmi3ValueReference * 1)(*clock)
    intervals, qualifiers, shifts = (fmi3Float64 * 1)(), (fmi3IntervalQualifier * 1)(), (fmi3Float64 * 1)()
    ctrl.getIntervalDecimal(refs, intervals, qualifiers)
    ctrl.getShiftDecimal(refs, shifts)
    if intervals[0] != Ts or shifts[0] != 0.0:
        raise FMUError(
            f"the sample clock has interval {intervals[0]!r} s and shift {shifts[0]!r} s; expected Ts = {Ts!r} s"
        )
