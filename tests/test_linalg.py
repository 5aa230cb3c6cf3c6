"""One rule for the nominal inertia M0 and one n×n solver (fmu_src/core/ntsmc_linalg.h, ntsmc/linalg.py).

* the Python solver against the C core: the same refusal with the same message, the same accepted solve to
  the bit, at n = 1, 2, 3, 6;
* the Python laws refuse an M0 the C core refuses, with its message, at n = 2 as at n = 3;
* every controller FMU layout (two-joint FMI 2.0 and 3.0, the FMI 2.0 n-joint variants, the FMI 3.0 array
  FMU) refuses an indefinite and a non-symmetric M0 with an error status and the same message at n = 2 as at
  n = 3, in the law and in the delay predictor;
* the delay predictor's step under an external model (use_external_model, compensate_delay) is
  ntsmc.delay.external_step, which solves M0 a = tau − h0 as the law does, to the bit.
"""

from __future__ import annotations

import ctypes as ct
import math
from typing import Any

import numpy as np
import pytest

from ntsmc import native
from ntsmc.delay import HISTORY, correction, external_step, nearest, remember
from ntsmc.errors import NotPositiveDefinite
from ntsmc.fmu import LAW_INDEX, locate, locate_controller
from ntsmc.laws import LAW_NAMES, make_law
from ntsmc.linalg import nominal_solve
from ntsmc.plants import ExternalModel

from fmi_driver import ERROR, OK, Instance, unzip

# The two refused 2×2 blocks, each invertible (the 2×2 closed form alone would solve with them), embedded in the
# identity at n > 2 so that the same entry or pivot fails at every n; the message differs only in "(n x n)".
BAD = {
    "indefinite": (
        [[1.0, 0.0], [0.0, -1.0]],
        "the nominal inertia M0 ({n} x {n}) is singular or not positive definite (Cholesky pivot 2 <= 1e-14 "
        "M0[2,2]); M0 must be symmetric positive definite",
    ),
    "non-symmetric": (
        [[1.0, 0.5], [0.0, 1.0]],
        "the nominal inertia M0 ({n} x {n}) is not symmetric: M0[2,1] = 0 but M0[1,2] = 0.5; M0 must be symmetric "
        "positive definite",
    ),
}


def _embedded(block: list[list[float]], n: int) -> np.ndarray:
    M = np.eye(n)
    M[:2, :2] = block
    return M


def _spd(n: int, seed: int) -> np.ndarray:
    """A symmetric positive definite M0 with every entry nonzero: AAᵀ + n I, exactly symmetric."""
    A = np.random.default_rng(seed).uniform(-1.0, 1.0, (n, n))
    M = A @ A.T + n * np.eye(n)
    return np.triu(M) + np.triu(M, 1).T


@pytest.mark.parametrize("n", [2, 3, 6])
@pytest.mark.parametrize("case", sorted(BAD))
def test_python_and_the_c_core_refuse_with_one_message(case: str, n: int) -> None:
    block, reason = BAD[case]
    M0 = _embedded(block, n)
    with pytest.raises(NotPositiveDefinite) as info:
        nominal_solve(M0, np.ones(n))
    assert str(info.value) == native.nominal_refusal(n, M0) == reason.format(n=n)


@pytest.mark.parametrize(
    ("entries", "reason"),
    [
        ([[1.0, 0.0], [0.0, float("nan")]], "the nominal inertia M0[2,2] = nan is not finite"),
        ([[0.0, 0.0], [0.0, 0.0]], "(2 x 2) is singular or not positive definite (Cholesky pivot 1 <= 1e-14 M0[1,1])"),
        ([[1.0, 1.0], [1.0, 1.0 + 2.0**-48]], "(2 x 2) is singular or not positive definite (Cholesky pivot 2"),
        ([[1.0, 1e-11], [0.0, 1.0]], "(2 x 2) is not symmetric: M0[2,1] = 0 but M0[1,2] = 9.99999999999999"),
    ],
    ids=["nan", "zero", "pivot-3.6e-15", "asymmetry-1e-11"],
)
def test_the_rule_at_its_edges_is_the_c_cores(entries: list[list[float]], reason: str) -> None:
    M0 = np.array(entries)
    with pytest.raises(NotPositiveDefinite) as info:
        nominal_solve(M0, np.ones(2))
    assert str(info.value) == native.nominal_refusal(2, M0)
    assert reason in str(info.value)


def test_an_asymmetry_within_the_tolerance_is_accepted() -> None:
    # |M_12 − M_21| = 1e-13 max|M| at max|M| = 10: within the 1e-12 of an assembly in another order
    M0 = np.array([[10.0, 1.0 + 1e-12], [1.0, 5.0]])
    assert native.nominal_refusal(2, M0) == ""
    assert np.all(np.isfinite(nominal_solve(M0, np.ones(2))))


@pytest.mark.parametrize(
    ("m0", "reason"),
    [
        (2.0, ""),
        (1e-300, ""),  # one joint: the only pivot is M0 itself, relative to itself
        (0.0, "(1 x 1) is singular or not positive definite (Cholesky pivot 1 <= 1e-14 M0[1,1])"),
        (-1.0, "(1 x 1) is singular or not positive definite (Cholesky pivot 1 <= 1e-14 M0[1,1])"),
        (math.nan, "the nominal inertia M0[1,1] = nan is not finite"),
    ],
    ids=["2", "1e-300", "0", "-1", "nan"],
)
def test_a_one_joint_m0_is_judged_by_the_c_core_as_by_python(m0: float, reason: str) -> None:
    """n = 1 is a joint count like any other (1..8): the C core's check of M0 (ntsmc_nominal_check) accepts what
    the Python rule accepts and refuses the rest with its message, not with a refusal of n."""
    M0 = np.array([[m0]])
    try:
        nominal_solve(M0, np.ones(1))
        py = ""
    except NotPositiveDefinite as e:
        py = str(e)
    assert native.nominal_refusal(1, M0) == py
    assert reason in py and bool(reason) == bool(py)


@pytest.mark.parametrize("n", [1, 2, 3, 6, 8])
def test_an_accepted_m0_is_solved_as_the_c_core_solves_it_to_the_bit(n: int) -> None:
    """C-TSMC at e = ė = 0 is u = M0 (q̈_d − f) = M0 (q̈_d + M0⁻¹h0) (s = 0, every power of 0 is 0): the Python law
    and the C core give the same bits only if their solves do (n = 2: the closed form; else Cholesky)."""
    M0, h0 = _spd(n, 100 + n), np.linspace(-3.0, 5.0, n)
    qdd = np.linspace(0.5, -1.5, n)
    model = ExternalModel(n)
    model.set(M0, h0)
    law = make_law("c-tsmc", model)
    z = np.zeros(n)
    u_py, s_py = law.control(0.0, z, z, z, z, qdd, z)
    u_c, s_c = native.control("c-tsmc", native.law_params("c-tsmc", n=n), 0.0, z, z, z, z, qdd, M0, h0)
    assert not s_py.any() and not s_c.any()
    assert u_py.tolist() == u_c.tolist()


@pytest.mark.parametrize("n", [2, 3])
@pytest.mark.parametrize("case", sorted(BAD))
@pytest.mark.parametrize("law", LAW_NAMES)
def test_the_python_laws_refuse_as_the_c_core_does(law: str, case: str, n: int) -> None:
    block, reason = BAD[case]
    M0 = _embedded(block, n)
    model = ExternalModel(n)
    model.set(M0, np.ones(n))
    q = np.full(n, 0.3)
    z = np.zeros(n)
    with pytest.raises(NotPositiveDefinite) as info:
        make_law(law, model).control(0.1, q, z, z, z, z, z)
    with pytest.raises(ValueError) as c_info:
        native.control(law, native.law_params(law, n=n), 0.1, q, z, z, z, z, M0, np.ones(n))
    assert str(info.value) == str(c_info.value) == reason.format(n=n)


# ---- the controller FMUs ----------------------------------------------------------------------------------


def _call(f: Instance, name: str) -> int:
    return f.fn(f"fmi3{name}")(f.c)


def _set_array(f: Instance, name: str, values: list[float]) -> None:
    assert f.set_vr("Float64", [f.vr[name]], values, n_values=len(values)) == OK, f.text()


def _get_array(f: Instance, name: str, n_values: int) -> tuple[int, list[float]]:
    vals = (ct.c_double * n_values)()
    status = f.lib["GetFloat64"](f.c, (ct.c_uint * 1)(f.vr[name]), 1, vals, n_values)
    return status, list(vals)


class Controller:
    """One controller instance in step mode with the external nominal model and reference, any layout: scalar
    variables q[1]..q[n] (two-joint FMI 2.0/3.0, FMI 2.0 variants) or the FMI 3.0 arrays with n set."""

    def __init__(
        self,
        fmu: Any,
        n: int,
        arrays: bool,
        compensate: bool,
        law: str = "ntsmc-sat",  # any law; no integral state to advance
        implicit: bool = False,
        tau_max: float | None = None,
    ) -> None:
        self.n, self.arrays = n, arrays
        self.f = Instance(fmu, name="c")
        f = self.f
        if arrays:
            assert _call(f, "EnterConfigurationMode") == OK and f.set(["n"], [n]) == OK
            assert _call(f, "ExitConfigurationMode") == OK, f.text()
        assert f.enter_init(0.0) == OK, f.text()
        flags = ["use_external_model", "use_external_reference", "compensate_delay"]
        assert f.set(flags, [True, True, compensate]) == OK, f.text()
        assert f.set(["law", "discretisation"], [LAW_INDEX[law], int(implicit)]) == OK, f.text()
        if tau_max is not None:
            self.set("tau_max", [tau_max] * n)
        assert f.exit_init() == OK, f.text()

    def __enter__(self) -> Controller:
        return self

    def __exit__(self, *exc: object) -> None:
        self.f.__exit__(*exc)

    def set(self, name: str, values: list[float]) -> None:
        if self.arrays:
            _set_array(self.f, name, values)
        elif name == "M0":
            n = self.n
            names = [f"M0[{i + 1},{j + 1}]" for i in range(n) for j in range(n)]
            assert self.f.set(names, values) == OK, self.f.text()
        else:
            assert self.f.set([f"{name}[{i + 1}]" for i in range(len(values))], values) == OK, self.f.text()

    def get(self, name: str) -> tuple[int, list[float]]:
        if self.arrays:
            return _get_array(self.f, name, self.n)
        return self.f.get([f"{name}[{i + 1}]" for i in range(self.n)])


LAYOUTS = [  # (id, n, how the FMU is found, arrays)
    ("fmi2", 2, ("controller", 2), False),
    ("fmi3", 2, ("controller", 3), False),
    ("fmi2-n3", 3, 3, False),
    ("fmi3-arrays-n2", 2, None, True),
    ("fmi3-arrays-n3", 3, None, True),
    ("fmi3-arrays-n8", 8, None, True),  # the buffers' full length NTSMC_NMAX: an index past 2n leaves them only here
]


@pytest.fixture(scope="module")
def fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    out = {}
    for name, _, where, _ in LAYOUTS:
        path = locate(*where) if isinstance(where, tuple) else locate_controller(where)
        out[name] = unzip(path, tmp_path_factory.mktemp(name))
    return out


@pytest.mark.parametrize("case", sorted(BAD))
@pytest.mark.parametrize("layout", LAYOUTS, ids=[x[0] for x in LAYOUTS])
def test_every_controller_layout_refuses_m0_by_one_rule(fmus: dict[str, Any], layout: tuple, case: str) -> None:
    """The law (reading tau) and the delay predictor (a doStep with compensate_delay) refuse an indefinite and a
    non-symmetric M0 with an error status and the message of the C core, the same at n = 2 as at n = 3."""
    name, n, _, arrays = layout
    block, reason = BAD[case]
    M0 = _embedded(block, n).reshape(-1).tolist()
    expected = reason.format(n=n)
    with Controller(fmus[name], n, arrays, compensate=True) as c:
        c.set("M0", M0)
        n0 = len(c.f.messages)
        assert c.get("tau")[0] == ERROR
        assert f"s {expected}: tau is not defined" in c.f.since(n0), c.f.since(n0)
    with Controller(fmus[name], n, arrays, compensate=True) as c:  # a new instance: no earlier error
        c.set("M0", M0)
        n0 = len(c.f.messages)
        assert c.f.do_step(0.0, 1e-3) == ERROR
        assert f"s {expected}: q, qdot cannot be predicted" in c.f.since(n0), c.f.since(n0)


@pytest.mark.parametrize("layout", LAYOUTS, ids=[x[0] for x in LAYOUTS])
def test_the_stale_prediction_under_an_external_model_is_the_shared_solve_to_the_bit(
    fmus: dict[str, Any], layout: tuple
) -> None:
    """With use_external_model and compensate_delay, a doStep without a set since the last one (a stale
    measurement) makes the law use the prediction q + h q̇ + h²a/2, q̇ + h a with M0 a = tau − h0 solved as the law
    solves (the 2×2 closed form at n = 2, Cholesky otherwise): ntsmc.delay.external_step, bit for bit. No residual
    yet (the first step), so no correction."""
    name, n, _, arrays = layout
    h = 1e-3
    M0, h0 = _spd(n, 7 * n), np.linspace(2.0, -1.0, n)
    x = np.concatenate([np.linspace(0.4, -0.2, n), np.linspace(-1.0, 0.7, n)])
    with Controller(fmus[name], n, arrays, compensate=True) as c:
        c.set("M0", M0.reshape(-1).tolist())
        c.set("h0", h0.tolist())
        c.set("q", x[:n].tolist())
        c.set("qdot", x[n:].tolist())
        status, tau = c.get("tau")  # fresh: the torque a Gauss-Seidel master hands on and the FMU holds
        assert status == OK, c.f.text()
        assert c.f.do_step(0.0, h) == OK, c.f.text()
        used = c.get("e")[1] + c.get("edot")[1]  # the reference is 0: e, ė are the q, q̇ the law uses
        assert used == external_step(M0, h0, x, tau, h).tolist()
        assert used != x.tolist()  # the estimate, not the stale measurement


def stale_history_twin(
    fmu: Any, n: int, arrays: bool, steps: int = HISTORY + 3, tau_max: float | None = None
) -> list[int]:
    """Jacobi steps (each doStep on a stale measurement, then a set) under an external model: after every step the
    (q, q̇) the law used is ntsmc.delay's external_step from the last measurement plus the correction of the
    residual history, to the bit. The residuals fill the history from the second step on and it drops its oldest
    from HISTORY + 2 on; the plant's state is the prediction plus a drift the nominal model does not know,
    different on every joint, growing, and 30 times larger and reversed every other step, so that the torque
    switches between levels and the correction takes older residuals than the newest, its distance summed over
    all n joints. With tau_max small enough that every joint's torque is at its limit, every residual was
    measured under the same torque: all weigh 0 and the newest is taken. The ages of the residuals taken."""
    h = 1e-3
    M0, h0 = _spd(n, 11 * n), np.linspace(1.5, -2.0, n)
    drift = np.concatenate([np.linspace(1e-7, -2e-7, n), np.linspace(3e-4, -1e-4, n)])
    x = [np.concatenate([np.linspace(0.4, -0.2, n), np.linspace(-1.0, 0.7, n)])]
    ages = []
    with Controller(fmu, n, arrays, compensate=True, tau_max=tau_max) as c:
        c.set("M0", M0.reshape(-1).tolist())
        c.set("h0", h0.tolist())
        c.set("q", x[0][:n].tolist())
        c.set("qdot", x[0][n:].tolist())
        status, tau = c.get("tau")
        assert status == OK, c.f.text()
        taus = [np.array(tau)]
        history: list[tuple[np.ndarray, np.ndarray]] = []
        pred = None
        for k in range(steps):
            if pred is not None:
                history = remember(history, x[k] - pred, taus[k - 1])
            pred = external_step(M0, h0, x[k], taus[k], h)
            assert c.f.do_step(k * h, h) == OK, c.f.text()
            used = np.array(c.get("e")[1] + c.get("edot")[1])  # the reference is 0: e, ė are the q, q̇ it uses
            assert used.tolist() == (pred + correction(history, taus[k])).tolist(), (n, k)
            if history:
                ages.append(nearest(history, taus[k]))
            status, tau = c.get("tau")  # stale: the torque a Jacobi master hands on
            assert status == OK, c.f.text()
            taus.append(np.array(tau))
            x.append(pred + drift * (1 + 0.3 * k) * (-30.0) ** (k % 2))
            c.set("q", x[k + 1][:n].tolist())
            c.set("qdot", x[k + 1][n:].tolist())
        assert len(history) == min(steps - 1, HISTORY)
    if tau_max is None:
        assert any(a > 0 for a in ages), ages  # an older one taken
    else:
        assert all(np.array_equal(t, taus[0]) for t in taus) and np.all(np.abs(taus[0]) == tau_max), taus
        assert ages == [0] * len(ages), ages  # ties: the newest
    return ages


@pytest.mark.parametrize("layout", LAYOUTS, ids=[x[0] for x in LAYOUTS])
def test_the_stale_estimate_under_an_external_model_follows_its_twin_through_the_residual_history(
    fmus: dict[str, Any], layout: tuple
) -> None:
    name, n, _, arrays = layout
    stale_history_twin(fmus[name], n, arrays)


@pytest.mark.parametrize("layout", LAYOUTS, ids=[x[0] for x in LAYOUTS])
def test_of_residuals_measured_under_the_same_torque_the_correction_takes_the_newest(
    fmus: dict[str, Any], layout: tuple
) -> None:
    """Every torque at its limit (tau_max = 1e-3 N·m on every joint, far below what the law asks): every residual
    of the history was measured under the torque the step holds, their weights tie at 0, and the estimate is the
    prediction plus the newest residual, to the bit, at every step, over a history that fills."""
    name, n, _, arrays = layout
    stale_history_twin(fmus[name], n, arrays, tau_max=1e-3)
