"""Shared fixtures: the paper scenario run once per session by the Python oracle; the built FMUs, as archives
and unzipped for tests/fmi_driver.py."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import pytest
from hypothesis import HealthCheck, settings

from ntsmc import fmu as nfmu
from ntsmc.result import SimulationResult
from ntsmc.scenarios import paper_scenario, run

from fmi_driver import FMU, unzip

# CI runs a bounded, derandomized profile; `HYPOTHESIS_PROFILE=thorough` runs many more examples.
settings.register_profile(
    "ci", max_examples=40, derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile("thorough", max_examples=2000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(__import__("os").environ.get("HYPOTHESIS_PROFILE", "ci"))

SEED = 20150101  # fixed seed for every numpy Generator in the tests

_oracle_cache: dict[str, SimulationResult] = {}


@pytest.fixture(scope="session")
def paper_oracle() -> Callable[[str], SimulationResult]:
    """law name -> the 10 s paper-scenario result of the pure-Python oracle (computed once per session)."""

    def get(law: str) -> SimulationResult:
        if law not in _oracle_cache:
            _oracle_cache[law] = run(paper_scenario(), law, engine="python")
        return _oracle_cache[law]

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
