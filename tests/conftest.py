"""Shared fixtures: the paper scenario run once per session by the Python oracle; the built FMUs, as archives
and unzipped for tests/fmi_driver.py; `shared_artefact`, which computes an expensive artefact once per session
for all the pytest-xdist workers."""

from __future__ import annotations

import os
import pickle
from pathlib import Path
from typing import Callable, TypeVar

import pytest
from hypothesis import HealthCheck, settings

from ntsmc import fmu as nfmu
from ntsmc.build import _locked
from ntsmc.result import SimulationResult
from ntsmc.scenarios import paper_scenario, run

from fmi_driver import FMU, unzip

# CI runs a bounded, derandomized profile; `HYPOTHESIS_PROFILE=thorough` runs many more examples.
settings.register_profile(
    "ci", max_examples=40, derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
# The stateful machines rerun on the sanitizer builds (tests/test_memory.py): the first examples of the same
# derandomized search, since the plain run covers all of them and the sanitizers look at memory, not at outcomes
settings.register_profile(
    "sanitized", max_examples=10, derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile("thorough", max_examples=2000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(__import__("os").environ.get("HYPOTHESIS_PROFILE", "ci"))

SEED = 20150101  # fixed seed for every numpy Generator in the tests

T = TypeVar("T")
_memo: dict[str, object] = {}


def shared_artefact(factory: pytest.TempPathFactory, name: str, compute: Callable[[], T]) -> T:
    """compute() once per test session, for every pytest-xdist worker: the first worker to ask computes it
    under a file lock and leaves it pickled in the directory the session's workers share (the parent of each
    worker's basetemp); the others wait for that lock and read it. Keyed by name only, so two different
    artefacts need two names; a session starts with an empty directory, so nothing outlives the code that
    made it. Without xdist it is computed once per process. Pickling keeps every float's bits."""
    if name in _memo:
        return _memo[name]  # type: ignore[return-value]
    if os.environ.get("PYTEST_XDIST_WORKER") is None:
        value = compute()
    else:
        where = factory.getbasetemp().parent / "shared-artefacts"
        where.mkdir(exist_ok=True)
        path = where / f"{name}.pickle"
        with _locked(where / f"{name}.lock"):
            if path.is_file():
                value = pickle.loads(path.read_bytes())
            else:
                value = compute()
                tmp = path.with_suffix(".tmp")
                tmp.write_bytes(pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL))
                os.replace(tmp, path)
    _memo[name] = value
    return value


@pytest.fixture(scope="session")
def shared(tmp_path_factory: pytest.TempPathFactory) -> Callable[[str, Callable[[], T]], T]:
    """(name, compute) -> compute() made once per session for all the workers (`shared_artefact`): for a
    module's expensive fixture that every worker running one of its tests would otherwise make again. What
    compute returns must be picklable and only read by the tests (a directory: its path, made with
    tmp_path_factory.mktemp, which lasts as long as the session)."""

    def get(name: str, compute: Callable[[], T]) -> T:
        return shared_artefact(tmp_path_factory, name, compute)

    return get


@pytest.fixture(scope="session")
def paper_oracle(
    shared: Callable[[str, Callable[[], SimulationResult]], SimulationResult],
) -> Callable[[str], SimulationResult]:
    """law name -> the 10 s paper-scenario result of the pure-Python oracle (computed once per session, for
    all the workers: the oracle loop is the slowest computation of the suite)."""

    def get(law: str) -> SimulationResult:
        return shared(f"paper-oracle-{law}", lambda: run(paper_scenario(), law, engine="python"))

    return get


@pytest.fixture(scope="session")
def libcosim() -> object:
    """OSP libcosim (libcosimpy) with its log at warning level; the drivers in tests/engines.py."""
    pytest.importorskip("libcosimpy", reason="libcosimpy is not installed (its wheels are for x86_64 only)")
    import engines

    engines.libcosim_quiet()
    return engines


@pytest.fixture(scope="session")
def ecos() -> object:
    """Ecos (ecospy) with its libtbb loaded; the drivers in tests/engines.py."""
    import importlib.util

    if importlib.util.find_spec("ecospy") is None:  # not imported here: it loads its library at import
        pytest.skip("ecospy is not installed")
    import engines

    engines.load_ecos()
    return engines


@pytest.fixture(scope="session")
def fmu_paths() -> dict[tuple[str, int], Path]:
    """(model, FMI version) -> the built FMU archive, for the controller and the plant, FMI 2.0 and 3.0."""
    return {(m, v): nfmu.locate(m, v) for m in nfmu.MODELS for v in nfmu.FMI_VERSIONS}


@pytest.fixture(scope="session")
def unzipped_fmu(
    fmu_paths: dict[tuple[str, int], Path], tmp_path_factory: pytest.TempPathFactory
) -> Callable[[str, int], FMU]:
    """(model, FMI version) -> that FMU unzipped once per session, for fmi_driver.Instance."""
    cache: dict[tuple[str, int], FMU] = {}

    def get(model: str, fmi: int) -> FMU:
        if (model, fmi) not in cache:
            cache[model, fmi] = unzip(fmu_paths[model, fmi], tmp_path_factory.mktemp(f"{model}-fmi{fmi}"))
        return cache[model, fmi]

    return get
