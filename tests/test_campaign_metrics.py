"""The campaign's vectorised metrics against ntsmc.metrics.joint_metrics: the same values, bit for bit.

joint_metrics is the readable definition (tested against closed forms in test_metrics.py and
test_metric_windows.py); vectorised_metrics computes the same expressions faster, and a campaign row is
made of its values. Every comparison here is exact: equal bit patterns (so +0.0 is not -0.0), None where
the reference gives None, and the same ValueError where the reference raises one.
"""

from __future__ import annotations

import math
import re
import struct
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from ntsmc.campaign import load_spec, simulate_task
from ntsmc.campaign.spec import metrics_window
from ntsmc.metrics import joint_metrics, vectorised_metrics
from ntsmc.plants import ArmParams
from ntsmc.registry import LAW_NAMES
from ntsmc.result import SimulationResult
from ntsmc.scenarios import Scenario, run

from conftest import SEED

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "campaign.toml"


def bits(v: float | None) -> tuple[int, ...] | None:
    """The bit pattern of a float (NaN as one pattern), None as None: equal iff the values are identical."""
    if v is None:
        return None
    return (1,) if math.isnan(v) else struct.unpack("<q", struct.pack("<d", v))


def assert_same_metrics(res: SimulationResult, window_start: float, error_time: float, **tols: float) -> None:
    try:
        ref = joint_metrics(res, window_start=window_start, **tols)
    except ValueError as exc:  # e.g. the square root of a negative integral over t out of order
        with pytest.raises(ValueError, match=re.escape(str(exc))):
            vectorised_metrics(res, window_start=window_start, error_time=error_time, **tols)
        return
    got = vectorised_metrics(res, window_start=window_start, error_time=error_time, **tols)
    assert list(got.joints) == list(ref)
    for joint, metrics in ref.items():
        assert list(got.joints[joint]) == list(metrics)
        for name, value in metrics.items():
            assert bits(got.joints[joint][name]) == bits(value), (joint, name, got.joints[joint][name], value)
    assert bits(got.max_error_after) == bits(float(np.max(np.abs(res.e[res.t >= error_time]))))
    assert bits(got.final_error) == bits(float(np.max(np.abs(res.e[-1]))))


def test_every_row_of_an_example_campaign_sample() -> None:
    """Both controllers of examples/campaign.toml on three samples: 10 s runs at Ts = 1e-4, as a campaign has."""
    camp = load_spec(EXAMPLE)
    for i in range(3):
        for c in camp.controllers:
            task = camp.task(i, c.label)
            res = simulate_task(task)
            assert_same_metrics(res, metrics_window(task["T"]), task["error_time"] - 1e-9 * task["Ts"])


@pytest.mark.parametrize("law", LAW_NAMES)
@pytest.mark.parametrize("engine", ["native", "python"])
def test_every_law_on_both_engines(law: str, engine: str) -> None:
    sc = Scenario(name="m", plant=ArmParams(m2=1.4), T=0.05 if engine == "python" else 1.0)
    res = run(sc, law, engine=engine)
    assert_same_metrics(res, window_start=sc.T / 2, error_time=sc.T / 4)


def _signal(size: int) -> st.SearchStrategy[np.ndarray]:
    # finite values of every magnitude, exact zeros of both signs among them
    return hnp.arrays(
        np.float64,
        (size, 2),
        elements=st.one_of(st.sampled_from([0.0, -0.0, 1e-3, -1e-3]), st.floats(-1e300, 1e300, width=64)),
    )


@st.composite
def results(draw: st.DrawFn) -> tuple[SimulationResult, float, float]:
    size = draw(st.integers(3, 300))
    steps = draw(hnp.arrays(np.float64, size - 1, elements=st.one_of(st.just(0.0), st.floats(1e-6, 1.0))))
    t = np.concatenate([[draw(st.floats(-5.0, 5.0))], steps]).cumsum()
    if draw(st.booleans()):  # t out of order: the masks of joint_metrics, not a tail of the rows
        t = t[draw(st.permutations(range(size)))]
    e, s, tau = draw(_signal(size)), draw(_signal(size)), draw(_signal(size))
    zero = np.zeros_like(e)
    res = SimulationResult(t=t, q=e, qdot=zero, e=e, edot=zero, s=s, tau=tau, z=zero)
    ts = np.sort(t)
    return res, float(ts[draw(st.integers(0, size - 2))]), float(ts[draw(st.integers(0, size - 1))])


@settings(deadline=None)
@given(results(), st.sampled_from([1e-3, 0.5, 1e3]))
def test_arbitrary_signals(case: tuple[SimulationResult, float, float], tol: float) -> None:
    res, window_start, error_time = case
    if np.count_nonzero(res.t >= window_start - 1e-12 * max(1.0, abs(window_start))) < 2:
        return  # joint_metrics refuses it: test_the_same_refusals
    with np.errstate(over="ignore", invalid="ignore"):  # squares and sums of 1e300 overflow to inf in both
        assert_same_metrics(res, window_start, error_time, settle_tol=tol, reach_tol=tol)


def test_the_same_refusals() -> None:
    rng = np.random.default_rng(SEED)
    t = np.linspace(0.0, 1.0, 11)
    e = rng.standard_normal((11, 2))
    res = SimulationResult(t=t, q=e, qdot=e, e=e, edot=e, s=e, tau=e, z=e)
    for kwargs, message in (
        ({"settle_tol": 0.0}, "settle_tol"),
        ({"reach_tol": math.inf}, "reach_tol"),
        ({"window_start": 5.0}, "window_start"),
    ):
        with pytest.raises(ValueError, match=message):
            joint_metrics(res, **kwargs)
        with pytest.raises(ValueError, match=message):
            vectorised_metrics(res, **kwargs)
    # a run that spans no time has no chattering index per second, a window that spans none no RMS error
    flat = SimulationResult(t=np.zeros(11), q=e, qdot=e, e=e, edot=e, s=e, tau=e, z=e)
    ends = SimulationResult(t=np.r_[t[:-1], 0.5], q=e, qdot=e, e=e, edot=e, s=e, tau=e, z=e)
    for bad, kwargs, message in (
        (flat, {"window_start": 0.0}, "must end after it starts"),
        (SimulationResult(t=t[::-1], q=e, qdot=e, e=e, edot=e, s=e, tau=e, z=e), {}, "must end after it starts"),
        (ends, {"window_start": 0.5}, "spans no time"),
    ):
        with pytest.raises(ValueError, match=message):
            joint_metrics(bad, **kwargs)
        with pytest.raises(ValueError, match=message):
            vectorised_metrics(bad, **kwargs)
    with pytest.raises(ValueError):  # no sample at or after error_time: max |e| of nothing
        vectorised_metrics(res, window_start=0.5, error_time=2.0)
