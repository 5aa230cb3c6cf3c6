"""The masters' scripts of the documentation (examples/masters/) drive the FMUs as their pages say.

Each tool page includes its script byte for byte (tests/test_docs.py checks the inclusion); this runs the
scripts themselves on the built FMUs: fmpy (a Gauss-Seidel loop written out, FMI 2.0 and 3.0), OSP libcosim
(FMI 2.0) and Ecos (FMI 2.0 and 3.0), both Jacobi masters with `compensate_delay = true`. Each must track
the paper's reference and give ntsmc's own loop of the same coupling order.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from ntsmc.fmu import FMI_VERSIONS, cosimulate, locate
from ntsmc.scenarios import paper_scenario

MASTERS = Path(__file__).resolve().parents[1] / "examples" / "masters"
T = 2.0  # s: the scripts' run; ST-NTSMC settles within the first second of the paper's scenario
# The loops equal ntsmc's bit for bit where the time points agree; libcosim's ns/1e9 and Ecos's accumulated
# t + Ts differ from k·Ts in the last bit at some k, which moves ST-NTSMC's 2 s loop by ≤ 3e-12 rad
# (tests/test_masters.py). 1e-9 rad: far below the 1e-3 rad settling band, far above that rounding.
SAME_LOOP_RAD = 1e-9


def _script(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, MASTERS / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _ntsmc_error(fmi: int, coupling: str, compensate: bool) -> tuple[np.ndarray, np.ndarray]:
    """ntsmc's own loop over T: (|e| at the last sample, max |e| over the last second), per joint."""
    r = cosimulate("st-ntsmc", fmi, paper_scenario().with_(T=T), coupling=coupling, compensate_delay=compensate)
    e = np.abs(r.e)
    return e[-1], e[r.t >= T / 2].max(axis=0)


@pytest.mark.parametrize("fmi", FMI_VERSIONS)
def test_the_fmpy_script_is_ntsmcs_gauss_seidel_loop(fmi: int) -> None:
    worst = _script("fmpy_loop").run(str(locate("controller", fmi)), str(locate("plant", fmi)), T)
    _, ours = _ntsmc_error(fmi, "gauss-seidel", False)
    assert worst < 1e-3  # settled: inside the settling band of the metrics
    assert worst == pytest.approx(ours.max(), rel=0, abs=SAME_LOOP_RAD)


def test_the_libcosim_script_is_ntsmcs_compensated_jacobi_loop(libcosim: object) -> None:
    # the integer-coded twin, as the page runs it: libcosim ignores enumerations
    e = _script("libcosim_loop").run(str(locate("controller", 2, integer_coded=True)), str(locate("plant", 2)), T)
    last, _ = _ntsmc_error(2, "jacobi", True)
    assert max(e) < 1e-3
    np.testing.assert_allclose(e, last, rtol=0, atol=SAME_LOOP_RAD)


@pytest.mark.parametrize("fmi", FMI_VERSIONS)
def test_the_ecos_script_is_ntsmcs_compensated_jacobi_loop(ecos: object, fmi: int) -> None:
    # the integer-coded twin, as the page runs it: Ecos ignores enumerations
    e = _script("ecos_loop").run(str(locate("controller", fmi, integer_coded=True)), str(locate("plant", fmi)), T)
    last, _ = _ntsmc_error(fmi, "jacobi", True)
    assert max(e) < 1e-3
    np.testing.assert_allclose(e, last, rtol=0, atol=SAME_LOOP_RAD)
