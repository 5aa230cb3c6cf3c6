"""examples/external_plant.py: the controller FMU with `use_external_model` drives a plant that is not the arm."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

from ntsmc.fmu import locate

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "external_plant.py"


def _example() -> object:
    spec = importlib.util.spec_from_file_location("external_plant", EXAMPLE)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_controller_tracks_the_gantry_through_its_external_model_inputs() -> None:
    """From rest 0.3 m off the reference, ST-NTSMC with the gantry's (10 % wrong) nominal model converges.

    With the built-in arm model instead (use_external_model = false) the same
    loop is off by 0.2 m (x) and 1 m (y) after 2 s, so the bound below tests
    that M0 and h0 reach the law. 1e-6 m: the sliding phase after 2 s keeps
    |e| at a few 1e-10 m (measured 2.7e-10), the bound leaves room for libm
    differences between platforms.
    """
    res = _example().run(locate("controller", 2), T=2.5)
    e = np.abs(res["q"] - res["q_d"])
    late = res["t"] >= 2.0
    assert e[0].max() > 0.1  # it starts far from the reference
    assert e[late].max() < 1e-6, e[late].max(axis=0)
    assert np.all(np.isfinite(res["tau"]))
