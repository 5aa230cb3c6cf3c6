"""The laws and the controller FMUs for any number of joints n (1 <= n <= NTSMC_NMAX).

* the C core (through ntsmc.native) against the Python oracle ntsmc.laws at n = 1, 3, 6, every law;
* its nominal n × n solve: the Cholesky factorisation, and the refusal of an M0 that is not symmetric
  positive definite, with the reason;
* the FMI 3.0 controller with arrays sized by the structural parameter n (configuration mode, nValues,
  the FMU state with n) and the FMI 2.0 controllers for n = 1, 3, 6 (q[1]..q[n]);
* end to end: each FMU drives an n-joint plant (below) to its reference in fmpy with the trajectory of
  the Python oracle on the same plant, to 1e-9.

The test plant is an n-joint coupled mass-damper-pendulum, M q̈ + D q̇ + g sin(q) = τ + d(t), with a
constant symmetric positive definite M that couples neighbouring joints (so the nominal solve is a real
n × n one) and a disturbance d(t) unknown to the controller; the controller's nominal model is M0 = M,
h0 = D q̇ + g sin(q), fed through use_external_model, and the reference through use_external_reference.
"""

from __future__ import annotations

import ctypes as ct
import math
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from ntsmc import fmu_xml, native
from ntsmc.fmu import (
    CLOCKED_CONTROLLERS,
    CONTROLLER_JOINTS_FMI2,
    controller_variants,
    export,
    locate,
    locate_controller,
)
from ntsmc.laws import make_law
from ntsmc.linalg import nominal_solve
from ntsmc.registry import GAINS, LAW_NAMES, LAWS

JOINTS = (1, 3, 6)
TS = 1e-3  # s, the controller's sample time
T_END = 3.0  # s: long enough for ST-NTSMC's finite-time convergence from a 0.3 rad error
# The requirement: the FMU's trajectory is the oracle's to 1e-9 rad over 3000 steps, far below the
# tracking error; with the nominal solve done alike (NominalModel) the two agree to a few ulps.
TRAJECTORY_TOL = 1e-9


# ---- the test plant --------------------------------------------------------------------------


class ChainPlant:
    """M q̈ + D q̇ + g sin(q) = τ + d(t), M constant SPD (neighbours coupled), n joints."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.M = np.diag(1.0 + 0.25 * np.arange(n)) + 0.2 * (np.eye(n, k=1) + np.eye(n, k=-1))
        self.D = 0.5
        self.g = 2.0

    def h(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        return self.D * qdot + self.g * np.sin(q)

    def disturbance(self, t: float) -> np.ndarray:
        return 0.1 * np.sin(t + np.arange(self.n))

    def accel(self, t: float, q: np.ndarray, qdot: np.ndarray, tau: np.ndarray) -> np.ndarray:
        return np.linalg.solve(self.M, tau + self.disturbance(t) - self.h(q, qdot))

    def rk4(self, t: float, x: np.ndarray, tau: np.ndarray, h: float) -> np.ndarray:
        n = self.n

        def f(tt: float, xx: np.ndarray) -> np.ndarray:
            return np.concatenate([xx[n:], self.accel(tt, xx[:n], xx[n:], tau)])

        k1 = f(t, x)
        k2 = f(t + h / 2, x + h / 2 * k1)
        k3 = f(t + h / 2, x + h / 2 * k2)
        k4 = f(t + h, x + h * k3)
        return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


class NominalModel:
    """The plant without its disturbance as the oracle's model: f = −M⁻¹h, b = M⁻¹, b⁻¹ = M.

    f is computed as the C core computes it (ntsmc.linalg.nominal_solve): in the sliding phase the laws' sign(s)
    turns a one-ulp difference in s into a jump of Ts k₂ in z, so a trajectory comparison to 1e-9
    needs the same numbers, not merely a solve accurate to 1e-16 (numpy's LU)."""

    def __init__(self, plant: ChainPlant) -> None:
        self.plant = plant
        self.n = plant.n

    def f(self, x1: np.ndarray, x2: np.ndarray, t: float) -> np.ndarray:
        return -nominal_solve(self.plant.M, self.plant.h(x1, x2))

    def b(self, x1: np.ndarray, x2: np.ndarray, t: float) -> np.ndarray:
        return np.linalg.inv(self.plant.M)

    def b_inv(self, x1: np.ndarray, x2: np.ndarray, t: float) -> np.ndarray:
        return self.plant.M


def reference(n: int, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q_d,i = 0.5 + 0.2 sin(t + 0.3 i) and its two derivatives."""
    arg = t + 0.3 * np.arange(n)
    return 0.5 + 0.2 * np.sin(arg), 0.2 * np.cos(arg), -0.2 * np.sin(arg)


def x0(n: int) -> np.ndarray:
    return np.concatenate([0.5 + 0.3 * np.cos(np.arange(n)), np.zeros(n)])  # up to 0.3 rad off the reference


def oracle_loop(law_name: str, n: int, steps: int) -> np.ndarray:
    """q at t_0..t_steps of the sampled-data loop with the Python oracle (rows of n)."""
    plant = ChainPlant(n)
    law = make_law(law_name, NominalModel(plant))
    x, z = x0(n), np.zeros(n)
    out = [x[:n].copy()]
    for k in range(steps):
        t = k * TS
        qd, vd, ad = reference(n, t)
        u, s = law.control(t, x[:n], x[n:], qd, vd, ad, z)
        z = law.z_update(TS, s, z)
        x = plant.rk4(t, x, u, TS)
        out.append(x[:n].copy())
    return np.array(out)


# ---- driving the FMUs through fmpy -----------------------------------------------------------


class Controller:
    """An n-joint controller FMU in fmpy: FMI 3.0 arrays (n set in configuration mode) or FMI 2.0 scalars."""

    def __init__(self, path: Path, n: int, tmp: Path, law: str = "st-ntsmc") -> None:
        self.n = n
        self.md = read_model_description(str(path))
        self.fmi3 = self.md.fmiVersion.startswith("3")
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        unzip = tmp / path.stem
        with zipfile.ZipFile(path) as z:
            z.extractall(unzip)
        cls = FMU3Slave if self.fmi3 else FMU2Slave
        self.slave: Any = cls(
            guid=self.md.guid,
            unzipDirectory=str(unzip),
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName="ctrl",
        )
        self.slave.instantiate()
        if self.fmi3:
            self.slave.enterConfigurationMode()
            self.slave.setInt32([self.vr["n"]], [n])
            self.slave.exitConfigurationMode()
        self.set_enumeration("law", next(x.id for x in LAWS if x.name == law))
        self.set_bool("use_external_reference", True)
        self.set_bool("use_external_model", True)
        if self.fmi3:
            self.slave.enterInitializationMode(startTime=0.0)
        else:
            self.slave.setupExperiment(startTime=0.0)
            self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()

    def _names(self, name: str, shape: str = "vector") -> list[str]:
        if shape == "matrix":
            return [f"{name}[{i + 1},{j + 1}]" for i in range(self.n) for j in range(self.n)]
        return [f"{name}[{i + 1}]" for i in range(self.n)]

    def set_enumeration(self, name: str, value: int) -> None:
        """An enumeration (law): fmi2SetInteger in FMI 2.0, fmi3SetInt64 in FMI 3.0."""
        (self.slave.setInt64 if self.fmi3 else self.slave.setInteger)([self.vr[name]], [value])

    def set_bool(self, name: str, value: bool) -> None:
        self.slave.setBoolean([self.vr[name]], [value])

    def set(self, values: dict[str, np.ndarray]) -> None:
        if self.fmi3:
            vrs = [self.vr[k] for k in values]
            self.slave.setFloat64(vrs, [float(x) for v in values.values() for x in np.ravel(v)])
        else:
            names = [n for k, v in values.items() for n in self._names(k, "matrix" if np.ndim(v) == 2 else "vector")]
            self.slave.setReal([self.vr[n] for n in names], [float(x) for v in values.values() for x in np.ravel(v)])

    def get(self, name: str) -> np.ndarray:
        if self.fmi3:
            return np.array(self.slave.getFloat64([self.vr[name]], self.n))
        return np.array(self.slave.getReal([self.vr[n] for n in self._names(name)]))

    def step(self, t: float) -> None:
        self.slave.doStep(t, TS)

    def close(self) -> None:
        self.slave.terminate()
        self.slave.freeInstance()


def fmu_loop(path: Path, law: str, n: int, steps: int, tmp: Path) -> np.ndarray:
    """q at t_0..t_steps with the controller FMU at `path` in the loop (Gauss-Seidel: inputs, then tau)."""
    plant = ChainPlant(n)
    ctrl = Controller(path, n, tmp, law)
    x = x0(n)
    out = [x[:n].copy()]
    try:
        for k in range(steps):
            t = k * TS
            qd, vd, ad = reference(n, t)
            q, qdot = x[:n], x[n:]
            ctrl.set(
                {"q": q, "qdot": qdot, "q_d": qd, "qdot_d": vd, "qddot_d": ad, "M0": plant.M, "h0": plant.h(q, qdot)}
            )
            u = ctrl.get("tau")
            ctrl.step(t)
            x = plant.rk4(t, x, u, TS)
            out.append(x[:n].copy())
    finally:
        ctrl.close()
    return np.array(out)


def _tracking_error(q: np.ndarray, n: int) -> float:
    qd, _, _ = reference(n, (q.shape[0] - 1) * TS)
    return float(np.max(np.abs(q[-1] - qd)))


# ---- the C core against the oracle -----------------------------------------------------------


def _random_point(rng: np.random.Generator, n: int) -> dict[str, np.ndarray]:
    A = rng.normal(size=(n, n))
    return {
        "q": rng.uniform(-1, 1, n),
        "qdot": rng.uniform(-1, 1, n),
        "qd": rng.uniform(-1, 1, n),
        "qd_dot": rng.uniform(-1, 1, n),
        "qd_ddot": rng.uniform(-1, 1, n),
        "M0": A @ A.T + n * np.eye(n),  # SPD, condition number of a few tens
        "h0": rng.uniform(-5, 5, n),
        "z": rng.uniform(-1, 1, n),
    }


class _Fixed:
    """The oracle's model at one point: f = −M0⁻¹h0, b⁻¹ = M0."""

    def __init__(self, M0: np.ndarray, h0: np.ndarray) -> None:
        self.n = M0.shape[0]
        self.M0, self.h0 = M0, h0

    def f(self, x1: np.ndarray, x2: np.ndarray, t: float) -> np.ndarray:
        return -np.linalg.solve(self.M0, self.h0)

    def b(self, x1: np.ndarray, x2: np.ndarray, t: float) -> np.ndarray:
        return np.linalg.inv(self.M0)

    def b_inv(self, x1: np.ndarray, x2: np.ndarray, t: float) -> np.ndarray:
        return self.M0


@pytest.mark.parametrize("n", JOINTS)
@pytest.mark.parametrize("law", LAW_NAMES)
def test_the_c_laws_are_the_oracle_laws_for_n_joints(law: str, n: int) -> None:
    rng = np.random.default_rng(1000 + n)
    for _ in range(25):
        p = _random_point(rng, n)
        t = float(rng.uniform(0, 2))
        u, s = native.control(
            law,
            native.law_params(law, n=n),
            t,
            p["q"],
            p["qdot"],
            p["qd"],
            p["qd_dot"],
            p["qd_ddot"],
            p["M0"],
            p["h0"],
            p["z"],
        )
        oracle = make_law(law, _Fixed(p["M0"], p["h0"]))
        u_ref, s_ref = oracle.control(t, p["q"], p["qdot"], p["qd"], p["qd_dot"], p["qd_ddot"], p["z"])
        # the same formulas; only the solve (LU against Cholesky) and the summation order differ
        np.testing.assert_allclose(s, s_ref, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(u, u_ref, rtol=1e-10, atol=1e-10 * max(1.0, float(np.max(np.abs(u_ref)))))


@pytest.mark.parametrize("n", JOINTS)
def test_the_c_surface_sums_eps_over_every_joint(n: int) -> None:
    """r = εᵀε of (3) runs over all n joints: changing one joint's error changes every joint's s."""
    eps, deps = np.full(n, 0.1), np.zeros(n)
    p = native.law_params("st-ntsmc", n=n)
    s0, _ = native.surface(p, 0.5, eps, deps)
    eps2 = eps.copy()
    eps2[-1] = 0.3
    s1, _ = native.surface(p, 0.5, eps2, deps)
    if n > 1:
        assert s1[0] != s0[0]
    sp = make_law("st-ntsmc", _Fixed(np.eye(n), np.zeros(n))).surface_params
    from ntsmc.laws import surface

    np.testing.assert_allclose(s1, surface(0.5, eps2, deps, sp), rtol=1e-14, atol=0)


@pytest.mark.parametrize(
    ("M0", "reason"),
    [
        ([[2.0, 0.5], [0.1, 1.0]], "(2 x 2) is not symmetric: M0[2,1] = 0.10000000000000001 but M0[1,2] = 0.5"),
        ([[1.0, 2.0], [2.0, 1.0]], "(2 x 2) is singular or not positive definite (Cholesky pivot 2"),
        ([[1.0, 2.0], [2.0, 4.0]], "(2 x 2) is singular or not positive definite (Cholesky pivot 2"),
        ([[-1.0, 0.0], [0.0, -1.0]], "(2 x 2) is singular or not positive definite (Cholesky pivot 1"),
    ],
)
def test_the_two_joint_path_refuses_by_the_n_joint_rule(M0: list[list[float]], reason: str) -> None:
    """n = 2 solves an accepted M0 by the explicit 2 × 2 inverse, but accepts only what n = 3 accepts: an invertible
    M0 that is not symmetric (here invertible, det = 1.95) or not positive definite (det = −3, and −I with det = 1)
    is refused with the n-joint reason."""
    with pytest.raises(ValueError) as info:
        native.control("st-ntsmc", None, 0.1, [1.0, 0.5], [0, 0], [0.9, 0.4], [0, 0], [0, 0], M0, [1.0, 2.0])
    assert reason in str(info.value), str(info.value)


@pytest.mark.parametrize(
    ("M0", "reason"),
    [
        ([[1.0, 0.2, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], "is not symmetric: M0[2,1] = 0 but M0[1,2] = 0.2"),
        ([[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]], "singular or not positive definite (Cholesky pivot 2"),
        ([[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]], "singular or not positive definite (Cholesky pivot 2"),
        ([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], "singular or not positive definite (Cholesky pivot 1"),
    ],
)
def test_the_n_joint_solve_refuses_an_m0_that_is_not_spd_and_says_why(M0: list[list[float]], reason: str) -> None:
    p = native.law_params("st-ntsmc", n=3)
    with pytest.raises(ValueError) as info:
        native.control(
            "st-ntsmc", p, 0.0, np.ones(3), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), M0, np.ones(3)
        )
    assert reason in str(info.value), str(info.value)


def test_the_cholesky_solve_is_exact_on_a_known_system() -> None:
    """C-TSMC with zero gains' terms reduces to u = M0 (v − f) = M0 v + h0: a solve followed by its product."""
    n = 6
    M0 = np.diag(np.arange(1.0, n + 1)) + 0.1
    h0 = np.arange(n, dtype=float)
    # at e = ė = 0: s = 0 and v = qd_ddot, so u = M0 qd_ddot + h0 (h0 = M0 M0⁻¹ h0 through the solve)
    u, s = native.control(
        "c-tsmc",
        native.law_params("c-tsmc", n=n),
        0.0,
        np.zeros(n),
        np.zeros(n),
        np.zeros(n),
        np.zeros(n),
        np.ones(n),
        M0,
        h0,
    )
    np.testing.assert_allclose(u, M0 @ np.ones(n) + h0, rtol=1e-14, atol=1e-14)
    assert not s.any()


@pytest.mark.parametrize("n", [0, 9, -1])
def test_the_joint_count_is_checked(n: int) -> None:
    with pytest.raises(ValueError, match=r"n = -?\d+ is invalid: the joint count n must be an integer in 1\.\.8"):
        native.law_params("st-ntsmc", n=n)
    p = native.law_params("st-ntsmc")
    p.n = n
    with pytest.raises(ValueError, match=r"the joint count n must be an integer in 1\.\.8"):
        native.check_params(p)


def test_the_arm_closed_loop_refuses_another_joint_count() -> None:
    from ntsmc.plants import ArmParams
    from ntsmc.references import SineReference

    with pytest.raises(ValueError, match="the C core takes 1..8 joints"):
        native.reference_params(SineReference(offset=np.zeros(9), amplitude=np.zeros(9), phase=np.zeros(9)))
    cfg = native.LoopConfigC()
    cfg.law = native.law_params("st-ntsmc", n=3)
    cfg.plant = cfg.nominal = native.arm_params(ArmParams())
    cfg.terms = native.Terms49C(1, 1, 1.0, 0.2, 1.0)
    cfg.ref = native.reference_params(SineReference())
    cfg.Ts, cfg.n_sub = 1e-3, 1
    buf = native.ct.create_string_buffer(256)
    assert native._lib().ntsmc_loop_config_check(native.ct.byref(cfg), buf, 256) != 0
    assert "closed loop drives the two-link arm (47), n must be 2" in buf.value.decode()


# ---- the modelDescription files ------------------------------------------------------------------


def test_the_committed_variant_descriptions_are_current() -> None:
    assert fmu_xml.main(["--check"]) == 0


def _variables(md: Any) -> list[tuple[object, ...]]:
    return [
        (v.name, v.valueReference, v.type, v.causality, v.variability, v.initial, v.start, v.unit, v.min, v.max)
        for v in md.modelVariables
    ]


def test_the_two_joint_description_is_the_n_joint_one_at_two_joints(tmp_path: Path) -> None:
    """Same names, value references, causality, variability, start values and units in FMI2.xml as in the
    n-joint description at n = 2 (both follow the layout that model.c numbers element by element)."""
    two = (fmu_xml.CONTROLLER_DIR / "FMI2.xml").read_text()
    token = "{58fc917e-d28c-4c6b-b4a9-9f630a65f321}"
    a, b = tmp_path / "two.xml", tmp_path / "gen.xml"
    a.write_text(two.replace("@INSTANTIATION_TOKEN@", token).replace("@NTSMC_FMU_VERSION@", "0"))
    b.write_text(fmu_xml.fmi2(2).replace("@NTSMC_FMU_VERSION@", "0"))
    ha, gb = read_model_description(str(a)), read_model_description(str(b))
    gen = _variables(gb)
    # the generated n = 2 layout says use_external_model = false like the hand-written one
    assert _variables(ha) == gen
    deps = {u.variable.name: sorted(d.name for d in u.dependencies) for u in ha.outputs}
    assert deps == {u.variable.name: sorted(d.name for d in u.dependencies) for u in gb.outputs}


def test_the_c_variable_table_is_the_generated_layout() -> None:
    """CONTROLLER_VARIABLES of config.h, which numbers the C variables, lists the variables of fmu_xml.layout
    in its order with their shapes and types: the descriptions name the value references the FMUs serve."""
    text = (fmu_xml.CONTROLLER_DIR / "config.h").read_text()
    table = text[text.index("#define CONTROLLER_VARIABLES(S, V, M)") :]
    table = table[: table.index("\n\n")]
    rows = re.findall(r"^\s+([SVM])\((\w+), (\w+)", table, re.M)
    shapes = {"S": "scalar", "V": "vector", "M": "matrix"}
    c = [
        (name, shapes[kind], kind_or_type.removesuffix("Type") if kind == "S" else "Float64")
        for kind, name, kind_or_type in rows
    ]
    assert c == [(v.name, v.shape, v.type) for v in fmu_xml.layout(2)]


@pytest.mark.parametrize("n", CONTROLLER_JOINTS_FMI2)
def test_the_fmi2_variants_name_every_element_with_the_registry_gains(n: int) -> None:
    md = read_model_description(str(locate_controller(n)))
    names = [v.name for v in md.modelVariables]
    for g in GAINS.values():
        for name in g.fmi_names(n):
            assert name in names, name
    assert [f"M0[{i},{j}]" for i in range(1, n + 1) for j in range(1, n + 1)] == [
        x for x in names if x.startswith("M0")
    ]
    starts = {v.name: v.start for v in md.modelVariables}
    assert starts["use_external_model"] == "false" if n == 2 else "true"
    assert md.coSimulation.modelIdentifier == f"ntsmc_controller_n{n}"
    assert md.guid == fmu_xml.token(f"ntsmc_controller_n{n}")


def test_the_fmi3_controller_has_arrays_sized_by_the_structural_parameter_n() -> None:
    md = read_model_description(str(locate_controller(None)))
    var = {v.name: v for v in md.modelVariables}
    n = var["n"]
    assert (n.causality, n.variability, n.type, n.start, n.min, n.max) == (
        "structuralParameter",
        "fixed",
        "Int32",
        "2",
        "1",
        "8",
    )
    arrays = ["q", "qdot", "q_d", "qdot_d", "qddot_d", "h0", "tau", "s", "e", "edot", "z"]
    arrays += [k for k, g in GAINS.items() if g.shape == "joint"]
    for name in arrays:
        assert [d.valueReference for d in var[name].dimensions] == [n.valueReference], name
        assert var[name].type == "Float64"
    assert [d.valueReference for d in var["M0"].dimensions] == [n.valueReference] * 2
    for k, g in GAINS.items():
        if g.shape == "scalar":
            assert not var[k].dimensions, k
    assert var["M0"].start.split() == ["1.0", "0.0", "0.0", "1.0"]


@pytest.mark.parametrize(
    "path_of", [lambda: locate_controller(None)] + [(lambda n=n: locate_controller(n)) for n in CONTROLLER_JOINTS_FMI2]
)
def test_fmpy_validates_the_n_joint_controllers(path_of: Any) -> None:
    assert validate_fmu(str(path_of())) == []


@pytest.mark.parametrize("which", [None, 3])
def test_fmutool_checks_the_n_joint_controllers(which: int | None) -> None:
    exe = Path(sys.executable).with_name("fmutool")
    if not exe.is_file() and shutil.which("fmutool") is None:
        pytest.skip("fmutool (fmu-manipulation-toolbox) is not installed")
    proc = subprocess.run(
        [str(exe), "-input", str(locate_controller(which)), "-check"], capture_output=True, text=True, timeout=300
    )
    text = proc.stdout + proc.stderr
    v = 3 if which is None else 2
    assert proc.returncode == 0, text[-3000:]
    assert f"This FMU seems to be compliant with FMI-{v}.0." in text
    assert f"No semantic error against the FMI-{v} standard." in text
    assert "ERROR" not in text


def test_export_writes_the_n_joint_controllers(tmp_path: Path) -> None:
    names = sorted(p.name for p in export(tmp_path / "out"))
    assert names == sorted(
        [locate(m, v).name for m in ("controller", "plant") for v in (2, 3)]
        + [locate("controller", v, integer_coded=True).name for v in (2, 3)]
        + [p.name for p in controller_variants()]
        + list(CLOCKED_CONTROLLERS.values())
    )
    assert "ntsmc_controller_n_fmi3.fmu" in names and "ntsmc_controller_n3_fmi2.fmu" in names


# ---- end to end ---------------------------------------------------------------------------------

STEPS = int(round(T_END / TS))


@pytest.fixture(scope="module")
def oracle_runs(shared: Any) -> Any:
    """The oracle's runs, each made once per session for every worker (the FMI 3 and FMI 2 tests share them)."""
    return shared


def _oracle(cache: Any, law: str, n: int) -> np.ndarray:
    return cache(f"joints-oracle-{law}-{n}-{STEPS}", lambda: oracle_loop(law, n, STEPS))


@pytest.mark.parametrize("n", JOINTS)
def test_the_fmi3_array_controller_drives_n_joints_like_the_oracle(n: int, tmp_path: Path, oracle_runs: Any) -> None:
    q = fmu_loop(locate_controller(None), "st-ntsmc", n, STEPS, tmp_path)
    ref = _oracle(oracle_runs, "st-ntsmc", n)
    assert np.max(np.abs(q - ref)) < TRAJECTORY_TOL
    assert _tracking_error(ref, n) < 1e-3  # the reference is reached: 0.3 rad initial error
    assert _tracking_error(ref[:2], n) > 0.05


@pytest.mark.parametrize("n", CONTROLLER_JOINTS_FMI2)
def test_the_fmi2_controllers_drive_n_joints_like_the_oracle(n: int, tmp_path: Path, oracle_runs: Any) -> None:
    q = fmu_loop(locate_controller(n), "st-ntsmc", n, STEPS, tmp_path)
    ref = _oracle(oracle_runs, "st-ntsmc", n)
    assert np.max(np.abs(q - ref)) < TRAJECTORY_TOL
    assert _tracking_error(ref, n) < 1e-3


# the error left after T_END: NTSMC's boundary layers leave ~1e-5 rad against d(t), sign ~2e-4 rad;
# C-TSMC with Table 1's gains (tuned for the arm) is slower: down from 0.3 rad to ~0.09 rad at 3 s
@pytest.mark.parametrize(("law", "bound"), [("ntsmc-sign", 1e-3), ("ntsmc-smooth", 1e-4), ("c-tsmc", 0.15)])
def test_the_fmi3_array_controller_runs_the_other_laws_at_three_joints(law: str, bound: float, tmp_path: Path) -> None:
    n = 3
    q = fmu_loop(locate_controller(None), law, n, STEPS, tmp_path)
    ref = oracle_loop(law, n, STEPS)
    assert np.max(np.abs(q - ref)) < TRAJECTORY_TOL
    assert _tracking_error(ref, n) < bound


def test_the_fmi3_array_controller_at_two_joints_is_the_two_joint_fmu(tmp_path: Path) -> None:
    """n = 2 through the arrays gives the bits of the two-joint FMI 3.0 controller (its scalar variables)."""
    from fmi_driver import OK, Instance, unzip

    n = 2
    plant = ChainPlant(n)
    a = fmu_loop(locate_controller(None), "st-ntsmc", n, 300, tmp_path)
    fmu = unzip(locate("controller", 3), tmp_path / "two")
    x = x0(n)
    out = [x[:n].copy()]
    with Instance(fmu, name="c") as f:
        assert f.set(["law"], [0]) == OK
        assert f.set(["use_external_reference", "use_external_model"], [True, True]) == OK
        f.init()
        for k in range(300):
            t = k * TS
            qd, vd, ad = reference(n, t)
            q, qdot = x[:n], x[n:]
            names = [
                "q[1]",
                "q[2]",
                "qdot[1]",
                "qdot[2]",
                "q_d[1]",
                "q_d[2]",
                "qdot_d[1]",
                "qdot_d[2]",
                "qddot_d[1]",
                "qddot_d[2]",
                "M0[1,1]",
                "M0[1,2]",
                "M0[2,1]",
                "M0[2,2]",
                "h0[1]",
                "h0[2]",
            ]
            f.set(names, [*q, *qdot, *qd, *vd, *ad, *plant.M.ravel(), *plant.h(q, qdot)])
            u = np.array(f.real(["tau[1]", "tau[2]"]))
            f.do_step(t, TS)
            x = plant.rk4(t, x, u, TS)
            out.append(x[:n].copy())
    np.testing.assert_array_equal(a, np.array(out))


# ---- the FMI 3.0 state machine with n ---------------------------------------------------------------


@pytest.fixture()
def array_fmu(tmp_path: Path) -> Any:
    from fmi_driver import unzip

    return unzip(locate_controller(None), tmp_path / "arr")


def _call(f: Any, name: str) -> int:
    return f.fn(f"fmi3{name}")(f.c)


def _get(f: Any, t: str, names: list[str], n_values: int) -> tuple[int, list]:
    """fmi3Get<t> of array variables: all n_values values (the driver's get_vr returns one per reference)."""
    vrs = [f.vr[x] for x in names]
    vr_arr = (ct.c_uint * len(vrs))(*vrs)
    vals = (f._ctype(t) * n_values)()
    status = f.lib[f"Get{t}"](f.c, vr_arr, len(vrs), vals, n_values)
    return status, list(vals)


def test_n_is_set_in_configuration_mode_only(array_fmu: Any) -> None:
    from fmi_driver import ERROR, OK, Instance

    with Instance(array_fmu, name="a") as f:
        assert f.set(["n"], [3]) == ERROR
        assert "structural parameter: it can only be set in configuration mode" in f.text()
        assert _call(f, "EnterConfigurationMode") == OK
        assert f.set(["alpha"], [0.5]) == ERROR  # only the structural parameters
        assert f.set(["n"], [9]) == OK
        assert _call(f, "ExitConfigurationMode") == ERROR
        assert "structural parameter n = 9 is invalid: the joint count n must be an integer in 1..8" in f.text()
        assert f.set(["n"], [3]) == OK
        assert _call(f, "ExitConfigurationMode") == OK
        assert _call(f, "ExitConfigurationMode") == ERROR  # not in configuration mode any more
        n0 = len(f.messages)
        assert f.set_vr("Float64", [f.vr["q"]], [1.0, 2.0], n_values=2) == ERROR  # 2 values for 3 elements
        assert "nValues = 2, but the 1 value references have 3 values" in f.since(n0)
        assert f.set_vr("Float64", [f.vr["q"], f.vr["k1"]], [1.0, 2.0, 3.0, 4, 5, 6], n_values=6) == OK
        assert f.set_vr("Float64", [f.vr["M0"]], [2.0, 0, 0, 0, 2, 0, 0, 0, 2], n_values=9) == OK
        assert f.enter_init() == OK
        assert _get(f, "Float64", ["k1", "q", "alpha"], 7) == (OK, [4.0, 5.0, 6.0, 1.0, 2.0, 3.0, 0.3])
        # the built-in arm is the two-joint model
        assert f.exit_init() == ERROR
        assert "use_external_model = false is refused for n = 3 joints" in f.text()
        assert f.set(["use_external_model"], [True]) == OK
        assert f.exit_init() == OK
        status, tau = _get(f, "Float64", ["tau"], 3)
        assert status == OK and len(tau) == 3 and all(math.isfinite(x) for x in tau)


def test_a_refused_m0_is_logged_with_its_reason(array_fmu: Any) -> None:
    from fmi_driver import ERROR, OK, Instance

    with Instance(array_fmu, name="a") as f:
        assert _call(f, "EnterConfigurationMode") == OK and f.set(["n"], [3]) == OK
        assert _call(f, "ExitConfigurationMode") == OK
        assert f.set(["use_external_model"], [True]) == OK
        f.init()
        assert f.set_vr("Float64", [f.vr["M0"]], [1.0, 0.5, 0, 0, 1, 0, 0, 0, 1], n_values=9) == OK
        assert _get(f, "Float64", ["tau"], 3)[0] == ERROR
        assert "the nominal inertia M0 (3 x 3) is not symmetric: M0[2,1] = 0 but M0[1,2] = 0.5" in f.text()


def test_the_fmu_state_carries_n(array_fmu: Any) -> None:
    from fmi_driver import OK, Instance

    with Instance(array_fmu, name="a") as f:
        assert _call(f, "EnterConfigurationMode") == OK and f.set(["n"], [3]) == OK
        assert _call(f, "ExitConfigurationMode") == OK
        assert f.set(["use_external_model"], [True]) == OK
        assert f.set_vr("Float64", [f.vr["k1"]], [7.0, 8.0, 9.0], n_values=3) == OK
        status, s = f.get_state()
        assert status == OK
        status, blob = f.serialize(s)
        assert status == OK and f.free_state(s) == OK
        assert f.reset() == OK
        assert f.get_vr("Int32", [f.vr["n"]])[0] != OK  # not readable in Instantiated (as every variable)
        status, s2 = f.deserialize(blob)
        assert status == OK and f.set_state(s2) == OK and f.free_state(s2) == OK
        f.init()
        assert f.get_vr("Int32", [f.vr["n"]]) == (OK, [3])
        assert _get(f, "Float64", ["k1"], 3) == (OK, [7.0, 8.0, 9.0])


# ---- Ecos (ecospy) ------------------------------------------------------------------------------


def _ecos_controller(path: Path, params: dict[str, object]) -> Any:
    from ecospy import EcosSimulation, EcosSimulationStructure

    ss = EcosSimulationStructure()
    ss.add_model("c", str(path))
    ss.add_parameter_set("p", {f"c::{k}": v for k, v in params.items()})
    sim = EcosSimulation(structure=ss, step_size=TS)
    sim.init(parameter_set="p")
    return sim


@pytest.mark.parametrize("n", CONTROLLER_JOINTS_FMI2)
def test_ecos_runs_the_fmi2_n_joint_controllers_like_the_c_core(ecos: Any, n: int) -> None:
    """Ecos (no n-joint plant FMU here: the controller alone, inputs from a parameter set) gives the C core's
    torque at t = 0 to the bit, and after 50 steps of Ts the ST integral state of (30)."""
    rng = np.random.default_rng(7 + n)
    p = _random_point(rng, n)
    params: dict[str, object] = {"use_external_reference": True, "use_external_model": True}
    for key, name in (
        ("q", "q"),
        ("qdot", "qdot"),
        ("qd", "q_d"),
        ("qd_dot", "qdot_d"),
        ("qd_ddot", "qddot_d"),
        ("h0", "h0"),
    ):
        params.update({f"{name}[{i + 1}]": float(p[key][i]) for i in range(n)})
    params.update({f"M0[{i + 1},{j + 1}]": float(p["M0"][i, j]) for i in range(n) for j in range(n)})
    sim = _ecos_controller(locate_controller(n), params)
    tau = [sim.get_real(f"c::tau[{i + 1}]") for i in range(n)]
    u, s = native.control(
        "st-ntsmc",
        native.law_params("st-ntsmc", n=n),
        0.0,
        p["q"],
        p["qdot"],
        p["qd"],
        p["qd_dot"],
        p["qd_ddot"],
        p["M0"],
        p["h0"],
        np.zeros(n),
    )
    np.testing.assert_array_equal(tau, u)
    sim.step(50)
    z = [sim.get_real(f"c::z[{i + 1}]") for i in range(n)]
    sim.terminate()
    sim.free()
    # z_k = -k Ts k2 sign(s_j) summed over the steps, s_j at t_j = j Ts with the inputs held
    law = native.law_params("st-ntsmc", n=n)
    zz = np.zeros(n)
    for k in range(50):
        _, sk = native.control(
            "st-ntsmc", law, k * TS, p["q"], p["qdot"], p["qd"], p["qd_dot"], p["qd_ddot"], p["M0"], p["h0"], zz
        )
        zz = native.integral_update("st-ntsmc", law, TS, sk, zz)
    np.testing.assert_allclose(z, zz, rtol=0, atol=1e-12)  # Ecos accumulates t += Ts: the same z steps


def test_ecos_has_no_elements_of_an_fmi3_array(ecos: Any) -> None:
    """ecospy 0.x (fmi4c) has no FMI 3.0 arrays: it names no element `tau[1]` of the array controller, so the
    array controller cannot be wired element by element in Ecos. When this fails, Ecos learnt arrays: add the
    FMI 3.0 array controller to the Ecos loop."""
    sim = _ecos_controller(locate_controller(None), {"use_external_model": True})
    with pytest.raises(Exception, match=r"No real property c::tau\[1\] found"):
        sim.get_real("c::tau[1]")
    sim.terminate()
    sim.free()


def test_a_refused_set_of_several_arrays_changes_none_of_them(array_fmu: Any) -> None:
    from fmi_driver import ERROR, OK, Instance

    with Instance(array_fmu, name="a") as f:
        assert _call(f, "EnterConfigurationMode") == OK and f.set(["n"], [3]) == OK
        assert _call(f, "ExitConfigurationMode") == OK
        assert _get(f, "Float64", ["q"], 3)[0] == ERROR  # Instantiated: nothing is readable yet
        assert f.set(["use_external_model"], [True]) == OK
        f.init()
        # k2[3] = -1 is refused by the tuning check after k1 was written: k1 is restored
        vrs = [f.vr["k1"], f.vr["k2"]]
        assert f.set_vr("Float64", vrs, [1.0, 2.0, 3.0, 5.0, 5.0, -1.0], n_values=6) == ERROR
        assert "k2[3] = -1 is invalid" in f.text()
        assert _get(f, "Float64", ["k1", "k2"], 6) == (OK, [9.0, 9.0, 9.0, 5.0, 5.0, 5.0])


def test_the_report_lists_the_n_joint_controllers_and_the_plant_fmus() -> None:
    from ntsmc.report import other_fmus

    out = other_fmus()
    assert [p.name for p in controller_variants()] == list(out)[: len(controller_variants())]
    for n in CONTROLLER_JOINTS_FMI2:
        assert out[f"ntsmc_controller_n{n}_fmi2.fmu"]["joints"] == str(n)
    assert out["ntsmc_controller_n_fmi3.fmu"]["joints"] == "structural parameter n (start 2)"
    plants = {k: v for k, v in out.items() if v["kind"] == "plant"}
    assert {"ntsmc_servo_fmi2.fmu", "ntsmc_servo_fmi3.fmu", "ntsmc_chain3_fmi3.fmu"} <= set(plants)
    assert plants["ntsmc_chain3_fmi2.fmu"]["joints"] == "3" and plants["ntsmc_servo_fmi3.fmu"]["joints"] == "1"
    assert all(v["validation"] == [] and v["platforms"] for v in out.values())
