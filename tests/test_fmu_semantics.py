"""What the controller and plant FMUs compute: the C core's law at the inputs just set (direct
feedthrough), the external reference and model inputs, the surface's time counted from the start time,
the work of doStep, the plant's RK4 substeps, and instances that share no state.
"""

from __future__ import annotations

import ctypes as ct
import math
from typing import Callable

import numpy as np
import pytest

from ntsmc import fmu as nfmu
from ntsmc import native
from ntsmc.fmu import CONTROLLER_INPUTS
from ntsmc.plants import ArmParams
from ntsmc.references import SineReference
from ntsmc.scenarios import paper_scenario

from fmi_driver import ERROR, OK, TS, Instance

# ---- equations: direct feedthrough, z update, external inputs, plant steps ----------


@pytest.mark.parametrize("law", list(nfmu.LAW_INDEX))
@pytest.mark.parametrize("v", nfmu.FMI_VERSIONS)
def test_controller_outputs_are_the_core_law_at_the_inputs_just_set(unzipped_fmu: Callable, v: int, law: str) -> None:
    """Direct feedthrough: set q, qdot at t_k, get tau: it is u_k of those very inputs (no delay)."""
    rng = np.random.default_rng(20150101)
    ref = SineReference()
    arm = ArmParams()
    with Instance(unzipped_fmu("controller", v)) as f:
        assert f.set(["law"], [nfmu.LAW_INDEX[law]]) == OK
        f.init()
        z = np.zeros(2)
        for k in range(40):
            t = k * TS
            q, qd = 1.0 + 0.3 * rng.standard_normal(2), rng.standard_normal(2)
            assert f.set(["q[1]", "q[2]", "qdot[1]", "qdot[2]"], [*q, *qd]) == OK
            tau1, tau2, s1, s2, e1, e2, z1, z2 = f.real(
                ["tau[1]", "tau[2]", "s[1]", "s[2]", "e[1]", "e[2]", "z[1]", "z[2]"]
            )
            xd, vd, ad = native.reference_eval(ref, t)
            M, C, G = native.arm_terms(arm, q, qd)
            u, s = native.control(law, None, t, q, qd, xd, vd, ad, M, C + G, z)
            assert [tau1, tau2, s1, s2] == [*u, *s]
            assert [e1, e2] == list(q - xd) and [z1, z2] == list(z)
            assert f.do_step(t, TS) == OK
            z = native.integral_update(law, None, TS, s, z)


@pytest.mark.parametrize("v", nfmu.FMI_VERSIONS)
def test_external_reference_and_model_inputs_reproduce_the_built_in_ones(unzipped_fmu: Callable, v: int) -> None:
    ref = SineReference()
    arm = ArmParams()
    names = ["tau[1]", "tau[2]", "s[1]", "s[2]", "e[1]", "e[2]", "edot[1]", "edot[2]", "z[1]", "z[2]"]
    fmu = unzipped_fmu("controller", v)
    with Instance(fmu, name="built-in") as a, Instance(fmu, name="external") as b:
        assert b.set(["use_external_reference", "use_external_model"], [True, True], "Boolean") == OK
        a.init()
        b.init()
        x = np.array([1.3, 0.3, 0.0, 0.0])
        for k in range(200):
            t = k * TS
            xd, vd, ad = ref(t)
            M, C, G = native.arm_terms(arm, x[:2], x[2:])
            for f in (a, b):
                assert f.set(["q[1]", "q[2]", "qdot[1]", "qdot[2]"], list(x)) == OK
            assert (
                b.set(
                    list(CONTROLLER_INPUTS[4:]),  # the reference and the nominal model
                    [*xd, *vd, *ad, *M.ravel(), *(C + G)],
                )
                == OK
            )
            ya, yb = a.real(names), b.real(names)
            np.testing.assert_allclose(yb, ya, rtol=1e-12, atol=1e-12)  # numpy's sine vs the C one: a few ulps
            assert a.do_step(t, TS) == OK and b.do_step(t, TS) == OK
            x = x + TS * np.array([x[2], x[3], -0.5, 0.5])  # any smooth motion


@pytest.mark.parametrize("v", nfmu.FMI_VERSIONS)
@pytest.mark.parametrize("law", ["st-ntsmc", "ntsmc-smooth"])
@pytest.mark.parametrize("t0", [10.0, -1000.0])
def test_surface_time_counts_from_the_start_time(unzipped_fmu: Callable, v: int, law: str, t0: float) -> None:
    """e^(-lambda t) of (3) decays from the start of the experiment: a controller started at t0
    gives, step for step, exactly the outputs of one started at 0 (same inputs, external reference).
    With the master's absolute time, t0 = 10 s would leave e^(-30) of the terminal term and
    t0 = -1000 s would overflow it."""
    names = ["tau[1]", "tau[2]", "s[1]", "s[2]", "z[1]", "z[2]"]
    fmu = unzipped_fmu("controller", v)
    with Instance(fmu, name="at0") as a, Instance(fmu, name="att0") as b:
        for f in (a, b):
            assert f.set(["law"], [nfmu.LAW_INDEX[law]]) == OK
            assert f.set(["use_external_reference"], [True], "Boolean") == OK
        a.init(0.0)
        b.init(t0)
        x = np.array([1.3, 0.3, 0.0, 0.0])
        for k in range(100):
            for f in (a, b):
                assert f.set(["q[1]", "q[2]", "qdot[1]", "qdot[2]"], list(x)) == OK
                assert f.set(["q_d[1]", "q_d[2]"], [1.0, 1.0]) == OK
            assert a.real(names) == b.real(names)
            assert a.do_step(k * TS, TS) == OK and b.do_step(t0 + k * TS, TS) == OK
            x = x + TS * np.array([x[2], x[3], -0.5, 0.5])


@pytest.mark.parametrize("v", nfmu.FMI_VERSIONS)
def test_dostep_does_only_the_work_of_the_step(unzipped_fmu: Callable, v: int) -> None:
    """The law is evaluated when its outputs are read; doStep needs only s_k, and only for ST-NTSMC's z.
    Inputs for which the torque overflows (and ST-NTSMC's s is finite): a stateless law steps and
    ST-NTSMC advances z by -h k2 sign(s_k); the read then reports the overflow. An infinite s refuses
    ST-NTSMC's step."""
    big = {"q[1]": 1.0, "q[2]": 1.0, "qdot[1]": 1e308, "qdot[2]": 0.0}
    for law in ("c-tsmc", "ntsmc-sign", "st-ntsmc"):
        with Instance(unzipped_fmu("controller", v)) as f:
            assert f.set(["law"], [nfmu.LAW_INDEX[law]]) == OK
            f.init()
            assert f.set(list(big), list(big.values())) == OK
            assert f.do_step(0.0, TS) == OK, f.text()
            q, qd = np.array([big["q[1]"], big["q[2]"]]), np.array([big["qdot[1]"], big["qdot[2]"]])
            xd, vd, ad = native.reference_eval(SineReference(), 0.0)
            M, C, G = native.arm_terms(ArmParams(), q, qd)
            _, s = native.control(law, None, 0.0, q, qd, xd, vd, ad, M, C + G, np.zeros(2))
            if law == "st-ntsmc":  # C-TSMC's s = e + beta sig(edot)^1.5 overflows too: not needed to step
                assert np.isfinite(s).all() and s[0] > 0.0
            assert f.real(["z[1]", "z[2]"]) == list(native.integral_update(law, None, TS, s, np.zeros(2)))
            n0 = len(f.messages)
            st, _ = f.get(["tau[1]", "tau[2]"])
            assert st == ERROR and "non-finite" in f.since(n0)
    with Instance(unzipped_fmu("controller", v)) as f:
        f.init()
        assert f.set(["q[1]", "qdot[1]"], [1e307, 1.7e308]) == OK  # s = edot + beta1 e overflows
        n0 = len(f.messages)
        assert f.do_step(0.0, TS) == ERROR and "surface (3) is non-finite" in f.since(n0)
        assert f.real(["z[1]", "z[2]"]) == [0.0, 0.0] and f.real(["time"]) == [0.0]


PRINTED_49 = {"friction_scale": 1.0, "disturbance_amplitude": 0.2, "disturbance_frequency": 1.0}
SCALED_49 = {"friction_scale": 1.7, "disturbance_amplitude": 0.9, "disturbance_frequency": 3.3}


@pytest.mark.parametrize("v", nfmu.FMI_VERSIONS)
@pytest.mark.parametrize("terms", [PRINTED_49, SCALED_49], ids=["49-printed", "49-scaled"])
@pytest.mark.parametrize("H,h_max,n", [(1e-4, 1e-4, 1), (1e-4, 1e-4 / 3, 3), (3e-4, 1e-4, 3), (1e-4, 3e-5, 4)])
def test_plant_step_is_n_rk4_substeps_of_the_core(
    unzipped_fmu: Callable, v: int, terms: dict, H: float, h_max: float, n: int
) -> None:
    arm = ArmParams()
    with Instance(unzipped_fmu("plant", v)) as f:
        assert f.set(["h_max", *terms], [h_max, *terms.values()]) == OK
        f.init()
        x = np.array([1.3, 0.3, 0.0, 0.0])
        lib = native._lib()
        e = native.terms49(True, True, **terms)
        for k in range(50):
            tau = np.array([3.0 * math.sin(k), -2.0])
            assert f.set(["tau[1]", "tau[2]"], list(tau)) == OK
            assert f.do_step(k * H, H) == OK
            lib.ntsmc_arm_rk4(
                ct.byref(native.arm_params(arm)), ct.byref(e), k * H, H, n, native._ptr(tau), native._ptr(x)
            )
            assert f.real(["q[1]", "q[2]", "qdot[1]", "qdot[2]"]) == list(x)


@pytest.mark.parametrize("v", nfmu.FMI_VERSIONS)
def test_plant_step_after_a_49_change_is_the_cores(unzipped_fmu: Callable, v: int) -> None:
    """The plant carries tau_d of a step's last stage time to the next step; a changed amplitude or
    frequency between the steps must not reuse it (the step equals the core's RK4 without the carry)."""
    arm, H = ArmParams(), 1e-4
    with Instance(unzipped_fmu("plant", v)) as f:
        f.init()
        x = np.array([1.3, 0.3, 0.0, 0.0])
        lib = native._lib()
        tau = np.array([1.0, -2.0])
        assert f.set(["tau[1]", "tau[2]"], list(tau)) == OK
        steps = [
            PRINTED_49,
            PRINTED_49,
            SCALED_49,
            SCALED_49,
            {**SCALED_49, "disturbance_amplitude": 0.3},
            {**SCALED_49, "disturbance_frequency": 2.0},
        ]  # k H + H == (k + 1) H for these k: the carry would hit
        for k, terms in enumerate(steps):
            assert f.set(list(terms), list(terms.values())) == OK
            assert f.do_step(k * H, H) == OK
            e = native.terms49(True, True, **terms)
            lib.ntsmc_arm_rk4(
                ct.byref(native.arm_params(arm)), ct.byref(e), k * H, H, 1, native._ptr(tau), native._ptr(x)
            )
            assert f.real(["q[1]", "q[2]", "qdot[1]", "qdot[2]"]) == list(x), k


@pytest.mark.parametrize("v", nfmu.FMI_VERSIONS)
def test_instances_share_no_state(unzipped_fmu: Callable, v: int) -> None:
    """No globals: two interleaved instances compute what each computes alone."""
    sc = paper_scenario().with_(T=0.05)
    alone = {law: nfmu.cosimulate(law, v, sc) for law in ("st-ntsmc", "c-tsmc")}
    with Instance(unzipped_fmu("controller", v), name="a") as a, Instance(unzipped_fmu("controller", v), name="b") as b:
        assert b.set(["law"], [4]) == OK
        a.init()
        b.init()
        for k in range(len(alone["st-ntsmc"].t) - 1):
            for f, law in ((a, "st-ntsmc"), (b, "c-tsmc")):
                r = alone[law]
                assert f.set(["q[1]", "q[2]", "qdot[1]", "qdot[2]"], [*r.q[k], *r.qdot[k]]) == OK
                assert f.real(["tau[1]", "tau[2]"]) == list(r.tau[k])
                assert f.do_step(k * TS, TS) == OK
