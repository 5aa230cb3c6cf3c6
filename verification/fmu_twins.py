"""The FMUs' own code against its independent twins: the predictor, the plant and the FMU state.

The other checks exercise the Python twins (the delay predictor of ntsmc.delay, the Python plants) or the C
core through ctypes; this one drives the shipped FMUs themselves (FMI 2.0 and 3.0, through ntsmc.fmu.Slave):

* the controller FMU's stale-measurement estimate (compensate_delay) is ntsmc.delay's, to the bit, at every
  step of a run whose torque reverses (the measurements alternate about the reference, growing, then
  shrinking) and then drifts, so the correction takes the newest residual and older ones, over a history
  that fills and drops its oldest;
* the closed loop of the controller and the plant FMU reproduces the Python oracle (ntsmc.simulate, the plant
  (47)-(49) in numpy) over 0.5 s of the paper's scenario to LOOP_Q_TOL, for every law;
* an FMU state taken mid-run (implicit scheme and delay compensation on, so every internal field is live) and
  restored after three more steps gives those three steps again, to the bit, and survives serialization.
"""

from __future__ import annotations

import numpy as np

from ntsmc.delay import HISTORY, correction, nearest, nominal_step, remember
from ntsmc.laws import LAW_NAMES
from ntsmc.plants import ArmParams
from ntsmc.scenarios import paper_scenario, run
from ntsmc.verification.record import Record, g3

H = 1e-4  # s: the communication step, = Ts (the implicit scheme requires it)
STEPS = 2 * HISTORY + 4  # predictor steps: the history fills and drops its oldest (_measurement's three phases)
LOOP_T = 0.5  # s of the paper's scenario for the loop comparison
# the requirement the co-simulated loop meets against the Python oracle (tests/test_cosim.py LOOP_Q_TOL): the
# two libms' sin/cos differ in the last bits, which RK4 and the loop carry along to ~1e-12 rad over 10 s
LOOP_Q_TOL = 1e-9
STATE = ("q[1]", "q[2]", "qdot[1]", "qdot[2]")


def _controller(fmi: int, name: str, start: dict[str, object]) -> object:
    from ntsmc.fmu import Slave, locate  # deferred: loads fmpy

    sl = Slave(locate("controller", fmi), name)
    sl.set_start(start)
    sl.initialize(0.0)
    return sl


def _set(sl: object, names: tuple[str, ...], values: list[float]) -> None:
    f = sl.fmu.setReal if sl.fmi == 2 else sl.fmu.setFloat64  # type: ignore[attr-defined]
    f([sl.vr[n] for n in names], values)  # type: ignore[attr-defined]


def _measurement(base: np.ndarray, k: int) -> np.ndarray:
    """The (q, q̇) the predictor's master sets at step k: alternating about the reference and growing for four
    steps, then shrinking (the torque switches between levels: an older residual is nearest), then drifting on
    one side (the torque moves on smoothly: the newest is)."""
    if k <= 4:
        return base * (-1.5) ** k
    if k <= 12:
        return base * (-1.5) ** 4 * (-0.5) ** (k - 4)
    return base * (-1.5) ** 4 * 0.5**8 * (1.0 + 0.25 * (k - 12))


def predictor(fmi: int) -> dict[str, object]:
    """The controller FMU's estimate against ntsmc.delay at every step (max |difference|, which must be 0)."""
    nominal = ArmParams()
    base = np.array([2e-3, -1e-3, 4e-2, -3e-2])
    sl = _controller(fmi, f"twin-predictor-{fmi}", {"use_external_reference": True, "compensate_delay": True, "law": 2})
    worst, ages, full = 0.0, [], False
    try:
        x = [base.copy()]
        _set(sl, STATE, list(x[0]))
        taus = [np.array(sl.get(["tau[1]", "tau[2]"]))]
        history: list[tuple[np.ndarray, np.ndarray]] = []
        pred = None
        for k in range(STEPS):
            if pred is not None:
                full = full or len(history) == HISTORY  # the oldest is dropped now
                history = remember(history, x[k] - pred, taus[k - 1])
            pred = nominal_step(nominal, x[k], taus[k], H)
            sl.fmu.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
            used = np.array(sl.get(["e[1]", "e[2]", "edot[1]", "edot[2]"]))  # q_d = 0: e, ė are the q, q̇ used
            worst = max(worst, float(np.max(np.abs(used - (pred + correction(history, taus[k]))))))
            if history:
                ages.append(nearest(history, taus[k]))
            taus.append(np.array(sl.get(["tau[1]", "tau[2]"])))
            x.append(_measurement(base, k + 1))
            _set(sl, STATE, list(x[k + 1]))
    finally:
        sl.close()
    regimes = {
        "newest": 0 in ages,
        "older": any(a > 0 for a in ages),
        "history_full": full,
    }
    return {"steps": STEPS, "max_abs_difference": worst, "pick_regimes": regimes}


def loop(fmi: int) -> dict[str, float]:
    """max |q_FMU − q_oracle| over LOOP_T s per law (the controller and the plant FMU against ntsmc.simulate)."""
    from ntsmc.fmu import cosimulate  # deferred: loads fmpy

    sc = paper_scenario().with_(T=LOOP_T)
    return {
        law: float(np.max(np.abs(cosimulate(law, fmi, sc).q - run(sc, law, engine="python").q))) for law in LAW_NAMES
    }


def state(fmi: int) -> dict[str, object]:
    """An FMU state taken after 12 steps, restored after 3 more (directly and from its serialization): the
    outputs of those 3 steps again, to the bit."""
    start = {"use_external_reference": True, "compensate_delay": True, "discretisation": 1, "Ts": H, "law": 0}
    sl = _controller(fmi, f"twin-state-{fmi}", start)
    outputs = ["tau[1]", "tau[2]", "s[1]", "s[2]", "z[1]", "z[2]", "e[1]", "e[2]"]
    f = sl.fmu  # type: ignore[attr-defined]
    get_state = f.getFMUstate if fmi == 2 else f.getFMUState
    set_state = f.setFMUstate if fmi == 2 else f.setFMUState
    serialize = f.serializeFMUstate if fmi == 2 else f.serializeFMUState
    deserialize = f.deSerializeFMUstate if fmi == 2 else f.deserializeFMUState

    def steps(k0: int, n: int, stale_from: int) -> list[float]:
        out = []
        for k in range(k0, k0 + n):
            if k < stale_from:
                _set(sl, STATE, [0.3 + 0.2 * np.sin(3 * k * H), -0.1, 0.6 * np.cos(3 * k * H), 0.2])
            f.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
            out += sl.get(outputs)
        return out

    try:
        steps(0, 12, 12)
        saved = get_state()
        blob = serialize(saved)
        first = steps(12, 3, 14)  # one fresh measurement, then stale: the estimate in use
        set_state(saved)
        again = steps(12, 3, 14)
        restored = deserialize(blob)
        set_state(restored)
        third = steps(12, 3, 14)
    finally:
        sl.close()
    return {"bytes": len(blob), "restored_equal": again == first, "deserialized_equal": third == first}


def fmu_twins() -> Record:
    pred = {f"fmi{v}": predictor(v) for v in (2, 3)}
    loops = {f"fmi{v}": loop(v) for v in (2, 3)}
    states = {f"fmi{v}": state(v) for v in (2, 3)}
    pred_ok = all(p["max_abs_difference"] == 0.0 and all(p["pick_regimes"].values()) for p in pred.values())
    worst_q = max(d for r in loops.values() for d in r.values())
    state_ok = all(s["restored_equal"] and s["deserialized_equal"] for s in states.values())
    ok = pred_ok and worst_q <= LOOP_Q_TOL and state_ok
    return Record(
        id="fmu-twins",
        equations=["(47)", "(48)", "(49)"],
        claim=(
            "The shipped FMUs' own predictor, plant and FMU state agree with their independent twins (an "
            "implementation claim of ntsmc, not of the paper)."
        ),
        method=(
            f"FMI 2.0 and 3.0. The controller FMU's stale estimate (compensate_delay) over {STEPS} steps of a "
            "reversing, then drifting torque against ntsmc.delay, exactly (the correction taking the newest "
            "residual and an older one, and the history full and dropping its oldest); the "
            f"controller and plant FMUs' closed loop over {LOOP_T} s of the paper's scenario against the Python "
            f"oracle, every law, to {LOOP_Q_TOL:g} rad; an FMU state (implicit scheme, delay compensation) "
            "restored, directly and from its serialization, repeating three steps exactly."
        ),
        verdict="holds" if ok else "fails",
        evidence={"predictor": pred, "loop_max_abs_dq": loops, "loop_q_tol": LOOP_Q_TOL, "fmu_state": states},
        corrected=None if ok else "an FMU deviates from its twin; see evidence.",
        headline=(
            f"predictor exact: {pred_ok}; loop max |dq| {g3(worst_q)} rad (≤ {LOOP_Q_TOL:g}); "
            f"FMU state restores exactly: {state_ok}"
        ),
        subject="ntsmc",
    )
