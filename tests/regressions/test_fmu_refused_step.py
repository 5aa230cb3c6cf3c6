"""A refused doStep must leave the instance as it was (found by tests/test_fmi_stateful.py).

cosimulation.c's doStep adopts a master's communication point that is within
its time tolerance of its own clock (time, stepBase, nSteps, isDirtyValues)
before it calls the model; when the model then refuses the step, the call
returns Error but the instance's time has moved to the master's value. (Found
with the controller's e^(−λt) overflowing at a start time of −300 s; the
surface now counts t from the start time, so the test makes ST-NTSMC's s_k
itself overflow.)

Fixed in fmu_src/fmi/cosimulation.c, which now restores the clock when the
model refuses the step; this test keeps it fixed.
"""

from __future__ import annotations

from typing import Callable

import pytest
from fmi_driver import ERROR, Instance

T0 = -300.0  # s
OFFSET = 1e-8  # s: inside the FMU's tolerance 1e-9 · max(1, |t|) = 3e-7 s, so the point is adopted
HUGE = {"q[1]": 1e307, "qdot[1]": 1.7e308}  # s = ε̇ + β₁ε + … overflows: ST-NTSMC cannot advance z


@pytest.mark.parametrize("fmi", [2, 3])
def test_refused_step_keeps_the_time(unzipped_fmu: Callable, fmi: int) -> None:
    inst = Instance(unzipped_fmu("controller", fmi))
    try:
        assert inst.enter_init(T0) == 0 and inst.exit_init() == 0  # FMI 2.0: fmi2SetupExperiment(T0) first
        assert inst.set(list(HUGE), list(HUGE.values())) == 0
        status = inst.do_step(T0 + OFFSET, 1e-3)
        assert status == ERROR and any("non-finite" in m for m in inst.errors())
        assert inst.time_now() == T0, f"time {inst.time_now()!r} after a refused step from {T0!r}"
    finally:
        inst.free()
