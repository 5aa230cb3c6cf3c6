"""`ntsmc verify` as a CI gate: a deliberately broken C core (plant, RK4, reference, law) makes it exit 1.

Each fault is one edit of a copy of fmu_src/core/ntsmc_core.c, built as a shared library and loaded by
`ntsmc verify` through NTSMC_CORE_LIB (ntsmc.native), so the FMUs and the installed core stay intact.
The paper-assumptions check draws its evidence from the native closed loop; it must refuse the evidence
(an error, exit 1), never turn the fault into a finding about the paper.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CORE = ROOT / "fmu_src" / "core"

# (name, exact original snippet of ntsmc_core.c, replacement): a plant, an integrator, a reference and a law fault
FAULTS = [
    (
        "friction-sign",
        "rhs[0] = rhs[0] + e->friction_scale * (qdot[0]",
        "rhs[0] = rhs[0] - e->friction_scale * (qdot[0]",
    ),
    (
        "rk4-stage-time",
        "arm_deriv(a, guarded, e, &tr, dh, xs, tau, k3)",
        "arm_deriv(a, guarded, e, &tr, d1, xs, tau, k3)",
    ),
    ("reference-velocity", "qd_dot[i] = r->amplitude[i] * w * cs;", "qd_dot[i] = r->amplitude[i] * cs;"),
    (
        "printed-plus-z",
        "sw[i] = p->k1[i] * sqrt(fabs(s[i])) * sign_of(s[i]) - z[i];",
        "sw[i] = p->k1[i] * sqrt(fabs(s[i])) * sign_of(s[i]) + z[i];",
    ),
]


def _compiler() -> str:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    assert cc, "a C compiler is required to build ntsmc at all"
    return cc


def build_core(tmp: Path, original: str, replacement: str) -> Path:
    """The C core with one snippet replaced, as a shared library in tmp."""
    src = (CORE / "ntsmc_core.c").read_text()
    assert src.count(original) == 1, f"snippet not found once in ntsmc_core.c: {original!r}"
    mutated = tmp / "ntsmc_core.c"
    mutated.write_text(src.replace(original, replacement))
    lib = tmp / "libntsmc_core_fault.so"
    subprocess.run(
        [
            _compiler(),
            "-std=c99",
            "-O2",
            "-fPIC",
            "-shared",
            "-DNTSMC_SHARED_BUILD",
            f"-I{CORE}",
            str(mutated),
            str(CORE / "ntsmc_actuator.c"),
            str(CORE / "ntsmc_layout.c"),  # the struct layouts ntsmc.native checks its ctypes mirrors against
            "-o",
            str(lib),
            "-lm",
        ],
        check=True,
        capture_output=True,
    )
    return lib


def run_verify(lib: Path | None, out: Path, *ids: str) -> tuple[int, list[dict]]:
    env = dict(os.environ)
    if lib is not None:
        env["NTSMC_CORE_LIB"] = str(lib)
    args = [sys.executable, "-m", "ntsmc", "verify", "--json", str(out)]
    for i in ids:
        args += ["--only", i]
    proc = subprocess.run(args, env=env, capture_output=True, text=True, cwd=ROOT, check=False)
    return proc.returncode, json.loads(out.read_text())


def test_an_unbroken_core_built_the_same_way_passes(tmp_path: Path) -> None:
    lib = build_core(tmp_path, "/* ---- defaults", "/* ---- defaults")
    rc, recs = run_verify(lib, tmp_path / "v.json", "paper-assumptions")
    assert rc == 0, recs
    assert recs[0]["verdict"] == "fails" and "error" not in recs[0]["evidence"]  # the paper's finding, exit 0


@pytest.mark.parametrize("name,original,replacement", FAULTS, ids=[f[0] for f in FAULTS])
def test_a_broken_core_makes_verify_exit_non_zero(tmp_path: Path, name: str, original: str, replacement: str) -> None:
    lib = build_core(tmp_path, original, replacement)
    rc, recs = run_verify(lib, tmp_path / "v.json", "paper-assumptions")
    assert rc == 1, (name, recs[0]["headline"])
    assert recs[0]["evidence"]["error"].startswith("EvidenceError: the paper scenario's trajectory failed")
